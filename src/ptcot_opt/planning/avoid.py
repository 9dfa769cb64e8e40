"""The one entry point :func:`avoid`: options checked once, the nominal conflict skipped, the
planner run within its time limit, and its plan certified exactly, whatever it claimed."""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from dataclasses import replace
from typing import Any

from ..certify import certify_clock, verify
from ..exceptions import BackendNotFound, FormulationError, PtcotError, ScenarioError
from ..kinematics import Trajectory
from ..situation import Encounter, Limits, Situation
from .base import DEFAULT_TIME_LIMIT, Plan, Status
from .options import TIME_LIMIT, Options
from .registry import Planner, get_planner

__all__ = [
    "avoid",
    "certify",
    "check_options",
    "default_resofach",
    "no_conflict_plan",
    "option_number",
    "run_many",
    "warm_options",
]


def check_options(planner: Planner, options: Mapping[str, Any]) -> dict[str, Any]:
    """Every option of ``planner``: the given ones checked, the others at their defaults.

    A planner that declares :class:`~ptcot_opt.planning.options.Options` has them parsed
    against the declaration (types, bounds, choices; unknown names raise
    :class:`FormulationError`). A user planner with a plain mapping of defaults gets unknown
    names refused and ``time_limit`` (s, > 0) checked, with :data:`DEFAULT_TIME_LIMIT` as its
    default.
    """
    declared = planner.options
    if isinstance(declared, Options):
        unknown = sorted(set(options) - set(declared))
        if unknown:
            return declared.parse(options, planner.name)  # raises, naming the method
        try:
            return declared.parse(options, planner.name)
        except FormulationError as exc:  # a value the declaration refuses: name the method too
            raise FormulationError(f"{planner.name}: {exc}") from None
    allowed = dict(declared)
    allowed.setdefault("time_limit", DEFAULT_TIME_LIMIT)
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise FormulationError(
            f"{unknown[0]}: unknown option for method {planner.name!r}; "
            f"valid options: {', '.join(sorted(allowed)) or '(none)'}"
        )
    allowed.update(options)
    allowed["time_limit"] = TIME_LIMIT.parse("time_limit", allowed["time_limit"])
    return allowed


def warm_options(method: str, options: Mapping[str, Any], guess: Trajectory) -> dict[str, Any]:
    """``options`` for a receding-horizon replan from ``guess`` (the plan being flown, from
    now on): ``guess=guess, search="local"`` when ``method`` takes a guess (nlp-heading,
    nlp-path, scp-path) and ``options`` set neither; otherwise ``options`` unchanged (a copy).
    The closed loop and the BlueSky plugin replan this way."""
    out = dict(options)
    if "guess" in get_planner(method).options and not {"guess", "search"} & set(out):
        out.update(guess=guess, search="local")
    return out


OPTIMISER_RESOFACH = 1.1
"""The default RFACH of the local optimisers (the methods that take a ``guess``)."""


def default_resofach(method: str) -> float:
    """The planning margin factor RFACH that ``method`` replans with in closed loop (the
    simulation, the BlueSky plugin) unless one is given: :data:`OPTIMISER_RESOFACH` for the
    local optimisers (the methods that take a ``guess``, as in :func:`warm_options`:
    nlp-heading, nlp-path, scp-path), 1.0 for the others and for ``"none"``.

    An optimiser's plan is the smallest change that clears, so it lies on the separation
    constraint, and under state prediction the next cycle's picture (a neighbour one second
    further into its own manoeuvre) invalidates it: the aircraft replans almost every cycle.
    A 10 % margin, checked without it, absorbs that. The rule-based methods overshoot by
    construction, and the margin cost them losses in the density sweep
    (``formulations/sim.md``, benchmarks/RESULTS.md), so they keep 1.0."""
    if method == "none":
        return 1.0
    return OPTIMISER_RESOFACH if "guess" in get_planner(method).options else 1.0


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
    plan = Plan.unplanned(
        Status.NO_CONFLICT,
        "no conflict within the horizon: keep the nominal plan",
        nominal,
        reason="no conflict",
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
    c0, n0 = certify_clock()
    if not encounter.conflicts():
        plan = no_conflict_plan(encounter, lim, name)
    elif not (isinstance(encounter, Encounter) or getattr(planner, "multi_hazard", False)):
        plan = _not_planned(
            encounter,
            lim,
            name,
            f"{name} plans against one Aircraft intruder and no zone; this situation "
            f"has {len(encounter.intruders)} intruders and {len(encounter.zones)} zones",
            "several hazards",
        )
    elif _recovering(encounter, lim) and not getattr(planner, "recovers_speed", False):
        v = encounter.own.speed
        plan = _not_planned(
            encounter,
            lim,
            name,
            f"overspeed_decay: {name} plans no recovery from a speed above v_max "
            f"(the own aircraft flies {v:.6g} m/s, v_max is "
            f"{lim.speed_bounds(v)[1]:.6g} m/s); nlp-path and nlp-heading do",
            "speed recovery",
        )
    else:
        try:
            if "time_limit" not in planner.options:  # a user planner that does not take it
                opts.pop("time_limit")
            plan = planner.plan(encounter, lim, **opts)
        except (FormulationError, BackendNotFound):
            raise  # a bad option value, or a missing backend: the caller's input
        except Exception as exc:
            if isinstance(exc, PtcotError):
                # the situation was validated when it was built: an error from inside a
                # planner is its failure on valid input, which is a status (issue 11, item 8)
                message, reason = f"{name} failed on this situation: {exc}", "planner error"
            else:  # a backend crash becomes a status, not a traceback
                last = traceback.extract_tb(exc.__traceback__)[-1]
                where = f"(at {last.filename}:{last.lineno})"
                message, reason = f"{type(exc).__name__}: {exc} {where}", "solver error"
            plan = Plan.unplanned(
                Status.SOLVER_ERROR, message, encounter.nominal(), reason=reason, method=name
            )
        plan = certify(plan.replace(method=name), encounter, lim)
    total = time.perf_counter() - t0
    c1, n1 = certify_clock()
    extra = {**plan.stats.extra, "certify_time": c1 - c0, "certify_calls": n1 - n0}
    return plan.replace(stats=replace(plan.stats, total_time=total, extra=extra))


def _not_planned(sit: Situation, limits: Limits, name: str, message: str, reason: str) -> Plan:
    """A ``not-found`` plan for a situation ``name`` does not plan: the nominal, certified."""
    plan = Plan.unplanned(Status.NOT_FOUND, message, sit.nominal(), reason=reason, method=name)
    return certify(plan, sit, limits)


def _recovering(sit: Situation, limits: Limits) -> bool:
    """Whether the own aircraft is above ``v_max`` and ``limits`` let it slow back
    (:attr:`Limits.overspeed_decay`)."""
    return limits.recovery_time(sit.own.speed, sit.own.speed) > 0.0


def run_many(encounters: Iterable[Encounter], method: str | Planner, **options: Any) -> list[Plan]:
    """Convenience: :func:`avoid` over several encounters."""
    return [avoid(e, method, **options) for e in encounters]


PlannerFactory = Callable[[], Planner]
