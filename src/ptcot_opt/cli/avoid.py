"""``ptcot avoid``: plan (and certify) an avoidance manoeuvre for scenario files or a suite.

Examples::

    ptcot avoid scenario.toml --method thesis-position --plot out.png
    ptcot avoid --suite thesis --method thesis-position --option step=0.01
    ptcot avoid --suite thesis --method thesis-position-smooth --option repair=true --json

The table has one column per encounter. For the position change methods its rows are those of
the thesis's Table 5.3 (t1..t4 in s, U1..U'4 in km), then the status, the exact minimum
separation and the bounds the plan exceeds. Exit status: 0 when every plan is safe (certified
or no conflict), 1 when some plan is not, 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from ..comparison.metrics import bounds_summary
from ..exceptions import ScenarioError
from ..io.jsonutil import to_jsonable
from ..planning import Plan, avoid, parse_assignment
from ..reporting import text_table
from ..situation import Situation
from ._common import add_scenarios, check_int, check_out_file, encounters_from

__all__ = ["add_parser", "parse_option", "plan_table", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "avoid",
        help="plan a certified avoidance manoeuvre",
        description="Plan an avoidance manoeuvre with a method and certify it with the exact "
        "continuous-time PTCOT test; print a Table 5.3-style summary.",
    )
    add_scenarios(
        p, "'thesis' (Tables 5.1 and 5.5), 'thesis-all', or a directory of TOML or .daa files"
    )
    p.add_argument(
        "--method",
        "-m",
        default="thesis",
        help="planning method (see `ptcot_opt.available_methods()`), default 'thesis'",
    )
    p.add_argument(
        "--option",
        "-o",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a method option, e.g. step=0.01, side=right, repair=true (repeatable)",
    )
    p.add_argument(
        "--plot",
        metavar="PNG",
        help="write the figure (separation and plane); with several encounters, "
        "one file per encounter named PNG-stem_<encounter>.png",
    )
    p.add_argument("--json", action="store_true", help="print JSON records instead of a table")
    p.add_argument("--digits", type=int, default=2, help="decimals for times and km (default 2)")
    return p


def parse_option(text: str) -> tuple[str, Any]:
    """``"key=value"`` -> ``(key, value)``, in the package's one grammar
    (:func:`~ptcot_opt.planning.options.parse_value`), naming ``--option``."""
    return parse_assignment(text, "--option")


def _encounters(args: argparse.Namespace) -> list[Situation]:
    return encounters_from(args.scenario, args.suite, radius=args.radius)


def _pt(p: Any, digits: int) -> str:
    x, y = (float(v) / 1000.0 for v in p)
    if not (math.isfinite(x) and math.isfinite(y)):
        return "-"
    return f"({x:.{digits}f},{y:.{digits}f})"


def _num(x: Any, digits: int) -> str:
    if x is None or not math.isfinite(float(x)):
        return "-"
    return f"{float(x):.{digits}f}"


def _dogleg(plan: Plan) -> Any:
    m = plan.manoeuvre
    if getattr(m, "kind", "") == "position-change":
        return m
    inner = getattr(m, "dogleg", None)
    return inner if getattr(inner, "kind", "") == "position-change" else None


def _bounds(plan: Plan) -> str:
    return "none" if plan.certificate is None else bounds_summary(plan.certificate)


def plan_table(names: list[str], plans: list[Plan], *, digits: int = 2, title: str = "") -> str:
    """Cases as columns: the Table 5.3 rows when the plans are dog-legs, then the verdict."""
    rows: list[list[str]] = []
    doglegs = [_dogleg(p) for p in plans]
    if any(d is not None for d in doglegs):

        def cell(d: Any, attr: str, point: bool) -> str:
            if d is None:
                return "-"
            v = getattr(d, attr)
            return _pt(v, digits) if point else _num(v, digits)

        for label, attr, point in (
            ("t1 (s)", "t1", False),
            ("U1 (km)", "U1", True),
            ("t2 (s)", "t2", False),
            ("U'2 (km)", "U2p", True),
            ("t3 (s)", "t3", False),
            ("U'3 (km)", "U3p", True),
            ("t4 (s)", "t4", False),
            ("U'4 (km)", "U4p", True),
        ):
            rows.append([label] + [cell(d, attr, point) for d in doglegs])
        rows.append(
            ["turn"]
            + ["-" if d is None else f"{d.side} {abs(d.delta_theta_deg):g}°" for d in doglegs]
        )
        factors = [getattr(p.manoeuvre, "repair_factor", None) for p in plans]
        if any(f is not None for f in factors):
            rows.append(["lateral factor"] + ["-" if f is None else f"{f:.4f}" for f in factors])
    rows.append(["status"] + [p.status.value for p in plans])
    certs = [p.certificate for p in plans]
    rows.append(
        ["min clearance (m)"] + ["-" if c is None else _num(c.min_clearance, 1) for c in certs]
    )
    rows.append(
        ["  from"] + ["-" if c is None or c.binding is None else c.binding.name for c in certs]
    )
    if any(c is not None and math.isfinite(c.required_separation) for c in certs):
        rows.append(["min separation (m)"] + [_num(p.min_separation, 1) for p in plans])
        rows.append(
            ["rU + rT (m)"] + ["-" if c is None else _num(c.required_separation, 0) for c in certs]
        )
    rows.append(["bounds exceeded"] + [_bounds(p) for p in plans])
    rows.append(["planning time (ms)"] + [f"{1000 * p.stats.total_time:.1f}" for p in plans])
    table = text_table([""] + names, rows, title=title)
    notes = "\n".join(f"  {n}: {p.message}" for n, p in zip(names, plans, strict=True))
    return f"{table}\n{notes}"


def _record(enc: Situation, plan: Plan) -> dict[str, Any]:
    cert = plan.certificate
    return to_jsonable(
        {
            "encounter": enc.name,
            "method": plan.method,
            "status": plan.status.value,
            "safe": plan.safe,
            "message": plan.message,
            "min_clearance": None if cert is None else cert.min_clearance,
            "min_separation": plan.min_separation,
            "manoeuvre": plan.manoeuvre.as_dict(),
            "certificate": None if plan.certificate is None else plan.certificate.as_dict(),
            "stats": plan.stats.as_dict(),
        }
    )


def _plot_paths(target: str, encounters: list[Situation]) -> list[Path]:
    out = Path(target)
    if out.suffix.lower() != ".png" or not out.stem:
        raise ScenarioError(f"--plot: expected a .png path, got {target!r}")
    check_out_file(out, "--plot")
    if len(encounters) == 1:
        return [out]
    return [
        out.with_name(f"{out.stem}_{_file_part(e.name) or f'encounter{k + 1}'}{out.suffix}")
        for k, e in enumerate(encounters)
    ]


def _file_part(name: str) -> str:
    """An encounter name as part of a file name (path separators and the like become _)."""
    return re.sub(r"[^A-Za-z0-9._+-]", "_", name)


def run(args: argparse.Namespace) -> int:
    check_int(args.digits, "--digits", 0, 8)
    options = dict(parse_option(o) for o in args.option)
    encounters = _encounters(args)
    paths = _plot_paths(args.plot, encounters) if args.plot else []
    plans = [avoid(e, args.method, **options) for e in encounters]
    if args.json:
        print(
            json.dumps(
                [_record(e, p) for e, p in zip(encounters, plans, strict=True)],
                indent=2,
                allow_nan=False,
                default=str,
            )
        )
    else:
        method = plans[0].method if plans else args.method
        print(
            plan_table(
                [e.name or f"#{k + 1}" for k, e in enumerate(encounters)],
                plans,
                digits=args.digits,
                title=f"ptcot avoid --method {method}",
            )
        )
    if paths:
        from ..plotting import plot_plan

        for e, p, path in zip(encounters, plans, paths, strict=True):
            plot_plan(e, p, path, speed=_changes_speed(e, p))
    return 0 if all(p.safe for p in plans) else 1


def _changes_speed(encounter: Situation, plan: Plan) -> bool:
    """Whether the plan's speed varies (then the figure gets the speed-profile panel)."""
    t = np.linspace(0.0, encounter.horizon, 601)
    speed = np.hypot(*plan.trajectory.velocity(t).T)
    return bool(np.ptp(speed) > 1e-3 * max(1.0, encounter.v_nom))
