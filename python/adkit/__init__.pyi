"""Type stubs of the adkit package (see the docstrings of adkit/__init__.py
and of the native classes for the full descriptions)."""

import os
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str
AXES: Tuple[str, str, str]

_Value = Union[bool, int, float, str, Sequence[Any], Mapping[str, Any]]
_Path = Union[str, "os.PathLike[str]"]
_F64 = npt.NDArray[np.float64]

class ScenarioError(ValueError):
    """A scenario that does not load or validate; the message is the
    command line's. ``key_path`` and ``value`` where the error names them."""

    key_path: Optional[str]
    value: Optional[str]

class AnalysisError(RuntimeError):
    """An analysis that failed numerically."""

class ScenarioWarning(UserWarning):
    """A scenario that is allowed but probably not meant."""

class Scenario:
    """A checked, immutable scenario."""

    @staticmethod
    def paper() -> Scenario:
        """The embedded default: the paper's spacecraft."""
    @staticmethod
    def load(path: _Path) -> Scenario:
        """Loads a scenario file (``ScenarioError``, ``OSError``)."""
    @staticmethod
    def from_toml(text: str, origin: str = "<string>") -> Scenario:
        """A scenario from TOML text; ``origin`` names it in messages."""
    def with_(self, overrides: Optional[Mapping[str, _Value]] = None, **kwargs: _Value) -> Scenario:
        """A new scenario with ``--set key.path=value`` overrides."""
    def to_toml(self) -> str:
        """The resolved document (``adkit scenario show``)."""
    def is_paper_study(self) -> bool:
        """True when the study is the paper's."""
    @property
    def name(self) -> str: ...
    @property
    def origin(self) -> str: ...
    @property
    def overrides(self) -> Tuple[str, ...]: ...
    @property
    def warnings(self) -> List[str]: ...
    @property
    def orbit_period_s(self) -> float: ...
    @property
    def trackers(self) -> List[str]: ...
    @property
    def covariance_cases(self) -> List[str]: ...

class _Result:
    def to_dict(self) -> Dict[str, Any]:
        """The command line's JSON for this study, as Python objects."""
    @property
    def arrays(self) -> Dict[str, Any]:
        """The time series as NumPy arrays."""
    def keys(self) -> List[str]:
        """The top-level JSON fields (also attributes)."""
    def __getattr__(self, name: str) -> Any: ...

class KeepoutResult(_Result):
    """``adkit keepout --json`` plus the sampled angles."""

    scenario: str
    orbit: Dict[str, float]
    scan_duration_s: float
    step_s: float
    cases: List[Dict[str, Any]]
    @property
    def time_s(self) -> _F64: ...
    @property
    def sun_angle_deg(self) -> _F64: ...
    @property
    def sun_margin_deg(self) -> _F64: ...
    @property
    def earth_limb_angle_deg(self) -> _F64: ...
    @property
    def earth_limb_margin_deg(self) -> _F64: ...
    def case(self, tracker: str, attitude: str, season: str) -> Dict[str, Any]: ...
    def to_pandas(self) -> Any: ...

class CovarianceResult(_Result):
    """``adkit covariance --json`` plus every case's time series."""

    scenario: str
    axes: List[str]
    update_interval_s: float
    duration_s: float
    cases: List[Dict[str, Any]]
    @property
    def case_names(self) -> List[str]: ...
    def series(self, name: str) -> Dict[str, npt.NDArray[Any]]: ...
    def case(self, name: str) -> Dict[str, Any]: ...
    def to_pandas(self) -> Any: ...

class MonteCarloResult(_Result):
    """``adkit montecarlo --json`` plus per-epoch statistics."""

    cases: List[Dict[str, Any]]
    @property
    def warnings(self) -> List[str]: ...
    @property
    def case(self) -> Dict[str, Any]: ...
    @property
    def time_s(self) -> _F64: ...
    @property
    def sample_attitude_3sigma_arcsec(self) -> _F64: ...
    @property
    def predicted_attitude_3sigma_arcsec(self) -> _F64: ...
    def to_pandas(self) -> Any: ...

class MissionResult(_Result):
    """``adkit mission --json`` plus the covariance through the worst real outage."""

    timeline: Dict[str, Any]
    def series(self) -> Dict[str, npt.NDArray[Any]]: ...
    def to_pandas(self) -> Any: ...

class PlacementResult(_Result):
    """``adkit placement --json``."""

    candidates: List[Dict[str, Any]]
    def to_pandas(self) -> Any: ...

class ReportResult(_Result):
    """The report folder; ``to_dict()`` is its ``results.json``."""

    verdicts: List[Dict[str, Any]]
    @property
    def path(self) -> str: ...
    @property
    def index_html(self) -> str: ...
    @property
    def files(self) -> List[str]: ...
    @property
    def warnings(self) -> List[str]: ...
    @property
    def requirements_met(self) -> int: ...

class FilterRun:
    """The estimates of ``Mekf.run`` (``adkit filter``)."""

    time_s: _F64
    q_eci_from_body: _F64
    bias_rad_per_s: _F64
    attitude_sigma_rad: _F64
    bias_sigma_rad_per_s: _F64
    rejected_samples: npt.NDArray[np.uint32]
    channels_used: List[str]
    rejected_total: int
    rejected_first_rows: List[int]
    ignored_early: int
    @property
    def arrays(self) -> Dict[str, Any]: ...
    def to_csv(self) -> str:
        """``estimate.csv`` exactly as ``adkit filter`` writes it."""
    def summary(self) -> str: ...
    def to_pandas(self) -> Any: ...
    def __len__(self) -> int: ...

_Estimate = Dict[str, Any]

class Mekf:
    """The flight-style MEKF of a scenario."""

    MAX_WINDOWS_PER_CALL: int
    """The most update windows one ``gyro``, ``tracker`` or ``advance``
    call may close (100000): a later ``t`` raises ``ValueError``."""

    def __init__(self, scenario: Scenario) -> None: ...
    def gyro(self, t: float, omega: Union[Sequence[float], _F64]) -> Optional[_Estimate]:
        """One gyro sample (rad/s, the average over the period ending at t).
        A gap (more than 2.5 gyro periods after the previous gyro sample, or
        after the filter's time for the first one once initialised) raises
        ``ValueError``, as ``adkit filter`` refuses it."""
    def tracker(
        self, t: float, q: Union[Sequence[float], _F64], channel: Union[str, int, None] = None
    ) -> Optional[_Estimate]:
        """One tracker sample q_eci_from_tracker [w, x, y, z]; at most
        ``MAX_WINDOWS_PER_CALL`` windows closed."""
    def direction(
        self,
        t: float,
        angles: Union[Sequence[float], _F64],
        ref_eci: Union[Sequence[float], _F64],
        channel: Union[str, int, None] = None,
    ) -> Optional[_Estimate]:
        """One Earth horizon or fine sun sensor sample: tangent angles
        [α, β] (rad) of the reference direction ref_eci (ECI)."""
    def initialise(
        self, t: float, q: Union[Sequence[float], _F64], bias: Optional[Sequence[float]] = None
    ) -> None:
        """Starts the filter at t from q_eci_from_body [w, x, y, z] (needed
        without star trackers)."""
    @property
    def direction_channels(self) -> List[str]: ...
    @property
    def discarded_samples(self) -> int: ...
    def advance(self, t: float) -> Optional[_Estimate]:
        """Closes the windows that end at or before t (at most
        ``MAX_WINDOWS_PER_CALL``; advance in steps)."""
    def run(
        self,
        gyro: npt.ArrayLike,
        tracker: npt.ArrayLike,
        channels: Optional[Iterable[Union[str, int]]] = None,
    ) -> FilterRun:
        """Replays N x 4 gyro and M x 5 tracker arrays (N, M >= 1) as
        ``adkit filter``. Each array is copied once (as large as the
        array); ``MemoryError`` when that copy cannot be allocated."""
    @property
    def attitude(self) -> _F64:
        """q_eci_from_body [w, x, y, z]."""
    @property
    def bias(self) -> _F64:
        """Gyro bias estimate, rad/s."""
    @property
    def covariance(self) -> _F64:
        """Error covariance of ``state_names``: 6 x 6 [δφ rad, δb rad/s],
        then the carried calibration states of ``[filter.estimate]``."""
    @property
    def state_names(self) -> List[str]:
        """The filter's states: ``attitude_x``..., ``gyro_bias_x``..., then
        the carried ones (``gyro_scale_factor_x``, ``tracker_bias_st1_x``...)."""
    def state(self, name: str) -> float:
        """The estimate of state ``name`` (``KeyError`` when unknown)."""
    @property
    def time(self) -> float: ...
    @property
    def initialised(self) -> bool: ...
    @property
    def rejected_samples(self) -> int: ...
    @property
    def channels(self) -> List[str]: ...
    @property
    def update_interval_s(self) -> float: ...

def keepout(scenario: Scenario) -> KeepoutResult:
    """The keep-out study (``adkit keepout --json``)."""

def covariance(scenario: Scenario) -> CovarianceResult:
    """The covariance analysis (``adkit covariance --json``)."""

def montecarlo(
    scenario: Scenario,
    runs: Optional[int] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
) -> MonteCarloResult:
    """The Monte Carlo check (``adkit montecarlo --json``)."""

def mission(scenario: Scenario) -> MissionResult:
    """The dated mission study (``adkit mission --json``)."""

def placement(scenario: Scenario, grid_deg: float = 10.0, top: int = 5) -> PlacementResult:
    """The placement search (``adkit placement --json``)."""

def report(
    scenario: Scenario,
    out_dir: _Path,
    force: bool = False,
    runs: Optional[int] = None,
) -> ReportResult:
    """The report folder (``adkit report --out DIR``), written atomically."""
