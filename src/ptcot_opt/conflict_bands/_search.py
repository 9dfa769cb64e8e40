"""The certified sign search: where a Lipschitz function of one parameter is negative.

For each hazard ``h`` the bands need the set ``{x in [lo, hi] : g_h(x) < 0}``, where ``g_h`` is
the exact minimum clearance over the look-ahead when the own aircraft flies candidate ``x``
(``formulations/bands.md``). ``g_h`` is continuous and ``L_h``-Lipschitz in ``x``. The search
keeps cells ``[xa, xb]`` with exact values at both ends; each round, every cell is

* **certified** when its ends have the same sign and ``|g(xa)| + |g(xb)| > L (xb - xa)``: ``g``
  has no zero inside (it cannot reach 0 from both ends within its slope bound), so the cell is
  wholly clear or wholly in conflict;
* a **bracket** when its ends have different signs: it holds an edge. It is cut at its secant
  point ``c`` guarded on both sides (``c ± w/64``) and at its midpoint, so that it shrinks
  at least by half each round and by 32 times when the secant is good, until it is narrower
  than ``tol`` (relative): its midpoint is then the edge;
* otherwise **cut** at points placed so that each piece is likely certified next round:
  geometrically from its smaller end, with the slope estimated between its ends. A cell
  narrower than ``h_min`` is not cut further: ``h_min`` is the search's resolution (a band
  narrower than it, next to an edge, could be missed there); such *slivers* are counted.

Every evaluation is exact (the window solver's vector form), so the only approximations are
the edge tolerance ``tol`` and the resolution ``h_min``, both far below the bands' stated
accuracy of 1e-6 degree or 1e-6 m/s.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._types import FloatArray, IntArray

Evaluate = Callable[[IntArray, FloatArray], FloatArray]
"""``evaluate(hazard, x) -> g``: the exact clearance of each (hazard, candidate) pair."""

_MAX_SPLIT = 512  # new points per same-sign cell and round
_GUARD = 1.0 / 64.0  # the secant's guards, as a fraction of the bracket


@dataclass(frozen=True, slots=True)
class SearchResult:
    """Per hazard, the sorted pieces ``(lo, hi, conflict)`` that tile ``[lo, hi]``, merged;
    ``evaluations`` of ``g``, ``rounds``, and ``slivers``: same-sign cells left uncertified
    because they are narrower than the resolution (or because the round cap was reached)."""

    pieces: tuple[tuple[tuple[float, float, bool], ...], ...]
    evaluations: int
    rounds: int
    slivers: int
    cut: str = ""  # what ended the search early: "evaluations", "rounds", "clock", or ""


def _split_points(
    xa: FloatArray, xb: FloatArray, ga: FloatArray, gb: FloatArray, Lh: FloatArray, h_min: float
) -> tuple[IntArray, FloatArray]:
    """New points inside uncertified same-sign cells: ``(cell index, x)``.

    From the smaller end ``x_s`` (``|g| = s``) with the slope ``k`` estimated between the ends,
    the clearance grows like ``s + k d``; a piece whose distances to the virtual zero
    ``x_s - s / k`` grow by less than ``(L + k) / (L - k)`` is certified, so the points are
    spaced geometrically by a little less than that. Without a slope they are evenly spaced
    by ``2 s / L``. Every cell gets at least its midpoint.
    """
    A, B = np.abs(ga), np.abs(gb)
    width = xb - xa
    small = np.minimum(A, B)
    from_a = A <= B
    k = np.minimum((np.maximum(A, B) - small) / np.maximum(width, 1e-300), 0.9 * Lh)
    first = np.maximum(1.8 * small / (Lh - k), h_min)
    geo = k > 1e-9 * Lh
    a0 = np.where(geo, small / np.where(geo, k, 1.0), 0.0)
    ratio = np.where(geo, 1.0 + 1.6 * k / (Lh - k), 2.0)
    base = a0 + first
    # points d_j = base ratio^j - a0 (geometric) or (j + 1) step (flat), j = 0, 1, ...
    n_geo = np.ceil(np.log(np.maximum((a0 + width) / base, 1.0)) / np.log(ratio))
    step = np.maximum(first, width / _MAX_SPLIT)
    n_flat = np.ceil(width / step)
    count = np.clip(np.where(geo, n_geo, n_flat), 1, _MAX_SPLIT).astype(np.int64)
    ci = np.repeat(np.arange(xa.size, dtype=np.int64), count)
    j = np.arange(ci.size) - np.repeat(np.cumsum(count) - count, count)
    d = np.where(geo[ci], base[ci] * ratio[ci] ** j - a0[ci], (j + 1) * step[ci])
    x = np.where(from_a[ci], xa[ci] + d, xb[ci] - d)
    margin = 0.5 * h_min
    inside = (x > xa[ci] + margin) & (x < xb[ci] - margin)
    ci, x = ci[inside], x[inside]
    have = np.zeros(xa.size, dtype=bool)
    have[ci] = True
    miss = np.flatnonzero(~have)
    if miss.size:
        ci = np.concatenate([ci, miss])
        x = np.concatenate([x, 0.5 * (xa[miss] + xb[miss])])
    return ci, x


def _bracket_points(
    xa: FloatArray, xb: FloatArray, ga: FloatArray, gb: FloatArray
) -> tuple[IntArray, FloatArray]:
    """The guarded secant points and the midpoint of each bracket: ``(cell index, x)``."""
    w = xb - xa
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        c = xa - ga * w / (gb - ga)
    mid = 0.5 * (xa + xb)
    c = np.where(np.isfinite(c), c, mid)
    g = _GUARD * w
    pts = np.stack([c - g, c + g, mid], axis=1)
    ci = np.repeat(np.arange(xa.size, dtype=np.int64), 3)
    x = pts.ravel()
    inside = (x > xa[ci]) & (x < xb[ci])
    return ci[inside], x[inside]


def search(
    evaluate: Evaluate,
    n_hazards: int,
    lo: float,
    hi: float,
    L: FloatArray,
    slack: FloatArray,
    *,
    n0: int,
    h_min: float,
    tol: float,
    max_rounds: int = 200,
    expired: Callable[[], bool] | None = None,
    max_evaluations: int | None = None,
) -> SearchResult:
    """The negative set of every ``g_h`` on ``[lo, hi]`` (see the module doc).

    ``L`` and ``slack`` (per hazard) are the Lipschitz constant and the evaluation's absolute
    error bound; ``n0`` initial cells; ``h_min`` the resolution; ``tol`` the relative width at
    which a bracket's midpoint is its edge. ``expired`` (polled each round), ``max_rounds``
    or ``max_evaluations`` (a work budget: a round that would take the evaluations past it is
    not run) end the search early: the cells left are then decided by the signs of their ends
    (and counted as slivers; ``SearchResult.cut`` says which budget ended it).
    """
    H = n_hazards
    xs = np.linspace(lo, hi, n0 + 1)
    ch = np.repeat(np.arange(H, dtype=np.int64), xs.size)
    cx = np.tile(xs, H)
    cg = evaluate(ch, cx)
    evaluations = int(cg.size)
    pair = ch[:-1] == ch[1:]
    h, xa, xb, ga, gb = ch[:-1][pair], cx[:-1][pair], cx[1:][pair], cg[:-1][pair], cg[1:][pair]
    done: list[tuple[IntArray, FloatArray, FloatArray, NDArray[np.bool_]]] = []
    slivers = 0
    rounds = 0
    cut = ""
    tol_x = tol * max(1.0, abs(lo), abs(hi))
    while h.size:
        rounds += 1
        width = xb - xa
        na, nb = ga < 0.0, gb < 0.0
        br = na != nb
        Lh = L[h]
        cert = ~br & (np.abs(ga) + np.abs(gb) > Lh * width * (1.0 + 1e-9) + slack[h])
        tiny = ~br & ~cert & (width <= h_min)
        conv = br & (width <= tol_x)
        # the next round's points, and whether the work budget allows them
        bi = np.flatnonzero(br & ~conv)
        si = np.flatnonzero(~br & ~cert & ~tiny)
        b_cell, b_x = _bracket_points(xa[bi], xb[bi], ga[bi], gb[bi])
        s_cell, s_x = _split_points(xa[si], xb[si], ga[si], gb[si], Lh[si], h_min)
        over = max_evaluations is not None and evaluations + b_x.size + s_x.size > max_evaluations
        stop = rounds >= max_rounds or over or (expired is not None and expired())
        if stop:
            cut = cut or ("evaluations" if over else "rounds" if rounds >= max_rounds else "clock")
            tiny = ~br & ~cert
            conv = br
        slivers += int(np.count_nonzero(tiny))
        k = np.flatnonzero(cert | tiny)
        if k.size:
            done.append((h[k], xa[k], xb[k], na[k]))
        k = np.flatnonzero(conv)
        if k.size:
            mid = 0.5 * (xa[k] + xb[k])
            done.append((h[k], xa[k], mid, na[k]))
            done.append((h[k], mid, xb[k], nb[k]))
        if stop or (bi.size == 0 and si.size == 0):
            break
        parent = np.concatenate([bi[b_cell], si[s_cell]])
        px = np.concatenate([b_x, s_x])
        pg = evaluate(h[parent], px) if px.size else np.empty(0)
        evaluations += int(px.size)
        # children: each active cell's ends and new points, in order
        act = np.concatenate([bi, si])
        cell = np.concatenate([act, parent, act])
        xx = np.concatenate([xa[act], px, xb[act]])
        gg = np.concatenate([ga[act], pg, gb[act]])
        order = np.lexsort((xx, cell))
        cell, xx, gg = cell[order], xx[order], gg[order]
        nxt = cell[:-1] == cell[1:]
        h = h[cell[:-1][nxt]]
        xa, xb, ga, gb = xx[:-1][nxt], xx[1:][nxt], gg[:-1][nxt], gg[1:][nxt]
    # assemble per hazard: sort, then merge consecutive pieces of the same sign
    dh = np.concatenate([d[0] for d in done])
    dl = np.concatenate([d[1] for d in done])
    du = np.concatenate([d[2] for d in done])
    dn = np.concatenate([d[3] for d in done])
    order = np.lexsort((dl, dh))
    dh, dl, du, dn = dh[order], dl[order], du[order], dn[order]
    keep = du > dl
    dh, dl, du, dn = dh[keep], dl[keep], du[keep], dn[keep]
    start = np.ones(dh.size, dtype=bool)
    start[1:] = (dh[1:] != dh[:-1]) | (dn[1:] != dn[:-1])
    s0 = np.flatnonzero(start)
    s1 = np.concatenate([s0[1:], [dh.size]]) - 1
    out: list[list[tuple[float, float, bool]]] = [[] for _ in range(H)]
    for hz, a, b, n in zip(
        dh[s0].tolist(), dl[s0].tolist(), du[s1].tolist(), dn[s0].tolist(), strict=True
    ):
        out[hz].append((a, b, bool(n)))
    return SearchResult(tuple(tuple(o) for o in out), evaluations, rounds, slivers, cut)
