"""Speed of the certificate: a 150-piece trajectory against 10 accelerating intruders and 5
polygon zones (issue 12's goal: at most 25 ms).

Usage::

    .venv/bin/python benchmarks/bench_certify.py [--repeat 51] [--seed 0] [--out FILE.json]

Three cases, each the median (and p90) of ``--repeat`` calls of ``verify(trajectory,
situation)`` (perf_counter, after one warm-up call):

* ``intruders``: the 150-piece trajectory against the 10 accelerating intruders alone;
* ``avoiding``: the same plus 5 hexagonal zones that the path passes at 0.5-3 km (the case of a
  plan that certifies: no window is inside a zone);
* ``crossing``: 5 zones placed across the path (an uncertified plan: the deepest-point search
  inside each polygon runs).

The trajectory is a weaving flight: 150 pieces of 2 s with a lateral acceleration
``0.5 sin(...)`` m/s² at 100 m/s. It prints a markdown table and the machine.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from typing import Any

import numpy as np

from ptcot_opt import Aircraft, Situation, Trajectory, Zone, verify
from ptcot_opt.comparison.machine import machine_info

H = 300.0


def _hexagon(centre: np.ndarray, rng: np.random.Generator) -> Zone:
    ang = np.linspace(0.0, 2.0 * np.pi, 6, endpoint=False) + rng.uniform(0, 1)
    rad = rng.uniform(500.0, 1500.0, 6)
    return Zone.polygon(centre + np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1))


def cases(seed: int = 0) -> dict[str, tuple[Trajectory, Situation]]:
    rng = np.random.default_rng(seed)
    own = Aircraft((0.0, 0.0), (100.0, 0.0), 500.0)
    n = 150
    t = np.linspace(0.0, H, n + 1)
    acc = np.stack([np.zeros(n), 0.5 * np.sin(np.linspace(0.0, 6.0, n))], axis=1)
    traj = Trajectory.from_controls((0.0, 0.0), (100.0, 0.0), t, acc)
    intruders = [
        Aircraft(
            (rng.uniform(5e3, 3e4), rng.uniform(-1.5e4, 1.5e4)),
            tuple(rng.uniform(-150, 150, 2)),
            500.0,
            tuple(rng.uniform(-2, 2, 2)),
        )
        for _ in range(10)
    ]
    path = traj.position(np.linspace(0.0, H, 5, endpoint=False) + 30.0)
    beside = [_hexagon(p + np.array([0.0, (3500.0 if k % 2 else -3500.0)]), rng)
              for k, p in enumerate(path)]  # fmt: skip
    across = [_hexagon(p, rng) for p in path]
    return {
        "intruders": (traj, Situation(own, intruders, horizon=H)),
        "avoiding": (traj, Situation(own, intruders, beside, horizon=H)),
        "crossing": (traj, Situation(own, intruders, across, horizon=H)),
    }


def _time(traj: Trajectory, sit: Situation, repeat: int) -> tuple[float, float, Any]:
    cert = verify(traj, sit)  # warm-up
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        cert = verify(traj, sit)
        ts.append(time.perf_counter() - t0)
    ts.sort()
    return statistics.median(ts), ts[int(0.9 * (len(ts) - 1))], cert


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=51)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", help="write the numbers as JSON")
    args = ap.parse_args(argv)
    rows = []
    out: dict[str, Any] = {"machine": machine_info(), "cases": {}}
    for name, (traj, sit) in cases(args.seed).items():
        med, p90, cert = _time(traj, sit, args.repeat)
        lost = sum(1 for h in cert.hazards if not h.ok)
        rows.append(f"| {name} | {len(sit.intruders)} | {len(sit.zones)} | {1e3 * med:.2f} | "
                    f"{1e3 * p90:.2f} | {lost} |")  # fmt: skip
        out["cases"][name] = {"median_s": med, "p90_s": p90, "hazards_lost": lost}
    print("| case | intruders | zones | median (ms) | p90 (ms) | hazards lost |")
    print("|---|---|---|---|---|---|")
    print("\n".join(rows))
    m = out["machine"]
    load = os.getloadavg()[0]
    out["load_average_1min"] = load
    print(f"\nmachine: {m.get('cpu', '?')}, {m.get('cores', '?')} cores, load average {load:.1f}")
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(out, fh, indent=1, default=str)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
