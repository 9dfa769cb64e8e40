"""The one multistart loop of the optimisers: starts, margin inflation, best certified plan.

nlp-heading, nlp-path, scp-path and qp-speed's passing orders all do the same three things:

1. **starts** — solve the same problem from several starts (warm starts from the thesis's
   dog-leg and its mirror image, qp-speed's profile, the nominal path, or one passing order per
   start), ordered by a cheap lower bound of the objective each can reach;
2. **margin inflation** — a sampled problem may lose separation between its samples, so a
   solve whose exact certificate fails is repeated with a larger sampling margin, from its own
   solution, up to a number of rounds;
3. **the best certified plan** — the certified attempt of smallest objective wins; a start
   whose bound is not below it is pruned without a solve. The time budget (a
   :class:`~ptcot_opt.planning.Deadline`) is shared by every start and round.

The planner supplies ``solve(start, margin, previous, deadline) -> Round``; this module owns
the loops and the records (``Attempt.summary()``, which planners put in
``plan.manoeuvre.sides`` and ``plan.stats.extra``). With ``branch``, an attempt may open new
starts (its children), and the loop is a best-first branch and bound (qp-speed's passing
orders). A round may carry no certificate (nothing to certify, or bounded out before its
certificate was worth computing): it is never certified, and it ends the start's rounds.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..certify import Certificate
from ..kinematics import Trajectory
from ..planning import Deadline, Manoeuvre, Plan, SolveStats, Status

__all__ = ["Attempt", "Margin", "Round", "Search", "Start", "search"]

_CLAIMS = (Status.OPTIMAL, Status.LOCALLY_OPTIMAL, Status.FEASIBLE)

Margin = float | tuple[float, ...]
"""A sampling margin (m): one number, or one per hazard (the summary reports the largest)."""


@dataclass(frozen=True, slots=True)
class Start:
    """One start of a multistart search.

    label : a short name (``"thesis"``, ``"mirror"``, ``"qp-speed"``, ``"cold"``, an order).
    guess : the planner's starting data (a trajectory, a side assignment, ...).
    bound : a lower bound of the objective reachable from this start (``-inf`` if none):
        starts are tried in increasing bound, and one whose bound is not below the best
        certified objective is pruned.
    source : where the guess came from, in words.
    last_resort : solved only if no start before it certified a plan (after every other
        start; pruned once one has).
    estimate : a cheap estimate of the objective reachable from it (not a bound; NaN if
        none), for :func:`search`'s ``prune_ratio``.
    """

    label: str
    guess: Any = None
    bound: float = -math.inf
    source: str = ""
    last_resort: bool = False
    estimate: float = math.nan


@dataclass(frozen=True, slots=True)
class Round:
    """The outcome of one solve (one sampling margin) from one start."""

    status: Status  # the backend's verdict through its adapter's status map
    raw_status: str
    trajectory: Trajectory
    certificate: Certificate | None  # None: not certified (no solution, or bounded out)
    objective: float
    iterations: int = 0
    solve_time: float = 0.0
    timed_out: bool = False
    state: Any = None  # the planner's solution data (a warm start for the next round)

    @property
    def claims(self) -> bool:
        """The solver claims a solution (to be certified)."""
        return self.status in _CLAIMS


@dataclass(slots=True)
class Attempt:
    """Every round from one start, summed, with the last round as the result."""

    start: Start
    last: Round
    rounds: int
    margin: Margin
    iterations: int
    solve_time: float
    timed_out: bool

    @property
    def certified(self) -> bool:
        c = self.last.certificate
        return self.last.claims and c is not None and c.ok

    @property
    def objective(self) -> float:
        return self.last.objective

    @property
    def status(self) -> Status:
        return self.last.status

    def plan(
        self,
        status: Status,
        message: str,
        manoeuvre: Manoeuvre,
        certificate: Certificate | None,
        stats: SolveStats,
        method: str,
    ) -> Plan:
        """The plan that flies this attempt's last round (its trajectory and objective)."""
        return Plan(
            status=status,
            message=message,
            trajectory=self.last.trajectory,
            manoeuvre=manoeuvre,
            certificate=certificate,
            objective=self.objective,
            stats=stats,
            method=method,
        )

    def summary(self) -> dict[str, Any]:
        """The record of this start (``plan.manoeuvre.sides``)."""
        c = self.last.certificate
        return {
            "warm_start": self.start.label,
            "source": self.start.source,
            "bound": self.start.bound if math.isfinite(self.start.bound) else None,
            "status": self.last.status.value,
            "raw_status": self.last.raw_status,
            "certified": self.certified,
            "objective": self.last.objective,
            "iterations": self.iterations,
            "solve_time": self.solve_time,
            "rounds": self.rounds,
            "margin": max(self.margin, default=0.0)
            if isinstance(self.margin, tuple)
            else self.margin,
            **({"margins": list(self.margin)} if isinstance(self.margin, tuple) else {}),
            "min_clearance": None if c is None else c.min_clearance,
            "min_separation": None if c is None else c.min_separation,
            "timed_out": self.timed_out,
        }


@dataclass(slots=True)
class Search:
    """The result of :func:`search`."""

    attempts: list[Attempt] = field(default_factory=list)
    pruned: list[Start] = field(default_factory=list)
    untried: list[Start] = field(default_factory=list)

    @property
    def best(self) -> Attempt | None:
        """The certified attempt of smallest objective (the earliest start on a tie)."""
        ok = [a for a in self.attempts if a.certified]
        return min(ok, key=lambda a: a.objective) if ok else None

    @property
    def closest(self) -> Attempt | None:
        """Without a certified attempt, the most useful failure: a solver claim first, then a
        search that stopped, then an error; the smallest objective among them."""
        if not self.attempts:
            return None
        rank = {Status.LOCALLY_OPTIMAL: 0, Status.OPTIMAL: 0, Status.FEASIBLE: 1,
                Status.NOT_FOUND: 2, Status.SOLVER_ERROR: 3}  # fmt: skip
        return min(self.attempts, key=lambda a: (rank.get(a.status, 4), a.objective))

    @property
    def timed_out(self) -> bool:
        return bool(self.untried) or any(a.timed_out for a in self.attempts)

    @property
    def complete(self) -> bool:
        """Every start was either solved to the end or pruned by the bound."""
        return not self.timed_out

    def summaries(self) -> list[dict[str, Any]]:
        return [a.summary() for a in self.attempts]

    def stats(self, **fields: Any) -> SolveStats:
        """The search's :class:`~ptcot_opt.planning.SolveStats`: the solve time, iterations
        and rounds summed over its attempts, with ``fields`` (build and total time, backend,
        raw status, extra)."""
        return SolveStats(
            solve_time=sum(a.solve_time for a in self.attempts),
            iterations=sum(a.iterations for a in self.attempts),
            rounds=sum(a.rounds for a in self.attempts),
            **fields,
        )


def search(
    starts: Sequence[Start],
    solve: Callable[[Start, Any, Round | None, Deadline], Round],
    deadline: Deadline,
    *,
    margin: Margin | Callable[[Start], Margin] = 0.0,
    grow: Callable[[Any, Round], Margin] | None = None,
    max_rounds: int = 1,
    prune: bool = True,
    branch: Callable[[Attempt], Sequence[Start]] | None = None,
    prune_ratio: float | None = None,
    prefetch: Callable[[Start, Margin], None] | None = None,
    max_solved: int | None = None,
) -> Search:
    """Solve from every start (in increasing bound) and keep every attempt.

    For each start, ``solve(start, margin, previous_round, deadline)`` runs with the start's
    initial ``margin`` (a number, or a tuple with one per hazard); while the solver claims a
    solution that the exact certificate rejects (a round without a certificate ends the
    rounds), the margin becomes ``grow(margin, round)`` and the start is solved again from its
    previous round, up to ``max_rounds`` rounds in all. A start is pruned when its bound is
    not below the best certified objective so far (``prune``), when it is a
    ``last_resort`` and a plan is certified, or (``prune_ratio``, a heuristic: an estimate
    is not a bound) when its ``estimate`` exceeds ``prune_ratio`` times the best certified
    objective; it is left untried once the deadline passes. Last-resort starts come after
    all the others.

    ``branch`` makes the search a best-first branch and bound: after each attempt,
    ``branch(attempt)`` returns the starts that it opens (its children, whose bounds should be
    no smaller than the attempt's own); they join the queue of starts, which is always taken in
    increasing bound (ties: first come, first served), and are pruned, tried or left untried
    like the others.

    ``prefetch(start, margin)``, when given, is told the next start in the queue (not a last
    resort) before each start is solved, so that the planner can solve its first round ahead,
    in parallel (:func:`ptcot_opt.solvers.casadi.prefetch`). It changes no decision here: a
    start is still pruned, solved or left untried exactly as without it.

    ``max_solved`` is a work budget: once a plan is certified and that many starts have been
    solved, every start left is pruned (the NLPs' count of refined classes,
    :func:`ptcot_opt.planners.nlp.search.run_search`). None: no such budget.
    """
    out = Search()
    queue = [(st.last_resort, st.bound, i, st) for i, st in enumerate(starts)]
    heapq.heapify(queue)
    seq = len(queue)
    while queue:
        *_, st = heapq.heappop(queue)
        best = out.best
        enough = max_solved is not None and len(out.attempts) >= max_solved
        if best is not None and (
            enough
            or (prune and st.bound >= best.objective)
            or st.last_resort
            or (prune_ratio is not None and st.estimate > prune_ratio * best.objective)
        ):
            out.pruned.append(st)
            continue
        if deadline.expired():
            out.untried.append(st)
            continue
        last = max_solved is not None and len(out.attempts) + 1 >= max_solved
        if (
            prefetch is not None
            and queue
            and not queue[0][-1].last_resort
            and not (last and best is not None)  # the budget ends the search after this one
        ):
            ahead = queue[0][-1]
            prefetch(ahead, margin(ahead) if callable(margin) else margin)
        m = margin(st) if callable(margin) else margin
        rounds, iters, spent = 0, 0, 0.0
        prev: Round | None = None
        while True:
            rounds += 1
            r = solve(st, m, prev, deadline)
            iters += r.iterations
            spent += r.solve_time
            prev = r
            rejected = r.claims and r.certificate is not None and not r.certificate.ok
            if not rejected or rounds >= max_rounds or grow is None:
                break
            if deadline.expired():
                break
            m = grow(m, r)
        rejected = r.claims and r.certificate is not None and not r.certificate.ok
        timed_out = r.timed_out or (rejected and deadline.expired())
        att = Attempt(st, r, rounds, m, iters, spent, timed_out)
        out.attempts.append(att)
        if branch is not None:
            for child in branch(att):
                heapq.heappush(queue, (child.last_resort, child.bound, seq, child))
                seq += 1
    return out
