//! `adkit filter`: opens the recorded gyro and tracker files, runs the
//! library's filter replay ([`adkit::study::filter`]) over them and writes
//! the estimate at every update epoch.

use std::path::Path;

use adkit::io::measurements::{GyroReader, TrackerReader};
use adkit::study::filter::FilterReplay;
use adkit_report::filter::{estimate_csv, estimate_files, estimate_summary, rejected_text};
use anyhow::Result;

use crate::cli::print_stdout;
use crate::io::write_out_dir;

/// Runs `adkit filter`.
pub fn run(
    gyro_path: &Path,
    tracker_path: &Path,
    scenario: Option<&Path>,
    sets: &[String],
    out: Option<&Path>,
    force: bool,
) -> Result<()> {
    let loaded = crate::io::load_with_trackers(scenario, sets, "filter")?;
    let sc = &loaded.scenario;
    crate::cli::check_out(out, force)?;
    let replay = FilterReplay::new(sc)?;
    // Both files are streamed: memory does not grow with their length.
    let gyro = GyroReader::open(gyro_path, sc.covariance.max_rate_rad_per_s)?;
    let tracker = TrackerReader::open(tracker_path)?;
    let pb = crate::report::stage(false, "filter");
    let run = replay.run(
        gyro,
        tracker,
        &gyro_path.display().to_string(),
        &tracker_path.display().to_string(),
    );
    pb.finish_and_clear();
    let run = run?;
    if run.ignored_early > 0 {
        eprintln!(
            "adkit: note: {} tracker row(s) before the first gyro sample ({} s) not used",
            run.ignored_early, run.first_gyro_s
        );
    }
    let rows = &run.rows;
    match out {
        Some(dir) => {
            write_out_dir(dir, &estimate_files(rows, &run.carried_states), force)?;
            print_stdout(&format!(
                "wrote {}: {}",
                dir.join(adkit_report::filter::ESTIMATE_FILE).display(),
                estimate_summary(rows, &run.rejected, &run.carried_states)
            ))
        }
        None => {
            if run.rejected.total > 0 {
                eprintln!("adkit: note: {}", rejected_text(&run.rejected));
            }
            print_stdout(&estimate_csv(rows, &run.carried_states))
        }
    }
}
