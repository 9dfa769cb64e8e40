"""The continuous-time certificate: exact separation plus bounds checks, solver-independent.

:func:`verify` re-runs the exact piecewise PTCOT detection on a planned trajectory against the
intruder, whatever a solver claimed, and checks the trajectory against :class:`Limits`:

* speed within ``[v_min, v_max]`` (exact per segment: ``|v0 + a τ|`` is convex in τ, so its
  maximum is at a segment end and its minimum at the vertex);
* acceleration ``|a| <= a_max``, and velocity jumps at breakpoints (instantaneous speed
  changes);
* turn rate ``|v × a| / |v|² <= turn_rate_max`` (``v × a`` is constant on a segment, so the
  maximum is at the slowest point), and direction jumps (instantaneous turns);
* heading within ``max_heading_change`` of the nominal heading.

``Certificate.ok`` is about separation only; ``Certificate.exceeded`` lists the bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from . import _validation as val
from .detection.single import detect
from .exceptions import ScenarioError
from .kinematics import Aircraft, Trajectory

if TYPE_CHECKING:
    from .planning import Encounter, Limits

__all__ = ["BoundViolation", "Certificate", "verify"]

_REL = 1e-9  # relative slack on bounds: rounding in a plan is not a violation


@dataclass(frozen=True, slots=True)
class BoundViolation:
    """One bound that a trajectory exceeds, at its worst point.

    ``bound`` is one of ``"v_max"``, ``"v_min"``, ``"a_max"``, ``"turn_rate_max"``,
    ``"heading"``. ``instantaneous`` marks a jump at a breakpoint (an instantaneous turn or
    speed change: ``value`` is then ``inf`` for rates).
    """

    bound: str
    value: float
    limit: float
    t: float
    instantaneous: bool = False

    def __str__(self) -> str:
        if self.instantaneous:
            return (
                f"{self.bound}: instantaneous change at t={self.t:.2f} s (limit {self.limit:.4g})"
            )
        return f"{self.bound}: {self.value:.4g} vs limit {self.limit:.4g} at t={self.t:.2f} s"


@dataclass(frozen=True, slots=True)
class Certificate:
    """Result of :func:`verify`.

    ok : True iff the exact distance stays >= ``required_separation`` on ``[0, horizon]``.
    min_separation, t_min_separation : exact minimum centre distance and when it occurs (m, s).
    violations : the exact intervals where the distance is below ``required_separation``.
    exceeded : the bounds of ``Limits`` that the trajectory exceeds (empty if none or if no
        limits were given).
    """

    ok: bool
    min_separation: float
    t_min_separation: float
    required_separation: float
    violations: tuple[tuple[float, float], ...]
    exceeded: tuple[BoundViolation, ...]
    horizon: float
    # what was verified: (trajectory object, encounter-or-intruder object, limits). Lets
    # avoid() reuse a planner's own verify() result for the very same immutable inputs.
    subject: tuple[Any, ...] | None = field(default=None, compare=False, repr=False)

    def covers(self, trajectory: Trajectory, against: Any, limits: Any) -> bool:
        """True if this certificate was computed by :func:`verify` for exactly these inputs."""
        s = self.subject
        return s is not None and s[0] is trajectory and s[1] is against and s[2] == limits

    @property
    def clearance(self) -> float:
        """``min_separation - required_separation`` (m); negative means a loss of separation."""
        return self.min_separation - self.required_separation

    @property
    def within_limits(self) -> bool:
        return not self.exceeded

    @property
    def instantaneous_turns(self) -> tuple[float, ...]:
        return tuple(b.t for b in self.exceeded if b.instantaneous and b.bound == "turn_rate_max")

    def exceeds(self, bound: str) -> bool:
        return any(b.bound == bound for b in self.exceeded)

    def as_dict(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "min_separation": self.min_separation,
            "t_min_separation": self.t_min_separation,
            "required_separation": self.required_separation,
            "clearance": self.clearance,
            "violations": [list(v) for v in self.violations],
            "exceeded": [
                {
                    "bound": b.bound,
                    # an instantaneous change has no finite rate: None, flagged below
                    "value": b.value if math.isfinite(b.value) else None,
                    "limit": b.limit,
                    "t": b.t,
                    "instantaneous": b.instantaneous,
                }
                for b in self.exceeded
            ],
            "horizon": self.horizon,
        }


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def check_bounds(
    traj: Trajectory,
    limits: Limits,
    horizon: float,
    *,
    nominal_speed: float,
    nominal_heading: float | None = None,
    initial_velocity: tuple[float, float] | None = None,
) -> tuple[BoundViolation, ...]:
    """Every bound of ``limits`` that ``traj`` exceeds on ``[0, horizon]`` (worst point each).

    ``initial_velocity`` is the aircraft's velocity just before t = 0 (the encounter's state):
    a plan whose first piece starts with another velocity changes it instantaneously at t = 0.
    """
    v_lo, v_hi = limits.speed_bounds(nominal_speed)
    edges = traj.windows(horizon)
    starts, ends = edges[:-1], edges[1:]
    _, v0, a, dt0 = traj._locate(starts)
    v0 = v0 + a * dt0[:, None]  # velocity at each window start
    T = ends - starts
    v1 = v0 + a * T[:, None]
    s0 = np.hypot(v0[:, 0], v0[:, 1])
    s1 = np.hypot(v1[:, 0], v1[:, 1])
    a2 = (a * a).sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = np.where(a2 > 0.0, -(v0 * a).sum(axis=1) / a2, 0.0)
    tau = np.clip(tau, 0.0, T)
    vm = v0 + a * tau[:, None]
    smin = np.hypot(vm[:, 0], vm[:, 1])
    smin = np.minimum(smin, np.minimum(s0, s1))
    smax = np.maximum(s0, s1)
    out: list[BoundViolation] = []

    def worst(values: np.ndarray, times: np.ndarray, bound: str, limit: float, above: bool) -> None:
        excess = values - limit if above else limit - values
        k = int(np.argmax(excess))
        if excess[k] > _REL * max(1.0, abs(limit)):
            out.append(BoundViolation(bound, float(values[k]), limit, float(times[k])))

    t_smax = np.where(s1 >= s0, ends, starts)
    worst(smax, t_smax, "v_max", v_hi, above=True)
    worst(smin, starts + tau, "v_min", v_lo, above=False)
    worst(np.sqrt(a2), starts, "a_max", limits.a_max, above=True)
    if limits.turn_rate_max is not None:
        cross = np.abs(v0[:, 0] * a[:, 1] - v0[:, 1] * a[:, 0])
        with np.errstate(divide="ignore", invalid="ignore"):
            rate = np.where(smin > 0.0, cross / (smin * smin), np.where(cross > 0, np.inf, 0.0))
        worst(rate, starts + tau, "turn_rate_max", limits.turn_rate_max, above=True)

    # jumps at interior breakpoints, v(t-) vs v(t+), and at t = 0 against the initial state
    bps = traj.t[1:-1]  # the last breakpoint starts the constant-velocity tail: no jump
    inner = bps[bps < horizon]
    idx = np.searchsorted(traj.t, inner) - 1
    dt = inner - traj.t[idx]
    before = traj.v[idx] + traj.a[idx] * dt[:, None]
    after = traj.v[idx + 1]
    if initial_velocity is not None:
        inner = np.concatenate([[0.0], inner])
        before = np.vstack([np.asarray(initial_velocity, dtype=float), before])
        after = np.vstack([traj.v[:1], after])
    if inner.size:
        sb = np.hypot(before[:, 0], before[:, 1])
        sa = np.hypot(after[:, 0], after[:, 1])
        scale = np.maximum(1.0, np.maximum(sb, sa))
        dir_b = np.arctan2(before[:, 1], before[:, 0])
        dir_a = np.arctan2(after[:, 1], after[:, 0])
        turn = np.abs(_wrap(dir_a - dir_b))
        jump_turn = (turn > 1e-7) & (sb > 0) & (sa > 0)
        jump_speed = np.abs(sa - sb) > 1e-7 * scale
        if limits.turn_rate_max is not None:
            for k in np.flatnonzero(jump_turn):
                out.append(
                    BoundViolation(
                        "turn_rate_max",
                        math.inf,
                        limits.turn_rate_max,
                        float(inner[k]),
                        instantaneous=True,
                    )
                )
        for k in np.flatnonzero(jump_speed):
            out.append(
                BoundViolation("a_max", math.inf, limits.a_max, float(inner[k]), instantaneous=True)
            )

    if nominal_heading is not None and limits.max_heading_change < math.pi:
        vel = np.vstack([v0, v1])
        times = np.concatenate([starts, ends])
        moving = np.hypot(vel[:, 0], vel[:, 1]) > 0
        if np.any(moving):
            dev = np.abs(_wrap(np.arctan2(vel[:, 1], vel[:, 0]) - nominal_heading))
            dev = np.where(moving, dev, 0.0)
            worst(dev, times, "heading", limits.max_heading_change, above=True)
    return tuple(out)


def verify(
    trajectory: Trajectory,
    intruder: Aircraft | Trajectory | Encounter,
    limits: Limits | None = None,
    *,
    own_radius: float | None = None,
    intruder_radius: float | None = None,
    horizon: float | None = None,
    nominal_speed: float | None = None,
    nominal_heading: float | None = None,
) -> Certificate:
    """Certify ``trajectory`` against ``intruder`` in continuous time, exactly.

    ``intruder`` may be an :class:`~ptcot_opt.planning.Encounter`, which supplies the intruder,
    both radii, the horizon, the nominal speed and heading, and (unless ``limits`` is given) the
    limits. Otherwise pass ``own_radius`` and ``horizon`` (and ``intruder_radius`` when the
    intruder is a Trajectory). Separation is checked against ``rU + rT`` without the planning
    margin.
    """
    if not isinstance(trajectory, Trajectory):
        raise ScenarioError(f"trajectory: expected a Trajectory, got {type(trajectory).__name__}")
    from .planning import Encounter  # local: planning imports this module

    if isinstance(intruder, Encounter):
        enc = intruder
        other: Aircraft | Trajectory = enc.intruder
        own_radius = enc.own.radius if own_radius is None else own_radius
        horizon = enc.horizon if horizon is None else horizon
        nominal_speed = enc.own.speed if nominal_speed is None else nominal_speed
        if nominal_heading is None:
            nominal_heading = math.atan2(enc.own.velocity[1], enc.own.velocity[0])
        if limits is None:
            limits = enc.limits
    else:
        other = intruder
    if own_radius is None:
        raise ScenarioError("own_radius: required when intruder is not an Encounter")
    if horizon is None:
        raise ScenarioError("horizon: required when intruder is not an Encounter")
    rU = val.positive_float(own_radius, "own_radius")
    if isinstance(other, Aircraft):
        rT = (
            other.radius
            if intruder_radius is None
            else val.positive_float(intruder_radius, "intruder_radius")
        )
        other_traj = Trajectory.from_aircraft(other)
    elif isinstance(other, Trajectory):
        if intruder_radius is None:
            raise ScenarioError("intruder_radius: required when the intruder is a Trajectory")
        rT = val.positive_float(intruder_radius, "intruder_radius")
        other_traj = other
    else:
        raise ScenarioError(
            f"intruder: expected an Aircraft, Trajectory or Encounter, got {type(other).__name__}"
        )
    H = val.horizon(horizon)
    c = detect(trajectory, other_traj, H, separation=rU + rT)
    exceeded: tuple[BoundViolation, ...] = ()
    initial_velocity = None
    if isinstance(intruder, Encounter):
        start = intruder.own.p
        gap = float(np.hypot(*(trajectory.p[0] - start)))
        if gap > 1e-6 * (1.0 + float(np.abs(start).max())):
            raise ScenarioError(
                f"trajectory: starts at {tuple(trajectory.p[0])}, {gap:.3g} m from the "
                f"encounter's own aircraft at {intruder.own.position}"
            )
        initial_velocity = intruder.own.velocity
    if limits is not None:
        if nominal_speed is None:
            nominal_speed = float(np.hypot(*trajectory.v[0]))
        exceeded = check_bounds(
            trajectory,
            limits,
            H,
            nominal_speed=nominal_speed,
            nominal_heading=nominal_heading,
            initial_velocity=initial_velocity,
        )
    return Certificate(
        ok=not c.conflict,
        min_separation=c.min_separation,
        t_min_separation=c.t_min_separation,
        required_separation=c.required_separation,
        violations=c.intervals,
        exceeded=exceeded,
        horizon=H,
        subject=(trajectory, intruder, limits),
    )
