//! Recorded measurement files for `adkit filter`, read as streams.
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
//! then normalised). A gyro rate above the scenario's
//! `filter.max_rate_deg_per_s` is refused as implausible.
//!
//! The readers hold one line at a time (at most [`MAX_LINE_BYTES`]), so
//! memory does not grow with the file.

use std::fs::File;
use std::io::{BufRead, BufReader, Read};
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
/// The longest line accepted, bytes.
pub const MAX_LINE_BYTES: usize = 4096;

/// The most columns of either file.
const MAX_COLS: usize = 6;

/// A data row: the file's path, the line number and the fields.
type Row<'a> = (&'a str, usize, [&'a str; MAX_COLS]);

/// A measurement CSV read line by line: the header checked, comments and
/// blank lines skipped, each data row split into its fields.
struct CsvLines<R> {
    path: String,
    kind: &'static str,
    header: &'static str,
    n_cols: usize,
    reader: R,
    buf: String,
    line: usize,
    rows: usize,
}

impl<R: BufRead> CsvLines<R> {
    fn new(
        path: &Path,
        kind: &'static str,
        header: &'static str,
        reader: R,
    ) -> Result<Self, InputError> {
        let mut s = Self {
            path: path.display().to_string(),
            kind,
            header,
            n_cols: header.split(',').count(),
            reader,
            buf: String::new(),
            line: 0,
            rows: 0,
        };
        if !s.next_content_line()? {
            return Err(InputError(format!(
                "{}: empty file; expected the header {header}",
                s.path
            )));
        }
        let h = s.buf.trim();
        if h.replace(' ', "") != header {
            return Err(InputError(format!(
                "{}:{}: header is \"{h}\"; expected {header}",
                s.path, s.line
            )));
        }
        Ok(s)
    }

    /// Reads the next line into `buf` (without its line end); false at the end.
    fn next_raw_line(&mut self) -> Result<bool, InputError> {
        self.buf.clear();
        let limit = MAX_LINE_BYTES as u64 + 1;
        let n = (&mut self.reader)
            .take(limit)
            .read_line(&mut self.buf)
            .map_err(|e| {
                if e.kind() == std::io::ErrorKind::InvalidData {
                    InputError(format!("{}:{}: not UTF-8 text", self.path, self.line + 1))
                } else {
                    InputError(format!("cannot read {} file {}: {e}", self.kind, self.path))
                }
            })?;
        if n == 0 {
            return Ok(false);
        }
        self.line += 1;
        if !self.buf.ends_with('\n') && n as u64 == limit {
            return Err(InputError(format!(
                "{}:{}: line longer than {MAX_LINE_BYTES} bytes; expected {} ({})",
                self.path, self.line, self.header, self.kind
            )));
        }
        let end = self.buf.trim_end_matches(['\n', '\r']).len();
        self.buf.truncate(end);
        // A UTF-8 byte-order mark (spreadsheet exports) is not part of the text.
        if self.line == 1 && self.buf.starts_with('\u{feff}') {
            self.buf.drain(..'\u{feff}'.len_utf8());
        }
        Ok(true)
    }

    /// Skips blank and comment lines; false at the end.
    fn next_content_line(&mut self) -> Result<bool, InputError> {
        while self.next_raw_line()? {
            let t = self.buf.trim_start();
            if !t.is_empty() && !t.starts_with('#') {
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// The next data row's path, line number and fields; `None` at the end
    /// (an error if the file held no rows).
    fn next_row(&mut self) -> Result<Option<Row<'_>>, InputError> {
        if !self.next_content_line()? {
            if self.rows == 0 {
                return Err(InputError(format!("{}: no samples", self.path)));
            }
            return Ok(None);
        }
        let mut f = [""; MAX_COLS];
        let mut n = 0;
        for (i, c) in self.buf.split(',').enumerate() {
            if i < MAX_COLS {
                f[i] = c.trim();
            }
            n += 1;
        }
        if n != self.n_cols {
            return Err(InputError(format!(
                "{}:{}: {n} columns; expected {} ({})",
                self.path, self.line, self.n_cols, self.header
            )));
        }
        self.rows += 1;
        Ok(Some((&self.path, self.line, f)))
    }
}

fn num(path: &str, line: usize, col: &str, s: &str) -> Result<f64, InputError> {
    let v: f64 = s
        .parse()
        .map_err(|_| InputError(format!("{path}:{line}: {col} = \"{s}\" is not a number")))?;
    if !v.is_finite() {
        return Err(InputError(format!(
            "{path}:{line}: {col} = {s} is not finite"
        )));
    }
    Ok(v)
}

fn check_time(path: &str, line: usize, t: f64, prev: &mut Option<f64>) -> Result<(), InputError> {
    if let Some(p) = *prev {
        if t <= p {
            return Err(InputError(format!(
                "{path}:{line}: time_s = {} is not after the previous row ({}); timestamps must increase",
                adkit::scenario::format_number(t),
                adkit::scenario::format_number(p)
            )));
        }
    }
    *prev = Some(t);
    Ok(())
}

fn open(path: &Path, kind: &str) -> Result<BufReader<File>, InputError> {
    File::open(path)
        .map(|f| BufReader::with_capacity(64 * 1024, f))
        .map_err(|e| InputError(format!("cannot read {kind} file {}: {e}", path.display())))
}

/// A gyro CSV, row by row.
pub struct GyroReader<R> {
    csv: CsvLines<R>,
    prev: Option<f64>,
    max_rate_rad_per_s: f64,
}

impl GyroReader<BufReader<File>> {
    /// Opens a gyro CSV and checks its header; rates above
    /// `max_rate_rad_per_s` (magnitude) are refused.
    pub fn open(path: &Path, max_rate_rad_per_s: f64) -> Result<Self, InputError> {
        Self::new(path, open(path, "gyro")?, max_rate_rad_per_s)
    }
}

impl<R: BufRead> GyroReader<R> {
    /// A gyro CSV from `reader` (`path` names it in errors).
    pub fn new(path: &Path, reader: R, max_rate_rad_per_s: f64) -> Result<Self, InputError> {
        Ok(Self {
            csv: CsvLines::new(path, "gyro", GYRO_HEADER, reader)?,
            prev: None,
            max_rate_rad_per_s,
        })
    }

    /// The next sample; `None` at the end of the file.
    pub fn next_row(&mut self) -> Result<Option<GyroRow>, InputError> {
        let Some((path, line, f)) = self.csv.next_row()? else {
            return Ok(None);
        };
        let t = num(path, line, "time_s", f[0])?;
        check_time(path, line, t, &mut self.prev)?;
        let w = [
            num(path, line, "wx_rad_per_s", f[1])?,
            num(path, line, "wy_rad_per_s", f[2])?,
            num(path, line, "wz_rad_per_s", f[3])?,
        ];
        let rate = w.iter().map(|x| x * x).sum::<f64>().sqrt();
        if rate > self.max_rate_rad_per_s {
            return Err(InputError(format!(
                "{path}:{line}: rate magnitude {:.6} deg/s ([{}, {}, {}] rad/s) is above \
                 filter.max_rate_deg_per_s = {} deg/s; an implausible gyro sample",
                rate.to_degrees(),
                f[1],
                f[2],
                f[3],
                self.max_rate_rad_per_s.to_degrees()
            )));
        }
        Ok(Some(GyroRow {
            line,
            t_s: t,
            omega_body: w,
        }))
    }
}

/// A tracker CSV, row by row.
pub struct TrackerReader<R> {
    csv: CsvLines<R>,
    prev: Option<f64>,
}

impl TrackerReader<BufReader<File>> {
    /// Opens a tracker CSV and checks its header.
    pub fn open(path: &Path) -> Result<Self, InputError> {
        Self::new(path, open(path, "tracker")?)
    }
}

impl<R: BufRead> TrackerReader<R> {
    /// A tracker CSV from `reader` (`path` names it in errors).
    pub fn new(path: &Path, reader: R) -> Result<Self, InputError> {
        Ok(Self {
            csv: CsvLines::new(path, "tracker", TRACKER_HEADER, reader)?,
            prev: None,
        })
    }

    /// The next sample; `None` at the end of the file.
    pub fn next_row(&mut self) -> Result<Option<TrackerRow>, InputError> {
        let Some((path, line, f)) = self.csv.next_row()? else {
            return Ok(None);
        };
        let t = num(path, line, "time_s", f[0])?;
        check_time(path, line, t, &mut self.prev)?;
        let q = [
            num(path, line, "qw", f[2])?,
            num(path, line, "qx", f[3])?,
            num(path, line, "qy", f[4])?,
            num(path, line, "qz", f[5])?,
        ];
        let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (n - 1.0).abs() > 1e-3 {
            return Err(InputError(format!(
                "{path}:{line}: quaternion norm {n:.6} is not 1 (tolerance 1e-3)"
            )));
        }
        Ok(Some(TrackerRow {
            line,
            t_s: t,
            tracker: f[1].to_string(),
            q: q.map(|x| x / n),
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::Cell;
    use std::rc::Rc;

    /// An endless gyro file generated on the fly, counting the bytes read.
    struct Endless {
        pending: Vec<u8>,
        k: u64,
        read: Rc<Cell<usize>>,
    }

    impl Read for Endless {
        fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
            if self.pending.is_empty() {
                self.k += 1;
                self.pending = if self.k == 1 {
                    format!("\u{feff}# comment\n{GYRO_HEADER}\r\n").into_bytes()
                } else {
                    format!("{},1e-5,-2e-5,3e-5\n", 0.25 * self.k as f64).into_bytes()
                };
            }
            let n = out.len().min(self.pending.len());
            out[..n].copy_from_slice(&self.pending[..n]);
            self.pending.drain(..n);
            self.read.set(self.read.get() + n);
            Ok(n)
        }
    }

    #[test]
    fn gyro_rows_stream_from_a_reader_of_unbounded_length() {
        // A whole-file reader would never return here.
        let read = Rc::new(Cell::new(0));
        let src = Endless {
            pending: Vec::new(),
            k: 0,
            read: read.clone(),
        };
        let mut g =
            GyroReader::new(Path::new("g.csv"), BufReader::with_capacity(1024, src), 1.0).unwrap();
        for k in 2..=1001u64 {
            let r = g.next_row().unwrap().unwrap();
            assert_eq!(r.line, k as usize + 1);
            assert_eq!(r.t_s, 0.25 * k as f64);
            assert_eq!(r.omega_body, [1e-5, -2e-5, 3e-5]);
        }
        // 1000 rows of ~24 bytes were consumed, and at most one buffer more.
        assert!(read.get() < 1000 * 26 + 1024, "{} bytes read", read.get());
    }

    #[test]
    fn readers_refuse_long_lines_implausible_rates_and_empty_files() {
        let text = format!("{GYRO_HEADER}\n0.25,0,0,0\n0.5,{},0,0\n", 0.2);
        let mut g =
            GyroReader::new(Path::new("g.csv"), text.as_bytes(), 10f64.to_radians()).unwrap();
        assert!(g.next_row().unwrap().is_some());
        let e = g.next_row().unwrap_err().0;
        assert!(
            e.starts_with("g.csv:3: rate magnitude 11.459156 deg/s ([0.2, 0, 0] rad/s)")
                && e.contains("filter.max_rate_deg_per_s = 10"),
            "{e}"
        );
        let long = format!("{GYRO_HEADER}\n0.25,{}\n", "0".repeat(MAX_LINE_BYTES));
        let mut g = GyroReader::new(Path::new("g.csv"), long.as_bytes(), 1.0).unwrap();
        let e = g.next_row().unwrap_err().0;
        assert!(e.starts_with("g.csv:2: line longer than 4096 bytes"), "{e}");
        let only_header = format!("{TRACKER_HEADER}\n# nothing\n");
        let mut t = TrackerReader::new(Path::new("t.csv"), only_header.as_bytes()).unwrap();
        assert_eq!(t.next_row().unwrap_err().0, "t.csv: no samples");
        let bad = b"time_s,tracker,qw,qx,qy,qz\n0.5,fused,1,0,0,\xff\n";
        let mut t = TrackerReader::new(Path::new("t.csv"), &bad[..]).unwrap();
        assert_eq!(t.next_row().unwrap_err().0, "t.csv:2: not UTF-8 text");
    }
}
