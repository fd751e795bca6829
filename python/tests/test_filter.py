"""The filter object: the replay gives the estimates of `adkit filter` on
the shipped example; bad arrays name the argument and the row."""

import numpy as np
import pytest

import adkit


def read_csv(path):
    """The rows of a measurement CSV (comment lines skipped) as a header
    and a list of string rows."""
    lines = [line for line in path.read_text().splitlines() if line and not line.startswith("#")]
    return lines[0].split(","), [line.split(",") for line in lines[1:]]


@pytest.fixture(scope="module")
def example(repo):
    d = repo / "examples" / "filter"
    _, gyro = read_csv(d / "gyro.csv")
    _, tracker = read_csv(d / "tracker.csv")
    g = np.array([[float(x) for x in r] for r in gyro])
    t = np.array([[float(r[0])] + [float(x) for x in r[2:]] for r in tracker])
    channels = [r[1] for r in tracker]
    return d, adkit.Scenario.load(d / "scenario.toml"), g, t, channels


def test_replay_equals_adkit_filter(cli, example):
    d, s, g, t, channels = example
    csv = cli.run("filter", "--gyro", d / "gyro.csv", "--tracker", d / "tracker.csv", "--scenario", d / "scenario.toml").stdout
    run = adkit.Mekf(s).run(g, t, channels)
    assert run.to_csv() == csv  # every printed digit
    # And the arrays are the numbers behind it.
    est = np.genfromtxt(csv.splitlines(), delimiter=",", names=True, dtype=None, encoding="utf-8")
    assert len(run) == len(est)
    assert np.allclose(run.time_s, est["time_s"], atol=5e-7, rtol=0)
    q = np.column_stack([est[c] for c in ("qw", "qx", "qy", "qz")])
    assert np.allclose(run.q_eci_from_body, q, atol=5e-13, rtol=0)
    sig = np.degrees(3 * run.attitude_sigma_rad) * 3600
    assert np.allclose(sig[:, 0], est["attitude_roll_3sigma_arcsec"], atol=5e-5, rtol=0)
    bias = np.degrees(run.bias_rad_per_s) * 3600
    assert np.allclose(bias[:, 1], est["bias_y_deg_per_hr"], atol=5e-7, rtol=0)
    # Without channel names every row goes to the first channel ("fused").
    assert adkit.Mekf(s).run(g, t).to_csv() == csv


def test_sample_by_sample(example):
    _, s, g, t, _ = example
    f = adkit.Mekf(s)
    assert f.channels == ["fused"] and not f.initialised
    gi = ti = 0
    updates = []
    e = None
    while gi < len(g) and g[gi, 0] < 120:
        if ti < len(t) and t[ti, 0] < g[gi, 0]:
            e = f.tracker(t[ti, 0], t[ti, 1:])
            ti += 1
        else:
            e = f.gyro(g[gi, 0], g[gi, 1:])
            gi += 1
        if e is not None:
            updates.append(e)
    assert f.initialised and len(updates) == 11  # windows end at 10.5 s, ..., 110.5 s
    assert f.attitude.shape == (4,) and abs(np.linalg.norm(f.attitude) - 1) < 1e-12
    assert f.bias.shape == (3,)
    p = f.covariance
    assert p.shape == (6, 6) and np.allclose(p, p.T) and np.all(np.linalg.eigvalsh(p) > 0)
    last = updates[-1]
    assert set(last) >= {"time_s", "q_eci_from_body", "bias_rad_per_s", "attitude_sigma_rad", "channels_used"}
    # The truth's bias is [2, -1.5, 1] deg/h: the estimate is on its way.
    assert np.degrees(f.bias[1]) * 3600 < 0
    with pytest.raises(ValueError, match="time went backwards"):
        f.gyro(1.0, [0, 0, 0])
    with pytest.raises(ValueError, match='channel "ST7" is not a channel'):
        f.tracker(200.0, [1, 0, 0, 0], channel="ST7")
    with pytest.raises(ValueError, match=r"quaternion norm 2.000000 is not 1"):
        f.tracker(200.0, [2, 0, 0, 0])


def test_bad_arrays_name_the_argument_and_row(example):
    _, s, g, t, _ = example
    f = adkit.Mekf(s)
    with pytest.raises(ValueError, match=r"^gyro: expected an N×4 array \[t, wx, wy, wz\]; got shape \[10, 3\]"):
        f.run(g[:10, :3], t)
    with pytest.raises(ValueError, match=r"^tracker: expected an N×5 array"):
        f.run(g, t[:, 0])
    bad = g.copy()
    bad[5, 2] = np.nan
    with pytest.raises(ValueError, match=r"^gyro row 5: wy_rad_per_s = NaN is not finite"):
        f.run(bad, t)
    bad = g.copy()
    bad[7, 0] = bad[6, 0]
    with pytest.raises(ValueError, match=r"^gyro row 7: time_s = .* is not after the previous row"):
        f.run(bad, t)
    bad = t.copy()
    bad[3, 0] = 0.1
    with pytest.raises(ValueError, match=r"^tracker row 3: time_s = 0.1 is not after"):
        f.run(g, bad)
    bad = t.copy()
    bad[4, 1:] *= 1.01
    with pytest.raises(ValueError, match=r"^tracker row 4: quaternion norm 1.010000 is not 1"):
        f.run(g, bad)
    bad = g.copy()
    bad[9, 1] = 1.0
    with pytest.raises(ValueError, match=r"^gyro row 9: rate magnitude 57.29"):
        f.run(bad, t)
    with pytest.raises(ValueError, match=r"^tracker row 0: tracker \"ST1\" is not a channel of the filter"):
        f.run(g, t, ["ST1"] * len(t))
    with pytest.raises(ValueError, match=r"^channels: 3 names for"):
        f.run(g, t, ["fused"] * 3)
    with pytest.raises(ValueError, match=r"^gyro: not a numeric array"):
        f.run([[0, "a", 0, 0]], t)
    gap = np.delete(g, range(100, 120), axis=0)
    with pytest.raises(ValueError, match=r"^gyro row 100: gap of 5.250 s in the gyro data"):
        f.run(gap, t)


def test_sample_by_sample_with_carried_states(example):
    # A scenario that carries the gyro scale factor: the sample-by-sample
    # filter flies the carried-state filter (it was refused before the
    # filters merged), with the carried states' prior from the truth, and
    # their 1σ shrinks below it as the data come in.
    d, s0, g, t, channels = example
    s = s0.with_({"gyro.scale_factor_ppm_3sigma": 100, "filter.estimate.gyro_scale_factor": "estimate"})
    f = adkit.Mekf(s)
    names = f.state_names
    assert names[:6] == ["attitude_x", "attitude_y", "attitude_z", "gyro_bias_x", "gyro_bias_y", "gyro_bias_z"]
    assert names[6:9] == ["gyro_scale_factor_x", "gyro_scale_factor_y", "gyro_scale_factor_z"]
    n = len(names)
    assert f.covariance.shape == (n, n)
    assert adkit.Mekf(s0).state_names == names[:6]
    gi = ti = 0
    updates = []
    while gi < len(g) and g[gi, 0] < 300:
        if ti < len(t) and t[ti, 0] < g[gi, 0]:
            e = f.tracker(t[ti, 0], t[ti, 1:], channels[ti])
            ti += 1
        else:
            e = f.gyro(g[gi, 0], g[gi, 1:])
            gi += 1
        if e is not None:
            updates.append(e)
    assert len(updates) >= 20
    prior = 100e-6 / 3
    first = updates[0]["carried"]["gyro_scale_factor_x"][1]
    assert first <= prior * (1 + 1e-12)
    for e in updates:
        est, sigma = e["carried"]["gyro_scale_factor_x"]
        assert 0 < sigma <= prior * (1 + 1e-12)
    p = f.covariance
    assert np.allclose(p, p.T, rtol=0, atol=0) and np.all(np.linalg.eigvalsh(p[:9, :9]) > 0)
    assert f.state("gyro_scale_factor_y") == updates[-1]["carried"]["gyro_scale_factor_y"][0]
    assert f.state("gyro_bias_x") == f.bias[0]
    with pytest.raises(KeyError, match="no filter state"):
        f.state("nonsense")


def test_earth_and_sun_sensors_sample_by_sample(repo):
    # examples/kompsat: gyros with Earth horizon and fine sun sensors, no
    # star tracker. The filter takes direction samples (refused before the
    # filters merged); with no tracker it must be started. A nadir Earth
    # sensor (body axes, boresight +z) seeing the nadir where the estimate
    # predicts it leaves the attitude there and shrinks roll and pitch;
    # yaw, about the nadir, is not observed.
    s = adkit.Scenario.load(repo / "examples" / "kompsat" / "scenario.toml")
    f = adkit.Mekf(s)
    assert f.channels == []
    assert f.direction_channels == ["ES1", "ES2", "FSS1", "FSS2"]
    assert f.direction(0.5, [0.0, 0.0], [0.0, 0.0, 1.0]) is None
    assert f.discarded_samples == 1 and not f.initialised
    f.initialise(1.0, [1, 0, 0, 0])
    assert f.initialised
    p0 = np.diag(f.covariance).copy()
    updates = []
    for k in range(1, 161):  # 40 s of gyro at 4 Hz, ES1 at 1 Hz
        t = 1.0 + 0.25 * k
        e = f.gyro(t, [0.0, 0.0, 0.0])
        if e is not None:
            updates.append(e)
        if k % 4 == 0:
            e = f.direction(t, [0.0, 0.0], [0.0, 0.0, 1.0], channel="ES1")
            if e is not None:
                updates.append(e)
    f.advance(41.0)
    assert len(updates) >= 3
    p = np.diag(f.covariance)
    assert p[0] < 1e-2 * p0[0] and p[1] < 1e-2 * p0[1]  # roll, pitch observed
    assert p[2] > 0.5 * p0[2]  # yaw, about the nadir: not
    assert np.allclose(f.attitude, [1, 0, 0, 0], atol=1e-12)
    with pytest.raises(ValueError, match='direction channel "ST1" is not a sensor'):
        f.direction(42.0, [0.0, 0.0], [0.0, 0.0, 1.0], channel="ST1")
    with pytest.raises(ValueError, match="ref_eci is zero"):
        f.direction(42.0, [0.0, 0.0], [0.0, 0.0, 0.0])
    # The paper's default has no such sensor.
    with pytest.raises(ValueError, match="no Earth horizon or sun sensor"):
        adkit.Mekf(adkit.Scenario.load(repo / "examples" / "paper" / "scenario.toml")).direction(
            1.0, [0.0, 0.0], [0.0, 0.0, 1.0]
        )
