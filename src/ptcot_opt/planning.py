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
import importlib
import importlib.util
import math
import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .certify import Certificate, verify
from .exceptions import BackendNotFound, FormulationError, PtcotError, ScenarioError
from .kinematics import Trajectory
from .situation import Encounter, Limits, Situation

__all__ = [
    "Encounter",
    "Limits",
    "Manoeuvre",
    "NoManoeuvre",
    "Plan",
    "Planner",
    "Situation",
    "SolveStats",
    "Status",
    "available_methods",
    "avoid",
    "register_method",
]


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
    """The option ``name`` as a float; a non-number (a string or a bool included) raises
    FormulationError. The command line turns ``-o key=5`` into a number before this."""
    value = options[name]
    try:
        if isinstance(value, (bool, str, bytes)):
            raise TypeError
        return float(value)
    except (TypeError, ValueError, OverflowError):
        raise FormulationError(f"{name}: expected a number, got {value!r}") from None


def certify(plan: Plan, encounter: Situation, limits: Limits) -> Plan:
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
        worst = cert.binding
        where = f" from {worst.name}" if worst is not None and encounter.n_hazards > 1 else ""
        message = (
            f"{message}; the exact check found separation lost{where} "
            f"(clearance {cert.min_clearance:.1f} m)"
        ).lstrip("; ")
    return plan.replace(status=status, message=message, certificate=cert)


def no_conflict_plan(encounter: Situation, limits: Limits, method: str) -> Plan:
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
    encounter: Situation,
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
    if not isinstance(encounter, Situation):
        raise ScenarioError(f"situation: expected a Situation, got {type(encounter).__name__}")
    if limits is not None and not isinstance(limits, Limits):
        raise ScenarioError(f"limits: expected Limits, got {type(limits).__name__}")
    lim = encounter.limits if limits is None else limits
    planner = get_planner(method)
    opts = check_options(planner, options)
    name = planner.name
    t0 = time.perf_counter()
    if not encounter.conflicts():
        plan = no_conflict_plan(encounter, lim, name)
    elif not isinstance(encounter, Encounter):
        plan = Plan(
            status=Status.NOT_FOUND,
            message=f"{name} plans against one intruder; this situation has "
            f"{len(encounter.intruders)} intruders and {len(encounter.zones)} zones",
            trajectory=encounter.nominal(),
            manoeuvre=NoManoeuvre(reason="several hazards"),
            certificate=None,
            method=name,
        )
        plan = certify(plan, encounter, lim)
    else:
        try:
            if "time_limit" not in planner.options:  # a user planner that does not take it
                opts.pop("time_limit")
            plan = planner.plan(encounter, lim, **opts)
        except (FormulationError, BackendNotFound):
            raise  # a bad option value, or a missing backend: the caller's input
        except PtcotError as exc:
            # the situation was validated when it was built: an error from inside a planner
            # is the planner's failure on valid input, which is a status (issue 11, item 8)
            plan = Plan(
                status=Status.SOLVER_ERROR,
                message=f"{name} failed on this situation: {exc}",
                trajectory=encounter.nominal(),
                manoeuvre=NoManoeuvre(reason="planner error"),
                certificate=None,
                method=name,
            )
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
