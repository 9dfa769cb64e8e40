"""Pieces of piecewise constant-acceleration motion: cutting a plan, re-basing it to a new
t = 0, the resume (direct-to) trajectory, and the first arrival within a radius of a point.

Everything is exact: states at a cut are evaluated from the plan's own pieces, never sampled.
"""

from __future__ import annotations

import math

import numpy as np

from .._types import FloatArray
from ..detection import detect
from ..kinematics import Aircraft, Trajectory

__all__ = [
    "SEGMENT_COLUMNS",
    "direct_to",
    "first_within",
    "is_straight",
    "pieces",
    "states",
    "trajectory_from_pieces",
]

SEGMENT_COLUMNS = ("t0", "t1", "x", "y", "vx", "vy", "ax", "ay")
"""The columns of a piece (and of a segment of ``tracks.json``): times, then the position and
velocity at ``t0`` and the constant acceleration on ``[t0, t1]``."""


def states(traj: Trajectory, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Position, velocity and acceleration of ``traj`` at the times ``s >= 0`` (right-continuous
    at breakpoints; the constant-velocity tail after the last finite breakpoint), straight from
    its arrays: the loop's fast path, without :meth:`Trajectory.position`'s checks."""
    t = traj.t
    k = np.clip(np.searchsorted(t, s, side="right") - 1, 0, t.size - 2)
    p0, v0, a = traj.p[k], traj.v[k], traj.a[k]
    dt = (s - t[k])[:, None]
    if math.isfinite(t[-1]):
        tail = s >= t[-1]
        if np.any(tail):
            pe, ve = traj.end_state()
            p0, v0, a = p0.copy(), v0.copy(), a.copy()
            p0[tail], v0[tail], a[tail] = pe, ve, 0.0
            dt[tail, 0] = s[tail] - t[-1]
    return p0 + v0 * dt + 0.5 * a * dt * dt, v0 + a * dt, a


def pieces(traj: Trajectory, a: float, b: float) -> FloatArray:
    """The constant-acceleration pieces of ``traj`` covering ``[a, b]`` (0 <= a < b, finite):
    shape (k, 8) with the columns :data:`SEGMENT_COLUMNS` (times in ``traj``'s clock)."""
    inner = traj.t[(traj.t > a) & (traj.t < b)]
    starts = np.concatenate([[a], inner])
    ends = np.concatenate([inner, [b]])
    out = np.empty((starts.size, 8))
    out[:, 0] = starts
    out[:, 1] = ends
    out[:, 2:4], out[:, 4:6], out[:, 6:8] = states(traj, starts)
    return out


def is_straight(traj: Trajectory) -> bool:
    """One unbounded constant-velocity segment: a straight flight (an Aircraft's)."""
    return traj.n_segments == 1 and not np.any(traj.a[0]) and math.isinf(traj.t_end)


def trajectory_from_pieces(rows: FloatArray, name: str = "") -> Trajectory:
    """A trajectory from contiguous pieces starting at t = 0 (its tail keeps the last
    velocity after the last piece)."""
    t = np.concatenate([rows[:, 0], rows[-1:, 1]])
    return Trajectory(t, rows[:, 2:4], rows[:, 4:6], rows[:, 6:8], name=name)


def direct_to(
    position: FloatArray, velocity: FloatArray, goal: FloatArray, cruise: float, a_max: float
) -> Trajectory:
    """The resume step: turn at once towards ``goal`` and change speed to ``cruise`` at
    ``a_max`` along the new track (one or two pieces, then straight at cruise speed).

    The turn is instantaneous, like the thesis's dog-leg turns; the speed is continuous.
    """
    p = np.asarray(position, dtype=float)
    d = np.asarray(goal, dtype=float) - p
    dist = float(np.hypot(*d))
    u = (
        d / dist
        if dist > 0.0
        else np.asarray(velocity, dtype=float) / max(float(np.hypot(*velocity)), 1e-300)
    )
    s = float(np.hypot(*velocity))
    dv = cruise - s
    tau = abs(dv) / a_max
    if tau <= 1e-9 * max(1.0, cruise / a_max):
        return Trajectory(
            np.array([0.0, math.inf]), p[None, :], (cruise * u)[None, :], np.zeros((1, 2))
        )
    acc = math.copysign(a_max, dv) * u
    p1 = p + s * u * tau + 0.5 * acc * tau * tau
    return Trajectory(
        np.array([0.0, tau, math.inf]),
        np.stack([p, p1]),
        np.stack([s * u, cruise * u]),
        np.stack([acc, np.zeros(2)]),
    )


def first_within(traj: Trajectory, point: FloatArray, radius: float, horizon: float) -> float:
    """The first time in ``[0, horizon]`` at which ``traj`` is closer than ``radius`` to
    ``point`` (exact, with :func:`~ptcot_opt.detect` against a stationary point); ``inf`` if
    never."""
    still = Trajectory.from_aircraft(Aircraft(tuple(point), (0.0, 0.0), radius))
    c = detect(traj, still, horizon, separation=radius)
    return c.intervals[0][0] if c.intervals else math.inf
