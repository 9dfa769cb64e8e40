"""``ptcot plot DIR``: redraw the comparison figures from results saved by ``ptcot compare``.

Reads ``DIR/results.json`` and ``DIR/plans.json`` (the encounters and every plan's trajectory;
the certificates are recomputed exactly) and writes ``<case>_separation.png``,
``<case>_plane.png`` and ``deviation_ratio.png`` into ``DIR`` (or ``--out``). ``--case`` keeps
only some encounters; ``--table`` prints the tables again. Exit status 2 on a missing or
malformed directory.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..exceptions import ScenarioError
from ._common import check_int, check_out_dir

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "plot",
        help="redraw the figures of a saved comparison (ptcot compare --out DIR)",
        description="Redraw the comparison figures from DIR/results.json and DIR/plans.json.",
    )
    p.add_argument("directory", type=Path, help="a directory written by ptcot compare --out")
    p.add_argument("--out", type=Path, default=None, help="write the PNGs here (default: DIR)")
    p.add_argument("--case", nargs="+", default=None, help="only these encounters")
    p.add_argument("--table", action="store_true", help="print the tables too")
    p.add_argument(
        "--combined", action="store_true", help="also <case>.png: both panels in one figure"
    )
    p.add_argument("--dpi", type=int, default=110)
    return p


def run(args: argparse.Namespace) -> int:
    from ..comparison.figures import write_figures
    from ..comparison.harness import load_results

    check_int(args.dpi, "--dpi", 20, 600)
    check_out_dir(args.out)
    table = load_results(args.directory)
    if args.case:
        names = {e.name for e in table.encounters}
        unknown = [c for c in args.case if c not in names]
        if unknown:
            raise ScenarioError(
                f"case: no encounter {unknown[0]!r} in {args.directory}; "
                f"known: {', '.join(sorted(names))}"
            )
        table.encounters = [e for e in table.encounters if e.name in args.case]
    if args.table:
        from ..comparison.tables import format_comparison

        print(format_comparison(table))
    out = args.directory if args.out is None else args.out
    paths = write_figures(table, out, dpi=args.dpi, combined=args.combined)
    for p in paths:
        print(p)
    return 0
