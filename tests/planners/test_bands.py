"""The ``bands-resolution`` planner: registered like every method, certified plans within the
limits on the thesis suite and on several hazards, the speed fallback, and honest statuses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bands_reference import DAIDALUS, INTRUDER, OWN
from ptcot_opt import (
    Aircraft,
    Encounter,
    FormulationError,
    Limits,
    Situation,
    Status,
    Zone,
    available_methods,
    avoid,
    scenarios,
)
from ptcot_opt.planners.bands import BandsPlanner, BandsResolution
from ptcot_opt.planning import Options, get_planner


def test_registered_with_declared_options() -> None:
    assert "bands-resolution" in available_methods()
    planner = get_planner("bands-resolution")
    assert isinstance(planner, BandsPlanner)
    assert isinstance(planner.options, Options)
    assert planner.multi_hazard is True
    assert set(planner.options) >= {"kinematic", "axis", "lookahead", "time_limit"}


@pytest.mark.parametrize(
    ("options", "match"),
    [({"nope": 1}, "nope"), ({"axis": "heading"}, "axis"), ({"resume_step": 0}, "resume_step")],
)
def test_bad_options_are_refused(options, match) -> None:
    with pytest.raises(FormulationError, match=match):
        avoid(DAIDALUS, "bands-resolution", **options)


def test_daidalus_encounter_turns_to_the_nearest_clear_track() -> None:
    plan = avoid(DAIDALUS, "bands-resolution")
    assert plan.status == Status.FEASIBLE and plan.safe
    man = plan.manoeuvre
    assert isinstance(man, BandsResolution) and man.axis == "track" and man.kinematic
    assert man.target == pytest.approx(man.edge + 0.1)  # right: the tie goes right
    assert plan.certificate is not None and not plan.certificate.exceeded
    # the instantaneous bands are (73.74, 106.26); flying a turn to their edge takes time, so
    # the plan is honest about what it flew (it may lose separation during the turn)
    inst = avoid(DAIDALUS, "bands-resolution", kinematic=False)
    assert inst.manoeuvre.edge == pytest.approx(106.2602047, abs=1e-6)  # type: ignore[attr-defined]
    assert inst.status in (Status.FEASIBLE, Status.UNCERTIFIED)
    assert inst.safe == (inst.status == Status.FEASIBLE)


@pytest.mark.parametrize("enc", scenarios.thesis_suite(), ids=lambda e: e.name)
def test_thesis_suite_is_resolved_within_the_limits(enc: Encounter) -> None:
    plan = avoid(enc, "bands-resolution")
    assert plan.status == Status.FEASIBLE, plan.message
    assert plan.safe
    assert plan.certificate is not None and plan.certificate.exceeded == ()
    man = plan.manoeuvre
    assert isinstance(man, BandsResolution)
    assert abs(man.change) <= math.degrees(enc.limits.max_heading_change)
    # back on the route: the cross-track offset is zero once the return is flown
    if math.isfinite(man.t_route) and man.t_route < enc.horizon:
        p = plan.trajectory.position(np.array([man.t_route, enc.horizon]))
        e = np.array(enc.own.velocity) / enc.own.speed
        off = (p - np.array(enc.own.position)) @ np.array([-e[1], e[0]])
        assert np.abs(off).max() < 1e-6


def test_several_hazards_and_zones() -> None:
    for sit in (scenarios.super_conflict(4), scenarios.zones_suite()[1]):
        plan = avoid(sit, "bands-resolution")
        assert plan.status == Status.FEASIBLE and plan.safe, plan.message
        assert plan.certificate is not None and plan.certificate.exceeded == ()


def test_speed_when_no_track_is_clear_within_max_heading_change() -> None:
    lim = Limits(max_heading_change=math.radians(5.0), v_min=50, v_max=200)
    enc = Encounter(OWN, INTRUDER, 300, lim)
    plan = avoid(enc, "bands-resolution")
    assert plan.status == Status.FEASIBLE and plan.safe, plan.message
    man = plan.manoeuvre
    assert isinstance(man, BandsResolution) and man.axis == "speed"
    ((lo, hi),) = man.bands
    assert man.target in (pytest.approx(lo - 0.1), pytest.approx(hi + 0.1))
    # and back to the current speed afterwards
    v_end = np.hypot(*plan.trajectory.velocity(enc.horizon))
    if math.isfinite(man.t_route) and man.t_route <= enc.horizon:
        assert v_end == pytest.approx(100.0)


def test_not_found_when_nothing_is_clear() -> None:
    # the circles touch in 0.1 s: no turn or speed change is fast enough
    close = Aircraft((-7_980, 10_000), (-100, 0), 1000)
    plan = avoid(Encounter(OWN, close, 300), "bands-resolution")
    assert plan.status == Status.NOT_FOUND
    assert "no clear track" in plan.message and "no clear speed" in plan.message


def test_infeasible_only_with_a_proof() -> None:
    lim = Limits(reaction_time=200.0)
    plan = avoid(Encounter(OWN, INTRUDER, 300, lim), "bands-resolution")
    assert plan.status == Status.INFEASIBLE
    assert "before the reaction time" in plan.message


def test_hold_when_straight_flight_is_already_clear() -> None:
    # the own aircraft accelerates into the conflict; flying straight at its current speed
    # clears it
    own = Aircraft((0, 0), (60, 0), 500, acceleration=(0.8, 0.0))
    slow = Aircraft((10_000, 3_000), (0, -30), 500)
    enc = Encounter(own, slow, 200)
    assert enc.conflicts()
    plan = avoid(enc, "bands-resolution")
    man = plan.manoeuvre
    assert isinstance(man, BandsResolution)
    assert man.axis == "hold" and plan.safe


def test_same_input_same_plan_and_a_small_time_limit_is_honoured() -> None:
    a = avoid(DAIDALUS, "bands-resolution")
    b = avoid(DAIDALUS, "bands-resolution")
    ts = np.linspace(0, 300, 301)
    assert np.array_equal(a.trajectory.position(ts), b.trajectory.position(ts))
    plan = avoid(DAIDALUS, "bands-resolution", time_limit=1e-4)
    assert plan.status in (Status.NOT_FOUND, Status.FEASIBLE)
    if plan.status == Status.NOT_FOUND:
        assert "time limit" in plan.message


def test_a_zone_ahead_is_avoided() -> None:
    own = Aircraft((0, 0), (100, 0), 200)
    sit = Situation(own, (), [Zone.circle((12_000, 500), 2_000, name="disc")], horizon=300)
    plan = avoid(sit, "bands-resolution")
    assert plan.status == Status.FEASIBLE and plan.safe
    assert plan.manoeuvre.bands  # type: ignore[attr-defined]
