//! `adkit report`: runs the studies of the library, stage by stage with a
//! spinner, and writes the report folder.

use std::path::Path;
use std::time::Duration;

use anyhow::Result;
use indicatif::{ProgressBar, ProgressFinish, ProgressStyle};

use crate::io::{check_out_dir, write_out_dir};

/// A spinner for one stage on stderr (hidden when quiet or not a terminal;
/// cleared when dropped, also on an error).
pub(crate) fn stage(quiet: bool, msg: &str) -> ProgressBar {
    let pb = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new_spinner()
    }
    .with_finish(ProgressFinish::AndClear);
    pb.set_style(ProgressStyle::with_template("{spinner} {msg} ({elapsed})").expect("template"));
    pb.set_message(msg.to_string());
    pb.enable_steady_tick(Duration::from_millis(120));
    pb
}

/// Runs the whole study and writes the report.
pub fn run(
    scenario: Option<&Path>,
    sets: &[String],
    out: &Path,
    force: bool,
    runs: Option<u32>,
    quiet: bool,
) -> Result<()> {
    let loaded = crate::io::load_with_trackers(scenario, sets, "report")?;
    let sc = &loaded.scenario;
    check_out_dir(out, force)?;
    // The [sweep]'s keys are resolved against the scenario before any
    // work, so a misspelt key fails at once, not after the studies.
    let sweep_source = match &sc.sweep {
        Some(spec) => {
            let (origin, text) = crate::io::read_scenario(scenario)?;
            let source = adkit::scenario::ScenarioSource::parse(&origin, &text)?;
            adkit::study::sweep::check_keys(&source, sets, spec)?;
            Some((source, spec))
        }
        None => None,
    };
    let pb = stage(quiet, "keep-out study");
    let keepout = adkit::study::keepout::analyse(sc);
    pb.finish_and_clear();
    let pb = stage(quiet, "covariance analysis");
    let covariance = adkit::study::covariance::analyse(sc)?;
    pb.finish_and_clear();
    let pb = stage(quiet, "whole-set placement");
    let placement = adkit::study::placement::report_placement(sc);
    pb.finish_and_clear();
    let pb = stage(quiet, "conventional baseline on the same orbit");
    let baseline = adkit::study::baseline::compare(sc, &covariance)?;
    pb.finish_and_clear();
    let montecarlo = crate::mc::report_section(sc, runs, quiet)?;
    let sweep = match &sweep_source {
        Some((source, spec)) => Some(crate::sweep_cmd::run_sweep(source, sets, spec, quiet)?),
        None => None,
    };
    let mission = match sc.mission {
        Some(_) => {
            let pb = stage(quiet, "dated mission: keep-out timeline");
            let st = adkit::study::mission::analyse(sc)?;
            pb.finish_and_clear();
            Some(st)
        }
        None => None,
    };
    // The Monte Carlo's NEES test says it with evidence; without runs the
    // truth model says what to expect.
    let consistency = match &montecarlo {
        Some((_, v)) => Some(*v),
        None => adkit::study::montecarlo::expected_consistency(sc),
    };
    let warnings: Vec<String> = consistency
        .as_ref()
        .and_then(adkit_report::montecarlo::consistency_warning)
        .into_iter()
        .collect();
    let inputs = adkit_report::report::ReportInputs {
        sc,
        document: &loaded.document,
        keepout: &keepout,
        covariance: &covariance,
        placement: Some(&placement),
        montecarlo: montecarlo.as_ref().map(|m| &m.0),
        sweep: sweep.as_ref(),
        baseline: baseline.as_ref(),
        mission: mission.as_ref().map(|st| {
            (
                st,
                adkit::study::covariance::assumed_outage_case(sc).map(|i| &covariance[i]),
            )
        }),
    };
    let pb = stage(quiet, "figures and report");
    let files = adkit_report::report::report_files(&inputs)?;
    pb.finish_and_clear();
    write_out_dir(out, &files, force)?;
    if !quiet {
        for w in warnings {
            eprintln!("adkit: warning: {w}");
        }
        let v =
            adkit::requirements::verdicts_with_mission(sc, &keepout, &covariance, mission.as_ref());
        let fails = v.iter().filter(|x| !x.passed).count();
        eprintln!("adkit: {} of {} requirements met", v.len() - fails, v.len());
        eprintln!(
            "adkit: report written to {}",
            out.join("index.html").display()
        );
    }
    Ok(())
}
