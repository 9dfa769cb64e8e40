"""qp-speed against several hazards: windows, zone footprints, the passing-order branch and
bound (against brute force and against prune=False), the proofs."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from ptcot_opt import Aircraft, Limits, Situation, Status, Trajectory, Zone, avoid
from ptcot_opt.certify import verify
from ptcot_opt.hazards import Traffic
from ptcot_opt.planners.qp_speed import assemble, orders, problem
from ptcot_opt.planners.qp_speed import planner as qp
from ptcot_opt.suites import random_multi, zones_suite

OWN = Aircraft((0.0, 0.0), (100.0, 0.0), 500.0, name="UAV")
LIM = Limits(v_min=50.0, v_max=200.0)


def _crossings(*specs: tuple[float, float, float]) -> Situation:
    """Intruders crossing the path southbound at x (m), at time t (s), speed v (m/s)."""
    intr = [
        Aircraft((x, v * t), (0.0, -v), 500.0, name=f"X{i}") for i, (x, t, v) in enumerate(specs)
    ]
    return Situation(OWN, intr, horizon=300.0, limits=LIM)


def _safe_everywhere(plan, sit) -> None:
    assert plan.safe, plan.message
    cert = verify(plan.trajectory, sit)
    assert cert.ok and len(cert.hazards) == sit.n_hazards
    assert all(h.min_clearance >= 0.0 for h in cert.hazards)


# ----------------------------------------------------------------- branch and bound
def test_multi_intruder_speed_feasible_case_is_optimal() -> None:
    sit = _crossings((8000.0, 80.0, 100.0), (15000.0, 150.0, 120.0), (22000.0, 220.0, 90.0))
    plan = avoid(sit, "qp-speed")
    assert plan.status is Status.OPTIMAL, plan.message
    _safe_everywhere(plan, sit)
    man = plan.manoeuvre
    assert isinstance(man, qp.SpeedProfile)
    assert len(man.orders) == len(man.windows) == len(man.hazards) == 3
    assert set(man.hazards) == {"X0", "X1", "X2"}
    search = plan.stats.extra["search"]
    assert search["exhaustive"] and search["explored"] >= 1 and search["qps"] >= 1
    assert man.explored == plan.stats.extra["explored"] and man.qps >= 1
    # exhaustive: the final bound is the optimum itself
    assert man.bound == pytest.approx(plan.objective, rel=1e-12)


def _brute_force(sit: Situation) -> tuple[float, float]:
    """(smallest sampled optimum, smallest first-round certified cost) over every order."""
    prob = problem.build_problem(sit, sit.limits)
    free = [w for w in range(len(prob.windows)) if prob.forced[w] == 0]
    sampled, certified = math.inf, math.inf
    for combo in itertools.product((problem.BEFORE, problem.AFTER), repeat=len(free)):
        sides = list(prob.forced)
        for w, o in zip(free, combo, strict=True):
            sides[w] = o
        rows = orders.order_rows(prob, sides)
        sol = assemble.solve_sides(prob, rows, w_a=0.01, w_T=0.1)
        if sol.status is not Status.OPTIMAL:
            continue
        traj = qp.QPSpeed._trajectory(prob, sol.alpha, sit)
        alpha = qp.QPSpeed._grid_alpha(prob, traj)
        cost = problem.profile_cost(prob, alpha, w_a=0.01, w_T=0.1)
        sampled = min(sampled, cost)
        if verify(traj, sit).ok:
            certified = min(certified, cost)
    return sampled, certified


@pytest.mark.parametrize(
    "specs",
    [
        ((8000.0, 80.0, 100.0), (9500.0, 95.0, 100.0)),
        ((6000.0, 60.0, 150.0), (9000.0, 85.0, 80.0), (12000.0, 125.0, 110.0)),
    ],
)
def test_branch_and_bound_agrees_with_brute_force_over_orders(specs) -> None:
    sit = _crossings(*specs)
    plan = avoid(sit, "qp-speed")
    assert plan.status is Status.OPTIMAL, plan.message
    sampled, certified = _brute_force(sit)
    assert math.isfinite(certified)
    assert plan.objective >= sampled * (1 - 1e-6) - 1e-12
    assert plan.objective <= certified * (1 + 1e-6) + 1e-12


@pytest.mark.parametrize("index", range(8))
def test_pruning_never_removes_the_optimum(index) -> None:
    """The branch and bound (bounds, relaxations, interval reasoning) against every order
    solved and certified (prune=False)."""
    sit = random_multi(8, 11)[index]
    bb = avoid(sit, "qp-speed")
    if bb.stats.extra.get("search", {}).get("windows", 0) > 5:
        pytest.skip("too many windows for the exhaustive check")
    flat = avoid(sit, "qp-speed", prune=False)
    assert bb.safe == flat.safe or bb.status is Status.INFEASIBLE
    if flat.safe:
        assert bb.safe, bb.message
        assert bb.objective == pytest.approx(flat.objective, rel=1e-6, abs=1e-12)
        assert bb.stats.extra["qps"] <= flat.stats.extra["qps"]
        _safe_everywhere(bb, sit)


def test_interval_reasoning_rules_out_incompatible_sides() -> None:
    """Two intruders whose circles cover disjoint stretches of the path at the same time:
    ahead of the far one and behind the near one is impossible, before any QP."""
    sit = _crossings((8000.0, 100.0, 100.0), (9000.0, 100.0, 100.0))
    prob = problem.build_problem(sit, sit.limits)
    an = orders.analyse(prob)
    assert not an.reasons
    w_near, w_far = 0, 1
    assert (w_far, problem.AFTER) in an.clash.get((w_near, problem.BEFORE), set())
    plan = avoid(sit, "qp-speed")
    assert plan.safe and plan.status is Status.OPTIMAL, plan.message
    assert plan.manoeuvre.orders in (("before", "before"), ("after", "after"))


def test_every_order_ruled_out_is_a_proof_naming_the_windows() -> None:
    """random_multi(20, 0, intruders=(5, 5)) case 3: each window alone can be passed, but no
    combination can (interval reasoning on the true circles)."""
    sit = random_multi(20, 0, intruders=(5, 5))[3]
    plan = avoid(sit, "qp-speed")
    assert plan.status is Status.INFEASIBLE, plan.message
    assert "(proof)" in plan.message and "no passing order" in plan.message
    assert "every admissible profile flies" in plan.message


def test_traffic_intruder_on_a_piecewise_trajectory() -> None:
    # an intruder that turns onto a crossing track at t = 40 s
    traj = Trajectory(
        t=np.array([0.0, 40.0, math.inf]),
        p=np.array([[19000.0, 11000.0], [15000.0, 11000.0]]),
        v=np.array([[-100.0, 0.0], [0.0, -100.0]]),
        a=np.zeros((2, 2)),
    )
    sit = Situation(OWN, [Traffic(traj, 500.0, name="turner")], horizon=300.0, limits=LIM)
    assert sit.conflicts()
    plan = avoid(sit, "qp-speed")
    assert plan.status is Status.OPTIMAL, plan.message
    _safe_everywhere(plan, sit)


def test_time_limit_is_honoured_with_several_intruders() -> None:
    sit = random_multi(3, 5, intruders=(5, 5))[0]
    plan = avoid(sit, "qp-speed", time_limit=1e-6)
    assert plan.status in (Status.NOT_FOUND, Status.INFEASIBLE)
    if plan.status is Status.NOT_FOUND:
        assert "time limit" in plan.message


# ----------------------------------------------------------------- zones
def _wall(x0: float, name: str = "wall") -> Zone:
    return Zone.polygon([(x0, -3000), (x0 + 1000, -3000), (x0 + 1000, 3000), (x0, 3000)], name=name)


@pytest.mark.parametrize(
    "zone", [_wall(5000.0), Zone.circle((6000.0, 300.0), 800.0, name="disc")], ids=["poly", "disc"]
)
def test_zone_across_the_path_is_infeasible_and_named(zone) -> None:
    sit = Situation(
        OWN, [Aircraft((3000, 8000), (0, -100), 500)], [zone], horizon=300.0, limits=LIM
    )
    plan = avoid(sit, "qp-speed")
    assert plan.status is Status.INFEASIBLE, plan.message
    assert f"zone {zone.name}" in plan.message and "lies across the path" in plan.message
    assert "slowest admissible profile" in plan.message


def test_a_zone_the_slowest_profile_never_reaches_is_respected() -> None:
    """The wall at 20 km: slowing to v_min keeps the own aircraft short of it for 300 s."""
    sit = Situation(OWN, [], [_wall(20_000.0)], horizon=300.0, limits=LIM)
    plan = avoid(sit, "qp-speed")
    assert plan.status is Status.OPTIMAL, plan.message
    _safe_everywhere(plan, sit)
    (zone,) = plan.manoeuvre.zones
    assert zone["stop"] == pytest.approx(19_500.0, abs=0.1)
    s_end = (plan.trajectory.position(300.0) - OWN.p) @ np.array([1.0, 0.0])
    assert s_end <= 19_500.0  # the true stop; the sampled one is 1 cm earlier (buffer)


def test_zone_footprint_is_exact() -> None:
    """The footprint on the path against dense sampling of the signed distance."""
    u = np.array([1.0, 0.0])
    rng = np.random.default_rng(3)
    zones = [z for s in zones_suite() for z in s.zones]
    for z in zones:
        for _ in range(3):
            origin = np.array([0.0, rng.uniform(-8000, 8000)])
            rho = rng.uniform(100.0, 1500.0)
            fp = problem.zone_footprint(z, origin, u, rho)
            s = np.linspace(-5000.0, 40_000.0, 90_001)
            inside = z.signed_distance(origin + s[:, None] * u) < rho
            pred = np.zeros_like(inside)
            for lo, hi in fp:
                pred |= (s > lo) & (s < hi)
            # agreement except within one sample of an interval end
            near = np.zeros_like(inside)
            for lo, hi in fp:
                near |= (np.abs(s - lo) < 1.0) | (np.abs(s - hi) < 1.0)
            assert np.all((pred == inside) | near), (z.name, rho)


def test_zones_suite_plans_are_certified_or_proven() -> None:
    for sit in zones_suite():
        plan = avoid(sit, "qp-speed")
        assert plan.status in (Status.OPTIMAL, Status.FEASIBLE, Status.INFEASIBLE), plan.message
        if plan.status.safe:
            _safe_everywhere(plan, sit)
        else:
            assert "(proof)" in plan.message


def test_a_zone_on_a_long_horizon_holds_on_the_held_tail() -> None:
    """9000 s: the grid stops at 4000 s and the speed is held; the zone's row is at the
    horizon (s(H) = s_N + v_N (H - t_end)), and the own aircraft can stop (v_min = 0)."""
    zone = _wall(60_000.0, name="far")
    crossing = Aircraft((20_000, 20_000), (0, -100), 500)
    sit = Situation(OWN, [crossing], [zone], horizon=9000.0, limits=Limits(v_min=0.0))
    prob = problem.build_problem(sit, sit.limits)
    assert prob.tail > 0.0 and len(prob.zone_rows) == 1
    plan = avoid(sit, "qp-speed")
    assert plan.status is Status.OPTIMAL, plan.message
    _safe_everywhere(plan, sit)
    assert plan.trajectory.position(9000.0)[0] <= 59_500.0
