"""Hardening of the Python edge: large replays stream from one copy of the
arrays (and run out of memory with MemoryError, not an abort), the
sample-by-sample filter refuses gyro gaps and time jumps it would grind
through window by window, empty and missing arrays say what is wrong, and
user strings in messages are escaped and shortened."""

import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import adkit

GYRO_HEADER = "time_s,wx_rad_per_s,wy_rad_per_s,wz_rad_per_s"
TRACKER_HEADER = "time_s,tracker,qw,qx,qy,qz"


def run_python(script: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """Runs `script` in a fresh interpreter (this one's), failing the test
    when it does not finish within `timeout` seconds."""
    try:
        return subprocess.run(
            [sys.executable, "-c", textwrap.dedent(script)],
            capture_output=True,
            text=True,
            timeout=timeout,
        )
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"still running after {timeout} s: {e.stdout!r} {e.stderr!r}")


def at_rest(n_gyro: int, n_tracker: int):
    """A valid data set at rest: gyro rows every 0.25 s, fused attitudes
    every 0.5 s (both from their first period)."""
    g = np.zeros((n_gyro, 4))
    g[:, 0] = np.arange(1, n_gyro + 1) * 0.25
    t = np.zeros((n_tracker, 5))
    t[:, 0] = np.arange(1, n_tracker + 1) * 0.5
    t[:, 1] = 1.0
    return g, t


needs_linux = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self and sets RLIMIT_AS")


# ---- item 5: memory of Mekf.run ----------------------------------------------

MEMORY_SCRIPT = """
import resource, numpy as np, adkit

def rss_kb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() // 1024

n, m = 2_000_000, 1_000_000
# Filled in place: no temporaries as large as the arrays.
g = np.zeros((n, 4)); g[:, 0] = np.arange(1, n + 1) * 0.25
t = np.zeros((m, 5)); t[:, 0] = np.arange(1, m + 1) * 0.5; t[:, 1] = 1.0
f = adkit.Mekf(adkit.Scenario.paper())
before = max(rss_kb(), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
run = f.run(g, t)
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(len(run), (g.nbytes + t.nbytes) // 1024, peak - before)
"""


@needs_linux
def test_run_peak_memory_stays_near_the_arrays_size():
    p = run_python(MEMORY_SCRIPT)
    assert p.returncode == 0, p.stderr
    epochs, arrays_kb, growth_kb = map(int, p.stdout.split())
    # Windows end every 10 s from the first tracker sample (0.5 s) up to
    # the last sample at 500000 s.
    assert epochs == 49999
    # One copy of each array (the old per-row copies took about 3.8 times
    # the arrays); the estimate rows are 1/40 of the gyro rows.
    assert growth_kb < 1.5 * arrays_kb + 16 * 1024, f"peak grew {growth_kb / arrays_kb:.2f}x the arrays ({arrays_kb // 1024} MB)"


OOM_SCRIPT = """
import resource, numpy as np, adkit
n = 3_000_000
g = np.zeros((n, 4)); g[:, 0] = np.arange(1, n + 1) * 0.25
t = np.zeros((100, 5)); t[:, 0] = np.arange(1, 101) * 0.5; t[:, 1] = 1.0
f = adkit.Mekf(adkit.Scenario.paper())
with open("/proc/self/statm") as fh:
    vm = int(fh.read().split()[0]) * resource.getpagesize()
# Address space for half of the gyro array more: its copy cannot be had.
resource.setrlimit(resource.RLIMIT_AS, (vm + g.nbytes // 2, resource.RLIM_INFINITY))
try:
    f.run(g, t)
    print("ran")
except MemoryError as e:
    print("MemoryError:", e)
resource.setrlimit(resource.RLIMIT_AS, (resource.RLIM_INFINITY, resource.RLIM_INFINITY))
print("alive", len(f.run(g[:1000], t)))
"""


@needs_linux
def test_run_out_of_memory_raises_memory_error_and_the_interpreter_lives_on():
    p = run_python(OOM_SCRIPT)
    # The old code aborted the interpreter (SIGABRT, return code -6).
    assert p.returncode == 0, (p.returncode, p.stderr[-2000:])
    lines = p.stdout.splitlines()
    assert lines[0].startswith("MemoryError: gyro: cannot allocate 96.0 MB to copy the array's 3000000 rows"), lines
    assert lines[1] == "alive 24"


def test_run_reads_strided_arrays_and_channel_sequences_without_converting():
    g, t = at_rest(2400, 1200)
    f = adkit.Mekf(adkit.Scenario.paper())
    ref = f.run(g, t).to_csv()
    # A float64 view with strides (every other column of a wider array).
    wide = np.zeros((len(g), 8))
    wide[:, ::2] = g
    assert not wide[:, ::2].flags.c_contiguous
    assert f.run(wide[:, ::2], t).to_csv() == ref
    # Channels as names, indices (NumPy too), or any iterable.
    assert f.run(g, t, ["fused"] * len(t)).to_csv() == ref
    assert f.run(g, t, np.zeros(len(t), dtype=np.int64)).to_csv() == ref
    assert f.run(g, t, (c for c in ["fused"] * len(t))).to_csv() == ref
    with pytest.raises(ValueError, match=r"^channels row 0: True is not a channel name or index$"):
        f.run(g, t, [True] * len(t))
    with pytest.raises(ValueError, match=r"^channels row 3: channel 1: the filter has 1 channel\(s\) \['fused'\]$"):
        f.run(g, t, [0, 0, 0, 1] + [0] * (len(t) - 4))


# ---- item 6: gyro gaps and time jumps of the sample-by-sample filter --------

JUMP_SCRIPT = """
import time, adkit
f = adkit.Mekf(adkit.Scenario.paper())
f.tracker(0.5, [1, 0, 0, 0])
for call in ("advance", "tracker", "gyro"):
    t0 = time.perf_counter()
    try:
        if call == "advance":
            f.advance(1e15)
        elif call == "tracker":
            f.tracker(1e15, [1, 0, 0, 0])
        else:
            f.gyro(1e15, [0, 0, 0])
        print(call, "accepted")
    except ValueError as e:
        print(call, f"{time.perf_counter() - t0:.3f}", e)
print("time", f.time)
"""


def test_a_time_jump_is_refused_at_once_not_ground_through():
    # The old code ran advance(1e15) window by window (1e14 windows).
    p = run_python(JUMP_SCRIPT, timeout=60)
    assert p.returncode == 0, p.stderr
    lines = dict(line.split(" ", 1) for line in p.stdout.splitlines())
    for call in ("advance", "tracker"):
        seconds, message = lines[call].split(" ", 1)
        assert float(seconds) < 0.5
        prefix = {"advance": "advance to t = 1e15", "tracker": "tracker at t = 1e15"}[call]
        assert message == (
            f"{prefix}: t = 1e15 s would close 99999999999999 update windows (the open window ends at 10.5 s, every 10 s); "
            "one call closes at most Mekf.MAX_WINDOWS_PER_CALL = 100000, so t must be below 1000010.5 s: advance in steps"
        )
    seconds, message = lines["gyro"].split(" ", 1)
    assert message.startswith("gyro at t = 1e15: gap of ") and "the filter needs every gyro sample" in message
    # Nothing moved.
    assert lines["time"] == "0.5"


def test_the_window_bound_is_documented_and_allows_steps():
    assert adkit.Mekf.MAX_WINDOWS_PER_CALL == 100_000
    f = adkit.Mekf(adkit.Scenario.paper())
    f.tracker(0.5, [1, 0, 0, 0])
    f.gyro(0.75, [0, 0, 0])
    # Up to the bound in one call, then on in steps.
    last = f.advance(0.5 + 10 * adkit.Mekf.MAX_WINDOWS_PER_CALL)
    assert last["time_s"] == 0.5 + 10 * adkit.Mekf.MAX_WINDOWS_PER_CALL
    with pytest.raises(ValueError, match=r"^advance to t = 3000000.5: t = 3000000.5 s would close 200000 update windows"):
        f.advance(f.time + 10 * 2 * adkit.Mekf.MAX_WINDOWS_PER_CALL)
    assert f.advance(f.time + 10 * 1000)["time_s"] == 0.5 + 10 * (adkit.Mekf.MAX_WINDOWS_PER_CALL + 1000)


def test_a_gyro_gap_is_refused_as_adkit_filter_refuses_it(tmp_path, cli, repo):
    # adkit filter on gyro rows every 0.25 s with 25 s -> 30.25 s missing.
    gyro = tmp_path / "gyro.csv"
    times = [0.25 * k for k in range(1, 101)] + [0.25 * k for k in range(121, 241)]
    gyro.write_text(GYRO_HEADER + "\n" + "".join(f"{x},0,0,0\n" for x in times))
    tracker = tmp_path / "tracker.csv"
    tracker.write_text(TRACKER_HEADER + "\n" + "".join(f"{0.5 * k},fused,1,0,0,0\n" for k in range(1, 120)))
    cli_message = cli.error("filter", "--gyro", gyro, "--tracker", tracker)
    assert re.match(r"^\S+gyro\.csv:\d+: gap of 5\.250 s", cli_message), cli_message
    wording = cli_message[cli_message.index("gap of"):]

    f = adkit.Mekf(adkit.Scenario.paper())
    f.gyro(times[0], [0, 0, 0])
    f.tracker(0.5, [1, 0, 0, 0])
    for x in times[1:100]:
        f.gyro(x, [0, 0, 0])
    before = (f.time, f.attitude.copy())
    with pytest.raises(ValueError) as info:
        f.gyro(30.25, [0, 0, 0])
    assert str(info.value) == f"gyro at t = 30.25: {wording}; a gap cannot be filled in afterwards: start a new Mekf"
    assert (f.time, list(f.attitude)) == (before[0], list(before[1]))
    # Within 2.5 periods is no gap.
    assert f.gyro(25.5, [0, 0, 0]) is None
    # The first gyro sample after the filter initialised from a tracker
    # sample comes within 2.5 periods of it, too.
    g = adkit.Mekf(adkit.Scenario.paper())
    g.tracker(0.5, [1, 0, 0, 0])
    with pytest.raises(ValueError, match=r"^gyro at t = 5: gap of 4\.500 s in the gyro data after the filter's time 0\.5 s"):
        g.gyro(5.0, [0, 0, 0])
    assert g.gyro(0.75, [0, 0, 0]) is None


# ---- items 9 and 19: empty and missing arrays --------------------------------


def test_an_empty_gyro_array_is_refused_as_adkit_filter_refuses_it(tmp_path, cli, repo):
    d = repo / "examples" / "filter"
    empty = tmp_path / "gyro.csv"
    empty.write_text(GYRO_HEADER + "\n")
    assert cli.error("filter", "--gyro", empty, "--tracker", d / "tracker.csv", "--scenario", d / "scenario.toml").endswith("gyro.csv: no samples")
    _, t = at_rest(2400, 1200)
    f = adkit.Mekf(adkit.Scenario.paper())
    # The old code ran a pure propagation and returned 59 update epochs.
    for g in (np.empty((0, 4)), np.array([]), []):
        with pytest.raises(ValueError) as info:
            f.run(g, t)
        assert str(info.value) == "gyro: no samples (the array is empty); the filter needs gyro samples over the whole span of the tracker data"


def test_empty_and_missing_arrays_say_what_is_wrong(tmp_path, cli, repo):
    d = repo / "examples" / "filter"
    empty = tmp_path / "tracker.csv"
    empty.write_text(TRACKER_HEADER + "\n")
    assert cli.error("filter", "--gyro", d / "gyro.csv", "--tracker", empty, "--scenario", d / "scenario.toml").endswith("tracker.csv: no samples")
    g, t = at_rest(2400, 1200)
    f = adkit.Mekf(adkit.Scenario.paper())
    with pytest.raises(ValueError) as info:
        f.run(g, np.empty((0, 5)))
    assert str(info.value) == "tracker: no samples (the array is empty); the filter needs at least one tracker sample to initialise"
    with pytest.raises(ValueError) as info:
        f.run(None, t)
    assert str(info.value) == "gyro: expected an N×4 float array [t, wx, wy, wz], got None"
    with pytest.raises(ValueError) as info:
        f.run(g, None)
    assert str(info.value) == "tracker: expected an N×5 float array [t, qw, qx, qy, qz], got None"


# ---- item 15: user strings in messages ----------------------------------------


def test_clean_escapes_control_characters_and_cuts_long_strings():
    clean = adkit._adkit._clean
    assert clean("orbit.altitude_km") == "orbit.altitude_km"
    assert clean("a\nb\rc\td\x07e\x7f\u2028") == "a\\nb\\rc\\td\\u{7}e\\u{7f}\\u{2028}"
    assert clean("x" * 200) == "x" * 200
    assert clean("x" * 250) == "x" * 200 + "… (50 more characters)"
    assert clean("\n" * 150) == "\\n" * 100 + "… (50 more characters)"


def test_user_strings_in_scenario_messages_are_escaped_and_shortened(tmp_path):
    s = adkit.Scenario.paper()
    with pytest.raises(adkit.ScenarioError) as info:
        s.with_(**{"orbit.alt\nitude_km": 700})
    e = info.value
    assert "\n" not in str(e) and 'key "orbit.alt\\nitude_km" holds a control character' in str(e)
    assert e.key_path == "orbit.alt\nitude_km"
    with pytest.raises(adkit.ScenarioError) as info:
        s.with_(**{"x" * 1000: 1})
    # The library cuts a --set after 200 characters, with its length.
    assert len(str(info.value)) < 1000 and "x" * 200 + "... (1240 characters)" in str(info.value)
    with pytest.raises(adkit.ScenarioError) as info:
        s.with_(**{"filter.measurement": "y" * 300})
    # Every place the value shows is cut (by the library or the binding).
    assert "y" * 250 not in str(info.value) and len(str(info.value)) < 600
    assert info.value.value == "y" * 300  # the attribute keeps the value as given
    # A value with control characters goes as a one-line TOML string.
    with pytest.raises(adkit.ScenarioError) as info:
        s.with_(**{"orbit.altitude_km": "7\n00"})
    assert "\n" not in str(info.value) and str(info.value).startswith('--set orbit.altitude_km="7\\n00": ')
    with pytest.raises(adkit.ScenarioError) as info:
        adkit.Scenario.from_toml("name = \n", origin="my\nfile.toml")
    assert str(info.value).startswith("my\\nfile.toml:1:")
    with pytest.raises(OSError) as info:
        adkit.Scenario.load(tmp_path / ("no\nsuch" + "z" * 300 + ".toml"))
    # The library shows a long path by its end (the file's name).
    assert "\n" not in str(info.value) and str(info.value).startswith("cannot read scenario file ...")
    # A file whose name holds a newline, where the report would go.
    target = tmp_path / "out\nput"
    target.write_text("")
    with pytest.raises(OSError) as info:
        adkit.report(s, target)
    assert "\n" not in str(info.value) and "out\\nput exists and is not a folder" in str(info.value)


def test_channel_names_in_messages_are_escaped_and_shortened():
    g, t = at_rest(2400, 1200)
    f = adkit.Mekf(adkit.Scenario.paper())
    with pytest.raises(ValueError) as info:
        f.run(g, t, ["fused"] * 10 + ["S\nT1"] * (len(t) - 10))
    assert str(info.value).startswith('tracker row 10: tracker "S\\nT1" is not a channel of the filter')
    with pytest.raises(ValueError) as info:
        f.run(g, t, ["q" * 500] * len(t))
    # The library cuts a user string in its messages after 40 characters.
    assert str(info.value).startswith('tracker row 0: tracker "' + "q" * 40 + '"... (500 characters) is not a channel')
    with pytest.raises(ValueError) as info:
        f.tracker(0.5, [1, 0, 0, 0], channel="S\nT" * 100)
    assert "\n" not in str(info.value) and re.search(r'^channel "(S\\nT){50}… \(150 more characters\)" is not a channel', str(info.value))
