"""The PT method (thesis §3.1, eq. 3.8-3.10): intersection of the two flight-path segments.

It is the weaker baseline: it says whether the paths cross, not whether the aircraft are there
at the same time, and it misses a conflict between parallel paths that pass within ``rU + rT``
(Table 3.4).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from .. import _validation as val

__all__ = ["PTResult", "pt_intercept"]


@dataclass(frozen=True, slots=True)
class PTResult:
    """Result of eq. 3.8-3.10.

    ``u_a`` and ``u_b`` locate the intercept on U1→U2 and T1→T2 (eq. 3.4-3.5). ``kind`` is
    ``"crossing"`` (lines meet at one point), ``"parallel"`` (no common point: ``u_a = u_b =
    inf`` as the thesis reports for Table 3.4) or ``"collinear"`` (same line: ``u_a``/``u_b``
    locate the first common point of the two segments if they overlap, else NaN).
    ``intersects`` is eq. 3.10, ``0 < u_a < 1 and 0 < u_b < 1`` (for collinear paths: the
    segments share more than an end point).
    """

    u_a: float
    u_b: float
    point: tuple[float, float] | None
    intersects: bool
    kind: Literal["crossing", "parallel", "collinear"]


def pt_intercept(U1: ArrayLike, U2: ArrayLike, T1: ArrayLike, T2: ArrayLike) -> PTResult:
    """Intercept of segment U1→U2 (the UAV's path) with T1→T2 (the target's), eq. 3.8-3.10.

    >>> r = pt_intercept((-10, 10), (10, 10), (0, 20), (0, 0))
    >>> r.u_a, r.u_b, r.point, r.intersects
    (0.5, 0.5, (0.0, 10.0), True)
    >>> pt_intercept((-10, 10), (10, 10), (10, 9), (-10, 9)).kind
    'parallel'
    """
    x1, y1 = val.vec2(U1, "U1")
    x2, y2 = val.vec2(U2, "U2")
    x3, y3 = val.vec2(T1, "T1")
    x4, y4 = val.vec2(T2, "T2")
    den = (y4 - y3) * (x2 - x1) - (x4 - x3) * (y2 - y1)
    num_a = (x4 - x3) * (y1 - y3) - (y4 - y3) * (x1 - x3)
    num_b = (x2 - x1) * (y1 - y3) - (y2 - y1) * (x1 - x3)
    scale = max(abs(x2 - x1), abs(y2 - y1), 1e-300) * max(abs(x4 - x3), abs(y4 - y3), 1e-300)
    if abs(den) > 1e-12 * scale:
        ua, ub = num_a / den, num_b / den
        pt = (x1 + ua * (x2 - x1), y1 + ua * (y2 - y1))
        return PTResult(ua, ub, pt, bool(0.0 < ua < 1.0 and 0.0 < ub < 1.0), "crossing")
    span = max(abs(x4 - x3), abs(y4 - y3), abs(x2 - x1), abs(y2 - y1), 1e-300)
    if abs(num_a) > 1e-12 * span * span:
        return PTResult(float("inf"), float("inf"), None, False, "parallel")
    # collinear: project both segments on the U direction
    d = np.array([x2 - x1, y2 - y1])
    if not np.any(d):
        d = np.array([x4 - x3, y4 - y3])
    L2 = float(d @ d)
    if L2 == 0.0:  # both degenerate points
        same = (x1, y1) == (x3, y3)
        return PTResult(
            0.0 if same else float("nan"),
            0.0 if same else float("nan"),
            (x1, y1) if same else None,
            same,
            "collinear",
        )
    proj = lambda x, y: float(((x - x1) * d[0] + (y - y1) * d[1]) / L2)  # noqa: E731
    u_lo, u_hi = sorted((proj(x3, y3), proj(x4, y4)))
    a_lo, a_hi = sorted((proj(x1, y1), proj(x2, y2)))
    lo, hi = max(u_lo, a_lo), min(u_hi, a_hi)
    if lo > hi:
        return PTResult(float("nan"), float("nan"), None, False, "collinear")
    first = (x1 + lo * d[0], y1 + lo * d[1])
    # u_a on U1→U2 (d may be the T direction when U is a point)
    ua = lo if (x2, y2) != (x1, y1) else 0.0
    tv = np.array([x4 - x3, y4 - y3])
    Lt = float(tv @ tv)
    ub = float(((first[0] - x3) * tv[0] + (first[1] - y3) * tv[1]) / Lt) if Lt else 0.0
    return PTResult(float(ua), ub, (float(first[0]), float(first[1])), bool(hi > lo), "collinear")
