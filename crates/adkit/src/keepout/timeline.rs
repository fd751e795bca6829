//! Keep-out timelines over a dated mission: every interval in which each
//! tracker is blinded by the Sun, the Moon (from the spacecraft, with its
//! angular radius) or the Earth limb; the intervals in which all trackers
//! are blind at once; availability, longest outage and outages per orbit.
//!
//! Intervals come from the bounded-step event finder
//! ([`super::events::negative_intervals`]): steps that cannot cross a
//! keep-out boundary, at most `step_s` long, and refinement of the signed
//! margin on the exact geometry to a tolerance (1 ms). The Sun and the Moon
//! count only when not hidden by the Earth, and the limb keep-out follows
//! the sunlit or dark side ([`super::visibility`]), the same rules as the
//! keep-out scan.

use nalgebra::{Rotation3, Unit};

use super::availability::{k_of_n, AvailabilityRule, KOfN};
use super::events::StepLimits;
use super::visibility::{self, Rates};
use super::{Body, TrackerGeometry};
use crate::attitude::dcm_eci_from_lvlh;
use crate::constants::MU_EARTH_KM3_PER_S2;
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
        Ok(self.snapshot_at(t_s, r, v, true))
    }

    fn snapshot_at(
        &self,
        t_s: f64,
        r: nalgebra::Vector3<f64>,
        v: nalgebra::Vector3<f64>,
        with_moon: bool,
    ) -> Snapshot {
        if !with_moon {
            return Snapshot {
                r_eci_km: r,
                dcm_eci_from_body: dcm_eci_from_lvlh(&r, &v) * self.dcm_lvlh_from_body,
                sun_eci: self.ephem.sun_eci(t_s),
                moon: None,
            };
        }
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
        Snapshot {
            r_eci_km: r,
            dcm_eci_from_body: dcm_eci_from_lvlh(&r, &v) * self.dcm_lvlh_from_body,
            sun_eci: self.ephem.sun_eci(t_s),
            moon,
        }
    }

    /// The geometry at `t_s` (without the Moon unless `with_moon`) and
    /// bounds on its rates over the next `horizon_s` ([`Rates::lvlh_hold`]).
    pub fn state(
        &self,
        t_s: f64,
        atmosphere_km: f64,
        horizon_s: f64,
        with_moon: bool,
    ) -> Result<(Snapshot, Rates), OrbitError> {
        let (r, v) = self.trajectory.state_eci(t_s)?;
        let snap = self.snapshot_at(t_s, r, v, with_moon);
        let rates = Rates::lvlh_hold(
            &r,
            &v,
            atmosphere_km,
            snap.moon.map(|m| m.angular_radius_rad),
            horizon_s,
        );
        Ok((snap, rates))
    }

    /// The osculating period at `t_s`, s (from the vis-viva energy).
    pub fn period_s(&self, t_s: f64) -> Result<f64, OrbitError> {
        let (r, v) = self.trajectory.state_eci(t_s)?;
        let inv_a = 2.0 / r.norm() - v.norm_squared() / MU_EARTH_KM3_PER_S2;
        Ok(if inv_a > 0.0 {
            2.0 * std::f64::consts::PI * (inv_a.powi(-3) / MU_EARTH_KM3_PER_S2).sqrt()
        } else {
            f64::INFINITY
        })
    }
}

/// One tracker's blindness over the mission.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerTimeline {
    /// Tracker name.
    pub tracker: String,
    /// Per body, the violation intervals (the limb: both sides).
    pub by_body: Vec<(Body, Vec<Interval>)>,
    /// With a distinct dark-limb keep-out, the limb violations at a dark
    /// limb (a subset of the limb's); else empty.
    pub limb_dark: Vec<Interval>,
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
    /// The event finder's longest step, s.
    pub step_s: f64,
    /// Per tracker.
    pub trackers: Vec<TrackerTimeline>,
    /// All trackers blind at once, any body.
    pub all_blind: Vec<Interval>,
    /// All trackers blind at once by the same body, per body.
    pub all_blind_by_body: Vec<(Body, Vec<Interval>)>,
    /// The k-of-n availability (every head, unless set by
    /// [`Timeline::with_availability`]).
    pub availability: KOfN,
}

impl Timeline {
    /// The timeline with its availability under `rule` for heads with
    /// boresights `boresights_body`.
    pub fn with_availability(
        mut self,
        boresights_body: &[nalgebra::Unit<nalgebra::Vector3<f64>>],
        rule: AvailabilityRule,
    ) -> Self {
        let blind: Vec<Vec<Interval>> = self.trackers.iter().map(|t| t.blind.clone()).collect();
        self.availability = k_of_n(
            &blind,
            boresights_body,
            rule,
            Interval::new(0.0, self.duration_s),
        );
        self
    }
}

/// Finds every tracker's keep-out violations in a dated scene over
/// `[0, duration_s]`, with steps of at most `step_s` (and at most 1/10 of
/// the orbit), edges to `tolerance_s`.
pub fn timeline(
    scene: &DatedScene,
    trackers: &[TrackerGeometry],
    duration_s: f64,
    step_s: f64,
    atmosphere_km: f64,
    tolerance_s: f64,
) -> Result<Timeline, OrbitError> {
    let horizon = Rates::horizon_s(scene.period_s(0.0)?);
    let limits = StepLimits::new(step_s.min(horizon), tolerance_s);
    let span = Interval::new(0.0, duration_s);
    let found = visibility::violations(trackers, span, atmosphere_km, &limits, &|t, moon| {
        scene.state(t, atmosphere_km, horizon, moon)
    })?;
    let bodies = [Body::Sun, Body::EarthLimb, Body::Moon];
    let mut out = Vec::new();
    for (tr, v) in trackers.iter().zip(found) {
        let by_body: Vec<(Body, Vec<Interval>)> = bodies.iter().map(|b| (*b, v.of(*b))).collect();
        out.push(TrackerTimeline {
            tracker: tr.name.clone(),
            by_body,
            blind: v.blind(),
            limb_dark: v.limb_dark,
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
    let boresights: Vec<_> = trackers.iter().map(|t| t.boresight_body).collect();
    Ok(Timeline {
        duration_s,
        step_s,
        trackers: out,
        all_blind,
        all_blind_by_body,
        availability: k_of_n(&[], &[], AvailabilityRule::all(0), span),
    }
    .with_availability(&boresights, AvailabilityRule::all(trackers.len())))
}
