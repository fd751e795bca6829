//! `[sweep]`: the spec of a trade study. The keys' paths are checked
//! against the scenario where the designs are made (`study::sweep`); here
//! the spec itself: its mode, each key's values or range, the zip lengths
//! and the design count.

use super::Check;
use crate::scenario::raw::RawSweep;
use crate::scenario::resources::MAX_SWEEP_DESIGNS;
use crate::scenario::{format_number, ScenarioError, SweepKey, SweepMode, SweepSpec, SweepValue};

/// The path of a swept key in messages: `sweep.keys."gyro.arw_deg_per_sqrt_s_3sigma"`.
pub fn sweep_key_path(key: &str) -> String {
    format!("sweep.keys.{}", toml_edit::Key::new(key).display_repr())
}

impl Check<'_> {
    /// Checks a `[sweep]` table.
    pub(crate) fn sweep(&self, raw: &RawSweep) -> Result<SweepSpec, ScenarioError> {
        if raw.keys.0.is_empty() {
            return Err(self.invalid(
                "sweep.keys",
                "{}",
                "at least one key is required: a scenario key path as --set takes it, with a list of values, { from, to, count } or { log_from, to, count }",
            ));
        }
        let mut keys = Vec::with_capacity(raw.keys.0.len());
        for (path, value) in &raw.keys.0 {
            let at = sweep_key_path(path);
            let trimmed = path.trim();
            if trimmed.is_empty() || trimmed.split('.').any(|s| s.trim().is_empty()) {
                return Err(self.invalid(
                    &at,
                    format!("{path:?}"),
                    "not a key path: dotted keys as --set takes them, e.g. \"gyro.arw_deg_per_sqrt_s_3sigma\"",
                ));
            }
            if trimmed == "sweep" || trimmed.starts_with("sweep.") {
                return Err(self.invalid(
                    &at,
                    format!("{path:?}"),
                    "a sweep cannot sweep its own keys",
                ));
            }
            keys.push(SweepKey {
                path: trimmed.to_string(),
                values: self.sweep_values(&at, value)?,
            });
        }
        if raw.mode == SweepMode::Zip {
            let n = keys[0].values.len();
            if let Some(k) = keys.iter().find(|k| k.values.len() != n) {
                return Err(self.invalid(
                    sweep_key_path(&k.path),
                    format!("{} values", k.values.len()),
                    format!(
                        "mode = \"zip\" steps the keys together: every key needs as many values as the first, `{}` ({n})",
                        keys[0].path
                    ),
                ));
            }
        }
        let spec = SweepSpec {
            origin: self.origin.to_string(),
            mode: raw.mode,
            keys,
        };
        let n = spec.design_count();
        if n > MAX_SWEEP_DESIGNS {
            let counts: Vec<String> = spec
                .keys
                .iter()
                .map(|k| format!("{} ({})", k.path, k.values.len()))
                .collect();
            return Err(self.invalid(
                "sweep.keys",
                format!("{n} designs"),
                format!(
                    "at most {MAX_SWEEP_DESIGNS} designs in one sweep; the keys give {}",
                    counts.join(" x ")
                ),
            ));
        }
        Ok(spec)
    }

    fn sweep_values(
        &self,
        at: &str,
        value: &toml::Value,
    ) -> Result<Vec<SweepValue>, ScenarioError> {
        match value {
            toml::Value::Array(items) => {
                if items.is_empty() {
                    return Err(self.invalid(at, "[]", "at least one value"));
                }
                if items.len() > MAX_SWEEP_DESIGNS {
                    return Err(self.invalid(
                        at,
                        format!("{} values", items.len()),
                        format!("at most {MAX_SWEEP_DESIGNS} values"),
                    ));
                }
                items
                    .iter()
                    .enumerate()
                    .map(|(i, v)| self.sweep_scalar(&format!("{at}[{i}]"), v))
                    .collect()
            }
            toml::Value::Table(t) => self.sweep_range(at, t),
            other => Err(self.invalid(
                at,
                other.to_string(),
                "a list of values, { from, to, count } (linear) or { log_from, to, count } (logarithmic)",
            )),
        }
    }

    fn sweep_scalar(&self, at: &str, v: &toml::Value) -> Result<SweepValue, ScenarioError> {
        Ok(match v {
            toml::Value::Float(x) => SweepValue::Float(*x),
            toml::Value::Integer(i) => SweepValue::Integer(*i),
            toml::Value::Boolean(b) => SweepValue::Bool(*b),
            toml::Value::String(s) => SweepValue::String(s.clone()),
            other => {
                return Err(self.invalid(
                    at,
                    other.to_string(),
                    "a number, string or boolean (each value is given as one --set)",
                ))
            }
        })
    }

    fn sweep_range(&self, at: &str, t: &toml::Table) -> Result<Vec<SweepValue>, ScenarioError> {
        const ALLOWED: &str =
            "a range is { from, to, count } (linear) or { log_from, to, count } (logarithmic)";
        if let Some(k) = t
            .keys()
            .find(|k| !["from", "log_from", "to", "count"].contains(&k.as_str()))
        {
            return Err(self.invalid(format!("{at}.{k}"), t[k].to_string(), ALLOWED));
        }
        let log = match (t.contains_key("from"), t.contains_key("log_from")) {
            (true, false) => false,
            (false, true) => true,
            (true, true) => {
                return Err(self.invalid(
                    at,
                    "{ from, log_from, ... }",
                    format!("give from or log_from, not both: {ALLOWED}"),
                ))
            }
            (false, false) => return Err(self.missing(format!("{at}.from"), ALLOWED)),
        };
        let from_key = if log { "log_from" } else { "from" };
        let number = |k: &str| -> Result<f64, ScenarioError> {
            match t.get(k) {
                None => Err(self.missing(format!("{at}.{k}"), ALLOWED)),
                Some(toml::Value::Float(x)) => self.finite(&format!("{at}.{k}"), *x),
                Some(toml::Value::Integer(i)) => Ok(*i as f64),
                Some(v) => {
                    Err(self.invalid(format!("{at}.{k}"), v.to_string(), "must be a number"))
                }
            }
        };
        let a = number(from_key)?;
        let b = number("to")?;
        let count = match t.get("count") {
            None => return Err(self.missing(format!("{at}.count"), ALLOWED)),
            Some(toml::Value::Integer(n)) => *n,
            Some(v) => {
                return Err(self.invalid(
                    format!("{at}.count"),
                    v.to_string(),
                    "must be a whole number, at least 1",
                ))
            }
        };
        if count < 1 {
            return Err(self.invalid(format!("{at}.count"), count, "must be at least 1"));
        }
        if count > MAX_SWEEP_DESIGNS as i64 {
            return Err(self.invalid(
                format!("{at}.count"),
                count,
                format!("at most {MAX_SWEEP_DESIGNS} values"),
            ));
        }
        if log {
            for (k, v) in [(from_key, a), ("to", b)] {
                if v <= 0.0 {
                    return Err(self.invalid(
                        format!("{at}.{k}"),
                        format_number(v),
                        "a logarithmic range needs both ends greater than 0",
                    ));
                }
            }
        }
        let n = count as usize;
        Ok(range_values(a, b, n, log)
            .into_iter()
            .map(SweepValue::Float)
            .collect())
    }
}

/// `n` values from `a` to `b`, evenly spaced (or evenly in the logarithm
/// when `log`); both ends exact, the others rounded to 12 significant
/// digits (so that 5 to 40 in four steps gives 10 and 20, not
/// 10.000000000000002). One value is `a`.
pub fn range_values(a: f64, b: f64, n: usize, log: bool) -> Vec<f64> {
    if n == 1 {
        return vec![a];
    }
    let last = (n - 1) as f64;
    (0..n)
        .map(|i| {
            if i == 0 {
                a
            } else if i == n - 1 {
                b
            } else {
                let f = i as f64 / last;
                let v = if log {
                    (a.ln() + (b.ln() - a.ln()) * f).exp()
                } else if (b - a).is_finite() {
                    a + (b - a) * f
                } else {
                    // `b - a` overflows (ends near ±f64::MAX): the same
                    // point as a weighted mean, which cannot.
                    a * (1.0 - f) + b * f
                };
                format!("{v:.11e}").parse().unwrap_or(v)
            }
        })
        .collect()
}
