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
//!
//! The attitude is an [`AttitudeLaw`]. A law fixed in LVLH
//! ([`AttitudeLaw::fixed_in_lvlh`]) takes the constant-mounting path, the
//! same arithmetic as a scene built from a DCM. Any other law is sampled at
//! every evaluation, its bound on the body's rate relative to LVLH over
//! each step ([`AttitudeLaw::rate_from_lvlh_bound_rad_per_s`], from the
//! step's start to the end of its horizon or of the piece, whichever is
//! first) is added to [`Rates::body_from_lvlh_rad_per_s`], and the span is
//! cut at the law's [`AttitudeLaw::breakpoints_s`] so that no step crosses
//! one; the pieces' intervals are joined (touching intervals merge).

use nalgebra::{Rotation3, Unit, Vector3};

use super::availability::{k_of_n, AvailabilityRule, KOfN};
use super::events::StepLimits;
use super::visibility::{self, Rates};
use super::{Body, TrackerGeometry};
use crate::attitude::{dcm_eci_from_lvlh, AttitudeLaw};
use crate::constants::MU_EARTH_KM3_PER_S2;
use crate::ephem::{BodyDirection, SunMoonSource, MOON_RADIUS_KM};
use crate::interval::{self, Interval};
use crate::keepout::Snapshot;
use crate::orbit::{OrbitError, Trajectory};

/// A dated scene: a trajectory, an attitude law, and a Sun/Moon source in
/// the same frame (built by [`DatedScene::new`] or [`DatedScene::with_law`],
/// which check it). The Moon direction is taken from the spacecraft when
/// the source gives the Moon's position.
pub struct DatedScene<'a> {
    /// The orbit.
    trajectory: &'a dyn Trajectory,
    /// The attitude.
    attitude: SceneAttitude<'a>,
    /// Sun and Moon, with `t_s` on the trajectory's time axis.
    ephem: &'a dyn SunMoonSource,
}

/// A scene's attitude: a constant mounting in LVLH (the fast path), or a
/// law sampled at every evaluation.
#[derive(Clone, Copy)]
enum SceneAttitude<'a> {
    Fixed(Rotation3<f64>),
    Law(&'a dyn AttitudeLaw),
}

impl<'a> DatedScene<'a> {
    /// A dated scene flying a constant mounting in LVLH, refusing a
    /// trajectory and an ephemeris in frames that do not combine
    /// ([`crate::frame::check_scene_frames`]).
    pub fn new(
        trajectory: &'a dyn Trajectory,
        dcm_lvlh_from_body: Rotation3<f64>,
        ephem: &'a dyn SunMoonSource,
    ) -> Result<Self, crate::frame::FrameMismatch> {
        crate::frame::check_scene_frames(trajectory.frame(), ephem.frame())?;
        Ok(Self {
            trajectory,
            attitude: SceneAttitude::Fixed(dcm_lvlh_from_body),
            ephem,
        })
    }

    /// A dated scene flying `law` (with the constant-mounting path when the
    /// law is fixed in LVLH), with the checks of [`DatedScene::new`].
    pub fn with_law(
        trajectory: &'a dyn Trajectory,
        law: &'a dyn AttitudeLaw,
        ephem: &'a dyn SunMoonSource,
    ) -> Result<Self, crate::frame::FrameMismatch> {
        crate::frame::check_scene_frames(trajectory.frame(), ephem.frame())?;
        Ok(Self {
            trajectory,
            attitude: match law.fixed_in_lvlh() {
                Some(dcm) => SceneAttitude::Fixed(dcm),
                None => SceneAttitude::Law(law),
            },
            ephem,
        })
    }

    /// The times at which the attitude's rate may jump (none when fixed in
    /// LVLH).
    pub fn breakpoints_s(&self) -> &[f64] {
        match self.attitude {
            SceneAttitude::Fixed(_) => &[],
            SceneAttitude::Law(l) => l.breakpoints_s(),
        }
    }

    /// The body's attitude at `t_s` for the state `r`, `v` and the Sun.
    fn dcm_eci_from_body(
        &self,
        t_s: f64,
        r: &Vector3<f64>,
        v: &Vector3<f64>,
        sun_eci: &Unit<Vector3<f64>>,
    ) -> Rotation3<f64> {
        match self.attitude {
            SceneAttitude::Fixed(d) => dcm_eci_from_lvlh(r, v) * d,
            SceneAttitude::Law(l) => l.sample(t_s, r, v, sun_eci).dcm_eci_from_body,
        }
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
        let sun_eci = self.ephem.sun_eci(t_s);
        let dcm_eci_from_body = self.dcm_eci_from_body(t_s, &r, &v, &sun_eci);
        if !with_moon {
            return Snapshot {
                r_eci_km: r,
                dcm_eci_from_body,
                sun_eci,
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
            dcm_eci_from_body,
            sun_eci,
            moon,
        }
    }

    /// The geometry at `t_s` (without the Moon unless `with_moon`) and
    /// bounds on its rates over the next `horizon_s` ([`Rates::lvlh_hold`],
    /// with the law's rate relative to LVLH over that horizon).
    pub fn state(
        &self,
        t_s: f64,
        atmosphere_km: f64,
        horizon_s: f64,
        with_moon: bool,
    ) -> Result<(Snapshot, Rates), OrbitError> {
        self.state_until(t_s, atmosphere_km, horizon_s, with_moon, f64::INFINITY)
    }

    /// [`DatedScene::state`] for a step that cannot pass `until_s` (the end
    /// of a piece between breakpoints): the law's rate is bounded over
    /// `[t_s, min(t_s + horizon_s, until_s)]`.
    fn state_until(
        &self,
        t_s: f64,
        atmosphere_km: f64,
        horizon_s: f64,
        with_moon: bool,
        until_s: f64,
    ) -> Result<(Snapshot, Rates), OrbitError> {
        let (r, v) = self.trajectory.state_eci(t_s)?;
        let snap = self.snapshot_at(t_s, r, v, with_moon);
        let mut rates = Rates::lvlh_hold(
            &r,
            &v,
            atmosphere_km,
            snap.moon.map(|m| m.angular_radius_rad),
            horizon_s,
        );
        if let SceneAttitude::Law(l) = self.attitude {
            let t1 = (t_s + horizon_s).min(until_s).max(t_s);
            rates.body_from_lvlh_rad_per_s += l.rate_from_lvlh_bound_rad_per_s(t_s, t1);
        }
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
        let total = Interval::total_duration_s(iv);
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
    // The span cut at the law's breakpoints (none for a fixed mounting:
    // one piece, the whole span).
    let mut cuts = vec![0.0];
    cuts.extend(
        scene
            .breakpoints_s()
            .iter()
            .copied()
            .filter(|&b| b > 0.0 && b < duration_s),
    );
    cuts.push(duration_s);
    let mut found: Vec<visibility::TrackerViolations> = Vec::new();
    for w in cuts.windows(2) {
        let piece = Interval::new(w[0], w[1]);
        if w[1] <= w[0] && cuts.len() > 2 {
            continue;
        }
        let v = visibility::violations(trackers, piece, atmosphere_km, &limits, &|t, moon| {
            scene.state_until(t, atmosphere_km, horizon, moon, w[1])
        })?;
        if found.is_empty() {
            found = v;
        } else {
            for (acc, add) in found.iter_mut().zip(v) {
                acc.sun = interval::union([&acc.sun[..], &add.sun].concat());
                acc.limb = interval::union([&acc.limb[..], &add.limb].concat());
                acc.limb_dark = interval::union([&acc.limb_dark[..], &add.limb_dark].concat());
                acc.moon = interval::union([&acc.moon[..], &add.moon].concat());
            }
        }
    }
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
