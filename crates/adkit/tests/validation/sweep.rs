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
        assert_eq!(m.keepout.unwrap().earth_limb_rad, min_limb);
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

// ---- Sweeps and the inverse design on a scenario without star trackers
// (gyros, Earth horizon and fine sun sensors: the covariance engine's
// two-axis path).

fn kompsat() -> (String, String) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/kompsat/scenario.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    (path.display().to_string(), text)
}

#[test]
fn a_kompsat_sweep_row_equals_the_direct_covariance_run() {
    // Earth-sensor noise, sun-sensor noise and the update interval: every
    // design against the covariance study of the file loaded on its own
    // (`load_scenario` with the design's `--set`s, the budgeted transient
    // run of `adkit covariance`), to 1e-12 relative.
    let (origin, text) = kompsat();
    let source = ScenarioSource::parse(&origin, &text).unwrap();
    let base = vec!["covariance.orbits=1.2".to_string()];
    let spec = load_sweep_spec(
        "spec",
        "[sweep]\nmode = \"zip\"\n[sweep.keys]\n\"earth_sensors.ES1.noise_roll_deg_3sigma\" = [0.02, 0.0374, 0.08]\n\"sun_sensors.FSS1.noise_deg_1sigma\" = [0.1, 0.032, 0.05]\n\"filter.update_interval_s\" = [10.0, 5.0, 10.0]\n",
    )
    .unwrap();
    let r = sweep::run(&source, &base, &spec, &|| {}).unwrap();
    assert_eq!(r.rows.len(), 3);
    let mut peaks_roll = Vec::new();
    for row in &r.rows {
        let sets = [base.clone(), spec.overrides(row.index)].concat();
        let sc = load_scenario(&origin, &text, &sets).unwrap().scenario;
        assert!(sc.trackers.is_empty() && sc.two_axis.any());
        let cases = covariance::analyse(&sc).unwrap();
        let m = row.outcome.as_ref().unwrap();
        assert!(m.keepout.is_none(), "no trackers, no keep-out margins");
        // Only the knowledge verdicts (3 axes × attitude and drift).
        assert_eq!(m.verdicts.len(), 6);
        assert!(m.verdicts.iter().all(|v| matches!(
            v.kind,
            RequirementKind::AttitudeKnowledge | RequirementKind::DriftKnowledge
        )));
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs());
        assert_eq!(m.cases.len(), cases.len());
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
                        "design {} state {k}: {} vs {}",
                        row.index,
                        x[k],
                        y[k]
                    );
                }
            }
            // Each knowledge verdict is the direct run's 3σ peak.
            for v in &m.verdicts {
                let axis = ["roll", "pitch", "yaw"]
                    .iter()
                    .position(|a| *a == v.subject)
                    .unwrap();
                let k = axis
                    + if v.kind == RequirementKind::DriftKnowledge {
                        3
                    } else {
                        0
                    };
                let direct = 3.0 * c.result.peak_true_prior_sigma()[k];
                assert!(close(v.achieved, direct), "{v:?} vs {direct}");
                assert_eq!(v.passed, direct <= v.required);
            }
        }
        peaks_roll.push(m.cases[0].peak_true_prior_sigma[0]);
    }
    // The swept keys reach the run: no two designs alike.
    for i in 0..peaks_roll.len() {
        for j in 0..i {
            assert_ne!(peaks_roll[i], peaks_roll[j], "designs {j} and {i}");
        }
    }
}

#[test]
fn more_earth_sensor_noise_or_gyro_noise_gives_larger_kompsat_errors() {
    // Without the radiance error the filter's model is the truth's, so its
    // covariance is the true one and (Kalman optimality) grows with every
    // noise in the model: more Earth-sensor noise, larger roll and pitch
    // knowledge error; more angle random walk, larger errors on all axes.
    let (origin, text) = kompsat();
    let source = ScenarioSource::parse(&origin, &text).unwrap();
    let base: Vec<String> = [
        "covariance.orbits=1.2",
        "earth_radiance.roll_deg_3sigma=0",
        "earth_radiance.pitch_deg_3sigma=0",
    ]
    .map(String::from)
    .into();
    let es = load_sweep_spec(
        "spec",
        "[sweep]\nmode = \"zip\"\n[sweep.keys]\n\"earth_sensors.ES1.noise_roll_deg_3sigma\" = [0.02, 0.0374, 0.08]\n\"earth_sensors.ES2.noise_roll_deg_3sigma\" = [0.02, 0.0374, 0.08]\n\"earth_sensors.ES1.noise_pitch_deg_3sigma\" = [0.02, 0.0329, 0.08]\n\"earth_sensors.ES2.noise_pitch_deg_3sigma\" = [0.02, 0.0329, 0.08]\n",
    )
    .unwrap();
    let arw = load_sweep_spec(
        "spec",
        "[sweep]\n[sweep.keys]\n\"gyro.arw_deg_per_sqrt_s_3sigma\" = { log_from = 2.9e-6, to = 2.4e-5, count = 3 }\n",
    )
    .unwrap();
    for (spec, axes) in [(&es, &[0usize, 1][..]), (&arw, &[0, 1, 2][..])] {
        let r = sweep::run(&source, &base, spec, &|| {}).unwrap();
        let m: Vec<&sweep::DesignMetrics> =
            r.rows.iter().map(|r| r.outcome.as_ref().unwrap()).collect();
        for w in m.windows(2) {
            let (a, b) = (&w[0].cases[0], &w[1].cases[0]);
            for &k in axes {
                assert!(
                    b.peak_true_prior_sigma[k] > a.peak_true_prior_sigma[k]
                        && b.final_true_sigma[k] > a.final_true_sigma[k],
                    "{:?} axis {k}: {:?} then {:?}",
                    spec.keys[0].path,
                    a.peak_true_prior_sigma,
                    b.peak_true_prior_sigma
                );
            }
        }
        // Matched: the filter's sigma is the true one.
        for d in &m {
            let c = &d.cases[0];
            for k in 0..6 {
                let (t, f) = (c.final_true_sigma[k], c.final_filter_sigma[k]);
                assert!((t / f - 1.0).abs() < 1e-9, "{k}: {t} vs {f}");
            }
        }
    }
}

#[test]
fn a_bad_sweep_key_on_kompsat_is_named() {
    let (origin, text) = kompsat();
    let source = ScenarioSource::parse(&origin, &text).unwrap();
    for (key, needles) in [
        (
            "earth_sensors.ES9.noise_roll_deg_3sigma",
            &["ES9", "ES1, ES2"][..],
        ),
        (
            "trackers.ST1.nea_arcsec_3sigma",
            &["no [[trackers]] entries"][..],
        ),
        (
            "earth_sensors.ES1.noise_rol_deg_3sigma",
            &["noise_rol_deg_3sigma"][..],
        ),
    ] {
        let spec = load_sweep_spec(
            "spec",
            &format!("[sweep]\n[sweep.keys]\n\"{key}\" = [0.05]\n"),
        )
        .unwrap();
        let e = sweep::run(&source, &[], &spec, &|| {})
            .unwrap_err()
            .to_string();
        assert!(e.contains(&format!("sweep.keys.\"{key}\"")), "{e}");
        for n in needles {
            assert!(e.contains(n), "{key}: {n} in {e}");
        }
    }
}

#[test]
fn the_inverse_limit_of_the_kompsat_radiance_is_on_the_verdict_edge() {
    // The largest pitch radiance error that meets the pitch knowledge
    // requirement, checked by the verdicts of the scenario loaded alone.
    let (origin, text) = kompsat();
    let source = ScenarioSource::parse(&origin, &text).unwrap();
    let base = || {
        vec![
            "covariance.orbits=1.05".to_string(),
            "filter.update_interval_s=30".to_string(),
        ]
    };
    let key = "earth_radiance.pitch_deg_3sigma";
    let studies = adkit::study::design::run(&source, &base(), &[key.to_string()]).unwrap();
    assert_eq!(studies[0].current, 0.087);
    let pitch = studies[0]
        .requirements
        .iter()
        .find(|r| {
            r.verdict.kind == RequirementKind::AttitudeKnowledge && r.verdict.subject == "pitch"
        })
        .unwrap();
    let adkit::study::design::Limit::Found { meets, fails } = pitch.search.limit else {
        panic!("{:?}", pitch.search.limit)
    };
    assert!(fails / meets <= 1.0 + adkit::study::design::TOLERANCE + 1e-12);
    let pitch_passes_at = |x: f64| {
        let mut sets = base();
        sets.push(format!("{key}={x:e}"));
        let sc = load_scenario(&origin, &text, &sets).unwrap().scenario;
        let cases = covariance::analyse(&sc).unwrap();
        3.0 * cases[0].result.peak_true_prior_sigma()[1]
            <= sc.requirements.attitude_knowledge_rad_3sigma.unwrap()[1]
    };
    assert!(pitch_passes_at(meets), "meets at {meets}");
    assert!(
        !pitch_passes_at(meets * (1.0 + 2.0 * adkit::study::design::TOLERANCE)),
        "fails above {meets}"
    );
    assert!(pitch.search.monotone.is_ok());
}
