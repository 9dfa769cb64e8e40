"""CasADi backend adapter: build a parametric NLP once, re-solve it many times (IPOPT or fatrop).

The formulations (:mod:`ptcot_opt.planners.nlp.planner`) describe their problem as CasADi SX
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

Two properties the planners rely on:

* **Same input, same answer.** CasADi's fatrop interface (3.8) keeps one fatrop solver per
  ``nlpsol`` and rebuilds it when the *bound pattern* changes (which rows and variables are
  equalities, inequalities, or free: ``lb == ub``, finite, or ``±inf`` on both sides), and the
  rebuilt solver runs with fatrop's *default* options instead of the ones given to
  :func:`build` (its ``max_iter``, ``tol``, ...). A cached solver then answered differently
  after a plan with another pattern (e.g. ``turn_rate_max=None``, which frees the turn rows).
  :func:`build` therefore keys a fatrop solver by its bound pattern too (``bounds=``), so a
  cached solver never meets a second pattern. With that, a solve's answer does not depend on
  what the solver solved before (tested bit for bit, in-process and in a worker).
* **A wall-clock budget** (``time_limit`` of :func:`solve`). IPOPT gets an iteration callback
  that stops it when the budget is spent (``User_Requested_Stop``). fatrop 1.1.8 has no
  wall-time option and ignores CasADi's ``iteration_callback``, and it can loop for ever inside
  one iteration (its inertia correction has no upper bound on the regularisation). So fatrop
  solves run in a worker process, one per cached solver, ``fork()``-ed from this process
  after the build (the build is not repeated) and fed through a pipe; a worker that overruns
  the budget is killed (raw status ``"TimeLimit"``), and so is one whose solve raised, and
  the next solve forks a fresh one. A pipe round trip costs well under a millisecond; the
  first solve of a solver pays the fork (a few ms). Threads share the workers, one request
  at a time. A worker forked while other threads run could deadlock on a lock one of them
  held at the fork; it is then killed at the time limit like a looping fatrop, so the budget
  holds either way. Where ``fork`` is unavailable (Windows), fatrop runs in-process and the
  budget is only checked between solves (``NLPResult.guarded`` is False).
* **Two solves at once** (:func:`prefetch`). A multistart search knows its next start while it
  solves the current one: :func:`prefetch` sends that next solve to a second worker of the
  same solver, and :func:`solve`, asked later for the same arguments (compared by a hash of
  every array), collects its answer instead of solving again. The answer is bit for bit the
  one a fresh solve would give (the worker is a fork of the same never-advanced solver), so
  plans do not depend on it; only the wall time does. A solver has at most two workers, so
  at most two of its solves run at once; a solve asked for while both run prefetches that
  nobody collected drops one. :func:`cancel_prefetch` drops every prefetch not collected (the
  planners call it when a plan ends, so nothing of one plan runs on into the next; a
  prefetched fatrop that loops is killed then). On by default where ``fork`` exists and the
  machine has at least two cores; ``PTCOT_PREFETCH=0`` in the environment turns it off.
"""

from __future__ import annotations

import atexit
import contextlib
import hashlib
import math
import os
import pickle
import select
import signal
import threading
import time
import warnings
from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._types import FloatArray
from ..exceptions import BackendNotFound, FormulationError
from ..planning import Status

__all__ = [
    "BACKENDS",
    "FATROP_FLAGS",
    "FATROP_STATUS",
    "IPOPT_STATUS",
    "SOLVER_STATUS",
    "TIME_LIMIT_STATUS",
    "BuildTimeout",
    "BuiltNLP",
    "NLPResult",
    "bound_pattern",
    "build",
    "cache_clear",
    "can_fork",
    "cancel_prefetch",
    "map_status",
    "prefetch",
    "prefetch_enabled",
    "solve",
    "wait_for_builds",
]


BACKENDS = ("fatrop", "ipopt")

#: IPOPT ``return_status`` -> :class:`Status`. Anything not listed is a solver error.
#: A converged interior-point method gives a *local* optimum (``locally-optimal``); its
#: "infeasible" is local infeasibility (a point where the constraint violation is locally
#: minimal), not a proof that no plan exists: ``not-found``.
IPOPT_STATUS: Mapping[str, Status] = {
    "Solve_Succeeded": Status.LOCALLY_OPTIMAL,
    "Solved_To_Acceptable_Level": Status.FEASIBLE,
    "Infeasible_Problem_Detected": Status.NOT_FOUND,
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

#: The raw status of a solve stopped by :func:`solve`'s ``time_limit``: IPOPT's own word for
#: a stop requested by the iteration callback, and this module's for a killed fatrop child.
TIME_LIMIT_STATUS: Mapping[str, str] = {"ipopt": "User_Requested_Stop", "fatrop": "TimeLimit"}

#: fatrop's raw status -> :class:`Status`. Anything not listed is a solver error.
FATROP_STATUS: Mapping[str, Status] = {
    "Success": Status.LOCALLY_OPTIMAL,
    "StopAtAcceptablePoint": Status.FEASIBLE,
    "LocalInfeasibility": Status.NOT_FOUND,
}

#: The one status table: backend -> raw status -> :class:`Status`.
SOLVER_STATUS: Mapping[str, Mapping[str, Status]] = {
    "ipopt": IPOPT_STATUS,
    "fatrop": FATROP_STATUS,
}


def map_status(raw: str, backend: str = "ipopt") -> Status:
    """A backend's raw status to a :class:`Status` (unknown statuses are ``SOLVER_ERROR``).

    >>> map_status("Solve_Succeeded").value, map_status("Maximum_Iterations_Exceeded").value
    ('locally-optimal', 'solver-error')
    >>> map_status("Success", "fatrop").value, map_status("LineSearchFailed", "fatrop").value
    ('locally-optimal', 'solver-error')
    >>> map_status("LocalInfeasibility", "fatrop").value
    'not-found'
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
    """A built ``nlpsol`` and its sizes; ``build_time`` is the one-off construction cost (s).

    ``deadline`` is the IPOPT iteration callback that enforces :func:`solve`'s time limit
    (None for fatrop, which is guarded by a forked child instead).
    """

    solver: Any
    n_x: int
    n_g: int
    n_p: int
    build_time: float
    backend: str = "ipopt"
    deadline: Any = None


@dataclass(frozen=True, slots=True)
class NLPResult:
    """One solver run. ``raw_status`` is the solver's own status, kept verbatim (IPOPT's
    ``return_status``; for fatrop the name of its return flag, see :data:`FATROP_FLAGS`).

    ``timed_out``: stopped by the time limit (raw status :data:`TIME_LIMIT_STATUS`).
    ``guarded``: the time limit was enforced inside the solve (IPOPT's callback, or fatrop in a
    child process); False when fatrop ran in-process (no ``fork``, or other threads running).
    """

    x: FloatArray
    lam_g: FloatArray
    lam_x: FloatArray
    objective: float
    status: Status
    raw_status: str
    iterations: int
    solve_time: float
    timed_out: bool = False
    guarded: bool = True


_CACHE: dict[Hashable, BuiltNLP] = {}


def cache_clear() -> None:
    """Forget every built solver (the next :func:`build` rebuilds) and stop their workers."""
    stop_workers()
    _CACHE.clear()


def bound_pattern(*bounds: FloatArray) -> str:
    """A digest of which entries of ``(lbx, ubx, lbg, ubg)`` make equalities, inequalities or
    free rows: the structure CasADi's fatrop interface derives from the bounds.

    >>> import numpy as np
    >>> a = bound_pattern(np.zeros(2), np.ones(2), np.zeros(1), np.zeros(1))
    >>> a == bound_pattern(np.zeros(2), 2 * np.ones(2), np.ones(1), np.ones(1))
    True
    >>> a == bound_pattern(np.zeros(2), np.ones(2), np.zeros(1), np.full(1, np.inf))
    False
    """
    if len(bounds) % 2:
        raise ValueError("bound_pattern: expected (lower, upper) pairs")
    codes = []
    for lo, hi in zip(bounds[::2], bounds[1::2], strict=True):
        lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        free = np.isneginf(lo) & np.isposinf(hi)
        codes.append(np.where(lo == hi, 1, np.where(free, 0, 2)).astype(np.int8))
    return hashlib.sha1(np.concatenate(codes).tobytes()).hexdigest()


def _deadline_callback(ca: Any, n_x: int, n_g: int, n_p: int) -> Any:
    """An ``iteration_callback`` that asks IPOPT to stop once ``perf_counter()`` passes its
    ``stop_at`` attribute (set by :func:`solve` before each run)."""

    class _Deadline(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.stop_at = math.inf
            self.construct("ptcot_deadline", {})

        def get_n_in(self) -> int:
            return int(ca.nlpsol_n_out())

        def get_n_out(self) -> int:
            return 1

        def get_name_in(self, i: int) -> str:
            return str(ca.nlpsol_out(i))

        def get_name_out(self, i: int) -> str:
            return "ret"

        def get_sparsity_in(self, i: int) -> Any:
            n = ca.nlpsol_out(i)
            size = {"f": 1, "x": n_x, "lam_x": n_x, "g": n_g, "lam_g": n_g, "lam_p": n_p}
            return ca.Sparsity.dense(size[n]) if n in size else ca.Sparsity(0, 0)

        def eval(self, arg: Any) -> list[int]:
            return [1 if time.perf_counter() >= self.stop_at else 0]

    return _Deadline()


def build(
    key: Hashable,
    make: Callable[[], Sequence[Any]],
    *,
    ipopt: Mapping[str, Any] | None = None,
    backend: str = "ipopt",
    options: Mapping[str, Any] | None = None,
    bounds: Sequence[FloatArray] | None = None,
    timeout: float | None = None,
) -> tuple[BuiltNLP, bool]:
    """Return the solver cached under ``(backend, key)``, building it with ``make()`` if needed.

    ``timeout`` (s): build in a background thread and wait at most that long, else raise
    :class:`BuildTimeout` (the build finishes in the background and is cached: the wall-clock
    budget of the caller is kept even with a cold cache). None: build here.

    ``make`` returns SX expressions ``(x, p, f, g)``, or ``(x, p, f, g, equality)`` where
    ``equality`` tags each row of ``g`` that is a gap-closing dynamics row (required by
    ``backend="fatrop"``). ``options`` are the backend's own options (``ipopt`` is the older
    spelling for IPOPT's). ``bounds = (lbx, ubx, lbg, ubg)``, the bounds the solver will be
    called with: for fatrop their :func:`bound_pattern` joins the key (see the module
    docstring); required for fatrop. Returns ``(built, cached)``.
    """
    if backend not in BACKENDS:
        raise FormulationError(f"backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
    full_key: Hashable = (backend, key)
    if backend == "fatrop":
        if bounds is None:
            raise FormulationError("bounds: a fatrop solver is keyed by its bound pattern")
        full_key = (backend, key, bound_pattern(*bounds))
    hit = _CACHE.get(full_key)
    if hit is not None:
        return hit, True
    if timeout is not None:
        return _build_within(full_key, timeout, make, ipopt, backend, options)
    return _construct(full_key, make, ipopt, backend, options), False


class BuildTimeout(Exception):
    """:func:`build` ran out of its ``timeout``; the build goes on in the background and is
    cached when done (the next :func:`build` of the key waits for it or finds it). A process
    that exits meanwhile waits for it first (at most :data:`EXIT_WAIT` s): CasADi building
    in a thread while the interpreter shuts down crashes the process."""


_BUILDING: dict[Hashable, threading.Thread] = {}
_BUILD_LOCK = threading.Lock()


def _build_within(
    full_key: Hashable,
    timeout: float,
    make: Callable[[], Sequence[Any]],
    ipopt: Mapping[str, Any] | None,
    backend: str,
    options: Mapping[str, Any] | None,
) -> tuple[BuiltNLP, bool]:
    """Build in a thread (CasADi releases the GIL while it builds) and wait for it at most
    ``timeout`` s; :class:`BuildTimeout` beyond. One thread per key at a time."""
    errors: list[BaseException] = []
    with _BUILD_LOCK:
        thread = _BUILDING.get(full_key)
        if thread is None:

            def work() -> None:
                try:
                    _construct(full_key, make, ipopt, backend, options)
                except BaseException as exc:  # reported to the waiting caller
                    errors.append(exc)
                finally:
                    with _BUILD_LOCK:
                        _BUILDING.pop(full_key, None)

            thread = threading.Thread(target=work, name="ptcot-nlp-build", daemon=True)
            _BUILDING[full_key] = thread
            thread.start()
    thread.join(max(timeout, 0.0))
    if thread.is_alive():
        raise BuildTimeout(f"the solver's build did not finish in {timeout:.3g} s")
    if errors:
        raise errors[0]
    hit = _CACHE.get(full_key)
    if hit is None:  # pragma: no cover - another thread's build failed
        raise BuildTimeout("the solver's build failed in another thread")
    return hit, False


def wait_for_builds(timeout: float) -> bool:
    """Wait at most ``timeout`` s for the background builds to finish; whether they did. A
    fatrop worker is forked only when none runs (a fork while a thread of CasADi builds could
    copy a lock it holds)."""
    end = time.perf_counter() + max(timeout, 0.0)
    while True:
        with _BUILD_LOCK:
            pending = list(_BUILDING.values())
        if not pending:
            return True
        left = end - time.perf_counter()
        if left <= 0.0:
            return False
        pending[0].join(left)


EXIT_WAIT = 600.0  # s: the longest an exiting process waits for a background build


def _finish_builds() -> None:
    wait_for_builds(EXIT_WAIT)


atexit.register(_finish_builds)


def _construct(
    full_key: Hashable,
    make: Callable[[], Sequence[Any]],
    ipopt: Mapping[str, Any] | None,
    backend: str,
    options: Mapping[str, Any] | None,
) -> BuiltNLP:
    """Build the ``nlpsol`` of ``make()`` and cache it under ``full_key``."""
    ca = _casadi()
    t0 = time.perf_counter()
    spec = tuple(make())
    x, p, f, g = spec[:4]
    equality = spec[4] if len(spec) > 4 else None
    solver_opts = dict(ipopt or {})
    solver_opts.update(options or {})
    opts: dict[str, Any] = {"expand": True, "print_time": False, "error_on_fail": False}
    deadline = None
    if backend == "ipopt":
        opts["ipopt.print_level"] = 0
        opts["ipopt.sb"] = "yes"
        for name, value in solver_opts.items():
            opts[f"ipopt.{name}"] = value
        deadline = _deadline_callback(ca, int(x.numel()), int(g.numel()), int(p.numel()))
        opts["iteration_callback"] = deadline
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
        deadline=deadline,
    )
    _CACHE[full_key] = built
    return built


def _evict(built: BuiltNLP) -> None:
    for k in [k for k, v in _CACHE.items() if v is built]:
        del _CACHE[k]
    for w in list(_WORKERS.get(id(built), [])):
        _stop_worker(w)


def _raw_status(backend: str, st: Mapping[str, Any]) -> str:
    if backend == "ipopt":
        return str(st.get("return_status", "unknown"))
    if st.get("return_status") == -1:
        return FATROP_FLAGS[-1]
    flag = st.get("fatrop", {}).get("return_flag")
    if flag is None:
        return "unknown"
    return FATROP_FLAGS.get(int(flag), f"return_flag {int(flag)}")


def _run(built: BuiltNLP, args: Mapping[str, FloatArray]) -> tuple[Any, ...]:
    """One solve: ``(x, lam_g, lam_x, f, raw status, iterations)`` as plain numbers."""
    sol = built.solver(**args)
    st = built.solver.stats()
    return (
        np.asarray(sol["x"], dtype=float).ravel(),
        np.asarray(sol["lam_g"], dtype=float).ravel(),
        np.asarray(sol["lam_x"], dtype=float).ravel(),
        float(sol["f"]),
        _raw_status(built.backend, st),
        int(st.get("iter_count", 0)),
    )


class _TimedOut(Exception):
    pass


class _ChildError(Exception):
    """An exception inside the forked child; its text is ``"Type: message"``."""


def can_fork() -> bool:
    """Whether fatrop solves can run in a forked worker (POSIX ``fork``)."""
    return hasattr(os, "fork")


@dataclass(slots=True)
class _Worker:
    """A forked child serving solves of one built fatrop solver (its own copy of it)."""

    built: BuiltNLP
    pid: int
    send: int  # the parent writes requests here
    recv: int  # ... and reads answers here
    pending: bytes | None = None  # the hash of the prefetched solve it is running, if any


#: id(built) -> its workers (at most two: see :func:`prefetch`; they keep `built` alive)
_WORKERS: dict[int, list[_Worker]] = {}
_WORKER_LOCK = threading.Lock()  # one request at a time (threads of one process share workers)


def _forget_workers() -> None:
    """In a freshly forked child: the parent's workers are not ours; close their pipes."""
    for w in _all_workers():
        for fd in (w.send, w.recv):
            with contextlib.suppress(OSError):
                os.close(fd)
    _WORKERS.clear()


def _all_workers() -> list[_Worker]:
    return [w for pool in _WORKERS.values() for w in pool]


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_workers)


def _stop_worker(w: _Worker) -> None:
    """Kill ``w`` (it may be looping inside fatrop), reap it and close its pipes."""
    pool = _WORKERS.get(id(w.built), [])
    if w in pool:
        pool.remove(w)
        if not pool:
            del _WORKERS[id(w.built)]
    with contextlib.suppress(ProcessLookupError):  # already gone
        os.kill(w.pid, signal.SIGKILL)
    with contextlib.suppress(ChildProcessError):
        os.waitpid(w.pid, 0)
    for fd in (w.send, w.recv):
        with contextlib.suppress(OSError):
            os.close(fd)


def stop_workers() -> None:
    """Stop every fatrop worker process (:func:`cache_clear` and interpreter exit do it)."""
    for w in _all_workers():
        _stop_worker(w)


atexit.register(stop_workers)


def _write_msg(fd: int, obj: Any) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    view = memoryview(len(data).to_bytes(8, "little") + data)
    while view:
        view = view[os.write(fd, view) :]


def _read_exact(fd: int, n: int, end: float) -> bytes | None:
    """``n`` bytes from ``fd`` before ``perf_counter()`` reaches ``end`` (raises _TimedOut);
    None at end of file."""
    chunks: list[bytes] = []
    while n > 0:
        if end < math.inf:
            left = end - time.perf_counter()
            if left <= 0.0 or not select.select([fd], [], [], left)[0]:
                raise _TimedOut
        chunk = os.read(fd, min(n, 1 << 20))
        if not chunk:
            return None
        chunks.append(chunk)
        n -= len(chunk)
    return b"".join(chunks)


def _read_msg(fd: int, end: float = math.inf) -> Any:
    head = _read_exact(fd, 8, end)
    if head is None:
        return None
    body = _read_exact(fd, int.from_bytes(head, "little"), end)
    return None if body is None else pickle.loads(body)


def _serve(built: BuiltNLP, recv: int, send: int) -> None:  # pragma: no cover - in the child
    while True:
        args = _read_msg(recv)
        if args is None:  # the parent closed the pipe (or exited)
            return
        try:
            out: tuple[str, Any] = ("ok", _run(built, args))
        except BaseException as exc:  # reported to the parent
            out = ("error", f"{type(exc).__name__}: {exc}")
        _write_msg(send, out)


def _spawn_worker(built: BuiltNLP, timeout: float = math.inf) -> _Worker:
    if not wait_for_builds(timeout):  # never fork while a thread of CasADi builds
        raise _TimedOut
    req_r, req_w = os.pipe()
    resp_r, resp_w = os.pipe()
    with warnings.catch_warnings():  # Python >= 3.12 warns when other threads are running
        warnings.simplefilter("ignore", DeprecationWarning)
        pid = os.fork()
    if pid == 0:  # pragma: no cover - the child (coverage does not follow it)
        try:
            os.close(req_w)
            os.close(resp_r)
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
            _serve(built, req_r, resp_w)
        finally:
            os._exit(0)
    os.close(req_r)
    os.close(resp_w)
    w = _Worker(built=built, pid=pid, send=req_w, recv=resp_r)
    _WORKERS.setdefault(id(built), []).append(w)
    return w


def _pool(built: BuiltNLP) -> list[_Worker]:
    """``built``'s workers (a dead solver's id may be reused: its workers are dropped)."""
    pool = _WORKERS.get(id(built), [])
    for w in [w for w in pool if w.built is not built]:
        _stop_worker(w)
    return _WORKERS.get(id(built), [])


def _idle_worker(built: BuiltNLP, size: int, timeout: float = math.inf) -> _Worker | None:
    """An idle worker of ``built`` (forked if the pool has fewer than ``size``), or None."""
    pool = _pool(built)
    for w in pool:
        if w.pending is None:
            return w
    return _spawn_worker(built, timeout) if len(pool) < size else None


def _args_key(args: Mapping[str, Any]) -> bytes:
    """A hash of a solve's arguments (every array's name, shape and bytes)."""
    h = hashlib.blake2b(digest_size=16)
    for name in sorted(args):
        a = np.ascontiguousarray(args[name], dtype=float)
        h.update(name.encode())
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    return h.digest()


def prefetch_enabled() -> bool:
    """Whether :func:`prefetch` runs solves ahead (module doc): ``fork`` exists, the machine
    has at least two cores, and ``PTCOT_PREFETCH`` is not ``0`` (or ``false``, ``off``,
    ``no``)."""
    if os.environ.get("PTCOT_PREFETCH", "").strip().lower() in ("0", "false", "off", "no"):
        return False
    return can_fork() and (os.cpu_count() or 1) >= 2


def _ready(w: _Worker) -> bool:
    return bool(select.select([w.recv], [], [], 0.0)[0])


def _drop_pending(w: _Worker) -> None:
    """Forget ``w``'s prefetched solve: read its answer if it is there, else kill ``w``,
    which is still computing it."""
    w.pending = None
    try:
        if _ready(w) and _read_msg(w.recv, time.perf_counter() + 1.0) is not None:
            return
    except (_TimedOut, OSError):
        pass
    _stop_worker(w)


def prefetch(built: BuiltNLP, **args: FloatArray) -> bool:
    """Start the solve :func:`solve` would run with ``args`` (its keywords but
    ``time_limit``) in an idle worker of ``built``, to be collected by the :func:`solve` that
    asks for the same arguments (module doc). False when nothing was started: not fatrop,
    :func:`prefetch_enabled` false, no idle worker (at most two per solver), or another
    thread holds the workers."""
    if built.backend != "fatrop" or not prefetch_enabled():
        return False
    if not _WORKER_LOCK.acquire(blocking=False):
        return False
    try:
        key = _args_key(args)
        if any(w.pending == key for w in _pool(built)):
            return True
        try:
            w = _idle_worker(built, 2, timeout=0.0)
        except _TimedOut:  # a build runs in the background: no fork now
            return False
        if w is None:
            return False
        try:
            _write_msg(w.send, dict(args))
        except OSError:
            _stop_worker(w)
            return False
        w.pending = key
        return True
    finally:
        _WORKER_LOCK.release()


def cancel_prefetch() -> None:
    """Drop every prefetched solve not collected; the workers stay for later solves."""
    with _WORKER_LOCK:
        for w in _all_workers():
            if w.pending is not None:
                _drop_pending(w)


def _run_in_worker(
    built: BuiltNLP, args: Mapping[str, FloatArray], timeout: float
) -> tuple[Any, ...]:
    """:func:`_run` in ``built``'s worker process, which is killed after ``timeout`` seconds
    (raises _TimedOut) or when the solve raised (CasADi's fatrop interface is then in an
    undefined state); the next solve forks a fresh worker from this process's solver, which
    no solve ever advances.
    """
    end = time.perf_counter() + timeout
    wait = -1.0 if math.isinf(timeout) else max(timeout, 0.0)  # (inf overflows the lock)
    if not _WORKER_LOCK.acquire(timeout=wait):
        raise _TimedOut
    try:
        pool = _pool(built)
        key = _args_key(args) if any(w.pending is not None for w in pool) else None
        ahead = next((w for w in pool if key is not None and w.pending == key), None)
        if ahead is not None:  # solved ahead (prefetch): collect its answer
            w, ahead.pending = ahead, None
        else:
            left = max(end - time.perf_counter(), 0.0)
            idle = _idle_worker(built, 2 if prefetch_enabled() else 1, timeout=left)
            if idle is None:  # every worker runs a prefetch nobody asked for: drop one
                _drop_pending(pool[0])  # (it is then idle, or killed and out of the pool)
                idle = _idle_worker(built, 2, timeout=left)
            w = idle if idle is not None else _spawn_worker(built, left)
        try:
            if ahead is None:
                _write_msg(w.send, dict(args))
            answer = _read_msg(w.recv, end)
        except (_TimedOut, OSError, KeyboardInterrupt):
            _stop_worker(w)
            raise
    finally:
        _WORKER_LOCK.release()
    if answer is None:
        _stop_worker(w)
        raise _ChildError("ChildProcessError: the fatrop worker process died without an answer")
    kind, payload = answer
    if kind != "ok":
        _stop_worker(w)
        raise _ChildError(payload)
    return tuple(payload)


def _failed(
    built: BuiltNLP, x0: FloatArray, raw_status: str, t0: float, *, timed_out: bool, guarded: bool
) -> NLPResult:
    """A run that returned no solution: ``SOLVER_ERROR`` at the initial guess ``x0``, zero
    multipliers, timed from ``t0``."""
    return NLPResult(
        x=np.asarray(x0, dtype=float),
        lam_g=np.zeros(built.n_g),
        lam_x=np.zeros(built.n_x),
        objective=float("nan"),
        status=Status.SOLVER_ERROR,
        raw_status=raw_status,
        iterations=0,
        solve_time=time.perf_counter() - t0,
        timed_out=timed_out,
        guarded=guarded,
    )


def solve(
    built: BuiltNLP,
    *,
    x0: FloatArray,
    p: FloatArray,
    lbx: FloatArray,
    ubx: FloatArray,
    lbg: FloatArray,
    ubg: FloatArray,
    time_limit: float = math.inf,
) -> NLPResult:
    """Run the solver once, within ``time_limit`` seconds of wall clock.

    Exceptions inside CasADi become a ``SOLVER_ERROR`` result; so does a run stopped by the
    time limit (``timed_out``). IPOPT stops at the first iteration past the limit; fatrop runs
    in a forked child that is killed at the limit (see the module docstring). A fatrop solver
    that raised in-process is left in an undefined state by CasADi's interface (later calls
    ignore the options), so it is dropped from the cache and the next :func:`build` with its
    key builds a fresh one.
    """
    t0 = time.perf_counter()
    args = {"x0": x0, "p": p, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
    guarded = True
    timed_out = False
    try:
        if built.backend == "fatrop":
            guarded = can_fork()
            if guarded:
                x, lam_g, lam_x, f, raw, iters = _run_in_worker(built, args, max(time_limit, 0.0))
            else:
                x, lam_g, lam_x, f, raw, iters = _run(built, args)
        else:
            built.deadline.stop_at = t0 + time_limit
            try:
                x, lam_g, lam_x, f, raw, iters = _run(built, args)
            finally:
                built.deadline.stop_at = math.inf
            timed_out = raw == TIME_LIMIT_STATUS["ipopt"]
    except _TimedOut:
        return _failed(built, x0, TIME_LIMIT_STATUS["fatrop"], t0, timed_out=True, guarded=True)
    except Exception as exc:  # CasADi raises RuntimeError on evaluation failures
        if built.backend == "fatrop" and not guarded:
            _evict(built)
        text = str(exc) if isinstance(exc, _ChildError) else f"{type(exc).__name__}: {exc}"
        return _failed(built, x0, f"exception: {text}", t0, timed_out=False, guarded=guarded)
    if timed_out or not (np.all(np.isfinite(x)) and np.isfinite(f)):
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
        timed_out=timed_out,
        guarded=guarded,
    )
