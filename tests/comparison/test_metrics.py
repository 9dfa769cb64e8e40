"""Metrics of flown plans against hand-computed values (a 45° dog-leg, a speed dip, a turn)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptcot_opt import (
    Aircraft,
    Encounter,
    Limits,
    Plan,
    ScenarioError,
    Status,
    Trajectory,
    avoid,
    scenarios,
    verify,
)
from ptcot_opt.comparison import metrics as metrics_mod
from ptcot_opt.comparison.metrics import METRICS, plan_metrics, sampled_separation
from ptcot_opt.planning import NoManoeuvre

V = 100.0
L, D, W = 3000.0, 2000.0, 1500.0  # first leg, lateral offset, parallel leg (m)
GOAL = 20_000.0


def _encounter(intruder: Aircraft, horizon: float = 300.0, goal: float | None = GOAL) -> Encounter:
    own = Aircraft(position=(0.0, 0.0), velocity=(V, 0.0), radius=500.0, name="own")
    return Encounter(
        own=own,
        intruder=intruder,
        horizon=horizon,
        limits=Limits(v_min=50.0, v_max=200.0),
        name="hand",
        goal=None if goal is None else (goal, 0.0),
    )


def _plan(traj: Trajectory, status: Status = Status.FEASIBLE) -> Plan:
    return Plan(status, "hand-made", traj, NoManoeuvre(), None, method="hand")


def _dogleg() -> Trajectory:
    pts = [(0, 0), (L, 0), (L + D, D), (L + D + W, D), (L + 2 * D + W, 0), (GOAL + 10_000, 0)]
    return Trajectory.from_waypoints(np.array(pts, dtype=float), V)


# a stationary intruder D_SEP above the middle of the parallel leg: the minimum separation is
# D_SEP (closest to the parallel leg; the slanted legs are farther), rU + rT = 1000
D_SEP = 1500.0
STILL = Aircraft(position=(L + D + W / 2, D + D_SEP), velocity=(0.0, 0.0), radius=500.0)


def test_dogleg_numbers_by_hand():
    enc = _encounter(STILL)
    m = plan_metrics(enc, _plan(_dogleg()))
    extra = 2.0 * D * (math.sqrt(2.0) - 1.0)  # two 45° legs of length D√2 replace 2D
    assert m["required_separation"] == 1000.0
    assert m["min_separation"] == pytest.approx(D_SEP, abs=1e-6)
    assert m["separation_ratio"] == pytest.approx(1.5)
    assert m["certified"] is True and m["violates"] is False
    assert m["crosscheck_ok"] is True
    assert m["sampled_min_separation"] == pytest.approx(D_SEP, abs=1e-6)
    assert m["sampled_lower_bound"] <= m["min_separation"]
    assert m["max_cross_track"] == pytest.approx(D, abs=1e-9)
    assert m["extra_path_length"] == pytest.approx(extra, rel=1e-9)
    assert m["final_cross_track"] == pytest.approx(0.0, abs=1e-9)  # back on its route
    assert m["nominal_arrival_time"] == pytest.approx(GOAL / V)
    assert m["arrival_time"] == pytest.approx((GOAL + extra) / V)
    assert m["delay"] == pytest.approx(extra / V, rel=1e-9)
    assert m["delay_at"] == "goal"
    assert m["peak_speed_change"] == pytest.approx(0.0, abs=1e-9)
    # four instantaneous 45° turns: flagged, not a number
    assert m["peak_turn_rate_deg_s"] == "instantaneous"
    assert m["instantaneous_turns"] == 4
    assert m["max_heading_jump_deg"] == pytest.approx(45.0)
    assert m["peak_turn_rate_continuous_deg_s"] == 0.0
    # the first turn's equivalent rate: 45° over the mean of the adjacent legs' durations
    legs = np.array([L, D * math.sqrt(2.0), W, D * math.sqrt(2.0)]) / V
    want = max(45.0 / (0.5 * (legs[i] + legs[i + 1])) for i in range(3))
    assert m["polyline_turn_rate_deg_s"] == pytest.approx(want)
    assert m["control_effort"] == 0.0 and m["peak_acceleration"] == 0.0
    assert m["velocity_jumps"] == 4
    assert m["impulse_dv"] == pytest.approx(4 * 2 * V * math.sin(math.radians(22.5)))
    assert m["within_limits"] is False
    assert m["bounds_exceeded"] == "turn_rate_max (instant.) x4"
    assert set(METRICS) <= set(m)


def test_delay_at_the_horizon_when_the_goal_is_not_reached():
    # goal beyond the horizon for both: the along-track lag at H / v_nom
    enc = _encounter(STILL, horizon=150.0, goal=GOAL)
    m = plan_metrics(enc, _plan(_dogleg()))
    extra = 2.0 * D * (math.sqrt(2.0) - 1.0)
    assert m["arrival_time"] is None and m["delay_at"] == "horizon"
    assert m["delay"] == pytest.approx(extra / V, rel=1e-9)
    # length flown on [0, H] minus the along-track progress at H
    assert m["extra_path_length"] == pytest.approx(extra, rel=1e-9)
    # default goal (the nominal position at H): the nominal arrives at H, the dog-leg does not
    enc = _encounter(STILL, horizon=200.0, goal=None)
    m = plan_metrics(enc, _plan(_dogleg()))
    assert m["nominal_arrival_time"] == pytest.approx(200.0)
    assert m["arrival_time"] is None
    assert m["delay"] == pytest.approx(extra / V, rel=1e-9)


def test_offset_route_that_never_returns():
    # one 45° turn onto a parallel route D to the left: extra D(√2 - 1), still D off at the goal
    pts = np.array([(0, 0), (L, 0), (L + D, D), (GOAL + 10_000, D)], dtype=float)
    m = plan_metrics(_encounter(STILL), _plan(Trajectory.from_waypoints(pts, V)))
    assert m["max_cross_track"] == pytest.approx(D)
    assert m["final_cross_track"] == pytest.approx(D)
    assert m["extra_path_length"] == pytest.approx(D * (math.sqrt(2.0) - 1.0), rel=1e-9)
    assert m["delay"] == pytest.approx(D * (math.sqrt(2.0) - 1.0) / V, rel=1e-9)
    assert m["instantaneous_turns"] == 2


def test_speed_dip_numbers_by_hand():
    # decelerate at 1 m/s² for 10 s, accelerate back for 10 s: Δv 10 m/s, lost distance 100 m
    traj = Trajectory.from_controls(
        (0.0, 0.0), (V, 0.0), [0.0, 10.0, 20.0], [(-1.0, 0.0), (1.0, 0.0)]
    )
    enc = _encounter(STILL)
    m = plan_metrics(enc, _plan(traj))
    assert m["peak_speed_change"] == pytest.approx(10.0)
    assert m["speed_min"] == pytest.approx(90.0) and m["speed_max"] == pytest.approx(100.0)
    assert m["control_effort"] == pytest.approx(20.0)
    assert m["peak_acceleration"] == pytest.approx(1.0)
    assert m["delay"] == pytest.approx(1.0)
    assert m["max_cross_track"] == 0.0
    assert m["extra_path_length"] == pytest.approx(0.0, abs=1e-6)
    assert m["peak_turn_rate_deg_s"] == 0.0
    assert m["instantaneous_turns"] == 0 and m["velocity_jumps"] == 0
    assert m["within_limits"] is True


def test_continuous_turn_rate_is_a_number():
    # perpendicular acceleration 1 m/s² at 100 m/s: 0.01 rad/s at the start (the slowest point)
    traj = Trajectory.from_controls((0.0, 0.0), (V, 0.0), [0.0, 20.0], [(0.0, 1.0)])
    m = plan_metrics(_encounter(STILL), _plan(traj))
    assert m["peak_turn_rate_deg_s"] == pytest.approx(math.degrees(0.01))
    assert m["instantaneous_turns"] == 0
    assert m["control_effort"] == pytest.approx(20.0)
    # cross-track: ½ a t² at t = 20, then the tail flies on with vy = 20 m/s: exact up to H
    assert m["max_cross_track"] == pytest.approx(200.0 + 20.0 * 280.0)
    # abeam the goal (x = 20 km) at t = 200 s: 200 m + 20 m/s × 180 s off the route
    assert m["arrival_time"] == pytest.approx(200.0)
    assert m["final_cross_track"] == pytest.approx(200.0 + 20.0 * 180.0)


def test_a_final_accelerating_piece_ends_at_its_breakpoint():
    # regression: a window that starts at the last finite breakpoint is the constant-velocity
    # tail (Trajectory._locate), for the metrics and for the certificate alike
    traj = Trajectory.from_controls(
        (0.0, 0.0), (V, 0.0), [0.0, 10.0, 20.0], [(-1.0, 0.0), (1.0, 0.0)]
    )
    crossing = Aircraft(position=(15_000.0, 15_050.0), velocity=(0.0, -V), radius=500.0)
    enc = _encounter(crossing)
    m = plan_metrics(enc, _plan(traj))
    assert m["speed_max"] == pytest.approx(100.0)
    assert m["within_limits"] is True
    t = np.linspace(0.0, enc.horizon, 300_001)
    brute = np.hypot(*(traj.position(t) - enc.intruder_trajectory().position(t)).T).min()
    assert m["min_separation"] == pytest.approx(brute, abs=1e-3)
    assert m["certified"] is False and m["crosscheck_ok"] is True


def test_no_manoeuvre_is_all_zero_and_a_violation_is_seen_by_sampling():
    enc = scenarios.thesis("5.1", 1)
    m = plan_metrics(enc, _plan(enc.nominal(), Status.SOLVER_ERROR))
    assert m["max_cross_track"] == 0.0 and m["delay"] == pytest.approx(0.0, abs=1e-9)
    assert m["extra_path_length"] == pytest.approx(0.0, abs=1e-6)
    assert m["certified"] is False and m["violates"] is True
    assert m["min_separation"] == pytest.approx(0.0, abs=1e-6)
    assert m["sampled_min_separation"] == pytest.approx(0.0, abs=1e-3)
    assert m["crosscheck_ok"] is True


def test_crosscheck_catches_a_wrong_certificate(monkeypatch):
    enc = scenarios.thesis("5.1", 1)
    plan = avoid(enc, "thesis-position")
    real = verify

    def lying(*args, **kwargs):
        c = real(*args, **kwargs)
        return dataclasses.replace(
            c, ok=True, min_separation=c.min_separation + 50.0,
            min_clearance=c.min_clearance + 50.0, violations=(),
        )  # fmt: skip

    monkeypatch.setattr(metrics_mod, "verify", lying)
    m = plan_metrics(enc, plan)
    assert m["crosscheck_ok"] is False
    assert m["crosscheck_gap"] == pytest.approx(-50.0, abs=1e-3)

    def pessimist(*args, **kwargs):
        c = real(*args, **kwargs)
        return dataclasses.replace(
            c, ok=False, min_separation=c.min_separation - 50.0,
            min_clearance=c.min_clearance - 50.0, violations=(),
        )  # fmt: skip

    monkeypatch.setattr(metrics_mod, "verify", pessimist)
    assert plan_metrics(enc, plan)["crosscheck_ok"] is False


def test_thesis_position_metrics_match_its_manoeuvre():
    enc = scenarios.thesis("5.1", 3)
    plan = avoid(enc, "thesis-position")
    m = plan_metrics(enc, plan)
    man = plan.manoeuvre
    assert m["max_cross_track"] == pytest.approx(man.max_deviation, rel=1e-9)
    assert m["delay"] == pytest.approx(man.delay, rel=1e-6)
    assert m["extra_path_length"] == pytest.approx(2 * man.max_deviation * (math.sqrt(2) - 1))
    assert m["min_separation"] == pytest.approx(plan.certificate.min_separation)


def test_bad_arguments():
    enc = scenarios.thesis("5.1", 1)
    plan = avoid(enc, "thesis-position")
    with pytest.raises(ScenarioError, match="sample_dt"):
        plan_metrics(enc, plan, sample_dt=0.0)
    with pytest.raises(ScenarioError, match="plan"):
        plan_metrics(enc, "plan")  # type: ignore[arg-type]
    with pytest.raises(ScenarioError, match="encounter"):
        plan_metrics(plan, plan)  # type: ignore[arg-type]


@settings(max_examples=25)
@given(
    lateral=st.floats(300.0, 4000.0),
    x_int=st.floats(-3000.0, 12000.0),
    y_int=st.floats(-3000.0, 6000.0),
    heading=st.floats(-180.0, 180.0),
    speed=st.floats(0.0, 150.0),
)
def test_sampling_agrees_with_the_certificate(lateral, x_int, y_int, heading, speed):
    pts = [(0, 0), (L, 0), (L + lateral, lateral), (L + lateral + W, lateral),
           (L + 2 * lateral + W, 0), (GOAL, 0)]  # fmt: skip
    traj = Trajectory.from_waypoints(np.array(pts, dtype=float), V)
    intr = Aircraft.from_heading((x_int, y_int), speed, heading, 500.0)
    enc = _encounter(intr)
    cert = verify(traj, enc)
    smin, _t, lower = sampled_separation(enc, traj, 0.05)
    tol = 1e-6 * enc.required_separation
    assert lower - tol <= cert.min_separation <= smin + tol
    # brute force on a fine grid never finds a smaller distance than the certificate
    t = np.linspace(0.0, enc.horizon, 60001)
    brute = np.hypot(*(traj.position(t) - enc.intruder_trajectory().position(t)).T).min()
    assert cert.min_separation <= brute + tol
    assert smin <= brute + tol


def test_a_velocity_change_at_t0_is_an_instantaneous_turn_and_impulse() -> None:
    """A one-shot resolution (MVP-like) changes the encounter's velocity at t = 0."""
    enc = scenarios.thesis("5.1", 1)
    v = (V * math.cos(math.radians(20)), V * math.sin(math.radians(20)))
    traj = Trajectory.from_controls(enc.own.position, v, [0.0, 300.0], [[0.0, 0.0]])
    plan = Plan(Status.FEASIBLE, "jump at 0", traj, NoManoeuvre(), verify(traj, enc))
    m = plan_metrics(enc, plan)
    assert m["instantaneous_turns"] == 1
    assert m["peak_turn_rate_deg_s"] == "instantaneous"
    assert m["max_heading_jump_deg"] == pytest.approx(20.0)
    assert m["velocity_jumps"] == 1
    assert m["impulse_dv"] == pytest.approx(2 * V * math.sin(math.radians(10)))
    assert m["within_limits"] is False


def test_the_sampling_grid_is_capped():
    """A 1e9 s horizon at 0.05 s used to allocate 2e10 samples (MemoryError): now an error
    naming sample_dt and the smallest step allowed, before any allocation."""
    enc = scenarios.thesis("5.1", 1)
    plan = avoid(enc, "thesis-position")
    long = enc.replace(horizon=1e9)
    with pytest.raises(ScenarioError, match=r"^sample_dt: 0.05 s over T5.1-c1's 1e\+09 s horizon"):
        plan_metrics(long, plan)
    with pytest.raises(ScenarioError, match=r"use sample_dt >= 1e\+03"):
        sampled_separation(long, plan.trajectory)
    with pytest.raises(ScenarioError, match="sample_dt"):
        plan_metrics(enc, plan, sample_dt=1e-9)
    for bad in (math.nan, math.inf, -1.0, "0.05", True):
        with pytest.raises(ScenarioError, match="sample_dt: expected a positive number"):
            metrics_mod.check_sampling(enc, bad)
    # at the cap it still runs (and a coarse step is fine)
    dt = enc.horizon / (metrics_mod.MAX_SAMPLES - 1)
    assert metrics_mod.check_sampling(enc, dt) == dt
    assert plan_metrics(long, plan, sample_dt=1e4)["certified"] is True
