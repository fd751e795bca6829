//! Recorded gyro and star-tracker measurement files, read as streams (the
//! input of [`crate::study::filter`] and `adkit filter`).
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
//! memory does not grow with the file. Each reader is an iterator of rows;
//! opening one reads its header and its first row, so an unreadable or
//! empty file is refused at once.
//!
//! ```
//! use adkit::io::measurements::{GyroReader, TrackerReader};
//! use std::path::Path;
//! let gyro = "time_s,wx_rad_per_s,wy_rad_per_s,wz_rad_per_s\n0.25,0,-0.001,0\n0.5,0,-0.001,0\n";
//! let rows: Vec<_> = GyroReader::new(Path::new("g.csv"), gyro.as_bytes(), 0.1)
//!     .unwrap()
//!     .collect::<Result<_, _>>()
//!     .unwrap();
//! assert_eq!(rows[1].t_s, 0.5);
//! let bad = "time_s,tracker,qw,qx,qy,qz\n0.5,fused,2,0,0,0\n";
//! let e = TrackerReader::new(Path::new("t.csv"), bad.as_bytes()).err().unwrap();
//! assert_eq!(e.to_string(), "t.csv:2: quaternion norm 2.000000 is not 1 (tolerance 1e-3)");
//! ```

use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use crate::scenario::format_number;

/// Everything that can be wrong with a measurement file. Each message is
/// one line and names the file (and the line, when there is one).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeasurementError {
    /// The file cannot be opened or read.
    #[error("cannot read {kind} file {path}: {reason}")]
    Read {
        /// `gyro` or `tracker`.
        kind: &'static str,
        /// The file.
        path: String,
        /// What the system said.
        reason: String,
    },
    /// A line is not UTF-8.
    #[error("{path}:{line}: not UTF-8 text")]
    NotUtf8 {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
    },
    /// The file holds no header.
    #[error("{path}: empty file; expected the header {header}")]
    Empty {
        /// The file.
        path: String,
        /// The expected header.
        header: &'static str,
    },
    /// The header is not the expected one.
    #[error("{path}:{line}: header is \"{found}\"; expected {header}")]
    Header {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// The header found.
        found: String,
        /// The expected header.
        header: &'static str,
    },
    /// A line is longer than [`MAX_LINE_BYTES`].
    #[error("{path}:{line}: line longer than {MAX_LINE_BYTES} bytes; expected {header} ({kind})")]
    LineTooLong {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// The expected header.
        header: &'static str,
        /// `gyro` or `tracker`.
        kind: &'static str,
    },
    /// The file holds a header but no data rows.
    #[error("{path}: no samples")]
    NoSamples {
        /// The file.
        path: String,
    },
    /// A row has the wrong number of columns.
    #[error("{path}:{line}: {found} columns; expected {expected} ({header})")]
    Columns {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// Columns found.
        found: usize,
        /// Columns expected.
        expected: usize,
        /// The expected header.
        header: &'static str,
    },
    /// A field is not a number.
    #[error("{path}:{line}: {column} = \"{text}\" is not a number")]
    NotANumber {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// The column name.
        column: &'static str,
        /// The field as written.
        text: String,
    },
    /// A field is infinite or NaN.
    #[error("{path}:{line}: {column} = {text} is not finite")]
    NotFinite {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// The column name.
        column: &'static str,
        /// The field as written.
        text: String,
    },
    /// A timestamp is not after the previous row's.
    #[error(
        "{path}:{line}: time_s = {} is not after the previous row ({}); timestamps must increase",
        format_number(*t_s),
        format_number(*previous_s)
    )]
    TimeNotIncreasing {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// The row's time, s.
        t_s: f64,
        /// The previous row's time, s.
        previous_s: f64,
    },
    /// A gyro rate above the plausible maximum.
    #[error(
        "{path}:{line}: rate magnitude {:.6} deg/s ([{}, {}, {}] rad/s) is above \
         filter.max_rate_deg_per_s = {} deg/s; an implausible gyro sample",
        rate_rad_per_s.to_degrees(),
        fields[0],
        fields[1],
        fields[2],
        max_rad_per_s.to_degrees()
    )]
    ImplausibleRate {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// The rate magnitude, rad/s.
        rate_rad_per_s: f64,
        /// The three rate fields as written.
        fields: [String; 3],
        /// The largest plausible rate, rad/s.
        max_rad_per_s: f64,
    },
    /// A quaternion whose norm is not 1 within 1e-3.
    #[error("{path}:{line}: quaternion norm {norm:.6} is not 1 (tolerance 1e-3)")]
    NonUnitQuaternion {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// Its norm.
        norm: f64,
    },
}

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
    ) -> Result<Self, MeasurementError> {
        let mut s = Self {
            path: crate::message::show_path(path),
            kind,
            header,
            n_cols: header.split(',').count(),
            reader,
            buf: String::new(),
            line: 0,
            rows: 0,
        };
        if !s.next_content_line()? {
            return Err(MeasurementError::Empty {
                path: s.path,
                header,
            });
        }
        let h = s.buf.trim();
        // Blanks around the names (spaces or tabs) are not part of them.
        let names: String = h.chars().filter(|c| !c.is_whitespace()).collect();
        if names != header {
            return Err(MeasurementError::Header {
                found: crate::message::show_unquoted(h, 120),
                path: s.path,
                line: s.line,
                header,
            });
        }
        Ok(s)
    }

    /// Reads the next line into `buf` (without its line end); false at the end.
    fn next_raw_line(&mut self) -> Result<bool, MeasurementError> {
        self.buf.clear();
        let limit = MAX_LINE_BYTES as u64 + 1;
        let n = (&mut self.reader)
            .take(limit)
            .read_line(&mut self.buf)
            .map_err(|e| {
                if e.kind() == std::io::ErrorKind::InvalidData {
                    MeasurementError::NotUtf8 {
                        path: self.path.clone(),
                        line: self.line + 1,
                    }
                } else {
                    MeasurementError::Read {
                        kind: self.kind,
                        path: self.path.clone(),
                        reason: e.to_string(),
                    }
                }
            })?;
        if n == 0 {
            return Ok(false);
        }
        self.line += 1;
        if !self.buf.ends_with('\n') && n as u64 == limit {
            return Err(MeasurementError::LineTooLong {
                path: self.path.clone(),
                line: self.line,
                header: self.header,
                kind: self.kind,
            });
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
    fn next_content_line(&mut self) -> Result<bool, MeasurementError> {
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
    fn next_row(&mut self) -> Result<Option<Row<'_>>, MeasurementError> {
        if !self.next_content_line()? {
            if self.rows == 0 {
                return Err(MeasurementError::NoSamples {
                    path: self.path.clone(),
                });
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
            return Err(MeasurementError::Columns {
                path: self.path.clone(),
                line: self.line,
                found: n,
                expected: self.n_cols,
                header: self.header,
            });
        }
        self.rows += 1;
        Ok(Some((&self.path, self.line, f)))
    }
}

fn num(path: &str, line: usize, column: &'static str, s: &str) -> Result<f64, MeasurementError> {
    let v: f64 = s.parse().map_err(|_| MeasurementError::NotANumber {
        path: path.to_string(),
        line,
        column,
        text: crate::message::show_unquoted(s, 60),
    })?;
    if !v.is_finite() {
        return Err(MeasurementError::NotFinite {
            path: path.to_string(),
            line,
            column,
            text: crate::message::show_unquoted(s, 60),
        });
    }
    Ok(v)
}

fn check_time(
    path: &str,
    line: usize,
    t: f64,
    prev: &mut Option<f64>,
) -> Result<(), MeasurementError> {
    if let Some(p) = *prev {
        if t <= p {
            return Err(MeasurementError::TimeNotIncreasing {
                path: path.to_string(),
                line,
                t_s: t,
                previous_s: p,
            });
        }
    }
    *prev = Some(t);
    Ok(())
}

/// Opens a measurement file: a regular file only (a FIFO or a device is
/// refused before a byte is read) of at most
/// [`super::input::MAX_MEASUREMENT_BYTES`].
fn open(path: &Path, kind: &'static str) -> Result<BufReader<File>, MeasurementError> {
    use super::input::{open_regular, MAX_MEASUREMENT_BYTES};
    let read = |reason: String| MeasurementError::Read {
        kind,
        path: crate::message::show_path(path),
        reason,
    };
    let (file, len) = open_regular(path, kind).map_err(|e| read(e.reason()))?;
    if len > MAX_MEASUREMENT_BYTES {
        return Err(read(format!(
            "it holds {len} bytes, more than the {MAX_MEASUREMENT_BYTES} allowed for a measurement file"
        )));
    }
    Ok(BufReader::with_capacity(64 * 1024, file))
}

/// A gyro CSV, row by row: an iterator of [`GyroRow`]s that ends after
/// the first error.
pub struct GyroReader<R> {
    csv: CsvLines<R>,
    prev: Option<f64>,
    max_rate_rad_per_s: f64,
    first: Option<GyroRow>,
    done: bool,
}

impl GyroReader<BufReader<File>> {
    /// Opens a gyro CSV and checks its header; rates above
    /// `max_rate_rad_per_s` (magnitude) are refused.
    pub fn open(path: &Path, max_rate_rad_per_s: f64) -> Result<Self, MeasurementError> {
        Self::new(path, open(path, "gyro")?, max_rate_rad_per_s)
    }
}

impl<R: BufRead> GyroReader<R> {
    /// A gyro CSV from `reader` (`path` names it in errors); its header
    /// and first row are read here.
    pub fn new(path: &Path, reader: R, max_rate_rad_per_s: f64) -> Result<Self, MeasurementError> {
        let mut r = Self {
            csv: CsvLines::new(path, "gyro", GYRO_HEADER, reader)?,
            prev: None,
            max_rate_rad_per_s,
            first: None,
            done: false,
        };
        r.first = r.read_row()?;
        Ok(r)
    }

    /// The next sample; `None` at the end of the file.
    pub fn next_row(&mut self) -> Result<Option<GyroRow>, MeasurementError> {
        match self.first.take() {
            Some(row) => Ok(Some(row)),
            None => self.read_row(),
        }
    }

    fn read_row(&mut self) -> Result<Option<GyroRow>, MeasurementError> {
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
            return Err(MeasurementError::ImplausibleRate {
                path: path.to_string(),
                line,
                rate_rad_per_s: rate,
                fields: [f[1].to_string(), f[2].to_string(), f[3].to_string()],
                max_rad_per_s: self.max_rate_rad_per_s,
            });
        }
        Ok(Some(GyroRow {
            line,
            t_s: t,
            omega_body: w,
        }))
    }
}

/// A tracker CSV, row by row: an iterator of [`TrackerRow`]s that ends
/// after the first error.
pub struct TrackerReader<R> {
    csv: CsvLines<R>,
    prev: Option<f64>,
    first: Option<TrackerRow>,
    done: bool,
}

impl TrackerReader<BufReader<File>> {
    /// Opens a tracker CSV and checks its header.
    pub fn open(path: &Path) -> Result<Self, MeasurementError> {
        Self::new(path, open(path, "tracker")?)
    }
}

impl<R: BufRead> TrackerReader<R> {
    /// A tracker CSV from `reader` (`path` names it in errors); its header
    /// and first row are read here.
    pub fn new(path: &Path, reader: R) -> Result<Self, MeasurementError> {
        let mut r = Self {
            csv: CsvLines::new(path, "tracker", TRACKER_HEADER, reader)?,
            prev: None,
            first: None,
            done: false,
        };
        r.first = r.read_row()?;
        Ok(r)
    }

    /// The next sample; `None` at the end of the file.
    pub fn next_row(&mut self) -> Result<Option<TrackerRow>, MeasurementError> {
        match self.first.take() {
            Some(row) => Ok(Some(row)),
            None => self.read_row(),
        }
    }

    fn read_row(&mut self) -> Result<Option<TrackerRow>, MeasurementError> {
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
            return Err(MeasurementError::NonUnitQuaternion {
                path: path.to_string(),
                line,
                norm: n,
            });
        }
        Ok(Some(TrackerRow {
            line,
            t_s: t,
            tracker: f[1].to_string(),
            q: q.map(|x| x / n),
        }))
    }
}

impl<R: BufRead> Iterator for GyroReader<R> {
    type Item = Result<GyroRow, MeasurementError>;
    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let r = self.next_row().transpose();
        self.done = !matches!(r, Some(Ok(_)));
        r
    }
}

impl<R: BufRead> Iterator for TrackerReader<R> {
    type Item = Result<TrackerRow, MeasurementError>;
    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let r = self.next_row().transpose();
        self.done = !matches!(r, Some(Ok(_)));
        r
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
        let e = g.next_row().unwrap_err().to_string();
        assert!(
            e.starts_with("g.csv:3: rate magnitude 11.459156 deg/s ([0.2, 0, 0] rad/s)")
                && e.contains("filter.max_rate_deg_per_s = 10"),
            "{e}"
        );
        let long = format!("{GYRO_HEADER}\n0.25,{}\n", "0".repeat(MAX_LINE_BYTES));
        let e = GyroReader::new(Path::new("g.csv"), long.as_bytes(), 1.0)
            .err()
            .unwrap()
            .to_string();
        assert!(e.starts_with("g.csv:2: line longer than 4096 bytes"), "{e}");
        let only_header = format!("{TRACKER_HEADER}\n# nothing\n");
        let e = TrackerReader::new(Path::new("t.csv"), only_header.as_bytes()).err();
        assert_eq!(e.unwrap().to_string(), "t.csv: no samples");
        let bad = b"time_s,tracker,qw,qx,qy,qz\n0.5,fused,1,0,0,\xff\n";
        let e = TrackerReader::new(Path::new("t.csv"), &bad[..]).err();
        assert_eq!(e.unwrap().to_string(), "t.csv:2: not UTF-8 text");
        // The iterator ends after an error.
        let text = format!("{TRACKER_HEADER}\n0.5,fused,1,0,0,0\n0.4,fused,1,0,0,0\n");
        let rows: Vec<_> = TrackerReader::new(Path::new("t.csv"), text.as_bytes())
            .unwrap()
            .collect();
        assert_eq!(rows.len(), 2);
        assert!(matches!(
            rows[1],
            Err(MeasurementError::TimeNotIncreasing { line: 3, .. })
        ));
    }
}
