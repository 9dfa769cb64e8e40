"""Planning time and quality of qp-speed on the thesis suite (Tables 5.1 and 5.5).

Usage::

    .venv/bin/python benchmarks/bench_qp_speed.py [--repeat 15] [--out FILE.json]
        [--baseline OLD_qp_speed.py]

For each case it times ``avoid(enc, "qp-speed")`` (median of ``--repeat`` runs after one warm
run that fills the structure cache; dt = 1 s, 300 s horizon, every passing order enumerated,
the thesis's per-table limits, default objective), both as process CPU time
(``time.process_time``) and wall time (``perf_counter``): the machine is shared, so wall
times include waiting for a core. The whole call includes ``avoid``'s nominal conflict test.
Its parts are reported apart, as medians (wall time):

* ``build``: problem sampling, assembling the order's rows and Clarabel's setup;
* ``solve``: Clarabel's iterations;
* ``check``: the exact ``verify()`` of the certification loop (its last one is the plan's
  certificate); ``verify``: a separate final ``verify()`` (0 when the loop's is reused);
* ``cold build``: building the cached structure (once per grid size and objective).

``--baseline FILE`` loads another version of ``qp_speed.py`` (e.g. ``git show
f7dda5e:src/ptcot_opt/optimisation/qp_speed.py > /tmp/qp_speed_old.py``) and times it
interleaved with the installed one, run for run, so that both see the same load; it also
reports how far apart their objectives, peaks and minimum separations are.

Also timed: ``prune=False`` (every order solved and certified) and ``objective="min-peak"``.

Situations with several hazards (issue 13): ``--k5 N`` plans ``random_multi(N, 0,
intruders=(5, 5))`` (the goal: a median of at most 100 ms with k = 5), ``--random-multi N``
plans ``random_multi(N, 0)`` (2-5 intruders) and ``--zones`` the zones suite; each reports
the success rate (certified plans), the statuses, the median and 90th-percentile wall time,
the median CPU time, the QPs and branch-and-bound nodes per plan, and the load average
(``--skip-thesis`` skips the thesis tables)::

    .venv/bin/python benchmarks/bench_qp_speed.py --skip-thesis --k5 100 --random-multi 100 --zones
The quality table compares the peak speed change with the thesis's printed new speed (Tables
5.4 and 5.7) and with our ``thesis-speed`` when that is installed. The script prints markdown
tables and the machine (with its load average: the machine is shared), and writes JSON with
``--out``.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import statistics
import sys
import time
from functools import partial
from typing import Any

from _timing import interleaved
from ptcot_opt import avoid, scenarios
from ptcot_opt.comparison.machine import machine_info
from ptcot_opt.planners.qp_speed import assemble
from ptcot_opt.planners.qp_speed import planner as qp
from ptcot_opt.planning import available_methods
from ptcot_opt.reporting import markdown_table
from ptcot_opt.suites import random_multi, zones_suite

PRINTED = scenarios.THESIS_NEW_SPEEDS  # the thesis's Tables 5.4 and 5.7


def machine() -> dict[str, Any]:
    """The package's machine record, plus what this script reports."""
    info = dict(machine_info())
    v = info["versions"]
    info.update(scipy=v["scipy"], clarabel=v["clarabel"], load_average=os.getloadavg())
    return info


def _runs(
    enc: Any, repeat: int, method: Any = "qp-speed", **opts: Any
) -> tuple[list[float], list[Any], list[float]]:
    """Wall times, plans and process CPU times of ``repeat`` runs after one warm run."""
    avoid(enc, method, **opts)  # warm: structure cache, imports
    times, plans, cpu = [], [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        plans.append(avoid(enc, method, **opts))
        cpu.append(time.process_time() - c0)
        times.append(time.perf_counter() - t0)
    return times, plans, cpu


def load_baseline(path: str) -> Any:
    """A planner from another version of qp_speed.py, imported inside the package."""
    name = "ptcot_opt.planners._qp_speed_baseline"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise SystemExit(f"--baseline: cannot import {path}")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod.QPSpeed()


def compare(baseline: Any, repeat: int) -> dict[str, Any]:
    """Interleaved timing of the baseline planner and the installed one, case by case."""
    rows = []
    new = "qp-speed"
    for table, case in PRINTED:
        enc = scenarios.thesis(table, case)
        runs = {"before": partial(avoid, enc, baseline), "after": partial(avoid, enc, new)}
        for run in runs.values():
            run()
        plans, ms = interleaved(runs, repeat)
        a, b = plans["before"], plans["after"]
        rows.append(
            {
                "case": f"{table}/{case}",
                **ms,
                "before_iterations": a.stats.iterations,
                "after_iterations": b.stats.iterations,
                "same_status": a.status is b.status,
                "same_orders": a.manoeuvre.orders == b.manoeuvre.orders,
                "rel_objective_diff": abs(a.objective - b.objective) / abs(a.objective),
                "peak_diff": abs(a.manoeuvre.peak_change - b.manoeuvre.peak_change),
                "min_separation_diff": abs(a.min_separation - b.min_separation),
                "load_average": os.getloadavg(),
            }
        )
    return {"repeat": repeat, "rows": rows}


def compare_markdown(res: dict[str, Any]) -> str:
    header = ["case", "before CPU (ms)", "before wall", "after CPU (ms)", "after wall",
              "iters before/after", "same status, order", "rel. objective diff",
              "peak diff (m/s)", "min sep diff (m)", "load"]  # fmt: skip
    rows = res["rows"]
    cells = [[r["case"], f"{r['before_cpu_ms']:.1f}", f"{r['before_wall_ms']:.1f}",
              f"{r['after_cpu_ms']:.1f}", f"{r['after_wall_ms']:.1f}",
              f"{r['before_iterations']}/{r['after_iterations']}",
              "yes" if r["same_status"] and r["same_orders"] else "NO",
              f"{r['rel_objective_diff']:.1e}", f"{r['peak_diff']:.1e}",
              f"{r['min_separation_diff']:.1e}",
              f"{r['load_average'][0]:.2f}"] for r in rows]  # fmt: skip
    out = [markdown_table(header, cells), ""]
    med = statistics.median
    out.append(
        f"Median over the cases, CPU: {med(r['before_cpu_ms'] for r in rows):.1f} ms before, "
        f"{med(r['after_cpu_ms'] for r in rows):.1f} ms after; wall: "
        f"{med(r['before_wall_ms'] for r in rows):.1f} ms before, "
        f"{med(r['after_wall_ms'] for r in rows):.1f} ms after (median of {res['repeat']} "
        "interleaved runs per case)."
    )
    return "\n".join(out)


def bench(repeat: int) -> dict[str, Any]:
    rows = []
    have_ref = "thesis-speed" in available_methods()
    assemble.CACHE.clear()
    t0 = time.perf_counter()
    assemble.build_structure(300, "default")
    cold = time.perf_counter() - t0
    for (table, case), printed in PRINTED.items():
        enc = scenarios.thesis(table, case)
        times, plans, cpu = _runs(enc, repeat)
        plan = plans[-1]
        med = statistics.median
        st = [p.stats for p in plans]
        t_np, _, _ = _runs(enc, max(3, repeat // 3), prune=False)
        t_mp, mp, _ = _runs(enc, max(3, repeat // 3), objective="min-peak")
        ref_peak = None
        if have_ref:
            ref = avoid(enc, "thesis-speed")
            ref_peak = qp.speed_peak(ref.trajectory, enc) if ref.safe else None
        man = plan.manoeuvre
        rows.append(
            {
                "case": f"{table}/{case}",
                "status": str(plan.status),
                "avoid_ms": 1e3 * med(times),
                "avoid_cpu_ms": 1e3 * med(cpu),
                "load_average": os.getloadavg(),
                "build_ms": 1e3 * med(s.build_time for s in st),
                "solve_ms": 1e3 * med(s.solve_time for s in st),
                "check_ms": 1e3 * med(s.extra["check_time"] for s in st),
                "verify_ms": 1e3 * med(s.extra["verify_time"] for s in st),
                "iterations": plan.stats.iterations,
                "solved_orders": len(plan.stats.extra["orders"]),
                "rounds": plan.stats.rounds,
                "no_prune_ms": 1e3 * med(t_np),
                "min_peak_ms": 1e3 * med(t_mp),
                "printed_v_new": printed,
                "printed_change": abs(printed - enc.own.speed),
                "thesis_speed_peak": ref_peak,
                "peak": man.peak_change,
                "speed_change": man.speed_change,
                "min_peak_peak": mp[-1].manoeuvre.peak_change,
                "arrival_delay": man.arrival_delay,
                "cost": man.cost,
                "order": ",".join(man.orders),
                "min_separation": plan.min_separation,
            }
        )
    return {"machine": machine(), "repeat": repeat, "cold_build_ms": 1e3 * cold, "rows": rows}


def markdown(res: dict[str, Any]) -> str:
    header = ["case", "avoid CPU (ms)", "avoid wall (ms)", "build", "solve", "check", "verify",
              "iters", "orders solved", "rounds", "prune=False (ms)", "min-peak (ms)",
              "load"]  # fmt: skip
    cells = [[r["case"], f"{r['avoid_cpu_ms']:.1f}", f"{r['avoid_ms']:.1f}", f"{r['build_ms']:.1f}",
              f"{r['solve_ms']:.1f}", f"{r['check_ms']:.1f}", f"{r['verify_ms']:.1f}",
              str(r["iterations"]), str(r["solved_orders"]), str(r["rounds"]),
              f"{r['no_prune_ms']:.1f}", f"{r['min_peak_ms']:.1f}",
              f"{r['load_average'][0]:.2f}"] for r in res["rows"]]  # fmt: skip
    out = [markdown_table(header, cells), ""]
    med = statistics.median(r["avoid_ms"] for r in res["rows"])
    med_cpu = statistics.median(r["avoid_cpu_ms"] for r in res["rows"])
    out.append(
        f"Median over the cases: {med_cpu:.1f} ms CPU, {med:.1f} ms wall per avoid(); "
        "cold structure build "
        f"{res['cold_build_ms']:.1f} ms (once per grid size and objective)."
    )
    out.append("")
    out.append(
        "| case | thesis v_new (m/s) | thesis change | thesis-speed peak | qp-speed peak "
        "| min-peak peak | arrival delay (s) | cost | order | min sep (m) |"
    )
    out.append("|---|---|---|---|---|---|---|---|---|---|")
    for r in res["rows"]:
        ref = "n/a" if r["thesis_speed_peak"] is None else f"{r['thesis_speed_peak']:.2f}"
        out.append(
            f"| {r['case']} | {r['printed_v_new']:.2f} | {r['printed_change']:.2f} | {ref} "
            f"| {r['speed_change']:+.2f} | {r['min_peak_peak']:.2f} | {r['arrival_delay']:+.2f} "
            f"| {r['cost']:.5f} | {r['order']} | {r['min_separation']:.2f} |"
        )
    m = res["machine"]
    out.append("")
    out.append(
        f"Machine: {m['cpu']}, {m['cores']} cores, load average {m['load_average'][0]:.2f}; "
        f"Python {m['python']}, numpy {m['numpy']}, scipy {m['scipy']}, "
        f"Clarabel {m['clarabel']}; median of {res['repeat']} runs."
    )
    return "\n".join(out)


def bench_situations(sits: list[Any], label: str, repeat: int = 1) -> dict[str, Any]:
    """Each situation planned ``repeat`` times after one warm run of the first (structure
    cache, imports): wall and CPU time (median over the repeats), status, QPs, nodes."""
    avoid(sits[0], "qp-speed")
    rows = []
    for sit in sits:
        walls, cpus = [], []
        for _ in range(repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            plan = avoid(sit, "qp-speed")
            cpus.append(time.process_time() - c0)
            walls.append(time.perf_counter() - t0)
        ex = plan.stats.extra
        search = ex.get("search", {})
        rows.append(
            {
                "name": sit.name,
                "intruders": len(sit.intruders),
                "zones": len(sit.zones),
                "status": str(plan.status),
                "safe": plan.safe,
                "wall_ms": 1e3 * statistics.median(walls),
                "cpu_ms": 1e3 * statistics.median(cpus),
                "qps": ex.get("qps", 0),
                "explored": ex.get("explored", 0),
                "windows": search.get("windows", 0),
                "free": search.get("free", 0),
                "load_average": os.getloadavg(),
            }
        )
    return {"label": label, "repeat": repeat, "machine": machine(), "rows": rows}


def situations_markdown(res: dict[str, Any]) -> str:
    rows = res["rows"]
    med = statistics.median
    n = len(rows)
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    solved = [r for r in rows if r["safe"]]
    q = statistics.quantiles([r["wall_ms"] for r in rows], n=10) if n > 1 else [0.0] * 9
    loads = [r["load_average"][0] for r in rows]
    return "\n".join(
        [
            f"**{res['label']}** ({n} situations, median of {res['repeat']} run(s) each)",
            "",
            "| success (certified) | statuses | median wall (ms) | p90 wall | median CPU (ms) "
            "| QPs per plan (mean / median / max) | nodes per plan (mean) | load |",
            "|---|---|---|---|---|---|---|---|",
            f"| {len(solved)}/{n} ({100.0 * len(solved) / n:.0f} %) "
            f"| {', '.join(f'{k} {v}' for k, v in sorted(counts.items()))} "
            f"| {med(r['wall_ms'] for r in rows):.1f} | {q[8]:.1f} "
            f"| {med(r['cpu_ms'] for r in rows):.1f} "
            f"| {statistics.mean(r['qps'] for r in rows):.2f} / "
            f"{med(r['qps'] for r in rows):g} / {max(r['qps'] for r in rows)} "
            f"| {statistics.mean(r['explored'] for r in rows):.2f} "
            f"| {min(loads):.2f}-{max(loads):.2f} |",
        ]
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--out", type=str, default="")
    ap.add_argument("--baseline", type=str, default="", help="another qp_speed.py to compare")
    ap.add_argument("--skip-thesis", action="store_true", help="skip the thesis-suite tables")
    ap.add_argument("--k5", type=int, default=0, help="N situations with 5 intruders each")
    ap.add_argument("--random-multi", type=int, default=0, help="random_multi(N, 0)")
    ap.add_argument("--zones", action="store_true", help="the zones suite")
    ap.add_argument("--multi-repeat", type=int, default=1, help="runs per multi situation")
    args = ap.parse_args()
    res: dict[str, Any] = {}
    if not args.skip_thesis:
        res = bench(args.repeat)
        if args.baseline:
            res["compare"] = compare(load_baseline(args.baseline), args.repeat)
        print(markdown(res))
        if args.baseline:
            print()
            print(compare_markdown(res["compare"]))
    multi = []
    if args.k5:
        sits = random_multi(args.k5, 0, intruders=(5, 5))
        multi.append(
            bench_situations(sits, "k = 5: random_multi(N, 0, intruders=(5, 5))", args.multi_repeat)
        )
    if args.random_multi:
        sits = random_multi(args.random_multi, 0)
        multi.append(bench_situations(sits, "random_multi(N, 0)", args.multi_repeat))
    if args.zones:
        multi.append(bench_situations(zones_suite(), "zones_suite()", args.multi_repeat))
    for m in multi:
        print()
        print(situations_markdown(m))
    if multi:
        m = multi[0]["machine"]
        print()
        print(
            f"Machine: {m['cpu']}, {m['cores']} cores; Python {m['python']}, numpy {m['numpy']}, "
            f"scipy {m['scipy']}, Clarabel {m['clarabel']}."
        )
        res["situations"] = multi
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            json.dump(res, fh, indent=2)


if __name__ == "__main__":
    main()
