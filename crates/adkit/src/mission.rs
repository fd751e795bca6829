//! Dated mission studies: keep-out timelines from real Sun, Moon and orbit,
//! and the covariance analysis through the worst real outage beside the
//! paper's assumed gaps.

use crate::covariance::{self, CaseResult, CovarianceError};
use crate::ephem::almanac::AlmanacSunMoon;
use crate::interval::{self, Interval};
use crate::keepout::timeline::{timeline, DatedScene, OutageStats, Timeline};
use crate::keepout::Body;
use crate::orbit::{OrbitError, Trajectory};
use crate::scenario::{MissionOrbit, Scenario};

/// Errors of a mission study.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MissionError {
    /// The scenario has no `[mission]`.
    #[error("the scenario has no [mission] section: add one with start and duration_days (see `adkit scenario show`)")]
    NoMission,
    /// Orbit propagation failed.
    #[error(transparent)]
    Orbit(#[from] OrbitError),
    /// The covariance analysis failed.
    #[error(transparent)]
    Covariance(#[from] CovarianceError),
}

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

/// The keep-out timeline of the scenario's mission (time 0 = mission start).
pub fn mission_timeline(sc: &Scenario, duration_s: Option<f64>) -> Result<Timeline, MissionError> {
    let m = sc.mission.as_ref().ok_or(MissionError::NoMission)?;
    with_mission_scene(sc, |scene| {
        timeline(
            scene,
            &sc.trackers,
            duration_s.unwrap_or(m.duration_s),
            m.step_s,
            sc.keepout.atmosphere_height_km,
            1e-3,
        )
    })?
    .map_err(MissionError::from)
}

/// Calls `f` with the scenario mission's dated scene: its orbit (time 0 at
/// the mission start), attitude and the almanac Sun and Moon.
pub fn with_mission_scene<R>(
    sc: &Scenario,
    f: impl FnOnce(&DatedScene) -> R,
) -> Result<R, MissionError> {
    let m = sc.mission.as_ref().ok_or(MissionError::NoMission)?;
    let inner: &dyn Trajectory = match &m.orbit {
        MissionOrbit::Circular(el) => el,
        MissionOrbit::Tle(t) => t.as_ref(),
    };
    let traj = Shifted(inner, m.orbit_offset_s);
    let ephem = AlmanacSunMoon { epoch: m.start };
    let scene = DatedScene {
        trajectory: &traj,
        dcm_lvlh_from_body: sc.attitude_cases[m.attitude].offsets.dcm_lvlh_from_body(),
        ephem: &ephem,
    };
    Ok(f(&scene))
}

/// How a worst outage recurs.
#[derive(Debug, Clone, PartialEq)]
pub struct Recurrence {
    /// Episodes: runs of outages with less than a day between them.
    pub episodes: usize,
    /// Mean spacing between episode starts, days.
    pub mean_episode_spacing_days: Option<f64>,
    /// Outages within 10% of the worst.
    pub near_worst: usize,
    /// Most outages in one episode.
    pub max_per_episode: usize,
}

fn recurrence(iv: &[Interval]) -> Recurrence {
    let mut episodes: Vec<Vec<Interval>> = Vec::new();
    for i in iv {
        match episodes.last_mut() {
            Some(e)
                if i.start_s - e.last().map_or(0.0, |l| l.end_s) < crate::constants::S_PER_DAY =>
            {
                e.push(*i)
            }
            _ => episodes.push(vec![*i]),
        }
    }
    let worst = iv.iter().map(Interval::duration_s).fold(0.0, f64::max);
    let starts: Vec<f64> = episodes.iter().map(|e| e[0].start_s).collect();
    Recurrence {
        episodes: episodes.len(),
        mean_episode_spacing_days: (starts.len() > 1).then(|| {
            (starts[starts.len() - 1] - starts[0])
                / (starts.len() - 1) as f64
                / crate::constants::S_PER_DAY
        }),
        near_worst: iv
            .iter()
            .filter(|i| i.duration_s() >= 0.9 * worst && worst > 0.0)
            .count(),
        max_per_episode: episodes.iter().map(Vec::len).max().unwrap_or(0),
    }
}

/// A mission study: the timeline, its statistics and the covariance through
/// the worst real outage.
#[derive(Debug, Clone)]
pub struct MissionStudy {
    /// The timeline.
    pub timeline: Timeline,
    /// Orbit period used for per-orbit counts, s.
    pub period_s: f64,
    /// Per tracker: (name, all bodies, Moon only).
    pub tracker_stats: Vec<(String, OutageStats, OutageStats)>,
    /// All trackers blind at once, any body.
    pub all_blind: OutageStats,
    /// All trackers blinded by the Moon at once.
    pub all_blind_moon: OutageStats,
    /// The worst single-tracker Moon outage: (tracker, interval).
    pub worst_tracker_moon: Option<(String, Interval)>,
    /// How the worst all-blind outage recurs.
    pub all_blind_recurrence: Recurrence,
    /// How the worst single-tracker Moon outage recurs (that tracker).
    pub tracker_moon_recurrence: Recurrence,
    /// The window the covariance ran over, s from mission start.
    pub covariance_window: Interval,
    /// Covariance through the worst all-blind outage with the real outages.
    pub covariance_real: CaseResult,
    /// The setup of that run (window-relative outages), for a Monte Carlo
    /// through the same window.
    pub window_setup: crate::covariance::CovarianceSetup,
}

/// Runs the mission study of a scenario.
pub fn mission_study(sc: &Scenario) -> Result<MissionStudy, MissionError> {
    let tl = mission_timeline(sc, None)?;
    let period = sc.orbit.period_s();
    let d = tl.duration_s;
    let tracker_stats = tl
        .trackers
        .iter()
        .map(|t| {
            let moon = t
                .by_body
                .iter()
                .find(|(b, _)| *b == Body::Moon)
                .map(|(_, v)| v.clone())
                .unwrap_or_default();
            (
                t.tracker.clone(),
                OutageStats::of(&t.blind, d, period),
                OutageStats::of(&moon, d, period),
            )
        })
        .collect::<Vec<_>>();
    let moon_all = tl
        .all_blind_by_body
        .iter()
        .find(|(b, _)| *b == Body::Moon)
        .map(|(_, v)| v.clone())
        .unwrap_or_default();
    let worst_tracker_moon = tl
        .trackers
        .iter()
        .flat_map(|t| {
            t.by_body
                .iter()
                .filter(|(b, _)| *b == Body::Moon)
                .flat_map(move |(_, v)| v.iter().map(move |i| (t.tracker.clone(), *i)))
        })
        .max_by(|a, b| a.1.duration_s().total_cmp(&b.1.duration_s()));
    let tracker_moon_recurrence = worst_tracker_moon
        .as_ref()
        .and_then(|(name, _)| tl.trackers.iter().find(|t| &t.tracker == name))
        .and_then(|t| t.by_body.iter().find(|(b, _)| *b == Body::Moon))
        .map(|(_, v)| recurrence(v))
        .unwrap_or(Recurrence {
            episodes: 0,
            mean_episode_spacing_days: None,
            near_worst: 0,
            max_per_episode: 0,
        });

    // Covariance through the worst all-blind outage (or, if there is none,
    // the worst single-tracker Moon outage): from covariance.orbits before
    // it to one orbit after, with every tracker's real outages.
    let all_stats = OutageStats::of(&tl.all_blind, d, period);
    let centre = if all_stats.count > 0 {
        Interval::new(
            all_stats.longest_start_s,
            all_stats.longest_start_s + all_stats.longest_s,
        )
    } else {
        worst_tracker_moon
            .as_ref()
            .map_or(Interval::new(d / 2.0, d / 2.0), |w| w.1)
    };
    let lead = sc.covariance.duration_s;
    let w0 = (centre.start_s - lead).max(0.0);
    let w1 = (centre.end_s + period).min(d);
    let window = Interval::new(w0, w1);
    let mut setup = sc.covariance_setup(0);
    setup.duration_s = w1 - w0;
    // Peaks are taken from the start of the worst outage to the end of the run.
    setup.peak_window_s = w1 - centre.start_s;
    let per_tracker: Vec<Vec<Interval>> = tl
        .trackers
        .iter()
        .map(|t| {
            t.blind
                .iter()
                .filter(|i| i.end_s > w0 && i.start_s < w1)
                .map(|i| Interval::new(i.start_s.max(w0) - w0, i.end_s.min(w1) - w0))
                .collect()
        })
        .collect();
    match sc.covariance.measurement {
        crate::scenario::MeasurementMode::Fused => {
            setup.channels[0].outages = interval::intersect_all(&per_tracker);
        }
        crate::scenario::MeasurementMode::PerTracker => {
            for (c, o) in setup.channels.iter_mut().zip(per_tracker) {
                c.outages = o;
            }
        }
    }
    let outages = interval::union(
        setup
            .channels
            .iter()
            .flat_map(|c| c.outages.iter().copied())
            .collect(),
    );
    let result = covariance::run(&setup)?;
    let window_setup = setup.clone();
    Ok(MissionStudy {
        all_blind_recurrence: recurrence(&tl.all_blind),
        all_blind: all_stats,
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
        window_setup,
    })
}
