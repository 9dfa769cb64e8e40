"""The thesis's commands applied pairwise to a whole situation, and iterated (§2).

The thesis resolves one conflict between two aircraft. Its review of multiple conflicts
(§2, after Kuchar & Yang) describes the pairwise approach: resolve the conflicts one pair at a
time, and "if one conflict solution induces a new conflict, the original solution may be
modified until a conflict-free solution is found". :func:`pairwise_plan` is that loop, for any
command (a :data:`Resolver`: ``thesis-position``'s dog-leg, ``thesis-speed``'s speed change,
``thesis``'s Fig 4.18 selection), against every hazard of a
:class:`~ptcot_opt.situation.Situation` (intruders, Traffic, circle zones as stationary
intruders, polygon zones as their smallest enclosing circles: :mod:`.targets`).

One round (``formulations/pairwise.md``):

1. **Detect.** Every loss of the planning separation on the current path, against every
   hazard, exactly (polygons as polygons): :func:`~.targets.conflicts_on`. None: done.
2. **Resolve.** The earliest conflict, if it starts after the last step's manoeuvre is over
   (or there is none yet), gets a new step: the command planned from the path's state at
   that moment, against that hazard alone.
3. **Modify.** A conflict that starts while the last step is still manoeuvring was induced
   by it (or not cleared by it): that step is planned again, from its own start, against its
   hazards and this one; the command's own search revises it (the dog-leg's turn time, then
   its side; the speed change's increment, then its branch; Fig 4.18's next command).
4. **Backtrack.** A step that cannot be planned is dropped, and its hazards are handed to the
   step before it, which is planned again against them too. With no step left, the loop
   ends without a plan.

Every round re-detects, so the loop only ends on a path with no conflict (which the exact
certificate then checks against every hazard, polygons included) or on a failure, the time
limit, or the bound ``max_rounds`` on the number of rounds (:data:`MAX_ROUNDS`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ...certify import verify
from ...kinematics import Trajectory
from ...planning import (
    Deadline,
    Limits,
    Manoeuvre,
    NoManoeuvre,
    Option,
    Plan,
    SolveStats,
    Status,
)
from ...situation import Situation
from .targets import POLYGON_MODEL, PathConflict, Problem, Target, conflicts_on, situation_targets

__all__ = [
    "MAX_ROUNDS",
    "MAX_ROUNDS_OPTION",
    "LoopEvent",
    "PairwiseResolution",
    "Resolution",
    "Resolver",
    "StepPlan",
    "pairwise_plan",
    "start_proof",
]

MAX_ROUNDS = 24
"""Default bound on the rounds (re-detections) of the loop. See ``formulations/pairwise.md``:
on ``random_multi(100, 0)`` (2-5 intruders) and the zones suite the loop never needed more
than 7 rounds, with any of the three commands; 24 leaves room for situations with more
hazards while keeping a failing search short (a round costs one or a few command searches of
10-100 ms), and the time limit bounds it anyway."""

MAX_ROUNDS_OPTION = Option(
    MAX_ROUNDS,
    "int",
    lo=1,
    hi=10_000,
    doc="bound on the pairwise loop's rounds (re-detections) in a situation",
)

ROUNDING = 1e-9
"""The commands plan against ``R (1 + ROUNDING)`` in a situation, so that the loop's own exact
detection (computed along other windows) never sees a path the search cleared as touching."""


# --------------------------------------------------------------------------- records
@dataclass(frozen=True, slots=True)
class StepPlan:
    """What a :data:`Resolver` returns for one :class:`~.targets.Problem`: the step's plan
    (``feasible`` when found; its trajectory is the whole path), the command that made it
    (``"position-change"``, ``"accelerate"``, ``"decelerate"``), when its manoeuvre is over
    (``t_end``, s), the commands tried before it and why they failed, and the exact candidate
    tests done."""

    plan: Plan
    command: str
    t_end: float = math.nan
    rejected: tuple[str, ...] = ()
    tests: int = 0

    @property
    def ok(self) -> bool:
        return self.plan.status is Status.FEASIBLE


Resolver = Callable[[Problem, Deadline], StepPlan]
"""A command: resolve the problem's first target (and clear all of them) from its ``t0``."""


@dataclass(frozen=True, slots=True)
class Resolution:
    """One step of the plan: the conflict it resolves and the command that resolves it.

    order : 1, 2, ... in flight order.
    hazard, index, kind : the hazard whose conflict the step resolves (its name, its index in
        ``Situation.hazards``, ``"intruder"`` or ``"zone"``).
    t_in : when that conflict started on the path the step was first planned on (s, with the
        planning separation).
    command : ``"position-change"``, ``"accelerate"`` or ``"decelerate"``.
    timed_by : the hazard whose conflict times the command (``hazard``, unless the step was
        re-timed by another of the hazards it clears).
    t_start, t_end : the step may change the path from ``t_start`` on; its manoeuvre is over
        at ``t_end`` (the dog-leg's t4, the speed change's t_stop).
    clears : every hazard the step was planned against (the first is ``hazard``; the others
        were added when an earlier version of the step met them).
    revisions : how many times the step was planned again (modified or handed hazards back).
    rejected : the commands tried first for this step and why they failed.
    manoeuvre : the command's own record (a ``PositionChange`` or a ``SpeedChange``).
    """

    order: int
    hazard: str
    index: int
    kind: str
    t_in: float
    command: str
    timed_by: str
    t_start: float
    t_end: float
    clears: tuple[str, ...]
    revisions: int
    rejected: tuple[str, ...]
    manoeuvre: Manoeuvre

    def as_dict(self) -> dict[str, Any]:
        return {
            "order": self.order,
            "hazard": self.hazard,
            "index": self.index,
            "kind": self.kind,
            "t_in": self.t_in,
            "command": self.command,
            "timed_by": self.timed_by,
            "t_start": self.t_start,
            "t_end": self.t_end,
            "clears": list(self.clears),
            "revisions": self.revisions,
            "rejected": list(self.rejected),
            "manoeuvre": self.manoeuvre.as_dict(),
        }


@dataclass(frozen=True, slots=True)
class LoopEvent:
    """One thing the loop did, in order.

    round : the round (re-detection) it happened in, from 1.
    action : ``"resolve"`` (a new step), ``"modify"`` (the last step planned again with one
        more hazard), ``"backtrack"`` (a step dropped, its hazards handed to the one before)
        or ``"unresolved"`` (the loop ended here).
    hazard, t_in : the conflict that caused it (s).
    step : the step concerned (1-based).
    command, ok, detail : the command that came out (or the last tried), whether it was found,
        and its message.
    """

    round: int
    action: str
    hazard: str
    t_in: float
    step: int
    command: str
    ok: bool
    detail: str

    def as_dict(self) -> dict[str, Any]:
        return {
            "round": self.round,
            "action": self.action,
            "hazard": self.hazard,
            "t_in": self.t_in,
            "step": self.step,
            "command": self.command,
            "ok": self.ok,
            "detail": self.detail,
        }


@dataclass(frozen=True, slots=True)
class PairwiseResolution(Manoeuvre):
    """The thesis's commands applied pairwise and iterated over a situation.

    resolutions : the steps of the plan in flight order (:class:`Resolution`): which conflict
        each resolves, with which command, and what else it clears.
    events : the loop's history (:class:`LoopEvent`), resolve / modify / backtrack.
    rounds, max_rounds : the rounds used and the bound.
    models : how the commands saw the hazards they had to clear that are not circles (a
        polygon as its smallest enclosing circle), one line each.
    """

    kind: str = "pairwise"
    resolutions: tuple[Resolution, ...] = ()
    events: tuple[LoopEvent, ...] = ()
    rounds: int = 0
    max_rounds: int = MAX_ROUNDS
    models: tuple[str, ...] = ()

    @property
    def commands(self) -> tuple[str, ...]:
        """The command of each step, in order."""
        return tuple(r.command for r in self.resolutions)

    def key_times(self) -> dict[str, float]:
        """Each step's key times, labelled with the step number when there are several."""
        out: dict[str, float] = {}
        for r in self.resolutions:
            fn = getattr(r.manoeuvre, "key_times", None)
            if not callable(fn):
                continue
            for k, v in fn().items():
                out[k if len(self.resolutions) == 1 else f"{r.order}:{k}"] = v
        return out

    def control_points(self) -> dict[str, tuple[float, float]]:
        """The dog-legs' control points (speed changes have none), labelled as key_times."""
        out: dict[str, tuple[float, float]] = {}
        for r in self.resolutions:
            fn = getattr(r.manoeuvre, "control_points", None)
            if not callable(fn):
                continue
            for k, v in fn().items():
                out[k if len(self.resolutions) == 1 else f"{r.order}:{k}"] = v
        return out


# --------------------------------------------------------------------------- the loop
@dataclass(slots=True)
class _Step:
    problem: Problem
    found: StepPlan
    conflict: PathConflict
    revisions: int = 0

    @property
    def t_end(self) -> float:
        return self.found.t_end


@dataclass(frozen=True, slots=True)
class _Outcome:
    trajectory: Trajectory | None
    steps: tuple[_Step, ...]
    events: tuple[LoopEvent, ...]
    rounds: int
    message: str
    stopped: str  # "" (a conflict-free path), "failed", "rounds", "time"
    tests: int
    planned: tuple[Target, ...] = field(default=())  # every target a command had to clear


def _short(text: str, n: int = 300) -> str:
    return text if len(text) <= n else text[: n - 1] + "…"


def _loop(
    situation: Situation,
    limits: Limits,
    resolve: Resolver,
    *,
    deadline: Deadline,
    max_rounds: int,
) -> _Outcome:
    targets = situation_targets(situation, limits, rounding=ROUNDING)
    H = situation.horizon
    goal = (float(situation.goal_point[0]), float(situation.goal_point[1]))
    steps: list[_Step] = []
    events: list[LoopEvent] = []
    planned: set[int] = set()  # the hazards some command was asked to clear
    traj = situation.nominal()
    rounds = tests = 0

    def outcome(message: str, stopped: str, trajectory: Trajectory | None) -> _Outcome:
        used = tuple(targets[i] for i in sorted(planned))
        return _Outcome(
            trajectory, tuple(steps), tuple(events), rounds, message, stopped, tests, used
        )

    def attempt_of(problem: Problem) -> tuple[StepPlan, Problem]:
        """The command on ``problem``; failing that, re-timed by each other target in turn
        (the command timed by that hazard's conflict, still clear of all of them)."""
        nonlocal tests
        planned.update(t.index for t in problem.targets)
        first = resolve(problem, deadline)
        tests += first.tests
        if first.ok:
            return first, problem
        for x in problem.targets[1:]:
            if deadline.expired():
                break
            retimed = problem.with_targets((x, *(y for y in problem.targets if y is not x)))
            got = resolve(retimed, deadline)
            tests += got.tests
            if got.ok:
                note = f"re-timed by {x.name}: {problem.primary.name}'s own timing failed"
                return (
                    StepPlan(got.plan, got.command, got.t_end, (*got.rejected, note), got.tests),
                    retimed,
                )
        return first, problem

    while True:
        found = conflicts_on(traj, situation, limits)
        if not found:
            return outcome("", "", traj)
        c = found[0]
        if rounds >= max_rounds:
            return outcome(
                f"the loop stopped at its bound of max_rounds={max_rounds} rounds with a "
                f"conflict left: {c.name} at {c.t_in:.2f} s",
                "rounds",
                None,
            )
        if deadline.expired():
            return outcome(
                f"{deadline.message()} after {rounds} rounds, with a conflict left: {c.name} "
                f"at {c.t_in:.2f} s",
                "time",
                None,
            )
        rounds += 1
        h = targets[c.index]
        attempt: StepPlan | None
        if steps and c.t_in < steps[-1].t_end:
            last = steps.pop()
            action, conflict, revisions = "modify", last.conflict, last.revisions + 1
            if any(x is h for x in last.problem.targets):
                # the step's search cleared h but the exact test finds it touching: a tangency
                problem, attempt = last.problem, None
                detail = (
                    f"{h.name} cleared by the search of step {len(steps) + 1} but within the "
                    f"separation by the exact test (clearance {c.min_clearance:.3g} m)"
                )
            else:
                attempt, problem = attempt_of(last.problem.with_targets((*last.problem.targets, h)))
                detail = attempt.plan.message
        else:
            t0 = steps[-1].t_end if steps else 0.0
            problem = Problem(traj, t0, (h,), H, goal, situation.v_nom, situation.own.name)
            action, conflict, revisions = "resolve", c, 0
            attempt, problem = attempt_of(problem)
            detail = attempt.plan.message
        events.append(
            LoopEvent(
                rounds,
                action,
                c.name,
                c.t_in,
                len(steps) + 1,
                "" if attempt is None else attempt.command,
                attempt is not None and attempt.ok,
                _short(detail),
            )
        )
        while (attempt is None or not attempt.ok) and steps:
            prev = steps.pop()
            extra = tuple(
                x for x in problem.targets if not any(x is y for y in prev.problem.targets)
            )
            if not extra:  # nothing new to hand back (rounding): no revision can help
                break
            conflict, revisions = prev.conflict, prev.revisions + 1
            attempt, problem = attempt_of(
                prev.problem.with_targets((*prev.problem.targets, *extra))
            )
            events.append(
                LoopEvent(
                    rounds,
                    "backtrack",
                    c.name,
                    c.t_in,
                    len(steps) + 1,
                    attempt.command,
                    attempt.ok,
                    _short(attempt.plan.message),
                )
            )
        if attempt is None or not attempt.ok:
            names = ", ".join(t.name for t in problem.targets)
            why = detail if attempt is None else attempt.plan.message
            if attempt is not None and attempt.rejected:
                why = "; ".join(attempt.rejected)
            events.append(
                LoopEvent(rounds, "unresolved", c.name, c.t_in, len(steps) + 1, "", False, "")
            )
            where = f"from t={problem.t0:.2f} s" if problem.t0 > 0.0 else "from t=0"
            late = f"{deadline.message()}, and " if deadline.expired() else ""
            return outcome(
                f"round {rounds}: {late}no command resolves {problem.primary.name} clear of "
                f"{names} {where}: {why}",
                "time" if deadline.expired() else "failed",
                None,
            )
        steps.append(_Step(problem, attempt, conflict, revisions))
        traj = attempt.plan.trajectory


def start_proof(situation: Situation, limits: Limits) -> str:
    """A proof that no manoeuvre can avoid a loss of separation, or "": the nominal flight,
    which no command changes before ``reaction_time``, loses separation (exactly, without
    the planning margin) before it, or already at t = 0."""
    t_min = limits.reaction_time
    now = {c.index for c in situation.lost_at_start()}
    for c in situation.conflicts():
        if c.t_in < t_min:
            return (
                f"proof: the nominal flight, which no command may change before "
                f"reaction_time={t_min:g} s, loses separation from {c.name} at "
                f"t={c.t_in:.4g} s (eq. 4.18)"
            )
        if c.index in now:
            return (
                f"proof: the own aircraft is already within the separation from {c.name} at "
                "t = 0, before any command can act"
            )
    return ""


def pairwise_plan(
    situation: Situation,
    limits: Limits,
    resolve: Resolver,
    *,
    deadline: Deadline,
    max_rounds: int = MAX_ROUNDS,
    proof: Callable[[], str] | None = None,
) -> Plan:
    """Run the pairwise loop with the command ``resolve`` and make the plan.

    A conflict-free path is certified exactly against every hazard (``feasible``, or
    ``uncertified`` if the certificate disagrees). Without one the plan is ``infeasible`` only
    with a proof (:func:`start_proof`, or ``proof()``, e.g. thesis-speed's reachable
    envelope), else ``not-found``, with the reason; it flies the nominal path.
    """
    t_start = time.perf_counter()
    out = _loop(situation, limits, resolve, deadline=deadline, max_rounds=max_rounds)
    models = tuple(
        f"{t.name}: {POLYGON_MODEL} (centre ({t.p[0][0]:.0f}, {t.p[0][1]:.0f}) m, radius "
        f"{t.R - situation.own.radius - limits.margin:.0f} m with its margin)"
        for t in out.planned
        if not t.exact
    )
    resolutions = tuple(
        Resolution(
            order=k + 1,
            hazard=s.conflict.name,
            index=s.conflict.index,
            kind=s.conflict.kind,
            t_in=s.conflict.t_in,
            command=s.found.command,
            timed_by=s.problem.primary.name,
            t_start=s.problem.t0,
            t_end=s.found.t_end,
            clears=tuple(t.name for t in s.problem.targets),
            revisions=s.revisions,
            rejected=s.found.rejected,
            manoeuvre=s.found.plan.manoeuvre,
        )
        for k, s in enumerate(out.steps)
    )
    man = PairwiseResolution(
        resolutions=resolutions if out.trajectory is not None else (),
        events=out.events,
        rounds=out.rounds,
        max_rounds=max_rounds,
        models=models,
    )
    stats = SolveStats(
        solve_time=time.perf_counter() - t_start,
        iterations=out.tests,
        backend="numpy",
        raw_status="conflict-free" if out.trajectory is not None else f"stopped: {out.stopped}",
        rounds=out.rounds,
        extra={"steps": len(out.steps), "events": len(out.events), "stopped": out.stopped},
    )
    if out.trajectory is None:
        text = start_proof(situation, limits) or (proof() if proof is not None else "")
        status = Status.INFEASIBLE if text else Status.NOT_FOUND
        msg = f"{text}; " if text else ""
        msg += f"the pairwise loop found no conflict-free plan: {out.message}"
        return Plan(
            status=status,
            message=msg,
            trajectory=situation.nominal(),
            manoeuvre=man if out.events else NoManoeuvre(reason=msg),
            certificate=None,
            stats=stats,
        )
    cert = verify(out.trajectory, situation, limits)
    steps = "; ".join(
        f"{r.order}. {r.hazard} at {r.t_in:.1f} s: {r.command}"
        + (f" timed by {r.timed_by}" if r.timed_by != r.hazard else "")
        + (
            f" (also clear of {', '.join(c for c in r.clears if c != r.hazard)})"
            if len(r.clears) > 1
            else ""
        )
        for r in resolutions
    )
    msg = (
        f"{len(resolutions)} conflict{'s' if len(resolutions) != 1 else ''} resolved pairwise "
        f"in {out.rounds} round{'s' if out.rounds != 1 else ''}: {steps}"
    )
    if models:
        msg += f"; the commands saw {'; '.join(models)}"
    if not cert.ok:
        worst = cert.binding
        name = worst.name if worst is not None else "?"
        msg += (
            f"; the exact certificate finds separation lost from {name} (clearance "
            f"{cert.min_clearance:.3g} m)"
        )
    return Plan(
        status=Status.FEASIBLE if cert.ok else Status.UNCERTIFIED,
        message=msg,
        trajectory=out.trajectory,
        manoeuvre=man,
        certificate=cert,
        stats=stats,
    )
