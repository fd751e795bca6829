//! The two-axis MEKF and the Monte Carlo of Earth horizon and fine sun
//! sensors (examples/kompsat) against the covariance engine's two-axis
//! channels: the filter's covariance recursion against the engine's dense
//! window maps, and the Monte Carlo's error statistics against the
//! engine's true-error covariance within χ² bounds (with the radiance
//! error, through an eclipse), NEES when the truth has only what the
//! filter models, and a deliberately wrong truth that the checks reject.

use std::sync::OnceLock;

use adkit::attitude::{AttitudeProfile, LvlhHold};
use adkit::covariance::two_axis::{run as covariance_run, TwoAxisSetup};
use adkit::covariance::{CovarianceResult, EpochVariances};
use adkit::filter::propagate_attitude;
use adkit::filter::{Mekf, MekfConfig};
use adkit::interval::Interval;
use adkit::montecarlo::stats::{
    Moments, MonteCarloStats, NeesCriteria, NeesVerdict, SQUARE_SCALE_LOG2,
};
use adkit::montecarlo::{chi_square_quantile, two_axis as mc};
use adkit::sensors::two_axis::tangent_angles;
use nalgebra::{Vector2, Vector3};

const KOMPSAT: &str = include_str!("../../../../examples/kompsat/scenario.toml");

/// The kompsat example's Monte Carlo setup with `sets`, and its profile.
fn kompsat_mc(sets: &[&str]) -> (TwoAxisSetup, LvlhHold) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let sc = adkit::scenario::load_scenario("kompsat.toml", KOMPSAT, &sets)
        .unwrap()
        .scenario;
    adkit::study::montecarlo::two_axis_setup(&sc)
        .unwrap()
        .unwrap()
}

/// The last eclipse that ends inside the run (the sun sensors' common
/// outage).
pub(super) fn last_eclipse(s: &TwoAxisSetup) -> Interval {
    s.channels
        .iter()
        .flat_map(|c| c.outages.iter().copied())
        .filter(|o| o.end_s < s.base.duration_s - 600.0)
        .max_by(|a, b| a.start_s.total_cmp(&b.start_s))
        .expect("an eclipse in the run")
}

#[test]
fn val_two_axis_filter_covariance_is_the_engines_filter_covariance() {
    // The MEKF's sequential recursion (per-sample 2-row accumulation of
    // the summed residual's covariance, lazy Φ/Qd propagation, the gain on
    // the stacked sums) against the covariance engine's dense augmented
    // window maps, over 1.5 orbits of the kompsat example: two Earth
    // sensors every second, two sun sensors entering and leaving their
    // 60° cones and an eclipse, so the channel mix changes from window to
    // window. Fed the exact measurements of the nominal attitude (truth =
    // estimate, so H at the estimate is H at the nominal direction and the
    // gyro rate is the true one), the filter's covariance after every
    // update equals the engine's filter covariance; diagonals asserted to
    // 1e-7 relative (measured about 1e-11).
    let (mut setup, profile) = kompsat_mc(&["montecarlo.orbits=1.5"]);
    setup.base.compute_budget = false;
    let cov = covariance_run(&setup).unwrap();
    let config = MekfConfig::from_two_axis_setup(&setup);
    assert!(setup.base.channels.is_empty());
    let q0 = profile.q_eci_from_body(0.0);
    let mut f = Mekf::<6>::with_state(&config, 0.0, q0, Vector3::zeros()).unwrap();
    let w = profile.body_rate_body(0.0);
    let dt = setup.base.gyro.sample_period_s;
    let mut q_true = q0;
    let ratio: Vec<u64> = setup
        .channels
        .iter()
        .map(|c| (c.sample_period_s / dt).round() as u64)
        .collect();
    let mut worst: f64 = 0.0;
    let mut checked = 0;
    let mut updated_with = std::collections::BTreeSet::new();
    let epochs: Vec<&EpochVariances> = cov.epochs.iter().collect();
    let steps = (setup.base.duration_s / dt).round() as u64;
    let mut ei = 0;
    for g in 1..=steps {
        let t = g as f64 * dt;
        q_true = propagate_attitude(&q_true, &w, dt);
        f.feed_gyro(t, &w).unwrap();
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
            f.feed_direction(t, k, &Vector2::new(a, b), &(q_true * v))
                .unwrap();
        }
        if let Some(r) = f.advance(t).unwrap() {
            while ei < epochs.len() && epochs[ei].t_s < r.t_s - 1e-6 {
                ei += 1;
            }
            let e = epochs[ei];
            assert!((e.t_s - r.t_s).abs() < 1e-6);
            assert_eq!(e.updated, r.updated(), "t = {}", r.t_s);
            updated_with.insert(r.used);
            let p = f.covariance();
            for i in 0..6 {
                let rel = (p[(i, i)] / e.filter_post[i] - 1.0).abs();
                worst = worst.max(rel);
            }
            checked += 1;
        }
    }
    eprintln!(
        "{checked} epochs, update mixes {updated_with:?}: worst relative difference {worst:e}"
    );
    assert_eq!(
        checked,
        epochs.len(),
        "every epoch is stored in this short run"
    );
    // The mix changed: Earth sensors alone and with one sun sensor at least.
    assert!(updated_with.len() >= 3, "{updated_with:?}");
    assert!(
        worst < 1e-7,
        "filter covariance differs from the engine's by {worst:e}"
    );
}

/// Runs of a Monte Carlo case, shared by the tests below.
pub(super) const RUNS: u64 = 200;

pub(super) struct Case {
    pub setup: TwoAxisSetup,
    pub stats: MonteCarloStats,
    pub cov: CovarianceResult,
}

fn case(sets: &[&str], seed: u64) -> Case {
    let (setup, profile) = kompsat_mc(sets);
    case_of(setup, &profile, seed)
}

/// [`RUNS`] runs of `setup` (no budget) and its covariance prediction.
pub(super) fn case_of(mut setup: TwoAxisSetup, profile: &LvlhHold, seed: u64) -> Case {
    setup.base.compute_budget = false;
    let stats = mc::run(&setup, profile, RUNS, seed, None).unwrap();
    let cov = covariance_run(&setup).unwrap();
    Case { setup, stats, cov }
}

/// 1.3 orbits: the first transient, the eclipse, the sunlit arc after it
/// (the radiance-free case flies 2.3, so its checked eclipse, the second,
/// starts from the steady state).
const ORBITS: &str = "montecarlo.orbits=1.3";

fn with_radiance() -> &'static Case {
    static C: OnceLock<Case> = OnceLock::new();
    C.get_or_init(|| case(&[ORBITS], 20261218))
}

fn without_radiance() -> &'static Case {
    static C: OnceLock<Case> = OnceLock::new();
    C.get_or_init(|| {
        case(
            &[
                "montecarlo.orbits=2.3",
                "earth_radiance.roll_deg_3sigma=0",
                "earth_radiance.pitch_deg_3sigma=0",
            ],
            20261219,
        )
    })
}

/// The epochs checked: the last before the eclipse, a quarter, half and
/// three quarters into it, the first after it, then every 600 s to the
/// end, and the end.
pub(super) fn checked_epochs(c: &Case) -> Vec<usize> {
    let ecl = last_eclipse(&c.setup);
    let t: Vec<f64> = (0..c.stats.epochs.len())
        .map(|i| c.stats.epoch_time_s(i))
        .collect();
    let at = |x: f64| t.iter().position(|&ti| ti >= x).unwrap_or(t.len() - 1);
    let mut out = vec![
        at(ecl.start_s).saturating_sub(1),
        at(ecl.start_s + 0.25 * ecl.duration_s()),
        at(ecl.start_s + 0.5 * ecl.duration_s()),
        at(ecl.start_s + 0.75 * ecl.duration_s()),
        at(ecl.end_s),
    ];
    let mut x = ecl.end_s + 600.0;
    while x < *t.last().unwrap() {
        out.push(at(x));
        x += 600.0;
    }
    out.push(t.len() - 1);
    out.dedup();
    out
}

/// Mean square of state `i` at an epoch (about zero: every error source
/// is zero-mean).
pub(super) fn ms(m: &Moments, n: u64, i: usize) -> f64 {
    m.sum_sq[i].to_f64(SQUARE_SCALE_LOG2) / n as f64
}

/// The engine's epoch at time `t_s`.
pub(super) fn cov_epoch(cov: &CovarianceResult, t_s: f64) -> &EpochVariances {
    cov.epochs
        .iter()
        .find(|e| (e.t_s - t_s).abs() < 1e-6)
        .expect("epoch stored")
}

/// MC mean square / predicted true-error variance at every checked epoch
/// and state (after the update, and before it at the end), with the
/// Bonferroni χ²(N)/N interval for family-wise false-alarm 1 %.
/// (epoch, state (6..12: before the update), ratio) per check.
pub(super) type Checks = Vec<(usize, usize, f64)>;

pub(super) fn ratios(c: &Case, predicted: &CovarianceResult) -> (Checks, (f64, f64)) {
    let ep = checked_epochs(c);
    let mut out = Vec::new();
    for &k in &ep {
        let e = &c.stats.epochs[k];
        assert_eq!(e.count, RUNS);
        let p = cov_epoch(predicted, c.stats.epoch_time_s(k));
        for i in 0..6 {
            out.push((k, i, ms(&e.post, e.count, i) / p.true_post[i]));
        }
    }
    let last = ep[ep.len() - 1];
    let e = &c.stats.epochs[last];
    let p = cov_epoch(predicted, c.stats.epoch_time_s(last));
    for i in 0..6 {
        out.push((last, i + 6, ms(&e.prior, e.count, i) / p.true_prior[i]));
    }
    // The two-sided normal quantile of 0.01 / K.
    let k = out.len() as f64;
    let z = normal_upper_quantile(0.01 / (2.0 * k));
    let n = RUNS as f64;
    (
        out,
        (
            chi_square_quantile(n, -z) / n,
            chi_square_quantile(n, z) / n,
        ),
    )
}

/// `z` with `P(Z > z) = p` for a standard normal, by bisection on the
/// complementary CDF (Abramowitz & Stegun 7.1.26 for erfc, |error| < 1.5e-7).
fn normal_upper_quantile(p: f64) -> f64 {
    let q = |z: f64| {
        let x = z / std::f64::consts::SQRT_2;
        let t = 1.0 / (1.0 + 0.327_591_1 * x);
        let poly = t
            * (0.254_829_592
                + t * (-0.284_496_736
                    + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
        0.5 * poly * (-x * x).exp()
    };
    let (mut lo, mut hi) = (0.0, 10.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if q(mid) > p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn normal_quantile_matches_tables() {
    // P(Z > 2.5758) = 0.005, P(Z > 3.7087) = 1.0417e-4 (48 checks at 1 %).
    assert!((normal_upper_quantile(0.005) - 2.575_829).abs() < 1e-4);
    assert!((normal_upper_quantile(0.01 / 96.0) - 3.708_691).abs() < 1e-4);
}

pub(super) fn assert_within(c: &Case, what: &str) {
    assert!(c.stats.failures.is_empty(), "{:?}", c.stats.failures);
    assert_eq!(c.stats.clipped, 0);
    let (r, (lo, hi)) = ratios(c, &c.cov);
    let bad: Vec<_> = r.iter().filter(|x| !(lo..=hi).contains(&x.2)).collect();
    let furthest = r.iter().map(|x| (x.2.ln()).abs()).fold(0.0, f64::max).exp();
    eprintln!(
        "{what}: eclipse {:?} of a {} s run, {} epochs",
        last_eclipse(&c.setup),
        c.setup.base.duration_s,
        checked_epochs(c).len()
    );
    eprintln!(
        "{what}: {} checks, ratios {:.3}..{:.3} (furthest from 1: x{furthest:.3}), bounds [{lo:.3}, {hi:.3}]",
        r.len(),
        r.iter().map(|x| x.2).fold(f64::INFINITY, f64::min),
        r.iter().map(|x| x.2).fold(0.0, f64::max),
    );
    assert!(
        bad.is_empty(),
        "{what}: outside [{lo:.3}, {hi:.3}]: {bad:?}"
    );
}

#[test]
fn val_two_axis_montecarlo_matches_the_covariance_with_radiance_through_an_eclipse() {
    // 200 runs of 1.3 orbits of examples/kompsat (two Earth sensors with
    // the shared Gauss-Markov radiance error, two fine sun sensors with
    // their cones and the conical-shadow eclipse). At the checked epochs
    // (before, in and after the eclipse, every 600 s after it) the MC mean
    // square of each state over the engine's true-error variance lies in
    // the χ²(200)/200 interval at the Bonferroni z for a 1 % family-wise
    // false alarm.
    let c = with_radiance();
    assert_within(c, "with radiance");
    // The filter does not model the radiance: overconfident.
    let s = c.stats.summary(&NeesCriteria::default());
    assert_eq!(s.verdict, NeesVerdict::Overconfident);
}

#[test]
fn val_two_axis_montecarlo_without_radiance_is_consistent_and_yaw_grows_in_eclipse() {
    // The truth has only what the filter models (the radiance σ set to 0):
    // variance ratios within the bounds, the NEES consistent (the
    // tracker tests' criteria: χ²(6N) 99 % interval, at most 5 % of the
    // epochs outside on either side), and through the eclipse, with no
    // sun sensor, yaw grows in the covariance and in the MC alike.
    let c = without_radiance();
    assert_within(c, "without radiance");
    let s = c.stats.summary(&NeesCriteria::default());
    assert_eq!(
        s.verdict,
        NeesVerdict::Consistent,
        "{} above, {} below",
        s.fraction_above,
        s.fraction_below
    );
    let ecl = last_eclipse(&c.setup);
    let t: Vec<f64> = (0..c.stats.epochs.len())
        .map(|i| c.stats.epoch_time_s(i))
        .collect();
    let before = t.iter().position(|&x| x >= ecl.start_s).unwrap() - 1;
    let after = t.iter().position(|&x| x >= ecl.end_s).unwrap() - 1;
    let yaw_cov = |k: usize| cov_epoch(&c.cov, t[k]).true_post[2].sqrt();
    let yaw_mc = |k: usize| ms(&c.stats.epochs[k].post, RUNS, 2).sqrt();
    let g_cov = yaw_cov(after) / yaw_cov(before);
    let g_mc = yaw_mc(after) / yaw_mc(before);
    eprintln!("yaw through the eclipse: covariance x{g_cov:.3}, MC x{g_mc:.3}");
    assert!(g_cov > 1.05, "covariance yaw growth {g_cov}");
    assert!(g_mc > 1.0, "MC yaw growth {g_mc}");
    // No sun-sensor update in the eclipse: only the Earth sensors' rows.
    let mid = t
        .iter()
        .position(|&x| x >= ecl.start_s + 0.5 * ecl.duration_s())
        .unwrap();
    assert_eq!(c.stats.epochs[mid].updated, RUNS);
}

#[test]
fn val_two_axis_montecarlo_rejects_a_doubled_radiance_and_a_missing_one() {
    // Power: the same checks fail when the model is wrong.
    // (1) The truth's radiance doubled, against the nominal prediction.
    let wrong_truth = case(
        &[
            ORBITS,
            "earth_radiance.roll_deg_3sigma=0.086",
            "earth_radiance.pitch_deg_3sigma=0.174",
        ],
        20261220,
    );
    let nominal = &with_radiance().cov;
    let (r, (lo, hi)) = ratios(&wrong_truth, nominal);
    let rejected = r.iter().filter(|x| !(lo..=hi).contains(&x.2)).count();
    eprintln!(
        "doubled radiance: {rejected} of {} checks rejected",
        r.len()
    );
    assert!(rejected >= 10, "only {rejected} rejections");
    // (2) The radiance-free MC against the prediction with radiance.
    let c = without_radiance();
    let (mut with, _) = kompsat_mc(&["montecarlo.orbits=2.3"]);
    with.base.compute_budget = false;
    let (r, (lo, hi)) = ratios(c, &covariance_run(&with).unwrap());
    let rejected = r.iter().filter(|x| !(lo..=hi).contains(&x.2)).count();
    eprintln!(
        "radiance missing from the truth: {rejected} of {} rejected",
        r.len()
    );
    assert!(rejected >= 10, "only {rejected} rejections");
}

#[test]
fn two_axis_montecarlo_is_reproducible_and_shards_merge_exactly() {
    let (setup, profile) = kompsat_mc(&["montecarlo.orbits=0.2"]);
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
    let other_seed = mc::run(&setup, &profile, 7, 6, None).unwrap();
    assert_ne!(other_seed.epochs, all.epochs);
}
