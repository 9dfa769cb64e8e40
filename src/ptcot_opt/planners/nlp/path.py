"""nlp-path's NLP in stage-wise form (``formulations/nlp-path.md``): a point mass with
piecewise-constant acceleration vectors, exact dynamics, every bound for every instant."""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import numpy as np

from ..._types import FloatArray
from ...kinematics import Trajectory
from .setup import (
    Flight,
    Layout,
    Setup,
    Weights,
    hazard_param_size,
    hazard_params,
    hazard_rows,
    stages,
)

__all__ = ["POLY_ANGLES", "POLY_FACE", "PathForm"]

INF = np.inf
# nlp-path bounds |a| <= a_max by the inscribed regular 12-gon (facets at a_max cos(pi/12),
# 3.4 % conservative at worst): the box |ax|, |ay| <= a_face plus four more facet directions.
# Linear rows keep IPOPT fast (a quadratic |a|² row made it take ten times the iterations).
POLY_FACE = math.cos(math.pi / 12.0)
POLY_ANGLES = tuple(k * math.pi / 6.0 for k in (1, 2, 4, 5))
SMOOTH = 1e-2  # soft-min width (nondimensional v·a) in the nlp-path speed lower bound S_k
#: The along-track rows bound ``|a·v|/|v|`` by ``a_long_max`` times this (a relative inner slack,
#: so that a solution within the solver's constraint tolerance is within the bound itself).
LONG_SLACK = 1.0 - 1e-4
#: The recovering speed bound ``max(v_max, V - r t)`` is imposed times this (an inner slack:
#: the plan rides the bound while it slows, and a solution within the solver's tolerance,
#: measured 6e-9 relative above it, is then within the bound itself).
CAP_SLACK = 1.0 - 1e-6


class PathForm:
    """nlp-path, stage-wise: state (X, Y, VX, VY, E), control (AX, AY, θ_1..θ_P);
    p = [dt, w_ct, w_pk, w_lag, w_u, a_max, ω, cos Ψ, s_nom, a_long, hazards].

    Kind-major vector ``[X, Y, VX, VY (N+1 each), AX, AY (N each), E (N+1), θ (N per
    piece)]``; the natural vector (warm starts, decoding, and ``scp-path``'s guess) has one
    ``E``. Rows (kind-major): dynamics (5N: the four of the point mass and ``E_{k+1} = E_k``),
    |a| polygon (4N), |v_k|² <= v_max² (N), the speed lower bound S_k >= v_min² (N), turn rate
    (ω S_k)² - (v_k × a_k)² >= 0 (N), [heading (N) when Ψ < 90°], lag (1), separation (N per
    disc), peak cross-track epigraph (2N), separation from the polygon pieces (N per vertex),
    [the along-track bound at both ends of each step (4N) when ``Limits.a_long_max`` binds].
    """

    mode = "path"
    n_head = 10

    @staticmethod
    @cache
    def layout(
        N: int,
        heading_rows: bool,
        n_discs: int = 1,
        piece_sizes: tuple[int, ...] = (),
        long_rows: bool = False,
    ) -> Layout:
        n1 = stages(0, N + 1)
        u = stages(0, N)
        p1 = stages(1, N + 1)
        xb = [(n1, 0), (n1, 1), (n1, 2), (n1, 3), (u, 5), (u, 6), (n1, 4)]
        xb += [(u, 7 + j) for j in range(len(piece_sizes))]
        gb = [(u, j, True) for j in range(5)]
        gb += [(u, 5 + j, False) for j in range(len(POLY_ANGLES))]
        gb += [(p1, 9, False), (u, 10, False), (u, 11, False)]
        if heading_rows:
            gb.append((p1, 12, False))
        gb.append((stages(N, N + 1), 13, False))
        gb += [(p1, 14 + i, False) for i in range(n_discs)]
        gb += [(p1, 14 + n_discs, False), (p1, 15 + n_discs, False)]
        n_v = sum(piece_sizes)
        gb += [(u, 16 + n_discs + v, False) for v in range(n_v)]
        if long_rows:
            gb += [(u, 16 + n_discs + n_v + j, False) for j in range(4)]
        return Layout.of(xb, gb)

    @staticmethod
    def make(
        N: int,
        heading_rows: bool,
        n_discs: int = 1,
        piece_sizes: tuple[int, ...] = (),
        long_rows: bool = False,
    ) -> tuple[Any, ...]:
        import casadi as ca

        X, Y, VX, VY = (ca.SX.sym(n, N + 1) for n in ("X", "Y", "VX", "VY"))
        AX, AY = ca.SX.sym("AX", N), ca.SX.sym("AY", N)
        E = ca.SX.sym("E", N + 1)  # peak cross-track (epigraph variable), one copy per stage
        theta = [ca.SX.sym(f"theta{j}", N) for j in range(len(piece_sizes))]
        nh = PathForm.n_head
        P = ca.SX.sym("p", nh + hazard_param_size(N, n_discs, piece_sizes))
        dt, w_ct, w_pk, w_lag, w_u, amax, om, cpsi, s_nom, along = (P[i] for i in range(nh))
        v0x, v0y = VX[:-1], VY[:-1]
        PX = X[:-1] + dt * v0x + 0.5 * dt * dt * AX  # the position at t_{k+1}, stage-k terms
        PY = Y[:-1] + dt * v0y + 0.5 * dt * dt * AY
        dyn = ca.vertcat(
            X[1:] - X[:-1] - dt * v0x - 0.5 * dt * dt * AX,
            Y[1:] - Y[:-1] - dt * v0y - 0.5 * dt * dt * AY,
            VX[1:] - v0x - dt * AX,
            VY[1:] - v0y - dt * AY,
            E[1:] - E[:-1],
        )
        # |a| <= a_max by the inscribed 12-gon: the box bounds plus four facet directions
        poly = ca.vertcat(*[math.cos(th) * AX + math.sin(th) * AY for th in POLY_ANGLES])
        sp2 = VX * VX + VY * VY
        # |v(τ)|² on step k is >= |v_k|² + 2τ v_k·a_k (convexity), so >= |v_k|² + 2Δt min(0, z)
        # with z = v_k·a_k; S_k is a smooth lower bound of that (soft-min width SMOOTH).
        z = v0x * AX + v0y * AY
        S = sp2[:-1] + dt * (z - ca.sqrt(z * z + SMOOTH * SMOOTH))
        cross = v0x * AY - v0y * AX  # v × a, constant on a step
        turn = (om * S) ** 2 - cross * cross
        rows = [dyn, poly, sp2[1:], S, turn]
        if heading_rows:
            rows.append(VX[1:] - cpsi * ca.sqrt(sp2[1:]))
        lag = s_nom - X[N]
        discs, pieces = hazard_rows(ca, P, nh, N, n_discs, piece_sizes, X, Y, PX, PY, theta)
        rows += [lag, *discs, E[1:] - Y[1:], E[1:] + Y[1:], *pieces]
        if long_rows:
            # |a·v| <= a_long |v| at both ends of the step: a·v/|v| is monotone along a step
            # of constant a, so the ends bound it everywhere (formulations/nlp-path.md); the
            # unsquared rows (|v| >= v_min > 0) converge where the squared ones stalled
            a2 = AX * AX + AY * AY
            z1 = z + dt * a2  # v_(k+1)·a_k
            sp2_1 = sp2[:-1] + 2.0 * dt * z + dt * dt * a2  # |v_(k+1)|², stage-k terms
            lim0, lim1 = along * ca.sqrt(sp2[:-1]), along * ca.sqrt(sp2_1)
            rows += [lim0 - z, lim0 + z, lim1 - z1, lim1 + z1]
        f = (
            w_ct * ca.sumsqr(Y[1:]) / N
            + w_pk * E[0] * E[0]
            + w_lag * lag * lag
            + w_u * ca.sumsqr(ca.vertcat(AX, AY)) / (amax * amax * N)
        )
        lay = PathForm.layout(N, heading_rows, n_discs, piece_sizes, long_rows)
        w = ca.vertcat(X, Y, VX, VY, AX, AY, E, *theta)
        g = ca.vertcat(*rows)
        return w[lay.px.tolist()], P, f, g[lay.pg.tolist()], lay.equality.tolist()

    @staticmethod
    def structure(s: Setup) -> tuple[bool, int, tuple[int, ...], bool]:
        lim = s.limits
        return (lim.max_heading_change < 0.5 * math.pi, *s.structure, lim.long_bound)

    @staticmethod
    def params(s: Setup, margins: tuple[float, ...], w: Weights) -> FloatArray:
        lim = s.limits
        acc_unit = s.V * s.V / s.L
        om = 0.0 if lim.turn_rate_max is None else lim.turn_rate_max * s.L / s.V
        head = [
            s.dth,
            w.w_cross_track,
            w.w_peak,
            w.w_lag,
            w.w_effort / s.kappa,
            lim.a_max / acc_unit,
            om,
            math.cos(lim.max_heading_change),
            s.s_nom,
            lim.a_along * LONG_SLACK / acc_unit,
        ]
        return np.concatenate([head, hazard_params(s, margins)])

    @staticmethod
    def bounds(s: Setup, fixed_arrival: bool = False) -> tuple[FloatArray, ...]:
        N, lim = s.N, s.limits
        n1 = N + 1
        heading_rows, n_discs, sizes, long_rows = PathForm.structure(s)
        n_theta = N * len(sizes)
        lbx = np.full(5 * n1 + 2 * N + n_theta, -INF)
        ubx = np.full(5 * n1 + 2 * N + n_theta, INF)
        iX, iY, iVX, iVY, iAX, iAY = 0, n1, 2 * n1, 3 * n1, 4 * n1, 4 * n1 + N
        iE = 4 * n1 + 2 * N
        lbx[iE] = 0.0
        v_lo = lim.speed_bounds(s.V)[0]
        lo2 = (v_lo / s.V) ** 2
        if not heading_rows:  # Ψ >= 90°: vx >= v_min cos Ψ suffices (exact at 90°: vx >= 0)
            lbx[iVX : iVX + n1] = (v_lo / s.V) * math.cos(lim.max_heading_change)
        hi_k, v_end = PathForm.speed_caps(s)
        fixed = {iX: 0.0, iY: 0.0, iVX: 1.0, iVY: 0.0, iY + N: 0.0, iVX + N: v_end, iVY + N: 0.0}
        for i, val in fixed.items():
            lbx[i] = ubx[i] = val
        acc_unit = s.V * s.V / s.L
        a_face = lim.a_max / acc_unit * POLY_FACE
        lbx[iAX : iAY + N] = -a_face
        ubx[iAX : iAY + N] = a_face
        lbx[iAX : iAX + s.k_start] = ubx[iAX : iAX + s.k_start] = 0.0
        lbx[iAY : iAY + s.k_start] = ubx[iAY : iAY + s.k_start] = 0.0
        turn_lo = -INF if lim.turn_rate_max is None else 0.0
        lag_lo, lag_hi = (0.0, 0.0) if fixed_arrival else (-INF, INF)
        npoly = len(POLY_ANGLES) * N
        lo = [np.zeros(5 * N), np.full(npoly, -a_face), np.full(N, -INF), np.full(N, lo2)]
        hi = [np.zeros(5 * N), np.full(npoly, a_face), hi_k * hi_k, np.full(N, INF)]
        lo.append(np.full(N, turn_lo))
        hi.append(np.full(N, INF))
        if heading_rows:
            lo.append(np.zeros(N))
            hi.append(np.full(N, INF))
        n_sep = N * (n_discs + 2 + sum(sizes) + (4 if long_rows else 0))
        lo += [np.array([lag_lo]), np.zeros(n_sep)]
        hi += [np.array([lag_hi]), np.full(n_sep, INF)]
        lay = PathForm.layout(N, heading_rows, n_discs, sizes, long_rows)
        lbg, ubg = np.concatenate(lo), np.concatenate(hi)
        return lay.to_stages(lbx), lay.to_stages(ubx), lbg[lay.pg], ubg[lay.pg]

    @staticmethod
    def speed_caps(s: Setup) -> tuple[FloatArray, float]:
        """The bound of ``|v_k|``, k = 1..N (units of V), and the end speed ``|v_N|``.

        Without a recovery: ``v_max`` and ``V`` (the nominal velocity). While the own aircraft
        slows back from above ``v_max`` (``s.t_rec > 0``, :attr:`Limits.overspeed_decay`)
        the bound is ``b(t_k) = max(v_max, V - r t_k)`` and the plan ends at ``b(T)``, the
        nominal's speed. ``|v(τ)| - b(τ)`` is convex on a step inside either part of ``b``
        (``|v|`` is convex, ``b`` linear), so the ends bound it. On the step that holds the
        kink ``t_rec`` the end's bound is lowered by ``a_along (t_(k+1) - t_rec)``: the speed
        changes by at most ``a_along`` per second (the along-track rows, or ``|a| <= a_max``),
        so ``|v(t_rec)| <= v_max`` too, and the step is bounded on both of its parts."""
        N, lim = s.N, s.limits
        v_lo, v_hi = lim.speed_bounds(s.V)
        if s.t_rec == 0.0:
            return np.full(N, v_hi / s.V), 1.0
        t = s.times[1:]
        b = lim.v_max_at(t, s.V, s.V) * CAP_SLACK
        k = int(np.searchsorted(t, s.t_rec))  # the first sample at or after the kink
        if k < N and t[k] > s.t_rec:  # (not below the middle of the bounds, for a step
            # so long that a_along Δt is most of them; the certificate still checks it)
            b[k] = max(v_hi * CAP_SLACK - lim.a_along * (t[k] - s.t_rec), 0.5 * (v_lo + v_hi))
        return b / s.V, float(b[-1] / s.V)

    @staticmethod
    def guess(s: Setup, traj: Flight) -> FloatArray:
        """The natural vector ``[X, Y, VX, VY, AX, AY, E, θ]`` resampled from ``traj``.

        While the own aircraft slows back to ``v_max`` (``s.t_rec > 0``) the starts are
        constant-speed paths (the pairwise rule's, nlp-heading's) flown at ``V``: ``traj``
        is sampled at ``τ(t) = d(t)/V`` (``d`` the recovering nominal distance,
        :meth:`Setup.distance`) with its velocity scaled by ``d'(t)/V``, the same path
        flown at the nominal's speed profile."""
        tau, scale = s.start_times, s.nominal_speed(s.times) / s.V
        X, Y = s.local(traj.position(tau))
        VX, VY = s.vec_local(traj.velocity(tau) * scale[:, None], s.V)
        VX[0], VY[0] = 1.0, 0.0
        VX[-1], VY[-1] = PathForm.speed_caps(s)[1], 0.0
        acc_unit = s.V * s.V / s.L
        AX, AY = np.diff(VX) / s.dth, np.diff(VY) / s.dth
        amax = s.limits.a_max / acc_unit * POLY_FACE
        mag = np.hypot(AX, AY)
        scale = np.where(mag > amax, amax / np.maximum(mag, 1e-300), 1.0)
        AX, AY = AX * scale, AY * scale
        AX[: s.k_start] = AY[: s.k_start] = 0.0
        theta = s.piece_angles(X[1:], Y[1:]).ravel()
        return np.concatenate([X, Y, VX, VY, AX, AY, [np.abs(Y).max()], theta])

    @staticmethod
    def stagewise(s: Setup, nat: FloatArray) -> FloatArray:
        n = 4 * (s.N + 1) + 2 * s.N
        kind = np.concatenate([nat[:n], np.full(s.N + 1, nat[n]), nat[n + 1 :]])
        return PathForm.layout(s.N, *PathForm.structure(s)).to_stages(kind)

    @staticmethod
    def natural(s: Setup, w: FloatArray) -> FloatArray:
        N = s.N
        kind = PathForm.layout(N, *PathForm.structure(s)).to_kinds(w)
        n = 4 * (N + 1) + 2 * N
        return np.concatenate([kind[: n + 1], kind[n + N + 1 :]])

    @staticmethod
    def decode(s: Setup, w: FloatArray) -> Trajectory:
        N = s.N
        n1 = N + 1
        x = PathForm.natural(s, w)
        AX, AY = x[4 * n1 : 4 * n1 + N], x[4 * n1 + N : 4 * n1 + 2 * N]
        acc = s.world_vec(AX, AY, s.V * s.V / s.L)
        own = s.sit.own
        return Trajectory.from_controls(own.p, own.v, s.times, acc, name=own.name)

    @staticmethod
    def peak_turn_rate(s: Setup, w: FloatArray) -> float:
        return math.nan  # computed exactly from the trajectory (measures.measure)
