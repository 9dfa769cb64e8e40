"""Warm starts of the optimisers (nlp-heading, nlp-path, scp-path): the thesis's dog-leg, its
mirror image about the nominal path, and the nominal path itself.

The dog-leg is the registered ``thesis-position`` plan (its turn time ``t1`` searched by the
thesis's rule); where that planner is missing or gives no dog-leg, the dog-leg geometry of
:mod:`ptcot_opt.planners.rules.dogleg` at the earliest admissible turn time, on the side of
the thesis's rule (:func:`~ptcot_opt.planners.rules.dogleg.turn_side`). Nothing here
re-implements the dog-leg or the side rule.
"""

from __future__ import annotations

import numpy as np

from ...exceptions import PtcotError
from ...geometry import nominal_frame
from ...kinematics import Trajectory
from ...planning import Encounter, Limits, Situation, available_methods, avoid
from ..rules.dogleg import dogleg, turn_side

__all__ = ["mirror", "thesis_dogleg"]


def thesis_dogleg(
    enc: Encounter, limits: Limits, time_limit: float | None = None
) -> tuple[Trajectory, int, str]:
    """The thesis's dog-leg for ``enc``: ``(trajectory, side, source)``, side +1 left, -1 right.

    ``source`` is ``"thesis-position"`` (the registered planner's plan; ``time_limit`` (s) is
    handed to it) or ``"dogleg"`` (the geometry of :mod:`~ptcot_opt.planners.rules.dogleg`
    turning at the reaction time, where the planner is missing or found no dog-leg), or
    ``"nominal"`` where no dog-leg applies at all (a curved nominal path, ...).
    """
    if "thesis-position" in available_methods():
        extra = {} if time_limit is None else {"time_limit": max(float(time_limit), 1e-3)}
        try:
            plan = avoid(enc, "thesis-position", limits=limits, **extra)
        except PtcotError:
            plan = None
        side = getattr(plan.manoeuvre, "side", None) if plan is not None else None
        if plan is not None and side in ("left", "right"):
            return plan.trajectory, 1 if side == "left" else -1, "thesis-position"
    name = turn_side(enc)[0]
    traj = dogleg(enc, name, limits.reaction_time, limits=limits)
    side = 1 if name == "left" else -1
    if traj is None:
        return enc.nominal(), side, "nominal"
    return traj, side, "dogleg"


def mirror(traj: Trajectory, situation: Situation) -> Trajectory:
    """``traj`` reflected about the nominal path (the other turn side)."""
    origin, _, e2 = nominal_frame(situation.own.p, situation.own.v)
    refl = np.eye(2) - 2.0 * np.outer(e2, e2)
    p = (traj.p - origin) @ refl.T + origin
    return Trajectory(t=traj.t, p=p, v=traj.v @ refl.T, a=traj.a @ refl.T, name=traj.name)
