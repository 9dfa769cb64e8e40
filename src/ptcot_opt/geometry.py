"""Small geometric facts shared by every module: angle wrapping, rotations, the nominal
frame (along and across the own aircraft's nominal track) and the turn side.

>>> wrap_deg(190.0), wrap_deg(-180.0), wrap_pi(3 * math.pi / 2) == -math.pi / 2
(-170.0, 180.0, True)
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from ._types import FloatArray

__all__ = ["Side", "nominal_frame", "rotation", "side_name", "wrap_deg", "wrap_pi"]

Side = Literal[-1, 1]
"""A turn side: +1 is left (counter-clockwise), -1 is right."""


def wrap_pi(angle: ArrayLike) -> FloatArray | float:
    """Angles (rad) wrapped to [-π, π)."""
    out = (np.asarray(angle, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi
    return float(out) if out.ndim == 0 else out


def wrap_deg(angle: float) -> float:
    """An angle (degrees) wrapped to (-180, 180], the range of thesis headings."""
    out = math.fmod(float(angle), 360.0)
    if out <= -180.0:
        out += 360.0
    elif out > 180.0:
        out -= 360.0
    return out + 0.0  # normalise -0.0


def rotation(theta: float) -> FloatArray:
    """The 2x2 matrix of a counter-clockwise rotation by ``theta`` (rad)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def nominal_frame(
    origin: ArrayLike, velocity: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(origin, e1, e2)``: the start point, the unit vector along the nominal track and the
    unit normal to its left. Along-track is ``(x - origin)·e1``, cross-track
    ``(x - origin)·e2``."""
    o = np.asarray(origin, dtype=float)
    v = np.asarray(velocity, dtype=float)
    e1 = v / math.hypot(*v)
    return o, e1, np.array([-e1[1], e1[0]])


def side_name(side: int) -> str:
    """``"left"`` for +1, ``"right"`` for -1 (``"none"`` for 0)."""
    return "left" if side > 0 else "right" if side < 0 else "none"
