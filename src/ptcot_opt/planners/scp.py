r"""``scp-path``: the nlp-path problem by sequential convex programming (cvxpy + Clarabel).

Same decision variables, dynamics, objective and limits as ``nlp-path``
(``formulations/nlp-path.md``), same frame and units; the written maths of the convexification
is ``formulations/scp-path.md``. Each SCP iteration solves one second-order cone program, built
once per grid with cvxpy ``Parameter`` objects (DPP) and re-solved with new parameters:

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
ratio of actual to predicted decrease of the penalised objective. Both turn sides are solved
from the ``thesis-position`` dog-leg and its mirror image; every plan is certified by
:func:`~ptcot_opt.certify.verify` with the same sampling-margin loop as the NLPs.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..certify import Certificate, verify
from ..exceptions import BackendNotFound, FormulationError
from ..kinematics import Trajectory
from ..planning import (
    DEFAULT_TIME_LIMIT,
    Deadline,
    Encounter,
    Limits,
    NoManoeuvre,
    Plan,
    SolveStats,
    Status,
)
from .nlp.planner import (
    _SIDES,
    NLPManoeuvre,
    _mirror,
    _opt_bool,
    _opt_float,
    _opt_int,
    _opt_time_limit,
    _PathForm,
    _Setup,
    _setup,
    _speed_refusal,
    plan_metrics,
    thesis_warm_start,
)

__all__ = ["CLARABEL_STATUS", "SCP_STATUS", "SCPPath"]

FloatArray = NDArray[np.float64]

#: cvxpy problem status (Clarabel through cvxpy) -> Status of one *convex subproblem* (its
#: "optimal" and "infeasible" are true of that subproblem; a plan's status is SCP_STATUS's).
#: Anything not listed (e.g. Clarabel's time limit, "user_limit") is a solver error.
CLARABEL_STATUS: Mapping[str, Status] = {
    "optimal": Status.OPTIMAL,
    "optimal_inaccurate": Status.FEASIBLE,
    "infeasible": Status.INFEASIBLE,
    "infeasible_inaccurate": Status.INFEASIBLE,
}

#: How an SCP run ended (the plan's ``raw_status``, after "SCP ") -> the plan's status before
#: certification. SCP is a local method: it never proves anything, so its failures are
#: ``not-found`` (no certified plan, no proof that none exists), never ``infeasible``.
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

_OPTIONS: dict[str, Any] = {
    "time_limit": DEFAULT_TIME_LIMIT,
    "n_steps": 150,
    "w_cross_track": 1.0,
    "w_peak": 1.0,
    "w_lag": 0.05,
    "w_effort": 0.01,
    "fixed_arrival": False,
    "sides": "both",
    "warm_start": True,
    "sample_margin": None,
    "max_rounds": 5,
    "max_iter": 40,
    "tol": 1e-4,
    "trust_region": 1.0,
    "penalty": 1e3,
}


@dataclass(frozen=True, slots=True)
class _SCPOptions:
    n_steps: int
    w_cross_track: float
    w_peak: float
    w_lag: float
    w_effort: float
    fixed_arrival: bool
    sides: str
    warm_start: bool
    sample_margin: float | None
    max_rounds: int
    max_iter: int
    tol: float
    trust_region: float
    penalty: float
    time_limit: float = DEFAULT_TIME_LIMIT

    @classmethod
    def parse(cls, o: Mapping[str, Any]) -> _SCPOptions:
        if o["sides"] not in _SIDES:
            raise FormulationError(
                f"sides: expected one of {', '.join(_SIDES)}, got {o['sides']!r}"
            )
        sm = o["sample_margin"]
        return cls(
            n_steps=_opt_int(o, "n_steps", 8, 2000),
            w_cross_track=_opt_float(o, "w_cross_track"),
            w_peak=_opt_float(o, "w_peak"),
            w_lag=_opt_float(o, "w_lag"),
            w_effort=_opt_float(o, "w_effort"),
            fixed_arrival=_opt_bool(o, "fixed_arrival"),
            sides=o["sides"],
            warm_start=_opt_bool(o, "warm_start"),
            sample_margin=None if sm is None else _opt_float(o, "sample_margin"),
            max_rounds=_opt_int(o, "max_rounds", 1, 50),
            max_iter=_opt_int(o, "max_iter", 1, 10_000),
            tol=_opt_float(o, "tol", positive=True),
            trust_region=_opt_float(o, "trust_region", positive=True),
            penalty=_opt_float(o, "penalty", positive=True),
            time_limit=_opt_time_limit(o),
        )


def _cvxpy() -> Any:
    try:
        import cvxpy
    except ImportError as exc:  # pragma: no cover - cvxpy is a core dependency
        raise BackendNotFound("cvxpy: the cvxpy backend is not installed") from exc
    if "CLARABEL" not in cvxpy.installed_solvers():  # pragma: no cover
        raise BackendNotFound("clarabel: the Clarabel solver is not installed for cvxpy")
    return cvxpy


class _Subproblem:
    """The convex subproblem for one grid size, with every encounter quantity a Parameter."""

    def __init__(self, N: int, heading_cone: bool) -> None:
        cp = _cvxpy()
        t0 = time.perf_counter()
        n1 = N + 1
        self.N = N
        X, Y, VX, VY = (cp.Variable(n1, name=n) for n in ("X", "Y", "VX", "VY"))
        AX, AY = cp.Variable(N, name="AX"), cp.Variable(N, name="AY")
        E = cp.Variable(nonneg=True, name="E")
        sig = cp.Variable(N, nonneg=True, name="sigma")
        P = {
            name: cp.Parameter(size, name=name) if size else cp.Parameter(name=name)
            for name, size in (
                ("dt", 0),
                ("dt2h", 0),
                ("nx", N),
                ("ny", N),
                ("b", N),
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
            # separation: half-spaces around the previous iterate (inside |p - q| >= r)
            cp.multiply(P["nx"], X[1:]) + cp.multiply(P["ny"], Y[1:]) >= P["b"] - sig,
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
            + W["lam"] * cp.sum(sig)
        )
        self.problem = cp.Problem(cp.Minimize(obj), cons)
        self.vars = (X, Y, VX, VY, AX, AY, E, sig)
        self.build_time = time.perf_counter() - t0
        self.compiled = False


_CACHE: dict[tuple[int, bool], _Subproblem] = {}


@dataclass(slots=True)
class _Iterate:
    X: FloatArray
    Y: FloatArray
    VX: FloatArray
    VY: FloatArray
    AX: FloatArray
    AY: FloatArray


def _true_merit(s: _Setup, z: _Iterate, r: float, o: _SCPOptions) -> tuple[float, float]:
    """(objective, penalised merit) of an iterate in the true (non-convex) problem, in the
    NLP's units (the objective in units of rU + rT is ``s.kappa`` times it)."""
    N = s.N
    lag = s.s_nom - z.X[N]
    a_hi = s.limits.a_max * s.L / (s.V * s.V)
    J = (
        o.w_cross_track * float(np.sum(z.Y[1:] ** 2)) / N
        + o.w_peak * float(np.abs(z.Y).max()) ** 2
        + o.w_lag * lag * lag
        + o.w_effort * float(np.sum(z.AX**2 + z.AY**2)) / (a_hi * a_hi * N) / s.kappa
    )
    d = np.hypot(z.X[1:] - s.qx[1:], z.Y[1:] - s.qy[1:])
    viol = float(np.maximum(0.0, r - d).sum())
    return J, J + o.penalty * viol


class SCPPath:
    r"""``scp-path``: nlp-path by sequential convex programming (``formulations/scp-path.md``).

    Objective and constraints as :class:`~ptcot_opt.planners.nlp.planner.NLPPath`; per iteration the
    separation (eq. 3.17 at the samples) is a half-space around the previous iterate with an
    :math:`\ell_1` slack penalty ``penalty``, ``|a| <= a_max`` and ``|v| <= v_max`` are exact
    cones, ``|v| >= v_min`` and the turn rate are linearised, and a trust region (initial
    ``trust_region`` in units of ``rU + rT``) bounds the position change. Options as nlp-path,
    with ``max_iter`` the SCP iterations (40) and ``tol`` (1e-4) the relative objective change
    that stops them, and ``time_limit`` (10 s) one budget for the whole call (polled per
    iteration, handed to Clarabel). Statuses: :data:`SCP_STATUS` (never ``optimal`` nor
    ``infeasible`` from the iteration; ``infeasible`` only for a current speed outside the
    speed bounds, with the proof).
    """

    name = "scp-path"
    options: Mapping[str, Any] = dict(_OPTIONS)

    def plan(self, encounter: Encounter, limits: Limits, **options: Any) -> Plan:
        t_begin = time.perf_counter()
        merged = dict(self.options)
        unknown = sorted(set(options) - set(merged))
        if unknown:
            raise FormulationError(f"{unknown[0]}: unknown option for method {self.name!r}")
        merged.update(options)
        o = _SCPOptions.parse(merged)
        deadline = Deadline(o.time_limit)
        deadline.start = t_begin
        refusal = _speed_refusal(encounter, limits)
        if refusal is not None:
            return self._give_up(encounter, limits, Status.INFEASIBLE, refusal, deadline)
        v_hi = limits.speed_bounds(encounter.own.speed)[1]
        s = _setup(encounter, limits, o.n_steps, v_hi)
        (heading_rows,) = _PathForm.structure(s)
        key = (o.n_steps, heading_rows)
        sub = _CACHE.get(key)
        cached = sub is not None
        if sub is None:
            sub = _CACHE[key] = _Subproblem(o.n_steps, heading_rows)
        build_time = 0.0 if cached else sub.build_time
        if deadline.expired():
            msg = f"{deadline.message()} while building the subproblem"
            return self._give_up(encounter, limits, Status.NOT_FOUND, msg, deadline)
        dogleg, thesis_side, source = thesis_warm_start(
            encounter, limits, time_limit=deadline.remaining()
        )
        starts: list[tuple[str, Trajectory]]
        if not o.warm_start:
            starts = [("cold", encounter.nominal())]
            source = "nominal (cold)"
        else:
            starts = []
            if o.sides in ("both", "thesis"):
                starts.append(("thesis", dogleg))
            if o.sides in ("both", "mirror"):
                starts.append(("mirror", _mirror(dogleg, encounter)))
        results = []
        for label, tr in starts:
            if deadline.expired():
                break
            results.append(self._run(label, tr, s, o, sub, deadline))
        if not results:
            msg = f"{deadline.message()} before the first SCP iteration"
            return self._give_up(encounter, limits, Status.NOT_FOUND, msg, deadline)
        certified = [r for r in results if r["status"].solved and r["cert"].ok]
        if certified:
            best = min(certified, key=lambda r: (r["objective"], r["label"] != "thesis"))
        else:
            order = {Status.LOCALLY_OPTIMAL: 0, Status.FEASIBLE: 1, Status.NOT_FOUND: 2}
            best = min(results, key=lambda r: (order.get(r["status"], 3), r["objective"]))
        metrics = plan_metrics(best["traj"], encounter)
        side = metrics["side"]
        summaries = []
        for r in results:
            summaries.append(
                {
                    "warm_start": r["label"],
                    "side": plan_metrics(r["traj"], encounter)["side"],
                    "status": r["status"].value,
                    "raw_status": r["raw"],
                    "certified": r["status"].solved and r["cert"].ok,
                    "objective": r["objective"],
                    "iterations": r["iterations"],
                    "solve_time": r["solve_time"],
                    "rounds": r["rounds"],
                    "margin": r["margin"],
                    "min_separation": r["cert"].min_separation,
                }
            )
        ok = bool(certified)
        man = NLPManoeuvre(
            kind=self.name,
            side=side,
            thesis_side=thesis_side,
            thesis_side_better=(side in (0, thesis_side)) if ok else None,
            max_cross_track=metrics["max_cross_track"],
            arrival_delay=metrics["arrival_delay"],
            path_length_increase=metrics["path_length_increase"],
            peak_turn_rate=metrics["peak_turn_rate"],
            min_speed=metrics["min_speed"],
            max_speed=metrics["max_speed"],
            margin=best["margin"],
            n_steps=o.n_steps,
            dt=s.dt,
            warm_start=source,
            sides=tuple(summaries),
        )
        cert: Certificate = best["cert"]
        timed_out = len(results) < len(starts) or any(r["raw"] == "time limit" for r in results)
        if ok:
            status, message = best["status"], f"SCP {best['raw']}: certified"
            if status is Status.LOCALLY_OPTIMAL:
                message += " (a local optimum of the sampled problem)"
            if timed_out:
                message += f"; {deadline.message()}: not every start was solved"
        elif timed_out:
            status = Status.NOT_FOUND
            message = f"{deadline.message()}: no certified plan yet (SCP {best['raw']})"
        elif best["status"].solved:
            status = Status.UNCERTIFIED
            message = (
                f"SCP {best['raw']}, but the exact check found separation lost "
                f"(min {cert.min_separation:.1f} m < {cert.required_separation:.1f} m)"
            )
        elif best["status"] is Status.NOT_FOUND:
            status = Status.NOT_FOUND
            message = (
                f"SCP {best['raw']}: no separated plan found by this local method "
                "(not a proof that none exists)"
            )
        else:
            status, message = best["status"], f"SCP {best['raw']}"
        stats = SolveStats(
            build_time=build_time,
            solve_time=sum(r["solve_time"] for r in results),
            total_time=time.perf_counter() - t_begin,
            iterations=sum(r["iterations"] for r in results),
            backend="cvxpy-clarabel",
            raw_status=best["raw"],
            rounds=sum(r["rounds"] for r in results),
            extra={
                "cached_build": cached,
                "length_unit": s.L,
                "time_limit": o.time_limit,
                "timed_out": timed_out,
                "sides": summaries,
            },
        )
        return Plan(
            status=status,
            message=message,
            trajectory=best["traj"],
            manoeuvre=man if results else NoManoeuvre(),
            certificate=cert,
            objective=best["objective"],
            stats=stats,
            method=self.name,
        )

    def _give_up(
        self, enc: Encounter, limits: Limits, status: Status, message: str, deadline: Deadline
    ) -> Plan:
        traj = enc.nominal()
        return Plan(
            status=status,
            message=message,
            trajectory=traj,
            manoeuvre=NoManoeuvre(reason=message),
            certificate=verify(traj, enc, limits),
            stats=SolveStats(total_time=deadline.elapsed(), backend="cvxpy-clarabel"),
            method=self.name,
        )

    # ----------------------------------------------------------------- one warm start
    def _run(
        self,
        label: str,
        warm: Trajectory,
        s: _Setup,
        o: _SCPOptions,
        sub: _Subproblem,
        deadline: Deadline,
    ) -> dict[str, Any]:
        g = _PathForm.guess(s, warm)
        N = s.N
        n1 = N + 1
        z = _Iterate(
            X=g[:n1], Y=g[n1 : 2 * n1], VX=g[2 * n1 : 3 * n1], VY=g[3 * n1 : 4 * n1],
            AX=g[4 * n1 : 4 * n1 + N], AY=g[4 * n1 + N : 4 * n1 + 2 * N],
        )  # fmt: skip
        margin = s.chord_margin if o.sample_margin is None else o.sample_margin
        iters, solve_time, rounds = 0, 0.0, 0
        raw, status = "not run", Status.SOLVER_ERROR
        while True:
            rounds += 1
            r = (s.r_base + margin) / s.L
            z, status, raw, it, st = self._scp(s, o, sub, z, r, deadline)
            iters += it
            solve_time += st
            traj = _decode(s, z)
            cert = verify(traj, s.enc, s.limits)
            if not status.solved or cert.ok:
                break
            if rounds >= o.max_rounds or deadline.expired():
                break
            margin += 2.0 * (cert.required_separation - cert.min_separation) + 1e-4 * s.L
        J, _ = _true_merit(s, z, r, o)
        return {
            "label": label,
            "status": status,
            "raw": raw,
            "traj": traj,
            "cert": cert,
            "objective": J * s.kappa,  # in units of rU + rT (see nlp._Setup)
            "iterations": iters,
            "solve_time": solve_time,
            "rounds": rounds,
            "margin": margin,
        }

    def _scp(
        self,
        s: _Setup,
        o: _SCPOptions,
        sub: _Subproblem,
        z: _Iterate,
        r: float,
        deadline: Deadline,
    ) -> tuple[_Iterate, Status, str, int, float]:
        cp = _cvxpy()
        lim = s.limits
        N = s.N
        P, W = sub.P, sub.W
        v_lo, v_hi = lim.speed_bounds(s.V)
        acc_unit = s.V * s.V / s.L
        om = None if lim.turn_rate_max is None else 0.98 * lim.turn_rate_max * s.L / s.V
        P["dt"].value = s.dth
        P["dt2h"].value = 0.5 * s.dth * s.dth
        P["s_nom"].value = s.s_nom
        P["v_hi"].value = v_hi / s.V
        P["a_hi"].value = lim.a_max / acc_unit
        P["vx_lo"].value = (v_lo / s.V) * math.cos(lim.max_heading_change)
        P["cpsi"].value = max(0.0, math.cos(lim.max_heading_change))
        mask = np.zeros(N)
        mask[: s.k_start] = 1.0
        P["mask"].value = mask
        P["x_lo"].value = s.s_nom if o.fixed_arrival else -1e6
        P["x_hi"].value = s.s_nom if o.fixed_arrival else 1e6
        W["w_ct"].value, W["w_pk"].value = o.w_cross_track, o.w_peak
        W["w_lag"].value, W["lam"].value = o.w_lag, o.penalty
        W["w_u"].value = o.w_effort / (P["a_hi"].value ** 2) / s.kappa
        rho = o.trust_region
        J, merit = _true_merit(s, z, r, o)
        t_solve = 0.0
        it = 0
        for it in range(1, o.max_iter + 1):
            if deadline.expired():
                return z, SCP_STATUS["time limit"], "time limit", it - 1, t_solve
            self._linearise(sub, s, z, r, v_lo / s.V, om)
            P["rho"].value = rho
            t0 = time.perf_counter()
            try:
                with warnings.catch_warnings():  # "inaccurate" is mapped to a status below
                    warnings.simplefilter("ignore", UserWarning)
                    sub.problem.solve(
                        solver=cp.CLARABEL,
                        warm_start=False,
                        time_limit=max(deadline.remaining(), 1e-3),
                    )
                sp_status = str(sub.problem.status)
            except cp.error.SolverError as exc:
                sp_status = f"solver error: {exc}"
            t_solve += time.perf_counter() - t0
            mapped = CLARABEL_STATUS.get(sp_status, Status.SOLVER_ERROR)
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
            X, Y, VX, VY, AX, AY, _, _ = (np.asarray(v.value, dtype=float) for v in sub.vars)
            cand = _Iterate(X, Y, VX, VY, AX, AY)
            predicted = merit - float(sub.problem.value)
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
        sub: _Subproblem, s: _Setup, z: _Iterate, r: float, vmin: float, om: float | None
    ) -> None:
        P = sub.P
        dx, dy = z.X[1:] - s.qx[1:], z.Y[1:] - s.qy[1:]
        d = np.maximum(np.hypot(dx, dy), 1e-9)
        nx, ny = dx / d, dy / d
        P["nx"].value, P["ny"].value = nx, ny
        P["Xc"].value, P["Yc"].value = z.X[1:], z.Y[1:]  # trust-region centre
        P["b"].value = nx * s.qx[1:] + ny * s.qy[1:] + r
        # velocity half-space per step, containing the whole step: u_k = unit(v̄_k + v̄_k+1)
        mx, my = z.VX[:-1] + z.VX[1:], z.VY[:-1] + z.VY[1:]
        m = np.maximum(np.hypot(mx, my), 1e-9)
        ux, uy = mx / m, my / m
        P["ux"].value, P["uy"].value = ux, uy
        P["wlo"].value = np.full(s.N, vmin)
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


def _decode(s: _Setup, z: _Iterate) -> Trajectory:
    acc = s.world_vec(z.AX, z.AY, s.V * s.V / s.L)
    return Trajectory.from_controls(s.enc.own.p, s.enc.own.v, s.times, acc, name=s.enc.own.name)
