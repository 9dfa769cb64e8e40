"""What the own aircraft faces: :class:`Situation` (intruders and zones), :class:`Encounter`
(the thesis's case, one intruder) and the :class:`Limits` to plan within.

A situation holds the own aircraft, any number of intruders (:class:`~ptcot_opt.Aircraft` or
:class:`~ptcot_opt.hazards.Traffic`) and no-fly zones (:class:`~ptcot_opt.hazards.Zone`), a
horizon and the limits. ``Encounter(own, intruder, horizon, limits)`` is the one-intruder
situation the thesis studies, and stays the way to write it.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence
from dataclasses import KW_ONLY, FrozenInstanceError, dataclass, field, fields, replace
from typing import Any

import numpy as np

from . import _validation as val
from .detection.single import Conflict, detect
from .exceptions import ScenarioError
from .hazards import (
    Intruder,
    Traffic,
    Zone,
    hazard_clearances,
    intruder_radius,
    intruder_trajectory,
)
from .kinematics import Aircraft, Trajectory

__all__ = ["Encounter", "HazardConflict", "Limits", "Situation", "conflicts"]


# --------------------------------------------------------------------------- limits
#: Relative slack of :meth:`Limits.speed_within`.
SPEED_SLACK = 1e-6
#: The defaults of :class:`Limits`, named once: a planner that needs a scale where a bound is
#: unset reads it here, never from a number of its own (issue 31, item 3). ``a_max`` (m/s²),
#: ``turn_rate_max`` (rad/s, a standard-rate turn), and the factors of the nominal speed that
#: give ``v_min`` and ``v_max`` when they are None.
DEFAULT_A_MAX = 2.0
DEFAULT_TURN_RATE_MAX = math.radians(3.0)
V_MIN_FACTOR = 0.5
V_MAX_FACTOR = 2.0


@dataclass(frozen=True, slots=True)
class Limits:
    """Performance and planning limits, SI units.

    Attributes
    ----------
    v_min, v_max : airspeed bounds (m/s). ``None`` means 0.5× and 2× the own aircraft's
        nominal speed (:data:`V_MIN_FACTOR`, :data:`V_MAX_FACTOR`). The thesis's commands obey
        these (eq. 4.16-4.17).
    a_max : magnitude of the acceleration vector (m/s²), default 2 (DO-365 practice).
    a_long_max : bound on the along-track (longitudinal) acceleration ``|a·v|/|v|`` (m/s²),
        below ``a_max``; ``None`` (default): ``a_max`` alone bounds it. An aircraft that turns
        harder than it can change speed (BlueSky flies turns at ``g tan(bank)`` and speed
        changes at its ``axmax``) has ``a_max = g tan(bank)`` and ``a_long_max = axmax``.
    turn_rate_max : heading rate bound (rad/s), default 3°/s (a standard-rate turn).
        ``None`` allows instantaneous turns (like for like with the thesis's dog-leg).
    reaction_time : the thesis's ``t_min`` (s): no manoeuvre may start before it (eq. 4.18).
    margin : extra separation (m) that planners add to ``rU + rT``; planning only, never
        detection or certification.
    max_heading_change : bound on ``|ψ - ψ_nom|`` for the optimisers (rad), default 90°, so an
        aircraft never flies backwards along its route.
    overspeed_decay : the rate (m/s², > 0) at which a current speed above ``v_max`` must fall
        back to it; ``None`` (default): a speed above ``v_max`` breaks the bound at t = 0, and
        the planners that start from the current velocity prove that no plan exists. With a
        rate ``r`` the speed bound is ``max(v_max, V0 - r t)`` (:meth:`v_max_at`; ``V0`` the
        current speed): the aircraft is over its envelope now and may stay over it only while
        it slows back at ``r`` at least, as BlueSky's autopilot slows an aircraft above its
        envelope at ``axmax`` whatever it is commanded. Nothing changes for a speed within
        the bounds. Only the planners that declare ``recovers_speed`` plan such a recovery
        (nlp-path, nlp-heading); :func:`~ptcot_opt.avoid` answers ``not-found`` for the
        others when it applies, and the certificate checks the bound exactly.
    """

    v_min: float | None = None
    v_max: float | None = None
    a_max: float = DEFAULT_A_MAX
    turn_rate_max: float | None = DEFAULT_TURN_RATE_MAX
    reaction_time: float = 0.0
    margin: float = 0.0
    max_heading_change: float = math.pi / 2.0
    a_long_max: float | None = None
    overspeed_decay: float | None = None

    def __post_init__(self) -> None:
        if self.v_min is not None:
            object.__setattr__(self, "v_min", val.nonnegative_float(self.v_min, "v_min"))
        if self.v_max is not None:
            object.__setattr__(self, "v_max", val.positive_float(self.v_max, "v_max"))
        if self.v_min is not None and self.v_max is not None and self.v_min >= self.v_max:
            raise ScenarioError(
                f"v_min: must be < v_max, got v_min={self.v_min} and v_max={self.v_max}"
            )
        object.__setattr__(self, "a_max", val.positive_float(self.a_max, "a_max"))
        if self.a_long_max is not None:
            object.__setattr__(
                self, "a_long_max", val.positive_float(self.a_long_max, "a_long_max")
            )
        if self.overspeed_decay is not None:
            object.__setattr__(
                self, "overspeed_decay", val.positive_float(self.overspeed_decay, "overspeed_decay")
            )
        if self.turn_rate_max is not None:
            object.__setattr__(
                self, "turn_rate_max", val.positive_float(self.turn_rate_max, "turn_rate_max")
            )
        object.__setattr__(
            self, "reaction_time", val.nonnegative_float(self.reaction_time, "reaction_time")
        )
        object.__setattr__(self, "margin", val.nonnegative_float(self.margin, "margin"))
        mh = val.positive_float(self.max_heading_change, "max_heading_change")
        if mh > math.pi:
            raise ScenarioError(f"max_heading_change: must be <= pi rad, got {mh}")
        object.__setattr__(self, "max_heading_change", mh)

    def speed_bounds(self, nominal_speed: float) -> tuple[float, float]:
        """Concrete ``(v_min, v_max)`` for an aircraft whose nominal speed is given."""
        lo = V_MIN_FACTOR * nominal_speed if self.v_min is None else self.v_min
        hi = V_MAX_FACTOR * nominal_speed if self.v_max is None else self.v_max
        if lo >= hi:
            raise ScenarioError(f"v_min: resolved bounds are empty ({lo} >= {hi} m/s)")
        return lo, hi

    def speed_within(self, speed: float, nominal_speed: float) -> bool:
        """Whether ``speed`` lies in the speed bounds, up to a relative :data:`SPEED_SLACK`:
        a plan flown at a bound within its solver's tolerance (a few 1e-9) is on it, not
        outside (the planners' speed refusals are proofs, and rounding is no proof)."""
        lo, hi = self.speed_bounds(nominal_speed)
        return lo * (1.0 - SPEED_SLACK) <= speed <= hi * (1.0 + SPEED_SLACK)

    def recovery_time(self, speed: float, nominal_speed: float) -> float:
        """How long (s) a current ``speed`` above ``v_max`` may stay above it
        (:attr:`overspeed_decay`): ``(speed - v_max) / overspeed_decay``; 0 when there is no
        decay or the speed is within the bounds (up to :data:`SPEED_SLACK`)."""
        hi = self.speed_bounds(nominal_speed)[1]
        if self.overspeed_decay is None or speed <= hi * (1.0 + SPEED_SLACK):
            return 0.0
        return (speed - hi) / self.overspeed_decay

    def v_max_at(self, t: Any, speed: float, nominal_speed: float) -> np.ndarray:
        """The speed bound (m/s) at times ``t`` (s) of an aircraft flying ``speed`` at t = 0:
        ``max(v_max, speed - overspeed_decay t)`` while it recovers
        (:meth:`recovery_time`), else ``v_max``."""
        hi = self.speed_bounds(nominal_speed)[1]
        tt = np.asarray(t, dtype=float)
        r = self.overspeed_decay
        if r is None or self.recovery_time(speed, nominal_speed) == 0.0:
            return np.full(tt.shape, hi)
        return np.maximum(hi, speed - r * tt)

    @property
    def a_along(self) -> float:
        """The along-track acceleration bound (m/s²): ``min(a_max, a_long_max)``, the bound of
        a speed change on a straight path."""
        return self.a_max if self.a_long_max is None else min(self.a_max, self.a_long_max)

    @property
    def long_bound(self) -> bool:
        """True when ``a_long_max`` bounds more than ``a_max`` already does."""
        return self.a_long_max is not None and self.a_long_max < self.a_max

    def replace(self, **changes: Any) -> Limits:
        return replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        return {
            "v_min": self.v_min,
            "v_max": self.v_max,
            "a_max": self.a_max,
            "a_long_max": self.a_long_max,
            "turn_rate_max": self.turn_rate_max,
            "reaction_time": self.reaction_time,
            "margin": self.margin,
            "max_heading_change": self.max_heading_change,
            "overspeed_decay": self.overspeed_decay,
        }


# --------------------------------------------------------------------------- situation
@dataclass(frozen=True, slots=True)
class HazardConflict:
    """A nominal conflict with one hazard: the exact intervals where its clearance is < 0.

    ``index`` is the hazard's position in :attr:`Situation.hazards` (intruders, then zones).
    """

    index: int
    name: str
    kind: str  # "intruder" | "zone"
    intervals: tuple[tuple[float, float], ...]
    min_clearance: float
    t_min: float

    @property
    def t_in(self) -> float:
        return self.intervals[0][0]

    @property
    def t_out(self) -> float:
        return self.intervals[0][1]


@dataclass(frozen=True, slots=True)
class Situation:
    """The own aircraft, its intruders and no-fly zones over ``[0, horizon]``.

    Parameters
    ----------
    own : the own aircraft (its state at t = 0; its nominal plan is its straight flight).
    intruders : :class:`~ptcot_opt.Aircraft` (straight flight) or
        :class:`~ptcot_opt.hazards.Traffic` (any piecewise trajectory), in order.
    zones : :class:`~ptcot_opt.hazards.Zone` circles and polygons, in order.
    horizon : seconds, > 0 (keyword only).
    limits : the :class:`Limits` to plan within.
    goal : the own aircraft's final point (m); default: its position after ``horizon``
        seconds of nominal flight.
    name : a label.

    Hazards (intruders, then zones) may have repeated or empty names; unnamed ones are called
    ``T<i>`` and ``Z<j>`` by their index among the intruders and zones
    (:attr:`hazard_names`).
    """

    own: Aircraft
    intruders: Sequence[Intruder] = ()
    zones: Sequence[Zone] = ()
    _: KW_ONLY
    horizon: float
    limits: Limits = field(default_factory=Limits)
    goal: tuple[float, float] | None = None
    name: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.own, Aircraft):
            raise ScenarioError(f"own: expected an Aircraft, got {type(self.own).__name__}")
        intr = _as_tuple(self.intruders, "intruders")
        for i, x in enumerate(intr):
            if not isinstance(x, (Aircraft, Traffic)):
                raise ScenarioError(
                    f"intruders[{i}]: expected an Aircraft or a Traffic, got {type(x).__name__}"
                )
        object.__setattr__(self, "intruders", intr)
        zs = _as_tuple(self.zones, "zones")
        for i, z in enumerate(zs):
            if not isinstance(z, Zone):
                raise ScenarioError(f"zones[{i}]: expected a Zone, got {type(z).__name__}")
        object.__setattr__(self, "zones", zs)
        if not isinstance(self.limits, Limits):
            raise ScenarioError(f"limits: expected Limits, got {type(self.limits).__name__}")
        object.__setattr__(self, "horizon", val.horizon(self.horizon))
        if self.own.speed <= 0.0:
            raise ScenarioError("own.velocity: the own aircraft must be moving to plan")
        if self.goal is not None:
            object.__setattr__(self, "goal", val.vec2(self.goal, "goal"))
        if not isinstance(self.name, str):
            raise ScenarioError(f"name: expected a string, got {self.name!r}")

    # ----------------------------------------------------------------- hazards
    @property
    def hazards(self) -> tuple[Aircraft | Traffic | Zone, ...]:
        """Intruders, then zones, in order."""
        return (*self.intruders, *self.zones)

    @property
    def hazard_names(self) -> tuple[str, ...]:
        """Each hazard's name, or ``T<i>`` / ``Z<j>`` for unnamed ones."""
        out = [x.name or f"T{i}" for i, x in enumerate(self.intruders)]
        out += [z.name or f"Z{j}" for j, z in enumerate(self.zones)]
        return tuple(out)

    @property
    def n_hazards(self) -> int:
        return len(self.intruders) + len(self.zones)

    @property
    def intruder(self) -> Intruder:
        """The intruder of a one-intruder situation (an :class:`Encounter`)."""
        if len(self.intruders) != 1:
            raise ScenarioError(
                f"intruder: this situation has {len(self.intruders)} intruders; "
                "use .intruders (and .zones)"
            )
        return self.intruders[0]

    @property
    def single(self) -> bool:
        """One intruder and no zones: the thesis's pairwise case."""
        return len(self.intruders) == 1 and not self.zones

    @property
    def required_separation(self) -> float:
        """``rU + rT`` (m) of the one intruder, without the planning margin."""
        return self.own.radius + intruder_radius(self.intruder)

    def separation_to(self, index: int) -> float:
        """``r_own + r_i`` for intruder ``index`` (m)."""
        return self.own.radius + intruder_radius(self.intruders[index])

    # ----------------------------------------------------------------- nominal
    @property
    def v_nom(self) -> float:
        return self.own.speed

    @property
    def heading_nom(self) -> float:
        """Nominal heading of the own aircraft (rad, CCW from +x)."""
        return math.atan2(self.own.velocity[1], self.own.velocity[0])

    @property
    def goal_point(self) -> np.ndarray:
        if self.goal is not None:
            return np.array(self.goal)
        return self.nominal().position(self.horizon)

    def nominal(self) -> Trajectory:
        return Trajectory.from_aircraft(self.own)

    def intruder_trajectory(self, index: int = 0) -> Trajectory:
        """Intruder ``index``'s motion as a trajectory (index 0 for an Encounter)."""
        return intruder_trajectory(self.intruders[index])

    def conflict(self) -> Conflict:
        """The nominal conflict with the one intruder (exact, no margin)."""
        return _pair_conflict(self.own, self.intruder, self.horizon)

    def conflicts(self) -> tuple[HazardConflict, ...]:
        """Every nominal conflict, per hazard, sorted by the time the loss starts."""
        return conflicts(self)

    def lost_at_start(self) -> tuple[HazardConflict, ...]:
        """The nominal conflicts already under way at t = 0: the own aircraft is strictly
        within the separation of the hazard now (exactly, without the planning margin). Every
        plan starts at the own aircraft's position, so no plan clears these hazards."""
        return tuple(
            c for c in self.conflicts() if c.t_in <= 0.0 and self.clearance_at_start(c.index) < 0.0
        )

    def clearance_at_start(self, index: int) -> float:
        """The own aircraft's clearance (m) from hazard ``index`` (in :attr:`hazards` order) at
        t = 0: distance minus ``r_own + r_i`` for an intruder, the zone's clearance for a zone;
        exactly, without the planning margin (negative: a loss under way)."""
        n = len(self.intruders)
        if index < n:
            q = self.intruder_trajectory(index).position(0.0)
            return float(np.hypot(*(self.own.p - q))) - self.separation_to(index)
        return float(self.zones[index - n].clearance(self.own.p, self.own.radius))

    def replace(self, **changes: Any) -> Situation:
        """A copy with some fields changed (validated again); one intruder and no zones make
        an :class:`Encounter`."""
        values = {f.name: getattr(self, f.name) for f in fields(Situation) if f.name != "_"}
        extra = {"intruder_goal": getattr(self, "intruder_goal", None)}
        if "intruder" in changes:
            values["intruders"] = (changes.pop("intruder"),)
        if "intruder_goal" in changes:
            extra["intruder_goal"] = changes.pop("intruder_goal")
        unknown = sorted(set(changes) - set(values))
        if unknown:
            raise ScenarioError(f"{unknown[0]}: not a field of Situation")
        values.update(changes)
        intr, zs = tuple(values["intruders"]), tuple(values["zones"])
        if (
            isinstance(self, Encounter)
            and len(intr) == 1
            and not zs
            and isinstance(intr[0], Aircraft)
        ):
            return Encounter(
                values["own"],
                intr[0],
                values["horizon"],
                values["limits"],
                name=values["name"],
                goal=values["goal"],
                intruder_goal=extra["intruder_goal"],
            )
        return Situation(
            values["own"],
            intr,
            zs,
            horizon=values["horizon"],
            limits=values["limits"],
            goal=values["goal"],
            name=values["name"],
        )


def _as_tuple(items: Any, field_name: str) -> tuple[Any, ...]:
    if isinstance(items, (Aircraft, Traffic, Zone)):
        return (items,)
    if isinstance(items, (str, bytes)) or not isinstance(items, Iterable):
        raise ScenarioError(f"{field_name}: expected a sequence, got {type(items).__name__}")
    return tuple(items)


class Encounter(Situation):
    """The thesis's case: one own aircraft, one intruder, a horizon and the limits.

    ``Encounter(own, intruder, horizon, limits)`` is a :class:`Situation` with one intruder and
    no zones. ``intruder_goal`` is the intruder's final point, used in figures only.
    """

    __slots__ = ("intruder_goal",)
    intruder_goal: tuple[float, float] | None

    def __init__(
        self,
        own: Aircraft,
        intruder: Aircraft,
        horizon: float,
        limits: Limits | None = None,
        name: str = "",
        goal: tuple[float, float] | None = None,
        intruder_goal: tuple[float, float] | None = None,
    ) -> None:
        if not isinstance(intruder, Aircraft):
            raise ScenarioError(
                f"intruder: expected an Aircraft, got {type(intruder).__name__} "
                "(a Traffic intruder goes in a Situation)"
            )
        Situation.__init__(
            self,
            own,
            (intruder,),
            (),
            horizon=horizon,
            limits=Limits() if limits is None else limits,
            goal=goal,
            name=name,
        )
        ig = None if intruder_goal is None else val.vec2(intruder_goal, "intruder_goal")
        object.__setattr__(self, "intruder_goal", ig)

    @property
    def intruder(self) -> Aircraft:
        """The intruder (straight flight, constant velocity or acceleration)."""
        return self.intruders[0]  # type: ignore[return-value]

    def replace(self, **changes: Any) -> Encounter:
        """A copy with some fields changed (validated again)."""
        out = Situation.replace(self, **changes)
        if not isinstance(out, Encounter):
            raise ScenarioError(
                "replace: an Encounter keeps one Aircraft intruder and no zones; "
                "build a Situation instead"
            )
        return out

    def __setattr__(self, name: str, value: Any) -> None:
        raise FrozenInstanceError(f"cannot assign to field {name!r}")

    def __delattr__(self, name: str) -> None:
        raise FrozenInstanceError(f"cannot delete field {name!r}")

    def __repr__(self) -> str:
        return (
            f"Encounter(own={self.own!r}, intruder={self.intruder!r}, horizon={self.horizon!r}, "
            f"limits={self.limits!r}, name={self.name!r})"
        )


# --------------------------------------------------------------------------- conflicts
@functools.lru_cache(maxsize=1024)
def _pair_conflict(own: Aircraft, intruder: Intruder, horizon: float) -> Conflict:
    # Aircraft are frozen and hashable (Traffic hashes by identity, and is immutable), and a
    # Conflict is immutable: the cache is exact.
    if isinstance(intruder, Aircraft):
        return detect(own, intruder, horizon)
    return detect(
        Trajectory.from_aircraft(own),
        intruder.trajectory,
        horizon,
        separation=own.radius + intruder.radius,
    )


def conflicts(situation: Situation) -> tuple[HazardConflict, ...]:
    """Every nominal conflict of ``situation``, one record per hazard in conflict, sorted by
    the time its first loss starts (then by hazard index). Exact: the certificate of the
    nominal trajectory (:func:`~ptcot_opt.certify.verify`)."""
    if not isinstance(situation, Situation):
        raise ScenarioError(f"situation: expected a Situation, got {type(situation).__name__}")
    return _nominal_conflicts(situation)


@functools.lru_cache(maxsize=1024)
def _nominal_conflicts(situation: Situation) -> tuple[HazardConflict, ...]:
    records = hazard_clearances(situation.nominal(), situation)
    out = [
        HazardConflict(r.index, r.name, r.kind, r.violations, r.min_clearance, r.t_min)
        for r in records
        if r.violations
    ]
    out.sort(key=lambda c: (c.intervals[0][0], c.index))
    return tuple(out)
