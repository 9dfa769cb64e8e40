"""scp-path: the nlp-path problem by SCP (cvxpy + Clarabel), certified, compared with IPOPT."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptcot_opt import FormulationError, Status, available_methods, avoid, scenarios, verify
from ptcot_opt.planners.nlp import NLPManoeuvre
from ptcot_opt.planners.scp import SCP_STATUS
from ptcot_opt.solvers.cvxpy import CVXPY_STATUS, map_status

N = 60  # a modest grid keeps the convex subproblems quick


def test_registered() -> None:
    assert "scp-path" in available_methods()
    assert CVXPY_STATUS["optimal"] is Status.OPTIMAL  # of one convex subproblem
    assert CVXPY_STATUS["infeasible"] is Status.INFEASIBLE
    assert map_status("user_limit") is Status.SOLVER_ERROR  # a time or iteration limit
    assert map_status("something new") is Status.SOLVER_ERROR
    # a plan's status: local method, no global claim and no proof (issue 11, items 4-5)
    assert SCP_STATUS["converged"] is Status.LOCALLY_OPTIMAL
    assert Status.OPTIMAL not in SCP_STATUS.values()
    assert Status.INFEASIBLE not in SCP_STATUS.values()
    assert SCP_STATUS["max_iter with separation slack"] is Status.NOT_FOUND
    assert SCP_STATUS["subproblem infeasible"] is Status.NOT_FOUND


@pytest.mark.parametrize("case", [1, 3])
def test_certified_within_bounds_and_agrees_with_ipopt(case: int) -> None:
    enc = scenarios.thesis("5.1", case)
    plan = avoid(enc, "scp-path", n_steps=N)
    assert plan.status is Status.LOCALLY_OPTIMAL, plan.message
    assert plan.safe and verify(plan.trajectory, enc).ok
    assert plan.certificate.exceeded == (), [str(b) for b in plan.certificate.exceeded]
    assert isinstance(plan.manoeuvre, NLPManoeuvre) and len(plan.manoeuvre.sides) == 2
    t = np.linspace(0.0, enc.horizon, 6001)
    d = plan.trajectory.position(t) - enc.intruder_trajectory().position(t)
    assert np.hypot(d[:, 0], d[:, 1]).min() >= enc.required_separation - 1e-6
    ipopt = avoid(enc, "nlp-path", n_steps=N)
    assert ipopt.safe
    # both are local methods on the same sampled problem: the optima agree closely
    assert plan.objective == pytest.approx(ipopt.objective, rel=0.05, abs=2e-5)


def test_iteration_limit_is_honest() -> None:
    enc = scenarios.thesis("5.1", 5)
    plan = avoid(enc, "scp-path", n_steps=N, max_iter=1, sides="thesis")
    assert plan.status not in (Status.OPTIMAL, Status.LOCALLY_OPTIMAL)  # one step: no optimum
    if plan.status.safe:
        assert plan.certificate.ok


def test_impossible_limits_not_claimed_safe() -> None:
    enc = scenarios.thesis("5.1", 1)
    lim = enc.limits.replace(max_heading_change=math.radians(1.0), v_min=99.0, v_max=101.0)
    plan = avoid(enc, "scp-path", limits=lim, n_steps=40, max_iter=15)
    assert not plan.safe
    assert plan.status in (Status.NOT_FOUND, Status.SOLVER_ERROR, Status.UNCERTIFIED)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"trust_region": 0.0}, "trust_region"),
        ({"penalty": -1.0}, "penalty"),
        ({"n_steps": 2}, "n_steps"),
        ({"sides": "none"}, "sides"),
        ({"ipopt": {}}, "ipopt"),
    ],
)
def test_bad_options(options: dict[str, object], match: str) -> None:
    with pytest.raises(FormulationError, match=match):
        avoid(scenarios.thesis("5.1", 1), "scp-path", **options)
