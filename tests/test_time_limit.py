"""Issue 29, item 3: ``time_limit`` bounds the whole call, a cold cache included.

Every planner returns within ``time_limit + max(1 s, 50 %)`` (the contract's allowance), also
when its solver must first be built (CasADi's ``nlpsol`` of a 40-vertex star zone takes
seconds) or its backend loaded (BlueSky, for mvp): the build or the load goes on in the
background for the next call, and the plan says the clock cut it. These are bounds with a wide
margin, not speed measurements (those are in ``ptcot bench --suite speed``)."""

from __future__ import annotations

import math
import subprocess
import sys
import time

import pytest

from ptcot_opt import Aircraft, Situation, Status, Zone, avoid
from ptcot_opt.planners import scp
from ptcot_opt.solvers import casadi as casadi_


def _star(n: int, c: tuple[float, float], r: float) -> Zone:
    pts = []
    for k in range(n):
        a, rr = 2 * math.pi * k / n, (r if k % 2 == 0 else 0.45 * r)
        pts.append((c[0] + rr * math.cos(a), c[1] + rr * math.sin(a)))
    return Zone.polygon(pts, name="star")


STAR = Situation(
    Aircraft((0, 0), (100, 0), 500, name="own"),
    [Aircraft((15000, -15000), (0, 100), 500)],
    [_star(40, (16000, 600), 4000)],
    horizon=300,
)


def _allowance(limit: float) -> float:
    return limit + max(1.0, 0.5 * limit)


@pytest.mark.parametrize("method", ["nlp-heading", "nlp-path", "scp-path", "bands-resolution"])
def test_a_cold_cache_keeps_the_time_limit(method: str) -> None:
    casadi_.cache_clear()  # every solver is built again
    scp.cache_clear()  # and every cvxpy subproblem
    t0 = time.perf_counter()
    plan = avoid(STAR, method, time_limit=0.3)
    assert time.perf_counter() - t0 < _allowance(0.3)
    if not plan.safe:
        assert plan.status is Status.NOT_FOUND
        assert "time limit of 0.3 s reached" in plan.message
    casadi_.wait_for_builds(60.0)  # the background build ends; the next call reuses it


def test_mvp_keeps_the_time_limit_while_bluesky_loads() -> None:
    pytest.importorskip("bluesky")
    code = """
import time
from ptcot_opt import Aircraft, Encounter, avoid
enc = Encounter(Aircraft((0, 0), (100, 0), 1000), Aircraft((20000, 0), (-100, 0), 1000), 300)
t0 = time.perf_counter()
plan = avoid(enc, "mvp", time_limit=0.3)
print(time.perf_counter() - t0, plan.status.value, plan.stats.extra.get("cut_by"))
print("|" + plan.message)
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    first, message = r.stdout.strip().splitlines()[-2:]
    elapsed, status, cut = first.split()
    assert float(elapsed) < _allowance(0.3)
    if status == "not-found":  # BlueSky was not loaded within 0.3 s (a cold import is ~1.3 s)
        assert cut == "clock" and "while loading BlueSky" in message
    assert "Successfully loaded" not in r.stdout  # BlueSky's own prints stay quiet


@pytest.mark.parametrize("method", ["thesis-position-smooth", "thesis-position", "thesis"])
def test_a_head_on_at_a_billion_metres_keeps_the_time_limit(method: str) -> None:
    """A head-on at ±10⁹ m over a 10⁹ s horizon (the rules' turn-time searches would sweep
    10¹³ candidates): refused or planned within the limit."""
    from ptcot_opt import Encounter

    enc = Encounter(
        Aircraft((-1e9, 0), (100, 0), 1000, name="own"),
        Aircraft((1e9, 0), (-100, 0), 1000, name="T"),
        horizon=1e9,
    )
    t0 = time.perf_counter()
    plan = avoid(enc, method, time_limit=0.3)
    assert time.perf_counter() - t0 < _allowance(0.3)
    assert plan.status in (Status.NOT_FOUND, Status.INFEASIBLE) or plan.safe
