"""What a planner returns: :class:`Plan`, its :class:`Status`, :class:`Manoeuvre` and
:class:`SolveStats` (the :class:`~ptcot_opt.planning.budgets.Deadline` every planner polls is in
:mod:`ptcot_opt.planning.budgets`)."""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from ..certify import Certificate
from ..io.jsonutil import to_jsonable
from ..kinematics import Trajectory

__all__ = [
    "DEFAULT_TIME_LIMIT",
    "Manoeuvre",
    "NoManoeuvre",
    "Plan",
    "SolveStats",
    "Status",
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


@dataclass(frozen=True, slots=True)
class Manoeuvre:
    """Typed description of what a plan does. Planners subclass it."""

    kind: str = "none"

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for name in _all_slots(type(self)):
            out[name] = to_jsonable(getattr(self, name))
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
            "extra": to_jsonable(dict(self.extra)),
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

    def timed(self, since: float) -> Plan:
        """This plan with ``stats.total_time`` the time since ``since`` (a
        ``time.perf_counter()`` reading): what every planner does before it returns."""
        return replace(self, stats=replace(self.stats, total_time=time.perf_counter() - since))

    @classmethod
    def unplanned(
        cls,
        status: Status,
        message: str,
        trajectory: Trajectory,
        *,
        reason: str | None = None,
        certificate: Certificate | None = None,
        stats: SolveStats | None = None,
        method: str = "",
    ) -> Plan:
        """A plan that makes no manoeuvre and flies ``trajectory`` (its nominal flight):
        ``infeasible`` with a proof in ``message``, ``not-found`` or an error saying why, or
        ``no-conflict``. Its :class:`NoManoeuvre` gives ``reason`` (default: the message)."""
        return cls(
            status=status,
            message=message,
            trajectory=trajectory,
            manoeuvre=NoManoeuvre(reason=message if reason is None else reason),
            certificate=certificate,
            stats=SolveStats() if stats is None else stats,
            method=method,
        )


# --------------------------------------------------------------------------- planners
