//! `adkit sweep` and `adkit design`: the trade studies of
//! [`adkit::study::sweep`] and [`adkit::study::design`], with a progress
//! bar, files and exit codes.

use std::path::Path;

use adkit::scenario::{ScenarioSource, SweepSpec};
use adkit::study::sweep::SweepResult;
use anyhow::Result;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::cli::{check_out, print_stdout};
use crate::io::{read_scenario, write_out_dir, InputError};

/// The sweep's progress bar on stderr (hidden when quiet or not a terminal).
fn progress_bar(quiet: bool, designs: u64) -> ProgressBar {
    let pb = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::with_draw_target(Some(designs), ProgressDrawTarget::stderr())
    };
    pb.set_style(
        ProgressStyle::with_template("Sweep {bar:30} {pos}/{len} designs ({elapsed}, eta {eta})")
            .expect("template"),
    );
    pb
}

/// The spec of `adkit sweep`: the file given, else the scenario's `[sweep]`.
fn spec(spec_file: Option<&Path>, from_scenario: Option<&SweepSpec>) -> Result<SweepSpec> {
    match spec_file {
        Some(p) => {
            use adkit::io::input::{read_text, MAX_SWEEP_SPEC_BYTES};
            let text = read_text(p, MAX_SWEEP_SPEC_BYTES, "sweep spec")
                .map_err(|e| InputError(e.to_string()))?;
            Ok(adkit::scenario::load_sweep_spec(
                &adkit::message::show_path(p),
                &text,
            )?)
        }
        None => from_scenario.cloned().ok_or_else(|| {
            InputError(
                "no sweep: give a spec file (adkit sweep SPEC.toml) or a [sweep] table in the scenario"
                    .into(),
            )
            .into()
        }),
    }
}

/// Runs a sweep with a progress bar.
pub fn run_sweep(
    source: &ScenarioSource,
    sets: &[String],
    spec: &SweepSpec,
    quiet: bool,
) -> Result<SweepResult> {
    let pb = progress_bar(quiet, spec.design_count() as u64);
    let tick = || pb.inc(1);
    let r = adkit::study::sweep::run(source, sets, spec, &tick)?;
    pb.finish_and_clear();
    Ok(r)
}

/// `adkit sweep`.
#[allow(clippy::too_many_arguments)]
pub fn sweep_command(
    spec_file: Option<&Path>,
    scenario: Option<&Path>,
    sets: &[String],
    json: bool,
    out: Option<&Path>,
    force: bool,
    quiet: bool,
) -> Result<()> {
    // Trackers or not: a scenario with Earth and sun sensors only sweeps
    // through the covariance engine's two-axis path (no keep-out columns).
    let loaded = crate::io::load(scenario, sets)?;
    let spec = spec(spec_file, loaded.scenario.sweep.as_ref())?;
    let (origin, text) = read_scenario(scenario)?;
    let source = ScenarioSource::parse(&origin, &text)?;
    adkit::study::sweep::check_keys(&source, sets, &spec)?;
    check_out(out, force)?;
    let r = run_sweep(&source, sets, &spec, quiet)?;
    if let Some(dir) = out {
        write_out_dir(dir, &adkit_report::sweep::sweep_files(&r)?, force)?;
    }
    if json {
        print_stdout(&adkit_report::sweep::sweep_json_text(&r))
    } else {
        print_stdout(&adkit_report::sweep::sweep_text(&r))
    }
}

/// `adkit design`.
pub fn design_command(
    params: &[String],
    scenario: Option<&Path>,
    sets: &[String],
    json: bool,
    quiet: bool,
) -> Result<()> {
    // The inverse design searches the knowledge requirements only, so a
    // scenario with Earth and sun sensors only is searched too.
    crate::io::load(scenario, sets)?;
    let (origin, text) = read_scenario(scenario)?;
    let source = ScenarioSource::parse(&origin, &text)?;
    for p in params {
        // A key that cannot be read as a number is bad input, before any work.
        adkit::study::design::current_value(&source, sets, p)
            .map_err(|e| InputError(format!("--param {p}: {e}")))?;
    }
    let pb = crate::report::stage(quiet, "inverse design: bisection on each requirement");
    let studies = adkit::study::design::run(&source, sets, params)?;
    pb.finish_and_clear();
    if json {
        print_stdout(
            &(serde_json::to_string_pretty(&adkit_report::sweep::design_json(&studies))? + "\n"),
        )
    } else {
        print_stdout(&adkit_report::sweep::design_text(&studies))
    }
}
