"""Polygon zones for the optimisers: convex pieces and separating directions.

The distance from a point to a polygon is the smallest distance to any of the convex pieces
that make it up (the polygon is their union), so "at least ρ from the polygon" is "at least ρ
from every piece". A point is at least ρ from a convex piece ``P`` (vertices ``v_j``) iff a
unit direction ``n`` exists with ``n·(p - v_j) >= ρ`` for every vertex (a separating line: the
supporting line of ``P`` with normal ``n``, moved ρ towards ``p``); that is the smooth
constraint the NLPs impose per piece and sample, with the direction's angle a decision
variable (``formulations/nlp-heading.md``, "Zones"). A non-convex polygon is cut into convex
pieces by ear clipping followed by the removal of inessential diagonals (Hertel and Mehlhorn,
1983), at most four times the minimum number of pieces.

>>> pieces = convex_pieces([(0, 0), (3, 0), (3, 3), (2, 3), (2, 1), (1, 1), (1, 3), (0, 3)])
>>> len(pieces), sorted(len(p) for p in pieces)
(3, [4, 4, 4])
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..._types import FloatArray

__all__ = ["convex_pieces", "separation"]


def _cross(o: FloatArray, a: FloatArray, b: FloatArray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _convex(V: FloatArray, idx: Sequence[int], tol: float) -> bool:
    n = len(idx)
    return all(_cross(V[idx[i - 1]], V[idx[i]], V[idx[(i + 1) % n]]) >= -tol for i in range(n))


def _inside_triangle(p: FloatArray, a: FloatArray, b: FloatArray, c: FloatArray) -> bool:
    return _cross(a, b, p) >= 0.0 and _cross(b, c, p) >= 0.0 and _cross(c, a, p) >= 0.0


def _triangulate(V: FloatArray, tol: float) -> list[list[int]]:
    """Ear clipping of a simple counter-clockwise polygon: index triples."""
    idx = list(range(len(V)))
    tris: list[list[int]] = []
    guard = 0
    while len(idx) > 3 and guard < 10 * len(V) ** 2:
        guard += 1
        n = len(idx)
        for i in range(n):
            a, b, c = idx[i - 1], idx[i], idx[(i + 1) % n]
            if _cross(V[a], V[b], V[c]) <= tol:
                continue  # reflex or flat: not an ear
            others = (j for j in idx if j not in (a, b, c))
            if any(_inside_triangle(V[j], V[a], V[b], V[c]) for j in others):
                continue
            tris.append([a, b, c])
            del idx[i]
            break
        else:  # pragma: no cover - only for degenerate input (validated polygons are simple)
            break
    tris.append(idx)
    return tris


def convex_pieces(vertices: ArrayLike) -> list[FloatArray]:
    """Convex pieces (counter-clockwise vertex arrays) whose union is the simple polygon
    ``vertices`` (counter-clockwise, as :class:`~ptcot_opt.hazards.Zone` stores them)."""
    V = np.asarray(vertices, dtype=float)
    scale = float(np.abs(V - V.mean(axis=0)).max()) or 1.0
    tol = 1e-12 * scale * scale
    if _convex(V, range(len(V)), tol):
        return [V.copy()]
    pieces = _triangulate(V, tol)
    merged = True
    while merged:  # Hertel-Mehlhorn: drop a diagonal whenever the union stays convex
        merged = False
        for i in range(len(pieces)):
            for j in range(i + 1, len(pieces)):
                P, Q = pieces[i], pieces[j]
                for k in range(len(P)):
                    a, b = P[k], P[(k + 1) % len(P)]
                    if a in Q and Q[(Q.index(a) - 1) % len(Q)] == b:  # Q has the edge b -> a
                        Pr = P[k + 1 :] + P[: k + 1]  # b, ..., a
                        qa = Q.index(a)
                        Qr = Q[qa:] + Q[:qa]  # a, ..., b
                        cand = Pr + Qr[1:-1]
                        if _convex(V, cand, tol):
                            pieces[i] = cand
                            del pieces[j]
                            merged = True
                        break
                if merged:
                    break
            if merged:
                break
    return [V[p] for p in pieces]


def separation(piece: FloatArray, points: FloatArray) -> tuple[FloatArray, FloatArray]:
    """For each point: ``(signed distance to the convex piece, unit separating direction)``.

    Outside, the direction points from the nearest point of the piece to the point; inside
    (negative distance), it is the outward normal of the nearest edge, the direction of least
    penetration. ``points`` is ``(m, 2)``; returns ``(m,)`` and ``(m, 2)``.
    """
    V = np.asarray(piece, dtype=float)
    B = np.roll(V, -1, axis=0)
    d = B - V
    length = np.hypot(d[:, 0], d[:, 1])
    t = d / length[:, None]
    normal = np.stack([t[:, 1], -t[:, 0]], axis=1)  # outward for counter-clockwise pieces
    x = np.asarray(points, dtype=float)
    rx = x[:, None, 0] - V[:, 0]
    ry = x[:, None, 1] - V[:, 1]
    line = rx * normal[:, 0] + ry * normal[:, 1]  # signed distance to each edge's line
    w = np.clip(rx * t[:, 0] + ry * t[:, 1], 0.0, length)
    ex, ey = rx - w * t[:, 0], ry - w * t[:, 1]
    dist = np.hypot(ex, ey)
    k = np.argmin(dist, axis=1)
    rows = np.arange(x.shape[0])
    inside = np.all(line <= 0.0, axis=1)
    near = dist[rows, k]
    with np.errstate(divide="ignore", invalid="ignore"):
        out_dir = np.stack([ex[rows, k], ey[rows, k]], axis=1) / near[:, None]
    kin = np.argmax(line, axis=1)
    in_dir = normal[kin]
    direction = np.where(inside[:, None] | ~np.isfinite(out_dir), in_dir, out_dir)
    signed = np.where(inside, line[rows, kin], near)
    return signed, direction
