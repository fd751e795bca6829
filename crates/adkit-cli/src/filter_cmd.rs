//! `adkit filter`: runs the flight-style MEKF over recorded gyro and tracker
//! files and writes the estimate at every update epoch.

use adkit::scenario::format_number as fmt_num;
use std::path::Path;

use adkit::filter::{
    normalise, renormalise_product, small_rotation, Filter, FilterConfig, FilterError, UpdateReport,
};
use adkit::scenario::MeasurementMode;
use adkit_report::filter::{estimate_csv, estimate_files, estimate_summary, EstimateRow, Rejected};
use anyhow::Result;

use crate::cli::print_stdout;
use crate::io::{load, write_out_dir, InputError};
use crate::measurements::{GyroReader, GyroRow, TrackerReader};

/// How many rejected tracker lines are named in the output.
const REJECTED_LINES_SHOWN: usize = 10;

/// One sample of the merged stream.
enum Sample {
    Gyro(GyroRow),
    Tracker {
        line: usize,
        t_s: f64,
        channel: usize,
        q_wxyz: [f64; 4],
    },
}

impl Sample {
    fn t_s(&self) -> f64 {
        match self {
            Sample::Gyro(g) => g.t_s,
            Sample::Tracker { t_s, .. } => *t_s,
        }
    }
}

/// Runs `adkit filter`.
pub fn run(
    gyro_path: &Path,
    tracker_path: &Path,
    scenario: Option<&Path>,
    sets: &[String],
    out: Option<&Path>,
    force: bool,
) -> Result<()> {
    let loaded = load(scenario, sets)?;
    let sc = &loaded.scenario;
    crate::cli::check_out(out, force)?;
    if sc.covariance.cases.is_empty() {
        return Err(InputError(
            "the scenario has no [[covariance.cases]]: the filter is built from case 0".into(),
        )
        .into());
    }
    let setup = adkit::study::covariance::setup(sc, 0);
    let mut config = FilterConfig::from_setup(&setup);
    // Recorded data are gated (an infinite gate still checks the covariance).
    config.innovation_gate_sigma = Some(sc.covariance.innovation_gate_sigma);
    let names: Vec<&str> = setup.channels.iter().map(|c| c.name.as_str()).collect();

    // Both files are streamed and merged by time (gyro first on equal
    // times): memory does not grow with their length.
    let mut gyro = GyroReader::open(gyro_path, sc.covariance.max_rate_rad_per_s)?;
    let mut g_next = gyro.next_row()?;
    let first_gyro_s = g_next.map_or(f64::NAN, |g| g.t_s);
    let mut tracker = TrackerReader::open(tracker_path)?;
    let mut t_next = tracker.next_row()?;
    let first_tracker_s = t_next.as_ref().map_or(f64::NAN, |t| t.t_s);
    let expected_channel = || match sc.covariance.measurement {
        MeasurementMode::Fused => {
            "\"fused\" (the scenario's filter.measurement is \"fused\")".to_string()
        }
        MeasurementMode::PerTracker => format!(
            "a tracker name of the scenario ({}; filter.measurement is \"per-tracker\")",
            names.join(", ")
        ),
    };
    let period = sc.covariance.gyro.sample_period_s;
    let pb = crate::report::stage(false, "filter");
    let mut runner = Runner::new(&config, &names, gyro_path, tracker_path)?;
    let mut last_gyro: Option<GyroRow> = None;
    let mut ignored_early = 0usize;
    loop {
        let take_gyro = match (&g_next, &t_next) {
            (Some(g), Some(t)) => g.t_s <= t.t_s,
            (Some(_), None) => true,
            (None, Some(_)) => false,
            (None, None) => break,
        };
        if take_gyro {
            let g = g_next.take().expect("a gyro row");
            g_next = gyro.next_row()?;
            // Each gyro row is the average rate over the period before it:
            // a gap would be integrated as one long constant-rate step,
            // silently wrong.
            if let Some(p) = last_gyro {
                if g.t_s - p.t_s > 2.5 * period {
                    return Err(InputError(format!(
                        "{}:{}: gap of {:.3} s in the gyro data after time_s = {} (gyro.sample_period_s is {period} s); the filter needs every gyro sample",
                        gyro_path.display(),
                        g.line,
                        g.t_s - p.t_s,
                        p.t_s
                    ))
                    .into());
                }
            }
            last_gyro = Some(g);
            runner.feed(&Sample::Gyro(g), None)?;
        } else {
            let r = t_next.take().expect("a tracker row");
            t_next = tracker.next_row()?;
            // Channels: "fused" in fused mode, tracker names in per-tracker mode.
            let Some(channel) = names.iter().position(|n| *n == r.tracker) else {
                return Err(InputError(format!(
                    "{}:{}: tracker \"{}\" is not a channel of the filter; expected {}",
                    tracker_path.display(),
                    r.line,
                    r.tracker,
                    expected_channel()
                ))
                .into());
            };
            // The filter needs a gyro rate to propagate: tracker samples
            // before the first gyro sample are not used.
            if r.t_s < first_gyro_s {
                ignored_early += 1;
                continue;
            }
            if let (None, Some(g)) = (&g_next, &last_gyro) {
                if r.t_s > g.t_s + 2.5 * period {
                    return Err(InputError(format!(
                        "{}:{}: tracker data run to time_s = {} but the gyro data end at {}; the filter needs gyro samples over the whole span",
                        tracker_path.display(),
                        r.line,
                        r.t_s,
                        g.t_s
                    ))
                    .into());
                }
            }
            let s = Sample::Tracker {
                line: r.line,
                t_s: r.t_s,
                channel,
                q_wxyz: r.q,
            };
            runner.feed(&s, g_next.as_ref())?;
        }
    }
    let run = runner.finish();
    pb.finish_and_clear();
    let run = run?;
    let rows = &run.rows;
    if rows.is_empty() {
        return Err(InputError(format!(
            "no update epoch: the tracker data ({} from {} s) must span at least one update \
             interval ({} s) after the first tracker sample, with gyro data",
            tracker_path.display(),
            fmt_num(first_tracker_s),
            fmt_num(config.update_interval_s)
        ))
        .into());
    }
    if ignored_early > 0 {
        eprintln!(
            "adkit: note: {ignored_early} tracker row(s) before the first gyro sample ({first_gyro_s} s) not used"
        );
    }
    let rejected = Rejected {
        total: run.rejected_total,
        first_lines: run.rejected_lines.clone(),
        gate_sigma: sc.covariance.innovation_gate_sigma,
    };
    match out {
        Some(dir) => {
            write_out_dir(dir, &estimate_files(rows), force)?;
            print_stdout(&format!(
                "wrote {}: {}",
                dir.join(adkit_report::filter::ESTIMATE_FILE).display(),
                estimate_summary(rows, &rejected)
            ))
        }
        None => {
            if rejected.total > 0 {
                eprintln!("adkit: note: {}", rejected.describe());
            }
            print_stdout(&estimate_csv(rows))
        }
    }
}

/// The estimate right after an update, from the filter's state.
fn row_from_state(f: &Filter, r: &UpdateReport, names: &[&str]) -> EstimateRow {
    let q = f.attitude();
    let b = f.bias();
    row(r, [q.w, q.i, q.j, q.k], [b.x, b.y, b.z], f, names)
}

fn row(r: &UpdateReport, q: [f64; 4], b: [f64; 3], f: &Filter, names: &[&str]) -> EstimateRow {
    let p = f.covariance();
    EstimateRow {
        t_s: r.t_s,
        q_eci_from_body: q,
        bias_rad_per_s: b,
        attitude_sigma_rad: std::array::from_fn(|i| p[(i, i)].max(0.0).sqrt()),
        bias_sigma_rad_per_s: std::array::from_fn(|i| p[(i + 3, i + 3)].max(0.0).sqrt()),
        channels_used: names
            .iter()
            .zip(r.used.iter())
            .filter(|(_, u)| **u)
            .map(|(n, _)| n.to_string())
            .collect(),
        rejected_samples: r.rejected.iter().sum(),
    }
}

/// Feeds the merged samples one by one and collects the state at every
/// update epoch.
///
/// A gyro sample's rate is the average over the gyro period that ends at
/// its time, so a tracker sample inside that period is met by feeding the
/// *next* gyro sample's rate up to the tracker time first (the gyro sample
/// split in two; the filter alone would extrapolate with the previous
/// sample's rate and never revisit that stretch, which with jittered
/// tracker times adds unmodelled attitude noise). Only a tracker sample
/// after the last gyro sample is met with the last rate.
///
/// A gyro sample past a window end closes the window itself, with its own
/// rate up to the window end; the state at the epoch is then the update's
/// prior with the correction folded in, and the covariance (which gyro
/// samples do not propagate) is the posterior at the epoch. Windows that
/// end before a tracker sample past the last gyro sample, and all but the
/// last window of a gap in the gyro data, are closed with
/// [`Filter::advance`] at their end.
struct Runner<'a> {
    f: Filter,
    names: &'a [&'a str],
    tol: f64,
    interval: f64,
    gyro_path: &'a Path,
    tracker_path: &'a Path,
    rows: Vec<EstimateRow>,
    rejected_lines: Vec<usize>,
    last_t: Option<f64>,
}

/// What a run produced.
struct FilterRun {
    rows: Vec<EstimateRow>,
    rejected_total: u64,
    rejected_lines: Vec<usize>,
}

impl<'a> Runner<'a> {
    fn new(
        config: &FilterConfig,
        names: &'a [&'a str],
        gyro_path: &'a Path,
        tracker_path: &'a Path,
    ) -> Result<Self> {
        Ok(Self {
            f: Filter::new(config).map_err(|e| InputError(format!("scenario: {e}")))?,
            names,
            tol: config.time_tolerance_s,
            interval: config.update_interval_s,
            gyro_path,
            tracker_path,
            rows: Vec::new(),
            rejected_lines: Vec::new(),
            last_t: None,
        })
    }

    /// Feeds one sample; `next` is, for a tracker sample, the gyro sample
    /// whose period holds it (none after the last one).
    fn feed(&mut self, s: &Sample, next: Option<&GyroRow>) -> Result<()> {
        let t = s.t_s();
        self.last_t = Some(t);
        let (path, line) = match s {
            Sample::Gyro(g) => (self.gyro_path, g.line),
            Sample::Tracker { line, .. } => (self.tracker_path, *line),
        };
        let at = |e: FilterError| -> anyhow::Error {
            filter_error(e, &format!("{}:{line}: at t = {t} s", path.display()))
        };
        let (f, names, interval) = (&mut self.f, self.names, self.interval);
        // The rate that holds up to `t`: this gyro sample's, or for a
        // tracker sample the next gyro sample's (none after the last one).
        let rate = match s {
            Sample::Gyro(g) => Some(g.omega_body),
            Sample::Tracker { .. } => next.map(|g| g.omega_body),
        };
        if f.is_initialised() {
            // Windows not closed by a gyro feed at `t`: all that end before
            // `t` without a rate, all but the last with one (a gyro gap).
            while f.window_end() < t - self.tol
                && !(rate.is_some() && f.window_end() + interval >= t - self.tol)
            {
                let we = f.window_end();
                if let Some(r) = f.advance(we).map_err(at)? {
                    self.rows.push(row_from_state(f, &r, names));
                }
            }
            if let Some(w) = rate {
                if let Some(r) = f.feed_gyro(t, &w.into()).map_err(at)? {
                    let dphi = r.correction.fixed_rows::<3>(0).into_owned();
                    let q = renormalise_product(
                        r.attitude_prior.quaternion() * small_rotation(&dphi).quaternion(),
                    );
                    let b = r.bias_prior + r.correction.fixed_rows::<3>(3);
                    self.rows
                        .push(row(&r, [q.w, q.i, q.j, q.k], [b.x, b.y, b.z], f, names));
                }
            }
        } else if let Sample::Gyro(g) = s {
            // Before the first tracker sample only the rate is kept.
            f.feed_gyro(t, &g.omega_body.into()).map_err(at)?;
        }
        if let Sample::Tracker {
            channel, q_wxyz, ..
        } = s
        {
            // nalgebra's quaternion coordinates are [x, y, z, w].
            let [w, x, y, z] = *q_wxyz;
            let q = normalise([x, y, z, w].into());
            let before = f.rejected_samples();
            if let Some(r) = f.feed_tracker(t, *channel, &q).map_err(at)? {
                // Not reached: the windows before `t` are closed above.
                self.rows.push(row_from_state(f, &r, names));
            }
            if f.rejected_samples() > before && self.rejected_lines.len() < REJECTED_LINES_SHOWN {
                self.rejected_lines.push(line);
            }
        }
        Ok(())
    }

    /// Closes a window that ends exactly at the last sample.
    fn finish(mut self) -> Result<FilterRun> {
        if let Some(last) = self.last_t {
            if let Some(r) = self
                .f
                .advance(last)
                .map_err(|e| filter_error(e, &format!("at t = {last} s")))?
            {
                self.rows.push(row_from_state(&self.f, &r, self.names));
            }
        }
        Ok(FilterRun {
            rows: self.rows,
            rejected_total: self.f.rejected_samples(),
            rejected_lines: self.rejected_lines,
        })
    }
}

/// A filter error, with where it happened: bad data (exit 2), or the
/// filter failing numerically (exit 1).
fn filter_error(e: FilterError, at: &str) -> anyhow::Error {
    match e {
        FilterError::NotPositiveDefinite { .. } => {
            anyhow::anyhow!("filter failed: {at}: {e}")
        }
        _ => InputError(format!("{at}: {e}")).into(),
    }
}
