"""The passing-order search: one side (before or after) per overlap window, one convex QP per
order, searched with the shared multistart loop (:mod:`ptcot_opt.planners.multistart`).

Each order is a :class:`~ptcot_opt.planners.multistart.Start` whose bound is a cheap lower
bound of its objective (:func:`lower_bound`); orders are tried in increasing bound, and one
whose bound is not below a certified plan's value is pruned. An order whose rows the sampled
envelope cannot reach (:func:`~ptcot_opt.planners.qp_speed.proof.diagnose`) is proven
infeasible for the sampled problem and is not solved. The planner supplies the attempt (one
order solved and certified, :class:`OrderAttempt`); ``formulations/qp-speed.md`` §9 states the
search.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ...certify import Certificate
from ...kinematics import Trajectory
from ...planning import Deadline, Status
from ..multistart import Round, Start, search
from .problem import AFTER, BEFORE, ORDER_NAME, FloatArray, Rows, SpeedProblem, problem_rows
from .proof import diagnose

__all__ = [
    "Order",
    "OrderAttempt",
    "OrderSearch",
    "enumerate_orders",
    "lower_bound",
    "order_rows",
    "search_orders",
]


@dataclass(frozen=True, slots=True)
class Order:
    """A passing order: one side per window (``BEFORE``, ``AFTER``), its separation rows, a
    lower bound of its objective and, if the sampled envelope rules it out, why."""

    orders: tuple[int, ...]  # per window
    rows: Rows
    lower_bound: float
    reason: str = ""

    @property
    def name(self) -> str:
        return ",".join(ORDER_NAME.get(o, "?") for o in self.orders) or "(none)"


@dataclass(slots=True)
class OrderAttempt:
    """One order solved and certified (with its re-sampling rounds)."""

    order: Order
    status: Status = Status.SOLVER_ERROR
    raw_status: str = ""
    value: float = math.inf
    cost: float = math.inf
    rounds: int = 0
    iterations: int = 0
    certified: bool = False
    trajectory: Trajectory | None = None
    alpha: FloatArray | None = None
    note: str = ""
    build_time: float = 0.0
    solve_time: float = 0.0
    check_time: float = 0.0
    certificate: Certificate | None = None  # the exact check of ``trajectory``
    added: int = 0
    first_value: float = math.inf  # the sampled optimum before any re-sampling
    proven_infeasible: bool = False  # the order's rows are infeasible (a checked certificate)
    timed_out: bool = False

    @property
    def resolved(self) -> bool:
        """Certified, proven infeasible, or bounded out by a certified plan's value (with its
        own solve ``Solved``, so its value is a true sampled optimum)."""
        bounded = self.note.startswith("bound") and self.status is Status.OPTIMAL
        return self.certified or self.proven_infeasible or bounded


@dataclass(slots=True)
class OrderSearch:
    """The outcome of one sampled problem: its orders' attempts and how each was settled."""

    prob: SpeedProblem
    t_prob: float = 0.0
    attempts: list[OrderAttempt] = field(default_factory=list)
    infeasible: list[str] = field(default_factory=list)
    pruned: list[str] = field(default_factory=list)
    untried: list[str] = field(default_factory=list)
    best: OrderAttempt | None = None


def order_rows(prob: SpeedProblem, orders: Sequence[int]) -> Rows:
    """The separation rows of ``orders`` (one side per window; 0: the window is left out).

    A window that holds no sample (shorter than the sample spacing) gets one row at its
    middle.
    """
    rows = problem_rows(prob, prob.order_sides(orders)) if prob.row_k.size else Rows.empty()
    sampled = set(prob.row_window.tolist())
    for w, (lo, hi) in enumerate(prob.windows):  # a window between two samples: one row
        if hi <= prob.t_r or w in sampled or orders[w] == 0:
            continue
        tau = np.array([0.5 * (max(lo, prob.t_r) + hi)])
        slo, shi, cuts = prob.chord(tau)
        if cuts[0]:
            k = min(int((tau[0] - prob.t_r) // prob.h), prob.N - 1)
            d = (tau[0] - prob.t[k]) / prob.h
            bound = (shi if orders[w] == BEFORE else slo)[0] - prob.s_nom_at(tau[0])
            rows = rows + Rows(
                np.array([k]), np.array([d]), np.array([orders[w]]), np.array([bound]), tau
            )
    return rows


def lower_bound(prob: SpeedProblem, rows: Rows, objective: str) -> float:
    """A lower bound of the objective of any profile that satisfies ``rows``.

    Cauchy-Schwarz: ``|s(t) - s_nom(t)| <= sqrt((t - t_r) ∫ e²)``, so a row asking for a shift
    ``Δ`` by ``t`` costs at least ``Δ² / ((t - t_r) V² T)``; for ``min-peak`` the peak is at
    least ``Δ / (t - t_r)``.
    """
    if not len(rows):
        return 0.0
    need = np.maximum(rows.bound * rows.side, 0.0)
    dur = np.maximum(rows.tau - prob.t_r, 1e-12)
    if objective == "min-peak":
        return float(np.max(need / dur))
    return float(np.max(need * need / dur)) / (prob.V**2 * prob.T)


def enumerate_orders(prob: SpeedProblem, objective: str) -> list[Order]:
    """Every order consistent with the nominal flight before t_r, with its lower bound and,
    where the sampled envelope misses a row, the reason it is infeasible."""
    free = [w for w in range(len(prob.windows)) if prob.forced[w] == 0]
    out: list[Order] = []
    for combo in itertools.product((BEFORE, AFTER), repeat=len(free)):
        orders = list(prob.forced)
        for w, o in zip(free, combo, strict=True):
            orders[w] = o
        rows = order_rows(prob, orders)
        reasons = [r for r in (diagnose(prob, rows, s) for s in (BEFORE, AFTER)) if r]
        lb = lower_bound(prob, rows, objective)
        out.append(Order(tuple(orders), rows, lb, "; ".join(reasons)))
    return out


Attempter = Callable[[Order, float, Deadline], OrderAttempt]
"""``attempt(order, incumbent, deadline)``: solve and certify one order; ``incumbent`` is the
best certified value so far (an order whose sampled optimum is not below it need not be
certified)."""


def search_orders(
    prob: SpeedProblem,
    objective: str,
    attempt: Attempter,
    deadline: Deadline,
    *,
    prune: bool = True,
    nominal: Trajectory,
) -> OrderSearch:
    """Solve and certify the passing orders of ``prob``, best lower bound first.

    Orders ruled out by the sampled envelope are recorded as infeasible and not solved; the
    others are the starts of the multistart loop, pruned by bound when ``prune``. ``nominal``
    is the trajectory a round without a solution reports.
    """
    out = OrderSearch(prob=prob)
    candidates = sorted(enumerate_orders(prob, objective), key=lambda o: o.lower_bound)
    starts = []
    for cand in candidates:
        if cand.reason:  # the envelope of the sampled problem misses a row: proven
            out.infeasible.append(cand.reason)
            continue
        starts.append(Start(cand.name, cand, cand.lower_bound, "passing order"))

    def solve(start: Start, margin: float, prev: Round | None, dl: Deadline) -> Round:
        inc = out.best.value if out.best is not None else math.inf
        att = attempt(start.guess, inc if prune else math.inf, dl)
        out.attempts.append(att)
        if att.proven_infeasible:
            out.infeasible.append(f"{start.label}: infeasible ({att.note})")
        if att.certified and (out.best is None or att.value < out.best.value):
            out.best = att
        return Round(
            status=att.status,
            raw_status=att.raw_status,
            trajectory=att.trajectory if att.trajectory is not None else nominal,
            certificate=att.certificate if att.trajectory is not None else None,
            objective=att.value,
            iterations=att.iterations,
            solve_time=att.solve_time,
            timed_out=att.timed_out,
            state=att,
        )

    found = search(starts, solve, deadline, prune=prune)
    out.pruned = [s.label for s in found.pruned]
    out.untried = [s.label for s in found.untried]
    return out
