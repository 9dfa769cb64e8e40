"""How the speed problem becomes Clarabel's matrices, built once per structure and re-solved
with new numbers.

:func:`build_structure` assembles, once per grid size and objective, the fixed part of the
QP (the dynamics, the acceleration rows, the pattern of ``P`` and the weights' coordinates);
:func:`solve_sides` adds one order's separation rows and the speed rows, fills ``b`` and
``P``'s data, and solves through the Clarabel adapter (:mod:`ptcot_opt.solvers.clarabel`). An
infeasibility verdict is checked with its Farkas certificate on a box that holds every
feasible point (:func:`feasible_box`). The maths is in the docstring of
:func:`build_structure` and in ``formulations/qp-speed.md``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from ...planning import Deadline, Status
from ...solvers import clarabel as backend
from .problem import BEFORE, FloatArray, IntArray, Rows, SpeedProblem

__all__ = [
    "CACHE",
    "SHRINK",
    "QPSolution",
    "Structure",
    "build_structure",
    "feasible_box",
    "solve_sides",
]

SHRINK = 1e-6
"""Relative back-off of the v and a bounds, so that solver tolerance never exceeds a limit."""


@dataclass(frozen=True, slots=True)
class Structure:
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


CACHE: dict[tuple[int, str, bool], Structure] = {}


def build_structure(N: int, objective: str = "default", held: bool = False) -> Structure:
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
    if key in CACHE:
        return CACHE[key]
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
    struct = Structure(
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
    CACHE[key] = struct
    return struct


@dataclass(frozen=True, slots=True)
class QPSolution:
    """One solve of the sampled QP (physical units).

    ``status`` maps Clarabel's verdict (:data:`ptcot_opt.solvers.clarabel.STATUS`); for an
    infeasibility verdict ``verified`` says whether its Farkas certificate was checked and
    holds (:func:`ptcot_opt.solvers.clarabel.farkas_holds`): only then is the sampled problem
    proven infeasible.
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


def feasible_box(prob: SpeedProblem, n: int) -> FloatArray:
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
    v_hi = prob.v_hi - SHRINK * span
    v_lo = prob.v_lo + SHRINK * span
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
    status = run.status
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
            t_build + run.setup_time,
            run.solve_time,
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
        t_build + run.setup_time,
        run.solve_time,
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
) -> tuple[backend.QPResult, float, bool]:
    """Assemble the QP with the speed rows ``k_up``/``k_lo`` and run Clarabel
    (:func:`ptcot_opt.solvers.clarabel.solve`): ``(run, assembly time, infeasibility verified)``."""
    t0 = time.perf_counter()
    N, h, amax = prob.N, prob.h, prob.a_max
    struct = build_structure(N, objective, prob.tail > 0.0)
    D, U = amax * h * h, amax * h
    c2 = (U / prob.V) ** 2
    fr, fc, fv = struct.fixed
    a_hi = amax * (1.0 - SHRINK)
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
    # (on the held tail after t_N, a sample t_N + d h has s = s_N + v_N d h: coefficient d)
    on_s = k >= 1  # sigma_0 = e_0 = 0
    on_e0 = on_s & (d > 0.0)
    on_e1 = (d > 0.0) & (k < N)
    c_e0 = np.where(k < N, d - 0.5 * d * d, d)
    parts_r += [r + j[on_s], r + j[on_e0], r + j[on_e1]]
    parts_c += [k[on_s] - 1, N + k[on_e0] - 1, N + k[on_e1]]
    parts_v += [sgn[on_s], (sgn * c_e0)[on_e0], (sgn * 0.5 * d * d)[on_e1]]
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
    run = backend.solve(P, q, A, b, struct.n_zero, deadline)
    verified = run.raw in backend.INFEASIBLE and backend.farkas_holds(
        A, b, struct.n_zero, run.z, feasible_box(prob, struct.n)
    )
    return run, t_build, verified
