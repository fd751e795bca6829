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

use nalgebra::{Unit, UnitQuaternion, Vector3};
use toml_edit::{DocumentMut, Item, Value};

use crate::attitude::EulerOffsets;
use crate::ephem::SeasonalSun;
use crate::keepout::TrackerGeometry;
use crate::orbit::CircularOrbit;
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
    let mut new_value: Value = value_text
        .parse()
        .unwrap_or_else(|_| Value::from(value_text));
    let segments: Vec<&str> = path.split('.').collect();
    let mut item: &mut Item = doc.as_item_mut();
    let mut walked = String::new();
    for (i, seg) in segments.iter().enumerate() {
        let last = i + 1 == segments.len();
        let here = if walked.is_empty() {
            seg.to_string()
        } else {
            format!("{walked}.{seg}")
        };
        item = match item {
            Item::Table(t) => {
                if last {
                    if let Some(old) = t.get_mut(seg).and_then(Item::as_value_mut) {
                        *new_value.decor_mut() = old.decor().clone();
                        *old = new_value;
                    } else if t.get(seg).is_some_and(|i| !i.is_value()) {
                        return Err(err(format!("`{here}` is a table; set one of its keys")));
                    } else {
                        t.insert(seg, Item::Value(new_value));
                    }
                    return Ok(());
                }
                if !t.contains_key(seg) {
                    t.insert(seg, Item::Table(toml_edit::Table::new()));
                }
                t.get_mut(seg).expect("just inserted")
            }
            Item::ArrayOfTables(arr) => {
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
                        err(format!(
                            "no [[{walked}]] entry named `{seg}` (have: {})",
                            names.join(", ")
                        ))
                    })?;
                if last {
                    return Err(err(format!("`{here}` is a table; set one of its keys")));
                }
                let t = arr.get_mut(idx).expect("index checked");
                let key = segments[i + 1];
                let rest_last = i + 2 == segments.len();
                if !rest_last {
                    return Err(err(format!("`{here}.{key}` is not a table")));
                }
                if let Some(old) = t.get_mut(key).and_then(Item::as_value_mut) {
                    *new_value.decor_mut() = old.decor().clone();
                    *old = new_value;
                } else {
                    t.insert(key, Item::Value(new_value));
                }
                return Ok(());
            }
            Item::Value(Value::InlineTable(it)) if last => {
                it.insert(*seg, new_value);
                return Ok(());
            }
            _ => return Err(err(format!("`{walked}` is a value, not a table"))),
        };
        walked = here;
    }
    Ok(())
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
        let vec = Vector3::from(v);
        if vec.norm() < 1e-9 {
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
        let names = |v: Vec<&str>| v.join(", ");
        let figure_attitude = attitude_cases
            .iter()
            .position(|a| a.name == ks.figure_attitude)
            .ok_or_else(|| {
                c.invalid(
                    "keepout.figure_attitude",
                    format!("\"{}\"", ks.figure_attitude),
                    format!(
                        "unknown attitude case; have: {}",
                        names(attitude_cases.iter().map(|a| a.name.as_str()).collect())
                    ),
                )
            })?;
        let figure_season = seasons
            .iter()
            .position(|a| a.name == ks.figure_season)
            .ok_or_else(|| {
                c.invalid(
                    "keepout.figure_season",
                    format!("\"{}\"", ks.figure_season),
                    format!(
                        "unknown season; have: {}",
                        names(seasons.iter().map(|a| a.name.as_str()).collect())
                    ),
                )
            })?;

        Ok(Scenario {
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
        })
    }
}
