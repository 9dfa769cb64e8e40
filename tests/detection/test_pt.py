"""``detection.pt``: the PT (line intersection) baseline of eq. 3.8-3.10."""

from __future__ import annotations

import math

import pytest

from ptcot_opt import ScenarioError, pt_intercept


def test_pt_crossing_and_segments() -> None:
    r = pt_intercept((-10, 10), (10, 10), (0, 20), (0, 0))
    assert r.kind == "crossing" and r.intersects and r.point == (0.0, 10.0)
    miss = pt_intercept((-10, 10), (-5, 10), (0, 20), (0, 0))  # lines cross beyond U2
    assert miss.kind == "crossing" and not miss.intersects and miss.u_a == pytest.approx(2.0)


def test_pt_collinear() -> None:
    over = pt_intercept((0, 0), (10, 0), (5, 0), (20, 0))
    assert over.kind == "collinear" and over.intersects and over.point == (5.0, 0.0)
    assert over.u_a == pytest.approx(0.5) and over.u_b == pytest.approx(0.0)
    apart = pt_intercept((0, 0), (10, 0), (15, 0), (20, 0))
    assert apart.kind == "collinear" and not apart.intersects and math.isnan(apart.u_a)


def test_pt_bad_input() -> None:
    with pytest.raises(ScenarioError, match="T2"):
        pt_intercept((0, 0), (1, 0), (0, 1), (math.nan, 0))
