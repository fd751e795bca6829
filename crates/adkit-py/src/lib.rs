//! `adkit._adkit`: the native module of the `adkit` Python package
//! (python/). It binds the library's study API and `adkit-report`'s JSON
//! builders; the pure-Python layer (python/adkit/__init__.py) wraps the
//! results in objects. Every number comes from the same Rust code as the
//! command line.

mod convert;
mod errors;
mod mekf;
mod run;
mod scenario;
mod studies;

use pyo3::prelude::*;

/// The native part of the adkit package (use `import adkit`).
#[pymodule]
fn _adkit(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ScenarioError", py.get_type::<errors::ScenarioError>())?;
    m.add("AnalysisError", py.get_type::<errors::AnalysisError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<scenario::PyScenario>()?;
    m.add_class::<mekf::PyMekf>()?;
    m.add_class::<mekf::FilterRunRows>()?;
    m.add_class::<studies::LazyArrays>()?;
    m.add_function(wrap_pyfunction!(studies::keepout, m)?)?;
    m.add_function(wrap_pyfunction!(studies::covariance, m)?)?;
    m.add_function(wrap_pyfunction!(studies::montecarlo, m)?)?;
    m.add_function(wrap_pyfunction!(studies::mission, m)?)?;
    m.add_function(wrap_pyfunction!(studies::placement, m)?)?;
    m.add_function(wrap_pyfunction!(studies::report, m)?)?;
    m.add_function(wrap_pyfunction!(studies::_library_seconds, m)?)?;
    m.add_function(wrap_pyfunction!(errors::_clean, m)?)?;
    Ok(())
}
