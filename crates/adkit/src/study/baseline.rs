//! The conventional baseline `adkit report` sets beside a star-tracker
//! design (`report.baseline`): the paper's KOMPSAT attitude determination
//! (its Table 3: gyros, two Earth horizon sensors, two fine sun sensors),
//! flown on the scenario's own orbit, against the scenario's covariance
//! cases. This is the paper's argument for star trackers.
//!
//! **The baseline's sensors** are those of `examples/kompsat/scenario.toml`,
//! embedded here as they are ([`KOMPSAT_SCENARIO_TOML`]; their sources are in
//! `examples/kompsat/README.md`), so the example and the report cannot
//! disagree. Only the orbit and the Sun are the scenario's: its `[orbit]`
//! (altitude, inclination, node) and the season `covariance.season` names
//! (the first `[[seasons]]` entry by default). The baseline keeps its own
//! LVLH attitude (the Earth sensors need the nadir in view), filter, gyro
//! and run length (15 orbits, counted on the scenario's orbit).
//!
//! **The figures compared** are those the knowledge requirements use: the
//! largest a-priori true-error 1σ over the last orbit, per axis, attitude
//! and gyro drift ([`CovarianceResult::peak_true_prior_sigma`]); the ratio
//! is the baseline's over the design's (above 1: the star-tracker design
//! knows its attitude that many times better).
//!
//! [`CovarianceResult::peak_true_prior_sigma`]: crate::covariance::CovarianceResult::peak_true_prior_sigma

use crate::covariance::{CaseResult, CovarianceError, StateSigma};
use crate::scenario::{load_scenario, ReportBaseline, Scenario, ScenarioError};

/// The KOMPSAT baseline scenario: `examples/kompsat/scenario.toml`, kept
/// inside the crate (`study/kompsat.toml`) so that the crate packages and
/// builds on its own; a validation test keeps the two files identical.
pub const KOMPSAT_SCENARIO_TOML: &str = include_str!("kompsat.toml");

/// The origin named in messages about the embedded baseline.
pub const KOMPSAT_ORIGIN: &str = "<embedded KOMPSAT baseline (examples/kompsat/scenario.toml)>";

/// Why the baseline could not be built or run.
#[derive(Debug, thiserror::Error)]
pub enum BaselineError {
    /// The baseline does not accept the scenario's orbit.
    #[error("report.baseline = \"{baseline}\" on this scenario's orbit: {source}")]
    Scenario {
        /// The baseline's name.
        baseline: &'static str,
        /// The baseline scenario's error.
        source: ScenarioError,
    },
    /// The covariance engine failed.
    #[error(transparent)]
    Covariance(#[from] CovarianceError),
}

/// One covariance case of the design beside the baseline.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignFigures {
    /// The scenario's covariance case.
    pub case: String,
    /// Its largest a-priori true-error 1σ over the last orbit.
    pub sigma: StateSigma,
    /// Baseline over design, attitude knowledge, roll / pitch / yaw.
    pub attitude_ratio: [f64; 3],
    /// Baseline over design, drift (gyro-bias) knowledge, roll / pitch / yaw.
    pub drift_ratio: [f64; 3],
}

/// The baseline flown on the scenario's orbit, beside the design's cases.
#[derive(Debug, Clone)]
pub struct BaselineComparison {
    /// Which baseline.
    pub baseline: ReportBaseline,
    /// The baseline scenario's title.
    pub baseline_name: String,
    /// The season (Sun) both fly.
    pub season: String,
    /// The baseline's covariance run.
    pub baseline_case: CaseResult,
    /// Its largest a-priori true-error 1σ over the last orbit.
    pub baseline_sigma: StateSigma,
    /// The scenario's cases, in order.
    pub designs: Vec<DesignFigures>,
    /// The baseline scenario's warnings on this orbit (a sun sensor that
    /// never sees the Sun).
    pub warnings: Vec<String>,
}

/// The checked baseline scenario on `sc`'s orbit and Sun (`None` for
/// `report.baseline = "none"`).
///
/// ```
/// let sc = adkit::scenario::Scenario::paper_default();
/// let b = adkit::study::baseline::baseline_scenario(&sc).unwrap().unwrap();
/// assert_eq!(b.orbit, sc.orbit);
/// assert!(b.trackers.is_empty() && b.two_axis.any());
/// ```
pub fn baseline_scenario(sc: &Scenario) -> Result<Option<Scenario>, BaselineError> {
    match sc.report_baseline {
        ReportBaseline::None => Ok(None),
        ReportBaseline::Kompsat => {
            let name = ReportBaseline::Kompsat.as_str();
            // The altitude through the file, so that every length counted
            // in orbits is counted on this orbit; then the orbit itself.
            let sets = [format!("orbit.altitude_km={}", sc.orbit.altitude_km)];
            let mut b = load_scenario(KOMPSAT_ORIGIN, KOMPSAT_SCENARIO_TOML, &sets)
                .map_err(|source| BaselineError::Scenario {
                    baseline: name,
                    source,
                })?
                .scenario;
            b.orbit = sc.orbit;
            b.inclination_from_j2 = sc.inclination_from_j2;
            b.seasons = vec![sc.seasons[sc.two_axis.season].clone()];
            b.two_axis.season = 0;
            b.report_baseline = ReportBaseline::None;
            Ok(Some(b))
        }
    }
}

/// Runs the baseline on `sc`'s orbit and sets it beside `design`, the
/// scenario's covariance cases ([`super::covariance::analyse`]); `None` for
/// `report.baseline = "none"`.
pub fn compare(
    sc: &Scenario,
    design: &[CaseResult],
) -> Result<Option<BaselineComparison>, BaselineError> {
    let Some(b) = baseline_scenario(sc)? else {
        return Ok(None);
    };
    let baseline_case = super::covariance::analyse_case(&b, 0)?;
    let baseline_sigma = baseline_case.result.peak_true_prior_sigma();
    let ratio = |num: &[f64; 3], den: &[f64; 3]| std::array::from_fn(|i| num[i] / den[i]);
    let designs = design
        .iter()
        .map(|c| {
            let sigma = c.result.peak_true_prior_sigma();
            DesignFigures {
                case: c.name.clone(),
                attitude_ratio: ratio(&baseline_sigma.attitude_rad, &sigma.attitude_rad),
                drift_ratio: ratio(&baseline_sigma.bias_rad_per_s, &sigma.bias_rad_per_s),
                sigma,
            }
        })
        .collect();
    Ok(Some(BaselineComparison {
        baseline: sc.report_baseline,
        baseline_name: b.name.clone(),
        season: b.seasons[0].name.clone(),
        warnings: b.sun_sensor_warnings(),
        baseline_case,
        baseline_sigma,
        designs,
    }))
}
