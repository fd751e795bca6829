//! The flight multiplicative EKF (the paper's sections 4-5), one filter
//! for every channel kind and state layout: gyro propagation at the gyro
//! rate, each channel's residuals summed over the update window, and one
//! update per window with the exact gain for the summed residual, the
//! same model as [`crate::covariance`]. [`Mekf`] is that filter;
//! [`Estimator`] is what the Monte Carlo, the measurement replay and
//! Python ask of it.
//!
//! # States and conventions
//!
//! The reference state is the attitude `q̂ = q_eci_from_body`, the gyro
//! bias `b̂` (rad/s) and the estimates of the carried calibration states.
//! The error state is `x = [φ, Δb, c]`, truth ⊖ estimate (conventions
//! point 9: `q_true = q̂ ⊗ δq(φ)`, `Δb = b_true − b̂`), with covariance `P`
//! (the paper's eqs. 13-14 for the six). `Mekf<N>` holds `N` states on
//! fixed-size matrices: `Mekf<6>` the six (the paper's filter), and
//! `Mekf<CARRIED_STATES>` the six plus the carried states of a
//! [`CarriedLayout`] (the covariance engine's): each tracker channel's
//! tracker-axis bias block (3), then the gyro block `u = [sx, sy, sz, mxy,
//! mxz, myx, myz, mzx, mzy]` (9, scale factor and misalignment, the
//! 15-state formulation of Markley & Crassidis, *Fundamentals of
//! Spacecraft Attitude Determination and Control*, 2014, sec. 7.x). The
//! states after `layout.n_states` are unused and stay zero.
//!
//! # Gyro model and propagation
//!
//! A gyro sample at `t` is the average rate over the preceding gyro period
//! (the Farrenkopf model of [`crate::sensors`]), `ω_meas = (I + S + M) ω +
//! b + η`. The filter's rate is `ω̂ = (I + Û)⁻¹(ω_meas − b̂)`, `Û = Ŝ + M̂`
//! (the exact inverse; the identity when the gyro block is not carried).
//! The attitude goes from its current time to `t` with the exact step for
//! a constant rate, `q̂ ← q̂ ⊗ exp(½ ω̂ Δt)` ([`rotation_step`]), using the
//! actual `Δt`, and is renormalised. A sample later than the last gyro
//! sample is met by extrapolating with the last rate.
//!
//! The covariance is propagated lazily, at each channel sample and at each
//! update, over the interval since its last propagation, with `Φ` and `Qd`
//! of [`crate::covariance::discrete`] evaluated at the mean `ω̂` over that
//! interval. Only the attitude rows of `Φ` differ from the identity, `F =
//! [Φ11 Φ12 … Φ12·D(ω̂) …]` (`D(ω̂)` on the gyro block's columns), so `P ←
//! ΦPΦᵀ + Qd` is `P[0:3,:] ← F P` (and its mirror), `P[0:3,0:3] ← F P Fᵀ`,
//! plus `Qd` on the six, and `P_xs ← Φ P_xs`: `O(N²)` per step.
//!
//! # Channels
//!
//! One list of [`Channel`]s, indexed in its order:
//!
//! - a **tracker** (`Channel::Tracker`: mounting `C_bt`, noise `R` in
//!   tracker axes) reports `q_meas = q_eci_from_tracker = q_eci_from_body ⊗
//!   q_body_from_tracker ⊗ δq(β) ⊗ δq(ν)`; the fused attitude is a tracker
//!   channel with identity mounting. Its 3-row body-axis residual is `r =
//!   2·vec(q̂* ⊗ q_meas ⊗ q_body_from_tracker*) − C_bt β̂ ≈ φ + C_bt(β − β̂ +
//!   ν)`, `H = [I … C_bt …]` (the `C_bt` on its carried bias block, if
//!   any), `R_k = C R Cᵀ` in body axes;
//! - a **direction** sensor (`Channel::Direction`: a [`TwoAxisSensor`],
//!   Earth horizon or fine sun sensor) reports the tangent angles `z = [α,
//!   β]` of a reference direction (the Sun, or the nadir for an Earth
//!   sensor whose output is roll and pitch) in its own axes; the caller
//!   gives that direction in the filter's inertial frame, `v_eci`. The
//!   filter predicts `v̂_body = R(q̂)ᵀ v_eci`, `ẑ =
//!   tangent_angles(C_bsᵀ v̂_body)`, and the 2-row residual is `r = z − ẑ ≈
//!   H φ + ν`, `H = J C_sb [v̂_body×]` (evaluated at the estimate; the
//!   covariance engine's at the nominal direction, a second-order
//!   difference), `ν ~ N(0, diag(σα², σβ²))`. A sample whose predicted
//!   direction lies behind the sensor is not used and is counted
//!   ([`Mekf::discarded_samples`]).
//!
//! # The window
//!
//! Residuals are summed per channel, `s_k`, over the update window, with
//! the augmented covariance of `[x; s]` kept exactly as the covariance
//! engine does: at a sample of channel k
//!
//! ```text
//! P_ss,kk ← P_ss,kk + H P_xs,k + (H P_xs,k)ᵀ + H P Hᵀ + R_k
//! P_ss,kj ← P_ss,kj + H P_xs,j           (every other channel j with samples)
//! P_xs,k  ← P_xs,k + P Hᵀ
//! ```
//!
//! Every channel's block has three rows; a direction channel's third row
//! is empty (zero `H` row, residual and noise) and is given a unit
//! diagonal in the gain step, where it is exactly decoupled, so the gain
//! equals the one over its two rows.
//!
//! # Update
//!
//! Windows are `update_interval_s` long, on a grid that starts at the
//! initialisation time. At the end of a window (a sample exactly at the end
//! belongs to the window), over the channels that qualify (at least one
//! sample, and under [`PartialWindowPolicy::Skip`] no missing sample: the
//! received count is compared with `round(T_update / T_sample)`): `K =
//! P_xs P_ss⁻¹`, with the rows of considered states set to zero (Schmidt),
//! `δx = K s`, `P ← [I −K] Y [I −K]ᵀ` (the form valid for any gain,
//! symmetrised and checked by Cholesky), then the reset `q̂ ← q̂ ⊗ δq(δφ)`
//! with `δq = [1, δφ/2]` normalised, `b̂ ← b̂ + δb`, the carried estimates
//! corrected, and `s`, `P_xs`, `P_ss` cleared. An ignored half of the gyro
//! block has a zero prior and so zero covariance, cross-covariance and
//! gain exactly.
//!
//! A window closes when a gyro or channel sample later than its end
//! arrives, or when [`Mekf::advance`] is called at (or after) its end; a
//! scheduler that feeds all samples of a tick calls `advance` after them,
//! so the update happens at the window end exactly. Empty windows (no
//! channel qualifies) only propagate.
//!
//! # Start-up, innovation gate and re-initialisation
//!
//! [`Mekf::new`] initialises from the first tracker sample (`q̂ = q_meas ⊗
//! q_body_from_tracker*`, `b̂ = initial_bias_rad_per_s`, carried estimates
//! zero, `P = P0`); gyro samples before it are remembered for their rate,
//! direction samples before it are discarded (one direction does not fix
//! an attitude). [`Mekf::with_state`] starts from a given state.
//!
//! With [`MekfConfig::innovation_gate_sigma`] set, each channel sample's
//! residual `r` is tested against its predicted covariance `S = H P Hᵀ +
//! R_k (+ the tracker's unestimated bias covariance, when its bias block
//! is not carried)`: a sample with Mahalanobis distance `√(rᵀS⁻¹r)` above
//! the gate is rejected (not summed; counted in [`UpdateReport::rejected`]
//! and [`Mekf::rejected_samples`]), so under [`PartialWindowPolicy::Skip`]
//! its window counts as missing a sample. The test also checks `S` by
//! Cholesky, so a covariance that lost positive definiteness is reported
//! at the sample that met it. Without a gate (`None`, as in the Monte
//! Carlo, whose samples follow the filter's own model) no test is made.
//!
//! A gate can lock the filter out: once the estimate has left the truth by
//! more than the gate (a gyro glitch, say), every sample is rejected and
//! the covariance only grows. So when a channel had samples in
//! [`REINIT_AFTER_WINDOWS`] consecutive windows and the gate rejected all
//! of them, the filter re-initialises at that channel's next sample: the
//! attitude covariance back to `P0`'s with its cross terms to every other
//! state cleared (bias, carried estimates and their covariance kept; the
//! window grid unchanged; the open window's sums cleared), and for a
//! tracker the attitude from the sample (less its estimated bias `C β̂`),
//! as at start-up. A direction sample does not fix an attitude, so it only
//! reopens the covariance. Each counts in [`Mekf::reinitialisations`].
//! Without a gate it never happens.
//!
//! The filter stores everything in fixed-size arrays for up to
//! [`MAX_CHANNELS`] trackers and [`MAX_DIRECTION_CHANNELS`] direction
//! channels and does not allocate after construction.

mod mekf;
mod propagate;
mod reset;
mod update;

#[cfg(test)]
mod tests;

pub use mekf::Mekf;
pub use propagate::{normalise, propagate_attitude, renormalise_product, rotation_step};
pub use reset::{small_angle_vector, small_rotation};

use nalgebra::{Matrix3, Matrix6, SMatrix, UnitQuaternion, Vector2, Vector3, Vector6};

use crate::covariance::two_axis::TwoAxisSetup;
use crate::covariance::{CarriedLayout, CovarianceSetup, PartialWindowPolicy};
use crate::sensors::two_axis::TwoAxisSensor;
use crate::sensors::{GyroModel, TrackerNoise};

/// Consecutive windows in which the gate rejected all of a channel's
/// samples after which the filter re-initialises from that channel (see
/// the module notes).
pub const REINIT_AFTER_WINDOWS: u32 = 3;

/// The largest number of tracker channels a filter takes.
pub const MAX_CHANNELS: usize = 4;

/// The largest number of direction (two-axis) channels a filter takes.
pub const MAX_DIRECTION_CHANNELS: usize = 4;

/// The largest number of channels of all kinds (the length of the
/// per-channel arrays of [`UpdateReport`]).
pub const MAX_FILTER_CHANNELS: usize = MAX_CHANNELS + MAX_DIRECTION_CHANNELS;

/// The state dimension of a filter that can carry every calibration
/// state: the six, the gyro block and a tracker block per tracker channel.
pub const CARRIED_STATES: usize = 6 + 9 + 3 * MAX_CHANNELS;

/// Names of the six base states, in order (the error state's attitude
/// components, rad, and the gyro bias, rad/s).
pub const BASE_STATE_NAMES: [&str; 6] = [
    "attitude_x",
    "attitude_y",
    "attitude_z",
    "gyro_bias_x",
    "gyro_bias_y",
    "gyro_bias_z",
];

/// Errors of the filter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    /// The configuration is inconsistent.
    #[error("invalid filter configuration: {0}")]
    Config(String),
    /// A sample is older than the filter's time.
    #[error("time went backwards: sample at {t_s} s, filter at {current_s} s")]
    TimeWentBackwards {
        /// The sample's time, s.
        t_s: f64,
        /// The filter's time, s.
        current_s: f64,
    },
    /// A measured quaternion is not unit within the tolerance.
    #[error("tracker quaternion has norm {norm} (tolerance {tolerance})")]
    NonUnitQuaternion {
        /// Its norm.
        norm: f64,
        /// The allowed deviation from 1.
        tolerance: f64,
    },
    /// An input is NaN or infinite.
    #[error("non-finite input at t = {t_s} s")]
    NonFinite {
        /// The sample's time, s.
        t_s: f64,
    },
    /// A channel index beyond the configured channels, or a channel of
    /// another kind than the sample.
    #[error("{kind} channel {channel} is not configured ({n} channels)")]
    UnknownChannel {
        /// The index given.
        channel: usize,
        /// Configured channels.
        n: usize,
        /// The kind the sample asked for (`tracker` or `direction`).
        kind: &'static str,
    },
    /// The covariance (or the residual-sum covariance) lost positive definiteness.
    #[error("covariance lost positive definiteness at t = {t_s} s")]
    NotPositiveDefinite {
        /// When.
        t_s: f64,
    },
}

/// A direction (two-axis) channel: an Earth horizon or fine sun sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DirectionChannel {
    /// Mounting and field of view.
    pub sensor: TwoAxisSensor,
    /// White noise 1σ of `[α, β]`, rad.
    pub noise_sigma_rad: [f64; 2],
    /// Sample period, s.
    pub sample_period_s: f64,
}

/// One measurement channel of the filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Channel {
    /// A star tracker head (or the fused attitude, with identity
    /// mounting): a quaternion sample, 3-row residual. Its noise's bias is
    /// not estimated unless the layout carries the channel's bias block.
    Tracker {
        /// Mounting: tracker axes to body axes.
        dcm_body_from_tracker: Matrix3<f64>,
        /// Noise (and unestimated bias, for the gate).
        noise: TrackerNoise,
    },
    /// A two-axis direction sensor: tangent angles, 2-row residual.
    Direction(DirectionChannel),
}

impl Channel {
    /// A tracker channel.
    pub fn tracker(dcm_body_from_tracker: Matrix3<f64>, noise: TrackerNoise) -> Self {
        Channel::Tracker {
            dcm_body_from_tracker,
            noise,
        }
    }
    /// True for a tracker channel.
    pub fn is_tracker(&self) -> bool {
        matches!(self, Channel::Tracker { .. })
    }
}

/// Filter configuration (SI, 1σ), built from the covariance engine's types.
#[derive(Debug, Clone, PartialEq)]
pub struct MekfConfig {
    /// Gyro model (ARW, RRW, initial bias σ; the truth-only terms are ignored).
    pub gyro: GyroModel,
    /// The channels, indexed in this order by the feed calls.
    pub channels: Vec<Channel>,
    /// Update interval, s.
    pub update_interval_s: f64,
    /// Windows in which a channel misses samples.
    pub partial_windows: PartialWindowPolicy,
    /// Initial attitude σ per axis, rad.
    pub initial_attitude_sigma_rad: f64,
    /// Initial bias estimate, rad/s (used when initialising from a measurement).
    pub initial_bias_rad_per_s: Vector3<f64>,
    /// Allowed `| |q| − 1 |` of a tracker quaternion (it is then renormalised).
    pub quaternion_norm_tolerance: f64,
    /// Times closer than this are the same instant, s.
    pub time_tolerance_s: f64,
    /// Innovation gate, σ of the residual's predicted covariance (see the
    /// module notes); `None`: no test (`Some(inf)`: the covariance check
    /// only).
    pub innovation_gate_sigma: Option<f64>,
    /// The carried states after the six and their priors (the six alone:
    /// [`MekfConfig::six_states`]); its `tracker_cols` index `channels`.
    pub layout: CarriedLayout,
}

impl MekfConfig {
    /// The layout of the six states alone, for `n_channels` channels.
    pub fn six_states(n_channels: usize) -> CarriedLayout {
        CarriedLayout {
            n_states: 6,
            tracker_cols: vec![None; n_channels],
            gyro_cols: None,
            states: Vec::new(),
        }
    }

    /// The filter of a covariance case: same gyro, tracker channels, update
    /// interval, window policy, initial attitude σ and carried states; zero
    /// initial bias estimate, no gate.
    pub fn from_setup(setup: &CovarianceSetup) -> Self {
        Self {
            gyro: setup.gyro,
            channels: setup
                .channels
                .iter()
                .map(|c| Channel::tracker(c.dcm_body_from_sensor, c.noise))
                .collect(),
            update_interval_s: setup.update_interval_s,
            partial_windows: setup.partial_windows,
            initial_attitude_sigma_rad: setup.initial_attitude_sigma_rad,
            initial_bias_rad_per_s: Vector3::zeros(),
            quaternion_norm_tolerance: 1e-6,
            time_tolerance_s: 1e-6,
            innovation_gate_sigma: None,
            layout: CarriedLayout::of(setup),
        }
    }

    /// The filter of a mixed covariance case: [`MekfConfig::from_setup`]
    /// of its trackers (`setup.base`), then its direction channels.
    pub fn from_two_axis_setup(setup: &TwoAxisSetup) -> Self {
        let mut c = Self::from_setup(&setup.base);
        c.channels.extend(setup.channels.iter().map(|d| {
            Channel::Direction(DirectionChannel {
                sensor: d.sensor,
                noise_sigma_rad: d.noise_sigma_rad,
                sample_period_s: d.sample_period_s,
            })
        }));
        c
    }

    /// True when the layout carries no state beyond the six (`Mekf<6>`
    /// flies it).
    pub fn is_six_state(&self) -> bool {
        self.layout.n_states == 6
    }

    /// `P0`: `diag(σ_att², σ_att², σ_att², σ_b0², σ_b0², σ_b0²)`, then the
    /// carried states' prior variances (zero beyond `layout.n_states`).
    pub fn initial_covariance<const N: usize>(&self) -> SMatrix<f64, N, N> {
        let mut p = SMatrix::<f64, N, N>::zeros();
        let six = six_state_initial_covariance(self.initial_attitude_sigma_rad, &self.gyro);
        p.fixed_view_mut::<6, 6>(0, 0).copy_from(&six);
        for (i, s) in self.layout.states.iter().enumerate() {
            if 6 + i < N {
                p[(6 + i, 6 + i)] = s.prior_variance;
            }
        }
        p
    }

    /// The index of the state called `name`: [`BASE_STATE_NAMES`], then
    /// the layout's carried states.
    pub fn state_index(&self, name: &str) -> Option<usize> {
        state_index(&self.layout, name)
    }
}

fn state_index(layout: &CarriedLayout, name: &str) -> Option<usize> {
    BASE_STATE_NAMES
        .iter()
        .position(|n| *n == name)
        .or_else(|| {
            layout
                .states
                .iter()
                .position(|s| s.name == name)
                .map(|i| 6 + i)
        })
}

/// The six-state initial covariance `diag(σ_att², σ_att², σ_att², σ_b0²,
/// σ_b0², σ_b0²)`.
pub(crate) fn six_state_initial_covariance(
    initial_attitude_sigma_rad: f64,
    gyro: &GyroModel,
) -> Matrix6<f64> {
    let a = initial_attitude_sigma_rad.powi(2);
    let b = gyro.initial_bias_sigma_rad_per_s.powi(2);
    Matrix6::from_diagonal(&Vector6::new(a, a, a, b, b, b))
}

/// `S + M` of `u = [sx, sy, sz, mxy, mxz, myx, myz, mzx, mzy]`.
pub fn scale_misalignment(u: &[f64]) -> Matrix3<f64> {
    Matrix3::new(u[0], u[3], u[4], u[5], u[1], u[6], u[7], u[8], u[2])
}

/// What one update did (returned by the feed call that closed the window).
/// The per-channel arrays are indexed as [`MekfConfig::channels`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateReport {
    /// The window end (update epoch), s.
    pub t_s: f64,
    /// Channels used in the update.
    pub used: [bool; MAX_FILTER_CHANNELS],
    /// Samples received per channel in the window.
    pub samples: [u32; MAX_FILTER_CHANNELS],
    /// Samples expected per channel in a full window.
    pub expected_samples: [u32; MAX_FILTER_CHANNELS],
    /// Samples rejected by the innovation gate per channel in the window
    /// (not in `samples`).
    pub rejected: [u32; MAX_FILTER_CHANNELS],
    /// The correction `δx = [δφ, δb]` folded into the state (zero if none).
    pub correction: Vector6<f64>,
    /// Attitude before the update.
    pub attitude_prior: UnitQuaternion<f64>,
    /// Bias before the update.
    pub bias_prior: Vector3<f64>,
    /// Attitude after the update, at `t_s` (the prior when no channel was
    /// used): the estimate at the epoch, so callers need not rebuild it
    /// from the prior and the correction.
    pub attitude_posterior: UnitQuaternion<f64>,
    /// Bias after the update.
    pub bias_posterior: Vector3<f64>,
}

impl UpdateReport {
    /// True when at least one channel was used.
    pub fn updated(&self) -> bool {
        self.used.iter().any(|u| *u)
    }
}

/// What the Monte Carlo, the measurement replay and Python ask of a flight
/// filter: [`Mekf`] of any state layout. Every feed call returns the
/// report of the update it closed, if any.
pub trait Estimator {
    /// A gyro sample: the measured body rate averaged over the gyro period
    /// ending at `t_s`, rad/s ([`Mekf::feed_gyro`]).
    fn feed_gyro(
        &mut self,
        t_s: f64,
        omega_meas_body: &Vector3<f64>,
    ) -> Result<Option<UpdateReport>, FilterError>;
    /// A sample of tracker channel `channel`, `q_meas = q_eci_from_tracker`
    /// ([`Mekf::feed_tracker`]).
    fn feed_tracker(
        &mut self,
        t_s: f64,
        channel: usize,
        q_meas: &UnitQuaternion<f64>,
    ) -> Result<Option<UpdateReport>, FilterError>;
    /// A sample of direction channel `channel`: tangent angles `[α, β]`,
    /// rad, of the reference direction `ref_eci` ([`Mekf::feed_direction`]).
    fn feed_direction(
        &mut self,
        t_s: f64,
        channel: usize,
        angles_rad: &Vector2<f64>,
        ref_eci: &Vector3<f64>,
    ) -> Result<Option<UpdateReport>, FilterError>;
    /// Closes the windows ending by `t_s` ([`Mekf::advance`]).
    fn advance(&mut self, t_s: f64) -> Result<Option<UpdateReport>, FilterError>;
    /// True once the filter has a state.
    fn is_initialised(&self) -> bool;
    /// Time of the attitude estimate, s.
    fn time(&self) -> f64;
    /// End of the open update window, s.
    fn window_end(&self) -> f64;
    /// Attitude estimate `q̂ = q_eci_from_body`.
    fn attitude(&self) -> UnitQuaternion<f64>;
    /// Gyro bias estimate, rad/s.
    fn bias(&self) -> Vector3<f64>;
    /// Filter states in use (6 plus the carried ones).
    fn n_states(&self) -> usize;
    /// The covariance entry `(i, j)` (as of the last sample or update).
    fn covariance_entry(&self, i: usize, j: usize) -> f64;
    /// The estimate of state `i`: zero for the attitude error (the
    /// attitude is [`Estimator::attitude`]), the bias, then the carried
    /// estimates.
    fn state(&self, i: usize) -> f64;
    /// The index of the state called `name` ([`MekfConfig::state_index`]).
    fn state_index(&self, name: &str) -> Option<usize>;
    /// Samples rejected by the innovation gate so far.
    fn rejected_samples(&self) -> u64;
    /// Re-initialisations after a lock-out so far.
    fn reinitialisations(&self) -> u64;
    /// Direction samples not used (behind the sensor, or before start-up).
    fn discarded_samples(&self) -> u64;
}

/// A tracker quaternion checked (finite, unit within `q_tol`) and
/// renormalised unless already unit to rounding.
#[inline]
fn checked_measurement(
    t_s: f64,
    q_meas: &UnitQuaternion<f64>,
    q_tol: f64,
) -> Result<UnitQuaternion<f64>, FilterError> {
    let n2 = q_meas.quaternion().norm_squared();
    if !n2.is_finite() || !t_s.is_finite() {
        return Err(FilterError::NonFinite { t_s });
    }
    if (n2 - 1.0).abs() > 8.0 * f64::EPSILON {
        let norm = n2.sqrt();
        if (norm - 1.0).abs() > q_tol {
            return Err(FilterError::NonUnitQuaternion {
                norm,
                tolerance: q_tol,
            });
        }
        Ok(UnitQuaternion::new_unchecked(
            q_meas.quaternion() * (1.0 / norm),
        ))
    } else {
        Ok(*q_meas)
    }
}

/// A sample time against the filter's time `t_now`.
#[inline]
fn check_time(t_now: f64, t_tol: f64, t_s: f64) -> Result<(), FilterError> {
    if !t_s.is_finite() {
        return Err(FilterError::NonFinite { t_s });
    }
    if t_s < t_now - t_tol {
        return Err(FilterError::TimeWentBackwards {
            t_s,
            current_s: t_now,
        });
    }
    Ok(())
}
