"""The thesis's selection of a command (Fig 4.18, §4.4.3): accelerate, else decelerate, else turn.

"Speeding up the velocity will be examined first for collision avoidance. If it is not suitable
to choose, then slowing down the velocity will be examined. However, if both of acceleration and
deceleration of UAV's speed are not satisfied with the limitation of minimum and maximum
velocity for UAV, then collision avoidance algorithm for position change command needs to be
initiated." (§4.4.3)

A branch is "suitable" when its command gives a plan that the exact certificate proves safe
(status ``feasible``); anything else (no clear start within the speed limits, the reaction
time, an accelerating nominal flight, a certificate that disagrees) passes to the next branch.
The speed branches are :func:`~ptcot_opt.planners.rules.speed_command.speed_change` (method
``thesis-speed``) and the position change is
:class:`~ptcot_opt.planners.rules.position.ThesisPosition` (method ``thesis-position``). See
``formulations/thesis-speed.md``, section "Selection".
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field

from ...planning import (
    Deadline,
    Encounter,
    Limits,
    Manoeuvre,
    NoManoeuvre,
    Plan,
    SolveStats,
    Status,
)
from ...situation import Situation
from .pairwise import Resolver, StepPlan, pairwise_plan
from .position import ThesisPosition, position_resolver
from .speed import (
    A_CAP_OPTION,
    A_STEP_OPTION,
    ACCEL_BOUND_OPTION,
    check_increments,
    speed_resolver,
)
from .speed_command import speed_change
from .speed_setup import increment_cap
from .targets import Problem

__all__ = ["BRANCH_ORDER", "Selection", "ThesisSelection"]

BRANCH_ORDER = ("accelerate", "decelerate", "position")


@dataclass(frozen=True, slots=True)
class Selection(Manoeuvre):
    """Which branch of Fig 4.18 was taken, and why the earlier ones were not.

    branch : ``"accelerate"``, ``"decelerate"``, ``"position"``, or ``"none"`` when every
        branch failed.
    chosen : the chosen command's manoeuvre (a ``SpeedChange`` or a ``PositionChange``), or
        a ``NoManoeuvre`` when none was suitable.
    reasons : branch -> why it was rejected, for each branch tried before the chosen one (all
        three when none was suitable).
    tried : the branches tried, in order.
    """

    kind: str = "selection"
    branch: str = "none"
    chosen: Manoeuvre = field(default_factory=NoManoeuvre)
    reasons: Mapping[str, str] = field(default_factory=dict)
    tried: tuple[str, ...] = ()

    def key_times(self) -> dict[str, float]:
        """The chosen manoeuvre's key times (for :mod:`ptcot_opt.plotting`)."""
        fn = getattr(self.chosen, "key_times", None)
        return dict(fn()) if callable(fn) else {}

    def control_points(self) -> dict[str, tuple[float, float]]:
        """The chosen manoeuvre's control points, if it has any."""
        fn = getattr(self.chosen, "control_points", None)
        return dict(fn()) if callable(fn) else {}

    @property
    def approximating(self) -> bool:
        return bool(getattr(self.chosen, "approximating", False))


def _joined(reasons: Mapping[str, str]) -> str:
    """``branch: reason; ...`` (the speed commands' messages already start with their branch)."""
    return "; ".join(v if v.startswith(f"{k}:") else f"{k}: {v}" for k, v in reasons.items())


class ThesisSelection:
    """The thesis's full selection rule (Fig 4.18), method "thesis".

    Objective: none (a rule). The first suitable command of: the acceleration command, the
    deceleration command (both §4.4, eq. 4.16-4.18, ``ptcot_opt.planners.rules.speed``) and the
    position change command (§4.2, eq. 4.1-4.11, ``ptcot_opt.planners.rules.position``). Each is
    certified by the exact PTCOT test; ``Plan.manoeuvre`` is a :class:`Selection`. The rule is
    written down in ``formulations/thesis-speed.md``.

    Options
    -------
    a_step, accel_bound, a_cap : the speed commands' increment (m/s², default 1) and what
        ends the increments (as ``thesis-speed``'s: by default ``a_cap`` = 10 m/s², the
        thesis bounding no acceleration; ``accel_bound="limits"``: ``Limits.a_along``, which
        ``a_cap`` may only narrow).
    step : the time grid of every search (s, default 1e-4, eq. 4.6).
    delta_theta_deg, side : the position change's heading change (default 45°) and turn side
        (default "auto", the thesis's rule).
    time_limit : one wall-clock budget (s) shared by the three commands.

    max_rounds : the pairwise loop's bound in a situation.

    When no command is suitable the plan is ``infeasible`` only if all three are proven
    infeasible (each message gives its proof), else ``not-found``.

    A :class:`~ptcot_opt.situation.Situation` that is not an
    :class:`~ptcot_opt.situation.Encounter` is planned by the pairwise loop
    (:func:`~.pairwise.pairwise_plan`, ``formulations/pairwise.md``) with Fig 4.18 as the
    command of every step (:func:`selection_resolver`); ``Plan.manoeuvre`` is then a
    :class:`~.pairwise.PairwiseResolution` whose steps may mix commands.
    """

    name = "thesis"
    # the position change's options (delta_theta_deg, side, step) and the speed commands'
    # increments; ``step`` is the grid of every search
    options = ThesisPosition.options.extend(
        a_step=A_STEP_OPTION,
        accel_bound=ACCEL_BOUND_OPTION,
        a_cap=A_CAP_OPTION,
        check=check_increments,
    )

    multi_hazard = True

    def plan(
        self,
        encounter: Situation,
        limits: Limits,
        *,
        a_step: float,
        accel_bound: str,
        a_cap: float | None,
        step: float,
        delta_theta_deg: float,
        side: str,
        max_rounds: int,
        time_limit: float,
    ) -> Plan:
        dth, pos_step = delta_theta_deg, step
        deadline = Deadline(time_limit)
        t0 = time.perf_counter()
        a_top = increment_cap(limits, accel_bound, a_step, a_cap)
        if not isinstance(encounter, Encounter):
            plan = pairwise_plan(
                encounter,
                limits,
                selection_resolver(
                    limits,
                    a_step=a_step,
                    a_cap=a_top,
                    step=step,
                    delta_theta_deg=delta_theta_deg,
                    side=side,
                ),
                deadline=deadline,
                max_rounds=max_rounds,
            )
            return plan.timed(t0)
        reasons: dict[str, str] = {}
        timings: dict[str, float] = {}
        build = solve = 0.0
        iterations = rounds = 0
        chosen: tuple[str, Plan] | None = None
        statuses: dict[str, Status] = {}
        for branch in BRANCH_ORDER:
            tb = time.perf_counter()
            if branch == "position":
                plan = ThesisPosition().run(
                    encounter, limits, side=side, dth=dth, step=pos_step, deadline=deadline
                )
            else:
                plan = speed_change(
                    encounter,
                    limits,
                    branch=branch,
                    a_step=a_step,
                    a_cap=a_top,
                    step=step,
                    rejected=_joined(reasons)
                    or "decelerate: not tried (Fig 4.18 tries acceleration first)",
                    deadline=deadline,
                )
            timings[branch] = time.perf_counter() - tb
            build += plan.stats.build_time
            solve += plan.stats.solve_time
            iterations += plan.stats.iterations or 0
            rounds += plan.stats.rounds
            if plan.status is Status.FEASIBLE:
                chosen = (branch, plan)
                break
            reasons[branch] = plan.message
            statuses[branch] = plan.status
        tried = tuple(timings)
        stats = SolveStats(
            build_time=build,
            solve_time=solve,
            total_time=time.perf_counter() - t0,
            iterations=iterations,
            backend="numpy",
            raw_status=chosen[0] if chosen else "no suitable command",
            rounds=rounds,
            extra={"branch_time": timings},
        )
        if chosen is None:
            # infeasible only when every command is proven infeasible (each message gives its
            # proof); a search that ended without a plan makes the whole rule not-found
            proven = set(statuses.values()) == {Status.INFEASIBLE}
            msg = "no command of Fig 4.18 is suitable: " + _joined(reasons)
            return Plan(
                status=Status.INFEASIBLE if proven else Status.NOT_FOUND,
                message=msg,
                trajectory=encounter.nominal(),
                manoeuvre=Selection(
                    branch="none", chosen=NoManoeuvre(reason=msg), reasons=reasons, tried=tried
                ),
                certificate=None,
                stats=stats,
            )
        branch, plan = chosen
        why = _joined(reasons)
        msg = f"{branch} (Fig 4.18): {plan.message}" + (f" [rejected: {why}]" if why else "")
        return plan.replace(
            message=msg,
            manoeuvre=Selection(branch=branch, chosen=plan.manoeuvre, reasons=reasons, tried=tried),
            stats=stats,
        )


def selection_resolver(
    limits: Limits,
    *,
    a_step: float,
    a_cap: float,
    step: float,
    delta_theta_deg: float,
    side: str,
) -> Resolver:
    """Fig 4.18 as a command of the pairwise loop: for each step, accelerate, else decelerate,
    else the position change (the side rule's side, else the other with ``side="auto"``),
    each from the problem's ``t0`` and clear of every target; the first that works is taken,
    and a modified step runs the selection again from acceleration."""
    speed = speed_resolver(limits, branch="auto", a_step=a_step, a_cap=a_cap, step=step)
    position = position_resolver(limits, side=side, delta_theta_deg=delta_theta_deg, step=step)

    def resolve(problem: Problem, deadline: Deadline) -> StepPlan:
        first = speed(problem, deadline)
        if first.ok or deadline.expired():
            return first
        second = position(problem, deadline)
        return StepPlan(
            second.plan,
            second.command,
            second.t_end,
            (*first.rejected, *second.rejected),
            first.tests + second.tests,
        )

    return resolve
