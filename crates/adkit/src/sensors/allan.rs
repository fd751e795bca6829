//! Allan variance of the gyro error model: the closed form of each noise
//! term, and the overlapping Allan-deviation estimator of a sampled rate
//! series with its confidence interval.
//!
//! All values are SI: rates in rad/s, cluster times `T` in s, angle random
//! walk `N` in rad/√s, rate random walk `K` in rad/√s³ (conventions points
//! 1-2). The Allan variance of a rate `ω(t)` at cluster time `T` is
//! `σ²(T) = ½ E[(ω̄ₖ₊₁ − ω̄ₖ)²]`, with `ω̄ₖ` the average of `ω` over the
//! `k`-th interval of length `T` (IEEE Std 952-1997, Annex C).
//!
//! **Closed forms** (IEEE Std 952-1997 Annex C; El-Sheimy, Hou & Niu 2008,
//! IEEE Trans. Instrum. Meas. 57(1)):
//! - angle random walk (white rate noise of two-sided density `N²`):
//!   `σ² = N²/T`;
//! - rate random walk (`ḃ` white of density `K²`): `σ² = K²T/3`;
//! - first-order Gauss-Markov bias of sigma `σ` and correlation time `τ`,
//!   autocorrelation `R(t) = σ² e^{−|t|/τ}`. With `a = T/τ`,
//!   `Var(ω̄) = (2/T²)∫₀ᵀ (T−t) R(t) dt = 2σ²τ²(a − 1 + e^{−a})/T²` and the
//!   covariance of adjacent averages `(1/T²)∫₀²ᵀ (T−|t−T|) R(t) dt =
//!   σ²τ²(1 − e^{−a})²/T²`, so
//!   `σ²_A(T) = Var − Cov = (σ²τ²/T²)(2a − 3 + 4e^{−a} − e^{−2a})`,
//!   El-Sheimy et al.'s eq. with `q_c = 2σ²/τ`. For `T ≪ τ` it is
//!   `(2/3)σ²T/τ`, a rate random walk of `K² = 2σ²/τ`; for `T ≫ τ` it is
//!   `2σ²τ/T`, an angle random walk of `N² = 2σ²τ`. Its peak, found
//!   numerically by [`gauss_markov_peak`], is `0.617364σ` at `T = 1.892618τ`.
//!
//! The terms are independent, so a model's Allan variance is their sum
//! ([`AllanModel::avar`]).
//!
//! **Estimator.** [`overlapping_adev`] is the fully overlapping estimator
//! (IEEE Std 952-1997 eq. C.9; NIST SP 1065, Riley 2008, eq. 11) from
//! cumulative sums, `O(n)` per cluster size with no allocation inside the
//! loop. Its confidence interval ([`adev_interval`]) is the χ² interval with
//! the equivalent degrees of freedom of the "simple approximate formulae" of
//! NIST SP 1065 Table 5 (Howe, Allan & Barnes 1981) for the dominant power
//! law ([`edf_overlapping`]), and the χ² quantiles by Wilson & Hilferty
//! (1931).

use crate::sensors::GyroModel;

/// Allan variance of an angle random walk `n` (rad/√s) at cluster time `t`
/// (s): `n²/t`, (rad/s)².
pub fn allan_variance_arw(n: f64, t: f64) -> f64 {
    n * n / t
}

/// Allan variance of a rate random walk `k` (rad/√s³) at cluster time `t`
/// (s): `k²t/3`, (rad/s)².
pub fn allan_variance_rrw(k: f64, t: f64) -> f64 {
    k * k * t / 3.0
}

/// `2a − 3 + 4e^{−a} − e^{−2a}`, by its series `Σₙ≥₃ (−1)ⁿ(4 − 2ⁿ)aⁿ/n!`
/// for small `a` (the closed form cancels there).
fn gm_shape(a: f64) -> f64 {
    if a < 0.5 {
        a * a * gm_series_over_a2(a)
    } else {
        2.0 * a - 3.0 + 4.0 * (-a).exp() - (-2.0 * a).exp()
    }
}

/// Allan variance at cluster time `t` (s) of a first-order Gauss-Markov
/// process of steady-state sigma `sigma` (rad/s) and correlation time `tau`
/// (s): `(σ²τ²/T²)(2a − 3 + 4e^{−a} − e^{−2a})`, `a = T/τ` (see the module
/// docs for the derivation). Zero when `sigma` is zero or `tau` is not
/// positive (no such term).
pub fn allan_variance_gauss_markov(sigma: f64, tau: f64, t: f64) -> f64 {
    if sigma == 0.0 || tau <= 0.0 {
        return 0.0;
    }
    let a = t / tau;
    sigma * sigma * gm_shape_over_a2(a)
}

/// `Σ_{n≥3} (−1)ⁿ (4 − 2ⁿ) aⁿ⁻²/n!`: the series of [`gm_shape`] divided
/// by `a²`, for `a < 0.5` (30 terms reach rounding there).
fn gm_series_over_a2(a: f64) -> f64 {
    let mut sum = 0.0;
    let mut term = 0.5; // aⁿ⁻²/n! at n = 2
    let mut two_n = 4.0;
    for n in 3..30 {
        term *= a / n as f64;
        two_n *= 2.0;
        let sign = if n % 2 == 0 { 1.0 } else { -1.0 };
        sum += sign * (4.0 - two_n) * term;
    }
    sum
}

/// `gm_shape(a)/a²`, finite for every `a ≥ 0`: for small `a` summed as a
/// series in `a` itself (`2a/3 − a²/2 + …`), so that `a²` never
/// underflows to a `0/0` (a correlation time of 1e300 s); for large `a`
/// as `(2a − 3 + …)/a²` with `a²` only where it stays finite.
fn gm_shape_over_a2(a: f64) -> f64 {
    if a < 0.5 {
        gm_series_over_a2(a)
    } else if a < 1e150 {
        gm_shape(a) / (a * a)
    } else {
        // 2/a to within 3/a², which no f64 resolves here.
        2.0 / a
    }
}

pub use crate::numeric::golden_section_min;

/// The peak of a Gauss-Markov process's Allan deviation relative to its
/// sigma, and where it is: `(σ_A,max/σ, T/τ)` = `(0.617364, 1.892618)`, by
/// golden section on `ln(T/τ)`.
pub fn gauss_markov_peak() -> (f64, f64) {
    let (ln_a, neg) = golden_section_min(
        |ln_a| {
            let a = ln_a.exp();
            -(gm_shape(a) / (a * a)).sqrt()
        },
        (0.1f64).ln(),
        (10.0f64).ln(),
        1e-10,
    );
    (-neg, ln_a.exp())
}

/// One term's Allan variances at a cluster time, (rad/s)².
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AllanTerms {
    /// Angle random walk.
    pub arw: f64,
    /// Rate random walk.
    pub rrw: f64,
    /// Gauss-Markov bias.
    pub gauss_markov: f64,
}

impl AllanTerms {
    /// Their sum, the model's Allan variance.
    pub fn total(&self) -> f64 {
        self.arw + self.rrw + self.gauss_markov
    }
}

/// The Allan-variance model of a gyro: angle random walk, rate random walk
/// and an optional Gauss-Markov bias (SI, 1σ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AllanModel {
    /// Angle random walk N, rad/√s.
    pub arw_rad_per_sqrt_s: f64,
    /// Rate random walk K, rad/√s³.
    pub rrw_rad_per_sqrt_s3: f64,
    /// Gauss-Markov sigma, rad/s (0 = none).
    pub gm_sigma_rad_per_s: f64,
    /// Gauss-Markov correlation time, s.
    pub gm_correlation_time_s: f64,
}

impl AllanModel {
    /// The model of a [`GyroModel`] (its scale factor, misalignment and
    /// initial bias do not enter the Allan variance at zero rate).
    pub fn from_gyro(g: &GyroModel) -> Self {
        Self {
            arw_rad_per_sqrt_s: g.arw_rad_per_sqrt_s,
            rrw_rad_per_sqrt_s3: g.rrw_rad_per_sqrt_s3,
            gm_sigma_rad_per_s: g.bias_gm_sigma_rad_per_s,
            gm_correlation_time_s: g.bias_gm_correlation_time_s,
        }
    }

    /// True when the model has a Gauss-Markov term.
    pub fn has_gauss_markov(&self) -> bool {
        self.gm_sigma_rad_per_s > 0.0 && self.gm_correlation_time_s > 0.0
    }

    /// Each term's Allan variance at `t`, (rad/s)².
    pub fn terms(&self, t: f64) -> AllanTerms {
        AllanTerms {
            arw: allan_variance_arw(self.arw_rad_per_sqrt_s, t),
            rrw: allan_variance_rrw(self.rrw_rad_per_sqrt_s3, t),
            gauss_markov: allan_variance_gauss_markov(
                self.gm_sigma_rad_per_s,
                self.gm_correlation_time_s,
                t,
            ),
        }
    }

    /// The model's Allan variance at `t`, (rad/s)².
    pub fn avar(&self, t: f64) -> f64 {
        self.terms(t).total()
    }

    /// The local log-log slope `d ln σ²/d ln T` of the model at `t` (−1 for
    /// angle random walk, +1 for rate random walk), by a central difference.
    pub fn log_slope(&self, t: f64) -> f64 {
        let h: f64 = 1e-3;
        let (lo, hi) = (self.avar(t * (-h).exp()), self.avar(t * h.exp()));
        (hi.ln() - lo.ln()) / (2.0 * h)
    }

    /// The floor of the model's Allan deviation on `[t_min, t_max]`:
    /// `(T, σ_A)` at its smallest, from a grid of 40 points per decade
    /// refined by golden section in `ln T` around the best one.
    pub fn floor(&self, t_min: f64, t_max: f64) -> (f64, f64) {
        let (l0, l1) = (t_min.ln(), t_max.ln());
        let steps = (((l1 - l0) / std::f64::consts::LN_10) * 40.0)
            .ceil()
            .max(2.0) as usize;
        let h = (l1 - l0) / steps as f64;
        let f = |l: f64| self.avar(l.exp());
        let best = (0..=steps)
            .map(|i| l0 + h * i as f64)
            .min_by(|a, b| f(*a).total_cmp(&f(*b)))
            .unwrap_or(l0);
        let (l, v) = golden_section_min(f, (best - h).max(l0), (best + h).min(l1), 1e-9);
        (l.exp(), v.sqrt())
    }
}

/// The overlapping Allan deviation at one cluster size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdevEstimate {
    /// Samples per cluster, m.
    pub cluster_size: usize,
    /// Cluster time `T = m·dt`, s.
    pub cluster_time_s: f64,
    /// The estimated Allan variance, (rad/s)².
    pub avar: f64,
    /// Its square root, rad/s.
    pub adev: f64,
    /// Number of (overlapping) squared differences averaged, `n − 2m + 1`.
    pub terms: usize,
}

/// The fully overlapping Allan deviation of the rate samples `samples`
/// (each the average over its period `dt`, s) at each of `cluster_sizes`
/// (sizes with `2m > n` or `m = 0` are skipped):
///
/// ```text
/// σ²(m·dt) = 1/(2m²(n − 2m + 1)) Σₖ (Sₖ₊₂ₘ − 2Sₖ₊ₘ + Sₖ)²,  Sₖ = Σ_{i<k} (yᵢ − y₀)
/// ```
///
/// (the offset `y₀` does not change the differences and keeps the sums
/// small). One allocation of the `n + 1` cumulative sums, then `O(n)` per
/// cluster size without allocation.
pub fn overlapping_adev(samples: &[f64], dt: f64, cluster_sizes: &[usize]) -> Vec<AdevEstimate> {
    let n = samples.len();
    let y0 = samples.first().copied().unwrap_or(0.0);
    let mut cum = Vec::with_capacity(n + 1);
    let mut s = 0.0;
    cum.push(0.0);
    for y in samples {
        s += y - y0;
        cum.push(s);
    }
    cluster_sizes
        .iter()
        .copied()
        .filter(|&m| m > 0 && 2 * m <= n)
        .map(|m| {
            let terms = n - 2 * m + 1;
            let mut acc = 0.0;
            for k in 0..terms {
                let d = cum[k + 2 * m] - 2.0 * cum[k + m] + cum[k];
                acc += d * d;
            }
            let mf = m as f64;
            let avar = acc / (2.0 * mf * mf * terms as f64);
            AdevEstimate {
                cluster_size: m,
                cluster_time_s: mf * dt,
                avar,
                adev: avar.sqrt(),
                terms,
            }
        })
        .collect()
}

/// A power-law rate noise, for the estimator's degrees of freedom.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PowerLaw {
    /// White rate noise (angle random walk; white FM, α = 0), σ² ∝ T⁻¹.
    White,
    /// Flicker rate noise (the bias-instability floor; flicker FM, α = −1), σ² ∝ T⁰.
    Flicker,
    /// Random-walk rate noise (rate random walk; random-walk FM, α = −2), σ² ∝ T.
    RandomWalk,
}

impl PowerLaw {
    /// The power law nearest a local log-log slope `d ln σ²/d ln T`.
    pub fn from_log_slope(slope: f64) -> Self {
        if slope < -0.5 {
            PowerLaw::White
        } else if slope > 0.5 {
            PowerLaw::RandomWalk
        } else {
            PowerLaw::Flicker
        }
    }
}

/// Equivalent χ² degrees of freedom of the overlapping Allan variance of
/// `n_samples` rate samples at cluster size `m`, by the simple approximate
/// formulae of NIST SP 1065 (Riley 2008) Table 5 (Howe, Allan & Barnes
/// 1981), with `N = n_samples + 1` phase points:
/// - white FM: `(3(N−1)/(2m) − 2(N−2)/N) · 4m²/(4m²+5)`;
/// - flicker FM: `2(N−2)²/(2.3N − 4.9)` at `m = 1`, else `5N²/(4m(N+3m))`;
/// - random-walk FM: `(N−2)/(m(N−3)²) · ((N−1)² − 3m(N−1) + 4m²)`.
pub fn edf_overlapping(law: PowerLaw, n_samples: usize, m: usize) -> f64 {
    let n = n_samples as f64 + 1.0;
    let m = m as f64;
    match law {
        PowerLaw::White => {
            (3.0 * (n - 1.0) / (2.0 * m) - 2.0 * (n - 2.0) / n) * 4.0 * m * m / (4.0 * m * m + 5.0)
        }
        PowerLaw::Flicker if m == 1.0 => 2.0 * (n - 2.0).powi(2) / (2.3 * n - 4.9),
        PowerLaw::Flicker => 5.0 * n * n / (4.0 * m * (n + 3.0 * m)),
        PowerLaw::RandomWalk => {
            (n - 2.0) / (m * (n - 3.0).powi(2))
                * ((n - 1.0).powi(2) - 3.0 * m * (n - 1.0) + 4.0 * m * m)
        }
    }
}

/// The standard normal quantile of a two-sided 95 % interval.
pub const Z_95: f64 = 1.959_963_984_540_054;

/// The χ² quantile of `nu` degrees of freedom at the standard normal
/// quantile `z` (e.g. `±Z_95` for 97.5 % and 2.5 %), by Wilson & Hilferty
/// (1931): `ν (1 − 2/(9ν) + z √(2/(9ν)))³` (clamped at a small positive
/// value for very small `ν`).
pub fn chi_square_quantile(nu: f64, z: f64) -> f64 {
    let c = 2.0 / (9.0 * nu);
    let base = (1.0 - c + z * c.sqrt()).max(1e-3);
    nu * base.powi(3)
}

/// The two-sided χ² confidence interval of an Allan deviation `adev`
/// estimated with `edf` degrees of freedom at normal quantile `z` (`Z_95`
/// for 95 %): `(adev √(ν/χ²_{hi}), adev √(ν/χ²_{lo}))`.
pub fn adev_interval(adev: f64, edf: f64, z: f64) -> (f64, f64) {
    let hi_q = chi_square_quantile(edf, z.abs());
    let lo_q = chi_square_quantile(edf, -z.abs());
    (adev * (edf / hi_q).sqrt(), adev * (edf / lo_q).sqrt())
}

/// Integer cluster sizes from 1 to `m_max`, about `per_decade` per decade
/// (logarithmically spaced, duplicates removed), ascending.
pub fn log_cluster_sizes(m_max: usize, per_decade: usize) -> Vec<usize> {
    let mut out: Vec<usize> = Vec::new();
    if m_max == 0 {
        return out;
    }
    let decades = (m_max as f64).log10();
    let count = (decades * per_decade as f64).ceil() as usize;
    for i in 0..=count {
        let m = (10f64.powf(i as f64 / per_decade as f64)).round() as usize;
        let m = m.clamp(1, m_max);
        if out.last() != Some(&m) {
            out.push(m);
        }
    }
    if out.last() != Some(&m_max) {
        out.push(m_max);
    }
    out
}

/// One point of the model curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AllanCurvePoint {
    /// Cluster time, s.
    pub cluster_time_s: f64,
    /// Each term's Allan variance, (rad/s)².
    pub terms: AllanTerms,
    /// The model's Allan deviation, rad/s.
    pub adev_rad_per_s: f64,
}

impl AllanCurvePoint {
    /// Each term's share of the model's Allan variance (ARW, RRW, GM), summing to 1.
    pub fn shares(&self) -> [f64; 3] {
        let t = self.terms.total();
        if t > 0.0 {
            [
                self.terms.arw / t,
                self.terms.rrw / t,
                self.terms.gauss_markov / t,
            ]
        } else {
            [0.0; 3]
        }
    }
}

/// A datasheet point on the curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DatasheetPoint {
    /// Where it is read, s.
    pub cluster_time_s: f64,
    /// The Allan deviation there, rad/s.
    pub adev_rad_per_s: f64,
}

/// The datasheet points of a model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AllanDatasheet {
    /// The angle random walk: the `N·T^{−1/2}` line at `T = 1 h`, where its
    /// Allan deviation in deg/h equals N in deg/√h. None when N is zero.
    pub arw: Option<DatasheetPoint>,
    /// The rate random walk: the `K·(T/3)^{1/2}` line at `T = 3 h`, where
    /// its Allan deviation in deg/h equals K in deg/h/√h. None when K is zero.
    pub rrw: Option<DatasheetPoint>,
    /// The floor of the whole model's Allan deviation (the bias
    /// instability as a datasheet quotes it) over the curve's span.
    pub floor: DatasheetPoint,
    /// The Gauss-Markov term's own peak, `0.617364σ` at `1.892618τ`, when present.
    pub gauss_markov_peak: Option<DatasheetPoint>,
}

/// The simulated check at one cluster time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AllanSimPoint {
    /// Samples per cluster (of the stored, possibly block-averaged, series).
    pub cluster_size: usize,
    /// Cluster time, s.
    pub cluster_time_s: f64,
    /// The simulated overlapping Allan deviation, the three axes pooled, rad/s.
    pub adev_rad_per_s: f64,
    /// Lower end of its confidence interval, rad/s.
    pub lower_rad_per_s: f64,
    /// Upper end, rad/s.
    pub upper_rad_per_s: f64,
    /// Equivalent degrees of freedom (the three axes' sum).
    pub edf: f64,
    /// The power law the degrees of freedom assume (the model's local slope).
    pub power_law: PowerLaw,
    /// The model's Allan deviation, rad/s.
    pub model_adev_rad_per_s: f64,
}

impl AllanSimPoint {
    /// True when the model lies inside the confidence interval.
    pub fn model_within(&self) -> bool {
        self.lower_rad_per_s <= self.model_adev_rad_per_s
            && self.model_adev_rad_per_s <= self.upper_rad_per_s
    }
}

/// The truth gyro's simulated Allan deviation against the model.
#[derive(Debug, Clone, PartialEq)]
pub struct AllanSimCheck {
    /// Simulated length, s.
    pub duration_s: f64,
    /// Gyro samples simulated per axis.
    pub gyro_samples: usize,
    /// Consecutive gyro samples averaged into each stored sample (1 = none;
    /// the average of period averages is the average over the longer period,
    /// so the stored series is exact at the longer period).
    pub block: usize,
    /// Period of the stored series, s.
    pub stored_period_s: f64,
    /// Seed of the random stream.
    pub seed: u64,
    /// Confidence level of the intervals (0.95).
    pub confidence: f64,
    /// One point per cluster time.
    pub points: Vec<AllanSimPoint>,
}

impl AllanSimCheck {
    /// How many cluster times have the model inside the interval.
    pub fn within_count(&self) -> usize {
        self.points.iter().filter(|p| p.model_within()).count()
    }
}

/// The `adkit gyro allan` study: the model curve, its datasheet points and
/// the simulated check.
#[derive(Debug, Clone, PartialEq)]
pub struct AllanStudy {
    /// The model.
    pub model: AllanModel,
    /// The gyro's sample period, s.
    pub sample_period_s: f64,
    /// The curve at log-spaced cluster times (multiples of the sample period).
    pub curve: Vec<AllanCurvePoint>,
    /// The datasheet points.
    pub datasheet: AllanDatasheet,
    /// The simulated check.
    pub sim: AllanSimCheck,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gm_allan_variance_is_finite_for_every_correlation_time() {
        // Against the closed form where it is well conditioned, and the
        // limits 2σ²a/3 (T ≪ τ: a random walk of the bias) and 2σ²/a
        // (T ≫ τ: white noise) at the extremes, where a² under- or
        // overflows.
        let sigma = 1e-6;
        for (tau, t) in [
            (1e300, 1.0),
            (1e300, 1e6),
            (1e-300, 1e3),
            (1.0, 1e200),
            (100.0, 30.0),
        ] {
            let v = allan_variance_gauss_markov(sigma, tau, t);
            assert!(v.is_finite() && v >= 0.0, "tau {tau} t {t}: {v}");
            let a = t / tau;
            let want = if a < 1e-3 {
                sigma * sigma * 2.0 * a / 3.0
            } else if a > 1e3 {
                sigma * sigma * 2.0 / a
            } else {
                sigma * sigma * (2.0 * a - 3.0 + 4.0 * (-a).exp() - (-2.0 * a).exp()) / (a * a)
            };
            assert!(
                (v - want).abs() <= 1e-3 * want,
                "tau {tau} t {t}: {v:e} vs {want:e}"
            );
        }
        // The series and the closed form agree where they meet.
        for a in [0.499f64, 0.5] {
            let closed = (2.0 * a - 3.0 + 4.0 * (-a).exp() - (-2.0 * a).exp()) / (a * a);
            assert!((gm_shape_over_a2(a) - closed).abs() < 1e-12 * closed, "{a}");
        }
    }

    #[test]
    fn gm_series_joins_the_closed_form() {
        for a in [0.49f64, 0.5, 0.51] {
            let closed = 2.0 * a - 3.0 + 4.0 * (-a).exp() - (-2.0 * a).exp();
            assert!((gm_shape(a) - closed).abs() < 1e-14 * closed.abs().max(1e-3));
        }
    }

    #[test]
    fn cluster_sizes_are_increasing_and_bounded() {
        let m = log_cluster_sizes(1000, 10);
        assert_eq!((m[0], *m.last().unwrap()), (1, 1000));
        assert!(m.windows(2).all(|w| w[0] < w[1]));
        assert!(log_cluster_sizes(0, 10).is_empty());
    }
}
