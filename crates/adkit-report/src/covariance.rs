//! Covariance tables (the paper's Tables 4-5), budget, JSON, CSV and Figures 4-5.

use adkit::covariance::estimate::StateUnit;
use adkit::covariance::{EpochVariances, EstimatedState, StateSigma, StateVariance};
use adkit::scenario::Scenario;
use adkit::units::{rad_per_s_to_deg_per_hr, rad_to_arcsec, ratio_to_ppm, S_PER_MIN};
use serde_json::{json, Value};

use crate::escape::file_part;
use crate::plot::{LinePlot, LineStyle, Series, Shade};
use crate::table::{csv_files, Table};
use crate::OutputFile;

/// Axis names, in state order.
pub const AXES: [&str; 3] = ["roll", "pitch", "yaw"];

pub use adkit::covariance::CaseResult as CovarianceCaseResult;

/// 3σ attitude in arcsec and drift in deg/h from 1σ state values.
pub fn att_drift_3sigma(sigma: &StateSigma) -> ([f64; 3], [f64; 3]) {
    (
        sigma.attitude_rad.map(|s| rad_to_arcsec(3.0 * s)),
        sigma
            .bias_rad_per_s
            .map(|s| rad_per_s_to_deg_per_hr(3.0 * s)),
    )
}

fn var_to_sigma(v: &StateVariance) -> StateSigma {
    StateSigma::from_array(v.to_array().map(|x| x.max(0.0).sqrt()))
}

/// The paper's Table 4/5 layout for one case, with the filter's belief and
/// the last-orbit peaks beside it.
pub fn case_table(c: &CovarianceCaseResult) -> Table {
    let (att, drift) = att_drift_3sigma(&c.result.final_true_sigma());
    let (patt, pdrift) = att_drift_3sigma(&c.result.peak_true_prior_sigma());
    let (fatt, fdrift) = att_drift_3sigma(&c.result.final_filter_sigma());
    let mut t = Table::new(
        format!("Case {}: 3-sigma errors (true error, end of run; peak = largest a-priori over the last orbit)", c.name),
        &["axis", "attitude [arcsec]", "drift [deg/h]", "peak attitude [arcsec]", "peak drift [deg/h]", "filter attitude [arcsec]", "filter drift [deg/h]"],
    );
    for i in 0..3 {
        t.row(vec![
            AXES[i].into(),
            format!("{:.2}", att[i]),
            format!("{:.4}", drift[i]),
            format!("{:.2}", patt[i]),
            format!("{:.4}", pdrift[i]),
            format!("{:.2}", fatt[i]),
            format!("{:.4}", fdrift[i]),
        ]);
    }
    t
}

/// Error budget: each source's 3σ contribution at the end of the run.
pub fn budget_table(c: &CovarianceCaseResult) -> Table {
    let mut t = Table::new(
        format!("Case {}: error budget at the end of the run (3-sigma; the variances add up to the total)", c.name),
        &["source", "roll [arcsec]", "pitch [arcsec]", "yaw [arcsec]", "roll [deg/h]", "pitch [deg/h]", "yaw [deg/h]"],
    );
    let mut rows: Vec<(String, StateVariance)> = c
        .result
        .budget
        .iter()
        .map(|(s, v)| (s.as_str().to_string(), *v))
        .collect();
    if let Some(e) = c.result.epochs.last() {
        rows.push(("total".into(), e.true_post));
    }
    for (name, v) in rows {
        let (a, d) = att_drift_3sigma(&var_to_sigma(&v));
        let mut row = vec![name];
        row.extend(a.iter().map(|x| format!("{x:.3}")));
        row.extend(d.iter().map(|x| format!("{x:.5}")));
        t.row(row);
    }
    if let Some(h) = harmonics(c) {
        for (name, (a, d)) in [
            ("tracker_harmonics: peak |mean|", h.peak_abs_mean),
            ("bound: peak |mean| + peak 3-sigma", h.bound),
        ] {
            let mut row = vec![name.to_string()];
            row.extend(a.iter().map(|x| format!("{x:.3}")));
            row.extend(d.iter().map(|x| format!("{x:.5}")));
            t.row(row);
        }
    }
    t
}

/// A carried state's unit at the output edge, and its 1σ there.
pub(crate) fn estimated_unit(s: &EstimatedState) -> (&'static str, fn(f64) -> f64) {
    match s.unit {
        StateUnit::Ratio => ("ppm", ratio_to_ppm),
        StateUnit::Radian => ("arcsec", rad_to_arcsec),
    }
}

/// The estimated and considered calibration states (`[filter.estimate]`):
/// prior, filter and true 3σ at the end of the run; none when every source
/// is ignored.
pub fn estimated_table(c: &CovarianceCaseResult) -> Option<Table> {
    if c.result.estimated.is_empty() {
        return None;
    }
    let mut t = Table::new(
        format!("Case {}: calibration states in the filter (3-sigma, end of run; tracker states in tracker axes)", c.name),
        &["state", "choice", "unit", "prior", "filter", "true"],
    );
    for s in &c.result.estimated {
        let (unit, f) = estimated_unit(s);
        t.row(vec![
            s.name.clone(),
            s.choice.as_str().into(),
            unit.into(),
            format!("{:.3}", f(3.0 * s.prior_sigma)),
            format!("{:.3}", f(3.0 * s.filter_sigma)),
            format!("{:.3}", f(3.0 * s.true_sigma)),
        ]);
    }
    Some(t)
}

/// How the harmonics' mean and the 3σ are combined, in words (the JSON's
/// `combined` and the docs).
pub const HARMONIC_BOUND_RULE: &str =
    "peak |mean| + peak 3-sigma, both a priori over the last orbit (an upper bound on the largest |mean| + 3-sigma)";

/// The harmonics' peak `|mean|` and the bound `peak |mean| + peak 3σ`
/// (attitude arcsec, drift deg/h), when the case has harmonics.
struct HarmonicRows {
    peak_abs_mean: ([f64; 3], [f64; 3]),
    bound: ([f64; 3], [f64; 3]),
}

fn harmonics(c: &CovarianceCaseResult) -> Option<HarmonicRows> {
    let m = c.result.mean_error.as_ref()?;
    let p = m.peak_abs_prior;
    let a = std::array::from_fn(|i| rad_to_arcsec(p[i]));
    let d = std::array::from_fn(|i| rad_per_s_to_deg_per_hr(p[i + 3]));
    let (sa, sd) = att_drift_3sigma(&c.result.peak_true_prior_sigma());
    Some(HarmonicRows {
        peak_abs_mean: (a, d),
        bound: (
            std::array::from_fn(|i| a[i] + sa[i]),
            std::array::from_fn(|i| d[i] + sd[i]),
        ),
    })
}

/// The header of a scenario with Earth and sun sensors: the measurement
/// line names them (and the trackers' fused or per-tracker channels only
/// when there are trackers).
fn two_axis_header(sc: &Scenario, header: String) -> String {
    let cs = &sc.covariance;
    let ta = &sc.two_axis;
    let names = |v: Vec<&str>| v.join(", ");
    let mut lines: Vec<String> = header.lines().map(str::to_string).collect();
    let trackers = if sc.trackers.is_empty() {
        "no star tracker".to_string()
    } else {
        format!("{} tracker(s)", sc.trackers.len())
    };
    let line = format!(
        "update every {} s, {}; Earth sensors: {}; sun sensors: {} (season {}, {} shadow); run {:.1} orbits ({:.2} min each)",
        cs.update_interval_s,
        trackers,
        names(ta.earth.iter().map(|e| e.name.as_str()).collect()),
        names(ta.sun.iter().map(|e| e.name.as_str()).collect()),
        sc.seasons[ta.season].name,
        if ta.eclipses {
            ta.shadow_model.as_str()
        } else {
            "no"
        },
        cs.duration_s / sc.orbit.period_s(),
        sc.orbit.period_s() / S_PER_MIN
    );
    if let Some(l) = lines.get_mut(2) {
        *l = line;
    }
    let mut out = lines.join("\n");
    out.push_str("\n\n");
    out
}

/// The whole text report of `adkit covariance`.
pub fn covariance_text(sc: &Scenario, cases: &[CovarianceCaseResult]) -> String {
    let cs = &sc.covariance;
    let mut s = format!(
        "Covariance analysis: {}\n{}\nupdate every {} s from {}-sample averages, {} measurement, run {:.1} orbits ({:.2} min each)\n\n",
        sc.name,
        crate::orbit_line(sc),
        cs.update_interval_s,
        match cs.measurement {
            adkit::scenario::MeasurementMode::Fused => (cs.update_interval_s / cs.fused.sample_period_s).round().to_string(),
            adkit::scenario::MeasurementMode::PerTracker => "per-tracker".into(),
        },
        match cs.measurement {
            adkit::scenario::MeasurementMode::Fused => "fused",
            adkit::scenario::MeasurementMode::PerTracker => "per-tracker",
        },
        cs.duration_s / sc.orbit.period_s(),
        sc.orbit.period_s() / S_PER_MIN
    );
    if sc.two_axis.any() {
        s = two_axis_header(sc, s);
    }
    for c in cases {
        s.push_str(&case_table(c).to_text());
        s.push('\n');
        s.push_str(&budget_table(c).to_text());
        s.push('\n');
        if let Some(t) = estimated_table(c) {
            s.push_str(&t.to_text());
            s.push('\n');
        }
    }
    for line in verdict_lines(sc, cases) {
        s.push_str(&line);
        s.push('\n');
    }
    s
}

/// The knowledge verdicts of `[requirements]` (attitude and drift per
/// axis, worst case) against these cases: the verdicts `adkit report`
/// tables ([`adkit::requirements::knowledge_verdicts`]), formatted as there.
fn knowledge_verdicts(
    sc: &Scenario,
    cases: &[CovarianceCaseResult],
) -> Vec<crate::report::Verdict> {
    adkit::requirements::knowledge_verdicts(&sc.requirements, cases)
        .iter()
        .map(crate::report::formatted)
        .collect()
}

/// One line per knowledge verdict, as `adkit keepout` prints its verdicts:
/// `roll attitude knowledge: at most 10.00 arcsec 3σ: PASS (worst 7.52 …
/// in lunar-gap; margin +2.48 …)`.
pub fn verdict_lines(sc: &Scenario, cases: &[CovarianceCaseResult]) -> Vec<String> {
    knowledge_verdicts(sc, cases)
        .iter()
        .map(|v| {
            format!(
                "{}: at most {}: {} (worst {} in {}; margin {})",
                v.requirement,
                v.required,
                if v.pass { "PASS" } else { "FAIL" },
                v.achieved,
                v.worst_case,
                v.margin
            )
        })
        .collect()
}

/// The JSON object of `adkit covariance --json`.
pub fn covariance_json(sc: &Scenario, cases: &[CovarianceCaseResult]) -> Value {
    let arr = cases
        .iter()
        .map(|c| {
            let (att, drift) = att_drift_3sigma(&c.result.final_true_sigma());
            let (patt, pdrift) = att_drift_3sigma(&c.result.peak_true_prior_sigma());
            let (fatt, fdrift) = att_drift_3sigma(&c.result.final_filter_sigma());
            let (fpatt, fpdrift) = att_drift_3sigma(&c.result.peak_filter_prior_sigma());
            let budget: serde_json::Map<String, Value> = c
                .result
                .budget
                .iter()
                .map(|(src, v)| {
                    let (a, d) = att_drift_3sigma(&var_to_sigma(v));
                    (src.as_str().to_string(), json!({"attitude_3sigma_arcsec": a, "drift_3sigma_deg_per_hr": d}))
                })
                .collect();
            let mut case = json!({
                "name": c.name,
                "attitude_3sigma_arcsec": att,
                "drift_3sigma_deg_per_hr": drift,
                "peak_attitude_3sigma_arcsec": patt,
                "peak_drift_3sigma_deg_per_hr": pdrift,
                "filter_attitude_3sigma_arcsec": fatt,
                "filter_drift_3sigma_deg_per_hr": fdrift,
                "filter_peak_attitude_3sigma_arcsec": fpatt,
                "filter_peak_drift_3sigma_deg_per_hr": fpdrift,
                "budget": budget,
                "outages": c.outages.iter().map(|o| json!({"start_s": o.start_s, "end_s": o.end_s})).collect::<Vec<_>>(),
                "epochs": c.result.epochs.len(),
            });
            if let Some(h) = harmonics(c) {
                case["tracker_harmonics"] = json!({
                    "peak_abs_mean_attitude_arcsec": h.peak_abs_mean.0,
                    "peak_abs_mean_drift_deg_per_hr": h.peak_abs_mean.1,
                    "bound_attitude_arcsec": h.bound.0,
                    "bound_drift_deg_per_hr": h.bound.1,
                    "combined": HARMONIC_BOUND_RULE,
                });
            }
            if !c.result.estimated.is_empty() {
                case["estimated_states"] = c
                    .result
                    .estimated
                    .iter()
                    .map(|s| {
                        let (unit, f) = estimated_unit(s);
                        let mut o = serde_json::Map::new();
                        o.insert("name".into(), json!(s.name));
                        o.insert("choice".into(), json!(s.choice.as_str()));
                        for (k, v) in [("prior", s.prior_sigma), ("filter", s.filter_sigma), ("true", s.true_sigma)] {
                            o.insert(format!("{k}_3sigma_{unit}"), json!(f(3.0 * v)));
                        }
                        Value::Object(o)
                    })
                    .collect();
            }
            case
        })
        .collect::<Vec<_>>();
    json!({
        "scenario": sc.name,
        "axes": AXES,
        "update_interval_s": sc.covariance.update_interval_s,
        "duration_s": sc.covariance.duration_s,
        "cases": arr,
        "verdicts": knowledge_verdicts(sc, cases).iter().map(crate::report::Verdict::to_json).collect::<Vec<_>>(),
    })
}

/// Time-series CSV of one case: 3σ per axis at every update epoch, and its
/// `.csv.json` metadata sidecar.
pub fn case_csv(c: &CovarianceCaseResult) -> [OutputFile; 2] {
    let e = &c.result.epochs;
    let t: Vec<f64> = e.iter().map(|x| x.t_s).collect();
    let mut header = vec!["time_s".to_string()];
    let mut cols: Vec<Vec<f64>> = Vec::new();
    let picks = EpochVariances::SETS;
    for (label, f) in picks {
        for (i, ax) in AXES.iter().enumerate() {
            header.push(format!("{label}_attitude_{ax}_3sigma_arcsec"));
            cols.push(
                e.iter()
                    .map(|x| rad_to_arcsec(3.0 * f(x)[i].max(0.0).sqrt()))
                    .collect(),
            );
        }
        for (i, ax) in AXES.iter().enumerate() {
            header.push(format!("{label}_drift_{ax}_3sigma_deg_per_hr"));
            cols.push(
                e.iter()
                    .map(|x| rad_per_s_to_deg_per_hr(3.0 * f(x)[i + 3].max(0.0).sqrt()))
                    .collect(),
            );
        }
    }
    let mut refs: Vec<&[f64]> = vec![&t];
    refs.extend(cols.iter().map(Vec::as_slice));
    csv_files(
        &format!("covariance_{}.csv", file_part(&c.name)),
        &header,
        &refs,
        &format!("adkit covariance time series, case {}; prior = just before the update at time_s, post = just after", c.name),
    )
}

/// Figure 4 (`attitude = true`) or Figure 5: 3σ per axis over the last
/// `orbits` orbits, a priori and a posteriori interleaved (the sawtooth),
/// outages shaded.
pub fn case_figure(
    sc: &Scenario,
    c: &CovarianceCaseResult,
    attitude: bool,
    orbits: f64,
) -> LinePlot {
    let period = sc.orbit.period_s();
    let t_end = c.result.epochs.last().map_or(0.0, |e| e.t_s);
    let t0 = (t_end - orbits * period).max(0.0);
    let off = if attitude { 0 } else { 3 };
    let scale = |v: f64| {
        if attitude {
            rad_to_arcsec(3.0 * v.max(0.0).sqrt())
        } else {
            rad_per_s_to_deg_per_hr(3.0 * v.max(0.0).sqrt())
        }
    };
    let (what, unit) = if attitude {
        ("Attitude", "arcsec")
    } else {
        ("Gyro drift", "deg/h")
    };
    let mut plot = LinePlot::new(
        format!(
            "{what} error, 3-sigma true error, case {} (last {} orbits)",
            c.name,
            adkit::scenario::format_number(orbits)
        ),
        "time [min]",
        format!("{} 3-sigma [{unit}]", what.to_lowercase()),
    );
    let styles = [LineStyle::Solid, LineStyle::DashDot, LineStyle::Dashed];
    for (i, ax) in AXES.iter().enumerate() {
        let mut xs = Vec::new();
        let mut ys = Vec::new();
        for e in c.result.epochs.iter().filter(|e| e.t_s >= t0) {
            xs.push(e.t_s / S_PER_MIN);
            ys.push(scale(e.true_prior[i + off]));
            xs.push(e.t_s / S_PER_MIN);
            ys.push(scale(e.true_post[i + off]));
        }
        plot.push_series(Series::new(*ax, xs, ys).with_style(styles[i]));
    }
    let f = c.result.epochs.iter().filter(|e| e.t_s >= t0);
    let (xs, ys): (Vec<f64>, Vec<f64>) = f
        .map(|e| (e.t_s / S_PER_MIN, scale(e.filter_post[off + 1])))
        .unzip();
    plot.push_series(
        Series::new("filter's own (pitch, post)", xs, ys).with_style(LineStyle::Dotted),
    );
    for o in &c.outages {
        if o.end_s > t0 {
            plot.push_shade(Shade::new(
                o.start_s.max(t0) / S_PER_MIN,
                o.end_s / S_PER_MIN,
            ));
        }
    }
    plot.with_x_range(t0 / S_PER_MIN, t_end / S_PER_MIN)
}

/// Every file `adkit covariance --out DIR` writes.
pub fn covariance_files(
    sc: &Scenario,
    cases: &[CovarianceCaseResult],
) -> Result<Vec<OutputFile>, crate::plot::PlotError> {
    let mut files = Vec::new();
    for c in cases {
        files.extend(case_csv(c));
        for (att, stem) in [(true, "fig4_attitude"), (false, "fig5_drift")] {
            let p = case_figure(sc, c, att, sc.covariance.series_orbits);
            files.push(OutputFile::text(
                format!("{stem}_{}.svg", file_part(&c.name)),
                crate::plot::render_svg(&p, 1000, 560)?,
            ));
            files.push(OutputFile::binary(
                format!("{stem}_{}.png", file_part(&c.name)),
                crate::plot::render_png(&p, 1000, 560)?,
            ));
        }
    }
    files.push(OutputFile::text(
        "covariance.json",
        serde_json::to_string_pretty(&covariance_json(sc, cases)).expect("JSON") + "\n",
    ));
    Ok(files)
}
