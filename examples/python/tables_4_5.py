"""The paper's Tables 4-5 (3σ attitude and drift knowledge, without and
with the lunar gap) and Figure 4 (the attitude error's sawtooth through the
gaps), from the adkit Python package.

    pip install ./python            # once, from the repository root
    python examples/python/tables_4_5.py [--out fig4.png]

Figure 4 is drawn when matplotlib is installed (skipped otherwise).
"""

import argparse
import sys

import numpy as np

import adkit

# Rhee & Kim's published values, roll / pitch / yaw (docs/paper-reproduction.md).
PAPER = {
    "no-gap": {"attitude": (10.8, 10.4, 11.65), "drift": (0.012, 0.0044, 0.012)},
    "lunar-gap": {"attitude": (12, 11.8, 12), "drift": (0.0122, 0.005, 0.012)},
}


def fmt(values, digits):
    return " / ".join(f"{v:.{digits}f}" for v in values)


def tables(cov):
    """Table 4 is the no-gap case at the end of the run, Table 5 the
    lunar-gap case at its peak (largest a-priori over the last orbit)."""
    rows = []
    for table, name, when in (("Table 4", "no-gap", ""), ("Table 5", "lunar-gap", "peak_")):
        c = cov.case(name)
        rows.append(
            (
                f"{table} ({name}) attitude [arcsec]",
                fmt(PAPER[name]["attitude"], 2),
                fmt(c[f"{when}attitude_3sigma_arcsec"], 2),
                fmt(c["filter_attitude_3sigma_arcsec"], 2),
            )
        )
        rows.append(
            (
                f"{table} ({name}) drift [deg/h]",
                fmt(PAPER[name]["drift"], 4),
                fmt(c[f"{when}drift_3sigma_deg_per_hr"], 4),
                fmt(c["filter_drift_3sigma_deg_per_hr"], 4),
            )
        )
    head = ("3-sigma, roll / pitch / yaw", "paper", "adkit (true error)", "filter's own")
    widths = [max(len(r[i]) for r in rows + [head]) for i in range(4)]
    line = lambda r: "  ".join(x.ljust(w) for x, w in zip(r, widths))
    print(line(head))
    print("-" * len(line(head)))
    for r in rows:
        print(line(r))


def figure4(cov, period_s, out, orbits=2.0):
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: Figure 4 skipped (pip install matplotlib)")
        return
    c = cov.case("lunar-gap")
    t = c["time_s"]
    t0 = t[-1] - orbits * period_s
    keep = t >= t0
    # Prior and post interleaved: the sawtooth of the paper's figure.
    tt = np.repeat(t[keep], 2) / 60.0
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for i, axis in enumerate(adkit.AXES):
        y = np.column_stack(
            [c["true_prior_attitude_3sigma_arcsec"][keep, i], c["true_post_attitude_3sigma_arcsec"][keep, i]]
        ).reshape(-1)
        ax.plot(tt, y, label=axis, lw=0.9)
    ax.plot(t[keep] / 60.0, c["filter_post_attitude_3sigma_arcsec"][keep, 1], ":", label="filter's own (pitch, post)")
    for o in c["outages"]:
        if o["end_s"] > t0:
            ax.axvspan(max(o["start_s"], t0) / 60.0, o["end_s"] / 60.0, color="0.85", lw=0)
    ax.set(
        xlabel="time [min]",
        ylabel="attitude 3-sigma [arcsec]",
        title="Figure 4: attitude error, 3-sigma true error, lunar-gap (last 2 orbits)",
    )
    ax.legend(loc="upper right")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"Figure 4 written to {out}")


def main():
    ap = argparse.ArgumentParser(description="The paper's Tables 4-5 and Figure 4 from adkit.")
    ap.add_argument("--out", default="fig4_attitude_lunar-gap.png", help="Figure 4 file (PNG)")
    a = ap.parse_args()
    scenario = adkit.Scenario.paper()
    cov = adkit.covariance(scenario)
    tables(cov)
    figure4(cov, scenario.orbit_period_s, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
