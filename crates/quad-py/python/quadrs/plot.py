"""Figures of quadrs runs (matplotlib), the report's figure set for any result.

Every function here takes a run result as its first argument and returns a
:class:`matplotlib.figure.Figure`; none calls ``show()`` and none touches
pyplot's global state, so they work under any backend, including ``Agg`` on a
headless machine. Save with ``fig.savefig("name.png")``.

A *run result* is anything with the attributes of :class:`quadrs.SimResult`
(duck-typed), or a mapping with the same keys (e.g. ``result.to_dict()`` or a
loaded ``.npz``), one row per control step:

=================  ========  ===============================================
name               shape     meaning (unit)
=================  ========  ===============================================
``t``              (n,)      time (s)
``x``              (n, 12)   state [x y z vx vy vz phi theta psi p q r]
                             (m, m/s, rad, rad/s; z up, Euler angles ZYX)
``x_ref``          (n, 12)   reference, same layout
``rpm``            (n, 4)    rotor speeds (rev/min)
``wind``           (n, 3)    true wind force (N)
``wind_est``       (n, 3)    estimated wind force (N), or None
``compute_time``   (n,)      controller compute time per step (s)
``controller``     str       optional, used in titles
=================  ========  ===============================================

Each function reads only the arrays it plots. Bad input (missing array, wrong
shape, NaN or inf, non-positive values on a log axis) raises ``ValueError``
naming the array.

The ultimate-bound plot takes the result of ``quadrs.ultimate_bound`` instead
(arrays ``sigma``, ``bound``, ``mean_v``, ``predicted``), or a mapping from a
label to such results to overlay several controllers; the envelope plot the result of
``quadrs.envelope`` (``offset`` (n, 3), ``recovered``, ``excluded``, ``kind``).
"""

from __future__ import annotations

import math
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple

import numpy as np

try:
    from matplotlib.figure import Figure
except ImportError as e:  # pragma: no cover - exercised only without matplotlib
    raise ImportError(
        "quadrs.plot needs matplotlib: pip install matplotlib (or the 'plot' extra of quadrs)"
    ) from e

__all__ = [
    "plot_tracking",
    "plot_velocities",
    "plot_trajectory_3d",
    "plot_rpm",
    "plot_wind",
    "plot_solve_time",
    "plot_ultimate_bound",
    "plot_envelope",
]  # plus the helper hover_rpm()

# Report Table 3.1 (also quadrs.Params() defaults).
_MASS = 0.468  # kg
_G = 9.81  # m/s^2
_KF = 2.98e-3  # N s^2 / rad^2

_AXES = ("x", "y", "z")
_POS_LABELS = ("x (m)", "y (m)", "z (m)")
_ANG_LABELS = ("phi (rad)", "theta (rad)", "psi (rad)")
_VEL_LABELS = ("vx (m/s)", "vy (m/s)", "vz (m/s)")
_RATE_LABELS = ("phi dot (rad/s)", "theta dot (rad/s)", "psi dot (rad/s)")
_REF_STYLE = {"color": "tab:red", "linestyle": "--", "linewidth": 1.0}
_RUN_STYLE = {"color": "tab:blue", "linewidth": 1.2}


# --------------------------------------------------------------------- input --


def _field(result: Any, name: str, required: bool = True) -> Any:
    """`result.name` or `result[name]`; None if absent and not required."""
    if isinstance(result, Mapping):
        value = result.get(name)
    else:
        value = getattr(result, name, None)
    if value is None and required:
        kind = type(result).__name__
        raise ValueError(f"the result ({kind}) has no `{name}` array")
    return value


def _array(
    result: Any,
    name: str,
    cols: Optional[int],
    n: Optional[int] = None,
    required: bool = True,
) -> Optional[np.ndarray]:
    """Fetch `name` as a finite float64 array of shape (n,) or (n, cols)."""
    value = _field(result, name, required)
    if value is None:
        return None
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"`{name}` is not a numeric array: {e}") from None
    want = "(n,)" if cols is None else f"(n, {cols})"
    if (cols is None and a.ndim != 1) or (cols is not None and (a.ndim != 2 or a.shape[1] != cols)):
        raise ValueError(f"`{name}` must have shape {want}, got {a.shape}")
    if a.shape[0] == 0:
        raise ValueError(f"`{name}` is empty")
    if n is not None and a.shape[0] != n:
        raise ValueError(f"`{name}` has {a.shape[0]} rows but `t` has {n}")
    bad = ~np.isfinite(a)
    if bad.any():
        row = int(np.argwhere(bad)[0][0])
        raise ValueError(f"`{name}` contains NaN or inf (first at row {row})")
    return a


def _time(result: Any) -> np.ndarray:
    t = _array(result, "t", None)
    assert t is not None
    if t.shape[0] > 1 and np.any(np.diff(t) < 0):
        raise ValueError("`t` must be non-decreasing")
    return t


def _name(result: Any) -> str:
    c = _field(result, "controller", required=False)
    if isinstance(c, np.ndarray) and c.ndim == 0:  # from an .npz
        c = c.item()
    return str(c) if isinstance(c, str) and c else ""


def _title(result: Any, what: str, title: Optional[str]) -> str:
    if title is not None:
        return title
    name = _name(result)
    return f"{name.upper()}: {what}" if name else what


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"`{name}` must be finite and > 0, got {value!r}")
    return v


# -------------------------------------------------------------- time series --


def _panels(
    t: np.ndarray,
    x: np.ndarray,
    ref: np.ndarray,
    cols: Sequence[int],
    labels: Sequence[str],
    suptitle: str,
    hlines: Optional[Dict[int, Tuple[float, ...]]] = None,
) -> Figure:
    """3 x 2 grid: left column cols[0:3], right column cols[3:6], run vs reference."""
    fig = Figure(figsize=(11.0, 7.5), layout="constrained")
    axs = fig.subplots(3, 2, sharex=True)
    for k, (c, label) in enumerate(zip(cols, labels)):
        ax = axs[k % 3][k // 3]
        ax.plot(t, x[:, c], label="quadrotor", **_RUN_STYLE)
        ax.plot(t, ref[:, c], label="reference", **_REF_STYLE)
        for level in (hlines or {}).get(c, ()):
            ax.axhline(level, color="black", linestyle=":", linewidth=1.0)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    for ax in axs[-1]:
        ax.set_xlabel("t (s)")
    axs[0][0].legend(loc="upper right", fontsize="small")
    fig.suptitle(suptitle)
    return fig


def plot_tracking(result: Any, *, title: Optional[str] = None) -> Figure:
    """Position and attitude against the reference (report Figs. 4.1, 5.1, 6.2).

    Left column: x, y, z (m); right column: roll phi, pitch theta, yaw psi (rad),
    each over time t (s), with the reference dashed.

    Args:
        result: a run result (``t``, ``x``, ``x_ref``).
        title: figure title; default names the controller.

    Returns:
        The figure (3 x 2 axes).

    Raises:
        ValueError: missing arrays, wrong shapes, NaN or inf.
    """
    t = _time(result)
    x = _array(result, "x", 12, len(t))
    ref = _array(result, "x_ref", 12, len(t))
    return _panels(
        t, x, ref, (0, 1, 2, 6, 7, 8), _POS_LABELS + _ANG_LABELS,
        _title(result, "position and attitude tracking", title),
    )


def plot_velocities(
    result: Any, *, title: Optional[str] = None, vz_limit: Optional[float] = None
) -> Figure:
    """Velocities and Euler-angle rates against the reference (Figs. 4.2, 4.6, 5.2, 6.3).

    Left column: vx, vy, vz (m/s); right column: phi dot, theta dot, psi dot
    (rad/s), over time t (s), reference dashed.

    Args:
        result: a run result (``t``, ``x``, ``x_ref``).
        title: figure title; default names the controller.
        vz_limit: if given (m/s, > 0), dotted lines at +-vz_limit on the vz axis
            (the MPC state constraint, report eq. 4.27-4.28: 1.5 m/s).

    Returns:
        The figure (3 x 2 axes).

    Raises:
        ValueError: missing arrays, wrong shapes, NaN or inf, bad ``vz_limit``.
    """
    t = _time(result)
    x = _array(result, "x", 12, len(t))
    ref = _array(result, "x_ref", 12, len(t))
    lines = None
    if vz_limit is not None:
        v = _positive("vz_limit", vz_limit)
        lines = {5: (-v, v)}
    return _panels(
        t, x, ref, (3, 4, 5, 9, 10, 11), _VEL_LABELS + _RATE_LABELS,
        _title(result, "velocities and angular rates", title), lines,
    )


def plot_trajectory_3d(result: Any, *, title: Optional[str] = None) -> Figure:
    """The 3-D path flown with the reference path (report Figs. 4.3, 5.3, 6.4).

    Axes x, y, z in m (z up); the start is marked with a dot.

    Args:
        result: a run result (``t``, ``x``, ``x_ref``).
        title: figure title; default names the controller.

    Returns:
        The figure (one 3-D axes).

    Raises:
        ValueError: missing arrays, wrong shapes, NaN or inf.
    """
    t = _time(result)
    x = _array(result, "x", 12, len(t))
    ref = _array(result, "x_ref", 12, len(t))
    fig = Figure(figsize=(8.0, 7.0), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], label="reference", **_REF_STYLE)
    ax.plot(x[:, 0], x[:, 1], x[:, 2], label="quadrotor", **_RUN_STYLE)
    ax.scatter([x[0, 0]], [x[0, 1]], [x[0, 2]], color="black", s=20, label="start")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(loc="upper left", fontsize="small")
    ax.set_title(_title(result, "3-D trajectory", title))
    return fig


def hover_rpm(mass: float = _MASS, g: float = _G, kf: float = _KF) -> float:
    """Rotor speed at hover (rev/min): w = sqrt(m g / (4 kf)) rad/s, times 60 / (2 pi).

    Args:
        mass: vehicle mass (kg), default 0.468 (report Table 3.1).
        g: gravitational acceleration (m/s^2), default 9.81.
        kf: thrust coefficient, f = kf w^2 (N s^2/rad^2), default 2.98e-3.

    Raises:
        ValueError: a non-finite or non-positive argument.
    """
    m = _positive("mass", mass)
    gg = _positive("g", g)
    k = _positive("kf", kf)
    return math.sqrt(m * gg / (4.0 * k)) * 60.0 / (2.0 * math.pi)


def plot_rpm(
    result: Any,
    *,
    title: Optional[str] = None,
    params: Any = None,
    limits: Tuple[float, float] = (0.25, 1.75),
) -> Figure:
    """Rotor speeds (rev/min) over time with the actuator limits (Figs. 4.4, 4.9, 5.4, 6.5).

    The limits are drawn at ``limits[0]`` and ``limits[1]`` times the hover rotor
    speed (the report's eq. 4.29: 0.25 x and 1.75 x), and the hover speed dotted.

    Args:
        result: a run result (``t``, ``rpm``).
        title: figure title; default names the controller.
        params: object with ``mass`` (kg), ``g`` (m/s^2) and ``kf`` (N s^2/rad^2)
            attributes (e.g. ``quadrs.Params()``) for the hover speed; default the
            report's Table 3.1 values.
        limits: (lower, upper) rotor-speed limits as ratios of the hover speed (-),
            0 <= lower < upper.

    Returns:
        The figure (one axes).

    Raises:
        ValueError: missing arrays, wrong shapes, NaN or inf, bad ``limits``/``params``.
    """
    t = _time(result)
    rpm = _array(result, "rpm", 4, len(t))
    try:
        lo, hi = (float(v) for v in limits)
    except (TypeError, ValueError):
        raise ValueError(f"`limits` must be two numbers (lower, upper), got {limits!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo < hi):
        raise ValueError(f"`limits` must satisfy 0 <= lower < upper, got {limits!r}")
    if params is None:
        w0 = hover_rpm()
    else:
        try:
            w0 = hover_rpm(params.mass, params.g, params.kf)
        except AttributeError:
            raise ValueError("`params` must have `mass`, `g` and `kf` attributes") from None
    fig = Figure(figsize=(10.0, 5.0), layout="constrained")
    ax = fig.subplots()
    for i in range(4):
        ax.plot(t, rpm[:, i], linewidth=1.0, label=f"rotor {i + 1}")
    ax.axhline(hi * w0, color="black", linestyle="--", linewidth=1.0,
               label=f"limits ({lo:g} x, {hi:g} x hover)")
    ax.axhline(lo * w0, color="black", linestyle="--", linewidth=1.0)
    ax.axhline(w0, color="gray", linestyle=":", linewidth=1.0, label=f"hover ({w0:.0f} rpm)")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("rotor speed (rpm)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize="small", ncol=6)
    ax.set_title(_title(result, "rotor speeds", title))
    return fig


def plot_wind(result: Any, *, title: Optional[str] = None) -> Figure:
    """Estimated against true wind force per axis (report Fig. 6.6).

    Three stacked axes: F_x, F_y, F_z (N) over t (s); the title gives the RMS
    estimation error per axis (N) over the whole run (also when ``title`` is given).

    Args:
        result: a run result (``t``, ``wind``, ``wind_est``).
        title: figure title; default names the controller.

    Returns:
        The figure (3 axes).

    Raises:
        ValueError: the result has no wind estimate (``wind_est`` is None: only
            estimating controllers such as ``"andi"`` have one), wrong shapes,
            NaN or inf.
    """
    t = _time(result)
    wind = _array(result, "wind", 3, len(t))
    if _field(result, "wind_est", required=False) is None:
        name = _name(result) or "this controller"
        raise ValueError(
            f"the result has no wind estimate (`wind_est` is None): {name} estimates "
            "no wind; use an estimating controller such as 'andi'"
        )
    est = _array(result, "wind_est", 3, len(t))
    rms = np.sqrt(np.mean((est - wind) ** 2, axis=0))
    fig = Figure(figsize=(10.0, 7.0), layout="constrained")
    axs = fig.subplots(3, 1, sharex=True)
    for i, ax in enumerate(axs):
        ax.plot(t, est[:, i], color="tab:orange", linewidth=0.8, alpha=0.8, label="estimate")
        ax.plot(t, wind[:, i], color="black", linewidth=1.5, label="true")
        ax.set_ylabel(f"F_{_AXES[i]} (N)")
        ax.grid(True, alpha=0.3)
    axs[0].legend(loc="upper right", fontsize="small")
    axs[-1].set_xlabel("t (s)")
    fig.suptitle(_title(result, "wind force estimate", title)
                 + "  (RMS error x/y/z: " + ", ".join(f"{v:.3f}" for v in rms) + " N)")
    return fig


def plot_solve_time(
    result: Any,
    *,
    title: Optional[str] = None,
    deadline: float = 0.02,
) -> Figure:
    """Controller compute time per control step, log scale, with the deadline.

    Times are shown in ms; the deadline (default 20 ms, the 50 Hz control period
    of the report) is a red line, the median a dotted line. Steps that took no
    measurable time (0 s) are drawn at 1 ns so that the log axis can show them.
    The title gives the median, the maximum and the number of steps over the
    deadline.

    Args:
        result: a run result (``t``, ``compute_time`` in s, each >= 0).
        title: figure title; default names the controller.
        deadline: deadline per step (s, > 0).

    Returns:
        The figure (one axes).

    Raises:
        ValueError: missing arrays, wrong shapes, NaN, inf or negative times,
            bad ``deadline``.
    """
    t = _time(result)
    ct = _array(result, "compute_time", None, len(t))
    if np.any(ct < 0):
        raise ValueError("`compute_time` must be >= 0 s")
    dl = _positive("deadline", deadline)
    ms = np.maximum(ct, 1e-9) * 1e3
    med, worst = float(np.median(ct)) * 1e3, float(np.max(ct)) * 1e3
    over = int(np.sum(ct > dl))
    fig = Figure(figsize=(10.0, 4.5), layout="constrained")
    ax = fig.subplots()
    ax.plot(t, ms, ".", markersize=2.0, color="tab:blue", label="per step")
    ax.axhline(dl * 1e3, color="tab:red", linewidth=1.5, label=f"deadline {dl * 1e3:g} ms")
    ax.axhline(max(med, 1e-6), color="black", linestyle=":", linewidth=1.0,
               label=f"median {med:.3g} ms")
    ax.set_yscale("log")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("compute time per step (ms)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper right", fontsize="small")
    ax.set_title(_title(result, "controller compute time", title)
                 + f"\n(median {med:.3g} ms, max {worst:.3g} ms, {over} of {len(ct)} steps over "
                 f"the deadline)")
    return fig


# ------------------------------------------------------------ ultimate bound --


def _bound_arrays(b: Any, label: str) -> Tuple[np.ndarray, ...]:
    where = f" ({label})" if label else ""
    sigma = _array(b, "sigma", None)
    n = len(sigma)
    out = [sigma]
    for name, required in (("bound", True), ("mean_v", True), ("predicted", False)):
        try:
            a = _array(b, name, None, n, required=required)
        except ValueError as e:
            raise ValueError(f"{e}{where}") from None
        out.append(a)
    for name, a in zip(("sigma", "bound", "mean_v", "predicted"), out):
        if a is not None and np.any(a <= 0):
            raise ValueError(f"`{name}`{where} must be > 0 everywhere for a log-log plot")
    return tuple(out)


def plot_ultimate_bound(bound_result: Any, *, title: Optional[str] = None) -> Figure:
    """Ultimate bound and mean of V(e) = e^T P e against the noise sigma, log-log.

    Report Figs. 4.10 and 6.7: markers are the bound (supremum of V after the
    transient), a solid line the simulated mean of V, a dashed line the
    linear-theory prediction trace(P S). A thin gray line of slope 2 (V ~ sigma^2)
    is drawn through the first mean for scale. V is dimensionless as P is
    (Q = I, mixed state units).

    Args:
        bound_result: the result of ``quadrs.ultimate_bound`` (attributes or keys
            ``sigma`` (N), ``bound``, ``mean_v``, optional ``predicted``; all (k,)
            and > 0), or a mapping ``{label: result}`` to overlay several
            controllers.
        title: figure title; default names the controller (``controller``
            attribute) of a single result.

    Returns:
        The figure (one log-log axes).

    Raises:
        ValueError: missing arrays, mismatched lengths, NaN, inf or values <= 0,
            an empty mapping.
    """
    if isinstance(bound_result, Mapping) and "sigma" not in bound_result:
        items = list(bound_result.items())
        if not items:
            raise ValueError("`bound_result` is an empty mapping")
    else:
        items = [("", bound_result)]
    data = [(str(label), _bound_arrays(b, str(label))) for label, b in items]
    fig = Figure(figsize=(8.0, 6.0), layout="constrained")
    ax = fig.subplots()
    colors = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"]
    for k, (label, (sigma, bound, mean_v, pred)) in enumerate(data):
        c = colors[k % len(colors)]
        pre = f"{label}: " if label else ""
        ax.plot(sigma, bound, "o", color=c, markersize=5, label=f"{pre}bound sup V")
        ax.plot(sigma, mean_v, "-", color=c, linewidth=1.5, label=f"{pre}mean V (simulated)")
        if pred is not None:
            ax.plot(sigma, pred, "--", color=c, linewidth=1.2, label=f"{pre}trace(P S) (linear)")
    sigma0, mean0 = data[0][1][0], data[0][1][2]
    s = np.array([sigma0.min(), sigma0.max()])
    ax.plot(s, mean0[np.argmin(sigma0)] * (s / s[0]) ** 2, color="gray", linewidth=0.8,
            label="slope 2 (V ~ sigma^2)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("force noise sigma (N)")
    ax.set_ylabel("V(e) = e^T P e (-)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    if title is None:
        name = _name(items[0][1]) if len(items) == 1 else ""
        title = (f"{name.upper()}: " if name else "") + "ultimate bound under Gaussian force noise"
    ax.set_title(title)
    return fig


def plot_envelope(envelope_result: Any, *, title: Optional[str] = None) -> Figure:
    """Outcome of every start of an envelope study over the position-offset plane.

    Left: the horizontal offset of each start from the reference (x, y in m); right: its
    horizontal distance against the vertical offset. Recovered starts are green dots,
    starts that were not recovered red crosses, excluded ones gray; the named corner
    starts are ringed. The legend gives the counts and the recovered share.

    Args:
        envelope_result: the result of ``quadrs.envelope`` (attributes or keys ``offset``
            (n, 3) m, ``recovered`` (n,), optional ``excluded`` (n,) and ``kind`` (n
            names), optional ``controller``).
        title: figure title; default names the controller.

    Returns:
        The figure (two axes).

    Raises:
        ValueError: missing arrays, mismatched lengths, NaN or inf.
    """
    off = _array(envelope_result, "offset", 3)
    assert off is not None
    n = off.shape[0]
    rec = np.asarray(_field(envelope_result, "recovered"), dtype=bool)
    if rec.shape != (n,):
        raise ValueError(f"`recovered` must have shape ({n},), got {rec.shape}")
    exc_raw = _field(envelope_result, "excluded", required=False)
    exc = np.zeros(n, dtype=bool) if exc_raw is None else np.asarray(exc_raw, dtype=bool)
    if exc.shape != (n,):
        raise ValueError(f"`excluded` must have shape ({n},), got {exc.shape}")
    kind_raw = _field(envelope_result, "kind", required=False)
    kinds = ["random"] * n if kind_raw is None else [str(k) for k in kind_raw]
    if len(kinds) != n:
        raise ValueError(f"`kind` must have {n} entries, got {len(kinds)}")
    corner = np.array([k != "random" for k in kinds])
    ok = rec & ~exc
    bad = ~rec & ~exc
    judged = int((~exc).sum())
    share = 100.0 * ok.sum() / judged if judged else 100.0
    fig = Figure(figsize=(12.0, 5.5), layout="constrained")
    ax_xy, ax_rz = fig.subplots(1, 2)
    horiz = np.hypot(off[:, 0], off[:, 1])
    for ax, (a, b) in ((ax_xy, (off[:, 0], off[:, 1])), (ax_rz, (horiz, off[:, 2]))):
        ax.scatter(a[ok], b[ok], s=10, color="tab:green", label=f"recovered ({int(ok.sum())})")
        ax.scatter(a[bad], b[bad], s=40, marker="x", color="tab:red",
                   label=f"not recovered ({int(bad.sum())})")
        if exc.any():
            ax.scatter(a[exc], b[exc], s=10, color="0.6", label=f"excluded ({int(exc.sum())})")
        if corner.any():
            ax.scatter(a[corner], b[corner], s=90, facecolors="none", edgecolors="k",
                       linewidths=1.0, label="named corners")
        ax.grid(True, alpha=0.3)
    ax_xy.set_xlabel("x offset (m)")
    ax_xy.set_ylabel("y offset (m)")
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_rz.set_xlabel("horizontal distance (m)")
    ax_rz.set_ylabel("vertical offset (m)")
    ax_xy.legend(fontsize="small", loc="upper right")
    if title is None:
        name = _name(envelope_result)
        title = (f"{name.upper()}: " if name else "") + f"envelope, {share:.1f} % recovered"
    fig.suptitle(title)
    return fig
