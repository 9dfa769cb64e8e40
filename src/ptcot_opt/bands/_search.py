"""The certified sign search: where a Lipschitz function of one parameter is negative.

For each hazard ``h`` the bands need the set ``{x in [lo, hi] : g_h(x) < 0}``, where ``g_h`` is
the exact minimum clearance over the look-ahead when the own aircraft flies candidate ``x``
(``formulations/bands.md``). ``g_h`` is continuous and ``L_h``-Lipschitz in ``x``. The search
keeps a set of cells ``[xa, xb]`` with exact values at both ends, and each round:

* a cell whose ends have the same sign and ``|g(xa)| + |g(xb)| > L (xb - xa)`` holds **no zero**
  (``g`` cannot reach 0 from both ends within its slope bound): it is certified, wholly clear or
  wholly in conflict;
* a cell whose ends have different signs (a *bracket*) holds an edge: it is cut at its Illinois
  (modified regula falsi) point, with a bisection every fourth generation, until it is narrower
  than ``tol`` (relative); the part cut off is a same-sign cell, certified like any other;
* a same-sign cell that is not certified is cut at points placed so that each piece is likely
  to be certified next round (geometrically from its smaller end, from the slope estimated
  between its ends); cells narrower than ``h_min`` are not cut further: they are the search's
  resolution (a band narrower than ``h_min`` next to an edge could be missed there), and they
  are counted.

Every evaluation is exact (the window solver's vector form), so the only approximations are
the edge tolerance ``tol`` and the resolution ``h_min``, both far below the bands' stated
accuracy of 1e-6 degree or 1e-6 m/s.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

Evaluate = Callable[[IntArray, FloatArray], FloatArray]
"""``evaluate(hazard, x) -> g``: the exact clearance of each (hazard, candidate) pair."""

_MAX_SPLIT = 512  # new points per same-sign cell and round


@dataclass(frozen=True, slots=True)
class SearchResult:
    """Per hazard, the sorted pieces ``(lo, hi, conflict)`` that tile ``[lo, hi]``, merged;
    ``evaluations`` of ``g``, ``rounds``, and ``slivers``: same-sign cells left uncertified
    because they are narrower than the resolution (or because the round cap was reached)."""

    pieces: tuple[tuple[tuple[float, float, bool], ...], ...]
    evaluations: int
    rounds: int
    slivers: int


@dataclass
class _Cells:
    h: IntArray
    xa: FloatArray
    xb: FloatArray
    ga: FloatArray
    gb: FloatArray
    wa: FloatArray  # Illinois-weighted values (brackets only)
    wb: FloatArray
    side: NDArray[np.int8]  # which end the last cut replaced: -1 a, +1 b, 0 none
    gen: NDArray[np.int8]

    @classmethod
    def empty(cls) -> _Cells:
        z = np.empty(0)
        return cls(
            np.empty(0, dtype=np.int64),
            z,
            z,
            z,
            z,
            z,
            z,
            np.empty(0, np.int8),
            np.empty(0, np.int8),
        )

    def take(self, k: NDArray[np.intp]) -> _Cells:
        return _Cells(*(getattr(self, f)[k] for f in _FIELDS))

    @staticmethod
    def cat(parts: list[_Cells]) -> _Cells:
        if not parts:
            return _Cells.empty()
        return _Cells(*(np.concatenate([getattr(c, f) for c in parts]) for f in _FIELDS))

    @property
    def size(self) -> int:
        return int(self.h.size)


_FIELDS = ("h", "xa", "xb", "ga", "gb", "wa", "wb", "side", "gen")


def _same_cells(
    h: IntArray, xa: FloatArray, xb: FloatArray, ga: FloatArray, gb: FloatArray
) -> _Cells:
    n = h.size
    return _Cells(
        h, xa, xb, ga, gb, ga.copy(), gb.copy(), np.zeros(n, np.int8), np.zeros(n, np.int8)
    )


def _split_points(c: _Cells, L: FloatArray, h_min: float) -> tuple[IntArray, FloatArray]:
    """New points inside each uncertified same-sign cell: ``(cell index, x)``.

    From the smaller end ``x_s`` (|g| = s) with the slope ``k`` estimated between the ends, the
    clearance grows like ``s + k d``; a piece ``[x_s + d_i, x_s + d_{i+1}]`` is certified when
    the distances to the virtual zero ``x_s - s / k`` grow by less than ``(L + k) / (L - k)``
    per piece. Without a slope the points are evenly spaced by ``2 s / L``. At least the
    midpoint is always new.
    """
    A, B = np.abs(c.ga), np.abs(c.gb)
    width = c.xb - c.xa
    Lh = L[c.h]
    small = np.minimum(A, B)
    from_a = A <= B
    k = np.clip((np.maximum(A, B) - small) / np.maximum(width, 1e-300), 0.0, 0.9 * Lh)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        alpha0 = np.where(k > 0.0, small / k, np.inf)  # distance of x_s to the virtual zero
        ratio = 1.0 + 0.8 * (2.0 * k / (Lh - k))
        first = np.maximum(0.9 * 2.0 * small / (Lh - k), h_min)
    geometric = np.isfinite(alpha0) & (ratio > 1.0 + 1e-12)
    cells: list[IntArray] = []
    points: list[FloatArray] = []
    for idx in np.flatnonzero(geometric):
        a0 = max(float(alpha0[idx]), 0.0)
        d1 = float(first[idx])
        w = float(width[idx])
        # distances from x_s: d_1 = first step, then (a0 + d) grows by `ratio`
        base = a0 + d1
        n = int(
            min(_MAX_SPLIT, np.ceil(np.log(max((a0 + w) / base, 1.0)) / np.log(ratio[idx])) + 1)
        )
        d = np.concatenate([[d1], base * ratio[idx] ** np.arange(1, n) - a0])
        d = d[(d > 0.0) & (d < w)]
        cells.append(np.full(d.size, idx, dtype=np.int64))
        points.append(d)
    flat = np.flatnonzero(~geometric)
    if flat.size:
        step = np.maximum(first[flat], width[flat] / _MAX_SPLIT)
        count = np.minimum(np.ceil(width[flat] / step).astype(np.int64), _MAX_SPLIT)
        rep = np.repeat(flat, np.maximum(count - 1, 0))
        if rep.size:
            off = np.arange(rep.size) - np.repeat(np.cumsum(count - 1) - (count - 1), count - 1)
            cells.append(rep.astype(np.int64))
            points.append((off + 1) * np.repeat(width[flat] / count, count - 1))
    ci = np.concatenate(cells) if cells else np.empty(0, dtype=np.int64)
    d = np.concatenate(points) if points else np.empty(0)
    # measured from the smaller end; at least a midpoint in every cell
    x = np.where(from_a[ci], c.xa[ci] + d, c.xb[ci] - d)
    # keep points clear of the cell's ends (by half the resolution), then make sure every
    # cell gets at least its midpoint
    margin = 0.5 * h_min
    inside = (x > c.xa[ci] + margin) & (x < c.xb[ci] - margin)
    ci, x = ci[inside], x[inside]
    have = np.zeros(c.size, dtype=bool)
    have[ci] = True
    miss = np.flatnonzero(~have)
    ci = np.concatenate([ci, miss])
    x = np.concatenate([x, 0.5 * (c.xa[miss] + c.xb[miss])])
    return ci, x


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
    max_rounds: int = 400,
    expired: Callable[[], bool] | None = None,
    grid: FloatArray | None = None,
) -> SearchResult:
    """The negative set of every ``g_h`` on ``[lo, hi]`` (see the module doc).

    ``L`` and ``slack`` (per hazard) are the Lipschitz constant and the evaluation's absolute
    error bound; ``n0`` initial cells (or an explicit ``grid`` of points); ``h_min`` the
    resolution; ``tol`` the relative width at which a bracket's midpoint is its edge.
    """
    xs = np.linspace(lo, hi, n0 + 1) if grid is None else np.asarray(grid, dtype=float)
    H = n_hazards
    hh = np.repeat(np.arange(H, dtype=np.int64), xs.size)
    gx = np.tile(xs, H)
    gv = evaluate(hh, gx)
    evaluations = int(gv.size)
    G = gv.reshape(H, xs.size)
    cells = _same_cells(
        np.repeat(np.arange(H, dtype=np.int64), xs.size - 1),
        np.tile(xs[:-1], H),
        np.tile(xs[1:], H),
        G[:, :-1].ravel(),
        G[:, 1:].ravel(),
    )
    done: list[tuple[IntArray, FloatArray, FloatArray, NDArray[np.bool_]]] = []
    slivers = 0
    rounds = 0
    scale_x = max(1.0, abs(lo), abs(hi))
    while cells.size:
        rounds += 1
        width = cells.xb - cells.xa
        na, nb = cells.ga < 0.0, cells.gb < 0.0
        br = na != nb
        absum = np.abs(cells.ga) + np.abs(cells.gb)
        Lh = L[cells.h]
        cert = ~br & (absum > Lh * width * (1.0 + 1e-9) + slack[cells.h])
        tiny = ~br & ~cert & (width <= h_min)
        conv = br & (width <= tol * scale_x)
        last = rounds >= max_rounds or (expired is not None and expired())
        if last:  # give up: every remaining cell by the sign of its ends
            tiny = tiny | (~br & ~cert)
            conv = conv | br
        keep = cert | tiny
        slivers += int(np.count_nonzero(tiny))
        if np.any(keep):
            k = np.flatnonzero(keep)
            done.append((cells.h[k], cells.xa[k], cells.xb[k], na[k]))
        if np.any(conv):
            k = np.flatnonzero(conv)
            mid = 0.5 * (cells.xa[k] + cells.xb[k])
            done.append((cells.h[k], cells.xa[k], mid, na[k]))
            done.append((cells.h[k], mid, cells.xb[k], nb[k]))
        if last:
            break
        b_idx = np.flatnonzero(br & ~conv)
        s_idx = np.flatnonzero(~br & ~cert & ~tiny)
        brk = cells.take(b_idx)
        same = cells.take(s_idx)
        # brackets: Illinois point, a bisection every fourth generation
        wb_ = brk.xb - brk.xa
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            c = brk.xa - brk.wa * wb_ / (brk.wb - brk.wa)
        bad = ~np.isfinite(c) | (c <= brk.xa) | (c >= brk.xb) | (brk.gen % 4 == 3)
        c = np.where(bad, 0.5 * (brk.xa + brk.xb), c)
        si, sx = _split_points(same, L, h_min)
        hx = np.concatenate([brk.h, same.h[si]])
        px = np.concatenate([c, sx])
        gnew = evaluate(hx, px) if hx.size else np.empty(0)
        evaluations += int(gnew.size)
        gc, gs = gnew[: brk.size], gnew[brk.size :]
        # children of the brackets
        root_right = (gc < 0.0) == (brk.ga < 0.0)  # the edge lies in [c, xb]
        nb_new = _Cells(
            brk.h,
            np.where(root_right, c, brk.xa),
            np.where(root_right, brk.xb, c),
            np.where(root_right, gc, brk.ga),
            np.where(root_right, brk.gb, gc),
            np.where(root_right, gc, np.where(brk.side == 1, 0.5 * brk.wa, brk.wa)),
            np.where(root_right, np.where(brk.side == -1, 0.5 * brk.wb, brk.wb), gc),
            np.where(root_right, -1, 1).astype(np.int8),
            (brk.gen + 1).astype(np.int8),
        )
        off = _same_cells(
            brk.h,
            np.where(root_right, brk.xa, c),
            np.where(root_right, c, brk.xb),
            np.where(root_right, brk.ga, gc),
            np.where(root_right, gc, brk.gb),
        )
        # children of the split same-sign cells: each cell's ends and new points, in order
        parts = [nb_new, off]
        if same.size:
            ar = np.arange(same.size)
            cell = np.concatenate([ar, si, ar])
            xx = np.concatenate([same.xa, sx, same.xb])
            gg = np.concatenate([same.ga, gs, same.gb])
            order = np.lexsort((xx, cell))
            cell, xx, gg = cell[order], xx[order], gg[order]
            pair = cell[:-1] == cell[1:]  # consecutive boundaries of the same cell
            parts.append(
                _same_cells(same.h[cell[:-1][pair]], xx[:-1][pair], xx[1:][pair],
                            gg[:-1][pair], gg[1:][pair])
            )  # fmt: skip
        cells = _Cells.cat(parts)
    # assemble per hazard
    if done:
        dh = np.concatenate([d[0] for d in done])
        dl = np.concatenate([d[1] for d in done])
        du = np.concatenate([d[2] for d in done])
        dn = np.concatenate([d[3] for d in done])
    else:  # pragma: no cover - the grid always makes cells
        dh, dl, du, dn = (np.empty(0),) * 4
    order = np.lexsort((dl, dh))
    dh, dl, du, dn = dh[order], dl[order], du[order], dn[order]
    out: list[tuple[tuple[float, float, bool], ...]] = []
    for h in range(H):
        sel = np.flatnonzero(dh == h)
        merged: list[list[float | bool]] = []
        for a, b, n in zip(dl[sel], du[sel], dn[sel], strict=True):
            if b <= a:
                continue
            if merged and merged[-1][2] == bool(n):
                merged[-1][1] = float(b)
            else:
                merged.append([float(a), float(b), bool(n)])
        out.append(tuple((float(a), float(b), bool(n)) for a, b, n in merged))
    return SearchResult(tuple(out), evaluations, rounds, slivers)
