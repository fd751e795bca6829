//! [`Mekf`]: the one filter (see the parent module's notes).

use std::sync::Arc;

use nalgebra::{Matrix3, Rotation3, SMatrix, SVector, UnitQuaternion, Vector2, Vector3, Vector6};

use super::propagate::propagate_attitude;
use super::reset::{fold, small_angle_vector, small_rotation};
use super::{
    check_time, checked_measurement, scale_misalignment, state_index, update, Channel, Estimator,
    FilterError, MekfConfig, UpdateReport, MAX_CHANNELS, MAX_DIRECTION_CHANNELS,
    MAX_FILTER_CHANNELS, REINIT_AFTER_WINDOWS,
};
use crate::covariance::discrete::{gyro_coupling, process_noise, transition};
use crate::covariance::{CarriedLayout, PartialWindowPolicy, StateChoice};
use crate::sensors::two_axis::{tangent_angles, TwoAxisSensor};

const S: usize = MAX_FILTER_CHANNELS;

/// A channel as the filter holds it.
#[derive(Debug, Clone, Copy)]
enum Slot {
    /// Not configured.
    Unused,
    /// A tracker: `q_body_from_tracker`, its matrix, whether it is the
    /// identity, and its carried bias block's first state.
    Tracker {
        q_bt: UnitQuaternion<f64>,
        dcm: Matrix3<f64>,
        identity: bool,
        bias_cols: Option<usize>,
    },
    /// A direction sensor.
    Direction(TwoAxisSensor),
}

/// The multiplicative EKF on `N` error states (module notes of
/// [`crate::filter`]): `Mekf<6>` for the six, `Mekf<CARRIED_STATES>` for
/// a layout with carried calibration states.
#[derive(Debug, Clone)]
pub struct Mekf<const N: usize> {
    // Configuration, in fixed arrays.
    n_channels: usize,
    slots: [Slot; S],
    /// Noise covariance in body axes (a direction's third row and column zero).
    r_body: [Matrix3<f64>; S],
    /// The gate's residual covariance less `H P Hᵀ`: the noise, plus an
    /// uncarried tracker bias; a direction's third diagonal entry one.
    r_gate: [Matrix3<f64>; S],
    /// Direction channels (their third row padded in the gain step).
    pad: [bool; S],
    expected: [u32; S],
    gyro_cols: Option<usize>,
    n_states: usize,
    consider: [bool; N],
    update_interval_s: f64,
    policy: PartialWindowPolicy,
    arw: f64,
    rrw: f64,
    p0: SMatrix<f64, N, N>,
    b0: Vector3<f64>,
    q_tol: f64,
    t_tol: f64,
    gate_sq: Option<f64>,
    layout: Arc<CarriedLayout>,
    // Counters.
    rejected: [u32; S],
    rejected_total: u64,
    // Consecutive windows with all of a channel's samples rejected, and the
    // re-initialisations they caused.
    locked_out: [u32; S],
    reinit_total: u64,
    last_reinit_s: f64,
    discarded: u64,
    // State.
    initialised: bool,
    t: f64,
    q: UnitQuaternion<f64>,
    b: Vector3<f64>,
    /// Estimates of the states after the six (entries 0..6 unused, zero).
    cal: SVector<f64, N>,
    cal_prior: SVector<f64, N>,
    /// `(I + Û)⁻¹` (the identity without a gyro block).
    gyro_inverse: Matrix3<f64>,
    p: SMatrix<f64, N, N>,
    p_prior: SMatrix<f64, N, N>,
    omega_meas_last: Vector3<f64>,
    // Covariance propagation: time of P, and ∫ω̂ dt since then.
    t_cov: f64,
    omega_int: Vector3<f64>,
    // Window.
    grid_t0: f64,
    window_index: u64,
    window_end: f64,
    pxs: [SMatrix<f64, N, 3>; S],
    pss: [[Matrix3<f64>; S]; S],
    s: [Vector3<f64>; S],
    count: [u32; S],
}

/// A tracker channel's mounting `c` (tracker to body axes) and noise
/// checked against the update interval `t_up`: its `q_body_from_tracker`,
/// noise covariance in body axes `C R Cᵀ` and samples per full window.
fn tracker_channel(
    k: usize,
    c: &Matrix3<f64>,
    noise: &crate::sensors::TrackerNoise,
    t_up: f64,
) -> Result<(UnitQuaternion<f64>, Matrix3<f64>, u32), FilterError> {
    let bad = |m: String| Err(FilterError::Config(m));
    let orth = (c.transpose() * c - Matrix3::identity()).abs().max();
    if !(orth < 1e-9 && c.determinant() > 0.0) {
        return bad(format!("tracker channel {k}: mounting is not a rotation"));
    }
    let per = noise.sample_period_s;
    if !(per.is_finite() && per > 0.0 && per <= t_up * (1.0 + 1e-9)) {
        return bad(format!(
            "tracker channel {k}: sample period {per} s (must be in (0, {t_up}] s)"
        ));
    }
    let r = noise.noise_covariance_tracker();
    if !r.iter().all(|v| v.is_finite()) {
        return bad(format!("tracker channel {k}: noise is not finite"));
    }
    let q_bt = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*c));
    Ok((q_bt, c * r * c.transpose(), (t_up / per).round() as u32))
}

impl<const N: usize> Mekf<N> {
    /// A filter that initialises itself from the first tracker sample (the
    /// module notes); gyro samples before it are only remembered for their
    /// rate.
    pub fn new(config: &MekfConfig) -> Result<Self, FilterError> {
        let b0 = config.initial_bias_rad_per_s;
        let mut f = Self::with_state(config, 0.0, UnitQuaternion::identity(), b0)?;
        f.initialised = false;
        f.t = f64::NEG_INFINITY;
        f.window_end = f64::INFINITY;
        Ok(f)
    }

    /// A filter initialised at `t0_s` with attitude `q0`, bias `b0`, zero
    /// carried estimates and the configuration's `P0`; its window grid
    /// starts at `t0_s`.
    pub fn with_state(
        config: &MekfConfig,
        t0_s: f64,
        q0: UnitQuaternion<f64>,
        b0: Vector3<f64>,
    ) -> Result<Self, FilterError> {
        let bad = |m: String| Err(FilterError::Config(m));
        let n = config.channels.len();
        let nt = config.channels.iter().filter(|c| c.is_tracker()).count();
        let nd = n - nt;
        if n == 0 || nt > MAX_CHANNELS || nd > MAX_DIRECTION_CHANNELS {
            return bad(format!(
                "{nt} tracker and {nd} direction channels (up to {MAX_CHANNELS} trackers \
                 and {MAX_DIRECTION_CHANNELS} direction channels, at least one channel)"
            ));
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
        // The carried-state layout.
        let lay = &config.layout;
        if lay.n_states > N
            || lay.n_states < 6
            || lay.states.len() + 6 != lay.n_states
            || lay.tracker_cols.len() > n
        {
            return bad(format!(
                "carried-state layout of {} states for {n} channels (a filter of {N} states)",
                lay.n_states
            ));
        }
        if !lay
            .states
            .iter()
            .all(|s| s.prior_variance.is_finite() && s.prior_variance >= 0.0)
        {
            return bad("a carried state's prior variance is negative or not finite".into());
        }
        let block_fits = |c: usize, len: usize| c >= 6 && c + len <= lay.n_states;
        if lay.gyro_cols.is_some_and(|c| !block_fits(c, 9)) {
            return bad("the gyro block lies outside the carried states".into());
        }
        if !(t0_s.is_finite() && b0.iter().all(|v| v.is_finite())) {
            return Err(FilterError::NonFinite { t_s: t0_s });
        }
        let mut slots = [Slot::Unused; S];
        let mut r_body = [Matrix3::zeros(); S];
        let mut r_gate = [Matrix3::zeros(); S];
        let mut pad = [false; S];
        let mut expected = [0u32; S];
        let (mut kt, mut kd) = (0, 0);
        for (k, ch) in config.channels.iter().enumerate() {
            let bias_cols = lay.tracker_cols.get(k).copied().flatten();
            match ch {
                Channel::Tracker {
                    dcm_body_from_tracker: c,
                    noise,
                } => {
                    let (q_bt, r, e) = tracker_channel(kt, c, noise, t_up)?;
                    if bias_cols.is_some_and(|b| !block_fits(b, 3)) {
                        return bad(format!(
                            "tracker channel {kt}: its bias block lies outside the carried states"
                        ));
                    }
                    slots[k] = Slot::Tracker {
                        q_bt,
                        dcm: *c,
                        identity: *c == Matrix3::identity(),
                        bias_cols,
                    };
                    r_body[k] = r;
                    expected[k] = e;
                    // A carried block holds the channel's bias in P.
                    r_gate[k] = if bias_cols.is_some() {
                        r
                    } else if noise.bias_about_boresight_rad == noise.bias_rad {
                        r + Matrix3::identity() * noise.bias_rad.powi(2)
                    } else {
                        // An anisotropic bias, through the mounting.
                        r + c * noise.bias_covariance_tracker() * c.transpose()
                    };
                    kt += 1;
                }
                Channel::Direction(d) => {
                    if bias_cols.is_some() {
                        return bad(format!(
                            "direction channel {kd}: the layout gives it a tracker bias block"
                        ));
                    }
                    let per = d.sample_period_s;
                    if !(per.is_finite() && per > 0.0 && per <= t_up * (1.0 + 1e-9)) {
                        return bad(format!(
                            "direction channel {kd}: sample period {per} s (must be in (0, {t_up}] s)"
                        ));
                    }
                    let [sa, sb] = d.noise_sigma_rad;
                    if !(sa.is_finite() && sa > 0.0 && sb.is_finite() && sb > 0.0) {
                        return bad(format!(
                            "direction channel {kd}: noise {sa}, {sb} rad (must be positive)"
                        ));
                    }
                    slots[k] = Slot::Direction(d.sensor);
                    r_body[k] = Matrix3::from_diagonal(&Vector3::new(sa * sa, sb * sb, 0.0));
                    r_gate[k] = Matrix3::from_diagonal(&Vector3::new(sa * sa, sb * sb, 1.0));
                    pad[k] = true;
                    expected[k] = (t_up / per).round() as u32;
                    kd += 1;
                }
            }
        }
        let mut consider = [false; N];
        for (i, s) in lay.states.iter().enumerate() {
            consider[6 + i] = s.choice == StateChoice::Consider;
        }
        let p0 = config.initial_covariance::<N>();
        let mut f = Self {
            n_channels: n,
            slots,
            r_body,
            r_gate,
            pad,
            expected,
            gyro_cols: lay.gyro_cols,
            n_states: lay.n_states,
            consider,
            update_interval_s: t_up,
            policy: config.partial_windows,
            // The filter's own tuning (the truth's unless assumed otherwise).
            arw: g.filter_arw(),
            rrw: g.filter_rrw(),
            p0,
            b0: config.initial_bias_rad_per_s,
            q_tol: config.quaternion_norm_tolerance,
            t_tol: config.time_tolerance_s,
            gate_sq,
            layout: Arc::new(lay.clone()),
            rejected: [0; S],
            rejected_total: 0,
            locked_out: [0; S],
            reinit_total: 0,
            last_reinit_s: f64::NAN,
            discarded: 0,
            initialised: false,
            t: f64::NEG_INFINITY,
            q: UnitQuaternion::identity(),
            b: Vector3::zeros(),
            cal: SVector::zeros(),
            cal_prior: SVector::zeros(),
            gyro_inverse: Matrix3::identity(),
            p: p0,
            p_prior: p0,
            omega_meas_last: Vector3::zeros(),
            t_cov: 0.0,
            omega_int: Vector3::zeros(),
            grid_t0: 0.0,
            window_index: 0,
            window_end: f64::INFINITY,
            pxs: [SMatrix::zeros(); S],
            pss: [[Matrix3::zeros(); S]; S],
            s: [Vector3::zeros(); S],
            count: [0; S],
        };
        f.initialise(t0_s, q0, b0);
        Ok(f)
    }

    /// [`Mekf::with_state`] with the covariance `p` (finite; the states
    /// from `layout.n_states` on must be zero) instead of the
    /// configuration's `P0`, e.g. a covariance analysis's `P(t0)` for a
    /// run that starts at `t0_s` (a later re-initialisation still uses
    /// `P0`).
    pub fn with_state_covariance(
        config: &MekfConfig,
        t0_s: f64,
        q0: UnitQuaternion<f64>,
        b0: Vector3<f64>,
        p: &SMatrix<f64, N, N>,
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

    fn initialise(&mut self, t_s: f64, q: UnitQuaternion<f64>, b: Vector3<f64>) {
        self.initialised = true;
        self.t = t_s;
        self.q = UnitQuaternion::new_normalize(q.into_inner());
        self.b = b;
        self.cal = SVector::zeros();
        self.cal_prior = SVector::zeros();
        self.gyro_inverse = Matrix3::identity();
        self.p = self.p0;
        self.p_prior = self.p0;
        self.t_cov = t_s;
        self.omega_int = Vector3::zeros();
        self.grid_t0 = t_s;
        self.window_index = 0;
        self.window_end = t_s + self.update_interval_s;
        self.clear_window();
        self.rejected = [0; S];
    }

    /// Clears the open window's sums (not its rejected counts).
    fn clear_window(&mut self) {
        let n = self.n_channels;
        for k in 0..n {
            self.pxs[k].fill(0.0);
            self.s[k].fill(0.0);
            self.count[k] = 0;
            for j in 0..n {
                self.pss[k][j].fill(0.0);
            }
        }
    }

    /// True once the filter has a state.
    pub fn is_initialised(&self) -> bool {
        self.initialised
    }
    /// Attitude estimate `q̂ = q_eci_from_body` at [`Mekf::time`].
    pub fn attitude(&self) -> UnitQuaternion<f64> {
        self.q
    }
    /// Gyro bias estimate, rad/s.
    pub fn bias(&self) -> Vector3<f64> {
        self.b
    }
    /// Estimates of the states after the six, at their layout indices
    /// (entries below 6 and from `n_states` on are zero).
    pub fn calibration(&self) -> &SVector<f64, N> {
        &self.cal
    }
    /// [`Mekf::calibration`] before the last update.
    pub fn prior_calibration(&self) -> &SVector<f64, N> {
        &self.cal_prior
    }
    /// The estimated `Ŝ + M̂` (zero when the gyro block is not carried).
    pub fn scale_misalignment(&self) -> Matrix3<f64> {
        self.gyro_cols.map_or(Matrix3::zeros(), |g| {
            scale_misalignment(&self.cal.as_slice()[g..g + 9])
        })
    }
    /// Error covariance, as of the last channel sample or update (it is
    /// propagated lazily; after an update it is the a-posteriori
    /// covariance at the window end).
    pub fn covariance(&self) -> &SMatrix<f64, N, N> {
        &self.p
    }
    /// The covariance before the last update (propagated to its window
    /// end), the a-priori covariance of [`UpdateReport::attitude_prior`].
    pub fn prior_covariance(&self) -> &SMatrix<f64, N, N> {
        &self.p_prior
    }
    /// Filter states in use (6 plus the carried ones).
    pub fn n_states(&self) -> usize {
        self.n_states
    }
    /// The first state of channel `k`'s tracker bias block, when carried.
    pub fn tracker_cols(&self, k: usize) -> Option<usize> {
        match self.slots.get(k) {
            Some(Slot::Tracker { bias_cols, .. }) => *bias_cols,
            _ => None,
        }
    }
    /// The first state of the gyro block, when carried.
    pub fn gyro_cols(&self) -> Option<usize> {
        self.gyro_cols
    }
    /// Time of the attitude estimate, s.
    pub fn time(&self) -> f64 {
        self.t
    }
    /// End of the current update window, s (infinite before initialisation).
    pub fn window_end(&self) -> f64 {
        self.window_end
    }
    /// Number of configured channels.
    pub fn n_channels(&self) -> usize {
        self.n_channels
    }
    /// Samples rejected by the innovation gate so far.
    pub fn rejected_samples(&self) -> u64 {
        self.rejected_total
    }
    /// Times the filter re-initialised after the gate locked a channel out
    /// (see the module notes).
    pub fn reinitialisations(&self) -> u64 {
        self.reinit_total
    }
    /// Time of the last re-initialisation, s (NaN: none).
    pub fn last_reinitialisation_s(&self) -> f64 {
        self.last_reinit_s
    }
    /// Direction samples not used: the predicted direction behind the
    /// sensor, or a sample before start-up.
    pub fn discarded_samples(&self) -> u64 {
        self.discarded
    }

    /// Re-initialises at a sample at the filter's time (module notes): the
    /// attitude covariance back to `P0`'s with its cross terms cleared,
    /// and the attitude from `q` when a tracker gave one.
    #[cold]
    fn reinitialise(&mut self, q: Option<UnitQuaternion<f64>>) {
        if let Some(q) = q {
            self.q = UnitQuaternion::new_normalize(q.into_inner());
        }
        for j in 0..N {
            for i in 0..3 {
                let v = if j < 3 { self.p0[(i, j)] } else { 0.0 };
                self.p[(i, j)] = v;
                self.p[(j, i)] = v;
            }
        }
        self.clear_window();
        self.locked_out = [0; S];
        self.reinit_total += 1;
        self.last_reinit_s = self.t;
    }

    /// Moves the attitude from its time to `t_target` with the measured
    /// rate `omega_meas` (less the bias estimate, through `(I + Û)⁻¹`).
    #[inline(always)]
    fn advance_attitude(&mut self, t_target: f64, omega_meas: &Vector3<f64>) {
        let dt = t_target - self.t;
        if dt > 0.0 {
            let w = if self.gyro_cols.is_some() {
                self.gyro_inverse * (omega_meas - self.b)
            } else {
                omega_meas - self.b
            };
            self.q = propagate_attitude(&self.q, &w, dt);
            self.omega_int += w * dt;
            self.t = t_target;
        }
    }

    /// Brings `P` and `P_xs` to the attitude time: `P[0:3,:] ← F P`, its
    /// mirror, `P[0:3,0:3] ← F P Fᵀ`, plus `Qd` on the six (module notes).
    #[inline]
    fn propagate_covariance(&mut self) {
        let dt = self.t - self.t_cov;
        if dt <= 0.0 {
            return;
        }
        let w = self.omega_int / dt;
        let phi = transition(&w, dt);
        let qd = process_noise(&w, dt, self.arw, self.rrw);
        let f11: Matrix3<f64> = phi.fixed_view::<3, 3>(0, 0).into_owned();
        let f12: Matrix3<f64> = phi.fixed_view::<3, 3>(0, 3).into_owned();
        let f1g = self.gyro_cols.map(|g| (g, f12 * gyro_coupling(&w)));
        let a: Matrix3<f64> = self.p.fixed_view::<3, 3>(0, 0).into_owned();
        let b: Matrix3<f64> = self.p.fixed_view::<3, 3>(0, 3).into_owned();
        let c: Matrix3<f64> = self.p.fixed_view::<3, 3>(3, 3).into_owned();
        // `F P`'s attitude rows on the six columns, `[m n]` (`P` is kept
        // exactly symmetric, so `P[3:6, 0:3] = bᵀ`), and `F P Fᵀ`.
        let (n, mut tl) = if self.n_states == 6 {
            let m = f11 * a + f12 * b.transpose();
            let n = f11 * b + f12 * c;
            (n, m * f11.transpose() + n * f12.transpose())
        } else {
            // Every column of `F P` (the carried ones too), on the whole
            // state.
            let mut top: SMatrix<f64, 3, N> =
                f11 * self.p.fixed_view::<3, N>(0, 0) + f12 * self.p.fixed_view::<3, N>(3, 0);
            if let Some((g, d)) = f1g {
                top += d * self.p.fixed_view::<9, N>(g, 0);
            }
            let m: Matrix3<f64> = top.fixed_view::<3, 3>(0, 0).into_owned();
            let n: Matrix3<f64> = top.fixed_view::<3, 3>(0, 3).into_owned();
            let mut tl = m * f11.transpose() + n * f12.transpose();
            if let Some((g, d)) = f1g {
                tl += top.fixed_view::<3, 9>(0, g) * d.transpose();
            }
            for j in 6..self.n_states {
                for i in 0..3 {
                    self.p[(i, j)] = top[(i, j)];
                    self.p[(j, i)] = top[(i, j)];
                }
            }
            (n, tl)
        };
        tl += qd.fixed_view::<3, 3>(0, 0);
        tl = 0.5 * (tl + tl.transpose());
        self.p.fixed_view_mut::<3, 3>(0, 0).copy_from(&tl);
        let tr: Matrix3<f64> = n + qd.fixed_view::<3, 3>(0, 3);
        self.p.fixed_view_mut::<3, 3>(0, 3).copy_from(&tr);
        self.p
            .fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&tr.transpose());
        let br: Matrix3<f64> = c + qd.fixed_view::<3, 3>(3, 3);
        self.p.fixed_view_mut::<3, 3>(3, 3).copy_from(&br);
        for x in self.pxs[..self.n_channels].iter_mut() {
            let mut t = f11 * x.fixed_view::<3, 3>(0, 0) + f12 * x.fixed_view::<3, 3>(3, 0);
            if let Some((g, d)) = f1g {
                t += d * x.fixed_view::<9, 3>(g, 0);
            }
            x.fixed_view_mut::<3, 3>(0, 0).copy_from(&t);
        }
        self.t_cov = self.t;
        self.omega_int = Vector3::zeros();
    }

    /// Closes every window that ends before `t_s` (beyond the tolerance),
    /// moving the attitude with `omega_meas` to each window end.
    #[inline]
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

    /// Closes the windows that end before `t_s` (the attitude moved to
    /// each end with the rate `w`), then does `sample`, the sample's own
    /// work at `t_s`; returns the last update. The common case, no window
    /// to close, moves no report.
    #[inline(always)]
    fn with_windows_closed(
        &mut self,
        t_s: f64,
        w: &Vector3<f64>,
        sample: impl FnOnce(&mut Self) -> Result<(), FilterError>,
    ) -> Result<Option<UpdateReport>, FilterError> {
        if self.window_end < t_s - self.t_tol {
            return self.close_then(t_s, w, sample);
        }
        sample(self)?;
        Ok(None)
    }

    #[cold]
    #[inline(never)]
    fn close_then(
        &mut self,
        t_s: f64,
        w: &Vector3<f64>,
        sample: impl FnOnce(&mut Self) -> Result<(), FilterError>,
    ) -> Result<Option<UpdateReport>, FilterError> {
        let report = self.close_windows_before(t_s, w)?;
        sample(self)?;
        Ok(report)
    }

    /// Brings the attitude (with the last rate) and the covariance to a
    /// channel sample at `t_s`.
    #[inline(always)]
    fn advance_to_sample(&mut self, t_s: f64) {
        let w = self.omega_meas_last;
        self.advance_attitude(t_s, &w);
        self.propagate_covariance();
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
        check_time(self.t, self.t_tol, t_s)?;
        let w = *omega_meas_body;
        self.with_windows_closed(t_s, &w, |f| {
            f.advance_attitude(t_s, &w);
            if !f.q.w.is_finite() {
                // The rate overflowed the propagation: reported at this sample.
                return Err(FilterError::NonFinite { t_s });
            }
            f.omega_meas_last = w;
            Ok(())
        })
    }

    /// A sample of tracker channel `channel`: `q_meas = q_eci_from_tracker`
    /// (for the fused channel, a body attitude). The first sample of an
    /// uninitialised filter initialises it. Returns the report of an update
    /// if the sample is past a window end.
    pub fn feed_tracker(
        &mut self,
        t_s: f64,
        channel: usize,
        q_meas: &UnitQuaternion<f64>,
    ) -> Result<Option<UpdateReport>, FilterError> {
        let Some(&Slot::Tracker {
            q_bt,
            identity,
            bias_cols,
            ..
        }) = self.slots.get(channel)
        else {
            return Err(FilterError::UnknownChannel {
                channel,
                n: self.n_channels,
                kind: "tracker",
            });
        };
        let qm = checked_measurement(t_s, q_meas, self.q_tol)?;
        if !self.initialised {
            self.initialise(t_s, qm * q_bt.inverse(), self.b0);
            return Ok(None);
        }
        check_time(self.t, self.t_tol, t_s)?;
        let w = self.omega_meas_last;
        self.with_windows_closed(t_s, &w, |f| {
            f.advance_to_sample(t_s);
            let dq = if identity {
                f.q.inverse() * qm
            } else {
                f.q.inverse() * qm * q_bt.inverse()
            };
            // The estimated tracker bias, body axes.
            let c_beta = bias_cols.map(|b| f.tracker_dcm(channel) * f.cal.fixed_rows::<3>(b));
            if f.locked_out[channel] >= REINIT_AFTER_WINDOWS {
                let q_new = match c_beta {
                    Some(cb) => qm * q_bt.inverse() * small_rotation(&(-cb)),
                    None => qm * q_bt.inverse(),
                };
                f.reinitialise(Some(q_new));
                return Ok(());
            }
            let r = match c_beta {
                Some(cb) => small_angle_vector(&dq) - cb,
                None => small_angle_vector(&dq),
            };
            f.gate_and_accumulate(t_s, channel, None, &r)
        })
    }

    /// A sample of direction channel `channel` at `t_s`: the measured
    /// tangent angles `[α, β]` (rad) of the reference direction whose
    /// inertial direction is `ref_eci` (need not be unit). Returns the
    /// report of an update if the sample is past a window end.
    pub fn feed_direction(
        &mut self,
        t_s: f64,
        channel: usize,
        angles_rad: &Vector2<f64>,
        ref_eci: &Vector3<f64>,
    ) -> Result<Option<UpdateReport>, FilterError> {
        let Some(Slot::Direction(sensor)) = self.slots.get(channel).copied() else {
            return Err(FilterError::UnknownChannel {
                channel,
                n: self.n_channels,
                kind: "direction",
            });
        };
        if !(t_s.is_finite()
            && angles_rad.iter().all(|v| v.is_finite())
            && ref_eci.iter().all(|v| v.is_finite())
            && ref_eci.norm_squared() > 0.0)
        {
            return Err(FilterError::NonFinite { t_s });
        }
        if !self.initialised {
            self.discarded += 1;
            return Ok(None);
        }
        check_time(self.t, self.t_tol, t_s)?;
        let w = self.omega_meas_last;
        self.with_windows_closed(t_s, &w, |f| {
            f.advance_to_sample(t_s);
            if f.locked_out[channel] >= REINIT_AFTER_WINDOWS {
                f.reinitialise(None);
                return Ok(());
            }
            let v_body = f.q.inverse() * ref_eci.normalize();
            let v_sensor = sensor.to_sensor(&v_body);
            if v_sensor.z <= 0.0 {
                f.discarded += 1;
                return Ok(());
            }
            let [a, b] = tangent_angles(&v_sensor);
            let r = Vector3::new(angles_rad.x - a, angles_rad.y - b, 0.0);
            let h2 = sensor.sensitivity(&v_body);
            let mut h = Matrix3::zeros();
            h.fixed_view_mut::<2, 3>(0, 0).copy_from(&h2);
            f.gate_and_accumulate(t_s, channel, Some(&h), &r)
        })
    }

    /// The innovation test of channel `k`'s residual `r` (attitude rows
    /// `h`, `None`: the identity), then its accumulation if it passes.
    #[inline(always)]
    fn gate_and_accumulate(
        &mut self,
        t_s: f64,
        k: usize,
        h: Option<&Matrix3<f64>>,
        r: &Vector3<f64>,
    ) -> Result<(), FilterError> {
        let (pht, hph) = self.pht_hph(k, h);
        if let Some(gate_sq) = self.gate_sq {
            let d2 = (hph + self.r_gate[k])
                .cholesky()
                .map(|c| r.dot(&c.solve(r)))
                .filter(|d2| d2.is_finite())
                .ok_or(FilterError::NotPositiveDefinite { t_s })?;
            if d2 > gate_sq {
                self.rejected[k] += 1;
                self.rejected_total += 1;
                return Ok(());
            }
        }
        self.accumulate(k, h, r, &pht, &hph);
        Ok(())
    }

    /// Tracker channel `k`'s mounting (the identity for another kind).
    #[cold]
    fn tracker_dcm(&self, k: usize) -> Matrix3<f64> {
        match self.slots.get(k) {
            Some(Slot::Tracker { dcm, .. }) => *dcm,
            _ => Matrix3::identity(),
        }
    }

    /// `H X` for an `N×3` block `X`: the attitude rows `h` (the identity
    /// when `None`) times `X[0:3]`, plus `C X[b:b+3]` for a carried
    /// tracker bias block.
    #[inline(always)]
    fn h_times(&self, k: usize, h: Option<&Matrix3<f64>>, x: &SMatrix<f64, N, 3>) -> Matrix3<f64> {
        let top = x.fixed_view::<3, 3>(0, 0);
        let mut m: Matrix3<f64> = match h {
            Some(h) => h * top,
            None => top.into_owned(),
        };
        if let Slot::Tracker {
            dcm,
            bias_cols: Some(b),
            ..
        } = self.slots[k]
        {
            m += dcm * x.fixed_view::<3, 3>(b, 0);
        }
        m
    }

    /// `P Hᵀ` and `H P Hᵀ` of channel `k`.
    #[inline(always)]
    fn pht_hph(&self, k: usize, h: Option<&Matrix3<f64>>) -> (SMatrix<f64, N, 3>, Matrix3<f64>) {
        let cols = self.p.fixed_view::<N, 3>(0, 0);
        let mut pht: SMatrix<f64, N, 3> = match h {
            Some(h) => cols * h.transpose(),
            None => cols.into_owned(),
        };
        if let Slot::Tracker {
            dcm,
            bias_cols: Some(b),
            ..
        } = self.slots[k]
        {
            pht += self.p.fixed_view::<N, 3>(0, b) * dcm.transpose();
        }
        let hph = self.h_times(k, h, &pht);
        (pht, hph)
    }

    /// Adds residual `r` of channel `k` to the window's sums and augmented
    /// covariance (`pht`, `hph`: its `P Hᵀ` and `H P Hᵀ`).
    #[inline(always)]
    fn accumulate(
        &mut self,
        k: usize,
        h: Option<&Matrix3<f64>>,
        r: &Vector3<f64>,
        pht: &SMatrix<f64, N, 3>,
        hph: &Matrix3<f64>,
    ) {
        for j in 0..self.n_channels {
            if j != k && self.count[j] > 0 {
                // P_ss,kj += H P_xs,j
                let c = self.h_times(k, h, &self.pxs[j]);
                self.pss[k][j] += c;
                self.pss[j][k] = self.pss[k][j].transpose();
            }
        }
        let hk = self.h_times(k, h, &self.pxs[k]);
        let kk = self.pss[k][k] + hk + hk.transpose() + hph + self.r_body[k];
        self.pss[k][k] = 0.5 * (kk + kk.transpose());
        self.pxs[k] += pht;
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

    fn close_window(&mut self) -> Result<UpdateReport, FilterError> {
        let t_we = self.window_end;
        self.propagate_covariance();
        let n = self.n_channels;
        let mut used = [false; S];
        for (k, u) in used.iter_mut().enumerate().take(n) {
            let c = self.count[k];
            *u = c > 0
                && (self.policy == PartialWindowPolicy::UseValidSamples || c >= self.expected[k]);
            if c > 0 {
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
                pad: &self.pad,
                zero_rows: &self.consider,
            };
            let (p, dx) = update::gain_update(&blocks, n)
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
            || (6..self.n_states).any(|i| self.p[(i, i)].is_nan() || self.p[(i, i)] < 0.0)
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
        self.rejected = [0; S];
        self.window_index += 1;
        self.window_end = self.grid_t0 + (self.window_index + 1) as f64 * self.update_interval_s;
        Ok(report)
    }
}

impl<const N: usize> Estimator for Mekf<N> {
    #[inline]
    fn feed_gyro(
        &mut self,
        t_s: f64,
        omega_meas_body: &Vector3<f64>,
    ) -> Result<Option<UpdateReport>, FilterError> {
        Mekf::feed_gyro(self, t_s, omega_meas_body)
    }
    #[inline]
    fn feed_tracker(
        &mut self,
        t_s: f64,
        channel: usize,
        q_meas: &UnitQuaternion<f64>,
    ) -> Result<Option<UpdateReport>, FilterError> {
        Mekf::feed_tracker(self, t_s, channel, q_meas)
    }
    #[inline]
    fn feed_direction(
        &mut self,
        t_s: f64,
        channel: usize,
        angles_rad: &Vector2<f64>,
        ref_eci: &Vector3<f64>,
    ) -> Result<Option<UpdateReport>, FilterError> {
        Mekf::feed_direction(self, t_s, channel, angles_rad, ref_eci)
    }
    #[inline]
    fn advance(&mut self, t_s: f64) -> Result<Option<UpdateReport>, FilterError> {
        Mekf::advance(self, t_s)
    }
    fn is_initialised(&self) -> bool {
        self.initialised
    }
    fn time(&self) -> f64 {
        self.t
    }
    fn window_end(&self) -> f64 {
        self.window_end
    }
    fn attitude(&self) -> UnitQuaternion<f64> {
        self.q
    }
    fn bias(&self) -> Vector3<f64> {
        self.b
    }
    fn n_states(&self) -> usize {
        self.n_states
    }
    fn covariance_entry(&self, i: usize, j: usize) -> f64 {
        if i < N && j < N {
            self.p[(i, j)]
        } else {
            0.0
        }
    }
    fn state(&self, i: usize) -> f64 {
        match i {
            0..=2 => 0.0,
            3..=5 => self.b[i - 3],
            _ if i < N => self.cal[i],
            _ => 0.0,
        }
    }
    fn state_index(&self, name: &str) -> Option<usize> {
        state_index(&self.layout, name)
    }
    fn rejected_samples(&self) -> u64 {
        self.rejected_total
    }
    fn reinitialisations(&self) -> u64 {
        self.reinit_total
    }
    fn discarded_samples(&self) -> u64 {
        self.discarded
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::covariance::{CarriedState, StateUnit};
    use crate::filter::CARRIED_STATES;
    use crate::sensors::{GyroModel, TrackerNoise};

    /// A filter of `N` states with one tracker whose bias block and the
    /// gyro block are carried.
    fn carried<const N: usize>() -> Mekf<N> {
        let states = (0..12)
            .map(|i| CarriedState {
                name: format!("c{i}"),
                choice: StateChoice::Estimate,
                unit: StateUnit::Radian,
                prior_variance: 1e-8,
            })
            .collect();
        let cfg = MekfConfig {
            layout: CarriedLayout {
                n_states: 18,
                tracker_cols: vec![Some(6)],
                gyro_cols: Some(9),
                states,
            },
            ..carried_config()
        };
        Mekf::with_state(&cfg, 0.0, UnitQuaternion::identity(), Vector3::zeros()).unwrap()
    }

    #[test]
    fn block_propagation_equals_the_full_product() {
        // The attitude-row step against the dense `Φ P Φᵀ + Qd`, `Φ P_xs`
        // with `Φ` the identity but for its attitude rows `[Φ11 Φ12 0
        // Φ12·D(ω̂)]` (bias block at 6, gyro block at 9), on a dense
        // positive definite P of the 18 states; and the six-state filter's
        // step against the 6×6 product.
        const N: usize = CARRIED_STATES;
        let mut f = carried::<N>();
        let w = Vector3::new(0.01, -0.03, 0.02);
        let dt = 0.5;
        let a = SMatrix::<f64, N, N>::from_fn(|i, j| {
            if i < 18 && j < 18 {
                1e-4 * (((i * 7 + j * 3) % 5) as f64 - 2.0)
            } else {
                0.0
            }
        });
        let mut p0 = a * a.transpose();
        for i in 0..18 {
            p0[(i, i)] += 1e-8;
        }
        f.p = p0;
        let x0 = SMatrix::<f64, N, 3>::from_fn(|i, j| {
            if i < 18 {
                (i as f64 - 2.0 * j as f64) * 1e-7
            } else {
                0.0
            }
        });
        f.pxs[0] = x0;
        f.count[0] = 1;
        f.t = dt;
        f.omega_int = w * dt;
        f.propagate_covariance();
        let phi6 = transition(&w, dt);
        let mut phi = SMatrix::<f64, N, N>::identity();
        phi.fixed_view_mut::<3, 6>(0, 0)
            .copy_from(&phi6.fixed_view::<3, 6>(0, 0));
        let f12: Matrix3<f64> = phi6.fixed_view::<3, 3>(0, 3).into_owned();
        phi.fixed_view_mut::<3, 9>(0, 9)
            .copy_from(&(f12 * gyro_coupling(&w)));
        let mut qd = SMatrix::<f64, N, N>::zeros();
        qd.fixed_view_mut::<6, 6>(0, 0)
            .copy_from(&process_noise(&w, dt, f.arw, f.rrw));
        let p_ref = phi * p0 * phi.transpose() + qd;
        let x_ref = phi * x0;
        let scale = p_ref.abs().max();
        assert!((f.p - p_ref).abs().max() < 1e-14 * scale);
        assert!((f.pxs[0] - x_ref).abs().max() < 1e-14 * x_ref.abs().max());
        assert_eq!(f.p, f.p.transpose());

        // Six states: the same step on the 6×6 block.
        let mut six = Mekf::<6>::with_state(
            &carried_config(),
            0.0,
            UnitQuaternion::identity(),
            Vector3::zeros(),
        )
        .unwrap();
        let p6: nalgebra::Matrix6<f64> = p0.fixed_view::<6, 6>(0, 0).into_owned();
        six.p = p6;
        six.t = dt;
        six.omega_int = w * dt;
        six.propagate_covariance();
        let ref6 = phi6 * p6 * phi6.transpose() + process_noise(&w, dt, six.arw, six.rrw);
        assert!((six.p - ref6).abs().max() < 1e-14 * ref6.abs().max());
    }

    fn carried_config() -> MekfConfig {
        let noise = TrackerNoise {
            sample_period_s: 0.5,
            nea_cross_rad: 1e-5,
            nea_about_boresight_rad: 1e-4,
            bias_rad: 0.0,
            bias_about_boresight_rad: 0.0,
        };
        MekfConfig {
            gyro: GyroModel::farrenkopf(1e-6, 1e-8, 1e-5, 0.25),
            channels: vec![Channel::tracker(Matrix3::identity(), noise)],
            update_interval_s: 10.0,
            partial_windows: PartialWindowPolicy::Skip,
            initial_attitude_sigma_rad: 1e-3,
            initial_bias_rad_per_s: Vector3::zeros(),
            quaternion_norm_tolerance: 1e-6,
            time_tolerance_s: 1e-6,
            innovation_gate_sigma: None,
            layout: MekfConfig::six_states(1),
        }
    }
}
