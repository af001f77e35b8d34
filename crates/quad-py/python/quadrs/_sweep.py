"""The Python side of ``client=`` and ``progress=`` of ``simulate_many``, ``envelope`` and
``ultimate_bound`` (docs/sweeps.md). Not public API: the Rust functions call in here.

A sweep on a Dask cluster is cut into batches of consecutive items (configurations,
starts, sigmas); each batch is one task, run on a worker by the same Rust function
as a local sweep (rayon threads, ``workers=`` per task), and the batches come back in
the caller's order. An item's run depends only on the item and the sweep's settings
(its seed included), never on the batch it falls in, so the result equals the local
one bit for bit. Dask reschedules the task of a worker that dies; Ctrl-C (or any
error) cancels the tasks not yet finished.

Neither Dask nor tqdm is needed to import quadrs: Dask is imported when a client is
given (a clear ``ImportError`` saying how to install it if missing), tqdm when a bar
is asked for (no bar, and no error, if missing).
"""

from __future__ import annotations

import sys
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

INSTALL = ('pip install "quadrs[distributed]" (from a source tree: '
           'pip install "./crates/quad-py[distributed]")')

#: Tasks per worker thread of the cluster when ``batch_size`` is not given: several per
#: thread, so that a slow batch or a lost worker costs a fraction of the sweep.
TASKS_PER_THREAD = 4


def _distributed() -> Any:
    try:
        import distributed
    except ImportError as e:
        raise ImportError(
            "`client=` runs the sweep on a Dask cluster and needs Dask distributed, which "
            f"is not installed: {INSTALL}") from e
    return distributed


def check_client(client: Any) -> None:
    """A ``dask.distributed.Client``, or a TypeError (an ImportError without Dask)."""
    d = _distributed()
    if not isinstance(client, d.Client):
        raise TypeError("`client` must be a dask.distributed.Client or None, got "
                        f"{type(client).__name__}")


# ----------------------------------------------------------------------- progress
class _Bar:
    """A tqdm bar driven by absolute counts."""

    def __init__(self, tqdm: Any, total: int, desc: str) -> None:
        self._bar = tqdm(total=total, desc=desc, unit="run", file=sys.stderr,
                         dynamic_ncols=True)
        self._n = 0

    def update_to(self, done: int) -> None:
        if done > self._n:
            self._bar.update(done - self._n)
            self._n = done

    def close(self) -> None:
        self._bar.close()


def progress_bar(total: int, progress: Optional[bool], desc: str) -> Optional[_Bar]:
    """A bar for ``total`` items, or None: ``progress=False``; ``None`` (the default)
    when stderr is not a terminal; or tqdm not installed (no bar, no error)."""
    if progress is False or total == 0:
        return None
    if progress is None:
        try:
            if sys.stderr is None or not sys.stderr.isatty():
                return None
        except (AttributeError, ValueError, OSError):
            return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return _Bar(tqdm, total, desc)


# ----------------------------------------------------------------------- batches
def batches(client: Any, n: int, batch_size: Optional[int]) -> List[Tuple[int, int]]:
    """Consecutive ``(start, stop)`` ranges covering ``range(n)``."""
    if batch_size is None:
        threads = max(1, sum(client.nthreads().values()))
        batch_size = max(1, -(-n // (TASKS_PER_THREAD * threads)))
    return [(lo, min(n, lo + batch_size)) for lo in range(0, n, batch_size)]


def _run(client: Any, fn: Callable[..., Any], argsets: Sequence[Tuple[Any, ...]],
         sizes: Sequence[int], bar: Optional[_Bar], what: Sequence[str]) -> List[Any]:
    """Submit one task per argument set, wait for all, results in submission order.
    The first task that fails (or Ctrl-C) cancels the others and is raised, with a note
    naming its batch."""
    d = _distributed()
    futures = [client.submit(fn, *args, pure=False) for args in argsets]
    slot = {f.key: i for i, f in enumerate(futures)}
    out: List[Any] = [None] * len(futures)
    done = 0
    try:
        for f in d.as_completed(futures):
            i = slot[f.key]
            try:
                out[i] = f.result()
            except Exception as e:
                if hasattr(e, "add_note"):
                    e.add_note(f"in the task that ran {what[i]}")
                raise
            done += sizes[i]
            if bar is not None:
                bar.update_to(done)
    except BaseException:
        client.cancel(futures)
        raise
    finally:
        if bar is not None:
            bar.close()
    return out


# ------------------------------------------------------------ what a worker runs
def _simulate_task(configs: List[Dict[str, Any]], index: List[int],
                   workers: Optional[int]) -> List[Any]:
    from quadrs import _quadrs

    out = _quadrs.simulate_many(configs, workers, progress=False, errors="return")
    for i, r in enumerate(out):
        # the batch's error messages name the configuration's place in the caller's list
        if isinstance(r, BaseException):
            msg, prefix = str(r), f"configs[{i}]: "
            if msg.startswith(prefix):
                out[i] = type(r)(f"configs[{index[i]}]: " + msg[len(prefix):])
    return out


def _envelope_task(controller: str, start: int, stop: int, kwargs: Dict[str, Any]) -> Any:
    from quadrs import _quadrs

    return _quadrs._envelope_part(controller, start, stop, **kwargs)


def _bound_task(controller: str, sigmas: List[float], kwargs: Dict[str, Any]) -> Any:
    from quadrs import _quadrs

    return _quadrs.ultimate_bound(controller, sigmas, progress=False, **kwargs)


# ----------------------------------------------------------- called from Rust
def simulate_many_on(client: Any, configs: List[Dict[str, Any]], index: List[int],
                     workers: Optional[int], progress: Optional[bool],
                     batch_size: Optional[int]) -> List[Any]:
    """The runs of ``configs`` (the caller's configurations ``index``) on the cluster:
    one SimResult or exception per configuration, in order."""
    ranges = batches(client, len(configs), batch_size)
    bar = progress_bar(len(configs), progress, "simulate_many")
    parts = _run(client, _simulate_task,
                 [(configs[lo:hi], index[lo:hi], workers) for lo, hi in ranges],
                 [hi - lo for lo, hi in ranges], bar,
                 [f"configs[{index[lo]}:{index[hi - 1] + 1}]" for lo, hi in ranges])
    return [r for part in parts for r in part]


def envelope_on(client: Any, controller: str, total: int, kwargs: Dict[str, Any],
                progress: Optional[bool], batch_size: Optional[int]) -> List[Any]:
    """The envelope study's ``total`` starts on the cluster: one EnvelopeResult per
    batch of consecutive starts, in order."""
    ranges = batches(client, total, batch_size)
    bar = progress_bar(total, progress, f"envelope {controller}")
    return _run(client, _envelope_task,
                [(controller, lo, hi, kwargs) for lo, hi in ranges],
                [hi - lo for lo, hi in ranges], bar,
                [f"starts {lo}..{hi}" for lo, hi in ranges])


def bound_on(client: Any, controller: str, sigmas: List[float], kwargs: Dict[str, Any],
             progress: Optional[bool], batch_size: Optional[int]) -> List[Any]:
    """The ultimate-bound sweep over ``sigmas`` on the cluster: one BoundResult per
    batch of consecutive sigmas, in order."""
    ranges = batches(client, len(sigmas), batch_size)
    bar = progress_bar(len(sigmas), progress, f"ultimate_bound {controller}")
    return _run(client, _bound_task,
                [(controller, sigmas[lo:hi], kwargs) for lo, hi in ranges],
                [hi - lo for lo, hi in ranges], bar,
                [f"sigmas[{lo}:{hi}]" for lo, hi in ranges])
