//! `adkit.Scenario`: a loaded, checked scenario, built only through the
//! library's `load_scenario` (the same parsing, `--set` overrides,
//! validation and messages as the command line).

use std::sync::Arc;

use adkit::scenario::{load_scenario, LoadedScenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
use pyo3::exceptions::{PyOSError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::convert::set_value_text;
use crate::errors::{clean, clean_message, scenario_error, ScenarioError};

/// The source of a scenario: its origin (file name in messages), its text
/// and the `--set` overrides applied to it, in order.
struct Source {
    origin: String,
    text: String,
    sets: Vec<String>,
}

/// A checked scenario (immutable). Build one with `Scenario.paper()`,
/// `Scenario.load(path)` or `Scenario.from_toml(text)`; derive variants
/// with `with_(...)`.
#[pyclass(name = "Scenario", module = "adkit", frozen)]
pub struct PyScenario {
    source: Arc<Source>,
    /// The loaded scenario.
    pub loaded: Arc<LoadedScenario>,
}

impl PyScenario {
    fn build(py: Python<'_>, source: Source) -> PyResult<Self> {
        let loaded = load_scenario(&source.origin, &source.text, &source.sets).map_err(|e| {
            // The user strings a message may quote: the origin, and every
            // override with its key and value.
            let mut user = vec![source.origin.as_str()];
            for spec in &source.sets {
                user.push(spec);
                if let Some((k, v)) = spec.split_once('=') {
                    user.extend([k, k.trim(), v, v.trim()]);
                }
            }
            scenario_error(py, &e, &user)
        })?;
        if !loaded.warnings.is_empty() {
            let warnings = py.import("warnings")?;
            let category = py.import("adkit")?.getattr("ScenarioWarning")?;
            for w in &loaded.warnings {
                warnings.call_method1("warn", (w.as_str(), &category, 2))?;
            }
        }
        Ok(Self {
            source: Arc::new(source),
            loaded: Arc::new(loaded),
        })
    }

    /// The checked scenario.
    pub fn scenario(&self) -> &adkit::scenario::Scenario {
        &self.loaded.scenario
    }
}

/// Refuses an override key that can name no scenario key: one holding a
/// control character (a newline would also split the `--set` line).
fn check_key(py: Python<'_>, key: &str) -> PyResult<()> {
    if key.chars().any(char::is_control) {
        let err = ScenarioError::new_err(format!(
            "with_: key \"{}\" holds a control character; a key path is dotted key names, e.g. orbit.altitude_km",
            clean(key)
        ));
        let v = err.value(py);
        let _ = v.setattr("key_path", key);
        let _ = v.setattr("value", py.None());
        return Err(err);
    }
    Ok(())
}

#[pymethods]
impl PyScenario {
    /// The embedded default: the paper's spacecraft (Rhee & Kim), as
    /// `adkit` analyses it with no scenario file.
    #[staticmethod]
    fn paper(py: Python<'_>) -> PyResult<Self> {
        Self::build(
            py,
            Source {
                origin: EMBEDDED_ORIGIN.into(),
                text: DEFAULT_SCENARIO_TOML.into(),
                sets: Vec::new(),
            },
        )
    }

    /// Loads a scenario file (the command line's `--scenario FILE`).
    /// Raises `ScenarioError` when it does not validate and `OSError` when
    /// it cannot be read.
    #[staticmethod]
    fn load(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Self> {
        // A regular file of at most 8 MiB, as the command line reads it (a
        // FIFO or a device is refused, not waited on).
        let text = adkit::io::input::read_text(
            &path,
            adkit::io::input::MAX_SCENARIO_BYTES,
            "scenario file",
        )
        .map_err(|e| PyOSError::new_err(clean_message(&e.to_string(), &[])))?;
        Self::build(
            py,
            Source {
                origin: path.display().to_string(),
                text,
                sets: Vec::new(),
            },
        )
    }

    /// A scenario from TOML text; `origin` names it in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, origin = "<string>"))]
    fn from_toml(py: Python<'_>, text: &str, origin: &str) -> PyResult<Self> {
        Self::build(
            py,
            Source {
                origin: origin.into(),
                text: text.into(),
                sets: Vec::new(),
            },
        )
    }

    /// A new scenario with keys overridden, exactly as the command line's
    /// repeatable `--set key.path=value`: `s.with_(**{"orbit.altitude_km": 700})`
    /// or `s.with_({"trackers.ST1.sun_keepout_deg": 35})`. Values may be
    /// bool, int, float, str, list/tuple or dict (written as TOML). The
    /// overrides apply after this scenario's own, in order; errors raise
    /// `ScenarioError` with the command line's message.
    #[pyo3(signature = (overrides = None, **kwargs))]
    fn with_(
        &self,
        py: Python<'_>,
        overrides: Option<&Bound<'_, PyDict>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let mut sets = self.source.sets.clone();
        for d in [overrides, kwargs].into_iter().flatten() {
            for (k, v) in d.iter() {
                let key: String = k
                    .extract()
                    .map_err(|_| PyTypeError::new_err("override keys must be str key paths"))?;
                check_key(py, &key)?;
                sets.push(format!("{key}={}", set_value_text(&v)?));
            }
        }
        Self::build(
            py,
            Source {
                origin: self.source.origin.clone(),
                text: self.source.text.clone(),
                sets,
            },
        )
    }

    /// The resolved scenario as TOML (what `adkit scenario show` prints):
    /// the file with the overrides applied and every defaulted key added
    /// with its value (marked `# default`). It loads back to the same
    /// scenario.
    fn to_toml(&self) -> String {
        self.loaded.document.clone()
    }

    /// The scenario's title (`name`).
    #[getter]
    fn name(&self) -> String {
        self.scenario().name.clone()
    }

    /// Where the scenario came from: a file name, `<embedded default
    /// scenario>` or the `origin` given to `from_toml`.
    #[getter]
    fn origin(&self) -> String {
        self.source.origin.clone()
    }

    /// The `--set` overrides applied, in order, as the command line would
    /// take them (`key.path=value`).
    #[getter]
    fn overrides<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, &self.source.sets)
    }

    /// Warnings of the loaded scenario (allowed, probably not meant); also
    /// issued as `adkit.ScenarioWarning` when the scenario is built.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.loaded.warnings.clone()
    }

    /// The orbit period, s.
    #[getter]
    fn orbit_period_s(&self) -> f64 {
        self.scenario().orbit.period_s()
    }

    /// Tracker names, in scenario order.
    #[getter]
    fn trackers(&self) -> Vec<String> {
        self.scenario()
            .trackers
            .iter()
            .map(|t| t.name.clone())
            .collect()
    }

    /// Covariance case names, in scenario order.
    #[getter]
    fn covariance_cases(&self) -> Vec<String> {
        self.scenario()
            .covariance
            .cases
            .iter()
            .map(|c| c.name.clone())
            .collect()
    }

    /// True when the scenario sets up the paper's study (orbit, keep-out
    /// scan, cases, trackers and covariance equal the embedded default's).
    fn is_paper_study(&self) -> bool {
        adkit::study::is_paper_study(self.scenario())
    }

    fn __repr__(&self) -> String {
        let mut s = format!(
            "Scenario({:?}, origin={:?}",
            self.scenario().name,
            self.source.origin
        );
        if !self.source.sets.is_empty() {
            s.push_str(&format!(", overrides={:?}", self.source.sets));
        }
        s.push(')');
        s
    }
}
