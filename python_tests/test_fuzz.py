"""The property-based fuzz of the whole public surface (issue 10): every function,
constructor, method, property and setter of quadrs, enumerated from the runtime, with
NaN, inf, huge and negative numbers, wrong shapes and types and sizes over the stated
limits. The strategies and the checks are in fuzz_surface.py (its docstring says what
may happen to each kind of argument); each group of entries runs there in a fresh
interpreter, so an abort fails a test instead of ending the run. Deterministic:
hypothesis derandomized, no example database.
"""

import json
import os
import subprocess
import sys

import pytest

import fuzz_surface as fz

HERE = os.path.dirname(os.path.abspath(__file__))
GROUPS = sorted({fz.group_of(n) for n in fz.surface()})
# Each group in its own interpreter; the slowest takes about 10 s on the 2-core machine.
GROUP_TIMEOUT = 300


def test_every_public_callable_has_a_strategy():
    """A new function, method or property without a strategy fails here, and so does a
    strategy whose target is gone."""
    surface, entries = set(fz.surface()), set(fz.ENTRIES)
    assert not surface - entries, f"no fuzz strategy for: {sorted(surface - entries)}"
    assert not entries - surface, f"strategies for names quadrs does not have: {sorted(entries - surface)}"
    # the surface is really enumerated (a few that must be there)
    assert {"simulate", "Mpc", "Mpc.control", "Params.mass=", "SimResult.save_npz",
            "WindUkf.predict", "exceptions"} <= surface


@pytest.mark.parametrize("group", GROUPS)
def test_fuzz(group):
    p = subprocess.run([sys.executable, os.path.join(HERE, "fuzz_surface.py"), group],
                       capture_output=True, text=True, timeout=GROUP_TIMEOUT, cwd=HERE)
    assert p.returncode == 0, (
        f"the fuzz of {group} died (rc {p.returncode}; negative: killed by that signal)\n"
        f"{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
    )
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("FUZZ-REPORT ")]
    assert lines, p.stdout[-3000:] + p.stderr[-3000:]
    report = json.loads(lines[-1][len("FUZZ-REPORT "):])
    assert set(report) == {n for n in fz.ENTRIES if fz.group_of(n) == group}
    failures = {n: r["failure"] for n, r in report.items() if r["failure"]}
    for n, r in sorted(report.items()):
        print(f"{n}: {r['examples']} examples in {r['seconds']} s, {r['outcomes']}, "
              f"{r['interrupted']} interrupted (KeyboardInterrupt at most "
              f"{r['max_latency']:.3f} s after SIGINT)")
    assert not failures, "\n\n".join(f"{n}:\n{f}" for n, f in failures.items())
    for n, r in report.items():
        # hypothesis stops early only when it has tried every distinct example
        assert r["examples"] >= min(r["target"], 2), (n, r)
        if r["target"] >= 30:
            assert r["examples"] >= 0.8 * r["target"], (n, r)
