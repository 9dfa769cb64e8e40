"""Time of track + speed bands against the number of intruders (issue 16's budget).

Usage::

    .venv/bin/python benchmarks/bench_bands.py [--repeat 5] [--sizes 1 2 4 8 16] [--out FILE.json]

For each intruder count ``n`` and kind of traffic it builds one seeded situation (intruders
5-30 km away, 30-150 m/s, in every direction; ``accelerating``: each with a random 0.1-0.5
m/s² acceleration) and times ``bands(sit, "track")`` plus ``bands(sit, "speed")`` (best of
``--repeat`` runs, perf_counter: the best of them, the machine being shared;
the median is recorded too), instantaneous and, with ``--kinematic``, kinematic. The
marginal cost per intruder is the least-squares slope of the time against ``n`` (wall clock,
and the process's CPU time, which other jobs on a shared machine disturb less); the issue's
budget is 0.2 ms per constant-velocity intruder and 2 ms per accelerating one. It prints a
markdown table, the machine and its load (``os.getloadavg``), and writes JSON with ``--out``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import time
from typing import Any

import numpy as np

from ptcot_opt import Aircraft, Situation, bands
from ptcot_opt.comparison.machine import machine_info


def situation(n: int, accelerating: bool, seed: int = 7) -> Situation:
    rng = np.random.default_rng(seed + 1000 * n + (1 if accelerating else 0))
    own = Aircraft((0.0, 0.0), (100.0, 0.0), 500.0)
    intruders = []
    for _ in range(n):
        ang, dist = rng.uniform(-math.pi, math.pi), rng.uniform(5e3, 30e3)
        hd, sp = rng.uniform(-math.pi, math.pi), rng.uniform(30.0, 150.0)
        acc = (0.0, 0.0)
        if accelerating:
            a_ang, a_mag = rng.uniform(-math.pi, math.pi), rng.uniform(0.1, 0.5)
            acc = (a_mag * math.cos(a_ang), a_mag * math.sin(a_ang))
        intruders.append(
            Aircraft(
                (dist * math.cos(ang), dist * math.sin(ang)),
                (sp * math.cos(hd), sp * math.sin(hd)),
                500.0,
                acceleration=acc,
            )
        )
    return Situation(own, intruders, horizon=300.0)


def time_bands(sit: Situation, kinematic: bool, repeat: int) -> tuple[float, dict[str, Any]]:
    bands(sit, "track", kinematic=kinematic)  # warm up
    times = []
    cpu = []
    stats: dict[str, Any] = {}
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        tb = bands(sit, "track", kinematic=kinematic)
        sb = bands(sit, "speed", kinematic=kinematic)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        stats = {
            "track_evaluations": tb.stats["evaluations"],
            "speed_evaluations": sb.stats["evaluations"],
            "track_bands": len(tb.conflict),
            "speed_bands": len(sb.conflict),
        }
    return min(times), {
        **stats,
        "median_ms": 1e3 * statistics.median(times),
        "cpu_ms": 1e3 * min(cpu),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 2, 4, 8, 16])
    ap.add_argument("--kinematic", action="store_true", help="also time the kinematic bands")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    load_before = os.getloadavg()
    rows = []
    modes = [False, True] if args.kinematic else [False]
    for kinematic in modes:
        for accelerating in (False, True):
            for n in args.sizes:
                sit = situation(n, accelerating)
                t, stats = time_bands(sit, kinematic, args.repeat)
                rows.append(
                    {
                        "kinematic": kinematic,
                        "traffic": "accelerating" if accelerating else "constant-velocity",
                        "n": n,
                        "ms": 1e3 * t,
                        **stats,
                    }
                )
    load_after = os.getloadavg()
    print("| bands | traffic | n | track + speed (ms) | CPU (ms) | evaluations (track / speed) |")
    print("|---|---|---:|---:|---:|---:|")
    for r in rows:
        mode = "kinematic" if r["kinematic"] else "instantaneous"
        print(
            f"| {mode} | {r['traffic']} | {r['n']} | {r['ms']:.2f} | {r['cpu_ms']:.2f} | "
            f"{r['track_evaluations']} / {r['speed_evaluations']} |"
        )
    slopes = {}
    print("\n| bands | traffic | ms per intruder (wall / CPU) | fixed ms (wall / CPU) | budget |")
    print("|---|---|---:|---:|---:|")
    for kinematic in modes:
        for traffic, budget in (("constant-velocity", 0.2), ("accelerating", 2.0)):
            sel = [r for r in rows if r["traffic"] == traffic and r["kinematic"] == kinematic]
            n = np.array([r["n"] for r in sel], dtype=float)
            fit = {}
            for key in ("ms", "cpu_ms"):
                y = np.array([r[key] for r in sel])
                fit[key] = np.polyfit(n, y, 1) if n.size > 1 else (math.nan, y[0])
            mode = "kinematic" if kinematic else "instantaneous"
            slopes[f"{mode}/{traffic}"] = {
                "per_intruder_ms": fit["ms"][0],
                "fixed_ms": fit["ms"][1],
                "per_intruder_cpu_ms": fit["cpu_ms"][0],
                "fixed_cpu_ms": fit["cpu_ms"][1],
            }
            print(
                f"| {mode} | {traffic} | {fit['ms'][0]:.3f} / {fit['cpu_ms'][0]:.3f} | "
                f"{fit['ms'][1]:.2f} / {fit['cpu_ms'][1]:.2f} | {budget:g} ms |"
            )
    info = {**machine_info(), "loadavg_before": load_before, "loadavg_after": load_after}
    print(f"\nmachine: {info['cpu']}, {info['cores']} cores, numpy {info['numpy']}; "
          f"load average (1, 5, 15 min) before {load_before}, after {load_after}")  # fmt: skip
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            json.dump({"rows": rows, "slopes": slopes, "machine": info}, fh, indent=2)


if __name__ == "__main__":
    main()
