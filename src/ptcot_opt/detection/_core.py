"""Vectorised exact conflict test on time windows: the numerical heart of the package.

For a window of length ``T`` in which both aircraft have constant acceleration, write the
relative state at the window start as ``p, v, a`` (own minus intruder). The relative position is
``d(τ) = p + v τ + a τ²/2`` and the PTCOT polynomial (thesis eq. 3.19-3.20, in relative form) is

.. math::

    f(τ) = |d(τ)|^2 - R^2 = \\tfrac14|a|^2 τ^4 + (v·a) τ^3 + (|v|^2 + p·a) τ^2
           + 2 (p·v) τ + |p|^2 - R^2 .

A conflict is ``|d(τ)| < R`` (distance strictly below ``R``), so tangency is not a conflict.

Algorithm (all rows at once, numpy only)
----------------------------------------
1. Rows whose acceleration moves the relative position by less than the rounding of the
   coordinates over the window (``|a| T²/2 <= 4 ε (|p| + |v| T + R)``) use the closed form:
   the closest approach ``τ* = clip(-(p·v)/|v|², 0, T)`` and, where ``|d(τ*)| < R``, the
   roots ``(-(p·v) ∓ sqrt(Δ)) / |v|²`` with the cancellation-free discriminant
   ``Δ = |v|² R² - (p × v)²`` (Lagrange's identity), in the stable ``q``-form.
2. Other rows: the real critical points of ``f`` (roots of the cubic ``f'`` in ``s = τ/T``,
   closed form, then Newton-polished on the vector form ``d·d' = 0``; the real part of a
   complex pair is kept too, as a harmless extra point) split the window into pieces on which
   ``|d|`` is monotone. Each piece whose ends lie on different sides of ``R`` holds exactly one
   crossing, which a safeguarded Newton iteration (bisection fallback) finds to machine
   precision.
3. **Every sign is decided on the distance evaluated as a vector**, ``|p + τ(v + τ a/2)|``,
   never on the expanded polynomial. The vector form is accurate to a few ``ε L``, where
   ``L = |p| + |v| T + |a| T²/2`` is the largest distance the window spans (the rounding floor of
   the coordinates themselves), whatever ``R`` is: a loss of separation of 1e-9 R is seen at a
   radius of 1 cm as at 50 km. The expanded polynomial's rounding error is ``ε L²``, which at
   small ``R`` exceeds ``R² - d²`` itself (issue 11: conflicts of 1-5 m radii were missed).
4. The minimum distance is that same vector distance at the critical points and the window ends,
   and the conflict test is ``minimum < R`` on the very same numbers, so a window's verdict and
   its ``dmin`` never contradict each other: ``n > 0`` exactly when ``dmin < R``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._types import BoolArray, FloatArray, IntArray

_EPS = float(np.finfo(float).eps)
_NEGLIGIBLE = 1e-13  # of the sum of a cubic's term sizes: its leading term is absent
_ACC_ROUNDING = 4.0 * _EPS  # |a|T²/2 below this times the window's span: constant velocity
_CHUNK = 1 << 15  # rows per cache-sized block in the constant-velocity fast path
MAX_INTERVALS = 3  # a quartic with positive leading term has at most 2; one slot of slack


@dataclass(frozen=True, slots=True)
class WindowSolution:
    """Per-row result, times local to the window start (seconds)."""

    n: IntArray  # number of conflict intervals in the window
    t_in: FloatArray  # (m, MAX_INTERVALS), NaN padded
    t_out: FloatArray  # (m, MAX_INTERVALS)
    in_is_root: BoolArray  # (m, MAX_INTERVALS): t_in is a crossing, not the window start
    out_is_root: BoolArray  # t_out is a crossing, not the window end
    dmin: FloatArray  # (m,) minimum centre distance on the window
    tmin: FloatArray  # (m,) where it is reached


def _dot(x: FloatArray, y: FloatArray) -> FloatArray:
    return x[:, 0] * y[:, 0] + x[:, 1] * y[:, 1]


def _cross(x: FloatArray, y: FloatArray) -> FloatArray:
    return x[:, 0] * y[:, 1] - x[:, 1] * y[:, 0]


def _norm(x: FloatArray, y: FloatArray) -> FloatArray:
    """sqrt(x² + y²): several times faster than np.hypot, and exact to rounding at our scales
    (no overflow below 1e150 m)."""
    out = x * x
    out += y * y
    return np.sqrt(out, out=out)


def _horner(coef: FloatArray, s: FloatArray) -> FloatArray:
    """Evaluate ascending coefficients ``coef`` (m, k) at ``s`` (m,) or (m, j)."""
    if s.ndim == 1:
        out = np.zeros_like(s) + coef[:, -1]
        for k in range(coef.shape[1] - 2, -1, -1):
            out = out * s + coef[:, k]
        return out
    out = np.zeros_like(s) + coef[:, -1:]
    for k in range(coef.shape[1] - 2, -1, -1):
        out = out * s + coef[:, k : k + 1]
    return out


def _quadratic_roots(c0: FloatArray, c1: FloatArray, c2: FloatArray) -> FloatArray:
    """Real roots of ``c2 s² + c1 s + c0`` (rows with c2 == 0 solved as linear), (m, 2)."""
    out = np.full((c0.size, 2), np.nan)
    lin = c2 == 0.0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        out[lin, 0] = np.where(c1[lin] != 0.0, -c0[lin] / c1[lin], np.nan)
        q = ~lin
        disc = c1[q] * c1[q] - 4.0 * c2[q] * c0[q]
        sq = np.sqrt(np.maximum(disc, 0.0))
        qq = -0.5 * (c1[q] + np.copysign(sq, c1[q]))
        r1 = np.where(qq != 0.0, qq / c2[q], 0.0)
        r2 = np.where(qq != 0.0, c0[q] / qq, 0.0)
        # a negative discriminant: keep the real part as an extra evaluation point
        r1 = np.where(disc >= 0.0, r1, -c1[q] / (2.0 * c2[q]))
        r2 = np.where(disc >= 0.0, r2, r1)
    out[q, 0], out[q, 1] = r1, r2
    return out


def _cubic_points(d: FloatArray) -> FloatArray:
    """Real roots (and real parts of complex pairs) of the cubic with ascending coefficients
    ``d`` (m, 4), Newton-polished. Missing entries are NaN. Shape (m, 3)."""
    m = d.shape[0]
    out = np.full((m, 3), np.nan)
    scale = np.abs(d).sum(axis=1)
    cubic = np.abs(d[:, 3]) > _NEGLIGIBLE * scale
    low = ~cubic
    if np.any(low):
        dl = d[low]
        quad = np.abs(dl[:, 2]) > _NEGLIGIBLE * scale[low]
        c2 = np.where(quad, dl[:, 2], 0.0)
        out[low, :2] = _quadratic_roots(dl[:, 0], dl[:, 1], c2)
    if np.any(cubic):
        dc = d[cubic]
        A = dc[:, 2] / dc[:, 3]
        B = dc[:, 1] / dc[:, 3]
        C = dc[:, 0] / dc[:, 3]
        P = B - A * A / 3.0
        Q = 2.0 * A**3 / 27.0 - A * B / 3.0 + C
        disc = (Q / 2.0) ** 2 + (P / 3.0) ** 3
        shift = -A / 3.0
        r = np.full((dc.shape[0], 3), np.nan)
        one = disc > 0.0
        if np.any(one):
            Qo, Po = Q[one], P[one]
            u = np.cbrt(-Qo / 2.0 - np.copysign(np.sqrt(disc[one]), Qo))
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                y = np.where(u != 0.0, u - Po / (3.0 * u), 0.0)
            r[one, 0] = y + shift[one]
            r[one, 1] = -y / 2.0 + shift[one]  # real part of the complex pair
        three = ~one
        if np.any(three):
            Pt, Qt = P[three], Q[three]
            mag = np.sqrt(np.maximum(-Pt / 3.0, 0.0))
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                arg = np.where(mag > 0.0, -Qt / (2.0 * mag**3), 0.0)
            phi = np.arccos(np.clip(arg, -1.0, 1.0)) / 3.0
            for k in range(3):
                r[three, k] = 2.0 * mag * np.cos(phi - 2.0 * np.pi * k / 3.0) + shift[three]
        out[cubic] = r
    # two Newton steps on the original cubic, kept only where they reduce |residual|
    dd = np.stack([d[:, 1], 2.0 * d[:, 2], 3.0 * d[:, 3]], axis=1)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for _ in range(2):
            fin = np.isfinite(out)
            x = np.where(fin, out, 0.0)
            f = _horner(d, x)
            df = _horner(dd, x)
            xn = x - f / df
            better = fin & np.isfinite(xn) & (np.abs(_horner(d, xn)) <= np.abs(f))
            out = np.where(better, xn, out)
    return out


def solve_windows(
    p: FloatArray, v: FloatArray, a: FloatArray | None, R: FloatArray, T: FloatArray
) -> WindowSolution:
    """Exact conflict intervals of ``m`` windows at once.

    Parameters
    ----------
    p, v, a : (m, 2) relative position, velocity and acceleration at each window start
        (``a=None`` means no relative acceleration anywhere, the fast path).
    R : (m,) required separation (sum of the protective radii), > 0.
    T : (m,) window lengths, finite and > 0.
    """
    m = p.shape[0]
    px, py = p[:, 0], p[:, 1]
    vx, vy = v[:, 0], v[:, 1]
    accel: BoolArray | None = None
    if a is not None:
        na = _norm(a[:, 0], a[:, 1])
        some = np.flatnonzero(na > 0.0)
        if some.size:
            # does the acceleration move the relative position by more than the rounding of
            # the coordinates over the window? (if not, the closed form is exact to rounding)
            Ts = T[some]
            span = _norm(px[some], py[some]) + _norm(vx[some], vy[some]) * Ts + R[some]
            big = 0.5 * na[some] * Ts * Ts > _ACC_ROUNDING * span
            if np.any(big):
                accel = np.zeros(m, dtype=bool)
                accel[some[big]] = True
    out = _blank(m, 1 if accel is None else MAX_INTERVALS)
    if accel is None:
        # cache-sized chunks: fresh multi-MB temporaries cost page faults on every operation
        for lo in range(0, m, _CHUNK):
            sl = slice(lo, min(m, lo + _CHUNK))
            _solve_cv(px[sl], py[sl], vx[sl], vy[sl], R[sl], T[sl], _rows(out, sl))
    else:
        cv = np.flatnonzero(~accel)
        if cv.size:
            sub = _blank(cv.size, 1)
            _solve_cv(px[cv], py[cv], vx[cv], vy[cv], R[cv], T[cv], sub)
            out.n[cv], out.t_in[cv, :1], out.t_out[cv, :1] = sub.n, sub.t_in, sub.t_out
            out.in_is_root[cv, :1], out.out_is_root[cv, :1] = sub.in_is_root, sub.out_is_root
            out.dmin[cv], out.tmin[cv] = sub.dmin, sub.tmin
        ga = np.flatnonzero(accel)
        if a is None:  # pragma: no cover - accel is only set when a is given
            raise AssertionError("unreachable")
        _solve_quartic(ga, p, v, a, R, T, out)
    return out


def _blank(m: int, width: int) -> WindowSolution:
    """A solution of ``m`` rows to fill in: no intervals yet (``width`` columns of them)."""
    return WindowSolution(
        np.zeros(m, dtype=np.int64),
        np.full((m, width), np.nan),
        np.full((m, width), np.nan),
        np.zeros((m, width), dtype=bool),
        np.zeros((m, width), dtype=bool),
        np.empty(m),
        np.empty(m),
    )


def _rows(out: WindowSolution, sl: slice) -> WindowSolution:
    """The rows ``sl`` of ``out``, as views: filling them fills ``out``."""
    return WindowSolution(
        out.n[sl],
        out.t_in[sl],
        out.t_out[sl],
        out.in_is_root[sl],
        out.out_is_root[sl],
        out.dmin[sl],
        out.tmin[sl],
    )


def _solve_cv(
    px: FloatArray,
    py: FloatArray,
    vx: FloatArray,
    vy: FloatArray,
    R: FloatArray,
    T: FloatArray,
    out: WindowSolution,
) -> None:
    """Closed form on contiguous 1-d columns, written into ``out``; roots only computed for
    the rows that hit.

    The verdict is ``dmin < R`` on the vector distance at the closest approach; the interval
    computed from the roots is widened, if rounding left it short, to contain that point.
    """
    v2 = vx * vx
    v2 += vy * vy
    pv = px * vx
    pv += py * vy
    # closest approach within [0, T] (v2 = 0 gives pv = 0, so tc = 0)
    tc = -pv
    tc /= np.maximum(v2, 1e-300)
    np.clip(tc, 0.0, T, out=tc)
    ex = vx * tc
    ex += px
    ey = vy * tc
    ey += py
    dmin = out.dmin
    dmin[:] = _norm(ex, ey)
    out.tmin[:] = tc
    cand = np.flatnonzero(dmin < R)
    if cand.size == 0:
        return
    pxs, pys, vxs, vys = px[cand], py[cand], vx[cand], vy[cand]
    Rs, Ts, tcs = R[cand], T[cand], tc[cand]
    v2s, pvs = v2[cand], pv[cand]
    dist0 = _norm(pxs, pys)
    c0 = (dist0 - Rs) * (dist0 + Rs)  # |p|² - R² without cancellation
    moving = v2s > 0.0
    cr = pxs * vys - pys * vxs
    disc = np.maximum(v2s * (Rs * Rs) - cr * cr, 0.0)  # |v|²R² - (p×v)² (Lagrange)
    sq = np.sqrt(disc)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        q = -(pvs + np.copysign(sq, pvs))
        ra = np.where(q != 0.0, q / v2s, tcs)
        rb = np.where(q != 0.0, c0 / q, tcs)
    r1 = np.fmin(ra, rb)
    r2 = np.fmax(ra, rb)
    lo = np.where(moving, np.fmin(np.maximum(r1, 0.0), tcs), 0.0)
    hi = np.where(moving, np.fmax(np.minimum(r2, Ts), tcs), Ts)
    out.n[cand] = 1
    out.t_in[cand, 0] = lo
    out.t_out[cand, 0] = hi
    out.in_is_root[cand, 0] = lo > 0.0
    out.out_is_root[cand, 0] = hi < Ts


def _vector_distance(
    pp: FloatArray, vv: FloatArray, aa: FloatArray, tau: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Relative position ``d`` and velocity ``d'`` at ``tau`` (m, j), in the Horner form
    ``p + τ(v + τ a/2)`` that is accurate to a few ε of the window's span."""
    hx, hy = 0.5 * aa[:, 0:1], 0.5 * aa[:, 1:2]
    dx = pp[:, 0:1] + tau * (vv[:, 0:1] + tau * hx)
    dy = pp[:, 1:2] + tau * (vv[:, 1:2] + tau * hy)
    ux = vv[:, 0:1] + tau * aa[:, 0:1]
    uy = vv[:, 1:2] + tau * aa[:, 1:2]
    return dx, dy, ux, uy


def _solve_quartic(
    idx: IntArray,
    p: FloatArray,
    v: FloatArray,
    a: FloatArray,
    R: FloatArray,
    T: FloatArray,
    out: WindowSolution,
) -> None:
    """The rows ``idx`` with a relative acceleration, written into ``out``: the distance's
    minimum at the real critical points, then one polished crossing per monotone piece."""
    pp, vv, aa, RR, TT = p[idx], v[idx], a[idx], R[idx], T[idx]
    k = idx.size
    # ascending coefficients of f'(s)/T in s = τ / T: only to locate the critical points
    Tk = np.stack([TT, TT**2, TT**3, TT**4], axis=1)
    na2 = aa[:, 0] ** 2 + aa[:, 1] ** 2
    c = np.stack(
        [
            2.0 * _dot(pp, vv),
            2.0 * (vv[:, 0] ** 2 + vv[:, 1] ** 2 + _dot(pp, aa)),
            3.0 * _dot(vv, aa),
            na2,
        ],
        axis=1,
    )
    crit = _cubic_points(c * Tk)
    crit = np.where(np.isfinite(crit), np.clip(crit, 0.0, 1.0), 0.0) * TT[:, None]
    # Newton on the vector form φ(τ) = d·d' (φ' = |d'|² + d·a), kept where it helps
    for _ in range(2):
        dx, dy, ux, uy = _vector_distance(pp, vv, aa, crit)
        phi = dx * ux + dy * uy
        dphi = ux * ux + uy * uy + dx * aa[:, 0:1] + dy * aa[:, 1:2]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            cn = np.clip(crit - phi / dphi, 0.0, TT[:, None])
        dx, dy, ux, uy = _vector_distance(pp, vv, aa, cn)
        better = np.isfinite(cn) & (np.abs(dx * ux + dy * uy) < np.abs(phi))
        crit = np.where(better, cn, crit)
    S = np.sort(np.concatenate([np.zeros((k, 1)), TT[:, None], crit], axis=1), axis=1)
    dx, dy, _, _ = _vector_distance(pp, vv, aa, S)
    dist = _norm(dx, dy)
    neg = dist < RR[:, None]
    j = np.argmin(dist, axis=1)
    out.dmin[idx] = dist[np.arange(k), j]
    out.tmin[idx] = S[np.arange(k), j]

    # roots: one per monotone piece whose ends lie on different sides of R
    gaps = S.shape[1] - 1
    change = neg[:, :-1] != neg[:, 1:]
    rows, cols = np.nonzero(change)
    left_neg = neg[rows, cols]
    neg_end = np.where(left_neg, S[rows, cols], S[rows, cols + 1])
    pos_end = np.where(left_neg, S[rows, cols + 1], S[rows, cols])
    roots = np.full((k, gaps), np.nan)
    roots[rows, cols] = _polish_crossings(pp[rows], vv[rows], aa[rows], RR[rows], neg_end, pos_end)

    # events in increasing order: starts (clear -> conflict) and ends (conflict -> clear)
    start_ev = np.full((k, gaps + 1), np.nan)
    end_ev = np.full((k, gaps + 1), np.nan)
    start_ev[:, 0] = np.where(neg[:, 0], 0.0, np.nan)
    up = change & ~neg[:, :-1]
    down = change & neg[:, :-1]
    start_ev[:, 1:] = np.where(up, roots, np.nan)
    end_ev[:, :-1] = np.where(down, roots, np.nan)
    end_ev[:, -1] = np.where(neg[:, -1], TT, np.nan)
    start_ev.sort(axis=1)
    end_ev.sort(axis=1)
    cnt = np.isfinite(start_ev).sum(axis=1)
    cnt = np.minimum(cnt, MAX_INTERVALS)
    out.n[idx] = cnt
    w = min(MAX_INTERVALS, gaps + 1)
    si = start_ev[:, :w]
    so = end_ev[:, :w]
    out.t_in[idx, :w] = si
    out.t_out[idx, :w] = so
    out.in_is_root[idx, :w] = np.isfinite(si) & (si > 0.0)
    out.out_is_root[idx, :w] = np.isfinite(so) & (so < TT[:, None])


def _polish_crossings(
    pp: FloatArray,
    vv: FloatArray,
    aa: FloatArray,
    RR: FloatArray,
    neg_end: FloatArray,
    pos_end: FloatArray,
    max_iter: int = 100,
) -> FloatArray:
    """The crossing ``|d(τ)| = R`` between ``neg_end`` (inside) and ``pos_end`` (outside).

    Safeguarded Newton on ``h(τ) = (|d| - R)(|d| + R)`` with ``h' = 2 d·d'``, ``d`` evaluated
    as a vector: a Newton step is taken when it stays strictly inside the bracket, bisection
    otherwise. Converges to machine precision in τ. The inside/outside test is the same
    ``|d| < R`` as the one that found the bracket.
    """
    if pp.shape[0] == 0:
        return np.empty(0)
    neg, pos = neg_end.copy(), pos_end.copy()
    x = 0.5 * (neg + pos)
    active = np.arange(pp.shape[0])
    for _ in range(max_iter):
        xa = x[active]
        dx, dy, ux, uy = _vector_distance(pp[active], vv[active], aa[active], xa[:, None])
        dist = _norm(dx[:, 0], dy[:, 0])
        Ra = RR[active]
        h = (dist - Ra) * (dist + Ra)
        dh = 2.0 * (dx[:, 0] * ux[:, 0] + dy[:, 0] * uy[:, 0])
        inside = dist < Ra
        neg[active] = np.where(inside, xa, neg[active])
        pos[active] = np.where(inside, pos[active], xa)
        lo = np.minimum(neg[active], pos[active])
        hi = np.maximum(neg[active], pos[active])
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            xn = xa - h / dh
        ok = np.isfinite(xn) & (xn > lo) & (xn < hi)
        xn = np.where(ok, xn, 0.5 * (lo + hi))
        done = (hi - lo) <= 4.0 * _EPS * np.maximum(1.0, np.abs(hi))
        done |= (np.abs(xn - xa) <= 2.0 * _EPS * np.maximum(1.0, np.abs(xa))) | (h == 0.0)
        x[active] = np.where(h == 0.0, xa, xn)
        active = active[~done]
        if active.size == 0:
            break
    return x


def window_bounds(
    p: FloatArray, v: FloatArray, a: FloatArray | None, T: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Cheap bounds of the distance on each window: ``(lower, upper)``, each (m,).

    With ``d`` the relative position at the window's midpoint, ``u`` the relative velocity
    there and ``|a|`` the relative acceleration, every point of the window is within
    ``r = |u| T/2 + |a| T²/8`` of ``d``, so the distance is at least ``|d| - r``; the upper
    bound is the smallest distance at the window's start, midpoint and end.
    """
    h = 0.5 * T
    if a is None:
        mx, my = p[:, 0] + h * v[:, 0], p[:, 1] + h * v[:, 1]
        ux, uy = v[:, 0], v[:, 1]
        reach = _norm(ux, uy) * h
        ex, ey = p[:, 0] + T * v[:, 0], p[:, 1] + T * v[:, 1]
    else:
        mx = p[:, 0] + h * (v[:, 0] + h * 0.5 * a[:, 0])
        my = p[:, 1] + h * (v[:, 1] + h * 0.5 * a[:, 1])
        ux, uy = v[:, 0] + h * a[:, 0], v[:, 1] + h * a[:, 1]
        reach = _norm(ux, uy) * h + 0.5 * _norm(a[:, 0], a[:, 1]) * h * h
        ex = p[:, 0] + T * (v[:, 0] + T * 0.5 * a[:, 0])
        ey = p[:, 1] + T * (v[:, 1] + T * 0.5 * a[:, 1])
    mid = _norm(mx, my)
    upper = np.minimum(np.minimum(_norm(p[:, 0], p[:, 1]), mid), _norm(ex, ey))
    # the rounding of the bound itself: never prune a row the exact solver would keep
    lower = mid - reach * (1.0 + 1e-12) - 8.0 * _EPS * (mid + reach)
    return lower, upper


def needed_windows(
    p: FloatArray,
    v: FloatArray,
    a: FloatArray | None,
    R: FloatArray,
    T: FloatArray,
    group: IntArray,
    n_groups: int,
) -> NDArray[np.intp]:
    """Rows whose exact solution can matter to a per-group minimum and its conflicts.

    A row is needed when it can hold a conflict (its lower bound is below ``R``) or the
    group's minimum clearance (its lower bound minus ``R`` is below the smallest upper bound
    of the group's clearances). The other rows provably change neither answer.
    """
    lower, upper = window_bounds(p, v, a, T)
    best = np.full(n_groups, np.inf)
    np.minimum.at(best, group, upper - R)
    need = (lower < R) | (lower - R <= best[group])
    return np.flatnonzero(need)
