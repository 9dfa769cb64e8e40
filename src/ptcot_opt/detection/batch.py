"""Vectorised detection: many independent pairs, and all pairs of a traffic picture."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _validation as val
from .._types import FloatArray, IntArray
from ..exceptions import ScenarioError
from ._core import solve_windows

__all__ = ["AllPairsConflicts", "BatchConflicts", "detect_all", "detect_batch", "sweep_blocks"]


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
    arr = val.numbers_array(r, field)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    arr = val.array(arr, field, (n,))
    if np.any(arr <= 0.0):
        bad = int(np.flatnonzero(arr <= 0.0)[0])
        raise ScenarioError(f"{field}: must be > 0, got {arr[bad]} at index {bad}")
    return arr


def _horizon_array(h: Any, n: int) -> FloatArray:
    arr = val.numbers_array(h, "horizon")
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
    A = None if aa is None else _pairs_array(aa, "aa", n)
    B = None if ab is None else _pairs_array(ab, "ab", n)
    if A is None and B is None:
        rel_a = None
    else:
        rel_a = (np.zeros((n, 2)) if A is None else A) - (0.0 if B is None else B)
    R = _radius_array(ra, "ra", n) + _radius_array(rb, "rb", n)
    H = _horizon_array(horizon, n)
    sol = solve_windows(PA - PB, VA - VB, rel_a, R, H)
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


def sweep_blocks(
    xlo: FloatArray, xhi: FloatArray, chunk: int
) -> Iterator[tuple[int, int, int, int, NDArray[np.bool_]]]:
    """Sort and sweep on x, in dense blocks: for intervals ``[xlo[i], xhi[i]]`` sorted by
    ``xlo``, yield ``(i0, i1, j0, j1, band)`` where ``band[a, b]`` says that ``j = j0 + b`` comes
    after ``i = i0 + a`` and starts before ``i`` ends (the only pairs whose x-intervals can
    overlap). Every such pair is in exactly one block, and a block has at most about ``chunk``
    entries, so memory stays O(n + chunk), never O(n²)."""
    n = xlo.shape[0]
    end = np.searchsorted(xlo, xhi, side="right")  # band: j in (i, end[i])
    col = np.arange(n)
    i0 = 0
    while i0 < n - 1:
        width = max(1, int(end[i0:].max(initial=i0 + 1)) - i0 - 1)
        rows = max(1, min(n - 1 - i0, chunk // width))
        i1 = i0 + rows
        j0, j1 = i0 + 1, int(end[i0:i1].max())
        if j1 > j0:
            ii = col[i0:i1, None]
            jj = col[None, j0:j1]
            yield i0, i1, j0, j1, (jj > ii) & (jj < end[i0:i1, None])
        i0 = i1


def detect_all(
    positions: ArrayLike,
    velocities: ArrayLike,
    radii: ArrayLike,
    horizon: float,
    accelerations: ArrayLike | None = None,
    *,
    chunk: int = 1 << 16,
) -> AllPairsConflicts:
    """All conflicting unordered pairs among ``n`` aircraft within ``horizon`` seconds.

    Broad phase: the aircraft are sorted by the left edge of their swept bounding box over the
    horizon (inflated by the radius); aircraft ``j`` after ``i`` can only conflict with ``i``
    while ``j``'s box starts before ``i``'s ends (sort and sweep on x). The pairs of that band
    are screened in dense blocks of at most ``chunk`` pairs: at constant velocity by the exact
    closest approach within ``[0, horizon]`` (with a 1e-9 relative slack, so no conflict is
    screened out), with acceleration by the overlap of the swept boxes in y. Narrow phase: the
    exact PTCOT test of :func:`detect_batch` on the survivors. Memory is O(n + chunk), never
    O(n²).
    """
    P = val.array(positions, "positions", (None, 2))
    n = P.shape[0]
    V = val.array(velocities, "velocities", (n, 2))
    A = None if accelerations is None else val.array(accelerations, "accelerations", (n, 2))
    r = _radius_array(radii, "radii", n)
    H = val.horizon(horizon)
    if not isinstance(chunk, int) or chunk < 1:
        raise ScenarioError(f"chunk: must be an integer >= 1, got {chunk!r}")

    lo, hi = _swept_bounds(P, V, np.zeros((n, 2)) if A is None else A, H)
    lo -= r[:, None]
    hi += r[:, None]
    order = np.argsort(lo[:, 0], kind="stable")
    xlo, xhi = lo[order, 0], hi[order, 0]
    ylo, yhi = lo[order, 1], hi[order, 1]
    X, Y = P[order, 0], P[order, 1]
    VX, VY = V[order, 0], V[order, 1]
    rs = r[order]
    cand_i: list[IntArray] = []
    cand_j: list[IntArray] = []
    for i0, i1, j0, j1, band in sweep_blocks(xlo, xhi, chunk):
        if A is None:
            dx = X[i0:i1, None] - X[None, j0:j1]
            dy = Y[i0:i1, None] - Y[None, j0:j1]
            dvx = VX[i0:i1, None] - VX[None, j0:j1]
            dvy = VY[i0:i1, None] - VY[None, j0:j1]
            v2 = dvx * dvx + dvy * dvy
            tc = -(dx * dvx + dy * dvy) / np.maximum(v2, 1e-300)
            np.clip(tc, 0.0, H, out=tc)
            dx += dvx * tc
            dy += dvy * tc
            Rs = rs[i0:i1, None] + rs[None, j0:j1]
            keep = band & (dx * dx + dy * dy < Rs * Rs * (1.0 + 1e-9))
        else:
            keep = (
                band
                & (ylo[None, j0:j1] <= yhi[i0:i1, None])
                & (ylo[i0:i1, None] <= yhi[None, j0:j1])
            )
        ki, kj = np.nonzero(keep)
        if ki.size:
            cand_i.append(ki + i0)
            cand_j.append(kj + j0)

    I = np.concatenate(cand_i) if cand_i else np.empty(0, dtype=np.int64)
    J = np.concatenate(cand_j) if cand_j else np.empty(0, dtype=np.int64)
    n_cand = int(I.size)
    sol = solve_windows(
        np.stack([X[I] - X[J], Y[I] - Y[J]], axis=1),
        np.stack([VX[I] - VX[J], VY[I] - VY[J]], axis=1),
        None if A is None else A[order][I] - A[order][J],
        rs[I] + rs[J],
        np.full(n_cand, H),
    )
    hit = sol.n > 0
    oi, oj = order[I[hit]], order[J[hit]]
    Io, Jo = np.minimum(oi, oj), np.maximum(oi, oj)
    srt = np.lexsort((Jo, Io))
    return AllPairsConflicts(
        i=Io[srt].astype(np.int64),
        j=Jo[srt].astype(np.int64),
        t_in=sol.t_in[hit, 0][srt],
        t_out=sol.t_out[hit, 0][srt],
        n_intervals=sol.n[hit][srt],
        min_separation=sol.dmin[hit][srt],
        t_min_separation=sol.tmin[hit][srt],
        n_aircraft=n,
        candidates=n_cand,
    )
