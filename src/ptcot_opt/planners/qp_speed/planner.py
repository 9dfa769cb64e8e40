"""qp-speed: the optimal speed profile along the fixed nominal path, as convex QPs over
passing orders.

The own aircraft keeps its nominal straight path and only its speed profile changes (the
thesis's speed change command, §4.4, made optimal). Every intruder whose planning circle cuts
the path gives overlap windows, every zone a stop on the path (the start of its footprint).
Once the *passing order* of every window is fixed (pass *before* the intruder's circle or
*after* it), separation at each sampled time is a linear bound on the along-track distance, so
each order is one convex QP (an LP for ``objective="min-peak"``), solved with Clarabel. The
best certified order, found exactly by branch and bound over the ``2^k`` orders, is the answer.

The package is cut by job:

* :mod:`.problem` -- what the problem is (the sampled :class:`SpeedProblem`, its rows and
  objective);
* :mod:`.assemble` -- Clarabel's matrices, built once per structure and re-solved;
* :mod:`.proof` -- what the reachable speed envelope proves;
* :mod:`.orders` -- the passing-order search (the shared multistart loop);
* this module -- the planner: options, attempts and their certification, the :class:`Plan`.

Every plan is certified in continuous time with the exact :func:`~ptcot_opt.certify.verify`;
where separation is lost between two samples, the lost times are added as samples and the QP is
solved again (``stats.rounds``). Only a certified plan is ``optimal`` or ``feasible``. The maths
is in ``formulations/qp-speed.md``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...certify import Certificate, verify
from ...kinematics import Trajectory
from ...planning import (
    DEFAULT_TIME_LIMIT,
    Deadline,
    Limits,
    Manoeuvre,
    Option,
    Options,
    Plan,
    Situation,
    SolveStats,
    Status,
    available_methods,
)
from ..along_track import cross2
from .assemble import CACHE, solve_sides
from .orders import Order, OrderAttempt, OrderSearch, Relaxed, branch_and_bound, flat_search
from .problem import (
    AFTER,
    BEFORE,
    OBJECTIVES,
    ORDER_NAME,
    FloatArray,
    Rows,
    SpeedProblem,
    build_problem,
    grid_profile,
    intruder_bounds,
    profile_cost,
    sample_inflation,
)
from .proof import speed_envelope_proof

__all__ = ["QPSpeed", "SpeedProfile", "speed_peak"]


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
    windows : the overlap windows ``(t_in, t_out)`` (s) where a planning circle cuts the path.
    hazards : per window, the name of its intruder.
    zones : per zone, its name, its footprint on the path (arc-length intervals, m) and its
        ``stop`` (the along-track distance the plan stays behind; ``inf``: never reached).
    objective : ``"default"`` or ``"min-peak"``; ``cost`` is the default objective's value
        (dimensionless, see :func:`~.problem.profile_cost`).
    explored, qps : nodes of the passing-order tree explored and QPs solved; ``bound`` the
        search's final lower bound of the objective (equal to the plan's value when the
        search was exhaustive).
    reference : the ``thesis-speed`` result on the same situation when it was run (status,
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
    hazards: tuple[str, ...] = ()
    zones: tuple[Mapping[str, Any], ...] = ()
    objective: str = "default"
    cost: float = 0.0
    explored: int = 0
    qps: int = 0
    bound: float = math.nan
    reference: Mapping[str, Any] | None = None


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


# --------------------------------------------------------------------------- the planner
class QPSpeed:
    """The optimal speed profile along the nominal path (registry name ``"qp-speed"``).

    Plans against every hazard of a situation (``multi_hazard``): one convex QP per passing
    order (``assemble.build_structure`` states the objective and constraints;
    ``formulations/qp-speed.md`` the full formulation), searched by branch and bound
    (:func:`~.orders.branch_and_bound`), each candidate certified in continuous time against
    every hazard; the best certified one is returned, ``optimal`` when the search was
    exhaustive. With no certified plan, the proofs of :func:`~.proof.speed_envelope_proof`
    decide between ``infeasible`` and ``not-found``.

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
    prune : search the orders by branch and bound (default True): relaxation and
        Cauchy-Schwarz bounds, interval reasoning; False solves and certifies every order
        (the same answer, the exhaustive check).
    reference : run ``thesis-speed`` as reference and witness: True, False, or ``"auto"``
        (only when no order gives a certified plan). Clarabel has no warm start, so the
        reference never seeds the solver.
    time_limit : wall-clock budget (s), default ``planning.DEFAULT_TIME_LIMIT`` (10 s). Each
        Clarabel solve gets the remaining time, orders and rounds stop when it runs out, and
        the ``thesis-speed`` reference gets what is left. A plan found in time is ``feasible``
        (not ``optimal``) when an order was left unresolved; none at all is ``not-found``.
    """

    name = "qp-speed"
    multi_hazard = True
    options = Options(
        dt=Option(1.0, "float", lo=0.0, lo_open=True, doc="grid step (s); the grid adapts"),
        objective=Option("default", "choice", choices=OBJECTIVES, doc="what to minimise"),
        w_a=Option(0.01, "float", lo=0.0, doc="weight of the acceleration term"),
        w_T=Option(0.1, "float", lo=0.0, doc="weight of the terminal-lag term"),
        buffer=Option(0.01, "float", lo=0.0, doc="planning radius added for solver tolerance (m)"),
        substeps=Option(4, "int", lo=1, doc="separation samples per step inside the windows"),
        inflate=Option(True, "bool", doc="inflate the planning radius for the sample spacing"),
        max_rounds=Option(8, "int", lo=0, doc="re-sampling rounds allowed per order"),
        prune=Option(True, "bool", doc="skip orders whose bound cannot beat a certified plan"),
        reference=Option(
            "auto", "choice", choices=(True, False, "auto"), doc="run thesis-speed as witness"
        ),
        time_limit=Option(
            DEFAULT_TIME_LIMIT, "float", lo=0.0, lo_open=True, doc="wall-clock budget (s)"
        ),
    )

    # ----------------------------------------------------------------- helpers
    @staticmethod
    def _trajectory(prob: SpeedProblem, alpha: FloatArray, situation: Situation) -> Trajectory:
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
        own = situation.own
        return Trajectory.from_controls(own.position, own.velocity, t_b, acc, name=own.name)

    @staticmethod
    def _grid_alpha(prob: SpeedProblem, traj: Trajectory) -> FloatArray:
        """Acceleration deviation per grid step of the (clipped, merged) trajectory."""
        mid = prob.t[:-1] + 0.5 * prob.h
        return traj.acceleration(mid) @ prob.direction - prob.a_nom

    def _relax(
        self,
        prob: SpeedProblem,
        rows: Rows,
        situation: Situation,
        opts: Mapping[str, Any],
        deadline: Deadline | None = None,
    ) -> Relaxed:
        """Solve the QP with ``rows`` (``min-peak``: then the default objective within the
        peak), and turn the solution into a trajectory and its exact value; no certification."""
        objective, w_a, w_T = opts["objective"], opts["w_a"], opts["w_T"]
        sol = solve_sides(prob, rows, objective=objective, w_a=w_a, w_T=w_T, deadline=deadline)
        out = Relaxed(
            status=sol.status,
            raw_status=sol.raw_status,
            verified=sol.verified,
            iterations=sol.iterations,
            build_time=sol.build_time,
            solve_time=sol.solve_time,
            qps=1,
        )
        if sol.status not in (Status.OPTIMAL, Status.FEASIBLE):
            out.timed_out = sol.raw_status == "MaxTime" or (
                deadline is not None and deadline.expired()
            )
            return out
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
            out.qps += 1
            out.build_time += sol2.build_time
            out.solve_time += sol2.solve_time
            out.iterations += sol2.iterations
            if sol2.status in (Status.OPTIMAL, Status.FEASIBLE):
                alpha = sol2.alpha
                if sol2.status is Status.FEASIBLE:
                    out.status, out.raw_status = sol2.status, sol2.raw_status
        self._evaluate(out, prob, alpha, situation, opts)
        return out

    def _evaluate(
        self,
        out: Relaxed,
        prob: SpeedProblem,
        alpha: FloatArray,
        situation: Situation,
        opts: Mapping[str, Any],
    ) -> None:
        traj = self._trajectory(prob, alpha, situation)
        out.alpha = self._grid_alpha(prob, traj)
        out.trajectory = traj
        _, e = grid_profile(prob, out.alpha)
        out.cost = profile_cost(prob, out.alpha, w_a=opts["w_a"], w_T=opts["w_T"])
        out.value = float(np.max(np.abs(e))) if opts["objective"] == "min-peak" else out.cost

    def _nominal_relaxed(
        self, prob: SpeedProblem, situation: Situation, opts: Mapping[str, Any]
    ) -> Relaxed:
        """The relaxation without rows: the nominal profile (no solve)."""
        out = Relaxed(status=Status.OPTIMAL, raw_status="no rows: the nominal profile")
        self._evaluate(out, prob, np.zeros(prob.N), situation, opts)
        return out

    def _attempt(
        self,
        prob: SpeedProblem,
        order: Order,
        situation: Situation,
        limits: Limits,
        opts: Mapping[str, Any],
        incumbent: float,
        deadline: Deadline | None = None,
        first: Relaxed | None = None,
    ) -> OrderAttempt:
        """Solve one order and certify it, adding samples where separation is lost.

        ``first`` is the order's first round when it is already solved (a relaxation whose
        profile keeps every side of the order: it is the order's optimum).
        """
        att = OrderAttempt(order=order)
        rows = order.rows
        for rnd in range(opts["max_rounds"] + 1):
            if deadline is not None and deadline.expired():
                att.timed_out = True
                att.note = f"stopped in round {rnd}: {deadline.message()}"
                return att
            att.rounds = rnd
            if rnd == 0 and first is not None:
                sol = first
            else:
                sol = self._relax(prob, rows, situation, opts, deadline)
                att.build_time += sol.build_time
                att.solve_time += sol.solve_time
                att.iterations += sol.iterations
                att.qps += sol.qps
            att.status, att.raw_status = sol.status, sol.raw_status
            if sol.trajectory is None or sol.alpha is None:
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
                    att.timed_out = sol.timed_out
                    att.note = f"solver: {sol.raw_status}"
                return att
            traj = sol.trajectory
            att.alpha, att.trajectory = sol.alpha, traj
            att.cost, att.value = sol.cost, sol.value
            if rnd == 0:
                att.first_value = att.value
            if att.value >= incumbent:  # cannot beat a certified plan: no need to certify
                att.note = "bound: its sampled optimum is no better than a certified plan"
                return att
            tc = time.perf_counter()
            # the full exact certificate against every hazard: its loss intervals drive the
            # re-sampling, and the last one is the plan's own certificate
            cert = verify(traj, situation, limits)
            att.check_time += time.perf_counter() - tc
            att.certificate = cert
            if not cert.violations:
                att.certified = True
                return att
            # repair rows carry a small back-off that grows each round, so a loss caused by
            # the solver's own tolerance (a plan tight on the circle) is also repaired
            new = self._resample(prob, order, traj, cert, 1e-6 * prob.radius * 4.0**rnd)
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
        order: Order,
        traj: Trajectory,
        cert: Certificate,
        backoff: float = 0.0,
    ) -> Rows:
        """New samples where the exact check lost separation: for an intruder, the worst time
        of each lost interval and, on long intervals, every half step, on its window's side;
        for a zone, its row at the horizon again, with the back-off."""
        out = Rows.empty()
        n_int = len(prob.intruders)
        sides = np.asarray((*order.orders, 0), dtype=np.int64)
        for rec in cert.hazards:
            if not rec.violations:
                continue
            if rec.index >= n_int:  # a zone: hold the stop with a larger back-off
                for q, zq in enumerate(prob.zone_row_hazard):
                    if prob.zones[zq].index == rec.index:
                        zr = prob.zone_rows
                        out = out + Rows(
                            zr.k[q : q + 1],
                            zr.d[q : q + 1],
                            zr.side[q : q + 1],
                            zr.bound[q : q + 1] - backoff,
                            zr.tau[q : q + 1],
                        )
                continue
            i = rec.index
            for lo, hi in rec.violations:
                n = max(9, math.ceil(8 * (hi - lo) / prob.h) + 1)
                tau = np.linspace(lo, hi, n)
                tau = tau[(tau > prob.t_r) & (tau < prob.t_end)]
                if tau.size == 0:
                    continue
                slo, shi, cuts = prob.chord(tau, i)
                s = (traj.position(tau) - prob.origin) @ prob.direction
                w = prob.window_of(tau, i)
                side = np.where(w >= 0, sides[w], 0)
                pen = np.where(side == BEFORE, shi - s, np.where(side == AFTER, s - slo, -np.inf))
                pen = np.where(cuts & (side != 0), pen, -np.inf)
                if not np.any(np.isfinite(pen)):
                    continue
                picks = {int(np.argmax(pen))}
                step = max(
                    1,
                    math.floor(0.5 * prob.h / max(tau[1] - tau[0], 1e-12)) if tau.size > 1 else 1,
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
        self, situation: Situation, limits: Limits, deadline: Deadline | None = None
    ) -> dict[str, Any]:
        """Run ``thesis-speed`` on the same situation within the remaining budget (never
        raises)."""
        if "thesis-speed" not in available_methods():
            return {"status": "unavailable", "message": "thesis-speed is not installed"}
        remaining = deadline.remaining() if deadline is not None else DEFAULT_TIME_LIMIT
        if remaining <= 0.0:
            msg = f"not run: {deadline.message() if deadline is not None else ''}"
            return {"status": "not-run", "message": msg}
        from ...planning import avoid

        try:
            ref = avoid(situation, "thesis-speed", limits=limits, time_limit=remaining)
        except Exception as exc:  # the reference must never break qp-speed
            return {"status": "error", "message": f"{type(exc).__name__}: {exc}"}
        cert = ref.certificate
        return {
            "status": str(ref.status),
            "peak_change": speed_peak(ref.trajectory, situation),
            "min_separation": ref.min_separation,
            "min_clearance": cert.min_clearance if cert is not None else None,
            "within_limits": bool(cert.within_limits) if cert is not None else None,
            "message": ref.message,
        }

    # ----------------------------------------------------------------- one sampled problem
    def _solve(
        self,
        situation: Situation,
        limits: Limits,
        opts: Mapping[str, Any],
        deadline: Deadline,
        inflation: Sequence[float] | None,
    ) -> OrderSearch:
        """Sample the problem (with the given inflations, or the a priori ones) and find its
        best certified passing order (branch and bound; every order with ``prune=False``)."""
        t0 = time.perf_counter()
        prob = build_problem(
            situation,
            limits,
            dt=opts["dt"],
            buffer=opts["buffer"],
            substeps=opts["substeps"],
            inflate=opts["inflate"],
            inflation=inflation,
        )
        t_prob = time.perf_counter() - t0
        if prob.infeasible:
            out = OrderSearch(prob=prob, t_prob=t_prob)
            out.infeasible.append(prob.infeasible)
            return out
        planner = self

        class _Solver:
            def relax(self, rows: Rows, dl: Deadline) -> Relaxed:
                return planner._relax(prob, rows, situation, opts, dl)

            def attempt(
                self, order: Order, incumbent: float, dl: Deadline, first: Relaxed | None
            ) -> OrderAttempt:
                return planner._attempt(prob, order, situation, limits, opts, incumbent, dl, first)

        nominal = situation.nominal()
        if opts["prune"]:
            out = branch_and_bound(
                prob,
                opts["objective"],
                _Solver(),
                deadline,
                nominal=nominal,
                nominal_relaxed=lambda: self._nominal_relaxed(prob, situation, opts),
            )
        else:
            out = flat_search(
                prob, opts["objective"], _Solver(), deadline, prune=False, nominal=nominal
            )
        out.t_prob = t_prob
        return out

    @staticmethod
    def _realised_inflation(
        prob: SpeedProblem,
        situation: Situation,
        substeps: int,
        traj: Trajectory | None,
    ) -> list[float]:
        """The :func:`~.problem.sample_inflation` of each intruder for what a flight actually
        does near its overlap windows: the flight's largest speed and acceleration there (the
        nominal flight's when ``traj`` is None), with the intruder's."""
        H = situation.horizon
        pad = prob.h
        flight = traj if traj is not None else situation.nominal()
        bps = flight.windows(H)
        out = []
        for i, x in enumerate(prob.intruders):
            R0 = x.radius - x.inflation
            wins = [prob.windows[w] for w in prob.windows_of(i)]
            v_int, a_int = intruder_bounds(x.trajectory, wins, pad, H)
            ts = [np.array([0.0])]
            for lo, hi in wins:
                a, b = max(0.0, lo - pad), min(H, hi + pad)
                inner = bps[(bps > a) & (bps < b)]
                ts.append(np.concatenate([[a, b], inner, np.maximum(inner - 1e-9 * (1.0 + H), a)]))
            tt = np.concatenate(ts)
            v_own = float(np.max(np.hypot(*flight.velocity(tt).T)))
            a_own = float(np.max(np.hypot(*flight.acceleration(tt).T)))
            out.append(sample_inflation(R0, prob.h / substeps, v_own + v_int, a_own + a_int))
        return out

    # ----------------------------------------------------------------- plan
    def plan(self, situation: Situation, limits: Limits, **options: Any) -> Plan:
        """Plan the optimal certified speed profile (see the class docstring for options)."""
        t_start = time.perf_counter()
        opts = {**self.options, **options}  # parsed once by avoid(); defaults for direct calls
        deadline = Deadline(float(opts["time_limit"]))
        objective = opts["objective"]
        own = situation.own
        u = own.v / own.speed
        if abs(cross2(u, own.a)) > 1e-9 * max(1.0, float(np.hypot(*own.a))):
            msg = (
                "qp-speed keeps the nominal straight path, and this own aircraft's nominal "
                f"acceleration {own.acceleration} has a cross-track component (a curved "
                "nominal path): not handled"
            )
            return self._no_plan(situation, Status.NOT_FOUND, msg, SolveStats(backend="clarabel"))
        n_cached = len(CACHE)
        run = self._solve(situation, limits, opts, deadline, None)
        runs = [run]
        first = run.prob.inflation
        proof, t_proof = "", 0.0
        if run.best is None:  # no certified plan: is there a proof that none exists?
            tp = time.perf_counter()
            proof = speed_envelope_proof(situation, limits)
            t_proof = time.perf_counter() - tp
        if run.best is None and not proof and opts["inflate"] and not deadline.expired():
            # no certified plan with the first guess of the inflation: plan again with the
            # inflation of what a flight actually does near the windows (the best uncertified
            # plan's own speed and acceleration, or the nominal flight's when no plan came
            # out), at most three times, and certify
            tried = {tuple(round(x.inflation, 9) for x in run.prob.intruders)}
            for _ in range(3):
                flown = [a for a in run.attempts if a.trajectory is not None]
                traj = min(flown, key=lambda a: a.value).trajectory if flown else None
                infl = self._realised_inflation(run.prob, situation, opts["substeps"], traj)
                key = tuple(round(x, 9) for x in infl)
                if key in tried or deadline.expired():
                    break
                tried.add(key)
                run = self._solve(situation, limits, opts, deadline, infl)
                runs.append(run)
                if run.best is not None:
                    break
            if run.best is None:  # report the last problem with a plan, else the first
                flew = [r for r in runs if any(a.trajectory is not None for a in r.attempts)]
                run = flew[-1] if flew else runs[0]
        prob, attempts, best = run.prob, run.attempts, run.best
        ref: dict[str, Any] | None = None
        if opts["reference"] is True or (opts["reference"] == "auto" and best is None):
            ref = self._reference(situation, limits, deadline)
        if proof:
            msg = "infeasible: no speed profile within the limits is clear (proof): " + proof
            msg += _witness(ref)
            stats = SolveStats(
                total_time=time.perf_counter() - t_start,
                backend="clarabel",
                raw_status="envelope proof",
                extra={"proof": proof, "proof_time": t_proof, "search": run.summary()},
            )
            return self._no_plan(situation, Status.INFEASIBLE, msg, stats)
        cert: Certificate | None = None
        t_verify = 0.0
        if best is not None and best.trajectory is not None:
            cert = best.certificate  # the certification loop's last exact check of this plan
            if cert is None or not cert.covers(best.trajectory, situation, limits):
                tv = time.perf_counter()
                cert = verify(best.trajectory, situation, limits)
                t_verify = time.perf_counter() - tv
        lead = best or (attempts[0] if attempts else None)
        all_attempts = [a for r in runs for a in r.attempts]
        search = run.summary()
        search["qps_all_problems"] = sum(r.qps for r in runs)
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
                        "qps": a.qps,
                        "note": a.note,
                    }
                    for a in attempts
                ],
                "search": search,
                "explored": run.nodes,
                "qps": search["qps_all_problems"],
                "bound": run.bound,
                "infeasible": list(run.infeasible),
                "pruned": list(run.pruned),
                "ruled_out": list(run.ruled_out),
                "untried": list(run.untried),
                "structure_cached": len(CACHE) == n_cached,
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
                "planning_radii": [x.radius for x in prob.intruders],
                "inflation": prob.inflation,
                "inflations": [x.inflation for x in prob.intruders],
                "inflation_first": first,
                "problems_sampled": len(runs),
                "warm_start": "none: Clarabel (interior point) has no warm start",
            },
        )
        if best is None or best.trajectory is None or cert is None:
            return self._failure(situation, limits, run, ref, stats, objective, deadline)
        # optimal only if the search was exhaustive: every order certified, proven
        # infeasible or bounded out (by a relaxation or its own Solved optimum)
        unresolved = list(run.unresolved)
        unresolved += [f"{name} (not tried)" for name in run.untried]
        optimal = best.status is Status.OPTIMAL and not unresolved and cert.ok
        status = Status.OPTIMAL if optimal else Status.FEASIBLE
        prof = self._manoeuvre(situation, prob, best, objective, ref, run)
        msg = (
            f"{status.value} speed profile, order {self._order_text(prob, best.order)}: peak "
            f"change {prof.speed_change:+.2f} m/s, arrival delay {prof.arrival_delay:+.2f} s, "
            f"{best.rounds} re-sampling round(s)"
        )
        if len(prob.windows) > 1 or prob.zones:
            msg += (
                f"; {run.nodes} node(s) of the passing-order tree explored over "
                f"{2**run.free} order(s), {search['qps_all_problems']} QP(s)"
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

    @staticmethod
    def _order_text(prob: SpeedProblem, order: Order) -> str:
        """``before`` with one window; ``T0 before, T1 after`` with several."""
        if len(prob.windows) <= 1:
            return order.name
        return ", ".join(
            f"{_window_name(prob, w)} {ORDER_NAME.get(o, '?')}" for w, o in enumerate(order.orders)
        )

    def _no_plan(
        self,
        situation: Situation,
        status: Status,
        message: str,
        stats: SolveStats,
    ) -> Plan:
        return Plan.unplanned(status, message, situation.nominal(), stats=stats, method=self.name)

    def _manoeuvre(
        self,
        situation: Situation,
        prob: SpeedProblem,
        att: OrderAttempt,
        objective: str,
        ref: Mapping[str, Any] | None,
        run: OrderSearch,
    ) -> SpeedProfile:
        traj = att.trajectory if att.trajectory is not None else situation.nominal()
        alpha = att.alpha if att.alpha is not None else np.zeros(prob.N)
        H = situation.horizon
        times, pos, vel, acc = _breakpoint_states(traj, H)
        speeds = np.hypot(*vel.T)
        dev = speeds - (prob.v0 + prob.a_nom * times)
        k = int(np.argmax(np.abs(dev)))
        sigma, e_grid = grid_profile(prob, alpha)
        u = prob.direction
        goal = float((situation.goal_point - prob.origin) @ u)
        t_arr = _arrival_time(times, (pos - prob.origin) @ u, speeds, acc @ u, goal)
        tn, pn, vn, an = _breakpoint_states(situation.nominal(), H)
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
            hazards=tuple(prob.intruders[i].name for i in prob.window_hazard),
            zones=tuple(
                {"name": z.name, "stop": z.stop, "footprint": [list(f) for f in z.footprint]}
                for z in prob.zones
            ),
            objective=objective,
            cost=float(att.cost),
            explored=run.nodes,
            qps=run.qps,
            bound=run.bound,
            reference=ref,
        )

    def _failure(
        self,
        situation: Situation,
        limits: Limits,
        run: OrderSearch,
        ref: Mapping[str, Any] | None,
        stats: SolveStats,
        objective: str,
        deadline: Deadline,
    ) -> Plan:
        """No certified plan. Never ``infeasible`` here: :func:`speed_envelope_proof` found no
        proof, so the sampled problem's verdicts (its planning radius includes ``buffer`` and
        the inflation, its samples a grid) prove nothing about the situation."""
        prob, attempts, infeasible = run.prob, run.attempts, run.infeasible
        nominal = situation.nominal()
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
                manoeuvre=self._manoeuvre(situation, prob, a, objective, ref, run),
                certificate=a.certificate
                if a.certificate is not None and a.certificate.covers(traj, situation, limits)
                else verify(traj, situation, limits),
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
            return self._no_plan(situation, Status.SOLVER_ERROR, detail + witness, stats)
        timed = any(a.timed_out for a in attempts) or bool(run.untried)
        head = (
            f"not found: {deadline.message()} before any passing order gave a certified plan"
            if timed
            else "not found: no passing order gave a certified plan, and no proof that none "
            "exists (the reachable speed envelope does not rule the situation out)"
        )
        return self._no_plan(situation, Status.NOT_FOUND, f"{head}: {detail}" + witness, stats)


def _window_name(prob: SpeedProblem, w: int) -> str:
    x = prob.intruders[prob.window_hazard[w]]
    own = prob.windows_of(prob.window_hazard[w])
    return x.name if len(own) == 1 else f"{x.name}#{own.index(w) + 1}"


def _witness(ref: Mapping[str, Any] | None) -> str:
    """What the ``thesis-speed`` reference says, for a message without a plan."""
    if ref is None or ref.get("status") not in ("feasible", "optimal"):
        return ""
    out = f"; thesis-speed found a certified plan (peak change {ref['peak_change']:.2f} m/s)"
    if ref.get("within_limits"):
        return out + " within the limits, so speed plans exist"
    return out + " that exceeds the limits (it ignores a_max), which a proof does not contradict"


def speed_peak(traj: Trajectory, situation: Situation) -> float:
    """``max |speed - nominal speed|`` (m/s) of a trajectory over the horizon (at breakpoints).

    Exact for a straight path: the speed is then piecewise linear in time.
    """
    times = traj.windows(situation.horizon)
    own = situation.own
    u = own.v / own.speed
    v_nom = own.speed + float(own.a @ u) * times
    return float(np.max(np.abs(np.hypot(*traj.velocity(times).T) - v_nom)))
