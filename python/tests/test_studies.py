"""Every study equals the command line's JSON to the last digit (the real
binary is run), and the arrays are the same numbers."""

import json
import os
import re
import sys

import numpy as np
import pytest

import adkit

PAPER = adkit.Scenario.paper()
# Short variants keep the slower studies quick; the same --set go to the CLI.
MC_SETS = {"montecarlo.orbits": 0.5}
MISSION_SETS = {
    "mission.start": "2026-01-01T00:00:00",
    "mission.duration_days": 0.5,
    "covariance.orbits": 2,
}


def sets(d):
    return [a for k, v in d.items() for a in ("--set", f"{k}={v}")]


@pytest.fixture(scope="module")
def cov():
    return adkit.covariance(PAPER)


@pytest.fixture(scope="module")
def ko():
    return adkit.keepout(PAPER)


def test_covariance_equals_the_cli_json(cli, cov):
    assert cov.to_dict() == cli.json("covariance", "--json")
    assert cov.case_names == ["no-gap", "lunar-gap"]
    assert cov.cases == cov.to_dict()["cases"]


def test_covariance_with_overrides_equals_the_cli(cli):
    o = {"covariance.orbits": 3, "fused_measurement.bias_arcsec_3sigma": 5}
    r = adkit.covariance(PAPER.with_(**o))
    assert r.to_dict() == cli.json("covariance", "--json", *sets(o))


def test_covariance_series_are_the_records(cov):
    for name in cov.case_names:
        s = cov.series(name)
        n = cov.case(name)["epochs"]
        assert s["time_s"].shape == (n,) and s["time_s"].dtype == np.float64
        assert np.all(np.diff(s["time_s"]) > 0)
        for label in ("true_prior", "true_post", "filter_prior", "filter_post"):
            assert s[f"{label}_attitude_3sigma_arcsec"].shape == (n, 3)
            assert s[f"{label}_drift_3sigma_deg_per_hr"].shape == (n, 3)
        c = cov.case(name)
        # The last epoch is the JSON's final value, to the last digit.
        assert s["true_post_attitude_3sigma_arcsec"][-1].tolist() == c["attitude_3sigma_arcsec"]
        assert s["true_post_drift_3sigma_deg_per_hr"][-1].tolist() == c["drift_3sigma_deg_per_hr"]
        assert s["filter_post_attitude_3sigma_arcsec"][-1].tolist() == c["filter_attitude_3sigma_arcsec"]
    # The paper's Table 4: 10.03 arcsec true 3σ at the end of no-gap.
    assert np.allclose(cov.series("no-gap")["true_post_attitude_3sigma_arcsec"][-1], 10.03, atol=0.005)


def test_keepout_equals_the_cli_json(cli, ko):
    assert ko.to_dict() == cli.json("keepout", "--json")


def test_keepout_arrays_are_the_scans(ko):
    cases = ko.cases
    n = len(ko.time_s)
    assert ko.sun_angle_deg.shape == (len(cases), n)
    for i, c in enumerate(cases):
        # The sampled minimum is not below the refined one.
        assert ko.sun_angle_deg[i].min() >= c["min_sun_angle_deg"] - 1e-9
        assert ko.sun_angle_deg[i].min() - c["min_sun_angle_deg"] < 0.01
        assert np.allclose(ko.sun_margin_deg[i], ko.sun_angle_deg[i] - c["sun_keepout_deg"], atol=1e-9)
    c = ko.case("ST1", "roll+30", "winter")
    assert c["sun_keepout_ok"] is False
    assert c["sun_angle_deg"].shape == (n,)
    with pytest.raises(KeyError):
        ko.case("ST1", "roll+30", "monsoon")


def test_montecarlo_equals_the_cli_json(cli):
    r = adkit.montecarlo(PAPER.with_(**MC_SETS), runs=4, seed=7)
    assert r.to_dict() == cli.json("montecarlo", "--json", "--quiet", "--runs", 4, "--seed", 7, *sets(MC_SETS))
    e = len(r.time_s)
    assert r.sample_attitude_3sigma_arcsec.shape == (e, 3)
    assert r.sample_attitude_3sigma_arcsec[-1].tolist() == r.case["attitude_3sigma_arcsec"]
    assert r.predicted_attitude_3sigma_arcsec[-1].tolist() == r.case["predicted_attitude_3sigma_arcsec"]
    assert r.arrays["runs"].tolist() == [4] * e
    assert len(r.arrays["samples"]) == 4
    assert r.warnings and "overconfident" in r.warnings[0]


def test_montecarlo_does_not_depend_on_the_thread_count():
    s = PAPER.with_(**MC_SETS)
    one = adkit.montecarlo(s, runs=5, threads=1)
    two = adkit.montecarlo(s, runs=5, threads=2)
    assert one.to_dict() == two.to_dict()
    for k, v in one.arrays.items():
        if isinstance(v, np.ndarray):
            assert np.array_equal(v, two.arrays[k], equal_nan=True), k


def test_montecarlo_bad_arguments():
    with pytest.raises(ValueError, match=r"^runs=2: at least 3 runs"):
        adkit.montecarlo(PAPER, runs=2)
    with pytest.raises(ValueError, match=r"^threads=0: must be at least 1"):
        adkit.montecarlo(PAPER, runs=3, threads=0)


def test_mission_equals_the_cli_json(cli):
    r = adkit.mission(PAPER.with_(**MISSION_SETS))
    assert r.to_dict() == cli.json("mission", "--json", *sets(MISSION_SETS))
    s = r.series()
    assert s["true_post_attitude_3sigma_arcsec"].shape == (len(s["time_s"]), 3)
    text = PAPER.to_toml()
    start = re.search(r"^\[mission\]$", text, re.M).start()
    end = text.find("\n[", start + 1)
    without = adkit.Scenario.from_toml(text[:start] + (text[end:] if end >= 0 else ""))
    with pytest.raises(ValueError, match=r"no \[mission\] section"):
        adkit.mission(without)


def test_placement_equals_the_cli_json(cli):
    r = adkit.placement(PAPER, grid_deg=30, top=3)
    # adkit.placement is the one-boresight grid search (`--method grid`).
    assert r.to_dict() == cli.json("placement", "--json", "--method", "grid", "--grid-deg", 30, "--top", 3)
    assert r.arrays["boresight_body"].shape == (3, 3)
    assert r.arrays["worst_sun_margin_deg"].tolist() == [c["worst_sun_margin_deg"] for c in r.candidates]
    with pytest.raises(ValueError, match=r"^grid_deg=0.1: allowed 0.5 to 90 deg"):
        adkit.placement(PAPER, grid_deg=0.1)
    with pytest.raises(ValueError, match=r"^top=0"):
        adkit.placement(PAPER, top=0)


def _files(d):
    return {p: (d / p).read_bytes() for p in sorted(os.listdir(d))}


def test_report_writes_the_cli_folder(cli, tmp_path):
    o = {"montecarlo.orbits": 0.5, "covariance.orbits": 3}
    r = adkit.report(PAPER.with_(**o), tmp_path / "py", runs=3)
    cli.run("report", "--quiet", "--runs", 3, "--out", tmp_path / "cli", *sets(o))
    assert _files(tmp_path / "py") == _files(tmp_path / "cli")
    assert r.to_dict() == json.loads((tmp_path / "cli" / "results.json").read_text())
    assert sorted(r.files + [".adkit-manifest.json"]) == sorted(os.listdir(tmp_path / "py"))
    assert os.path.exists(r.index_html)
    assert 0 < r.requirements_met < len(r.verdicts)
    # Written by adkit: replaced without force.
    adkit.report(PAPER.with_(**o), tmp_path / "py", runs=0)


def test_report_refuses_foreign_folders_and_links(tmp_path):
    s = PAPER.with_(**{"covariance.orbits": 1})
    d = tmp_path / "mine"
    d.mkdir()
    (d / "notes.txt").write_text("keep me")
    with pytest.raises(OSError, match=r"was not written by adkit .* notes.txt; use --force"):
        adkit.report(s, d, runs=0)
    assert (d / "notes.txt").read_text() == "keep me"
    link = tmp_path / "link"
    link.symlink_to(d)
    with pytest.raises(OSError, match="is a symbolic link"):
        adkit.report(s, link, runs=0, force=True)
    r = adkit.report(s, d, runs=0, force=True)
    assert not (d / "notes.txt").exists() and "index.html" in r.files
    with pytest.raises(ValueError, match=r"^runs=2: 0 \(no Monte Carlo\) or 3 to"):
        adkit.report(s, tmp_path / "x", runs=2)


def test_to_pandas(cov, ko):
    pd = pytest.importorskip("pandas")
    df = cov.to_pandas()
    assert isinstance(df, pd.DataFrame)
    last = df[df.case == "no-gap"].iloc[-1]
    assert last["true_post_attitude_roll_3sigma_arcsec"] == cov.case("no-gap")["attitude_3sigma_arcsec"][0]
    k = ko.to_pandas()
    assert len(k) == ko.sun_angle_deg.size
    assert set(k.tracker) == {"ST1", "ST2"}


def test_to_pandas_without_pandas_says_so(cov, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match="to_pandas\\(\\) needs pandas"):
        cov.to_pandas()


def test_fields_are_attributes(cov):
    assert cov.scenario == PAPER.name
    assert "cases" in dir(cov) and "cases" in cov.keys()
    with pytest.raises(AttributeError, match="no field 'nope'"):
        cov.nope
