//! File input, and the atomic output folders of `adkit-outdir`.

use std::fs;
use std::path::Path;

use adkit::scenario::{
    load_scenario, LoadedScenario, ScenarioError, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN,
};
use adkit_report::OutputFile;
use anyhow::Result;

/// An error caused by the user's input (exit code 2).
#[derive(Debug)]
pub struct InputError(pub String);

impl std::error::Error for InputError {}

impl std::fmt::Display for InputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// True when `e` was caused by bad input.
pub fn is_input_error(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.is::<InputError>()
            || c.is::<ScenarioError>()
            || c.is::<clap::Error>()
            || c.is::<adkit::io::measurements::MeasurementError>()
            || c.downcast_ref::<adkit::mission::MissionError>()
                .is_some_and(|e| e.is_input_error())
            || c.downcast_ref::<adkit::study::filter::ReplayError>()
                .is_some_and(|e| !e.is_numerical_failure())
    })
}

/// The scenario file's name for messages and its text (or the embedded
/// default's).
pub fn read_scenario(path: Option<&Path>) -> Result<(String, String)> {
    Ok(match path {
        Some(p) => {
            let text = fs::read_to_string(p).map_err(|e| {
                InputError(format!("cannot read scenario file {}: {e}", p.display()))
            })?;
            (p.display().to_string(), text)
        }
        None => (
            EMBEDDED_ORIGIN.to_string(),
            DEFAULT_SCENARIO_TOML.to_string(),
        ),
    })
}

/// Loads the scenario file (or the embedded default) with overrides.
pub fn load(path: Option<&Path>, sets: &[String]) -> Result<LoadedScenario> {
    let (origin, text) = read_scenario(path)?;
    let loaded = load_scenario(&origin, &text, sets)?;
    for w in &loaded.warnings {
        eprintln!("adkit: warning: {w}");
    }
    Ok(loaded)
}

/// [`load`] for a command that needs star trackers: a scenario with Earth
/// and sun sensors only is refused with a message naming the command (exit 2).
pub fn load_with_trackers(
    path: Option<&Path>,
    sets: &[String],
    command: &str,
) -> Result<LoadedScenario> {
    let loaded = load(path, sets)?;
    if loaded.scenario.trackers.is_empty() {
        return Err(InputError(format!(
            "{}: trackers: `adkit {command}` needs at least one [[trackers]] entry; this \
             scenario has Earth and sun sensors only, which `adkit covariance`, `adkit montecarlo`, `adkit \
             sweep`, `adkit design`, `adkit scenario` and `adkit gyro` support",
            path.map_or_else(|| EMBEDDED_ORIGIN.to_string(), |p| p.display().to_string())
        ))
        .into());
    }
    Ok(loaded)
}

/// Checks, before any work is done, that `dir` can be written (see
/// [`adkit_outdir::check_out_dir`]).
pub fn check_out_dir(dir: &Path, force: bool) -> Result<()> {
    adkit_outdir::check_out_dir(dir, force).map_err(|e| InputError(e.0).into())
}

/// Writes `files` and their manifest as the whole folder `dir`, all or
/// nothing (see [`adkit_outdir::write_out_dir`]).
pub fn write_out_dir(dir: &Path, files: &[OutputFile], force: bool) -> Result<()> {
    adkit_outdir::write_out_dir(dir, files, force).map_err(|e| InputError(e.0).into())
}

#[cfg(test)]
mod tests {
    use super::is_input_error;
    use adkit::mission::MissionError;
    use anyhow::Context;

    #[test]
    fn mission_input_errors_exit_2_and_others_do_not() {
        // A schedule whose slew does not fit, found when the mission is flown.
        let e: anyhow::Error = Err::<(), _>(MissionError::Input("a.toml: `x` = 1: no".into()))
            .context("mission")
            .unwrap_err();
        assert!(is_input_error(&e));
        let e = anyhow::Error::from(MissionError::Orbit(
            adkit::orbit::OrbitError::NonFiniteElement {
                name: "a_km",
                value: f64::NAN,
            },
        ));
        assert!(!is_input_error(&e));
    }
}
