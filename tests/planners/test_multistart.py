"""The shared multistart loop: order by bound, pruning, rounds without a certificate, and the
branch-and-bound queue (``branch``)."""

from __future__ import annotations

import math

from ptcot_opt import Aircraft, Encounter, Status
from ptcot_opt.certify import verify
from ptcot_opt.planners.multistart import Round, Start, search
from ptcot_opt.planning import Deadline, NoManoeuvre

OWN = Aircraft((0.0, 0.0), (100.0, 0.0), 500.0)
CLEAR = Encounter(OWN, Aircraft((0.0, 50_000.0), (100.0, 0.0), 500.0), 100.0)
NOMINAL = CLEAR.nominal()
OK = verify(NOMINAL, CLEAR)


def _round(value: float, certified: bool) -> Round:
    return Round(
        status=Status.OPTIMAL,
        raw_status="Solved",
        trajectory=NOMINAL,
        certificate=OK if certified else None,
        objective=value,
    )


def test_a_tree_is_searched_best_first_and_pruned_by_the_incumbent() -> None:
    # node -> (value of its relaxation, certified?, children as (name, bound))
    tree = {
        "root": (0.0, False, [("a", 1.0), ("b", 3.0)]),
        "a": (1.0, False, [("a1", 2.0), ("a2", 5.0)]),
        "b": (3.0, True, []),
        "a1": (2.5, True, []),
        "a2": (5.0, True, []),
    }
    seen: list[str] = []

    def solve(st: Start, margin: float, prev: Round | None, dl: Deadline) -> Round:
        seen.append(st.label)
        value, cert, _ = tree[st.label]
        return _round(value, cert)

    def branch(att):
        return [Start(n, None, b) for n, b in tree[att.start.label][2]]

    out = search([Start("root", None, 0.0)], solve, Deadline(10.0), branch=branch)
    assert seen == ["root", "a", "a1"]  # b (3.0) and a2 (5.0) cannot beat a1 (2.5)
    assert sorted(s.label for s in out.pruned) == ["a2", "b"]
    assert out.best is not None and out.best.start.label == "a1"
    assert out.complete


def test_a_round_without_a_certificate_is_not_certified_and_ends_the_rounds() -> None:
    calls = []

    def solve(st: Start, margin: float, prev: Round | None, dl: Deadline) -> Round:
        calls.append(margin)
        return _round(1.0, False)

    out = search(
        [Start("x", None, -math.inf)],
        solve,
        Deadline(10.0),
        grow=lambda m, r: m + 1.0,
        max_rounds=5,
    )
    assert calls == [0.0]
    (att,) = out.attempts
    assert not att.certified and att.summary()["min_clearance"] is None


def test_without_branch_the_starts_keep_their_order_by_bound() -> None:
    seen: list[str] = []

    def solve(st: Start, margin: float, prev: Round | None, dl: Deadline) -> Round:
        seen.append(st.label)
        return _round(st.bound + 10.0, True)

    starts = [Start("c", None, 2.0), Start("a", None, 0.0), Start("b", None, 0.0)]
    search(starts, solve, Deadline(10.0), prune=False)
    assert seen == ["a", "b", "c"]


def test_a_last_resort_is_solved_last_and_only_when_nothing_certified() -> None:
    results = {"a": (2.0, False), "b": (3.0, True), "cold": (1.0, True)}
    seen: list[str] = []

    def solve(st: Start, margin: float, prev: Round | None, dl: Deadline) -> Round:
        seen.append(st.label)
        return _round(*results[st.label])

    cold = Start("cold", None, -math.inf, last_resort=True)
    starts = [cold, Start("a", None, 0.0), Start("b", None, 1.0)]
    out = search(starts, solve, Deadline(10.0))
    assert seen == ["a", "b"]  # b certified: the last resort is pruned, whatever its bound
    assert [s.label for s in out.pruned] == ["cold"] and out.complete
    results["b"] = (3.0, False)
    seen.clear()
    out = search(starts, solve, Deadline(10.0))
    assert seen == ["a", "b", "cold"]  # nothing certified before it: solved, after the others
    assert out.best is not None and out.best.start.label == "cold"


def test_the_search_sums_its_attempts_and_builds_the_plan_of_its_best() -> None:
    def solve(st: Start, margin: float, prev: Round | None, dl: Deadline) -> Round:
        value = {"a": 2.0, "b": 1.0}[st.label]
        return Round(
            status=Status.OPTIMAL,
            raw_status="Solved",
            trajectory=NOMINAL,
            certificate=OK,
            objective=value,
            iterations=int(10 * value),
            solve_time=0.5 * value,
        )

    found = search([Start("a"), Start("b")], solve, Deadline(10.0), prune=False)
    stats = found.stats(build_time=0.25, backend="test")
    assert (stats.solve_time, stats.iterations, stats.rounds) == (1.5, 30, 2)
    assert (stats.build_time, stats.backend) == (0.25, "test")
    best = found.best
    assert best is not None and best.start.label == "b"
    plan = best.plan(Status.OPTIMAL, "best", NoManoeuvre(), OK, stats, "m")
    assert plan.objective == 1.0 and plan.trajectory is NOMINAL and plan.method == "m"
    assert plan.certificate is OK and plan.stats is stats
