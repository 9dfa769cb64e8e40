"""``ptcot detect``: the exact PTCOT test on scenario files or the thesis's cases."""

from __future__ import annotations

import argparse
import json
from typing import Any

from .. import _validation as val
from ..reporting import conflict_table
from ..situation import Situation
from ._common import add_radius, check_number, encounters_from


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "detect",
        help="detect conflicts (exact PTCOT polynomial roots)",
        description="Print conflict intervals, roots and positions in the style "
        "of the thesis's Tables 3.3 and 5.2.",
    )
    p.add_argument("scenario", nargs="*", help="scenario file(s): TOML or .daa")
    p.add_argument(
        "--suite",
        help="'thesis' (Tables 5.1 and 5.5), 'thesis-all' (also 3.2, "
        "3.4), or a directory of TOML or .daa files",
    )
    add_radius(p)
    p.add_argument("--horizon", type=float, help="override the scenario horizon (s)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    return p


def _encounters(args: argparse.Namespace) -> list[Situation]:
    return encounters_from(
        args.scenario, args.suite, aliases={"thesis": "thesis-all"}, radius=args.radius
    )


def run(args: argparse.Namespace) -> int:
    if args.horizon is not None:
        check_number(args.horizon, "--horizon", at_most=val.MAX_HORIZON)
    encounters = _encounters(args)
    if args.horizon is not None:
        encounters = [e.replace(horizon=args.horizon) for e in encounters]
    conflicts = [e.conflict() for e in encounters]
    if args.json:
        print(
            json.dumps(
                [
                    {"encounter": e.name, **c.as_dict()}
                    for e, c in zip(encounters, conflicts, strict=True)
                ],
                indent=2,
            )
        )
        return 0
    groups: dict[str, list[int]] = {}
    for k, e in enumerate(encounters):
        groups.setdefault(e.name.split("-c")[0] if e.name.startswith("T") else "", []).append(k)
    blocks = []
    for key, idx in groups.items():
        title = f"Table {key[1:]} (thesis)" if key else "Scenarios"
        blocks.append(
            conflict_table(
                [encounters[k].name for k in idx], [conflicts[k] for k in idx], title=title
            )
        )
    print("\n\n".join(blocks))
    return 0
