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
//! samples of that instant, then [`Mekf::advance`], so updates happen at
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
pub mod two_axis;

use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, UnitQuaternion, Vector3, Vector6};
use rayon::prelude::*;

use crate::attitude::AttitudeProfile;
use crate::covariance::two_axis::TwoAxisSetup;
use crate::covariance::{BodyRate, CovarianceSetup, CovarianceSnapshot, RateHistory, TruthLayout};
use crate::filter::{
    renormalise_product, rotation_step, small_angle_vector, small_rotation, Estimator, FilterError,
    Mekf, MekfConfig, UpdateReport, CARRIED_STATES, MAX_CHANNELS,
};

/// The filter a run flies without carried states.
type SixState = Mekf<6>;
/// The filter a run flies with carried calibration states.
type CarriedFilter = Mekf<CARRIED_STATES>;
/// A covariance of [`CarriedFilter`].
type CarriedMatrix = nalgebra::SMatrix<f64, CARRIED_STATES, CARRIED_STATES>;
/// A state vector of [`CarriedFilter`].
pub type CarriedVector = nalgebra::SVector<f64, CARRIED_STATES>;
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
pub struct EpochSample<'a, F = SixState> {
    /// Epoch index (0-based; epoch i is at (i+1)·T_update).
    pub epoch: usize,
    /// Epoch time, s.
    pub t_s: f64,
    /// What the update did (with the a-priori state and covariance).
    pub report: &'a UpdateReport,
    /// The filter after the update.
    pub filter: &'a F,
    /// True attitude `q_eci_from_body`.
    pub truth_attitude: UnitQuaternion<f64>,
    /// True gyro bias, rad/s.
    pub truth_bias: Vector3<f64>,
    /// The truth gyro's `S + M`.
    pub truth_scale_misalignment: Matrix3<f64>,
    /// Each channel's true constant error (bias plus head misalignment,
    /// tracker axes), rad (zero past the channels).
    pub truth_tracker_constant: [Vector3<f64>; MAX_CHANNELS],
}

impl EpochSample<'_, CarriedFilter> {
    /// Estimate minus truth of every filter state in the extended filter's
    /// layout, before (`prior`) or after the update: the six of
    /// [`EpochSample::prior_errors`], the tracker blocks `β̂ − β` and the
    /// gyro block `û − u` (`u = [sx, sy, sz, mxy, mxz, myx, myz, mzx,
    /// mzy]` of the truth's `S + M`).
    pub fn extended_errors(&self, prior: bool) -> CarriedVector {
        let six = if prior {
            self.prior_errors()
        } else {
            self.post_errors()
        };
        let cal = if prior {
            self.filter.prior_calibration()
        } else {
            self.filter.calibration()
        };
        let mut e = CarriedVector::zeros();
        e.fixed_rows_mut::<6>(0)
            .copy_from(&Vector6::from_column_slice(&six));
        for (k, truth) in self.truth_tracker_constant.iter().enumerate() {
            if let Some(b) = self.filter.tracker_cols(k) {
                for i in 0..3 {
                    e[b + i] = cal[b + i] - truth[i];
                }
            }
        }
        if let Some(g) = self.filter.gyro_cols() {
            let m = &self.truth_scale_misalignment;
            let u = [
                m[(0, 0)],
                m[(1, 1)],
                m[(2, 2)],
                m[(0, 1)],
                m[(0, 2)],
                m[(1, 0)],
                m[(1, 2)],
                m[(2, 0)],
                m[(2, 1)],
            ];
            for i in 0..9 {
                e[g + i] = cal[g + i] - u[i];
            }
        }
        e
    }
}

impl<F: Estimator> EpochSample<'_, F> {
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

/// `εᵀP⁻¹ε` over the states with positive variance among the first `n`
/// (NaN when that block is not positive definite); the others' errors are
/// not counted. Also returns how many states counted.
pub fn nees_carried(e: &CarriedVector, p: &CarriedMatrix, n: usize) -> (f64, usize) {
    let mut m = CarriedMatrix::identity();
    let mut v = CarriedVector::zeros();
    let mut dof = 0;
    let n = n.min(CARRIED_STATES);
    for i in 0..n {
        if p[(i, i)] > 0.0 {
            dof += 1;
            v[i] = e[i];
            for j in 0..n {
                if p[(j, j)] > 0.0 {
                    m[(i, j)] = p[(i, j)];
                }
            }
        }
    }
    let d = m.cholesky().map_or(f64::NAN, |c| c.solve(&v).dot(&v));
    (d, dof)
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
    /// The filter's configuration (with the setup's carried states: the
    /// runs then fly [`CarriedFilter`], else [`SixState`]).
    filter_config: MekfConfig,
    q0: UnitQuaternion<f64>,
    omega: Vector3<f64>,
    truth_step: UnitQuaternion<f64>,
    /// The rate history, when the rate is not constant (`omega` and
    /// `truth_step` are then unused).
    history: Option<RateHistory>,
    /// Along a history, each gyro period's rate and truth step from the
    /// runs' first tick on (`steps[i]` ends at tick `g_first + i + 1`),
    /// computed once per plan exactly as the loop would (empty: computed
    /// per tick, for runs longer than [`MAX_PRECOMPUTED_STEPS`]).
    steps: Vec<(Vector3<f64>, UnitQuaternion<f64>)>,
    gyro_dt: f64,
    steps_per_window: u64,
    n_windows: usize,
    tracker_ratio: Vec<u64>,
    outages: Vec<Vec<Interval>>,
    fingerprint: String,
    /// A late start ([`RunPlan::starting_at`]); none: runs from t = 0.
    start: Option<LateStart>,
    /// Earth and sun sensors beside the trackers
    /// ([`RunPlan::with_directions`]); their filter channels follow the
    /// trackers'.
    directions: Option<two_axis::DirectionPlan>,
}

/// Runs that start at an update epoch `t0` from the covariance analysis's
/// state there ([`CovarianceSnapshot`]).
#[derive(Debug, Clone)]
struct LateStart {
    t0_s: f64,
    /// Gyro ticks and update windows before `t0`.
    g0: u64,
    w0: usize,
    /// The stepped true attitude at `t0` (as a run from 0 steps it).
    q_true0: UnitQuaternion<f64>,
    /// The filter's covariance at `t0`.
    filter_p: Matrix6<f64>,
    /// The extended filter's whole covariance at `t0` (the six and the
    /// carried states), when the runs fly it.
    extended_p: Option<CarriedMatrix>,
    /// `L` with `L Lᵀ = Z(t0)` ([`psd_factor`]).
    factor: DMatrix<f64>,
    layout: TruthLayout,
}

/// A factor `L` with `L Lᵀ = Z` of a symmetric positive semi-definite `Z`
/// (rank deficiency allowed): `Z` is scaled to its correlation matrix `R =
/// D⁻¹ Z D⁻¹` (`D` its standard deviations; zero ones stay zero), `R = V Λ
/// Vᵀ` by the symmetric eigen-decomposition, and `L = D V √max(Λ, 0)`, so
/// states of very different scales (rad, rad/s, ppm) keep their relative
/// accuracy. Negative eigenvalues (rounding, at most ~10⁻¹² of the largest)
/// are set to zero. `None` when `Z` is not square or has a non-finite or
/// negative diagonal entry.
pub fn psd_factor(z: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = z.nrows();
    if z.ncols() != n || (0..n).any(|i| !(z[(i, i)].is_finite() && z[(i, i)] >= 0.0)) {
        return None;
    }
    if z.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let d: Vec<f64> = (0..n).map(|i| z[(i, i)].sqrt()).collect();
    let r = DMatrix::from_fn(n, n, |i, j| {
        if d[i] > 0.0 && d[j] > 0.0 {
            0.5 * (z[(i, j)] + z[(j, i)]) / (d[i] * d[j])
        } else {
            0.0
        }
    });
    let eig = r.symmetric_eigen();
    Some(DMatrix::from_fn(n, n, |i, j| {
        d[i] * eig.eigenvectors[(i, j)] * eig.eigenvalues[j].max(0.0).sqrt()
    }))
}

/// A run's state at a late start, drawn from `N(0, Z(t0))`: the filter's
/// error and the truth's constants and slow states.
#[derive(Debug, Clone, PartialEq)]
pub struct StartState {
    /// The filter's attitude error φ (truth minus estimate, body axes), rad.
    pub attitude_error: Vector3<f64>,
    /// The filter's bias error Δb (the random-walk bias minus the
    /// estimate), rad/s.
    pub bias_error: Vector3<f64>,
    /// Per channel: the head's constant error (β + μ, tracker axes), rad.
    pub tracker_constant: Vec<Vector3<f64>>,
    /// The gyro's `S + M`.
    pub scale_misalignment: Matrix3<f64>,
    /// The gyro's Gauss-Markov bias, rad/s.
    pub gauss_markov: Vector3<f64>,
    /// Per channel: the field-of-view error, tracker axes, rad.
    pub fov: Vec<Vector3<f64>>,
    /// The joint state in [`TruthLayout`] order.
    pub joint: DVector<f64>,
}

impl LateStart {
    /// Draws the joint state (`layout.n` standard normals, in order).
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> StartState {
        let n = self.layout.n;
        let zeta = DVector::from_fn(n, |_, _| rng.sample::<f64, _>(StandardNormal));
        let y = &self.factor * zeta;
        let v3 = |o: usize| Vector3::new(y[o], y[o + 1], y[o + 2]);
        let block = |c: &Option<usize>| c.map_or(Vector3::zeros(), v3);
        let sm = self
            .layout
            .gyro_scale_misalignment
            .map_or(Matrix3::zeros(), |g| {
                let u = |i: usize| y[g + i];
                // u = [sx, sy, sz, mxy, mxz, myx, myz, mzx, mzy], (S + M)ω = D(ω) u.
                Matrix3::new(u(0), u(3), u(4), u(5), u(1), u(6), u(7), u(8), u(2))
            });
        StartState {
            attitude_error: v3(0),
            bias_error: v3(3),
            tracker_constant: self.layout.tracker_constant.iter().map(block).collect(),
            scale_misalignment: sm,
            gauss_markov: block(&self.layout.gyro_gauss_markov),
            fov: self.layout.fov.iter().map(block).collect(),
            joint: y,
        }
    }
}

/// Whole multiple `a/b`, if it is one (within 10⁻⁹ relative).
fn whole_ratio(a: f64, b: f64) -> Option<u64> {
    let r = a / b;
    let n = r.round();
    (n >= 1.0 && (r - n).abs() < 1e-9 * n).then_some(n as u64)
}

/// The time grid every Monte Carlo plan flies: the gyro period, the gyro
/// steps per update window, the windows per run and the body rate (a
/// constant, or the history whose grid is whole gyro periods). Shared by
/// the tracker plan ([`RunPlan::new`]) and the one with direction
/// channels ([`RunPlan::with_directions`]).
pub(crate) struct RunGrid {
    pub dt: f64,
    pub steps_per_window: u64,
    pub n_windows: usize,
    pub omega: Vector3<f64>,
    pub history: Option<RateHistory>,
}

impl RunGrid {
    /// Checks `setup`'s gyro period, update interval, duration and body
    /// rate for a run.
    pub(crate) fn of(setup: &CovarianceSetup) -> Result<Self, MonteCarloError> {
        let bad = |m: String| Err(MonteCarloError::Setup(m));
        let dt = setup.gyro.sample_period_s;
        if !(dt.is_finite() && dt > 0.0) {
            return bad(format!("gyro sample period {dt} s"));
        }
        let Some(steps_per_window) = whole_ratio(setup.update_interval_s, dt) else {
            return bad(format!(
                "update interval {} s is not a whole number of gyro periods ({dt} s)",
                setup.update_interval_s
            ));
        };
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
        Ok(Self {
            dt,
            steps_per_window,
            n_windows,
            omega: setup.body_rate.at(0.0),
            history,
        })
    }

    /// Gyro periods per sample of the channel `name`.
    pub(crate) fn sample_ratio(&self, name: &str, period_s: f64) -> Result<u64, MonteCarloError> {
        whole_ratio(period_s, self.dt).ok_or_else(|| {
            MonteCarloError::Setup(format!(
                "channel {name}: sample period {period_s} s is not a whole number of gyro periods"
            ))
        })
    }
}

impl RunGrid {
    /// The tracker channels' gyro periods per sample and merged outages.
    pub(crate) fn tracker_schedule(
        &self,
        setup: &CovarianceSetup,
    ) -> Result<(Vec<u64>, Vec<Vec<Interval>>), MonteCarloError> {
        let ratio = setup
            .channels
            .iter()
            .map(|c| self.sample_ratio(&c.name, c.noise.sample_period_s))
            .collect::<Result<Vec<_>, _>>()?;
        let outages = setup
            .channels
            .iter()
            .map(|c| interval::union(c.outages.clone()))
            .collect();
        Ok((ratio, outages))
    }
}

/// Along a history, the rate and truth step of every gyro period from tick
/// `g_first + 1` to `g_end`, as the run loop would compute them (empty
/// without a history, or for more than [`MAX_PRECOMPUTED_STEPS`]).
pub(crate) fn precomputed_steps(
    history: Option<&RateHistory>,
    g_first: u64,
    g_end: u64,
    dt: f64,
) -> Vec<(Vector3<f64>, UnitQuaternion<f64>)> {
    let n = g_end.saturating_sub(g_first);
    let Some(h) = history else {
        return Vec::new();
    };
    if n > MAX_PRECOMPUTED_STEPS {
        return Vec::new();
    }
    (g_first + 1..=g_end)
        .map(|g| {
            let t = g as f64 * dt;
            let w = h.over_step(t - dt, t);
            (w, rotation_step(&w, dt))
        })
        .collect()
}

/// The body's true motion per gyro period (module notes): one constant
/// step, or a history's pieces (precomputed from tick `g0 + 1`, else per
/// tick).
pub(crate) struct Motion<'a> {
    pub truth_step: &'a UnitQuaternion<f64>,
    pub history: Option<&'a RateHistory>,
    pub steps: &'a [(Vector3<f64>, UnitQuaternion<f64>)],
    pub dt: f64,
}

impl Motion<'_> {
    /// Steps `q_true` over gyro period `g` (ending at `g·T_g`; the steps
    /// were precomputed from tick `g0 + 1`) and samples the gyro over it.
    #[inline]
    pub(crate) fn tick<R: Rng>(
        &self,
        q_true: &mut UnitQuaternion<f64>,
        g: u64,
        g0: u64,
        gyro: &mut GyroSim,
        rng: &mut R,
    ) -> Vector3<f64> {
        match self.history {
            None => {
                *q_true = renormalise_product(q_true.quaternion() * self.truth_step.quaternion());
                gyro.sample(rng)
            }
            Some(h) => {
                let (w, step) = match self.steps.get((g - g0 - 1) as usize) {
                    Some(&(w, step)) => (w, step),
                    None => {
                        let t = g as f64 * self.dt;
                        let w = h.over_step(t - self.dt, t);
                        (w, rotation_step(&w, self.dt))
                    }
                };
                *q_true = renormalise_product(q_true.quaternion() * step.quaternion());
                gyro.sample_at(&w, rng)
            }
        }
    }
}

/// Which channels sample at a gyro tick: channel k at the ticks that are
/// multiples of its ratio, outside its (sorted, merged) outages; time only
/// grows, so an outage cursor per channel suffices.
pub(crate) struct SampleClock<const N: usize> {
    countdown: [u64; N],
    cursor: [usize; N],
}

impl<const N: usize> SampleClock<N> {
    /// The clock of channels with `ratio` gyro periods per sample, from
    /// tick `g0`.
    pub(crate) fn new(ratio: &[u64], g0: u64) -> Self {
        let mut countdown = [u64::MAX; N];
        for (c, r) in countdown.iter_mut().zip(ratio) {
            *c = r - g0 % r;
        }
        Self {
            countdown,
            cursor: [0; N],
        }
    }

    /// Whether channel `k` (of `ratio` periods per sample, outages `out`)
    /// samples at this tick, time `t_s` (call once per channel and tick).
    #[inline]
    pub(crate) fn due(&mut self, k: usize, ratio: u64, out: &[Interval], t_s: f64) -> bool {
        self.countdown[k] -= 1;
        if self.countdown[k] != 0 {
            return false;
        }
        self.countdown[k] = ratio;
        let c = &mut self.cursor[k];
        while *c < out.len() && out[*c].end_s <= t_s {
            *c += 1;
        }
        !(*c < out.len() && out[*c].contains(t_s))
    }
}

/// The tracker samples of one gyro tick at `t_s`, in channel order: each
/// due channel's truth error stepped and its measurement of `q_true`
/// given to `feed(k, q_meas)`.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn tracker_samples<R: Rng>(
    clock: &mut SampleClock<MAX_CHANNELS>,
    trackers: &mut [Option<TrackerSim>],
    ratio: &[u64],
    outages: &[Vec<Interval>],
    t_s: f64,
    q_true: &UnitQuaternion<f64>,
    rng: &mut R,
    mut feed: impl FnMut(usize, &UnitQuaternion<f64>) -> Result<(), FilterError>,
) -> Result<(), FilterError> {
    for (k, tracker) in trackers.iter_mut().enumerate() {
        if !clock.due(k, ratio[k], &outages[k], t_s) {
            continue;
        }
        let Some(tr) = tracker else { continue };
        tr.advance(t_s, rng);
        let qm = tr.measure(q_true, rng);
        feed(k, &qm)?;
    }
    Ok(())
}

/// Each tracker channel's truth for a run from t = 0 (the module notes'
/// draws, in channel order).
pub(crate) fn draw_trackers<R: Rng + ?Sized>(
    s: &CovarianceSetup,
    rng: &mut R,
) -> [Option<TrackerSim>; MAX_CHANNELS] {
    std::array::from_fn(|k| {
        s.channels.get(k).map(|c| {
            TrackerSim::with_errors(
                &c.dcm_body_from_sensor,
                &c.noise,
                &c.errors,
                s.truth_has_tracker_bias,
                rng,
            )
        })
    })
}

/// The filter's initial attitude `q0 ⊗ δq(a)`, `a ~ N(0, σ_att0²)` (3 draws).
pub(crate) fn draw_initial_estimate<R: Rng + ?Sized>(
    s: &CovarianceSetup,
    q0: &UnitQuaternion<f64>,
    rng: &mut R,
) -> UnitQuaternion<f64> {
    let a = Vector3::new(
        rng.sample::<f64, _>(StandardNormal),
        rng.sample::<f64, _>(StandardNormal),
        rng.sample::<f64, _>(StandardNormal),
    ) * s.initial_attitude_sigma_rad;
    q0 * small_rotation(&a)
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
        let mut plan = Self::unprepared(setup, q0_eci_from_body)?;
        plan.precompute_steps(0);
        Ok(plan)
    }

    /// Along a history, the rate and truth step of every gyro period after
    /// tick `g_first` (when there are at most [`MAX_PRECOMPUTED_STEPS`]).
    fn precompute_steps(&mut self, g_first: u64) {
        let g_end = self.n_windows as u64 * self.steps_per_window;
        self.steps = precomputed_steps(self.history.as_ref(), g_first, g_end, self.gyro_dt);
    }

    fn unprepared(
        setup: &CovarianceSetup,
        q0_eci_from_body: UnitQuaternion<f64>,
    ) -> Result<Self, MonteCarloError> {
        Self::unprepared_with(setup, q0_eci_from_body, MekfConfig::from_setup(setup))
    }

    /// [`RunPlan::unprepared`] with the filter `filter_config` (the
    /// setup's trackers and, for [`RunPlan::with_directions`], its
    /// direction channels).
    fn unprepared_with(
        setup: &CovarianceSetup,
        q0_eci_from_body: UnitQuaternion<f64>,
        filter_config: MekfConfig,
    ) -> Result<Self, MonteCarloError> {
        let grid = RunGrid::of(setup)?;
        let dt = grid.dt;
        if !setup.estimate.all_ignored() {
            crate::covariance::estimate::check_carried(setup)
                .map_err(|e| MonteCarloError::Setup(e.to_string()))?;
        }
        if filter_config.is_six_state() {
            SixState::new(&filter_config)?;
        } else {
            CarriedFilter::with_state(&filter_config, 0.0, q0_eci_from_body, Vector3::zeros())?;
        }
        let (tracker_ratio, outages) = grid.tracker_schedule(setup)?;
        let RunGrid {
            steps_per_window,
            n_windows,
            omega,
            history,
            ..
        } = grid;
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
            steps: Vec::new(),
            gyro_dt: dt,
            steps_per_window,
            n_windows,
            tracker_ratio,
            outages,
            fingerprint,
            start: None,
            directions: None,
        })
    }

    /// [`RunPlan::new`] of a setup with Earth horizon and fine sun sensors
    /// (`setup.channels`) beside its trackers (`setup.base.channels`, may
    /// be none): the runs fly their truth ([`two_axis`]) and the filter's
    /// direction channels. Refused: carried calibration states, more than
    /// [`MAX_CHANNELS`] trackers or [`crate::filter::MAX_DIRECTION_CHANNELS`]
    /// direction channels, sample periods that are not whole numbers of
    /// gyro periods.
    pub fn with_directions(
        setup: &TwoAxisSetup,
        q0_eci_from_body: UnitQuaternion<f64>,
    ) -> Result<Self, MonteCarloError> {
        let directions = two_axis::DirectionPlan::new(setup)?;
        let mut plan = Self::unprepared_with(
            &setup.base,
            q0_eci_from_body,
            MekfConfig::from_two_axis_setup(setup),
        )?;
        plan.directions = Some(directions);
        plan.fingerprint = format!(
            "{:016x}",
            fnv1a(&format!(
                "adkit-mc-two-axis-v1|{setup:?}|{q0_eci_from_body:?}"
            ))
        );
        plan.precompute_steps(0);
        Ok(plan)
    }

    /// [`RunPlan::new`] for runs that start at the update epoch
    /// `snapshot.t_s` of a covariance analysis of `setup`
    /// ([`crate::covariance::run_with_snapshot`]) from its state there:
    /// each run draws its filter error and truth constants jointly from
    /// `N(0, Z(t0))` and its filter starts with `P(t0)`. Exact in
    /// distribution for the linear model (see `docs/montecarlo.md`). With
    /// carried calibration states the runs fly the [`CarriedFilter`] from
    /// the snapshot's whole filter covariance, and the joint draw holds the
    /// carried states' errors (their truth is the drawn error, their
    /// estimate zero). Refused when a head has harmonics (the error then
    /// has a mean the snapshot does not carry) or the snapshot is not of
    /// this setup's grid or states.
    pub fn starting_at(
        setup: &CovarianceSetup,
        q0_eci_from_body: UnitQuaternion<f64>,
        snapshot: &CovarianceSnapshot,
    ) -> Result<Self, MonteCarloError> {
        let mut plan = Self::unprepared(setup, q0_eci_from_body)?;
        let bad = |m: String| Err(MonteCarloError::Setup(m));
        if setup.channels.iter().any(|c| c.errors.has_harmonics()) {
            return bad("a late start needs zero-mean errors: a head has harmonics".into());
        }
        let extended_p = match plan.extended_config() {
            None => None,
            Some(cfg) => {
                let nf = cfg.layout.n_states;
                let full = &snapshot.filter_covariance_full;
                if full.shape() != (nf, nf) || snapshot.layout.n < nf {
                    return bad(format!(
                        "the covariance snapshot at {} s holds {} filter states, the setup \
                         carries {nf}",
                        snapshot.t_s,
                        full.nrows()
                    ));
                }
                let mut p = CarriedMatrix::zeros();
                p.view_mut((0, 0), (nf, nf)).copy_from(full);
                Some(p)
            }
        };
        let w0 = snapshot.epoch + 1;
        let t0 = snapshot.t_s;
        if w0 >= plan.n_windows
            || (t0 - w0 as f64 * setup.update_interval_s).abs() > 1e-6
            || snapshot.layout.tracker_constant.len() != setup.channels.len()
            || snapshot.layout.fov.len() != setup.channels.len()
            || snapshot.true_covariance.nrows() != snapshot.layout.n
        {
            return bad(format!(
                "the covariance snapshot at {t0} s is not an update epoch inside this run"
            ));
        }
        let Some(factor) = psd_factor(&snapshot.true_covariance) else {
            return bad(format!(
                "the true-error covariance at {t0} s is not positive semi-definite"
            ));
        };
        let g0 = w0 as u64 * plan.steps_per_window;
        let mut q = plan.q0;
        for g in 1..=g0 {
            q = plan.truth_step_at(q, g);
        }
        plan.fingerprint = format!(
            "{:016x}",
            fnv1a(&format!(
                "{}|start={t0:?}|{:?}|{:?}",
                plan.fingerprint, snapshot.filter_covariance, snapshot.true_covariance
            ))
        );
        if extended_p.is_some() {
            plan.fingerprint = format!(
                "{:016x}",
                fnv1a(&format!(
                    "{}|full={:?}",
                    plan.fingerprint, snapshot.filter_covariance_full
                ))
            );
        }
        plan.start = Some(LateStart {
            t0_s: t0,
            g0,
            w0,
            q_true0: q,
            filter_p: snapshot.filter_covariance,
            extended_p,
            factor,
            layout: snapshot.layout.clone(),
        });
        plan.precompute_steps(g0);
        Ok(plan)
    }

    /// A late start's true attitude at its epoch (the truth stepped from 0
    /// as a full run steps it).
    pub fn start_truth_attitude(&self) -> Option<UnitQuaternion<f64>> {
        self.start.as_ref().map(|s| s.q_true0)
    }

    /// When the runs start, s (0 unless [`RunPlan::starting_at`]).
    pub fn start_s(&self) -> f64 {
        self.start.as_ref().map_or(0.0, |s| s.t0_s)
    }

    /// The state a late-start run `run_index` of `seed` starts from (its
    /// first draws; none without a late start).
    pub fn start_state(&self, seed: u64, run_index: u64) -> Option<StartState> {
        let mut rng = rng::run_rng(seed, run_index);
        self.start.as_ref().map(|s| s.draw(&mut rng))
    }

    /// The body's motion as the runs step it.
    fn motion(&self) -> Motion<'_> {
        Motion {
            truth_step: &self.truth_step,
            history: self.history.as_ref(),
            steps: &self.steps,
            dt: self.gyro_dt,
        }
    }

    /// The truth stepped over gyro period `g` (ending at `g·T_g`), as
    /// [`RunPlan::simulate`] steps it.
    #[inline]
    fn truth_step_at(&self, q: UnitQuaternion<f64>, g: u64) -> UnitQuaternion<f64> {
        match &self.history {
            None => renormalise_product(q.quaternion() * self.truth_step.quaternion()),
            Some(h) => {
                let t = g as f64 * self.gyro_dt;
                let w = h.over_step(t - self.gyro_dt, t);
                renormalise_product(q.quaternion() * rotation_step(&w, self.gyro_dt).quaternion())
            }
        }
    }

    /// Number of update epochs (from the start).
    pub fn n_epochs(&self) -> usize {
        self.n_windows - self.start.as_ref().map_or(0, |s| s.w0)
    }
    /// Gyro samples per run.
    pub fn gyro_steps(&self) -> u64 {
        self.n_epochs() as u64 * self.steps_per_window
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
    /// `profile` at the update epochs the runs fly (from a late start's
    /// epoch on, that epoch included), rad (0 with a constant rate).
    pub fn history_mismatch_rad(&self, profile: &dyn AttitudeProfile) -> f64 {
        let Some(h) = &self.history else {
            return 0.0;
        };
        let (g0, w0, q0, t0) = self
            .start
            .as_ref()
            .map_or((0, 0, self.q0, 0.0), |s| (s.g0, s.w0, s.q_true0, s.t0_s));
        let mut q = q0;
        let mut worst = q.angle_to(&profile.q_eci_from_body(t0));
        if worst.is_nan() {
            worst = f64::INFINITY;
        }
        let mut g: u64 = g0;
        for _ in w0..self.n_windows {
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

    /// True when the runs fly the [`CarriedFilter`] (the setup carries a
    /// calibration source; [`RunPlan::simulate_extended`]).
    pub fn is_extended(&self) -> bool {
        !self.filter_config.is_six_state()
    }

    /// The filter's configuration when the runs fly the carried-state
    /// filter.
    pub fn extended_config(&self) -> Option<&MekfConfig> {
        self.is_extended().then_some(&self.filter_config)
    }

    /// A run's draws from t = 0 (see the module notes): the gyro, the
    /// trackers and the filter's initial attitude.
    fn draw_start<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
    ) -> (
        GyroSim,
        [Option<TrackerSim>; MAX_CHANNELS],
        Option<two_axis::DirectionRun>,
        UnitQuaternion<f64>,
    ) {
        let s = &self.setup;
        let gyro = GyroSim::new(&s.gyro, &self.omega, rng);
        let trackers = draw_trackers(s, rng);
        let directions = self.directions.as_ref().map(|d| d.start(rng));
        (
            gyro,
            trackers,
            directions,
            draw_initial_estimate(s, &self.q0, rng),
        )
    }

    /// A late-start run's truth and the filter's start (see
    /// [`RunPlan::simulate`]): the gyro, the trackers, `q̂(t0)` and `b̂(t0)`.
    fn draw_late_start<R: Rng + ?Sized>(
        &self,
        st: &LateStart,
        rng: &mut R,
    ) -> (
        GyroSim,
        [Option<TrackerSim>; MAX_CHANNELS],
        UnitQuaternion<f64>,
        Vector3<f64>,
    ) {
        let s = &self.setup;
        let x = st.draw(rng);
        // The truth's random-walk bias at t0 is 0 (only the error b − b̂
        // matters), so b̂ = −Δb; q̂ = q_true ⊗ δq(φ)⁻¹. A carried
        // calibration state's truth is its drawn error, its estimate zero
        // (the filter starts with zero calibration estimates).
        let gyro = GyroSim::with_state(
            &s.gyro,
            &self.omega,
            Vector3::zeros(),
            x.scale_misalignment,
            Some(x.gauss_markov),
        );
        let trackers: [Option<TrackerSim>; MAX_CHANNELS] = std::array::from_fn(|k| {
            s.channels.get(k).map(|c| {
                TrackerSim::with_state(
                    &c.dcm_body_from_sensor,
                    &c.noise,
                    &c.errors,
                    x.tracker_constant[k],
                    Some(x.fov[k]),
                    st.t0_s,
                )
            })
        });
        let q_hat0 = st.q_true0 * small_rotation(&(-x.attitude_error));
        (gyro, trackers, q_hat0, -x.bias_error)
    }

    /// [`RunPlan::simulate`] with the [`CarriedFilter`] (the same draws,
    /// from t = 0 or a late start with the snapshot's whole filter
    /// covariance; a plan without carried states fails at 0).
    pub fn simulate_extended(
        &self,
        seed: u64,
        run_index: u64,
        observer: &mut dyn FnMut(&EpochSample<'_, CarriedFilter>),
    ) -> RunOutcome {
        let Some(cfg) = self.extended_config() else {
            return RunOutcome::Failed {
                t_s: 0.0,
                error: FilterError::Config("the setup carries no calibration state".into()),
            };
        };
        let mut rng = rng::run_rng(seed, run_index);
        let (gyro, trackers, directions, filter) = match &self.start {
            None => {
                let (gyro, trackers, directions, q_hat0) = self.draw_start(&mut rng);
                (
                    gyro,
                    trackers,
                    directions,
                    CarriedFilter::with_state(cfg, 0.0, q_hat0, Vector3::zeros()),
                )
            }
            Some(st) => {
                let (gyro, trackers, q_hat0, b_hat0) = self.draw_late_start(st, &mut rng);
                let filter = match &st.extended_p {
                    Some(p) => {
                        CarriedFilter::with_state_covariance(cfg, st.t0_s, q_hat0, b_hat0, p)
                    }
                    None => Err(FilterError::Config(
                        "the late start has no extended covariance".into(),
                    )),
                };
                (gyro, trackers, None, filter)
            }
        };
        match filter {
            Ok(filter) => self.fly(rng, gyro, trackers, directions, filter, observer),
            Err(error) => RunOutcome::Failed {
                t_s: self.start_s(),
                error,
            },
        }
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
        let (gyro, trackers, directions, filter) = match &self.start {
            None => {
                let (gyro, trackers, directions, q_hat0) = self.draw_start(&mut rng);
                let filter = match SixState::with_state(
                    &self.filter_config,
                    0.0,
                    q_hat0,
                    Vector3::zeros(),
                ) {
                    Ok(f) => f,
                    Err(error) => return RunOutcome::Failed { t_s: 0.0, error },
                };
                (gyro, trackers, directions, filter)
            }
            Some(st) => {
                let (gyro, trackers, q_hat0, b_hat0) = self.draw_late_start(st, &mut rng);
                let filter = match SixState::with_state_covariance(
                    &self.filter_config,
                    st.t0_s,
                    q_hat0,
                    b_hat0,
                    &st.filter_p,
                ) {
                    Ok(f) => f,
                    Err(error) => {
                        return RunOutcome::Failed {
                            t_s: st.t0_s,
                            error,
                        }
                    }
                };
                (gyro, trackers, None, filter)
            }
        };
        self.fly(rng, gyro, trackers, directions, filter, observer)
    }

    /// The truth and sensor loop of a run, feeding `filter`.
    fn fly<F: Estimator, R: Rng>(
        &self,
        mut rng: R,
        mut gyro: GyroSim,
        mut trackers: [Option<TrackerSim>; MAX_CHANNELS],
        mut directions: Option<two_axis::DirectionRun>,
        mut filter: F,
        observer: &mut dyn FnMut(&EpochSample<'_, F>),
    ) -> RunOutcome {
        let s = &self.setup;
        let nch = s.channels.len().min(MAX_CHANNELS);
        let (g0, w0, q_start) = self
            .start
            .as_ref()
            .map_or((0, 0, self.q0), |st| (st.g0, st.w0, st.q_true0));
        let mut clock = SampleClock::<MAX_CHANNELS>::new(&self.tracker_ratio[..nch], g0);
        let motion = self.motion();
        // The truth, stepped exactly: q(t + T_g) = q(t) ⊗ exp(½ω T_g).
        let mut q_true = q_start;
        let mut g: u64 = g0;
        for w in w0..self.n_windows {
            for _ in 0..self.steps_per_window {
                g += 1;
                let t = g as f64 * self.gyro_dt;
                let wm = motion.tick(&mut q_true, g, g0, &mut gyro, &mut rng);
                if let Err(error) = filter.feed_gyro(t, &wm) {
                    return RunOutcome::Failed { t_s: t, error };
                }
                if let Err(error) = tracker_samples(
                    &mut clock,
                    &mut trackers[..nch],
                    &self.tracker_ratio,
                    &self.outages,
                    t,
                    &q_true,
                    &mut rng,
                    |k, qm| filter.feed_tracker(t, k, qm).map(|_| ()),
                ) {
                    return RunOutcome::Failed { t_s: t, error };
                }
                if let (Some(plan), Some(run)) = (&self.directions, directions.as_mut()) {
                    // Direction channel k is filter channel nch + k.
                    if let Err(error) = plan.tick(run, t, &q_true, &mut rng, |k, z, v| {
                        filter.feed_direction(t, nch + k, z, v).map(|_| ())
                    }) {
                        return RunOutcome::Failed { t_s: t, error };
                    }
                }
            }
            let t = g as f64 * self.gyro_dt;
            let report = match window_report(filter.advance(t), t) {
                Ok(r) => r,
                Err(failed) => return failed,
            };
            observer(&EpochSample {
                epoch: w - w0,
                t_s: t,
                report: &report,
                filter: &filter,
                truth_attitude: q_true,
                truth_bias: gyro.bias(),
                truth_scale_misalignment: gyro.scale_misalignment(),
                truth_tracker_constant: std::array::from_fn(|k| {
                    trackers[k]
                        .as_ref()
                        .map_or(Vector3::zeros(), TrackerSim::constant_error)
                }),
            });
        }
        RunOutcome::Completed
    }
}

/// The update a run loop's `advance` at the window end `t_s` must have
/// made; a window left open there, or a filter error, ends the run.
pub(crate) fn window_report<R>(
    closed: Result<Option<R>, FilterError>,
    t_s: f64,
) -> Result<R, RunOutcome> {
    match closed {
        Ok(Some(r)) => Ok(r),
        Ok(None) => Err(RunOutcome::Failed {
            t_s,
            error: FilterError::Config("window did not close at its end".into()),
        }),
        Err(error) => Err(RunOutcome::Failed { t_s, error }),
    }
}

/// The most gyro periods a plan precomputes its truth steps for (56 bytes
/// each: 29 MB at most; a longer run steps per tick, the same numbers).
pub const MAX_PRECOMPUTED_STEPS: u64 = 1 << 19;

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
    run_shard_from(setup, profile, None, runs, seed, shard_k, shard_n, progress)
}

/// [`run`] from a late start: with `start`, the runs start at its epoch from
/// the covariance analysis's state there ([`RunPlan::starting_at`]); the
/// statistics' epochs are those after it ([`MonteCarloStats::start_s`]).
pub fn run_from(
    setup: &CovarianceSetup,
    profile: &dyn AttitudeProfile,
    start: Option<&CovarianceSnapshot>,
    runs: u64,
    seed: u64,
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> Result<MonteCarloStats, MonteCarloError> {
    run_shard_from(setup, profile, start, runs, seed, 0, 1, progress)
}

/// [`run_shard`] from a late start ([`run_from`]).
#[allow(clippy::too_many_arguments)]
pub fn run_shard_from(
    setup: &CovarianceSetup,
    profile: &dyn AttitudeProfile,
    start: Option<&CovarianceSnapshot>,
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
    let q0 = profile.q_eci_from_body(0.0);
    let plan = match start {
        None => RunPlan::new(setup, q0)?,
        Some(snap) => RunPlan::starting_at(setup, q0, snap)?,
    };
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
        let mut e = MonteCarloStats::empty(
            plan.fingerprint.clone(),
            seed,
            plan.setup.update_interval_s,
            n_epochs,
            runs,
            (shard_k, shard_n),
        );
        e.start_s = plan.start_s();
        e
    };
    if let Some(cfg) = plan.extended_config() {
        return Ok(run_plan_shard_extended(
            plan, cfg, runs, seed, shard_k, shard_n, progress, empty,
        ));
    }
    Ok(fold_six_state(
        runs,
        shard_k,
        shard_n,
        progress,
        empty,
        |i, record| plan.simulate(seed, i, &mut |e| record(e.six_state())),
    ))
}

/// One epoch of a six-state run as the statistics take it: the update
/// flag, and the errors with the filter's covariance before (a-priori) and
/// after the update.
pub(crate) struct SixStateEpoch<'a> {
    pub epoch: usize,
    pub updated: bool,
    pub prior: ([f64; 6], &'a Matrix6<f64>),
    pub post: ([f64; 6], &'a Matrix6<f64>),
}

impl EpochSample<'_, SixState> {
    /// The epoch as the six-state statistics take it.
    pub(crate) fn six_state(&self) -> SixStateEpoch<'_> {
        SixStateEpoch {
            epoch: self.epoch,
            updated: self.report.updated(),
            prior: (self.prior_errors(), self.filter.prior_covariance()),
            post: (self.post_errors(), self.filter.covariance()),
        }
    }
}

/// [`fold_runs`] of six-state runs: `simulate(i, record)` flies run `i`,
/// giving `record` each epoch; its errors and NEES go into the sums.
pub(crate) fn fold_six_state(
    runs: u64,
    shard_k: u64,
    shard_n: u64,
    progress: Option<&(dyn Fn(usize) + Sync)>,
    empty: impl Fn() -> MonteCarloStats + Sync + Send,
    simulate: impl Fn(u64, &mut dyn FnMut(SixStateEpoch<'_>)) -> RunOutcome + Sync + Send,
) -> MonteCarloStats {
    fold_runs(runs, shard_k, shard_n, progress, empty, |acc, i| {
        let mut clipped = 0;
        let outcome = simulate(i, &mut |e| {
            let sums = &mut acc.epochs[e.epoch];
            sums.count += 1;
            sums.updated += u64::from(e.updated);
            clipped += sums.prior.add(&e.prior.0, nees(&e.prior.0, e.prior.1));
            clipped += sums.post.add(&e.post.0, nees(&e.post.0, e.post.1));
        });
        (outcome, clipped)
    })
}

/// The runs `i < runs` of shard `shard_k` of `shard_n` in parallel: `one`
/// simulates run `i` into the statistics (returning its outcome and the
/// values it clipped), the failures and progress are recorded here.
fn fold_runs(
    runs: u64,
    shard_k: u64,
    shard_n: u64,
    progress: Option<&(dyn Fn(usize) + Sync)>,
    empty: impl Fn() -> MonteCarloStats + Sync + Send,
    one: impl Fn(&mut MonteCarloStats, u64) -> (RunOutcome, u64) + Sync + Send,
) -> MonteCarloStats {
    let mine = shard_runs(runs, shard_k, shard_n);
    let done = AtomicUsize::new(0);
    (0..mine)
        .into_par_iter()
        .map(|j| shard_k + j * shard_n)
        .fold(&empty, |mut acc, i| {
            let (outcome, clipped) = one(&mut acc, i);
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
        .reduce(&empty, |mut a, b| {
            a.absorb(b);
            a
        })
}

/// The layout indices (from 6) of the calibration states a Monte Carlo
/// of `cfg` records: the carried ones with a positive prior.
fn recorded_states(cfg: &MekfConfig) -> Vec<(usize, String)> {
    cfg.layout
        .states
        .iter()
        .enumerate()
        .filter(|(_, s)| s.choice.carried() && s.prior_variance > 0.0)
        .map(|(i, s)| (6 + i, s.name.clone()))
        .collect()
}

/// [`run_plan_shard`] with the extended filter: the six states' sums as
/// for the six-state filter (their NEES with the six-state block of P),
/// and the calibration states' sums with the NEES of every filter state
/// with a positive variance.
#[allow(clippy::too_many_arguments)]
fn run_plan_shard_extended(
    plan: &RunPlan,
    cfg: &MekfConfig,
    runs: u64,
    seed: u64,
    shard_k: u64,
    shard_n: u64,
    progress: Option<&(dyn Fn(usize) + Sync)>,
    empty6: impl Fn() -> MonteCarloStats + Sync + Send,
) -> MonteCarloStats {
    let recorded = recorded_states(cfg);
    let n_states = cfg.layout.n_states;
    let nc = recorded.len();
    let empty = || {
        let mut e = empty6();
        e.calibration_states = recorded.iter().map(|(_, n)| n.clone()).collect();
        for ep in &mut e.epochs {
            ep.calibration = Some(stats::CalibrationSums {
                prior: stats::StateMoments::zeros(nc),
                post: stats::StateMoments::zeros(nc),
            });
        }
        e
    };
    fold_runs(runs, shard_k, shard_n, progress, empty, |acc, i| {
        let mut clipped = 0;
        let mut cal = [0.0; CARRIED_STATES];
        let outcome = plan.simulate_extended(seed, i, &mut |e| {
            let sums = &mut acc.epochs[e.epoch];
            sums.count += 1;
            sums.updated += u64::from(e.report.updated());
            for (prior, p) in [
                (true, e.filter.prior_covariance()),
                (false, e.filter.covariance()),
            ] {
                let x = e.extended_errors(prior);
                let six: [f64; 6] = std::array::from_fn(|k| x[k]);
                let p6: Matrix6<f64> = p.fixed_view::<6, 6>(0, 0).into_owned();
                // (The calibration sums are made with the epochs.)
                let Some(c) = sums.calibration.as_mut() else {
                    return;
                };
                let (m6, mc) = if prior {
                    (&mut sums.prior, &mut c.prior)
                } else {
                    (&mut sums.post, &mut c.post)
                };
                clipped += m6.add(&six, nees(&six, &p6));
                for (k, (idx, _)) in recorded.iter().enumerate() {
                    cal[k] = x[*idx];
                }
                clipped += mc.add(&cal[..nc], nees_carried(&x, p, n_states).0);
            }
        });
        (outcome, clipped)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn psd_factor_reproduces_a_rank_deficient_badly_scaled_matrix() {
        // Z = A Aᵀ of rank 2 in 4 states of scales 1e-5, 1e-8, 1e-4, 0.
        let a = DMatrix::from_row_slice(4, 2, &[1e-5, 2e-5, -3e-8, 1e-8, 2e-4, 0.0, 0.0, 0.0]);
        let z = &a * a.transpose();
        let l = psd_factor(&z).unwrap();
        let back = &l * l.transpose();
        for i in 0..4 {
            for j in 0..4 {
                let scale = (z[(i, i)] * z[(j, j)]).sqrt().max(f64::MIN_POSITIVE);
                assert!(
                    ((back[(i, j)] - z[(i, j)]) / scale).abs() < 1e-12,
                    "{i} {j}"
                );
            }
        }
        assert!(psd_factor(&DMatrix::from_element(2, 2, f64::NAN)).is_none());
        assert!(psd_factor(&DMatrix::from_diagonal_element(2, 2, -1.0)).is_none());
    }
}
