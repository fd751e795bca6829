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

/// An `adkit.ScenarioError` with the message of `e` and its `key_path`
/// and `value` (None where the error has none).
pub fn scenario_error(py: Python<'_>, e: &adkit::scenario::ScenarioError) -> PyErr {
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
        E::Syntax { .. } => (None, None),
    };
    let err = ScenarioError::new_err(e.to_string());
    let v = err.value(py);
    // Setting attributes on a fresh exception instance cannot fail short of
    // memory exhaustion; the message is what matters then.
    let _ = v.setattr("key_path", key_path);
    let _ = v.setattr("value", value);
    err
}

/// A numerical failure of an analysis.
pub fn analysis_error(e: impl std::fmt::Display) -> PyErr {
    AnalysisError::new_err(e.to_string())
}

/// Bad input that is not a scenario error (a ValueError with the message).
pub fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}
