//! `adkit gyro allan`: the Allan-deviation curve of the scenario's gyro
//! model ([`adkit::study::gyro::allan`]) as text or JSON, and with `--out`
//! `allan.csv`, `allan.json` and the figure (SVG, PNG).

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, Subcommand};

use crate::cli::{staged, study_command, ScenarioArgs};
use crate::io::{load, InputError};

/// `adkit gyro ...`.
#[derive(Debug, Subcommand)]
pub enum GyroCommand {
    /// The gyro model's Allan deviation against cluster time: the angle
    /// random walk slope (-1/2), the floor, the rate random walk slope
    /// (+1/2) and a Gauss-Markov bias if any, with the datasheet points
    /// (ARW at T = 1 h in deg/sqrt(h), RRW at T = 3 h in deg/h/sqrt(h), the
    /// floor); and the truth gyro simulated at zero rate from the Monte
    /// Carlo seed, its overlapping Allan deviation with 95 % confidence
    /// intervals, and at how many cluster times the model lies inside.
    /// `--out DIR`: allan.csv, allan.json, allan.svg and allan.png.
    Allan(AllanArgs),
}

/// Options of `adkit gyro allan`.
#[derive(Debug, Args)]
pub struct AllanArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Length of the simulated truth-gyro record, h (at most 1e8 gyro
    /// samples; cluster times up to a fifth of it are checked).
    #[arg(long, value_name = "H", default_value_t = 48.0)]
    sim_hours: f64,
    /// JSON to stdout.
    #[arg(long)]
    json: bool,
    /// Write allan.csv, allan.json and the figure (SVG and PNG) into this folder.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// With --out: replace a folder holding files adkit did not write there.
    #[arg(long, requires = "out")]
    force: bool,
}

/// Runs `adkit gyro SUBCOMMAND`.
pub fn run(cmd: GyroCommand) -> Result<()> {
    match cmd {
        GyroCommand::Allan(a) => allan(a),
    }
}

fn allan(a: AllanArgs) -> Result<()> {
    use adkit::units::S_PER_HOUR;
    let loaded = load(a.scenario.scenario.as_deref(), &a.scenario.set)?;
    let sc = &loaded.scenario;
    let (min_s, max_s) = adkit::study::gyro::sim_duration_range_s(sc);
    let d = a.sim_hours * S_PER_HOUR;
    if !(d.is_finite() && d >= min_s && d <= max_s) {
        return Err(InputError(format!(
            "--sim-hours {}: must be from {:.6} to {:.1} h (100 to 1e8 gyro samples at the {} s sample period)",
            adkit::scenario::format_number(a.sim_hours),
            min_s / S_PER_HOUR,
            max_s / S_PER_HOUR,
            adkit::scenario::format_number(sc.covariance.gyro.sample_period_s),
        ))
        .into());
    }
    let opts = adkit::study::gyro::AllanOptions { sim_duration_s: d };
    study_command(
        a.out.as_deref(),
        a.force,
        a.json,
        || {
            staged("Allan deviation", || {
                adkit::study::gyro::allan(sc, &opts).map_err(|e| InputError(e.to_string()))
            })
        },
        |st| staged("figures", || adkit_report::gyro::allan_files(sc, st)),
        |st| adkit_report::gyro::allan_json(sc, st),
        |st| adkit_report::gyro::allan_text(sc, st),
    )
}
