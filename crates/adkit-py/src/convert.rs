//! Conversions at the Python edge: JSON values to Python objects, Python
//! values to the TOML text of a `--set`, and record columns to NumPy arrays.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use pyo3::IntoPyObjectExt;
use serde_json::Value;

/// A JSON value as Python objects (dict, list, str, int, float, bool,
/// None), number for number: the floats are the f64 values the CLI prints.
pub fn json_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_bound_py_any(py)?,
        Value::Number(n) => {
            if let Some(u) = n.as_u64() {
                u.into_bound_py_any(py)?
            } else if let Some(i) = n.as_i64() {
                i.into_bound_py_any(py)?
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_bound_py_any(py)?
            }
        }
        Value::String(s) => s.into_bound_py_any(py)?,
        Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| json_to_py(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// A 1-D float array (copied once from the Rust vector, no Python objects
/// per element).
pub fn array1<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, v)
}

/// An `n × K` float array from rows of `K` values.
pub fn array2<'py, const K: usize>(
    py: Python<'py>,
    rows: &[[f64; K]],
) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    Array2::from_shape_vec((rows.len(), K), flat)
        .expect("rows of K values")
        .into_pyarray(py)
}

/// An `rows × cols` float array from a row-major vector.
pub fn array2_flat<'py>(
    py: Python<'py>,
    flat: Vec<f64>,
    rows: usize,
    cols: usize,
) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_vec((rows, cols), flat)
        .expect("rows × cols values")
        .into_pyarray(py)
}

/// The value text of a `--set key.path=value` for a Python value: bool,
/// int and float as TOML literals, lists and tuples as TOML arrays, dicts as
/// inline tables. A top-level string goes as the command line would take it
/// when that gives the same string (a bare word such as `per-tracker`, or
/// an epoch); otherwise it is quoted as a TOML string (`"true"`, `"700"`,
/// `" padded "`), so a string always stays a string.
pub fn set_value_text(v: &Bound<'_, PyAny>) -> PyResult<String> {
    if v.is_instance_of::<PyString>() {
        let s: String = v.extract()?;
        let s = s.as_str();
        let bare = s == s.trim()
            && !s.is_empty()
            && !s.contains(['\n', '\r'])
            && matches!(
                s.parse::<toml_edit::Value>(),
                Ok(toml_edit::Value::Datetime(_)) | Err(_)
            );
        return Ok(if bare {
            s.to_string()
        } else {
            toml_string(s).to_string()
        });
    }
    Ok(toml_value(v)?.to_string())
}

/// A string as a TOML value that is written on one line: with control
/// characters, a basic string with escapes (`"a\nb"`), where `toml_edit`
/// would write a multi-line string (so the `--set` text, and the messages
/// that echo it, stay one line).
fn toml_string(s: &str) -> toml_edit::Value {
    if !s.chars().any(char::is_control) {
        return s.into();
    }
    let mut t = String::with_capacity(s.len() + 2);
    t.push('"');
    for c in s.chars() {
        match c {
            '"' => t.push_str("\\\""),
            '\\' => t.push_str("\\\\"),
            '\n' => t.push_str("\\n"),
            '\r' => t.push_str("\\r"),
            '\t' => t.push_str("\\t"),
            // Control characters are all below U+00A0: four hex digits.
            c if c.is_control() => t.push_str(&format!("\\u{:04X}", c as u32)),
            c => t.push(c),
        }
    }
    t.push('"');
    t.parse().unwrap_or_else(|_| s.into())
}

/// A Python value as a TOML value.
fn toml_value(v: &Bound<'_, PyAny>) -> PyResult<toml_edit::Value> {
    if let Ok(b) = v.cast::<PyBool>() {
        return Ok(b.is_true().into());
    }
    if v.is_instance_of::<PyInt>() {
        let i: i64 = v.extract().map_err(|_| {
            PyValueError::new_err(format!("{v}: integer out of TOML's 64-bit range"))
        })?;
        return Ok(i.into());
    }
    if let Ok(f) = v.cast::<PyFloat>() {
        // Python's repr is the shortest round-trip text (`1e+308`, `0.1`,
        // `inf`, `nan`) and is valid TOML: the override then reads, and its
        // error messages echo, the number as a person wrote it, not as 309
        // digits.
        if let Ok(t) = f.repr()?.extract::<String>()?.parse::<toml_edit::Value>() {
            return Ok(t);
        }
        return Ok(f.value().into());
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml_string(&v.extract::<String>()?));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut a = toml_edit::Array::new();
        for x in v.try_iter()? {
            a.push(toml_value(&x?)?);
        }
        return Ok(a.into());
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml_edit::InlineTable::new();
        for (k, x) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| PyTypeError::new_err("table keys must be str"))?;
            t.insert(&k, toml_value(&x)?);
        }
        return Ok(t.into());
    }
    // NumPy scalars and arrays: their Python equivalent.
    if v.hasattr("tolist")? {
        let plain = v.call_method0("tolist")?;
        if !plain.is(v) {
            return toml_value(&plain);
        }
    }
    if let Ok(i) = v.extract::<i64>() {
        return Ok(i.into());
    }
    if let Ok(f) = v.extract::<f64>() {
        return Ok(f.into());
    }
    Err(PyTypeError::new_err(format!(
        "cannot write a {} as a scenario value (use bool, int, float, str, list or dict)",
        crate::errors::clean(&v.get_type().name()?.to_string())
    )))
}
