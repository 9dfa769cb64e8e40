"""``ptcot compare``: every method on every encounter of a suite, side by side, with figures.

Examples::

    ptcot compare --suite thesis --out results/thesis
    ptcot compare --suite thesis-all --methods thesis-position qp-speed nlp-heading
    ptcot compare --suite scenarios/ --option thesis-position-smooth:repair=true --out out/

It prints one table per encounter (a column per method, a row per metric; the metrics are
defined in ``benchmarks/README.md``) and a summary per method. With ``--out DIR`` it writes
``DIR/results.json`` (a list of records), ``results.csv``, ``plans.json`` (every plan's
trajectory, so ``ptcot plot DIR`` can redraw the figures), ``summary.json`` (with the machine),
``table.txt`` (what was printed) and the PNG figures: ``<case>_separation.png``,
``<case>_plane.png`` and ``deviation_ratio.png``. Exit status: 0, or 1 when a plan that claims
safety loses separation (``false_safe``) or the certificate and the sampling disagree (both
are bugs), 2 on bad input (unknown suite, method, option or file).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..comparison.metrics import MAX_SAMPLES, check_sampling
from ..exceptions import ScenarioError
from ..planning import available_methods, check_options, get_planner
from ._common import add_radius, check_number, check_out_dir, encounters_from, naming
from .avoid import parse_option

__all__ = ["add_parser", "check_method_options", "parse_method_option", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "compare",
        help="compare every planning method on a suite (tables, results, figures)",
        description="Run every planning method on every encounter of a suite, measure each "
        "flown plan (exact certificate, sampling cross-check, deviation, motion, solver) and "
        "print the methods side by side.",
    )
    p.add_argument(
        "--suite",
        default="thesis",
        help="'thesis' (Tables 5.1 and 5.5, the default), 'thesis-all', a scenario file "
        "(TOML or .daa) or a directory of them",
    )
    add_radius(p)
    p.add_argument(
        "--methods",
        "-m",
        nargs="+",
        default=None,
        metavar="METHOD",
        help="methods to compare (default: every available method)",
    )
    p.add_argument(
        "--option",
        "-o",
        action="append",
        default=[],
        metavar="METHOD:KEY=VALUE",
        help="an option for one method, e.g. thesis-position-smooth:repair=true (repeatable)",
    )
    p.add_argument("--out", type=Path, default=None, help="directory for results and figures")
    p.add_argument("--no-figures", action="store_true", help="write no PNG figures")
    p.add_argument(
        "--sample-dt",
        type=float,
        default=0.05,
        help="step (s) of the sampling cross-check of separation (default 0.05; at most "
        f"{MAX_SAMPLES:,} samples per horizon)",
    )
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar on stderr")
    return p


def parse_method_option(text: str) -> tuple[str, str, Any]:
    """``"method:key=value"`` -> ``(method, key, value)`` (values as in ``ptcot avoid``)."""
    if ":" not in text:
        raise ScenarioError(f"--option: expected METHOD:KEY=VALUE, got {text!r}")
    method, rest = text.split(":", 1)
    method = method.strip()
    if not method:
        raise ScenarioError(f"--option: empty method name in {text!r}")
    key, value = parse_option(rest)
    return method, key, value


def check_method_options(methods: list[str] | None, texts: list[str]) -> dict[str, dict[str, Any]]:
    """``--methods`` and every ``--option METHOD:KEY=VALUE``, checked before any work: each
    method exists, each option is for a method that runs, and its value is valid; the error
    names the flag and the option as typed. Returns the options per method."""
    with naming("--methods"):
        planners = {get_planner(m).name: get_planner(m) for m in (methods or available_methods())}
    options: dict[str, dict[str, Any]] = {}
    for text in texts:
        method, key, value = parse_method_option(text)
        with naming("--option"):
            planner = planners.get(get_planner(method).name)
        if planner is None:
            raise ScenarioError(
                f"--option: {text!r} is for {method!r}, which --methods does not run "
                f"(it runs {', '.join(planners)})"
            )
        options.setdefault(planner.name, {})[key] = value
        with naming(f"--option {text}"):
            check_options(planner, {key: value})
    for name, opts in options.items():  # the cross-option checks (backend and its settings)
        with naming(f"--option {name}:..."):
            check_options(planners[name], opts)
    return options


def run(args: argparse.Namespace) -> int:
    from ..comparison.harness import compare

    check_number(args.sample_dt, "--sample-dt")
    check_out_dir(args.out)
    options = check_method_options(args.methods, args.option)
    encounters = encounters_from([], args.suite, radius=args.radius)
    for enc in encounters:
        check_sampling(enc, args.sample_dt, field="--sample-dt")
    table = compare(
        encounters,
        args.methods,
        progress=not args.quiet and sys.stderr.isatty(),
        options=options,
        sample_dt=args.sample_dt,
    )
    return report(table, args.out, figures=not args.no_figures)


def report(table: Any, out: Path | None, *, figures: bool = True) -> int:
    """Print the tables; write the files and figures into ``out``; return the exit status."""
    from ..comparison.tables import format_comparison

    text = format_comparison(table)
    print(text)
    if out is not None:
        paths = table.write(out)
        (out / "table.txt").write_text(text + "\n", encoding="utf-8")
        paths.append(out / "table.txt")
        if figures:
            from ..comparison.figures import write_figures

            paths += write_figures(table, out)
        print(f"\nwrote {len(paths)} files to {out}/ (results.json, results.csv, plans.json, "
              f"summary.json, table.txt{', figures' if figures else ''})")  # fmt: skip
    summary = table.summary()
    bugs = [
        f"{m}: false_safe={s['false_safe']}, cross-check failures={s['crosscheck_failures']}"
        for m, s in summary.items()
        if s["false_safe"] or s["crosscheck_failures"]
    ]
    for b in bugs:
        print(f"ptcot compare: BUG: {b}", file=sys.stderr)
    return 1 if bugs else 0
