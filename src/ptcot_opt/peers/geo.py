"""BlueSky's lat/lon world and ptcot's plane: the local projection the plugin plans in.

BlueSky flies on a sphere of radius :data:`BLUESKY_EARTH_RADIUS` (6371 km): each step moves an
aircraft by ``dt·v_north/R`` in latitude and ``dt·v_east/(R cos lat)`` in longitude, and its
state-based detection measures distances with the same sphere (``kwikqdrdist``). The plugin
plans in the ``.daa`` reader's projection (:func:`ptcot_opt.io.daa.local_projection`: pyproj's
azimuthal equidistant projection) **on that sphere**, centred on the own aircraft, so that a
distance in the plane is BlueSky's distance to within a few ppm near the centre (where losses
of separation happen). On the ``.daa`` reader's WGS84 ellipsoid the plane would be 0.56 %
shorter north-south at the equator than BlueSky's sphere: 52 m at BlueSky's 9.26 km
separation, half the margin of BlueSky's resolution factor.

Velocities are mapped with the same reader's Jacobians
(:func:`ptcot_opt.io.daa.plane_jacobians`: 1 m geodesic steps east and north): to first order
that is how the projected position changes as BlueSky moves an aircraft, so a straight-line
prediction in the plane follows BlueSky's motion. The inverse map (a plane velocity to
BlueSky's east/north speeds) solves the same 2×2 system.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._types import FloatArray
from ..io.daa import local_projection, plane_jacobians
from ..kinematics import Trajectory

__all__ = [
    "BLUESKY_EARTH_RADIUS",
    "LocalPlane",
    "bluesky_bearing_distance",
    "bluesky_distance",
    "map_trajectory",
]


#: BlueSky's Earth radius (m): ``bluesky.tools.geo.Rearth`` and its ``kwikqdrdist``.
BLUESKY_EARTH_RADIUS = 6_371_000.0


def bluesky_bearing_distance(
    lat1: ArrayLike, lon1: ArrayLike, lat2: ArrayLike, lon2: ArrayLike
) -> tuple[Any, Any]:
    """BlueSky's flat-earth bearing (compass degrees from point 1 to point 2) and distance (m),
    as its state-based detection and its loss-of-separation count measure them
    (``kwikqdrdist``: the mean latitude's cosine, longitude wrapped to ±180°). Broadcasts."""
    la1, lo1 = np.asarray(lat1, dtype=float), np.asarray(lon1, dtype=float)
    la2, lo2 = np.asarray(lat2, dtype=float), np.asarray(lon2, dtype=float)
    dlat = np.radians(la2 - la1)
    dlon = np.radians((lo2 - lo1 + 180.0) % 360.0 - 180.0)
    cav = np.cos(np.radians(0.5 * (la1 + la2)))
    qdr = np.degrees(np.arctan2(dlon * cav, dlat)) % 360.0
    return qdr, BLUESKY_EARTH_RADIUS * np.hypot(dlat, dlon * cav)


def bluesky_distance(lat1: ArrayLike, lon1: ArrayLike, lat2: ArrayLike, lon2: ArrayLike) -> Any:
    """BlueSky's flat-earth distance (m): :func:`bluesky_bearing_distance`'s second half."""
    return bluesky_bearing_distance(lat1, lon1, lat2, lon2)[1]


class LocalPlane:
    """The azimuthal equidistant plane centred at ``(lat0, lon0)`` (degrees) on BlueSky's sphere.

    x is east and y north at the centre (metres). Immutable after construction.

    >>> plane = LocalPlane(52.0, 4.0)
    >>> xy = plane.xy(52.0, 4.0)
    >>> [round(float(c), 6) + 0.0 for c in xy[0]]
    [0.0, 0.0]
    """

    __slots__ = ("_fwd", "_inv", "_step", "lat0", "lon0")

    def __init__(self, lat0: float, lon0: float) -> None:
        self.lat0 = float(lat0)
        self.lon0 = float(lon0)
        self._fwd, self._inv, self._step = local_projection(
            "aeqd", math.radians(self.lat0), math.radians(self.lon0), radius=BLUESKY_EARTH_RADIUS
        )

    def xy(self, lat: ArrayLike, lon: ArrayLike) -> FloatArray:
        """Plane positions (n, 2) of points given in degrees."""
        la = np.radians(np.atleast_1d(np.asarray(lat, dtype=float)))
        lo = np.radians(np.atleast_1d(np.asarray(lon, dtype=float)))
        x, y = self._fwd(la, lo)
        return np.stack([np.asarray(x, dtype=float), np.asarray(y, dtype=float)], axis=-1)

    def latlon(self, xy: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Degrees (lat, lon) of plane points (n, 2)."""
        p = np.atleast_2d(np.asarray(xy, dtype=float))
        la, lo = self._inv(p[:, 0], p[:, 1])
        return np.degrees(np.asarray(la, dtype=float)), np.degrees(np.asarray(lo, dtype=float))

    def jacobians(self, lat: ArrayLike, lon: ArrayLike) -> FloatArray:
        """d(plane x, y)/d(v_east, v_north) at each point (degrees), shape (n, 2, 2)."""
        la = np.radians(np.atleast_1d(np.asarray(lat, dtype=float)))
        lo = np.radians(np.atleast_1d(np.asarray(lon, dtype=float)))
        return plane_jacobians(self._fwd, self._step, la, lo)

    def velocity(
        self, lat: ArrayLike, lon: ArrayLike, v_east: ArrayLike, v_north: ArrayLike
    ) -> FloatArray:
        """Plane velocities (n, 2) of aircraft flying BlueSky's ``(v_east, v_north)`` (m/s)."""
        ven = np.stack(
            [np.atleast_1d(np.asarray(v_east, float)), np.atleast_1d(np.asarray(v_north, float))],
            axis=-1,
        )
        out: FloatArray = np.einsum("nij,nj->ni", self.jacobians(lat, lon), ven)
        return out

    def east_north(self, lat: ArrayLike, lon: ArrayLike, v_xy: ArrayLike) -> FloatArray:
        """BlueSky's ``(v_east, v_north)`` (n, 2) that fly the plane velocities ``v_xy`` (n, 2)."""
        v = np.atleast_2d(np.asarray(v_xy, dtype=float))
        out: FloatArray = np.linalg.solve(self.jacobians(lat, lon), v[..., None])[..., 0]
        return out


def map_trajectory(traj: Trajectory, src: LocalPlane, dst: LocalPlane) -> Trajectory:
    """``traj`` (in plane ``src``) in plane ``dst``: the affine map that is exact at the
    trajectory's start (the position mapped through lat/lon, velocities and accelerations by
    the Jacobian of ``src`` to ``dst`` there). Away from the start the error grows as the
    square of the distance over the Earth's radius: about 3 m at 50 km, far below a
    separation."""
    p0 = traj.p[0]
    lat, lon = src.latlon(p0[None])
    q0 = dst.xy(lat, lon)[0]
    jac = dst.jacobians(lat, lon)[0] @ np.linalg.inv(src.jacobians(lat, lon)[0])
    return Trajectory(
        traj.t.copy(), q0 + (traj.p - p0) @ jac.T, traj.v @ jac.T, traj.a @ jac.T, traj.name
    )
