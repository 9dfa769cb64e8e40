"""An independent multistart reference for nlp-heading and nlp-path (issue 13's search goal).

Usage::

    .venv/bin/python benchmarks/bench_nlp_multistart.py [--n 100] [--seed 4242] [--starts 20]
        [--methods nlp-heading nlp-path] [--thesis] [--reference FILE.json] [--out FILE.json]
        [--options '{"max_classes": 4}']

For each encounter (``ptcot_opt.suites.random_suite(n, seed)``, and the thesis suite with
``--thesis``) it solves *the same sampled NLP* as the planner (``formulations/nlp-*.md``: the
same grid, weights, units and sampling margin, built by the planner's own formulation
classes) directly with IPOPT (``casadi.nlpsol``, tol 1e-9, adaptive barrier, up to 3000
iterations) from
``--starts`` starts that have nothing to do with the planner's search:

* the nominal path;
* random smooth deviations: a cross-track bump ``A sin²(π (t - t0)/(t1 - t0))`` on ``[t0, t1]``
  with ``A`` uniform in ±4 (rU + rT), ``t0`` uniform in ``[0, t_c]`` and ``t1`` in ``[t_c, T]``
  around the nominal conflict time ``t_c``; for nlp-path also an along-track bump ``B`` in
  ±3 (rU + rT) (a speed change), independently drawn.

Every solution is certified exactly (:func:`ptcot_opt.verify`); one whose certificate fails
is re-solved from its solution with the failing margin raised (up to 3 rounds, as the planner
does). The reference is the best certified objective. Then it runs ``avoid(enc, method)`` with
default options and reports, per method, the share of encounters where the planner's
objective is within 1 % of the reference (or better), the ratio's distribution, the
not-found/failed plans where the reference found a plan, and the planner's median time.
Starts are seeded (``numpy.random.default_rng([seed, index, start])``): the run is
repeatable. ``--reference FILE`` reuses the reference objectives of an earlier ``--out``.
Prints markdown and the machine; the machine is shared, so wall times include waiting.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import time
from typing import Any

import numpy as np

from ptcot_opt import Encounter, avoid, scenarios, suites, verify
from ptcot_opt.comparison.machine import machine_info
from ptcot_opt.planners.multistart import Round
from ptcot_opt.planners.nlp.heading import HeadingForm
from ptcot_opt.planners.nlp.path import PathForm
from ptcot_opt.planners.nlp.planner import NLPHeading, NLPPath
from ptcot_opt.planners.nlp.search import grow_margins, initial_margins
from ptcot_opt.planners.nlp.setup import Setup, Weights, setup
from ptcot_opt.planning import Status

FORMS = {"nlp-heading": (HeadingForm, NLPHeading), "nlp-path": (PathForm, NLPPath)}
_SOLVERS: dict[Any, Any] = {}
#: the reference's IPOPT settings (``--ref-tol``, ``--ref-mu``)
IPOPT: dict[str, Any] = {"tol": 1e-9, "mu_strategy": "adaptive", "max_iter": 3000}


class Bumps:
    """A warm start: the nominal flight plus smooth cross- and along-track bumps (a Flight)."""

    def __init__(self, enc: Encounter, A: float, B: float, t0: float, t1: float) -> None:
        self.enc, self.A, self.B, self.t0, self.t1 = enc, A, B, t0, t1
        v = enc.own.v
        self.e1 = v / np.hypot(*v)
        self.e2 = np.array([-self.e1[1], self.e1[0]])

    def _bump(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w = self.t1 - self.t0
        u = np.clip((t - self.t0) / w, 0.0, 1.0)
        inside = (t > self.t0) & (t < self.t1)
        f = np.sin(np.pi * u) ** 2
        df = np.where(inside, np.pi / w * np.sin(2.0 * np.pi * u), 0.0)
        return f, df

    def position(self, t: Any) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        f, _ = self._bump(t)
        base = self.enc.nominal().position(t)
        return base + np.outer(self.A * f, self.e2) + np.outer(self.B * f, self.e1)

    def velocity(self, t: Any) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        _, df = self._bump(t)
        base = self.enc.nominal().velocity(t)
        return base + np.outer(self.A * df, self.e2) + np.outer(self.B * df, self.e1)


def ipopt_solver(form: Any, s: Setup) -> Any:
    import casadi as ca

    struct = form.structure(s)
    key = (form.mode, s.N, struct, tuple(sorted(IPOPT.items())))
    if key not in _SOLVERS:
        x, p, f, g, _ = form.make(s.N, *struct)
        opts = {
            "expand": True,
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.tol": IPOPT["tol"],
            "ipopt.acceptable_tol": 100.0 * IPOPT["tol"],
            "ipopt.max_iter": IPOPT["max_iter"],
            "ipopt.mu_strategy": IPOPT["mu_strategy"],
        }
        _SOLVERS[key] = ca.nlpsol("reference", "ipopt", {"x": x, "p": p, "f": f, "g": g}, opts)
    return _SOLVERS[key]


def reference(enc: Encounter, method: str, n_starts: int, seed: int, index: int) -> dict:
    """The best certified objective of ``n_starts`` IPOPT solves of the planner's NLP."""
    form, planner = FORMS[method]
    o = planner.options.parse({})
    limits = enc.limits
    own_max = enc.own.speed if method == "nlp-heading" else limits.speed_bounds(enc.own.speed)[1]
    s = setup(enc, limits, int(o["n_steps"]), own_max)
    w = Weights(o["w_cross_track"], o["w_peak"], o["w_lag"], o["w_effort"])
    lbx, ubx, lbg, ubg = form.bounds(s, o["fixed_arrival"])
    solver = ipopt_solver(form, s)
    R = enc.required_separation
    conflict = enc.conflict()
    t_c = conflict.t_min_separation if conflict.conflict else 0.5 * s.T
    best, n_cert, t0 = math.inf, 0, time.perf_counter()
    for k in range(n_starts):
        rng = np.random.default_rng([seed, index, k])
        if k == 0:
            flight: Any = enc.nominal()
        else:
            A = rng.uniform(-4.0, 4.0) * R
            B = rng.uniform(-3.0, 3.0) * R if method == "nlp-path" else 0.0
            a, b = rng.uniform(0.0, t_c), rng.uniform(t_c, s.T)
            flight = Bumps(enc, A, B, a, max(b, a + 10.0))
        x0 = form.stagewise(s, form.guess(s, flight))
        margins = initial_margins(s, None)
        for _ in range(3):
            sol = solver(x0=x0, p=form.params(s, margins, w), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
            ok = solver.stats()["return_status"] in (
                "Solve_Succeeded",
                "Solved_To_Acceptable_Level",
            )
            xs = np.asarray(sol["x"], dtype=float).ravel()
            traj = form.decode(s, xs)
            cert = verify(traj, enc, limits)
            if not ok or cert.ok:
                break
            rnd = Round(Status.FEASIBLE, "", traj, cert, float(sol["f"]))
            margins, x0 = grow_margins(s, margins, rnd), xs
        if ok and cert.ok:
            n_cert += 1
            best = min(best, float(sol["f"]) * s.kappa)
    return {"objective": best if math.isfinite(best) else None, "certified_starts": n_cert,
            "time": time.perf_counter() - t0}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--seed", type=int, default=4242)
    ap.add_argument("--starts", type=int, default=20)
    ap.add_argument("--methods", nargs="+", default=["nlp-heading", "nlp-path"])
    ap.add_argument("--thesis", action="store_true", help="the thesis suite too")
    ap.add_argument("--reference", help="reuse the reference of an earlier --out")
    ap.add_argument("--out", help="write JSON here")
    ap.add_argument("--options", default="{}", help="planner options, JSON")
    ap.add_argument("--ref-tol", type=float, default=1e-9, help="the reference's IPOPT tol")
    ap.add_argument("--ref-mu", default="adaptive", choices=("adaptive", "monotone"))
    ap.add_argument("--md", help="write the markdown table here")
    ap.add_argument("--cases", help="only these encounters, a slice 'a:b' of the list")
    ap.add_argument("--ref-only", action="store_true", help="only the reference, no planner")
    ap.add_argument("--time-limit", type=float, help="situations: every method's time_limit (s)")
    ap.add_argument(
        "--situations",
        type=int,
        default=0,
        help="goal (c) instead: random_multi(N, 0), super-8 and the zones suite",
    )
    ap.add_argument(
        "--k5",
        type=int,
        default=0,
        help="with --situations mode: nlp-path on N situations with 5 intruders",
    )
    args = ap.parse_args()
    if args.situations or args.k5:
        situations(args)
        return
    IPOPT.update(tol=args.ref_tol, mu_strategy=args.ref_mu)
    popts = json.loads(args.options)
    encs = [e for e in suites.random_suite(args.n, args.seed) if e.conflict().conflict]
    names = [f"r{args.seed}-{i:03d}" for i in range(len(encs))]
    if args.thesis:
        encs += list(scenarios.thesis_suite())
        names += [e.name for e in scenarios.thesis_suite()]
    seeds = list(range(len(encs)))  # each encounter's starts are seeded by its place here
    if args.cases:
        a, b = (int(x) if x else None for x in args.cases.split(":"))
        encs, names, seeds = encs[a:b], names[a:b], seeds[a:b]
    old = {}
    if args.reference:
        with open(args.reference) as fh:
            old = {(r["case"], r["method"]): r for r in json.load(fh)["rows"]}
    rows = []
    for method in args.methods:
        if not args.ref_only:
            avoid(encs[0], method, **popts)  # build and cache
        for name, enc, index in zip(names, encs, seeds, strict=True):
            ref = old.get((name, method)) or reference(enc, method, args.starts, args.seed, index)
            if args.ref_only:
                rows.append({"case": name, "method": method, "reference": ref["objective"],
                             "certified_starts": ref["certified_starts"], "planner": None,
                             "status": None, "ratio": None, "time": math.nan, "starts": 0,
                             "ref_time": ref["time"]})  # fmt: skip
                print(f"{method} {name}: ref {ref['objective']}", flush=True)
                if args.out:
                    _write(args, rows)
                continue
            t0 = time.perf_counter()
            plan = avoid(enc, method, **popts)
            dt = time.perf_counter() - t0
            got = plan.objective if plan.safe else None
            r = ref["objective"] if "objective" in ref else ref.get("reference")
            ratio = (got / r) if (got is not None and r) else None
            rows.append({"case": name, "method": method, "reference": r,
                         "certified_starts": ref.get("certified_starts"), "planner": got,
                         "status": plan.status.value, "ratio": ratio, "time": dt,
                         "starts": len(getattr(plan.manoeuvre, "sides", ()))})  # fmt: skip
            print(f"{method} {name}: ref {r} ours {got} ({plan.status.value}) "
                  f"ratio {ratio} {1e3 * dt:.0f} ms", flush=True)  # fmt: skip
            if args.out:  # as we go: a long run can be stopped and resumed (--reference)
                _write(args, rows)
    _print_md(args, table(rows, args.methods))
    if args.out:
        _write(args, rows)


def table(rows: list[dict[str, Any]], methods: list[str]) -> str:
    """The markdown table of the search goal (issue 13) from the rows."""
    lines = [
        "| method | encounters | within 1 % | worse by > 1 % | no plan where ref has one "
        "| median ratio | worst ratio | median ms | load |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for method in methods:
        for label, sel in (("random", lambda c: c.startswith("r")),
                           ("thesis", lambda c: c.startswith("T"))):  # fmt: skip
            rs = [r for r in rows if r["method"] == method and sel(r["case"])]
            rs = [r for r in rs if r["reference"] is not None]
            if not rs:
                continue
            within = [r for r in rs if r["ratio"] is not None and r["ratio"] <= 1.01]
            missed = [r for r in rs if r["planner"] is None]
            ratios = [r["ratio"] for r in rs if r["ratio"] is not None] or [math.nan]
            lines.append(
                f"| {method} ({label}) | {len(rs)} | {len(within)} "
                f"({100 * len(within) / len(rs):.0f} %) | {len(rs) - len(within) - len(missed)} "
                f"| {len(missed)} | {statistics.median(ratios):.4f} | {max(ratios):.3f} "
                f"| {1e3 * statistics.median(r['time'] for r in rs):.0f} "
                f"| {os.getloadavg()[0]:.2f} |"
            )
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- situations
#: the methods that may certify a plan on a situation (issue 13's "any method")
ALL_METHODS = ("thesis-position", "thesis-speed", "thesis", "qp-speed", "mvp",
               "bands-resolution", "nlp-heading", "nlp-path", "scp-path")  # fmt: skip


def situations(args: argparse.Namespace) -> None:
    """Goal (c) and the speed goal with several hazards: on ``random_multi(N, 0)``, super-8
    and the zones suite, every available method plans; for each of ``--methods`` the share
    of the situations where some method certifies a plan in which it certifies one too (every
    safe plan re-verified against every hazard); ``--k5 N``: nlp-path's time on
    ``random_multi(N, 0, intruders=(5, 5))``."""
    from ptcot_opt import available_methods
    from ptcot_opt.suites import random_multi, super_conflict, zones_suite

    have = [m for m in ALL_METHODS if m in available_methods()]
    popts = json.loads(args.options)
    groups: list[tuple[str, list[Any]]] = []
    if args.situations:
        groups.append((f"random_multi({args.situations}, 0)", random_multi(args.situations, 0)))
        groups.append(("super-8", [super_conflict(8)]))
        groups.append(("zones", zones_suite()))
    if args.k5:
        groups.append((f"k5: random_multi({args.k5}, 0, (5, 5))",
                       random_multi(args.k5, 0, intruders=(5, 5))))  # fmt: skip
    rows: list[dict[str, Any]] = []
    for label, sits in groups:
        methods = ["nlp-path"] if label.startswith("k5") else have
        for sit in sits:
            for method in methods:
                opts = dict(popts) if method in args.methods else {}
                if args.time_limit is not None:
                    opts["time_limit"] = args.time_limit
                t0 = time.perf_counter()
                plan = avoid(sit, method, **opts)
                dt = time.perf_counter() - t0
                safe = plan.safe and verify(plan.trajectory, sit).ok
                rows.append({"group": label, "case": sit.name, "method": method,
                             "status": plan.status.value, "safe": safe, "time": dt,
                             "n_intruders": len(sit.intruders), "n_zones": len(sit.zones),
                             "load": os.getloadavg()[0],
                             "message": plan.message[:200]})  # fmt: skip
                print(f"{label} {sit.name} {method}: {plan.status.value} safe={safe} "
                      f"{1e3 * dt:.0f} ms", flush=True)  # fmt: skip
                if args.out:
                    _write(args, rows)
    _print_md(args, situation_table(rows, args.methods))


def situation_table(rows: list[dict[str, Any]], methods: list[str]) -> str:
    lines = [
        "| suite | method | situations where a method certifies | certified by it | share "
        "| not certified: statuses | median ms | p90 ms | load |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for group in dict.fromkeys(r["group"] for r in rows):
        rs = [r for r in rows if r["group"] == group]
        cases = list(dict.fromkeys(r["case"] for r in rs))
        solvable = {c for c in cases if any(r["safe"] for r in rs if r["case"] == c)}
        for method in methods:
            mine = [r for r in rs if r["method"] == method]
            if not mine:
                continue
            got = [r for r in mine if r["case"] in solvable and r["safe"]]
            fails: dict[str, int] = {}
            for r in mine:
                if r["case"] in solvable and not r["safe"]:
                    fails[r["status"]] = fails.get(r["status"], 0) + 1
            times = sorted(r["time"] for r in mine)
            p90 = times[min(len(times) - 1, int(0.9 * len(times)))]
            share = 100 * len(got) / len(solvable) if solvable else math.nan
            lines.append(
                f"| {group} | {method} | {len(solvable)} of {len(cases)} | {len(got)} "
                f"| {share:.0f} % | {fails or '-'} | {1e3 * statistics.median(times):.0f} "
                f"| {1e3 * p90:.0f} | {os.getloadavg()[0]:.2f} |"
            )
    return "\n".join(lines) + "\n"


def _print_md(args: argparse.Namespace, md: str) -> None:
    """Print the markdown table ``md``, and write it to ``--md`` when given."""
    print("\n" + md)
    if args.md:
        with open(args.md, "w") as fh:
            fh.write(md)


def _write(args: argparse.Namespace, rows: list[dict[str, Any]]) -> None:
    with open(args.out, "w") as fh:
        doc = {"machine": dict(machine_info()), "args": vars(args), "rows": rows}
        json.dump(doc, fh, indent=1, default=str)


if __name__ == "__main__":
    main()
