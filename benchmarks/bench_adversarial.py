"""Adversarial situations against every method (issue 29): no traceback, no hang, no false
safe, and the time limit kept.

Usage::

    .venv/bin/python benchmarks/bench_adversarial.py [--limits 0.3 2] [--methods ...]

Situations: many intruders, star-shaped and comb-shaped zones, a 400-vertex polygon, a 10⁹ s
horizon, coordinates at ±10⁹ m, 1 cm and 50 km radii, a start already within separation,
head-on and overtaking geometries, accelerating traffic. Each is planned by every method at
each ``--limits`` value, in a fresh order of methods per situation, and checked:

* the call returns (any exception is a failure: ``avoid`` must turn a planner's failure into
  a status);
* its wall time is within ``time_limit + max(1 s, 50 %)``;
* a plan called safe is checked independently by dense sampling
  (:func:`ptcot_opt.comparison.metrics.sampled_clearance`: every 0.05 s, or the sample cap's
  step on a long horizon, and every breakpoint, refined) against every hazard's clearance,
  which must not be below ``-1e-6`` of the clearance scale.

Prints a table and the counts; exit status 1 on any failure.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import Any

import numpy as np

from ptcot_opt import (
    Aircraft,
    Encounter,
    Situation,
    Traffic,
    Trajectory,
    Zone,
    available_methods,
    avoid,
)
from ptcot_opt.comparison.machine import machine_info
from ptcot_opt.comparison.metrics import CROSSCHECK_RTOL, clearance_scale, sampled_clearance
from ptcot_opt.suites import random_multi


def _star(n: int, c: tuple[float, float], r: float, name: str = "star") -> Zone:
    pts = []
    for k in range(n):
        a, rr = 2 * math.pi * k / n, (r if k % 2 == 0 else 0.45 * r)
        pts.append((c[0] + rr * math.cos(a), c[1] + rr * math.sin(a)))
    return Zone.polygon(pts, name=name)


def _comb(x0: float, y0: float, teeth: int = 8) -> Zone:
    w = 600.0
    pts = [(x0, y0)]
    for k in range(teeth):
        pts += [(x0 + (2 * k + 1) * w, y0), (x0 + (2 * k + 1) * w, y0 + 4000),
                (x0 + (2 * k + 2) * w, y0 + 4000), (x0 + (2 * k + 2) * w, y0)]  # fmt: skip
    pts += [(x0 + (2 * teeth + 1) * w, y0), (x0 + (2 * teeth + 1) * w, y0 - 800), (x0, y0 - 800)]
    return Zone.polygon(pts, name="comb")


def situations() -> dict[str, Situation]:
    own = Aircraft((0, 0), (100, 0), 500, name="own")
    ring = [(15000 + 5000 * math.cos(2 * math.pi * k / 400),
             2000 + 5000 * math.sin(2 * math.pi * k / 400)) for k in range(400)]  # fmt: skip
    plan = Trajectory.from_controls((20000, 3000), (-100, 0), np.array([0, 50, 120]),
                                    np.array([[0, -1.0], [0, 1.0]]))  # fmt: skip
    return {
        "12 intruders": random_multi(1, 3, intruders=(12, 12))[0],
        "5 accelerating": random_multi(1, 4, intruders=(5, 5), accelerating=True)[0],
        "star zone": Situation(own, [Aircraft((15000, -15000), (0, 100), 500)],
                               [_star(40, (16000, 600), 4000)], horizon=300),
        "comb": Situation(own, [Aircraft((20000, 20000), (0, -100), 500)], [_comb(8000, 800)],
                          horizon=300),
        "400-gon": Situation(own, [Aircraft((10000, -10000), (0, 100), 1000)],
                             [Zone.polygon(ring)], horizon=300),
        "zones comb+star": Situation(own, [], [_comb(8000, 800), _star(24, (16000, -5000), 3000)],
                                     horizon=300),
        "1e9 horizon": Encounter(Aircraft((-1e9, 0), (100, 0), 1000, name="own"),
                                 Aircraft((1e9, 0), (-100, 0), 1000, name="T"), horizon=1e9),
        "far head-on": Encounter(Aircraft((-1e9, 0), (100, 0), 1000, name="own"),
                                 Aircraft((-1e9 + 60000, 0), (-100, 0), 1000), horizon=600),
        "1 cm radii": Encounter(Aircraft((0, 0), (30, 0), 0.01),
                                Aircraft((300, -300), (0, 30), 0.01), horizon=30),
        "50 km radii": Encounter(Aircraft((0, 0), (200, 0), 5e4),
                                 Aircraft((6e5, 0), (-200, 0), 5e4), horizon=3000),
        "lost at start": Encounter(own, Aircraft((600, 0), (-100, 0), 500), horizon=100),
        "overtaking": Encounter(Aircraft((0, 0), (150, 0), 500), Aircraft((3000, 0), (60, 0), 500),
                                horizon=300),
        "traffic plan": Situation(own, [Traffic(plan, 500, name="P")], [], horizon=300),
    }  # fmt: skip


def false_safe(sit: Situation, traj: Trajectory) -> bool:
    """True if dense sampling finds ``traj`` closer than separation to some hazard by more than
    ``CROSSCHECK_RTOL`` of the clearance scale: the cross-check of
    :func:`ptcot_opt.comparison.metrics.sampled_clearance` (its grid of 0.05 s, or the coarsest
    step its sample cap allows on a long horizon, plus every breakpoint, refined)."""
    dt = max(0.05, sit.horizon / 200_000)
    best, _, _ = sampled_clearance(sit, traj, dt)
    return best < -CROSSCHECK_RTOL * clearance_scale(sit)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--limits", type=float, nargs="+", default=[0.3, 2.0])
    ap.add_argument("--methods", nargs="+", default=None)
    args = ap.parse_args()
    methods = args.methods or available_methods()
    sits = situations()
    rows: list[dict[str, Any]] = []
    for limit in args.limits:
        for k, (name, sit) in enumerate(sits.items()):
            order = methods[k % len(methods) :] + methods[: k % len(methods)]
            for m in order:
                t0 = time.perf_counter()
                try:
                    plan = avoid(sit, m, time_limit=limit)
                    err = ""
                except Exception as exc:  # a traceback the user would see
                    plan, err = None, f"{type(exc).__name__}: {exc}"
                wall = time.perf_counter() - t0
                over = wall > limit + max(1.0, 0.5 * limit)
                unsafe = plan is not None and plan.safe and false_safe(sit, plan.trajectory)
                rows.append({"limit": limit, "situation": name, "method": m, "wall": wall,
                             "status": plan.status.value if plan else "EXCEPTION",
                             "over": over, "false_safe": unsafe, "error": err})  # fmt: skip
                flag = " OVER" if over else ""
                flag += " FALSE-SAFE" if unsafe else ""
                flag += f" {err}" if err else ""
                print(f"{limit:4g} s  {name:16s} {m:24s} {wall:6.2f} s  {rows[-1]['status']}{flag}",
                      flush=True)  # fmt: skip
    n = len(rows)
    exc = sum(r["status"] == "EXCEPTION" for r in rows)
    over = sum(r["over"] for r in rows)
    fs = sum(r["false_safe"] for r in rows)
    safe = sum(
        r["status"] in ("optimal", "locally-optimal", "feasible", "no-conflict") for r in rows
    )
    m = machine_info()
    print(f"\n{n} plans ({len(sits)} situations x {len(methods)} methods x {len(args.limits)} "
          f"limits): {safe} safe, {fs} false safe, {exc} exceptions, {over} over the time "
          f"allowance; {m.get('cpu')} ({m.get('cores')} cores)")  # fmt: skip
    return 1 if (exc or over or fs) else 0


if __name__ == "__main__":
    sys.exit(main())
