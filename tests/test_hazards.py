"""Zones and Traffic: validation, signed distance, the smallest enclosing circle, and the exact
per-window clearance against dense sampling."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptcot_opt import Aircraft, ScenarioError, Trajectory
from ptcot_opt.hazards import Traffic, Zone, smallest_enclosing_circle

PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "ci")

SQUARE = [(0.0, 0.0), (1000.0, 0.0), (1000.0, 1000.0), (0.0, 1000.0)]
# a "U": non-convex, the notch open to the north
U_SHAPE = [(0, 0), (3000, 0), (3000, 3000), (2000, 3000), (2000, 1000), (1000, 1000),
           (1000, 3000), (0, 3000)]  # fmt: skip


# ----------------------------------------------------------------- validation
def test_polygon_needs_three_vertices() -> None:
    with pytest.raises(ScenarioError, match="vertices: a polygon needs at least 3"):
        Zone.polygon([(0, 0), (1, 0)])


def test_polygon_rejects_self_intersection() -> None:
    with pytest.raises(ScenarioError, match="intersects itself"):
        Zone.polygon([(0, 0), (1000, 1000), (1000, 0), (0, 1000)])  # a bow tie


def test_polygon_rejects_nan_and_repeats_and_no_area() -> None:
    with pytest.raises(ScenarioError, match="vertices: must be finite"):
        Zone.polygon([(0, 0), (1, math.nan), (1, 1)])
    with pytest.raises(ScenarioError, match="repeats the next"):
        Zone.polygon([(0, 0), (1, 0), (1, 0), (1, 1)])
    with pytest.raises(ScenarioError, match="no area"):
        Zone.polygon([(0, 0), (1, 1), (2, 2)])
    with pytest.raises(ScenarioError, match="intersects itself"):  # a spike folding back
        Zone.polygon([(0, 0), (2, 0), (1, 0), (1, 1)])


def test_zone_fields_are_validated_by_name() -> None:
    with pytest.raises(ScenarioError, match="radius: must be > 0"):
        Zone.circle((0, 0), -5)
    with pytest.raises(ScenarioError, match="margin: must be >= 0"):
        Zone.circle((0, 0), 5, margin=-1)
    with pytest.raises(ScenarioError, match="centre: expected a 2-vector"):
        Zone.circle((0, 0, 0), 5)
    with pytest.raises(ScenarioError, match="kind: expected 'circle' or 'polygon'"):
        Zone("square")
    with pytest.raises(ScenarioError, match="radius: must be > 0"):
        Traffic(Trajectory.from_aircraft(Aircraft((0, 0), (1, 0), 1)), 0.0)


def test_polygon_is_stored_counter_clockwise_and_a_closed_ring_is_accepted() -> None:
    cw = Zone.polygon(SQUARE[::-1])
    ring = Zone.polygon([*SQUARE, SQUARE[0]])
    assert ring.vertices == Zone.polygon(SQUARE).vertices
    v = np.array(cw.vertices)
    area2 = np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
    assert area2 > 0


# ----------------------------------------------------------------- geometry
def test_signed_distance_of_a_square_and_a_notch() -> None:
    sq = Zone.polygon(SQUARE)
    pts = [(500, 500), (500, -300), (1300, 1400), (1000, 500), (-100, 500)]
    np.testing.assert_allclose(sq.signed_distance(pts), [-500, 300, 500, 0, 100])
    u = Zone.polygon(U_SHAPE)
    # the notch (1000..2000 x 1000..3000) is outside; its centre is 500 m from both arms
    np.testing.assert_allclose(u.signed_distance([(1500, 2000), (500, 2000), (1500, 500)]),
                               [500, -500, -500])  # fmt: skip
    c = Zone.circle((10, 0), 5, margin=2)
    np.testing.assert_allclose(c.clearance([(30, 0)], own_radius=3), [30 - 10 - 5 - 3 - 2])


def test_smallest_enclosing_circle() -> None:
    c, r = smallest_enclosing_circle(SQUARE)
    assert c == pytest.approx((500, 500)) and r == pytest.approx(500 * math.sqrt(2))
    # an obtuse triangle: the circle on its longest side
    c, r = smallest_enclosing_circle([(0, 0), (10, 0), (5, 1)])
    assert c == pytest.approx((5, 0)) and r == pytest.approx(5)
    rng = np.random.default_rng(0)
    for _ in range(50):
        pts = rng.normal(size=(int(rng.integers(3, 12)), 2)) * 1000
        c, r = smallest_enclosing_circle(pts)
        d = np.hypot(*(pts - c).T)
        assert d.max() <= r * (1 + 1e-9)
        assert np.sum(d >= r * (1 - 1e-9)) >= 2  # touched by at least two points


# ----------------------------------------------------------------- exact window clearance
@st.composite
def polygon(draw: st.DrawFn) -> Zone:
    """A random star-shaped (often non-convex) simple polygon around a random centre."""
    n = draw(st.integers(3, 9))
    # evenly spread angles, each jittered by under half a step: every edge subtends less than
    # pi around the centre, so the polygon is simple (star-shaped), and often not convex
    step = 2 * math.pi / n
    angles = [k * step + draw(st.floats(-0.4, 0.4)) * step for k in range(n)]
    radii = [draw(st.floats(1000, 5000)) for _ in range(n)]
    cx, cy = draw(st.floats(-3000, 3000)), draw(st.floats(-3000, 3000))
    pts = [(cx + r * math.cos(a), cy + r * math.sin(a)) for r, a in zip(radii, angles, strict=True)]
    return Zone.polygon(pts, margin=draw(st.floats(0, 300)))


@settings(max_examples=80 if PROFILE == "ci" else 2000)
@given(
    polygon(),
    st.lists(st.floats(-9000, 9000), min_size=2, max_size=2),
    st.lists(st.floats(-150, 150), min_size=2, max_size=2),
    st.lists(st.floats(-3, 3), min_size=2, max_size=2),
    st.floats(5, 150),
    st.floats(10, 1000),
)
def test_polygon_window_clearance_agrees_with_sampling(
    zone: Zone, p: list[float], v: list[float], a: list[float], T: float, r: float
) -> None:
    P, V, A = np.array([p]), np.array([v]), np.array([a])
    wc = zone.window_clearance(P, V, A, np.array([T]), r)
    ts = np.linspace(0.0, T, 20_001)
    x = P[0] + ts[:, None] * (V[0] + 0.5 * ts[:, None] * A[0])
    cl = zone.clearance(x, r)
    speed = float(np.hypot(*V[0])) + float(np.hypot(*A[0])) * T
    # the exact minimum is below every sample, and within one sampling step of the best
    assert wc.min_clearance <= cl.min() + 1e-7
    assert cl.min() - wc.min_clearance <= speed * T / 20_000 + 1e-6
    xm = P[0] + wc.t_min * (V[0] + 0.5 * wc.t_min * A[0])
    assert float(zone.clearance(xm, r)) == pytest.approx(wc.min_clearance, abs=1e-6)
    covered = np.zeros(ts.size, dtype=bool)
    for w, lo, hi in wc.violations:
        assert w == 0 and 0.0 <= lo <= hi <= T
        covered |= (ts >= lo) & (ts <= hi)
    assert np.all(cl[~covered] >= -1e-6)  # no loss outside the intervals
    assert np.all(cl[covered] <= 1e-6)  # and no clear instant inside one
    assert (wc.min_clearance < 0) == bool(wc.violations)
