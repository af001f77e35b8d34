"""The MPC's deadline and work budget from Python (issue 12): options, statuses, counts."""

import math

import numpy as np
import pytest

import quadrs


def hard_state():
    """6 m aside, 10 m below the hover point, climbing, tilted and tumbling."""
    x = np.zeros(12)
    x[0], x[2], x[3], x[5] = 6.0, 0.0, -4.0, 3.0
    x[6], x[7], x[9], x[10], x[11] = 0.6, -0.6, 3.0, -3.0, 3.0
    return x


def test_a_tiny_deadline_answers_inside_the_rotor_box_with_status_deadline():
    m = quadrs.Mpc(horizon=50, reference=(0.0, 0.0, 10.0), deadline=1e-9)
    u = m.control(hard_state(), 0.0)
    assert np.all(np.isfinite(u))
    h = quadrs.Params().hover_thrust  # default rotor box: speed ratios 0.25 .. 1.75
    assert np.all(u >= 0.25**2 * h - 1e-9) and np.all(u <= 1.75**2 * h + 1e-9)
    assert m.last_status == "deadline"
    counts = m.status_counts
    assert counts["deadline"] == 1 and counts["solved"] == 0 and counts["work_budget"] == 0


def test_work_budget_is_deterministic_and_counted():
    runs = []
    for _ in range(2):
        m = quadrs.Mpc(horizon=50, reference=(0.0, 0.0, 10.0), max_work=1)
        runs.append(m.control(hard_state(), 0.0))
        assert m.last_status == "work_budget"
        assert m.status_counts["work_budget"] == 1
    assert np.array_equal(runs[0], runs[1])


def test_time_limit_is_an_alias_and_not_both():
    quadrs.Mpc(horizon=10, time_limit=0.01)
    with pytest.raises(ValueError, match="deadline"):
        quadrs.Mpc(horizon=10, deadline=0.01, time_limit=0.01)
    for bad in (math.nan, -1.0, 0.0):
        with pytest.raises(ValueError, match="deadline"):
            quadrs.Mpc(horizon=10, deadline=bad)
    with pytest.raises(ValueError, match="max_work"):
        quadrs.Mpc(horizon=10, max_work=-1)
