"""qp-speed: the optimal speed profile along the fixed nominal path, as convex QPs over orders.

The own aircraft keeps its nominal straight path and only its speed profile changes (the
thesis's speed change command, §4.4, made optimal). Once the *passing order* of every overlap
window is fixed (pass *before* the intruder's circle or *after* it), separation at each sampled
time is a linear bound on the along-track distance, so each order is one convex QP (an LP for
``objective="min-peak"``), solved with Clarabel on matrices assembled here directly. The best
certified order is the answer. The maths is in :func:`build_structure` and in
``formulations/qp-speed.md``.

Every plan is certified in continuous time with the exact :func:`~ptcot_opt.certify.verify`;
where separation is lost between two samples, the lost times are added as samples and the QP is
solved again (``stats.rounds``). Only a certified plan is ``optimal`` or ``feasible``.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from ...certify import Certificate, verify
from ...detection.single import detect
from ...exceptions import FormulationError
from ...kinematics import Trajectory
from ...planning import (
    DEFAULT_TIME_LIMIT,
    Deadline,
    Encounter,
    Limits,
    Manoeuvre,
    NoManoeuvre,
    Plan,
    SolveStats,
    Status,
    available_methods,
)
from ..rules.speed import envelope_gaps, path_windows, proof_tolerance, ramp_distance

__all__ = [
    "CLARABEL_STATUS",
    "QPSpeed",
    "Rows",
    "SpeedProblem",
    "SpeedProfile",
    "build_problem",
    "build_structure",
    "problem_rows",
    "profile_cost",
    "solve_sides",
    "speed_envelope_proof",
    "speed_peak",
    "window_violations",
]

FloatArray = NDArray[Any]  # float64 arrays (loose alias: numpy's dtype inference is noisy)
IntArray = NDArray[Any]  # int64 arrays

BEFORE, AFTER = 1, -1
ORDER_NAME = {BEFORE: "before", AFTER: "after"}
OBJECTIVES = ("default", "min-peak")
_SHRINK = 1e-6  # relative back-off of v and a bounds, so solver tolerance never exceeds a limit
MAX_STEPS = 4000
"""Largest grid: a longer horizon gets a coarser step ``h = T / MAX_STEPS`` (``dt`` grows)."""
_SOLVER_TIME = 10.0  # Clarabel's own time limit per solve (s), within the remaining budget

# Clarabel SolverStatus name -> our status (one table; anything else is a solver error)
CLARABEL_STATUS: dict[str, Status] = {
    "Solved": Status.OPTIMAL,
    "AlmostSolved": Status.FEASIBLE,
    "PrimalInfeasible": Status.INFEASIBLE,
    "AlmostPrimalInfeasible": Status.INFEASIBLE,
    "DualInfeasible": Status.SOLVER_ERROR,  # unbounded: impossible for a bounded QP
    "AlmostDualInfeasible": Status.SOLVER_ERROR,
    "MaxIterations": Status.SOLVER_ERROR,
    "MaxTime": Status.SOLVER_ERROR,
    "NumericalError": Status.SOLVER_ERROR,
    "InsufficientProgress": Status.SOLVER_ERROR,
    "Unsolved": Status.SOLVER_ERROR,
    "CallbackTerminated": Status.SOLVER_ERROR,
}


def map_status(raw: str) -> Status:
    """Our :class:`Status` for a Clarabel status name (unknown names: solver error)."""
    return CLARABEL_STATUS.get(raw, Status.SOLVER_ERROR)


# --------------------------------------------------------------------------- manoeuvre
@dataclass(frozen=True, slots=True)
class SpeedProfile(Manoeuvre):
    """A speed profile along the nominal path (piecewise constant acceleration).

    Attributes
    ----------
    times, speeds : the profile's breakpoints (s) and the speed there (m/s); the speed is
        linear in between and constant after the last time.
    peak_change : ``max_t |v(t) - v_nom(t)|`` (m/s), exact (the profile is piecewise linear).
    speed_change : the signed change at the peak (m/s): > 0 faster, < 0 slower.
    arrival_delay : arrival at the goal (projected on the path) minus the nominal arrival (s).
    lag : distance behind the nominal position at the horizon (m; < 0 means ahead).
    orders : per overlap window, ``"before"`` or ``"after"`` the intruder's circle.
    windows : the overlap windows ``(t_in, t_out)`` (s) where the planning circle cuts the path.
    objective : ``"default"`` or ``"min-peak"``; ``cost`` is the default objective's value
        (dimensionless, see :func:`profile_cost`).
    reference : the ``thesis-speed`` result on the same encounter when it was run (status,
        peak_change, arrival_delay, min_separation, message), else None.
    """

    kind: str = "speed-profile"
    times: tuple[float, ...] = ()
    speeds: tuple[float, ...] = ()
    peak_change: float = 0.0
    speed_change: float = 0.0
    arrival_delay: float = 0.0
    lag: float = 0.0
    orders: tuple[str, ...] = ()
    windows: tuple[tuple[float, float], ...] = ()
    objective: str = "default"
    cost: float = 0.0
    reference: Mapping[str, Any] | None = None


# --------------------------------------------------------------------------- the sampled problem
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


def _cross2(u: FloatArray, w: FloatArray) -> float:
    return float(u[0] * w[1] - u[1] * w[0])


_windows = path_windows  # the exact overlap windows (shared with thesis-speed's proof)


def _intruder_bounds(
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


def _inflation(R: float, spacing: float, v_rel: float, a_rel: float) -> float:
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
    ``inflation`` given or else the first guess of :func:`_inflation` (own speed and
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
    if abs(_cross2(u, a_vec)) > 1e-9 * max(1.0, float(np.hypot(*a_vec))):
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
        wide = _windows(intruder, origin, u, 2.0 * R0, H)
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
            near = _windows(intruder, origin, u, R0, H)
            v_int, a_int = _intruder_bounds(intruder, near, h, H)
            v_own, a_own = inflation_guess(v0, a_nom, H, v_hi, limits.a_max)
            infl = _inflation(R0, h / substeps, v_own + v_int, a_own + a_int)
        R = R0 + infl
        wins = _windows(intruder, origin, u, R, H)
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


# --------------------------------------------------------------------------- QP structure
@dataclass(frozen=True, slots=True)
class _Structure:
    """The cached pieces of one (N, objective): the fixed rows of A as triplets, P's pattern.

    Columns: ``σ_1..σ_N`` (0..N-1), ``e_1..e_N`` (N..2N-1), then ``z`` for min-peak
    (``σ_0 = e_0 = 0`` are the fixed initial state and are not variables). ``fixed`` holds the
    dynamics (zero cone, ``n_zero`` rows) and the acceleration rows; the speed rows (``v_*``)
    and the min-peak rows are added per solve, where only the speed rows that the acceleration
    bound can reach are kept.
    """

    N: int
    objective: str
    n: int
    n_zero: int
    fixed: tuple[IntArray, IntArray, FloatArray]  # (row, col, value) of the fixed rows
    n_fixed: int
    rows: Mapping[str, slice]
    P_pattern: sp.csc_matrix
    P_terms: tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]
    build_time: float


_CACHE: dict[tuple[int, str, bool], _Structure] = {}


def build_structure(N: int, objective: str = "default", held: bool = False) -> _Structure:
    r"""Assemble (once per grid size and objective) the fixed part of the speed QP's matrices.

    **Variables** (deviation form, scaled): on the grid :math:`t_k = t_r + k h`,
    :math:`\sigma_k = s_k - s^{nom}_k` and :math:`e_k = v_k - v^{nom}_k` for k = 1..N (at
    k = 0 both are zero: the nominal state at the reaction time, eq. 4.18), divided by
    :math:`D = a_{max} h^2` and :math:`U = a_{max} h` so that every coefficient is O(1). The
    acceleration deviation of step k is not a variable: it is
    :math:`\alpha_k = a_k - a_{nom} = (e_{k+1} - e_k)/h`. In physical units the constraints
    are:

    * exact dynamics for piecewise-constant acceleration (thesis eq. 3.13 on each step):
      :math:`s_{k+1} = s_k + v_k h + a_k h^2/2 = s_k + h (v_k + v_{k+1})/2`, from the nominal
      state at :math:`t_r` (eq. 4.18: no change before :math:`t_r`);
    * :math:`v_{min} \le v_k \le v_{max}` (eq. 4.16-4.17; exact in continuous time, since v is
      piecewise linear) and :math:`|a_k| \le a_{max}`;
    * separation (added per order by :func:`solve_sides`): at a sample
      :math:`\tau = t_k + \delta` where the intruder's circle of radius
      :math:`r_U + r_T + margin` covers :math:`[s^{lo}(\tau), s^{hi}(\tau)]` of the path,
      *before* is :math:`s(\tau) \ge s^{hi}(\tau)` and *after* is
      :math:`s(\tau) \le s^{lo}(\tau)`, with the exact
      :math:`s(\tau) = s_k + v_k\delta + a_k\delta^2/2` (the circle-overlap test of §3.3,
      eq. 3.23, made linear by the fixed order).

    **Objective** (dimensionless, exact integrals of the piecewise-linear speed):

    .. math::

        J = \frac{1}{V^2 T}\int_{t_r}^{H} (v - v_{nom})^2\,dt
          + \frac{w_a}{a_{max}^2 T}\int_{t_r}^{H} (a - a_{nom})^2\,dt
          + w_T \Big(\frac{s_{nom}(H) - s(H)}{V T}\Big)^2,

    :math:`V` the nominal speed, :math:`T = H - t_r`. With ``objective="min-peak"`` an extra
    variable :math:`z \ge |v_k - v^{nom}_k|` is minimised (an LP; the speed is piecewise
    linear, so the sampled peak is the continuous one), then :math:`J` is minimised among the
    plans within that peak. See ``formulations/qp-speed.md``.
    """
    key = (int(N), objective, bool(held))
    if key in _CACHE:
        return _CACHE[key]
    t0 = time.perf_counter()
    n = 2 * N + (1 if objective == "min-peak" else 0)
    iS = np.arange(N)  # sigma_1..sigma_N
    iE = N + np.arange(N)  # e_1..e_N
    r_idx: list[IntArray] = []
    c_idx: list[IntArray] = []
    vals: list[FloatArray] = []
    rows: dict[str, slice] = {}

    def add(rr: Any, cc: Any, vv: Any) -> None:
        arr = np.asarray(rr, dtype=np.int64)
        r_idx.append(arr)
        c_idx.append(np.asarray(cc, dtype=np.int64))
        vals.append(np.broadcast_to(np.asarray(vv, dtype=float), arr.shape).astype(float))

    k = np.arange(N)
    k1 = np.arange(1, N)  # steps whose start state is a variable
    # zero cone: sigma_{k+1} - sigma_k - (e_k + e_{k+1})/2 = 0 (scaled; sigma_0 = e_0 = 0)
    add(k, iS[k], 1.0)
    add(k1, iS[k1 - 1], -1.0)
    add(k, iE[k], -0.5)
    add(k1, iE[k1 - 1], -0.5)
    rows["dyn"] = slice(0, N)
    n_zero = N
    # nonnegative cone (A x <= b): alpha_k = e_{k+1} - e_k within the acceleration bounds
    r = N
    for name, sign in (("a_hi", 1.0), ("a_lo", -1.0)):
        add(r + k, iE[k], sign)
        add(r + k1, iE[k1 - 1], -sign)
        rows[name] = slice(r, r + N)
        r += N
    rr = np.concatenate(r_idx)
    cc = np.concatenate(c_idx)
    vv = np.concatenate(vals)
    order = np.lexsort((cc, rr))
    # P (upper triangle), 1/2 x'Px: speed integral, acceleration, terminal lag.
    # exact: int over a step of e^2 = h/3 (e_k^2 + e_k e_{k+1} + e_{k+1}^2); with e_0 = 0
    # the first step contributes e_1^2 / 3 only. alpha_k^2 = (e_{k+1} - e_k)^2.
    diag_e = np.full(N, 4.0 / 3.0)
    diag_e[-1] = 2.0 / 3.0
    diag_a = np.full(N, 4.0)
    diag_a[-1] = 2.0
    # with a held tail (held=True) also (sigma_N, e_N): the lag at H is sigma_N + e_N L
    extra = [iE[-1]] if held else []
    pr = np.concatenate([iE, iE[:-1], [iS[-1]], [iS[-1]] * len(extra)])
    pc = np.concatenate([iE, iE[1:], [iS[-1]], extra])
    m = pr.size
    term_e = np.concatenate([diag_e, np.full(N - 1, 1.0 / 3.0), np.zeros(m - 2 * N + 1)])
    term_a = np.concatenate([diag_a, np.full(N - 1, -2.0), np.zeros(m - 2 * N + 1)])
    term_T = np.zeros(m)
    term_T[2 * N - 1] = 2.0
    term_se = np.zeros(m)
    if held:
        term_se[2 * N] = 1.0
    term_ee = np.zeros(m)
    term_ee[N - 1] = 1.0  # e_N's diagonal
    # the permutation from our coordinate order to CSC order: new weights cost one gather
    P_idx = sp.csc_matrix((np.arange(pr.size, dtype=float) + 1.0, (pr, pc)), shape=(n, n))
    P_idx.sort_indices()
    perm = P_idx.data.astype(np.int64) - 1
    struct = _Structure(
        N=N,
        objective=objective,
        n=n,
        n_zero=n_zero,
        fixed=(rr[order], cc[order], vv[order]),
        n_fixed=r,
        rows=rows,
        P_pattern=P_idx,
        P_terms=(term_e[perm], term_a[perm], term_T[perm], term_se[perm], term_ee[perm]),
        build_time=time.perf_counter() - t0,
    )
    _CACHE[key] = struct
    return struct


# --------------------------------------------------------------------------- one solve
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


@dataclass(frozen=True, slots=True)
class QPSolution:
    """One solve of the sampled QP (physical units).

    ``status`` maps Clarabel's verdict (:data:`CLARABEL_STATUS`); for an infeasibility verdict
    ``verified`` says whether its Farkas certificate was checked and holds
    (:func:`_farkas_holds`): only then is the sampled problem proven infeasible.
    """

    status: Status
    raw_status: str
    sigma: FloatArray  # s - s_nom on the grid (m)
    e: FloatArray  # v - v_nom on the grid (m/s)
    alpha: FloatArray  # a - a_nom per step (m/s²)
    value: float  # the peak (m/s) for min-peak, else nan (costs come from profile_cost)
    iterations: int
    build_time: float
    solve_time: float
    verified: bool = False
    attempts: int = 1


_INFEASIBLE_RAW = ("PrimalInfeasible", "AlmostPrimalInfeasible")
# the ladder of attempts: fast; iterative refinement with tight infeasibility tolerances (a
# false "PrimalInfeasible" at iteration 1 on long, nearly redundant rows is resolved there);
# the same without equilibration (a different scaling of the same problem)
_LADDER: tuple[dict[str, Any], ...] = (
    {},
    {"iterative_refinement_enable": True, "tol_infeas_abs": 1e-12, "tol_infeas_rel": 1e-12},
    {
        "iterative_refinement_enable": True,
        "tol_infeas_abs": 1e-12,
        "tol_infeas_rel": 1e-12,
        "equilibrate_enable": False,
    },
)
_RANK = {"Solved": 0, "AlmostSolved": 1, "PrimalInfeasible": 2, "AlmostPrimalInfeasible": 3}


def _settings(refine: bool = False, time_limit: float = _SOLVER_TIME, **extra: Any) -> Any:
    """Clarabel settings. Iterative refinement of the KKT solves is off on the first attempt:
    on these well-scaled, banded QPs it halves the solve time and changes nothing measurable
    (same objective to 6 digits on every thesis case); a solve that does not reach
    ``Solved`` is retried (see :func:`_run_clarabel`)."""
    import clarabel

    st = clarabel.DefaultSettings()
    st.verbose = False
    st.presolve_enable = True
    st.iterative_refinement_enable = refine
    st.max_iter = 200
    st.time_limit = max(1e-3, min(_SOLVER_TIME, time_limit))
    st.max_threads = 1  # qdldl is serial; no thread pool to start
    for k, v in extra.items():
        setattr(st, k, v)
    return st


@dataclass(slots=True)
class _Run:
    raw: str = "NotRun"
    x: FloatArray | None = None
    z: FloatArray | None = None
    iterations: int = 0
    setup: float = 0.0
    solve: float = 0.0
    attempts: int = 0


def _run_clarabel(
    P: sp.csc_matrix,
    q: FloatArray,
    A: sp.csc_matrix,
    b: FloatArray,
    n_zero: int,
    deadline: Deadline | None = None,
) -> _Run:
    """Set up and solve; any backend failure becomes a status.

    The attempts of :data:`_LADDER` run in turn until one is ``Solved`` (or the ``deadline``
    expires; each attempt gets the remaining time); the best verdict is kept (solved, almost
    solved, infeasible, then the last failure) and the times and iterations are summed.
    """
    out = _Run()
    best: tuple[int, str, FloatArray | None, FloatArray | None] | None = None
    for extra in _LADDER:
        remaining = deadline.remaining() if deadline is not None else _SOLVER_TIME
        if out.attempts and remaining <= 0.0:
            break
        out.attempts += 1
        t0 = time.perf_counter()
        try:
            import clarabel

            cones = [clarabel.ZeroConeT(n_zero), clarabel.NonnegativeConeT(A.shape[0] - n_zero)]
            settings = _settings(bool(extra), remaining, **extra)
            solver = clarabel.DefaultSolver(P, q, A, b, cones, settings)
        except BaseException as exc:  # pyo3 panics derive from BaseException
            if isinstance(exc, (KeyboardInterrupt, SystemExit)):
                raise
            out.setup += time.perf_counter() - t0
            out.raw = f"SetupError: {type(exc).__name__}: {exc}"
            return out
        t1 = time.perf_counter()
        out.setup += t1 - t0
        try:
            sol = solver.solve()
            raw = str(sol.status)
            x = np.asarray(sol.x, dtype=float)
            z = np.asarray(sol.z, dtype=float)
            out.iterations += int(sol.iterations)
        except BaseException as exc:
            if isinstance(exc, (KeyboardInterrupt, SystemExit)):
                raise
            raw, x, z = f"SolveError: {type(exc).__name__}: {exc}", None, None
        out.solve += time.perf_counter() - t1
        rank = _RANK.get(raw, 9)
        if best is None or rank < best[0] or (rank == 9 and best[0] == 9):
            best = (rank, raw, x, z)
        if raw == "Solved":
            break
    if best is not None:
        _, out.raw, out.x, out.z = best
    return out


def _farkas_holds(
    A: sp.csc_matrix, b: FloatArray, n_zero: int, z: FloatArray | None, box: FloatArray
) -> bool:
    """Whether ``z`` proves ``{x : A x + s = b, s_zero = 0, s_rest >= 0, |x| <= box}`` empty.

    For such an ``x``, ``z'b = z'A x + z's >= (A'z)'x >= -|A'z|'box`` when the inequality part
    of ``z`` is non-negative (it is clipped to be). So ``z'b + |A'z|'box < 0`` (with a margin
    far above rounding) is a proof; every feasible point of the sampled QP lies in ``box``
    (see :func:`_box`), so the sampled problem is then infeasible.
    """
    if z is None or z.size != A.shape[0] or not np.all(np.isfinite(z)):
        return False
    z = z.copy()
    z[n_zero:] = np.maximum(z[n_zero:], 0.0)
    r = A.T @ z
    lhs = float(b @ z) + float(np.abs(r) @ box)
    scale = float(np.abs(b) @ np.abs(z)) + float(np.abs(A).T @ np.abs(z) @ box)
    return lhs < -1e-9 * scale


def _box(prob: SpeedProblem, n: int) -> FloatArray:
    """Bounds on the scaled variables that every feasible point satisfies (a feasible
    ``min-peak`` problem has a feasible point with ``z = max |e|``): ``|e_k| <= E`` since
    ``v_min <= v_k <= v_max`` (directly, or through the acceleration bound for the dropped
    speed rows), ``|e_k| <= (a_max + |a_nom|)(t_k - t_r)`` since ``e_0 = 0``, and ``σ_k`` is
    at most the integral of the bound on ``|e|``."""
    N, h, amax = prob.N, prob.h, prob.a_max
    vn = prob.v_nom
    dev = np.maximum(prob.v_hi - vn, vn - prob.v_lo)
    e_b = np.minimum(dev, (amax + abs(prob.a_nom)) * (prob.t - prob.t_r))
    e_b[0] = 0.0
    s_b = np.cumsum(0.5 * h * (e_b[:-1] + e_b[1:]))
    out = np.full(n, float(np.max(e_b)) / (amax * h))  # the min-peak variable z
    out[:N] = s_b / (amax * h * h)
    out[N : 2 * N] = e_b[1:] / (amax * h)
    return out * (1.0 + 1e-9)


def solve_sides(
    prob: SpeedProblem,
    rows: Rows,
    *,
    objective: str = "default",
    w_a: float = 0.01,
    w_T: float = 0.1,
    peak_cap: float | None = None,
    deadline: Deadline | None = None,
) -> QPSolution:
    """Solve the sampled QP with the separation ``rows`` (see :func:`problem_rows`).

    An order is one side for every row of a window; any per-row pattern is accepted (the
    brute-force test enumerates them). ``peak_cap`` (m/s) bounds ``|v - v_nom|`` (the second
    stage of ``min-peak``). Clarabel gets the ``deadline``'s remaining time.
    """
    t0 = time.perf_counter()
    N, h, amax = prob.N, prob.h, prob.a_max
    U = amax * h
    span = prob.v_hi - prob.v_lo
    v_hi = prob.v_hi - _SHRINK * span
    v_lo = prob.v_lo + _SHRINK * span
    vn = prob.v_nom[1:]
    up = (v_hi - vn) / U
    lo = (vn - v_lo) / U
    if peak_cap is not None:
        up, lo = np.minimum(up, peak_cap / U), np.minimum(lo, peak_cap / U)
        k_up = k_lo = np.arange(N)
    else:  # a speed bound the acceleration bound cannot reach by t_k is redundant: drop it
        reach = amax * (prob.t[1:] - prob.t_r)
        v_r = prob.v_nom[0]
        k_up = np.flatnonzero(v_r + reach >= v_hi)
        k_lo = np.flatnonzero(v_r - reach <= v_lo)
    t_build = time.perf_counter() - t0
    run, t_asm, verified = _solve_once(
        prob, rows, objective, w_a, w_T, up, lo, k_up, k_lo, deadline
    )
    t_build += t_asm
    status = map_status(run.raw)
    x = run.x
    if x is None or status not in (Status.OPTIMAL, Status.FEASIBLE):
        z = np.zeros(N + 1)
        return QPSolution(
            status,
            run.raw,
            z,
            z,
            np.zeros(N),
            math.inf,
            run.iterations,
            t_build + run.setup,
            run.solve,
            verified,
            run.attempts,
        )
    sigma = np.concatenate([[0.0], x[:N]]) * amax * h * h
    e_hat = np.concatenate([[0.0], x[N : 2 * N]])
    alpha = np.diff(e_hat) * amax
    value = float(x[-1] * U) if objective == "min-peak" else math.nan
    return QPSolution(
        status,
        run.raw,
        sigma,
        e_hat * U,
        alpha,
        value,
        run.iterations,
        t_build + run.setup,
        run.solve,
        False,
        run.attempts,
    )


def _solve_once(
    prob: SpeedProblem,
    rows: Rows,
    objective: str,
    w_a: float,
    w_T: float,
    up: FloatArray,
    lo: FloatArray,
    k_up: IntArray,
    k_lo: IntArray,
    deadline: Deadline | None = None,
) -> tuple[_Run, float, bool]:
    """Assemble the QP with the speed rows ``k_up``/``k_lo`` and run Clarabel
    (:func:`_run_clarabel`): ``(run, assembly time, infeasibility verified)``."""
    t0 = time.perf_counter()
    N, h, amax = prob.N, prob.h, prob.a_max
    struct = build_structure(N, objective, prob.tail > 0.0)
    D, U = amax * h * h, amax * h
    c2 = (U / prob.V) ** 2
    fr, fc, fv = struct.fixed
    a_hi = amax * (1.0 - _SHRINK)
    b_fixed = np.zeros(struct.n_fixed)
    b_fixed[struct.rows["a_hi"]] = (a_hi - prob.a_nom) / amax
    b_fixed[struct.rows["a_lo"]] = (a_hi + prob.a_nom) / amax
    # speed rows: +-e_k <= bound (column N + k - 1 holds e_k, k = 1..N)
    r = struct.n_fixed
    n_up, n_lo = k_up.size, k_lo.size
    parts_r = [fr, r + np.arange(n_up), r + n_up + np.arange(n_lo)]
    parts_c = [fc, N + k_up, N + k_lo]
    parts_v = [fv, np.ones(n_up), -np.ones(n_lo)]
    parts_b = [b_fixed, up[k_up], lo[k_lo]]
    r += n_up + n_lo
    if objective == "min-peak":  # +-e_k - z <= 0
        kk = np.arange(N)
        for sign in (1.0, -1.0):
            parts_r += [r + kk, r + kk]
            parts_c += [N + kk, np.full(N, 2 * N)]
            parts_v += [np.full(N, sign), np.full(N, -1.0)]
            parts_b.append(np.zeros(N))
            r += N
    # separation rows: sgn * (sigma_k + (d - d^2/2) e_k + d^2/2 e_{k+1}) <= sgn * bound / D,
    # i.e. s(t_k + d h) = s_k + v_k d h + a_k (d h)^2 / 2 with a_k = (v_{k+1} - v_k) / h
    m = len(rows)
    sgn = np.where(rows.side == BEFORE, -1.0, 1.0)
    j = np.arange(m)
    k, d = rows.k, rows.d
    on_s = k >= 1  # sigma_0 = e_0 = 0
    on_e0 = on_s & (d > 0.0)
    on_e1 = d > 0.0
    parts_r += [r + j[on_s], r + j[on_e0], r + j[on_e1]]
    parts_c += [k[on_s] - 1, N + k[on_e0] - 1, N + k[on_e1]]
    parts_v += [sgn[on_s], (sgn * (d - 0.5 * d * d))[on_e0], (sgn * 0.5 * d * d)[on_e1]]
    parts_b.append(sgn * rows.bound / D)
    r += m
    A = sp.csc_matrix(
        (np.concatenate(parts_v), (np.concatenate(parts_r), np.concatenate(parts_c))),
        shape=(r, struct.n),
    )
    b = np.concatenate(parts_b)
    q = np.zeros(struct.n)
    if objective == "min-peak":
        P = sp.csc_matrix((struct.n, struct.n))
        q[-1] = 1.0
    else:
        P = struct.P_pattern.copy()
        te, ta, tT, tse, tee = struct.P_terms
        lam = prob.tail / h  # the held tail in steps: speed error L e_N², lag sigma_N + L e_N
        P.data = (
            te
            + (w_a / c2) * ta
            + (w_T * h / prob.T) * (tT + 2.0 * lam * tse + 2.0 * lam * lam * tee)
            + 2.0 * lam * tee
        )
    t_build = time.perf_counter() - t0
    run = _run_clarabel(P, q, A, b, struct.n_zero, deadline)
    verified = run.raw in _INFEASIBLE_RAW and _farkas_holds(
        A, b, struct.n_zero, run.z, _box(prob, struct.n)
    )
    return run, t_build, verified


# --------------------------------------------------------------------------- evaluation
def _profile(prob: SpeedProblem, alpha: FloatArray) -> tuple[FloatArray, FloatArray]:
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
    sigma, e = _profile(prob, alpha)
    h, V, T = prob.h, prob.V, prob.T
    speed = h / 3.0 * float(np.sum(e[:-1] ** 2 + e[:-1] * e[1:] + e[1:] ** 2))
    acc = h * float(np.sum(alpha**2))
    L = prob.tail  # the held tail: e constant, no acceleration, the lag keeps growing
    speed += e[-1] ** 2 * L
    lag = sigma[-1] + e[-1] * L
    return speed / (V * V * T) + w_a * acc / (prob.a_max**2 * T) + w_T * (lag / (V * T)) ** 2


def _breakpoint_states(
    traj: Trajectory, horizon: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``traj.windows(horizon)`` and the position, velocity and acceleration there.

    At a breakpoint inside the horizon these are the stored start state of its piece (what
    ``traj.position`` etc. return there, right-continuous); only the horizon is evaluated.
    """
    times = traj.windows(horizon)
    m = times.size - 1  # pieces starting in [0, horizon)
    if m > traj.n_segments:  # the constant-velocity tail starts inside the horizon
        return times, traj.position(times), traj.velocity(times), traj.acceleration(times)
    tail = np.array([horizon])
    return (
        times,
        np.vstack([traj.p[:m], traj.position(tail)]),
        np.vstack([traj.v[:m], traj.velocity(tail)]),
        np.vstack([traj.a[:m], traj.acceleration(tail)]),
    )


def _arrival_time(times: FloatArray, s: FloatArray, v: FloatArray, a: FloatArray, goal: float):
    """First time the along-track distance reaches ``goal`` (segments, then a constant tail)."""
    if goal <= s[0]:
        return 0.0
    reached = np.flatnonzero(s[1:] >= goal)
    if reached.size:
        j = int(reached[0])
        c = np.roots([0.5 * a[j], v[j], s[j] - goal]) if a[j] != 0 else [(goal - s[j]) / v[j]]
        dt = times[j + 1] - times[j]
        good = [float(r.real) for r in np.atleast_1d(c) if abs(np.imag(r)) < 1e-9]
        good = [r for r in good if -1e-9 <= r <= dt + 1e-9]
        return float(times[j] + (min(good) if good else dt))
    if v[-1] <= 0:
        return math.nan
    return float(times[-1] + (goal - s[-1]) / v[-1])


# --------------------------------------------------------------------------- the proof
def speed_envelope_proof(encounter: Encounter, limits: Limits) -> str:
    """A proof that no speed profile along the nominal path is clear within the limits, or "".

    Every profile flies the nominal motion until ``t_r`` and then keeps ``|a| <= a_max`` and
    ``v_min <= v <= v_max``, so its along-track distance lies between the slowest profile
    (decelerate at ``a_max`` to ``v_min``, hold) and the fastest (accelerate to ``v_max``,
    hold), pointwise. Inside an overlap window of the circle of radius ``rU + rT + margin``
    (exact, no buffer or inflation) the chord ``(s_lo, s_hi)`` that the circle covers on the
    path is never empty and ``s`` is continuous, so a safe profile stays before the circle
    (``s >= s_hi``) or after it (``s <= s_lo``) for the whole window. If at some time the
    fastest profile is short of ``s_hi`` and at some time the slowest is past ``s_lo``, no
    profile is safe: the message gives the window, the two times, the distances and the
    binding limit (found by relaxing ``v`` or ``a`` alone, as :func:`_diagnose` does). This is
    a statement about the continuous problem, independent of the grid.
    """
    own = encounter.own
    v0 = own.speed
    u = own.v / v0
    a_nom = float(own.a @ u)
    R = encounter.required_separation + limits.margin
    H = encounter.horizon
    t_r = float(limits.reaction_time)
    v_lo, v_hi = limits.speed_bounds(v0)
    if t_r >= H:
        c = encounter.conflict()
        t_c = c.intervals[0][0] if c.intervals else math.nan
        return (
            f"reaction_time={t_r:g} s is not before the horizon {H:g} s, and the nominal "
            f"flight loses separation at t={t_c:.2f} s: no speed change can act in time"
        )
    v_r = v0 + a_nom * t_r
    if not (v_lo <= v_r <= v_hi):
        return (
            f"the nominal speed at reaction_time, {v_r:.2f} m/s, is outside "
            f"[v_min, v_max] = [{v_lo:g}, {v_hi:g}] m/s"
        )
    a_max = limits.a_max

    def s_nom(t: FloatArray) -> FloatArray:
        return v0 * t + 0.5 * a_nom * t * t

    def bound(v_cap: float, acc: float) -> Any:
        def f(t: FloatArray) -> FloatArray:
            late = float(s_nom(np.array(t_r))) + ramp_distance(t - t_r, v_r, acc, v_cap)
            return np.where(t <= t_r, s_nom(t), late)

        return f

    intruder = encounter.intruder_trajectory()
    tol = proof_tolerance(R)

    def gaps(lo_cap: float, hi_cap: float, acc: float) -> list[Any]:
        return envelope_gaps(
            intruder, own.p, u, R, H, bound(lo_cap, acc), bound(hi_cap, acc), t_fixed=t_r
        )

    base = gaps(v_lo, v_hi, a_max)
    for w, g in enumerate(base):
        if not g.blocked(tol):
            continue
        where = (
            f"in the overlap window {g.window[0]:.2f}-{g.window[1]:.2f} s, where the circle "
            f"(separation {R:g} m) cuts the path and a safe flight stays on one side of it"
        )
        if math.isfinite(g.t_inside):
            return (
                f"{where}, the circle already covers the own position at t={g.t_inside:.2f} s, "
                f"before reaction_time={t_r:g} s: no speed change can help"
            )
        v_free = gaps(-math.inf, math.inf, a_max)[w]  # the speed bounds relaxed
        a_free = gaps(v_lo, v_hi, math.inf)[w]  # the acceleration bound relaxed
        parts = []
        for side, gap, t_w, cap, rel, vname in (
            ("before", g.before, g.t_before, v_hi, ">", "v_max"),
            ("after", g.after, g.t_after, v_lo, "<", "v_min"),
        ):
            v_ok = getattr(v_free, side) <= tol
            a_ok = getattr(a_free, side) <= tol
            if v_ok and not a_ok:
                binding = f"needs v {rel} {vname}={cap:g} m/s"
            elif a_ok and not v_ok:
                binding = f"needs |a| > a_max={a_max:g} m/s² (from t={t_r:g} s)"
            elif v_ok and a_ok:
                binding = f"needs v {rel} {vname}={cap:g} m/s with |a| <= a_max={a_max:g} m/s²"
            else:
                binding = f"needs v {rel} {vname}={cap:g} m/s even with an instant speed change"
            rel_pos = intruder.position(np.array([t_w]))[0] - own.p
            along, ac = float(rel_pos @ u), abs(_cross2(u, rel_pos))
            half = math.sqrt(max((R - ac) * (R + ac), 0.0))
            s_need = along + half if side == "before" else along - half
            v_avg = (s_need - float(s_nom(np.array(t_r)))) / max(t_w - t_r, 1e-12)
            parts.append(
                f"{side}: {binding} by t={t_w:.1f} s (an average of {v_avg:.1f} m/s from "
                f"t={t_r:g} s; {gap:.1f} m short)"
            )
        return f"{where}: " + "; ".join(parts)
    return ""


# --------------------------------------------------------------------------- feasibility
def _envelope(
    prob: SpeedProblem, sign: int, *, v_cap: float, a_cap: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The most extreme reachable profile (sign +1: fastest, -1: slowest) as (sigma, e, alpha).

    The greedy profile (full acceleration until the speed bound) maximises (minimises) the
    along-track distance at every time at once, so a one-sided order is feasible only if
    this envelope passes all of its bounds (with one side only, that is also sufficient).
    """
    h = prob.h
    v0 = float(prob.v_nom[0])
    if math.isinf(a_cap):  # an instant speed change at t_r, then hold
        v = np.full(prob.N + 1, v_cap if math.isfinite(v_cap) else v0)
    else:  # closed form of the step-by-step greedy: full a_cap until the cap, then hold
        v = v0 + sign * a_cap * h * np.arange(prob.N + 1)
        if math.isfinite(v_cap):
            v = np.minimum(v, v_cap) if sign > 0 else np.maximum(v, v_cap)
        v[0] = v0
    a = np.diff(v) / h
    s = prob.s_nom[0] + np.concatenate([[0.0], np.cumsum(0.5 * h * (v[:-1] + v[1:]))])
    return s - prob.s_nom, v - prob.v_nom, a - prob.a_nom


def _at_rows(prof: tuple[FloatArray, FloatArray, FloatArray], rows: Rows, h: float) -> FloatArray:
    """``s - s_nom`` of a grid profile at the rows' sample times (exact)."""
    sigma, e, alpha = prof
    k = rows.k
    kk = np.minimum(k, alpha.size - 1)
    dd = rows.d * h
    return sigma[k] + e[k] * dd + np.where(dd > 0, alpha[kk], 0.0) * 0.5 * dd * dd


@dataclass(frozen=True, slots=True)
class _Order:
    orders: tuple[int, ...]  # per window
    rows: Rows
    lower_bound: float
    reason: str = ""

    @property
    def name(self) -> str:
        return ",".join(ORDER_NAME.get(o, "?") for o in self.orders) or "(none)"


def _diagnose(prob: SpeedProblem, rows: Rows, sign: int) -> str:
    """Why the rows on side ``sign`` are out of reach within the limits ("" if reachable)."""
    mask = rows.side == sign
    if not np.any(mask):
        return ""
    need = rows.bound
    cap = prob.v_hi if sign == BEFORE else prob.v_lo

    def short(v_cap: float, a_cap: float) -> FloatArray:
        env = _at_rows(_envelope(prob, sign, v_cap=v_cap, a_cap=a_cap), rows, prob.h)
        return np.where(mask, (need - env) * sign, -np.inf)

    tol = 1e-6 * (1.0 + prob.radius)
    gap = short(cap, prob.a_max)
    j = int(np.argmax(gap))
    if gap[j] <= tol:
        return ""
    v_ok = not np.any(short(sign * math.inf, prob.a_max) > tol)  # v bound relaxed
    a_ok = not np.any(short(cap, math.inf) > tol)  # acceleration bound relaxed
    t = float(rows.tau[j])
    dur = max(t - prob.t_r, 1e-12)
    s_need = float(prob.s_nom_at(t) + need[j])
    v_avg = (s_need - float(prob.s_nom[0])) / dur
    rel = ">" if sign == BEFORE else "<"
    vname = "v_max" if sign == BEFORE else "v_min"
    if v_ok and not a_ok:  # relaxing the speed bound alone helps: it binds
        binding = f"needs v {rel} {vname}={cap:g} m/s"
    elif a_ok and not v_ok:  # relaxing the acceleration bound alone helps
        binding = f"needs |a| > a_max={prob.a_max:g} m/s² (from t={prob.t_r:g} s)"
    elif v_ok and a_ok:
        binding = f"needs v {rel} {vname}={cap:g} m/s with |a| <= a_max={prob.a_max:g} m/s²"
    else:
        binding = f"needs v {rel} {vname}={cap:g} m/s even with an instant speed change"
    return (
        f"{ORDER_NAME[sign]}: {binding} by t={t:.1f} s (an average of {v_avg:.1f} m/s from "
        f"t={prob.t_r:g} s; {gap[j]:.1f} m short)"
    )


def _orders(prob: SpeedProblem, objective: str) -> list[_Order]:
    """Every order consistent with the nominal flight before t_r, with its cheap lower bound.

    Lower bound (Cauchy-Schwarz): ``|s(t) - s_nom(t)| <= sqrt((t - t_r) ∫ e²)``, so a row
    asking for a shift ``Δ`` by ``t`` costs at least ``Δ² / ((t - t_r) V² T)``; for
    ``min-peak`` the peak is at least ``Δ / (t - t_r)``.
    """
    free = [w for w in range(len(prob.windows)) if prob.forced[w] == 0]
    out: list[_Order] = []
    for combo in itertools.product((BEFORE, AFTER), repeat=len(free)):
        orders = list(prob.forced)
        for w, o in zip(free, combo, strict=True):
            orders[w] = o
        rows = problem_rows(prob, prob.order_sides(orders)) if prob.row_k.size else Rows.empty()
        sampled = set(prob.row_window.tolist())
        for w, (lo, hi) in enumerate(prob.windows):  # a window between two samples: one row
            if hi <= prob.t_r or w in sampled or orders[w] == 0:
                continue
            tau = np.array([0.5 * (max(lo, prob.t_r) + hi)])
            slo, shi, cuts = prob.chord(tau)
            if cuts[0]:
                k = min(int((tau[0] - prob.t_r) // prob.h), prob.N - 1)
                d = (tau[0] - prob.t[k]) / prob.h
                bound = (shi if orders[w] == BEFORE else slo)[0] - prob.s_nom_at(tau[0])
                rows = rows + Rows(
                    np.array([k]), np.array([d]), np.array([orders[w]]), np.array([bound]), tau
                )
        reasons = [r for r in (_diagnose(prob, rows, s) for s in (BEFORE, AFTER)) if r]
        need = np.maximum(rows.bound * rows.side, 0.0)
        dur = np.maximum(rows.tau - prob.t_r, 1e-12)
        if not len(rows):
            lb = 0.0
        elif objective == "min-peak":
            lb = float(np.max(need / dur))
        else:
            lb = float(np.max(need * need / dur)) / (prob.V**2 * prob.T)
        out.append(_Order(tuple(orders), rows, lb, "; ".join(reasons)))
    return out


def _slice(traj: Trajectory, t0: float, t1: float) -> Trajectory:
    """The piece of ``traj`` on ``[t0, t1]``, shifted to start at 0."""
    inner = traj.t[(traj.t > t0) & (traj.t < t1)]
    starts = np.concatenate([[t0], inner])
    return Trajectory(
        t=np.concatenate([starts, [t1]]) - t0,
        p=traj.position(starts),
        v=traj.velocity(starts),
        a=traj.acceleration(starts),
    )


def window_violations(
    traj: Trajectory, prob: SpeedProblem, separation: float
) -> list[tuple[float, float]]:
    """Exact loss-of-separation intervals of ``traj``, checked on the overlap windows only.

    Outside the windows the planning circle (radius >= ``separation``) does not cut the path,
    so the own aircraft, which stays on the path, is at least ``separation`` away; inside them
    the exact piecewise PTCOT test decides. :func:`~ptcot_opt.certify.verify` on the whole
    horizon gives the same answer; this is the fast check of the certification loop.
    """
    out: list[tuple[float, float]] = []
    for lo, hi in prob.windows:
        if hi - lo <= 0.0:
            continue
        c = detect(
            _slice(traj, lo, hi), _slice(prob.intruder, lo, hi), hi - lo, separation=separation
        )
        out.extend((lo + a, lo + b) for a, b in c.intervals)
    return out


# --------------------------------------------------------------------------- the planner
@dataclass(slots=True)
class _Attempt:
    order: _Order
    status: Status = Status.SOLVER_ERROR
    raw_status: str = ""
    value: float = math.inf
    cost: float = math.inf
    rounds: int = 0
    iterations: int = 0
    certified: bool = False
    trajectory: Trajectory | None = None
    alpha: FloatArray | None = None
    note: str = ""
    build_time: float = 0.0
    solve_time: float = 0.0
    check_time: float = 0.0
    certificate: Certificate | None = None  # the exact check of ``trajectory``
    added: int = 0
    first_value: float = math.inf  # the sampled optimum before any re-sampling
    proven_infeasible: bool = False  # the order's rows are infeasible (a checked certificate)
    timed_out: bool = False

    @property
    def resolved(self) -> bool:
        """Certified, proven infeasible, or bounded out by a certified plan's value (with its
        own solve ``Solved``, so its value is a true sampled optimum)."""
        bounded = self.note.startswith("bound") and self.status is Status.OPTIMAL
        return self.certified or self.proven_infeasible or bounded


@dataclass(slots=True)
class _Solve:
    """The outcome of one sampled problem: its orders' attempts and how each was settled."""

    prob: SpeedProblem
    t_prob: float = 0.0
    attempts: list[_Attempt] = field(default_factory=list)
    infeasible: list[str] = field(default_factory=list)
    pruned: list[str] = field(default_factory=list)
    untried: list[str] = field(default_factory=list)
    best: _Attempt | None = None


class QPSpeed:
    """The optimal speed profile along the nominal path (registry name ``"qp-speed"``).

    Solves one convex QP per passing order (:func:`build_structure` states the objective and
    constraints; ``formulations/qp-speed.md`` the full formulation), certifies the best plans
    in continuous time and returns the best certified one.

    Options
    -------
    dt : grid step (s), default 1; the grid runs from ``reaction_time`` to the horizon. It
        adapts: a horizon shorter than ``dt`` is one step, and a horizon longer than
        ``MAX_STEPS · dt`` gets ``MAX_STEPS`` steps of ``T / MAX_STEPS``.
    objective : ``"default"`` (speed deviation, acceleration and arrival lag) or
        ``"min-peak"`` (minimise ``max |v - v_nom|``, then the default objective).
    w_a, w_T : weights of the acceleration and terminal-lag terms (dimensionless).
    buffer : metres added to the planning radius to absorb solver tolerance (default 0.01).
    substeps : separation samples per step inside the overlap windows (default 4).
    inflate : add the curvature inflation of the planning radius (default True), so that the
        samples are usually certified at the first round.
    max_rounds : certification rounds (re-sampling) allowed per order (default 8).
    prune : skip orders whose lower bound cannot beat a certified plan (default True; the
        answer is the same).
    reference : run ``thesis-speed`` as reference and witness: True, False, or ``"auto"``
        (only when no order gives a certified plan). Clarabel has no warm start, so the
        reference never seeds the solver.
    time_limit : wall-clock budget (s), default ``planning.DEFAULT_TIME_LIMIT`` (10 s). Each
        Clarabel solve gets the remaining time, orders and rounds stop when it runs out, and
        the ``thesis-speed`` reference gets what is left. A plan found in time is ``feasible``
        (not ``optimal``) when an order was left unresolved; none at all is ``not-found``.
    """

    name = "qp-speed"
    options: Mapping[str, Any] = {
        "dt": 1.0,
        "objective": "default",
        "w_a": 0.01,
        "w_T": 0.1,
        "buffer": 0.01,
        "substeps": 4,
        "inflate": True,
        "max_rounds": 8,
        "prune": True,
        "reference": "auto",
        "time_limit": DEFAULT_TIME_LIMIT,
    }

    # ----------------------------------------------------------------- options
    @staticmethod
    def check_options(opts: Mapping[str, Any], horizon: float) -> dict[str, Any]:
        """Validate option values; bad ones raise :class:`FormulationError` naming the option."""
        out = dict(opts)

        def num(name: str, lo: float, strict: bool) -> float:
            x = out[name]
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                raise FormulationError(f"{name}: expected a finite number, got {x!r}")
            if x < lo or (strict and x == lo):
                raise FormulationError(f"{name}: must be {'>' if strict else '>='} {lo}, got {x}")
            return float(x)

        def integer(name: str, lo: int) -> int:
            x = out[name]
            if isinstance(x, bool) or not isinstance(x, int) or x < lo:
                raise FormulationError(f"{name}: expected an integer >= {lo}, got {x!r}")
            return x

        out["dt"] = num("dt", 0.0, True)  # the grid adapts to the horizon (build_problem)
        if out["objective"] not in OBJECTIVES:
            raise FormulationError(
                f"objective: expected one of {', '.join(OBJECTIVES)}, got {out['objective']!r}"
            )
        out["w_a"] = num("w_a", 0.0, False)
        out["w_T"] = num("w_T", 0.0, False)
        out["buffer"] = num("buffer", 0.0, False)
        out["substeps"] = integer("substeps", 1)
        out["max_rounds"] = integer("max_rounds", 0)
        for name in ("inflate", "prune"):
            if not isinstance(out[name], bool):
                raise FormulationError(f"{name}: expected True or False, got {out[name]!r}")
        if out["reference"] not in (True, False, "auto"):
            raise FormulationError(
                f"reference: expected True, False or 'auto', got {out['reference']!r}"
            )
        return out

    # ----------------------------------------------------------------- helpers
    @staticmethod
    def _trajectory(prob: SpeedProblem, alpha: FloatArray, encounter: Encounter) -> Trajectory:
        """The plan as a trajectory: nominal until t_r, then the grid's accelerations."""
        a = np.clip(prob.a_nom + alpha, -prob.a_max, prob.a_max)
        a = np.where(np.abs(a) <= 1e-9 * prob.a_max, 0.0, a)
        times = prob.t
        if prob.t_r > 0.0:
            times = np.concatenate([[0.0], times])
            a = np.concatenate([[prob.a_nom], a])
        keep = np.concatenate([[True], a[1:] != a[:-1]])  # merge equal pieces
        t_b = np.concatenate([times[:-1][keep], [times[-1]]])
        acc = a[keep][:, None] * prob.direction[None, :]
        own = encounter.own
        return Trajectory.from_controls(own.position, own.velocity, t_b, acc, name=own.name)

    @staticmethod
    def _grid_alpha(prob: SpeedProblem, traj: Trajectory) -> FloatArray:
        """Acceleration deviation per grid step of the (clipped, merged) trajectory."""
        mid = prob.t[:-1] + 0.5 * prob.h
        return traj.acceleration(mid) @ prob.direction - prob.a_nom

    def _attempt(
        self,
        prob: SpeedProblem,
        order: _Order,
        encounter: Encounter,
        limits: Limits,
        opts: Mapping[str, Any],
        incumbent: float,
        deadline: Deadline | None = None,
    ) -> _Attempt:
        """Solve one order and certify it, adding samples where separation is lost."""
        att = _Attempt(order=order)
        rows = order.rows
        objective, w_a, w_T = opts["objective"], opts["w_a"], opts["w_T"]
        for rnd in range(opts["max_rounds"] + 1):
            if deadline is not None and deadline.expired():
                att.timed_out = True
                att.note = f"stopped in round {rnd}: {deadline.message()}"
                return att
            att.rounds = rnd
            sol = solve_sides(prob, rows, objective=objective, w_a=w_a, w_T=w_T, deadline=deadline)
            att.build_time += sol.build_time
            att.solve_time += sol.solve_time
            att.iterations += sol.iterations
            att.status, att.raw_status = sol.status, sol.raw_status
            if sol.status not in (Status.OPTIMAL, Status.FEASIBLE):
                if sol.status is Status.INFEASIBLE:
                    # proven only for the order's own rows, by a checked Farkas certificate
                    att.proven_infeasible = rnd == 0 and sol.verified
                    att.note = (
                        f"Clarabel: {sol.raw_status}, "
                        + (
                            "its Farkas certificate checked"
                            if sol.verified
                            else "not confirmed by its certificate (no proof)"
                        )
                        + (f", after adding samples in {rnd} round(s)" if rnd else "")
                    )
                else:
                    att.timed_out = sol.raw_status == "MaxTime" or (
                        deadline is not None and deadline.expired()
                    )
                    att.note = f"solver: {sol.raw_status}"
                return att
            alpha = sol.alpha
            if objective == "min-peak":  # stage 2: the default objective within the peak
                sol2 = solve_sides(
                    prob,
                    rows,
                    objective="default",
                    w_a=w_a,
                    w_T=w_T,
                    peak_cap=sol.value * (1.0 + 1e-6) + 1e-6 * prob.V,
                    deadline=deadline,
                )
                att.build_time += sol2.build_time
                att.solve_time += sol2.solve_time
                att.iterations += sol2.iterations
                if sol2.status in (Status.OPTIMAL, Status.FEASIBLE):
                    alpha = sol2.alpha
                    if sol2.status is Status.FEASIBLE:
                        att.status, att.raw_status = sol2.status, sol2.raw_status
            traj = self._trajectory(prob, alpha, encounter)
            att.alpha = self._grid_alpha(prob, traj)
            att.trajectory = traj
            _, e = _profile(prob, att.alpha)
            att.cost = profile_cost(prob, att.alpha, w_a=w_a, w_T=w_T)
            att.value = float(np.max(np.abs(e))) if objective == "min-peak" else att.cost
            if rnd == 0:
                att.first_value = att.value
            if att.value >= incumbent:  # cannot beat a certified plan: no need to certify
                att.note = "bound: its sampled optimum is no better than a certified plan"
                return att
            tc = time.perf_counter()
            # the full exact certificate: its loss intervals drive the re-sampling, and the
            # last one is the plan's own certificate (no second check of the same plan)
            cert = verify(traj, encounter, limits)
            att.check_time += time.perf_counter() - tc
            att.certificate = cert
            lost = list(cert.violations)
            if not lost:
                att.certified = True
                return att
            # repair rows carry a small back-off that grows each round, so a loss caused by
            # the solver's own tolerance (a plan tight on the circle) is also repaired
            new = self._resample(prob, order, traj, lost, 1e-6 * prob.radius * 4.0**rnd)
            if not len(new):
                att.note = "separation lost where no sample can be added"
                return att
            att.added += len(new)
            rows = rows + new
        att.note = f"separation still lost after {opts['max_rounds']} rounds"
        return att

    @staticmethod
    def _resample(
        prob: SpeedProblem,
        order: _Order,
        traj: Trajectory,
        lost: Sequence[tuple[float, float]],
        backoff: float = 0.0,
    ) -> Rows:
        """New samples where the exact check lost separation (the worst time of each interval
        and, on long intervals, every half step)."""
        out = Rows.empty()
        for lo, hi in lost:
            n = max(9, math.ceil(8 * (hi - lo) / prob.h) + 1)
            tau = np.linspace(lo, hi, n)
            tau = tau[(tau > prob.t_r) & (tau < prob.t_end)]
            if tau.size == 0:
                continue
            slo, shi, cuts = prob.chord(tau)
            s = (traj.position(tau) - prob.origin) @ prob.direction
            w = prob.window_of(tau)
            side = np.where(w >= 0, np.asarray((*order.orders, 0))[w], 0)
            pen = np.where(side == BEFORE, shi - s, np.where(side == AFTER, s - slo, -np.inf))
            pen = np.where(cuts & (side != 0), pen, -np.inf)
            if not np.any(np.isfinite(pen)):
                continue
            picks = {int(np.argmax(pen))}
            step = max(
                1, math.floor(0.5 * prob.h / max(tau[1] - tau[0], 1e-12)) if tau.size > 1 else 1
            )
            picks.update(j for j in range(0, tau.size, step) if pen[j] > 0)
            j = np.array(sorted(p for p in picks if np.isfinite(pen[p])))
            k = np.minimum(((tau[j] - prob.t_r) // prob.h).astype(np.int64), prob.N - 1)
            d = (tau[j] - prob.t[k]) / prob.h
            sd = side[j].astype(np.int64)
            bound = np.where(sd == BEFORE, shi[j] + backoff, slo[j] - backoff)
            bound = bound - prob.s_nom_at(tau[j])
            out = out + Rows(k, d, sd, bound, tau[j])
        return out

    def _reference(
        self, encounter: Encounter, limits: Limits, deadline: Deadline | None = None
    ) -> dict[str, Any]:
        """Run ``thesis-speed`` on the same encounter within the remaining budget (never
        raises)."""
        if "thesis-speed" not in available_methods():
            return {"status": "unavailable", "message": "thesis-speed is not installed"}
        remaining = deadline.remaining() if deadline is not None else DEFAULT_TIME_LIMIT
        if remaining <= 0.0:
            msg = f"not run: {deadline.message() if deadline is not None else ''}"
            return {"status": "not-run", "message": msg}
        from ...planning import avoid

        try:
            ref = avoid(encounter, "thesis-speed", limits=limits, time_limit=remaining)
        except Exception as exc:  # the reference must never break qp-speed
            return {"status": "error", "message": f"{type(exc).__name__}: {exc}"}
        cert = ref.certificate
        return {
            "status": str(ref.status),
            "peak_change": speed_peak(ref.trajectory, encounter),
            "min_separation": ref.min_separation,
            "within_limits": bool(cert.within_limits) if cert is not None else None,
            "message": ref.message,
        }

    # ----------------------------------------------------------------- one sampled problem
    def _solve(
        self,
        encounter: Encounter,
        limits: Limits,
        opts: Mapping[str, Any],
        deadline: Deadline,
        inflation: float | None,
    ) -> _Solve:
        """Sample the problem (with the given inflation, or the a priori one) and solve and
        certify its passing orders, best lower bound first."""
        t0 = time.perf_counter()
        prob = build_problem(
            encounter,
            limits,
            dt=opts["dt"],
            buffer=opts["buffer"],
            substeps=opts["substeps"],
            inflate=opts["inflate"],
            inflation=inflation,
        )
        out = _Solve(prob=prob, t_prob=time.perf_counter() - t0)
        if prob.infeasible:
            out.infeasible.append(prob.infeasible)
            return out
        candidates = sorted(_orders(prob, opts["objective"]), key=lambda o: o.lower_bound)
        for cand in candidates:
            if cand.reason:  # the envelope of the sampled problem misses a row: proven
                out.infeasible.append(cand.reason)
                continue
            inc = out.best.value if out.best is not None else math.inf
            if opts["prune"] and cand.lower_bound >= inc:
                out.pruned.append(cand.name)
                continue
            if deadline.expired():
                out.untried.append(cand.name)
                continue
            att = self._attempt(
                prob, cand, encounter, limits, opts, inc if opts["prune"] else math.inf, deadline
            )
            out.attempts.append(att)
            if att.proven_infeasible:
                out.infeasible.append(f"{cand.name}: infeasible ({att.note})")
            if att.certified and (out.best is None or att.value < out.best.value):
                out.best = att
        return out

    @staticmethod
    def _realised_inflation(
        prob: SpeedProblem,
        encounter: Encounter,
        substeps: int,
        traj: Trajectory | None,
    ) -> float:
        """The inflation of :func:`_inflation` for what a flight actually does near the
        overlap windows: its largest speed and acceleration there (the nominal flight's when
        ``traj`` is None), with the intruder's."""
        H = encounter.horizon
        R0 = prob.radius - prob.inflation
        pad = prob.h
        v_int, a_int = _intruder_bounds(prob.intruder, prob.windows, pad, H)
        flight = traj if traj is not None else encounter.nominal()
        ts = [np.array([0.0])]
        bps = flight.windows(H)
        for lo, hi in prob.windows:
            a, b = max(0.0, lo - pad), min(H, hi + pad)
            inner = bps[(bps > a) & (bps < b)]
            ts.append(np.concatenate([[a, b], inner, np.maximum(inner - 1e-9 * (1.0 + H), a)]))
        tt = np.concatenate(ts)
        v_own = float(np.max(np.hypot(*flight.velocity(tt).T)))
        a_own = float(np.max(np.hypot(*flight.acceleration(tt).T)))
        return _inflation(R0, prob.h / substeps, v_own + v_int, a_own + a_int)

    # ----------------------------------------------------------------- plan
    def plan(self, encounter: Encounter, limits: Limits, **options: Any) -> Plan:
        """Plan the optimal certified speed profile (see the class docstring for options)."""
        t_start = time.perf_counter()
        opts = self.check_options({**self.options, **options}, encounter.horizon)
        deadline = Deadline(float(opts["time_limit"]))
        objective = opts["objective"]
        own = encounter.own
        u = own.v / own.speed
        if abs(_cross2(u, own.a)) > 1e-9 * max(1.0, float(np.hypot(*own.a))):
            msg = (
                "qp-speed keeps the nominal straight path, and this own aircraft's nominal "
                f"acceleration {own.acceleration} has a cross-track component (a curved "
                "nominal path): not handled"
            )
            return self._no_plan(encounter, Status.NOT_FOUND, msg, SolveStats(backend="clarabel"))
        proof = speed_envelope_proof(encounter, limits)
        if proof:
            seen = self._reference(encounter, limits, deadline) if opts["reference"] else None
            msg = "infeasible: no speed profile within the limits is clear (proof): " + proof
            msg += _witness(seen)
            stats = SolveStats(
                total_time=time.perf_counter() - t_start,
                backend="clarabel",
                raw_status="envelope proof",
                extra={"proof": proof},
            )
            return self._no_plan(encounter, Status.INFEASIBLE, msg, stats)
        n_cached = len(_CACHE)
        run = self._solve(encounter, limits, opts, deadline, None)
        runs = [run]
        first = run.prob.inflation
        if run.best is None and opts["inflate"] and not deadline.expired():
            # no certified plan with the first guess of the inflation: plan again with the
            # inflation of what a flight actually does near the windows (the best uncertified
            # plan's own speed and acceleration, or the nominal flight's when no plan came
            # out), at most three times, and certify
            tried = {round(first, 9)}
            for _ in range(3):
                flown = [a for a in run.attempts if a.trajectory is not None]
                traj = min(flown, key=lambda a: a.value).trajectory if flown else None
                infl = self._realised_inflation(run.prob, encounter, opts["substeps"], traj)
                if round(infl, 9) in tried or deadline.expired():
                    break
                tried.add(round(infl, 9))
                run = self._solve(encounter, limits, opts, deadline, infl)
                runs.append(run)
                if run.best is not None:
                    break
            if run.best is None:  # report the last problem with a plan, else the first
                flew = [r for r in runs if any(a.trajectory is not None for a in r.attempts)]
                run = flew[-1] if flew else runs[0]
        prob, attempts, best = run.prob, run.attempts, run.best
        ref: dict[str, Any] | None = None
        if opts["reference"] is True or (opts["reference"] == "auto" and best is None):
            ref = self._reference(encounter, limits, deadline)
        cert: Certificate | None = None
        t_verify = 0.0
        if best is not None and best.trajectory is not None:
            cert = best.certificate  # the certification loop's last exact check of this plan
            if cert is None or not cert.covers(best.trajectory, encounter, limits):
                tv = time.perf_counter()
                cert = verify(best.trajectory, encounter, limits)
                t_verify = time.perf_counter() - tv
        lead = best or (attempts[0] if attempts else None)
        all_attempts = [a for r in runs for a in r.attempts]
        stats = SolveStats(
            build_time=sum(r.t_prob for r in runs) + sum(a.build_time for a in all_attempts),
            solve_time=sum(a.solve_time for a in all_attempts),
            iterations=sum(a.iterations for a in all_attempts),
            backend="clarabel",
            raw_status=lead.raw_status if lead is not None else "",
            rounds=best.rounds
            if best is not None
            else max((a.rounds for a in attempts), default=0),
            extra={
                "orders": [
                    {
                        "order": a.order.name,
                        "status": str(a.status),
                        "raw_status": a.raw_status,
                        "value": a.value,
                        "sampled_value": a.first_value,
                        "cost": a.cost,
                        "rounds": a.rounds,
                        "samples_added": a.added,
                        "certified": a.certified,
                        "resolved": a.resolved,
                        "lower_bound": a.order.lower_bound,
                        "note": a.note,
                    }
                    for a in attempts
                ],
                "infeasible": list(run.infeasible),
                "pruned": list(run.pruned),
                "untried": list(run.untried),
                "structure_cached": len(_CACHE) == n_cached,
                "check_time": sum(a.check_time for a in all_attempts),
                "verify_time": t_verify,
                "grid": {
                    "N": prob.N,
                    "h": prob.h,
                    "t_r": prob.t_r,
                    "t_end": prob.t_end,
                    "rows": prob.row_k.size,
                    "coarsened": prob.coarsened,
                },
                "planning_radius": prob.radius,
                "inflation": prob.inflation,
                "inflation_first": first,
                "problems_sampled": len(runs),
                "warm_start": "none: Clarabel (interior point) has no warm start",
            },
        )
        if best is None or best.trajectory is None or cert is None:
            return self._failure(encounter, limits, run, ref, stats, objective, deadline)
        # optimal only if every other order is certified, proven infeasible or bounded out
        unresolved = [a.order.name for a in attempts if a is not best and not a.resolved]
        unresolved += [f"{name} (not tried)" for name in run.untried]
        optimal = best.status is Status.OPTIMAL and not unresolved and cert.ok
        status = Status.OPTIMAL if optimal else Status.FEASIBLE
        prof = self._manoeuvre(encounter, prob, best, objective, ref)
        msg = (
            f"{status.value} speed profile, order {best.order.name}: peak change "
            f"{prof.speed_change:+.2f} m/s, arrival delay {prof.arrival_delay:+.2f} s, "
            f"{best.rounds} re-sampling round(s)"
        )
        if best.status is not Status.OPTIMAL:
            msg += f"; not proven optimal: its own solve was {best.raw_status}"
        if unresolved:
            msg += f"; not proven optimal: order(s) {', '.join(unresolved)} unresolved"
            if deadline.expired():
                msg += f" ({deadline.message()})"
        if run is not runs[0]:
            msg += (
                f"; planned with the inflation of a flight's own motion ({prob.inflation:.3g} "
                f"m): the first guess ({first:.3g} m) left no certified plan"
            )
        if prob.tail > 0.0:
            msg += f"; speed held from t={prob.t_end:.6g} s to the horizon (long horizon)"
        if prob.coarsened:
            msg += f"; {prob.coarsened}"
        if run.infeasible:
            msg += "; infeasible: " + "; ".join(run.infeasible)
        if cert.exceeded:
            msg += "; bounds exceeded: " + ", ".join(str(b) for b in cert.exceeded)
        return Plan(
            status=status,
            message=msg,
            trajectory=best.trajectory,
            manoeuvre=prof,
            certificate=cert,
            objective=best.value,
            stats=stats,
            method=self.name,
        )

    def _no_plan(
        self,
        encounter: Encounter,
        status: Status,
        message: str,
        stats: SolveStats,
    ) -> Plan:
        return Plan(
            status=status,
            message=message,
            trajectory=encounter.nominal(),
            manoeuvre=NoManoeuvre(reason=message),
            certificate=None,
            stats=stats,
            method=self.name,
        )

    def _manoeuvre(
        self,
        encounter: Encounter,
        prob: SpeedProblem,
        att: _Attempt,
        objective: str,
        ref: Mapping[str, Any] | None,
    ) -> SpeedProfile:
        traj = att.trajectory if att.trajectory is not None else encounter.nominal()
        alpha = att.alpha if att.alpha is not None else np.zeros(prob.N)
        H = encounter.horizon
        times, pos, vel, acc = _breakpoint_states(traj, H)
        speeds = np.hypot(*vel.T)
        dev = speeds - (prob.v0 + prob.a_nom * times)
        k = int(np.argmax(np.abs(dev)))
        sigma, e_grid = _profile(prob, alpha)
        u = prob.direction
        goal = float((encounter.goal_point - prob.origin) @ u)
        t_arr = _arrival_time(times, (pos - prob.origin) @ u, speeds, acc @ u, goal)
        tn, pn, vn, an = _breakpoint_states(encounter.nominal(), H)
        t_nom = _arrival_time(tn, (pn - prob.origin) @ u, vn @ u, an @ u, goal)
        return SpeedProfile(
            times=tuple(float(x) for x in times),
            speeds=tuple(float(x) for x in speeds),
            peak_change=float(abs(dev[k])),
            speed_change=float(dev[k]),
            arrival_delay=float(t_arr - t_nom),
            lag=float(-(sigma[-1] + e_grid[-1] * prob.tail)),
            orders=tuple(ORDER_NAME.get(o, "?") for o in att.order.orders),
            windows=prob.windows,
            objective=objective,
            cost=float(att.cost),
            reference=ref,
        )

    def _failure(
        self,
        encounter: Encounter,
        limits: Limits,
        run: _Solve,
        ref: Mapping[str, Any] | None,
        stats: SolveStats,
        objective: str,
        deadline: Deadline,
    ) -> Plan:
        """No certified plan. Never ``infeasible`` here: :func:`speed_envelope_proof` found no
        proof, so the sampled problem's verdicts (its planning radius includes ``buffer`` and
        the inflation, its samples a grid) prove nothing about the encounter."""
        prob, attempts, infeasible = run.prob, run.attempts, run.infeasible
        nominal = encounter.nominal()
        witness = _witness(ref)
        errors = [a for a in attempts if a.status is Status.SOLVER_ERROR and not a.timed_out]
        uncert = [a for a in attempts if a.trajectory is not None and not a.certified]
        if uncert and not errors:
            a = min(uncert, key=lambda x: x.value)
            traj = a.trajectory if a.trajectory is not None else nominal
            return Plan(
                status=Status.UNCERTIFIED,
                message=f"order {a.order.name}: {a.note}" + witness,
                trajectory=traj,
                manoeuvre=self._manoeuvre(encounter, prob, a, objective, ref),
                certificate=a.certificate
                if a.certificate is not None and a.certificate.covers(traj, encounter, limits)
                else verify(traj, encounter, limits),
                objective=a.value,
                stats=stats,
                method=self.name,
            )
        notes = [f"{a.order.name}: {a.note}" for a in attempts if not a.proven_infeasible]
        if run.untried:
            notes.append(f"not tried: {', '.join(run.untried)}")
        if prob.coarsened:
            notes.append(f"{prob.coarsened}, which may be too coarse for this conflict")
        sampled = (
            f" (sampled problem: planning radius {prob.radius:.2f} m, step {prob.h:.3g} s)"
            if infeasible
            else ""
        )
        detail = "; ".join(notes + ([f"infeasible{sampled}: " + "; ".join(infeasible)]
                                    if infeasible else []))  # fmt: skip
        if errors:
            return self._no_plan(encounter, Status.SOLVER_ERROR, detail + witness, stats)
        timed = any(a.timed_out for a in attempts) or bool(run.untried)
        head = (
            f"not found: {deadline.message()} before any passing order gave a certified plan"
            if timed
            else "not found: no passing order gave a certified plan, and no proof that none "
            "exists (the reachable speed envelope does not rule the encounter out)"
        )
        return self._no_plan(encounter, Status.NOT_FOUND, f"{head}: {detail}" + witness, stats)


def _witness(ref: Mapping[str, Any] | None) -> str:
    """What the ``thesis-speed`` reference says, for a message without a plan."""
    if ref is None or ref.get("status") not in ("feasible", "optimal"):
        return ""
    out = f"; thesis-speed found a certified plan (peak change {ref['peak_change']:.2f} m/s)"
    if ref.get("within_limits"):
        return out + " within the limits, so speed plans exist"
    return out + " that exceeds the limits (it ignores a_max), which a proof does not contradict"


def speed_peak(traj: Trajectory, encounter: Encounter) -> float:
    """``max |speed - nominal speed|`` (m/s) of a trajectory over the horizon (at breakpoints).

    Exact for a straight path: the speed is then piecewise linear in time.
    """
    times = traj.windows(encounter.horizon)
    own = encounter.own
    u = own.v / own.speed
    v_nom = own.speed + float(own.a @ u) * times
    return float(np.max(np.abs(np.hypot(*traj.velocity(times).T) - v_nom)))
