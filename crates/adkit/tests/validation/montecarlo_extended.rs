//! The Monte Carlo with the extended flight MEKF (gyro scale factor and
//! misalignment estimated or considered) against the covariance engine's
//! true-error covariance, per state and in the NEES of every filter state.

use adkit::attitude::AttitudeProfile;
use adkit::covariance::{self, BodyRate, EstimateChoices, RateHistory, StateChoice};
use adkit::filter::rotation_step;
use adkit::montecarlo::stats::{NEES_SCALE_LOG2, SQUARE_SCALE_LOG2};
use adkit::montecarlo::{self, chi_square_quantile};
use nalgebra::{Rotation3, UnitQuaternion, Vector3};

/// Inertial holds and slews (0.01 rad/s about x, y, z in turn, 60 s out
/// and 60 s back) on a 10 s grid: the attitude is exact per piece.
struct Slews {
    rates: Vec<Vector3<f64>>,
    q_start: Vec<UnitQuaternion<f64>>,
}

const STEP_S: f64 = 10.0;

impl Slews {
    fn new(duration_s: f64) -> Self {
        let mut rates = Vec::new();
        let total = (duration_s / STEP_S).round() as usize;
        let axes = [Vector3::x(), Vector3::y(), Vector3::z()];
        let mut k = 0;
        while rates.len() < total {
            rates.extend(std::iter::repeat_n(Vector3::zeros(), 14));
            let a = axes[k % 3] * 0.01;
            rates.extend(std::iter::repeat_n(a, 6));
            rates.extend(std::iter::repeat_n(-a, 6));
            k += 1;
        }
        rates.truncate(total);
        let mut q = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.0);
        let mut q_start = Vec::new();
        for w in &rates {
            q_start.push(q);
            q *= rotation_step(w, STEP_S);
        }
        Self { rates, q_start }
    }
    fn piece(&self, t: f64) -> usize {
        ((t / STEP_S).floor().max(0.0) as usize).min(self.rates.len() - 1)
    }
    fn history(&self) -> BodyRate {
        BodyRate::Piecewise(RateHistory::new(STEP_S, self.rates.clone()).unwrap())
    }
}

impl AttitudeProfile for Slews {
    fn dcm_eci_from_body(&self, t_s: f64) -> Rotation3<f64> {
        self.q_eci_from_body(t_s).to_rotation_matrix()
    }
    fn body_rate_body(&self, t_s: f64) -> Vector3<f64> {
        self.rates[self.piece(t_s)]
    }
    fn q_eci_from_body(&self, t_s: f64) -> UnitQuaternion<f64> {
        let k = self.piece(t_s);
        self.q_start[k] * rotation_step(&self.rates[k], t_s - k as f64 * STEP_S)
    }
}

const RUNS: u64 = 150;
const DURATION_S: f64 = 3120.0;

/// The paper's fused case along the slews, with 300 ppm and 30″ (1σ 100
/// ppm, 1.45e-4 rad is 30″) gyro scale factor and misalignment.
fn setup(sf: StateChoice, mis: StateChoice) -> (covariance::CovarianceSetup, Slews) {
    let slews = Slews::new(DURATION_S);
    let mut s = super::montecarlo::paper_setup(false, DURATION_S);
    s.body_rate = slews.history();
    s.gyro.scale_factor_sigma = 1e-4;
    s.gyro.misalignment_sigma_rad = 1.454e-4;
    s.peak_window_s = 1000.0;
    s.estimate = EstimateChoices {
        gyro_scale_factor: sf,
        gyro_misalignment: mis,
        tracker_bias: vec![],
    };
    (s, slews)
}

/// The check of one case; returns the ratios (MC mean square over the
/// true-error variance) of every check and the calibration states' ratios
/// against their prior at the end.
fn check(sf: StateChoice, mis: StateChoice) -> (Vec<f64>, Vec<f64>) {
    let (s, profile) = setup(sf, mis);
    let stats = montecarlo::run(&s, &profile, RUNS, 20261218, None).unwrap();
    assert!(stats.failures.is_empty(), "{:?}", stats.failures);
    assert_eq!(stats.clipped, 0);
    let names = stats.calibration_states.clone();
    let nc = names.len();
    assert_eq!(nc, 9, "{names:?}");
    let cov = covariance::run(&s).unwrap();
    let n = RUNS as f64;
    // Checks at the end of five holds (before the slew) and five slews:
    // the six states prior and posterior and the nine posterior, 10 × 21
    // = 210 checks at z = 3.9 (two-sided 9.6e-5; Bonferroni family-wise
    // false alarm < 2.1 %), and 20 NEES checks.
    let z = 3.9;
    let (lo, hi) = (
        chi_square_quantile(n, -z) / n,
        chi_square_quantile(n, z) / n,
    );
    let epochs: Vec<usize> = (0..10)
        .map(|i| {
            let t = 1040.0 + 200.0 * i as f64 + if i % 2 == 0 { 0.0 } else { 20.0 };
            (t / s.update_interval_s).round() as usize - 1
        })
        .collect();
    let mut ratios = Vec::new();
    for &k in &epochs {
        let e = &stats.epochs[k];
        assert_eq!(e.count, RUNS);
        let t = stats.epoch_time_s(k);
        let mut short = s.clone();
        short.duration_s = t;
        let res = covariance::run(&short).unwrap();
        let z_post = &res.final_true_covariance;
        let ce = &cov.epochs[k];
        assert!((ce.t_s - t).abs() < 1e-9);
        let c = e.calibration.as_ref().unwrap();
        for i in 0..6 {
            for (ms, var) in [
                (
                    e.prior.sum_sq[i].to_f64(SQUARE_SCALE_LOG2) / n,
                    ce.true_prior[i],
                ),
                (
                    e.post.sum_sq[i].to_f64(SQUARE_SCALE_LOG2) / n,
                    ce.true_post[i],
                ),
            ] {
                ratios.push(ms / var);
            }
            // The six-state posterior of this run is the engine's too.
            assert!((z_post[(i, i)] / ce.true_post[i] - 1.0).abs() < 1e-9);
        }
        for j in 0..nc {
            let ms = c.post.sum_sq[j].to_f64(SQUARE_SCALE_LOG2) / n;
            ratios.push(ms / z_post[(6 + j, 6 + j)]);
        }
        // The NEES of all 15 states: N × mean is χ²(15 N).
        let dof = 15.0 * n;
        let (nlo, nhi) = (
            chi_square_quantile(dof, -z) / n,
            chi_square_quantile(dof, z) / n,
        );
        for m in [&c.prior, &c.post] {
            let mean = m.nees.to_f64(NEES_SCALE_LOG2) / n;
            assert!(
                (nlo..=nhi).contains(&mean),
                "{sf:?} {mis:?} t {t}: NEES {mean:.2} outside [{nlo:.2}, {nhi:.2}]"
            );
        }
    }
    for (i, r) in ratios.iter().enumerate() {
        assert!(
            (lo..=hi).contains(r),
            "{sf:?} {mis:?} check {i}: ratio {r:.3} outside [{lo:.3}, {hi:.3}]"
        );
    }
    let last = stats.epochs.last().unwrap().calibration.as_ref().unwrap();
    let prior_ratio = (0..nc)
        .map(|j| {
            let sigma = if j < 3 { 1e-4 } else { 1.454e-4 };
            last.post.sum_sq[j].to_f64(SQUARE_SCALE_LOG2) / n / (sigma * sigma)
        })
        .collect();
    (ratios, prior_ratio)
}

#[test]
fn val_montecarlo_with_estimated_scale_factor_and_misalignment_matches_the_covariance() {
    // 150 runs of 52 min along slews about each axis, the filter
    // estimating all nine gyro calibration states: the MC mean square of
    // every state (attitude, bias, the nine) over the covariance engine's
    // true-error variance lies in the χ²(150)/150 interval, and the mean
    // NEES of the 15 states in χ²(15·150)/150, at ten epochs. Power: the
    // estimated states' spread is far below their prior (the slews made
    // them observable), so a covariance that left them at the prior would
    // be rejected.
    let (ratios, vs_prior) = check(StateChoice::Estimate, StateChoice::Estimate);
    let (lo, hi) = ratios
        .iter()
        .fold((f64::MAX, 0.0f64), |(a, b), r| (a.min(*r), b.max(*r)));
    eprintln!(
        "estimate: {} ratios in [{lo:.3}, {hi:.3}]; against the prior {vs_prior:.3?}",
        ratios.len()
    );
    assert!(
        vs_prior.iter().filter(|r| **r < 0.3).count() >= 6,
        "{vs_prior:?}"
    );
}

#[test]
fn val_montecarlo_with_considered_misalignment_matches_the_covariance() {
    // The same with the misalignment considered (Schmidt): the filter
    // never corrects it, so its error is the truth's (its prior), and the
    // attitude, bias and the estimated scale factors are still consistent
    // with the covariance's true error, which here equals the filter's.
    let (ratios, vs_prior) = check(StateChoice::Estimate, StateChoice::Consider);
    let (lo, hi) = ratios
        .iter()
        .fold((f64::MAX, 0.0f64), |(a, b), r| (a.min(*r), b.max(*r)));
    eprintln!(
        "consider: {} ratios in [{lo:.3}, {hi:.3}]; against the prior {vs_prior:.3?}",
        ratios.len()
    );
    // Considered: at the prior (within the χ² interval); estimated scale
    // factors below it.
    for r in &vs_prior[3..] {
        assert!((0.7..1.4).contains(r), "{vs_prior:?}");
    }
}

#[test]
fn val_late_start_with_carried_states_matches_the_covariance() {
    // The runs of the slews case start at t0 = 1500 s from the covariance
    // analysis's state there: each draws its filter error (attitude, bias
    // and the nine gyro calibration states, estimated scale factor and
    // considered misalignment) and truth constants jointly from Z(t0), and
    // the extended filter starts with the whole P(t0). From t0 on the MC
    // mean squares must be the engine's true-error variances: the six
    // states prior and posterior and the nine posterior at the first
    // epochs after t0 (where a wrong start shows most), the ends of holds
    // and slews and the end, 150 runs, χ²(150)/150 at z = 3.9 (two-sided
    // 9.6e-5; Bonferroni over ≤ 210 checks: family-wise < 2.1 %); the
    // mean NEES of all 15 states in χ²(15·150)/150. Power: a start with
    // the filter error independent of the truth constants is rejected.
    let (s, profile) = setup(StateChoice::Estimate, StateChoice::Consider);
    let t0 = 1500.0;
    let cov = covariance::run_with_snapshot(&s, Some(t0)).unwrap();
    let snap = cov.snapshot.clone().expect("t0 is an update epoch");
    assert_eq!(snap.filter_covariance_full.nrows(), 15);
    assert_eq!(snap.layout.gyro_scale_misalignment, Some(6));
    let mut wrong = snap.clone();
    let n_joint = wrong.layout.n;
    for i in 0..6 {
        for j in 6..n_joint {
            wrong.true_covariance[(i, j)] = 0.0;
            wrong.true_covariance[(j, i)] = 0.0;
        }
    }
    let seed = 20261218;
    let run = |start| montecarlo::run_from(&s, &profile, Some(start), RUNS, seed, None).unwrap();
    let (stats, stats_wrong) = (run(&snap), run(&wrong));
    assert!(stats.failures.is_empty(), "{:?}", stats.failures);
    assert_eq!((stats.clipped, stats.start_s), (0, t0));
    assert_eq!(stats.calibration_states.len(), 9);
    let t_up = s.update_interval_s;
    let n = RUNS as f64;
    let z = 3.9;
    let (lo, hi) = (
        chi_square_quantile(n, -z) / n,
        chi_square_quantile(n, z) / n,
    );
    let sq =
        |m: &adkit::montecarlo::stats::Moments, i: usize| m.sum_sq[i].to_f64(SQUARE_SCALE_LOG2) / n;
    let sqc = |m: &adkit::montecarlo::stats::StateMoments, i: usize| {
        m.sum_sq[i].to_f64(SQUARE_SCALE_LOG2) / n
    };
    let checks = [
        t0 + t_up,
        t0 + 2.0 * t_up,
        t0 + 5.0 * t_up,
        1840.0,
        2040.0,
        2320.0,
        2520.0,
        2800.0,
        3040.0,
        DURATION_S,
    ];
    let (mut ratios, mut rejected_wrong) = (Vec::new(), 0);
    for &t in &checks {
        let k = ((t - t0) / t_up).round() as usize - 1;
        assert!((stats.epoch_time_s(k) - t).abs() < 1e-9);
        let (e, ew) = (&stats.epochs[k], &stats_wrong.epochs[k]);
        assert_eq!(e.count, RUNS);
        let mut short = s.clone();
        short.duration_s = t;
        let z_post = covariance::run(&short).unwrap().final_true_covariance;
        let ce = cov
            .epochs
            .iter()
            .find(|c| (c.t_s - t).abs() < 1e-6)
            .unwrap();
        let mut push = |ms: f64, mw: f64, var: f64| {
            ratios.push(ms / var);
            if !(lo..=hi).contains(&(mw / var)) {
                rejected_wrong += 1;
            }
        };
        for i in 0..6 {
            push(sq(&e.prior, i), sq(&ew.prior, i), ce.true_prior[i]);
            push(sq(&e.post, i), sq(&ew.post, i), ce.true_post[i]);
        }
        let (c, cw) = (
            e.calibration.as_ref().unwrap(),
            ew.calibration.as_ref().unwrap(),
        );
        for j in 0..9 {
            push(sqc(&c.post, j), sqc(&cw.post, j), z_post[(6 + j, 6 + j)]);
        }
        let dof = 15.0 * n;
        let (nlo, nhi) = (
            chi_square_quantile(dof, -z) / n,
            chi_square_quantile(dof, z) / n,
        );
        for m in [&c.prior, &c.post] {
            let mean = m.nees.to_f64(NEES_SCALE_LOG2) / n;
            assert!(
                (nlo..=nhi).contains(&mean),
                "t {t}: NEES {mean:.2} outside [{nlo:.2}, {nhi:.2}]"
            );
        }
    }
    let (rlo, rhi) = ratios
        .iter()
        .fold((f64::MAX, 0.0f64), |(a, b), r| (a.min(*r), b.max(*r)));
    eprintln!(
        "late start with carried states: {} ratios in [{rlo:.3}, {rhi:.3}] (interval [{lo:.3}, {hi:.3}]); wrong start rejected {rejected_wrong} times",
        ratios.len()
    );
    for (i, r) in ratios.iter().enumerate() {
        assert!(
            (lo..=hi).contains(r),
            "check {i}: ratio {r:.3} outside [{lo:.3}, {hi:.3}]"
        );
    }
    assert!(
        rejected_wrong >= 3,
        "the wrong start was rejected only {rejected_wrong} times"
    );
}
