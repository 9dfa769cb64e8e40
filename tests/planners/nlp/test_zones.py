"""``planners.nlp.zones``: the convex pieces of a polygon and the separating direction that
the NLP's zone constraint uses."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptcot_opt import Zone
from ptcot_opt.planners.nlp.zones import convex_pieces, separation

U_SHAPE = [(0, 0), (3, 0), (3, 3), (2, 3), (2, 1), (1, 1), (1, 3), (0, 3)]
L_SHAPE = [(0, 0), (4, 0), (4, 1), (1, 1), (1, 4), (0, 4)]
STAR = [
    (math.cos(k * math.pi / 5) * (1.0 if k % 2 == 0 else 0.4),
     math.sin(k * math.pi / 5) * (1.0 if k % 2 == 0 else 0.4))
    for k in range(10)
]  # fmt: skip


def _area(P: np.ndarray) -> float:
    x, y = P[:, 0], P[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


@pytest.mark.parametrize("poly", [U_SHAPE, L_SHAPE, STAR, [(0, 0), (2, 0), (1, 1)]])
def test_convex_pieces_cover_the_polygon(poly: list) -> None:
    zone = Zone.polygon(poly)
    pieces = convex_pieces(zone.vertex_array)
    for P in pieces:  # each piece is convex and counter-clockwise
        d1 = np.roll(P, -1, axis=0) - P
        d2 = np.roll(d1, -1, axis=0)
        assert np.all(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0] >= -1e-12)
    # their areas add up to the polygon's (a partition)
    assert sum(_area(P) for P in pieces) == pytest.approx(_area(zone.vertex_array), rel=1e-12)
    # outside, the distance to the polygon is the smallest distance to a piece
    rng = np.random.default_rng(1)
    pts = rng.uniform(-2, 6, (4000, 2))
    ref = zone.signed_distance(pts)
    got = np.min([separation(P, pts)[0] for P in pieces], axis=0)
    out = ref > 0
    assert np.allclose(got[out], ref[out], atol=1e-12)
    assert np.all(got[~out] <= 1e-12)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(x=st.floats(-5, 5), y=st.floats(-5, 5), poly=st.sampled_from([U_SHAPE, L_SHAPE, STAR]))
def test_separating_direction_certifies_the_distance(x: float, y: float, poly: list) -> None:
    """The direction returned separates: n·(p - v_j) >= signed distance for every vertex,
    with equality at the nearest vertex or edge (the constraint the NLP imposes is exact)."""
    for P in convex_pieces(Zone.polygon(poly).vertex_array):
        d, n = separation(P, np.array([[x, y]]))
        proj = (np.array([x, y]) - P) @ n[0]
        assert proj.min() == pytest.approx(d[0], abs=1e-9) or d[0] < 0.0
        if d[0] > 0.0:
            assert proj.min() >= d[0] - 1e-9
