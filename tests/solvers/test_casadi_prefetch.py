"""Two fatrop solves at once (``casadi_.prefetch``): the same answers bit for bit, within the
time limit, and nothing of one plan left running into the next."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from ptcot_opt import Status, avoid, scenarios, suites
from ptcot_opt.solvers import casadi as casadi_

pytestmark = pytest.mark.skipif(not casadi_.can_fork(), reason="prefetch runs in forked workers")


@pytest.fixture
def prefetching(monkeypatch: pytest.MonkeyPatch) -> None:
    """Prefetch on whatever the machine (it is off on one core)."""
    monkeypatch.setattr(casadi_, "prefetch_enabled", lambda: True)


def _solves_of_a_plan(monkeypatch: pytest.MonkeyPatch) -> list[tuple[Any, dict[str, Any]]]:
    """The (built, arguments) of every fatrop solve nlp-path makes on thesis case 5.1-1."""
    seen: list[tuple[Any, dict[str, Any]]] = []
    real = casadi_.solve

    def spy(built: Any, **kw: Any) -> Any:
        if built.backend == "fatrop":
            seen.append((built, {k: v for k, v in kw.items() if k != "time_limit"}))
        return real(built, **kw)

    monkeypatch.setattr(casadi_, "solve", spy)
    avoid(scenarios.thesis("5.1", 1), "nlp-path")
    monkeypatch.setattr(casadi_, "solve", real)
    assert len(seen) >= 2
    return seen


def _pending(built: Any) -> list[bytes]:
    return [w.pending for w in casadi_._WORKERS.get(id(built), []) if w.pending is not None]


def _same(a: casadi_.NLPResult, b: casadi_.NLPResult) -> None:
    assert np.array_equal(a.x, b.x) and a.objective == b.objective
    assert a.raw_status == b.raw_status and a.iterations == b.iterations


def test_a_prefetched_solve_is_the_solve(prefetching: None, monkeypatch) -> None:
    (built, a), (_, b) = _solves_of_a_plan(monkeypatch)[:2]
    ref_a, ref_b = casadi_.solve(built, **a), casadi_.solve(built, **b)
    assert ref_a.status is not Status.SOLVER_ERROR
    # ahead, then collected by the solve that asks for the same arguments
    assert casadi_.prefetch(built, **a)
    assert casadi_.prefetch(built, **a)  # already in flight: not sent twice
    assert len(_pending(built)) == 1
    _same(casadi_.solve(built, **a), ref_a)
    assert not _pending(built)
    # another solve while one is in flight: each gets its own answer
    assert casadi_.prefetch(built, **b)
    _same(casadi_.solve(built, **a), ref_a)
    assert len(_pending(built)) == 1
    _same(casadi_.solve(built, **b), ref_b)
    assert not _pending(built)


def test_a_prefetch_nobody_collects_is_dropped(prefetching: None, monkeypatch) -> None:
    (built, a), (_, b) = _solves_of_a_plan(monkeypatch)[:2]
    ref_b = casadi_.solve(built, **b)
    assert casadi_.prefetch(built, **a)
    casadi_.cancel_prefetch()
    assert not _pending(built)
    _same(casadi_.solve(built, **b), ref_b)
    # both workers busy with prefetches nobody asks for: a solve still runs (one is dropped)
    x0 = a["x0"] + 1e-3
    assert casadi_.prefetch(built, **a) and casadi_.prefetch(built, **{**a, "x0": x0})
    assert not casadi_.prefetch(built, **b)  # no idle worker: not started
    assert len(_pending(built)) == 2
    _same(casadi_.solve(built, **b), ref_b)
    casadi_.cancel_prefetch()
    assert not _pending(built)


def test_collecting_a_prefetched_solve_keeps_the_time_limit(prefetching: None, monkeypatch) -> None:
    (built, a), (_, b) = _solves_of_a_plan(monkeypatch)[:2]
    ref = casadi_.solve(built, **b)
    assert casadi_.prefetch(built, **a)
    late = casadi_.solve(built, **a, time_limit=1e-6)
    assert late.status is Status.SOLVER_ERROR and late.timed_out
    assert late.raw_status == casadi_.TIME_LIMIT_STATUS["fatrop"]
    assert not _pending(built)  # its worker was killed
    _same(casadi_.solve(built, **b), ref)


@pytest.mark.parametrize("method", ["nlp-path", "nlp-heading"])
def test_plans_are_the_same_with_and_without_prefetch(method: str, monkeypatch) -> None:
    t = None
    for enc in [scenarios.thesis("5.5", 2), suites.random_encounter(4242, 10)]:
        plans = []
        for on in (False, True):
            monkeypatch.setattr(casadi_, "prefetch_enabled", lambda on=on: on)
            plans.append(avoid(enc, method, time_limit=60.0))
            assert not any(w.pending for w in casadi_._all_workers())  # none left running
        off, on_ = plans
        t = np.linspace(0.0, enc.horizon, 601)
        assert off.status is on_.status and off.safe
        assert off.objective == on_.objective
        assert np.array_equal(off.trajectory.position(t), on_.trajectory.position(t))
        assert [s["iterations"] for s in off.manoeuvre.sides] == [
            s["iterations"] for s in on_.manoeuvre.sides
        ]
    assert t is not None


def test_prefetch_is_off_by_the_environment(monkeypatch) -> None:
    monkeypatch.setenv("PTCOT_PREFETCH", "0")
    assert not casadi_.prefetch_enabled()
    for off in ("false", "OFF", " no "):
        monkeypatch.setenv("PTCOT_PREFETCH", off)
        assert not casadi_.prefetch_enabled()
    monkeypatch.setenv("PTCOT_PREFETCH", "1")
    monkeypatch.setattr(casadi_.os, "cpu_count", lambda: 1)
    assert not casadi_.prefetch_enabled()  # one core: no gain
    monkeypatch.setattr(casadi_.os, "cpu_count", lambda: 2)
    assert casadi_.prefetch_enabled()
