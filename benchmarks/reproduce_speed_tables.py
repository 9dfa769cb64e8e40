"""Tables 5.4 and 5.7 (the speed change command) under stated readings, independent of the planner.

Usage::

    .venv/bin/python benchmarks/reproduce_speed_tables.py [--horizon H] [--json FILE]

The thesis does not say when its speed change starts or stops, nor how its printed ``v_new`` is
measured (§4.4, §5.3). A reading is a rule stated before looking at the numbers and applied to
all five cases alike; nothing here is fitted per case. The search of the readings is recorded in
``benchmarks/REPRODUCTION.md`` (section "speed").

Reading A (acceleration, Table 5.4)
    * ``t1`` is the latest start for which the manoeuvre is conflict-free over the whole horizon
      (the position command's backward search, eq. 4.6, done here by bisection to 1e-9 s).
    * From ``t1`` the UAV flies ``s(t) = s(t1) + V (t - t1) + a (t - t1)²`` with ``a = 1 m/s²``:
      eq. 3.12 without its ½, i.e. a true acceleration of 2 m/s², which never stops.
    * ``v_new = V + a (t_a - t1)``: the speed at ``t2 = t_a`` as code using ``a = 1`` would
      report it. Equivalently (the tables cannot tell the two apart): a true 2 m/s² and
      ``v_new`` the mean speed over ``[t1, t_a]``.

Reading A mirrored (deceleration, Table 5.7)
    * Latest clear ``t1``; from it ``s(t) = s(t1) + V (t - t1) - (t - t1)²`` (a true -2 m/s²)
      until the UAV stops, then it stays stopped.
    * ``v_new = V - 1·(t_cross - t1)``, with ``t_cross`` the time the UAV would reach the
      crossing point of the two nominal paths (the best stated rule found; it fits 2 of 5).

Only the package's exact detection (:func:`ptcot_opt.detect` on piecewise trajectories) is used,
not the ``thesis-speed`` planner, so the planner and the readings check each other.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import asdict, dataclass

import numpy as np

from ptcot_opt import detect, scenarios
from ptcot_opt.kinematics import Trajectory
from ptcot_opt.planning import Encounter

# the thesis's printed new speeds, Table 5.4 (table 5.1's cases) and Table 5.7 (table 5.5's)
PRINTED_54 = {c: v for (t, c), v in scenarios.THESIS_NEW_SPEEDS.items() if t == "5.1"}
PRINTED_57 = {c: v for (t, c), v in scenarios.THESIS_NEW_SPEEDS.items() if t == "5.5"}

A_READ = 1.0  # the acceleration the thesis's code would use (m/s²) ...
A_TRUE = 2.0 * A_READ  # ... and what s = v t + a t² flies physically


@dataclass(frozen=True, slots=True)
class ReadingResult:
    """One case under one reading (times in s, speeds in m/s)."""

    table: str
    case: int
    printed: float
    v_new: float
    t1: float
    t_a: float
    t_measure: float  # the time at which v_new is read
    min_separation: float
    t_contact: float  # where the latest-start profile touches rU + rT

    @property
    def error(self) -> float:
        return self.v_new - self.printed


def _profile(enc: Encounter, t1: float, accel: float, horizon: float) -> Trajectory:
    """Nominal until ``t1``, then a constant along-track ``accel`` (m/s², signed) up to the
    horizon, or, decelerating, until the speed reaches 0 (then stopped)."""
    own = enc.own
    u = own.v / own.speed
    t = [0.0, t1] if t1 > 0.0 else [0.0]
    a = [(0.0, 0.0)] if t1 > 0.0 else []
    t_end = horizon if accel >= 0.0 else min(horizon, t1 + own.speed / -accel)
    t.append(t_end)
    a.append(tuple(accel * u))
    if t_end < horizon:
        t.append(horizon)
        a.append((0.0, 0.0))
    return Trajectory.from_controls(own.p, own.v, np.array(t), np.array(a))


def _clear(enc: Encounter, t1: float, accel: float, horizon: float) -> tuple[bool, float, float]:
    c = detect(_profile(enc, t1, accel, horizon), enc.intruder_trajectory(), horizon,
               separation=enc.required_separation)  # fmt: skip
    return (not c.conflict), c.min_separation, c.t_min_separation


def latest_clear_start(enc: Encounter, accel: float, horizon: float, tol: float = 1e-9) -> float:
    """The latest ``t1`` in ``[0, t_a)`` whose profile is clear (bisection; clear at 0 and not at
    ``t_a`` are checked, so a failure of the bracket raises instead of guessing)."""
    t_a = enc.conflict().intervals[0][0]
    if not _clear(enc, 0.0, accel, horizon)[0]:
        raise ValueError(f"{enc.name}: even t1 = 0 is not clear with a = {accel} m/s²")
    lo, hi = 0.0, t_a
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if _clear(enc, mid, accel, horizon)[0]:
            lo = mid
        else:
            hi = mid
    return lo


def crossing_time(enc: Encounter) -> float:
    """When the UAV reaches the crossing point of the two nominal (straight) paths."""
    p, v = enc.own.p, enc.own.v
    q, w = enc.intruder.p, enc.intruder.v
    den = v[0] * w[1] - v[1] * w[0]
    if den == 0.0:
        return math.nan
    d = q - p
    return float((d[0] * w[1] - d[1] * w[0]) / den)


def reading_a(case: int, horizon: float | None = None) -> ReadingResult:
    """Table 5.4, ``case`` (Table 5.1's encounter) under reading A."""
    enc = scenarios.thesis("5.1", case)
    H = enc.horizon if horizon is None else horizon
    t_a = enc.conflict().intervals[0][0]
    t1 = latest_clear_start(enc, A_TRUE, H)
    _, dmin, tmin = _clear(enc, t1, A_TRUE, H)
    v_new = enc.own.speed + A_READ * (t_a - t1)
    return ReadingResult("5.4", case, PRINTED_54[case], v_new, t1, t_a, t_a, dmin, tmin)


def reading_a_mirrored(case: int, horizon: float | None = None) -> ReadingResult:
    """Table 5.7, ``case`` (Table 5.5's encounter) under reading A mirrored."""
    enc = scenarios.thesis("5.5", case)
    H = enc.horizon if horizon is None else horizon
    t_a = enc.conflict().intervals[0][0]
    t1 = latest_clear_start(enc, -A_TRUE, H)
    _, dmin, tmin = _clear(enc, t1, -A_TRUE, H)
    tc = crossing_time(enc)
    v_new = enc.own.speed - A_READ * (tc - t1)
    return ReadingResult("5.7", case, PRINTED_57[case], v_new, t1, t_a, tc, dmin, tmin)


def table(horizon: float | None = None) -> list[ReadingResult]:
    return [reading_a(k, horizon) for k in range(1, 6)] + [
        reading_a_mirrored(k, horizon) for k in range(1, 6)
    ]


def _planner_rows() -> list[tuple[str, int, str]]:
    """What the registered planner (true kinematics, per-table limits) gives instead."""
    from ptcot_opt import avoid

    out = []
    for tab in ("5.1", "5.5"):
        for k in range(1, 6):
            plan = avoid(scenarios.thesis(tab, k), "thesis-speed")
            out.append((tab, k, f"{plan.status.value}: {plan.message}"))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--horizon", type=float, default=None, help="default: the encounter's")
    ap.add_argument("--json", default=None, help="write the rows as JSON")
    ap.add_argument("--planner", action="store_true", help="also run the thesis-speed planner")
    args = ap.parse_args()
    rows = table(args.horizon)
    head = (
        "table | case | printed | ours | error | t1 (s) | read at (s) | min sep (m) | contact (s)"
    )
    print(f"| {head} |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r.table} | {r.case} | {r.printed:.2f} | {r.v_new:.3f} | {r.error:+.3f} | "
            f"{r.t1:.4f} | {r.t_measure:.3f} | {r.min_separation:.3f} | {r.t_contact:.2f} |"
        )
    if args.planner:
        print()
        for tab, k, text in _planner_rows():
            print(f"T{tab} case {k}: {text}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump([asdict(r) | {"error": r.error} for r in rows], fh, indent=1)


if __name__ == "__main__":
    main()
