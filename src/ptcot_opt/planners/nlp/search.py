"""The search over homotopy classes shared by nlp-heading, nlp-path and scp-path: the starts
and their order, the sampling margins per hazard, the records of every start, and on which
side a plan passes each hazard.

Starts (:func:`plan_starts`): every side combination of the pairwise rule
(:func:`~.starts.side_combinations`, one dog-leg per hazard in nominal conflict, each kept or
mirrored), ordered by :func:`~.setup.estimate`; with several hazards one per homotopy class
(combinations whose warm starts pass every hazard on the same sides,
:func:`~.setup.signature`, are one class: the one of lowest estimate is solved, the others
are recorded as ``same-class``; with one hazard the dog-leg and its mirror are both solved,
as a left and a right turn may pass the intruder on the same side and end in different
optima: scp-path on T5.5 c1, 0.3 %), capped at ``max_classes``, after
qp-speed's profile (the speed-only class, called through the registry; solved first, as it
is certified) and before the nominal path (a start with ``nominal_start``, otherwise a last
resort: solved only when no other start certified a plan). The
multistart loop (:func:`ptcot_opt.planners.multistart.search`) solves them in that order.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ...certify import Certificate
from ...exceptions import PtcotError
from ...kinematics import Trajectory
from ...measures import cross_track
from ...planning import Deadline, Limits, Situation, Status, available_methods, avoid
from ..multistart import Round, Search, Start, search
from .setup import Setup, Weights, estimate, holding, signature
from .starts import rule_deviations, side_combinations
from .zones import convex_pieces, separation

NAN = math.nan
#: The share of the time left that making the starts (the dog-legs, qp-speed's plan) may take,
#: so that a start is solved at all: with seven intruders flown as plans, BlueSky's SYN SUPER 8
#: spent the whole 10 s limit on them.
STARTS_SHARE = 0.5

__all__ = [
    "ALWAYS_REFINED",
    "Screened",
    "Starts",
    "certificate_of",
    "class_records",
    "grow_margins",
    "guided_search",
    "heading_start",
    "initial_margins",
    "passes",
    "plan_starts",
    "rank_screened",
    "run_search",
    "summaries",
]


@dataclass(frozen=True, slots=True)
class Screened:
    """One start solved on the coarse screening grid (``screen_steps``): the solver's word,
    the objective (units of R, as the full grid's), its iterations and time, and the coarse
    solution as a flight (None where the solver claims none)."""

    label: str
    status: Status
    raw_status: str
    objective: float
    iterations: int
    solve_time: float
    trajectory: Trajectory | None

    @property
    def claims(self) -> bool:
        return self.status in (Status.OPTIMAL, Status.LOCALLY_OPTIMAL, Status.FEASIBLE)

    def summary(self) -> dict[str, Any]:
        return {
            "status": self.status.value,
            "raw_status": self.raw_status,
            "objective": self.objective if self.claims else None,
            "iterations": self.iterations,
            "solve_time": self.solve_time,
        }


#: What the planner's screening does: solve the given starts on the coarse grid, in order,
#: and return what it solved (fewer at the time limit).
Screen = Callable[[list[Start]], list[Screened]]


@dataclass(frozen=True, slots=True)
class Starts:
    """The starts of one search and what they stand for."""

    starts: list[Start]
    classes: dict[str, tuple[tuple[str, int], ...]]  # combination label -> turn side per hazard
    thesis_side: int  # the rule's side against the first hazard in conflict (0: none)
    source: str  # where the dog-legs came from
    skipped: int  # side combinations beyond max_classes
    time: float  # s spent making them (the dog-legs and qp-speed's plan)
    estimates: tuple[tuple[str, float], ...] = ()  # every side combination's estimate, ranked
    same_class: Mapping[str, str] = field(default_factory=dict)  # label -> the solved label
    screened: Mapping[str, Screened] = field(default_factory=dict)  # label -> its screen
    screen_time: float = 0.0  # s spent screening


def plan_starts(
    sit: Situation,
    limits: Limits,
    s: Setup,
    o: Mapping[str, Any],
    deadline: Deadline,
    *,
    speed_class: bool,
) -> Starts:
    """The starts of the search over homotopy classes (see the module docstring), in the
    order they are solved: qp-speed's profile (``speed_class`` and ``speed_start``: a
    certified start, solved first), the side combinations by increasing
    :func:`~.setup.estimate` (one per class, at most ``max_classes``), then the nominal path:
    a start like the others with ``nominal_start``, else a last resort solved only when no
    other start certified a plan (``nominal_fallback``), and always when there is no other
    start. ``warm_start=False`` is the nominal path alone ("cold")."""
    t0 = time.perf_counter()
    limits = holding(limits, sit.own.speed)  # the starts hold the speed; the guess re-times
    if not o["warm_start"]:
        start = Start("cold", sit.nominal(), source="nominal")
        return Starts([start], {}, 0, "nominal (cold)", 0, 0.0)
    w = Weights(o["w_cross_track"], o["w_peak"], o["w_lag"], o["w_effort"])
    devs = rule_deviations(sit, limits, deadline)
    combos = side_combinations(sit, devs, o["sides"])
    ranked = sorted(
        ((estimate(s, flight, w), i) for i, (_, flight, _) in enumerate(combos)),
    )
    keep: list[int] = []
    seen: dict[tuple[int, ...], str] = {}
    same: dict[str, str] = {}
    merge = len(devs) > 1  # one hazard: the dog-leg and its mirror are both solved
    for _, i in ranked:
        sig = signature(s, combos[i][1])
        if merge and 0 not in sig and sig in seen:  # the class of a start of lower estimate
            same[combos[i][0]] = seen[sig]
            continue
        if len(keep) < int(o["max_classes"]):
            keep.append(i)
            seen.setdefault(sig, combos[i][0])
    sources = sorted({d.source for d in devs})
    source = "+".join(sources) if sources else "nominal"
    # the estimate prunes (prune_ratio) the side combinations of several hazards only. With
    # one, both dog-legs are solved: any start can turn into the speed class, and on
    # random_suite(50, 4242) a dog-leg start reached 4-6 % below qp-speed's start in the
    # speed class itself (encounters 12 and 14) from an estimate 1e4-1e5 times above it;
    # scp-path's mirror start is 0.3 % better on T5.5 c1 from an estimate far above.
    est = {i: e for e, i in ranked}
    starts = [
        Start(combos[i][0], combos[i][1], source=source, estimate=est[i] if merge else NAN)
        for i in keep
    ]
    classes = {label: sides for label, _, sides in combos}  # every combination's turn sides
    # first: certified starts, so that a search cut short by the time limit still has their
    # classes' local optima: qp-speed's profile (the speed class), then nlp-heading's
    # constant-speed plan, which meets an along-track bound (BlueSky's axmax) that the
    # dog-legs' corners violate many times over
    first: list[Start | None] = []
    if speed_class and o["speed_start"] and "qp-speed" in available_methods():
        # (without qp-speed's thesis-speed witness, which only explains a failure in words:
        # 0.26 s in 3 of 12 five-intruder situations, for a start that is then not used)
        first.append(
            _registered_start(
                sit, limits, "qp-speed", deadline, lambda p: p.status.solved, reference=False
            )
        )
    if heading_start(speed_class, limits, o):
        first.append(_registered_start(sit, limits, "nlp-heading", deadline, lambda p: p.safe))
    starts[:0] = [st for st in first if st is not None]
    if o["nominal_start"] or o["nominal_fallback"] or not starts:
        last = not o["nominal_start"] and bool(starts)
        starts.append(Start("nominal", sit.nominal(), source="nominal", last_resort=last))
    thesis_side = devs[0].side if devs else 0
    return Starts(
        starts,
        classes,
        thesis_side,
        source,
        len(combos) - len(keep) - len(same),
        time.perf_counter() - t0,
        tuple((combos[i][0], est) for est, i in ranked),
        same,
    )


def _registered_start(
    sit: Situation,
    limits: Limits,
    method: str,
    deadline: Deadline,
    keep: Callable[[Any], bool],
    **options: Any,
) -> Start | None:
    """``method``'s plan (through the registry, with ``options``, within what is left of
    ``deadline``) as a start labelled ``method``, when ``keep(plan)``; None otherwise."""
    if deadline.expired():
        return None
    try:
        plan = avoid(
            sit, method, limits=limits, time_limit=max(deadline.remaining(), 1e-3), **options
        )
    except PtcotError:
        return None
    return Start(method, plan.trajectory, source=method) if keep(plan) else None


def heading_start(speed_class: bool, limits: Limits, o: Mapping[str, Any]) -> bool:
    """Whether a planner that changes speed (``speed_class``: nlp-path, scp-path) also starts
    from nlp-heading's plan: ``heading_start`` True, or None (the default) when
    ``Limits.a_long_max`` binds. With BlueSky's kinematics (turns at ``g tan(bank)``, speed
    changes at ``axmax``, about a tenth of it) every dog-leg start of SYN SUPER 8's first
    situations ended in fatrop's line search failure, while nlp-heading's constant-speed plan
    meets the along-track bound, and nlp-path refined it to a certified plan in 5 of 8
    (``formulations/nlp-heading.md``, "The search", item 3)."""
    want = o.get("heading_start")
    if not speed_class or want is False or "nlp-heading" not in available_methods():
        return False
    return bool(want) or limits.long_bound


def passes(s: Setup, traj: Trajectory, cert: Certificate) -> tuple[dict[str, Any], ...]:
    """On which side ``traj`` passes each hazard, at its closest approach (the certificate's
    ``t_min``): the sign of ``v_rel × (p_own - p_hazard)`` (+1: counter-clockwise about the
    hazard in the relative motion), with the hazard's clearance (m)."""
    sit = s.sit
    n_int = len(sit.intruders)
    out = []
    for rec in cert.hazards:
        t = rec.t_min if math.isfinite(rec.t_min) else 0.0
        p, v = traj.position(t), traj.velocity(t)
        if rec.index < n_int:
            tr = sit.intruder_trajectory(rec.index)
            d, v = p - tr.position(t), v - tr.velocity(t)
        else:
            z = sit.zones[rec.index - n_int]
            if z.kind == "circle":
                d = p - np.asarray(z.centre, dtype=float)
            else:  # the direction from the nearest convex piece
                seps = [separation(pc, p[None, :]) for pc in convex_pieces(z.vertex_array)]
                d = min(seps, key=lambda sd: float(sd[0][0]))[1][0]
        cross = float(v[0] * d[1] - v[1] * d[0])
        out.append(
            {"hazard": rec.name, "side": int(np.sign(cross)), "clearance": rec.min_clearance}
        )
    return tuple(out)


def certificate_of(r: Round) -> Certificate:
    """The exact certificate of a round: every round of nlp and scp is certified."""
    if r.certificate is None:  # pragma: no cover - an internal invariant
        raise RuntimeError("an nlp/scp round without a certificate")
    return r.certificate


def initial_margins(s: Setup, sample_margin: float | None) -> tuple[float, ...]:
    """The sampling margin of each hazard constraint (m): its chord bound, or
    ``sample_margin`` for all."""
    if sample_margin is None:
        return s.chord_margins
    return tuple(float(sample_margin) for _ in s.hazards)


def grow_margins(s: Setup, margins: tuple[float, ...], r: Round) -> tuple[float, ...]:
    """Separation lost between samples: each hazard whose exact clearance is negative gets
    its margin raised by twice the loss (plus 1e-4 L); the others keep theirs."""
    lost = {h.index: -h.min_clearance for h in certificate_of(r).hazards if h.min_clearance < 0.0}
    return tuple(
        m + 2.0 * lost[h.index] + 1e-4 * s.L if h.index in lost else m
        for h, m in zip(s.hazards, margins, strict=True)
    )


def summaries(
    found: Search, sit: Situation, st: Starts, best: Any, side: int
) -> list[dict[str, Any]]:
    """One record per solved start: :meth:`Attempt.summary`, its ``side`` (of its largest
    deviation) and its ``class`` (the turn side per hazard it started from)."""
    out = []
    for a in found.attempts:
        a_side = side if a is best else cross_track(a.last.trajectory, sit)[1]
        cls = [{"hazard": n, "side": sd} for n, sd in st.classes.get(a.start.label, ())]
        out.append({**a.summary(), "side": a_side, "class": cls})
    return out


def class_records(found: Search, st: Starts) -> list[dict[str, Any]]:
    """The homotopy classes of the search: one record per start label (the side combinations
    in the order of their estimate, then qp-speed's and the nominal start), with its turn
    side per hazard, its estimate, whether it was solved (False: beyond ``max_classes``,
    pruned by its estimate (status ``pruned``), a last resort not needed or left untried at
    the time limit (status ``skipped``), or the class of a combination of lower estimate:
    status ``same-class`` and ``same_as`` that one's label; screened but not refined once
    the refinement budget was spent: status ``screened-out``), its status, its certified
    objective (None where it certified nothing) and, where it was screened, its ``screen``
    (:meth:`Screened.summary`)."""
    solved = {a.start.label: a for a in found.attempts}
    pruned = {p.label for p in found.pruned if not p.last_resort}
    screened = st.screened
    labels = [lab for lab, _ in st.estimates]
    labels += [s.label for s in st.starts if s.label not in st.classes]
    est = dict(st.estimates)
    out = []
    for lab in labels:
        a = solved.get(lab)
        out.append(
            {
                "class": lab,
                "sides": [{"hazard": n, "side": sd} for n, sd in st.classes.get(lab, ())],
                "estimate": est.get(lab),
                "solved": a is not None,
                "status": a.status.value
                if a is not None
                else (
                    "same-class"
                    if lab in st.same_class
                    else (
                        ("screened-out" if lab in screened else "pruned")
                        if lab in pruned
                        else "skipped"
                    )
                ),
                "objective": a.objective if a is not None and a.certified else None,
                **({"same_as": st.same_class[lab]} if lab in st.same_class else {}),
                **({"screen": screened[lab].summary()} if lab in screened else {}),
            }
        )
    return out


def run_search(
    s: Setup,
    starts: list[Start],
    solve: Any,
    deadline: Deadline,
    options: Mapping[str, Any],
    prefetch: Any = None,
    max_solved: int | None = None,
) -> Search:
    """The multistart loop as nlp-heading, nlp-path and scp-path run it: per-hazard sampling
    margins from ``options["sample_margin"]``, grown per round by :func:`grow_margins`, at most
    ``options["max_rounds"]`` rounds; a start whose estimate exceeds
    ``options["prune_ratio"]`` times the best certified objective is not solved (None: every
    start is). ``prefetch``: :func:`~ptcot_opt.planners.multistart.search`'s (the next
    start's first solve, ahead); ``max_solved``: its budget of solved starts once a plan is
    certified (the refinement budget of a screened search)."""
    return search(
        starts,
        solve,
        deadline,
        margin=initial_margins(s, options["sample_margin"]),
        grow=lambda m, r: grow_margins(s, m, r),
        max_rounds=int(options["max_rounds"]),
        prune_ratio=options["prune_ratio"],
        prefetch=prefetch,
        max_solved=max_solved,
    )


def guided_search(
    sit: Situation,
    limits: Limits,
    s: Setup,
    o: Mapping[str, Any],
    deadline: Deadline,
    solve: Any,
    *,
    speed_class: bool,
    prefetch: Any = None,
    screen: Screen | None = None,
) -> tuple[Search, Starts]:
    """The search with the caller's ``guess`` (a flight, e.g. the plan being flown), as
    nlp-heading, nlp-path and scp-path run it.

    Without a guess: :func:`plan_starts` and :func:`run_search`. With one, the guess is solved
    first (label ``"guess"``). ``search="local"``: when it certifies a plan, that is the result
    and no other start is made (a receding-horizon replan: the flown plan's class, refined);
    when it does not, the global search follows. ``search="global"``: the guess is one more
    start, ahead of the others, in the same search (its certified objective prunes as any
    other's). ``prefetch`` goes to the global search (:func:`run_search`).

    ``screen`` (the planner's coarse solves; None: no screening): the global search's starts,
    but the guess and the last resorts, are solved on the coarse grid first and ranked by
    :func:`rank_screened`; the full grid then solves them in that order, until a plan is
    certified and ``max_refine`` starts (and the guess) have been solved. A screen that only
    ranks (``refine_from="start"``) is skipped when there are no more starts than
    ``max_refine``: every one of them is solved on the full grid anyway."""
    g = None if o["guess"] is None else Start("guess", o["guess"], source="guess")
    first: Search | None = None
    if g is not None and o["search"] == "local":
        first = run_search(s, [g], solve, deadline, o)
        if first.best is not None or deadline.expired():
            return first, Starts([g], {}, 0, "guess (local search)", 0, 0.0)
    st = plan_starts(sit, limits, s, o, _share(deadline), speed_class=speed_class)
    budget = None
    n_open = sum(not x.last_resort and x.label not in ALWAYS_REFINED for x in st.starts)
    if screen is not None and (o["refine_from"] == "screen" or n_open > int(o["max_refine"])):
        # (a screen that only ranks, refine_from="start", is worth its solves only when
        # there are more starts than the full grid will solve)
        t0 = time.perf_counter()
        ranked, done, free = rank_screened(st.starts, screen, o["refine_from"] == "screen")
        st = replace(st, starts=ranked, screened=done, screen_time=time.perf_counter() - t0)
        budget = int(o["max_refine"]) + free + (1 if g is not None and first is None else 0)
    fresh = st.starts if g is None or first is not None else [g, *st.starts]
    found = run_search(s, fresh, solve, deadline, o, prefetch, max_solved=budget)
    if g is None:
        return found, st
    if first is not None:  # the local solve's attempt, ahead of the global search's
        found.attempts[:0] = first.attempts
    return found, replace(st, starts=[g, *st.starts], source=f"guess+{st.source}")


#: The starts a screen never ranks out: the nominal path (a start of nlp-heading's search,
#: ``nominal_start``). From the straight path the coarse grid often finds no solution, or a
#: poor one, where the full grid reaches the smoothest optimum of the situation: the best
#: plan of 2 of 12 five-intruder situations of ``random_multi(12, 0)`` and of
#: ``random_multi(12, 7)`` came from it while its screen had failed.
ALWAYS_REFINED = ("nominal",)


def rank_screened(
    starts: list[Start], screen: Screen, from_screen: bool
) -> tuple[list[Start], dict[str, Screened], int]:
    """The starts screened on the coarse grid and ranked for the full grid; and how many of
    them the refinement budget does not count.

    The starts of :data:`ALWAYS_REFINED` come first, unscreened, and are not counted. Every
    other start but the last resorts is screened (in the given order; fewer at the time
    limit). The ranking: the screens the solver claims a solution for, by increasing coarse
    objective, then the others (and those not screened) in their given order, then the last
    resorts. With ``from_screen`` a claimed screen's coarse solution is the start's guess on
    the full grid (its source says so); otherwise the start keeps its own guess and the screen
    only ranks it. Ties keep the given order, so the ranking is the same on every run.
    """
    always = [st for st in starts if not st.last_resort and st.label in ALWAYS_REFINED]
    todo = [st for st in starts if not st.last_resort and st.label not in ALWAYS_REFINED]
    last = [st for st in starts if st.last_resort]
    done = {r.label: r for r in screen(todo)}

    def key(item: tuple[int, Start]) -> tuple[int, float, int]:
        i, st = item
        r = done.get(st.label)
        claimed = r is not None and r.claims and math.isfinite(r.objective)
        return (0 if claimed else 1, r.objective if claimed and r is not None else 0.0, i)

    ranked = []
    for _, st in sorted(enumerate(todo), key=key):
        r = done.get(st.label)
        if from_screen and r is not None and r.claims and r.trajectory is not None:
            st = replace(st, guess=r.trajectory, source=f"{st.source}, screened")
        ranked.append(st)
    return [*always, *ranked, *last], done, len(always)


def _share(deadline: Deadline) -> Deadline:
    """The budget of making the starts: :data:`STARTS_SHARE` of the time left."""
    return Deadline(max(STARTS_SHARE * deadline.remaining(), 0.0))
