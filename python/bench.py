"""Overhead of the Python API over the library on the default scenario.

For each study it times, on the same machine and scenario:
- the library alone: the Rust study call plus the JSON value the CLI
  prints, timed inside Rust (``adkit._adkit._library_seconds``);
- ``adkit.<study>(scenario)``: the same, plus the worker thread, the
  Python objects and the NumPy arrays;
- the command line ``adkit <study> --json`` (process start and printing
  included), for reference when the binary is found.

The two are measured interleaved; the overhead is the ratio of their
best times (Python / library - 1: the least disturbed by other load on the
machine), with the medians beside it, and the overhead in CPU time (all
threads of the process, median over the calls: steadier under load).
Usage:
``python python/bench.py [--repeats N] [--max-overhead 0.05]``; exits 1 when
a CPU-time overhead exceeds the limit (wall-clock figures are shown but not
gated: on a shared machine they move by more than the overhead).
"""

import argparse
import os
import pathlib
import statistics
import subprocess
import sys
import time

# This file sits beside the source package python/adkit (which has no
# native module until built): import the installed package instead.
_here = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != _here]

import adkit  # noqa: E402
from adkit import _adkit  # noqa: E402


def cli_binary():
    repo = pathlib.Path(__file__).resolve().parents[1]
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", repo / "target"))
    b = pathlib.Path(os.environ.get("ADKIT_BIN", target / "release" / "adkit"))
    return b if b.exists() else None


def median_seconds(f, repeats):
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--max-overhead", type=float, default=0.05)
    a = ap.parse_args()
    s = adkit.Scenario.paper()
    binary = cli_binary()
    worst = 0.0
    print(f"{'study':<12}{'library s':>12}{'python s':>12}{'overhead':>10}{'medians s':>20}{'CPU overhead':>14}{'cli --json s':>14}")
    for name, call in (("covariance", adkit.covariance), ("keepout", adkit.keepout)):
        call(s)  # warm up (thread pool, caches)
        # Interleave the two measurements so drifts in machine load hit both.
        lib, py, lib_cpu, py_cpu = [], [], [], []
        for _ in range(a.repeats):
            c0 = time.process_time()
            lib.append(statistics.median(_adkit._library_seconds(name, s, 1)))
            c1 = time.process_time()
            py.append(median_seconds(lambda: call(s), 1))
            c2 = time.process_time()
            lib_cpu.append(c1 - c0)
            py_cpu.append(c2 - c1)
        lib_s, py_s = min(lib), min(py)
        overhead = py_s / lib_s - 1.0
        lib_med, py_med = statistics.median(lib), statistics.median(py)
        cpu = statistics.median(py_cpu) / statistics.median(lib_cpu) - 1.0
        worst = max(worst, cpu)
        cli_s = float("nan")
        if binary is not None:
            cli_s = median_seconds(
                lambda: subprocess.run([str(binary), name, "--json"], capture_output=True, check=True),
                max(3, a.repeats // 2),
            )
        medians = f"{lib_med:.4f} / {py_med:.4f}"
        print(f"{name:<12}{lib_s:>12.4f}{py_s:>12.4f}{100 * overhead:>9.1f}%{medians:>20}{100 * cpu:>13.1f}%{cli_s:>14.4f}")
    ok = worst <= a.max_overhead
    print(f"worst CPU-time overhead {100 * worst:.1f}% ({'within' if ok else 'ABOVE'} {100 * a.max_overhead:.0f}%)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
