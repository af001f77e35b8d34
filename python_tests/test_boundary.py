"""Issue 10, table A: each call a new user tried, as it behaves now, in a fresh interpreter.

Every call that once aborted or hung runs in a subprocess with a timeout, so an abort is
a failed test (not a dead test run) and a hang is a timeout. The Ctrl-C rows send SIGINT
from a second process (as a terminal does, so it arrives even while the GIL is held)
and measure the wall time from the signal to the `KeyboardInterrupt`; after it, the child's CPU time over the next half second shows
whether the run (or every run of a sweep) really stopped.
"""

import json
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import quadrs

# Wall time allowed from SIGINT to KeyboardInterrupt (the issue: within 1 s).
KI_WITHIN = 1.0

PRELUDE = textwrap.dedent(
    r"""
    import json, os, signal, sys, threading, time
    import numpy as np
    import quadrs

    def outcome(e):
        return {"exc": type(e).__name__, "module": type(e).__module__, "msg": str(e),
                "mro": [c.__name__ for c in type(e).__mro__]}

    def call(f):
        try:
            f()
        except BaseException as e:
            return outcome(e)
        return {"exc": None}

    KILLER = (
        "import os, signal, sys, time\n"
        "pid, deadline = int(sys.argv[1]), float(sys.argv[2])\n"
        "while deadline - time.monotonic() > 0:\n"
        "    time.sleep(deadline - time.monotonic())\n"
        "os.kill(pid, signal.SIGINT)\n"
        "print(time.monotonic(), flush=True)\n"
    )

    def interrupt_after(delay, f):
        # Run f while another process sends SIGINT to this one after `delay` s (as a
        # terminal's Ctrl-C does: no GIL needed to deliver it); report what f raised, the
        # time from the signal to the exception (CLOCK_MONOTONIC is system-wide), and the
        # CPU time of this process (all threads) over the half second after it: about 0
        # once every worker has stopped.
        import subprocess
        deadline = time.monotonic() + delay
        killer = subprocess.Popen([sys.executable, "-c", KILLER, str(os.getpid()),
                                   repr(deadline)], stdout=subprocess.PIPE, text=True)
        t0 = time.monotonic()
        try:
            f()
            out = {"exc": None}
        except BaseException as e:
            out = outcome(e)
        end = time.monotonic()
        if out["exc"] is None:
            killer.kill()  # the call ended first: no signal is wanted any more
        sent = killer.communicate()[0].strip()
        out["call_time"] = end - t0
        out["after_signal"] = end - float(sent) if sent else None
        cpu0 = time.process_time()
        time.sleep(0.5)
        out["cpu_after"] = time.process_time() - cpu0
        return out
    """
)


def child(body, timeout=60):
    """Run PRELUDE + body in a fresh interpreter; body prints one JSON line last."""
    code = PRELUDE + textwrap.dedent(body)
    p = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert p.returncode == 0, f"child died (rc {p.returncode}): {p.stderr[-2000:]}"
    assert "PanicException" not in p.stderr, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def assert_interrupted(out, cpu_limit=0.15):
    print(f"KeyboardInterrupt {out.get('after_signal')} s after SIGINT, "
          f"CPU {out.get('cpu_after')} s over the next 0.5 s")
    assert out["exc"] == "KeyboardInterrupt" and out["module"] == "builtins", out
    assert out["after_signal"] is not None, f"the call ended before the signal: {out}"
    assert out["after_signal"] < KI_WITHIN, out
    # the work stopped: the next half second of the whole process is (almost) idle
    assert out["cpu_after"] < cpu_limit, out


# ------------------------------------------------------------------ sizes (no abort)
def test_simulate_duration_1e7_is_a_size_limit_error_not_an_abort():
    out = child("print(json.dumps(call(lambda: quadrs.simulate('lqr', duration=1e7))))")
    assert out["exc"] == "SizeLimitError", out
    assert {"ConfigError", "QuadrsError", "ValueError", "MemoryError"} <= set(out["mro"])
    # names the argument, the size and the limit
    steps = int(1e7 * 50)
    assert "`duration`" in out["msg"] and str(steps) in out["msg"], out["msg"]
    assert str(2 << 30) in out["msg"], out["msg"]


def test_ultimate_bound_duration_1e12_is_a_size_limit_error_not_an_abort():
    out = child(
        "print(json.dumps(call(lambda: quadrs.ultimate_bound('lqr', [0.01], duration=1e12))))"
    )
    assert out["exc"] == "SizeLimitError", out
    assert "`duration`" in out["msg"] and str(2 << 30) in out["msg"], out["msg"]


def test_simulate_many_workers_1e6_names_the_cap_at_once():
    out = child(
        """
        t0 = time.monotonic()
        out = call(lambda: quadrs.simulate_many([dict(controller="lqr", duration=1.0)],
                                                workers=1_000_000))
        out["time"] = time.monotonic() - t0
        print(json.dumps(out))
        """,
        timeout=30,
    )
    assert out["exc"] == "SizeLimitError" and "ValueError" in out["mro"], out
    assert "`workers`" in out["msg"] and "256" in out["msg"] and "1000000" in out["msg"]
    assert out["time"] < 1.0, out


def test_a_sweep_of_long_horizon_mpcs_on_many_workers_is_refused_before_it_runs():
    """Each MPC at N = 10 000 takes about 0.3 GB (measured); 256 of them at once would
    exhaust memory, so the sweep is refused before any is built."""
    out = child(
        """
        cfg = dict(controller="mpc", horizon=10000, duration=0.02)
        t0 = time.monotonic()
        out = call(lambda: quadrs.simulate_many([cfg] * 256, workers=256))
        out["time"] = time.monotonic() - t0
        print(json.dumps(out))
        """
    )
    assert out["exc"] == "SizeLimitError", out
    assert "`workers` = 256" in out["msg"] and str(8 << 30) in out["msg"], out["msg"]
    assert out["time"] < 2.0, out


# ----------------------------------------------------------------------- Ctrl-C
def test_ctrl_c_during_simulate_duration_20000():
    """Was: ignored until the end, then a PanicException about the numpy capsule. Now:
    KeyboardInterrupt within 1 s, the run stops, and the module keeps working."""
    out = child(
        """
        out = interrupt_after(1.0, lambda: quadrs.simulate("lqr", duration=20000.0))
        r = quadrs.simulate("lqr", duration=1.0)
        out["after"] = [len(r), float(r.x[-1, 2])]
        print(json.dumps(out))
        """
    )
    assert_interrupted(out)
    assert out["after"][0] == 50 and math.isfinite(out["after"][1])


def test_ctrl_c_during_simulate_with_plant_dt_1e_12():
    """Was: hours, Ctrl-C did nothing (1e10 plant steps in one control period)."""
    out = child(
        "print(json.dumps(interrupt_after(1.0, lambda: "
        "quadrs.simulate('lqr', duration=1.0, plant_dt=1e-12))))"
    )
    assert_interrupted(out)


def test_ctrl_c_cancels_every_run_of_a_sweep():
    configs = "[dict(controller='lqr', duration=20000.0, seed=s) for s in range(8)]"
    out = child(
        f"print(json.dumps(interrupt_after(1.0, lambda: quadrs.simulate_many({configs}, "
        "workers=2))))"
    )
    assert_interrupted(out)


def test_ctrl_c_while_a_huge_sweep_is_parsed():
    """A million configurations take seconds to parse (with the GIL held): the parse
    checks for signals too."""
    out = child(
        """
        import itertools
        cfgs = itertools.repeat(dict(controller="open_loop", duration=0.02), 10**6)
        print(json.dumps(interrupt_after(0.3, lambda: quadrs.simulate_many(cfgs))))
        """
    )
    assert_interrupted(out)


def test_ctrl_c_during_ultimate_bound():
    out = child(
        "print(json.dumps(interrupt_after(1.0, lambda: "
        "quadrs.ultimate_bound('lqr', [0.01, 0.02], duration=20000.0))))"
    )
    assert_interrupted(out)


def test_ctrl_c_during_a_long_mpc_step_and_the_next_call():
    """An MPC step at N = 10 000 from a far state takes up to 20 s (Clarabel at its
    iteration limit, measured): it runs on a worker thread and Ctrl-C returns at once.
    The interrupted step still finishes on its worker (it cannot be cut short), so the
    next call on the object waits for it, and that wait stops on Ctrl-C too."""
    out = child(
        """
        m = quadrs.Mpc(horizon=10000)
        x = np.zeros(12)
        x[0:3] = [40.0, -30.0, 20.0]; x[3:6] = [15.0, -18.0, 10.0]; x[6:9] = [0.5, -0.7, 0.3]
        first = interrupt_after(1.0, lambda: m.control(x, 3.0))
        second = interrupt_after(0.5, lambda: m.last_status)
        print(json.dumps({"first": first, "second": second}))
        """,
        timeout=120,
    )
    # the abandoned step keeps one core busy until it ends: no CPU check here
    for k in ("first", "second"):
        assert_interrupted(out[k], cpu_limit=math.inf)


# ------------------------------------------------------------------ offset-free MPC
def _hover_loop(mpc, wind, seconds=20.0, explicit=False):
    """The closed loop in Python: MPC at 50 Hz, plant RK4 at 1 ms under a constant wind
    force (N). Returns the states at the control instants and the last disturbance."""
    p = quadrs.Params()
    x = np.zeros(12)
    u_last = np.full(4, p.hover_thrust)
    xs = []
    for k in range(int(seconds * 50)):
        if explicit:
            u = mpc.control(x, k * 0.02, measurement=x, last_input=u_last)
        else:
            u = mpc.control(x, k * 0.02)
        xs.append(x.copy())
        for _ in range(20):
            x = quadrs.rk4_step(x, u, 1e-3, wind=wind)
        u_last = u
    return np.array(xs), mpc.disturbance


@pytest.mark.parametrize("explicit", [False, True], ids=["defaults", "measurement_given"])
def test_offset_free_changes_a_stepped_mpc_flight(explicit):
    """Was: accepted, flew exactly as without the option. Hover at the origin under a
    constant wind: the plain MPC settles at the LQR's steady offset, predicted here from
    the linear model (x_ss = -(A - B K)^-1 G F / m, the MPC's unconstrained move being
    the LQR move); the offset-free one removes it, and its disturbance estimate converges
    to the wind force."""
    wind = np.array([0.6, -0.4, 0.0])
    plain_xs, plain_d = _hover_loop(quadrs.Mpc(horizon=20, reference=(0, 0, 0)), wind,
                                    explicit=explicit)
    of_xs, of_d = _hover_loop(quadrs.Mpc(horizon=20, reference=(0, 0, 0), offset_free=True),
                              wind, explicit=explicit)
    # independent prediction of the plain MPC's offset
    a, b = quadrs.linearize_hover()
    k = quadrs.Lqr(reference=(0, 0, 0)).gain
    g = np.zeros((12, 3))
    g[3:6] = np.eye(3) / quadrs.Params().mass
    x_ss = -np.linalg.solve(a - b @ k, g @ wind)
    tail = slice(-100, None)  # the last 2 s
    plain_err = plain_xs[tail, 0:2].mean(axis=0)
    of_err = np.abs(of_xs[tail, 0:2]).max(axis=0)
    np.testing.assert_allclose(plain_err, x_ss[0:2], rtol=0.05)
    assert np.all(np.abs(plain_err) > 0.05), plain_err
    assert np.all(of_err < 0.1 * np.abs(plain_err)), (of_err, plain_err)
    np.testing.assert_array_equal(plain_d, 0.0)
    np.testing.assert_allclose(of_d, wind, atol=0.03)


# --------------------------------------------------------------------- quadrs.plot
def test_plot_is_an_attribute_after_import_quadrs():
    """Was: AttributeError: module 'quadrs' has no attribute 'plot'."""
    out = child(
        """
        assert "quadrs.plot" not in sys.modules
        r = quadrs.simulate("lqr", duration=2.0)
        fig = quadrs.plot.plot_tracking(r)
        from matplotlib.figure import Figure
        print(json.dumps({"figure": isinstance(fig, Figure), "axes": len(fig.axes),
                          "in_dir": "plot" in dir(quadrs),
                          "same": quadrs.plot is sys.modules["quadrs.plot"]}))
        """
    )
    assert out == {"figure": True, "axes": 6, "in_dir": True, "same": True}


def test_quadrs_imports_without_matplotlib_and_plot_says_what_is_missing():
    out = child(
        """
        sys.modules["matplotlib"] = None  # hide matplotlib (import raises ImportError)
        r = quadrs.simulate("lqr", duration=0.2)
        import inspect
        res = {"simulate": len(r), "attr": call(lambda: quadrs.plot),
               "from": call(lambda: __import__("quadrs.plot")),
               "unknown": call(lambda: quadrs.plott),
               "in_dir": "plot" in dir(quadrs),
               "getmembers": call(lambda: inspect.getmembers(quadrs))}
        print(json.dumps(res))
        """
    )
    assert out["simulate"] == 10
    # dir() lists only what getattr can return: inspect.getmembers / help() keep working
    assert out["in_dir"] is False and out["getmembers"]["exc"] is None, out
    for k in ("attr", "from"):
        assert "ImportError" in out[k]["mro"], out[k]
        assert "matplotlib" in out[k]["msg"] and "pip install" in out[k]["msg"], out[k]
    assert out["unknown"]["exc"] == "AttributeError" and "plott" in out["unknown"]["msg"]


def test_matplotlib_is_hidden_before_quadrs_is_imported():
    """The check above hides matplotlib after `import quadrs` (the prelude imports it);
    here it is hidden first, so importing quadrs itself must not need it."""
    code = (
        "import sys; sys.modules['matplotlib'] = None\n"
        "import quadrs; print(len(quadrs.simulate('lqr', duration=0.2)))\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and p.stdout.strip() == "10", p.stderr


# ------------------------------------------------------------------ exception tree
def test_exception_tree():
    q = quadrs
    assert issubclass(q.ConfigError, q.QuadrsError) and issubclass(q.ConfigError, ValueError)
    assert issubclass(q.DimensionError, q.ConfigError)
    assert issubclass(q.SizeLimitError, q.ConfigError) and issubclass(q.SizeLimitError, MemoryError)
    for c in (q.SolverError, q.InternalError):
        assert issubclass(c, q.QuadrsError) and issubclass(c, RuntimeError)
        assert not issubclass(c, ValueError)
    # one of each, raised by the call that documents it
    with pytest.raises(q.DimensionError, match="`x`"):
        q.dynamics(np.zeros(11), np.zeros(4))
    with pytest.raises(q.ConfigError, match="`dt`"):
        q.rk4_step(np.zeros(12), np.zeros(4), -1.0)
    with pytest.raises(q.SolverError, match="DARE"):
        q.Lqr(params=q.Params(mass=1e-300))
