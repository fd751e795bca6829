//! A search for good star-tracker placements: every boresight on a grid of
//! body-frame directions is scanned over every attitude case and season of
//! the scenario, and ranked by its worst keep-out margin (the smaller of
//! the Sun and Earth-limb margins, maximised). The scenario's search is
//! [`crate::study::placement::search`].
//!
//! The whole-set placement (every head together, k-of-n, the Moon band,
//! separation and obstructions) is [`objective`] (the precomputed
//! objective, its details and the sky map) and [`optimise`] (the coarse
//! search and Nelder-Mead refinement, and this grid search turned into a
//! set for comparison); the scenario's is [`crate::study::placement::place`].

pub mod objective;
pub mod optimise;

use nalgebra::{Unit, Vector3};
use rayon::prelude::*;

use super::{scan, LvlhScene, ScanSettings, StudySetup, TrackerGeometry};
use crate::attitude::LvlhHold;

/// One candidate boresight and its worst margins over the scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct PlacementCandidate {
    /// Unit boresight, body axes.
    pub boresight_body: Unit<Vector3<f64>>,
    /// Azimuth in the body x-y plane from +x toward +y, rad.
    pub azimuth_rad: f64,
    /// Elevation from the body x-y plane toward +z, rad.
    pub elevation_rad: f64,
    /// Worst Sun margin over every attitude case and season, rad.
    pub worst_sun_margin_rad: f64,
    /// Worst Earth-limb margin, rad.
    pub worst_limb_margin_rad: f64,
    /// The attitude case and season of the worst of the two.
    pub worst_case: WorstCase,
}

/// The attitude case and season where a margin is smallest.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct WorstCase {
    /// Attitude case name.
    pub attitude: String,
    /// Season name.
    pub season: String,
}

impl PlacementCandidate {
    /// The ranking score: the smaller of the two margins.
    pub fn score(&self) -> f64 {
        self.worst_sun_margin_rad.min(self.worst_limb_margin_rad)
    }
}

/// Evaluates one boresight with the keep-out angles of `template` over
/// every attitude and season of `setup` (its trackers and scan duration and
/// step are not used: the scan is one orbit at `step_s`).
pub fn evaluate(
    setup: &StudySetup,
    template: &TrackerGeometry,
    boresight_body: Unit<Vector3<f64>>,
    step_s: f64,
) -> PlacementCandidate {
    let tr = TrackerGeometry::new(
        "candidate".into(),
        TrackerGeometry::mounting_from_boresight(&boresight_body),
        template.sun_keepout_rad,
        template.earth_limb_keepout_rad,
        None,
    );
    let settings = ScanSettings {
        duration_s: setup.orbit.period_s(),
        step_s,
        atmosphere_height_km: setup.settings.atmosphere_height_km,
        tolerance_s: 1e-2,
    };
    let (mut sun, mut limb, mut worst) = (f64::INFINITY, f64::INFINITY, WorstCase::default());
    let mut worst_score = f64::INFINITY;
    for (a_name, a_offsets) in &setup.attitudes {
        for (s_name, s_sun) in &setup.seasons {
            let scene = LvlhScene::seasonal(LvlhHold::new(setup.orbit, *a_offsets), s_sun);
            let r = scan(&scene, std::slice::from_ref(&tr), &settings);
            let t = &r.trackers[0];
            sun = sun.min(t.sun_margin_rad);
            limb = limb.min(t.earth_limb_margin_rad);
            let sc_ = t.sun_margin_rad.min(t.earth_limb_margin_rad);
            if sc_ < worst_score {
                worst_score = sc_;
                worst = WorstCase {
                    attitude: a_name.clone(),
                    season: s_name.clone(),
                };
            }
        }
    }
    let b = boresight_body.into_inner();
    PlacementCandidate {
        boresight_body,
        azimuth_rad: b.y.atan2(b.x),
        elevation_rad: b.z.clamp(-1.0, 1.0).asin(),
        worst_sun_margin_rad: sun,
        worst_limb_margin_rad: limb,
        worst_case: worst,
    }
}

/// Scans a grid of boresights (azimuth and elevation every `grid_deg`),
/// in parallel, and returns the `top` best, best first. The keep-out angles
/// are those of `template`.
pub fn search(
    setup: &StudySetup,
    template: &TrackerGeometry,
    grid_deg: f64,
    top: usize,
) -> Vec<PlacementCandidate> {
    let n_az = (360.0 / grid_deg).round().max(1.0) as usize;
    let n_el = (180.0 / grid_deg).round().max(1.0) as usize;
    let dirs: Vec<Unit<Vector3<f64>>> = (0..=n_el)
        .flat_map(|j| {
            let el = (-90.0 + j as f64 * 180.0 / n_el as f64).to_radians();
            let k = if j == 0 || j == n_el { 1 } else { n_az };
            (0..k).map(move |i| {
                let az = (i as f64 * 360.0 / n_az as f64).to_radians();
                Unit::new_normalize(Vector3::new(
                    el.cos() * az.cos(),
                    el.cos() * az.sin(),
                    el.sin(),
                ))
            })
        })
        .collect();
    let mut all: Vec<PlacementCandidate> = dirs
        .into_par_iter()
        .map(|b| evaluate(setup, template, b, 30.0))
        .collect();
    all.sort_by(|a, b| b.score().total_cmp(&a.score()));
    all.truncate(top);
    all
}
