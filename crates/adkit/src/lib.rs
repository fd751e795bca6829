//! adkit: precision attitude-determination design with gyros and star trackers.
//!
//! The library is the whole design study; the `adkit` command line and the
//! report are thin front ends over it. Reproducing the paper's Table 1-2
//! (minimum Sun angles) and Table 4-5 (3σ attitude knowledge) numbers of
//! the README from the embedded default scenario:
//!
//! ```
//! use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
//! use adkit::study;
//!
//! let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &[]).unwrap().scenario;
//!
//! // Keep-out (Tables 1-2): ST1 in roll +30° in winter sees the Sun at 24.6°,
//! // inside its 30° keep-out.
//! let keepout = study::keepout::analyse(&sc);
//! let c = keepout.case("ST1", "roll+30", "winter").unwrap();
//! assert!((c.min_sun.angle_rad.to_degrees() - 24.6).abs() < 0.05);
//! assert!(!c.sun_keepout_ok());
//!
//! // Covariance (Tables 4-5): the true 3σ attitude error at the end of the
//! // no-gap run is 10.03″ on every axis (tracker bias dominated).
//! let cases = study::covariance::analyse(&sc).unwrap();
//! let no_gap = cases.iter().find(|c| c.name == "no-gap").unwrap();
//! let sigma = no_gap.result.final_true_sigma();
//! for axis in 0..3 {
//!     let arcsec_3sigma = adkit::units::rad_to_arcsec(3.0 * sigma[axis]);
//!     assert!((arcsec_3sigma - 10.03).abs() < 0.005, "{arcsec_3sigma}");
//! }
//!
//! // And the verdicts against the scenario's requirements.
//! let verdicts = adkit::requirements::verdicts(&sc, &keepout, &cases);
//! assert!(verdicts.iter().any(|v| !v.passed));
//! ```
//!
//! The modules follow the data flow, one direction only:
//!
//! ```text
//! scenario (RawScenario → checked Scenario, SI)
//!   → study (builds each engine's setup from the Scenario, runs the studies)
//!     → engines: orbit, ephem, attitude, keepout, sensors, covariance,
//!                filter, montecarlo, mission (none knows the Scenario)
//!       → records → requirements (typed verdicts)
//! io: measurement files as rows, for study::filter
//! ```
//!
//! Conventions (frames, quaternions, units, signs) are stated once in
//! [`conventions`]. The library computes and returns plain records; it never
//! prints or formats. The `adkit-report` crate turns records into tables,
//! files and plots, and `adkit-cli` is the command-line tool.
#![warn(missing_docs)]

pub mod attitude;
pub mod constants;
pub mod conventions;
pub mod covariance;
pub mod ephem;
pub mod filter;
pub mod frame;
pub mod interval;
pub mod io;
pub mod keepout;
pub mod message;
pub mod mission;
pub mod montecarlo;
pub mod numeric;
pub mod orbit;
pub mod requirements;
pub mod scenario;
pub mod sensors;
pub mod study;
pub mod time;
pub mod units;
