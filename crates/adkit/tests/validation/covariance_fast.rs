//! The fast covariance solvers (steady state, periodic outages) against the
//! transient run, window by window, on the paper's cases and on random
//! designs.

use adkit::covariance::{
    run, summary, Channel, CovarianceSetup, CovarianceSummary, PartialWindowPolicy, SummaryMethod,
};
use adkit::interval::Interval;
use adkit::scenario::{load_scenario, Scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
use adkit::sensors::{GyroModel, TrackerNoise};
use adkit::units::*;
use nalgebra::{Matrix3, Rotation3, Vector3};

/// Relative agreement of two summaries: every sigma to `tol`, and every
/// budget share to `tol` of the total variance of its state.
fn assert_close(fast: &CovarianceSummary, slow: &CovarianceSummary, tol: f64, what: &str) {
    let pairs = [
        ("final true", fast.final_true_sigma, slow.final_true_sigma),
        (
            "final filter",
            fast.final_filter_sigma,
            slow.final_filter_sigma,
        ),
        (
            "peak true",
            fast.peak_true_prior_sigma,
            slow.peak_true_prior_sigma,
        ),
        (
            "peak filter",
            fast.peak_filter_prior_sigma,
            slow.peak_filter_prior_sigma,
        ),
    ];
    for (name, a, b) in pairs {
        for i in 0..6 {
            let r = (a[i] / b[i] - 1.0).abs();
            assert!(
                r < tol,
                "{what}: {name} state {i}: {} vs {} ({r:e})",
                a[i],
                b[i]
            );
        }
    }
    let total = slow.budget_total;
    for i in 0..6 {
        let r = (fast.budget_total[i] / total[i] - 1.0).abs();
        assert!(r < tol, "{what}: budget total state {i}: ({r:e})");
    }
    assert_eq!(
        fast.budget.iter().map(|b| b.0).collect::<Vec<_>>(),
        slow.budget.iter().map(|b| b.0).collect::<Vec<_>>(),
        "{what}: budget sources"
    );
    for ((src, a), (_, b)) in fast.budget.iter().zip(&slow.budget) {
        for i in 0..6 {
            let d = (a[i] - b[i]).abs() / total[i];
            assert!(
                d < tol,
                "{what}: budget {src:?} state {i}: {} vs {} ({d:e})",
                a[i],
                b[i]
            );
        }
    }
}

/// The largest relative difference, as [`assert_close`] measures it.
fn max_rel(a: &CovarianceSummary, b: &CovarianceSummary) -> f64 {
    let mut m = 0.0f64;
    for (x, y) in [
        (a.final_true_sigma, b.final_true_sigma),
        (a.final_filter_sigma, b.final_filter_sigma),
        (a.peak_true_prior_sigma, b.peak_true_prior_sigma),
        (a.peak_filter_prior_sigma, b.peak_filter_prior_sigma),
    ] {
        for i in 0..6 {
            m = m.max((x[i] / y[i] - 1.0).abs());
        }
    }
    for ((_, x), (_, y)) in a.budget.iter().zip(&b.budget) {
        for i in 0..6 {
            m = m.max((x[i] - y[i]).abs() / b.budget_total[i]);
        }
    }
    m
}

pub(crate) fn check(setup: &CovarianceSetup, what: &str) {
    let mut s = setup.clone();
    s.compute_budget = true;
    let slow = run(&s).unwrap().summary();
    let fast = summary(&s, SummaryMethod::Steady).unwrap();
    assert_close(&fast, &slow, 1e-6, what);
    // Shown with --nocapture: the agreement actually reached.
    eprintln!(
        "{what}: largest relative difference {:.1e}",
        max_rel(&fast, &slow)
    );
    // The summary's transient method is the run itself.
    assert_eq!(summary(&s, SummaryMethod::Transient).unwrap(), slow);
}

#[test]
fn val_fast_summary_equals_transient_on_the_paper_cases() {
    for measurement in ["fused", "per-tracker"] {
        let sets = [format!("filter.measurement=\"{measurement}\"")];
        let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets)
            .unwrap()
            .scenario;
        for case in 0..sc.covariance.cases.len() {
            let setup = adkit::study::covariance::setup(&sc, case);
            check(
                &setup,
                &format!("{measurement} {}", sc.covariance.cases[case].name),
            );
        }
    }
}

#[test]
fn val_summarise_case_follows_covariance_method() {
    let sc = Scenario::paper_default();
    for case in 0..2 {
        let slow = adkit::study::covariance::analyse_case(&sc, case)
            .unwrap()
            .result
            .summary();
        let auto = adkit::study::covariance::summarise_case(&sc, case).unwrap();
        assert_close(&auto, &slow, 1e-6, "auto");
        let mut tr = sc.clone();
        tr.covariance.method = SummaryMethod::Transient;
        assert_eq!(
            adkit::study::covariance::summarise_case(&tr, case).unwrap(),
            slow
        );
    }
}

/// A SplitMix64 stream mapped to [0, 1).
pub(crate) struct Rng(pub(crate) u64);
impl Rng {
    pub(crate) fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Log-uniform in [lo, hi].
    fn log(&mut self, lo: f64, hi: f64) -> f64 {
        (lo.ln() + self.next() * (hi / lo).ln()).exp()
    }
    fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[((self.next() * xs.len() as f64) as usize).min(xs.len() - 1)]
    }
}

/// A random design within the validated ranges: gyro grade (ARW, RRW,
/// truth-only scale factor and misalignment), tracker NEA and bias, update
/// interval and sample period, fused or two trackers through their
/// mountings, and per-orbit outages (count, length, phase; all trackers
/// or one), over a 98-min orbit that is not a whole number of windows.
pub(crate) fn random_design(rng: &mut Rng) -> CovarianceSetup {
    let period = 98.0 * 60.0 + rng.next() * 7.3;
    let w0 = 2.0 * std::f64::consts::PI / period;
    let update = rng.pick(&[2.0, 5.0, 10.0, 20.0, 30.0]);
    let per_tracker = rng.next() < 0.5;
    let truth_gyro = rng.next() < 0.5;
    let n_ch = if per_tracker { 2 } else { 1 };
    let count = rng.pick(&[0u32, 1, 2, 3]);
    let gap_s = rng.log(60.0, 1200.0);
    let first_s = rng.next() * period / 2.0;
    let one_blind = per_tracker && rng.next() < 0.5;
    let channels = (0..n_ch)
        .map(|c| {
            let sample = rng.pick(&[0.25, 0.5, 1.0]);
            let sample = if update < sample { update } else { sample };
            let nea = arcsec_to_rad(rng.log(1.0, 60.0) / 3.0);
            let dcm: Matrix3<f64> = if per_tracker {
                *Rotation3::from_euler_angles(
                    rng.next() * 3.0,
                    rng.next() * 3.0 - 1.5,
                    rng.next() * 3.0,
                )
                .matrix()
            } else {
                Matrix3::identity()
            };
            let n_orbits = 40;
            let outages = if one_blind && c == 1 {
                vec![]
            } else {
                (0..n_orbits)
                    .flat_map(|k| {
                        (0..count).map(move |j| {
                            let t0 = k as f64 * period
                                + first_s
                                + f64::from(j) * period / f64::from(count);
                            Interval::new(t0, t0 + gap_s)
                        })
                    })
                    .collect()
            };
            Channel {
                name: format!("t{c}"),
                dcm_body_from_sensor: dcm,
                noise: {
                    let nea_about_boresight_rad = nea * rng.log(1.0, 8.0);
                    let bias_rad = arcsec_to_rad(rng.log(0.5, 30.0) / 3.0);
                    TrackerNoise {
                        sample_period_s: sample,
                        nea_cross_rad: nea,
                        nea_about_boresight_rad,
                        bias_rad,
                        bias_about_boresight_rad: bias_rad,
                    }
                },
                outages,
                errors: Default::default(),
            }
        })
        .collect();
    let orbits = rng.pick(&[10.0, 16.0, 24.0]);
    CovarianceSetup {
        gyro: GyroModel {
            arw_rad_per_sqrt_s: deg_to_rad(rng.log(1e-6, 1e-4) / 3.0),
            rrw_rad_per_sqrt_s3: deg_to_rad(rng.log(5e-9, 5e-7) / 3.0),
            initial_bias_sigma_rad_per_s: deg_per_hr_to_rad_per_s(rng.log(0.01, 10.0) / 3.0),
            sample_period_s: 0.25,
            scale_factor_sigma: if truth_gyro {
                rng.log(1e-6, 1e-3) / 3.0
            } else {
                0.0
            },
            misalignment_sigma_rad: if truth_gyro {
                arcsec_to_rad(rng.log(1.0, 100.0) / 3.0)
            } else {
                0.0
            },
            bias_gm_sigma_rad_per_s: 0.0,
            bias_gm_correlation_time_s: 0.0,
            assumed_arw_rad_per_sqrt_s: None,
            assumed_rrw_rad_per_sqrt_s3: None,
        },
        channels,
        update_interval_s: update,
        partial_windows: if rng.next() < 0.5 {
            PartialWindowPolicy::Skip
        } else {
            PartialWindowPolicy::UseValidSamples
        },
        initial_attitude_sigma_rad: arcsec_to_rad(rng.log(5.0, 300.0) / 3.0),
        duration_s: orbits * period,
        // LVLH hold with small offsets: pitch at orbit rate plus a little.
        body_rate: Vector3::new(
            (rng.next() - 0.5) * 0.2 * w0,
            -w0,
            (rng.next() - 0.5) * 0.2 * w0,
        )
        .into(),
        peak_window_s: period,
        truth_has_tracker_bias: true,
        compute_budget: true,
        max_stored_epochs: adkit::covariance::MAX_STORED_EPOCHS,
        store_peak_window_only: false,
        split_budget: false,
        estimate: Default::default(),
    }
}

#[test]
fn val_fast_summary_equals_transient_on_20_random_designs() {
    let mut rng = Rng(20_261_218);
    for d in 0..20 {
        let setup = random_design(&mut rng);
        check(&setup, &format!("design {d}"));
    }
}
