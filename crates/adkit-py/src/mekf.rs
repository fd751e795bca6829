//! `adkit.Mekf`: the flight-style MEKF of a scenario, fed sample by sample
//! or replayed over whole arrays (the library's filter replay, as
//! `adkit filter`).

use adkit::filter::{
    normalise, Estimator, FilterError, Mekf, UpdateReport, BASE_STATE_NAMES, CARRIED_STATES,
};
use adkit::io::measurements::{GyroRow, MeasurementError, TrackerRow};
use adkit::scenario::format_number;
use adkit::study::filter::{EstimateRow, FilterReplay, ReplayError};
use nalgebra::{Vector2, Vector3};
use numpy::ndarray::{Array2, ArrayView2, Ix2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyMemoryError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyList, PyString};

use crate::convert::{array1, array2};
use crate::errors::{analysis_error, clean, clean_message};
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

/// The most update windows one `gyro`, `tracker` or `advance` call may
/// close (`Mekf.MAX_WINDOWS_PER_CALL`; about 0.05 s of work): a time far
/// past the open window is refused instead of ground through window by
/// window with the GIL held.
const MAX_WINDOWS_PER_CALL: u64 = 100_000;

/// How far apart two gyro samples may be, in gyro periods: the replay's
/// rule (`adkit filter` refuses a larger gap as [`ReplayError::GyroGap`]).
const GYRO_GAP_PERIODS: f64 = 2.5;

/// A time (or a count) in a message: as Rust writes it below 1e9 (so
/// 2000000.5 reads so), else as `format_number` (1e15, not 16 digits).
fn time_text(t: f64) -> String {
    if t.abs() < 1e9 {
        t.to_string()
    } else {
        format_number(t)
    }
}

/// A whole count in a message: all its digits below 1e15, else as
/// `format_number`.
fn count_text(n: f64) -> String {
    if n < 1e15 {
        format!("{n:.0}")
    } else {
        format_number(n)
    }
}

/// A replay error as Python sees it; `user` are the user strings it may
/// quote (a channel name), shown cleaned.
fn replay_error(e: ReplayError, user: &[&str]) -> PyErr {
    let message = clean_message(&rows_named(&e.to_string()), user);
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
    /// `Mekf<6>`, or `Mekf<CARRIED_STATES>` when the scenario carries
    /// calibration states, through the library's `Estimator` trait.
    filter: Box<dyn Estimator + Send + Sync>,
    max_rate_rad_per_s: f64,
    /// `gyro.sample_period_s`, s.
    gyro_period_s: f64,
    /// Time of the last gyro sample taken, s.
    last_gyro_s: Option<f64>,
}

/// The estimate after an update as a dict (SI, 1σ).
fn estimate_dict<'py>(
    py: Python<'py>,
    f: &dyn Estimator,
    r: &UpdateReport,
    replay: &FilterReplay,
) -> PyResult<Bound<'py, PyDict>> {
    let names = replay.channel_names();
    let (q, b) = (r.attitude_posterior, r.bias_posterior);
    let p = |i: usize, j: usize| f.covariance_entry(i, j);
    let d = PyDict::new(py);
    d.set_item("time_s", r.t_s)?;
    d.set_item("q_eci_from_body", array1(py, vec![q.w, q.i, q.j, q.k]))?;
    d.set_item("bias_rad_per_s", array1(py, vec![b.x, b.y, b.z]))?;
    d.set_item(
        "attitude_sigma_rad",
        array1(py, (0..3).map(|i| p(i, i).max(0.0).sqrt()).collect()),
    )?;
    d.set_item(
        "bias_sigma_rad_per_s",
        array1(py, (3..6).map(|i| p(i, i).max(0.0).sqrt()).collect()),
    )?;
    let used: Vec<String> = names
        .iter()
        .zip(r.used.iter())
        .filter(|(_, u)| **u)
        .map(|(n, _)| n.clone())
        .collect();
    d.set_item("channels_used", used)?;
    d.set_item("rejected_samples", r.rejected.iter().sum::<u32>())?;
    // Each carried calibration state: (estimate, 1σ), SI.
    let carried = PyDict::new(py);
    for s in replay.carried_states() {
        if let Some(i) = f.state_index(&s.name) {
            carried.set_item(&s.name, (f.state(i), p(i, i).max(0.0).sqrt()))?;
        }
    }
    d.set_item("carried", carried)?;
    Ok(d)
}

/// Checks a quaternion as the tracker CSV reader does (finite, unit norm
/// within 1e-3) and normalises it; `at` names it in messages (made only
/// for one).
fn unit_quaternion(at: &dyn Fn() -> String, q: [f64; 4]) -> PyResult<[f64; 4]> {
    if let Some(i) = q.iter().position(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{}: {} = {} is not finite",
            at(),
            ["qw", "qx", "qy", "qz"][i],
            q[i]
        )));
    }
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    if (n - 1.0).abs() > 1e-3 {
        return Err(PyValueError::new_err(format!(
            "{}: quaternion norm {n:.6} is not 1 (tolerance 1e-3)",
            at()
        )));
    }
    Ok(q.map(|x| x / n))
}

/// A 2-D float64 array with `cols` columns, checked and viewed (not
/// copied); `name` and `layout` describe it in messages, `needs` says
/// what an empty array lacks.
fn table_of<'a>(
    name: &str,
    layout: &str,
    a: &'a PyReadonlyArrayDyn<'_, f64>,
    cols: usize,
    needs: &str,
) -> PyResult<ArrayView2<'a, f64>> {
    let shape = a.shape();
    if a.len() == 0 && (shape == [0] || (shape.len() == 2 && shape[1] == cols)) {
        // As `adkit filter` refuses a file with a header and no rows.
        return Err(PyValueError::new_err(format!(
            "{name}: no samples (the array is empty); {needs}"
        )));
    }
    if shape.len() != 2 || shape[1] != cols {
        return Err(PyValueError::new_err(format!(
            "{name}: expected an N×{cols} array {layout}; got shape {shape:?}"
        )));
    }
    a.as_array()
        .into_dimensionality::<Ix2>()
        .map_err(|e| PyValueError::new_err(format!("{name}: {e}")))
}

/// An empty vector with room for exactly `n` values, or `MemoryError`
/// (never an abort) when that much memory cannot be had.
fn buffer<T>(name: &str, n: usize, rows: usize) -> PyResult<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| {
        PyMemoryError::new_err(format!(
            "{name}: cannot allocate {:.1} MB to copy the array's {rows} rows for the replay",
            (n as f64) * (std::mem::size_of::<T>() as f64) / 1e6
        ))
    })?;
    Ok(v)
}

/// `rows × cols`, or `MemoryError` when it does not fit in memory's range.
fn values(name: &str, rows: usize, cols: usize) -> PyResult<usize> {
    rows.checked_mul(cols)
        .ok_or_else(|| PyMemoryError::new_err(format!("{name}: {rows} rows are too many")))
}

/// The channel of every tracker row of a replay, as an index into
/// `table`: the filter's channels, then the first name given that is none
/// of them (the replay refuses it at its row, with the library's message).
struct RowChannels {
    table: Vec<String>,
    /// One index per tracker row; none: every row on the first channel.
    index: Option<Vec<u8>>,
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
                    "channel \"{}\" is not a channel of the filter; expected one of {names:?}",
                    clean(s)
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

    /// The index among the direction channels of `channel` (a name, an
    /// index, or None: the first).
    fn direction_index(&self, channel: Option<&Bound<'_, PyAny>>) -> PyResult<usize> {
        let names = self.replay.direction_names();
        if names.is_empty() {
            return Err(PyValueError::new_err(
                "direction: the scenario has no Earth horizon or sun sensor",
            ));
        }
        let Some(c) = channel.filter(|c| !c.is_none()) else {
            return Ok(0);
        };
        if c.is_instance_of::<PyString>() {
            let s: String = c.extract()?;
            return names.iter().position(|n| *n == s).ok_or_else(|| {
                PyValueError::new_err(format!(
                    "direction channel \"{}\" is not a sensor of the filter; expected one of {names:?}",
                    clean(&s)
                ))
            });
        }
        let i: usize = c
            .extract()
            .map_err(|_| PyTypeError::new_err("channel: a sensor name (str) or index (int)"))?;
        if i >= names.len() {
            return Err(PyValueError::new_err(format!(
                "direction channel {i}: the filter has {} sensor(s) {names:?}",
                names.len()
            )));
        }
        Ok(i)
    }

    /// Refuses a time `t` that would close more than
    /// [`MAX_WINDOWS_PER_CALL`] update windows in one call.
    fn check_windows(&self, at: &str, t: f64) -> PyResult<()> {
        if !self.filter.is_initialised() {
            return Ok(());
        }
        let end = self.filter.window_end();
        let dt = self.replay.config().update_interval_s;
        let max = MAX_WINDOWS_PER_CALL as f64;
        let n = if t < end {
            0.0
        } else {
            ((t - end) / dt).floor() + 1.0
        };
        if n > max {
            return Err(PyValueError::new_err(format!(
                "{at}: t = {} s would close {} update windows (the open window ends at {} s, every {} s); \
                 one call closes at most Mekf.MAX_WINDOWS_PER_CALL = {MAX_WINDOWS_PER_CALL}, so t must be \
                 below {} s: advance in steps",
                time_text(t),
                count_text(n),
                time_text(end),
                time_text(dt),
                time_text(end + max * dt)
            )));
        }
        Ok(())
    }

    /// Refuses a gap in the gyro data before a gyro sample at `t`, as the
    /// replay (`adkit filter`) does: more than 2.5 gyro periods after the
    /// previous gyro sample, or, for the first gyro sample after the
    /// filter initialised, after the filter's time.
    fn check_gyro_gap(&self, at: &str, t: f64) -> PyResult<()> {
        let limit = GYRO_GAP_PERIODS * self.gyro_period_s;
        if let Some(p) = self.last_gyro_s {
            if t - p > limit {
                // The library's message, with this call in place of the row.
                let e = ReplayError::GyroGap {
                    gyro_source: String::new(),
                    line: 0,
                    gap_s: t - p,
                    after_s: p,
                    period_s: self.gyro_period_s,
                };
                let m = e.to_string();
                let m = m.strip_prefix(":0: ").unwrap_or(&m);
                return Err(PyValueError::new_err(format!(
                    "{at}: {m}; a gap cannot be filled in afterwards: start a new Mekf"
                )));
            }
        } else if self.filter.is_initialised() && t - self.filter.time() > limit {
            let ft = self.filter.time();
            return Err(PyValueError::new_err(format!(
                "{at}: gap of {:.3} s in the gyro data after the filter's time {} s (initialised without a gyro sample; gyro.sample_period_s is {} s); the filter needs every gyro sample",
                t - ft,
                time_text(ft),
                time_text(self.gyro_period_s)
            )));
        }
        Ok(())
    }

    /// The channel of every tracker row from `channels` (a sequence of
    /// names or indices, one per row; None: the first channel).
    fn row_channels(
        &self,
        py: Python<'_>,
        channels: Option<&Bound<'_, PyAny>>,
        rows: usize,
    ) -> PyResult<RowChannels> {
        let names = self.replay.channel_names();
        let mut table = names.to_vec();
        let Some(c) = channels.filter(|c| !c.is_none()) else {
            return Ok(RowChannels { table, index: None });
        };
        let n = c.len().map_err(|_| {
            PyTypeError::new_err(
                "channels: expected a sequence of channel names or indices, one per tracker row",
            )
        })?;
        if n != rows {
            return Err(PyValueError::new_err(format!(
                "channels: {n} names for {rows} tracker rows"
            )));
        }
        let known: Vec<Bound<'_, PyString>> = names.iter().map(|n| PyString::new(py, n)).collect();
        let shown = PyList::new(py, names)?.repr()?.to_string();
        // The filter has at most a few channels; one more for a name that
        // is none of them.
        let unknown = u8::try_from(names.len())
            .map_err(|_| PyValueError::new_err("the filter has too many channels"))?;
        let mut index = buffer::<u8>("channels", rows, rows)?;
        // The row before's object and index: rows usually repeat a name.
        let mut last: Option<(Bound<'_, PyAny>, u8)> = None;
        for (i, item) in c.try_iter()?.enumerate() {
            let item = item?;
            if index.len() == rows {
                return Err(PyValueError::new_err(format!(
                    "channels: more names than the {rows} tracker rows"
                )));
            }
            if let Some((o, k)) = &last {
                if o.is(&item) {
                    index.push(*k);
                    continue;
                }
            }
            let k = if item.is_instance_of::<PyString>() {
                let mut k = None;
                for (j, name) in known.iter().enumerate() {
                    if item.eq(name)? {
                        k = Some(j as u8);
                        break;
                    }
                }
                match k {
                    Some(k) => k,
                    None => {
                        if table.len() == names.len() {
                            table.push(item.cast::<PyString>()?.to_cow()?.into_owned());
                        }
                        unknown
                    }
                }
            } else if item.is_instance_of::<PyBool>() || item.is_instance_of::<PyFloat>() {
                return Err(not_a_channel(i, &item));
            } else {
                let Ok(k) = item.extract::<i64>() else {
                    return Err(not_a_channel(i, &item));
                };
                if k < 0 || k >= i64::from(unknown) {
                    return Err(PyValueError::new_err(format!(
                        "channels row {i}: channel {k}: the filter has {} channel(s) {shown}",
                        names.len()
                    )));
                }
                k as u8
            };
            index.push(k);
            last = Some((item, k));
        }
        if index.len() != rows {
            return Err(PyValueError::new_err(format!(
                "channels: {} names for {rows} tracker rows",
                index.len()
            )));
        }
        Ok(RowChannels {
            table,
            index: Some(index),
        })
    }

    /// The gyro rows checked as the gyro CSV reader checks them (finite,
    /// increasing times, plausible rates) and copied once into one
    /// contiguous buffer, 4 values a row.
    fn gyro_buffer(&self, g: ArrayView2<'_, f64>) -> PyResult<Vec<f64>> {
        let rows = g.nrows();
        let mut buf = buffer::<f64>("gyro", values("gyro", rows, 4)?, rows)?;
        let mut prev: Option<f64> = None;
        for (i, r) in g.rows().into_iter().enumerate() {
            let r = [r[0], r[1], r[2], r[3]];
            let at = || format!("gyro row {i}");
            for (j, col) in ["time_s", "wx_rad_per_s", "wy_rad_per_s", "wz_rad_per_s"]
                .iter()
                .enumerate()
            {
                if !r[j].is_finite() {
                    return Err(PyValueError::new_err(format!(
                        "{}: {col} = {} is not finite",
                        at(),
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
            buf.extend_from_slice(&r);
        }
        Ok(buf)
    }
}

/// The message of a `channels` entry that is neither a name nor an index.
fn not_a_channel(i: usize, item: &Bound<'_, PyAny>) -> PyErr {
    let shown = item
        .repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "the value".into());
    PyValueError::new_err(format!(
        "channels row {i}: {} is not a channel name or index",
        clean(&shown)
    ))
}

/// The tracker rows checked as the tracker CSV reader checks them (finite,
/// increasing times, unit quaternions, then normalised) and copied once
/// into one contiguous buffer, 5 values a row.
fn tracker_buffer(t: ArrayView2<'_, f64>) -> PyResult<Vec<f64>> {
    let rows = t.nrows();
    let mut buf = buffer::<f64>("tracker", values("tracker", rows, 5)?, rows)?;
    let mut prev: Option<f64> = None;
    for (i, r) in t.rows().into_iter().enumerate() {
        let at = || format!("tracker row {i}");
        if !r[0].is_finite() {
            return Err(PyValueError::new_err(format!(
                "{}: time_s = {} is not finite",
                at(),
                r[0]
            )));
        }
        check_increasing(&at, r[0], &mut prev)?;
        let q = unit_quaternion(&at, [r[1], r[2], r[3], r[4]])?;
        buf.push(r[0]);
        buf.extend_from_slice(&q);
    }
    Ok(buf)
}

#[pymethods]
impl PyMekf {
    #[new]
    fn new(scenario: &Bound<'_, PyScenario>) -> PyResult<Self> {
        let sc = scenario.get().scenario();
        let replay = FilterReplay::new(sc).map_err(|e| replay_error(e, &[]))?;
        // The filter of the scenario's layout: the six states, or the six
        // and the carried calibration states.
        let config = replay.config();
        let filter: Box<dyn Estimator + Send + Sync> = if config.is_six_state() {
            Box::new(Mekf::<6>::new(config).map_err(|e| filter_error(e, "scenario"))?)
        } else {
            Box::new(Mekf::<CARRIED_STATES>::new(config).map_err(|e| filter_error(e, "scenario"))?)
        };
        Ok(Self {
            replay,
            filter,
            max_rate_rad_per_s: sc.covariance.max_rate_rad_per_s,
            gyro_period_s: sc.covariance.gyro.sample_period_s,
            last_gyro_s: None,
        })
    }

    /// The most update windows one `gyro`, `tracker` or `advance` call
    /// may close.
    #[classattr]
    const MAX_WINDOWS_PER_CALL: u64 = MAX_WINDOWS_PER_CALL;

    /// Feeds one gyro sample: `omega` (rad/s, body axes) is the average
    /// body rate over the gyro period that ends at `t` (s). Returns the
    /// estimate (a dict) when the sample closed an update window, else None.
    /// A gap in the gyro data (more than 2.5 gyro periods after the
    /// previous gyro sample) is refused, as `adkit filter` refuses it.
    fn gyro<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        omega: [f64; 3],
    ) -> PyResult<Option<Bound<'py, PyDict>>> {
        let at = format!("gyro at t = {}", time_text(t));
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
        self.check_gyro_gap(&at, t)?;
        self.check_windows(&at, t)?;
        let r = self
            .filter
            .feed_gyro(t, &Vector3::from(omega))
            .map_err(|e| filter_error(e, &at))?;
        self.last_gyro_s = Some(t);
        r.map(|r| estimate_dict(py, self.filter.as_ref(), &r, &self.replay))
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
        let at = format!("tracker at t = {}", time_text(t));
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!("{at}: time must be finite")));
        }
        let k = self.channel_index(channel)?;
        let [w, x, y, z] = unit_quaternion(&|| at.clone(), q)?;
        self.check_windows(&at, t)?;
        let qn = normalise([x, y, z, w].into());
        let r = self
            .filter
            .feed_tracker(t, k, &qn)
            .map_err(|e| filter_error(e, &at))?;
        r.map(|r| estimate_dict(py, self.filter.as_ref(), &r, &self.replay))
            .transpose()
    }

    /// Feeds one sample of an Earth horizon or fine sun sensor at `t`
    /// (s): `angles` = the measured tangent angles `[α, β]` (rad) of its
    /// reference direction, whose inertial direction is `ref_eci` (the
    /// Sun, or the nadir for an Earth sensor; need not be unit). `channel`
    /// is a sensor name or index among `direction_channels` (default: the
    /// first). A sample whose predicted direction is behind the sensor, or
    /// before the filter has a state, is not used (`discarded_samples`).
    /// Returns the estimate when the sample closed an update window.
    #[pyo3(signature = (t, angles, ref_eci, channel = None))]
    fn direction<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        angles: [f64; 2],
        ref_eci: [f64; 3],
        channel: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Option<Bound<'py, PyDict>>> {
        let at = format!("direction at t = {}", time_text(t));
        if !t.is_finite() || angles.iter().chain(&ref_eci).any(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "{at}: time, angles and ref_eci must be finite"
            )));
        }
        if ref_eci.iter().all(|v| *v == 0.0) {
            return Err(PyValueError::new_err(format!("{at}: ref_eci is zero")));
        }
        let j = self.direction_index(channel)?;
        self.check_windows(&at, t)?;
        let k = self.replay.channel_names().len() + j;
        let r = self
            .filter
            .feed_direction(t, k, &Vector2::from(angles), &Vector3::from(ref_eci))
            .map_err(|e| filter_error(e, &at))?;
        r.map(|r| estimate_dict(py, self.filter.as_ref(), &r, &self.replay))
            .transpose()
    }

    /// Starts the filter at `t` (s) from the attitude `q` =
    /// q_eci_from_body `[w, x, y, z]` and the bias `bias` (rad/s, default
    /// zero), with the scenario's initial covariance; its update windows
    /// start at `t`. A filter with trackers starts itself from the first
    /// tracker sample; one with Earth and sun sensors only must be started
    /// so.
    #[pyo3(signature = (t, q, bias = None))]
    fn initialise(&mut self, t: f64, q: [f64; 4], bias: Option<[f64; 3]>) -> PyResult<()> {
        let at = format!("initialise at t = {}", time_text(t));
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!("{at}: time must be finite")));
        }
        let [w, x, y, z] = unit_quaternion(&|| at.clone(), q)?;
        let b = bias.unwrap_or([0.0; 3]);
        if b.iter().any(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(format!("{at}: bias must be finite")));
        }
        let qn = normalise([x, y, z, w].into());
        let config = self.replay.config();
        let b = Vector3::from(b);
        self.filter = if config.is_six_state() {
            Box::new(Mekf::<6>::with_state(config, t, qn, b).map_err(|e| filter_error(e, &at))?)
        } else {
            Box::new(
                Mekf::<CARRIED_STATES>::with_state(config, t, qn, b)
                    .map_err(|e| filter_error(e, &at))?,
            )
        };
        self.last_gyro_s = None;
        Ok(())
    }

    /// The Earth horizon and fine sun sensors a `direction` sample may
    /// name, in order.
    #[getter]
    fn direction_channels(&self) -> Vec<String> {
        self.replay.direction_names().to_vec()
    }

    /// Direction samples not used (behind the sensor, or before the
    /// filter had a state).
    #[getter]
    fn discarded_samples(&self) -> u64 {
        self.filter.discarded_samples()
    }

    /// Closes every update window that ends at or before `t` and
    /// extrapolates the attitude to `t` with the last rate. Returns the
    /// last estimate when a window closed. At most `MAX_WINDOWS_PER_CALL`
    /// windows a call.
    fn advance<'py>(&mut self, py: Python<'py>, t: f64) -> PyResult<Option<Bound<'py, PyDict>>> {
        let at = format!("advance to t = {}", time_text(t));
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!("{at}: time must be finite")));
        }
        self.check_windows(&at, t)?;
        let r = self.filter.advance(t).map_err(|e| filter_error(e, &at))?;
        r.map(|r| estimate_dict(py, self.filter.as_ref(), &r, &self.replay))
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

    /// The error covariance of the filter's states (`state_names`): 6×6
    /// `[δφ (rad), δb (rad/s)]`, then the carried calibration states when
    /// the scenario carries some (as of the last sample or update).
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let n = self.filter.n_states();
        Array2::from_shape_fn((n, n), |(i, j)| self.filter.covariance_entry(i, j)).into_pyarray(py)
    }

    /// The names of the filter's states, in the order of `covariance`: the
    /// six (`attitude_x`… in rad, `gyro_bias_x`… in rad/s), then the
    /// carried calibration states of `[filter.estimate]`.
    #[getter]
    fn state_names(&self) -> Vec<String> {
        let lay = &self.replay.config().layout;
        BASE_STATE_NAMES
            .iter()
            .map(|s| s.to_string())
            .chain(lay.states.iter().map(|s| s.name.clone()))
            .collect()
    }

    /// The estimate of the state called `name` (`state_names`; the
    /// attitude error states are always 0, the attitude itself is
    /// `attitude`). `KeyError` for an unknown name.
    fn state(&self, name: &str) -> PyResult<f64> {
        self.filter
            .state_index(name)
            .map(|i| self.filter.state(i))
            .ok_or_else(|| {
                pyo3::exceptions::PyKeyError::new_err(format!(
                    "no filter state {}; the states are {}",
                    clean(name),
                    self.state_names().join(", ")
                ))
            })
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
    /// `adkit filter`; independent of the samples fed one by one. The
    /// arrays are checked and copied once (one buffer each, the size of
    /// the array; `MemoryError` when that cannot be had), and the replay
    /// streams its rows from the copies, off the GIL.
    #[pyo3(signature = (gyro, tracker, channels = None))]
    fn _run<'py>(
        &self,
        py: Python<'py>,
        gyro: PyReadonlyArrayDyn<'py, f64>,
        tracker: PyReadonlyArrayDyn<'py, f64>,
        channels: Option<Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyDict>, FilterRunRows)> {
        let gv = table_of(
            "gyro",
            "[t, wx, wy, wz]",
            &gyro,
            4,
            "the filter needs gyro samples over the whole span of the tracker data",
        )?;
        let tv = table_of(
            "tracker",
            "[t, qw, qx, qy, qz]",
            &tracker,
            5,
            "the filter needs at least one tracker sample to initialise",
        )?;
        let RowChannels { table, index } = self.row_channels(py, channels.as_ref(), tv.nrows())?;
        let g = self.gyro_buffer(gv)?;
        let t = tracker_buffer(tv)?;
        // A name that is no channel, as the replay's message quotes it.
        let unknown = table.get(self.replay.channel_names().len()).cloned();
        let replay = self.replay.clone();
        let run = detached(py, move |_| {
            let gyro = g.chunks_exact(4).enumerate().map(|(i, r)| {
                Ok::<_, MeasurementError>(GyroRow {
                    line: i,
                    t_s: r[0],
                    omega_body: [r[1], r[2], r[3]],
                })
            });
            let tracker = t.chunks_exact(5).enumerate().map(|(i, r)| {
                let k = index
                    .as_ref()
                    .and_then(|c| c.get(i))
                    .map_or(0, |&k| usize::from(k));
                Ok::<_, MeasurementError>(TrackerRow {
                    line: i,
                    t_s: r[0],
                    tracker: table.get(k).cloned().unwrap_or_default(),
                    q: [r[1], r[2], r[3], r[4]],
                })
            });
            replay.run(gyro, tracker, GYRO_SOURCE, TRACKER_SOURCE)
        })?
        .map_err(|e| replay_error(e, &unknown.as_deref().into_iter().collect::<Vec<_>>()))?;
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

fn check_increasing(at: &dyn Fn() -> String, t: f64, prev: &mut Option<f64>) -> PyResult<()> {
    if let Some(p) = *prev {
        if t <= p {
            return Err(PyValueError::new_err(format!(
                "{}: time_s = {} is not after the previous row ({}); timestamps must increase",
                at(),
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
