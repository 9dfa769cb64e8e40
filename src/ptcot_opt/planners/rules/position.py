"""The thesis's position change command (§4.2, Figs 4.1-4.8, eq. 4.1-4.11): a 45° dog-leg.

The UAV turns by ``Δθ`` at ``t1`` (point U1), flies the turned leg to ``t2`` (U'2), flies a leg
parallel to its nominal track to ``t3`` (U'3), turns back by ``-Δθ`` and rejoins its nominal
path at ``t4`` (U'4), then continues to its goal U'5. Turns are instantaneous, as in the thesis;
only ``v_min``/``v_max`` are obeyed (the speed profile is the nominal one), and
:func:`~ptcot_opt.verify` reports the turn-rate bounds the dog-leg exceeds.

The rule, reverse-engineered from Table 5.3 (see ``benchmarks/REPRODUCTION.md``, section
"position", and ``formulations/thesis-position.md``):

.. math::

    t_2 &= t_{ip} \\text{ if the nominal paths meet at distance 0, else } t_a \\\\
    t_1 &= \\max\\{t_0 + n\\,h : \\text{the whole dog-leg is clear}\\}, \\quad h = 10^{-4}
           \\text{ s (eq. 4.6)} \\\\
    s(t_3) - s(t_2) &= d_{2'3'} = 2(1 - \\cos Δθ)\\,(s(t_a) - s(t_1)) \\\\
    s(t_4) - s(t_3) &= s(t_2) - s(t_1) \\quad (Δt_{34} = Δt_{12} \\text{ at constant speed})

where ``s`` is the nominal arc length flown (``V_U t`` at constant speed). Each leg flies the
nominal velocity *and acceleration* rotated by the leg's heading change (eq. 4.4 and 4.9 rotate
``a_U`` with ``V_U``), so at constant speed ``Δt_{23} = d_{2'3'} / V_U`` exactly as in Fig 4.8.
At 45° ``2(1 - cos Δθ) = 2 - √2``; for other angles this form is the one that makes the return
the mirror image of the departure about the normal to the track through ``U_2 = U(t_a)``.

Search. "Clear" is the exact PTCOT test of every leg (the nominal leg, the turned leg, the
parallel leg, the return leg and the rest of the nominal path up to the horizon), with the
separation ``rU + rT + margin``. The candidates are the eq. 4.6 grid ``t0 + n h`` (``t0 = 0``)
below ``min(t_a, t2)`` and not before ``reaction_time``; the latest clear one is taken (the
flow chart's ``t1 = t1 - 0.0001`` loop). Instead of testing the 10⁶ candidates one by one, a
vectorised branch and bound evaluates a coarse subset exactly and discards every candidate that
the Lipschitz bound of the minimum distance proves unsafe (``|∂U(t)/∂t1| <= 4 sin(Δθ/2)(1 + K)
max V``, see the formulation file); the survivors are refined down to the grid step. The answer
is the same as the exhaustive scan's. The work is bounded (``MAX_TESTS``) and the
``time_limit`` is polled between chunks.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from dataclasses import replace as dc_replace
from typing import Any

import numpy as np

from ..._types import BoolArray, FloatArray, IntArray
from ...kinematics import Trajectory
from ...planning import (
    Deadline,
    Encounter,
    Limits,
    Manoeuvre,
    Option,
    Options,
    Plan,
    SolveStats,
    Status,
)
from ...situation import Situation
from .dogleg import DoglegSetup, build, problem_side, setup_problem, turn_side
from .grid_search import MAX_TESTS, first_clear, search_stats, stop_reason
from .pairwise import MAX_ROUNDS_OPTION, Resolver, StepPlan, pairwise_plan
from .targets import Check, Problem, Verdict, encounter_check, encounter_problem, problem_check

__all__ = ["PositionChange", "ThesisPosition", "position_change", "turn_side"]


SIDES = ("auto", "left", "right", "best")
_MAX_CANDIDATES = 10**8


# --------------------------------------------------------------------------- manoeuvre
@dataclass(frozen=True, slots=True)
class PositionChange(Manoeuvre):
    """The thesis's dog-leg (Fig 4.3), in SI units (m, s, degrees for angles).

    ``side`` is ``"left"`` (``delta_theta_deg > 0``, counter-clockwise) or ``"right"``;
    ``side_reason`` says why. ``t1..t4`` are the turn times (Table 5.3), ``t5`` the time the
    goal station is reached. Points are ``(x, y)`` in m: ``U0`` (start), ``U1`` (first turn),
    ``U2p`` (U'2), ``U3p`` (U'3), ``U4p`` (U'4, back on the nominal path), ``U5p`` (U'5, the
    goal). ``t_a``/``t_b`` bound the nominal conflict and ``t_ip`` is the time the nominal paths
    meet at distance 0 (NaN if they do not). ``max_deviation`` is the lateral offset of the
    parallel leg (m), ``delay`` the time lag behind the nominal schedule at U'4 (s).
    """

    kind: str = "position-change"
    t0: float = 0.0
    hazard: str = ""
    side: str = "left"
    delta_theta_deg: float = 45.0
    side_reason: str = ""
    theta_rel_deg: float = math.nan
    t_a: float = math.nan
    t_b: float = math.nan
    t_ip: float = math.nan
    t1: float = math.nan
    t2: float = math.nan
    t3: float = math.nan
    t4: float = math.nan
    t5: float = math.nan
    U0: tuple[float, float] = (math.nan, math.nan)
    U1: tuple[float, float] = (math.nan, math.nan)
    U2p: tuple[float, float] = (math.nan, math.nan)
    U3p: tuple[float, float] = (math.nan, math.nan)
    U4p: tuple[float, float] = (math.nan, math.nan)
    U5p: tuple[float, float] = (math.nan, math.nan)
    max_deviation: float = math.nan
    delay: float = math.nan
    step: float = 1e-4
    candidates_evaluated: int = 0

    def key_times(self) -> dict[str, float]:
        """Label -> time of each control point (used by :mod:`ptcot_opt.plotting`)."""
        return {
            "U0": self.t0,
            "U1": self.t1,
            "U'2": self.t2,
            "U'3": self.t3,
            "U'4": self.t4,
            "U'5": self.t5,
        }

    def control_points(self) -> dict[str, tuple[float, float]]:
        """Label -> point (m) of U0, U1, U'2, U'3, U'4, U'5."""
        return {
            "U0": self.U0,
            "U1": self.U1,
            "U'2": self.U2p,
            "U'3": self.U3p,
            "U'4": self.U4p,
            "U'5": self.U5p,
        }

    def polygon(self) -> FloatArray:
        """The six control points as a (6, 2) array, in flight order."""
        return np.array(list(self.control_points().values()), dtype=float)


# --------------------------------------------------------------------------- search
@dataclass(frozen=True, slots=True)
class _Search:
    t1: float | None
    evaluated: int
    rounds: int
    n_candidates: int
    stopped: str = ""  # why the search stopped before it was complete: "work", "time" or ""


def _search(
    S: DoglegSetup,
    step: float,
    t_earliest: float,
    t_latest: float,
    *,
    budget: int = MAX_TESTS,
    deadline: Deadline | None = None,
) -> _Search:
    """Latest clear grid time ``t1 = n·step`` in ``[t_earliest, t_latest)``.

    Vectorised branch and bound over the index ``j = n_max - n`` (j = 0 is the latest
    candidate): every round evaluates a subset of the unknown indices exactly; a bad candidate
    with margin ``m = R - dmin > 0`` against some target proves every index within
    ``m / (L step)`` bad as well (Lipschitz bound ``L`` of the own position, whatever the
    target; the largest such radius over the targets is used); indices after the best clear
    one are dropped. The last round has spacing 1, so the result equals an exhaustive
    backward scan. The work is bounded: at most ``budget`` candidates are tested and the
    ``deadline`` is polled between chunks; a search stopped early says why (``stopped``) and
    returns the latest clear time it found, which is then not proven the latest.
    """
    n_max = math.ceil(t_latest / step - 1e-9) - 1
    n_min = max(1, math.ceil(t_earliest / step - 1e-9))
    J = n_max - n_min + 1
    if J <= 0:
        return _Search(None, 0, 0, 0)
    L = S.lipschitz() * (1.0 + 1e-9)
    Rk = S.separations
    guard = 1e-7 * Rk  # margins this small are re-tested, never used to exclude

    def evaluate(js: IntArray) -> tuple[BoolArray, FloatArray]:
        return S.evaluate(((n_max - js) * step).astype(float))

    def exclusion(js: IntArray, clear: BoolArray, dmin: FloatArray) -> IntArray:
        margin = Rk - dmin  # (candidates, targets)
        per_target = np.where(margin <= guard, 0.0, np.floor((margin - guard) / (L * step)))
        return np.where(clear, 0, per_target.max(axis=1)).astype(np.int64)

    found = first_clear(
        evaluate, J, exclusion, divisions=1024, refine=32, budget=budget, deadline=deadline
    )
    t1 = None if found.index is None else float((n_max - found.index) * step)
    return _Search(t1, found.evaluated, found.rounds, J, found.stopped)


# --------------------------------------------------------------------------- building
def _tup(x: FloatArray) -> tuple[float, float]:
    return (float(x[0]), float(x[1]))


def position_change(
    target: Encounter | Problem,
    limits: Limits,
    *,
    side: str,
    delta_theta_deg: float = 45.0,
    step: float = 1e-4,
    side_reason: str = "",
    theta_rel_deg: float = math.nan,
    deadline: Deadline | None = None,
    budget: int = MAX_TESTS,
    check: Check | None = None,
) -> Plan:
    """One dog-leg on a given ``side`` ("left" or "right"); see :class:`ThesisPosition`.

    A plan without a dog-leg is ``infeasible`` only with a proof (circles overlapping at t = 0,
    a conflict before the reaction time) and ``not-found`` otherwise: no clear turn time on
    the grid, the work bound ``budget`` or the ``deadline`` reached, or a nominal flight the
    command does not handle; the message says which.

    ``target`` is the thesis's :class:`~ptcot_opt.situation.Encounter`, certified exactly, or
    a :class:`~.targets.Problem` of the pairwise loop: the latest clear turn time
    ``t1 >= max(reaction_time, t0)`` of the dog-leg timed by the first target and clear of
    every target. ``check`` (default :func:`~.targets.problem_check`'s) tests the built
    trajectory, and a disagreement at a tangency retries the next earlier clear time.
    """
    t0 = time.perf_counter()
    problem, check = problem_check(target, limits, check)
    dth = math.radians(delta_theta_deg) * (1.0 if side == "left" else -1.0)
    S = setup_problem(problem, limits, dth)
    nominal = problem.base
    if isinstance(S, tuple):
        return Plan.unplanned(S[0], S[1], nominal)
    t_build = time.perf_counter()
    earliest = max(limits.reaction_time, problem.t0)
    latest = min(S.t_a, S.t2)
    if (latest - earliest) / step > _MAX_CANDIDATES:
        msg = (
            f"step={step:g} s gives more than {_MAX_CANDIDATES:.0e} turn-time candidates in "
            f"[{earliest:g}, {latest:.4g}) s, more than this search takes; use a coarser step"
        )
        return Plan.unplanned(Status.NOT_FOUND, msg, nominal)
    evaluated = rounds = n_cand = 0
    stopped = ""
    found: tuple[float, Trajectory, dict[str, Any], Verdict] | None = None
    for _ in range(4):
        res = _search(S, step, earliest, latest, budget=budget - evaluated, deadline=deadline)
        evaluated += res.evaluated
        rounds += res.rounds
        n_cand = max(n_cand, res.n_candidates)
        stopped = stopped or res.stopped
        if res.t1 is None or stopped:
            if res.t1 is not None:
                traj, info = build(S, res.t1, problem)
                found = (res.t1, traj, info, check(traj))
            break
        traj, info = build(S, res.t1, problem)
        verdict = check(traj)
        found = (res.t1, traj, info, verdict)
        if verdict.ok:
            break
        # the search's test and the certificate disagree within rounding (a tangency):
        # try the next earlier clear candidate
        latest = res.t1
    extra = {"candidates": n_cand, "step": step, "stopped": stopped}
    stats_kw = search_stats(t0, t_build, evaluated, rounds, extra)
    side_word = f"{side} {abs(delta_theta_deg):g}°"
    why_stopped = stop_reason(stopped, budget, deadline)
    if found is None:
        window = f"[{earliest:.4g}, {min(S.t_a, S.t2):.4g}) s"
        if stopped:
            msg = (
                f"{why_stopped} before a turn time t1 in {window} on the {side} side gave a "
                f"clear dog-leg (turning {side_word}, step {step:g} s); no proof that none does"
            )
        else:
            msg = (
                f"no turn time t1 in {window} on the {side} side gives a clear dog-leg "
                f"(turning {side_word}, step {step:g} s, {n_cand} candidates; a search of "
                "this grid, not a proof that no avoidance exists)"
            )
        return Plan.unplanned(
            Status.NOT_FOUND,
            msg,
            nominal,
            stats=SolveStats(raw_status="no clear candidate", **stats_kw),
        )
    t1, traj, info, verdict = found
    pts = info["points"]
    man = PositionChange(
        t0=problem.t0,
        hazard=problem.primary.name,
        side=side,
        delta_theta_deg=math.degrees(dth),
        side_reason=side_reason,
        theta_rel_deg=theta_rel_deg,
        t_a=S.t_a,
        t_b=S.t_b,
        t_ip=S.t_ip,
        t1=t1,
        t2=S.t2,
        t3=info["t3"],
        t4=info["t4"],
        t5=info["t5"],
        U0=_tup(pts[0]),
        U1=_tup(pts[1]),
        U2p=_tup(pts[2]),
        U3p=_tup(pts[3]),
        U4p=_tup(pts[4]),
        U5p=_tup(pts[5]),
        max_deviation=info["max_deviation"],
        delay=info["delay"],
        step=step,
        candidates_evaluated=evaluated,
    )
    msg = (
        f"turn {side_word} at t1={t1:.4f} s, parallel leg {S.t2:.2f}-{info['t3']:.2f} s, "
        f"back on the nominal path at t4={info['t4']:.2f} s; max deviation "
        f"{info['max_deviation']:.0f} m, {info['delay']:.2f} s late"
    )
    if info["goal_note"]:
        msg += f"; {info['goal_note']}"
    if stopped:
        msg += f"; {why_stopped}: the latest clear turn time found, not proven the rule's"
    if not verdict.ok:
        msg += (
            "; the exact certificate disagrees with the search near a tangency "
            f"({verdict.shortfall})"
        )
    status = Status.FEASIBLE if verdict.ok else Status.UNCERTIFIED
    return Plan(
        status=status,
        message=msg,
        trajectory=traj,
        manoeuvre=man,
        certificate=verdict.certificate,
        stats=SolveStats(raw_status="clear", **stats_kw),
    )


# --------------------------------------------------------------------------- planner
class ThesisPosition:
    """The thesis's position change command (§4.2, eq. 4.1-4.11), method "thesis-position".

    Objective: none (a rule). Constraints: the exact PTCOT clearance of every leg (eq. 3.23
    applied to eq. 4.2-4.10) with ``rU + rT + margin``; ``t1 >= reaction_time`` (eq. 4.18);
    the speed profile is the nominal one, so ``v_min``/``v_max`` hold whenever they hold for
    the nominal flight. Turns are instantaneous (``verify`` reports them). The maths and the
    decisions taken are in ``formulations/thesis-position.md``.

    Options
    -------
    delta_theta_deg : heading change magnitude in (0, 90) degrees (default 45, §4.2.2.1).
    side : "auto" (the thesis's rule, the sign of θ_rel: :func:`turn_side`), "left", "right",
        or "best" (both sides, the smaller lateral deviation; not in the thesis).
    step : the t1 search resolution (s), default 1e-4 as eq. 4.6 prints. Table 5.3 printed
        t1 truncated to 2 dp and computed t3/t4 from it, which ``step=0.01`` reproduces
        digit for digit (see REPRODUCTION.md).
    time_limit : wall-clock budget (s, default ``planning.DEFAULT_TIME_LIMIT``), polled by the
        search; a search stopped by it (or by the work bound ``MAX_TESTS``) says so.

    max_rounds : the pairwise loop's bound in a situation (default
        :data:`~.pairwise.MAX_ROUNDS`).

    No clear turn time is ``not-found`` (a search, not a proof); ``infeasible`` only with a
    proof: the circles overlap at t = 0, or the conflict starts before ``reaction_time``.

    A :class:`~ptcot_opt.situation.Situation` that is not an
    :class:`~ptcot_opt.situation.Encounter` (several intruders, Traffic, zones) is planned by
    the pairwise loop (:func:`~.pairwise.pairwise_plan`, ``formulations/pairwise.md``): the
    earliest conflict resolved with a dog-leg, re-detected against every hazard, the dog-leg
    modified (turn time, side, then 60° and 75°) until the path is clear; ``Plan.manoeuvre``
    is then a :class:`~.pairwise.PairwiseResolution`.
    """

    name = "thesis-position"
    options = Options(
        delta_theta_deg=Option(
            45.0,
            "float",
            lo=0.0,
            hi=90.0,
            lo_open=True,
            hi_open=True,
            doc="heading change magnitude (degrees; the side gives its sign), §4.2.2.1",
        ),
        side=Option(
            "auto",
            "choice",
            choices=SIDES,
            doc="turn side: the thesis's rule (auto), left, right, or the smaller deviation",
        ),
        step=Option(1e-4, "float", lo=0.0, lo_open=True, doc="grid step of the turn time t1 (s)"),
        max_rounds=MAX_ROUNDS_OPTION,
    )

    multi_hazard = True

    def plan(
        self,
        situation: Situation,
        limits: Limits,
        *,
        delta_theta_deg: float,
        side: str,
        step: float,
        max_rounds: int,
        time_limit: float,
    ) -> Plan:
        deadline = Deadline(time_limit)
        if isinstance(situation, Encounter):
            return self.run(
                situation, limits, side=side, dth=delta_theta_deg, step=step, deadline=deadline
            )
        t0 = time.perf_counter()
        plan = pairwise_plan(
            situation,
            limits,
            position_resolver(limits, side=side, delta_theta_deg=delta_theta_deg, step=step),
            deadline=deadline,
            max_rounds=max_rounds,
        )
        return plan.timed(t0)

    def run(
        self,
        encounter: Encounter,
        limits: Limits,
        *,
        side: str,
        dth: float,
        step: float,
        deadline: Deadline | None = None,
    ) -> Plan:
        """The thesis's encounter (one intruder): :meth:`plan` with checked options and a
        running :class:`Deadline` (the callers ``thesis`` and ``thesis-position-smooth``
        share theirs)."""
        t0 = time.perf_counter()
        plan, _ = choose_side(
            encounter_problem(encounter, limits),
            limits,
            side=side,
            dth=dth,
            step=step,
            deadline=deadline,
            rule=turn_side(encounter),
            check=encounter_check(encounter, limits),
            other_side=False,
        )
        return plan.timed(t0)


def choose_side(
    problem: Problem,
    limits: Limits,
    *,
    side: str,
    dth: float,
    step: float,
    deadline: Deadline | None,
    rule: tuple[str, float, str],
    check: Check | None = None,
    other_side: bool = True,
) -> tuple[Plan, tuple[str, ...]]:
    """The dog-leg on the side the ``side`` option asks for: ``(plan, rejected)``.

    ``rule`` is the side rule's ``(side, θ_rel, reason)``. With ``side="auto"`` and
    ``other_side`` (the pairwise loop's revision) a rule side without a clear dog-leg is
    followed by the other side; ``rejected`` then says why the rule's side failed.
    """
    auto_side, rel, reason = rule
    kw: dict[str, Any] = {
        "delta_theta_deg": dth,
        "step": step,
        "deadline": deadline,
        "theta_rel_deg": rel,
        "check": check,
    }
    if side == "best":
        return _best(problem, limits, auto_side, kw), ()
    if side == "auto":
        first, why = auto_side, f"auto: {reason}"
    else:
        first, why = side, f"{side}: requested (the thesis's rule would turn {auto_side})"
    plan = position_change(problem, limits, side=first, side_reason=why, **kw)
    if plan.status is Status.FEASIBLE or side != "auto" or not other_side:
        return plan, ()
    if deadline is not None and deadline.expired():
        return plan, ()
    other = "right" if first == "left" else "left"
    second = position_change(
        problem,
        limits,
        side=other,
        side_reason=f"revised: the rule's {first} side has no clear dog-leg ({reason})",
        **kw,
    )
    return second, (f"position-change {first}: {plan.message}",)


def _best(problem: Problem, limits: Limits, auto_side: str, kw: dict[str, Any]) -> Plan:
    plans = {s: position_change(problem, limits, side=s, **kw) for s in ("left", "right")}
    ok = {s: p for s, p in plans.items() if p.status is Status.FEASIBLE}
    if not ok:
        p = plans[auto_side]
        statuses = {q.status for q in plans.values()}
        status = p.status if len(statuses) == 1 else Status.NOT_FOUND
        if Status.UNCERTIFIED in statuses:
            p = next(q for q in plans.values() if q.status is Status.UNCERTIFIED)
            status = Status.UNCERTIFIED
        return p.replace(
            status=status,
            message=f"neither side works: left: {plans['left'].message}; "
            f"right: {plans['right'].message}",
        )
    devs = {
        s: p.manoeuvre.max_deviation  # type: ignore[attr-defined]
        for s, p in ok.items()
    }
    chosen = min(devs, key=lambda s: (devs[s], s != auto_side))
    text = ", ".join(f"{s} {d:.0f} m" for s, d in sorted(devs.items()))
    failed = [s for s in plans if s not in ok]
    if failed:
        text += f"; {failed[0]}: {plans[failed[0]].message}"
    reason = f"best: smaller lateral deviation ({text}); the thesis's rule would turn {auto_side}"
    p = ok[chosen]
    man = p.manoeuvre
    if isinstance(man, PositionChange):
        p = p.replace(manoeuvre=dc_replace(man, side_reason=reason))
    return p


REVISED_ANGLES = (60.0, 75.0)
"""Steeper heading changes (degrees) the pairwise loop tries when no dog-leg at the option's
``delta_theta_deg`` (the thesis's 45°) works on either side: the same turn-time window then
reaches a larger lateral offset (``formulations/pairwise.md``)."""


def position_resolver(
    limits: Limits, *, side: str, delta_theta_deg: float, step: float
) -> Resolver:
    """The position change as a command of the pairwise loop: the dog-leg on the side rule's
    side for the problem's first target (:func:`~.dogleg.problem_side`), else on the other
    side (with ``side="auto"``), clear of every target; failing both, the same at the steeper
    :data:`REVISED_ANGLES`."""

    def resolve(problem: Problem, deadline: Deadline) -> StepPlan:
        rule = problem_side(problem)
        angles = (delta_theta_deg, *(a for a in REVISED_ANGLES if a > delta_theta_deg))
        kw: dict[str, Any] = {"side": side, "step": step, "deadline": deadline, "rule": rule}
        plan, more = choose_side(problem, limits, dth=angles[0], **kw)
        tests = plan.stats.iterations or 0
        rejected: list[str] = []
        for previous, angle in itertools.pairwise(angles):
            if plan.status is Status.FEASIBLE or deadline.expired():
                break
            rejected += [*more, f"position-change at {previous:g}°: {plan.message}"]
            plan, more = choose_side(problem, limits, dth=angle, **kw)
            tests += plan.stats.iterations or 0
        rejected += more
        return step_plan(plan, tuple(rejected), tests - (plan.stats.iterations or 0))

    return resolve


def step_plan(plan: Plan, rejected: tuple[str, ...] = (), tests: int = 0) -> StepPlan:
    """A position change's plan as a step of the pairwise loop (its manoeuvre ends at t4)."""
    man = plan.manoeuvre
    t_end = man.t4 if isinstance(man, PositionChange) else math.nan
    return StepPlan(plan, "position-change", t_end, rejected, tests + (plan.stats.iterations or 0))
