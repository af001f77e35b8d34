"""The model functions checked against independent NumPy references:
a Newton-Euler rigid body, a NumPy RK4 over quadrs.dynamics, finite differences
of the figure-8 and of the dynamics, and a power series of the ZOH exponential."""

import math

import numpy as np
import pytest

import quadrs

from conftest import random_state


# ------------------------------------------------------ independent references
def rotation(phi, theta, psi):
    """Body-to-inertial R = Rz(psi) Ry(theta) Rx(phi), built from elementary rotations."""
    c, s = np.cos, np.sin
    rx = np.array([[1, 0, 0], [0, c(phi), -s(phi)], [0, s(phi), c(phi)]])
    ry = np.array([[c(theta), 0, s(theta)], [0, 1, 0], [-s(theta), 0, c(theta)]])
    rz = np.array([[c(psi), -s(psi), 0], [s(psi), c(psi), 0], [0, 0, 1]])
    return rz @ ry @ rx


def euler_rate_map(phi, theta):
    """omega_body = W(eta) eta_dot for ZYX angles."""
    c, s = np.cos, np.sin
    return np.array([
        [1, 0, -s(theta)],
        [0, c(phi), s(phi) * c(theta)],
        [0, -s(phi), c(phi) * c(theta)],
    ])


def newton_euler(x, u, wind, p):
    """Rigid-body derivative in body rates: I w' = M - w x I w, mapped back to
    Euler angles; rotor layout + (front, right, back, left), rotor 1 CCW."""
    vel, eta, etad = x[3:6], x[6:9], x[9:12]
    l, c = p.arm, p.km / p.kf
    thrust = u.sum()
    moments = np.array([l * (u[3] - u[1]), l * (u[2] - u[0]), c * (-u[0] + u[1] - u[2] + u[3])])
    r = rotation(*eta)
    acc = (r[:, 2] * thrust - p.drag * vel + wind) / p.mass - np.array([0, 0, p.g])
    inertia = np.diag([p.ix, p.iy, p.iz])
    w_map = euler_rate_map(eta[0], eta[1])
    omega = w_map @ etad
    omega_dot = np.linalg.solve(inertia, moments - np.cross(omega, inertia @ omega))
    # W' by central differences along the motion (W is smooth; h small)
    h = 1e-6
    w_dot = (euler_rate_map(*(eta[:2] + h * etad[:2])) - euler_rate_map(*(eta[:2] - h * etad[:2]))) / (2 * h)
    eta_dd = np.linalg.solve(w_map, omega_dot - w_dot @ etad)
    return np.concatenate([vel, acc, etad, eta_dd])


def rk4_numpy(f, x, dt):
    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


# ----------------------------------------------------------------- dynamics
def test_hover_is_an_equilibrium(params, hover_u):
    for yaw in (0.0, 0.7, -2.0):
        x = np.zeros(12)
        x[0:3] = [3.0, -4.0, 12.0]
        x[8] = yaw
        dx = quadrs.dynamics(x, hover_u, params=params)
        assert np.max(np.abs(dx)) < 1e-12
        x1 = quadrs.rk4_step(x, hover_u, 0.001, params=params)
        np.testing.assert_allclose(x1, x, atol=1e-12)


def test_hover_with_other_params():
    p = quadrs.Params(mass=1.3, g=9.0)
    u = np.full(4, p.hover_thrust)
    assert np.max(np.abs(quadrs.dynamics(np.zeros(12), u, params=p))) < 1e-12
    # the default-parameter hover input is not hover for this vehicle
    u0 = np.full(4, quadrs.Params().hover_thrust)
    assert quadrs.dynamics(np.zeros(12), u0, params=p)[5] < -1.0


def test_matches_newton_euler(rng, params):
    for _ in range(200):
        x = random_state(rng)
        u = rng.uniform(0.2, 3.0, 4)
        wind = rng.normal(0, 2, 3)
        ours = quadrs.dynamics(x, u, wind=wind, params=params)
        ref = newton_euler(x, u, wind, params)
        np.testing.assert_allclose(ours, ref, rtol=1e-7, atol=1e-7)


def test_wind_acts_as_force_over_mass(params, hover_u):
    d0 = quadrs.dynamics(np.zeros(12), hover_u)
    d1 = quadrs.dynamics(np.zeros(12), hover_u, wind=[5.0, -1.0, 0.5])
    np.testing.assert_allclose(d1[3:6] - d0[3:6], np.array([5.0, -1.0, 0.5]) / params.mass, rtol=1e-14)


def test_rk4_step_matches_numpy_rk4(rng, params):
    for _ in range(50):
        x = random_state(rng)
        u = rng.uniform(0.2, 3.0, 4)
        wind = rng.normal(0, 2, 3)
        dt = rng.uniform(1e-4, 2e-2)
        f = lambda s: quadrs.dynamics(s, u, wind=wind, params=params)  # noqa: E731
        np.testing.assert_allclose(
            quadrs.rk4_step(x, u, dt, wind=wind, params=params), rk4_numpy(f, x, dt),
            rtol=1e-12, atol=1e-12,
        )


def test_rk4_converges_at_fourth_order(rng, hover_u):
    x0 = random_state(rng, 0.3)
    u = hover_u * np.array([1.05, 0.97, 1.02, 0.99])

    def run(n, t_end=0.5):
        x = x0.copy()
        for _ in range(n):
            x = quadrs.rk4_step(x, u, t_end / n)
        return x

    exact = run(800)
    e1 = np.linalg.norm(run(25) - exact)
    e2 = np.linalg.norm(run(50) - exact)
    assert 12 < e1 / e2 < 20  # 2^4 = 16


# ----------------------------------------------------------------- figure-8
def test_figure8_shape_and_start():
    pos, vel, acc = quadrs.figure8(0.0)
    for v in (pos, vel, acc):
        assert v.shape == (3,) and v.dtype == np.float64
    np.testing.assert_allclose(pos, 0.0, atol=1e-12)  # ramp as a factor: starts at the origin


def test_figure8_derivatives_match_finite_differences():
    h = 1e-5
    for t in np.linspace(0.05, 60.0, 37):
        for kw in ({}, dict(amplitude=7.0, omega=0.5, tau=3.0)):
            p, v, a = quadrs.figure8(t, **kw)
            pp, vp, _ = quadrs.figure8(t + h, **kw)
            pm, vm, _ = quadrs.figure8(t - h, **kw)
            np.testing.assert_allclose(v, (pp - pm) / (2 * h), rtol=1e-6, atol=1e-7)
            np.testing.assert_allclose(a, (vp - vm) / (2 * h), rtol=1e-6, atol=1e-7)


def test_figure8_is_the_lemniscate_after_the_ramp():
    t = 200.0  # ramp r(t) = 1 - e^-20 ~ 1
    pos, _, _ = quadrs.figure8(t)
    s = 2 * math.pi / 20 * t - math.pi / 2
    d = 1 + math.sin(s) ** 2
    np.testing.assert_allclose(
        pos, [20 * math.cos(s) / d, 20 * math.sin(s) * math.cos(s) / d, 20.0], rtol=1e-8, atol=1e-8
    )


# ------------------------------------------------------- linearization, ZOH
def test_linearize_hover_matches_finite_differences(params, hover_u):
    for yaw in (0.0, 0.9):
        a, b = quadrs.linearize_hover(params, yaw=yaw)
        assert a.shape == (12, 12) and b.shape == (12, 4)
        x0 = np.zeros(12)
        x0[8] = yaw
        h = 1e-6
        a_fd = np.column_stack([
            (quadrs.dynamics(x0 + h * e, hover_u) - quadrs.dynamics(x0 - h * e, hover_u)) / (2 * h)
            for e in np.eye(12)
        ])
        b_fd = np.column_stack([
            (quadrs.dynamics(x0, hover_u + h * e) - quadrs.dynamics(x0, hover_u - h * e)) / (2 * h)
            for e in np.eye(4)
        ])
        np.testing.assert_allclose(a, a_fd, atol=1e-6)
        np.testing.assert_allclose(b, b_fd, rtol=1e-6, atol=1e-6)


def expm_series(m, terms=60):
    """exp(m) by a plain Taylor series (fine for ||m|| of order 1)."""
    out = np.eye(m.shape[0])
    term = np.eye(m.shape[0])
    for k in range(1, terms):
        term = term @ m / k
        out = out + term
    return out


@pytest.mark.parametrize("dt", [0.001, 0.02, 0.1])
def test_discretize_matches_series(dt):
    a, b = quadrs.linearize_hover()
    ad, bd = quadrs.discretize(a, b, dt)
    big = np.zeros((16, 16))
    big[:12, :12] = a * dt
    big[:12, 12:] = b * dt
    e = expm_series(big)
    np.testing.assert_allclose(ad, e[:12, :12], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(bd, e[:12, 12:], rtol=1e-10, atol=1e-12)


def test_discretize_properties(rng):
    a, b = quadrs.linearize_hover()
    ad1, bd1 = quadrs.discretize(a, b, 0.01)
    ad2, bd2 = quadrs.discretize(a, b, 0.02)
    # semigroup: e^{2 A h} = (e^{A h})^2, and Bd(2h) = Ad(h) Bd(h) + Bd(h)
    np.testing.assert_allclose(ad2, ad1 @ ad1, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(bd2, ad1 @ bd1 + bd1, rtol=1e-11, atol=1e-13)
    # any 12x12 / 12x4 pair, not only the hover model
    m = rng.normal(size=(12, 12))
    n = rng.normal(size=(12, 4))
    ad, bd = quadrs.discretize(m, n, 0.05)
    big = np.zeros((16, 16))
    big[:12, :12] = m * 0.05
    big[:12, 12:] = n * 0.05
    e = expm_series(big)
    np.testing.assert_allclose(ad, e[:12, :12], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(bd, e[:12, 12:], rtol=1e-10, atol=1e-12)
