"""sim.motion and sim.screen: cutting and re-basing plans exactly, the resume trajectory, the
arrival time, the box screens (never drop a pair) and the batched exact pair test."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptcot_opt import Aircraft, Trajectory, detect
from ptcot_opt.sim.motion import (
    direct_to,
    first_within,
    is_straight,
    pieces,
    states,
    trajectory_from_pieces,
)
from ptcot_opt.sim.screen import box_pairs, exact_pairs, line_boxes, swept_boxes

coord = st.floats(-5e4, 5e4, allow_nan=False)
speed = st.floats(-200.0, 200.0, allow_nan=False)
acc = st.floats(-2.0, 2.0, allow_nan=False)


@st.composite
def trajectories(draw, finite=None):
    k = draw(st.integers(1, 5))
    dts = draw(st.lists(st.floats(1.0, 120.0), min_size=k, max_size=k))
    t = np.concatenate([[0.0], np.cumsum(dts)])
    if finite is False or (finite is None and draw(st.booleans())):
        t[-1] = math.inf
    a = np.array([[draw(acc), draw(acc)] for _ in range(k)])
    p0 = (draw(coord), draw(coord))
    v0 = (draw(speed), draw(speed))
    if math.isinf(t[-1]):
        tt = np.concatenate([t[:-1], [t[-2] + 1.0]])
        tr = Trajectory.from_controls(p0, v0, tt, a)
        return Trajectory(t, tr.p, tr.v, tr.a)
    return Trajectory.from_controls(p0, v0, t, a)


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


# --------------------------------------------------------------------------- screens
@settings(max_examples=40, derandomize=True, deadline=None)
@given(trajectories(), st.integers(1, 6))
def test_swept_boxes_contain_the_motion(tr, k):
    edges = np.linspace(0.0, 300.0, k + 1)
    bx = swept_boxes(tr, edges)
    for c in range(k):
        ts = np.linspace(edges[c], edges[c + 1], 101)
        p = tr.position(ts)
        tol = 1e-9 * (1.0 + np.abs(p).max())
        assert np.all(p[:, 0] >= bx[c, 0] - tol) and np.all(p[:, 0] <= bx[c, 2] + tol)
        assert np.all(p[:, 1] >= bx[c, 1] - tol) and np.all(p[:, 1] <= bx[c, 3] + tol)


def test_line_boxes_equal_swept_boxes_of_lines():
    rng = np.random.default_rng(3)
    P = rng.uniform(-1e4, 1e4, (5, 2))
    V = rng.uniform(-100, 100, (5, 2))
    edges = np.linspace(0.0, 300.0, 7)
    lb = line_boxes(P, V, edges)
    for k in range(5):
        tr = Trajectory.from_aircraft(Aircraft(tuple(P[k]), tuple(V[k]), 1.0))
        np.testing.assert_allclose(lb[k], swept_boxes(tr, edges), rtol=1e-12, atol=1e-9)


@settings(max_examples=60, derandomize=True, deadline=None)
@given(st.integers(0, 40), st.integers(0, 10_000), st.integers(1, 50))
def test_box_pairs_match_brute_force(n, seed, chunk):
    rng = np.random.default_rng(seed)
    lo = rng.uniform(0, 100, (n, 2))
    boxes = np.hstack([lo, lo + rng.uniform(0, 20, (n, 2))])
    I, J = box_pairs(boxes, chunk=chunk)
    want = [
        (i, j)
        for i in range(n)
        for j in range(i + 1, n)
        if boxes[i, 0] <= boxes[j, 2] and boxes[j, 0] <= boxes[i, 2]
        and boxes[i, 1] <= boxes[j, 3] and boxes[j, 1] <= boxes[i, 3]
    ]  # fmt: skip
    assert list(zip(I.tolist(), J.tolist(), strict=True)) == want


@settings(max_examples=30, derandomize=True, deadline=None)
@given(st.lists(st.tuples(trajectories(), trajectories()), min_size=1, max_size=4))
def test_exact_pairs_agree_with_detect(pairs):
    R = np.full(len(pairs), 3000.0)
    hit, t_in, dmin = exact_pairs([a for a, _ in pairs], [b for _, b in pairs], R, 400.0)
    for k, (a, b) in enumerate(pairs):
        c = detect(a, b, 400.0, separation=3000.0)
        assert hit[k] == c.conflict
        assert dmin[k] == pytest.approx(c.min_separation, rel=1e-9, abs=1e-6)
        if c.conflict:
            assert t_in[k] == pytest.approx(c.intervals[0][0], rel=1e-9, abs=1e-6)
