//! Requirement verdicts: the checks of a study's records against the
//! scenario's keep-outs and knowledge requirements, and the consistency of
//! the filter with its Monte Carlo errors, as typed records in SI units.
//! Formatting (rounding, units, words) is the report's.
//!
//! ```
//! use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
//! use adkit::requirements::{keepout_verdicts, RequirementKind};
//! let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &[]).unwrap().scenario;
//! let study = adkit::study::keepout::analyse(&sc);
//! let v = keepout_verdicts(&sc.trackers, &study);
//! let st1_sun = v
//!     .iter()
//!     .find(|v| v.subject == "ST1" && v.kind == RequirementKind::SunKeepout)
//!     .unwrap();
//! assert!(!st1_sun.passed);
//! assert!((st1_sun.margin.to_degrees() + 5.4).abs() < 0.05);
//! assert_eq!((st1_sun.cases_failing, st1_sun.cases_total), (2, 15));
//! ```

use crate::covariance::{CaseResult, StateSigma};
use crate::keepout::{KeepoutStudy, TrackerGeometry};
use crate::montecarlo::{MonteCarloSummary, NeesVerdict};
use crate::scenario::{Requirements, Scenario};

/// What a requirement constrains.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RequirementKind {
    /// A tracker's minimum angle to the Sun (rad).
    SunKeepout,
    /// A tracker's minimum angle to the Earth limb (rad).
    EarthLimbKeepout,
    /// A tracker's minimum angle to the Moon's limb (rad).
    MoonKeepout,
    /// Attitude knowledge on one axis, 3σ (rad).
    AttitudeKnowledge,
    /// Drift (bias) knowledge on one axis, 3σ (rad/s).
    DriftKnowledge,
    /// At least k of the n trackers available (optionally k pairwise at
    /// least the minimum separation apart), every time: required k,
    /// achieved the fewest usable heads at any time (a count).
    TrackersAvailable,
    /// A tracker's Moon keep-out over a dated mission: required no outage,
    /// achieved the longest Moon outage (s).
    MoonOutage,
}

impl RequirementKind {
    /// The kind's name in machine-readable outputs: the sweep's
    /// `req.KIND.…` columns and its shards' `rows.json`.
    pub fn key_name(self) -> &'static str {
        match self {
            RequirementKind::SunKeepout => "sun_keepout",
            RequirementKind::EarthLimbKeepout => "earth_limb_keepout",
            RequirementKind::MoonKeepout => "moon_keepout",
            RequirementKind::AttitudeKnowledge => "attitude_knowledge",
            RequirementKind::DriftKnowledge => "drift_knowledge",
            RequirementKind::TrackersAvailable => "trackers_available",
            RequirementKind::MoonOutage => "moon_outage",
        }
    }

    /// The physical quantity of the values.
    pub fn quantity(self) -> Quantity {
        match self {
            RequirementKind::DriftKnowledge => Quantity::AngularRate,
            RequirementKind::TrackersAvailable => Quantity::Count,
            RequirementKind::MoonOutage => Quantity::Duration,
            _ => Quantity::Angle,
        }
    }
    /// Whether the achieved value must be at least or at most the required one.
    pub fn limit(self) -> Limit {
        match self {
            RequirementKind::AttitudeKnowledge
            | RequirementKind::DriftKnowledge
            | RequirementKind::MoonOutage => Limit::AtMost,
            _ => Limit::AtLeast,
        }
    }
}

/// The quantity of a verdict's values (SI).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// rad.
    Angle,
    /// rad/s.
    AngularRate,
    /// A number of trackers.
    Count,
    /// s.
    Duration,
}

/// The direction of a requirement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Limit {
    /// Achieved ≥ required (a keep-out angle).
    AtLeast,
    /// Achieved ≤ required (a knowledge error).
    AtMost,
}

/// Where the worst case of a requirement is.
#[derive(Debug, Clone, PartialEq)]
pub enum WorstCase {
    /// A keep-out scan case.
    Scan {
        /// Attitude case.
        attitude: String,
        /// Season.
        season: String,
    },
    /// An attitude case whose value is the same in every season (the Earth
    /// limb in LVLH hold).
    EverySeason {
        /// Attitude case.
        attitude: String,
    },
    /// The peak over the last orbit of a covariance case.
    CovariancePeak {
        /// Covariance case.
        case: String,
    },
    /// An instant of the dated mission.
    DatedInstant {
        /// When, s from the mission start.
        t_s: f64,
    },
    /// An interval of a dated mission, s from its start.
    Dated {
        /// The interval.
        interval: crate::interval::Interval,
    },
    /// Nothing fails (a dated requirement with no failing interval).
    None,
}

/// One requirement's verdict, SI (rad or rad/s, per [`RequirementKind::quantity`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RequirementVerdict {
    /// What is constrained.
    pub kind: RequirementKind,
    /// The tracker (keep-outs) or the axis name (knowledge: roll, pitch, yaw).
    pub subject: String,
    /// Required value.
    pub required: f64,
    /// Achieved (worst) value.
    pub achieved: f64,
    /// Margin, positive when met.
    pub margin: f64,
    /// Met?
    pub passed: bool,
    /// Where the worst case is.
    pub worst_case: WorstCase,
    /// Cases that fail the requirement (keep-outs: of the scan cases; the
    /// availability: of the (attitude, season) scenes; dated requirements:
    /// the failing intervals).
    pub cases_failing: usize,
    /// Cases checked (dated requirements: 1, the mission).
    pub cases_total: usize,
}

/// The axis names of knowledge requirements, in state order.
pub const AXES: [&str; 3] = ["roll", "pitch", "yaw"];

/// Keep-out verdicts per tracker: Sun, Earth limb and (when the tracker has
/// one) Moon, each at the worst scan case.
pub fn keepout_verdicts(
    trackers: &[TrackerGeometry],
    study: &KeepoutStudy,
) -> Vec<RequirementVerdict> {
    let mut out = Vec::new();
    for tr in trackers {
        let cases: Vec<_> = study
            .cases
            .iter()
            .filter(|c| c.tracker == tr.name)
            .collect();
        let n = cases.len();
        // The Sun counts only when not hidden by the Earth.
        if let Some((w, m)) = cases
            .iter()
            .filter_map(|c| c.sun_visible_margin_rad.map(|m| (c, m)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
        {
            out.push(RequirementVerdict {
                kind: RequirementKind::SunKeepout,
                subject: tr.name.clone(),
                required: tr.sun_keepout_rad,
                achieved: w
                    .min_sun_visible
                    .map_or(w.min_sun.angle_rad, |x| x.angle_rad),
                margin: m,
                passed: m >= 0.0,
                worst_case: WorstCase::Scan {
                    attitude: w.attitude.clone(),
                    season: w.season.clone(),
                },
                cases_failing: cases.iter().filter(|c| !c.sun_keepout_ok()).count(),
                cases_total: n,
            });
        }
        if let Some(w) = cases
            .iter()
            .min_by(|a, b| a.earth_limb_margin_rad.total_cmp(&b.earth_limb_margin_rad))
        {
            out.push(RequirementVerdict {
                kind: RequirementKind::EarthLimbKeepout,
                subject: tr.name.clone(),
                required: tr.earth_limb_keepout_rad,
                achieved: w.min_earth_limb.angle_rad,
                margin: w.earth_limb_margin_rad,
                passed: w.earth_limb_margin_rad >= 0.0,
                // In LVLH hold the limb angle does not depend on the season.
                worst_case: WorstCase::EverySeason {
                    attitude: w.attitude.clone(),
                },
                cases_failing: cases.iter().filter(|c| !c.earth_keepout_ok()).count(),
                cases_total: n,
            });
        }
        if let Some(keepout) = tr.moon_keepout_rad {
            if let Some((w, m)) = cases
                .iter()
                .filter_map(|c| c.moon_visible_margin_rad.map(|m| (c, m)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
            {
                out.push(RequirementVerdict {
                    kind: RequirementKind::MoonKeepout,
                    subject: tr.name.clone(),
                    required: keepout,
                    achieved: w.min_moon.map_or(0.0, |x| x.angle_rad),
                    margin: m,
                    passed: m >= 0.0,
                    worst_case: WorstCase::Scan {
                        attitude: w.attitude.clone(),
                        season: w.season.clone(),
                    },
                    cases_failing: cases.iter().filter(|c| !c.moon_keepout_ok()).count(),
                    cases_total: n,
                });
            }
        }
    }
    out
}

/// The k-of-n availability verdict of a keep-out study: the scene with the
/// smallest availability fraction is the worst case; it passes when no
/// scene has an interval with fewer than k usable heads.
pub fn availability_verdict(study: &KeepoutStudy) -> Option<RequirementVerdict> {
    let w = study
        .scenes
        .iter()
        .min_by(|a, b| a.k_of_n.fraction.total_cmp(&b.k_of_n.fraction))?;
    let fewest = study
        .scenes
        .iter()
        .map(|s| s.k_of_n.min_usable)
        .min()
        .unwrap_or(0);
    let k = w.k_of_n.rule.k;
    let failing = study.scenes.iter().filter(|s| !s.k_of_n.passed()).count();
    Some(RequirementVerdict {
        kind: RequirementKind::TrackersAvailable,
        subject: format!("{k} of {}", w.k_of_n.n),
        required: k as f64,
        achieved: fewest as f64,
        margin: fewest as f64 - k as f64,
        passed: failing == 0,
        worst_case: WorstCase::Scan {
            attitude: w.attitude.clone(),
            season: w.season.clone(),
        },
        cases_failing: failing,
        cases_total: study.scenes.len(),
    })
}

/// The verdicts of a dated mission's timeline: the k-of-n availability
/// (worst case: the longest interval with fewer than k) and, per tracker
/// with a Moon keep-out, its Moon outages (worst case: the longest).
pub fn dated_verdicts(
    trackers: &[TrackerGeometry],
    tl: &crate::keepout::timeline::Timeline,
) -> Vec<RequirementVerdict> {
    let a = &tl.availability;
    let k = a.rule.k;
    let mut out = vec![RequirementVerdict {
        kind: RequirementKind::TrackersAvailable,
        subject: format!("{k} of {}", a.n),
        required: k as f64,
        achieved: a.min_usable as f64,
        margin: a.min_usable as f64 - k as f64,
        passed: a.passed(),
        worst_case: a
            .longest()
            .map_or(WorstCase::None, |interval| WorstCase::Dated { interval }),
        cases_failing: a.short.len(),
        cases_total: 1,
    }];
    for (tr, t) in trackers.iter().zip(&tl.trackers) {
        if tr.moon_keepout_rad.is_none() {
            continue;
        }
        let moon: &[crate::interval::Interval] = t
            .by_body
            .iter()
            .find(|(b, _)| *b == crate::keepout::Body::Moon)
            .map_or(&[], |(_, v)| v.as_slice());
        let longest = moon.iter().copied().reduce(|x, y| {
            if y.duration_s() > x.duration_s() {
                y
            } else {
                x
            }
        });
        let d = longest.map_or(0.0, |i| i.duration_s());
        out.push(RequirementVerdict {
            kind: RequirementKind::MoonOutage,
            subject: tr.name.clone(),
            required: 0.0,
            achieved: d,
            margin: -d,
            passed: moon.is_empty(),
            worst_case: longest.map_or(WorstCase::None, |interval| WorstCase::Dated { interval }),
            cases_failing: moon.len(),
            cases_total: 1,
        });
    }
    out
}

/// One covariance case's peaks for the knowledge verdicts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KnowledgePeak<'a> {
    /// Case name.
    pub case: &'a str,
    /// Largest a-priori true-error 1σ over the last orbit.
    pub sigma: StateSigma,
    /// Largest a-priori |mean| of the error over the last orbit, state
    /// order (rad, rad/s), when the truth has deterministic errors (the
    /// trackers' orbit harmonics); `None`: zero-mean.
    pub mean_abs: Option<[f64; 6]>,
}

/// Knowledge verdicts per axis: the largest a-priori true-error 3σ over
/// the last orbit of every covariance case against the requirement, with
/// the largest |mean| added when the truth has deterministic errors
/// (`peak |mean| + peak 3σ`, the bound the covariance report shows: never
/// below the peak of `|mean| + 3σ`).
pub fn knowledge_verdicts(req: &Requirements, cases: &[CaseResult]) -> Vec<RequirementVerdict> {
    let peaks: Vec<KnowledgePeak> = cases
        .iter()
        .map(|c| KnowledgePeak {
            case: c.name.as_str(),
            sigma: c.result.peak_true_prior_sigma(),
            mean_abs: c.result.mean_error.as_ref().map(|m| m.peak_abs_prior),
        })
        .collect();
    knowledge_verdicts_from_peaks(req, &peaks)
}

/// [`knowledge_verdicts`] from each case's peaks (however they were
/// computed).
pub fn knowledge_verdicts_from_peaks(
    req: &Requirements,
    peaks: &[KnowledgePeak],
) -> Vec<RequirementVerdict> {
    let mut out = Vec::new();
    for (kind, limits) in [
        (
            RequirementKind::AttitudeKnowledge,
            req.attitude_knowledge_rad_3sigma,
        ),
        (RequirementKind::DriftKnowledge, req.drift_rad_per_s_3sigma),
    ] {
        let Some(limits) = limits else { continue };
        let offset = if kind == RequirementKind::AttitudeKnowledge {
            0
        } else {
            3
        };
        for (i, ax) in AXES.iter().enumerate() {
            let values: Vec<(f64, &str)> = peaks
                .iter()
                .map(|p| {
                    let mean = p.mean_abs.map_or(0.0, |m| m[i + offset]);
                    (3.0 * p.sigma[i + offset] + mean, p.case)
                })
                .collect();
            let worst = values.iter().copied().max_by(|a, b| a.0.total_cmp(&b.0));
            let Some((v, case)) = worst else { continue };
            out.push(RequirementVerdict {
                kind,
                subject: ax.to_string(),
                required: limits[i],
                achieved: v,
                margin: limits[i] - v,
                passed: v <= limits[i],
                worst_case: WorstCase::CovariancePeak {
                    case: case.to_string(),
                },
                cases_failing: values.iter().filter(|(x, _)| *x > limits[i]).count(),
                cases_total: values.len(),
            });
        }
    }
    out
}

/// Every verdict of a study: the k-of-n availability (the headline
/// keep-out verdict), keep-outs per tracker, then knowledge per axis.
pub fn verdicts(
    sc: &Scenario,
    keepout: &KeepoutStudy,
    covariance: &[CaseResult],
) -> Vec<RequirementVerdict> {
    let mut out: Vec<RequirementVerdict> = availability_verdict(keepout).into_iter().collect();
    out.extend(keepout_verdicts(&sc.trackers, keepout));
    out.extend(knowledge_verdicts(&sc.requirements, covariance));
    out
}

/// Moon keep-out verdicts of a dated mission
/// ([`crate::mission::DatedOutputs::moon_minimum`]) for every tracker with a
/// Moon keep-out: the smallest angle from its boresight to the Moon's limb
/// over the mission against the keep-out. `cases_total` counts the
/// mission's Moon outages of that tracker as failing cases.
pub fn dated_moon_verdicts(
    trackers: &[TrackerGeometry],
    mission: &crate::mission::MissionStudy,
) -> Vec<RequirementVerdict> {
    trackers
        .iter()
        .zip(&mission.dated.moon_minimum)
        .filter_map(|(tr, m)| {
            let keepout = tr.moon_keepout_rad?;
            let (t_s, margin) = (*m)?;
            let outages = mission
                .timeline
                .trackers
                .iter()
                .find(|t| t.tracker == tr.name)
                .and_then(|t| {
                    t.by_body
                        .iter()
                        .find(|(b, _)| *b == crate::keepout::Body::Moon)
                })
                .map_or(0, |(_, v)| v.len());
            Some(RequirementVerdict {
                kind: RequirementKind::MoonKeepout,
                subject: tr.name.clone(),
                required: keepout,
                achieved: keepout + margin,
                margin,
                passed: margin >= 0.0,
                worst_case: WorstCase::DatedInstant { t_s },
                cases_failing: outages,
                cases_total: outages.max(1),
            })
        })
        .collect()
}

/// [`verdicts`], with a dated mission's verdicts when there is one, after
/// the keep-out verdicts: its k-of-n availability (from
/// [`dated_verdicts`]) and the Moon keep-out verdicts
/// ([`dated_moon_verdicts`]) for the trackers the seasonal study gave none
/// (it has no Moon).
pub fn verdicts_with_mission(
    sc: &Scenario,
    keepout: &KeepoutStudy,
    covariance: &[CaseResult],
    mission: Option<&crate::mission::MissionStudy>,
) -> Vec<RequirementVerdict> {
    let mut out: Vec<RequirementVerdict> = availability_verdict(keepout).into_iter().collect();
    let keep = keepout_verdicts(&sc.trackers, keepout);
    let have: Vec<String> = keep
        .iter()
        .filter(|v| v.kind == RequirementKind::MoonKeepout)
        .map(|v| v.subject.clone())
        .collect();
    out.extend(keep);
    if let Some(m) = mission {
        out.extend(
            dated_verdicts(&sc.trackers, &m.timeline)
                .into_iter()
                .filter(|v| v.kind == RequirementKind::TrackersAvailable),
        );
        out.extend(
            dated_moon_verdicts(&sc.trackers, m)
                .into_iter()
                .filter(|v| !have.contains(&v.subject)),
        );
    }
    out.extend(knowledge_verdicts(&sc.requirements, covariance));
    out
}

/// Why a filter is not consistent with its errors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InconsistencyCause {
    /// The truth has a tracker bias the filter does not estimate.
    UnestimatedTrackerBias,
    /// The truth has gyro scale-factor or misalignment errors the filter
    /// does not estimate.
    UnestimatedGyroErrors,
    /// The truth has a Gauss-Markov gyro bias instability the filter does
    /// not model.
    UnmodelledBiasInstability,
    /// The filter assumes other gyro noises (ARW, RRW) than the truth's.
    FilterTuning,
    /// The truth has an Earth-sensor radiance error (a slow two-axis
    /// sensor error) the filter does not model.
    UnmodelledRadianceError,
}

/// What the truth has that the filter does not model, for naming the cause
/// of an inconsistent Monte Carlo.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TruthExtras {
    /// Unestimated tracker errors: a constant bias, or a head's
    /// misalignment or field-of-view error.
    pub tracker_errors: bool,
    /// Gyro scale-factor or misalignment errors.
    pub gyro_errors: bool,
    /// A Gauss-Markov gyro bias instability.
    pub bias_instability: bool,
    /// The filter's assumed ARW/RRW differ from the truth's.
    pub filter_tuning: bool,
    /// A slow error of an Earth or sun sensor (the radiance error).
    pub radiance_error: bool,
}

/// Whether the filter's covariance is consistent with its errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConsistencyVerdict {
    /// Consistent, overconfident or underconfident.
    pub kind: NeesVerdict,
    /// The NEES evidence: fractions of epochs above and below the 99%
    /// interval (`None`: expected from the truth model, without runs).
    pub nees_fractions: Option<(f64, f64)>,
    /// The known cause of an inconsistency.
    pub cause: Option<InconsistencyCause>,
}

impl ConsistencyVerdict {
    /// The verdict of a Monte Carlo's NEES test. An overconfident verdict
    /// names the truth-only error behind it, in this order: the tracker
    /// errors, the gyro's scale factor and misalignment, the bias
    /// instability, then the filter's tuning; an underconfident one names
    /// the tuning when the filter assumes other noises (a filter that
    /// assumes more noise than there is); else no cause.
    pub fn from_nees(summary: &MonteCarloSummary, truth: TruthExtras) -> Self {
        let cause = match summary.verdict {
            NeesVerdict::Overconfident if truth.tracker_errors => {
                Some(InconsistencyCause::UnestimatedTrackerBias)
            }
            NeesVerdict::Overconfident if truth.gyro_errors => {
                Some(InconsistencyCause::UnestimatedGyroErrors)
            }
            NeesVerdict::Overconfident if truth.bias_instability => {
                Some(InconsistencyCause::UnmodelledBiasInstability)
            }
            NeesVerdict::Overconfident if truth.radiance_error => {
                Some(InconsistencyCause::UnmodelledRadianceError)
            }
            NeesVerdict::Overconfident | NeesVerdict::Underconfident if truth.filter_tuning => {
                Some(InconsistencyCause::FilterTuning)
            }
            _ => None,
        };
        Self {
            kind: summary.verdict,
            nees_fractions: Some((summary.fraction_above, summary.fraction_below)),
            cause,
        }
    }

    /// The verdict expected without runs: overconfident when the truth has
    /// an unestimated tracker bias, else none.
    pub fn expected(truth_has_tracker_bias: bool) -> Option<Self> {
        truth_has_tracker_bias.then_some(Self {
            kind: NeesVerdict::Overconfident,
            nees_fractions: None,
            cause: Some(InconsistencyCause::UnestimatedTrackerBias),
        })
    }
}

#[cfg(test)]
mod consistency_tests {
    use super::*;
    use crate::montecarlo::stats::{MonteCarloStats, NeesCriteria};

    /// The cause follows the truth model: tracker bias first, then the
    /// gyro's truth-only errors, else none; never for a consistent verdict.
    #[test]
    fn the_cause_follows_the_truth_model() {
        let mut s = MonteCarloStats::empty("f".into(), 1, 10.0, 1, 3, (0, 1));
        s.runs = 3;
        let mut summary = s.summary(&NeesCriteria::default());
        summary.verdict = NeesVerdict::Overconfident;
        let extras = |tracker_errors, gyro_errors, bias_instability, filter_tuning| TruthExtras {
            tracker_errors,
            gyro_errors,
            bias_instability,
            filter_tuning,
            radiance_error: false,
        };
        let cause = |b, g| ConsistencyVerdict::from_nees(&summary, extras(b, g, true, true)).cause;
        assert_eq!(
            cause(true, true),
            Some(InconsistencyCause::UnestimatedTrackerBias)
        );
        assert_eq!(
            cause(false, true),
            Some(InconsistencyCause::UnestimatedGyroErrors)
        );
        assert_eq!(
            cause(false, false),
            Some(InconsistencyCause::UnmodelledBiasInstability)
        );
        let only_tuning = extras(false, false, false, true);
        assert_eq!(
            ConsistencyVerdict::from_nees(&summary, only_tuning).cause,
            Some(InconsistencyCause::FilterTuning)
        );
        assert_eq!(
            ConsistencyVerdict::from_nees(&summary, TruthExtras::default()).cause,
            None
        );
        // Underconfidence has one known cause: a filter assuming more noise.
        summary.verdict = NeesVerdict::Underconfident;
        assert_eq!(
            ConsistencyVerdict::from_nees(&summary, only_tuning).cause,
            Some(InconsistencyCause::FilterTuning)
        );
        assert_eq!(
            ConsistencyVerdict::from_nees(&summary, extras(true, true, true, false)).cause,
            None
        );
        summary.verdict = NeesVerdict::Consistent;
        assert_eq!(
            ConsistencyVerdict::from_nees(&summary, extras(true, true, true, true)).cause,
            None
        );
    }
}
