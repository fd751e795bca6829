//! The keep-out study of a scenario: every tracker, attitude case and
//! season (the paper's Tables 1-2).
//!
//! ```
//! use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
//! let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &[]).unwrap().scenario;
//! let study = adkit::study::keepout::analyse(&sc);
//! let c = study.case("ST1", "roll+30", "winter").unwrap();
//! // The paper's placement violates its own 30° Sun keep-out here.
//! assert!(!c.sun_keepout_ok());
//! ```

use crate::keepout::availability::AvailabilityRule;
use crate::keepout::{run_study, KeepoutStudy, ScanSettings, StudySetup};
use crate::scenario::Scenario;

/// The keep-out engine's setup for the scenario's attitude cases, seasons
/// and trackers.
///
/// ```
/// let sc = adkit::scenario::Scenario::paper_default();
/// let setup = adkit::study::keepout::setup(&sc);
/// assert_eq!((setup.attitudes.len(), setup.seasons.len()), (5, 3));
/// let study = adkit::keepout::run_study(&setup);
/// assert_eq!(study.cases.len(), 2 * 5 * 3);
/// ```
pub fn setup(sc: &Scenario) -> StudySetup {
    StudySetup {
        orbit: sc.orbit,
        attitudes: sc
            .attitude_cases
            .iter()
            .map(|a| (a.name.clone(), a.offsets))
            .collect(),
        seasons: sc.seasons.iter().map(|s| (s.name.clone(), s.sun)).collect(),
        trackers: sc.trackers.clone(),
        settings: ScanSettings {
            duration_s: sc.keepout.duration_s,
            step_s: sc.keepout.step_s,
            atmosphere_height_km: sc.keepout.atmosphere_height_km,
            tolerance_s: 1e-3,
        },
        availability: availability_rule(sc),
    }
}

/// The scenario's k-of-n availability requirement
/// (`requirements.trackers_available_min`, `available_separation_min_deg`).
pub fn availability_rule(sc: &Scenario) -> AvailabilityRule {
    AvailabilityRule {
        k: sc.requirements.trackers_available_min,
        separation_min_rad: sc.requirements.available_separation_min_rad,
    }
}

/// Runs the scenario's keep-out study, attitude × season scenes in parallel.
///
/// ```
/// use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
/// let sets: Vec<String> = ["keepout.step_s=20"].map(String::from).into();
/// let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets).unwrap().scenario;
/// let study = adkit::study::keepout::analyse(&sc);
/// // Two trackers × five attitude cases × three seasons.
/// assert_eq!(study.cases.len(), 30);
/// let c = study.case("ST1", "nominal", "equinox").unwrap();
/// let min_sun_deg = c.scan.min_sun.angle_rad.to_degrees();
/// assert!(min_sun_deg > 0.0 && min_sun_deg < 180.0, "{min_sun_deg}");
/// ```
pub fn analyse(sc: &Scenario) -> KeepoutStudy {
    run_study(&setup(sc))
}
