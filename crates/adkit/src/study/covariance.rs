//! The covariance study of a scenario: each covariance case's engine setup
//! (gyro, measurement channels with their outages, body rate) and the
//! analysis of every case (the paper's Tables 4-5).
//!
//! ```
//! use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
//! // Two orbits instead of the default's many keep the example fast.
//! let sets = ["covariance.orbits=2".to_string()];
//! let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets).unwrap().scenario;
//! let cases = adkit::study::covariance::analyse(&sc).unwrap();
//! let no_gap = cases.iter().find(|c| c.name == "no-gap").unwrap();
//! let roll_3sigma_arcsec = 3.0 * no_gap.result.final_true_sigma()[0].to_degrees() * 3600.0;
//! assert!(roll_3sigma_arcsec > 5.0 && roll_3sigma_arcsec < 20.0);
//! ```

use nalgebra::Matrix3;
use rayon::prelude::*;

use crate::attitude::{AttitudeProfile, LvlhHold};
use crate::covariance::{
    run, summary, CaseResult, Channel, CovarianceError, CovarianceSetup, CovarianceSummary,
    SummaryMethod, MAX_STORED_EPOCHS,
};
use crate::interval::{intersect_all, union};
use crate::keepout::Interval;
use crate::scenario::{MeasurementMode, OutageSpec, Scenario};

/// Outage intervals of each tracker over the run for covariance case `case`.
///
/// ```
/// let sc = adkit::scenario::Scenario::paper_default();
/// let outages = adkit::study::covariance::tracker_outages(&sc, 1);
/// assert_eq!(outages.len(), 2);
/// assert_eq!(outages[0][0].duration_s(), 750.0);
/// ```
pub fn tracker_outages(sc: &Scenario, case: usize) -> Vec<Vec<Interval>> {
    let cs = &sc.covariance;
    let period = sc.orbit.period_s();
    let mut out = vec![Vec::new(); sc.trackers.len()];
    for spec in &cs.cases[case].outages {
        match spec {
            OutageSpec::PerOrbit {
                trackers,
                count,
                duration_s,
                first_start_s,
            } => {
                let n_orbits = (cs.duration_s / period).ceil() as usize + 1;
                for k in 0..n_orbits {
                    for j in 0..*count {
                        let t0 = k as f64 * period
                            + first_start_s
                            + j as f64 * period / f64::from(*count);
                        if t0 < cs.duration_s {
                            for &t in trackers {
                                out[t]
                                    .push(Interval::new(t0, (t0 + duration_s).min(cs.duration_s)));
                            }
                        }
                    }
                }
            }
            OutageSpec::Interval { trackers, interval } => {
                for &t in trackers {
                    out[t].push(*interval);
                }
            }
        }
    }
    out.into_iter().map(union).collect()
}

/// The measurement channels of the scenario's filter, with per-tracker
/// outages `outages` (one list per tracker): one fused channel, blind only
/// when every tracker is, or one channel per tracker through its mounting.
pub fn channels(sc: &Scenario, outages: Vec<Vec<Interval>>) -> Vec<Channel> {
    let cs = &sc.covariance;
    if sc.trackers.is_empty() {
        // Earth and sun sensors only (scenario check): no tracker channel.
        return Vec::new();
    }
    match cs.measurement {
        MeasurementMode::Fused => {
            // The assembly is blind only when every tracker is.
            let all = intersect_all(&outages);
            vec![Channel {
                name: "fused".into(),
                dcm_body_from_sensor: Matrix3::identity(),
                noise: cs.fused,
                outages: all,
                // Per-head errors need per-tracker channels (checked).
                errors: Default::default(),
            }]
        }
        MeasurementMode::PerTracker => sc
            .trackers
            .iter()
            .zip(&sc.tracker_noise)
            .zip(outages)
            .zip(&sc.tracker_errors)
            .map(|(((t, n), o), e)| Channel {
                name: t.name.clone(),
                dcm_body_from_sensor: *t.q_body_from_tracker.to_rotation_matrix().matrix(),
                noise: *n,
                outages: o,
                errors: *e,
            })
            .collect(),
    }
}

/// The attitude profile of the covariance analysis: LVLH hold with the
/// offsets of the scenario's `covariance.attitude` case.
pub fn profile(sc: &Scenario) -> LvlhHold {
    LvlhHold::new(sc.orbit, sc.attitude_cases[sc.covariance.attitude].offsets)
}

/// The covariance engine's setup for case `case`.
///
/// ```
/// let sc = adkit::scenario::Scenario::paper_default();
/// let setup = adkit::study::covariance::setup(&sc, 1);
/// // The paper's fused measurement, blind twice per orbit in lunar-gap.
/// assert_eq!(setup.channels.len(), 1);
/// assert!(!setup.channels[0].outages.is_empty());
/// let result = adkit::covariance::run(&setup).unwrap();
/// assert!(result.peak_true_prior_sigma()[0] > result.final_true_sigma()[0]);
/// ```
pub fn setup(sc: &Scenario, case: usize) -> CovarianceSetup {
    let cs = &sc.covariance;
    let channels = channels(sc, tracker_outages(sc, case));
    let truth_has_tracker_bias = channels.iter().any(|c| c.noise.has_bias());
    let e = &cs.estimate;
    let estimate = crate::covariance::EstimateChoices {
        gyro_scale_factor: e.gyro_scale_factor,
        gyro_misalignment: e.gyro_misalignment,
        // (None when ignored, so an all-ignored setup is the default.)
        // Per-tracker channels are the heads in order, each with its own
        // `estimate_bias` where given; the fused channel takes the
        // filter-wide key (a per-head one is refused there).
        tracker_bias: if !e.any_tracker_carried() {
            Vec::new()
        } else if cs.measurement == MeasurementMode::PerTracker {
            (0..channels.len()).map(|i| e.tracker(i)).collect()
        } else {
            vec![e.tracker_bias; channels.len()]
        },
    };
    CovarianceSetup {
        gyro: cs.gyro,
        channels,
        update_interval_s: cs.update_interval_s,
        partial_windows: cs.partial_windows,
        initial_attitude_sigma_rad: cs.initial_attitude_sigma_rad,
        duration_s: cs.duration_s,
        body_rate: profile(sc).body_rate_body(0.0).into(),
        peak_window_s: sc.orbit.period_s(),
        truth_has_tracker_bias,
        compute_budget: true,
        max_stored_epochs: MAX_STORED_EPOCHS,
        store_peak_window_only: false,
        split_budget: false,
        estimate,
    }
}

/// The merged outages of covariance case `case`'s measurement channels:
/// the intervals in which some channel is blind (in fused mode, only when
/// every tracker is).
fn case_outages(sc: &Scenario, case: usize) -> Vec<Interval> {
    outages_of(&channels(sc, tracker_outages(sc, case)))
}

fn outages_of(channels: &[Channel]) -> Vec<Interval> {
    union(
        channels
            .iter()
            .flat_map(|c| c.outages.iter().copied())
            .collect(),
    )
}

/// The covariance case a mission study is set beside: the one called
/// `lunar-gap` (the embedded default's assumed gaps) when there is one,
/// else the last case whose measurement has an outage; `None` when no case
/// has one. Decided from the scenario's case definitions, without running
/// the covariance analysis.
///
/// ```
/// let sc = adkit::scenario::Scenario::paper_default();
/// let i = adkit::study::covariance::assumed_outage_case(&sc).unwrap();
/// assert_eq!(sc.covariance.cases[i].name, "lunar-gap");
/// ```
pub fn assumed_outage_case(sc: &Scenario) -> Option<usize> {
    let cases = &sc.covariance.cases;
    cases
        .iter()
        .position(|c| c.name == "lunar-gap")
        .or_else(|| {
            (0..cases.len())
                .rev()
                .find(|&i| !case_outages(sc, i).is_empty())
        })
}

/// Runs covariance case `case` of the scenario (one element of
/// [`analyse`]).
///
/// ```
/// use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
/// let sets = ["covariance.orbits=2".to_string()];
/// let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets).unwrap().scenario;
/// let i = adkit::study::covariance::assumed_outage_case(&sc).unwrap();
/// let case = adkit::study::covariance::analyse_case(&sc, i).unwrap();
/// assert_eq!(case.name, "lunar-gap");
/// // Two outages per orbit, merged, over two orbits.
/// assert!(case.outages.len() >= 2);
/// assert!(case.result.peak_true_prior_sigma()[0] > case.result.final_true_sigma()[0]);
/// ```
pub fn analyse_case(sc: &Scenario, case: usize) -> Result<CaseResult, CovarianceError> {
    let setup = setup(sc, case);
    let outages = outages_of(&setup.channels);
    if let Some(two) = two_axis_setup(sc, setup.clone())? {
        // Earth and sun sensors: the two-axis engine, with the trackers'
        // outages shaded and the sun sensors' eclipses.
        let mut shaded = outages;
        shaded.extend(
            two.channels
                .iter()
                .filter(|c| c.kind == crate::covariance::two_axis::TwoAxisKind::SunSensor)
                .flat_map(|c| c.outages.iter().copied()),
        );
        return Ok(CaseResult {
            name: sc.covariance.cases[case].name.clone(),
            result: crate::covariance::two_axis::run(&two)?,
            outages: union(shaded),
        });
    }
    Ok(CaseResult {
        name: sc.covariance.cases[case].name.clone(),
        result: run(&setup)?,
        outages,
    })
}

/// The two-axis engine's setup around `base` when the scenario has Earth
/// or sun sensors ([`super::two_axis::setup`]).
fn two_axis_setup(
    sc: &Scenario,
    base: CovarianceSetup,
) -> Result<Option<crate::covariance::two_axis::TwoAxisSetup>, CovarianceError> {
    super::two_axis::setup(sc, base).map_err(|e| CovarianceError::Setup(e.to_string()))
}

/// The headline numbers of covariance case `case` (what `adkit covariance
/// --json` prints for it, with the error budget), computed as
/// `covariance.method` says: by default with the steady-state and periodic
/// solvers ([`crate::covariance::summary`]), which give the transient's
/// end values and last-orbit peaks without stepping the whole run.
///
/// ```
/// let sc = adkit::scenario::Scenario::paper_default();
/// let fast = adkit::study::covariance::summarise_case(&sc, 0).unwrap();
/// let slow = adkit::study::covariance::analyse_case(&sc, 0).unwrap().result.summary();
/// let roll = |s: &adkit::covariance::CovarianceSummary| s.final_true_sigma[0];
/// assert!((roll(&fast) / roll(&slow) - 1.0).abs() < 1e-6);
/// ```
pub fn summarise_case(sc: &Scenario, case: usize) -> Result<CovarianceSummary, CovarianceError> {
    if sc.two_axis.any() {
        // (No fast solver for time-varying rows: the transient's numbers.)
        return Ok(analyse_case(sc, case)?.result.summary());
    }
    summary(&setup(sc, case), sc.covariance.method)
}

/// [`summarise_case`] without the error budget (`budget` empty; the other
/// numbers the same), as a sweep asks: the fast solvers then skip the
/// per-source shares.
///
/// ```
/// let sc = adkit::scenario::Scenario::paper_default();
/// let with = adkit::study::covariance::summarise_case(&sc, 1).unwrap();
/// let without = adkit::study::covariance::summarise_case_without_budget(&sc, 1).unwrap();
/// assert!(without.budget.is_empty() && !with.budget.is_empty());
/// let rel = without.peak_true_prior_sigma[0] / with.peak_true_prior_sigma[0] - 1.0;
/// assert!(rel.abs() < 1e-12);
/// ```
pub fn summarise_case_without_budget(
    sc: &Scenario,
    case: usize,
) -> Result<CovarianceSummary, CovarianceError> {
    let mut s = setup(sc, case);
    s.compute_budget = false;
    if let Some(two) = two_axis_setup(sc, s.clone())? {
        return Ok(crate::covariance::two_axis::run(&two)?.summary());
    }
    summary(&s, sc.covariance.method)
}

/// Runs every covariance case of the scenario, in parallel.
///
/// ```
/// use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
/// let sets: Vec<String> = ["covariance.orbits=2"].map(String::from).into();
/// let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets).unwrap().scenario;
/// let cases = adkit::study::covariance::analyse(&sc).unwrap();
/// let names: Vec<&str> = cases.iter().map(|c| c.name.as_str()).collect();
/// assert_eq!(names, ["no-gap", "lunar-gap"]);
/// // The gaps cost knowledge: a higher peak attitude sigma.
/// let peak = |i: usize| cases[i].result.peak_true_prior_sigma()[0];
/// assert!(peak(1) > peak(0));
/// ```
pub fn analyse(sc: &Scenario) -> Result<Vec<CaseResult>, CovarianceError> {
    (0..sc.covariance.cases.len())
        .into_par_iter()
        .map(|i| analyse_case(sc, i))
        .collect()
}

/// Where the time series of `adkit covariance` starts for covariance case
/// `setup` of the scenario: the last `covariance.series_orbits` orbits
/// before the run's last epoch (0 when that is the whole run), the span
/// the figures show.
pub fn series_start_s(sc: &Scenario, setup: &CovarianceSetup) -> f64 {
    let t_up = setup.update_interval_s;
    let n_windows = (setup.duration_s / t_up + 1e-9).floor() as usize;
    // The last epoch as the engine computes it (`w·T + T`).
    let t_end = n_windows.saturating_sub(1) as f64 * t_up + t_up;
    (t_end - sc.covariance.series_orbits * sc.orbit.period_s()).max(0.0)
}

/// Covariance case `case` as `adkit covariance` shows it: the tables (end
/// of the run, last-orbit peaks, error budget) of the whole run, and the
/// epochs of its last `covariance.series_orbits` orbits only
/// ([`series_start_s`]), stepped from the state the steady-state and
/// periodic solvers give at their start ([`crate::covariance::run_tail`]):
/// the same numbers as [`analyse_case`]'s to about 1e-12 relative, in a
/// fraction of the time.
///
/// [`analyse_case`] itself (the whole run stepped) where the tail does not
/// apply: Earth or sun sensors, `covariance.method = "transient"`, a
/// series as long as the run, and wherever the fast solvers do not
/// (a varying body rate, a gyro bias instability, a filter tuned to other
/// noises, a tracker field-of-view error or harmonics, carried calibration
/// states, more than four channels, no stabilising steady state).
///
/// ```
/// use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
/// let sets = ["covariance.orbits=6".to_string()];
/// let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets).unwrap().scenario;
/// let tail = adkit::study::covariance::analyse_case_series(&sc, 1).unwrap();
/// let whole = adkit::study::covariance::analyse_case(&sc, 1).unwrap();
/// // Two orbits of epochs, not six.
/// assert!(tail.result.epochs.len() * 2 < whole.result.epochs.len());
/// let peak = |c: &adkit::covariance::CaseResult| c.result.peak_true_prior_sigma()[0];
/// assert!((peak(&tail) / peak(&whole) - 1.0).abs() < 1e-9);
/// ```
pub fn analyse_case_series(sc: &Scenario, case: usize) -> Result<CaseResult, CovarianceError> {
    if sc.two_axis.any() || sc.covariance.method == SummaryMethod::Transient {
        return analyse_case(sc, case);
    }
    let setup = setup(sc, case);
    match crate::covariance::run_tail(&setup, series_start_s(sc, &setup))? {
        Some(result) => Ok(CaseResult {
            name: sc.covariance.cases[case].name.clone(),
            result,
            outages: outages_of(&setup.channels),
        }),
        None => analyse_case(sc, case),
    }
}

/// [`analyse_case_series`] of every covariance case, in parallel: what
/// `adkit covariance` prints and writes ([`analyse`] steps every case's
/// whole run, as `adkit covariance --full-transient` and the report do).
///
/// ```
/// use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
/// let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &[]).unwrap().scenario;
/// let cases = adkit::study::covariance::analyse_series(&sc).unwrap();
/// let no_gap = &cases[0];
/// let roll_3sigma_arcsec = 3.0 * no_gap.result.final_true_sigma()[0].to_degrees() * 3600.0;
/// assert!((roll_3sigma_arcsec - 10.03).abs() < 0.005);
/// ```
pub fn analyse_series(sc: &Scenario) -> Result<Vec<CaseResult>, CovarianceError> {
    (0..sc.covariance.cases.len())
        .into_par_iter()
        .map(|i| analyse_case_series(sc, i))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::CovarianceCase;

    fn with_cases(cases: Vec<CovarianceCase>) -> Scenario {
        let mut sc = Scenario::paper_default();
        sc.covariance.cases = cases;
        sc
    }

    fn case(name: &str, outages: Vec<OutageSpec>) -> CovarianceCase {
        CovarianceCase {
            name: name.into(),
            outages,
        }
    }

    fn gap(trackers: Vec<usize>) -> OutageSpec {
        OutageSpec::Interval {
            trackers,
            interval: Interval::new(100.0, 400.0),
        }
    }

    #[test]
    fn assumed_outage_case_prefers_the_paper_name() {
        let sc = Scenario::paper_default();
        let i = assumed_outage_case(&sc).unwrap();
        assert_eq!(sc.covariance.cases[i].name, "lunar-gap");
        // `lunar-gap` wins even when a later case has an outage too.
        let mut cases = sc.covariance.cases.clone();
        cases.push(case("later", vec![gap(vec![0, 1])]));
        let sc = with_cases(cases);
        assert_eq!(
            sc.covariance.cases[assumed_outage_case(&sc).unwrap()].name,
            "lunar-gap"
        );
    }

    #[test]
    fn assumed_outage_case_is_the_last_user_case_with_an_outage() {
        let sc = with_cases(vec![
            case("first", vec![gap(vec![0, 1])]),
            case("second", vec![gap(vec![0, 1])]),
            case("clear", vec![]),
            // Fused: one tracker blind is no measurement outage.
            case("one-blind", vec![gap(vec![0])]),
        ]);
        assert_eq!(assumed_outage_case(&sc), Some(1));
        let mut per_tracker = sc.clone();
        per_tracker.covariance.measurement = MeasurementMode::PerTracker;
        assert_eq!(assumed_outage_case(&per_tracker), Some(3));
    }

    #[test]
    fn assumed_outage_case_is_none_without_an_outage() {
        let sc = with_cases(vec![case("clear", vec![]), case("also-clear", vec![])]);
        assert_eq!(assumed_outage_case(&sc), None);
    }

    #[test]
    fn assumed_outage_case_agrees_with_the_results() {
        let sc = with_cases(vec![
            case("first", vec![gap(vec![0, 1])]),
            case("clear", vec![]),
        ]);
        for i in 0..sc.covariance.cases.len() {
            assert_eq!(case_outages(&sc, i), setup(&sc, i).channels[0].outages);
        }
    }
}
