"""The hazards as the thesis's commands see them, and where one command acts.

The thesis's commands (§4.2, §4.4) resolve a conflict between two circles. In a situation each
hazard becomes such a circle, a :class:`Target` whose centre moves on a piecewise
constant-acceleration trajectory:

* an intruder (an :class:`~ptcot_opt.Aircraft` or a :class:`~ptcot_opt.hazards.Traffic`):
  its own trajectory, separation ``r_own + r_i + margin``;
* a circle zone: a stationary intruder at its centre, separation
  ``r_zone + zone.margin + r_own + margin``;
* a polygon zone: its smallest enclosing circle
  (:meth:`~ptcot_opt.hazards.Zone.bounding_circle`), stationary, with the same rule. A path
  clear of that circle is clear of the polygon, so the certificate (which tests the polygon
  itself, exactly) passes; the converse is false, which is the price of the model: a command
  may keep off ground that the polygon does not cover (``formulations/pairwise.md``).

``margin`` is ``Limits.margin``: planning only. A :class:`Problem` is one command's task: the
path flown so far (``base``), the time ``t0`` from which the command may change it (the path
is straight from there on), the targets to clear (the first is the conflict being resolved),
the horizon and the goal. :meth:`Target.rows` gives the relative motion of candidate own
paths and a target on every window where both move with constant acceleration, which the
commands' vectorised searches test exactly.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..._types import BoolArray, FloatArray
from ...certify import Certificate, hazard_clearances, verify
from ...detection.single import Conflict, detect
from ...hazards import Traffic, Zone
from ...kinematics import Trajectory
from ...planning import Status
from ...situation import Encounter, Limits, Situation

__all__ = [
    "Check",
    "FirstConflict",
    "PathConflict",
    "Problem",
    "Rows",
    "Target",
    "Verdict",
    "conflicts_on",
    "encounter_check",
    "encounter_problem",
    "first_conflict",
    "own_state",
    "problem_check",
    "situation_targets",
    "splice",
    "targets_check",
]


POLYGON_MODEL = "smallest enclosing circle of the polygon"
CIRCLE_MODEL = "stationary circle"


@dataclass(frozen=True, slots=True)
class Rows:
    """Relative motion (own minus target) on every window of ``n`` candidates, ``W`` windows
    each: ``P, V, A`` (n·W, 2) at each window start, ``T`` (n·W,) the window lengths (1 where
    the window is empty), ``live`` (n, W) and ``starts`` (n, W) the window start times."""

    P: FloatArray
    V: FloatArray
    A: FloatArray
    T: FloatArray
    live: BoolArray
    starts: FloatArray


@dataclass(frozen=True, slots=True, eq=False)
class Target:
    """A hazard seen by the rule-based commands: a circle of radius ``R`` (m, the planning
    separation) whose centre flies ``trajectory``.

    ``index`` and ``name`` are the hazard's in its situation (intruders, then zones), ``kind``
    is ``"intruder"`` or ``"zone"`` and ``model`` says how a zone is modelled (``""`` for an
    intruder). The trajectory's pieces are kept as arrays: piece ``k`` starts at ``t[k]`` with
    position ``p[k]``, velocity ``v[k]`` and acceleration ``a[k]``.
    """

    index: int
    name: str
    kind: str
    R: float
    trajectory: Trajectory
    model: str = ""
    t: FloatArray = field(init=False, repr=False)
    p: FloatArray = field(init=False, repr=False)
    v: FloatArray = field(init=False, repr=False)
    a: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        tr = self.trajectory
        t, p, v, a = tr.t[:-1], tr.p, tr.v, tr.a
        if math.isfinite(tr.t_end):  # the constant-velocity tail after the last breakpoint
            pe, ve = tr.end_state()
            t = np.append(t, tr.t_end)
            p, v, a = np.vstack([p, pe]), np.vstack([v, ve]), np.vstack([a, np.zeros(2)])
        object.__setattr__(self, "t", np.asarray(t, dtype=float))
        object.__setattr__(self, "p", np.asarray(p, dtype=float))
        object.__setattr__(self, "v", np.asarray(v, dtype=float))
        object.__setattr__(self, "a", np.asarray(a, dtype=float))

    @property
    def stationary(self) -> bool:
        return not (np.any(self.v) or np.any(self.a))

    @property
    def exact(self) -> bool:
        """True when the circle is the hazard itself (not a polygon's enclosing circle)."""
        return self.model != POLYGON_MODEL

    def speed_bound(self) -> float:
        """The largest speed at a piece start (m/s): a scale for rounding allowances."""
        return float(np.hypot(self.v[:, 0], self.v[:, 1]).max())

    def acc_bound(self) -> float:
        return float(np.hypot(self.a[:, 0], self.a[:, 1]).max())

    def state(self, ts: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Centre position and velocity at the times ``ts`` (any shape), shape ``(..., 2)``."""
        k = np.clip(np.searchsorted(self.t, ts, side="right") - 1, 0, self.t.size - 1)
        d = (ts - self.t[k])[..., None]
        return self.p[k] + self.v[k] * d + 0.5 * self.a[k] * d * d, self.v[k] + self.a[k] * d

    def rows(
        self,
        starts: FloatArray,
        ends: FloatArray,
        p: FloatArray,
        v: FloatArray,
        a: FloatArray,
    ) -> Rows:
        """The relative motion of ``n`` candidate own paths and this target.

        ``starts``/``ends`` (n, w) are the own legs' start and end times (nondecreasing; the
        last ends at the horizon), ``p, v, a`` (n, w, 2) the own state at each leg start.
        The legs are split at the target's breakpoints, so that both move with constant
        acceleration on every window.
        """
        n, w = starts.shape
        inner = self.t[1:]
        if inner.size == 0 or inner[0] >= float(ends.max()):
            # one piece over every window: the target's state at each leg start
            ts = starts.ravel()[:, None]
            tp, tv, ta = self.p[0], self.v[0], self.a[0]
            if self.t[0] != 0.0:
                ts = ts - self.t[0]
            P = p.reshape(-1, 2) - (tp + tv * ts + 0.5 * ta * ts * ts)
            V = v.reshape(-1, 2) - (tv + ta * ts)
            A = a.reshape(-1, 2) - ta
            live = ends > starts
            T = np.where(live, ends - starts, 1.0).ravel()
            return Rows(P, V, A, T, live, starts)
        lo = starts[:, :1]
        extra = np.maximum(np.broadcast_to(inner, (n, inner.size)), lo)
        ms = np.sort(np.concatenate([starts, extra], axis=1), axis=1)  # (n, W)
        top = ends[:, -1:]
        me = np.minimum(np.concatenate([ms[:, 1:], top], axis=1), top)
        live = me > ms
        # the own leg each window lies in (the last of equal starts: empty legs are skipped)
        j = (starts[:, None, :] <= ms[:, :, None]).sum(axis=2) - 1
        j = np.clip(j, 0, w - 1)
        rows = np.arange(n)[:, None]
        d = (ms - starts[rows, j])[..., None]
        pj, vj, aj = p[rows, j], v[rows, j], a[rows, j]
        op = pj + vj * d + 0.5 * aj * d * d
        ov = vj + aj * d
        tp, tv = self.state(ms)
        k = np.clip(np.searchsorted(self.t, ms, side="right") - 1, 0, self.t.size - 1)
        P = (op - tp).reshape(-1, 2)
        V = (ov - tv).reshape(-1, 2)
        A = (aj - self.a[k]).reshape(-1, 2)
        T = np.where(live, me - ms, 1.0).ravel()
        return Rows(P, V, A, T, live, ms)


def _stationary(centre: tuple[float, float]) -> Trajectory:
    return Trajectory(
        t=np.array([0.0, math.inf]),
        p=np.array([centre], dtype=float),
        v=np.zeros((1, 2)),
        a=np.zeros((1, 2)),
    )


def intruder_target(
    situation: Situation, index: int, margin: float, rounding: float = 0.0
) -> Target:
    """Intruder ``index`` as a target: separation ``(r_own + r_i + margin)(1 + rounding)``."""
    x = situation.intruders[index]
    traj = x.trajectory if isinstance(x, Traffic) else Trajectory.from_aircraft(x)
    R = situation.separation_to(index) + margin
    return Target(
        index,
        situation.hazard_names[index],
        "intruder",
        R * (1.0 + rounding) if rounding else R,
        traj,
    )


def zone_target(situation: Situation, index: int, margin: float, rounding: float = 0.0) -> Target:
    """Zone ``index`` (among the zones) as a stationary target; a polygon by its smallest
    enclosing circle."""
    z: Zone = situation.zones[index]
    centre, radius = z.bounding_circle()
    h = len(situation.intruders) + index
    return Target(
        h,
        situation.hazard_names[h],
        "zone",
        (radius + z.margin + situation.own.radius + margin) * (1.0 + rounding),
        _stationary(centre),
        CIRCLE_MODEL if z.kind == "circle" else POLYGON_MODEL,
    )


def situation_targets(
    situation: Situation, limits: Limits, *, rounding: float = 0.0
) -> tuple[Target, ...]:
    """Every hazard of ``situation`` as a target, in hazard order; each separation is
    enlarged by the relative ``rounding`` allowance."""
    m = limits.margin
    out = [intruder_target(situation, i, m, rounding) for i in range(len(situation.intruders))]
    out += [zone_target(situation, j, m, rounding) for j in range(len(situation.zones))]
    return tuple(out)


# --------------------------------------------------------------------------- problems
@dataclass(frozen=True, slots=True)
class Problem:
    """Where one command acts.

    base : the own path so far; from ``t0`` on it is straight (the nominal line, or the line
        rejoined after an earlier command), and the command replaces it there.
    t0 : the time (s) from which the command may change the path.
    targets : what the new path must clear over ``[t0, horizon]``; ``targets[0]`` is the
        conflict being resolved, the others were added when a first plan met them.
    horizon, goal : the situation's horizon (s) and the own aircraft's goal point (m).
    nominal_speed : the own aircraft's nominal speed (m/s), for the speed bounds.
    name : the own aircraft's name (for the trajectories).
    """

    base: Trajectory
    t0: float
    targets: tuple[Target, ...]
    horizon: float
    goal: tuple[float, float]
    nominal_speed: float
    name: str = ""

    @property
    def primary(self) -> Target:
        return self.targets[0]

    def with_targets(self, targets: tuple[Target, ...]) -> Problem:
        return Problem(
            self.base, self.t0, targets, self.horizon, self.goal, self.nominal_speed, self.name
        )

    def splice(self, tail: Trajectory) -> Trajectory:
        """``base`` on ``[0, t0]``, then ``tail`` shifted by ``t0`` (``tail`` starts at 0)."""
        return splice(self.base, self.t0, tail)


def encounter_problem(encounter: Encounter, limits: Limits) -> Problem:
    """The thesis's problem: the nominal flight, from t = 0, against the one intruder."""
    return Problem(
        encounter.nominal(),
        0.0,
        (intruder_target(encounter, 0, limits.margin),),
        encounter.horizon,
        (float(encounter.goal_point[0]), float(encounter.goal_point[1])),
        encounter.v_nom,
        encounter.own.name,
    )


def splice(base: Trajectory, t0: float, tail: Trajectory) -> Trajectory:
    """``base`` on ``[0, t0]`` followed by ``tail`` delayed by ``t0`` (a trajectory's time
    starts at 0, so ``tail`` is written in time since ``t0``); ``tail`` itself when ``t0`` is
    0."""
    if t0 <= 0.0:
        return tail
    keep = int(np.searchsorted(base.t, t0, side="left"))  # pieces starting before t0
    t, p, v, a = base.t[:keep], base.p[:keep], base.v[:keep], base.a[:keep]
    if keep > base.n_segments:  # t0 lies in the constant-velocity tail after the last breakpoint
        pe, ve = base.end_state()
        t = np.append(base.t[: base.n_segments], base.t_end)
        p, v = np.vstack([base.p, pe]), np.vstack([base.v, ve])
        a = np.vstack([base.a, np.zeros(2)])
    return Trajectory(
        t=np.concatenate([t, t0 + tail.t]),
        p=np.vstack([p, tail.p]),
        v=np.vstack([v, tail.v]),
        a=np.vstack([a, tail.a]),
        name=tail.name or base.name,
    )


# --------------------------------------------------------------------------- detection
@dataclass(frozen=True, slots=True)
class PathConflict:
    """A loss of planning separation on a path: hazard ``index`` (``name``, ``kind``), from
    ``t_in`` to ``t_out`` (s), the minimum clearance (m)."""

    index: int
    name: str
    kind: str
    t_in: float
    t_out: float
    min_clearance: float


def conflicts_on(
    trajectory: Trajectory, situation: Situation, limits: Limits
) -> tuple[PathConflict, ...]:
    """Every loss of the planning separation (``Limits.margin`` added) on ``trajectory``,
    against every hazard exactly (polygons as polygons), earliest first.

    This is the certificate's own exact test (:func:`~ptcot_opt.certify.hazard_clearances`)
    with the own radius inflated by the margin.
    """
    records = hazard_clearances(
        trajectory, situation, own_radius=situation.own.radius + limits.margin
    )
    out = [
        PathConflict(
            r.index, r.name, r.kind, r.violations[0][0], r.violations[0][1], r.min_clearance
        )
        for r in records
        if r.min_clearance < 0.0 and r.violations
    ]
    out.sort(key=lambda c: (c.t_in, c.index))
    return tuple(out)


@dataclass(frozen=True, slots=True)
class FirstConflict:
    """The conflict that times a command: ``problem.base`` against the primary target with
    its planning separation (``conflict``), and its first interval ``[t_a, t_b]`` ending
    after ``problem.t0``."""

    conflict: Conflict
    t_a: float
    t_b: float


def first_conflict(
    problem: Problem, *, command: str, act: str, none: str
) -> FirstConflict | tuple[Status, str]:
    """The conflict that times ``command`` (a "dog-leg", a "speed change"), or why it cannot:
    ``none`` when the path has no conflict with the primary target (``not-found``), a proof
    when the circles already overlap at t = 0, before any ``act`` can act (``infeasible``),
    and ``not-found`` when the path already conflicts at ``t0 > 0``, where it would start."""
    t0, first = problem.t0, problem.primary
    R = first.R
    c = detect(problem.base, first.trajectory, problem.horizon, separation=R)
    ivs = [iv for iv in c.intervals if iv[1] > t0]
    if not ivs:
        return Status.NOT_FOUND, none
    t_a, t_b = ivs[0]
    if t_a <= t0:
        if t0 == 0.0:
            return Status.INFEASIBLE, (
                f"proof: the circles (separation {R:g} m) already overlap at t = 0, before "
                f"any {act} can act"
            )
        return Status.NOT_FOUND, (
            f"the path already conflicts with {first.name} at t={t0:.4g} s, where this "
            f"{command} would start"
        )
    return FirstConflict(c, float(t_a), float(t_b))


def own_state(problem: Problem) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The own position, velocity and acceleration at ``problem.t0``."""
    t0 = problem.t0
    b = problem.base
    return b.position(t0), b.velocity(t0), b.acceleration(t0)


# --------------------------------------------------------------------------- checks
@dataclass(frozen=True, slots=True)
class Verdict:
    """A command's final check of the trajectory it built: ``ok``, the certificate when the
    check was :func:`~ptcot_opt.certify.verify`, and the shortfall in words when not ok."""

    ok: bool
    certificate: Certificate | None = None
    shortfall: str = ""


Check = Callable[[Trajectory], Verdict]


def encounter_check(encounter: Encounter, limits: Limits) -> Check:
    """The thesis's check: the exact certificate against the encounter (no margin)."""

    def check(trajectory: Trajectory) -> Verdict:
        cert = verify(trajectory, encounter, limits)
        return Verdict(
            cert.ok,
            cert,
            f"min {cert.min_separation:.3f} m < {cert.required_separation:.0f} m",
        )

    return check


def targets_check(problem: Problem) -> Check:
    """The exact test against the problem's targets (planning separation), from ``t0``."""

    def check(trajectory: Trajectory) -> Verdict:
        for tg in problem.targets:
            c = detect(trajectory, tg.trajectory, problem.horizon, separation=tg.R)
            late = [iv for iv in c.intervals if iv[1] > problem.t0]
            if late:
                return Verdict(
                    False,
                    None,
                    f"{tg.name} within {tg.R:.0f} m on {late[0][0]:.2f}-{late[0][1]:.2f} s",
                )
        return Verdict(True)

    return check


def problem_check(
    target: Encounter | Problem, limits: Limits, check: Check | None = None
) -> tuple[Problem, Check]:
    """What a command works on: an encounter's :func:`encounter_problem` with the thesis's
    :func:`encounter_check`, or a problem with ``check`` (default :func:`targets_check`)."""
    if isinstance(target, Encounter):
        problem = encounter_problem(target, limits)
        return problem, encounter_check(target, limits) if check is None else check
    return target, targets_check(target) if check is None else check
