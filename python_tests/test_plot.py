"""Plots: every plot_* returns a figure that saves to a non-empty PNG."""

import numpy as np
import pytest

import quadrs

pytest.importorskip("matplotlib")
from quadrs import plot  # noqa: E402


@pytest.fixture(scope="module")
def run():
    name = "andi" if "andi" in quadrs.available_controllers() else "open_loop"
    return quadrs.simulate(name, duration=6.0)


@pytest.mark.parametrize(
    "fn", ["plot_tracking", "plot_velocities", "plot_trajectory_3d", "plot_rpm", "plot_solve_time"]
)
def test_plot_writes_png(run, fn, tmp_path):
    fig = getattr(plot, fn)(run)
    path = tmp_path / f"{fn}.png"
    fig.savefig(path, dpi=60)
    assert path.stat().st_size > 1000


def test_plot_wind(run, tmp_path):
    if run.wind_est is None:
        pytest.skip("needs an estimating controller")
    fig = plot.plot_wind(run)
    fig.savefig(tmp_path / "w.png", dpi=60)
    assert (tmp_path / "w.png").stat().st_size > 1000
    with pytest.raises(ValueError, match="estimates no wind"):
        plot.plot_wind(quadrs.simulate("open_loop", duration=0.5))


def test_plot_ultimate_bound(tmp_path):
    b = quadrs.ultimate_bound("lqr", [0.005, 0.02], duration=6.0, settle=2.0)
    fig = plot.plot_ultimate_bound(b)
    fig.savefig(tmp_path / "b.png", dpi=60)
    assert (tmp_path / "b.png").stat().st_size > 1000


def test_plot_all_names():
    assert all(n.startswith("plot_") and callable(getattr(plot, n)) for n in plot.__all__)


def test_ultimate_bound_lqr_matches_linear_theory():
    """For the LQR, mean V agrees with trace(P S) within a few tens of percent, and V
    scales with sigma^2."""
    b = quadrs.ultimate_bound("lqr", [0.01, 0.04], duration=30.0)
    assert b.bound.shape == b.mean_v.shape == b.predicted.shape == (2,)
    np.testing.assert_allclose(b.mean_v, b.predicted, rtol=0.35)
    assert 10 < b.mean_v[1] / b.mean_v[0] < 22  # (0.04 / 0.01)^2 = 16
    assert np.all(b.bound >= b.mean_v)
    with pytest.raises(ValueError, match="`sigmas`"):
        quadrs.ultimate_bound("lqr", [])
    with pytest.raises(ValueError, match="`sigmas`"):
        quadrs.ultimate_bound("lqr", [-0.1])
    with pytest.raises(ValueError, match="controller 'pid'"):
        quadrs.ultimate_bound("pid", [0.01])
