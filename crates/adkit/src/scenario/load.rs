//! Loading: TOML text → `--set` overrides → [`RawScenario`] (serde, with
//! errors that name the key, its line and the `--set` at fault) → the
//! checked [`Scenario`], plus the resolved document with every default
//! filled in. The embedded default scenario lives here.

use toml_edit::{DocumentMut, Item, Value};

use super::overrides::apply_override;
use super::raw::{RawScenario, RawSweepFile};
use super::{MeasurementMode, Scenario, ScenarioError, SweepSpec};

/// The paper's spacecraft (Rhee & Kim), as a commented scenario file.
pub const DEFAULT_SCENARIO_TOML: &str = include_str!("default.toml");
/// The origin name used in messages about the embedded default.
pub const EMBEDDED_ORIGIN: &str = "<embedded default scenario>";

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
}

/// The document with every key that was left to its default added with its
/// default value (marked `# default`), so that it shows what the analyses
/// use and loads back to the same scenario. Keys whose absence has a
/// meaning of its own (`orbit.inclination_deg`, `[mission]`, ...) stay
/// absent, and so do tracker noise keys in fused mode (an error there).
fn with_defaults(doc: &DocumentMut, raw: &RawScenario, scenario: &Scenario) -> String {
    let mut full = raw.clone();
    // A noise key left out is shown in its 3σ form; one given stays in the
    // form the user gave.
    full.gyro.fill_sigma_defaults();
    full.filter.fill_sigma_defaults();
    full.fused_measurement.fill_sigma_defaults();
    if scenario.covariance.measurement == MeasurementMode::PerTracker {
        for t in &mut full.trackers {
            t.fill_sigma_defaults();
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
    ScenarioSource::parse(origin, text)?.load(overrides)
}

/// A scenario file parsed once, from which scenarios with different
/// overrides are made (the designs of a sweep), each checked as
/// [`load_scenario`] checks it, with the same messages.
#[derive(Debug, Clone)]
pub struct ScenarioSource {
    origin: String,
    file: DocumentMut,
}

impl ScenarioSource {
    /// Parses `text` (from `origin`); a TOML syntax error names its line.
    ///
    /// A text larger than [`crate::io::input::MAX_SCENARIO_BYTES`] or with
    /// more than [`crate::io::input::MAX_TOML_TABLES`] tables is refused
    /// before it is parsed, so parsing takes bounded memory.
    pub fn parse(origin: &str, text: &str) -> Result<Self, ScenarioError> {
        use crate::io::input::{check_toml_shape, InputFileError, MAX_SCENARIO_BYTES};
        if text.len() as u64 > MAX_SCENARIO_BYTES {
            return Err(InputFileError::TooLarge {
                what: "scenario or sweep spec".into(),
                path: origin.to_string(),
                bytes: text.len() as u64,
                max: MAX_SCENARIO_BYTES,
            }
            .into());
        }
        check_toml_shape(origin, text)?;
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
        Ok(Self {
            origin: origin.into(),
            file,
        })
    }

    /// The origin named in messages.
    pub fn origin(&self) -> &str {
        &self.origin
    }

    /// The scenario with `overrides` applied, with its resolved document
    /// and warnings ([`load_scenario`]).
    pub fn load(&self, overrides: &[String]) -> Result<LoadedScenario, ScenarioError> {
        let (doc, raw, scenario) = self.checked(overrides)?;
        let warnings = scenario.warnings();
        Ok(LoadedScenario {
            document: with_defaults(&doc, &raw, &scenario),
            scenario,
            warnings,
        })
    }

    /// The checked scenario with `overrides` applied, without the resolved
    /// document (cheaper; the same errors as [`ScenarioSource::load`]).
    pub fn scenario(&self, overrides: &[String]) -> Result<Scenario, ScenarioError> {
        Ok(self.checked(overrides)?.2)
    }

    /// Whether `key` (a path as `--set` takes it) names a key of the
    /// scenario schema: `Err` with the message of `--set key=value` when
    /// the path cannot be set or the schema has no such key. A value out
    /// of range or of the wrong type is no error here.
    pub fn check_key_path(
        &self,
        overrides: &[String],
        key: &str,
        value: &str,
    ) -> Result<(), String> {
        let mut doc = self.file.clone();
        for spec in overrides {
            apply_override(&mut doc, spec).map_err(|e| e.to_string())?;
        }
        let spec = format!("{key}={value}");
        apply_override(&mut doc, &spec).map_err(|e| e.to_string())?;
        match deserialize::<RawScenario>(&self.origin, &doc, &doc.to_string()) {
            Err(e @ ScenarioError::UnknownKey { .. }) => Err(e.without_position().detail()),
            // An entry of a list of tables the scenario does not have
            // (`trackers.ST1.…` on a scenario of Earth and sun sensors
            // only): the override made a table where the schema wants a
            // list.
            Err(ScenarioError::Schema {
                key_path, message, ..
            }) if key.starts_with(&format!("{key_path}."))
                && message.contains("expected a sequence") =>
            {
                Err(format!(
                    "the scenario has no [[{key_path}]] entries, so `{key}` names none"
                ))
            }
            _ => Ok(()),
        }
    }

    /// Refuses a list of `--set`s in which two set the same scenario value
    /// under different spellings or twice (`trackers.ST1.x` and
    /// `trackers.0.x`, a `_1sigma` and a `_3sigma` form of one noise key,
    /// or one key and a table holding it): the error names both.
    pub fn check_distinct_keys(&self, overrides: &[String]) -> Result<(), ScenarioError> {
        let mut doc = self.file.clone();
        let mut seen: Vec<(String, &str)> = Vec::with_capacity(overrides.len());
        for spec in overrides {
            if let Some((path, _)) = spec.split_once('=') {
                let canon = canonical_key(&doc, path.trim());
                if let Some((_, first)) = seen.iter().find(|(c, _)| same_value(c, &canon)) {
                    return Err(ScenarioError::Override {
                        spec: crate::message::show_unquoted(spec, 80),
                        message: format!(
                            "sets the same scenario value as --set {}; give each value once",
                            crate::message::show_unquoted(first, 80)
                        ),
                    });
                }
                seen.push((canon, spec));
            }
            apply_override(&mut doc, spec)?;
        }
        Ok(())
    }

    /// The scenario value `key` (a path as `--set` takes it) names after
    /// `overrides`, spelled one way only ([`canonical_key`]), so that two
    /// spellings of one value compare equal.
    pub fn canonical_key_path(&self, overrides: &[String], key: &str) -> String {
        let mut doc = self.file.clone();
        for spec in overrides {
            if apply_override(&mut doc, spec).is_err() {
                break;
            }
        }
        canonical_key(&doc, key.trim())
    }

    /// The number at `key` (a path as `--set` takes it) in the resolved
    /// scenario with `overrides` (defaults filled in), in the key's own units.
    pub fn number_at(&self, overrides: &[String], key: &str) -> Result<f64, ScenarioError> {
        let loaded = self.load(overrides)?;
        let doc: DocumentMut =
            loaded
                .document
                .parse()
                .map_err(|e: toml_edit::TomlError| ScenarioError::Override {
                    spec: key.into(),
                    message: e.to_string(),
                })?;
        let not_found = |why: &str| ScenarioError::Invalid {
            origin: self.origin.clone(),
            key_path: key.into(),
            value: "(absent)".into(),
            allowed: why.into(),
        };
        let segments: Vec<&str> = key.split('.').collect();
        match number_in(doc.as_item(), &segments) {
            None => Err(not_found("the scenario has no value at this key")),
            Some(None) => Err(not_found("the value at this key is not a number")),
            Some(Some(v)) => Ok(v),
        }
    }

    fn checked(
        &self,
        overrides: &[String],
    ) -> Result<(DocumentMut, RawScenario, Scenario), ScenarioError> {
        let origin = self.origin.as_str();
        let mut doc = self.file.clone();
        for spec in overrides {
            apply_override(&mut doc, spec)?;
        }
        match check_document(origin, &doc) {
            Ok((raw, scenario)) => Ok((doc, raw, scenario)),
            Err(e) if overrides.is_empty() => Err(e),
            Err(e) => Err(blame(origin, &self.file, overrides, e)),
        }
    }
}

/// True when canonical key paths `a` and `b` set the same value: equal, or
/// one names a table that holds the other.
pub(crate) fn same_value(a: &str, b: &str) -> bool {
    a == b || b.starts_with(&format!("{a}.")) || a.starts_with(&format!("{b}."))
}

/// `key` spelled one way: entries of arrays of tables by their index
/// (`trackers.[0].sun_keepout_deg` for `trackers.ST1.…` and
/// `trackers.0.…`), and a last segment's `_1sigma`/`_3sigma` as `_Nsigma`
/// (the two forms set one value). Segments past what the document holds
/// stay as written.
fn canonical_key(doc: &DocumentMut, key: &str) -> String {
    let segments: Vec<&str> = key.split('.').map(str::trim).collect();
    let mut out = Vec::with_capacity(segments.len());
    canonical_segments(Some(doc.as_item()), &segments, &mut out);
    out.join(".")
}

/// [`canonical_key`] of `segments` below `item` (None: past the document).
fn canonical_segments(item: Option<&Item>, segments: &[&str], out: &mut Vec<String>) {
    let Some((seg, rest)) = segments.split_first() else {
        return;
    };
    if let Some(Item::ArrayOfTables(a)) = item {
        let idx = a
            .iter()
            .position(|t| t.get("name").and_then(Item::as_str) == Some(seg))
            .or_else(|| seg.parse::<usize>().ok().filter(|&k| k < a.len()));
        if let Some(k) = idx {
            out.push(format!("[{k}]"));
            // The entry's own keys.
            if let Some((key, below)) = rest.split_first() {
                out.push(if below.is_empty() {
                    sigma_form(key)
                } else {
                    key.to_string()
                });
                canonical_segments(a.get(k).and_then(|t| t.get(key)), below, out);
            }
            return;
        }
    }
    out.push(if rest.is_empty() {
        sigma_form(seg)
    } else {
        seg.to_string()
    });
    canonical_segments(item.and_then(|it| it.get(seg)), rest, out);
}

/// A key's last segment with its sigma form written as `_Nsigma`.
fn sigma_form(seg: &str) -> String {
    for form in ["_1sigma", "_3sigma"] {
        if let Some(stem) = seg.strip_suffix(form) {
            return format!("{stem}_Nsigma");
        }
    }
    seg.to_string()
}

/// The number at `segments` under `item`: tables by key, arrays of tables
/// by entry name or index (as `--set` addresses them). `None`: no value
/// there; `Some(None)`: a value that is not a number.
fn number_in(item: &Item, segments: &[&str]) -> Option<Option<f64>> {
    let Some((seg, rest)) = segments.split_first() else {
        return Some(
            item.as_float()
                .or_else(|| item.as_integer().map(|i| i as f64)),
        );
    };
    match item {
        Item::ArrayOfTables(a) => {
            let i = a
                .iter()
                .position(|t| t.get("name").and_then(Item::as_str) == Some(seg))
                .or_else(|| seg.parse::<usize>().ok())?;
            number_in_table(a.get(i)?, rest)
        }
        Item::Table(t) => number_in_table(t, segments),
        Item::Value(v) => number_in_value(v, segments),
        Item::None => None,
    }
}

fn number_in_table(t: &dyn toml_edit::TableLike, segments: &[&str]) -> Option<Option<f64>> {
    let (seg, rest) = segments.split_first()?;
    number_in(t.get(seg)?, rest)
}

fn number_in_value(v: &Value, segments: &[&str]) -> Option<Option<f64>> {
    let Some((seg, rest)) = segments.split_first() else {
        return Some(v.as_float().or_else(|| v.as_integer().map(|i| i as f64)));
    };
    match v {
        Value::InlineTable(t) => number_in_value(t.get(seg)?, rest),
        Value::Array(a) => {
            let i = a
                .iter()
                .position(|e| {
                    e.as_inline_table()
                        .and_then(|t| t.get("name"))
                        .and_then(Value::as_str)
                        == Some(seg)
                })
                .or_else(|| seg.parse::<usize>().ok())?;
            number_in_value(a.get(i)?, rest)
        }
        _ => None,
    }
}

/// Reads a separate sweep spec file: a `[sweep]` table and nothing else,
/// checked as a scenario's `[sweep]` is.
pub fn load_sweep_spec(origin: &str, text: &str) -> Result<SweepSpec, ScenarioError> {
    let doc = ScenarioSource::parse(origin, text)?.file;
    let raw: RawSweepFile = deserialize(origin, &doc, &doc.to_string())?;
    super::validate::check_sweep(origin, &raw.sweep)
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

fn deserialize<T: serde::de::DeserializeOwned>(
    origin: &str,
    doc: &DocumentMut,
    text: &str,
) -> Result<T, ScenarioError> {
    let de = toml::Deserializer::new(text);
    serde_path_to_error::deserialize::<_, T>(de).map_err(|e| {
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
        if let Some((value, allowed)) = unknown_variant(inner.message()) {
            return ScenarioError::Invalid {
                origin: origin.into(),
                key_path: path,
                value: format!("\"{value}\""),
                allowed: format!("allowed: {allowed}"),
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

/// serde's "unknown variant `x`, expected `a` or `b`" (a string choice
/// that is none of the allowed ones) as the value given and the allowed
/// values, quoted: `("x", "\"a\", \"b\"")`.
fn unknown_variant(message: &str) -> Option<(&str, String)> {
    let rest = message.strip_prefix("unknown variant `")?;
    let (value, expected) = rest.rsplit_once("`, expected ")?;
    let allowed: Vec<String> = expected
        .split('`')
        .skip(1)
        .step_by(2)
        .map(|a| format!("\"{a}\""))
        .collect();
    Some((value, allowed.join(", ")))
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
