"""Success and planning time of the rule-based methods (and mvp) on situations.

Usage::

    .venv/bin/python benchmarks/bench_pairwise.py [--n 100] [--seed 0] [--out FILE.json]

For ``random_multi(n, seed)`` and the zones suite it runs ``avoid()`` with every rule-based
method (thesis-position, thesis-position-smooth with and without ``repair``, thesis-speed,
thesis) and mvp when BlueSky is installed, and reports per method and suite: how many plans
are certified safe (each re-verified against every hazard), the statuses, the median and
largest time, and the most rounds the pairwise loop used. The table is the one in
``formulations/pairwise.md`` §8.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from typing import Any

from ptcot_opt import available_methods, avoid, verify
from ptcot_opt.comparison.machine import machine_info
from ptcot_opt.suites import random_multi, zones_suite

METHODS: list[tuple[str, dict[str, Any]]] = [
    ("thesis-position", {}),
    ("thesis-position-smooth", {}),
    ("thesis-position-smooth", {"repair": True}),
    ("thesis-speed", {}),
    ("thesis", {}),
    ("mvp", {}),
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out")
    args = ap.parse_args()
    suites = {f"random_multi({args.n}, {args.seed})": random_multi(args.n, args.seed)}
    suites["zones"] = zones_suite()
    methods = [(m, o) for m, o in METHODS if m in available_methods()]
    if any(m == "mvp" for m, _ in methods):
        avoid(suites["zones"][0], "mvp")  # import BlueSky outside the timings
    rows = []
    print("| suite | method | certified | statuses | median (ms) | max (ms) | max rounds |")
    print("|---|---|---|---|---|---|---|")
    for sname, sits in suites.items():
        for method, opts in methods:
            times, statuses, rounds, safe = [], {}, [], 0
            for sit in sits:
                t0 = time.perf_counter()
                plan = avoid(sit, method, **opts)
                times.append(time.perf_counter() - t0)
                statuses[str(plan.status)] = statuses.get(str(plan.status), 0) + 1
                if plan.safe:
                    if not verify(plan.trajectory, sit).ok:  # pragma: no cover - a false safe
                        raise SystemExit(f"false safe: {method} on {sit.name}")
                    safe += 1
                man = plan.manoeuvre
                rec = getattr(man, "resolution", None) or man
                rounds.append(int(getattr(rec, "rounds", 0) or 0))
            name = method + (" (repair)" if opts.get("repair") else "")
            row = {
                "suite": sname,
                "method": name,
                "certified": safe,
                "n": len(sits),
                "statuses": statuses,
                "median_ms": 1e3 * statistics.median(times),
                "max_ms": 1e3 * max(times),
                "max_rounds": max(rounds),
            }
            rows.append(row)
            st = ", ".join(f"{k} {v}" for k, v in sorted(statuses.items()))
            print(
                f"| {sname} | {name} | {safe}/{len(sits)} | {st} | {row['median_ms']:.1f} | "
                f"{row['max_ms']:.0f} | {row['max_rounds']} |",
                flush=True,
            )
    info = machine_info()
    print(f"\nMachine: {info}")
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            json.dump({"machine": info, "rows": rows}, fh, indent=2)


if __name__ == "__main__":
    main()
