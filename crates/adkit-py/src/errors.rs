//! The Python exceptions of the package and the mapping of the library's
//! errors onto them.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    adkit,
    ScenarioError,
    PyValueError,
    "A scenario that does not load or validate. The message is the command \
     line's one-line error (file, key path, value, what is allowed); \
     `key_path` and `value` hold the key and the offending value where the \
     error names them, else None."
);

pyo3::create_exception!(
    adkit,
    AnalysisError,
    PyRuntimeError,
    "An analysis that failed numerically (the command line's exit code 1)."
);

/// The most characters of one user string shown in a message.
pub const MAX_SHOWN_CHARS: usize = 200;

/// True for the characters a one-line message must not hold as they are:
/// control characters, the line and paragraph separators and the
/// bidirectional overrides.
fn unprintable(c: char) -> bool {
    c.is_control()
        || matches!(c, '\u{2028}' | '\u{2029}' | '\u{200e}' | '\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
}

/// Appends `c` to `out`, escaped when it is unprintable (`\n`, `\r`,
/// `\t`, else `\u{..}`).
fn push_escaped(out: &mut String, c: char) {
    match c {
        '\n' => out.push_str("\\n"),
        '\r' => out.push_str("\\r"),
        '\t' => out.push_str("\\t"),
        c if unprintable(c) => out.push_str(&format!("\\u{{{:x}}}", c as u32)),
        c => out.push(c),
    }
}

/// A user string (a key path, a value, a channel name, a path) as a
/// one-line message shows it: control characters escaped (`\n`, `\r`,
/// `\t`, `\u{..}`), and cut after [`MAX_SHOWN_CHARS`] characters with
/// `… (N more characters)`.
pub fn clean(s: &str) -> String {
    let mut out = String::new();
    let mut shown = 0usize;
    for (i, c) in s.chars().enumerate() {
        if shown >= MAX_SHOWN_CHARS {
            let more = s.chars().count() - i;
            out.push_str(&format!("… ({more} more characters)"));
            break;
        }
        let before = out.len();
        push_escaped(&mut out, c);
        shown += out[before..].chars().count();
    }
    out
}

/// A message composed by the library that may quote the user strings
/// `user`: each of them that [`clean`] changes is replaced by its cleaned
/// form (also where the message quotes it escaped, as `{:?}` does), then
/// any control character left is escaped. A message without user strings
/// in it comes back as it was.
pub fn clean_message(message: &str, user: &[&str]) -> String {
    let mut user: Vec<&str> = user.iter().copied().filter(|u| !u.is_empty()).collect();
    // Longer first: a `--set` spec before its key and value.
    user.sort_by_key(|u| std::cmp::Reverse(u.len()));
    user.dedup();
    let mut m = message.to_string();
    for u in user {
        let c = clean(u);
        if c != u && m.contains(u) {
            m = m.replace(u, &c);
        }
        // The form `{:?}` gives (serde's `invalid type: string "…"`).
        let d = format!("{u:?}");
        let inner = &d[1..d.len() - 1];
        if inner != u && m.contains(inner) {
            let c = clean(inner);
            if c != inner {
                m = m.replace(inner, &c);
            }
        }
    }
    if m.chars().any(unprintable) {
        let mut out = String::with_capacity(m.len());
        for c in m.chars() {
            push_escaped(&mut out, c);
        }
        m = out;
    }
    m
}

/// An `adkit.ScenarioError` with the message of `e` and its `key_path`
/// and `value` (None where the error has none). `user` are the user
/// strings the message may quote (origin, overrides): shown cleaned
/// ([`clean_message`]); `key_path` and `value` keep them as given.
pub fn scenario_error(py: Python<'_>, e: &adkit::scenario::ScenarioError, user: &[&str]) -> PyErr {
    use adkit::scenario::ScenarioError as E;
    let (key_path, value): (Option<String>, Option<String>) = match e {
        E::UnknownKey { key_path, .. }
        | E::Schema { key_path, .. }
        | E::Missing { key_path, .. } => (Some(key_path.clone()), None),
        E::Invalid {
            key_path, value, ..
        } => (Some(key_path.clone()), Some(value.clone())),
        E::Override { spec, .. } => match spec.split_once('=') {
            Some((k, v)) => (Some(k.trim().to_string()), Some(v.trim().to_string())),
            None => (None, None),
        },
        E::Syntax { .. } | E::Input(_) => (None, None),
    };
    let err = ScenarioError::new_err(clean_message(&e.to_string(), user));
    let v = err.value(py);
    // Setting attributes on a fresh exception instance cannot fail short of
    // memory exhaustion; the message is what matters then.
    let _ = v.setattr("key_path", key_path);
    let _ = v.setattr("value", value);
    err
}

/// A numerical failure of an analysis.
pub fn analysis_error(e: impl std::fmt::Display) -> PyErr {
    AnalysisError::new_err(clean_message(&e.to_string(), &[]))
}

/// Bad input that is not a scenario error (a ValueError with the message).
pub fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(clean_message(&e.to_string(), &[]))
}

/// `clean` for the Python layer's messages (`adkit._adkit._clean`).
#[pyfunction]
pub fn _clean(s: &str) -> String {
    clean(s)
}
