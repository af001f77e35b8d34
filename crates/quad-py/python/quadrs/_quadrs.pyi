"""Type stubs of the extension module ``quadrs._quadrs`` (checked against the runtime
by python_tests/test_stubs.py)."""

from os import PathLike
from typing import Any, Dict, List, Literal, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray
from typing_extensions import final

__version__: str
__all__ = [
    "Params",
    "SimResult",
    "__version__",
    "available_controllers",
    "discretize",
    "dynamics",
    "figure8",
    "linearize_hover",
    "rk4_step",
    "simulate",
    "simulate_many",
]

_F64 = NDArray[np.float64]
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
        """(n, 4) applied rotor thrusts (N)."""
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
    def to_dict(self) -> Dict[str, Any]: ...
    def save_npz(self, path: Union[str, "PathLike[str]"]) -> None: ...
    def save_csv(self, path: Union[str, "PathLike[str]"]) -> None: ...
    def __len__(self) -> int: ...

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
    reference ("figure8" or a hover point (3,)), sensor_noise (None/bool/dict),
    noise_sigma (N), band_rms (3,) N, band_cutoff (Hz). Others go to the controller.
    """

def simulate_many(
    configs: Sequence[Mapping[str, Any]], workers: Optional[int] = None
) -> List[SimResult]:
    """Run many simulate() configurations in parallel, results in order."""

def available_controllers() -> List[str]:
    """Controller names this build can run."""
