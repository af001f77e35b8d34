"""The public surface: names, Params, and ValueError on bad input (with messages)."""

import math
import re

import numpy as np
import pytest

import quadrs

FIELDS = ["mass", "arm", "ix", "iy", "iz", "kf", "km", "drag", "g"]
TABLE_3_1 = dict(
    mass=0.468, arm=0.225, ix=4.856e-3, iy=4.865e-3, iz=8.801e-3,
    kf=2.980e-3, km=1.490e-3, drag=0.01, g=9.81,
)


def test_version():
    assert isinstance(quadrs.__version__, str)
    assert re.fullmatch(r"\d+\.\d+\.\d+.*", quadrs.__version__)


def test_all_names_exist():
    for name in quadrs.__all__:
        assert hasattr(quadrs, name), name
    for name in ["Params", "dynamics", "rk4_step", "figure8", "linearize_hover",
                 "discretize", "simulate", "simulate_many", "SimResult"]:
        assert name in quadrs.__all__


def test_every_public_function_has_a_docstring():
    for name in quadrs.__all__:
        obj = getattr(quadrs, name)
        if callable(obj):
            assert obj.__doc__ and obj.__doc__.strip(), name


def test_params_defaults_are_table_3_1(params):
    for k, v in TABLE_3_1.items():
        assert getattr(params, k) == v
    assert params.to_dict() == TABLE_3_1
    assert params.hover_thrust == pytest.approx(0.468 * 9.81 / 4, rel=1e-15)


def test_params_overrides_and_setters():
    p = quadrs.Params(mass=1.0, g=10.0)
    assert p.mass == 1.0 and p.g == 10.0 and p.arm == TABLE_3_1["arm"]
    assert p.hover_thrust == 2.5
    p.mass = 2.0
    assert p.hover_thrust == 5.0
    assert quadrs.Params(mass=2.0, g=10.0) == p
    assert quadrs.Params() != p
    assert "mass=2.0" in repr(p)
    p.km = 0.0  # allowed: no yaw moment
    p.drag = 0.0


@pytest.mark.parametrize("field", ["mass", "arm", "ix", "iy", "iz", "kf", "g"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_params_positive_fields(field, bad):
    with pytest.raises(ValueError, match=f"`{field}`"):
        quadrs.Params(**{field: bad})
    p = quadrs.Params()
    before = p.to_dict()
    with pytest.raises(ValueError, match=f"`{field}`"):
        setattr(p, field, bad)
    assert p.to_dict() == before  # unchanged on failure


@pytest.mark.parametrize("field", ["km", "drag"])
def test_params_nonnegative_fields(field):
    with pytest.raises(ValueError, match=f"`{field}`"):
        quadrs.Params(**{field: -1e-9})
    with pytest.raises(ValueError, match=f"`{field}`"):
        quadrs.Params(**{field: math.nan})


def test_params_unknown_keyword():
    with pytest.raises(TypeError):
        quadrs.Params(masss=1.0)
    with pytest.raises(TypeError):
        quadrs.Params(0.5)  # keyword-only


# ---------------------------------------------------------------- bad input
X0 = np.zeros(12)
U0 = np.full(4, quadrs.Params().hover_thrust)


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: quadrs.dynamics(np.zeros(11), U0), "x"),
        (lambda: quadrs.dynamics(np.zeros((12, 1)), U0), "x"),
        (lambda: quadrs.dynamics(X0, np.zeros(3)), "u"),
        (lambda: quadrs.dynamics(X0, U0, wind=np.zeros(2)), "wind"),
        (lambda: quadrs.dynamics([math.nan] + [0.0] * 11, U0), "x"),
        (lambda: quadrs.dynamics(X0, [0, 0, math.inf, 0]), "u"),
        (lambda: quadrs.dynamics(X0, U0, wind=[0, -math.inf, 0]), "wind"),
        (lambda: quadrs.dynamics("not an array", U0), "x"),
        (lambda: quadrs.rk4_step(X0, U0, -0.001), "dt"),
        (lambda: quadrs.rk4_step(X0, U0, 0.0), "dt"),
        (lambda: quadrs.rk4_step(X0, U0, math.nan), "dt"),
        (lambda: quadrs.rk4_step(np.zeros(13), U0, 0.001), "x"),
        (lambda: quadrs.figure8(math.nan), "t"),
        (lambda: quadrs.figure8(-1.0), "t"),
        (lambda: quadrs.figure8(1.0, amplitude=-2.0), "amplitude"),
        (lambda: quadrs.figure8(1.0, tau=0.0), "tau"),
        (lambda: quadrs.figure8(1.0, omega=math.inf), "omega"),
        (lambda: quadrs.linearize_hover(yaw=math.nan), "yaw"),
        (lambda: quadrs.discretize(np.zeros((12, 11)), np.zeros((12, 4)), 0.02), "A"),
        (lambda: quadrs.discretize(np.eye(12), np.zeros((4, 12)), 0.02), "B"),
        (lambda: quadrs.discretize(np.eye(12) * math.nan, np.zeros((12, 4)), 0.02), "A"),
        (lambda: quadrs.discretize(np.eye(12), np.zeros((12, 4)), -0.02), "dt"),
    ],
)
def test_value_errors_name_the_argument(call, name):
    with pytest.raises(ValueError, match=f"`{name}`"):
        call()


def test_near_gimbal_lock_never_returns_nan():
    """The Euler-angle model is singular at pitch = +-pi/2: the bindings return finite
    numbers or raise ValueError naming `x`, never NaN/inf."""
    for theta in (math.pi / 2, -math.pi / 2, math.pi / 2 - 1e-12, math.nextafter(math.pi / 2, 0)):
        for rates in ((0, 0, 0), (0.3, -0.2, 0.5), (1e3, 1e3, 1e3)):
            x = np.zeros(12)
            x[7] = theta
            x[9:12] = rates
            for f in (lambda: quadrs.dynamics(x, U0), lambda: quadrs.rk4_step(x, U0, 0.01)):
                try:
                    out = f()
                except ValueError as e:
                    assert "`x`" in str(e)
                else:
                    assert np.all(np.isfinite(out))


def test_array_likes_are_accepted(hover_u):
    a = quadrs.dynamics([0] * 12, list(hover_u))
    b = quadrs.dynamics(np.zeros(12, dtype=np.float32), tuple(hover_u))
    c = quadrs.dynamics(np.zeros(12, dtype=np.int64), hover_u, wind=(0, 0, 0))
    for r in (a, b, c):
        assert r.dtype == np.float64 and r.shape == (12,)
    # non-contiguous input
    x = np.zeros(24)[::2]
    assert quadrs.dynamics(x, hover_u).shape == (12,)


def test_params_argument_type():
    with pytest.raises(TypeError):
        quadrs.dynamics(X0, U0, params={"mass": 1.0})
