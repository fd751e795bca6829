//! CCSDS Attitude Ephemeris Messages (AEM, CCSDS 504.0-B-1 and 504.0-B-2),
//! KVN form, quaternions: [`parse_aem`] reads one into an [`Aem`],
//! [`Aem::to_sampled`] turns it into a
//! [`SampledAttitude`] on the mission time axis in the mean equator and
//! equinox of date, and [`write_aem`] writes samples of any
//! [`AttitudeProfile`]. `docs/aem.md` states the support in full.
//!
//! # The quaternion
//!
//! CCSDS 504.0-B (B-1 §4.2.5 and annex, B-2 §4.2.4; the SANA registry of
//! ADM quaternion types) writes `q = [Q1, Q2, Q3, QC] = [e·sin(φ/2),
//! cos(φ/2)]`, vector part first unless `QUATERNION_TYPE = FIRST` (B-1
//! only), and says it "represents the coordinate transformation from frame
//! A to frame B" when `ATTITUDE_DIR = A2B` (the only direction B-2 keeps):
//! `v_B = A(q)·v_A` with `A(q) = (QC² − |e_q|²)·I + 2·e_q·e_qᵀ − 2·QC·[e_q×]`.
//! With A the inertial frame and B the body that matrix is
//! `dcm_body_from_eci`, whose transpose `dcm_eci_from_body` is the Hamilton
//! active rotation of the *same four numbers* (conventions point 8). So
//!
//! * `A2B`: `q_eci_from_body = [w, x, y, z] = [QC, Q1, Q2, Q3]`;
//! * `B2A`: `q_eci_from_body = [QC, −Q1, −Q2, −Q3]` (the conjugate).
//!
//! `tests::val_quaternion_mapping_worked_example` works one through by hand.
//!
//! # Frames
//!
//! `REF_FRAME_A` must be inertial: `EME2000`, `ICRF` or `GCRF` (converted to
//! mean of date by IAU-1976 precession at each record's epoch,
//! [`crate::frame::precession`]; the 0.02″ frame bias between EME2000 and
//! GCRF/ICRF is neglected), `MOD` (used as is), or `TEME` (taken as mean of
//! date, as [`crate::frame`] does: within about 20″). `REF_FRAME_B` is the
//! spacecraft body (`SC_BODY_1`, any name that is not a celestial frame).
//!
//! # Checks
//!
//! Every error names its line ([`AemError::Line`]). The file is at most
//! [`MAX_AEM_BYTES`] and holds at most [`MAX_AEM_RECORDS`] data lines;
//! quaternion norms must be 1 within [`QUATERNION_NORM_TOLERANCE`] (then
//! they are normalised). Time tags increase strictly within a block; a block
//! may start where the previous one stops, not before.
//!
//! ```
//! use adkit::io::aem::parse_aem;
//! let text = "CCSDS_AEM_VERS = 1.0
//! CREATION_DATE = 2026-01-01T00:00:00
//! ORIGINATOR = ME
//! META_START
//! OBJECT_NAME = SAT
//! OBJECT_ID = 2026-001A
//! REF_FRAME_A = EME2000
//! REF_FRAME_B = SC_BODY_1
//! ATTITUDE_DIR = A2B
//! TIME_SYSTEM = UTC
//! START_TIME = 2026-03-20T12:00:00
//! STOP_TIME = 2026-03-20T12:01:00
//! ATTITUDE_TYPE = QUATERNION
//! QUATERNION_TYPE = LAST
//! META_STOP
//! DATA_START
//! 2026-03-20T12:00:00 0 0 0 1
//! 2026-03-20T12:01:00 0 0 0.7071068 0.7071068
//! DATA_STOP
//! ";
//! let aem = parse_aem(text).unwrap();
//! assert_eq!(aem.segments[0].records.len(), 2);
//! // A wrong tag names its line.
//! let bad = text.replace("QUATERNION_TYPE = LAST", "QUATERNION_TYPE = SECOND");
//! let e = parse_aem(&bad).unwrap_err().to_string();
//! assert!(e.starts_with("line 14: QUATERNION_TYPE = SECOND"), "{e}");
//! ```

use std::fmt::Write as _;
use std::path::Path;

use hifitime::{Duration, Epoch, TimeScale};
use nalgebra::{Quaternion, UnitQuaternion};

use crate::attitude::sampled::{
    Interpolation, SampledAttitude, SampledError, SampledSegment, MAX_LAGRANGE_DEGREE,
};
use crate::attitude::AttitudeProfile;
use crate::frame::precession::dcm_mod_from_j2000;
use crate::frame::InertialFrame;
use crate::time::julian_centuries_tt;

/// Largest AEM accepted, bytes (256 MiB: 2 million records of ~100 bytes).
pub const MAX_AEM_BYTES: u64 = 256 * 1024 * 1024;
/// Most data lines accepted in one AEM (all blocks together).
pub const MAX_AEM_RECORDS: usize = 2_000_000;
/// Largest `|‖q‖ − 1|` accepted. A unit quaternion written to 5 decimals
/// (the standard's own examples) can be off by `Σ|q_i|·0.5e-5 ≤ 1e-5`;
/// the tolerance is twice that.
pub const QUATERNION_NORM_TOLERANCE: f64 = 2e-5;
/// Years accepted in time tags (both inclusive).
pub const AEM_YEARS: (i32, i32) = (1900, 2199);

/// Everything that can be wrong with an AEM. Each message is one line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AemError {
    /// The file cannot be opened or read.
    #[error("cannot read AEM file {path}: {reason}")]
    Read {
        /// The file.
        path: String,
        /// What the system said.
        reason: String,
    },
    /// The file is larger than [`MAX_AEM_BYTES`].
    #[error("the AEM is {bytes} bytes, more than the {max} allowed")]
    TooLarge {
        /// Its size.
        bytes: u64,
        /// The limit ([`MAX_AEM_BYTES`]).
        max: u64,
    },
    /// A problem at a line (1-based).
    #[error("line {line}: {issue}")]
    Line {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        issue: AemIssue,
    },
    /// The message cannot be turned into an attitude profile on the given
    /// time axis.
    #[error("{0}")]
    Sampled(#[from] SampledError),
    /// Bad input to [`write_aem`].
    #[error("cannot write the AEM: {0}")]
    Write(String),
}

/// What is wrong at a line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AemIssue {
    /// A required keyword is missing from a section.
    #[error("missing required keyword {key} in the {section}")]
    MissingKey {
        /// The keyword.
        key: &'static str,
        /// `header` or `metadata`.
        section: &'static str,
    },
    /// A keyword appears twice in one section.
    #[error("{key} given twice in the {section}")]
    DuplicateKey {
        /// The keyword.
        key: String,
        /// `header` or `metadata`.
        section: &'static str,
    },
    /// A keyword that does not belong in the section.
    #[error("unknown keyword {key} in the {section}; allowed: {allowed}")]
    UnknownKey {
        /// The keyword.
        key: String,
        /// `header` or `metadata`.
        section: &'static str,
        /// The allowed keywords.
        allowed: &'static str,
    },
    /// A line that does not fit where it is.
    #[error("unexpected \"{found}\"; expected {expected}")]
    Unexpected {
        /// The line (shortened).
        found: String,
        /// What may come here.
        expected: &'static str,
    },
    /// The text ends inside a section.
    #[error("the message ends inside the {section}; expected {expected}")]
    Truncated {
        /// Where.
        section: &'static str,
        /// What was still expected.
        expected: &'static str,
    },
    /// A value outside its set.
    #[error("{key} = {value} is not allowed; allowed: {allowed}")]
    BadValue {
        /// The keyword.
        key: &'static str,
        /// The value.
        value: String,
        /// The allowed values.
        allowed: &'static str,
    },
    /// A valid CCSDS value adkit does not support.
    #[error("{key} = {value} is not supported; supported: {supported}")]
    Unsupported {
        /// The keyword.
        key: &'static str,
        /// The value.
        value: String,
        /// What is supported.
        supported: &'static str,
    },
    /// A time tag that cannot be read.
    #[error("bad epoch \"{value}\": {reason}; expected YYYY-MM-DDThh:mm:ss[.d…] or YYYY-DDDThh:mm:ss[.d…]")]
    BadEpoch {
        /// The text.
        value: String,
        /// Why.
        reason: String,
    },
    /// A data line with the wrong number of fields.
    #[error("data line has {found} fields; ATTITUDE_TYPE = QUATERNION needs {expected} (epoch, {order})")]
    FieldCount {
        /// Fields expected.
        expected: usize,
        /// Fields found.
        found: usize,
        /// The component order of this block.
        order: &'static str,
    },
    /// A field that is not a finite number.
    #[error("{field} \"{value}\" is not a finite number")]
    BadNumber {
        /// The field's name.
        field: &'static str,
        /// The text.
        value: String,
    },
    /// A quaternion whose norm is not 1.
    #[error("quaternion norm {norm:.9} is not 1 (tolerance {QUATERNION_NORM_TOLERANCE:e})")]
    NonUnitQuaternion {
        /// Its norm.
        norm: f64,
    },
    /// A time tag not after the previous one.
    #[error("time tag {epoch} does not come after {previous} at line {previous_line} (time tags must increase)")]
    NonIncreasingTime {
        /// This tag.
        epoch: String,
        /// The previous tag.
        previous: String,
        /// Its line.
        previous_line: usize,
    },
    /// A time tag outside the block's START_TIME..STOP_TIME.
    #[error("time tag {epoch} is outside the block's START_TIME {start} .. STOP_TIME {stop}")]
    OutsideSpan {
        /// This tag.
        epoch: String,
        /// START_TIME.
        start: String,
        /// STOP_TIME.
        stop: String,
    },
    /// Metadata that contradict each other or the previous block.
    #[error("{0}")]
    Inconsistent(String),
    /// The first non-blank line is not `CCSDS_AEM_VERS = ...`: the file is
    /// not an AEM (its content is not echoed: it may be any file).
    #[error("the file does not start like a CCSDS AEM: its first non-blank line must be CCSDS_AEM_VERS = 1.0 or 2.0")]
    NotAnAem,
    /// A `COMMENT` line after a block's first data line.
    #[error("COMMENT line inside the data: comments are allowed only at the start of a data section, before its first attitude line")]
    CommentInData,
    /// More data lines than [`MAX_AEM_RECORDS`].
    #[error("more than {max} data lines")]
    TooManyRecords {
        /// The limit.
        max: usize,
    },
}

/// The message version (`CCSDS_AEM_VERS`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AemVersion {
    /// 1.0: CCSDS 504.0-B-1 (2008).
    V1,
    /// 2.0: CCSDS 504.0-B-2 (2024), without ATTITUDE_DIR and QUATERNION_TYPE.
    V2,
}

impl AemVersion {
    fn text(self) -> &'static str {
        match self {
            AemVersion::V1 => "1.0",
            AemVersion::V2 => "2.0",
        }
    }
}

/// An inertial `REF_FRAME_A`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AemFrame {
    /// Mean equator and equinox of J2000.0.
    Eme2000,
    /// International Celestial Reference Frame (taken as EME2000).
    Icrf,
    /// Geocentric Celestial Reference Frame (taken as EME2000).
    Gcrf,
    /// Mean equator and equinox of date: adkit's dated frame.
    Mod,
    /// True equator, mean equinox (taken as mean of date, as SGP4's output).
    Teme,
}

const FRAMES_ALLOWED: &str = "EME2000, ICRF, GCRF, MOD, TEME";

impl AemFrame {
    /// The CCSDS name.
    pub fn name(self) -> &'static str {
        match self {
            AemFrame::Eme2000 => "EME2000",
            AemFrame::Icrf => "ICRF",
            AemFrame::Gcrf => "GCRF",
            AemFrame::Mod => "MOD",
            AemFrame::Teme => "TEME",
        }
    }

    fn from_name(s: &str) -> Option<Self> {
        match s.to_ascii_uppercase().as_str() {
            "EME2000" => Some(AemFrame::Eme2000),
            "ICRF" => Some(AemFrame::Icrf),
            "GCRF" => Some(AemFrame::Gcrf),
            "MOD" => Some(AemFrame::Mod),
            "TEME" => Some(AemFrame::Teme),
            _ => None,
        }
    }

    /// `q_mod_from_frame` at `epoch`: IAU-1976 precession for the J2000
    /// frames, the identity for MOD and TEME.
    pub fn q_mod_from_frame(self, epoch: Epoch) -> UnitQuaternion<f64> {
        match self {
            AemFrame::Eme2000 | AemFrame::Icrf | AemFrame::Gcrf => {
                UnitQuaternion::from_rotation_matrix(&dcm_mod_from_j2000(julian_centuries_tt(
                    epoch,
                )))
            }
            AemFrame::Mod | AemFrame::Teme => UnitQuaternion::identity(),
        }
    }
}

/// Celestial frame names that cannot be the body frame `REF_FRAME_B`.
const NOT_BODY_FRAMES: &[&str] = &[
    "EME2000",
    "ICRF",
    "GCRF",
    "MOD",
    "TOD",
    "TEME",
    "ITRF",
    "ITRF2000",
    "ITRF-93",
    "ITRF-97",
    "ITRF2005",
    "ITRF2008",
    "ITRF2014",
    "ITRF2020",
    "GTOD",
    "TDR",
    "ECLIPJ2000",
    "MCI",
    "LVLH",
    "RTN",
    "QSW",
    "TNW",
    "RSW",
    "VNC",
];

/// `TIME_SYSTEM`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AemTimeSystem {
    /// Coordinated Universal Time.
    Utc,
    /// International Atomic Time.
    Tai,
    /// Terrestrial Time.
    Tt,
    /// GPS time.
    Gps,
    /// Barycentric Dynamical Time.
    Tdb,
}

const TIME_SYSTEMS_SUPPORTED: &str = "UTC, TAI, TT, GPS, TDB";

impl AemTimeSystem {
    /// The CCSDS name.
    pub fn name(self) -> &'static str {
        match self {
            AemTimeSystem::Utc => "UTC",
            AemTimeSystem::Tai => "TAI",
            AemTimeSystem::Tt => "TT",
            AemTimeSystem::Gps => "GPS",
            AemTimeSystem::Tdb => "TDB",
        }
    }

    fn scale(self) -> TimeScale {
        match self {
            AemTimeSystem::Utc => TimeScale::UTC,
            AemTimeSystem::Tai => TimeScale::TAI,
            AemTimeSystem::Tt => TimeScale::TT,
            AemTimeSystem::Gps => TimeScale::GPST,
            AemTimeSystem::Tdb => TimeScale::TDB,
        }
    }
}

/// `ATTITUDE_DIR`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AttitudeDir {
    /// The quaternion transforms coordinates from frame A to frame B.
    A2B,
    /// From frame B to frame A.
    B2A,
}

/// `QUATERNION_TYPE`: where the scalar QC stands on a data line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QuaternionType {
    /// `epoch QC Q1 Q2 Q3`.
    First,
    /// `epoch Q1 Q2 Q3 QC` (B-2's only order).
    Last,
}

/// The header.
#[derive(Debug, Clone, PartialEq)]
pub struct AemHeader {
    /// `CCSDS_AEM_VERS`.
    pub version: AemVersion,
    /// `COMMENT` lines, without the keyword.
    pub comments: Vec<String>,
    /// `CREATION_DATE` as written.
    pub creation_date: String,
    /// `ORIGINATOR`.
    pub originator: String,
    /// `MESSAGE_ID` (B-2), if given.
    pub message_id: Option<String>,
}

/// One metadata block.
#[derive(Debug, Clone, PartialEq)]
pub struct AemMetadata {
    /// Line of its `META_START`.
    pub line: usize,
    /// `COMMENT` lines.
    pub comments: Vec<String>,
    /// `OBJECT_NAME`.
    pub object_name: String,
    /// `OBJECT_ID`.
    pub object_id: String,
    /// `CENTER_NAME`, if given.
    pub center_name: Option<String>,
    /// `REF_FRAME_A` (inertial).
    pub ref_frame_a: AemFrame,
    /// `REF_FRAME_B` (the body).
    pub ref_frame_b: String,
    /// `ATTITUDE_DIR` (B-2: always A2B).
    pub attitude_dir: AttitudeDir,
    /// `TIME_SYSTEM`.
    pub time_system: AemTimeSystem,
    /// `START_TIME`.
    pub start_time: Epoch,
    /// `USEABLE_START_TIME`, if given.
    pub useable_start_time: Option<Epoch>,
    /// `USEABLE_STOP_TIME`, if given.
    pub useable_stop_time: Option<Epoch>,
    /// `STOP_TIME`.
    pub stop_time: Epoch,
    /// `QUATERNION_TYPE` (B-2: always LAST).
    pub quaternion_type: QuaternionType,
    /// The interpolation asked for by `INTERPOLATION_METHOD` and
    /// `INTERPOLATION_DEGREE` (see `docs/aem.md`): none or `LINEAR` is
    /// SLERP; `LAGRANGE` or `HERMITE` of degree n is the Lagrange
    /// polynomial of degree n (Hermite with values only, no derivatives).
    pub interpolation: Interpolation,
}

/// One data line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AemRecord {
    /// 1-based line number.
    pub line: usize,
    /// Its time tag.
    pub epoch: Epoch,
    /// The attitude as `q_frame_a_from_body` in adkit's convention
    /// (conventions point 8), normalised; see the module docs.
    pub q_frame_a_from_body: UnitQuaternion<f64>,
}

/// A metadata block and its data.
#[derive(Debug, Clone, PartialEq)]
pub struct AemSegment {
    /// The metadata.
    pub metadata: AemMetadata,
    /// `COMMENT` lines at the start of the data.
    pub data_comments: Vec<String>,
    /// The data lines, time-ordered.
    pub records: Vec<AemRecord>,
}

/// A parsed AEM.
#[derive(Debug, Clone, PartialEq)]
pub struct Aem {
    /// The header.
    pub header: AemHeader,
    /// The blocks, in file order.
    pub segments: Vec<AemSegment>,
}

/// Maps the four numbers of an AEM quaternion to adkit's `q_a_from_b`
/// (A = `REF_FRAME_A`, B = `REF_FRAME_B`), unnormalised: `A2B` keeps them
/// (`[w, x, y, z] = [QC, Q1, Q2, Q3]`), `B2A` conjugates (module docs).
pub fn q_a_from_b(q1: f64, q2: f64, q3: f64, qc: f64, dir: AttitudeDir) -> Quaternion<f64> {
    match dir {
        AttitudeDir::A2B => Quaternion::new(qc, q1, q2, q3),
        AttitudeDir::B2A => Quaternion::new(qc, -q1, -q2, -q3),
    }
}

/// Reads an AEM file of at most [`MAX_AEM_BYTES`] and parses it. Only a
/// regular file is read ([`crate::io::input::open_regular`]: a FIFO or a
/// device is refused before a byte is read).
pub fn read_aem(path: &Path) -> Result<Aem, AemError> {
    use crate::io::input::{read_text, InputFileError};
    let text = read_text(path, MAX_AEM_BYTES, "AEM file").map_err(|e| match e {
        InputFileError::TooLarge { bytes, max, .. } => AemError::TooLarge { bytes, max },
        other => AemError::Read {
            path: crate::message::show_path(path),
            reason: other.reason(),
        },
    })?;
    parse_aem(&text)
}

/// Section names for messages.
const HEADER: &str = "header";
const METADATA: &str = "metadata";

const HEADER_KEYS: &str = "COMMENT, CREATION_DATE, ORIGINATOR, MESSAGE_ID";
const META_KEYS: &str = "COMMENT, OBJECT_NAME, OBJECT_ID, CENTER_NAME, REF_FRAME_A, REF_FRAME_B, \
     ATTITUDE_DIR, TIME_SYSTEM, START_TIME, USEABLE_START_TIME, USEABLE_STOP_TIME, STOP_TIME, \
     ATTITUDE_TYPE, QUATERNION_TYPE, EULER_ROT_SEQ, RATE_FRAME, ANGVEL_FRAME, \
     INTERPOLATION_METHOD, INTERPOLATION_DEGREE";

/// A line split into keyword and value.
enum Kvn<'a> {
    Blank,
    Comment(&'a str),
    Bare(&'a str),
    Pair(&'a str, &'a str),
}

fn split_kvn(line: &str) -> Kvn<'_> {
    let t = line.trim();
    if t.is_empty() {
        return Kvn::Blank;
    }
    if let Some(rest) = t.strip_prefix("COMMENT") {
        if rest.is_empty() || rest.starts_with([' ', '\t']) {
            return Kvn::Comment(rest.trim());
        }
    }
    match t.split_once('=') {
        Some((k, v)) => Kvn::Pair(k.trim(), v.trim()),
        None => Kvn::Bare(t),
    }
}

/// At most 60 characters of a line, for messages.
fn shorten(s: &str) -> String {
    let t = s.trim();
    match t.char_indices().nth(60) {
        Some((i, _)) => format!("{}…", &t[..i]),
        None => t.to_string(),
    }
}

/// The error at `line`, with every user value in `issue` shortened and its
/// control characters escaped (a 10 MB keyword value, or a file with
/// CR-only line endings read as one line, stays a one-line message).
fn at(line: usize, issue: AemIssue) -> AemError {
    AemError::Line {
        line,
        issue: issue.shortened(),
    }
}

impl AemIssue {
    /// The issue with its user text cut to 60 characters, control
    /// characters escaped.
    fn shortened(self) -> Self {
        let s = |v: String| crate::message::show_unquoted(&v, 60);
        match self {
            AemIssue::DuplicateKey { key, section } => AemIssue::DuplicateKey {
                key: s(key),
                section,
            },
            AemIssue::UnknownKey {
                key,
                section,
                allowed,
            } => AemIssue::UnknownKey {
                key: s(key),
                section,
                allowed,
            },
            AemIssue::Unexpected { found, expected } => AemIssue::Unexpected {
                found: s(found),
                expected,
            },
            AemIssue::BadValue {
                key,
                value,
                allowed,
            } => AemIssue::BadValue {
                key,
                value: s(value),
                allowed,
            },
            AemIssue::Unsupported {
                key,
                value,
                supported,
            } => AemIssue::Unsupported {
                key,
                value: s(value),
                supported,
            },
            AemIssue::BadEpoch { value, reason } => AemIssue::BadEpoch {
                value: s(value),
                reason,
            },
            AemIssue::BadNumber { field, value } => AemIssue::BadNumber {
                field,
                value: s(value),
            },
            AemIssue::NonIncreasingTime {
                epoch,
                previous,
                previous_line,
            } => AemIssue::NonIncreasingTime {
                epoch: s(epoch),
                previous: s(previous),
                previous_line,
            },
            AemIssue::OutsideSpan { epoch, start, stop } => AemIssue::OutsideSpan {
                epoch: s(epoch),
                start,
                stop,
            },
            AemIssue::Inconsistent(m) => {
                AemIssue::Inconsistent(crate::message::show_unquoted(&m, 300))
            }
            other => other,
        }
    }
}

/// Parses the KVN text of an AEM (see the module docs for what is
/// accepted). Never panics.
pub fn parse_aem(text: &str) -> Result<Aem, AemError> {
    parse_limited(text, MAX_AEM_BYTES, MAX_AEM_RECORDS)
}

/// [`parse_aem`] with the size limits as arguments (tests use small ones).
fn parse_limited(text: &str, max_bytes: u64, max_records: usize) -> Result<Aem, AemError> {
    if text.len() as u64 > max_bytes {
        return Err(AemError::TooLarge {
            bytes: text.len() as u64,
            max: max_bytes,
        });
    }
    // A UTF-8 byte-order mark before the first line is accepted, as the
    // scenario and CSV readers accept one.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l)).peekable();
    let mut last_line = 0usize;

    // Header: the version first.
    let version = loop {
        let Some((n, l)) = lines.next() else {
            return Err(at(
                last_line.max(1),
                AemIssue::Truncated {
                    section: HEADER,
                    expected: "CCSDS_AEM_VERS = 1.0 or 2.0",
                },
            ));
        };
        last_line = n;
        match split_kvn(l) {
            Kvn::Blank => continue,
            Kvn::Pair("CCSDS_AEM_VERS", v) => {
                break match v {
                    "1.0" => AemVersion::V1,
                    "2.0" => AemVersion::V2,
                    _ => {
                        return Err(at(
                            n,
                            AemIssue::BadValue {
                                key: "CCSDS_AEM_VERS",
                                value: v.to_string(),
                                allowed: "1.0, 2.0",
                            },
                        ))
                    }
                };
            }
            _ => return Err(at(n, AemIssue::NotAnAem)),
        }
    };
    let mut header_comments = Vec::new();
    let mut creation_date: Option<String> = None;
    let mut originator: Option<String> = None;
    let mut message_id: Option<String> = None;
    let mut seen_key = false;
    loop {
        let Some(&(n, l)) = lines.peek() else {
            return Err(at(
                last_line,
                AemIssue::Truncated {
                    section: HEADER,
                    expected: "META_START",
                },
            ));
        };
        match split_kvn(l) {
            Kvn::Blank => {}
            Kvn::Comment(c) if !seen_key => header_comments.push(c.to_string()),
            Kvn::Bare("META_START") => break,
            Kvn::Pair(k, v) => {
                seen_key = true;
                let slot = match k {
                    "CREATION_DATE" => &mut creation_date,
                    "ORIGINATOR" => &mut originator,
                    "MESSAGE_ID" => &mut message_id,
                    _ => {
                        return Err(at(
                            n,
                            AemIssue::UnknownKey {
                                key: k.to_string(),
                                section: HEADER,
                                allowed: HEADER_KEYS,
                            },
                        ))
                    }
                };
                if slot.is_some() {
                    return Err(at(
                        n,
                        AemIssue::DuplicateKey {
                            key: k.to_string(),
                            section: HEADER,
                        },
                    ));
                }
                if v.is_empty() {
                    return Err(at(
                        n,
                        AemIssue::Inconsistent(format!("{k} has no value")),
                    ));
                }
                if k == "CREATION_DATE" {
                    // Checked as a UTC epoch (B-1 table 4-1).
                    parse_epoch(v, AemTimeSystem::Utc).map_err(|i| at(n, i))?;
                }
                *slot = Some(v.to_string());
            }
            _ => {
                return Err(at(
                    n,
                    AemIssue::Unexpected {
                        found: shorten(l),
                        expected: "a header keyword (COMMENT first, then CREATION_DATE, ORIGINATOR) or META_START",
                    },
                ))
            }
        }
        last_line = n;
        lines.next();
    }
    let meta_start_line = lines.peek().map_or(last_line, |&(n, _)| n);
    let header = AemHeader {
        version,
        comments: header_comments,
        creation_date: creation_date.ok_or_else(|| {
            at(
                meta_start_line,
                AemIssue::MissingKey {
                    key: "CREATION_DATE",
                    section: HEADER,
                },
            )
        })?,
        originator: originator.ok_or_else(|| {
            at(
                meta_start_line,
                AemIssue::MissingKey {
                    key: "ORIGINATOR",
                    section: HEADER,
                },
            )
        })?,
        message_id,
    };

    // Blocks.
    let mut segments: Vec<AemSegment> = Vec::new();
    let mut n_records = 0usize;
    loop {
        // Skip blank lines; end of text ends the message.
        let (n, l) = loop {
            match lines.next() {
                None => {
                    if segments.is_empty() {
                        return Err(at(
                            last_line,
                            AemIssue::Truncated {
                                section: HEADER,
                                expected: "META_START",
                            },
                        ));
                    }
                    return Ok(Aem { header, segments });
                }
                Some((n, l)) if l.trim().is_empty() => last_line = n,
                Some(x) => break x,
            }
        };
        last_line = n;
        if l.trim() != "META_START" {
            return Err(at(
                n,
                AemIssue::Unexpected {
                    found: shorten(l),
                    expected: "META_START",
                },
            ));
        }
        let metadata = parse_metadata(version, n, &mut lines, &mut last_line)?;
        if let Some(prev) = segments.last() {
            let pm = &prev.metadata;
            if pm.time_system != metadata.time_system {
                return Err(at(
                    n,
                    AemIssue::Inconsistent(format!(
                        "TIME_SYSTEM {} differs from the previous block's {} (it must stay fixed within an AEM)",
                        metadata.time_system.name(),
                        pm.time_system.name()
                    )),
                ));
            }
            if metadata.start_time < pm.stop_time {
                return Err(at(
                    n,
                    AemIssue::Inconsistent(format!(
                        "START_TIME {} is before the previous block's STOP_TIME {}",
                        show(metadata.start_time, metadata.time_system),
                        show(pm.stop_time, pm.time_system)
                    )),
                ));
            }
        }
        // DATA_START, with comments allowed before it.
        let mut data_comments = Vec::new();
        loop {
            let Some((n, l)) = lines.next() else {
                return Err(at(
                    last_line,
                    AemIssue::Truncated {
                        section: "data",
                        expected: "DATA_START",
                    },
                ));
            };
            last_line = n;
            match split_kvn(l) {
                Kvn::Blank => {}
                Kvn::Comment(c) => data_comments.push(c.to_string()),
                Kvn::Bare("DATA_START") => break,
                _ => {
                    return Err(at(
                        n,
                        AemIssue::Unexpected {
                            found: shorten(l),
                            expected: "DATA_START",
                        },
                    ))
                }
            }
        }
        let mut records: Vec<AemRecord> = Vec::new();
        let previous_last = segments.last().and_then(|s| s.records.last().copied());
        let order = match metadata.quaternion_type {
            QuaternionType::First => "QC, Q1, Q2, Q3",
            QuaternionType::Last => "Q1, Q2, Q3, QC",
        };
        loop {
            let Some((n, l)) = lines.next() else {
                return Err(at(
                    last_line,
                    AemIssue::Truncated {
                        section: "data",
                        expected: "DATA_STOP",
                    },
                ));
            };
            last_line = n;
            let t = l.trim();
            if t.is_empty() {
                continue;
            }
            if t == "DATA_STOP" {
                break;
            }
            if let Kvn::Comment(c) = split_kvn(l) {
                if !records.is_empty() {
                    return Err(at(n, AemIssue::CommentInData));
                }
                data_comments.push(c.to_string());
                continue;
            }
            let fields: Vec<&str> = t.split_whitespace().collect();
            if fields.len() != 5 {
                return Err(at(
                    n,
                    AemIssue::FieldCount {
                        expected: 5,
                        found: fields.len(),
                        order,
                    },
                ));
            }
            n_records += 1;
            if n_records > max_records {
                return Err(at(n, AemIssue::TooManyRecords { max: max_records }));
            }
            let epoch = parse_epoch(fields[0], metadata.time_system).map_err(|i| at(n, i))?;
            let names: [&'static str; 4] = match metadata.quaternion_type {
                QuaternionType::First => ["QC", "Q1", "Q2", "Q3"],
                QuaternionType::Last => ["Q1", "Q2", "Q3", "QC"],
            };
            let mut v = [0.0; 4];
            for i in 0..4 {
                v[i] = fields[i + 1]
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| {
                        at(
                            n,
                            AemIssue::BadNumber {
                                field: names[i],
                                value: fields[i + 1].to_string(),
                            },
                        )
                    })?;
            }
            let (q1, q2, q3, qc) = match metadata.quaternion_type {
                QuaternionType::First => (v[1], v[2], v[3], v[0]),
                QuaternionType::Last => (v[0], v[1], v[2], v[3]),
            };
            let q = q_a_from_b(q1, q2, q3, qc, metadata.attitude_dir);
            let norm = q.norm();
            if norm.is_nan() || (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
                return Err(at(n, AemIssue::NonUnitQuaternion { norm }));
            }
            if let Some(prev) = records.last().or(previous_last.as_ref()) {
                let same_block = !records.is_empty();
                // Strictly increasing within a block; a block may start
                // at its predecessor's last tag (B-1 4.2.5.4.1).
                if epoch < prev.epoch || (same_block && epoch == prev.epoch) {
                    return Err(at(
                        n,
                        AemIssue::NonIncreasingTime {
                            epoch: fields[0].to_string(),
                            previous: show(prev.epoch, metadata.time_system),
                            previous_line: prev.line,
                        },
                    ));
                }
            }
            if epoch < metadata.start_time || epoch > metadata.stop_time {
                return Err(at(
                    n,
                    AemIssue::OutsideSpan {
                        epoch: fields[0].to_string(),
                        start: show(metadata.start_time, metadata.time_system),
                        stop: show(metadata.stop_time, metadata.time_system),
                    },
                ));
            }
            records.push(AemRecord {
                line: n,
                epoch,
                q_frame_a_from_body: UnitQuaternion::new_normalize(q),
            });
        }
        if records.is_empty() {
            return Err(at(
                last_line,
                AemIssue::Inconsistent("a data block holds no data line".into()),
            ));
        }
        segments.push(AemSegment {
            metadata,
            data_comments,
            records,
        });
    }
}

/// Reads the metadata after `META_START` (at `start_line`) up to `META_STOP`.
fn parse_metadata<'a>(
    version: AemVersion,
    start_line: usize,
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    last_line: &mut usize,
) -> Result<AemMetadata, AemError> {
    let mut comments = Vec::new();
    let mut seen: Vec<(&'static str, usize, &'a str)> = Vec::new();
    const KEYS: [&str; 18] = [
        "OBJECT_NAME",
        "OBJECT_ID",
        "CENTER_NAME",
        "REF_FRAME_A",
        "REF_FRAME_B",
        "ATTITUDE_DIR",
        "TIME_SYSTEM",
        "START_TIME",
        "USEABLE_START_TIME",
        "USEABLE_STOP_TIME",
        "STOP_TIME",
        "ATTITUDE_TYPE",
        "QUATERNION_TYPE",
        "EULER_ROT_SEQ",
        "RATE_FRAME",
        "ANGVEL_FRAME",
        "INTERPOLATION_METHOD",
        "INTERPOLATION_DEGREE",
    ];
    let stop_line = loop {
        let Some((n, l)) = lines.next() else {
            return Err(at(
                *last_line,
                AemIssue::Truncated {
                    section: METADATA,
                    expected: "META_STOP",
                },
            ));
        };
        *last_line = n;
        match split_kvn(l) {
            Kvn::Blank => {}
            Kvn::Comment(c) if seen.is_empty() => comments.push(c.to_string()),
            Kvn::Bare("META_STOP") => break n,
            Kvn::Pair(k, v) => {
                let Some(key) = KEYS.iter().find(|&&x| x == k) else {
                    return Err(at(
                        n,
                        AemIssue::UnknownKey {
                            key: k.to_string(),
                            section: METADATA,
                            allowed: META_KEYS,
                        },
                    ));
                };
                if seen.iter().any(|(s, _, _)| s == key) {
                    return Err(at(
                        n,
                        AemIssue::DuplicateKey {
                            key: k.to_string(),
                            section: METADATA,
                        },
                    ));
                }
                if v.is_empty() {
                    return Err(at(n, AemIssue::Inconsistent(format!("{k} has no value"))));
                }
                seen.push((key, n, v));
            }
            _ => {
                return Err(at(
                    n,
                    AemIssue::Unexpected {
                        found: shorten(l),
                        expected: "a metadata keyword (COMMENT lines first) or META_STOP",
                    },
                ))
            }
        }
    };
    let get = |key: &str| {
        seen.iter()
            .find(|(k, _, _)| *k == key)
            .map(|&(_, n, v)| (n, v))
    };
    let need = |key: &'static str| {
        get(key).ok_or_else(|| {
            at(
                stop_line,
                AemIssue::MissingKey {
                    key,
                    section: METADATA,
                },
            )
        })
    };
    let object_name = need("OBJECT_NAME")?.1.to_string();
    let object_id = need("OBJECT_ID")?.1.to_string();
    let center_name = get("CENTER_NAME").map(|(_, v)| v.to_string());

    let (n, v) = need("ATTITUDE_TYPE")?;
    match v.to_ascii_uppercase().as_str() {
        "QUATERNION" => {}
        "QUATERNION/DERIVATIVE"
        | "QUATERNION/RATE"
        | "QUATERNION/ANGVEL"
        | "EULER_ANGLE"
        | "EULER_ANGLE/RATE"
        | "EULER_ANGLE/DERIVATIVE"
        | "EULER_ANGLE/ANGVEL"
        | "SPIN"
        | "SPIN/NUTATION"
        | "SPIN/NUTATION_MOM" => {
            return Err(at(
                n,
                AemIssue::Unsupported {
                    key: "ATTITUDE_TYPE",
                    value: v.to_string(),
                    supported: "QUATERNION",
                },
            ))
        }
        _ => {
            return Err(at(
                n,
                AemIssue::BadValue {
                    key: "ATTITUDE_TYPE",
                    value: v.to_string(),
                    allowed:
                        "QUATERNION (supported), QUATERNION/DERIVATIVE, QUATERNION/RATE, \
                              QUATERNION/ANGVEL, EULER_ANGLE, EULER_ANGLE/RATE, SPIN, SPIN/NUTATION",
                },
            ))
        }
    }

    let (n, v) = need("REF_FRAME_A")?;
    let ref_frame_a = AemFrame::from_name(v).ok_or_else(|| {
        let issue = if v.to_ascii_uppercase().starts_with("SC_BODY") {
            AemIssue::Inconsistent(format!(
                "REF_FRAME_A = {v} is a body frame; adkit reads the inertial frame as \
                 REF_FRAME_A ({FRAMES_ALLOWED}) and the body as REF_FRAME_B, with \
                 ATTITUDE_DIR giving the direction"
            ))
        } else {
            AemIssue::Unsupported {
                key: "REF_FRAME_A",
                value: v.to_string(),
                supported: FRAMES_ALLOWED,
            }
        };
        at(n, issue)
    })?;
    let (n, v) = need("REF_FRAME_B")?;
    if NOT_BODY_FRAMES.iter().any(|f| f.eq_ignore_ascii_case(v)) {
        return Err(at(
            n,
            AemIssue::Inconsistent(format!(
                "REF_FRAME_B = {v} is not a spacecraft body frame; adkit reads attitudes \
                 of the body (SC_BODY_1 or another body-fixed frame) relative to REF_FRAME_A"
            )),
        ));
    }
    let ref_frame_b = v.to_string();

    let attitude_dir = match get("ATTITUDE_DIR") {
        None if version == AemVersion::V2 => AttitudeDir::A2B,
        None => return Err(need("ATTITUDE_DIR").unwrap_err()),
        Some((n, v)) => match v.to_ascii_uppercase().as_str() {
            "A2B" => AttitudeDir::A2B,
            "B2A" => AttitudeDir::B2A,
            _ => {
                return Err(at(
                    n,
                    AemIssue::BadValue {
                        key: "ATTITUDE_DIR",
                        value: v.to_string(),
                        allowed: "A2B, B2A",
                    },
                ))
            }
        },
    };
    let quaternion_type = match get("QUATERNION_TYPE") {
        None if version == AemVersion::V2 => QuaternionType::Last,
        None => return Err(need("QUATERNION_TYPE").unwrap_err()),
        Some((n, v)) => match v.to_ascii_uppercase().as_str() {
            "FIRST" => QuaternionType::First,
            "LAST" => QuaternionType::Last,
            _ => {
                return Err(at(
                    n,
                    AemIssue::BadValue {
                        key: "QUATERNION_TYPE",
                        value: v.to_string(),
                        allowed: "FIRST, LAST",
                    },
                ))
            }
        },
    };

    let (n, v) = need("TIME_SYSTEM")?;
    let time_system = match v.to_ascii_uppercase().as_str() {
        "UTC" => AemTimeSystem::Utc,
        "TAI" => AemTimeSystem::Tai,
        "TT" => AemTimeSystem::Tt,
        "GPS" => AemTimeSystem::Gps,
        "TDB" => AemTimeSystem::Tdb,
        _ => {
            return Err(at(
                n,
                AemIssue::Unsupported {
                    key: "TIME_SYSTEM",
                    value: v.to_string(),
                    supported: TIME_SYSTEMS_SUPPORTED,
                },
            ))
        }
    };
    let epoch_of = |key: &'static str| -> Result<Option<(usize, Epoch)>, AemError> {
        match get(key) {
            None => Ok(None),
            Some((n, v)) => Ok(Some((
                n,
                parse_epoch(v, time_system).map_err(|i| at(n, i))?,
            ))),
        }
    };
    let start = epoch_of("START_TIME")?.ok_or_else(|| need("START_TIME").unwrap_err())?;
    let stop = epoch_of("STOP_TIME")?.ok_or_else(|| need("STOP_TIME").unwrap_err())?;
    let useable_start = epoch_of("USEABLE_START_TIME")?;
    let useable_stop = epoch_of("USEABLE_STOP_TIME")?;
    if stop.1 < start.1 {
        return Err(at(
            stop.0,
            AemIssue::Inconsistent("STOP_TIME is before START_TIME".into()),
        ));
    }
    for (name, u) in [
        ("USEABLE_START_TIME", useable_start),
        ("USEABLE_STOP_TIME", useable_stop),
    ] {
        if let Some((n, e)) = u {
            if e < start.1 || e > stop.1 {
                return Err(at(
                    n,
                    AemIssue::Inconsistent(format!("{name} is outside START_TIME .. STOP_TIME")),
                ));
            }
        }
    }
    if let (Some((_, a)), Some((n, b))) = (useable_start, useable_stop) {
        if b < a {
            return Err(at(
                n,
                AemIssue::Inconsistent("USEABLE_STOP_TIME is before USEABLE_START_TIME".into()),
            ));
        }
    }

    let degree = match get("INTERPOLATION_DEGREE") {
        None => None,
        Some((n, v)) => Some((
            n,
            v.parse::<usize>().map_err(|_| {
                at(
                    n,
                    AemIssue::BadValue {
                        key: "INTERPOLATION_DEGREE",
                        value: v.to_string(),
                        allowed: "a positive integer",
                    },
                )
            })?,
        )),
    };
    let interpolation = match get("INTERPOLATION_METHOD") {
        None => Interpolation::Slerp,
        Some((n, v)) => match v.to_ascii_uppercase().as_str() {
            "LINEAR" => Interpolation::Slerp,
            "LAGRANGE" | "HERMITE" => {
                let Some((dn, d)) = degree else {
                    return Err(at(
                        stop_line,
                        AemIssue::MissingKey {
                            key: "INTERPOLATION_DEGREE",
                            section: METADATA,
                        },
                    ));
                };
                if !(1..=MAX_LAGRANGE_DEGREE).contains(&d) {
                    return Err(at(
                        dn,
                        AemIssue::Unsupported {
                            key: "INTERPOLATION_DEGREE",
                            value: d.to_string(),
                            supported: "1 to 9 with LAGRANGE or HERMITE",
                        },
                    ));
                }
                Interpolation::Lagrange { degree: d }
            }
            _ => {
                return Err(at(
                    n,
                    AemIssue::Unsupported {
                        key: "INTERPOLATION_METHOD",
                        value: v.to_string(),
                        supported:
                            "LINEAR (read as SLERP), LAGRANGE, HERMITE (values only: Lagrange)",
                    },
                ))
            }
        },
    };

    Ok(AemMetadata {
        line: start_line,
        comments,
        object_name,
        object_id,
        center_name,
        ref_frame_a,
        ref_frame_b,
        attitude_dir,
        time_system,
        start_time: start.1,
        useable_start_time: useable_start.map(|x| x.1),
        useable_stop_time: useable_stop.map(|x| x.1),
        stop_time: stop.1,
        quaternion_type,
        interpolation,
    })
}

/// An epoch written in a time system, to the nanosecond.
fn show(epoch: Epoch, ts: AemTimeSystem) -> String {
    let (y, mo, d, h, mi, s, ns) = epoch.to_gregorian(ts.scale());
    format!("{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{s:02}.{ns:09}")
}

const CUMULATIVE_DAYS: [u16; 13] = [0, 31, 59, 90, 120, 151, 181, 212, 243, 273, 304, 334, 365];

fn is_leap(y: i32) -> bool {
    (y % 4 == 0 && y % 100 != 0) || y % 400 == 0
}

/// Reads `YYYY-MM-DDThh:mm:ss[.d…][Z]` or `YYYY-DDDThh:mm:ss[.d…][Z]` in a
/// time system (fractions beyond the nanosecond are dropped; `60` seconds
/// is a leap second in UTC only). The epoch is returned in TAI.
fn parse_epoch(s: &str, ts: AemTimeSystem) -> Result<Epoch, AemIssue> {
    let bad = |reason: &str| AemIssue::BadEpoch {
        value: shorten(s),
        reason: reason.to_string(),
    };
    let digits = |t: &str| !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit());
    let num = |t: &str| -> Result<u32, AemIssue> {
        if !digits(t) || t.len() > 4 {
            return Err(bad("a field is not a number"));
        }
        t.parse::<u32>().map_err(|_| bad("a field is not a number"))
    };
    let s = s.strip_suffix('Z').unwrap_or(s);
    let Some((date, time)) = s.split_once('T') else {
        return Err(bad("no 'T' between the date and the time"));
    };
    let date_parts: Vec<&str> = date.split('-').collect();
    let year_text = date_parts[0];
    if year_text.len() != 4 {
        return Err(bad("the year must have 4 digits"));
    }
    let year = num(year_text)? as i32;
    if !(AEM_YEARS.0..=AEM_YEARS.1).contains(&year) {
        return Err(bad(&format!(
            "year {year} is outside {} to {}",
            AEM_YEARS.0, AEM_YEARS.1
        )));
    }
    let leap = is_leap(year);
    let (month, day) = match date_parts.as_slice() {
        [_, m, d] if m.len() == 2 && d.len() == 2 => {
            let (m, d) = (num(m)?, num(d)?);
            if !(1..=12).contains(&m) {
                return Err(bad("month must be 01 to 12"));
            }
            let mi = m as usize;
            let len = u32::from(CUMULATIVE_DAYS[mi] - CUMULATIVE_DAYS[mi - 1])
                + u32::from(leap && m == 2);
            if !(1..=len).contains(&d) {
                return Err(bad("no such day in that month"));
            }
            (m, d)
        }
        [_, doy] if doy.len() == 3 => {
            let doy = num(doy)?;
            let days = 365 + u32::from(leap);
            if !(1..=days).contains(&doy) {
                return Err(bad("day of year must be 001 to 365 (366 in leap years)"));
            }
            let mut m = 1usize;
            let cum = |i: usize| u32::from(CUMULATIVE_DAYS[i]) + u32::from(leap && i >= 2);
            while doy > cum(m) {
                m += 1;
            }
            (m as u32, doy - cum(m - 1))
        }
        _ => return Err(bad("the date is neither YYYY-MM-DD nor YYYY-DDD")),
    };
    let (hms, frac) = match time.split_once('.') {
        Some((a, f)) => (a, Some(f)),
        None => (time, None),
    };
    let hms_parts: Vec<&str> = hms.split(':').collect();
    let [h, mi, sec] = hms_parts.as_slice() else {
        return Err(bad("the time is not hh:mm:ss"));
    };
    if h.len() != 2 || mi.len() != 2 || sec.len() != 2 {
        return Err(bad("hours, minutes and seconds take two digits each"));
    }
    let (h, mi, sec) = (num(h)?, num(mi)?, num(sec)?);
    if h > 23 || mi > 59 || sec > 60 {
        return Err(bad("hour, minute or second out of range"));
    }
    if sec == 60 && (ts != AemTimeSystem::Utc || h != 23 || mi != 59) {
        return Err(bad("second 60 is only a UTC leap second at 23:59"));
    }
    let ns = match frac {
        None => 0,
        Some(f) => {
            if !digits(f) {
                return Err(bad("the fraction of a second is not digits"));
            }
            let kept = &f[..f.len().min(9)];
            let mut v: u32 = kept.parse().map_err(|_| bad("bad fraction"))?;
            for _ in kept.len()..9 {
                v *= 10;
            }
            v
        }
    };
    let sec_used = if sec == 60 { 59 } else { sec };
    let e = Epoch::maybe_from_gregorian(
        year,
        month as u8,
        day as u8,
        h as u8,
        mi as u8,
        sec_used as u8,
        ns,
        ts.scale(),
    )
    .map_err(|e| bad(&format!("hifitime says: {e}")))?
    // In TAI, so that differences and sums count leap seconds (hifitime
    // subtracts two UTC-scale epochs without them).
    .to_time_scale(TimeScale::TAI);
    Ok(if sec == 60 {
        e + Duration::from_seconds(1.0)
    } else {
        e
    })
}

impl Aem {
    /// The attitude as a [`SampledAttitude`] in the mean equator and
    /// equinox of date, on the time axis of seconds since `epoch`: each
    /// record's `q_frame_a_from_body` becomes `q_mod_from_body =
    /// q_mod_from_frame_a(t) ⊗ q_frame_a_from_body` (precession at the
    /// record's epoch; see the module docs), each block a segment with its
    /// interpolation, and the useable span `USEABLE_START_TIME ..
    /// USEABLE_STOP_TIME` (default `START_TIME .. STOP_TIME`) clipped to
    /// the block's first and last data lines.
    ///
    /// ```
    /// use adkit::attitude::AttitudeProfile;
    /// use adkit::io::aem::parse_aem;
    /// let text = "CCSDS_AEM_VERS = 2.0\nCREATION_DATE = 2026-01-01T00:00:00\nORIGINATOR = ME\n\
    ///     META_START\nOBJECT_NAME = SAT\nOBJECT_ID = 2026-001A\nREF_FRAME_A = MOD\n\
    ///     REF_FRAME_B = SC_BODY_1\nTIME_SYSTEM = TT\nSTART_TIME = 2026-080T12:00:00\n\
    ///     STOP_TIME = 2026-080T12:01:40\nATTITUDE_TYPE = QUATERNION\nMETA_STOP\nDATA_START\n\
    ///     2026-080T12:00:00 0 0 0 1\n2026-080T12:01:40 0 0 0.0499792 0.9987503\nDATA_STOP\n";
    /// let aem = parse_aem(text).unwrap();
    /// let epoch = aem.segments[0].records[0].epoch;
    /// let p = aem.to_sampled(epoch).unwrap();
    /// // 0.1 rad about z in 100 s: 1 mrad/s, and 0.05 rad halfway.
    /// assert!((p.body_rate_body(50.0).z - 1e-3).abs() < 1e-9);
    /// assert!((p.q_eci_from_body(50.0).angle() - 0.05).abs() < 1e-7);
    /// assert!(p.check_covers(0.0, 100.0).is_ok() && p.check_covers(0.0, 101.0).is_err());
    /// ```
    pub fn to_sampled(&self, epoch: Epoch) -> Result<SampledAttitude, AemError> {
        // Differences in TAI count leap seconds.
        let epoch_tai = epoch.to_time_scale(TimeScale::TAI);
        let secs = |e: Epoch| (e.to_time_scale(TimeScale::TAI) - epoch_tai).to_seconds();
        let mut segments = Vec::with_capacity(self.segments.len());
        for seg in &self.segments {
            let m = &seg.metadata;
            let mut t_s = Vec::with_capacity(seg.records.len());
            let mut q = Vec::with_capacity(seg.records.len());
            for r in &seg.records {
                t_s.push(secs(r.epoch));
                q.push(m.ref_frame_a.q_mod_from_frame(r.epoch) * r.q_frame_a_from_body);
            }
            let first = seg.records[0].epoch;
            let last = seg.records[seg.records.len() - 1].epoch;
            let a = m.useable_start_time.unwrap_or(m.start_time).max(first);
            let b = m.useable_stop_time.unwrap_or(m.stop_time).min(last);
            if b < a {
                return Err(at(
                    m.line,
                    AemIssue::Inconsistent(
                        "the useable span holds no time between the block's first and last data lines"
                            .into(),
                    ),
                ));
            }
            let sampled = SampledSegment::new(t_s, q, m.interpolation, Some((secs(a), secs(b))))
                .map_err(|e| match e {
                    // Distinct tags can still coincide on the f64 axis far
                    // from `epoch`; name the line.
                    SampledError::NonIncreasing { index, .. } => at(
                        seg.records[index].line,
                        AemIssue::Inconsistent(format!(
                            "time tag is not after the previous one on the mission time axis \
                             (seconds since {epoch})"
                        )),
                    ),
                    other => AemError::Sampled(other),
                })?;
            segments.push(sampled);
        }
        Ok(SampledAttitude::new(InertialFrame::MeanOfDate, segments)?)
    }
}

/// What to write in an AEM besides the attitude ([`write_aem`]).
#[derive(Debug, Clone, PartialEq)]
pub struct AemWriteOptions {
    /// `CCSDS_AEM_VERS`.
    pub version: AemVersion,
    /// `CREATION_DATE` (written in UTC). The caller passes it, so that the
    /// same inputs give the same file.
    pub creation_date: Epoch,
    /// `ORIGINATOR`.
    pub originator: String,
    /// `OBJECT_NAME`.
    pub object_name: String,
    /// `OBJECT_ID`.
    pub object_id: String,
    /// `CENTER_NAME` (for example `EARTH`), if any.
    pub center_name: Option<String>,
    /// `REF_FRAME_A`.
    pub ref_frame_a: AemFrame,
    /// `REF_FRAME_B`, the body (for example `SC_BODY_1`).
    pub ref_frame_b: String,
    /// `TIME_SYSTEM` of the time tags.
    pub time_system: AemTimeSystem,
    /// `QUATERNION_TYPE` (1.0 only; 2.0 is always LAST).
    pub quaternion_type: QuaternionType,
    /// `INTERPOLATION_METHOD` / `_DEGREE`: SLERP is written `LINEAR`.
    pub interpolation: Interpolation,
    /// Header `COMMENT` lines.
    pub comments: Vec<String>,
}

impl AemWriteOptions {
    /// Defaults: version 1.0, EME2000 to `SC_BODY_1`, UTC, scalar last,
    /// SLERP (`LINEAR`), centre `EARTH`.
    pub fn new(object_name: &str, object_id: &str, originator: &str, creation_date: Epoch) -> Self {
        Self {
            version: AemVersion::V1,
            creation_date,
            originator: originator.to_string(),
            object_name: object_name.to_string(),
            object_id: object_id.to_string(),
            center_name: Some("EARTH".to_string()),
            ref_frame_a: AemFrame::Eme2000,
            ref_frame_b: "SC_BODY_1".to_string(),
            time_system: AemTimeSystem::Utc,
            quaternion_type: QuaternionType::Last,
            interpolation: Interpolation::Slerp,
            comments: Vec::new(),
        }
    }
}

/// Checks a KVN value: non-empty, one line, printable ASCII.
fn check_value(what: &str, v: &str) -> Result<(), AemError> {
    if v.trim().is_empty() || !v.bytes().all(|b| (b' '..=b'~').contains(&b)) {
        return Err(AemError::Write(format!(
            "{what} \"{}\" must be non-empty printable ASCII on one line",
            v.escape_default()
        )));
    }
    Ok(())
}

/// Writes an AEM (KVN, one metadata block, `ATTITUDE_TYPE = QUATERNION`)
/// of `profile` sampled at `times_s` (strictly increasing seconds since
/// `epoch`, at most [`MAX_AEM_RECORDS`]). `profile_frame` is the frame of
/// its `q_eci_from_body`: mean of date (or TEME, taken as mean of date);
/// the seasonal sun-fixed frame has no date and is refused. Time tags carry
/// 9 decimals (hifitime's nanosecond), quaternion components 15, so a
/// write-read round trip keeps the nodes to about 1e-15 rad.
///
/// ```
/// use adkit::attitude::{EulerOffsets, LvlhHold};
/// use adkit::frame::InertialFrame;
/// use adkit::io::aem::{parse_aem, write_aem, AemWriteOptions};
/// use adkit::orbit::CircularOrbit;
/// let epoch = adkit::time::parse_epoch("2026-03-20T12:00:00 UTC").unwrap();
/// let hold = LvlhHold::new(CircularOrbit::from_ltan(685.0, 1.7, 10.5), EulerOffsets::default());
/// let times: Vec<f64> = (0..10).map(|i| i as f64 * 60.0).collect();
/// let opts = AemWriteOptions::new("SAT", "2026-001A", "ADKIT", epoch);
/// let text = write_aem(&hold, InertialFrame::MeanOfDate, epoch, &times, &opts).unwrap();
/// assert!(text.starts_with("CCSDS_AEM_VERS = 1.0\n"));
/// assert_eq!(parse_aem(&text).unwrap().segments[0].records.len(), 10);
/// ```
pub fn write_aem(
    profile: &dyn AttitudeProfile,
    profile_frame: InertialFrame,
    epoch: Epoch,
    times_s: &[f64],
    options: &AemWriteOptions,
) -> Result<String, AemError> {
    if profile_frame == InertialFrame::PaperSunFixed {
        return Err(AemError::Write(
            "the seasonal sun-fixed frame has no date; only dated (mean-of-date or TEME) \
             attitudes can be written"
                .into(),
        ));
    }
    if times_s.is_empty() {
        return Err(AemError::Write("no sample times".into()));
    }
    if times_s.len() > MAX_AEM_RECORDS {
        return Err(AemError::Write(format!(
            "{} sample times, more than {MAX_AEM_RECORDS}",
            times_s.len()
        )));
    }
    for (i, w) in times_s.windows(2).enumerate() {
        if w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater) {
            return Err(AemError::Write(format!(
                "sample times must increase strictly: time {} ({} s) after {} s",
                i + 1,
                w[1],
                w[0]
            )));
        }
    }
    if !times_s.iter().all(|t| t.is_finite()) {
        return Err(AemError::Write("a sample time is not finite".into()));
    }
    let o = options;
    for (what, v) in [
        ("ORIGINATOR", o.originator.as_str()),
        ("OBJECT_NAME", o.object_name.as_str()),
        ("OBJECT_ID", o.object_id.as_str()),
        ("REF_FRAME_B", o.ref_frame_b.as_str()),
    ] {
        check_value(what, v)?;
    }
    if let Some(c) = &o.center_name {
        check_value("CENTER_NAME", c)?;
    }
    for c in &o.comments {
        if !c.bytes().all(|b| (b' '..=b'~').contains(&b)) {
            return Err(AemError::Write(format!(
                "COMMENT \"{}\" must be printable ASCII on one line",
                c.escape_default()
            )));
        }
    }
    if NOT_BODY_FRAMES
        .iter()
        .any(|f| f.eq_ignore_ascii_case(&o.ref_frame_b))
    {
        return Err(AemError::Write(format!(
            "REF_FRAME_B = {} is not a body frame",
            o.ref_frame_b
        )));
    }
    // Sums in TAI count leap seconds.
    let epoch_tai = epoch.to_time_scale(TimeScale::TAI);
    let epochs: Vec<Epoch> = times_s
        .iter()
        .map(|&t| epoch_tai + Duration::from_seconds(t))
        .collect();
    for e in [epochs[0], epochs[epochs.len() - 1], o.creation_date] {
        let y = e.to_gregorian(o.time_system.scale()).0;
        if !(AEM_YEARS.0..=AEM_YEARS.1).contains(&y) {
            return Err(AemError::Write(format!(
                "year {y} is outside {} to {}",
                AEM_YEARS.0, AEM_YEARS.1
            )));
        }
    }
    let ts = o.time_system;
    let mut s = String::with_capacity(400 + 80 * times_s.len());
    let v1 = o.version == AemVersion::V1;
    // Writing to a String cannot fail.
    let _ = writeln!(s, "CCSDS_AEM_VERS = {}", o.version.text());
    for c in &o.comments {
        let _ = writeln!(s, "COMMENT {c}");
    }
    let _ = writeln!(
        s,
        "CREATION_DATE = {}",
        show(o.creation_date, AemTimeSystem::Utc)
    );
    let _ = writeln!(s, "ORIGINATOR = {}", o.originator);
    s.push('\n');
    s.push_str("META_START\n");
    let _ = writeln!(s, "OBJECT_NAME = {}", o.object_name);
    let _ = writeln!(s, "OBJECT_ID = {}", o.object_id);
    if let Some(c) = &o.center_name {
        let _ = writeln!(s, "CENTER_NAME = {c}");
    }
    let _ = writeln!(s, "REF_FRAME_A = {}", o.ref_frame_a.name());
    let _ = writeln!(s, "REF_FRAME_B = {}", o.ref_frame_b);
    if v1 {
        s.push_str("ATTITUDE_DIR = A2B\n");
    }
    let _ = writeln!(s, "TIME_SYSTEM = {}", ts.name());
    let _ = writeln!(s, "START_TIME = {}", show(epochs[0], ts));
    let _ = writeln!(s, "STOP_TIME = {}", show(epochs[epochs.len() - 1], ts));
    s.push_str("ATTITUDE_TYPE = QUATERNION\n");
    let first = v1 && o.quaternion_type == QuaternionType::First;
    if v1 {
        let _ = writeln!(
            s,
            "QUATERNION_TYPE = {}",
            if first { "FIRST" } else { "LAST" }
        );
    }
    match o.interpolation {
        Interpolation::Slerp => {
            s.push_str("INTERPOLATION_METHOD = LINEAR\nINTERPOLATION_DEGREE = 1\n");
        }
        Interpolation::Lagrange { degree } => {
            let _ = writeln!(
                s,
                "INTERPOLATION_METHOD = LAGRANGE\nINTERPOLATION_DEGREE = {degree}"
            );
        }
    }
    s.push_str("META_STOP\n\nDATA_START\n");
    for (&t, &e) in times_s.iter().zip(&epochs) {
        let q_mod_from_body = profile.q_eci_from_body(t);
        let q = o.ref_frame_a.q_mod_from_frame(e).inverse() * q_mod_from_body;
        // A2B: [Q1, Q2, Q3, QC] = [x, y, z, w] of q_a_from_body.
        let (w, x, y, z) = (q.w, q.i, q.j, q.k);
        if ![w, x, y, z].iter().all(|c| c.is_finite()) {
            return Err(AemError::Write(format!(
                "the attitude at t = {t} s is not finite"
            )));
        }
        let tag = show(e, ts);
        // A tag must read back as its instant (not so in UTC inside a leap
        // second, which hifitime does not label 23:59:60).
        let back = parse_epoch(&tag, ts).ok().map(|b| (b - e).abs());
        if back.is_none_or(|d| d > Duration::from_nanoseconds(2.0)) {
            return Err(AemError::Write(format!(
                "the sample at t = {t} s cannot be tagged in {} (a leap second?); use TAI or TT",
                ts.name()
            )));
        }
        if first {
            let _ = writeln!(s, "{tag} {w:.15} {x:.15} {y:.15} {z:.15}");
        } else {
            let _ = writeln!(s, "{tag} {x:.15} {y:.15} {z:.15} {w:.15}");
        }
    }
    s.push_str("DATA_STOP\n");
    Ok(s)
}

#[cfg(test)]
mod tests;
