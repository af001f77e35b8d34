"""quadrs.plot on synthetic results built here with numpy (independent of the bindings).

plot.py imports nothing from the extension, so it is loaded straight from the source
tree: these tests check the code in the tree (not an older installed copy). The last
section plots real runs of the installed module.
"""

import importlib.util
import math
import pathlib
import types

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

_PLOT_PY = pathlib.Path(__file__).resolve().parents[1].joinpath(
    "crates", "quad-py", "python", "quadrs", "plot.py"
)

_spec = importlib.util.spec_from_file_location("quadrs_plot_source", _PLOT_PY)
qp = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(qp)

HOVER_RPM = math.sqrt(0.468 * 9.81 / 4 / 2.98e-3) * 60 / (2 * math.pi)


def synthetic(n=500, with_estimate=True):
    """A figure-8-like run: reference, a lagging noisy 'flight', rpm around hover, wind."""
    rng = np.random.default_rng(0)
    t = np.arange(n) * 0.02
    w = 2 * math.pi / 20
    ref = np.zeros((n, 12))
    ref[:, 0] = 20 * np.sin(w * t)
    ref[:, 1] = 20 * np.sin(w * t) * np.cos(w * t)
    ref[:, 2] = 5 + np.sin(w * t)
    ref[:, 3] = 20 * w * np.cos(w * t)
    ref[:, 4] = 20 * w * np.cos(2 * w * t)
    ref[:, 5] = w * np.cos(w * t)
    x = ref + 0.1 * rng.standard_normal((n, 12))
    wind = np.zeros((n, 3))
    wind[:, 0] = 5 * np.sin(2 * math.pi * t / 50)
    return types.SimpleNamespace(
        controller="andi",
        t=t,
        x=x,
        x_ref=ref,
        u=np.full((n, 4), 0.468 * 9.81 / 4),
        rpm=HOVER_RPM * (1 + 0.3 * np.sin(t)[:, None] * np.ones((1, 4))),
        wind=wind,
        wind_est=(wind + 0.1 * rng.standard_normal((n, 3))) if with_estimate else None,
        compute_time=np.abs(1e-4 + 2e-5 * rng.standard_normal(n)),
        mse=np.mean((x[:, :3] - ref[:, :3]) ** 2, axis=0),
    )


def bound_result():
    sigma = np.geomspace(1e-3, 5e-2, 6)
    return types.SimpleNamespace(
        sigma=sigma, bound=40 * sigma**2, mean_v=10 * sigma**2, predicted=11 * sigma**2
    )


RUN_PLOTS = [
    qp.plot_tracking,
    qp.plot_velocities,
    qp.plot_trajectory_3d,
    qp.plot_rpm,
    qp.plot_wind,
    qp.plot_solve_time,
]


def _save(fig, path):
    assert isinstance(fig, Figure)
    fig.savefig(path, dpi=60)
    assert path.stat().st_size > 1000
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("fn", RUN_PLOTS, ids=lambda f: f.__name__)
def test_each_plot_writes_a_png(fn, tmp_path):
    _save(fn(synthetic()), tmp_path / f"{fn.__name__}.png")


@pytest.mark.parametrize("fn", RUN_PLOTS, ids=lambda f: f.__name__)
def test_dict_of_arrays_works_too(fn, tmp_path):
    _save(fn(vars(synthetic())), tmp_path / f"{fn.__name__}.png")


def test_ultimate_bound_single_and_overlay(tmp_path):
    _save(qp.plot_ultimate_bound(bound_result()), tmp_path / "ub.png")
    b2 = vars(bound_result())
    b2["predicted"] = None  # a prediction is optional
    _save(qp.plot_ultimate_bound({"lqr": bound_result(), "mpc": b2}), tmp_path / "ub2.png")
    ax = qp.plot_ultimate_bound(bound_result()).axes[0]
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"


def test_plot_options(tmp_path):
    r = synthetic()
    _save(qp.plot_velocities(r, vz_limit=1.5, title="MPC"), tmp_path / "v.png")
    _save(qp.plot_solve_time(r, deadline=0.01), tmp_path / "s.png")
    params = types.SimpleNamespace(mass=0.5, g=9.81, kf=3e-3)
    _save(qp.plot_rpm(r, params=params, limits=(0.3, 1.6)), tmp_path / "r.png")


def test_rpm_limit_lines_are_at_the_actuator_limits():
    ax = qp.plot_rpm(synthetic()).axes[0]
    levels = sorted(
        float(line.get_ydata()[0]) for line in ax.get_lines() if len(set(line.get_ydata())) == 1
    )
    assert levels == pytest.approx([0.25 * HOVER_RPM, HOVER_RPM, 1.75 * HOVER_RPM])
    assert qp.hover_rpm() == pytest.approx(HOVER_RPM)


def test_solve_time_axis_and_deadline():
    ax = qp.plot_solve_time(synthetic()).axes[0]
    assert ax.get_yscale() == "log"
    assert any(
        np.allclose(line.get_ydata(), 20.0) for line in ax.get_lines()
    ), "no 20 ms deadline line"


def test_tracking_plots_the_reference():
    r = synthetic()
    fig = qp.plot_tracking(r)
    assert len(fig.axes) == 6
    ydata = [line.get_ydata() for line in fig.axes[0].get_lines()]
    assert any(np.array_equal(y, r.x_ref[:, 0]) for y in ydata)
    assert any(np.array_equal(y, r.x[:, 0]) for y in ydata)


# ----------------------------------------------------------------- bad input --


def test_no_wind_estimate_is_a_clear_error():
    with pytest.raises(ValueError, match="no wind estimate"):
        qp.plot_wind(synthetic(with_estimate=False))


@pytest.mark.parametrize("fn", RUN_PLOTS, ids=lambda f: f.__name__)
def test_wrong_shape(fn):
    r = synthetic()
    for name, bad in (
        ("x", r.x[:, :11]),
        ("x_ref", r.x_ref[:-1]),
        ("rpm", r.rpm[:, :3]),
        ("wind", r.wind.T),
        ("wind_est", r.wind_est[:, :2]),
        ("compute_time", r.compute_time[:, None]),
    ):
        setattr(r, name, bad)
    with pytest.raises(ValueError, match="shape|rows"):
        fn(r)


@pytest.mark.parametrize("fn", RUN_PLOTS, ids=lambda f: f.__name__)
def test_nan(fn):
    r = synthetic()
    for name in ("x", "x_ref", "rpm", "wind", "wind_est", "compute_time"):
        a = getattr(r, name).copy()
        a[7] = np.nan
        setattr(r, name, a)
    with pytest.raises(ValueError, match="NaN or inf"):
        fn(r)


@pytest.mark.parametrize("fn", RUN_PLOTS, ids=lambda f: f.__name__)
def test_missing_array_and_non_result(fn):
    with pytest.raises(ValueError, match="has no `t`"):
        fn(object())
    d = vars(synthetic())
    del d["x"], d["rpm"], d["wind"], d["compute_time"]
    with pytest.raises(ValueError, match="has no"):
        fn(d)


def test_non_numeric_and_empty():
    r = synthetic()
    r.t = ["a"] * len(r.t)
    with pytest.raises(ValueError, match="`t` is not a numeric array"):
        qp.plot_tracking(r)
    r = synthetic()
    r.t, r.x, r.x_ref = r.t[:0], r.x[:0], r.x_ref[:0]
    with pytest.raises(ValueError, match="empty"):
        qp.plot_tracking(r)
    r = synthetic()
    r.t = r.t[::-1].copy()
    with pytest.raises(ValueError, match="non-decreasing"):
        qp.plot_tracking(r)


def test_bad_options():
    r = synthetic()
    with pytest.raises(ValueError, match="vz_limit"):
        qp.plot_velocities(r, vz_limit=-1.0)
    with pytest.raises(ValueError, match="deadline"):
        qp.plot_solve_time(r, deadline=0.0)
    with pytest.raises(ValueError, match="limits"):
        qp.plot_rpm(r, limits=(1.75, 0.25))
    with pytest.raises(ValueError, match="limits"):
        qp.plot_rpm(r, limits=(0.25,))
    with pytest.raises(ValueError, match="params"):
        qp.plot_rpm(r, params=object())
    with pytest.raises(ValueError, match="kf"):
        qp.plot_rpm(r, params=types.SimpleNamespace(mass=0.5, g=9.81, kf=float("nan")))
    r.compute_time = -r.compute_time
    with pytest.raises(ValueError, match=">= 0"):
        qp.plot_solve_time(r)


def test_bad_bound_results():
    b = bound_result()
    b.bound = b.bound[:-1]
    with pytest.raises(ValueError, match="rows"):
        qp.plot_ultimate_bound(b)
    b = bound_result()
    b.mean_v = b.mean_v.copy()
    b.mean_v[0] = 0.0
    with pytest.raises(ValueError, match="> 0"):
        qp.plot_ultimate_bound(b)
    b = bound_result()
    b.predicted = b.predicted.copy()
    b.predicted[2] = np.inf
    with pytest.raises(ValueError, match="NaN or inf"):
        qp.plot_ultimate_bound({"ndi": b})
    with pytest.raises(ValueError, match="empty mapping"):
        qp.plot_ultimate_bound({})
    with pytest.raises(ValueError, match="has no `sigma`"):
        qp.plot_ultimate_bound(object())


# ------------------------------------------------------------ with the bindings --
# The installed module is part of every run of the suite (scripts/test_all.sh): a
# missing one, or a missing function, fails here instead of skipping.


@pytest.fixture(scope="module")
def quadrs_mod():
    import quadrs

    return quadrs


@pytest.fixture(scope="module")
def run(quadrs_mod):
    r = quadrs_mod.simulate("andi", duration=6.0)
    assert r.wind_est is not None  # ANDI estimates the wind: plot_wind has data
    return r


@pytest.mark.parametrize("fn", RUN_PLOTS, ids=lambda f: f.__name__)
def test_plot_a_real_run(quadrs_mod, run, fn, tmp_path):
    _save(fn(run), tmp_path / f"{fn.__name__}.png")
    _save(fn(run.to_dict()), tmp_path / f"{fn.__name__}_dict.png")


def test_plot_wind_without_estimate(quadrs_mod):
    with pytest.raises(ValueError, match="estimates no wind"):
        qp.plot_wind(quadrs_mod.simulate("open_loop", duration=0.5))


def test_plot_real_ultimate_bound(quadrs_mod, tmp_path):
    b = quadrs_mod.ultimate_bound("lqr", [0.005, 0.02], duration=6.0, settle=2.0)
    _save(qp.plot_ultimate_bound(b), tmp_path / "b.png")


def test_plot_all_names():
    assert qp.__all__ and all(
        n.startswith("plot_") and callable(getattr(qp, n)) for n in qp.__all__
    )


def test_ultimate_bound_lqr_matches_linear_theory(quadrs_mod):
    """For the LQR, mean V agrees with trace(P S) within a few tens of percent, and V
    scales with sigma^2."""
    b = quadrs_mod.ultimate_bound("lqr", [0.01, 0.04], duration=30.0)
    assert b.bound.shape == b.mean_v.shape == b.predicted.shape == (2,)
    np.testing.assert_allclose(b.mean_v, b.predicted, rtol=0.35)
    assert 10 < b.mean_v[1] / b.mean_v[0] < 22  # (0.04 / 0.01)^2 = 16
    assert np.all(b.bound >= b.mean_v)
    with pytest.raises(ValueError, match="`sigmas`"):
        quadrs_mod.ultimate_bound("lqr", [])
    with pytest.raises(ValueError, match="`sigmas`"):
        quadrs_mod.ultimate_bound("lqr", [-0.1])
    with pytest.raises(ValueError, match="controller 'pid'"):
        quadrs_mod.ultimate_bound("pid", [0.01])


def test_ultimate_bound_takes_controller_options(quadrs_mod):
    """The sweep builds the controller with the options given: an MPC at another horizon
    without the vz bound (near hover no bound is active, so V agrees with the default
    MPC's and with trace(P S)); ANDI on the report's measurement set, which measures no
    position, has no asymptotically stable closed loop and so no bound (a ValueError that
    says so); bad options are ValueErrors naming them."""
    kw = dict(duration=12.0, settle=2.0)
    d = quadrs_mod.ultimate_bound("mpc", [0.02], **kw)
    m = quadrs_mod.ultimate_bound(
        "mpc", [0.02], horizon=10, state_constraints=False, fast_path=False, **kw
    )
    # (entries that are numerically zero differ at 1e-10 of the largest)
    np.testing.assert_allclose(m.p, d.p, rtol=1e-9, atol=1e-12 * np.abs(d.p).max())
    np.testing.assert_allclose(m.mean_v, d.mean_v, rtol=1e-3)
    np.testing.assert_allclose(m.mean_v, m.predicted, rtol=0.35)
    full = quadrs_mod.ultimate_bound("andi", [0.02], **kw)
    assert np.all(np.isfinite(full.mean_v))
    # the report's set measures no position: no position feedback, no ultimate bound
    with pytest.raises(ValueError, match="not asymptotically stable"):
        quadrs_mod.ultimate_bound("andi", [0.02], measurement="report", **kw)
    with pytest.raises(ValueError, match="horizon"):
        quadrs_mod.ultimate_bound("mpc", [0.02], horizon=0)
    with pytest.raises(ValueError, match="measurement"):
        quadrs_mod.ultimate_bound("andi", [0.02], measurement="gps")
