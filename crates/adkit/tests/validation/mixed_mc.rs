//! Star trackers and Earth/sun sensors in one flight MEKF
//! ([`adkit::filter::Mekf`] with tracker and direction channels) and its Monte Carlo
//! (examples/kompsat-tracker: two trackers, one with an extra outage, an
//! Earth sensor and a sun sensor through an eclipse): the filter's
//! covariance recursion against the covariance engine's dense window maps
//! of the same mixed setup; with trackers alone, the six-state filter
//! against the carried-state one with nothing carried on one stream; the
//! trackers' harmonics beside the two-axis sensors (the error's mean
//! against the tracker path's engine, and against the Monte Carlo);
//! the Monte Carlo's error statistics against the engine's true-error
//! covariance within χ² bounds, NEES consistent when the truth has only
//! what the filter models, and a wrong model rejected.

use std::sync::OnceLock;

use adkit::attitude::{AttitudeProfile, LvlhHold};
use adkit::covariance::two_axis::{run as covariance_run, TwoAxisSetup};
use adkit::covariance::EpochVariances;
use adkit::filter::{propagate_attitude, Mekf, MekfConfig, CARRIED_STATES};
use adkit::interval::Interval;
use adkit::montecarlo::stats::{NeesCriteria, NeesVerdict};
use adkit::montecarlo::{rng, two_axis as mc, GyroSim, TrackerSim};
use adkit::sensors::two_axis::tangent_angles;
use nalgebra::{Rotation3, UnitQuaternion, Vector2, Vector3};

use super::two_axis_mc::{assert_within, case_of, ratios, Case, RUNS};

const KOMPSAT_TRACKER: &str = include_str!("../../../../examples/kompsat-tracker/scenario.toml");

/// The extra outage of tracker ST2, s (inside the first orbit, outside
/// its keep-out outages or overlapping them: the union is what counts).
const ST2_OUTAGE: Interval = Interval {
    start_s: 1500.0,
    end_s: 2100.0,
};

/// The example's Monte Carlo setup with `sets`, reduced to the mixed case
/// of this module: both trackers (ST2 with [`ST2_OUTAGE`] added), the
/// Earth sensor ES1 and the sun sensor FSS1; and its profile.
fn mixed(sets: &[&str]) -> (TwoAxisSetup, LvlhHold) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let sc = adkit::scenario::load_scenario("kompsat-tracker.toml", KOMPSAT_TRACKER, &sets)
        .unwrap()
        .scenario;
    let (mut setup, profile) = adkit::study::montecarlo::two_axis_setup(&sc)
        .unwrap()
        .unwrap();
    setup
        .channels
        .retain(|c| c.name == "ES1" || c.name == "FSS1");
    assert_eq!(setup.channels.len(), 2);
    assert_eq!(setup.base.channels.len(), 2);
    setup.base.channels[1].outages.push(ST2_OUTAGE);
    setup.base.compute_budget = false;
    (setup, profile)
}

fn q_body_from(c: &nalgebra::Matrix3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*c))
}

#[test]
fn val_mixed_filter_covariance_equals_the_covariance_engine() {
    // The mixed MEKF's sequential recursion (per-sample 3-row tracker and
    // 2-row two-axis accumulation of the summed residuals' covariance with
    // their cross terms, lazy Φ/Qd propagation, one gain on the stacked
    // sums) against the covariance engine's dense augmented window maps,
    // over 1.3 orbits: trackers every 0.5 s with ST2's outage, the Earth
    // sensor every second, the sun sensor entering and leaving its cone
    // and the eclipse. Fed the exact measurements of the nominal attitude
    // (truth = estimate, so H at the estimate is the engine's H), the
    // filter's covariance after every update equals the engine's filter
    // covariance; every diagonal asserted to 1e-9 relative.
    let (setup, profile) = mixed(&["montecarlo.orbits=1.3"]);
    let cov = covariance_run(&setup).unwrap();
    let config = MekfConfig::from_two_axis_setup(&setup);
    let nt = setup.base.channels.len();
    assert_eq!(nt, 2);
    let q0 = profile.q_eci_from_body(0.0);
    let mut f = Mekf::<6>::with_state(&config, 0.0, q0, Vector3::zeros()).unwrap();
    let w = profile.body_rate_body(0.0);
    let dt = setup.base.gyro.sample_period_s;
    let per = |p: f64| (p / dt).round() as u64;
    let tracker_ratio: Vec<u64> = setup
        .base
        .channels
        .iter()
        .map(|c| per(c.noise.sample_period_s))
        .collect();
    let q_bt: Vec<_> = setup
        .base
        .channels
        .iter()
        .map(|c| q_body_from(&c.dcm_body_from_sensor))
        .collect();
    let ratio: Vec<u64> = setup
        .channels
        .iter()
        .map(|c| per(c.sample_period_s))
        .collect();
    let mut q_true = q0;
    let (mut worst, mut checked) = (0.0f64, 0);
    let mut mixes = std::collections::BTreeSet::new();
    let epochs: Vec<&EpochVariances> = cov.epochs.iter().collect();
    let steps = (setup.base.duration_s / dt).round() as u64;
    let mut ei = 0;
    for g in 1..=steps {
        let t = g as f64 * dt;
        q_true = propagate_attitude(&q_true, &w, dt);
        f.feed_gyro(t, &w).unwrap();
        for (k, c) in setup.base.channels.iter().enumerate() {
            if g % tracker_ratio[k] == 0 && !c.outages.iter().any(|o| o.contains(t)) {
                f.feed_tracker(t, k, &(q_true * q_bt[k])).unwrap();
            }
        }
        for (k, ch) in setup.channels.iter().enumerate() {
            if g % ratio[k] != 0 || ch.outages.iter().any(|o| o.contains(t)) {
                continue;
            }
            let v = ch.line_of_sight.at(t);
            let vs = ch.sensor.to_sensor(&v);
            if !ch.sensor.fov.contains(&vs) {
                continue;
            }
            let [a, b] = tangent_angles(&vs);
            f.feed_direction(t, nt + k, &Vector2::new(a, b), &(q_true * v))
                .unwrap();
        }
        if let Some(r) = f.advance(t).unwrap() {
            while ei < epochs.len() && epochs[ei].t_s < r.t_s - 1e-6 {
                ei += 1;
            }
            let e = epochs[ei];
            assert!((e.t_s - r.t_s).abs() < 1e-6);
            assert_eq!(e.updated, r.updated(), "t = {}", r.t_s);
            mixes.insert(r.used);
            let p = f.covariance();
            for i in 0..6 {
                worst = worst.max((p[(i, i)] / e.filter_post[i] - 1.0).abs());
            }
            checked += 1;
        }
    }
    eprintln!(
        "{checked} epochs, {} channel mixes: worst relative {worst:e}",
        mixes.len()
    );
    assert_eq!(checked, epochs.len());
    // Both trackers with both sensors, the sun sensor out, and ST2 out.
    // (Channels: the two trackers, then the Earth and sun sensors.)
    for want in [
        [true, true, true, true, false, false, false, false],
        [true, true, true, false, false, false, false, false],
        [true, false, true, false, false, false, false, false],
    ] {
        assert!(mixes.contains(&want), "{want:?} not among {mixes:?}");
    }
    assert!(worst < 1e-9, "filter covariance differs by {worst:e}");
}

#[test]
fn val_mixed_filter_with_trackers_only_reproduces_the_tracker_filter() {
    // The same noisy stream (gyro with bias and noise, two trackers with
    // noise, ST2's outage) into the six-state filter and into the filter
    // of CARRIED_STATES states with nothing carried (its propagation and
    // gain on the whole state) with the two trackers: after
    // every update the covariances agree to 1e-12 relative (diagonal) and
    // the estimates to 1e-12 rad and 1e-12 of the bias.
    let (mut setup, profile) = mixed(&["montecarlo.orbits=0.3"]);
    setup.channels.clear();
    let base = &setup.base;
    let tracker_cfg = MekfConfig::from_setup(base);
    let mixed_cfg = MekfConfig::from_two_axis_setup(&setup);
    assert_eq!(mixed_cfg.channels.len(), 2);
    let q0 = profile.q_eci_from_body(0.0);
    let b0 = Vector3::new(1e-6, -2e-6, 5e-7);
    let mut a = Mekf::<6>::with_state(&tracker_cfg, 0.0, q0, b0).unwrap();
    let mut m = Mekf::<CARRIED_STATES>::with_state(&mixed_cfg, 0.0, q0, b0).unwrap();
    let mut rng = rng::run_rng(7, 0);
    let w = profile.body_rate_body(0.0);
    let mut gyro = GyroSim::new(&base.gyro, &w, &mut rng);
    let trackers: Vec<TrackerSim> = base
        .channels
        .iter()
        .map(|c| TrackerSim::new(&c.dcm_body_from_sensor, &c.noise, false, &mut rng))
        .collect();
    let dt = base.gyro.sample_period_s;
    let ratio: Vec<u64> = base
        .channels
        .iter()
        .map(|c| (c.noise.sample_period_s / dt).round() as u64)
        .collect();
    let mut q_true = q0;
    let (mut worst_p, mut worst_q, mut worst_b, mut n) = (0.0f64, 0.0f64, 0.0f64, 0);
    let steps = (base.duration_s / dt).round() as u64;
    for g in 1..=steps {
        let t = g as f64 * dt;
        q_true = propagate_attitude(&q_true, &w, dt);
        let wm = gyro.sample(&mut rng);
        a.feed_gyro(t, &wm).unwrap();
        m.feed_gyro(t, &wm).unwrap();
        for (k, c) in base.channels.iter().enumerate() {
            if g % ratio[k] == 0 && !c.outages.iter().any(|o| o.contains(t)) {
                let qm = trackers[k].measure(&q_true, &mut rng);
                a.feed_tracker(t, k, &qm).unwrap();
                m.feed_tracker(t, k, &qm).unwrap();
            }
        }
        match (a.advance(t).unwrap(), m.advance(t).unwrap()) {
            (None, None) => {}
            (Some(ra), Some(rm)) => {
                assert_eq!(ra.used, rm.used, "t = {t}");
                for i in 0..6 {
                    let (pa, pm) = (a.covariance()[(i, i)], m.covariance()[(i, i)]);
                    worst_p = worst_p.max((pm / pa - 1.0).abs());
                }
                worst_q = worst_q.max(a.attitude().angle_to(&m.attitude()));
                worst_b = worst_b.max((a.bias() - m.bias()).norm() / a.bias().norm());
                n += 1;
            }
            other => panic!("one filter updated, the other not at {t}: {other:?}"),
        }
    }
    eprintln!("{n} updates: covariance {worst_p:e}, attitude {worst_q:e} rad, bias {worst_b:e}");
    assert!(n > 100);
    assert!(worst_p < 1e-12, "covariance {worst_p:e}");
    assert!(worst_q < 1e-12, "attitude {worst_q:e} rad");
    assert!(worst_b < 1e-12, "bias {worst_b:e}");
}

/// 1.3 orbits (the first transient, the eclipse, the sunlit arc after it)
/// with the radiance error off: the truth has only what the filter models.
const CONSISTENT: [&str; 3] = [
    "montecarlo.orbits=1.3",
    "earth_radiance.roll_deg_3sigma=0",
    "earth_radiance.pitch_deg_3sigma=0",
];

fn consistent() -> &'static Case {
    static C: OnceLock<Case> = OnceLock::new();
    C.get_or_init(|| {
        let (setup, profile) = mixed(&CONSISTENT);
        case_of(setup, &profile, 20261221)
    })
}

#[test]
fn val_mixed_montecarlo_matches_the_covariance_and_is_consistent() {
    // 200 runs of the mixed case: at the checked epochs (before, in and
    // after the eclipse, every 600 s after it, the end) the MC mean square
    // of each state over the engine's true-error variance lies in the
    // χ²(200)/200 interval at the Bonferroni z for a 1 % family-wise false
    // alarm, and the NEES is consistent (χ²(6N) 99 % interval, at most 5 %
    // of the epochs outside on either side).
    let c = consistent();
    assert_within(c, "trackers with Earth and sun sensors");
    let s = c.stats.summary(&NeesCriteria::default());
    assert_eq!(
        s.verdict,
        NeesVerdict::Consistent,
        "{} above, {} below",
        s.fraction_above,
        s.fraction_below
    );
    // Every epoch updated in every run (the trackers see through the
    // eclipse; ST2's outage leaves ST1).
    assert!(c.stats.epochs.iter().all(|e| e.updated == RUNS));
}

#[test]
fn val_mixed_montecarlo_rejects_a_wrong_tracker_noise() {
    // Power: the runs with the trackers' noise doubled (truth and filter)
    // against the nominal prediction fail the same checks.
    let (mut setup, profile) = mixed(&CONSISTENT);
    for c in &mut setup.base.channels {
        c.noise.nea_cross_rad *= 2.0;
        c.noise.nea_about_boresight_rad *= 2.0;
    }
    let wrong = case_of(setup, &profile, 20261222);
    let (r, (lo, hi)) = ratios(&wrong, &consistent().cov);
    let rejected = r.iter().filter(|x| !(lo..=hi).contains(&x.2)).count();
    eprintln!("doubled tracker noise: {rejected} of {} rejected", r.len());
    assert!(rejected >= 10, "only {rejected} rejections");
}

#[test]
fn mixed_montecarlo_is_reproducible_and_shards_merge_exactly() {
    let (setup, profile) = mixed(&["montecarlo.orbits=0.2"]);
    let all = mc::run(&setup, &profile, 7, 5, None).unwrap();
    let mut a = mc::run_shard(&setup, &profile, 7, 5, 0, 2, None).unwrap();
    let b = mc::run_shard(&setup, &profile, 7, 5, 1, 2, None).unwrap();
    a.merge(&b).unwrap();
    assert_eq!(a, all);
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| mc::run(&setup, &profile, 7, 5, None).unwrap());
    assert_eq!(one_thread, all);
    // The trackers are in the runs: without them the statistics differ.
    let mut no_trackers = setup.clone();
    no_trackers.base.channels.clear();
    let other = mc::run(&no_trackers, &profile, 7, 5, None).unwrap();
    assert_ne!(other.epochs, all.epochs);
}

#[test]
fn val_mixed_montecarlo_with_radiance_matches_the_covariance() {
    // The same with the Earth sensor's radiance error in the truth (not in
    // the filter): the variance ratios within the bounds, the NEES
    // overconfident as it must be.
    let (setup, profile) = mixed(&["montecarlo.orbits=1.3"]);
    let c = case_of(setup, &profile, 20261223);
    assert_within(&c, "mixed, with radiance");
    let s = c.stats.summary(&NeesCriteria::default());
    assert_eq!(s.verdict, NeesVerdict::Overconfident);
}

/// Harmonics (1× and 2× the orbit rate) on both trackers of `setup`.
fn with_harmonics(setup: &mut TwoAxisSetup, n0: f64) {
    use adkit::sensors::Harmonic;
    let a = adkit::units::arcsec_to_rad;
    for (k, c) in setup.base.channels.iter_mut().enumerate() {
        let s = 1.0 + 0.5 * k as f64;
        c.errors.harmonics = [
            Some(Harmonic::from_amplitude_phase(
                n0,
                [a(20.0 * s), a(15.0), a(40.0 / s)],
                [0.5, -1.2 + k as f64, 2.0],
            )),
            Some(Harmonic::from_amplitude_phase(
                2.0 * n0,
                [a(10.0), a(5.0 * s), a(25.0)],
                [1.0, 0.0, -0.3 * s],
            )),
        ];
    }
}

#[test]
fn val_mixed_harmonic_mean_without_two_axis_samples_is_the_tracker_paths() {
    // Harmonics on both trackers were refused beside Earth and sun
    // sensors. With the two-axis channels present but never sampled (an
    // outage over the whole run), the two-axis engine's mean error must be
    // the tracker path's (its own window maps, cache and mean pass): every
    // stored epoch's a-priori and a-posteriori mean, per state, to 1e-9 of
    // the peak.
    let (mut setup, profile) = mixed(&["montecarlo.orbits=1.3"]);
    let n0 = 2.0 * std::f64::consts::PI / 5900.0;
    with_harmonics(&mut setup, n0);
    let _ = profile;
    for c in &mut setup.channels {
        c.outages = vec![Interval {
            start_s: -1.0,
            end_s: setup.base.duration_s + 1.0,
        }];
    }
    let two = covariance_run(&setup).unwrap();
    let tracker = adkit::covariance::run(&setup.base).unwrap();
    let (m2, mt) = (
        two.mean_error.as_ref().unwrap(),
        tracker.mean_error.as_ref().unwrap(),
    );
    assert_eq!(two.epochs.len(), tracker.epochs.len());
    let (mut worst, mut n) = (0.0f64, 0);
    for i in 0..6 {
        let peak = mt.peak_abs_post[i].max(mt.peak_abs_prior[i]);
        assert!(peak > 0.0);
        for k in 0..mt.post.len() {
            assert!((two.epochs[k].t_s - tracker.epochs[k].t_s).abs() < 1e-9);
            for (a, b) in [
                (m2.prior[k][i], mt.prior[k][i]),
                (m2.post[k][i], mt.post[k][i]),
            ] {
                worst = worst.max((a - b).abs() / peak);
                n += 1;
            }
        }
        assert!(((m2.peak_abs_post[i] - mt.peak_abs_post[i]) / peak).abs() < 1e-9);
    }
    eprintln!(
        "harmonic mean, two-axis engine vs tracker path: {n} values, worst {worst:e} of the peak"
    );
    assert!(worst < 1e-9, "{worst:e}");
}

#[test]
fn val_mixed_mc_harmonic_mean_matches_predicted_mean() {
    // Harmonics on both trackers beside the Earth and sun sensors, the
    // radiance error off: 200 runs of 1.3 orbits. At every 10th epoch of
    // the last orbit, per state, the Monte Carlo's sample mean against the
    // two-axis engine's predicted mean within 4.5 standard errors
    // (σ_true/√N); the MC error is estimate minus truth, its mean −m.
    // Power: a prediction of zero mean is rejected in a quarter of the
    // checks at least.
    let (mut setup, profile) = mixed(&["montecarlo.orbits=1.3"]);
    let n0 = 2.0 * std::f64::consts::PI / 5900.0;
    with_harmonics(&mut setup, n0);
    for c in &mut setup.channels {
        c.radiance = None;
    }
    let runs = 200;
    let stats = mc::run(&setup, &profile, runs, 91, None).unwrap();
    assert!(stats.failures.is_empty(), "{:?}", stats.failures);
    let cov = covariance_run(&setup).unwrap();
    let (checks, worst, rejected_zero) =
        super::tracker_errors::assert_mc_mean_is_predicted(&cov, &stats);
    eprintln!(
        "mixed harmonic MC mean: {checks} checks, worst {worst:.2} SE; zero-mean rejected in {rejected_zero}"
    );
    assert!(checks > 100);
}
