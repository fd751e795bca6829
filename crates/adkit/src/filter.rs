//! The flight-style multiplicative EKF (the paper's sections 4-5): gyro
//! propagation at the gyro rate, tracker residuals summed per channel over
//! the update window, and one update per window with the exact gain for the
//! summed residual, the same model as [`crate::covariance`].
//!
//! # States and conventions
//!
//! The reference state is the attitude `q̂ = q_eci_from_body` and the gyro
//! bias `b̂` (rad/s). The error state is `x = [φ, Δb]`, truth ⊖ estimate
//! (conventions point 9: `q_true = q̂ ⊗ δq(φ)`, `Δb = b_true − b̂`), with
//! covariance `P` (6×6, the paper's eqs. 13-14).
//!
//! # Propagation
//!
//! A gyro sample at `t` is the average rate over the preceding gyro period
//! (the Farrenkopf model of [`crate::sensors`]). The attitude goes from its
//! current time to `t` with the exact step for a constant rate,
//! `q̂ ← q̂ ⊗ exp(½ ω̂ Δt)`, `ω̂ = ω_meas − b̂` ([`rotation_step`]), using the
//! actual `Δt`, and is renormalised. A tracker sample later than the last
//! gyro sample is met by extrapolating with the last rate.
//!
//! The covariance is propagated lazily, at each tracker sample and at each
//! update, over the interval since its last propagation, with `Φ` and `Qd`
//! of [`crate::covariance::discrete`] evaluated at the mean `ω̂` over that
//! interval: `P_xx ← ΦP_xxΦᵀ + Qd`, `P_xs ← ΦP_xs`.
//!
//! # Measurements and the window
//!
//! Tracker `k` outputs `q_meas = q_eci_from_tracker = q_eci_from_body ⊗
//! q_body_from_tracker ⊗ δq(β) ⊗ δq(ν)`; the fused attitude is a channel
//! with identity mounting. Its body-axis residual is
//! `r = 2·vec(q̂* ⊗ q_meas ⊗ q_body_from_tracker*) ≈ φ + C_bt(β + ν)`.
//! Residuals are summed per channel, `s_k`, over the update window, with the
//! augmented covariance of `[x; s]` kept exactly as the covariance engine
//! does: at a sample of channel k (`H = [I 0]`, `R_k = C R Cᵀ` in body axes)
//!
//! ```text
//! P_ss,kk ← P_ss,kk + H P_xs,k + (H P_xs,k)ᵀ + H P_xx Hᵀ + R_k
//! P_ss,kj ← P_ss,kj + H P_xs,j           (j ≠ k)
//! P_xs,k  ← P_xs,k + P_xx Hᵀ
//! ```
//!
//! # Update
//!
//! Windows are `update_interval_s` long, on a grid that starts at the
//! initialisation time. At the end of a window (a sample exactly at the end
//! belongs to the window), over the channels that qualify (at least one
//! sample, and under [`PartialWindowPolicy::Skip`] no missing sample: the
//! received count is compared with `round(T_update / T_sample)`):
//! `K = P_xs P_ss⁻¹`, `δx = K s`, `P ← [I −K] Y [I −K]ᵀ` (symmetrised and
//! checked by Cholesky), then the reset `q̂ ← q̂ ⊗ δq(δφ)` with
//! `δq = [1, δφ/2]` normalised, `b̂ ← b̂ + δb`, and `s`, `P_xs`, `P_ss` are
//! cleared.
//!
//! # Innovation gate
//!
//! With [`FilterConfig::innovation_gate_sigma`] set, each tracker sample's
//! residual `r` is tested against its predicted covariance
//! `S = P_φφ + R_k + σ_β² I` (the covariance as propagated to the sample,
//! the channel's noise and its unestimated bias): a sample with
//! Mahalanobis distance `√(rᵀS⁻¹r)` above the gate is rejected (not
//! summed; counted in [`UpdateReport::rejected`] and
//! [`Filter::rejected_samples`]), so under [`PartialWindowPolicy::Skip`] its
//! window counts as missing a sample. The test also checks `S` by Cholesky,
//! so a covariance that lost positive definiteness is reported at the
//! sample that met it. Without a gate (`None`, as in the Monte Carlo, whose
//! samples follow the filter's own model) no test is made.
//!
//! A gate can lock the filter out: once the estimate has left the truth by
//! more than the gate (a gyro glitch, say), every sample is rejected and
//! the covariance only grows. So when a channel had samples in
//! [`REINIT_AFTER_WINDOWS`] consecutive windows and the gate rejected all
//! of them, the filter re-initialises from that channel's next sample as
//! at start-up (attitude from the sample, attitude covariance back to the
//! initial σ with its cross terms cleared; bias estimate and its covariance
//! kept; the window grid unchanged; the open window's sums cleared), and
//! counts it in [`Filter::reinitialisations`]. Without a gate it never
//! happens.
//!
//! A window closes when a gyro or tracker sample later than its end arrives,
//! or when [`Filter::advance`] is called at (or after) its end; a scheduler
//! that feeds all samples of a tick calls `advance` after them, so the update
//! happens at the window end exactly. Empty windows (no channel qualifies)
//! only propagate.
//!
//! The filter stores everything in fixed-size arrays for up to
//! [`MAX_CHANNELS`] channels and does not allocate after construction.

pub mod extended;
mod propagate;
mod reset;
pub mod two_axis;

/// Consecutive windows in which the gate rejected all of a channel's
/// samples after which the filter re-initialises from that channel (see
/// the module notes).
pub const REINIT_AFTER_WINDOWS: u32 = 3;
mod update;

pub use propagate::{normalise, propagate_attitude, renormalise_product, rotation_step};
pub use reset::{small_angle_vector, small_rotation};

use nalgebra::{Matrix3, Matrix6, Matrix6x3, Rotation3, UnitQuaternion, Vector3, Vector6};

use crate::covariance::{CovarianceSetup, PartialWindowPolicy};
use crate::sensors::{GyroModel, TrackerNoise};

/// The largest number of measurement channels a filter takes.
pub const MAX_CHANNELS: usize = 4;

/// A tracker quaternion checked (finite, unit within `q_tol`) and
/// renormalised unless already unit to rounding (both filters).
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

/// A sample time against the filter's time `t_now` (both filters).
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

/// A tracker channel's mounting `c` (tracker to body axes) and noise
/// checked against the update interval `t_up`: its `q_body_from_tracker`,
/// noise covariance in body axes `C R Cᵀ` and samples per full window
/// (both filters; `what k` names it in the error).
fn tracker_channel(
    what: &str,
    k: usize,
    c: &Matrix3<f64>,
    noise: &TrackerNoise,
    t_up: f64,
) -> Result<(UnitQuaternion<f64>, Matrix3<f64>, u32), FilterError> {
    let bad = |m: String| Err(FilterError::Config(m));
    let orth = (c.transpose() * c - Matrix3::identity()).abs().max();
    if !(orth < 1e-9 && c.determinant() > 0.0) {
        return bad(format!("{what} {k}: mounting is not a rotation"));
    }
    let per = noise.sample_period_s;
    if !(per.is_finite() && per > 0.0 && per <= t_up * (1.0 + 1e-9)) {
        return bad(format!(
            "{what} {k}: sample period {per} s (must be in (0, {t_up}] s)"
        ));
    }
    let r = noise.noise_covariance_tracker();
    if !r.iter().all(|v| v.is_finite()) {
        return bad(format!("{what} {k}: noise is not finite"));
    }
    let q_bt = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*c));
    Ok((q_bt, c * r * c.transpose(), (t_up / per).round() as u32))
}

/// The channels a window's update uses: those with samples and, under
/// [`PartialWindowPolicy::Skip`], none missing (both filters).
fn channels_used(
    count: &[u32; MAX_CHANNELS],
    expected: &[u32; MAX_CHANNELS],
    policy: PartialWindowPolicy,
    n_channels: usize,
) -> [bool; MAX_CHANNELS] {
    let mut used = [false; MAX_CHANNELS];
    for (k, u) in used.iter_mut().enumerate().take(n_channels) {
        let n = count[k];
        *u = n > 0 && (policy == PartialWindowPolicy::UseValidSamples || n >= expected[k]);
    }
    used
}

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
    /// A tracker channel index beyond the configured channels.
    #[error("tracker channel {channel} is not configured ({n} channels)")]
    UnknownChannel {
        /// The index given.
        channel: usize,
        /// Configured channels.
        n: usize,
    },
    /// The covariance (or the residual-sum covariance) lost positive definiteness.
    #[error("covariance lost positive definiteness at t = {t_s} s")]
    NotPositiveDefinite {
        /// When.
        t_s: f64,
    },
}

/// Filter configuration (SI, 1σ), built from the covariance engine's types.
#[derive(Debug, Clone, PartialEq)]
pub struct FilterConfig {
    /// Gyro model (ARW, RRW, initial bias σ; the truth-only terms are ignored).
    pub gyro: GyroModel,
    /// Channels: mounting (sensor axes to body axes) and noise. The noise's
    /// `bias_rad` is not estimated.
    pub channels: Vec<(Matrix3<f64>, TrackerNoise)>,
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
}

impl FilterConfig {
    /// The filter of a covariance case: same gyro, channels, update interval,
    /// window policy and initial attitude σ; zero initial bias estimate.
    pub fn from_setup(setup: &CovarianceSetup) -> Self {
        Self {
            gyro: setup.gyro,
            channels: setup
                .channels
                .iter()
                .map(|c| (c.dcm_body_from_sensor, c.noise))
                .collect(),
            update_interval_s: setup.update_interval_s,
            partial_windows: setup.partial_windows,
            initial_attitude_sigma_rad: setup.initial_attitude_sigma_rad,
            initial_bias_rad_per_s: Vector3::zeros(),
            quaternion_norm_tolerance: 1e-6,
            time_tolerance_s: 1e-6,
            innovation_gate_sigma: None,
        }
    }

    /// The initial covariance `diag(σ_att², σ_att², σ_att², σ_b0², σ_b0², σ_b0²)`.
    pub fn initial_covariance(&self) -> Matrix6<f64> {
        six_state_initial_covariance(self.initial_attitude_sigma_rad, &self.gyro)
    }
}

/// The six-state initial covariance `diag(σ_att², σ_att², σ_att², σ_b0²,
/// σ_b0², σ_b0²)` of every six-state flight filter.
pub(crate) fn six_state_initial_covariance(
    initial_attitude_sigma_rad: f64,
    gyro: &GyroModel,
) -> Matrix6<f64> {
    let a = initial_attitude_sigma_rad.powi(2);
    let b = gyro.initial_bias_sigma_rad_per_s.powi(2);
    Matrix6::from_diagonal(&Vector6::new(a, a, a, b, b, b))
}

/// What one update did (returned by the feed call that closed the window).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateReport {
    /// The window end (update epoch), s.
    pub t_s: f64,
    /// Channels used in the update.
    pub used: [bool; MAX_CHANNELS],
    /// Samples received per channel in the window.
    pub samples: [u32; MAX_CHANNELS],
    /// Samples expected per channel in a full window.
    pub expected_samples: [u32; MAX_CHANNELS],
    /// Samples rejected by the innovation gate per channel in the window
    /// (not in `samples`).
    pub rejected: [u32; MAX_CHANNELS],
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

/// The multiplicative EKF.
#[derive(Debug, Clone)]
pub struct Filter {
    // Configuration, in fixed arrays.
    n_channels: usize,
    q_body_from_tracker: [UnitQuaternion<f64>; MAX_CHANNELS],
    identity_mount: [bool; MAX_CHANNELS],
    r_body: [Matrix3<f64>; MAX_CHANNELS],
    // Innovation gate: noise plus unestimated bias per channel, and the
    // squared gate (None: no test).
    r_gate: [Matrix3<f64>; MAX_CHANNELS],
    gate_sq: Option<f64>,
    rejected: [u32; MAX_CHANNELS],
    rejected_total: u64,
    // Consecutive windows with all of a channel's samples rejected, and the
    // re-initialisations they caused.
    locked_out: [u32; MAX_CHANNELS],
    reinit_total: u64,
    last_reinit_s: f64,
    expected: [u32; MAX_CHANNELS],
    update_interval_s: f64,
    policy: PartialWindowPolicy,
    arw: f64,
    rrw: f64,
    p0: Matrix6<f64>,
    b0: Vector3<f64>,
    q_tol: f64,
    t_tol: f64,
    // State.
    initialised: bool,
    t: f64,
    q: UnitQuaternion<f64>,
    b: Vector3<f64>,
    p: Matrix6<f64>,
    p_prior: Matrix6<f64>,
    omega_meas_last: Vector3<f64>,
    // Covariance propagation: time of P, and ∫ω̂ dt since then.
    t_cov: f64,
    omega_int: Vector3<f64>,
    // Window.
    grid_t0: f64,
    window_index: u64,
    window_end: f64,
    pxs: [Matrix6x3<f64>; MAX_CHANNELS],
    pss: [[Matrix3<f64>; MAX_CHANNELS]; MAX_CHANNELS],
    s: [Vector3<f64>; MAX_CHANNELS],
    count: [u32; MAX_CHANNELS],
}

impl Filter {
    /// A filter that initialises itself from the first tracker sample
    /// (`q̂ = q_meas ⊗ q_body_from_tracker*`, `b̂ = initial_bias_rad_per_s`,
    /// `P = P0`); gyro samples before it are only remembered for their rate.
    pub fn new(config: &FilterConfig) -> Result<Self, FilterError> {
        let n = config.channels.len();
        let bad = |m: String| Err(FilterError::Config(m));
        if n == 0 || n > MAX_CHANNELS {
            return bad(format!("{n} channels (1 to {MAX_CHANNELS} allowed)"));
        }
        let t_up = config.update_interval_s;
        if !(t_up.is_finite() && t_up > 0.0) {
            return bad(format!("update interval {t_up} s"));
        }
        let g = &config.gyro;
        for (name, v) in [
            ("angle random walk", g.filter_arw()),
            ("rate random walk", g.filter_rrw()),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(format!("{name} {v}"));
            }
        }
        for (name, v) in [
            ("initial attitude sigma", config.initial_attitude_sigma_rad),
            ("initial bias sigma", g.initial_bias_sigma_rad_per_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("{name} {v} (must be positive)"));
            }
        }
        if !config.initial_bias_rad_per_s.iter().all(|v| v.is_finite()) {
            return bad("initial bias is not finite".into());
        }
        for (name, v) in [
            (
                "quaternion norm tolerance",
                config.quaternion_norm_tolerance,
            ),
            ("time tolerance", config.time_tolerance_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(format!("{name} {v}"));
            }
        }
        let gate_sq = match config.innovation_gate_sigma {
            None => None,
            Some(g) if g > 0.0 => Some(g * g),
            Some(g) => return bad(format!("innovation gate {g} sigma (must be positive)")),
        };
        let mut q_bt = [UnitQuaternion::identity(); MAX_CHANNELS];
        let mut r_gate = [Matrix3::zeros(); MAX_CHANNELS];
        let mut r_body = [Matrix3::zeros(); MAX_CHANNELS];
        let mut expected = [0u32; MAX_CHANNELS];
        for (k, (c, noise)) in config.channels.iter().enumerate() {
            (q_bt[k], r_body[k], expected[k]) = tracker_channel("channel", k, c, noise, t_up)?;
            r_gate[k] = if noise.bias_about_boresight_rad == noise.bias_rad {
                r_body[k] + Matrix3::identity() * noise.bias_rad.powi(2)
            } else {
                // An anisotropic bias, through the mounting.
                r_body[k] + c * noise.bias_covariance_tracker() * c.transpose()
            };
        }
        Ok(Self {
            n_channels: n,
            q_body_from_tracker: q_bt,
            identity_mount: std::array::from_fn(|k| {
                k < n && config.channels[k].0 == Matrix3::identity()
            }),
            r_body,
            r_gate,
            gate_sq,
            rejected: [0; MAX_CHANNELS],
            rejected_total: 0,
            locked_out: [0; MAX_CHANNELS],
            reinit_total: 0,
            last_reinit_s: f64::NAN,
            expected,
            update_interval_s: t_up,
            policy: config.partial_windows,
            // The filter's own tuning (the truth's unless assumed otherwise).
            arw: g.filter_arw(),
            rrw: g.filter_rrw(),
            p0: config.initial_covariance(),
            b0: config.initial_bias_rad_per_s,
            q_tol: config.quaternion_norm_tolerance,
            t_tol: config.time_tolerance_s,
            initialised: false,
            t: f64::NEG_INFINITY,
            q: UnitQuaternion::identity(),
            b: Vector3::zeros(),
            p: Matrix6::zeros(),
            p_prior: Matrix6::zeros(),
            omega_meas_last: Vector3::zeros(),
            t_cov: 0.0,
            omega_int: Vector3::zeros(),
            grid_t0: 0.0,
            window_index: 0,
            window_end: f64::INFINITY,
            pxs: [Matrix6x3::zeros(); MAX_CHANNELS],
            pss: [[Matrix3::zeros(); MAX_CHANNELS]; MAX_CHANNELS],
            s: [Vector3::zeros(); MAX_CHANNELS],
            count: [0; MAX_CHANNELS],
        })
    }

    /// A filter initialised at `t0_s` with attitude `q0`, bias `b0` and the
    /// configuration's `P0`; its window grid starts at `t0_s`.
    pub fn with_state(
        config: &FilterConfig,
        t0_s: f64,
        q0: UnitQuaternion<f64>,
        b0: Vector3<f64>,
    ) -> Result<Self, FilterError> {
        let mut f = Self::new(config)?;
        if !(t0_s.is_finite() && b0.iter().all(|v| v.is_finite())) {
            return Err(FilterError::NonFinite { t_s: t0_s });
        }
        f.initialise(t0_s, q0, b0);
        Ok(f)
    }

    /// [`Filter::with_state`] with the covariance `p` (symmetric, finite)
    /// instead of the configuration's `P0`, e.g. a covariance analysis's
    /// `P(t0)` for a run that starts at `t0_s` (a later re-initialisation
    /// still uses `P0`).
    pub fn with_state_covariance(
        config: &FilterConfig,
        t0_s: f64,
        q0: UnitQuaternion<f64>,
        b0: Vector3<f64>,
        p: &Matrix6<f64>,
    ) -> Result<Self, FilterError> {
        let mut f = Self::with_state(config, t0_s, q0, b0)?;
        if !p.iter().all(|v| v.is_finite()) {
            return Err(FilterError::NonFinite { t_s: t0_s });
        }
        f.p = *p;
        f.p_prior = *p;
        Ok(f)
    }

    fn initialise(&mut self, t_s: f64, q: UnitQuaternion<f64>, b: Vector3<f64>) {
        self.initialised = true;
        self.t = t_s;
        self.q = UnitQuaternion::new_normalize(q.into_inner());
        self.b = b;
        self.p = self.p0;
        self.p_prior = self.p0;
        self.t_cov = t_s;
        self.omega_int = Vector3::zeros();
        self.grid_t0 = t_s;
        self.window_index = 0;
        self.window_end = t_s + self.update_interval_s;
        self.clear_window();
    }

    fn clear_window(&mut self) {
        self.pxs = [Matrix6x3::zeros(); MAX_CHANNELS];
        self.pss = [[Matrix3::zeros(); MAX_CHANNELS]; MAX_CHANNELS];
        self.s = [Vector3::zeros(); MAX_CHANNELS];
        self.count = [0; MAX_CHANNELS];
        self.rejected = [0; MAX_CHANNELS];
    }

    /// True once the filter has a state.
    pub fn is_initialised(&self) -> bool {
        self.initialised
    }
    /// Attitude estimate `q̂ = q_eci_from_body` at [`Filter::time`].
    pub fn attitude(&self) -> UnitQuaternion<f64> {
        self.q
    }
    /// Gyro bias estimate, rad/s.
    pub fn bias(&self) -> Vector3<f64> {
        self.b
    }
    /// Error covariance of `[φ, Δb]`, as of the last tracker sample or
    /// update (it is propagated lazily; after an update it is the
    /// a-posteriori covariance at the window end).
    pub fn covariance(&self) -> &Matrix6<f64> {
        &self.p
    }
    /// The covariance before the last update (propagated to its window
    /// end), the a-priori covariance of [`UpdateReport::attitude_prior`].
    pub fn prior_covariance(&self) -> &Matrix6<f64> {
        &self.p_prior
    }
    /// Time of the attitude estimate, s.
    pub fn time(&self) -> f64 {
        self.t
    }
    /// End of the current update window, s.
    pub fn window_end(&self) -> f64 {
        self.window_end
    }
    /// Number of configured channels.
    pub fn n_channels(&self) -> usize {
        self.n_channels
    }
    /// Tracker samples rejected by the innovation gate so far.
    pub fn rejected_samples(&self) -> u64 {
        self.rejected_total
    }
    /// Times the filter re-initialised from a tracker sample after the gate
    /// locked it out (see the module notes).
    pub fn reinitialisations(&self) -> u64 {
        self.reinit_total
    }
    /// Time of the last re-initialisation, s (NaN: none).
    pub fn last_reinitialisation_s(&self) -> f64 {
        self.last_reinit_s
    }

    /// Re-initialises the attitude from a sample at the filter's time: the
    /// attitude covariance back to `P0`'s, its cross terms cleared, the
    /// bias and its covariance kept, the open window's sums cleared (its
    /// rejected counts kept for the report).
    #[cold]
    fn reinitialise(&mut self, q: UnitQuaternion<f64>) {
        self.q = UnitQuaternion::new_normalize(q.into_inner());
        let p0 = self.p0;
        self.p
            .fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&p0.fixed_view::<3, 3>(0, 0));
        self.p.fixed_view_mut::<3, 3>(0, 3).fill(0.0);
        self.p.fixed_view_mut::<3, 3>(3, 0).fill(0.0);
        self.pxs = [Matrix6x3::zeros(); MAX_CHANNELS];
        self.pss = [[Matrix3::zeros(); MAX_CHANNELS]; MAX_CHANNELS];
        self.s = [Vector3::zeros(); MAX_CHANNELS];
        self.count = [0; MAX_CHANNELS];
        self.locked_out = [0; MAX_CHANNELS];
        self.reinit_total += 1;
        self.last_reinit_s = self.t;
    }

    /// Moves the attitude from its time to `t_target` with the measured
    /// rate `omega_meas` (minus the bias estimate).
    #[inline]
    fn advance_attitude(&mut self, t_target: f64, omega_meas: &Vector3<f64>) {
        let dt = t_target - self.t;
        if dt > 0.0 {
            let w = omega_meas - self.b;
            self.q = propagate_attitude(&self.q, &w, dt);
            self.omega_int += w * dt;
            self.t = t_target;
        }
    }

    /// Brings `P` and `P_xs` to the attitude time.
    #[inline]
    fn propagate_covariance(&mut self) {
        let dt = self.t - self.t_cov;
        if dt > 0.0 {
            let w = self.omega_int / dt;
            propagate::propagate_covariance(
                &mut self.p,
                &mut self.pxs[..self.n_channels],
                &w,
                dt,
                self.arw,
                self.rrw,
            );
            self.t_cov = self.t;
            self.omega_int = Vector3::zeros();
        }
    }

    fn check_time(&self, t_s: f64) -> Result<(), FilterError> {
        check_time(self.t, self.t_tol, t_s)
    }

    /// Closes every window that ends before `t_s` (beyond the tolerance),
    /// moving the attitude with `omega_meas` to each window end.
    #[cold]
    #[inline(never)]
    fn close_windows_before(
        &mut self,
        t_s: f64,
        omega_meas: &Vector3<f64>,
    ) -> Result<Option<UpdateReport>, FilterError> {
        let mut report = None;
        while self.window_end < t_s - self.t_tol {
            let we = self.window_end;
            self.advance_attitude(we, omega_meas);
            report = Some(self.close_window()?);
        }
        Ok(report)
    }

    /// A gyro sample: the measured body rate averaged over the gyro period
    /// ending at `t_s`, rad/s. Returns the report of an update if the sample
    /// is past a window end (that update is applied at the window end, with
    /// this sample's rate up to it). If samples are missing, this sample's
    /// rate is applied from the filter's time to `t_s`.
    #[inline]
    pub fn feed_gyro(
        &mut self,
        t_s: f64,
        omega_meas_body: &Vector3<f64>,
    ) -> Result<Option<UpdateReport>, FilterError> {
        if !omega_meas_body.iter().all(|v| v.is_finite()) {
            return Err(FilterError::NonFinite { t_s });
        }
        if !self.initialised {
            if !t_s.is_finite() {
                return Err(FilterError::NonFinite { t_s });
            }
            self.omega_meas_last = *omega_meas_body;
            return Ok(None);
        }
        self.check_time(t_s)?;
        let report = if self.window_end < t_s - self.t_tol {
            self.close_windows_before(t_s, omega_meas_body)?
        } else {
            None
        };
        self.advance_attitude(t_s, omega_meas_body);
        if !self.q.w.is_finite() {
            // The rate overflowed the propagation: reported at this sample.
            return Err(FilterError::NonFinite { t_s });
        }
        self.omega_meas_last = *omega_meas_body;
        Ok(report)
    }

    /// A tracker sample of channel `channel`: `q_meas = q_eci_from_tracker`
    /// (for the fused channel, a body attitude). The first sample of an
    /// uninitialised filter initialises it. Returns the report of an update
    /// if the sample is past a window end.
    pub fn feed_tracker(
        &mut self,
        t_s: f64,
        channel: usize,
        q_meas: &UnitQuaternion<f64>,
    ) -> Result<Option<UpdateReport>, FilterError> {
        if channel >= self.n_channels {
            return Err(FilterError::UnknownChannel {
                channel,
                n: self.n_channels,
            });
        }
        let qm = checked_measurement(t_s, q_meas, self.q_tol)?;
        let q_bt = self.q_body_from_tracker[channel];
        if !self.initialised {
            self.initialise(t_s, qm * q_bt.inverse(), self.b0);
            return Ok(None);
        }
        self.check_time(t_s)?;
        let w = self.omega_meas_last;
        let report = if self.window_end < t_s - self.t_tol {
            self.close_windows_before(t_s, &w)?
        } else {
            None
        };
        self.advance_attitude(t_s, &w);
        self.propagate_covariance();
        let dq = if self.identity_mount[channel] {
            self.q.inverse() * qm
        } else {
            self.q.inverse() * qm * q_bt.inverse()
        };
        if self.locked_out[channel] >= REINIT_AFTER_WINDOWS {
            self.reinitialise(qm * q_bt.inverse());
            return Ok(report);
        }
        let r = small_angle_vector(&dq);
        if let Some(gate_sq) = self.gate_sq {
            let pff: Matrix3<f64> = self.p.fixed_view::<3, 3>(0, 0).into_owned();
            let d2 = (pff + self.r_gate[channel])
                .cholesky()
                .map(|c| r.dot(&c.solve(&r)))
                .filter(|d2| d2.is_finite())
                .ok_or(FilterError::NotPositiveDefinite { t_s })?;
            if d2 > gate_sq {
                self.rejected[channel] += 1;
                self.rejected_total += 1;
                return Ok(report);
            }
        }
        self.accumulate(channel, &r);
        Ok(report)
    }

    /// Adds residual `r` of channel `k` to the window's sums and augmented covariance.
    #[inline]
    fn accumulate(&mut self, k: usize, r: &Vector3<f64>) {
        for j in 0..self.n_channels {
            if j != k && self.count[j] > 0 {
                // P_ss,kj += H P_xs,j
                let h: Matrix3<f64> = self.pxs[j].fixed_view::<3, 3>(0, 0).into_owned();
                self.pss[k][j] += h;
                self.pss[j][k] = self.pss[k][j].transpose();
            }
        }
        let hk: Matrix3<f64> = self.pxs[k].fixed_view::<3, 3>(0, 0).into_owned();
        let pff: Matrix3<f64> = self.p.fixed_view::<3, 3>(0, 0).into_owned();
        let kk = self.pss[k][k] + hk + hk.transpose() + pff + self.r_body[k];
        self.pss[k][k] = 0.5 * (kk + kk.transpose());
        self.pxs[k] += self.p.fixed_view::<6, 3>(0, 0);
        self.s[k] += r;
        self.count[k] += 1;
    }

    /// Closes the current window if its end is at or before `t_s` (within
    /// the time tolerance), then extrapolates the attitude to `t_s` with the
    /// last gyro rate. A scheduler calls this after feeding all samples of a
    /// tick, so the update happens at the window end.
    pub fn advance(&mut self, t_s: f64) -> Result<Option<UpdateReport>, FilterError> {
        if !self.initialised {
            return Ok(None);
        }
        self.check_time(t_s)?;
        let w = self.omega_meas_last;
        let mut report = None;
        while self.window_end <= t_s + self.t_tol {
            let we = self.window_end;
            self.advance_attitude(we, &w);
            report = Some(self.close_window()?);
        }
        self.advance_attitude(t_s, &w);
        Ok(report)
    }

    fn close_window(&mut self) -> Result<UpdateReport, FilterError> {
        let t_we = self.window_end;
        self.propagate_covariance();
        let used = channels_used(&self.count, &self.expected, self.policy, self.n_channels);
        for k in 0..self.n_channels {
            if self.count[k] > 0 {
                self.locked_out[k] = 0;
            } else if self.rejected[k] > 0 {
                self.locked_out[k] += 1;
            }
        }
        let attitude_prior = self.q;
        let bias_prior = self.b;
        self.p_prior = self.p;
        let mut correction = Vector6::zeros();
        if used.iter().any(|u| *u) {
            let blocks = update::WindowBlocks {
                pxx: &self.p,
                pxs: &self.pxs,
                pss: &self.pss,
                s: &self.s,
                active: &used,
                zero_rows: &[],
            };
            let (p, dx) = update::gain_update(&blocks, self.n_channels)
                .ok_or(FilterError::NotPositiveDefinite { t_s: t_we })?;
            self.p = p;
            correction = dx;
            reset::fold(&mut self.q, &mut self.b, &dx);
        }
        if self.p.cholesky().is_none() {
            return Err(FilterError::NotPositiveDefinite { t_s: t_we });
        }
        let report = UpdateReport {
            t_s: t_we,
            used,
            samples: self.count,
            expected_samples: self.expected,
            rejected: self.rejected,
            correction,
            attitude_prior,
            bias_prior,
            attitude_posterior: self.q,
            bias_posterior: self.b,
        };
        self.clear_window();
        self.window_index += 1;
        self.window_end = self.grid_t0 + (self.window_index + 1) as f64 * self.update_interval_s;
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::arcsec_to_rad;

    fn config(nea: f64, period: f64) -> FilterConfig {
        FilterConfig {
            gyro: GyroModel::farrenkopf(1e-6, 1e-8, 1e-5, 0.25),
            channels: vec![(
                Matrix3::identity(),
                TrackerNoise {
                    sample_period_s: period,
                    nea_cross_rad: nea,
                    nea_about_boresight_rad: nea,
                    bias_rad: 0.0,
                    bias_about_boresight_rad: 0.0,
                },
            )],
            update_interval_s: 10.0,
            partial_windows: PartialWindowPolicy::Skip,
            initial_attitude_sigma_rad: arcsec_to_rad(100.0),
            initial_bias_rad_per_s: Vector3::zeros(),
            quaternion_norm_tolerance: 1e-6,
            time_tolerance_s: 1e-6,
            innovation_gate_sigma: None,
        }
    }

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
                let mut f =
                    Filter::with_state(&config(1e-5, 0.5), 0.0, q0, Vector3::zeros()).unwrap();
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
        let mut f = Filter::with_state(&cfg, 0.0, q0 * err0, Vector3::zeros()).unwrap();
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
        cfg.channels[0].0 = *q_bt.to_rotation_matrix().matrix();
        let mut f = Filter::new(&cfg).unwrap();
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
    ) -> (Filter, Vec<UpdateReport>) {
        let mut cfg = config(arcsec_to_rad(5.0), 0.5);
        cfg.partial_windows = PartialWindowPolicy::UseValidSamples;
        cfg.innovation_gate_sigma = gate;
        let q = UnitQuaternion::from_euler_angles(0.4, -0.2, 1.0);
        let mut f = Filter::with_state(&cfg, 0.0, q, Vector3::zeros()).unwrap();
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
            let mut f = Filter::with_state(&cfg, 0.0, q, Vector3::zeros()).unwrap();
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
        assert!(matches!(Filter::new(&cfg), Err(FilterError::Config(_))));
    }

    #[test]
    fn an_overflowing_rate_is_reported_at_its_own_sample() {
        // 1e160 rad/s overflows the attitude step (and would overflow the
        // covariance step that follows): the error names that gyro sample
        // (0.75 s), not the tracker sample or window close after it.
        let mut cfg = config(arcsec_to_rad(5.0), 0.5);
        cfg.innovation_gate_sigma = Some(f64::INFINITY);
        let q = UnitQuaternion::identity();
        let mut f = Filter::with_state(&cfg, 0.0, q, Vector3::zeros()).unwrap();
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
}
