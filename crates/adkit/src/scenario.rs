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

use nalgebra::Matrix3;

use crate::attitude::EulerOffsets;
use crate::covariance::{Channel, CovarianceSetup, PartialWindowPolicy};
use crate::ephem::SeasonalSun;
use crate::interval::Interval;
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
    /// Run length, s.
    pub duration_s: f64,
    /// Index of the attitude case used for the body rate.
    pub attitude: usize,
    /// The cases.
    pub cases: Vec<CovarianceCase>,
}

impl Scenario {
    /// Outage intervals of each tracker over the run for covariance case `case`.
    pub fn tracker_outages(&self, case: usize) -> Vec<Vec<Interval>> {
        let cs = &self.covariance;
        let period = self.orbit.period_s();
        let mut out = vec![Vec::new(); self.trackers.len()];
        for spec in &cs.cases[case].outages {
            match spec {
                OutageSpec::PerOrbit {
                    trackers,
                    count,
                    duration_s,
                    first_start_s,
                } => {
                    let n_orbits = (cs.duration_s / period).ceil() as usize + 1;
                    for k in 0..n_orbits {
                        for j in 0..*count {
                            let t0 = k as f64 * period
                                + first_start_s
                                + j as f64 * period / f64::from(*count);
                            if t0 < cs.duration_s {
                                for &t in trackers {
                                    out[t].push(Interval::new(
                                        t0,
                                        (t0 + duration_s).min(cs.duration_s),
                                    ));
                                }
                            }
                        }
                    }
                }
                OutageSpec::Interval { trackers, interval } => {
                    for &t in trackers {
                        out[t].push(*interval);
                    }
                }
            }
        }
        out.into_iter().map(crate::interval::union).collect()
    }

    /// The covariance engine's setup for case `case`.
    pub fn covariance_setup(&self, case: usize) -> CovarianceSetup {
        let cs = &self.covariance;
        let outages = self.tracker_outages(case);
        let channels = match cs.measurement {
            MeasurementMode::Fused => {
                // The assembly is blind only when every tracker is.
                let all = crate::interval::intersect_all(&outages);
                vec![Channel {
                    name: "fused".into(),
                    dcm_body_from_sensor: Matrix3::identity(),
                    noise: cs.fused,
                    outages: all,
                }]
            }
            MeasurementMode::PerTracker => self
                .trackers
                .iter()
                .zip(&self.tracker_noise)
                .zip(outages)
                .map(|((t, n), o)| Channel {
                    name: t.name.clone(),
                    dcm_body_from_sensor: *t.q_body_from_tracker.to_rotation_matrix().matrix(),
                    noise: *n,
                    outages: o,
                })
                .collect(),
        };
        let profile =
            crate::attitude::LvlhHold::new(self.orbit, self.attitude_cases[cs.attitude].offsets);
        let truth_has_tracker_bias = channels.iter().any(|c| c.noise.bias_rad > 0.0);
        CovarianceSetup {
            gyro: cs.gyro,
            channels,
            update_interval_s: cs.update_interval_s,
            partial_windows: cs.partial_windows,
            initial_attitude_sigma_rad: cs.initial_attitude_sigma_rad,
            duration_s: cs.duration_s,
            body_rate_body: crate::attitude::AttitudeProfile::body_rate_body(&profile, 0.0),
            peak_window_s: self.orbit.period_s(),
            truth_has_tracker_bias,
            compute_budget: true,
            max_stored_epochs: crate::covariance::MAX_STORED_EPOCHS,
        }
    }
}

/// A loaded scenario with its resolved document (the file with overrides
/// applied, comments kept), which a user can save and edit.
#[derive(Debug, Clone)]
pub struct LoadedScenario {
    /// The checked scenario.
    pub scenario: Scenario,
    /// The resolved TOML text.
    pub document: String,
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
}

/// Parses `text` (from `origin`), applies `overrides` (`key.path=value`) and
/// validates the result.
pub fn load_scenario(
    origin: &str,
    text: &str,
    overrides: &[String],
) -> Result<LoadedScenario, ScenarioError> {
    let mut doc: DocumentMut = text.parse().map_err(|e: toml_edit::TomlError| {
        let (line, column) = e.span().map(|s| line_col(text, s.start)).unwrap_or((1, 1));
        ScenarioError::Syntax {
            origin: origin.into(),
            line,
            column,
            message: e.message().trim().replace('\n', "; "),
        }
    })?;
    for spec in overrides {
        apply_override(&mut doc, spec)?;
    }
    let resolved = doc.to_string();
    let raw = deserialize(origin, &resolved, overrides)?;
    let scenario = Scenario::from_raw(origin, &raw)?;
    Ok(LoadedScenario {
        scenario,
        document: resolved,
    })
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

fn deserialize(
    origin: &str,
    text: &str,
    overrides: &[String],
) -> Result<RawScenario, ScenarioError> {
    let de = toml::Deserializer::new(text);
    serde_path_to_error::deserialize::<_, RawScenario>(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.inner();
        let at = inner
            .span()
            .map(|s| {
                let (l, c) = line_col(text, s.start);
                format!(":{l}:{c}")
            })
            .unwrap_or_default();
        let message = inner.message().trim().replace('\n', "; ");
        let blamed_override = |key: &str| {
            overrides.iter().find(|o| {
                o.split_once('=')
                    .is_some_and(|(p, _)| p.trim().rsplit('.').next() == Some(key))
            })
        };
        if let Some(rest) = message.strip_prefix("unknown field `") {
            let (key, tail) = rest.split_once('`').unwrap_or((rest, ""));
            let allowed: Vec<&str> = tail.split('`').skip(1).step_by(2).collect();
            let hint = suggestion(key, &allowed);
            let key_path = if path.rsplit('.').next() == Some(key) {
                path.clone()
            } else if path == "." || path.is_empty() {
                key.to_string()
            } else {
                format!("{path}.{key}")
            };
            if let Some(spec) = blamed_override(key) {
                return ScenarioError::Override {
                    spec: spec.clone(),
                    message: format!("the scenario has no key `{key_path}`{hint}"),
                };
            }
            return ScenarioError::UnknownKey {
                origin: origin.into(),
                at,
                key_path,
                hint,
            };
        }
        let leaf = path.rsplit('.').next().unwrap_or("");
        if let Some(spec) = blamed_override(leaf) {
            return ScenarioError::Override {
                spec: spec.clone(),
                message: format!("`{path}`: {message}"),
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
                    format!(
                        "no [[{walked}]] entry named `{seg}` (have: {})",
                        names.join(", ")
                    )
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

struct Check<'a> {
    origin: &'a str,
}

impl Check<'_> {
    fn invalid(
        &self,
        key_path: impl Into<String>,
        value: impl ToString,
        allowed: impl Into<String>,
    ) -> ScenarioError {
        ScenarioError::Invalid {
            origin: self.origin.into(),
            key_path: key_path.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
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
            return Err(self.invalid(key, v, format!("allowed {lo} to {hi} {unit}")));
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
        let show = format!("[{}, {}, {}]", v[0], v[1], v[2]);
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
        let o = &raw.orbit;
        let altitude_km = c.range("orbit.altitude_km", o.altitude_km, 150.0, 50_000.0, "km")?;
        let ltan = c.range("orbit.ltan_hours", o.ltan_hours, 0.0, 24.0, "h")?;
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
                    return Err(c.invalid(
                        k("boresight_body"),
                        "(missing)",
                        "give boresight_body = [x, y, z] or q_body_from_tracker = [w, x, y, z]",
                    ))
                }
                (Some(b), None) => TrackerGeometry::mounting_from_boresight(
                    &c.unit_vector(&k("boresight_body"), b)?,
                ),
                (None, Some(q)) => {
                    let show = format!("{q:?}");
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
        let figure_attitude = c.lookup(
            "keepout.figure_attitude",
            &ks.figure_attitude,
            attitude_cases.iter().map(|x| x.name.as_str()),
            "attitude case",
        )?;
        let figure_season = c.lookup(
            "keepout.figure_season",
            &ks.figure_season,
            seasons.iter().map(|x| x.name.as_str()),
            "season",
        )?;

        let mut tracker_noise = Vec::new();
        for t in &raw.trackers {
            let k = |f: &str| format!("trackers.{}.{f}", t.name);
            tracker_noise.push(c.tracker_noise(
                &k(""),
                &raw::RawTrackerNoise {
                    sample_period_s: t.sample_period_s,
                    nea_arcsec_3sigma: t.nea_arcsec_3sigma,
                    nea_about_boresight_arcsec_3sigma: t.nea_about_boresight_arcsec_3sigma,
                    bias_arcsec_3sigma: t.bias_arcsec_3sigma,
                },
            )?);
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
        let mc_case = c.lookup(
            "montecarlo.case",
            &m.case,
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
                let attitude = c.lookup(
                    "mission.attitude",
                    &m.attitude,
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
                format!("\"{name}\""),
                format!(
                    "unknown {what}; have: {}",
                    names.collect::<Vec<_>>().join(", ")
                ),
            )
        })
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
                format!("must be a whole multiple of {what} ({short} s)"),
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
                return Err(self.invalid(
                    "gyro.arw_deg_per_sqrt_s_3sigma",
                    "(missing)",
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
                let tau = self.positive("gyro.bias_stability_tau_s", g.bias_stability_tau_s.unwrap_or(f64::NAN), "s (required with bias_stability_deg_per_hr_3sigma)")?;
                GyroModel::rrw_from_bias_stability(sb, tau)
            }
            (None, None, None) => return Err(self.invalid("gyro.rrw_deg_per_sqrt_s3_3sigma", "(missing)", "give rrw_deg_per_sqrt_s3_3sigma, rrw_deg_per_hr_per_sqrt_hr_3sigma or bias_stability_deg_per_hr_3sigma")),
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
        let attitude = self.lookup(
            "covariance.attitude",
            &cv.attitude,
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
                        let count = o.count.ok_or_else(|| {
                            self.invalid(k("count"), "(missing)", "per-orbit outages need count")
                        })?;
                        if count == 0 {
                            return Err(self.invalid(k("count"), 0, "must be at least 1"));
                        }
                        let dur = self.positive(
                            &k("duration_min"),
                            o.duration_min.unwrap_or(f64::NAN),
                            "min",
                        )? * 60.0;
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
                        let s0 = self.nonneg(&k("start_s"), o.start_s.unwrap_or(f64::NAN), "s")?;
                        let e0 = self.finite(&k("end_s"), o.end_s.unwrap_or(f64::NAN))?;
                        if e0 <= s0 {
                            return Err(self.invalid(
                                k("end_s"),
                                e0,
                                format!("must be after start_s ({s0} s)"),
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
                            "[{:.1}, {:.1}] s and [{:.1}, {:.1}] s",
                            w[0].start_s, w[0].end_s, w[1].start_s, w[1].end_s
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
            duration_s,
            attitude,
            cases,
        })
    }
}
