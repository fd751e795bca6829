//! `--set key.path=value` overrides, applied to the TOML document with
//! `toml_edit` so comments and layout survive.

use toml_edit::{DocumentMut, Item, Value};

use super::ScenarioError;

/// Applies one `key.path=value` override to the document. Arrays of tables
/// are addressed by entry `name` or by index: `trackers.ST1.sun_keepout_deg`.
pub(super) fn apply_override(doc: &mut DocumentMut, spec: &str) -> Result<(), ScenarioError> {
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
                // A noise key set in one sigma form replaces the other form
                // (`--set gyro.arw_deg_per_sqrt_s_1sigma=…` on a file that
                // has `_3sigma`).
                for (a, b) in [("_1sigma", "_3sigma"), ("_3sigma", "_1sigma")] {
                    if let Some(stem) = seg.strip_suffix(a) {
                        table.remove(&format!("{stem}{b}"));
                    }
                }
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
