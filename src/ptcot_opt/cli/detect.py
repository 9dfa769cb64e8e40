"""``ptcot detect``: the exact PTCOT test on scenario files or the thesis's cases."""

from __future__ import annotations

import argparse
import json
from typing import Any

from .. import _validation as val
from ..certify import verify
from ..reporting import conflict_table, hazard_table
from ..situation import Situation
from ._common import add_scenarios, check_number, encounters_from


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "detect",
        help="detect conflicts (exact PTCOT polynomial roots)",
        description="Print conflict intervals, roots and positions in the style "
        "of the thesis's Tables 3.3 and 5.2.",
    )
    add_scenarios(
        p,
        "'thesis' (every thesis table), 'thesis-all', 'super-N', 'random-multi', "
        "'zones', or a directory of TOML or .daa files",
    )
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
    singles = [e for e in encounters if e.single]
    multi = [e for e in encounters if not e.single]
    records = {e.name: verify(e.nominal(), e).hazards for e in multi}
    if args.json:
        out: list[dict[str, Any]] = []
        for e in encounters:
            if e.single:
                out.append({"encounter": e.name, **e.conflict().as_dict()})
            else:
                out.append(
                    {
                        "situation": e.name,
                        "conflict": any(r.violations for r in records[e.name]),
                        "horizon": e.horizon,
                        "hazards": [r.as_dict() for r in records[e.name]],
                    }
                )
        print(json.dumps(out, indent=2))
        return 0
    groups: dict[str, list[Situation]] = {}
    for e in singles:
        groups.setdefault(e.name.split("-c")[0] if e.name.startswith("T") else "", []).append(e)
    blocks = []
    for key, encs in groups.items():
        title = f"Table {key[1:]} (thesis)" if key else "Scenarios"
        blocks.append(
            conflict_table([e.name for e in encs], [e.conflict() for e in encs], title=title)
        )
    for e in multi:
        head = (
            f"{e.name}: {len(e.intruders)} intruders, {len(e.zones)} zones, "
            f"horizon {e.horizon:g} s (nominal flight, exact)"
        )
        blocks.append(hazard_table(records[e.name], title=head))
    print("\n\n".join(blocks))
    return 0
