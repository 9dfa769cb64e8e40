"""Closed-loop simulation benchmarks (issue 14): super-N per method, and the loop's overhead.

Usage::

    .venv/bin/python benchmarks/bench_sim.py super --n 8 [--methods M ...] [--out DIR]
    .venv/bin/python benchmarks/bench_sim.py overhead [--n 200] [--density 100] [--duration 120]

``super`` flies ``super-N`` (N aircraft on a 50 km circle bound for the antipode) with each
method in turn (default: every registered method, and ``none``), with the default settings of
``ptcot simulate`` (cd_dt 1 s, look-ahead 300 s, state prediction, cooperation all, until
every aircraft has arrived, at most 3600 s), and prints one table row per method: LoS,
conflicts, IPR, arrivals, plans (flown), planner statuses, compute and wall time, with the
load average before and after the run. With ``--out`` each method's record is written to
``DIR/<method>.json`` as it finishes and a rerun skips the methods already there.

``overhead`` flies ``random-airspace`` with method ``none`` (no planner: the loop's detection,
checks and flying only) and reports the loop's wall time per aircraft per cycle (the goal is
at most 1 ms at 200 aircraft).

The density sweep is ``ptcot bench --suite sim`` (see ``benchmarks/README.md``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import sys
import time
from pathlib import Path
from typing import Any

from ptcot_opt import available_methods
from ptcot_opt.sim import random_airspace, simulate, super_ring
from ptcot_opt.sim.io import write_json_atomic
from ptcot_opt.sim.metrics import evaluate


def _cpu() -> float:
    """CPU seconds of this process and its waited children (the solvers' forked workers)."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    ch = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + ch.ru_utime + ch.ru_stime


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _log_plans() -> None:
    """Print every ``avoid()`` call of the loop to stderr as it returns (``--log``)."""
    import ptcot_opt.sim.loop as loop

    inner = loop.avoid

    def logged(situation: Any, method: str, **options: Any) -> Any:
        t0 = time.perf_counter()
        plan = inner(situation, method, **options)
        print(
            f"  {situation.name}: {len(situation.intruders)} intruders, {plan.status} in "
            f"{time.perf_counter() - t0:.2f} s",
            file=sys.stderr,
            flush=True,
        )
        return plan

    loop.avoid = logged  # type: ignore[assignment]


def _super_one(
    n: int,
    method: str,
    cd_dt: float,
    duration: float | None,
    progress: bool,
    predict: str = "state",
    cooperation: str = "all",
    warm_replan: bool = True,
    resofach: float | None = None,
    replan_dt: float = 0.0,
) -> dict[str, Any]:
    load0 = _load()
    c0 = _cpu()
    t0 = time.perf_counter()
    res = simulate(
        super_ring(n),
        method,
        cd_dt=cd_dt,
        duration=duration,
        progress=progress,
        predict=predict,
        cooperation=cooperation,
        warm_replan=warm_replan,
        resofach=resofach,
        replan_dt=replan_dt,
    )
    m = evaluate(res)
    total = time.perf_counter() - t0
    cpu = _cpu() - c0
    s = m.summary(res)
    return {
        "scenario": f"super-{n}",
        "method": method,
        "predict": predict,
        "cooperation": cooperation,
        "warm_replan": warm_replan,
        "resofach": res.settings["resofach_used"][method],
        "replan_dt": replan_dt,
        "los": m.los,
        "conflicts": m.conflicts,
        "ipr": m.ipr,
        "severity": m.severity,
        "arrived": m.arrived,
        "n_aircraft": n,
        "duration": res.duration,
        "plans": m.plans,
        "flown_plans": m.flown_plans,
        "statuses": m.statuses,
        "compute_s": m.compute_s,
        "wall_s": m.wall_s,
        "total_s": total,
        "cpu_s": cpu,
        "extra_path_m": m.extra_path_m,
        "delay_s": m.delay_s,
        "loop_ms_per_aircraft_cycle": s["loop_ms_per_aircraft_cycle"],
        "load_before": load0,
        "load_after": _load(),
    }


def _row(r: dict[str, Any]) -> str:
    st = ", ".join(f"{k} {v}" for k, v in r["statuses"].items()) or "-"
    ipr = "-" if r["ipr"] is None else f"{r['ipr']:.2f}"
    return (
        f"| {r['method']} | {r['los']} | {r['conflicts']} | {ipr} | {r['severity']:.3f} | "
        f"{r['arrived']}/{r['n_aircraft']} | {r['duration']:.0f} | {r['plans']} "
        f"({r['flown_plans']}) | {st} | {r['compute_s']:.1f} | {r['wall_s']:.1f} | "
        f"{r.get('cpu_s', float('nan')):.0f} | "
        f"{r['load_before']} / {r['load_after']} |"
    )


def cmd_super(args: argparse.Namespace) -> None:
    methods = args.methods or ["none", *available_methods()]
    out = Path(args.out) if args.out else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    print(f"# {platform.uname().system} {platform.uname().release}, nproc {os.cpu_count()}")
    print(
        "| method | LoS | conflicts | IPR | severity | arrived | sim s | plans (flown) | "
        "statuses | compute s | wall s | CPU s | load before / after |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for method in methods:
        tag = (
            (
                ""
                if (args.predict, args.cooperation) == ("state", "all")
                else (f"-{args.predict}-{args.cooperation}")
            )
            + ("-cold" if args.cold_replan else "")
            + (f"-rfach{args.resofach:g}" if args.resofach is not None else "")
            + (f"-hold{args.replan_dt:g}" if args.replan_dt else "")
        )
        path = None if out is None else out / f"super-{args.n}-{method}{tag}.json"
        if path is not None and path.exists():
            rec = json.loads(path.read_text())
        else:
            rec = _super_one(
                args.n,
                method,
                args.cd_dt,
                args.duration,
                args.progress,
                args.predict,
                args.cooperation,
                not args.cold_replan,
                args.resofach,
                args.replan_dt,
            )
            if path is not None:
                write_json_atomic(path, rec)
        print(_row(rec), flush=True)


def cmd_overhead(args: argparse.Namespace) -> None:
    sc = random_airspace(args.n, args.density, seed=args.seed)
    load0 = _load()
    res = simulate(sc, "none", duration=args.duration, cd_dt=args.cd_dt)
    load1 = _load()
    per = res.extra["aircraft_cycles"]
    loop_s = res.wall_s - res.compute_s
    m = evaluate(res)
    print(
        f"random-airspace n={args.n} density={args.density:g} seed={args.seed}: "
        f"{res.cycles} cycles, {per} aircraft-cycles, loop {loop_s:.2f} s, "
        f"{1e3 * loop_s / per:.3f} ms per aircraft per cycle; {m.conflicts} conflicts, "
        f"{m.los} LoS; load {load0} -> {load1}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("super", help="super-N per method")
    s.add_argument("--n", type=int, default=8)
    s.add_argument("--methods", nargs="+")
    s.add_argument("--cd-dt", type=float, default=1.0)
    s.add_argument("--duration", type=float, default=None, help="default: until all arrived")
    s.add_argument("--predict", choices=("state", "intent"), default="state")
    s.add_argument("--cooperation", choices=("all", "priority"), default="all")
    s.add_argument("--cold-replan", action="store_true", help="the full search at every replan")
    s.add_argument("--resofach", type=float, default=None, help="RFACH (default: the method's own)")
    s.add_argument(
        "--replan-dt", type=float, default=0.0, help="seconds a flown plan is held (replan_dt)"
    )
    s.add_argument("--progress", action="store_true", help="a progress bar on stderr")
    s.add_argument("--log", action="store_true", help="every plan on stderr")
    s.add_argument("--out")
    s.set_defaults(func=cmd_super)
    o = sub.add_parser("overhead", help="the loop's overhead with method none")
    o.add_argument("--n", type=int, default=200)
    o.add_argument("--density", type=float, default=100.0)
    o.add_argument("--duration", type=float, default=120.0)
    o.add_argument("--cd-dt", type=float, default=1.0)
    o.add_argument("--seed", type=int, default=0)
    o.set_defaults(func=cmd_overhead)
    args = ap.parse_args()
    if getattr(args, "log", False):
        _log_plans()
    args.func(args)


if __name__ == "__main__":
    main()
