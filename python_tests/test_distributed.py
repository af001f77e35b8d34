"""Sweeps on a Dask cluster (issue 13) and the sweep options of every run: `client=`,
`errors=`, `progress=`.

The cluster is real: a `LocalCluster` of 2 worker processes (one thread each) that talk
TCP on the loopback interface, started and stopped by the `client` fixture. Every
distributed result is compared with the same sweep run locally in this process, bit for
bit (only the measured compute times differ between any two runs). The fault tests
kill a worker process (SIGKILL) while it runs a task and interrupt a sweep with SIGINT.
Without Dask installed the cluster tests are skipped; the no-Dask error is tested by
hiding the module.
"""

import logging
import os
import signal
import sys
import threading
import time

import numpy as np
import pytest

import quadrs

# Fields of a SimResult that are measured, not computed: they differ between any two runs.
MEASURED = {"compute_time"}
MEASURED_METRICS = {"compute_median", "compute_max"}


def same_bits(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def assert_same_run(a, b, where=""):
    assert isinstance(a, quadrs.SimResult) and isinstance(b, quadrs.SimResult), where
    for k, v in a.to_dict().items():
        if k in MEASURED:
            continue
        w = b.to_dict()[k]
        if k == "metrics":
            for m in v:
                if m not in MEASURED_METRICS:
                    assert same_bits(v[m], w[m]) if v[m] is not None else w[m] is None, (where, m)
        elif v is None or isinstance(v, str):
            assert v == w, (where, k)
        else:
            assert same_bits(v, w), (where, k)


def assert_same_fields(a, b):
    for n in dir(a):
        if not n.startswith("_") and not callable(getattr(a, n)):
            x, y = getattr(a, n), getattr(b, n)
            if isinstance(x, np.ndarray):
                assert same_bits(x, y), n
            else:
                assert x == y, n


# A mix of controllers, winds, seeds, sensor noise and plants.
CONFIGS = [
    dict(controller="lqr", duration=2.0, seed=1),
    dict(controller="ndi", duration=2.0, wind="band", seed=2),
    dict(controller="andi", duration=1.5, wind="noise", sensor_noise=True, seed=3),
    dict(controller="mpc", duration=1.0, horizon=8, seed=4),
    dict(controller="lqr", duration=1.0, params=quadrs.Params(mass=0.8), motor_tau=0.02),
    dict(controller="open_loop", duration=0.5),
    dict(controller="ndi", duration=1.0, x0=[1.0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0], seed=7),
]


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        scheduler_port=0, dashboard_address=None, silence_logs=logging.CRITICAL,
        local_directory=str(tmp_path_factory.mktemp("dask")))
    c = distributed.Client(cluster)
    try:
        addresses = list(c.nthreads())
        assert len(addresses) == 2 and all(a.startswith("tcp://127.0.0.1:") for a in addresses)
        yield c
    finally:
        c.close()
        cluster.close()


# ----------------------------------------------------------- equal to local
def test_simulate_many_on_the_cluster_equals_local(client):
    local = quadrs.simulate_many(CONFIGS)
    for batch_size in (None, 1, 3, 100):
        remote = quadrs.simulate_many(CONFIGS, client=client, batch_size=batch_size, workers=1)
        assert len(remote) == len(CONFIGS)
        for i, (a, b) in enumerate(zip(local, remote)):
            assert_same_run(a, b, f"configs[{i}], batch_size={batch_size}")


def test_a_client_by_address_works_the_same(client):
    """Client("tcp://host:port"), as against a `dask scheduler` on another machine."""
    import distributed

    address = client.scheduler.address
    assert address.startswith("tcp://127.0.0.1:")
    local = quadrs.simulate_many(CONFIGS[:3])
    with distributed.Client(address) as by_address:
        for a, b in zip(local, quadrs.simulate_many(CONFIGS[:3], client=by_address)):
            assert_same_run(a, b)


def test_envelope_on_the_cluster_equals_local(client):
    kw = dict(starts=5, corners=True, duration=6.0, seed=3)
    local = quadrs.envelope("lqr", **kw)
    for batch_size in (None, 4):
        assert_same_fields(local, quadrs.envelope("lqr", client=client, batch_size=batch_size,
                                                  **kw))
    # another reference and a controller option travel too
    kw = dict(reference=(1.0, 2.0, 5.0), starts=3, corners=False, duration=6.0, q=[1.0] * 12)
    assert_same_fields(quadrs.envelope("lqr", **kw),
                       quadrs.envelope("lqr", client=client, batch_size=1, **kw))


def test_ultimate_bound_on_the_cluster_equals_local(client):
    kw = dict(sigmas=[0.0, 0.01, 0.03, 0.05, 0.02], duration=3.0, settle=1.0, seed=9,
              hover=(0.0, 1.0, 8.0))
    local = quadrs.ultimate_bound("lqr", **kw, workers=1)
    assert_same_fields(local, quadrs.ultimate_bound("lqr", **kw))  # threads: the same
    for batch_size in (None, 2):
        assert_same_fields(local, quadrs.ultimate_bound("lqr", client=client,
                                                        batch_size=batch_size, **kw))


def test_setting_errors_are_raised_before_any_task(client):
    with pytest.raises(quadrs.ConfigError, match="controller 'andi'"):
        quadrs.ultimate_bound("andi", [0.01], duration=3.0, settle=1.0, measurement="report",
                              client=client)
    with pytest.raises(quadrs.ConfigError, match="unknown option"):
        quadrs.envelope("lqr", starts=2, duration=6.0, bogus=1.0, client=client)
    with pytest.raises(TypeError, match="dask.distributed.Client"):
        quadrs.simulate_many(CONFIGS[:1], client="tcp://127.0.0.1:8786")


# --------------------------------------------------------------- errors=
BAD = [
    dict(controller="lqr", duration=0.5),
    dict(controller="lqr", duration=-1.0),        # refused when parsed
    dict(controller="ndi", duration=0.5, seed=5),
    dict(controller="lqr", duration=0.5, bogus=2),  # refused when the controller is built
]


@pytest.mark.parametrize("where", ["local", "cluster"])
def test_errors_return_gives_failures_in_place(where, request):
    kw = {"client": request.getfixturevalue("client"), "batch_size": 2} if where == "cluster" else {}
    out = quadrs.simulate_many(BAD, errors="return", **kw)
    assert [type(r).__name__ for r in out] == ["SimResult", "ConfigError", "SimResult",
                                               "ConfigError"]
    assert str(out[1]).startswith("configs[1]: `duration` must be finite and > 0")
    assert str(out[3]).startswith("configs[3]: ") and "bogus" in str(out[3])
    for i in (0, 2):
        cfg = dict(BAD[i])
        assert_same_run(out[i], quadrs.simulate(cfg.pop("controller"), **cfg))
    # errors="raise": a configuration refused when parsed raises before any run ...
    with pytest.raises(quadrs.ConfigError, match=r"^configs\[1\]: `duration`"):
        quadrs.simulate_many(BAD, **kw)
    # ... one that fails when run raises after every run, the first by index
    with pytest.raises(quadrs.ConfigError, match=r"^configs\[1\]: .*bogus") as e:
        quadrs.simulate_many([BAD[i] for i in (0, 3, 2, 3)], **kw)
    if sys.version_info >= (3, 11):
        assert e.value.__notes__ == ['1 more configuration failed; errors="return" returns '
                                     'every result and failure in place']
    with pytest.raises(quadrs.ConfigError) as e:
        quadrs.simulate_many([BAD[3]] * 3, **kw)
    if sys.version_info >= (3, 11):
        assert e.value.__notes__[0].startswith("2 more configurations failed")


def test_errors_must_be_raise_or_return():
    with pytest.raises(quadrs.ConfigError, match="`errors` must be 'raise' or 'return'"):
        quadrs.simulate_many(CONFIGS[:1], errors="ignore")
    with pytest.raises(quadrs.ConfigError, match="batch_size"):
        quadrs.simulate_many(CONFIGS[:1], batch_size=0)


# ------------------------------------------------------------------ faults
_COMPUTE_PER_FLIGHT_SECOND = []


def compute_per_flight_second():
    """Seconds of compute per second of ANDI flight on this machine, timed once: it varies
    several-fold between machines and loads (0.007 s measured on a loaded 2-core machine,
    0.0014 s on an idle one), and a sweep that finishes before a test's timer fires
    proves nothing."""
    if not _COMPUTE_PER_FLIGHT_SECOND:
        t0 = time.monotonic()
        quadrs.simulate_many([dict(controller="andi", duration=20.0, wind="sine", seed=0)])
        _COMPUTE_PER_FLIGHT_SECOND.append(max((time.monotonic() - t0) / 20.0, 1e-5))
    return _COMPUTE_PER_FLIGHT_SECOND[0]


def long_configs(n, seconds):
    """n runs of about `seconds` of compute each on a core of this machine (ANDI, a UKF
    every step), at least 70 s of flight each."""
    duration = max(seconds / compute_per_flight_second(), 70.0)
    return [dict(controller="andi", duration=duration, wind="sine", seed=i)
            for i in range(n)]


def test_a_worker_killed_mid_sweep_loses_nothing(client):
    configs = long_configs(8, 0.4)
    local = quadrs.simulate_many(configs)
    pids = client.run(os.getpid)
    killed = {}

    def kill_when_busy():
        # SIGKILL one worker process while it runs a task of the sweep
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            busy = [a for a, keys in client.processing().items() if keys and a in pids]
            if busy:
                time.sleep(0.2)
                killed["address"] = busy[0]
                os.kill(pids[busy[0]], signal.SIGKILL)
                return
            time.sleep(0.02)

    t = threading.Thread(target=kill_when_busy)
    t.start()
    remote = quadrs.simulate_many(configs, client=client, batch_size=1)
    t.join()
    assert "address" in killed, "no worker was killed"
    for i, (a, b) in enumerate(zip(local, remote)):
        assert_same_run(a, b, f"configs[{i}]")
    # the nanny restarts the killed worker: the next tests have two again, one of them new
    client.wait_for_workers(2, timeout=60)
    assert pids[killed["address"]] not in client.run(os.getpid).values()


def test_ctrl_c_cancels_the_remaining_tasks(client):
    configs = long_configs(12, 0.5)
    timer = threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT))
    t0 = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        quadrs.simulate_many(configs, client=client, batch_size=1)
    took = time.monotonic() - t0
    timer.join()
    assert took < 3.0, f"KeyboardInterrupt after {took:.1f} s"
    # every task of the sweep is released: those not started never run
    deadline = time.monotonic() + 20
    while client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks)) > 0:
        assert time.monotonic() < deadline, "tasks left on the scheduler"
        time.sleep(0.1)


# --------------------------------------------------------------- progress=
def test_progress_bar_local_and_on_the_cluster(capsys, request):
    pytest.importorskip("tqdm")
    quadrs.simulate_many(CONFIGS[:3], progress=True)
    err = capsys.readouterr().err
    assert "simulate_many" in err and "3/3" in err
    quadrs.simulate_many(CONFIGS[:3], progress=False)
    quadrs.simulate_many(CONFIGS[:3])  # default: stderr is not a terminal here
    assert capsys.readouterr().err == ""
    quadrs.ultimate_bound("lqr", [0.0, 0.01], duration=2.0, settle=1.0, progress=True)
    assert "2/2" in capsys.readouterr().err
    quadrs.envelope("lqr", starts=1, corners=False, duration=6.0, progress=True)
    assert "1/1" in capsys.readouterr().err
    if pytest.importorskip("distributed"):
        client = request.getfixturevalue("client")
        quadrs.simulate_many(CONFIGS[:3], client=client, progress=True, batch_size=1)
        assert "3/3" in capsys.readouterr().err


def test_progress_without_tqdm_is_no_bar_and_no_error(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "tqdm", None)  # import tqdm now raises ImportError
    out = quadrs.simulate_many(CONFIGS[:2], progress=True)
    assert len(out) == 2 and capsys.readouterr().err == ""


def test_progress_keeps_ctrl_c_prompt():
    """SIGINT during a local sweep with a bar: KeyboardInterrupt within a second."""
    pytest.importorskip("tqdm")
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    t0 = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        quadrs.simulate_many(long_configs(40, 1.0), progress=True)
    timer.join()
    assert time.monotonic() - t0 < 1.5


# ------------------------------------------------------------------ no Dask
def test_client_without_dask_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    msg = r'pip install "quadrs\[distributed\]".*pip install "\./crates/quad-py\[distributed\]"'
    for call in (lambda: quadrs.simulate_many(CONFIGS[:1], client=object()),
                 lambda: quadrs.envelope("lqr", starts=1, client=object()),
                 lambda: quadrs.ultimate_bound("lqr", [0.01], client=object())):
        with pytest.raises(ImportError, match=msg):
            call()
    # no client: no Dask needed
    assert len(quadrs.simulate_many(CONFIGS[:1], client=None)) == 1
