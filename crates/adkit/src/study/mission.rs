//! The dated mission study of a scenario's `[mission]`: the keep-out
//! timeline from the real Sun, Moon and orbit, its outage statistics, and
//! the covariance through the worst real outage beside the assumed gaps.
//!
//! ```
//! use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
//! let sets = [
//!     "mission.start=2026-01-01T00:00:00".to_string(),
//!     "mission.duration_days=0.5".to_string(),
//!     "covariance.orbits=1".to_string(),
//! ];
//! let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets).unwrap().scenario;
//! let tl = adkit::study::mission::timeline(&sc, None).unwrap();
//! assert_eq!(tl.trackers.len(), sc.trackers.len());
//! let st = adkit::study::mission::analyse(&sc).unwrap();
//! assert!(st.covariance_window.end_s <= 0.5 * 86_400.0);
//! ```

use crate::attitude::sampled::SampledAttitude;
use crate::attitude::{
    AttitudeLaw, AttitudeProfile, AttitudeSchedule, Flown, FlownError, LvlhFixed, PointingMode,
    ScheduleError, Segment,
};
use crate::covariance;
use crate::covariance::CaseResult;
use crate::ephem::almanac::AlmanacSunMoon;
use crate::interval::Interval;
use crate::keepout::timeline::{timeline as dated_timeline, DatedScene, OutageStats, Timeline};
use crate::keepout::Body;
use crate::mission::{self as engine, effect, series, DatedOutputs, MissionError, MissionStudy};
use crate::orbit::{OrbitError, Trajectory};
use crate::scenario::{Mission, MissionOrbit, Scenario, ScenarioError, ScheduleMode};
use rayon::prelude::*;
use std::sync::Arc;

/// A trajectory whose time axis is shifted: `t = 0` is `offset_s` into the inner one.
struct Shifted<'a>(&'a dyn Trajectory, f64);

/// The mission's trajectory (its circle or TLE) with time 0 at the mission
/// start.
fn mission_trajectory(m: &Mission) -> Shifted<'_> {
    let inner: &dyn Trajectory = match &m.orbit {
        MissionOrbit::Circular(el) => el,
        MissionOrbit::Tle(t) => t.as_ref(),
    };
    Shifted(inner, m.orbit_offset_s)
}

impl Trajectory for Shifted<'_> {
    fn state_eci(
        &self,
        t_s: f64,
    ) -> Result<(nalgebra::Vector3<f64>, nalgebra::Vector3<f64>), OrbitError> {
        self.0.state_eci(t_s + self.1)
    }
    fn frame(&self) -> crate::frame::InertialFrame {
        self.0.frame()
    }
}

/// The keep-out timeline of the scenario's mission (time 0 = mission
/// start), over `duration_s` or the mission's whole length.
///
/// ```
/// use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
/// let sets: Vec<String> = ["mission.duration_days=1"].map(String::from).into();
/// let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets).unwrap().scenario;
/// // The first six hours only.
/// let tl = adkit::study::mission::timeline(&sc, Some(6.0 * 3600.0)).unwrap();
/// assert_eq!(tl.duration_s, 6.0 * 3600.0);
/// assert_eq!(tl.trackers.len(), 2);
/// assert!(tl.all_blind.iter().all(|i| i.end_s <= tl.duration_s));
/// ```
pub fn timeline(sc: &Scenario, duration_s: Option<f64>) -> Result<Timeline, MissionError> {
    let m = sc.mission.as_ref().ok_or(MissionError::NoMission)?;
    with_scene(sc, |scene| {
        dated_timeline(
            scene,
            &sc.trackers,
            duration_s.unwrap_or(m.duration_s),
            m.step_s,
            sc.keepout.atmosphere_height_km,
            1e-3,
        )
    })?
    .map(|tl| {
        let boresights: Vec<_> = sc.trackers.iter().map(|t| t.boresight_body).collect();
        tl.with_availability(&boresights, super::keepout::availability_rule(sc))
    })
    .map_err(MissionError::from)
}

/// Calls `f` with the scenario mission's dated scene: its orbit (time 0 at
/// the mission start), attitude and the almanac Sun and Moon.
pub fn with_scene<R>(sc: &Scenario, f: impl FnOnce(&DatedScene) -> R) -> Result<R, MissionError> {
    with_parts(sc, |_, scene| f(scene))
}

/// Calls `f` with the scenario mission's trajectory (time 0 at the mission
/// start) and its dated scene.
fn with_parts<R>(
    sc: &Scenario,
    f: impl FnOnce(&dyn Trajectory, &DatedScene) -> R,
) -> Result<R, MissionError> {
    let m = sc.mission.as_ref().ok_or(MissionError::NoMission)?;
    let traj = mission_trajectory(m);
    let ephem = AlmanacSunMoon { epoch: m.start };
    let law = attitude_law(sc)?;
    // Without a schedule the law is fixed in LVLH and the scene takes the
    // constant-mounting path, as before schedules.
    let scene = DatedScene::with_law(&traj, law.as_ref(), &ephem)?;
    Ok(f(&traj, &scene))
}

/// Calls `f` with the attitude the mission flies (its [`attitude_law`] on
/// its trajectory under the almanac Sun) over `window` and one gyro period
/// past its end (where the last piece of the window's rate history ends),
/// as a time-only profile whose `t = 0` is the window's start: the profile
/// the covariance and Monte Carlo engines take for a window run.
pub fn with_window_profile<R>(
    sc: &Scenario,
    window: Interval,
    f: impl FnOnce(&dyn AttitudeProfile) -> R,
) -> Result<R, MissionError> {
    let m = sc.mission.as_ref().ok_or(MissionError::NoMission)?;
    let traj = mission_trajectory(m);
    let ephem = AlmanacSunMoon { epoch: m.start };
    let law = attitude_law(sc)?;
    let end_s = window.end_s + sc.covariance.gyro.sample_period_s;
    let flown =
        Flown::new(&traj, &ephem, law.as_ref(), window.start_s, end_s).map_err(|e| match e {
            FlownError::Frame(f) => MissionError::Frame(f),
            FlownError::Trajectory { error, .. } => MissionError::Orbit(error),
            other => {
                MissionError::Covariance(covariance::CovarianceError::Setup(other.to_string()))
            }
        })?;
    Ok(f(&FromStart(flown, window.start_s)))
}

/// A profile on a time axis shifted by `.1`: `t = 0` is `.1` of the inner one.
struct FromStart<'a>(Flown<'a>, f64);

impl AttitudeProfile for FromStart<'_> {
    fn dcm_eci_from_body(&self, t_s: f64) -> nalgebra::Rotation3<f64> {
        self.0.dcm_eci_from_body(t_s + self.1)
    }
    fn body_rate_body(&self, t_s: f64) -> nalgebra::Vector3<f64> {
        self.0.body_rate_body(t_s + self.1)
    }
}

/// The `attitude.aem` record grid, s.
pub const ATTITUDE_AEM_STEP_S: f64 = 10.0;
/// At most this many grid records in `attitude.aem` (plus the law's
/// breakpoints): 10 s records over a span of up to about 11.6 days.
pub const ATTITUDE_AEM_MAX_RECORDS: usize = 100_000;

/// The flown truth attitude as a CCSDS AEM (KVN, version 1.0, EME2000 to
/// `SC_BODY_1`, UTC, SLERP; docs/aem.md) for `mission --out`'s
/// `attitude.aem`: the mission's [`attitude_law`] on its trajectory under
/// the almanac Sun, sampled every [`ATTITUDE_AEM_STEP_S`] over the whole
/// mission when that takes at most [`ATTITUDE_AEM_MAX_RECORDS`] records,
/// else over the covariance `window` (clipped to the mission, and to that
/// many records from its start), with every breakpoint of the law inside
/// (slew and segment edges) added as a record of its own so that the
/// interpolant does not cut corners there. `CREATION_DATE` is the mission
/// start, so the same scenario gives the same bytes.
pub fn flown_attitude_aem(sc: &Scenario, window: Interval) -> Result<String, MissionError> {
    let m = sc.mission.as_ref().ok_or(MissionError::NoMission)?;
    let step = ATTITUDE_AEM_STEP_S;
    let max_span_s = step * (ATTITUDE_AEM_MAX_RECORDS - 1) as f64;
    let (t0, t1, what) = if m.duration_s <= max_span_s {
        (0.0, m.duration_s, "the whole mission")
    } else {
        let a = window.start_s.max(0.0);
        let b = window.end_s.min(m.duration_s).min(a + max_span_s);
        (a, b, "the mission's covariance window")
    };
    let n = ((t1 - t0) / step).floor() as usize;
    let law = attitude_law(sc)?;
    let mut times: Vec<f64> = (0..=n).map(|k| t0 + k as f64 * step).collect();
    if times.last().is_some_and(|&t| t < t1) {
        times.push(t1);
    }
    times.extend(
        law.breakpoints_s()
            .iter()
            .copied()
            .filter(|&b| b > t0 && b < t1),
    );
    times.sort_by(f64::total_cmp);
    // Records closer than a microsecond would read back as one instant.
    times.dedup_by(|b, a| *b - *a < 1e-6);
    let traj = mission_trajectory(m);
    let ephem = AlmanacSunMoon { epoch: m.start };
    let flown = Flown::new(&traj, &ephem, law.as_ref(), t0, t1).map_err(|e| match e {
        FlownError::Frame(f) => MissionError::Frame(f),
        FlownError::Trajectory { error, .. } => MissionError::Orbit(error),
        other => MissionError::Covariance(covariance::CovarianceError::Setup(other.to_string())),
    })?;
    let printable: String = sc
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_graphic() || c == ' ' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let object = if printable.trim().is_empty() {
        "SPACECRAFT".to_string()
    } else {
        printable.trim().to_string()
    };
    let mut opts = crate::io::aem::AemWriteOptions::new(&object, "UNKNOWN", "ADKIT", m.start);
    opts.comments = vec![
        format!("The attitude adkit's mission study flies, over {what}."),
        if m.schedule.is_some() {
            "The [[mission.attitude_schedule]] with its slews.".to_string()
        } else {
            format!(
                "An LVLH hold of attitude case {}.",
                sc.attitude_cases[m.attitude].name
            )
            .chars()
            .map(|c| {
                if c.is_ascii_graphic() || c == ' ' {
                    c
                } else {
                    '_'
                }
            })
            .collect()
        },
    ];
    let write = |o: &crate::io::aem::AemWriteOptions| {
        crate::io::aem::write_aem(&flown, traj.frame(), m.start, &times, o)
    };
    // A UTC tag inside a leap second would not read back as its instant:
    // such a span is written in TAI.
    write(&opts)
        .or_else(|_| {
            opts.time_system = crate::io::aem::AemTimeSystem::Tai;
            write(&opts)
        })
        .map_err(|e| MissionError::Covariance(covariance::CovarianceError::Setup(e.to_string())))
}

/// The body rate of a window run: with an attitude schedule, the rate
/// along the flown attitude over `window` (a [`covariance::RateHistory`]
/// on the gyro's sample grid, [`covariance::RateHistory::from_profile`]);
/// without one, `None` (the setup keeps the constant rate of its attitude
/// case, as before schedules).
pub fn window_body_rate(
    sc: &Scenario,
    window: Interval,
) -> Result<Option<covariance::BodyRate>, MissionError> {
    let m = sc.mission.as_ref().ok_or(MissionError::NoMission)?;
    if m.schedule.is_none() {
        return Ok(None);
    }
    let step_s = sc.covariance.gyro.sample_period_s;
    let duration_s = window.end_s - window.start_s;
    let history = with_window_profile(sc, window, |p| {
        covariance::RateHistory::from_profile(p, step_s, duration_s)
    })??;
    Ok(Some(covariance::BodyRate::Piecewise(history)))
}

/// Loads the attitude profile of an `aem` schedule segment from its
/// resolved path, on the mission time axis, for the segment's span
/// `[start_s, end_s)` (the profile must cover it); the error is a sentence
/// about the file.
pub type ProfileLoader<'a> = dyn Fn(&std::path::Path, f64, f64) -> Result<Arc<dyn AttitudeProfile + Send + Sync>, String>
    + 'a;

/// The attitude law the mission flies: the `[[mission.attitude_schedule]]`
/// when given (built along the mission's trajectory and the almanac Sun,
/// which places the slews and checks that they fit and that every target
/// rises), else the LVLH hold of the mission's attitude case. `aem`
/// segments are read with [`load_aem_profile`].
///
/// ```
/// use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
/// let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &[]).unwrap().scenario;
/// let law = adkit::study::mission::attitude_law(&sc).unwrap();
/// let case = &sc.attitude_cases[sc.mission.as_ref().unwrap().attitude];
/// assert_eq!(law.fixed_in_lvlh(), Some(case.offsets.dcm_lvlh_from_body()));
/// ```
pub fn attitude_law(sc: &Scenario) -> Result<Box<dyn AttitudeLaw>, MissionError> {
    let m = sc.mission.as_ref().ok_or(MissionError::NoMission)?;
    let files = AemFiles::new(m.start);
    attitude_law_with(sc, &|p, t0, t1| files.load(p, t0, t1))
}

/// The mission's attitude schedule as built for [`attitude_law`] (with its
/// `aem` segments read), or `None` when the mission has no schedule.
pub fn attitude_schedule(sc: &Scenario) -> Result<Option<AttitudeSchedule>, MissionError> {
    let m = sc.mission.as_ref().ok_or(MissionError::NoMission)?;
    let files = AemFiles::new(m.start);
    attitude_schedule_with(sc, &|p, t0, t1| files.load(p, t0, t1))
}

/// Most AEM attitude records a schedule may hold over all its distinct
/// files (each at most [`crate::io::aem::MAX_AEM_RECORDS`]): 8 million
/// records, about 500 MB.
pub const MAX_SCHEDULE_AEM_RECORDS: usize = 8_000_000;

/// The `aem` segments' files, each read once per path and shared by every
/// segment that names it, with the records of all files counted against
/// a limit ([`MAX_SCHEDULE_AEM_RECORDS`]). [`AemFiles::load`] is the
/// loader [`attitude_law`] and [`attitude_schedule`] use.
pub struct AemFiles {
    epoch: hifitime::Epoch,
    max_records: usize,
    files: std::cell::RefCell<ReadFiles>,
}

/// The files read so far (path and profile) and their records in all.
type ReadFiles = (Vec<(std::path::PathBuf, Arc<SampledAttitude>)>, usize);

impl AemFiles {
    /// No file read yet; the mission starts at `epoch`.
    pub fn new(epoch: hifitime::Epoch) -> Self {
        Self::with_record_limit(epoch, MAX_SCHEDULE_AEM_RECORDS)
    }

    /// [`AemFiles::new`] with another limit on the records of all files.
    pub fn with_record_limit(epoch: hifitime::Epoch, max_records: usize) -> Self {
        Self {
            epoch,
            max_records,
            files: Default::default(),
        }
    }

    /// How many distinct files have been read.
    pub fn files_read(&self) -> usize {
        self.files.borrow().0.len()
    }

    /// The profile of the file at `path` (read on its first use), checked
    /// to cover `[t0_s, t1_s]`.
    pub fn load(
        &self,
        path: &std::path::Path,
        t0_s: f64,
        t1_s: f64,
    ) -> Result<Arc<dyn AttitudeProfile + Send + Sync>, String> {
        let known = self
            .files
            .borrow()
            .0
            .iter()
            .find(|(p, _)| p == path)
            .map(|(_, s)| s.clone());
        let profile = match known {
            Some(s) => s,
            None => {
                let s = Arc::new(read_aem_profile(path, self.epoch)?);
                let records: usize = s.segments().iter().map(|g| g.times_s().len()).sum();
                let mut files = self.files.borrow_mut();
                files.1 += records;
                if files.1 > self.max_records {
                    return Err(format!(
                        "{}: the schedule's AEM files hold {} attitude records or more together, more than the {} allowed over all aem segments (resample the files, or name one file from several segments: it is read once)",
                        crate::message::show_path(path),
                        files.1,
                        self.max_records
                    ));
                }
                files.0.push((path.to_path_buf(), s.clone()));
                s
            }
        };
        check_profile_covers(path, &profile, t0_s, t1_s)?;
        Ok(profile as Arc<dyn AttitudeProfile + Send + Sync>)
    }
}

/// Reads the CCSDS AEM at `path` ([`crate::io::aem::read_aem`]) as a
/// [`SampledAttitude`] on the time axis of seconds since `epoch` (the
/// mission start), its quaternions turned into the mean equator and
/// equinox of date, the mission's frame (docs/aem.md, Frames), and checks
/// that its useable span covers `[t0_s, t1_s]`. The error names the file
/// and, for a fault in it, the line.
pub fn load_aem_profile(
    path: &std::path::Path,
    epoch: hifitime::Epoch,
    t0_s: f64,
    t1_s: f64,
) -> Result<SampledAttitude, String> {
    let profile = read_aem_profile(path, epoch)?;
    check_profile_covers(path, &profile, t0_s, t1_s)?;
    Ok(profile)
}

/// The AEM at `path` as a profile on the mission's time axis (the first
/// half of [`load_aem_profile`]).
fn read_aem_profile(
    path: &std::path::Path,
    epoch: hifitime::Epoch,
) -> Result<SampledAttitude, String> {
    let in_file = |e: &dyn std::fmt::Display| format!("{}: {e}", crate::message::show_path(path));
    let aem = crate::io::aem::read_aem(path).map_err(|e| match e {
        // Already names the file.
        crate::io::aem::AemError::Read { .. } => e.to_string(),
        other => in_file(&other),
    })?;
    aem.to_sampled(epoch).map_err(|e| in_file(&e))
}

/// The second half of [`load_aem_profile`]: the profile covers the
/// segment's span.
fn check_profile_covers(
    path: &std::path::Path,
    profile: &SampledAttitude,
    t0_s: f64,
    t1_s: f64,
) -> Result<(), String> {
    profile.check_covers(t0_s, t1_s).map_err(|e| {
        format!(
            "{}: {e} (the segment flies it from {t0_s} s to {t1_s} s after the mission start)",
            crate::message::show_path(path)
        )
    })
}

/// [`attitude_law`] with `load` reading the profiles of `aem` segments.
pub fn attitude_law_with(
    sc: &Scenario,
    load: &ProfileLoader<'_>,
) -> Result<Box<dyn AttitudeLaw>, MissionError> {
    let m = sc.mission.as_ref().ok_or(MissionError::NoMission)?;
    Ok(match attitude_schedule_with(sc, load)? {
        Some(schedule) => Box::new(schedule),
        None => Box::new(LvlhFixed {
            dcm_lvlh_from_body: sc.attitude_cases[m.attitude].offsets.dcm_lvlh_from_body(),
        }),
    })
}

/// [`attitude_schedule`] with `load` reading the profiles of `aem` segments.
pub fn attitude_schedule_with(
    sc: &Scenario,
    load: &ProfileLoader<'_>,
) -> Result<Option<AttitudeSchedule>, MissionError> {
    let m = sc.mission.as_ref().ok_or(MissionError::NoMission)?;
    let default = sc.attitude_cases[m.attitude].offsets.dcm_lvlh_from_body();
    let Some(spec) = &m.schedule else {
        return Ok(None);
    };
    let input = |key_path: String, value: String, allowed: String| {
        MissionError::Input(
            ScenarioError::Invalid {
                origin: spec.origin.clone(),
                key_path,
                value,
                allowed,
            }
            .to_string(),
        )
    };
    let mut segments = Vec::with_capacity(spec.segments.len());
    for (i, g) in spec.segments.iter().enumerate() {
        let mode = match &g.mode {
            ScheduleMode::Lvlh(off) => PointingMode::Lvlh {
                dcm_lvlh_from_body: off.dcm_lvlh_from_body(),
            },
            ScheduleMode::Inertial(q) => PointingMode::Inertial {
                dcm_eci_from_body: q.to_rotation_matrix(),
            },
            ScheduleMode::Target {
                site,
                axis_body,
                yaw,
            } => PointingMode::Target {
                site: *site,
                axis_body: *axis_body,
                yaw: *yaw,
            },
            ScheduleMode::Sun {
                axis_body,
                secondary_body,
                secondary,
            } => PointingMode::Sun {
                axis_body: *axis_body,
                secondary_body: *secondary_body,
                secondary: *secondary,
            },
            ScheduleMode::NadirYawSteering => PointingMode::NadirYawSteering,
            ScheduleMode::Aem { file, path } => {
                PointingMode::Profile(load(path, g.start_s, g.end_s).map_err(|e| {
                    input(
                        format!("mission.attitude_schedule[{i}].file"),
                        crate::scenario::show_text(file),
                        e,
                    )
                })?)
            }
        };
        segments.push(Segment {
            name: g.name.clone(),
            start_s: g.start_s,
            end_s: g.end_s,
            mode,
        });
    }
    let index = |name: &str| spec.segments.iter().position(|g| g.name == name);
    let traj = mission_trajectory(m);
    let ephem = AlmanacSunMoon { epoch: m.start };
    let schedule = AttitudeSchedule::new(segments, default, spec.slew, m.start, &traj, &ephem)
        .map_err(|e| match e {
            ScheduleError::Orbit(o) => MissionError::Orbit(o),
            ScheduleError::SlewDoesNotFit {
                ref from,
                ref to,
                needed_s,
                gap_s,
                angle_deg,
            } => {
                let j = index(to).unwrap_or(0);
                input(
                    format!("mission.attitude_schedule[{j}]"),
                    format!("\"{to}\""),
                    format!(
                        "the slew from `{from}` to `{to}` does not fit: it turns {angle_deg:.3}° and takes {needed_s:.3} s at the [mission.slew] limits, but the gap between the segments is {gap_s:.3} s: start `{to}` later, end `{from}` earlier or raise the slew limits"
                    ),
                )
            }
            ScheduleError::TargetBelowHorizon {
                ref segment,
                max_elevation_deg,
            } => {
                let j = index(segment).unwrap_or(0);
                input(
                    format!("mission.attitude_schedule[{j}]"),
                    format!("\"{segment}\""),
                    format!(
                        "the target is below the horizon for the whole segment (highest elevation {max_elevation_deg:.2}°): place the segment during a pass over the site"
                    ),
                )
            }
            other => input(
                "mission.attitude_schedule".into(),
                "(the segments)".into(),
                other.to_string(),
            ),
        })?;
    Ok(Some(schedule))
}

/// Runs the mission study of a scenario: the timeline, its statistics, the
/// worst outage by its effect ([`worst_by_effect`]), and the covariance of
/// case 0's filter from `covariance.orbits` before that outage to one orbit
/// after, with every tracker's real outages.
///
/// ```
/// use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
/// let sets: Vec<String> = ["mission.duration_days=1", "covariance.orbits=2"].map(String::from).into();
/// let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets).unwrap().scenario;
/// let st = adkit::study::mission::analyse(&sc).unwrap();
/// assert_eq!(st.tracker_stats.len(), 2);
/// // The covariance window lies inside the day.
/// assert!(st.covariance_window.start_s >= 0.0 && st.covariance_window.end_s <= 86_400.0);
/// let att_arcsec = st.covariance_real.result.peak_true_prior_sigma()[0].to_degrees() * 3600.0;
/// assert!(att_arcsec > 0.1 && att_arcsec < 100.0, "{att_arcsec}");
/// ```
pub fn analyse(sc: &Scenario) -> Result<MissionStudy, MissionError> {
    analyse_timeline(sc, timeline(sc, None)?)
}

/// [`analyse`] of a given timeline of the scenario's mission (time 0 =
/// mission start).
pub fn analyse_timeline(sc: &Scenario, tl: Timeline) -> Result<MissionStudy, MissionError> {
    let period = sc.orbit.period_s();
    let d = tl.duration_s;
    let tracker_stats = engine::tracker_stats(&tl, period);
    let moon_all = engine::all_blind_moon(&tl);
    let worst_tracker_moon = engine::worst_tracker_moon(&tl);
    let tracker_moon_recurrence = engine::tracker_moon_recurrence(&tl, worst_tracker_moon.as_ref());
    let outage_selection = worst_by_effect(sc, &tl)?;
    let (centre, window) = match outage_selection.worst {
        Some(w) => {
            let c = &outage_selection.candidates[w];
            (c.pattern.interval, c.window)
        }
        // No outage reaches the filter: the window of the worst
        // single-tracker Moon outage, as before.
        None => engine::covariance_window(
            &tl,
            period,
            sc.covariance.duration_s,
            worst_tracker_moon.as_ref(),
        ),
    };
    let mut setup = window_setup(sc, &tl, centre, window);
    if let Some(rate) = window_body_rate(sc, window)? {
        setup.body_rate = rate;
        // Along a rate history the budget is stepped in the split form
        // beside the filter (the same numbers to rounding; a constant-rate
        // mission keeps its truth passes, and its outputs their last bit).
        setup.split_budget = true;
    }
    let outages = crate::interval::union(
        setup
            .channels
            .iter()
            .flat_map(|c| c.outages.iter().copied())
            .collect(),
    );
    // (Kept at the Monte Carlo's late start, so `adkit mission --runs`
    // needs no second covariance run.)
    let result =
        covariance::run_with_snapshot(&setup, super::montecarlo::mission_start_s(sc, &setup))?;
    let dated = dated_outputs(sc, &tl, outage_selection.worst.map(|_| centre))?;
    Ok(MissionStudy {
        all_blind_recurrence: engine::recurrence(&tl.all_blind),
        all_blind: OutageStats::of(&tl.all_blind, d, period),
        all_blind_moon: OutageStats::of(&moon_all, d, period),
        tracker_stats,
        worst_tracker_moon,
        tracker_moon_recurrence,
        covariance_window: window,
        covariance_real: CaseResult {
            name: "real-outages".into(),
            result,
            outages,
        },
        period_s: period,
        timeline: tl,
        window_setup: setup,
        outage_selection,
        dated,
    })
}

/// The covariance setup of case 0 through `window` with the timeline's
/// real outages in it (window-relative), its peaks taken from the start of
/// `centre` to the end of the run.
pub fn window_setup(
    sc: &Scenario,
    tl: &Timeline,
    centre: Interval,
    window: Interval,
) -> covariance::CovarianceSetup {
    let mut setup = super::covariance::setup(sc, 0);
    setup.duration_s = window.end_s - window.start_s;
    setup.peak_window_s = window.end_s - centre.start_s;
    setup.channels = super::covariance::channels(sc, engine::window_outages(tl, window));
    // The heads' harmonic phases refer to the mission start; the window's
    // time starts at `window.start_s`.
    for ch in &mut setup.channels {
        ch.errors = ch.errors.shifted(window.start_s);
    }
    setup
}

/// The worst outage by its effect: the outages that reach the filter (its
/// channels' outages over the whole timeline) as patterns
/// ([`effect::patterns`]: heads lost, duration, argument of latitude at
/// the start), grouped within [`effect::PATTERN_TOLERANCES`], at most
/// `mission.outage_candidates_max` candidates ([`effect::candidates`]),
/// each run through its own window ([`window_setup`], without the error
/// budget) in parallel, and the worst overall and per axis
/// ([`effect::select`]). A window runs from `covariance.orbits` before the
/// outage, even when that is before the mission start (where no outage is
/// assumed), to one orbit after it (within the mission).
pub fn worst_by_effect(
    sc: &Scenario,
    tl: &Timeline,
) -> Result<effect::OutageSelection, MissionError> {
    let m = sc.mission.as_ref().ok_or(MissionError::NoMission)?;
    let blind: Vec<&[Interval]> = tl.trackers.iter().map(|t| &t.blind[..]).collect();
    let channels =
        super::covariance::channels(sc, tl.trackers.iter().map(|t| t.blind.clone()).collect());
    let effective = crate::interval::union(
        channels
            .iter()
            .flat_map(|c| c.outages.iter().copied())
            .collect(),
    );
    let patterns = with_parts(sc, |traj, _| {
        effect::patterns(&blind, &effective, |t| {
            traj.state_eci(t)
                .map_or(f64::NAN, |(r, v)| series::argument_of_latitude_rad(&r, &v))
        })
    })?;
    let groups = effect::group(&patterns, &effect::PATTERN_TOLERANCES);
    let chosen = effect::candidates(&patterns, &groups, m.outage_candidates_max);
    let period = sc.orbit.period_s();
    let effects = chosen
        .par_iter()
        .map(|&(p, g)| {
            let pattern = patterns[p].clone();
            // The full lead even before the mission start (no outage is
            // known there), so that an early outage is not judged with the
            // filter's start-up transient.
            let window = Interval::new(
                pattern.interval.start_s - sc.covariance.duration_s,
                (pattern.interval.end_s + period).min(tl.duration_s),
            );
            let mut setup = window_setup(sc, tl, pattern.interval, window);
            setup.compute_budget = false;
            // Only the peaks are read: runs of identical windows before the
            // outage are applied at once.
            setup.store_peak_window_only = true;
            if let Some(rate) = window_body_rate(sc, window)? {
                setup.body_rate = rate;
            }
            let r = covariance::run(&setup)?;
            Ok(effect::CandidateEffect {
                pattern,
                group: g,
                window,
                peak_true_sigma: r.peak_true_prior_sigma(),
            })
        })
        .collect::<Result<Vec<_>, MissionError>>()?;
    Ok(effect::select(patterns.len(), groups.len(), effects))
}

/// The dated outputs of a timeline of the scenario's mission: the series
/// over the span, the zoom around `worst` (or, when none is given,
/// [`engine::longest_outage`]), the times fewer than
/// `requirements.trackers_available_min` heads are available, and each
/// head's smallest Moon margin.
pub fn dated_outputs(
    sc: &Scenario,
    tl: &Timeline,
    worst: Option<Interval>,
) -> Result<DatedOutputs, MissionError> {
    let blind: Vec<&[Interval]> = tl.trackers.iter().map(|t| &t.blind[..]).collect();
    let k = sc.requirements.trackers_available_min;
    let fewer = series::fewer_than_available(&blind, k);
    let worst = worst.or_else(|| engine::longest_outage(tl, &fewer));
    let atm = sc.keepout.atmosphere_height_km;
    let step = series::series_step_s(tl.duration_s);
    let (whole, zoom, moon_minimum) = with_parts(sc, |traj, scene| {
        let whole = series::sample(
            scene,
            traj,
            &sc.trackers,
            &blind,
            series::sample_times(0.0, tl.duration_s, step),
            atm,
        )?;
        let zoom = match worst {
            Some(w) => {
                let half = w.duration_s().max(ZOOM_MIN_SIDE_S);
                let (a, b) = (
                    (w.start_s - half).max(0.0),
                    (w.end_s + half).min(tl.duration_s),
                );
                let dt = (b - a) / (series::ZOOM_SAMPLES - 1) as f64;
                let times = (0..series::ZOOM_SAMPLES)
                    .map(|i| a + i as f64 * dt)
                    .collect();
                series::sample(scene, traj, &sc.trackers, &blind, times, atm)?
            }
            None => series::DatedSeries::default(),
        };
        let moon_minimum = sc
            .trackers
            .iter()
            .zip(&whole.heads)
            .map(|(tr, hs)| {
                tr.moon_keepout_rad.and_then(|_| {
                    series::refined_minimum(&whole.t_s, &hs.moon_margin_rad, step, |t| {
                        scene
                            .snapshot(t)
                            .ok()
                            .and_then(|s| {
                                crate::keepout::Angles::at(tr, &s, atm).margin(tr, Body::Moon)
                            })
                            .unwrap_or(f64::NAN)
                    })
                })
            })
            .collect();
        Ok::<_, OrbitError>((whole, zoom, moon_minimum))
    })??;
    Ok(DatedOutputs {
        series: whole,
        series_step_s: step,
        worst_outage: worst,
        zoom,
        heads_required: k,
        fewer_than_required: fewer,
        moon_minimum,
        schedule: match sc.mission {
            Some(_) => attitude_schedule(sc)?
                .map(|s| s.timeline())
                .unwrap_or_default(),
            None => Vec::new(),
        },
    })
}

/// The zoom figures show at least this much either side of the outage, s.
const ZOOM_MIN_SIDE_S: f64 = 600.0;
