"""The caller's warm start (``guess``) and the local search (``search="local"``) of nlp-heading,
nlp-path and scp-path: the receding-horizon replan of the closed loop."""

from __future__ import annotations

from functools import cache

import pytest

from ptcot_opt import Aircraft, Encounter, FormulationError, Plan, avoid, scenarios, verify
from ptcot_opt.planners.multistart import Round
from ptcot_opt.planners.nlp import search as search_mod
from ptcot_opt.planners.nlp.planner import PROBLEM_OPTIONS
from ptcot_opt.planners.nlp.setup import setup
from ptcot_opt.planning import Deadline, Status, get_planner

METHODS = ("nlp-heading", "nlp-path", "scp-path")
LIMIT = 120.0  # s: generous, so that a loaded machine does not cut a search short
ENC = scenarios.thesis("5.1", 2)
# a certificate that passes (the fake solves below need one): two aircraft 50 km apart
_CLEAR = Encounter(
    Aircraft((0.0, 0.0), (100.0, 0.0), 500.0),
    Aircraft((0.0, 50_000.0), (100.0, 0.0), 500.0),
    100.0,
)
PASS = verify(_CLEAR.nominal(), _CLEAR)


@cache
def global_plan(method: str) -> Plan:
    return avoid(ENC, method, time_limit=LIMIT)


@pytest.mark.parametrize("method", METHODS)
def test_a_local_search_from_a_certified_plan_solves_the_guess_alone(method: str) -> None:
    first = global_plan(method)
    assert first.safe
    again = avoid(ENC, method, guess=first.trajectory, search="local", time_limit=LIMIT)
    assert again.safe and again.certificate.ok
    assert verify(again.trajectory, ENC).ok  # the exact check, independently
    assert [s["warm_start"] for s in again.manoeuvre.sides] == ["guess"]
    assert again.manoeuvre.warm_start == "guess (local search)"
    assert again.status is not Status.OPTIMAL  # a local search proves nothing global
    # from the optimum of the same problem, a local solve stays within 2 % of it (it may
    # move: the sampling margins start again from their initial values)
    assert again.objective == pytest.approx(first.objective, rel=0.02)


@pytest.mark.parametrize("method", ("nlp-path",))
def test_a_global_search_with_a_guess_solves_it_first_among_the_others(method: str) -> None:
    first = global_plan(method)
    both = avoid(ENC, method, guess=first.trajectory, time_limit=LIMIT)
    labels = [s["warm_start"] for s in both.manoeuvre.sides]
    assert labels[0] == "guess" and len(labels) > 1
    assert both.manoeuvre.warm_start.startswith("guess+")
    assert both.safe and both.objective <= first.objective * (1 + 1e-6)


def test_a_local_search_whose_guess_certifies_nothing_goes_on_with_the_global_search(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The fallback, with a solve that rejects the guess: every other start is then solved,
    after the guess, in one record."""
    s = setup(ENC, ENC.limits, 40, ENC.own.speed * 1.5)
    o = {name: opt.default for name, opt in PROBLEM_OPTIONS.items()}
    o.update(guess=ENC.nominal(), search="local")
    seen: list[str] = []
    cert = verify(ENC.nominal(), ENC)  # in conflict: not ok

    def solve(start, margins, prev, dl) -> Round:
        seen.append(start.label)
        ok = start.label != "guess"
        return Round(
            status=Status.LOCALLY_OPTIMAL if ok else Status.NOT_FOUND,
            raw_status="fake",
            trajectory=ENC.nominal(),
            certificate=PASS if ok else cert,
            objective=1.0,
        )

    found, st = search_mod.guided_search(
        ENC, ENC.limits, s, o, Deadline(60.0), solve, speed_class=False
    )
    assert seen[0] == "guess" and len(seen) > 1
    assert [a.start.label for a in found.attempts] == seen
    assert st.starts[0].label == "guess"
    assert found.best is not None and found.best.start.label != "guess"


def test_a_local_search_stops_at_the_guess_when_it_certifies() -> None:
    s = setup(ENC, ENC.limits, 40, ENC.own.speed * 1.5)
    o = {name: opt.default for name, opt in PROBLEM_OPTIONS.items()}
    o.update(guess=ENC.nominal(), search="local")
    seen: list[str] = []
    assert PASS.ok and not verify(ENC.nominal(), ENC).ok

    def solve(start, margins, prev, dl) -> Round:
        seen.append(start.label)
        return Round(Status.LOCALLY_OPTIMAL, "fake", ENC.nominal(), PASS, 1.0)

    found, st = search_mod.guided_search(
        ENC, ENC.limits, s, o, Deadline(60.0), solve, speed_class=True
    )
    assert seen == ["guess"]
    assert found.best is not None and found.best.start.label == "guess"
    assert [x.label for x in st.starts] == ["guess"]


@pytest.mark.parametrize("method", METHODS)
def test_guess_and_search_are_checked(method: str) -> None:
    with pytest.raises(FormulationError, match="guess"):
        avoid(ENC, method, guess=[[0.0, 0.0]])
    with pytest.raises(FormulationError, match="search"):
        avoid(ENC, method, search="local")  # a local search needs a guess
    with pytest.raises(FormulationError, match="search"):
        avoid(ENC, method, guess=ENC.nominal(), search="nearby")
    assert "guess" in get_planner(method).options


def test_the_rule_based_methods_take_no_guess() -> None:
    with pytest.raises(FormulationError, match="guess"):
        avoid(ENC, "thesis-position", guess=ENC.nominal())
