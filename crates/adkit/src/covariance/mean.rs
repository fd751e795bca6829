//! The error's mean under the heads' deterministic harmonics
//! ([`crate::sensors::Harmonic`]).
//!
//! A known input does not add covariance: it shifts the error's mean. With
//! the filter's gains fixed, the mean `m = E[e]` of the truth's joint error
//! state follows the same window map as the covariance, driven by the
//! harmonic seen at each sample:
//!
//! ```text
//! y = B m + d,    d_c = Σ_{tᵢ in the window} C_c h_c(tᵢ)   (the residual-sum rows of channel c)
//! m⁺ = y_x − K̃ y_s   (K̃ = [K; 0]; no update: m⁺ = y_x)
//! ```
//!
//! Every other error source is zero-mean, so `m` is the whole mean, and the
//! true error is `m + N(0, P_true)`: its bound per axis is `|m| + 3σ`
//! (the report combines the peak `|m|` and the peak 3σ over the last
//! orbit, both a priori: an upper bound on `max_t (|m(t)| + 3σ(t))`).

use nalgebra::{DMatrix, DVector, Vector3};

use super::{CovarianceSetup, WindowMap};

/// The error's mean under the trackers' harmonics (truth minus estimate,
/// state order: attitude rad, bias rad/s).
#[derive(Debug, Clone, PartialEq)]
pub struct MeanError {
    /// Largest `|mean|` a priori over the peak window (the last orbit).
    pub peak_abs_prior: [f64; 6],
    /// Largest `|mean|` a posteriori over the peak window.
    pub peak_abs_post: [f64; 6],
    /// The a-priori mean at each stored epoch (parallel to
    /// `CovarianceResult::epochs`).
    pub prior: Vec<[f64; 6]>,
    /// The a-posteriori mean at each stored epoch.
    pub post: Vec<[f64; 6]>,
}

/// The mean's propagation, stepped with the truth passes.
pub(super) struct MeanPass {
    m: DVector<f64>,
    y: DVector<f64>,
    out: MeanError,
}

impl MeanPass {
    /// A pass when some channel has harmonics (the mean starts at zero).
    pub(super) fn new(setup: &CovarianceSetup, nx: usize, max_n: usize) -> Option<Self> {
        setup
            .channels
            .iter()
            .any(|c| c.errors.has_harmonics())
            .then(|| Self {
                m: DVector::zeros(nx),
                y: DVector::zeros(max_n),
                out: MeanError {
                    peak_abs_prior: [0.0; 6],
                    peak_abs_post: [0.0; 6],
                    prior: Vec::new(),
                    post: Vec::new(),
                },
            })
    }

    /// One window through the truth's `map` with this window's sample
    /// times `samples` (per channel) and the filter's `gain`; `in_peak`
    /// counts it for the peaks, `keep` stores it.
    pub(super) fn step(
        &mut self,
        map: &WindowMap,
        setup: &CovarianceSetup,
        samples: &[Vec<f64>],
        gain: Option<&DMatrix<f64>>,
        in_peak: bool,
        keep: bool,
    ) {
        let active = map.active.iter().map(|&(c, _)| c);
        self.step_rows(&map.b, active, setup, samples, gain, in_peak, keep);
    }

    /// [`MeanPass::step`] through a window map `[x; s]` ← `b x` whose
    /// residual rows start with 3-row blocks of the tracker channels
    /// `active`, in that order (other rows after them, such as two-axis
    /// channels', have no harmonic input).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn step_rows(
        &mut self,
        b: &DMatrix<f64>,
        active: impl Iterator<Item = usize>,
        setup: &CovarianceSetup,
        samples: &[Vec<f64>],
        gain: Option<&DMatrix<f64>>,
        in_peak: bool,
        keep: bool,
    ) {
        let nx = self.m.len();
        let n = b.nrows();
        let mut y = self.y.rows_mut(0, n);
        y.gemv(1.0, b, &self.m, 0.0);
        for (ai, c) in active.enumerate() {
            let ch = &setup.channels[c];
            if !ch.errors.has_harmonics() {
                continue;
            }
            let sum = samples[c]
                .iter()
                .fold(Vector3::zeros(), |a, &t| a + ch.errors.harmonic_value(t));
            let d = ch.dcm_body_from_sensor * sum;
            for i in 0..3 {
                y[nx + 3 * ai + i] += d[i];
            }
        }
        let prior: [f64; 6] = std::array::from_fn(|i| y[i]);
        self.m.copy_from(&y.rows(0, nx));
        if let Some(k) = gain {
            let m = n - nx;
            for i in 0..k.nrows() {
                self.m[i] -= (0..m).map(|l| k[(i, l)] * y[nx + l]).sum::<f64>();
            }
        }
        let post: [f64; 6] = std::array::from_fn(|i| self.m[i]);
        if in_peak {
            for i in 0..6 {
                self.out.peak_abs_prior[i] = self.out.peak_abs_prior[i].max(prior[i].abs());
                self.out.peak_abs_post[i] = self.out.peak_abs_post[i].max(post[i].abs());
            }
        }
        if keep {
            self.out.prior.push(prior);
            self.out.post.push(post);
        }
    }

    pub(super) fn finish(self) -> MeanError {
        self.out
    }
}
