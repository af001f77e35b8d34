"""simulate / simulate_many: shapes, determinism, physics of an open-loop run against a
closed-form solution, parallel == serial, GIL released, saving, bad input."""

import math
import threading
import time

import numpy as np
import pytest

import quadrs


ARRAYS = ["t", "x", "x_ref", "u", "rpm", "wind", "saturated", "compute_time", "mse"]


def test_shapes_and_types():
    # the open loop drifts away in the gust: without the supervision the run is not
    # ended when the vehicle is lost
    r = quadrs.simulate("open_loop", duration=10.0, monitor=False)
    n = 500  # 50 Hz
    assert isinstance(r, quadrs.SimResult) and len(r) == n
    assert r.controller == "open_loop"
    assert r.t.shape == (n,) and r.x.shape == (n, 12) and r.x_ref.shape == (n, 12)
    assert r.u.shape == (n, 4) and r.rpm.shape == (n, 4) and r.wind.shape == (n, 3)
    assert r.saturated.shape == (n,) and r.saturated.dtype == np.bool_
    assert r.compute_time.shape == (n,) and r.mse.shape == (3,)
    assert r.wind_est is None  # open loop estimates nothing
    np.testing.assert_allclose(np.diff(r.t), 0.02, rtol=1e-9)
    for k in ARRAYS:
        assert getattr(r, k).dtype in (np.float64, np.bool_)
    m = r.metrics
    assert set(m) >= {"mse", "rms", "max_error", "saturation_time", "rpm_min", "rpm_max",
                      "wind_est_rms", "compute_median", "compute_max", "diverged"}
    assert m["wind_est_rms"] is None and m["diverged"] is False
    np.testing.assert_allclose(m["mse"], r.mse)
    # x_ref is the figure-8
    for k in (0, 137, 499):
        pos, vel, _ = quadrs.figure8(r.t[k])
        np.testing.assert_allclose(r.x_ref[k, 0:3], pos, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(r.x_ref[k, 3:6], vel, rtol=1e-12, atol=1e-12)
    # mse is the mean of the squared position error
    e = r.x[:, 0:3] - r.x_ref[:, 0:3]
    np.testing.assert_allclose(r.mse, (e**2).mean(axis=0), rtol=1e-12)


def test_open_loop_without_wind_stays_at_rest():
    r = quadrs.simulate("open_loop", duration=20.0, wind="none")
    assert np.all(r.x == 0.0)
    p = quadrs.Params()
    np.testing.assert_allclose(r.u, p.hover_thrust)
    rpm = math.sqrt(p.hover_thrust / p.kf) * 60 / (2 * math.pi)
    np.testing.assert_allclose(r.rpm, rpm, rtol=1e-12)


def test_open_loop_in_the_report_gust_matches_closed_form():
    """Hover thrust, level attitude: m v' = -A v + 5 sin(w t) along x, exactly solvable.

    The plant holds the force over each 1 ms step (sampled at the step start), which
    is, to second order in h, the sine delayed by h / 2: solve with that phase."""
    p = quadrs.Params()
    h = 1e-3
    r = quadrs.simulate("open_loop", duration=60.0, wind="sine")
    a, b, w = p.drag / p.mass, 5.0 / p.mass, 2 * math.pi / 50
    phi = w * h / 2
    t = r.t
    k = b / (a * a + w * w)
    vp = lambda s: k * (a * np.sin(w * s - phi) - w * np.cos(w * s - phi))  # noqa: E731
    xp = lambda s: k * (-a / w * np.cos(w * s - phi) - np.sin(w * s - phi))  # noqa: E731
    c = -vp(0.0)
    v = vp(t) + c * np.exp(-a * t)
    x = xp(t) - xp(0.0) + c * (1 - np.exp(-a * t)) / a
    np.testing.assert_allclose(r.wind[:, 0], 5.0 * np.sin(w * t), atol=1e-12)
    assert np.all(r.wind[:, 1:] == 0)
    np.testing.assert_allclose(r.x[:, 3], v, rtol=0, atol=1e-5)
    np.testing.assert_allclose(r.x[:, 0], x, rtol=0, atol=1e-4)
    # without the h/2 phase the error is first order (b h / 2 ~ 5e-3 m/s): the test sees it
    assert np.max(np.abs(r.x[:, 3] - (v - vp(t) + k * (a * np.sin(w * t) - w * np.cos(w * t))))) > 1e-3
    assert np.max(np.abs(r.x[:, [1, 2, 4, 5, 6, 7, 8, 9, 10, 11]])) < 1e-9


def test_same_seed_same_arrays_other_seed_differs():
    kw = dict(duration=10.0, wind="noise", noise_sigma=0.5)
    a = quadrs.simulate("open_loop", seed=3, **kw)
    b = quadrs.simulate("open_loop", seed=3, **kw)
    c = quadrs.simulate("open_loop", seed=4, **kw)
    for k in ARRAYS:
        if k != "compute_time":
            np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
    assert not np.array_equal(a.x, c.x)


def test_band_wind_is_seeded():
    a = quadrs.simulate("open_loop", duration=5.0, wind="band", seed=1)
    b = quadrs.simulate("open_loop", duration=5.0, wind="band", seed=1, band_rms=[1.5, 1.5, 0.5])
    c = quadrs.simulate("open_loop", duration=5.0, wind="band", seed=2)
    np.testing.assert_array_equal(a.wind, b.wind)
    assert not np.array_equal(a.wind, c.wind)
    assert np.any(a.wind[:, 2] != 0)


def test_scenario_options():
    p = quadrs.Params(mass=0.6)
    x0 = np.zeros(12)
    x0[2] = 5.0
    r = quadrs.simulate("open_loop", duration=2.0, wind="none", params=p, x0=x0,
                        reference=(1.0, 2.0, 3.0), plant_dt=0.002, control_rate=100.0,
                        sensor_noise=None)
    assert len(r) == 200
    np.testing.assert_allclose(r.x_ref[:, 0:3], [[1.0, 2.0, 3.0]] * 200)
    np.testing.assert_allclose(r.u, p.hover_thrust)
    np.testing.assert_allclose(r.x[:, 2], 5.0, atol=1e-12)
    # a controller built on other params than the plant's (model mismatch)
    r2 = quadrs.simulate("open_loop", duration=2.0, wind="none", params=p,
                         controller_params=quadrs.Params())
    assert r2.x[-1, 5] < -0.5  # default hover thrust is too little for 0.6 kg
    r3 = quadrs.simulate("open_loop", duration=1.0, wind="none", thrust=[1.0, 1.0, 1.0, 1.0])
    np.testing.assert_allclose(r3.u, 1.0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(controller="pid"), "unknown controller 'pid'"),
        (dict(controller="open_loop", wind="gale"), "unknown wind 'gale'"),
        (dict(controller="open_loop", duration=-1.0), "`duration`"),
        (dict(controller="open_loop", duration=math.nan), "`duration`"),
        (dict(controller="open_loop", duration=0.001), "duration"),
        (dict(controller="open_loop", control_rate=0.0), "`control_rate`"),
        (dict(controller="open_loop", control_rate=33.0), "control_rate"),
        (dict(controller="open_loop", seed=-1), "`seed`"),
        (dict(controller="open_loop", x0=np.zeros(11)), "`x0`"),
        (dict(controller="open_loop", x0=[math.nan] * 12), "`x0`"),
        (dict(controller="open_loop", params="heavy"), "`params`"),
        (dict(controller="open_loop", reference="circle"), "unknown reference"),
        (dict(controller="open_loop", reference=(0.0, math.inf, 0.0)), "`reference`"),
        (dict(controller="open_loop", noise_sigma=-0.1), "`noise_sigma`"),
        (dict(controller="open_loop", sensor_noise={"position": -1.0}), "sensor_noise"),
        (dict(controller="open_loop", sensor_noise={"gps": 1.0}), "unknown key 'gps'"),
        (dict(controller="open_loop", horizn=3), "unknown option\\(s\\) for controller 'open_loop': horizn"),
        (dict(controller="open_loop", thrust=[1.0, 2.0]), "`thrust`"),
        (dict(controller="open_loop", thrust=-1.0), "`thrust`"),
        (dict(controller="open_loop", band_rms=[1, 1, 1]), "band"),
    ],
)
def test_bad_input_raises_value_error(kwargs, match):
    kwargs = dict(kwargs)
    ctrl = kwargs.pop("controller")
    with pytest.raises(ValueError, match=match):
        quadrs.simulate(ctrl, **kwargs)


def test_available_controllers():
    """Every controller of the contract is in every build, in documentation order, and
    each flies."""
    av = quadrs.available_controllers()
    assert av == ["lqr", "ndi", "andi", "mpc", "open_loop"]
    for name in av:
        r = quadrs.simulate(name, duration=0.2, **({"horizon": 3} if name == "mpc" else {}))
        assert len(r) == 10 and r.controller == name


# ------------------------------------------------------------ simulate_many
def _configs():
    return [
        dict(controller="open_loop", duration=8.0, wind="noise", noise_sigma=0.3, seed=s)
        for s in range(5)
    ] + [
        dict(controller="open_loop", duration=5.0, wind="band", seed=7,
             params=quadrs.Params(mass=0.5)),
        dict(controller="open_loop", duration=4.0),
    ]


@pytest.mark.parametrize("workers", [None, 1, 3])
def test_simulate_many_equals_serial(workers):
    configs = _configs()
    many = quadrs.simulate_many(configs, workers=workers)
    assert len(many) == len(configs)
    for cfg, got in zip(configs, many):
        cfg = dict(cfg)
        want = quadrs.simulate(cfg.pop("controller"), **cfg)
        for k in ARRAYS:
            if k != "compute_time":
                np.testing.assert_array_equal(getattr(got, k), getattr(want, k), err_msg=k)
        m_got, m_want = got.metrics, want.metrics
        for k in m_want:
            if not k.startswith("compute"):
                assert m_got[k] == m_want[k], k


def test_simulate_many_errors():
    with pytest.raises(ValueError, match=r"configs\[1\]: unknown controller 'x'"):
        quadrs.simulate_many([dict(controller="open_loop"), dict(controller="x")])
    with pytest.raises(ValueError, match=r"configs\[0\]: missing key 'controller'"):
        quadrs.simulate_many([dict(duration=1.0)])
    with pytest.raises(ValueError, match=r"configs\[0\]: must be a dict"):
        quadrs.simulate_many(["open_loop"])
    with pytest.raises(ValueError, match=r"configs\[0\]: `duration`"):
        quadrs.simulate_many([dict(controller="open_loop", duration=-2.0)])
    with pytest.raises(ValueError, match="`workers`"):
        quadrs.simulate_many([], workers=0)
    assert quadrs.simulate_many([]) == []


# ---------------------------------------------------------------------- GIL
def test_gil_is_released_while_simulating():
    """A Python thread keeps running while simulate() runs: it records timestamps,
    and some must fall well inside the call (impossible if the GIL were held)."""
    duration = 100.0
    while True:
        t0 = time.perf_counter()
        quadrs.simulate("open_loop", duration=duration, wind="none", monitor=False)
        if time.perf_counter() - t0 > 0.3 or duration > 5000:
            break
        duration *= 2
    stamps = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            stamps.append(time.perf_counter())
            time.sleep(0.0005)

    th = threading.Thread(target=tick)
    th.start()
    time.sleep(0.02)
    t0 = time.perf_counter()
    quadrs.simulate("open_loop", duration=duration, wind="none", monitor=False)
    t1 = time.perf_counter()
    stop.set()
    th.join()
    lo, hi = t0 + 0.25 * (t1 - t0), t1 - 0.25 * (t1 - t0)
    inside = [s for s in stamps if lo < s < hi]
    assert len(inside) >= 10, (len(inside), t1 - t0)


# ------------------------------------------------------------------ saving
def test_to_dict_npz_csv(tmp_path):
    r = quadrs.simulate("open_loop", duration=3.0, wind="sine")
    d = r.to_dict()
    assert d["controller"] == "open_loop"
    assert d["x"] is r.x and d["wind_est"] is None
    assert d["metrics"] == r.metrics
    npz = tmp_path / "run.npz"
    r.save_npz(npz)
    with np.load(npz) as z:
        for k in ARRAYS:
            np.testing.assert_array_equal(z[k], getattr(r, k))
        assert "wind_est" not in z
        assert float(z["metric_saturation_time"]) == r.metrics["saturation_time"]
        assert str(z["controller"]) == "open_loop"
    csv = tmp_path / "run.csv"
    r.save_csv(str(csv))
    header = csv.read_text().splitlines()[0].split(",")
    assert header[0] == "t" and header[1] == "x0" and "rpm4" in header and header[-1] == "compute_time"
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert data.shape == (len(r), len(header))
    np.testing.assert_array_equal(data[:, 0], r.t)
    np.testing.assert_array_equal(data[:, 1:13], r.x)
    np.testing.assert_array_equal(data[:, 25:29], r.u)
    with pytest.raises(OSError):
        r.save_csv(tmp_path / "no" / "such" / "dir.csv")
