"""Exact vertical separation of two constant-acceleration aircraft, and the intersection of the
horizontal and vertical conflict intervals: the pieces of 3D detection (issue 33,
``formulations/detection-3d.md``).

Two protected cylinders (radius R_i, half-height h_i) conflict while the horizontal distance is
below ``R_1 + R_2`` **and** the vertical distance is below ``H = h_1 + h_2``. With relative
altitude ``dz(t) = z + w t + c t²/2`` (``z``: the own altitude minus the intruder's, ``w`` and
``c`` the same for vertical speed and acceleration), the vertical conflict set is

    { t : |dz(t)| < H } = { t : dz(t) < H } ∩ { t : dz(t) > -H },

bounded by the real roots of the two quadratics ``dz(t) - H`` and ``dz(t) + H``. Between two
consecutive roots ``|dz| - H`` keeps its sign, so the set is the union of the open pieces
between sorted roots whose midpoint is inside: at most two intervals (a climbing aircraft passes
through the layer once; an accelerating one may leave it and come back). A touch
(``|dz| = H`` exactly) is not a conflict, as in the horizontal test.

The roots use the cancellation-free quadratic formula (``q = -(b + sign(b) sqrt(b² - 4ac))/2``,
roots ``q/a`` and ``c/q``) and a linear or constant equation when the acceleration (or also the
speed) vanishes, so the intervals stay exact from centimetres to the 50 km scale.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

from .. import _validation as val
from ..exceptions import ScenarioError

__all__ = ["intersect_intervals", "quadratic_roots", "vertical_intervals"]

Interval = tuple[float, float]


def quadratic_roots(a: float, b: float, c: float) -> tuple[float, ...]:
    """The real roots of ``a t² + b t + c`` in increasing order (a double root once; none for
    a non-zero constant; an identically zero polynomial has no isolated roots: ``()``)."""
    if a == 0.0:
        if b == 0.0:
            return ()
        return (-c / b,)
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return ()
    if disc == 0.0:
        return (-b / (2.0 * a),)
    q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
    r1, r2 = q / a, c / q  # q != 0: b = 0 with disc > 0 gives |q| = sqrt(disc) / 2
    return (r1, r2) if r1 <= r2 else (r2, r1)


def vertical_intervals(
    z: float, w: float, c: float, h: float, t0: float, t1: float
) -> list[Interval]:
    """The open sub-intervals of ``[t0, t1]`` where ``|z + w t + c t²/2| < h`` (module doc), in
    increasing order; ``t`` is measured from the time of ``z``, ``w``, ``c``. ``h`` (m, > 0) is
    the pair's vertical separation ``h_1 + h_2``. A point where ``|dz|`` only touches ``h``
    from inside splits the set there (it is not a conflict); ``t0 == t1`` gives no interval."""
    z = val.finite_float(z, "z")
    w = val.finite_float(w, "w")
    c = val.finite_float(c, "c")
    h = val.positive_float(h, "h")
    t0 = val.finite_float(t0, "t0")
    t1 = val.finite_float(t1, "t1")
    if t1 < t0:
        raise ScenarioError(f"t1: must be >= t0 ({t0:g}), got {t1:g}")

    def inside(t: float) -> bool:
        return abs(z + t * (w + 0.5 * c * t)) < h

    cuts = {t0, t1}
    for rhs in (h, -h):
        for r in quadratic_roots(0.5 * c, w, z - rhs):
            if t0 < r < t1:
                cuts.add(r)
    pts = sorted(cuts)
    out: list[Interval] = []
    for a, b in itertools.pairwise(pts):
        if inside(0.5 * (a + b)):  # |dz| - h keeps its sign between consecutive roots
            out.append((a, b))
    return out


def intersect_intervals(a: Sequence[Interval], b: Sequence[Interval]) -> list[Interval]:
    """The intersection of two unions of intervals, each sorted and disjoint: the 3D conflict
    intervals from the horizontal ones and the vertical ones. Pieces that only touch (a
    single time) are left out, since a conflict is an open set."""
    out: list[Interval] = []
    i = j = 0
    while i < len(a) and j < len(b):
        lo = max(a[i][0], b[j][0])
        hi = min(a[i][1], b[j][1])
        if lo < hi:
            out.append((lo, hi))
        if a[i][1] < b[j][1]:
            i += 1
        else:
            j += 1
    return out
