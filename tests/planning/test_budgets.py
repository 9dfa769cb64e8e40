"""Work budgets decide plans; the wall clock is only the fail-safe (issue 30, item 4).

A plan is a function of its input: the same situation gives the same plan, bit for bit, on a
quiet or a loaded machine. The tests run each planner twice, once under a clock that runs
eight times too fast (what a machine eight times slower, or eight times as loaded, looks
like to the planner), and compare. The only plans allowed to differ are those the clock cut,
and those say so (``stats.extra["cut_by"] == "clock"``).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from ptcot_opt import avoid, scenarios
from ptcot_opt.planning import Deadline
from ptcot_opt.suites import random_multi

FAST = 8.0  # the fast clock's rate


def _same_plan(a, b) -> None:
    assert a.status is b.status, (a.message, b.message)
    assert a.message == b.message
    np.testing.assert_array_equal(a.trajectory.t, b.trajectory.t)
    np.testing.assert_array_equal(a.trajectory.p, b.trajectory.p)
    np.testing.assert_array_equal(a.trajectory.a, b.trajectory.a)
    assert a.objective == b.objective
    assert a.stats.iterations == b.stats.iterations


def _fast_clock(monkeypatch: pytest.MonkeyPatch) -> None:
    real = time.perf_counter
    t0 = real()
    monkeypatch.setattr(time, "perf_counter", lambda: t0 + FAST * (real() - t0))


@pytest.mark.parametrize(
    "method", ["nlp-path", "nlp-heading", "qp-speed", "thesis", "thesis-position-smooth"]
)
def test_a_slowed_clock_gives_the_same_plan(monkeypatch: pytest.MonkeyPatch, method: str) -> None:
    sit = random_multi(1, 5, intruders=(3, 3))[0]
    cases = [scenarios.thesis("5.1", 2), sit]
    for case in cases:
        avoid(case, method)  # builds and caches the solvers: both timed runs reuse them
        quiet = avoid(case, method)
        with monkeypatch.context() as mp:
            _fast_clock(mp)
            slowed = avoid(case, method)
        assert slowed.stats.total_time > 2.0 * quiet.stats.total_time  # the clock did run fast
        assert slowed.stats.extra.get("cut_by") is None
        _same_plan(quiet, slowed)


def test_the_iteration_budget_cuts_at_the_same_point() -> None:
    sit = random_multi(1, 5, intruders=(3, 3))[0]
    plans = [avoid(sit, "nlp-path", iter_budget=60) for _ in range(2)]
    for p in plans:
        assert p.stats.extra["cut_by"] == "budget"
        assert p.stats.extra["iter_budget"] == 60
        assert "iteration budget of 60 spent (iter_budget option)" in p.message
    _same_plan(*plans)


def test_the_clock_cut_is_reported_as_such() -> None:
    plan = avoid(random_multi(1, 5, intruders=(3, 3))[0], "nlp-path", time_limit=0.02)
    assert plan.stats.extra.get("cut_by") == "clock"
    assert "time limit of 0.02 s reached" in plan.message


def test_deadline_records_what_ended_the_work() -> None:
    d = Deadline(1e9, iterations=10)
    assert not d.expired() and d.cut == ""
    d.spend(10)
    assert d.expired() and d.cut == "budget"
    assert d.message() == "iteration budget of 10 spent (iter_budget option)"
    c = Deadline(0.0)
    assert c.expired() and c.cut == "clock"
    assert "time limit" in c.message()
