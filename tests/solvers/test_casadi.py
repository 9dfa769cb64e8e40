"""``solvers.casadi``: the adapter's doctests, and fatrop's workers in a forked caller."""

from __future__ import annotations

from ptcot_opt import avoid, scenarios
from ptcot_opt.solvers import casadi as casadi_


def test_doctests_of_the_backend_adapter() -> None:
    import doctest

    assert doctest.testmod(casadi_, raise_on_error=True).failed == 0


def _plan_in_child(case: int) -> tuple[str, float]:
    plan = avoid(scenarios.thesis("5.1", case), "nlp-heading", n_steps=40)
    return plan.status.value, float(plan.objective)


def test_fatrop_workers_survive_a_forked_caller() -> None:
    """A process forked after this one started fatrop workers (a campaign pool) must not talk
    to them: it forks its own, and gets the same answers."""
    import multiprocessing

    here = _plan_in_child(2)
    assert casadi_._WORKERS  # this process has a worker now
    with multiprocessing.get_context("fork").Pool(1) as pool:
        there = pool.apply(_plan_in_child, (2,))
    assert there == here == ("locally-optimal", here[1])
    assert _plan_in_child(2) == here
