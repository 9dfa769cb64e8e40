r"""``nlp-heading`` and ``nlp-path``: optimal avoidance trajectories with CasADi (fatrop/IPOPT).

Both replace the thesis's fixed ±45° dog-leg (§4.2.2, eq. 4.5-4.9) by the smallest deviation
that keeps separation from every hazard and respects the aircraft's limits. The written maths
is in ``formulations/nlp-heading.md`` and ``formulations/nlp-path.md``; the problem data
(grid, frame, units, window, hazards) is :mod:`.setup`, the two formulations :mod:`.heading`
and :mod:`.path`. In short, on a uniform time grid :math:`t_k = k\,\Delta t`, :math:`k =
0..N`, in the nominal frame and in units of :math:`L` and :math:`L/V`:

.. math::

    \min\; w_{ct}\,\frac1N\sum_{k=1}^{N} y_k^2 + w_{pk} E^2
        \;+\; w_{lag}\,\bigl(s_{nom}(T) - x_N\bigr)^2 \;+\; w_u\,\frac1N\sum_k u_k^2

subject to the exact dynamics of the flown trajectory between samples, the performance limits,
separation from every intruder and circle zone at every sample (the non-convex form of the
thesis's eq. 3.17 condition)

.. math:: (x_k - x^i_k)^2 + (y_k - y^i_k)^2 \;\ge\; (r_i + \delta_i)^2,

from every convex piece of every polygon zone by a separating direction per piece and sample
(:mod:`.zones`), and a return to the nominal path by ``T``.

The search (this module) is global over homotopy classes, locally optimal within each: the
starts are every side combination of the pairwise rule (:mod:`.starts`: one dog-leg per
hazard in conflict, kept or mirrored), qp-speed's profile (the speed-only class, nlp-path),
and the nominal path, ordered by a cheap estimate; the one multistart loop
(:func:`ptcot_opt.planners.multistart.search`) solves each, raises the sampling margins
until the exact certificate passes, and keeps the best certified plan. Each NLP is built
once per (mode, grid, hazards' shape, backend, solver options, bound pattern) with
parameters (:mod:`ptcot_opt.solvers.casadi`) and re-solved with new parameters.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..._types import FloatArray
from ...certify import verify
from ...exceptions import FormulationError
from ...geometry import side_name
from ...kinematics import Trajectory
from ...measures import Measures, measure
from ...planning import (
    Deadline,
    Limits,
    Manoeuvre,
    Option,
    Options,
    Plan,
    Situation,
    SolveStats,
    Status,
)
from ...solvers import casadi as casadi_
from ..multistart import Attempt, Round, Search, Start
from .heading import HeadingForm
from .path import PathForm
from .search import (
    Screened,
    Starts,
    certificate_of,
    class_records,
    guided_search,
    initial_margins,
    passes,
    summaries,
)
from .setup import Setup, Weights, setup, start_refusal

__all__ = [
    "PROBLEM_OPTIONS",
    "REFINE_FROM",
    "SCREEN_OPTIONS",
    "SEARCHES",
    "SIDES",
    "NLPHeading",
    "NLPManoeuvre",
    "NLPPath",
    "check_search",
]

_SOLVER_NAME = {"ipopt": "IPOPT", "fatrop": "fatrop"}

#: fatrop's failures after which the same start is solved again by IPOPT (``fallback``):
#: its line search or its step computation broke down (IPOPT starts from the same start),
#: or it ran out of iterations (IPOPT continues from fatrop's last iterate). Not a time
#: limit, and not a local infeasibility, which another start is likelier to cure.
FALLBACK_ON = ("LineSearchFailed", "ErrorInStepComputation", "Unknown", "MaxIterExceeded")

#: The ``sides`` option: which side combinations of the pairwise rule are solved.
SIDES = ("both", "thesis", "mirror")
#: How far the search goes (the ``search`` option): every class, or the guess alone when it
#: certifies a plan.
SEARCHES = ("global", "local")
#: Where a refinement on the full grid starts (the ``refine_from`` option): the screen's
#: coarse solution, or the start itself (the screen only ranks it).
REFINE_FROM = ("screen", "start")


# --------------------------------------------------------------------------- manoeuvre
@dataclass(frozen=True, slots=True)
class NLPManoeuvre(Manoeuvre):
    """What an NLP (or SCP) plan does (SI units; sides: +1 left/CCW, -1 right, 0 none).

    ``thesis_side`` is the side the thesis's rule (sign of the relative angle, §4.2.1) picks
    against the first hazard in conflict, and ``thesis_side_better`` whether the returned
    (best certified) plan's largest deviation is on that side (None when nothing
    certified). ``peak_turn_rate`` (rad/s) is, for nlp-heading, the discrete rate ``max
    |ψ_k - ψ_{k-1}| / Δt`` that the formulation bounds, and for nlp-path the exact maximum
    of ``|v × a| / |v|²``. ``max_cross_track``, ``arrival_delay``, ``path_length_increase``
    and the speeds are :func:`ptcot_opt.measures.measure`'s (``max_cross_track``, ``delay``,
    ``extra_path_length``). ``margin`` is the largest sampling margin δ (m) of the returned
    solve, ``margins`` one per hazard constraint (intruders and circle zones, then polygon
    pieces); ``sides`` has one record per start that was solved (its ``warm_start`` label,
    ``status``, ``objective``, ..., :meth:`ptcot_opt.planners.multistart.Attempt.summary`,
    plus its ``side`` and its class: the turn side per hazard it started from);
    ``classes`` has one record per homotopy class of the search (the side combinations, then
    the speed-only and nominal starts; :func:`~.search.class_records`): its estimate,
    whether it was solved, its status and certified objective; ``passes`` says on which side
    the plan passes each hazard (+1: the hazard on its
    right, i.e. the own aircraft passes to the hazard's left, seen along the relative
    motion) and with what clearance (m).
    """

    kind: str = "nlp"
    side: int = 0
    thesis_side: int = 0
    thesis_side_better: bool | None = None
    max_cross_track: float = math.nan
    arrival_delay: float = math.nan
    path_length_increase: float = math.nan
    peak_turn_rate: float = math.nan
    min_speed: float = math.nan
    max_speed: float = math.nan
    margin: float = math.nan
    margins: tuple[float, ...] = ()
    n_steps: int = 0
    dt: float = math.nan
    t_start: float = math.nan
    t_end: float = math.nan
    warm_start: str = ""
    sides: tuple[Mapping[str, Any], ...] = field(default=())
    classes: tuple[Mapping[str, Any], ...] = field(default=())
    passes: tuple[Mapping[str, Any], ...] = field(default=())

    @classmethod
    def of_search(
        cls,
        kind: str,
        s: Setup,
        found: Search,
        st: Starts,
        best: Attempt,
        ms: Measures,
        sides: Sequence[Mapping[str, Any]],
        *,
        peak_turn_rate: float,
        **extra: Any,
    ) -> NLPManoeuvre:
        """The record of a path optimiser's search (nlp-heading, nlp-path, scp-path): the
        ``best`` attempt's flight as measured (``ms``), its start and side, and the search's
        sides, classes and passes; ``extra`` sets the other fields."""
        side = ms.side
        margins = best.margin if isinstance(best.margin, tuple) else (best.margin,)
        return cls(
            kind=kind,
            side=side,
            thesis_side=st.thesis_side,
            thesis_side_better=(side in (0, st.thesis_side)) if best.certified else None,
            max_cross_track=ms.max_cross_track,
            arrival_delay=ms.delay,
            path_length_increase=ms.extra_path_length,
            peak_turn_rate=peak_turn_rate,
            min_speed=ms.speed_min,
            max_speed=ms.speed_max,
            margin=max(margins, default=0.0),
            margins=margins,
            n_steps=s.N,
            dt=s.dt,
            warm_start=st.source,
            sides=tuple(sides),
            classes=tuple(class_records(found, st)),
            passes=passes(s, best.last.trajectory, certificate_of(best.last)),
            **extra,
        )


# --------------------------------------------------------------------------- options
def _solver_settings(name: str, value: Any, *, allow_bool: bool) -> None:
    if value is None:
        return
    if not all(isinstance(k, str) for k in value):
        raise FormulationError(f"{name}: expected a mapping of {name} option names, got {value!r}")
    for k, v in value.items():
        if not isinstance(v, (str, int, float)) or (isinstance(v, bool) and not allow_bool):
            kinds = "a string, a number or a bool" if allow_bool else "a string or a number"
            raise FormulationError(f"{name}: option {k!r} must be {kinds}, got {v!r}")


def resolve_backend(o: Mapping[str, Any]) -> str:
    """The backend: ``backend``, or (None) fatrop unless only IPOPT settings are given."""
    backend = o["backend"]
    if backend is None:
        return "ipopt" if o["ipopt"] and not o["fatrop"] else "fatrop"
    return str(backend)


def check_search(o: Mapping[str, Any]) -> None:
    """Cross-option check of the search: a local search starts from a ``guess``."""
    if o["search"] == "local" and o["guess"] is None:
        raise FormulationError(
            "search: 'local' searches from the guess; pass guess=<Trajectory> (the plan to "
            "start from) or search='global'"
        )


def _check_backend_settings(o: Mapping[str, Any]) -> None:
    """Cross-option check: each backend's settings are well formed and go with that backend,
    and the search's options go together (:func:`check_search`)."""
    check_search(o)
    _solver_settings("ipopt", o["ipopt"], allow_bool=False)
    _solver_settings("fatrop", o["fatrop"], allow_bool=True)
    backend = resolve_backend(o)
    for name in ("ipopt", "fatrop"):
        if o[name] and backend != name:
            raise FormulationError(
                f"{name}: {name} options were given but backend is {backend!r} "
                f"(pass backend={name!r} to use them)"
            )


def _check_heading(o: Mapping[str, Any]) -> None:
    _check_backend_settings(o)
    if o["fixed_arrival"]:
        raise FormulationError(
            "fixed_arrival: nlp-heading flies at constant speed, so any deviation arrives "
            "late; use nlp-path for a fixed arrival time"
        )


#: The problem's options and the search's, shared by nlp-heading, nlp-path and scp-path.
PROBLEM_OPTIONS: dict[str, Option] = {
    "n_steps": Option(150, "int", lo=8, hi=5000, doc="steps of the uniform time grid"),
    "w_cross_track": Option(1.0, "float", lo=0.0, doc="weight of the mean squared cross-track"),
    "w_peak": Option(1.0, "float", lo=0.0, doc="weight of the squared peak cross-track"),
    "w_lag": Option(0.05, "float", lo=0.0, doc="weight of the squared along-track lag at T"),
    "w_effort": Option(0.01, "float", lo=0.0, doc="weight of the mean squared effort"),
    "fixed_arrival": Option(False, "bool", doc="back on the nominal schedule at T (nlp-path)"),
    "sides": Option(
        "both", "choice", choices=SIDES, doc="side combinations: all, the rule's, mirrored"
    ),
    "max_classes": Option(
        8, "int", lo=1, hi=4096, doc="classes of side combinations solved (lowest estimates first)"
    ),
    "nominal_start": Option(False, "bool", doc="also start from the nominal path"),
    "nominal_fallback": Option(
        True, "bool", doc="the nominal path as a last resort, if no other start certifies"
    ),
    "speed_start": Option(False, "bool", doc="also start from qp-speed's profile (not heading)"),
    "heading_start": Option(
        None,
        "bool",
        optional=True,
        doc="also start from nlp-heading's plan (not heading; None: when a_long_max binds)",
    ),
    "warm_start": Option(True, "bool", doc="False: start from the nominal path only"),
    "guess": Option(
        None,
        "trajectory",
        optional=True,
        doc="a flight to start from, solved first (e.g. the plan being flown)",
    ),
    "search": Option(
        "global",
        "choice",
        choices=SEARCHES,
        doc="local: only the guess, when it certifies (a receding-horizon replan)",
    ),
    "sample_margin": Option(
        None, "float", lo=0.0, optional=True, doc="sampling margin δ (m); None: the chord bound"
    ),
    "max_rounds": Option(5, "int", lo=1, hi=50, doc="certification rounds per start"),
    "prune_ratio": Option(
        100.0,
        "float",
        lo=1.0,
        optional=True,
        doc="skip a start whose estimate exceeds this times the best certified objective",
    ),
}


#: The screening search of nlp-heading and nlp-path (``formulations/nlp-path.md``, "The
#: search"): every start solved on a coarse grid first, the full grid for the best only.
SCREEN_OPTIONS: dict[str, Option] = {
    "screen_steps": Option(
        30,
        "int",
        lo=0,
        hi=5000,
        doc="steps of the coarse grid every start is solved on first, to rank them (0: none)",
    ),
    "screen_max_iter": Option(
        150, "int", lo=1, hi=100_000, doc="solver iterations per screening solve"
    ),
    "max_refine": Option(
        3,
        "int",
        lo=1,
        hi=4096,
        doc="starts solved on the full grid, best screened first, once one is certified",
    ),
    "refine_from": Option(
        "start",
        "choice",
        choices=REFINE_FROM,
        doc="full-grid solves start from the screen's solution, or from the start itself",
    ),
}


def _with_defaults(spec: Mapping[str, Option], **defaults: Any) -> dict[str, Option]:
    """``spec`` with some options' defaults changed (a planner's own defaults)."""
    return {k: replace(o, default=defaults[k]) if k in defaults else o for k, o in spec.items()}


def _screen_defaults(**defaults: Any) -> dict[str, Option]:
    return _with_defaults(SCREEN_OPTIONS, **defaults)


def _search_defaults(**defaults: Any) -> dict[str, Option]:
    """:data:`PROBLEM_OPTIONS` with the given search defaults (scp-path keeps the shared ones)."""
    return _with_defaults(PROBLEM_OPTIONS, **defaults)


def _solver_options_spec(tol: float) -> dict[str, Option]:
    return {
        "max_iter": Option(500, "int", lo=1, hi=100_000, doc="solver iterations per solve"),
        "tol": Option(tol, "float", lo=0.0, lo_open=True, doc="solver tolerance"),
        "backend": Option(
            None, "choice", choices=casadi_.BACKENDS, optional=True, doc="fatrop or ipopt"
        ),
        "ipopt": Option(None, "mapping", optional=True, doc="extra IPOPT options"),
        "fatrop": Option(None, "mapping", optional=True, doc="extra fatrop options"),
        "fallback": Option(True, "bool", doc="re-solve a start by IPOPT when fatrop breaks down"),
        "fallback_max_iter": Option(
            500, "int", lo=1, hi=100_000, doc="IPOPT iterations of a fallback solve"
        ),
        "local_mu_init": Option(
            None,
            "float",
            lo=0.0,
            lo_open=True,
            optional=True,
            doc="barrier parameter's start of a local search from a guess (None: the solver's)",
        ),
        "iter_budget": Option(
            1500,
            "int",
            lo=1,
            hi=10_000_000,
            doc="solver iterations of the whole plan on the full grid; then no new solve",
        ),
    }


def solver_options(o: Mapping[str, Any], backend: str, *, fallback: bool = False) -> dict[str, Any]:
    """The backend's options: this module's defaults, overridden by ``ipopt``/``fatrop``.
    ``fallback``: IPOPT's when it solves a start again after fatrop (``fallback_max_iter``
    iterations)."""
    tol = float(o["tol"])
    # the "acceptable" level: 1e-5 (or 10 tol) as before for tol >= 1e-7; 100 tol below, so
    # that a tight tol (nlp-path's 1e-9) is not undone by an early acceptable stop
    acceptable = max(10.0 * tol, min(1e-5, 100.0 * tol))
    if backend == "ipopt":
        out: dict[str, Any] = {
            "max_iter": o["fallback_max_iter"] if fallback else o["max_iter"],
            "tol": tol,
            "acceptable_tol": acceptable,
            # no forced iterative-refinement step per KKT solve: IPOPT still refines when the
            # residual test asks for it. On the thesis suite: the same iterates (same
            # iteration counts and objectives), 12-17 % less time per iteration
            "min_refinement_steps": 0,
        }
        out.update(o["ipopt"] or {})
    else:
        out = {"max_iter": o["max_iter"], "tol": tol, "tol_acceptable": acceptable}
        out.update(o["fatrop"] or {})
    return out


def weights(o: Mapping[str, Any]) -> Weights:
    return Weights(o["w_cross_track"], o["w_peak"], o["w_lag"], o["w_effort"])


# --------------------------------------------------------------------------- the planners
class _NLPBase:
    name = ""
    form: Any = None
    options: Options = Options()
    multi_hazard = True

    def _own_speed_max(self, enc: Situation, limits: Limits) -> float:
        raise NotImplementedError

    def plan(self, encounter: Situation, limits: Limits, **o: Any) -> Plan:
        """Solve the formulation from every start and return the best certified plan.

        ``o`` are the options as :func:`~ptcot_opt.planning.avoid` parsed them. The whole call
        (the starts, every solve and certification round) shares one ``time_limit`` budget;
        each solve gets what is left of it.
        """
        t_begin = time.perf_counter()
        deadline = Deadline(o["time_limit"], iterations=int(o["iter_budget"]))
        deadline.start = t_begin
        backend = resolve_backend(o)
        refusal = start_refusal(encounter, limits)
        if refusal is not None:
            return self._give_up(encounter, limits, Status.INFEASIBLE, refusal, deadline, backend)
        n_steps = int(o["n_steps"])
        s = setup(encounter, limits, n_steps, self._own_speed_max(encounter, limits))
        # a conflict before the manoeuvre may start cannot be avoided
        t_free = s.k_start * s.dt
        if t_free > 0.0:
            pre = verify(encounter.nominal(), encounter, horizon=t_free)
            if not pre.ok:
                return self._give_up(
                    encounter,
                    limits,
                    Status.INFEASIBLE,
                    f"separation is lost at t={pre.violations[0][0]:.2f} s, before the "
                    f"manoeuvre can start (t={t_free:.2f} s, reaction_time="
                    f"{limits.reaction_time} s)",
                    deadline,
                    backend,
                )
        solver_opts = solver_options(o, backend)
        struct = self.form.structure(s)
        lbx, ubx, lbg, ubg = self.form.bounds(s, o["fixed_arrival"])
        w = weights(o)

        builds: list[float] = []

        def get_built(which: str = backend, local: bool = False) -> casadi_.BuiltNLP:
            # fetched for every solve: a solver that raised is dropped from the cache
            opts = solver_opts if which == backend else solver_options(o, which, fallback=True)
            if local and o["local_mu_init"] is not None and which == backend:
                opts = {"mu_init": float(o["local_mu_init"]), **opts}
            got, hit = casadi_.build(
                (self.form.mode, n_steps, struct, tuple(sorted(opts.items()))),
                lambda: self.form.make(n_steps, *struct),
                backend=which,
                options=opts,
                bounds=(lbx, ubx, lbg, ubg),
                timeout=max(deadline.remaining(), 0.0),
            )
            if not hit:
                builds.append(got.build_time)
            return got

        try:
            built = get_built()
        except casadi_.BuildTimeout:
            deadline.cut = deadline.cut or "clock"
            msg = (
                f"{deadline.message()} while building the NLP (the build goes on in the "
                "background; a later call with this problem's structure reuses it)"
            )
            return self._give_up(encounter, limits, Status.NOT_FOUND, msg, deadline, backend)
        cached = not builds
        if deadline.expired():
            msg = f"{deadline.message()} while building the NLP"
            return self._give_up(encounter, limits, Status.NOT_FOUND, msg, deadline, backend)

        screen = self._screener(encounter, limits, o, backend, solver_opts, deadline, builds)
        guarded: list[bool] = []
        best: list[float] = []  # the objectives of the certified rounds so far
        first_x0: dict[int, FloatArray] = {}  # id(start) -> its initial point

        def start_x0(start: Start) -> FloatArray:
            x0 = first_x0.get(id(start))
            if x0 is None:
                x0 = first_x0[id(start)] = self.form.stagewise(s, self.form.guess(s, start.guess))
            return x0

        def solve_args(x0: FloatArray, margins: tuple[float, ...]) -> dict[str, FloatArray]:
            p = self.form.params(s, margins, w)
            return {"x0": x0, "p": p, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}

        def prefetch(start: Start, margins: tuple[float, ...]) -> None:
            # the next start's first solve, in a second worker while this one solves
            # (casadi_.prefetch; the same arguments, so the same answer)
            if backend == "fatrop":
                casadi_.prefetch(get_built(), **solve_args(start_x0(start), margins))

        def solve(
            start: Start, margins: tuple[float, ...], prev: Round | None, dl: Deadline
        ) -> Round:
            args = solve_args(start_x0(start) if prev is None else prev.state, margins)
            local = start.label == "guess" and o["search"] == "local"
            try:
                solver = get_built(local=local)
            except casadi_.BuildTimeout:  # the local variant's first build: the default one
                solver = get_built()
            res = casadi_.solve(solver, **args, time_limit=dl.remaining())
            dl.spend(res.iterations)
            raw = res.raw_status
            # a breakdown, or a run out of iterations, is solved again by IPOPT while no
            # start has certified a plan, or when fatrop stopped below the best certified
            # objective (an IPOPT solve costs several of fatrop's: it serves to find a plan
            # at all, or a better one); a run out of iterations is continued from fatrop's
            # last iterate, a breakdown from the start
            fall = backend == "fatrop" and o["fallback"] and raw in FALLBACK_ON
            hopeless = bool(best) and not res.objective * s.kappa < min(best)
            if fall and hopeless:
                raw = f"{raw} (not re-solved by IPOPT: no better than a certified plan)"
            elif fall and not dl.expired():
                # fatrop's line search or step computation broke down, or it ran out of
                # iterations: the same NLP by IPOPT (issue 13: ~4 % of nlp-heading's
                # encounters broke down; on random_suite(50, 4242) the nominal start of
                # encounters 36 and 46 stopped at 500 iterations below the best certified plan)
                first = res
                if raw == "MaxIterExceeded":  # continue from where fatrop stopped
                    args["x0"] = first.x
                try:
                    fb = get_built("ipopt")
                except casadi_.BuildTimeout:  # the clock ran out while IPOPT was built
                    fb = None
                    dl.cut = dl.cut or "clock"
                    raw = f"{raw} (IPOPT's fallback not built: {dl.message()})"
                if fb is not None:
                    res = casadi_.solve(fb, **args, time_limit=dl.remaining())
                    dl.spend(res.iterations)
                    raw = f"fatrop {raw}, then IPOPT {res.raw_status}"
                    res = replace(
                        res,
                        iterations=first.iterations + res.iterations,
                        solve_time=first.solve_time + res.solve_time,
                    )
            guarded.append(res.guarded)
            traj = self.form.decode(s, res.x)
            cert = verify(traj, s.sit, s.limits)
            rnd = Round(
                status=res.status,
                raw_status=raw,
                trajectory=traj,
                certificate=cert,
                objective=res.objective * s.kappa,
                iterations=res.iterations,
                solve_time=res.solve_time,
                timed_out=res.timed_out,
                state=res.x,
            )
            if rnd.claims and cert.ok:
                best.append(rnd.objective)
            return rnd

        try:
            found, st = guided_search(
                encounter,
                limits,
                s,
                o,
                deadline,
                solve,
                speed_class=self.form.mode == "path",
                prefetch=prefetch,
                screen=screen,
            )
        finally:
            casadi_.cancel_prefetch()  # nothing of this plan runs on into the next
        if not found.attempts:
            msg = f"{deadline.message()} before the first solve"
            return self._give_up(encounter, limits, Status.NOT_FOUND, msg, deadline, backend)
        return self._plan(
            encounter,
            s,
            found,
            st,
            backend,
            deadline,
            t_begin=t_begin,
            stats_extra={
                "warm_start_time": st.time,
                "cached_build": cached,
                "n_x": built.n_x,
                "n_g": built.n_g,
                "length_unit": s.L,
                "time_limit": o["time_limit"],
                "guarded": all(guarded),
                "classes_skipped": st.skipped,
                "cut_by": deadline.cut or None,
                "iter_budget": deadline.iterations,
                "screen_time": st.screen_time,
                "screen_iterations": sum(r.iterations for r in st.screened.values()),
                "search": _search_counts(found, st),
            },
            build_time=sum(builds),
        )

    def _screener(
        self,
        sit: Situation,
        limits: Limits,
        o: Mapping[str, Any],
        backend: str,
        solver_opts: Mapping[str, Any],
        deadline: Deadline,
        builds: list[float],
    ) -> Any:
        """The screening solves (:func:`~.search.rank_screened`): every start on the coarse
        grid of ``screen_steps`` steps, with its own chord margins, one solve each (no
        certificate: a screen ranks and warm-starts, it is never the plan), the next start's
        solve prefetched. None when screening is off (``screen_steps`` 0, or not below
        ``n_steps``)."""
        n_c = int(o["screen_steps"])
        if n_c <= 0 or n_c >= int(o["n_steps"]):
            return None
        opts = {**solver_opts, "max_iter": int(o["screen_max_iter"])}

        def screen(starts: list[Start]) -> list[Screened]:
            # the coarse problem is made here, when the search screens (not for every plan)
            sc = setup(sit, limits, n_c, self._own_speed_max(sit, limits))
            struct = self.form.structure(sc)
            bounds = self.form.bounds(sc, o["fixed_arrival"])
            p = self.form.params(sc, initial_margins(sc, o["sample_margin"]), weights(o))
            lbx, ubx, lbg, ubg = bounds
            out: list[Screened] = []
            try:
                built, hit = casadi_.build(
                    (self.form.mode, n_c, struct, tuple(sorted(opts.items()))),
                    lambda: self.form.make(n_c, *struct),
                    backend=backend,
                    options=opts,
                    bounds=bounds,
                    timeout=max(deadline.remaining(), 0.0),
                )
            except casadi_.BuildTimeout:  # no screen in time: the starts keep their order
                return out
            if not hit:
                builds.append(built.build_time)
            made = [
                {"x0": self.form.stagewise(sc, self.form.guess(sc, st.guess)), "p": p,
                 "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
                for st in starts
            ]  # fmt: skip
            for i, st in enumerate(starts):
                if deadline.expired():
                    break
                if i + 1 < len(starts):
                    casadi_.prefetch(built, **made[i + 1])
                res = casadi_.solve(built, **made[i], time_limit=deadline.remaining())
                claims = res.status in (Status.LOCALLY_OPTIMAL, Status.FEASIBLE)
                out.append(
                    Screened(
                        label=st.label,
                        status=res.status,
                        raw_status=res.raw_status,
                        objective=res.objective * sc.kappa,
                        iterations=res.iterations,
                        solve_time=res.solve_time,
                        trajectory=self.form.decode(sc, res.x) if claims else None,
                    )
                )
            return out

        return screen

    def _plan(
        self,
        encounter: Situation,
        s: Setup,
        found: Search,
        st: Starts,
        backend: str,
        deadline: Deadline,
        *,
        t_begin: float,
        stats_extra: dict[str, Any],
        build_time: float,
    ) -> Plan:
        best = found.best or found.closest
        if best is None:  # pragma: no cover - the caller checks that a start was solved
            raise RuntimeError("no attempt")
        certified = best.certified
        ms = measure(best.last.trajectory, encounter)
        side = ms.side
        sides = summaries(found, encounter, st, best, side)
        peak = self.form.peak_turn_rate(s, best.last.state)
        if not math.isfinite(peak) or self.form.mode == "path":
            peak = ms.turn_rate
        ct = np.abs(s.local(best.last.trajectory.position(s.times))[1]) * s.L
        off = np.flatnonzero(ct > 1.0)
        man = NLPManoeuvre.of_search(
            self.name,
            s,
            found,
            st,
            best,
            ms,
            sides,
            peak_turn_rate=peak,
            t_start=float(s.times[max(off[0] - 1, 0)]) if off.size else math.nan,
            t_end=float(s.times[min(off[-1] + 1, s.N)]) if off.size else math.nan,
        )
        solver = _SOLVER_NAME[backend]
        timed_out = found.timed_out
        raw = best.last.raw_status
        cert = certificate_of(best.last)
        if certified:
            status = best.status
            message = f"{raw}: certified, side {side_name(side)}" if side else f"{raw}: certified"
            if status is Status.LOCALLY_OPTIMAL:
                message += " (a local optimum of the sampled NLP)"
            message += f"; best of {len(found.attempts)} start(s)"
            if timed_out:
                message += f"; {deadline.message()}: not every start was solved"
        elif timed_out:
            status = Status.NOT_FOUND
            message = f"{deadline.message()}: no certified plan yet ({solver}: {raw})"
        elif best.last.claims:
            status = Status.UNCERTIFIED
            worst = cert.binding
            where = f" from {worst.name}" if worst is not None and encounter.n_hazards > 1 else ""
            message = (
                f"{raw}, but the exact check found separation lost{where} after "
                f"{best.rounds} round(s) (clearance {cert.min_clearance:.1f} m)"
            )
        elif best.status is Status.NOT_FOUND:
            status = Status.NOT_FOUND
            message = (
                f"{solver}: {raw} (the solver stopped at a point of locally minimal "
                "constraint violation: local infeasibility, not a proof that no plan exists)"
            )
        else:
            status = best.status
            message = f"{solver}: {raw}"
        stats = found.stats(
            build_time=build_time,
            total_time=time.perf_counter() - t_begin,
            backend=f"casadi-{backend}",
            raw_status=raw,
            extra={**stats_extra, "timed_out": timed_out, "sides": sides},
        )
        return best.plan(status, message, man, cert, stats, self.name)

    def _give_up(
        self,
        enc: Situation,
        limits: Limits,
        status: Status,
        message: str,
        deadline: Deadline,
        backend: str,
    ) -> Plan:
        traj: Trajectory = enc.nominal()
        stats = SolveStats(
            total_time=deadline.elapsed(),
            backend=f"casadi-{backend}",
            extra={"cut_by": deadline.cut or None},
        )
        cert = verify(traj, enc, limits)
        return Plan.unplanned(
            status, message, traj, certificate=cert, stats=stats, method=self.name
        )


def _search_counts(found: Search, st: Starts) -> dict[str, int]:
    """The search in numbers (``plan.stats.extra["search"]``): side combinations made,
    starts screened on the coarse grid, solved on the full grid (``refined``), pruned
    (by the estimate, the refinement budget or a certified plan before a last resort),
    merged into a class of lower estimate, skipped (beyond ``max_classes``, or left at the
    time limit), and ``proved``: classes shown by a bound unable to beat the plan. The
    classes are non-convex and no bound is computed for them, so ``proved`` is 0: every
    class left out was left out by a heuristic or a budget, never by a proof."""
    return {
        "combinations": len(st.estimates),
        "screened": len(st.screened),
        "refined": len(found.attempts),
        "pruned": len(found.pruned),
        "same_class": len(st.same_class),
        "skipped": st.skipped + len(found.untried),
        "proved": 0,
    }


class NLPHeading(_NLPBase):
    r"""``nlp-heading``: constant-speed heading optimisation (``formulations/nlp-heading.md``).

    Decisions: the headings :math:`\psi_k` (relative to the nominal heading) on each step of a
    uniform grid over the horizon; positions follow exactly,
    :math:`p_{k+1} = p_k + V\Delta t\,(\cos\psi_k, \sin\psi_k)`, as the thesis's position change
    flies at its nominal speed (§4.2.2).

    .. math::

        \min_{\psi}\; w_{ct}\frac1N\sum_k \hat y_k^2 + w_{pk} E^2 + w_{lag}\,\hat\ell^2
            + w_u\frac1N\sum_k\Bigl(\frac{\psi_k-\psi_{k-1}}{\omega_{ref}\Delta t}\Bigr)^2

    s.t. :math:`|\psi_k-\psi_{k-1}|\le\omega_{max}\Delta t` (none if ``turn_rate_max`` is
    None), :math:`|\psi_k|\le\Psi_{max}` (``max_heading_change``), :math:`\psi_k = 0` before the
    reaction time (eq. 4.18) and on the last step, :math:`\hat y_N = 0`, and separation
    :math:`|p_k - q_k|^2 \ge (r_U + r_T + m + \delta)^2` at every sample (eq. 3.17 at the
    samples). :math:`\hat y` is the cross-track and :math:`\hat\ell = s_{nom}(T) - \hat x_N`
    the along-track lag, both in units of :math:`r_U + r_T`; :math:`\omega_{ref}` is
    ``turn_rate_max`` (if None, Limits' default 3°/s,
    ``situation.DEFAULT_TURN_RATE_MAX``).

    Options (declared in :attr:`options`, parsed once by :func:`~ptcot_opt.planning.avoid`):
    ``time_limit`` (10 s: one wall-clock budget for the whole call; running out without a
    certified plan is ``not-found``), ``n_steps`` (150), ``w_cross_track`` (1), ``w_peak`` (1),
    ``w_lag`` (0.05), ``w_effort`` (0.01), ``sides`` ("both", "thesis", "mirror"),
    ``max_classes`` (8 classes of side combinations), ``nominal_start`` (True: the nominal
    path is a start too), ``nominal_fallback`` (True: otherwise the nominal path is solved
    as a last resort when no other start certified a plan), ``warm_start`` (True; False
    starts from the nominal path only),
    ``sample_margin`` (None: the chord bound δ = √(r² + (v_rel Δt)²/4) − r; or metres),
    ``max_rounds`` (5 certification
    rounds), ``prune_ratio`` (100: with several hazards, a side combination whose estimate
    exceeds it times the best certified objective is not solved; None: every one is),
    ``max_iter`` (500), ``tol`` (1e-7), ``backend`` ("fatrop", the
    structure-exploiting solver, or "ipopt", on the same NLP; None, the default, is fatrop
    unless ``ipopt`` options are given), ``fatrop`` (extra fatrop options, overriding
    ``max_iter``, ``tol`` and ``tol_acceptable`` set here; only with the fatrop backend),
    ``ipopt`` (extra IPOPT options, which override the defaults set here: ``max_iter``,
    ``tol``, ``acceptable_tol`` and ``min_refinement_steps=0``; only with the IPOPT backend),
    ``fallback`` (True: a start on which fatrop breaks down is solved again by IPOPT while
    nothing is certified or when it stopped below the best certified objective, and one
    that ran out of iterations is continued by IPOPT).
    Statuses map through :data:`casadi_.SOLVER_STATUS`; the solver's own word is
    ``Plan.stats.raw_status``. ``fixed_arrival`` must stay False (constant speed cannot arrive
    on time after a deviation).
    """

    name = "nlp-heading"
    form = HeadingForm
    #: flies the recovering nominal's speed profile from above ``v_max``
    #: (``Limits.overspeed_decay``)
    recovers_speed = True
    options = Options(
        check=_check_heading,
        **_search_defaults(nominal_start=True),
        **_screen_defaults(),
        **_solver_options_spec(1e-7),
    )

    def _own_speed_max(self, enc: Situation, limits: Limits) -> float:
        return enc.own.speed


class NLPPath(_NLPBase):
    r"""``nlp-path``: point-mass speed and heading optimisation (``formulations/nlp-path.md``).

    Decisions: piecewise-constant acceleration vectors :math:`a_k` on a uniform grid; the state
    follows exactly, :math:`v_{k+1} = v_k + a_k\Delta t`,
    :math:`p_{k+1} = p_k + v_k\Delta t + a_k\Delta t^2/2` (the trajectory is
    :meth:`Trajectory.from_controls`, a parabola per step, as eq. 3.13).

    .. math::

        \min_{a}\; w_{ct}\frac1N\sum_k \hat y_k^2 + w_{pk} E^2 + w_{lag}\,\hat\ell^2
            + w_u\frac1N\sum_k \frac{|a_k|^2}{a_{max}^2}

    s.t. :math:`|a_k|\le a_{max}`; :math:`v_{min}^2 \le |v_k|^2 \le v_{max}^2` and
    :math:`|v_{k+1}|^2 - \Delta t^2|a_k|^2 \ge v_{min}^2` (speed bounds for every instant, the
    latter a lower bound of the convex :math:`|v(\tau)|^2` on the step, eq. 4.16-4.17);
    :math:`|v_k\times a_k| \le \omega_{max}\min(|v_k|^2, |v_{k+1}|^2-\Delta t^2|a_k|^2)` (turn
    rate for every instant); heading within ``max_heading_change`` of nominal; no control
    before the reaction time (eq. 4.18); :math:`\hat y_N = 0` and :math:`v_N = v_{nom}`;
    separation at every sample; :math:`\hat\ell = 0` if ``fixed_arrival``.

    Options as :class:`NLPHeading`, plus ``fixed_arrival`` (False: lag penalised; True: back on
    the nominal schedule at the horizon) and ``speed_start`` (True: qp-speed's profile is a
    start, the speed-only class), ``nominal_start`` False by default (the nominal path is the
    last resort); the default ``tol`` is 1e-9 (the speed class's objectives
    are 1e-6..1e-4, for which 1e-7 stopped 0.2-31 % above the optimum).
    """

    name = "nlp-path"
    form = PathForm
    #: plans the recovery from a speed above ``v_max`` (``Limits.overspeed_decay``)
    recovers_speed = True
    options = Options(
        check=_check_backend_settings,
        **_search_defaults(speed_start=True),
        **_screen_defaults(screen_steps=0),
        **_solver_options_spec(1e-9),
    )

    def _own_speed_max(self, enc: Situation, limits: Limits) -> float:
        V = enc.own.speed  # above v_max while it slows back (Limits.overspeed_decay)
        hi = limits.speed_bounds(V)[1]
        return max(hi, V) if limits.recovery_time(V, V) > 0.0 else hi
