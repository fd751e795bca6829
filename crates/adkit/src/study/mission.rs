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

use crate::covariance;
use crate::covariance::CaseResult;
use crate::ephem::almanac::AlmanacSunMoon;
use crate::keepout::timeline::{timeline as dated_timeline, DatedScene, OutageStats, Timeline};
use crate::mission::{self as engine, MissionError, MissionStudy};
use crate::orbit::{OrbitError, Trajectory};
use crate::scenario::{MissionOrbit, Scenario};

/// A trajectory whose time axis is shifted: `t = 0` is `offset_s` into the inner one.
struct Shifted<'a>(&'a dyn Trajectory, f64);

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
    let m = sc.mission.as_ref().ok_or(MissionError::NoMission)?;
    let inner: &dyn Trajectory = match &m.orbit {
        MissionOrbit::Circular(el) => el,
        MissionOrbit::Tle(t) => t.as_ref(),
    };
    let traj = Shifted(inner, m.orbit_offset_s);
    let ephem = AlmanacSunMoon { epoch: m.start };
    let scene = DatedScene::new(
        &traj,
        sc.attitude_cases[m.attitude].offsets.dcm_lvlh_from_body(),
        &ephem,
    )?;
    Ok(f(&scene))
}

/// Runs the mission study of a scenario: the timeline, its statistics, and
/// the covariance of case 0's filter from `covariance.orbits` before the
/// worst all-blind outage to one orbit after, with every tracker's real
/// outages.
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
    let tl = timeline(sc, None)?;
    let period = sc.orbit.period_s();
    let d = tl.duration_s;
    let tracker_stats = engine::tracker_stats(&tl, period);
    let moon_all = engine::all_blind_moon(&tl);
    let worst_tracker_moon = engine::worst_tracker_moon(&tl);
    let tracker_moon_recurrence = engine::tracker_moon_recurrence(&tl, worst_tracker_moon.as_ref());
    let (centre, window) = engine::covariance_window(
        &tl,
        period,
        sc.covariance.duration_s,
        worst_tracker_moon.as_ref(),
    );
    let mut setup = super::covariance::setup(sc, 0);
    setup.duration_s = window.end_s - window.start_s;
    // Peaks are taken from the start of the worst outage to the end of the run.
    setup.peak_window_s = window.end_s - centre.start_s;
    setup.channels = super::covariance::channels(sc, engine::window_outages(&tl, window));
    let outages = crate::interval::union(
        setup
            .channels
            .iter()
            .flat_map(|c| c.outages.iter().copied())
            .collect(),
    );
    let result = covariance::run(&setup)?;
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
    })
}
