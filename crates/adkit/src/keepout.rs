//! Star-tracker keep-out geometry (conventions points 10-11, 13-14).
//!
//! For each tracker the engine computes, over time, the angle from the
//! boresight to the Sun (the paper's eq. 4, with unit vectors), to the Earth
//! limb (with an optional atmosphere) and to the Moon; each angle's minimum,
//! refined by golden-section search (and the Sun's and Moon's while not
//! hidden by the Earth); its signed margin against the tracker's keep-out;
//! the violation intervals, from the bounded-step event finder with Earth
//! shadow and the sunlit or dark limb ([`visibility`]); the availability
//! fraction; and, per scene, the k-of-n availability of the set
//! ([`availability`]).
//!
//! The scenario study (every tracker, attitude case and season) is
//! [`crate::study::keepout::analyse`]:
//!
//! ```
//! use adkit::scenario::Scenario;
//! let study = adkit::study::keepout::analyse(&Scenario::paper_default());
//! let c = study.case("ST2", "roll+30", "winter").unwrap();
//! // With unit boresights the paper's placement violates its 30° sun keep-out here.
//! assert!(c.min_sun.angle_rad.to_degrees() < 30.0);
//! ```

pub mod availability;
pub mod eclipse;
pub mod events;
pub mod placement;
pub mod timeline;
pub mod visibility;

use nalgebra::{Rotation3, Unit, UnitQuaternion, Vector3};
use rayon::prelude::*;

use crate::attitude::{dcm_eci_from_lvlh, EulerOffsets, LvlhHold};
use crate::constants::EARTH_RADIUS_KM;
use crate::ephem::{BodyDirection, SeasonalSun, SunMoonSource};
use crate::interval;
/// Re-exported: keep-out records ([`Violation`], timelines) hold intervals.
pub use crate::interval::Interval;
use crate::orbit::CircularOrbit;
pub use events::sign_intervals;
use visibility::{LimbSide, Rates};

/// A star tracker's mounting and keep-out angles.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerGeometry {
    /// Unique name.
    pub name: String,
    /// Mounting: tracker +z is the boresight.
    pub q_body_from_tracker: UnitQuaternion<f64>,
    /// Unit boresight in body axes (tracker +z).
    pub boresight_body: Unit<Vector3<f64>>,
    /// Sun exclusion half-angle, rad.
    pub sun_keepout_rad: f64,
    /// Minimum angle from the Earth limb, rad (from the sunlit limb when
    /// [`dark_limb_keepout_rad`](Self::dark_limb_keepout_rad) differs).
    pub earth_limb_keepout_rad: f64,
    /// Minimum angle from the Earth limb when the limb point nearest the
    /// boresight is in darkness, rad (equal to the sunlit one unless set by
    /// [`with_dark_limb_keepout`](Self::with_dark_limb_keepout)).
    pub dark_limb_keepout_rad: f64,
    /// Moon exclusion half-angle measured from the Moon's limb, rad.
    pub moon_keepout_rad: Option<f64>,
}

impl TrackerGeometry {
    /// A tracker from its mounting and keep-outs (the dark limb's keep-out
    /// the same as the sunlit one's).
    pub fn new(
        name: String,
        q_body_from_tracker: UnitQuaternion<f64>,
        sun_keepout_rad: f64,
        earth_limb_keepout_rad: f64,
        moon_keepout_rad: Option<f64>,
    ) -> Self {
        let boresight_body = Unit::new_normalize(q_body_from_tracker * Vector3::z());
        Self {
            name,
            q_body_from_tracker,
            boresight_body,
            sun_keepout_rad,
            earth_limb_keepout_rad,
            dark_limb_keepout_rad: earth_limb_keepout_rad,
            moon_keepout_rad,
        }
    }

    /// The same tracker with a keep-out from the dark limb, rad.
    pub fn with_dark_limb_keepout(mut self, dark_limb_keepout_rad: f64) -> Self {
        self.dark_limb_keepout_rad = dark_limb_keepout_rad;
        self
    }

    /// True when the dark limb's keep-out differs from the sunlit one's.
    pub fn has_dark_limb_keepout(&self) -> bool {
        self.dark_limb_keepout_rad != self.earth_limb_keepout_rad
    }

    /// The smallest rotation taking tracker +z to `boresight_body` (a 180°
    /// turn about body x when the boresight is −z).
    pub fn mounting_from_boresight(boresight_body: &Unit<Vector3<f64>>) -> UnitQuaternion<f64> {
        UnitQuaternion::rotation_between_axis(&Vector3::z_axis(), boresight_body).unwrap_or_else(
            || UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        )
    }
}

/// A keep-out body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Body {
    /// The Sun.
    Sun,
    /// The Earth's limb (with atmosphere).
    EarthLimb,
    /// The Moon.
    Moon,
}

impl Body {
    /// Lower-case name used in files: `sun`, `earth_limb`, `moon`.
    pub fn as_str(self) -> &'static str {
        match self {
            Body::Sun => "sun",
            Body::EarthLimb => "earth_limb",
            Body::Moon => "moon",
        }
    }
}

/// Everything the geometry needs at one instant.
#[derive(Debug, Clone, Copy)]
pub struct Snapshot {
    /// Spacecraft position, ECI, km.
    pub r_eci_km: Vector3<f64>,
    /// Attitude.
    pub dcm_eci_from_body: Rotation3<f64>,
    /// Unit vector to the Sun, ECI.
    pub sun_eci: Unit<Vector3<f64>>,
    /// The Moon, when modelled.
    pub moon: Option<BodyDirection>,
}

/// A source of snapshots over time: orbit, attitude and ephemeris together.
pub trait Scene: Sync {
    /// The geometry at `t_s`.
    fn snapshot(&self, t_s: f64) -> Snapshot;
    /// The geometry at `t_s` with bounds on its rates over the next
    /// `horizon_s` ([`visibility::Rates`]).
    fn state(&self, t_s: f64, atmosphere_km: f64, horizon_s: f64) -> (Snapshot, Rates);
    /// The orbit period, s (sets the longest step of the event finder).
    fn period_s(&self) -> f64;
}

/// LVLH hold on a circular orbit under a Sun/Moon source in the same frame
/// (built by [`LvlhScene::seasonal`] or the checked [`LvlhScene::new`]).
pub struct LvlhScene<'a> {
    attitude: LvlhHold,
    ephem: &'a dyn SunMoonSource,
}

impl<'a> LvlhScene<'a> {
    /// LVLH hold on the paper's circular orbit under the paper's seasonal
    /// Sun: both in the seasonal frame, so this cannot fail.
    pub fn seasonal(attitude: LvlhHold, sun: &'a SeasonalSun) -> Self {
        Self {
            attitude,
            ephem: sun,
        }
    }

    /// LVLH hold on the paper's circular orbit under `ephem`, which must be
    /// in the orbit's frame (the seasonal one).
    pub fn new(
        attitude: LvlhHold,
        ephem: &'a dyn SunMoonSource,
    ) -> Result<Self, crate::frame::FrameMismatch> {
        use crate::orbit::Trajectory;
        crate::frame::check_scene_frames(attitude.orbit.frame(), ephem.frame())?;
        Ok(Self { attitude, ephem })
    }
}

impl Scene for LvlhScene<'_> {
    fn snapshot(&self, t_s: f64) -> Snapshot {
        let (r, v) = self.attitude.orbit.state_eci(t_s);
        Snapshot {
            r_eci_km: r,
            dcm_eci_from_body: dcm_eci_from_lvlh(&r, &v) * self.attitude.dcm_lvlh_from_body(),
            sun_eci: self.ephem.sun_eci(t_s),
            moon: self.ephem.moon(t_s),
        }
    }

    fn state(&self, t_s: f64, atmosphere_km: f64, horizon_s: f64) -> (Snapshot, Rates) {
        let (r, v) = self.attitude.orbit.state_eci(t_s);
        let snap = Snapshot {
            r_eci_km: r,
            dcm_eci_from_body: dcm_eci_from_lvlh(&r, &v) * self.attitude.dcm_lvlh_from_body(),
            sun_eci: self.ephem.sun_eci(t_s),
            moon: self.ephem.moon(t_s),
        };
        let rates = Rates::lvlh_hold(
            &r,
            &v,
            atmosphere_km,
            snap.moon.map(|m| m.angular_radius_rad),
            horizon_s,
        );
        (snap, rates)
    }

    fn period_s(&self) -> f64 {
        self.attitude.orbit.period_s()
    }
}

/// The angles from one boresight to each body at one instant, rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Angles {
    /// Boresight to Sun centre.
    pub sun_rad: f64,
    /// Boresight to the nearest point of the Earth limb (negative: on the disk).
    pub earth_limb_rad: f64,
    /// Boresight to Moon centre, when modelled.
    pub moon_rad: Option<f64>,
    /// The Moon's angular radius, when modelled.
    pub moon_radius_rad: Option<f64>,
}

pub(crate) fn angle_between(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    // atan2 form: accurate near 0 and π, unlike acos of the dot product.
    a.cross(b).norm().atan2(a.dot(b))
}

/// The Earth's angular radius seen from `r_km`, inflated by `atmosphere_km`.
pub fn earth_angular_radius_rad(r_km: f64, atmosphere_km: f64) -> f64 {
    ((EARTH_RADIUS_KM + atmosphere_km) / r_km).min(1.0).asin()
}

impl Angles {
    /// Angles for `tracker` at `snap`.
    pub fn at(tracker: &TrackerGeometry, snap: &Snapshot, atmosphere_km: f64) -> Angles {
        let b = snap.dcm_eci_from_body * tracker.boresight_body.into_inner();
        let r = snap.r_eci_km.norm();
        let nadir = -snap.r_eci_km / r;
        Angles {
            sun_rad: angle_between(&b, &snap.sun_eci),
            earth_limb_rad: angle_between(&b, &nadir) - earth_angular_radius_rad(r, atmosphere_km),
            moon_rad: snap.moon.map(|m| angle_between(&b, &m.dir_eci)),
            moon_radius_rad: snap.moon.map(|m| m.angular_radius_rad),
        }
    }

    /// The angle to `body` (centre for the Sun and Moon, limb for the Earth).
    pub fn angle(&self, body: Body) -> Option<f64> {
        match body {
            Body::Sun => Some(self.sun_rad),
            Body::EarthLimb => Some(self.earth_limb_rad),
            Body::Moon => self.moon_rad,
        }
    }

    /// Signed margin against `tracker`'s keep-out for `body`, rad; `None`
    /// when the body or the rule is not modelled. The Moon margin is taken
    /// from the Moon's limb.
    pub fn margin(&self, tracker: &TrackerGeometry, body: Body) -> Option<f64> {
        match body {
            Body::Sun => Some(self.sun_rad - tracker.sun_keepout_rad),
            Body::EarthLimb => Some(self.earth_limb_rad - tracker.earth_limb_keepout_rad),
            Body::Moon => Some(self.moon_rad? - self.moon_radius_rad? - tracker.moon_keepout_rad?),
        }
    }
}

/// Settings for one scan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanSettings {
    /// Scan length from t = 0, s.
    pub duration_s: f64,
    /// Sampling step, s.
    pub step_s: f64,
    /// Atmosphere height for the Earth limb, km.
    pub atmosphere_height_km: f64,
    /// Refinement tolerance of minima times and interval edges, s.
    pub tolerance_s: f64,
}

/// A refined minimum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremum {
    /// The smallest angle, rad.
    pub angle_rad: f64,
    /// When it occurs, s.
    pub t_s: f64,
    /// Geocentric latitude of the sub-satellite point then, rad.
    pub latitude_rad: f64,
}

/// A keep-out violation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Violation {
    /// The body whose keep-out is violated.
    pub body: Body,
    /// The interval, s.
    pub interval: Interval,
    /// For the Earth limb of a tracker with a distinct dark-limb keep-out:
    /// which limb (and so which keep-out) it is; else `None`.
    pub limb_side: Option<LimbSide>,
}

/// One tracker's scan under one scene.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerScan {
    /// Tracker name.
    pub tracker: String,
    /// Sampled angle to the Sun, rad, at [`SceneScan::times_s`].
    pub sun_rad: Vec<f64>,
    /// Sampled angle to the Earth limb, rad.
    pub earth_limb_rad: Vec<f64>,
    /// Sampled angle to the Moon centre, rad (empty when not modelled).
    pub moon_rad: Vec<f64>,
    /// Minimum Sun angle.
    pub min_sun: Extremum,
    /// Minimum Earth-limb angle.
    pub min_earth_limb: Extremum,
    /// Minimum Moon angle, when modelled.
    pub min_moon: Option<Extremum>,
    /// `min_sun − sun keep-out`, rad (geometric: with the Sun hidden too).
    pub sun_margin_rad: f64,
    /// The minimum Sun angle while the Sun is not hidden by the Earth
    /// (`None`: hidden throughout).
    pub min_sun_visible: Option<Extremum>,
    /// `min_sun_visible − sun keep-out`, rad: the margin the keep-out is
    /// judged by.
    pub sun_visible_margin_rad: Option<f64>,
    /// The smallest Earth-limb margin, rad: `min_earth_limb − limb keep-out`
    /// (with a distinct dark-limb keep-out, the keep-out of the limb's side
    /// at each time).
    pub earth_limb_margin_rad: f64,
    /// With a distinct dark-limb keep-out, the side of the limb at the
    /// smallest limb margin; else `None`.
    pub earth_limb_worst_side: Option<LimbSide>,
    /// Moon margin from its limb, when modelled and ruled (geometric).
    pub moon_margin_rad: Option<f64>,
    /// Moon margin while the Moon is not hidden by the Earth (`None`: not
    /// modelled, not ruled or hidden throughout).
    pub moon_visible_margin_rad: Option<f64>,
    /// Violations (the Sun and the Moon only when not hidden by the Earth),
    /// sorted by start time.
    pub violations: Vec<Violation>,
    /// Fraction of the scan with no keep-out violated.
    pub availability: f64,
}

/// All trackers' scans under one scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneScan {
    /// Sample times, s.
    pub times_s: Vec<f64>,
    /// Per tracker, in input order.
    pub trackers: Vec<TrackerScan>,
}

/// Golden-section search for the minimum of `f` on `[a, b]` to `tol`:
/// (t, f(t)).
pub(crate) use crate::numeric::golden_section_min as golden_min;

fn latitude(snap: &Snapshot) -> f64 {
    (snap.r_eci_km.z / snap.r_eci_km.norm()).asin()
}

/// Scans `scene` for all `trackers`: sampled angles and their refined
/// minima, and violations from the bounded-step event finder with Earth
/// shadow and the sunlit or dark limb ([`visibility::violations`]).
pub fn scan(scene: &dyn Scene, trackers: &[TrackerGeometry], s: &ScanSettings) -> SceneScan {
    let n = (s.duration_s / s.step_s).ceil() as usize + 1;
    let mut times_s = Vec::with_capacity(n);
    let has_moon = scene.snapshot(0.0).moon.is_some();
    let moon_cap = if has_moon { n } else { 0 };
    let mut raw: Vec<Samples> = trackers
        .iter()
        .map(|tr| Samples {
            sun: Vec::with_capacity(n),
            limb: Vec::with_capacity(n),
            moon: Vec::with_capacity(moon_cap),
            moon_margin: Vec::with_capacity(if tr.moon_keepout_rad.is_some() {
                moon_cap
            } else {
                0
            }),
            limb_margin: Vec::with_capacity(if tr.has_dark_limb_keepout() { n } else { 0 }),
        })
        .collect();
    for k in 0..n {
        let t = (k as f64 * s.step_s).min(s.duration_s);
        let snap = scene.snapshot(t);
        times_s.push(t);
        for (tr, out) in trackers.iter().zip(raw.iter_mut()) {
            let a = Angles::at(tr, &snap, s.atmosphere_height_km);
            out.sun.push(a.sun_rad);
            out.limb.push(a.earth_limb_rad);
            if let Some(m) = a.moon_rad {
                out.moon.push(m);
            }
            if let Some(m) = a.margin(tr, Body::Moon) {
                out.moon_margin.push(m);
            }
            if tr.has_dark_limb_keepout() {
                out.limb_margin.push(visibility::limb_margin_rad(
                    tr,
                    &snap,
                    s.atmosphere_height_km,
                ));
            }
        }
    }
    let span = Interval::new(0.0, times_s.last().copied().unwrap_or(0.0));
    let horizon = Rates::horizon_s(scene.period_s());
    let limits = events::StepLimits::new(horizon, s.tolerance_s);
    // The seasonal Moon is cheap: always in the snapshot.
    let eval = |t: f64, _moon: bool| {
        Ok::<_, std::convert::Infallible>(scene.state(t, s.atmosphere_height_km, horizon))
    };
    let Ok(found) = visibility::violations(trackers, span, s.atmosphere_height_km, &limits, &eval);
    let Ok(hidden) = hidden_intervals(span, s.atmosphere_height_km, &limits, &eval, has_moon);
    let trackers = trackers
        .iter()
        .zip(raw)
        .zip(found)
        .map(|((tr, samples), found)| {
            finish_tracker(scene, tr, s, &times_s, samples, found, &hidden)
        })
        .collect();
    SceneScan { times_s, trackers }
}

/// When the Sun and the Moon are hidden by the Earth over `span`.
fn hidden_intervals<E>(
    span: Interval,
    atmosphere_km: f64,
    limits: &events::StepLimits,
    eval: &impl Fn(f64, bool) -> Result<(Snapshot, Rates), E>,
    has_moon: bool,
) -> Result<[Vec<Interval>; 2], E> {
    let mut v = events::negative_intervals(
        if has_moon { 2 } else { 1 },
        span,
        limits,
        &[],
        |t, out, _| {
            let (snap, r) = eval(t, has_moon)?;
            let rate = r.lvlh_rad_per_s + r.earth_radius_rad_per_s;
            out[0] = Some(events::Bounded {
                value: visibility::sun_visibility_rad(&snap, atmosphere_km),
                rate_bound: rate + r.sun_rad_per_s,
            });
            if let Some(o) = out.get_mut(1) {
                *o = visibility::moon_visibility_rad(&snap, atmosphere_km).map(|value| {
                    events::Bounded {
                        value,
                        rate_bound: rate + r.moon_rad_per_s,
                    }
                });
            }
            Ok(())
        },
        |i, t| {
            let (snap, _) = eval(t, i == 1)?;
            Ok(if i == 0 {
                visibility::sun_visibility_rad(&snap, atmosphere_km)
            } else {
                visibility::moon_visibility_rad(&snap, atmosphere_km).unwrap_or(f64::NAN)
            })
        },
    )?;
    let moon = if has_moon {
        v.pop().unwrap_or_default()
    } else {
        Vec::new()
    };
    let sun = v.pop().unwrap_or_default();
    Ok([sun, moon])
}

struct Samples {
    sun: Vec<f64>,
    limb: Vec<f64>,
    moon: Vec<f64>,
    moon_margin: Vec<f64>,
    /// With a distinct dark-limb keep-out: the limb margin and its side.
    limb_margin: Vec<(f64, LimbSide)>,
}

/// The minimum of `f` over `span` outside `hidden`, from samples `values`
/// at `times`: the smallest visible sample refined by golden-section search
/// within its visible piece, and every visible piece's ends.
fn visible_min(
    f: &impl Fn(f64) -> f64,
    times: &[f64],
    values: &[f64],
    span: Interval,
    hidden: &[Interval],
    tol: f64,
) -> Option<(f64, f64)> {
    let visible = interval::difference(vec![span], hidden.to_vec());
    let mut best: Option<(f64, f64)> = None;
    let mut consider = |t: f64, v: f64| {
        if best.is_none_or(|(_, b)| v < b) {
            best = Some((t, v));
        }
    };
    for piece in &visible {
        let lo = times.partition_point(|&t| t < piece.start_s);
        let hi = times.partition_point(|&t| t < piece.end_s);
        consider(piece.start_s, f(piece.start_s));
        consider(piece.end_s, f(piece.end_s));
        if let Some(k) = (lo..hi).min_by(|&a, &b| values[a].total_cmp(&values[b])) {
            consider(times[k], values[k]);
            let a = times[k.saturating_sub(1)].max(piece.start_s);
            let b = times[(k + 1).min(times.len() - 1)].min(piece.end_s);
            if b > a {
                let (t, v) = golden_min(f, a, b, tol);
                consider(t, v);
            }
        }
    }
    best
}

fn finish_tracker(
    scene: &dyn Scene,
    tr: &TrackerGeometry,
    s: &ScanSettings,
    times: &[f64],
    samples: Samples,
    found: visibility::TrackerViolations,
    hidden: &[Vec<Interval>; 2],
) -> TrackerScan {
    let Samples {
        sun,
        limb,
        moon,
        moon_margin,
        limb_margin,
    } = samples;
    let angle_at = |body: Body, t: f64| -> f64 {
        Angles::at(tr, &scene.snapshot(t), s.atmosphere_height_km)
            .angle(body)
            .unwrap_or(f64::NAN)
    };
    let margin_at = |body: Body, t: f64| -> f64 {
        Angles::at(tr, &scene.snapshot(t), s.atmosphere_height_km)
            .margin(tr, body)
            .unwrap_or(f64::NAN)
    };
    let extremum = |t: f64, v: f64| Extremum {
        angle_rad: v,
        t_s: t,
        latitude_rad: latitude(&scene.snapshot(t)),
    };
    let refine_min = |body: Body, samples: &[f64]| -> Extremum {
        let (k, _) = samples
            .iter()
            .enumerate()
            .fold(
                (0, f64::INFINITY),
                |acc, (i, &v)| if v < acc.1 { (i, v) } else { acc },
            );
        let a = times[k.saturating_sub(1)];
        let b = times[(k + 1).min(times.len() - 1)];
        let (t, v) = golden_min(|t| angle_at(body, t), a, b, s.tolerance_s);
        let (t, v) = if samples[k] < v {
            (times[k], samples[k])
        } else {
            (t, v)
        };
        extremum(t, v)
    };
    let min_sun = refine_min(Body::Sun, &sun);
    let min_earth_limb = refine_min(Body::EarthLimb, &limb);
    let min_moon = (!moon.is_empty()).then(|| refine_min(Body::Moon, &moon));
    let span = Interval::new(times[0], times.last().copied().unwrap_or(0.0));
    let min_sun_visible = visible_min(
        &|t| angle_at(Body::Sun, t),
        times,
        &sun,
        span,
        &hidden[0],
        s.tolerance_s,
    )
    .map(|(t, v)| extremum(t, v));
    let moon_visible_margin_rad = if moon_margin.is_empty() {
        None
    } else {
        visible_min(
            &|t| margin_at(Body::Moon, t),
            times,
            &moon_margin,
            span,
            &hidden[1],
            s.tolerance_s,
        )
        .map(|(_, v)| v)
    };
    // The limb: with a distinct dark keep-out, the smallest of the sampled
    // margins under each time's side and the margin at the refined minimum
    // angle under its side.
    let (earth_limb_margin_rad, earth_limb_worst_side) = if tr.has_dark_limb_keepout() {
        let at_min = visibility::limb_margin_rad(
            tr,
            &scene.snapshot(min_earth_limb.t_s),
            s.atmosphere_height_km,
        );
        let worst = limb_margin
            .iter()
            .copied()
            .chain(std::iter::once(at_min))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap_or(at_min);
        (worst.0, Some(worst.1))
    } else {
        (min_earth_limb.angle_rad - tr.earth_limb_keepout_rad, None)
    };

    let side = |d: LimbSide| tr.has_dark_limb_keepout().then_some(d);
    let mut violations: Vec<Violation> = Vec::new();
    for (body, set, limb_side) in [
        (Body::Sun, &found.sun, None),
        (Body::EarthLimb, &found.limb, side(LimbSide::Sunlit)),
        (Body::EarthLimb, &found.limb_dark, side(LimbSide::Dark)),
        (Body::Moon, &found.moon, None),
    ] {
        violations.extend(set.iter().map(|&interval| Violation {
            body,
            interval,
            limb_side,
        }));
    }
    violations.sort_by(|a, b| a.interval.start_s.total_cmp(&b.interval.start_s));
    let blocked = interval::union(violations.iter().map(|v| v.interval).collect());
    let blocked_s = Interval::total_duration_s(&blocked);
    let duration = times.last().copied().unwrap_or(0.0) - times[0];
    let availability = if duration > 0.0 {
        1.0 - blocked_s / duration
    } else {
        1.0
    };

    TrackerScan {
        tracker: tr.name.clone(),
        sun_margin_rad: min_sun.angle_rad - tr.sun_keepout_rad,
        sun_visible_margin_rad: min_sun_visible.map(|m| m.angle_rad - tr.sun_keepout_rad),
        min_sun_visible,
        earth_limb_margin_rad,
        earth_limb_worst_side,
        moon_margin_rad: moon_margin.iter().copied().reduce(f64::min).map(|sampled| {
            sampled.min(min_moon.map_or(f64::INFINITY, |m| margin_at(Body::Moon, m.t_s)))
        }),
        moon_visible_margin_rad,
        sun_rad: sun,
        earth_limb_rad: limb,
        moon_rad: moon,
        min_sun,
        min_earth_limb,
        min_moon,
        violations,
        availability,
    }
}

/// One (tracker, attitude case, season) result of a scenario study.
#[derive(Debug, Clone, PartialEq)]
pub struct KeepoutCase {
    /// Attitude case name.
    pub attitude: String,
    /// Season name.
    pub season: String,
    /// The tracker's scan.
    pub scan: TrackerScan,
    /// The tracker's keep-out angles.
    pub keepouts: KeepoutAngles,
}

/// A tracker's keep-out half-angles, as its [`TrackerGeometry`] holds them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeepoutAngles {
    /// Sun exclusion half-angle, rad.
    pub sun_rad: f64,
    /// Minimum angle from the Earth limb, rad.
    pub earth_limb_rad: f64,
    /// Minimum angle from the dark Earth limb, rad (equal to
    /// `earth_limb_rad` unless the tracker has a distinct one).
    pub dark_limb_rad: f64,
    /// Moon exclusion half-angle from the Moon's limb, rad (`None`: no Moon rule).
    pub moon_rad: Option<f64>,
}

impl KeepoutAngles {
    /// The keep-outs of `tracker`.
    pub fn of(tracker: &TrackerGeometry) -> Self {
        Self {
            sun_rad: tracker.sun_keepout_rad,
            earth_limb_rad: tracker.earth_limb_keepout_rad,
            dark_limb_rad: tracker.dark_limb_keepout_rad,
            moon_rad: tracker.moon_keepout_rad,
        }
    }
}

impl std::ops::Deref for KeepoutCase {
    type Target = TrackerScan;
    fn deref(&self) -> &TrackerScan {
        &self.scan
    }
}

impl KeepoutCase {
    /// True when the Sun keep-out holds over the whole scan whenever the
    /// Sun is not hidden by the Earth.
    pub fn sun_keepout_ok(&self) -> bool {
        self.scan.sun_visible_margin_rad.is_none_or(|m| m >= 0.0)
    }
    /// True when the Earth-limb keep-out holds over the whole scan.
    pub fn earth_keepout_ok(&self) -> bool {
        self.scan.earth_limb_margin_rad >= 0.0
    }
    /// True when the Moon keep-out holds whenever the Moon is not hidden
    /// (or the Moon is not modelled).
    pub fn moon_keepout_ok(&self) -> bool {
        self.scan.moon_visible_margin_rad.is_none_or(|m| m >= 0.0)
    }
}

/// A whole keep-out study: every (tracker, attitude, season).
#[derive(Debug, Clone, PartialEq)]
pub struct KeepoutStudy {
    /// Sample times shared by every case, s.
    pub times_s: Vec<f64>,
    /// Cases ordered by tracker, then attitude, then season (file order).
    pub cases: Vec<KeepoutCase>,
    /// The k-of-n availability of each (attitude, season) scene, attitude
    /// then season (file order).
    pub scenes: Vec<SceneAvailability>,
}

/// The k-of-n availability of one (attitude, season) scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneAvailability {
    /// Attitude case name.
    pub attitude: String,
    /// Season name.
    pub season: String,
    /// The availability over the scan.
    pub k_of_n: availability::KOfN,
}

impl KeepoutStudy {
    /// The case for these names.
    pub fn case(&self, tracker: &str, attitude: &str, season: &str) -> Option<&KeepoutCase> {
        self.cases
            .iter()
            .find(|c| c.scan.tracker == tracker && c.attitude == attitude && c.season == season)
    }
}

/// The setup of a keep-out study: LVLH holds on one circular orbit, under
/// seasonal Suns, for a set of trackers. Built from a scenario by
/// [`crate::study::keepout::setup`].
#[derive(Debug, Clone, PartialEq)]
pub struct StudySetup {
    /// The orbit.
    pub orbit: CircularOrbit,
    /// Named attitude offsets from LVLH, in report order.
    pub attitudes: Vec<(String, EulerOffsets)>,
    /// Named seasonal Suns (with optional Moon), in report order.
    pub seasons: Vec<(String, SeasonalSun)>,
    /// The trackers.
    pub trackers: Vec<TrackerGeometry>,
    /// Scan settings shared by every scene.
    pub settings: ScanSettings,
    /// The k-of-n availability requirement.
    pub availability: availability::AvailabilityRule,
}

/// Runs a keep-out study, attitude × season scenes in parallel.
pub fn run_study(setup: &StudySetup) -> KeepoutStudy {
    let pairs: Vec<(usize, usize)> = (0..setup.attitudes.len())
        .flat_map(|a| (0..setup.seasons.len()).map(move |s| (a, s)))
        .collect();
    let scans: Vec<SceneScan> = pairs
        .par_iter()
        .map(|&(a, s)| {
            let scene = LvlhScene::seasonal(
                LvlhHold::new(setup.orbit, setup.attitudes[a].1),
                &setup.seasons[s].1,
            );
            scan(&scene, &setup.trackers, &setup.settings)
        })
        .collect();
    let times_s = scans.first().map(|s| s.times_s.clone()).unwrap_or_default();
    let boresights: Vec<_> = setup.trackers.iter().map(|t| t.boresight_body).collect();
    let scenes = pairs
        .iter()
        .zip(&scans)
        .map(|(&(a, s), sc_scan)| {
            let blind: Vec<Vec<Interval>> = sc_scan
                .trackers
                .iter()
                .map(|t| interval::union(t.violations.iter().map(|v| v.interval).collect()))
                .collect();
            let span = Interval::new(0.0, sc_scan.times_s.last().copied().unwrap_or(0.0));
            SceneAvailability {
                attitude: setup.attitudes[a].0.clone(),
                season: setup.seasons[s].0.clone(),
                k_of_n: availability::k_of_n(&blind, &boresights, setup.availability, span),
            }
        })
        .collect();
    let mut cases = Vec::new();
    for (ti, tr) in setup.trackers.iter().enumerate() {
        for (&(a, s), sc_scan) in pairs.iter().zip(&scans) {
            cases.push(KeepoutCase {
                attitude: setup.attitudes[a].0.clone(),
                season: setup.seasons[s].0.clone(),
                scan: sc_scan.trackers[ti].clone(),
                keepouts: KeepoutAngles::of(tr),
            });
        }
    }
    KeepoutStudy {
        times_s,
        cases,
        scenes,
    }
}
