"""nlp-heading's NLP in stage-wise form (``formulations/nlp-heading.md``): the nominal speed
profile (constant, or the slowing back from above ``v_max``), piecewise-constant headings,
exact polyline dynamics."""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np

from ..._types import FloatArray
from ...kinematics import Trajectory
from ...situation import DEFAULT_TURN_RATE_MAX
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

__all__ = ["HeadingForm"]

INF = np.inf


class HeadingForm:
    """nlp-heading, stage-wise: state (X, Y, Q, E), control (ψ, θ_1..θ_P); p = [dt, w_ct, w_pk,
    w_lag, w_u, ω_ref, D_0..D_(N-1), hazards (:func:`~.setup.hazard_params`)], ``D_k`` the
    length of step k (units of L): ``V Δt``, or the recovering nominal's (:meth:`steps`).

    ``Q_k`` is the previous step's heading (``Q_0 = 0``, ``Q_{k+1} = ψ_k``), so that the turn
    row ``ψ_k - Q_k`` is local to a stage, and ``E_k`` (``E_{k+1} = E_k``) carries the peak
    cross-track epigraph variable through the stages. ``θ_j`` is the angle of the separating
    direction from polygon piece ``j`` at ``t_{k+1}``. Kind-major vector: ``[ψ (N), X, Y, Q, E
    (N+1 each), θ (N per piece)]``; the "natural" vector (warm starts, decoding) is ``[ψ (N),
    X (N+1), Y (N+1), E, θ (N per piece)]``.
    """

    mode = "heading"
    n_head = 6

    @staticmethod
    def structure(s: Setup) -> tuple[int, tuple[int, ...]]:
        return s.structure

    @staticmethod
    @cache
    def layout(N: int, n_discs: int = 1, piece_sizes: tuple[int, ...] = ()) -> Layout:
        n1 = stages(0, N + 1)
        u = stages(0, N)
        p1 = stages(1, N + 1)
        xb = [(u, 4), (n1, 0), (n1, 1), (n1, 2), (n1, 3)]
        xb += [(u, 5 + j) for j in range(len(piece_sizes))]
        gb = [(u, 0, True), (u, 1, True), (u, 2, True), (u, 3, True), (u, 4, False)]
        gb += [(p1, 5 + i, False) for i in range(n_discs)]
        gb += [(p1, 5 + n_discs, False), (p1, 6 + n_discs, False)]
        gb += [(u, 7 + n_discs + v, False) for v in range(sum(piece_sizes))]
        return Layout.of(xb, gb)

    @staticmethod
    def make(N: int, n_discs: int = 1, piece_sizes: tuple[int, ...] = ()) -> tuple[Any, ...]:
        import casadi as ca

        psi = ca.SX.sym("psi", N)
        X = ca.SX.sym("X", N + 1)
        Y = ca.SX.sym("Y", N + 1)
        Q = ca.SX.sym("Q", N + 1)  # previous heading
        E = ca.SX.sym("E", N + 1)  # peak cross-track (epigraph variable), one copy per stage
        theta = [ca.SX.sym(f"theta{j}", N) for j in range(len(piece_sizes))]
        nh = HeadingForm.n_head
        P = ca.SX.sym("p", nh + N + hazard_param_size(N, n_discs, piece_sizes))
        dt, w_ct, w_pk, w_lag, w_u, w_ref = (P[i] for i in range(nh))
        D = P[nh : nh + N]  # the step lengths
        dpsi = psi - Q[:-1]
        PX = X[:-1] + D * ca.cos(psi)  # the position at t_{k+1}, in stage-k variables
        PY = Y[:-1] + D * ca.sin(psi)
        discs, pieces = hazard_rows(ca, P, nh + N, N, n_discs, piece_sizes, X, Y, PX, PY, theta)
        lag = ca.sum1(D) - X[N]
        f = (
            w_ct * ca.sumsqr(Y[1:]) / N
            + w_pk * E[0] * E[0]
            + w_lag * lag * lag
            + w_u * ca.sumsqr(dpsi / (w_ref * dt)) / N
        )
        g = ca.vertcat(
            X[1:] - X[:-1] - D * ca.cos(psi),
            Y[1:] - Y[:-1] - D * ca.sin(psi),
            Q[1:] - psi,
            E[1:] - E[:-1],
            dpsi,
            *discs,
            E[1:] - Y[1:],
            E[1:] + Y[1:],
            *pieces,
        )
        lay = HeadingForm.layout(N, n_discs, piece_sizes)
        w = ca.vertcat(psi, X, Y, Q, E, *theta)
        return w[lay.px.tolist()], P, f, g[lay.pg.tolist()], lay.equality.tolist()

    @staticmethod
    def params(s: Setup, margins: tuple[float, ...], w: Weights) -> FloatArray:
        lim = s.limits
        rate = DEFAULT_TURN_RATE_MAX if lim.turn_rate_max is None else lim.turn_rate_max
        w_ref = rate * (s.L / s.V)
        head = [s.dth, w.w_cross_track, w.w_peak, w.w_lag, w.w_effort / s.kappa, w_ref]
        return np.concatenate([head, HeadingForm.steps(s), hazard_params(s, margins)])

    @staticmethod
    def steps(s: Setup) -> FloatArray:
        """The length of each step (units of L): ``V Δt``, or, while the own aircraft slows
        back to ``v_max`` (``s.t_rec > 0``), what the recovering nominal covers in it
        (:meth:`Setup.distance`): nlp-heading flies the nominal's speed profile and chooses
        the headings."""
        if s.t_rec == 0.0:
            return np.full(s.N, s.dth)
        return np.diff(s.distance(s.times)) / s.L

    @staticmethod
    def bounds(s: Setup, fixed_arrival: bool = False) -> tuple[FloatArray, ...]:
        N, lim = s.N, s.limits
        n1 = N + 1
        n_discs, sizes = s.structure
        n_theta = N * len(sizes)
        psi_max = lim.max_heading_change
        lbx = np.concatenate([np.full(N, -psi_max), np.full(4 * n1 + n_theta, -INF)])
        ubx = np.concatenate([np.full(N, psi_max), np.full(4 * n1 + n_theta, INF)])
        lbx[: s.k_start] = ubx[: s.k_start] = 0.0  # no manoeuvre before the reaction time
        lbx[N - 1] = ubx[N - 1] = 0.0  # nominal heading on the last step
        iX, iY, iQ, iE = N, N + n1, N + 2 * n1, N + 3 * n1
        for i in (iX, iY, iQ, iY + N):  # start at the origin on the nominal heading; y_N = 0
            lbx[i] = ubx[i] = 0.0
        lbx[iE] = 0.0
        step = INF if lim.turn_rate_max is None else lim.turn_rate_max * s.dt
        n_sep = N * (n_discs + 2 + sum(sizes))
        lbg = np.concatenate([np.zeros(4 * N), np.full(N, -step), np.zeros(n_sep)])
        ubg = np.concatenate([np.zeros(4 * N), np.full(N, step), np.full(n_sep, INF)])
        lay = HeadingForm.layout(N, n_discs, sizes)
        return lay.to_stages(lbx), lay.to_stages(ubx), lbg[lay.pg], ubg[lay.pg]

    @staticmethod
    def guess(s: Setup, traj: Flight) -> FloatArray:
        """The natural vector that flies ``traj``'s headings at constant speed (and the
        separating directions of its positions)."""
        X, Y = s.local(traj.position(s.start_times))
        psi = np.arctan2(np.diff(Y), np.diff(X))
        psi = np.clip(psi, -s.limits.max_heading_change, s.limits.max_heading_change)
        psi[: s.k_start] = 0.0
        psi[-1] = 0.0
        D = HeadingForm.steps(s)
        Xi = np.concatenate([[0.0], np.cumsum(D * np.cos(psi))])
        Yi = np.concatenate([[0.0], np.cumsum(D * np.sin(psi))])
        theta = s.piece_angles(Xi[1:], Yi[1:]).ravel()
        return np.concatenate([psi, Xi, Yi, [np.abs(Yi).max()], theta])

    @staticmethod
    def stagewise(s: Setup, nat: FloatArray) -> FloatArray:
        N = s.N
        n_theta = N * len(s.pieces)
        psi, rest = nat[:N], nat[N : 3 * N + 2]
        E, theta = nat[3 * N + 2], nat[3 * N + 3 : 3 * N + 3 + n_theta]
        Q = np.concatenate([[0.0], psi])
        kind = np.concatenate([psi, rest, Q, np.full(N + 1, E), theta])
        return HeadingForm.layout(N, *s.structure).to_stages(kind)

    @staticmethod
    def natural(s: Setup, w: FloatArray) -> FloatArray:
        N = s.N
        kind = HeadingForm.layout(N, *s.structure).to_kinds(w)
        head = N + 2 * (N + 1)
        return np.concatenate([kind[:head], [kind[N + 3 * (N + 1)]], kind[N + 4 * (N + 1) :]])

    @staticmethod
    def decode(s: Setup, w: FloatArray) -> Trajectory:
        psi = HeadingForm.natural(s, w)[: s.N]
        u = s.world_vec(np.cos(psi), np.sin(psi), 1.0)  # unit heading of each step
        t = s.times
        if s.t_rec == 0.0:
            v = s.V * u
            p = s.sit.own.p + np.vstack([np.zeros(2), np.cumsum(v * s.dt, axis=0)[:-1]])
            return Trajectory(t=t, p=p, v=v, a=np.zeros_like(v), name=s.sit.own.name)
        # the recovering nominal's speed along each step's heading: slowing at
        # overspeed_decay up to t_rec (a breakpoint of its own), then v_max
        tk = np.union1d(t[:-1], [s.t_rec]) if s.t_rec < s.T else t[:-1]
        k = np.searchsorted(t, tk, side="right") - 1
        speed = s.nominal_speed(tk)
        r = float(s.limits.overspeed_decay or 0.0)
        slowing = (tk < s.t_rec)[:, None]
        uk = u[k]
        v, a = speed[:, None] * uk, np.where(slowing, -r * uk, 0.0)
        edges = np.append(tk, s.T)
        dist = np.diff(s.distance(edges))
        p = s.sit.own.p + np.vstack([np.zeros(2), np.cumsum(dist[:, None] * uk, axis=0)[:-1]])
        return Trajectory(t=edges, p=p, v=v, a=a, name=s.sit.own.name)

    @staticmethod
    def peak_turn_rate(s: Setup, w: FloatArray) -> float:
        psi = HeadingForm.natural(s, w)[: s.N]
        return float(np.abs(np.diff(np.concatenate([[0.0], psi]))).max() / s.dt)
