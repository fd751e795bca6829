//! Recorded measurement files for `adkit filter`.
//!
//! Gyro CSV (one row per gyro sample; the rate is the average body rate
//! over the period that ends at `time_s`, body axes):
//!
//! ```text
//! time_s,wx_rad_per_s,wy_rad_per_s,wz_rad_per_s
//! 0.25,0.0000012,-0.0010640,0.0000008
//! ```
//!
//! Tracker CSV (one row per tracker attitude; `tracker` is a tracker name of
//! the scenario, or `fused` for a body attitude; the quaternion is
//! `q_eci_from_tracker`, Hamilton, scalar first):
//!
//! ```text
//! time_s,tracker,qw,qx,qy,qz
//! 0.5,fused,0.7071,0.0,0.7071,0.0
//! ```
//!
//! Lines starting with `#` are comments. Timestamps must increase strictly
//! within each file. Quaternions must have unit norm within 1e-3 (they are
//! then normalised).

use std::path::Path;

use crate::io::InputError;

/// One gyro sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroRow {
    /// Line number in the file (1-based).
    pub line: usize,
    /// Time, s.
    pub t_s: f64,
    /// Average body rate over the preceding period, rad/s.
    pub omega_body: [f64; 3],
}

/// One tracker sample.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerRow {
    /// Line number in the file (1-based).
    pub line: usize,
    /// Time, s.
    pub t_s: f64,
    /// Tracker name or `fused`.
    pub tracker: String,
    /// `q_eci_from_tracker`, `[w, x, y, z]`, normalised.
    pub q: [f64; 4],
}

/// Header of the gyro file.
pub const GYRO_HEADER: &str = "time_s,wx_rad_per_s,wy_rad_per_s,wz_rad_per_s";
/// Header of the tracker file.
pub const TRACKER_HEADER: &str = "time_s,tracker,qw,qx,qy,qz";

fn rows<'a>(
    path: &Path,
    text: &'a str,
    header: &str,
) -> Result<Vec<(usize, Vec<&'a str>)>, InputError> {
    // A UTF-8 byte-order mark (spreadsheet exports) is not part of the header.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let (hl, h) = lines.next().ok_or_else(|| {
        InputError(format!(
            "{}: empty file; expected the header {header}",
            path.display()
        ))
    })?;
    if h.trim().replace(' ', "") != header {
        return Err(InputError(format!(
            "{}:{}: header is \"{}\"; expected {header}",
            path.display(),
            hl + 1,
            h.trim()
        )));
    }
    let n = header.split(',').count();
    let mut out = Vec::new();
    for (i, l) in lines {
        let f: Vec<&str> = l.split(',').map(str::trim).collect();
        if f.len() != n {
            return Err(InputError(format!(
                "{}:{}: {} columns; expected {n} ({header})",
                path.display(),
                i + 1,
                f.len()
            )));
        }
        out.push((i + 1, f));
    }
    Ok(out)
}

fn num(path: &Path, line: usize, col: &str, s: &str) -> Result<f64, InputError> {
    let v: f64 = s.parse().map_err(|_| {
        InputError(format!(
            "{}:{line}: {col} = \"{s}\" is not a number",
            path.display()
        ))
    })?;
    if !v.is_finite() {
        return Err(InputError(format!(
            "{}:{line}: {col} = {s} is not finite",
            path.display()
        )));
    }
    Ok(v)
}

fn check_time(path: &Path, line: usize, t: f64, prev: &mut Option<f64>) -> Result<(), InputError> {
    if let Some(p) = *prev {
        if t <= p {
            return Err(InputError(format!(
                "{}:{line}: time_s = {} is not after the previous row ({}); timestamps must increase",
                path.display(),
                adkit::scenario::format_number(t),
                adkit::scenario::format_number(p)
            )));
        }
    }
    *prev = Some(t);
    Ok(())
}

/// Reads a gyro CSV.
pub fn read_gyro(path: &Path) -> Result<Vec<GyroRow>, InputError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| InputError(format!("cannot read gyro file {}: {e}", path.display())))?;
    let mut prev = None;
    let mut out = Vec::new();
    for (line, f) in rows(path, &text, GYRO_HEADER)? {
        let t = num(path, line, "time_s", f[0])?;
        check_time(path, line, t, &mut prev)?;
        out.push(GyroRow {
            line,
            t_s: t,
            omega_body: [
                num(path, line, "wx_rad_per_s", f[1])?,
                num(path, line, "wy_rad_per_s", f[2])?,
                num(path, line, "wz_rad_per_s", f[3])?,
            ],
        });
    }
    if out.is_empty() {
        return Err(InputError(format!("{}: no samples", path.display())));
    }
    Ok(out)
}

/// Reads a tracker CSV.
pub fn read_tracker(path: &Path) -> Result<Vec<TrackerRow>, InputError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| InputError(format!("cannot read tracker file {}: {e}", path.display())))?;
    let mut prev = None;
    let mut out = Vec::new();
    for (line, f) in rows(path, &text, TRACKER_HEADER)? {
        let t = num(path, line, "time_s", f[0])?;
        check_time(path, line, t, &mut prev)?;
        let q = [
            num(path, line, "qw", f[2])?,
            num(path, line, "qx", f[3])?,
            num(path, line, "qy", f[4])?,
            num(path, line, "qz", f[5])?,
        ];
        let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (n - 1.0).abs() > 1e-3 {
            return Err(InputError(format!(
                "{}:{line}: quaternion norm {n:.6} is not 1 (tolerance 1e-3)",
                path.display()
            )));
        }
        out.push(TrackerRow {
            line,
            t_s: t,
            tracker: f[1].to_string(),
            q: q.map(|x| x / n),
        });
    }
    if out.is_empty() {
        return Err(InputError(format!("{}: no samples", path.display())));
    }
    Ok(out)
}
