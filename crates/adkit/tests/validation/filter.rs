//! The flight MEKF against the covariance engine, and its numerical health
//! over a long run with outages.

use adkit::attitude::{AttitudeProfile, EulerOffsets, LvlhHold};
use adkit::covariance::{self, Channel, CovarianceSetup, PartialWindowPolicy};
use adkit::filter::{rotation_step, Mekf, MekfConfig};
use adkit::interval::Interval;
use adkit::montecarlo::{RunOutcome, RunPlan};
use adkit::units::*;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::montecarlo::{paper_profile, paper_setup};

/// A tracker mounting with +z on `boresight` (x completes a right-handed
/// triad with the body y axis).
fn mounting(boresight: Vector3<f64>) -> Matrix3<f64> {
    let z = boresight.normalize();
    let x = Vector3::y().cross(&z).normalize();
    let y = z.cross(&x);
    Matrix3::from_columns(&[x, y, z])
}

/// Two trackers (the paper's boresights), anisotropic noise, different
/// sample periods, and outages that cut windows part-way (channel 0) and
/// whole windows (channel 1), on a 30°-roll LVLH hold (a body rate with two
/// non-zero components).
pub(crate) fn two_tracker_setup(policy: PartialWindowPolicy) -> (CovarianceSetup, LvlhHold) {
    let hold = LvlhHold::new(
        paper_profile().orbit,
        EulerOffsets::from_deg(30.0, 0.0, 0.0),
    );
    let mut s = paper_setup(false, 3000.0);
    s.body_rate = hold.body_rate_body(0.0).into();
    s.partial_windows = policy;
    let noise = |per: f64| adkit::sensors::TrackerNoise {
        sample_period_s: per,
        nea_cross_rad: arcsec_to_rad(5.0),
        nea_about_boresight_rad: arcsec_to_rad(40.0),
        bias_rad: 0.0,
        bias_about_boresight_rad: 0.0,
    };
    s.channels = vec![
        Channel {
            name: "st1".into(),
            dcm_body_from_sensor: mounting(Vector3::new(0.5, -0.5, -0.5)),
            noise: noise(0.5),
            outages: vec![Interval::new(503.2, 731.7), Interval::new(1800.0, 1900.0)],
            errors: Default::default(),
        },
        Channel {
            name: "st2".into(),
            dcm_body_from_sensor: mounting(Vector3::new(-0.5, -0.5, -0.5)),
            noise: noise(1.0),
            outages: vec![Interval::new(600.0, 1200.0), Interval::new(1955.5, 2004.5)],
            errors: Default::default(),
        },
    ];
    (s, hold)
}

fn in_outage(outages: &[Interval], t: f64) -> bool {
    outages.iter().any(|o| o.contains(t))
}

#[test]
fn val_filter_covariance_equals_covariance_engine() {
    // Noise-free sensors and zero bias: every residual is zero to rounding,
    // so b̂ stays 0, ω̂ = ω and the filter's covariance recursion runs on
    // exactly the model the covariance engine uses. The two are independent
    // codes (per-sample augmentation with fixed-size blocks vs. the dense
    // window map of the augmented state), so they must agree to rounding:
    // they do to 2.3e-13 relative; 1e-11 leaves a margin of 40 and is far
    // below any modelling error (a missing cross term or a wrong R changes
    // the variances at the 1e-2 level or more).
    for policy in [
        PartialWindowPolicy::Skip,
        PartialWindowPolicy::UseValidSamples,
    ] {
        let (s, hold) = two_tracker_setup(policy);
        let cov = covariance::run(&s).unwrap();
        let cfg = MekfConfig::from_setup(&s);
        let q0 = hold.q_eci_from_body(0.0);
        let mut f = Mekf::<6>::with_state(&cfg, 0.0, q0, Vector3::zeros()).unwrap();
        let q_bt: Vec<UnitQuaternion<f64>> = s
            .channels
            .iter()
            .map(|c| {
                UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
                    c.dcm_body_from_sensor,
                ))
            })
            .collect();
        let mut epoch = 0;
        let mut skipped = 0;
        for g in 1..=(3000 * 4) {
            let t = g as f64 * 0.25;
            f.feed_gyro(t, &s.body_rate.at(t)).unwrap();
            let q_true = q0 * rotation_step(&s.body_rate.at(0.0), t);
            for (k, c) in s.channels.iter().enumerate() {
                let ratio = (c.noise.sample_period_s / 0.25).round() as u64;
                if g % ratio == 0 && !in_outage(&c.outages, t) {
                    f.feed_tracker(t, k, &(q_true * q_bt[k])).unwrap();
                }
            }
            if let Some(r) = f.advance(t).unwrap() {
                let e = &cov.epochs[epoch];
                assert!((r.t_s - e.t_s).abs() < 1e-9);
                assert_eq!(r.updated(), e.updated, "epoch {epoch}");
                skipped += usize::from(r.used[..2] != [true, true]);
                for i in 0..6 {
                    let rel = |a: f64, b: f64| (a / b - 1.0).abs();
                    let prior = f.prior_covariance()[(i, i)];
                    let post = f.covariance()[(i, i)];
                    assert!(
                        rel(prior, e.filter_prior[i]) < 1e-11,
                        "{policy:?} epoch {epoch} state {i}: prior {prior:e} vs {:e}",
                        e.filter_prior[i]
                    );
                    assert!(
                        rel(post, e.filter_post[i]) < 1e-11,
                        "{policy:?} epoch {epoch} state {i}: post {post:e} vs {:e}",
                        e.filter_post[i]
                    );
                }
                epoch += 1;
            }
        }
        assert_eq!(epoch, cov.epochs.len());
        // The outages do cut windows (so the partial-window logic was exercised).
        assert!(skipped >= 60, "{skipped}");
        let pf = cov.final_filter_covariance;
        let scale = pf.abs().max();
        for i in 0..6 {
            for j in 0..6 {
                assert!((f.covariance()[(i, j)] - pf[(i, j)]).abs() < 1e-11 * scale);
            }
        }
        // And the attitude followed the truth to rounding.
        let q_true = q0 * rotation_step(&s.body_rate.at(0.0), 3000.0);
        assert!(f.attitude().angle_to(&q_true) < 1e-12);
    }
}

#[test]
fn val_long_run_with_outages_stays_normalised_and_positive_definite() {
    // 1000 orbits of the paper case (0.25 s gyro, 0.5 s fused tracker, 10 s
    // updates, unestimated tracker bias in the truth), with two 750 s
    // outages per orbit: 23.6 M gyro steps, one run. At every update: the
    // attitude quaternion is unit within 1e-12, P is symmetric and has a
    // Cholesky factor. The error must also stay bounded (a filter that
    // drifted numerically would not): |error| below 15× the steady 1σ per
    // axis (the largest seen is 8.9″ against the 51″ bound).
    let profile = paper_profile();
    let period = profile.orbit.period_s();
    let orbits = 1000.0;
    let mut s = paper_setup(true, orbits * period);
    s.channels[0].outages = (0..1000)
        .flat_map(|k| {
            let t0 = k as f64 * period;
            [
                Interval::new(t0 + 1000.0, t0 + 1750.0),
                Interval::new(t0 + 0.5 * period + 1000.0, t0 + 0.5 * period + 1750.0),
            ]
        })
        .collect();
    let plan = RunPlan::new(&s, profile.q_eci_from_body(0.0)).unwrap();
    assert!(plan.gyro_steps() > 23_500_000);
    let mut epochs = 0usize;
    let mut skipped = 0usize;
    let mut worst_norm = 0.0f64;
    let mut worst_err = 0.0f64;
    let outcome = plan.simulate(99, 0, &mut |e| {
        epochs += 1;
        skipped += usize::from(!e.report.updated());
        let q = e.filter.attitude();
        worst_norm = worst_norm.max((q.quaternion().norm() - 1.0).abs());
        let p = e.filter.covariance();
        let asym = (p - p.transpose()).abs().max();
        assert!(asym <= 1e-15 * p.abs().max(), "asymmetry at {} s", e.t_s);
        assert!(
            p.cholesky().is_some(),
            "P not positive definite at {} s",
            e.t_s
        );
        assert!(
            e.filter.prior_covariance().cholesky().is_some(),
            "prior P at {} s",
            e.t_s
        );
        let err = e.post_errors();
        worst_err = worst_err.max(Vector3::new(err[0], err[1], err[2]).norm());
    });
    assert_eq!(outcome, RunOutcome::Completed);
    assert_eq!(epochs, plan.n_epochs());
    assert!(worst_norm < 1e-12, "norm error {worst_norm:e}");
    // 2 × 750 s per orbit, each touching 76 windows (75 inside, 1 partial).
    assert!(skipped >= 1000 * 150, "{skipped} skipped updates");
    // Steady 1σ is ~3.4″ (bias-dominated), ~12″ 3σ at the end of an outage.
    assert!(
        worst_err < 15.0 * arcsec_to_rad(3.4),
        "error {worst_err:e} rad"
    );
}
