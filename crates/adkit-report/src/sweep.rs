//! A sweep as one flat table (text, CSV, JSON records) and its figures,
//! and the inverse design's "requirement → required grade" table.
//!
//! Columns, in order: the swept key paths exactly as written, then the
//! metrics under stable names (units in the names):
//! - per covariance case and axis, `CASE.AXIS.FIELD` with the fields of
//!   `adkit covariance --json` (`attitude_3sigma_arcsec`,
//!   `drift_3sigma_deg_per_hr`, `peak_...`, `filter_...`,
//!   `filter_peak_...`);
//! - `keepout.BODY.min_margin_deg` (worst over trackers, attitudes and
//!   seasons; BODY is `sun`, `earth_limb`, `moon`), absent for a scenario
//!   without star trackers (Earth and sun sensors only: no keep-outs);
//! - per requirement `req.KIND.SUBJECT.pass` (boolean) and
//!   `req.KIND.SUBJECT.margin_UNIT` (positive: met), and `req.all_pass`;
//! - `error`: the message of a design that failed (empty otherwise).

use adkit::requirements::{RequirementKind, RequirementVerdict};
use adkit::scenario::{SweepMode, SweepValue};
use adkit::study::design::{Limit, ParameterStudy};
use adkit::study::sweep::{DesignMetrics, SweepResult};
use adkit::units::{rad_per_s_to_deg_per_hr, rad_to_arcsec, rad_to_deg};
use serde_json::{json, Value};

use crate::covariance::{att_drift_3sigma, AXES};
use crate::escape::csv_field;
use crate::plot::{render_png, render_svg, HLine, HeatMap, LinePlot, PlotError, Series};
use crate::table::Table;
use crate::OutputFile;

/// One cell of the table.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// A number.
    Number(f64),
    /// A boolean.
    Bool(bool),
    /// Text.
    Text(String),
    /// No value (an error row's metrics, a missing Moon keep-out).
    Empty,
}

impl Cell {
    fn json(&self) -> Value {
        match self {
            Cell::Number(v) if v.is_finite() => json!(v),
            Cell::Number(_) | Cell::Empty => Value::Null,
            Cell::Bool(b) => json!(b),
            Cell::Text(s) => json!(s),
        }
    }
    fn csv(&self) -> String {
        match self {
            // Shortest text that reads back to the same number.
            Cell::Number(v) if v.is_finite() => format!("{v}"),
            Cell::Number(_) | Cell::Empty => String::new(),
            Cell::Bool(b) => b.to_string(),
            Cell::Text(s) => csv_field(s),
        }
    }
}

fn value_cell(v: &SweepValue) -> Cell {
    match v {
        SweepValue::Float(x) => Cell::Number(*x),
        SweepValue::Integer(i) => Cell::Number(*i as f64),
        SweepValue::Bool(b) => Cell::Bool(*b),
        SweepValue::String(s) => Cell::Text(s.clone()),
    }
}

/// A verdict's margin in output units, with the unit's name.
fn margin_shown(v: &RequirementVerdict) -> (&'static str, f64) {
    match v.kind {
        RequirementKind::AttitudeKnowledge => ("arcsec", rad_to_arcsec(v.margin)),
        RequirementKind::DriftKnowledge => ("deg_per_hr", rad_per_s_to_deg_per_hr(v.margin)),
        RequirementKind::TrackersAvailable => ("trackers", v.margin),
        RequirementKind::MoonOutage => ("s", v.margin),
        _ => ("deg", rad_to_deg(v.margin)),
    }
}

/// The metric columns of one design, in order: `(name, cell)`.
pub fn metric_cells(m: &DesignMetrics) -> Vec<(String, Cell)> {
    let mut out = Vec::new();
    for c in &m.cases {
        let fields = [
            (
                "attitude_3sigma_arcsec",
                "drift_3sigma_deg_per_hr",
                &c.final_true_sigma,
            ),
            (
                "peak_attitude_3sigma_arcsec",
                "peak_drift_3sigma_deg_per_hr",
                &c.peak_true_prior_sigma,
            ),
            (
                "filter_attitude_3sigma_arcsec",
                "filter_drift_3sigma_deg_per_hr",
                &c.final_filter_sigma,
            ),
            (
                "filter_peak_attitude_3sigma_arcsec",
                "filter_peak_drift_3sigma_deg_per_hr",
                &c.peak_filter_prior_sigma,
            ),
        ];
        for (i, ax) in AXES.iter().enumerate() {
            for (att_name, drift_name, sigma) in fields {
                let (att, drift) = att_drift_3sigma(sigma);
                out.push((format!("{}.{ax}.{att_name}", c.name), Cell::Number(att[i])));
                out.push((
                    format!("{}.{ax}.{drift_name}", c.name),
                    Cell::Number(drift[i]),
                ));
            }
        }
        // The carried calibration states, only when some are carried.
        for s in &c.estimated {
            let (unit, f) = crate::covariance::estimated_unit(s);
            for (what, v) in [("filter", s.filter_sigma), ("true", s.true_sigma)] {
                out.push((
                    format!("{}.{}.{what}_3sigma_{unit}", c.name, s.name),
                    Cell::Number(f(3.0 * v)),
                ));
            }
        }
    }
    if let Some(k) = &m.keepout {
        out.push((
            "keepout.sun.min_margin_deg".into(),
            Cell::Number(rad_to_deg(k.sun_rad)),
        ));
        out.push((
            "keepout.earth_limb.min_margin_deg".into(),
            Cell::Number(rad_to_deg(k.earth_limb_rad)),
        ));
        if let Some(moon) = k.moon_rad {
            out.push((
                "keepout.moon.min_margin_deg".into(),
                Cell::Number(rad_to_deg(moon)),
            ));
        }
    }
    for v in &m.verdicts {
        let base = format!("req.{}.{}", v.kind.key_name(), v.subject);
        let (unit, margin) = margin_shown(v);
        out.push((format!("{base}.pass"), Cell::Bool(v.passed)));
        out.push((format!("{base}.margin_{unit}"), Cell::Number(margin)));
    }
    out.push((
        "req.all_pass".into(),
        Cell::Bool(m.verdicts.iter().all(|v| v.passed)),
    ));
    out
}

/// The whole table: column names and one row of cells per design (the
/// swept values, the metrics, then `error`). Metric columns are those of
/// the first design that has metrics (designs of one sweep share them;
/// a missing one is empty).
pub fn sweep_table(r: &SweepResult) -> (Vec<String>, Vec<Vec<Cell>>) {
    let metrics: Vec<Option<Vec<(String, Cell)>>> = r
        .rows
        .iter()
        .map(|row| row.outcome.as_ref().ok().map(metric_cells))
        .collect();
    let mut names: Vec<String> = Vec::new();
    for m in metrics.iter().flatten() {
        for (n, _) in m {
            if !names.contains(n) {
                names.push(n.clone());
            }
        }
    }
    let mut header: Vec<String> = r.spec.keys.iter().map(|k| k.path.clone()).collect();
    header.extend(names.iter().cloned());
    header.push("error".into());
    let rows = r
        .rows
        .iter()
        .zip(&metrics)
        .map(|(row, m)| {
            let mut cells: Vec<Cell> = row.values.iter().map(value_cell).collect();
            for n in &names {
                cells.push(
                    m.as_ref()
                        .and_then(|m| m.iter().find(|(k, _)| k == n))
                        .map_or(Cell::Empty, |(_, c)| c.clone()),
                );
            }
            cells.push(match &row.outcome {
                Err(e) => Cell::Text(e.clone()),
                Ok(_) => Cell::Empty,
            });
            cells
        })
        .collect();
    (header, rows)
}

/// The rows of `adkit sweep --json`, each as its `(key, value)` pairs in
/// order: the swept key paths (as written) with their values, then the
/// metrics; an error row holds the swept values and `error`.
pub fn sweep_records(r: &SweepResult) -> Vec<Vec<(String, Value)>> {
    r.rows
        .iter()
        .map(|row| {
            let mut o: Vec<(String, Value)> = r
                .spec
                .keys
                .iter()
                .zip(&row.values)
                .map(|(k, v)| (k.path.clone(), value_cell(v).json()))
                .collect();
            match &row.outcome {
                Ok(m) => o.extend(metric_cells(m).into_iter().map(|(n, c)| (n, c.json()))),
                Err(e) => o.push(("error".into(), json!(e))),
            }
            o
        })
        .collect()
}

/// [`sweep_records`] as a JSON value (object keys sorted, as every JSON
/// value of adkit; `results.json` of the report holds it).
pub fn sweep_json(r: &SweepResult) -> Value {
    Value::Array(
        sweep_records(r)
            .into_iter()
            .map(|o| Value::Object(o.into_iter().collect()))
            .collect(),
    )
}

/// [`sweep_records`] as pretty JSON text with each row's keys in order
/// (the swept keys first): what `adkit sweep --json` prints and
/// `sweep.json` holds.
pub fn sweep_json_text(r: &SweepResult) -> String {
    let rows = sweep_records(r);
    if rows.is_empty() {
        return "[]\n".into();
    }
    let mut s = String::from("[\n");
    for (i, row) in rows.iter().enumerate() {
        s.push_str("  {\n");
        for (j, (k, v)) in row.iter().enumerate() {
            s.push_str(&format!(
                "    {}: {}{}\n",
                Value::String(k.clone()),
                v,
                if j + 1 < row.len() { "," } else { "" }
            ));
        }
        s.push_str(if i + 1 < rows.len() {
            "  },\n"
        } else {
            "  }\n"
        });
    }
    s.push_str("]\n");
    s
}

/// `sweep.csv`: the header row first, one row per design.
pub fn sweep_csv(r: &SweepResult) -> String {
    let (header, rows) = sweep_table(r);
    let mut s = header
        .iter()
        .map(|h| csv_field(h))
        .collect::<Vec<_>>()
        .join(",");
    s.push('\n');
    for row in rows {
        s.push_str(&row.iter().map(Cell::csv).collect::<Vec<_>>().join(","));
        s.push('\n');
    }
    s
}

/// The worst (largest) achieved knowledge value over the cases per axis,
/// in output units, and the requirement per axis: `(achieved, required)`.
fn knowledge(m: &DesignMetrics, kind: RequirementKind) -> Vec<(String, f64, f64)> {
    let conv = |x: f64| match kind {
        RequirementKind::AttitudeKnowledge => rad_to_arcsec(x),
        _ => rad_per_s_to_deg_per_hr(x),
    };
    m.verdicts
        .iter()
        .filter(|v| v.kind == kind)
        .map(|v| (v.subject.clone(), conv(v.achieved), conv(v.required)))
        .collect()
}

/// The worst peak over cases and axes of attitude (arcsec) and drift
/// (deg/h) 3σ: what the text table shows.
fn worst_peaks(m: &DesignMetrics) -> (f64, f64) {
    m.cases.iter().fold((0.0f64, 0.0f64), |(a, d), c| {
        let (att, drift) = att_drift_3sigma(&c.peak_true_prior_sigma);
        (
            att.iter().fold(a, |x, y| x.max(*y)),
            drift.iter().fold(d, |x, y| x.max(*y)),
        )
    })
}

/// The text table of `adkit sweep`: the swept values, the worst peak
/// attitude and drift 3σ, the worst keep-out margins (not for a scenario
/// without star trackers) and the count of requirements met (or the
/// design's error).
pub fn sweep_text_table(r: &SweepResult) -> Table {
    let with_keepout = has_keepout(r);
    let mut headers: Vec<String> = r.spec.keys.iter().map(|k| k.path.clone()).collect();
    headers.push("peak attitude [arcsec]".into());
    headers.push("peak drift [deg/h]".into());
    if with_keepout {
        headers.push("Sun margin [deg]".into());
        headers.push("limb margin [deg]".into());
    }
    headers.push("requirements met".into());
    let mut t = Table {
        title: format!(
            "Sweep: {} design(s), mode {} (peaks: largest a-priori true 3-sigma over the last orbit, worst case and axis{})",
            r.rows.len(),
            match r.spec.mode {
                SweepMode::Grid => "grid",
                SweepMode::Zip => "zip",
            },
            if with_keepout {
                "; margins: worst tracker, attitude and season"
            } else {
                "; no star trackers, so no keep-out margins"
            }
        ),
        headers,
        ..Table::default()
    };
    for row in &r.rows {
        let mut cells: Vec<String> = row
            .values
            .iter()
            .map(|v| match v {
                // Six significant digits in the text table (every digit in
                // the CSV and JSON).
                SweepValue::Float(x) => SweepValue::Float(sig(*x, 6)).toml_text(),
                other => other.toml_text(),
            })
            .collect();
        match &row.outcome {
            Ok(m) => {
                let (a, d) = worst_peaks(m);
                let met = m.verdicts.iter().filter(|v| v.passed).count();
                cells.push(format!("{a:.2}"));
                cells.push(format!("{d:.4}"));
                if with_keepout {
                    for x in m
                        .keepout
                        .map_or([f64::NAN; 2], |k| [k.sun_rad, k.earth_limb_rad])
                    {
                        cells.push(format!("{:+.1}", rad_to_deg(x)));
                    }
                }
                cells.push(format!("{met} of {}", m.verdicts.len()));
            }
            Err(e) => {
                cells.push(format!("error: {e}"));
            }
        }
        t.row(cells);
    }
    t
}

/// Whether some design of the sweep has keep-out margins (its scenario
/// has star trackers; every design of one sweep has the same trackers).
fn has_keepout(r: &SweepResult) -> bool {
    r.rows
        .iter()
        .any(|row| row.outcome.as_ref().is_ok_and(|m| m.keepout.is_some()))
}

/// The whole text output of `adkit sweep`.
pub fn sweep_text(r: &SweepResult) -> String {
    sweep_text_table(r).to_text()
}

/// The figures of a sweep, as `(file stem, figure)`: for one swept key (or
/// a zip, against its first key) a line plot per headline metric with the
/// requirement as a horizontal line; for a two-key grid a heatmap of each
/// with the requirement's contour. Non-numeric keys get no figures.
pub fn sweep_figures(r: &SweepResult) -> Vec<(String, SweepFigure)> {
    let numeric = |k: usize| r.spec.keys[k].values.iter().all(|v| v.as_f64().is_some());
    let metrics: Vec<Option<&DesignMetrics>> =
        r.rows.iter().map(|row| row.outcome.as_ref().ok()).collect();
    let kinds = [
        (RequirementKind::AttitudeKnowledge, "attitude", "arcsec"),
        (RequirementKind::DriftKnowledge, "drift", "deg/h"),
    ];
    let mut out = Vec::new();
    let two_d = r.spec.mode == SweepMode::Grid && r.spec.keys.len() == 2;
    if two_d && numeric(0) && numeric(1) {
        let xs: Vec<f64> = r.spec.keys[1]
            .values
            .iter()
            .filter_map(SweepValue::as_f64)
            .collect();
        let ys: Vec<f64> = r.spec.keys[0]
            .values
            .iter()
            .filter_map(SweepValue::as_f64)
            .collect();
        for (kind, what, unit) in kinds {
            // Worst axis: the largest achieved value, and the smallest
            // margin relative to the requirement (the pass/fail contour).
            let cell = |i: usize| -> (f64, f64) {
                metrics[i].map_or((f64::NAN, f64::NAN), |m| {
                    let k = knowledge(m, kind);
                    let worst = k.iter().map(|x| x.1).fold(f64::NAN, f64::max);
                    let ratio = k.iter().map(|x| x.1 / x.2).fold(f64::NAN, f64::max);
                    (worst, ratio)
                })
            };
            let has_req = metrics
                .iter()
                .flatten()
                .any(|m| !knowledge(m, kind).is_empty());
            if !has_req {
                continue;
            }
            let mut z = vec![vec![f64::NAN; xs.len()]; ys.len()];
            let mut ratio = z.clone();
            for (i, _) in r.rows.iter().enumerate() {
                let (yi, xi) = (i / xs.len(), i % xs.len());
                let (v, q) = cell(i);
                z[yi][xi] = v;
                ratio[yi][xi] = q;
            }
            let map = HeatMap {
                title: format!(
                    "Worst {what} knowledge 3-sigma over cases and axes [{unit}]; red: requirement"
                ),
                x_label: r.spec.keys[1].path.clone(),
                y_label: r.spec.keys[0].path.clone(),
                xs: xs.clone(),
                ys: ys.clone(),
                z,
                contour: Some((ratio, 1.0)),
            };
            out.push((format!("sweep_{what}_heatmap"), SweepFigure::Heat(map)));
        }
        return out;
    }
    if !(r.spec.keys.len() == 1 || r.spec.mode == SweepMode::Zip) || !numeric(0) {
        return out;
    }
    let key = &r.spec.keys[0].path;
    let xs: Vec<f64> = r
        .rows
        .iter()
        .map(|row| row.values[0].as_f64().unwrap_or(f64::NAN))
        .collect();
    for (kind, what, unit) in kinds {
        let mut plot = LinePlot::new(
            format!("Worst {what} knowledge 3-sigma over the cases, per axis"),
            key.clone(),
            format!("{what} 3-sigma [{unit}]"),
        );
        let mut required: Vec<f64> = Vec::new();
        for (a, ax) in AXES.iter().enumerate() {
            let ys: Vec<f64> = metrics
                .iter()
                .map(|m| {
                    m.and_then(|m| knowledge(m, kind).get(a).map(|x| x.1))
                        .unwrap_or(f64::NAN)
                })
                .collect();
            if let Some(req) = metrics
                .iter()
                .flatten()
                .find_map(|m| knowledge(m, kind).get(a).map(|x| x.2))
            {
                if !required
                    .iter()
                    .any(|r| (r - req).abs() <= 1e-12 * req.abs())
                {
                    required.push(req);
                }
            }
            plot.push_series(Series::new(*ax, xs.clone(), ys));
        }
        if required.is_empty() {
            continue;
        }
        for req in required {
            plot.push_hline(HLine::new(req, format!("requirement {req}")));
        }
        out.push((format!("sweep_{what}"), SweepFigure::Line(plot)));
    }
    if !has_keepout(r) {
        // No star trackers: no keep-out figure.
        return out;
    }
    let mut plot = LinePlot::new(
        "Worst keep-out margin over trackers, attitudes and seasons",
        key.clone(),
        "margin [deg]",
    );
    let body = |f: &dyn Fn(&DesignMetrics) -> Option<f64>| -> Vec<f64> {
        metrics
            .iter()
            .map(|m| m.and_then(f).map_or(f64::NAN, rad_to_deg))
            .collect()
    };
    plot.push_series(Series::new(
        "Sun",
        xs.clone(),
        body(&|m| m.keepout.map(|k| k.sun_rad)),
    ));
    plot.push_series(Series::new(
        "Earth limb",
        xs.clone(),
        body(&|m| m.keepout.map(|k| k.earth_limb_rad)),
    ));
    if metrics
        .iter()
        .flatten()
        .any(|m| m.keepout.is_some_and(|k| k.moon_rad.is_some()))
    {
        plot.push_series(Series::new(
            "Moon",
            xs.clone(),
            body(&|m| m.keepout.and_then(|k| k.moon_rad)),
        ));
    }
    plot.push_hline(HLine::new(0.0, "keep-out"));
    out.push(("sweep_keepout".into(), SweepFigure::Line(plot)));
    out
}

/// A sweep figure: a line plot or a heatmap.
#[derive(Debug, Clone, PartialEq)]
pub enum SweepFigure {
    /// A 1-D sweep's line plot.
    Line(LinePlot),
    /// A 2-D grid's heatmap.
    Heat(HeatMap),
}

impl SweepFigure {
    /// The figure's title.
    pub fn title(&self) -> &str {
        match self {
            SweepFigure::Line(p) => &p.title,
            SweepFigure::Heat(h) => &h.title,
        }
    }
    /// SVG text.
    pub fn svg(&self, width: u32, height: u32) -> Result<String, PlotError> {
        match self {
            SweepFigure::Line(p) => render_svg(p, width, height),
            SweepFigure::Heat(h) => crate::plot::render_heatmap_svg(h, width, height),
        }
    }
    /// PNG bytes.
    pub fn png(&self, width: u32, height: u32) -> Result<Vec<u8>, PlotError> {
        match self {
            SweepFigure::Line(p) => render_png(p, width, height),
            SweepFigure::Heat(h) => crate::plot::render_heatmap_png(h, width, height),
        }
    }
}

/// `sweep.csv` (with its `.csv.json` sidecar) and `sweep.json`.
pub fn sweep_table_files(r: &SweepResult) -> Vec<OutputFile> {
    let (header, rows) = sweep_table(r);
    vec![
        OutputFile::text("sweep.csv", sweep_csv(r)),
        crate::table::csv_metadata(
            "sweep.csv",
            &header,
            rows.len(),
            "adkit sweep: one row per design; the swept key paths, then the metrics (units in the names), then the design's error (empty when it ran)",
        ),
        OutputFile::text("sweep.json", sweep_json_text(r)),
    ]
}

/// Every file `adkit sweep --out DIR` writes: [`sweep_table_files`] and
/// the figures (SVG and PNG).
pub fn sweep_files(r: &SweepResult) -> Result<Vec<OutputFile>, PlotError> {
    let mut files = sweep_table_files(r);
    for (stem, f) in sweep_figures(r) {
        files.push(OutputFile::text(format!("{stem}.svg"), f.svg(1000, 560)?));
        files.push(OutputFile::binary(format!("{stem}.png"), f.png(1000, 560)?));
    }
    Ok(files)
}

/// The numbers of `adkit design`: one text line per requirement and
/// parameter, plus the sentences.
fn limit_words(
    p: &ParameterStudy,
    v: &RequirementVerdict,
    l: &Limit,
) -> (String, String, String, String) {
    let req = requirement_name(v);
    let cur = p.current;
    let num = adkit::scenario::format_number;
    match l {
        Limit::Found { meets, .. } => {
            let f = meets / cur;
            let sentence = if f >= 1.0 {
                format!("{} may grow {:.3}x (to {}) before {req} fails", p.key, f, num(sig4(*meets)))
            } else {
                format!(
                    "{} must shrink to {:.3}x (to {}) for {req} to be met",
                    p.key,
                    f,
                    num(sig4(*meets))
                )
            };
            (num(sig4(*meets)), signed(sig4(meets - cur)), format!("{f:.3}"), sentence)
        }
        Limit::MetEverywhere { up_to } => (
            format!(">= {}", num(sig4(*up_to))),
            "-".into(),
            format!(">= {:.3}", up_to / cur),
            format!("{req} is met for every value of {} tried, up to {} (the end of its range or of the search)", p.key, num(sig4(*up_to))),
        ),
        Limit::FailsEverywhere { down_to } => (
            format!("< {}", num(sig4(*down_to))),
            "-".into(),
            format!("< {:.3}", down_to / cur),
            format!("{req} fails for every value of {} tried, down to {} (the start of its range or of the search)", p.key, num(sig4(*down_to))),
        ),
        Limit::Error(e) => ("-".into(), "-".into(), "-".into(), format!("{}: {req}: {e}", p.key)),
    }
}

/// A margin with its sign, as messages write numbers.
fn signed(x: f64) -> String {
    let n = adkit::scenario::format_number(x);
    if x >= 0.0 {
        format!("+{n}")
    } else {
        n
    }
}

/// `x` rounded to `digits` significant digits.
fn sig(x: f64, digits: usize) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    format!("{x:.*e}", digits.saturating_sub(1))
        .parse()
        .unwrap_or(x)
}

/// Four significant digits (what the bisection's 1e-3 tolerance supports).
fn sig4(x: f64) -> f64 {
    sig(x, 4)
}

fn requirement_name(v: &RequirementVerdict) -> String {
    match v.kind {
        RequirementKind::AttitudeKnowledge => format!("{} attitude knowledge", v.subject),
        RequirementKind::DriftKnowledge => format!("{} drift knowledge", v.subject),
        _ => format!("{} {}", v.subject, v.kind.key_name()),
    }
}

fn required_text(v: &RequirementVerdict) -> String {
    match v.kind {
        RequirementKind::AttitudeKnowledge => format!("{:.2} arcsec", rad_to_arcsec(v.required)),
        RequirementKind::DriftKnowledge => {
            format!("{:.4} deg/h", rad_per_s_to_deg_per_hr(v.required))
        }
        _ => format!("{:.1} deg", rad_to_deg(v.required)),
    }
}

/// The text of `adkit design`: per parameter a "requirement → required
/// grade" table, then one sentence per requirement, then any monotonicity
/// failures.
pub fn design_text(studies: &[ParameterStudy]) -> String {
    let mut s = String::new();
    for p in studies {
        let mut t = Table::new(
            format!(
                "{}: largest value meeting each requirement (current {}; worst case over the covariance cases; bisection to 1e-3 relative)",
                p.key,
                adkit::scenario::format_number(p.current)
            ),
            &["requirement", "required", "largest value", "margin", "factor", "monotone"],
        );
        let mut sentences = Vec::new();
        for r in &p.requirements {
            let (value, margin, factor, sentence) = limit_words(p, &r.verdict, &r.search.limit);
            t.row(vec![
                requirement_name(&r.verdict),
                required_text(&r.verdict),
                value,
                margin,
                factor,
                if r.search.monotone.is_ok() {
                    "yes".into()
                } else {
                    "NO".into()
                },
            ]);
            sentences.push(sentence);
            if let Err(e) = &r.search.monotone {
                let (unit, _) = margin_shown(&r.verdict);
                let conv = |x: f64| match r.verdict.kind {
                    RequirementKind::AttitudeKnowledge => rad_to_arcsec(x),
                    RequirementKind::DriftKnowledge => rad_per_s_to_deg_per_hr(x),
                    _ => rad_to_deg(x),
                };
                let unit = unit.replace("_per_", "/").replace("hr", "h");
                sentences.push(format!(
                    "warning: {} is not monotone in {}: its margin rises from {} {unit} at {} to {} {unit} at {}; the limit found may not be the only one",
                    requirement_name(&r.verdict),
                    p.key,
                    adkit::scenario::format_number(sig(conv(e.margin0), 6)),
                    adkit::scenario::format_number(sig4(e.x0)),
                    adkit::scenario::format_number(sig(conv(e.margin1), 6)),
                    adkit::scenario::format_number(sig4(e.x1)),
                ));
            }
        }
        if p.requirements.is_empty() {
            t.notes
                .push("the scenario has no knowledge requirements ([requirements])".into());
        }
        s.push_str(&t.to_text());
        for line in sentences {
            s.push_str(&format!("  {line}\n"));
        }
        s.push('\n');
    }
    s
}

/// `adkit design --json`: per parameter its key, current value and, per
/// requirement, the answer (numbers in the key's own units; margins of
/// the search points in the requirement's SI-free output unit).
pub fn design_json(studies: &[ParameterStudy]) -> Value {
    Value::Array(
        studies
            .iter()
            .map(|p| {
                let reqs: Vec<Value> = p
                    .requirements
                    .iter()
                    .map(|r| {
                        let v = &r.verdict;
                        let (unit, _) = margin_shown(v);
                        let conv = |x: f64| match v.kind {
                            RequirementKind::AttitudeKnowledge => rad_to_arcsec(x),
                            RequirementKind::DriftKnowledge => rad_per_s_to_deg_per_hr(x),
                            _ => rad_to_deg(x),
                        };
                        let mut o = serde_json::Map::new();
                        o.insert("requirement".into(), json!(v.kind.key_name()));
                        o.insert("subject".into(), json!(v.subject));
                        o.insert(format!("required_{unit}"), json!(conv(v.required)));
                        o.insert(format!("achieved_now_{unit}"), json!(conv(v.achieved)));
                        match &r.search.limit {
                            Limit::Found { meets, fails } => {
                                o.insert("outcome".into(), json!("found"));
                                o.insert("largest_meeting".into(), json!(meets));
                                o.insert("smallest_failing".into(), json!(fails));
                                o.insert("margin".into(), json!(meets - p.current));
                                o.insert("factor".into(), json!(meets / p.current));
                            }
                            Limit::MetEverywhere { up_to } => {
                                o.insert("outcome".into(), json!("met_everywhere"));
                                o.insert("up_to".into(), json!(up_to));
                            }
                            Limit::FailsEverywhere { down_to } => {
                                o.insert("outcome".into(), json!("fails_everywhere"));
                                o.insert("down_to".into(), json!(down_to));
                            }
                            Limit::Error(e) => {
                                o.insert("outcome".into(), json!("error"));
                                o.insert("error".into(), json!(e));
                            }
                        }
                        o.insert("monotone".into(), json!(r.search.monotone.is_ok()));
                        if let Err(e) = &r.search.monotone {
                            o.insert(
                                "not_monotone_at".into(),
                                json!({"x0": e.x0, "x1": e.x1, format!("margin0_{unit}"): conv(e.margin0), format!("margin1_{unit}"): conv(e.margin1)}),
                            );
                        }
                        o.insert("evaluations".into(), json!(r.search.points.len()));
                        Value::Object(o)
                    })
                    .collect();
                json!({"key": p.key, "current": p.current, "requirements": reqs})
            })
            .collect(),
    )
}
