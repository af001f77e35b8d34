"""quadrs: real-time quadrotor control in Rust, from Python.

The model of the report (12 states, rotor thrusts as inputs, SI units, z up):

    x = [x y z vx vy vz phi theta psi phidot thetadot psidot]
    u = [f1 f2 f3 f4]   (rotor thrusts, N)

Model functions (``dynamics``, ``rk4_step``, ``figure8``, ``linearize_hover``,
``discretize``) take and return float64 numpy arrays; closed-loop runs
(``simulate``, ``simulate_many``) run in Rust with the GIL released. Controllers
(``Lqr``, ``Ndi``, ``Andi``, ``Mpc``) and the wind filter (``WindUkf``) can also be
stepped from a Python loop. Plots live in
``quadrs.plot`` (needs matplotlib). Bad input raises ``ValueError`` naming the
argument.
"""

from ._quadrs import (
    Andi,
    BoundResult,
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
    "figure8",
    "linearize_hover",
    "observability_rank",
    "rk4_step",
    "simulate",
    "simulate_many",
    "ultimate_bound",
]
