//! Scenarios: the TOML file, `--set` overrides, and one validating step that
//! turns the raw file into a checked [`Scenario`].
//!
//! The paper's spacecraft is embedded as [`DEFAULT_SCENARIO_TOML`].
//!
//! ```
//! use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
//! let loaded = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML,
//!                            &["orbit.altitude_km=700".to_string()]).unwrap();
//! assert_eq!(loaded.scenario.orbit.altitude_km, 700.0);
//! assert!(loaded.document.contains("altitude_km = 700"));
//! ```
//!
//! The data flows through the files of this module in order:
//! - `raw.rs`: serde structs that mirror the file (`deny_unknown_fields`);
//! - `load.rs`: parsing, `--set` overrides (`overrides.rs`), deserializing,
//!   and the resolved document with every default filled in;
//! - `validate/`: the one validating step, [`Scenario::from_raw`], one file
//!   per section of the file;
//! - `model.rs`: the checked [`Scenario`] and its parts, in SI units;
//! - `resources.rs`: bounds on counts, memory and work;
//! - `error.rs`: [`ScenarioError`] and the helpers that write its messages.

mod error;
mod load;
mod model;
mod overrides;
pub mod raw;
mod resources;
mod validate;

pub use error::{format_number, show_text, ScenarioError};
pub(crate) use load::same_value;
pub use load::{
    load_scenario, load_sweep_spec, LoadedScenario, ScenarioSource, DEFAULT_SCENARIO_TOML,
    EMBEDDED_ORIGIN,
};
pub use model::{
    AttitudeCase, CovarianceCase, CovarianceSettings, EstimateSettings, KeepoutSettings,
    MeasurementMode, Mission, MissionOrbit, MonteCarloSettings, Obstruction, OutageSpec,
    Requirements, Scenario, ScheduleMode, ScheduleSegment, ScheduleSpec, Season, SweepKey,
    SweepMode, SweepSpec, SweepValue, SSO_WARNING_DEG,
};
pub use model::{EarthRadiance, EarthSensor, SunSensor, TwoAxisSensors};
pub use raw::ReportBaseline;
pub use resources::ResourceEstimate;
pub use resources::MAX_SWEEP_DESIGNS;
pub use resources::{MAX_ALLAN_GYRO_SAMPLES, MAX_ALLAN_STORED_SAMPLES};
pub use validate::{is_safe_name, range_values, sweep_key_path, MAX_TITLE_CHARS, NAME_RULE};
