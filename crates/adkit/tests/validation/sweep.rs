//! The sweep and the inverse design against the single-design path: each
//! row equals the covariance study and the verdicts run on the design's
//! scenario loaded on its own (which also checks the keep-out cache and
//! the budget-free covariance), and the inverse design's limit sits on the
//! pass/fail edge of the single-design verdict.

use adkit::requirements::{verdicts, RequirementKind};
use adkit::scenario::{
    load_scenario, load_sweep_spec, ScenarioSource, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN,
};
use adkit::study::{covariance, keepout, sweep};

const BASE: [&str; 2] = ["covariance.orbits=1", "keepout.step_s=30"];

fn base() -> Vec<String> {
    BASE.map(String::from).to_vec()
}

#[test]
fn every_row_equals_the_design_run_alone() {
    let source = ScenarioSource::parse(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML).unwrap();
    let spec = load_sweep_spec(
        "spec",
        "[sweep]\n[sweep.keys]\n\"trackers.ST2.earth_limb_keepout_deg\" = [15.0, 25.0]\n\"fused_measurement.bias_arcsec_3sigma\" = [4.0, 12.0]\n",
    )
    .unwrap();
    let r = sweep::run(&source, &base(), &spec, &|| {}).unwrap();
    assert_eq!(r.rows.len(), 4);
    for row in &r.rows {
        let sets = [base(), spec.overrides(row.index)].concat();
        let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets)
            .unwrap()
            .scenario;
        let ko = keepout::analyse(&sc);
        let cases = covariance::analyse(&sc).unwrap();
        let m = row.outcome.as_ref().unwrap();
        // The sweep's covariance numbers come from the fast solvers
        // (`covariance.method = "auto"`), the single design's from the
        // transient run: equal to 1e-9 relative (they agree to ~1e-13).
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs());
        let single = verdicts(&sc, &ko, &cases);
        assert_eq!(m.verdicts.len(), single.len(), "design {}", row.index);
        for (a, b) in m.verdicts.iter().zip(&single) {
            assert_eq!(
                (a.kind, &a.subject, a.passed),
                (b.kind, &b.subject, b.passed)
            );
            assert!(
                close(a.achieved, b.achieved) && close(a.margin, b.margin),
                "{a:?} vs {b:?}"
            );
            assert_eq!(a.required, b.required);
        }
        for (h, c) in m.cases.iter().zip(&cases) {
            assert_eq!(h.name, c.name);
            for (x, y) in [
                (h.final_true_sigma, c.result.final_true_sigma()),
                (h.final_filter_sigma, c.result.final_filter_sigma()),
                (h.peak_true_prior_sigma, c.result.peak_true_prior_sigma()),
                (
                    h.peak_filter_prior_sigma,
                    c.result.peak_filter_prior_sigma(),
                ),
            ] {
                for k in 0..6 {
                    assert!(
                        close(x[k], y[k]),
                        "{} state {k}: {} vs {}",
                        h.name,
                        x[k],
                        y[k]
                    );
                }
            }
        }
        let min_limb = ko
            .cases
            .iter()
            .map(|c| c.earth_limb_margin_rad)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(m.keepout.earth_limb_rad, min_limb);
    }
}

#[test]
fn the_inverse_limit_of_an_outage_length_is_on_the_verdict_edge() {
    // The lunar gaps' length: the longest that meets each attitude
    // requirement. Checked by the verdicts of the scenario alone.
    // Two orbits: one is still in the start-up transient.
    let base = || {
        vec![
            "covariance.orbits=2".to_string(),
            "keepout.step_s=30".to_string(),
        ]
    };
    let source = ScenarioSource::parse(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML).unwrap();
    let key = "covariance.cases.lunar-gap.outages.0.duration_min";
    let studies = adkit::study::design::run(&source, &base(), &[key.to_string()]).unwrap();
    assert_eq!(studies[0].current, 12.5);
    let roll = studies[0]
        .requirements
        .iter()
        .find(|r| {
            r.verdict.kind == RequirementKind::AttitudeKnowledge && r.verdict.subject == "roll"
        })
        .unwrap();
    let adkit::study::design::Limit::Found { meets, fails } = roll.search.limit else {
        panic!("{:?}", roll.search.limit)
    };
    assert!(fails / meets <= 1.0 + adkit::study::design::TOLERANCE + 1e-12);
    let passes_at = |x: f64| {
        let mut sets = base();
        sets.push(format!("{key}={x:e}"));
        let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets)
            .unwrap()
            .scenario;
        let v = verdicts(
            &sc,
            &keepout::analyse(&sc),
            &covariance::analyse(&sc).unwrap(),
        );
        v.iter()
            .find(|v| v.kind == RequirementKind::AttitudeKnowledge && v.subject == "roll")
            .unwrap()
            .passed
    };
    assert!(passes_at(meets), "meets at {meets}");
    assert!(
        !passes_at(meets * (1.0 + 2.0 * adkit::study::design::TOLERANCE)),
        "fails above {meets}"
    );
    assert!(roll.search.monotone.is_ok());
}
