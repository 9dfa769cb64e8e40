"""The thesis's speed change command (§4.4, Figs 4.14-4.18, eq. 4.16-4.18): speed up or slow down.

The path does not change: the UAV keeps its nominal straight track and only its along-track
acceleration is commanded. The trajectory has (at most) three constant-acceleration pieces

.. math::

    \\ddot s(t) = \\begin{cases} 0 & 0 \\le t < t_1 \\\\ \\pm a & t_1 \\le t < t_{stop} \\\\
    0 & t \\ge t_{stop} \\end{cases}, \\qquad
    v_{new} = V \\pm a\\,(t_{stop} - t_1) \\in [v_{min}, v_{max}]

flown with true kinematics (``s = V t + ½ a t²``, eq. 3.12), built with
:meth:`~ptcot_opt.kinematics.Trajectory.from_controls` and certified like any plan.

The rule (the decisions the text leaves open are argued in ``formulations/thesis-speed.md``
and ``benchmarks/REPRODUCTION.md``, section "speed"):

* **Increment** (§4.4.1-4.4.2): ``a = a_step, 2 a_step, ...`` up to ``a_cap`` (default 1, 2,
  ..., 10 m/s²; the planner's ``accel_bound="limits"`` ends them at ``Limits.a_along``
  instead, :func:`~.speed_setup.increment_cap`); the first ``a`` for which some start is
  clear is used.
* **Limits** (eq. 4.16-4.17, §6.1 "the new velocity after the increment/decrement must not
  exceed the maximum/minimum velocity limit"): the speed is held at ``v_max`` (``v_min``) once
  it reaches it, so the new velocity never exceeds the limit; a branch fails when no clear
  plan exists under that saturated profile.
* **Start** (eq. 4.18 and the position command's backward search, eq. 4.6): ``t1`` is the
  latest time on the grid ``n·step`` in ``[t_min, t_a)`` (``t_min = Limits.reaction_time``)
  whose saturating profile (accelerate at ``a`` from ``t1`` until the limit, then hold) is
  clear over the whole horizon. This is "reading A" of Table 5.4.
* **Stop**: ``t_stop`` is the earliest time on the grid ``t1 + n·step`` (up to the time the
  limit is reached) such that accelerating on ``[t1, t_stop]`` and holding ``v_new``
  afterwards is clear: the smallest speed change with that start.
* **Clear** is the exact PTCOT test of every piece up to the horizon with
  ``rU + rT + margin``. For deceleration this contains the thesis's two overlap tests (§4.4.2):
  ``[t1, t2]`` and ``[t2, t3]`` with ``t2 = t_a`` and ``t3 = t_b`` are sub-windows of it.

Both searches (:mod:`.speed_search`) are vectorised branch and bounds over the grid whose
answer equals an exhaustive scan of it; a candidate is tested exactly by :mod:`.speed_setup`.
The work is bounded (``MAX_TESTS`` per branch) and the ``time_limit`` is polled; a search
stopped early says so.

Before searching, each branch tries a proof that none of its profiles is clear (the reachable
envelope, :func:`~.speed_proof.branch_proof`): ``infeasible`` always comes with a proof in the
message; a search that ends without a plan is ``not-found``. The rule and the proofs are in
``formulations/thesis-speed.md``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ...exceptions import FormulationError
from ...kinematics import Trajectory
from ...planning import (
    Deadline,
    Encounter,
    Limits,
    Manoeuvre,
    Plan,
    SolveStats,
    Status,
)
from .grid_search import MAX_TESTS, search_stats, stop_reason
from .speed_proof import branch_proof
from .speed_search import earliest_stop, latest_start
from .speed_setup import THESIS_A_CAP, SpeedSetup, increments, setup_problem
from .targets import Check, Problem, Verdict, problem_check

__all__ = ["SpeedChange", "build_trajectory", "speed_change"]

_MAX_CANDIDATES = 10**8  # grid points of the start search (n·step stays exact far beyond)
_RETRIES = 4


# --------------------------------------------------------------------------- manoeuvre
@dataclass(frozen=True, slots=True)
class SpeedChange(Manoeuvre):
    """A speed change along the nominal path (Figs 4.14-4.17), SI units.

    branch : ``"accelerate"`` or ``"decelerate"``.
    a : magnitude of the commanded along-track acceleration (m/s², true kinematics).
    increments : the increments tested for this branch, in order (the last one is ``a``).
    t1, t_stop : the change lasts from ``t1`` to ``t_stop`` (s); nominal flight before, the
        constant speed ``v_new`` after.
    v_old, v_new : the nominal speed and **the speed after the change** (held from ``t_stop``
        on), m/s: ``v_new = v_old ± a (t_stop - t1)``, within ``[v_min, v_max]``.
    v_limit, at_limit : the speed limit of the branch (``v_max`` or ``v_min``) and whether
        ``v_new`` reached it (the speed is held there, never beyond).
    t_a, t_b : the nominal conflict (with ``rU + rT + margin``); ``t2 = t_a`` (U'2, Fig 4.14)
        and ``t3 = t_b``: the thesis's overlap tests are ``[t1, t2]`` and ``[t2, t3]``.
    t_cross : when the UAV would reach the crossing point of the two nominal paths (NaN if
        they are parallel).
    v_t2 : the speed at ``t2`` (m/s).
    v_thesis, t_read : the thesis's ``v_new`` as measured on this profile under the reading
        that reproduces Table 5.4: the mean speed over ``[t1, t_read]`` with ``t_read = t_a``
        (acceleration); for deceleration ``t_read = t_cross`` (the best stated reading, which
        fits Table 5.7 in 2 of 5 cases only). See REPRODUCTION.md, section "speed".
    t_goal, delay : arrival time at the goal point and the delay against the nominal arrival
        (s; a negative delay is early, ``inf`` if the goal is never reached).
    rejected : why the other branch failed, or why it was not tried.
    min_separation_search : the closest approach of the chosen plan (m, from the search).
    tests : number of exact candidate tests done by the searches.
    """

    kind: str = "speed-change"
    t0: float = 0.0
    hazard: str = ""
    branch: str = "accelerate"
    a: float = math.nan
    increments: tuple[float, ...] = ()
    t1: float = math.nan
    t_stop: float = math.nan
    v_old: float = math.nan
    v_new: float = math.nan
    v_limit: float = math.nan
    at_limit: bool = False
    t_a: float = math.nan
    t_b: float = math.nan
    t2: float = math.nan
    t3: float = math.nan
    t_cross: float = math.nan
    v_t2: float = math.nan
    v_thesis: float = math.nan
    t_read: float = math.nan
    t_goal: float = math.nan
    delay: float = math.nan
    rejected: str = ""
    min_separation_search: float = math.nan
    tests: int = 0
    step: float = 1e-4

    @property
    def speed_change(self) -> float:
        """``v_new - v_old`` (m/s): positive when accelerating."""
        return self.v_new - self.v_old

    def key_times(self) -> dict[str, float]:
        """Label -> time of the points drawn in the plane (Figs 5.13b, 5.18c)."""
        out = {
            "U1 (start)": self.t1,
            "U'2 (t2 = t_a)": self.t2,
            "end of change": self.t_stop,
            "U'5": self.t_goal,
        }
        return {k: v for k, v in out.items() if math.isfinite(v)}


# --------------------------------------------------------------------------- building
def build_trajectory(
    encounter: Encounter | Problem, S: SpeedSetup, t1: float, t_stop: float, acc: float
) -> Trajectory:
    """The speed change (``t1``, ``t_stop``, signed ``acc``) from ``S.t0``, after the
    problem's path up to ``S.t0`` (an encounter's nominal flight)."""
    name = encounter.own.name if isinstance(encounter, Encounter) else encounter.name
    acc_vec = tuple(acc * S.u)
    if t1 > S.t0:
        t, a = [S.t0, t1, t_stop], [(0.0, 0.0), acc_vec]
    else:
        t, a = [S.t0, t_stop], [acc_vec]
    tt = np.array(t) - S.t0 if S.t0 > 0.0 else np.array(t)  # a trajectory starts at 0
    tail = Trajectory.from_controls(S.p0, S.v0, tt, np.array(a), name=name)
    if isinstance(encounter, Encounter) or S.t0 <= 0.0:
        return tail
    return encounter.splice(tail)


def _time_at(s_goal: float, V: float, t1: float, t_stop: float, acc: float) -> float:
    """When the profile reaches along-track station ``s_goal`` (inf if never)."""
    s1 = V * t1
    if s_goal <= s1:
        return s_goal / V
    tau = t_stop - t1
    s2 = s1 + V * tau + 0.5 * acc * tau * tau
    if s_goal <= s2:
        d = s_goal - s1
        disc = V * V + 2.0 * acc * d
        return t1 + 2.0 * d / (V + math.sqrt(max(disc, 0.0)))
    v2 = V + acc * tau
    return math.inf if v2 <= 0.0 else t_stop + (s_goal - s2) / v2


def _speed_at(t: float, V: float, t1: float, t_stop: float, acc: float) -> float:
    return V + acc * (min(max(t, t1), t_stop) - t1)


def _mean_speed(t_read: float, V: float, t1: float, t_stop: float, acc: float) -> float:
    """Mean speed over ``[t1, t_read]`` (the thesis-reading v_new; NaN if t_read <= t1)."""
    if not (math.isfinite(t_read) and t_read > t1):
        return math.nan

    def s(t: float) -> float:
        tau = min(t, t_stop) - t1
        out = V * tau + 0.5 * acc * tau * tau
        return out + (V + acc * (t_stop - t1)) * max(0.0, t - t_stop)

    return (s(t_read) - s(t1)) / (t_read - t1)


def _no_plan(
    status: Status, message: str, nominal: Trajectory, stats: SolveStats | None = None
) -> Plan:
    """A plan without a manoeuvre: ``infeasible`` (a proof is in the message) or
    ``not-found`` (the message says why); it flies ``nominal``."""
    return Plan.unplanned(status, message, nominal, stats=stats or SolveStats(backend="numpy"))


def speed_change(
    target: Encounter | Problem,
    limits: Limits,
    *,
    branch: str,
    a_step: float = 1.0,
    a_cap: float = THESIS_A_CAP,
    step: float = 1e-4,
    rejected: str = "",
    deadline: Deadline | None = None,
    budget: int = MAX_TESTS,
    check: Check | None = None,
) -> Plan:
    """One branch (``"accelerate"`` or ``"decelerate"``) of the speed change command.

    Returns a ``feasible`` plan with a :class:`SpeedChange` manoeuvre, or a plan without one:
    ``infeasible`` when a proof stands behind it (the message gives it: a limit the nominal
    speed is already at, a conflict before the reaction time, circles overlapping at t = 0,
    or the reachable envelope of the branch, :func:`~.speed_proof.branch_proof`),
    ``not-found`` when the search ended without a clear plan (no clear start for any
    increment, the work bound ``budget`` or the ``deadline`` reached) or the command does not
    apply. See the module docstring for the rule.

    ``target`` is the thesis's :class:`~ptcot_opt.situation.Encounter`, certified exactly, or
    a :class:`~.targets.Problem` of the pairwise loop: the speed change from ``problem.t0``
    (start ``t1 >= max(reaction_time, t0)``) along the straight path, timed by the first
    target and clear of every target; ``check`` (default :func:`~.targets.problem_check`'s)
    tests the built trajectory. The envelope proofs are tried from ``t0 = 0`` only; from a
    later ``t0`` every refusal is ``not-found``.
    """
    problem, check = problem_check(target, limits, check)
    own_base = problem.base
    later = problem.t0 > 0.0
    proven = Status.NOT_FOUND if later else Status.INFEASIBLE
    if branch not in ("accelerate", "decelerate"):
        raise FormulationError(f"branch: expected 'accelerate' or 'decelerate', got {branch!r}")
    t0 = time.perf_counter()
    S = setup_problem(problem, limits)
    if isinstance(S, tuple):
        return _no_plan(S[0], f"{branch}: {S[1]}", own_base)
    sign = 1.0 if branch == "accelerate" else -1.0
    v_lim = S.v_hi if sign > 0 else S.v_lo
    lim_name = "v_max" if sign > 0 else "v_min"
    dv = (v_lim - S.V) * sign
    if dv <= 0.0:
        return _no_plan(
            proven,
            f"{branch}: {'' if later else 'proof: '}the "
            f"{'speed at t0' if later else 'nominal speed'} {S.V:g} m/s is already at or "
            f"beyond {lim_name}={v_lim:g} m/s (eq. {'4.17' if sign > 0 else '4.16'})",
            own_base,
        )
    t_min = max(limits.reaction_time, problem.t0)
    if t_min >= S.t_a:
        return _no_plan(
            proven,
            f"{branch}: {'' if later else 'proof: '}the conflict starts at t_a={S.t_a:.4g} s, "
            f"not after {f't0={t_min:.4g} s' if later else f'reaction_time={t_min:g} s'} "
            "(eq. 4.18: t1 >= t_min), and the nominal flight cannot change before t_min",
            own_base,
        )
    incs = increments(a_step, a_cap)
    proof = "" if later else branch_proof(S, sign, incs[-1], t_min, v_lim)
    if proof:
        return _no_plan(
            Status.INFEASIBLE,
            f"{branch}: no profile of this branch (increments up to {incs[-1]:g} m/s², "
            f"speed held at {lim_name}={v_lim:g} m/s) is clear; {proof}",
            own_base,
            SolveStats(backend="numpy", raw_status="envelope proof"),
        )
    if (S.t_a - t_min) / step > _MAX_CANDIDATES:
        return _no_plan(
            Status.NOT_FOUND,
            f"{branch}: step={step:g} s gives more than {_MAX_CANDIDATES:.0e} start candidates "
            f"in [{t_min:g}, {S.t_a:.4g}) s, more than this search takes; use a coarser step",
            own_base,
        )
    t_build = time.perf_counter()
    tests = rounds = 0
    tried: list[float] = []
    closest = -math.inf
    latest = S.t_a
    stopped = ""
    chosen: tuple[float, float, float, Trajectory, Verdict] | None = None
    for a in incs:
        if deadline is not None and deadline.expired():
            stopped = "time"
            break
        tried.append(a)
        acc = sign * a
        latest = S.t_a
        for _ in range(_RETRIES):
            t1, f1 = latest_start(
                S, acc, dv, step, t_min, latest, budget=budget - tests, deadline=deadline
            )
            tests += f1.evaluated
            rounds += f1.rounds
            closest = max(closest, f1.best_dmin)
            stopped = stopped or f1.stopped
            if t1 is None:
                break
            t_stop, f2 = earliest_stop(
                S, acc, dv, t1, step, budget=max(budget - tests, 1), deadline=deadline
            )
            tests += f2.evaluated
            rounds += f2.rounds
            stopped = stopped or f2.stopped
            traj = build_trajectory(problem, S, t1, t_stop, acc)
            verdict = check(traj)
            chosen = (a, t1, t_stop, traj, verdict)
            if verdict.ok or stopped:
                break
            latest = t1  # the search and the certificate disagree at a tangency: go earlier
        if chosen is not None or stopped:
            break
    extra = {"increments_tried": list(tried), "step": step, "stopped": stopped}
    stats_kw = search_stats(t0, t_build, tests, rounds, extra)
    why_stopped = stop_reason(stopped, budget, deadline)
    if chosen is None:
        inc_text = (
            f"{incs[0]:g}..{incs[-1]:g} m/s² in steps of {a_step:g}"
            if len(incs) > 1
            else f"{a_step:g} m/s²"
        )
        if stopped:
            msg = (
                f"{branch}: {why_stopped} after increments {', '.join(f'{x:g}' for x in tried)}"
                f" m/s² without a clear start (no proof that none exists)"
            )
            raw = f"stopped: {stopped}"
        else:
            msg = (
                f"{branch}: no start t1 in [{t_min:g}, {S.t_a:.4g}) s on the {step:g} s grid is "
                f"clear for any increment a = {inc_text}, with the speed held at "
                f"{lim_name}={v_lim:g} m/s; the best candidate tested "
                + (
                    f"keeps only {closest + S.R:.1f} m < {S.R:.0f} m"
                    if len(S.targets) == 1
                    else f"misses a target by {-closest:.1f} m"
                )
                + " (no proof that no speed change exists)"
            )
            raw = "no clear start"
        return _no_plan(Status.NOT_FOUND, msg, own_base, SolveStats(raw_status=raw, **stats_kw))
    a, t1, t_stop, traj, verdict = chosen
    acc = sign * a
    v_new = S.V + acc * (t_stop - t1)
    at_limit = abs(v_new - v_lim) <= 1e-9 * max(1.0, v_lim)
    if at_limit:
        v_new = v_lim
    s_goal = float((np.asarray(problem.goal) - S.p0) @ S.u)
    t_goal = S.t0 + _time_at(s_goal, S.V, t1 - S.t0, t_stop - S.t0, acc)
    t_read = S.t_a if sign > 0 else S.t_cross
    man = SpeedChange(
        t0=S.t0,
        hazard=problem.primary.name,
        branch=branch,
        a=a,
        increments=tuple(tried),
        t1=t1,
        t_stop=t_stop,
        v_old=S.V,
        v_new=v_new,
        v_limit=v_lim,
        at_limit=at_limit,
        t_a=S.t_a,
        t_b=S.t_b,
        t2=S.t_a,
        t3=S.t_b,
        t_cross=S.t_cross,
        v_t2=_speed_at(S.t_a, S.V, t1, t_stop, acc),
        v_thesis=_mean_speed(t_read, S.V, t1, t_stop, acc),
        t_read=t_read,
        t_goal=t_goal,
        delay=t_goal - (S.t0 + s_goal / S.V),
        rejected=rejected,
        min_separation_search=float(S.evaluate(np.array([t1]), np.array([t_stop]), acc)[1][0]),
        tests=tests,
        step=step,
    )
    word = "accelerate" if sign > 0 else "decelerate"
    msg = (
        f"{word} at {a:g} m/s² from t1={t1:.4f} s to t_stop={t_stop:.4f} s: "
        f"{S.V:g} -> {v_new:.3f} m/s{f' (held at {lim_name})' if at_limit else ''}, "
        f"{abs(man.delay):.2f} s {'early' if man.delay < 0 else 'late'} at the goal"
    )
    if stopped:
        msg += (
            f"; {why_stopped}: this is the latest clear start and earliest stop found, "
            "not proven the rule's"
        )
    if not verdict.ok:
        msg += (
            "; the exact certificate disagrees with the search near a tangency "
            f"({verdict.shortfall})"
        )
    return Plan(
        status=Status.FEASIBLE if verdict.ok else Status.UNCERTIFIED,
        message=msg,
        trajectory=traj,
        manoeuvre=man,
        certificate=verdict.certificate,
        stats=SolveStats(raw_status="clear", **stats_kw),
    )
