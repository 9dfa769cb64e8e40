"""CasADi backend adapter: build a parametric NLP once, re-solve it many times (IPOPT or fatrop).

The formulations (:mod:`ptcot_opt.optimisation.nlp`) describe their problem as CasADi SX
expressions of the decision vector ``x`` and a parameter vector ``p``. :func:`build` turns
them into an ``nlpsol`` object (``expand=True``, solver output silenced) and caches it under a
key the caller chooses (grid, mode, backend, solver options); :func:`solve` runs it with new
parameters, bounds and an initial guess, timed with ``perf_counter``, and maps the solver's own
return status through :data:`SOLVER_STATUS`. A failing solve is a result with a status, never
an exception.

Two backends (``BACKENDS``):

* ``"ipopt"``: IPOPT with MUMPS, for any NLP.
* ``"fatrop"``: fatrop, a structure-exploiting interior-point method for optimal control
  problems (a Riccati recursion instead of a sparse LDLᵀ factorisation). It needs the NLP in
  stage-wise form: ``x = (x_0, u_0, x_1, u_1, ..., x_N)``; the rows ordered stage by stage,
  each stage's gap-closing dynamics ``x_{k+1} - F(x_k, u_k)`` (tagged ``True`` in
  ``equality``) followed by that stage's path rows, which depend on ``(x_k, u_k)`` only. CasADi
  detects the stage sizes itself (``structure_detection="auto"``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..exceptions import BackendNotFound, FormulationError
from ..planning import Status

__all__ = [
    "BACKENDS",
    "FATROP_FLAGS",
    "FATROP_STATUS",
    "IPOPT_STATUS",
    "SOLVER_STATUS",
    "BuiltNLP",
    "NLPResult",
    "build",
    "cache_clear",
    "map_status",
    "solve",
]

FloatArray = NDArray[np.float64]

BACKENDS = ("fatrop", "ipopt")

#: IPOPT ``return_status`` -> :class:`Status`. Anything not listed is a solver error.
IPOPT_STATUS: Mapping[str, Status] = {
    "Solve_Succeeded": Status.OPTIMAL,
    "Solved_To_Acceptable_Level": Status.FEASIBLE,
    "Infeasible_Problem_Detected": Status.INFEASIBLE,
}

#: fatrop's return flag (``stats()["fatrop"]["return_flag"]``, its ``IpSolverReturnFlag``
#: enum) -> the raw status string kept on the plan. ``-1`` is CasADi's "exception inside the
#: solver".
FATROP_FLAGS: Mapping[int, str] = {
    -1: "Exception",
    0: "Success",
    1: "MaxIterExceeded",
    2: "StopAtAcceptablePoint",
    3: "LocalInfeasibility",
    4: "LineSearchFailed",
    5: "ErrorInStepComputation",
    6: "Unknown",
}

#: fatrop's raw status -> :class:`Status`. Anything not listed is a solver error.
FATROP_STATUS: Mapping[str, Status] = {
    "Success": Status.OPTIMAL,
    "StopAtAcceptablePoint": Status.FEASIBLE,
    "LocalInfeasibility": Status.INFEASIBLE,
}

#: The one status table: backend -> raw status -> :class:`Status`.
SOLVER_STATUS: Mapping[str, Mapping[str, Status]] = {
    "ipopt": IPOPT_STATUS,
    "fatrop": FATROP_STATUS,
}


def map_status(raw: str, backend: str = "ipopt") -> Status:
    """A backend's raw status to a :class:`Status` (unknown statuses are ``SOLVER_ERROR``).

    >>> map_status("Solve_Succeeded").value, map_status("Maximum_Iterations_Exceeded").value
    ('optimal', 'solver-error')
    >>> map_status("Success", "fatrop").value, map_status("LineSearchFailed", "fatrop").value
    ('optimal', 'solver-error')
    """
    return SOLVER_STATUS.get(backend, {}).get(raw, Status.SOLVER_ERROR)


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
    backend: str = "ipopt"


@dataclass(frozen=True, slots=True)
class NLPResult:
    """One solver run. ``raw_status`` is the solver's own status, kept verbatim (IPOPT's
    ``return_status``; for fatrop the name of its return flag, see :data:`FATROP_FLAGS`)."""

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
    make: Callable[[], Sequence[Any]],
    *,
    ipopt: Mapping[str, Any] | None = None,
    backend: str = "ipopt",
    options: Mapping[str, Any] | None = None,
) -> tuple[BuiltNLP, bool]:
    """Return the solver cached under ``(backend, key)``, building it with ``make()`` if needed.

    ``make`` returns SX expressions ``(x, p, f, g)``, or ``(x, p, f, g, equality)`` where
    ``equality`` tags each row of ``g`` that is a gap-closing dynamics row (required by
    ``backend="fatrop"``). ``options`` are the backend's own options (``ipopt`` is the older
    spelling for IPOPT's). Returns ``(built, cached)``.
    """
    if backend not in BACKENDS:
        raise FormulationError(f"backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
    full_key = (backend, key)
    hit = _CACHE.get(full_key)
    if hit is not None:
        return hit, True
    ca = _casadi()
    t0 = time.perf_counter()
    spec = tuple(make())
    x, p, f, g = spec[:4]
    equality = spec[4] if len(spec) > 4 else None
    solver_opts = dict(ipopt or {})
    solver_opts.update(options or {})
    opts: dict[str, Any] = {"expand": True, "print_time": False, "error_on_fail": False}
    if backend == "ipopt":
        opts["ipopt.print_level"] = 0
        opts["ipopt.sb"] = "yes"
        for name, value in solver_opts.items():
            opts[f"ipopt.{name}"] = value
    else:
        if equality is None:
            raise FormulationError("backend: fatrop needs the stage-wise form (equality tags)")
        opts["structure_detection"] = "auto"
        opts["equality"] = [bool(e) for e in equality]
        opts["fatrop"] = {"print_level": 0, **solver_opts}
    solver = ca.nlpsol("ptcot_nlp", backend, {"x": x, "p": p, "f": f, "g": g}, opts)
    built = BuiltNLP(
        solver=solver,
        n_x=int(x.numel()),
        n_g=int(g.numel()),
        n_p=int(p.numel()),
        build_time=time.perf_counter() - t0,
        backend=backend,
    )
    _CACHE[full_key] = built
    return built, False


def _evict(built: BuiltNLP) -> None:
    for k in [k for k, v in _CACHE.items() if v is built]:
        del _CACHE[k]


def _raw_status(backend: str, st: Mapping[str, Any]) -> str:
    if backend == "ipopt":
        return str(st.get("return_status", "unknown"))
    if st.get("return_status") == -1:
        return FATROP_FLAGS[-1]
    flag = st.get("fatrop", {}).get("return_flag")
    if flag is None:
        return "unknown"
    return FATROP_FLAGS.get(int(flag), f"return_flag {int(flag)}")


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
    """Run the solver once. Exceptions inside CasADi become a ``SOLVER_ERROR`` result.

    A fatrop solver that raised (e.g. an option fatrop rejects) is left in an undefined state
    by CasADi's interface: later calls ignore the options. It is dropped from the cache, so
    the next :func:`build` with its key builds a fresh one.
    """
    t0 = time.perf_counter()
    try:
        sol = built.solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        st = built.solver.stats()
        raw = _raw_status(built.backend, st)
        iters = int(st.get("iter_count", 0))
        x = np.asarray(sol["x"], dtype=float).ravel()
        lam_g = np.asarray(sol["lam_g"], dtype=float).ravel()
        lam_x = np.asarray(sol["lam_x"], dtype=float).ravel()
        f = float(sol["f"])
    except Exception as exc:  # CasADi raises RuntimeError on evaluation failures
        if built.backend == "fatrop":
            _evict(built)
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
        status = map_status(raw, built.backend)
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
