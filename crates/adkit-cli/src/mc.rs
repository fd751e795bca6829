//! `adkit montecarlo`, its shards and merge, and the report's Monte Carlo
//! section: the shard folders' files (statistics, scenario, digests),
//! progress bars and messages. The runs, the checks of run counts, shards
//! and statistics, and the verdict are the library's
//! ([`adkit::study::montecarlo`]).

use std::path::{Path, PathBuf};

use adkit::montecarlo::stats::{MonteCarloStats, NeesCriteria};
use adkit::requirements::ConsistencyVerdict;
use adkit::scenario::Scenario;
use adkit::study::montecarlo as study;
use adkit_report::montecarlo::{
    consistency_warning, mission_montecarlo_text, montecarlo_json, montecarlo_outputs, McInputs,
};
use adkit_report::report::McSection;
use adkit_report::OutputFile;
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::io::{write_out_dir, InputError};

/// The file of a statistics folder that records its layout and digests.
const SHARD_FILE: &str = "shard.json";
/// Its format tag (also the first line of every digested text).
const SHARD_FORMAT: &str = "adkit-montecarlo-shard-v1";

/// SHA-256 (hex) of `name` (`stats.json` or `scenario.toml`) with the
/// statistics' seed, run count and shard spec: a digest that ties the file
/// to the layout. It catches edits and mix-ups, not someone who rewrites
/// every file consistently (that would need a secret key).
fn file_digest(stats: &MonteCarloStats, name: &str, text: &str) -> String {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    h.update(format!(
        "{SHARD_FORMAT}\nseed={}\nruns_total={}\nshards={:?}/{}\n{name}\n",
        stats.seed, stats.runs_total, stats.shards, stats.shard_count
    ));
    h.update(text.as_bytes());
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// The files of a statistics folder: `stats.json`, `scenario.toml` and
/// `shard.json` (layout and digests of the other two).
fn stats_files(stats: &MonteCarloStats, doc: &str) -> Result<Vec<OutputFile>> {
    let stats_text = serde_json::to_string(stats)? + "\n";
    let record = serde_json::json!({
        "format": SHARD_FORMAT,
        "seed": stats.seed,
        "runs_total": stats.runs_total,
        "shard_count": stats.shard_count,
        "shards": stats.shards,
        "stats_sha256": file_digest(stats, "stats.json", &stats_text),
        "scenario_sha256": file_digest(stats, "scenario.toml", doc),
    });
    Ok(vec![
        OutputFile::text("stats.json", stats_text),
        OutputFile::text("scenario.toml", doc.to_string()),
        OutputFile::text(SHARD_FILE, serde_json::to_string_pretty(&record)? + "\n"),
    ])
}

/// Checks a folder's `shard.json` against its statistics and files.
fn verify_digests(
    dir: &Path,
    stats: &MonteCarloStats,
    stats_text: &str,
    doc: &str,
    record_text: &str,
) -> Result<(), InputError> {
    let at = |f: &str| dir.join(f).display().to_string();
    let record: serde_json::Value = serde_json::from_str(record_text)
        .map_err(|e| InputError(format!("{}: not a shard record: {e}", at(SHARD_FILE))))?;
    if record["format"] != SHARD_FORMAT {
        return Err(InputError(format!(
            "{}: format = {}; expected \"{SHARD_FORMAT}\"",
            at(SHARD_FILE),
            record["format"]
        )));
    }
    for (field, want) in [
        ("seed", serde_json::json!(stats.seed)),
        ("runs_total", serde_json::json!(stats.runs_total)),
        ("shard_count", serde_json::json!(stats.shard_count)),
        ("shards", serde_json::json!(stats.shards)),
    ] {
        if record[field] != want {
            return Err(InputError(format!(
                "{}: refusing to merge: {field} = {} but stats.json has {want}",
                at(SHARD_FILE),
                record[field]
            )));
        }
    }
    for (name, field, text) in [
        ("stats.json", "stats_sha256", stats_text),
        ("scenario.toml", "scenario_sha256", doc),
    ] {
        if record[field].as_str() != Some(file_digest(stats, name, text).as_str()) {
            return Err(InputError(format!(
                "{}: refusing to merge: edited after the run (its SHA-256 does not match {field} in {SHARD_FILE})",
                at(name)
            )));
        }
    }
    Ok(())
}

/// Checks that a folder's statistics are those of the scenario's Monte Carlo.
fn check_against_scenario(dir: &Path, stats: &MonteCarloStats, sc: &Scenario) -> Result<()> {
    match study::check_stats(sc, stats) {
        Ok(()) => Ok(()),
        Err(study::StatsMismatch::Setup(e)) => Err(e.into()),
        Err(e) => Err(InputError(format!("{}: refusing to merge: {e}", dir.display())).into()),
    }
}

fn progress_bar(quiet: bool, runs: u64) -> ProgressBar {
    let pb = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::with_draw_target(Some(runs), ProgressDrawTarget::stderr())
    };
    pb.set_style(
        ProgressStyle::with_template(
            "Monte Carlo {bar:30} {pos}/{len} runs ({elapsed}, eta {eta})",
        )
        .expect("template"),
    );
    pb
}

/// Runs (a shard of) the scenario's Monte Carlo with a progress bar.
fn run_stats(
    sc: &Scenario,
    runs: u64,
    seed: u64,
    shard: (u64, u64),
    quiet: bool,
) -> Result<MonteCarloStats> {
    let pb = progress_bar(quiet, study::runs_in_shard(runs, shard));
    let tick = |n: usize| pb.set_position(n as u64);
    let stats = study::run(sc, runs, seed, shard, Some(&tick))?;
    pb.finish_and_clear();
    Ok(stats)
}

/// The outputs of a complete Monte Carlo: JSON, text, files, report section
/// and its verdict.
type Finished = (
    serde_json::Value,
    String,
    Vec<OutputFile>,
    McSection,
    ConsistencyVerdict,
);

/// The outputs of a complete (merged) Monte Carlo, and its verdict.
fn finished_outputs(sc: &Scenario, stats: &MonteCarloStats) -> Result<Finished> {
    let outcome = study::outcome(sc, stats)?;
    let m = McInputs::from_outcome(&outcome, stats);
    let (json, text, files, section) = montecarlo_outputs(&m, &adkit_report::orbit_line(sc))?;
    Ok((json, text, files, section, outcome.consistency))
}

/// `adkit montecarlo`.
#[allow(clippy::too_many_arguments)]
pub fn run_command(
    scenario: Option<&Path>,
    sets: &[String],
    runs: Option<u32>,
    seed: Option<u64>,
    shard: Option<&str>,
    json_out: bool,
    out: Option<&Path>,
    force: bool,
    quiet: bool,
) -> Result<()> {
    let loaded = crate::io::load(scenario, sets)?;
    let sc = &loaded.scenario;
    let runs = u64::from(runs.unwrap_or(sc.montecarlo.runs));
    study::check_runs(runs).map_err(|e| InputError(format!("--runs {runs}: {e}")))?;
    let seed = seed.unwrap_or(sc.montecarlo.seed);
    let shard = shard
        .map(|s| study::parse_shard(s).map_err(|e| InputError(format!("--shard {s}: {e}"))))
        .transpose()?
        .unwrap_or((0, 1));
    if shard.1 > 1 && out.is_none() {
        return Err(InputError("--shard needs --out DIR for the shard's statistics".into()).into());
    }
    if shard.1 > 1 && json_out {
        return Err(InputError(
            "--json with --shard: a shard writes statistics to merge and prints no summary; --json applies to a whole run or to `adkit montecarlo merge`".into(),
        )
        .into());
    }
    crate::cli::check_out(out, force)?;
    study::check_filter_states(sc).map_err(|e| InputError(e.to_string()))?;
    let stats = run_stats(sc, runs, seed, shard, quiet)?;
    let files = stats_files(&stats, &loaded.document)?;
    if shard.1 > 1 {
        // A shard: statistics to merge, no summary.
        let dir = out.ok_or_else(|| {
            InputError("--shard needs --out DIR for the shard's statistics".into())
        })?;
        write_out_dir(dir, &files, force)?;
        if !quiet {
            eprintln!("adkit: shard {}/{} ({} runs) written to {}; combine with `adkit montecarlo merge DIR...`", shard.0, shard.1, stats.runs, dir.display());
        }
        return Ok(());
    }
    finish(sc, &stats, files, out, force, json_out, quiet)
}

/// Summarises a complete set of statistics: writes `files` plus the
/// summary files to `out`, warns on stderr, prints the table or JSON.
fn finish(
    sc: &Scenario,
    stats: &MonteCarloStats,
    mut files: Vec<OutputFile>,
    out: Option<&Path>,
    force: bool,
    json_out: bool,
    quiet: bool,
) -> Result<()> {
    let pb = crate::report::stage(quiet, "prediction and figures");
    let (json, text, more, _, consistency) = finished_outputs(sc, stats)?;
    pb.finish_and_clear();
    files.extend(more);
    if let Some(dir) = out {
        write_out_dir(dir, &files, force)?;
    }
    if !quiet {
        if let Some(w) = consistency_warning(&consistency) {
            eprintln!("adkit: warning: {w}");
        }
    }
    crate::cli::print_stdout(&if json_out {
        serde_json::to_string_pretty(&json)? + "\n"
    } else {
        text
    })
}

/// `adkit montecarlo merge DIR...`.
pub fn merge_command(
    dirs: &[PathBuf],
    json_out: bool,
    out: Option<&Path>,
    force: bool,
    quiet: bool,
) -> Result<()> {
    if let Some(out) = out {
        check_out_apart(out, dirs)?;
    }
    crate::cli::check_out(out, force)?;
    let mut merged: Option<(MonteCarloStats, String)> = None;
    let mut scenario: Option<Scenario> = None;
    for d in dirs {
        // Every file of a shard is read as a regular file of bounded size
        // (a FIFO or /dev/zero planted in a shard is refused, not read).
        let read = |f: &str| {
            adkit::io::input::read_text(&d.join(f), adkit::io::input::MAX_SHARD_STATS_BYTES, f)
                .map_err(|e| {
                    InputError(format!(
                        "{}: {e} (is it a shard folder of `adkit montecarlo --shard K/N --out DIR`?)",
                        adkit::message::show_path(d)
                    ))
                })
        };
        let stats_text = read("stats.json")?;
        let stats: MonteCarloStats = serde_json::from_str(&stats_text).map_err(|e| {
            InputError(format!(
                "{}: stats.json is not Monte Carlo statistics: {e}",
                d.display()
            ))
        })?;
        stats.check_layout().map_err(|e| {
            InputError(format!(
                "{}: refusing to merge: {e}",
                d.join("stats.json").display()
            ))
        })?;
        let doc = read("scenario.toml")?;
        verify_digests(d, &stats, &stats_text, &doc, &read(SHARD_FILE)?)?;
        if scenario.is_none() {
            let origin = d.join("scenario.toml").display().to_string();
            let sc = adkit::scenario::load_scenario(&origin, &doc, &[])
                .context("the shards' scenario")?
                .scenario;
            scenario = Some(sc);
        }
        match &mut merged {
            None => {
                check_against_scenario(d, &stats, scenario.as_ref().expect("loaded"))?;
                merged = Some((stats, doc))
            }
            Some((m, first_doc)) => {
                if *first_doc != doc {
                    return Err(InputError(format!(
                        "{}: refusing to merge: it was run with a different scenario than {}",
                        d.display(),
                        dirs[0].display()
                    ))
                    .into());
                }
                check_against_scenario(d, &stats, scenario.as_ref().expect("loaded"))?;
                m.merge(&stats)
                    .map_err(|e| InputError(format!("{}: refusing to merge: {e}", d.display())))?;
            }
        }
    }
    let (stats, doc) =
        merged.ok_or_else(|| InputError("merge needs at least one folder".into()))?;
    if !stats.is_complete() {
        return Err(InputError(format!(
            "refusing to merge: {} of {} shards given",
            stats.shards.len(),
            stats.shard_count
        ))
        .into());
    }
    let sc = scenario.expect("loaded with the first folder");
    let files = stats_files(&stats, &doc)?;
    finish(&sc, &stats, files, out, force, json_out, quiet)
}

/// Refuses a merge's `--out` folder that is one of its input folders,
/// holds one or lies inside one: writing it would replace or delete an
/// input (even without `--force`, a shard folder is adkit's and would be
/// replaced). Paths are compared with every link resolved ([`resolved`]).
pub(crate) fn check_out_apart(out: &Path, dirs: &[PathBuf]) -> Result<(), InputError> {
    let Some(o) = resolved(out) else {
        return Ok(());
    };
    for d in dirs {
        let Some(i) = resolved(d) else {
            continue;
        };
        let how = if o == i {
            "is"
        } else if i.starts_with(&o) {
            "contains"
        } else if o.starts_with(&i) {
            "lies inside"
        } else {
            continue;
        };
        return Err(InputError(format!(
            "--out {}: refusing to write the merged results there: it {how} the input folder {}; give a folder apart from the shards",
            out.display(),
            d.display()
        )));
    }
    Ok(())
}

/// `p` absolute with every link resolved: canonicalised, or when it does
/// not exist (yet), its nearest existing ancestor canonicalised and the
/// rest appended (`.` dropped, `..` taking off the last component: the
/// components that do not exist are no links). None when not even the
/// current folder can be read.
fn resolved(p: &Path) -> Option<PathBuf> {
    use std::path::Component;
    let abs = if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir().ok()?.join(p)
    };
    let parts: Vec<Component> = abs.components().collect();
    for k in (1..=parts.len()).rev() {
        let Ok(mut r) = std::fs::canonicalize(parts[..k].iter().collect::<PathBuf>()) else {
            continue;
        };
        for c in &parts[k..] {
            match c {
                Component::ParentDir => {
                    r.pop();
                }
                Component::Normal(n) => r.push(n),
                Component::CurDir | Component::RootDir | Component::Prefix(_) => {}
            }
        }
        return Some(r);
    }
    None
}

/// The report's Monte Carlo section and its verdict (none when `runs` is 0).
pub fn report_section(
    sc: &Scenario,
    runs: Option<u32>,
    quiet: bool,
) -> Result<Option<(McSection, ConsistencyVerdict)>> {
    let runs = u64::from(runs.unwrap_or(sc.montecarlo.runs));
    if runs == 0 {
        return Ok(None);
    }
    if study::check_runs(runs).is_err() {
        return Err(InputError(format!(
            "--runs {runs}: 0 (no Monte Carlo) or {} to {} runs",
            study::MIN_RUNS,
            adkit::montecarlo::stats::MAX_RUNS
        ))
        .into());
    }
    let stats = run_stats(sc, runs, sc.montecarlo.seed, (0, 1), quiet)?;
    let (_, _, _, section, consistency) = finished_outputs(sc, &stats)?;
    Ok(Some((section, consistency)))
}

/// Checks `adkit mission --runs` (before any work is done).
pub fn check_mission_runs(runs: u32) -> Result<u64, InputError> {
    let runs = u64::from(runs);
    if study::check_runs(runs).is_err() {
        return Err(InputError(format!(
            "--runs {runs}: allowed {} to {} runs",
            study::MIN_RUNS,
            adkit::montecarlo::stats::MAX_RUNS
        )));
    }
    Ok(runs)
}

/// A Monte Carlo through a mission study's worst real outage, against the
/// covariance analysis of the same window: its JSON and text.
pub fn mission_montecarlo(
    sc: &Scenario,
    st: &adkit::mission::MissionStudy,
    runs: u32,
    quiet: bool,
) -> Result<(serde_json::Value, String)> {
    let runs = check_mission_runs(runs)?;
    let pb = progress_bar(quiet, runs);
    let tick = |n: usize| pb.set_position(n as u64);
    let stats = study::through_mission_window(sc, st, runs, Some(&tick))?;
    pb.finish_and_clear();
    let summary = stats.summary(&NeesCriteria::default());
    let m = McInputs {
        name: "real-outages",
        stats: &stats,
        summary: &summary,
        predicted: &st.covariance_real.result,
        samples: &[],
        period_s: sc.orbit.period_s(),
        truth_has_bias: st.window_setup.truth_has_tracker_bias,
    };
    Ok((montecarlo_json(&m), mission_montecarlo_text(&m)))
}
