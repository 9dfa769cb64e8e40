"""The ``ptcot`` command line: thin subcommands over the library.

``ptcot detect | avoid | compare | bench | plot``. Each subcommand module defines ``add_parser``
and ``run``; computing happens in the library. Bad input exits with status 2 and one clear line
on stderr.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from ..exceptions import PtcotError

__all__ = ["main"]

SUBCOMMANDS = ("detect", "avoid", "compare", "bench", "plot")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ptcot",
        description="Exact PTCOT conflict detection and certified UAV avoidance.",
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"ptcot_opt {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.endswith(f"cli.{name}"):
                continue  # subcommand not built yet
            raise
        p = module.add_parser(sub)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except PtcotError as exc:
        print(f"ptcot {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # pragma: no cover - e.g. piped into head
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
