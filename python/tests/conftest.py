"""Shared fixtures: the repository, the real `adkit` binary and a runner
that calls it (the tests compare the Python results with it)."""

import json
import os
import pathlib
import shutil
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


def _find_binary() -> pathlib.Path:
    """$ADKIT_BIN, else the release binary of the checkout's target folder
    ($CARGO_TARGET_DIR or target/), built with cargo if it is missing."""
    if os.environ.get("ADKIT_BIN"):
        return pathlib.Path(os.environ["ADKIT_BIN"])
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    binary = target / "release" / "adkit"
    if not binary.exists():
        cargo = shutil.which("cargo")
        if cargo is None:
            pytest.fail(f"no adkit binary at {binary} and no cargo to build it; set ADKIT_BIN")
        subprocess.run(
            [cargo, "build", "--release", "-p", "adkit-cli", "--bin", "adkit"],
            cwd=REPO,
            check=True,
        )
    return binary


@pytest.fixture(scope="session")
def adkit_bin() -> pathlib.Path:
    return _find_binary()


class Cli:
    def __init__(self, binary: pathlib.Path):
        self.binary = binary

    def run(self, *args, check=True, cwd=None):
        p = subprocess.run(
            [str(self.binary), *map(str, args)],
            capture_output=True,
            text=True,
            cwd=cwd or REPO,
        )
        if check and p.returncode != 0:
            raise AssertionError(f"adkit {' '.join(map(str, args))} exited {p.returncode}: {p.stderr}")
        return p

    def json(self, *args):
        return json.loads(self.run(*args).stdout)

    def error(self, *args) -> str:
        """The one-line message of a failing command, without `adkit: error: `."""
        p = self.run(*args, check=False)
        assert p.returncode == 2, (p.returncode, p.stderr)
        line = p.stderr.strip().splitlines()[-1]
        assert line.startswith("adkit: error: "), line
        return line[len("adkit: error: "):]


@pytest.fixture(scope="session")
def cli(adkit_bin) -> Cli:
    return Cli(adkit_bin)


@pytest.fixture(scope="session")
def repo() -> pathlib.Path:
    return REPO
