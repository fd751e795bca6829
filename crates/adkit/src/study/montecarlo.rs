//! The Monte Carlo check of a scenario: truth simulation plus the
//! flight-style filter through the outages of covariance case
//! `montecarlo.case`, against the covariance prediction of the same setup.
//!
//! ```
//! use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
//! use adkit::study::montecarlo;
//! let sets = ["montecarlo.orbits=0.1".to_string()];
//! let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets).unwrap().scenario;
//! montecarlo::check_runs(4).unwrap();
//! let stats = montecarlo::run(&sc, 4, 1, (0, 1), None).unwrap();
//! montecarlo::check_stats(&sc, &stats).unwrap();
//! let outcome = montecarlo::outcome(&sc, &stats).unwrap();
//! assert_eq!(outcome.name, "lunar-gap");
//! assert_eq!(outcome.samples.len(), 4);
//! ```

use crate::attitude::{AttitudeProfile, LvlhHold};
use crate::covariance::two_axis::TwoAxisSetup;
use crate::covariance::{CovarianceError, CovarianceResult, CovarianceSetup};
use crate::montecarlo::stats::{MonteCarloStats, MonteCarloSummary, NeesCriteria, MAX_RUNS};
use crate::montecarlo::{MonteCarloError, RunPlan};
use crate::requirements::{ConsistencyVerdict, TruthExtras};
use crate::scenario::Scenario;

/// The fewest runs with sample statistics.
pub const MIN_RUNS: u64 = 3;

/// How many runs' error histories [`outcome`] keeps (for figures).
pub const SAMPLE_RUNS: u64 = 5;

/// One run's a-posteriori error history: epoch times and per-state errors
/// (roll, pitch, yaw in rad; drift x, y, z in rad/s).
pub type ErrorHistory = (Vec<f64>, Vec<[f64; 6]>);

/// A run count outside [`MIN_RUNS`]..=[`MAX_RUNS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum RunsError {
    /// Fewer than [`MIN_RUNS`].
    #[error("at least {MIN_RUNS} runs are needed for sample statistics")]
    TooFew,
    /// More than [`MAX_RUNS`].
    #[error("at most {MAX_RUNS} runs")]
    TooMany,
}

/// Checks a run count.
pub fn check_runs(runs: u64) -> Result<(), RunsError> {
    if runs < MIN_RUNS {
        Err(RunsError::TooFew)
    } else if runs > MAX_RUNS {
        Err(RunsError::TooMany)
    } else {
        Ok(())
    }
}

/// A shard spec that is not `K/N` with `0 <= K < N`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("expected K/N with 0 <= K < N, e.g. 0/4")]
pub struct ShardError;

/// Parses a shard spec `K/N` to (K, N).
pub fn parse_shard(s: &str) -> Result<(u64, u64), ShardError> {
    let (k, n) = s.split_once('/').ok_or(ShardError)?;
    let (k, n): (u64, u64) = (
        k.trim().parse().map_err(|_| ShardError)?,
        n.trim().parse().map_err(|_| ShardError)?,
    );
    if n == 0 || k >= n {
        return Err(ShardError);
    }
    Ok((k, n))
}

/// The runs of a Monte Carlo of `runs` runs that shard `(k, n)` holds.
pub fn runs_in_shard(runs: u64, shard: (u64, u64)) -> u64 {
    (0..runs).filter(|i| i % shard.1 == shard.0).count() as u64
}

/// The covariance setup of the runs (case `montecarlo.case`, run length
/// `montecarlo.orbits`, no budget) and their attitude profile.
pub fn setup(sc: &Scenario) -> (CovarianceSetup, LvlhHold) {
    let mut setup = super::covariance::setup(sc, sc.montecarlo.case);
    setup.duration_s = sc.montecarlo.duration_s;
    setup.compute_budget = false;
    (setup, super::covariance::profile(sc))
}

/// Checks the scenario's `[filter.estimate]` for the Monte Carlo before
/// any run: a carried source needs it in the truth model (bad input). A
/// carried source makes the runs fly the extended flight MEKF
/// (`Mekf<CARRIED_STATES>`, [`crate::filter::Mekf`]).
pub fn check_filter_states(sc: &Scenario) -> Result<(), MonteCarloError> {
    let setup = super::covariance::setup(sc, sc.montecarlo.case);
    if sc.two_axis.any() && !setup.estimate.all_ignored() {
        return Err(MonteCarloError::Setup(format!(
            "filter.estimate: the Monte Carlo with Earth and sun sensors ({} Earth and {} sun \
             sensor(s)) flies the six-state filter; carried calibration states are supported \
             with star trackers alone (the covariance analysis refuses them there too)",
            sc.two_axis.earth.len(),
            sc.two_axis.sun.len()
        )));
    }
    crate::covariance::estimate::check_carried(&setup)
        .map_err(|e| MonteCarloError::Setup(format!("filter.estimate: {e}")))
}

/// The Monte Carlo's setup with Earth and sun sensors (`None` for a
/// scenario without them): [`setup`] with the two-axis channels of
/// [`super::two_axis::setup`], their lines of sight and the sun sensors'
/// eclipses over the Monte Carlo's run.
pub fn two_axis_setup(sc: &Scenario) -> Result<Option<(TwoAxisSetup, LvlhHold)>, MonteCarloError> {
    if !sc.two_axis.any() {
        return Ok(None);
    }
    let (base, profile) = setup(sc);
    let two =
        super::two_axis::setup(sc, base).map_err(|e| MonteCarloError::Setup(e.to_string()))?;
    Ok(two.map(|t| (t, profile)))
}

fn two_axis_plan(sc: &Scenario) -> Result<Option<RunPlan>, MonteCarloError> {
    two_axis_setup(sc)?
        .map(|(t, profile)| RunPlan::with_directions(&t, profile.q_eci_from_body(0.0)))
        .transpose()
}

/// Runs shard `shard = (k, n)` of the scenario's Monte Carlo of `runs`
/// runs from `seed`; `progress` is called with the number of runs done.
pub fn run(
    sc: &Scenario,
    runs: u64,
    seed: u64,
    shard: (u64, u64),
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> Result<MonteCarloStats, MonteCarloError> {
    check_filter_states(sc)?;
    if let Some((two, profile)) = two_axis_setup(sc)? {
        return crate::montecarlo::two_axis::run_shard(
            &two, &profile, runs, seed, shard.0, shard.1, progress,
        );
    }
    let (setup, profile) = setup(sc);
    crate::montecarlo::run_shard(&setup, &profile, runs, seed, shard.0, shard.1, progress)
}

/// Statistics that are not those of the scenario's Monte Carlo.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StatsMismatch {
    /// The setup cannot be simulated.
    #[error(transparent)]
    Setup(#[from] MonteCarloError),
    /// Another setup.
    #[error("scenario.toml does not describe the runs of stats.json (setup fingerprint {expected}; stats.json has fingerprint = {found})")]
    Fingerprint {
        /// The scenario's.
        expected: String,
        /// The statistics'.
        found: String,
    },
    /// Another number of epochs.
    #[error("stats.json has {found} epochs; the scenario implies {expected}")]
    Epochs {
        /// The scenario's.
        expected: usize,
        /// The statistics'.
        found: usize,
    },
    /// Another update interval.
    #[error("stats.json has update_interval_s = {found}; the scenario implies {expected}")]
    UpdateInterval {
        /// The scenario's, s.
        expected: f64,
        /// The statistics', s.
        found: f64,
    },
}

/// Checks that statistics are those of the scenario's Monte Carlo: its
/// setup fingerprint, epoch count and update interval.
///
/// ```
/// use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
/// let sets: Vec<String> = ["montecarlo.orbits=1"].map(String::from).into();
/// let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets).unwrap().scenario;
/// use adkit::study::montecarlo::{check_stats, run, StatsMismatch};
/// let stats = run(&sc, 2, 1, (0, 1), None).unwrap();
/// assert!(check_stats(&sc, &stats).is_ok());
/// // Statistics of a longer run are not this scenario's.
/// let other: Vec<String> = vec!["montecarlo.orbits=2".into()];
/// let longer = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &other).unwrap().scenario;
/// assert!(matches!(check_stats(&longer, &stats), Err(StatsMismatch::Fingerprint { .. })));
/// ```
pub fn check_stats(sc: &Scenario, stats: &MonteCarloStats) -> Result<(), StatsMismatch> {
    let (setup, profile) = setup(sc);
    let (fingerprint, n_epochs) = match two_axis_plan(sc)? {
        Some(plan) => (plan.fingerprint().to_string(), plan.n_epochs()),
        None => {
            let plan = RunPlan::new(&setup, profile.q_eci_from_body(0.0))?;
            (plan.fingerprint().to_string(), plan.n_epochs())
        }
    };
    if stats.fingerprint != fingerprint {
        return Err(StatsMismatch::Fingerprint {
            expected: fingerprint,
            found: stats.fingerprint.clone(),
        });
    }
    if stats.epochs.len() != n_epochs {
        return Err(StatsMismatch::Epochs {
            expected: n_epochs,
            found: stats.epochs.len(),
        });
    }
    if stats.update_interval_s.to_bits() != setup.update_interval_s.to_bits() {
        return Err(StatsMismatch::UpdateInterval {
            expected: setup.update_interval_s,
            found: stats.update_interval_s,
        });
    }
    Ok(())
}

/// The error histories of the first few runs (at most [`SAMPLE_RUNS`]).
pub fn sample_histories(
    sc: &Scenario,
    seed: u64,
    runs: u64,
) -> Result<Vec<ErrorHistory>, MonteCarloError> {
    let mut out = Vec::new();
    if let Some(plan) = two_axis_plan(sc)? {
        for r in 0..runs.min(SAMPLE_RUNS) {
            let (mut ts, mut es) = (Vec::new(), Vec::new());
            plan.simulate(seed, r, &mut |e| {
                ts.push(e.t_s);
                es.push(e.post_errors());
            });
            out.push((ts, es));
        }
        return Ok(out);
    }
    let (setup, profile) = setup(sc);
    let plan = RunPlan::new(&setup, profile.q_eci_from_body(0.0))?;
    for r in 0..runs.min(SAMPLE_RUNS) {
        let (mut ts, mut es) = (Vec::new(), Vec::new());
        if plan.is_extended() {
            plan.simulate_extended(seed, r, &mut |e| {
                ts.push(e.t_s);
                es.push(e.post_errors());
            });
        } else {
            plan.simulate(seed, r, &mut |e| {
                ts.push(e.t_s);
                es.push(e.post_errors());
            });
        }
        out.push((ts, es));
    }
    Ok(out)
}

/// The covariance prediction of the runs' setup.
pub fn predicted(sc: &Scenario) -> Result<CovarianceResult, CovarianceError> {
    let two = two_axis_setup(sc).map_err(|e| CovarianceError::Setup(e.to_string()))?;
    if let Some((two, _)) = two {
        return crate::covariance::two_axis::run(&two);
    }
    crate::covariance::run(&setup(sc).0)
}

/// Errors of [`outcome`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OutcomeError {
    /// The prediction failed.
    #[error(transparent)]
    Covariance(#[from] CovarianceError),
    /// The sample runs failed.
    #[error(transparent)]
    MonteCarlo(#[from] MonteCarloError),
}

/// A complete Monte Carlo against its prediction.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The covariance case of the runs.
    pub name: String,
    /// The statistics' summary.
    pub summary: MonteCarloSummary,
    /// The covariance prediction of the same setup.
    pub predicted: CovarianceResult,
    /// The first runs' error histories.
    pub samples: Vec<ErrorHistory>,
    /// Orbit period, s.
    pub period_s: f64,
    /// Whether the truth has an unestimated tracker bias.
    pub truth_has_tracker_bias: bool,
    /// The NEES verdict.
    pub consistency: ConsistencyVerdict,
}

/// Summarises complete statistics of the scenario's Monte Carlo against
/// the covariance prediction.
///
/// ```
/// use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
/// let sets: Vec<String> = ["montecarlo.orbits=1"].map(String::from).into();
/// let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets).unwrap().scenario;
/// let stats = adkit::study::montecarlo::run(&sc, 4, 1, (0, 1), None).unwrap();
/// let out = adkit::study::montecarlo::outcome(&sc, &stats).unwrap();
/// assert_eq!(out.name, "lunar-gap");
/// assert_eq!(out.samples.len(), 4);
/// let att_arcsec = out.summary.attitude_3sigma[0].to_degrees() * 3600.0;
/// assert!(att_arcsec > 1.0 && att_arcsec < 100.0, "{att_arcsec}");
/// ```
pub fn outcome(sc: &Scenario, stats: &MonteCarloStats) -> Result<Outcome, OutcomeError> {
    let summary = stats.summary(&NeesCriteria::default());
    let predicted = predicted(sc)?;
    let samples = sample_histories(sc, stats.seed, stats.runs_total)?;
    let (mc_setup, _) = setup(sc);
    let truth_has_tracker_bias = mc_setup.truth_has_tracker_bias;
    let truth_has_gyro_errors = unestimated_gyro_errors(&mc_setup);
    // A head's misalignment or field-of-view error is an unestimated
    // tracker error as its bias is.
    let truth_has_tracker_errors = unestimated_tracker_errors(&mc_setup);
    Ok(Outcome {
        name: sc.covariance.cases[sc.montecarlo.case].name.clone(),
        consistency: ConsistencyVerdict::from_nees(
            &summary,
            TruthExtras {
                tracker_errors: truth_has_tracker_errors,
                gyro_errors: truth_has_gyro_errors,
                bias_instability: mc_setup.gyro.has_gauss_markov_bias(),
                filter_tuning: mc_setup.gyro.filter_mismatched(),
                radiance_error: sc.two_axis.radiance.is_some() && !sc.two_axis.earth.is_empty(),
            },
        ),
        summary,
        predicted,
        samples,
        period_s: sc.orbit.period_s(),
        truth_has_tracker_bias,
    })
}

/// The consistency expected without runs, from the truth model of
/// covariance case 0 (overconfident when it has an unestimated tracker bias).
pub fn expected_consistency(sc: &Scenario) -> Option<ConsistencyVerdict> {
    let s = super::covariance::setup(sc, 0);
    ConsistencyVerdict::expected(s.truth_has_tracker_bias || has_head_errors(&s))
}

/// True when the truth gyro has a scale factor or misalignment that the
/// filter ignores (an estimated or considered one is modelled).
fn unestimated_gyro_errors(s: &CovarianceSetup) -> bool {
    use crate::covariance::StateChoice::Ignore;
    (s.gyro.scale_factor_sigma > 0.0 && s.estimate.gyro_scale_factor == Ignore)
        || (s.gyro.misalignment_sigma_rad > 0.0 && s.estimate.gyro_misalignment == Ignore)
}

/// True when some channel has a tracker error the filter does not model:
/// a bias or head misalignment whose block is ignored, a field-of-view
/// error or harmonics.
fn unestimated_tracker_errors(s: &CovarianceSetup) -> bool {
    if s.estimate.all_ignored() {
        return s.truth_has_tracker_bias || has_head_errors(s);
    }
    s.channels.iter().enumerate().any(|(k, c)| {
        let constant =
            (s.truth_has_tracker_bias && c.noise.has_bias()) || c.errors.has_misalignment();
        (constant && !s.estimate.tracker(k).carried())
            || c.errors.fov_present().is_some()
            || c.errors.has_harmonics()
    })
}

/// True when some channel has a head misalignment or field-of-view error.
fn has_head_errors(s: &crate::covariance::CovarianceSetup) -> bool {
    s.channels.iter().any(|c| !c.errors.is_none())
}

/// When a mission study's Monte Carlo starts in its covariance window
/// (`setup`, window-relative time), s: `montecarlo.mission_lead_orbits`
/// before the peak window's start, rounded down to an update epoch; `None`
/// (the whole window from its start) when that is not after the first
/// epoch or a head has harmonics (whose error mean a late start does not
/// carry).
///
/// ```
/// use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
/// let sets: Vec<String> = ["mission.duration_days=1", "covariance.orbits=3"].map(String::from).into();
/// let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets).unwrap().scenario;
/// let st = adkit::study::mission::analyse(&sc).unwrap();
/// let t0 = adkit::study::montecarlo::mission_start_s(&sc, &st.window_setup).unwrap();
/// let peak = st.covariance_real.result.peak_window_start_s;
/// let (t_up, period) = (st.window_setup.update_interval_s, sc.orbit.period_s());
/// assert!(t0 <= peak - period && t0 > peak - period - t_up);
/// // The study kept the covariance state there.
/// assert_eq!(st.covariance_real.result.snapshot.as_ref().unwrap().t_s, t0);
/// ```
pub fn mission_start_s(sc: &Scenario, setup: &CovarianceSetup) -> Option<f64> {
    if setup.channels.iter().any(|c| c.errors.has_harmonics()) {
        return None;
    }
    let t_up = setup.update_interval_s;
    let n_windows = (setup.duration_s / t_up + 1e-9).floor();
    let peak_start = (n_windows * t_up - setup.peak_window_s).max(0.0);
    let w0 = ((peak_start - sc.montecarlo.mission_lead_s) / t_up + 1e-9).floor();
    (w0 >= 1.0 && w0 < n_windows).then_some(w0 * t_up)
}

/// A Monte Carlo of `runs` runs from the scenario's seed through a mission
/// study's covariance window (its real outages). With an attitude schedule
/// the truth flies the mission's attitude over the window
/// ([`super::mission::with_window_profile`]), whose rate history the
/// window's setup carries; without one, the LVLH hold of the covariance
/// case, as before schedules.
///
/// The runs start at the study's covariance snapshot
/// ([`mission_start_s`], `montecarlo.mission_lead_orbits` before the peak
/// window), each from a joint draw of its filter error and truth constants
/// from the covariance analysis's state there
/// ([`crate::montecarlo::RunPlan::starting_at`]; with carried calibration
/// states, their errors drawn jointly too and the extended filter started
/// with the whole filter covariance), not through the whole lead; without
/// a snapshot, from the window's start.
///
/// ```
/// use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
/// let sets: Vec<String> = ["mission.duration_days=1", "covariance.orbits=2"].map(String::from).into();
/// let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets).unwrap().scenario;
/// let st = adkit::study::mission::analyse(&sc).unwrap();
/// let stats = adkit::study::montecarlo::through_mission_window(&sc, &st, 2, None).unwrap();
/// assert_eq!((stats.runs, stats.seed), (2, sc.montecarlo.seed));
/// assert!(stats.failures.is_empty());
/// assert!(stats.start_s > 0.0);
/// ```
pub fn through_mission_window(
    sc: &Scenario,
    st: &crate::mission::MissionStudy,
    runs: u64,
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> Result<MonteCarloStats, MonteCarloError> {
    // (With carried calibration states the snapshot holds them too: the
    // runs start late with the extended filter.)
    let start = st.covariance_real.result.snapshot.as_ref();
    if sc.mission.as_ref().is_some_and(|m| m.schedule.is_some()) {
        return super::mission::with_window_profile(sc, st.covariance_window, |p| {
            crate::montecarlo::run_from(
                &st.window_setup,
                p,
                start,
                runs,
                sc.montecarlo.seed,
                progress,
            )
        })
        .map_err(|e| MonteCarloError::Setup(e.to_string()))?;
    }
    crate::montecarlo::run_from(
        &st.window_setup,
        &super::covariance::profile(sc),
        start,
        runs,
        sc.montecarlo.seed,
        progress,
    )
}

#[cfg(test)]
mod tests {
    use crate::attitude::AttitudeProfile;
    use crate::covariance::{CovarianceSetup, TruthLayout};
    use crate::montecarlo::{
        chi_square_quantile, psd_factor, rng, RunOutcome, RunPlan, StartState,
    };
    use crate::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
    use nalgebra::{DMatrix, DVector, UnitQuaternion, Vector3};
    use rand::Rng;
    use rand_distr::StandardNormal;

    /// The default scenario's Monte Carlo setup with every kind of
    /// truth-only state: per-tracker channels with tracker biases, a head
    /// misalignment and field-of-view error, gyro scale factor and
    /// misalignment, and a bias instability.
    fn rich() -> (CovarianceSetup, UnitQuaternion<f64>) {
        let sets = [
            "montecarlo.orbits=0.3",
            "filter.measurement=per-tracker",
            "gyro.scale_factor_ppm_3sigma=300",
            "gyro.misalignment_arcsec_3sigma=30",
            "gyro.bias_instability_deg_per_hr_1sigma=0.01",
            "gyro.bias_instability_correlation_time_s=600",
            "trackers.ST1.misalignment_cross_arcsec_3sigma=25.0",
            "trackers.ST1.fov_error_cross_arcsec_3sigma=6.0",
            "trackers.ST1.fov_error_correlation_time_s=300.0",
        ]
        .map(String::from);
        let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets)
            .unwrap()
            .scenario;
        let (setup, profile) = super::setup(&sc);
        (setup, profile.q_eci_from_body(0.0))
    }

    /// The start state in layout order, packed from its parts (not from
    /// `joint`), so the parts' mapping is checked too: `u` from `S + M` by
    /// `(S + M)ω = D(ω)u`, row i of `(S + M)` times a basis rate.
    fn pack(x: &StartState, l: &TruthLayout) -> DVector<f64> {
        let mut v = DVector::zeros(l.n);
        let put = |v: &mut DVector<f64>, o: usize, w: &Vector3<f64>| {
            (0..3).for_each(|i| v[o + i] = w[i]);
        };
        put(&mut v, 0, &x.attitude_error);
        put(&mut v, 3, &x.bias_error);
        for (c, o) in l.tracker_constant.iter().enumerate() {
            if let Some(o) = o {
                put(&mut v, *o, &x.tracker_constant[c]);
            }
        }
        if let Some(g) = l.gyro_scale_misalignment {
            let col = |k: usize| x.scale_misalignment * Vector3::ith(k, 1.0);
            let (ex, ey, ez) = (col(0), col(1), col(2));
            // sx, sy, sz, mxy, mxz, myx, myz, mzx, mzy.
            let u = [ex.x, ey.y, ez.z, ey.x, ez.x, ex.y, ez.y, ex.z, ey.z];
            (0..9).for_each(|i| v[g + i] = u[i]);
        }
        if let Some(o) = l.gyro_gauss_markov {
            put(&mut v, o, &x.gauss_markov);
        }
        for (c, o) in l.fov.iter().enumerate() {
            if let Some(o) = o {
                put(&mut v, *o, &x.fov[c]);
            }
        }
        v
    }

    /// Directions to test a sample second moment along: every state with
    /// variance, and for the strongly correlated pairs (|ρ| > 0.3) their
    /// normalised sum and difference (which see the cross-covariance).
    fn directions(z: &DMatrix<f64>) -> Vec<DVector<f64>> {
        let n = z.nrows();
        let sd: Vec<f64> = (0..n).map(|i| z[(i, i)].sqrt()).collect();
        let mut out = Vec::new();
        for i in (0..n).filter(|&i| sd[i] > 0.0) {
            out.push(DVector::from_fn(n, |k, _| f64::from(u8::from(k == i))));
        }
        for i in 0..n {
            for j in (i + 1)..n {
                if sd[i] > 0.0 && sd[j] > 0.0 && (z[(i, j)] / (sd[i] * sd[j])).abs() > 0.3 {
                    for s in [1.0, -1.0] {
                        let mut v = DVector::zeros(n);
                        v[i] = 1.0 / sd[i];
                        v[j] = s / sd[j];
                        out.push(v);
                    }
                }
            }
        }
        out
    }

    /// For each direction v, `N vᵀSv / vᵀZv` with `S` the raw second
    /// moment of zero-mean draws is χ²(N): the number of directions it
    /// falls outside the two-sided interval at `z_q`.
    fn rejections(
        samples: &[DVector<f64>],
        z: &DMatrix<f64>,
        dirs: &[DVector<f64>],
        z_q: f64,
    ) -> usize {
        let n = samples.len() as f64;
        let (lo, hi) = (chi_square_quantile(n, -z_q), chi_square_quantile(n, z_q));
        dirs.iter()
            .filter(|v| {
                let var = (v.transpose() * z * *v)[(0, 0)];
                let ss: f64 = samples.iter().map(|y| v.dot(y).powi(2)).sum();
                !(lo..=hi).contains(&(ss / var))
            })
            .count()
    }

    #[test]
    fn a_mission_with_carried_states_starts_late_with_the_extended_filter() {
        // The mission's covariance keeps the extended snapshot, and the
        // runs start there flying the extended filter (the scale factors
        // recorded), not from the window's start.
        let sets: Vec<String> = [
            "mission.duration_days=1",
            "covariance.orbits=2",
            "gyro.scale_factor_ppm_3sigma=300",
            "filter.estimate.gyro_scale_factor=\"estimate\"",
        ]
        .map(String::from)
        .into();
        let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets)
            .unwrap()
            .scenario;
        let st = crate::study::mission::analyse(&sc).unwrap();
        let t0 = super::mission_start_s(&sc, &st.window_setup).unwrap();
        let snap = st.covariance_real.result.snapshot.as_ref().unwrap();
        assert_eq!(snap.t_s, t0);
        assert_eq!(snap.filter_covariance_full.nrows(), 6 + 9);
        let stats = super::through_mission_window(&sc, &st, 2, None).unwrap();
        assert!(stats.failures.is_empty(), "{:?}", stats.failures);
        assert_eq!(stats.start_s, t0);
        assert_eq!(stats.calibration_states.len(), 3);
    }

    #[test]
    fn late_start_draws_have_the_snapshots_joint_covariance() {
        let (setup, q0) = rich();
        let t_up = setup.update_interval_s;
        let t0 = ((0.5 * setup.duration_s) / t_up).floor() * t_up;
        let cov = crate::covariance::run_with_snapshot(&setup, Some(t0)).unwrap();
        let snap = cov.snapshot.expect("a snapshot at an update epoch");
        assert_eq!(snap.t_s, t0);
        let l = &snap.layout;
        // Every kind of truth-only state is in the layout.
        assert!(l.tracker_constant.iter().all(Option::is_some));
        assert!(l.gyro_scale_misalignment.is_some() && l.gyro_gauss_markov.is_some());
        assert!(l.fov[0].is_some());
        let z = &snap.true_covariance;
        // The filter error is strongly correlated with the truth constants
        // at t0 (else the test below could not tell a joint draw from
        // independent ones).
        let rho = |i: usize, j: usize| z[(i, j)] / (z[(i, i)] * z[(j, j)]).sqrt();
        let strongest = (0..6)
            .flat_map(|i| (6..l.n).map(move |j| (i, j)))
            .map(|(i, j)| rho(i, j).abs())
            .fold(0.0, f64::max);
        assert!(strongest > 0.5, "{strongest}");
        let plan = RunPlan::starting_at(&setup, q0, &snap).unwrap();
        assert_eq!(plan.start_s(), t0);
        assert_eq!(
            plan.n_epochs(),
            (setup.duration_s / t_up + 1e-9).floor() as usize - snap.epoch - 1
        );
        const N: u64 = 4000;
        let samples: Vec<DVector<f64>> = (0..N)
            .map(|i| {
                let x = plan.start_state(7, i).unwrap();
                let v = pack(&x, l);
                assert!((&v - &x.joint).amax() == 0.0);
                v
            })
            .collect();
        let dirs = directions(z);
        assert!(dirs.len() > l.n, "{} directions", dirs.len());
        // Two-sided z = 4.5 per direction (6.8e-6), Bonferroni over the
        // directions: family-wise false alarm below 1 % for up to 1400.
        assert!(dirs.len() <= 1400);
        assert_eq!(rejections(&samples, z, &dirs, 4.5), 0);
        // Power: draws with the filter error independent of the truth
        // states (the cross block zeroed) are rejected.
        let mut zi = z.clone();
        for i in 0..6 {
            for j in 6..l.n {
                zi[(i, j)] = 0.0;
                zi[(j, i)] = 0.0;
            }
        }
        let li = psd_factor(&zi).unwrap();
        let mut rng = rng::run_rng(7, 0);
        let wrong: Vec<DVector<f64>> = (0..N)
            .map(|_| &li * DVector::from_fn(l.n, |_, _| rng.sample::<f64, _>(StandardNormal)))
            .collect();
        assert!(rejections(&wrong, z, &dirs, 4.5) >= 2);
    }

    #[test]
    fn a_late_start_run_matches_the_same_plan_fingerprint_and_is_reproducible() {
        let (setup, q0) = rich();
        let t_up = setup.update_interval_s;
        let t0 = 100.0 * t_up;
        let cov = crate::covariance::run_with_snapshot(&setup, Some(t0)).unwrap();
        let snap = cov.snapshot.unwrap();
        let plan = RunPlan::starting_at(&setup, q0, &snap).unwrap();
        let full = RunPlan::new(&setup, q0).unwrap();
        assert_ne!(plan.fingerprint(), full.fingerprint());
        let record = |p: &RunPlan| {
            let mut v = Vec::new();
            let out = p.simulate(3, 1, &mut |e| v.push((e.epoch, e.t_s, e.post_errors())));
            assert_eq!(out, RunOutcome::Completed);
            v
        };
        let (a, b) = (record(&plan), record(&plan));
        assert_eq!(a, b);
        assert_eq!(a.len(), plan.n_epochs());
        assert_eq!((a[0].0, a[0].1), (0, t0 + t_up));
        // The true attitude at t0 is the profile's (the stepped truth).
        let q = plan.start_truth_attitude().unwrap();
        assert!(q.angle_to(&plan.truth_attitude(t0)) < 1e-9);
        // A snapshot that is not an epoch of the run is refused.
        let mut late = snap.clone();
        late.epoch = full.n_epochs() + 3;
        assert!(RunPlan::starting_at(&setup, q0, &late).is_err());
    }
}
