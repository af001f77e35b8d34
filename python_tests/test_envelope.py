"""The flight envelope from Python: quadrs.envelope, EnvelopeResult, plot_envelope, the
new scenario keywords (t0, motor_tau, monitor), SimResult.lost and the controllers'
envelope state."""

import numpy as np
import pytest

import quadrs


def test_envelope_study_small_set_all_recovered():
    r = quadrs.envelope("ndi", starts=4, seed=3)
    n = 4 + 8  # random starts, then the named corners
    assert isinstance(r, quadrs.EnvelopeResult) and len(r) == n
    assert r.kind[:4] == ["random"] * 4 and "tumbling" in r.kind and "yawed" in r.kind
    assert r.t0.shape == (n,) and r.x0.shape == (n, 12) and r.offset.shape == (n, 3)
    assert r.recovered.dtype == np.bool_ and bool(r.recovered.all())
    assert not r.excluded.any()
    assert r.failure == [None] * n
    assert all(t is not None and 0.0 <= t < 25.0 for t in r.recovery_time)
    assert np.all(r.peak_tilt < np.pi / 2) and np.all(r.late_tilt <= 1.15 + 0.05)
    assert np.all(np.linalg.norm(r.offset[:4], axis=1) <= 10.0)
    assert r.rate == 1.0
    s = r.summary
    assert s["random"] == {"starts": 4, "excluded": 0, "recovered": 4, "rate": 1.0}
    # seeded: the same call gives the same starts and outcomes
    again = quadrs.envelope("ndi", starts=4, seed=3)
    np.testing.assert_array_equal(again.x0, r.x0)
    np.testing.assert_array_equal(again.final_error, r.final_error)


def test_envelope_reports_failures_and_takes_options():
    # the report's LQR (no envelope measures) is lost from some of these starts
    r = quadrs.envelope("lqr", starts=6, corners=False, seed=1, form="report")
    assert len(r) == 6 and r.rate < 1.0
    bad = [f for f in r.failure if f is not None]
    assert bad and all(f.startswith(("lost:", "flipped", "not_converged", "tilt_")) for f in bad)
    assert all(t is None for t, ok in zip(r.recovery_time, r.recovered) if not ok)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(starts=-1), "`starts`"),
        (dict(starts=10**7), "`starts`"),
        (dict(reference="moon"), "unknown reference"),
        (dict(duration=0.0), "duration"),
        (dict(horizn=3), "unknown option"),
        (dict(max_tilt=1.3), "max_tilt"),
        (dict(workers=10**6), "`workers`"),
    ],
)
def test_envelope_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        quadrs.envelope("ndi", **kwargs)


def test_plot_envelope():
    from matplotlib.figure import Figure

    r = quadrs.envelope("lqr", starts=6, corners=True, seed=1, form="report")
    fig = quadrs.plot.plot_envelope(r)
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    assert "LQR" in fig._suptitle.get_text()
    with pytest.raises(ValueError, match="offset"):
        quadrs.plot.plot_envelope({"recovered": [True]})
    with pytest.raises(ValueError, match="recovered"):
        quadrs.plot.plot_envelope({"offset": np.zeros((3, 3)), "recovered": [True]})


def test_start_time_motor_lag_and_supervision():
    r = quadrs.simulate("ndi", duration=2.0, t0=12.5, motor_tau=0.03)
    assert r.t[0] == 12.5 and abs(r.wind[0, 0] - 5.0) < 1e-12
    assert r.u_cmd.shape == r.u.shape and not np.array_equal(r.u, r.u_cmd)
    assert r.lost is None and not r.diverged
    # the report's LQR from 3 m to the side of a hover point: lost, the log ends there
    x0 = np.zeros(12)
    x0[0], x0[2] = 3.0, 10.0
    lost = quadrs.simulate("lqr", duration=15.0, wind="none", reference=(0, 0, 10), x0=x0,
                           form="report")
    assert lost.diverged and lost.lost is not None
    reason, t = lost.lost
    assert reason in ("tilt", "rate", "singular") and 0 < t < 15
    assert len(lost) == round(t * 50)
    assert lost.metrics["lost"] == lost.lost
    safe = quadrs.simulate("lqr", duration=15.0, wind="none", reference=(0, 0, 10), x0=x0)
    assert safe.lost is None
    for bad in (dict(t0=-1.0), dict(motor_tau=-0.1), dict(motor_tau=float("nan"))):
        with pytest.raises(ValueError, match=next(iter(bad))):
            quadrs.simulate("ndi", duration=1.0, **bad)


def test_controllers_report_their_envelope_state():
    x = np.zeros(12)
    for c in (quadrs.Lqr(), quadrs.Ndi(), quadrs.Mpc(horizon=10)):
        assert c.envelope == "not_run"
        c.control(x, 0.0)
        assert c.envelope == "inside"
        x_tilted = x.copy()
        x_tilted[6] = 1.3  # beyond max_tilt = 1.15, not lost
        c.control(x_tilted, 0.02)
        assert c.envelope == "outside"
        x_tilted[6] = 1.5  # beyond max_tilt + 0.3
        c.control(x_tilted, 0.04)
        assert c.envelope == "lost"
        c.reset()
        assert c.envelope == "not_run"


def test_settable_references_equal_built_in_ones():
    """A flight stack's setpoints: set_hover and set_reference give the commands of a
    controller built with that reference, bit for bit."""
    x = np.zeros(12)
    x[0], x[2], x[3], x[6] = 1.0, 9.0, 0.3, 0.05
    for cls, kw in ((quadrs.Lqr, {}), (quadrs.Ndi, {}), (quadrs.Mpc, {"horizon": 10})):
        a = cls(**kw)
        a.set_hover([2.0, -1.0, 10.0])
        b = cls(reference=(2.0, -1.0, 10.0), **kw)
        for k in range(3):
            np.testing.assert_array_equal(a.control(x, 0.02 * k), b.control(x, 0.02 * k))
    # MPC rows sampled from the figure-8 at t + k dt equal the figure-8 itself
    a, b = quadrs.Mpc(horizon=10), quadrs.Mpc(horizon=10)
    t = 12.0
    rows = []
    for k in range(11):
        pos, vel, _ = quadrs.figure8(t + 0.02 * k)
        rows.append([*pos, *vel, 0.0])
    b.set_reference(np.array(rows))
    np.testing.assert_array_equal(a.control(x, t), b.control(x, t))
    with pytest.raises(ValueError, match="rows"):
        b.set_reference(np.zeros((12, 7)))  # more than horizon + 1
    with pytest.raises(ValueError, match="rows"):
        b.set_reference(np.zeros((3, 6)))
    with pytest.raises(ValueError, match="rows"):
        b.set_reference([[np.nan] * 7])
    with pytest.raises(ValueError, match="position"):
        b.set_hover([0.0, np.inf, 0.0])
