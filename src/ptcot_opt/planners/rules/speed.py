"""The thesis's speed change command as a planner, method "thesis-speed" (§4.4, Fig 4.18):
accelerate, else decelerate, in an encounter; chained along the nominal path by the pairwise
loop in a situation.

The command is split by idea (the rules package's docstring lists the modules): what one
branch does and flies (:mod:`.speed_command`: :class:`~.speed_command.SpeedChange`,
:func:`~.speed_command.speed_change`), how a candidate profile is tested exactly
(:mod:`.speed_setup`), the two grid searches (:mod:`.speed_search`) and the proofs behind
``infeasible`` (:mod:`.speed_proof`). This module holds the options, the order of the
branches and the command of the pairwise loop. The rule and every decision are in
``formulations/thesis-speed.md``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import replace as dc_replace
from typing import Any

from ...exceptions import FormulationError
from ...planning import Deadline, Encounter, Limits, Option, Options, Plan, Status
from ...situation import Situation
from .pairwise import MAX_ROUNDS_OPTION, Resolver, StepPlan, pairwise_plan
from .speed_command import SpeedChange, speed_change
from .speed_proof import speed_profile_proof
from .speed_setup import (
    ACCEL_BOUNDS,
    MAX_INCREMENTS,
    THESIS_A_CAP,
    increment_cap,
)
from .targets import Problem

__all__ = [
    "ACCEL_BOUND_OPTION",
    "A_CAP_OPTION",
    "A_STEP_OPTION",
    "ThesisSpeed",
    "check_increments",
    "combine_branches",
    "speed_resolver",
]

BRANCHES = ("auto", "accelerate", "decelerate")


# --------------------------------------------------------------------------- planner
def check_increments(options: Mapping[str, Any]) -> None:
    """The options' cross-check: ``a_cap >= a_step`` and at most :data:`MAX_INCREMENTS`
    increments; FormulationError names ``a_cap`` otherwise. With ``accel_bound="limits"``
    the increments end at the limits' bound, known when planning
    (:func:`~.speed_setup.increment_cap` checks them then)."""
    a_step, a_cap = options["a_step"], options["a_cap"]
    if a_cap is None:
        if options["accel_bound"] == "limits":
            return
        a_cap = THESIS_A_CAP
    if a_cap < a_step:
        raise FormulationError(f"a_cap: must be >= a_step={a_step:g}, got {a_cap:g}")
    if a_cap / a_step > MAX_INCREMENTS:
        raise FormulationError(
            f"a_cap: a_cap / a_step = {a_cap / a_step:.0f} exceeds {MAX_INCREMENTS} increments"
        )


A_STEP_OPTION = Option(
    1.0, "float", lo=0.0, lo_open=True, doc="increment of the acceleration (m/s²), §4.4.1"
)
ACCEL_BOUND_OPTION = Option(
    "none",
    "choice",
    choices=ACCEL_BOUNDS,
    doc="what ends the increments: none (the thesis: a_cap, default 10 m/s²) or the limits' "
    "along-track bound (Limits.a_along, which a_cap may only narrow)",
)
A_CAP_OPTION = Option(
    None,
    "float",
    lo=0.0,
    lo_open=True,
    optional=True,
    doc="largest increment (m/s²); None: 10 m/s² (accel_bound=none) or Limits.a_along (limits)",
)


class ThesisSpeed:
    """The thesis's speed change command (§4.4, eq. 4.16-4.18), method "thesis-speed".

    Objective: none (a rule). Constraints: the exact PTCOT clearance of the three-piece
    along-track profile (eq. 3.16 with ``a'_U = ±a u``, tested as eq. 3.23 on every piece) with
    ``rU + rT + margin``; ``t1 >= reaction_time`` (eq. 4.18); ``v_min <= v(t) <= v_max``
    (eq. 4.16-4.17; the speed is held at the limit once reached). Acceleration is tried first,
    then deceleration (Fig 4.18). The maths and every decision are in
    ``formulations/thesis-speed.md``.

    Options
    -------
    branch : "auto" (accelerate, else decelerate), "accelerate" or "decelerate".
    a_step : the increment of the acceleration magnitude (m/s², default 1, §4.4.1).
    accel_bound : what ends the increments ``a_step, 2 a_step, ...``. ``"none"`` (default, as
        the thesis, which imposes no acceleration bound): ``a_cap``, default
        :data:`~.speed_setup.THESIS_A_CAP` = 10 m/s² (about 1 g), the end of the rule's search
        and not a limit of the aircraft: ``verify`` reports an increment above ``a_max`` in
        ``exceeded``. ``"limits"``: the aircraft's along-track bound ``Limits.a_along``
        (``min(a_max, a_long_max)``), the one source of the bound; ``a_cap`` may then only
        narrow it.
    a_cap : the largest magnitude tried (m/s²), see ``accel_bound``.
    step : the grid of the start and stop times (s, default 1e-4, as eq. 4.6 for t1).
    time_limit : wall-clock budget (s, default ``planning.DEFAULT_TIME_LIMIT``), polled by the
        searches of both branches; a branch stopped by it is ``not-found``.
    max_rounds : the pairwise loop's bound in a situation.

    A :class:`~ptcot_opt.situation.Situation` that is not an
    :class:`~ptcot_opt.situation.Encounter` is planned by the pairwise loop
    (:func:`~.pairwise.pairwise_plan`, ``formulations/pairwise.md``): speed changes chained
    along the nominal path, each modified (a larger increment, the other branch) until the
    path is clear; ``infeasible`` only with :func:`speed_profile_proof` or a conflict before
    the reaction time.
    """

    name = "thesis-speed"
    options = Options(
        branch=Option(
            "auto",
            "choice",
            choices=BRANCHES,
            doc="accelerate, else decelerate (auto, Fig 4.18), or one branch only",
        ),
        a_step=A_STEP_OPTION,
        accel_bound=ACCEL_BOUND_OPTION,
        a_cap=A_CAP_OPTION,
        step=Option(
            1e-4, "float", lo=0.0, lo_open=True, doc="grid of the start and stop times (s)"
        ),
        max_rounds=MAX_ROUNDS_OPTION,
        check=check_increments,
    )

    multi_hazard = True

    def plan(
        self,
        encounter: Situation,
        limits: Limits,
        *,
        branch: str,
        a_step: float,
        accel_bound: str,
        a_cap: float | None,
        step: float,
        max_rounds: int,
        time_limit: float,
    ) -> Plan:
        deadline = Deadline(time_limit)
        t0 = time.perf_counter()
        a_cap = increment_cap(limits, accel_bound, a_step, a_cap)
        if not isinstance(encounter, Encounter):
            plan = pairwise_plan(
                encounter,
                limits,
                speed_resolver(limits, branch=branch, a_step=a_step, a_cap=a_cap, step=step),
                deadline=deadline,
                max_rounds=max_rounds,
                proof=lambda: speed_profile_proof(encounter, limits, a_step, a_cap),
            )
            return plan.timed(t0)
        kw: dict[str, Any] = {"a_step": a_step, "a_cap": a_cap, "step": step, "deadline": deadline}
        if branch != "auto":
            other = "decelerate" if branch == "accelerate" else "accelerate"
            plan = speed_change(
                encounter,
                limits,
                branch=branch,
                rejected=f"{other}: not tried (branch={branch!r} requested)",
                **kw,
            )
        else:
            first = speed_change(
                encounter,
                limits,
                branch="accelerate",
                rejected="decelerate: not tried (Fig 4.18 tries acceleration first)",
                **kw,
            )
            plan = first
            if first.status is not Status.FEASIBLE:
                second = speed_change(
                    encounter, limits, branch="decelerate", rejected=first.message, **kw
                )
                plan = combine_branches(first, second)
                plan = plan.replace(
                    stats=dc_replace(
                        plan.stats,
                        build_time=first.stats.build_time + second.stats.build_time,
                        solve_time=first.stats.solve_time + second.stats.solve_time,
                        iterations=(first.stats.iterations or 0) + (second.stats.iterations or 0),
                        rounds=first.stats.rounds + second.stats.rounds,
                    )
                )
        return plan.timed(t0)


def combine_branches(first: Plan, second: Plan) -> Plan:
    """The outcome of trying ``first`` then ``second`` (Fig 4.18's order): a feasible plan
    wins; then an uncertified plan (a plan exists, its certificate failed); ``infeasible`` only
    when both branches are proven infeasible; otherwise ``not-found`` (or a solver error)."""
    for p in (first, second):
        if p.status is Status.FEASIBLE:
            return p
    for p in (first, second):
        if p.status is Status.UNCERTIFIED:
            other = second if p is first else first
            return p.replace(message=f"{p.message}; {other.message}")
    msg = f"{first.message}; {second.message}"
    statuses = {first.status, second.status}
    if statuses == {Status.INFEASIBLE}:
        return second.replace(message=msg)
    if Status.SOLVER_ERROR in statuses:
        return second.replace(status=Status.SOLVER_ERROR, message=msg)
    return second.replace(status=Status.NOT_FOUND, message=msg)


# --------------------------------------------------------------------------- situations
def speed_resolver(
    limits: Limits, *, branch: str, a_step: float, a_cap: float, step: float
) -> Resolver:
    """The speed change as a command of the pairwise loop: accelerate, else decelerate
    (``branch="auto"``, Fig 4.18), each with its increments ``a_step, 2 a_step, ...``, from
    the problem's ``t0`` and clear of every target."""
    order = ("accelerate", "decelerate") if branch == "auto" else (branch,)

    def resolve(problem: Problem, deadline: Deadline) -> StepPlan:
        rejected: list[str] = []
        tests = 0
        for k, b in enumerate(order):
            plan = speed_change(
                problem,
                limits,
                branch=b,
                a_step=a_step,
                a_cap=a_cap,
                step=step,
                rejected="; ".join(rejected) or "not tried (Fig 4.18 tries acceleration first)",
                deadline=deadline,
            )
            tests += plan.stats.iterations or 0
            man = plan.manoeuvre
            if plan.status is Status.FEASIBLE and isinstance(man, SpeedChange):
                return StepPlan(plan, b, man.t_stop, tuple(rejected), tests)
            if k == len(order) - 1 or deadline.expired():
                return StepPlan(plan, b, math.nan, tuple(rejected), tests)
            rejected.append(plan.message)
        raise AssertionError("unreachable: the branch order is never empty")

    return resolve
