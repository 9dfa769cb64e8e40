"""Planning time of thesis-speed and thesis (Fig 4.18) on the thesis suite.

Usage::

    .venv/bin/python benchmarks/bench_speed.py [--repeat 11] [--exhaustive] [--out FILE.json]

For each case of Tables 5.1 and 5.5 it times (median of ``--repeat`` runs, perf_counter):

* ``search``: the chosen branch's searches alone (every increment tried, the latest start and
  the earliest stop by the branch and bound over the 1e-4 s grid), without certificates;
* ``speed``: the whole ``avoid(enc, "thesis-speed")`` call (nominal conflict, both branches
  when acceleration fails, the trajectory, the planner's certificate and ``avoid``'s);
* ``thesis``: ``avoid(enc, "thesis")``;
* with ``--exhaustive``: the start search by testing every 1e-4 s candidate (vectorised, in
  chunks), the baseline the branch and bound replaces, and a check that both agree.

It prints a markdown table and the machine, and writes the numbers as JSON with ``--out``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from typing import Any

import numpy as np

from _timing import median_time
from ptcot_opt import avoid, scenarios
from ptcot_opt.comparison.machine import machine_info
from ptcot_opt.planners.rules.speed_search import earliest_stop, latest_start
from ptcot_opt.planners.rules.speed_setup import increments, setup
from ptcot_opt.reporting import markdown_table


def _searches(S: Any, sign: float, incs: tuple[float, ...], step: float) -> tuple[Any, int]:
    dv = (S.v_hi - S.V) if sign > 0 else (S.V - S.v_lo)
    tests = 0
    for a in incs:
        t1, f1 = latest_start(S, sign * a, dv, step, 0.0, S.t_a)
        tests += f1.evaluated
        if t1 is not None:
            ts, f2 = earliest_stop(S, sign * a, dv, t1, step)
            return (a, t1, ts), tests + f2.evaluated
    return None, tests


def _exhaustive(S: Any, acc: float, step: float, chunk: int = 100_000) -> float | None:
    dv = (S.v_hi - S.V) if acc > 0 else (S.V - S.v_lo)
    hi = math.ceil(S.t_a / step - 1e-9) - 1
    while hi >= 0:
        lo = max(0, hi - chunk + 1)
        t1 = np.arange(hi, lo - 1, -1) * step
        clear, _, _ = S.evaluate(t1, t1 + dv / abs(acc), acc)
        if clear.any():
            return float(t1[np.argmax(clear)])
        hi = lo - 1
    return None


def _machine() -> dict[str, Any]:
    """The package's machine record, plus what this script reports."""
    info = dict(machine_info())
    info["scipy"] = info["versions"]["scipy"]
    info["load"] = " ".join(f"{x:.2f}" for x in os.getloadavg())
    return info


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--repeat", type=int, default=11)
    ap.add_argument("--exhaustive", action="store_true")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    rows = []
    step = 1e-4
    incs = increments(1.0, 10.0)
    for table in ("5.1", "5.5"):
        for case in range(1, 6):
            enc = scenarios.thesis(table, case)
            avoid(enc, "thesis-speed")  # warm
            t_speed, plan = median_time(lambda e=enc: avoid(e, "thesis-speed"), args.repeat)
            t_thesis, sel = median_time(lambda e=enc: avoid(e, "thesis"), args.repeat)
            m = plan.manoeuvre
            sign = 1.0 if m.branch == "accelerate" else -1.0
            S = setup(enc, enc.limits)

            def both(S: Any = S) -> int:
                found, tests = _searches(S, 1.0, incs, step)
                if found is None:
                    _, more = _searches(S, -1.0, incs, step)
                    tests += more
                return tests

            t_search, tests = median_time(both, args.repeat)
            row: dict[str, Any] = {
                "case": f"T{table}-c{case}",
                "branch": m.branch,
                "a": m.a,
                "t1": m.t1,
                "t_stop": m.t_stop,
                "v_new": m.v_new,
                "candidates": math.ceil(m.t_a / step),
                "tests": tests,
                "search_ms": 1e3 * t_search,
                "speed_ms": 1e3 * t_speed,
                "thesis_ms": 1e3 * t_thesis,
                "thesis_branch": sel.manoeuvre.branch,
            }
            if args.exhaustive:
                t0 = time.perf_counter()
                t1x = _exhaustive(S, sign * m.a, step)
                row["exhaustive_ms"] = 1e3 * (time.perf_counter() - t0)
                row["same_t1"] = t1x is not None and abs(t1x - m.t1) < 1e-9
            rows.append(row)
    mach = _machine()
    header = ["case", "branch", "a", "t1 (s)", "t_stop (s)", "v_new", "1e-4 s candidates",
              "exact tests", "search", "thesis-speed", "thesis"]  # fmt: skip
    cells = [[r["case"], r["branch"], f"{r['a']:g}", f"{r['t1']:.4f}", f"{r['t_stop']:.4f}",
              f"{r['v_new']:.3f}", str(r["candidates"]), str(r["tests"]), f"{r['search_ms']:.2f}",
              f"{r['speed_ms']:.2f}", f"{r['thesis_ms']:.2f}"] for r in rows]  # fmt: skip
    if args.exhaustive:
        header += ["exhaustive scan", "same t1"]
        for c, r in zip(cells, rows, strict=True):
            c += [f"{r['exhaustive_ms']:.0f}", "yes" if r["same_t1"] else "NO"]
    print(markdown_table(header, cells))
    print()
    print(
        f"Machine: {mach['cpu']}; Python {mach['python']}, numpy {mach['numpy']}, scipy "
        f"{mach['scipy']}; load average {mach['load']}. Median of {args.repeat} runs, in ms."
    )
    if args.out:
        with open(args.out, "w") as fh:
            json.dump({"machine": mach, "repeat": args.repeat, "rows": rows}, fh, indent=1)


if __name__ == "__main__":
    main()
