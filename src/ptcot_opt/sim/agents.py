"""One simulated aircraft while the loop runs: the plan it flies, the track it has flown, the
conflicts it is resolving. Internal to :mod:`ptcot_opt.sim.loop`."""

from __future__ import annotations

import math

import numpy as np

from .._types import FloatArray
from ..kinematics import Trajectory
from ..situation import Limits
from .motion import direct_to, is_straight, pieces, states, trajectory_from_pieces
from .scenario import NONE, SimAircraft

__all__ = ["AVOID", "ROUTE", "Agent"]

ROUTE = "route"
"""Flying the straight line to the goal (at t = 0, or after a resume)."""
AVOID = "avoid"
"""Flying a planner's plan."""


class Agent:
    """The loop's record of aircraft ``index``.

    ``plan`` is flown from ``t_plan`` on (its t = 0 is ``t_plan``); ``track`` holds the pieces
    flown up to ``t_flushed`` in absolute time. ``resolving`` is the set of aircraft this one
    manoeuvred for (BlueSky's resolution pairs): it resumes its route once each has passed its
    closest approach.
    """

    __slots__ = (
        "_line",
        "active",
        "arrived",
        "cooperative",
        "cruise",
        "goal",
        "index",
        "limits",
        "method",
        "mode",
        "name",
        "plan",
        "radius",
        "resolves",
        "resolving",
        "spec",
        "t_flushed",
        "t_leave",
        "t_plan",
        "track",
    )

    def __init__(self, index: int, spec: SimAircraft, method: str, limits: Limits) -> None:
        self.index = index
        self.spec = spec
        self.name = spec.name
        self.radius = spec.radius
        self.goal = np.array(spec.goal)
        self.cruise = spec.speed
        self.method = method
        self.cooperative = spec.cooperative
        self.resolves = spec.cooperative and method != NONE
        self.limits = limits
        self.active = True
        self.arrived = False
        self.t_leave = math.nan
        self.resolving: set[int] = set()
        self.track: list[FloatArray] = []
        self.t_flushed = 0.0
        p = np.array(spec.position)
        v = np.array(spec.velocity)
        if spec.cooperative:
            # the route: straight to the goal at cruise speed (an aircraft whose initial
            # velocity points elsewhere turns towards its goal at t = 0)
            first = direct_to(p, v, self.goal, self.cruise, limits.a_along)
        else:
            first = Trajectory.from_aircraft(spec.aircraft())
        self.mode = ROUTE
        self.t_plan = 0.0
        self.plan = first
        self._line: tuple[FloatArray, FloatArray] | None = None
        self._set_line()

    # ----------------------------------------------------------------- motion
    def _set_line(self) -> None:
        self._line = (self.plan.p[0], self.plan.v[0]) if is_straight(self.plan) else None

    @property
    def straight(self) -> bool:
        """The current plan is one straight constant-velocity flight."""
        return self._line is not None

    def state(self, t: float) -> tuple[FloatArray, FloatArray]:
        """Position and velocity at absolute time ``t`` (right-continuous)."""
        if self._line is not None:
            p0, v0 = self._line
            return p0 + v0 * (t - self.t_plan), v0
        p, v, _ = states(self.plan, np.array([t - self.t_plan]))
        return p[0], v[0]

    def settle(self, t: float) -> None:
        """Once what is left of the plan is one straight constant-velocity flight (a speed
        change finished, a dog-leg back on its line for good), fly it as a straight line: the
        same motion, checked by the fast state screen."""
        if self._line is not None:
            return
        tau = t - self.t_plan
        tr = self.plan
        if math.isfinite(tr.t_end):
            done = tau >= tr.t_end
        else:
            done = tau >= tr.t[-2] and not np.any(tr.a[-1])
        if done:
            p, v, _ = states(tr, np.array([tau]))
            line = Trajectory(np.array([0.0, math.inf]), p, v, np.zeros((1, 2)), name=tr.name)
            self.replace_plan(t, line, self.mode)

    def intent(self, t: float) -> Trajectory:
        """The current plan from ``t`` on, with its t = 0 at ``t``."""
        return self.plan.after(t - self.t_plan)

    def speed_bound(self, t0: float, t1: float) -> float:
        """An upper bound of the speed on ``[t0, t1]`` (exact per piece: |v| + |a| dt)."""
        if self._line is not None:
            return float(np.hypot(*self._line[1]))
        rows = pieces(self.plan, t0 - self.t_plan, t1 - self.t_plan)
        sp = np.hypot(rows[:, 4], rows[:, 5]) + np.hypot(rows[:, 6], rows[:, 7]) * (
            rows[:, 1] - rows[:, 0]
        )
        return float(sp.max())

    # ----------------------------------------------------------------- plans
    def flush(self, t: float) -> None:
        """Move the plan's pieces on ``[t_flushed, t]`` into the track."""
        if t <= self.t_flushed:
            return
        a, b = self.t_flushed - self.t_plan, t - self.t_plan
        rows = pieces(self.plan, a, b)
        rows[:, :2] += self.t_plan
        # absolute times: the cut points exactly, inner breakpoints strictly between them
        rows[0, 0] = self.t_flushed
        keep = np.ones(rows.shape[0], dtype=bool)
        keep[1:] = (rows[1:, 0] > self.t_flushed) & (rows[1:, 0] < t)
        rows = rows[keep]
        rows[:-1, 1] = rows[1:, 0]
        rows[-1, 1] = t
        self.track.append(rows)
        self.t_flushed = t

    def replace_plan(self, t: float, plan: Trajectory, mode: str) -> None:
        """Fly ``plan`` (its t = 0 at ``t``) from ``t`` on."""
        self.flush(t)
        self.t_plan = t
        self.plan = plan
        self.mode = mode
        self._set_line()

    def leave(self, t: float, arrived: bool) -> None:
        self.flush(t)
        self.active = False
        self.arrived = arrived
        self.t_leave = t

    def segments(self) -> FloatArray:
        """The flown track: (k, 8) pieces, contiguous, from t = 0 to ``t_leave``."""
        if not self.track:
            return np.empty((0, 8))
        return np.vstack(self.track)

    def trajectory(self) -> Trajectory:
        return trajectory_from_pieces(self.segments(), name=self.name)
