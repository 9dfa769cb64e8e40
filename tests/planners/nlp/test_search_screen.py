"""The screened search of the NLPs (issue 30): every start solved on a coarse grid first, the
full grid for the best ``max_refine`` only, and the work budgets of the multistart loop."""

from __future__ import annotations

import math

import pytest

from ptcot_opt import avoid, scenarios
from ptcot_opt.certify import Certificate
from ptcot_opt.exceptions import FormulationError
from ptcot_opt.planners.multistart import Round, Start, search
from ptcot_opt.planners.nlp.search import Screened, rank_screened
from ptcot_opt.planning import Deadline, Status
from ptcot_opt.suites import random_multi

SIT = random_multi(3, 7, intruders=(5, 5))[0]


def _screened(label: str, obj: float, status: Status = Status.LOCALLY_OPTIMAL) -> Screened:
    return Screened(label, status, "Success", obj, 10, 0.0, trajectory=f"coarse {label}")  # type: ignore[arg-type]


def test_rank_screened_orders_by_the_coarse_objective_then_keeps_the_rest() -> None:
    starts = [Start("a", "ga"), Start("b", "gb"), Start("c", "gc"), Start("d", "gd"),
              Start("n", "gn", last_resort=True)]  # fmt: skip
    seen: list[str] = []

    def screen(todo: list[Start]) -> list[Screened]:
        seen.extend(s.label for s in todo)
        return [
            _screened("a", 3.0),
            _screened("b", 1.0),
            _screened("c", math.nan, Status.SOLVER_ERROR),
            _screened("d", 2.0),
        ]

    ranked, done, free = rank_screened(starts, screen, from_screen=False)
    assert free == 0
    assert seen == ["a", "b", "c", "d"]  # the last resort is not screened
    assert [s.label for s in ranked] == ["b", "d", "a", "c", "n"]
    assert [s.guess for s in ranked] == ["gb", "gd", "ga", "gc", "gn"]  # ranked, not replaced
    assert set(done) == {"a", "b", "c", "d"}
    ranked, _, _ = rank_screened(starts, screen, from_screen=True)
    assert [s.guess for s in ranked] == ["coarse b", "coarse d", "coarse a", "gc", "gn"]
    assert "screened" in ranked[0].source and "screened" not in ranked[3].source


def test_the_nominal_start_is_refined_whatever_the_screens() -> None:
    starts = [Start("a", "ga"), Start("nominal", "gn"), Start("b", "gb")]
    ranked, done, free = rank_screened(
        starts, lambda todo: [_screened(s.label, 1.0) for s in todo], from_screen=False
    )
    assert [s.label for s in ranked] == ["nominal", "a", "b"] and free == 1
    assert "nominal" not in done


def test_the_multistart_budget_of_solved_starts() -> None:
    calls: list[str] = []

    def solve(st: Start, m: float, prev: Round | None, dl: Deadline) -> Round:
        calls.append(st.label)
        ok = st.label != "a"
        cert = Certificate(ok, 1.0 if ok else -1.0, (), (), (), 1.0)
        return Round(Status.LOCALLY_OPTIMAL, "Success", None, cert, 1.0)  # type: ignore[arg-type]

    starts = [Start(x) for x in "abcde"]
    # a certifies nothing, b does: 2 starts solved, a plan certified, the rest pruned
    out = search(starts, solve, Deadline(1e9), max_solved=2)
    assert calls == ["a", "b"]
    assert len(out.attempts) == 2 and [p.label for p in out.pruned] == ["c", "d", "e"]
    # no certified plan yet: the budget does not stop the search
    calls.clear()
    out = search(starts, solve, Deadline(1e9), max_solved=0)
    assert calls == ["a", "b"] and [p.label for p in out.pruned] == ["c", "d", "e"]


def test_nlp_heading_screens_several_hazards_and_refines_the_best() -> None:
    plan = avoid(SIT, "nlp-heading")
    counts = plan.stats.extra["search"]
    assert counts["screened"] > 3 and counts["refined"] <= 3 + 1  # (+1: a last resort)
    assert counts["proved"] == 0  # no bound is computed for a non-convex class
    records = {r["class"]: r for r in plan.manoeuvre.classes}
    screened = [r for r in records.values() if "screen" in r]
    assert len(screened) == counts["screened"]
    assert any(r["status"] == "screened-out" for r in records.values())
    assert plan.stats.extra["screen_time"] > 0.0 and plan.stats.extra["screen_iterations"] > 0
    # the refined starts are the best screened ones
    solved = [r for r in records.values() if r["solved"] and "screen" in r]
    out = [r for r in records.values() if r["status"] == "screened-out"]
    best_out = min((r["screen"]["objective"] or math.inf) for r in out)
    for r in solved:
        if r["screen"]["objective"] is not None:
            assert r["screen"]["objective"] <= best_out
    if plan.safe:
        assert plan.status is Status.LOCALLY_OPTIMAL


def test_a_single_hazard_is_not_screened_when_every_start_is_refined() -> None:
    plan = avoid(scenarios.thesis("5.1", 1), "nlp-heading")
    assert plan.stats.extra["search"]["screened"] == 0
    assert plan.stats.extra["screen_time"] == 0.0


def test_screening_off_and_from_the_screen() -> None:
    off = avoid(SIT, "nlp-heading", screen_steps=0)
    assert off.stats.extra["search"]["screened"] == 0
    coarse = avoid(scenarios.thesis("5.1", 1), "nlp-path", screen_steps=30, refine_from="screen")
    assert coarse.stats.extra["search"]["screened"] >= 2
    assert coarse.safe
    assert any("screened" in s["source"] for s in coarse.manoeuvre.sides)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"screen_steps": -1}, "screen_steps"),
        ({"max_refine": 0}, "max_refine"),
        ({"refine_from": "nowhere"}, "refine_from"),
        ({"screen_max_iter": 0}, "screen_max_iter"),
        ({"iter_budget": 0}, "iter_budget"),
        ({"fallback_max_iter": 0}, "fallback_max_iter"),
    ],
)
def test_bad_search_options(options: dict[str, object], match: str) -> None:
    with pytest.raises(FormulationError, match=match):
        avoid(scenarios.thesis("5.1", 1), "nlp-path", **options)
