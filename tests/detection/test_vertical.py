"""``ptcot_opt.detection.vertical``: the vertical conflict intervals of two constant-acceleration
aircraft and their intersection with the horizontal ones (issue 33), against known answers and
dense sampling from 1 cm to 50 km."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ptcot_opt.detection.vertical import (
    intersect_intervals,
    quadratic_roots,
    vertical_intervals,
)
from ptcot_opt.exceptions import ScenarioError


def test_known_answers() -> None:
    # level, 1000 ft apart, 500 ft each: never (the touch at |dz| = h is no conflict)
    assert vertical_intervals(304.8, 0.0, 0.0, 304.8, 0.0, 600.0) == []
    # co-altitude, level: the whole horizon
    assert vertical_intervals(0.0, 0.0, 0.0, 100.0, 0.0, 300.0) == [(0.0, 300.0)]
    # climbing through the other's layer: 1000 m below at 10 m/s, h = 300 m: t in (70, 130)
    (iv,) = vertical_intervals(-1000.0, 10.0, 0.0, 300.0, 0.0, 600.0)
    assert iv == pytest.approx((70.0, 130.0))
    # an accelerating climb that stops short and falls back: dz = -1000 + 20 t - 0.1 t^2 peaks
    # at t = 100 (dz = 0), inside from 70.7 to 129.3
    (iv,) = vertical_intervals(-1000.0, 20.0, -0.2, 300.0, 0.0, 600.0)
    assert iv == pytest.approx((100 - math.sqrt(3000), 100 + math.sqrt(3000)))
    # through the layer, out the other side, and back: two intervals
    out = vertical_intervals(-400.0, 10.0, -0.04, 100.0, 0.0, 1000.0)
    assert len(out) == 2 and out[0][1] < out[1][0]
    # the window clips
    assert vertical_intervals(-1000.0, 10.0, 0.0, 300.0, 80.0, 100.0) == [(80.0, 100.0)]


def test_quadratic_roots_are_stable() -> None:
    assert quadratic_roots(0.0, 0.0, 1.0) == ()
    assert quadratic_roots(0.0, 2.0, -4.0) == (2.0,)
    assert quadratic_roots(1.0, 0.0, 1.0) == ()
    assert quadratic_roots(1.0, -2.0, 1.0) == (1.0,)
    # cancellation: the small root of t^2 - 1e8 t + 1 is 1e-8, which the textbook formula loses
    small, big = quadratic_roots(1.0, -1e8, 1.0)
    assert small == pytest.approx(1e-8, rel=1e-12) and big == pytest.approx(1e8, rel=1e-12)


def test_bad_input_names_the_field() -> None:
    for kw, word in (
        ({"h": 0.0}, "h"),
        ({"h": -1.0}, "h"),
        ({"z": math.nan}, "z"),
        ({"w": math.inf}, "w"),
        ({"t1": -1.0}, "t1"),
    ):
        args = {"z": 0.0, "w": 0.0, "c": 0.0, "h": 1.0, "t0": 0.0, "t1": 10.0, **kw}
        with pytest.raises(ScenarioError, match=word):
            vertical_intervals(**args)


def test_intersect_intervals() -> None:
    a = [(0.0, 10.0), (20.0, 30.0)]
    b = [(5.0, 25.0), (29.0, 40.0)]
    assert intersect_intervals(a, b) == [(5.0, 10.0), (20.0, 25.0), (29.0, 30.0)]
    assert intersect_intervals(a, []) == []
    assert intersect_intervals([(0.0, 1.0)], [(1.0, 2.0)]) == []  # a touch is no conflict


@st.composite
def vertical_case(draw):
    """A relative vertical motion and layer at a scale from 1 cm to 50 km: the layer h, the
    offset within a few layers, speeds crossing it within the horizon, accelerations that may
    turn the motion around."""
    h = 10.0 ** draw(st.floats(-2.0, math.log10(50_000.0)))
    horizon = draw(st.floats(10.0, 1000.0))
    z = h * draw(st.floats(-5.0, 5.0))
    w = h / horizon * draw(st.floats(-10.0, 10.0))
    c = h / horizon**2 * draw(st.floats(-40.0, 40.0))
    if draw(st.booleans()):
        c = 0.0
    return z, w, c, h, horizon


@given(vertical_case())
def test_intervals_match_dense_sampling(case) -> None:
    """Every sampled time is inside an interval exactly when |dz| < h, except within 0.02 s of
    an interval's end (issue 33's goal), and every interval end is a root or a window end."""
    z, w, c, h, horizon = case
    out = vertical_intervals(z, w, c, h, 0.0, horizon)
    t = np.linspace(0.0, horizon, 20_001)
    dz = z + t * (w + 0.5 * c * t)
    truth = np.abs(dz) < h
    got = np.zeros_like(truth)
    for a, b in out:
        assert 0.0 <= a < b <= horizon
        got |= (t > a) & (t < b)
    ends = np.array([x for iv in out for x in iv])
    near = (
        np.min(np.abs(t[:, None] - ends[None, :]), axis=1) < 0.02
        if ends.size
        else np.zeros_like(truth)
    )
    bad = (truth != got) & ~near
    assert not bad.any(), (case, out, t[bad][:5])
    for a, b in out:  # sorted and disjoint
        for x in (a, b):
            if 0.0 < x < horizon:
                gap = abs(abs(z + x * (w + 0.5 * c * x)) - h)
                assert gap <= 1e-9 * max(h, abs(z), abs(w) * horizon, abs(c) * horizon**2)
    assert all(out[k][1] <= out[k + 1][0] for k in range(len(out) - 1))
