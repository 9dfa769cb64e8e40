"""``planning.base``: a Plan without a manoeuvre, and its total time."""

from __future__ import annotations

import time

from ptcot_opt import Plan, Status, scenarios
from ptcot_opt.planning import NoManoeuvre, SolveStats


def test_a_plan_without_manoeuvre_and_the_total_time() -> None:
    enc = scenarios.thesis("5.1", 1)
    nominal = enc.nominal()
    plan = Plan.unplanned(Status.NOT_FOUND, "no luck", nominal, method="m")
    assert (plan.status, plan.message, plan.method) == (Status.NOT_FOUND, "no luck", "m")
    assert plan.trajectory is nominal and plan.certificate is None
    assert plan.manoeuvre == NoManoeuvre(reason="no luck") and plan.stats == SolveStats()
    why = Plan.unplanned(Status.INFEASIBLE, "proof: ...", nominal, reason="no time")
    assert why.manoeuvre == NoManoeuvre(reason="no time")
    t0 = time.perf_counter()
    timed = why.replace(stats=SolveStats(iterations=3)).timed(t0)
    assert 0.0 < timed.stats.total_time < 60.0 and timed.stats.iterations == 3
