"""Shared fixtures for the quadrs Python tests."""

import numpy as np
import pytest

import quadrs


@pytest.fixture
def params():
    return quadrs.Params()


@pytest.fixture
def hover_u(params):
    return np.full(4, params.hover_thrust)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def random_state(rng, scale=1.0):
    """A random but well-conditioned state (|pitch| < 1 rad, far from gimbal lock)."""
    x = np.empty(12)
    x[0:3] = rng.uniform(-10, 10, 3) * scale
    x[3:6] = rng.uniform(-3, 3, 3) * scale
    x[6:9] = rng.uniform(-0.8, 0.8, 3) * scale
    x[9:12] = rng.uniform(-2, 2, 3) * scale
    return x

