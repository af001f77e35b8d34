"""Type stubs of the extension module ``quadrs._quadrs`` (checked against the runtime
by python_tests/test_stubs.py)."""

from os import PathLike
from typing import (
    Any, Dict, Iterable, List, Literal, Mapping, NoReturn, Optional, Sequence, Tuple, Union,
    overload,
)

import numpy as np
from numpy.typing import ArrayLike, NDArray
from typing_extensions import final

__version__: str
__all__ = [
    "Andi",
    "BoundResult",
    "ConfigError",
    "EnvelopeResult",
    "DimensionError",
    "InternalError",
    "QuadrsError",
    "SizeLimitError",
    "SolverError",
    "Lqr",
    "Mpc",
    "Ndi",
    "Params",
    "SimResult",
    "WindUkf",
    "__version__",
    "available_controllers",
    "discretize",
    "dynamics",
    "envelope",
    "figure8",
    "linearize_hover",
    "observability_rank",
    "rk4_step",
    "simulate",
    "simulate_many",
    "ultimate_bound",
]

_F64 = NDArray[np.float64]

class QuadrsError(Exception):
    """Base class of every quadrs error."""

class ConfigError(QuadrsError, ValueError):
    """Bad input or setting (NaN/inf, out of range, unknown name or option, wrong type)."""

class DimensionError(ConfigError):
    """An array argument of the wrong shape."""

class SizeLimitError(ConfigError, MemoryError):
    """A size taken from the input (a log, a sweep, a worker count) over a stated limit,
    refused before anything is allocated."""

class SolverError(QuadrsError, RuntimeError):
    """A numerical computation failed on valid input (Riccati, Lyapunov, QP setup, ...)."""

class InternalError(QuadrsError, RuntimeError):
    """A Rust panic stopped at the boundary: a bug in quadrs, please report it."""
_Wind = Literal["none", "sine", "band", "noise"]

@final
class Params:
    """Physical parameters (SI), defaults = report Table 3.1; setters validate."""

    def __new__(
        cls,
        *,
        mass: Optional[float] = None,
        arm: Optional[float] = None,
        ix: Optional[float] = None,
        iy: Optional[float] = None,
        iz: Optional[float] = None,
        kf: Optional[float] = None,
        km: Optional[float] = None,
        drag: Optional[float] = None,
        g: Optional[float] = None,
    ) -> "Params": ...
    @property
    def mass(self) -> float:
        """Mass (kg)."""
    @mass.setter
    def mass(self, value: float) -> None: ...
    @property
    def arm(self) -> float:
        """Arm length (m)."""
    @arm.setter
    def arm(self, value: float) -> None: ...
    @property
    def ix(self) -> float:
        """Inertia about body x (kg m^2)."""
    @ix.setter
    def ix(self, value: float) -> None: ...
    @property
    def iy(self) -> float:
        """Inertia about body y (kg m^2)."""
    @iy.setter
    def iy(self, value: float) -> None: ...
    @property
    def iz(self) -> float:
        """Inertia about body z (kg m^2)."""
    @iz.setter
    def iz(self, value: float) -> None: ...
    @property
    def kf(self) -> float:
        """Thrust coefficient, f = kf w^2 (N s^2/rad^2)."""
    @kf.setter
    def kf(self, value: float) -> None: ...
    @property
    def km(self) -> float:
        """Drag-moment coefficient, tau = km w^2 (N m s^2/rad^2)."""
    @km.setter
    def km(self, value: float) -> None: ...
    @property
    def drag(self) -> float:
        """Linear translational drag (N s/m)."""
    @drag.setter
    def drag(self, value: float) -> None: ...
    @property
    def g(self) -> float:
        """Gravitational acceleration (m/s^2)."""
    @g.setter
    def g(self, value: float) -> None: ...
    @property
    def hover_thrust(self) -> float:
        """Per-rotor thrust at hover, m g / 4 (N)."""
    def to_dict(self) -> Dict[str, float]: ...
    def __eq__(self, other: object, /) -> bool: ...
    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]:
        """Pickle support: the nine fields (every protocol)."""
    @classmethod
    def _from_state(cls, state: Any) -> "Params": ...

@final
class SimResult:
    """Log of a closed-loop run, one row per control step."""

    @property
    def controller(self) -> str: ...
    @property
    def t(self) -> _F64:
        """(n,) time (s)."""
    @property
    def x(self) -> _F64:
        """(n, 12) true state."""
    @property
    def x_ref(self) -> _F64:
        """(n, 12) reference state (position, velocity, yaw)."""
    @property
    def u(self) -> _F64:
        """(n, 4) rotor thrusts produced over each period (N), u_cmd through the rotor lag."""
    @property
    def u_cmd(self) -> _F64:
        """(n, 4) rotor thrusts commanded after the actuator limits (N)."""
    @property
    def rpm(self) -> _F64:
        """(n, 4) rotor speeds (rpm)."""
    @property
    def wind(self) -> _F64:
        """(n, 3) true wind force (N)."""
    @property
    def wind_est(self) -> Optional[_F64]:
        """(n, 3) estimated wind force (N), None if the controller estimates none."""
    @property
    def saturated(self) -> NDArray[np.bool_]:
        """(n,) whether a rotor command was clamped."""
    @property
    def compute_time(self) -> _F64:
        """(n,) controller compute time per step (s)."""
    @property
    def mse(self) -> _F64:
        """(3,) per-axis mean-square position error (m^2)."""
    @property
    def metrics(self) -> Dict[str, Any]: ...
    @property
    def diverged(self) -> bool: ...
    @property
    def lost(self) -> Optional[Tuple[str, float]]:
        """(reason, t): why and when the supervision ended the run, or None."""
    def to_dict(self) -> Dict[str, Any]: ...
    def save_npz(self, path: Union[str, "PathLike[str]"]) -> None:
        """numpy.savez of every array; OSError if the path cannot be written."""
    def save_csv(self, path: Union[str, "PathLike[str]"]) -> None:
        """One CSV row per control step; OSError if the path cannot be written."""
    def __len__(self) -> int: ...
    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]:
        """Pickle support: every array bit for bit, the metrics and the outcome."""
    @classmethod
    def _from_state(cls, state: Any) -> "SimResult": ...

def dynamics(
    x: ArrayLike,
    u: ArrayLike,
    wind: Optional[ArrayLike] = None,
    params: Optional[Params] = None,
) -> _F64:
    """State derivative (12,) for state x (12,), thrusts u (4,) N, wind force (3,) N."""

def rk4_step(
    x: ArrayLike,
    u: ArrayLike,
    dt: float,
    wind: Optional[ArrayLike] = None,
    params: Optional[Params] = None,
) -> _F64:
    """One RK4 step of dt seconds (12,)."""

def figure8(
    t: float,
    amplitude: float = 20.0,
    omega: float = 0.3141592653589793,
    tau: float = 10.0,
) -> Tuple[_F64, _F64, _F64]:
    """(pos m, vel m/s, acc m/s^2) of the report's figure-8 at t (s)."""

def linearize_hover(params: Optional[Params] = None, yaw: float = 0.0) -> Tuple[_F64, _F64]:
    """Continuous-time (A (12,12), B (12,4)) at hover."""

def discretize(A: ArrayLike, B: ArrayLike, dt: float) -> Tuple[_F64, _F64]:
    """Zero-order hold at dt (s): (Ad, Bd)."""

def simulate(
    controller: str,
    duration: float = 100.0,
    wind: _Wind = "sine",
    seed: int = 0,
    control_rate: float = 50.0,
    **options: Any,
) -> SimResult:
    """Closed-loop run of `controller` on scenario S1 or a variant, GIL released.

    Scenario options: params, controller_params (Params), x0 (12,), plant_dt (s),
    t0 (s, start time of the reference and wind), motor_tau (s, rotor lag),
    monitor (bool: the supervision that ends a run when the vehicle is lost, default on),
    reference ("figure8" or a hover point (3,)), sensor_noise (None/bool/dict),
    noise_sigma (N), band_rms (3,) N, band_cutoff (Hz). Others go to the controller.
    """

@overload
def simulate_many(
    configs: Iterable[Mapping[str, Any]],
    workers: Optional[int] = None,
    *,
    client: Optional[Any] = None,
    progress: Optional[bool] = None,
    errors: Literal["raise"] = "raise",
    batch_size: Optional[int] = None,
) -> List[SimResult]: ...
@overload
def simulate_many(
    configs: Iterable[Mapping[str, Any]],
    workers: Optional[int] = None,
    *,
    client: Optional[Any] = None,
    progress: Optional[bool] = None,
    errors: Literal["raise", "return"] = "raise",
    batch_size: Optional[int] = None,
) -> List[Any]:
    """Run many simulate() configurations in parallel (at most 256 workers), results in
    order and identical to one-by-one simulate() calls (but the measured compute times);
    Ctrl-C cancels the remaining runs. SizeLimitError beyond 256 workers or 8 GiB
    for the whole call (logs, their numpy copies, 8 kB a run, and the controllers alive at
    once: an MPC takes 100 kB per horizon step).

    client: a dask.distributed.Client: the runs go to its workers as tasks of
        `batch_size` consecutive configurations (default: about 4 tasks per worker
        thread), `workers` threads each, gathered in order; the same results bit for bit
        (docs/sweeps.md). ImportError naming `pip install "quadrs[distributed]"` without
        Dask. A worker lost mid-sweep loses nothing (Dask reruns its tasks).
    progress: a progress bar on stderr (tqdm); None: when stderr is a terminal; no bar
        and no error without tqdm.
    errors: "raise" (a failing configuration raises its error, naming its index, after
        every run) or "return" (SimResults, with the exception object of each failing
        configuration in its place).
    batch_size: configurations per task with `client` (int >= 1); unused without one.
    """

def available_controllers() -> List[str]:
    """Controller names this build can run."""

def observability_rank(
    measurement: Literal["report", "full"], params: Optional[Params] = None
) -> int:
    """Observability rank (of 15) of the wind-augmented hover model for a measurement set."""

_Reference = Union[Literal["figure8"], Sequence[float], None]

@final
class Lqr:
    """Discrete LQR with saturation (report weights by default)."""

    def __new__(
        cls,
        dt: float = 0.02,
        reference: _Reference = "figure8",
        params: Optional[Params] = None,
        q: Optional[ArrayLike] = None,
        r: Optional[ArrayLike] = None,
    ) -> "Lqr": ...
    def control(self, x: ArrayLike, t: float) -> _F64:
        """Rotor thrusts (4,) N for the true state x (12,) at t (s)."""
    @property
    def gain(self) -> _F64:
        """K (4, 12)."""
    @property
    def cost_to_go(self) -> _F64:
        """DARE solution P (12, 12)."""
    def reset(self) -> None: ...
    @property
    def envelope(self) -> str:
        """not_run | inside | outside | lost: the last state against the tilt/rate limits."""
    def set_hover(self, position: ArrayLike) -> None:
        """Hold the point position (3,) m, yaw 0, from the next step on."""
    def set_reference(self, rows: ArrayLike) -> None:
        """Track rows (n, 7) [x y z vx vy vz yaw], one per control period (MPC: per stage)
        from the next step; fewer rows hold the last."""
    def __reduce__(self) -> NoReturn:
        """Not picklable: TypeError (it holds the state of its run; send its
        configuration instead)."""

@final
class Ndi:
    """Nonlinear dynamic inversion (report ch. 5) on the true state."""

    def __new__(
        cls,
        dt: float = 0.02,
        reference: _Reference = "figure8",
        params: Optional[Params] = None,
        **gains: Any,
    ) -> "Ndi": ...
    def control(self, x: ArrayLike, t: float) -> _F64:
        """Rotor thrusts (4,) N for the true state x (12,) at t (s)."""
    def reset(self) -> None: ...
    @property
    def envelope(self) -> str:
        """not_run | inside | outside | lost: the last state against the tilt/rate limits."""
    def set_hover(self, position: ArrayLike) -> None:
        """Hold the point position (3,) m, yaw 0, from the next step on."""
    def set_reference(self, rows: ArrayLike) -> None:
        """Track rows (n, 7) [x y z vx vy vz yaw], one per control period (MPC: per stage)
        from the next step; fewer rows hold the last."""
    def __reduce__(self) -> NoReturn:
        """Not picklable: TypeError (it holds the state of its run; send its
        configuration instead)."""

@final
class Andi:
    """Adaptive NDI: NDI on the wind UKF's estimates with wind compensation.

    ``**gains`` takes the Ndi options (ANDI's own defaults: slower x/y outer loop)
    plus ``wind_model`` ("integrated": the wind rate estimated, the default;
    "random_walk": report eq. 6.17)."""

    def __new__(
        cls,
        dt: float = 0.02,
        reference: _Reference = "figure8",
        params: Optional[Params] = None,
        measurement: Literal["full", "report"] = "full",
        wind_compensation: bool = True,
        **gains: Any,
    ) -> "Andi": ...
    def control(self, y: ArrayLike, t: float, last_input: Optional[ArrayLike] = None) -> _F64:
        """Rotor thrusts (4,) N from the measurement y (12,) at t (s)."""
    @property
    def wind_estimate(self) -> _F64:
        """Estimated wind force (3,) N."""
    @property
    def state_estimate(self) -> _F64:
        """Estimated state (12,)."""
    def reset(self) -> None: ...
    @property
    def envelope(self) -> str:
        """not_run | inside | outside | lost: the last state against the tilt/rate limits."""
    def set_hover(self, position: ArrayLike) -> None:
        """Hold the point position (3,) m, yaw 0, from the next step on."""
    def set_reference(self, rows: ArrayLike) -> None:
        """Track rows (n, 7) [x y z vx vy vz yaw], one per control period (MPC: per stage)
        from the next step; fewer rows hold the last."""
    def __reduce__(self) -> NoReturn:
        """Not picklable: TypeError (it holds the state of its run; send its
        configuration instead)."""

@final
class Mpc:
    """Constrained linear MPC on Clarabel, QP built once, updated in place."""

    def __new__(
        cls,
        horizon: int = 50,
        dt: float = 0.02,
        state_constraints: bool = True,
        reference: _Reference = "figure8",
        params: Optional[Params] = None,
        **options: Any,
    ) -> "Mpc": ...
    def control(
        self,
        x: ArrayLike,
        t: float,
        measurement: Optional[ArrayLike] = None,
        last_input: Optional[ArrayLike] = None,
    ) -> _F64:
        """Rotor thrusts (4,) N for the true state x (12,) at t (s); GIL released. With
        offset_free=True the wind UKF is fed `measurement` (12,; default x) and
        `last_input` (4,) N (default: the last command). A long step (horizon x iteration
        limits beyond the defaults at N = 200) runs on a worker thread and stops on
        Ctrl-C."""
    @property
    def disturbance(self) -> _F64:
        """(3,) N force held over the prediction (the UKF's estimate when offset-free)."""
    @property
    def last_solve_time(self) -> float:
        """Wall time of the last QP solve (s)."""
    @property
    def last_status(self) -> str:
        """not_run | solved | fallback_shifted | fallback_lqr | deadline | work_budget."""
    @property
    def status_counts(self) -> Dict[str, int]:
        """Steps per status (solved, fallback_shifted, fallback_lqr, deadline, work_budget:
        they add up to the steps taken) and failed solves by cause."""
    @property
    def path_counts(self) -> Dict[str, int]:
        """Steps answered per path: unconstrained, active_set, interior_point (the fast
        path's tiers; interior_point only with ipm_max_iter > 0), clarabel (these four add
        up to the steps that reached a solver), and active_set_from_admm (the active_set
        steps whose guess came from the ADMM predictor)."""
    @property
    def last_path(self) -> str:
        """none | unconstrained | active_set | interior_point | clarabel."""
    @property
    def last_fast_outcome(self) -> Optional[Dict[str, Union[str, int]]]:
        """The fast path's last answer: {"outcome": "unconstrained"}, {"outcome":
        "active_set", "corrections", "active", "admm_iterations"}, {"outcome":
        "interior_point", "iterations", "active", "polished"}, or {"outcome": "declined",
        "reason"};
        None before the first step or with the fast path off."""
    @property
    def horizon(self) -> int: ...
    def reset(self) -> None: ...
    @property
    def envelope(self) -> str:
        """not_run | inside | outside | lost: the last state against the tilt/rate limits."""
    def set_hover(self, position: ArrayLike) -> None:
        """Hold the point position (3,) m, yaw 0, from the next step on."""
    def set_reference(self, rows: ArrayLike) -> None:
        """Track rows (n, 7) [x y z vx vy vz yaw], one per control period (MPC: per stage)
        from the next step; fewer rows hold the last."""
    def __reduce__(self) -> NoReturn:
        """Not picklable: TypeError (it holds the state of its run; send its
        configuration instead)."""

@final
class WindUkf:
    """15-state UKF: quadrotor state plus wind force (report eq. 6.17)."""

    def __new__(
        cls,
        dt: float = 0.02,
        measurement: Literal["full", "report"] = "full",
        params: Optional[Params] = None,
        x0: Optional[ArrayLike] = None,
    ) -> "WindUkf": ...
    def predict(self, u: ArrayLike, dt: Optional[float] = None) -> None:
        """Propagate with thrusts u (4,) N over dt (s, default the filter period)."""
    def update(self, y: ArrayLike) -> None:
        """Correct with the measurement y (12,)."""
    @property
    def state(self) -> _F64:
        """(15,) state then wind force (N)."""
    @property
    def covariance(self) -> _F64:
        """(15, 15)."""
    @property
    def wind(self) -> _F64:
        """(3,) N."""
    def __reduce__(self) -> NoReturn:
        """Not picklable: TypeError (it holds the state of its run; send its
        configuration instead)."""

@final
class BoundResult:
    """Ultimate-bound sweep result, one entry per sigma."""

    @property
    def sigma(self) -> _F64:
        """(k,) noise sigma (N)."""
    @property
    def bound(self) -> _F64:
        """(k,) supremum of V after the transient."""
    @property
    def mean_v(self) -> _F64:
        """(k,) mean of V after the transient."""
    @property
    def predicted(self) -> _F64:
        """(k,) linear-theory trace(P S)."""
    @property
    def p(self) -> _F64:
        """(12, 12) Lyapunov matrix."""
    @property
    def a_cl(self) -> _F64:
        """(12, 12) sampled closed-loop matrix."""
    @property
    def controller(self) -> str: ...
    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]:
        """Pickle support: every array bit for bit."""
    @classmethod
    def _from_state(cls, state: Any) -> "BoundResult": ...

def ultimate_bound(
    controller: str,
    sigmas: ArrayLike,
    duration: float = 60.0,
    seed: int = 0,
    hover: Optional[ArrayLike] = None,
    settle: float = 5.0,
    *,
    workers: Optional[int] = None,
    client: Optional[Any] = None,
    progress: Optional[bool] = None,
    batch_size: Optional[int] = None,
    **options: Any,
) -> BoundResult:
    """Ultimate-bound sweep over sigmas (N); GIL released, Ctrl-C stops it. Every other
    keyword is a controller option, as in simulate (horizon, state_constraints, fast_path
    for the MPC, measurement "full" | "report" for ANDI, ...).

    workers: threads running the sigmas (default: one per core; at most 256); the result
        does not depend on it. client, progress, batch_size: as in simulate_many (tasks
        of `batch_size` consecutive sigmas; the same result bit for bit).
    """

@final
class EnvelopeResult:
    """Envelope study result, one entry per start (random first, then the corners)."""

    @property
    def controller(self) -> str: ...
    @property
    def kind(self) -> List[str]:
        """random | far_with_gust | far_against_gust | below | above_falling | climbing |
        tumbling | tumbling_mixed | yawed."""
    @property
    def t0(self) -> _F64:
        """(n,) start time (s)."""
    @property
    def x0(self) -> _F64:
        """(n, 12) initial state."""
    @property
    def offset(self) -> _F64:
        """(n, 3) position offset from the reference at t0 (m)."""
    @property
    def recovered(self) -> NDArray[np.bool_]: ...
    @property
    def excluded(self) -> NDArray[np.bool_]: ...
    @property
    def failure(self) -> List[Optional[str]]: ...
    @property
    def recovery_time(self) -> List[Optional[float]]: ...
    @property
    def peak_tilt(self) -> _F64: ...
    @property
    def late_tilt(self) -> _F64: ...
    @property
    def final_error(self) -> _F64: ...
    @property
    def rate(self) -> float:
        """Recovered share of the starts not excluded."""
    @property
    def summary(self) -> Dict[str, Dict[str, Union[int, float]]]: ...
    def __len__(self) -> int: ...
    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]:
        """Pickle support: every array and list as it is."""
    @classmethod
    def _from_state(cls, state: Any) -> "EnvelopeResult": ...

def envelope(
    controller: str,
    reference: Union[Literal["hover", "figure8"], Sequence[float], None] = None,
    starts: int = 1000,
    corners: bool = True,
    seed: int = 0,
    duration: float = 25.0,
    motor_tau: float = 0.0,
    workers: Optional[int] = None,
    *,
    client: Optional[Any] = None,
    progress: Optional[bool] = None,
    batch_size: Optional[int] = None,
    **options: Any,
) -> EnvelopeResult:
    """Flight-envelope study (docs/envelope.md): seeded hard starts plus named corners, each
    judged against the controller's nominal run; GIL released, Ctrl-C stops it.

    client, progress, batch_size: as in simulate_many (tasks of `batch_size` consecutive
    starts, `workers` threads each; the same result bit for bit).
    """
