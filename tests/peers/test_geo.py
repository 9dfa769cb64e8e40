"""``peers.geo``: the local plane against BlueSky's distances, its velocities, and
trajectories mapped between planes (pyproj only)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pyproj")

from ptcot_opt.peers.geo import LocalPlane, bluesky_distance


def test_plane_distances_are_bluesky_distances_near_the_centre() -> None:
    plane = LocalPlane(52.0, 4.0)
    lat = np.array([52.05, 51.9, 52.0])
    lon = np.array([4.1, 3.9, 4.15])
    xy = plane.xy(lat, lon)
    d_plane = np.hypot(xy[:, 0], xy[:, 1])
    d_bs = bluesky_distance(52.0, 4.0, lat, lon)
    np.testing.assert_allclose(d_plane, d_bs, rtol=2e-6)
    back = plane.latlon(xy)
    np.testing.assert_allclose(back[0], lat, atol=1e-10)
    np.testing.assert_allclose(back[1], lon, atol=1e-10)


def test_plane_velocity_round_trip_and_north_is_y() -> None:
    plane = LocalPlane(10.0, -20.0)
    v = plane.velocity([10.0], [-20.0], [0.0], [100.0])[0]
    np.testing.assert_allclose(v, [0.0, 100.0], atol=1e-6)
    lat, lon = [10.3], [-19.6]
    v = plane.velocity(lat, lon, [120.0], [-35.0])
    np.testing.assert_allclose(plane.east_north(lat, lon, v)[0], [120.0, -35.0], atol=1e-9)


def test_map_trajectory_between_planes_keeps_positions() -> None:
    from ptcot_opt.kinematics import Trajectory
    from ptcot_opt.peers.geo import map_trajectory

    a, b = LocalPlane(0.0, 0.0), LocalPlane(0.2, 0.3)
    traj = Trajectory.from_controls(
        np.array([10_000.0, 5_000.0]),
        np.array([150.0, 20.0]),
        np.array([0.0, 60.0, 120.0]),
        np.array([[0.0, 1.0], [0.0, 0.0]]),
    )
    got = map_trajectory(traj, a, b)
    for t in (0.0, 60.0, 200.0):
        lat, lon = a.latlon(traj.position(t)[None])
        np.testing.assert_allclose(got.position(t), b.xy(lat, lon)[0], atol=1.0)
