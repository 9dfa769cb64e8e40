"""``ptcot bench``: benchmark suites.

``--suite detect`` is the detection benchmark (``comparison.detect_bench``), ``--suite speed``
the planners' speed benchmark (``comparison.speed_bench``: every method interleaved on the
thesis cases and random 1- and 5-intruder sets, as ratios to thesis-position). Planner campaigns
(``random``, ``random-acc``, ``thesis``, a TOML or ``.daa`` file or a directory of them) run
through ``comparison.campaign``: local processes (``--workers``) or a Dask cluster
(``--scheduler``). ``--suite sim`` is the closed-loop density sweep (methods × ``--densities``
× ``--seeds`` of random-airspace; it resumes from ``--out``). Every option is checked before
any work starts.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path
from typing import Any

from .. import _validation as val
from ..exceptions import BackendNotFound, ScenarioError
from ._common import (
    add_radius,
    add_replan,
    check_int,
    check_number,
    check_out_dir,
    check_replan,
    naming,
)

DETECT_DEFAULT_N = 2000
SPEED_DEFAULT_N = 30  # single-intruder encounters of the speed benchmark
SPEED_DEFAULT_N5 = 12  # five-intruder situations


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "bench",
        help="run a benchmark suite (detect, speed, random, situations, thesis, PATH)",
        description="Benchmarks: detection speed, or planners over encounter suites.",
    )
    p.add_argument(
        "--suite",
        required=True,
        help=(
            "detect | speed | random | random-acc | random-multi | random-multi-acc | thesis | "
            "thesis-all | super-N | zones | sim | PATH (a TOML or .daa file, or a directory)"
        ),
    )
    p.add_argument(
        "--n",
        type=int,
        default=None,
        help=f"aircraft (detect, >= 2, default {DETECT_DEFAULT_N}; sim, default 40) or "
        f"encounters (random, default 100; speed: single-intruder ones, default "
        f"{SPEED_DEFAULT_N}; files: the first N)",
    )
    p.add_argument(
        "--n5",
        type=int,
        default=SPEED_DEFAULT_N5,
        help=f"speed: five-intruder situations (default {SPEED_DEFAULT_N5})",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (>= 0)")
    p.add_argument("--repeat", type=int, default=5, help="timed repetitions (detect, >= 1)")
    p.add_argument(
        "--methods",
        nargs="+",
        default=None,
        help="planner names, or name:key=value,... with options (campaigns; default: all)",
    )
    p.add_argument("--workers", type=int, default=1, help="local worker processes (>= 1)")
    p.add_argument("--scheduler", default=None, help="Dask distributed scheduler address")
    add_radius(p)
    p.add_argument("--no-bluesky", action="store_true", help="skip the BlueSky comparison")
    sim = p.add_argument_group("sim suite")
    sim.add_argument(
        "--densities",
        type=float,
        nargs="+",
        default=None,
        help="aircraft per 10,000 NM² (default 25 50 100 200 400)",
    )
    sim.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="default 0 1 2")
    sim.add_argument(
        "--duration", type=float, default=900.0, help="simulated seconds per run (default 900)"
    )
    sim.add_argument("--cd-dt", type=float, default=1.0, help="detection period (s)")
    sim.add_argument("--lookahead", type=float, default=300.0, help="look-ahead (s)")
    add_replan(sim)
    p.add_argument("--out", type=Path, default=None, help="directory for summary.json etc.")
    return p


def _check(args: argparse.Namespace) -> None:
    """Every numeric option, before any work (and before any progress line)."""
    if args.n is not None:
        if args.suite == "detect":
            check_int(args.n, "--n", 2, val.MAX_DETECT_AIRCRAFT)
        elif args.suite == "sim":
            check_int(args.n, "--n", 1, val.MAX_AIRCRAFT)
        else:
            check_int(args.n, "--n", 1, val.MAX_CASES)
    check_int(args.seed, "--seed", 0)
    check_int(args.repeat, "--repeat", 1)
    check_int(args.workers, "--workers", 1)
    check_int(args.n5, "--n5", 1)
    if args.radius is not None:
        check_number(args.radius, "--radius", at_most=val.MAX_DISTANCE)
    if args.suite not in ("detect", "speed"):
        from ..comparison.campaign import parse_method

        for m in args.methods or ():
            if args.suite == "sim" and m.strip() == "none":
                continue
            with naming("--methods"):
                parse_method(m)  # an unknown method or option fails before any output
    if args.suite == "sim":
        for d in args.densities or ():
            check_number(d, "--densities", at_most=1e6)
        for sd in args.seeds:
            check_int(sd, "--seeds", 0)
        check_number(args.duration, "--duration", at_most=val.MAX_HORIZON)
        check_number(args.cd_dt, "--cd-dt", at_most=val.MAX_HORIZON)
        val.steps(
            args.duration,
            args.cd_dt,
            40 if args.n is None else args.n,
            dt_field="--cd-dt",
            duration_field="--duration",
        )
        check_number(args.lookahead, "--lookahead", at_most=val.MAX_HORIZON)
        check_replan(args)
        if args.out is None:
            raise ScenarioError("--out: the sim suite saves each run there as it finishes")
    check_out_dir(args.out)


def run(args: argparse.Namespace) -> int:
    _check(args)
    if args.suite == "detect":
        return _run_detect(args)
    if args.suite == "speed":
        return _run_speed(args)
    try:
        campaign = importlib.import_module("ptcot_opt.comparison.campaign")
    except ImportError as exc:  # pragma: no cover - until the campaign module lands
        raise BackendNotFound(f"suite: planner campaigns are not available ({exc})") from None
    return int(campaign.run_cli(args))


def _run_detect(args: argparse.Namespace) -> int:
    from ..comparison.detect_bench import format_detect_benchmark, run_detect_benchmark

    def say(msg: str) -> None:
        print(f"... {msg}", file=sys.stderr, flush=True)

    rec = run_detect_benchmark(
        n=DETECT_DEFAULT_N if args.n is None else args.n,
        seed=args.seed,
        repeat=args.repeat,
        with_bluesky=not args.no_bluesky,
        progress=say,
    )
    print(format_detect_benchmark(rec))
    _write_summary(args.out, rec)
    return 0


def _write_summary(out: Path | None, rec: Any) -> None:
    """``summary.json`` of a benchmark into ``out`` (checked before the run), if given."""
    if out is None:
        return
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(rec, indent=1) + "\n")
    print(f"wrote {out / 'summary.json'}")


def _run_speed(args: argparse.Namespace) -> int:
    from ..comparison.campaign import progress_bar
    from ..comparison.speed_bench import format_speed_benchmark, run_speed_benchmark
    from ..planning import available_methods

    known = available_methods()
    for m in args.methods or ():
        if m not in known:
            raise BackendNotFound(
                f"--methods: unknown method {m!r} for the speed suite (plain names, no "
                f"options); available: {', '.join(known)}"
            )

    def say(msg: str) -> None:
        print(f"... {msg}", file=sys.stderr, flush=True)

    rec = run_speed_benchmark(
        args.methods,
        n1=SPEED_DEFAULT_N if args.n is None else args.n,
        n5=args.n5,
        seed=args.seed,
        progress=say,
        bar=lambda total: progress_bar(total, sys.stderr.isatty()),
    )
    print(format_speed_benchmark(rec))
    _write_summary(args.out, rec)
    return 0
