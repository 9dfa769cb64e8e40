"""Planning time and quality of nlp-heading, nlp-path (CasADi + fatrop/IPOPT) and scp-path.

Usage::

    .venv/bin/python benchmarks/bench_nlp.py [--repeat 5] [--tables 5.1 5.5] [--out FILE.json]
        [--no-scp] [--no-cold] [--compare '{"backend": "ipopt"}']
        [--compare-ipopt '{"min_refinement_steps": 1}']

For each thesis case it times the whole ``avoid(enc, method)`` call (default options: both turn
sides, a 150-step grid over the 300 s horizon, the thesis's per-table limits with 3°/s and
2 m/s²): the median of ``--repeat`` runs after one run that builds and caches the NLP. The
call includes ``avoid``'s nominal conflict test, the ``thesis-position`` warm start, both
solves (fatrop by default), the planner's certificates and ``avoid``'s own certificate.

Quality (one run per case): status, the maximum cross-track deviation against our
``thesis-position`` plan (the issue's goal: at most 0.7x on Table 5.1), path-length increase,
arrival delay, peak turn rate, chosen side and whether the thesis's rule picked it. Then warm
against cold starts (``warm_start=False``: from the nominal path, one solve) and scp-path
against nlp-path (time and objective, same grid). Prints markdown and the machine (with its
load average: the machine is shared); ``--out`` writes JSON. Times are wall times
(``perf_counter``) and process CPU times (``process_time``); on the shared machine wall times
include waiting for a core.

``--compare JSON`` times the default options against the options ``JSON`` run for run
(interleaved, so both see the same load) and reports whether the plans agree (status, side,
objective): ``'{"backend": "ipopt"}'`` is the same stage-wise NLP solved by IPOPT.
``--compare-ipopt JSON`` is ``--compare`` with ``{"backend": "ipopt", "ipopt": JSON}``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import time
from functools import partial
from typing import Any

from _timing import interleaved
from ptcot_opt import avoid, scenarios
from ptcot_opt.comparison.machine import machine_info
from ptcot_opt.measures import measure

GOAL_MS = {"nlp-heading": 200.0, "nlp-path": 300.0}


def machine() -> dict[str, Any]:
    """The package's machine record, plus what this script reports."""
    info = dict(machine_info())
    v = info["versions"]
    info.update(
        casadi=v["casadi"], cvxpy=v["cvxpy"], clarabel=v["clarabel"], loadavg=os.getloadavg()
    )
    return info


def timed(
    enc: Any, method: str, repeat: int, cpu: list[float] | None = None, **kw: Any
) -> tuple[Any, list[float]]:
    """The last plan and the wall times of ``repeat`` runs (process CPU times into ``cpu``)."""
    plan = avoid(enc, method, **kw)  # builds (once per grid) and fills the caches
    times = []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        plan = avoid(enc, method, **kw)
        if cpu is not None:
            cpu.append(time.process_time() - c0)
        times.append(time.perf_counter() - t0)
    return plan, times


def compare(suite: Any, repeat: int, other: dict[str, Any]) -> list[dict[str, Any]]:
    """Default options (after) against the options ``other`` (before), interleaved run for run."""
    rows = []
    print(f"\ndefault (after) against {other} (before), interleaved\n")
    print(
        "| case | method | before CPU ms | before wall | after CPU ms | after wall "
        "| iters before/after | same side, status | rel. objective diff | load |"
    )
    print("|" + "---|" * 10)
    for enc in suite:
        for method in ("nlp-heading", "nlp-path"):
            runs = {
                "before": partial(avoid, enc, method, **other),
                "after": partial(avoid, enc, method),
            }
            for run in runs.values():
                run()
            plans, ms = interleaved(runs, repeat)
            a, b = plans["before"], plans["after"]
            rec = {
                "case": enc.name,
                "method": method,
                **ms,
                "before_backend": a.stats.backend,
                "after_backend": b.stats.backend,
                "before_objective": a.objective,
                "after_objective": b.objective,
                "before_iterations": a.stats.iterations,
                "after_iterations": b.stats.iterations,
                "same": a.status is b.status and a.manoeuvre.side == b.manoeuvre.side,
                "rel_objective_diff": abs(a.objective - b.objective) / abs(a.objective),
                "loadavg": os.getloadavg(),
            }
            rows.append(rec)
            print(
                f"| {enc.name} | {method} | {rec['before_cpu_ms']:.0f} | "
                f"{rec['before_wall_ms']:.0f} | {rec['after_cpu_ms']:.0f} | "
                f"{rec['after_wall_ms']:.0f} | {a.stats.iterations}/{b.stats.iterations} | "
                f"{'yes' if rec['same'] else 'NO'} | {rec['rel_objective_diff']:.1e} | "
                f"{rec['loadavg'][0]:.2f} |",
                flush=True,
            )
    med = statistics.median
    for method in ("nlp-heading", "nlp-path"):
        mine = [r for r in rows if r["method"] == method]
        print(
            f"\n{method}: median over the cases, CPU {med(r['before_cpu_ms'] for r in mine):.0f}"
            f" -> {med(r['after_cpu_ms'] for r in mine):.0f} ms, wall "
            f"{med(r['before_wall_ms'] for r in mine):.0f} -> "
            f"{med(r['after_wall_ms'] for r in mine):.0f} ms"
        )
    return rows


def quality(plan: Any, enc: Any, ref_dev: float) -> dict[str, Any]:
    m = plan.manoeuvre
    return {
        "status": plan.status.value,
        "raw_status": plan.stats.raw_status,
        "certified": plan.safe,
        "objective": plan.objective,
        "min_separation": plan.min_separation,
        "max_cross_track": m.max_cross_track,
        "ratio_to_thesis": m.max_cross_track / ref_dev,
        "path_length_increase": m.path_length_increase,
        "arrival_delay": m.arrival_delay,
        "peak_turn_rate_deg": math.degrees(m.peak_turn_rate),
        "side": m.side,
        "thesis_side": m.thesis_side,
        "thesis_side_better": m.thesis_side_better,
        "iterations": plan.stats.iterations,
        "rounds": plan.stats.rounds,
        "sides": [dict(s) for s in m.sides],
        "bounds_exceeded": sorted({b.bound for b in plan.certificate.exceeded}),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--tables", nargs="+", default=["5.1", "5.5"])
    ap.add_argument("--out", default="")
    ap.add_argument("--no-scp", action="store_true")
    ap.add_argument("--no-cold", action="store_true")
    ap.add_argument("--compare", default="", help="JSON avoid() options to time against")
    ap.add_argument("--compare-ipopt", default="", help="JSON IPOPT options to time against")
    args = ap.parse_args()
    out: dict[str, Any] = {"machine": machine(), "cases": [], "cold": [], "scp": []}
    suite = scenarios.thesis_suite(tuple(args.tables))
    print(f"machine: {out['machine']}\n")
    other: dict[str, Any] | None = None
    if args.compare:
        other = json.loads(args.compare)
    elif args.compare_ipopt:
        other = {"backend": "ipopt", "ipopt": json.loads(args.compare_ipopt)}
    if other is not None:
        out["compare"] = compare(suite, args.repeat, other)
        print()

    print(
        "| case | thesis dev (m) | method | status | median ms | CPU ms | goal | max dev (m) "
        "| ratio | +length (m) | delay (s) | peak turn (°/s) | side | thesis side better "
        "| iters | load |"
    )
    print("|" + "---|" * 16)
    for enc in suite:
        ref = avoid(enc, "thesis-position")
        ref_dev = measure(ref.trajectory, enc).max_cross_track
        for method in ("nlp-heading", "nlp-path"):
            cpu: list[float] = []
            plan, times = timed(enc, method, args.repeat, cpu)
            q = quality(plan, enc, ref_dev)
            med = 1e3 * statistics.median(times)
            med_cpu = 1e3 * statistics.median(cpu)
            row = {
                "case": enc.name,
                "method": method,
                "thesis_dev": ref_dev,
                "median_ms": med,
                "median_cpu_ms": med_cpu,
                "times_ms": [1e3 * t for t in times],
                "cpu_ms": [1e3 * t for t in cpu],
                "loadavg": os.getloadavg(),
                "backend": plan.stats.backend,
                **q,
            }
            out["cases"].append(row)
            side = {1: "left", -1: "right", 0: "none"}[q["side"]]
            print(
                f"| {enc.name} | {ref_dev:.0f} | {method} | {q['status']} | {med:.0f} | "
                f"{med_cpu:.0f} | "
                f"{'ok' if med <= GOAL_MS[method] else 'MISS'} | {q['max_cross_track']:.0f} | "
                f"{q['ratio_to_thesis']:.2f} | {q['path_length_increase']:.0f} | "
                f"{q['arrival_delay']:.1f} | {q['peak_turn_rate_deg']:.2f} | {side} | "
                f"{q['thesis_side_better']} | {q['iterations']} | {row['loadavg'][0]:.2f} |",
                flush=True,
            )

    for method in ("nlp-heading", "nlp-path"):
        mine = [r for r in out["cases"] if r["method"] == method]
        cpu_med = statistics.median(r["median_cpu_ms"] for r in mine)
        wall_med = statistics.median(r["median_ms"] for r in mine)
        n_ok = sum(r["median_cpu_ms"] <= GOAL_MS[method] for r in mine)
        print(
            f"\n{method}: median over the cases {cpu_med:.0f} ms CPU, {wall_med:.0f} ms wall "
            f"(goal {GOAL_MS[method]:.0f} ms); {n_ok}/{len(mine)} cases within the goal (CPU)"
        )

    if args.no_cold:
        suite_cold: Any = []
    else:
        suite_cold = suite
        print("\nwarm (both sides) vs cold (nominal start, one solve)\n")
        print(
            "| case | method | warm iters/side | warm ms/side | cold status | cold iters "
            "| cold ms |"
        )
        print("|---|---|---|---|---|---|---|")
    for enc in suite_cold:
        for method in ("nlp-heading", "nlp-path"):
            warm = next(r for r in out["cases"] if r["case"] == enc.name and r["method"] == method)
            w_it = statistics.mean(s["iterations"] for s in warm["sides"])
            w_ms = 1e3 * statistics.mean(s["solve_time"] for s in warm["sides"])
            t0 = time.perf_counter()
            cold = avoid(enc, method, warm_start=False)
            c_ms = 1e3 * (time.perf_counter() - t0)
            c_solve = 1e3 * cold.stats.solve_time
            rec = {
                "case": enc.name,
                "method": method,
                "warm_iters_per_side": w_it,
                "warm_solve_ms_per_side": w_ms,
                "cold_status": cold.status.value,
                "cold_raw": cold.stats.raw_status,
                "cold_iters": cold.stats.iterations,
                "cold_solve_ms": c_solve,
                "cold_total_ms": c_ms,
                "cold_objective": cold.objective,
                "warm_objective": warm["objective"],
            }
            out["cold"].append(rec)
            print(
                f"| {enc.name} | {method} | {w_it:.0f} | {w_ms:.0f} | {cold.status.value} "
                f"({cold.stats.raw_status}) | {cold.stats.iterations} | {c_solve:.0f} |",
                flush=True,
            )

    if not args.no_scp:
        print(
            "\nscp-path (cvxpy + Clarabel) vs nlp-path (default backend), both sides, same grid\n"
        )
        print(
            "| case | scp status | scp ms | scp iters | scp objective | nlp-path ms | "
            "nlp-path objective | scp/nlp-path objective |"
        )
        print("|---|---|---|---|---|---|---|---|")
        for enc in suite:
            scp, st = timed(enc, "scp-path", 1)
            ip = next(
                r for r in out["cases"] if r["case"] == enc.name and r["method"] == "nlp-path"
            )
            rec = {
                "case": enc.name,
                "status": scp.status.value,
                "ms": 1e3 * st[0],
                "iterations": scp.stats.iterations,
                "objective": scp.objective,
                "nlp_path_ms": ip["median_ms"],
                "nlp_path_objective": ip["objective"],
                "nlp_path_backend": ip["backend"],
                "bounds_exceeded": sorted({b.bound for b in scp.certificate.exceeded}),
            }
            out["scp"].append(rec)
            print(
                f"| {enc.name} | {scp.status.value} | {1e3 * st[0]:.0f} | "
                f"{scp.stats.iterations} | {scp.objective:.3g} | {ip['median_ms']:.0f} | "
                f"{ip['objective']:.3g} | {scp.objective / ip['objective']:.3f} |",
                flush=True,
            )

    out["machine"]["loadavg_end"] = os.getloadavg()
    print(f"\nload average at the end: {out['machine']['loadavg_end']}")
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(out, fh, indent=1, default=float)


if __name__ == "__main__":
    main()
