"""Exact conflict detection between two aircraft or two piecewise trajectories."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _validation as val
from ..exceptions import ScenarioError
from ..kinematics import Aircraft, Trajectory
from ._core import solve_windows
from .polynomial import ptcot_polynomial

__all__ = ["Conflict", "IntervalPoints", "detect", "relative_windows"]


@dataclass(frozen=True, slots=True)
class IntervalPoints:
    """Positions of both aircraft where one conflict interval starts and ends (m)."""

    t_in: float
    t_out: float
    a_in: tuple[float, float]
    b_in: tuple[float, float]
    a_out: tuple[float, float]
    b_out: tuple[float, float]


@dataclass(frozen=True, slots=True)
class Conflict:
    """The exact answer of the PTCOT test over ``[0, horizon]``.

    Attributes
    ----------
    intervals : sorted, disjoint ``(t_in, t_out)`` pairs, clipped to ``[0, horizon]``, on which
        the distance is strictly below ``required_separation``. An interval already in progress
        at t = 0 starts at 0.
    roots : for two :class:`Aircraft`, every root of the PTCOT polynomial in t (complex ones
        included, thesis Table 3.3); for trajectories, the real crossing times in the horizon.
    min_separation, t_min_separation : the exact minimum centre distance on ``[0, horizon]``
        and the time it is reached (from the roots of the derivative).
    t_intercept : the first time the distance is 0 (both at the same point, the thesis's
        t_ip), within 1e-9 of the problem's length scale; None if that never happens.
    points : per interval, both aircraft's positions at ``t_in`` and ``t_out``.
    required_separation : ``rA + rB``.
    """

    intervals: tuple[tuple[float, float], ...]
    roots: tuple[complex, ...]
    min_separation: float
    t_min_separation: float
    t_intercept: float | None
    points: tuple[IntervalPoints, ...]
    required_separation: float
    horizon: float

    @property
    def conflict(self) -> bool:
        """True when the protective circles overlap at some time in the horizon."""
        return bool(self.intervals)

    def __bool__(self) -> bool:  # pragma: no cover - convenience
        return self.conflict

    @property
    def t_in(self) -> float | None:
        """Start of the first conflict interval (thesis t_a), or None."""
        return self.intervals[0][0] if self.intervals else None

    @property
    def t_out(self) -> float | None:
        """End of the first conflict interval (thesis t_b), or None."""
        return self.intervals[0][1] if self.intervals else None

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly view."""
        return {
            "conflict": self.conflict,
            "intervals": [list(iv) for iv in self.intervals],
            "roots": [r.real if r.imag == 0 else {"re": r.real, "im": r.imag} for r in self.roots],
            "min_separation": self.min_separation,
            "t_min_separation": self.t_min_separation,
            "t_intercept": self.t_intercept,
            "required_separation": self.required_separation,
            "horizon": self.horizon,
            "points": [
                {
                    "t_in": pt.t_in,
                    "t_out": pt.t_out,
                    "a_in": list(pt.a_in),
                    "b_in": list(pt.b_in),
                    "a_out": list(pt.a_out),
                    "b_out": list(pt.b_out),
                }
                for pt in self.points
            ],
        }


def _as_trajectory(obj: Any, field: str) -> tuple[Trajectory, float | None]:
    if isinstance(obj, Trajectory):
        return obj, None
    if isinstance(obj, Aircraft):
        return Trajectory.from_aircraft(obj), obj.radius
    raise ScenarioError(f"{field}: expected an Aircraft or a Trajectory, got {type(obj).__name__}")


def relative_windows(
    ta: Trajectory, tb: Trajectory, horizon: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Split ``[0, horizon]`` at both trajectories' breakpoints.

    Returns the window edges (w + 1,) and the relative position, velocity and acceleration
    (a minus b) at each window start, each (w, 2).
    """
    edges = np.union1d(ta.windows(horizon), tb.windows(horizon))
    starts = edges[:-1]
    pa, va, aa, da = ta._locate(starts)
    pb, vb, ab, db = tb._locate(starts)
    # local state at the window start of each aircraft's active piece
    pa = pa + va * da[:, None] + 0.5 * aa * (da * da)[:, None]
    va = va + aa * da[:, None]
    pb = pb + vb * db[:, None] + 0.5 * ab * (db * db)[:, None]
    vb = vb + ab * db[:, None]
    return edges, pa - pb, va - vb, aa - ab


def _polynomial_roots(coeffs: np.ndarray, horizon: float) -> tuple[complex, ...]:
    """All roots of a descending polynomial, leading terms negligible over the horizon dropped.

    A term ``c_k t^k`` is negligible when ``|c_k| H^k <= 1e-13 max_j |c_j| H^j``: such a term
    changes the polynomial by less than rounding on ``[0, H]``, and keeping it would only add
    roots near infinity (or, through overflow, spurious ones).
    """
    deg = coeffs.size - 1
    scaled = np.abs(coeffs) * horizon ** np.arange(deg, -1, -1, dtype=float)
    top = scaled.max()
    k = 0
    while k < deg and scaled[k] <= 1e-13 * top:
        k += 1
    roots = np.roots(coeffs[k:]) if k < deg else np.empty(0)
    roots = roots[np.isfinite(roots)]
    return tuple(complex(r) for r in np.sort_complex(roots))


def detect(
    a: Aircraft | Trajectory,
    b: Aircraft | Trajectory,
    horizon: float,
    *,
    radius_a: float | None = None,
    radius_b: float | None = None,
    separation: float | None = None,
) -> Conflict:
    """Exact PTCOT conflict test over ``[0, horizon]``.

    ``a`` and ``b`` are :class:`Aircraft` (straight, constant acceleration: the thesis's case,
    one polynomial) or :class:`Trajectory` (piecewise: the polynomial is solved exactly in every
    window between both trajectories' breakpoints; this is the continuous-time certificate).
    A trajectory carries no radius: give ``radius_a``/``radius_b``, or ``separation`` (the
    required centre distance, which overrides the radii).

    >>> from ptcot_opt import Aircraft
    >>> uav = Aircraft((-10_000, 10_000), (100, 0), 1000)
    >>> tgt = Aircraft.from_heading((0, 20_000), 100, -90, 1000)
    >>> [round(t, 2) for t in detect(uav, tgt, 300).intervals[0]]
    [85.86, 114.14]
    """
    H = val.horizon(horizon)
    ta, ra = _as_trajectory(a, "a")
    tb, rb = _as_trajectory(b, "b")
    if radius_a is not None:
        ra = val.positive_float(radius_a, "radius_a")
    if radius_b is not None:
        rb = val.positive_float(radius_b, "radius_b")
    if separation is not None:
        R = val.positive_float(separation, "separation")
    else:
        if ra is None or rb is None:
            missing = "radius_a" if ra is None else "radius_b"
            raise ScenarioError(
                f"{missing}: a Trajectory has no radius; pass {missing}= or separation="
            )
        R = ra + rb

    edges, p, v, acc = relative_windows(ta, tb, H)
    T = np.diff(edges)
    sol = solve_windows(p, v, acc, np.full(T.size, R), T)
    t0 = edges[:-1]

    # gather intervals in time order and merge across window boundaries
    raw: list[list[float]] = []
    crossings: list[float] = []
    for w in range(T.size):
        for k in range(int(sol.n[w])):
            lo = float(t0[w] + sol.t_in[w, k]) if sol.t_in[w, k] < T[w] else float(edges[w + 1])
            hi = float(t0[w] + sol.t_out[w, k]) if sol.t_out[w, k] < T[w] else float(edges[w + 1])
            if sol.in_is_root[w, k]:
                crossings.append(lo)
            if sol.out_is_root[w, k]:
                crossings.append(hi)
            if raw and raw[-1][1] >= lo:
                raw[-1][1] = max(raw[-1][1], hi)
            else:
                raw.append([lo, hi])
    intervals = tuple((iv[0], iv[1]) for iv in raw)

    j = int(np.argmin(sol.dmin))
    dmin = float(sol.dmin[j])
    tmin = float(t0[j] + sol.tmin[j])

    scale = max(1.0, R, float(np.hypot(*p[0])))
    t_intercept: float | None = None
    if dmin <= 1e-9 * scale:
        hits = np.flatnonzero(sol.dmin <= 1e-9 * scale)
        t_intercept = float(t0[hits[0]] + sol.tmin[hits[0]])

    if isinstance(a, Aircraft) and isinstance(b, Aircraft) and separation is None:
        roots = _polynomial_roots(ptcot_polynomial(a, b), H)
    else:
        roots = tuple(complex(c) for c in crossings)

    points = []
    for lo, hi in intervals:
        pa = ta.position(np.array([lo, hi]))
        pb = tb.position(np.array([lo, hi]))
        points.append(
            IntervalPoints(lo, hi, tuple(pa[0]), tuple(pb[0]), tuple(pa[1]), tuple(pb[1]))
        )
    return Conflict(
        intervals=intervals,
        roots=roots,
        min_separation=dmin,
        t_min_separation=tmin,
        t_intercept=t_intercept,
        points=tuple(points),
        required_separation=R,
        horizon=H,
    )
