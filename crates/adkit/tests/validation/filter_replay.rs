//! The measurement replay (`adkit filter`, [`FilterReplay`]) with carried
//! calibration states flies the extended MEKF: on noise-free data along
//! slews its covariance is the covariance engine's with the same choices,
//! epoch by epoch; on data simulated by the Monte Carlo's truth models
//! (gyro scale factor and misalignment, tracker bias and misalignment
//! drawn from their priors) its final estimates are within their own 3σ of
//! the truth, and the observed states end far below their prior.

use adkit::covariance::{self, BodyRate, CovarianceSetup, StateChoice};
use adkit::filter::rotation_step;
use adkit::io::measurements::{GyroRow, TrackerRow};
use adkit::montecarlo::{GyroSim, TrackerSim};
use adkit::scenario::{load_scenario, Scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
use adkit::study::filter::{FilterReplay, FilterRun};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion};
use rand::SeedableRng;

use crate::extended_filter::slews;

/// The default scenario per tracker, with gyro scale factor (300 ppm 3σ)
/// and misalignment (60″ 3σ) in the truth, and the given choices.
fn scenario(sf: &str, mis: &str, tb: &str) -> Scenario {
    let sets = [
        "filter.measurement=\"per-tracker\"".to_string(),
        "gyro.scale_factor_ppm_3sigma=300".to_string(),
        "gyro.misalignment_arcsec_3sigma=60".to_string(),
        format!("filter.estimate.gyro_scale_factor=\"{sf}\""),
        format!("filter.estimate.gyro_misalignment=\"{mis}\""),
        format!("filter.estimate.tracker_bias=\"{tb}\""),
    ];
    load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets)
        .unwrap()
        .scenario
}

/// The scenario's covariance setup flown along slews for `duration_s`.
fn slewing_setup(sc: &Scenario, duration_s: f64) -> CovarianceSetup {
    let mut s = adkit::study::covariance::setup(sc, 0);
    s.body_rate = slews(s.body_rate.at(0.0), duration_s);
    s.duration_s = duration_s;
    s
}

/// Gyro and tracker rows along `s`'s body rate from the identity attitude,
/// from the truth models `gyro` and `trackers` (none: noise-free, no
/// errors). Gyro rows from t = 0 (the rate of the period ending there);
/// tracker rows outside the outages from each channel's first period on,
/// and channel 0 also at t = 0, which initialises the filter at 0 as the
/// covariance engine starts.
fn rows(
    s: &CovarianceSetup,
    mut truth: Option<(
        &mut GyroSim,
        &mut [TrackerSim],
        &mut rand_xoshiro::Xoshiro256PlusPlus,
    )>,
    names: &[String],
) -> (Vec<GyroRow>, Vec<TrackerRow>, UnitQuaternion<f64>) {
    let dt = s.gyro.sample_period_s;
    let steps = (s.duration_s / dt).round() as u64;
    let rate = |t: f64| match &s.body_rate {
        BodyRate::Constant(w) => *w,
        BodyRate::Piecewise(h) => h.over_step((t - dt).max(0.0), t.max(dt)),
    };
    let q_bt: Vec<UnitQuaternion<f64>> = s
        .channels
        .iter()
        .map(|c| {
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
                c.dcm_body_from_sensor,
            ))
        })
        .collect();
    let ratio: Vec<u64> = s
        .channels
        .iter()
        .map(|c| (c.noise.sample_period_s / dt).round() as u64)
        .collect();
    let mut q = UnitQuaternion::identity();
    let (mut gyro, mut tracker) = (Vec::new(), Vec::new());
    for g in 0..=steps {
        let t = g as f64 * dt;
        let w = rate(t);
        if g > 0 {
            q *= rotation_step(&w, dt);
        }
        let wm = match truth.as_mut() {
            None => w,
            Some((gs, _, rng)) => gs.sample_at(&w, *rng),
        };
        gyro.push(GyroRow {
            line: gyro.len() + 2,
            t_s: t,
            omega_body: [wm.x, wm.y, wm.z],
        });
        for (k, c) in s.channels.iter().enumerate() {
            let due = if g == 0 { k == 0 } else { g % ratio[k] == 0 };
            if !due || c.outages.iter().any(|o| o.contains(t)) {
                continue;
            }
            let qm = match truth.as_mut() {
                None => q * q_bt[k],
                Some((_, ts, rng)) => {
                    ts[k].advance(t, *rng);
                    ts[k].measure(&q, *rng)
                }
            };
            tracker.push(TrackerRow {
                line: tracker.len() + 2,
                t_s: t,
                tracker: names[k].clone(),
                q: [qm.w, qm.i, qm.j, qm.k],
            });
        }
    }
    (gyro, tracker, q)
}

fn replay(r: &FilterReplay, g: Vec<GyroRow>, t: Vec<TrackerRow>) -> FilterRun {
    r.run(
        g.into_iter().map(Ok),
        t.into_iter().map(Ok),
        "gyro",
        "tracker",
    )
    .unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / a.abs().max(b.abs())
    }
}

#[test]
fn val_extended_replay_covariance_equals_the_covariance_engine() {
    // Noise-free sensors without errors: every residual is zero and the
    // replay's extended filter runs on the covariance engine's model. Its
    // 1σ of attitude and bias at every update epoch, and of every carried
    // state at the end, equal the engine's (two independent codes) to
    // 1e-9 relative, for two choice mixes along slews with the default's two heads
    // and the default's outages.
    let mut worst: f64 = 0.0;
    for (sf, mis, tb) in [
        ("estimate", "consider", "estimate"),
        ("consider", "estimate", "consider"),
    ] {
        let sc = scenario(sf, mis, tb);
        let r = FilterReplay::new(&sc).unwrap();
        assert!(r.extended_config().is_some());
        assert!(r.six_state_config().is_err());
        let s = slewing_setup(&sc, 1500.0);
        let cov = covariance::run(&s).unwrap();
        let (g, t, _) = rows(&s, None, r.channel_names());
        let run = replay(&r, g, t);
        assert_eq!(run.rows.len(), cov.epochs.len());
        assert_eq!(run.rejected.total, 0);
        for (row, e) in run.rows.iter().zip(&cov.epochs) {
            assert!((row.t_s - e.t_s).abs() < 1e-9, "{} {}", row.t_s, e.t_s);
            for i in 0..3 {
                let a = rel(row.attitude_sigma_rad[i].powi(2), e.filter_post[i]);
                let b = rel(row.bias_sigma_rad_per_s[i].powi(2), e.filter_post[i + 3]);
                worst = worst.max(a).max(b);
                assert!(
                    a < 1e-9 && b < 1e-9,
                    "{sf} {mis} {tb} t {} state {i}",
                    e.t_s
                );
            }
            assert!(row.carried.iter().all(|c| c.estimate.abs() < 1e-12));
        }
        // The carried states: the engine's names and choices, in order, and
        // its final filter σ.
        let last = run.rows.last().unwrap();
        let carried: Vec<_> = cov
            .estimated
            .iter()
            .filter(|e| e.choice != StateChoice::Ignore)
            .collect();
        assert_eq!(run.carried_states.len(), carried.len());
        assert_eq!(carried.len(), 3 * s.channels.len() + 9);
        for ((st, e), c) in run.carried_states.iter().zip(&carried).zip(&last.carried) {
            assert_eq!((&st.name, st.choice), (&e.name, e.choice));
            let d = rel(c.sigma, e.filter_sigma);
            worst = worst.max(d);
            assert!(
                d < 1e-9,
                "{}: {} against {}",
                st.name,
                c.sigma,
                e.filter_sigma
            );
        }
    }
    eprintln!("extended replay against the covariance engine: worst {worst:e}");
}

#[test]
fn val_extended_replay_estimates_converge_to_the_truth_within_3_sigma() {
    // The Monte Carlo's truth models, drawn from the scenario's priors: gyro
    // S + M (300 ppm, 60″ 3σ), random-walk bias, ARW; two heads with
    // their bias and noise. Along 3000 s of slews every estimated state
    // ends within 3σ of the truth (15 states and the attitude; a fixed
    // seed), the scale factors and misalignments below a quarter of their prior
    // σ (observed: a run left at the prior would fail), and no sample is
    // gated out.
    let sc = scenario("estimate", "estimate", "estimate");
    let r = FilterReplay::new(&sc).unwrap();
    let s = slewing_setup(&sc, 3000.0);
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(20261218);
    let w0 = s.body_rate.at(0.0);
    let mut gyro = GyroSim::new(&s.gyro, &w0, &mut rng);
    let mut trackers: Vec<TrackerSim> = s
        .channels
        .iter()
        .map(|c| {
            TrackerSim::with_errors(
                &c.dcm_body_from_sensor,
                &c.noise,
                &c.errors,
                s.truth_has_tracker_bias,
                &mut rng,
            )
        })
        .collect();
    let (g, t, q_true) = rows(
        &s,
        Some((&mut gyro, &mut trackers, &mut rng)),
        r.channel_names(),
    );
    let run = replay(&r, g, t);
    assert_eq!(run.rejected.total, 0);
    let last = run.rows.last().unwrap();
    let sm: Matrix3<f64> = gyro.scale_misalignment();
    let u = [
        sm[(0, 0)],
        sm[(1, 1)],
        sm[(2, 2)],
        sm[(0, 1)],
        sm[(0, 2)],
        sm[(1, 0)],
        sm[(1, 2)],
        sm[(2, 0)],
        sm[(2, 1)],
    ];
    let mut truth = Vec::new();
    for tr in &trackers {
        truth.extend(tr.constant_error().iter().copied());
    }
    truth.extend(u);
    assert_eq!(truth.len(), run.carried_states.len());
    let mut worst: f64 = 0.0;
    for ((st, c), x) in run.carried_states.iter().zip(&last.carried).zip(&truth) {
        let z = (c.estimate - x) / c.sigma;
        worst = worst.max(z.abs());
        assert!(
            z.abs() < 3.0,
            "{}: {} against {x} (σ {})",
            st.name,
            c.estimate,
            c.sigma
        );
        if st.name.starts_with("gyro_") {
            assert!(
                c.sigma < 0.25 * st.prior_variance.sqrt(),
                "{}: σ {} prior {}",
                st.name,
                c.sigma,
                st.prior_variance.sqrt()
            );
        }
    }
    // The attitude (estimate minus truth, body axes) within 3σ too.
    let [w, x, y, z] = last.q_eci_from_body;
    let q_est = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    let e = (q_true.inverse() * q_est).scaled_axis();
    for i in 0..3 {
        let zi = e[i] / last.attitude_sigma_rad[i];
        worst = worst.max(zi.abs());
        assert!(zi.abs() < 3.0, "attitude axis {i}: {zi}");
    }
    eprintln!("extended replay against the truth: worst |error|/σ {worst:.2}");
}
