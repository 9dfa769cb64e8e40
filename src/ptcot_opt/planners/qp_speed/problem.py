"""What the speed problem is: the sampled :class:`SpeedProblem` of one encounter (grid, overlap
windows, planning radius, separation samples) and its exact objective.

The own aircraft keeps its nominal straight path ``origin + s u`` and only its speed profile
changes. :func:`build_problem` samples an encounter on a grid from the reaction time to the
horizon, finds the exact overlap windows where the planning circle cuts the path, and puts
separation samples (:class:`Rows`) inside them. :func:`profile_cost` evaluates the objective
of a profile exactly. How the problem becomes Clarabel's matrices is
:mod:`~ptcot_opt.planners.qp_speed.assemble`; the maths is in ``formulations/qp-speed.md``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...exceptions import FormulationError
from ...kinematics import Trajectory
from ...situation import Encounter, Limits
from ..rules.speed import path_windows

__all__ = [
    "AFTER",
    "A_GUESS",
    "BEFORE",
    "MAX_STEPS",
    "OBJECTIVES",
    "ORDER_NAME",
    "Rows",
    "SpeedProblem",
    "build_problem",
    "cross2",
    "grid_profile",
    "inflation_guess",
    "intruder_bounds",
    "problem_rows",
    "profile_cost",
    "sample_inflation",
]

FloatArray = NDArray[Any]  # float64 arrays (loose alias: numpy's dtype inference is noisy)
IntArray = NDArray[Any]  # int64 arrays

BEFORE, AFTER = 1, -1
ORDER_NAME = {BEFORE: "before", AFTER: "after"}
OBJECTIVES = ("default", "min-peak")
MAX_STEPS = 4000
"""Largest grid: a longer horizon gets a coarser step ``h = T / MAX_STEPS`` (``dt`` grows)."""


@dataclass(frozen=True, slots=True)
class SpeedProblem:
    """One encounter's sampled speed problem, in deviation form (see :func:`build_structure`).

    Grid ``t_k = t_r + k h``, ``k = 0..N``, from the reaction time to ``t_end`` (the horizon,
    or earlier on a long horizon: the speed is then held from ``t_end`` on). Separation
    rows sit at the sample times ``row_tau`` (``substeps`` per step inside the overlap
    windows): ``row_k`` is the step holding the sample, ``row_d`` its offset as a fraction of
    ``h``, ``row_lo``/``row_hi`` the arc-length interval that the planning circle covers on the
    path there (m from the own start point) and ``row_window`` its overlap window.
    ``forced[w]`` is the order that the nominal flight before ``t_r`` already fixes (or 0).
    ``radius`` is the planning radius: ``rU + rT + margin + buffer + inflation``.
    """

    t: FloatArray
    h: float
    t_r: float
    horizon: float
    v0: float
    a_nom: float
    v_lo: float
    v_hi: float
    a_max: float
    V: float
    radius: float
    inflation: float
    origin: FloatArray
    direction: FloatArray
    intruder: Trajectory
    windows: tuple[tuple[float, float], ...] = ()
    forced: tuple[int, ...] = ()
    row_tau: FloatArray = field(default_factory=lambda: np.empty(0))
    row_k: IntArray = field(default_factory=lambda: np.empty(0, dtype=np.int64))
    row_d: FloatArray = field(default_factory=lambda: np.empty(0))
    row_lo: FloatArray = field(default_factory=lambda: np.empty(0))
    row_hi: FloatArray = field(default_factory=lambda: np.empty(0))
    row_window: IntArray = field(default_factory=lambda: np.empty(0, dtype=np.int64))
    infeasible: str = ""
    coarsened: str = ""  # why the grid step is larger than dt, or ""

    @property
    def t_end(self) -> float:
        """The grid's last time; after it the plan holds its speed to the horizon."""
        return float(self.t[-1])

    @property
    def tail(self) -> float:
        """``H - t_end`` (s): the held tail, 0 when the grid reaches the horizon."""
        return self.horizon - self.t_end

    @property
    def N(self) -> int:
        return int(self.t.size - 1)

    @property
    def T(self) -> float:
        return self.horizon - self.t_r

    @property
    def s_nom(self) -> FloatArray:
        return self.s_nom_at(self.t)

    @property
    def v_nom(self) -> FloatArray:
        return self.v0 + self.a_nom * self.t

    def s_nom_at(self, tau: ArrayLike) -> FloatArray:
        """Nominal along-track distance at any times (m)."""
        tau = np.asarray(tau, dtype=float)
        return self.v0 * tau + 0.5 * self.a_nom * tau * tau

    def chord(self, tau: ArrayLike) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
        """``(s_lo, s_hi, cuts)``: the path interval inside the planning circle at times tau."""
        rel = self.intruder.position(np.atleast_1d(np.asarray(tau, dtype=float))) - self.origin
        u = self.direction
        along = rel @ u
        cross = u[0] * rel[:, 1] - u[1] * rel[:, 0]
        cuts = np.abs(cross) < self.radius
        half = np.sqrt(np.maximum(self.radius * self.radius - cross * cross, 0.0))
        return np.where(cuts, along - half, np.nan), np.where(cuts, along + half, np.nan), cuts

    def row_bounds(self, sides: IntArray) -> FloatArray:
        """Bound on ``s - s_nom`` of each separation row for the given sides (m)."""
        s_nom = self.s_nom_at(self.row_tau)
        return np.where(sides == BEFORE, self.row_hi - s_nom, self.row_lo - s_nom)

    def order_sides(self, orders: Sequence[int]) -> IntArray:
        """Per-row sides of an order (one side per window)."""
        return np.asarray(orders, dtype=np.int64)[self.row_window]

    def window_of(self, tau: FloatArray) -> IntArray:
        out = np.full(tau.shape, -1, dtype=np.int64)
        for w, (lo, hi) in enumerate(self.windows):
            out[(tau > lo) & (tau < hi)] = w
        return out


def cross2(u: FloatArray, w: FloatArray) -> float:
    return float(u[0] * w[1] - u[1] * w[0])


def intruder_bounds(
    intruder: Trajectory, windows: Sequence[tuple[float, float]], pad: float, H: float
) -> tuple[float, float]:
    """Largest intruder speed and acceleration (m/s, m/s²) over the windows padded by ``pad``
    (exact: on a constant-acceleration piece the speed is convex in time, so its largest value
    is at a piece end or a window end). 0 without windows."""
    ts: list[FloatArray] = []
    bps = intruder.windows(H)
    for lo, hi in windows:
        a, b = max(0.0, lo - pad), min(H, hi + pad)
        inner = bps[(bps > a) & (bps < b)]
        ts.append(np.concatenate([[a, b], inner, np.maximum(inner - 1e-9 * (1.0 + H), a)]))
    if not ts:
        return 0.0, 0.0
    tt = np.concatenate(ts)
    return (
        float(np.max(np.hypot(*intruder.velocity(tt).T))),
        float(np.max(np.hypot(*intruder.acceleration(tt).T))),
    )


def sample_inflation(R: float, spacing: float, v_rel: float, a_rel: float) -> float:
    """Radius increase that makes samples ``spacing`` apart safe in between (m).

    ``f = d²`` has ``f'' = 2|v_rel|² + 2 r·a_rel <= 2 v_rel² + 2 d a_rel``; with
    ``f >= R_p²`` at both ends of a step, ``f >= R_p² - f''_max spacing²/8`` inside it, so
    ``R_p = sqrt(R² + f''_max spacing²/8)`` keeps ``d >= R`` (d near R_p: an estimate used only
    to save certification rounds; the exact certificate decides).
    """
    d = R + v_rel * spacing
    M = 2.0 * v_rel * v_rel + 2.0 * d * a_rel
    return math.sqrt(R * R + M * spacing * spacing / 8.0) - R


A_GUESS = 2.0
"""The own acceleration (m/s²) the first inflation assumes at most (``Limits``' default)."""


def inflation_guess(
    v0: float, a_nom: float, H: float, v_hi: float, a_max: float
) -> tuple[float, float]:
    """The own speed and acceleration bounds (m/s, m/s²) of the first inflation guess: at most
    the limits, and at most twice the nominal speed (the default ``v_max``) and ``A_GUESS``.

    Capped, so that relaxing ``v_max`` or ``a_max`` never enlarges the planning circle (a
    relaxed limit must never lose a plan); a plan that moves faster is certified exactly, and
    re-planned with the inflation of its own motion if it fails (:meth:`QPSpeed.plan`).
    """
    v_own = min(v_hi, max(2.0 * v0, abs(v0 + a_nom * H)))
    return v_own, min(a_max, max(A_GUESS, abs(a_nom)))


def build_problem(
    encounter: Encounter,
    limits: Limits,
    *,
    dt: float = 1.0,
    buffer: float = 0.01,
    substeps: int = 4,
    inflate: bool = True,
    inflation: float | None = None,
) -> SpeedProblem:
    """Sample ``encounter`` on a grid of step <= ``dt`` from ``reaction_time`` to the horizon.

    The grid has ``N = min(ceil(T / dt), MAX_STEPS)`` steps of ``h = T / N``: a horizon too
    long for ``dt`` gets a coarser step, and a horizon shorter than ``dt`` one step. The
    planning circle has radius ``rU + rT + limits.margin + buffer``, plus, when ``inflate``, the
    ``inflation`` given or else the first guess of :func:`sample_inflation` (own speed and
    acceleration of :func:`inflation_guess`, the intruder's largest speed and acceleration
    near the overlap windows); ``buffer`` (m) absorbs the solver's
    tolerance, so a plan tight on the circle is still certified against ``rU + rT``. Inside the
    overlap windows separation is sampled ``substeps`` times per step.
    """
    own = encounter.own
    H = encounter.horizon
    v0 = own.speed
    u = own.v / v0
    a_vec = own.a
    a_nom = float(a_vec @ u)
    if abs(cross2(u, a_vec)) > 1e-9 * max(1.0, float(np.hypot(*a_vec))):
        raise FormulationError(
            "own.acceleration: qp-speed keeps the nominal straight path, so the own "
            "acceleration must be along its velocity (got a cross-track component)"
        )
    v_lo, v_hi = limits.speed_bounds(v0)
    t_r = float(limits.reaction_time)
    infeasible = ""
    if t_r >= H:
        infeasible = f"reaction_time={t_r:g} s is not before the horizon {H:g} s"
        t_r = H - min(dt, 0.5 * H)
    intruder = encounter.intruder_trajectory()
    origin = own.p
    R0 = encounter.required_separation + limits.margin + buffer
    t_end = H
    coarsened = ""
    if (H - t_r) / dt > MAX_STEPS + 1e-9 and a_nom == 0.0:
        # a long horizon: grid the conflict and as long again to recover, at dt if the
        # steps allow, and hold the speed from t_end on (exact in the objective)
        wide = path_windows(intruder, origin, u, 2.0 * R0, H)
        last = max([t_r, *(hi for _, hi in wide)])
        t_end = min(H, max(t_r + 2.0 * (last - t_r) + dt, t_r + MAX_STEPS * dt))
    for _ in range(2):
        N = min(max(1, math.ceil((t_end - t_r) / dt - 1e-9)), MAX_STEPS)
        h = (t_end - t_r) / N
        t = t_r + h * np.arange(N + 1)
        infl = 0.0
        if inflate and inflation is not None:
            infl = float(inflation)
        elif inflate:  # the first guess: see inflation_guess
            near = path_windows(intruder, origin, u, R0, H)
            v_int, a_int = intruder_bounds(intruder, near, h, H)
            v_own, a_own = inflation_guess(v0, a_nom, H, v_hi, limits.a_max)
            infl = sample_inflation(R0, h / substeps, v_own + v_int, a_own + a_int)
        R = R0 + infl
        wins = path_windows(intruder, origin, u, R, H)
        if t_end >= H or all(hi < t_end for _, hi in wins):
            break
        t_end = H  # the circle still cuts the path at the grid's end: grid the horizon
    if h > dt * (1.0 + 1e-9):
        coarsened = (
            f"the grid step was coarsened from dt={dt:g} s to h={h:.4g} s so that "
            f"[{t_r:g}, {t_end:.6g}] s has at most MAX_STEPS={MAX_STEPS} steps"
        )
    base = SpeedProblem(
        t=t,
        h=h,
        t_r=t_r,
        horizon=H,
        v0=v0,
        a_nom=a_nom,
        v_lo=v_lo,
        v_hi=v_hi,
        a_max=limits.a_max,
        V=max(v0, 1.0),
        radius=R,
        inflation=infl,
        origin=origin,
        direction=u,
        intruder=intruder,
        windows=tuple(wins),
    )
    # separation rows: substeps per step, kept where the circle cuts the path, after t_r
    frac = np.arange(substeps) / substeps
    tau: FloatArray = np.append((t[:-1, None] + h * frac[None, :]).ravel(), t[-1])
    ks: IntArray = np.append(np.repeat(np.arange(N), substeps), N)
    ds: FloatArray = np.append(np.tile(frac, N), 0.0)
    keep = tau > t_r
    tau, ks, ds = tau[keep], ks[keep], ds[keep]
    win = base.window_of(tau)
    inside = win >= 0
    tau, ks, ds, win = tau[inside], ks[inside], ds[inside], win[inside]
    s_lo, s_hi, cuts = base.chord(tau)
    tau, ks, ds, win, s_lo, s_hi = tau[cuts], ks[cuts], ds[cuts], win[cuts], s_lo[cuts], s_hi[cuts]
    # orders fixed by the nominal flight before the reaction time (no change possible there)
    forced: list[int] = []
    for lo, hi in wins:
        if lo > t_r:
            forced.append(0)
            continue
        tt = np.linspace(lo, min(hi, t_r), 65)
        slo, shi, c = base.chord(tt)
        sn = base.s_nom_at(tt)
        side = np.where(sn >= shi, BEFORE, np.where(sn <= slo, AFTER, 2))[c]
        if np.any(side == 2) or (np.any(side == BEFORE) and np.any(side == AFTER)):
            bad = tt[c][int(np.argmax(side != side[0]))] if side.size else lo
            infeasible = infeasible or (
                f"the planning circle already covers the own position near t={bad:.2f} s, "
                f"before reaction_time={t_r:g} s: no speed change can help"
            )
            forced.append(0)
        else:
            forced.append(int(side[0]) if side.size else 0)
    if not infeasible and not (v_lo <= v0 + a_nom * t_r <= v_hi):
        infeasible = (
            f"the nominal speed at reaction_time, {v0 + a_nom * t_r:.2f} m/s, is outside "
            f"[v_min, v_max] = [{v_lo:g}, {v_hi:g}] m/s"
        )
    return replace(
        base,
        forced=tuple(forced),
        row_tau=tau,
        row_k=ks.astype(np.int64),
        row_d=ds,
        row_lo=s_lo,
        row_hi=s_hi,
        row_window=win,
        infeasible=infeasible,
        coarsened=coarsened,
    )


# --------------------------------------------------------------------------- separation rows
@dataclass(frozen=True, slots=True)
class Rows:
    """Separation rows: step ``k``, offset ``d`` (fraction of h), side, bound on ``s - s_nom``."""

    k: IntArray
    d: FloatArray
    side: IntArray
    bound: FloatArray
    tau: FloatArray

    @staticmethod
    def empty() -> Rows:
        z = np.empty(0)
        zi = np.empty(0, dtype=np.int64)
        return Rows(zi, z, zi, z, z)

    def __add__(self, other: Rows) -> Rows:
        return Rows(
            np.concatenate([self.k, other.k]),
            np.concatenate([self.d, other.d]),
            np.concatenate([self.side, other.side]),
            np.concatenate([self.bound, other.bound]),
            np.concatenate([self.tau, other.tau]),
        )

    def __len__(self) -> int:
        return int(self.k.size)


def problem_rows(prob: SpeedProblem, sides: IntArray) -> Rows:
    """The problem's separation rows with the given per-row sides (0: row unused)."""
    sides = np.asarray(sides, dtype=np.int64)
    use = sides != 0
    bound = prob.row_bounds(sides)
    return Rows(prob.row_k[use], prob.row_d[use], sides[use], bound[use], prob.row_tau[use])


# --------------------------------------------------------------------------- evaluation
def grid_profile(prob: SpeedProblem, alpha: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Exact ``(sigma, e)`` on the grid from the acceleration deviations."""
    h = prob.h
    e = np.concatenate([[0.0], np.cumsum(alpha * h)])
    ds = e[:-1] * h + 0.5 * alpha * h * h
    sigma = np.concatenate([[0.0], np.cumsum(ds)])
    return sigma, e


def profile_cost(prob: SpeedProblem, alpha: FloatArray, *, w_a: float, w_T: float) -> float:
    r"""The default objective :math:`J` of a profile given by its acceleration deviations.

    Exact for piecewise-constant acceleration: see :func:`build_structure`.
    """
    sigma, e = grid_profile(prob, alpha)
    h, V, T = prob.h, prob.V, prob.T
    speed = h / 3.0 * float(np.sum(e[:-1] ** 2 + e[:-1] * e[1:] + e[1:] ** 2))
    acc = h * float(np.sum(alpha**2))
    L = prob.tail  # the held tail: e constant, no acceleration, the lag keeps growing
    speed += e[-1] ** 2 * L
    lag = sigma[-1] + e[-1] * L
    return speed / (V * V * T) + w_a * acc / (prob.a_max**2 * T) + w_T * (lag / (V * T)) ** 2
