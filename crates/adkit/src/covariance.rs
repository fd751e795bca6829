//! Covariance analysis: the filter's own covariance and the true-error
//! covariance when the real world has more states than the filter (the
//! paper's sections 4-5, eqs. 14-26), with the paper's multi-rate timing.
//!
//! # Model
//!
//! The filter is the 6-state multiplicative EKF of the paper: error state
//! `x = [φ, Δb]`, body-frame attitude error and gyro-bias error (truth minus
//! estimate, conventions point 9), with the dynamics of eq. 14, discretised
//! exactly ([`discrete`]). Tracker samples arrive every tracker period; each
//! gives a body-frame residual `r = φ + C·β + ν` (β the tracker's constant
//! bias and ν its noise, both in tracker axes, C the mounting). The residuals
//! of each channel are summed over the update interval and the update uses
//! their average.
//!
//! The averaged residual is not a measurement of the state at the update
//! time: its samples saw the state earlier in the window, and the process
//! noise between a sample and the update time is in both. The analysis keeps
//! this exact by augmenting the state with the running residual sum `s`
//! over the window (a linear map precomputed per window pattern). The gain
//! is the filter's own optimal gain for the average, `K = P_xs P_ss⁻¹`
//! computed from the filter's model, so the filter's measurement noise for
//! the average is the per-sample noise over the number of valid samples.
//!
//! # True error
//!
//! The truth model adds states the filter does not estimate: each channel's
//! constant tracker bias β, and optionally the gyro scale-factor and
//! misalignment errors `u` (coupling `φ̇ = … − D(ω)u`). The joint covariance
//! of `[x, β, u]` is propagated with the *filter's* gain sequence; this is
//! the direct form of the paper's eqs. 21-26 (see `docs/covariance.md` for
//! the corrected equations and the test that checks one against the
//! other). When the truth has no extra states and the filter assumes the
//! truth's noises, the true-error covariance is the filter covariance
//! exactly.
//!
//! A gyro bias instability adds a first-order Gauss-Markov bias `b_gm`
//! (3 states, `ḃ_gm = −b_gm/τ + w`, stationary 1σ σ, coupling
//! `φ̇ = … − b_gm`), discretised exactly ([`discrete::gauss_markov_bias`]:
//! decay `e^(−dt/τ)`, noise `σ²(1 − e^(−2dt/τ))` on its own block) and
//! started stationary. The filter does not model it; the reported
//! true drift error is the total bias error `Δb + b_gm` (the rate error
//! the filter's estimate leaves). The filter's model may also assume other
//! ARW/RRW densities than the truth's ([`GyroModel::filter_arw`]); the
//! truth passes use the real ones, so a mismatch shows as true-error ≠
//! filter covariance, and the budget's ARW/RRW rows are the truth's noises
//! propagated through the mistuned filter's gains.
//!
//! # Error budget
//!
//! With the gains fixed, the final covariance is linear in each source's
//! covariance, so each source (initial errors, tracker noise, tracker bias,
//! angle and rate random walk, scale factor, misalignment) is propagated
//! alone; the terms sum to the total.

pub mod discrete;
pub mod estimate;
mod mean;
pub mod rate;
mod snapshot;
pub mod steady;
mod summary;
pub mod two_axis;
mod varying;

pub use estimate::{
    CarriedLayout, CarriedState, EstimateChoices, EstimatedState, StateChoice, StateUnit,
};
pub use mean::MeanError;
pub use rate::{BodyRate, RateHistory};
pub use snapshot::{CovarianceSnapshot, TruthLayout};
pub use summary::{summary, CovarianceSummary, SummaryMethod};

use std::collections::HashMap;

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::interval::{self, Interval};
use crate::sensors::{GyroModel, TrackerErrors, TrackerNoise};
use discrete::{process_noise, transition};

/// Errors of the covariance engine.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CovarianceError {
    /// A covariance lost symmetry or positive definiteness.
    #[error("{which} covariance lost positive definiteness at t = {t_s} s")]
    NotPositiveDefinite {
        /// "filter" or "true-error".
        which: &'static str,
        /// When.
        t_s: f64,
    },
    /// The setup is inconsistent.
    #[error("invalid covariance setup: {0}")]
    Setup(String),
}

/// What to do with an update window in which some samples are missing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PartialWindowPolicy {
    /// Skip the channel's update for a window that touches an outage (the default).
    Skip,
    /// Average the valid samples, with noise over their number.
    UseValidSamples,
}

/// One measurement channel: a tracker through its mounting, or the fused
/// attitude solution (identity mounting).
#[derive(Clone, PartialEq)]
pub struct Channel {
    /// Name (tracker name, or `fused`).
    pub name: String,
    /// Mounting: sensor axes to body axes.
    pub dcm_body_from_sensor: Matrix3<f64>,
    /// Noise and bias (1σ, sensor axes).
    pub noise: TrackerNoise,
    /// Times in which the channel has no samples, `[start, end)`.
    pub outages: Vec<Interval>,
    /// The head's truth-only misalignment and field-of-view error (zero:
    /// none).
    pub errors: TrackerErrors,
}

impl std::fmt::Debug for Channel {
    /// As derived, without `errors` when they are all zero, so the text of
    /// a setup without them (and the Monte Carlo fingerprint made from it)
    /// is as before they existed.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut d = f.debug_struct("Channel");
        d.field("name", &self.name)
            .field("dcm_body_from_sensor", &self.dcm_body_from_sensor)
            .field("noise", &self.noise)
            .field("outages", &self.outages);
        if self.errors != TrackerErrors::default() {
            d.field("errors", &self.errors);
        }
        d.finish()
    }
}

/// Sorted, merged outage intervals with a binary-search lookup.
struct OutageIndex(Vec<Interval>);

impl OutageIndex {
    fn new(outages: &[Interval]) -> Self {
        Self(interval::union(outages.to_vec()))
    }
    /// True when no outage contains `t_s` (outages are half-open, see
    /// [`crate::interval`]).
    fn valid_at(&self, t_s: f64) -> bool {
        let k = self.0.partition_point(|o| o.start_s <= t_s);
        k == 0 || !self.0[k - 1].contains(t_s)
    }
}

/// Everything one covariance case needs (SI, 1σ).
#[derive(Clone, PartialEq)]
pub struct CovarianceSetup {
    /// Gyro model.
    pub gyro: GyroModel,
    /// Measurement channels.
    pub channels: Vec<Channel>,
    /// Filter update interval, s.
    pub update_interval_s: f64,
    /// Windows that touch an outage.
    pub partial_windows: PartialWindowPolicy,
    /// Initial attitude uncertainty per axis, rad.
    pub initial_attitude_sigma_rad: f64,
    /// Run length, s.
    pub duration_s: f64,
    /// Body rate with respect to inertial space, body axes, rad/s: constant
    /// or a history ([`BodyRate`]).
    pub body_rate: BodyRate,
    /// Length of the final stretch over which peaks are taken (an orbit), s.
    pub peak_window_s: f64,
    /// Whether the truth model includes the trackers' constant biases.
    pub truth_has_tracker_bias: bool,
    /// Whether to compute the per-source error budget (one more pass per source).
    pub compute_budget: bool,
    /// At most about this many update epochs are kept in the result (usually
    /// [`MAX_STORED_EPOCHS`]); see [`epoch_stride`].
    pub max_stored_epochs: usize,
    /// Keep only the epochs of the peak window (the last `peak_window_s`,
    /// which the peaks and the final values read), so that runs of
    /// identical windows before it can be applied at once instead of
    /// stepped ([`run`]). `false` (every caller's default until it asks):
    /// the epochs of [`epoch_stride`].
    pub store_peak_window_only: bool,
    /// What the filter does with each calibration source (estimate,
    /// consider, ignore); the default ignores all, the 6-state filter
    /// ([`estimate`]).
    pub estimate: EstimateChoices,
    /// Compute the error budget (with `compute_budget`) in the split form
    /// beside the filter, as 6×6 shares of its covariance and the total
    /// pass's sensitivity to the constants, instead of one full truth pass
    /// per source, where the split holds (see [`run`]; elsewhere the
    /// passes). The same numbers to rounding
    /// (`val_split_budget_equals_the_truth_passes`); `false` (every
    /// caller's default until it asks) keeps the passes, so earlier
    /// results do not change in the last bit. Not part of the setup's
    /// text (the Monte Carlo fingerprint): it changes no result.
    pub split_budget: bool,
}

impl std::fmt::Debug for CovarianceSetup {
    /// As derived, with a constant rate printed as the field
    /// `body_rate_body` it was before rate histories, so the text (and the
    /// Monte Carlo fingerprint made from it) of a constant-rate setup is
    /// unchanged.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut d = f.debug_struct("CovarianceSetup");
        d.field("gyro", &self.gyro)
            .field("channels", &self.channels)
            .field("update_interval_s", &self.update_interval_s)
            .field("partial_windows", &self.partial_windows)
            .field(
                "initial_attitude_sigma_rad",
                &self.initial_attitude_sigma_rad,
            )
            .field("duration_s", &self.duration_s);
        match &self.body_rate {
            BodyRate::Constant(v) => d.field("body_rate_body", v),
            BodyRate::Piecewise(h) => d.field("body_rate", h),
        };
        d.field("peak_window_s", &self.peak_window_s)
            .field("truth_has_tracker_bias", &self.truth_has_tracker_bias)
            .field("compute_budget", &self.compute_budget)
            .field("max_stored_epochs", &self.max_stored_epochs);
        // (Only when set, so that the text of every other setup, and the
        // Monte Carlo fingerprint made from it, is as before.)
        if self.store_peak_window_only {
            d.field("store_peak_window_only", &true);
        }
        // (Printed only when some source is not ignored, so the text of a
        // 6-state setup is as before the choice existed.)
        if !self.estimate.all_ignored() {
            d.field("estimate", &self.estimate);
        }
        d.finish()
    }
}

/// An error source of the budget.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Source {
    /// Initial attitude error.
    InitialAttitude,
    /// Initial gyro-bias error.
    InitialBias,
    /// Tracker white noise (NEA).
    TrackerNoise,
    /// Tracker constant bias (unestimated).
    TrackerBias,
    /// Gyro angle random walk.
    AngleRandomWalk,
    /// Gyro rate random walk.
    RateRandomWalk,
    /// Gyro scale-factor error (truth only).
    ScaleFactor,
    /// Gyro misalignment (truth only).
    Misalignment,
    /// Tracker head misalignment relative to its nominal mounting (truth
    /// only, a constant per run).
    TrackerMisalignment,
    /// Tracker field-of-view error, a first-order Gauss-Markov process
    /// (truth only).
    TrackerFovError,
    /// Gyro bias instability: the first-order Gauss-Markov bias (truth only).
    BiasInstability,
    /// Earth horizon sensor white noise ([`two_axis`] runs only).
    EarthSensorNoise,
    /// Fine sun sensor white noise ([`two_axis`] runs only).
    SunSensorNoise,
    /// The Earth sensors' radiance error, a slowly varying Gauss-Markov
    /// error (truth only, [`two_axis`] runs only).
    EarthRadiance,
}

impl Source {
    /// All sources, in report order.
    pub const ALL: [Source; 11] = [
        Source::TrackerNoise,
        Source::TrackerBias,
        Source::AngleRandomWalk,
        Source::RateRandomWalk,
        Source::InitialAttitude,
        Source::InitialBias,
        Source::ScaleFactor,
        Source::Misalignment,
        Source::TrackerMisalignment,
        Source::TrackerFovError,
        Source::BiasInstability,
    ];

    /// Snake-case name used in files.
    pub fn as_str(self) -> &'static str {
        match self {
            Source::InitialAttitude => "initial_attitude",
            Source::InitialBias => "initial_bias",
            Source::TrackerNoise => "tracker_noise",
            Source::TrackerBias => "tracker_bias",
            Source::AngleRandomWalk => "angle_random_walk",
            Source::RateRandomWalk => "rate_random_walk",
            Source::ScaleFactor => "scale_factor",
            Source::Misalignment => "misalignment",
            Source::TrackerMisalignment => "tracker_misalignment",
            Source::TrackerFovError => "tracker_fov_error",
            Source::BiasInstability => "bias_instability",
            Source::EarthSensorNoise => "earth_sensor_noise",
            Source::SunSensorNoise => "sun_sensor_noise",
            Source::EarthRadiance => "earth_radiance",
        }
    }
}

/// Variances of the filter's six error states `x = [φ, Δb]` (conventions
/// point 9): attitude error per body axis, rad², and gyro-bias error,
/// (rad/s)².
///
/// Indexing (`v[i]`, `i < 6`) and [`StateVariance::to_array`] follow the
/// state-vector order of the covariance matrices: roll, pitch, yaw attitude,
/// then x, y, z bias.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StateVariance {
    /// Attitude-error variance per body axis (x, y, z), rad².
    pub attitude_rad2: [f64; 3],
    /// Gyro-bias-error variance per body axis, (rad/s)².
    pub bias_rad2_per_s2: [f64; 3],
}

/// 1σ of the filter's six error states: attitude error per body axis, rad,
/// and gyro-bias error, rad/s. Indexed like [`StateVariance`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StateSigma {
    /// Attitude-error 1σ per body axis (x, y, z), rad.
    pub attitude_rad: [f64; 3],
    /// Gyro-bias-error 1σ per body axis, rad/s.
    pub bias_rad_per_s: [f64; 3],
}

/// Splits a state vector `[φ, Δb]` into its two 3-vectors.
fn split6(v: [f64; 6]) -> ([f64; 3], [f64; 3]) {
    ([v[0], v[1], v[2]], [v[3], v[4], v[5]])
}

impl StateVariance {
    /// From the six variances in state-vector order.
    pub fn from_array(v: [f64; 6]) -> Self {
        let (attitude_rad2, bias_rad2_per_s2) = split6(v);
        Self {
            attitude_rad2,
            bias_rad2_per_s2,
        }
    }
    /// The six variances in state-vector order.
    pub fn to_array(&self) -> [f64; 6] {
        let (a, b) = (self.attitude_rad2, self.bias_rad2_per_s2);
        [a[0], a[1], a[2], b[0], b[1], b[2]]
    }
    /// The six variances in state-vector order.
    pub fn iter(&self) -> impl Iterator<Item = &f64> {
        self.attitude_rad2.iter().chain(&self.bias_rad2_per_s2)
    }
    /// The 1σ values (square roots; a negative variance gives NaN).
    pub fn sigma(&self) -> StateSigma {
        StateSigma::from_array(self.to_array().map(f64::sqrt))
    }
}

impl StateSigma {
    /// From the six 1σ values in state-vector order.
    pub fn from_array(v: [f64; 6]) -> Self {
        let (attitude_rad, bias_rad_per_s) = split6(v);
        Self {
            attitude_rad,
            bias_rad_per_s,
        }
    }
    /// The six 1σ values in state-vector order.
    pub fn to_array(&self) -> [f64; 6] {
        let (a, b) = (self.attitude_rad, self.bias_rad_per_s);
        [a[0], a[1], a[2], b[0], b[1], b[2]]
    }
    /// The six 1σ values in state-vector order.
    pub fn iter(&self) -> impl Iterator<Item = &f64> {
        self.attitude_rad.iter().chain(&self.bias_rad_per_s)
    }
}

impl std::ops::Index<usize> for StateVariance {
    type Output = f64;
    /// State `i` in state-vector order (0-2 attitude, 3-5 bias).
    fn index(&self, i: usize) -> &f64 {
        match i {
            0..3 => &self.attitude_rad2[i],
            _ => &self.bias_rad2_per_s2[i - 3],
        }
    }
}

impl std::ops::Index<usize> for StateSigma {
    type Output = f64;
    /// State `i` in state-vector order (0-2 attitude, 3-5 bias).
    fn index(&self, i: usize) -> &f64 {
        match i {
            0..3 => &self.attitude_rad[i],
            _ => &self.bias_rad_per_s[i - 3],
        }
    }
}

impl<'a> IntoIterator for &'a StateVariance {
    type Item = &'a f64;
    type IntoIter = std::iter::Chain<std::slice::Iter<'a, f64>, std::slice::Iter<'a, f64>>;
    fn into_iter(self) -> Self::IntoIter {
        self.attitude_rad2.iter().chain(&self.bias_rad2_per_s2)
    }
}

/// Variances of the six error states at one update epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpochVariances {
    /// Update epoch, s.
    pub t_s: f64,
    /// True whether any channel updated at this epoch.
    pub updated: bool,
    /// Filter covariance diagonal before the update.
    pub filter_prior: StateVariance,
    /// Filter covariance diagonal after the update.
    pub filter_post: StateVariance,
    /// True-error covariance diagonal before the update.
    pub true_prior: StateVariance,
    /// True-error covariance diagonal after the update.
    pub true_post: StateVariance,
}

/// Picks one of an epoch's four variance sets.
pub type VariancePick = fn(&EpochVariances) -> StateVariance;

impl EpochVariances {
    /// The four variance sets with the labels output files use, in their
    /// column order.
    pub const SETS: [(&'static str, VariancePick); 4] = [
        ("true_prior", |x| x.true_prior),
        ("true_post", |x| x.true_post),
        ("filter_prior", |x| x.filter_prior),
        ("filter_post", |x| x.filter_post),
    ];
}

/// The result of one covariance case.
#[derive(Debug, Clone, PartialEq)]
pub struct CovarianceResult {
    /// Per update epoch.
    pub epochs: Vec<EpochVariances>,
    /// Final a-posteriori true-error variances per source (those present).
    pub budget: Vec<(Source, StateVariance)>,
    /// Final filter covariance (6×6).
    pub final_filter_covariance: DMatrix<f64>,
    /// Final true-error joint covariance of `[φ, Δb, truth-only states]`.
    pub final_true_covariance: DMatrix<f64>,
    /// Start of the peak window, s.
    pub peak_window_start_s: f64,
    /// The error's mean under the trackers' harmonics, when some head has
    /// them (every other source is zero-mean).
    pub mean_error: Option<MeanError>,
    /// The state at the epoch [`run_with_snapshot`] was asked for (none
    /// from [`run`]).
    pub snapshot: Option<CovarianceSnapshot>,
    /// How many windows were applied at once rather than stepped (only
    /// with [`CovarianceSetup::store_peak_window_only`]; see [`run`]).
    pub windows_jumped: usize,
    /// The filter's estimated and considered calibration states beyond the
    /// six, with their final sigmas (empty when every source is ignored).
    pub estimated: Vec<EstimatedState>,
}

impl CovarianceResult {
    /// Final a-posteriori true-error 1σ per state.
    pub fn final_true_sigma(&self) -> StateSigma {
        self.epochs
            .last()
            .map_or(StateSigma::default(), |e| e.true_post.sigma())
    }
    /// Final a-posteriori filter 1σ per state.
    pub fn final_filter_sigma(&self) -> StateSigma {
        self.epochs
            .last()
            .map_or(StateSigma::default(), |e| e.filter_post.sigma())
    }
    /// The largest a-priori true-error 1σ per state over the peak window.
    pub fn peak_true_prior_sigma(&self) -> StateSigma {
        let mut m = [0.0f64; 6];
        for e in self
            .epochs
            .iter()
            .filter(|e| e.t_s > self.peak_window_start_s)
        {
            for (i, v) in e.true_prior.iter().enumerate() {
                m[i] = m[i].max(v.sqrt());
            }
        }
        StateSigma::from_array(m)
    }
    /// The largest a-priori filter 1σ per state over the peak window.
    pub fn peak_filter_prior_sigma(&self) -> StateSigma {
        let mut m = [0.0f64; 6];
        for e in self
            .epochs
            .iter()
            .filter(|e| e.t_s > self.peak_window_start_s)
        {
            for (i, v) in e.filter_prior.iter().enumerate() {
                m[i] = m[i].max(v.sqrt());
            }
        }
        StateSigma::from_array(m)
    }
}

/// A linear error model: the filter's (6 states) or the truth's.
struct LinearModel {
    nx: usize,
    rate: BodyRate,
    /// Column offset of each channel's bias block, when modelled.
    bias_cols: Vec<Option<usize>>,
    /// Column offset of the gyro scale/misalignment block (9 states).
    gyro_cols: Option<usize>,
    arw: f64,
    rrw: f64,
    /// Each channel's field-of-view Gauss-Markov block (3 states, tracker
    /// axes), when modelled: its column offset and the error.
    fov_cols: Vec<Option<(usize, crate::sensors::FovError)>>,
    /// Column offset of the gyro's Gauss-Markov bias block (3 states, truth
    /// only), with its stationary 1σ and correlation time.
    gyro_gm_cols: Option<usize>,
    gm_sigma_tau: (f64, f64),
    /// Whether the window maps keep each noise source's input apart
    /// ([`WindowMap::q`], for the error budget). Without (a run without
    /// the budget) the varying-rate builder propagates only the total, in
    /// `q[0]`.
    noise_shares: bool,
}

impl LinearModel {
    /// `D(ω)`: how the scale-factor and misalignment states `u = [sx, sy,
    /// sz, mxy, mxz, myx, myz, mzx, mzy]` enter the rate error, `(S+M)ω = D u`.
    fn coupling(w: &Vector3<f64>) -> DMatrix<f64> {
        let d = discrete::gyro_coupling(w);
        DMatrix::from_fn(3, 9, |i, j| d[(i, j)])
    }

    /// The transition over `dt` at the constant rate `omega`.
    fn phi(&self, omega: &Vector3<f64>, dt: f64) -> DMatrix<f64> {
        let p6 = transition(omega, dt);
        let mut p = DMatrix::identity(self.nx, self.nx);
        p.view_mut((0, 0), (6, 6)).copy_from(&p6);
        if let Some(g) = self.gyro_cols {
            // φ̇ = … − Δb − D u: u enters exactly like the bias, through Φ12·D.
            let phi12 = p6.fixed_view::<3, 3>(0, 3).into_owned();
            let block = DMatrix::from_fn(3, 3, |i, j| phi12[(i, j)]) * Self::coupling(omega);
            p.view_mut((0, g), (3, 9)).copy_from(&block);
        }
        for (f, e) in self.fov_cols.iter().flatten() {
            // f ← e^{−dt/τ} f (exact).
            let a = e.decay(dt);
            (0..3).for_each(|i| p[(f + i, f + i)] = a);
        }
        if let Some(g) = self.gyro_gm_cols {
            // φ̇ = … − b_gm, ḃ_gm = −b_gm/τ + w (exact).
            let (sigma, tau) = self.gm_sigma_tau;
            let (phib, decay, _) = discrete::gauss_markov_bias(omega, dt, sigma, tau);
            p.view_mut((0, g), (3, 3))
                .copy_from(&DMatrix::from_fn(3, 3, |i, j| phib[(i, j)]));
            (0..3).for_each(|i| p[(g + i, g + i)] = decay);
        }
        p
    }

    /// True when some channel has a field-of-view Gauss-Markov block.
    fn has_fov(&self) -> bool {
        self.fov_cols.iter().any(Option::is_some)
    }

    /// The field-of-view blocks' discrete process noise over `dt`,
    /// `σ²(1 − e^{−2dt/τ})` per axis (nx × nx).
    fn q_fov(&self, dt: f64) -> DMatrix<f64> {
        let mut q = DMatrix::zeros(self.nx, self.nx);
        for (f, e) in self.fov_cols.iter().flatten() {
            let qf = e.step_covariance_tracker(dt);
            (0..3).for_each(|i| q[(f + i, f + i)] = qf[(i, i)]);
        }
        q
    }

    /// The Gauss-Markov bias's process noise over `dt` (nx × nx, on the
    /// attitude and Gauss-Markov blocks), when the model has that bias.
    fn qd_gm(&self, omega: &Vector3<f64>, dt: f64) -> Option<DMatrix<f64>> {
        let g = self.gyro_gm_cols?;
        let (sigma, tau) = self.gm_sigma_tau;
        let (_, _, q6) = discrete::gauss_markov_bias(omega, dt, sigma, tau);
        let idx = |i: usize| if i < 3 { i } else { g + i - 3 };
        let mut q = DMatrix::zeros(self.nx, self.nx);
        for i in 0..6 {
            for j in 0..6 {
                q[(idx(i), idx(j))] = q6[(i, j)];
            }
        }
        Some(q)
    }

    fn qd(&self, omega: &Vector3<f64>, dt: f64, arw: f64, rrw: f64) -> DMatrix<f64> {
        let q6 = process_noise(omega, dt, arw, rrw);
        let mut q = DMatrix::zeros(self.nx, self.nx);
        q.view_mut((0, 0), (6, 6)).copy_from(&q6);
        q
    }

    /// Residual row block of channel `c`: `r = φ + C β_c + ν`.
    fn m_row(&self, c: usize, ch: &Channel) -> DMatrix<f64> {
        let mut m = DMatrix::zeros(3, self.nx);
        m.view_mut((0, 0), (3, 3)).fill_with_identity();
        if let Some(b) = self.bias_cols[c] {
            m.view_mut((0, b), (3, 3))
                .copy_from(&ch.dcm_body_from_sensor);
        }
        if let Some(Some((f, _))) = self.fov_cols.get(c) {
            m.view_mut((0, *f), (3, 3))
                .copy_from(&ch.dcm_body_from_sensor);
        }
        m
    }
}

/// The index a truth pass uses for [`WindowMap::q_fov`] (after
/// [`NOISE_SOURCES`]): the field-of-view source is both an initial
/// (stationary) covariance and a process noise.
const FOV_NOISE: usize = 4;

/// Noise inputs of a window map, split by source so the budget can use them
/// (the last, the Gauss-Markov bias, is the map's `q_gm`).
const NOISE_SOURCES: [Source; 4] = [
    Source::AngleRandomWalk,
    Source::RateRandomWalk,
    Source::TrackerNoise,
    Source::BiasInstability,
];

/// The linear map of one update window for the augmented state `[x, s]`:
/// `Y = B Z Bᵀ + Σ Q_src`, with `s` the residual sums of the active channels.
struct WindowMap {
    /// Active channels (with samples this window) and their sample counts.
    active: Vec<(usize, usize)>,
    b: DMatrix<f64>,
    bt: DMatrix<f64>,
    /// The inputs of [`NOISE_SOURCES`]' first three; from the varying-rate
    /// builder for a model without [`LinearModel::noise_shares`], the total
    /// in `q[0]` and zeros.
    q: [DMatrix<f64>; 3],
    /// The field-of-view Gauss-Markov noise ([`Source::TrackerFovError`]),
    /// when the model has it (only the dense builder below makes it).
    q_fov: Option<DMatrix<f64>>,
    /// The Gauss-Markov bias's share (the fourth noise source), when the
    /// model has that bias (built by the dense builder only).
    q_gm: Option<DMatrix<f64>>,
    q_total: DMatrix<f64>,
}

impl WindowMap {
    /// Noise source `k` of [`NOISE_SOURCES`] (none: zero).
    fn noise(&self, k: usize) -> Option<&DMatrix<f64>> {
        match k {
            FOV_NOISE => self.q_fov.as_ref(),
            3 => self.q_gm.as_ref(),
            _ => Some(&self.q[k]),
        }
    }
}

/// The active channels of a window (those with samples in it) with their
/// sample counts, and its event times in order: every sample time, the
/// edges of the body-rate pieces (so that each sub-step has one rate) and
/// the window end. The one setup of every window-map builder.
fn window_events(
    model: &LinearModel,
    samples: &[Vec<f64>],
    t_start: f64,
    window: f64,
) -> (Vec<(usize, usize)>, Vec<f64>) {
    let active = samples
        .iter()
        .enumerate()
        .filter(|(_, s)| !s.is_empty())
        .map(|(c, s)| (c, s.len()))
        .collect();
    let events = event_times(model, samples.iter().flatten().copied(), t_start, window);
    (active, events)
}

/// A window's event times in order: the given sample times, the edges of
/// the body-rate pieces and the window end, equal times merged.
fn event_times(
    model: &LinearModel,
    sample_times: impl Iterator<Item = f64>,
    t_start: f64,
    window: f64,
) -> Vec<f64> {
    let mut events: Vec<f64> = sample_times.collect();
    model
        .rate
        .edges_within(t_start, t_start + window, &mut events);
    events.push(t_start + window);
    events.sort_by(f64::total_cmp);
    events.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    events
}

fn build_window(
    model: &LinearModel,
    channels: &[Channel],
    samples: &[Vec<f64>],
    t_start: f64,
    window: f64,
) -> WindowMap {
    // (The structured builder assumes the truth-only states constant; a
    // field-of-view Gauss-Markov block decays, so it takes this one, which
    // is exact for a rate history too. A Gauss-Markov bias is built here,
    // varying rate or not.)
    if model.rate.constant().is_none() && !model.has_fov() && model.gyro_gm_cols.is_none() {
        return varying::build_window(model, channels, samples, t_start, window);
    }
    let (active, events) = window_events(model, samples, t_start, window);
    let nx = model.nx;
    let m = 3 * active.len();
    let n = nx + m;
    let mut a = DMatrix::<f64>::identity(n, n);
    let mut q: [DMatrix<f64>; 3] = [
        DMatrix::zeros(n, n),
        DMatrix::zeros(n, n),
        DMatrix::zeros(n, n),
    ];
    let mut q_fov = model.has_fov().then(|| DMatrix::<f64>::zeros(n, n));
    let mut q_gm = model.gyro_gm_cols.map(|_| DMatrix::<f64>::zeros(n, n));
    let mut t = t_start;
    let rows: Vec<DMatrix<f64>> = active
        .iter()
        .map(|&(c, _)| model.m_row(c, &channels[c]))
        .collect();
    for &te in &events {
        let dt = te - t;
        if dt > 1e-12 {
            let omega = model.rate.over(t, te);
            let mut pa = DMatrix::identity(n, n);
            pa.view_mut((0, 0), (nx, nx))
                .copy_from(&model.phi(&omega, dt));
            a = &pa * &a;
            let qa = model.qd(&omega, dt, model.arw, 0.0);
            let qr = model.qd(&omega, dt, 0.0, model.rrw);
            for (k, qsrc) in [qa, qr].into_iter().enumerate() {
                let mut full = &pa * &q[k] * pa.transpose();
                full.view_mut((0, 0), (nx, nx)).add_assign(&qsrc);
                q[k] = full;
            }
            q[2] = &pa * &q[2] * pa.transpose();
            if let Some(qf) = q_fov.as_mut() {
                let mut full = &pa * &*qf * pa.transpose();
                full.view_mut((0, 0), (nx, nx)).add_assign(&model.q_fov(dt));
                *qf = full;
            }
            if let (Some(qg), Some(qsrc)) = (q_gm.as_mut(), model.qd_gm(&omega, dt)) {
                let mut full = &pa * &*qg * pa.transpose();
                full.view_mut((0, 0), (nx, nx)).add_assign(&qsrc);
                *qg = full;
            }
            t = te;
        }
        // Accumulate residuals of channels sampled now.
        for (ai, &(c, _)) in active.iter().enumerate() {
            if samples[c].iter().any(|&ts| (ts - te).abs() < 1e-9) {
                let mut sa = DMatrix::identity(n, n);
                sa.view_mut((nx + 3 * ai, 0), (3, nx)).copy_from(&rows[ai]);
                a = &sa * &a;
                for qk in q.iter_mut().chain(q_fov.as_mut()).chain(q_gm.as_mut()) {
                    *qk = &sa * &*qk * sa.transpose();
                }
                let ch = &channels[c];
                let r = ch.dcm_body_from_sensor
                    * ch.noise.noise_covariance_tracker()
                    * ch.dcm_body_from_sensor.transpose();
                q[2].view_mut((nx + 3 * ai, nx + 3 * ai), (3, 3))
                    .add_assign(&DMatrix::from_fn(3, 3, |i, j| r[(i, j)]));
            }
        }
    }
    let b = a.columns(0, nx).into_owned();
    let bt = b.transpose();
    let mut q_total = &q[0] + &q[1] + &q[2];
    if let Some(qf) = &q_fov {
        q_total += qf;
    }
    if let Some(qg) = &q_gm {
        q_total += qg;
    }
    WindowMap {
        active,
        b,
        bt,
        q,
        q_fov,
        q_gm,
        q_total,
    }
}

trait AddAssignView {
    fn add_assign(&mut self, other: &DMatrix<f64>);
}
impl AddAssignView for nalgebra::DMatrixViewMut<'_, f64> {
    fn add_assign(&mut self, other: &DMatrix<f64>) {
        for j in 0..self.ncols() {
            for i in 0..self.nrows() {
                self[(i, j)] += other[(i, j)];
            }
        }
    }
}

fn symmetrize(m: &mut DMatrix<f64>) {
    let n = m.nrows();
    for i in 0..n {
        for j in (i + 1)..n {
            let v = 0.5 * (m[(i, j)] + m[(j, i)]);
            m[(i, j)] = v;
            m[(j, i)] = v;
        }
    }
}

fn diag6(m: &DMatrix<f64>) -> StateVariance {
    StateVariance::from_array(std::array::from_fn(|i| m[(i, i)]))
}

/// The truth's reported variances: [`diag6`], with the drift error the
/// total bias error `Δb + b_gm` when the truth has a Gauss-Markov bias
/// block at `gm` (the rate error left after the filter's bias estimate).
fn truth_diag6(m: &DMatrix<f64>, gm: Option<usize>) -> StateVariance {
    let mut v = diag6(m);
    if let Some(g) = gm {
        for i in 0..3 {
            v.bias_rad2_per_s2[i] += m[(g + i, g + i)] + 2.0 * m[(3 + i, g + i)];
        }
    }
    v
}

/// The usual bound on the update epochs kept per case (about 200 MB).
pub const MAX_STORED_EPOCHS: usize = 1_000_000;

/// The stride at which epochs before the final peak window are kept, for a
/// run of `n_windows` windows whose last `n_peak` windows are all kept and
/// at most `max_stored` epochs are wanted. A run longer than that keeps
/// every stride-th epoch before the peak window and every epoch inside it,
/// so memory stays bounded while the peaks and the final values stay exact
/// (the decimated epochs are exact values too, only fewer of them).
pub fn epoch_stride(n_windows: usize, n_peak: usize, max_stored: usize) -> usize {
    let before = n_windows.saturating_sub(n_peak);
    let room = max_stored.saturating_sub(n_peak).max(1);
    before.div_ceil(room).max(1)
}

/// Runs of identical windows shorter than this are stepped even where
/// they could be jumped.
const MIN_JUMP: usize = 8;

/// Runs one covariance case: the filter's covariance and gains window by
/// window, with the truth passes (the total and each budget source) stepped
/// in lockstep, so no gain is stored.
///
/// With [`CovarianceSetup::store_peak_window_only`] each run of at least
/// [`MIN_JUMP`] identical windows before the peak window (the same window
/// map: the same sample pattern and, along a rate history, the same merged
/// rate) is applied at once by its exact `N`-window formulas in the split
/// form `e = e₀ + G c` ([`summary`]'s module docs; `O(log N)` products
/// instead of `N` windows). That split needs the truth's noises and
/// initial errors to be the filter's and its extra states to be
/// constants, so these cases are stepped throughout: the error budget, a
/// filter tuned to other noises than the truth's, a gyro bias instability,
/// a tracker field-of-view error or harmonics (the mean error's pass),
/// more than four channels. Blind windows are always stepped.
///
/// With [`CovarianceSetup::split_budget`] the budget's sources are not
/// stepped as truth passes of their own but as shares beside the filter
/// (`summary::SplitBudget`), where the same split holds (no filter tuned
/// to other noises, Gauss-Markov bias, field-of-view error or harmonics);
/// every epoch, the total pass and the snapshot are as without it.
pub fn run(setup: &CovarianceSetup) -> Result<CovarianceResult, CovarianceError> {
    run_with_snapshot(setup, None)
}

/// [`run`], also keeping the analysis's state ([`CovarianceSnapshot`]) at
/// the update epoch `snapshot_at_s` (after its update; none when no epoch
/// is within 10⁻⁶ s of it).
pub fn run_with_snapshot(
    setup: &CovarianceSetup,
    snapshot_at_s: Option<f64>,
) -> Result<CovarianceResult, CovarianceError> {
    run_from(setup, snapshot_at_s, None)
}

/// The first window whose epoch (its end, `w·T + T`, as [`run`] computes
/// it) is at or after `t_s`, for update interval `t_up`; `n_windows` when
/// none of the run's is.
fn first_window_ending_at_or_after(t_up: f64, n_windows: usize, t_s: f64) -> usize {
    let end = |w: usize| w as f64 * t_up + t_up;
    let mut w = ((t_s / t_up).floor() - 1.0).clamp(0.0, n_windows as f64) as usize;
    while w > 0 && end(w - 1) >= t_s {
        w -= 1;
    }
    while w < n_windows && end(w) < t_s {
        w += 1;
    }
    w
}

/// [`run`] over the end of the run only: the windows from the first whose
/// epoch is at or after `from_s` (or the first of the peak window, when
/// that is earlier) are stepped exactly as [`run`] steps them, from the
/// state the steady-state and periodic solvers give at their start
/// (`summary::split_state_at`: the full window's steady state, carried
/// exactly through the transient schedule's last stretch before it, as
/// far back as the closed loop remembers). The result has the epochs of
/// those windows only (those [`run`] would keep there, see
/// [`epoch_stride`]); its final values, peaks (taken over the peak window,
/// which is always inside), final covariances and error budget are the
/// whole run's. The tail steps the filter and the total truth pass; the
/// error budget (with `compute_budget`) is the fast summary's
/// ([`summary`], `Steady`), whose initial errors' shares are zero when its
/// stretch starts from the steady state (they have decayed far below
/// 10⁻¹⁰⁰ of the total by then).
///
/// `None` where the solvers do not apply (the conditions of
/// [`SummaryMethod::Steady`]: a varying body rate, a gyro bias instability,
/// a filter tuned to other noises, a tracker field-of-view error or
/// harmonics, carried calibration states, more than four channels, no
/// stabilising steady state): the caller runs the whole transient. A
/// `from_s` at or before the first epoch is [`run`] itself.
pub fn run_tail(
    setup: &CovarianceSetup,
    from_s: f64,
) -> Result<Option<CovarianceResult>, CovarianceError> {
    let t_up = setup.update_interval_s;
    if t_up.is_nan() || t_up <= 0.0 || setup.duration_s < t_up || from_s.is_nan() {
        // (The run's own error.)
        return run(setup).map(Some);
    }
    let n_windows = (setup.duration_s / t_up + 1e-9).floor() as usize;
    let peak_window_start_s = (n_windows as f64 * t_up - setup.peak_window_s).max(0.0);
    // The peak window's first epoch is the first after its start.
    let mut peak_first = first_window_ending_at_or_after(t_up, n_windows, peak_window_start_s);
    while peak_first < n_windows && peak_first as f64 * t_up + t_up <= peak_window_start_s {
        peak_first += 1;
    }
    let first = first_window_ending_at_or_after(t_up, n_windows, from_s).min(peak_first);
    if first == 0 {
        return run(setup).map(Some);
    }
    if !setup.estimate.all_ignored() {
        return Ok(None);
    }
    // The tail steps the filter and the total truth pass; the budget is
    // the fast summary's.
    let mut tail = setup.clone();
    tail.compute_budget = false;
    let Some(start) = summary::split_state_at(&tail, first)? else {
        return Ok(None);
    };
    let budget = if setup.compute_budget {
        match summary::fast_summary(setup)? {
            Some(s) => s.budget,
            None => return Ok(None),
        }
    } else {
        Vec::new()
    };
    let p = DMatrix::from_fn(6, 6, |i, j| start.p[(i, j)]);
    let z = start.true_covariance();
    let mut result = run_from(&tail, None, Some((first, p, z)))?;
    result.budget = budget;
    Ok(Some(result))
}

/// [`run_with_snapshot`], or with `start = (w, P, Z)` the windows from `w`
/// on, from the filter covariance `P` and the total truth pass's `Z` at
/// its start, without the budget ([`run_tail`]).
fn run_from(
    setup: &CovarianceSetup,
    snapshot_at_s: Option<f64>,
    start: Option<(usize, DMatrix<f64>, DMatrix<f64>)>,
) -> Result<CovarianceResult, CovarianceError> {
    let t_up = setup.update_interval_s;
    if t_up.is_nan() || t_up <= 0.0 || setup.duration_s < t_up {
        return Err(CovarianceError::Setup(format!(
            "run of {} s is shorter than one update interval ({} s)",
            setup.duration_s, t_up
        )));
    }
    if !setup.estimate.all_ignored() {
        // Extra filter states: the general (dense) path.
        return estimate::run(setup, snapshot_at_s);
    }
    let n_windows = (setup.duration_s / t_up + 1e-9).floor() as usize;
    let (filter, truth) = models(setup);
    let mut p = filter_initial_covariance(setup);
    let (mut passes, budget_sources) = truth_passes(setup, &truth);
    let mut sched = Schedule::new(setup);
    let mut mean = mean::MeanPass::new(setup, truth.nx, truth.nx + 3 * setup.channels.len());
    let peak_window_start_s = (n_windows as f64 * t_up - setup.peak_window_s).max(0.0);
    let n_peak = (setup.peak_window_s / t_up).ceil() as usize + 1;
    let peak_only = setup.store_peak_window_only;
    let stride = epoch_stride(n_windows, n_peak, setup.max_stored_epochs);
    // (A tail's epochs are its windows'.)
    let tail_windows = n_windows - start.as_ref().map_or(0, |s| s.0.min(n_windows));
    let mut epochs = Vec::with_capacity(if peak_only {
        n_windows.min(n_peak)
    } else {
        tail_windows.min(setup.max_stored_epochs + n_peak)
    });
    // The windows from here on are stored whatever the stride.
    let first_kept_alone = n_windows.saturating_sub(n_peak);
    // The budget in the split form, where it holds: only the total pass
    // is stepped.
    let mut split_budget = (setup.split_budget
        && passes.len() > 1
        && mean.is_none()
        && !setup.gyro.has_gauss_markov_bias()
        && !setup.gyro.filter_mismatched()
        && !truth.has_fov()
        && (truth.nx - 6) % 3 == 0)
        .then(|| {
            passes.truncate(1);
            summary::SplitBudget::new(setup)
        });
    let mut w = 0;
    if let Some((first, p0, z0)) = start {
        // The tail: the filter and the total pass only, from their state.
        if passes.len() != 1 || mean.is_some() || z0.nrows() != truth.nx {
            return Err(CovarianceError::Setup(
                "a run's tail is stepped without the budget or harmonics".into(),
            ));
        }
        passes[0].z = z0;
        p = p0;
        w = first;
    }
    let can_jump = w == 0
        && peak_only
        && split_budget.is_none()
        && passes.len() == 1
        && mean.is_none()
        && !setup.gyro.has_gauss_markov_bias()
        && !setup.gyro.filter_mismatched()
        && !truth.has_fov()
        && snapshot_at_s.is_none();
    // The jump tables met so far (per map of the schedule's generation),
    // `None` where they do not apply.
    let mut jumps: HashMap<usize, Option<summary::SplitJump>> = HashMap::new();
    let mut jumps_generation = sched.generation;
    // Windows before this one are stepped without looking ahead.
    let mut step_until = 0;
    let mut windows_jumped = 0;
    let mut snapshot = None;
    while w < n_windows {
        let t0 = w as f64 * t_up;
        let idx = sched.window(&filter, &truth, setup, t0);
        if can_jump && w >= step_until && w < first_kept_alone && !sched.maps[idx].active.is_empty()
        {
            if sched.generation != jumps_generation {
                jumps.clear();
                jumps_generation = sched.generation;
            }
            // The run of windows with this map, up to the first stored one.
            let key = sched.key.clone();
            let mut n = 1;
            while w + n < first_kept_alone {
                sched.window_key(&filter, setup, (w + n) as f64 * t_up);
                if sched.key != key {
                    break;
                }
                n += 1;
            }
            if n >= MIN_JUMP {
                let jump = jumps.entry(idx).or_insert_with(|| {
                    summary::SplitJump::new(&sched.maps[idx], &sched.truth_maps[idx], truth.nx)
                });
                if let Some(j) = jump {
                    if j.apply(&mut p, &mut passes[0].z, n) {
                        windows_jumped += n;
                        w += n;
                        continue;
                    }
                }
            }
            step_until = w + n;
            // (The look-ahead left the schedule's samples at another
            // window: this one's again.)
            sched.window_key(&filter, setup, t0);
        }
        let (prior, gain) = filter_step(&sched.maps[idx], &mut p, t0 + t_up)?;
        let (true_prior, true_post) = truth_step(
            &mut passes,
            &sched.truth_maps[idx],
            gain.as_ref(),
            t0 + t_up,
        )?;
        if let Some(sb) = split_budget.as_mut() {
            sb.step(
                sched.generation,
                idx,
                &sched.maps[idx],
                &sched.truth_maps[idx],
                truth.nx,
                gain.as_ref(),
            );
        }
        if snapshot_at_s.is_some_and(|ts| (t0 + t_up - ts).abs() < 1e-6) {
            snapshot = Some(CovarianceSnapshot::take(
                t0 + t_up,
                w,
                &p,
                &passes[0].z,
                &truth,
            ));
        }
        let keep = (!peak_only && w % stride == 0) || w >= first_kept_alone;
        if let Some(mp) = mean.as_mut() {
            let in_peak = t0 + t_up > peak_window_start_s;
            let map = &sched.truth_maps[idx];
            mp.step(map, setup, &sched.samples, gain.as_ref(), in_peak, keep);
        }
        if keep {
            epochs.push(EpochVariances {
                t_s: t0 + t_up,
                updated: gain.is_some(),
                filter_prior: prior,
                filter_post: diag6(&p),
                true_prior,
                true_post,
            });
        }
        w += 1;
    }

    let mut passes = passes.into_iter();
    let final_true = passes.next().map(|t| t.z).unwrap_or_default();
    let budget = match &split_budget {
        Some(sb) => sb.finish(&budget_sources, setup, &truth, &final_true),
        None => budget_sources
            .into_iter()
            .zip(passes)
            .map(|(src, t)| (src, truth_diag6(&t.z, t.gm_cols)))
            .collect(),
    };
    Ok(CovarianceResult {
        epochs,
        budget,
        final_filter_covariance: p,
        final_true_covariance: final_true,
        peak_window_start_s,
        mean_error: mean.map(mean::MeanPass::finish),
        snapshot,
        windows_jumped,
        estimated: Vec::new(),
    })
}

/// The filter's error model (6 states) and the truth's (those six, each
/// channel's tracker bias when the truth has it, and the gyro
/// scale/misalignment block when the gyro has truth-only errors).
fn models(setup: &CovarianceSetup) -> (LinearModel, LinearModel) {
    let nch = setup.channels.len();
    let g = &setup.gyro;
    // The filter's model uses its assumed noises; the truth the real ones.
    let rate = setup.body_rate.for_maps();
    let filter = LinearModel {
        nx: 6,
        rate: rate.clone(),
        bias_cols: vec![None; nch],
        gyro_cols: None,
        arw: g.filter_arw(),
        rrw: g.filter_rrw(),
        fov_cols: vec![None; nch],
        gyro_gm_cols: None,
        gm_sigma_tau: (0.0, 0.0),
        noise_shares: setup.compute_budget,
    };
    let mut truth = truth_model(setup, rate, 6, &vec![None; nch], None);
    truth.noise_shares = setup.compute_budget;
    (filter, truth)
}

/// The truth's error model: the first `nx` states are the filter's (`nx`
/// = 6, or more with carried calibration states, whose columns
/// `filter_bias` and `filter_gyro` give), then the truth-only ones in a
/// fixed order: each channel's tracker bias block when the truth has it,
/// the gyro scale/misalignment block when the gyro has truth-only errors,
/// the Gauss-Markov bias, each channel's field-of-view block.
fn truth_model(
    setup: &CovarianceSetup,
    rate: BodyRate,
    nx: usize,
    filter_bias: &[Option<usize>],
    filter_gyro: Option<usize>,
) -> LinearModel {
    let g = &setup.gyro;
    let mut nx_t = nx;
    let bias_cols: Vec<Option<usize>> = setup
        .channels
        .iter()
        .zip(filter_bias)
        .map(|(ch, f)| {
            // A head's misalignment enters as its bias does (to first
            // order), so it shares the block: the budget separates the two
            // by their initial covariances.
            f.or_else(|| {
                (setup.truth_has_tracker_bias || ch.errors.has_misalignment()).then(|| {
                    nx_t += 3;
                    nx_t - 3
                })
            })
        })
        .collect();
    let gyro_cols = filter_gyro.or_else(|| {
        g.has_truth_only_errors().then(|| {
            nx_t += 9;
            nx_t - 9
        })
    });
    let gyro_gm_cols = g.has_gauss_markov_bias().then(|| {
        nx_t += 3;
        nx_t - 3
    });
    // Field-of-view Gauss-Markov blocks, after every other truth state.
    let fov_cols = setup
        .channels
        .iter()
        .map(|ch| {
            ch.errors.fov_present().map(|e| {
                nx_t += 3;
                (nx_t - 3, *e)
            })
        })
        .collect();
    LinearModel {
        nx: nx_t,
        rate,
        bias_cols,
        gyro_cols,
        arw: g.arw_rad_per_sqrt_s,
        rrw: g.rrw_rad_per_sqrt_s3,
        fov_cols,
        gyro_gm_cols,
        gm_sigma_tau: (g.bias_gm_sigma_rad_per_s, g.bias_gm_correlation_time_s),
        noise_shares: true,
    }
}

/// Initial attitude and gyro-bias variances, rad² and (rad/s)².
fn initial_variances(setup: &CovarianceSetup) -> (f64, f64) {
    (
        setup.initial_attitude_sigma_rad.powi(2),
        setup.gyro.initial_bias_sigma_rad_per_s.powi(2),
    )
}

/// The filter's initial covariance (6×6, diagonal).
fn filter_initial_covariance(setup: &CovarianceSetup) -> DMatrix<f64> {
    let (var_att, var_bias) = initial_variances(setup);
    let mut p = DMatrix::<f64>::zeros(6, 6);
    for i in 0..3 {
        p[(i, i)] = var_att;
        p[(i + 3, i + 3)] = var_bias;
    }
    p
}

/// The truth's initial covariance from source `src` alone (zero for the
/// noise sources).
fn initial_block(setup: &CovarianceSetup, truth: &LinearModel, src: Source) -> DMatrix<f64> {
    let (var_att, var_bias) = initial_variances(setup);
    let g = &setup.gyro;
    let mut z = DMatrix::<f64>::zeros(truth.nx, truth.nx);
    match src {
        Source::InitialAttitude => (0..3).for_each(|i| z[(i, i)] = var_att),
        Source::InitialBias => (3..6).for_each(|i| z[(i, i)] = var_bias),
        Source::TrackerBias => {
            for (c, col) in truth.bias_cols.iter().enumerate() {
                if let (Some(b), true) = (col, setup.truth_has_tracker_bias) {
                    let v = setup.channels[c].noise.bias_covariance_tracker();
                    (0..3).for_each(|i| z[(b + i, b + i)] = v[(i, i)]);
                }
            }
        }
        Source::TrackerMisalignment => {
            for (c, col) in truth.bias_cols.iter().enumerate() {
                if let Some(b) = col {
                    let v = setup.channels[c].errors.misalignment_covariance_tracker();
                    (0..3).for_each(|i| z[(b + i, b + i)] = v[(i, i)]);
                }
            }
        }
        Source::TrackerFovError => {
            // The Gauss-Markov state starts stationary.
            for (f, e) in truth.fov_cols.iter().flatten() {
                let v = e.stationary_covariance_tracker();
                (0..3).for_each(|i| z[(f + i, f + i)] = v[(i, i)]);
            }
        }
        Source::ScaleFactor => {
            if let Some(o) = truth.gyro_cols {
                (0..3).for_each(|i| z[(o + i, o + i)] = g.scale_factor_sigma.powi(2));
            }
        }
        Source::Misalignment => {
            if let Some(o) = truth.gyro_cols {
                (3..9).for_each(|i| z[(o + i, o + i)] = g.misalignment_sigma_rad.powi(2));
            }
        }
        Source::BiasInstability => {
            // Stationary from the start.
            if let Some(o) = truth.gyro_gm_cols {
                (0..3).for_each(|i| z[(o + i, o + i)] = g.bias_gm_sigma_rad_per_s.powi(2));
            }
        }
        _ => {}
    }
    z
}

/// Whether source `src` contributes anything in this setup.
fn source_present(setup: &CovarianceSetup, src: Source) -> bool {
    let (var_att, var_bias) = initial_variances(setup);
    let g = &setup.gyro;
    match src {
        Source::TrackerBias => {
            setup.truth_has_tracker_bias && setup.channels.iter().any(|c| c.noise.has_bias())
        }
        Source::TrackerMisalignment => setup.channels.iter().any(|c| c.errors.has_misalignment()),
        Source::TrackerFovError => setup
            .channels
            .iter()
            .any(|c| c.errors.fov_present().is_some()),
        Source::ScaleFactor => g.scale_factor_sigma > 0.0,
        Source::Misalignment => g.misalignment_sigma_rad > 0.0,
        Source::BiasInstability => g.has_gauss_markov_bias(),
        Source::AngleRandomWalk => g.arw_rad_per_sqrt_s > 0.0,
        Source::RateRandomWalk => g.rrw_rad_per_sqrt_s3 > 0.0,
        Source::TrackerNoise => true,
        Source::InitialAttitude => var_att > 0.0,
        Source::InitialBias => var_bias > 0.0,
        // Two-axis channels are not in a tracker-only setup.
        Source::EarthSensorNoise | Source::SunSensorNoise | Source::EarthRadiance => false,
    }
}

/// The truth passes, stepped in lockstep with the filter: the total first,
/// then (with the budget) each present source alone, with the sources in
/// the order of their passes after the first.
fn truth_passes(setup: &CovarianceSetup, truth: &LinearModel) -> (Vec<TruthPass>, Vec<Source>) {
    let nx_t = truth.nx;
    let total_init = {
        let mut z = DMatrix::<f64>::zeros(nx_t, nx_t);
        for s in [
            Source::InitialAttitude,
            Source::InitialBias,
            Source::TrackerBias,
            Source::ScaleFactor,
            Source::Misalignment,
            Source::TrackerMisalignment,
            Source::TrackerFovError,
            Source::BiasInstability,
        ] {
            z += initial_block(setup, truth, s);
        }
        z
    };
    let max_n = nx_t + 3 * setup.channels.len();
    let mut passes = vec![TruthPass::new(total_init, None, max_n, truth.gyro_gm_cols)];
    let mut budget_sources = Vec::new();
    for src in Source::ALL.into_iter().filter(|_| setup.compute_budget) {
        if !source_present(setup, src) {
            continue;
        }
        let noise = NOISE_SOURCES
            .iter()
            .position(|s| *s == src)
            .or((src == Source::TrackerFovError).then_some(FOV_NOISE));
        // (The Gauss-Markov bias and the field-of-view error are both: a
        // stationary start and a process noise.)
        let init = if noise.is_some()
            && src != Source::TrackerFovError
            && src != Source::BiasInstability
        {
            DMatrix::zeros(nx_t, nx_t)
        } else {
            initial_block(setup, truth, src)
        };
        passes.push(TruthPass::new(init, Some(noise), max_n, truth.gyro_gm_cols));
        budget_sources.push(src);
    }
    (passes, budget_sources)
}

/// With a varying body rate, at most this many window maps are kept (about
/// 64 kB each for three trackers with biases and gyro errors in the truth).
const MAX_VARYING_RATE_MAPS: usize = 256;

/// With a varying body rate, the maps of the windows ahead are built this
/// many at a time, in parallel ([`Schedule::prefetch`]).
const PREFETCH_MAPS: usize = 16;

/// ... looking at most this many windows ahead for them.
const PREFETCH_WINDOWS: usize = 2048;

/// The window schedule: which tracker samples each window has (outside the
/// outages, and under the partial-window policy), and the window maps met
/// so far, cached by sample pattern: the filter's and the truth's, parallel.
struct Schedule {
    /// Counts the clearings of the maps (a map index names one map within
    /// one generation).
    generation: u64,
    maps: Vec<WindowMap>,
    truth_maps: Vec<WindowMap>,
    cache: HashMap<Vec<Vec<u32>>, usize>,
    outage_index: Vec<OutageIndex>,
    /// This window's sample times per channel, and their indices in the
    /// window (the cache key).
    samples: Vec<Vec<f64>>,
    key: Vec<Vec<u32>>,
}

impl Schedule {
    fn new(setup: &CovarianceSetup) -> Self {
        let nch = setup.channels.len();
        Self {
            generation: 0,
            maps: Vec::new(),
            truth_maps: Vec::new(),
            cache: HashMap::new(),
            outage_index: setup
                .channels
                .iter()
                .map(|c| OutageIndex::new(&c.outages))
                .collect(),
            samples: vec![Vec::new(); nch],
            key: vec![Vec::new(); nch],
        }
    }

    /// The map index of the window starting at `t0`, building its maps the
    /// first time its sample pattern is met.
    fn window(
        &mut self,
        filter: &LinearModel,
        truth: &LinearModel,
        setup: &CovarianceSetup,
        t0: f64,
    ) -> usize {
        if self.window_key(filter, setup, t0)
            && self.maps.len() >= MAX_VARYING_RATE_MAPS
            && !self.cache.contains_key(&self.key)
        {
            self.maps.clear();
            self.truth_maps.clear();
            self.cache.clear();
            self.generation += 1;
        }
        if let Some(&i) = self.cache.get(&self.key) {
            return i;
        }
        let t_up = setup.update_interval_s;
        let i = self.maps.len();
        if filter.rate.constant().is_none() {
            self.prefetch(filter, truth, setup, t0);
            return i;
        }
        self.maps.push(build_window(
            filter,
            &setup.channels,
            &self.samples,
            t0,
            t_up,
        ));
        self.truth_maps.push(build_window(
            truth,
            &setup.channels,
            &self.samples,
            t0,
            t_up,
        ));
        self.cache.insert(self.key.clone(), i);
        i
    }

    /// Builds, in parallel, the maps of the window starting at `t0` (not
    /// yet met, with `samples` and `key` filled for it) and of the next
    /// windows with new keys that [`Schedule::window`] would build one by
    /// one before its maps are next cleared: at most [`PREFETCH_MAPS`]
    /// maps, looking at most [`PREFETCH_WINDOWS`] windows ahead. Each map
    /// is built from the window where its key is first met, and they are
    /// numbered in that order, so every map and index is the one met one
    /// by one. Leaves `samples` and `key` at `t0`'s.
    fn prefetch(
        &mut self,
        filter: &LinearModel,
        truth: &LinearModel,
        setup: &CovarianceSetup,
        t0: f64,
    ) {
        use rayon::prelude::*;
        let t_up = setup.update_interval_s;
        let n_windows = (setup.duration_s / t_up + 1e-9).floor() as usize;
        // The window number of `t0` (the runs' windows start at w·t_up).
        let w0 = (t0 / t_up).round() as usize;
        let room = MAX_VARYING_RATE_MAPS
            .saturating_sub(self.maps.len())
            .clamp(1, PREFETCH_MAPS);
        let (samples0, key0) = (self.samples.clone(), self.key.clone());
        let mut pending = vec![(t0, samples0.clone(), key0.clone())];
        if w0 as f64 * t_up == t0 {
            let mut new_keys: std::collections::HashSet<Vec<Vec<u32>>> =
                std::iter::once(key0.clone()).collect();
            let last = n_windows.min(w0 + 1 + PREFETCH_WINDOWS);
            for w in w0 + 1..last {
                if pending.len() >= room {
                    break;
                }
                let t = w as f64 * t_up;
                self.window_key(filter, setup, t);
                if !self.cache.contains_key(&self.key) && new_keys.insert(self.key.clone()) {
                    pending.push((t, self.samples.clone(), self.key.clone()));
                }
            }
        }
        let built: Vec<(WindowMap, WindowMap)> = pending
            .par_iter()
            .map(|(t, samples, _)| {
                (
                    build_window(filter, &setup.channels, samples, *t, t_up),
                    build_window(truth, &setup.channels, samples, *t, t_up),
                )
            })
            .collect();
        for ((_, _, key), (fm, tm)) in pending.into_iter().zip(built) {
            self.cache.insert(key, self.maps.len());
            self.maps.push(fm);
            self.truth_maps.push(tm);
        }
        self.samples = samples0;
        self.key = key0;
    }

    /// Fills `samples` and `key` (the cache key) for the window starting
    /// at `t0`, without building or looking up its maps; true when the
    /// rate varies (the key then holds the window's rates).
    fn window_key(&mut self, filter: &LinearModel, setup: &CovarianceSetup, t0: f64) -> bool {
        self.sample_pattern(setup, t0);
        let t_up = setup.update_interval_s;
        // The models' rate (runs of nearly equal pieces merged).
        let rate = &filter.rate;
        if rate.constant().is_none() {
            // A varying rate: the window's map depends on its rates and on
            // where the rate changes in it, so they join the key; the
            // maps are built as met and kept boundedly (a run along a
            // profile meets most of its slew and tracking windows once,
            // the windows of a run of equal pieces once per pattern).
            let mut edges = Vec::new();
            rate.edges_within(t0, t0 + t_up, &mut edges);
            let mut k = Vec::with_capacity(8 * (edges.len() + 1));
            let mut push = |x: f64| {
                let b = x.to_bits();
                k.extend([(b >> 32) as u32, b as u32]);
            };
            let mut from = t0;
            for &e in edges.iter().chain(std::iter::once(&(t0 + t_up))) {
                push(e - t0);
                let w = rate.over(from, e);
                w.iter().for_each(|&x| push(x));
                from = e;
            }
            self.key.push(k);
            return true;
        }
        false
    }

    /// Fills `samples` and `key` for the window starting at `t0`.
    fn sample_pattern(&mut self, setup: &CovarianceSetup, t0: f64) {
        let t_up = setup.update_interval_s;
        // (A varying rate's entry, pushed after the channels', is dropped.)
        self.key.truncate(setup.channels.len());
        for (c, ch) in setup.channels.iter().enumerate() {
            let per = ch.noise.sample_period_s;
            let n_s = (t_up / per).round() as usize;
            let (samples, key) = (&mut self.samples[c], &mut self.key[c]);
            samples.clear();
            key.clear();
            let mut all_valid = true;
            for i in 1..=n_s {
                let ts = t0 + i as f64 * per;
                if self.outage_index[c].valid_at(ts) {
                    samples.push(ts);
                    key.push(i as u32);
                } else {
                    all_valid = false;
                }
            }
            if !all_valid && setup.partial_windows == PartialWindowPolicy::Skip {
                samples.clear();
                key.clear();
            }
        }
    }
}

/// One filter window ending at `t_end`: propagates `p` through `map` and
/// updates it when the window has samples. Returns the prior variances and
/// the gain `K = Y_xs Y_ss⁻¹` (none without an update).
fn filter_step(
    map: &WindowMap,
    p: &mut DMatrix<f64>,
    t_end: f64,
) -> Result<(StateVariance, Option<DMatrix<f64>>), CovarianceError> {
    let not_pd = CovarianceError::NotPositiveDefinite {
        which: "filter",
        t_s: t_end,
    };
    let mut y = &map.b * &*p * &map.bt + &map.q_total;
    symmetrize(&mut y);
    let prior = diag6(&y);
    let m = 3 * map.active.len();
    let gain = if m > 0 {
        let yxs = y.view((0, 6), (6, m)).into_owned();
        let yss = y.view((6, 6), (m, m)).into_owned();
        let chol = yss.cholesky().ok_or(not_pd.clone())?;
        let k = chol.solve(&yxs.transpose()).transpose(); // K = Y_xs Y_ss⁻¹
        let mut tf = DMatrix::<f64>::zeros(6, 6 + m);
        tf.view_mut((0, 0), (6, 6)).fill_with_identity();
        tf.view_mut((0, 6), (6, m)).copy_from(&(-&k));
        *p = &tf * &y * tf.transpose();
        Some(k)
    } else {
        *p = y.view((0, 0), (6, 6)).into_owned();
        None
    };
    symmetrize(p);
    if p.clone().cholesky().is_none() {
        return Err(not_pd);
    }
    Ok((prior, gain))
}

/// One window of every truth pass along the filter's `gain`. Returns the
/// total pass's prior and posterior variances of the six filter states.
fn truth_step(
    passes: &mut [TruthPass],
    map: &WindowMap,
    gain: Option<&DMatrix<f64>>,
    t_end: f64,
) -> Result<(StateVariance, StateVariance), CovarianceError> {
    // With the budget, the passes (one per source) are independent given
    // the gain: they run in parallel, each exactly as alone.
    let true_prior = match passes {
        [only] => only.step(map, gain),
        _ => {
            use rayon::prelude::*;
            passes
                .par_iter_mut()
                .map(|pass| pass.step(map, gain))
                .collect::<Vec<_>>()[0]
        }
    };
    let true_post = truth_diag6(&passes[0].z, passes[0].gm_cols);
    if true_post.iter().any(|v| v.is_nan() || *v < 0.0) {
        return Err(CovarianceError::NotPositiveDefinite {
            which: "true-error",
            t_s: t_end,
        });
    }
    Ok((true_prior, true_post))
}

/// One propagation of the truth's joint covariance along the filter's gain
/// sequence. `noise`: `None` uses every noise source; `Some(None)` none;
/// `Some(Some(k))` only source k.
struct TruthPass {
    z: DMatrix<f64>,
    noise: Option<Option<usize>>,
    // Work buffers, sized once for the largest window: no allocation per step.
    tmp: DMatrix<f64>,
    y: DMatrix<f64>,
    kys: DMatrix<f64>,
    kss: DMatrix<f64>,
    c: DMatrix<f64>,
    /// The Gauss-Markov bias block, whose value adds to the reported drift error.
    gm_cols: Option<usize>,
    /// The filter's state count: the gain corrects the first `nf` states.
    nf: usize,
}

impl TruthPass {
    fn new(
        z: DMatrix<f64>,
        noise: Option<Option<usize>>,
        max_n: usize,
        gm_cols: Option<usize>,
    ) -> Self {
        let nx = z.nrows();
        let max_m = max_n - nx;
        Self {
            tmp: DMatrix::zeros(max_n, nx),
            y: DMatrix::zeros(max_n, max_n),
            kys: DMatrix::zeros(6, nx),           // K·Y_sx
            kss: DMatrix::zeros(6, max_m.max(1)), // K·Y_ss
            c: DMatrix::zeros(6, 6),              // K·Y_ss·Kᵀ
            nf: 6,
            z,
            noise,
            gm_cols,
        }
    }

    /// For a filter of `nf` states (the first `nf` of the truth's): the
    /// gain's work buffers resized once.
    fn with_filter_states(mut self, nf: usize) -> Self {
        let nx = self.z.nrows();
        let max_m = self.kss.ncols();
        self.kys = DMatrix::zeros(nf, nx);
        self.kss = DMatrix::zeros(nf, max_m);
        self.c = DMatrix::zeros(nf, nf);
        self.nf = nf;
        self
    }

    /// One window: propagates through `map` and applies `gain` when the
    /// window updates. Returns the prior variances of the six filter states.
    fn step(&mut self, map: &WindowMap, gain: Option<&DMatrix<f64>>) -> StateVariance {
        let gm = self.gm_cols;
        let nx = self.z.nrows();
        let n = map.b.nrows();
        let (z, y, c, kys, kss) = (
            &mut self.z,
            &mut self.y,
            &mut self.c,
            &mut self.kys,
            &mut self.kss,
        );
        let mut tv = self.tmp.view_mut((0, 0), (n, nx));
        tv.gemm(1.0, &map.b, &*z, 0.0);
        let mut yv = y.view_mut((0, 0), (n, n));
        match self.noise {
            None => yv.copy_from(&map.q_total),
            Some(Some(k)) => match map.noise(k) {
                Some(q) => yv.copy_from(q),
                None => yv.fill(0.0),
            },
            Some(None) => yv.fill(0.0),
        }
        yv.gemm(1.0, &self.tmp.view((0, 0), (n, nx)), &map.bt, 1.0);
        let prior = truth_diag6(y, gm);
        match gain {
            Some(k) => {
                // e⁺ = e − K̃ s with K̃ = [K; 0] (only the filter's `nf`
                // states are corrected): Z⁺ = Y_xx − K̃Y_sx − (K̃Y_sx)ᵀ + K̃ Y_ss K̃ᵀ.
                let m = n - nx;
                let nf = self.nf;
                kys.gemm(1.0, k, &y.view((nx, 0), (m, nx)), 0.0);
                let mut ks = kss.view_mut((0, 0), (nf, m));
                ks.gemm(1.0, k, &y.view((nx, nx), (m, m)), 0.0);
                for i in 0..nf {
                    for j in 0..nf {
                        c[(i, j)] = (0..m).map(|l| kss[(i, l)] * k[(j, l)]).sum();
                    }
                }
                z.copy_from(&y.view((0, 0), (nx, nx)));
                for j in 0..nx {
                    for i in 0..nf {
                        z[(i, j)] -= kys[(i, j)];
                        z[(j, i)] -= kys[(i, j)];
                    }
                }
                for j in 0..nf {
                    for i in 0..nf {
                        z[(i, j)] += c[(i, j)];
                    }
                }
            }
            None => z.copy_from(&y.view((0, 0), (nx, nx))),
        }
        symmetrize(z);
        prior
    }
}

/// One named case of a scenario study.
#[derive(Debug, Clone)]
pub struct CaseResult {
    /// Case name.
    pub name: String,
    /// The engine's result.
    pub result: CovarianceResult,
    /// Outages of the measurement channels, merged (for shading).
    pub outages: Vec<Interval>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn state_types_follow_state_vector_order() {
        let v = StateVariance::from_array([1.0, 4.0, 9.0, 16.0, 25.0, 36.0]);
        assert_eq!(v.attitude_rad2, [1.0, 4.0, 9.0]);
        assert_eq!(v.bias_rad2_per_s2, [16.0, 25.0, 36.0]);
        assert_eq!(v.to_array(), [1.0, 4.0, 9.0, 16.0, 25.0, 36.0]);
        assert_eq!((0..6).map(|i| v[i]).collect::<Vec<_>>(), v.to_array());
        assert_eq!(v.iter().copied().collect::<Vec<_>>(), v.to_array());
        assert_eq!((&v).into_iter().count(), 6);
        let s = v.sigma();
        assert_eq!(s.attitude_rad, [1.0, 2.0, 3.0]);
        assert_eq!(s.bias_rad_per_s, [4.0, 5.0, 6.0]);
        assert_eq!(s[4], 5.0);
        assert_eq!(StateSigma::from_array(s.to_array()), s);
        assert_eq!(s.iter().copied().collect::<Vec<_>>(), s.to_array());
        assert!(StateVariance::from_array([-1.0; 6]).sigma()[0].is_nan());
    }
}
