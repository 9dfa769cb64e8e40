"""``ptcot bluesky``: fly a scenario in BlueSky (headless, in this process) with its OFF or MVP
resolution or with ptcot's planners as the plugin's ``RESO PTCOT``.

The scenario is a BlueSky ``.scn`` file, ``--super N`` (BlueSky's own ``SYN SUPER N``) or
``--syn "GEOMETRY ARGS"`` (BlueSky's other conflict-making geometries). Every run turns
BlueSky's state-based detection on (``--reso OFF`` included), so conflicts and losses of
separation are counted the same way. Writes ``DIR/summary.json`` (BlueSky's counters as unique
unordered pairs, the minimum separation, the mean extra path, the wall time), ``tracks.csv``
(every aircraft every ``--log-dt`` seconds), ``events.csv`` (the plugin's plans) and
``bluesky.log`` (BlueSky's console).

``--export-scn FILE`` writes the scenario as ``.scn`` text: ``--suite NAME`` (a ptcot suite or
TOML file; ``random-multi`` is drawn at BlueSky's scale) or the ``--super``/``--syn`` commands.
Without ``--out`` nothing is flown. Exit status 0; 2 on bad input or when BlueSky is not
installed (one line).
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path
from typing import Any

from ..exceptions import ScenarioError
from ._common import check_int, check_number, check_out_dir, check_out_file

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "bluesky",
        help="fly a scenario in BlueSky with OFF, MVP or ptcot's resolution (RESO PTCOT)",
        description="Run BlueSky 1.1.1 headless in this process on a .scn file, SYN SUPER N or "
        "another SYN geometry, with BlueSky's state-based detection on and the resolution "
        "OFF, MVP or PTCOT (ptcot's planners as a BlueSky plugin); or write a ptcot suite as "
        "a .scn file (--export-scn).",
    )
    p.add_argument("scenario", nargs="?", default=None, help="a BlueSky .scn file")
    p.add_argument(
        "--super", type=int, default=None, metavar="N",
        help="BlueSky's SYN SUPER N: N aircraft on a circle flying to its centre",
    )  # fmt: skip
    p.add_argument(
        "--syn", default=None, metavar="'GEOMETRY ARGS'",
        help="another BlueSky SYN geometry: SIMPLE, 'MATRIX N', WALL, 'TAKEOVER N ANGLE "
        "SPDDIFF' (SIMPLE, MATRIX and WALL are written as CRE commands: BlueSky 1.1.1's own "
        "fail with current numpy)",
    )  # fmt: skip
    p.add_argument(
        "--suite", default=None, metavar="NAME",
        help="with --export-scn: a ptcot suite (random-multi, thesis, super-N, zones' traffic) "
        "or a TOML file to write as .scn",
    )  # fmt: skip
    p.add_argument("--n", type=int, default=10, help="random-multi: situations (default 10)")
    p.add_argument("--seed", type=int, default=0, help="random-multi: seed (default 0)")
    p.add_argument(
        "--reso", type=str.upper, choices=("OFF", "MVP", "PTCOT"), default="PTCOT",
        help="BlueSky's resolution (default PTCOT)",
    )  # fmt: skip
    p.add_argument(
        "--method", default="nlp-path", help="ptcot method of RESO PTCOT (default nlp-path)"
    )
    p.add_argument(
        "--option", action="append", default=[], metavar="KEY=VALUE",
        help="an option of the method (repeatable), as PTCOT OPTION",
    )  # fmt: skip
    p.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE",
        help="a plugin setting (repeatable), as PTCOT SET: margin, stray, lead, retry, hold, "
        "intent, horizon, prediction, accel, warm, anchor, fallback (methods joined by +, NONE "
        "or AUTO), share (0-1, OFF or AUTO), overspeed (cap, hold or recover), inflate (0-10)",
    )  # fmt: skip
    p.add_argument(
        "--cd", type=str.upper, choices=("STATEBASED", "PTCOT"), default="STATEBASED",
        help="BlueSky's detection: its state-based one (default) or CDMETHOD PTCOT (exact, "
        "with accelerations)",
    )  # fmt: skip
    p.add_argument(
        "--duration", type=float, default=1800.0, metavar="S",
        help="simulated seconds (default 1800)",
    )  # fmt: skip
    p.add_argument(
        "--log-dt", type=float, default=1.0, metavar="S", help="track logging interval (s)"
    )
    p.add_argument(
        "--wall-limit", type=float, default=None, metavar="S",
        help="stop the simulation after S seconds of wall clock, with its outputs (summary "
        "'stopped': 'wall limit', 'duration_s': the simulated time reached); no plan is "
        "started after it",
    )  # fmt: skip
    p.add_argument(
        "--export-scn", type=Path, default=None, metavar="FILE",
        help="write the scenario (or --suite) as a BlueSky .scn file",
    )  # fmt: skip
    p.add_argument(
        "--workdir", type=Path, default=None, metavar="DIR",
        help="BlueSky's working directory (default $PTCOT_BLUESKY_WORKDIR, else "
        "~/.cache/ptcot_opt/bluesky-<version>)",
    )  # fmt: skip
    p.add_argument("--out", type=Path, default=None, metavar="DIR", help="results directory")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    return p


def _pairs(items: list[str], option: str) -> dict[str, str]:
    """``KEY=VALUE`` items as text, keys lower-cased (the plugin's SET and OPTION read them
    as BlueSky would pass them)."""
    out: dict[str, str] = {}
    for item in items:
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise ScenarioError(f"{option}: expected KEY=VALUE, got {item!r}")
        out[key.strip().lower()] = value.strip()
    return out


def run(args: argparse.Namespace) -> int:
    from ..peers.resolver import parse_value
    from ..peers.runner import Scenario
    from ..peers.scn import suite_scn

    given = [x for x in (args.scenario, args.super, args.syn, args.suite) if x is not None]
    if len(given) > 1:
        raise ScenarioError("scenario: give one of SCENARIO.scn, --super, --syn or --suite")
    if not given:
        raise ScenarioError("scenario: give SCENARIO.scn, --super N or --syn GEOMETRY")
    if args.suite is not None and args.export_scn is None:
        raise ScenarioError("--suite: only with --export-scn (then fly the written file)")
    if args.out is None and args.export_scn is None:
        raise ScenarioError("--out: give a results directory (or only --export-scn)")
    check_number(args.duration, "--duration")
    check_number(args.log_dt, "--log-dt")
    if args.wall_limit is not None:
        check_number(args.wall_limit, "--wall-limit")
    check_out_dir(args.out)
    options = {k: parse_value(v) for k, v in _pairs(args.option, "--option").items()}
    settings = _pairs(args.set, "--set")
    if args.super is not None:
        scenario = Scenario.syn("SUPER", check_int(args.super, "--super", 2, 500))
    elif args.syn is not None:
        words = shlex.split(args.syn)
        if not words:
            raise ScenarioError("--syn: empty geometry")
        scenario = Scenario.syn(words[0], *words[1:])
    elif args.scenario is not None:
        scenario = Scenario.file(args.scenario)
    else:
        text = suite_scn(args.suite, n=check_int(args.n, "--n", 1, 1000), seed=args.seed)
        scenario = None
    if args.export_scn is not None:
        path = args.export_scn
        if path.suffix.lower() != ".scn":
            raise ScenarioError(f"--export-scn: expected a .scn file name, got {str(path)!r}")
        check_out_file(path, "--export-scn")
        if scenario is not None:
            text = scenario.scn_text()
        path.write_text(text, encoding="utf-8")
        print(f"wrote {path}")
        if scenario is None:
            scenario = Scenario.file(path)
    if args.out is None or scenario is None:
        return 0
    from ..peers.runner import run as fly

    def progress(t: float) -> None:
        print(f"  t = {t:.0f} s", file=sys.stderr, flush=True)

    result = fly(
        scenario,
        reso=args.reso,
        method=args.method,
        options=options,
        settings=settings,
        duration=args.duration,
        detection=args.cd,
        log_dt=args.log_dt,
        workdir=args.workdir,
        progress=None if args.quiet else progress,
        wall_limit=args.wall_limit,
    )
    result.write(args.out)
    s = result.summary
    brief = {k: s[k] for k in ("reso", "method", "conflicts", "los", "min_separation_m", "wall_s")}
    print(json.dumps(brief))
    return 0
