//! Gyro and star-tracker error models (the paper's eqs. 5-6 and section 3),
//! and the two-axis direction sensors of the KOMPSAT baseline
//! ([`two_axis`]).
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
//! **Bias instability.** The datasheet's bias instability is read as the
//! floor (minimum) of the Allan-deviation curve, B. It is modelled as it is
//! physically, a first-order Gauss-Markov bias `ḃ_gm = −b_gm/τ + w`,
//! stationary with 1σ `σ_gm` and correlation time τ, in the truth only
//! (the filter does not model it; its rate-random-walk tuning absorbs it).
//! The Allan variance of that process (IEEE Std 952-1997, Annex C;
//! El-Sheimy, Hou & Niu 2008, IEEE Trans. Instrum. Meas. 57(1), Table 1,
//! with `q_c² = 2σ²/τ`) is
//!
//! ```text
//! σ_A²(T) = (2σ²τ/T) · [1 − (τ/2T)(3 − 4e^(−T/τ) + e^(−2T/τ))]
//! ```
//!
//! whose only maximum is `σ_A = 0.61736·σ` at `T = 1.8926·τ`
//! ([`GM_ALLAN_PEAK_RATIO`], [`GM_ALLAN_PEAK_T_OVER_TAU`], found
//! numerically and tested against a quadrature of the autocorrelation).
//! So a floor B with a correlation time τ is `σ_gm = B / 0.61736`
//! ([`GyroModel::gauss_markov_sigma_from_allan_floor`]). (IEEE 952's
//! flicker coefficient B sits at 0.664·B on the curve; a datasheet that
//! quotes that coefficient rather than the curve's floor must be scaled
//! by 0.664 first.)
//!
//! **Filter tuning.** The filter may assume other ARW and RRW densities than
//! the truth's (`assumed_arw_rad_per_sqrt_s`, `assumed_rrw_rad_per_sqrt_s3`;
//! `None` = the truth's).
//!
//! **Star tracker.** The output is the true attitude times a constant
//! body-fixed bias times white noise: `q_meas = q_eci_from_tracker ⊗ δq(β) ⊗
//! δq(ν)`, with β and ν in tracker axes (x, y across the boresight, z about
//! it). Each head may add the truth-only errors of [`TrackerErrors`]: a
//! mounting misalignment, a field-of-view Gauss-Markov error and
//! orbit-periodic harmonics.
//!
//! **Allan variance.** [`allan`] holds the closed-form Allan variance of each
//! gyro noise term and the overlapping Allan-deviation estimator.

mod tracker_errors;
pub use tracker_errors::{FovError, Harmonic, TrackerErrors, MAX_HARMONICS};

pub mod allan;
pub mod two_axis;

/// The Farrenkopf gyro with optional truth-only scale-factor and misalignment errors.
#[derive(Clone, Copy, PartialEq)]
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
    /// Bias instability: stationary 1σ of the first-order Gauss-Markov
    /// bias, rad/s, truth only (0 = none).
    pub bias_gm_sigma_rad_per_s: f64,
    /// Correlation time of that bias, s (0 with sigma 0 = none).
    pub bias_gm_correlation_time_s: f64,
    /// The angle random walk the filter assumes, rad/√s (`None`: the truth's).
    pub assumed_arw_rad_per_sqrt_s: Option<f64>,
    /// The rate random walk the filter assumes, rad/√s³ (`None`: the truth's).
    pub assumed_rrw_rad_per_sqrt_s3: Option<f64>,
}

/// The peak of a first-order Gauss-Markov process's Allan deviation over its
/// 1σ, `max_T σ_A(T)/σ` (module docs; the numeric maximum of the closed form).
pub const GM_ALLAN_PEAK_RATIO: f64 = 0.617_364_283_144_441_3;
/// Where that peak is: `T/τ`.
pub const GM_ALLAN_PEAK_T_OVER_TAU: f64 = 1.892_617_893_367_818_8;

impl GyroModel {
    /// A gyro with only the Farrenkopf noises and initial bias (no
    /// truth-only errors, no bias instability, filter tuned to the truth).
    pub fn farrenkopf(
        arw_rad_per_sqrt_s: f64,
        rrw_rad_per_sqrt_s3: f64,
        initial_bias_sigma_rad_per_s: f64,
        sample_period_s: f64,
    ) -> Self {
        Self {
            arw_rad_per_sqrt_s,
            rrw_rad_per_sqrt_s3,
            initial_bias_sigma_rad_per_s,
            sample_period_s,
            scale_factor_sigma: 0.0,
            misalignment_sigma_rad: 0.0,
            bias_gm_sigma_rad_per_s: 0.0,
            bias_gm_correlation_time_s: 0.0,
            assumed_arw_rad_per_sqrt_s: None,
            assumed_rrw_rad_per_sqrt_s3: None,
        }
    }

    /// The stationary 1σ of a first-order Gauss-Markov bias whose Allan
    /// deviation peaks at `allan_floor_rad_per_s` (a datasheet's bias
    /// instability read as the curve's floor): `σ = B / 0.61736`. The peak
    /// does not depend on τ (it sits at `T = 1.8926 τ`).
    pub fn gauss_markov_sigma_from_allan_floor(allan_floor_rad_per_s: f64) -> f64 {
        allan_floor_rad_per_s / GM_ALLAN_PEAK_RATIO
    }

    /// True when the truth has a Gauss-Markov bias (bias instability).
    pub fn has_gauss_markov_bias(&self) -> bool {
        self.bias_gm_sigma_rad_per_s > 0.0 && self.bias_gm_correlation_time_s > 0.0
    }

    /// The angle random walk the filter assumes, rad/√s.
    pub fn filter_arw(&self) -> f64 {
        self.assumed_arw_rad_per_sqrt_s
            .unwrap_or(self.arw_rad_per_sqrt_s)
    }

    /// The rate random walk the filter assumes, rad/√s³.
    pub fn filter_rrw(&self) -> f64 {
        self.assumed_rrw_rad_per_sqrt_s3
            .unwrap_or(self.rrw_rad_per_sqrt_s3)
    }

    /// True when the filter's assumed noises differ from the truth's.
    pub fn filter_mismatched(&self) -> bool {
        self.filter_arw() != self.arw_rad_per_sqrt_s
            || self.filter_rrw() != self.rrw_rad_per_sqrt_s3
    }
}

impl std::fmt::Debug for GyroModel {
    /// As derived, with the bias-instability and filter-tuning fields only
    /// when they are set, so the text (and the Monte Carlo fingerprint made
    /// from it) of a gyro without them is what it was before they existed.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut d = f.debug_struct("GyroModel");
        d.field("arw_rad_per_sqrt_s", &self.arw_rad_per_sqrt_s)
            .field("rrw_rad_per_sqrt_s3", &self.rrw_rad_per_sqrt_s3)
            .field(
                "initial_bias_sigma_rad_per_s",
                &self.initial_bias_sigma_rad_per_s,
            )
            .field("sample_period_s", &self.sample_period_s)
            .field("scale_factor_sigma", &self.scale_factor_sigma)
            .field("misalignment_sigma_rad", &self.misalignment_sigma_rad);
        if self.bias_gm_sigma_rad_per_s != 0.0 || self.bias_gm_correlation_time_s != 0.0 {
            d.field("bias_gm_sigma_rad_per_s", &self.bias_gm_sigma_rad_per_s)
                .field(
                    "bias_gm_correlation_time_s",
                    &self.bias_gm_correlation_time_s,
                );
        }
        if let Some(v) = self.assumed_arw_rad_per_sqrt_s {
            d.field("assumed_arw_rad_per_sqrt_s", &v);
        }
        if let Some(v) = self.assumed_rrw_rad_per_sqrt_s3 {
            d.field("assumed_rrw_rad_per_sqrt_s3", &v);
        }
        d.finish()
    }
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
#[derive(Clone, Copy, PartialEq)]
pub struct TrackerNoise {
    /// Sample period, s.
    pub sample_period_s: f64,
    /// Noise-equivalent angle per cross-boresight axis, rad.
    pub nea_cross_rad: f64,
    /// Noise-equivalent angle about the boresight, rad.
    pub nea_about_boresight_rad: f64,
    /// Constant bias per cross-boresight axis, rad (unestimated by the
    /// filter).
    pub bias_rad: f64,
    /// Constant bias about the boresight, rad (unestimated; equal to
    /// `bias_rad` unless the scenario gives it apart).
    pub bias_about_boresight_rad: f64,
}

impl std::fmt::Debug for TrackerNoise {
    /// As derived, without `bias_about_boresight_rad` when it equals
    /// `bias_rad` (an isotropic bias, the only kind before it existed), so
    /// the text of such a setup, and the Monte Carlo fingerprint made from
    /// it, is unchanged.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut d = f.debug_struct("TrackerNoise");
        d.field("sample_period_s", &self.sample_period_s)
            .field("nea_cross_rad", &self.nea_cross_rad)
            .field("nea_about_boresight_rad", &self.nea_about_boresight_rad)
            .field("bias_rad", &self.bias_rad);
        if self.bias_about_boresight_rad.to_bits() != self.bias_rad.to_bits() {
            d.field("bias_about_boresight_rad", &self.bias_about_boresight_rad);
        }
        d.finish()
    }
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

    /// Constant-bias covariance in tracker axes, `diag(β_c², β_c², β_a²)`.
    pub fn bias_covariance_tracker(&self) -> nalgebra::Matrix3<f64> {
        nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(
            self.bias_rad.powi(2),
            self.bias_rad.powi(2),
            self.bias_about_boresight_rad.powi(2),
        ))
    }

    /// True when either bias is non-zero.
    pub fn has_bias(&self) -> bool {
        self.bias_rad > 0.0 || self.bias_about_boresight_rad > 0.0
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

    /// The Allan variance of a stationary process with autocorrelation `r`,
    /// by quadrature (Simpson, `n` intervals): `σ_A² = Var(ȳ) − Cov(ȳ₀, ȳ₁)`
    /// with `Var(ȳ) = T⁻² ∫_{−T}^{T} (T−|u|) r(u) du` and
    /// `Cov = T⁻² ∫_0^{2T} (T−|u−T|) r(u) du`. Independent of the closed form.
    fn allan_by_quadrature(r: impl Fn(f64) -> f64, t: f64, n: usize) -> f64 {
        let simpson = |f: &dyn Fn(f64) -> f64, a: f64, b: f64| {
            let h = (b - a) / n as f64;
            let mut s = f(a) + f(b);
            for i in 1..n {
                s += f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
            }
            s * h / 3.0
        };
        let var = 2.0 * simpson(&|u| (t - u) * r(u), 0.0, t);
        let cov = simpson(&|u| (t - (u - t).abs()) * r(u), 0.0, t)
            + simpson(&|u| (t - (u - t).abs()) * r(u), t, 2.0 * t);
        (var - cov) / (t * t)
    }

    #[test]
    fn val_gauss_markov_allan_peak_and_floor_conversion() {
        let (sigma, tau) = (2.0e-6, 300.0);
        let r = |u: f64| sigma * sigma * (-u.abs() / tau).exp();
        // The closed form (module docs) agrees with the quadrature.
        let closed = |t: f64| {
            let x = t / tau;
            2.0 * sigma * sigma / x
                * (1.0 - (3.0 - 4.0 * (-x).exp() + (-2.0 * x).exp()) / (2.0 * x))
        };
        for x in [0.1, 0.5, 1.0, 1.9, 4.0, 20.0] {
            let q = allan_by_quadrature(r, x * tau, 2000);
            assert!((q / closed(x * tau) - 1.0).abs() < 1e-8, "T/τ = {x}: {q}");
        }
        // The quadrature's maximum over T (golden section) is the constants'.
        let (mut a, mut b) = (0.5 * tau, 5.0 * tau);
        let g = (5f64.sqrt() - 1.0) / 2.0;
        let f = |t: f64| allan_by_quadrature(r, t, 2000);
        for _ in 0..80 {
            let (c, d) = (b - g * (b - a), a + g * (b - a));
            if f(c) > f(d) {
                b = d;
            } else {
                a = c;
            }
        }
        let t_peak = 0.5 * (a + b);
        let peak_ratio = f(t_peak).sqrt() / sigma;
        assert!(
            (t_peak / tau - GM_ALLAN_PEAK_T_OVER_TAU).abs() < 1e-4,
            "{t_peak}"
        );
        assert!(
            (peak_ratio - GM_ALLAN_PEAK_RATIO).abs() < 1e-9,
            "{peak_ratio}"
        );
        // A floor read off the curve converts back to the σ that made it.
        let floor = f(t_peak).sqrt();
        let s = GyroModel::gauss_markov_sigma_from_allan_floor(floor);
        assert!((s / sigma - 1.0).abs() < 1e-9);
    }

    #[test]
    fn debug_text_without_new_fields_is_unchanged() {
        let g = GyroModel::farrenkopf(1.0, 2.0, 3.0, 0.25);
        assert_eq!(
            format!("{g:?}"),
            "GyroModel { arw_rad_per_sqrt_s: 1.0, rrw_rad_per_sqrt_s3: 2.0, \
             initial_bias_sigma_rad_per_s: 3.0, sample_period_s: 0.25, \
             scale_factor_sigma: 0.0, misalignment_sigma_rad: 0.0 }"
        );
        let mut h = g;
        h.bias_gm_sigma_rad_per_s = 1e-6;
        h.assumed_rrw_rad_per_sqrt_s3 = Some(4.0);
        let t = format!("{h:?}");
        assert!(t.contains("bias_gm_sigma_rad_per_s") && t.contains("assumed_rrw"));
        assert!(!h.filter_mismatched() || h.filter_rrw() == 4.0);
        assert!(h.filter_mismatched() && !g.filter_mismatched());
    }
}
