"""Figures of a closed-loop run (matplotlib), the report's figure set.

Every ``plot_*`` function takes a ``quadrs.simulate`` result (``plot_ultimate_bound``
takes a ``quadrs.ultimate_bound`` result) and returns the ``matplotlib.figure.Figure``;
none calls ``show()``. Save with ``fig.savefig(path)``.

Figures are built with ``matplotlib.figure.Figure`` directly (no pyplot state), so
they work headless and in threads.
"""

from __future__ import annotations

import math
from typing import Any, Optional

import numpy as np

__all__ = [
    "plot_tracking",
    "plot_velocities",
    "plot_trajectory_3d",
    "plot_rpm",
    "plot_wind",
    "plot_solve_time",
    "plot_ultimate_bound",
]


def _figure(nrows: int, ncols: int = 1, **kw: Any):
    from matplotlib.figure import Figure

    fig = Figure(figsize=kw.pop("figsize", (9, 2.4 * nrows)), layout="constrained")
    axes = fig.subplots(nrows, ncols, sharex=kw.pop("sharex", True), squeeze=False)
    return fig, axes[:, 0] if ncols == 1 else axes


def _title(fig, result, what: str) -> None:
    fig.suptitle(f"{result.controller}: {what}")


def plot_tracking(result) -> Any:
    """Position (m) and Euler angles (deg) against the reference."""
    fig, ax = _figure(6)
    t, x, xr = result.t, result.x, result.x_ref
    for i, name in enumerate(["x", "y", "z"]):
        ax[i].plot(t, xr[:, i], "k--", lw=1, label="reference")
        ax[i].plot(t, x[:, i], lw=1.2, label=result.controller)
        ax[i].set_ylabel(f"{name} (m)")
    for i, name in enumerate(["roll", "pitch", "yaw"]):
        ax[3 + i].plot(t, np.degrees(x[:, 6 + i]), lw=1.2)
        if i == 2:
            ax[3 + i].plot(t, np.degrees(xr[:, 8]), "k--", lw=1)
        ax[3 + i].set_ylabel(f"{name} (deg)")
    ax[0].legend(loc="upper right")
    ax[-1].set_xlabel("t (s)")
    _title(fig, result, "position and attitude tracking")
    return fig


def plot_velocities(result) -> Any:
    """Velocities (m/s) against the reference, Euler rates (deg/s)."""
    fig, ax = _figure(6)
    t, x, xr = result.t, result.x, result.x_ref
    for i, name in enumerate(["vx", "vy", "vz"]):
        ax[i].plot(t, xr[:, 3 + i], "k--", lw=1, label="reference")
        ax[i].plot(t, x[:, 3 + i], lw=1.2, label=result.controller)
        ax[i].set_ylabel(f"{name} (m/s)")
    ax[2].axhline(1.5, color="r", lw=0.8, ls=":")
    ax[2].axhline(-1.5, color="r", lw=0.8, ls=":")
    for i, name in enumerate(["roll rate", "pitch rate", "yaw rate"]):
        ax[3 + i].plot(t, np.degrees(x[:, 9 + i]), lw=1.2)
        ax[3 + i].set_ylabel(f"{name}\n(deg/s)")
    ax[0].legend(loc="upper right")
    ax[-1].set_xlabel("t (s)")
    _title(fig, result, "velocities and rates")
    return fig


def plot_trajectory_3d(result) -> Any:
    """The 3-D path with the reference."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 6), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    x, xr = result.x, result.x_ref
    ax.plot(xr[:, 0], xr[:, 1], xr[:, 2], "k--", lw=1, label="reference")
    ax.plot(x[:, 0], x[:, 1], x[:, 2], lw=1.2, label=result.controller)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend()
    _title(fig, result, "trajectory")
    return fig


def plot_rpm(result, params: Optional[Any] = None) -> Any:
    """Rotor speeds (rpm) with the actuator limits (0.25x and 1.75x hover speed)."""
    import quadrs

    p = params if params is not None else quadrs.Params()
    hover_rpm = math.sqrt(p.hover_thrust / p.kf) * 60 / (2 * math.pi)
    fig, ax = _figure(1, figsize=(9, 3.5))
    for i in range(4):
        ax[0].plot(result.t, result.rpm[:, i], lw=1, label=f"rotor {i + 1}")
    for r, lab in ((0.25, "limits"), (1.75, None)):
        ax[0].axhline(r * hover_rpm, color="r", ls=":", lw=1, label=lab)
    ax[0].set_ylabel("rotor speed (rpm)")
    ax[0].set_xlabel("t (s)")
    ax[0].legend(loc="upper right", ncol=5)
    _title(fig, result, "rotor speeds")
    return fig


def plot_wind(result) -> Any:
    """Wind-force estimate against the true wind (N); needs an estimating controller."""
    if result.wind_est is None:
        raise ValueError(f"controller '{result.controller}' estimates no wind (wind_est is None)")
    fig, ax = _figure(3)
    for i, name in enumerate(["Fx", "Fy", "Fz"]):
        ax[i].plot(result.t, result.wind[:, i], "k--", lw=1, label="true")
        ax[i].plot(result.t, result.wind_est[:, i], lw=1.2, label="estimate")
        ax[i].set_ylabel(f"{name} (N)")
    ax[0].legend(loc="upper right")
    ax[-1].set_xlabel("t (s)")
    _title(fig, result, "wind force estimate")
    return fig


def plot_solve_time(result, deadline: float = 0.02) -> Any:
    """Controller compute time per step (ms) with the control-period deadline."""
    fig, ax = _figure(1, figsize=(9, 3.5))
    ms = 1e3 * result.compute_time
    ax[0].plot(result.t, ms, lw=0.8, label="compute time")
    ax[0].axhline(1e3 * deadline, color="r", ls="--", lw=1, label=f"deadline {1e3 * deadline:g} ms")
    ax[0].axhline(float(np.median(ms)), color="k", ls=":", lw=1, label=f"median {np.median(ms):.3g} ms")
    ax[0].set_yscale("log")
    ax[0].set_ylabel("time per step (ms)")
    ax[0].set_xlabel("t (s)")
    ax[0].legend(loc="upper right")
    _title(fig, result, "controller compute time")
    return fig


def plot_ultimate_bound(bound) -> Any:
    """Ultimate bound sup V and mean V against sigma, with the linear prediction trace(P S)."""
    fig, ax = _figure(1, figsize=(6.5, 4.5), sharex=False)
    s = np.asarray(bound.sigma)
    ax[0].loglog(s, bound.bound, "o-", label="sup V (ultimate bound)")
    ax[0].loglog(s, bound.mean_v, "s-", label="mean V (simulated)")
    ax[0].loglog(s, bound.predicted, "k--", label="trace(P S) (linear theory)")
    ax[0].set_xlabel("force noise sigma (N)")
    ax[0].set_ylabel("V(e) = e^T P e")
    ax[0].legend()
    fig.suptitle(f"{bound.controller}: ultimate bound")
    return fig
