//! The flight MEKF with channel kinds: star trackers and two-axis direction
//! sensors (Earth horizon sensors and fine sun sensors, the KOMPSAT
//! baseline) in one filter, on the same 6-state error `x = [φ, Δb]`, gyro
//! propagation, window grid and update as [`super::Filter`]. It is the
//! filter the covariance engine's mixed setups describe
//! ([`crate::covariance::two_axis`]: `TwoAxisSetup.base.channels` are its
//! tracker channels, `TwoAxisSetup.channels` its two-axis ones).
//! [`super::Filter`] stays the tracker-only fast path with the real-data
//! features (initialisation from a sample, innovation gate,
//! re-initialisation); with tracker channels only, this filter gives its
//! numbers to rounding.
//!
//! # Measurements
//!
//! A **tracker** channel k (mounting `C_bt`, noise `R` in tracker axes)
//! reports `q_meas = q_eci_from_tracker`; its 3-row residual is formed as
//! [`super::Filter::feed_tracker`] forms it, `r = 2·vec(q̂* ⊗ q_meas ⊗
//! q_body_from_tracker*) ≈ φ + C_bt(β + ν)`, `H = [I 0]`, `R_k = C R Cᵀ`
//! in body axes.
//!
//! A **two-axis** channel k is a [`TwoAxisSensor`] (mounting `C_bs`, field
//! of view) that reports the tangent angles `z = [α, β]` of a reference
//! direction (the Sun, or the nadir for an Earth sensor whose output is
//! roll and pitch) in its own axes. The caller gives the reference
//! direction in the filter's inertial frame, `v_eci` (from the ephemeris or
//! the orbit). The filter predicts `v̂_body = R(q̂)ᵀ v_eci` and `ẑ =
//! tangent_angles(C_bsᵀ v̂_body)`; the residual is
//!
//! ```text
//! r = z − ẑ ≈ H φ + ν,   H = J C_sb [v̂_body×]   (sensors::two_axis)
//! ```
//!
//! with `ν ~ N(0, diag(σα², σβ²))`. `H` is evaluated at the estimate, the
//! covariance engine's at the nominal direction; they differ by the
//! attitude error, a second-order effect.
//!
//! # Window and update
//!
//! As the tracker filter's, with 3-row (tracker) and 2-row (two-axis)
//! blocks: residuals are summed per channel over the update window, with
//! the exact augmented covariance of `[x; s]` (at a sample of channel k,
//! `P_ss,kk += H P_xs,k + (H P_xs,k)ᵀ + H P_φφ Hᵀ + R`, `P_ss,kj += H
//! P_xs,j` for every other channel j with samples, of either kind, `P_xs,k
//! += P_x,φ Hᵀ`; between samples `P ← ΦPΦᵀ + Qd`, `P_xs ← ΦP_xs` at the
//! mean `ω̂`), and at the window end over the channels that qualify (at
//! least one sample; under [`PartialWindowPolicy::Skip`] every sample of a
//! full window, the count compared with `round(T_update / T_sample)`): `K =
//! P_xs P_ss⁻¹`, `δx = K s`, `P ← [I −K] Y [I −K]ᵀ` (the Joseph-equivalent
//! form, symmetrised, checked by Cholesky), then the reset of
//! [`super::Filter`]. A window closes when a later gyro or measurement
//! sample arrives or at [`TwoAxisFilter::advance`]. A channel without
//! samples (an outage, eclipse, the reference outside the field of view)
//! simply has none: the filter is told nothing about it.
//!
//! A two-axis sample whose predicted direction lies behind the sensor
//! (`ẑ` undefined) is not used and is counted
//! ([`TwoAxisFilter::discarded_samples`]). No innovation gate.
//!
//! The stacked residual has the two-axis rows first (`2k`), then the
//! trackers' (`8 + 3k`). With a tracker the covariance is propagated with
//! [`super::Filter`]'s block-structured step; without one, with the full
//! products `ΦPΦᵀ` and the gain on the eight two-axis rows alone (the
//! two-axis filter's numbers before the trackers joined, bit for bit). Fixed-size arrays for up to [`MAX_CHANNELS`]
//! trackers and [`MAX_TWO_AXIS_CHANNELS`] two-axis channels; no allocation
//! after construction.

use nalgebra::{
    Matrix2, Matrix2x6, Matrix3, Matrix6, Matrix6x2, SMatrix, SVector, UnitQuaternion, Vector2,
    Vector3, Vector6,
};

use super::propagate::propagate_state_covariance;
use super::{
    check_time, checked_measurement, propagate_attitude, reset, small_angle_vector,
    tracker_channel, FilterError, MAX_CHANNELS,
};
use crate::covariance::discrete::{process_noise, transition};
use crate::covariance::two_axis::TwoAxisSetup;
use crate::covariance::PartialWindowPolicy;
use crate::sensors::two_axis::{tangent_angles, TwoAxisSensor};
use crate::sensors::{GyroModel, TrackerNoise};

/// The largest number of two-axis channels a [`TwoAxisFilter`] takes.
pub const MAX_TWO_AXIS_CHANNELS: usize = 4;

/// Rows of the two-axis part of the stacked window residual.
const M: usize = 2 * MAX_TWO_AXIS_CHANNELS;

/// Rows of the whole stacked residual: two-axis rows, then tracker rows.
const MT: usize = M + 3 * MAX_CHANNELS;

/// One two-axis channel of the filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoAxisFilterChannel {
    /// Mounting and field of view.
    pub sensor: TwoAxisSensor,
    /// White noise 1σ of `[α, β]`, rad.
    pub noise_sigma_rad: [f64; 2],
    /// Sample period, s.
    pub sample_period_s: f64,
}

/// Configuration of a [`ChannelFilter`] (SI, 1σ).
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelFilterConfig {
    /// Gyro model (the filter's ARW/RRW and initial bias σ are used).
    pub gyro: GyroModel,
    /// Tracker channels: mounting (tracker axes to body axes) and noise,
    /// as [`super::FilterConfig::channels`] (the bias is not estimated).
    pub trackers: Vec<(Matrix3<f64>, TrackerNoise)>,
    /// The two-axis channels.
    pub channels: Vec<TwoAxisFilterChannel>,
    /// Update interval, s.
    pub update_interval_s: f64,
    /// Windows in which a channel misses samples.
    pub partial_windows: PartialWindowPolicy,
    /// Initial attitude σ per axis, rad.
    pub initial_attitude_sigma_rad: f64,
    /// Allowed `| |q| − 1 |` of a tracker quaternion (it is then renormalised).
    pub quaternion_norm_tolerance: f64,
    /// Times closer than this are the same instant, s.
    pub time_tolerance_s: f64,
}

/// The configuration's former name (two-axis channels only, before the
/// trackers joined).
pub type TwoAxisFilterConfig = ChannelFilterConfig;

impl ChannelFilterConfig {
    /// The filter of a covariance case: its gyro, tracker channels
    /// (`setup.base.channels`), two-axis channels, update interval, window
    /// policy and initial attitude σ.
    pub fn from_setup(setup: &TwoAxisSetup) -> Self {
        let base = &setup.base;
        Self {
            gyro: base.gyro,
            trackers: base
                .channels
                .iter()
                .map(|c| (c.dcm_body_from_sensor, c.noise))
                .collect(),
            channels: setup
                .channels
                .iter()
                .map(|c| TwoAxisFilterChannel {
                    sensor: c.sensor,
                    noise_sigma_rad: c.noise_sigma_rad,
                    sample_period_s: c.sample_period_s,
                })
                .collect(),
            update_interval_s: base.update_interval_s,
            partial_windows: base.partial_windows,
            initial_attitude_sigma_rad: base.initial_attitude_sigma_rad,
            quaternion_norm_tolerance: 1e-6,
            time_tolerance_s: 1e-6,
        }
    }

    /// The initial covariance `diag(σ_att², σ_att², σ_att², σ_b0², σ_b0², σ_b0²)`.
    pub fn initial_covariance(&self) -> Matrix6<f64> {
        super::six_state_initial_covariance(self.initial_attitude_sigma_rad, &self.gyro)
    }
}

/// What one update of a [`ChannelFilter`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoAxisUpdate {
    /// The window end (update epoch), s.
    pub t_s: f64,
    /// Two-axis channels used in the update.
    pub used: [bool; MAX_TWO_AXIS_CHANNELS],
    /// Samples received per two-axis channel in the window.
    pub samples: [u32; MAX_TWO_AXIS_CHANNELS],
    /// Tracker channels used in the update.
    pub tracker_used: [bool; MAX_CHANNELS],
    /// Samples received per tracker channel in the window.
    pub tracker_samples: [u32; MAX_CHANNELS],
    /// The correction `δx = [δφ, δb]` folded into the state (zero if none).
    pub correction: Vector6<f64>,
    /// Attitude before the update.
    pub attitude_prior: UnitQuaternion<f64>,
    /// Bias before the update.
    pub bias_prior: Vector3<f64>,
}

impl TwoAxisUpdate {
    /// True when at least one channel (of either kind) was used.
    pub fn updated(&self) -> bool {
        self.used.iter().chain(&self.tracker_used).any(|u| *u)
    }
}

/// Where a channel's rows sit in the stacked residual.
#[derive(Debug, Clone, Copy)]
enum Kind {
    /// Two-axis channel `k`: rows `2k..2k+2`.
    TwoAxis(usize),
    /// Tracker channel `k`: rows `8+3k..8+3k+3`.
    Tracker(usize),
}

impl Kind {
    #[inline]
    fn offset(self) -> usize {
        match self {
            Kind::TwoAxis(k) => 2 * k,
            Kind::Tracker(k) => M + 3 * k,
        }
    }
}

/// The MEKF on gyros, star trackers and two-axis direction sensors
/// (module docs).
#[derive(Debug, Clone)]
pub struct ChannelFilter {
    n: usize,
    sensors: [Option<TwoAxisSensor>; MAX_TWO_AXIS_CHANNELS],
    r: [Matrix2<f64>; MAX_TWO_AXIS_CHANNELS],
    expected: [u32; MAX_TWO_AXIS_CHANNELS],
    n_trackers: usize,
    q_body_from_tracker: [UnitQuaternion<f64>; MAX_CHANNELS],
    identity_mount: [bool; MAX_CHANNELS],
    r_body: [Matrix3<f64>; MAX_CHANNELS],
    tracker_expected: [u32; MAX_CHANNELS],
    q_tol: f64,
    update_interval_s: f64,
    policy: PartialWindowPolicy,
    arw: f64,
    rrw: f64,
    t_tol: f64,
    t: f64,
    q: UnitQuaternion<f64>,
    b: Vector3<f64>,
    p: Matrix6<f64>,
    p_prior: Matrix6<f64>,
    omega_meas_last: Vector3<f64>,
    t_cov: f64,
    omega_int: Vector3<f64>,
    grid_t0: f64,
    window_index: u64,
    window_end: f64,
    /// `P_xs` of the stacked residual (two-axis columns, then trackers').
    pxs: SMatrix<f64, 6, MT>,
    /// `P_ss` of the stacked residual.
    pss: SMatrix<f64, MT, MT>,
    s: SVector<f64, MT>,
    count: [u32; MAX_TWO_AXIS_CHANNELS],
    tracker_count: [u32; MAX_CHANNELS],
    discarded: u64,
}

/// The filter's former name (two-axis channels only, before the trackers
/// joined).
pub type TwoAxisFilter = ChannelFilter;

impl ChannelFilter {
    /// A filter initialised at `t0_s` with attitude `q0`, bias `b0` and the
    /// configuration's `P0`; its window grid starts at `t0_s`.
    pub fn with_state(
        config: &ChannelFilterConfig,
        t0_s: f64,
        q0: UnitQuaternion<f64>,
        b0: Vector3<f64>,
    ) -> Result<Self, FilterError> {
        let n = config.channels.len();
        let nt = config.trackers.len();
        let bad = |m: String| Err(FilterError::Config(m));
        if n > MAX_TWO_AXIS_CHANNELS || nt > MAX_CHANNELS || n + nt == 0 {
            return bad(format!(
                "{nt} tracker and {n} two-axis channels (1 to {MAX_CHANNELS} trackers and \
                 up to {MAX_TWO_AXIS_CHANNELS} two-axis channels, at least one channel)"
            ));
        }
        let t_up = config.update_interval_s;
        if !(t_up.is_finite() && t_up > 0.0) {
            return bad(format!("update interval {t_up} s"));
        }
        let g = &config.gyro;
        let (arw, rrw) = (g.filter_arw(), g.filter_rrw());
        if !(arw.is_finite() && arw >= 0.0 && rrw.is_finite() && rrw >= 0.0) {
            return bad(format!("gyro noise {arw}, {rrw}"));
        }
        for (name, v) in [
            ("initial attitude sigma", config.initial_attitude_sigma_rad),
            ("initial bias sigma", g.initial_bias_sigma_rad_per_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("{name} {v} (must be positive)"));
            }
        }
        let q_tol = config.quaternion_norm_tolerance;
        if !(q_tol.is_finite() && q_tol >= 0.0) {
            return bad(format!("quaternion norm tolerance {q_tol}"));
        }
        if !(t0_s.is_finite() && b0.iter().all(|v| v.is_finite())) {
            return Err(FilterError::NonFinite { t_s: t0_s });
        }
        let mut sensors = [None; MAX_TWO_AXIS_CHANNELS];
        let mut r = [Matrix2::zeros(); MAX_TWO_AXIS_CHANNELS];
        let mut expected = [0u32; MAX_TWO_AXIS_CHANNELS];
        for (k, c) in config.channels.iter().enumerate() {
            let per = c.sample_period_s;
            if !(per.is_finite() && per > 0.0 && per <= t_up * (1.0 + 1e-9)) {
                return bad(format!(
                    "two-axis channel {k}: sample period {per} s (must be in (0, {t_up}] s)"
                ));
            }
            let [sa, sb] = c.noise_sigma_rad;
            if !(sa.is_finite() && sa > 0.0 && sb.is_finite() && sb > 0.0) {
                return bad(format!(
                    "two-axis channel {k}: noise {sa}, {sb} rad (must be positive)"
                ));
            }
            sensors[k] = Some(c.sensor);
            r[k] = Matrix2::new(sa * sa, 0.0, 0.0, sb * sb);
            expected[k] = (t_up / per).round() as u32;
        }
        let mut q_bt = [UnitQuaternion::identity(); MAX_CHANNELS];
        let mut r_body = [Matrix3::zeros(); MAX_CHANNELS];
        let mut tracker_expected = [0u32; MAX_CHANNELS];
        for (k, (c, noise)) in config.trackers.iter().enumerate() {
            (q_bt[k], r_body[k], tracker_expected[k]) =
                tracker_channel("tracker channel", k, c, noise, t_up)?;
        }
        let p0 = config.initial_covariance();
        Ok(Self {
            n,
            sensors,
            r,
            expected,
            n_trackers: nt,
            q_body_from_tracker: q_bt,
            identity_mount: std::array::from_fn(|k| {
                k < nt && config.trackers[k].0 == Matrix3::identity()
            }),
            r_body,
            tracker_expected,
            q_tol,
            update_interval_s: t_up,
            policy: config.partial_windows,
            arw,
            rrw,
            t_tol: config.time_tolerance_s,
            t: t0_s,
            q: UnitQuaternion::new_normalize(q0.into_inner()),
            b: b0,
            p: p0,
            p_prior: p0,
            omega_meas_last: Vector3::zeros(),
            t_cov: t0_s,
            omega_int: Vector3::zeros(),
            grid_t0: t0_s,
            window_index: 0,
            window_end: t0_s + t_up,
            pxs: SMatrix::zeros(),
            pss: SMatrix::zeros(),
            s: SVector::zeros(),
            count: [0; MAX_TWO_AXIS_CHANNELS],
            tracker_count: [0; MAX_CHANNELS],
            discarded: 0,
        })
    }

    /// [`ChannelFilter::with_state`] with the covariance `p` instead of `P0`.
    pub fn with_state_covariance(
        config: &ChannelFilterConfig,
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

    /// Attitude estimate `q̂ = q_eci_from_body` at [`ChannelFilter::time`].
    pub fn attitude(&self) -> UnitQuaternion<f64> {
        self.q
    }
    /// Gyro bias estimate, rad/s.
    pub fn bias(&self) -> Vector3<f64> {
        self.b
    }
    /// Error covariance of `[φ, Δb]` as of the last sample or update.
    pub fn covariance(&self) -> &Matrix6<f64> {
        &self.p
    }
    /// The covariance before the last update (at its window end).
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
    /// Number of tracker channels.
    pub fn n_trackers(&self) -> usize {
        self.n_trackers
    }
    /// Number of two-axis channels.
    pub fn n_two_axis(&self) -> usize {
        self.n
    }
    /// Samples not used because the predicted direction was behind the sensor.
    pub fn discarded_samples(&self) -> u64 {
        self.discarded
    }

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

    /// The stacked columns in use: two-axis then tracker blocks.
    #[inline]
    fn blocks(&self) -> impl Iterator<Item = (Kind, usize)> {
        (0..self.n)
            .map(|k| (Kind::TwoAxis(k), 2))
            .chain((0..self.n_trackers).map(|k| (Kind::Tracker(k), 3)))
    }

    #[inline]
    fn propagate_covariance(&mut self) {
        let dt = self.t - self.t_cov;
        if dt > 0.0 {
            let w = self.omega_int / dt;
            if self.n_trackers == 0 {
                // The full products (the numbers of the two-axis filter
                // before the trackers joined).
                let phi = transition(&w, dt);
                let p = phi * self.p * phi.transpose() + process_noise(&w, dt, self.arw, self.rrw);
                self.p = 0.5 * (p + p.transpose());
                for k in 0..self.n {
                    let x = phi * self.pxs.fixed_view::<6, 2>(0, 2 * k);
                    self.pxs.fixed_view_mut::<6, 2>(0, 2 * k).copy_from(&x);
                }
            } else {
                // The tracker filter's block-structured step.
                let (f11, f12) =
                    propagate_state_covariance(&mut self.p, &w, dt, self.arw, self.rrw);
                for k in 0..self.n {
                    let o = 2 * k;
                    let top = f11 * self.pxs.fixed_view::<3, 2>(0, o)
                        + f12 * self.pxs.fixed_view::<3, 2>(3, o);
                    self.pxs.fixed_view_mut::<3, 2>(0, o).copy_from(&top);
                }
                for k in 0..self.n_trackers {
                    let o = M + 3 * k;
                    let top = f11 * self.pxs.fixed_view::<3, 3>(0, o)
                        + f12 * self.pxs.fixed_view::<3, 3>(3, o);
                    self.pxs.fixed_view_mut::<3, 3>(0, o).copy_from(&top);
                }
            }
            self.t_cov = self.t;
            self.omega_int = Vector3::zeros();
        }
    }

    fn close_windows_before(
        &mut self,
        t_s: f64,
        omega_meas: &Vector3<f64>,
    ) -> Result<Option<TwoAxisUpdate>, FilterError> {
        let mut report = None;
        while self.window_end < t_s - self.t_tol {
            let we = self.window_end;
            self.advance_attitude(we, omega_meas);
            report = Some(self.close_window()?);
        }
        Ok(report)
    }

    /// Brings the attitude to a measurement at `t_s` (closing the windows
    /// before it) and the covariance with it.
    fn advance_to_sample(&mut self, t_s: f64) -> Result<Option<TwoAxisUpdate>, FilterError> {
        check_time(self.t, self.t_tol, t_s)?;
        let w = self.omega_meas_last;
        let report = self.close_windows_before(t_s, &w)?;
        self.advance_attitude(t_s, &w);
        self.propagate_covariance();
        Ok(report)
    }

    /// A gyro sample: the average measured rate over the period ending at
    /// `t_s`, body axes, rad/s. Returns the update it closed, if any.
    pub fn feed_gyro(
        &mut self,
        t_s: f64,
        omega_meas_body: &Vector3<f64>,
    ) -> Result<Option<TwoAxisUpdate>, FilterError> {
        if !omega_meas_body.iter().all(|v| v.is_finite()) {
            return Err(FilterError::NonFinite { t_s });
        }
        check_time(self.t, self.t_tol, t_s)?;
        let report = self.close_windows_before(t_s, omega_meas_body)?;
        self.advance_attitude(t_s, omega_meas_body);
        if !self.q.w.is_finite() {
            return Err(FilterError::NonFinite { t_s });
        }
        self.omega_meas_last = *omega_meas_body;
        Ok(report)
    }

    /// A sample of tracker channel `channel`: `q_meas = q_eci_from_tracker`
    /// (checked and renormalised as [`super::Filter::feed_tracker`] does).
    /// Returns the update it closed, if any.
    pub fn feed_tracker(
        &mut self,
        t_s: f64,
        channel: usize,
        q_meas: &UnitQuaternion<f64>,
    ) -> Result<Option<TwoAxisUpdate>, FilterError> {
        if channel >= self.n_trackers {
            return Err(FilterError::UnknownChannel {
                channel,
                n: self.n_trackers,
            });
        }
        let qm = checked_measurement(t_s, q_meas, self.q_tol)?;
        let report = self.advance_to_sample(t_s)?;
        let dq = if self.identity_mount[channel] {
            self.q.inverse() * qm
        } else {
            self.q.inverse() * qm * self.q_body_from_tracker[channel].inverse()
        };
        let r = small_angle_vector(&dq);
        self.accumulate_tracker(channel, &r);
        Ok(report)
    }

    /// A sample of two-axis channel `channel` at `t_s`: the measured tangent
    /// angles `[α, β]` (rad) of the reference direction whose inertial
    /// direction is `ref_eci` (need not be unit). Returns the update it
    /// closed, if any.
    pub fn feed_direction(
        &mut self,
        t_s: f64,
        channel: usize,
        angles: &Vector2<f64>,
        ref_eci: &Vector3<f64>,
    ) -> Result<Option<TwoAxisUpdate>, FilterError> {
        let Some(sensor) = self.sensors.get(channel).copied().flatten() else {
            return Err(FilterError::UnknownChannel { channel, n: self.n });
        };
        if !(t_s.is_finite()
            && angles.iter().all(|v| v.is_finite())
            && ref_eci.iter().all(|v| v.is_finite())
            && ref_eci.norm_squared() > 0.0)
        {
            return Err(FilterError::NonFinite { t_s });
        }
        let report = self.advance_to_sample(t_s)?;
        let v_body = self.q.inverse() * ref_eci.normalize();
        let v_sensor = sensor.to_sensor(&v_body);
        if v_sensor.z <= 0.0 {
            self.discarded += 1;
            return Ok(report);
        }
        let [a, b] = tangent_angles(&v_sensor);
        let r = angles - Vector2::new(a, b);
        let h3 = sensor.sensitivity(&v_body);
        let mut h = Matrix2x6::zeros();
        h.fixed_view_mut::<2, 3>(0, 0).copy_from(&h3);
        self.accumulate(channel, &h, &r);
        Ok(report)
    }

    /// Whether block `kind` has samples in the open window.
    #[inline]
    fn has_samples(&self, kind: Kind) -> bool {
        match kind {
            Kind::TwoAxis(j) => self.count[j] > 0,
            Kind::Tracker(j) => self.tracker_count[j] > 0,
        }
    }

    /// A two-axis sample of channel `k` with the 2×6 sensitivity `h`.
    #[inline]
    fn accumulate(&mut self, k: usize, h: &Matrix2x6<f64>, r: &Vector2<f64>) {
        let ok = 2 * k;
        for (kind, rows) in self.blocks() {
            let oj = kind.offset();
            if oj == ok || !self.has_samples(kind) {
                continue;
            }
            // P_ss,kj += H P_xs,j (and its mirror).
            if rows == 2 {
                let c = h * self.pxs.fixed_view::<6, 2>(0, oj);
                let mut blk = self.pss.fixed_view_mut::<2, 2>(ok, oj);
                blk += c;
                let kj = blk.into_owned();
                self.pss
                    .fixed_view_mut::<2, 2>(oj, ok)
                    .copy_from(&kj.transpose());
            } else {
                let c = h * self.pxs.fixed_view::<6, 3>(0, oj);
                let mut blk = self.pss.fixed_view_mut::<2, 3>(ok, oj);
                blk += c;
                let kj = blk.into_owned();
                self.pss
                    .fixed_view_mut::<3, 2>(oj, ok)
                    .copy_from(&kj.transpose());
            }
        }
        let hk = h * self.pxs.fixed_view::<6, 2>(0, ok);
        let ph: Matrix6x2<f64> = self.p * h.transpose();
        let kk = self.pss.fixed_view::<2, 2>(ok, ok) + hk + hk.transpose() + h * ph + self.r[k];
        self.pss
            .fixed_view_mut::<2, 2>(ok, ok)
            .copy_from(&(0.5 * (kk + kk.transpose())));
        let mut x = self.pxs.fixed_view_mut::<6, 2>(0, ok);
        x += ph;
        let mut sk = self.s.fixed_rows_mut::<2>(ok);
        sk += r;
        self.count[k] += 1;
    }

    /// A tracker sample of channel `k` (`H = [I 0]`), as
    /// [`super::Filter`]'s accumulation.
    #[inline]
    fn accumulate_tracker(&mut self, k: usize, r: &Vector3<f64>) {
        let ok = M + 3 * k;
        for (kind, rows) in self.blocks() {
            let oj = kind.offset();
            if oj == ok || !self.has_samples(kind) {
                continue;
            }
            if rows == 2 {
                let c = self.pxs.fixed_view::<3, 2>(0, oj).into_owned();
                let mut blk = self.pss.fixed_view_mut::<3, 2>(ok, oj);
                blk += c;
                let kj = blk.into_owned();
                self.pss
                    .fixed_view_mut::<2, 3>(oj, ok)
                    .copy_from(&kj.transpose());
            } else {
                let c = self.pxs.fixed_view::<3, 3>(0, oj).into_owned();
                let mut blk = self.pss.fixed_view_mut::<3, 3>(ok, oj);
                blk += c;
                let kj = blk.into_owned();
                self.pss
                    .fixed_view_mut::<3, 3>(oj, ok)
                    .copy_from(&kj.transpose());
            }
        }
        let hk: Matrix3<f64> = self.pxs.fixed_view::<3, 3>(0, ok).into_owned();
        let pff: Matrix3<f64> = self.p.fixed_view::<3, 3>(0, 0).into_owned();
        let kk = self.pss.fixed_view::<3, 3>(ok, ok) + hk + hk.transpose() + pff + self.r_body[k];
        self.pss
            .fixed_view_mut::<3, 3>(ok, ok)
            .copy_from(&(0.5 * (kk + kk.transpose())));
        let mut x = self.pxs.fixed_view_mut::<6, 3>(0, ok);
        x += self.p.fixed_view::<6, 3>(0, 0);
        let mut sk = self.s.fixed_rows_mut::<3>(ok);
        sk += r;
        self.tracker_count[k] += 1;
    }

    /// Advances to `t_s`, closing every window that ends at or before it;
    /// returns the last update, if any.
    pub fn advance(&mut self, t_s: f64) -> Result<Option<TwoAxisUpdate>, FilterError> {
        check_time(self.t, self.t_tol, t_s)?;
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

    fn close_window(&mut self) -> Result<TwoAxisUpdate, FilterError> {
        let t_we = self.window_end;
        self.propagate_covariance();
        let qualifies = |c: u32, e: u32, policy: PartialWindowPolicy| {
            c > 0 && (policy == PartialWindowPolicy::UseValidSamples || c >= e)
        };
        let mut used = [false; MAX_TWO_AXIS_CHANNELS];
        for (k, u) in used.iter_mut().enumerate().take(self.n) {
            *u = qualifies(self.count[k], self.expected[k], self.policy);
        }
        let mut tracker_used = [false; MAX_CHANNELS];
        for (k, u) in tracker_used.iter_mut().enumerate().take(self.n_trackers) {
            *u = qualifies(self.tracker_count[k], self.tracker_expected[k], self.policy);
        }
        let attitude_prior = self.q;
        let bias_prior = self.b;
        self.p_prior = self.p;
        let mut correction = Vector6::zeros();
        if used.iter().chain(&tracker_used).any(|u| *u) {
            let step = if self.n_trackers == 0 {
                self.gain_update::<M>(&used, &tracker_used)
            } else {
                self.gain_update::<MT>(&used, &tracker_used)
            };
            let (p, dx) = step.ok_or(FilterError::NotPositiveDefinite { t_s: t_we })?;
            self.p = p;
            correction = dx;
            reset::fold(&mut self.q, &mut self.b, &dx);
        }
        if self.p.cholesky().is_none() {
            return Err(FilterError::NotPositiveDefinite { t_s: t_we });
        }
        let report = TwoAxisUpdate {
            t_s: t_we,
            used,
            samples: self.count,
            tracker_used,
            tracker_samples: self.tracker_count,
            correction,
            attitude_prior,
            bias_prior,
        };
        self.pxs = SMatrix::zeros();
        self.pss = SMatrix::zeros();
        self.s = SVector::zeros();
        self.count = [0; MAX_TWO_AXIS_CHANNELS];
        self.tracker_count = [0; MAX_CHANNELS];
        self.window_index += 1;
        self.window_end = self.grid_t0 + (self.window_index + 1) as f64 * self.update_interval_s;
        Ok(report)
    }

    /// `K = P_xs P_ss⁻¹` over the used channels (the others' blocks are the
    /// identity and their rows zero), `δx = K s`, `P − K P_xsᵀ − P_xs Kᵀ +
    /// K P_ss Kᵀ`, on the first `R` stacked rows (`R = 8`: the two-axis
    /// rows alone, when there is no tracker).
    fn gain_update<const R: usize>(
        &self,
        used: &[bool; MAX_TWO_AXIS_CHANNELS],
        tracker_used: &[bool; MAX_CHANNELS],
    ) -> Option<(Matrix6<f64>, Vector6<f64>)> {
        // Every block slot of the first R rows: (offset, rows, used).
        let mut slots = [(0usize, 0usize, false); MAX_TWO_AXIS_CHANNELS + MAX_CHANNELS];
        for (a, u) in used.iter().enumerate() {
            slots[a] = (2 * a, 2, *u);
        }
        for (k, u) in tracker_used.iter().enumerate() {
            slots[MAX_TWO_AXIS_CHANNELS + k] = (M + 3 * k, 3, *u);
        }
        let slots = slots.iter().filter(|(o, n, _)| o + n <= R);
        let mut xs = SMatrix::<f64, 6, R>::zeros();
        let mut ss = SMatrix::<f64, R, R>::zeros();
        let mut sv = SVector::<f64, R>::zeros();
        for &(oa, na, ua) in slots.clone() {
            if ua {
                xs.view_mut((0, oa), (6, na))
                    .copy_from(&self.pxs.view((0, oa), (6, na)));
                sv.rows_mut(oa, na).copy_from(&self.s.rows(oa, na));
                for &(ob, nb, ub) in slots.clone() {
                    if ub {
                        ss.view_mut((oa, ob), (na, nb))
                            .copy_from(&self.pss.view((oa, ob), (na, nb)));
                    }
                }
            } else {
                ss.view_mut((oa, oa), (na, na)).fill_with_identity();
            }
        }
        let chol = ss.cholesky()?;
        let k: SMatrix<f64, 6, R> = chol.solve(&xs.transpose()).transpose();
        let dx = k * sv;
        let kx = k * xs.transpose();
        let mut p = self.p - kx - kx.transpose() + (k * ss) * k.transpose();
        p = 0.5 * (p + p.transpose());
        Some((p, dx))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensors::two_axis::FieldOfView;
    use nalgebra::Rotation3;

    fn config() -> TwoAxisFilterConfig {
        TwoAxisFilterConfig {
            gyro: GyroModel::farrenkopf(1e-6, 1e-8, 1e-5, 0.25),
            trackers: vec![],
            channels: vec![TwoAxisFilterChannel {
                sensor: TwoAxisSensor {
                    dcm_body_from_sensor: Rotation3::identity(),
                    fov: FieldOfView::Cone {
                        half_angle_rad: 0.5,
                    },
                },
                noise_sigma_rad: [1e-4, 2e-4],
                sample_period_s: 1.0,
            }],
            update_interval_s: 10.0,
            partial_windows: PartialWindowPolicy::Skip,
            initial_attitude_sigma_rad: 1e-2,
            quaternion_norm_tolerance: 1e-6,
            time_tolerance_s: 1e-6,
        }
    }

    #[test]
    fn one_sample_update_is_the_kalman_update_of_the_two_angles() {
        // At zero rate, one sample of the boresight direction at t = 10 s
        // (the window end), with angles (a, b): the update is the textbook
        // Kalman update with H = [J[v×] 0] at v = ẑ (J = [I₂ 0]; the true
        // direction ẑ + ẑ×φ = (−φ_y, φ_x, 1), so α = −φ_y, β = φ_x),
        // P⁻ = P0 + Qd(10 s). With P⁻_φφ = p I and R = diag(rα, rβ):
        // δφ_y = −p/(p + rα)·a, δφ_x = p/(p + rβ)·b, δφ_z = 0.
        let mut f =
            TwoAxisFilter::with_state(&config(), 0.0, UnitQuaternion::identity(), Vector3::zeros())
                .unwrap();
        let mut c = config();
        c.partial_windows = PartialWindowPolicy::UseValidSamples;
        let mut f_valid =
            TwoAxisFilter::with_state(&c, 0.0, UnitQuaternion::identity(), Vector3::zeros())
                .unwrap();
        let (a, b) = (3e-4, -5e-4);
        for g in 1..=40 {
            let t = g as f64 * 0.25;
            f.feed_gyro(t, &Vector3::zeros()).unwrap();
            f_valid.feed_gyro(t, &Vector3::zeros()).unwrap();
        }
        let z = Vector2::new(a, b);
        f.feed_direction(10.0, 0, &z, &Vector3::z()).unwrap();
        f_valid.feed_direction(10.0, 0, &z, &Vector3::z()).unwrap();
        // Skip: one sample of ten is not a full window, no update.
        let r = f.advance(10.0).unwrap().unwrap();
        assert!(!r.updated() && r.samples[0] == 1);
        let r = f_valid.advance(10.0).unwrap().unwrap();
        assert!(r.updated());
        let pm = r.correction;
        let p = f_valid.prior_covariance()[(0, 0)];
        assert!((f_valid.prior_covariance()[(1, 1)] - p).abs() < 1e-18);
        let (ra, rb) = (1e-8, 4e-8);
        assert!((pm[1] + p / (p + ra) * a).abs() < 1e-12, "{pm}");
        assert!((pm[0] - p / (p + rb) * b).abs() < 1e-12, "{pm}");
        assert!(pm[2].abs() < 1e-15);
        // The posterior variances: p rα/(p + rα) for φ_y, p rβ/(p + rβ) for φ_x.
        let post = f_valid.covariance();
        assert!((post[(1, 1)] / (p * ra / (p + ra)) - 1.0).abs() < 1e-9);
        assert!((post[(0, 0)] / (p * rb / (p + rb)) - 1.0).abs() < 1e-9);
        assert!((post[(2, 2)] - p).abs() < 1e-15);
    }

    #[test]
    fn tracker_channels_are_checked_and_indexed_apart() {
        // A tracker beside the two-axis channel: its index space is its
        // own, a bad mounting is refused, and the first tracker sample at
        // the truth leaves the state there (zero residual).
        let mut c = config();
        let noise = TrackerNoise {
            sample_period_s: 0.5,
            nea_cross_rad: 1e-5,
            nea_about_boresight_rad: 1e-4,
            bias_rad: 0.0,
            bias_about_boresight_rad: 0.0,
        };
        c.trackers.push((Matrix3::identity(), noise));
        let q = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3);
        let mut f = ChannelFilter::with_state(&c, 0.0, q, Vector3::zeros()).unwrap();
        assert_eq!((f.n_trackers(), f.n_two_axis()), (1, 1));
        assert!(matches!(
            f.feed_tracker(0.5, 1, &q),
            Err(FilterError::UnknownChannel { channel: 1, n: 1 })
        ));
        f.feed_tracker(0.5, 0, &q).unwrap();
        assert!(f.attitude().angle_to(&q) < 1e-15);
        let mut bent = c.clone();
        bent.trackers[0].0 = Matrix3::identity() * 2.0;
        assert!(matches!(
            ChannelFilter::with_state(&bent, 0.0, q, Vector3::zeros()),
            Err(FilterError::Config(m)) if m.contains("tracker channel 0")
        ));
        // Trackers alone are a filter; no channel at all is not.
        c.channels.clear();
        assert!(ChannelFilter::with_state(&c, 0.0, q, Vector3::zeros()).is_ok());
        c.trackers.clear();
        assert!(ChannelFilter::with_state(&c, 0.0, q, Vector3::zeros()).is_err());
    }

    #[test]
    fn bad_channel_and_behind_the_sensor() {
        let mut f =
            TwoAxisFilter::with_state(&config(), 0.0, UnitQuaternion::identity(), Vector3::zeros())
                .unwrap();
        let z = Vector2::zeros();
        assert!(matches!(
            f.feed_direction(1.0, 1, &z, &Vector3::z()),
            Err(FilterError::UnknownChannel { channel: 1, n: 1 })
        ));
        assert!(matches!(
            f.feed_direction(1.0, 0, &z, &Vector3::zeros()),
            Err(FilterError::NonFinite { .. })
        ));
        f.feed_direction(1.0, 0, &z, &(-Vector3::z())).unwrap();
        assert_eq!(f.discarded_samples(), 1);
        let mut none = config();
        none.channels.clear();
        assert!(TwoAxisFilter::with_state(
            &none,
            0.0,
            UnitQuaternion::identity(),
            Vector3::zeros()
        )
        .is_err());
    }
}
