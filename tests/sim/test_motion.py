"""sim.motion: cutting and re-basing plans exactly, the resume trajectory, the arrival time."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptcot_opt import Aircraft, Trajectory
from ptcot_opt.sim.motion import (
    direct_to,
    first_within,
    is_straight,
    pieces,
    states,
    trajectory_from_pieces,
)
from trajectory_strategies import trajectories


@settings(max_examples=60, derandomize=True, deadline=None)
@given(trajectories(), st.lists(st.floats(0.0, 800.0), min_size=1, max_size=8))
def test_states_match_the_trajectory(tr, ts):
    s = np.array(ts)
    p, v, a = states(tr, s)
    np.testing.assert_allclose(p, tr.position(s), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(v, tr.velocity(s), rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(a, tr.acceleration(s))


@settings(max_examples=60, derandomize=True, deadline=None)
@given(trajectories(), st.floats(0.0, 600.0), st.lists(st.floats(0.0, 500.0), min_size=1))
def test_after_is_the_same_motion(tr, t0, ts):
    """Trajectory.after (the loop's intents, the plugin's replans: one implementation)."""
    rb = tr.after(t0)
    s = np.array(ts)
    np.testing.assert_allclose(rb.position(s), tr.position(t0 + s), rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(rb.velocity(s), tr.velocity(t0 + s), rtol=1e-9, atol=1e-9)


@settings(max_examples=60, derandomize=True, deadline=None)
@given(trajectories(), st.floats(0.0, 300.0), st.floats(1.0, 300.0))
def test_pieces_cover_the_window_and_rebuild_the_motion(tr, a, span):
    b = a + span
    rows = pieces(tr, a, b)
    assert rows[0, 0] == a and rows[-1, 1] == b
    np.testing.assert_array_equal(rows[1:, 0], rows[:-1, 1])
    shifted = rows.copy()
    shifted[:, :2] -= a
    rebuilt = trajectory_from_pieces(shifted)
    s = np.linspace(0.0, span, 17)
    np.testing.assert_allclose(rebuilt.position(s), tr.position(a + s), rtol=1e-9, atol=1e-6)


def test_is_straight():
    assert is_straight(Trajectory.from_aircraft(Aircraft((0, 0), (100, 0), 1)))
    assert not is_straight(Trajectory.from_aircraft(Aircraft((0, 0), (100, 0), 1, (1, 0))))
    assert not is_straight(Trajectory.from_waypoints([(0, 0), (1000, 0), (1000, 1000)], 100))


def test_direct_to_turns_to_the_goal_and_recovers_cruise_speed():
    tr = direct_to(np.array([0.0, 0.0]), np.array([0.0, 80.0]), np.array([10_000.0, 0.0]), 100.0,
                   2.0)  # fmt: skip
    assert tr.n_segments == 2 and tr.t[1] == pytest.approx(10.0)
    np.testing.assert_allclose(tr.velocity(0.0), [80.0, 0.0])
    np.testing.assert_allclose(tr.velocity(10.0), [100.0, 0.0])
    np.testing.assert_allclose(tr.acceleration(0.0), [2.0, 0.0])
    same = direct_to(np.zeros(2), np.array([100.0, 0.0]), np.array([0.0, 5000.0]), 100.0, 2.0)
    assert is_straight(same)
    np.testing.assert_allclose(same.velocity(0.0), [0.0, 100.0], atol=1e-12)


def test_first_within_is_exact():
    tr = Trajectory.from_aircraft(Aircraft((0.0, 0.0), (100.0, 0.0), 1.0))
    assert first_within(tr, np.array([10_000.0, 0.0]), 1000.0, 200.0) == pytest.approx(90.0)
    assert first_within(tr, np.array([10_000.0, 0.0]), 1000.0, 80.0) == math.inf
    miss = first_within(tr, np.array([10_000.0, 600.0]), 1000.0, 200.0)
    assert miss == pytest.approx((10_000.0 - 800.0) / 100.0)  # chord half-length 800 m
