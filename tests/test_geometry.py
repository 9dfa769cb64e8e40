"""``geometry``: angle wrapping to the thesis's ranges, rotations, the nominal frame and the turn
side's name."""

from __future__ import annotations

import doctest
import math

import numpy as np
import pytest

from ptcot_opt import geometry
from ptcot_opt.geometry import nominal_frame, rotation, side_name, wrap_deg, wrap_pi


def test_wrap_pi_is_half_open_and_keeps_the_shape() -> None:
    assert wrap_pi(math.pi) == -math.pi  # [-π, π): π itself wraps to -π
    assert wrap_pi(-math.pi) == -math.pi
    assert wrap_pi(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert isinstance(wrap_pi(0.5), float)
    got = wrap_pi([0.0, 2 * math.pi + 0.25, -7.0])
    assert isinstance(got, np.ndarray) and got.shape == (3,)
    np.testing.assert_allclose(got, [0.0, 0.25, -7.0 + 2 * math.pi], atol=1e-12)


def test_wrap_deg_is_the_range_of_thesis_headings() -> None:
    assert (wrap_deg(190.0), wrap_deg(-190.0)) == (-170.0, 170.0)
    assert wrap_deg(180.0) == wrap_deg(-180.0) == wrap_deg(540.0) == 180.0  # (-180, 180]
    assert wrap_deg(-170.0) == -170.0 and wrap_deg(725.0) == 5.0
    assert math.copysign(1.0, wrap_deg(-0.0)) == 1.0  # no negative zero
    assert math.copysign(1.0, wrap_deg(-360.0)) == 1.0


def test_rotation_is_counter_clockwise() -> None:
    np.testing.assert_allclose(rotation(math.pi / 2) @ [1.0, 0.0], [0.0, 1.0], atol=1e-15)
    r = rotation(0.3)
    np.testing.assert_allclose(r @ r.T, np.eye(2), atol=1e-15)
    assert np.linalg.det(r) == pytest.approx(1.0)


def test_nominal_frame_is_along_and_left_of_the_track() -> None:
    o, e1, e2 = nominal_frame((1.0, 2.0), (3.0, 4.0))
    np.testing.assert_array_equal(o, [1.0, 2.0])
    np.testing.assert_allclose(e1, [0.6, 0.8])
    np.testing.assert_allclose(e2, [-0.8, 0.6])  # the left normal
    x = np.array([1.0, 2.0]) + 10.0 * e1 - 2.0 * e2  # 10 m along, 2 m to the right
    assert (x - o) @ e1 == pytest.approx(10.0) and (x - o) @ e2 == pytest.approx(-2.0)


def test_side_names() -> None:
    assert [side_name(s) for s in (1, -1, 0, 2)] == ["left", "right", "none", "left"]


def test_doctest() -> None:
    assert doctest.testmod(geometry, raise_on_error=True).failed == 0
