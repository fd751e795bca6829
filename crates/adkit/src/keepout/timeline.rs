//! Keep-out timelines over a dated mission: every interval in which each
//! tracker is blinded by the Sun, the Moon (from the spacecraft, with its
//! angular radius) or the Earth limb; the intervals in which all trackers
//! are blind at once; availability, longest outage and outages per orbit.
//!
//! Intervals come from event finding: sampling at the scan step, then
//! bisection of the signed margin on the exact geometry to a tolerance
//! (1 ms), so they agree with dense sampling far below 0.1 s. The finder
//! is [`super::events`], the same one the keep-out scan uses.

use nalgebra::{Rotation3, Unit};

use super::events::NegativeIntervals;
use super::{Angles, Body, TrackerGeometry};
use crate::attitude::dcm_eci_from_lvlh;
use crate::ephem::{BodyDirection, SunMoonSource, MOON_RADIUS_KM};
use crate::interval::{self, Interval};
use crate::keepout::Snapshot;
use crate::orbit::{OrbitError, Trajectory};

/// A dated scene: a trajectory, LVLH hold with constant offsets, and a
/// Sun/Moon source in the same frame (built by [`DatedScene::new`], which
/// checks it). The Moon direction is taken from the spacecraft when the
/// source gives the Moon's position.
pub struct DatedScene<'a> {
    /// The orbit.
    trajectory: &'a dyn Trajectory,
    /// Constant body offsets from LVLH.
    dcm_lvlh_from_body: Rotation3<f64>,
    /// Sun and Moon, with `t_s` on the trajectory's time axis.
    ephem: &'a dyn SunMoonSource,
}

impl<'a> DatedScene<'a> {
    /// A dated scene, refusing a trajectory and an ephemeris in frames that
    /// do not combine ([`crate::frame::check_scene_frames`]).
    pub fn new(
        trajectory: &'a dyn Trajectory,
        dcm_lvlh_from_body: Rotation3<f64>,
        ephem: &'a dyn SunMoonSource,
    ) -> Result<Self, crate::frame::FrameMismatch> {
        crate::frame::check_scene_frames(trajectory.frame(), ephem.frame())?;
        Ok(Self {
            trajectory,
            dcm_lvlh_from_body,
            ephem,
        })
    }

    /// The geometry at `t_s`.
    pub fn snapshot(&self, t_s: f64) -> Result<Snapshot, OrbitError> {
        let (r, v) = self.trajectory.state_eci(t_s)?;
        let moon = match self.ephem.moon_position_eci_km(t_s) {
            Some(m) => {
                let rel = m - r;
                let d = rel.norm();
                Some(BodyDirection {
                    dir_eci: Unit::new_unchecked(rel / d),
                    angular_radius_rad: (MOON_RADIUS_KM / d).asin(),
                })
            }
            None => self.ephem.moon(t_s),
        };
        Ok(Snapshot {
            r_eci_km: r,
            dcm_eci_from_body: dcm_eci_from_lvlh(&r, &v) * self.dcm_lvlh_from_body,
            sun_eci: self.ephem.sun_eci(t_s),
            moon,
        })
    }
}

/// One tracker's blindness over the mission.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerTimeline {
    /// Tracker name.
    pub tracker: String,
    /// Per body, the violation intervals.
    pub by_body: Vec<(Body, Vec<Interval>)>,
    /// Union over bodies: when the tracker is blind.
    pub blind: Vec<Interval>,
}

/// Summary statistics of a set of outage intervals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutageStats {
    /// Fraction of the span without outage.
    pub availability: f64,
    /// Longest outage, s (0 if none).
    pub longest_s: f64,
    /// When the longest outage starts, s.
    pub longest_start_s: f64,
    /// Number of outages.
    pub count: usize,
    /// Outages per orbit.
    pub per_orbit: f64,
}

impl OutageStats {
    /// Statistics of `iv` over a span of `duration_s` with orbit period `period_s`.
    pub fn of(iv: &[Interval], duration_s: f64, period_s: f64) -> Self {
        let total: f64 = iv.iter().map(Interval::duration_s).sum();
        let longest = iv
            .iter()
            .max_by(|a, b| a.duration_s().total_cmp(&b.duration_s()));
        OutageStats {
            availability: if duration_s > 0.0 {
                1.0 - total / duration_s
            } else {
                1.0
            },
            longest_s: longest.map_or(0.0, Interval::duration_s),
            longest_start_s: longest.map_or(0.0, |i| i.start_s),
            count: iv.len(),
            per_orbit: if duration_s > 0.0 {
                iv.len() as f64 * period_s / duration_s
            } else {
                0.0
            },
        }
    }
}

/// The timeline of every tracker, and when all are blind at once.
#[derive(Debug, Clone, PartialEq)]
pub struct Timeline {
    /// Span, s from the trajectory's reference.
    pub duration_s: f64,
    /// Sampling step, s.
    pub step_s: f64,
    /// Per tracker.
    pub trackers: Vec<TrackerTimeline>,
    /// All trackers blind at once, any body.
    pub all_blind: Vec<Interval>,
    /// All trackers blind at once by the same body, per body.
    pub all_blind_by_body: Vec<(Body, Vec<Interval>)>,
}

/// Scans a dated scene over `[0, duration_s]` at `step_s` for every tracker.
pub fn timeline(
    scene: &DatedScene,
    trackers: &[TrackerGeometry],
    duration_s: f64,
    step_s: f64,
    atmosphere_km: f64,
    tolerance_s: f64,
) -> Result<Timeline, OrbitError> {
    let n = (duration_s / step_s).ceil() as usize + 1;
    let bodies = [Body::Sun, Body::EarthLimb, Body::Moon];
    // Per tracker, per body: the event finder.
    let mut finders: Vec<[NegativeIntervals; 3]> = (0..trackers.len())
        .map(|_| std::array::from_fn(|_| NegativeIntervals::new(tolerance_s)))
        .collect();
    let margin_at = |tr: &TrackerGeometry, body: Body, t: f64| -> f64 {
        scene
            .snapshot(t)
            .ok()
            .and_then(|s| Angles::at(tr, &s, atmosphere_km).margin(tr, body))
            .unwrap_or(f64::NAN)
    };
    for k in 0..n {
        let t = (k as f64 * step_s).min(duration_s);
        let snap = scene.snapshot(t)?;
        for (ti, tr) in trackers.iter().enumerate() {
            let a = Angles::at(tr, &snap, atmosphere_km);
            for (bi, body) in bodies.iter().enumerate() {
                let Some(m) = a.margin(tr, *body) else {
                    continue;
                };
                finders[ti][bi].push(t, m, &|x| margin_at(tr, *body, x));
            }
        }
    }
    let mut out = Vec::new();
    for (tr, finders) in trackers.iter().zip(finders) {
        let by_body: Vec<(Body, Vec<Interval>)> = bodies
            .iter()
            .zip(finders)
            .map(|(body, f)| (*body, f.finish(duration_s)))
            .collect();
        let blind = interval::union(
            by_body
                .iter()
                .flat_map(|(_, v)| v.iter().copied())
                .collect(),
        );
        out.push(TrackerTimeline {
            tracker: tr.name.clone(),
            by_body,
            blind,
        });
    }
    let all_blind = interval::intersect_all(&out.iter().map(|t| &t.blind[..]).collect::<Vec<_>>());
    let all_blind_by_body = bodies
        .iter()
        .enumerate()
        .map(|(bi, b)| {
            let sets: Vec<&[Interval]> = out.iter().map(|t| &t.by_body[bi].1[..]).collect();
            (*b, interval::intersect_all(&sets))
        })
        .collect();
    Ok(Timeline {
        duration_s,
        step_s,
        trackers: out,
        all_blind,
        all_blind_by_body,
    })
}
