"""Vectorised exact conflict test on time windows: the numerical heart of the package.

For a window of length ``T`` in which both aircraft have constant acceleration, write the
relative state at the window start as ``p, v, a`` (own minus intruder). The relative position is
``d(τ) = p + v τ + a τ²/2`` and the PTCOT polynomial (thesis eq. 3.19-3.20, in relative form) is

.. math::

    f(τ) = |d(τ)|^2 - R^2 = \\tfrac14|a|^2 τ^4 + (v·a) τ^3 + (|v|^2 + p·a) τ^2
           + 2 (p·v) τ + |p|^2 - R^2 .

A conflict is ``f(τ) < 0`` (distance strictly below ``R``), so tangency is not a conflict.

Algorithm (all rows at once, numpy only)
----------------------------------------
1. Rescale time to ``s = τ / T`` in [0, 1], so the coefficients ``b_k = c_k T^k`` are of
   comparable size and "negligible" has a meaning relative to their sum.
2. Rows whose quartic and cubic terms are negligible (no relative acceleration) use the closed
   form: the roots are ``(-(p·v) ∓ sqrt(Δ)) / |v|²`` with the cancellation-free discriminant
   ``Δ = |v|² R² - (p × v)²`` (Lagrange's identity), in the stable ``q``-form.
3. Other rows: the real critical points of ``f`` (roots of the cubic ``f'``, closed form,
   Newton-polished; the real part of a complex pair is kept too, as a harmless extra point)
   split [0, 1] into pieces on which ``f`` is monotone. ``f`` is evaluated at the piece ends;
   each piece whose ends differ in sign holds exactly one root, which a safeguarded Newton
   iteration (bisection fallback) finds to machine precision.
4. Signs use a rounding tolerance: ``f(s) < -tol(s)`` with ``tol = 16 ε Σ|terms|``, the running
   error bound of the evaluation. Distances within about 1e-15 relative of ``R`` therefore count
   as tangency, which is what "strictly less than" can mean in floating point.
5. The minimum distance is ``|d(τ)|`` evaluated as a vector at the critical points and the
   window ends (not through the polynomial, which would lose digits near zero).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

_EPS = float(np.finfo(float).eps)
_TOL_FACTOR = 16.0 * _EPS
_NEGLIGIBLE = 1e-13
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
    with np.errstate(divide="ignore", invalid="ignore"):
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
            with np.errstate(divide="ignore", invalid="ignore"):
                y = np.where(u != 0.0, u - Po / (3.0 * u), 0.0)
            r[one, 0] = y + shift[one]
            r[one, 1] = -y / 2.0 + shift[one]  # real part of the complex pair
        three = ~one
        if np.any(three):
            Pt, Qt = P[three], Q[three]
            mag = np.sqrt(np.maximum(-Pt / 3.0, 0.0))
            with np.errstate(divide="ignore", invalid="ignore"):
                arg = np.where(mag > 0.0, -Qt / (2.0 * mag**3), 0.0)
            phi = np.arccos(np.clip(arg, -1.0, 1.0)) / 3.0
            for k in range(3):
                r[three, k] = 2.0 * mag * np.cos(phi - 2.0 * np.pi * k / 3.0) + shift[three]
        out[cubic] = r
    # two Newton steps on the original cubic, kept only where they reduce |residual|
    dd = np.stack([d[:, 1], 2.0 * d[:, 2], 3.0 * d[:, 3]], axis=1)
    for _ in range(2):
        fin = np.isfinite(out)
        x = np.where(fin, out, 0.0)
        f = _horner(d, x)
        df = _horner(dd, x)
        with np.errstate(divide="ignore", invalid="ignore"):
            xn = x - f / df
        better = fin & np.isfinite(xn) & (np.abs(_horner(d, xn)) <= np.abs(f))
        out = np.where(better, xn, out)
    return out


def _polish_roots(
    coef: FloatArray, neg_end: FloatArray, pos_end: FloatArray, max_iter: int = 80
) -> FloatArray:
    """Sign change of ``g`` between ``neg_end`` (g < 0) and ``pos_end`` (g >= -tol).

    Safeguarded Newton: a Newton step is taken when it stays strictly inside the bracket,
    bisection otherwise. Converges to machine precision in s (or to ``pos_end`` when ``g`` does
    not actually change sign there, i.e. the crossing is within rounding of that end).
    """
    if coef.shape[0] == 0:
        return np.empty(0)
    dcoef = coef[:, 1:] * np.arange(1, coef.shape[1])
    neg, pos = neg_end.copy(), pos_end.copy()
    x = 0.5 * (neg + pos)
    active = np.arange(coef.shape[0])
    for _ in range(max_iter):
        c, dc = coef[active], dcoef[active]
        xa = x[active]
        f = _horner(c, xa)
        df = _horner(dc, xa)
        is_neg = f < 0.0
        neg[active] = np.where(is_neg, xa, neg[active])
        pos[active] = np.where(is_neg, pos[active], xa)
        with np.errstate(divide="ignore", invalid="ignore"):
            xn = xa - f / df
        lo = np.minimum(neg[active], pos[active])
        hi = np.maximum(neg[active], pos[active])
        ok = np.isfinite(xn) & (xn > lo) & (xn < hi)
        xn = np.where(ok, xn, 0.5 * (lo + hi))
        done = (np.abs(xn - xa) <= 2.0 * _EPS * np.maximum(1.0, np.abs(xa))) | (f == 0.0)
        done |= (hi - lo) <= 4.0 * _EPS * np.maximum(1.0, np.abs(hi))
        x[active] = np.where(f == 0.0, xa, xn)
        active = active[~done]
        if active.size == 0:
            break
    return x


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
            # is the acceleration negligible over the window? (then the closed form is exact
            # to rounding): compare the t³ and t⁴ terms with the sum of all terms' sizes
            npp = _norm(px[some], py[some])
            nvv = _norm(vx[some], vy[some])
            Ts, nas = T[some], na[some]
            T2 = Ts * Ts
            b2abs = (nvv * nvv + npp * nas) * T2
            b3abs = nvv * nas * T2 * Ts
            b4 = 0.25 * nas * nas * T2 * T2
            total = (npp * npp + R[some] ** 2) + 2.0 * npp * nvv * Ts + b2abs + b3abs + b4
            big = (b4 > _NEGLIGIBLE * total) | (b3abs > _NEGLIGIBLE * total)
            if np.any(big):
                accel = np.zeros(m, dtype=bool)
                accel[some[big]] = True
    width = 1 if accel is None else MAX_INTERVALS
    n = np.zeros(m, dtype=np.int64)
    t_in = np.full((m, width), np.nan)
    t_out = np.full((m, width), np.nan)
    in_root = np.zeros((m, width), dtype=bool)
    out_root = np.zeros((m, width), dtype=bool)
    dmin = np.empty(m)
    tmin = np.empty(m)

    if accel is None:
        # cache-sized chunks: fresh multi-MB temporaries cost page faults on every operation
        for lo in range(0, m, _CHUNK):
            sl = slice(lo, min(m, lo + _CHUNK))
            _solve_cv(
                px[sl],
                py[sl],
                vx[sl],
                vy[sl],
                R[sl],
                T[sl],
                n[sl],
                t_in[sl],
                t_out[sl],
                in_root[sl],
                out_root[sl],
                dmin[sl],
                tmin[sl],
            )
    else:
        cv = np.flatnonzero(~accel)
        if cv.size:
            sub = _Sub(cv.size)
            _solve_cv(
                px[cv],
                py[cv],
                vx[cv],
                vy[cv],
                R[cv],
                T[cv],
                sub.n,
                sub.t_in,
                sub.t_out,
                sub.in_root,
                sub.out_root,
                sub.dmin,
                sub.tmin,
            )
            n[cv], t_in[cv, :1], t_out[cv, :1] = sub.n, sub.t_in, sub.t_out
            in_root[cv, :1], out_root[cv, :1] = sub.in_root, sub.out_root
            dmin[cv], tmin[cv] = sub.dmin, sub.tmin
        ga = np.flatnonzero(accel)
        if a is None:  # pragma: no cover - accel is only set when a is given
            raise AssertionError("unreachable")
        np_ = _norm(px, py)
        nv = _norm(vx, vy)
        na_all = _norm(a[:, 0], a[:, 1])
        _solve_quartic(
            ga, p, v, a, R, T, np_, nv, na_all, n, t_in, t_out, in_root, out_root, dmin, tmin
        )
    return WindowSolution(n, t_in, t_out, in_root, out_root, dmin, tmin)


class _Sub:
    """Scratch outputs for a subset of rows (width 1: constant velocity)."""

    def __init__(self, k: int) -> None:
        self.n = np.zeros(k, dtype=np.int64)
        self.t_in = np.full((k, 1), np.nan)
        self.t_out = np.full((k, 1), np.nan)
        self.in_root = np.zeros((k, 1), dtype=bool)
        self.out_root = np.zeros((k, 1), dtype=bool)
        self.dmin = np.empty(k)
        self.tmin = np.empty(k)


def _solve_cv(
    px: FloatArray,
    py: FloatArray,
    vx: FloatArray,
    vy: FloatArray,
    R: FloatArray,
    T: FloatArray,
    n: IntArray,
    t_in: FloatArray,
    t_out: FloatArray,
    in_root: BoolArray,
    out_root: BoolArray,
    dmin: FloatArray,
    tmin: FloatArray,
) -> None:
    """Closed form on contiguous 1-d columns; roots only computed for the rows that can hit."""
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
    dmin[:] = _norm(ex, ey)
    tmin[:] = tc
    # rows whose closest approach (over all time) could be inside R: the discriminant test
    cr = px * vy
    cr -= py * vx
    cr *= cr  # (p × v)²
    vR = v2 * (R * R)
    cand = np.flatnonzero((vR - cr > 8.0 * _EPS * (vR + cr)) | (v2 == 0.0))
    if cand.size == 0:
        return
    pxs, pys, Rs, Ts = px[cand], py[cand], R[cand], T[cand]
    v2s, pvs = v2[cand], pv[cand]
    dist0 = _norm(pxs, pys)
    c0 = (dist0 - Rs) * (dist0 + Rs)  # |p|² - R² without cancellation
    moving = v2s > 0.0
    static_neg = ~moving & (c0 < -_TOL_FACTOR * (dist0 * dist0 + Rs * Rs))
    disc = np.where(moving, vR[cand] - cr[cand], 0.0)  # |v|²R² - (p×v)² (Lagrange)
    sq = np.sqrt(disc)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        q = -(pvs + np.copysign(sq, pvs))
        ra = q / v2s
        rb = c0 / q
    r1 = np.fmin(ra, rb)
    r2 = np.fmax(ra, rb)
    inside = moving & (r2 > 0.0) & (r1 < Ts)
    lo = np.where(static_neg, 0.0, np.where(inside, np.maximum(r1, 0.0), np.nan))
    hi = np.where(static_neg, Ts, np.where(inside, np.minimum(r2, Ts), np.nan))
    n[cand] = (inside | static_neg).astype(np.int64)
    t_in[cand, 0] = lo
    t_out[cand, 0] = hi
    in_root[cand, 0] = inside & (r1 > 0.0)
    out_root[cand, 0] = inside & (r2 < Ts)


def _solve_quartic(
    idx: IntArray,
    p: FloatArray,
    v: FloatArray,
    a: FloatArray,
    R: FloatArray,
    T: FloatArray,
    np_: FloatArray,
    nv: FloatArray,
    na: FloatArray,
    n: IntArray,
    t_in: FloatArray,
    t_out: FloatArray,
    in_root: BoolArray,
    out_root: BoolArray,
    dmin: FloatArray,
    tmin: FloatArray,
) -> None:
    pp, vv, aa, RR, TT = p[idx], v[idx], a[idx], R[idx], T[idx]
    d0 = np_[idx]
    k = idx.size
    # ascending coefficients in s = τ / T
    Tk = np.stack([np.ones(k), TT, TT**2, TT**3, TT**4], axis=1)
    c = np.stack(
        [
            (d0 - RR) * (d0 + RR),
            2.0 * _dot(pp, vv),
            nv[idx] ** 2 + _dot(pp, aa),
            _dot(vv, aa),
            0.25 * na[idx] ** 2,
        ],
        axis=1,
    )
    b = c * Tk
    eabs = (
        np.stack(
            [
                d0 * d0 + RR * RR,
                2.0 * d0 * nv[idx],
                nv[idx] ** 2 + d0 * na[idx],
                nv[idx] * na[idx],
                0.25 * na[idx] ** 2,
            ],
            axis=1,
        )
        * Tk
    )

    # critical points of g on [0, 1]
    crit = _cubic_points(b[:, 1:] * np.arange(1.0, 5.0))
    crit = np.where(np.isfinite(crit), np.clip(crit, 0.0, 1.0), 0.0)
    S = np.sort(np.concatenate([np.zeros((k, 1)), np.ones((k, 1)), crit], axis=1), axis=1)
    g = _horner(b, S)
    tol = _TOL_FACTOR * _horner(eabs, S)
    neg = g < -tol

    # minimum distance: vector evaluation at the evaluation points
    tau = S * TT[:, None]
    dx = pp[:, 0:1] + vv[:, 0:1] * tau + 0.5 * aa[:, 0:1] * tau * tau
    dy = pp[:, 1:2] + vv[:, 1:2] * tau + 0.5 * aa[:, 1:2] * tau * tau
    dist = _norm(dx, dy)
    j = np.argmin(dist, axis=1)
    dmin[idx] = dist[np.arange(k), j]
    tmin[idx] = tau[np.arange(k), j]

    # roots: one per monotone piece whose ends differ in sign
    gaps = S.shape[1] - 1
    change = neg[:, :-1] != neg[:, 1:]
    rows, cols = np.nonzero(change)
    left_neg = neg[rows, cols]
    neg_end = np.where(left_neg, S[rows, cols], S[rows, cols + 1])
    pos_end = np.where(left_neg, S[rows, cols + 1], S[rows, cols])
    roots = np.full((k, gaps), np.nan)
    roots[rows, cols] = _polish_roots(b[rows], neg_end, pos_end)

    # events in increasing order: starts (non-neg -> neg) and ends (neg -> non-neg)
    start_ev = np.full((k, gaps + 1), np.nan)
    end_ev = np.full((k, gaps + 1), np.nan)
    start_ev[:, 0] = np.where(neg[:, 0], 0.0, np.nan)
    up = change & ~neg[:, :-1]
    down = change & neg[:, :-1]
    start_ev[:, 1:] = np.where(up, roots, np.nan)
    end_ev[:, :-1] = np.where(down, roots, np.nan)
    end_ev[:, -1] = np.where(neg[:, -1], 1.0, np.nan)
    start_ev.sort(axis=1)
    end_ev.sort(axis=1)
    cnt = np.isfinite(start_ev).sum(axis=1)
    cnt = np.minimum(cnt, MAX_INTERVALS)
    n[idx] = cnt
    w = min(MAX_INTERVALS, gaps + 1)
    si = start_ev[:, :w]
    so = end_ev[:, :w]
    t_in[idx, :w] = np.where(si == 1.0, TT[:, None], si * TT[:, None])
    t_out[idx, :w] = np.where(so == 1.0, TT[:, None], so * TT[:, None])
    in_root[idx, :w] = np.isfinite(si) & (si > 0.0)
    out_root[idx, :w] = np.isfinite(so) & (so < 1.0)
