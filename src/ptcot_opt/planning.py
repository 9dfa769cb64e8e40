"""The planning frame: Encounter, Limits, Plan, Status, the method registry and :func:`avoid`.

Every planner, rule-based or optimal, plugs in here. :func:`avoid` looks the method up, checks
its options, skips the work when there is no conflict, runs the planner, and then certifies the
returned trajectory itself with :func:`~ptcot_opt.verification.verify` (the exact piecewise
PTCOT test). A plan is ``optimal`` or ``feasible`` only when that certificate is ``ok``; a
solved but unsafe plan is downgraded to ``uncertified``. A planner that crashes yields a
``solver-error`` plan, never a leaked backend traceback.
"""

from __future__ import annotations

import enum
import functools
import importlib
import importlib.util
import math
import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any, Protocol, runtime_checkable

import numpy as np

from . import _validation as val
from .detection.single import Conflict, detect
from .exceptions import BackendNotFound, FormulationError, PtcotError, ScenarioError
from .kinematics import Aircraft, Trajectory
from .verification import Certificate, verify

__all__ = [
    "Encounter",
    "Limits",
    "Manoeuvre",
    "NoManoeuvre",
    "Plan",
    "Planner",
    "SolveStats",
    "Status",
    "available_methods",
    "avoid",
    "register_method",
]


# --------------------------------------------------------------------------- limits
@dataclass(frozen=True, slots=True)
class Limits:
    """Performance and planning limits, SI units.

    Attributes
    ----------
    v_min, v_max : airspeed bounds (m/s). ``None`` means 0.5× and 2× the own aircraft's
        nominal speed. The thesis's commands obey these (eq. 4.16-4.17).
    a_max : magnitude of the acceleration vector (m/s²), default 2 (DO-365 practice).
    turn_rate_max : heading rate bound (rad/s), default 3°/s (a standard-rate turn).
        ``None`` allows instantaneous turns (like for like with the thesis's dog-leg).
    reaction_time : the thesis's ``t_min`` (s): no manoeuvre may start before it (eq. 4.18).
    margin : extra separation (m) that planners add to ``rU + rT``; planning only, never
        detection or certification.
    max_heading_change : bound on ``|ψ - ψ_nom|`` for the optimisers (rad), default 90°, so an
        aircraft never flies backwards along its route.
    """

    v_min: float | None = None
    v_max: float | None = None
    a_max: float = 2.0
    turn_rate_max: float | None = math.radians(3.0)
    reaction_time: float = 0.0
    margin: float = 0.0
    max_heading_change: float = math.pi / 2.0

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
        lo = 0.5 * nominal_speed if self.v_min is None else self.v_min
        hi = 2.0 * nominal_speed if self.v_max is None else self.v_max
        if lo >= hi:
            raise ScenarioError(f"v_min: resolved bounds are empty ({lo} >= {hi} m/s)")
        return lo, hi

    def replace(self, **changes: Any) -> Limits:
        return replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        return {
            "v_min": self.v_min,
            "v_max": self.v_max,
            "a_max": self.a_max,
            "turn_rate_max": self.turn_rate_max,
            "reaction_time": self.reaction_time,
            "margin": self.margin,
            "max_heading_change": self.max_heading_change,
        }


# --------------------------------------------------------------------------- encounter
@dataclass(frozen=True, slots=True)
class Encounter:
    """One own aircraft, one intruder, a horizon and the limits to plan with.

    ``goal`` is the own aircraft's final point (the thesis's U5, on its nominal path) and
    ``intruder_goal`` the intruder's; both are optional and default to the position after
    ``horizon`` seconds of nominal flight. The nominal plan is the own aircraft's straight
    constant-acceleration flight. Several intruders are a planned extension: :attr:`intruders`
    already returns a tuple.
    """

    own: Aircraft
    intruder: Aircraft
    horizon: float
    limits: Limits = field(default_factory=Limits)
    name: str = ""
    goal: tuple[float, float] | None = None
    intruder_goal: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.own, Aircraft):
            raise ScenarioError(f"own: expected an Aircraft, got {type(self.own).__name__}")
        if not isinstance(self.intruder, Aircraft):
            raise ScenarioError(
                f"intruder: expected an Aircraft, got {type(self.intruder).__name__}"
            )
        if not isinstance(self.limits, Limits):
            raise ScenarioError(f"limits: expected Limits, got {type(self.limits).__name__}")
        object.__setattr__(self, "horizon", val.horizon(self.horizon))
        if self.own.speed <= 0.0:
            raise ScenarioError("own.velocity: the own aircraft must be moving to plan")
        if self.goal is not None:
            object.__setattr__(self, "goal", val.vec2(self.goal, "goal"))
        if self.intruder_goal is not None:
            object.__setattr__(self, "intruder_goal", val.vec2(self.intruder_goal, "intruder_goal"))

    @property
    def intruders(self) -> tuple[Aircraft, ...]:
        return (self.intruder,)

    @property
    def required_separation(self) -> float:
        """``rU + rT`` (m), without the planning margin."""
        return self.own.radius + self.intruder.radius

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

    def intruder_trajectory(self) -> Trajectory:
        return Trajectory.from_aircraft(self.intruder)

    def conflict(self) -> Conflict:
        """The nominal conflict (exact, no margin); computed once per distinct encounter."""
        return _nominal_conflict(self.own, self.intruder, self.horizon)

    def replace(self, **changes: Any) -> Encounter:
        return replace(self, **changes)


@functools.lru_cache(maxsize=1024)
def _nominal_conflict(own: Aircraft, intruder: Aircraft, horizon: float) -> Conflict:
    # Aircraft are frozen and hashable, and Conflict is immutable: a cache is exact.
    return detect(own, intruder, horizon)


# --------------------------------------------------------------------------- plan
class Status(enum.StrEnum):
    """Outcome of a planner, after certification. Each status is a promise:

    ``optimal``
        safe (certified) and globally optimal for the stated problem: only convex problems
        solved to optimality over an exhaustive search (qp-speed's passing orders).
    ``locally-optimal``
        safe (certified) and a local optimum (an NLP or SCP that converged); no global claim.
    ``feasible``
        safe (certified); no optimality claim (the rule-based commands, MVP).
    ``no-conflict``
        safe (certified): the nominal plan has no conflict and is kept.
    ``uncertified``
        the planner produced a plan, but the exact check found separation lost.
    ``infeasible``
        proven: no plan of this method's kind exists within the limits (the message gives
        the proof, e.g. the reachable speed envelope, or a circle already overlapping at t=0).
    ``not-found``
        the search ended without a certified plan (iteration or time limit, a local solver's
        "infeasible", no candidate cleared); no proof that none exists.
    ``solver-error``
        a backend failed or crashed; the message says how.
    """

    OPTIMAL = "optimal"
    LOCALLY_OPTIMAL = "locally-optimal"
    FEASIBLE = "feasible"
    UNCERTIFIED = "uncertified"
    INFEASIBLE = "infeasible"
    NOT_FOUND = "not-found"
    NO_CONFLICT = "no-conflict"
    SOLVER_ERROR = "solver-error"

    @property
    def safe(self) -> bool:
        """A status that asserts a certified safe trajectory."""
        return self in _SAFE

    @property
    def solved(self) -> bool:
        """A status that claims a plan (safe ones): downgraded when the certificate fails."""
        return self in (Status.OPTIMAL, Status.LOCALLY_OPTIMAL, Status.FEASIBLE)


_SAFE = frozenset({Status.OPTIMAL, Status.LOCALLY_OPTIMAL, Status.FEASIBLE, Status.NO_CONFLICT})

DEFAULT_TIME_LIMIT = 10.0
"""Default wall-clock budget of every planner (s): the ``time_limit`` option."""


class Deadline:
    """A wall-clock budget started now (``time.perf_counter``): planners poll it in their
    loops and hand :meth:`remaining` to their solvers (IPOPT's ``max_wall_time``, ...)."""

    __slots__ = ("limit", "start")

    def __init__(self, limit: float) -> None:
        self.limit = float(limit)
        self.start = time.perf_counter()

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def remaining(self) -> float:
        return self.limit - self.elapsed()

    def expired(self) -> bool:
        return self.elapsed() >= self.limit

    def message(self) -> str:
        return f"time limit of {self.limit:g} s reached (time_limit option)"


@dataclass(frozen=True, slots=True)
class Manoeuvre:
    """Typed description of what a plan does. Planners subclass it."""

    kind: str = "none"

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for name in _all_slots(type(self)):
            out[name] = _jsonable(getattr(self, name))
        return out


@dataclass(frozen=True, slots=True)
class NoManoeuvre(Manoeuvre):
    """Keep flying the nominal plan."""

    kind: str = "none"
    reason: str = ""


def _all_slots(cls: type) -> list[str]:
    names: list[str] = []
    for klass in reversed(cls.__mro__):
        for s in getattr(klass, "__slots__", ()):
            if s not in names and not s.startswith("_"):
                names.append(s)
    return names


def _jsonable(x: Any) -> Any:
    if isinstance(x, enum.Enum):
        return x.value
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if isinstance(x, Manoeuvre):
        return x.as_dict()
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    return x


@dataclass(frozen=True, slots=True)
class SolveStats:
    """Timings and solver diagnostics. Times in seconds (``time.perf_counter``)."""

    build_time: float = 0.0
    solve_time: float = 0.0
    total_time: float = 0.0
    iterations: int | None = None
    backend: str = ""
    raw_status: str = ""
    rounds: int = 0
    extra: Mapping[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {
            "build_time": self.build_time,
            "solve_time": self.solve_time,
            "total_time": self.total_time,
            "iterations": self.iterations,
            "backend": self.backend,
            "raw_status": self.raw_status,
            "rounds": self.rounds,
            "extra": _jsonable(dict(self.extra)),
        }


@dataclass(frozen=True, slots=True)
class Plan:
    """A planner's answer.

    status : :class:`Status` after certification.
    message : why, in words.
    trajectory : the own aircraft's planned trajectory (piecewise constant acceleration).
    manoeuvre : typed description (control points, speed profile, ...).
    certificate : the exact :func:`verify` result for ``trajectory``.
    objective : the planner's objective value (None for rule-based planners).
    stats : :class:`SolveStats`.
    method : the registered name of the planner.
    """

    status: Status
    message: str
    trajectory: Trajectory
    manoeuvre: Manoeuvre
    certificate: Certificate | None
    objective: float | None = None
    stats: SolveStats = field(default_factory=SolveStats)
    method: str = ""

    @property
    def safe(self) -> bool:
        """Certified safe: a safe status and an ``ok`` certificate."""
        return self.status.safe and self.certificate is not None and self.certificate.ok

    @property
    def min_separation(self) -> float:
        return math.nan if self.certificate is None else self.certificate.min_separation

    def replace(self, **changes: Any) -> Plan:
        return replace(self, **changes)


# --------------------------------------------------------------------------- planners
@runtime_checkable
class Planner(Protocol):
    """What :func:`avoid` needs from a planner object.

    ``options`` maps each accepted option name to its default; :func:`avoid` rejects any other
    name with :class:`FormulationError` before calling :meth:`plan`. A planner that declares
    ``time_limit`` receives the checked budget (s) and must return within it (polling a
    :class:`Deadline`); one that does not is called without it.
    """

    name: str
    options: Mapping[str, Any]

    def plan(self, encounter: Encounter, limits: Limits, **options: Any) -> Plan: ...


# name -> "module:attribute" (imported lazily: planner modules import this module)
_REGISTRY: dict[str, str | Planner] = {
    "thesis-position": "ptcot_opt.reference.position:ThesisPosition",
    "thesis-position-smooth": "ptcot_opt.reference.smooth:ThesisPositionSmooth",
    "thesis-speed": "ptcot_opt.reference.speed:ThesisSpeed",
    "thesis": "ptcot_opt.reference.selection:ThesisSelection",
    "qp-speed": "ptcot_opt.optimisation.qp_speed:QPSpeed",
    "nlp-heading": "ptcot_opt.optimisation.nlp:NLPHeading",
    "nlp-path": "ptcot_opt.optimisation.nlp:NLPPath",
    "scp-path": "ptcot_opt.optimisation.scp:SCPPath",
    "mvp": "ptcot_opt.peers.mvp:MVP",
}
# optional third-party modules a method needs
_REQUIRES: dict[str, str] = {"mvp": "bluesky"}
_LOADED: dict[str, Planner] = {}


def register_method(name: str, planner: str | Planner, *, requires: str | None = None) -> None:
    """Register a planner under ``name`` ("module:attr" string or a Planner object)."""
    if not isinstance(name, str) or not name:
        raise FormulationError("name: a method name must be a non-empty string")
    _REGISTRY[name] = planner
    _LOADED.pop(name, None)
    if requires:
        _REQUIRES[name] = requires


def _module_exists(target: str) -> bool:
    module = target.split(":", 1)[0]
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def available_methods() -> list[str]:
    """Registered methods whose module and optional dependencies are installed."""
    out = []
    for name, target in _REGISTRY.items():
        need = _REQUIRES.get(name)
        if need and not _module_exists(need):
            continue
        if isinstance(target, str) and not _module_exists(target):
            continue
        out.append(name)
    return out


def get_planner(method: str | Planner) -> Planner:
    """Resolve a method name (or pass a Planner through)."""
    if not isinstance(method, str):
        if isinstance(method, Planner):
            return method
        raise BackendNotFound(
            f"method: expected a method name or a Planner object, got {type(method).__name__}"
        )
    if method in _LOADED:
        return _LOADED[method]
    names = available_methods()
    if method not in names:
        raise BackendNotFound(
            f"method: unknown or unavailable method {method!r}; available: {', '.join(names)}"
        )
    target = _REGISTRY[method]
    if isinstance(target, str):
        module, attr = target.split(":", 1)
        obj = getattr(importlib.import_module(module), attr)
        planner: Planner = obj() if isinstance(obj, type) else obj
    else:
        planner = target
    _LOADED[method] = planner
    return planner


def check_options(planner: Planner, options: Mapping[str, Any]) -> dict[str, Any]:
    """Merge ``options`` over the planner's defaults; unknown names raise FormulationError.

    ``time_limit`` (s, > 0) is accepted by every planner: it defaults to the planner's own
    default, or :data:`DEFAULT_TIME_LIMIT`, and is checked here once.
    """
    allowed = dict(planner.options)
    allowed.setdefault("time_limit", DEFAULT_TIME_LIMIT)
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise FormulationError(
            f"{unknown[0]}: unknown option for method {planner.name!r}; "
            f"valid options: {', '.join(sorted(allowed)) or '(none)'}"
        )
    allowed.update(options)
    limit = option_number(allowed, "time_limit")
    if not (math.isfinite(limit) and limit > 0.0):
        raise FormulationError(f"time_limit: must be a finite number of seconds > 0, got {limit}")
    allowed["time_limit"] = limit
    return allowed


def option_number(options: Mapping[str, Any], name: str) -> float:
    """The option ``name`` as a float; a non-number (or a bool) raises FormulationError."""
    value = options[name]
    try:
        if isinstance(value, bool):
            raise TypeError
        return float(value)
    except (TypeError, ValueError):
        raise FormulationError(f"{name}: expected a number, got {value!r}") from None


def certify(plan: Plan, encounter: Encounter, limits: Limits) -> Plan:
    """Attach the exact certificate and make the status honest about it.

    A certificate that the planner already obtained from :func:`verify` for this very
    trajectory, encounter and limits is reused (the inputs are immutable); any other claim is
    re-verified.
    """
    cert = plan.certificate
    if cert is None or not cert.covers(plan.trajectory, encounter, limits):
        cert = verify(plan.trajectory, encounter, limits)
    status, message = plan.status, plan.message
    if status.solved and not cert.ok:
        status = Status.UNCERTIFIED
        message = (
            f"{message}; the exact check found separation lost "
            f"(min {cert.min_separation:.1f} m < {cert.required_separation:.1f} m)"
        ).lstrip("; ")
    return plan.replace(status=status, message=message, certificate=cert)


def no_conflict_plan(encounter: Encounter, limits: Limits, method: str) -> Plan:
    nominal = encounter.nominal()
    plan = Plan(
        status=Status.NO_CONFLICT,
        message="no conflict within the horizon: keep the nominal plan",
        trajectory=nominal,
        manoeuvre=NoManoeuvre(reason="no conflict"),
        certificate=None,
        method=method,
    )
    return certify(plan, encounter, limits)


def avoid(
    encounter: Encounter,
    method: str | Planner = "thesis",
    *,
    limits: Limits | None = None,
    **options: Any,
) -> Plan:
    """Plan an avoidance manoeuvre for ``encounter.own`` with ``method``.

    ``limits`` overrides ``encounter.limits``. Unknown options raise
    :class:`~ptcot_opt.exceptions.FormulationError`; unknown methods raise
    :class:`~ptcot_opt.exceptions.BackendNotFound` (see :func:`available_methods`). The result
    is always certified by the exact continuous-time check.
    """
    if not isinstance(encounter, Encounter):
        raise ScenarioError(f"encounter: expected an Encounter, got {type(encounter).__name__}")
    if limits is not None and not isinstance(limits, Limits):
        raise ScenarioError(f"limits: expected Limits, got {type(limits).__name__}")
    lim = encounter.limits if limits is None else limits
    planner = get_planner(method)
    opts = check_options(planner, options)
    name = planner.name
    t0 = time.perf_counter()
    if not encounter.conflict().conflict:
        plan = no_conflict_plan(encounter, lim, name)
    else:
        try:
            if "time_limit" not in planner.options:  # a user planner that does not take it
                opts.pop("time_limit")
            plan = planner.plan(encounter, lim, **opts)
        except PtcotError:
            raise
        except Exception as exc:  # a backend crash becomes a status, not a traceback
            last = traceback.extract_tb(exc.__traceback__)[-1]
            plan = Plan(
                status=Status.SOLVER_ERROR,
                message=f"{type(exc).__name__}: {exc} (at {last.filename}:{last.lineno})",
                trajectory=encounter.nominal(),
                manoeuvre=NoManoeuvre(reason="solver error"),
                certificate=None,
                method=name,
            )
        plan = certify(plan.replace(method=name), encounter, lim)
    total = time.perf_counter() - t0
    return plan.replace(stats=replace(plan.stats, total_time=total))


def run_many(encounters: Iterable[Encounter], method: str | Planner, **options: Any) -> list[Plan]:
    """Convenience: :func:`avoid` over several encounters."""
    return [avoid(e, method, **options) for e in encounters]


PlannerFactory = Callable[[], Planner]
