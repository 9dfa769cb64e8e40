"""CasADi + IPOPT backend adapter: build a parametric NLP once, re-solve it many times.

The formulations (:mod:`ptcot_opt.optimisation.nlp`) describe their problem as CasADi SX
expressions of the decision vector ``x`` and a parameter vector ``p``. :func:`build` turns
them into an ``nlpsol`` object (``expand=True``, IPOPT silenced) and caches it under a key the
caller chooses (grid, mode, solver options); :func:`solve` runs it with new parameters, bounds
and an initial guess, timed with ``perf_counter``, and maps IPOPT's ``return_status`` through
:data:`IPOPT_STATUS`. A failing solve is a result with a status, never an exception.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..exceptions import BackendNotFound
from ..planning import Status

__all__ = ["IPOPT_STATUS", "BuiltNLP", "NLPResult", "build", "cache_clear", "map_status", "solve"]

FloatArray = NDArray[np.float64]

#: IPOPT ``return_status`` -> :class:`Status`. Anything not listed is a solver error.
IPOPT_STATUS: Mapping[str, Status] = {
    "Solve_Succeeded": Status.OPTIMAL,
    "Solved_To_Acceptable_Level": Status.FEASIBLE,
    "Infeasible_Problem_Detected": Status.INFEASIBLE,
}


def map_status(raw: str) -> Status:
    """IPOPT's raw status to a :class:`Status` (unknown statuses are ``SOLVER_ERROR``).

    >>> map_status("Solve_Succeeded").value, map_status("Maximum_Iterations_Exceeded").value
    ('optimal', 'solver-error')
    """
    return IPOPT_STATUS.get(raw, Status.SOLVER_ERROR)


def _casadi() -> Any:
    try:
        import casadi
    except ImportError as exc:  # pragma: no cover - casadi is a core dependency
        raise BackendNotFound("casadi: the CasADi backend is not installed") from exc
    return casadi


@dataclass(frozen=True, slots=True)
class BuiltNLP:
    """A built ``nlpsol`` and its sizes; ``build_time`` is the one-off construction cost (s)."""

    solver: Any
    n_x: int
    n_g: int
    n_p: int
    build_time: float


@dataclass(frozen=True, slots=True)
class NLPResult:
    """One IPOPT run. ``raw_status`` is IPOPT's own ``return_status`` string, kept verbatim."""

    x: FloatArray
    lam_g: FloatArray
    lam_x: FloatArray
    objective: float
    status: Status
    raw_status: str
    iterations: int
    solve_time: float


_CACHE: dict[Hashable, BuiltNLP] = {}


def cache_clear() -> None:
    """Forget every built solver (the next :func:`build` rebuilds)."""
    _CACHE.clear()


def build(
    key: Hashable,
    make: Callable[[], tuple[Any, Any, Any, Any]],
    *,
    ipopt: Mapping[str, Any] | None = None,
) -> tuple[BuiltNLP, bool]:
    """Return the solver cached under ``key``, building it with ``make()`` if needed.

    ``make`` returns SX expressions ``(x, p, f, g)``. Returns ``(built, cached)``.
    """
    hit = _CACHE.get(key)
    if hit is not None:
        return hit, True
    ca = _casadi()
    t0 = time.perf_counter()
    x, p, f, g = make()
    opts: dict[str, Any] = {
        "expand": True,
        "print_time": False,
        "error_on_fail": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
    }
    for name, value in (ipopt or {}).items():
        opts[f"ipopt.{name}"] = value
    solver = ca.nlpsol("ptcot_nlp", "ipopt", {"x": x, "p": p, "f": f, "g": g}, opts)
    built = BuiltNLP(
        solver=solver,
        n_x=int(x.numel()),
        n_g=int(g.numel()),
        n_p=int(p.numel()),
        build_time=time.perf_counter() - t0,
    )
    _CACHE[key] = built
    return built, False


def solve(
    built: BuiltNLP,
    *,
    x0: FloatArray,
    p: FloatArray,
    lbx: FloatArray,
    ubx: FloatArray,
    lbg: FloatArray,
    ubg: FloatArray,
) -> NLPResult:
    """Run IPOPT once. Exceptions inside CasADi become a ``SOLVER_ERROR`` result."""
    t0 = time.perf_counter()
    try:
        sol = built.solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        st = built.solver.stats()
        raw = str(st.get("return_status", "unknown"))
        iters = int(st.get("iter_count", 0))
        x = np.asarray(sol["x"], dtype=float).ravel()
        lam_g = np.asarray(sol["lam_g"], dtype=float).ravel()
        lam_x = np.asarray(sol["lam_x"], dtype=float).ravel()
        f = float(sol["f"])
    except Exception as exc:  # CasADi raises RuntimeError on evaluation failures
        return NLPResult(
            x=np.asarray(x0, dtype=float),
            lam_g=np.zeros(built.n_g),
            lam_x=np.zeros(built.n_x),
            objective=float("nan"),
            status=Status.SOLVER_ERROR,
            raw_status=f"exception: {type(exc).__name__}: {exc}",
            iterations=0,
            solve_time=time.perf_counter() - t0,
        )
    if not (np.all(np.isfinite(x)) and np.isfinite(f)):
        status = Status.SOLVER_ERROR
    else:
        status = map_status(raw)
    return NLPResult(
        x=x,
        lam_g=lam_g,
        lam_x=lam_x,
        objective=f,
        status=status,
        raw_status=raw,
        iterations=iters,
        solve_time=time.perf_counter() - t0,
    )
