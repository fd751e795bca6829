//! The extended flight MEKF (attitude, bias, gyro scale factor and
//! misalignment, tracker bias; estimate / consider) against the covariance
//! engine's filter covariance with the same choices, and its estimates'
//! observability: what slews make observable converges to the truth, what
//! a constant rate cannot see stays at the prior exactly, as the
//! covariance says.

use adkit::attitude::AttitudeProfile;
use adkit::covariance::{
    self, BodyRate, CovarianceSetup, EstimateChoices, PartialWindowPolicy, RateHistory, StateChoice,
};
use adkit::filter::{rotation_step, Mekf, MekfConfig, CARRIED_STATES};

type CarriedFilter = Mekf<CARRIED_STATES>;
use adkit::units::*;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::filter::two_tracker_setup;

/// Slews about each body axis in turn (0.01 rad/s, 60 s out and back)
/// between 200 s holds at the setup's rate, on a 10 s grid.
pub(crate) fn slews(hold: Vector3<f64>, duration_s: f64) -> BodyRate {
    let mut rates = Vec::new();
    let total = (duration_s / 10.0).round() as usize;
    let axes = [Vector3::x(), Vector3::y(), Vector3::z()];
    let mut k = 0;
    while rates.len() < total {
        rates.extend(std::iter::repeat_n(hold, 20));
        let a = axes[k % 3] * 0.01;
        rates.extend(std::iter::repeat_n(hold + a, 6));
        rates.extend(std::iter::repeat_n(hold - a, 6));
        k += 1;
    }
    rates.truncate(total);
    BodyRate::Piecewise(RateHistory::new(10.0, rates).unwrap())
}

/// The two-tracker case (outages cutting windows) with gyro scale factor
/// 300 ppm and misalignment 200 µrad and tracker biases in the truth.
fn setup(estimate: EstimateChoices, slewing: bool) -> CovarianceSetup {
    let (mut s, hold) = two_tracker_setup(PartialWindowPolicy::Skip);
    s.gyro.scale_factor_sigma = 3e-4;
    s.gyro.misalignment_sigma_rad = 2e-4;
    for c in &mut s.channels {
        c.noise.bias_rad = arcsec_to_rad(4.0);
        c.noise.bias_about_boresight_rad = arcsec_to_rad(12.0);
    }
    s.truth_has_tracker_bias = true;
    if slewing {
        s.body_rate = slews(hold.body_rate_body(0.0), s.duration_s);
    }
    s.estimate = estimate;
    s
}

fn q_bt(s: &CovarianceSetup, k: usize) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
        s.channels[k].dcm_body_from_sensor,
    ))
}

/// Flies the filter over `s` with noise-free sensors whose gyro has the
/// scale factor and misalignment `sm` (the tracker has no bias), calling
/// `at_epoch` after each update.
fn fly(
    s: &CovarianceSetup,
    sm: Matrix3<f64>,
    mut at_epoch: impl FnMut(usize, f64, &CarriedFilter),
) -> CarriedFilter {
    let cfg = MekfConfig::from_setup(s);
    let q0 = UnitQuaternion::from_euler_angles(0.1, -0.4, 0.9);
    let mut f = CarriedFilter::with_state(&cfg, 0.0, q0, Vector3::zeros()).unwrap();
    let mut q = q0;
    let mut epoch = 0;
    let steps = (s.duration_s / 0.25).round() as u64;
    for g in 1..=steps {
        let t = g as f64 * 0.25;
        let w = match &s.body_rate {
            BodyRate::Constant(w) => *w,
            BodyRate::Piecewise(h) => h.over_step(t - 0.25, t),
        };
        q *= rotation_step(&w, 0.25);
        f.feed_gyro(t, &(w + sm * w)).unwrap();
        for (k, c) in s.channels.iter().enumerate() {
            let ratio = (c.noise.sample_period_s / 0.25).round() as u64;
            if g % ratio == 0 && !c.outages.iter().any(|o| o.contains(t)) {
                f.feed_tracker(t, k, &(q * q_bt(s, k))).unwrap();
            }
        }
        if f.advance(t).unwrap().is_some() {
            at_epoch(epoch, t, &f);
            epoch += 1;
        }
    }
    f
}

fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / a.abs().max(b.abs())
    }
}

#[test]
fn val_extended_filter_covariance_equals_the_covariance_engine() {
    // Noise-free sensors and a truth without errors: every residual is
    // zero to rounding, the estimates stay zero and ω̂ = ω, so the
    // filter's recursion runs on exactly the covariance engine's model.
    // The two are independent codes (per-sample augmentation of fixed
    // 27-state blocks with structured propagation, against the dense
    // window maps of the augmented state), over slews, two heads with
    // outages that cut windows, and five choice mixes (estimate, consider
    // and an ignored half of the gyro block). Every epoch's six-state
    // prior and posterior variances, and the whole carried covariance at
    // five epochs (the engine run to that epoch), agree to 1e-9 relative.
    use StateChoice::{Consider as C, Estimate as E, Ignore as I};
    let mixes = [
        (E, E, [I, I]),
        (E, C, [E, C]),
        (C, E, [C, E]),
        (E, I, [E, E]),
        (C, C, [C, C]),
    ];
    let mut worst: f64 = 0.0;
    for (sf, mis, tb) in mixes {
        let choices = EstimateChoices {
            gyro_scale_factor: sf,
            gyro_misalignment: mis,
            tracker_bias: tb.to_vec(),
        };
        let s = setup(choices, true);
        let cov = covariance::run(&s).unwrap();
        let n = cov.final_filter_covariance.nrows();
        let checked = [30usize, 80, 150, 222, 299];
        let mut full = Vec::new();
        fly(&s, Matrix3::zeros(), |epoch, t, f| {
            let e = &cov.epochs[epoch];
            assert!((e.t_s - t).abs() < 1e-9);
            for i in 0..6 {
                let a = rel(f.prior_covariance()[(i, i)], e.filter_prior[i]);
                let b = rel(f.covariance()[(i, i)], e.filter_post[i]);
                worst = worst.max(a).max(b);
                assert!(
                    a < 1e-9 && b < 1e-9,
                    "{sf:?} {mis:?} {tb:?} epoch {epoch} state {i}"
                );
            }
            if checked.contains(&epoch) {
                full.push((t, *f.covariance()));
            }
            assert!(f.calibration().iter().all(|v| v.abs() < 1e-12));
        });
        assert_eq!(full.len(), checked.len());
        for (t, p) in full {
            let mut short = s.clone();
            short.duration_s = t;
            let pe = covariance::run(&short).unwrap().final_filter_covariance;
            for i in 0..n {
                for j in 0..n {
                    let scale = (pe[(i, i)] * pe[(j, j)]).sqrt();
                    if scale == 0.0 {
                        // An ignored half: zero in both, exactly.
                        assert_eq!(p[(i, j)], 0.0);
                        continue;
                    }
                    let d = (p[(i, j)] - pe[(i, j)]).abs() / scale;
                    worst = worst.max(d);
                    assert!(d < 1e-9, "{sf:?} {mis:?} {tb:?} t {t} ({i}, {j}): {d:e}");
                }
            }
            // States past the layout are unused and zero.
            assert!((n..p.nrows()).all(|i| p[(i, i)] == 0.0));
        }
    }
    eprintln!("extended filter against the covariance engine: worst {worst:e}");
}

#[test]
fn val_extended_filter_estimates_what_is_observable() {
    // The truth gyro has S + M (300 ppm, 200 µrad scale) and no bias;
    // sensors are otherwise perfect. Along the slews all nine states converge to the
    // truth; at the constant (−n about pitch plus 30° roll offset) rate the
    // covariance engine says the six states not coupled by D(ω) stay at
    // their prior exactly, and the filter leaves their estimates at zero
    // (the prior) and their variance at the prior (to 1e-5 of the prior
    // σ and 1e-6 relative: the filter linearises about its own ω̂), while
    // the coupled ones move.
    let sm = Matrix3::new(3e-4, 2e-4, -1e-4, -2e-4, -3e-4, 1e-4, 1.5e-4, -2e-4, 2.5e-4);
    let choices = EstimateChoices {
        gyro_scale_factor: StateChoice::Estimate,
        gyro_misalignment: StateChoice::Estimate,
        tracker_bias: vec![],
    };
    let mut s = setup(choices, true);
    s.truth_has_tracker_bias = false;
    s.duration_s = 6000.0;
    s.body_rate = slews(
        two_tracker_setup(PartialWindowPolicy::Skip)
            .1
            .body_rate_body(0.0),
        6000.0,
    );
    let f = fly(&s, sm, |_, _, _| {});
    let err = (f.scale_misalignment() - sm).abs().max();
    assert!(err < 1e-6, "slews: S + M error {err:e}");
    // Constant rate: the hold's ω = (0, ωy, ωz) body; D(ω) couples sy, sz,
    // mxy, mxz, myz, mzy; sx, myx and mzx (ω_x = 0) are unobservable.
    let (mut c, hold) = two_tracker_setup(PartialWindowPolicy::Skip);
    c.gyro = s.gyro;
    c.truth_has_tracker_bias = false;
    c.estimate = s.estimate.clone();
    let w = hold.body_rate_body(0.0);
    assert!(
        w.x.abs() < 1e-15 && w.y.abs() > 1e-4 && w.z.abs() > 1e-5,
        "{w}"
    );
    let f = fly(&c, sm, |_, _, _| {});
    let cov = covariance::run(&c).unwrap();
    let g = f.gyro_cols().unwrap();
    for (i, name) in [(0, "sx"), (5, "myx"), (7, "mzx")] {
        let e = &cov.estimated[i];
        assert!(rel(e.filter_sigma, e.prior_sigma) < 1e-12, "{name}");
        // The filter linearises about ω̂, whose x component is not zero
        // exactly once b̂ and Û move (about 1e-12 rad/s here): the states
        // stay at their prior to that order, not to the bit.
        let est = f.calibration()[g + i];
        assert!(est.abs() < 1e-5 * e.prior_sigma, "{name}: {est:e}");
        let var = f.covariance()[(g + i, g + i)];
        assert!(rel(var, e.prior_sigma.powi(2)) < 1e-6, "{name}: {var:e}");
    }
    // What a constant rate observes is the total rate error, bias plus
    // D(ω)u: the filter's b̂ + (Ŝ + M̂)ω equals the truth's (S + M)ω (its
    // bias is zero), while the split between them is left to the priors.
    let seen = f.bias() + f.scale_misalignment() * w;
    let truth = sm * w;
    assert!(
        (seen - truth).norm() < 1e-3 * truth.norm(),
        "total rate error {seen} against {truth}"
    );
    assert!(cov.estimated[1].filter_sigma < 0.9 * cov.estimated[1].prior_sigma);
}
