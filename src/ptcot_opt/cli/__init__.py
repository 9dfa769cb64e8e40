"""The ``ptcot`` command line: thin subcommands over the library.

``ptcot detect | avoid | compare | bench | plot | bands | simulate | bluesky``. Each subcommand
module defines ``add_parser`` and ``run``; computing happens in the library.

Exit statuses: 0 on success; 2 on bad input (an unknown option, method or suite, a bad number,
an unreadable or malformed file), with one line on stderr naming the option or field and no
traceback; 1 when a subcommand reports a failed result (see each subcommand) or on an internal
failure (a bug: one line naming the exception; set ``PTCOT_DEBUG=1`` for the traceback).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from typing import NoReturn

from ..exceptions import PtcotError

__all__ = ["main"]

SUBCOMMANDS = ("detect", "avoid", "compare", "bench", "plot", "bands", "simulate", "bluesky")


class _Parser(argparse.ArgumentParser):
    """An argparse parser whose usage errors are one line on stderr and exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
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
    """Run ``ptcot`` with ``argv`` (default ``sys.argv[1:]``); return the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # usage errors (status 2), --help and --version (status 0)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    prog = f"ptcot {args.command}"
    try:
        return int(args._run(args) or 0)
    except PtcotError as exc:
        print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # pragma: no cover - e.g. piped into head
        return 0
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug, not bad input: one line, status 1
        if os.environ.get("PTCOT_DEBUG"):
            raise
        what = "out of memory" if isinstance(exc, MemoryError) else type(exc).__name__
        detail = str(exc).strip()
        print(
            f"{prog}: internal error: {what}{': ' + _one_line(exc) if detail else ''} "
            "(please report it; PTCOT_DEBUG=1 shows the traceback)",
            file=sys.stderr,
        )
        return 1


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
