"""thesis (Fig 4.18): accelerate, else decelerate, else the position change; reasons; errors."""

from __future__ import annotations

import json
import time

import pytest

from ptcot_opt import Aircraft, Encounter, FormulationError, Limits, Status, avoid, scenarios
from ptcot_opt.certify import verify
from ptcot_opt.planners.rules.position import PositionChange
from ptcot_opt.planners.rules.selection import BRANCH_ORDER, Selection, ThesisSelection
from ptcot_opt.planners.rules.speed_command import SpeedChange

CASES = [(t, c) for t in ("5.1", "5.5") for c in range(1, 6)]
# Table 5.1: acceleration (§5.3.1); Table 5.5: deceleration (§5.3.2) where acceleration within
# v_max = 250 m/s cannot clear, i.e. cases 1, 2, 5 (see test_speed.py and REPRODUCTION.md)
EXPECTED = {("5.1", c): "accelerate" for c in range(1, 6)} | {
    ("5.5", 1): "decelerate",
    ("5.5", 2): "decelerate",
    ("5.5", 3): "accelerate",
    ("5.5", 4): "accelerate",
    ("5.5", 5): "decelerate",
}


@pytest.fixture(scope="module")
def plans():
    return {(t, c): avoid(scenarios.thesis(t, c), "thesis") for t, c in CASES}


@pytest.mark.parametrize(("table", "case"), CASES)
def test_thesis_cases(table, case, plans) -> None:
    enc = scenarios.thesis(table, case)
    plan = plans[(table, case)]
    assert plan.status is Status.FEASIBLE and plan.safe, plan.message
    assert verify(plan.trajectory, enc).ok
    sel = plan.manoeuvre
    assert isinstance(sel, Selection)
    assert sel.branch == EXPECTED[(table, case)]
    assert isinstance(sel.chosen, SpeedChange) and sel.chosen.branch == sel.branch
    assert sel.tried == BRANCH_ORDER[: BRANCH_ORDER.index(sel.branch) + 1]
    assert set(sel.reasons) == set(sel.tried[:-1])
    if sel.branch == "decelerate":
        assert sel.reasons["accelerate"].startswith("accelerate: no profile of this branch")
        assert "proof" in sel.reasons["accelerate"]
        assert "v_max=250" in sel.reasons["accelerate"]
        assert "accelerate rejected" not in plan.message and "rejected: accelerate" in plan.message
    # the same trajectory as thesis-speed with the same branch
    direct = avoid(enc, "thesis-speed", branch=sel.branch)
    assert direct.manoeuvre.t1 == sel.chosen.t1 and direct.manoeuvre.t_stop == sel.chosen.t_stop
    d = json.loads(json.dumps(sel.as_dict()))
    assert d["kind"] == "selection" and d["chosen"]["kind"] == "speed-change"
    assert plan.stats.raw_status == sel.branch and set(plan.stats.extra["branch_time"]) == set(
        sel.tried
    )


def test_tight_speed_limits_fall_through_to_the_position_change() -> None:
    enc = scenarios.thesis("5.1", 1)
    lim = Limits(v_min=99.0, v_max=101.0)
    plan = avoid(enc, "thesis", limits=lim)
    assert plan.status is Status.FEASIBLE and plan.safe, plan.message
    sel = plan.manoeuvre
    assert sel.branch == "position" and isinstance(sel.chosen, PositionChange)
    assert sel.tried == BRANCH_ORDER
    assert "v_max=101" in sel.reasons["accelerate"] and "v_min=99" in sel.reasons["decelerate"]
    # the position branch is the thesis-position command itself (Table 5.3's t1 = 63.04 s)
    pos = avoid(enc, "thesis-position", limits=lim)
    assert sel.chosen.t1 == pos.manoeuvre.t1 == pytest.approx(63.0448, abs=1e-4)
    assert plan.trajectory.n_segments == pos.trajectory.n_segments
    # the plane figure draws the chosen dog-leg's control points through the Selection
    assert set(sel.control_points()) == set(pos.manoeuvre.control_points())
    assert sel.key_times() == pos.manoeuvre.key_times()


def test_speed_limits_at_the_nominal_speed_fall_through() -> None:
    """v_max = v_min bounds around the nominal speed exclude both speed commands outright."""
    enc = scenarios.thesis("5.5", 3)
    plan = avoid(enc, "thesis", limits=Limits(v_min=200.0, v_max=200.5))
    sel = plan.manoeuvre
    assert sel.branch == "position" and plan.safe
    assert "already at or beyond v_min=200" in sel.reasons["decelerate"]


def test_accelerating_own_aircraft_uses_the_position_change() -> None:
    enc = scenarios.thesis("5.1", 3)
    own = enc.own.replace(acceleration=(0.05, 0.0))
    enc = enc.replace(own=own)
    assert enc.conflict().conflict
    plan = avoid(enc, "thesis")
    sel = plan.manoeuvre
    assert sel.branch == "position", plan.message
    assert all("constant-velocity" in sel.reasons[b] for b in ("accelerate", "decelerate"))


def test_nothing_suitable_is_infeasible_with_every_reason() -> None:
    enc = scenarios.thesis("5.1", 1)
    plan = avoid(enc, "thesis", limits=enc.limits.replace(reaction_time=90.0))
    assert plan.status is Status.INFEASIBLE and not plan.safe
    sel = plan.manoeuvre
    assert sel.branch == "none" and sel.tried == BRANCH_ORDER
    assert set(sel.reasons) == set(BRANCH_ORDER)
    assert plan.message.startswith("no command of Fig 4.18 is suitable")
    assert "reaction_time=90" in plan.message and "position:" in plan.message
    json.dumps(sel.as_dict())


def test_no_conflict() -> None:
    enc = scenarios.thesis("3.2", 1)
    assert not enc.conflict().conflict
    plan = avoid(enc, "thesis")
    assert plan.status is Status.NO_CONFLICT


def test_options_reach_the_commands() -> None:
    enc = scenarios.thesis("5.1", 5)
    plan = avoid(enc, "thesis", a_cap=2.0)  # acceleration needs 3 m/s² (test_speed.py)
    sel = plan.manoeuvre
    assert sel.branch == "decelerate" and "increments up to 2 m/s²" in sel.reasons["accelerate"]
    plan = avoid(enc, "thesis", a_cap=2.0, limits=enc.limits.replace(v_min=95.0))
    sel = plan.manoeuvre
    assert sel.branch == "position" and sel.chosen.side == "left"
    right = avoid(enc, "thesis", a_cap=2.0, side="right", limits=enc.limits.replace(v_min=95.0))
    assert right.manoeuvre.chosen.side == "right"


def test_the_speed_commands_take_the_limits_bound_when_asked() -> None:
    """accel_bound reaches both speed commands of Fig 4.18: with "limits" the acceleration
    branch tries increments up to a_max = 2 m/s² only, as a_cap=2 does."""
    enc = scenarios.thesis("5.1", 5)
    assert avoid(enc, "thesis").manoeuvre.branch == "accelerate"  # at 3 m/s², above a_max
    plan = avoid(enc, "thesis", accel_bound="limits")
    capped = avoid(enc, "thesis", a_cap=2.0)
    assert plan.manoeuvre.branch == capped.manoeuvre.branch == "decelerate"
    assert plan.message == capped.message and not plan.certificate.exceeded


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("accel_bound", "g"),
        ("a_step", -1.0),
        ("a_cap", 0.1),
        ("step", 0.0),
        ("side", "up"),
        ("delta_theta_deg", 120.0),
        ("branch", "accelerate"),  # a thesis-speed option, not a thesis one
    ],
)
def test_bad_options_raise_formulation_error(option, value) -> None:
    with pytest.raises(FormulationError, match=option):
        avoid(scenarios.thesis("5.1", 1), "thesis", **{option: value})


def test_planner_object() -> None:
    p = ThesisSelection()
    assert p.name == "thesis"
    plan = avoid(scenarios.thesis("5.1", 2), p)
    assert plan.method == "thesis" and plan.manoeuvre.branch == "accelerate"
    assert avoid(scenarios.thesis("5.1", 2)).method == "thesis"  # the default method


def test_near_tangent_head_on_finishes_quickly() -> None:
    """issue 11 item 2: both speed branches are proven infeasible at once (they used to search
    for minutes); the position change then solves it."""
    own = Aircraft((0.0, 0.0), (100.0, 0.0), 1000.0)
    intr = Aircraft((20_000.0, 2000.0 * (1.0 - 1e-7)), (-100.0, 0.0), 1000.0)
    enc = Encounter(own, intr, 300.0)
    t0 = time.perf_counter()
    plan = avoid(enc, "thesis")
    assert time.perf_counter() - t0 < 5.0  # generous: it used to take minutes
    assert plan.safe and plan.manoeuvre.branch == "position", plan.message
    for b in ("accelerate", "decelerate"):
        assert "proof" in plan.manoeuvre.reasons[b]


def test_time_limit_is_honoured_and_not_found_is_not_infeasible() -> None:
    plan = avoid(scenarios.thesis("5.1", 1), "thesis", time_limit=1e-6)
    assert plan.status is Status.NOT_FOUND
    assert "time limit of 1e-06 s reached" in plan.message
