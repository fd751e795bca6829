//! A star-tracker head's truth-only errors beyond white noise and constant
//! bias ([`super::TrackerNoise`]), in tracker axes (x, y across the
//! boresight, z about it), 1σ, SI.
//!
//! - **Misalignment** μ: the head is mounted at `C_nominal ⊗ δq(μ)` while
//!   the filter uses `C_nominal`. A constant per run; to first order it
//!   enters the residual exactly as a constant bias does (`r = φ + C(β + μ)
//!   + …`), and is kept as its own error-budget source.
//! - **Field-of-view error** f: a first-order Gauss-Markov process per
//!   axis, `ḟ = −f/τ + w`, stationary with variance σ², seen by every
//!   sample (`r = φ + C(β + μ + f(tᵢ)) + ν`). Over a step Δt it is exactly
//!   `f ← e^{−Δt/τ} f + w_d`, `w_d ~ N(0, σ²(1 − e^{−2Δt/τ}))`.
//! - **Harmonics** h(t): deterministic orbit-periodic (thermo-elastic)
//!   terms, `h(t) = c ∘ cos ωt + s ∘ sin ωt` per tracker axis, seen by every
//!   sample (`r = … + C h(tᵢ)`). Known given amplitude and phase, so the
//!   covariance analysis carries their effect as the error's *mean*
//!   (`covariance::MeanError`), not as a covariance. `t` is the engine's
//!   time (0 at the run start); [`Harmonic::shifted`] moves the origin.

use nalgebra::Vector3;

/// At most this many harmonic terms per head (the scenario gives 1× and 2×
/// the orbit frequency).
pub const MAX_HARMONICS: usize = 2;

/// One deterministic harmonic term per tracker axis:
/// `h(t) = c ∘ cos ωt + s ∘ sin ωt` (rad, tracker axes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harmonic {
    /// Angular frequency ω, rad/s (> 0).
    pub omega_rad_per_s: f64,
    /// Cosine coefficients per tracker axis (x, y, z), rad.
    pub cos_rad: [f64; 3],
    /// Sine coefficients per tracker axis, rad.
    pub sin_rad: [f64; 3],
}

impl Harmonic {
    /// `A_i cos(ωt + φ_i)` per axis: `c = A cos φ`, `s = −A sin φ`.
    pub fn from_amplitude_phase(
        omega_rad_per_s: f64,
        amplitude_rad: [f64; 3],
        phase_rad: [f64; 3],
    ) -> Self {
        Self {
            omega_rad_per_s,
            cos_rad: std::array::from_fn(|i| amplitude_rad[i] * phase_rad[i].cos()),
            sin_rad: std::array::from_fn(|i| -amplitude_rad[i] * phase_rad[i].sin()),
        }
    }

    /// The value at `t_s`, tracker axes, rad.
    pub fn value(&self, t_s: f64) -> Vector3<f64> {
        let (sn, cs) = (self.omega_rad_per_s * t_s).sin_cos();
        Vector3::from_fn(|i, _| self.cos_rad[i] * cs + self.sin_rad[i] * sn)
    }

    /// The same term with its time origin at `t0_s`: `shifted(t0).value(t)
    /// = value(t + t0)`.
    pub fn shifted(&self, t0_s: f64) -> Self {
        let (sn, cs) = (self.omega_rad_per_s * t0_s).sin_cos();
        Self {
            omega_rad_per_s: self.omega_rad_per_s,
            cos_rad: std::array::from_fn(|i| self.cos_rad[i] * cs + self.sin_rad[i] * sn),
            sin_rad: std::array::from_fn(|i| -self.cos_rad[i] * sn + self.sin_rad[i] * cs),
        }
    }

    /// True when some coefficient is non-zero.
    pub fn is_present(&self) -> bool {
        self.cos_rad.iter().chain(&self.sin_rad).any(|v| *v != 0.0)
    }
}

/// A first-order Gauss-Markov error per tracker axis (1σ stationary, SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FovError {
    /// Stationary 1σ per cross-boresight axis, rad.
    pub sigma_cross_rad: f64,
    /// Stationary 1σ about the boresight, rad.
    pub sigma_about_boresight_rad: f64,
    /// Correlation time τ, s (> 0).
    pub correlation_time_s: f64,
}

impl FovError {
    /// The stationary covariance in tracker axes, `diag(σc², σc², σa²)`.
    pub fn stationary_covariance_tracker(&self) -> nalgebra::Matrix3<f64> {
        let (c, a) = (self.sigma_cross_rad, self.sigma_about_boresight_rad);
        nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(c * c, c * c, a * a))
    }

    /// The exact transition over `dt`, `e^{−dt/τ}`.
    pub fn decay(&self, dt_s: f64) -> f64 {
        (-dt_s / self.correlation_time_s).exp()
    }

    /// The discrete process-noise covariance over `dt`,
    /// `diag(σ²)·(1 − e^{−2dt/τ})` (so the stationary variance is kept).
    pub fn step_covariance_tracker(&self, dt_s: f64) -> nalgebra::Matrix3<f64> {
        let g = -(-2.0 * dt_s / self.correlation_time_s).exp_m1();
        self.stationary_covariance_tracker() * g
    }

    /// True when either sigma is non-zero.
    pub fn is_present(&self) -> bool {
        self.sigma_cross_rad > 0.0 || self.sigma_about_boresight_rad > 0.0
    }
}

/// A head's truth-only errors beyond noise and bias (all zero by default:
/// the head is as the filter assumes).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrackerErrors {
    /// Mounting misalignment 1σ per cross-boresight axis, rad.
    pub misalignment_cross_rad: f64,
    /// Mounting misalignment 1σ about the boresight, rad.
    pub misalignment_about_boresight_rad: f64,
    /// Field-of-view Gauss-Markov error, when modelled.
    pub fov: Option<FovError>,
    /// Orbit-periodic harmonic terms (deterministic), when modelled.
    pub harmonics: [Option<Harmonic>; MAX_HARMONICS],
}

impl TrackerErrors {
    /// The misalignment covariance in tracker axes, `diag(μc², μc², μa²)`.
    pub fn misalignment_covariance_tracker(&self) -> nalgebra::Matrix3<f64> {
        let (c, a) = (
            self.misalignment_cross_rad,
            self.misalignment_about_boresight_rad,
        );
        nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(c * c, c * c, a * a))
    }

    /// True when the head has a misalignment.
    pub fn has_misalignment(&self) -> bool {
        self.misalignment_cross_rad > 0.0 || self.misalignment_about_boresight_rad > 0.0
    }

    /// The field-of-view error, when it is non-zero.
    pub fn fov_present(&self) -> Option<&FovError> {
        self.fov.as_ref().filter(|f| f.is_present())
    }

    /// True when some harmonic term is non-zero.
    pub fn has_harmonics(&self) -> bool {
        self.harmonics.iter().flatten().any(Harmonic::is_present)
    }

    /// The sum of the harmonic terms at `t_s`, tracker axes, rad.
    pub fn harmonic_value(&self, t_s: f64) -> Vector3<f64> {
        self.harmonics
            .iter()
            .flatten()
            .fold(Vector3::zeros(), |a, h| a + h.value(t_s))
    }

    /// The same errors with the harmonics' time origin at `t0_s` (a window
    /// that starts `t0_s` after the time their phases refer to).
    pub fn shifted(&self, t0_s: f64) -> Self {
        let mut e = *self;
        for h in e.harmonics.iter_mut().flatten() {
            *h = h.shifted(t0_s);
        }
        e
    }

    /// True when every error is zero (the head is as the filter assumes).
    pub fn is_none(&self) -> bool {
        !self.has_misalignment() && self.fov_present().is_none() && !self.has_harmonics()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_markov_step_keeps_the_stationary_variance() {
        // Var(e^{−Δt/τ} f + w) = e^{−2Δt/τ}σ² + σ²(1 − e^{−2Δt/τ}) = σ².
        let f = FovError {
            sigma_cross_rad: 2e-5,
            sigma_about_boresight_rad: 7e-5,
            correlation_time_s: 300.0,
        };
        for dt in [1e-6, 0.5, 10.0, 3000.0] {
            let a = f.decay(dt);
            let v = f.stationary_covariance_tracker() * (a * a) + f.step_covariance_tracker(dt);
            let s = f.stationary_covariance_tracker();
            assert!(((v - s).norm() / s.norm()) < 1e-14, "dt {dt}");
        }
    }

    #[test]
    fn harmonic_amplitude_phase_and_shift() {
        let w = 1.3e-3;
        let h = Harmonic::from_amplitude_phase(w, [2.0, 0.0, 5.0], [0.4, 0.0, -2.0]);
        for t in [0.0, 17.0, 4000.0] {
            let v = h.value(t);
            assert!((v.x - 2.0 * (w * t + 0.4).cos()).abs() < 1e-14);
            assert!((v.z - 5.0 * (w * t - 2.0).cos()).abs() < 1e-14);
            assert_eq!(v.y, 0.0);
            let s = h.shifted(900.0);
            assert!((s.value(t) - h.value(t + 900.0)).norm() < 1e-13);
        }
    }
}
