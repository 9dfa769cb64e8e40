"""``ptcot bands FILE``: exact conflict bands and resolutions, DAIDALUS-style.

A TOML scenario is one situation (``--t`` is the time of the bands in it); a ``.daa`` file is
one situation per time step (every step, or the one whose time is ``--t``), and a ``.daa``
file carries no radius, hence ``--radius``. Prints the bands (``--json``: the
:meth:`~ptcot_opt.conflict_bands.Bands.as_dict` records) and, with ``--plot FILE.png``, draws
the compass rose and the speed bar, or the bands against time for several time steps.
Exit status 0, or 2 on bad input (one line naming the option or field).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from .. import _validation as val
from ..conflict_bands import Bands, bands
from ..exceptions import ScenarioError
from ..io.daa import daa_time_steps
from ..scenarios import load_toml
from ..situation import Situation
from ._common import add_radius, check_number, check_out_file

__all__ = ["add_parser", "run"]

_FIGURES = (".png", ".pdf", ".svg")


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "bands",
        help="exact conflict bands and resolutions (DAIDALUS-style)",
        description="Which tracks and speeds lead to a conflict within the look-ahead if the "
        "own aircraft changed to them now: exact band edges, every intruder and zone, and the "
        "nearest clear track (right, left) and speed (up, down).",
    )
    p.add_argument("scenario", help="a scenario TOML file or a .daa file")
    add_radius(p)
    p.add_argument(
        "--kind", choices=("track", "speed", "both"), default="both", help="default: both"
    )
    p.add_argument(
        "--t", type=float, default=None, metavar="T",
        help="time of the bands (s): in a TOML scenario, when the own aircraft changes; in a "
        ".daa file, which time step (default: 0, or every step)",
    )  # fmt: skip
    p.add_argument(
        "--lookahead", type=float, default=None, metavar="S",
        help="look-ahead (s; default the scenario's horizon, 300 s for .daa files)",
    )  # fmt: skip
    p.add_argument(
        "--kinematic", action="store_true",
        help="kinematic bands: turn at turn_rate_max (within a_max) or accelerate at a_max first",
    )  # fmt: skip
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.add_argument(
        "--plot", type=Path, default=None, metavar="FILE.png",
        help="draw the bands (a compass rose and a speed bar; bands against time for several "
        ".daa time steps) to a .png, .pdf or .svg file",
    )  # fmt: skip
    return p


def _check_plot(path: Path | None) -> None:
    if path is None:
        return
    if path.suffix.lower() not in _FIGURES:
        raise ScenarioError(
            f"--plot: expected a {', '.join(_FIGURES)} file name, got {str(path)!r}"
        )
    check_out_file(path, "--plot")


def _situations(args: argparse.Namespace) -> tuple[list[tuple[float, Situation, float]], bool]:
    """``(time label, situation, t of the bands)`` per case, and whether it is a .daa file."""
    path = Path(args.scenario)
    suffix = path.suffix.lower()
    if suffix == ".toml":
        sit = load_toml(path)
        t = 0.0 if args.t is None else args.t
        return [(t, sit, t)], False
    if suffix != ".daa":
        if path.is_dir():
            raise ScenarioError(f"scenario: {str(path)!r} is a directory; give one file")
        raise ScenarioError(f"scenario: {str(path)!r} is not a .toml or .daa file")
    if args.radius is None:
        from ..io.daa import read_daa_table

        read_daa_table(path)  # a missing or malformed file: the reader's error comes first
        raise ScenarioError(
            f"radius: {path} is a .daa file, which carries no radius; pass one (--radius)"
        )
    horizon = 300.0 if args.lookahead is None else args.lookahead
    steps = daa_time_steps(path, radius=args.radius, horizon=horizon)
    if args.t is not None:
        pick = [s for s in steps if abs(s[0] - args.t) <= 1e-9 * max(1.0, abs(args.t))]
        if not pick:
            times = ", ".join(f"{s[0]:g}" for s in steps[:12])
            more = ", ..." if len(steps) > 12 else ""
            raise ScenarioError(f"--t: no time step t={args.t:g} s in {path} ({times}{more})")
        steps = pick
    return [(t, sit, 0.0) for t, sit in steps], True


def _fmt(x: float) -> str:
    return f"{x:.4f}" if math.isfinite(x) else ("none" if math.isnan(x) else "none that way")


def _text(b: Bands) -> list[str]:
    unit = "deg" if b.kind == "track" else "m/s"
    now = "conflict now" if b.conflict_now else "no conflict now"
    where = f" in [{b.range[0]:g}, {b.range[1]:g}]" if b.kind == "speed" else ""
    lines = [f"  {b.kind} ({unit}): current {b.current:.4f}{where}, {now}"]
    if b.conflict:
        for (lo, hi), causes in zip(b.conflict, b.conflict_causes, strict=True):
            lines.append(f"    conflict ({lo:.4f}, {hi:.4f})  {', '.join(causes)}")
    else:
        lines.append("    conflict: none")
    lines.append(
        "    clear: " + (", ".join(f"[{lo:.4f}, {hi:.4f}]" for lo, hi in b.clear) or "none")
    )
    ways = ("right", "left") if b.kind == "track" else ("up", "down")
    res = ", ".join(f"{w} {_fmt(b.resolution(w))}" for w in ways)
    lines.append(f"    resolution: {res}")
    if not b.complete:
        lines.append(
            f"    not certified: the search stopped at its {b.stats['cut']} budget "
            f"({b.stats['evaluations']:,} evaluations); its last cells were decided by their "
            "ends' signs"
        )
    return lines


def run(args: argparse.Namespace) -> int:
    if args.t is not None:
        check_number(args.t, "--t", positive=False, at_most=val.MAX_HORIZON)
    if args.lookahead is not None:
        check_number(args.lookahead, "--lookahead", at_most=val.MAX_HORIZON)
    if args.radius is not None:
        check_number(args.radius, "--radius", at_most=val.MAX_DISTANCE)
    _check_plot(args.plot)
    cases, is_daa = _situations(args)
    kinds = ("track", "speed") if args.kind == "both" else (args.kind,)
    results: list[dict[str, Any]] = []
    for label, sit, t in cases:
        rec: dict[str, Any] = {"name": sit.name, "time": label}
        for kind in kinds:
            rec[kind] = bands(sit, kind, lookahead=args.lookahead, t=t, kinematic=args.kinematic)
        results.append(rec)
    if args.json:
        out = [
            {"name": r["name"], "time": r["time"], **{k: r[k].as_dict() for k in kinds}}
            for r in results
        ]
        print(json.dumps(out, indent=2, allow_nan=False))
    else:
        blocks = []
        for r in results:
            first = r[kinds[0]]
            mode = "kinematic" if first.kinematic else "instantaneous"
            head = (
                f"{r['name'] or args.scenario}: bands at t={r['time']:g} s, look-ahead "
                f"{first.lookahead:g} s, {mode}; hazards: {', '.join(first.hazards) or 'none'}"
            )
            lines = [head]
            for kind in kinds:
                lines += _text(r[kind])
            blocks.append("\n".join(lines))
        print("\n\n".join(blocks))
    if args.plot is not None:
        from ..plotting_bands import plot_bands, plot_bands_history

        name = results[0]["name"] or Path(args.scenario).stem
        if is_daa and len(results) > 1:
            plot_bands_history(
                [r["time"] for r in results],
                [r["track"] for r in results] if "track" in kinds else None,
                [r["speed"] for r in results] if "speed" in kinds else None,
                args.plot,
                title=Path(args.scenario).stem,
            )
        else:
            r = results[0]
            plot_bands(r.get("track"), r.get("speed"), args.plot, title=name)
        if not args.json:
            print(f"\nfigure: {args.plot}")
    return 0
