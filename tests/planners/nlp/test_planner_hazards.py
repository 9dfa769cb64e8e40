"""nlp-heading, nlp-path and scp-path against several hazards: intruders (Aircraft, Traffic),
circle and polygon zones; the search's records."""

from __future__ import annotations

import numpy as np
import pytest

from ptcot_opt import Aircraft, Situation, Status, Traffic, Trajectory, Zone, avoid, verify
from ptcot_opt.planners.multistart import Attempt, Round, Start
from ptcot_opt.planners.nlp.planner import NLPPath
from ptcot_opt.planners.nlp.search import plan_starts
from ptcot_opt.planners.nlp.setup import planning_window, setup, signature
from ptcot_opt.planners.nlp.starts import rule_deviations, side_combinations
from ptcot_opt.planning import Deadline
from ptcot_opt.situation import Limits

#: a generous time limit: these tests check certificates and records, not speed, and the
#: shared test machine may be loaded (the cvxpy build alone took 10 s at a load of 10)
LIMIT = 120.0
# the side combinations alone
NO_EXTRA = {
    "nominal_start": False,
    "nominal_fallback": False,
    "speed_start": False,
    "prune_ratio": None,
}


# --------------------------------------------------------------------------- situations
def crossing_with_zones() -> Situation:
    own = Aircraft((0.0, 0.0), (100.0, 0.0), 500.0, name="UAV")
    a = Aircraft((15_000.0, -12_000.0), (0.0, 80.0), 500.0, name="south")
    b = Traffic(
        Trajectory.from_waypoints(np.array([[26_000.0, 900.0], [5_000.0, 900.0]]), 100.0),
        500.0,
        name="head-on",
    )
    zones = [
        Zone.circle((9_000.0, -2_500.0), 1_200.0, name="hill"),
        Zone.polygon([(19_000, -3_000), (22_000, -3_000), (20_500, -500)], name="tri"),
    ]
    return Situation(own, [a, b], zones, horizon=300.0, limits=Limits(v_min=50, v_max=200))


@pytest.fixture(scope="module")
def situation() -> Situation:
    sit = crossing_with_zones()
    assert {c.name for c in sit.conflicts()} >= {"south", "head-on"}
    return sit


def test_setup_has_one_constraint_per_hazard(situation: Situation) -> None:
    s = setup(situation, situation.limits, 60, 200.0)
    assert [d.name for d in s.discs] == ["south", "head-on", "hill"]
    assert [p.name for p in s.pieces] == ["tri"]
    assert len(s.chord_margins) == 4 and all(m > 0 for m in s.chord_margins)
    assert s.T == planning_window(situation) == 300.0


@pytest.mark.parametrize("method", ["nlp-heading", "nlp-path", "scp-path"])
def test_every_hazard_certified(situation: Situation, method: str) -> None:
    plan = avoid(situation, method, n_steps=60, time_limit=LIMIT)
    assert plan.status in (Status.LOCALLY_OPTIMAL, Status.FEASIBLE), plan.message
    cert = verify(plan.trajectory, situation)
    assert plan.safe and cert.ok
    assert [h.name for h in cert.hazards] == ["south", "head-on", "hill", "tri"]
    man = plan.manoeuvre
    assert [p["hazard"] for p in man.passes] == ["south", "head-on", "hill", "tri"]
    assert all(p["side"] in (-1, 0, 1) and p["clearance"] >= 0 for p in man.passes)
    assert len(man.margins) == 4 and man.margin == max(man.margins)
    # one record per start: its label, status and objective, and the class it started from
    for rec in man.sides:
        assert {"warm_start", "status", "objective", "class"} <= set(rec)
    best = min(r["objective"] for r in man.sides if r["certified"])
    assert plan.objective == pytest.approx(best)
    # dense sampling agrees with the exact certificate
    t = np.linspace(0.0, situation.horizon, 6001)
    p = plan.trajectory.position(t)
    for i in range(2):
        q = situation.intruder_trajectory(i).position(t)
        assert np.hypot(*(p - q).T).min() >= situation.separation_to(i) - 1e-6
    for z in situation.zones:
        assert z.clearance(p, situation.own.radius).min() >= -1e-6


def test_side_combinations_are_the_starts(situation: Situation) -> None:
    """One start per homotopy class: every side combination is solved or merged into the
    solved one whose warm start passes every hazard on the same sides."""
    plan = avoid(situation, "nlp-path", n_steps=60, time_limit=LIMIT, **NO_EXTRA)
    labels = [r["warm_start"] for r in plan.manoeuvre.sides]
    k = len({c.index for c in situation.conflicts()})
    assert len(set(labels)) == len(labels)
    for rec in plan.manoeuvre.sides:  # every hazard in conflict has a side in the label
        assert len(rec["class"]) == k and all(c["side"] in (-1, 1) for c in rec["class"])
    classes = {c["class"]: c for c in plan.manoeuvre.classes}
    assert len(classes) == 2**k  # every combination has a record, with its turn sides
    assert all(len(c["sides"]) == k for c in classes.values())
    solved = {lab for lab, c in classes.items() if c["solved"]}
    merged = {lab: c["same_as"] for lab, c in classes.items() if c["status"] == "same-class"}
    assert solved == set(labels) and solved.isdisjoint(merged)
    assert len(solved) + len(merged) == 2**k and set(merged.values()) <= solved
    # a merged combination's warm start passes every hazard as the one solved for it
    limits = situation.limits
    s = setup(situation, limits, 60, limits.speed_bounds(situation.own.speed)[1])
    combos = {lab: flight for lab, flight, _ in side_combinations(
        situation, rule_deviations(situation, limits))}  # fmt: skip
    for lab, other in merged.items():
        assert signature(s, combos[lab]) == signature(s, combos[other])
    sigs = [signature(s, combos[lab]) for lab in solved]
    assert len(set(sigs)) == len(sigs)  # the solved ones are distinct classes
    o = NLPPath.options.parse(NO_EXTRA)
    made = plan_starts(situation, limits, s, o, Deadline(60.0), speed_class=True)
    assert {x.label for x in made.starts} == solved
    few = avoid(situation, "nlp-path", n_steps=60, time_limit=LIMIT, max_classes=1, **NO_EXTRA)
    assert len(few.manoeuvre.sides) == 1  # one class
    same = [c for c in few.manoeuvre.classes if c["status"] == "same-class"]
    assert few.stats.extra["classes_skipped"] == 2**k - 1 - len(same)


def test_polygon_across_the_path() -> None:
    """A square zone straddling the nominal path: the plan goes round it."""
    own = Aircraft((0.0, 0.0), (100.0, 0.0), 300.0)
    box = Zone.polygon([(12_000, -1_500), (15_000, -1_500), (15_000, 2_500), (12_000, 2_500)])
    sit = Situation(own, (), [box], horizon=300.0, limits=Limits(v_min=50, v_max=200))
    for method in ("nlp-heading", "nlp-path"):
        plan = avoid(sit, method, n_steps=60, time_limit=LIMIT)
        assert plan.safe, plan.message
        assert plan.manoeuvre.passes[0]["side"] == -1  # round the shorter side: the south
        y = plan.trajectory.position(np.linspace(0, 300, 601))[:, 1]
        assert y.min() < -1_500 - 300 + 1e-6


def test_zone_with_margin_and_limits_margin() -> None:
    own = Aircraft((0.0, 0.0), (100.0, 0.0), 300.0)
    disc = Zone.circle((15_000, 200), 1_000, margin=200.0)
    sit = Situation(own, (), [disc], horizon=300.0, limits=Limits(margin=100.0))
    plan = avoid(sit, "nlp-path", n_steps=60, time_limit=LIMIT)
    assert plan.safe
    d = np.hypot(*(plan.trajectory.position(np.linspace(0, 300, 3001)) - (15_000, 200)).T)
    assert d.min() >= 1_000 + 200 + 300 + 100 - 1.0  # the planning margin is kept too


# --------------------------------------------------------------------------- records
def test_tuple_margins_in_the_summary() -> None:
    from ptcot_opt import scenarios

    enc = scenarios.thesis("5.1", 1)
    traj = enc.nominal()
    rnd = Round(Status.FEASIBLE, "x", traj, verify(traj, enc), 1.0)
    a = Attempt(Start("s"), rnd, 1, (3.0, 5.0), 0, 0.0, False)
    rec = a.summary()
    assert rec["margin"] == 5.0 and rec["margins"] == [3.0, 5.0]
    assert Attempt(Start("s"), rnd, 1, 2.0, 0, 0.0, False).summary()["margin"] == 2.0


# --------------------------------------------------------------------------- the search
def test_default_starts_and_class_records() -> None:
    """nlp-path starts from every side combination and qp-speed's profile, with the nominal
    path as a last resort (not needed here); nlp-heading from the combinations and the
    nominal path; the plan records every class."""
    from ptcot_opt import scenarios

    enc = scenarios.thesis("5.1", 1)
    for method, want, last in (
        ("nlp-path", ["thesis", "mirror", "qp-speed"], ["nominal"]),
        ("nlp-heading", ["thesis", "mirror", "nominal"], []),
    ):
        plan = avoid(enc, method, n_steps=60, time_limit=LIMIT)
        assert plan.safe, plan.message
        man = plan.manoeuvre
        assert sorted(r["warm_start"] for r in man.sides) == sorted(want)
        assert [c["class"] for c in man.classes][2:] == want[2:] + last
        assert {c["class"] for c in man.classes} == set(want + last)
        for c in man.classes:
            if c["class"] in last:  # a certified plan was found: the last resort is not solved
                assert not c["solved"] and c["status"] == "skipped"
                continue
            assert c["solved"] and c["status"] in ("locally-optimal", "feasible")
        best = min(c["objective"] for c in man.classes if c["objective"] is not None)
        assert plan.objective == pytest.approx(best)
    # with nominal_start the nominal path is a start like the others
    plan = avoid(enc, "nlp-path", n_steps=60, time_limit=LIMIT, nominal_start=True)
    assert "nominal" in [r["warm_start"] for r in plan.manoeuvre.sides]
    off = avoid(enc, "nlp-path", n_steps=60, time_limit=LIMIT, **NO_EXTRA)
    assert [c["class"] for c in off.manoeuvre.classes] in (
        ["thesis", "mirror"],
        ["mirror", "thesis"],
    )


def test_fatrop_breakdown_falls_back_to_ipopt(monkeypatch: pytest.MonkeyPatch) -> None:
    """A start on which fatrop's line search breaks down is solved again by IPOPT while no
    plan is certified, or when fatrop stopped below the best certified objective."""
    from dataclasses import replace

    from ptcot_opt import scenarios
    from ptcot_opt.solvers import casadi as casadi_

    real = casadi_.solve

    def broken(built, **kw):  # type: ignore[no-untyped-def]
        res = real(built, **kw)
        if built.backend == "fatrop":
            return replace(res, status=Status.SOLVER_ERROR, raw_status="LineSearchFailed")
        return res

    monkeypatch.setattr(casadi_, "solve", broken)
    enc = scenarios.thesis("5.1", 1)
    kw = {"n_steps": 60, "time_limit": LIMIT, "nominal_start": False, "speed_start": False}
    plan = avoid(enc, "nlp-path", **kw)
    assert plan.safe, plan.message
    first, *rest = plan.manoeuvre.sides
    assert first["raw_status"].startswith("fatrop LineSearchFailed, then IPOPT ")
    best = first["objective"]
    for rec in rest:
        raw = rec["raw_status"]
        if raw.startswith("fatrop LineSearchFailed, then IPOPT "):
            continue  # re-solved: fatrop had stopped below the best certified objective
        assert raw == ("LineSearchFailed (not re-solved by IPOPT: no better than a certified plan)")
        assert rec["objective"] >= best
    off = avoid(enc, "nlp-path", fallback=False, **kw)
    assert not off.safe and off.status is Status.SOLVER_ERROR
    assert {r["raw_status"] for r in off.manoeuvre.sides} == {"LineSearchFailed"}


def test_estimate_prunes_side_combinations_of_several_hazards() -> None:
    """With several hazards a side combination whose estimate exceeds prune_ratio times the
    best certified objective is not solved (recorded ``pruned``); prune_ratio=None solves
    every class."""
    from ptcot_opt.suites import random_multi

    sit = random_multi(6, 0, intruders=(5, 5))[5]  # qp-speed's class certifies early
    kw = {"n_steps": 60, "time_limit": LIMIT}
    plan = avoid(sit, "nlp-path", **kw)
    assert plan.safe, plan.message
    pruned = [c for c in plan.manoeuvre.classes if c["status"] == "pruned"]
    assert pruned and all(not c["solved"] for c in pruned)
    for c in pruned:  # pruned against the best so far, which is >= the final best
        assert c["estimate"] > 100.0 * plan.objective
    every = avoid(sit, "nlp-path", prune_ratio=None, **kw)
    assert not [c for c in every.manoeuvre.classes if c["status"] == "pruned"]
    assert {c["class"] for c in pruned} <= {
        c["class"] for c in every.manoeuvre.classes if c["solved"]
    }
    assert every.objective <= plan.objective * (1 + 1e-9)


def test_signature_says_on_which_side_each_hazard_is_passed() -> None:
    """One sign per hazard, as ``passes`` reports a plan's: a flight north of a circle zone
    and one south of it are opposite classes; through its centre, no side (0); a polygon by
    its pieces' centres."""
    own = Aircraft((0.0, 0.0), (100.0, 0.0), 100.0)
    disc = Zone.circle((15_000.0, 0.0), 500.0)
    box = Zone.polygon([(20_000, 3_000), (22_000, 3_000), (22_000, 5_000), (20_000, 5_000)])
    sit = Situation(own, (), [disc, box], horizon=300.0, limits=Limits(v_min=50, v_max=200))
    s = setup(sit, sit.limits, 60, 200.0)

    def shifted(dy: float) -> Trajectory:
        return Trajectory.from_aircraft(Aircraft((0.0, dy), (100.0, 0.0), 100.0), 300.0)

    north, south, through = (signature(s, shifted(dy)) for dy in (1_500.0, -1_500.0, 0.0))
    assert len(north) == len(s.hazards) == 2
    assert north[0] == -south[0] != 0 and through[0] == 0
    assert north[1] == south[1] == through[1] == -1  # the box is north of all three
    # the sign convention of passes(): +1 counter-clockwise about the hazard
    plan = avoid(sit, "nlp-path", n_steps=60, time_limit=LIMIT)
    assert plan.safe, plan.message
    sides = [p["side"] for p in plan.manoeuvre.passes]
    assert sides == list(signature(s, plan.trajectory))


def test_fifteen_intruders_keep_the_time_limit() -> None:
    from ptcot_opt import avoid, suites

    plan = avoid(suites.super_conflict(16), "nlp-path", time_limit=3.0)
    assert "before the first solve" not in plan.message
    assert plan.stats.total_time < 3.0 + 5.0  # the limit, plus one solve's overrun at most
