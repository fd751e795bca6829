//! Sweeps across machines: a sweep split into shards (shard `K` of `N`
//! holds the designs `i` with `i mod N = K`), each run anywhere as its own
//! process, and the exact merge of the shards back into the sweep one
//! process would have run ([`super::run`]).
//!
//! A shard is written as four text files ([`SweepShard::files`]), which
//! [`ShardRecord::parse`] and [`SweepShard::from_files`] read back:
//!
//! - `rows.json`: the shard's rows in design order, each with its design
//!   number, swept values and metrics, or its error message. Every number
//!   is kept exactly: a finite `f64` as a JSON number that reads back to
//!   the same bits (the shortest such text), a non-finite one as the string
//!   `"NaN"`, `"inf"` or `"-inf"` (a NaN whose bits are not those of
//!   `f64::NAN` as `"NaN:0x…"` with its 16 hex digits). A swept value is
//!   tagged with its TOML type: `{"float": 2.9e-6}`, `{"integer": 3}`,
//!   `{"bool": true}`, `{"string": "x"}`.
//! - `spec.json`: the expanded spec (origin, mode, keys with all their
//!   values, encoded as in `rows.json`).
//! - `scenario.toml`: the scenario file as it was read.
//! - `shard.json`: the format tag [`FORMAT`], the shard `K` of `N`, the
//!   design count, where the scenario was read from (error rows name it),
//!   the command line's `--set`s in order, and the SHA-256 of each other
//!   file, taken over a preamble of the format, layout, scenario origin and
//!   `--set`s, then the file's name and text: a digest ties the file to the
//!   layout. The digests catch edits and mix-ups, not someone who rewrites
//!   every file consistently (that would need a secret key).
//!
//! [`merge`] refuses a set that is not one sweep's `N` shards, each once,
//! run from one spec, scenario (text and origin) and list of `--set`s. Its
//! result is [`super::run`]'s: every row is the row the whole sweep makes
//! of that design ([`super::run_designs`]) and is read back exactly, so
//! the tables, CSV and JSON made from it are byte for byte those of one
//! run.
//!
//! ```
//! use adkit::scenario::{load_sweep_spec, ScenarioSource, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
//! use adkit::study::sweep::{self, shards};
//! let spec = load_sweep_spec("spec.toml", r#"
//!     [sweep]
//!     [sweep.keys]
//!     "gyro.arw_deg_per_sqrt_s_3sigma" = [2.9e-6, -1.0, 5.9e-6]
//! "#).unwrap();
//! let set = ["covariance.orbits=1".to_string(), "keepout.step_s=30".to_string()];
//! // Two shards, each written to its files and read back (as on other machines).
//! let read_back: Vec<shards::SweepShard> = (0..2)
//!     .map(|k| {
//!         let shard = shards::Shard::new(k, 2).unwrap();
//!         let s = shards::SweepShard::run(
//!             EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &set, &spec, shard, &|| {},
//!         ).unwrap();
//!         let files: std::collections::HashMap<_, _> = s.files().into_iter().collect();
//!         let record = shards::ShardRecord::parse(&files[shards::RECORD_FILE]).unwrap();
//!         shards::SweepShard::from_files(
//!             &record,
//!             &files[shards::ROWS_FILE],
//!             &files[shards::SPEC_FILE],
//!             &files[shards::SCENARIO_FILE],
//!         ).unwrap()
//!     })
//!     .collect();
//! let merged = shards::merge(&read_back).unwrap();
//! let source = ScenarioSource::parse(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML).unwrap();
//! assert_eq!(merged, sweep::run(&source, &set, &spec, &|| {}).unwrap());
//! // The design with a negative ARW is an error row, its message kept.
//! assert!(merged.rows[1].outcome.is_err());
//! // One shard alone is refused: shard 1 of 2 is missing.
//! assert!(shards::merge(&read_back[..1]).is_err());
//! ```

use serde_json::{json, Map, Value};
use sha2::{Digest, Sha256};

use super::{CaseHeadline, DesignMetrics, KeepoutMargins, SweepResult, SweepRow};
use crate::covariance::{EstimatedState, StateChoice, StateSigma, StateUnit};
use crate::requirements::{RequirementKind, RequirementVerdict, WorstCase};
use crate::scenario::{ScenarioError, ScenarioSource, SweepKey, SweepMode, SweepSpec, SweepValue};

/// The format tag of `shard.json` (also the first line of every digested
/// text).
pub const FORMAT: &str = "adkit-sweep-shard-v1";
/// The record: layout, provenance and digests.
pub const RECORD_FILE: &str = "shard.json";
/// The shard's rows.
pub const ROWS_FILE: &str = "rows.json";
/// The expanded spec.
pub const SPEC_FILE: &str = "spec.json";
/// The scenario file as read.
pub const SCENARIO_FILE: &str = "scenario.toml";

/// Shard `index` of `count`: the designs `i` with `i mod count = index`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// `K`, below `count`.
    pub index: u64,
    /// `N`, at least 1.
    pub count: u64,
}

impl Shard {
    /// Shard `index` of `count` (`index < count`).
    pub fn new(index: u64, count: u64) -> Result<Shard, crate::study::montecarlo::ShardError> {
        if count == 0 || index >= count {
            return Err(crate::study::montecarlo::ShardError);
        }
        Ok(Shard { index, count })
    }

    /// Parses `K/N` (as `--shard` takes it; as the Monte Carlo's shards).
    pub fn parse(s: &str) -> Result<Shard, crate::study::montecarlo::ShardError> {
        let (index, count) = crate::study::montecarlo::parse_shard(s)?;
        Ok(Shard { index, count })
    }

    /// The design numbers this shard holds of a sweep of `total` designs,
    /// in order.
    pub fn designs(self, total: usize) -> Vec<usize> {
        (0..total).filter(|&i| self.holds(i)).collect()
    }

    /// Whether design `i` is this shard's.
    pub fn holds(self, i: usize) -> bool {
        i as u64 % self.count == self.index
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// One shard of a sweep with what it was run from.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepShard {
    /// Which shard.
    pub shard: Shard,
    /// The whole sweep's spec.
    pub spec: SweepSpec,
    /// The scenario's origin (its file name as messages show it, or the
    /// embedded default's).
    pub scenario_origin: String,
    /// The scenario file's text as read.
    pub scenario: String,
    /// The command line's `--set`s, applied before each design's values.
    pub set: Vec<String>,
    /// The shard's rows, in design order.
    pub rows: Vec<SweepRow>,
}

impl SweepShard {
    /// Runs shard `shard` of the sweep `spec` over the scenario file
    /// `scenario` (read from `scenario_origin`) with the `--set`s `set`:
    /// the rows [`super::run`] makes of those designs. `done` is called
    /// once per finished design.
    pub fn run(
        scenario_origin: &str,
        scenario: &str,
        set: &[String],
        spec: &SweepSpec,
        shard: Shard,
        done: &(dyn Fn() + Sync),
    ) -> Result<SweepShard, ScenarioError> {
        let source = ScenarioSource::parse(scenario_origin, scenario)?;
        let designs = shard.designs(spec.design_count());
        let rows = super::run_designs(&source, set, spec, &designs, done)?;
        Ok(SweepShard {
            shard,
            spec: spec.clone(),
            scenario_origin: scenario_origin.to_string(),
            scenario: scenario.to_string(),
            set: set.to_vec(),
            rows,
        })
    }

    /// The shard's files, `(name, text)`: [`ROWS_FILE`], [`SPEC_FILE`],
    /// [`SCENARIO_FILE`] and [`RECORD_FILE`].
    pub fn files(&self) -> Vec<(&'static str, String)> {
        let rows = rows_text(&self.rows);
        let spec = spec_text(&self.spec);
        let layout = self.layout();
        let record = json!({
            "format": FORMAT,
            "shard": self.shard.index,
            "shard_count": self.shard.count,
            "designs_total": layout.designs_total,
            "scenario_origin": self.scenario_origin,
            "set": self.set,
            "rows_sha256": layout.digest(ROWS_FILE, &rows),
            "spec_sha256": layout.digest(SPEC_FILE, &spec),
            "scenario_sha256": layout.digest(SCENARIO_FILE, &self.scenario),
        });
        let record = serde_json::to_string_pretty(&record).expect("JSON of a record") + "\n";
        vec![
            (ROWS_FILE, rows),
            (SPEC_FILE, spec),
            (SCENARIO_FILE, self.scenario.clone()),
            (RECORD_FILE, record),
        ]
    }

    fn layout(&self) -> Layout<'_> {
        Layout {
            shard: self.shard,
            designs_total: self.spec.design_count() as u64,
            scenario_origin: &self.scenario_origin,
            set: &self.set,
        }
    }

    /// A shard from its files: the record (parsed), `rows.json`,
    /// `spec.json` and `scenario.toml`. Refuses a file whose digest is not
    /// the record's (edited after the run), a file that is not what its
    /// name says, and rows that are not the shard's designs of the spec
    /// with their values.
    pub fn from_files(
        record: &ShardRecord,
        rows: &str,
        spec: &str,
        scenario: &str,
    ) -> Result<SweepShard, ReadError> {
        let layout = Layout {
            shard: record.shard,
            designs_total: record.designs_total,
            scenario_origin: &record.scenario_origin,
            set: &record.set,
        };
        let edited: Vec<(&'static str, &str)> = [
            (ROWS_FILE, "rows_sha256", &record.rows_sha256, rows),
            (SPEC_FILE, "spec_sha256", &record.spec_sha256, spec),
            (
                SCENARIO_FILE,
                "scenario_sha256",
                &record.scenario_sha256,
                scenario,
            ),
        ]
        .into_iter()
        .filter(|(file, _, want, text)| layout.digest(file, text) != **want)
        .map(|(file, field, _, _)| (file, field))
        .collect();
        match edited.as_slice() {
            [] => {}
            // No digest matches: the layout or provenance the digests cover
            // was edited.
            [_, _, _] => {
                return Err(ReadError::new(
                    RECORD_FILE,
                    format!(
                        "edited after the run (no digest matches its shard, shard_count, designs_total, scenario_origin and set: each covers them with {ROWS_FILE}, {SPEC_FILE} or {SCENARIO_FILE})"
                    ),
                ))
            }
            [(file, field), ..] => {
                return Err(ReadError::new(
                    file,
                    format!("edited after the run (its SHA-256 does not match {field} in {RECORD_FILE})"),
                ))
            }
        }
        let spec = spec_from_text(spec).map_err(|e| ReadError::new(SPEC_FILE, e))?;
        if spec.design_count() as u64 != record.designs_total {
            return Err(ReadError::new(
                RECORD_FILE,
                format!(
                    "designs_total = {} but {SPEC_FILE} makes {} designs",
                    record.designs_total,
                    spec.design_count()
                ),
            ));
        }
        let rows = rows_from_text(rows).map_err(|e| ReadError::new(ROWS_FILE, e))?;
        let s = SweepShard {
            shard: record.shard,
            spec,
            scenario_origin: record.scenario_origin.clone(),
            scenario: scenario.to_string(),
            set: record.set.clone(),
            rows,
        };
        s.check_rows().map_err(|e| ReadError::new(ROWS_FILE, e))?;
        Ok(s)
    }

    /// Checks that the rows are this shard's designs of the spec, in
    /// order, each with its values.
    pub fn check_rows(&self) -> Result<(), String> {
        let want = self.shard.designs(self.spec.design_count());
        if self.rows.len() != want.len() {
            return Err(format!(
                "{} rows, but shard {} of a sweep of {} designs holds {}",
                self.rows.len(),
                self.shard,
                self.spec.design_count(),
                want.len()
            ));
        }
        for (k, (row, &i)) in self.rows.iter().zip(&want).enumerate() {
            if row.index != i {
                return Err(format!(
                    "rows[{k}] is design {}, but the shard's row {k} is design {i} (the designs i with i mod {} = {}, in order)",
                    row.index, self.shard.count, self.shard.index
                ));
            }
            let values: Vec<Value> = row.values.iter().map(value_json).collect();
            let spec_values: Vec<Value> = self.spec.design(i).into_iter().map(value_json).collect();
            if values != spec_values {
                return Err(format!(
                    "rows[{k}] (design {i}) holds the values {} but the spec's design {i} has {}",
                    Value::Array(values),
                    Value::Array(spec_values)
                ));
            }
        }
        Ok(())
    }
}

/// What a digest covers besides the file: the layout and provenance.
struct Layout<'a> {
    shard: Shard,
    designs_total: u64,
    scenario_origin: &'a str,
    set: &'a [String],
}

impl Layout<'_> {
    /// SHA-256 (hex) of the preamble, the file's name and its text.
    fn digest(&self, name: &str, text: &str) -> String {
        let mut h = Sha256::new();
        h.update(format!(
            "{FORMAT}\nshard={}\ndesigns_total={}\nscenario_origin={}\nset={}\n{name}\n",
            self.shard,
            self.designs_total,
            Value::String(self.scenario_origin.to_string()),
            json!(self.set),
        ));
        h.update(text.as_bytes());
        h.finalize().iter().map(|b| format!("{b:02x}")).collect()
    }
}

/// The parsed `shard.json`.
#[derive(Debug, Clone, PartialEq)]
pub struct ShardRecord {
    /// Which shard.
    pub shard: Shard,
    /// The sweep's design count.
    pub designs_total: u64,
    /// Where the scenario was read from.
    pub scenario_origin: String,
    /// The `--set`s.
    pub set: Vec<String>,
    /// Digest of `rows.json`.
    pub rows_sha256: String,
    /// Digest of `spec.json`.
    pub spec_sha256: String,
    /// Digest of `scenario.toml`.
    pub scenario_sha256: String,
}

impl ShardRecord {
    /// Parses `shard.json`: its format tag first (a Monte Carlo shard's
    /// record is named as such), then every field.
    pub fn parse(text: &str) -> Result<ShardRecord, ReadError> {
        let err = |m: String| ReadError::new(RECORD_FILE, m);
        let v: Value = serde_json::from_str(text)
            .map_err(|e| err(format!("not a sweep shard record: {e}")))?;
        if v["format"] != FORMAT {
            return Err(err(format!(
                "format = {}; expected \"{FORMAT}\" (a folder of `adkit sweep --shard K/N --out DIR`)",
                v["format"]
            )));
        }
        let at = At::root(&v);
        let digest = |f: &str| -> Result<String, String> {
            let s = at.get(f)?.str()?;
            if s.len() == 64 && s.bytes().all(|b| b.is_ascii_hexdigit()) {
                Ok(s)
            } else {
                Err(format!("{f}: not a SHA-256 (64 hex digits)"))
            }
        };
        let record = || -> Result<ShardRecord, String> {
            let (index, count) = (at.get("shard")?.u64()?, at.get("shard_count")?.u64()?);
            let shard = Shard::new(index, count).map_err(|_| {
                format!(
                    "shard = {index}, shard_count = {count}: the shard must be below shard_count"
                )
            })?;
            Ok(ShardRecord {
                shard,
                designs_total: at.get("designs_total")?.u64()?,
                scenario_origin: at.get("scenario_origin")?.str()?,
                set: at
                    .get("set")?
                    .array()?
                    .iter()
                    .map(At::str)
                    .collect::<Result<Vec<_>, _>>()?,
                rows_sha256: digest("rows_sha256")?,
                spec_sha256: digest("spec_sha256")?,
                scenario_sha256: digest("scenario_sha256")?,
            })
        };
        record().map_err(err)
    }
}

/// A shard file that cannot be taken: the file and what is wrong.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{file}: {message}")]
pub struct ReadError {
    /// The file ([`RECORD_FILE`], [`ROWS_FILE`], ...).
    pub file: &'static str,
    /// What is wrong with it.
    pub message: String,
}

impl ReadError {
    fn new(file: &'static str, message: impl Into<String>) -> Self {
        ReadError {
            file,
            message: message.into(),
        }
    }
}

/// How a shard differs from the first shard of a merge.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Difference {
    /// Another shard count `N`.
    ShardCount {
        /// This shard.
        this: Shard,
        /// The first shard.
        first: Shard,
    },
    /// Another spec (mode, keys or values).
    Spec,
    /// Another scenario file text.
    Scenario,
    /// The scenario read from elsewhere (error rows name the file).
    ScenarioOrigin {
        /// This shard's.
        this: String,
        /// The first shard's.
        first: String,
    },
    /// Other `--set`s.
    Set {
        /// This shard's.
        this: Vec<String>,
        /// The first shard's.
        first: Vec<String>,
    },
}

/// Why shards cannot be merged; `shard` and `first` are positions in the
/// list given to [`merge`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MergeError {
    /// No shard given.
    Empty,
    /// A shard run differently from the first one.
    Differs {
        /// The shard at fault.
        shard: usize,
        /// The first shard.
        first: usize,
        /// How.
        what: Difference,
    },
    /// A shard given twice.
    Duplicate {
        /// The second one.
        shard: usize,
        /// The first one.
        first: usize,
        /// Which shard both are.
        which: Shard,
    },
    /// Shards missing from the set.
    Missing {
        /// The first (at most 10) of their indices `K`.
        missing: Vec<u64>,
        /// How many are missing.
        missing_total: u64,
        /// `N`.
        count: u64,
        /// How many distinct shards were given.
        given: usize,
    },
    /// A shard whose rows are not its designs ([`SweepShard::check_rows`]).
    Rows {
        /// The shard.
        shard: usize,
        /// What is wrong.
        message: String,
    },
}

impl MergeError {
    /// The position of the shard at fault, when one is.
    pub fn shard(&self) -> Option<usize> {
        match self {
            MergeError::Differs { shard, .. }
            | MergeError::Duplicate { shard, .. }
            | MergeError::Rows { shard, .. } => Some(*shard),
            MergeError::Empty | MergeError::Missing { .. } => None,
        }
    }

    /// The message, naming the shards at positions `i` as `name(i)` (a
    /// folder). The shard at fault ([`MergeError::shard`]) is not named:
    /// the caller puts it first.
    pub fn describe(&self, name: &dyn Fn(usize) -> String) -> String {
        let sets = |s: &[String]| {
            if s.is_empty() {
                "no --set".to_string()
            } else {
                s.iter()
                    .map(|x| format!("--set {}", crate::message::show_unquoted(x, 80)))
                    .collect::<Vec<_>>()
                    .join(" ")
            }
        };
        match self {
            MergeError::Empty => "no shard given".into(),
            MergeError::Differs { first, what, .. } => {
                let f = name(*first);
                match what {
                    Difference::ShardCount { this, first } => format!(
                        "it is shard {this} but {f} is shard {first}: the shards of one sweep have one N"
                    ),
                    Difference::Spec => format!(
                        "it was run with a different sweep spec ({SPEC_FILE}) than {f}"
                    ),
                    Difference::Scenario => format!(
                        "it was run with a different scenario ({SCENARIO_FILE}) than {f}"
                    ),
                    Difference::ScenarioOrigin { this, first } => format!(
                        "its scenario was read as {} but that of {f} as {} (error rows name the file)",
                        crate::message::show_text(this),
                        crate::message::show_text(first)
                    ),
                    Difference::Set { this, first } => format!(
                        "it was run with {} but {f} with {}",
                        sets(this),
                        sets(first)
                    ),
                }
            }
            MergeError::Duplicate { first, which, .. } => format!(
                "it is shard {which}, as is {}: a shard given twice",
                name(*first)
            ),
            MergeError::Missing {
                missing,
                missing_total,
                count,
                given,
            } => {
                let mut list: Vec<String> =
                    missing.iter().map(|k| format!("{k}/{count}")).collect();
                if *missing_total > missing.len() as u64 {
                    list.push(format!("and {} more", missing_total - missing.len() as u64));
                }
                format!(
                    "{given} of {count} shards given (the sweep of {}); missing: {}",
                    name(0),
                    list.join(", ")
                )
            }
            MergeError::Rows { message, .. } => format!("{ROWS_FILE}: {message}"),
        }
    }
}

impl std::fmt::Display for MergeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = |i: usize| format!("shard #{}", i + 1);
        match self.shard() {
            Some(i) => write!(f, "{}: {}", name(i), self.describe(&name)),
            None => f.write_str(&self.describe(&name)),
        }
    }
}

impl std::error::Error for MergeError {}

/// Merges the shards of one sweep, in any order, into the whole sweep:
/// [`super::run`]'s result. Refuses shards of another shard count, spec,
/// scenario (text or origin) or `--set`s than the first, a shard given
/// twice, a missing shard, and rows that are not their shard's designs.
pub fn merge(shards: &[SweepShard]) -> Result<SweepResult, MergeError> {
    let first = shards.first().ok_or(MergeError::Empty)?;
    let first_spec = spec_text(&first.spec);
    // Shard index to its position in `shards`.
    let mut seen: std::collections::HashMap<u64, usize> = std::collections::HashMap::new();
    for (j, s) in shards.iter().enumerate() {
        let differs = |what| MergeError::Differs {
            shard: j,
            first: 0,
            what,
        };
        if s.shard.count != first.shard.count {
            return Err(differs(Difference::ShardCount {
                this: s.shard,
                first: first.shard,
            }));
        }
        if j > 0 && !same_spec(&spec_text(&s.spec), &first_spec) {
            return Err(differs(Difference::Spec));
        }
        if s.scenario != first.scenario {
            return Err(differs(Difference::Scenario));
        }
        if s.scenario_origin != first.scenario_origin {
            return Err(differs(Difference::ScenarioOrigin {
                this: s.scenario_origin.clone(),
                first: first.scenario_origin.clone(),
            }));
        }
        if s.set != first.set {
            return Err(differs(Difference::Set {
                this: s.set.clone(),
                first: first.set.clone(),
            }));
        }
        s.check_rows()
            .map_err(|message| MergeError::Rows { shard: j, message })?;
        if let Some(&p) = seen.get(&s.shard.index) {
            return Err(MergeError::Duplicate {
                shard: j,
                first: p,
                which: s.shard,
            });
        }
        seen.insert(s.shard.index, j);
    }
    let given = seen.len();
    if given as u64 != first.shard.count {
        let missing = (0..first.shard.count)
            .filter(|k| !seen.contains_key(k))
            .take(10)
            .collect();
        return Err(MergeError::Missing {
            missing,
            missing_total: first.shard.count - given as u64,
            count: first.shard.count,
            given,
        });
    }
    let mut rows: Vec<SweepRow> = shards.iter().flat_map(|s| s.rows.iter().cloned()).collect();
    rows.sort_by_key(|r| r.index);
    debug_assert!(rows.iter().enumerate().all(|(i, r)| r.index == i));
    Ok(SweepResult {
        spec: first.spec.clone(),
        rows,
    })
}

/// Whether two `spec.json` texts are one spec (mode, keys and values; the
/// origin, the file the spec was read from, does not make the rows).
fn same_spec(a: &str, b: &str) -> bool {
    let strip = |t: &str| {
        let mut v: Value = serde_json::from_str(t).unwrap_or(Value::Null);
        if let Some(o) = v.as_object_mut() {
            o.remove("origin");
        }
        v
    };
    strip(a) == strip(b)
}

// ---------------------------------------------------------------------
// Lossless JSON of the rows and the spec.

/// An `f64` exactly: a finite one as a JSON number (serde_json writes the
/// shortest text that reads back to the same bits, and reads it back so),
/// a non-finite one as a string.
pub fn f64_json(x: f64) -> Value {
    if x.is_finite() {
        return json!(x);
    }
    Value::String(if x.is_nan() {
        if x.to_bits() == f64::NAN.to_bits() {
            "NaN".into()
        } else {
            format!("NaN:0x{:016x}", x.to_bits())
        }
    } else if x > 0.0 {
        "inf".into()
    } else {
        "-inf".into()
    })
}

/// Reads back [`f64_json`].
pub fn f64_from_json(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::String(s) => match s.as_str() {
            "NaN" => Some(f64::NAN),
            "inf" => Some(f64::INFINITY),
            "-inf" => Some(f64::NEG_INFINITY),
            s => {
                let bits = u64::from_str_radix(s.strip_prefix("NaN:0x")?, 16).ok()?;
                let x = f64::from_bits(bits);
                x.is_nan().then_some(x)
            }
        },
        _ => None,
    }
}

/// A swept value, tagged with its TOML type.
pub fn value_json(v: &SweepValue) -> Value {
    match v {
        SweepValue::Float(x) => json!({ "float": f64_json(*x) }),
        SweepValue::Integer(i) => json!({ "integer": i }),
        SweepValue::Bool(b) => json!({ "bool": b }),
        SweepValue::String(s) => json!({ "string": s }),
    }
}

fn value_from(at: &At) -> Result<SweepValue, String> {
    let o = at.object()?;
    if o.len() != 1 {
        return Err(format!(
            "{}: expected one of {{\"float\": x}}, {{\"integer\": n}}, {{\"bool\": b}}, {{\"string\": s}}",
            at.path
        ));
    }
    if o.contains_key("float") {
        Ok(SweepValue::Float(at.get("float")?.f64()?))
    } else if o.contains_key("integer") {
        let v = at.get("integer")?;
        v.v.as_i64()
            .map(SweepValue::Integer)
            .ok_or_else(|| format!("{}: expected an integer", v.path))
    } else if o.contains_key("bool") {
        Ok(SweepValue::Bool(at.get("bool")?.bool()?))
    } else if o.contains_key("string") {
        Ok(SweepValue::String(at.get("string")?.str()?))
    } else {
        Err(format!(
            "{}: expected one of {{\"float\": x}}, {{\"integer\": n}}, {{\"bool\": b}}, {{\"string\": s}}",
            at.path
        ))
    }
}

/// `spec.json`: the expanded spec.
pub fn spec_json(spec: &SweepSpec) -> Value {
    let SweepSpec { origin, mode, keys } = spec;
    json!({
        "origin": origin,
        "mode": match mode {
            SweepMode::Grid => "grid",
            SweepMode::Zip => "zip",
        },
        "keys": keys
            .iter()
            .map(|SweepKey { path, values }| json!({
                "path": path,
                "values": values.iter().map(value_json).collect::<Vec<_>>(),
            }))
            .collect::<Vec<_>>(),
    })
}

fn spec_text(spec: &SweepSpec) -> String {
    serde_json::to_string_pretty(&spec_json(spec)).expect("JSON of a spec") + "\n"
}

/// Reads back [`spec_json`]'s text.
pub fn spec_from_text(text: &str) -> Result<SweepSpec, String> {
    let v: Value = serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
    let at = At::root(&v);
    let mode = match at.get("mode")?.str()?.as_str() {
        "grid" => SweepMode::Grid,
        "zip" => SweepMode::Zip,
        m => return Err(format!("mode = {m:?}: expected \"grid\" or \"zip\"")),
    };
    let keys = at
        .get("keys")?
        .array()?
        .iter()
        .map(|k| {
            Ok(SweepKey {
                path: k.get("path")?.str()?,
                values: k
                    .get("values")?
                    .array()?
                    .iter()
                    .map(value_from)
                    .collect::<Result<_, String>>()?,
            })
        })
        .collect::<Result<Vec<_>, String>>()?;
    if keys.is_empty() || keys.iter().any(|k| k.values.is_empty()) {
        return Err("keys: expected at least one key, each with at least one value".into());
    }
    if mode == SweepMode::Zip && keys.iter().any(|k| k.values.len() != keys[0].values.len()) {
        return Err("keys: the keys of a zip need lists of one length".into());
    }
    let spec = SweepSpec {
        origin: at.get("origin")?.str()?,
        mode,
        keys,
    };
    if spec.design_count() > crate::scenario::MAX_SWEEP_DESIGNS {
        return Err(format!(
            "{} designs; at most {}",
            spec.design_count(),
            crate::scenario::MAX_SWEEP_DESIGNS
        ));
    }
    Ok(spec)
}

fn sigma_json(s: &StateSigma) -> Value {
    let StateSigma {
        attitude_rad,
        bias_rad_per_s,
    } = s;
    json!({
        "attitude_rad": attitude_rad.map(f64_json),
        "bias_rad_per_s": bias_rad_per_s.map(f64_json),
    })
}

fn sigma_from(at: &At) -> Result<StateSigma, String> {
    Ok(StateSigma {
        attitude_rad: at.get("attitude_rad")?.f64s()?,
        bias_rad_per_s: at.get("bias_rad_per_s")?.f64s()?,
    })
}

fn estimated_json(e: &EstimatedState) -> Value {
    let EstimatedState {
        name,
        choice,
        unit,
        prior_sigma,
        filter_sigma,
        true_sigma,
    } = e;
    json!({
        "name": name,
        "choice": choice.as_str(),
        "unit": match unit {
            StateUnit::Ratio => "ratio",
            StateUnit::Radian => "radian",
        },
        "prior_sigma": f64_json(*prior_sigma),
        "filter_sigma": f64_json(*filter_sigma),
        "true_sigma": f64_json(*true_sigma),
    })
}

fn estimated_from(at: &At) -> Result<EstimatedState, String> {
    let choice = at.get("choice")?;
    let unit = at.get("unit")?;
    Ok(EstimatedState {
        name: at.get("name")?.str()?,
        choice: [
            StateChoice::Ignore,
            StateChoice::Consider,
            StateChoice::Estimate,
        ]
        .into_iter()
        .find(|c| c.as_str() == choice.str().unwrap_or_default())
        .ok_or_else(|| format!("{}: not a state choice", choice.path))?,
        unit: match unit.str()?.as_str() {
            "ratio" => StateUnit::Ratio,
            "radian" => StateUnit::Radian,
            _ => return Err(format!("{}: expected \"ratio\" or \"radian\"", unit.path)),
        },
        prior_sigma: at.get("prior_sigma")?.f64()?,
        filter_sigma: at.get("filter_sigma")?.f64()?,
        true_sigma: at.get("true_sigma")?.f64()?,
    })
}

fn case_json(c: &CaseHeadline) -> Value {
    let CaseHeadline {
        name,
        final_true_sigma,
        final_filter_sigma,
        peak_true_prior_sigma,
        peak_filter_prior_sigma,
        mean_error_peak_abs,
        estimated,
    } = c;
    json!({
        "name": name,
        "final_true_sigma": sigma_json(final_true_sigma),
        "final_filter_sigma": sigma_json(final_filter_sigma),
        "peak_true_prior_sigma": sigma_json(peak_true_prior_sigma),
        "peak_filter_prior_sigma": sigma_json(peak_filter_prior_sigma),
        "mean_error_peak_abs": mean_error_peak_abs.map(|m| m.map(f64_json)),
        "estimated": estimated.iter().map(estimated_json).collect::<Vec<_>>(),
    })
}

fn case_from(at: &At) -> Result<CaseHeadline, String> {
    let mean = at.get("mean_error_peak_abs")?;
    Ok(CaseHeadline {
        name: at.get("name")?.str()?,
        final_true_sigma: sigma_from(&at.get("final_true_sigma")?)?,
        final_filter_sigma: sigma_from(&at.get("final_filter_sigma")?)?,
        peak_true_prior_sigma: sigma_from(&at.get("peak_true_prior_sigma")?)?,
        peak_filter_prior_sigma: sigma_from(&at.get("peak_filter_prior_sigma")?)?,
        mean_error_peak_abs: if mean.v.is_null() {
            None
        } else {
            Some(mean.f64s()?)
        },
        estimated: at
            .get("estimated")?
            .array()?
            .iter()
            .map(estimated_from)
            .collect::<Result<_, _>>()?,
    })
}

const KINDS: [RequirementKind; 7] = [
    RequirementKind::SunKeepout,
    RequirementKind::EarthLimbKeepout,
    RequirementKind::MoonKeepout,
    RequirementKind::AttitudeKnowledge,
    RequirementKind::DriftKnowledge,
    RequirementKind::TrackersAvailable,
    RequirementKind::MoonOutage,
];

fn worst_case_json(w: &WorstCase) -> Value {
    match w {
        WorstCase::Scan { attitude, season } => {
            json!({ "scan": { "attitude": attitude, "season": season } })
        }
        WorstCase::EverySeason { attitude } => json!({ "every_season": { "attitude": attitude } }),
        WorstCase::CovariancePeak { case } => json!({ "covariance_peak": { "case": case } }),
        WorstCase::DatedInstant { t_s } => json!({ "dated_instant": { "t_s": f64_json(*t_s) } }),
        WorstCase::Dated { interval } => {
            let crate::interval::Interval { start_s, end_s } = interval;
            json!({ "dated": { "start_s": f64_json(*start_s), "end_s": f64_json(*end_s) } })
        }
        WorstCase::None => json!("none"),
    }
}

fn worst_case_from(at: &At) -> Result<WorstCase, String> {
    if at.v == "none" {
        return Ok(WorstCase::None);
    }
    let o = at.object()?;
    let (tag, _) = o
        .iter()
        .next()
        .filter(|_| o.len() == 1)
        .ok_or_else(|| format!("{}: expected \"none\" or an object of one key", at.path))?;
    let x = at.get(tag)?;
    Ok(match tag.as_str() {
        "scan" => WorstCase::Scan {
            attitude: x.get("attitude")?.str()?,
            season: x.get("season")?.str()?,
        },
        "every_season" => WorstCase::EverySeason {
            attitude: x.get("attitude")?.str()?,
        },
        "covariance_peak" => WorstCase::CovariancePeak {
            case: x.get("case")?.str()?,
        },
        "dated_instant" => WorstCase::DatedInstant {
            t_s: x.get("t_s")?.f64()?,
        },
        "dated" => WorstCase::Dated {
            interval: crate::interval::Interval {
                start_s: x.get("start_s")?.f64()?,
                end_s: x.get("end_s")?.f64()?,
            },
        },
        t => return Err(format!("{}: unknown worst case {t:?}", at.path)),
    })
}

fn verdict_json(v: &RequirementVerdict) -> Value {
    let RequirementVerdict {
        kind,
        subject,
        required,
        achieved,
        margin,
        passed,
        worst_case,
        cases_failing,
        cases_total,
    } = v;
    json!({
        "kind": kind.key_name(),
        "subject": subject,
        "required": f64_json(*required),
        "achieved": f64_json(*achieved),
        "margin": f64_json(*margin),
        "passed": passed,
        "worst_case": worst_case_json(worst_case),
        "cases_failing": cases_failing,
        "cases_total": cases_total,
    })
}

fn verdict_from(at: &At) -> Result<RequirementVerdict, String> {
    let kind = at.get("kind")?;
    let k = kind.str()?;
    Ok(RequirementVerdict {
        kind: KINDS
            .into_iter()
            .find(|x| x.key_name() == k)
            .ok_or_else(|| format!("{}: unknown requirement kind {k:?}", kind.path))?,
        subject: at.get("subject")?.str()?,
        required: at.get("required")?.f64()?,
        achieved: at.get("achieved")?.f64()?,
        margin: at.get("margin")?.f64()?,
        passed: at.get("passed")?.bool()?,
        worst_case: worst_case_from(&at.get("worst_case")?)?,
        cases_failing: at.get("cases_failing")?.usize()?,
        cases_total: at.get("cases_total")?.usize()?,
    })
}

fn metrics_json(m: &DesignMetrics) -> Value {
    let DesignMetrics {
        cases,
        keepout,
        verdicts,
    } = m;
    json!({
        "cases": cases.iter().map(case_json).collect::<Vec<_>>(),
        "keepout": keepout.map(|KeepoutMargins { sun_rad, earth_limb_rad, moon_rad }| json!({
            "sun_rad": f64_json(sun_rad),
            "earth_limb_rad": f64_json(earth_limb_rad),
            "moon_rad": moon_rad.map(f64_json),
        })),
        "verdicts": verdicts.iter().map(verdict_json).collect::<Vec<_>>(),
    })
}

fn metrics_from(at: &At) -> Result<DesignMetrics, String> {
    let k = at.get("keepout")?;
    let keepout = if k.v.is_null() {
        None
    } else {
        let moon = k.get("moon_rad")?;
        Some(KeepoutMargins {
            sun_rad: k.get("sun_rad")?.f64()?,
            earth_limb_rad: k.get("earth_limb_rad")?.f64()?,
            moon_rad: if moon.v.is_null() {
                None
            } else {
                Some(moon.f64()?)
            },
        })
    };
    Ok(DesignMetrics {
        cases: at
            .get("cases")?
            .array()?
            .iter()
            .map(case_from)
            .collect::<Result<_, _>>()?,
        keepout,
        verdicts: at
            .get("verdicts")?
            .array()?
            .iter()
            .map(verdict_from)
            .collect::<Result<_, _>>()?,
    })
}

/// One row: `{"index", "values", "metrics"}` or `{"index", "values",
/// "error"}`.
pub fn row_json(r: &SweepRow) -> Value {
    let SweepRow {
        index,
        values,
        outcome,
    } = r;
    let mut o = Map::new();
    o.insert("index".into(), json!(index));
    o.insert(
        "values".into(),
        Value::Array(values.iter().map(value_json).collect()),
    );
    match outcome {
        Ok(m) => o.insert("metrics".into(), metrics_json(m)),
        Err(e) => o.insert("error".into(), json!(e)),
    };
    Value::Object(o)
}

fn row_from(at: &At) -> Result<SweepRow, String> {
    let o = at.object()?;
    let outcome = match (o.contains_key("metrics"), o.contains_key("error")) {
        (true, false) => Ok(metrics_from(&at.get("metrics")?)?),
        (false, true) => Err(at.get("error")?.str()?),
        _ => {
            return Err(format!(
                "{}: expected either \"metrics\" or \"error\"",
                at.path
            ))
        }
    };
    Ok(SweepRow {
        index: at.get("index")?.usize()?,
        values: at
            .get("values")?
            .array()?
            .iter()
            .map(value_from)
            .collect::<Result<_, _>>()?,
        outcome,
    })
}

/// `rows.json`: a JSON array, one row a line.
pub fn rows_text(rows: &[SweepRow]) -> String {
    if rows.is_empty() {
        return "[]\n".into();
    }
    let lines: Vec<String> = rows.iter().map(|r| row_json(r).to_string()).collect();
    format!("[\n{}\n]\n", lines.join(",\n"))
}

/// Reads back [`rows_text`].
pub fn rows_from_text(text: &str) -> Result<Vec<SweepRow>, String> {
    let v: Value = serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
    At {
        v: &v,
        path: "rows".into(),
    }
    .array()?
    .iter()
    .map(row_from)
    .collect()
}

/// A JSON value with its path, for messages.
struct At<'a> {
    v: &'a Value,
    path: String,
}

impl<'a> At<'a> {
    fn root(v: &'a Value) -> Self {
        At {
            v,
            path: String::new(),
        }
    }
    fn get(&self, key: &str) -> Result<At<'a>, String> {
        let path = if self.path.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.path)
        };
        match self.v.get(key) {
            Some(v) => Ok(At { v, path }),
            None => Err(format!("{path}: missing")),
        }
    }
    fn object(&self) -> Result<&'a Map<String, Value>, String> {
        self.v
            .as_object()
            .ok_or_else(|| format!("{}: expected an object", self.path))
    }
    fn array(&self) -> Result<Vec<At<'a>>, String> {
        let a = self
            .v
            .as_array()
            .ok_or_else(|| format!("{}: expected an array", self.path))?;
        Ok(a.iter()
            .enumerate()
            .map(|(i, v)| At {
                v,
                path: format!("{}[{i}]", self.path),
            })
            .collect())
    }
    fn f64(&self) -> Result<f64, String> {
        f64_from_json(self.v).ok_or_else(|| {
            format!(
                "{}: expected a number (or \"NaN\", \"inf\", \"-inf\")",
                self.path
            )
        })
    }
    fn f64s<const N: usize>(&self) -> Result<[f64; N], String> {
        let a = self.array()?;
        if a.len() != N {
            return Err(format!("{}: expected {N} numbers", self.path));
        }
        let mut out = [0.0; N];
        for (o, x) in out.iter_mut().zip(&a) {
            *o = x.f64()?;
        }
        Ok(out)
    }
    fn str(&self) -> Result<String, String> {
        self.v
            .as_str()
            .map(str::to_string)
            .ok_or_else(|| format!("{}: expected a string", self.path))
    }
    fn bool(&self) -> Result<bool, String> {
        self.v
            .as_bool()
            .ok_or_else(|| format!("{}: expected true or false", self.path))
    }
    fn u64(&self) -> Result<u64, String> {
        self.v
            .as_u64()
            .ok_or_else(|| format!("{}: expected a whole number", self.path))
    }
    fn usize(&self) -> Result<usize, String> {
        usize::try_from(self.u64()?).map_err(|_| format!("{}: too large", self.path))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every f64 bit pattern class reads back to the same bits.
    #[test]
    fn numbers_read_back_exactly() {
        let mut xs = vec![
            0.0,
            -0.0,
            1.0,
            0.1,
            0.1 + 0.2,
            1.0 / 3.0,
            2.9e-6,
            5e-324,
            -5e-324,
            2.2250738585072014e-308,
            2.225073858507201e-308,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            9007199254740993.0,
            123456789012345680000.0,
            f64::NAN,
            -f64::NAN,
            f64::from_bits(0x7ff0_0000_0000_0001),
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        // Many random bit patterns (xorshift), finite or not.
        let mut s: u64 = 0x9e37_79b9_7f4a_7c15;
        for _ in 0..20_000 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            xs.push(f64::from_bits(s));
            // And numbers of an ordinary size with every digit used.
            xs.push(f64::from_bits(s) % 1e3);
        }
        let text =
            serde_json::to_string(&xs.iter().map(|&x| f64_json(x)).collect::<Vec<_>>()).unwrap();
        let back: Vec<Value> = serde_json::from_str(&text).unwrap();
        for (x, v) in xs.iter().zip(&back) {
            let y = f64_from_json(v).unwrap();
            assert_eq!(x.to_bits(), y.to_bits(), "{x:e} as {v}");
        }
    }

    fn sample_rows() -> Vec<SweepRow> {
        let sigma = |k: f64| StateSigma {
            attitude_rad: [k * 1.1e-5, f64::NAN, -0.0],
            bias_rad_per_s: [k * 3.3e-9, 1.0 / 3.0, f64::INFINITY],
        };
        let m = DesignMetrics {
            cases: vec![CaseHeadline {
                name: "no-gap".into(),
                final_true_sigma: sigma(1.0),
                final_filter_sigma: sigma(2.0),
                peak_true_prior_sigma: sigma(3.0),
                peak_filter_prior_sigma: sigma(4.0),
                mean_error_peak_abs: Some([1e-300, 2.0, 3.5, f64::MIN_POSITIVE, 5.0, -6.0]),
                estimated: vec![EstimatedState {
                    name: "gyro_scale_factor_x".into(),
                    choice: StateChoice::Consider,
                    unit: StateUnit::Ratio,
                    prior_sigma: 1e-4,
                    filter_sigma: 0.7e-4,
                    true_sigma: 0.9e-4,
                }],
            }],
            keepout: Some(KeepoutMargins {
                sun_rad: -0.1234567890123456,
                earth_limb_rad: 0.5,
                moon_rad: None,
            }),
            verdicts: KINDS
                .iter()
                .zip([
                    WorstCase::Scan {
                        attitude: "nominal".into(),
                        season: "summer".into(),
                    },
                    WorstCase::EverySeason {
                        attitude: "roll+30".into(),
                    },
                    WorstCase::CovariancePeak {
                        case: "lunar-gap".into(),
                    },
                    WorstCase::DatedInstant { t_s: 12.25 },
                    WorstCase::Dated {
                        interval: crate::interval::Interval {
                            start_s: 1.0,
                            end_s: 2.5,
                        },
                    },
                    WorstCase::None,
                    WorstCase::None,
                ])
                .map(|(&kind, worst_case)| RequirementVerdict {
                    kind,
                    subject: "ST1".into(),
                    required: 0.4363323129985824,
                    achieved: 0.1 + 0.2,
                    margin: -0.1,
                    passed: false,
                    worst_case,
                    cases_failing: 3,
                    cases_total: 15,
                })
                .collect(),
        };
        let mut two_axis = m.clone();
        two_axis.keepout = None;
        two_axis.cases[0].mean_error_peak_abs = None;
        // Without NaN (to compare with ==).
        let mut finite = two_axis.clone();
        let c = &mut finite.cases[0];
        for s in [
            &mut c.final_true_sigma,
            &mut c.final_filter_sigma,
            &mut c.peak_true_prior_sigma,
            &mut c.peak_filter_prior_sigma,
        ] {
            s.attitude_rad[1] = 7.77e-7;
        }
        vec![
            SweepRow {
                index: 0,
                values: vec![
                    SweepValue::Float(2.9e-6),
                    SweepValue::Integer(-3),
                    SweepValue::Bool(true),
                    SweepValue::String("a \"b\"\n".into()),
                ],
                outcome: Ok(m.clone()),
            },
            SweepRow {
                index: 3,
                values: vec![SweepValue::Float(f64::NAN)],
                outcome: Err("scenario.toml: --set gyro.arw=-1: must be ≥ 0\n\"quoted\"".into()),
            },
            SweepRow {
                index: 6,
                values: vec![SweepValue::Float(-0.0)],
                outcome: Ok(DesignMetrics {
                    keepout: Some(KeepoutMargins {
                        moon_rad: Some(f64::NEG_INFINITY),
                        ..m.keepout.unwrap()
                    }),
                    ..two_axis.clone()
                }),
            },
            SweepRow {
                index: 9,
                values: vec![],
                outcome: Ok(finite),
            },
        ]
    }

    /// Rows read back bit for bit (NaN compared by bits, so by their text).
    #[test]
    fn rows_read_back_exactly() {
        let rows = sample_rows();
        let text = rows_text(&rows);
        let back = rows_from_text(&text).unwrap();
        assert_eq!(rows_text(&back), text);
        assert_eq!(back.len(), rows.len());
        // Without NaN the types compare equal.
        assert_eq!(back[3], rows[3]);
        assert_eq!(back[1].outcome, rows[1].outcome);
        let bits = |r: &SweepRow| r.outcome.as_ref().unwrap().cases[0].final_true_sigma;
        assert_eq!(
            bits(&back[0]).attitude_rad[2].to_bits(),
            (-0.0f64).to_bits()
        );
        assert!(bits(&back[0]).attitude_rad[1].is_nan());
        assert_eq!(rows_from_text("[]\n").unwrap(), vec![]);
    }

    #[test]
    fn bad_rows_are_named_by_path() {
        let e = rows_from_text(
            "[{\"index\": 0, \"values\": [{\"float\": \"fast\"}], \"error\": \"x\"}]",
        )
        .unwrap_err();
        assert!(e.contains("rows[0].values[0].float"), "{e}");
        let e = rows_from_text("[{\"index\": 0, \"values\": []}]").unwrap_err();
        assert!(
            e.contains("rows[0]") && e.contains("\"metrics\" or \"error\""),
            "{e}"
        );
        let mut v: Value = serde_json::from_str(&rows_text(&sample_rows())).unwrap();
        v[0]["metrics"]["verdicts"][2]["kind"] = json!("sun");
        let e = rows_from_text(&v.to_string()).unwrap_err();
        assert!(e.contains("rows[0].metrics.verdicts[2].kind"), "{e}");
    }

    #[test]
    fn specs_read_back_exactly() {
        let spec = crate::scenario::load_sweep_spec(
            "s.toml",
            "[sweep]\nmode = \"zip\"\n[sweep.keys]\n\"a.b\" = { log_from = 1e-6, to = 1e-3, count = 3 }\n\"c\" = [1, true, \"x\"]\n",
        )
        .unwrap();
        let back = spec_from_text(&spec_text(&spec)).unwrap();
        assert_eq!(back, spec);
    }

    #[test]
    fn shard_designs_cover_the_sweep_once() {
        for n in 1..6u64 {
            let mut all: Vec<usize> = (0..n)
                .flat_map(|k| Shard::new(k, n).unwrap().designs(7))
                .collect();
            all.sort_unstable();
            assert_eq!(all, (0..7).collect::<Vec<_>>());
        }
        assert!(Shard::new(3, 3).is_err() && Shard::new(0, 0).is_err());
        assert_eq!(Shard::parse("2/5").unwrap(), Shard::new(2, 5).unwrap());
    }
}
