"""Planning time of thesis-position and thesis-position-smooth on the thesis suite.

Usage::

    .venv/bin/python benchmarks/bench_position.py [--repeat 7] [--exhaustive] [--out FILE.json]

For each case of Tables 5.1 and 5.5 it times (median of ``--repeat`` runs, perf_counter):

* ``search``: the t1 search alone (the branch and bound over the 1e-4 s grid of eq. 4.6);
* ``avoid``: the whole ``avoid(enc, "thesis-position")`` call (nominal conflict, search,
  trajectory, the planner's own certificate and ``avoid``'s certificate);
* ``smooth`` / ``smooth+repair``: ``avoid(enc, "thesis-position-smooth"[, repair=True])``;
* with ``--exhaustive``: the same search done by testing every 1e-4 s candidate (vectorised,
  in chunks): the baseline the branch and bound replaces, and a check that both agree.

It prints a markdown table and the machine, and writes the numbers as JSON with ``--out``.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

import numpy as np

from _timing import median_time
from ptcot_opt import avoid, scenarios
from ptcot_opt.comparison.machine import machine_info
from ptcot_opt.planners.rules.dogleg import setup as _setup
from ptcot_opt.planners.rules.dogleg import turn_side
from ptcot_opt.planners.rules.position import _search
from ptcot_opt.reporting import markdown_table


def _exhaustive(S: Any, step: float, chunk: int = 100_000) -> float | None:
    latest = min(S.t_a, S.t2)
    n_max = math.ceil(latest / step - 1e-9) - 1
    hi = n_max
    while hi >= 1:
        lo = max(1, hi - chunk + 1)
        n = np.arange(hi, lo - 1, -1)
        clear, _ = S.evaluate(n * step)
        if clear.any():
            return float(n[np.argmax(clear)] * step)
        hi = lo - 1
    return None


def machine() -> dict[str, Any]:
    """The package's machine record, plus what this script reports."""
    info = dict(machine_info())
    info["scipy"] = info["versions"]["scipy"]
    return info


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--exhaustive", action="store_true")
    ap.add_argument("--out")
    args = ap.parse_args()
    rows = []
    for table, case in scenarios.iter_thesis_cases(("5.1", "5.5")):
        enc = scenarios.thesis(table, case)
        side = turn_side(enc)[0]
        dth = math.radians(45.0) * (1 if side == "left" else -1)
        S = _setup(enc, enc.limits, dth)
        assert not isinstance(S, str)
        latest = min(S.t_a, S.t2)
        t_search, res = median_time(lambda S=S, latest=latest: _search(S, 1e-4, 0.0, latest),
                                     args.repeat)  # fmt: skip
        t_avoid, plan = median_time(lambda enc=enc: avoid(enc, "thesis-position"), args.repeat)
        t_smooth, _ = median_time(lambda enc=enc: avoid(enc, "thesis-position-smooth"),
                                   args.repeat)  # fmt: skip
        t_rep, rep = median_time(
            lambda enc=enc: avoid(enc, "thesis-position-smooth", repair=True), args.repeat
        )
        row: dict[str, Any] = {
            "case": enc.name,
            "t1": res.t1,
            "candidates": res.n_candidates,
            "evaluated": res.evaluated,
            "rounds": res.rounds,
            "search_ms": 1e3 * t_search,
            "avoid_ms": 1e3 * t_avoid,
            "smooth_ms": 1e3 * t_smooth,
            "smooth_repair_ms": 1e3 * t_rep,
            "repair_factor": rep.manoeuvre.repair_factor,
            "status": plan.status.value,
        }
        if args.exhaustive:
            t_ex, t1_ex = median_time(lambda S=S: _exhaustive(S, 1e-4), 1)
            row["exhaustive_ms"] = 1e3 * t_ex
            row["exhaustive_agrees"] = t1_ex == res.t1
        rows.append(row)
    m = machine()
    print(f"Machine: {m['cpu']}; Python {m['python']}, numpy {m['numpy']}, scipy {m['scipy']}")
    print(f"Median of {args.repeat} runs (ms).\n")
    header = ["case", "t1 (s)", "candidates", "exact tests", "search", "avoid", "smooth",
              "smooth+repair"]  # fmt: skip
    cells = [[r["case"], f"{r['t1']:.4f}", str(r["candidates"]), str(r["evaluated"]),
              f"{r['search_ms']:.2f}", f"{r['avoid_ms']:.2f}", f"{r['smooth_ms']:.2f}",
              f"{r['smooth_repair_ms']:.2f}"] for r in rows]  # fmt: skip
    if args.exhaustive:
        header += ["exhaustive scan", "same t1"]
        for c, r in zip(cells, rows, strict=True):
            c += [f"{r['exhaustive_ms']:.0f}", "yes" if r["exhaustive_agrees"] else "NO"]
    print(markdown_table(header, cells))
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            json.dump({"machine": m, "repeat": args.repeat, "rows": rows}, fh, indent=2)


if __name__ == "__main__":
    main()
