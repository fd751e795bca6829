//! Scenarios: the TOML file, `--set` overrides, and one validating step that
//! turns the raw file into a checked [`Scenario`].
//!
//! The paper's spacecraft is embedded as [`DEFAULT_SCENARIO_TOML`].
//!
//! ```
//! use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
//! let loaded = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML,
//!                            &["orbit.altitude_km=700".to_string()]).unwrap();
//! assert_eq!(loaded.scenario.orbit.altitude_km, 700.0);
//! assert!(loaded.document.contains("altitude_km = 700"));
//! ```

pub mod raw;
mod resources;

pub use resources::ResourceEstimate;

use nalgebra::{Unit, UnitQuaternion, Vector3};
use toml_edit::{DocumentMut, Item, Value};

use crate::attitude::EulerOffsets;
use crate::covariance::PartialWindowPolicy;
use crate::ephem::SeasonalSun;
use crate::keepout::Interval;
use crate::keepout::TrackerGeometry;
use crate::orbit::CircularOrbit;
use crate::sensors::{GyroModel, TrackerNoise};
use crate::units::*;
use raw::RawScenario;

/// The paper's spacecraft (Rhee & Kim), as a commented scenario file.
pub const DEFAULT_SCENARIO_TOML: &str = include_str!("scenario/default.toml");
/// The origin name used in messages about the embedded default.
pub const EMBEDDED_ORIGIN: &str = "<embedded default scenario>";

/// Everything that can be wrong with a scenario. Each message is one line and
/// names the file, the key path, the value and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// The file is not valid TOML.
    #[error("{origin}:{line}:{column}: TOML syntax error: {message}")]
    Syntax {
        /// File name.
        origin: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// Parser message.
        message: String,
    },
    /// A key the schema does not have.
    #[error("{origin}{at}: unknown key `{key_path}`{hint}")]
    UnknownKey {
        /// File name.
        origin: String,
        /// `:line:column` where known, else empty.
        at: String,
        /// Full dotted path of the key.
        key_path: String,
        /// ` (did you mean `x`?)`, or the allowed keys.
        hint: String,
    },
    /// A key with the wrong type, or a required key that is missing.
    #[error("{origin}{at}: `{key_path}`: {message}")]
    Schema {
        /// File name.
        origin: String,
        /// `:line:column` where known, else empty.
        at: String,
        /// Dotted key path.
        key_path: String,
        /// What is wrong.
        message: String,
    },
    /// A required key that is absent.
    #[error("{origin}{at}: `{key_path}` is missing: {why}")]
    Missing {
        /// File name.
        origin: String,
        /// `:line:column` of the enclosing table where known, else empty.
        at: String,
        /// Dotted path of the missing key.
        key_path: String,
        /// What it is required with, or what to give instead.
        why: String,
    },
    /// A value outside what is allowed.
    #[error("{origin}: `{key_path}` = {value}: {allowed}")]
    Invalid {
        /// File name.
        origin: String,
        /// Dotted key path.
        key_path: String,
        /// The offending value as written.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A `--set key.path=value` that cannot be applied.
    #[error("--set {spec}: {message}")]
    Override {
        /// The override as given.
        spec: String,
        /// What is wrong.
        message: String,
    },
}

impl ScenarioError {
    /// The message without the file name and position: what a `--set`
    /// error quotes, and what two errors are compared by.
    fn detail(&self) -> String {
        match self {
            ScenarioError::Syntax {
                line,
                column,
                message,
                ..
            } => format!("{line}:{column}: TOML syntax error: {message}"),
            ScenarioError::UnknownKey { key_path, hint, .. } => {
                format!("the scenario has no key `{key_path}`{hint}")
            }
            ScenarioError::Schema {
                key_path, message, ..
            } => format!("`{key_path}`: {message}"),
            ScenarioError::Missing { key_path, why, .. } => {
                format!("`{key_path}` is missing: {why}")
            }
            ScenarioError::Invalid {
                key_path,
                value,
                allowed,
                ..
            } => format!("`{key_path}` = {value}: {allowed}"),
            ScenarioError::Override { spec, message } => format!("--set {spec}: {message}"),
        }
    }

    /// The same error without a `:line:column` (which may point into the
    /// document with overrides applied rather than into the file).
    fn without_position(mut self) -> Self {
        match &mut self {
            ScenarioError::UnknownKey { at, .. }
            | ScenarioError::Schema { at, .. }
            | ScenarioError::Missing { at, .. } => at.clear(),
            _ => {}
        }
        self
    }
}

/// Formats a number for a message: as written below a million (and from
/// 1e-4 up), in scientific notation otherwise, so that 1e308 reads `1e308`
/// and not as 309 digits. Every error message that echoes a number uses it.
pub fn format_number(v: f64) -> String {
    let a = v.abs();
    if v.is_finite() && a != 0.0 && !(1e-4..1e6).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// A value echoed in an error message; numbers go through [`format_number`].
trait Echo {
    fn echo(&self) -> String;
}

impl Echo for f64 {
    fn echo(&self) -> String {
        format_number(*self)
    }
}

macro_rules! echo_display {
    ($($t:ty),*) => {$(
        impl Echo for $t {
            fn echo(&self) -> String {
                self.to_string()
            }
        }
    )*};
}
echo_display!(u32, u64, usize, i32, i64, str, String);

impl<T: Echo + ?Sized> Echo for &T {
    fn echo(&self) -> String {
        (**self).echo()
    }
}

/// A named attitude case: constant offsets from LVLH.
#[derive(Debug, Clone, PartialEq)]
pub struct AttitudeCase {
    /// Case name.
    pub name: String,
    /// Offsets from LVLH.
    pub offsets: EulerOffsets,
}

/// A named season of the paper's seasonal Sun model.
#[derive(Debug, Clone, PartialEq)]
pub struct Season {
    /// Season name.
    pub name: String,
    /// Sun (and optional Moon) directions.
    pub sun: SeasonalSun,
}

/// Checked keep-out scan settings.
#[derive(Debug, Clone, PartialEq)]
pub struct KeepoutSettings {
    /// Scan length, s.
    pub duration_s: f64,
    /// Sampling step, s.
    pub step_s: f64,
    /// Atmosphere height added to the Earth radius for the limb, km.
    pub atmosphere_height_km: f64,
    /// Index into [`Scenario::attitude_cases`] of the figure case.
    pub figure_attitude: usize,
    /// Index into [`Scenario::seasons`] of the figure case.
    pub figure_season: usize,
}

/// A validated scenario: every value finite, in range and in SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Title.
    pub name: String,
    /// The orbit.
    pub orbit: CircularOrbit,
    /// True when the inclination came from the J2 sun-synchronous condition.
    pub inclination_from_j2: bool,
    /// Keep-out scan settings.
    pub keepout: KeepoutSettings,
    /// Attitude cases, in file order.
    pub attitude_cases: Vec<AttitudeCase>,
    /// Seasons, in file order.
    pub seasons: Vec<Season>,
    /// Star trackers, in file order.
    pub trackers: Vec<TrackerGeometry>,
    /// Each tracker's noise and bias, parallel to `trackers`.
    pub tracker_noise: Vec<TrackerNoise>,
    /// Covariance-analysis settings.
    pub covariance: CovarianceSettings,
    /// Monte Carlo settings.
    pub montecarlo: MonteCarloSettings,
    /// Knowledge requirements.
    pub requirements: Requirements,
    /// A dated mission, when given.
    pub mission: Option<Mission>,
}

/// How the dated mission's orbit is given.
#[derive(Debug, Clone)]
pub enum MissionOrbit {
    /// The `[orbit]` circle placed at the start epoch (node from LTAN and the mean Sun).
    Circular(crate::orbit::kepler::KeplerianElements),
    /// A TLE through SGP4.
    Tle(Box<crate::orbit::tle::TleOrbit>),
}

impl PartialEq for MissionOrbit {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (MissionOrbit::Circular(a), MissionOrbit::Circular(b)) => a == b,
            (MissionOrbit::Tle(a), MissionOrbit::Tle(b)) => {
                a.norad_id() == b.norad_id() && a.epoch() == b.epoch()
            }
            _ => false,
        }
    }
}

/// A checked dated mission.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    /// Start epoch.
    pub start: hifitime::Epoch,
    /// Length, s.
    pub duration_s: f64,
    /// Event-search step, s.
    pub step_s: f64,
    /// Attitude case index.
    pub attitude: usize,
    /// The orbit; time 0 is `start`.
    pub orbit: MissionOrbit,
    /// Seconds from the orbit's own epoch to `start` (TLE epochs differ).
    pub orbit_offset_s: f64,
}

/// Checked Monte Carlo settings.
#[derive(Debug, Clone, PartialEq)]
pub struct MonteCarloSettings {
    /// Number of runs.
    pub runs: u32,
    /// Campaign seed.
    pub seed: u64,
    /// Run length, s.
    pub duration_s: f64,
    /// Index of the covariance case whose outages the runs use.
    pub case: usize,
}

/// Knowledge requirements per axis (roll, pitch, yaw), 3σ, SI.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Requirements {
    /// Attitude knowledge, rad (3σ).
    pub attitude_knowledge_rad_3sigma: Option<[f64; 3]>,
    /// Drift knowledge, rad/s (3σ).
    pub drift_rad_per_s_3sigma: Option<[f64; 3]>,
}

/// How tracker measurements reach the filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeasurementMode {
    /// One body-attitude measurement from the tracker assembly (the paper).
    Fused,
    /// One measurement per tracker through its mounting.
    PerTracker,
}

/// An outage, resolved to tracker indices.
#[derive(Debug, Clone, PartialEq)]
pub enum OutageSpec {
    /// `count` evenly spaced gaps per orbit of `duration_s`, the first
    /// starting `first_start_s` after the ascending node.
    PerOrbit {
        /// Trackers blocked.
        trackers: Vec<usize>,
        /// Gaps per orbit.
        count: u32,
        /// Length of each gap, s.
        duration_s: f64,
        /// Start of the first gap, s after the node.
        first_start_s: f64,
    },
    /// One absolute interval.
    Interval {
        /// Trackers blocked.
        trackers: Vec<usize>,
        /// The interval, s.
        interval: Interval,
    },
}

/// A named covariance case.
#[derive(Debug, Clone, PartialEq)]
pub struct CovarianceCase {
    /// Case name.
    pub name: String,
    /// Its outages.
    pub outages: Vec<OutageSpec>,
}

/// Checked covariance-analysis settings (SI, 1σ).
#[derive(Debug, Clone, PartialEq)]
pub struct CovarianceSettings {
    /// The gyro.
    pub gyro: GyroModel,
    /// Fused or per-tracker.
    pub measurement: MeasurementMode,
    /// The fused measurement's noise (fused mode).
    pub fused: TrackerNoise,
    /// Update interval, s.
    pub update_interval_s: f64,
    /// Windows touching an outage.
    pub partial_windows: PartialWindowPolicy,
    /// Initial attitude uncertainty, rad.
    pub initial_attitude_sigma_rad: f64,
    /// `adkit filter`: largest plausible measured body rate, rad/s.
    pub max_rate_rad_per_s: f64,
    /// `adkit filter`: innovation gate, σ (Mahalanobis distance of a
    /// tracker residual; `inf`: no gate).
    pub innovation_gate_sigma: f64,
    /// Run length, s.
    pub duration_s: f64,
    /// Index of the attitude case used for the body rate.
    pub attitude: usize,
    /// The cases.
    pub cases: Vec<CovarianceCase>,
}

/// A loaded scenario with its resolved document (the file with overrides
/// applied and every defaulted key filled in, comments kept), which a user
/// can save and edit, and which loads back to the same scenario.
#[derive(Debug, Clone)]
pub struct LoadedScenario {
    /// The checked scenario.
    pub scenario: Scenario,
    /// The resolved TOML text.
    pub document: String,
    /// Things that are allowed but probably not meant, one line each (the
    /// CLI prints them as `adkit: warning: ...`).
    pub warnings: Vec<String>,
}

impl Scenario {
    /// The embedded default: the paper's spacecraft.
    pub fn paper_default() -> Scenario {
        load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &[])
            .expect("the embedded default scenario is valid")
            .scenario
    }

    /// Index of the attitude case called `name`.
    pub fn attitude_index(&self, name: &str) -> Option<usize> {
        self.attitude_cases.iter().position(|c| c.name == name)
    }

    /// Index of the season called `name`.
    pub fn season_index(&self, name: &str) -> Option<usize> {
        self.seasons.iter().position(|c| c.name == name)
    }

    /// Local time of the ascending node, hours in [0, 24).
    pub fn ltan_hours(&self) -> f64 {
        (12.0 + self.orbit.raan_from_sun_rad.to_degrees() / 15.0).rem_euclid(24.0)
    }

    /// Things the scenario allows but probably does not mean, one line each:
    /// an inclination given with a node local time that is more than
    /// [`SSO_WARNING_DEG`] from the J2 sun-synchronous one (the local time
    /// would drift, while the seasonal analyses hold it fixed).
    pub fn warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.inclination_from_j2 {
            return out;
        }
        let o = &self.orbit;
        let given = o.inclination_rad.to_degrees();
        match CircularOrbit::sun_synchronous_inclination_rad(o.altitude_km) {
            Ok(sso) if (given - sso.to_degrees()).abs() > SSO_WARNING_DEG => {
                let drift_deg_per_day = (o.node_rate_rad_per_s()
                    - crate::constants::SUN_SYNCHRONOUS_NODE_RATE_RAD_PER_S)
                    .to_degrees()
                    * 86_400.0;
                out.push(format!(
                    "orbit.inclination_deg = {} is {:.2} deg from the J2 sun-synchronous \
                     inclination at {} km ({:.2} deg): its node drifts {:+.3} deg/day \
                     against the mean Sun, but the seasonal analyses hold the node's local \
                     time fixed; omit inclination_deg to use the sun-synchronous value",
                    format_number(given),
                    (given - sso.to_degrees()).abs(),
                    format_number(o.altitude_km),
                    sso.to_degrees(),
                    drift_deg_per_day
                ));
            }
            Ok(_) => {}
            Err(_) => out.push(format!(
                "orbit: no sun-synchronous orbit exists at {} km: the node's local time \
                 drifts, but the seasonal analyses hold it fixed",
                format_number(o.altitude_km)
            )),
        }
        out
    }
}

/// How far (deg) a given inclination may be from the J2 sun-synchronous one
/// before [`Scenario::warnings`] warns.
pub const SSO_WARNING_DEG: f64 = 0.5;

/// The document with every key that was left to its default added with its
/// default value (marked `# default`), so that it shows what the analyses
/// use and loads back to the same scenario. Keys whose absence has a
/// meaning of its own (`orbit.inclination_deg`, `[mission]`, ...) stay
/// absent, and so do tracker noise keys in fused mode (an error there).
fn with_defaults(doc: &DocumentMut, raw: &RawScenario, scenario: &Scenario) -> String {
    let mut full = raw.clone();
    if scenario.covariance.measurement == MeasurementMode::PerTracker {
        let d = raw::DEFAULT_TRACKER_NOISE;
        for t in &mut full.trackers {
            t.sample_period_s.get_or_insert(d.sample_period_s);
            t.nea_arcsec_3sigma.get_or_insert(d.nea_arcsec_3sigma);
            t.bias_arcsec_3sigma.get_or_insert(d.bias_arcsec_3sigma);
        }
    }
    let defaults = toml::to_string(&full)
        .ok()
        .and_then(|t| t.parse::<DocumentMut>().ok());
    let mut out = doc.clone();
    if let Some(defaults) = defaults {
        // Added tables go after every table of the file.
        let mut next_position = usize::MAX / 2;
        fill_defaults(out.as_table_mut(), defaults.as_table(), &mut next_position);
    }
    out.to_string()
}

/// Adds to `dst` every key of `src` that it lacks, recursing into tables
/// and into arrays of tables entry by entry.
fn fill_defaults(dst: &mut dyn toml_edit::TableLike, src: &toml_edit::Table, pos: &mut usize) {
    for (key, from) in src.iter() {
        let Some(to) = dst.get_mut(key) else {
            if from.as_table().is_some_and(|t| t.is_empty()) {
                continue;
            }
            let mut item = from.clone();
            mark_default(&mut item, pos);
            dst.insert(key, item);
            continue;
        };
        match (to, from) {
            (Item::Table(t), Item::Table(f)) => fill_defaults(t, f, pos),
            (Item::Value(Value::InlineTable(t)), Item::Table(f)) => fill_defaults(t, f, pos),
            (Item::ArrayOfTables(a), Item::ArrayOfTables(f)) if a.len() == f.len() => {
                for (t, f) in a.iter_mut().zip(f.iter()) {
                    fill_defaults(t, f, pos);
                }
            }
            (Item::Value(Value::Array(a)), Item::ArrayOfTables(f)) if a.len() == f.len() => {
                for (v, f) in a.iter_mut().zip(f.iter()) {
                    if let Value::InlineTable(t) = v {
                        fill_defaults(t, f, pos);
                    }
                }
            }
            _ => {}
        }
    }
}

fn mark_default(item: &mut Item, pos: &mut usize) {
    let mark_table = |t: &mut toml_edit::Table, pos: &mut usize| {
        *pos += 1;
        t.set_position(*pos);
        t.decor_mut().set_prefix("\n# default\n");
        for (_, sub) in t.iter_mut() {
            if let Item::Table(_) | Item::ArrayOfTables(_) = sub {
                mark_default(sub, pos);
            }
        }
    };
    match item {
        Item::Value(v) => v.decor_mut().set_suffix(" # default"),
        Item::Table(t) => mark_table(t, pos),
        Item::ArrayOfTables(a) => a.iter_mut().for_each(|t| mark_table(t, pos)),
        Item::None => {}
    }
}

/// Parses `text` (from `origin`), applies `overrides` (`key.path=value`) and
/// validates the result.
///
/// An error that only the overrides cause names the `--set` at fault; an
/// error already in the file names the file and its line.
pub fn load_scenario(
    origin: &str,
    text: &str,
    overrides: &[String],
) -> Result<LoadedScenario, ScenarioError> {
    let file: DocumentMut = text.parse().map_err(|e: toml_edit::TomlError| {
        let (line, column) = e.span().map(|s| line_col(text, s.start)).unwrap_or((1, 1));
        let message = e.message().trim().replace('\n', "; ");
        ScenarioError::Syntax {
            origin: origin.into(),
            line,
            column,
            message: if message.is_empty() {
                "a key or value is missing or malformed here".into()
            } else {
                message
            },
        }
    })?;
    let mut doc = file.clone();
    for spec in overrides {
        apply_override(&mut doc, spec)?;
    }
    let (raw, scenario) = match check_document(origin, &doc) {
        Ok(ok) => ok,
        Err(e) if overrides.is_empty() => return Err(e),
        Err(e) => return Err(blame(origin, &file, overrides, e)),
    };
    let warnings = scenario.warnings();
    Ok(LoadedScenario {
        document: with_defaults(&doc, &raw, &scenario),
        scenario,
        warnings,
    })
}

/// Deserializes and validates a document.
fn check_document(
    origin: &str,
    doc: &DocumentMut,
) -> Result<(RawScenario, Scenario), ScenarioError> {
    let raw = deserialize(origin, doc, &doc.to_string())?;
    let scenario = Scenario::from_raw(origin, &raw)?;
    Ok((raw, scenario))
}

/// Finds who is at fault for `e`, an error of the file with `overrides`
/// applied: the file when it fails the same way alone (with its own line
/// numbers), else the first override after which the error appears.
fn blame(
    origin: &str,
    file: &DocumentMut,
    overrides: &[String],
    e: ScenarioError,
) -> ScenarioError {
    let what = e.detail();
    if let Err(e0) = check_document(origin, file) {
        if e0.detail() == what {
            return e0;
        }
    }
    let mut doc = file.clone();
    for spec in overrides {
        if apply_override(&mut doc, spec).is_err() {
            break;
        }
        if let Err(ek) = check_document(origin, &doc) {
            if ek.detail() == what {
                return ScenarioError::Override {
                    spec: spec.clone(),
                    message: ek.without_position().detail(),
                };
            }
        }
    }
    e.without_position()
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// serde's path (`trackers[0].foo`) written as `--set` addresses it:
/// entries of an array of tables by name where they have one
/// (`trackers.ST1.foo`), others by index (`outages[0]`).
fn named_path(doc: &DocumentMut, path: &str) -> String {
    let mut out = String::new();
    let mut item = Some(doc.as_item());
    for seg in path.split('.').filter(|s| !s.is_empty()) {
        let (key, indices) = seg.split_at(seg.find('[').unwrap_or(seg.len()));
        if !out.is_empty() {
            out.push('.');
        }
        out.push_str(key);
        item = item.and_then(|it| it.get(key));
        for idx in indices.split(['[', ']']).filter(|s| !s.is_empty()) {
            let entry = idx.parse::<usize>().ok().and_then(|i| item?.get(i));
            match entry
                .filter(|e| e.is_table() || e.is_inline_table())
                .and_then(|e| e.get("name"))
                .and_then(Item::as_str)
                .filter(|n| !n.is_empty())
            {
                Some(name) => {
                    out.push('.');
                    out.push_str(name);
                }
                None => out.push_str(&format!("[{idx}]")),
            }
            item = entry;
        }
    }
    out
}

fn deserialize(origin: &str, doc: &DocumentMut, text: &str) -> Result<RawScenario, ScenarioError> {
    let de = toml::Deserializer::new(text);
    serde_path_to_error::deserialize::<_, RawScenario>(de).map_err(|e| {
        let serde_path = e.path().to_string();
        let path = named_path(doc, &serde_path);
        let inner = e.inner();
        let at = inner
            .span()
            .map(|s| {
                let (l, c) = line_col(text, s.start);
                format!(":{l}:{c}")
            })
            .unwrap_or_default();
        let message = inner.message().trim().replace('\n', "; ");
        if let Some(rest) = message.strip_prefix("missing field `") {
            let key = rest.split('`').next().unwrap_or(rest);
            let why = if path.is_empty() {
                "required".to_string()
            } else if serde_path.ends_with(']') {
                let table: String = serde_path
                    .split('[')
                    .map(|p| p.split_once(']').map_or(p, |(_, rest)| rest))
                    .collect();
                format!("required in every [[{table}]] entry")
            } else {
                format!("required in [{path}]")
            };
            return ScenarioError::Missing {
                origin: origin.into(),
                at,
                key_path: if path.is_empty() {
                    key.to_string()
                } else {
                    format!("{path}.{key}")
                },
                why,
            };
        }
        if let Some(rest) = message.strip_prefix("unknown field `") {
            let (key, tail) = rest.split_once('`').unwrap_or((rest, ""));
            let allowed: Vec<&str> = tail.split('`').skip(1).step_by(2).collect();
            let hint = suggestion(key, &allowed);
            let key_path = if path.rsplit('.').next() == Some(key) {
                path.clone()
            } else if path.is_empty() {
                key.to_string()
            } else {
                format!("{path}.{key}")
            };
            return ScenarioError::UnknownKey {
                origin: origin.into(),
                at,
                key_path,
                hint,
            };
        }
        ScenarioError::Schema {
            origin: origin.into(),
            at,
            key_path: path,
            message,
        }
    })
}

fn suggestion(key: &str, allowed: &[&str]) -> String {
    let best = allowed
        .iter()
        .map(|a| (strsim::damerau_levenshtein(key, a), *a))
        .min_by_key(|(d, _)| *d);
    match best {
        Some((d, a)) if d <= 3 || (a.starts_with(key) && !key.is_empty()) => {
            format!(" (did you mean `{a}`?)")
        }
        _ if !allowed.is_empty() => format!(" (allowed: {})", allowed.join(", ")),
        _ => String::new(),
    }
}

/// Applies one `key.path=value` override to the document. Arrays of tables
/// are addressed by entry `name` or by index: `trackers.ST1.sun_keepout_deg`.
fn apply_override(doc: &mut DocumentMut, spec: &str) -> Result<(), ScenarioError> {
    let err = |message: String| ScenarioError::Override {
        spec: spec.into(),
        message,
    };
    let (path, value_text) = spec
        .split_once('=')
        .ok_or_else(|| err("expected key.path=value, e.g. orbit.altitude_km=700".into()))?;
    let path = path.trim();
    let value_text = value_text.trim();
    if path.is_empty() || path.split('.').any(str::is_empty) {
        return Err(err(format!(
            "`{path}` is not a key path (dotted keys, e.g. orbit.altitude_km)"
        )));
    }
    // TOML dates and times are kept as strings: epochs are parsed by hifitime.
    let new_value: Value = match value_text.parse::<Value>() {
        Ok(Value::Datetime(_)) | Err(_) => Value::from(value_text),
        Ok(v) => v,
    };
    let segments: Vec<&str> = path.split('.').collect();
    set_in_table(doc.as_table_mut(), &segments, "", new_value).map_err(err)
}

fn set_value(slot: &mut Item, mut new_value: Value) {
    if let Some(old) = slot.as_value_mut() {
        *new_value.decor_mut() = old.decor().clone();
        *old = new_value;
    } else {
        *slot = Item::Value(new_value);
    }
}

/// Walks `segments` from `table` and sets the last one to `value`.
fn set_in_table(
    table: &mut toml_edit::Table,
    segments: &[&str],
    walked: &str,
    value: Value,
) -> Result<(), String> {
    let seg = segments[0];
    let here = if walked.is_empty() {
        seg.to_string()
    } else {
        format!("{walked}.{seg}")
    };
    if segments.len() == 1 {
        match table.get_mut(seg) {
            Some(item) if !item.is_value() => {
                Err(format!("`{here}` is a table; set one of its keys"))
            }
            Some(item) => {
                set_value(item, value);
                Ok(())
            }
            None => {
                table.insert(seg, Item::Value(value));
                Ok(())
            }
        }
    } else {
        if !table.contains_key(seg) {
            if let Ok(k) = segments[1].parse::<usize>() {
                return Err(format!(
                    "no entry at index {k}: `{here}` is not in the scenario"
                ));
            }
            table.insert(seg, Item::Table(toml_edit::Table::new()));
        }
        let item = table.get_mut(seg).expect("present");
        set_in_item(item, &segments[1..], &here, value)
    }
}

fn set_in_item(
    item: &mut Item,
    segments: &[&str],
    walked: &str,
    value: Value,
) -> Result<(), String> {
    match item {
        Item::Table(t) => set_in_table(t, segments, walked, value),
        Item::ArrayOfTables(arr) => {
            let seg = segments[0];
            let names: Vec<String> = arr
                .iter()
                .map(|t| {
                    t.get("name")
                        .and_then(Item::as_str)
                        .unwrap_or("")
                        .to_string()
                })
                .collect();
            let idx = names
                .iter()
                .position(|n| n == seg)
                .or_else(|| seg.parse::<usize>().ok().filter(|&k| k < arr.len()))
                .ok_or_else(|| {
                    let named: Vec<&str> = names
                        .iter()
                        .map(String::as_str)
                        .filter(|n| !n.is_empty())
                        .collect();
                    let have = match (arr.len(), named.is_empty()) {
                        (0, _) => "it has no entries".to_string(),
                        (n, true) => format!("allowed: an index 0 to {}", n - 1),
                        (n, false) => {
                            format!("have: {}; or an index 0 to {}", named.join(", "), n - 1)
                        }
                    };
                    if seg.parse::<usize>().is_ok() {
                        format!("no [[{walked}]] entry at index {seg} ({have})")
                    } else {
                        format!("no [[{walked}]] entry named `{seg}` ({have})")
                    }
                })?;
            if segments.len() == 1 {
                return Err(format!("`{walked}.{seg}` is a table; set one of its keys"));
            }
            let t = arr.get_mut(idx).expect("index checked");
            set_in_table(t, &segments[1..], &format!("{walked}.{seg}"), value)
        }
        Item::Value(Value::InlineTable(it)) if segments.len() == 1 => {
            it.insert(segments[0], value);
            Ok(())
        }
        _ => Err(format!("`{walked}` is a value, not a table")),
    }
}

/// What a name of an attitude case, season, tracker or covariance case may
/// hold: these names become file names and HTML ids.
pub const NAME_RULE: &str = "names become file names and HTML ids: 1 to 64 characters from A-Z a-z 0-9 . _ + -, starting with a letter or digit";

/// Longest scenario title, in characters.
pub const MAX_TITLE_CHARS: usize = 200;

/// True when `name` matches `[A-Za-z0-9][A-Za-z0-9._+-]{0,63}` (see [`NAME_RULE`]).
pub fn is_safe_name(name: &str) -> bool {
    let b = name.as_bytes();
    !b.is_empty()
        && b.len() <= 64
        && b[0].is_ascii_alphanumeric()
        && b.iter()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, b'.' | b'_' | b'+' | b'-'))
}

/// A user string shown in a one-line message: quoted, control characters
/// escaped, cut after 40 characters.
fn show_text(s: &str) -> String {
    let n = s.chars().count();
    if n > 40 {
        let head: String = s.chars().take(40).collect();
        format!("{head:?}... ({n} characters)")
    } else {
        format!("{s:?}")
    }
}

struct Check<'a> {
    origin: &'a str,
}

impl Check<'_> {
    fn invalid(
        &self,
        key_path: impl Into<String>,
        value: impl Echo,
        allowed: impl Into<String>,
    ) -> ScenarioError {
        ScenarioError::Invalid {
            origin: self.origin.into(),
            key_path: key_path.into(),
            value: value.echo(),
            allowed: allowed.into(),
        }
    }

    fn missing(&self, key_path: impl Into<String>, why: impl Into<String>) -> ScenarioError {
        ScenarioError::Missing {
            origin: self.origin.into(),
            at: String::new(),
            key_path: key_path.into(),
            why: why.into(),
        }
    }

    /// The value of an optional key that `why` requires.
    fn required<T>(&self, key: &str, v: Option<T>, why: &str) -> Result<T, ScenarioError> {
        v.ok_or_else(|| self.missing(key, why))
    }

    fn finite(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.invalid(key, v, "must be a finite number"))
        }
    }

    fn range(&self, key: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<f64, ScenarioError> {
        self.finite(key, v)?;
        if v < lo || v > hi {
            return Err(self.invalid(
                key,
                v,
                format!(
                    "allowed {} to {} {unit}",
                    format_number(lo),
                    format_number(hi)
                ),
            ));
        }
        Ok(v)
    }

    fn positive(&self, key: &str, v: f64, unit: &str) -> Result<f64, ScenarioError> {
        self.finite(key, v)?;
        if v <= 0.0 {
            return Err(self.invalid(key, v, format!("must be greater than 0 {unit}")));
        }
        Ok(v)
    }

    fn unit_vector(&self, key: &str, v: [f64; 3]) -> Result<Unit<Vector3<f64>>, ScenarioError> {
        let show = format!("[{}]", v.map(format_number).join(", "));
        if v.iter().any(|c| !c.is_finite()) {
            return Err(self.invalid(key, show, "components must be finite numbers"));
        }
        // Scale by the largest component first: [1e308, 1e308, 0] must not
        // overflow, and [1e-10, 0, 0] is a valid direction.
        let big = v.iter().fold(0.0f64, |m, c| m.max(c.abs()));
        let vec = if big > 0.0 {
            Vector3::from(v) / big
        } else {
            Vector3::zeros()
        };
        if big == 0.0 || vec.norm() < 1e-12 {
            return Err(self.invalid(
                key,
                show,
                "must be a non-zero vector (it is normalised on load)",
            ));
        }
        Ok(Unit::new_normalize(vec))
    }

    fn unique_names<'n>(
        &self,
        table: &str,
        names: impl Iterator<Item = &'n str>,
    ) -> Result<(), ScenarioError> {
        let mut seen = std::collections::HashSet::new();
        for (i, n) in names.enumerate() {
            if n.trim().is_empty() {
                return Err(self.invalid(
                    format!("{table}[{i}].name"),
                    "\"\"",
                    "names must not be empty",
                ));
            }
            if !is_safe_name(n) {
                return Err(self.invalid(format!("{table}[{i}].name"), show_text(n), NAME_RULE));
            }
            if !seen.insert(n) {
                return Err(self.invalid(
                    format!("{table}[{i}].name"),
                    format!("\"{n}\""),
                    format!("duplicate name: each [[{table}]] name must be unique"),
                ));
            }
        }
        Ok(())
    }
}

impl Scenario {
    /// The single validating step from the raw file to a checked scenario.
    pub fn from_raw(origin: &str, raw: &RawScenario) -> Result<Scenario, ScenarioError> {
        let c = Check { origin };
        c.counts(raw)?;
        if raw.name.chars().count() > MAX_TITLE_CHARS || raw.name.chars().any(char::is_control) {
            return Err(c.invalid(
                "name",
                show_text(&raw.name),
                format!("the title is one line of at most {MAX_TITLE_CHARS} characters, without control characters"),
            ));
        }
        let o = &raw.orbit;
        let altitude_km = c.range("orbit.altitude_km", o.altitude_km, 150.0, 50_000.0, "km")?;
        let ltan = match (o.ltan_hours, o.ltdn_hours) {
            (Some(ltan), None) => c.range("orbit.ltan_hours", ltan, 0.0, 24.0, "h")?,
            (None, Some(ltdn)) => {
                (c.range("orbit.ltdn_hours", ltdn, 0.0, 24.0, "h")? + 12.0).rem_euclid(24.0)
            }
            (Some(_), Some(_)) => {
                return Err(c.invalid(
                    "orbit.ltdn_hours",
                    "(given with orbit.ltan_hours)",
                    "give orbit.ltan_hours or orbit.ltdn_hours (= LTAN ± 12 h), not both",
                ))
            }
            (None, None) => {
                return Err(c.missing(
                    "orbit.ltan_hours",
                    "give orbit.ltan_hours or orbit.ltdn_hours (= LTAN ± 12 h)",
                ))
            }
        };
        let (inclination_rad, inclination_from_j2) = match o.inclination_deg {
            Some(i) => (
                c.range("orbit.inclination_deg", i, 0.0, 180.0, "deg")?
                    .to_radians(),
                false,
            ),
            None => (
                CircularOrbit::sun_synchronous_inclination_rad(altitude_km).map_err(|e| {
                    c.invalid(
                        "orbit.inclination_deg",
                        "(absent: from J2)",
                        format!("{e}; give inclination_deg explicitly"),
                    )
                })?,
                true,
            ),
        };
        let orbit = CircularOrbit::from_ltan(altitude_km, inclination_rad, ltan);

        if raw.attitude.is_empty() {
            return Err(c.invalid(
                "attitude",
                "[]",
                "at least one [[attitude]] case is required",
            ));
        }
        c.unique_names("attitude", raw.attitude.iter().map(|a| a.name.as_str()))?;
        let mut attitude_cases = Vec::new();
        for a in &raw.attitude {
            let k = |f: &str| format!("attitude.{}.{f}", a.name);
            attitude_cases.push(AttitudeCase {
                name: a.name.clone(),
                offsets: EulerOffsets::from_deg(
                    c.range(&k("roll_deg"), a.roll_deg, -180.0, 180.0, "deg")?,
                    c.range(&k("pitch_deg"), a.pitch_deg, -90.0, 90.0, "deg")?,
                    c.range(&k("yaw_deg"), a.yaw_deg, -180.0, 180.0, "deg")?,
                ),
            });
        }

        if raw.seasons.is_empty() {
            return Err(c.invalid(
                "seasons",
                "[]",
                "at least one [[seasons]] entry is required",
            ));
        }
        c.unique_names("seasons", raw.seasons.iter().map(|s| s.name.as_str()))?;
        let mut seasons = Vec::new();
        for s in &raw.seasons {
            let k = |f: &str| format!("seasons.{}.{f}", s.name);
            let d = c.range(
                &k("sun_declination_deg"),
                s.sun_declination_deg,
                -23.5,
                23.5,
                "deg (the Sun's declination)",
            )?;
            let moon_eci = s
                .moon_eci
                .map(|m| c.unit_vector(&k("moon_eci"), m))
                .transpose()?;
            seasons.push(Season {
                name: s.name.clone(),
                sun: SeasonalSun {
                    declination_rad: d.to_radians(),
                    moon_eci,
                },
            });
        }

        if raw.trackers.is_empty() {
            return Err(c.invalid(
                "trackers",
                "[]",
                "at least one [[trackers]] entry is required",
            ));
        }
        c.unique_names("trackers", raw.trackers.iter().map(|t| t.name.as_str()))?;
        let mut trackers = Vec::new();
        for t in &raw.trackers {
            let k = |f: &str| format!("trackers.{}.{f}", t.name);
            let q_body_from_tracker = match (t.boresight_body, t.q_body_from_tracker) {
                (Some(_), Some(_)) => {
                    return Err(c.invalid(
                        k("q_body_from_tracker"),
                        "(both given)",
                        "give boresight_body or q_body_from_tracker, not both",
                    ))
                }
                (None, None) => {
                    return Err(c.missing(
                        k("boresight_body"),
                        "give boresight_body = [x, y, z] or q_body_from_tracker = [w, x, y, z]",
                    ))
                }
                (Some(b), None) => TrackerGeometry::mounting_from_boresight(
                    &c.unit_vector(&k("boresight_body"), b)?,
                ),
                (None, Some(q)) => {
                    let show = format!("[{}]", q.map(format_number).join(", "));
                    if q.iter().any(|x| !x.is_finite()) {
                        return Err(c.invalid(
                            k("q_body_from_tracker"),
                            show,
                            "components must be finite numbers",
                        ));
                    }
                    let qq = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
                    if qq.norm() < 1e-9 {
                        return Err(c.invalid(
                            k("q_body_from_tracker"),
                            show,
                            "must be a non-zero quaternion [w, x, y, z]",
                        ));
                    }
                    UnitQuaternion::from_quaternion(qq)
                }
            };
            let sun = c.range(&k("sun_keepout_deg"), t.sun_keepout_deg, 0.0, 180.0, "deg")?;
            let limb = c.range(
                &k("earth_limb_keepout_deg"),
                t.earth_limb_keepout_deg,
                0.0,
                180.0,
                "deg",
            )?;
            let moon = t
                .moon_keepout_deg
                .map(|m| c.range(&k("moon_keepout_deg"), m, 0.0, 180.0, "deg"))
                .transpose()?;
            trackers.push(TrackerGeometry::new(
                t.name.clone(),
                q_body_from_tracker,
                sun.to_radians(),
                limb.to_radians(),
                moon.map(f64::to_radians),
            ));
        }

        let ks = &raw.keepout;
        let orbits = c.range("keepout.orbits", ks.orbits, 1e-3, 10_000.0, "orbits")?;
        let duration_s = orbits * orbit.period_s();
        let step_s = c.positive("keepout.step_s", ks.step_s, "s")?;
        if duration_s / step_s > 2.0e7 {
            return Err(c.invalid(
                "keepout.step_s",
                step_s,
                format!("the scan would take {:.3e} samples (at most 2e7): use a larger step or fewer orbits", duration_s / step_s),
            ));
        }
        if step_s > duration_s / 8.0 {
            return Err(c.invalid(
                "keepout.step_s",
                step_s,
                format!(
                    "must be at most 1/8 of the scan ({:.1} s)",
                    duration_s / 8.0
                ),
            ));
        }
        let atmosphere_height_km = c.range(
            "keepout.atmosphere_height_km",
            ks.atmosphere_height_km,
            0.0,
            1000.0,
            "km",
        )?;
        let figure_attitude = c.lookup_or_default(
            "keepout.figure_attitude",
            ks.figure_attitude.as_deref(),
            "roll+30",
            attitude_cases.iter().map(|x| x.name.as_str()),
            "attitude case",
        )?;
        let figure_season = c.lookup_or_default(
            "keepout.figure_season",
            ks.figure_season.as_deref(),
            "winter",
            seasons.iter().map(|x| x.name.as_str()),
            "season",
        )?;

        let mut tracker_noise = Vec::new();
        for t in &raw.trackers {
            let k = |f: &str| format!("trackers.{}.{f}", t.name);
            tracker_noise.push(c.tracker_noise(&k(""), &t.noise())?);
        }
        let covariance = c.covariance(raw, &orbit, &attitude_cases, &trackers, &tracker_noise)?;
        let m = &raw.montecarlo;
        if m.runs < 3 {
            return Err(c.invalid(
                "montecarlo.runs",
                m.runs,
                "must be at least 3 (sample statistics)",
            ));
        }
        let mc_orbits = c.positive("montecarlo.orbits", m.orbits, "orbits")?;
        if mc_orbits > 1000.0 {
            return Err(c.invalid(
                "montecarlo.orbits",
                mc_orbits,
                "allowed up to 1000 orbits per run",
            ));
        }
        if u64::from(m.runs) > crate::montecarlo::stats::MAX_RUNS {
            return Err(c.invalid(
                "montecarlo.runs",
                m.runs,
                format!("allowed up to {}", crate::montecarlo::stats::MAX_RUNS),
            ));
        }
        if mc_orbits * orbit.period_s() < covariance.update_interval_s {
            return Err(c.invalid(
                "montecarlo.orbits",
                mc_orbits,
                "the run is shorter than one update",
            ));
        }
        let mc_case = c.lookup_or_default(
            "montecarlo.case",
            m.case.as_deref(),
            "lunar-gap",
            covariance.cases.iter().map(|x| x.name.as_str()),
            "covariance case",
        )?;
        let mission = match &raw.mission {
            None => None,
            Some(m) => {
                let start = crate::time::parse_epoch(&m.start).map_err(|e| {
                    c.invalid("mission.start", format!("\"{}\"", m.start), e.to_string())
                })?;
                crate::time::check_ephemeris_range(start).map_err(|e| {
                    c.invalid("mission.start", format!("\"{}\"", m.start), e.to_string())
                })?;
                let days = c.positive("mission.duration_days", m.duration_days, "days")?;
                if days * 86_400.0 < 2.0 * orbit.period_s() {
                    return Err(c.invalid(
                        "mission.duration_days",
                        days,
                        format!(
                            "must cover at least two orbits ({:.3} days)",
                            2.0 * orbit.period_s() / 86_400.0
                        ),
                    ));
                }
                if days > 3660.0 {
                    return Err(c.invalid(
                        "mission.duration_days",
                        days,
                        "allowed up to 3660 days",
                    ));
                }
                let end = start + hifitime::Duration::from_seconds(days * 86_400.0);
                crate::time::check_ephemeris_range(end)
                    .map_err(|e| c.invalid("mission.duration_days", days, e.to_string()))?;
                let step_s = c.positive("mission.step_s", m.step_s, "s")?;
                if step_s < 0.1 {
                    return Err(c.invalid(
                        "mission.step_s",
                        step_s,
                        "allowed 0.1 to 600 s (edges are refined to 1 ms below the step)",
                    ));
                }
                if days * 86_400.0 / step_s > 5.0e7 {
                    return Err(c.invalid("mission.step_s", step_s, format!("the scan would take {:.3e} samples (at most 5e7): use a larger step or a shorter span", days * 86_400.0 / step_s)));
                }
                if step_s > 600.0 {
                    return Err(c.invalid(
                        "mission.step_s",
                        step_s,
                        "allowed up to 600 s (events shorter than the step can be missed)",
                    ));
                }
                let attitude = c.lookup_or_default(
                    "mission.attitude",
                    m.attitude.as_deref(),
                    "nominal",
                    attitude_cases.iter().map(|x| x.name.as_str()),
                    "attitude case",
                )?;
                let (orbit_m, offset) = match &m.tle {
                    Some([l1, l2]) => {
                        let tle = crate::orbit::tle::TleOrbit::from_lines(l1, l2).map_err(|e| {
                            c.invalid("mission.tle", "(the two lines)", e.to_string())
                        })?;
                        let offset = (start - tle.epoch()).to_seconds();
                        tle.check_span(offset, offset + days * 86_400.0, 3600.0)
                            .map_err(|e| {
                                c.invalid("mission.tle", "(the two lines)", e.to_string())
                            })?;
                        (MissionOrbit::Tle(Box::new(tle)), offset)
                    }
                    None => {
                        let raan = crate::orbit::kepler::mean_sun_right_ascension_rad(start)
                            + (ltan - 12.0) * 15f64.to_radians();
                        let el = crate::orbit::kepler::KeplerianElements::new(
                            start,
                            orbit.radius_km(),
                            0.0,
                            orbit.inclination_rad,
                            raan.rem_euclid(std::f64::consts::TAU),
                            0.0,
                            0.0,
                        )
                        .map_err(|e| c.invalid("orbit", "(at mission.start)", e.to_string()))?;
                        (MissionOrbit::Circular(el), 0.0)
                    }
                };
                Some(Mission {
                    start,
                    duration_s: days * 86_400.0,
                    step_s,
                    attitude,
                    orbit: orbit_m,
                    orbit_offset_s: offset,
                })
            }
        };
        let montecarlo = MonteCarloSettings {
            runs: m.runs,
            seed: m.seed,
            duration_s: mc_orbits * orbit.period_s(),
            case: mc_case,
        };
        let req = &raw.requirements;
        let per_axis = |key: &str,
                        v: Option<[f64; 3]>,
                        to_si: fn(f64) -> f64,
                        unit: &str|
         -> Result<Option<[f64; 3]>, ScenarioError> {
            v.map(|a| {
                let mut out = [0.0; 3];
                for (i, x) in a.iter().enumerate() {
                    out[i] = to_si(c.positive(&format!("{key}[{i}]"), *x, unit)?);
                }
                Ok(out)
            })
            .transpose()
        };
        let requirements = Requirements {
            attitude_knowledge_rad_3sigma: per_axis(
                "requirements.attitude_knowledge_arcsec_3sigma",
                req.attitude_knowledge_arcsec_3sigma,
                arcsec_to_rad,
                "arcsec",
            )?,
            drift_rad_per_s_3sigma: per_axis(
                "requirements.drift_deg_per_hr_3sigma",
                req.drift_deg_per_hr_3sigma,
                deg_per_hr_to_rad_per_s,
                "deg/h",
            )?,
        };

        let scenario = Scenario {
            name: raw.name.clone(),
            orbit,
            inclination_from_j2,
            keepout: KeepoutSettings {
                duration_s,
                step_s,
                atmosphere_height_km,
                figure_attitude,
                figure_season,
            },
            attitude_cases,
            seasons,
            trackers,
            tracker_noise,
            covariance,
            montecarlo,
            requirements,
            mission,
        };
        c.resources(&scenario)?;
        Ok(scenario)
    }
}

impl Check<'_> {
    /// The index of the entry called `name` among `names`, or an error
    /// listing them.
    fn lookup<'n>(
        &self,
        key: &str,
        name: &str,
        names: impl Iterator<Item = &'n str> + Clone,
        what: &str,
    ) -> Result<usize, ScenarioError> {
        names.clone().position(|n| n == name).ok_or_else(|| {
            self.invalid(
                key,
                show_text(name),
                format!(
                    "unknown {what}; have: {}",
                    names.collect::<Vec<_>>().join(", ")
                ),
            )
        })
    }

    /// [`Check::lookup`] when the key is given; when it is absent, the entry
    /// called `preferred` (the embedded default's choice) if there is one,
    /// else the first entry.
    fn lookup_or_default<'n>(
        &self,
        key: &str,
        name: Option<&str>,
        preferred: &str,
        names: impl Iterator<Item = &'n str> + Clone,
        what: &str,
    ) -> Result<usize, ScenarioError> {
        match name {
            Some(name) => self.lookup(key, name, names, what),
            None => Ok(names.clone().position(|n| n == preferred).unwrap_or(0)),
        }
    }

    fn nonneg(&self, key: &str, v: f64, unit: &str) -> Result<f64, ScenarioError> {
        self.finite(key, v)?;
        if v < 0.0 {
            return Err(self.invalid(key, v, format!("must be 0 or more {unit}")));
        }
        Ok(v)
    }

    /// `prefix` ends with a dot (or is empty).
    fn tracker_noise(
        &self,
        prefix: &str,
        n: &raw::RawTrackerNoise,
    ) -> Result<TrackerNoise, ScenarioError> {
        let k = |f: &str| format!("{prefix}{f}");
        let cross = self.nonneg(&k("nea_arcsec_3sigma"), n.nea_arcsec_3sigma, "arcsec")?;
        let about = match n.nea_about_boresight_arcsec_3sigma {
            Some(a) => self.nonneg(&k("nea_about_boresight_arcsec_3sigma"), a, "arcsec")?,
            None => cross,
        };
        if cross == 0.0 || about == 0.0 {
            return Err(self.invalid(
                k("nea_arcsec_3sigma"),
                cross.min(about),
                "a tracker needs some noise: must be greater than 0 arcsec",
            ));
        }
        Ok(TrackerNoise {
            sample_period_s: self.positive(&k("sample_period_s"), n.sample_period_s, "s")?,
            nea_cross_rad: arcsec_to_rad(cross / 3.0),
            nea_about_boresight_rad: arcsec_to_rad(about / 3.0),
            bias_rad: arcsec_to_rad(
                self.nonneg(&k("bias_arcsec_3sigma"), n.bias_arcsec_3sigma, "arcsec")? / 3.0,
            ),
        })
    }

    fn multiple(&self, key: &str, long: f64, short: f64, what: &str) -> Result<(), ScenarioError> {
        let r = long / short;
        if (r - r.round()).abs() > 1e-9 * r.max(1.0) || r.round() < 1.0 {
            return Err(self.invalid(
                key,
                long,
                format!(
                    "must be a whole multiple of {what} ({} s)",
                    format_number(short)
                ),
            ));
        }
        Ok(())
    }

    fn covariance(
        &self,
        raw: &RawScenario,
        orbit: &CircularOrbit,
        attitude_cases: &[AttitudeCase],
        trackers: &[TrackerGeometry],
        tracker_noise: &[TrackerNoise],
    ) -> Result<CovarianceSettings, ScenarioError> {
        let g = &raw.gyro;
        let gyro_period = self.range("gyro.sample_period_s", g.sample_period_s, 1e-3, 10.0, "s")?;
        let arw = match (g.arw_deg_per_sqrt_s_3sigma, g.arw_deg_per_sqrt_hr_3sigma) {
            (Some(v), None) => deg_per_sqrt_s_to_rad_per_sqrt_s(
                self.nonneg("gyro.arw_deg_per_sqrt_s_3sigma", v, "deg/sqrt(s)")? / 3.0,
            ),
            (None, Some(v)) => deg_per_sqrt_hr_to_rad_per_sqrt_s(
                self.nonneg("gyro.arw_deg_per_sqrt_hr_3sigma", v, "deg/sqrt(h)")? / 3.0,
            ),
            (None, None) => {
                return Err(self.missing(
                    "gyro.arw_deg_per_sqrt_s_3sigma",
                    "give arw_deg_per_sqrt_s_3sigma or arw_deg_per_sqrt_hr_3sigma",
                ))
            }
            (Some(_), Some(_)) => {
                return Err(self.invalid(
                    "gyro.arw_deg_per_sqrt_hr_3sigma",
                    "(both given)",
                    "give one angle-random-walk key",
                ))
            }
        };
        let rrw = match (g.rrw_deg_per_sqrt_s3_3sigma, g.rrw_deg_per_hr_per_sqrt_hr_3sigma, g.bias_stability_deg_per_hr_3sigma) {
            (Some(v), None, None) => deg_per_sqrt_s3_to_rad_per_sqrt_s3(self.nonneg("gyro.rrw_deg_per_sqrt_s3_3sigma", v, "deg/sqrt(s^3)")? / 3.0),
            (None, Some(v), None) => deg_per_hr_per_sqrt_hr_to_rad_per_sqrt_s3(self.nonneg("gyro.rrw_deg_per_hr_per_sqrt_hr_3sigma", v, "deg/h/sqrt(h)")? / 3.0),
            (None, None, Some(v)) => {
                let sb = deg_per_hr_to_rad_per_s(self.nonneg("gyro.bias_stability_deg_per_hr_3sigma", v, "deg/h")? / 3.0);
                let tau = self.required("gyro.bias_stability_tau_s", g.bias_stability_tau_s, "required with gyro.bias_stability_deg_per_hr_3sigma")?;
                let tau = self.positive("gyro.bias_stability_tau_s", tau, "s")?;
                GyroModel::rrw_from_bias_stability(sb, tau)
            }
            (None, None, None) => return Err(self.missing("gyro.rrw_deg_per_sqrt_s3_3sigma", "give rrw_deg_per_sqrt_s3_3sigma, rrw_deg_per_hr_per_sqrt_hr_3sigma or bias_stability_deg_per_hr_3sigma")),
            _ => return Err(self.invalid("gyro.rrw_deg_per_sqrt_s3_3sigma", "(more than one given)", "give one rate-random-walk key")),
        };
        let gyro = GyroModel {
            arw_rad_per_sqrt_s: arw,
            rrw_rad_per_sqrt_s3: rrw,
            initial_bias_sigma_rad_per_s: deg_per_hr_to_rad_per_s(
                self.nonneg(
                    "gyro.initial_bias_deg_per_hr_3sigma",
                    g.initial_bias_deg_per_hr_3sigma,
                    "deg/h",
                )? / 3.0,
            ),
            sample_period_s: gyro_period,
            scale_factor_sigma: self.nonneg(
                "gyro.scale_factor_ppm_3sigma",
                g.scale_factor_ppm_3sigma,
                "ppm",
            )? * 1e-6
                / 3.0,
            misalignment_sigma_rad: arcsec_to_rad(
                self.nonneg(
                    "gyro.misalignment_arcsec_3sigma",
                    g.misalignment_arcsec_3sigma,
                    "arcsec",
                )? / 3.0,
            ),
        };
        let f = &raw.filter;
        let update = self.positive("filter.update_interval_s", f.update_interval_s, "s")?;
        let measurement = match f.measurement.as_str() {
            "fused" => MeasurementMode::Fused,
            "per-tracker" => MeasurementMode::PerTracker,
            other => {
                return Err(self.invalid(
                    "filter.measurement",
                    format!("\"{other}\""),
                    "allowed: \"fused\", \"per-tracker\"",
                ))
            }
        };
        let partial_windows = match f.partial_windows.as_str() {
            "skip" => PartialWindowPolicy::Skip,
            "use-valid-samples" => PartialWindowPolicy::UseValidSamples,
            other => {
                return Err(self.invalid(
                    "filter.partial_windows",
                    format!("\"{other}\""),
                    "allowed: \"skip\", \"use-valid-samples\"",
                ))
            }
        };
        if measurement == MeasurementMode::Fused {
            // The trap: noise keys on a tracker that the fused filter never reads.
            for t in &raw.trackers {
                if let Some((key, v)) = t.given_noise_keys().first() {
                    return Err(self.invalid(
                        format!("trackers.{}.{key}", t.name),
                        v,
                        "is not used with filter.measurement = \"fused\" (the filter uses \
                         [fused_measurement]): set filter.measurement = \"per-tracker\" or \
                         remove the key",
                    ));
                }
            }
        }
        let fused = self.tracker_noise("fused_measurement.", &raw.fused_measurement)?;
        let periods: Vec<(String, f64)> = match measurement {
            MeasurementMode::Fused => vec![(
                "fused_measurement.sample_period_s".into(),
                fused.sample_period_s,
            )],
            MeasurementMode::PerTracker => trackers
                .iter()
                .zip(tracker_noise)
                .map(|(t, n)| {
                    (
                        format!("trackers.{}.sample_period_s", t.name),
                        n.sample_period_s,
                    )
                })
                .collect(),
        };
        for (key, p) in &periods {
            self.multiple(key, *p, gyro_period, "gyro.sample_period_s")?;
            self.multiple("filter.update_interval_s", update, *p, key)?;
        }
        let initial_attitude_sigma_rad = arcsec_to_rad(
            self.positive(
                "filter.initial_attitude_arcsec_3sigma",
                f.initial_attitude_arcsec_3sigma,
                "arcsec",
            )? / 3.0,
        );
        let max_rate_rad_per_s = deg_to_rad(self.range(
            "filter.max_rate_deg_per_s",
            f.max_rate_deg_per_s,
            1e-6,
            3600.0,
            "deg/s",
        )?);
        let innovation_gate_sigma = f.innovation_gate_sigma;
        if innovation_gate_sigma.is_nan() || innovation_gate_sigma < 3.0 {
            return Err(self.invalid(
                "filter.innovation_gate_sigma",
                innovation_gate_sigma,
                "allowed 3 or more sigma, or inf (no gate)",
            ));
        }

        let cv = &raw.covariance;
        let orbits = self.positive("covariance.orbits", cv.orbits, "orbits")?;
        let period = orbit.period_s();
        let duration_s = orbits * period;
        if duration_s < update {
            return Err(self.invalid(
                "covariance.orbits",
                orbits,
                format!("the run ({duration_s:.1} s) is shorter than one update ({update} s)"),
            ));
        }
        if orbits > 20_000.0 {
            return Err(self.invalid("covariance.orbits", orbits, "allowed up to 20000 orbits"));
        }
        let attitude = self.lookup_or_default(
            "covariance.attitude",
            cv.attitude.as_deref(),
            "nominal",
            attitude_cases.iter().map(|x| x.name.as_str()),
            "attitude case",
        )?;
        if cv.cases.is_empty() {
            return Err(self.invalid(
                "covariance.cases",
                "[]",
                "at least one [[covariance.cases]] entry is required",
            ));
        }
        self.unique_names("covariance.cases", cv.cases.iter().map(|c| c.name.as_str()))?;
        let mut cases = Vec::new();
        for case in &cv.cases {
            let mut outages = Vec::new();
            let mut intervals_by_tracker: Vec<Vec<Interval>> = vec![Vec::new(); trackers.len()];
            for (oi, o) in case.outages.iter().enumerate() {
                let k = |f: &str| format!("covariance.cases.{}.outages[{oi}].{f}", case.name);
                let tr: Vec<usize> = match &o.trackers {
                    None => (0..trackers.len()).collect(),
                    Some(names) => names
                        .iter()
                        .map(|n| {
                            self.lookup(
                                &k("trackers"),
                                n,
                                trackers.iter().map(|t| t.name.as_str()),
                                "tracker",
                            )
                        })
                        .collect::<Result<_, _>>()?,
                };
                match o.kind.as_str() {
                    "per-orbit" => {
                        let per_orbit = "required with kind = \"per-orbit\"";
                        let count = self.required(&k("count"), o.count, per_orbit)?;
                        if count == 0 {
                            return Err(self.invalid(k("count"), 0, "must be at least 1"));
                        }
                        let dur = self.required(&k("duration_min"), o.duration_min, per_orbit)?;
                        let dur = self.positive(&k("duration_min"), dur, "min")? * 60.0;
                        let first = self.nonneg(
                            &k("first_start_min"),
                            o.first_start_min.unwrap_or(0.0),
                            "min",
                        )? * 60.0;
                        if f64::from(count) * dur >= period {
                            return Err(self.invalid(k("duration_min"), dur / 60.0, format!("{count} gap(s) of this length fill the whole orbit ({:.2} min)", period / 60.0)));
                        }
                        if first >= period {
                            return Err(self.invalid(
                                k("first_start_min"),
                                first / 60.0,
                                format!("must be less than one orbit ({:.2} min)", period / 60.0),
                            ));
                        }
                        for j in 0..count {
                            let s0 = first + f64::from(j) * period / f64::from(count);
                            for &t in &tr {
                                intervals_by_tracker[t].push(Interval::new(s0, s0 + dur));
                                intervals_by_tracker[t]
                                    .push(Interval::new(s0 - period, s0 + dur - period));
                            }
                        }
                        outages.push(OutageSpec::PerOrbit {
                            trackers: tr,
                            count,
                            duration_s: dur,
                            first_start_s: first,
                        });
                    }
                    "interval" => {
                        let interval = "required with kind = \"interval\"";
                        let s0 = self.required(&k("start_s"), o.start_s, interval)?;
                        let s0 = self.nonneg(&k("start_s"), s0, "s")?;
                        let e0 = self.required(&k("end_s"), o.end_s, interval)?;
                        let e0 = self.finite(&k("end_s"), e0)?;
                        if e0 <= s0 {
                            return Err(self.invalid(
                                k("end_s"),
                                e0,
                                format!("must be after start_s ({} s)", format_number(s0)),
                            ));
                        }
                        for &t in &tr {
                            intervals_by_tracker[t].push(Interval::new(s0, e0));
                        }
                        outages.push(OutageSpec::Interval {
                            trackers: tr,
                            interval: Interval::new(s0, e0),
                        });
                    }
                    other => {
                        return Err(self.invalid(
                            k("kind"),
                            format!("\"{other}\""),
                            "allowed: \"per-orbit\", \"interval\"",
                        ))
                    }
                }
            }
            for (t, iv) in intervals_by_tracker.iter_mut().enumerate() {
                iv.sort_by(|a, b| a.start_s.total_cmp(&b.start_s));
                if let Some(w) = iv.windows(2).find(|w| w[1].start_s < w[0].end_s) {
                    return Err(self.invalid(
                        format!("covariance.cases.{}.outages", case.name),
                        format!(
                            "[{}, {}] s and [{}, {}] s",
                            format_number(w[0].start_s),
                            format_number(w[0].end_s),
                            format_number(w[1].start_s),
                            format_number(w[1].end_s)
                        ),
                        format!(
                            "outages of tracker {} overlap; give them as one outage",
                            trackers[t].name
                        ),
                    ));
                }
            }
            cases.push(CovarianceCase {
                name: case.name.clone(),
                outages,
            });
        }
        // Bounds past which the small-angle error model (and the numbers) stop
        // meaning anything; each is far beyond any real sensor.
        let limits: [(&str, f64, f64, &str); 6] = [
            (
                "gyro.arw_deg_per_sqrt_s_3sigma",
                gyro.arw_rad_per_sqrt_s,
                deg_to_rad(1.0) / 3.0,
                "at most 1 deg/sqrt(s) (3-sigma)",
            ),
            (
                "gyro.rrw_deg_per_sqrt_s3_3sigma",
                gyro.rrw_rad_per_sqrt_s3,
                deg_to_rad(0.1) / 3.0,
                "at most 0.1 deg/sqrt(s^3)",
            ),
            (
                "gyro.initial_bias_deg_per_hr_3sigma",
                gyro.initial_bias_sigma_rad_per_s,
                deg_per_hr_to_rad_per_s(36_000.0) / 3.0,
                "at most 36000 deg/h",
            ),
            (
                "gyro.scale_factor_ppm_3sigma",
                gyro.scale_factor_sigma,
                0.1 / 3.0,
                "at most 100000 ppm",
            ),
            (
                "gyro.misalignment_arcsec_3sigma",
                gyro.misalignment_sigma_rad,
                deg_to_rad(5.0) / 3.0,
                "at most 18000 arcsec (the error model is small-angle)",
            ),
            (
                "filter.initial_attitude_arcsec_3sigma",
                initial_attitude_sigma_rad,
                deg_to_rad(30.0) / 3.0,
                "at most 108000 arcsec (30 deg; the filter is small-angle)",
            ),
        ];
        for (key, v, max, why) in limits {
            if v > max {
                return Err(self.invalid(key, format!("{:.6e} (1-sigma, SI)", v), why));
            }
        }
        let noises: Vec<(String, &TrackerNoise)> =
            std::iter::once(("fused_measurement".to_string(), &fused))
                .chain(
                    trackers
                        .iter()
                        .map(|t| format!("trackers.{}", t.name))
                        .zip(tracker_noise.iter()),
                )
                .collect();
        for (key, n) in noises {
            if n.nea_cross_rad.max(n.nea_about_boresight_rad) > deg_to_rad(10.0) / 3.0
                || n.bias_rad > deg_to_rad(10.0) / 3.0
            {
                return Err(self.invalid(
                    format!("{key}.nea_arcsec_3sigma"),
                    "(noise or bias above 36000 arcsec)",
                    "at most 36000 arcsec (the error model is small-angle)",
                ));
            }
        }
        Ok(CovarianceSettings {
            gyro,
            measurement,
            fused,
            update_interval_s: update,
            partial_windows,
            initial_attitude_sigma_rad,
            max_rate_rad_per_s,
            innovation_gate_sigma,
            duration_s,
            attitude,
            cases,
        })
    }
}
