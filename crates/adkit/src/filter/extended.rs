//! The flight MEKF with calibration states: attitude, gyro bias, and per
//! [`crate::covariance::EstimateChoices`] the gyro scale factor (3) and
//! misalignment (6), the 15-state formulation of Markley & Crassidis
//! (*Fundamentals of Spacecraft Attitude Determination and Control*, 2014,
//! sec. 7.x), and each channel's tracker-axis bias block (3 per head). The
//! same multi-rate scheme as [`super::Filter`] (gyro propagation, tracker
//! residuals summed per channel over the update window with the augmented
//! covariance of `[x; s]`, one update per window with the exact gain for
//! the summed residual), on fixed-size matrices of
//! [`EXTENDED_STATES`] states.
//!
//! # Gyro model and parametrisation
//!
//! `ω_meas = (I + S + M) ω + b + η`, `S = diag(sx, sy, sz)`, `M` the
//! off-diagonal misalignment
//!
//! ```text
//! S + M = [ sx   mxy  mxz ]
//!         [ myx  sy   myz ]
//!         [ mzx  mzy  sz  ]
//! ```
//!
//! the truth's ([`crate::montecarlo::GyroSim::scale_misalignment`]) and the
//! covariance engine's (`u = [sx, sy, sz, mxy, mxz, myx, myz, mzx, mzy]`,
//! `(S + M) ω = D(ω) u`). The filter's rate is `ω̂ = (I + Û)⁻¹(ω_meas − b̂)`
//! with `Û = Ŝ + M̂` (the exact inverse; Markley & Crassidis use its first
//! order `I − Û`), so the error dynamics are, to first order,
//! `φ̇ = −[ω̂×]φ − Δb − D(ω̂) Δu − η_v`: `Δu` enters as the bias does,
//! through `Φ12 D(ω̂)` over each propagation step, exactly as in
//! [`crate::covariance`].
//!
//! # Tracker bias
//!
//! A carried channel's block `β` (tracker axes: its constant bias and head
//! misalignment) enters the residual as `r = φ + C β + C ν`; the filter
//! subtracts `C β̂` from each residual, so its rows are `H = [I … C …]`.
//!
//! # Estimate, consider, ignore
//!
//! The state layout is [`CarriedLayout`]'s (the covariance engine's): the
//! six, then the carried tracker blocks, then the gyro block; the states
//! after `layout.n_states` are unused and stay zero. Estimated states are
//! corrected; considered ones (Schmidt) have their gain rows set to zero,
//! with covariance and cross-covariance carried and the update in the form
//! valid for any gain, `P⁺ = [I −K] Y [I −K]ᵀ`; an ignored half of the
//! gyro block has a zero prior and so zero covariance, cross-covariance and
//! gain exactly. The covariance is propagated with only its attitude rows
//! changed (`Φ = I` below them), `O(N²)` per step.
//!
//! # Start-up, innovation gate and re-initialisation
//!
//! As [`super::Filter`]: [`ExtendedFilter::new`] initialises from the first
//! tracker sample (calibration estimates zero, `P = P0`);
//! [`super::FilterConfig::innovation_gate_sigma`] gates each tracker
//! sample on `S = H P Hᵀ + R_k (+ the channel's bias covariance when its
//! bias block is not carried)`, the full residual covariance with the
//! carried tracker block (`H = [I … C …]`); and after
//! [`super::REINIT_AFTER_WINDOWS`] windows with all of a channel's samples
//! rejected the attitude re-initialises from that channel's next sample
//! (less its estimated tracker bias `C β̂`), the attitude covariance back
//! to `P0`'s with its cross terms to every other state cleared, the bias,
//! calibration estimates and their covariance kept. The Monte Carlo flies
//! it from a given state without a gate; the measurement replay
//! ([`crate::study::filter`]) with the scenario's gate.

use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3, Vector6};

use super::reset::fold;
use super::{
    channels_used, check_time, checked_measurement, propagate_attitude, small_angle_vector,
    small_rotation, update, Filter, FilterConfig, FilterError, UpdateReport, MAX_CHANNELS,
    REINIT_AFTER_WINDOWS,
};
use crate::covariance::discrete::{gyro_coupling as coupling, process_noise, transition};
use crate::covariance::{CarriedLayout, CovarianceSetup, PartialWindowPolicy, StateChoice};

/// The extended filter's fixed state dimension: the six, the gyro block
/// and a tracker block per channel.
pub const EXTENDED_STATES: usize = 6 + 9 + 3 * MAX_CHANNELS;
const N: usize = EXTENDED_STATES;

/// A covariance of the extended filter.
pub type ExtendedMatrix = SMatrix<f64, N, N>;
/// A state vector of the extended filter.
pub type ExtendedVector = SVector<f64, N>;
type MatN3 = SMatrix<f64, N, 3>;

/// Configuration: the six-state filter's and the carried states' layout.
#[derive(Debug, Clone, PartialEq)]
pub struct ExtendedConfig {
    /// Gyro, channels, timing and initial attitude σ.
    pub base: FilterConfig,
    /// The carried states and their priors.
    pub layout: CarriedLayout,
}

impl ExtendedConfig {
    /// The filter of a covariance case, with its choices.
    pub fn from_setup(setup: &CovarianceSetup) -> Self {
        Self {
            base: FilterConfig::from_setup(setup),
            layout: CarriedLayout::of(setup),
        }
    }

    /// `P0`: the six-state filter's, then the carried states' prior
    /// variances (zero beyond `layout.n_states`).
    pub fn initial_covariance(&self) -> ExtendedMatrix {
        let mut p = ExtendedMatrix::zeros();
        p.fixed_view_mut::<6, 6>(0, 0)
            .copy_from(&self.base.initial_covariance());
        for (i, s) in self.layout.states.iter().enumerate() {
            p[(6 + i, 6 + i)] = s.prior_variance;
        }
        p
    }
}

/// `S + M` of `u = [sx, sy, sz, mxy, mxz, myx, myz, mzx, mzy]`.
pub fn scale_misalignment(u: &[f64]) -> Matrix3<f64> {
    Matrix3::new(u[0], u[3], u[4], u[5], u[1], u[6], u[7], u[8], u[2])
}

/// The multiplicative EKF with calibration states.
#[derive(Debug, Clone)]
pub struct ExtendedFilter {
    n_channels: usize,
    q_body_from_tracker: [UnitQuaternion<f64>; MAX_CHANNELS],
    dcm_body_from_tracker: [Matrix3<f64>; MAX_CHANNELS],
    identity_mount: [bool; MAX_CHANNELS],
    r_body: [Matrix3<f64>; MAX_CHANNELS],
    expected: [u32; MAX_CHANNELS],
    update_interval_s: f64,
    policy: PartialWindowPolicy,
    arw: f64,
    rrw: f64,
    q_tol: f64,
    t_tol: f64,
    tracker_cols: [Option<usize>; MAX_CHANNELS],
    gyro_cols: Option<usize>,
    n_states: usize,
    consider: [bool; N],
    p0: ExtendedMatrix,
    b0: Vector3<f64>,
    // Innovation gate: the residual noise per channel (with the bias of a
    // channel whose block is not carried), the squared gate, and the
    // rejections and re-initialisations (as the six-state filter's).
    r_gate: [Matrix3<f64>; MAX_CHANNELS],
    gate_sq: Option<f64>,
    rejected: [u32; MAX_CHANNELS],
    rejected_total: u64,
    locked_out: [u32; MAX_CHANNELS],
    reinit_total: u64,
    last_reinit_s: f64,
    // State.
    initialised: bool,
    t: f64,
    q: UnitQuaternion<f64>,
    b: Vector3<f64>,
    /// Estimates of the states after the six (entries 0..6 unused, zero).
    cal: ExtendedVector,
    cal_prior: ExtendedVector,
    /// `(I + Û)⁻¹`.
    gyro_inverse: Matrix3<f64>,
    p: ExtendedMatrix,
    p_prior: ExtendedMatrix,
    omega_meas_last: Vector3<f64>,
    t_cov: f64,
    omega_int: Vector3<f64>,
    grid_t0: f64,
    window_index: u64,
    window_end: f64,
    pxs: [MatN3; MAX_CHANNELS],
    pss: [[Matrix3<f64>; MAX_CHANNELS]; MAX_CHANNELS],
    s: [Vector3<f64>; MAX_CHANNELS],
    count: [u32; MAX_CHANNELS],
}

impl ExtendedFilter {
    /// A filter initialised at `t0_s` with attitude `q0`, bias `b0`, zero
    /// calibration estimates and the configuration's `P0`; its window grid
    /// starts at `t0_s`. The configuration is checked as
    /// [`Filter::new`] checks it, and the layout against the channels.
    pub fn with_state(
        config: &ExtendedConfig,
        t0_s: f64,
        q0: UnitQuaternion<f64>,
        b0: Vector3<f64>,
    ) -> Result<Self, FilterError> {
        let base = Filter::new(&config.base)?;
        let bad = |m: String| Err(FilterError::Config(m));
        let lay = &config.layout;
        if lay.n_states > N
            || lay.states.len() + 6 != lay.n_states
            || lay.tracker_cols.len() > base.n_channels
        {
            return bad(format!(
                "carried-state layout of {} states for {} channels",
                lay.n_states, base.n_channels
            ));
        }
        if !lay
            .states
            .iter()
            .all(|s| s.prior_variance.is_finite() && s.prior_variance >= 0.0)
        {
            return bad("a carried state's prior variance is negative or not finite".into());
        }
        if !(t0_s.is_finite() && b0.iter().all(|v| v.is_finite())) {
            return Err(FilterError::NonFinite { t_s: t0_s });
        }
        let mut consider = [false; N];
        for (i, s) in lay.states.iter().enumerate() {
            consider[6 + i] = s.choice == StateChoice::Consider;
        }
        let p0 = config.initial_covariance();
        let tracker_cols: [Option<usize>; MAX_CHANNELS] =
            std::array::from_fn(|k| lay.tracker_cols.get(k).copied().flatten());
        let mut f = Self {
            n_channels: base.n_channels,
            q_body_from_tracker: base.q_body_from_tracker,
            dcm_body_from_tracker: std::array::from_fn(|k| {
                config
                    .base
                    .channels
                    .get(k)
                    .map_or(Matrix3::identity(), |c| c.0)
            }),
            identity_mount: base.identity_mount,
            r_body: base.r_body,
            expected: base.expected,
            update_interval_s: base.update_interval_s,
            policy: base.policy,
            arw: base.arw,
            rrw: base.rrw,
            q_tol: base.q_tol,
            t_tol: base.t_tol,
            tracker_cols,
            gyro_cols: lay.gyro_cols,
            n_states: lay.n_states,
            consider,
            p0,
            b0: config.base.initial_bias_rad_per_s,
            // A carried block holds the channel's bias in P.
            r_gate: std::array::from_fn(|k| {
                if tracker_cols[k].is_some() {
                    base.r_body[k]
                } else {
                    base.r_gate[k]
                }
            }),
            gate_sq: base.gate_sq,
            rejected: [0; MAX_CHANNELS],
            rejected_total: 0,
            locked_out: [0; MAX_CHANNELS],
            reinit_total: 0,
            last_reinit_s: f64::NAN,
            initialised: true,
            t: t0_s,
            q: UnitQuaternion::new_normalize(q0.into_inner()),
            b: b0,
            cal: ExtendedVector::zeros(),
            cal_prior: ExtendedVector::zeros(),
            gyro_inverse: Matrix3::identity(),
            p: p0,
            p_prior: p0,
            omega_meas_last: Vector3::zeros(),
            t_cov: t0_s,
            omega_int: Vector3::zeros(),
            grid_t0: t0_s,
            window_index: 0,
            window_end: t0_s + base.update_interval_s,
            pxs: [MatN3::zeros(); MAX_CHANNELS],
            pss: [[Matrix3::zeros(); MAX_CHANNELS]; MAX_CHANNELS],
            s: [Vector3::zeros(); MAX_CHANNELS],
            count: [0; MAX_CHANNELS],
        };
        f.clear_window();
        Ok(f)
    }

    /// [`ExtendedFilter::with_state`] with the covariance `p` (finite; the
    /// states from `layout.n_states` on must be zero) instead of the
    /// configuration's `P0`, e.g. a covariance analysis's whole `P(t0)`
    /// for a run that starts at `t0_s` (a later re-initialisation still
    /// uses `P0`). The calibration estimates start at zero.
    pub fn with_state_covariance(
        config: &ExtendedConfig,
        t0_s: f64,
        q0: UnitQuaternion<f64>,
        b0: Vector3<f64>,
        p: &ExtendedMatrix,
    ) -> Result<Self, FilterError> {
        let mut f = Self::with_state(config, t0_s, q0, b0)?;
        if !p.iter().all(|v| v.is_finite()) {
            return Err(FilterError::NonFinite { t_s: t0_s });
        }
        let n = f.n_states;
        if (0..N).any(|i| (n..N).any(|j| p[(i, j)] != 0.0 || p[(j, i)] != 0.0)) {
            return Err(FilterError::Config(format!(
                "a covariance with entries beyond the {n} filter states"
            )));
        }
        f.p = *p;
        f.p_prior = *p;
        Ok(f)
    }

    /// A filter that initialises itself from the first tracker sample
    /// (`q̂ = q_meas ⊗ q_body_from_tracker*`, `b̂ =
    /// initial_bias_rad_per_s`, calibration estimates zero, `P = P0`), as
    /// [`Filter::new`]; gyro samples before it are only remembered for
    /// their rate.
    pub fn new(config: &ExtendedConfig) -> Result<Self, FilterError> {
        let b0 = config.base.initial_bias_rad_per_s;
        let mut f = Self::with_state(config, 0.0, UnitQuaternion::identity(), b0)?;
        f.initialised = false;
        f.t = f64::NEG_INFINITY;
        f.window_end = f64::INFINITY;
        Ok(f)
    }

    fn initialise(&mut self, t_s: f64, q: UnitQuaternion<f64>) {
        self.initialised = true;
        self.t = t_s;
        self.q = UnitQuaternion::new_normalize(q.into_inner());
        self.b = self.b0;
        self.cal = ExtendedVector::zeros();
        self.cal_prior = ExtendedVector::zeros();
        self.gyro_inverse = Matrix3::identity();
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
        self.pxs = [MatN3::zeros(); MAX_CHANNELS];
        self.pss = [[Matrix3::zeros(); MAX_CHANNELS]; MAX_CHANNELS];
        self.s = [Vector3::zeros(); MAX_CHANNELS];
        self.count = [0; MAX_CHANNELS];
        self.rejected = [0; MAX_CHANNELS];
    }

    /// Re-initialises the attitude from a sample at the filter's time (see
    /// the module notes).
    #[cold]
    fn reinitialise(&mut self, q: UnitQuaternion<f64>) {
        self.q = UnitQuaternion::new_normalize(q.into_inner());
        for j in 0..N {
            for i in 0..3 {
                let v = if j < 3 { self.p0[(i, j)] } else { 0.0 };
                self.p[(i, j)] = v;
                self.p[(j, i)] = v;
            }
        }
        self.pxs = [MatN3::zeros(); MAX_CHANNELS];
        self.pss = [[Matrix3::zeros(); MAX_CHANNELS]; MAX_CHANNELS];
        self.s = [Vector3::zeros(); MAX_CHANNELS];
        self.count = [0; MAX_CHANNELS];
        self.locked_out = [0; MAX_CHANNELS];
        self.reinit_total += 1;
        self.last_reinit_s = self.t;
    }

    /// True once the filter has a state.
    pub fn is_initialised(&self) -> bool {
        self.initialised
    }
    /// End of the open update window, s (infinite before initialisation).
    pub fn window_end(&self) -> f64 {
        self.window_end
    }
    /// Tracker samples rejected by the innovation gate so far.
    pub fn rejected_samples(&self) -> u64 {
        self.rejected_total
    }
    /// Times the filter re-initialised from a tracker sample after the gate
    /// had locked it out.
    pub fn reinitialisations(&self) -> u64 {
        self.reinit_total
    }
    /// Time of the last re-initialisation, s (NaN: none).
    pub fn last_reinitialisation_s(&self) -> f64 {
        self.last_reinit_s
    }

    /// Attitude estimate `q̂ = q_eci_from_body`.
    pub fn attitude(&self) -> UnitQuaternion<f64> {
        self.q
    }
    /// Gyro bias estimate, rad/s.
    pub fn bias(&self) -> Vector3<f64> {
        self.b
    }
    /// Estimates of the states after the six, at their layout indices
    /// (entries below 6 and from `n_states` on are zero).
    pub fn calibration(&self) -> &ExtendedVector {
        &self.cal
    }
    /// [`ExtendedFilter::calibration`] before the last update.
    pub fn prior_calibration(&self) -> &ExtendedVector {
        &self.cal_prior
    }
    /// The estimated `Ŝ + M̂` (zero when the gyro block is not carried).
    pub fn scale_misalignment(&self) -> Matrix3<f64> {
        self.gyro_cols.map_or(Matrix3::zeros(), |g| {
            scale_misalignment(&self.cal.as_slice()[g..g + 9])
        })
    }
    /// Error covariance (as of the last tracker sample or update).
    pub fn covariance(&self) -> &ExtendedMatrix {
        &self.p
    }
    /// The covariance before the last update.
    pub fn prior_covariance(&self) -> &ExtendedMatrix {
        &self.p_prior
    }
    /// Filter states in use (6 plus the carried ones).
    pub fn n_states(&self) -> usize {
        self.n_states
    }
    /// The first state of channel `k`'s tracker block, when carried.
    pub fn tracker_cols(&self, k: usize) -> Option<usize> {
        self.tracker_cols.get(k).copied().flatten()
    }
    /// The first state of the gyro block, when carried.
    pub fn gyro_cols(&self) -> Option<usize> {
        self.gyro_cols
    }
    /// Time of the attitude estimate, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    #[inline]
    fn advance_attitude(&mut self, t_target: f64, omega_meas: &Vector3<f64>) {
        let dt = t_target - self.t;
        if dt > 0.0 {
            let w = self.gyro_inverse * (omega_meas - self.b);
            self.q = propagate_attitude(&self.q, &w, dt);
            self.omega_int += w * dt;
            self.t = t_target;
        }
    }

    /// Brings `P` and `P_xs` to the attitude time: only the attitude rows
    /// of `Φ` differ from the identity, `F = [Φ11 Φ12 … Φ12·D(ω̂) …]`, so
    /// `P ← ΦPΦᵀ + Qd` is `P[0:3,:] = F P` (and its transpose), `P[0:3,0:3]
    /// = F P Fᵀ`, plus `Qd` on the six.
    fn propagate_covariance(&mut self) {
        let dt = self.t - self.t_cov;
        if dt <= 0.0 {
            return;
        }
        let w = self.omega_int / dt;
        let phi = transition(&w, dt);
        let qd = process_noise(&w, dt, self.arw, self.rrw);
        let mut f = SMatrix::<f64, 3, N>::zeros();
        f.fixed_view_mut::<3, 6>(0, 0)
            .copy_from(&phi.fixed_view::<3, 6>(0, 0));
        if let Some(g) = self.gyro_cols {
            let f12: Matrix3<f64> = phi.fixed_view::<3, 3>(0, 3).into_owned();
            f.fixed_view_mut::<3, 9>(0, g)
                .copy_from(&(f12 * coupling(&w)));
        }
        let top = f * self.p;
        let mut tl = top * f.transpose();
        tl = 0.5 * (tl + tl.transpose());
        for j in 3..N {
            for i in 0..3 {
                self.p[(i, j)] = top[(i, j)];
                self.p[(j, i)] = top[(i, j)];
            }
        }
        self.p.fixed_view_mut::<3, 3>(0, 0).copy_from(&tl);
        let mut six: nalgebra::Matrix6<f64> = self.p.fixed_view::<6, 6>(0, 0) + qd;
        six = 0.5 * (six + six.transpose());
        self.p.fixed_view_mut::<6, 6>(0, 0).copy_from(&six);
        for x in self.pxs[..self.n_channels].iter_mut() {
            let t = f * *x;
            x.fixed_view_mut::<3, 3>(0, 0).copy_from(&t);
        }
        self.t_cov = self.t;
        self.omega_int = Vector3::zeros();
    }

    fn check_time(&self, t_s: f64) -> Result<(), FilterError> {
        check_time(self.t, self.t_tol, t_s)
    }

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

    /// A gyro sample (as [`Filter::feed_gyro`]).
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
        let report = self.close_windows_before(t_s, omega_meas_body)?;
        self.advance_attitude(t_s, omega_meas_body);
        if !self.q.w.is_finite() {
            return Err(FilterError::NonFinite { t_s });
        }
        self.omega_meas_last = *omega_meas_body;
        Ok(report)
    }

    /// A tracker sample of channel `channel` (as [`Filter::feed_tracker`]).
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
            self.initialise(t_s, qm * q_bt.inverse());
            return Ok(None);
        }
        self.check_time(t_s)?;
        let w = self.omega_meas_last;
        let report = self.close_windows_before(t_s, &w)?;
        self.advance_attitude(t_s, &w);
        self.propagate_covariance();
        let dq = if self.identity_mount[channel] {
            self.q.inverse() * qm
        } else {
            self.q.inverse() * qm * q_bt.inverse()
        };
        // The estimated tracker bias, body axes.
        let c_beta = self.tracker_cols[channel].map_or(Vector3::zeros(), |b| {
            self.dcm_body_from_tracker[channel] * self.cal.fixed_rows::<3>(b)
        });
        if self.locked_out[channel] >= REINIT_AFTER_WINDOWS {
            self.reinitialise(qm * q_bt.inverse() * small_rotation(&(-c_beta)));
            return Ok(report);
        }
        let r = small_angle_vector(&dq) - c_beta;
        if let Some(gate_sq) = self.gate_sq {
            let (_, hph) = self.pht_hph(channel);
            let d2 = (hph + self.r_gate[channel])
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

    /// `P Hᵀ` and `H P Hᵀ` of channel `k`.
    #[inline]
    fn pht_hph(&self, k: usize) -> (MatN3, Matrix3<f64>) {
        let mut pht: MatN3 = self.p.fixed_view::<N, 3>(0, 0).into_owned();
        if let Some(b) = self.tracker_cols[k] {
            pht += self.p.fixed_view::<N, 3>(0, b) * self.dcm_body_from_tracker[k].transpose();
        }
        let hph = self.h_times(k, &pht);
        (pht, hph)
    }

    /// `H X` for an `N×3` block `X`: `X[0:3] + C X[b:b+3]`.
    #[inline]
    fn h_times(&self, k: usize, x: &MatN3) -> Matrix3<f64> {
        let mut m: Matrix3<f64> = x.fixed_view::<3, 3>(0, 0).into_owned();
        if let Some(b) = self.tracker_cols[k] {
            m += self.dcm_body_from_tracker[k] * x.fixed_view::<3, 3>(b, 0);
        }
        m
    }

    fn accumulate(&mut self, k: usize, r: &Vector3<f64>) {
        for j in 0..self.n_channels {
            if j != k && self.count[j] > 0 {
                let h = self.h_times(k, &self.pxs[j]);
                self.pss[k][j] += h;
                self.pss[j][k] = self.pss[k][j].transpose();
            }
        }
        let (pht, hph) = self.pht_hph(k);
        let hk = self.h_times(k, &self.pxs[k]);
        let kk = self.pss[k][k] + hk + hk.transpose() + hph + self.r_body[k];
        self.pss[k][k] = 0.5 * (kk + kk.transpose());
        self.pxs[k] += pht;
        self.s[k] += r;
        self.count[k] += 1;
    }

    /// Closes the windows that end at or before `t_s` and extrapolates the
    /// attitude to `t_s` (as [`Filter::advance`]).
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
        self.cal_prior = self.cal;
        let mut correction = Vector6::zeros();
        if used.iter().any(|u| *u) {
            let blocks = update::WindowBlocks {
                pxx: &self.p,
                pxs: &self.pxs,
                pss: &self.pss,
                s: &self.s,
                active: &used,
                zero_rows: &self.consider,
            };
            let (p, dx) = update::gain_update(&blocks, self.n_channels)
                .ok_or(FilterError::NotPositiveDefinite { t_s: t_we })?;
            self.p = p;
            correction = dx.fixed_rows::<6>(0).into_owned();
            fold(&mut self.q, &mut self.b, &correction);
            for i in 6..self.n_states {
                self.cal[i] += dx[i];
            }
            if let Some(g) = self.gyro_cols {
                let u = scale_misalignment(&self.cal.as_slice()[g..g + 9]);
                self.gyro_inverse = (Matrix3::identity() + u)
                    .try_inverse()
                    .filter(|m| m.iter().all(|v| v.is_finite()))
                    .ok_or(FilterError::NonFinite { t_s: t_we })?;
            }
        }
        // The six stay positive definite; every variance non-negative (an
        // ignored half of the gyro block has zero variance).
        if self
            .p
            .fixed_view::<6, 6>(0, 0)
            .into_owned()
            .cholesky()
            .is_none()
            || (0..self.n_states).any(|i| self.p[(i, i)].is_nan() || self.p[(i, i)] < 0.0)
        {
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

/// `εᵀP⁻¹ε` over the states with positive variance among the first `n`
/// (NaN when that block is not positive definite); the others' errors are
/// not counted. Also returns how many states counted.
pub fn nees_extended(e: &ExtendedVector, p: &ExtendedMatrix, n: usize) -> (f64, usize) {
    let mut m = ExtendedMatrix::identity();
    let mut v = ExtendedVector::zeros();
    let mut dof = 0;
    for i in 0..n.min(N) {
        if p[(i, i)] > 0.0 {
            dof += 1;
            v[i] = e[i];
            for j in 0..n.min(N) {
                if p[(j, j)] > 0.0 {
                    m[(i, j)] = p[(i, j)];
                }
            }
        }
    }
    let d = m.cholesky().map_or(f64::NAN, |c| c.solve(&v).dot(&v));
    (d, dof)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::covariance::{CarriedState, StateUnit};
    use crate::filter::rotation_step;
    use crate::sensors::{GyroModel, TrackerNoise};
    use crate::units::arcsec_to_rad;

    fn base() -> FilterConfig {
        FilterConfig {
            gyro: GyroModel::farrenkopf(1e-6, 1e-8, 1e-5, 0.25),
            channels: vec![(
                Matrix3::identity(),
                TrackerNoise {
                    sample_period_s: 0.5,
                    nea_cross_rad: arcsec_to_rad(5.0),
                    nea_about_boresight_rad: arcsec_to_rad(5.0),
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

    fn gyro_layout(choice: StateChoice, sigma: f64) -> CarriedLayout {
        let states = (0..9)
            .map(|i| CarriedState {
                name: format!("u{i}"),
                choice,
                unit: StateUnit::Ratio,
                prior_variance: sigma * sigma,
            })
            .collect();
        CarriedLayout {
            n_states: 15,
            tracker_cols: vec![None],
            gyro_cols: Some(6),
            states,
        }
    }

    #[test]
    fn with_no_carried_state_it_is_the_six_state_filter() {
        // The same inputs into both filters: the same estimates and
        // covariance to rounding (the extended one propagates in its own
        // block form, so not to the bit).
        let cfg = ExtendedConfig {
            base: base(),
            layout: CarriedLayout {
                n_states: 6,
                tracker_cols: vec![None],
                gyro_cols: None,
                states: Vec::new(),
            },
        };
        let q0 = UnitQuaternion::from_euler_angles(0.2, 0.5, -0.7);
        let mut a = Filter::with_state(&cfg.base, 0.0, q0, Vector3::zeros()).unwrap();
        let mut e = ExtendedFilter::with_state(&cfg, 0.0, q0, Vector3::zeros()).unwrap();
        let w = Vector3::new(0.01, -0.02, 0.005);
        let bias = Vector3::new(1e-5, -2e-5, 3e-6);
        for g in 1..=2400 {
            let t = g as f64 * 0.25;
            a.feed_gyro(t, &(w + bias)).unwrap();
            e.feed_gyro(t, &(w + bias)).unwrap();
            if g % 2 == 0 {
                let truth = q0 * rotation_step(&w, t);
                a.feed_tracker(t, 0, &truth).unwrap();
                e.feed_tracker(t, 0, &truth).unwrap();
            }
            a.advance(t).unwrap();
            e.advance(t).unwrap();
        }
        assert!(a.attitude().angle_to(&e.attitude()) < 1e-13);
        assert!((a.bias() - e.bias()).norm() < 1e-15);
        let pa = a.covariance();
        let pe = e.covariance().fixed_view::<6, 6>(0, 0).into_owned();
        for i in 0..6 {
            for j in 0..6 {
                let s = (pa[(i, i)] * pa[(j, j)]).sqrt();
                assert!(((pa[(i, j)] - pe[(i, j)]) / s).abs() < 1e-10, "{i} {j}");
            }
        }
    }

    #[test]
    fn start_up_gate_and_re_initialisation_are_the_six_state_filters() {
        // Without carried states the extended filter started from the
        // first tracker sample is the six-state one: the same stream (at
        // rest, a flipped sample at 12.5 s, a 0.1 rad/s gyro glitch at 25 s
        // that locks the 8σ gate out) gives the same rejections, the same
        // re-initialisation and the same estimate.
        let q = UnitQuaternion::from_euler_angles(0.4, -0.2, 1.0);
        let flipped = q * UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0);
        let mut cfg = ExtendedConfig {
            base: base(),
            layout: CarriedLayout {
                n_states: 6,
                tracker_cols: vec![None],
                gyro_cols: None,
                states: Vec::new(),
            },
        };
        cfg.base.innovation_gate_sigma = Some(8.0);
        let mut a = Filter::new(&cfg.base).unwrap();
        let mut e = ExtendedFilter::new(&cfg).unwrap();
        assert!(!e.is_initialised() && e.advance(0.0).unwrap().is_none());
        let (mut ra, mut re) = (Vec::new(), Vec::new());
        for g in 1..=480 {
            let t = 0.25 * g as f64;
            let w = if g == 100 {
                Vector3::new(0.1, 0.0, 0.0)
            } else {
                Vector3::zeros()
            };
            ra.extend(a.feed_gyro(t, &w).unwrap());
            re.extend(e.feed_gyro(t, &w).unwrap());
            if g % 2 == 0 {
                let m = if g == 50 { flipped } else { q };
                ra.extend(a.feed_tracker(t, 0, &m).unwrap());
                re.extend(e.feed_tracker(t, 0, &m).unwrap());
            }
            ra.extend(a.advance(t).unwrap());
            re.extend(e.advance(t).unwrap());
        }
        assert!(e.is_initialised());
        assert_eq!(ra.len(), re.len());
        for (x, y) in ra.iter().zip(&re) {
            assert_eq!((x.t_s, x.used, x.rejected), (y.t_s, y.used, y.rejected));
        }
        assert!(a.rejected_samples() > 20);
        assert_eq!(a.rejected_samples(), e.rejected_samples());
        assert_eq!((a.reinitialisations(), e.reinitialisations()), (1, 1));
        assert_eq!(a.last_reinitialisation_s(), e.last_reinitialisation_s());
        assert!(a.attitude().angle_to(&e.attitude()) < 1e-12);
        assert!((a.bias() - e.bias()).norm() < 1e-15);
    }

    #[test]
    fn re_initialisation_keeps_the_calibration_states() {
        // Carried gyro states: the glitch re-initialises the attitude, its
        // covariance back to P0's with every cross term cleared, while the
        // calibration covariance is kept.
        let mut cfg = ExtendedConfig {
            base: base(),
            layout: gyro_layout(StateChoice::Estimate, 1e-3),
        };
        cfg.base.innovation_gate_sigma = Some(8.0);
        let q = UnitQuaternion::identity();
        let mut f = ExtendedFilter::new(&cfg).unwrap();
        let (mut before, mut checked) = (None, false);
        for g in 0..=480 {
            let t = 0.25 * g as f64;
            let w = if g == 100 {
                Vector3::new(0.1, 0.0, 0.0)
            } else {
                Vector3::zeros()
            };
            f.feed_gyro(t, &w).unwrap();
            if g % 2 == 0 {
                if f.reinitialisations() == 0 {
                    before = Some(*f.covariance());
                }
                f.feed_tracker(t, 0, &q).unwrap();
                if f.reinitialisations() == 1 && f.last_reinitialisation_s() == t {
                    let p = f.covariance();
                    let b = before.unwrap();
                    assert_eq!(p[(0, 0)], cfg.initial_covariance()[(0, 0)]);
                    assert!((3..N).all(|j| p[(0, j)] == 0.0 && p[(j, 0)] == 0.0));
                    assert_eq!(p[(8, 8)], b[(8, 8)]);
                    assert_eq!(p[(4, 10)], b[(4, 10)]);
                    checked = true;
                }
            }
            f.advance(t).unwrap();
        }
        assert!(checked);
        assert_eq!(f.reinitialisations(), 1);
        assert!(f.attitude().angle() < arcsec_to_rad(10.0));
    }

    #[test]
    fn noise_free_slews_recover_scale_factor_and_misalignment() {
        // A perfect gyro with scale factor and misalignment of 500 ppm /
        // 100 µrad and a perfect tracker; the body slews about each axis in
        // turn. The estimated Û converges to the truth's S + M; with the
        // same run considered, Û stays zero.
        let truth_sm = Matrix3::new(5e-4, 1e-4, -2e-4, 3e-4, -4e-4, 1.5e-4, -1e-4, 2e-4, 2e-4);
        let run = |choice: StateChoice| {
            let cfg = ExtendedConfig {
                base: base(),
                layout: gyro_layout(choice, 1e-3),
            };
            let q0 = UnitQuaternion::identity();
            let mut f = ExtendedFilter::with_state(&cfg, 0.0, q0, Vector3::zeros()).unwrap();
            let mut q = q0;
            for g in 1..=(4 * 3000) {
                let t = g as f64 * 0.25;
                let phase = ((t / 200.0) as usize) % 4;
                let w = match phase {
                    0 => Vector3::new(0.02, 0.0, 0.0),
                    1 => Vector3::new(0.0, 0.02, 0.0),
                    2 => Vector3::new(0.0, 0.0, 0.02),
                    _ => Vector3::new(0.01, -0.01, 0.01),
                };
                q *= rotation_step(&w, 0.25);
                f.feed_gyro(t, &(w + truth_sm * w)).unwrap();
                if g % 2 == 0 {
                    f.feed_tracker(t, 0, &q).unwrap();
                }
                f.advance(t).unwrap();
            }
            (f, q)
        };
        let (f, q) = run(StateChoice::Estimate);
        let err = (f.scale_misalignment() - truth_sm).abs().max();
        assert!(err < 2e-6, "S + M error {err:e}");
        assert!(f.attitude().angle_to(&q) < arcsec_to_rad(0.05));
        let (c, _) = run(StateChoice::Consider);
        assert_eq!(c.scale_misalignment(), Matrix3::zeros());
        // Considered: the prior variance is kept (the states are never
        // corrected, and constants).
        for i in 6..15 {
            assert!((c.covariance()[(i, i)] - 1e-6).abs() < 1e-18);
        }
        assert!(f.covariance()[(6, 6)] < 1e-2 * 1e-6);
    }
}
