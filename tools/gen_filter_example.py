#!/usr/bin/env python3
"""Writes the `adkit filter` example: recorded gyro and tracker data with an
independently known truth (examples/filter/{gyro,tracker,truth}.csv).

Pure Python 3, no numpy; reproducible (random.Random(7)). Run from the
repository root:

    python3 tools/gen_filter_example.py

Truth (conventions: Hamilton quaternions, q = q_eci_from_body, scalar first;
body rate in body axes):
  * 10 minutes of LVLH-like motion: constant body rate
    w = [0, -1.0664e-3, 0] rad/s from a non-trivial initial attitude q0, so
    q(t) = q0 * exp(w t / 2) exactly;
  * a constant gyro bias of [2.0, -1.5, 1.0] deg/h.
Gyro: every 0.25 s (t = 0.25 ... 600 s), the average body rate over the
preceding 0.25 s (= w, the rate being constant) plus the bias plus white
noise of angle random walk sigma_v = 5e-6 rad/sqrt(s) (1 sigma; per-sample
sigma = sigma_v / sqrt(0.25 s) = 1e-5 rad/s per axis); no rate random walk.
Tracker: a fused body attitude every 0.5 s (nominal t = 0.5 ... 600 s),
each timestamp jittered uniformly by +-2 ms (the sample is taken at the
jittered time: the quaternion is the truth at the written timestamp), times
isotropic 5 arcsec (1 sigma per axis) noise, q_meas = q_true(t) * exp(nu/2);
no tracker bias; no rows at all from 200 s to 260 s (an outage).
"""

import math
import os
import random

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "examples", "filter")

DURATION_S = 600.0
GYRO_DT_S = 0.25
TRACKER_DT_S = 0.5
JITTER_S = 0.002
OUTAGE_S = (200.0, 260.0)
OMEGA = (0.0, -1.0664e-3, 0.0)  # rad/s, body axes
DEG_PER_HR = math.pi / 180.0 / 3600.0  # rad/s per deg/h
ARCSEC = math.pi / 180.0 / 3600.0  # rad per arcsec
BIAS_DEG_PER_HR = (2.0, -1.5, 1.0)
BIAS = tuple(b * DEG_PER_HR for b in BIAS_DEG_PER_HR)
ARW = 5e-6  # rad/sqrt(s), 1 sigma
NEA = 5.0 * ARCSEC  # rad, 1 sigma per axis


def qmul(a, b):
    """Hamilton product, [w, x, y, z]."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def qexp(v):
    """The rotation by rotation vector v: [cos(|v|/2), v/|v| sin(|v|/2)]."""
    a = math.sqrt(sum(c * c for c in v))
    if a == 0.0:
        return (1.0, 0.0, 0.0, 0.0)
    s = math.sin(a / 2) / a
    return (math.cos(a / 2), v[0] * s, v[1] * s, v[2] * s)


def qnorm(q):
    n = math.sqrt(sum(c * c for c in q))
    return tuple(c / n for c in q)


# A non-trivial initial attitude: 2.1 rad about (0.3, -0.5, 0.8).
_axis = (0.3, -0.5, 0.8)
_n = math.sqrt(sum(c * c for c in _axis))
Q0 = qexp(tuple(2.1 * c / _n for c in _axis))


def truth(t):
    return qnorm(qmul(Q0, qexp(tuple(w * t for w in OMEGA))))


def fmt(x):
    return "%.15g" % x


def main():
    rng = random.Random(7)
    os.makedirs(OUT, exist_ok=True)

    n_gyro = int(round(DURATION_S / GYRO_DT_S))
    sigma_gyro = ARW / math.sqrt(GYRO_DT_S)
    with open(os.path.join(OUT, "gyro.csv"), "w") as f:
        f.write("# adkit filter example (tools/gen_filter_example.py): average body rate\n")
        f.write("# over the preceding 0.25 s + bias [2, -1.5, 1] deg/h + ARW 5e-6 rad/sqrt(s).\n")
        f.write("time_s,wx_rad_per_s,wy_rad_per_s,wz_rad_per_s\n")
        for k in range(1, n_gyro + 1):
            t = k * GYRO_DT_S
            w = [OMEGA[i] + BIAS[i] + rng.gauss(0.0, sigma_gyro) for i in range(3)]
            f.write(",".join([fmt(t)] + [fmt(x) for x in w]) + "\n")

    n_tracker = int(round(DURATION_S / TRACKER_DT_S))
    rows = 0
    with open(os.path.join(OUT, "tracker.csv"), "w") as f:
        f.write("# adkit filter example (tools/gen_filter_example.py): fused body attitude\n")
        f.write("# q_eci_from_body, 5 arcsec (1 sigma) isotropic noise, timestamps jittered\n")
        f.write("# by +-2 ms, no rows from 200 s to 260 s.\n")
        f.write("time_s,tracker,qw,qx,qy,qz\n")
        for j in range(1, n_tracker + 1):
            # Draw for every nominal sample, so the outage does not shift the stream.
            # Rounded to the microsecond written, so the truth is at the written time.
            t = round(j * TRACKER_DT_S + rng.uniform(-JITTER_S, JITTER_S), 6)
            nu = tuple(rng.gauss(0.0, NEA) for _ in range(3))
            if OUTAGE_S[0] <= t <= OUTAGE_S[1]:
                continue
            q = qnorm(qmul(truth(t), qexp(nu)))
            f.write("%.6f,fused" % t)
            f.write("," + ",".join(fmt(c) for c in q) + "\n")
            rows += 1

    with open(os.path.join(OUT, "truth.csv"), "w") as f:
        f.write("# adkit filter example (tools/gen_filter_example.py): the truth.\n")
        f.write("# q_eci_from_body = q0 * exp(w t / 2), w = [0, -1.0664e-3, 0] rad/s; constant bias.\n")
        f.write("time_s,qw,qx,qy,qz,bias_x_deg_per_hr,bias_y_deg_per_hr,bias_z_deg_per_hr\n")
        for k in range(0, n_gyro + 1):
            t = k * GYRO_DT_S
            q = truth(t)
            f.write(",".join([fmt(t)] + [fmt(c) for c in q] + [fmt(b) for b in BIAS_DEG_PER_HR]) + "\n")

    print("wrote %s: %d gyro rows, %d tracker rows, %d truth rows" % (os.path.normpath(OUT), n_gyro, rows, n_gyro + 1))


if __name__ == "__main__":
    main()
