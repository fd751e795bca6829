//! The headline numbers of one covariance case ([`CovarianceSummary`]) and
//! the fast way to get them without stepping the whole run.
//!
//! # The fast solvers
//!
//! The window map is time-invariant for a constant body rate, so with no
//! outage the filter and true-error covariances reach a steady state:
//!
//! - the filter covariance `P` solves the windowed Riccati equation
//!   ([`steady::dare_windowed`], doubling) on the transient's own full-window
//!   map, with its correlated process and measurement noise;
//! - the true error splits exactly as `e = e₀ + G c`: `e₀` is the error the
//!   filter's own model predicts (covariance `P`, since the truth's noises
//!   and initial errors are the filter's) and `G` the sensitivity to the
//!   truth-only constant states `c` (tracker biases, gyro scale factor and
//!   misalignment), `G⁺ = M G + M_c` with the closed loop `M = A − K H`.
//!   At steady state `G = (I − M)⁻¹ M_c` (a linear solve) and the true
//!   covariance is `P + G Z_cc Gᵀ`;
//! - each noise source's share of `P` solves a Stein equation
//!   `P_k = M P_k Mᵀ + T Q_k Tᵀ` ([`steady::stein`]), the initial errors'
//!   shares are zero, and each constant source's share is `G Z_cc,k Gᵀ`.
//!
//! With outages (periodic or not) the run ends in a state that depends
//! only on the last stretch of the schedule, because the closed loop
//! forgets: after `n` updating windows a wrong start shrinks like
//! `‖Mⁿ‖`. The run is therefore started from the steady state enough
//! updating windows before the last orbit for that to fall below 1e-8
//! ([`steady::Stein::memory_windows`]), and the remaining windows are
//! stepped exactly as the transient schedule has them (the same sample
//! patterns and window maps), in the split form above. When that stretch
//! reaches back to the start of the run, the stepping starts from the true
//! initial covariances and is the transient itself.
//!
//! Long runs of the full or the blind window are applied at once by their
//! exact `N`-window formulas ([`runs`]): before the last orbit whole runs,
//! in it only the budget shares (`P` and `G` are stepped window by window
//! there, for the peaks). The window maps are built with the model's
//! structure ([`window`]). Without the budget (`compute_budget = false`)
//! the shares are skipped altogether.

use nalgebra::{DMatrix, Matrix6, Matrix6x3, SMatrix};

use std::collections::HashMap;

use super::steady::{dare_windowed, stein};
use super::*;

mod runs;
mod window;
use runs::{BlindRun, FullRun};
use window::build_window_structured;

/// Tolerance on the closed loop's memory (max entry of `Mⁿ`) before the
/// stepped stretch.
const MEMORY_TOL: f64 = 1e-8;

/// How to compute a [`CovarianceSummary`] (`covariance.method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SummaryMethod {
    /// The fast solvers where they apply, else the transient run.
    #[default]
    Auto,
    /// The fast solvers only; an error where they do not apply.
    Steady,
    /// Step the whole run, window by window ([`run`]).
    Transient,
}

/// The headline numbers of one covariance case, as `adkit covariance
/// --json` prints them (SI, 1σ or variances).
#[derive(Debug, Clone, PartialEq)]
pub struct CovarianceSummary {
    /// True-error 1σ at the end of the run (a posteriori).
    pub final_true_sigma: StateSigma,
    /// Filter 1σ at the end of the run (a posteriori).
    pub final_filter_sigma: StateSigma,
    /// Largest a-priori true-error 1σ over the peak window (the last orbit).
    pub peak_true_prior_sigma: StateSigma,
    /// Largest a-priori filter 1σ over the peak window.
    pub peak_filter_prior_sigma: StateSigma,
    /// End-of-run a-posteriori true-error variance per present source, in
    /// [`Source::ALL`] order (empty for a run without the budget).
    pub budget: Vec<(Source, StateVariance)>,
    /// End-of-run a-posteriori true-error variance, all sources (the
    /// budget table's total row).
    pub budget_total: StateVariance,
    /// The largest `|mean|` a priori over the peak window under the
    /// trackers' harmonics, state order (rad, rad/s), when some head has
    /// them ([`MeanError`]).
    pub mean_error_peak_abs: Option<[f64; 6]>,
    /// The carried calibration states' prior, filter and true 1σ at the
    /// end of the run, when `[filter.estimate]` carries some
    /// ([`CovarianceResult::estimated`]; empty otherwise, and always from
    /// the fast solvers, which are the 6-state filter's).
    pub estimated: Vec<super::EstimatedState>,
}

impl CovarianceResult {
    /// The headline numbers of this run.
    pub fn summary(&self) -> CovarianceSummary {
        CovarianceSummary {
            final_true_sigma: self.final_true_sigma(),
            final_filter_sigma: self.final_filter_sigma(),
            peak_true_prior_sigma: self.peak_true_prior_sigma(),
            peak_filter_prior_sigma: self.peak_filter_prior_sigma(),
            budget: self.budget.clone(),
            budget_total: self
                .epochs
                .last()
                .map_or_else(Default::default, |e| e.true_post),
            mean_error_peak_abs: self.mean_error.as_ref().map(|m| m.peak_abs_prior),
            estimated: self.estimated.clone(),
        }
    }
}

/// The headline numbers of one case, by `method`, with the error budget
/// when `setup.compute_budget` (else `budget` is empty and the shares are
/// not computed; every other number is the same).
///
/// `Transient` runs [`run`]; `Steady` uses the fast solvers
/// (module docs) and fails with [`CovarianceError::Setup`] where they do
/// not apply (no stabilising steady state, e.g. a gyro without noise);
/// `Auto` falls back to the transient there.
pub fn summary(
    setup: &CovarianceSetup,
    method: SummaryMethod,
) -> Result<CovarianceSummary, CovarianceError> {
    let transient = || {
        let mut s = setup.clone();
        // Only the last orbit is needed for the peaks.
        s.max_stored_epochs = 1;
        run(&s).map(|r| r.summary())
    };
    if !setup.estimate.all_ignored() {
        // The fast solvers are the 6-state filter's.
        return match method {
            SummaryMethod::Steady => Err(CovarianceError::Setup(
                "the steady-state solvers do not apply to a filter that estimates or \
                 considers calibration states; use covariance.method = \"transient\" or \"auto\""
                    .into(),
            )),
            _ => transient(),
        };
    }
    match method {
        SummaryMethod::Transient => transient(),
        SummaryMethod::Steady => fast(setup)?.map(|f| f.0).ok_or_else(|| {
            CovarianceError::Setup(
                "the steady-state solvers do not apply to this case (no stabilising \
                 steady state, more than four measurement channels, a varying \
                 body rate, a tracker field-of-view error or harmonic, a gyro \
                 bias instability or a filter tuned to other noises than the \
                 truth's); use \
                 covariance.method = \"transient\" or \"auto\""
                    .into(),
            )
        }),
        SummaryMethod::Auto => match fast(setup)? {
            Some((s, _)) => Ok(s),
            None => transient(),
        },
    }
}

/// A window's gain `K` and `Y_xs`.
type GainAndCross = (DMatrix<f64>, DMatrix<f64>);

/// One window's map in the split form: the filter's blocks and the
/// truth-only columns, with each noise source's blocks.
struct SplitMap {
    /// Residual rows (3 per active channel).
    m: usize,
    a: Matrix6<f64>,
    /// `a` as a dynamic matrix, for products with the residual blocks.
    a_d: DMatrix<f64>,
    q: Matrix6<f64>,
    h: DMatrix<f64>,
    s: DMatrix<f64>,
    r: DMatrix<f64>,
    /// Noise blocks per source (ARW, RRW, tracker noise).
    qk: [Matrix6<f64>; 3],
    sk: [DMatrix<f64>; 3],
    rk: [DMatrix<f64>; 3],
    /// Truth-only columns of the state rows (6×nc) and residual rows (m×nc).
    a_c: DMatrix<f64>,
    h_c: DMatrix<f64>,
}

/// The filter's window map from the truth's (`nx_t` truth states): the
/// rows and columns of the six filter states and the residual sums.
fn filter_part(tm: &WindowMap, nx_t: usize) -> WindowMap {
    let n_t = tm.b.nrows();
    let m = n_t - nx_t;
    let keep: Vec<usize> = (0..6).chain(nx_t..n_t).collect();
    let n = keep.len();
    let sub = |q: &DMatrix<f64>| DMatrix::from_fn(n, n, |i, j| q[(keep[i], keep[j])]);
    let b = DMatrix::from_fn(6 + m, 6, |i, j| tm.b[(keep[i], j)]);
    WindowMap {
        active: tm.active.clone(),
        bt: b.transpose(),
        b,
        q: [sub(&tm.q[0]), sub(&tm.q[1]), sub(&tm.q[2])],
        q_fov: None,
        q_gm: None,
        q_total: sub(&tm.q_total),
    }
}

fn block6(m: &DMatrix<f64>) -> Matrix6<f64> {
    Matrix6::from_fn(|i, j| m[(i, j)])
}

impl SplitMap {
    fn new(fm: &WindowMap, tm: &WindowMap, nx_t: usize) -> Self {
        let n = fm.b.nrows();
        let m = n - 6;
        let nc = nx_t - 6;
        let split = |q: &DMatrix<f64>| {
            (
                block6(q),
                q.view((0, 6), (6, m)).into_owned(),
                q.view((6, 6), (m, m)).into_owned(),
            )
        };
        let (q, s, r) = split(&fm.q_total);
        let parts = [split(&fm.q[0]), split(&fm.q[1]), split(&fm.q[2])];
        let [p0, p1, p2] = parts;
        Self {
            m,
            a: block6(&fm.b),
            a_d: fm.b.rows(0, 6).into_owned(),
            q,
            h: fm.b.rows(6, m).into_owned(),
            s,
            r,
            qk: [p0.0, p1.0, p2.0],
            sk: [p0.1, p1.1, p2.1],
            rk: [p0.2, p1.2, p2.2],
            a_c: tm.b.view((0, 6), (6, nc)).into_owned(),
            h_c: tm.b.view((nx_t, 6), (m, nc)).into_owned(),
        }
    }

    /// The gain `K = Y_xs Y_ss⁻¹` for posterior `p`, and `Y_xs` (None
    /// without an update).
    fn gain(&self, p: &Matrix6<f64>, t_end: f64) -> Result<Option<GainAndCross>, CovarianceError> {
        if self.m == 0 {
            return Ok(None);
        }
        let pd = DMatrix::from_fn(6, 6, |i, j| p[(i, j)]);
        let ph = &pd * self.h.transpose();
        let yxs = &self.a_d * &ph + &self.s;
        let yss = &self.h * &ph + &self.r;
        let chol = yss.cholesky().ok_or(CovarianceError::NotPositiveDefinite {
            which: "filter",
            t_s: t_end,
        })?;
        let k = chol.solve(&yxs.transpose()).transpose();
        Ok(Some((k, yxs)))
    }

    /// Closed loop `M = A − K H` (A without an update).
    fn closed_loop(&self, k: Option<&DMatrix<f64>>) -> Matrix6<f64> {
        match k {
            Some(k) => self.a - block6(&(k * &self.h)),
            None => self.a,
        }
    }

    /// Noise source `i`'s input `T Q_i Tᵀ` (6×6) with `T = [I, −K]`.
    fn noise(&self, i: usize, k: Option<&DMatrix<f64>>) -> Matrix6<f64> {
        match k {
            Some(k) => {
                let ks = k * self.sk[i].transpose();
                let krk = k * &self.rk[i] * k.transpose();
                self.qk[i] - block6(&ks) - block6(&ks.transpose()) + block6(&krk)
            }
            None => self.qk[i],
        }
    }
}

/// The state of the split recursion: the filter posterior, each noise
/// source's and initial error's share of it, and the sensitivity to the
/// truth-only constants.
struct SplitState {
    p: Matrix6<f64>,
    /// Shares of ARW, RRW, tracker noise.
    p_noise: [Matrix6<f64>; 3],
    /// Shares of the initial attitude and bias errors.
    p_init: [Matrix6<f64>; 2],
    /// `G` (6×nc).
    g: DMatrix<f64>,
}

/// One window's map on fixed-size matrices, `M` residual rows.
struct FixedMap<const M: usize> {
    a: Matrix6<f64>,
    q: Matrix6<f64>,
    h: SMatrix<f64, M, 6>,
    s: SMatrix<f64, 6, M>,
    r: SMatrix<f64, M, M>,
    qk: [Matrix6<f64>; 3],
    sk: [SMatrix<f64, 6, M>; 3],
    rk: [SMatrix<f64, M, M>; 3],
    /// Truth-only columns in blocks of three.
    a_c: Vec<Matrix6x3<f64>>,
    h_c: Vec<SMatrix<f64, M, 3>>,
}

impl<const M: usize> FixedMap<M> {
    fn new(sm: &SplitMap) -> Self {
        let fix = |d: &DMatrix<f64>| SMatrix::<f64, 6, M>::from_fn(|i, j| d[(i, j)]);
        let fix_r = |d: &DMatrix<f64>| SMatrix::<f64, M, M>::from_fn(|i, j| d[(i, j)]);
        let nb = sm.a_c.ncols() / 3;
        Self {
            a: sm.a,
            q: sm.q,
            h: SMatrix::from_fn(|i, j| sm.h[(i, j)]),
            s: fix(&sm.s),
            r: fix_r(&sm.r),
            qk: sm.qk,
            sk: [fix(&sm.sk[0]), fix(&sm.sk[1]), fix(&sm.sk[2])],
            rk: [fix_r(&sm.rk[0]), fix_r(&sm.rk[1]), fix_r(&sm.rk[2])],
            a_c: (0..nb)
                .map(|b| Matrix6x3::from_fn(|i, j| sm.a_c[(i, 3 * b + j)]))
                .collect(),
            h_c: (0..nb)
                .map(|b| SMatrix::from_fn(|i, j| sm.h_c[(i, 3 * b + j)]))
                .collect(),
        }
    }
}

/// A window map by its number of residual rows (0 to 4 channels).
enum StepMap {
    M0(Box<FixedMap<0>>),
    M3(Box<FixedMap<3>>),
    M6(Box<FixedMap<6>>),
    M9(Box<FixedMap<9>>),
    M12(Box<FixedMap<12>>),
}

impl StepMap {
    fn new(sm: &SplitMap) -> Option<Self> {
        Some(match sm.m {
            0 => Self::M0(Box::new(FixedMap::new(sm))),
            3 => Self::M3(Box::new(FixedMap::new(sm))),
            6 => Self::M6(Box::new(FixedMap::new(sm))),
            9 => Self::M9(Box::new(FixedMap::new(sm))),
            12 => Self::M12(Box::new(FixedMap::new(sm))),
            _ => return None,
        })
    }
}

/// [`SplitState`] on fixed-size blocks, for stepping.
#[derive(Clone)]
struct FixedState {
    p: Matrix6<f64>,
    /// Shares of ARW and RRW, stepped; the tracker noise's is set at the end.
    p_noise: [Matrix6<f64>; 3],
    p_init: [Matrix6<f64>; 2],
    g: Vec<Matrix6x3<f64>>,
    /// Scratch for the a-priori `g` of a step (kept, so no step allocates).
    g_prior: Vec<Matrix6x3<f64>>,
    /// Whether the initial errors' shares are nonzero (stepped from the start).
    step_init: bool,
    /// Whether the shares are stepped at all (the error budget is wanted).
    budget: bool,
}

/// The running peaks (filter, true) and the constants' variances.
type Peaks<'a> = Option<(&'a mut ([f64; 6], [f64; 6]), &'a [f64])>;

impl FixedState {
    /// One window: the split form of the transient's filter and truth steps.
    fn step<const M: usize>(
        &mut self,
        map: &FixedMap<M>,
        peaks: Peaks,
        t_end: f64,
    ) -> Result<(), CovarianceError> {
        let a = &map.a;
        let prior_f = a * self.p * a.transpose() + map.q;
        let mut g_prior = std::mem::take(&mut self.g_prior);
        g_prior.clear();
        g_prior.extend(self.g.iter().zip(&map.a_c).map(|(g, ac)| a * g + ac));
        if let Some(((pf, pt), z)) = peaks {
            for i in 0..6 {
                let extra: f64 = g_prior
                    .iter()
                    .enumerate()
                    .map(|(b, g)| {
                        (0..3)
                            .map(|j| g[(i, j)].powi(2) * z[3 * b + j])
                            .sum::<f64>()
                    })
                    .sum();
                pf[i] = pf[i].max(prior_f[(i, i)].sqrt());
                pt[i] = pt[i].max((prior_f[(i, i)] + extra).sqrt());
            }
        }
        if M == 0 {
            self.p = prior_f;
            // The tracker-noise share (the last) is the rest of P, at the end.
            let shares = if self.budget { 2 } else { 0 };
            for (pn, qk) in self.p_noise.iter_mut().zip(&map.qk).take(shares) {
                *pn = a * *pn * a.transpose() + qk;
            }
            if self.step_init && self.budget {
                for pi in &mut self.p_init {
                    *pi = a * *pi * a.transpose();
                }
            }
            std::mem::swap(&mut self.g, &mut g_prior);
        } else {
            let ph = self.p * map.h.transpose();
            let yxs = a * ph + map.s;
            let yss = map.h * ph + map.r;
            let chol = yss.cholesky().ok_or(CovarianceError::NotPositiveDefinite {
                which: "filter",
                t_s: t_end,
            })?;
            let k: SMatrix<f64, 6, M> = chol.solve(&yxs.transpose()).transpose();
            let p = prior_f - k * yxs.transpose();
            self.p = 0.5 * (p + p.transpose());
            let m = a - k * map.h;
            let shares = if self.budget { 2 } else { 0 };
            for i in 0..shares {
                let ks = k * map.sk[i].transpose();
                let w = map.qk[i] - ks - ks.transpose() + k * map.rk[i] * k.transpose();
                self.p_noise[i] = m * self.p_noise[i] * m.transpose() + w;
            }
            if self.step_init && self.budget {
                for pi in &mut self.p_init {
                    *pi = m * *pi * m.transpose();
                }
            }
            for ((g, gp), hc) in self.g.iter_mut().zip(&g_prior).zip(&map.h_c) {
                *g = gp - k * (map.h * *g + hc);
            }
        }
        self.g_prior = g_prior;
        if self.p.iter().any(|v| !v.is_finite()) || (0..6).any(|i| self.p[(i, i)] <= 0.0) {
            return Err(CovarianceError::NotPositiveDefinite {
                which: "filter",
                t_s: t_end,
            });
        }
        Ok(())
    }
}

impl Schedule {
    /// [`Schedule::window`] with the truth's maps built by
    /// [`build_window_structured`] and the filter's taken from them.
    fn window_structured(
        &mut self,
        truth: &LinearModel,
        setup: &CovarianceSetup,
        t0: f64,
    ) -> usize {
        self.sample_pattern(setup, t0);
        if let Some(&i) = self.cache.get(&self.key) {
            return i;
        }
        let t_up = setup.update_interval_s;
        let i = self.maps.len();
        let tm = build_window_structured(truth, &setup.channels, &self.samples, t0, t_up);
        self.maps.push(filter_part(&tm, truth.nx));
        self.truth_maps.push(tm);
        self.cache.insert(self.key.clone(), i);
        i
    }
}

/// A run of identical updating windows for [`run`]: the window's exact
/// `N`-window formulas ([`FullRun`], about the window's own steady state)
/// applied to the transient's filter covariance and total truth pass in
/// the split form `e = e₀ + G c`.
///
/// The truth pass's joint covariance is `Z = [[P + G Σ Gᵀ, G Σ], [Σ Gᵀ,
/// Σ]]` with `P` the filter covariance (the truth's noises and initial
/// errors are the filter's) and `Σ` the constants' covariance, which no
/// window changes and which starts diagonal; so `G = Z_xc Σ⁻¹` column by
/// column (a column of a constant with zero variance does not matter and
/// is taken zero), the run moves `P` and `G`, and `Z`'s first six rows and
/// columns are rebuilt from them. Only for setups whose truth has that
/// form (see [`run`]).
pub(super) struct SplitJump {
    run: FullRun,
}

impl SplitJump {
    /// The tables of the filter's map `fm` and the truth's `tm` (`nx_t`
    /// truth states); `None` where they do not apply (no update, more than
    /// four channels, no stabilising steady state).
    pub(super) fn new(fm: &WindowMap, tm: &WindowMap, nx_t: usize) -> Option<Self> {
        let split = SplitMap::new(fm, tm, nx_t);
        let nc = nx_t - 6;
        if split.m == 0 || nc % 3 != 0 {
            return None;
        }
        let p_ss = dare_windowed(&split.a, &split.q, &split.h, &split.s, &split.r)?;
        let (k, _) = split.gain(&p_ss, 0.0).ok()??;
        let m_ss = split.closed_loop(Some(&k));
        // G = (I − M)⁻¹ M_c, M_c = A_c − K H_c.
        let g_ss: Vec<Matrix6x3<f64>> = if nc > 0 {
            let m_c = &split.a_c - &k * &split.h_c;
            let i_m = DMatrix::from_fn(6, 6, |i, j| f64::from(u8::from(i == j)) - m_ss[(i, j)]);
            let g = i_m.lu().solve(&m_c)?;
            (0..nc / 3)
                .map(|b| Matrix6x3::from_fn(|i, j| g[(i, 3 * b + j)]))
                .collect()
        } else {
            Vec::new()
        };
        let x_ss = [Matrix6::zeros(); 2];
        let run = match StepMap::new(&split)? {
            StepMap::M0(_) => None,
            StepMap::M3(m) => FullRun::new(&*m, &p_ss, x_ss, g_ss),
            StepMap::M6(m) => FullRun::new(&*m, &p_ss, x_ss, g_ss),
            StepMap::M9(m) => FullRun::new(&*m, &p_ss, x_ss, g_ss),
            StepMap::M12(m) => FullRun::new(&*m, &p_ss, x_ss, g_ss),
        }?;
        Some(Self { run })
    }

    /// `n` windows applied to the filter covariance `p` (6×6) and the
    /// total truth pass's `z`; false, with both untouched, where the
    /// formulas fail (a singular run, a non-finite result) or `z`'s
    /// constants block is not diagonal.
    pub(super) fn apply(&mut self, p: &mut DMatrix<f64>, z: &mut DMatrix<f64>, n: usize) -> bool {
        let nx = z.nrows();
        let nc = nx - 6;
        let sigma: Vec<f64> = (0..nc).map(|j| z[(6 + j, 6 + j)]).collect();
        let diagonal = (0..nc).all(|i| (0..nc).all(|j| i == j || z[(6 + i, 6 + j)] == 0.0));
        if !diagonal || sigma.iter().any(|v| v.is_nan() || *v < 0.0) {
            return false;
        }
        let g: Vec<Matrix6x3<f64>> = (0..nc / 3)
            .map(|b| {
                Matrix6x3::from_fn(|i, j| {
                    let s = sigma[3 * b + j];
                    if s > 0.0 {
                        z[(i, 6 + 3 * b + j)] / s
                    } else {
                        0.0
                    }
                })
            })
            .collect();
        let mut st = FixedState {
            p: block6(p),
            p_noise: [Matrix6::zeros(); 3],
            p_init: [Matrix6::zeros(); 2],
            g_prior: Vec::with_capacity(g.len()),
            g,
            step_init: false,
            budget: false,
        };
        if self.run.apply(&mut st, n).is_none()
            || !st
                .p
                .iter()
                .chain(st.g.iter().flat_map(|g| g.iter()))
                .all(|v| v.is_finite())
        {
            return false;
        }
        let p_new = 0.5 * (st.p + st.p.transpose());
        // Z_xc = G Σ, Z_xx = P + G Σ Gᵀ.
        let mut gs = DMatrix::<f64>::zeros(6, nc);
        for (b, gb) in st.g.iter().enumerate() {
            for j in 0..3 {
                for i in 0..6 {
                    gs[(i, 3 * b + j)] = gb[(i, j)] * sigma[3 * b + j];
                }
            }
        }
        let mut zxx = DMatrix::from_fn(6, 6, |i, j| p_new[(i, j)]);
        for (b, gb) in st.g.iter().enumerate() {
            for j in 0..3 {
                let s = sigma[3 * b + j];
                for c in 0..6 {
                    for r in 0..6 {
                        zxx[(r, c)] += gb[(r, j)] * s * gb[(c, j)];
                    }
                }
            }
        }
        for c in 0..6 {
            for r in 0..6 {
                z[(r, c)] = 0.5 * (zxx[(r, c)] + zxx[(c, r)]);
                p[(r, c)] = p_new[(r, c)];
            }
            for j in 0..nc {
                z[(c, 6 + j)] = gs[(c, j)];
                z[(6 + j, c)] = gs[(c, j)];
            }
        }
        true
    }
}

/// The error budget of [`run`] in the split form
/// ([`CovarianceSetup::split_budget`]), stepped beside the filter instead
/// of one full truth pass per source.
///
/// Where the split `e = e₀ + G c` holds (the truth's noises and initial
/// errors are the filter's, its extra states constants), a source's truth
/// pass has a simple form. A noise source or an initial error has no
/// constants, so its joint covariance is its 6×6 share `X` of the filter
/// covariance, `X ← M X Mᵀ + T Q_k Tᵀ` (`M = A − K H`, `T = [I, −K]`,
/// with the window's filter gain; `X ← A X Aᵀ + Q_k` without an update),
/// which is the same recursion on the six rows the pass reads. A constant
/// source `s` (tracker bias, gyro scale factor or misalignment, head
/// misalignment) has `X = G Σ_s Gᵀ` with the total pass's sensitivity `G =
/// Z_xc Σ⁻¹` and the source's own diagonal `Σ_s`, read at the end.
pub(super) struct SplitBudget {
    /// Shares of the filter covariance: ARW, RRW, tracker noise.
    noise: [Matrix6<f64>; 3],
    /// Shares of the initial attitude and bias errors.
    init: [Matrix6<f64>; 2],
    /// The split of each window map met (by map index, in one generation
    /// of the schedule's maps).
    maps: HashMap<usize, SplitMap>,
    generation: u64,
}

impl SplitBudget {
    /// The shares at the start of the run: the initial errors' only.
    pub(super) fn new(setup: &CovarianceSetup) -> Self {
        let (var_att, var_bias) = initial_variances(setup);
        let mut init = [Matrix6::zeros(); 2];
        for i in 0..3 {
            init[0][(i, i)] = var_att;
            init[1][(i + 3, i + 3)] = var_bias;
        }
        Self {
            noise: [Matrix6::zeros(); 3],
            init,
            maps: HashMap::new(),
            generation: 0,
        }
    }

    /// One window: the filter's map `fm` and the truth's `tm` (`nx_t`
    /// states), map `idx` of the schedule's `generation`, with the
    /// filter's `gain` (none without an update).
    pub(super) fn step(
        &mut self,
        generation: u64,
        idx: usize,
        fm: &WindowMap,
        tm: &WindowMap,
        nx_t: usize,
        gain: Option<&DMatrix<f64>>,
    ) {
        if generation != self.generation {
            self.maps.clear();
            self.generation = generation;
        }
        let split = self
            .maps
            .entry(idx)
            .or_insert_with(|| SplitMap::new(fm, tm, nx_t));
        let m = split.closed_loop(gain);
        let mt = m.transpose();
        for (i, x) in self.noise.iter_mut().enumerate() {
            let y = m * *x * mt + split.noise(i, gain);
            *x = 0.5 * (y + y.transpose());
        }
        for x in &mut self.init {
            let y = m * *x * mt;
            *x = 0.5 * (y + y.transpose());
        }
    }

    /// The budget of `sources` (the order of [`run`]'s passes) at the
    /// end: the shares, and each constant source's `G Σ_s Gᵀ` from the
    /// total pass's final joint covariance `z_total`.
    pub(super) fn finish(
        &self,
        sources: &[Source],
        setup: &CovarianceSetup,
        truth: &LinearModel,
        z_total: &DMatrix<f64>,
    ) -> Vec<(Source, StateVariance)> {
        let nc = truth.nx - 6;
        let diag = |m: &Matrix6<f64>| StateVariance::from_array(std::array::from_fn(|i| m[(i, i)]));
        sources
            .iter()
            .map(|&src| {
                let v = match src {
                    Source::AngleRandomWalk => diag(&self.noise[0]),
                    Source::RateRandomWalk => diag(&self.noise[1]),
                    Source::TrackerNoise => diag(&self.noise[2]),
                    Source::InitialAttitude => diag(&self.init[0]),
                    Source::InitialBias => diag(&self.init[1]),
                    _ => {
                        // G_ij = Z_xc,ij / Σ_j, so (G Σ_s Gᵀ)_ii = Σ_j
                        // Z_xc,ij² Σ_s,j / Σ_j².
                        let zs = initial_block(setup, truth, src);
                        StateVariance::from_array(std::array::from_fn(|i| {
                            (0..nc)
                                .map(|j| {
                                    let sigma = z_total[(6 + j, 6 + j)];
                                    let own = zs[(6 + j, 6 + j)];
                                    if sigma > 0.0 && own > 0.0 {
                                        z_total[(i, 6 + j)].powi(2) * own / sigma.powi(2)
                                    } else {
                                        0.0
                                    }
                                })
                                .sum()
                        }))
                    }
                };
                (src, v)
            })
            .collect()
    }
}

/// The full and the blind window's map indices, once met.
#[derive(Default, Clone, Copy)]
struct KnownWindows {
    full: Option<usize>,
    blind: Option<usize>,
}

/// The window starting at `t0` as the schedule has it, with two shortcuts:
/// a window that no outage of any channel touches is the full window, and
/// one that lies inside an outage of every channel is the blind window
/// (their map indices once met); only the others are looked up sample by
/// sample.
fn window_index(
    sched: &mut Schedule,
    known: &mut KnownWindows,
    truth: &LinearModel,
    setup: &CovarianceSetup,
    t0: f64,
) -> usize {
    let t_up = setup.update_interval_s;
    // Samples lie in (t0, t0 + t_up]; a margin keeps rounding on the safe side.
    let t1 = t0 + t_up * (1.0 + 1e-6);
    let mut untouched = true;
    let mut blind = true;
    for o in &sched.outage_index {
        let k = o.0.partition_point(|iv| iv.end_s <= t0);
        let touched = k < o.0.len() && o.0[k].start_s <= t1;
        untouched &= !touched;
        // Outages are half-open [start, end): inside when start < t0 and
        // end > t1.
        blind &= touched && o.0[k].start_s < t0 && o.0[k].end_s > t1;
    }
    let (slot, shortcut) = if untouched {
        (&mut known.full, true)
    } else if blind {
        (&mut known.blind, true)
    } else {
        (&mut known.full, false)
    };
    match (shortcut, *slot) {
        (true, Some(i)) => i,
        _ => {
            let i = sched.window_structured(truth, setup, t0);
            if shortcut {
                *slot = Some(i);
            }
            i
        }
    }
}

/// Runs of one map shorter than this are stepped window by window.
const MIN_RUN: usize = 8;

/// The full window's steady state, for its run tables.
struct FullSteady {
    p: Matrix6<f64>,
    /// ARW and RRW shares.
    x: [Matrix6<f64>; 2],
    g: Vec<Matrix6x3<f64>>,
}

/// The run tables met so far in one design: per blind map, and the full
/// window's (`None` inside once they proved not to apply).
#[derive(Default)]
struct RunCache {
    blind: HashMap<usize, BlindRun>,
    full: Option<Option<FullRun>>,
}

impl RunCache {
    /// Applies `len` windows of map `idx` (the full window when `is_full`)
    /// to `st` at once; false, with `st` untouched, where no tables apply.
    fn apply(
        &mut self,
        st: &mut FixedState,
        map: &StepMap,
        idx: usize,
        len: usize,
        is_full: bool,
        steady: &FullSteady,
    ) -> bool {
        if let StepMap::M0(m) = map {
            self.blind
                .entry(idx)
                .or_insert_with(|| BlindRun::new(m))
                .apply(st, len);
            return true;
        }
        if !is_full {
            return false;
        }
        let full = self.full.get_or_insert_with(|| {
            let (p, x, g) = (&steady.p, steady.x, steady.g.clone());
            match map {
                StepMap::M0(_) => None,
                StepMap::M3(m) => FullRun::new(&**m, p, x, g),
                StepMap::M6(m) => FullRun::new(&**m, p, x, g),
                StepMap::M9(m) => FullRun::new(&**m, p, x, g),
                StepMap::M12(m) => FullRun::new(&**m, p, x, g),
            }
        });
        let Some(full) = full else {
            return false;
        };
        let saved = st.clone();
        let finite = |st: &FixedState| {
            st.p.iter()
                .chain(st.g.iter().flat_map(|g| g.iter()))
                .chain(st.p_noise.iter().flat_map(|x| x.iter()))
                .all(|v| v.is_finite())
        };
        if full.apply(st, len).is_some() && finite(st) {
            true
        } else {
            *st = saved;
            false
        }
    }
}

/// `seq` as runs of equal entries: (entry, length).
fn run_lengths(seq: &[usize]) -> Vec<(usize, usize)> {
    let mut out: Vec<(usize, usize)> = Vec::new();
    for &i in seq {
        match out.last_mut() {
            Some((j, n)) if *j == i => *n += 1,
            _ => out.push((i, 1)),
        }
    }
    out
}

/// Builds the fixed-size maps of the schedule's maps up to `idx`; false
/// when one has more residual rows than the fixed-size steppers have.
fn ensure_maps(step_maps: &mut Vec<StepMap>, sched: &Schedule, idx: usize, nx_t: usize) -> bool {
    while step_maps.len() <= idx {
        let j = step_maps.len();
        let split = SplitMap::new(&sched.maps[j], &sched.truth_maps[j], nx_t);
        let Some(map) = StepMap::new(&split) else {
            return false;
        };
        step_maps.push(map);
    }
    true
}

/// One window of `map`.
fn step_one(
    fs: &mut FixedState,
    map: &StepMap,
    pk: Peaks,
    t_end: f64,
) -> Result<(), CovarianceError> {
    match map {
        StepMap::M0(m) => fs.step(m, pk, t_end),
        StepMap::M3(m) => fs.step(m, pk, t_end),
        StepMap::M6(m) => fs.step(m, pk, t_end),
        StepMap::M9(m) => fs.step(m, pk, t_end),
        StepMap::M12(m) => fs.step(m, pk, t_end),
    }
}

/// Which budget share each source is.
enum Share {
    Noise(usize),
    Init(usize),
    Constant(DMatrix<f64>),
}

/// The fast summary and the number of windows stepped, or `None` where the
/// solvers do not apply.
fn fast(setup: &CovarianceSetup) -> Result<Option<(CovarianceSummary, usize)>, CovarianceError> {
    fast_with(setup, MIN_RUN)
}

/// The fast summary (`summary`'s `Steady`), `None` where the solvers do
/// not apply.
pub(super) fn fast_summary(
    setup: &CovarianceSetup,
) -> Result<Option<CovarianceSummary>, CovarianceError> {
    Ok(fast(setup)?.map(|f| f.0))
}

/// [`fast`] with runs of at least `min_run` windows applied at once
/// (`usize::MAX`: every window stepped).
fn fast_with(
    setup: &CovarianceSetup,
    min_run: usize,
) -> Result<Option<(CovarianceSummary, usize)>, CovarianceError> {
    Ok(
        match fast_core(setup, min_run, MEMORY_TOL, FastTarget::Summary)? {
            Some(FastOut::Summary(s, n)) => Some((s, n)),
            _ => None,
        },
    )
}

/// Tolerance on the closed loop's memory before the state the transient's
/// tail starts from ([`split_state_at`]): tighter than [`MEMORY_TOL`], since
/// the sensitivity `G` forgets a wrong start only linearly (`‖Mⁿ‖`, not
/// `‖Mⁿ‖²` as `P` does), and the tail's series are compared epoch by epoch.
const START_MEMORY_TOL: f64 = 1e-13;

/// The split state at the start of window `w` (after window `w − 1`'s
/// update, at `w · T_update`) as the fast solvers find it: the steady
/// state when no outage touches the closed loop's memory before it, else
/// the stretch of the transient schedule before it stepped exactly from
/// the steady state (or from the true initial covariances when the
/// stretch reaches the start). `None` where the solvers do not apply
/// ([`summary`]'s `Steady` conditions). The budget's shares are not
/// stepped (ask with `compute_budget = false`: they are not computed).
pub(super) fn split_state_at(
    setup: &CovarianceSetup,
    w: usize,
) -> Result<Option<SplitStart>, CovarianceError> {
    Ok(
        match fast_core(setup, MIN_RUN, START_MEMORY_TOL, FastTarget::StateAt(w))? {
            Some(FastOut::State(s)) => Some(s),
            _ => None,
        },
    )
}

/// The split state at one update epoch ([`split_state_at`]): the filter
/// covariance, the sensitivity to the truth-only constants and their
/// covariance. The total truth pass's joint covariance is `[[P + G Σ Gᵀ,
/// G Σ], [Σ Gᵀ, Σ]]` ([`SplitStart::true_covariance`]).
pub(super) struct SplitStart {
    /// The filter's posterior `P` (6×6).
    pub(super) p: Matrix6<f64>,
    /// `G` (6×nc).
    g: DMatrix<f64>,
    /// `Σ`, the truth-only constants' covariance (nc×nc, diagonal).
    sigma: DMatrix<f64>,
}

impl SplitStart {
    /// The total truth pass's joint covariance `Z` of `[x, c]`.
    pub(super) fn true_covariance(&self) -> DMatrix<f64> {
        let nc = self.sigma.nrows();
        let mut z = DMatrix::<f64>::zeros(6 + nc, 6 + nc);
        let gs = &self.g * &self.sigma;
        let gsg = &gs * self.g.transpose();
        for c in 0..6 {
            for r in 0..6 {
                z[(r, c)] = self.p[(r, c)] + 0.5 * (gsg[(r, c)] + gsg[(c, r)]);
            }
        }
        for j in 0..nc {
            for i in 0..6 {
                z[(i, 6 + j)] = gs[(i, j)];
                z[(6 + j, i)] = gs[(i, j)];
            }
        }
        z.view_mut((6, 6), (nc, nc)).copy_from(&self.sigma);
        z
    }
}

/// What [`fast_core`] computes.
#[derive(Clone, Copy)]
enum FastTarget {
    /// The summary of the whole run.
    Summary,
    /// The split state at the start of this window.
    StateAt(usize),
}

/// [`fast_core`]'s answer for its [`FastTarget`].
enum FastOut {
    /// The summary and the number of windows stepped.
    Summary(CovarianceSummary, usize),
    /// The state.
    State(SplitStart),
}

/// The fast solvers (module docs) for `target`, with runs of at least
/// `min_run` windows applied at once and the stepped stretch reaching as
/// far back as `memory_tol` asks; `None` where they do not apply.
fn fast_core(
    setup: &CovarianceSetup,
    min_run: usize,
    memory_tol: f64,
    target: FastTarget,
) -> Result<Option<FastOut>, CovarianceError> {
    let t_up = setup.update_interval_s;
    if t_up.is_nan() || t_up <= 0.0 || setup.duration_s < t_up {
        return Err(CovarianceError::Setup(format!(
            "run of {} s is shorter than one update interval ({} s)",
            setup.duration_s, t_up
        )));
    }
    let n_windows = (setup.duration_s / t_up + 1e-9).floor() as usize;
    let n_peak = (setup.peak_window_s / t_up).ceil() as usize + 1;
    // The steady state needs a constant body rate; a varying one (a rate
    // history along a profile) is the transient's.
    if setup.body_rate.constant().is_none() {
        return Ok(None);
    }
    // The split `e = e₀ + G c` needs the truth's noises to be the filter's
    // and its extra states constant: a gyro bias instability (a
    // Gauss-Markov state) or a filter tuned to other noises is the
    // transient's.
    if setup.gyro.has_gauss_markov_bias() || setup.gyro.filter_mismatched() {
        return Ok(None);
    }
    let peak_window_start_s = (n_windows as f64 * t_up - setup.peak_window_s).max(0.0);
    let (_, truth) = models(setup);
    // A tracker field-of-view Gauss-Markov error is not a constant of the
    // split `P + G Z_cc Gᵀ`: such a case is the transient's (`Auto` falls
    // back to [`run`]).
    // Harmonics are carried as the error's mean, which only the transient
    // propagates: such a case is the transient's too.
    if truth.has_fov() || setup.channels.iter().any(|c| c.errors.has_harmonics()) {
        return Ok(None);
    }
    let nx_t = truth.nx;
    let nc = nx_t - 6;
    let budget = setup.compute_budget;

    // The full window (every sample valid), built as the transient builds
    // its first window.
    let full_samples: Vec<Vec<f64>> = setup
        .channels
        .iter()
        .map(|c| {
            let n_s = (t_up / c.noise.sample_period_s).round() as usize;
            (1..=n_s)
                .map(|i| i as f64 * c.noise.sample_period_s)
                .collect()
        })
        .collect();
    // The filter's map is the truth's without the truth-only states.
    let tm = build_window_structured(&truth, &setup.channels, &full_samples, 0.0, t_up);
    let fm = filter_part(&tm, nx_t);
    let full = SplitMap::new(&fm, &tm, nx_t);
    if full.m == 0 {
        return Ok(None);
    }
    let Some(p_ss) = dare_windowed(&full.a, &full.q, &full.h, &full.s, &full.r) else {
        return Ok(None);
    };
    let k_ss = full.gain(&p_ss, 0.0)?.map(|g| g.0);
    let k = k_ss.as_ref();
    let m_ss = full.closed_loop(k);
    let mut p_noise = [Matrix6::zeros(); 3];
    let mut memory = 0;
    // Without the budget one Stein solve gives the memory.
    for (i, pn) in p_noise
        .iter_mut()
        .enumerate()
        .take(if budget { 3 } else { 1 })
    {
        let Some(st) = stein(&m_ss, &full.noise(i, k), memory_tol) else {
            return Ok(None);
        };
        *pn = st.x;
        memory = st.memory_windows;
    }
    // G = (I − M)⁻¹ M_c, M_c = A_c − K H_c.
    let g_ss = if nc > 0 {
        let m_c = &full.a_c - k.map_or_else(|| DMatrix::zeros(6, nc), |k| k * &full.h_c);
        let i_m = DMatrix::from_fn(6, 6, |i, j| f64::from(u8::from(i == j)) - m_ss[(i, j)]);
        match i_m.lu().solve(&m_c) {
            Some(g) => g,
            None => return Ok(None),
        }
    } else {
        DMatrix::zeros(6, 0)
    };

    // Budget shares and the constants' covariance (the c block).
    let c_block = |src: Source| {
        let z = initial_block(setup, &truth, src);
        z.view((6, 6), (nc, nc)).into_owned()
    };
    let z_cc_total = c_block(Source::TrackerBias)
        + c_block(Source::ScaleFactor)
        + c_block(Source::Misalignment)
        + c_block(Source::TrackerMisalignment);
    let shares: Vec<(Source, Share)> = Source::ALL
        .into_iter()
        .filter(|s| budget && source_present(setup, *s))
        .map(|src| {
            let share = match src {
                Source::AngleRandomWalk => Share::Noise(0),
                Source::RateRandomWalk => Share::Noise(1),
                Source::TrackerNoise => Share::Noise(2),
                Source::InitialAttitude => Share::Init(0),
                Source::InitialBias => Share::Init(1),
                _ => Share::Constant(c_block(src)),
            };
            (src, share)
        })
        .collect();

    // The schedule: the first window of the stepped stretch. The stretch
    // holds the peak window and `memory` updating windows before it.
    let mut sched = Schedule::new(setup);
    // The full window is map 0 (every sample of every channel valid).
    let full_key: Vec<Vec<u32>> = full_samples
        .iter()
        .map(|s| (1..=s.len() as u32).collect())
        .collect();
    sched.cache.insert(full_key, 0);
    sched.maps.push(fm);
    sched.truth_maps.push(tm);
    // The stepped stretch ends where the peak window starts (the summary)
    // or at the state's window.
    let (peak_first, w_to) = match target {
        FastTarget::Summary => (n_windows.saturating_sub(n_peak), n_windows),
        FastTarget::StateAt(w) => (w.min(n_windows), w.min(n_windows)),
    };
    let mut w0 = peak_first.saturating_sub(memory);
    // No outage touches the stretch (with its memory): every window there is
    // full, and the answer is the steady state.
    let (t_from, t_to) = (w0 as f64 * t_up, w_to as f64 * t_up);
    let all_full = w0 > 0
        && sched
            .outage_index
            .iter()
            .all(|o| o.0.iter().all(|iv| iv.end_s <= t_from || iv.start_s > t_to));
    // The map index of each window of the stretch before the peak window,
    // met while counting its updating windows (backwards).
    let mut scanned = Vec::new();
    let mut known = KnownWindows::default();
    if !all_full {
        w0 = peak_first;
        let mut updating = 0;
        while w0 > 0 && updating < memory {
            w0 -= 1;
            let idx = window_index(&mut sched, &mut known, &truth, setup, w0 as f64 * t_up);
            scanned.push(idx);
            if !sched.maps[idx].active.is_empty() {
                updating += 1;
            }
        }
    }
    // In stepping order.
    scanned.reverse();

    let (var_att, var_bias) = initial_variances(setup);
    let sigma =
        |v: &Matrix6<f64>| StateSigma::from_array(std::array::from_fn(|i| v[(i, i)].sqrt()));
    let budget_of = |st: &SplitState| -> (Vec<(Source, StateVariance)>, StateVariance) {
        let diag = |m: &Matrix6<f64>| StateVariance::from_array(std::array::from_fn(|i| m[(i, i)]));
        let gzg = |z: &DMatrix<f64>| block6(&(&st.g * z * st.g.transpose()));
        let budget = shares
            .iter()
            .map(|(src, sh)| {
                let v = match sh {
                    Share::Noise(i) => diag(&st.p_noise[*i]),
                    Share::Init(i) => diag(&st.p_init[*i]),
                    Share::Constant(z) => diag(&gzg(z)),
                };
                (*src, v)
            })
            .collect();
        let total = diag(
            &(st.p
                + if nc > 0 {
                    gzg(&z_cc_total)
                } else {
                    Matrix6::zeros()
                }),
        );
        (budget, total)
    };

    if all_full {
        if let FastTarget::StateAt(_) = target {
            return Ok(Some(FastOut::State(SplitStart {
                p: p_ss,
                g: g_ss,
                sigma: z_cc_total,
            })));
        }
        // No outage in the stretch: the steady state itself.
        let st = SplitState {
            p: p_ss,
            p_noise,
            p_init: [Matrix6::zeros(); 2],
            g: g_ss,
        };
        let prior_f = full.a * p_ss * full.a.transpose() + full.q;
        let g_prior = &full.a_c + DMatrix::from_fn(6, 6, |i, j| full.a[(i, j)]) * &st.g;
        let prior_t = prior_f + block6(&(&g_prior * &z_cc_total * g_prior.transpose()));
        let post_t = st.p + block6(&(&st.g * &z_cc_total * st.g.transpose()));
        let (budget, budget_total) = budget_of(&st);
        return Ok(Some(FastOut::Summary(
            CovarianceSummary {
                final_true_sigma: sigma(&post_t),
                final_filter_sigma: sigma(&st.p),
                peak_true_prior_sigma: sigma(&prior_t),
                peak_filter_prior_sigma: sigma(&prior_f),
                budget,
                budget_total,
                mean_error_peak_abs: None,
                estimated: Vec::new(),
            },
            0,
        )));
    }

    // Step the stretch exactly, from the steady state (or, when it reaches
    // the start, from the true initial covariances).
    let full_tables = FullSteady {
        p: p_ss,
        x: [p_noise[0], p_noise[1]],
        g: (0..nc / 3)
            .map(|b| Matrix6x3::from_fn(|i, j| g_ss[(i, 3 * b + j)]))
            .collect(),
    };
    let st = if w0 > 0 {
        SplitState {
            p: p_ss,
            p_noise,
            p_init: [Matrix6::zeros(); 2],
            g: g_ss,
        }
    } else {
        let mut p_init = [Matrix6::zeros(); 2];
        for i in 0..3 {
            p_init[0][(i, i)] = var_att;
            p_init[1][(i + 3, i + 3)] = var_bias;
        }
        SplitState {
            p: p_init[0] + p_init[1],
            p_noise: [Matrix6::zeros(); 3],
            p_init,
            g: DMatrix::zeros(6, nc),
        }
    };
    let z_diag: Vec<f64> = (0..nc).map(|i| z_cc_total[(i, i)]).collect();
    let mut fs = FixedState {
        p: st.p,
        p_noise: st.p_noise,
        p_init: st.p_init,
        g: (0..nc / 3)
            .map(|b| Matrix6x3::from_fn(|i, j| st.g[(i, 3 * b + j)]))
            .collect(),
        g_prior: Vec::with_capacity(nc / 3),
        step_init: w0 == 0,
        budget,
    };
    let mut step_maps: Vec<StepMap> = Vec::new();
    let mut runs = RunCache::default();
    // The memory stretch (no peaks there): runs of one map at once where
    // they are long, the rest window by window.
    let mut w = w0;
    for (idx, len) in run_lengths(&scanned) {
        if !ensure_maps(&mut step_maps, &sched, idx, nx_t) {
            return Ok(None);
        }
        let done = len >= min_run
            && runs.apply(
                &mut fs,
                &step_maps[idx],
                idx,
                len,
                known.full == Some(idx),
                &full_tables,
            );
        if !done {
            for k in 0..len {
                let t_end = (w + k) as f64 * t_up + t_up;
                step_one(&mut fs, &step_maps[idx], None, t_end)?;
            }
        }
        w += len;
    }
    if let FastTarget::StateAt(_) = target {
        return Ok(Some(FastOut::State(SplitStart {
            p: fs.p,
            g: DMatrix::from_fn(6, nc, |i, j| fs.g[j / 3][(i, j % 3)]),
            sigma: z_cc_total,
        })));
    }
    // The peak window: P and G window by window for the peaks; the shares
    // of a long run of one map at once, from the run's start.
    let peak_indices: Vec<usize> = (w..n_windows)
        .map(|w| window_index(&mut sched, &mut known, &truth, setup, w as f64 * t_up))
        .collect();
    let mut peak = ([0.0f64; 6], [0.0f64; 6]);
    for (idx, len) in run_lengths(&peak_indices) {
        if !ensure_maps(&mut step_maps, &sched, idx, nx_t) {
            return Ok(None);
        }
        let mut start = None;
        if budget && len >= min_run {
            let mut s = fs.clone();
            if runs.apply(
                &mut s,
                &step_maps[idx],
                idx,
                len,
                known.full == Some(idx),
                &full_tables,
            ) {
                start = Some(s);
            }
        }
        fs.budget = start.is_none() && budget;
        for k in 0..len {
            let t_end = (w + k) as f64 * t_up + t_up;
            let pk = (t_end > peak_window_start_s).then_some((&mut peak, z_diag.as_slice()));
            step_one(&mut fs, &step_maps[idx], pk, t_end)?;
        }
        fs.budget = budget;
        if let Some(s) = start {
            fs.p_noise = s.p_noise;
            fs.p_init = s.p_init;
        }
        w += len;
    }
    let (peak_f, peak_t) = peak;
    // Every share of P but the tracker noise's was stepped; it is the rest.
    if budget {
        fs.p_noise[2] = fs.p - fs.p_noise[0] - fs.p_noise[1] - fs.p_init[0] - fs.p_init[1];
    }
    let st = SplitState {
        p: fs.p,
        p_noise: fs.p_noise,
        p_init: fs.p_init,
        g: DMatrix::from_fn(6, nc, |i, j| fs.g[j / 3][(i, j % 3)]),
    };
    let post_t = st.p + block6(&(&st.g * &z_cc_total * st.g.transpose()));
    let (budget, budget_total) = budget_of(&st);
    Ok(Some(FastOut::Summary(
        CovarianceSummary {
            final_true_sigma: sigma(&post_t),
            final_filter_sigma: sigma(&st.p),
            peak_true_prior_sigma: StateSigma::from_array(peak_t),
            peak_filter_prior_sigma: StateSigma::from_array(peak_f),
            budget,
            budget_total,
            mean_error_peak_abs: None,
            estimated: Vec::new(),
        },
        n_windows - w0,
    )))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensors::{GyroModel, TrackerNoise};

    fn paper(outages: Vec<Interval>) -> CovarianceSetup {
        let period = 98.0 * crate::units::S_PER_MIN + 3.3;
        CovarianceSetup {
            gyro: GyroModel::farrenkopf(3.4e-8, 1.5e-10, 1.6e-7, 0.25),
            channels: vec![Channel {
                name: "fused".into(),
                dcm_body_from_sensor: Matrix3::identity(),
                noise: TrackerNoise {
                    sample_period_s: 0.5,
                    nea_cross_rad: 2.4e-5,
                    nea_about_boresight_rad: 2.4e-5,
                    bias_rad: 1.6e-5,
                    bias_about_boresight_rad: 1.6e-5,
                },
                outages,
                errors: Default::default(),
            }],
            update_interval_s: 10.0,
            partial_windows: PartialWindowPolicy::Skip,
            initial_attitude_sigma_rad: 4.8e-5,
            duration_s: 30.0 * period,
            body_rate: Vector3::new(0.0, -2.0 * std::f64::consts::PI / period, 0.0).into(),
            peak_window_s: period,
            truth_has_tracker_bias: true,
            compute_budget: true,
            max_stored_epochs: MAX_STORED_EPOCHS,
            store_peak_window_only: false,
            split_budget: false,
            estimate: Default::default(),
        }
    }

    #[test]
    fn fast_path_steps_only_the_end_of_the_run() {
        // No outage: the steady state, nothing stepped.
        let (_, stepped) = fast(&paper(vec![])).unwrap().unwrap();
        assert_eq!(stepped, 0);
        // Two gaps per orbit: the memory and the last orbit only.
        let period = 98.0 * crate::units::S_PER_MIN + 3.3;
        let gaps = (0..31)
            .flat_map(|k| {
                [0.0, 0.5].map(|f| {
                    let t0 = (k as f64 + f) * period;
                    Interval::new(t0, t0 + 750.0)
                })
            })
            .collect();
        let s = paper(gaps);
        let (_, stepped) = fast(&s).unwrap().unwrap();
        let n_windows = (s.duration_s / s.update_interval_s).floor() as usize;
        assert!(
            stepped > 590 && stepped < n_windows / 4,
            "{stepped} of {n_windows}"
        );
    }

    /// Two gaps per orbit over `orbits` orbits of the paper's setup.
    fn gapped(orbits: f64) -> CovarianceSetup {
        let period = 98.0 * crate::units::S_PER_MIN + 3.3;
        let gaps = (0..(orbits as usize + 1))
            .flat_map(|k| {
                [0.1, 0.6].map(|f| {
                    let t0 = (k as f64 + f) * period;
                    Interval::new(t0, t0 + 750.0)
                })
            })
            .collect();
        let mut s = paper(gaps);
        s.duration_s = orbits * period;
        s
    }

    /// Largest relative difference of the sigmas and budget shares.
    fn rel(a: &CovarianceSummary, b: &CovarianceSummary) -> f64 {
        let mut m = 0.0f64;
        for (x, y) in [
            (a.final_true_sigma, b.final_true_sigma),
            (a.final_filter_sigma, b.final_filter_sigma),
            (a.peak_true_prior_sigma, b.peak_true_prior_sigma),
            (a.peak_filter_prior_sigma, b.peak_filter_prior_sigma),
        ] {
            for i in 0..6 {
                m = m.max((x[i] / y[i] - 1.0).abs());
            }
        }
        assert_eq!(a.budget.len(), b.budget.len());
        for ((sa, x), (sb, y)) in a.budget.iter().zip(&b.budget) {
            assert_eq!(sa, sb);
            for i in 0..6 {
                m = m.max((x[i] - y[i]).abs() / b.budget_total[i]);
            }
        }
        m
    }

    #[test]
    fn runs_at_once_equal_the_windows_stepped_one_by_one() {
        // Long runs (from the steady state), a short run from the true
        // initial covariances (the initial errors' shares), truth-only gyro
        // errors (more sensitivity columns) and a second, rotated channel
        // blind on its own (a partial pattern).
        let mut gyro_errors = gapped(30.0);
        gyro_errors.gyro.scale_factor_sigma = 3e-5;
        gyro_errors.gyro.misalignment_sigma_rad = 5e-5;
        let mut two = gapped(12.0);
        let mut second = two.channels[0].clone();
        second.name = "second".into();
        second.dcm_body_from_sensor =
            *nalgebra::Rotation3::from_euler_angles(0.3, 1.1, -0.4).matrix();
        second.outages = vec![
            Interval::new(500.0, 1300.0),
            Interval::new(40_000.0, 41_000.0),
        ];
        two.channels.push(second);
        for (what, s) in [
            ("30 orbits", gapped(30.0)),
            ("3 orbits", gapped(3.0)),
            ("gyro errors", gyro_errors),
            ("two channels", two),
        ] {
            let (at_once, n) = fast_with(&s, MIN_RUN).unwrap().unwrap();
            let (stepped, n1) = fast_with(&s, usize::MAX).unwrap().unwrap();
            assert_eq!(n, n1);
            let r = rel(&at_once, &stepped);
            eprintln!("{what}: runs at once vs stepped {r:.1e}");
            assert!(r < 1e-10, "{what}: {r:e}");
            // Without the budget: the same numbers, no shares.
            let mut nb = s.clone();
            nb.compute_budget = false;
            let (plain, _) = fast(&nb).unwrap().unwrap();
            assert!(plain.budget.is_empty() && !at_once.budget.is_empty());
            let mut with = at_once.clone();
            with.budget.clear();
            assert!(rel(&plain, &with) < 1e-12, "{what}: no budget");
            assert_eq!(plain.budget_total, at_once.budget_total, "{what}");
        }
    }

    #[test]
    fn structured_window_equals_the_dense_build() {
        let mut s = gapped(2.0);
        s.gyro.scale_factor_sigma = 3e-5;
        s.gyro.misalignment_sigma_rad = 5e-5;
        let mut second = s.channels[0].clone();
        second.dcm_body_from_sensor =
            *nalgebra::Rotation3::from_euler_angles(0.3, 1.1, -0.4).matrix();
        second.noise.sample_period_s = 1.0;
        s.channels.push(second);
        let (_, truth) = models(&s);
        // A full window and one with a few samples missing, at a late start.
        let t0 = 12_340.0;
        for drop in [0usize, 3] {
            let samples: Vec<Vec<f64>> = s
                .channels
                .iter()
                .map(|c| {
                    let n_s = (s.update_interval_s / c.noise.sample_period_s).round() as usize;
                    (1 + drop..=n_s)
                        .map(|i| t0 + i as f64 * c.noise.sample_period_s)
                        .collect()
                })
                .collect();
            let dense = build_window(&truth, &s.channels, &samples, t0, s.update_interval_s);
            let fast =
                build_window_structured(&truth, &s.channels, &samples, t0, s.update_interval_s);
            let close = |a: &DMatrix<f64>, b: &DMatrix<f64>| {
                assert_eq!(a.shape(), b.shape());
                let scale = b.abs().max();
                (a - b).abs().max() / scale
            };
            assert_eq!(dense.active, fast.active);
            assert!(close(&fast.b, &dense.b) < 1e-13);
            for k in 0..3 {
                assert!(close(&fast.q[k], &dense.q[k]) < 1e-12, "q[{k}]");
            }
        }
    }

    #[test]
    fn no_process_noise_has_no_steady_state() {
        let mut s = paper(vec![]);
        s.gyro.arw_rad_per_sqrt_s = 0.0;
        s.gyro.rrw_rad_per_sqrt_s3 = 0.0;
        assert!(matches!(
            summary(&s, SummaryMethod::Steady),
            Err(CovarianceError::Setup(_))
        ));
        // Auto falls back to the transient run.
        s.duration_s = 2000.0;
        assert_eq!(
            summary(&s, SummaryMethod::Auto).unwrap(),
            summary(&s, SummaryMethod::Transient).unwrap()
        );
    }
}
