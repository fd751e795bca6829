//! `adkit sweep` (with its shards and merge) and `adkit design`: the
//! trade studies of [`adkit::study::sweep`] and [`adkit::study::design`],
//! with a progress bar, files and exit codes. The shard files, their
//! digests and checks and the merge are the library's
//! ([`adkit::study::sweep::shards`]); here the folders are read and written.

use std::path::{Path, PathBuf};

use adkit::scenario::{ScenarioSource, SweepSpec};
use adkit::study::sweep::shards::{Shard, SweepShard};
use adkit::study::sweep::SweepResult;
use adkit_report::OutputFile;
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
    shard: Option<&str>,
    json: bool,
    out: Option<&Path>,
    force: bool,
    quiet: bool,
) -> Result<()> {
    let shard = shard
        .map(|s| Shard::parse(s).map_err(|e| InputError(format!("--shard {s}: {e}"))))
        .transpose()?;
    if shard.is_some() && out.is_none() {
        return Err(InputError("--shard needs --out DIR for the shard's rows".into()).into());
    }
    if shard.is_some() && json {
        return Err(InputError(
            "--json with --shard: a shard writes rows to merge and prints no table; --json applies to a whole sweep or to `adkit sweep merge`".into(),
        )
        .into());
    }
    // Trackers or not: a scenario with Earth and sun sensors only sweeps
    // through the covariance engine's two-axis path (no keep-out columns).
    let loaded = crate::io::load(scenario, sets)?;
    let spec = spec(spec_file, loaded.scenario.sweep.as_ref())?;
    let (origin, text) = read_scenario(scenario)?;
    let source = ScenarioSource::parse(&origin, &text)?;
    adkit::study::sweep::check_keys(&source, sets, &spec)?;
    check_out(out, force)?;
    if let (Some(shard), Some(dir)) = (shard, out) {
        let designs = shard.designs(spec.design_count()).len();
        let pb = progress_bar(quiet, designs as u64);
        let tick = || pb.inc(1);
        let s = SweepShard::run(&origin, &text, sets, &spec, shard, &tick)?;
        pb.finish_and_clear();
        let files: Vec<OutputFile> = s
            .files()
            .into_iter()
            .map(|(name, text)| OutputFile::text(name, text))
            .collect();
        write_out_dir(dir, &files, force)?;
        if !quiet {
            eprintln!(
                "adkit: shard {shard} ({designs} of {} designs) written to {}; combine with `adkit sweep merge DIR...`",
                spec.design_count(),
                dir.display()
            );
        }
        return Ok(());
    }
    let r = run_sweep(&source, sets, &spec, quiet)?;
    finish(&r, json, out, force)
}

/// Writes a whole sweep's files to `out` (when given) and prints its table
/// or JSON: what `adkit sweep` and `adkit sweep merge` end with.
fn finish(r: &SweepResult, json: bool, out: Option<&Path>, force: bool) -> Result<()> {
    if let Some(dir) = out {
        write_out_dir(dir, &adkit_report::sweep::sweep_files(r)?, force)?;
    }
    if json {
        print_stdout(&adkit_report::sweep::sweep_json_text(r))
    } else {
        print_stdout(&adkit_report::sweep::sweep_text(r))
    }
}

/// `adkit sweep merge DIR...`: reads every shard folder (each file a
/// regular file of bounded size), merges them exactly
/// ([`adkit::study::sweep::shards::merge`]) and ends as `adkit sweep` does.
pub fn merge_command(dirs: &[PathBuf], json: bool, out: Option<&Path>, force: bool) -> Result<()> {
    use adkit::io::input::{
        read_text, MAX_SCENARIO_BYTES, MAX_SHARD_STATS_BYTES, MAX_SWEEP_SPEC_BYTES,
    };
    use adkit::study::sweep::shards::{
        merge, ShardRecord, RECORD_FILE, ROWS_FILE, SCENARIO_FILE, SPEC_FILE,
    };
    if let Some(out) = out {
        crate::mc::check_out_apart(out, dirs)?;
    }
    check_out(out, force)?;
    let mut shards = Vec::with_capacity(dirs.len());
    for d in dirs {
        let read = |f: &str, max: u64| {
            read_text(&d.join(f), max, f).map_err(|e| {
                InputError(format!(
                    "{}: {e} (is it a shard folder of `adkit sweep --shard K/N --out DIR`?)",
                    adkit::message::show_path(d)
                ))
            })
        };
        let refused = |e: adkit::study::sweep::shards::ReadError| {
            InputError(format!(
                "{}: refusing to merge: {}",
                adkit::message::show_path(&d.join(e.file)),
                e.message
            ))
        };
        let record =
            ShardRecord::parse(&read(RECORD_FILE, MAX_SWEEP_SPEC_BYTES)?).map_err(refused)?;
        let rows = read(ROWS_FILE, MAX_SHARD_STATS_BYTES)?;
        let spec = read(SPEC_FILE, MAX_SHARD_STATS_BYTES)?;
        let scenario = read(SCENARIO_FILE, MAX_SCENARIO_BYTES)?;
        shards.push(SweepShard::from_files(&record, &rows, &spec, &scenario).map_err(refused)?);
    }
    let r = merge(&shards).map_err(|e| {
        let name = |i: usize| adkit::message::show_path(&dirs[i]);
        InputError(match e.shard() {
            Some(i) => format!("{}: refusing to merge: {}", name(i), e.describe(&name)),
            None => format!("refusing to merge: {}", e.describe(&name)),
        })
    })?;
    finish(&r, json, out, force)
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
