//! `adkit gyro allan`: the Allan-deviation curve of the gyro model, its
//! datasheet points and the simulated check, as text, CSV (`allan.csv`),
//! JSON and a log-log figure (`allan.svg`, `allan.png`).

use adkit::scenario::Scenario;
use adkit::sensors::allan::{AllanSimPoint, AllanStudy, DatasheetPoint, PowerLaw};
use adkit::units::{
    deg_per_hr_per_sqrt_hr_to_rad_per_sqrt_s3, deg_per_sqrt_hr_to_rad_per_sqrt_s,
    rad_per_s_to_deg_per_hr, S_PER_HOUR,
};
use serde_json::{json, Value};

use crate::plot::{ErrorBars, LabelledPoint, LineStyle, LogLogPlot, PlotError, Series};
use crate::table::Table;
use crate::OutputFile;

/// N in the datasheet unit, deg/√h.
fn arw_deg_per_sqrt_hr(n: f64) -> f64 {
    n / deg_per_sqrt_hr_to_rad_per_sqrt_s(1.0)
}

/// K in the datasheet unit, deg/h/√h.
fn rrw_deg_per_hr_per_sqrt_hr(k: f64) -> f64 {
    k / deg_per_hr_per_sqrt_hr_to_rad_per_sqrt_s3(1.0)
}

fn dph(v: f64) -> f64 {
    rad_per_s_to_deg_per_hr(v)
}

/// The one-paragraph statement of what the check compares.
pub const PERIOD_AVERAGE_NOTE: &str = "The truth gyro's sample is the average rate over its period, and an average of period averages is the average over the longer span, so the simulated series' Allan variance at every T = m*dt (from T = dt up) is exactly the model's: the check compares like with like.";

fn law_name(l: PowerLaw) -> &'static str {
    match l {
        PowerLaw::White => "white",
        PowerLaw::Flicker => "flicker",
        PowerLaw::RandomWalk => "random-walk",
    }
}

/// The simulated point at the curve point's cluster time (same multiple of
/// the sample period), if any.
fn sim_at(st: &AllanStudy, t: f64) -> Option<&AllanSimPoint> {
    let dt = st.sample_period_s;
    let m = (t / dt).round();
    st.sim
        .points
        .iter()
        .find(|p| (p.cluster_time_s / dt).round() == m)
}

/// The CSV header of `allan.csv` (units in the names).
pub const CSV_HEADER: [&str; 13] = [
    "cluster_time_s",
    "model_adev_deg_per_hr",
    "arw_adev_deg_per_hr",
    "rrw_adev_deg_per_hr",
    "gm_adev_deg_per_hr",
    "arw_share",
    "rrw_share",
    "gm_share",
    "sim_adev_deg_per_hr",
    "sim_lower_deg_per_hr",
    "sim_upper_deg_per_hr",
    "sim_edf",
    "model_within_ci",
];

/// `allan.csv`: one row per curve cluster time; the `sim_` columns are empty
/// beyond the simulated span.
pub fn allan_csv(st: &AllanStudy) -> String {
    let mut s = CSV_HEADER.join(",");
    s.push('\n');
    let num = |v: f64| format!("{v:.9e}");
    for p in &st.curve {
        let sh = p.shares();
        let mut cells = vec![
            num(p.cluster_time_s),
            num(dph(p.adev_rad_per_s)),
            num(dph(p.terms.arw.sqrt())),
            num(dph(p.terms.rrw.sqrt())),
            num(dph(p.terms.gauss_markov.sqrt())),
            num(sh[0]),
            num(sh[1]),
            num(sh[2]),
        ];
        match sim_at(st, p.cluster_time_s) {
            Some(q) => cells.extend([
                num(dph(q.adev_rad_per_s)),
                num(dph(q.lower_rad_per_s)),
                num(dph(q.upper_rad_per_s)),
                num(q.edf),
                u8::from(q.model_within()).to_string(),
            ]),
            None => cells.extend(std::iter::repeat_n(String::new(), 5)),
        }
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    s
}

fn point_json(p: &Option<DatasheetPoint>) -> Value {
    match p {
        Some(p) => json!({
            "cluster_time_s": p.cluster_time_s,
            "adev_deg_per_hr": dph(p.adev_rad_per_s),
        }),
        None => Value::Null,
    }
}

/// The study as JSON (numbers as numbers, deg/h and s).
pub fn allan_json(sc: &Scenario, st: &AllanStudy) -> Value {
    let m = &st.model;
    let d = &st.datasheet;
    let sim = &st.sim;
    json!({
        "scenario": sc.name,
        "sample_period_s": st.sample_period_s,
        "model": {
            "arw_deg_per_sqrt_hr": arw_deg_per_sqrt_hr(m.arw_rad_per_sqrt_s),
            "rrw_deg_per_hr_per_sqrt_hr": rrw_deg_per_hr_per_sqrt_hr(m.rrw_rad_per_sqrt_s3),
            "gm_sigma_deg_per_hr": dph(m.gm_sigma_rad_per_s),
            "gm_correlation_time_s": m.gm_correlation_time_s,
        },
        "datasheet": {
            "arw_at_1h": point_json(&d.arw),
            "rrw_at_3h": point_json(&d.rrw),
            "floor": point_json(&Some(d.floor)),
            "gm_peak": point_json(&d.gauss_markov_peak),
        },
        "curve": st.curve.iter().map(|p| {
            let sh = p.shares();
            json!({
                "cluster_time_s": p.cluster_time_s,
                "model_adev_deg_per_hr": dph(p.adev_rad_per_s),
                "arw_share": sh[0], "rrw_share": sh[1], "gm_share": sh[2],
            })
        }).collect::<Vec<_>>(),
        "sim": {
            "duration_s": sim.duration_s,
            "gyro_samples_per_axis": sim.gyro_samples,
            "block": sim.block,
            "stored_period_s": sim.stored_period_s,
            "seed": sim.seed,
            "confidence": sim.confidence,
            "within_count": sim.within_count(),
            "points": sim.points.iter().map(|p| json!({
                "cluster_time_s": p.cluster_time_s,
                "sim_adev_deg_per_hr": dph(p.adev_rad_per_s),
                "sim_lower_deg_per_hr": dph(p.lower_rad_per_s),
                "sim_upper_deg_per_hr": dph(p.upper_rad_per_s),
                "edf": p.edf,
                "power_law": law_name(p.power_law),
                "model_adev_deg_per_hr": dph(p.model_adev_rad_per_s),
                "model_within_ci": p.model_within(),
            })).collect::<Vec<_>>(),
        },
    })
}

/// The text output: the model, its datasheet points and the check table.
pub fn allan_text(sc: &Scenario, st: &AllanStudy) -> String {
    let m = &st.model;
    let d = &st.datasheet;
    let sim = &st.sim;
    let mut out = format!(
        "Gyro Allan deviation: \"{}\" (sample period {} s)\n",
        sc.name, st.sample_period_s
    );
    out.push_str(&format!(
        "model (1 sigma): ARW N = {:.4e} deg/sqrt(h), RRW K = {:.4e} deg/h/sqrt(h), {}\n",
        arw_deg_per_sqrt_hr(m.arw_rad_per_sqrt_s),
        rrw_deg_per_hr_per_sqrt_hr(m.rrw_rad_per_sqrt_s3),
        if m.has_gauss_markov() {
            format!(
                "Gauss-Markov bias sigma {:.4e} deg/h, correlation time {} s",
                dph(m.gm_sigma_rad_per_s),
                m.gm_correlation_time_s
            )
        } else {
            "no Gauss-Markov bias".to_string()
        }
    ));
    out.push_str("datasheet points:\n");
    if let Some(p) = d.arw {
        out.push_str(&format!(
            "  ARW: the N*T^-1/2 line at T = 1 h reads {:.4e} deg/h = N in deg/sqrt(h)\n",
            dph(p.adev_rad_per_s)
        ));
    }
    if let Some(p) = d.rrw {
        out.push_str(&format!(
            "  RRW: the K*(T/3)^1/2 line at T = 3 h reads {:.4e} deg/h = K in deg/h/sqrt(h)\n",
            dph(p.adev_rad_per_s)
        ));
    }
    out.push_str(&format!(
        "  floor (bias instability as the curve's minimum): {:.4e} deg/h at T = {:.1} s ({:.3} h)\n",
        dph(d.floor.adev_rad_per_s),
        d.floor.cluster_time_s,
        d.floor.cluster_time_s / S_PER_HOUR
    ));
    if let Some(p) = d.gauss_markov_peak {
        out.push_str(&format!(
            "  Gauss-Markov peak: {:.4e} deg/h at T = {:.1} s (0.6174 sigma at 1.893 tau)\n",
            dph(p.adev_rad_per_s),
            p.cluster_time_s
        ));
    }
    let mut t = Table::new(
        format!(
            "Simulated truth gyro at zero rate: {:.2} h, {} samples per axis{}, seed {}, 3 axes pooled; {:.0} % chi-square intervals (NIST SP 1065 EDF)",
            sim.duration_s / S_PER_HOUR,
            sim.gyro_samples,
            if sim.block > 1 {
                format!(" (stored as averages of {})", sim.block)
            } else {
                String::new()
            },
            sim.seed,
            sim.confidence * 100.0
        ),
        &[
            "T [s]",
            "model [deg/h]",
            "sim [deg/h]",
            "lower [deg/h]",
            "upper [deg/h]",
            "edf",
            "noise",
            "model in CI",
        ],
    );
    for p in &sim.points {
        t.row(vec![
            format!("{:.2}", p.cluster_time_s),
            format!("{:.4e}", dph(p.model_adev_rad_per_s)),
            format!("{:.4e}", dph(p.adev_rad_per_s)),
            format!("{:.4e}", dph(p.lower_rad_per_s)),
            format!("{:.4e}", dph(p.upper_rad_per_s)),
            format!("{:.1}", p.edf),
            law_name(p.power_law).to_string(),
            if p.model_within() { "yes" } else { "no" }.to_string(),
        ]);
    }
    t.notes.push(format!(
        "model inside the interval at {} of {} cluster times",
        sim.within_count(),
        sim.points.len()
    ));
    t.notes.push(PERIOD_AVERAGE_NOTE.to_string());
    out.push('\n');
    out.push_str(&t.to_text());
    out
}

/// The log-log figure: the model and each term, the simulated ADEV with its
/// intervals, the datasheet points marked and labelled.
pub fn allan_figure(sc: &Scenario, st: &AllanStudy) -> LogLogPlot {
    let xs: Vec<f64> = st.curve.iter().map(|p| p.cluster_time_s).collect();
    let col = |f: &dyn Fn(&adkit::sensors::allan::AllanCurvePoint) -> f64| {
        st.curve.iter().map(|p| dph(f(p))).collect::<Vec<_>>()
    };
    let mut series = vec![Series::new("model", xs.clone(), col(&|p| p.adev_rad_per_s))];
    series.push(
        Series::new("ARW term", xs.clone(), col(&|p| p.terms.arw.sqrt()))
            .with_style(LineStyle::Dashed),
    );
    series.push(
        Series::new("RRW term", xs.clone(), col(&|p| p.terms.rrw.sqrt()))
            .with_style(LineStyle::Dashed),
    );
    if st.model.has_gauss_markov() {
        series.push(
            Series::new(
                "Gauss-Markov term",
                xs,
                col(&|p| p.terms.gauss_markov.sqrt()),
            )
            .with_style(LineStyle::Dotted),
        );
    }
    let sim = &st.sim;
    let bars = ErrorBars {
        name: format!(
            "simulated ({:.0} % CI, model inside at {}/{})",
            sim.confidence * 100.0,
            sim.within_count(),
            sim.points.len()
        ),
        xs: sim.points.iter().map(|p| p.cluster_time_s).collect(),
        ys: sim.points.iter().map(|p| dph(p.adev_rad_per_s)).collect(),
        lo: sim.points.iter().map(|p| dph(p.lower_rad_per_s)).collect(),
        hi: sim.points.iter().map(|p| dph(p.upper_rad_per_s)).collect(),
        colour: 4,
    };
    let d = &st.datasheet;
    let mut points = Vec::new();
    if let Some(p) = d.arw {
        points.push(LabelledPoint {
            x: p.cluster_time_s,
            y: dph(p.adev_rad_per_s),
            label: format!(
                "ARW {:.3e} deg/√h (T = 1 h)",
                arw_deg_per_sqrt_hr(st.model.arw_rad_per_sqrt_s)
            ),
        });
    }
    if let Some(p) = d.rrw {
        points.push(LabelledPoint {
            x: p.cluster_time_s,
            y: dph(p.adev_rad_per_s),
            label: format!(
                "RRW {:.3e} deg/h/√h (T = 3 h)",
                rrw_deg_per_hr_per_sqrt_hr(st.model.rrw_rad_per_sqrt_s3)
            ),
        });
    }
    points.push(LabelledPoint {
        x: d.floor.cluster_time_s,
        y: dph(d.floor.adev_rad_per_s),
        label: format!("floor {:.3e} deg/h", dph(d.floor.adev_rad_per_s)),
    });
    if let Some(p) = d.gauss_markov_peak {
        points.push(LabelledPoint {
            x: p.cluster_time_s,
            y: dph(p.adev_rad_per_s),
            label: format!("GM peak {:.3e} deg/h", dph(p.adev_rad_per_s)),
        });
    }
    LogLogPlot {
        title: format!("Gyro Allan deviation: {}", sc.name),
        x_label: "cluster time T [s]".into(),
        y_label: "Allan deviation [deg/h]".into(),
        series,
        error_bars: vec![bars],
        points,
    }
}

/// The `--out` files: `allan.csv`, `allan.json`, `allan.svg`, `allan.png`.
pub fn allan_files(sc: &Scenario, st: &AllanStudy) -> Result<Vec<OutputFile>, PlotError> {
    let fig = allan_figure(sc, st);
    Ok(vec![
        OutputFile::text("allan.csv", allan_csv(st)),
        OutputFile::text(
            "allan.json",
            serde_json::to_string_pretty(&allan_json(sc, st)).expect("JSON values serialise")
                + "\n",
        ),
        OutputFile::text(
            "allan.svg",
            crate::plot::render_loglog_svg(&fig, 1000, 620)?,
        ),
        OutputFile::binary(
            "allan.png",
            crate::plot::render_loglog_png(&fig, 1000, 620)?,
        ),
    ])
}
