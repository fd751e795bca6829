"""adkit: precision attitude-determination design with gyros and star trackers.

The Rust library's studies from Python, computed by the same code as the
``adkit`` command line::

    import adkit
    s = adkit.Scenario.paper()                       # the embedded default
    cov = adkit.covariance(s.with_(**{"covariance.orbits": 10}))
    cov.case("no-gap")["attitude_3sigma_arcsec"]     # the CLI's JSON field
    cov.series("no-gap")["true_post_attitude_3sigma_arcsec"]   # N x 3 ndarray

Every study returns a result object whose ``to_dict()`` is exactly the JSON
the command line prints with ``--json`` (fields are also attributes), with
the time series as NumPy arrays and ``to_pandas()`` when pandas is installed.

Units are in the names (``_arcsec``, ``_deg_per_hr``, ``_s``); 3σ values say
so. Quaternions are Hamilton, scalar first, named destination first
(``q_eci_from_body``).

Long studies release the GIL. Ctrl-C raises ``KeyboardInterrupt`` within
0.05 s; the Monte Carlo (``montecarlo``, and the Monte Carlo of ``report``)
then stops at the end of the runs in progress, while the other studies
(keep-out, covariance, mission, placement) have no stopping point inside the
library: they finish on their worker thread and their result is discarded.
A cancelled ``report`` writes nothing.
"""

from __future__ import annotations

import copy
import json
import os
from typing import Any, Dict, Iterable, List, Optional, Sequence, Union

import numpy as np

from . import _adkit
from ._adkit import AnalysisError, Scenario, ScenarioError, __version__

__all__ = [
    "AnalysisError",
    "CovarianceResult",
    "FilterRun",
    "KeepoutResult",
    "Mekf",
    "MissionResult",
    "MonteCarloResult",
    "PlacementResult",
    "ReportResult",
    "Scenario",
    "ScenarioError",
    "ScenarioWarning",
    "covariance",
    "keepout",
    "mission",
    "montecarlo",
    "placement",
    "report",
    "__version__",
]

AXES = ("roll", "pitch", "yaw")
_DRIFT_AXES = ("x", "y", "z")


class ScenarioWarning(UserWarning):
    """A scenario that is allowed but probably not meant (the command
    line's ``adkit: warning: ...``), e.g. an inclination far from the
    sun-synchronous one."""


def _pandas():
    try:
        import pandas  # noqa: PLC0415 (optional dependency)
    except ImportError:
        raise ImportError(
            "to_pandas() needs pandas, which is not installed: pip install pandas "
            "(the same data are available without it as NumPy arrays and dicts: "
            "see .arrays and .to_dict())"
        ) from None
    return pandas


def _columns(prefix: str, block: np.ndarray, unit: str, axes=AXES) -> Dict[str, np.ndarray]:
    """N x 3 block -> one column per axis, named as the CLI's CSV columns."""
    head, _, tail = prefix.partition("{ax}")
    return {f"{head}{ax}{tail}{unit}": block[:, i] for i, ax in enumerate(axes)}


class _Result:
    """A study's result: the command line's JSON (``to_dict()``, and each
    top-level field as an attribute) and its arrays (``arrays``)."""

    _study = "study"

    def __init__(self, data: Dict[str, Any], arrays: Any):
        self._data = data
        # A dict, or a native builder whose arrays are made on first use.
        self._arrays_src = arrays
        self._arrays_dict: Optional[Dict[str, Any]] = arrays if isinstance(arrays, dict) else None

    @property
    def _arrays(self) -> Dict[str, Any]:
        if self._arrays_dict is None:
            self._arrays_dict = self._arrays_src.build()
        return self._arrays_dict

    def to_dict(self) -> Dict[str, Any]:
        """The JSON object the command line prints for this study, as
        Python objects (a deep copy): ``json.loads`` of its ``--json``
        output gives an equal dict, number for number."""
        return copy.deepcopy(self._data)

    @property
    def arrays(self) -> Dict[str, Any]:
        """The time series as NumPy arrays (the dict itself; arrays are
        shared, not copied). The keep-out arrays are built on first use."""
        return self._arrays

    def keys(self) -> List[str]:
        """The top-level fields of the JSON (also attributes)."""
        return list(self._data)

    def __getattr__(self, name: str) -> Any:
        data = self.__dict__.get("_data")
        if data is not None and name in data:
            return copy.deepcopy(data[name])
        raise AttributeError(f"{type(self).__name__} has no field {_clean(repr(name))}; fields: {', '.join(data or [])}")

    def __dir__(self):
        return sorted(set(super().__dir__()) | set(self.__dict__.get("_data", {})))

    def __repr__(self) -> str:
        return f"<adkit {self._study} result: {', '.join(self._data)}>"


def _series_frame(series: Dict[str, np.ndarray], extra: Optional[Dict[str, Any]] = None):
    """A covariance-style series dict as DataFrame columns."""
    cols: Dict[str, Any] = dict(extra or {})
    cols["time_s"] = series["time_s"]
    if "updated" in series:
        cols["updated"] = series["updated"]
    for label in ("true_prior", "true_post", "filter_prior", "filter_post"):
        cols.update(_columns(f"{label}_attitude_{{ax}}_3sigma", series[f"{label}_attitude_3sigma_arcsec"], "_arcsec"))
        cols.update(_columns(f"{label}_drift_{{ax}}_3sigma", series[f"{label}_drift_3sigma_deg_per_hr"], "_deg_per_hr"))
    return cols


class KeepoutResult(_Result):
    """``adkit keepout --json``: minimum angles to the Sun, Earth limb and
    Moon per (tracker, attitude, season) case (the paper's Tables 1-2),
    margins, violations and availability.

    Arrays (``arrays``, also properties): ``time_s`` (N,), ``latitude_deg``
    (N,), and ``sun_angle_deg``, ``sun_margin_deg``, ``earth_limb_angle_deg``,
    ``earth_limb_margin_deg``, ``moon_angle_deg`` (C, N): one row per entry of
    ``cases`` in the same order (margin = angle - keep-out; Moon angles NaN
    when the Moon is not modelled).
    """

    _study = "keep-out"

    @property
    def time_s(self) -> np.ndarray:
        """Sample times from the ascending node, s (N,)."""
        return self._arrays["time_s"]

    @property
    def sun_angle_deg(self) -> np.ndarray:
        """Boresight-to-Sun angle per case and sample, deg (C, N)."""
        return self._arrays["sun_angle_deg"]

    @property
    def sun_margin_deg(self) -> np.ndarray:
        """Sun angle minus the Sun keep-out per case and sample, deg (C, N)."""
        return self._arrays["sun_margin_deg"]

    @property
    def earth_limb_angle_deg(self) -> np.ndarray:
        """Boresight-to-Earth-limb angle per case and sample, deg (C, N)."""
        return self._arrays["earth_limb_angle_deg"]

    @property
    def earth_limb_margin_deg(self) -> np.ndarray:
        """Earth-limb angle minus its keep-out per case and sample, deg (C, N)."""
        return self._arrays["earth_limb_margin_deg"]

    def _index(self, tracker: str, attitude: str, season: str) -> int:
        for i, c in enumerate(self._data["cases"]):
            if (c["tracker"], c["attitude"], c["season"]) == (tracker, attitude, season):
                return i
        raise KeyError(f"no keep-out case {_clean(repr((tracker, attitude, season)))}")

    def case(self, tracker: str, attitude: str, season: str) -> Dict[str, Any]:
        """One case: its JSON fields plus its 1-D series (``time_s``,
        ``sun_angle_deg``, ``sun_margin_deg``, ``earth_limb_angle_deg``,
        ``earth_limb_margin_deg``, ``moon_angle_deg``)."""
        i = self._index(tracker, attitude, season)
        out = copy.deepcopy(self._data["cases"][i])
        out["time_s"] = self._arrays["time_s"]
        for k in ("sun_angle_deg", "sun_margin_deg", "earth_limb_angle_deg", "earth_limb_margin_deg", "moon_angle_deg"):
            out[k] = self._arrays[k][i]
        return out

    def to_pandas(self):
        """The sampled angles in long form: one row per (case, sample) with
        columns tracker, attitude, season, time_s, latitude_deg and the
        angles and margins in deg."""
        pd = _pandas()
        n = len(self.time_s)
        cases = self._data["cases"]
        cols = {
            "tracker": np.repeat([c["tracker"] for c in cases], n),
            "attitude": np.repeat([c["attitude"] for c in cases], n),
            "season": np.repeat([c["season"] for c in cases], n),
            "time_s": np.tile(self.time_s, len(cases)),
            "latitude_deg": np.tile(self._arrays["latitude_deg"], len(cases)),
        }
        for k in ("sun_angle_deg", "sun_margin_deg", "earth_limb_angle_deg", "earth_limb_margin_deg", "moon_angle_deg"):
            cols[k] = self._arrays[k].reshape(-1)
        return pd.DataFrame(cols)


class CovarianceResult(_Result):
    """``adkit covariance --json``: per covariance case, the true 3σ (with
    unestimated tracker bias and truth-only gyro errors) and the filter's
    own 3σ, at the end and at the peak, and the error budget by source (the
    paper's Tables 4-5); ``verdicts`` holds the knowledge verdicts of
    ``[requirements]`` (the objects of the report's ``results.json``).

    ``series(name)`` holds each case's time series (NumPy): ``time_s`` (N,),
    ``updated`` (N,) and, for ``true_prior``, ``true_post``, ``filter_prior``
    and ``filter_post``, ``<label>_attitude_3sigma_arcsec`` and
    ``<label>_drift_3sigma_deg_per_hr`` (N, 3: roll, pitch, yaw / x, y, z);
    prior = just before the update at ``time_s``, post = just after.
    """

    _study = "covariance"

    @property
    def case_names(self) -> List[str]:
        """The covariance cases, in scenario order."""
        return [c["name"] for c in self._data["cases"]]

    def series(self, name: str) -> Dict[str, np.ndarray]:
        """The time series of case ``name`` (see the class docstring)."""
        try:
            return self._arrays[name]
        except KeyError:
            raise KeyError(f"no covariance case {_clean(repr(name))}; cases: {', '.join(self.case_names)}") from None

    def case(self, name: str) -> Dict[str, Any]:
        """Case ``name``: its JSON fields plus its time series."""
        for c in self._data["cases"]:
            if c["name"] == name:
                out = copy.deepcopy(c)
                out.update(self.series(name))
                return out
        raise KeyError(f"no covariance case {_clean(repr(name))}; cases: {', '.join(self.case_names)}")

    def to_pandas(self):
        """Every case's time series in long form: columns case, time_s,
        updated and one column per axis, named as the CLI's CSV columns
        (``true_post_attitude_roll_3sigma_arcsec``, ...)."""
        pd = _pandas()
        frames = [
            pd.DataFrame(_series_frame(self.series(n), {"case": n})) for n in self.case_names
        ]
        return pd.concat(frames, ignore_index=True)


class MonteCarloResult(_Result):
    """``adkit montecarlo --json``: sample statistics of the flight-style
    filter's errors over the runs, NEES against its covariance, and the
    covariance prediction of the same setup (``cases`` holds one case).

    Arrays: ``time_s`` (E,), ``runs`` (E,), ``mean_attitude_arcsec``,
    ``sample_attitude_3sigma_arcsec``, ``prior_*``, ``mean_drift_deg_per_hr``,
    ``sample_drift_3sigma_deg_per_hr`` (E, 3), ``nees_mean``,
    ``nees_prior_mean``, ``nees_lower_99``, ``nees_upper_99`` (E,),
    ``predicted_attitude_3sigma_arcsec`` and
    ``predicted_drift_3sigma_deg_per_hr`` (the prediction's a-posteriori
    true 3σ), ``predicted`` (the prediction's whole series, as
    ``CovarianceResult.series``) and ``samples`` (the first runs' error
    histories: dicts of ``run``, ``time_s``, ``attitude_error_arcsec``,
    ``drift_error_deg_per_hr``).
    """

    _study = "Monte Carlo"

    def __init__(self, data, arrays, warnings: Sequence[str]):
        super().__init__(data, arrays)
        self._warnings = list(warnings)

    @property
    def warnings(self) -> List[str]:
        """The command line's warnings (an overconfident filter)."""
        return list(self._warnings)

    @property
    def case(self) -> Dict[str, Any]:
        """The one case of ``cases``."""
        return copy.deepcopy(self._data["cases"][0])

    @property
    def time_s(self) -> np.ndarray:
        """Update epochs, s (E,)."""
        return self._arrays["time_s"]

    @property
    def sample_attitude_3sigma_arcsec(self) -> np.ndarray:
        """Sample 3σ of the a-posteriori attitude error per epoch, arcsec (E, 3)."""
        return self._arrays["sample_attitude_3sigma_arcsec"]

    @property
    def predicted_attitude_3sigma_arcsec(self) -> np.ndarray:
        """Predicted true 3σ of the a-posteriori attitude error, arcsec (E, 3)."""
        return self._arrays["predicted_attitude_3sigma_arcsec"]

    def to_pandas(self):
        """Per-epoch statistics, with the columns of the CLI's
        ``montecarlo_<case>.csv``."""
        pd = _pandas()
        a = self._arrays
        cols = {"time_s": a["time_s"]}
        n = len(a["time_s"])
        for stem, unit, axes in (("attitude", "arcsec", AXES), ("drift", "deg_per_hr", AXES)):
            for i, ax in enumerate(axes):
                cols[f"mean_{stem}_{ax}_{unit}"] = a[f"mean_{stem}_{unit}"][:, i]
                cols[f"sample_{stem}_{ax}_3sigma_{unit}"] = a[f"sample_{stem}_3sigma_{unit}"][:, i]
                p = a[f"predicted_{stem}_3sigma_{unit}"][:, i]
                cols[f"predicted_{stem}_{ax}_3sigma_{unit}"] = p[:n] if len(p) >= n else np.pad(p, (0, n - len(p)), constant_values=np.nan)
        for k in ("nees_mean", "nees_lower_99", "nees_upper_99"):
            cols[k] = a[k]
        return pd.DataFrame(cols)


class MissionResult(_Result):
    """``adkit mission --json``: the dated keep-out timeline's outages, the
    worst real lunar outage and its recurrence, and the covariance through
    it beside the assumed outage case.

    Arrays: ``real_outages``, the covariance through the worst real outage
    (as ``CovarianceResult.series``).
    """

    _study = "mission"

    def series(self) -> Dict[str, np.ndarray]:
        """The covariance time series through the worst real outage."""
        return self._arrays["real_outages"]

    def to_pandas(self):
        """The covariance through the worst real outage, as
        ``CovarianceResult.to_pandas`` columns."""
        return _pandas().DataFrame(_series_frame(self.series()))


class PlacementResult(_Result):
    """``adkit placement --json``: the best boresights of a grid search,
    best first, by their worst keep-out margin over every attitude case and
    season.

    Arrays: ``boresight_body`` (K, 3), ``azimuth_deg``, ``elevation_deg``,
    ``worst_sun_margin_deg``, ``worst_limb_margin_deg`` (K,).
    """

    _study = "placement"

    def to_pandas(self):
        """One row per candidate, the JSON fields as columns."""
        pd = _pandas()
        rows = []
        for c in self._data["candidates"]:
            r = dict(c)
            bx, by, bz = r.pop("boresight_body")
            r.update(boresight_x=bx, boresight_y=by, boresight_z=bz)
            rows.append(r)
        return pd.DataFrame(rows)


class ReportResult(_Result):
    """The report folder ``adkit report`` writes: ``to_dict()`` is its
    ``results.json`` (verdicts, keep-out, covariance, Monte Carlo, mission)."""

    _study = "report"

    def __init__(self, data, path: str, files: Sequence[str], warnings: Sequence[str]):
        super().__init__(data, {})
        self._path = os.fspath(path)
        self._files = list(files)
        self._warnings = list(warnings)

    @property
    def path(self) -> str:
        """The report folder."""
        return self._path

    @property
    def index_html(self) -> str:
        """The self-contained HTML report."""
        return os.path.join(self._path, "index.html")

    @property
    def files(self) -> List[str]:
        """The files written (besides the manifest), relative to ``path``."""
        return list(self._files)

    @property
    def warnings(self) -> List[str]:
        """The command line's warnings (an overconfident filter)."""
        return list(self._warnings)

    @property
    def requirements_met(self) -> int:
        """How many requirement verdicts pass."""
        return sum(1 for v in self._data["verdicts"] if v.get("pass", v.get("passed")))


class FilterRun:
    """The estimates of ``Mekf.run``: the filter state right after every
    update epoch (window end), as ``adkit filter`` writes them to
    ``estimate.csv`` (``to_csv()`` gives that text exactly).

    Arrays (SI, 1σ): ``time_s`` (K,), ``q_eci_from_body`` (K, 4; w, x, y,
    z), ``bias_rad_per_s`` (K, 3), ``attitude_sigma_rad`` (K, 3),
    ``bias_sigma_rad_per_s`` (K, 3), ``rejected_samples`` (K,);
    ``channels_used`` (K strings, ``+``-joined, empty when the window only
    propagated).
    """

    def __init__(self, arrays: Dict[str, Any], rows):
        self._arrays = arrays
        self._rows = rows

    def __getattr__(self, name: str) -> Any:
        arrays = self.__dict__.get("_arrays")
        if arrays is not None and name in arrays:
            return arrays[name]
        raise AttributeError(f"FilterRun has no field {_clean(repr(name))}")

    def __dir__(self):
        return sorted(set(super().__dir__()) | set(self.__dict__.get("_arrays", {})))

    @property
    def arrays(self) -> Dict[str, Any]:
        """All the arrays and counts (``rejected_total``,
        ``rejected_first_rows``, ``ignored_early``)."""
        return self._arrays

    def to_csv(self) -> str:
        """``estimate.csv`` exactly as ``adkit filter`` writes it."""
        return self._rows.estimate_csv()

    def summary(self) -> str:
        """The one-line summary ``adkit filter --out`` prints."""
        return self._rows.summary()

    def to_pandas(self):
        """One row per update epoch (SI units, 1σ)."""
        pd = _pandas()
        a = self._arrays
        cols = {"time_s": a["time_s"]}
        for i, c in enumerate("wxyz"):
            cols[f"q{c}"] = a["q_eci_from_body"][:, i]
        for i, c in enumerate("xyz"):
            cols[f"bias_{c}_rad_per_s"] = a["bias_rad_per_s"][:, i]
        for i, ax in enumerate(AXES):
            cols[f"attitude_{ax}_sigma_rad"] = a["attitude_sigma_rad"][:, i]
        for i, c in enumerate("xyz"):
            cols[f"bias_{c}_sigma_rad_per_s"] = a["bias_sigma_rad_per_s"][:, i]
        cols["channels_used"] = a["channels_used"]
        cols["rejected_samples"] = a["rejected_samples"]
        return pd.DataFrame(cols)

    def __len__(self) -> int:
        return len(self._arrays["time_s"])

    def __repr__(self) -> str:
        return f"<adkit FilterRun: {len(self)} update epochs, {self._arrays['rejected_total']} rejected samples>"


def _clean(s: str) -> str:
    """A user string as a one-line message shows it: control characters
    escaped, cut after 200 characters (the native module's ``clean``)."""
    return _adkit._clean(s)


def _float_array(name: str, what: str, a: Any) -> np.ndarray:
    """``a`` as a float64 array, without a copy when it is one already
    (whatever its strides: the native side reads any layout)."""
    if a is None:
        raise ValueError(f"{name}: expected an {what}, got None")
    try:
        return np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: not a numeric array ({_clean(str(e))})") from None


class Mekf(_adkit.Mekf):
    """The flight-style MEKF of a scenario (the filter of ``adkit filter``
    and of the Monte Carlo): configured from the scenario's first
    covariance case, initialised from the first tracker sample with a zero
    bias estimate.

    Sample by sample::

        f = adkit.Mekf(scenario)
        f.tracker(0.5, [1, 0, 0, 0])     # initialises
        est = f.gyro(0.75, [0, -1.0664e-3, 0])   # dict when a window closed
        f.attitude, f.bias, f.covariance

    or over whole arrays with ``run``, which is ``adkit filter``.
    Fed one by one, a tracker sample between two gyro samples is propagated
    to with the last gyro rate; ``run`` (like ``adkit filter``) uses the
    rate of the gyro sample that covers it.

    Fed one by one, as ``adkit filter`` refuses them, a gap in the gyro
    data raises ``ValueError`` (a gyro sample more than 2.5 gyro periods
    after the previous one, or, for the first one once a tracker sample has
    initialised the filter, after the filter's time): it would be
    integrated as one constant-rate step. The refused sample changes
    nothing, and later samples are measured from the same previous one:
    start a new ``Mekf`` after an outage. One ``gyro``, ``tracker`` or
    ``advance`` call closes at most ``Mekf.MAX_WINDOWS_PER_CALL`` (100000)
    update windows (about 0.05 s of work); a time further on raises
    ``ValueError`` saying how far one call may go: advance in steps.
    """

    def run(self, gyro: Any, tracker: Any, channels: Optional[Iterable[Union[str, int]]] = None) -> FilterRun:
        """Replays recorded samples through a fresh filter of this scenario
        (the library's filter replay, as ``adkit filter``; the state of the
        samples fed one by one is not touched).

        ``gyro``: N x 4 ``[t, wx, wy, wz]`` (s, rad/s: the average body rate
        over the gyro period that ends at t), N >= 1 with no gap (more than
        2.5 gyro periods between rows). ``tracker``: M x 5 ``[t, qw, qx,
        qy, qz]`` (q_eci_from_tracker; for ``fused`` the body attitude),
        unit within 1e-3, M >= 1. ``channels``: M channel names or indices
        (default: every row on the first channel). Times must increase
        strictly. Bad arrays raise ``ValueError`` naming the argument and
        the (0-based) row, e.g. ``gyro row 12: time_s = 3 is not after
        ...``.

        Memory: the arrays are checked and copied once into one buffer
        each (as large as the array; a float64 array is not converted
        first), from which the replay streams its rows; ``MemoryError``
        when that copy cannot be allocated.
        """
        g = _float_array("gyro", "N×4 float array [t, wx, wy, wz]", gyro)
        t = _float_array("tracker", "N×5 float array [t, qw, qx, qy, qz]", tracker)
        if channels is not None and not hasattr(channels, "__len__"):
            channels = list(channels)
        arrays, rows = self._run(g, t, channels)
        return FilterRun(arrays, rows)


def keepout(scenario: Scenario) -> KeepoutResult:
    """The keep-out study (``adkit keepout --json``): every tracker,
    attitude case and season over the scenario's scan."""
    data, arrays = _adkit.keepout(scenario)
    return KeepoutResult(data, arrays)


def covariance(scenario: Scenario) -> CovarianceResult:
    """The covariance analysis (``adkit covariance --json``) of every
    covariance case, in parallel. Its series are those of the command's CSV:
    the last ``covariance.series_orbits`` orbits of the run (set it to
    ``covariance.orbits`` for the whole run)."""
    data, arrays = _adkit.covariance(scenario)
    return CovarianceResult(data, arrays)


def montecarlo(
    scenario: Scenario,
    runs: Optional[int] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
) -> MonteCarloResult:
    """The Monte Carlo check (``adkit montecarlo --json [--runs N] [--seed
    S]``): truth simulation plus the flight-style filter, bit-reproducible
    from the seed whatever the thread count. ``runs`` and ``seed`` default to
    the scenario's ``montecarlo.runs`` and ``montecarlo.seed``; ``threads``
    runs it in a private pool of that many threads (default: all cores).
    Ctrl-C stops it at the end of the runs in progress."""
    data, arrays, warnings = _adkit.montecarlo(scenario, runs, seed, threads)
    return MonteCarloResult(data, arrays, warnings)


def mission(scenario: Scenario) -> MissionResult:
    """The dated mission study (``adkit mission --json``) of the scenario's
    ``[mission]``; ``ValueError`` when it has none."""
    data, arrays = _adkit.mission(scenario)
    return MissionResult(data, arrays)


def placement(scenario: Scenario, grid_deg: float = 10.0, top: int = 5) -> PlacementResult:
    """The placement search (``adkit placement --method grid --json --grid-deg D --top
    N``): boresights every ``grid_deg`` in azimuth and elevation, the
    ``top`` best by worst keep-out margin."""
    data, arrays = _adkit.placement(scenario, grid_deg, top)
    return PlacementResult(data, arrays)


def report(
    scenario: Scenario,
    out_dir: Union[str, "os.PathLike[str]"],
    force: bool = False,
    runs: Optional[int] = None,
) -> ReportResult:
    """The whole study written as the report folder (``adkit report --out
    DIR [--force] [--runs N]``): ``index.html``, ``report.md``,
    ``results.json``, CSV and PNG, atomically, through the command line's
    folder writer (staged beside the target, renamed into place, with a
    SHA-256 manifest). An existing folder holding files adkit did not write
    is refused (``OSError``) before anything is computed unless ``force``;
    a symbolic link is always refused. ``runs=0`` skips the Monte Carlo."""
    results, files, warnings = _adkit.report(scenario, os.fspath(out_dir), force, runs)
    return ReportResult(json.loads(results), os.fspath(out_dir), files, warnings)
