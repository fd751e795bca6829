//! `adkit.Mekf`: the flight-style MEKF of a scenario, fed sample by sample
//! or replayed over whole arrays (the library's filter replay, as
//! `adkit filter`).

use adkit::filter::{normalise, Filter, FilterError, UpdateReport};
use adkit::io::measurements::{GyroRow, MeasurementError, TrackerRow};
use adkit::study::filter::{EstimateRow, FilterReplay, ReplayError};
use nalgebra::Vector3;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::convert::{array1, array2};
use crate::errors::analysis_error;
use crate::run::detached;
use crate::scenario::PyScenario;

/// Source names given to the library in messages; replaced by
/// `gyro row N` / `tracker row N` in what Python sees.
const GYRO_SOURCE: &str = "\u{1}gyro";
const TRACKER_SOURCE: &str = "\u{1}tracker";

/// A library message with the array sources named as Python sees them:
/// `gyro row 12: ...` (0-based row of the `gyro` argument).
fn rows_named(message: &str) -> String {
    message
        .replace(&format!("{GYRO_SOURCE}:"), "gyro row ")
        .replace(&format!("{TRACKER_SOURCE}:"), "tracker row ")
        .replace(GYRO_SOURCE, "gyro")
        .replace(TRACKER_SOURCE, "tracker")
}

fn replay_error(e: ReplayError) -> PyErr {
    let message = rows_named(&e.to_string());
    if e.is_numerical_failure() {
        analysis_error(message)
    } else {
        PyValueError::new_err(message)
    }
}

fn filter_error(e: FilterError, what: &str) -> PyErr {
    match e {
        FilterError::NotPositiveDefinite { .. } => analysis_error(format!("{what}: {e}")),
        _ => PyValueError::new_err(format!("{what}: {e}")),
    }
}

/// The flight-style multiplicative EKF of a scenario: the filter of
/// `adkit filter` and of the Monte Carlo, configured from the scenario's
/// first covariance case (gyro noise, update interval, window policy,
/// measurement channels and noise, initial attitude σ) with its innovation
/// gate. It initialises from the first tracker sample with a zero bias.
///
/// Feed it sample by sample with `gyro(t, omega)` and `tracker(t, q)`, or
/// replay whole arrays with `run(gyro, tracker)`, which is `adkit filter`.
#[pyclass(name = "Mekf", module = "adkit", subclass)]
pub struct PyMekf {
    replay: FilterReplay,
    filter: Filter,
    max_rate_rad_per_s: f64,
}

/// The estimate after an update as a dict (SI, 1σ).
fn estimate_dict<'py>(
    py: Python<'py>,
    f: &Filter,
    r: &UpdateReport,
    names: &[String],
) -> PyResult<Bound<'py, PyDict>> {
    let (q, b) = (r.attitude_posterior, r.bias_posterior);
    let p = f.covariance();
    let d = PyDict::new(py);
    d.set_item("time_s", r.t_s)?;
    d.set_item("q_eci_from_body", array1(py, vec![q.w, q.i, q.j, q.k]))?;
    d.set_item("bias_rad_per_s", array1(py, vec![b.x, b.y, b.z]))?;
    d.set_item(
        "attitude_sigma_rad",
        array1(py, (0..3).map(|i| p[(i, i)].max(0.0).sqrt()).collect()),
    )?;
    d.set_item(
        "bias_sigma_rad_per_s",
        array1(py, (3..6).map(|i| p[(i, i)].max(0.0).sqrt()).collect()),
    )?;
    let used: Vec<String> = names
        .iter()
        .zip(r.used.iter())
        .filter(|(_, u)| **u)
        .map(|(n, _)| n.clone())
        .collect();
    d.set_item("channels_used", used)?;
    d.set_item("rejected_samples", r.rejected.iter().sum::<u32>())?;
    Ok(d)
}

/// Checks a quaternion as the tracker CSV reader does (finite, unit norm
/// within 1e-3) and normalises it; `at` names it in messages.
fn unit_quaternion(at: &str, q: [f64; 4]) -> PyResult<[f64; 4]> {
    if let Some(i) = q.iter().position(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{at}: {} = {} is not finite",
            ["qw", "qx", "qy", "qz"][i],
            q[i]
        )));
    }
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    if (n - 1.0).abs() > 1e-3 {
        return Err(PyValueError::new_err(format!(
            "{at}: quaternion norm {n:.6} is not 1 (tolerance 1e-3)"
        )));
    }
    Ok(q.map(|x| x / n))
}

/// A 2-D float64 array with `cols` columns, as rows; `name` and `layout`
/// describe it in messages.
fn rows_of(
    name: &str,
    layout: &str,
    a: &PyReadonlyArrayDyn<'_, f64>,
    cols: usize,
) -> PyResult<Vec<Vec<f64>>> {
    let shape = a.shape();
    if shape.len() != 2 || shape[1] != cols {
        return Err(PyValueError::new_err(format!(
            "{name}: expected an N×{cols} array {layout}; got shape {shape:?}"
        )));
    }
    let v = a.as_array();
    Ok(v.outer_iter()
        .map(|r| r.iter().copied().collect())
        .collect())
}

impl PyMekf {
    fn channel_index(&self, channel: Option<&Bound<'_, PyAny>>) -> PyResult<usize> {
        let names = self.replay.channel_names();
        let Some(c) = channel else { return Ok(0) };
        if c.is_none() {
            return Ok(0);
        }
        if c.is_instance_of::<PyString>() {
            let s: String = c.extract()?;
            let s = s.as_str();
            return names.iter().position(|n| n == s).ok_or_else(|| {
                PyValueError::new_err(format!(
                    "channel {s:?} is not a channel of the filter; expected one of {names:?}"
                ))
            });
        }
        let i: usize = c
            .extract()
            .map_err(|_| PyTypeError::new_err("channel: a channel name (str) or index (int)"))?;
        if i >= names.len() {
            return Err(PyValueError::new_err(format!(
                "channel {i}: the filter has {} channel(s) {names:?}",
                names.len()
            )));
        }
        Ok(i)
    }
}

#[pymethods]
impl PyMekf {
    #[new]
    fn new(scenario: &Bound<'_, PyScenario>) -> PyResult<Self> {
        let sc = scenario.get().scenario();
        let replay = FilterReplay::new(sc).map_err(replay_error)?;
        // The sample-by-sample object is the six-state filter: a scenario
        // that carries calibration states is refused here (`_run` too).
        let config = replay.six_state_config().map_err(replay_error)?;
        let filter = Filter::new(config).map_err(|e| filter_error(e, "scenario"))?;
        Ok(Self {
            replay,
            filter,
            max_rate_rad_per_s: sc.covariance.max_rate_rad_per_s,
        })
    }

    /// Feeds one gyro sample: `omega` (rad/s, body axes) is the average
    /// body rate over the gyro period that ends at `t` (s). Returns the
    /// estimate (a dict) when the sample closed an update window, else None.
    fn gyro<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        omega: [f64; 3],
    ) -> PyResult<Option<Bound<'py, PyDict>>> {
        let at = format!("gyro at t = {t}");
        if !t.is_finite() || omega.iter().any(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "{at}: time and rate must be finite"
            )));
        }
        let rate = omega.iter().map(|x| x * x).sum::<f64>().sqrt();
        if rate > self.max_rate_rad_per_s {
            return Err(PyValueError::new_err(format!(
                "{at}: rate magnitude {:.6} deg/s is above filter.max_rate_deg_per_s = {} deg/s; an implausible gyro sample",
                rate.to_degrees(),
                self.max_rate_rad_per_s.to_degrees()
            )));
        }
        let r = self
            .filter
            .feed_gyro(t, &Vector3::from(omega))
            .map_err(|e| filter_error(e, &at))?;
        r.map(|r| estimate_dict(py, &self.filter, &r, self.replay.channel_names()))
            .transpose()
    }

    /// Feeds one tracker sample at `t` (s): `q` = q_eci_from_tracker
    /// `[w, x, y, z]` (for the fused channel the body attitude
    /// q_eci_from_body), unit within 1e-3 (then normalised). `channel` is a
    /// channel name or index (default: the first, `fused` in fused mode).
    /// The first sample initialises the filter. Returns the estimate when
    /// the sample closed an update window, else None.
    #[pyo3(signature = (t, q, channel = None))]
    fn tracker<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        q: [f64; 4],
        channel: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Option<Bound<'py, PyDict>>> {
        let at = format!("tracker at t = {t}");
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!("{at}: time must be finite")));
        }
        let k = self.channel_index(channel)?;
        let [w, x, y, z] = unit_quaternion(&at, q)?;
        let qn = normalise([x, y, z, w].into());
        let r = self
            .filter
            .feed_tracker(t, k, &qn)
            .map_err(|e| filter_error(e, &at))?;
        r.map(|r| estimate_dict(py, &self.filter, &r, self.replay.channel_names()))
            .transpose()
    }

    /// Closes every update window that ends at or before `t` and
    /// extrapolates the attitude to `t` with the last rate. Returns the
    /// last estimate when a window closed.
    fn advance<'py>(&mut self, py: Python<'py>, t: f64) -> PyResult<Option<Bound<'py, PyDict>>> {
        let at = format!("advance to t = {t}");
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!("{at}: time must be finite")));
        }
        let r = self.filter.advance(t).map_err(|e| filter_error(e, &at))?;
        r.map(|r| estimate_dict(py, &self.filter, &r, self.replay.channel_names()))
            .transpose()
    }

    /// The attitude estimate q_eci_from_body `[w, x, y, z]` (Hamilton,
    /// scalar first).
    #[getter]
    fn attitude<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let q = self.filter.attitude();
        array1(py, vec![q.w, q.i, q.j, q.k])
    }

    /// The gyro bias estimate, rad/s (body axes).
    #[getter]
    fn bias<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let b = self.filter.bias();
        array1(py, vec![b.x, b.y, b.z])
    }

    /// The 6×6 error covariance `[δφ (rad), δb (rad/s)]` (after the last
    /// update, or the initial one).
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let p = self.filter.covariance();
        Array2::from_shape_fn((6, 6), |(i, j)| p[(i, j)]).into_pyarray(py)
    }

    /// The filter's time, s.
    #[getter]
    fn time(&self) -> f64 {
        self.filter.time()
    }

    /// True once a tracker sample has initialised the filter.
    #[getter]
    fn initialised(&self) -> bool {
        self.filter.is_initialised()
    }

    /// Tracker samples rejected by the innovation gate so far.
    #[getter]
    fn rejected_samples(&self) -> u64 {
        self.filter.rejected_samples()
    }

    /// The channel names a tracker sample may give, in channel order.
    #[getter]
    fn channels(&self) -> Vec<String> {
        self.replay.channel_names().to_vec()
    }

    /// The filter's update interval, s.
    #[getter]
    fn update_interval_s(&self) -> f64 {
        self.replay.config().update_interval_s
    }

    /// Replays whole arrays with the library's filter replay, exactly as
    /// `adkit filter`; independent of the samples fed one by one.
    #[pyo3(signature = (gyro, tracker, channels = None))]
    fn _run<'py>(
        &self,
        py: Python<'py>,
        gyro: PyReadonlyArrayDyn<'py, f64>,
        tracker: PyReadonlyArrayDyn<'py, f64>,
        channels: Option<Vec<String>>,
    ) -> PyResult<(Bound<'py, PyDict>, FilterRunRows)> {
        let g = rows_of("gyro", "[t, wx, wy, wz]", &gyro, 4)?;
        let t = rows_of("tracker", "[t, qw, qx, qy, qz]", &tracker, 5)?;
        let names = self.replay.channel_names();
        if let Some(c) = &channels {
            if c.len() != t.len() {
                return Err(PyValueError::new_err(format!(
                    "channels: {} names for {} tracker rows",
                    c.len(),
                    t.len()
                )));
            }
        }
        let mut gyro_rows = Vec::with_capacity(g.len());
        let mut prev: Option<f64> = None;
        for (i, r) in g.iter().enumerate() {
            let at = format!("gyro row {i}");
            for (j, col) in ["time_s", "wx_rad_per_s", "wy_rad_per_s", "wz_rad_per_s"]
                .iter()
                .enumerate()
            {
                if !r[j].is_finite() {
                    return Err(PyValueError::new_err(format!(
                        "{at}: {col} = {} is not finite",
                        r[j]
                    )));
                }
            }
            check_increasing(&at, r[0], &mut prev)?;
            let w = [r[1], r[2], r[3]];
            let rate = w.iter().map(|x| x * x).sum::<f64>().sqrt();
            if rate > self.max_rate_rad_per_s {
                let e = MeasurementError::ImplausibleRate {
                    path: GYRO_SOURCE.into(),
                    line: i,
                    rate_rad_per_s: rate,
                    fields: w.map(|x| x.to_string()),
                    max_rad_per_s: self.max_rate_rad_per_s,
                };
                return Err(PyValueError::new_err(rows_named(&e.to_string())));
            }
            gyro_rows.push(GyroRow {
                line: i,
                t_s: r[0],
                omega_body: w,
            });
        }
        let mut tracker_rows = Vec::with_capacity(t.len());
        let mut prev: Option<f64> = None;
        for (i, r) in t.iter().enumerate() {
            let at = format!("tracker row {i}");
            if !r[0].is_finite() {
                return Err(PyValueError::new_err(format!(
                    "{at}: time_s = {} is not finite",
                    r[0]
                )));
            }
            check_increasing(&at, r[0], &mut prev)?;
            let q = unit_quaternion(&at, [r[1], r[2], r[3], r[4]])?;
            let name = match &channels {
                Some(c) => c[i].clone(),
                None => names[0].clone(),
            };
            tracker_rows.push(TrackerRow {
                line: i,
                t_s: r[0],
                tracker: name,
                q,
            });
        }
        let replay = self.replay.clone();
        let run = detached(py, move |_| {
            replay.run(
                gyro_rows.into_iter().map(Ok),
                tracker_rows.into_iter().map(Ok),
                GYRO_SOURCE,
                TRACKER_SOURCE,
            )
        })?
        .map_err(replay_error)?;
        let rows = &run.rows;
        let d = PyDict::new(py);
        d.set_item("time_s", array1(py, rows.iter().map(|r| r.t_s).collect()))?;
        d.set_item(
            "q_eci_from_body",
            array2(
                py,
                &rows.iter().map(|r| r.q_eci_from_body).collect::<Vec<_>>(),
            ),
        )?;
        d.set_item(
            "bias_rad_per_s",
            array2(
                py,
                &rows.iter().map(|r| r.bias_rad_per_s).collect::<Vec<_>>(),
            ),
        )?;
        d.set_item(
            "attitude_sigma_rad",
            array2(
                py,
                &rows
                    .iter()
                    .map(|r| r.attitude_sigma_rad)
                    .collect::<Vec<_>>(),
            ),
        )?;
        d.set_item(
            "bias_sigma_rad_per_s",
            array2(
                py,
                &rows
                    .iter()
                    .map(|r| r.bias_sigma_rad_per_s)
                    .collect::<Vec<_>>(),
            ),
        )?;
        d.set_item(
            "rejected_samples",
            PyArray1::from_vec(
                py,
                rows.iter()
                    .map(|r| r.rejected_samples)
                    .collect::<Vec<u32>>(),
            ),
        )?;
        d.set_item(
            "channels_used",
            rows.iter()
                .map(|r| r.channels_used.join("+"))
                .collect::<Vec<_>>(),
        )?;
        d.set_item("rejected_total", run.rejected.total)?;
        d.set_item("rejected_first_rows", run.rejected.first_lines.clone())?;
        d.set_item("ignored_early", run.ignored_early)?;
        Ok((
            d,
            FilterRunRows {
                rows: run.rows,
                rejected: run.rejected,
            },
        ))
    }

    fn __repr__(&self) -> String {
        format!(
            "Mekf(channels={:?}, initialised={}, time={})",
            self.replay.channel_names(),
            self.filter.is_initialised(),
            self.filter.time()
        )
    }
}

fn check_increasing(at: &str, t: f64, prev: &mut Option<f64>) -> PyResult<()> {
    if let Some(p) = *prev {
        if t <= p {
            return Err(PyValueError::new_err(format!(
                "{at}: time_s = {} is not after the previous row ({}); timestamps must increase",
                adkit::scenario::format_number(t),
                adkit::scenario::format_number(p)
            )));
        }
    }
    *prev = Some(t);
    Ok(())
}

/// The estimate rows of a replay, kept to write them as `adkit filter`
/// writes them.
#[pyclass(name = "_FilterRunRows", module = "adkit", frozen)]
pub struct FilterRunRows {
    rows: Vec<EstimateRow>,
    rejected: adkit::study::filter::Rejected,
}

#[pymethods]
impl FilterRunRows {
    /// `estimate.csv` as `adkit filter` writes it.
    fn estimate_csv(&self) -> String {
        // PyMekf refuses carried states: no carried columns.
        adkit_report::filter::estimate_csv(&self.rows, &[])
    }

    /// The one-line summary `adkit filter --out` prints.
    fn summary(&self) -> String {
        rows_named(&adkit_report::filter::estimate_summary(
            &self.rows,
            &self.rejected,
            &[],
        ))
    }
}
