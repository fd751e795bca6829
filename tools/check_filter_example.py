#!/usr/bin/env python3
"""Compares an `adkit filter` estimate with the example's known truth.

    python3 tools/check_filter_example.py ESTIMATE.csv [TRUTH.csv]

TRUTH defaults to examples/filter/truth.csv. Pure Python 3, independent of
adkit: the truth is interpolated to each update epoch by slerp (exact for
the example's constant body rate), the attitude error is the rotation
vector of q_true^-1 * q_est in body axes (estimate minus truth, roll, pitch,
yaw; conventions point 9), and the bias error is estimate minus truth.
Prints the final epoch's errors beside the filter's 3-sigma, and how many
epochs are within 3-sigma over the whole run.
"""

import bisect
import math
import os
import sys

RAD_TO_ARCSEC = 180.0 / math.pi * 3600.0


def read_csv(path):
    with open(path) as f:
        lines = [l.strip() for l in f if l.strip() and not l.lstrip().startswith("#")]
    header = lines[0].split(",")
    rows = []
    for l in lines[1:]:
        cells = l.split(",")
        rows.append({h: c for h, c in zip(header, cells)})
    return header, rows


def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def qconj(q):
    return (q[0], -q[1], -q[2], -q[3])


def slerp(a, b, u):
    d = sum(x * y for x, y in zip(a, b))
    if d < 0.0:
        b = tuple(-x for x in b)
        d = -d
    if d > 1.0 - 1e-15:
        q = tuple(x + u * (y - x) for x, y in zip(a, b))
    else:
        th = math.acos(d)
        s = math.sin(th)
        wa = math.sin((1.0 - u) * th) / s
        wb = math.sin(u * th) / s
        q = tuple(wa * x + wb * y for x, y in zip(a, b))
    n = math.sqrt(sum(x * x for x in q))
    return tuple(x / n for x in q)


def rotation_vector(q):
    """The exact rotation vector of q (shorter rotation), rad."""
    if q[0] < 0.0:
        q = tuple(-x for x in q)
    s = math.sqrt(q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    if s < 1e-300:
        return (0.0, 0.0, 0.0)
    angle = 2.0 * math.atan2(s, q[0])
    return tuple(angle * x / s for x in q[1:])


def main(argv):
    if len(argv) < 2:
        sys.exit(__doc__)
    est_path = argv[1]
    truth_path = argv[2] if len(argv) > 2 else os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "..", "examples", "filter", "truth.csv")
    _, est = read_csv(est_path)
    _, truth = read_csv(truth_path)
    tt = [float(r["time_s"]) for r in truth]
    tq = [tuple(float(r[k]) for k in ("qw", "qx", "qy", "qz")) for r in truth]
    tb = [tuple(float(r["bias_%s_deg_per_hr" % a]) for a in "xyz") for r in truth]

    def truth_at(t):
        i = bisect.bisect_right(tt, t)
        if i == 0 or i == len(tt):
            if abs(t - tt[min(i, len(tt) - 1)]) > 1e-9:
                sys.exit("estimate time %s is outside the truth (%s to %s s)" % (t, tt[0], tt[-1]))
            i = max(1, min(i, len(tt) - 1))
        u = (t - tt[i - 1]) / (tt[i] - tt[i - 1])
        b = tuple(x + u * (y - x) for x, y in zip(tb[i - 1], tb[i]))
        return slerp(tq[i - 1], tq[i], u), b

    axes = ("roll", "pitch", "yaw")
    n_in = [0] * 6
    results = []
    for r in est:
        t = float(r["time_s"])
        q_est = tuple(float(r[k]) for k in ("qw", "qx", "qy", "qz"))
        b_est = tuple(float(r["bias_%s_deg_per_hr" % a]) for a in "xyz")
        s_att = tuple(float(r["attitude_%s_3sigma_arcsec" % a]) for a in axes)
        s_b = tuple(float(r["bias_%s_3sigma_deg_per_hr" % a]) for a in "xyz")
        q_true, b_true = truth_at(t)
        e_att = tuple(x * RAD_TO_ARCSEC for x in rotation_vector(qmul(qconj(q_true), q_est)))
        e_b = tuple(x - y for x, y in zip(b_est, b_true))
        for i in range(3):
            n_in[i] += abs(e_att[i]) <= s_att[i]
            n_in[3 + i] += abs(e_b[i]) <= s_b[i]
        results.append((t, e_att, s_att, e_b, s_b, r["channels_used"]))

    t, e_att, s_att, e_b, s_b, used = results[-1]
    print("final update epoch t = %.6f s (channels used: %s)" % (t, used))
    print("  attitude error (estimate - truth), arcsec, vs filter 3-sigma:")
    for i, a in enumerate(axes):
        print("    %-5s %+8.3f   3-sigma %7.3f   %s" % (
            a, e_att[i], s_att[i], "within" if abs(e_att[i]) <= s_att[i] else "OUTSIDE"))
    print("    total %8.3f" % math.sqrt(sum(x * x for x in e_att)))
    print("  bias error (estimate - truth), deg/h, vs filter 3-sigma:")
    for i, a in enumerate("xyz"):
        print("    %-5s %+8.4f   3-sigma %7.4f   %s" % (
            a, e_b[i], s_b[i], "within" if abs(e_b[i]) <= s_b[i] else "OUTSIDE"))
    n = len(results)
    print("over all %d update epochs, within 3-sigma: attitude %s, bias %s (of %d each)" % (
        n, "/".join(str(x) for x in n_in[:3]), "/".join(str(x) for x in n_in[3:]), n))
    ok = all(abs(e_att[i]) <= s_att[i] and abs(e_b[i]) <= s_b[i] for i in range(3))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
