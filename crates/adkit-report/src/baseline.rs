//! The report's side-by-side section: the star-tracker design against the
//! conventional baseline on the same orbit ([`adkit::study::baseline`],
//! which computes every number here, ratios included).

use adkit::study::baseline::BaselineComparison;
use adkit::units::{rad_per_s_to_deg_per_hr, rad_to_arcsec, rad_to_deg};
use serde_json::{json, Value};

use crate::covariance::AXES;
use crate::table::Table;

/// The baseline's label in the table.
pub fn baseline_label(c: &BaselineComparison) -> String {
    match c.baseline {
        adkit::scenario::ReportBaseline::Kompsat => {
            "KOMPSAT baseline (gyros, Earth + sun sensors)".into()
        }
        adkit::scenario::ReportBaseline::None => c.baseline_name.clone(),
    }
}

/// The baseline's name in a sentence.
fn short_label(c: &BaselineComparison) -> String {
    match c.baseline {
        adkit::scenario::ReportBaseline::Kompsat => "KOMPSAT baseline".into(),
        adkit::scenario::ReportBaseline::None => c.baseline_name.clone(),
    }
}

/// A design case's label in the table.
pub fn design_label(case: &str) -> String {
    format!("star trackers, case {case}")
}

/// The section's table: per axis, the baseline and each covariance case of
/// the design, knowledge and drift 3σ (the largest a-priori true error over
/// the last orbit), and the baseline-over-design ratios (blank on the
/// baseline's own rows: a ratio of the baseline to itself says nothing).
pub fn baseline_table(c: &BaselineComparison) -> Table {
    let mut t = Table::new(
        format!(
            "Star trackers against the {} on the same orbit (3σ, largest a-priori true error over the last orbit)",
            baseline_label(c)
        ),
        &[
            "axis",
            "design",
            "knowledge [arcsec, 3σ]",
            "knowledge [deg, 3σ]",
            "drift [deg/h, 3σ]",
            "knowledge: baseline / design",
            "drift: baseline / design",
        ],
    );
    for (i, axis) in AXES.iter().enumerate() {
        let b = &c.baseline_sigma;
        t.row(vec![
            axis.to_string(),
            baseline_label(c),
            format!("{:.2}", rad_to_arcsec(3.0 * b.attitude_rad[i])),
            format!("{:.4}", rad_to_deg(3.0 * b.attitude_rad[i])),
            format!("{:.4}", rad_per_s_to_deg_per_hr(3.0 * b.bias_rad_per_s[i])),
            String::new(),
            String::new(),
        ]);
        for d in &c.designs {
            t.row(vec![
                axis.to_string(),
                design_label(&d.case),
                format!("{:.2}", rad_to_arcsec(3.0 * d.sigma.attitude_rad[i])),
                format!("{:.4}", rad_to_deg(3.0 * d.sigma.attitude_rad[i])),
                format!(
                    "{:.4}",
                    rad_per_s_to_deg_per_hr(3.0 * d.sigma.bias_rad_per_s[i])
                ),
                format!("{:.1}", d.attitude_ratio[i]),
                format!("{:.1}", d.drift_ratio[i]),
            ]);
        }
    }
    t.notes.push(format!(
        "The baseline flies this scenario's orbit and the Sun of season \"{}\", with its own sensors, gyro, filter and LVLH attitude (examples/kompsat/scenario.toml and its README.md).",
        c.season
    ));
    t.notes
        .extend(c.warnings.iter().map(|w| format!("Baseline: {w}")));
    t
}

fn span(x: &[f64; 3]) -> (f64, f64) {
    x.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        })
}

/// The comparison in words, one sentence per covariance case, from the
/// computed ratios.
pub fn baseline_sentences(c: &BaselineComparison) -> Vec<String> {
    c.designs
        .iter()
        .map(|d| {
            let (alo, ahi) = span(&d.attitude_ratio);
            let (dlo, dhi) = span(&d.drift_ratio);
            let per_axis = |r: &[f64; 3]| {
                AXES.iter()
                    .zip(r)
                    .map(|(a, x)| format!("{a} {x:.1}×"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            format!(
                "Case {}: the {}'s attitude error is {alo:.1}× to {ahi:.1}× the star-tracker design's ({}), its drift error {dlo:.1}× to {dhi:.1}× ({}).",
                d.case,
                short_label(c),
                per_axis(&d.attitude_ratio),
                per_axis(&d.drift_ratio),
            )
        })
        .collect()
}

/// The `results.json` object (`baseline_comparison`): numbers as numbers,
/// units in the key names. The ratios are given per design only; the
/// baseline's own figures carry none.
pub fn baseline_json(c: &BaselineComparison) -> Value {
    let att = |s: &adkit::covariance::StateSigma| s.attitude_rad.map(|x| rad_to_arcsec(3.0 * x));
    let drift = |s: &adkit::covariance::StateSigma| {
        s.bias_rad_per_s.map(|x| rad_per_s_to_deg_per_hr(3.0 * x))
    };
    json!({
        "baseline": c.baseline.as_str(),
        "baseline_scenario": c.baseline_name,
        "season": c.season,
        "metric": "largest a-priori true-error 3 sigma over the last orbit",
        "baseline_figures": {
            "attitude_knowledge_arcsec_3sigma": att(&c.baseline_sigma),
            "drift_deg_per_hr_3sigma": drift(&c.baseline_sigma),
        },
        "designs": c.designs.iter().map(|d| json!({
            "case": d.case,
            "attitude_knowledge_arcsec_3sigma": att(&d.sigma),
            "drift_deg_per_hr_3sigma": drift(&d.sigma),
            "attitude_ratio_baseline_over_design": d.attitude_ratio,
            "drift_ratio_baseline_over_design": d.drift_ratio,
        })).collect::<Vec<_>>(),
        "warnings": c.warnings,
    })
}
