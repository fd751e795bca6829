//! The covariance state at one update epoch: what a Monte Carlo that starts
//! there needs to draw its runs from ([`crate::montecarlo::RunPlan::starting_at`]).
//!
//! At an epoch `t0` (after its update) the analysis knows the filter's own
//! covariance `P(t0)` (deterministic: every run's filter carries it) and the
//! joint true-error covariance `Z(t0)` of `[x, truth-only states]`, with
//! `x = [φ, Δb]` the filter's error (truth minus estimate) and the
//! truth-only states in the order of [`TruthLayout`]. For the linear model
//! the runs' state at `t0` is Gaussian, zero-mean (no harmonics) with
//! covariance `Z(t0)`; what happens after `t0` depends on the past only
//! through that state, so a run started at `t0` from `N(0, Z(t0))` has, from
//! `t0` on, exactly the distribution of a run started at 0.
//!
//! With carried calibration states (`[filter.estimate]`) the filter's error
//! `x` holds them too (the error of each: truth minus estimate), in the
//! joint state's first rows as in the filter's, and `P(t0)` is the whole
//! filter covariance ([`CovarianceSnapshot::filter_covariance_full`]).
//!
//! `Z` is the total truth pass's matrix: every source in one propagation
//! (the budget's per-source passes sum to it, given the gains).

use nalgebra::{DMatrix, Matrix6};

use super::LinearModel;

/// Where the truth-only states sit in the joint true-error covariance
/// (column offsets of 3- or 9-state blocks; rows 0-5 are `x = [φ, Δb]`).
#[derive(Debug, Clone, PartialEq)]
pub struct TruthLayout {
    /// Size of the joint state.
    pub n: usize,
    /// Per channel: its constant error block (3 states, tracker axes), the
    /// tracker bias β and the head misalignment μ together (they enter the
    /// residual alike, `C (β + μ)`, so the analysis carries their sum),
    /// when the truth has either.
    pub tracker_constant: Vec<Option<usize>>,
    /// The gyro scale factors and misalignments `u = [sx, sy, sz, mxy,
    /// mxz, myx, myz, mzx, mzy]` (9 states), when the truth has them.
    pub gyro_scale_misalignment: Option<usize>,
    /// The gyro's Gauss-Markov bias (3 states, rad/s), when it has one.
    pub gyro_gauss_markov: Option<usize>,
    /// Per channel: its field-of-view Gauss-Markov error (3 states, tracker
    /// axes), when modelled.
    pub fov: Vec<Option<usize>>,
}

impl TruthLayout {
    pub(super) fn of(truth: &LinearModel) -> Self {
        Self {
            n: truth.nx,
            tracker_constant: truth.bias_cols.clone(),
            gyro_scale_misalignment: truth.gyro_cols,
            gyro_gauss_markov: truth.gyro_gm_cols,
            fov: truth.fov_cols.iter().map(|c| c.map(|(f, _)| f)).collect(),
        }
    }
}

/// The analysis's state at one update epoch, after its update.
#[derive(Debug, Clone, PartialEq)]
pub struct CovarianceSnapshot {
    /// The epoch, s (run time).
    pub t_s: f64,
    /// Index of the epoch (0-based: epoch i is at (i + 1)·T_update).
    pub epoch: usize,
    /// The filter's a-posteriori covariance `P(t0)` of the six states.
    pub filter_covariance: Matrix6<f64>,
    /// The filter's whole a-posteriori covariance, the six and the carried
    /// calibration states in [`super::CarriedLayout`] order (6 × 6, equal
    /// to `filter_covariance`, without carried states).
    pub filter_covariance_full: DMatrix<f64>,
    /// The joint a-posteriori true-error covariance `Z(t0)` of `[x,
    /// truth-only states]` ([`TruthLayout`]).
    pub true_covariance: DMatrix<f64>,
    /// Its state order.
    pub layout: TruthLayout,
}

impl CovarianceSnapshot {
    pub(super) fn take(
        t_s: f64,
        epoch: usize,
        p: &DMatrix<f64>,
        z: &DMatrix<f64>,
        truth: &LinearModel,
    ) -> Self {
        Self {
            t_s,
            epoch,
            filter_covariance: Matrix6::from_fn(|i, j| p[(i, j)]),
            filter_covariance_full: p.clone(),
            true_covariance: z.clone(),
            layout: TruthLayout::of(truth),
        }
    }
}
