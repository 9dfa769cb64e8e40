"""``ptcot bench``: benchmark suites.

``--suite detect`` is the detection benchmark (``comparison.detect_bench``). Planner campaigns
(``random``, ``random-acc``, ``thesis``, a TOML or ``.daa`` file or a directory of them) run
through ``comparison.campaign``: local processes (``--workers``) or a Dask cluster
(``--scheduler``).
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path
from typing import Any

from ..exceptions import BackendNotFound


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "bench",
        help="run a benchmark suite (detect, random, thesis, PATH)",
        description="Benchmarks: detection speed, or planners over encounter suites.",
    )
    p.add_argument(
        "--suite",
        required=True,
        help="detect | random | random-acc | thesis | PATH (a TOML or .daa file, or a directory)",
    )
    p.add_argument(
        "--n",
        type=int,
        default=None,
        help="aircraft (detect, default 2000) or encounters (random, default 100)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--repeat", type=int, default=5, help="timed repetitions (detect)")
    p.add_argument(
        "--methods",
        nargs="+",
        default=None,
        help="planner names, or name:key=value,... with options (campaigns; default: all)",
    )
    p.add_argument("--workers", type=int, default=1, help="local worker processes")
    p.add_argument("--scheduler", default=None, help="Dask distributed scheduler address")
    p.add_argument(
        "--radius",
        type=float,
        default=None,
        help="protective radius (m) for .daa encounters, which carry none",
    )
    p.add_argument("--no-bluesky", action="store_true", help="skip the BlueSky comparison")
    p.add_argument("--out", type=Path, default=None, help="directory for summary.json etc.")
    return p


def run(args: argparse.Namespace) -> int:
    if args.suite == "detect":
        return _run_detect(args)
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
        n=args.n or 2000,
        seed=args.seed,
        repeat=max(1, args.repeat),
        with_bluesky=not args.no_bluesky,
        progress=say,
    )
    print(format_detect_benchmark(rec))
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "summary.json").write_text(json.dumps(rec, indent=2) + "\n")
        print(f"wrote {args.out / 'summary.json'}")
    return 0
