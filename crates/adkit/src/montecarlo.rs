//! Monte Carlo: truth simulation, the flight filter ([`crate::filter`]) on
//! the simulated sensors, and exactly mergeable statistics.
//!
//! # Truth
//!
//! The body turns from the attitude profile's `q_eci_from_body` at t = 0
//! at the rate `CovarianceSetup::body_rate`. With a constant rate the true
//! attitude is `q(t) = q(0) ⊗ exp(½ωt)` (for an LVLH hold on a circular
//! orbit this is the hold itself); it is stepped per gyro period,
//! `q ← q ⊗ exp(½ωT_g)` with one precomputed step, exact to rounding
//! (renormalised each step). Along a profile the rate is a
//! [`crate::covariance::RateHistory`] on the gyro grid (or a whole multiple
//! of it), built with `RateHistory::from_profile`: each gyro period turns
//! the body at its piece's rate `ω_k`, `q ← q ⊗ exp(½ω_k T_g)`, which
//! passes through the profile's attitude at every grid time (checked
//! against the profile at every update epoch before the runs, to 10⁻⁹ rad),
//! and the gyro measures `(I + S + M) ω_k` with its bias and noise
//! ([`GyroSim::sample_at`]). The covariance analysis steps the same
//! pieces, so the two describe the same system. The gyro is sampled exactly
//! ([`GyroSim`]); each tracker channel gives `q_true ⊗ C_bt ⊗ δq(β) ⊗
//! δq(ν)` every sample period outside its outages ([`TrackerSim`]), β drawn
//! per run when `truth_has_tracker_bias`, ν ~ N(0, diag(σc², σc², σa²)),
//! and a head's own errors ([`crate::sensors::TrackerErrors`]: mounting
//! `C ⊗ δq(μ)`, and `δq(f(t) + h(t))` before the noise).
//! The initial bias is drawn from N(0, σ_b0²); the filter starts at
//! `q_true(0) ⊗ δq(a)`, `a ~ N(0, σ_att0²)`, with `b̂ = 0`, so its initial
//! error has the covariance analysis's P0.
//!
//! # Timing
//!
//! Gyro samples at `k·T_g`, k ≥ 1; tracker samples at `j·T_k`; updates at
//! `i·T_update`, i = 1 … ⌊duration/T_update⌋, the covariance engine's grid.
//! Tracker periods and the update interval must be whole multiples of the
//! gyro period. At each gyro tick the gyro sample is fed, then the tracker
//! samples of that instant, then [`Filter::advance`], so updates happen at
//! the window ends exactly.
//!
//! # Random streams and reproducibility
//!
//! Run i uses [`rng::run_rng`]`(seed, i)` only. Per run it draws, in order:
//! the gyro's initial bias, scale factors and misalignments (12 numbers),
//! each channel's β (3 each, always drawn; then, only for a head that has
//! them, its misalignment μ (3) and its field-of-view error's initial value
//! (3)), the initial attitude error (3); then per gyro sample 6 numbers and
//! per tracker sample 3 (a head with a field-of-view error draws 3 more
//! first, its Gauss-Markov step). Harmonics draw nothing. So a scenario
//! without head errors draws exactly as before they existed. Statistics are
//! fixed-point integer sums ([`stats`]), so results are bit-identical for
//! any thread count, order or sharding. Shard k of n holds the runs
//! i ≡ k (mod n).
//!
//! # Errors and statistics
//!
//! At each update epoch, before and after the update: the attitude error,
//! estimate minus truth in body axes (`2·vec(q_true* ⊗ q̂)`, the shorter
//! rotation), the drift error `b̂ − b_true`, and the NEES `εᵀP⁻¹ε` of the
//! 6-vector with the filter's own covariance (a-priori P before, a-posteriori
//! after).

pub mod rng;
pub mod stats;
pub mod truth;

use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::{Matrix6, UnitQuaternion, Vector3, Vector6};
use rayon::prelude::*;

use crate::attitude::AttitudeProfile;
use crate::covariance::{BodyRate, CovarianceSetup, RateHistory};
use crate::filter::{
    renormalise_product, rotation_step, small_angle_vector, small_rotation, Filter, FilterConfig,
    FilterError, UpdateReport, MAX_CHANNELS,
};
use crate::interval::{self, Interval};
use rand::Rng;
use rand_distr::StandardNormal;

pub use stats::{
    chi_square_quantile, shard_runs, EpochSummary, LayoutError, MergeError, MonteCarloStats,
    MonteCarloSummary, NeesCriteria, NeesVerdict, MAX_RUNS,
};
pub use truth::{GaussMarkovSim, GyroSim, TrackerSim};

/// Errors of a Monte Carlo set.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MonteCarloError {
    /// The setup cannot be simulated.
    #[error("invalid Monte Carlo setup: {0}")]
    Setup(String),
    /// The filter refused its configuration.
    #[error(transparent)]
    Filter(#[from] FilterError),
}

/// One update epoch of one run, as seen by an observer.
#[derive(Debug)]
pub struct EpochSample<'a> {
    /// Epoch index (0-based; epoch i is at (i+1)·T_update).
    pub epoch: usize,
    /// Epoch time, s.
    pub t_s: f64,
    /// What the update did (with the a-priori state and covariance).
    pub report: &'a UpdateReport,
    /// The filter after the update.
    pub filter: &'a Filter,
    /// True attitude `q_eci_from_body`.
    pub truth_attitude: UnitQuaternion<f64>,
    /// True gyro bias, rad/s.
    pub truth_bias: Vector3<f64>,
}

impl EpochSample<'_> {
    /// A-priori errors (estimate minus truth): roll, pitch, yaw (rad), drift x, y, z (rad/s).
    pub fn prior_errors(&self) -> [f64; 6] {
        estimate_errors(
            &self.report.attitude_prior,
            &self.report.bias_prior,
            &self.truth_attitude,
            &self.truth_bias,
        )
    }
    /// A-posteriori errors.
    pub fn post_errors(&self) -> [f64; 6] {
        estimate_errors(
            &self.filter.attitude(),
            &self.filter.bias(),
            &self.truth_attitude,
            &self.truth_bias,
        )
    }
}

/// Estimate minus truth: `2·vec(q_true* ⊗ q_est)` (body axes, the shorter
/// rotation) and `b_est − b_true`.
pub fn estimate_errors(
    q_est: &UnitQuaternion<f64>,
    b_est: &Vector3<f64>,
    q_true: &UnitQuaternion<f64>,
    b_true: &Vector3<f64>,
) -> [f64; 6] {
    let a = small_angle_vector(&(q_true.inverse() * q_est));
    let b = b_est - b_true;
    [a.x, a.y, a.z, b.x, b.y, b.z]
}

/// `εᵀP⁻¹ε` (NaN when P is not positive definite).
pub fn nees(e: &[f64; 6], p: &Matrix6<f64>) -> f64 {
    let v = Vector6::from_column_slice(e);
    p.cholesky().map_or(f64::NAN, |c| c.solve(&v).dot(&v))
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum RunOutcome {
    /// All epochs simulated.
    Completed,
    /// The filter stopped with an error at `t_s`.
    Failed {
        /// When.
        t_s: f64,
        /// Why.
        error: FilterError,
    },
}

/// A setup prepared for simulation (shared by all runs).
#[derive(Debug, Clone)]
pub struct RunPlan {
    setup: CovarianceSetup,
    filter_config: FilterConfig,
    q0: UnitQuaternion<f64>,
    omega: Vector3<f64>,
    truth_step: UnitQuaternion<f64>,
    /// The rate history, when the rate is not constant (`omega` and
    /// `truth_step` are then unused).
    history: Option<RateHistory>,
    gyro_dt: f64,
    steps_per_window: u64,
    n_windows: usize,
    tracker_ratio: Vec<u64>,
    outages: Vec<Vec<Interval>>,
    fingerprint: String,
}

/// Whole multiple `a/b`, if it is one (within 10⁻⁹ relative).
fn whole_ratio(a: f64, b: f64) -> Option<u64> {
    let r = a / b;
    let n = r.round();
    (n >= 1.0 && (r - n).abs() < 1e-9 * n).then_some(n as u64)
}

/// FNV-1a 64.
fn fnv1a(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

impl RunPlan {
    /// Prepares `setup` with the initial true attitude `q0_eci_from_body`.
    pub fn new(
        setup: &CovarianceSetup,
        q0_eci_from_body: UnitQuaternion<f64>,
    ) -> Result<Self, MonteCarloError> {
        let bad = |m: String| Err(MonteCarloError::Setup(m));
        let g = &setup.gyro;
        let dt = g.sample_period_s;
        if !(dt.is_finite() && dt > 0.0) {
            return bad(format!("gyro sample period {dt} s"));
        }
        let filter_config = FilterConfig::from_setup(setup);
        Filter::new(&filter_config)?;
        let Some(steps_per_window) = whole_ratio(setup.update_interval_s, dt) else {
            return bad(format!(
                "update interval {} s is not a whole number of gyro periods ({dt} s)",
                setup.update_interval_s
            ));
        };
        let mut tracker_ratio = Vec::new();
        for c in &setup.channels {
            let Some(r) = whole_ratio(c.noise.sample_period_s, dt) else {
                return bad(format!(
                    "channel {}: sample period {} s is not a whole number of gyro periods",
                    c.name, c.noise.sample_period_s
                ));
            };
            tracker_ratio.push(r);
        }
        let n_windows = (setup.duration_s / setup.update_interval_s + 1e-9).floor() as usize;
        if n_windows == 0 {
            return bad("the run is shorter than one update interval".into());
        }
        if !setup.body_rate.is_finite() {
            return bad("body rate is not finite".into());
        }
        let history = match &setup.body_rate {
            BodyRate::Constant(_) => None,
            BodyRate::Piecewise(h) => {
                if whole_ratio(h.step_s(), dt).is_none() {
                    return bad(format!(
                        "body-rate grid step {} s is not a whole number of gyro periods ({dt} s)",
                        h.step_s()
                    ));
                }
                Some(h.clone())
            }
        };
        let omega = setup.body_rate.at(0.0);
        let outages = setup
            .channels
            .iter()
            .map(|c| interval::union(c.outages.clone()))
            .collect();
        let fingerprint = format!(
            "{:016x}",
            fnv1a(&format!("adkit-mc-v1|{setup:?}|{q0_eci_from_body:?}"))
        );
        Ok(Self {
            setup: setup.clone(),
            filter_config,
            q0: q0_eci_from_body,
            omega,
            truth_step: rotation_step(&omega, dt),
            history,
            gyro_dt: dt,
            steps_per_window,
            n_windows,
            tracker_ratio,
            outages,
            fingerprint,
        })
    }

    /// Number of update epochs.
    pub fn n_epochs(&self) -> usize {
        self.n_windows
    }
    /// Gyro samples per run.
    pub fn gyro_steps(&self) -> u64 {
        self.n_windows as u64 * self.steps_per_window
    }
    /// The setup fingerprint stored in the statistics.
    pub fn fingerprint(&self) -> &str {
        &self.fingerprint
    }

    /// True attitude at `t_s`: with a constant rate in closed form,
    /// `q(0) ⊗ exp(½ωt)` (the simulation steps it per gyro period instead,
    /// the same to rounding); along a rate history, stepped from 0 through
    /// the pieces, gyro period by gyro period, as the simulation does
    /// (O(t) work), then the rest of the last period.
    pub fn truth_attitude(&self, t_s: f64) -> UnitQuaternion<f64> {
        let Some(h) = &self.history else {
            return self.q0 * rotation_step(&self.omega, t_s);
        };
        if !(t_s > 0.0 && t_s.is_finite()) {
            return self.q0;
        }
        let mut q = self.q0;
        let mut g: u64 = 0;
        loop {
            let (ta, tb) = (g as f64 * self.gyro_dt, (g + 1) as f64 * self.gyro_dt);
            let w = h.over_step(ta, tb);
            if tb > t_s {
                return renormalise_product(
                    q.quaternion() * rotation_step(&w, t_s - ta).quaternion(),
                );
            }
            q = renormalise_product(q.quaternion() * rotation_step(&w, self.gyro_dt).quaternion());
            g += 1;
        }
    }

    /// Along a rate history, the largest angle between the stepped truth and
    /// `profile` at the update epochs, rad (0 with a constant rate).
    pub fn history_mismatch_rad(&self, profile: &dyn AttitudeProfile) -> f64 {
        let Some(h) = &self.history else {
            return 0.0;
        };
        let mut q = self.q0;
        let mut worst = q.angle_to(&profile.q_eci_from_body(0.0));
        let mut g: u64 = 0;
        for _ in 0..self.n_windows {
            for _ in 0..self.steps_per_window {
                let w = h.over_step(g as f64 * self.gyro_dt, (g + 1) as f64 * self.gyro_dt);
                q = renormalise_product(
                    q.quaternion() * rotation_step(&w, self.gyro_dt).quaternion(),
                );
                g += 1;
            }
            let t = g as f64 * self.gyro_dt;
            let a = q.angle_to(&profile.q_eci_from_body(t));
            // (NaN counts as the worst.)
            if a.is_nan() || a > worst {
                worst = if a.is_nan() { f64::INFINITY } else { a };
            }
        }
        worst
    }

    /// Simulates run `run_index` of `seed`, calling `observer` at every
    /// update epoch. No allocation per step.
    pub fn simulate(
        &self,
        seed: u64,
        run_index: u64,
        observer: &mut dyn FnMut(&EpochSample<'_>),
    ) -> RunOutcome {
        let mut rng = rng::run_rng(seed, run_index);
        let s = &self.setup;
        let nch = s.channels.len().min(MAX_CHANNELS);
        let mut gyro = GyroSim::new(&s.gyro, &self.omega, &mut rng);
        let mut trackers: [Option<TrackerSim>; MAX_CHANNELS] = std::array::from_fn(|k| {
            s.channels.get(k).map(|c| {
                TrackerSim::with_errors(
                    &c.dcm_body_from_sensor,
                    &c.noise,
                    &c.errors,
                    s.truth_has_tracker_bias,
                    &mut rng,
                )
            })
        });
        let a = Vector3::new(
            rng.sample::<f64, _>(StandardNormal),
            rng.sample::<f64, _>(StandardNormal),
            rng.sample::<f64, _>(StandardNormal),
        ) * s.initial_attitude_sigma_rad;
        let q_hat0 = self.q0 * small_rotation(&a);
        let mut filter =
            match Filter::with_state(&self.filter_config, 0.0, q_hat0, Vector3::zeros()) {
                Ok(f) => f,
                Err(error) => return RunOutcome::Failed { t_s: 0.0, error },
            };
        let mut cursor = [0usize; MAX_CHANNELS];
        // Gyro ticks to each channel's next sample.
        let mut countdown = [u64::MAX; MAX_CHANNELS];
        countdown[..nch].copy_from_slice(&self.tracker_ratio[..nch]);
        // The truth, stepped exactly: q(t + T_g) = q(t) ⊗ exp(½ω T_g).
        let mut q_true = self.q0;
        let mut g: u64 = 0;
        for w in 0..self.n_windows {
            for _ in 0..self.steps_per_window {
                g += 1;
                let t = g as f64 * self.gyro_dt;
                let wm = match &self.history {
                    None => {
                        q_true =
                            renormalise_product(q_true.quaternion() * self.truth_step.quaternion());
                        gyro.sample(&mut rng)
                    }
                    Some(h) => {
                        let w = h.over_step(t - self.gyro_dt, t);
                        let step = rotation_step(&w, self.gyro_dt);
                        q_true = renormalise_product(q_true.quaternion() * step.quaternion());
                        gyro.sample_at(&w, &mut rng)
                    }
                };
                if let Err(error) = filter.feed_gyro(t, &wm) {
                    return RunOutcome::Failed { t_s: t, error };
                }
                for k in 0..nch {
                    countdown[k] -= 1;
                    if countdown[k] != 0 {
                        continue;
                    }
                    countdown[k] = self.tracker_ratio[k];
                    // Outages are sorted and merged; time only grows.
                    let out = &self.outages[k];
                    while cursor[k] < out.len() && out[cursor[k]].end_s <= t {
                        cursor[k] += 1;
                    }
                    if cursor[k] < out.len() && out[cursor[k]].contains(t) {
                        continue;
                    }
                    let Some(tr) = &mut trackers[k] else { continue };
                    tr.advance(t, &mut rng);
                    let qm = tr.measure(&q_true, &mut rng);
                    if let Err(error) = filter.feed_tracker(t, k, &qm) {
                        return RunOutcome::Failed { t_s: t, error };
                    }
                }
            }
            let t = g as f64 * self.gyro_dt;
            let report = match filter.advance(t) {
                Ok(Some(r)) => r,
                Ok(None) => {
                    return RunOutcome::Failed {
                        t_s: t,
                        error: FilterError::Config("window did not close at its end".into()),
                    }
                }
                Err(error) => return RunOutcome::Failed { t_s: t, error },
            };
            observer(&EpochSample {
                epoch: w,
                t_s: t,
                report: &report,
                filter: &filter,
                truth_attitude: q_true,
                truth_bias: gyro.bias(),
            });
        }
        RunOutcome::Completed
    }
}

/// How far a rate history's stepped attitude may depart from the profile
/// it was built from, at an update epoch, rad (rounding is about 10⁻¹³ over
/// a day of gyro steps).
pub const HISTORY_TOLERANCE_RAD: f64 = 1e-9;

/// Monte Carlo of `runs` runs (all shards), in parallel on the current rayon
/// pool. `progress`, if given, is called with the number of runs finished so
/// far after each run.
pub fn run(
    setup: &CovarianceSetup,
    profile: &dyn AttitudeProfile,
    runs: u64,
    seed: u64,
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> Result<MonteCarloStats, MonteCarloError> {
    run_shard(setup, profile, runs, seed, 0, 1, progress)
}

/// Shard `shard_k` of `shard_n` of a Monte Carlo of `runs` runs: the runs
/// `i < runs` with `i % shard_n == shard_k`. The truth starts at
/// `profile.q_eci_from_body(0)` and turns at `setup.body_rate`: a constant
/// rate must equal `profile.body_rate_body(0)` (within 10⁻⁹ relative); a
/// rate history must carry the profile's attitude to within
/// [`HISTORY_TOLERANCE_RAD`] at every update epoch
/// ([`RunPlan::history_mismatch_rad`]).
pub fn run_shard(
    setup: &CovarianceSetup,
    profile: &dyn AttitudeProfile,
    runs: u64,
    seed: u64,
    shard_k: u64,
    shard_n: u64,
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> Result<MonteCarloStats, MonteCarloError> {
    if let BodyRate::Constant(w_setup) = setup.body_rate {
        let w_profile = profile.body_rate_body(0.0);
        let dw = (w_profile - w_setup).norm();
        // (NaN fails the comparison and is refused too.)
        if dw.is_nan() || dw > 1e-9 * w_setup.norm() + 1e-15 {
            return Err(MonteCarloError::Setup(format!(
                "profile body rate {w_profile:?} differs from setup.body_rate_body {w_setup:?}"
            )));
        }
    }
    let plan = RunPlan::new(setup, profile.q_eci_from_body(0.0))?;
    let mismatch = plan.history_mismatch_rad(profile);
    if mismatch.is_nan() || mismatch > HISTORY_TOLERANCE_RAD {
        return Err(MonteCarloError::Setup(format!(
            "the body-rate history departs from the attitude profile by {mismatch:e} rad \
             (at most {HISTORY_TOLERANCE_RAD:e}); build it with RateHistory::from_profile"
        )));
    }
    run_plan_shard(&plan, runs, seed, shard_k, shard_n, progress)
}

/// [`run_shard`] on a prepared plan (strided shards; at most [`MAX_RUNS`] runs).
pub fn run_plan_shard(
    plan: &RunPlan,
    runs: u64,
    seed: u64,
    shard_k: u64,
    shard_n: u64,
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> Result<MonteCarloStats, MonteCarloError> {
    if shard_n == 0 || shard_k >= shard_n {
        return Err(MonteCarloError::Setup(format!(
            "shard {shard_k} of {shard_n}"
        )));
    }
    if runs > MAX_RUNS {
        return Err(MonteCarloError::Setup(format!(
            "{runs} runs (at most {MAX_RUNS})"
        )));
    }
    let n_epochs = plan.n_epochs();
    let empty = || {
        MonteCarloStats::empty(
            plan.fingerprint.clone(),
            seed,
            plan.setup.update_interval_s,
            n_epochs,
            runs,
            (shard_k, shard_n),
        )
    };
    let mine = shard_runs(runs, shard_k, shard_n);
    let done = AtomicUsize::new(0);
    let stats = (0..mine)
        .into_par_iter()
        .map(|j| shard_k + j * shard_n)
        .fold(empty, |mut acc, i| {
            let mut clipped = 0;
            let outcome = plan.simulate(seed, i, &mut |e| {
                let sums = &mut acc.epochs[e.epoch];
                sums.count += 1;
                sums.updated += u64::from(e.report.updated());
                let pe = e.prior_errors();
                clipped += sums.prior.add(&pe, nees(&pe, e.filter.prior_covariance()));
                let qe = e.post_errors();
                clipped += sums.post.add(&qe, nees(&qe, e.filter.covariance()));
            });
            acc.clipped += clipped;
            acc.runs += 1;
            if let RunOutcome::Failed { t_s, error } = outcome {
                acc.failures.push(stats::RunFailure {
                    run: i,
                    t_s,
                    error: error.to_string(),
                });
            }
            let n = done.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(p) = progress {
                p(n);
            }
            acc
        })
        .reduce(empty, |mut a, b| {
            a.absorb(b);
            a
        });
    Ok(stats)
}
