"""``ptcot simulate``: the closed-loop traffic simulation (:mod:`ptcot_opt.sim`).

Writes ``summary.json``, ``tracks.json`` and ``events.csv`` into ``--out`` (see
:mod:`ptcot_opt.sim.io`), with ``traffic.png`` and ``separation.png`` (and ``traffic.gif``
with ``--animate``). DEP needs the same traffic without resolution: that run is made too
(method ``none``, cheap) unless ``--no-baseline``. Exit status 0 when the run completes,
whatever the number of losses of separation; 2 on bad input; 1 on an internal failure.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from .. import _validation as val
from ..exceptions import BackendNotFound, PtcotError, ScenarioError
from ._common import add_replan, check_int, check_number, check_out_dir, check_replan, naming


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "simulate",
        help="closed-loop traffic simulation (super-N, random-airspace, flows, FILE.toml)",
        description="Fly many aircraft in closed loop: detect every cd-dt seconds, replan "
        "with a method, resume the route, and measure conflicts, LoS, IPR, DEP exactly.",
    )
    p.add_argument(
        "--scenario",
        required=True,
        help="super-N (e.g. super-8) | random-airspace | flows | FILE.toml",
    )
    p.add_argument(
        "--method",
        required=True,
        help="planner of every aircraft without its own (none = no resolution); "
        "name[:key=value,...] passes options, e.g. nlp-path:time_limit=5",
    )
    p.add_argument("--n", type=int, default=None, help="aircraft (random-airspace: 50, flows: 10)")
    p.add_argument(
        "--density",
        type=float,
        default=None,
        help="random-airspace: aircraft per 10,000 NM² (default 100; the sweep's levels are "
        "25, 50, 100, 200, 400)",
    )
    p.add_argument("--cd-dt", type=float, default=1.0, help="detection period (s, default 1)")
    p.add_argument(
        "--lookahead", type=float, default=300.0, help="look-ahead time (s, default 300)"
    )
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        help="simulated seconds (default: until every aircraft has arrived, at most 3600)",
    )
    p.add_argument("--seed", type=int, default=0, help="random-airspace seed (>= 0)")
    add_replan(p)
    p.add_argument("--animate", action="store_true", help="also write traffic.gif")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument(
        "--no-baseline", action="store_true", help="skip the run without resolution (no DEP)"
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", type=Path, required=True, help="results directory")
    return p


def _check(args: argparse.Namespace) -> None:
    """Every option, before any work."""
    if args.n is not None:
        if args.scenario == "random-airspace":
            check_int(args.n, "--n", 1, val.MAX_AIRCRAFT)
        elif args.scenario == "flows":
            check_int(args.n, "--n", 2, val.MAX_AIRCRAFT)
        else:
            raise ScenarioError(f"--n: only for random-airspace and flows (not {args.scenario!r})")
    if args.density is not None:
        if args.scenario != "random-airspace":
            raise ScenarioError(f"--density: only for random-airspace (not {args.scenario!r})")
        check_number(args.density, "--density", at_most=1e6)
    check_number(args.cd_dt, "--cd-dt", at_most=val.MAX_HORIZON)
    check_number(args.lookahead, "--lookahead", at_most=val.MAX_HORIZON)
    if args.duration is not None:
        check_number(args.duration, "--duration", at_most=val.MAX_HORIZON)
        if args.duration < args.cd_dt:
            raise ScenarioError(
                f"--duration: must be at least --cd-dt ({args.cd_dt:g} s), got {args.duration:g}"
            )
    _check_steps(args, 1)
    check_int(args.seed, "--seed", 0)
    check_replan(args)
    check_out_dir(args.out)


def _check_steps(args: argparse.Namespace, n_aircraft: int) -> None:
    """The run's detection steps (``--duration`` / ``--cd-dt``, and times the aircraft)
    within the ceilings, before any work."""
    from ..sim.loop import MAX_DURATION

    duration = MAX_DURATION if args.duration is None else args.duration
    val.steps(duration, args.cd_dt, n_aircraft, dt_field="--cd-dt", duration_field="--duration")


def _method(spec: str) -> tuple[str, str, dict[str, Any]]:
    from ..comparison.campaign import parse_method

    if spec.strip() == "none":
        return "none", "none", {}
    try:
        return parse_method(spec)
    except PtcotError as exc:  # BackendNotFound, FormulationError: name the option
        raise type(exc)(f"--method: {exc}") from None


def _fmt(x: Any, spec: str = ".3f") -> str:
    return "-" if x is None else format(x, spec)


def run(args: argparse.Namespace) -> int:
    _check(args)
    from ..sim import load_scenario, simulate
    from ..sim.figures import write_figures
    from ..sim.io import write_run
    from ..sim.metrics import evaluate

    label, name, options = _method(args.method)
    with naming("--scenario"):
        scenario = load_scenario(args.scenario, n=args.n, density=args.density, seed=args.seed)
    _check_steps(args, scenario.n)
    settings = {
        "cd_dt": args.cd_dt,
        "lookahead": args.lookahead,
        "duration": args.duration,
        "predict": args.predict,
        "cooperation": None if args.cooperation == "auto" else args.cooperation,
        "warm_replan": not args.cold_replan,
        "resofach": args.resofach,
        "replan_dt": args.replan_dt,
        "fallback": args.fallback,
        "rounds": args.rounds,
    }
    say = print if not args.quiet else (lambda *a, **k: None)
    say(
        f"... {scenario.name}: {scenario.n} aircraft, method {label}, predict {args.predict}, "
        f"cooperation {args.cooperation}",
        file=sys.stderr,
    )
    result = simulate(scenario, name, options=options, progress=not args.quiet, **settings)
    interrupted = bool(result.extra.get("interrupted"))
    baseline = None
    base_pairs = None
    if name != "none" and not args.no_baseline and not interrupted:
        say("... the same traffic without resolution (for DEP)", file=sys.stderr)
        base = simulate(scenario.without_resolution(), "none", progress=False, **settings)
        base_pairs = evaluate(base).conflict_pairs
        baseline = len(base_pairs)
    metrics = evaluate(result, baseline_pairs=base_pairs)
    summary = metrics.summary(result)
    summary["method"] = label
    summary["baseline_conflicts"] = baseline
    paths = write_run(args.out, result, metrics, summary)
    try:  # the same traffic for BlueSky (``ptcot bluesky DIR/traffic.scn --reso MVP``)
        from ..peers.scn import sim_scn

        scn_text = sim_scn(scenario, lookahead=args.lookahead)
    except (ImportError, BackendNotFound) as exc:
        say(f"... traffic.scn not written ({exc})", file=sys.stderr)
    else:
        (args.out / "traffic.scn").write_text(scn_text, encoding="utf-8")
        paths.append(args.out / "traffic.scn")
    if not args.no_figures:
        paths += write_figures(args.out, result, metrics, gif=args.animate)
    elif args.animate:
        from ..sim.figures import animate

        paths.append(animate(result, args.out / "traffic.gif", metrics))
    print(
        f"{scenario.name} / {label}: {summary['duration']:.0f} s simulated, "
        f"{summary['conflicts']} conflicts, {summary['los']} LoS, IPR {_fmt(summary['ipr'])}, "
        f"DEP {_fmt(summary['dep'])} ({_fmt(summary['secondary_conflicts'], 'd')} secondary), "
        f"severity {summary['severity']:.3f}, "
        f"arrived {summary['arrived']}/{summary['n_aircraft']}"
    )
    print(
        f"cost per aircraft: extra path {summary['extra_path_m']:.1f} m, delay "
        f"{summary['delay_s']:.2f} s; {summary['plans']} plans ({summary['flown_plans']} flown), "
        f"compute {summary['compute_s']:.2f} s, wall {summary['wall_s']:.2f} s"
    )
    for p in paths:
        print(f"wrote {p}")
    if interrupted:
        print(
            f"ptcot simulate: interrupted at t={result.duration:g} s; the run so far is written",
            file=sys.stderr,
        )
        return 130
    return 0
