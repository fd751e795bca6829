//! Argument definitions and dispatch.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::{Args, Parser, Subcommand};

use crate::io::{check_out_dir, load, write_out_dir, InputError};
use crate::report::stage;

/// Precision attitude-determination design with gyros and star trackers.
///
/// With no scenario file every command analyses the embedded default: the
/// spacecraft of Rhee & Kim (KARI), "Precision Attitude Determination Design
/// Using Star Tracker". `adkit scenario show` prints it as an editable file.
#[derive(Debug, Parser)]
#[command(name = "adkit", version)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print or check scenario files.
    #[command(subcommand)]
    Scenario(ScenarioCommand),
    /// Star-tracker keep-out analysis: minimum angles to the Sun, Earth limb
    /// and Moon per tracker, attitude case and season; violation intervals;
    /// availability (the paper's Tables 1-2 and Figure 3).
    Keepout(KeepoutArgs),
    /// Covariance analysis of the attitude filter: the filter's own 3-sigma
    /// and the true error with unestimated tracker bias and other
    /// truth-only errors, with outages, and the error budget by source (the
    /// paper's Tables 4-5 and Figures 4-5). The tables are the whole run's;
    /// the transient is stepped over the last covariance.series_orbits
    /// orbits only (the CSV and the figures), from the state the periodic
    /// solver gives at their start, where that solver applies.
    Covariance(CovarianceArgs),
    /// Sun and Moon unit vectors at epochs, in the inertial frame adkit uses
    /// for dated analyses: geocentric, mean equator and equinox of date.
    Ephem(EphemArgs),
    /// The whole design study as a report: keep-out minima and verdicts,
    /// covariance tables and budget, a Monte Carlo check and every figure,
    /// written to DIR as index.html (self-contained), report.md,
    /// results.json, CSV and PNG. This is adkit's main job.
    Report(ReportArgs),
    /// Dated mission study: keep-out timelines over the [mission] span
    /// (every Sun, Moon and Earth-limb outage per tracker, and when all
    /// trackers are blind at once), the worst real lunar outage and how
    /// often it recurs, and the covariance through it beside the scenario's
    /// assumed outage case (`lunar-gap` if there is one, else the last case
    /// with an outage).
    Mission(MissionArgs),
    /// Star-tracker placement: all boresights together, for the worst
    /// k-of-n keep-out margin (requirements.trackers_available_min) over
    /// every attitude case and season, each head with its own keep-outs and
    /// the Moon band, with the minimum separation and the [[obstructions]]
    /// cones respected: a coarse search, then Nelder-Mead refinement.
    /// `--method grid`: the single-boresight grid search (the keep-out
    /// angles of the first tracker). `--out DIR`: placement.json, the
    /// candidates CSV and a sky map per head (SVG, PNG).
    Placement(PlacementArgs),
    /// Monte Carlo: truth simulation plus the flight-style filter, many runs
    /// in parallel, bit-reproducible from the seed; sample statistics and
    /// NEES against the covariance analysis. `--shard K/N` runs a slice for a
    /// batch scheduler; `adkit montecarlo merge DIR...` combines slices
    /// exactly.
    Montecarlo(MonteCarloArgs),
    /// Run the flight-style attitude filter (MEKF) over recorded gyro and
    /// star-tracker files; the estimate, bias and 3-sigma at every update.
    #[command(long_about = FILTER_LONG_ABOUT)]
    Filter(FilterArgs),
    /// Trade study: designs made from scenario keys (the paths of --set)
    /// with lists or ranges of values, as a grid (every combination) or
    /// zipped; every design analysed in parallel (keep-out margins,
    /// covariance 3-sigma and peaks, requirement verdicts) into one table.
    /// A design that fails validation or analysis is a row with its error.
    /// `--shard K/N` runs a slice for a batch scheduler; `adkit sweep merge
    /// DIR...` combines slices exactly.
    #[command(long_about = SWEEP_LONG_ABOUT)]
    Sweep(SweepArgs),
    /// Inverse design: for each knowledge requirement (attitude and drift,
    /// per axis, worst covariance case), the largest value of each --param
    /// key that still meets it, the others fixed, and the current design's
    /// margin in the key's units and as a factor.
    Design(DesignArgs),
    /// Gyro model checks: `adkit gyro allan` draws the Allan deviation.
    #[command(subcommand)]
    Gyro(crate::gyro_cmd::GyroCommand),
}

const SWEEP_LONG_ABOUT: &str = "\
Trade study: designs made from scenario keys with lists or ranges of values,
every design analysed in parallel into one table.

The spec is a [sweep] table, in SPEC.toml or in the scenario:

  [sweep]
  mode = \"grid\"        # every combination (the first key varies slowest), or \"zip\"
  [sweep.keys]
  \"gyro.arw_deg_per_sqrt_s_3sigma\" = [2.9e-6, 5.9e-6, 1.2e-5]
  \"fused_measurement.nea_arcsec_3sigma\" = { log_from = 5.0, to = 40.0, count = 8 }
  \"trackers.ST1.sun_keepout_deg\" = { from = 25.0, to = 35.0, count = 5 }

Keys are scenario key paths exactly as --set takes them; each design is the
scenario with the command line's --set and then the design's values applied,
checked as --set is (a bad value makes a row with the same message). Two
keys that set one scenario value (trackers.ST1.x and trackers.0.x, or the
_1sigma and _3sigma forms of one key) are refused, naming both; a swept
key that a --set also gives takes the swept values. At most 100000 designs. A scenario without star trackers (gyros with Earth horizon and
fine sun sensors, as examples/kompsat) is swept through the two-axis
covariance: its rows have no keep-out margins or keep-out verdicts.

Output: a text table (worst peaks, keep-out margins, requirements met), or
with --json a list of rows: the swept keys as written with their values,
then the metrics under stable names (CASE.AXIS.attitude_3sigma_arcsec,
..._drift_3sigma_deg_per_hr, peak_..., filter_..., filter_peak_...;
keepout.BODY.min_margin_deg with trackers; req.KIND.SUBJECT.pass and .margin_UNIT;
req.all_pass), and an error field in a failed design's row. --out DIR writes
sweep.csv (header first, units in the names), sweep.json and figures: for one
key (or zip) a line plot per metric with the requirement, for a two-key grid
a heatmap with the requirement's contour.

Across machines: --shard K/N --out DIR runs the designs i with i mod N = K
(K from 0) and writes a shard folder: rows.json (the rows with their design
numbers, every number exactly; error rows with their message), spec.json
(the expanded spec), scenario.toml (the scenario file as read) and shard.json
(K, N, the design count, the --sets, and a SHA-256 of each other file).
`adkit sweep merge DIR... [--json] [--out DIR [--force]]` combines the N
shard folders, in any order, into exactly what one run prints and writes
(table, --json, sweep.csv, sweep.json, figures). It refuses (exit 2, naming
the folder) a missing shard, a shard given twice, shards of another N, spec,
scenario or --sets, an edited file (its digest), and an --out that is, holds
or lies inside one of the shard folders. A Slurm job array, a Kubernetes
indexed job and a local loop: examples/campaign.";

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
struct SweepArgs {
    #[command(subcommand)]
    merge: Option<SweepCommand>,
    /// Sweep spec file holding a [sweep] table (default: the scenario's [sweep]).
    #[arg(value_name = "SPEC.toml")]
    spec: Option<PathBuf>,
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Run only slice K of N (designs i with i mod N = K) and write it as a
    /// shard folder to merge (`adkit sweep merge`); needs --out.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// A list of rows as JSON to stdout instead of the table.
    #[arg(long)]
    json: bool,
    /// Write sweep.csv, sweep.json and the figures (SVG and PNG) into this
    /// folder (with --shard: the shard's rows.json, spec.json, scenario.toml
    /// and shard.json).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// With --out: replace a folder holding files adkit did not write there.
    #[arg(long, requires = "out")]
    force: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(Debug, Subcommand)]
enum SweepCommand {
    /// Combine the shard folders of one sweep into its whole result: the
    /// table, --json and --out files of one `adkit sweep` run, byte for
    /// byte.
    Merge {
        /// Shard folders written by `adkit sweep [SPEC.toml] --shard K/N --out DIR`.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// A list of rows as JSON to stdout instead of the table.
        #[arg(long)]
        json: bool,
        /// Write sweep.csv, sweep.json and the figures (SVG and PNG) into this folder.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// With --out: replace a folder holding files adkit did not write there.
        #[arg(long, requires = "out")]
        force: bool,
    },
}

#[derive(Debug, Args)]
struct DesignArgs {
    /// A scenario key (a --set path) whose largest value meeting each
    /// requirement is sought, e.g. gyro.arw_deg_per_sqrt_s_3sigma or
    /// covariance.cases.lunar-gap.outages.0.duration_min (repeatable).
    #[arg(long = "param", value_name = "KEY", required = true)]
    params: Vec<String>,
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// JSON to stdout.
    #[arg(long)]
    json: bool,
    /// No spinner.
    #[arg(long)]
    quiet: bool,
}

const FILTER_LONG_ABOUT: &str = "\
Run the flight-style attitude filter (MEKF) over recorded gyro and
star-tracker files; the estimate, bias and 3-sigma at every update.

The filter is the one of `adkit montecarlo`, configured from the scenario's
first covariance case: gyro noise and initial bias sigma ([gyro]), update
interval, window policy, measurement mode and initial attitude sigma
([filter]), and the tracker noise ([fused_measurement], or each tracker's
noise keys and mounting in per-tracker mode). It initialises from the first
tracker sample with a zero bias estimate. When [filter.estimate] estimates or
considers a calibration source (gyro scale factor, misalignment, tracker
bias), it flies the extended MEKF of the Monte Carlo with those states, with
the same start-up, gate and re-initialisation. Gyro and tracker rows are merged by
time (gyro first on equal times). Tracker rows before the first gyro sample
are not used.

Gyro CSV (the average body rate over the gyro period that ends at time_s,
body axes):

  time_s,wx_rad_per_s,wy_rad_per_s,wz_rad_per_s
  0.25,0.0000012,-0.0010640,0.0000008

Tracker CSV (tracker: \"fused\" when filter.measurement = \"fused\", else a
tracker name of the scenario; the quaternion is q_eci_from_tracker, which for
\"fused\" is the body attitude q_eci_from_body; Hamilton, scalar first):

  time_s,tracker,qw,qx,qy,qz
  0.5,fused,0.7071,0.0,0.7071,0.0

Lines starting with # are comments. Timestamps must increase strictly within
each file; quaternions must have unit norm within 1e-3 (they are then
normalised); a gyro rate above filter.max_rate_deg_per_s (default 10) is
refused. Both files are streamed, so their length does not bound memory.

A tracker sample whose residual lies more than filter.innovation_gate_sigma
(default 8) from its predicted covariance (Mahalanobis distance) is rejected
and counted; the first rejected line numbers are reported. When the gate
rejects all of a channel's samples for 3 consecutive update windows (the
estimate has left the data), the filter re-initialises its attitude from that
channel's next sample, as at start-up, and reports it with the rejections.

Output, estimate.csv: one row per update epoch (window end), the state after
the update; q = q_eci_from_body estimate, scalar first; 3-sigma from the
filter's covariance; channels_used names the channels that updated (joined
by +), or none when the window had no usable samples and only propagated;
rejected_samples counts the window's tracker samples the gate rejected:

  time_s,qw,qx,qy,qz,bias_x_deg_per_hr,bias_y_deg_per_hr,bias_z_deg_per_hr,
  attitude_roll_3sigma_arcsec,attitude_pitch_3sigma_arcsec,
  attitude_yaw_3sigma_arcsec,bias_x_3sigma_deg_per_hr,
  bias_y_3sigma_deg_per_hr,bias_z_3sigma_deg_per_hr,channels_used,
  rejected_samples

then, per carried calibration state, its estimate and 3-sigma in ppm (scale
factors) or arcsec (misalignments, tracker biases), e.g.
gyro_scale_factor_x_ppm,gyro_scale_factor_x_3sigma_ppm.

Without --out the CSV goes to stdout; with --out DIR it is written to
DIR/estimate.csv and a one-line summary of the final estimate and the
rejected samples is printed (without --out, rejections are noted on stderr).
Bad input (unreadable files, malformed rows, unknown tracker names, a
non-unit quaternion, an implausible rate) exits with code 2 naming the file and line, and nothing
is written.

Example: adkit filter --gyro examples/filter/gyro.csv \\
  --tracker examples/filter/tracker.csv \\
  --scenario examples/filter/scenario.toml --out filter-out";

#[derive(Debug, Args)]
struct FilterArgs {
    /// Gyro CSV: time_s,wx_rad_per_s,wy_rad_per_s,wz_rad_per_s.
    #[arg(long, value_name = "G.csv")]
    gyro: PathBuf,
    /// Tracker CSV: time_s,tracker,qw,qx,qy,qz (tracker = fused or a tracker name).
    #[arg(long, value_name = "T.csv")]
    tracker: PathBuf,
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Write DIR/estimate.csv and print a one-line summary instead of the CSV.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// With --out: replace a folder holding files adkit did not write there.
    #[arg(long, requires = "out")]
    force: bool,
}

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
struct MonteCarloArgs {
    #[command(subcommand)]
    merge: Option<MonteCarloCommand>,
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Number of runs (default: montecarlo.runs of the scenario).
    #[arg(long)]
    runs: Option<u32>,
    /// Campaign seed (default: montecarlo.seed). Run i uses a stream derived
    /// from (seed, i) only.
    #[arg(long)]
    seed: Option<u64>,
    /// Run only slice K of N (runs i with i mod N = K); needs --out.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// JSON to stdout.
    #[arg(long)]
    json: bool,
    /// Write stats.json (mergeable), CSV, figures and JSON into this folder.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// With --out: replace a folder holding files adkit did not write there.
    #[arg(long, requires = "out")]
    force: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(Debug, Subcommand)]
enum MonteCarloCommand {
    /// Combine shard folders into the result of one run of all the runs.
    Merge {
        /// Shard folders written by `adkit montecarlo --shard K/N --out DIR`.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// JSON to stdout.
        #[arg(long)]
        json: bool,
        /// Write the merged statistics, CSV, figures and JSON here.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// With --out: replace a folder holding files adkit did not write there.
        #[arg(long, requires = "out")]
        force: bool,
        /// No messages.
        #[arg(long)]
        quiet: bool,
    },
}

#[derive(Debug, Args)]
struct PlacementArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Spacing of the coarse search (optimise) or of the azimuth/elevation
    /// grid (grid), deg.
    #[arg(long, default_value_t = 5.0)]
    grid_deg: f64,
    /// How many of the best placements (grid) or candidate sets (optimise) to list.
    #[arg(long, default_value_t = 10)]
    top: usize,
    /// Search method.
    #[arg(long, value_enum, default_value_t = PlacementMethod::Optimise)]
    method: PlacementMethod,
    /// JSON to stdout.
    #[arg(long)]
    json: bool,
    /// Write placement.json, placement_candidates.csv and the sky maps here.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// With --out: replace a folder holding files adkit did not write there.
    #[arg(long, requires = "out")]
    force: bool,
}

/// `adkit placement --method`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum PlacementMethod {
    /// All heads together: coarse Fibonacci search, then Nelder-Mead.
    Optimise,
    /// The single-boresight grid search, ranked by its worst margin.
    Grid,
}

#[derive(Debug, Args)]
struct ReportArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Output folder; written atomically.
    #[arg(long, value_name = "DIR", default_value = "adkit-report")]
    out: PathBuf,
    /// Replace an output folder holding files adkit did not write there.
    #[arg(long)]
    force: bool,
    /// Monte Carlo runs (default: the scenario's montecarlo.runs); 0 skips the check.
    #[arg(long)]
    runs: Option<u32>,
    /// No progress bars or messages on stderr (errors still go there).
    #[arg(long)]
    quiet: bool,
}

#[derive(Debug, Args)]
struct EphemArgs {
    /// Epoch, ISO 8601: 2026-03-20T12:00:00 UTC, 2026-03-20T12:00:00Z or 2026-03-20.
    #[arg(long)]
    epoch: String,
    /// Step between samples: seconds, or with a unit: 90s, 10min, 6h, 1d
    /// (default 1h; only with --count above 1).
    #[arg(long)]
    step: Option<String>,
    /// Number of samples.
    #[arg(long, default_value_t = 1)]
    count: usize,
    /// JSON to stdout: one object {epoch, sun_eci, moon_eci, ...} for one
    /// sample, an array of them for several.
    #[arg(long)]
    json: bool,
}

/// Parses a duration such as `90`, `90s`, `10min`, `6h`, `1d` to seconds.
fn parse_duration_s(s: &str) -> Result<f64, InputError> {
    let t = s.trim();
    let (num, scale) = [
        ("min", adkit::units::S_PER_MIN),
        ("ms", 1e-3),
        ("s", 1.0),
        ("h", adkit::units::S_PER_HOUR),
        ("d", adkit::constants::S_PER_DAY),
    ]
    .iter()
    .find_map(|(u, k)| t.strip_suffix(u).map(|n| (n, *k)))
    .unwrap_or((t, 1.0));
    let v: f64 = num.trim().parse().map_err(|_| {
        InputError(format!(
            "--step {s}: not a duration (use seconds, or 90s, 10min, 6h, 1d)"
        ))
    })?;
    if !v.is_finite() || v <= 0.0 {
        return Err(InputError(format!("--step {s}: must be greater than zero")));
    }
    Ok(v * scale)
}

#[derive(Debug, Args)]
struct MissionArgs {
    #[command(flatten)]
    analysis: AnalysisArgs,
    /// Also run this many Monte Carlo runs through the worst real outage
    /// (with the timeline's outages) and check the covariance there.
    #[arg(long, default_value_t = 0)]
    runs: u32,
}

#[derive(Debug, Args)]
struct CovarianceArgs {
    #[command(flatten)]
    analysis: AnalysisArgs,
    /// Step the whole run's transient, as `adkit report` does: the CSV then
    /// holds every epoch of the run (the figures still show the last
    /// covariance.series_orbits orbits).
    #[arg(long)]
    full_transient: bool,
}

/// Arguments shared by the analysis commands.
#[derive(Debug, Args)]
struct AnalysisArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Write the results as JSON to stdout instead of tables.
    #[arg(long)]
    json: bool,
    /// Write time-series CSV, figures (SVG and PNG) and JSON into this folder.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// With --out: replace a folder holding files adkit did not write there.
    #[arg(long, requires = "out")]
    force: bool,
}

#[derive(Debug, Subcommand)]
enum ScenarioCommand {
    /// Print the resolved scenario (the embedded default unless --scenario)
    /// as a commented TOML file that can be saved and edited: the file with
    /// the overrides applied and every key left to its default added with
    /// its value (marked "# default"). It loads back to the same scenario.
    Show(ScenarioArgs),
    /// Validate a scenario file; prints a summary or the first error.
    Check {
        /// The scenario file to check.
        file: PathBuf,
        /// Override a scenario key, e.g. --set orbit.altitude_km=700 (repeatable).
        #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
        set: Vec<String>,
    },
}

/// Scenario selection shared by every analysis command.
#[derive(Debug, Args)]
pub struct ScenarioArgs {
    /// Scenario TOML file (default: the embedded paper scenario).
    #[arg(long, value_name = "FILE")]
    pub(crate) scenario: Option<PathBuf>,
    /// Override a scenario key, e.g. --set orbit.altitude_km=700 or
    /// --set trackers.ST1.sun_keepout_deg=35 (repeatable).
    #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
    pub(crate) set: Vec<String>,
}

#[derive(Debug, Args)]
struct KeepoutArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Write the results as JSON to stdout instead of tables.
    #[arg(long)]
    json: bool,
    /// Write CSV time series of every angle and the sun-angle figure (SVG
    /// and PNG) into this folder; with --start/--end, timeline.json,
    /// outages.csv (every dated outage), dated_series.csv (angles, margins,
    /// beta angle and trackers available, sampled) and the dated figures.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// With --out: replace a folder holding files adkit did not write there.
    #[arg(long, requires = "out")]
    force: bool,
    /// Scan a dated mission from this epoch instead (real Sun, Moon and
    /// orbit; sets mission.start), e.g. 2026-01-01T00:00:00 UTC.
    #[arg(long, value_name = "EPOCH", requires = "end")]
    start: Option<String>,
    /// End of the dated scan (with --start).
    #[arg(long, value_name = "EPOCH", requires = "start")]
    end: Option<String>,
    /// Longest event-search step of the dated scan, s (sets mission.step_s; steps are bounded by the angles' rates). Only with --start/--end.
    #[arg(long, value_name = "S")]
    step: Option<f64>,
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Scenario(ScenarioCommand::Show(a)) => {
            let loaded = load(a.scenario.as_deref(), &a.set)?;
            print_stdout(&loaded.document)
        }
        Command::Scenario(ScenarioCommand::Check { file, set }) => {
            let loaded = crate::io::load_as("adkit scenario check FILE", Some(&file), &set)?;
            let s = &loaded.scenario;
            // The [sweep]'s keys are resolved against the scenario here, as
            // `adkit sweep` and `adkit report` resolve them before any work.
            if let Some(spec) = &s.sweep {
                let (origin, text) =
                    crate::io::read_scenario_as("adkit scenario check FILE", Some(&file))?;
                let source = adkit::scenario::ScenarioSource::parse(&origin, &text)?;
                adkit::study::sweep::check_keys(&source, &set, spec)?;
            }
            // A schedule is built here too, so that the errors found only
            // when it is flown (a slew that does not fit its gap, a target
            // below the horizon, an unreadable AEM file) show at check time.
            let schedule = match s.mission.as_ref().and_then(|m| m.schedule.as_ref()) {
                Some(_) => adkit::study::mission::attitude_schedule(s)?
                    .map(|sch| {
                        format!(
                            ", an attitude schedule of {} segment(s) and {} slew(s)",
                            sch.segment_names().len(),
                            sch.slews().count()
                        )
                    })
                    .unwrap_or_default(),
                None => String::new(),
            };
            print_stdout(&format!(
                "{}: ok: \"{}\": {} tracker(s), {} attitude case(s), {} season(s){schedule}\n",
                file.display(),
                s.name,
                s.trackers.len(),
                s.attitude_cases.len(),
                s.seasons.len()
            ))
        }
        Command::Keepout(a) if a.start.is_some() => {
            let (start, end) = (
                a.start.as_deref().unwrap_or(""),
                a.end.as_deref().unwrap_or(""),
            );
            let e0 =
                adkit::time::parse_epoch(start).map_err(|e| InputError(format!("--start: {e}")))?;
            let e1 =
                adkit::time::parse_epoch(end).map_err(|e| InputError(format!("--end: {e}")))?;
            let days = (e1 - e0).to_seconds() / adkit::constants::S_PER_DAY;
            if days <= 0.0 {
                return Err(InputError(format!(
                    "--start {start} --end {end}: the epoch range is empty or reversed"
                ))
                .into());
            }
            if let Some(step) = a.step {
                if !(step.is_finite() && step > 0.0) {
                    return Err(InputError(format!(
                        "--step {}: the step must be a number of seconds greater than zero",
                        adkit::scenario::format_number(step)
                    ))
                    .into());
                }
            }
            let mut sets = a.scenario.set.clone();
            sets.push(format!("mission.start={start}"));
            sets.push(format!("mission.duration_days={days:?}"));
            if let Some(s) = a.step {
                sets.push(format!("mission.step_s={s:?}"));
            }
            let loaded =
                crate::io::load_with_trackers(a.scenario.scenario.as_deref(), &sets, "keepout")
                    .map_err(|e| {
                        dated_option_error(e, a.scenario.set.len(), &sets, start, end, a.step)
                    })?;
            let sc = &loaded.scenario;
            study_command(
                a.out.as_deref(),
                a.force,
                a.json,
                || {
                    let tl = staged("dated keep-out timeline", || {
                        adkit::study::mission::timeline(sc, None)
                    })?;
                    // The dated series and figures only for --out.
                    let dated = match a.out {
                        Some(_) => Some(staged("dated series", || {
                            adkit::study::mission::dated_outputs(sc, &tl, None)
                        })?),
                        None => None,
                    };
                    Ok((tl, dated))
                },
                |(tl, dated)| {
                    let mut files = adkit_report::mission::timeline_files(sc, tl);
                    if let Some(d) = dated {
                        files.extend(staged("figures", || {
                            adkit_report::mission::dated_files(sc, tl, d)
                        })?);
                    }
                    Ok(files)
                },
                |(tl, _)| adkit_report::mission::timeline_json(sc, tl),
                |(tl, _)| adkit_report::mission::timeline_text(sc, tl),
            )
        }
        Command::Montecarlo(a) => match a.merge {
            Some(MonteCarloCommand::Merge {
                dirs,
                json,
                out,
                force,
                quiet,
            }) => crate::mc::merge_command(&dirs, json, out.as_deref(), force, quiet),
            None => crate::mc::run_command(
                a.scenario.scenario.as_deref(),
                &a.scenario.set,
                a.runs,
                a.seed,
                a.shard.as_deref(),
                a.json,
                a.out.as_deref(),
                a.force,
                a.quiet,
            ),
        },
        Command::Placement(a) => {
            if !(a.grid_deg >= 0.5 && a.grid_deg <= 90.0) {
                return Err(InputError(format!(
                    "--grid-deg {}: allowed 0.5 to 90 deg",
                    adkit::scenario::format_number(a.grid_deg)
                ))
                .into());
            }
            if a.top == 0 {
                return Err(InputError("--top 0: must be at least 1".into()).into());
            }
            if a.top > 100_000 {
                return Err(InputError(format!("--top {}: at most 100000", a.top)).into());
            }
            let loaded = crate::io::load_with_trackers(
                a.scenario.scenario.as_deref(),
                &a.scenario.set,
                "placement",
            )?;
            let sc = &loaded.scenario;
            if a.method == PlacementMethod::Grid {
                check_out(a.out.as_deref(), a.force)?;
                let pb = stage(false, "placement search");
                let best = adkit::study::placement::search(sc, a.grid_deg, a.top);
                pb.finish_and_clear();
                let j = adkit_report::keepout::placement_json(&best);
                if let Some(dir) = &a.out {
                    let f = adkit_report::OutputFile::text("placement.json", json_text(&j)?);
                    write_out_dir(dir, &[f], a.force)?;
                }
                return if a.json {
                    print_stdout(&json_text(&j)?)
                } else {
                    print_stdout(
                        &adkit_report::keepout::placement_table(sc, &best, a.grid_deg).to_text(),
                    )
                };
            }
            let with_maps = a.out.is_some();
            study_command(
                a.out.as_deref(),
                a.force,
                a.json,
                || {
                    staged("whole-set placement", || {
                        Ok::<_, anyhow::Error>(adkit::study::placement::place(
                            sc,
                            adkit::study::placement::Method::Optimise,
                            a.grid_deg,
                            with_maps,
                        ))
                    })
                },
                |p| {
                    staged("sky maps", || {
                        adkit_report::placement::placement_files(sc, p, a.top)
                    })
                },
                |p| adkit_report::placement::set_placement_json(sc, p, a.top),
                |p| adkit_report::placement::set_placement_text(sc, p, a.top),
            )
        }
        Command::Mission(a) => {
            let a_runs = a.runs;
            let a = a.analysis;
            let loaded = crate::io::load_with_trackers(
                a.scenario.scenario.as_deref(),
                &a.scenario.set,
                "mission",
            )?;
            let sc = &loaded.scenario;
            if sc.mission.is_none() {
                return Err(InputError(
                    "the scenario has no [mission] section: add one with start and duration_days"
                        .into(),
                )
                .into());
            }
            if a_runs > 0 {
                crate::mc::check_mission_runs(a_runs)?;
            }
            // The study, the covariance case it is set beside, its JSON
            // (with the Monte Carlo's, when run) and the Monte Carlo's text.
            let analyse = || -> Result<_> {
                let st = staged("dated mission: keep-out timeline and covariance", || {
                    adkit::study::mission::analyse(sc)
                })?;
                let assumed = staged("covariance analysis", || {
                    adkit::study::covariance::assumed_outage_case(sc)
                        .map(|i| adkit::study::covariance::analyse_case(sc, i))
                        .transpose()
                })?;
                let mut j = adkit_report::mission::mission_json(sc, &st, assumed.as_ref());
                let mc_text = if a_runs > 0 {
                    let (mj, mt) = crate::mc::mission_montecarlo(sc, &st, a_runs, a.json)?;
                    j["montecarlo"] = mj;
                    mt
                } else {
                    String::new()
                };
                Ok((st, assumed, j, mc_text))
            };
            study_command(
                a.out.as_deref(),
                a.force,
                a.json,
                analyse,
                |(st, _, j, _)| {
                    let mut files = vec![adkit_report::OutputFile::text(
                        "mission.json",
                        json_text(j)?,
                    )];
                    files.extend(adkit_report::mission::outages_csv(sc, &st.timeline));
                    files.extend(staged("figures", || {
                        adkit_report::mission::dated_files(sc, &st.timeline, &st.dated)
                    })?);
                    // The covariance through the worst real outage: its CSV,
                    // Figures 4-5 and covariance.json (the schema of
                    // `adkit covariance --out`, with the final run's error
                    // budget; its peaks are mission.json's `real_outages`).
                    files.extend(adkit_report::covariance::covariance_files(
                        sc,
                        std::slice::from_ref(&st.covariance_real),
                    )?);
                    // The flown truth attitude (docs/aem.md).
                    files.push(adkit_report::OutputFile::text(
                        "attitude.aem",
                        staged("attitude.aem", || {
                            adkit::study::mission::flown_attitude_aem(sc, st.covariance_window)
                        })?,
                    ));
                    Ok(files)
                },
                |(_, _, j, _)| j.clone(),
                |(st, assumed, _, mc_text)| {
                    adkit_report::mission::mission_text(sc, st, assumed.as_ref()) + mc_text
                },
            )
        }
        Command::Keepout(a) => {
            if let Some(step) = a.step {
                return Err(InputError(format!(
                    "--step {}: applies only to the dated scan, with --start and --end",
                    adkit::scenario::format_number(step)
                ))
                .into());
            }
            let loaded = crate::io::load_with_trackers(
                a.scenario.scenario.as_deref(),
                &a.scenario.set,
                "keepout",
            )?;
            let sc = &loaded.scenario;
            study_command(
                a.out.as_deref(),
                a.force,
                a.json,
                || {
                    staged("keep-out study", || {
                        Ok::<_, anyhow::Error>(adkit::study::keepout::analyse(sc))
                    })
                },
                |study| {
                    staged("figures", || {
                        adkit_report::keepout::keepout_files(sc, study)
                    })
                },
                |study| adkit_report::keepout::keepout_json(sc, study),
                |study| adkit_report::keepout::keepout_text(sc, study),
            )
        }
        Command::Ephem(a) => {
            let epoch = adkit::time::parse_epoch(&a.epoch)
                .map_err(|e| InputError(format!("--epoch: {e}")))?;
            if a.count > 1_000_000 {
                return Err(
                    InputError(format!("--count {}: at most 1000000 samples", a.count)).into(),
                );
            }
            if a.count == 0 {
                return Err(InputError("--count 0: must be at least 1".into()).into());
            }
            let step = match (&a.step, a.count > 1) {
                (Some(s), true) => parse_duration_s(s)?,
                (None, true) => adkit::units::S_PER_HOUR,
                (Some(s), false) => {
                    return Err(InputError(format!(
                        "--step {}: applies only with --count above 1 (one sample has no step)",
                        adkit::message::show_unquoted(s, 40)
                    ))
                    .into())
                }
                (None, false) => 0.0,
            };
            let epochs: Vec<hifitime::Epoch> = (0..a.count)
                .map(|k| epoch + hifitime::Duration::from_seconds(k as f64 * step))
                .collect();
            for e in [epochs[0], *epochs.last().expect("count >= 1")] {
                adkit::time::check_ephemeris_range(e)
                    .map_err(|err| InputError(format!("--epoch/--step/--count: {err}")))?;
            }
            if a.json {
                print_stdout(
                    &(serde_json::to_string_pretty(&adkit_report::ephem::ephem_json(&epochs))?
                        + "\n"),
                )
            } else {
                print_stdout(&adkit_report::ephem::ephem_text(&epochs))
            }
        }
        Command::Filter(a) => crate::filter_cmd::run(
            &a.gyro,
            &a.tracker,
            a.scenario.scenario.as_deref(),
            &a.scenario.set,
            a.out.as_deref(),
            a.force,
        ),
        Command::Sweep(a) => match a.merge {
            Some(SweepCommand::Merge {
                dirs,
                json,
                out,
                force,
            }) => crate::sweep_cmd::merge_command(&dirs, json, out.as_deref(), force),
            None => crate::sweep_cmd::sweep_command(
                a.spec.as_deref(),
                a.scenario.scenario.as_deref(),
                &a.scenario.set,
                a.shard.as_deref(),
                a.json,
                a.out.as_deref(),
                a.force,
                a.quiet,
            ),
        },
        Command::Gyro(c) => crate::gyro_cmd::run(c),
        Command::Design(a) => crate::sweep_cmd::design_command(
            &a.params,
            a.scenario.scenario.as_deref(),
            &a.scenario.set,
            a.json,
            a.quiet,
        ),
        Command::Report(a) => crate::report::run(
            a.scenario.scenario.as_deref(),
            &a.scenario.set,
            &a.out,
            a.force,
            a.runs,
            a.quiet,
        ),
        Command::Covariance(CovarianceArgs {
            analysis: a,
            full_transient,
        }) => {
            let loaded = load(a.scenario.scenario.as_deref(), &a.scenario.set)?;
            let sc = &loaded.scenario;
            study_command(
                a.out.as_deref(),
                a.force,
                a.json,
                || {
                    staged("covariance analysis", || {
                        if full_transient {
                            adkit::study::covariance::analyse(sc)
                        } else {
                            adkit::study::covariance::analyse_series(sc)
                        }
                    })
                },
                |cases| {
                    staged("figures", || {
                        adkit_report::covariance::covariance_files(sc, cases)
                    })
                },
                |cases| adkit_report::covariance::covariance_json(sc, cases),
                |cases| adkit_report::covariance::covariance_text(sc, cases),
            )
        }
    }
}

/// The shape of the keep-out, covariance and mission commands: check the
/// `--out` folder before any work, run the study, write its files into the
/// folder (when one is given), then print its JSON or its text.
pub(crate) fn study_command<S>(
    out: Option<&Path>,
    force: bool,
    json: bool,
    analyse: impl FnOnce() -> Result<S>,
    files: impl FnOnce(&S) -> Result<Vec<adkit_report::OutputFile>>,
    to_json: impl FnOnce(&S) -> serde_json::Value,
    to_text: impl FnOnce(&S) -> String,
) -> Result<()> {
    check_out(out, force)?;
    let study = analyse()?;
    if let Some(dir) = out {
        let files = files(&study)?;
        write_out_dir(dir, &files, force)?;
    }
    if json {
        print_stdout(&json_text(&to_json(&study))?)
    } else {
        print_stdout(&to_text(&study))
    }
}

/// `f` under a spinner labelled `label` (cleared when it ends).
pub(crate) fn staged<T, E>(label: &str, f: impl FnOnce() -> Result<T, E>) -> Result<T>
where
    anyhow::Error: From<E>,
{
    let pb = stage(false, label);
    let t = f()?;
    pb.finish_and_clear();
    Ok(t)
}

/// Pretty JSON with a final newline, as every command prints and writes it.
fn json_text(v: &serde_json::Value) -> Result<String> {
    Ok(serde_json::to_string_pretty(v)? + "\n")
}

/// Checks an `--out` folder before any work is done.
pub fn check_out(out: Option<&Path>, force: bool) -> Result<()> {
    match out {
        Some(dir) => check_out_dir(dir, force),
        None => Ok(()),
    }
}

/// An error blamed on one of the `--set`s that `--start`, `--end` and
/// `--step` become (after the user's `n_user` ones) names the option instead.
fn dated_option_error(
    e: anyhow::Error,
    n_user: usize,
    sets: &[String],
    start: &str,
    end: &str,
    step: Option<f64>,
) -> anyhow::Error {
    use adkit::scenario::ScenarioError;
    let Some(ScenarioError::Override { spec, message }) = e.downcast_ref::<ScenarioError>() else {
        return e;
    };
    let options = match sets.iter().position(|s| s == spec) {
        Some(i) if i >= n_user && spec.starts_with("mission.step_s=") => format!(
            "--step {}",
            step.map_or(String::new(), adkit::scenario::format_number)
        ),
        Some(i) if i >= n_user => format!("--start {start} --end {end}"),
        _ => return e,
    };
    InputError(format!("{options}: {message}")).into()
}

/// Writes to stdout, treating a closed pipe as success.
pub fn print_stdout(s: &str) -> Result<()> {
    let mut out = std::io::stdout().lock();
    match out.write_all(s.as_bytes()).and_then(|_| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => Ok(r?),
    }
}
