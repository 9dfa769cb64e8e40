"""Vectorised detection: many independent pairs, and all pairs of a traffic picture."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _validation as val
from ..exceptions import ScenarioError
from ._core import solve_windows

__all__ = ["AllPairsConflicts", "BatchConflicts", "detect_all", "detect_batch"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True, slots=True)
class BatchConflicts:
    """Per-pair results of :func:`detect_batch` (arrays of length n).

    ``t_in``/``t_out`` bound the first conflict interval in ``[0, horizon]`` (NaN when there is
    none); ``n_intervals`` counts them (0-2: with acceleration there can be two).
    """

    conflict: NDArray[np.bool_]
    t_in: FloatArray
    t_out: FloatArray
    n_intervals: IntArray
    min_separation: FloatArray
    t_min_separation: FloatArray

    def __len__(self) -> int:
        return int(self.conflict.size)


def _pairs_array(x: Any, field: str, n: int | None) -> FloatArray:
    arr = val.array(x, field, (n, 2))
    return arr


def _radius_array(r: Any, field: str, n: int) -> FloatArray:
    arr = np.asarray(r, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    arr = val.array(arr, field, (n,))
    if np.any(arr <= 0.0):
        bad = int(np.flatnonzero(arr <= 0.0)[0])
        raise ScenarioError(f"{field}: must be > 0, got {arr[bad]} at index {bad}")
    return arr


def _horizon_array(h: Any, n: int) -> FloatArray:
    arr = np.asarray(h, dtype=float)
    if arr.ndim == 0:
        return np.full(n, val.horizon(float(arr)))
    arr = val.array(arr, "horizon", (n,))
    if np.any(arr <= 0.0):
        raise ScenarioError("horizon: must be > 0 for every pair")
    return arr


def detect_batch(
    pa: ArrayLike,
    va: ArrayLike,
    pb: ArrayLike,
    vb: ArrayLike,
    ra: ArrayLike,
    rb: ArrayLike,
    horizon: ArrayLike,
    aa: ArrayLike | None = None,
    ab: ArrayLike | None = None,
) -> BatchConflicts:
    """Exact PTCOT test for ``n`` independent pairs at once.

    Positions, velocities and accelerations are (n, 2) arrays in SI units; radii and horizon
    are scalars or (n,) arrays. Constant-velocity pairs use the closed form; accelerating pairs
    the vectorised quartic (see :mod:`ptcot_opt.detection._core`). The answers equal
    :func:`~ptcot_opt.detect` pair by pair.
    """
    PA = _pairs_array(pa, "pa", None)
    n = PA.shape[0]
    VA = _pairs_array(va, "va", n)
    PB = _pairs_array(pb, "pb", n)
    VB = _pairs_array(vb, "vb", n)
    A = np.zeros((n, 2)) if aa is None else _pairs_array(aa, "aa", n)
    B = np.zeros((n, 2)) if ab is None else _pairs_array(ab, "ab", n)
    R = _radius_array(ra, "ra", n) + _radius_array(rb, "rb", n)
    H = _horizon_array(horizon, n)
    sol = solve_windows(PA - PB, VA - VB, A - B, R, H)
    return BatchConflicts(
        conflict=sol.n > 0,
        t_in=sol.t_in[:, 0].copy(),
        t_out=sol.t_out[:, 0].copy(),
        n_intervals=sol.n,
        min_separation=sol.dmin,
        t_min_separation=sol.tmin,
    )


@dataclass(frozen=True, slots=True)
class AllPairsConflicts:
    """The conflicting unordered pairs ``(i, j)``, ``i < j``, of :func:`detect_all`.

    Sorted by ``(i, j)``. ``t_in``/``t_out`` bound each pair's first conflict interval.
    ``candidates`` is how many pairs survived the broad phase (a diagnostic).
    """

    i: IntArray
    j: IntArray
    t_in: FloatArray
    t_out: FloatArray
    n_intervals: IntArray
    min_separation: FloatArray
    t_min_separation: FloatArray
    n_aircraft: int
    candidates: int

    def __len__(self) -> int:
        return int(self.i.size)

    @property
    def pairs(self) -> set[tuple[int, int]]:
        return set(zip(self.i.tolist(), self.j.tolist(), strict=True))


def _swept_bounds(
    p: FloatArray, v: FloatArray, a: FloatArray, H: float
) -> tuple[FloatArray, FloatArray]:
    """Axis-aligned bounds of each aircraft's position over [0, H] (per axis, exact)."""
    end = p + v * H + 0.5 * a * H * H
    lo = np.minimum(p, end)
    hi = np.maximum(p, end)
    with np.errstate(divide="ignore", invalid="ignore"):
        ts = np.where(a != 0.0, -v / a, -1.0)
    inside = (ts > 0.0) & (ts < H)
    if np.any(inside):
        ext = p + v * ts + 0.5 * a * ts * ts
        lo = np.where(inside, np.minimum(lo, ext), lo)
        hi = np.where(inside, np.maximum(hi, ext), hi)
    return lo, hi


def detect_all(
    positions: ArrayLike,
    velocities: ArrayLike,
    radii: ArrayLike,
    horizon: float,
    accelerations: ArrayLike | None = None,
    *,
    chunk: int = 1 << 19,
) -> AllPairsConflicts:
    """All conflicting unordered pairs among ``n`` aircraft within ``horizon`` seconds.

    Broad phase: each aircraft's swept bounding box over the horizon, inflated by its radius;
    a sort-and-sweep on x finds the pairs whose boxes overlap in x, then y is checked. Narrow
    phase: the exact PTCOT test (closed form or quartic) on the surviving pairs. Pairs are
    generated and tested ``chunk`` at a time, so memory stays O(n + chunk), never O(n²).
    """
    P = val.array(positions, "positions", (None, 2))
    n = P.shape[0]
    V = val.array(velocities, "velocities", (n, 2))
    A = (
        np.zeros((n, 2))
        if accelerations is None
        else val.array(accelerations, "accelerations", (n, 2))
    )
    r = _radius_array(radii, "radii", n)
    H = val.horizon(horizon)
    if chunk < 1:
        raise ScenarioError(f"chunk: must be >= 1, got {chunk}")

    lo, hi = _swept_bounds(P, V, A, H)
    lo -= r[:, None]
    hi += r[:, None]
    order = np.argsort(lo[:, 0], kind="stable")
    xlo, xhi = lo[order, 0], hi[order, 0]
    ylo, yhi = lo[order, 1], hi[order, 1]
    Ps, Vs, As, rs = P[order], V[order], A[order], r[order]
    end = np.searchsorted(xlo, xhi, side="right")
    counts = np.maximum(end - np.arange(n) - 1, 0)
    cum = np.concatenate([[0], np.cumsum(counts)])

    out_i: list[IntArray] = []
    out_j: list[IntArray] = []
    out_vals: list[tuple[np.ndarray, ...]] = []
    n_cand = 0
    start = 0
    while start < n:
        stop = int(np.searchsorted(cum, cum[start] + chunk, side="right")) - 1
        stop = max(stop, start + 1)
        stop = min(stop, n)
        c = counts[start:stop]
        total = int(c.sum())
        if total:
            ii = np.repeat(np.arange(start, stop), c)
            offs = np.arange(total) - np.repeat(cum[start:stop] - cum[start], c)
            kk = ii + 1 + offs
            keep = (ylo[kk] <= yhi[ii]) & (ylo[ii] <= yhi[kk])
            ii, kk = ii[keep], kk[keep]
            n_cand += ii.size
            if ii.size:
                sol = solve_windows(
                    Ps[ii] - Ps[kk],
                    Vs[ii] - Vs[kk],
                    As[ii] - As[kk],
                    rs[ii] + rs[kk],
                    np.full(ii.size, H),
                )
                hit = sol.n > 0
                if np.any(hit):
                    oi, oj = order[ii[hit]], order[kk[hit]]
                    out_i.append(np.minimum(oi, oj))
                    out_j.append(np.maximum(oi, oj))
                    out_vals.append(
                        (
                            sol.t_in[hit, 0],
                            sol.t_out[hit, 0],
                            sol.n[hit],
                            sol.dmin[hit],
                            sol.tmin[hit],
                        )
                    )
        start = stop

    if out_i:
        I = np.concatenate(out_i)
        J = np.concatenate(out_j)
        cols = [np.concatenate(c) for c in zip(*out_vals, strict=True)]
        srt = np.lexsort((J, I))
        I, J = I[srt], J[srt]
        cols = [c[srt] for c in cols]
    else:
        I = J = np.empty(0, dtype=np.int64)
        cols = [np.empty(0), np.empty(0), np.empty(0, dtype=np.int64), np.empty(0), np.empty(0)]
    return AllPairsConflicts(
        i=I.astype(np.int64),
        j=J.astype(np.int64),
        t_in=cols[0],
        t_out=cols[1],
        n_intervals=cols[2].astype(np.int64),
        min_separation=cols[3],
        t_min_separation=cols[4],
        n_aircraft=n,
        candidates=n_cand,
    )
