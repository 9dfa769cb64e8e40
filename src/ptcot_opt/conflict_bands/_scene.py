"""The hazards seen from time ``t``, and the exact clearance of candidate own motions.

Times here are local: 0 is the bands' time ``t`` and ``T`` the look-ahead. Every intruder and
circle zone is a *point hazard*: a piecewise constant-acceleration motion (``k`` pieces on
``[0, T]``) and a required distance ``R`` (both radii, or the zone's radius plus the own
radius and the margins). Polygons are kept apart: their clearance is the certificate's
(:meth:`~ptcot_opt.hazards.Zone.window_clearance`).

A batch of candidate own motions is a set of ``m`` pieces per candidate on ``[ts, T]``
(:class:`OwnPieces`). The clearance of a (candidate, hazard) pair is the exact minimum over
the windows between both motions' breakpoints of the centre distance minus ``R``: on each
window the relative motion is ``d(τ) = p + v τ + a τ²/2`` and its minimum is at a window end or
at a real root of the cubic ``d·d' = 0``, evaluated in the vector form that is accurate to a
few ulps of the window's span (``detection._core``; ``formulations/bands.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._types import FloatArray, IntArray
from ..hazards import Traffic, Zone
from ..kinematics import Aircraft
from ..situation import Situation

_EPS = float(np.finfo(float).eps)


# --------------------------------------------------------------------------- distance
def _cubic_real(
    k0: FloatArray, k1: FloatArray, k2: FloatArray, k3: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Real roots (and the real part of a complex pair) of ``k0 + k1 s + k2 s² + k3 s³`` per
    row, as three arrays, NaN where missing; a leading term below 1e-13 of the others is
    dropped (the quadratic or linear roots then). No polish: the caller polishes on the
    vector form. Every formula runs on every row and ``where`` picks (masked subsets and
    2-d assignments are much slower than 1-d arithmetic here)."""
    scale = np.abs(k0) + np.abs(k1) + np.abs(k2) + np.abs(k3)
    cub = np.abs(k3) > 1e-13 * scale
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # the quadratic (or linear) rows
        a2 = np.where(np.abs(k2) > 1e-13 * scale, k2, 0.0)
        disc = k1 * k1 - 4.0 * a2 * k0
        sq = np.sqrt(np.maximum(disc, 0.0))
        qq = -0.5 * (k1 + np.copysign(sq, k1))
        lin = a2 == 0.0
        q1 = np.where(lin, -k0 / k1, np.where(disc >= 0.0, qq / a2, -k1 / (2.0 * a2)))
        q2 = np.where(lin | (disc < 0.0), np.nan, k0 / qq)
        # the cubic rows: depressed cubic y³ + P y + Q, trigonometric or Cardano
        k3s = np.where(cub, k3, 1.0)
        A, B, C = k2 / k3s, k1 / k3s, k0 / k3s
        P = B - A * A / 3.0
        Q = 2.0 * A * A * A / 27.0 - A * B / 3.0 + C
        dc = 0.25 * Q * Q + P * P * P / 27.0
        shift = -A / 3.0
        one = dc > 0.0
        u = np.cbrt(-0.5 * Q - np.copysign(np.sqrt(np.maximum(dc, 0.0)), Q))
        y = np.where(u != 0.0, u - P / (3.0 * u), 0.0)
        mag = np.sqrt(np.maximum(-P / 3.0, 0.0))
        arg = np.where(mag > 0.0, -Q / (2.0 * mag * mag * mag), 0.0)
        phi = np.arccos(np.minimum(np.maximum(arg, -1.0), 1.0)) / 3.0
        t0 = 2.0 * mag * np.cos(phi) + shift
        t1 = 2.0 * mag * np.cos(phi - 2.0 * np.pi / 3.0) + shift
        t2 = 2.0 * mag * np.cos(phi - 4.0 * np.pi / 3.0) + shift
        c0 = np.where(one, y + shift, t0)
        c1 = np.where(one, -0.5 * y + shift, t1)
        c2 = np.where(one, np.nan, t2)
    return np.where(cub, c0, q1), np.where(cub, c1, q2), np.where(cub, c2, np.nan)


def min_distance(p: FloatArray, v: FloatArray, a: FloatArray, T: FloatArray) -> FloatArray:
    """Exact minimum of ``|p + v τ + a τ²/2|`` over ``τ in [0, T]`` for each row (m, 2).

    The critical points are the real roots of the cubic ``d·d' = 0`` (closed form in
    ``s = τ/T``, then two Newton steps on the vector form ``d·d'``), and the distance is
    evaluated as a vector at them and at both ends. Rows without acceleration take the closed
    form of the closest approach. (Column by column: broadcasting a column against a matrix
    is several times slower than 1-d arithmetic.)
    """
    m = p.shape[0]
    if m == 0:
        return np.empty(0)
    px, py, vx, vy = p[:, 0], p[:, 1], v[:, 0], v[:, 1]
    ax, ay = a[:, 0], a[:, 1]
    if not (ax.any() or ay.any()):
        v2 = vx * vx + vy * vy
        tc = np.minimum(np.maximum(-(px * vx + py * vy) / np.maximum(v2, 1e-300), 0.0), T)
        ex, ey = px + vx * tc, py + vy * tc
        return np.sqrt(ex * ex + ey * ey)
    k0 = px * vx + py * vy
    k1 = (vx * vx + vy * vy + px * ax + py * ay) * T
    k2 = 1.5 * (vx * ax + vy * ay) * T * T
    k3 = 0.5 * (ax * ax + ay * ay) * T * T * T
    roots = _cubic_real(k0, k1, k2, k3)
    hx, hy = 0.5 * ax, 0.5 * ay
    ex, ey = px + T * (vx + T * hx), py + T * (vy + T * hy)
    best = np.minimum(px * px + py * py, ex * ex + ey * ey)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for s in roots:
            c = np.where(s == s, np.minimum(np.maximum(s, 0.0), 1.0), 0.0) * T
            for _ in range(2):
                ux, uy = vx + c * ax, vy + c * ay
                dx, dy = px + c * (vx + c * hx), py + c * (vy + c * hy)
                phi = dx * ux + dy * uy
                dphi = ux * ux + uy * uy + dx * ax + dy * ay
                cn = np.minimum(np.maximum(c - phi / dphi, 0.0), T)
                c = np.where(cn == cn, cn, c)
            dx, dy = px + c * (vx + c * hx), py + c * (vy + c * hy)
            best = np.minimum(best, dx * dx + dy * dy)
    return np.sqrt(best)


# --------------------------------------------------------------------------- hazards
@dataclass(frozen=True, slots=True)
class PointGroup:
    """Point hazards with the same number ``k`` of pieces on ``[0, T]``.

    ``index`` (G,) their positions among the situation's hazards; ``b`` (G, k+1) breakpoints
    (0 ... T); ``q, w, acc`` (G, k, 2) position, velocity and acceleration at each piece start;
    ``R`` (G,) the required distance; ``span`` (G,) the largest distance their motion spans
    over the look-ahead (for the rounding slack).
    """

    index: IntArray
    b: FloatArray
    q: FloatArray
    w: FloatArray
    acc: FloatArray
    R: FloatArray

    @property
    def k(self) -> int:
        return int(self.b.shape[1] - 1)


@dataclass(frozen=True, slots=True)
class PolygonHazard:
    index: int
    zone: Zone
    own_radius: float  # the own radius plus the planning margin (the zone adds its margin)


@dataclass(frozen=True, slots=True)
class Scene:
    """The situation seen from ``t`` over ``[0, T]`` (local times).

    ``p0, v0`` the own aircraft's state at ``t``; ``V`` its speed; ``groups`` the point hazards
    by piece count; ``polygons``; ``names`` and ``kinds`` of every hazard (situation order);
    ``R`` per hazard (NaN for polygons); ``cv`` per hazard: one piece of constant velocity (a
    closed form exists); ``reach`` per hazard: a bound of the distances involved (m).
    """

    t: float
    T: float
    p0: FloatArray
    v0: FloatArray
    V: float
    groups: tuple[PointGroup, ...]
    polygons: tuple[PolygonHazard, ...]
    names: tuple[str, ...]
    kinds: tuple[str, ...]
    R: FloatArray
    cv: NDArray[np.bool_]
    reach: FloatArray
    where: IntArray  # (n, 2): hazard -> (group, row), or (-1, polygon index)

    @property
    def n(self) -> int:
        return len(self.names)


def _traffic_pieces(
    tr: Traffic, t: float, T: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    traj = tr.trajectory
    inner = traj.t[(traj.t > t) & (traj.t < t + T)] - t
    b = np.concatenate([[0.0], inner, [T]])
    ts = t + b[:-1]
    return b, traj.position(ts), traj.velocity(ts), traj.acceleration(ts)


def build_scene(situation: Situation, t: float, T: float, margin: float = 0.0) -> Scene:
    """The hazards of ``situation`` from time ``t`` over a look-ahead ``T`` (s)."""
    own = situation.own
    p0, v0 = own.state_at(t)
    p0 = np.asarray(p0, dtype=float)
    r_own = own.radius
    n_h = situation.n_hazards
    n_int = len(situation.intruders)
    V = float(math.hypot(*v0))
    # one-piece point hazards, gathered in one pass: Aircraft intruders and circle zones
    one_idx: list[int] = []
    one_pva: list[tuple[float, ...]] = []
    one_R: list[float] = []
    multi: dict[int, list[tuple[int, FloatArray, FloatArray, FloatArray, FloatArray, float]]] = {}
    for i, x in enumerate(situation.intruders):
        if isinstance(x, Aircraft):
            one_idx.append(i)
            one_pva.append((*x.position, *x.velocity, *x.acceleration))
            one_R.append(r_own + x.radius + margin)
        else:
            b, q, w, acc = _traffic_pieces(x, t, T)
            item = (i, b, q, w, acc, r_own + x.radius + margin)
            multi.setdefault(b.size - 1, []).append(item)
    polys: list[PolygonHazard] = []
    reach = np.zeros(n_h)
    for j, z in enumerate(situation.zones):
        if z.kind == "circle":
            one_idx.append(n_int + j)
            one_pva.append((*z.centre, 0.0, 0.0, 0.0, 0.0))  # type: ignore[misc]
            one_R.append(float(z.radius) + r_own + z.margin + margin)  # type: ignore[arg-type]
        else:
            polys.append(PolygonHazard(n_int + j, z, r_own + margin))
            V_ = np.array(z.vertices)
            reach[n_int + j] = float(np.abs(V_ - p0).max()) + V * T + r_own + z.margin + margin
    groups: list[PointGroup] = []
    if one_idx:
        pva = np.array(one_pva, dtype=float)
        acc = pva[:, 4:6]
        q = pva[:, 0:2] + t * (pva[:, 2:4] + 0.5 * t * acc)
        w = pva[:, 2:4] + t * acc
        G = len(one_idx)
        b = np.zeros((G, 2))
        b[:, 1] = T
        groups.append(
            PointGroup(
                np.array(one_idx, dtype=np.int64), b, q[:, None], w[:, None], acc[:, None],
                np.array(one_R),
            )
        )  # fmt: skip
    for k in sorted(multi):
        items = multi[k]
        groups.append(
            PointGroup(
                index=np.array([it[0] for it in items], dtype=np.int64),
                b=np.array([it[1] for it in items]),
                q=np.array([it[2] for it in items]),
                w=np.array([it[3] for it in items]),
                acc=np.array([it[4] for it in items]),
                R=np.array([it[5] for it in items]),
            )
        )
    Rs = np.full(n_h, np.nan)
    cv = np.zeros(n_h, dtype=bool)
    where = np.full((n_h, 2), -1, dtype=np.int64)
    for gi, grp in enumerate(groups):
        where[grp.index, 0] = gi
        where[grp.index, 1] = np.arange(grp.index.size)
        Rs[grp.index] = grp.R
        if grp.k == 1:
            cv[grp.index] = ~np.any(grp.acc[:, 0, :] != 0.0, axis=1)
        speed = np.abs(grp.w).max(axis=(1, 2)) + np.abs(grp.acc).max(axis=(1, 2)) * T
        reach[grp.index] = np.abs(grp.q[:, 0] - p0).max(axis=1) + (V + speed) * T + grp.R
    for pi, ph in enumerate(polys):
        where[ph.index] = (-1, pi)
    return Scene(
        t=t,
        T=T,
        p0=p0,
        v0=np.asarray(v0, dtype=float),
        V=V,
        groups=tuple(groups),
        polygons=tuple(polys),
        names=situation.hazard_names,
        kinds=("intruder",) * n_int + ("zone",) * len(situation.zones),
        R=Rs,
        cv=cv,
        reach=reach,
        where=where,
    )


# --------------------------------------------------------------------------- own motions
@dataclass(frozen=True, slots=True)
class OwnPieces:
    """``C`` candidate own motions of ``m`` pieces each on ``[ob[:, 0], ob[:, m]]``.

    ``ob`` (C, m+1) breakpoints (non-decreasing; an empty piece has equal ends); ``op, ov, oa``
    (C, m, 2) position, velocity and acceleration at each piece start.
    """

    ob: FloatArray
    op: FloatArray
    ov: FloatArray
    oa: FloatArray

    @property
    def m(self) -> int:
        return int(self.ob.shape[1] - 1)

    @classmethod
    def straight(cls, p0: FloatArray, u: FloatArray, T: float) -> OwnPieces:
        """Straight flight at velocities ``u`` (C, 2) from ``p0`` over ``[0, T]``."""
        C = u.shape[0]
        ob = np.zeros((C, 2))
        ob[:, 1] = T
        return cls(ob, np.broadcast_to(p0, (C, 1, 2)).copy(), u[:, None, :], np.zeros((C, 1, 2)))


def _pair_windows(
    own: OwnPieces, c: IntArray, grp: PointGroup, g: IntArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, IntArray, NDArray[np.bool_]]:
    """Relative window states of each (candidate c[i], hazard g[i]) pair.

    Returns p, v, a (P, nw, 2), window lengths (P, nw), the own piece of each window (P, nw)
    and which windows are non-empty."""
    ob = own.ob[c]
    m, k = own.m, grp.k
    P = c.size
    if m == 1 and k == 1:  # one window per pair: no merging of breakpoints
        s0 = ob[:, 0]
        dh = s0[:, None]
        ha = grp.acc[g, 0]
        pb = grp.q[g, 0] + dh * (grp.w[g, 0] + dh * (0.5 * ha))
        vb = grp.w[g, 0] + dh * ha
        p = own.op[c, 0] - pb
        v = own.ov[c, 0] - vb
        a = own.oa[c, 0] - ha
        W = ob[:, 1] - s0
        io = np.zeros((P, 1), dtype=np.int64)
        return p[:, None], v[:, None], a[:, None], W[:, None], io, (W > 0.0)[:, None]
    hb = grp.b[g]
    if k > 1:
        inner = np.clip(hb[:, 1:k], ob[:, :1], ob[:, -1:])
        E = np.sort(np.concatenate([ob, inner], axis=1), axis=1)
    else:
        E = ob
    s, e = E[:, :-1], E[:, 1:]
    nw = s.shape[1]
    rows = np.arange(P)[:, None]
    if m > 1:
        io = (ob[:, None, 1:m] <= s[:, :, None]).sum(axis=2)
    else:
        io = np.zeros((P, nw), dtype=np.int64)
    if k > 1:
        jh = (hb[:, None, 1:k] <= s[:, :, None]).sum(axis=2)
    else:
        jh = np.zeros((P, nw), dtype=np.int64)
    do = (s - ob[rows, io])[..., None]
    cc = c[:, None]
    pa = own.op[cc, io] + do * (own.ov[cc, io] + do * (0.5 * own.oa[cc, io]))
    va = own.ov[cc, io] + do * own.oa[cc, io]
    gg = g[:, None]
    dh = (s - hb[rows, jh])[..., None]
    ha = grp.acc[gg, jh]
    pb = grp.q[gg, jh] + dh * (grp.w[gg, jh] + dh * (0.5 * ha))
    vb = grp.w[gg, jh] + dh * ha
    return pa - pb, va - vb, own.oa[cc, io] - ha, e - s, io, e > s


def clearance(scene: Scene, hazard: IntArray, own: OwnPieces, cand: IntArray) -> FloatArray:
    """Exact minimum clearance (m) of candidate ``cand[i]`` from hazard ``hazard[i]`` over its
    pieces; ``inf`` where the candidate has no non-empty piece."""
    out = np.full(hazard.size, np.inf)
    if hazard.size == 0:
        return out
    gsel, rsel = scene.where[hazard, 0], scene.where[hazard, 1]
    for gi, grp in enumerate(scene.groups):
        sel = np.flatnonzero(gsel == gi)
        if sel.size == 0:
            continue
        g = rsel[sel]
        p, v, a, W, _, ok = _pair_windows(own, cand[sel], grp, g)
        d = np.full(W.shape, np.inf)
        if np.any(ok):
            d[ok] = min_distance(p[ok], v[ok], a[ok], W[ok])
        out[sel] = d.min(axis=1) - grp.R[g]
    for pi, ph in enumerate(scene.polygons):
        sel = np.flatnonzero((gsel == -1) & (rsel == pi))
        if sel.size == 0:
            continue
        ci = cand[sel]
        lengths = np.diff(own.ob[ci], axis=1)  # (n, m)
        r, j = np.nonzero(lengths > 0.0)
        if r.size:
            vals = ph.zone.window_minima(
                own.op[ci[r], j], own.ov[ci[r], j], own.oa[ci[r], j], lengths[r, j],
                ph.own_radius,
            )  # fmt: skip
            res = np.full(sel.size, np.inf)
            np.minimum.at(res, r, vals)
            out[sel] = res
    return out


def piece_clearance(scene: Scene, own: OwnPieces) -> FloatArray:
    """The exact minimum clearance of one candidate (``own`` with C = 1) from every hazard on
    each of its pieces: (n_hazards, m); ``inf`` for empty pieces."""
    m = own.m
    out = np.full((scene.n, m), np.inf)
    for grp in scene.groups:
        G = grp.index.size
        c = np.zeros(G, dtype=np.int64)
        p, v, a, W, io, ok = _pair_windows(own, c, grp, np.arange(G))
        d = np.full(W.shape, np.inf)
        if np.any(ok):
            d[ok] = min_distance(p[ok], v[ok], a[ok], W[ok])
        res = np.full((G, m), np.inf)
        rows = np.repeat(np.arange(G), W.shape[1])
        np.minimum.at(res, (rows, io.ravel()), d.ravel())
        out[grp.index] = res - grp.R[:, None]
    lengths = np.diff(own.ob[0])
    j = np.flatnonzero(lengths > 0.0)
    for ph in scene.polygons:
        if j.size:
            out[ph.index, j] = ph.zone.window_minima(
                own.op[0, j], own.ov[0, j], own.oa[0, j], lengths[j], ph.own_radius
            )
    return out


def rounding_slack(scene: Scene) -> FloatArray:
    """An absolute bound (m) of the evaluation's rounding per hazard: a generous 1e3 ulps of
    the distances involved (the vector form is accurate to a few)."""
    return 1e3 * _EPS * (scene.reach + 1.0)
