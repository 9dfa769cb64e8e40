"""Helpers shared by the subcommands: the scenario arguments and option checks.

Every check raises :class:`~ptcot_opt.exceptions.ScenarioError` naming the option as the user
typed it (``--sample-dt: ...``), which :func:`ptcot_opt.cli.main` prints as one line with exit
status 2.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from .. import _validation as val
from ..exceptions import PtcotError, ScenarioError
from ..scenarios import load_suite
from ..situation import Situation

__all__ = [
    "add_radius",
    "add_scenarios",
    "check_int",
    "check_number",
    "check_out_dir",
    "check_out_file",
    "encounters_from",
    "naming",
]


def add_scenarios(p: argparse.ArgumentParser, suites: str) -> None:
    """The scenario files (positional), ``--suite`` (``suites`` says which) and ``--radius``:
    what :func:`encounters_from` reads."""
    p.add_argument("scenario", nargs="*", help="scenario file(s): TOML or .daa")
    p.add_argument("--suite", help=suites)
    add_radius(p)


def add_radius(p: argparse.ArgumentParser) -> None:
    """The ``--radius`` option: the protective radius of ``.daa`` files' aircraft."""
    p.add_argument(
        "--radius",
        type=float,
        default=None,
        metavar="M",
        help="protective radius (m) of every aircraft of a .daa file, which carries none "
        "(ignored for TOML files)",
    )


def add_replan(p: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """``--predict``, ``--cooperation``, ``--cold-replan``, ``--resofach``, ``--replan-dt``,
    ``--fallback`` and ``--rounds``: how the closed loop replans (``ptcot simulate`` and ``ptcot
    bench --suite sim``)."""
    p.add_argument("--predict", choices=("state", "intent"), default="state")
    p.add_argument(
        "--cooperation",
        choices=("auto", "all", "priority"),
        default="auto",
        help="who gives way: all, priority (the lower index keeps its path) or auto (each "
        "method's default: priority for nlp-heading, nlp-path and scp-path, all for the others)",
    )
    p.add_argument(
        "--cold-replan",
        action="store_true",
        help="replan with the method's full search every time (default: a replan of an "
        "aircraft flying a plan starts from that plan, for nlp-heading, nlp-path, scp-path)",
    )
    p.add_argument(
        "--resofach",
        type=float,
        default=None,
        metavar="F",
        help="BlueSky's RFACH: plan with a margin of (RFACH - 1) x the separation, check "
        "without it (default: 1.1 for nlp-heading, nlp-path and scp-path, 1 (no margin) for "
        "the others; BlueSky's configuration uses 1.05)",
    )
    p.add_argument(
        "--replan-dt",
        type=float,
        default=0.0,
        metavar="S",
        help="seconds a flown plan is held before the aircraft may replan (default 0)",
    )
    p.add_argument(
        "--fallback",
        default="none",
        metavar="METHODS",
        help="methods tried in turn, with their defaults, when an aircraft's method gives "
        "nothing to fly (joined by + or ,; AUTO: nlp-heading then mvp for nlp-path and "
        "scp-path, as the BlueSky plugin; default NONE)",
    )
    p.add_argument(
        "--rounds",
        type=int,
        default=0,
        metavar="K",
        help="check a plan against every aircraft its aircraft gives way to before flying it; "
        "one in conflict with others is made again with them, at most K times, and never "
        "flown (default 0: no such check)",
    )


def check_replan(args: argparse.Namespace) -> None:
    """The options of :func:`add_replan`: ``--resofach`` unset (each method's default) or a
    finite separation factor >= 1, ``--replan-dt`` finite seconds >= 0."""
    if args.resofach is not None:
        check_number(args.resofach, "--resofach", at_most=100.0)
        if args.resofach < 1.0:
            raise ScenarioError(
                f"--resofach: must be >= 1 (a separation factor), got {args.resofach:g}"
            )
    check_number(args.replan_dt, "--replan-dt", positive=False, at_most=val.MAX_HORIZON)
    from ..sim.replan import MAX_ROUNDS, parse_fallback

    if not 0 <= args.rounds <= MAX_ROUNDS:
        raise ScenarioError(f"--rounds: expected 0 to {MAX_ROUNDS}, got {args.rounds}")

    try:
        parse_fallback(args.fallback)
    except PtcotError as exc:
        raise ScenarioError(f"--fallback: {exc}") from None


def check_number(
    value: float, option: str, *, positive: bool = True, at_most: float | None = None
) -> float:
    """A finite number, ``> 0`` (``positive``) or ``>= 0`` and at most ``at_most``, else an
    error naming ``option``."""
    if not math.isfinite(value):
        raise ScenarioError(f"{option}: must be a finite number, got {value}")
    if at_most is not None and value > at_most:
        raise ScenarioError(f"{option}: must be <= {at_most:g}, got {value:g}")
    if positive and value <= 0.0:
        raise ScenarioError(f"{option}: must be > 0, got {value:g}")
    if not positive and value < 0.0:
        raise ScenarioError(f"{option}: must be >= 0, got {value:g}")
    return value


def check_int(value: int, option: str, lo: int, hi: int | None = None) -> int:
    """An integer in ``[lo, hi]`` (``hi=None``: no upper bound), else an error naming ``option``."""
    if value < lo or (hi is not None and value > hi):
        want = f">= {lo}" if hi is None else f"{lo}..{hi}"
        raise ScenarioError(f"{option}: expected an integer {want}, got {value}")
    return value


@contextmanager
def naming(flag: str) -> Iterator[None]:
    """The package's errors raised inside name ``flag`` first, the option as the user typed
    it (``--methods``, ``--option nlp-path:time_limit=-3``): the library names its own
    parameter, the command line names its flag."""
    try:
        yield
    except PtcotError as exc:
        text = str(exc)
        if text.startswith(f"{flag}:"):
            raise
        own = flag.lstrip("-").replace("-", "_")  # the library's own name for what the flag is
        for field in ("method: ", "methods: ", f"{own}: "):
            text = text.removeprefix(field)
        raise type(exc)(f"{flag}: {text}") from None


def check_out_dir(path: Path | None, option: str = "--out") -> None:
    """``path`` can be a results directory: it is made now (with its parents) and a file can
    be written into it, else a :class:`ScenarioError` naming ``option``.

    Checked before any work, so that a long run does not fail at its end: a file in the way,
    a path under a file, a name too long, a read-only or virtual file system (``/proc``), no
    permission. The directory stays, empty, if the run then fails."""
    if path is None:
        return
    try:
        if path.exists() and not path.is_dir():
            raise ScenarioError(f"{option}: {str(path)!r} exists and is not a directory")
        parent = path
        while not parent.exists():
            if parent.parent == parent:
                break
            parent = parent.parent
        if not parent.is_dir():
            raise ScenarioError(f"{option}: {str(parent)!r} is not a directory")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise ScenarioError(f"{option}: cannot write into {str(parent)!r} (permission denied)")
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ScenarioError(f"{option}: cannot write into {_short(path)!r} ({reason})") from None


def check_out_file(path: Path, option: str) -> None:
    """A file can be written at ``path``: not a directory, in an existing directory that
    takes a new file of its name's length, else a :class:`ScenarioError` naming ``option``.
    Checked before any work (``--plot``, ``--export-scn``)."""
    parent = path.parent if str(path.parent) else Path(".")
    try:
        if path.is_dir():
            raise ScenarioError(f"{option}: {_short(path)!r} is a directory")
        if not parent.is_dir():
            raise ScenarioError(f"{option}: directory {_short(parent)!r} does not exist")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise ScenarioError(
                f"{option}: cannot write into {_short(parent)!r} (permission denied)"
            )
        longest = os.pathconf(parent, "PC_NAME_MAX") if hasattr(os, "pathconf") else 255
        if len(os.fsencode(path.name)) > longest:
            raise ScenarioError(f"{option}: the file name is longer than {longest} bytes")
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ScenarioError(f"{option}: cannot write into {_short(parent)!r} ({reason})") from None


def _short(path: Path, limit: int = 80) -> str:
    """``path`` as text, its middle elided past ``limit`` characters (one readable line)."""
    text = str(path)
    return text if len(text) <= limit else f"{text[: limit // 2]}...{text[-limit // 2 :]}"


def encounters_from(
    scenario: Sequence[str],
    suite: str | None,
    *,
    aliases: dict[str, str] | None = None,
    radius: float | None = None,
    **daa_options: Any,
) -> list[Situation]:
    """The encounters named by positional scenario files or by ``--suite`` (not both).

    Files may be TOML or ``.daa`` (whatever :func:`~ptcot_opt.scenarios.load_suite` reads;
    ``.daa`` files need ``radius``, the ``--radius`` option); ``aliases`` renames suites
    (``ptcot detect`` shows every thesis table for "thesis").
    """
    if radius is not None:
        check_number(radius, "--radius", at_most=val.MAX_DISTANCE)
    if suite is not None and not suite.strip():
        raise ScenarioError("--suite: empty suite name (try 'thesis')")
    if suite and scenario:
        raise ScenarioError("scenario: give scenario files or --suite, not both")
    if suite:
        return load_suite((aliases or {}).get(suite, suite), radius=radius, **daa_options)
    if not scenario:
        raise ScenarioError("scenario: give a scenario TOML file or --suite thesis")
    return [enc for path in scenario for enc in load_suite(path, radius=radius, **daa_options)]
