#!/usr/bin/env python3
"""A straightforward NumPy implementation of adkit's transient covariance
analysis for the paper's two cases (no-gap, lunar-gap: both trackers blind
twice per orbit for 12.5 min), written from docs/covariance.md: the filter
covariance, the true-error (consider) covariance with the unestimated
tracker bias, and the error budget by source, window by window over 30
orbits, with the window-averaged measurement as an augmented linear map.

It prints the numbers `adkit covariance --json` prints (3-sigma attitude in
arcsec, drift in deg/h, the last-orbit peaks and the budget) and its run
time. With `--compare FILE` (the output of `adkit covariance --json`) it
prints the largest relative difference instead of failing silently:

    adkit covariance --json > /tmp/cov.json
    python3 tools/numpy_reference/covariance_reference.py --compare /tmp/cov.json
"""

import argparse
import json
import math
import time

import numpy as np

# The paper's inputs (the embedded default scenario), SI, 1-sigma.
MU_KM3_S2 = 398600.4418
R_EARTH_KM = 6378.137
ALT_KM = 685.0
ARCSEC = math.pi / 180.0 / 3600.0
DEG = math.pi / 180.0
ARW = 5.8903e-6 / 3.0 * DEG  # rad/sqrt(s)
RRW = 2.5305e-8 / 3.0 * DEG  # rad/sqrt(s^3)
BIAS0 = 0.1 / 3.0 * DEG / 3600.0  # rad/s
ATT0 = 30.0 / 3.0 * ARCSEC
NEA = 15.0 / 3.0 * ARCSEC
TRACKER_BIAS = 10.0 / 3.0 * ARCSEC
SAMPLE_S = 0.5
UPDATE_S = 10.0
ORBITS = 30.0
GAP_S = 12.5 * 60.0

N = math.sqrt(MU_KM3_S2 / (R_EARTH_KM + ALT_KM) ** 3)
PERIOD = 2.0 * math.pi / N
OMEGA = np.array([0.0, -N, 0.0])


def skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def transition(t):
    w = np.linalg.norm(OMEGA)
    k = skew(OMEGA)
    k2 = k @ k
    x = w * t
    if x < 0.05:
        x2 = x * x
        a = t * (1 - x2 / 6 * (1 - x2 / 20 * (1 - x2 / 42)))
        b = t * t * (0.5 - x2 / 24 * (1 - x2 / 30 * (1 - x2 / 56)))
        c = t**3 * (1 / 6 - x2 / 120 * (1 - x2 / 42 * (1 - x2 / 72)))
    else:
        a, b, c = math.sin(x) / w, (1 - math.cos(x)) / w**2, (x - math.sin(x)) / w**3
    phi = np.eye(6)
    phi[:3, :3] = np.eye(3) - a * k + b * k2
    phi[:3, 3:] = -(t * np.eye(3) - b * k + c * k2)
    return phi


def process_noise(t, arw, rrw):
    w = np.linalg.norm(OMEGA)
    k = skew(OMEGA)
    k2 = k @ k
    x = w * t
    if x < 0.05:
        x2 = x * x
        g = t**5 * (1 / 60 - x2 / 2520 + x2 * x2 / 181440)
        h1 = t**3 * (1 / 6 - x2 / 120 + x2 * x2 / 5040)
        h2 = t**4 * (1 / 24 - x2 / 720 + x2 * x2 / 40320)
    else:
        g = (x**3 - 6 * x + 6 * math.sin(x)) / (3 * w**5)
        h1 = (x - math.sin(x)) / w**3
        h2 = (0.5 * x * x + math.cos(x) - 1) / w**4
    v2, u2 = arw * arw, rrw * rrw
    q = np.zeros((6, 6))
    q[:3, :3] = np.eye(3) * (v2 * t + u2 * t**3 / 3) + k2 * (u2 * g)
    q12 = -(np.eye(3) * (t * t / 2) - k * h1 + k2 * h2) * u2
    q[:3, 3:] = q12
    q[3:, :3] = q12.T
    q[3:, 3:] = np.eye(3) * u2 * t
    return q


def window_map(nx, sampled):
    """Augmented map of one window for the state [x (nx), s (3)]: Y = B Z B^T
    + sum of Q by source (ARW, RRW, tracker noise). `sampled`: whether the
    window has its samples. nx = 9 for the truth (tracker bias states)."""
    n = nx + (3 if sampled else 0)
    a = np.eye(n)
    q = [np.zeros((n, n)) for _ in range(3)]
    n_s = round(UPDATE_S / SAMPLE_S)
    dt = SAMPLE_S
    m_row = np.zeros((3, nx))
    m_row[:, :3] = np.eye(3)
    if nx > 6:
        m_row[:, 6:9] = np.eye(3)
    for _ in range(n_s):
        pa = np.eye(n)
        pa[:6, :6] = transition(dt)
        a = pa @ a
        for k, (arw, rrw) in enumerate([(ARW, 0.0), (0.0, RRW)]):
            q[k] = pa @ q[k] @ pa.T
            q[k][:6, :6] += process_noise(dt, arw, rrw)
        q[2] = pa @ q[2] @ pa.T
        if sampled:
            sa = np.eye(n)
            sa[nx:, :nx] = m_row
            a = sa @ a
            q = [sa @ qk @ sa.T for qk in q]
            q[2][nx:, nx:] += np.eye(3) * NEA**2
    b = a[:, :nx]
    return b, q


def outages(duration):
    out = []
    for k in range(int(math.ceil(duration / PERIOD)) + 1):
        for j in range(2):
            t0 = k * PERIOD + j * PERIOD / 2
            if t0 < duration:
                out.append((t0, min(t0 + GAP_S, duration)))
    return out


def run_case(gaps):
    duration = ORBITS * PERIOD
    n_windows = int(math.floor(duration / UPDATE_S + 1e-9))
    outs = outages(duration) if gaps else []

    def window_sampled(t0):
        n_s = round(UPDATE_S / SAMPLE_S)
        return all(
            not any(s <= t0 + i * SAMPLE_S < e for s, e in outs) for i in range(1, n_s + 1)
        )

    maps = {True: (window_map(6, True), window_map(9, True)), False: (window_map(6, False), window_map(9, False))}
    p = np.diag([ATT0**2] * 3 + [BIAS0**2] * 3)
    # Truth passes: total, then each source alone (noise index or initial block).
    def init(src):
        z = np.zeros((9, 9))
        if src in ("total", "initial_attitude"):
            z[:3, :3] = np.eye(3) * ATT0**2
        if src in ("total", "initial_bias"):
            z[3:6, 3:6] = np.eye(3) * BIAS0**2
        if src in ("total", "tracker_bias"):
            z[6:9, 6:9] = np.eye(3) * TRACKER_BIAS**2
        return z

    noise_of = {"total": [0, 1, 2], "tracker_noise": [2], "angle_random_walk": [0], "rate_random_walk": [1]}
    sources = ["total", "tracker_noise", "tracker_bias", "angle_random_walk", "rate_random_walk", "initial_attitude", "initial_bias"]
    zs = {s: init(s) for s in sources}
    peak_start = max(n_windows * UPDATE_S - PERIOD, 0.0)
    peak_f = np.zeros(6)
    peak_t = np.zeros(6)
    for w in range(n_windows):
        t0 = w * UPDATE_S
        sampled = window_sampled(t0)
        (bf, qf), (bt, qt) = maps[sampled]
        y = bf @ p @ bf.T + sum(qf)
        if sampled:
            k = y[:6, 6:] @ np.linalg.inv(y[6:, 6:])
            tf = np.hstack([np.eye(6), -k])
            p = tf @ y @ tf.T
            kt = np.zeros((9, 3))
            kt[:6] = k
            tt = np.hstack([np.eye(9), -kt])
        else:
            p = y[:6, :6]
            tt = None
        p = 0.5 * (p + p.T)
        for s in sources:
            yt = bt @ zs[s] @ bt.T + sum(qt[i] for i in noise_of.get(s, []))
            if s == "total" and t0 + UPDATE_S > peak_start:
                peak_t = np.maximum(peak_t, np.sqrt(np.diag(yt)[:6]))
                peak_f = np.maximum(peak_f, np.sqrt(np.diag(y)[:6]))
            z = tt @ yt @ tt.T if tt is not None else yt[:9, :9]
            zs[s] = 0.5 * (z + z.T)
    final_t = np.sqrt(np.diag(zs["total"])[:6])
    final_f = np.sqrt(np.diag(p)[:6])
    budget = {s: np.diag(zs[s])[:6] for s in sources if s != "total"}
    return final_t, final_f, peak_t, peak_f, budget


def att_drift(sig):
    return list(3 * sig[:3] / ARCSEC), list(3 * sig[3:] / DEG * 3600.0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--compare", help="adkit covariance --json output to compare with")
    args = ap.parse_args()
    start = time.perf_counter()
    cases = {}
    for name, gaps in [("no-gap", False), ("lunar-gap", True)]:
        ft, ff, pt, pf, budget = run_case(gaps)
        att, drift = att_drift(ft)
        patt, pdrift = att_drift(pt)
        fatt, fdrift = att_drift(ff)
        fpatt, fpdrift = att_drift(pf)
        cases[name] = {
            "attitude_3sigma_arcsec": att,
            "drift_3sigma_deg_per_hr": drift,
            "peak_attitude_3sigma_arcsec": patt,
            "peak_drift_3sigma_deg_per_hr": pdrift,
            "filter_attitude_3sigma_arcsec": fatt,
            "filter_drift_3sigma_deg_per_hr": fdrift,
            "filter_peak_attitude_3sigma_arcsec": fpatt,
            "filter_peak_drift_3sigma_deg_per_hr": fpdrift,
            "budget": {
                s: dict(zip(["attitude_3sigma_arcsec", "drift_3sigma_deg_per_hr"], att_drift(np.sqrt(np.maximum(v, 0)))))
                for s, v in budget.items()
            },
        }
    elapsed = time.perf_counter() - start
    print(json.dumps({"cases": cases, "elapsed_s": elapsed}, indent=1))
    if args.compare:
        with open(args.compare) as f:
            ref = {c["name"]: c for c in json.load(f)["cases"]}
        worst = 0.0
        for name, c in cases.items():
            for key, val in c.items():
                pairs = []
                if key == "budget":
                    for s, v in val.items():
                        for kk in v:
                            pairs += zip(v[kk], ref[name]["budget"][s][kk], [True] * 3)
                else:
                    pairs += zip(val, ref[name][key], [False] * 3)
                for a, b, is_budget in pairs:
                    # Budget shares: relative to the total of their state.
                    scale = abs(b) if not is_budget else max(abs(b), 1e-300)
                    if is_budget and abs(b) < 1e-6 * max(ref[name]["attitude_3sigma_arcsec"]):
                        continue
                    worst = max(worst, abs(a - b) / scale)
        print(f"largest relative difference from adkit: {worst:.2e}")
        print(f"numpy reference run time: {elapsed:.2f} s")


if __name__ == "__main__":
    main()
