"""Clarabel backend adapter: one conic QP, solved directly on CSC matrices, timed, its verdict
mapped through one status table.

The problem is ``min ½ x'Px + q'x`` subject to ``A x + s = b`` with ``s`` in the product of a
zero cone (the first ``n_zero`` rows: equalities) and a non-negative cone (the other rows:
``A x <= b``). :func:`solve` sets Clarabel up and solves; any backend failure, a Rust panic
included, becomes a raw status string and never leaks. A solve that does not reach ``Solved``
is retried with the settings of :data:`RETRIES` in turn (each attempt gets the remaining time
of the caller's deadline), and the best verdict is kept. Setup and solve times are reported
apart (``perf_counter``).

Statuses go through :data:`STATUS` (Clarabel's ``SolverStatus`` names) into
:class:`~ptcot_opt.planning.Status`; a name not in the table, or a setup/solve exception, is a
solver error (:func:`map_status`). These are verdicts on one convex problem: a caller that
plans decides what they mean for its plan (qp-speed: ``formulations/qp-speed.md`` §6, §10).

An infeasibility verdict is only a claim: :func:`farkas_holds` checks its certificate.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from ..planning import Deadline, Status

__all__ = [
    "INFEASIBLE",
    "MAX_SOLVE_TIME",
    "RETRIES",
    "STATUS",
    "QPResult",
    "farkas_holds",
    "map_status",
    "settings",
    "solve",
]

FloatArray = NDArray[Any]

#: Clarabel ``SolverStatus`` name -> our status (one table; anything else is a solver error).
STATUS: Mapping[str, Status] = {
    "Solved": Status.OPTIMAL,
    "AlmostSolved": Status.FEASIBLE,
    "PrimalInfeasible": Status.INFEASIBLE,
    "AlmostPrimalInfeasible": Status.INFEASIBLE,
    "DualInfeasible": Status.SOLVER_ERROR,  # unbounded: impossible for a bounded QP
    "AlmostDualInfeasible": Status.SOLVER_ERROR,
    "MaxIterations": Status.SOLVER_ERROR,
    "MaxTime": Status.SOLVER_ERROR,
    "NumericalError": Status.SOLVER_ERROR,
    "InsufficientProgress": Status.SOLVER_ERROR,
    "Unsolved": Status.SOLVER_ERROR,
    "CallbackTerminated": Status.SOLVER_ERROR,
}

INFEASIBLE = ("PrimalInfeasible", "AlmostPrimalInfeasible")
"""The raw verdicts that claim primal infeasibility (check them with :func:`farkas_holds`)."""

MAX_SOLVE_TIME = 10.0
"""Clarabel's own time limit per attempt (s), within the caller's remaining budget."""

#: The ladder of attempts: fast (no iterative refinement); iterative refinement with tight
#: infeasibility tolerances (a false "PrimalInfeasible" at iteration 1 on long, nearly
#: redundant rows is resolved there); the same without equilibration (another scaling of the
#: same problem).
RETRIES: tuple[Mapping[str, Any], ...] = (
    {},
    {"iterative_refinement_enable": True, "tol_infeas_abs": 1e-12, "tol_infeas_rel": 1e-12},
    {
        "iterative_refinement_enable": True,
        "tol_infeas_abs": 1e-12,
        "tol_infeas_rel": 1e-12,
        "equilibrate_enable": False,
    },
)

_RANK = {"Solved": 0, "AlmostSolved": 1, "PrimalInfeasible": 2, "AlmostPrimalInfeasible": 3}


def map_status(raw: str) -> Status:
    """Our :class:`Status` for a Clarabel status name (unknown names: solver error)."""
    return STATUS.get(raw, Status.SOLVER_ERROR)


def settings(refine: bool = False, time_limit: float = MAX_SOLVE_TIME, **extra: Any) -> Any:
    """Clarabel settings: silent, presolve on, 200 iterations, one thread, the time limit
    clipped to ``[1 ms, MAX_SOLVE_TIME]``. Iterative refinement of the KKT solves is off unless
    ``refine``: on well-scaled, banded QPs it halves the solve time and changes nothing
    measurable; :func:`solve` retries with it. ``extra`` sets any other field."""
    import clarabel

    st = clarabel.DefaultSettings()
    st.verbose = False
    st.presolve_enable = True
    st.iterative_refinement_enable = refine
    st.max_iter = 200
    st.time_limit = max(1e-3, min(MAX_SOLVE_TIME, time_limit))
    st.max_threads = 1  # qdldl is serial; no thread pool to start
    for k, v in extra.items():
        setattr(st, k, v)
    return st


@dataclass(slots=True)
class QPResult:
    """One :func:`solve`: the kept verdict, its primal ``x`` and dual ``z`` (None after a
    failure), iterations, setup and solve times (s, summed over the attempts) and the number
    of attempts."""

    raw: str = "NotRun"
    x: FloatArray | None = None
    z: FloatArray | None = None
    iterations: int = 0
    setup_time: float = 0.0
    solve_time: float = 0.0
    attempts: int = 0

    @property
    def status(self) -> Status:
        return map_status(self.raw)


def solve(
    P: sp.csc_matrix,
    q: FloatArray,
    A: sp.csc_matrix,
    b: FloatArray,
    n_zero: int,
    deadline: Deadline | None = None,
    retries: Sequence[Mapping[str, Any]] = RETRIES,
) -> QPResult:
    """Set up and solve; any backend failure becomes a raw status (``SetupError: ...`` or
    ``SolveError: ...``, a solver error).

    The attempts of ``retries`` run in turn until one is ``Solved`` (or the ``deadline``
    expires; each attempt gets the remaining time, at most :data:`MAX_SOLVE_TIME`); the best
    verdict is kept (solved, almost solved, infeasible, then the last failure) and the times
    and iterations are summed.
    """
    out = QPResult()
    best: tuple[int, str, FloatArray | None, FloatArray | None] | None = None
    for extra in retries:
        remaining = deadline.remaining() if deadline is not None else MAX_SOLVE_TIME
        if out.attempts and remaining <= 0.0:
            break
        out.attempts += 1
        t0 = time.perf_counter()
        try:
            import clarabel

            cones = [clarabel.ZeroConeT(n_zero), clarabel.NonnegativeConeT(A.shape[0] - n_zero)]
            st = settings(bool(extra), remaining, **extra)
            solver = clarabel.DefaultSolver(P, q, A, b, cones, st)
        except BaseException as exc:  # pyo3 panics derive from BaseException
            if isinstance(exc, (KeyboardInterrupt, SystemExit)):
                raise
            out.setup_time += time.perf_counter() - t0
            out.raw = f"SetupError: {type(exc).__name__}: {exc}"
            return out
        t1 = time.perf_counter()
        out.setup_time += t1 - t0
        try:
            sol = solver.solve()
            raw = str(sol.status)
            x = np.asarray(sol.x, dtype=float)
            z = np.asarray(sol.z, dtype=float)
            out.iterations += int(sol.iterations)
        except BaseException as exc:
            if isinstance(exc, (KeyboardInterrupt, SystemExit)):
                raise
            raw, x, z = f"SolveError: {type(exc).__name__}: {exc}", None, None
        out.solve_time += time.perf_counter() - t1
        rank = _RANK.get(raw, 9)
        if best is None or rank < best[0] or (rank == 9 and best[0] == 9):
            best = (rank, raw, x, z)
        if raw == "Solved":
            break
    if best is not None:
        _, out.raw, out.x, out.z = best
    return out


def farkas_holds(
    A: sp.csc_matrix, b: FloatArray, n_zero: int, z: FloatArray | None, box: FloatArray
) -> bool:
    """Whether ``z`` proves ``{x : A x + s = b, s_zero = 0, s_rest >= 0, |x| <= box}`` empty.

    For such an ``x``, ``z'b = z'A x + z's >= (A'z)'x >= -|A'z|'box`` when the inequality part
    of ``z`` is non-negative (it is clipped to be). So ``z'b + |A'z|'box < 0`` is a proof, once
    it holds by more than the rounding of the sums that compute it: a dot product of length
    ``n`` is off by at most ``n ε`` times the sum of its terms' magnitudes (``ε`` the machine
    epsilon), so the margin is ``4 (m + n) ε (|b|'|z| + (|A|'|z|)'box)`` for ``A`` of shape
    ``(m, n)``. The caller supplies a ``box`` that every feasible point of its problem
    satisfies; the problem is then infeasible.
    """
    if z is None or z.size != A.shape[0] or not np.all(np.isfinite(z)):
        return False
    z = z.copy()
    z[n_zero:] = np.maximum(z[n_zero:], 0.0)
    r = A.T @ z
    lhs = float(b @ z) + float(np.abs(r) @ box)
    scale = float(np.abs(b) @ np.abs(z)) + float(np.abs(A).T @ np.abs(z) @ box)
    eps = float(np.finfo(float).eps)
    return lhs < -4.0 * (A.shape[0] + A.shape[1]) * eps * scale
