"""The planners' speed benchmark (``ptcot bench --suite speed``).

Every method plans the same cases, **interleaved** (case by case, the methods in an order that
rotates from case to case), so that every method sees the same load; each figure is then
stated as a ratio to ``thesis-position``'s median on the same set in the same run, which is
what survives the ±30 % drift of a shared machine. Three sets:

* ``thesis``: the thesis's avoidance cases (Tables 5.1 and 5.5);
* ``random-1``: :func:`~ptcot_opt.suites.random_suite` (``n1`` encounters, one intruder each);
* ``random-5``: :func:`~ptcot_opt.suites.random_multi` with five intruders each (``n5``).

Per plan it records the wall time of the whole :func:`~ptcot_opt.avoid` call and its parts:

* ``compile``: building solver objects (``stats.build_time``: CasADi's ``nlpsol`` with its
  expansion and sparsity, the QP's assembly; 0 where a cached solver was reused);
* ``solve``: inside the solvers (``stats.solve_time``), with their ``iterations``;
* ``certify``: inside :func:`~ptcot_opt.verify` (every call the plan made, its starts' and
  ``avoid``'s own closing check included: ``stats.extra["certify_time"]``);
* ``build``: the rest, the planner's own work around them (the problem data, the starts'
  geometry, the search's bookkeeping), ``total - compile - solve - certify``.

A fourth set, ``replan-1``, is the closed loop's step at 1 Hz: each ``random-1`` encounter
one second later, every method replanning from its own plan (the own aircraft where that
plan has it at 1 s, the intruder moved on, the rest of the plan as the start of the
optimisers' local search, :func:`~ptcot_opt.planning.avoid.warm_options`), as ``ptcot
simulate`` and the BlueSky plugin replan.

Every method's first plan of the run (on the first thesis case) is timed apart as ``cold``:
it pays the solver construction that the cache then saves. Summaries per set and method:
the median, p95 and slowest plan, the medians of the parts, the plans over 1 s, and the
statuses. The run records the machine and its load average before and after.
"""

from __future__ import annotations

import math
import os
import statistics
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .. import scenarios, suites
from ..exceptions import ScenarioError
from ..kinematics import Aircraft
from ..planning import Plan, Situation, available_methods, avoid
from ..planning.avoid import warm_options
from ..situation import Encounter
from .machine import machine_info

__all__ = [
    "BASELINE",
    "REPLAN_DT",
    "SETS",
    "format_speed_benchmark",
    "one_second_later",
    "run_speed_benchmark",
    "speed_sets",
]

#: The method every figure is a ratio to (the thesis's position change command).
BASELINE = "thesis-position"
#: The sets, in the order they are run.
SETS = ("thesis", "random-1", "random-5", "replan-1")
#: The replanning period of ``replan-1`` (s): a 1 Hz loop.
REPLAN_DT = 1.0


def speed_sets(n1: int, n5: int, seed: int) -> dict[str, list[Situation]]:
    """The benchmark's cases: the thesis suite, ``n1`` single-intruder encounters and ``n5``
    five-intruder situations of ``seed``."""
    return {
        "thesis": list(scenarios.thesis_suite()),
        "random-1": list(suites.random_suite(n1, seed)),
        "random-5": list(suites.random_multi(n5, seed, intruders=(5, 5))),
    }


def _parts(plan: Plan, total: float) -> dict[str, Any]:
    st = plan.stats
    compile_ = float(st.build_time)
    solve = float(st.solve_time)
    certify = float(st.extra.get("certify_time", 0.0))
    return {
        "status": plan.status.value,
        "safe": plan.safe,
        "objective": plan.objective,
        "total": total,
        "compile": compile_,
        "solve": solve,
        "certify": certify,
        "build": max(total - compile_ - solve - certify, 0.0),
        "iterations": st.iterations,
    }


def _time_plan(case: Situation, method: str, **options: Any) -> dict[str, Any]:
    t0 = time.perf_counter()
    plan = avoid(case, method, **options)
    rec = _parts(plan, time.perf_counter() - t0)
    rec["_plan"] = plan
    return rec


def one_second_later(case: Situation, plan: Plan, dt: float = REPLAN_DT) -> Situation:
    """``case`` ``dt`` s later with the own aircraft flying ``plan``: its state on the plan
    (its nominal the straight line from there), every Aircraft intruder moved on, the
    horizon ``dt`` shorter."""
    traj = plan.trajectory
    p, v = traj.position(dt), traj.velocity(dt)
    own = case.own.replace(position=tuple(p), velocity=tuple(v), acceleration=(0.0, 0.0))
    intruders = []
    for x in case.intruders:
        if not isinstance(x, Aircraft):
            raise ScenarioError("replan-1: only Aircraft intruders are moved on")
        q, w = x.state_at(dt)
        intruders.append(x.replace(position=tuple(q), velocity=tuple(w)))
    if isinstance(case, Encounter):
        return case.replace(own=own, intruder=intruders[0], horizon=case.horizon - dt)
    return case.replace(own=own, intruders=tuple(intruders), horizon=case.horizon - dt)


def _median(values: Sequence[float]) -> float | None:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return statistics.median(vals) if vals else None


def _summary(recs: list[dict[str, Any]], base: float | None) -> dict[str, Any]:
    totals = [r["total"] for r in recs]
    med = statistics.median(totals)
    iters = [r["iterations"] for r in recs if r["iterations"] is not None]
    statuses: dict[str, int] = {}
    for r in recs:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    out = {
        "plans": len(recs),
        "median": med,
        "p95": float(np.percentile(totals, 95.0)),
        "slowest": max(totals),
        "over_1s": sum(t > 1.0 for t in totals),
        "ratio_median": None if not base else med / base,
        "ratio_p95": None if not base else float(np.percentile(totals, 95.0)) / base,
        "ratio_slowest": None if not base else max(totals) / base,
        "statuses": statuses,
        "safe": sum(bool(r["safe"]) for r in recs),
        "median_iterations": statistics.median(iters) if iters else None,
    }
    for part in ("compile", "solve", "certify", "build"):
        out[f"median_{part}"] = _median([r[part] for r in recs])
    return out


def run_speed_benchmark(
    methods: Sequence[str] | None = None,
    *,
    n1: int = 30,
    n5: int = 12,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
    bar: Callable[[int], Any] | None = None,
) -> dict[str, Any]:
    """Time ``methods`` (default: every available one) interleaved on the benchmark's sets.

    ``bar(total)``, when given, makes a progress bar with ``update(n)`` and ``close()``
    (``tqdm``'s); ``progress(text)`` is told each set as it starts. Returns one
    JSON-friendly record: the machine and load, and per set and method the per-plan records
    and their summary (:data:`BASELINE`'s median is the ratios' unit).
    """
    say = progress or (lambda _msg: None)
    names = list(available_methods()) if methods is None else list(methods)
    if BASELINE not in names:
        names.insert(0, BASELINE)
    sets = speed_sets(n1, n5, seed)
    load_before = os.getloadavg()
    first = sets["thesis"][0]
    cold = {m: _time_plan(first, m) for m in names}  # a fresh cache: solver construction
    for c in cold.values():
        c.pop("_plan")
    total = (sum(len(cases) for cases in sets.values()) + len(sets["random-1"])) * len(names)
    pb = bar(total) if bar is not None else None
    out_sets: dict[str, Any] = {}
    fresh: dict[str, list[Plan]] = {m: [] for m in names}  # random-1's plans, for replan-1
    try:
        for set_name in SETS:
            cases = sets.get(set_name, sets["random-1"])
            say(f"{set_name}: {len(cases)} cases x {len(names)} methods")
            recs: dict[str, list[dict[str, Any]]] = {m: [] for m in names}
            for i, case in enumerate(cases):
                k = i % len(names)
                for m in names[k:] + names[:k]:  # the order rotates: no method always first
                    if set_name == "replan-1":
                        before = fresh[m][i]
                        later = one_second_later(case, before)
                        guess = before.trajectory.after(REPLAN_DT)
                        rec = _time_plan(later, m, **warm_options(m, {}, guess))
                    else:
                        rec = _time_plan(case, m)
                    plan = rec.pop("_plan")
                    if set_name == "random-1":
                        fresh[m].append(plan)
                    rec["case"] = case.name
                    recs[m].append(rec)
                    if pb is not None:
                        pb.update(1)
            base = statistics.median(r["total"] for r in recs[BASELINE])
            out_sets[set_name] = {
                "cases": len(cases),
                "baseline_median": base,
                "methods": {
                    m: {"summary": _summary(recs[m], base), "plans": recs[m]} for m in names
                },
            }
    finally:
        if pb is not None:
            pb.close()
    return {
        "benchmark": "speed",
        "baseline": BASELINE,
        "seed": seed,
        "n1": n1,
        "n5": n5,
        "methods": names,
        "machine": machine_info(),
        "load_before": list(load_before),
        "load_after": list(os.getloadavg()),
        "cold": cold,
        "sets": out_sets,
    }


def _ms(x: float | None) -> str:
    return "-" if x is None else f"{x * 1e3:.1f}"


def _ratio(x: float | None) -> str:
    return "-" if x is None else f"{x:.2f}x"


def format_speed_benchmark(rec: dict[str, Any]) -> str:
    """The benchmark as markdown: one table per set (times in ms, ratios to the baseline)."""
    m = rec["machine"]
    load = " / ".join(" ".join(f"{x:.2f}" for x in rec[k]) for k in ("load_before", "load_after"))
    lines = [
        f"machine: {m.get('cpu')} ({m.get('cores')} cores), python {m.get('python')}; "
        f"load average before / after: {load}",
        f"seed {rec['seed']}; ratios to {rec['baseline']}'s median in the same set",
    ]
    for set_name, data in rec["sets"].items():
        lines += [
            "",
            f"### {set_name} ({data['cases']} cases; {rec['baseline']} median "
            f"{data['baseline_median'] * 1e3:.1f} ms)",
            "",
            "| method | median ms | ratio | p95 ms | slowest ms | slowest ratio | > 1 s | "
            "compile | solve | certify | build | iterations | safe |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for name, entry in data["methods"].items():
            s = entry["summary"]
            it = s["median_iterations"]
            lines.append(
                f"| {name} | {_ms(s['median'])} | {_ratio(s['ratio_median'])} | "
                f"{_ms(s['p95'])} | {_ms(s['slowest'])} | {_ratio(s['ratio_slowest'])} | "
                f"{s['over_1s']} | {_ms(s['median_compile'])} | {_ms(s['median_solve'])} | "
                f"{_ms(s['median_certify'])} | {_ms(s['median_build'])} | "
                f"{'-' if it is None else f'{it:g}'} | {s['safe']}/{s['plans']} |"
            )
    lines += ["", "cold (each method's first plan of the run, T5.1-c1; ms):"]
    lines.append(
        ", ".join(
            f"{name} {c['total'] * 1e3:.0f} (compile {c['compile'] * 1e3:.0f})"
            for name, c in rec["cold"].items()
        )
    )
    return "\n".join(lines)
