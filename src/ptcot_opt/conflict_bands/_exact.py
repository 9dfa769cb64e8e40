"""Closed-form band edges for straight flight: constant-velocity point hazards and polygons.

Every edge of an instantaneous band is a candidate value where the minimum distance over
``[0, T]`` can equal the required distance; between consecutive candidates the sign of the
clearance is constant, so one exact evaluation at the midpoint classifies each piece
(``formulations/bands.md``). Extra candidates are harmless: they only split a piece in two.

Point hazard of constant velocity ``w``, relative position ``p`` (own minus hazard), required
distance ``R``, own velocity ``u``, relative velocity ``s = u - w``. The set of ``s`` that loses
separation within ``T`` is the collision cone of the disc ``(-p, R)`` cut by the cap disc
``|s + p / T| < R / T``. Its boundary is made of

* the cone's two tangent lines ``s = λ e±`` (``λ > 0``), the tangency of the relative motion to
  the circle at ``τ* = sqrt(|p|² - R²) / λ``, and
* the cap circle, where the distance at ``T`` is ``R`` (the tangency falls beyond ``T``).

Track candidates are the intersections of the circle ``u = w + s, |u| = V`` with both; speed
candidates of the line ``u = v ê`` with both.

Polygon (own radius plus margins ``ρ``), own path the segment from ``p0`` of length ``ℓ``. The
path loses separation when it comes within ``ρ`` of the boundary (to enter, it must cross an
edge) or starts within ``ρ`` of it or inside: so the conflict set is the union, over the
boundary's *primitives*, of each primitive's own set: a vertex disc ``(V_k, ρ)`` and an edge
strip (the open rectangle ``|(x - A)·n| < ρ``, ``0 < (x - A)·t < L``). Each primitive has a
handful of candidates (tangents from ``p0`` to its disc or through its rectangle's corners, the
end circle ``|x - p0| = ℓ`` against its circle or sides) and an O(1) test (point to segment,
segment against a rectangle), so a polygon of ``E`` edges costs O(E log E), not an evaluation
of every edge at each of O(E) candidates (:func:`polygon_track_pieces`). For speed the path
grows along ``ê``: ``S(v) ⊂ S(v')`` for ``v < v'``, so the conflict set is ``(v*, v_max]``
with ``v* T`` the nearest entry of the ray into any primitive (:func:`polygon_speed_pieces`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._types import FloatArray
from ..hazards import merge_intervals
from ._scene import Scene

TWO_PI = 2.0 * np.pi


def _compass(u: FloatArray) -> FloatArray:
    """Compass angle (rad, [0, 2π)) of vectors (..., 2)."""
    return np.mod(np.arctan2(u[..., 0], u[..., 1]), TWO_PI)


def _circle_circle_angles(c: FloatArray, rho: FloatArray, V: float) -> FloatArray:
    """Compass angles of the intersections of ``|u| = V`` with ``|u - c| = rho``: (n, 2),
    NaN where none."""
    d = np.hypot(c[:, 0], c[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        x = (V * V - rho * rho + d * d) / (2.0 * d)
        h2 = V * V - x * x
    ok = (d > 0.0) & np.isfinite(x) & (h2 >= 0.0)
    h = np.sqrt(np.where(ok, h2, 0.0))
    base = np.arctan2(c[:, 0], c[:, 1])  # compass angle of c
    half = np.arctan2(h, x)
    out = np.stack([base - half, base + half], axis=1)
    return np.where(ok[:, None], np.mod(out, TWO_PI), np.nan)


def _tangent_dirs(p: FloatArray, R: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Unit directions (n, 2, 2) of the two tangents from the origin to the disc ``(-p, R)``,
    and where they exist (``|p| > R``)."""
    dist = np.hypot(p[:, 0], p[:, 1])
    ok = dist > R
    alpha = np.arcsin(np.clip(np.where(ok, R / np.where(ok, dist, 1.0), 0.0), 0.0, 1.0))
    phi = np.arctan2(-p[:, 1], -p[:, 0])
    out = np.stack(
        [
            np.stack([np.cos(phi + alpha), np.sin(phi + alpha)], axis=1),
            np.stack([np.cos(phi - alpha), np.sin(phi - alpha)], axis=1),
        ],
        axis=1,
    )
    return out, ok


def cv_track_candidates(
    p: FloatArray, w: FloatArray, R: FloatArray, V: float, T: float
) -> FloatArray:
    """Candidate compass tracks (n, 6), NaN padded, for constant-velocity point hazards."""
    n = p.shape[0]
    out = np.full((n, 6), np.nan)
    e, ok = _tangent_dirs(p, R)
    for j in range(2):
        ej = e[:, j]
        ew = ej[:, 0] * w[:, 0] + ej[:, 1] * w[:, 1]
        exw = ej[:, 0] * w[:, 1] - ej[:, 1] * w[:, 0]
        disc = V * V - exw * exw
        good = ok & (disc >= 0.0)
        sq = np.sqrt(np.where(good, disc, 0.0))
        # λ² + 2 λ (e·w) + |w|² - V² = 0, the stable pair of roots
        q = -(ew + np.copysign(sq, ew))
        c0 = w[:, 0] ** 2 + w[:, 1] ** 2 - V * V
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = np.stack([q, np.where(q != 0.0, c0 / q, np.nan)], axis=1)
        for i in range(2):
            li = lam[:, i]
            use = good & np.isfinite(li) & (li > 0.0)
            u = li[:, None] * ej + w
            out[:, 2 * j + i] = np.where(use, _compass(u), np.nan)
    cap = w - p / T
    out[:, 4:6] = _circle_circle_angles(cap, R / T, V)
    return out


def cv_speed_candidates(
    p: FloatArray, w: FloatArray, R: FloatArray, e_hat: FloatArray, T: float
) -> FloatArray:
    """Candidate speeds (n, 4), NaN padded, along the unit track ``e_hat``."""
    n = p.shape[0]
    out = np.full((n, 4), np.nan)
    e, ok = _tangent_dirs(p, R)
    for j in range(2):
        ej = e[:, j]
        den = e_hat[0] * ej[:, 1] - e_hat[1] * ej[:, 0]  # ê × e
        num = w[:, 0] * ej[:, 1] - w[:, 1] * ej[:, 0]  # w × e
        with np.errstate(divide="ignore", invalid="ignore"):
            v = np.where(den != 0.0, num / den, np.nan)
        lam = (v * e_hat[0] - w[:, 0]) * ej[:, 0] + (v * e_hat[1] - w[:, 1]) * ej[:, 1]
        out[:, j] = np.where(ok & np.isfinite(v) & (lam > 0.0), v, np.nan)
    c = w - p / T
    rho = R / T
    ec = e_hat[0] * c[:, 0] + e_hat[1] * c[:, 1]
    exc = e_hat[0] * c[:, 1] - e_hat[1] * c[:, 0]
    disc = rho * rho - exc * exc
    sq = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
    out[:, 2] = ec - sq
    out[:, 3] = ec + sq
    return out


def polygon_track_candidates(
    vertices: FloatArray, normals: FloatArray, p0: FloatArray, rho: float, ell: float
) -> FloatArray:
    """Candidate compass tracks (flat) for a polygon: see the module doc."""
    V = np.asarray(vertices, dtype=float)
    c = V - p0
    dist = np.hypot(c[:, 0], c[:, 1])
    parts = []
    ok = dist > rho
    base = np.arctan2(c[:, 0], c[:, 1])
    half = np.arcsin(np.clip(rho / np.where(ok, dist, 1.0), 0.0, 1.0))
    parts += [np.where(ok, base - half, np.nan), np.where(ok, base + half, np.nan)]
    # the end circle |x - p0| = ell against the vertex circles
    parts.append(_circle_circle_angles(c, np.full(c.shape[0], rho), ell).ravel())
    # and against the edge lines (x - A)·n = off, off in {0, ±rho}: e·n = (off - (p0-A)·n)/ell
    s0 = -(c * normals).sum(axis=1)  # (p0 - A)·n
    nb = np.arctan2(normals[:, 0], normals[:, 1])
    for off in (-rho, 0.0, rho):
        cosang = (off - s0) / ell
        good = np.abs(cosang) <= 1.0
        ang = np.arccos(np.clip(cosang, -1.0, 1.0))
        parts += [np.where(good, nb - ang, np.nan), np.where(good, nb + ang, np.nan)]
    out = np.concatenate([np.ravel(x) for x in parts])
    out = out[np.isfinite(out)]
    return np.mod(out, TWO_PI)


def polygon_speed_candidates(
    vertices: FloatArray,
    normals: FloatArray,
    p0: FloatArray,
    rho: float,
    e_hat: FloatArray,
    T: float,
) -> FloatArray:
    """Candidate speeds (flat) for a polygon: the end point ``p0 + v T ê`` on a vertex circle
    or an offset edge line."""
    V = np.asarray(vertices, dtype=float)
    c = V - p0
    ec = c @ e_hat
    exc = c[:, 0] * e_hat[1] - c[:, 1] * e_hat[0]
    disc = rho * rho - exc * exc
    sq = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
    parts = [(ec - sq) / T, (ec + sq) / T]
    en = normals @ e_hat
    s0 = -(c * normals).sum(axis=1)
    for off in (-rho, 0.0, rho):
        with np.errstate(divide="ignore", invalid="ignore"):
            parts.append(np.where(en != 0.0, (off - s0) / (T * en), np.nan))
    out = np.concatenate(parts)
    return out[np.isfinite(out)]


def scene_cv_rows(scene: Scene) -> tuple[NDArray[np.int64], FloatArray, FloatArray, FloatArray]:
    """The constant-velocity point hazards of a scene: (hazard index, p, w, R)."""
    parts = []
    for grp in scene.groups:
        if grp.k != 1:
            continue
        cv = np.flatnonzero(~np.any(grp.acc[:, 0, :] != 0.0, axis=1))
        if cv.size:
            parts.append((grp.index[cv], scene.p0 - grp.q[cv, 0], grp.w[cv, 0], grp.R[cv]))
    if not parts:
        return np.empty(0, dtype=np.int64), np.empty((0, 2)), np.empty((0, 2)), np.empty(0)
    return tuple(np.concatenate([p[i] for p in parts]) for i in range(4))  # type: ignore[return-value]


# --------------------------------------------------------------------------- polygons, O(E)
def _rect_planes(
    vertices: FloatArray, rho: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Each edge's strip as four half-planes ``m·x < d`` (m: (E, 4, 2), d: (E, 4)), with the
    edges' start points, unit tangents and lengths."""
    A = np.asarray(vertices, dtype=float)
    B = np.roll(A, -1, axis=0)
    t = B - A
    L = np.hypot(t[:, 0], t[:, 1])
    t = t / L[:, None]
    n = np.stack([t[:, 1], -t[:, 0]], axis=1)
    an, at = (A * n).sum(axis=1), (A * t).sum(axis=1)
    m = np.stack([n, -n, -t, t], axis=1)
    d = np.stack([an + rho, rho - an, -at, at + L], axis=1)
    return m, d, A, t, L


def _segment_hits(
    m: FloatArray, d: FloatArray, p0: FloatArray, u: FloatArray, ell: float
) -> tuple[FloatArray, FloatArray]:
    """Cyrus-Beck: the parameter range ``(λ_in, λ_out)`` of ``p0 + λ u`` inside the open
    intersection of the half-planes ``m·x < d`` (rows), for ``λ`` in ``[0, ell]``; empty where
    ``λ_in >= λ_out``. ``m`` (n, k, 2), ``d`` (n, k), ``u`` (n, 2)."""
    num = d - (m * p0).sum(axis=2)  # m·(p0 + λu) < d  <=>  λ (m·u) < num
    den = (m * u[:, None, :]).sum(axis=2)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = num / den
    lo = np.where(den < 0.0, r, -np.inf).max(axis=1)
    hi = np.where(den > 0.0, r, np.inf).min(axis=1)
    never = ((den == 0.0) & (num <= 0.0)).any(axis=1)  # parallel, outside
    lo = np.maximum(lo, 0.0)
    hi = np.where(never, -np.inf, np.minimum(hi, ell))
    return lo, hi


def _pieces(candidates: FloatArray, lo: float, hi: float, hit: Any) -> list[tuple[float, float]]:
    """The conflict pieces of rows of candidates (n, k; NaN padded): sorted within
    ``(lo, hi)``, each piece between consecutive ones classified at its midpoint by
    ``hit(rows, x) -> bool``; merged."""
    n, k = candidates.shape
    c = np.where(np.isfinite(candidates) & (candidates > lo) & (candidates < hi), candidates, hi)
    c.sort(axis=1)
    Bd = np.concatenate([np.full((n, 1), lo), c, np.full((n, 1), hi)], axis=1)
    mids = 0.5 * (Bd[:, :-1] + Bd[:, 1:])
    rows = np.repeat(np.arange(n), k + 1)
    yes = np.asarray(hit(rows, mids.ravel()), dtype=bool).reshape(n, k + 1)
    yes &= Bd[:, 1:] > Bd[:, :-1]
    r, j = np.nonzero(yes)
    return _merge(list(zip(Bd[r, j].tolist(), Bd[r, j + 1].tolist(), strict=True)))


def _merge(spans: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Overlapping or touching spans merged, sorted (:func:`~ptcot_opt.hazards.merge_intervals`)."""
    return list(merge_intervals(spans))


def polygon_track_pieces(
    vertices: FloatArray, p0: FloatArray, rho: float, ell: float, lo: float, hi: float,
    starts_within: bool,
) -> list[tuple[float, float]]:  # fmt: skip
    """The compass tracks in ``[lo, hi]`` whose straight path of length ``ell`` from ``p0``
    comes within ``rho`` of the polygon (or enters it): the union of its primitives' sets (the
    module doc). ``starts_within``: ``p0`` itself is inside or within ``rho`` (every track)."""
    if starts_within:
        return [(lo, hi)]
    m, d, A, t, L = _rect_planes(vertices, rho)
    E = A.shape[0]
    c = A - p0
    dist = np.hypot(c[:, 0], c[:, 1])
    # vertex discs: tangents from p0, and the end circle against the disc
    ok = dist > rho
    base = np.arctan2(c[:, 0], c[:, 1])
    half = np.arcsin(np.clip(rho / np.where(ok, dist, 1.0), 0.0, 1.0))
    vc = np.concatenate(
        [
            np.where(ok, base - half, np.nan)[:, None],
            np.where(ok, base + half, np.nan)[:, None],
            _circle_circle_angles(c, np.full(E, rho), ell),
        ],
        axis=1,
    )

    def disc_hit(rows: NDArray[np.int64], x: FloatArray) -> NDArray[np.bool_]:
        u = np.stack([np.sin(x), np.cos(x)], axis=1)
        cr = c[rows]
        lam = np.clip((cr * u).sum(axis=1), 0.0, ell)
        e = cr - lam[:, None] * u
        return np.hypot(e[:, 0], e[:, 1]) < rho

    # edge strips: the lines through their corners, and the end circle against their sides
    n = np.stack([t[:, 1], -t[:, 0]], axis=1)
    corners = np.stack([A + rho * n, A - rho * n, A + L[:, None] * t + rho * n,
                        A + L[:, None] * t - rho * n], axis=1) - p0  # fmt: skip
    rc = [np.arctan2(corners[..., 0], corners[..., 1])]
    for axis_v, offs in ((n, (rho, -rho)), (t, (0.0, None))):
        s0 = -(c * axis_v).sum(axis=1)  # (p0 - A)·axis
        ab = np.arctan2(axis_v[:, 0], axis_v[:, 1])
        for off in offs:
            level = L if off is None else np.full(E, off)
            cosang = (level - s0) / ell
            good = np.abs(cosang) <= 1.0
            ang = np.arccos(np.clip(cosang, -1.0, 1.0))
            rc += [
                np.where(good, ab - ang, np.nan)[:, None],
                np.where(good, ab + ang, np.nan)[:, None],
            ]
    rect_c = np.concatenate(rc, axis=1)

    def rect_hit(rows: NDArray[np.int64], x: FloatArray) -> NDArray[np.bool_]:
        u = np.stack([np.sin(x), np.cos(x)], axis=1)
        a, b = _segment_hits(m[rows], d[rows], p0, u, ell)
        return a < b

    two_pi = 2.0 * np.pi
    spans = _pieces(_wrap(vc, lo, two_pi), lo, hi, disc_hit)
    spans += _pieces(_wrap(rect_c, lo, two_pi), lo, hi, rect_hit)
    return _merge(spans)


def _wrap(angles: FloatArray, lo: float, period: float) -> FloatArray:
    """Angles brought into ``[lo, lo + period)``."""
    return lo + np.mod(angles - lo, period)


def polygon_speed_pieces(
    vertices: FloatArray, p0: FloatArray, rho: float, e_hat: FloatArray, T: float,
    lo: float, hi: float, starts_within: bool,
) -> list[tuple[float, float]]:  # fmt: skip
    """The speeds in ``[lo, hi]`` whose straight path ``p0 + v τ ê``, ``τ`` in ``[0, T]``,
    comes within ``rho`` of the polygon: ``(v*, hi]`` with ``v* T`` the nearest entry of the
    ray into a primitive (every speed when ``starts_within``)."""
    if starts_within:
        return [(lo, hi)]
    m, d, A, _, _ = _rect_planes(vertices, rho)
    c = A - p0
    ec = c @ e_hat
    exc = c[:, 0] * e_hat[1] - c[:, 1] * e_hat[0]
    disc = rho * rho - exc * exc
    sq = np.sqrt(np.where(disc > 0.0, disc, 0.0))
    d_in = np.where((disc > 0.0) & (ec + sq > 0.0), np.maximum(ec - sq, 0.0), np.inf)
    u = np.broadcast_to(e_hat, (A.shape[0], 2))
    a, b = _segment_hits(m, d, p0, u, np.inf)
    r_in = np.where(a < b, a, np.inf)
    first = float(min(d_in.min(initial=np.inf), r_in.min(initial=np.inf)))
    v_star = first / T
    if not np.isfinite(v_star) or v_star >= hi:
        return []
    return [(max(lo, v_star), hi)]
