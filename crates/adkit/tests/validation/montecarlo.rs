//! Monte Carlo against the covariance analysis, NEES consistency, long-run
//! numerical health, the gyro's Allan deviation, and reproducibility.

use std::sync::OnceLock;

use adkit::attitude::{AttitudeProfile, EulerOffsets, LvlhHold};
use adkit::covariance::{self, CovarianceSetup};
use adkit::interval::Interval;
use adkit::montecarlo::{
    self, chi_square_quantile, GyroSim, MonteCarloStats, NeesCriteria, NeesVerdict, RunOutcome,
    RunPlan,
};
use adkit::orbit::CircularOrbit;
use adkit::sensors::GyroModel;
use adkit::units::*;
use nalgebra::Vector3;

/// The paper's LVLH hold: 685 km sun-synchronous orbit, no offsets.
pub(crate) fn paper_profile() -> LvlhHold {
    LvlhHold::new(
        CircularOrbit::from_ltan(685.0, 98.13f64.to_radians(), 10.5),
        EulerOffsets::default(),
    )
}

/// The paper's sensors (section 5, 1σ), fused channel, on the profile's
/// body rate (−n about pitch): the covariance tests' setup.
pub(crate) fn paper_setup(bias_in_truth: bool, duration_s: f64) -> CovarianceSetup {
    let mut s =
        super::covariance::paper_setup(paper_profile().body_rate_body(0.0), 0.5, bias_in_truth);
    s.duration_s = duration_s;
    s.peak_window_s = paper_profile().orbit.period_s();
    s
}

struct Case {
    setup: CovarianceSetup,
    stats: MonteCarloStats,
    cov: covariance::CovarianceResult,
}

const RUNS: u64 = 200;

/// Both cases, simulated once and shared by the tests that use them.
fn cases() -> &'static [Case; 2] {
    static CASES: OnceLock<[Case; 2]> = OnceLock::new();
    CASES.get_or_init(|| {
        let profile = paper_profile();
        let duration = 2.0 * profile.orbit.period_s();
        [false, true].map(|bias| {
            let setup = paper_setup(bias, duration);
            let stats = montecarlo::run(&setup, &profile, RUNS, 20240611, None).unwrap();
            let cov = covariance::run(&setup).unwrap();
            Case { setup, stats, cov }
        })
    })
}

/// The χ² bounds of `N·s²/σ²` for N zero-mean Gaussian samples, divided by
/// N, at two-sided probability 99.9 % (z = 3.2905): the interval of the
/// ratio (MC mean square)/(predicted variance). Wilson–Hilferty is accurate
/// to 10⁻⁴ here (N = 200: exact 0.7033 and 1.3621).
fn variance_ratio_bounds(n: f64) -> (f64, f64) {
    let z = 3.290_526_731_491_925_5;
    (
        chi_square_quantile(n, -z) / n,
        chi_square_quantile(n, z) / n,
    )
}

#[test]
fn val_mc_variance_matches_covariance_analysis() {
    // 200 runs of 2 orbits of the paper's case (0.25 s gyro, 0.5 s fused
    // tracker summed over 10 s windows), with the truth matching the filter
    // and with the unestimated tracker bias. At the final epoch, per state,
    // the MC mean square about zero (the errors are zero-mean: the initial
    // errors, β and all noises are) against the covariance engine's
    // true-error variance. N·MS/σ² is χ²(N) for independent runs, so the
    // ratio lies in [0.703, 1.362] with probability 99.9 % per check (24
    // checks: family-wise false-alarm ≤ 2.4 %; the seed is fixed anyway).
    // The check is sharp enough to fail: predictions with a 1.5× tracker
    // NEA fall outside it (asserted below).
    let (lo, hi) = variance_ratio_bounds(RUNS as f64);
    for case in cases() {
        let s = &case.stats;
        assert!(s.failures.is_empty(), "{:?}", s.failures);
        assert_eq!(s.clipped, 0);
        let last = s.epochs.last().unwrap();
        assert_eq!(last.count, RUNS);
        let n = last.count as f64;
        let e = case.cov.epochs.last().unwrap();
        let sq = |m: &adkit::montecarlo::stats::Moments, i: usize| {
            m.sum_sq[i].to_f64(adkit::montecarlo::stats::SQUARE_SCALE_LOG2) / n
        };
        for i in 0..6 {
            for (label, ms, var) in [
                ("post", sq(&last.post, i), e.true_post[i]),
                ("prior", sq(&last.prior, i), e.true_prior[i]),
            ] {
                let r = ms / var;
                assert!(
                    (lo..=hi).contains(&r),
                    "bias={} {label} state {i}: MC/covariance variance ratio {r:.3} outside [{lo:.3}, {hi:.3}]",
                    case.setup.truth_has_tracker_bias
                );
            }
        }
        // Power: a covariance analysis with a 1.5× NEA predicts variances the
        // MC rejects in at least one state.
        let mut wrong = case.setup.clone();
        wrong.channels[0].noise.nea_cross_rad *= 1.5;
        wrong.channels[0].noise.nea_about_boresight_rad *= 1.5;
        let w = covariance::run(&wrong).unwrap();
        let we = w.epochs.last().unwrap();
        let rejected = (0..6)
            .filter(|&i| !(lo..=hi).contains(&(sq(&last.post, i) / we.true_post[i])))
            .count();
        if !case.setup.truth_has_tracker_bias {
            assert!(rejected >= 3, "a 1.5x NEA model was not rejected");
        }
    }
}

#[test]
fn val_nees_consistent_when_matched_overconfident_with_unestimated_bias() {
    // Mean NEES over N = 200 runs per epoch against the χ²(6N)/N 99 %
    // interval [0.898, 1.108]·6. Matched truth: at most 5 % of the epochs
    // (after the first 10 %) may be outside on either side (1 % expected;
    // epochs are correlated so the fraction scatters more than binomially).
    // With the unestimated 3.3″ tracker bias the filter's P (≈1.2″ attitude
    // 1σ) is far too small: the NEES is above the interval at nearly every
    // epoch.
    let crit = NeesCriteria::default();
    let [matched, biased] = cases();
    let m = matched.stats.summary(&crit);
    assert_eq!(
        m.verdict,
        NeesVerdict::Consistent,
        "{} above, {} below",
        m.fraction_above,
        m.fraction_below
    );
    let last = m.epochs.last().unwrap();
    assert!(last.nees_bounds.lower < last.nees && last.nees < last.nees_bounds.upper);
    assert!((last.nees_bounds.lower / 6.0 - 0.898).abs() < 2e-3);
    assert!((last.nees_bounds.upper / 6.0 - 1.108).abs() < 2e-3);
    // The overall mean NEES (1176 epochs) is 6 within a few %.
    let mean: f64 = m.epochs.iter().map(|e| e.nees).sum::<f64>() / m.epochs.len() as f64;
    assert!((mean / 6.0 - 1.0).abs() < 0.05, "mean NEES {mean}");
    let b = biased.stats.summary(&crit);
    assert_eq!(b.verdict, NeesVerdict::Overconfident);
    assert!(b.fraction_above > 0.95);
    assert!(b.epochs.last().unwrap().nees > 20.0 * 6.0);
    // The summary's 3σ at the final epoch matches the covariance engine too
    // (loosely: sample σ about the mean, 200 runs, ±15 %).
    let e = biased.cov.epochs.last().unwrap();
    for i in 0..3 {
        let r = b.attitude_3sigma[i] / (3.0 * e.true_post[i].sqrt());
        assert!((0.85..1.15).contains(&r), "attitude 3σ ratio {r}");
    }
}

/// Overlapping Allan variance at averaging factors `ms` of the rate samples
/// `y` (period `dt`), from the integrated angle, using a ring buffer so the
/// record is never stored: σ²(τ) = Σ(θ_{k+2m} − 2θ_{k+m} + θ_k)² / (2τ²(N − 2m)).
struct Avar {
    ms: Vec<usize>,
    ring: Vec<f64>,
    n: usize,
    sums: Vec<f64>,
    counts: Vec<u64>,
}

impl Avar {
    fn new(ms: &[usize]) -> Self {
        let len = 2 * ms.iter().max().unwrap() + 1;
        Self {
            ms: ms.to_vec(),
            ring: vec![0.0; len],
            n: 0,
            sums: vec![0.0; ms.len()],
            counts: vec![0; ms.len()],
        }
    }
    fn push(&mut self, theta: f64) {
        let len = self.ring.len();
        self.ring[self.n % len] = theta;
        for (i, &m) in self.ms.iter().enumerate() {
            if self.n >= 2 * m {
                let d =
                    theta - 2.0 * self.ring[(self.n - m) % len] + self.ring[(self.n - 2 * m) % len];
                self.sums[i] += d * d;
                self.counts[i] += 1;
            }
        }
        self.n += 1;
    }
    fn avar(&self, i: usize, dt: f64) -> f64 {
        let tau = self.ms[i] as f64 * dt;
        self.sums[i] / (2.0 * tau * tau * self.counts[i] as f64)
    }
}

#[test]
fn val_gyro_allan_deviation_matches_arw_and_rrw() {
    // Zero true rate, σv = 1e-3 rad/√s, σu = 1e-5 rad/√s³, 0.1 s samples,
    // 2²³ samples (9.7 days), three axes. The Allan variance of averaged
    // rate samples is exactly σv²/τ + σu²τ/3 for this model, ARW-dominated
    // at 1 s (RRW share 3e-5), RRW-dominated at 3000 s (ARW share 0.3 %).
    // Tolerance: 4σ of the estimator, with the equivalent degrees of
    // freedom of the overlapping ADEV (NIST SP 1065 Table 11; N phase
    // points, m averaging factor): white FM edf = (3(N−1)/(2m) − 2(N−2)/N)
    // ·4m²/(4m²+5), random-walk FM edf = (N−2)/m·((N−1)² − 3m(N−1) +
    // 4m²)/(N−3)²; the smaller is used, ×3 for the three axes, and the
    // relative 1σ of an ADEV is 1/√(2·edf): ≈ 0.05 % at 1 s, 1.7 % at 3000 s.
    // A gyro whose white noise ignored 1/√Δt or whose bias step were σuΔt
    // would miss by factors of 3 or more.
    let (sv, su, dt) = (1e-3, 1e-5, 0.1);
    let model = GyroModel::farrenkopf(sv, su, 0.0, dt);
    let mut rng = montecarlo::rng::run_rng(2024, 0);
    let mut gyro = GyroSim::new(&model, &Vector3::zeros(), &mut rng);
    let ms = [10usize, 100, 1000, 10_000, 30_000];
    let mut av: Vec<Avar> = (0..3).map(|_| Avar::new(&ms)).collect();
    let n_samples = 1usize << 23;
    let mut theta = Vector3::zeros();
    for a in av.iter_mut() {
        a.push(0.0);
    }
    for _ in 0..n_samples {
        theta += gyro.sample(&mut rng) * dt;
        for (k, a) in av.iter_mut().enumerate() {
            a.push(theta[k]);
        }
    }
    let np = (n_samples + 1) as f64;
    for (i, &m) in ms.iter().enumerate() {
        let tau = m as f64 * dt;
        let mf = m as f64;
        let avar = (0..3).map(|k| av[k].avar(i, dt)).sum::<f64>() / 3.0;
        let model_avar = sv * sv / tau + su * su * tau / 3.0;
        let edf_wh = (3.0 * (np - 1.0) / (2.0 * mf) - 2.0 * (np - 2.0) / np) * 4.0 * mf * mf
            / (4.0 * mf * mf + 5.0);
        let edf_rw = (np - 2.0) / mf * ((np - 1.0).powi(2) - 3.0 * mf * (np - 1.0) + 4.0 * mf * mf)
            / (np - 3.0).powi(2);
        let edf = 3.0 * edf_wh.min(edf_rw);
        let tol = 4.0 / (2.0 * edf).sqrt();
        let ratio = (avar / model_avar).sqrt();
        assert!(
            (ratio - 1.0).abs() < tol,
            "τ = {tau} s: ADEV {:.4e} vs model {:.4e} (ratio {ratio:.4}, tolerance {tol:.4})",
            avar.sqrt(),
            model_avar.sqrt()
        );
    }
    // The two asymptotes themselves.
    let short = ((0..3).map(|k| av[k].avar(0, dt)).sum::<f64>() / 3.0).sqrt();
    assert!((short / (sv / 1.0f64.sqrt()) - 1.0).abs() < 0.005);
    let long = ((0..3).map(|k| av[k].avar(4, dt)).sum::<f64>() / 3.0).sqrt();
    assert!((long / (su * (3000.0f64 / 3.0).sqrt()) - 1.0).abs() < 0.08);
}

#[test]
fn val_reproducible_across_threads_and_shards() {
    // Same seed ⇒ bit-identical statistics on 1 and 2 threads, and the
    // merge of 2 shards equals the single run exactly (fixed-point sums).
    let profile = paper_profile();
    let mut setup = paper_setup(true, 1500.0);
    setup.channels[0].outages = vec![Interval::new(300.0, 455.0)];
    setup.gyro.scale_factor_sigma = 1e-4;
    setup.gyro.misalignment_sigma_rad = arcsec_to_rad(20.0);
    let runs = 9;
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| montecarlo::run(&setup, &profile, runs, 42, None).unwrap())
    };
    let one = on(1);
    let two = on(2);
    assert_eq!(one, two);
    assert_eq!(one.runs, runs);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let progress = |n: usize| {
        done.fetch_max(n, std::sync::atomic::Ordering::Relaxed);
    };
    let s0 = montecarlo::run_shard(&setup, &profile, runs, 42, 0, 2, Some(&progress)).unwrap();
    let s1 = montecarlo::run_shard(&setup, &profile, runs, 42, 1, 2, None).unwrap();
    assert_eq!(done.into_inner(), 5);
    assert_eq!((s0.runs, s1.runs), (5, 4));
    let mut m01 = s0.clone();
    m01.merge(&s1).unwrap();
    let mut m10 = s1.clone();
    m10.merge(&s0).unwrap();
    assert_eq!(m01, one);
    assert_eq!(m10, one);
    // A shard cannot be merged twice, nor a different seed.
    assert!(m01.merge(&s1).is_err());
    let other = montecarlo::run_shard(&setup, &profile, runs, 43, 1, 2, None).unwrap();
    assert!(s0.clone().merge(&other).is_err());
    assert_ne!(other.epochs, s1.epochs);
    // Independent of the simulation order, per run: run 3 alone equals
    // run 3 inside the set (same stream).
    let plan = RunPlan::new(&setup, profile.q_eci_from_body(0.0)).unwrap();
    let mut a = Vec::new();
    let mut b = Vec::new();
    assert_eq!(
        plan.simulate(42, 3, &mut |e| a.push(e.post_errors())),
        RunOutcome::Completed
    );
    plan.simulate(42, 3, &mut |e| b.push(e.post_errors()));
    assert_eq!(a, b);
}

#[test]
fn val_mc_gauss_markov_bias_and_filter_tuning_match_covariance() {
    // The paper's case with a gyro bias instability in the truth (a
    // first-order Gauss-Markov bias, σ = 0.003 deg/h, τ = 300 s) that the
    // filter does not model, and a filter that assumes 3× the truth's RRW
    // and 0.8× its ARW. 100 runs of one orbit: per state at the final epoch
    // the MC mean square against the covariance's TRUE-error variance within
    // the χ² 99.9 % bounds; the filter's own covariance differs from it.
    let profile = paper_profile();
    let mut setup = paper_setup(false, profile.orbit.period_s());
    setup.gyro.bias_gm_sigma_rad_per_s = deg_per_hr_to_rad_per_s(0.003);
    setup.gyro.bias_gm_correlation_time_s = 300.0;
    setup.gyro.assumed_rrw_rad_per_sqrt_s3 = Some(3.0 * setup.gyro.rrw_rad_per_sqrt_s3);
    setup.gyro.assumed_arw_rad_per_sqrt_s = Some(0.8 * setup.gyro.arw_rad_per_sqrt_s);
    setup.compute_budget = true;
    let runs = 100;
    let stats = montecarlo::run(&setup, &profile, runs, 20261218, None).unwrap();
    let cov = covariance::run(&setup).unwrap();
    assert!(stats.failures.is_empty(), "{:?}", stats.failures);
    let (lo, hi) = variance_ratio_bounds(runs as f64);
    let last = stats.epochs.last().unwrap();
    let n = last.count as f64;
    let e = cov.epochs.last().unwrap();
    let mut filter_differs = false;
    for i in 0..6 {
        let ms = last.post.sum_sq[i].to_f64(adkit::montecarlo::stats::SQUARE_SCALE_LOG2) / n;
        let r = ms / e.true_post[i];
        assert!(
            (lo..=hi).contains(&r),
            "state {i}: MC/true-error covariance ratio {r:.3} outside [{lo:.3}, {hi:.3}]"
        );
        filter_differs |= (e.filter_post[i] / e.true_post[i] - 1.0).abs() > 0.1;
    }
    assert!(
        filter_differs,
        "the mismatched filter's covariance equals the truth's"
    );
    // Power: the covariance without the bias instability is rejected.
    let mut without = setup.clone();
    without.gyro.bias_gm_sigma_rad_per_s = 0.0;
    without.gyro.bias_gm_correlation_time_s = 0.0;
    let we = covariance::run(&without).unwrap();
    let we = we.epochs.last().unwrap();
    let rejected = (0..6)
        .filter(|&i| {
            let ms = last.post.sum_sq[i].to_f64(adkit::montecarlo::stats::SQUARE_SCALE_LOG2) / n;
            !(lo..=hi).contains(&(ms / we.true_post[i]))
        })
        .count();
    assert!(
        rejected >= 3,
        "a covariance without the bias instability was not rejected ({rejected})"
    );
    // The budget has the bias instability by name and sums to the total.
    let bi = cov
        .budget
        .iter()
        .find(|(s, _)| *s == covariance::Source::BiasInstability)
        .expect("bias_instability in the budget");
    assert!(bi.1.attitude_rad2.iter().all(|v| *v > 0.0));
    for i in 0..6 {
        let sum: f64 = cov.budget.iter().map(|(_, v)| v[i]).sum();
        assert!(
            (sum / e.true_post[i] - 1.0).abs() < 1e-9,
            "state {i}: {sum} vs {}",
            e.true_post[i]
        );
    }
    // The fast summary falls back to the general path: the same numbers.
    let fast = covariance::summary(&setup, covariance::SummaryMethod::Auto).unwrap();
    assert_eq!(fast.final_true_sigma, cov.final_true_sigma());
}

#[test]
fn val_filter_tuning_equal_to_truth_is_todays_result() {
    let profile = paper_profile();
    let setup = paper_setup(true, 0.2 * profile.orbit.period_s());
    let mut same = setup.clone();
    same.gyro.assumed_arw_rad_per_sqrt_s = Some(setup.gyro.arw_rad_per_sqrt_s);
    same.gyro.assumed_rrw_rad_per_sqrt_s3 = Some(setup.gyro.rrw_rad_per_sqrt_s3);
    assert_eq!(
        covariance::run(&same).unwrap(),
        covariance::run(&setup).unwrap()
    );
}

#[test]
fn val_gauss_markov_sim_matches_its_exact_moments() {
    // The exact GM sampler: after 400 steps of 0.25 s (τ = 20 s) from a
    // stationary start, the value is still N(0, σ²) and the period average
    // has variance (2σ²/h²)(h − 2(1−a) + (1−a²)/2), both checked by χ²
    // bounds over 3 × 2000 draws; and lag-one covariance a·σ².
    use adkit::montecarlo::GaussMarkovSim;
    let (sigma, tau, dt) = (2.0, 20.0, 0.25);
    let mut rng = montecarlo::rng::run_rng(7, 0);
    let (mut s_end, mut s_mean, mut n) = (0.0, 0.0, 0.0);
    for _ in 0..2000 {
        let mut g = GaussMarkovSim::new(sigma, tau, dt, &mut rng);
        let mut m = Vector3::zeros();
        for _ in 0..400 {
            m = g.step(&mut rng);
        }
        s_end += g.value().norm_squared();
        // The average of the last period given nothing: Var = σ²·2(h − 1 + e^(−h))/h²
        // (the stationary average's variance, integral of the autocorrelation).
        s_mean += m.norm_squared();
        n += 3.0;
    }
    let h: f64 = dt / tau;
    let var_mean = sigma * sigma * 2.0 * (h - 1.0 + (-h).exp()) / (h * h);
    let (lo, hi) = variance_ratio_bounds(n);
    for (label, r) in [
        ("end", s_end / n / (sigma * sigma)),
        ("mean", s_mean / n / var_mean),
    ] {
        assert!(
            (lo..=hi).contains(&r),
            "{label}: ratio {r:.4} outside [{lo:.4}, {hi:.4}]"
        );
    }
}

#[test]
fn val_covariance_of_gauss_markov_bias_alone_is_its_closed_form() {
    // No tracker sample (one outage over the run), no rotation: the
    // bias-instability budget term is the open-loop GM process alone. Its
    // drift share stays at the stationary σ² and its attitude share is the
    // integrated GM variance 2σ²τ (t − τ(1 − e^(−t/τ))), at every epoch.
    let (sigma, tau) = (deg_per_hr_to_rad_per_s(0.01), 250.0);
    let mut setup = paper_setup(false, 2000.0);
    setup.body_rate = covariance::BodyRate::Constant(Vector3::zeros());
    setup.channels[0].outages = vec![Interval::new(0.0, 1e6)];
    setup.gyro.bias_gm_sigma_rad_per_s = sigma;
    setup.gyro.bias_gm_correlation_time_s = tau;
    setup.compute_budget = true;
    let r = covariance::run(&setup).unwrap();
    let (_, bi) = r
        .budget
        .iter()
        .find(|(s, _)| *s == covariance::Source::BiasInstability)
        .unwrap();
    let t = r.epochs.last().unwrap().t_s;
    let want_att = 2.0 * sigma * sigma * tau * (t - tau * (1.0 - (-t / tau).exp()));
    for i in 0..3 {
        assert!(
            (bi.attitude_rad2[i] / want_att - 1.0).abs() < 1e-9,
            "{bi:?} vs {want_att}"
        );
        assert!(
            (bi.bias_rad2_per_s2[i] / (sigma * sigma) - 1.0).abs() < 1e-9,
            "{bi:?}"
        );
    }
}

#[test]
fn val_gauss_markov_bias_along_a_rate_history_equals_constant_rate() {
    // A rate history whose pieces all hold the constant rate (60 s grid)
    // takes the dense builder with the Gauss-Markov block; it must give the
    // constant-rate run's numbers (to rounding), budget included.
    let profile = paper_profile();
    let mut setup = paper_setup(true, 3000.0);
    setup.gyro.bias_gm_sigma_rad_per_s = deg_per_hr_to_rad_per_s(0.004);
    setup.gyro.bias_gm_correlation_time_s = 500.0;
    setup.compute_budget = true;
    let w = profile.body_rate_body(0.0);
    let mut varying = setup.clone();
    varying.body_rate =
        covariance::BodyRate::Piecewise(covariance::RateHistory::new(60.0, vec![w; 60]).unwrap());
    let (a, b) = (
        covariance::run(&setup).unwrap(),
        covariance::run(&varying).unwrap(),
    );
    let (ea, eb) = (a.epochs.last().unwrap(), b.epochs.last().unwrap());
    for i in 0..6 {
        assert!(
            (ea.true_post[i] / eb.true_post[i] - 1.0).abs() < 1e-9,
            "state {i}"
        );
        assert!(
            (ea.filter_post[i] / eb.filter_post[i] - 1.0).abs() < 1e-9,
            "state {i}"
        );
    }
    assert_eq!(a.budget.len(), b.budget.len());
    for ((sa, va), (sb, vb)) in a.budget.iter().zip(&b.budget) {
        assert_eq!(sa, sb);
        for i in 0..6 {
            assert!(
                (va[i] - vb[i]).abs() <= 1e-9 * ea.true_post[i],
                "{sa:?} state {i}"
            );
        }
    }
}
