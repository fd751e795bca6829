//! The placement studies of a scenario. [`place`]: all heads together, for
//! the worst k-of-n margin over the scenario's attitude cases and seasons,
//! with each head's own keep-outs, the Moon band, the separation and the
//! obstruction cones ([`crate::keepout::placement::objective`]), by the
//! optimiser or by today's grid turned into sets. [`search`]: the single
//! boresight grid search, ranked by the worst margin with the keep-out
//! angles of the first tracker.
//!
//! ```
//! use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
//! let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &[]).unwrap().scenario;
//! // A coarse 45° grid keeps the example fast.
//! let best = adkit::study::placement::search(&sc, 45.0, 3);
//! assert_eq!(best.len(), 3);
//! assert!(best[0].score() >= best[1].score());
//! ```

use crate::keepout::placement::objective::{
    Cone, MoonBand, SetDetails, SetObjective, SetProblem, SkyMap,
};
use crate::keepout::placement::optimise::{self, OptimiseSettings, SetSearch};
use crate::keepout::placement::{self, PlacementCandidate};
use crate::keepout::TrackerGeometry;
use crate::scenario::Scenario;

/// Evaluates one boresight with the keep-out angles of `template` over the
/// scenario's attitude cases and seasons (one orbit at `step_s`).
///
/// ```
/// use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
/// let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &[]).unwrap().scenario;
/// // The first tracker's own boresight, sampled every 20 s.
/// let t = &sc.trackers[0];
/// let c = adkit::study::placement::evaluate(&sc, t, t.boresight_body, 20.0);
/// assert_eq!(c.boresight_body, t.boresight_body);
/// // Its worst margins over every attitude case and season.
/// assert!(c.worst_sun_margin_rad.abs() < std::f64::consts::PI);
/// assert!(c.score() <= c.worst_sun_margin_rad);
/// ```
pub fn evaluate(
    sc: &Scenario,
    template: &TrackerGeometry,
    boresight_body: nalgebra::Unit<nalgebra::Vector3<f64>>,
    step_s: f64,
) -> PlacementCandidate {
    placement::evaluate(&super::keepout::setup(sc), template, boresight_body, step_s)
}

/// Scans a grid of boresights (azimuth and elevation every `grid_deg`) and
/// returns the `top` best, best first, with the keep-out angles of the
/// scenario's first tracker.
///
/// ```
/// use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
/// let sets: Vec<String> = ["keepout.step_s=20"].map(String::from).into();
/// let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets).unwrap().scenario;
/// let best = adkit::study::placement::search(&sc, 60.0, 2);
/// assert_eq!(best.len(), 2);
/// assert!(best[0].score() >= best[1].score());
/// ```
pub fn search(sc: &Scenario, grid_deg: f64, top: usize) -> Vec<PlacementCandidate> {
    placement::search(&super::keepout::setup(sc), &sc.trackers[0], grid_deg, top)
}

/// The sampling step of the whole-set objective, s (the grid search's scan
/// step: the keep-out study's step is for refined minima, not for thousands
/// of candidate sets; a smooth sampled minimum is within ≈ ω²h²/8 ≈
/// 10⁻⁴ rad of the refined one).
pub const PLACEMENT_STEP_S: f64 = 30.0;

/// Sampling interval of the mission's Moon declination for its band, s.
const MOON_BAND_SAMPLE_S: f64 = 21_600.0;

/// Where the Moon band comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MoonSource {
    /// No tracker has a Moon keep-out: no Moon.
    None,
    /// No dates: the largest declination the Moon reaches (obliquity plus
    /// the Moon's orbital inclination).
    Band,
    /// The largest declination of the `[mission]`'s real Moon over its span.
    Mission,
}

impl MoonSource {
    /// Name for files: `none`, `band`, `mission`.
    pub fn as_str(self) -> &'static str {
        match self {
            MoonSource::None => "none",
            MoonSource::Band => "band",
            MoonSource::Mission => "mission",
        }
    }
}

/// The Moon band of the scenario and where it comes from. Its half-width is
/// the Moon's largest geocentric declination (over the `[mission]` span,
/// sampled every 6 h, when there is one; else obliquity + 5.145°) plus the
/// largest parallax from the orbit, `asin(r_orbit / d_moon)`, both at the
/// Moon's mean distance, as its angular radius.
///
/// ```
/// use adkit::scenario::Scenario;
/// let sc = Scenario::paper_default();
/// let (band, source) = adkit::study::placement::moon_band(&sc);
/// let band = band.expect("the paper's trackers have a Moon keep-out");
/// // The default scenario has a [mission]: the real Moon of 2026, near a
/// // major lunar standstill, reaches ≈ 28.5°, plus ≈ 1° of parallax; never
/// // more than obliquity + 5.145° + parallax.
/// assert_eq!(source, adkit::study::placement::MoonSource::Mission);
/// let dec_deg = band.declination_max_rad.to_degrees();
/// assert!(dec_deg > 28.0 && dec_deg < 29.7, "{dec_deg}");
/// ```
pub fn moon_band(sc: &Scenario) -> (Option<MoonBand>, MoonSource) {
    use crate::constants::{MOON_ORBIT_INCLINATION_DEG, OBLIQUITY_J2000_DEG};
    use crate::ephem::{SunMoonSource, MOON_MEAN_DISTANCE_KM, MOON_RADIUS_KM};
    if sc.trackers.iter().all(|t| t.moon_keepout_rad.is_none()) {
        return (None, MoonSource::None);
    }
    let mission_dec = sc.mission.as_ref().and_then(|m| {
        let src = crate::ephem::almanac::AlmanacSunMoon::new(m.start).ok()?;
        let n = (m.duration_s / MOON_BAND_SAMPLE_S).ceil() as usize;
        (0..=n)
            .map(|i| {
                let t = (i as f64 * MOON_BAND_SAMPLE_S).min(m.duration_s);
                src.moon(t)
                    .map_or(0.0, |d| d.dir_eci.z.clamp(-1.0, 1.0).asin().abs())
            })
            .reduce(f64::max)
    });
    let (dec, source) = match mission_dec {
        Some(d) => (d, MoonSource::Mission),
        None => (
            crate::units::deg_to_rad(OBLIQUITY_J2000_DEG + MOON_ORBIT_INCLINATION_DEG),
            MoonSource::Band,
        ),
    };
    let parallax = (sc.orbit.radius_km() / MOON_MEAN_DISTANCE_KM).asin();
    (
        Some(MoonBand {
            declination_max_rad: dec + parallax,
            angular_radius_rad: (MOON_RADIUS_KM / MOON_MEAN_DISTANCE_KM).asin(),
        }),
        source,
    )
}

/// The scenario's whole-set placement problem: its trackers with their own
/// keep-outs, `requirements.trackers_available_min` of them available,
/// `requirements.available_separation_min_deg` between any two, outside
/// every `[[obstructions]]` cone, under the Moon band of [`moon_band`].
pub fn problem(sc: &Scenario) -> SetProblem {
    SetProblem {
        heads: sc.trackers.clone(),
        k: sc.requirements.trackers_available_min,
        separation_min_rad: sc.requirements.available_separation_min_rad,
        cones: sc
            .obstructions
            .iter()
            .map(|o| Cone {
                name: o.name.clone(),
                axis_body: o.direction_body,
                half_angle_rad: o.half_angle_rad,
            })
            .collect(),
        moon: moon_band(sc).0,
    }
}

/// The precomputed whole-set objective of the scenario (every attitude case
/// and season, one orbit every `step_s`).
///
/// ```
/// use adkit::scenario::Scenario;
/// let sc = Scenario::paper_default();
/// let obj = adkit::study::placement::objective(&sc, 60.0);
/// let b: Vec<_> = sc.trackers.iter().map(|t| t.boresight_body.into_inner()).collect();
/// let s = obj.score(&b);
/// // The paper's placement violates the Sun keep-out, and with both heads
/// // required the Moon band blinds one of them somewhere on every orbit.
/// assert!(s.margin_without_moon_rad < 0.0);
/// assert!(s.margin_rad <= s.margin_without_moon_rad);
/// ```
pub fn objective(sc: &Scenario, step_s: f64) -> SetObjective {
    SetObjective::new(&super::keepout::setup(sc), problem(sc), step_s)
}

/// How the whole-set placement searches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Coarse Fibonacci search, then Nelder-Mead of all heads together.
    Optimise,
    /// Today's grid search, its ranked boresights combined into sets.
    Grid,
}

impl Method {
    /// Name on the command line and in files: `optimise`, `grid`.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Optimise => "optimise",
            Method::Grid => "grid",
        }
    }
}

/// Sky-map cells: azimuth × elevation (3° cells).
pub const SKY_MAP_CELLS: (usize, usize) = (120, 60);

/// A whole-set placement of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct SetPlacement {
    /// The method.
    pub method: Method,
    /// Coarse spacing (optimiser) or grid spacing, rad.
    pub spacing_rad: f64,
    /// Sampling step of the objective, s.
    pub step_s: f64,
    /// The Moon band and where it comes from.
    pub moon: (Option<MoonBand>, MoonSource),
    /// The chosen set, described.
    pub chosen: SetDetails,
    /// The search's candidates, best first.
    pub search: SetSearch,
    /// Obstruction names, in the order of the clearances.
    pub obstructions: Vec<crate::scenario::Obstruction>,
    /// One sky map per head (its own keep-outs), the chosen set marked on it.
    pub sky_maps: Vec<SkyMap>,
}

/// The scenario's whole-set placement with `method` at `spacing_deg`
/// (coarse Fibonacci spacing, or grid spacing), with one sky map per head.
///
/// ```
/// use adkit::scenario::Scenario;
/// use adkit::study::placement::{place, Method};
/// let sc = Scenario::paper_default();
/// let p = place(&sc, Method::Optimise, 20.0, false);
/// assert_eq!(p.chosen.heads.len(), 2);
/// assert!(p.chosen.score.feasible());
/// // Better than the paper's own placement.
/// let obj = adkit::study::placement::objective(&sc, p.step_s);
/// let paper: Vec<_> = sc.trackers.iter().map(|t| t.boresight_body.into_inner()).collect();
/// assert!(p.chosen.score.better_than(&obj.score(&paper)));
/// ```
pub fn place(sc: &Scenario, method: Method, spacing_deg: f64, sky_maps: bool) -> SetPlacement {
    let obj = objective(sc, PLACEMENT_STEP_S);
    let spacing_rad = crate::units::deg_to_rad(spacing_deg);
    let search = match method {
        Method::Optimise => optimise::optimise(&obj, &OptimiseSettings::with_spacing(spacing_rad)),
        Method::Grid => {
            optimise::grid_set(
                &obj,
                &super::keepout::setup(sc),
                &sc.trackers[0],
                spacing_deg,
            )
            .0
        }
    };
    let b: Vec<nalgebra::Vector3<f64>> = search
        .best()
        .boresights_body
        .iter()
        .map(|u| u.into_inner())
        .collect();
    let chosen = obj.describe(&b);
    let maps = if sky_maps {
        let (na, ne) = SKY_MAP_CELLS;
        let mut maps: Vec<SkyMap> = Vec::new();
        for (i, h) in sc.trackers.iter().enumerate() {
            let same = sc.trackers[..i].iter().position(|o| {
                (o.sun_keepout_rad, o.earth_limb_keepout_rad)
                    == (h.sun_keepout_rad, h.earth_limb_keepout_rad)
            });
            maps.push(match same {
                Some(j) => SkyMap {
                    head: h.name.clone(),
                    ..maps[j].clone()
                },
                None => obj.sky_map(i, na, ne),
            });
        }
        maps
    } else {
        Vec::new()
    };
    SetPlacement {
        method,
        spacing_rad,
        step_s: PLACEMENT_STEP_S,
        moon: moon_band(sc),
        chosen,
        search,
        obstructions: sc.obstructions.clone(),
        sky_maps: maps,
    }
}

/// The coarse spacing of the report's placement, deg (the command's default).
pub const REPORT_SPACING_DEG: f64 = 5.0;

/// The placement the report shows: the optimiser at
/// [`REPORT_SPACING_DEG`], with the sky maps.
pub fn report_placement(sc: &Scenario) -> SetPlacement {
    place(sc, Method::Optimise, REPORT_SPACING_DEG, true)
}
