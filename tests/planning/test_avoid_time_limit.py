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


_EXIT_CODE = """
import atexit, math
done = []
atexit.register(lambda: print("built at exit:", done[0].wait_for_builds(0.0)))  # runs last
from ptcot_opt import Aircraft, Situation, Zone, avoid, scenarios
from ptcot_opt.solvers import casadi as casadi_
done.append(casadi_)
if {star}:  # a build of seconds, running at exit
    pts = [(16000 + (4000 if k % 2 == 0 else 1800) * math.cos(2 * math.pi * k / 40),
            600 + (4000 if k % 2 == 0 else 1800) * math.sin(2 * math.pi * k / 40))
           for k in range(40)]
    sit = Situation(Aircraft((0, 0), (100, 0), 500), [Aircraft((15000, -15000), (0, 100), 500)],
                    [Zone.polygon(pts)], horizon=300)
else:  # a short build, ending while the interpreter shuts down (that crashed it)
    sit = scenarios.thesis("5.1", 1)
print(avoid(sit, "nlp-path", time_limit=0.05).status.value)
"""


@pytest.mark.parametrize("star", [True, False, False, False])
def test_a_process_may_exit_while_a_solver_builds(star: bool) -> None:
    """A plan cut by the clock leaves its solver's build running; exiting then waits for it
    (the last exit handler finds no build running) instead of tearing CasADi down under its
    thread, which crashed the interpreter (SIGSEGV or SIGABRT, "pure virtual method called")."""
    code = _EXIT_CODE.format(star=star)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.split("\n")
    assert lines[0] in ("not-found", "locally-optimal", "feasible")
    assert lines[1] == "built at exit: True"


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
