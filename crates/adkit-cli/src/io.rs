//! File input, and the atomic output folders of `adkit-outdir`.

use std::path::Path;

use adkit::scenario::{
    LoadedScenario, ScenarioError, ScenarioSource, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN,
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
/// default's), read from `--scenario FILE`.
pub fn read_scenario(path: Option<&Path>) -> Result<(String, String)> {
    read_scenario_as("--scenario", path)
}

/// [`read_scenario`], naming the option or argument `label` that gave the
/// file in an error: a file that is not regular (a FIFO, `/dev/zero`) or
/// larger than [`adkit::io::input::MAX_SCENARIO_BYTES`] is refused before it
/// is read.
pub fn read_scenario_as(label: &str, path: Option<&Path>) -> Result<(String, String)> {
    use adkit::io::input::{read_text, MAX_SCENARIO_BYTES};
    Ok(match path {
        Some(p) => {
            let text = read_text(p, MAX_SCENARIO_BYTES, "scenario file")
                .map_err(|e| InputError(format!("{label}: {e}")))?;
            (adkit::message::show_path(p), text)
        }
        None => (
            EMBEDDED_ORIGIN.to_string(),
            DEFAULT_SCENARIO_TOML.to_string(),
        ),
    })
}

/// Loads the scenario file (or the embedded default) with overrides.
pub fn load(path: Option<&Path>, sets: &[String]) -> Result<LoadedScenario> {
    load_as("--scenario", path, sets)
}

/// [`load`], naming `label` (the option or argument that gave the file) in
/// an error reading it.
pub fn load_as(label: &str, path: Option<&Path>, sets: &[String]) -> Result<LoadedScenario> {
    let (origin, text) = read_scenario_as(label, path)?;
    let source = ScenarioSource::parse(&origin, &text)?;
    // Two --sets of one value (`trackers.ST1.x` and `trackers.0.x`) are
    // refused, naming both, rather than the later silently winning.
    source.check_distinct_keys(sets)?;
    let loaded = source.load(sets)?;
    for w in &loaded.warnings {
        eprintln!("adkit: warning: {}", adkit::message::one_line(w));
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
