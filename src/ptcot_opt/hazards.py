"""Hazards around the own aircraft: intruders and no-fly zones, with exact clearance.

* An **intruder** is an :class:`~ptcot_opt.kinematics.Aircraft` (straight flight, constant
  velocity or acceleration) or a :class:`Traffic`: any piecewise constant-acceleration
  :class:`~ptcot_opt.kinematics.Trajectory` with a protective radius (another aircraft's
  broadcast plan, say). Its clearance is the centre distance minus ``r_own + r_intruder``.
* A **zone** is a circle or a simple polygon (convex or not), with an optional ``margin``. Its
  clearance is the signed distance from the own aircraft's centre to the zone (negative inside)
  minus the own radius minus the margin.

The clearance functions here are exact on one constant-acceleration window of the own aircraft
(the certificate, :mod:`ptcot_opt.certify`, splits a trajectory into such windows). No sampling:
the derivation is in ``formulations/certificate.md``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _validation as val
from ._types import FloatArray
from .detection._core import _cubic_points, _quadratic_roots, needed_windows, solve_windows
from .detection.single import relative_windows
from .exceptions import ScenarioError
from .kinematics import Aircraft, Trajectory

__all__ = [
    "Hazard",
    "HazardRecord",
    "HazardScene",
    "Intruder",
    "Traffic",
    "WindowClearance",
    "Zone",
    "hazard_clearances",
    "intruder_radius",
    "intruder_trajectory",
    "merge_intervals",
    "smallest_enclosing_circle",
]


# --------------------------------------------------------------------------- intruders
@dataclass(frozen=True, slots=True, eq=False)
class Traffic:
    """An intruder that follows any piecewise constant-acceleration trajectory.

    Parameters
    ----------
    trajectory : the intruder's motion from t = 0 (it keeps its last velocity afterwards).
    radius : its protective radius (m, > 0).
    name : a label for records and figures.
    """

    trajectory: Trajectory
    radius: float
    name: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.trajectory, Trajectory):
            raise ScenarioError(
                f"trajectory: expected a Trajectory, got {type(self.trajectory).__name__}"
            )
        object.__setattr__(self, "radius", val.positive_float(self.radius, "radius"))
        if not isinstance(self.name, str):
            raise ScenarioError(f"name: expected a string, got {self.name!r}")

    @classmethod
    def from_aircraft(cls, aircraft: Aircraft, duration: float | None = None) -> Traffic:
        """The straight flight of ``aircraft`` as Traffic (same radius and name)."""
        return cls(Trajectory.from_aircraft(aircraft, duration), aircraft.radius, aircraft.name)

    def position(self, t: ArrayLike) -> FloatArray:
        return self.trajectory.position(t)

    def velocity(self, t: ArrayLike) -> FloatArray:
        return self.trajectory.velocity(t)


Intruder = Aircraft | Traffic


def intruder_trajectory(intruder: Intruder) -> Trajectory:
    """The motion of an intruder as a trajectory."""
    if isinstance(intruder, Traffic):
        return intruder.trajectory
    if isinstance(intruder, Aircraft):
        return Trajectory.from_aircraft(intruder)
    raise ScenarioError(
        f"intruder: expected an Aircraft or a Traffic, got {type(intruder).__name__}"
    )


def intruder_radius(intruder: Intruder) -> float:
    return float(intruder.radius)


# --------------------------------------------------------------------------- zones
def _segments_intersect(p1: FloatArray, p2: FloatArray, q1: FloatArray, q2: FloatArray) -> bool:
    """Closed segments p1p2 and q1q2 share a point (touching and overlap included)."""

    def orient(a: FloatArray, b: FloatArray, c: FloatArray) -> float:
        return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))

    def on(a: FloatArray, b: FloatArray, c: FloatArray) -> bool:
        return bool(
            min(a[0], b[0]) <= c[0] <= max(a[0], b[0])
            and min(a[1], b[1]) <= c[1] <= max(a[1], b[1])
        )

    d1, d2 = orient(q1, q2, p1), orient(q1, q2, p2)
    d3, d4 = orient(p1, p2, q1), orient(p1, p2, q2)
    if ((d1 > 0 > d2) or (d1 < 0 < d2)) and ((d3 > 0 > d4) or (d3 < 0 < d4)):
        return True
    return (
        (d1 == 0 and on(q1, q2, p1))
        or (d2 == 0 and on(q1, q2, p2))
        or (d3 == 0 and on(p1, p2, q1))
        or (d4 == 0 and on(p1, p2, q2))
    )


def _check_polygon(vertices: Any, field_name: str) -> tuple[tuple[float, float], ...]:
    pts = val.array(vertices, field_name, (None, 2))
    if pts.shape[0] >= 2 and np.array_equal(pts[0], pts[-1]):
        pts = pts[:-1]  # a closed ring (first vertex repeated at the end) is accepted
    n = pts.shape[0]
    if n < 3:
        raise ScenarioError(f"{field_name}: a polygon needs at least 3 vertices, got {n}")
    nxt = np.roll(pts, -1, axis=0)
    same = np.flatnonzero(np.all(pts == nxt, axis=1))
    if same.size:
        raise ScenarioError(f"{field_name}: vertex {int(same[0])} repeats the next one")
    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                continue  # adjacent edges share a vertex
            if _segments_intersect(pts[i], nxt[i], pts[j], nxt[j]):
                raise ScenarioError(
                    f"{field_name}: the polygon intersects itself (edges {i} and {j})"
                )
    # (a spike folding back onto its own edge touches a non-adjacent edge: caught above)
    area2 = float(np.sum(pts[:, 0] * nxt[:, 1] - nxt[:, 0] * pts[:, 1]))
    scale = float(np.abs(pts - pts.mean(axis=0)).max())
    if abs(area2) <= 1e-12 * scale * scale:
        raise ScenarioError(f"{field_name}: the polygon has no area (collinear vertices)")
    if area2 < 0.0:
        pts = pts[::-1]  # counter-clockwise: the outward normal of edge (A, B) is (dy, -dx)
    return tuple((float(x), float(y)) for x, y in pts)


@dataclass(frozen=True, slots=True)
class Zone:
    """A no-fly zone: a circle or a simple polygon (convex or not), with a ``margin`` (m).

    Build with :meth:`circle` or :meth:`polygon`. The clearance of the own aircraft (radius
    ``r``) at point ``x`` is ``signed_distance(x) - r - margin``; a loss is a clearance below 0.
    Polygon vertices are stored counter-clockwise; a closed ring (first vertex repeated) is
    accepted.
    """

    kind: str
    centre: tuple[float, float] | None = None
    radius: float | None = None
    vertices: tuple[tuple[float, float], ...] = ()
    margin: float = 0.0
    name: str = ""
    _edges: Any = field(default=None, init=False, repr=False, compare=False, hash=False)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise ScenarioError(f"name: expected a string, got {self.name!r}")
        prefix = f"{self.name}." if self.name else ""
        object.__setattr__(self, "margin", val.nonnegative_float(self.margin, prefix + "margin"))
        if self.kind == "circle":
            object.__setattr__(self, "centre", val.vec2(self.centre, prefix + "centre"))
            object.__setattr__(self, "radius", val.positive_float(self.radius, prefix + "radius"))
            object.__setattr__(self, "vertices", ())
        elif self.kind == "polygon":
            object.__setattr__(self, "vertices", _check_polygon(self.vertices, prefix + "vertices"))
            object.__setattr__(self, "centre", None)
            object.__setattr__(self, "radius", None)
            V = np.array(self.vertices)
            d = np.roll(V, -1, axis=0) - V
            length = np.hypot(d[:, 0], d[:, 1])
            tangent = d / length[:, None]
            normal = np.stack([tangent[:, 1], -tangent[:, 0]], axis=1)
            B = np.roll(V, -1, axis=0)
            with np.errstate(divide="ignore", invalid="ignore"):
                # a horizontal edge never straddles a point's y: its slope is never read
                slope = np.where(d[:, 1] != 0.0, d[:, 0] / d[:, 1], 0.0)
            up = B[:, 1]
            for arr in (V, tangent, normal, length, up, slope):
                arr.setflags(write=False)
            object.__setattr__(self, "_edges", (V, tangent, normal, length, up, slope))
        else:
            raise ScenarioError(f"kind: expected 'circle' or 'polygon', got {self.kind!r}")

    @classmethod
    def circle(
        cls, centre: ArrayLike, radius: float, *, margin: float = 0.0, name: str = ""
    ) -> Zone:
        """A circular zone of ``radius`` m around ``centre``."""
        return cls("circle", centre=centre, radius=radius, margin=margin, name=name)  # type: ignore[arg-type]

    @classmethod
    def polygon(
        cls, vertices: Sequence[ArrayLike] | ArrayLike, *, margin: float = 0.0, name: str = ""
    ) -> Zone:
        """A simple polygon (at least 3 vertices, no self-intersection)."""
        return cls("polygon", vertices=vertices, margin=margin, name=name)  # type: ignore[arg-type]

    # ----------------------------------------------------------------- geometry
    @property
    def vertex_array(self) -> FloatArray:
        return np.array(self.vertices)

    def bounding_circle(self) -> tuple[tuple[float, float], float]:
        """The smallest circle that contains the zone (itself for a circle)."""
        if self.kind == "circle":
            return self.centre, float(self.radius)  # type: ignore[return-value,arg-type]
        return smallest_enclosing_circle(self.vertex_array)

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """True for points strictly inside the zone (the margin not included)."""
        return self.signed_distance(points) < 0.0

    def signed_distance(self, points: ArrayLike) -> FloatArray:
        """Signed distance (m) from each point to the zone, negative inside; shape ``(...)``."""
        x = np.asarray(points, dtype=float)
        if x.shape[-1:] != (2,):
            raise ScenarioError(f"points: expected shape (..., 2), got {x.shape}")
        if self.kind == "circle":
            c = np.asarray(self.centre)
            return np.hypot(x[..., 0] - c[0], x[..., 1] - c[1]) - float(self.radius)  # type: ignore[arg-type]
        return _polygon_signed_distance(self._edges, x)

    def clearance(self, points: ArrayLike, own_radius: float) -> FloatArray:
        """``signed_distance - own_radius - margin`` (m): negative is a loss."""
        return self.signed_distance(points) - own_radius - self.margin

    def window_clearance(
        self, p: FloatArray, v: FloatArray, a: FloatArray, T: FloatArray, own_radius: float
    ) -> WindowClearance:
        """Exact clearance on ``w`` constant-acceleration windows of the own aircraft.

        ``p, v, a`` (w, 2) are its position, velocity and acceleration at each window start and
        ``T`` (w,) the window lengths. See ``formulations/certificate.md``.
        """
        rho = float(own_radius) + self.margin
        if self.kind == "circle":
            R = float(self.radius) + rho  # type: ignore[arg-type]
            q = p - np.asarray(self.centre)
            sol = solve_windows(q, v, a, np.full(T.size, R), T)
            intervals = [
                (int(w), float(sol.t_in[w, k]), float(sol.t_out[w, k]))
                for w in np.flatnonzero(sol.n)
                for k in range(int(sol.n[w]))
            ]
            j = int(np.argmin(sol.dmin))
            return WindowClearance(float(sol.dmin[j]) - R, j, float(sol.tmin[j]), tuple(intervals))
        return _polygon_windows(self._edges, p, v, a, T, rho)

    def window_minima(
        self, p: FloatArray, v: FloatArray, a: FloatArray, T: FloatArray, own_radius: float
    ) -> FloatArray:
        """The exact minimum clearance on each of ``w`` windows, (w,): as
        :meth:`window_clearance` (same arguments), one value per window (for the bands,
        which need it per candidate motion)."""
        rho = float(own_radius) + self.margin
        if self.kind == "circle":
            R = float(self.radius) + rho  # type: ignore[arg-type]
            sol = solve_windows(p - np.asarray(self.centre), v, a, np.full(T.size, R), T)
            return sol.dmin - R
        scan = _polygon_scan(
            self._edges, p, v, a, T, rho, exact_inside=False, with_violations=False
        )
        return scan.sd - rho


Hazard = Aircraft | Traffic | Zone


@dataclass(frozen=True, slots=True)
class WindowClearance:
    """Exact clearance of one hazard over a set of windows.

    ``min_clearance`` (m) is the minimum over all windows, reached in window ``window`` at
    ``t_min`` seconds after that window's start; ``violations`` lists ``(window, t_in, t_out)``
    for every maximal interval of clearance < 0 within a window (local times).
    """

    min_clearance: float
    window: int
    t_min: float
    violations: tuple[tuple[int, float, float], ...]


# --------------------------------------------------------------------------- polygon maths
def _polygon_signed_distance(edges: Any, x: FloatArray) -> FloatArray:
    """Signed distance to a polygon for points ``x`` (..., 2): the distance to the nearest
    edge segment, negative inside (even-odd crossing test on a half-open rule)."""
    V, tangent, _, length, up, slope = edges
    dx = x[..., None, 0] - V[:, 0]
    dy = x[..., None, 1] - V[:, 1]
    w = np.clip(dx * tangent[:, 0] + dy * tangent[:, 1], 0.0, length)
    ex = dx - w * tangent[:, 0]
    ey = dy - w * tangent[:, 1]
    dist = np.sqrt((ex * ex + ey * ey).min(axis=-1))
    # crossing number: edges (A, B) with A.y <= y < B.y or B.y <= y < A.y, crossed to the
    # right of the point: x < A.x + (y - A.y) (B.x - A.x) / (B.y - A.y)
    straddle = (dy >= 0.0) != (x[..., None, 1] >= up)
    crossings = np.count_nonzero(straddle & (dx < dy * slope), axis=-1)
    return np.where(crossings % 2 == 1, -dist, dist)


def _quad_all_roots(c0: FloatArray, c1: FloatArray, c2: FloatArray) -> FloatArray:
    """Real roots of ``c2 τ² + c1 τ + c0`` elementwise, shape (..., 2), NaN where none
    (a negative discriminant gives NaN here, unlike the evaluation points of _core)."""
    shape = c0.shape
    f0, f1, f2 = c0.ravel(), c1.ravel(), c2.ravel()
    out = _quadratic_roots(f0, f1, f2)
    disc = f1 * f1 - 4.0 * f2 * f0
    out[(f2 != 0.0) & (disc < 0.0)] = np.nan
    return out.reshape(*shape, 2)


def _eval_state(p: FloatArray, v: FloatArray, a: FloatArray, tau: FloatArray) -> FloatArray:
    """Positions p + τ(v + τ a/2) for τ (w, j): shape (w, j, 2)."""
    return p[:, None, :] + tau[..., None] * (v[:, None, :] + tau[..., None] * (0.5 * a[:, None, :]))


def _polygon_windows(
    edges: Any, p: FloatArray, v: FloatArray, a: FloatArray, T: FloatArray, rho: float
) -> WindowClearance:
    """Exact clearance to a polygon on every window; windows that cannot matter are skipped
    by a bound: the signed distance is 1-Lipschitz, so on a window it is at least its value at
    the midpoint minus the farthest the path gets from there (formulations/certificate.md)."""
    # the signed distance is 1-Lipschitz: on a window it stays within `reach` of its value at
    # the window's midpoint (the bound of detection._core.window_bounds)
    h = 0.5 * T[:, None]
    mid = p + h * (v + h * (0.5 * a))
    end = p + T[:, None] * (v + T[:, None] * (0.5 * a))
    u = v + h * a
    reach = np.hypot(u[:, 0], u[:, 1]) * h[:, 0] + 0.5 * np.hypot(a[:, 0], a[:, 1]) * h[:, 0] ** 2
    sd3 = _polygon_signed_distance(edges, np.stack([p, mid, end], axis=1))
    gap = sd3[:, 1] - reach * (1.0 + 1e-12) - 1e-12 * (np.abs(sd3[:, 1]) + reach)
    k = int(np.argmin(sd3))
    best_w, which = divmod(k, 3)
    best_sd = float(sd3[best_w, which])
    best_tau = float((0.0, 0.5, 1.0)[which] * T[best_w])

    # 1. violations and inside/outside. A window whose upper bound stays below rho is a
    #    violation throughout (and inside throughout if below 0): only the windows that may
    #    cross the level rho are split exactly
    top = sd3[:, 1] + reach * (1.0 + 1e-12) + 1e-12 * (np.abs(sd3[:, 1]) + reach)
    whole = top < rho
    inside = whole & (gap < 0.0)  # may be inside: the deepest-point candidates are added
    near = np.flatnonzero((gap < rho) & ~whole)
    violations: list[tuple[int, float, float]] = [
        (int(w), 0.0, float(T[w])) for w in np.flatnonzero(whole)
    ]
    # 2. the exact minimum, on the windows whose bound does not exclude it
    cand = np.flatnonzero(gap <= best_sd)
    todo = np.union1d(near, cand)
    if todo.size:
        scan = _polygon_scan(edges, p[todo], v[todo], a[todo], T[todo], rho, exact_inside=True)
        split = set(near.tolist())
        violations += [(int(todo[w]), lo_, hi_) for w, lo_, hi_ in scan.violations
                       if int(todo[w]) in split]  # fmt: skip
        violations.sort()
        inside[todo] = scan.inside
        j = int(np.argmin(scan.sd))
        if scan.sd[j] < best_sd:
            best_sd, best_w, best_tau = float(scan.sd[j]), int(todo[j]), float(scan.tau[j])
    return WindowClearance(best_sd - rho, best_w, best_tau, tuple(violations))


#: Windows × edges of one block of the polygon scan: its arrays hold a few times this many
#: floats, whatever the number of windows and vertices (memory bounded; time linear in both).
_POLY_BLOCK = 1 << 15
#: Up to this many edges the deepest point inside a polygon is found exactly
#: (:func:`_polygon_minimum`: every time two primitives are equally far, O(E²) times per
#: window, each evaluated against every edge); above, the certificate reports the deepest
#: evaluated point (formulations/certificate.md, "Polygons").
EXACT_DEPTH_EDGES = 48


@dataclass(frozen=True, slots=True)
class _PolygonScan:
    """One polygon against ``w`` windows: ``violations`` ``(window, t_in, t_out)`` where the
    signed distance is below ``rho``; ``inside`` whether the path enters the polygon; ``sd``
    and ``tau`` the minimum signed distance per window and where (exact outside; inside, exact
    for a polygon of at most :data:`EXACT_DEPTH_EDGES` edges with ``exact_inside``, otherwise
    the deepest of the evaluated points: a signed distance the path reaches, so at least the
    true minimum)."""

    violations: list[tuple[int, float, float]]
    inside: NDArray[np.bool_]
    sd: FloatArray
    tau: FloatArray


def _polygon_scan(
    edges: Any,
    p: FloatArray,
    v: FloatArray,
    a: FloatArray,
    T: FloatArray,
    rho: float,
    *,
    exact_inside: bool,
    with_violations: bool = True,
) -> _PolygonScan:
    """The clearance of a polygon on each window in O(E) per window, in bounded blocks.

    Each primitive is treated on its own: an edge segment ``e`` (the signed line distance
    ``s_e(τ)`` and the position along it ``w_e(τ)``, both quadratics) and a vertex (the PTCOT
    quartic of its disc). The distance to the boundary is the least of the primitives', so its
    minimum on a window is the least of their minima: a vertex's from the window solver, an
    edge's among ``τ`` in ``{0, T}``, the vertex of ``s_e``, and the roots of ``s_e = 0``,
    ``w_e = 0`` and ``w_e = L_e`` where ``0 <= w_e <= L_e``. Likewise ``{sd < rho}`` outside is
    the union of the primitives' ``{distance < rho}``, each bounded by the roots of its own
    polynomials. Inside and outside can only change where the path crosses an edge
    (``s_e = 0`` within it): the signed distance at one point between consecutive crossings
    decides each piece. So nothing is evaluated against every edge but those points.
    ``with_violations=False`` skips the violation intervals (the bands need the minima only).
    """
    W = p.shape[0]
    E = edges[0].shape[0]
    step = max(1, _POLY_BLOCK // max(E, 1))
    violations: list[tuple[int, float, float]] = []
    inside = np.zeros(W, dtype=bool)
    sd = np.empty(W)
    tau = np.empty(W)
    for lo in range(0, W, step):
        hi = min(W, lo + step)
        viol, ins, sd_b, tau_b = _polygon_block(
            edges, p[lo:hi], v[lo:hi], a[lo:hi], T[lo:hi], rho, with_violations
        )
        violations += [(lo + w, t0, t1) for w, t0, t1 in viol]
        inside[lo:hi], sd[lo:hi], tau[lo:hi] = ins, sd_b, tau_b
    if exact_inside and E <= EXACT_DEPTH_EDGES and np.any(inside):
        deep_rows = np.flatnonzero(inside)
        deep_step = max(1, (_POLY_BLOCK * 8) // (6 * E * E * E + 1))
        for lo in range(0, deep_rows.size, deep_step):
            rows = deep_rows[lo : lo + deep_step]
            sd_w, tau_w = _polygon_minimum(
                edges, p[rows], v[rows], a[rows], T[rows], np.ones(rows.size, dtype=bool)
            )
            better = sd_w < sd[rows]
            sd[rows[better]], tau[rows[better]] = sd_w[better], tau_w[better]
    violations.sort()
    return _PolygonScan(violations, inside, sd, tau)


def _quad_at(c0: FloatArray, c1: FloatArray, c2: FloatArray, t: FloatArray) -> FloatArray:
    """``c0 + c1 t + c2 t²`` with the coefficients broadcast over the last axis of ``t``."""
    return c0[..., None] + t * (c1[..., None] + t * c2[..., None])


def _polygon_block(
    edges: Any,
    p: FloatArray,
    v: FloatArray,
    a: FloatArray,
    T: FloatArray,
    rho: float,
    with_violations: bool = True,
) -> tuple[list[tuple[int, float, float]], NDArray[np.bool_], FloatArray, FloatArray]:
    """:func:`_polygon_scan` on one block of windows (inside: the deepest evaluated point)."""
    V, tangent, normal, length = edges[0], edges[1], edges[2], edges[3]
    W, E = p.shape[0], V.shape[0]
    Tc = T[:, None, None]
    q = p[:, None, :] - V[None, :, :]  # (W, E, 2): the own position about each vertex
    al0 = q[..., 0] * normal[:, 0] + q[..., 1] * normal[:, 1]
    al1 = v[:, None, 0] * normal[:, 0] + v[:, None, 1] * normal[:, 1]
    al2 = 0.5 * (a[:, None, 0] * normal[:, 0] + a[:, None, 1] * normal[:, 1])
    be0 = q[..., 0] * tangent[:, 0] + q[..., 1] * tangent[:, 1]
    be1 = v[:, None, 0] * tangent[:, 0] + v[:, None, 1] * tangent[:, 1]
    be2 = 0.5 * (a[:, None, 0] * tangent[:, 0] + a[:, None, 1] * tangent[:, 1])
    L = np.broadcast_to(length, (W, E))

    def roots(c0: FloatArray, c1: FloatArray, c2: FloatArray) -> FloatArray:
        return _quad_all_roots(c0, np.broadcast_to(c1, c0.shape), np.broadcast_to(c2, c0.shape))

    def clip(t: FloatArray) -> FloatArray:  # times in [0, T]; a missing root becomes 0
        return np.where(np.isfinite(t), np.clip(t, 0.0, Tc), 0.0)

    on_edge_tol = 1e-12 * (np.abs(L) + 1.0)
    r_s0 = roots(al0, al1, al2)
    r_w0 = roots(be0, be1, be2)
    r_wL = roots(be0 - L, be1, be2)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        crit = np.where(al2 != 0.0, -al1 / (2.0 * al2), np.nan)[..., None]

    # --- the vertices: their discs (violations) and their minima, by the window solver
    disc = solve_windows(
        q.reshape(-1, 2),
        np.repeat(v, E, axis=0),
        np.repeat(a, E, axis=0),
        np.full(W * E, rho),
        np.repeat(T, E),
    )
    vert_d = disc.dmin.reshape(W, E)
    vert_t = disc.tmin.reshape(W, E)

    # --- the edges' interiors: their minima
    zeros = np.zeros((W, E, 1))
    cand = clip(np.concatenate([zeros, zeros + Tc, crit, r_s0, r_w0, r_wL], axis=2))
    s_c = _quad_at(al0, al1, al2, cand)
    w_c = _quad_at(be0, be1, be2, cand)
    inner = (w_c >= -on_edge_tol[..., None]) & (w_c <= L[..., None] + on_edge_tol[..., None])
    d_c = np.where(inner, np.abs(s_c), np.inf)
    k = np.argmin(d_c, axis=2)
    edge_d = np.take_along_axis(d_c, k[..., None], axis=2)[..., 0]
    edge_t = np.take_along_axis(cand, k[..., None], axis=2)[..., 0]
    both_d = np.concatenate([vert_d, edge_d], axis=1)
    both_t = np.concatenate([vert_t, edge_t], axis=1)
    j = np.argmin(both_d, axis=1)
    rows = np.arange(W)
    out_d, out_t = both_d[rows, j], both_t[rows, j]

    # --- inside/outside: crossings of an edge, then one point per piece between them
    s0_w = _quad_at(be0, be1, be2, np.where(np.isfinite(r_s0), r_s0, 0.0))
    crossing = (
        np.isfinite(r_s0)
        & (r_s0 > 0.0)
        & (r_s0 < Tc)
        & (s0_w >= -on_edge_tol[..., None])
        & (s0_w <= L[..., None] + on_edge_tol[..., None])
    )
    times = np.where(crossing, r_s0, np.nan).reshape(W, -1)
    n_cross = np.count_nonzero(crossing.reshape(W, -1), axis=1)
    width = int(n_cross.max()) if W else 0
    cut = np.sort(times, axis=1)[:, :width]  # NaN sort last: the crossings, in order
    bounds = np.concatenate([np.zeros((W, 1)), cut, T[:, None]], axis=1)  # (W, width + 2)
    ends = np.where(np.isfinite(bounds), bounds, T[:, None])
    mids = 0.5 * (ends[:, :-1] + ends[:, 1:])
    real = (np.arange(width + 1)[None, :] <= n_cross[:, None]) & (ends[:, 1:] > ends[:, :-1])
    wi, ki = np.nonzero(real)
    pts = _eval_state(p[wi], v[wi], a[wi], mids[wi, ki][:, None])[:, 0, :]
    sd_pts = np.full(wi.size, np.inf)
    chunk = max(1, _POLY_BLOCK // max(E, 1))
    for c0 in range(0, wi.size, chunk):
        sd_pts[c0 : c0 + chunk] = _polygon_signed_distance(edges, pts[c0 : c0 + chunk])
    piece_in = np.zeros((W, width + 1), dtype=bool)
    piece_in[wi, ki] = sd_pts < 0.0
    ins = np.asarray(piece_in.any(axis=1), dtype=bool)
    sd_out = out_d.copy()
    tau_out = out_t.copy()
    if np.any(ins):  # inside: the deepest evaluated point (a signed distance actually reached)
        deep = np.full((W, width + 1), np.inf)
        deep[wi, ki] = np.where(sd_pts < 0.0, sd_pts, np.inf)
        kk = np.argmin(deep, axis=1)
        sd_out = np.where(ins, deep[rows, kk], sd_out)
        tau_out = np.where(ins, mids[rows, kk], tau_out)

    if not with_violations:
        return [], ins, sd_out, tau_out
    # --- violations: inside pieces, edge strips and vertex discs within rho
    spans: list[list[tuple[float, float]]] = [[] for _ in range(W)]
    for w, kk_ in zip(*np.nonzero(piece_in), strict=True):
        spans[w].append((float(ends[w, kk_]), float(ends[w, kk_ + 1])))
    brk = clip(np.concatenate([zeros, zeros + Tc, roots(al0 - rho, al1, al2),
                               roots(al0 + rho, al1, al2), r_w0, r_wL], axis=2))  # fmt: skip
    brk.sort(axis=2)
    mid = 0.5 * (brk[..., :-1] + brk[..., 1:])
    s_m = _quad_at(al0, al1, al2, mid)
    w_m = _quad_at(be0, be1, be2, mid)
    strip = (np.abs(s_m) < rho) & (w_m >= 0.0) & (w_m <= L[..., None])
    strip &= brk[..., 1:] > brk[..., :-1]
    for w, e, kk_ in zip(*np.nonzero(strip), strict=True):
        spans[w].append((float(brk[w, e, kk_]), float(brk[w, e, kk_ + 1])))
    t_in = disc.t_in.reshape(W, E, -1)
    t_out = disc.t_out.reshape(W, E, -1)
    for w, e, kk_ in zip(*np.nonzero(np.isfinite(t_in)), strict=True):
        spans[w].append((float(t_in[w, e, kk_]), float(t_out[w, e, kk_])))
    violations = [(w, t0, t1) for w, sp in enumerate(spans) for t0, t1 in merge_intervals(sp)]
    return violations, ins, sd_out, tau_out


def _line_coefficients(
    edges: Any, p: FloatArray, v: FloatArray, a: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """q = own minus each vertex (W, E, 2), and s_e(τ) = α0 + α1 τ + α2 τ², each (W, E)."""
    V, normal = edges[0], edges[2]
    W, E = p.shape[0], V.shape[0]
    q = p[:, None, :] - V[None, :, :]
    al0 = q[..., 0] * normal[:, 0] + q[..., 1] * normal[:, 1]
    al1 = np.broadcast_to(v[:, None, 0] * normal[:, 0] + v[:, None, 1] * normal[:, 1], (W, E))
    al2 = np.broadcast_to(
        0.5 * (a[:, None, 0] * normal[:, 0] + a[:, None, 1] * normal[:, 1]), (W, E)
    )
    return q, al0, al1, al2


def _polygon_minimum(
    edges: Any,
    p: FloatArray,
    v: FloatArray,
    a: FloatArray,
    T: FloatArray,
    inside: NDArray[np.bool_],
) -> tuple[FloatArray, FloatArray]:
    """The exact minimum of the signed distance on each window, and where.

    Outside the polygon the minimum is at a window end, the vertex of some ``s_e`` or a
    critical point of some vertex distance. Inside (``inside`` rows), the deepest point is a
    local maximum of the distance to the nearest edge: one of those, or a time where two
    primitives are equally far (:func:`_equal_distance_times`).
    """
    W, E = p.shape[0], edges[0].shape[0]
    q, al0, al1, al2 = _line_coefficients(edges, p, v, a)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        line_crit = np.where(al2 != 0.0, -al1 / (2.0 * al2), np.nan)
    rq = q.reshape(-1, 2)
    rv = np.repeat(v, E, axis=0)
    ra = np.repeat(a, E, axis=0)
    cub = np.stack(
        [
            2.0 * (rq * rv).sum(axis=1),
            2.0 * ((rv * rv).sum(axis=1) + (rq * ra).sum(axis=1)),
            3.0 * (rv * ra).sum(axis=1),
            (ra * ra).sum(axis=1),
        ],
        axis=1,
    )
    vert_crit = _cubic_points(cub).reshape(W, -1)
    C = np.concatenate([np.zeros((W, 1)), T[:, None], line_crit, vert_crit], axis=1)
    if np.any(inside):
        ins = np.flatnonzero(inside)
        more = _equal_distance_times(edges, v[ins], a[ins], q[ins], al0[ins], al1[ins], al2[ins])
        extra = np.full((W, more.shape[1]), np.nan)
        extra[ins] = more
        C = np.concatenate([C, extra], axis=1)
    C = np.where(np.isfinite(C), np.clip(C, 0.0, T[:, None]), 0.0)
    sd = _polygon_signed_distance(edges, _eval_state(p, v, a, C))
    j = np.argmin(sd, axis=1)
    rows = np.arange(W)
    return sd[rows, j], C[rows, j]


def _equal_distance_times(
    edges: Any,
    v: FloatArray,
    a: FloatArray,
    q: FloatArray,
    al0: FloatArray,
    al1: FloatArray,
    al2: FloatArray,
) -> FloatArray:
    """Times where two edge primitives (lines and vertices) are equally far, per window.

    line i vs line j: ``s_i = ± s_j`` (quadratics); vertex i vs vertex j:
    ``|x - V_i|² = |x - V_j|²`` (a quadratic: the squares cancel); vertex i vs line j:
    ``|x - V_i|² = s_j²`` (a quartic). Shape (w, k), NaN padded.
    """
    V = edges[0]
    W, E = q.shape[0], V.shape[0]
    iu, ju = np.triu_indices(E, k=1)
    out = []
    for sign in (1.0, -1.0):
        out.append(
            _quad_all_roots(
                al0[:, iu] - sign * al0[:, ju], al1[:, iu] - sign * al1[:, ju],
                al2[:, iu] - sign * al2[:, ju],
            ).reshape(W, -1)
        )  # fmt: skip
    # with y = x - Vi and dV = Vj - Vi: |y|² - |y - dV|² = 2 y·dV - |dV|², and
    # y(τ) = q_i + v τ + a τ²/2 is written about Vi for accuracy
    dV = V[ju] - V[iu]  # (P, 2)
    qi = q[:, iu, :]
    b0 = 2.0 * (qi * dV).sum(axis=2) - (dV * dV).sum(axis=1)
    b1 = 2.0 * (v[:, None, :] * dV).sum(axis=2)
    b2 = (a[:, None, :] * dV).sum(axis=2)
    out.append(_quad_all_roots(b0, b1, b2).reshape(W, -1))
    # vertex i against line j: quartic, companion eigenvalues
    c0 = (q * q).sum(axis=2)[:, :, None] - al0[:, None, :] ** 2
    c1 = (2.0 * (q * v[:, None, :]).sum(axis=2))[:, :, None] - 2.0 * (al0 * al1)[:, None, :]
    c2 = ((v * v).sum(axis=1)[:, None] + (q * a[:, None, :]).sum(axis=2))[:, :, None] - (
        al1 * al1 + 2.0 * al0 * al2
    )[:, None, :]
    c3 = (v * a).sum(axis=1)[:, None, None] - 2.0 * (al1 * al2)[:, None, :]
    c4 = 0.25 * (a * a).sum(axis=1)[:, None, None] - (al2 * al2)[:, None, :]
    coeffs = np.stack(np.broadcast_arrays(c0, c1, c2, c3, c4), axis=-1).reshape(-1, 5)
    out.append(_poly_real_roots(coeffs).reshape(W, -1))
    return np.concatenate(out, axis=1)


def _poly_real_roots(coeffs: FloatArray) -> FloatArray:
    """Real roots of ascending-coefficient polynomials (m, d+1) of degree <= d, shape (m, d).

    Leading terms negligible against the others (1e-14 of the sum of the coefficients'
    sizes) are dropped; the roots are the eigenvalues of each row's companion matrix, batched
    by degree, with imaginary parts below 1e-9 of their size taken as real, then polished by
    two Newton steps. NaN pads the missing roots.
    """
    m, k = coeffs.shape
    d = k - 1
    out = np.full((m, d), np.nan)
    scale = np.abs(coeffs).sum(axis=1)
    big = np.abs(coeffs) > 1e-14 * scale[:, None]
    deg = np.where(big.any(axis=1), d - np.argmax(big[:, ::-1], axis=1), 0)
    for n in range(1, d + 1):
        rows = np.flatnonzero(deg == n)
        if rows.size == 0:
            continue
        c = coeffs[rows, : n + 1] / coeffs[rows, n : n + 1]  # monic
        comp = np.zeros((rows.size, n, n))
        comp[:, 0, :] = -c[:, n - 1 :: -1][:, :n]
        if n > 1:
            comp[:, np.arange(1, n), np.arange(n - 1)] = 1.0
        ev = np.linalg.eigvals(comp)
        real = np.abs(ev.imag) <= 1e-9 * np.maximum(1.0, np.abs(ev.real))
        r = np.where(real, ev.real, np.nan)
        dc = c[:, 1:] * np.arange(1, n + 1)
        for _ in range(2):
            f = _horner_rows(c, r)
            df = _horner_rows(dc, r)
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                rn = r - f / df
            r = np.where(np.isfinite(rn), rn, r)
        out[rows, :n] = r
    return out


def _horner_rows(c: FloatArray, x: FloatArray) -> FloatArray:
    """Evaluate ascending coefficients ``c`` (m, k) at ``x`` (m, j)."""
    out = np.zeros_like(x) + c[:, -1:]
    for i in range(c.shape[1] - 2, -1, -1):
        out = out * x + c[:, i : i + 1]
    return out


# --------------------------------------------------------------------------- enclosing circle
def smallest_enclosing_circle(points: ArrayLike) -> tuple[tuple[float, float], float]:
    """The smallest circle containing ``points`` (n, 2): Welzl's algorithm, iterative, in a
    fixed order (deterministic; O(n) expected, O(n³) at worst for the small n of a polygon)."""
    P = val.array(points, "points", (None, 2))
    if P.shape[0] == 0:
        raise ScenarioError("points: need at least one point")

    def circle2(a: FloatArray, b: FloatArray) -> tuple[FloatArray, float]:
        c = 0.5 * (a + b)
        return c, float(np.hypot(*(a - c)))

    def circle3(a: FloatArray, b: FloatArray, c: FloatArray) -> tuple[FloatArray, float]:
        bx, by = b - a
        cx, cy = c - a
        d = 2.0 * (bx * cy - by * cx)
        if d == 0.0:  # collinear: the widest pair
            best = max((circle2(x, y) for x, y in ((a, b), (a, c), (b, c))), key=lambda t: t[1])
            return best
        ux = (cy * (bx * bx + by * by) - by * (cx * cx + cy * cy)) / d
        uy = (bx * (cx * cx + cy * cy) - cx * (bx * bx + by * by)) / d
        centre = a + np.array([ux, uy])
        return centre, float(math.hypot(ux, uy))

    def inside(c: FloatArray, r: float, x: FloatArray) -> bool:
        return float(np.hypot(*(x - c))) <= r * (1.0 + 1e-12) + 1e-12

    c, r = P[0].copy(), 0.0
    for i in range(1, P.shape[0]):
        if inside(c, r, P[i]):
            continue
        c, r = P[i].copy(), 0.0
        for j in range(i):
            if inside(c, r, P[j]):
                continue
            c, r = circle2(P[i], P[j])
            for k in range(j):
                if not inside(c, r, P[k]):
                    c, r = circle3(P[i], P[j], P[k])
    return (float(c[0]), float(c[1])), r


# --------------------------------------------------------------------------- clearances
class HazardScene(Protocol):
    """What :func:`hazard_clearances` reads of a situation (a
    :class:`~ptcot_opt.situation.Situation` is one): the own aircraft's radius, the horizon,
    the intruders and zones, and the hazards' names. A protocol, so that this module sits
    below :mod:`ptcot_opt.situation`, which needs the clearances for its nominal conflicts."""

    @property
    def own(self) -> Aircraft: ...

    @property
    def horizon(self) -> float: ...

    @property
    def intruders(self) -> Sequence[Aircraft | Traffic]: ...

    @property
    def zones(self) -> Sequence[Zone]: ...

    @property
    def hazard_names(self) -> tuple[str, ...]: ...

    @property
    def n_hazards(self) -> int: ...


@dataclass(frozen=True, slots=True)
class HazardRecord:
    """The exact clearance from one hazard over ``[0, horizon]``.

    index : position in :attr:`Situation.hazards` (intruders, then zones).
    name : the hazard's name, or ``T<i>`` / ``Z<j>``.
    kind : ``"intruder"`` or ``"zone"``.
    min_clearance : m; for an intruder the centre distance minus both radii, for a zone the
        signed distance minus the own radius and the zone's margin. Negative is a loss.
    t_min : when it is reached (s).
    violations : the exact, sorted, disjoint intervals where the clearance is < 0.
    """

    index: int
    name: str
    kind: str
    min_clearance: float
    t_min: float
    violations: tuple[tuple[float, float], ...]

    @property
    def ok(self) -> bool:
        return self.min_clearance >= 0.0

    def as_dict(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "name": self.name,
            "kind": self.kind,
            "min_clearance": self.min_clearance,
            "t_min": self.t_min,
            "violations": [list(v) for v in self.violations],
        }


def merge_intervals(intervals: list[tuple[float, float]]) -> tuple[tuple[float, float], ...]:
    """Sort and merge intervals that overlap or touch (across window boundaries)."""
    out: list[list[float]] = []
    for lo, hi in sorted(intervals):
        if out and out[-1][1] >= lo:
            out[-1][1] = max(out[-1][1], hi)
        else:
            out.append([lo, hi])
    return tuple((a, b) for a, b in out)


def _window_states(
    traj: Trajectory, horizon: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Window edges (w + 1,) and the state (p, v, a), each (w, 2), at each window start."""
    edges = traj.windows(horizon)
    p0, v0, a, dt = traj._locate(edges[:-1])
    d = dt[:, None]
    return edges, p0 + d * (v0 + d * (0.5 * a)), v0 + a * d, a, np.diff(edges)


def hazard_clearances(
    trajectory: Trajectory,
    situation: HazardScene,
    *,
    own_radius: float | None = None,
    horizon: float | None = None,
) -> tuple[HazardRecord, ...]:
    """The exact clearance of ``trajectory`` from each hazard of ``situation`` (in order): the
    certificate's core (:func:`ptcot_opt.certify.verify`), and the nominal conflicts of a
    situation (:func:`ptcot_opt.situation.conflicts`).

    Intruders and circle zones are solved together in one vectorised call of the window
    solver; polygons by :meth:`~ptcot_opt.hazards.Zone.window_clearance`.
    """
    H = situation.horizon if horizon is None else val.horizon(horizon)
    r_own = situation.own.radius if own_radius is None else own_radius
    names = situation.hazard_names
    edges, p, v, a, T = _window_states(trajectory, H)
    t0 = edges[:-1]
    W = T.size
    # rows: (hazard index, window start, p, v, a, R, T)
    idx_parts: list[np.ndarray] = []
    t0_parts: list[np.ndarray] = []
    P: list[np.ndarray] = []
    Vv: list[np.ndarray] = []
    A: list[np.ndarray] = []
    Rr: list[np.ndarray] = []
    TT: list[np.ndarray] = []
    plain = [i for i, x in enumerate(situation.intruders) if isinstance(x, Aircraft)]
    if plain:
        K = len(plain)
        ip = np.array([situation.intruders[i].position for i in plain])
        iv = np.array([situation.intruders[i].velocity for i in plain])
        ia = np.array([situation.intruders[i].acceleration for i in plain])  # type: ignore[union-attr]
        ts = t0[None, :, None]
        pi = ip[:, None, :] + ts * (iv[:, None, :] + ts * (0.5 * ia[:, None, :]))
        vi = iv[:, None, :] + ts * ia[:, None, :]
        P.append((p[None] - pi).reshape(-1, 2))
        Vv.append((v[None] - vi).reshape(-1, 2))
        A.append((a[None] - ia[:, None, :]).reshape(-1, 2))
        R = np.array([r_own + situation.intruders[i].radius for i in plain])
        Rr.append(np.repeat(R, W))
        TT.append(np.tile(T, K))
        idx_parts.append(np.repeat(np.array(plain), W))
        t0_parts.append(np.tile(t0, K))
    for i, x in enumerate(situation.intruders):
        if isinstance(x, Traffic):
            e, rp, rv, ra = relative_windows(trajectory, x.trajectory, H)
            P.append(rp)
            Vv.append(rv)
            A.append(ra)
            Rr.append(np.full(e.size - 1, r_own + x.radius))
            TT.append(np.diff(e))
            idx_parts.append(np.full(e.size - 1, i))
            t0_parts.append(e[:-1])
    n_int = len(situation.intruders)
    for j, z in enumerate(situation.zones):
        if z.kind == "circle":
            P.append(p - np.asarray(z.centre))
            Vv.append(v)
            A.append(a)
            Rr.append(np.full(W, float(z.radius) + r_own + z.margin))  # type: ignore[arg-type]
            TT.append(T)
            idx_parts.append(np.full(W, n_int + j))
            t0_parts.append(t0)

    n_h = situation.n_hazards
    best = np.full(n_h, np.inf)
    t_best = np.zeros(n_h)
    viol: list[list[tuple[float, float]]] = [[] for _ in range(n_h)]
    if P:
        hz = np.concatenate(idx_parts)
        ts0 = np.concatenate(t0_parts)
        Rall = np.concatenate(Rr)
        Pa, Va, Aa, Ta = (
            np.concatenate(P),
            np.concatenate(Vv),
            np.concatenate(A),
            np.concatenate(TT),
        )
        # only the windows that can hold a loss or a hazard's minimum are solved exactly
        keep = needed_windows(Pa, Va, Aa, Rall, Ta, hz, n_h)
        hz, ts0, Rall = hz[keep], ts0[keep], Rall[keep]
        sol = solve_windows(Pa[keep], Va[keep], Aa[keep], Rall, Ta[keep])
        clr = sol.dmin - Rall
        order = np.lexsort((clr, hz))  # per hazard, smallest clearance first
        first = order[np.r_[True, hz[order][1:] != hz[order][:-1]]]
        best[hz[first]] = clr[first]
        t_best[hz[first]] = ts0[first] + sol.tmin[first]
        for r in np.flatnonzero(sol.n):
            for k in range(int(sol.n[r])):
                viol[hz[r]].append((ts0[r] + sol.t_in[r, k], ts0[r] + sol.t_out[r, k]))
    for j, z in enumerate(situation.zones):
        if z.kind == "polygon":
            wc = z.window_clearance(p, v, a, T, r_own)
            best[n_int + j] = wc.min_clearance
            t_best[n_int + j] = t0[wc.window] + wc.t_min
            viol[n_int + j] = [(t0[w] + lo, t0[w] + hi) for w, lo, hi in wc.violations]
    out = []
    for h in range(n_h):
        ivs = merge_intervals([(float(lo), float(hi)) for lo, hi in viol[h]])
        m, tm = float(best[h]), float(t_best[h])
        if m < 0.0 and not ivs:  # rounding at a tangency: the verdict follows the minimum
            ivs = ((tm, tm),)
        out.append(HazardRecord(h, names[h], "intruder" if h < n_int else "zone", m, tm, ivs))
    return tuple(out)
