//! The design-review report: requirement verdicts, every table and figure,
//! the paper comparison, as `index.html` (self-contained, inline SVG),
//! `report.md`, `results.json`, CSV and PNG.

use adkit::covariance::CaseResult;
use adkit::keepout::KeepoutStudy;
use adkit::requirements::{Limit, Quantity, RequirementKind, RequirementVerdict, WorstCase};
use adkit::scenario::Scenario;
use adkit::units::{rad_per_s_to_deg_per_hr, rad_to_arcsec, rad_to_deg, S_PER_MIN};
use serde_json::{json, Value};

use crate::covariance::{
    att_drift_3sigma, budget_table, case_figure, case_table, covariance_json, AXES,
};
use crate::escape::{file_part, html_attr, html_id, html_text, md_code_block, md_inline, md_line};
use crate::keepout::{keepout_csv, keepout_json, limb_table, sun_angle_figure, sun_tables};
use crate::plot::{render_png, render_svg, LinePlot, PlotError};
use crate::table::Table;
use crate::OutputFile;

/// Candidate sets listed in the report's placement JSON.
const PLACEMENT_TOP: usize = 10;

/// The Monte Carlo part of a report, prepared by the caller.
#[derive(Debug, Clone, Default)]
pub struct McSection {
    /// The `adkit montecarlo --json` object.
    pub json: Value,
    /// Summary tables.
    pub tables: Vec<Table>,
    /// Figures (file stem, plot).
    pub figures: Vec<(String, LinePlot)>,
    /// One-paragraph verdict in words.
    pub verdict: String,
    /// CSV files.
    pub csv: Vec<OutputFile>,
}

/// Everything a report is made of.
#[derive(Debug, Clone, Copy)]
pub struct ReportInputs<'a> {
    /// The scenario.
    pub sc: &'a Scenario,
    /// The resolved scenario file.
    pub document: &'a str,
    /// Keep-out study.
    pub keepout: &'a KeepoutStudy,
    /// Covariance cases.
    pub covariance: &'a [CaseResult],
    /// Whole-set placement, when run.
    pub placement: Option<&'a adkit::study::placement::SetPlacement>,
    /// Monte Carlo check, when run.
    pub montecarlo: Option<&'a McSection>,
    /// Dated mission study, when the scenario has a `[mission]`.
    pub mission: Option<(&'a adkit::mission::MissionStudy, Option<&'a CaseResult>)>,
    /// The scenario's sweep (`[sweep]`), when it has one.
    pub sweep: Option<&'a adkit::study::sweep::SweepResult>,
    /// The conventional baseline on the same orbit (`report.baseline`),
    /// when asked for ([`adkit::study::baseline::compare`]).
    pub baseline: Option<&'a adkit::study::baseline::BaselineComparison>,
}

/// One requirement's verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// What is required.
    pub requirement: String,
    /// Required value with unit.
    pub required: String,
    /// Achieved (worst) value with unit.
    pub achieved: String,
    /// Margin with unit (positive = met).
    pub margin: String,
    /// Met?
    pub pass: bool,
    /// Where the worst case is.
    pub worst_case: String,
    /// Unit of the numbers below, as it appears in the JSON key names:
    /// `deg`, `arcsec_3sigma` or `deg_per_hr_3sigma`.
    pub unit: &'static str,
    /// True when the achieved value must be at least the required one (a
    /// keep-out angle), false when at most (a knowledge error).
    pub at_least: bool,
    /// Required value, in `unit`.
    pub required_value: f64,
    /// Achieved (worst) value, in `unit`.
    pub achieved_value: f64,
    /// Margin in `unit`, positive when met.
    pub margin_value: f64,
}

impl Verdict {
    /// The `results.json` object: numbers with the unit in the key names
    /// (`required_deg`, `achieved_arcsec_3sigma`, `margin_deg_per_hr_3sigma`).
    pub fn to_json(&self) -> Value {
        let u = self.unit;
        let mut m = serde_json::Map::new();
        m.insert("requirement".into(), json!(self.requirement));
        m.insert(
            "limit".into(),
            json!(if self.at_least { "at_least" } else { "at_most" }),
        );
        m.insert(format!("required_{u}"), json!(self.required_value));
        m.insert(format!("achieved_{u}"), json!(self.achieved_value));
        m.insert(format!("margin_{u}"), json!(self.margin_value));
        m.insert("pass".into(), json!(self.pass));
        m.insert("worst_case".into(), json!(self.worst_case));
        Value::Object(m)
    }
}

/// How a verdict's values are shown: the JSON key unit, the text unit,
/// decimals and the conversion from SI.
type Shown = (&'static str, &'static str, usize, fn(f64) -> f64);

/// One library verdict in words and in the `results.json` units.
pub fn formatted(v: &RequirementVerdict) -> Verdict {
    let (json_unit, unit, digits, conv): Shown = match v.kind.quantity() {
        Quantity::Angle if v.kind == RequirementKind::AttitudeKnowledge => {
            ("arcsec_3sigma", "arcsec", 2, rad_to_arcsec)
        }
        Quantity::Angle => ("deg", "deg", 1, rad_to_deg),
        Quantity::AngularRate => ("deg_per_hr_3sigma", "deg/h", 4, rad_per_s_to_deg_per_hr),
        Quantity::Count => ("heads", "heads", 0, |x| x),
        Quantity::Duration => ("s", "s", 1, |x| x),
    };
    let limit = match v.kind.limit() {
        Limit::AtLeast => "≥",
        Limit::AtMost => "≤",
    };
    let required = format!("{limit} {:.digits$} {unit}", conv(v.required));
    let requirement = match v.kind {
        RequirementKind::SunKeepout => format!("{} Sun keep-out", v.subject),
        RequirementKind::EarthLimbKeepout => format!("{} Earth-limb keep-out", v.subject),
        RequirementKind::MoonKeepout => format!("{} Moon keep-out", v.subject),
        RequirementKind::AttitudeKnowledge => format!("Attitude knowledge, {} (3σ)", v.subject),
        RequirementKind::DriftKnowledge => format!("Drift knowledge, {} (3σ)", v.subject),
        RequirementKind::TrackersAvailable => match v.worst_case {
            WorstCase::Dated { .. } | WorstCase::None => {
                format!("Trackers available, {} (dated mission)", v.subject)
            }
            _ => format!("Trackers available, {}", v.subject),
        },
        RequirementKind::MoonOutage => format!("{} Moon keep-out (dated mission)", v.subject),
    };
    Verdict {
        requirement,
        required: if v.kind == RequirementKind::MoonKeepout {
            format!("{required} from the limb")
        } else {
            required
        },
        achieved: format!("{:.digits$} {unit}", conv(v.achieved)),
        margin: format!("{:+.digits$} {unit}", conv(v.margin)),
        pass: v.passed,
        worst_case: worst_case_text(&v.worst_case),
        unit: json_unit,
        at_least: v.kind.limit() == Limit::AtLeast,
        required_value: conv(v.required),
        achieved_value: conv(v.achieved),
        margin_value: conv(v.margin),
    }
}

/// Where a worst case is, in words.
pub fn worst_case_text(w: &WorstCase) -> String {
    match w {
        WorstCase::Scan { attitude, season } => format!("{attitude} / {season}"),
        WorstCase::EverySeason { attitude } => format!("{attitude} (every season)"),
        WorstCase::CovariancePeak { case } => format!("{case} (peak over the last orbit)"),
        WorstCase::DatedInstant { t_s } => format!(
            "dated mission, {:.2} days from its start",
            t_s / adkit::constants::S_PER_DAY
        ),
        WorstCase::Dated { interval } => format!(
            "{:.1} s to {:.1} s after the mission start ({:.1} s)",
            interval.start_s,
            interval.end_s,
            interval.duration_s()
        ),
        WorstCase::None => "none".into(),
    }
}

/// The requirement verdicts of a study
/// ([`adkit::requirements::verdicts_with_mission`]), formatted: the k-of-n
/// tracker availability (the headline keep-out verdict; with a dated
/// mission also its own), Sun and limb keep-outs per tracker, the Moon
/// keep-out of the dated mission when there is one, and attitude and drift
/// knowledge per axis (worst a-priori true error over the last orbit of
/// every covariance case).
pub fn verdicts(r: &ReportInputs) -> Vec<Verdict> {
    adkit::requirements::verdicts_with_mission(
        r.sc,
        r.keepout,
        r.covariance,
        r.mission.map(|m| m.0),
    )
    .iter()
    .map(formatted)
    .collect()
}

/// The verdict table.
pub fn verdict_table(v: &[Verdict]) -> Table {
    let mut t = Table::new(
        "Requirements",
        &[
            "requirement",
            "required",
            "achieved (worst)",
            "margin",
            "verdict",
            "worst case",
        ],
    );
    for x in v {
        t.row(vec![
            x.requirement.clone(),
            x.required.clone(),
            x.achieved.clone(),
            x.margin.clone(),
            if x.pass { "PASS".into() } else { "FAIL".into() },
            x.worst_case.clone(),
        ]);
    }
    t
}

/// The paper the embedded default reproduces.
pub const PAPER_REFERENCE: &str =
    "Rhee & Kim (KARI), Precision Attitude Determination Design Using Star Tracker";

/// The paper's published numbers beside adkit's (for the paper's scenario,
/// [`adkit::study::is_paper_study`]).
pub fn paper_tables(r: &ReportInputs) -> Vec<Table> {
    let paper_sun: [(&str, &str, [f64; 3]); 8] = [
        ("ST1", "roll+30", [40.0, 41.0, 38.0]),
        ("ST1", "roll-30", [72.0, 72.0, 68.0]),
        ("ST1", "pitch+30", [58.0, 60.0, 53.0]),
        ("ST1", "pitch-30", [58.0, 60.0, 53.0]),
        ("ST2", "roll+30", [41.0, 42.0, 38.0]),
        ("ST2", "roll-30", [72.0, 73.0, 68.0]),
        ("ST2", "pitch+30", [58.0, 60.0, 55.0]),
        ("ST2", "pitch-30", [45.0, 60.0, 55.0]),
    ];
    let seasons = ["equinox", "summer", "winter"];
    let mut t1 = Table::new(
        "Paper Tables 1-2 (min Sun angle, deg): paper / adkit (unit boresights) / the paper's method (unnormalised boresights)",
        &["tracker", "attitude", "equinox", "summer", "winter"],
    );
    for (tr, att, vals) in paper_sun {
        let mut row = vec![tr.to_string(), att.to_string()];
        for (i, s) in seasons.iter().enumerate() {
            match r.keepout.case(tr, att, s) {
                Some(c) => {
                    let a = rad_to_deg(c.min_sun.angle_rad);
                    let pm = (0.75f64.sqrt() * c.min_sun.angle_rad.cos())
                        .acos()
                        .to_degrees();
                    row.push(format!("{:.0} / {a:.1} / {pm:.1}", vals[i]));
                }
                None => row.push(format!("{:.0} / – / –", vals[i])),
            }
        }
        t1.row(row);
    }
    t1.notes.push("Table 2 pitch-30 equinox (45) is a misprint: it breaks the mirror and pitch symmetries; see docs/paper-reproduction.md.".into());
    let mut t2 = Table::new(
        "Paper Tables 4-5 (3σ): paper / adkit",
        &["case", "axis", "attitude [arcsec]", "drift [deg/h]"],
    );
    let paper_cov = [
        ("no-gap", [10.8, 10.4, 11.65], [0.012, 0.0044, 0.012]),
        ("lunar-gap", [12.0, 11.8, 12.0], [0.0122, 0.005, 0.012]),
    ];
    for (name, att, drift) in paper_cov {
        if let Some(c) = r.covariance.iter().find(|c| c.name == name) {
            let sig = if name == "no-gap" {
                c.result.final_true_sigma()
            } else {
                c.result.peak_true_prior_sigma()
            };
            let (a, d) = att_drift_3sigma(&sig);
            for i in 0..3 {
                t2.row(vec![
                    name.into(),
                    AXES[i].into(),
                    format!("{} / {:.2}", att[i], a[i]),
                    format!("{} / {:.4}", drift[i], d[i]),
                ]);
            }
        }
    }
    t2.notes.push("no-gap: end of run; lunar-gap: peak a-priori over the last orbit. The stated parameters cannot give roll ≠ yaw; see docs/paper-reproduction.md.".into());
    vec![t1, t2]
}

fn esc(s: &str) -> String {
    html_text(s)
}

fn html_table(t: &Table, class: &str, id: &str) -> String {
    let mut s = format!(
        "<table class=\"{}\" id=\"{}\"><caption>{}</caption><thead><tr>",
        html_attr(class),
        html_id(id),
        esc(&t.title)
    );
    for h in &t.headers {
        s.push_str(&format!("<th>{}</th>", esc(h)));
    }
    s.push_str("</tr></thead><tbody>");
    for r in &t.rows {
        s.push_str("<tr>");
        for c in r {
            let cls = if c == "PASS" || c.ends_with(" PASS") {
                " class=\"pass\""
            } else if c == "FAIL" || c.ends_with(" FAIL") {
                " class=\"fail\""
            } else {
                ""
            };
            s.push_str(&format!("<td{cls}>{}</td>", esc(c)));
        }
        s.push_str("</tr>");
    }
    s.push_str("</tbody></table>");
    for n in &t.notes {
        s.push_str(&format!("<p class=\"note\">{}</p>", esc(n)));
    }
    s
}

/// A rendered figure: SVG text and PNG bytes.
struct Figure {
    stem: String,
    title: String,
    svg: String,
    png: Vec<u8>,
}

fn figure(stem: &str, p: &LinePlot) -> Result<Figure, PlotError> {
    Ok(Figure {
        stem: stem.into(),
        title: p.title.clone(),
        svg: render_svg(p, 1000, 560)?,
        png: render_png(p, 1000, 560)?,
    })
}

const CSS: &str = "body{font-family:DejaVu Sans,Helvetica,Arial,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#111}\
h1{font-size:1.6em}h2{border-bottom:2px solid #333;padding-bottom:.2em;margin-top:2em}\
table{border-collapse:collapse;margin:1em 0;font-size:.9em}caption{text-align:left;font-weight:bold;padding:.3em 0}\
th,td{border:1px solid #999;padding:.25em .6em;text-align:right}th:first-child,td:first-child{text-align:left}\
th{background:#eee}.pass{background:#d9f2d9;font-weight:bold}.fail{background:#f8d0d0;font-weight:bold}\
.note{font-size:.85em;color:#444}figure{margin:1em 0}figure svg{width:100%;height:auto;border:1px solid #ccc}\
figcaption{font-size:.9em;color:#333}pre{background:#f6f6f6;padding:1em;overflow-x:auto;font-size:.8em}\
@media print{h2{page-break-before:always}figure{page-break-inside:avoid}}";

/// Builds every report file in memory.
pub fn report_files(r: &ReportInputs) -> Result<Vec<OutputFile>, PlotError> {
    let sc = r.sc;
    let verdict_list = verdicts(r);
    let vt = verdict_table(&verdict_list);
    let n_fail = verdict_list.iter().filter(|v| !v.pass).count();

    let paper = adkit::study::is_paper_study(sc);
    let mut figures = vec![figure("fig3_sun_angle", &sun_angle_figure(sc, r.keepout))?];
    for c in r.covariance {
        figures.push(figure(
            &format!("fig4_attitude_{}", file_part(&c.name)),
            &case_figure(sc, c, true, sc.covariance.series_orbits),
        )?);
        figures.push(figure(
            &format!("fig5_drift_{}", file_part(&c.name)),
            &case_figure(sc, c, false, sc.covariance.series_orbits),
        )?);
    }
    let mut dated_figures = Vec::new();
    if let Some((st, _)) = r.mission {
        for f in crate::mission::dated_figures(sc, &st.timeline, &st.dated)? {
            dated_figures.push(Figure {
                stem: f.stem,
                title: f.title,
                svg: f.svg,
                png: f.png,
            });
        }
    }
    let mut mc_figures = Vec::new();
    if let Some(mc) = r.montecarlo {
        for (stem, p) in &mc.figures {
            mc_figures.push(figure(&file_part(stem), p)?);
        }
    }

    let mut sweep_figures = Vec::new();
    if let Some(sw) = r.sweep {
        for (stem, f) in crate::sweep::sweep_figures(sw) {
            sweep_figures.push(Figure {
                svg: f.svg(1000, 560)?,
                png: f.png(1000, 560)?,
                title: f.title().to_string(),
                stem,
            });
        }
    }

    // The placement's sky maps: files, and the SVG text for the HTML.
    let sky_files = match r.placement {
        Some(p) => crate::placement::sky_map_files(sc, p)?,
        None => Vec::new(),
    };
    let sky_svgs: Vec<String> = sky_files
        .iter()
        .filter(|f| f.name.ends_with(".svg"))
        .map(|f| String::from_utf8_lossy(&f.bytes).into_owned())
        .collect();

    let mut results = json!({
        "scenario": sc.name,
        "adkit_version": env!("CARGO_PKG_VERSION"),
        "verdicts": verdict_list.iter().map(Verdict::to_json).collect::<Vec<_>>(),
        // The published study the report is compared with, or null.
        "reference_comparison": paper.then_some(PAPER_REFERENCE),
        "keepout": keepout_json(sc, r.keepout),
        "covariance": covariance_json(sc, r.covariance),
        "montecarlo": r.montecarlo.map(|m| m.json.clone()),
        "mission": r.mission.map(|(st, case)| crate::mission::mission_json(sc, st, case)),
        "placement": r.placement.map(|p| crate::placement::set_placement_json(sc, p, PLACEMENT_TOP)),
    });
    if let Some(sw) = r.sweep {
        results["sweep"] = crate::sweep::sweep_json(sw);
    }
    if let Some(b) = r.baseline {
        results["baseline_comparison"] = crate::baseline::baseline_json(b);
    }

    // Markdown.
    let mut md = format!("# adkit design report: {}\n\n", md_inline(&sc.name));
    md.push_str(&format!(
        "{} of {} requirements met.\n\n",
        verdict_list.len() - n_fail,
        verdict_list.len()
    ));
    md.push_str(&vt.to_markdown());
    md.push_str("\n## Star-tracker keep-out\n\n");
    for t in sun_tables(sc, r.keepout) {
        md.push_str(&t.to_markdown());
        md.push('\n');
    }
    md.push_str(&limb_table(sc, r.keepout).to_markdown());
    md.push_str("\n![Sun angle](fig3_sun_angle.png)\n\n## Covariance analysis\n\n");
    for c in r.covariance {
        md.push_str(&case_table(c).to_markdown());
        md.push('\n');
        md.push_str(&budget_table(c).to_markdown());
        if let Some(t) = crate::covariance::estimated_table(c) {
            md.push('\n');
            md.push_str(&t.to_markdown());
        }
        md.push_str(&format!(
            "\n![attitude](fig4_attitude_{0}.png)\n![drift](fig5_drift_{0}.png)\n\n",
            file_part(&c.name)
        ));
    }
    if let Some(b) = r.baseline {
        md.push_str("## Star trackers against the conventional baseline\n\n");
        for p in crate::baseline::baseline_sentences(b) {
            md.push_str(&md_line(&p));
            md.push_str("\n\n");
        }
        md.push_str(&crate::baseline::baseline_table(b).to_markdown());
        md.push('\n');
    }
    if let Some(mc) = r.montecarlo {
        md.push_str("## Monte Carlo check\n\n");
        md.push_str(&md_line(&mc.verdict));
        md.push_str("\n\n");
        for t in &mc.tables {
            md.push_str(&t.to_markdown());
            md.push('\n');
        }
        for (stem, _) in &mc.figures {
            let stem = file_part(stem);
            md.push_str(&format!("![{}]({stem}.png)\n", md_inline(&stem)));
        }
    }
    if let Some((st, case)) = r.mission {
        md.push_str("\n## Dated mission: real keep-out outages\n\n");
        md.push_str(&crate::mission::timeline_table(sc, &st.timeline).to_markdown());
        md.push('\n');
        md.push_str(&md_code_block(&crate::mission::mission_summary(
            sc, st, case,
        )));
        if !st.outage_selection.candidates.is_empty() {
            md.push('\n');
            md.push_str(
                &crate::mission::candidates_table(sc, &st.timeline, &st.outage_selection)
                    .to_markdown(),
            );
        }
        md.push('\n');
        for f in &dated_figures {
            md.push_str(&format!("![{}]({}.png)\n", md_inline(&f.title), f.stem));
        }
    }
    if let Some(sw) = r.sweep {
        md.push_str("\n## Trade study (sweep)\n\n");
        md.push_str(&crate::sweep::sweep_text_table(sw).to_markdown());
        md.push_str("\nThe whole table, with every metric: `sweep.csv`.\n\n");
        for f in &sweep_figures {
            md.push_str(&format!("![{}]({}.png)\n", md_inline(&f.stem), f.stem));
        }
    }
    if let Some(p) = r.placement {
        md.push_str("\n## Star-tracker placement\n\n");
        for t in crate::placement::placement_tables(p) {
            md.push_str(&t.to_markdown());
            md.push('\n');
        }
        for m in &p.sky_maps {
            let stem = crate::placement::sky_map_stem(&m.head);
            md.push_str(&format!("![{}]({stem}.png)\n", md_inline(&stem)));
        }
    }
    if paper {
        md.push_str("\n## Comparison with the paper\n\n");
        for t in paper_tables(r) {
            md.push_str(&t.to_markdown());
            md.push('\n');
        }
    }

    // HTML.
    let mut h = String::with_capacity(1 << 20);
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">");
    h.push_str(&format!(
        "<title>adkit report: {}</title><style>{CSS}</style></head><body>",
        esc(&sc.name)
    ));
    h.push_str(&format!("<h1>adkit design report: {}</h1>", esc(&sc.name)));
    h.push_str(&format!(
        "<p id=\"summary\" class=\"{}\">{} of {} requirements met.</p>",
        if n_fail == 0 { "pass" } else { "fail" },
        verdict_list.len() - n_fail,
        verdict_list.len()
    ));
    h.push_str(&html_table(&vt, "verdicts", "verdicts"));
    h.push_str(&format!(
        "<p class=\"note\">Orbit {:.0} km, inclination {:.2} deg, period {:.2} min. Knowledge verdicts use the largest a-priori true-error 3σ over the last orbit of every covariance case.</p>",
        sc.orbit.altitude_km,
        rad_to_deg(sc.orbit.inclination_rad),
        sc.orbit.period_s() / S_PER_MIN
    ));
    let fig_html = |f: &Figure| {
        format!(
            "<figure class=\"plot\" id=\"{}\">{}<figcaption>{}</figcaption></figure>",
            html_id(&f.stem),
            f.svg,
            esc(&f.title)
        )
    };
    h.push_str("<h2 id=\"keepout\">Star-tracker keep-out</h2>");
    for (i, t) in sun_tables(sc, r.keepout).iter().enumerate() {
        h.push_str(&html_table(t, "data", &format!("sun-table-{i}")));
    }
    h.push_str(&html_table(
        &limb_table(sc, r.keepout),
        "data",
        "limb-table",
    ));
    h.push_str(&fig_html(&figures[0]));
    let mut vio = Table::new(
        "Keep-out violation intervals",
        &[
            "tracker",
            "attitude",
            "season",
            "body",
            "start [s]",
            "end [s]",
            "duration [s]",
        ],
    );
    for c in &r.keepout.cases {
        for v in &c.violations {
            vio.row(vec![
                c.tracker.clone(),
                c.attitude.clone(),
                c.season.clone(),
                v.body.as_str().into(),
                format!("{:.1}", v.interval.start_s),
                format!("{:.1}", v.interval.end_s),
                format!("{:.1}", v.interval.duration_s()),
            ]);
        }
    }
    if vio.rows.is_empty() {
        vio.notes.push("No violations.".into());
    }
    h.push_str(&html_table(&vio, "data", "violations"));
    h.push_str("<h2 id=\"covariance\">Covariance analysis</h2>");
    for (i, c) in r.covariance.iter().enumerate() {
        h.push_str(&html_table(
            &case_table(c),
            "data",
            &format!("cov-table-{}", c.name),
        ));
        h.push_str(&html_table(
            &budget_table(c),
            "data",
            &format!("budget-{}", c.name),
        ));
        if let Some(t) = crate::covariance::estimated_table(c) {
            h.push_str(&html_table(&t, "data", &format!("estimated-{}", c.name)));
        }
        h.push_str(&fig_html(&figures[1 + 2 * i]));
        h.push_str(&fig_html(&figures[2 + 2 * i]));
    }
    if let Some(b) = r.baseline {
        h.push_str("<h2 id=\"baseline\">Star trackers against the conventional baseline</h2>");
        for p in crate::baseline::baseline_sentences(b) {
            h.push_str(&format!("<p class=\"baseline-ratio\">{}</p>", esc(&p)));
        }
        h.push_str(&html_table(
            &crate::baseline::baseline_table(b),
            "data",
            "baseline-table",
        ));
    }
    if let Some(mc) = r.montecarlo {
        h.push_str("<h2 id=\"montecarlo\">Monte Carlo check</h2>");
        h.push_str(&format!("<p>{}</p>", esc(&mc.verdict)));
        for (i, t) in mc.tables.iter().enumerate() {
            h.push_str(&html_table(t, "data", &format!("mc-table-{i}")));
        }
        for f in &mc_figures {
            h.push_str(&fig_html(f));
        }
    }
    if let Some((st, case)) = r.mission {
        h.push_str("<h2 id=\"mission\">Dated mission: real keep-out outages</h2>");
        h.push_str(&html_table(
            &crate::mission::timeline_table(sc, &st.timeline),
            "data",
            "mission-table",
        ));
        h.push_str(&format!(
            "<pre>{}</pre>",
            esc(&crate::mission::mission_summary(sc, st, case))
        ));
        if !st.outage_selection.candidates.is_empty() {
            h.push_str(&html_table(
                &crate::mission::candidates_table(sc, &st.timeline, &st.outage_selection),
                "data",
                "mission-candidates",
            ));
        }
        for f in &dated_figures {
            h.push_str(&fig_html(f));
        }
    }
    if let Some(sw) = r.sweep {
        h.push_str("<h2 id=\"sweep\">Trade study (sweep)</h2>");
        h.push_str(&html_table(
            &crate::sweep::sweep_text_table(sw),
            "data",
            "sweep-table",
        ));
        h.push_str("<p class=\"note\">The whole table, with every metric: sweep.csv.</p>");
        for f in &sweep_figures {
            h.push_str(&fig_html(f));
        }
    }
    if let Some(p) = r.placement {
        h.push_str("<h2 id=\"placement\">Star-tracker placement</h2>");
        for (i, t) in crate::placement::placement_tables(p).iter().enumerate() {
            h.push_str(&html_table(t, "data", &format!("placement-{i}")));
        }
        for (m, svg) in p.sky_maps.iter().zip(&sky_svgs) {
            h.push_str(&format!(
                "<figure class=\"plot\" id=\"{}\">{}<figcaption>{}</figcaption></figure>",
                html_id(&crate::placement::sky_map_stem(&m.head)),
                svg,
                esc(&format!("Sky map of {}: worst Sun/Earth-limb margin over the body-frame sphere, the chosen boresights (crosses), the obstruction cones (dashed) and the keep-out boundary (margin 0, black).", m.head))
            ));
        }
    }
    if paper {
        h.push_str("<h2 id=\"paper\">Comparison with the paper</h2><p>Rhee &amp; Kim (KARI), <em>Precision Attitude Determination Design Using Star Tracker</em>. Where the paper is wrong adkit keeps the physically right value; docs/paper-reproduction.md explains every difference.</p>");
        for (i, t) in paper_tables(r).iter().enumerate() {
            h.push_str(&html_table(t, "data", &format!("paper-{i}")));
        }
    }
    h.push_str(&format!(
        "<h2 id=\"scenario\">Scenario</h2><pre>{}</pre>",
        esc(r.document)
    ));
    h.push_str(&format!(
        "<p class=\"note\">Generated by adkit {}.</p></body></html>\n",
        env!("CARGO_PKG_VERSION")
    ));

    let mut files = vec![
        OutputFile::text("index.html", h),
        OutputFile::text("report.md", md),
        OutputFile::text(
            "results.json",
            serde_json::to_string_pretty(&results).expect("JSON") + "\n",
        ),
        OutputFile::text("scenario.toml", r.document.to_string()),
    ];
    files.extend(keepout_csv(sc, r.keepout));
    files.extend(r.covariance.iter().flat_map(crate::covariance::case_csv));
    if let Some(mc) = r.montecarlo {
        files.extend(mc.csv.iter().cloned());
    }
    if let Some(sw) = r.sweep {
        files.extend(crate::sweep::sweep_table_files(sw));
    }
    if let Some(p) = r.placement {
        files.extend(crate::placement::candidates_csv(sc, p));
        files.extend(sky_files);
    }
    for f in figures
        .into_iter()
        .chain(mc_figures)
        .chain(dated_figures)
        .chain(sweep_figures)
    {
        files.push(OutputFile::binary(format!("{}.png", f.stem), f.png));
        files.push(OutputFile::text(format!("{}.svg", f.stem), f.svg));
    }
    Ok(files)
}
