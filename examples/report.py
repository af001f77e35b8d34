#!/usr/bin/env python3
"""The course report's results, reproduced in one command.

    python examples/report.py [--out DIR] [--duration S]

Runs every controller of the report on scenario S1 (figure-8, A = 20 m, wind
F_x = 5 sin(2 pi t / 50) N, 100 s, seed 0, 50 Hz control): LQR with saturation,
MPC with control constraints only, MPC with control and state constraints, NDI and
adaptive NDI (UKF); then the ultimate-bound sweep (sigma over [0.001, 0.05] N, the
report's range) for each controller. Writes to DIR (default ``report_out``):

* ``results.md``: per-axis MSE beside the report's Tables 4.1, 4.2, 5.1, 6.1, and
  max error, saturation time, max |vz|, rotor rpm range, compute time per step
  (median, max), wind-estimate RMS (ANDI), and the ultimate-bound table;
* ``results.json``: the same numbers, machine-readable;
* the figures as PNG: ``<run>_tracking.png``, ``<run>_velocities.png``,
  ``<run>_trajectory_3d.png``, ``<run>_rpm.png``, ``<run>_solve_time.png``,
  ``andi_wind.png``, ``ultimate_bound.png`` and ``ultimate_bound_<ctrl>.png``.

Controllers (or ``quadrs.ultimate_bound``) that the installed ``quadrs`` does not
provide are skipped with a note in ``results.md``. Runs and sweep points go to a
thread pool (``--workers``, default all cores); every ``quadrs`` call releases the
GIL, so they run in parallel, and figures are drawn while the rest computes. A
progress bar is shown (tqdm if installed, else a plain text one).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import datetime as _dt
import importlib.util
import json
import math
import os
import pathlib
import platform
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

import matplotlib

matplotlib.use("Agg")

# --------------------------------------------------------------------- setup --

REPO = pathlib.Path(__file__).resolve().parents[1]

#: Report tables (MSE, m^2, per axis x, y, z).
REPORT_LQR = (6.59534, 4.59340, 7.40886)  # Tables 4.1, 4.2, 5.1, 6.1 (LQR column)


@dataclass(frozen=True)
class Run:
    """One closed-loop run of the report on S1."""

    key: str  #: file prefix and row id
    label: str  #: row label
    controller: str  #: quadrs controller name
    options: Dict[str, Any]  #: controller options for quadrs.simulate
    table: str  #: the report's table it is compared with
    report_mse: Tuple[float, float, float]  #: the report's MSE (m^2)
    cost: float  #: rough relative cost, for scheduling (longest first)


#: The report's MPC QP (Tables 4.1, 4.2): no tilt or rate bounds, no envelope measures
#: (heading frame, governors, realization at the real attitude; docs/envelope.md).
REPORT_MPC = {
    "tilt_constraints": False,
    "rate_constraints": False,
    "heading_frame": False,
    "max_position_error": float("inf"),
    "tilt_compensation": False,
    "exact_attitude": False,
    "max_vertical_speed": float("inf"),
}


def runs(horizon: int) -> List[Run]:
    """The report's five configurations (LQR and MPC in the report's forms)."""
    mpc = {"horizon": horizon, **REPORT_MPC}
    return [
        Run("lqr", "LQR (saturated)", "lqr", {"form": "report"}, "4.1 (LQR)", REPORT_LQR, 1.0),
        Run("mpc_u", "MPC, control constraints", "mpc", {**mpc, "state_constraints": False},
            "4.1 (MPC)", (1.84855, 1.42350, 0.10685), 100.0),
        Run("mpc_ux", "MPC, control + state constraints", "mpc",
            {**mpc, "state_constraints": True}, "4.2", (2.797246, 2.12232, 0.23631), 100.0),
        Run("ndi", "NDI", "ndi", {}, "5.1", (0.41897, 0.24065, 0.93252), 1.0),
        Run("andi", "ANDI (NDI + UKF wind)", "andi", {}, "6.1", (0.60671, 0.60943, 0.29701), 5.0),
    ]


def bound_controllers(horizon: int) -> List[Tuple[str, Dict[str, Any], float]]:
    """(controller, options, cost) for the sweep; MPC as in the report's Fig. 4.10."""
    return [
        ("lqr", {"form": "report"}, 0.5),
        ("mpc", {"horizon": horizon, "state_constraints": True, **REPORT_MPC}, 50.0),
        ("ndi", {}, 0.5),
        ("andi", {}, 2.0),
    ]


def load_quadrs() -> Tuple[Any, Any]:
    """Import quadrs and its plot module (from the source tree if not installed with it)."""
    try:
        import quadrs
    except ImportError as e:
        sys.exit(
            f"report.py: cannot import quadrs ({e}). Build and install it first:\n"
            "  pip install ./crates/quad-py"
        )
    try:
        from quadrs import plot
    except ImportError:
        path = REPO / "crates" / "quad-py" / "python" / "quadrs" / "plot.py"
        spec = importlib.util.spec_from_file_location("quadrs_plot", path)
        plot = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(plot)
    return quadrs, plot


def available(quadrs: Any) -> Optional[set]:
    """Controller names this build can run, or None if it cannot say."""
    fn = getattr(quadrs, "available_controllers", None)
    if fn is None:
        return None
    return set(fn())


# ------------------------------------------------------------------ progress --


class Progress:
    """tqdm if installed, else a one-line text bar on stderr."""

    def __init__(self, total: int, desc: str) -> None:
        self.total, self.done, self.t0 = total, 0, time.perf_counter()
        try:
            from tqdm import tqdm

            self._bar: Any = tqdm(total=total, desc=desc, unit="task")
        except ImportError:
            self._bar = None
            self._desc = desc
            self._tty = sys.stderr.isatty()
            self._draw("")

    def _draw(self, note: str) -> None:
        width = 30
        filled = int(width * self.done / max(self.total, 1))
        bar = "#" * filled + "-" * (width - filled)
        line = (f"{self._desc} [{bar}] {self.done}/{self.total} "
                f"{time.perf_counter() - self.t0:5.1f} s {note}")
        if self._tty:
            sys.stderr.write("\r" + line[:110].ljust(110))
        else:
            sys.stderr.write(line + "\n")
        sys.stderr.flush()

    def update(self, note: str = "") -> None:
        self.done += 1
        if self._bar is not None:
            self._bar.set_postfix_str(note)
            self._bar.update(1)
        else:
            self._draw(note)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
        elif self._tty:
            sys.stderr.write("\n")


# ---------------------------------------------------------------- the work --


@dataclass
class Outcome:
    """What happened to one run or one controller's sweep."""

    result: Any = None
    note: str = ""  #: why it is missing
    figures: List[str] = field(default_factory=list)
    seconds: float = 0.0


def _metric(result: Any, name: str, compute: Callable[[], Any]) -> Any:
    """`result.metrics[name]` if the bindings provide it, else computed from the arrays."""
    m = getattr(result, "metrics", None)
    if isinstance(m, dict) and name in m:
        return m[name]
    return compute()


def summarize(r: Any) -> Dict[str, Any]:
    """The numbers of a run for the tables (SI units; times in s)."""
    t = np.asarray(r.t)
    x = np.asarray(r.x)
    ref = np.asarray(r.x_ref)
    ct = np.asarray(r.compute_time)
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    err = x[:, :3] - ref[:, :3]

    def sat_time() -> float:
        s = getattr(r, "saturated", None)
        return float(np.sum(np.asarray(s))) * dt if s is not None else float("nan")

    def wind_rms() -> Optional[float]:
        if r.wind_est is None:
            return None
        keep = t >= 10.0
        e = np.asarray(r.wind_est)[keep] - np.asarray(r.wind)[keep]
        return float(np.sqrt(np.mean(np.sum(e**2, axis=1)))) if keep.any() else None

    rpm = np.asarray(r.rpm)
    return {
        "mse": [float(v) for v in np.asarray(r.mse)],
        "max_error": [float(v) for v in _metric(r, "max_error", lambda: np.max(np.abs(err), 0))],
        "saturation_time": float(_metric(r, "saturation_time", sat_time)),
        "max_abs_vz": float(_metric(r, "max_abs_vz", lambda: np.max(np.abs(x[:, 5])))),
        "rpm_min": float(_metric(r, "rpm_min", lambda: rpm.min())),
        "rpm_max": float(_metric(r, "rpm_max", lambda: rpm.max())),
        "compute_median": float(_metric(r, "compute_median", lambda: np.median(ct))),
        "compute_max": float(_metric(r, "compute_max", lambda: np.max(ct))),
        "over_20ms": int(np.sum(ct > 0.02)),
        "wind_est_rms": _metric(r, "wind_est_rms", wind_rms),
        "fallbacks": _metric(r, "fallbacks", lambda: None),
        "diverged": bool(_metric(r, "diverged", lambda: False)),
        "duration": float(t[-1] - t[0] + dt) if len(t) else 0.0,
    }


def draw_run(plot: Any, run: Run, r: Any, out: pathlib.Path, dpi: int) -> List[str]:
    """Save the figure set of one run; returns the file names."""
    figs = [
        ("tracking", plot.plot_tracking(r, title=f"{run.label}: position and attitude")),
        ("velocities", plot.plot_velocities(
            r, title=f"{run.label}: velocities and rates",
            vz_limit=1.5 if run.options.get("state_constraints") else None)),
        ("trajectory_3d", plot.plot_trajectory_3d(r, title=f"{run.label}: 3-D trajectory")),
        ("rpm", plot.plot_rpm(r, title=f"{run.label}: rotor speeds")),
        ("solve_time", plot.plot_solve_time(r, title=f"{run.label}: compute time per step")),
    ]
    if r.wind_est is not None:
        figs.append(("wind", plot.plot_wind(r, title=f"{run.label}: wind force estimate")))
    names = []
    for what, fig in figs:
        name = f"{run.key}_{what}.png"
        fig.savefig(out / name, dpi=dpi)
        names.append(name)
    return names


def simulate_task(quadrs: Any, run: Run, duration: float, seed: int) -> Any:
    return quadrs.simulate(run.controller, duration=duration, wind="sine", seed=seed,
                           control_rate=50.0, **run.options)


def bound_task(quadrs: Any, ctrl: str, options: Dict[str, Any], sigma: float,
               duration: float, seed: int) -> Dict[str, float]:
    """One sweep point (the Rust sweep runs its points one after another with the
    same seed, so splitting it per sigma gives the same numbers, in parallel).

    If this build's ultimate_bound takes no controller options, the controller's
    defaults are used and ``options_dropped`` says so."""
    dropped = False
    try:
        b = quadrs.ultimate_bound(ctrl, [sigma], duration=duration, seed=seed, **options)
    except TypeError:
        if not options:
            raise
        b = quadrs.ultimate_bound(ctrl, [sigma], duration=duration, seed=seed)
        dropped = True
    get = b.__getitem__ if isinstance(b, dict) else (lambda k: getattr(b, k))
    out: Dict[str, Any] = {k: float(np.asarray(get(k), dtype=float).ravel()[0])
                           for k in ("sigma", "bound", "mean_v", "predicted")}
    out["options_dropped"] = dropped
    return out


# ------------------------------------------------------------------- output --


def _f(v: Any, fmt: str = "{:.5g}") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return fmt.format(v)


ENVELOPE_CONTROLLERS = ("lqr", "ndi", "andi", "mpc")
ENVELOPE_REFERENCES = ("hover", "figure8")


def envelope_rows(quadrs: Any, plot: Any, args: argparse.Namespace,
                  out: pathlib.Path) -> Tuple[List[Dict[str, Any]], List[str]]:
    """The flight-envelope study (beyond the report, docs/envelope.md) for each controller
    with its default (envelope-safe) settings, on a hover point and on the figure-8."""
    rows: List[Dict[str, Any]] = []
    figures: List[str] = []
    if args.envelope_starts == 0:
        return rows, figures
    if not hasattr(quadrs, "envelope"):
        return [{"note": "quadrs.envelope is not in this build of quadrs"}], figures
    for ctrl in ENVELOPE_CONTROLLERS:
        opts = {"horizon": args.horizon} if ctrl == "mpc" else {}
        for ref in ENVELOPE_REFERENCES:
            try:
                r = quadrs.envelope(ctrl, reference=ref, starts=args.envelope_starts,
                                    seed=args.seed, workers=args.workers, **opts)
            except Exception as e:  # reported, not fatal
                rows.append({"controller": ctrl, "reference": ref,
                             "note": f"failed: {type(e).__name__}: {e}"})
                continue
            times = [t for t in r.recovery_time if t is not None]
            judged = int((~r.excluded).sum())
            rows.append({
                "controller": ctrl, "reference": ref, "starts": len(r),
                "judged": judged, "recovered": int((r.recovered & ~r.excluded).sum()),
                "rate": float(r.rate),
                "median_recovery": float(np.median(times)) if times else None,
                "max_recovery": float(np.max(times)) if times else None,
                "peak_tilt": float(r.peak_tilt.max()), "late_tilt": float(r.late_tilt.max()),
                "failures": sorted({f for f in r.failure if f is not None}),
            })
            name = f"envelope_{ctrl}_{ref}.png"
            try:
                plot.plot_envelope(r).savefig(out / name, dpi=args.dpi)
                figures.append(name)
            except ValueError as e:
                rows[-1]["note"] = f"plot failed: {e}"
    return rows, figures


def write_markdown(path: pathlib.Path, args: argparse.Namespace, version: str,
                   run_list: Sequence[Run], outcomes: Dict[str, Outcome],
                   bounds: Dict[str, Outcome], extra_figures: Sequence[str],
                   wall: float, cpu: float, load: float,
                   envelope: Sequence[Dict[str, Any]] = ()) -> None:
    L: List[str] = []
    L.append("# quadrs: the report's results on scenario S1\n")
    L.append(f"Command: `python examples/report.py --out {args.out} --duration {args.duration:g}"
             f" --seed {args.seed} --horizon {args.horizon}`  ")
    L.append(f"quadrs {version}, Python {platform.python_version()}, {os.cpu_count()} cores, "
             f"{args.workers} workers; wall time {wall:.1f} s, CPU time {cpu:.1f} s, "
             f"1-min load average at the start {load:.1f}; "
             f"{_dt.datetime.now().strftime('%Y-%m-%d %H:%M')}.\n")
    L.append("S1: figure-8 (A = 20 m, w = 2 pi/20, tau = 10 s), wind F_x = 5 sin(2 pi t/50) N, "
             f"seed {args.seed}, control at 50 Hz, plant RK4 at 1 ms, rotor limits 0.25x-1.75x "
             f"hover speed; MPC horizon N = {args.horizon}.")
    if abs(args.duration - 100.0) > 1e-9:
        L.append(f"\n**Note:** runs are {args.duration:g} s long, not the report's 100 s: "
                 "the MSE columns are not comparable with the report's.")
    L.append("\n## Per-axis MSE (m^2) beside the report\n")
    L.append("| run | report table | x quadrs | x report | y quadrs | y report "
             "| z quadrs | z report |")
    L.append("|---|---|---:|---:|---:|---:|---:|---:|")
    for run in run_list:
        o = outcomes[run.key]
        rep = run.report_mse
        if o.result is None:
            L.append(f"| {run.label} | {run.table} | skipped | {rep[0]} | skipped | {rep[1]} "
                     f"| skipped | {rep[2]} |")
            continue
        m = o.result["mse"]
        L.append(f"| {run.label} | {run.table} | {_f(m[0])} | {rep[0]} | {_f(m[1])} | {rep[1]} "
                 f"| {_f(m[2])} | {rep[2]} |")
    L.append("\n## Other metrics\n")
    L.append("| run | max error x / y / z (m) | saturation time (s) | max abs vz (m/s) "
             "| rotor speed range (rpm) | compute per step median / max (ms) | steps over 20 ms "
             "| wind-estimate RMS after 10 s (N) | fallbacks |")
    L.append("|---|---|---:|---:|---|---|---:|---:|---:|")
    for run in run_list:
        s = outcomes[run.key].result
        if s is None:
            L.append(f"| {run.label} | skipped (see below) |" + " |" * 7)
            continue
        me = " / ".join(_f(v, "{:.3f}") for v in s["max_error"])
        div = " **diverged**" if s["diverged"] else ""
        L.append(f"| {run.label}{div} | {me} | {_f(s['saturation_time'], '{:.2f}')} "
                 f"| {_f(s['max_abs_vz'], '{:.3f}')} "
                 f"| {_f(s['rpm_min'], '{:.0f}')} - {_f(s['rpm_max'], '{:.0f}')} "
                 f"| {_f(s['compute_median'] * 1e3, '{:.4f}')} "
                 f"/ {_f(s['compute_max'] * 1e3, '{:.3f}')} "
                 f"| {s['over_20ms']} | {_f(s['wind_est_rms'], '{:.3f}')} "
                 f"| {_f(s['fallbacks'], '{}')} |")
    L.append(f"\nCompute time is measured per control step inside the Rust loop while "
             f"{args.workers} tasks share the machine (load average {load:.1f} at the start): "
             "it is inflated by contention. For clean numbers use `--workers 1` on an idle "
             "machine, or the criterion benches.")
    skipped = [(r, outcomes[r.key].note) for r in run_list if outcomes[r.key].result is None]
    if skipped:
        L.append("\n### Skipped runs\n")
        for r, note in skipped:
            L.append(f"- {r.label} (`{r.controller}`): {note}")

    L.append("\n## Ultimate bound (report 4.5 and 6.6)\n")
    L.append("Hover at (0, 0, 10) m under white Gaussian force noise of standard deviation "
             f"sigma (N) on x, y, z, {args.bound_duration:g} s per point; V(e) = e^T P e with P "
             "from the Lyapunov equation of the **closed-loop** linearization with Q = I (the "
             "report's open-loop A is not Hurwitz, so its Lyapunov equation has no solution). "
             "bound = sup V after the transient, mean = simulated mean of V, predicted = "
             "trace(P S) from the stationary covariance S (linear theory); V ~ sigma^2 is "
             "expected. MPC is swept with control + state constraints (report Fig. 4.10). "
             "ANDI flies on the S1 sensor measurements (the others on the true state), and "
             "trace(P S) counts only the force noise: a mean V of ANDI that stays flat as "
             "sigma falls is the floor set by the sensor noise, not by the force noise.\n")
    if args.no_bound:
        L.append("Skipped (`--no-bound`).")
    done = {c: o for c, o in bounds.items() if o.result is not None}
    if done:
        L.append("| controller | sigma (N) | bound sup V | mean V | predicted trace(P S) "
                 "| mean / predicted |")
        L.append("|---|---:|---:|---:|---:|---:|")
        for c, o in done.items():
            b = o.result
            for i, s in enumerate(b["sigma"]):
                p = b["predicted"][i]
                ratio = b["mean_v"][i] / p if p > 0 else float("nan")
                L.append(f"| {c} | {s:.4g} | {_f(b['bound'][i], '{:.4g}')} "
                         f"| {_f(b['mean_v'][i], '{:.4g}')} | {_f(p, '{:.4g}')} "
                         f"| {_f(ratio, '{:.3f}')} |")
        L.append("")
        for c, o in done.items():
            b = o.result
            s, m = np.log(np.asarray(b["sigma"])), np.asarray(b["mean_v"])
            if len(s) > 1 and np.all(m > 0):
                slope = float(np.polyfit(s, np.log(m), 1)[0])
                L.append(f"- {c}: mean V grows as sigma^{slope:.2f} (linear theory: 2)")
    for c, o in bounds.items():
        if o.result is None:
            L.append(f"- {c}: skipped: {o.note}")
        elif o.note:
            L.append(f"- {c}: {o.note}")

    if envelope:
        L.append("\n## Flight envelope (beyond the report, docs/envelope.md)\n")
        L.append(f"`quadrs.envelope(controller, reference, starts={args.envelope_starts}, "
                 f"seed={args.seed})` plus the named corner starts, default (envelope-safe) "
                 "settings: recovered when the vehicle never flips, the supervision never "
                 "ends the run, the last 5 s stay within 0.3 m of the nominal run and the "
                 "tilt within max_tilt + 0.05 rad after the first second.\n")
        L.append("| controller | reference | recovered / judged | rate | recovery time "
                 "median / max (s) | peak tilt / after 1 s (rad) | failures |")
        L.append("|---|---|---:|---:|---|---|---|")
        for e in envelope:
            if "starts" not in e:
                L.append(f"| {e.get('controller', '')} | {e.get('reference', '')} | "
                         f"| | | | {e['note']} |")
                continue
            rt = ("-" if e["median_recovery"] is None
                  else f"{e['median_recovery']:.1f} / {e['max_recovery']:.1f}")
            L.append(f"| {e['controller']} | {e['reference']} | {e['recovered']} / "
                     f"{e['judged']} | {100 * e['rate']:.1f} % | {rt} | "
                     f"{e['peak_tilt']:.2f} / {e['late_tilt']:.2f} | "
                     f"{', '.join(e['failures']) or '-'} |")

    L.append("\n## Figures\n")
    for run in run_list:
        for name in outcomes[run.key].figures:
            L.append(f"- [{name}]({name})")
    for name in list(extra_figures) + [n for o in bounds.values() for n in o.figures]:
        L.append(f"- [{name}]({name})")
    path.write_text("\n".join(L) + "\n")


# --------------------------------------------------------------------- main --


def parse_args(argv: Optional[Sequence[str]] = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="report_out", help="output folder (default report_out)")
    p.add_argument("--duration", type=float, default=100.0,
                   help="length of each S1 run (s, default 100 as in the report)")
    p.add_argument("--seed", type=int, default=0, help="seed of every run (default 0)")
    p.add_argument("--horizon", type=int, default=50, help="MPC horizon N (default 50)")
    p.add_argument("--bound-duration", type=float, default=30.0,
                   help="length of each ultimate-bound run (s, > 5, default 30)")
    p.add_argument("--bound-points", type=int, default=8,
                   help="number of sigmas, log-spaced over [0.001, 0.05] N (default 8)")
    p.add_argument("--no-bound", action="store_true", help="skip the ultimate-bound sweep")
    p.add_argument("--envelope-starts", type=int, default=50,
                   help="random starts per controller and reference of the flight-envelope "
                        "study (plus the named corners; 0 skips it; default 50)")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                   help="parallel runs (default: all cores)")
    p.add_argument("--dpi", type=int, default=100, help="PNG resolution (default 100)")
    a = p.parse_args(argv)
    if not (math.isfinite(a.duration) and a.duration > 0):
        p.error(f"--duration must be > 0 s, got {a.duration}")
    if not (math.isfinite(a.bound_duration) and a.bound_duration > 5.0):
        p.error(f"--bound-duration must be > 5 s (the transient discarded), got {a.bound_duration}")
    if a.bound_points < 1:
        p.error(f"--bound-points must be >= 1, got {a.bound_points}")
    if a.horizon < 1:
        p.error(f"--horizon must be >= 1, got {a.horizon}")
    if a.workers < 1:
        p.error(f"--workers must be >= 1, got {a.workers}")
    if a.envelope_starts < 0:
        p.error(f"--envelope-starts must be >= 0, got {a.envelope_starts}")
    if a.dpi < 10:
        p.error(f"--dpi must be >= 10, got {a.dpi}")
    return a


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = parse_args(argv)
    t0, cpu0 = time.perf_counter(), time.process_time()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    quadrs, plot = load_quadrs()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    avail = available(quadrs)
    run_list = runs(args.horizon)
    outcomes = {r.key: Outcome() for r in run_list}
    sigmas = [float(s) for s in np.geomspace(1e-3, 5e-2, args.bound_points)] \
        if args.bound_points > 1 else [1e-2]

    tasks: List[Tuple[float, str, Any]] = []  # (cost, kind, payload)
    for r in run_list:
        if avail is not None and r.controller not in avail:
            outcomes[r.key].note = (f"controller '{r.controller}' is not available in this build "
                                    f"of quadrs (available: {', '.join(sorted(avail))})")
        else:
            tasks.append((r.cost * args.duration / 100.0, "run", r))

    bounds: Dict[str, Outcome] = {}
    bound_points: Dict[str, Dict[int, Dict[str, float]]] = {}
    if not args.no_bound:
        for ctrl, opts, cost in bound_controllers(args.horizon):
            bounds[ctrl] = Outcome()
            if not hasattr(quadrs, "ultimate_bound"):
                bounds[ctrl].note = "quadrs.ultimate_bound is not in this build of quadrs"
            elif avail is not None and ctrl not in avail:
                bounds[ctrl].note = f"controller '{ctrl}' is not available in this build of quadrs"
            else:
                bound_points[ctrl] = {}
                for i in range(len(sigmas)):
                    tasks.append((cost * args.bound_duration / 30.0, "bound", (ctrl, opts, i)))
    tasks.sort(key=lambda t: -t[0])

    bar = Progress(len(tasks), "report")
    with cf.ThreadPoolExecutor(max_workers=args.workers) as pool:
        futs = {}
        for _, kind, payload in tasks:
            if kind == "run":
                f = pool.submit(simulate_task, quadrs, payload, args.duration, args.seed)
            else:
                ctrl, opts, i = payload
                f = pool.submit(bound_task, quadrs, ctrl, opts, sigmas[i],
                                args.bound_duration, args.seed)
            futs[f] = (kind, payload, time.perf_counter())
        for f in cf.as_completed(futs):
            kind, payload, _ = futs[f]
            if kind == "run":
                run = payload
                o = outcomes[run.key]
                try:
                    res = f.result()
                    o.result = summarize(res)
                    o.figures = draw_run(plot, run, res, out, args.dpi)
                except Exception as e:  # a failing run is reported, not fatal
                    o.result, o.note = None, f"failed: {type(e).__name__}: {e}"
                bar.update(run.key)
            else:
                ctrl, _, i = payload
                try:
                    if ctrl in bound_points:
                        bound_points[ctrl][i] = f.result()
                except Exception as e:
                    bounds[ctrl].note = f"failed: {type(e).__name__}: {e}"
                    bound_points.pop(ctrl, None)
                bar.update(f"bound {ctrl} sigma={sigmas[i]:.3g}")
    bar.close()

    for ctrl, pts in bound_points.items():
        cols = {k: [pts[i][k] for i in range(len(sigmas))] for k in
                ("sigma", "bound", "mean_v", "predicted")}
        bounds[ctrl].result = cols
        opts = next(o for c, o, _ in bound_controllers(args.horizon) if c == ctrl)
        if any(pts[i]["options_dropped"] for i in pts):
            bounds[ctrl].note = (f"run with the controller's default settings: this build's "
                                 f"quadrs.ultimate_bound takes no controller options ({opts})")
    done = {c: o.result for c, o in bounds.items() if o.result is not None}
    extra_figures: List[str] = []
    for c, b in done.items():
        try:
            name = f"ultimate_bound_{c}.png"
            plot.plot_ultimate_bound(b, title=f"Ultimate bound: {c}").savefig(out / name,
                                                                             dpi=args.dpi)
            bounds[c].figures.append(name)
        except ValueError as e:
            bounds[c].note = f"plot failed: {e}"
    if len(done) > 1:
        try:
            plot.plot_ultimate_bound(done, title="Ultimate bound, all controllers").savefig(
                out / "ultimate_bound.png", dpi=args.dpi)
            extra_figures.append("ultimate_bound.png")
        except ValueError as e:
            print(f"report.py: overlay bound plot failed: {e}", file=sys.stderr)

    env_rows, env_figures = envelope_rows(quadrs, plot, args, out)
    extra_figures.extend(env_figures)
    wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    version = getattr(quadrs, "__version__", "?")
    write_markdown(out / "results.md", args, version, run_list, outcomes, bounds,
                   extra_figures, wall, cpu, load, env_rows)
    js = {
        "quadrs_version": version,
        "args": vars(args),
        "wall_time_s": wall,
        "cpu_time_s": cpu,
        "load_average_start": load,
        "runs": {r.key: {"label": r.label, "controller": r.controller, "options": r.options,
                         "report_table": r.table, "report_mse": r.report_mse,
                         "metrics": outcomes[r.key].result, "note": outcomes[r.key].note}
                 for r in run_list},
        "ultimate_bound": {c: {"result": o.result, "note": o.note} for c, o in bounds.items()},
        "envelope": env_rows,
    }
    (out / "results.json").write_text(json.dumps(js, indent=1))
    md = (out / "results.md").read_text().splitlines()
    start = md.index("## Per-axis MSE (m^2) beside the report")
    end = md.index("## Other metrics")
    print("\n".join(md[start:end]).rstrip() + "\n")
    n_ok = sum(o.result is not None for o in outcomes.values())
    print(f"report.py: {n_ok}/{len(run_list)} runs, "
          f"{len(done)}/{len(bounds)} bound sweeps, wall {wall:.1f} s -> {out / 'results.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
