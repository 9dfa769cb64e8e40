r"""``scp-path``: the nlp-path problem by sequential convex programming (cvxpy + Clarabel).

Same decision variables, dynamics, objective and limits as ``nlp-path``
(``formulations/nlp-path.md``), same frame and units (:mod:`ptcot_opt.planners.nlp.setup`);
the written maths of the convexification is ``formulations/scp-path.md``. Each SCP iteration
solves one second-order cone program, built once per grid with cvxpy ``Parameter`` objects
(DPP) and re-solved with new parameters through :mod:`ptcot_opt.solvers.cvxpy`:

.. math::

    \min\; J(z) + \lambda \sum_k \sigma_k \quad\text{s.t.}\quad
    \bar n_k\cdot(p_k - q_k) \ge r - \sigma_k,\; \sigma_k \ge 0,\;
    \|p_k - \bar p_k\|_\infty \le \rho,

where :math:`\bar n_k` is the unit vector from the intruder to the previous iterate at sample
``k``: the half-space lies inside the non-convex separation set :math:`|p_k - q_k| \ge r`
(eq. 3.17 at the samples), so every iterate without slack is separated at the samples.
:math:`|a| \le a_{max}` and :math:`|v| \le v_{max}` are exact cones; :math:`|v| \ge v_{min}` and
the turn rate are linearised conservatively around the previous iterate (a half-space in
velocity that contains the whole step); the bilinear :math:`v\times a` is linearised (its error
is second order in the trust region). The trust radius :math:`\rho` grows or shrinks with the
ratio of actual to predicted decrease of the penalised objective. The starts, the
sampling-margin rounds and the best certified plan are the one multistart loop
(:func:`ptcot_opt.planners.multistart.search`), from the warm starts of
:mod:`ptcot_opt.planners.nlp.starts`; every plan is certified by
:func:`~ptcot_opt.certify.verify`.
"""

from __future__ import annotations

import math
import threading
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._types import FloatArray
from ..certify import verify
from ..geometry import side_name
from ..kinematics import Trajectory
from ..measures import measure
from ..planning import (
    Deadline,
    Encounter,
    Limits,
    Option,
    Options,
    Plan,
    SolveStats,
    Status,
)
from ..solvers import cvxpy as cvxpy_
from ..solvers.cvxpy import cvxpy_module
from .multistart import Round, Search, Start
from .nlp.path import LONG_SLACK, PathForm
from .nlp.planner import PROBLEM_OPTIONS, NLPManoeuvre, check_search, weights
from .nlp.search import (
    Starts,
    certificate_of,
    guided_search,
    summaries,
)
from .nlp.setup import Disc, Setup, Weights, setup, start_refusal
from .nlp.zones import separation

__all__ = ["SCP_STATUS", "SCPPath", "cache_clear"]


#: How an SCP run ended (the plan's ``raw_status``, after "SCP ") -> the plan's status before
#: certification. SCP is a local method: it never proves anything, so its failures are
#: ``not-found`` (no certified plan, no proof that none exists), never ``infeasible``; one
#: convex subproblem's status is :data:`ptcot_opt.solvers.cvxpy.CVXPY_STATUS`'s, whose
#: "optimal" and "infeasible" are true of that subproblem only.
SCP_STATUS: Mapping[str, Status] = {
    "converged": Status.LOCALLY_OPTIMAL,
    "max_iter": Status.FEASIBLE,  # a slack-free iterate: separated at the samples
    "trust region collapsed": Status.FEASIBLE,
    "max_iter with separation slack": Status.NOT_FOUND,
    "trust region collapsed with separation slack": Status.NOT_FOUND,
    "subproblem infeasible": Status.NOT_FOUND,
    "subproblem infeasible_inaccurate": Status.NOT_FOUND,
    "time limit": Status.NOT_FOUND,
}

_OPTIONS = Options(
    check=check_search,
    **{
        **PROBLEM_OPTIONS,
        "n_steps": Option(150, "int", lo=8, hi=2000, doc="steps of the uniform time grid"),
    },
    max_iter=Option(40, "int", lo=1, hi=10_000, doc="SCP iterations per start"),
    tol=Option(1e-4, "float", lo=0.0, lo_open=True, doc="relative objective change that stops"),
    trust_region=Option(1.0, "float", lo=0.0, lo_open=True, doc="initial trust radius (rU + rT)"),
    penalty=Option(1e3, "float", lo=0.0, lo_open=True, doc="weight of the separation slack"),
)


@dataclass(frozen=True, slots=True)
class _SCPSettings:
    """The parsed options the iteration reads (a typed view, not a parser)."""

    weights: Weights
    fixed_arrival: bool
    max_iter: int
    tol: float
    trust_region: float
    penalty: float


class _Subproblem:
    """The convex subproblem for one grid size, with every encounter quantity a Parameter."""

    def __init__(
        self, N: int, heading_cone: bool, n_hazards: int = 1, long_rows: bool = False
    ) -> None:
        cp = cvxpy_module()
        t0 = time.perf_counter()
        n1 = N + 1
        self.N = N
        self.long_rows = long_rows
        X, Y, VX, VY = (cp.Variable(n1, name=n) for n in ("X", "Y", "VX", "VY"))
        AX, AY = cp.Variable(N, name="AX"), cp.Variable(N, name="AY")
        E = cp.Variable(nonneg=True, name="E")
        sigs = [cp.Variable(N, nonneg=True, name=f"sigma{h}") for h in range(n_hazards)]
        P = {
            name: cp.Parameter(size, name=name) if size else cp.Parameter(name=name)
            for name, size in (
                ("dt", 0),
                ("dt2h", 0),
                ("ux", N),
                ("uy", N),
                ("wlo", N),  # speed lower bound per step (v_min), or a huge negative if none
                ("lin_c0", N),  # linearised cross product: c ≈ c0 + gx·a + gv·v
                ("cax", N),
                ("cay", N),
                ("cvx", N),
                ("cvy", N),
                ("t0x", N),  # turn RHS at the step start: t0x vx + t0y vy - t0c
                ("t0y", N),
                ("t0c", N),
                ("t1x", N),  # ... and at the step end
                ("t1y", N),
                ("t1c", N),
                ("x_lo", 0),  # arrival window on x_N (fixed arrival: both s_nom)
                ("x_hi", 0),
                ("Xc", N),
                ("Yc", N),
                ("rho", 0),
                ("mask", N),
                ("s_nom", 0),
                ("v_hi", 0),
                ("a_hi", 0),
                ("vx_lo", 0),
            )
        }
        # separation from hazard h: the half-space nx·X + ny·Y >= b (around the iterate)
        H = [
            {k: cp.Parameter(N, name=f"{k}{h}") for k in ("nx", "ny", "b")}
            for h in range(n_hazards)
        ]
        self.H = H
        P["cpsi"] = cp.Parameter(nonneg=True, name="cpsi")
        W = {n: cp.Parameter(nonneg=True, name=n) for n in ("w_ct", "w_pk", "w_lag", "w_u", "lam")}
        self.P, self.W = P, W
        dt, dt2h = P["dt"], P["dt2h"]
        cons = [
            X[1:] == X[:-1] + dt * VX[:-1] + dt2h * AX,
            Y[1:] == Y[:-1] + dt * VY[:-1] + dt2h * AY,
            VX[1:] == VX[:-1] + dt * AX,
            VY[1:] == VY[:-1] + dt * AY,
            X[0] == 0,
            Y[0] == 0,
            VX[0] == 1,
            VY[0] == 0,
            Y[N] == 0,
            VX[N] == 1,
            VY[N] == 0,
            cp.norm(cp.vstack([AX, AY]), 2, axis=0) <= P["a_hi"],
            cp.norm(cp.vstack([VX[1:], VY[1:]]), 2, axis=0) <= P["v_hi"],
            cp.multiply(P["mask"], AX) == 0,
            cp.multiply(P["mask"], AY) == 0,
            # separation: half-spaces around the previous iterate (inside the separated set)
            *[
                cp.multiply(Hh["nx"], X[1:]) + cp.multiply(Hh["ny"], Y[1:]) >= Hh["b"] - sg
                for Hh, sg in zip(H, sigs, strict=True)
            ],
            # v_min: u_k·v >= v_min at both ends of step k (so on the whole step)
            cp.multiply(P["ux"], VX[:-1]) + cp.multiply(P["uy"], VY[:-1]) >= P["wlo"],
            cp.multiply(P["ux"], VX[1:]) + cp.multiply(P["uy"], VY[1:]) >= P["wlo"],
            cp.abs(Y[1:]) <= E,
            cp.abs(X[1:] - P["Xc"]) <= P["rho"],
            cp.abs(Y[1:] - P["Yc"]) <= P["rho"],
        ]
        cross = (
            P["lin_c0"]
            + cp.multiply(P["cax"], AX)
            + cp.multiply(P["cay"], AY)
            + cp.multiply(P["cvx"], VX[:-1])
            + cp.multiply(P["cvy"], VY[:-1])
        )
        rhs0 = cp.multiply(P["t0x"], VX[:-1]) + cp.multiply(P["t0y"], VY[:-1]) - P["t0c"]
        rhs1 = cp.multiply(P["t1x"], VX[1:]) + cp.multiply(P["t1y"], VY[1:]) - P["t1c"]
        cons += [cp.abs(cross) <= rhs0, cp.abs(cross) <= rhs1]
        if long_rows:  # |a·v|/|v| <= a_long at both ends of the step, v's direction frozen
            for k in ("l0x", "l0y", "l1x", "l1y"):
                P[k] = cp.Parameter(N, name=k)
            P["al_hi"] = cp.Parameter(nonneg=True, name="al_hi")
            cons += [
                cp.abs(cp.multiply(P["l0x"], AX) + cp.multiply(P["l0y"], AY)) <= P["al_hi"],
                cp.abs(cp.multiply(P["l1x"], AX) + cp.multiply(P["l1y"], AY)) <= P["al_hi"],
            ]
        if heading_cone:
            cons.append(P["cpsi"] * cp.norm(cp.vstack([VX[1:], VY[1:]]), 2, axis=0) <= VX[1:])
        else:
            cons.append(P["vx_lo"] <= VX)
        lag = cp.Variable(name="lag")  # a variable, so that w_lag * lag² stays DPP
        cons += [lag == P["s_nom"] - X[N], X[N] >= P["x_lo"], X[N] <= P["x_hi"]]
        obj = (
            W["w_ct"] * cp.sum_squares(Y[1:]) / N
            + W["w_pk"] * cp.square(E)
            + W["w_lag"] * cp.square(lag)
            + W["w_u"] * (cp.sum_squares(AX) + cp.sum_squares(AY)) / N
            + W["lam"] * sum((cp.sum(sg) for sg in sigs), cp.Constant(0.0))
        )
        self.problem = cp.Problem(cp.Minimize(obj), cons)
        self.vars = (X, Y, VX, VY, AX, AY, E)
        self.build_time = time.perf_counter() - t0
        self.compile_time = 0.0
        self._compiler: threading.Thread | None = None
        self._compile_error: list[BaseException] = []
        self._lock = threading.Lock()

    def ready(self, timeout: float) -> bool:
        """Whether cvxpy's compilation of the problem (its parameters' map into Clarabel's
        data, done once and cached by cvxpy: 1.6-5.8 s for a comb or a 40-vertex star) is
        done, waiting at most ``timeout`` s. It runs in a background thread, so that a call
        keeps its time limit with a cold cache; the next call finds it done. A failed
        compilation is reported by the solve itself (it compiles again there)."""
        cp = cvxpy_module()
        with self._lock:
            if self._compiler is None:

                def work() -> None:
                    t0 = time.perf_counter()
                    try:
                        with warnings.catch_warnings():
                            warnings.simplefilter("ignore")
                            self.problem.get_problem_data(cp.CLARABEL)
                    except Exception as exc:  # the solve reports it
                        self._compile_error.append(exc)
                    self.compile_time = time.perf_counter() - t0

                self._compiler = threading.Thread(
                    target=work, name="ptcot-scp-compile", daemon=True
                )
                self._compiler.start()
            thread = self._compiler
        thread.join(max(timeout, 0.0))
        return not thread.is_alive()


_CACHE: dict[tuple[int, bool, int, bool], _Subproblem] = {}


def cache_clear() -> None:
    """Forget every cached subproblem (the next plan builds and compiles again)."""
    _CACHE.clear()


@dataclass(slots=True)
class _Iterate:
    X: FloatArray
    Y: FloatArray
    VX: FloatArray
    VY: FloatArray
    AX: FloatArray
    AY: FloatArray


def _true_merit(
    s: Setup, z: _Iterate, radii: tuple[float, ...], o: _SCPSettings
) -> tuple[float, float]:
    """(objective, penalised merit) of an iterate in the true (non-convex) problem, in the
    NLP's units (the objective in units of R is ``s.kappa`` times it); ``radii`` are the
    hazards' sampled radii (units of L)."""
    N = s.N
    w = o.weights
    lag = s.s_nom - z.X[N]
    a_hi = s.limits.a_max * s.L / (s.V * s.V)
    J = (
        w.w_cross_track * float(np.sum(z.Y[1:] ** 2)) / N
        + w.w_peak * float(np.abs(z.Y).max()) ** 2
        + w.w_lag * lag * lag
        + w.w_effort * float(np.sum(z.AX**2 + z.AY**2)) / (a_hi * a_hi * N) / s.kappa
    )
    viol = 0.0
    pts = np.stack([z.X[1:], z.Y[1:]], axis=1)
    for h, r in zip(s.hazards, radii, strict=True):
        if isinstance(h, Disc):
            d = np.hypot(z.X[1:] - h.qx[1:], z.Y[1:] - h.qy[1:])
        else:
            d = separation(h.vertices, pts)[0]
        viol += float(np.maximum(0.0, r - d).sum())
    if s.limits.long_bound:  # the along-track bound, which the subproblem linearises
        al = s.limits.a_along * LONG_SLACK / (s.V * s.V / s.L)
        for vx, vy in ((z.VX[:-1], z.VY[:-1]), (z.VX[1:], z.VY[1:])):
            sp = np.maximum(np.hypot(vx, vy), 1e-9)
            viol += float(np.maximum(0.0, np.abs(vx * z.AX + vy * z.AY) / sp - al).sum())
    return J, J + o.penalty * viol


class SCPPath:
    r"""``scp-path``: nlp-path by sequential convex programming (``formulations/scp-path.md``).

    Objective and constraints as :class:`~ptcot_opt.planners.nlp.NLPPath`; per iteration the
    separation (eq. 3.17 at the samples) is a half-space around the previous iterate with an
    :math:`\ell_1` slack penalty ``penalty``, ``|a| <= a_max`` and ``|v| <= v_max`` are exact
    cones, ``|v| >= v_min`` and the turn rate are linearised, and a trust region (initial
    ``trust_region`` in units of ``rU + rT``) bounds the position change. Options as nlp-path
    (declared in :attr:`options`), with ``max_iter`` the SCP iterations (40) and ``tol``
    (1e-4) the relative objective change that stops them, and ``time_limit`` (10 s) one budget
    for the whole call (polled per iteration, handed to Clarabel). Statuses:
    :data:`SCP_STATUS` (never ``optimal`` nor ``infeasible`` from the iteration;
    ``infeasible`` only for a current speed outside the speed bounds, with the proof).
    """

    name = "scp-path"
    multi_hazard = True
    options = _OPTIONS

    def plan(self, encounter: Encounter, limits: Limits, **o: Any) -> Plan:
        t_begin = time.perf_counter()
        deadline = Deadline(o["time_limit"])
        deadline.start = t_begin
        settings = _SCPSettings(
            weights=weights(o),
            fixed_arrival=bool(o["fixed_arrival"]),
            max_iter=int(o["max_iter"]),
            tol=float(o["tol"]),
            trust_region=float(o["trust_region"]),
            penalty=float(o["penalty"]),
        )
        refusal = start_refusal(encounter, limits)
        if refusal is not None:
            return self._give_up(encounter, limits, Status.INFEASIBLE, refusal, deadline)
        v_hi = limits.speed_bounds(encounter.own.speed)[1]
        n_steps = int(o["n_steps"])
        s = setup(encounter, limits, n_steps, v_hi)
        heading_rows = PathForm.structure(s)[0]
        key = (n_steps, heading_rows, len(s.hazards), limits.long_bound)
        sub = _CACHE.get(key)
        cached = sub is not None
        if sub is None:
            sub = _CACHE[key] = _Subproblem(n_steps, *key[1:])
        build_time = 0.0 if cached else sub.build_time
        if deadline.expired():
            msg = f"{deadline.message()} while building the subproblem"
            return self._give_up(encounter, limits, Status.NOT_FOUND, msg, deadline)
        if not sub.ready(deadline.remaining()):
            msg = (
                f"{deadline.message()} while cvxpy compiled the subproblem (the compilation "
                "goes on in the background; a later call with this structure reuses it)"
            )
            return self._give_up(encounter, limits, Status.NOT_FOUND, msg, deadline)

        def solve(
            start: Start, margins: tuple[float, ...], prev: Round | None, dl: Deadline
        ) -> Round:
            z = _initial(s, start.guess) if prev is None else prev.state
            radii = tuple((h.r_base + m) / s.L for h, m in zip(s.hazards, margins, strict=True))
            z, status, raw, it, t_solve = self._scp(s, settings, sub, z, radii, dl)
            traj = _decode(s, z)
            J, _ = _true_merit(s, z, radii, settings)
            return Round(
                status=status,
                raw_status=raw,
                trajectory=traj,
                certificate=verify(traj, s.sit, s.limits),
                objective=float(J * s.kappa),  # in units of R (see nlp.setup.Setup)
                iterations=it,
                solve_time=t_solve,
                timed_out=raw == "time limit",
                state=z,
            )

        found, st = guided_search(encounter, limits, s, o, deadline, solve, speed_class=True)
        if not found.attempts:
            msg = f"{deadline.message()} before the first SCP iteration"
            return self._give_up(encounter, limits, Status.NOT_FOUND, msg, deadline)
        return self._plan(encounter, s, found, st, deadline, t_begin, build_time, cached, o)

    def _plan(
        self,
        encounter: Encounter,
        s: Setup,
        found: Search,
        st: Starts,
        deadline: Deadline,
        t_begin: float,
        build_time: float,
        cached: bool,
        o: Mapping[str, Any],
    ) -> Plan:
        best = found.best or found.closest
        assert best is not None  # at least one attempt (checked by the caller)
        ok = best.certified
        ms = measure(best.last.trajectory, encounter)
        side = ms.side
        records = summaries(found, encounter, st, best, side)
        man = NLPManoeuvre.of_search(
            self.name, s, found, st, best, ms, records, peak_turn_rate=ms.turn_rate
        )
        cert = certificate_of(best.last)
        raw = best.last.raw_status
        timed_out = found.timed_out
        if ok:
            status, message = best.status, f"SCP {raw}: certified"
            if side:
                message += f", side {side_name(side)}"
            if status is Status.LOCALLY_OPTIMAL:
                message += " (a local optimum of the sampled problem)"
            if timed_out:
                message += f"; {deadline.message()}: not every start was solved"
        elif timed_out:
            status = Status.NOT_FOUND
            message = f"{deadline.message()}: no certified plan yet (SCP {raw})"
        elif best.last.claims:
            status = Status.UNCERTIFIED
            message = (
                f"SCP {raw}, but the exact check found separation lost "
                f"(clearance {cert.min_clearance:.1f} m)"
            )
        elif best.status is Status.NOT_FOUND:
            status = Status.NOT_FOUND
            message = (
                f"SCP {raw}: no separated plan found by this local method "
                "(not a proof that none exists)"
            )
        else:
            status, message = best.status, f"SCP {raw}"
        stats = found.stats(
            build_time=build_time,
            total_time=time.perf_counter() - t_begin,
            backend="cvxpy-clarabel",
            raw_status=raw,
            extra={
                "cached_build": cached,
                "length_unit": s.L,
                "time_limit": o["time_limit"],
                "timed_out": timed_out,
                "sides": records,
                "classes_skipped": st.skipped,
            },
        )
        return best.plan(status, message, man, cert, stats, self.name)

    def _give_up(
        self, enc: Encounter, limits: Limits, status: Status, message: str, deadline: Deadline
    ) -> Plan:
        traj = enc.nominal()
        stats = SolveStats(total_time=deadline.elapsed(), backend="cvxpy-clarabel")
        cert = verify(traj, enc, limits)
        return Plan.unplanned(
            status, message, traj, certificate=cert, stats=stats, method=self.name
        )

    # ----------------------------------------------------------------- one start
    def _scp(
        self,
        s: Setup,
        o: _SCPSettings,
        sub: _Subproblem,
        z: _Iterate,
        r: tuple[float, ...],
        deadline: Deadline,
    ) -> tuple[_Iterate, Status, str, int, float]:
        lim = s.limits
        N = s.N
        P, W = sub.P, sub.W
        v_lo, v_hi = lim.speed_bounds(s.V)
        # a current speed just outside the bounds (within Limits.speed_within's slack, which
        # the refusal lets through) is their edge: the exact cones would be infeasible at t = 0
        v_lo, v_hi = min(v_lo, s.V), max(v_hi, s.V)
        acc_unit = s.V * s.V / s.L
        om = None if lim.turn_rate_max is None else 0.98 * lim.turn_rate_max * s.L / s.V
        P["dt"].value = s.dth
        P["dt2h"].value = 0.5 * s.dth * s.dth
        P["s_nom"].value = s.s_nom
        P["v_hi"].value = v_hi / s.V
        P["a_hi"].value = lim.a_max / acc_unit
        if sub.long_rows:
            P["al_hi"].value = lim.a_along * LONG_SLACK / acc_unit
        P["vx_lo"].value = (v_lo / s.V) * math.cos(lim.max_heading_change)
        P["cpsi"].value = max(0.0, math.cos(lim.max_heading_change))
        mask = np.zeros(N)
        mask[: s.k_start] = 1.0
        P["mask"].value = mask
        P["x_lo"].value = s.s_nom if o.fixed_arrival else -1e6
        P["x_hi"].value = s.s_nom if o.fixed_arrival else 1e6
        w = o.weights
        W["w_ct"].value, W["w_pk"].value = w.w_cross_track, w.w_peak
        W["w_lag"].value, W["lam"].value = w.w_lag, o.penalty
        W["w_u"].value = w.w_effort / (P["a_hi"].value ** 2) / s.kappa
        rho = o.trust_region
        J, merit = _true_merit(s, z, r, o)
        t_solve = 0.0
        it = 0
        for it in range(1, o.max_iter + 1):
            if deadline.expired():
                return z, SCP_STATUS["time limit"], "time limit", it - 1, t_solve
            self._linearise(sub, s, z, r, v_lo / s.V, om)
            P["rho"].value = rho
            res = cvxpy_.solve(sub.problem, time_limit=deadline.remaining())
            t_solve += res.solve_time
            sp_status, mapped = res.raw_status, res.status
            if mapped not in (Status.OPTIMAL, Status.FEASIBLE) and deadline.expired():
                return z, SCP_STATUS["time limit"], "time limit", it, t_solve
            if mapped is Status.INFEASIBLE:
                if rho < 64.0 * o.trust_region:  # the trust region may be what is infeasible
                    rho *= 2.0
                    continue
                raw = f"subproblem {sp_status}"
                return z, SCP_STATUS.get(raw, Status.NOT_FOUND), raw, it, t_solve
            if mapped is Status.SOLVER_ERROR:
                return z, Status.SOLVER_ERROR, f"subproblem {sp_status}", it, t_solve
            X, Y, VX, VY, AX, AY, _ = (np.asarray(v.value, dtype=float) for v in sub.vars)
            cand = _Iterate(X, Y, VX, VY, AX, AY)
            predicted = merit - res.value
            J_new, merit_new = _true_merit(s, cand, r, o)
            actual = merit - merit_new
            ratio = actual / predicted if predicted > 1e-12 else 1.0
            step = float(max(np.abs(X - z.X).max(), np.abs(Y - z.Y).max()))
            if ratio > 0.0 or predicted <= 1e-12:
                z, J_old, merit = cand, J, merit_new
                J = J_new
                if ratio > 0.75 and step > 0.5 * rho:
                    rho = min(2.0 * rho, 64.0 * o.trust_region)
                elif ratio < 0.25:
                    rho *= 0.5
                converged = abs(J_old - J) <= o.tol * max(1.0, abs(J)) and (
                    step <= 1e-3 or ratio > 0.999
                )
                if converged and merit - J <= 1e-9:
                    return z, SCP_STATUS["converged"], "converged", it, t_solve
            else:
                rho *= 0.5
            if rho < 1e-6:
                raw = "trust region collapsed"
                if merit - J > 1e-9:
                    raw += " with separation slack"
                return z, SCP_STATUS[raw], raw, it, t_solve
        raw = "max_iter"
        if merit - J > 1e-9:  # separation slack left: not a feasible point of the problem
            raw = "max_iter with separation slack"
        return z, SCP_STATUS[raw], raw, it, t_solve

    @staticmethod
    def _linearise(
        sub: _Subproblem,
        s: Setup,
        z: _Iterate,
        radii: tuple[float, ...],
        vmin: float,
        om: float | None,
    ) -> None:
        P = sub.P
        pts = np.stack([z.X[1:], z.Y[1:]], axis=1)
        for Hh, h, r in zip(sub.H, s.hazards, radii, strict=True):
            if isinstance(h, Disc):  # the tangent half-space of the disc |p - q| >= r
                dx, dy = z.X[1:] - h.qx[1:], z.Y[1:] - h.qy[1:]
                d = np.maximum(np.hypot(dx, dy), 1e-9)
                nx, ny = dx / d, dy / d
                b = nx * h.qx[1:] + ny * h.qy[1:] + r
            else:  # the piece's supporting line moved r towards the iterate
                _, n = separation(h.vertices, pts)
                nx, ny = n[:, 0], n[:, 1]
                b = np.max(np.outer(nx, h.vx) + np.outer(ny, h.vy), axis=1) + r
            Hh["nx"].value, Hh["ny"].value, Hh["b"].value = nx, ny, b
        P["Xc"].value, P["Yc"].value = z.X[1:], z.Y[1:]  # trust-region centre
        # velocity half-space per step, containing the whole step: u_k = unit(v̄_k + v̄_k+1)
        mx, my = z.VX[:-1] + z.VX[1:], z.VY[:-1] + z.VY[1:]
        m = np.maximum(np.hypot(mx, my), 1e-9)
        ux, uy = mx / m, my / m
        P["ux"].value, P["uy"].value = ux, uy
        P["wlo"].value = np.full(s.N, vmin)
        if sub.long_rows:  # the along-track directions at both ends of each step
            for end, vx, vy in (("0", z.VX[:-1], z.VY[:-1]), ("1", z.VX[1:], z.VY[1:])):
                sp = np.maximum(np.hypot(vx, vy), 1e-9)
                P[f"l{end}x"].value, P[f"l{end}y"].value = vx / sp, vy / sp
        # v × a ≈ v̄×ā + v̄×(a-ā) + (v-v̄)×ā = -v̄×ā + v̄x ay - v̄y ax + vx āy - vy āx
        vbx, vby = z.VX[:-1], z.VY[:-1]
        P["lin_c0"].value = -(vbx * z.AY - vby * z.AX)
        P["cax"].value, P["cay"].value = -vby, vbx
        P["cvx"].value, P["cvy"].value = z.AY, -z.AX
        zero = np.zeros(s.N)
        if om is None:  # no turn-rate bound: a right-hand side no |v × a| reaches
            for k in ("t0x", "t0y", "t1x", "t1y"):
                P[k].value = zero
            P["t0c"].value = P["t1c"].value = np.full(s.N, -1e6)
        else:  # |v(τ)|² >= (u·v(τ))² >= 2 w̄ (u·v) - w̄² (tangent of the convex square)
            w0 = ux * z.VX[:-1] + uy * z.VY[:-1]
            w1 = ux * z.VX[1:] + uy * z.VY[1:]
            P["t0x"].value, P["t0y"].value = 2.0 * om * w0 * ux, 2.0 * om * w0 * uy
            P["t1x"].value, P["t1y"].value = 2.0 * om * w1 * ux, 2.0 * om * w1 * uy
            P["t0c"].value, P["t1c"].value = om * w0 * w0, om * w1 * w1


def _initial(s: Setup, warm: Trajectory) -> _Iterate:
    """The first iterate: ``warm`` resampled as nlp-path's natural vector."""
    g = PathForm.guess(s, warm)
    N = s.N
    n1 = N + 1
    return _Iterate(
        X=g[:n1], Y=g[n1 : 2 * n1], VX=g[2 * n1 : 3 * n1], VY=g[3 * n1 : 4 * n1],
        AX=g[4 * n1 : 4 * n1 + N], AY=g[4 * n1 + N : 4 * n1 + 2 * N],
    )  # fmt: skip


def _decode(s: Setup, z: _Iterate) -> Trajectory:
    acc = s.world_vec(z.AX, z.AY, s.V * s.V / s.L)
    return Trajectory.from_controls(s.enc.own.p, s.enc.own.v, s.times, acc, name=s.enc.own.name)
