"""``planners.rules.targets``: what a thesis command works on, and the conflict that times it."""

from __future__ import annotations

import dataclasses

import pytest

from ptcot_opt import Aircraft, Encounter, Status, detect, scenarios
from ptcot_opt.planners.rules.targets import (
    FirstConflict,
    encounter_problem,
    first_conflict,
    problem_check,
)

WORDS = {"command": "dog-leg", "act": "turn", "none": "nothing to do"}


def test_the_first_conflict_is_the_detected_interval_with_the_planning_separation() -> None:
    enc = scenarios.thesis("5.1", 2)
    lim = enc.limits.replace(margin=250.0)
    problem = encounter_problem(enc, lim)
    found = first_conflict(problem, **WORDS)
    assert isinstance(found, FirstConflict)
    c = detect(enc.nominal(), enc.intruder_trajectory(), enc.horizon,
               separation=enc.required_separation + 250.0)  # fmt: skip
    assert (found.t_a, found.t_b) == c.intervals[0]
    assert found.conflict.min_separation == c.min_separation


def test_why_a_command_cannot_be_timed() -> None:
    own = Aircraft((0.0, 0.0), (100.0, 0.0), 500.0)
    clear = Encounter(own, Aircraft((0.0, 20_000.0), (100.0, 0.0), 500.0), 300.0)
    assert first_conflict(encounter_problem(clear, clear.limits), **WORDS) == (
        Status.NOT_FOUND, "nothing to do",
    )  # fmt: skip
    overlap = Encounter(own, Aircraft((600.0, 0.0), (-100.0, 0.0), 500.0), 300.0)
    status, why = first_conflict(encounter_problem(overlap, overlap.limits), **WORDS)
    assert status is Status.INFEASIBLE
    assert why.startswith("proof: the circles (separation 1000 m) already overlap at t = 0")
    assert why.endswith("before any turn can act")
    later = dataclasses.replace(encounter_problem(overlap, overlap.limits), t0=2.0)
    status, why = first_conflict(later, command="speed change", act="command", none="")
    assert status is Status.NOT_FOUND
    assert why.endswith("at t=2 s, where this speed change would start")


def test_an_encounter_is_certified_exactly_and_a_problem_against_its_targets() -> None:
    enc = scenarios.thesis("5.1", 1)
    problem, check = problem_check(enc, enc.limits)
    assert (problem.t0, problem.horizon, problem.primary.R) == (0.0, enc.horizon, 2000.0)
    verdict = check(enc.nominal())
    assert not verdict.ok and verdict.certificate is not None  # verify(): a certificate
    same, targets = problem_check(problem, enc.limits)
    assert same is problem
    plain = targets(enc.nominal())
    assert not plain.ok and plain.certificate is None and "within" in plain.shortfall
    own = problem_check(problem, enc.limits, check)[1]
    assert own is check


@pytest.mark.parametrize("target", ["encounter", "problem"])
def test_a_given_check_is_kept(target) -> None:
    enc = scenarios.thesis("5.1", 1)
    problem = encounter_problem(enc, enc.limits)
    sentinel = object()
    got = problem_check(enc if target == "encounter" else problem, enc.limits, sentinel)  # type: ignore[arg-type]
    assert got[1] is sentinel
