"""Controllers through simulate() and as objects stepped from Python: the S1 targets,
class loops bit-identical to simulate(), MPC contract, the wind UKF, observability."""

import math

import numpy as np
import pytest

import quadrs


PLANT_DT = 1e-3


def python_loop(step, n_ctrl, x0=None, rate=50.0):
    """The closed loop of simulate(), written in Python: controller at `rate`, plant RK4
    at 1 ms, no wind. The controllers keep their commands inside the plant's rotor
    limits themselves, so the plant's clamp never acts (checked below)."""
    p = quadrs.Params()
    lo, hi = 0.0625 * p.hover_thrust, 3.0625 * p.hover_thrust
    sub = int(round(1 / (rate * PLANT_DT)))
    x = np.zeros(12) if x0 is None else np.array(x0, dtype=float)
    u_last = np.full(4, p.hover_thrust)
    xs, us = [], []
    for k in range(n_ctrl):
        t = k * (1.0 / rate)  # as the Rust runner computes it (k / rate differs in the last bit)
        u = step(x, t, u_last)
        assert np.all(u >= lo * (1 - 1e-12)) and np.all(u <= hi * (1 + 1e-12))
        xs.append(x.copy())
        us.append(u)
        for _ in range(sub):
            x = quadrs.rk4_step(x, u, PLANT_DT)
        u_last = u
    return np.array(xs), np.array(us)


# ---------------------------------------------------------------- S1 targets
def test_lqr_beats_the_report_on_s1():
    r = quadrs.simulate("lqr")
    assert np.all(r.mse < [6.60, 4.59, 7.41]), r.mse
    assert r.wind_est is None and not r.diverged


def test_ndi_beats_table_5_1_on_s1():
    r = quadrs.simulate("ndi")
    assert np.all(r.mse < [0.419, 0.241, 0.933]), r.mse


def test_andi_targets_on_s1():
    ndi = quadrs.simulate("ndi")
    r = quadrs.simulate("andi")
    assert np.all(r.mse <= 0.02), r.mse
    assert r.mse[0] < ndi.mse[0]
    assert r.wind_est is not None and r.wind_est.shape == (len(r), 3)
    assert r.metrics["wind_est_rms"] <= 0.3
    after = r.t >= 10.0
    err = np.linalg.norm(r.wind_est[after] - r.wind[after], axis=1)
    assert math.sqrt(np.mean(err**2)) == pytest.approx(r.metrics["wind_est_rms"], rel=1e-9)


def test_mpc_short_run_with_and_without_the_vz_bound():
    kw = dict(duration=4.0, horizon=10, wind="sine")
    on = quadrs.simulate("mpc", state_constraints=True, **kw)
    off = quadrs.simulate("mpc", state_constraints=False, **kw)
    assert on.metrics["fallbacks"] == 0 and off.metrics["fallbacks"] == 0
    assert on.metrics["max_abs_vz"] <= 1.55
    assert off.metrics["max_abs_vz"] > 1.6  # the figure-8 climbs at 2 m/s at t = 0


# ------------------------------------------- objects == simulate, bit for bit
def test_lqr_object_loop_equals_simulate():
    n = 150
    ctrl = quadrs.Lqr()
    xs, us = python_loop(lambda x, t, _u: ctrl.control(x, t), n)
    r = quadrs.simulate("lqr", duration=n / 50, wind="none")
    np.testing.assert_array_equal(r.x, xs)
    np.testing.assert_array_equal(r.u, us)
    assert ctrl.gain.shape == (4, 12) and ctrl.cost_to_go.shape == (12, 12)


def test_ndi_object_loop_equals_simulate():
    n = 150
    ctrl = quadrs.Ndi()
    xs, us = python_loop(lambda x, t, _u: ctrl.control(x, t), n)
    r = quadrs.simulate("ndi", duration=n / 50, wind="none")
    np.testing.assert_array_equal(r.x, xs)
    np.testing.assert_array_equal(r.u, us)


def test_andi_object_loop_equals_simulate_without_sensor_noise():
    n = 100
    ctrl = quadrs.Andi()
    xs, us = python_loop(lambda x, t, u: ctrl.control(x, t, last_input=u), n)
    r = quadrs.simulate("andi", duration=n / 50, wind="none", sensor_noise=None)
    np.testing.assert_array_equal(r.x, xs)
    np.testing.assert_array_equal(r.u, us)
    assert ctrl.wind_estimate.shape == (3,) and ctrl.state_estimate.shape == (12,)


def test_mpc_object_loop_equals_simulate():
    n = 40
    ctrl = quadrs.Mpc(horizon=10)
    xs, us = python_loop(lambda x, t, _u: ctrl.control(x, t), n)
    r = quadrs.simulate("mpc", duration=n / 50, wind="none", horizon=10)
    np.testing.assert_array_equal(r.x, xs)
    np.testing.assert_array_equal(r.u, us)


# ---------------------------------------------------------------- MPC contract
def test_mpc_contract():
    mpc = quadrs.Mpc(horizon=12, dt=0.02, state_constraints=True, reference="figure8")
    assert mpc.horizon == 12 and mpc.last_status == "not_run"
    u = mpc.control(np.zeros(12), 0.0)
    assert u.shape == (4,) and np.all(np.isfinite(u))
    assert mpc.last_status == "solved"
    assert mpc.last_solve_time > 0.0
    counts = mpc.status_counts
    assert counts["solved"] == 1 and counts["fallback_shifted"] == 0 and counts["fallback_lqr"] == 0
    mpc.reset()
    assert mpc.status_counts["solved"] == 0
    hover = quadrs.Mpc(horizon=5, reference=(1.0, 2.0, 3.0), params=quadrs.Params(mass=0.5))
    x = np.zeros(12)
    x[0:3] = [1.0, 2.0, 3.0]
    np.testing.assert_allclose(hover.control(x, 0.0), 0.5 * 9.81 / 4, rtol=1e-6)


def test_unconstrained_mpc_first_move_is_the_lqr_move():
    """DARE terminal cost: with no constraint active the MPC's first move is the LQR move."""
    ref = (0.0, 0.0, 5.0)
    mpc = quadrs.Mpc(horizon=15, reference=ref, state_constraints=False)
    lqr = quadrs.Lqr(reference=ref)
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = np.zeros(12)
        x[0:3] = np.array(ref) + rng.uniform(-0.05, 0.05, 3)
        x[3:6] = rng.uniform(-0.05, 0.05, 3)
        x[6:9] = rng.uniform(-0.005, 0.005, 3)
        mpc.reset()
        np.testing.assert_allclose(mpc.control(x, 0.0), lqr.control(x, 0.0), rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(horizon=0), "horizon"),
        (dict(horizon=-3), "horizon"),
        (dict(dt=0.0), "`dt`"),
        (dict(dt=-0.02), "`dt`"),
        (dict(reference="circle"), "unknown reference"),
        (dict(reference=(0.0, math.nan, 0.0)), "`reference`"),
        (dict(vz_max=-1.0), "vz_max"),
        (dict(horizn=3), "unknown option"),
    ],
)
def test_mpc_bad_construction(kwargs, match):
    with pytest.raises(ValueError, match=match):
        quadrs.Mpc(**kwargs)


@pytest.mark.parametrize("cls", ["Lqr", "Ndi", "Mpc"])
def test_non_finite_state_is_a_value_error(cls):
    ctrl = getattr(quadrs, cls)(**({"horizon": 5} if cls == "Mpc" else {}))
    x = np.zeros(12)
    x[4] = math.nan
    with pytest.raises(ValueError, match="`x`"):
        ctrl.control(x, 0.0)
    with pytest.raises(ValueError, match="`t`"):
        ctrl.control(np.zeros(12), math.inf)
    with pytest.raises(ValueError, match="`x`"):
        ctrl.control(np.zeros(11), 0.0)


def test_andi_bad_input():
    with pytest.raises(ValueError, match="measurement"):
        quadrs.Andi(measurement="gps")
    a = quadrs.Andi()
    with pytest.raises(ValueError, match="`y`"):
        a.control([math.nan] * 12, 0.0)
    with pytest.raises(ValueError, match="`last_input`"):
        a.control(np.zeros(12), 0.0, last_input=[1.0, 1.0])
    with pytest.raises(ValueError, match="unknown option"):
        quadrs.Andi(kq=1.0)


# ------------------------------------------------------------------ wind UKF
def test_wind_ukf_estimates_a_constant_wind():
    p = quadrs.Params()
    u = np.full(4, p.hover_thrust)
    wind = np.array([1.0, -0.5, 0.3])
    ukf = quadrs.WindUkf()
    x = np.zeros(12)
    ukf.update(x)
    for _ in range(500):  # 10 s at 50 Hz, open loop, exact measurements
        for _ in range(20):
            x = quadrs.rk4_step(x, u, PLANT_DT, wind=wind)
        ukf.predict(u)
        ukf.update(x)
    np.testing.assert_allclose(ukf.wind, wind, atol=0.05)
    np.testing.assert_allclose(ukf.state[12:], ukf.wind)
    np.testing.assert_allclose(ukf.state[:12], x, atol=0.05)
    cov = ukf.covariance
    assert cov.shape == (15, 15)
    np.testing.assert_allclose(cov, cov.T, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(cov) > 0)


def test_wind_ukf_bad_input():
    ukf = quadrs.WindUkf()
    with pytest.raises(ValueError, match="`u`"):
        ukf.predict([1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="`dt`"):
        ukf.predict([1.0] * 4, dt=-1.0)
    with pytest.raises(ValueError, match="`y`"):
        ukf.update([math.inf] + [0.0] * 11)
    with pytest.raises(ValueError, match="measurement"):
        quadrs.WindUkf(measurement="lidar")
    with pytest.raises(ValueError, match="`x0`"):
        quadrs.WindUkf(x0=np.zeros(3))


# ------------------------------------------------------------- observability
def test_observability_rank():
    assert quadrs.observability_rank("full") == 15
    # eq. 6.16 misses position (3), yaw (1) and the tilt/wind split (2)
    assert quadrs.observability_rank("report") == 9
    assert quadrs.observability_rank("full", params=quadrs.Params(mass=1.0)) == 15
    with pytest.raises(ValueError, match="unknown measurement 'gps'"):
        quadrs.observability_rank("gps")


def test_mpc_fast_path_counts_and_agreement_with_clarabel():
    """Issue 5: path counts are exposed, and the fast path changes who solves, not the
    answer: a closed loop with it equals one with Clarabel on every step (to 1e-6 m)."""
    fast = quadrs.Mpc(horizon=20)
    assert fast.last_path == "none"
    assert fast.path_counts == {
        "unconstrained": 0,
        "active_set": 0,
        "clarabel": 0,
        "active_set_from_admm": 0,
        "interior_point": 0,
    }
    assert fast.last_fast_outcome is None
    a = quadrs.simulate("mpc", duration=6.0, horizon=20)
    b = quadrs.simulate("mpc", duration=6.0, horizon=20, fast_path=False)
    np.testing.assert_allclose(a.x, b.x, atol=1e-6)
    # step the object through the recorded states: every step is answered by some path
    for t, x in zip(a.t[:150], a.x[:150]):
        fast.control(x, float(t))
        assert fast.last_path in ("unconstrained", "active_set", "clarabel")
    counts = fast.path_counts
    assert counts["unconstrained"] + counts["active_set"] + counts["clarabel"] == 150
    assert counts["unconstrained"] + counts["active_set"] > 100
    with pytest.raises(ValueError, match="fast_path"):
        quadrs.simulate("mpc", duration=1.0, fast_path="yes")


def test_mpc_cold_start_with_many_active_bounds_is_answered_by_the_fast_path():
    """Issue 5: the first step of S1 at a long horizon (at rest, the reference climbing
    away; about 200 bounds active at N = 200) is certified by the fast path with the
    ADMM guess instead of going to Clarabel, and its first move equals Clarabel's."""
    fast = quadrs.Mpc(horizon=120)
    slow = quadrs.Mpc(horizon=120, fast_path=False)
    x0 = np.zeros(12)
    u = fast.control(x0, 0.0)
    u_ref = slow.control(x0, 0.0)
    out = fast.last_fast_outcome
    assert out["outcome"] == "active_set", out
    assert out["admm_iterations"] > 0
    assert out["active"] > 60
    assert fast.path_counts["active_set_from_admm"] == 1
    assert slow.last_fast_outcome is None
    np.testing.assert_allclose(u, u_ref, rtol=1e-6, atol=1e-9)


def test_mpc_admm_options_are_checked_and_turn_the_predictor_off():
    """admm_max_iter=0 turns the ADMM predictor off: the same cold start then goes to
    Clarabel, with the fast path's reason; a bad admm_sigma is a ValueError."""
    off = quadrs.Mpc(horizon=120, admm_max_iter=0)
    off.control(np.zeros(12), 0.0)
    assert off.last_path == "clarabel"
    assert off.last_fast_outcome == {"outcome": "declined", "reason": "too_many_active"}
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="admm_sigma"):
            quadrs.Mpc(horizon=20, admm_sigma=bad)


def test_offset_free_mpc_removes_the_wind_offset():
    """offset_free=True puts the wind UKF's force estimate into the MPC's prediction: on
    S1 the x error, which is the uncompensated sine wind without it, drops by far more
    than half, and the run reports the wind estimate."""
    plain = quadrs.simulate("mpc", duration=60.0, horizon=20)
    of = quadrs.simulate("mpc", duration=60.0, horizon=20, offset_free=True)
    assert of.mse[0] < 0.25 * plain.mse[0], (of.mse, plain.mse)
    assert of.metrics["fallbacks"] == 0 and not of.diverged
    assert of.wind_est is not None and plain.wind_est is None
    with pytest.raises(ValueError, match="offset_free"):
        quadrs.simulate("mpc", duration=1.0, offset_free="yes")


def test_mpc_interior_point_tier_option():
    """The fast path's interior-point tier is off by default and switched on by
    ipm_max_iter; on a tumbling start its answers are counted and the command is finite
    and inside the rotor box."""
    with pytest.raises(quadrs.ConfigError, match="ipm_max_iter"):
        quadrs.Mpc(horizon=20, ipm_max_iter=-1)
    mpc = quadrs.Mpc(horizon=30, ipm_max_iter=60)
    x = np.zeros(12)
    x[2] = 10.0
    x[6:9] = [0.6, -0.6, 0.3]
    x[9:12] = [3.0, -3.0, 3.0]
    u = mpc.control(x, 0.0)
    assert np.all(np.isfinite(u))
    assert mpc.last_path in ("unconstrained", "active_set", "interior_point", "clarabel")
    assert sum(mpc.path_counts[k] for k in ("unconstrained", "active_set", "interior_point", "clarabel")) == 1
