"""The property-based fuzz of every public function, constructor and method of quadrs.

Not a test module itself: `test_fuzz.py` runs `python fuzz_surface.py GROUP` in a fresh
interpreter per group (a top-level name of `quadrs.__all__` with its members) and reads
the JSON report it prints, so an abort is a failed test, never a dead test run.

Every argument is drawn together with what it is (`Arg.kind`):

* ``ok``      valid and ordinary;
* ``extreme`` valid type, unusual value (1e300, 1e-300, far states): it may be
  accepted or refused, but only with a documented error and finite results;
* ``bad``     an invalid value (NaN, inf, out of range, unknown name, wrong shape);
* ``type``    a wrong Python type;
* ``huge``    a size over a stated limit (a log, a sweep, a worker count);
* ``edge``    a size within a factor 2 of a limit (either refused or run);
* ``slow``    valid, and long to compute (the watchdog interrupts it);
* ``os``      a path the file system refuses.

What a call may do follows from the kinds of its arguments (`combine`): all `ok` must
succeed; a `bad` one must raise a `ConfigError` (or a subclass); a `huge` one, with every
other argument ok, a `SizeLimitError`; a `type` one a `TypeError` or `ConfigError`; an
`extreme` one may also succeed or raise a `SolverError`. Methods run on objects with a
random history; input they refuse must leave the object exactly as an identical twin
that never saw it (`register_stateful`). Always: no other
exception (no `InternalError`, no plain `ValueError`, `OverflowError`, `MemoryError`,
`RuntimeError`), no NaN or inf anywhere in a result. A watchdog (SIGALRM, whose handler
sends SIGINT to the process, so the signal is delivered as a real Ctrl-C even while a
call holds the GIL) interrupts any call still running after `WATCHDOG` s and expects
`KeyboardInterrupt` within `KI_WITHIN` s; a KeyboardInterrupt without the watchdog, or
the watchdog's signal lost, is a failure.
"""

from __future__ import annotations

import functools
import importlib.util
import itertools
import json
import math
import os
import signal
import sys
import tempfile
import time
import traceback
import warnings
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis.errors import HypothesisWarning
from hypothesis import strategies as st

import quadrs

WATCHDOG = 3.0  # s before a call is interrupted
KI_WITHIN = 1.0  # s allowed from the signal to KeyboardInterrupt
KINDS = ("ok", "extreme", "bad", "type", "huge", "edge", "slow", "os")


# ------------------------------------------------------------------- arguments
@dataclass(frozen=True)
class Arg:
    value: Any
    kind: str

    def __post_init__(self):
        assert self.kind in KINDS, self.kind

    def __repr__(self) -> str:
        v = self.value
        if isinstance(v, np.ndarray):
            shown = f"array(shape={v.shape}, dtype={v.dtype}, first={v.ravel()[:3].tolist()})"
        elif isinstance(v, int) and abs(v) > 10**30:
            shown = f"int({len(str(v))} digits)"
        elif isinstance(v, (list, tuple)) and len(v) > 8:
            shown = f"{type(v).__name__}(len={len(v)}, first={v[:2]!r})"
        else:
            shown = repr(v)
            if len(shown) > 200:
                shown = shown[:200] + "..."
        return f"{self.kind}:{shown}"


def tag(kind: str, strategy) -> st.SearchStrategy:
    return strategy.map(lambda v: Arg(v, kind))


def fixed(kind: str, *values) -> st.SearchStrategy:
    return tag(kind, st.sampled_from(values))


def weighted(*pairs) -> st.SearchStrategy:
    """one_of with integer weights (a branch repeated `w` times)."""
    branches = []
    for w, s in pairs:
        branches.extend([s] * w)
    return st.one_of(*branches)


def mostly_ok(strategy, weight: int = 3) -> st.SearchStrategy:
    """An argument that is ok three times in four (plus the ok draws of the rest), so
    that most examples hold one odd argument or none: each odd kind is then tried
    against otherwise valid calls, where its outcome is sharp."""
    return weighted((weight, strategy.filter(lambda a: a.kind == "ok")), (1, strategy))


WRONG_SCALAR = ("1.0", b"1", [1.0], {"a": 1.0}, 1j, object())
BIG_INT = 10**400


class Obj:
    """A placeholder that is not a number, an array or a str."""

    def __repr__(self) -> str:
        return "Obj()"


class Overflowing:
    """A number-like out of every range, whose repr is long and not ASCII (3-byte
    characters: an error message that cuts it by bytes panics)."""

    def __float__(self):
        raise OverflowError("too large")

    def __index__(self):
        raise OverflowError("too large")

    def __repr__(self) -> str:
        return "\u20ac" * 30


def real(classify: Callable[[float], str], ok: Tuple[float, ...], extreme: Tuple[float, ...] = (),
         optional: bool = False, ints: Tuple[int, ...] = ()) -> st.SearchStrategy:
    """A float argument: typical values, any float classified by `classify`, ints out of
    every range, and wrong types."""
    parts = [
        (4, fixed("ok", *ok)),
        (3, st.floats(allow_nan=True, allow_infinity=True).map(lambda v: Arg(v, classify(v)))),
        (1, st.sampled_from((BIG_INT, -BIG_INT, Overflowing())).map(lambda v: Arg(v, "bad"))),
        (1, fixed("type", *WRONG_SCALAR, np.array([1.0, 2.0]), Obj())),
    ]
    if extreme:
        parts.append((1, fixed("extreme", *extreme)))
    if ints:
        parts.append((1, st.sampled_from(ints).map(lambda v: Arg(v, classify(float(v))))))
    if optional:
        parts.append((1, fixed("ok", None)))
    else:
        parts.append((1, fixed("type", None)))
    return mostly_ok(weighted(*parts))


def positive_in(lo: float, hi: float) -> Callable[[float], str]:
    """ok in [lo, hi]; any other finite positive value extreme; else bad."""
    def c(v: float) -> str:
        if not math.isfinite(v) or v <= 0:
            return "bad"
        return "ok" if lo <= v <= hi else "extreme"
    return c


def finite_in(lo: float, hi: float) -> Callable[[float], str]:
    def c(v: float) -> str:
        if not math.isfinite(v):
            return "bad"
        return "ok" if lo <= v <= hi else "extreme"
    return c


@functools.lru_cache(maxsize=None)
def array(shape: Tuple[int, ...], lo: float, hi: float, optional: bool = False,
          extreme_scale: float = 1e300) -> st.SearchStrategy:
    """An array argument of `shape`: ok entries in [lo, hi]; huge finite entries
    (extreme); NaN/inf entries and wrong shapes (bad); non-numeric (type)."""
    n = int(np.prod(shape))
    seeds = st.integers(0, 2**32 - 1)

    def uniform(seed):
        return np.random.default_rng(seed).uniform(lo, hi, shape)

    def wide(seed):  # finite, any magnitude up to extreme_scale, either sign
        g = np.random.default_rng(seed)
        mag = 10.0 ** g.uniform(-300, math.log10(extreme_scale), shape)
        return np.where(g.random(shape) < 0.5, -mag, mag)

    ok = seeds.map(lambda k: Arg(uniform(k), "ok"))
    as_list = seeds.map(lambda k: Arg(uniform(k).tolist(), "ok"))
    ext = seeds.map(lambda k: Arg(wide(k), "extreme"))

    def poison(k, x):
        a = uniform(k)
        a.flat[k % n] = x
        return Arg(a, "bad")

    nonfinite = st.tuples(seeds, st.sampled_from((math.nan, math.inf, -math.inf))).map(
        lambda p: poison(*p))
    wrong_shapes = [s for s in ((n - 1,), (n + 1,), (n, 1), (1, n), (), (0,), (2, 3, 2))
                    if s != shape]
    if len(shape) == 2:
        wrong_shapes += [shape[::-1], (shape[0],)]
    wrong_shapes = [s for s in wrong_shapes if s != shape]
    shapes = st.sampled_from(wrong_shapes).map(lambda s: Arg(np.zeros(s), "bad"))
    wrong = fixed("type", "abc", {"a": 1}, Obj(), ["a"] * n, [[1.0, 2.0], [3.0]],
                  np.array(["x"] * n))
    parts = [(4, ok), (1, as_list), (2, ext), (2, nonfinite), (2, shapes), (1, wrong),
             (1, fixed("bad", [10**400] * n))]
    parts.append((1, fixed("ok", None)) if optional else (1, fixed("type", None)))
    return mostly_ok(weighted(*parts))


@functools.lru_cache(maxsize=None)
def text(ok: Tuple[str, ...], bad: Tuple[str, ...] = ("", "gps", "x" * 300, "\0")) -> st.SearchStrategy:
    return mostly_ok(weighted((4, fixed("ok", *ok)), (2, fixed("bad", *bad)),
                    (1, fixed("type", 1, None, b"full", ["full"], Obj()))))


@functools.lru_cache(maxsize=None)
def boolean() -> st.SearchStrategy:
    return mostly_ok(weighted((4, fixed("ok", True, False)),
                    (1, fixed("type", 1, 0, "yes", None, 1.0, Obj()))))


@functools.lru_cache(maxsize=None)
def params_arg(optional: bool = True) -> st.SearchStrategy:
    """A Params argument (objects made here), or a wrong type."""
    ok = (None,) if optional else ()
    return mostly_ok(weighted(
        (4, st.sampled_from(ok + ("default", "heavier", "light")).map(
            lambda n: Arg(make_params(n), "ok"))),
        (1, st.sampled_from(("tiny_mass", "tiny_inertia", "huge_inertia", "huge_mass")).map(
            lambda n: Arg(make_params(n), "extreme"))),
        (1, fixed("type", "heavy", {"mass": 1.0}, 1.0, Obj()) if optional
         else fixed("type", None, "heavy")),
    ))


PARAM_SETS = {
    "default": {},
    "heavier": dict(mass=0.6),
    "light": dict(mass=0.3, ix=4e-3, iy=4e-3),
    "tiny_mass": dict(mass=1e-290),
    "tiny_inertia": dict(ix=1e-300, iy=1e-300, iz=1e-300),
    "huge_inertia": dict(ix=1e300),
    "huge_mass": dict(mass=1e300),
}


def make_params(name):
    return None if name is None else quadrs.Params(**PARAM_SETS[name])


@functools.lru_cache(maxsize=None)
def reference_arg(run: bool = False) -> st.SearchStrategy:
    """A reference: "figure8" or a hover point. A point beyond 10 km is refused by a run
    (`run`, the divergence radius); a stepped controller takes it (extreme)."""
    far = (1e5, 0.0, 0.0)
    return mostly_ok(weighted(
        (4, fixed("ok", None, "figure8", (1.0, 2.0, 3.0), [0.0, 0.0, 10.0], np.array([5.0, -5.0, 2.0]))),
        (1, fixed("extreme", (9000.0, 0.0, 0.0), *(() if run else (far, (1e300, 0.0, 0.0))))),
        (2, fixed("bad", "circle", (0.0, math.nan, 0.0), (1.0, 2.0), (10**400, 0, 0),
                  *((far,) if run else ()))),
        (1, fixed("type", 5, Obj(), {"x": 1})),
    ))


@functools.lru_cache(maxsize=None)
def seed_arg() -> st.SearchStrategy:
    return mostly_ok(weighted(
        (4, fixed("ok", 0, 1, 12345, 2**64 - 1)),
        (1, st.integers(0, 2**64 - 1).map(lambda v: Arg(v, "ok"))),
        (2, fixed("bad", -1, 2**64, 2**200, -(2**200), Overflowing())),
        (1, fixed("type", 1.5, "1", None, [1])),
    ))


@functools.lru_cache(maxsize=None)
def t_arg() -> st.SearchStrategy:
    return real(finite_in(0.0, 200.0), ok=(0.0, 0.02, 1.0, 12.5, 99.0),
                extreme=(-5.0, 1e300, -1e300, 1e9), ints=(0, 3, -2))


@functools.lru_cache(maxsize=None)
def dt_arg(optional: bool = False) -> st.SearchStrategy:
    return real(positive_in(5e-3, 0.05), ok=(0.01, 0.02, 0.025), extreme=(1e-300, 1e300, 0.5),
                optional=optional)


@functools.lru_cache(maxsize=None)
def state_arg(optional: bool = False) -> st.SearchStrategy:
    """A state (12,): ok entries in [-1, 1] (m, m/s, rad, rad/s: far from the pitch
    singularity); extreme entries up to 1e300."""
    return array((12,), -1.0, 1.0, optional=optional)


@functools.lru_cache(maxsize=None)
def thrust_arg(optional: bool = False) -> st.SearchStrategy:
    return array((4,), 0.0, 3.0, optional=optional)


@functools.lru_cache(maxsize=None)
def extra_args(positional: bool = False) -> st.SearchStrategy:
    """Unexpected extra arguments: none (ok), or an unknown keyword (goes to `**options`
    where a function has them: a ConfigError there), or for a call that takes no
    positional argument an extra one. (A positional extra where a parameter was left
    out would fill it: not a fault.)"""
    faults = [(1, st.just(((), {"bogus": 1})))]
    if positional:
        faults.append((1, st.just(((1.0,), {}))))
    return weighted((6, st.just(((), {}))), *faults)


def combine(kinds: List[str]) -> Tuple[str, ...]:
    """The outcomes a call may have, from the kinds of its arguments."""
    ks = set(kinds)
    doc = ("ConfigError", "SolverError")
    if "type" in ks:
        return ("TypeError", "ConfigError", "SolverError") if "extreme" in ks else ("TypeError", "ConfigError")
    if "bad" in ks:
        return ("ConfigError", "SolverError") if "extreme" in ks else ("ConfigError",)
    if "os" in ks:
        return ("OSError",)
    if "huge" in ks:
        return doc if ("extreme" in ks or "slow" in ks) else ("SizeLimitError",)
    if "extreme" in ks:
        return ("ok",) + doc
    if "edge" in ks:  # within 2x of a size limit: refused or run (and interrupted)
        return ("ok", "SizeLimitError")
    return ("ok",)


# ------------------------------------------------------------------- a call
@dataclass
class Call:
    """One fuzzed call: what to run, its arguments (for the report) and what it may do."""

    label: str
    run: Callable[[], Any]
    args: Dict[str, Any]
    allowed: Tuple[str, ...]
    check: Optional[Callable[[Any], None]] = None  # extra checks of a result
    after: Optional[Callable[[str], None]] = None  # follow-up, given the outcome
    must_interrupt: bool = False  # a call made to outlast the watchdog


def call_with(label, fn, kinds_and_args: Dict[str, Arg], extra=((), {}), positional=(),
              check=None, after=None, force: Optional[Tuple[str, ...]] = None) -> Call:
    """fn(*positional values, **keyword values, *extra) with the outcome from the kinds.
    Arguments whose value is the `OMIT` marker are left out (their default applies)."""
    pos = [a.value for a in positional]
    kw = {k: a.value for k, a in kinds_and_args.items() if a.value is not OMIT}
    kinds = [a.kind for a in positional] + [a.kind for a in kinds_and_args.values()]
    xpos, xkw = extra
    if xpos or xkw:
        kinds.append("type")
    allowed = force or combine(kinds)
    shown = {f"#{i}": a for i, a in enumerate(positional)}
    shown.update(kinds_and_args)
    if xpos or xkw:
        shown["extra"] = Arg(extra, "type")
    return Call(label, lambda: fn(*pos, *xpos, **kw, **xkw), shown, allowed, check, after)


OMIT = object()


def maybe(strategy) -> st.SearchStrategy:
    """The argument, or left out (its default, which is ok)."""
    return weighted((3, strategy), (1, st.just(Arg(OMIT, "ok"))))


# ------------------------------------------------------------- result checks
def assert_finite(value, where="result", depth=0):
    """No NaN or inf anywhere in a result (arrays, floats, tuples, dicts, quadrs objects)."""
    if depth > 6:
        return
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fc":
            assert np.all(np.isfinite(value)), f"{where} has NaN or inf: {value}"
        elif value.dtype.kind not in "biu":
            raise AssertionError(f"{where} has dtype {value.dtype}")
    elif isinstance(value, float):
        assert math.isfinite(value), f"{where} = {value}"
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            assert_finite(v, f"{where}[{i}]", depth + 1)
    elif isinstance(value, dict):
        for k, v in value.items():
            assert_finite(v, f"{where}[{k!r}]", depth + 1)
    elif isinstance(value, (quadrs.SimResult, quadrs.BoundResult, quadrs.EnvelopeResult)):
        for name in dir(value):
            if not name.startswith("_") and not callable(getattr(value, name)):
                assert_finite(getattr(value, name), f"{where}.{name}", depth + 1)
    elif isinstance(value, (quadrs.Lqr, quadrs.Ndi, quadrs.Andi, quadrs.Mpc, quadrs.WindUkf,
                            quadrs.Params)):
        for name in dir(value):
            if not name.startswith("_") and not callable(getattr(value, name)):
                assert_finite(getattr(value, name), f"{where}.{name}", depth + 1)


# ------------------------------------------------------------- the watchdog
class Watchdog:
    """SIGALRM after WATCHDOG s; its handler sends SIGINT, which Python turns into
    KeyboardInterrupt at the next signal check, exactly as for a Ctrl-C. The latency is
    measured from the kernel's alarm (armed time + WATCHDOG), so a call that does not
    check for signals shows its whole delay (the Python-level handler only runs at a
    check, like the one that raises KeyboardInterrupt)."""

    def __init__(self):
        self.fired_at: Optional[float] = None
        self.deadline = 0.0
        signal.signal(signal.SIGALRM, self._alarm)

    def _alarm(self, signum, frame):
        self.fired_at = self.deadline
        os.kill(os.getpid(), signal.SIGINT)

    def run(self, fn):
        """(outcome name, value or exception, latency from the signal to KI or None).
        "lost_interrupt": the signal went out while the call ran, the call ended another
        way and no KeyboardInterrupt followed within KI_WITHIN; "stray_interrupt": a
        KeyboardInterrupt without the watchdog."""
        self.fired_at = None
        outcome, value, t_end = None, None, None
        try:
            self.deadline = time.monotonic() + WATCHDOG
            signal.setitimer(signal.ITIMER_REAL, WATCHDOG)
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("error")  # a warning from a call is a finding too
                    value = fn()
                outcome = "ok"
            except KeyboardInterrupt as e:
                outcome, value = "KeyboardInterrupt", e
            except BaseException as e:  # noqa: BLE001 - classified by the caller
                outcome, value = exc_name(e), e
            t_end = time.monotonic()
            signal.setitimer(signal.ITIMER_REAL, 0)
            if outcome != "KeyboardInterrupt" and self.fired_at is not None:
                time.sleep(KI_WITHIN)  # a pending KeyboardInterrupt interrupts this sleep
                return "lost_interrupt", value, None
        except KeyboardInterrupt as e:
            # raised in this wrapper, just after the call ended
            signal.setitimer(signal.ITIMER_REAL, 0)
            if self.fired_at is None:
                return "stray_interrupt", e, None
            return "KeyboardInterrupt", e, time.monotonic() - self.fired_at
        if outcome == "KeyboardInterrupt":
            if self.fired_at is None:
                return "stray_interrupt", value, None
            return outcome, value, t_end - self.fired_at
        return outcome, value, None


TREE = ("QuadrsError", "ConfigError", "DimensionError", "SizeLimitError", "SolverError",
        "InternalError")


def exc_name(e: BaseException) -> str:
    """The class a raised exception counts as: the quadrs class, or a builtin name."""
    t = type(e)
    if t.__module__ == "quadrs" and t.__name__ in TREE:
        return t.__name__
    return f"{t.__module__}.{t.__name__}" if t.__module__ != "builtins" else t.__name__


def matches(outcome: str, allowed: Tuple[str, ...]) -> bool:
    """ConfigError admits its subclasses; OSError its builtin subclasses."""
    if outcome in allowed:
        return True
    if "ConfigError" in allowed and outcome in ("DimensionError", "SizeLimitError"):
        return True
    if "OSError" in allowed and outcome in ("FileNotFoundError", "NotADirectoryError",
                                            "PermissionError", "IsADirectoryError"):
        return True
    return False


class Recorder:
    def __init__(self):
        self.stats: Dict[str, Dict[str, Any]] = {}
        self.dog = Watchdog()

    def entry(self, name):
        return self.stats.setdefault(name, {"examples": 0, "outcomes": {}, "interrupted": 0,
                                            "max_latency": 0.0, "max_call": 0.0})

    def execute(self, name: str, c: Call):
        s = self.entry(name)
        s["examples"] += 1
        t0 = time.monotonic()
        outcome, value, latency = self.dog.run(c.run)
        s["max_call"] = max(s["max_call"], time.monotonic() - t0)
        key = outcome if outcome != "ok" else "ok"
        s["outcomes"][key] = s["outcomes"].get(key, 0) + 1
        what = f"{c.label} with {c.args}: "
        if c.must_interrupt:
            assert outcome == "KeyboardInterrupt", what + f"{outcome}, not interrupted"
        if outcome == "KeyboardInterrupt":
            s["interrupted"] += 1
            assert latency is not None, what + "KeyboardInterrupt without the watchdog"
            s["max_latency"] = max(s["max_latency"], latency)
            assert latency < KI_WITHIN, what + f"KeyboardInterrupt {latency:.2f} s after SIGINT"
            return
        assert outcome not in ("lost_interrupt", "stray_interrupt"), what + outcome
        if not matches(outcome, c.allowed):
            detail = "".join(traceback.format_exception_only(type(value), value)).strip() \
                if isinstance(value, BaseException) else ""
            raise AssertionError(what + f"{outcome} ({detail}); allowed: {c.allowed}")
        if isinstance(value, BaseException) and outcome != "ok":
            assert str(value).strip() or outcome == "TypeError", what + f"empty message ({outcome})"
        if outcome == "ok":
            assert_finite(value, c.label)
            if c.check is not None:
                c.check(value)
        if c.after is not None:
            c.after(outcome)


# ------------------------------------------------------------------ option pools
def opt(ok, bad=(), extreme=(), typ=("x", None, Obj())) -> st.SearchStrategy:
    parts = [(4, fixed("ok", *ok))]
    if bad:
        parts.append((2, fixed("bad", *bad)))
    if extreme:
        parts.append((1, fixed("extreme", *extreme)))
    if typ:
        parts.append((1, fixed("type", *typ)))
    return mostly_ok(weighted(*parts))


NAN, INF = math.nan, math.inf
BOOL = dict(ok=(True, False), typ=(1, "yes", None, 1.0))
VEC3_GAIN = dict(ok=([2.0, 2.0, 2.0], 1.5, np.array([1.0, 2.0, 3.0])),
                 bad=([0.0, 1.0, 1.0], [-1.0] * 3, [1.0, 1.0], NAN, "kp"), extreme=(1e300, 1e-300))
VEC3_NONNEG = dict(ok=([0.0, 0.0, 0.0], 0.5), bad=([-1.0] * 3, [1.0] * 4, INF), extreme=(1e300,))
NONNEG = dict(ok=(0.0, 1.0), bad=(-1.0, NAN, INF), extreme=(1e300, 1e-300))
Q = dict(ok=([1.0] * 12, 5.0, np.arange(1.0, 13.0)), bad=([-1.0] * 12, [1.0] * 11, [NAN] * 12),
         extreme=([1e300] * 12, [0.0] * 12))
R = dict(ok=([1e-3] * 4, 0.01), bad=([0.0] * 4, [-1.0] * 4, [1.0] * 3), extreme=([1e300] * 4, [1e-300] * 4))

TILT = dict(ok=(0.5, 1.0, 1.24), bad=(0.0, 1.25, -1.0, NAN))
RATE = dict(ok=(5.0, 8.0), bad=(0.0, -1.0, NAN, INF), extreme=(1e300, 1e-300))
CONTROLLER_OPTIONS = {
    "lqr": {"q": Q, "r": R, "form": dict(ok=("envelope", "report"), bad=("lqr", "")),
            "max_tilt": TILT, "max_rate": RATE, "max_yaw_rate": RATE,
            "max_correction_speed": dict(ok=(3.0, 1.0), bad=(0.0, -1.0, NAN, INF),
                                         extreme=(1e300, 1e-300))},
    "ndi": {
        "kp": VEC3_GAIN, "kv": VEC3_GAIN, "ki": VEC3_NONNEG, "att_kp": VEC3_GAIN,
        "att_kd": VEC3_GAIN, "att_ki": VEC3_NONNEG, "integral_limit": NONNEG,
        "max_correction_speed": NONNEG, "att_integral_limit": NONNEG,
        "max_tilt": dict(ok=(0.5, 1.0), bad=(0.0, 1.5, -1.0, NAN)),
        "min_vertical_force": dict(ok=(0.5, 1.0), bad=(0.0, 1.5, NAN)),
        "max_rate": RATE, "max_yaw_rate": RATE,
        "accel_filter_hz": dict(ok=(0.0, 10.0), bad=(-1.0, NAN, INF), extreme=(1e300, 1e-300)),
        "attitude_feedforward": BOOL,
    },
    "mpc": {
        "horizon": dict(ok=(1, 2, 5, 10, 20), bad=(0, -1, 10001, 2**70), typ=(2.5, "5", None)),
        "state_constraints": BOOL, "vz_soft": BOOL, "relative_to_reference": BOOL,
        "iterative_refinement": BOOL, "fast_path": BOOL, "offset_free": BOOL,
        "vz_max": dict(ok=(1.5, 3.0), bad=(0.0, -1.0, NAN, INF), extreme=(1e300, 1e-300)),
        "soft_penalty": dict(ok=(1e4, 100.0), bad=(0.0, -1.0, NAN), extreme=(1e300, 1e-300)),
        "tol": dict(ok=(1e-8, 1e-11), bad=(0.0, 1.0, 2.0, NAN), extreme=(1e-300, 0.5)),
        "max_iter": dict(ok=(50, 100), bad=(0, -1, 2**40), extreme=(1,)),
        "deadline": dict(ok=(INF, 0.01), bad=(0.0, -1.0, NAN), extreme=(1e-12, 1e-6)),
        "time_limit": dict(ok=(INF, 0.01), bad=(0.0, -1.0, NAN), extreme=(1e-12,)),
        "max_work": dict(ok=(0, 1000), bad=(-1, 10**13), extreme=(1, 3)),
        "max_shift": dict(ok=(0, 4, 1000), bad=(-1, 2.5), extreme=(2**40,)),
        "admm_max_iter": dict(ok=(0, 200), bad=(-1,), extreme=(10**5,)),
        "ipm_max_iter": dict(ok=(0, 60), bad=(-1,), extreme=(10**5,)),
        "admm_sigma": dict(ok=(10.0, 1.0), bad=(0.0, NAN), extreme=(1e300, 1e-300)),
        "q": Q, "r": R,
        "tilt_constraints": BOOL, "rate_constraints": BOOL, "heading_frame": BOOL,
        "tilt_compensation": BOOL, "exact_attitude": BOOL,
        "max_tilt": TILT, "max_rate": RATE, "max_yaw_rate": RATE,
        "envelope_penalty": dict(ok=(1e6, 1e3), bad=(0.0, -1.0, NAN, INF), extreme=(1e300, 1e-300)),
        "max_yaw_error": dict(ok=(0.5, math.pi), bad=(0.0, 3.2, -1.0, NAN)),
        "max_position_error": dict(ok=(3.0, INF), bad=(0.0, -1.0, NAN), extreme=(1e300, 1e-300)),
        "max_vertical_speed": dict(ok=(5.0, INF), bad=(0.0, 1.9, -1.0, NAN), extreme=(2.0, 1e300)),
    },
    "open_loop": {"thrust": dict(ok=(1.0, [1.0, 1.0, 1.2, 0.9], 0.5),
                                 bad=(-1.0, [1.0, 2.0], NAN), extreme=(1e300,))},
}
CONTROLLER_OPTIONS["andi"] = dict(
    CONTROLLER_OPTIONS["ndi"],
    measurement=dict(ok=("full", "report"), bad=("gps", "")),
    wind_compensation=BOOL,
    wind_model=dict(ok=("integrated", "random_walk"), bad=("gauss", "")),
)
CONTROLLERS = ("lqr", "ndi", "andi", "mpc", "open_loop")
OPTION_STRATEGIES = {c: {n: opt(**spec) for n, spec in pool.items()}
                     for c, pool in CONTROLLER_OPTIONS.items()}


@st.composite
def controller_options(draw, controller: str, at_most: int = 2) -> Dict[str, Arg]:
    """Up to `at_most` options of `controller` (unknown controller: of lqr), sometimes
    one of another controller's or a misspelt one (bad)."""
    pool = OPTION_STRATEGIES.get(controller, OPTION_STRATEGIES["lqr"])
    names = draw(st.lists(st.sampled_from(sorted(pool)), max_size=at_most, unique=True))
    out = {n: draw(pool[n]) for n in names}
    if "deadline" in out and "time_limit" in out:  # the alias and its name: refused together
        out["time_limit"] = Arg(out["time_limit"].value, "bad")
    odd = draw(st.sampled_from(["none"] * 6 + ["foreign", "typo"]))
    if odd == "typo":
        out["horizn"] = Arg(3, "bad")
    elif odd == "foreign":
        others = {k for c, p in CONTROLLER_OPTIONS.items() if c != controller for k in p} - set(pool)
        if others:
            out[draw(st.sampled_from(sorted(others)))] = Arg(1.0, "bad")
    return out


# -------------------------------------------------------------- run settings
LOG_BYTES_PER_STEP = 329  # SimLog: t, compute_time, 2 states, 2 inputs, 2 forces, a bool (+ wind_est)
MAX_LOG_BYTES = 2 << 30  # stated per-run limit (README)


def round_half_up(x: float) -> int:
    """Rust's f64::round for x >= 0 (Python's round() rounds halves to even)."""
    return math.floor(x + 0.5)


def whole_substeps(rate: float, plant_dt: float) -> bool:
    r = 1.0 / (rate * plant_dt)
    n = round(r) if math.isfinite(r) else 0
    return math.isfinite(r) and n >= 1 and abs(r - n) < 1e-9 * n


def run_kind(duration: Any, rate: Any, plant_dt: float, ok_seconds: float) -> str:
    """The kind of a (duration, control rate) pair: bad, huge (log over the limit),
    edge (within 2x of the limit: either), slow, or ok."""
    for v in (duration, rate):
        if isinstance(v, (str, bytes, list, dict, complex, type(None), Obj, np.ndarray)) \
                or type(v) is object:
            return "type"
        if isinstance(v, int) and abs(v) > 10**300:
            return "bad"
    d, r = float(duration), float(rate)
    if not (math.isfinite(d) and d > 0 and math.isfinite(r) and r > 0):
        return "bad"
    if not whole_substeps(r, plant_dt):
        return "bad"
    steps = round_half_up(d * r) if d * r < 1e300 else math.inf
    if steps < 1:
        return "bad"
    bytes_ = steps * LOG_BYTES_PER_STEP
    if bytes_ > 2 * MAX_LOG_BYTES:
        return "huge"
    if bytes_ > MAX_LOG_BYTES / 2:
        return "edge"
    substeps = round_half_up(1.0 / (r * plant_dt))
    return "ok" if d <= ok_seconds and steps * substeps <= 200_000 else "slow"


DURATIONS_OK = (0.02, 0.1, 0.5, 1.0, 2.0)
DURATIONS_ODD = (1e7, 1e9, 1e300, 1e5, 0.001, 0.0, -1.0, NAN, INF, 10**400, "1", None)
RATES_OK = (50.0, 100.0, 25.0, 250.0, 50)
RATES_ODD = (33.0, 0.0, -50.0, NAN, INF, 1e-300, 1e300, "50", None)


@st.composite
def duration_and_rate(draw):
    d = draw(weighted((5, st.sampled_from(DURATIONS_OK)), (2, st.sampled_from(DURATIONS_ODD)),
                      (1, st.floats(allow_nan=True, allow_infinity=True))))
    r = draw(weighted((6, st.sampled_from(RATES_OK)), (1, st.sampled_from(RATES_ODD)),
                      (1, st.floats(1.0, 1000.0))))
    return d, r


@st.composite
def scenario_options(draw, wind: Arg) -> Tuple[Dict[str, Arg], float]:
    """Up to two scenario keywords of simulate; returns them and the plant step."""
    names = draw(st.lists(st.sampled_from(
        ["params", "controller_params", "x0", "plant_dt", "sensor_noise", "reference",
         "noise_sigma", "band_rms", "band_cutoff", "t0", "motor_tau", "monitor"]),
        max_size=2, unique=True))
    out: Dict[str, Arg] = {}
    plant_dt = 1e-3
    for n in names:
        if n in ("params", "controller_params"):
            a = draw(params_arg(optional=False))
            out[n] = Arg(a.value, "type") if a.value is None else a
        elif n == "x0":
            out[n] = draw(array((12,), -1.0, 1.0))
        elif n == "plant_dt":
            a = draw(weighted((4, fixed("ok", 1e-3, 5e-4, 2e-3)),
                              (2, fixed("bad", 3e-3, 0.0, -1e-3, NAN)),
                              (1, fixed("slow", 1e-9, 1e-12)), (1, fixed("type", "1e-3", None))))
            if a.kind in ("ok", "slow"):
                plant_dt = a.value
            out[n] = a
        elif n == "sensor_noise":
            out[n] = weighted((4, fixed("ok", None, True, False, {"position": 0.01, "rate": 0.0})),
                              (2, fixed("bad", {"gps": 1.0}, {"position": -1.0}, {"angle": NAN},
                                        "loud", {"position": "x"})),
                              (1, fixed("extreme", {"velocity": 1e300})))
            out[n] = draw(out[n])
        elif n == "reference":
            out[n] = draw(reference_arg(run=True).filter(lambda a: a.value is not None))
        elif n == "t0":
            out[n] = draw(opt(ok=(0.0, 12.5, 60), bad=(-1.0, NAN, INF, 10**400), extreme=(1e300,),
                              typ=("x", None)))
        elif n == "motor_tau":
            out[n] = draw(opt(ok=(0.0, 0.03), bad=(-0.01, NAN, INF, 10**400), extreme=(1e300, 1e-300),
                              typ=("x", None)))
        elif n == "monitor":
            out[n] = draw(opt(**BOOL))
        elif n == "noise_sigma":
            a = draw(opt(ok=(0.0, 0.3), bad=(-0.1, NAN, INF), extreme=(1e300,), typ=("x", None)))
            if a.kind in ("ok", "extreme") and wind.value == "band":
                a = Arg(a.value, "bad")  # noise_sigma does not apply to the band wind
            out[n] = a
        else:  # band_rms, band_cutoff
            a = draw(opt(ok=([1.0, 1.0, 0.5],) if n == "band_rms" else (0.5, 2.0),
                         bad=([1.0, 1.0], [NAN] * 3) if n == "band_rms" else (0.0, -1.0, NAN),
                         extreme=([1e300] * 3,) if n == "band_rms" else (1e300,),
                         typ=("x",)))
            if a.kind in ("ok", "extreme") and wind.value != "band":
                a = Arg(a.value, "bad")  # applies only to the band wind
            out[n] = a
    return out, plant_dt


@functools.lru_cache(maxsize=None)
def controller_arg(ok=CONTROLLERS, bad=("pid", "")) -> st.SearchStrategy:
    return mostly_ok(weighted((6, fixed("ok", *ok)), (1, fixed("bad", *bad)), (1, fixed("type", 3, None))))


@functools.lru_cache(maxsize=None)
def wind_arg() -> st.SearchStrategy:
    return mostly_ok(weighted((6, fixed("ok", "none", "sine", "band", "noise")), (1, fixed("bad", "gale", "")),
                    (1, fixed("type", 1, None))))


@st.composite
def simulate_kwargs(draw, ok_seconds: float = 2.0) -> Dict[str, Arg]:
    """Every argument of one simulate() call, the controller included, as Args."""
    ctrl = draw(controller_arg())
    wind = draw(wind_arg())
    d, r = draw(duration_and_rate())
    scen, plant_dt = draw(scenario_options(wind))
    kind = run_kind(d, r, plant_dt, ok_seconds)
    out = {"controller": ctrl, "duration": Arg(d, kind), "control_rate": Arg(r, kind),
           "wind": wind, "seed": draw(seed_arg())}
    out.update(scen)
    out.update(draw(controller_options(ctrl.value if ctrl.kind == "ok" else "lqr")))
    return out


# ----------------------------------------------------------------- the entries
ENTRIES: Dict[str, Tuple[Callable[[], st.SearchStrategy], int]] = {}


def entry(name: str, examples: int):
    def deco(f):
        ENTRIES[name] = (f, examples)
        return f
    return deco


def shape(*shapes):
    def check(v):
        got = v.shape if isinstance(v, np.ndarray) else tuple(a.shape for a in v)
        want = shapes[0] if len(shapes) == 1 else shapes
        assert got == want, f"shape {got}, expected {want}"
    return check


@entry("available_controllers", 10)
def _():
    def check(v):
        assert v == list(CONTROLLERS), v
    return st.builds(lambda extra: call_with("available_controllers", quadrs.available_controllers,
                                             {}, extra, check=check), extra_args(True))


@entry("dynamics", 300)
def _():
    return st.builds(lambda x, u, w, p, extra: call_with(
        "dynamics", quadrs.dynamics, dict(x=x, u=u, wind=w, params=p), extra, check=shape((12,))),
        state_arg(), thrust_arg(), maybe(array((3,), -5.0, 5.0, optional=True)), maybe(params_arg()),
        extra_args())


@entry("rk4_step", 300)
def _():
    return st.builds(lambda x, u, dt, w, p, extra: call_with(
        "rk4_step", quadrs.rk4_step, dict(x=x, u=u, dt=dt, wind=w, params=p), extra,
        check=shape((12,))),
        state_arg(), thrust_arg(), real(positive_in(1e-4, 0.02), ok=(1e-3, 0.01),
                                        extreme=(1e300, 1e-300, 1.0)),
        maybe(array((3,), -5.0, 5.0, optional=True)), maybe(params_arg()), extra_args())


@entry("figure8", 300)
def _():
    def t_kind(v):
        return "bad" if not math.isfinite(v) or v < 0 else ("ok" if v <= 1e6 else "extreme")
    return st.builds(lambda t, a, w, tau, extra: call_with(
        "figure8", quadrs.figure8, dict(t=t, amplitude=a, omega=w, tau=tau), extra,
        check=shape((3,), (3,), (3,))),
        real(t_kind, ok=(0.0, 1.0, 12.5, 100.0), extreme=(1e300,), ints=(0, 5, -1)),
        maybe(real(positive_in(0.1, 100.0), ok=(20.0, 5.0), extreme=(1e300, 1e-300))),
        maybe(real(finite_in(-2.0, 2.0), ok=(math.pi / 10, 0.5, -1.0), extreme=(1e200, -1e300))),
        maybe(real(positive_in(0.1, 100.0), ok=(10.0, 1.0), extreme=(1e-320, 1e300))),
        extra_args())


@entry("linearize_hover", 150)
def _():
    return st.builds(lambda p, yaw, extra: call_with(
        "linearize_hover", quadrs.linearize_hover, dict(params=p, yaw=yaw), extra,
        check=shape((12, 12), (12, 4))),
        maybe(params_arg()), maybe(real(finite_in(-10.0, 10.0), ok=(0.0, 0.7, -2.0),
                                        extreme=(1e300,))), extra_args())


@entry("discretize", 200)
def _():
    return st.builds(lambda a, b, dt, extra: call_with(
        "discretize", quadrs.discretize, dict(A=a, B=b, dt=dt), extra,
        check=shape((12, 12), (12, 4))),
        array((12, 12), -1.0, 1.0), array((12, 4), -1.0, 1.0),
        real(positive_in(1e-3, 0.1), ok=(0.02, 0.001), extreme=(1e300, 1e-300, 50.0)), extra_args())


@entry("observability_rank", 80)
def _():
    def check(v):
        assert isinstance(v, int) and 0 <= v <= 15, v
    return st.builds(lambda m, p, extra: call_with(
        "observability_rank", quadrs.observability_rank, dict(measurement=m, params=p), extra,
        check=check), text(("report", "full")), maybe(params_arg()), extra_args())


def sim_result_check(kwargs):
    def check(r):
        assert isinstance(r, quadrs.SimResult)
        n = len(r)
        assert n >= 1 and r.x.shape == (n, 12) and r.t.shape == (n,)
        if not r.diverged:
            d, rate = float(kwargs["duration"].value), float(kwargs["control_rate"].value)
            assert n == round_half_up(d * rate), (n, d, rate)
    return check


@entry("simulate", 300)
def _():
    def build(kw, extra):
        ctrl = kw.pop("controller")
        return call_with("simulate", quadrs.simulate, kw, extra, positional=(ctrl,),
                         check=sim_result_check(kw))
    return st.builds(build, simulate_kwargs(), extra_args())


HAVE_DASK = importlib.util.find_spec("distributed") is not None


def client_arg() -> st.SearchStrategy:
    """`client=`: None (a local run) or, where Dask is installed (without it any client is
    an ImportError, tested in test_distributed.py), something that is not a Client. A real
    cluster is tested in test_distributed.py (it takes seconds to start)."""
    wrong = [(1, fixed("type", "tcp://127.0.0.1:8786", Obj(), 5))] if HAVE_DASK else []
    return weighted((8, fixed("ok", None)), *wrong)


def progress_arg() -> st.SearchStrategy:
    return weighted((6, fixed("ok", None, False)), (1, fixed("ok", True)),
                    (1, fixed("type", "yes", 1, 2.0)))


def batch_size_arg() -> st.SearchStrategy:
    return weighted((6, fixed("ok", None, 1, 3, 10**30)), (1, fixed("bad", 0, -2, 10**400)),
                    (1, fixed("type", 1.5, "2", [1])))


@st.composite
def sweep_options(draw) -> Dict[str, Arg]:
    """client=, progress= and batch_size= of simulate_many, envelope and ultimate_bound."""
    rare = functools.partial(mostly_ok, weight=12)  # added to calls that have odd arguments
    return {"client": draw(maybe(rare(client_arg()))),
            "progress": draw(maybe(rare(progress_arg()))),
            "batch_size": draw(maybe(rare(batch_size_arg())))}


@st.composite
def sweep(draw):
    """simulate_many's configs and workers."""
    special = draw(st.sampled_from(["list"] * 8 + ["valid"] * 8 + ["return"] * 3 +
                                   ["repeat", "wide", "text", "number", "none"]))
    kinds: List[str] = []
    failing: List[int] = []
    if special == "return":  # errors="return": valid configurations and failing ones in place
        configs = []
        for i in range(draw(st.integers(1, 4))):
            bad = draw(st.sampled_from([None, None, dict(controller="pid"),
                                        dict(controller="lqr", duration=-1.0),
                                        dict(controller="lqr", duration=0.1, bogus=1),
                                        dict(controller="lqr", duration=1e9), [1]]))
            if bad is None:
                configs.append(dict(controller=draw(st.sampled_from(("lqr", "ndi", "open_loop"))),
                                    duration=0.3, seed=i))
            else:
                configs.append(bad)
                failing.append(i)
    elif special == "valid":  # ok configurations only: compared with serial runs
        configs = draw(st.lists(st.builds(
            lambda c, d, w, seed: dict(controller=c, duration=d, wind=w, seed=seed,
                                       **({"horizon": 5} if c == "mpc" else {})),
            st.sampled_from(CONTROLLERS), st.sampled_from((0.02, 0.3, 1.0)),
            st.sampled_from(("none", "sine", "band", "noise")), st.integers(0, 2**64 - 1)),
            max_size=4))
    elif special == "repeat":  # a million one-step runs: over the 8 GiB sweep limit (1.3 s to parse)
        configs, kinds = itertools.repeat(dict(controller="open_loop", duration=0.02), 10**6), ["huge"]
    elif special == "wide":  # 256 MPCs at N = 10 000 at once: over the limit
        configs, kinds = [dict(controller="mpc", horizon=10000, duration=0.02)] * 256, ["huge"]
    elif special in ("text", "number", "none"):
        configs, kinds = {"text": "abc", "number": 5, "none": None}[special], ["type"]
    else:
        configs = []
        for _ in range(draw(st.integers(0, 3))):
            kw = draw(simulate_kwargs(ok_seconds=1.0))
            d = {}
            for k, a in kw.items():
                d[k] = a.value
                kinds.append(a.kind)
            if draw(st.integers(0, 9)) == 0:
                d = [d]  # not a dict
                kinds.append("type")
            configs.append(d)
    workers = draw(weighted((6, fixed("ok", None, 1, 2)), (1, fixed("bad", 0, -3)),
                            (1, fixed("huge", 257, 10**6, 2**100, 2**300)),
                            (1, fixed("type", 1.5, "2", [1]))))
    if special == "wide" and workers.kind == "ok":
        workers = Arg(256, "ok")
    if special == "return":
        errors = Arg("return", "ok")
    else:
        errors = draw(maybe(mostly_ok(weighted(
            (6, fixed("ok", "raise")), (1, fixed("bad", "ignore", "")), (1, fixed("type", None, 1))),
            weight=12)))
    return configs, kinds, workers, errors, failing


@entry("simulate_many", 150)
def _():
    def build(sw, opts, extra):
        configs, kinds, workers, errors, failing = sw
        kw = dict(opts, errors=errors)
        given = {k: a.value for k, a in kw.items() if a.value is not OMIT}
        allowed = combine(kinds + [workers.kind] + [a.kind for a in kw.values()] +
                          (["type"] if extra[0] or extra[1] else []))

        def check(rs):
            assert isinstance(rs, list) and len(rs) == len(configs)
            # in order and identical to one-by-one runs (but for the measured compute times);
            # with errors="return", each failing configuration's error in its place
            for i, (cfg, r) in enumerate(zip(configs, rs)):
                if i in failing:
                    assert isinstance(r, (quadrs.ConfigError, TypeError)), (i, r)
                    assert str(r).startswith(f"configs[{i}]: "), (i, str(r))
                    continue
                assert isinstance(r, quadrs.SimResult), (i, r)
                cfg = dict(cfg)
                one = quadrs.simulate(cfg.pop("controller"), **cfg)
                for k in ("x", "u", "wind", "x_ref"):
                    assert np.array_equal(getattr(r, k), getattr(one, k)), k
        return Call("simulate_many",
                    lambda: quadrs.simulate_many(configs, workers.value, *extra[0], **given, **extra[1]),
                    {"configs": Arg(configs if isinstance(configs, (list, str, int, type(None)))
                                    else "repeat(...)", next((k for k in kinds if k != "ok"), "ok")),
                     "workers": workers, **kw, "extra": extra}, allowed, check)
    return st.builds(build, sweep(), sweep_options(), extra_args())


def workers_arg() -> st.SearchStrategy:
    """`workers=` of envelope and ultimate_bound (threads, 1..=256)."""
    return mostly_ok(weighted(
        (4, fixed("ok", None, 1, 2)), (2, fixed("bad", 0, -3)), (1, fixed("huge", 257, 2**100)),
        (1, fixed("type", 1.5, "2"))))


@st.composite
def bound_kwargs(draw) -> Dict[str, Arg]:
    ctrl = draw(controller_arg(ok=("lqr", "ndi", "mpc", "andi"), bad=("open_loop", "pid")))
    sigmas = draw(mostly_ok(weighted(
        (5, fixed("ok", [0.01], (0.0, 0.02), np.array([0.005]))),
        (1, fixed("extreme", [1e300], [50.0])),
        (2, fixed("bad", [], [-0.1], [NAN], [[0.01]], "abc", [10**400])),
        (1, fixed("type", None, 5, Obj())),
        (1, fixed("slow", [0.01] * 2000)),
    )))
    duration = draw(weighted((8, st.sampled_from((6.0, 8.0))), (1, st.sampled_from(
        (3.0, 1e12, 1e300, 5000.0, 0.0, -1.0, NAN, 10**400, "6", None)))))
    settle = draw(weighted((6, st.sampled_from((OMIT, 1.0, 2.0))), (1, st.sampled_from(
        (7.5, -1.0, NAN, 1e300, "1")))))
    s = 5.0 if settle is OMIT else settle
    if isinstance(duration, (str, type(None))) or isinstance(settle, str):
        kind = "type"
    elif isinstance(duration, int) and duration > 10**300:
        kind = "bad"
    elif not (math.isfinite(duration) and duration > 0 and math.isfinite(s) and 0 <= s < duration):
        kind = "bad"
    elif duration * 50 * LOG_BYTES_PER_STEP > 2 * MAX_LOG_BYTES:
        kind = "huge"
    elif duration > 10:
        kind = "slow"
    else:
        kind = "ok"
    out = {"controller": ctrl, "sigmas": sigmas, "duration": Arg(duration, kind),
           "settle": Arg(settle, kind), "seed": draw(maybe(seed_arg())),
           "workers": draw(maybe(workers_arg())), **draw(sweep_options()),
           "hover": draw(maybe(weighted(
               (4, fixed("ok", None, (0.0, 0.0, 10.0), [1.0, 2.0, 3.0])),
               (1, fixed("extreme", (9000.0, 0.0, 0.0))),
               (2, fixed("bad", (1e5, 0.0, 0.0), (NAN, 0.0, 0.0), (1.0, 2.0))),
               (1, fixed("type", "x", Obj())))))}
    opts = draw(controller_options(ctrl.value if ctrl.kind == "ok" else "lqr", at_most=1))
    if ctrl.value == "andi" and "measurement" in opts and opts["measurement"].value == "report":
        opts["measurement"] = Arg("report", "bad")  # no position feedback: no bound
    out.update(opts)
    return out


@entry("ultimate_bound", 100)
def _():
    def build(kw, extra):
        ctrl, sigmas = kw.pop("controller"), kw.pop("sigmas")

        def check(b):
            assert isinstance(b, quadrs.BoundResult) and b.p.shape == (12, 12)
            assert b.sigma.shape == b.bound.shape == b.mean_v.shape == (len(np.ravel(sigmas.value)),)
            assert np.all(b.bound >= b.mean_v - 1e-12 * np.abs(b.mean_v))
        return call_with("ultimate_bound", quadrs.ultimate_bound, kw, extra,
                         positional=(ctrl, sigmas), check=check)
    return st.builds(build, bound_kwargs(), extra_args())


# --------------------------------------------------------- classes: helpers
REFUSED = ("ConfigError", "DimensionError", "SizeLimitError", "TypeError")
DOCUMENTED = REFUSED + ("SolverError",)


def quietly(f):
    """Run a history step: documented errors are fine (the object must survive them)."""
    try:
        f()
    except BaseException as e:  # noqa: BLE001
        if exc_name(e) not in DOCUMENTED:
            raise AssertionError(f"history step raised {exc_name(e)}: {e}") from e


@dataclass
class Stateful:
    """A class whose methods change the object: variants to build it, the operations a
    history is made of, and a probe (an ok call whose result shows the object's state)."""

    cls: type
    variants: Dict[str, Callable[[], Any]]
    ops: Dict[str, Callable[[], st.SearchStrategy]]  # method -> strategy of kwargs (Args)
    probe: Callable[[Any], Any]

    def op_strategy(self, m):
        cache = self.__dict__.setdefault("_cache", {})
        if m not in cache:
            cache[m] = self.ops[m]()
        return cache[m]

    @st.composite
    def instance(draw, self, history=True):
        label = draw(st.sampled_from(sorted(self.variants)))
        steps = draw(st.lists(st.tuples(st.sampled_from(sorted(self.ops)),
                                        st.integers(0, 10**9)), max_size=3 if history else 0))
        steps = [(m, draw(self.op_strategy(m))) for m, _ in steps]

        def build():
            obj = self.variants[label]()
            for m, kw in steps:
                quietly(lambda: getattr(obj, m)(**{k: a.value for k, a in kw.items()
                                                   if a.value is not OMIT}))
            return obj
        return label, steps, build


def probe_outcome(probe, obj):
    """The probe's result, or its documented error as (class name, message)."""
    try:
        return probe(obj)
    except BaseException as e:  # noqa: BLE001
        if exc_name(e) not in DOCUMENTED:
            raise
        return ("raised", exc_name(e), str(e))


def probe_equal(a, b):
    """Bit-identical probes (numpy arrays, tuples, floats)."""
    if isinstance(a, tuple) or isinstance(b, tuple):
        return (isinstance(a, tuple) and isinstance(b, tuple) and len(a) == len(b)
                and all(probe_equal(x, y) for x, y in zip(a, b)))
    if isinstance(a, str) or isinstance(b, str):
        return a == b
    return np.array_equal(np.asarray(a), np.asarray(b))


def register_stateful(name: str, spec: Stateful, ctor: Callable[[], st.SearchStrategy],
                      methods: Dict[str, Tuple[Callable[[], st.SearchStrategy], int]],
                      getters: Tuple[str, ...], ctor_examples: int, getter_examples: int = 25):
    ENTRIES[name] = (ctor, ctor_examples)
    for m, (kw_strategy, examples) in methods.items():
        def method_entry(m=m, kw_strategy=kw_strategy):
            def build(inst, kw, extra):
                label, steps, make = inst
                obj, twin = make(), make()

                def after(outcome):
                    # refused input leaves the object exactly as it was (twin: same history)
                    if outcome in REFUSED:
                        a, b = probe_outcome(spec.probe, obj), probe_outcome(spec.probe, twin)
                        assert probe_equal(a, b), f"{name}.{m}: refused input changed the object"
                    # and whatever happened, it still answers finitely or with a documented error
                    try:
                        assert_finite(spec.probe(obj), f"{name} probe after {m}")
                    except BaseException as e:  # noqa: BLE001
                        if exc_name(e) not in DOCUMENTED:
                            raise
                c = call_with(f"{name}.{m}", getattr(obj, m), kw, extra, after=after)
                c.args = {"instance": Arg((label, steps), "ok"), **c.args}
                return c
            return st.builds(build, spec.instance(), kw_strategy(), extra_args(m == "reset"))
        ENTRIES[f"{name}.{m}"] = (method_entry, examples)
    for g in getters:
        def getter_entry(g=g):
            def build(inst):
                label, steps, make = inst
                obj = make()
                return Call(f"{name}.{g}", lambda: getattr(obj, g),
                            {"instance": Arg((label, steps), "ok")}, ("ok",))
            return st.builds(build, spec.instance())
        ENTRIES[f"{name}.{g}"] = (getter_entry, getter_examples)


def kwargs(**strategies) -> Callable[[], st.SearchStrategy]:
    """A strategy of keyword Args; each key left out (default) a quarter of the time."""
    return lambda: st.fixed_dictionaries({k: maybe(v) for k, v in strategies.items()})


def ctor_entry(label, cls, strategy_fn, extra=True):
    def f():
        return st.builds(lambda kw, ex: call_with(label, cls, kw, ex if extra else ((), {})),
                         strategy_fn(), extra_args())
    return f


def gains(controller: str) -> st.SearchStrategy:
    return controller_options(controller, at_most=2)


X_PROBE = np.array([0.3, -0.2, 1.0, 0.1, 0.0, -0.1, 0.02, -0.03, 0.1, 0.0, 0.05, 0.0])


# ------------------------------------------------------------------- Params
PARAM_FIELDS = ("mass", "arm", "ix", "iy", "iz", "kf", "km", "drag", "g")
DEFAULTS = dict(mass=0.468, arm=0.225, ix=4.856e-3, iy=4.865e-3, iz=8.801e-3, kf=2.980e-3,
                km=1.490e-3, drag=0.01, g=9.81)


def field_value(f: str, optional: bool = False) -> st.SearchStrategy:
    """A value of Params field `f` (None means the default in the constructor only)."""
    d = DEFAULTS[f]
    if f in ("km", "drag"):
        def c(v):
            return "bad" if not math.isfinite(v) or v < 0 else ("ok" if v <= 10 * d else "extreme")
        return real(c, ok=(d, 0.0, 2 * d), extreme=(1e300,), ints=(0, 1), optional=optional)
    return real(positive_in(d / 10, d * 10), ok=(d, 2 * d, d / 2), extreme=(1e-300, 1e300),
                ints=(0, 1, -1), optional=optional)


@entry("Params", 200)
def _():
    return st.builds(lambda kw, ex: call_with("Params", quadrs.Params, kw, ex),
                     st.fixed_dictionaries({}, optional={f: field_value(f, optional=True)
                                                         for f in PARAM_FIELDS}),
                     weighted((6, st.just(((), {}))), (1, st.just(((0.5,), {}))),
                              (1, st.just(((), {"masss": 1.0})))))


def params_instance() -> st.SearchStrategy:
    """A Params built from ok / extreme field values (refused combinations: default)."""
    def make(kw):
        try:
            return quadrs.Params(**{k: a.value for k, a in kw.items()})
        except quadrs.ConfigError:
            return quadrs.Params()
    return st.fixed_dictionaries({}, optional={
        f: field_value(f).filter(lambda a: a.kind in ("ok", "extreme")) for f in PARAM_FIELDS
    }).map(lambda kw: (kw, make(kw)))


for _f in PARAM_FIELDS + ("hover_thrust",):
    def _getter(f=_f):
        return st.builds(lambda inst: Call(f"Params.{f}", lambda: getattr(inst[1], f),
                                           {"fields": Arg(inst[0], "ok")}, ("ok",)),
                         params_instance())
    ENTRIES[f"Params.{_f}"] = (_getter, 30)

for _f in PARAM_FIELDS:
    def _setter(f=_f):
        def build(inst, v):
            p = inst[1]
            before = p.to_dict()

            def after(outcome):
                if outcome == "ok":
                    assert getattr(p, f) == float(v.value), (getattr(p, f), v.value)
                else:  # refused: unchanged
                    assert p.to_dict() == before, (p.to_dict(), before)
            c = call_with(f"Params.{f}=", lambda value: setattr(p, f, value), {}, after=after,
                          positional=(v,))
            return c
        return st.builds(build, params_instance(), field_value(f))
    ENTRIES[f"Params.{_f}="] = (_setter, 60)


@entry("Params.to_dict", 40)
def _():
    def build(inst, ex):
        def check(d):
            assert list(d) == list(PARAM_FIELDS) and all(d[k] == getattr(inst[1], k) for k in d)
        return call_with("Params.to_dict", inst[1].to_dict, {}, ex, check=check)
    return st.builds(build, params_instance(), extra_args(True))


@entry("Params.__eq__", 60)
def _():
    def build(inst, other):
        p = inst[1]

        def check(v):
            assert v is (isinstance(other, quadrs.Params) and other.to_dict() == p.to_dict()), v
        return Call("Params.__eq__", lambda: p == other, {"other": Arg(other, "ok")}, ("ok",), check)
    return st.builds(build, params_instance(), st.sampled_from(
        (quadrs.Params(), quadrs.Params(mass=0.6), None, 1, "x", Obj(), np.zeros(3))))


@entry("Params.__repr__", 20)
def _():
    def check(v):
        assert v.startswith("Params(mass=") and v.endswith(")"), v
    return st.builds(lambda inst: Call("Params.__repr__", lambda: repr(inst[1]),
                                       {"fields": Arg(inst[0], "ok")}, ("ok",), check),
                     params_instance())


# ------------------------------------------------------- SimResult, BoundResult
_CACHE: Dict[str, Any] = {}

RESULTS = {
    "lqr": lambda: quadrs.simulate("lqr", duration=1.0),
    "andi_band": lambda: quadrs.simulate("andi", duration=1.0, wind="band", seed=3),
    "mpc_offset_free": lambda: quadrs.simulate("mpc", duration=1.0, horizon=10, offset_free=True),
    "open_loop_fast_start": lambda: quadrs.simulate(
        "open_loop", duration=1.0, x0=[0.0, 0, 0, 1e300, 0, 0, 0, 0, 0, 0, 0, 0]),
    "ndi_far": lambda: quadrs.simulate("ndi", duration=0.5, x0=[9000.0] + [0.0] * 11),
    "one_step": lambda: quadrs.simulate("open_loop", duration=0.02, wind="noise", noise_sigma=1e300),
    "lost_tilt": lambda: quadrs.simulate("open_loop", duration=1.0, x0=[0.0] * 6 + [1.5] + [0.0] * 5),
    "lagged": lambda: quadrs.simulate("ndi", duration=1.0, motor_tau=0.03, t0=20.0),
}
BOUNDS = {
    "lqr": lambda: quadrs.ultimate_bound("lqr", [0.0, 0.02], duration=6.0, settle=1.0),
    "mpc": lambda: quadrs.ultimate_bound("mpc", [0.01], duration=6.0, settle=1.0, horizon=10),
}


def cached(table: str, key: str):
    k = f"{table}:{key}"
    if k not in _CACHE:
        _CACHE[k] = (RESULTS if table == "sim" else BOUNDS)[key]()
    return _CACHE[k]


def sim_result() -> st.SearchStrategy:
    return st.sampled_from(sorted(RESULTS)).map(lambda k: (k, cached("sim", k)))


def not_constructible(name, cls):
    def f():
        return st.builds(lambda a, kw: Call(name, lambda: cls(*a, **kw), {"args": Arg((a, kw), "type")},
                                            ("TypeError",)),
                         st.sampled_from(((), (1,), ("x", 2))), st.sampled_from(({}, {"t": 1})))
    return f


ENTRIES["SimResult"] = (not_constructible("SimResult", quadrs.SimResult), 5)
ENTRIES["BoundResult"] = (not_constructible("BoundResult", quadrs.BoundResult), 5)

SIM_GETTERS = ("controller", "t", "x", "x_ref", "u", "rpm", "wind", "wind_est", "saturated",
               "compute_time", "mse", "metrics", "diverged", "u_cmd", "lost")
for _g in SIM_GETTERS:
    def _sim_getter(g=_g):
        def check_for(r):
            def check(v):
                if isinstance(v, np.ndarray) and v.ndim >= 1 and g != "mse":
                    assert v.shape[0] == len(r), (g, v.shape, len(r))
            return check
        return st.builds(lambda kr: Call(f"SimResult.{g}", lambda: getattr(kr[1], g),
                                         {"result": Arg(kr[0], "ok")}, ("ok",), check_for(kr[1])),
                         sim_result())
    ENTRIES[f"SimResult.{_g}"] = (_sim_getter, 12)

for _g in ("sigma", "bound", "mean_v", "predicted", "p", "a_cl", "controller"):
    def _bound_getter(g=_g):
        return st.builds(lambda k: Call(f"BoundResult.{g}", lambda: getattr(cached("bound", k), g),
                                        {"result": Arg(k, "ok")}, ("ok",)),
                         st.sampled_from(sorted(BOUNDS)))
    ENTRIES[f"BoundResult.{_g}"] = (_bound_getter, 6)


@entry("SimResult.to_dict", 12)
def _():
    def build(kr, ex):
        def check(d):
            assert d["controller"] == kr[1].controller and d["x"] is kr[1].x
        return call_with("SimResult.to_dict", kr[1].to_dict, {}, ex, check=check)
    return st.builds(build, sim_result(), extra_args(True))


@entry("SimResult.__len__", 8)
def _():
    return st.builds(lambda kr: Call("SimResult.__len__", lambda: len(kr[1]), {"result": Arg(kr[0], "ok")},
                                     ("ok",), lambda n: None if n == kr[1].t.shape[0] else 1 / 0),
                     sim_result())


@entry("SimResult.__repr__", 8)
def _():
    return st.builds(lambda kr: Call("SimResult.__repr__", lambda: repr(kr[1]), {"result": Arg(kr[0], "ok")},
                                     ("ok",), lambda s: None if s.startswith("SimResult(") else 1 / 0),
                     sim_result())


_TMP = tempfile.mkdtemp(prefix="quadrs-fuzz-")
for _suffix in (".npz", ".csv"):  # a directory where the file should go: IsADirectoryError
    os.mkdir(os.path.join(_TMP, "dir" + _suffix))


@functools.lru_cache(maxsize=None)
def path_arg(suffix: str) -> st.SearchStrategy:
    import pathlib
    return mostly_ok(weighted(
        (4, st.integers(0, 10**6).map(lambda i: Arg(os.path.join(_TMP, f"r{i}{suffix}"), "ok"))),
        (1, st.integers(0, 10**6).map(lambda i: Arg(pathlib.Path(_TMP) / f"p{i}{suffix}", "ok"))),
        (1, fixed("bad", os.path.join(_TMP, "a\0b" + suffix))),
        (1, fixed("os", "/nonexistent-quadrs-dir/x" + suffix, os.path.join(_TMP, "dir" + suffix))),
        (1, fixed("type", 3, None, b"/tmp/x" + suffix.encode(), Obj())),
    ))


for _m, _suffix in (("save_npz", ".npz"), ("save_csv", ".csv")):
    def _saver(m=_m, suffix=_suffix):
        def build(kr, path, ex):
            r = kr[1]

            def after(outcome):
                if outcome != "ok":
                    return
                if m == "save_npz":
                    with np.load(path.value) as z:
                        assert np.array_equal(z["x"], r.x) and str(z["controller"]) == r.controller
                else:
                    with open(path.value) as fh:
                        lines = fh.read().splitlines()
                    assert len(lines) == len(r) + 1 and lines[0].startswith("t,x0,")
            return call_with(f"SimResult.{m}", getattr(r, m), {"path": path}, ex, after=after)
        return st.builds(build, sim_result(), path_arg(suffix), extra_args())
    ENTRIES[f"SimResult.{_m}"] = (_saver, 20)


# ---------------------------------------------------------------- controllers
def set_hover_kwargs() -> st.SearchStrategy:
    return st.fixed_dictionaries({"position": array((3,), -20.0, 20.0, extreme_scale=1e3)})


@functools.lru_cache(maxsize=None)
def setpoint_rows() -> st.SearchStrategy:
    """Setpoint rows (n, 7): a few rows (ok), more rows than any controller holds (bad:
    the MPC holds horizon + 1, the others 256), NaN, wrong shapes, wrong types."""
    return mostly_ok(weighted(
        (4, array((4, 7), -10.0, 10.0, extreme_scale=1e3)),
        (1, array((1, 7), -5.0, 5.0)),
        (1, fixed("bad", np.zeros((300, 7)), np.zeros((0, 7)), np.zeros((3, 6)))),
    ))


def set_reference_kwargs() -> st.SearchStrategy:
    return st.fixed_dictionaries({"rows": setpoint_rows()})


SETPOINT_OPS = {"set_hover": set_hover_kwargs, "set_reference": set_reference_kwargs}
SETPOINT_METHODS = {"set_hover": (set_hover_kwargs, 60), "set_reference": (set_reference_kwargs, 80)}


def control_kwargs() -> st.SearchStrategy:
    return st.fixed_dictionaries({"x": state_arg(), "t": t_arg()})


LQR = Stateful(
    quadrs.Lqr,
    {"default": quadrs.Lqr, "hover": lambda: quadrs.Lqr(reference=(0.0, 0.0, 5.0)),
     "fast": lambda: quadrs.Lqr(dt=0.01, params=quadrs.Params(mass=0.6)),
     "weights": lambda: quadrs.Lqr(q=[1.0] * 12, r=[0.01] * 4)},
    {"control": control_kwargs, "reset": lambda: st.just({}), **SETPOINT_OPS},
    lambda c: c.control(X_PROBE, 0.5),
)
register_stateful(
    "Lqr", LQR,
    ctor_entry("Lqr", quadrs.Lqr, kwargs(dt=dt_arg(), reference=reference_arg(), params=params_arg(),
                                         q=array((12,), 0.0, 200.0, optional=True),
                                         r=array((4,), 1e-4, 1.0, optional=True))),
    {"control": (control_kwargs, 250), "reset": (lambda: st.just({}), 20), **SETPOINT_METHODS},
    ("gain", "cost_to_go", "envelope"), ctor_examples=150)

NDI = Stateful(
    quadrs.Ndi,
    {"default": quadrs.Ndi, "hover": lambda: quadrs.Ndi(reference=(1.0, 2.0, 3.0)),
     "gains": lambda: quadrs.Ndi(kp=[2.0, 2.0, 2.0], max_tilt=0.5)},
    {"control": control_kwargs, "reset": lambda: st.just({}), **SETPOINT_OPS},
    lambda c: c.control(X_PROBE, 0.5),
)
register_stateful(
    "Ndi", NDI,
    lambda: st.builds(lambda kw, g, ex: call_with("Ndi", quadrs.Ndi, {**kw, **g}, ex),
                      kwargs(dt=dt_arg(), reference=reference_arg(), params=params_arg())(),
                      gains("ndi"), extra_args()),
    {"control": (control_kwargs, 250), "reset": (lambda: st.just({}), 20), **SETPOINT_METHODS},
    ("envelope",), ctor_examples=150)


def andi_control_kwargs() -> st.SearchStrategy:
    return st.fixed_dictionaries({"y": state_arg(), "t": t_arg(),
                                  "last_input": maybe(thrust_arg(optional=True))})


ANDI = Stateful(
    quadrs.Andi,
    {"default": quadrs.Andi, "report": lambda: quadrs.Andi(measurement="report"),
     "no_compensation": lambda: quadrs.Andi(wind_compensation=False, reference=(0.0, 0.0, 2.0))},
    {"control": andi_control_kwargs, "reset": lambda: st.just({}), **SETPOINT_OPS},
    lambda c: (c.control(X_PROBE, 0.5), c.wind_estimate, c.state_estimate),
)
register_stateful(
    "Andi", ANDI,
    lambda: st.builds(lambda kw, g, ex: call_with("Andi", quadrs.Andi, {**kw, **g}, ex),
                      kwargs(dt=dt_arg(), reference=reference_arg(), params=params_arg(),
                             measurement=text(("full", "report")), wind_compensation=boolean())(),
                      controller_options("ndi", at_most=2), extra_args()),
    {"control": (andi_control_kwargs, 200), "reset": (lambda: st.just({}), 20), **SETPOINT_METHODS},
    ("wind_estimate", "state_estimate", "envelope"), ctor_examples=120)


def mpc_control_kwargs() -> st.SearchStrategy:
    return st.fixed_dictionaries({"x": state_arg(), "t": t_arg(),
                                  "measurement": maybe(state_arg(optional=True)),
                                  "last_input": maybe(thrust_arg(optional=True))})


MPC = Stateful(
    quadrs.Mpc,
    {"N10": lambda: quadrs.Mpc(horizon=10),
     "offset_free": lambda: quadrs.Mpc(horizon=10, offset_free=True, reference=(0.0, 0.0, 1.0)),
     "clarabel": lambda: quadrs.Mpc(horizon=5, state_constraints=False, fast_path=False),
     "worker": lambda: quadrs.Mpc(horizon=8, max_iter=100_000),  # steps on a worker thread
     "hard_vz": lambda: quadrs.Mpc(horizon=10, vz_soft=False)},
    {"control": mpc_control_kwargs, "reset": lambda: st.just({}), **SETPOINT_OPS},
    lambda c: (c.control(X_PROBE, 0.5), c.disturbance),
)


def mpc_ctor() -> st.SearchStrategy:
    # long horizons are rare: N = 10 000 takes 0.6 s to build
    horizon = weighted((14, fixed("ok", 1, 3, 10, 30)), (1, fixed("ok", 1000, 10000)),
                       (2, fixed("bad", 0, -1, 10001, 2**70, Overflowing())),
                       (1, fixed("type", 2.5, "10", None)))

    def build(h, kw, opts, ex):
        return call_with("Mpc", quadrs.Mpc, {"horizon": h, **kw, **opts}, ex)
    return st.builds(build, maybe(horizon),
                     kwargs(dt=dt_arg(), state_constraints=boolean(), reference=reference_arg(),
                            params=params_arg())(),
                     controller_options("mpc", at_most=2).map(
                         lambda o: {k: v for k, v in o.items() if k not in ("horizon", "state_constraints")}),
                     extra_args())


register_stateful(
    "Mpc", MPC, mpc_ctor,
    {"control": (mpc_control_kwargs, 200), "reset": (lambda: st.just({}), 20), **SETPOINT_METHODS},
    ("disturbance", "last_solve_time", "last_status", "status_counts", "path_counts", "last_path",
     "last_fast_outcome", "horizon", "envelope"), ctor_examples=100, getter_examples=20)


def ukf_predict_kwargs() -> st.SearchStrategy:
    return st.fixed_dictionaries({"u": thrust_arg(), "dt": maybe(dt_arg(optional=True))})


def ukf_update_kwargs() -> st.SearchStrategy:
    return st.fixed_dictionaries({"y": state_arg()})


UKF = Stateful(
    quadrs.WindUkf,
    {"default": quadrs.WindUkf, "report": lambda: quadrs.WindUkf(measurement="report"),
     "moving": lambda: quadrs.WindUkf(dt=0.01, x0=X_PROBE)},
    {"predict": ukf_predict_kwargs, "update": ukf_update_kwargs},
    lambda k: (k.predict(np.full(4, 1.1)), k.state, k.covariance)[1:],
)
register_stateful(
    "WindUkf", UKF,
    ctor_entry("WindUkf", quadrs.WindUkf, kwargs(dt=dt_arg(), measurement=text(("full", "report")),
                                                 params=params_arg(), x0=state_arg(optional=True))),
    {"predict": (ukf_predict_kwargs, 200), "update": (ukf_update_kwargs, 200)},
    ("state", "covariance", "wind"), ctor_examples=100)


# ------------------------------------------------------------ the envelope study
@st.composite
def envelope_kwargs(draw) -> Dict[str, Arg]:
    """One envelope() call: few, short flights when every argument is ok (each start is
    6 s, one more than the 5 s settle window)."""
    ctrl = draw(controller_arg(ok=("lqr", "ndi", "andi", "open_loop"), bad=("pid", "")))
    out = {
        "controller": ctrl,
        "reference": draw(maybe(mostly_ok(weighted(
            (4, fixed("ok", None, "hover", "figure8", (0.0, 0.0, 5.0), np.array([1.0, 2.0, 3.0]))),
            (2, fixed("bad", "moon", (NAN, 0.0, 0.0), (1.0, 2.0), (2e4, 0.0, 0.0))),
            (1, fixed("type", 3, Obj())))))),
        "starts": draw(maybe(mostly_ok(weighted(
            (4, fixed("ok", 1, 2, 3)), (2, fixed("bad", -1, 10**400, -(10**400))),
            (1, fixed("huge", 1_000_001, 10**12)), (1, fixed("type", 1.5, "2", None)))))),
        "corners": draw(maybe(mostly_ok(weighted(
            (4, fixed("ok", False)), (1, fixed("ok", True)), (1, fixed("type", "yes", None, 1.0)))))),
        "seed": draw(maybe(seed_arg())),
        "duration": draw(mostly_ok(weighted(
            (4, fixed("ok", 6.0, 7.0)), (2, fixed("bad", 0.0, -1.0, 5.0, NAN, INF, 10**400)),
            (1, fixed("huge", 1e4, 1e300)), (1, fixed("type", "6", None))))),
        "motor_tau": draw(maybe(mostly_ok(weighted(
            (4, fixed("ok", 0.0, 0.03)), (2, fixed("bad", -0.01, NAN, INF)),
            (1, fixed("extreme", 1e300, 1e-300)), (1, fixed("type", "x", None)))))),
        "workers": draw(maybe(workers_arg())),
        **draw(sweep_options()),
    }
    # at most 3 starts, no corners unless asked: keep ok calls within the watchdog
    if out["corners"].value is OMIT and out["starts"].kind == "ok":
        out["corners"] = Arg(False, "ok")
    if out["starts"].value is OMIT:
        out["starts"] = Arg(2, "ok")
    if out["starts"].value == 0 and out["corners"].value is False:
        out["starts"] = Arg(0, "bad")
    out.update(draw(controller_options(ctrl.value if ctrl.kind == "ok" else "lqr", at_most=1)))
    return out


def envelope_check(kw):
    def check(r):
        assert isinstance(r, quadrs.EnvelopeResult)
        starts = kw["starts"].value
        corners = kw["corners"].value is True
        assert len(r) == starts + (8 if corners else 0), (len(r), starts, corners)
        n = len(r)
        assert r.x0.shape == (n, 12) and r.offset.shape == (n, 3) and r.t0.shape == (n,)
        assert len(r.kind) == len(r.failure) == len(r.recovery_time) == n
        # a failure is named exactly where a start did not recover (excluded or not)
        for rec, f in zip(r.recovered, r.failure):
            assert (f is None) == bool(rec), (rec, f)
        counted = sum(1 for rec, exc in zip(r.recovered, r.excluded) if not exc)
        if counted:
            assert abs(r.rate - np.sum(r.recovered & ~r.excluded) / counted) < 1e-12
    return check


@entry("envelope", 60)
def _():
    def build(kw, extra):
        ctrl = kw.pop("controller")
        return call_with("envelope", quadrs.envelope, kw, extra, positional=(ctrl,),
                         check=envelope_check(kw))
    return st.builds(build, envelope_kwargs(), extra_args())


ENVELOPES = {
    "lqr_hover": lambda: quadrs.envelope("lqr", starts=3, corners=False, duration=6.0),
    "ndi_corners": lambda: quadrs.envelope("ndi", starts=0, corners=True, duration=6.0, seed=4),
    "open_loop": lambda: quadrs.envelope("open_loop", starts=2, corners=False, duration=6.0),
}


def envelope_result() -> st.SearchStrategy:
    def get(k):
        key = f"envelope:{k}"
        if key not in _CACHE:
            _CACHE[key] = ENVELOPES[k]()
        return k, _CACHE[key]
    return st.sampled_from(sorted(ENVELOPES)).map(get)


ENTRIES["EnvelopeResult"] = (not_constructible("EnvelopeResult", quadrs.EnvelopeResult), 5)
for _g in ("controller", "kind", "t0", "x0", "offset", "recovered", "excluded", "failure",
           "recovery_time", "peak_tilt", "late_tilt", "final_error", "rate", "summary"):
    def _env_getter(g=_g):
        def check_for(r):
            def check(v):
                if isinstance(v, (np.ndarray, list)) and g != "summary":
                    assert len(v) == len(r), (g, len(v), len(r))
            return check
        return st.builds(lambda kr: Call(f"EnvelopeResult.{g}", lambda: getattr(kr[1], g),
                                         {"result": Arg(kr[0], "ok")}, ("ok",), check_for(kr[1])),
                         envelope_result())
    ENTRIES[f"EnvelopeResult.{_g}"] = (_env_getter, 6)


@entry("EnvelopeResult.__len__", 5)
def _():
    return st.builds(lambda kr: Call("EnvelopeResult.__len__", lambda: len(kr[1]),
                                     {"result": Arg(kr[0], "ok")}, ("ok",),
                                     lambda n: None if n == kr[1].x0.shape[0] else 1 / 0),
                     envelope_result())


@entry("EnvelopeResult.__repr__", 5)
def _():
    return st.builds(lambda kr: Call("EnvelopeResult.__repr__", lambda: repr(kr[1]),
                                     {"result": Arg(kr[0], "ok")}, ("ok",),
                                     lambda s: None if s.startswith("EnvelopeResult(") else 1 / 0),
                     envelope_result())


# ---------------------------------------------------------------- exceptions
@entry("exceptions", 30)
def _():
    def build(name, msg):
        cls = getattr(quadrs, name)

        def check(e):
            assert isinstance(e, quadrs.QuadrsError) and str(e) == msg
        return Call(name, lambda: cls(msg), {"msg": Arg(msg, "ok")}, ("ok",), check)
    return st.builds(build, st.sampled_from(TREE), st.text(max_size=20))


# ------------------------------------------------------------------ the surface
def surface() -> List[str]:
    """Every public function, constructor, method, property (getter) and writable
    property (setter, `name=`) of quadrs, enumerated from the runtime."""
    names = []
    for n in quadrs.__all__:
        obj = getattr(quadrs, n)
        if n == "__version__":
            assert isinstance(obj, str)
            continue
        if isinstance(obj, type) and issubclass(obj, BaseException):
            assert n in TREE, n
            names.append("exceptions")
            continue
        names.append(n)
        if isinstance(obj, type):
            for m, attr in vars(obj).items():
                if m.startswith("_") and m not in ("__eq__", "__len__", "__repr__"):
                    continue
                names.append(f"{n}.{m}")
                if not callable(attr) and writable(obj, m):
                    names.append(f"{n}.{m}=")
    return sorted(set(names))


def writable(cls, attr) -> bool:
    """Whether assigning the attribute works on a sample object (Params only has setters;
    the others are checked by test_stubs)."""
    if cls is not quadrs.Params:
        return False
    p = quadrs.Params()
    try:
        setattr(p, attr, getattr(p, attr))
        return True
    except AttributeError:
        return False


def group_of(entry_name: str) -> str:
    return entry_name.split(".")[0]


# ------------------------------------------------------------------------ main
def slow(label: str, fn: Callable[[], Any], **args) -> Callable[[], Call]:
    """An explicit call that outlasts the watchdog: it must end in KeyboardInterrupt."""
    return lambda: Call(label, fn, {k: Arg(v, "slow") for k, v in args.items()}, ("ok",),
                        must_interrupt=True)


def _far_mpc_step():
    m = quadrs.Mpc(horizon=10000)  # 0.6 s to build; this step takes about 16 s
    x = np.zeros(12)
    x[0:3], x[3:6], x[6:9] = [40.0, -30.0, 20.0], [15.0, -18.0, 10.0], [0.5, -0.7, 0.3]
    return lambda: m.control(x, 3.0)


#: Calls made to outlast the watchdog, run before the entry's random examples.
EXPLICIT: Dict[str, List[Callable[[], Call]]] = {
    "simulate": [
        slow("simulate", lambda: quadrs.simulate("lqr", duration=1.0, plant_dt=1e-12),
             controller="lqr", duration=1.0, plant_dt=1e-12),
        slow("simulate", lambda: quadrs.simulate("mpc", duration=20000.0, horizon=20),
             controller="mpc", duration=20000.0),
    ],
    "simulate_many": [
        slow("simulate_many", lambda: quadrs.simulate_many(
            [dict(controller="andi", duration=20000.0, seed=s) for s in range(6)], workers=2),
            configs="6 x andi 20000 s", workers=2),
    ],
    "ultimate_bound": [
        slow("ultimate_bound", lambda: quadrs.ultimate_bound("ndi", [0.01, 0.02], duration=20000.0),
             controller="ndi", duration=20000.0),
    ],
}


def huge(label: str, fn: Callable[[], Any], **args) -> Callable[[], Call]:
    """An explicit call over a stated size limit: it must raise SizeLimitError."""
    return lambda: Call(label, fn, {k: Arg(v, "huge") for k, v in args.items()},
                        ("SizeLimitError",))


EXPLICIT["simulate"] += [
    huge("simulate", lambda: quadrs.simulate("lqr", duration=1e7), duration=1e7),
    huge("simulate", lambda: quadrs.simulate("andi", duration=1e5, control_rate=1000.0),
         duration=1e5, control_rate=1000.0),
]
EXPLICIT["simulate_many"] += [
    huge("simulate_many", lambda: quadrs.simulate_many([], workers=1_000_000), workers=1_000_000),
    huge("simulate_many", lambda: quadrs.simulate_many(
        [dict(controller="lqr", duration=50_000.0)] * 200), configs="200 x 50 000 s"),
    huge("simulate_many", lambda: quadrs.simulate_many(
        [dict(controller="lqr", duration=1.0), dict(controller="lqr", duration=1e9)]),
        configs="a second config of 1e9 s"),
]
EXPLICIT["ultimate_bound"] += [
    huge("ultimate_bound", lambda: quadrs.ultimate_bound("lqr", [0.01], duration=1e12),
         duration=1e12),
]

EXPLICIT["Mpc.control"] = [
    lambda: Call("Mpc.control", _far_mpc_step(),
                 {"instance": Arg("Mpc(horizon=10000)", "slow"), "x": Arg("40 m, 20 m/s away", "slow")},
                 ("ok",), must_interrupt=True),
]


def run_group(group: str, scale: float = 1.0) -> Dict[str, Any]:
    rec = Recorder()
    report: Dict[str, Any] = {}
    # entries with calls made to outlast the watchdog last: an interrupted MPC step
    # finishes on its worker thread and would slow the entries after it
    names = sorted((n for n in ENTRIES if group_of(n) == group), key=lambda n: (n in EXPLICIT, n))
    for name in names:
        strategy_fn, examples = ENTRIES[name]
        n_examples = max(3, int(examples * scale))
        explicit_failure = None
        t0 = time.monotonic()
        for make in EXPLICIT.get(name, []):
            try:
                rec.execute(name, make())
            except AssertionError as e:
                explicit_failure = f"explicit call: {e}"

        @settings(max_examples=n_examples, derandomize=True, database=None, deadline=None,
                  suppress_health_check=list(HealthCheck), print_blob=False,
                  phases=(Phase.explicit, Phase.generate, Phase.shrink))
        @given(strategy_fn())
        def fuzz(c):
            rec.execute(name, c)

        failure = None
        try:
            fuzz()
        except BaseException as e:  # noqa: BLE001 - reported
            failure = "".join(traceback.format_exception(type(e), e, e.__traceback__))[-6000:]
        s = rec.entry(name)
        report[name] = dict(s, seconds=round(time.monotonic() - t0, 3),
                            failure=explicit_failure or failure, target=n_examples)
    return report


if __name__ == "__main__":
    warnings.simplefilter("ignore", HypothesisWarning)  # e.g. the repr of a large example
    group = sys.argv[1]
    scale = float(sys.argv[2]) if len(sys.argv) > 2 else 1.0
    out = run_group(group, scale)
    print("FUZZ-REPORT " + json.dumps(out))
