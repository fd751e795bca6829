//! `adkit filter`: runs the flight-style MEKF over recorded gyro and tracker
//! files and writes the estimate at every update epoch.

use adkit::scenario::format_number as fmt_num;
use std::path::Path;

use adkit::filter::{
    normalise, renormalise_product, small_rotation, Filter, FilterConfig, FilterError, UpdateReport,
};
use adkit::scenario::MeasurementMode;
use adkit_report::filter::{estimate_csv, estimate_files, estimate_summary, EstimateRow};
use anyhow::Result;

use crate::cli::print_stdout;
use crate::io::{load, write_out_dir, InputError};
use crate::measurements::{read_gyro, read_tracker, GyroRow};

/// One sample of the merged stream.
enum Sample<'a> {
    Gyro(&'a GyroRow),
    Tracker {
        line: usize,
        t_s: f64,
        channel: usize,
        q_wxyz: [f64; 4],
    },
}

impl Sample<'_> {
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
    let setup = sc.covariance_setup(0);
    let config = FilterConfig::from_setup(&setup);
    let names: Vec<&str> = setup.channels.iter().map(|c| c.name.as_str()).collect();

    let gyro = read_gyro(gyro_path)?;
    let tracker = read_tracker(tracker_path)?;
    // Each gyro row is the average rate over the period before it: a gap
    // would be integrated as one long constant-rate step, silently wrong.
    let period = sc.covariance.gyro.sample_period_s;
    if let Some(w) = gyro.windows(2).find(|w| w[1].t_s - w[0].t_s > 2.5 * period) {
        return Err(InputError(format!(
            "{}:{}: gap of {} s in the gyro data after time_s = {} (gyro.sample_period_s is {period} s); the filter needs every gyro sample",
            gyro_path.display(),
            w[1].line,
            fmt_num(w[1].t_s - w[0].t_s),
            fmt_num(w[0].t_s)
        ))
        .into());
    }
    if let (Some(g), Some(t)) = (gyro.last(), tracker.last()) {
        if t.t_s > g.t_s + 2.5 * period {
            return Err(InputError(format!(
                "{}:{}: tracker data run to time_s = {} but the gyro data end at {}; the filter needs gyro samples over the whole span",
                tracker_path.display(),
                t.line,
                fmt_num(t.t_s),
                fmt_num(g.t_s)
            ))
            .into());
        }
    }

    // Channels: "fused" in fused mode, tracker names in per-tracker mode.
    let mut samples: Vec<Sample> = Vec::with_capacity(gyro.len() + tracker.len());
    samples.extend(gyro.iter().map(Sample::Gyro));
    let first_gyro_s = gyro[0].t_s;
    let mut ignored_early = 0usize;
    for r in &tracker {
        let Some(channel) = names.iter().position(|n| *n == r.tracker) else {
            let expected = match sc.covariance.measurement {
                MeasurementMode::Fused => {
                    "\"fused\" (the scenario's filter.measurement is \"fused\")".to_string()
                }
                MeasurementMode::PerTracker => format!(
                    "a tracker name of the scenario ({}; filter.measurement is \"per-tracker\")",
                    names.join(", ")
                ),
            };
            return Err(InputError(format!(
                "{}:{}: tracker \"{}\" is not a channel of the filter; expected {expected}",
                tracker_path.display(),
                r.line,
                r.tracker
            ))
            .into());
        };
        // The filter needs a gyro rate to propagate: tracker samples before
        // the first gyro sample are not used.
        if r.t_s < first_gyro_s {
            ignored_early += 1;
            continue;
        }
        samples.push(Sample::Tracker {
            line: r.line,
            t_s: r.t_s,
            channel,
            q_wxyz: r.q,
        });
    }
    // Stable sort: each file is already in time order, gyro rows come
    // first, so on equal times the gyro sample is fed first.
    samples.sort_by(|a, b| a.t_s().total_cmp(&b.t_s()));

    let pb = crate::report::stage(false, "filter");
    let rows = run_filter(&config, &names, &samples, gyro_path, tracker_path);
    pb.finish_and_clear();
    let rows = rows?;
    if rows.is_empty() {
        return Err(InputError(format!(
            "no update epoch: the tracker data ({} from {} s) must span at least one update \
             interval ({} s) after the first tracker sample, with gyro data",
            tracker_path.display(),
            fmt_num(tracker[0].t_s),
            fmt_num(config.update_interval_s)
        ))
        .into());
    }
    if ignored_early > 0 {
        eprintln!(
            "adkit: note: {ignored_early} tracker row(s) before the first gyro sample ({first_gyro_s} s) not used"
        );
    }
    match out {
        Some(dir) => {
            write_out_dir(dir, &estimate_files(&rows), force)?;
            print_stdout(&format!(
                "wrote {}: {}",
                dir.join(adkit_report::filter::ESTIMATE_FILE).display(),
                estimate_summary(&rows)
            ))
        }
        None => print_stdout(&estimate_csv(&rows)),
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
    }
}

/// Feeds the merged samples and collects the state at every update epoch.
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
fn run_filter(
    config: &FilterConfig,
    names: &[&str],
    samples: &[Sample],
    gyro_path: &Path,
    tracker_path: &Path,
) -> Result<Vec<EstimateRow>> {
    let mut f = Filter::new(config).map_err(|e| InputError(format!("scenario: {e}")))?;
    let tol = config.time_tolerance_s;
    let interval = config.update_interval_s;
    // The next gyro sample after each sample (for a tracker sample: the one
    // whose period holds it).
    let mut next_gyro: Vec<Option<&GyroRow>> = vec![None; samples.len()];
    let mut next = None;
    for (i, s) in samples.iter().enumerate().rev() {
        next_gyro[i] = next;
        if let Sample::Gyro(g) = s {
            next = Some(*g);
        }
    }
    let mut rows = Vec::new();
    for (s, next) in samples.iter().zip(next_gyro) {
        let t = s.t_s();
        let at = |e: FilterError| -> anyhow::Error {
            let (path, line) = match s {
                Sample::Gyro(g) => (gyro_path, g.line),
                Sample::Tracker { line, .. } => (tracker_path, *line),
            };
            filter_error(e, &format!("{}:{line}: at t = {t} s", path.display()))
        };
        // The rate that holds up to `t`: this gyro sample's, or for a
        // tracker sample the next gyro sample's (none after the last one).
        let rate = match s {
            Sample::Gyro(g) => Some(g.omega_body),
            Sample::Tracker { .. } => next.map(|g| g.omega_body),
        };
        if f.is_initialised() {
            // Windows not closed by a gyro feed at `t`: all that end before
            // `t` without a rate, all but the last with one (a gyro gap).
            while f.window_end() < t - tol
                && !(rate.is_some() && f.window_end() + interval >= t - tol)
            {
                let we = f.window_end();
                if let Some(r) = f.advance(we).map_err(at)? {
                    rows.push(row_from_state(&f, &r, names));
                }
            }
            if let Some(w) = rate {
                if let Some(r) = f.feed_gyro(t, &w.into()).map_err(at)? {
                    let dphi = r.correction.fixed_rows::<3>(0).into_owned();
                    let q = renormalise_product(
                        r.attitude_prior.quaternion() * small_rotation(&dphi).quaternion(),
                    );
                    let b = r.bias_prior + r.correction.fixed_rows::<3>(3);
                    rows.push(row(&r, [q.w, q.i, q.j, q.k], [b.x, b.y, b.z], &f, names));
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
            if let Some(r) = f.feed_tracker(t, *channel, &q).map_err(at)? {
                // Not reached: the windows before `t` are closed above.
                rows.push(row_from_state(&f, &r, names));
            }
        }
    }
    // A window that ends exactly at the last sample.
    if let Some(last) = samples.last() {
        if let Some(r) = f
            .advance(last.t_s())
            .map_err(|e| filter_error(e, &format!("at t = {} s", last.t_s())))?
        {
            rows.push(row_from_state(&f, &r, names));
        }
    }
    Ok(rows)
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
