//! The filter's own tests: closed forms, the six-state special cases of
//! the carried-state filter, start-up, gate and re-initialisation, and
//! direction channels.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector2, Vector3};

use super::*;
use crate::covariance::{CarriedLayout, CarriedState, PartialWindowPolicy, StateChoice, StateUnit};
use crate::sensors::two_axis::{FieldOfView, TwoAxisSensor};
use crate::sensors::{GyroModel, TrackerNoise};
use crate::units::arcsec_to_rad;

type Six = Mekf<6>;
type Carried = Mekf<CARRIED_STATES>;
const N: usize = CARRIED_STATES;

fn tracker_noise(nea: f64, period: f64) -> TrackerNoise {
    TrackerNoise {
        sample_period_s: period,
        nea_cross_rad: nea,
        nea_about_boresight_rad: nea,
        bias_rad: 0.0,
        bias_about_boresight_rad: 0.0,
    }
}

fn config(nea: f64, period: f64) -> MekfConfig {
    MekfConfig {
        gyro: GyroModel::farrenkopf(1e-6, 1e-8, 1e-5, 0.25),
        channels: vec![Channel::tracker(
            Matrix3::identity(),
            tracker_noise(nea, period),
        )],
        update_interval_s: 10.0,
        partial_windows: PartialWindowPolicy::Skip,
        initial_attitude_sigma_rad: arcsec_to_rad(100.0),
        initial_bias_rad_per_s: Vector3::zeros(),
        quaternion_norm_tolerance: 1e-6,
        time_tolerance_s: 1e-6,
        innovation_gate_sigma: None,
        layout: MekfConfig::six_states(1),
    }
}

fn base() -> MekfConfig {
    config(arcsec_to_rad(5.0), 0.5)
}

fn direction_config() -> MekfConfig {
    MekfConfig {
        channels: vec![Channel::Direction(DirectionChannel {
            sensor: TwoAxisSensor {
                dcm_body_from_sensor: Rotation3::identity(),
                fov: FieldOfView::Cone {
                    half_angle_rad: 0.5,
                },
            },
            noise_sigma_rad: [1e-4, 2e-4],
            sample_period_s: 1.0,
        })],
        initial_attitude_sigma_rad: 1e-2,
        ..base()
    }
}

// The six-state filter.

#[test]
fn quaternion_propagation_is_exact_for_constant_rate() {
    // 1000 s at a constant rate, regular and irregular steps, slow
    // (series branch) and fast (trigonometric branch) rates: the result
    // is the closed-form rotation q0 ⊗ exp(½ω·1000) to 1e-12.
    for w in [
        Vector3::new(0.0, -1.07e-3, 0.0),
        Vector3::new(0.01, -0.02, 0.03),
        Vector3::new(0.3, -0.2, 0.5),
    ] {
        for irregular in [false, true] {
            let q0 = UnitQuaternion::from_euler_angles(0.4, -0.3, 1.1);
            let mut f = Six::with_state(&config(1e-5, 0.5), 0.0, q0, Vector3::zeros()).unwrap();
            let mut t = 0.0;
            let mut k = 0u32;
            while t < 1000.0 {
                k += 1;
                let dt = if irregular {
                    0.25 + 0.1 * ((k % 7) as f64 - 3.0) / 3.0
                } else {
                    0.25
                };
                t = (t + dt).min(1000.0);
                f.feed_gyro(t, &w).unwrap();
            }
            assert_eq!(f.time(), 1000.0);
            let exact = q0 * UnitQuaternion::from_scaled_axis(w * 1000.0);
            let d = (f.attitude().quaternion() - exact.quaternion())
                .norm()
                .min((f.attitude().quaternion() + exact.quaternion()).norm());
            assert!(d < 1e-12, "w={w} irregular={irregular}: {d:e}");
            assert!((f.attitude().quaternion().norm() - 1.0).abs() < 1e-15);
        }
    }
}

#[test]
fn noise_free_run_converges_to_truth() {
    // Perfect tracker and gyro with a constant bias; the filter starts
    // 100″ off per axis with zero bias and believes 5″ NEA. The error
    // dynamics are then the noise-free filter's, which decay
    // geometrically; after 4 h the attitude and bias errors are far
    // below the steady-state 1σ (~1″, ~1e-7 rad/s).
    let cfg = config(arcsec_to_rad(5.0), 0.5);
    let w = Vector3::new(0.0, -1.07e-3, 0.0);
    let bias = Vector3::new(2e-5, -1e-5, 3e-5);
    let q0 = UnitQuaternion::from_euler_angles(0.2, 0.5, -0.7);
    let err0 = small_rotation(&Vector3::new(1.0, -1.0, 1.0).scale(arcsec_to_rad(100.0)));
    let mut f = Six::with_state(&cfg, 0.0, q0 * err0, Vector3::zeros()).unwrap();
    let dt = 0.25;
    let mut updates = 0;
    for g in 1..=(4 * 3600 * 4) {
        let t = g as f64 * dt;
        f.feed_gyro(t, &(w + bias)).unwrap();
        if g % 2 == 0 {
            let truth = q0 * rotation_step(&w, t);
            f.feed_tracker(t, 0, &truth).unwrap();
        }
        if let Some(r) = f.advance(t).unwrap() {
            assert!(r.updated());
            assert_eq!(r.samples[0], 20);
            updates += 1;
        }
    }
    assert_eq!(updates, 1440);
    let truth = q0 * rotation_step(&w, f.time());
    let e = small_angle_vector(&(truth.inverse() * f.attitude()));
    assert!(e.norm() < arcsec_to_rad(1e-3), "attitude error {e}");
    assert!(
        (f.bias() - bias).norm() < 1e-10,
        "bias error {}",
        f.bias() - bias
    );
    assert!(f.covariance().cholesky().is_some());
}

#[test]
fn initialises_from_first_tracker_sample_and_skips_partial_windows() {
    let mut cfg = config(arcsec_to_rad(5.0), 0.5);
    let q_bt = UnitQuaternion::from_euler_angles(0.3, 0.2, 0.1);
    cfg.channels[0] = Channel::tracker(
        *q_bt.to_rotation_matrix().matrix(),
        tracker_noise(arcsec_to_rad(5.0), 0.5),
    );
    let mut f = Six::new(&cfg).unwrap();
    let q = UnitQuaternion::from_euler_angles(1.0, 0.0, 0.5);
    assert!(f.feed_gyro(0.25, &Vector3::zeros()).unwrap().is_none());
    f.feed_tracker(0.5, 0, &(q * q_bt)).unwrap();
    assert!(f.is_initialised());
    assert!((f.attitude().angle_to(&q)) < 1e-12);
    assert_eq!(f.window_end(), 10.5);
    // One missing sample in the first window: skipped under Skip.
    for i in 1..=20 {
        let t = 0.5 + 0.5 * i as f64;
        f.feed_gyro(t, &Vector3::zeros()).unwrap();
        if i != 7 {
            f.feed_tracker(t, 0, &(q * q_bt)).unwrap();
        }
    }
    let r = f.advance(10.5).unwrap().unwrap();
    assert!(!r.updated());
    assert_eq!(r.samples[0], 19);
    // Errors.
    assert!(matches!(
        f.feed_gyro(5.0, &Vector3::zeros()),
        Err(FilterError::TimeWentBackwards { .. })
    ));
    let bad = UnitQuaternion::new_unchecked(q.quaternion() * 1.01);
    assert!(matches!(
        f.feed_tracker(11.0, 0, &bad),
        Err(FilterError::NonUnitQuaternion { .. })
    ));
    assert!(matches!(
        f.feed_tracker(11.0, 1, &q),
        Err(FilterError::UnknownChannel { .. })
    ));
}

/// A run at rest: gyro every 0.25 s, tracker every 0.5 s for 60 s, with
/// `bad` replacing the tracker sample at `bad_at_s` (None: omitted).
fn gated_run(
    gate: Option<f64>,
    bad_at_s: f64,
    bad: Option<UnitQuaternion<f64>>,
) -> (Six, Vec<UpdateReport>) {
    let mut cfg = config(arcsec_to_rad(5.0), 0.5);
    cfg.partial_windows = PartialWindowPolicy::UseValidSamples;
    cfg.innovation_gate_sigma = gate;
    let q = UnitQuaternion::from_euler_angles(0.4, -0.2, 1.0);
    let mut f = Six::with_state(&cfg, 0.0, q, Vector3::zeros()).unwrap();
    let mut reports = Vec::new();
    for g in 1..=240 {
        let t = 0.25 * g as f64;
        f.feed_gyro(t, &Vector3::zeros()).unwrap();
        if g % 2 == 0 {
            if t == bad_at_s {
                if let Some(b) = bad {
                    f.feed_tracker(t, 0, &b).unwrap();
                }
            } else {
                f.feed_tracker(t, 0, &q).unwrap();
            }
        }
        reports.extend(f.advance(t).unwrap());
    }
    (f, reports)
}

#[test]
fn gate_lock_out_after_a_gyro_glitch_re_initialises_from_the_tracker() {
    // A 0.1 rad/s glitch in one gyro sample moves the estimate 1.4°
    // off: far beyond the 8σ gate, so every later sample is rejected.
    let q = UnitQuaternion::from_euler_angles(0.4, -0.2, 1.0);
    let run = |gate: Option<f64>| {
        let mut cfg = config(arcsec_to_rad(5.0), 0.5);
        cfg.innovation_gate_sigma = gate;
        let mut f = Six::with_state(&cfg, 0.0, q, Vector3::zeros()).unwrap();
        for g in 1..=480 {
            let t = 0.25 * g as f64;
            let w = if g == 100 {
                Vector3::new(0.1, 0.0, 0.0)
            } else {
                Vector3::zeros()
            };
            f.feed_gyro(t, &w).unwrap();
            if g % 2 == 0 {
                f.feed_tracker(t, 0, &q).unwrap();
            }
            f.advance(t).unwrap();
        }
        f
    };
    let f = run(Some(8.0));
    assert_eq!(f.reinitialisations(), 1);
    // Rejected from the glitch (t = 25 s) through three whole windows
    // (30-40, 40-50, 50-60 s); the next sample re-initialises.
    assert_eq!(f.last_reinitialisation_s(), 60.5);
    let err = (f.attitude().inverse() * q).angle();
    let sigma = f.covariance()[(0, 0)].sqrt();
    assert!(err < 3.0 * sigma, "error {err} rad, 1σ {sigma} rad");
    assert!(err < arcsec_to_rad(10.0), "error {err} rad");
    // Without a gate the glitch is corrected by the updates; no
    // re-initialisation.
    let g = run(None);
    assert_eq!(g.reinitialisations(), 0);
    assert_eq!(g.rejected_samples(), 0);
}

#[test]
fn innovation_gate_rejects_a_flipped_sample_and_counts_it() {
    let q = UnitQuaternion::from_euler_angles(0.4, -0.2, 1.0);
    let flipped = q * UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0);
    // Without a gate the flipped sample drags the estimate far off.
    let (f, _) = gated_run(None, 25.0, Some(flipped));
    assert!(f.bias().norm() > 1e-5, "bias {}", f.bias());
    assert_eq!(f.rejected_samples(), 0);
    // With the gate it is rejected, counted in its window, and the run
    // equals the one without that sample, to the bit.
    let (g, reports) = gated_run(Some(8.0), 25.0, Some(flipped));
    let (h, reference) = gated_run(Some(8.0), 25.0, None);
    assert_eq!(g.rejected_samples(), 1);
    assert_eq!(h.rejected_samples(), 0);
    let rejected: Vec<u32> = reports.iter().map(|r| r.rejected[0]).collect();
    assert_eq!(rejected, [0, 0, 1, 0, 0, 0]);
    assert_eq!(reports[2].samples[0], 19);
    assert_eq!(g.attitude(), h.attitude());
    assert_eq!(g.bias(), h.bias());
    assert_eq!(reports[5].correction, reference[5].correction);
    // The good samples all pass the gate.
    assert!(f.bias().norm() > 1e3 * g.bias().norm().max(1e-12));
    // A gate must be positive.
    let mut cfg = config(1e-5, 0.5);
    cfg.innovation_gate_sigma = Some(0.0);
    assert!(matches!(Six::new(&cfg), Err(FilterError::Config(_))));
}

#[test]
fn an_overflowing_rate_is_reported_at_its_own_sample() {
    // 1e160 rad/s overflows the attitude step (and would overflow the
    // covariance step that follows): the error names that gyro sample
    // (0.75 s), not the tracker sample or window close after it.
    let mut cfg = config(arcsec_to_rad(5.0), 0.5);
    cfg.innovation_gate_sigma = Some(f64::INFINITY);
    let q = UnitQuaternion::identity();
    let mut f = Six::with_state(&cfg, 0.0, q, Vector3::zeros()).unwrap();
    f.feed_gyro(0.25, &Vector3::zeros()).unwrap();
    f.feed_gyro(0.5, &Vector3::zeros()).unwrap();
    f.feed_tracker(0.5, 0, &q).unwrap();
    assert_eq!(
        f.feed_gyro(0.75, &Vector3::new(1e160, 0.0, 0.0)),
        Err(FilterError::NonFinite { t_s: 0.75 })
    );
    // An infinite gate rejects nothing.
    let (g, _) = gated_run(Some(f64::INFINITY), 25.0, None);
    assert_eq!(g.rejected_samples(), 0);
}

// Carried calibration states.

fn gyro_layout(choice: StateChoice, sigma: f64) -> CarriedLayout {
    let states = (0..9)
        .map(|i| CarriedState {
            name: format!("u{i}"),
            choice,
            unit: StateUnit::Ratio,
            prior_variance: sigma * sigma,
        })
        .collect();
    CarriedLayout {
        n_states: 15,
        tracker_cols: vec![None],
        gyro_cols: Some(6),
        states,
    }
}

#[test]
fn with_no_carried_state_it_is_the_six_state_filter() {
    // The same inputs into both filters: the same estimates and
    // covariance to rounding (the extended one propagates in its own
    // block form, so not to the bit).
    let cfg = base();
    let q0 = UnitQuaternion::from_euler_angles(0.2, 0.5, -0.7);
    let mut a = Six::with_state(&cfg, 0.0, q0, Vector3::zeros()).unwrap();
    let mut e = Carried::with_state(&cfg, 0.0, q0, Vector3::zeros()).unwrap();
    let w = Vector3::new(0.01, -0.02, 0.005);
    let bias = Vector3::new(1e-5, -2e-5, 3e-6);
    for g in 1..=2400 {
        let t = g as f64 * 0.25;
        a.feed_gyro(t, &(w + bias)).unwrap();
        e.feed_gyro(t, &(w + bias)).unwrap();
        if g % 2 == 0 {
            let truth = q0 * rotation_step(&w, t);
            a.feed_tracker(t, 0, &truth).unwrap();
            e.feed_tracker(t, 0, &truth).unwrap();
        }
        a.advance(t).unwrap();
        e.advance(t).unwrap();
    }
    assert!(a.attitude().angle_to(&e.attitude()) < 1e-13);
    assert!((a.bias() - e.bias()).norm() < 1e-15);
    let pa = a.covariance();
    let pe = e.covariance().fixed_view::<6, 6>(0, 0).into_owned();
    for i in 0..6 {
        for j in 0..6 {
            let s = (pa[(i, i)] * pa[(j, j)]).sqrt();
            assert!(((pa[(i, j)] - pe[(i, j)]) / s).abs() < 1e-10, "{i} {j}");
        }
    }
}

#[test]
fn start_up_gate_and_re_initialisation_are_the_six_state_filters() {
    // Without carried states the extended filter started from the
    // first tracker sample is the six-state one: the same stream (at
    // rest, a flipped sample at 12.5 s, a 0.1 rad/s gyro glitch at 25 s
    // that locks the 8σ gate out) gives the same rejections, the same
    // re-initialisation and the same estimate.
    let q = UnitQuaternion::from_euler_angles(0.4, -0.2, 1.0);
    let flipped = q * UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0);
    let mut cfg = base();
    cfg.innovation_gate_sigma = Some(8.0);
    let mut a = Six::new(&cfg).unwrap();
    let mut e = Carried::new(&cfg).unwrap();
    assert!(!e.is_initialised() && e.advance(0.0).unwrap().is_none());
    let (mut ra, mut re) = (Vec::new(), Vec::new());
    for g in 1..=480 {
        let t = 0.25 * g as f64;
        let w = if g == 100 {
            Vector3::new(0.1, 0.0, 0.0)
        } else {
            Vector3::zeros()
        };
        ra.extend(a.feed_gyro(t, &w).unwrap());
        re.extend(e.feed_gyro(t, &w).unwrap());
        if g % 2 == 0 {
            let m = if g == 50 { flipped } else { q };
            ra.extend(a.feed_tracker(t, 0, &m).unwrap());
            re.extend(e.feed_tracker(t, 0, &m).unwrap());
        }
        ra.extend(a.advance(t).unwrap());
        re.extend(e.advance(t).unwrap());
    }
    assert!(e.is_initialised());
    assert_eq!(ra.len(), re.len());
    for (x, y) in ra.iter().zip(&re) {
        assert_eq!((x.t_s, x.used, x.rejected), (y.t_s, y.used, y.rejected));
    }
    assert!(a.rejected_samples() > 20);
    assert_eq!(a.rejected_samples(), e.rejected_samples());
    assert_eq!((a.reinitialisations(), e.reinitialisations()), (1, 1));
    assert_eq!(a.last_reinitialisation_s(), e.last_reinitialisation_s());
    assert!(a.attitude().angle_to(&e.attitude()) < 1e-12);
    assert!((a.bias() - e.bias()).norm() < 1e-15);
}

#[test]
fn re_initialisation_keeps_the_calibration_states() {
    // Carried gyro states: the glitch re-initialises the attitude, its
    // covariance back to P0's with every cross term cleared, while the
    // calibration covariance is kept.
    let mut cfg = MekfConfig {
        layout: gyro_layout(StateChoice::Estimate, 1e-3),
        ..base()
    };
    cfg.innovation_gate_sigma = Some(8.0);
    let q = UnitQuaternion::identity();
    let mut f = Carried::new(&cfg).unwrap();
    let (mut before, mut checked) = (None, false);
    for g in 0..=480 {
        let t = 0.25 * g as f64;
        let w = if g == 100 {
            Vector3::new(0.1, 0.0, 0.0)
        } else {
            Vector3::zeros()
        };
        f.feed_gyro(t, &w).unwrap();
        if g % 2 == 0 {
            if f.reinitialisations() == 0 {
                before = Some(*f.covariance());
            }
            f.feed_tracker(t, 0, &q).unwrap();
            if f.reinitialisations() == 1 && f.last_reinitialisation_s() == t {
                let p = f.covariance();
                let b = before.unwrap();
                assert_eq!(p[(0, 0)], cfg.initial_covariance::<N>()[(0, 0)]);
                assert!((3..N).all(|j| p[(0, j)] == 0.0 && p[(j, 0)] == 0.0));
                assert_eq!(p[(8, 8)], b[(8, 8)]);
                assert_eq!(p[(4, 10)], b[(4, 10)]);
                checked = true;
            }
        }
        f.advance(t).unwrap();
    }
    assert!(checked);
    assert_eq!(f.reinitialisations(), 1);
    assert!(f.attitude().angle() < arcsec_to_rad(10.0));
}

#[test]
fn noise_free_slews_recover_scale_factor_and_misalignment() {
    // A perfect gyro with scale factor and misalignment of 500 ppm /
    // 100 µrad and a perfect tracker; the body slews about each axis in
    // turn. The estimated Û converges to the truth's S + M; with the
    // same run considered, Û stays zero.
    let truth_sm = Matrix3::new(5e-4, 1e-4, -2e-4, 3e-4, -4e-4, 1.5e-4, -1e-4, 2e-4, 2e-4);
    let run = |choice: StateChoice| {
        let cfg = MekfConfig {
            layout: gyro_layout(choice, 1e-3),
            ..base()
        };
        let q0 = UnitQuaternion::identity();
        let mut f = Carried::with_state(&cfg, 0.0, q0, Vector3::zeros()).unwrap();
        let mut q = q0;
        for g in 1..=(4 * 3000) {
            let t = g as f64 * 0.25;
            let phase = ((t / 200.0) as usize) % 4;
            let w = match phase {
                0 => Vector3::new(0.02, 0.0, 0.0),
                1 => Vector3::new(0.0, 0.02, 0.0),
                2 => Vector3::new(0.0, 0.0, 0.02),
                _ => Vector3::new(0.01, -0.01, 0.01),
            };
            q *= rotation_step(&w, 0.25);
            f.feed_gyro(t, &(w + truth_sm * w)).unwrap();
            if g % 2 == 0 {
                f.feed_tracker(t, 0, &q).unwrap();
            }
            f.advance(t).unwrap();
        }
        (f, q)
    };
    let (f, q) = run(StateChoice::Estimate);
    let err = (f.scale_misalignment() - truth_sm).abs().max();
    assert!(err < 2e-6, "S + M error {err:e}");
    assert!(f.attitude().angle_to(&q) < arcsec_to_rad(0.05));
    let (c, _) = run(StateChoice::Consider);
    assert_eq!(c.scale_misalignment(), Matrix3::zeros());
    // Considered: the prior variance is kept (the states are never
    // corrected, and constants).
    for i in 6..15 {
        assert!((c.covariance()[(i, i)] - 1e-6).abs() < 1e-18);
    }
    assert!(f.covariance()[(6, 6)] < 1e-2 * 1e-6);
}

// Direction channels.

#[test]
fn one_sample_update_is_the_kalman_update_of_the_two_angles() {
    // At zero rate, one sample of the boresight direction at t = 10 s
    // (the window end), with angles (a, b): the update is the textbook
    // Kalman update with H = [J[v×] 0] at v = ẑ (J = [I₂ 0]; the true
    // direction ẑ + ẑ×φ = (−φ_y, φ_x, 1), so α = −φ_y, β = φ_x),
    // P⁻ = P0 + Qd(10 s). With P⁻_φφ = p I and R = diag(rα, rβ):
    // δφ_y = −p/(p + rα)·a, δφ_x = p/(p + rβ)·b, δφ_z = 0.
    let mut f = Six::with_state(
        &direction_config(),
        0.0,
        UnitQuaternion::identity(),
        Vector3::zeros(),
    )
    .unwrap();
    let mut c = direction_config();
    c.partial_windows = PartialWindowPolicy::UseValidSamples;
    let mut f_valid =
        Six::with_state(&c, 0.0, UnitQuaternion::identity(), Vector3::zeros()).unwrap();
    let (a, b) = (3e-4, -5e-4);
    for g in 1..=40 {
        let t = g as f64 * 0.25;
        f.feed_gyro(t, &Vector3::zeros()).unwrap();
        f_valid.feed_gyro(t, &Vector3::zeros()).unwrap();
    }
    let z = Vector2::new(a, b);
    f.feed_direction(10.0, 0, &z, &Vector3::z()).unwrap();
    f_valid.feed_direction(10.0, 0, &z, &Vector3::z()).unwrap();
    // Skip: one sample of ten is not a full window, no update.
    let r = f.advance(10.0).unwrap().unwrap();
    assert!(!r.updated() && r.samples[0] == 1);
    let r = f_valid.advance(10.0).unwrap().unwrap();
    assert!(r.updated());
    let pm = r.correction;
    let p = f_valid.prior_covariance()[(0, 0)];
    assert!((f_valid.prior_covariance()[(1, 1)] - p).abs() < 1e-18);
    let (ra, rb) = (1e-8, 4e-8);
    assert!((pm[1] + p / (p + ra) * a).abs() < 1e-12, "{pm}");
    assert!((pm[0] - p / (p + rb) * b).abs() < 1e-12, "{pm}");
    assert!(pm[2].abs() < 1e-15);
    // The posterior variances: p rα/(p + rα) for φ_y, p rβ/(p + rβ) for φ_x.
    let post = f_valid.covariance();
    assert!((post[(1, 1)] / (p * ra / (p + ra)) - 1.0).abs() < 1e-9);
    assert!((post[(0, 0)] / (p * rb / (p + rb)) - 1.0).abs() < 1e-9);
    assert!((post[(2, 2)] - p).abs() < 1e-15);
}

#[test]
fn tracker_and_direction_channels_share_one_index_space() {
    // A tracker after the direction channel is channel 1: a tracker
    // sample on channel 0 (a direction) is refused, as a direction
    // sample on channel 1; a bad mounting is refused; and the first
    // tracker sample at the truth leaves the state there (zero
    // residual).
    let mut c = direction_config();
    let noise = TrackerNoise {
        sample_period_s: 0.5,
        nea_cross_rad: 1e-5,
        nea_about_boresight_rad: 1e-4,
        bias_rad: 0.0,
        bias_about_boresight_rad: 0.0,
    };
    c.channels
        .push(Channel::tracker(Matrix3::identity(), noise));
    c.layout = MekfConfig::six_states(2);
    let q = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3);
    let mut f = Six::with_state(&c, 0.0, q, Vector3::zeros()).unwrap();
    assert_eq!(f.n_channels(), 2);
    assert!(matches!(
        f.feed_tracker(0.5, 0, &q),
        Err(FilterError::UnknownChannel {
            channel: 0,
            n: 2,
            kind: "tracker"
        })
    ));
    assert!(matches!(
        f.feed_direction(0.5, 1, &Vector2::zeros(), &Vector3::z()),
        Err(FilterError::UnknownChannel {
            channel: 1,
            n: 2,
            kind: "direction"
        })
    ));
    f.feed_tracker(0.5, 1, &q).unwrap();
    assert!(f.attitude().angle_to(&q) < 1e-15);
    let mut bent = c.clone();
    bent.channels[1] = Channel::tracker(Matrix3::identity() * 2.0, noise);
    assert!(matches!(
        Six::with_state(&bent, 0.0, q, Vector3::zeros()),
        Err(FilterError::Config(m)) if m.contains("tracker channel 0")
    ));
    // Trackers alone are a filter; no channel at all is not.
    c.channels.remove(0);
    c.layout = MekfConfig::six_states(1);
    assert!(Six::with_state(&c, 0.0, q, Vector3::zeros()).is_ok());
    c.channels.clear();
    assert!(Six::with_state(&c, 0.0, q, Vector3::zeros()).is_err());
}

#[test]
fn bad_channel_and_behind_the_sensor() {
    let mut f = Six::with_state(
        &direction_config(),
        0.0,
        UnitQuaternion::identity(),
        Vector3::zeros(),
    )
    .unwrap();
    let z = Vector2::zeros();
    assert!(matches!(
        f.feed_direction(1.0, 1, &z, &Vector3::z()),
        Err(FilterError::UnknownChannel {
            channel: 1,
            n: 1,
            ..
        })
    ));
    assert!(matches!(
        f.feed_direction(1.0, 0, &z, &Vector3::zeros()),
        Err(FilterError::NonFinite { .. })
    ));
    f.feed_direction(1.0, 0, &z, &(-Vector3::z())).unwrap();
    assert_eq!(f.discarded_samples(), 1);
    let mut none = direction_config();
    none.channels.clear();
    assert!(Six::with_state(&none, 0.0, UnitQuaternion::identity(), Vector3::zeros()).is_err());
}
