"""nlp-path's plan time with and without prefetch (two fatrop solves at once), interleaved.

The plans are the same either way (tests/solvers/test_casadi_prefetch.py); only the wall time
differs. On a shared or throttled VM the time of one plan varies by ±30 % from minute to minute, so
each encounter is planned with prefetch on and off back to back (alternating which goes first),
``--repeat`` times, and the medians are over all of them.

    python benchmarks/bench_prefetch.py --suite single --n 50 --repeat 2
    python benchmarks/bench_prefetch.py --suite k5 --n 20 --repeat 1 --method nlp-path
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import numpy as np

from ptcot_opt import avoid
from ptcot_opt.comparison.machine import machine_info
from ptcot_opt.suites import random_multi, random_suite


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--suite", choices=("single", "k5"), default="single")
    ap.add_argument("--n", type=int, default=50)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--method", default="nlp-path")
    ap.add_argument("--out", help="write JSON here")
    args = ap.parse_args()
    if args.suite == "single":
        cases = list(random_suite(args.n, 4242))
    else:
        cases = list(random_multi(args.n, 0, intruders=(5, 5)))
    avoid(cases[0], args.method)  # build and cache
    times: dict[str, list[float]] = {"on": [], "off": []}
    same = 0
    for r in range(args.repeat):
        for k, case in enumerate(cases):
            order = ("on", "off") if (k + r) % 2 else ("off", "on")
            got = {}
            for mode in order:
                os.environ["PTCOT_PREFETCH"] = "1" if mode == "on" else "0"
                t0 = time.perf_counter()
                plan = avoid(case, args.method)
                times[mode].append(time.perf_counter() - t0)
                got[mode] = (plan.status, plan.objective)
            same += got["on"] == got["off"]
    os.environ.pop("PTCOT_PREFETCH", None)
    out = {
        "machine": machine_info(),
        "load_average": os.getloadavg(),
        "suite": args.suite,
        "n": len(cases),
        "repeat": args.repeat,
        "method": args.method,
        "same_plans": f"{same} of {len(cases) * args.repeat}",
    }
    for mode, ts in times.items():
        out[f"{mode}_median_ms"] = 1e3 * statistics.median(ts)
        out[f"{mode}_p90_ms"] = 1e3 * float(np.percentile(ts, 90))
    print(json.dumps(out, indent=1))
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
