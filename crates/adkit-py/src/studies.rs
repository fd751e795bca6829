//! The studies: each runs the library's study on the scenario (GIL
//! released, Ctrl-C noticed), builds the JSON value the command line prints
//! with `adkit-report`, and returns it as Python objects together with the
//! time series as NumPy arrays built from the records.

use std::path::PathBuf;
use std::sync::Arc;

use adkit::covariance::{CovarianceResult, EpochVariances, StateVariance};
use adkit::scenario::LoadedScenario;
use adkit::study;
use adkit::units::{rad_per_s_to_deg_per_hr, rad_to_arcsec, rad_to_deg};
use adkit_report::montecarlo::{
    consistency_warning, montecarlo_json, montecarlo_outputs, McInputs,
};
use numpy::PyArray1;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{array1, array2, array2_flat, json_to_py};
use crate::errors::{analysis_error, clean, clean_message, value_error};
use crate::run::{detached, Cancel};
use crate::scenario::PyScenario;

/// What a study returns to the Python layer: the command line's JSON as
/// Python objects, and the arrays.
type Out<'py> = (Bound<'py, PyAny>, Bound<'py, PyDict>);

fn loaded(s: &Bound<'_, PyScenario>) -> Arc<LoadedScenario> {
    s.get().loaded.clone()
}

/// 3σ attitude (arcsec) and drift (deg/h) per axis from a variance, as the
/// CSV files write them.
fn att_drift(v: &StateVariance) -> ([f64; 3], [f64; 3]) {
    (
        std::array::from_fn(|i| rad_to_arcsec(3.0 * v[i].max(0.0).sqrt())),
        std::array::from_fn(|i| rad_per_s_to_deg_per_hr(3.0 * v[i + 3].max(0.0).sqrt())),
    )
}

/// The time series of a covariance run: time, whether the epoch updated,
/// and the 3σ per axis of the true error and the filter's, before and after
/// each update.
fn covariance_series<'py>(py: Python<'py>, r: &CovarianceResult) -> PyResult<Bound<'py, PyDict>> {
    let e = &r.epochs;
    let d = PyDict::new(py);
    d.set_item("time_s", array1(py, e.iter().map(|x| x.t_s).collect()))?;
    d.set_item(
        "updated",
        PyArray1::from_vec(py, e.iter().map(|x| x.updated).collect::<Vec<bool>>()),
    )?;
    let picks = EpochVariances::SETS;
    for (label, pick) in picks {
        let (att, drift): (Vec<[f64; 3]>, Vec<[f64; 3]>) =
            e.iter().map(|x| att_drift(&pick(x))).unzip();
        d.set_item(format!("{label}_attitude_3sigma_arcsec"), array2(py, &att))?;
        d.set_item(
            format!("{label}_drift_3sigma_deg_per_hr"),
            array2(py, &drift),
        )?;
    }
    Ok(d)
}

/// Arrays built when first asked for (the Python layer caches them), so a
/// study whose arrays are large next to its run time (the keep-out scan)
/// costs nothing for them unless they are used.
#[pyclass(name = "_LazyArrays", module = "adkit", frozen)]
pub struct LazyArrays {
    build: Box<BuildArrays>,
}

/// What builds a study's arrays.
type BuildArrays = dyn Fn(Python<'_>) -> PyResult<Py<PyDict>> + Send + Sync;

#[pymethods]
impl LazyArrays {
    /// The arrays (built anew at each call).
    fn build(&self, py: Python<'_>) -> PyResult<Py<PyDict>> {
        (self.build)(py)
    }
}

/// The keep-out arrays: times, latitudes, and per case (rows in JSON
/// order) the sampled angles and margins, deg.
fn keepout_arrays<'py>(
    py: Python<'py>,
    sc: &adkit::scenario::Scenario,
    st: &adkit::keepout::KeepoutStudy,
) -> PyResult<Bound<'py, PyDict>> {
    let n = st.times_s.len();
    let c = st.cases.len();
    let arrays = PyDict::new(py);
    arrays.set_item("time_s", array1(py, st.times_s.clone()))?;
    arrays.set_item(
        "latitude_deg",
        array1(
            py,
            st.times_s
                .iter()
                .map(|&t| rad_to_deg(sc.orbit.latitude_rad(t)))
                .collect(),
        ),
    )?;
    let mut sun = Vec::with_capacity(c * n);
    let mut limb = Vec::with_capacity(c * n);
    let mut moon = Vec::with_capacity(c * n);
    let mut sun_margin = Vec::with_capacity(c * n);
    let mut limb_margin = Vec::with_capacity(c * n);
    for k in &st.cases {
        sun.extend(k.sun_rad.iter().map(|a| rad_to_deg(*a)));
        sun_margin.extend(k.sun_rad.iter().map(|a| rad_to_deg(a - k.keepouts.sun_rad)));
        limb.extend(k.earth_limb_rad.iter().map(|a| rad_to_deg(*a)));
        limb_margin.extend(
            k.earth_limb_rad
                .iter()
                .map(|a| rad_to_deg(a - k.keepouts.earth_limb_rad)),
        );
        if k.moon_rad.len() == n {
            moon.extend(k.moon_rad.iter().map(|a| rad_to_deg(*a)));
        } else {
            moon.extend(std::iter::repeat_n(f64::NAN, n));
        }
    }
    for (name, v) in [
        ("sun_angle_deg", sun),
        ("sun_margin_deg", sun_margin),
        ("earth_limb_angle_deg", limb),
        ("earth_limb_margin_deg", limb_margin),
        ("moon_angle_deg", moon),
    ] {
        if v.len() != c * n {
            return Err(analysis_error(format!(
                "keep-out case series of unequal length ({name})"
            )));
        }
        arrays.set_item(name, array2_flat(py, v, c, n))?;
    }
    Ok(arrays)
}

/// `adkit keepout --json` and the sampled angles (built on first use).
#[pyfunction]
pub fn keepout<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyScenario>,
) -> PyResult<(Bound<'py, PyAny>, LazyArrays)> {
    let l = loaded(scenario);
    let l2 = l.clone();
    let (st, json) = detached(py, move |_| {
        let sc = &l2.scenario;
        let st = study::keepout::analyse(sc);
        let json = adkit_report::keepout::keepout_json(sc, &st);
        (st, json)
    })?;
    let st = Arc::new(st);
    let lazy = LazyArrays {
        build: Box::new(move |py| keepout_arrays(py, &l.scenario, &st).map(Bound::unbind)),
    };
    Ok((json_to_py(py, &json)?, lazy))
}

/// `adkit covariance --json` and every case's time series (the last
/// `covariance.series_orbits` orbits, as the command's CSV).
#[pyfunction]
pub fn covariance<'py>(py: Python<'py>, scenario: &Bound<'py, PyScenario>) -> PyResult<Out<'py>> {
    let l = loaded(scenario);
    let (cases, json) = detached(py, move |_| {
        let sc = &l.scenario;
        study::covariance::analyse_series(sc).map(|cases| {
            let json = adkit_report::covariance::covariance_json(sc, &cases);
            (cases, json)
        })
    })?
    .map_err(analysis_error)?;
    let arrays = PyDict::new(py);
    for c in &cases {
        arrays.set_item(&c.name, covariance_series(py, &c.result)?)?;
    }
    Ok((json_to_py(py, &json)?, arrays))
}

/// A rayon pool of `threads` threads, or none for the global pool.
fn pool(threads: Option<usize>) -> PyResult<Option<rayon::ThreadPool>> {
    match threads {
        None => Ok(None),
        Some(0) => Err(PyValueError::new_err("threads=0: must be at least 1")),
        Some(n) if n > 4096 => Err(PyValueError::new_err(format!("threads={n}: at most 4096"))),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .thread_name(|i| format!("adkit-mc-{i}"))
            .build()
            .map(Some)
            .map_err(|e| analysis_error(format!("cannot start {n} threads: {e}"))),
    }
}

/// Runs `f` in `pool`, or on the global pool.
fn in_pool<T: Send>(pool: &Option<rayon::ThreadPool>, f: impl FnOnce() -> T + Send) -> T {
    match pool {
        Some(p) => p.install(f),
        None => f(),
    }
}

/// A complete Monte Carlo: statistics and outcome.
fn run_montecarlo(
    sc: &adkit::scenario::Scenario,
    runs: u64,
    seed: u64,
    cancel: &Cancel,
) -> Result<
    (
        adkit::montecarlo::stats::MonteCarloStats,
        study::montecarlo::Outcome,
    ),
    String,
> {
    let tick = |_done: usize| cancel.check();
    let stats =
        study::montecarlo::run(sc, runs, seed, (0, 1), Some(&tick)).map_err(|e| e.to_string())?;
    let outcome = study::montecarlo::outcome(sc, &stats).map_err(|e| e.to_string())?;
    Ok((stats, outcome))
}

/// `adkit montecarlo --json [--runs N] [--seed S]`, its per-epoch
/// statistics and prediction, and the first runs' error histories.
#[pyfunction]
#[pyo3(signature = (scenario, runs = None, seed = None, threads = None))]
pub fn montecarlo<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyScenario>,
    runs: Option<u64>,
    seed: Option<u64>,
    threads: Option<usize>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>, Vec<String>)> {
    let l = loaded(scenario);
    let sc = &l.scenario;
    let runs = runs.unwrap_or(u64::from(sc.montecarlo.runs));
    study::montecarlo::check_runs(runs).map_err(|e| value_error(format!("runs={runs}: {e}")))?;
    let seed = seed.unwrap_or(sc.montecarlo.seed);
    let pool = pool(threads)?;
    let l2 = l.clone();
    let (stats, outcome) = detached(py, move |cancel| {
        in_pool(&pool, || run_montecarlo(&l2.scenario, runs, seed, &cancel))
    })?
    .map_err(analysis_error)?;
    let m = McInputs::from_outcome(&outcome, &stats);
    let json = montecarlo_json(&m);
    let warnings: Vec<String> = consistency_warning(&outcome.consistency)
        .into_iter()
        .collect();

    let e = &outcome.summary.epochs;
    let arrays = PyDict::new(py);
    arrays.set_item("time_s", array1(py, e.iter().map(|x| x.t_s).collect()))?;
    arrays.set_item(
        "runs",
        PyArray1::from_vec(py, e.iter().map(|x| x.count).collect::<Vec<u64>>()),
    )?;
    let att = |v: &[f64; 6]| [0, 1, 2].map(|i| rad_to_arcsec(v[i]));
    let drift = |v: &[f64; 6]| [3, 4, 5].map(|i| rad_per_s_to_deg_per_hr(v[i]));
    for (name, rows) in [
        (
            "mean_attitude_arcsec",
            e.iter().map(|x| att(&x.mean)).collect::<Vec<_>>(),
        ),
        (
            "sample_attitude_3sigma_arcsec",
            e.iter().map(|x| att(&x.sigma3)).collect(),
        ),
        (
            "prior_mean_attitude_arcsec",
            e.iter().map(|x| att(&x.prior_mean)).collect(),
        ),
        (
            "prior_sample_attitude_3sigma_arcsec",
            e.iter().map(|x| att(&x.prior_sigma3)).collect(),
        ),
        (
            "mean_drift_deg_per_hr",
            e.iter().map(|x| drift(&x.mean)).collect(),
        ),
        (
            "sample_drift_3sigma_deg_per_hr",
            e.iter().map(|x| drift(&x.sigma3)).collect(),
        ),
        (
            "prior_mean_drift_deg_per_hr",
            e.iter().map(|x| drift(&x.prior_mean)).collect(),
        ),
        (
            "prior_sample_drift_3sigma_deg_per_hr",
            e.iter().map(|x| drift(&x.prior_sigma3)).collect(),
        ),
    ] {
        arrays.set_item(name, array2(py, &rows))?;
    }
    arrays.set_item("nees_mean", array1(py, e.iter().map(|x| x.nees).collect()))?;
    arrays.set_item(
        "nees_prior_mean",
        array1(py, e.iter().map(|x| x.nees_prior).collect()),
    )?;
    arrays.set_item(
        "nees_lower_99",
        array1(py, e.iter().map(|x| x.nees_bounds.lower).collect()),
    )?;
    arrays.set_item(
        "nees_upper_99",
        array1(py, e.iter().map(|x| x.nees_bounds.upper).collect()),
    )?;
    // The covariance prediction of the same setup, at its own epochs.
    let pred = covariance_series(py, &outcome.predicted)?;
    arrays.set_item("predicted", &pred)?;
    // Convenience: the prediction's a-posteriori true 3σ beside the samples
    // (the columns of the command line's montecarlo CSV).
    arrays.set_item(
        "predicted_attitude_3sigma_arcsec",
        pred.get_item("true_post_attitude_3sigma_arcsec")?,
    )?;
    arrays.set_item(
        "predicted_drift_3sigma_deg_per_hr",
        pred.get_item("true_post_drift_3sigma_deg_per_hr")?,
    )?;
    let samples = PyList::empty(py);
    for (run, (t, errs)) in outcome.samples.iter().enumerate() {
        let d = PyDict::new(py);
        d.set_item("run", run)?;
        d.set_item("time_s", array1(py, t.clone()))?;
        d.set_item(
            "attitude_error_arcsec",
            array2(py, &errs.iter().map(att).collect::<Vec<_>>()),
        )?;
        d.set_item(
            "drift_error_deg_per_hr",
            array2(py, &errs.iter().map(drift).collect::<Vec<_>>()),
        )?;
        samples.append(d)?;
    }
    arrays.set_item("samples", samples)?;
    Ok((json_to_py(py, &json)?, arrays, warnings))
}

/// `adkit mission --json` and the covariance through the worst real outage.
#[pyfunction]
pub fn mission<'py>(py: Python<'py>, scenario: &Bound<'py, PyScenario>) -> PyResult<Out<'py>> {
    let l = loaded(scenario);
    if l.scenario.mission.is_none() {
        return Err(value_error(adkit::mission::MissionError::NoMission));
    }
    let (st, json) = detached(py, move |_| {
        let sc = &l.scenario;
        let st = study::mission::analyse(sc).map_err(|e| e.to_string())?;
        // As `adkit mission`: only the scenario's assumed outage case is run.
        let assumed = study::covariance::assumed_outage_case(sc)
            .map(|i| study::covariance::analyse_case(sc, i))
            .transpose()
            .map_err(|e| e.to_string())?;
        let json = adkit_report::mission::mission_json(sc, &st, assumed.as_ref());
        Ok::<_, String>((st, json))
    })?
    .map_err(analysis_error)?;
    let arrays = PyDict::new(py);
    arrays.set_item(
        "real_outages",
        covariance_series(py, &st.covariance_real.result)?,
    )?;
    Ok((json_to_py(py, &json)?, arrays))
}

/// `adkit placement --json --grid-deg D --top N`.
#[pyfunction]
#[pyo3(signature = (scenario, grid_deg = 10.0, top = 5))]
pub fn placement<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyScenario>,
    grid_deg: f64,
    top: usize,
) -> PyResult<Out<'py>> {
    if !(0.5..=90.0).contains(&grid_deg) {
        return Err(value_error(format!(
            "grid_deg={}: allowed 0.5 to 90 deg",
            adkit::scenario::format_number(grid_deg)
        )));
    }
    if top == 0 {
        return Err(value_error("top=0: must be at least 1"));
    }
    let l = loaded(scenario);
    let (best, json) = detached(py, move |_| {
        let best = study::placement::search(&l.scenario, grid_deg, top);
        let json = adkit_report::keepout::placement_json(&best);
        (best, json)
    })?;
    let arrays = PyDict::new(py);
    let b: Vec<[f64; 3]> = best
        .iter()
        .map(|c| [c.boresight_body.x, c.boresight_body.y, c.boresight_body.z])
        .collect();
    arrays.set_item("boresight_body", array2(py, &b))?;
    for (name, v) in [
        (
            "azimuth_deg",
            best.iter()
                .map(|c| rad_to_deg(c.azimuth_rad))
                .collect::<Vec<_>>(),
        ),
        (
            "elevation_deg",
            best.iter().map(|c| rad_to_deg(c.elevation_rad)).collect(),
        ),
        (
            "worst_sun_margin_deg",
            best.iter()
                .map(|c| rad_to_deg(c.worst_sun_margin_rad))
                .collect(),
        ),
        (
            "worst_limb_margin_deg",
            best.iter()
                .map(|c| rad_to_deg(c.worst_limb_margin_rad))
                .collect(),
        ),
    ] {
        arrays.set_item(name, array1(py, v))?;
    }
    Ok((json_to_py(py, &json)?, arrays))
}

/// `adkit report --out DIR [--force] [--runs N]`: the whole study written
/// as the report folder. Returns `results.json` as Python objects, the
/// file names written and the warnings.
#[pyfunction]
#[pyo3(signature = (scenario, out_dir, force = false, runs = None))]
pub fn report(
    py: Python<'_>,
    scenario: &Bound<'_, PyScenario>,
    out_dir: PathBuf,
    force: bool,
    runs: Option<u64>,
) -> PyResult<(String, Vec<String>, Vec<String>)> {
    let l = loaded(scenario);
    let runs = runs.unwrap_or(u64::from(l.scenario.montecarlo.runs));
    if runs != 0 && study::montecarlo::check_runs(runs).is_err() {
        return Err(value_error(format!(
            "runs={runs}: 0 (no Monte Carlo) or {} to {} runs",
            study::montecarlo::MIN_RUNS,
            adkit::montecarlo::stats::MAX_RUNS
        )));
    }
    // The folder as messages quote it: cleaned (control characters, length).
    let shown = out_dir.display().to_string();
    let os_error =
        |e: adkit_outdir::OutDirError| PyOSError::new_err(clean_message(&e.0, &[&shown]));
    // Before any work, as the command line does.
    adkit_outdir::check_out_dir(&out_dir, force).map_err(os_error)?;
    let (files, warnings) =
        detached(py, move |cancel| report_files(&l, runs, &cancel))?.map_err(analysis_error)?;
    // Written here, after the worker returned: a cancelled report writes nothing.
    let dir = out_dir.clone();
    let files = py
        .detach(move || adkit_outdir::write_out_dir(&dir, &files, force).map(|()| files))
        .map_err(os_error)?;
    // Parsed by Python's json module (exact floats), as a reader of the
    // file would.
    let results = files
        .iter()
        .find(|f| f.name == "results.json")
        .map(|f| String::from_utf8_lossy(&f.bytes).into_owned())
        .ok_or_else(|| analysis_error("the report has no results.json"))?;
    let names = files.iter().map(|f| f.name.clone()).collect();
    Ok((results, names, warnings))
}

/// The report's files, built as `adkit report` builds them.
fn report_files(
    l: &LoadedScenario,
    runs: u64,
    cancel: &Cancel,
) -> Result<(Vec<adkit_report::OutputFile>, Vec<String>), String> {
    let sc = &l.scenario;
    let keepout = study::keepout::analyse(sc);
    let covariance = study::covariance::analyse(sc).map_err(|e| e.to_string())?;
    let montecarlo = if runs == 0 {
        None
    } else {
        let (stats, outcome) = run_montecarlo(sc, runs, sc.montecarlo.seed, cancel)?;
        let m = McInputs::from_outcome(&outcome, &stats);
        let (_, _, _, section) =
            montecarlo_outputs(&m, &adkit_report::orbit_line(sc)).map_err(|e| e.to_string())?;
        Some((section, outcome.consistency))
    };
    let mission = match sc.mission {
        Some(_) => Some(study::mission::analyse(sc).map_err(|e| e.to_string())?),
        None => None,
    };
    // The sweep's designs are made from the resolved document (the file
    // with its overrides and defaults), which loads to the same scenario.
    let sweep = match &sc.sweep {
        Some(spec) => {
            let source = adkit::scenario::ScenarioSource::parse("<scenario>", &l.document)
                .map_err(|e| e.to_string())?;
            Some(study::sweep::run(&source, &[], spec, &|| {}).map_err(|e| e.to_string())?)
        }
        None => None,
    };
    let consistency = match &montecarlo {
        Some((_, v)) => Some(*v),
        None => study::montecarlo::expected_consistency(sc),
    };
    let warnings: Vec<String> = consistency
        .as_ref()
        .and_then(consistency_warning)
        .into_iter()
        .collect();
    let placement = study::placement::report_placement(sc);
    let baseline = study::baseline::compare(sc, &covariance).map_err(|e| e.to_string())?;
    let inputs = adkit_report::report::ReportInputs {
        sc,
        document: &l.document,
        keepout: &keepout,
        covariance: &covariance,
        placement: Some(&placement),
        montecarlo: montecarlo.as_ref().map(|m| &m.0),
        mission: mission.as_ref().map(|st| {
            (
                st,
                study::covariance::assumed_outage_case(sc).map(|i| &covariance[i]),
            )
        }),
        sweep: sweep.as_ref(),
        baseline: baseline.as_ref(),
    };
    let files = adkit_report::report::report_files(&inputs).map_err(|e| e.to_string())?;
    Ok((files, warnings))
}

/// Times the library alone (study plus its JSON value, no Python objects)
/// `repeats` times, for `python/bench.py`: seconds per call.
#[pyfunction]
#[pyo3(signature = (study_name, scenario, repeats = 5))]
pub fn _library_seconds(
    py: Python<'_>,
    study_name: &str,
    scenario: &Bound<'_, PyScenario>,
    repeats: usize,
) -> PyResult<Vec<f64>> {
    let l = loaded(scenario);
    let name = study_name.to_string();
    if !["keepout", "covariance"].contains(&name.as_str()) {
        return Err(value_error(format!(
            "{}: expected keepout or covariance",
            clean(&name)
        )));
    }
    py.detach(move || {
        let sc = &l.scenario;
        let mut out = Vec::with_capacity(repeats);
        for _ in 0..repeats {
            let t0 = std::time::Instant::now();
            let json = if name == "keepout" {
                let st = study::keepout::analyse(sc);
                adkit_report::keepout::keepout_json(sc, &st)
            } else {
                let cases = study::covariance::analyse_series(sc).map_err(analysis_error)?;
                adkit_report::covariance::covariance_json(sc, &cases)
            };
            std::hint::black_box(json);
            out.push(t0.elapsed().as_secs_f64());
        }
        Ok(out)
    })
}
