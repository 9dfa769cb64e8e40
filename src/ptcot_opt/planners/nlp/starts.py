"""Warm starts of the optimisers (nlp-heading, nlp-path, scp-path): the thesis's dog-leg, its
mirror image about the nominal path, every side combination of the pairwise rule when
several hazards are in conflict (one dog-leg per hazard, each kept or mirrored), and the
nominal path itself.

The dog-leg is the registered ``thesis-position`` plan (its turn time ``t1`` searched by the
thesis's rule); where that planner is missing or gives no dog-leg, the dog-leg geometry of
:mod:`ptcot_opt.planners.rules.dogleg` at the earliest admissible turn time, on the side of
the thesis's rule (:func:`~ptcot_opt.planners.rules.dogleg.turn_side`). Nothing here
re-implements the dog-leg or the side rule.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..._types import FloatArray
from ...exceptions import PtcotError
from ...geometry import nominal_frame
from ...kinematics import Aircraft, Trajectory
from ...planning import Deadline, Encounter, Limits, Situation, available_methods, avoid
from ...situation import HazardConflict
from ..rules.dogleg import dogleg, turn_side

__all__ = [
    "MAX_COMBINATIONS",
    "Composite",
    "Deviation",
    "mirror",
    "pair_encounter",
    "rule_deviations",
    "side_combinations",
    "thesis_dogleg",
]


#: The side combinations are all 2^k only up to this many (k <= 8 hazards in conflict); beyond
#: it, a bounded family (:func:`side_combinations`): BlueSky's SYN SUPER 16 has 15 intruders in
#: conflict, whose 32768 composites took 87 s to estimate, far past the 10 s time limit.
MAX_COMBINATIONS = 256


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
    side = 1 if name == "left" else -1
    try:  # the earliest turn (t1 = 0 would repeat the breakpoint t = 0)
        traj = dogleg(enc, name, max(limits.reaction_time, 1e-3), limits=limits)
    except PtcotError:
        traj = None
    if traj is None:
        return enc.nominal(), side, "nominal"
    return traj, side, "dogleg"


def mirror(traj: Trajectory, situation: Situation) -> Trajectory:
    """``traj`` reflected about the nominal path (the other turn side)."""
    origin, _, e2 = nominal_frame(situation.own.p, situation.own.v)
    refl = np.eye(2) - 2.0 * np.outer(e2, e2)
    p = (traj.p - origin) @ refl.T + origin
    return Trajectory(t=traj.t, p=p, v=traj.v @ refl.T, a=traj.a @ refl.T, name=traj.name)


# --------------------------------------------------------------------------- several hazards
@dataclass(frozen=True, slots=True)
class Deviation:
    """The pairwise rule against one hazard: its dog-leg, flown as a deviation from the
    nominal flight. ``side`` is the rule's turn side (+1 left, -1 right)."""

    index: int  # in Situation.hazards
    name: str
    side: int
    source: str
    trajectory: Trajectory


def pair_encounter(sit: Situation, conflict: HazardConflict, limits: Limits) -> Encounter:
    """The thesis's two-aircraft encounter that stands for one hazard of ``sit``: an Aircraft
    intruder itself; a Traffic intruder as the straight flight through its state at the
    nominal closest approach; a circle zone as a stationary intruder; a polygon as its
    smallest enclosing circle (as the rule-based methods see it)."""
    own = sit.own
    n_int = len(sit.intruders)
    h = conflict.index
    if h < n_int:
        intr = sit.intruders[h]
        if isinstance(intr, Aircraft):
            other = intr
        else:
            tc = conflict.t_min
            q, v = intr.position(tc), intr.velocity(tc)
            other = Aircraft(tuple(q - v * tc), tuple(v), intr.radius, name=intr.name)
    else:
        zone = sit.zones[h - n_int]
        centre, radius = zone.bounding_circle()
        other = Aircraft(centre, (0.0, 0.0), radius + zone.margin, name=zone.name)
    return Encounter(own, other, sit.horizon, limits, name=conflict.name)


def rule_deviations(
    sit: Situation, limits: Limits, deadline: Deadline | None = None
) -> list[Deviation]:
    """The pairwise rule's dog-leg against every hazard of the nominal conflicts (in order of
    the conflicts), each from :func:`thesis_dogleg` on its :func:`pair_encounter` (an
    :class:`Encounter` is its own pair). Hazards for which no dog-leg applies are left out."""
    out = []
    for c in sit.conflicts():
        if deadline is not None and deadline.expired():
            break
        pair = sit if isinstance(sit, Encounter) else pair_encounter(sit, c, limits)
        left = None if deadline is None else deadline.remaining()
        traj, side, source = thesis_dogleg(pair, limits, time_limit=left)
        if source != "nominal":
            out.append(Deviation(c.index, c.name, side, source, traj))
    return out


class Composite:
    """The nominal flight plus the sum of several dog-legs' deviations, each one kept or
    mirrored about the nominal path: the warm start of one side combination (a
    :class:`~.setup.Flight`)."""

    def __init__(self, sit: Situation, parts: list[tuple[Trajectory, bool]]) -> None:
        self.nominal = sit.nominal()
        _, _, e2 = nominal_frame(sit.own.p, sit.own.v)
        refl = np.eye(2) - 2.0 * np.outer(e2, e2)
        self.parts = [(traj, refl if flip else np.eye(2)) for traj, flip in parts]

    def position(self, t: Any) -> FloatArray:
        base = self.nominal.position(t)
        return base + sum(
            ((tr.position(t) - base) @ M.T for tr, M in self.parts), np.zeros_like(base)
        )

    def velocity(self, t: Any) -> FloatArray:
        base = self.nominal.velocity(t)
        return base + sum(
            ((tr.velocity(t) - base) @ M.T for tr, M in self.parts), np.zeros_like(base)
        )


def _flip_sets(k: int, which: str) -> list[tuple[bool, ...]]:
    """Which hazards' dog-legs are mirrored, per side combination (see
    :func:`side_combinations`)."""
    if which == "thesis":
        return [(False,) * k]
    if which == "mirror":
        return [(True,) * k]
    if 2**k <= MAX_COMBINATIONS:
        return list(itertools.product((False, True), repeat=k))
    out = [(False,) * k, (True,) * k]
    out += [tuple(j == i for j in range(k)) for i in range(k)]  # one mirrored
    out += [tuple(j != i for j in range(k)) for i in range(k)]  # all but one mirrored
    return out


def side_combinations(
    sit: Situation, devs: list[Deviation], which: str = "both"
) -> list[tuple[str, Any, tuple[tuple[str, int], ...]]]:
    """Every side combination of the pairwise rule, mirrored per hazard: ``(label, warm
    start, ((hazard name, turn side), ...))``. With one hazard the labels are ``"thesis"``
    (the rule's side: the dog-leg itself) and ``"mirror"`` (its mirror image); otherwise
    the label lists each hazard's turn side, e.g. ``"T0:L,Z1:R"``. ``which`` is ``"both"``
    (all 2^k; when 2^k exceeds :data:`MAX_COMBINATIONS`, the rule's sides, all mirrored, and
    each of these with one hazard's side flipped: 2k + 2), ``"thesis"`` (the rule's sides
    only) or ``"mirror"`` (all mirrored)."""
    if not devs:
        return []
    out: list[tuple[str, Any, tuple[tuple[str, int], ...]]] = []
    k = len(devs)
    for flips in _flip_sets(k, which):
        sides = tuple((d.name, -d.side if f else d.side) for d, f in zip(devs, flips, strict=True))
        if k == 1:
            d = devs[0]
            label = "mirror" if flips[0] else "thesis"
            start: Any = mirror(d.trajectory, sit) if flips[0] else d.trajectory
        else:
            label = ",".join(f"{n}:{'L' if sd > 0 else 'R'}" for n, sd in sides)
            start = Composite(sit, [(d.trajectory, f) for d, f in zip(devs, flips, strict=True)])
        out.append((label, start, sides))
    return out
