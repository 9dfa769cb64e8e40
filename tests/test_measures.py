"""``ptcot_opt.measures``: the plan measures against known answers (a dog-leg of known
geometry, a speed change, the nominal flight)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptcot_opt import Aircraft, Situation
from ptcot_opt.kinematics import Trajectory
from ptcot_opt.measures import cross_track, measure, path_length

# own flies east at 100 m/s; its goal, 30 km ahead, is reached at 300 s on the nominal path
OWN = Aircraft((0.0, 0.0), (100.0, 0.0), 500.0)
FAR = Aircraft((0.0, 90_000.0), (0.0, 100.0), 500.0)  # never near
SIT = Situation(OWN, [FAR], horizon=400.0, goal=(30_000.0, 0.0))


def test_the_nominal_flight_measures_nothing() -> None:
    m = measure(SIT.nominal(), SIT)
    assert (m.max_cross_track, m.side, m.delay, m.extra_path_length) == (0.0, 0, 0.0, 0.0)
    assert m.arrival_time == pytest.approx(300.0) and m.delay_at == "goal"
    assert m.speed_min == m.speed_max == pytest.approx(100.0)
    assert (m.instantaneous_turns, m.velocity_jumps, m.control_effort) == (0, 0, 0.0)


def test_a_dog_leg_to_the_left() -> None:
    """(0, 0) -> (10 km, 1 km) -> (30 km, 0) at 100 m/s: 1 km to the left, back on the route at
    the goal, the legs' extra length, and the delay it costs."""
    traj = Trajectory.from_waypoints([(0.0, 0.0), (10_000.0, 1_000.0), (30_000.0, 0.0)], 100.0)
    m = measure(traj, SIT)
    legs = math.hypot(10_000.0, 1_000.0) + math.hypot(20_000.0, 1_000.0)
    assert m.max_cross_track == pytest.approx(1_000.0, rel=1e-12) and m.side == 1
    assert cross_track(traj, SIT) == (pytest.approx(1_000.0, rel=1e-12), 1)
    assert m.arrival_time == pytest.approx(legs / 100.0, rel=1e-9)
    assert m.delay == pytest.approx(legs / 100.0 - 300.0, rel=1e-9) and m.delay_at == "goal"
    assert m.extra_path_length == pytest.approx(legs - 30_000.0, rel=1e-9)
    assert m.final_cross_track == pytest.approx(0.0, abs=1e-6)
    assert m.speed_min == pytest.approx(100.0) and m.speed_max == pytest.approx(100.0)
    # two corners: at t = 0 (the first leg leaves the nominal heading) and at the waypoint
    assert m.instantaneous_turns == 2 and m.peak_turn_rate == 0.0 and math.isinf(m.turn_rate)
    turn = math.atan2(1.0, 10.0) + math.atan2(1.0, 20.0)
    assert m.max_heading_jump == pytest.approx(turn, rel=1e-9)
    # mirrored: the same numbers on the right
    mirror = Trajectory(traj.t, traj.p * (1.0, -1.0), traj.v * (1.0, -1.0), traj.a, "m")
    assert cross_track(mirror, SIT) == (pytest.approx(1_000.0, rel=1e-12), -1)


def test_a_speed_change_is_a_delay_without_cross_track() -> None:
    """Slow to 80 m/s at 1 m/s² for 20 s, hold 80 s, speed back up for 20 s: the lag is the
    area between the speed profiles, 20·10 + 20·80 + 20·10 = 2,000 m, i.e. 20 s at 100 m/s."""
    t = np.array([0.0, 20.0, 100.0, 120.0, math.inf])
    p = np.array([[0.0, 0.0], [1_800.0, 0.0], [8_200.0, 0.0], [10_000.0, 0.0]])
    v = np.array([[100.0, 0.0], [80.0, 0.0], [80.0, 0.0], [100.0, 0.0]])
    a = np.array([[-1.0, 0.0], [0.0, 0.0], [1.0, 0.0], [0.0, 0.0]])
    traj = Trajectory(t, p, v, a, "slow")
    m = measure(traj, SIT)
    assert m.max_cross_track == 0.0 and m.side == 0
    assert m.delay == pytest.approx(20.0, rel=1e-9) and m.delay_at == "goal"
    assert m.speed_min == pytest.approx(80.0) and m.speed_max == pytest.approx(100.0)
    assert m.peak_acceleration == pytest.approx(1.0)
    assert m.control_effort == pytest.approx(40.0)  # 1 m/s² squared for 40 s
    assert m.extra_path_length == pytest.approx(0.0, abs=1e-6)
    assert path_length(traj, 120.0) == pytest.approx(10_000.0, rel=1e-12)
