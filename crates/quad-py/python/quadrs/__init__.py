"""quadrs: real-time quadrotor control in Rust, from Python.

The model of the report (12 states, rotor thrusts as inputs, SI units, z up):

    x = [x y z vx vy vz phi theta psi phidot thetadot psidot]
    u = [f1 f2 f3 f4]   (rotor thrusts, N)

Model functions (``dynamics``, ``rk4_step``, ``figure8``, ``linearize_hover``,
``discretize``) take and return float64 numpy arrays; closed-loop runs
(``simulate``, ``simulate_many``) run in Rust with the GIL released. Controllers
(``Lqr``, ``Ndi``, ``Andi``, ``Mpc``) and the wind filter (``WindUkf``) can also be
stepped from a Python loop. Plots live in
``quadrs.plot`` (needs matplotlib; imported on first use).

Errors form one tree (every class is importable from ``quadrs``)::

    QuadrsError(Exception)
    +-- ConfigError(QuadrsError, ValueError)        bad input or setting
    |   +-- DimensionError(ConfigError)             an array of the wrong shape
    |   +-- SizeLimitError(ConfigError, MemoryError)  a size over a stated limit
    +-- SolverError(QuadrsError, RuntimeError)      a numerical failure on valid input
    +-- InternalError(QuadrsError, RuntimeError)    a Rust panic stopped at the boundary

Long calls (``simulate``, ``simulate_many``, ``ultimate_bound``, building an ``Mpc``,
a long ``Mpc.control`` step, ``SimResult.save_csv``) run with the GIL released and stop
on Ctrl-C with ``KeyboardInterrupt``. The sweeps (``simulate_many``, ``envelope``,
``ultimate_bound``) also run on a Dask cluster (``client=``, the ``distributed`` extra;
docs/sweeps.md), show a progress bar (``progress=``, tqdm) and, for ``simulate_many``,
return failures in place (``errors="return"``); their results and ``Params`` pickle. Sizes taken from the input are checked against
stated limits (README, "Errors and interrupts") before anything is allocated.
"""

from typing import Any, List

from ._quadrs import (
    Andi,
    BoundResult,
    ConfigError,
    EnvelopeResult,
    DimensionError,
    InternalError,
    QuadrsError,
    SizeLimitError,
    SolverError,
    Lqr,
    Mpc,
    Ndi,
    Params,
    SimResult,
    WindUkf,
    __version__,
    available_controllers,
    discretize,
    dynamics,
    envelope,
    figure8,
    linearize_hover,
    observability_rank,
    rk4_step,
    simulate,
    simulate_many,
    ultimate_bound,
)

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


def __getattr__(name: str) -> Any:
    """``quadrs.plot`` on first use (PEP 562): matplotlib stays an optional dependency."""
    if name == "plot":
        import importlib

        return importlib.import_module(".plot", __name__)
    raise AttributeError(f"module 'quadrs' has no attribute {name!r}")


def _have_matplotlib() -> bool:
    import importlib.util
    import sys

    if "matplotlib" in sys.modules:
        return sys.modules["matplotlib"] is not None
    try:
        return importlib.util.find_spec("matplotlib") is not None
    except (ImportError, ValueError):
        return False


def __dir__() -> List[str]:
    """The module's names, and ``plot`` when matplotlib can be imported: what ``dir()``
    lists must be gettable (``inspect.getmembers``, ``help()``)."""
    return sorted(list(globals()) + (["plot"] if _have_matplotlib() else []))
