//! Calibration states in the filter: per error source, estimate it (extra
//! filter states), consider it (Schmidt-Kalman: the filter carries its
//! covariance and cross-covariance but never corrects it) or ignore it
//! (truth only, the 6-state filter of the parent module).
//!
//! The sources that can be carried are the gyro scale factor (3 states)
//! and misalignment (6), together the 9-state block `u` of the 15-state
//! formulation (attitude, bias, 3 scale factors, 6 misalignments; Markley
//! & Crassidis, *Fundamentals of Spacecraft Attitude Determination and
//! Control*, 2014, ch. 6 and sec. 7.x: `ω̃ = (I + S + M) ω + b + η_v`,
//! so `φ̇ = −[ω̂×]φ − Δb − D(ω) u`), and each measurement channel's
//! tracker-axis bias block (a head's constant bias and its misalignment,
//! which enters as the bias does and shares the block). The gyro bias is
//! always estimated.
//!
//! # Model
//!
//! The filter's model is a [`LinearModel`] whose states are the six and
//! then the carried blocks; the truth's model has the same first states in
//! the same order (the error of each carried state: truth minus estimate)
//! and then the truth-only states as before. The filter's prior covariance
//! of a carried block is the truth's (matching models). When only one of
//! scale factor and misalignment is carried, the other's states stay in
//! the block with a zero filter prior: the filter's model says they are
//! zero, so its covariance, cross-covariance and gain rows for them stay
//! zero exactly, which is ignoring them; the truth still has them.
//!
//! The gain is the filter's own `K = Y_xs Y_ss⁻¹` for the window's averaged
//! residual, with the rows of considered states set to zero (Schmidt), and
//! the filter covariance is updated in the form valid for any gain,
//! `P⁺ = [I −K] Y [I −K]ᵀ` (Joseph, the measurement noise inside `Y`). The
//! true-error passes are the parent's, correcting the first `nf` states
//! along this gain. With matching models the true error equals the filter
//! covariance, estimated or considered.
//!
//! This path steps every window with the dense builders: the fast summary
//! solvers (and any doubling of identical windows in the 6-state `run`)
//! apply only to the 6-state filter.

use nalgebra::DMatrix;

use super::{
    diag6, epoch_stride, mean, symmetrize, truth_diag6, truth_passes, CovarianceError,
    CovarianceResult, CovarianceSetup, EpochVariances, LinearModel, Schedule, StateVariance,
};

/// What the filter does with one error source.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub enum StateChoice {
    /// Truth only: the filter does not model it (the 6-state filter).
    #[default]
    Ignore,
    /// Schmidt-Kalman consider states: the filter carries their covariance
    /// and cross-covariance, its gain rows for them are zero.
    Consider,
    /// Extra filter states, estimated with their prior covariance.
    Estimate,
}

impl StateChoice {
    /// The name used in scenario files and outputs.
    pub fn as_str(self) -> &'static str {
        match self {
            StateChoice::Ignore => "ignore",
            StateChoice::Consider => "consider",
            StateChoice::Estimate => "estimate",
        }
    }
    /// True for `Estimate` and `Consider` (the state is in the filter).
    pub fn carried(self) -> bool {
        self != StateChoice::Ignore
    }
}

/// The choice per source. The default ignores every source.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct EstimateChoices {
    /// Gyro scale factor (3 states).
    pub gyro_scale_factor: StateChoice,
    /// Gyro misalignment (6 states).
    pub gyro_misalignment: StateChoice,
    /// Each measurement channel's tracker-axis bias block (its constant
    /// bias and head misalignment), by channel index; a channel past the
    /// end is ignored.
    pub tracker_bias: Vec<StateChoice>,
}

impl EstimateChoices {
    /// True when every source is ignored (the 6-state filter).
    pub fn all_ignored(&self) -> bool {
        !self.gyro_scale_factor.carried()
            && !self.gyro_misalignment.carried()
            && !self.tracker_bias.iter().any(|c| c.carried())
    }
    /// Channel `c`'s choice.
    pub fn tracker(&self, c: usize) -> StateChoice {
        self.tracker_bias.get(c).copied().unwrap_or_default()
    }
    fn gyro_carried(&self) -> bool {
        self.gyro_scale_factor.carried() || self.gyro_misalignment.carried()
    }
}

/// The unit of an estimated state's sigma.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateUnit {
    /// Dimensionless (a scale factor).
    Ratio,
    /// An angle, rad (a misalignment or a tracker-axis bias).
    Radian,
}

/// One carried state beyond the six, at the end of the run (1σ).
#[derive(Debug, Clone, PartialEq)]
pub struct EstimatedState {
    /// State name, e.g. `gyro_scale_factor_x`, `gyro_misalignment_xy`,
    /// `tracker_bias_st1_z` (tracker axes; z about the boresight).
    pub name: String,
    /// The source's choice (estimate or consider).
    pub choice: StateChoice,
    /// The state's unit.
    pub unit: StateUnit,
    /// Prior 1σ (the truth's).
    pub prior_sigma: f64,
    /// Final a-posteriori filter 1σ.
    pub filter_sigma: f64,
    /// Final a-posteriori true-error 1σ.
    pub true_sigma: f64,
}

/// Names of the 9 gyro states `u = [sx, sy, sz, mxy, mxz, myx, myz, mzx,
/// mzy]` (order of `LinearModel::coupling`).
const GYRO_STATE_NAMES: [&str; 9] = [
    "gyro_scale_factor_x",
    "gyro_scale_factor_y",
    "gyro_scale_factor_z",
    "gyro_misalignment_xy",
    "gyro_misalignment_xz",
    "gyro_misalignment_yx",
    "gyro_misalignment_yz",
    "gyro_misalignment_zx",
    "gyro_misalignment_zy",
];

/// One carried state after the six: its name, choice, unit and the
/// filter's prior variance (the truth's; zero for an ignored half of the
/// gyro block).
#[derive(Debug, Clone, PartialEq)]
pub struct CarriedState {
    /// State name ([`EstimatedState::name`]).
    pub name: String,
    /// Estimate or consider (ignore for an ignored half of the gyro block).
    pub choice: StateChoice,
    /// Its unit.
    pub unit: StateUnit,
    /// The filter's prior variance (rad², or dimensionless).
    pub prior_variance: f64,
}

/// The layout of the filter's states beyond the six, shared by the
/// covariance engine and the flight filter ([`crate::filter::Mekf`]):
/// after `[φ, Δb]` come the carried channels' tracker-bias blocks (3
/// states each, tracker axes, in channel order), then the gyro block `u =
/// [sx, sy, sz, mxy, mxz, myx, myz, mzx, mzy]` (9) when scale factor or
/// misalignment is carried.
#[derive(Debug, Clone, PartialEq)]
pub struct CarriedLayout {
    /// Filter states in all (6 plus the carried ones).
    pub n_states: usize,
    /// Each channel's tracker-bias block's first state, when carried.
    pub tracker_cols: Vec<Option<usize>>,
    /// The gyro block's first state, when carried.
    pub gyro_cols: Option<usize>,
    /// The states after the six, in order.
    pub states: Vec<CarriedState>,
}

impl CarriedLayout {
    /// The layout of `setup`'s choices (no check; see [`check_carried`]).
    pub fn of(setup: &CovarianceSetup) -> Self {
        let g = &setup.gyro;
        let ch = &setup.estimate;
        let mut states = Vec::new();
        let mut nf = 6;
        let mut tracker_cols = vec![None; setup.channels.len()];
        for (c, chan) in setup.channels.iter().enumerate() {
            let choice = ch.tracker(c);
            if !choice.carried() {
                continue;
            }
            tracker_cols[c] = Some(nf);
            nf += 3;
            let mut v = chan.errors.misalignment_covariance_tracker();
            if setup.truth_has_tracker_bias {
                v += chan.noise.bias_covariance_tracker();
            }
            for (i, axis) in ["x", "y", "z"].into_iter().enumerate() {
                states.push(CarriedState {
                    name: format!("tracker_bias_{}_{axis}", chan.name),
                    choice,
                    unit: StateUnit::Radian,
                    prior_variance: v[(i, i)],
                });
            }
        }
        let gyro_cols = ch.gyro_carried().then(|| {
            nf += 9;
            for (i, name) in GYRO_STATE_NAMES.iter().enumerate() {
                let (choice, sigma, unit) = if i < 3 {
                    (ch.gyro_scale_factor, g.scale_factor_sigma, StateUnit::Ratio)
                } else {
                    (
                        ch.gyro_misalignment,
                        g.misalignment_sigma_rad,
                        StateUnit::Radian,
                    )
                };
                // An ignored half stays in the block with a zero filter prior.
                let prior_variance = if choice.carried() { sigma * sigma } else { 0.0 };
                states.push(CarriedState {
                    name: (*name).to_string(),
                    choice,
                    unit,
                    prior_variance,
                });
            }
            nf - 9
        });
        Self {
            n_states: nf,
            tracker_cols,
            gyro_cols,
            states,
        }
    }
}

/// Refuses a carried source that the truth model lacks.
pub fn check_carried(setup: &CovarianceSetup) -> Result<(), CovarianceError> {
    let ch = &setup.estimate;
    let g = &setup.gyro;
    if ch.gyro_scale_factor.carried() && g.scale_factor_sigma <= 0.0 {
        return Err(CovarianceError::Setup(format!(
            "cannot {} the gyro scale factor: the truth model has none (scale factor sigma 0)",
            ch.gyro_scale_factor.as_str()
        )));
    }
    if ch.gyro_misalignment.carried() && g.misalignment_sigma_rad <= 0.0 {
        return Err(CovarianceError::Setup(format!(
            "cannot {} the gyro misalignment: the truth model has none (misalignment sigma 0)",
            ch.gyro_misalignment.as_str()
        )));
    }
    if ch.tracker_bias.len() > setup.channels.len() {
        return Err(CovarianceError::Setup(format!(
            "{} tracker-bias choices for {} channels",
            ch.tracker_bias.len(),
            setup.channels.len()
        )));
    }
    for (c, chan) in setup.channels.iter().enumerate() {
        let has = (setup.truth_has_tracker_bias && chan.noise.has_bias())
            || chan.errors.has_misalignment();
        if ch.tracker(c).carried() && !has {
            return Err(CovarianceError::Setup(format!(
                "cannot {} the tracker bias of channel {}: the truth model has neither a \
                 bias nor a misalignment for it",
                ch.tracker(c).as_str(),
                chan.name
            )));
        }
    }
    Ok(())
}

/// The filter's model (the six and the carried blocks) and the truth's
/// (the same first states, then the truth-only ones), with the carried
/// states' layout.
fn models(setup: &CovarianceSetup) -> (LinearModel, LinearModel, CarriedLayout) {
    let nch = setup.channels.len();
    let g = &setup.gyro;
    let rate = setup.body_rate.for_maps();
    let layout = CarriedLayout::of(setup);
    let (nf, f_bias, f_gyro) = (
        layout.n_states,
        layout.tracker_cols.clone(),
        layout.gyro_cols,
    );
    let filter = LinearModel {
        nx: nf,
        rate: rate.clone(),
        bias_cols: f_bias.clone(),
        gyro_cols: f_gyro,
        arw: g.filter_arw(),
        rrw: g.filter_rrw(),
        fov_cols: vec![None; nch],
        gyro_gm_cols: None,
        gm_sigma_tau: (0.0, 0.0),
        noise_shares: true,
    };
    // The truth: the filter's states, then the truth-only ones in the
    // parent's order.
    let truth = super::truth_model(setup, rate, nf, &f_bias, f_gyro);
    (filter, truth, layout)
}

/// One filter window of the extended filter (the parent's `filter_step`
/// for `nf` states): the gain's rows of considered states are zero.
fn filter_step(
    map: &super::WindowMap,
    p: &mut DMatrix<f64>,
    t_end: f64,
    consider: &[usize],
) -> Result<(StateVariance, Option<DMatrix<f64>>), CovarianceError> {
    let not_pd = CovarianceError::NotPositiveDefinite {
        which: "filter",
        t_s: t_end,
    };
    let nf = p.nrows();
    let mut y = &map.b * &*p * &map.bt + &map.q_total;
    symmetrize(&mut y);
    let prior = diag6(&y);
    let m = 3 * map.active.len();
    let gain = if m > 0 {
        let yxs = y.view((0, nf), (nf, m)).into_owned();
        let yss = y.view((nf, nf), (m, m)).into_owned();
        let chol = yss.cholesky().ok_or(not_pd.clone())?;
        let mut k = chol.solve(&yxs.transpose()).transpose(); // K = Y_xs Y_ss⁻¹
        for &i in consider {
            k.row_mut(i).fill(0.0);
        }
        let mut tf = DMatrix::<f64>::zeros(nf, nf + m);
        tf.view_mut((0, 0), (nf, nf)).fill_with_identity();
        tf.view_mut((0, nf), (nf, m)).copy_from(&(-&k));
        *p = &tf * &y * tf.transpose();
        Some(k)
    } else {
        *p = y.view((0, 0), (nf, nf)).into_owned();
        None
    };
    symmetrize(p);
    // (An ignored half of the gyro block has zero variance: the six must
    // stay positive definite, every variance non-negative.)
    if p.view((0, 0), (6, 6)).into_owned().cholesky().is_none()
        || (0..nf).any(|i| p[(i, i)].is_nan() || p[(i, i)] < 0.0)
    {
        return Err(not_pd);
    }
    Ok((prior, gain))
}

/// [`super::run_with_snapshot`] with the carried states (called by it when
/// some source is not ignored).
pub(super) fn run(
    setup: &CovarianceSetup,
    snapshot_at_s: Option<f64>,
) -> Result<CovarianceResult, CovarianceError> {
    check_carried(setup)?;
    let t_up = setup.update_interval_s;
    let n_windows = (setup.duration_s / t_up + 1e-9).floor() as usize;
    let (filter, truth, layout) = models(setup);
    let nf = filter.nx;
    let mut p = super::filter_initial_covariance(setup).resize(nf, nf, 0.0);
    for (i, s) in layout.states.iter().enumerate() {
        p[(6 + i, 6 + i)] = s.prior_variance;
    }
    let consider: Vec<usize> = layout
        .states
        .iter()
        .enumerate()
        .filter(|(_, s)| s.choice == super::StateChoice::Consider)
        .map(|(i, _)| 6 + i)
        .collect();
    let (passes, budget_sources) = truth_passes(setup, &truth);
    let mut passes: Vec<_> = passes
        .into_iter()
        .map(|t| t.with_filter_states(nf))
        .collect();
    let mut sched = Schedule::new(setup);
    let mut mean = mean::MeanPass::new(setup, truth.nx, truth.nx + 3 * setup.channels.len());
    let peak_window_start_s = (n_windows as f64 * t_up - setup.peak_window_s).max(0.0);
    let n_peak = (setup.peak_window_s / t_up).ceil() as usize + 1;
    let stride = epoch_stride(n_windows, n_peak, setup.max_stored_epochs);
    let mut epochs = Vec::with_capacity(n_windows.min(setup.max_stored_epochs + n_peak));
    let mut snapshot = None;
    for w in 0..n_windows {
        let t0 = w as f64 * t_up;
        let idx = sched.window(&filter, &truth, setup, t0);
        let (prior, gain) = filter_step(&sched.maps[idx], &mut p, t0 + t_up, &consider)?;
        let (true_prior, true_post) = super::truth_step(
            &mut passes,
            &sched.truth_maps[idx],
            gain.as_ref(),
            t0 + t_up,
        )?;
        if snapshot_at_s.is_some_and(|ts| (t0 + t_up - ts).abs() < 1e-6) {
            // The filter's whole covariance, and the truth's joint one whose
            // first `nf` rows are the filter's errors.
            snapshot = Some(super::CovarianceSnapshot::take(
                t0 + t_up,
                w,
                &p,
                &passes[0].z,
                &truth,
            ));
        }
        let keep = w % stride == 0 || w + n_peak >= n_windows;
        if let Some(mp) = mean.as_mut() {
            let in_peak = t0 + t_up > peak_window_start_s;
            let map = &sched.truth_maps[idx];
            mp.step(map, setup, &sched.samples, gain.as_ref(), in_peak, keep);
        }
        if keep {
            epochs.push(EpochVariances {
                t_s: t0 + t_up,
                updated: gain.is_some(),
                filter_prior: prior,
                filter_post: diag6(&p),
                true_prior,
                true_post,
            });
        }
    }
    let mut passes = passes.into_iter();
    let final_true = passes.next().map(|t| t.z).unwrap_or_default();
    let budget = budget_sources
        .into_iter()
        .zip(passes)
        .map(|(src, t)| (src, truth_diag6(&t.z, t.gm_cols)))
        .collect();
    let estimated = layout
        .states
        .into_iter()
        .enumerate()
        .filter(|(_, s)| s.choice.carried())
        .map(|(i, s)| EstimatedState {
            name: s.name,
            choice: s.choice,
            unit: s.unit,
            prior_sigma: s.prior_variance.sqrt(),
            filter_sigma: p[(6 + i, 6 + i)].max(0.0).sqrt(),
            true_sigma: final_true[(6 + i, 6 + i)].max(0.0).sqrt(),
        })
        .collect();
    Ok(CovarianceResult {
        epochs,
        budget,
        final_filter_covariance: p,
        final_true_covariance: final_true,
        peak_window_start_s,
        mean_error: mean.map(mean::MeanPass::finish),
        // (The jump is for the 6-state filter only.)
        snapshot,
        windows_jumped: 0,
        estimated,
    })
}
