"""Ctrl-C: a long Monte Carlo stops at once with KeyboardInterrupt (the GIL
is released while it runs, so another Python thread keeps running too)."""

import signal
import subprocess
import sys
import time

SCRIPT = r"""
import threading, time, adkit
ticks = []
threading.Thread(target=lambda: [ticks.append(time.sleep(0.01)) for _ in range(100)], daemon=True).start()
print("started", flush=True)
t0 = time.perf_counter()
try:
    adkit.montecarlo(adkit.Scenario.paper(), runs=2000)
except KeyboardInterrupt:
    print(f"interrupted after {time.perf_counter() - t0:.2f} s; other thread ticked {len(ticks)}", flush=True)
    raise SystemExit(3)
"""


def test_ctrl_c_stops_a_long_monte_carlo(tmp_path):
    # SIGINT back to its default in the child: a test runner started as a
    # shell's background job has it ignored, and Python then installs no
    # KeyboardInterrupt handler.
    p = subprocess.Popen(
        [sys.executable, "-c", SCRIPT],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    assert p.stdout.readline().strip() == "started"
    time.sleep(1.5)
    sent = time.perf_counter()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    waited = time.perf_counter() - sent
    assert p.returncode == 3, (out, err)
    assert "interrupted after" in out
    # The other Python thread ran while the study held no GIL.
    ticks = int(out.rsplit(" ", 1)[1])
    assert ticks >= 50, out
    # Within a second or two: the runs in progress finish (the process exits
    # once the worker threads are done), not the 2000 runs.
    assert waited < 10, waited
