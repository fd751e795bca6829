//! The transient's tail (`covariance::run_tail`, what `adkit covariance`
//! steps for its series) against the whole run stepped window by window:
//! every epoch of the shown span, the final values, peaks, budget and
//! final covariances, to 1e-9 relative; and the fallbacks to the whole run.

use adkit::covariance::{run, run_tail, CovarianceResult, CovarianceSetup, SummaryMethod};
use adkit::interval::Interval;
use adkit::scenario::{load_scenario, Scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
use adkit::study::covariance as study;

use super::covariance_fast::{random_design, Rng};

const TOL: f64 = 1e-9;

/// The largest relative difference between the tail `tail` and the whole
/// run `full` (asserting the tail's epochs are exactly the whole run's
/// from `from_s` on): every stored variance, the summary's sigmas, every
/// budget share relative to its state's total, and the final covariances
/// entry by entry relative to `√(Z_ii Z_jj)`.
fn tail_difference(tail: &CovarianceResult, full: &CovarianceResult, from_s: f64) -> f64 {
    let shown: Vec<_> = full.epochs.iter().filter(|e| e.t_s >= from_s).collect();
    assert!(!tail.epochs.is_empty());
    assert_eq!(tail.epochs.len(), shown.len(), "epochs from {from_s} s");
    let rel = |a: f64, b: f64| {
        if a == b {
            0.0
        } else {
            (a - b).abs() / b.abs()
        }
    };
    let mut m = 0.0f64;
    for (a, b) in tail.epochs.iter().zip(&shown) {
        assert_eq!(a.t_s, b.t_s);
        assert_eq!(a.updated, b.updated, "at {} s", a.t_s);
        for (x, y) in [
            (a.true_prior, b.true_prior),
            (a.true_post, b.true_post),
            (a.filter_prior, b.filter_prior),
            (a.filter_post, b.filter_post),
        ] {
            for i in 0..6 {
                m = m.max(rel(x[i], y[i]));
            }
        }
    }
    let (s, t) = (tail.summary(), full.summary());
    for (x, y) in [
        (s.final_true_sigma, t.final_true_sigma),
        (s.final_filter_sigma, t.final_filter_sigma),
        (s.peak_true_prior_sigma, t.peak_true_prior_sigma),
        (s.peak_filter_prior_sigma, t.peak_filter_prior_sigma),
    ] {
        for i in 0..6 {
            m = m.max(rel(x[i], y[i]));
        }
    }
    assert_eq!(
        s.budget.iter().map(|b| b.0).collect::<Vec<_>>(),
        t.budget.iter().map(|b| b.0).collect::<Vec<_>>(),
        "budget sources"
    );
    for ((_, x), (_, y)) in s.budget.iter().zip(&t.budget) {
        for i in 0..6 {
            m = m.max((x[i] - y[i]).abs() / t.budget_total[i]);
        }
    }
    for (a, b) in [
        (&tail.final_filter_covariance, &full.final_filter_covariance),
        (&tail.final_true_covariance, &full.final_true_covariance),
    ] {
        assert_eq!(a.shape(), b.shape());
        for i in 0..b.nrows() {
            for j in 0..b.ncols() {
                let scale = (b[(i, i)] * b[(j, j)]).sqrt();
                if scale > 0.0 {
                    m = m.max((a[(i, j)] - b[(i, j)]).abs() / scale);
                }
            }
        }
    }
    assert_eq!(tail.peak_window_start_s, full.peak_window_start_s);
    m
}

fn scenario(sets: &[&str]) -> Scenario {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets)
        .unwrap()
        .scenario
}

#[test]
fn val_covariance_series_equals_the_whole_transient_on_the_paper_cases() {
    // The default (30 orbits, the last 2 shown), fused and per tracker
    // with truth-only gyro errors (the compared outputs of
    // tools/compare_outputs.sh), and a longer shown span.
    let mut worst = 0.0f64;
    for sets in [
        &[][..],
        &[
            "filter.measurement=\"per-tracker\"",
            "gyro.scale_factor_ppm_3sigma=100",
            "gyro.misalignment_arcsec_3sigma=20",
        ][..],
        &["covariance.series_orbits=5.5"][..],
    ] {
        let sc = scenario(sets);
        for case in 0..sc.covariance.cases.len() {
            let what = format!("{sets:?} {}", sc.covariance.cases[case].name);
            let full = study::analyse_case(&sc, case).unwrap();
            let tail = study::analyse_case_series(&sc, case).unwrap();
            assert_eq!(tail.name, full.name);
            assert_eq!(tail.outages, full.outages, "{what}");
            let from_s = study::series_start_s(&sc, &study::setup(&sc, case));
            assert!(from_s > 0.0);
            // Only the shown span is stored.
            let period = sc.orbit.period_s();
            let span = tail.result.epochs.last().unwrap().t_s - tail.result.epochs[0].t_s;
            assert!(
                span <= sc.covariance.series_orbits * period,
                "{what}: {span}"
            );
            assert!(tail.result.epochs.len() * 5 < full.result.epochs.len());
            let d = tail_difference(&tail.result, &full.result, from_s);
            eprintln!("{what}: largest relative difference {d:.1e}");
            assert!(d < TOL, "{what}: {d:e}");
            worst = worst.max(d);
        }
    }
    eprintln!("paper cases: largest relative difference {worst:.1e}");
}

#[test]
fn val_run_tail_equals_the_whole_run_on_20_random_designs() {
    // Random gyro and tracker grades, fused or two trackers through
    // random mountings, 0-3 gaps per orbit, both partial-window policies
    // (the designs of the fast summary's validation), each shown over
    // 1, 2.5 and 7 orbits.
    let mut rng = Rng(20_261_224);
    let mut worst = 0.0f64;
    for d in 0..20 {
        let setup = random_design(&mut rng);
        let full = run(&setup).unwrap();
        let t_end = full.epochs.last().unwrap().t_s;
        for orbits in [1.0, 2.5, 7.0] {
            let from_s = t_end - orbits * setup.peak_window_s;
            let tail = run_tail(&setup, from_s)
                .unwrap()
                .expect("the solvers apply");
            let diff = tail_difference(&tail, &full, from_s);
            assert!(diff < TOL, "design {d}, {orbits} orbits: {diff:e}");
            worst = worst.max(diff);
        }
    }
    eprintln!("20 random designs: largest relative difference {worst:.1e}");
}

/// The paper's lunar-gap setup over `orbits` orbits with `outages` instead
/// of its per-orbit gaps.
fn irregular(orbits: f64, outages: Vec<Interval>) -> CovarianceSetup {
    let sc = scenario(&[&format!("covariance.orbits={orbits}")]);
    let mut s = study::setup(&sc, 1);
    s.channels[0].outages = outages;
    s
}

#[test]
fn val_run_tail_follows_outages_that_are_not_periodic() {
    // Outages at no period: one of three hours just before the shown span,
    // one across its start, scattered short ones inside it and one that
    // reaches the end of the run; and a run whose only outage is long
    // before the span (the steady state there).
    let period = Scenario::paper_default().orbit.period_s();
    let end = 12.0 * period;
    let cases = [
        (
            "irregular",
            vec![
                Interval::new(0.5 * period, 0.6 * period),
                Interval::new(end - 2.0 * period - 10_800.0, end - 2.0 * period - 60.0),
                Interval::new(end - 2.0 * period - 33.3, end - 2.0 * period + 417.0),
                Interval::new(end - 1.3 * period, end - 1.3 * period + 95.5),
                Interval::new(end - 0.77 * period, end - 0.7 * period),
                Interval::new(end - 0.2 * period, end - 0.2 * period + 1.7),
                Interval::new(end - 300.0, end),
            ],
        ),
        ("early gap only", vec![Interval::new(1000.0, 4000.0)]),
    ];
    for (what, outages) in cases {
        let setup = irregular(12.0, outages);
        let full = run(&setup).unwrap();
        let from_s = full.epochs.last().unwrap().t_s - 2.0 * period;
        let tail = run_tail(&setup, from_s)
            .unwrap()
            .expect("the solvers apply");
        let d = tail_difference(&tail, &full, from_s);
        eprintln!("{what}: largest relative difference {d:.1e}");
        assert!(d < TOL, "{what}: {d:e}");
    }
}

#[test]
fn val_run_tail_keeps_the_whole_runs_epoch_stride() {
    // A run that keeps every 7th epoch before its last orbit: the tail
    // keeps the same ones.
    let mut rng = Rng(7);
    let mut setup = random_design(&mut rng);
    let n = (setup.duration_s / setup.update_interval_s).floor() as usize;
    let n_peak = (setup.peak_window_s / setup.update_interval_s).ceil() as usize;
    setup.max_stored_epochs = n_peak + (n - n_peak) / 7;
    let full = run(&setup).unwrap();
    assert!(full.epochs.len() < n / 2, "decimated");
    let from_s = full.epochs.last().unwrap().t_s - 3.0 * setup.peak_window_s;
    let tail = run_tail(&setup, from_s).unwrap().unwrap();
    assert!(tail_difference(&tail, &full, from_s) < TOL);
}

#[test]
fn covariance_series_falls_back_to_the_whole_run() {
    // Where the tail does not apply, `analyse_case_series` is
    // `analyse_case` itself, to the bit.
    let same = |sc: &Scenario, what: &str| {
        for case in 0..sc.covariance.cases.len() {
            let a = study::analyse_case_series(sc, case).unwrap();
            let b = study::analyse_case(sc, case).unwrap();
            assert_eq!(a.result, b.result, "{what}");
            assert_eq!(a.outages, b.outages, "{what}");
        }
    };
    // covariance.method = "transient".
    let mut sc = scenario(&["covariance.orbits=3"]);
    sc.covariance.method = SummaryMethod::Transient;
    same(&sc, "method transient");
    // A series as long as the run.
    same(
        &scenario(&["covariance.orbits=3", "covariance.series_orbits=3"]),
        "whole run shown",
    );
    same(&scenario(&["covariance.orbits=2"]), "two orbits");
    // What the fast solvers refuse: a gyro bias instability, a filter
    // tuned to other noises, a tracker harmonic, a field-of-view error,
    // carried calibration states.
    for set in [
        "gyro.bias_instability_deg_per_hr_3sigma=0.01",
        "filter.assumed_arw_deg_per_sqrt_hr_3sigma=0.02",
        "trackers.ST1.harmonics=[{multiple=1, axis=\"cross\", amplitude_arcsec=4.0, phase_deg=30.0}]",
        "trackers.ST2.fov_error_cross_arcsec_3sigma=5",
        "filter.estimate.tracker_bias=\"estimate\"",
    ] {
        let mut sets = vec!["covariance.orbits=3", set];
        if set.starts_with("trackers.") {
            sets.push("filter.measurement=\"per-tracker\"");
        }
        if set.contains("fov_error") {
            sets.push("trackers.ST2.fov_error_correlation_time_s=120");
        }
        if set.contains("bias_instability") {
            sets.push("gyro.bias_instability_correlation_time_s=300");
        }
        same(&scenario(&sets), set);
    }
    // The tail's own: from before the first epoch it is the run.
    let setup = study::setup(&scenario(&["covariance.orbits=3"]), 1);
    assert_eq!(
        run_tail(&setup, 0.0).unwrap().unwrap(),
        run(&setup).unwrap()
    );
}

#[test]
fn covariance_series_orbits_is_checked() {
    for (bad, why) in [("0.5", "1 to 20000"), ("nan", "finite"), ("inf", "finite")] {
        let sets = [format!("covariance.series_orbits={bad}")];
        let e = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets)
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("covariance.series_orbits") && e.contains(why),
            "{bad}: {e}"
        );
    }
    assert_eq!(Scenario::paper_default().covariance.series_orbits, 2.0);
}
