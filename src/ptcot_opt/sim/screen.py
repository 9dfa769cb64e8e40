"""Which pairs can interact, and the exact answer for those that can.

* :func:`swept_boxes` / :func:`line_boxes`: exact axis-aligned bounds of a trajectory's
  position over consecutive time chunks (per piece: both ends and the turning point of each
  coordinate).
* :func:`box_pairs`: the pairs of overlapping boxes, by sort and sweep on x with dense blocks
  of at most ``chunk`` pairs (memory O(n + chunk), never O(n²)).
* :func:`exact_pairs`: for given pairs of piecewise trajectories, whether the centres come
  closer than the required distance on ``[0, horizon]``, when first, and the minimum distance,
  exactly: every window between both trajectories' breakpoints goes through
  :func:`~ptcot_opt.detect_batch` in one call.

A pair whose boxes, inflated by the radii, are apart in some chunk cannot lose separation in
that chunk (each coordinate differs by more than ``r_i + r_j``), so the screens never drop a
conflict.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .._types import FloatArray, IntArray
from ..detection import detect_batch
from ..detection.batch import sweep_blocks
from ..detection.single import relative_windows
from ..kinematics import Trajectory
from .motion import states

__all__ = ["box_pairs", "exact_pairs", "line_boxes", "swept_boxes"]


def swept_boxes(traj: Trajectory, edges: FloatArray) -> FloatArray:
    """Bounds of ``traj``'s position on each chunk ``[edges[k], edges[k+1]]``: (K, 4) rows
    ``(x_lo, y_lo, x_hi, y_hi)``, exact."""
    edges = np.asarray(edges, dtype=float)
    sub = np.union1d(edges, traj.t[(traj.t > edges[0]) & (traj.t < edges[-1])])
    s, e = sub[:-1], sub[1:]
    p, v, a = states(traj, s)
    dt = (e - s)[:, None]
    pe = p + v * dt + 0.5 * a * dt * dt
    lo = np.minimum(p, pe)
    hi = np.maximum(p, pe)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # a tiny a: huge ts
        ts = np.where(a != 0.0, -v / a, -1.0)
    inside = (ts > 0.0) & (ts < dt)
    if np.any(inside):
        tk = np.where(inside, ts, 0.0)  # the turning points only (ts may be huge elsewhere)
        ext = p + v * tk + 0.5 * a * tk * tk
        lo = np.where(inside, np.minimum(lo, ext), lo)
        hi = np.where(inside, np.maximum(hi, ext), hi)
    first = np.searchsorted(s, edges[:-1])
    return np.hstack(
        [np.minimum.reduceat(lo, first, axis=0), np.maximum.reduceat(hi, first, axis=0)]
    )


def line_boxes(P: FloatArray, V: FloatArray, edges: FloatArray) -> FloatArray:
    """:func:`swept_boxes` of straight constant-velocity flights, all at once: (n, K, 4)."""
    X = P[:, None, :] + V[:, None, :] * np.asarray(edges, dtype=float)[None, :, None]
    return np.concatenate(
        [np.minimum(X[:, :-1], X[:, 1:]), np.maximum(X[:, :-1], X[:, 1:])], axis=2
    )


def box_pairs(boxes: FloatArray, *, chunk: int = 1 << 16) -> tuple[IntArray, IntArray]:
    """Unordered pairs ``(i, j)``, ``i < j``, of overlapping boxes ``(x_lo, y_lo, x_hi,
    y_hi)`` (closed intervals), sorted by ``(i, j)``."""
    n = boxes.shape[0]
    if n < 2:
        return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64)
    order = np.argsort(boxes[:, 0], kind="stable")
    b = boxes[order]
    xlo, ylo, xhi, yhi = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    out_i: list[IntArray] = []
    out_j: list[IntArray] = []
    for i0, i1, j0, j1, band in sweep_blocks(xlo, xhi, chunk):
        keep = (
            band & (ylo[None, j0:j1] <= yhi[i0:i1, None]) & (ylo[i0:i1, None] <= yhi[None, j0:j1])
        )
        ki, kj = np.nonzero(keep)
        out_i.append(ki + i0)
        out_j.append(kj + j0)
    I = order[np.concatenate(out_i)] if out_i else np.empty(0, dtype=np.int64)
    J = order[np.concatenate(out_j)] if out_j else np.empty(0, dtype=np.int64)
    lo_, hi_ = np.minimum(I, J), np.maximum(I, J)
    srt = np.lexsort((hi_, lo_))
    return lo_[srt].astype(np.int64), hi_[srt].astype(np.int64)


def exact_pairs(
    first: list[Trajectory],
    second: list[Trajectory],
    separation: FloatArray,
    horizon: float | FloatArray,
) -> tuple[NDArray[np.bool_], FloatArray, FloatArray]:
    """For each pair ``(first[k], second[k])``: a loss of separation (distance strictly below
    ``separation[k]``) on ``[0, horizon]`` (a horizon per pair, or one for all), the first time
    it starts (``inf`` if none) and the minimum centre distance. Exact (the PTCOT roots in
    every window)."""
    m = len(first)
    if m == 0:
        return np.zeros(0, dtype=bool), np.zeros(0), np.zeros(0)
    H = np.broadcast_to(np.asarray(horizon, dtype=float), (m,))
    ps, vs, accs, starts, lens = [], [], [], [], []
    counts = np.empty(m, dtype=np.int64)
    for k in range(m):
        edges, p, v, acc = relative_windows(first[k], second[k], float(H[k]))
        ps.append(p)
        vs.append(v)
        accs.append(acc)
        starts.append(edges[:-1])
        lens.append(np.diff(edges))
        counts[k] = p.shape[0]
    P = np.concatenate(ps)
    Z = np.zeros_like(P)
    R = np.repeat(np.asarray(separation, dtype=float), counts)
    res = detect_batch(
        P, np.concatenate(vs), Z, Z, 0.5 * R, 0.5 * R, np.concatenate(lens), aa=np.concatenate(accs)
    )
    at = np.concatenate(starts)
    idx = np.concatenate([[0], np.cumsum(counts)[:-1]])
    hit = np.logical_or.reduceat(res.conflict, idx)
    t_in = np.minimum.reduceat(np.where(res.conflict, at + np.nan_to_num(res.t_in), np.inf), idx)
    dmin = np.minimum.reduceat(res.min_separation, idx)
    return hit, t_in, dmin
