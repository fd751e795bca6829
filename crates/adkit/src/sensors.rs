//! Gyro and star-tracker error models (the paper's eqs. 5-6 and section 3).
//!
//! All values here are 1σ and SI (conventions points 1-2). Datasheet units
//! are converted at the edge with [`crate::units`].
//!
//! **Gyro (Farrenkopf).** `ω_meas = (I + S + M)·ω + b + η_v`, `ḃ = η_u`, with
//! `η_v` white of density σ_v² (angle random walk, rad/√s), `η_u` white of
//! density σ_u² (rate random walk, rad/√s³), `S = diag(s)` scale-factor error
//! and `M` the off-diagonal misalignment (both constant, truth only).
//!
//! **Bias stability.** A datasheet "bias stability σ_B over a time τ" is
//! converted to a rate random walk that reaches σ_B after τ:
//! `σ_u = σ_B/√τ` ([`GyroModel::rrw_from_bias_stability`]).
//!
//! **Star tracker.** The output is the true attitude times a constant
//! body-fixed bias times white noise: `q_meas = q_eci_from_tracker ⊗ δq(β) ⊗
//! δq(ν)`, with β and ν in tracker axes (x, y across the boresight, z about
//! it).
//!
//! **Allan variance.** [`allan`] holds the closed-form Allan variance of each
//! gyro noise term and the overlapping Allan-deviation estimator.

pub mod allan;

/// The Farrenkopf gyro with optional truth-only scale-factor and misalignment errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroModel {
    /// Angle random walk σ_v, rad/√s.
    pub arw_rad_per_sqrt_s: f64,
    /// Rate random walk σ_u, rad/√s³.
    pub rrw_rad_per_sqrt_s3: f64,
    /// Initial bias uncertainty per axis, rad/s.
    pub initial_bias_sigma_rad_per_s: f64,
    /// Sample period, s.
    pub sample_period_s: f64,
    /// Scale-factor error per axis (dimensionless, 1σ), truth only.
    pub scale_factor_sigma: f64,
    /// Misalignment per off-diagonal element, rad (1σ), truth only.
    pub misalignment_sigma_rad: f64,
    /// First-order Gauss-Markov bias (bias instability) per axis, rad/s
    /// (1σ, the process's steady-state sigma); 0 = none.
    pub bias_gm_sigma_rad_per_s: f64,
    /// Correlation time of the Gauss-Markov bias, s (0.0 with sigma 0.0 = none).
    pub bias_gm_correlation_time_s: f64,
}

impl GyroModel {
    /// The rate random walk that makes a random-walk bias drift by
    /// `bias_stability_rad_per_s` (1σ) over `tau_s`: `σ_u = σ_B/√τ`.
    pub fn rrw_from_bias_stability(bias_stability_rad_per_s: f64, tau_s: f64) -> f64 {
        bias_stability_rad_per_s / tau_s.sqrt()
    }

    /// True when the truth model has scale-factor or misalignment states.
    pub fn has_truth_only_errors(&self) -> bool {
        self.scale_factor_sigma > 0.0 || self.misalignment_sigma_rad > 0.0
    }
}

/// A star tracker's noise and bias, in tracker axes (1σ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerNoise {
    /// Sample period, s.
    pub sample_period_s: f64,
    /// Noise-equivalent angle per cross-boresight axis, rad.
    pub nea_cross_rad: f64,
    /// Noise-equivalent angle about the boresight, rad.
    pub nea_about_boresight_rad: f64,
    /// Constant bias per axis, rad (unestimated by the filter).
    pub bias_rad: f64,
}

impl TrackerNoise {
    /// Noise covariance in tracker axes.
    pub fn noise_covariance_tracker(&self) -> nalgebra::Matrix3<f64> {
        nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(
            self.nea_cross_rad.powi(2),
            self.nea_cross_rad.powi(2),
            self.nea_about_boresight_rad.powi(2),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::*;

    #[test]
    fn val_bias_stability_conversion() {
        // A random walk of density σ_u² has variance σ_u²·τ after τ; with
        // σ_u = σ_B/√τ that is σ_B².
        let sb = deg_per_hr_to_rad_per_s(0.01);
        let tau = crate::units::S_PER_HOUR;
        let su = GyroModel::rrw_from_bias_stability(sb, tau);
        assert!(((su * su * tau).sqrt() - sb).abs() < 1e-20);
        // 0.01 deg/h over 1 h is 0.01 deg/h/√h.
        assert!((su - deg_per_hr_per_sqrt_hr_to_rad_per_sqrt_s3(0.01)).abs() < 1e-22);
    }
}
