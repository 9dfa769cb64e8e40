"""``kinematics``: the heading and track conventions, Aircraft's fields, and Trajectory's
evaluation, errors and constant-velocity tail."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptcot_opt import (
    Aircraft,
    ScenarioError,
    Trajectory,
    detect,
    heading_to_track,
    track_to_heading,
)
from ptcot_opt.kinematics import velocity_from_heading, velocity_from_track


def test_bad_aircraft_fields() -> None:
    with pytest.raises(ScenarioError, match="radius"):
        Aircraft((0, 0), (1, 0), -1.0)
    with pytest.raises(ScenarioError, match="radius"):
        Aircraft((0, 0), (1, 0), 0.0)
    with pytest.raises(ScenarioError, match="position"):
        Aircraft((0, math.nan), (1, 0), 1.0)
    with pytest.raises(ScenarioError, match="velocity"):
        Aircraft((0, 0), (1, 0, 0), 1.0)
    with pytest.raises(ScenarioError, match="acceleration"):
        Aircraft((0, 0), (1, 0), 1.0, acceleration=(math.inf, 0))
    with pytest.raises(ScenarioError, match="position"):
        Aircraft("ab", (1, 0), 1.0)  # type: ignore[arg-type]


def test_tail_after_last_breakpoint_has_no_acceleration() -> None:
    """Regression: the window that starts at the last finite breakpoint is the constant-
    velocity tail; it must not inherit the last segment's acceleration."""
    traj = Trajectory.from_controls((0.0, 0.0), (100.0, 0.0), [0.0, 10.0], [[-5.0, 0.0]])
    # after t = 10 s: x = 750 m, speed 50 m/s, no more deceleration
    np.testing.assert_allclose(traj.position(10.0), [750.0, 0.0])
    np.testing.assert_allclose(traj.velocity([10.0, 50.0]), [[50.0, 0.0], [50.0, 0.0]])
    np.testing.assert_allclose(traj.acceleration(10.0), [0.0, 0.0])
    # a static intruder at x = 2750: reached at t = 50 s by the tail (a deceleration lasting
    # forever would stop the aircraft at x = 1000 m, 1750 m short, and report no conflict)
    other = Aircraft((2750.0, 0.0), (0.0, 0.0), 50.0)
    c = detect(traj, other, 100.0, radius_a=50.0)
    assert c.conflict
    assert c.t_intercept == pytest.approx(50.0)


def test_trajectory_basics_and_errors() -> None:
    traj = Trajectory.from_waypoints([(0, 0), (100, 0), (100, 100)], 10.0)
    np.testing.assert_allclose(
        traj.position([0.0, 5.0, 10.0, 15.0, 30.0]),
        [[0, 0], [50, 0], [100, 0], [100, 50], [100, 200]],
    )
    np.testing.assert_allclose(traj.velocity(25.0), [0.0, 10.0])
    assert traj.waypoints.shape == (3, 2)
    assert len(traj.segments) == 2
    assert traj.length(0.0, 20.0) == pytest.approx(200.0)
    with pytest.raises(ScenarioError, match="t"):
        traj.position(-1.0)
    with pytest.raises(ScenarioError, match="join"):
        Trajectory(
            t=np.array([0.0, 1.0, 2.0]),
            p=np.array([[0, 0], [5, 5]]),
            v=np.array([[1, 0], [1, 0]]),
            a=np.zeros((2, 2)),
        )
    with pytest.raises(ScenarioError, match="increasing"):
        Trajectory(
            t=np.array([0.0, 0.0]), p=np.zeros((1, 2)), v=np.zeros((1, 2)), a=np.zeros((1, 2))
        )


def test_heading_conventions() -> None:
    assert heading_to_track(0.0) == 90.0  # east
    assert heading_to_track(-90.0) == 180.0  # south
    assert track_to_heading(0.0) == 90.0  # north
    assert track_to_heading(270.0) == 180.0  # west
    for h in (-179.0, -90.0, 0.0, 33.3, 90.0, 180.0):
        assert track_to_heading(heading_to_track(h)) == pytest.approx(h)
    vx, vy = velocity_from_heading(100, -90)
    assert (vx, vy) == pytest.approx((0.0, -100.0))
    assert velocity_from_track(100, 180) == pytest.approx((0.0, -100.0))
    ac = Aircraft.from_track((0, 0), 100, 90, 10)
    assert ac.velocity == pytest.approx((100.0, 0.0))
    assert ac.heading_deg == pytest.approx(0.0) and ac.track_deg == pytest.approx(90.0)
