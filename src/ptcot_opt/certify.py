"""The continuous-time certificate: exact clearance from every hazard, and the bounds.

:func:`verify` checks a planned trajectory of the own aircraft, whatever a solver claimed:

* **separation** from every hazard of a :class:`~ptcot_opt.situation.Situation`, exactly, on
  every window between breakpoints (no sampling anywhere): against an intruder the piecewise
  PTCOT polynomial (quadratic or quartic per window); against a circle zone the same, with a
  stationary centre; against a polygon zone the edges' signed distances (quadratics), the
  vertices' PTCOT quartics and an exact inside/outside record (``formulations/certificate.md``);
* **bounds** of :class:`~ptcot_opt.situation.Limits`: speed within ``[v_min, v_max]`` (exact per
  segment: ``|v0 + a τ|`` is convex in τ), ``|a| <= a_max`` and velocity jumps at breakpoints,
  the along-track ``|a·v|/|v| <= a_long_max`` (largest at a segment's end), turn rate
  ``|v × a| / |v|²`` (constant ``v × a`` per segment) and direction jumps, heading
  within ``max_heading_change`` of the nominal heading.

``Certificate.ok`` means ``min_clearance >= 0``: separation from every hazard. The bounds are
apart, in ``Certificate.exceeded``.
"""

from __future__ import annotations

import functools
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ParamSpec, TypeVar

import numpy as np

from . import _validation as val
from .exceptions import ScenarioError
from .geometry import wrap_pi
from .hazards import HazardRecord, Traffic, hazard_clearances, merge_intervals
from .kinematics import Aircraft, Trajectory
from .situation import Limits, Situation

__all__ = [
    "BoundViolation",
    "Certificate",
    "HazardRecord",
    "certify_clock",
    "check_bounds",
    "hazard_clearances",
    "verify",
]

_REL = 1e-9  # relative slack on bounds: rounding in a plan is not a violation


@dataclass(frozen=True, slots=True)
class BoundViolation:
    """One bound that a trajectory exceeds, at its worst point.

    ``bound`` is one of ``"v_max"``, ``"v_min"``, ``"a_max"``, ``"a_long_max"``,
    ``"turn_rate_max"``, ``"heading"``. ``instantaneous`` marks a jump at a breakpoint (an
    instantaneous turn or speed change: ``value`` is then ``inf`` for rates).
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

    ok : ``min_clearance >= 0``: separation from every hazard on ``[0, horizon]``.
    min_clearance : the minimum clearance over all hazards (m); ``inf`` without hazards.
    hazards : one :class:`HazardRecord` per intruder, then per zone, in order.
    violations : where any hazard's clearance is < 0 (sorted, merged intervals).
    exceeded : the bounds of ``Limits`` that the trajectory exceeds (empty if none or if no
        limits were given); apart from ``ok``.
    min_separation, t_min_separation, required_separation : with exactly one intruder, the
        exact minimum centre distance to it, when, and ``rU + rT`` (the thesis's terms);
        NaN otherwise.
    """

    ok: bool
    min_clearance: float
    hazards: tuple[HazardRecord, ...]
    violations: tuple[tuple[float, float], ...]
    exceeded: tuple[BoundViolation, ...]
    horizon: float
    min_separation: float = math.nan
    t_min_separation: float = math.nan
    required_separation: float = math.nan
    # what was verified: (trajectory object, situation-or-intruder object, limits). Lets
    # avoid() reuse a planner's own verify() result for the very same immutable inputs.
    subject: tuple[Any, ...] | None = field(default=None, compare=False, repr=False)

    def covers(self, trajectory: Trajectory, against: Any, limits: Any) -> bool:
        """True if this certificate was computed by :func:`verify` for exactly these inputs."""
        s = self.subject
        return s is not None and s[0] is trajectory and s[1] is against and s[2] == limits

    @property
    def clearance(self) -> float:
        """The minimum clearance over all hazards (m); negative means a loss."""
        return self.min_clearance

    @property
    def binding(self) -> HazardRecord | None:
        """The hazard with the smallest clearance."""
        return min(self.hazards, key=lambda h: h.min_clearance) if self.hazards else None

    @property
    def within_limits(self) -> bool:
        return not self.exceeded

    @property
    def instantaneous_turns(self) -> tuple[float, ...]:
        return tuple(b.t for b in self.exceeded if b.instantaneous and b.bound == "turn_rate_max")

    def exceeds(self, bound: str) -> bool:
        return any(b.bound == bound for b in self.exceeded)

    def as_dict(self) -> dict[str, Any]:
        def num(x: float) -> float | None:
            return x if math.isfinite(x) else None

        return {
            "ok": self.ok,
            "min_clearance": num(self.min_clearance),
            "min_separation": num(self.min_separation),
            "t_min_separation": num(self.t_min_separation),
            "required_separation": num(self.required_separation),
            "clearance": num(self.min_clearance),
            "violations": [list(v) for v in self.violations],
            "hazards": [h.as_dict() for h in self.hazards],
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
    t_rec = limits.recovery_time(nominal_speed, nominal_speed)
    if 0.0 < t_rec < horizon:  # the kink of the recovering bound max(v_max, V0 - r t)
        edges = np.union1d(edges, [t_rec])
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

    def worst(values: np.ndarray, times: np.ndarray, bound: str, limit: Any, above: bool) -> None:
        lim = np.broadcast_to(np.asarray(limit, dtype=float), values.shape)
        excess = values - lim if above else lim - values
        k = int(np.argmax(excess))
        if excess[k] > _REL * max(1.0, abs(float(lim[k]))):
            out.append(BoundViolation(bound, float(values[k]), float(lim[k]), float(times[k])))

    if t_rec > 0.0:
        # |v| is convex on a window and the bound linear on it (the kink is an edge), so
        # |v| - bound is largest at an end
        b0 = limits.v_max_at(starts, nominal_speed, nominal_speed)
        b1 = limits.v_max_at(ends, nominal_speed, nominal_speed)
        at_end = s1 - b1 >= s0 - b0
        worst(np.where(at_end, s1, s0), np.where(at_end, ends, starts), "v_max",
              np.where(at_end, b1, b0), above=True)  # fmt: skip
    else:
        t_smax = np.where(s1 >= s0, ends, starts)
        worst(smax, t_smax, "v_max", v_hi, above=True)
    worst(smin, starts + tau, "v_min", v_lo, above=False)
    worst(np.sqrt(a2), starts, "a_max", limits.a_max, above=True)
    if limits.a_long_max is not None:
        # the along-track component a·v/|v| is nondecreasing in τ on a piece (its derivative
        # is (|a|²|v|² - (a·v)²)/|v|³ >= 0), so its largest magnitude is at an end; at zero
        # speed the whole of a is along-track
        at0, at1 = _along(v0, a, s0), _along(v1, a, s1)
        worst(np.maximum(at0, at1), np.where(at1 >= at0, ends, starts), "a_long_max",
              limits.a_long_max, above=True)  # fmt: skip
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
        turn = np.abs(wrap_pi(dir_a - dir_b))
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
            dev = np.abs(wrap_pi(np.arctan2(vel[:, 1], vel[:, 0]) - nominal_heading))
            dev = np.where(moving, dev, 0.0)
            worst(dev, times, "heading", limits.max_heading_change, above=True)
    return tuple(out)


def _along(v: np.ndarray, a: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """``|a·v|/|v|`` per row (``|a|`` where ``v = 0``)."""
    dot = np.abs((v * a).sum(axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(speed > 0.0, dot / speed, np.hypot(a[:, 0], a[:, 1]))


class _Clock(threading.local):
    seconds = 0.0
    calls = 0


_CLOCK = _Clock()
P = ParamSpec("P")
R = TypeVar("R")


def _clocked(fn: Callable[P, R]) -> Callable[P, R]:
    """``fn`` counted by :func:`certify_clock` (its time and its calls)."""

    @functools.wraps(fn)
    def timed(*args: P.args, **kwargs: P.kwargs) -> R:
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            _CLOCK.seconds += time.perf_counter() - t0
            _CLOCK.calls += 1

    return timed


def certify_clock() -> tuple[float, int]:
    """The time (s) this thread has spent in :func:`verify`, and its number of calls, since
    it started: a profile counter (``avoid`` reports the difference over a plan as
    ``stats.extra["certify_time"]``, ``ptcot bench --suite speed`` splits plans with it); no
    result depends on it."""
    return _CLOCK.seconds, _CLOCK.calls


@_clocked
def verify(
    trajectory: Trajectory,
    against: Situation | Aircraft | Traffic | Trajectory,
    limits: Limits | None = None,
    *,
    own_radius: float | None = None,
    intruder_radius: float | None = None,
    horizon: float | None = None,
    nominal_speed: float | None = None,
    nominal_heading: float | None = None,
) -> Certificate:
    """Certify ``trajectory`` against every hazard in continuous time, exactly.

    ``against`` is a :class:`~ptcot_opt.situation.Situation` (an
    :class:`~ptcot_opt.situation.Encounter` included), which supplies the hazards, the own
    radius, the horizon, the nominal speed and heading, and (unless ``limits`` is given) the
    limits; the trajectory must start at the own aircraft's position. Or a single intruder (an
    :class:`~ptcot_opt.Aircraft`, a :class:`~ptcot_opt.hazards.Traffic`, or a bare
    :class:`~ptcot_opt.Trajectory` with ``intruder_radius``), with ``own_radius`` and
    ``horizon``. Separation is checked without the planning margin. Timed by
    :func:`certify_clock`.
    """
    if not isinstance(trajectory, Trajectory):
        raise ScenarioError(f"trajectory: expected a Trajectory, got {type(trajectory).__name__}")
    if limits is not None and not isinstance(limits, Limits):
        raise ScenarioError(f"limits: expected Limits, got {type(limits).__name__}")
    initial_velocity = None
    if isinstance(against, Situation):
        sit = against
        own_r = (
            sit.own.radius if own_radius is None else val.positive_float(own_radius, "own_radius")
        )
        H = sit.horizon if horizon is None else val.horizon(horizon)
        nominal_speed = sit.own.speed if nominal_speed is None else nominal_speed
        if nominal_heading is None:
            nominal_heading = sit.heading_nom
        if limits is None:
            limits = sit.limits
        start = sit.own.p
        gap = float(np.hypot(*(trajectory.p[0] - start)))
        if gap > 1e-6 * (1.0 + float(np.abs(start).max())):
            raise ScenarioError(
                f"trajectory: starts at {tuple(trajectory.p[0])}, {gap:.3g} m from the "
                f"situation's own aircraft at {sit.own.position}"
            )
        initial_velocity = sit.own.velocity
    else:
        if own_radius is None:
            raise ScenarioError("own_radius: required when verifying against a single intruder")
        if horizon is None:
            raise ScenarioError("horizon: required when verifying against a single intruder")
        own_r = val.positive_float(own_radius, "own_radius")
        H = val.horizon(horizon)
        if isinstance(against, Aircraft):
            intr: Aircraft | Traffic = (
                against
                if intruder_radius is None
                else against.replace(radius=val.positive_float(intruder_radius, "intruder_radius"))
            )
        elif isinstance(against, Traffic):
            intr = against
        elif isinstance(against, Trajectory):
            if intruder_radius is None:
                raise ScenarioError("intruder_radius: required when the intruder is a Trajectory")
            intr = Traffic(against, val.positive_float(intruder_radius, "intruder_radius"))
        else:
            raise ScenarioError(
                "against: expected a Situation, an Aircraft, a Traffic or a Trajectory, got "
                f"{type(against).__name__}"
            )
        # a stand-in own aircraft: only its radius is used
        v0 = trajectory.v[0]
        own = Aircraft(tuple(trajectory.p[0]), tuple(v0) if np.any(v0) else (1.0, 0.0), own_r)
        sit = Situation(own, (intr,), horizon=H)
    records = hazard_clearances(trajectory, sit, own_radius=own_r, horizon=H)
    exceeded: tuple[BoundViolation, ...] = ()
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
    m = min((r.min_clearance for r in records), default=math.inf)
    min_sep = t_sep = req = math.nan
    if len(sit.intruders) == 1:
        rec = records[0]
        req = own_r + float(sit.intruders[0].radius)
        min_sep, t_sep = rec.min_clearance + req, rec.t_min
    return Certificate(
        ok=m >= 0.0,
        min_clearance=m,
        hazards=records,
        violations=merge_intervals([iv for r in records for iv in r.violations]),
        exceeded=exceeded,
        horizon=H,
        min_separation=min_sep,
        t_min_separation=t_sep,
        required_separation=req,
        subject=(trajectory, against, limits),
    )
