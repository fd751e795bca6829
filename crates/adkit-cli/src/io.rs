//! File input and atomic output.

use std::fs;
use std::path::{Path, PathBuf};

use adkit::scenario::{
    load_scenario, LoadedScenario, ScenarioError, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN,
};
use adkit_report::OutputFile;
use anyhow::{Context, Result};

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
    e.chain()
        .any(|c| c.is::<InputError>() || c.is::<ScenarioError>() || c.is::<clap::Error>())
}

/// Loads the scenario file (or the embedded default) with overrides.
pub fn load(path: Option<&Path>, sets: &[String]) -> Result<LoadedScenario> {
    let (origin, text) = match path {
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
    };
    let loaded = load_scenario(&origin, &text, sets)?;
    for w in &loaded.warnings {
        eprintln!("adkit: warning: {w}");
    }
    Ok(loaded)
}

/// Checks that `dir` is a folder or absent, creates its parent, and writes
/// `files` into a fresh sibling staging folder, which is returned (the
/// caller moves it into place). The staging folder is removed on error.
fn stage(dir: &Path, files: &[OutputFile], extra: &[(&str, &[u8])]) -> Result<(PathBuf, PathBuf)> {
    if dir.exists() && !dir.is_dir() {
        return Err(InputError(format!(
            "output folder {} exists and is not a folder",
            dir.display()
        ))
        .into());
    }
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    fs::create_dir_all(&parent).map_err(|e| {
        InputError(format!(
            "cannot create output folder {}: {e}",
            parent.display()
        ))
    })?;
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let staging = parent.join(format!(".{name}.adkit-tmp-{}", std::process::id()));
    let written = (|| -> Result<()> {
        fs::create_dir_all(&staging).map_err(|e| {
            InputError(format!("cannot write output folder {}: {e}", dir.display()))
        })?;
        let all = files
            .iter()
            .map(|f| (f.name.as_str(), f.bytes.as_slice()))
            .chain(extra.iter().copied());
        for (name, bytes) in all {
            let p = staging.join(name);
            fs::write(&p, bytes).with_context(|| format!("cannot write {}", p.display()))?;
        }
        Ok(())
    })();
    match written {
        Ok(()) => Ok((parent, staging)),
        Err(e) => {
            let _ = fs::remove_dir_all(&staging);
            Err(e)
        }
    }
}

/// Writes `files` into `dir` all or nothing: everything is staged in a
/// sibling temporary folder first and then renamed into place, so an
/// interrupted or failed run leaves no partial set of results. Files
/// already in `dir` with other names are kept.
pub fn write_outputs(dir: &Path, files: &[OutputFile]) -> Result<()> {
    let (_, staging) = stage(dir, files, &[])?;
    let moved = (|| -> Result<()> {
        if !dir.exists() {
            fs::rename(&staging, dir)
                .with_context(|| format!("cannot move results into {}", dir.display()))?;
            return Ok(());
        }
        for f in files {
            fs::rename(staging.join(&f.name), dir.join(&f.name)).map_err(|e| {
                InputError(format!(
                    "cannot write into output folder {}: {e}",
                    dir.display()
                ))
            })?;
        }
        Ok(())
    })();
    let _ = fs::remove_dir_all(&staging);
    moved
}

/// The marker file every report folder holds.
pub const REPORT_MARKER: &str = ".adkit-report";

/// Refuses a report folder that exists and holds files an earlier report
/// did not write, unless `force` (checked before any work is done, and again
/// when writing).
pub fn check_report_dir(dir: &Path, force: bool) -> Result<()> {
    if dir.exists() {
        if !dir.is_dir() {
            return Err(InputError(format!(
                "output folder {} exists and is not a folder",
                dir.display()
            ))
            .into());
        }
        let non_empty = fs::read_dir(dir)
            .map(|mut d| d.next().is_some())
            .unwrap_or(true);
        // A folder that an earlier `adkit report` wrote is replaced quietly.
        let ours = dir.join(REPORT_MARKER).is_file();
        if non_empty && !ours && !force {
            return Err(InputError(format!(
                "output folder {} exists and holds other files; use --force to replace it",
                dir.display()
            ))
            .into());
        }
    }
    Ok(())
}

/// Writes a whole report folder atomically: the files are staged in a
/// sibling temporary folder, which then replaces `dir`. An existing `dir`
/// holding other files is refused unless `force`.
pub fn write_report_dir(dir: &Path, files: &[OutputFile], force: bool) -> Result<()> {
    check_report_dir(dir, force)?;
    let marker = concat!("adkit ", env!("CARGO_PKG_VERSION"), "\n");
    let (parent, staging) = stage(dir, files, &[(REPORT_MARKER, marker.as_bytes())])?;
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "report".into());
    let old = parent.join(format!(".{name}.adkit-old-{}", std::process::id()));
    let result = (|| -> Result<()> {
        if dir.exists() {
            fs::rename(dir, &old).with_context(|| format!("cannot replace {}", dir.display()))?;
        }
        fs::rename(&staging, dir)
            .with_context(|| format!("cannot move the report into {}", dir.display()))?;
        let _ = fs::remove_dir_all(&old);
        Ok(())
    })();
    if result.is_err() {
        let _ = fs::remove_dir_all(&staging);
        if old.exists() && !dir.exists() {
            let _ = fs::rename(&old, dir);
        }
    }
    result
}
