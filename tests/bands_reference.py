"""A slow, independent reference for the band tests: sweep the candidates, evaluate each flown
trajectory with the package's exact window solver (``detection._core.solve_windows`` through
``detection.single.relative_windows``) and the polygons' certificate, then bisect every sign
change. Nothing here uses ``ptcot_opt.conflict_bands`` except the documented turn model
(``motion``)."""

from __future__ import annotations

import math

import numpy as np

from ptcot_opt import Aircraft, Encounter, Situation, Trajectory
from ptcot_opt.conflict_bands.motion import speed_change_controls, turn_controls
from ptcot_opt.detection._core import solve_windows
from ptcot_opt.detection.single import relative_windows
from ptcot_opt.hazards import intruder_trajectory

# the encounter of DAIDALUS's known answer (the bands tests, the planner, the command line)
OWN = Aircraft((-10_000, 10_000), (100, 0), 1000, name="own")
INTRUDER = Aircraft((0, 20_000), (0, -100), 1000, name="intruder")
DAIDALUS = Encounter(OWN, INTRUDER, 300)


def flown(sit: Situation, kind: str, x: float, kinematic: bool) -> Trajectory:
    """The own aircraft's trajectory from t = 0 for candidate ``x`` (compass deg, or m/s)."""
    own, lim = sit.own, sit.limits
    v0 = np.array(own.velocity)
    V = float(np.hypot(*v0))
    if kind == "track":
        hd = math.radians(90.0 - x)
        v1 = V * np.array([math.cos(hd), math.sin(hd)])
        if kinematic:
            # the turn the shorter way (compass right = clockwise = negative thesis angle)
            d = -math.radians((x - own.track_deg + 180.0) % 360.0 - 180.0)
            dur, acc = turn_controls(v0, d, lim)
        else:
            dur, acc = np.empty(0), np.empty((0, 2))
    else:
        v1 = x * v0 / V
        dur, acc = speed_change_controls(v0, x, lim) if kinematic else (np.empty(0), None)
    if dur.size == 0:
        return Trajectory.from_aircraft(Aircraft(own.position, tuple(v1), own.radius))
    t = np.concatenate([[0.0], np.cumsum(dur)])
    return Trajectory.from_controls(own.position, v0, t, acc)


def clearances(sit: Situation, trajs: list[Trajectory], T: float) -> np.ndarray:
    """(candidates, hazards) exact minimum clearance on [0, T]."""
    n_h = sit.n_hazards
    out = np.full((len(trajs), n_h), np.inf)
    rows_p, rows_v, rows_a, rows_T, rows_R, rows_ci, rows_h = [], [], [], [], [], [], []
    others = []
    for j, x in enumerate(sit.intruders):
        others.append((j, intruder_trajectory(x), sit.own.radius + x.radius))
    n_int = len(sit.intruders)
    for k, z in enumerate(sit.zones):
        if z.kind == "circle":
            still = Trajectory.from_aircraft(Aircraft(z.centre, (0.0, 0.0), 1.0))
            others.append((n_int + k, still, float(z.radius) + sit.own.radius + z.margin))
    for ci, tr in enumerate(trajs):
        for h, other, R in others:
            e, p, v, a = relative_windows(tr, other, T)
            rows_p.append(p)
            rows_v.append(v)
            rows_a.append(a)
            rows_T.append(np.diff(e))
            rows_R.append(np.full(e.size - 1, R))
            rows_ci.append(np.full(e.size - 1, ci))
            rows_h.append(np.full(e.size - 1, h))
        for k, z in enumerate(sit.zones):
            if z.kind == "polygon":
                e = tr.windows(T)
                p0, v0, a0, dt = tr._locate(e[:-1])
                d = dt[:, None]
                p = p0 + d * (v0 + 0.5 * d * a0)
                v = v0 + a0 * d
                wc = z.window_clearance(p, v, a0, np.diff(e), sit.own.radius)
                out[ci, n_int + k] = wc.min_clearance
    if rows_p:
        sol = solve_windows(
            np.concatenate(rows_p), np.concatenate(rows_v), np.concatenate(rows_a),
            np.concatenate(rows_R), np.concatenate(rows_T),
        )  # fmt: skip
        g = sol.dmin - np.concatenate(rows_R)
        np.minimum.at(out, (np.concatenate(rows_ci), np.concatenate(rows_h)), g)
    return out


def g_min(sit: Situation, kind: str, xs: np.ndarray, kinematic: bool, T: float) -> np.ndarray:
    trajs = [flown(sit, kind, float(x), kinematic) for x in xs]
    return clearances(sit, trajs, T).min(axis=1)


def reference_edges(
    sit: Situation, kind: str, lo: float, hi: float, n: int, kinematic: bool, T: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sweep ``n + 1`` points of [lo, hi], then bisect each sign change to 1e-10 (relative).

    Returns the grid, its clearances, and the edges found."""
    xs = np.linspace(lo, hi, n + 1)
    g = g_min(sit, kind, xs, kinematic, T)
    neg = g < 0.0
    k = np.flatnonzero(neg[:-1] != neg[1:])
    a, b = xs[k].copy(), xs[k + 1].copy()
    na = neg[k].copy()
    for _ in range(60):
        if a.size == 0 or np.all(b - a <= 1e-10 * max(1.0, abs(hi))):
            break
        m = 0.5 * (a + b)
        gm = g_min(sit, kind, m, kinematic, T) < 0.0
        left = gm == na  # same side as a: the edge is in [m, b]
        a = np.where(left, m, a)
        b = np.where(left, b, m)
    return xs, g, 0.5 * (a + b)
