"""The one replanning engine: the closed loop (``ptcot simulate``, :mod:`ptcot_opt.sim.loop`)
and the BlueSky plugin (:mod:`ptcot_opt.peers.resolver`) are two clocks around it.

A :class:`Policy` declares how aircraft replan; a :class:`Replanner` applies it. Each clock
owns only what is its own:

* the loop owns its cycle, its prediction of the others (state or intent), its exact checks of
  plans and routes against the picture, the resume step and the flight of every aircraft;
* the plugin owns the translation: BlueSky's arrays into situations in a local plane, plans out
  as compass tracks and speeds, and BlueSky's imperfect flight of them (stray, anchor,
  overspeed).

What a replan *is* lives here, written once and flown by both:

1. **When an aircraft may replan** (:meth:`Policy.held`, :class:`Retry`): a new plan is held
   ``hold`` seconds before a changed picture may replace it, and after a search that gave
   nothing to fly the aircraft tries again only ``retry`` seconds later, unless it now must
   avoid an aircraft it did not avoid then.
2. **Who gives way** (:meth:`Policy.gives_way`): ``cooperation="all"``: every aircraft
   resolves every conflict it sees; ``"priority"``: an aircraft gives way only to those with a
   lower index and to those that do not resolve; None: each method's
   :func:`default_cooperation` (priority for the local optimisers).
3. **The margin** (:meth:`Policy.factor`, :meth:`Policy.margin`): BlueSky's resolution factor
   RFACH; planners plan with ``(factor - 1)`` times the pair's separation, every check uses
   the separation itself.
4. **The method chain** (:meth:`Replanner.search`): the aircraft's method, then each
   ``fallback`` method in turn, each with its own default options; a replan of an aircraft
   flying a plan starts from that plan (``warm``: :func:`~ptcot_opt.planning.warm_options`).
5. **What is flown** (:meth:`Replanner.search`): a safe plan (a safe status with an ``ok``
   certificate, which also proves that it starts at the aircraft), or, with ``fly_clearer``,
   an ``uncertified`` plan that clears the situation by more than the plan being flown.
   Anything else keeps the current plan. A :class:`~ptcot_opt.exceptions.PtcotError` that
   :func:`~ptcot_opt.avoid` raises is an attempt with status ``solver-error``; a caller's
   error (:class:`~ptcot_opt.exceptions.FormulationError`,
   :class:`~ptcot_opt.exceptions.BackendNotFound`: options and backends are checked before
   a run) propagates.
6. **The share step** (:func:`share_step`): when an aircraft finds no plan alone, it and its
   partners plan in turn, each for the whole separation against the plans made before it and
   for a share of it towards the others, and a closing check keeps the plans that certify
   together.

Every attempt is an :class:`Attempt` (method, status, message, wall and CPU seconds); the
clocks turn them into their own records (``plans.csv``/``events.csv``, the plugin's log).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Hashable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Generic, Protocol, TypeVar

import numpy as np

from .. import _validation as val
from ..certify import verify
from ..exceptions import BackendNotFound, FormulationError, PtcotError, ScenarioError
from ..kinematics import Trajectory
from ..planning import (
    Limits,
    Plan,
    Status,
    avoid,
    check_options,
    default_resofach,
    get_planner,
    warm_options,
)
from ..situation import Situation

__all__ = [
    "COOPERATION",
    "DEFAULT_FALLBACK",
    "DEFAULT_SHARE",
    "Attempt",
    "Outcome",
    "Picture",
    "Policy",
    "Replanner",
    "Retry",
    "cpu_seconds",
    "default_cooperation",
    "parse_fallback",
    "planning_margin",
    "share_step",
]

COOPERATION = ("all", "priority")

#: The most rounds a plan may be made again against the aircraft it conflicts with.
MAX_ROUNDS = 10

#: The share of a pair's separation an aircraft plans for in the share step
#: (:attr:`Policy.share`): MVP's split.
DEFAULT_SHARE = 0.5

#: The methods tried, in order, when a method's search gives no safe plan and the policy's
#: ``fallback`` is None (``auto``), by method; the others have none.
DEFAULT_FALLBACK: dict[str, tuple[str, ...]] = {
    "nlp-path": ("nlp-heading", "mvp"),
    "scp-path": ("nlp-heading", "mvp"),
}


def default_cooperation(method: str) -> str:
    """Who gives way when ``method``'s aircraft replan in ``ptcot simulate`` unless told:
    ``"priority"`` for the local optimisers (the methods that take a ``guess``: nlp-heading,
    nlp-path, scp-path, as :func:`~ptcot_opt.planning.default_resofach`), ``"all"`` for the
    others and for ``"none"``.

    Measured (``benchmarks/RESULTS.md``, "sim"; random airspace, 100 aircraft at 100 per
    10,000 NM², 600 s, seeds 0 and 1): with every aircraft resolving, both aircraft of a pair
    plan the whole resolution against the other's straight line, each then sees the other
    turn, and they replan in turn every few seconds; nlp-path made 458 and 1,729 plans, 41 and
    97 conflicts (DEP 0.78 and 2.03) and one LoS, at 39 and 29 times MVP's wall time. With the
    lower index keeping its path it made 54 and 123 plans, 30 and 51 conflicts (DEP 0.30 and
    0.59), no LoS, at 6.2 and 6.7 times MVP's wall time. The thesis's rule gained fewer
    conflicts from priority but lost a pair (1 LoS against 0), and MVP is cooperative by
    design (each aircraft of a pair takes half), so they keep ``"all"``."""
    if method == "none":
        return "all"
    return "priority" if "guess" in get_planner(method).options else "all"


def planning_margin(factor: float, separation: float) -> float:
    """BlueSky's RFACH as a margin (m): ``(factor - 1) separation``, never negative."""
    return max(float(factor) - 1.0, 0.0) * float(separation)


def cpu_seconds() -> float:
    """CPU time of this process and its finished children (CasADi compiles its NLPs with a C
    compiler in a child process), user + system."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


@dataclass(frozen=True, slots=True)
class Policy:
    """How aircraft replan (module doc): declared options, checked once (:meth:`checked`).

    method, options : the planner of the aircraft without a method of their own, and its
        options (given to that method only; a fallback gets its defaults).
    fallback : the methods tried in turn when the method's search gives no safe plan; None
        (``auto``) is :data:`DEFAULT_FALLBACK`, ``()`` none. ``ptcot simulate`` uses ``()``
        unless told; the BlueSky plugin ``auto``.
    resofach : the separation factor planned with; None: the larger of the clock's own factor
        (BlueSky's ``RFACH``; 1 in ``ptcot simulate``) and the method's
        :func:`~ptcot_opt.planning.default_resofach`.
    hold : seconds a new plan is kept before a changed picture may replace it.
    retry : seconds before an aircraft whose search gave nothing to fly tries again against
        the same aircraft (or a subset of them).
    warm : a replan of an aircraft flying a plan starts from that plan (a receding horizon).
    intent : aircraft plan against the plans the others fly, not their state lines.
    cooperation : ``"all"``, ``"priority"`` (:meth:`gives_way`) or None: the giving-way
        aircraft's method's :func:`default_cooperation`.
    fly_clearer : an ``uncertified`` plan is flown when it clears more than the current plan.
    share : the share of a pair's separation planned for in the share step; 0: no share step.
    rounds : how many times a plan that the clock's check of the picture finds in conflict
        with aircraft it was not planned against is made again with them (:meth:`Replanner.
        resolve`); such a plan is never flown. 0: the plan is checked against the aircraft it
        was planned against only.
    """

    method: str = "nlp-path"
    options: Mapping[str, Any] = field(default_factory=dict)
    fallback: tuple[str, ...] | None = None
    resofach: float | None = None
    hold: float = 0.0
    retry: float = 5.0
    warm: bool = True
    intent: bool = False
    cooperation: str | None = "all"
    fly_clearer: bool = False
    share: float = 0.0
    rounds: int = 0

    def checked(self) -> Policy:
        """This policy with every field checked (:class:`~ptcot_opt.exceptions.
        FormulationError` or :class:`~ptcot_opt.exceptions.ScenarioError` naming it) and the
        method and fallback names made canonical."""
        if not isinstance(self.method, str) or not self.method:
            raise FormulationError(f"method: expected a method name, got {self.method!r}")
        name = self.method
        if name != "none":
            planner = get_planner(name)
            check_options(planner, self.options)
            name = planner.name
        elif self.options:
            raise FormulationError(f"{sorted(self.options)[0]}: method 'none' takes no options")
        fallback = self.fallback
        if fallback is not None:
            try:
                fallback = tuple(get_planner(m).name for m in fallback)
            except PtcotError as exc:
                raise FormulationError(f"fallback: {exc}") from None
        if self.resofach is not None:
            f = val.positive_float(self.resofach, "resofach")
            if f < 1.0:
                raise ScenarioError(f"resofach: must be >= 1 (a separation factor), got {f:g}")
        val.nonnegative_float(self.hold, "hold")
        val.nonnegative_float(self.retry, "retry")
        for flag in ("warm", "intent", "fly_clearer"):
            if not isinstance(getattr(self, flag), (bool, np.bool_)):
                raise ScenarioError(f"{flag}: expected True or False, got {getattr(self, flag)!r}")
        if self.cooperation is not None and self.cooperation not in COOPERATION:
            raise ScenarioError(
                f"cooperation: expected one of {', '.join(COOPERATION)}, got {self.cooperation!r}"
            )
        if isinstance(self.rounds, bool) or not isinstance(self.rounds, (int, np.integer)):
            raise ScenarioError(f"rounds: expected a whole number, got {self.rounds!r}")
        if not 0 <= self.rounds <= MAX_ROUNDS:
            raise ScenarioError(f"rounds: expected 0 to {MAX_ROUNDS}, got {self.rounds}")
        share = val.nonnegative_float(self.share, "share")
        if share >= 1.0:
            raise ScenarioError(f"share: expected a number in [0, 1), got {share:g}")
        return replace(self, method=name, options=dict(self.options), fallback=fallback)

    # ----------------------------------------------------------------- the rules
    def fallbacks(self, method: str | None = None) -> tuple[str, ...]:
        """The methods tried after ``method`` (default: the policy's), without it."""
        m = self.method if method is None else method
        chain = DEFAULT_FALLBACK.get(m, ()) if self.fallback is None else self.fallback
        return tuple(x for x in chain if x != m)

    def chain(self, method: str | None = None) -> tuple[str, ...]:
        """``method`` (default: the policy's) and its fallbacks, in the order they are tried."""
        m = self.method if method is None else method
        return (m, *self.fallbacks(m))

    def options_for(self, method: str) -> dict[str, Any]:
        """The options ``method`` plans with: the policy's for its own method, else none."""
        return dict(self.options) if method == self.method else {}

    def factor(self, method: str | None = None, base: float = 1.0) -> float:
        """The separation factor ``method`` (default: the policy's) plans with, under the
        clock's own factor ``base`` (BlueSky's RFACH; 1 in ``ptcot simulate``)."""
        if self.resofach is not None:
            return float(self.resofach)
        return max(float(base), default_resofach(self.method if method is None else method))

    def margin(self, separation: float, method: str | None = None, base: float = 1.0) -> float:
        """The planning margin (m) for a pair of this ``separation`` (m):
        :func:`planning_margin` of the method's :meth:`factor`."""
        return planning_margin(self.factor(method, base), separation)

    def held(self, t_plan: float, t: float) -> bool:
        """Whether a plan adopted at ``t_plan`` is still held at ``t`` (``hold``)."""
        return t < t_plan + self.hold

    def cooperation_for(self, method: str | None = None) -> str:
        """The cooperation rule of an aircraft flying ``method`` (default: the policy's)."""
        if self.cooperation is not None:
            return self.cooperation
        return default_cooperation(self.method if method is None else method)

    def gives_way(self, i: int, j: int, j_resolves: bool = True, method: str | None = None) -> bool:
        """Whether aircraft ``i`` (which resolves, with ``method``: default the policy's)
        must avoid aircraft ``j``."""
        if j == i:
            return False
        if self.cooperation_for(method) == "all":
            return True
        return j < i or not j_resolves


K = TypeVar("K", bound=Hashable)
K_in = TypeVar("K_in", bound=Hashable, contravariant=True)


class Retry(Generic[K]):
    """The retry rule (module doc, 1): after a search that gave nothing to fly against
    ``attempt``, the aircraft tries again only ``retry`` seconds later, or at once when it now
    must avoid an aircraft that ``attempt`` did not hold."""

    __slots__ = ("_failed", "retry")

    def __init__(self, retry: float) -> None:
        self.retry = float(retry)
        self._failed: dict[Hashable, tuple[float, frozenset[Any]]] = {}

    def may_try(self, key: K, t: float, attempt: frozenset[Any]) -> bool:
        last = self._failed.get(key)
        return last is None or t >= last[0] or not attempt <= last[1]

    def failed(self, key: K, t: float, attempt: frozenset[Any]) -> None:
        self._failed[key] = (t + self.retry, frozenset(attempt))

    def clear(self, key: K) -> None:
        self._failed.pop(key, None)

    def __contains__(self, key: object) -> bool:
        """Whether ``key`` has a failed search on record (cleared by a flown plan)."""
        return key in self._failed

    def __len__(self) -> int:
        return len(self._failed)

    def reset(self) -> None:
        self._failed.clear()


@dataclass(frozen=True, slots=True)
class Attempt:
    """One call to :func:`~ptcot_opt.avoid` in a search: the method, the plan (None when
    ``avoid`` raised), its status and message (the engine's notes appended), whether it is
    flown, its wall and CPU seconds, the aircraft it was planned against (as the clock names
    them; empty when the clock does not say) and those the clock's check of the picture found
    its plan in conflict with (:meth:`Replanner.search`'s ``check``)."""

    method: str
    status: str
    message: str
    adopted: bool
    wall_s: float
    cpu_s: float
    plan: Plan | None = None
    against: frozenset[Any] = frozenset()
    conflicts: frozenset[Any] = frozenset()


@dataclass(frozen=True, slots=True)
class Outcome:
    """A search: every attempt in order; the last is the flown one when there is one."""

    attempts: tuple[Attempt, ...] = ()

    @property
    def conflicts(self) -> frozenset[Any]:
        """The aircraft the last attempt's plan conflicts with beyond those it was planned
        against (the clock's check): why a safe plan was not flown."""
        return self.attempts[-1].conflicts if self.attempts else frozenset()

    @property
    def flown(self) -> Attempt | None:
        """The attempt whose plan is flown, or None."""
        if self.attempts and self.attempts[-1].adopted:
            return self.attempts[-1]
        return None

    @property
    def plan(self) -> Plan | None:
        a = self.flown
        return None if a is None else a.plan


class Picture(Protocol[K_in]):
    """What a clock shows the engine at one update (:meth:`Replanner.step`): the traffic at
    time ``t`` and the clock's own checks. The loop's and the plugin's pictures implement it;
    the engine decides the order of the rules and when an aircraft may plan."""

    @property
    def t(self) -> float: ...

    def release(self, key: K_in) -> bool:
        """The clock releases ``key`` from resolution at this update (the loop's resume to its
        route, BlueSky's RESOOFF); true: nothing more for it now."""
        ...

    def t_plan(self, key: K_in) -> float | None:
        """When the plan ``key`` flies was adopted; None when it flies none."""
        ...

    def reason(self, key: K_in, held: bool) -> str:
        """Why ``key`` must plan now ("" if not). ``held``: its plan is within the policy's
        hold, so a changed picture alone does not replace it."""
        ...

    def attempt(self, key: K_in) -> frozenset[Any]:
        """Whom ``key`` must avoid now (what the retry rule remembers of a failed search)."""
        ...

    def replan(self, key: K_in, reason: str) -> bool:
        """Plan for ``key`` (the clock builds its situations and calls
        :meth:`Replanner.search`) and fly what is flown; true when a plan is flown."""
        ...

    def stopped(self) -> bool:
        """True when no search may start (a run's wall limit)."""
        ...


class Replanner:
    """Applies a :class:`Policy` (module doc). ``retry`` is the retry rule's memory;
    ``wall_s`` and ``cpu_s`` total the planning time."""

    def __init__(self, policy: Policy) -> None:
        self.policy = policy
        self.retry: Retry[Any] = Retry(policy.retry)
        self.wall_s = 0.0
        self.cpu_s = 0.0

    def reset(self) -> None:
        self.retry = Retry(self.policy.retry)
        self.wall_s = 0.0
        self.cpu_s = 0.0

    def with_policy(self, policy: Policy) -> Replanner:
        """A replanner of ``policy`` that keeps this one's retry memory and time totals (a
        setting changed during a run: ``PTCOT SET``); the failures on record wait the new
        ``retry``."""
        new = Replanner(policy)
        new.wall_s, new.cpu_s = self.wall_s, self.cpu_s
        for key, (t_retry, attempt) in self.retry._failed.items():
            new.retry._failed[key] = (t_retry - self.retry.retry + policy.retry, attempt)
        return new

    def step(self, picture: Picture[K], keys: Iterable[K]) -> None:
        """One update of the aircraft ``keys``, in that order, each seeing the plans adopted
        before it (module doc). For each: the clock may release it; otherwise, when the clock
        gives a reason to plan (its plan within ``hold`` is protected from a changed picture,
        as the clock defines it), it plans unless the retry rule makes it wait or the clock
        has stopped; a flown plan clears its retry memory, a failure records it."""
        t = picture.t
        for key in keys:
            if picture.release(key):
                continue
            t_plan = picture.t_plan(key)
            held = t_plan is not None and self.policy.held(t_plan, t)
            reason = picture.reason(key, held)
            if not reason:
                continue
            attempt = picture.attempt(key)
            if not self.retry.may_try(key, t, attempt) or picture.stopped():
                continue
            if picture.replan(key, reason):
                self.retry.clear(key)
            else:
                self.retry.failed(key, t, attempt)

    def search(
        self,
        situation: Callable[[str], tuple[Situation, Limits | None]],
        *,
        method: str | None = None,
        methods: Sequence[str] | None = None,
        warm: Trajectory | None = None,
        current: Trajectory | None = None,
        complete: Callable[[str, dict[str, Any]], dict[str, Any]] | None = None,
        annotate: Callable[[str, Plan], str] | None = None,
        stop: Callable[[], bool] | None = None,
        check: Callable[[Plan], frozenset[Any]] | None = None,
        against: frozenset[Any] = frozenset(),
    ) -> Outcome:
        """The method chain (module doc, 4-5) for one aircraft: the attempts until the first
        plan that is flown.

        situation : ``method -> (situation, limits)``, what that method plans (``limits``
            None: the situation's own).
        method, methods : the aircraft's method (default: the policy's), whose
            :meth:`Policy.chain` is tried; or the methods to try, in order.
        warm : the plan being flown, from now on, in the situation's frame: the warm start
            (with :attr:`Policy.warm`). None: a cold search.
        current : the plan being flown, from now on, for :attr:`Policy.fly_clearer`.
        complete : ``(method, options) -> options``, the clock's additions (e.g. what makes a
            plan flyable by BlueSky).
        annotate : ``(method, plan) -> text`` appended to the attempt's message.
        stop : true when no further method may be started (a run's wall limit).
        check : the clock's exact check of a plan that would be flown against the rest of the
            picture: the aircraft (outside ``against``) it conflicts with. A plan in conflict
            is not flown, and the search ends there (the situation lacks those aircraft: a
            fallback against it would not do better; :meth:`resolve` plans again with them).
        against : the aircraft the situation holds (recorded in the attempts).
        """
        pol = self.policy
        chain = tuple(pol.chain(method) if methods is None else methods)
        attempts: list[Attempt] = []
        for k, m in enumerate(chain):
            if k and stop is not None and stop():
                break
            sit, limits = situation(m)
            opts = pol.options_for(m)
            if complete is not None:
                opts = complete(m, opts)
            if warm is not None and pol.warm:
                opts = warm_options(m, opts, warm)
            w0, c0 = time.perf_counter(), cpu_seconds()
            plan: Plan | None = None
            try:
                plan = avoid(sit, m, limits=limits, **opts)
            except (FormulationError, BackendNotFound):
                raise  # the caller's options or backend: checked before a run
            except PtcotError as exc:  # e.g. a situation the method refuses
                status = str(Status.SOLVER_ERROR)
                message = f"avoid() raised {type(exc).__name__}: {exc}"
            else:
                status, message = str(plan.status), plan.message
                if annotate is not None:
                    message += annotate(m, plan)
            wall, cpu = time.perf_counter() - w0, cpu_seconds() - c0
            self.wall_s += wall
            self.cpu_s += cpu
            adopt = False
            new: frozenset[Any] = frozenset()
            if plan is not None:
                adopt, note = self._flown(plan, sit, current)
                message += note
            if adopt and check is not None and plan is not None:
                new = frozenset(check(plan)) - against
                if new:
                    adopt = False
                    names = ", ".join(str(x) for x in sorted(new, key=str))
                    message += f"; not flown: it conflicts with {names} within the look-ahead"
            if adopt and k:
                message += f" (fallback after {', '.join(chain[:k])})"
            attempts.append(Attempt(m, status, message, adopt, wall, cpu, plan, against, new))
            if adopt or new:
                break
        return Outcome(tuple(attempts))

    def resolve(
        self,
        against: frozenset[Any],
        situation: Callable[[frozenset[Any]], Callable[[str], tuple[Situation, Limits | None]]],
        *,
        check: Callable[[Plan], frozenset[Any]] | None = None,
        record: Callable[[Attempt], None] | None = None,
        **search: Any,
    ) -> Outcome:
        """:meth:`search` against ``against`` (``situation(against)`` is the search's
        ``situation``), closed over the picture (module doc, 5): a plan that ``check`` finds in
        conflict with other aircraft is not flown, those aircraft join ``against`` and the
        search runs again, at most :attr:`Policy.rounds` more times. The attempts of every
        round, in order; ``record`` is called with each round's attempts as they are made (so
        that a clock keeps them if building a later round's situation raises)."""
        attempts: list[Attempt] = []
        for k in range(self.policy.rounds + 1):
            out = self.search(situation(against), check=check, against=against, **search)
            attempts += out.attempts
            if record is not None:
                for a in out.attempts:
                    record(a)
            if out.flown is not None or not out.conflicts or k == self.policy.rounds:
                break
            against = against | out.conflicts
        return Outcome(tuple(attempts))

    def _flown(self, plan: Plan, sit: Situation, current: Trajectory | None) -> tuple[bool, str]:
        """Whether ``plan`` is flown (module doc, 5), and a note for its message. (A plan that
        does not start at the aircraft never gets here: its certificate refuses it.)"""
        if plan.safe:
            return True, ""
        if (
            self.policy.fly_clearer
            and plan.status is Status.UNCERTIFIED
            and plan.certificate is not None
            and current is not None
            and plan.certificate.min_clearance > verify(current, sit).min_clearance
        ):
            return True, "; flown: it clears more than the current plan"
        return False, ""


def parse_fallback(value: Any) -> tuple[str, ...] | None:
    """A fallback chain as written (``PTCOT SET fallback=...``, ``ptcot simulate
    --fallback``): method names joined by ``+`` or ``,`` (or a sequence of them); ``auto``
    (or None) is None, ``none`` is ``()``. The names are checked by :meth:`Policy.checked`."""
    if value is None:
        return None
    if isinstance(value, (list, tuple)):
        names = [str(m).strip().lower() for m in value]
    else:
        text = str(value).strip().lower()
        if text == "auto":
            return None
        names = [m.strip() for m in text.replace("+", ",").split(",")]
    names = [m for m in names if m]
    if names in ([], ["none"]):
        return ()
    if "none" in names:
        raise FormulationError(f"fallback: 'none' cannot be combined with methods, got {value!r}")
    return tuple(names)


class Certified(Protocol):
    """What the share step's closing check needs of a certificate."""

    @property
    def ok(self) -> bool: ...


M = TypeVar("M")
C = TypeVar("C", bound=Certified)


def share_step(
    group: Sequence[int],
    methods: Sequence[str],
    plan: Callable[[int, Sequence[int], str], M | None],
    certify: Callable[[int, M], C],
    drop: Callable[[int, M, C], None],
    *,
    stop: Callable[[], bool] | None = None,
) -> tuple[dict[int, tuple[M, C]], bool]:
    """The share step's order (module doc, 6) for ``group`` (the aircraft that found no plan
    first, then its partners).

    The members plan in **passes**, one per method of ``methods``: a pass goes on from the
    first member without a plan until a member finds none with that method, and the next
    method's pass starts from that member, so the work is one failing search per method plus
    one search per member. ``plan(member, later_members, method)`` makes a member's plan (for
    the whole separation against the plans before it, a share towards ``later_members``) or
    None; the clock stores it, so that the later members plan against it.

    Then the closing check: ``certify(member, plan)`` (a certificate with ``ok``) tests each
    plan made against the final plans at the whole separation; each failing one is handed to
    ``drop`` (the clock removes it, restoring what it replaced) and the rest are checked again,
    until all that remain pass. Returns them with their certificates, and whether any plan was
    dropped (the others then planned against a plan since dropped).
    """
    made: dict[int, M] = {}
    k = 0
    for method in methods:
        while k < len(group) and not (stop is not None and stop()):
            found = plan(group[k], group[k + 1 :], method)
            if found is None:
                break  # this member tries the next method
            made[group[k]] = found
            k += 1
        if k == len(group) or (stop is not None and stop()):
            break
    certs: dict[int, C] = {}
    dropped = False
    while made:
        certs = {j: certify(j, p) for j, p in made.items()}
        lost = [j for j, c in certs.items() if not c.ok]
        if not lost:
            break
        dropped = True
        for j in lost:
            drop(j, made.pop(j), certs[j])
    return {j: (p, certs[j]) for j, p in made.items()}, dropped
