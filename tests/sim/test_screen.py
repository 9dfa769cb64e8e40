"""``sim.screen``: the box screens (they never drop a pair) and the batched exact pair test."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptcot_opt import Aircraft, Trajectory, detect
from ptcot_opt.sim.screen import box_pairs, exact_pairs, line_boxes, swept_boxes
from trajectory_strategies import trajectories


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
