"""cvxpy backend adapter: solve a (DPP-parametrised) convex problem with Clarabel, timed, and
map cvxpy's problem status into :class:`~ptcot_opt.planning.Status`.

:data:`CVXPY_STATUS` is the one table. It says what the solve proves about *the convex problem
that was solved*, with the same meanings as :mod:`ptcot_opt.solvers.clarabel`'s table for
Clarabel's own statuses: ``optimal`` (Clarabel solved it: a global optimum of that convex
problem), ``feasible`` (solved to reduced accuracy), ``infeasible`` (a certificate of primal
infeasibility of that convex problem); anything else (unbounded, an iteration or time limit,
a numerical failure, an unknown status) is a solver error. The caller turns these into a
plan's claim: a convex planner may keep them, a local method such as ``scp-path`` (whose
subproblems are convexifications around an iterate) claims a local optimum at best and turns
a subproblem's "infeasible" into ``not-found`` (see :data:`ptcot_opt.planners.scp.SCP_STATUS`).
A failing solve is a result with a status, never an exception.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..exceptions import BackendNotFound
from ..planning import Status

__all__ = [
    "CVXPY_STATUS",
    "TIME_LIMIT_STATUS",
    "ConvexResult",
    "cvxpy_module",
    "map_status",
    "solve",
]

#: cvxpy's ``problem.status`` (with Clarabel) -> :class:`Status` of the convex problem solved.
CVXPY_STATUS: Mapping[str, Status] = {
    "optimal": Status.OPTIMAL,
    "optimal_inaccurate": Status.FEASIBLE,
    "infeasible": Status.INFEASIBLE,
    "infeasible_inaccurate": Status.INFEASIBLE,
    "unbounded": Status.SOLVER_ERROR,
    "unbounded_inaccurate": Status.SOLVER_ERROR,
    "infeasible_or_unbounded": Status.SOLVER_ERROR,
    "user_limit": Status.SOLVER_ERROR,  # Clarabel's iteration or time limit
    "solver_error": Status.SOLVER_ERROR,
}

#: The raw status of a solve stopped by the ``time_limit`` (cvxpy's word for Clarabel's
#: ``MaxTime``).
TIME_LIMIT_STATUS = "user_limit"


def map_status(raw: str) -> Status:
    """cvxpy's status to a :class:`Status` (unknown statuses are ``SOLVER_ERROR``).

    >>> map_status("optimal").value, map_status("infeasible").value, map_status("?").value
    ('optimal', 'infeasible', 'solver-error')
    """
    return CVXPY_STATUS.get(raw, Status.SOLVER_ERROR)


def cvxpy_module() -> Any:
    """The cvxpy module, with Clarabel installed (else :class:`BackendNotFound`)."""
    try:
        import cvxpy
    except ImportError as exc:  # pragma: no cover - cvxpy is a core dependency
        raise BackendNotFound("cvxpy: the cvxpy backend is not installed") from exc
    if "CLARABEL" not in cvxpy.installed_solvers():  # pragma: no cover
        raise BackendNotFound("clarabel: the Clarabel solver is not installed for cvxpy")
    return cvxpy


@dataclass(frozen=True, slots=True)
class ConvexResult:
    """One solve: the mapped ``status``, cvxpy's ``raw_status`` verbatim (or ``"solver
    error: ..."``), the optimal ``value`` (NaN unless solved), the wall ``solve_time`` (s)
    and whether the time limit stopped it."""

    status: Status
    raw_status: str
    value: float
    solve_time: float
    timed_out: bool = False


def solve(problem: Any, *, time_limit: float = math.inf) -> ConvexResult:
    """Solve the cvxpy ``problem`` with Clarabel within ``time_limit`` seconds (no warm start:
    the answer depends on the parameters only). The variables hold the solution when the
    status is ``optimal`` or ``feasible``."""
    cp = cvxpy_module()
    t0 = time.perf_counter()
    kwargs: dict[str, Any] = {"solver": cp.CLARABEL, "warm_start": False}
    if math.isfinite(time_limit):
        kwargs["time_limit"] = max(float(time_limit), 1e-3)
    try:
        with warnings.catch_warnings():  # "inaccurate" is a status, not a warning
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(**kwargs)
        raw = str(problem.status)
    except cp.error.SolverError as exc:
        raw = f"solver error: {exc}"
    elapsed = time.perf_counter() - t0
    status = map_status(raw)
    value = float(problem.value) if status in (Status.OPTIMAL, Status.FEASIBLE) else math.nan
    return ConvexResult(
        status=status,
        raw_status=raw,
        value=value,
        solve_time=elapsed,
        timed_out=raw == TIME_LIMIT_STATUS and elapsed >= 0.99 * time_limit,
    )
