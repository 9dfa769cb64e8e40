"""The passing-order search: one side (before or after) per overlap window, one convex QP per
order, found exactly by branch and bound on the shared multistart loop
(:mod:`ptcot_opt.planners.multistart`).

A node of the tree decides the side of some windows and leaves the others open. Its
**relaxation** is the QP with the decided windows' rows (and every zone's row) and the open
windows dropped: its optimum is a lower bound of every order below it, and a node is pruned
when that bound is not below a certified plan's value. Before any QP is solved, the
**along-track interval reasoning** (:class:`Analysis`) settles what the limits alone decide:

* a side whose rows the fastest (slowest) reachable profile misses is impossible
  (:func:`~ptcot_opt.planners.qp_speed.proof.diagnose`), so the window takes the other side;
* a side that every reachable profile satisfies is implied: the window needs no decision
  and no rows;
* two sides of two windows (or a side and a zone) are incompatible when no admissible profile
  can be at or past ``s_hi`` of one and at or behind ``s_lo`` of the other, in either time
  order (:func:`~ptcot_opt.planners.along_track.ramp_distance` bounds the distance flown in
  between); a node that decides both is ruled out without a solve.

A node whose relaxed profile happens to keep one side of every open window (at the samples)
is an order already: that order is certified at once (its optimum is the relaxation's), and
the node is settled if it certifies at its first round. Otherwise the search branches on the
open window that the relaxed profile violates most. The planner supplies the solves
(:class:`Solver`); ``formulations/qp-speed.md`` §9 states the search.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ...certify import Certificate
from ...kinematics import Trajectory
from ...planning import Deadline, Status
from ..along_track import ramp_distance, reach_speeds
from ..multistart import Attempt, Round, Start, search
from .problem import (
    AFTER,
    BEFORE,
    ORDER_NAME,
    FloatArray,
    Rows,
    SpeedProblem,
    grid_profile,
    problem_rows,
)
from .proof import at_rows, diagnose, envelope

__all__ = [
    "Analysis",
    "Node",
    "Order",
    "OrderAttempt",
    "OrderSearch",
    "Relaxed",
    "analyse",
    "branch_and_bound",
    "enumerate_orders",
    "flat_search",
    "lower_bound",
    "order_rows",
]

PAIR_ROWS = 32
"""Rows per window used by the pairwise interval test (evenly spaced; any subset is valid)."""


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
class Relaxed:
    """One solve of a set of rows (both stages for ``min-peak``), not certified."""

    status: Status = Status.SOLVER_ERROR
    raw_status: str = ""
    verified: bool = False  # an infeasibility verdict whose Farkas certificate checks
    timed_out: bool = False
    iterations: int = 0
    build_time: float = 0.0
    solve_time: float = 0.0
    qps: int = 0
    trajectory: Trajectory | None = None
    alpha: FloatArray | None = None  # the trajectory's acceleration deviation per step
    cost: float = math.inf
    value: float = math.inf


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
    qps: int = 0

    def round(self, nominal: Trajectory, state: Any) -> Round:
        """This attempt as a round of the multistart loop (the nominal path when the order
        produced no trajectory)."""
        return Round(
            status=self.status,
            raw_status=self.raw_status,
            trajectory=self.trajectory if self.trajectory is not None else nominal,
            certificate=self.certificate if self.trajectory is not None else None,
            objective=self.value,
            iterations=self.iterations,
            solve_time=self.solve_time,
            timed_out=self.timed_out,
            state=state,
        )

    @property
    def resolved(self) -> bool:
        """Certified, proven infeasible, or bounded out by a certified plan's value (with its
        own solve ``Solved``, so its value is a true sampled optimum)."""
        bounded = self.note.startswith("bound") and self.status is Status.OPTIMAL
        return self.certified or self.proven_infeasible or bounded


class Solver(Protocol):
    """What the search needs from the planner."""

    def relax(self, rows: Rows, deadline: Deadline) -> Relaxed:
        """Solve ``rows`` (no certification)."""
        ...

    def attempt(
        self, order: Order, incumbent: float, deadline: Deadline, first: Relaxed | None
    ) -> OrderAttempt:
        """Solve and certify ``order`` (``first``: its first round, already solved)."""
        ...


@dataclass(frozen=True, slots=True)
class Node:
    """A node of the tree: ``sides`` per window (0: open), its rows and lower bound."""

    sides: tuple[int, ...]
    rows: Rows
    bound: float
    relaxed: Relaxed | None = None  # the parent's relaxation, when it satisfies these rows

    @property
    def full(self) -> bool:
        return all(self.sides)

    @property
    def name(self) -> str:
        return ",".join(ORDER_NAME.get(o, "?") for o in self.sides) or "(none)"


@dataclass(slots=True)
class OrderSearch:
    """The outcome of one sampled problem: its orders' attempts and how each was settled.

    ``attempts`` holds the orders solved and certified; ``nodes`` counts the nodes of the tree
    whose relaxation was solved or reused, ``qps`` the QPs solved; ``ruled_out`` the nodes
    that the interval reasoning excluded before any solve; ``free`` the windows left to
    decide after it (``2**free`` orders); ``bound`` the final lower bound of the optimum
    (the best value when the search is exhaustive); ``unresolved`` what keeps it from being
    exhaustive.
    """

    prob: SpeedProblem
    t_prob: float = 0.0
    attempts: list[OrderAttempt] = field(default_factory=list)
    infeasible: list[str] = field(default_factory=list)
    pruned: list[str] = field(default_factory=list)
    untried: list[str] = field(default_factory=list)
    ruled_out: list[str] = field(default_factory=list)
    unresolved: list[str] = field(default_factory=list)
    best: OrderAttempt | None = None
    nodes: int = 0
    qps: int = 0
    free: int = 0
    implied: int = 0
    bound: float = math.inf
    records: list[dict[str, Any]] = field(default_factory=list)

    @property
    def exhaustive(self) -> bool:
        return not self.unresolved and not self.untried

    def add(self, att: OrderAttempt, label: str) -> None:
        """Record an order's attempt (``label`` names it): its QPs, a proof of infeasibility,
        a better certified plan, or what left it unresolved."""
        self.attempts.append(att)
        self.qps += att.qps
        if att.proven_infeasible:
            self.infeasible.append(f"{label}: infeasible ({att.note})")
        if att.certified and (self.best is None or att.value < self.best.value):
            self.best = att
        if not att.resolved:
            self.unresolved.append(f"{label} ({att.note or att.raw_status})")

    def summary(self) -> dict[str, Any]:
        return {
            "method": "branch and bound",
            "windows": len(self.prob.windows),
            "free": self.free,
            "implied": self.implied,
            "orders": 2**self.free,
            "explored": self.nodes,
            "orders_certified": len(self.attempts),
            "qps": self.qps,
            "pruned": len(self.pruned),
            "ruled_out": len(self.ruled_out),
            "untried": len(self.untried),
            "bound": self.bound,
            "exhaustive": self.exhaustive,
            "unresolved": list(self.unresolved),
            "nodes": list(self.records),
        }


# --------------------------------------------------------------------------- rows
def order_rows(prob: SpeedProblem, orders: Sequence[int], zones: bool = True) -> Rows:
    """The separation rows of ``orders`` (one side per window; 0: the window is left out),
    and with ``zones`` every zone's row.

    A window that holds no sample (shorter than the sample spacing) gets one row at its
    middle.
    """
    rows = problem_rows(prob, prob.order_sides(orders)) if prob.row_k.size else Rows.empty()
    sampled = set(prob.row_window.tolist())
    for w, (lo, hi) in enumerate(prob.windows):  # a window between two samples: one row
        if hi <= prob.t_r or w in sampled or orders[w] == 0:
            continue
        tau = np.array([0.5 * (max(lo, prob.t_r) + hi)])
        slo, shi, cuts = prob.window_chord(tau, w)
        if cuts[0]:
            k = min(int((tau[0] - prob.t_r) // prob.h), prob.N - 1)
            d = (tau[0] - prob.t[k]) / prob.h
            bound = (shi if orders[w] == BEFORE else slo)[0] - prob.s_nom_at(tau[0])
            rows = rows + Rows(
                np.array([k]), np.array([d]), np.array([orders[w]]), np.array([bound]), tau
            )
    if zones and len(prob.zone_rows):
        rows = rows + prob.zone_rows
    return rows


def window_rows(prob: SpeedProblem, w: int, side: int) -> Rows:
    """The rows of window ``w`` alone on ``side``."""
    sides = [0] * len(prob.windows)
    sides[w] = side
    return order_rows(prob, sides, zones=False)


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
    where the sampled envelope misses a row, the reason it is infeasible (the flat
    enumeration of ``prune=False``)."""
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


# --------------------------------------------------------------------------- interval reasoning
@dataclass(slots=True)
class Analysis:
    """What the limits alone decide about the windows (see the module docstring).

    ``fixed[w]`` is the side the window must take (forced by the nominal flight before
    ``t_r``, the only reachable side, or implied), 0 if it is left to the search;
    ``implied[w]`` marks a side that every reachable profile keeps (no rows needed);
    ``reasons`` proves the sampled problem infeasible when not empty; ``notes`` lists the
    sides ruled out; ``clash[(w1, s1)]`` the ``(w2, s2)`` incompatible with it.
    """

    fixed: list[int]
    implied: list[bool]
    reasons: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    clash: dict[tuple[int, int], set[tuple[int, int]]] = field(default_factory=dict)

    def row_sides(self, sides: Sequence[int]) -> list[int]:
        """``sides`` with the implied windows left out (they need no rows)."""
        return [0 if imp else s for s, imp in zip(sides, self.implied, strict=True)]

    def compatible(self, sides: Sequence[int], w: int, side: int) -> tuple[int, int] | None:
        """A decided ``(window, side)`` that clashes with ``side`` for ``w``, or None."""
        for other in self.clash.get((w, side), ()):
            if other[0] < 0 or sides[other[0]] == other[1]:  # a zone's stop always holds
                return other
        return None


def _label(prob: SpeedProblem, w: int) -> str:
    """``T1 (window 2)`` in a situation with several windows, ``""`` with one."""
    if len(prob.windows) == 1 and not prob.zones:
        return ""
    x = prob.intruders[prob.window_hazard[w]]
    own = prob.windows_of(prob.window_hazard[w])
    return x.name if len(own) == 1 else f"{x.name} (window {own.index(w) + 1})"


def _subsample(rows: Rows, m: int) -> Rows:
    if len(rows) <= m:
        return rows
    j = np.unique(np.linspace(0, len(rows) - 1, m).round().astype(np.int64))
    return Rows(rows.k[j], rows.d[j], rows.side[j], rows.bound[j], rows.tau[j])


def analyse(prob: SpeedProblem, tol: float | None = None) -> Analysis:
    """The interval reasoning on ``prob``'s rows (exact bounds of the reachable set).

    Fastest and slowest profiles (:func:`~ptcot_opt.planners.qp_speed.proof.envelope`) bound
    every admissible profile pointwise; between two times ``τ1 < τ2`` a profile flies at least
    ``ramp_distance(τ2 - τ1, v_low(τ1), a_max, v_min)`` and at most
    ``ramp_distance(τ2 - τ1, v_high(τ1), a_max, v_max)``, where ``v_low``, ``v_high`` are the
    lowest and highest speeds reachable at ``τ1``
    (:func:`~ptcot_opt.planners.along_track.reach_speeds`). A margin ``tol`` (default
    ``1e-6 (1 + radius)``) keeps rounding from counting as a proof.
    """
    n = len(prob.windows)
    tol = 1e-6 * (1.0 + prob.radius) if tol is None else tol
    fixed = [int(f) for f in prob.forced]
    implied = [False] * n
    out = Analysis(fixed, implied)
    fast = envelope(prob, BEFORE, v_cap=prob.v_hi, a_cap=prob.a_max)
    slow = envelope(prob, AFTER, v_cap=prob.v_lo, a_cap=prob.a_max)
    per: dict[tuple[int, int], Rows] = {}
    for w in range(n):
        if prob.windows[w][1] <= prob.t_r:
            continue  # over before any change: the nominal flight decided it (forced)
        for side in (BEFORE, AFTER):
            per[(w, side)] = window_rows(prob, w, side)
    for w in range(n):
        rb, ra = per.get((w, BEFORE)), per.get((w, AFTER))
        if rb is None or ra is None:
            continue
        if not len(rb):  # nothing sampled (the certificate decides): no decision to make
            if fixed[w] == 0:
                fixed[w], implied[w] = BEFORE, True
            continue
        lab = _label(prob, w)
        pre = f"{lab}: " if lab else ""
        if fixed[w] == 0:
            hi_fast = at_rows(fast, rb, prob.h)
            lo_slow = at_rows(slow, ra, prob.h)
            if np.all(at_rows(slow, rb, prob.h) >= rb.bound + tol):
                fixed[w], implied[w] = BEFORE, True  # every profile passes before
                continue
            if np.all(at_rows(fast, ra, prob.h) <= ra.bound - tol):
                fixed[w], implied[w] = AFTER, True  # every profile passes after
                continue
            b_ok = not np.any(hi_fast < rb.bound - tol)
            a_ok = not np.any(lo_slow > ra.bound + tol)
            if not b_ok and not a_ok:
                out.reasons.append(
                    pre + "; ".join(diagnose(prob, r, s) for r, s in ((rb, BEFORE), (ra, AFTER)))
                )
            elif not b_ok:
                fixed[w] = AFTER
                out.notes.append(pre + diagnose(prob, rb, BEFORE))
            elif not a_ok:
                fixed[w] = BEFORE
                out.notes.append(pre + diagnose(prob, ra, AFTER))
        else:
            why = diagnose(prob, rb if fixed[w] == BEFORE else ra, fixed[w])
            if why:
                out.reasons.append(pre + why)
    if len(prob.zone_rows):
        why = diagnose(prob, prob.zone_rows, AFTER)
        if why:
            out.reasons.append("zones: " + why)
    if out.reasons:
        return out
    # pairwise: one window before, another window (or a zone) after, all pairs at once
    ents: list[tuple[tuple[int, int], Rows]] = []
    for (w, side), rows in per.items():
        if implied[w] or not len(rows) or (fixed[w] and fixed[w] != side):
            continue
        ents.append(((w, side), _subsample(rows, PAIR_ROWS)))
    zone_key = (-1, AFTER)
    if len(prob.zone_rows):
        ents.append((zone_key, prob.zone_rows))
    bef = [(k, r) for k, r in ents if k[1] == BEFORE]
    aft = [(k, r) for k, r in ents if k[1] == AFTER]
    if bef and aft:
        v_r = float(prob.v_nom[0])
        tb = np.concatenate([r.tau for _, r in bef])
        L = np.concatenate([r.bound for _, r in bef]) + prob.s_nom_at(tb)  # s(τ_i) >= L_i
        ta = np.concatenate([r.tau for _, r in aft])
        U = np.concatenate([r.bound for _, r in aft]) + prob.s_nom_at(ta)  # s(τ_j) <= U_j
        v_dn_b, _ = reach_speeds(tb, prob.t_r, v_r, prob.a_max, prob.v_lo, prob.v_hi)
        _, v_up_a = reach_speeds(ta, prob.t_r, v_r, prob.a_max, prob.v_lo, prob.v_hi)
        dt_ = ta[None, :] - tb[:, None]
        later = dt_ >= 0.0
        gap = np.abs(dt_)
        # τ_j after τ_i: s(τ_j) >= L_i + D_min(τ_i -> τ_j); before: s(τ_i) <= U_j + D_max
        d_min = ramp_distance(gap, v_dn_b[:, None], prob.a_max, prob.v_lo)
        d_max = ramp_distance(gap, v_up_a[None, :], prob.a_max, prob.v_hi)
        bad = np.where(
            later, L[:, None] + d_min > U[None, :] + tol, L[:, None] > U[None, :] + d_max + tol
        )
        starts_b = np.cumsum([0] + [len(r) for _, r in bef])[:-1]
        starts_a = np.cumsum([0] + [len(r) for _, r in aft])[:-1]
        block = np.logical_or.reduceat(
            np.logical_or.reduceat(bad, starts_b, axis=0), starts_a, axis=1
        )
        for ib, (kb, _) in enumerate(bef):
            for ia, (ka, _) in enumerate(aft):
                if ka[0] != kb[0] and block[ib, ia]:
                    out.clash.setdefault(kb, set()).add(ka)
                    out.clash.setdefault(ka, set()).add(kb)
    # propagate what the fixed windows and the zones rule out
    changed = True
    while changed and not out.reasons:
        changed = False
        for (w, side), others in list(out.clash.items()):
            if w < 0 or fixed[w]:
                continue
            if any(o == zone_key or (o[0] >= 0 and fixed[o[0]] == o[1]) for o in others):
                other = AFTER if side == BEFORE else BEFORE
                lab = _label(prob, w)
                blocked = any(
                    o == zone_key or (o[0] >= 0 and fixed[o[0]] == o[1])
                    for o in out.clash.get((w, other), ())
                )
                if blocked:
                    out.reasons.append(
                        f"{lab or 'the window'}: neither side is compatible with the windows "
                        "fixed by the limits and the zones"
                    )
                    break
                fixed[w] = other
                out.notes.append(
                    f"{lab or 'the window'}: {ORDER_NAME[side]} is incompatible with a side "
                    "that the limits fix (interval reasoning)"
                )
                changed = True
    for (w, side), others in out.clash.items():
        if (
            w >= 0
            and fixed[w] == side
            and any(o == zone_key or (o[0] >= 0 and fixed[o[0]] == o[1]) for o in others)
        ):
            lab = _label(prob, w)
            msg = f"{lab or 'the window'} {ORDER_NAME[side]}: incompatible with a fixed side"
            if msg not in out.reasons:
                out.reasons.append(msg)
    return out


# --------------------------------------------------------------------------- the search
def _sides_of(
    prob: SpeedProblem, rel: Relaxed, w: int, cache: dict[Any, Rows]
) -> tuple[int, float]:
    """The side of window ``w`` that the relaxed profile keeps at every sample (0 if none),
    and how deep it goes into the circle (m, 0 when it keeps a side)."""
    if rel.alpha is None:
        return 0, math.inf
    sigma, e = grid_profile(prob, rel.alpha)
    prof = (sigma, e, rel.alpha)
    worst = math.inf
    for side in (BEFORE, AFTER):
        key = (w, side)
        if key not in cache:
            cache[key] = window_rows(prob, w, side)
        rows = cache[key]
        if not len(rows):
            return side, 0.0
        s = at_rows(prof, rows, prob.h)
        short = float(np.max((rows.bound - s) * side))  # > 0: a row on this side is missed
        if short <= 0.0:
            return side, 0.0
        worst = min(worst, short)
    return 0, worst


def branch_and_bound(
    prob: SpeedProblem,
    objective: str,
    solver: Solver,
    deadline: Deadline,
    *,
    nominal: Trajectory,
    nominal_relaxed: Callable[[], Relaxed],
) -> OrderSearch:
    """Find the best certified order of ``prob`` by branch and bound (module docstring).

    ``nominal_relaxed()`` is the relaxation of a node without rows (the nominal profile, no
    solve); ``nominal`` the trajectory that a round without a solution reports.
    """
    out = OrderSearch(prob=prob)
    an = analyse(prob)
    out.infeasible.extend(an.notes)
    if an.reasons:  # the sampled envelope proves the sampled problem infeasible
        out.infeasible.extend(an.reasons)
        out.bound = math.inf
        return out
    n = len(prob.windows)
    out.free = sum(1 for w in range(n) if not an.fixed[w])
    out.implied = sum(an.implied)
    done: dict[tuple[int, ...], OrderAttempt] = {}
    cache: dict[Any, Rows] = {}
    unresolved_bounds: list[float] = []  # the lower bounds of the nodes left unsettled

    def make(sides: Sequence[int], bound: float, relaxed: Relaxed | None = None) -> Node:
        rows = order_rows(prob, an.row_sides(sides))
        lb = float(max(bound, lower_bound(prob, rows, objective)))
        return Node(tuple(sides), rows, lb, relaxed)

    root = make(an.fixed, 0.0)

    def record(node: Node, kind: str, value: float, note: str = "") -> None:
        out.records.append(
            {
                "node": node.name,
                "kind": kind,
                "bound": float(node.bound),
                "value": float(value),
                "note": note,
            }
        )

    def leaf(node: Node, order_sides: tuple[int, ...], first: Relaxed | None) -> OrderAttempt:
        if order_sides in done:
            return done[order_sides]
        rows = order_rows(prob, an.row_sides(order_sides))
        order = Order(order_sides, rows, node.bound)
        inc = out.best.value if out.best is not None else math.inf
        att = solver.attempt(order, inc, deadline, first)
        done[order_sides] = att
        out.add(att, order.name)
        if not att.resolved:
            unresolved_bounds.append(node.bound)
        return att

    def to_round(state: Any, att: OrderAttempt | None, rel: Relaxed | None) -> Round:
        if att is not None:
            return att.round(nominal, state)
        assert rel is not None
        return Round(
            status=rel.status,
            raw_status=rel.raw_status,
            trajectory=rel.trajectory if rel.trajectory is not None else nominal,
            certificate=None,
            objective=rel.value,
            iterations=rel.iterations,
            solve_time=rel.solve_time,
            timed_out=rel.timed_out,
            state=state,
        )

    def solve(start: Start, margin: float, prev: Round | None, dl: Deadline) -> Round:
        node: Node = start.guess
        out.nodes += 1
        if node.full:
            att = leaf(node, node.sides, node.relaxed)
            record(node, "order", att.value, att.note)
            return to_round({"node": node, "children": False, "value": att.value}, att, None)
        if node.relaxed is not None:
            rel = node.relaxed  # the parent's relaxation satisfies this node's rows
        elif not len(node.rows):
            rel = nominal_relaxed()
        else:
            rel = solver.relax(node.rows, dl)
            out.qps += rel.qps
        state: dict[str, Any] = {"node": node, "relaxed": rel, "children": True}
        if rel.trajectory is None:
            if rel.status is Status.INFEASIBLE and rel.verified:
                record(node, "infeasible", math.inf, f"Clarabel: {rel.raw_status}, checked")
                state["children"] = False  # no order below it is feasible: settled
            else:  # no bound from this node: its children keep the parent's
                record(node, "failed", math.inf, rel.raw_status)
                if rel.timed_out:
                    out.unresolved.append(f"{node.name} (solver: {rel.raw_status})")
                    unresolved_bounds.append(node.bound)
                    state["children"] = False
            return to_round(state, None, rel)
        # the relaxed profile's side of every open window
        sides = list(node.sides)
        depth: dict[int, float] = {}
        for w in range(n):
            if sides[w] == 0:
                side, d = _sides_of(prob, rel, w, cache)
                sides[w] = side
                depth[w] = d
        state["value"] = rel.value
        if all(sides):  # an order already: certify it now (its optimum is this one)
            att = leaf(node, tuple(sides), rel)
            settled = att.certified and att.rounds == 0
            record(node, "relaxation: order", att.value, att.note)
            state["children"] = not settled and not att.proven_infeasible
            state["inferred"] = tuple(sides)
            return to_round(state, att, None)
        state["branch"] = max((w for w in depth if depth[w] > 0), key=lambda w: depth[w])
        record(node, "relaxation", rel.value)
        return to_round(state, None, rel)

    def branch(att: Attempt) -> list[Start]:
        state = att.last.state
        node: Node = state["node"]
        if not state.get("children") or node.full:
            return []
        value = state.get("value", node.bound)
        bound = max(node.bound, value) if math.isfinite(value) else node.bound
        open_w = [w for w in range(n) if node.sides[w] == 0]
        w = state.get("branch", open_w[0])
        inferred = state.get("inferred")
        rel = state.get("relaxed")
        kids = []
        for side in (BEFORE, AFTER):
            sides = list(node.sides)
            sides[w] = side
            clash = an.compatible(sides, w, side)
            child = make(sides, bound)
            if clash is not None:
                out.ruled_out.append(child.name)
                record(child, "ruled out", math.inf, "interval reasoning")
                continue
            # the relaxed profile keeps this side: the child's relaxation is the same
            if inferred is not None and inferred[w] == side and rel is not None:
                child = Node(child.sides, child.rows, child.bound, rel)
            kids.append(Start(child.name, child, child.bound, "branch and bound"))
        return kids

    found = search(
        [Start(root.name, root, root.bound, "root")], solve, deadline, prune=True, branch=branch
    )
    out.pruned = [s.label for s in found.pruned]
    out.untried = [s.label for s in found.untried]
    # the final bound: the best certified value, or less where the search was not settled
    bounds = [out.best.value] if out.best is not None else []
    bounds += [s.bound for s in found.untried]
    bounds += unresolved_bounds
    out.bound = min(bounds, default=math.inf)
    return out


def flat_search(
    prob: SpeedProblem,
    objective: str,
    solver: Solver,
    deadline: Deadline,
    *,
    prune: bool,
    nominal: Trajectory,
) -> OrderSearch:
    """Solve and certify every order of ``prob`` (:func:`enumerate_orders`), best lower bound
    first: the exhaustive check of the branch and bound (``prune=False``).

    Orders ruled out by the sampled envelope are recorded as infeasible and not solved; the
    others are the starts of the multistart loop, pruned by bound when ``prune``.
    """
    out = OrderSearch(prob=prob)
    candidates = sorted(enumerate_orders(prob, objective), key=lambda o: o.lower_bound)
    out.free = sum(1 for f in prob.forced if f == 0)
    starts = []
    for cand in candidates:
        if cand.reason:  # the envelope of the sampled problem misses a row: proven
            out.infeasible.append(cand.reason)
            continue
        starts.append(Start(cand.name, cand, cand.lower_bound, "passing order"))

    def solve(start: Start, margin: float, prev: Round | None, dl: Deadline) -> Round:
        inc = out.best.value if out.best is not None else math.inf
        att = solver.attempt(start.guess, inc if prune else math.inf, dl, None)
        out.nodes += 1
        out.add(att, start.label)
        return att.round(nominal, att)

    found = search(starts, solve, deadline, prune=prune)
    out.pruned = [s.label for s in found.pruned]
    out.untried = [s.label for s in found.untried]
    bounds = [out.best.value] if out.best is not None else []
    bounds += [s.bound for s in found.untried]
    bounds += [a.order.lower_bound for a in out.attempts if not a.resolved]
    out.bound = min(bounds, default=math.inf)
    return out
