//! The placement search of a scenario: boresights on a grid, ranked by
//! their worst keep-out margin over the scenario's attitude cases and
//! seasons, with the keep-out angles of its first tracker.
//!
//! ```
//! use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
//! let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &[]).unwrap().scenario;
//! // A coarse 45° grid keeps the example fast.
//! let best = adkit::study::placement::search(&sc, 45.0, 3);
//! assert_eq!(best.len(), 3);
//! assert!(best[0].score() >= best[1].score());
//! ```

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
