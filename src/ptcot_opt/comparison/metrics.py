"""Metrics of a flown plan, computed from its trajectory alone (never from a solver's claim).

:func:`plan_metrics` is the interface the comparison harness (:mod:`.harness`) and the
benchmark campaigns build on::

    plan_metrics(encounter, plan, *, limits=None, sample_dt=0.05)
        -> dict[str, float | str | bool | None]

Every value is derived from ``plan.trajectory`` (the piecewise constant-acceleration flight)
and the encounter: the separation is certified again with the exact :func:`~ptcot_opt.verify`,
and checked against dense sampling that does not use the certificate. Only the ``solver``
fields (objective, timings, iterations) are copied from the plan, because they describe the
solver and not the flight. The definitions (also in ``benchmarks/README.md``), with ``H`` the
horizon, ``p0`` and ``u`` the own aircraft's initial position and unit nominal direction, ``n``
the left normal to ``u``, ``s(t) = (p(t) - p0)·u`` the along-track and ``c(t) = (p(t) - p0)·n``
the cross-track coordinate, ``G`` the goal point (``encounter.goal_point``) and ``s_G = (G -
p0)·u``:

Separation
    ``min_clearance``: the exact minimum clearance over every hazard on ``[0, H]`` (the
    certificate: distance minus both radii for an intruder, signed distance minus the own
    radius and the margin for a zone), ``binding_hazard`` the hazard it is reached against,
    ``clearances`` the minimum per hazard (intruders, then zones) and ``hazards_lost`` how many
    are lost; ``certified``: the certificate's verdict (``min_clearance >= 0``). With one
    intruder also the thesis's terms: ``min_separation`` (the exact minimum centre distance),
    ``separation_ratio`` (that divided by ``required_separation = rU + rT``); None otherwise.
Cross-check
    ``sampled_min_clearance``: the minimum clearance on a grid of step ``sample_dt`` plus
    every breakpoint, refined by a bounded scalar minimisation around the smallest local minima
    of the samples. It is an actual clearance at an actual time, so the certificate must not
    exceed it; the Lipschitz bound ``c(t) >= (c_i + c_{i+1} - L_i h_i) / 2`` on each sample
    interval and hazard (``L_i`` the relative speed for an intruder, the own speed for a zone)
    gives ``sampled_lower_bound``, which the certificate must not undercut. ``crosscheck_ok``
    is True iff ``sampled_lower_bound - tol <= min_clearance <= sampled_min_clearance + tol``
    with ``tol = CROSSCHECK_RTOL ·`` :func:`clearance_scale` (``rU + rT`` for one intruder);
    ``crosscheck_gap = sampled_min_clearance - min_clearance``. A False is a bug in the
    certificate or in the trajectory, and is reported, never hidden. ``violates``: the sampled
    clearance falls below ``-VIOLATION_RTOL ·`` the scale.
Deviation (computed by :func:`ptcot_opt.measures.measure`, the definitions the planners use too)
    ``max_cross_track``: ``max |c(t)|`` on ``[0, H]`` (m), exact (``c`` is quadratic on each
    piece). ``arrival_time``: the first ``t <= H`` with ``s(t) = s_G`` (the plan passes abeam
    the goal), else None. ``delay``: ``arrival_time`` minus the nominal flight's, or, when
    either is not reached within the horizon, the along-track lag ``(s_nom(H) - s(H)) /
    v_nom``; ``delay_at`` says which (``"goal"`` or ``"horizon"``). ``extra_path_length``: the
    length flown on ``[0, t_e]`` minus the along-track progress ``s(t_e)``, with ``t_e`` the
    arrival time (or ``H``): the extra distance flown to get as far along the route.
    ``final_cross_track``: ``|c(t_e)|``, how far off the nominal route the plan is when it
    arrives abeam the goal (or at ``H``): 0 for a plan that has rejoined its route.
Motion
    ``peak_speed_change``: ``max |‖v(t)‖ - ‖v_nom(t)‖|`` (m/s), exact for a constant-velocity
    nominal (each piece's speed is convex in t); ``speed_min``, ``speed_max``.
    ``peak_turn_rate_deg_s``: the largest continuous heading rate ``|v × a| / ‖v‖²`` (deg/s), or
    the string ``"instantaneous"`` when the trajectory turns instantaneously somewhere in ``(0,
    H)``; ``peak_turn_rate_continuous_deg_s`` is the continuous part either way,
    ``instantaneous_turns`` the number of direction jumps and ``max_heading_jump_deg`` the
    largest; ``polyline_turn_rate_deg_s`` is ``max jump / mean(durations of the two adjacent
    pieces)``, the rate of the polyline's equivalent smooth turn (a chord approximation or a
    piecewise-constant heading). ``peak_acceleration``: ``max ‖a‖`` (m/s²) over the pieces.
    ``control_effort``:
    ``∫_0^H ‖a‖² dt`` (m²/s³), exact; velocity jumps (impulses, whose ``∫‖a‖²`` is unbounded)
    are not in it but counted in ``velocity_jumps`` with their total ``impulse_dv`` = ``Σ ‖Δv‖``
    (m/s).
Solver
    ``objective``, ``build_time``, ``solve_time``, ``total_time`` (s), ``iterations``,
    ``backend``, ``raw_status``, ``rounds`` (certification rounds), copied from the plan.
Bounds
    ``within_limits`` and ``bounds_exceeded`` (e.g. ``"turn_rate_max (instant.) x4"``): the
    limits the flight exceeds according to :func:`~ptcot_opt.certify.check_bounds`.

:data:`METRICS` lists the numeric metrics with their units and a one-line description (used by
the tables and the summaries).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar

from .._types import FloatArray
from ..certify import Certificate, verify
from ..exceptions import ScenarioError
from ..kinematics import Trajectory
from ..measures import measure, sampled_clearances, window_states
from ..planning import Plan
from ..situation import Limits, Situation

__all__ = [
    "CROSSCHECK_RTOL",
    "MAX_SAMPLES",
    "METRICS",
    "VIOLATION_RTOL",
    "MetricInfo",
    "bounds_summary",
    "check_sampling",
    "clearance_scale",
    "plan_metrics",
    "sampled_clearance",
    "sampled_separation",
]

Value = float | str | bool | list[float] | None

CROSSCHECK_RTOL = 1e-6  # of rU + rT: 2 mm for the thesis's 2 km
VIOLATION_RTOL = 1e-9  # of rU + rT: rounding in a tangent plan is not a loss of separation
_N_REFINE = 8  # local minima of the samples refined by minimize_scalar
MAX_SAMPLES = 1_000_000
"""Most samples the cross-check takes over a horizon (``horizon / sample_dt + 1``)."""


@dataclass(frozen=True, slots=True)
class MetricInfo:
    """One numeric metric: its unit, its short table label and what it means."""

    unit: str
    label: str
    description: str


METRICS: dict[str, MetricInfo] = {
    "min_clearance": MetricInfo(
        "m", "min clearance (m)", "exact minimum clearance over every hazard on [0, H]"
    ),
    "min_separation": MetricInfo("m", "min separation (m)", "exact minimum separation on [0, H]"),
    "separation_ratio": MetricInfo("", "sep / (rU+rT)", "min_separation / (rU + rT)"),
    "sampled_min_separation": MetricInfo(
        "m", "sampled min sep (m)", "minimum separation by dense sampling (cross-check)"
    ),
    "crosscheck_gap": MetricInfo(
        "m", "cross-check gap (m)", "sampled_min_clearance - min_clearance"
    ),
    "max_cross_track": MetricInfo(
        "m", "max cross-track (m)", "largest distance from the nominal line"
    ),
    "extra_path_length": MetricInfo(
        "m", "extra length (m)", "length flown minus along-track progress, up to arrival"
    ),
    "final_cross_track": MetricInfo(
        "m", "off route at arrival (m)", "distance from the nominal line abeam the goal"
    ),
    "delay": MetricInfo("s", "delay (s)", "arrival delay abeam the goal (or lag at H / v_nom)"),
    "peak_speed_change": MetricInfo("m/s", "peak |Δv| (m/s)", "largest |speed - nominal speed|"),
    "peak_turn_rate_continuous_deg_s": MetricInfo(
        "deg/s", "turn rate (°/s)", "largest continuous heading rate"
    ),
    "max_heading_jump_deg": MetricInfo(
        "deg", "heading jump (°)", "largest instantaneous direction change"
    ),
    "polyline_turn_rate_deg_s": MetricInfo(
        "deg/s", "polyline turn rate (°/s)", "heading jump / adjacent piece durations"
    ),
    "peak_acceleration": MetricInfo("m/s²", "peak |a| (m/s²)", "largest acceleration"),
    "control_effort": MetricInfo("m²/s³", "effort ∫|a|² (m²/s³)", "∫ |a|² dt on [0, H]"),
    "impulse_dv": MetricInfo("m/s", "impulses Σ|Δv| (m/s)", "total velocity jump"),
    "build_time": MetricInfo("s", "build time (s)", "solver problem build time"),
    "solve_time": MetricInfo("s", "solve time (s)", "solver time"),
    "total_time": MetricInfo("s", "total time (s)", "wall time of avoid()"),
    "iterations": MetricInfo("", "iterations", "solver iterations"),
}


# --------------------------------------------------------------------------- helpers
def check_sampling(encounter: Situation, sample_dt: Any, *, field: str = "sample_dt") -> float:
    """``sample_dt`` as a float, checked for ``encounter``: positive, finite, and giving at most
    :data:`MAX_SAMPLES` samples over the horizon (else a :class:`ScenarioError` naming ``field``
    and the smallest step allowed). The cross-check's memory grows with the sample count."""
    if isinstance(sample_dt, (bool, str)) or not isinstance(sample_dt, (int, float, np.number)):
        raise ScenarioError(f"{field}: expected a positive number of seconds, got {sample_dt!r}")
    dt = float(sample_dt)
    if not (math.isfinite(dt) and dt > 0.0):
        raise ScenarioError(f"{field}: expected a positive number of seconds, got {sample_dt!r}")
    H = encounter.horizon
    n = math.ceil(H / dt) + 1
    if n > MAX_SAMPLES:
        least = H / (MAX_SAMPLES - 1)
        raise ScenarioError(
            f"{field}: {dt:g} s over {encounter.name or 'the encounter'}'s {H:g} s horizon is "
            f"{n:.3g} samples (at most {MAX_SAMPLES:,}); use {field} >= {least:.3g} "
            "or a shorter horizon"
        )
    return dt


def _grid(encounter: Situation, traj: Trajectory, sample_dt: float) -> FloatArray:
    H = encounter.horizon
    n = max(2, math.ceil(H / sample_dt) + 1)
    return np.unique(np.concatenate([np.linspace(0.0, H, n), traj.windows(H)]))


def _sampled_clearances(
    encounter: Situation, traj: Trajectory, t: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Per hazard at times ``t``: the clearance (hazards, n) and, on each interval between
    samples, the largest rate at which it can change (hazards, n - 1): the relative speed for
    an intruder, the own speed for a zone (a signed distance is 1-Lipschitz)."""
    starts, ends = t[:-1], t[1:]
    _, vs_o, _, ve_o = window_states(traj, starts, ends)
    rates = []
    for i in range(len(encounter.intruders)):
        _, vs_i, _, ve_i = window_states(encounter.intruder_trajectory(i), starts, ends)
        rates.append(np.maximum(np.hypot(*(vs_o - vs_i).T), np.hypot(*(ve_o - ve_i).T)))
    own_rate = np.maximum(np.hypot(*vs_o.T), np.hypot(*ve_o.T))
    rates += [own_rate] * len(encounter.zones)
    c = sampled_clearances(encounter, traj, t)
    return c, np.array(rates).reshape(-1, t.size - 1)


def sampled_clearance(
    encounter: Situation, traj: Trajectory, sample_dt: float = 0.05
) -> tuple[float, float, float]:
    """Independent clearance check over every hazard: ``(refined sampled minimum, its time,
    lower bound)`` (m, s, m).

    The samples are a grid of step ``sample_dt`` plus every breakpoint in ``[0, H]``; the
    smallest local minima of the smallest clearance are refined with
    :func:`scipy.optimize.minimize_scalar` (bounded) on their two neighbouring intervals. The
    lower bound is ``min_i (c_i + c_{i+1} - L_i h_i)/2`` per hazard, with ``L_i`` the largest
    rate of change of that hazard's clearance on interval ``i``; it holds for the continuous
    minimum whatever the sampling missed.
    """
    sample_dt = check_sampling(encounter, sample_dt)
    t = _grid(encounter, traj, sample_dt)
    if encounter.n_hazards == 0:
        return math.inf, 0.0, math.inf
    c, L = _sampled_clearances(encounter, traj, t)
    h = t[1:] - t[:-1]
    lower = float(np.min(0.5 * (c[:, :-1] + c[:, 1:] - L * h)))
    d = c.min(axis=0)

    def clear(x: float) -> float:
        cx, _ = _sampled_clearances(encounter, traj, np.array([x, x + 1e-9]))
        return float(cx[:, 0].min())

    # local minima of the samples (end points included), smallest first
    is_min = np.ones(d.size, dtype=bool)
    is_min[1:] &= d[1:] <= d[:-1]
    is_min[:-1] &= d[:-1] <= d[1:]
    cand = np.flatnonzero(is_min)
    cand = cand[np.argsort(d[cand])][:_N_REFINE]
    k0 = int(np.argmin(d))
    best, t_best = float(d[k0]), float(t[k0])
    for k in (int(q) for q in cand):
        lo, hi = float(t[max(k - 1, 0)]), float(t[min(k + 1, t.size - 1)])
        if hi <= lo:
            continue
        res = minimize_scalar(clear, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
        if res.success and float(res.fun) < best:
            best, t_best = float(res.fun), float(res.x)
    return best, t_best, min(lower, best)


def sampled_separation(
    encounter: Situation, traj: Trajectory, sample_dt: float = 0.05
) -> tuple[float, float, float]:
    """:func:`sampled_clearance` in centre-distance terms for a one-intruder situation:
    ``(refined sampled minimum distance, its time, lower bound)``."""
    if len(encounter.intruders) != 1 or encounter.zones:
        raise ScenarioError("encounter: sampled_separation needs one intruder and no zone")
    R = encounter.separation_to(0)
    best, t_best, lower = sampled_clearance(encounter, traj, sample_dt)
    return best + R, t_best, max(0.0, lower + R)


def clearance_scale(encounter: Situation) -> float:
    """The length that the tolerances are relative to (m): ``rU + rT`` for one intruder,
    else the own radius plus the largest intruder radius (the own radius without intruders)."""
    radii = [float(x.radius) for x in encounter.intruders]
    return encounter.own.radius + (max(radii) if radii else encounter.own.radius)


def bounds_summary(cert: Certificate) -> str:
    """The bounds a certificate reports exceeded, e.g. ``"turn_rate_max (instant.) x4"``."""
    if not cert.exceeded:
        return "none"
    counts: dict[str, int] = {}
    for b in cert.exceeded:
        key = f"{b.bound}{' (instant.)' if b.instantaneous else ''}"
        counts[key] = counts.get(key, 0) + 1
    return ", ".join(f"{k} x{n}" if n > 1 else k for k, n in counts.items())


def _num(x: Any) -> float | None:
    if x is None:
        return None
    try:
        f = float(x)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


# --------------------------------------------------------------------------- metrics
def plan_metrics(
    encounter: Situation,
    plan: Plan,
    *,
    limits: Limits | None = None,
    sample_dt: float = 0.05,
) -> dict[str, Value]:
    """The metrics of ``plan`` flown in ``encounter`` (definitions in the module docstring).

    ``limits`` (default ``encounter.limits``) only affects ``within_limits`` and
    ``bounds_exceeded``. ``sample_dt`` (s) is the step of the independent sampling cross-check.

    >>> from ptcot_opt import avoid, scenarios
    >>> enc = scenarios.thesis("5.1", 1)
    >>> m = plan_metrics(enc, avoid(enc, "thesis-position"))
    >>> m["certified"], m["crosscheck_ok"], m["peak_turn_rate_deg_s"]
    (True, True, 'instantaneous')
    """
    if not isinstance(encounter, Situation):
        raise ScenarioError(f"encounter: expected a Situation, got {type(encounter).__name__}")
    if not isinstance(plan, Plan):
        raise ScenarioError(f"plan: expected a Plan, got {type(plan).__name__}")
    if limits is not None and not isinstance(limits, Limits):
        raise ScenarioError(f"limits: expected Limits, got {type(limits).__name__}")
    sample_dt = check_sampling(encounter, sample_dt)
    lim = encounter.limits if limits is None else limits
    traj = plan.trajectory
    H = encounter.horizon
    c_scale = clearance_scale(encounter)
    single = len(encounter.intruders) == 1
    out: dict[str, Value] = {}

    # ---- separation: certified again here, then cross-checked by sampling
    cert = verify(traj, encounter, lim)
    cmin, t_cmin, lower = sampled_clearance(encounter, traj, float(sample_dt))
    tol = CROSSCHECK_RTOL * c_scale
    out["min_clearance"] = _num(cert.min_clearance)
    binding = cert.binding
    out["binding_hazard"] = None if binding is None else binding.name
    out["t_min_clearance"] = None if binding is None else binding.t_min
    out["clearances"] = [h.min_clearance for h in cert.hazards]
    out["hazards_lost"] = sum(1 for h in cert.hazards if not h.ok)
    if single:
        R = encounter.separation_to(0)
        out["required_separation"] = R
        out["min_separation"] = cert.min_separation
        out["t_min_separation"] = cert.t_min_separation
        out["separation_ratio"] = cert.min_separation / R
    else:
        for key in ("required_separation", "min_separation", "t_min_separation"):
            out[key] = None
        out["separation_ratio"] = None
    out["certified"] = cert.ok
    out["sampled_min_clearance"] = _num(cmin)
    out["t_sampled_min_clearance"] = t_cmin
    out["sampled_lower_bound"] = _num(lower)
    out["crosscheck_gap"] = _num(cmin - cert.min_clearance) if encounter.n_hazards else 0.0
    out["crosscheck_ok"] = (
        bool(lower - tol <= cert.min_clearance <= cmin + tol) if encounter.n_hazards else True
    )
    out["violates"] = bool(cmin < -VIOLATION_RTOL * c_scale)
    if single:  # the thesis's terms: centre distances
        out["sampled_min_separation"] = cmin + out["required_separation"]  # type: ignore[operator]
        out["t_sampled_min_separation"] = t_cmin

    # ---- deviation and motion: the one definition of each (ptcot_opt.measures)
    ms = measure(traj, encounter)
    out["max_cross_track"] = ms.max_cross_track
    out["arrival_time"] = ms.arrival_time
    out["nominal_arrival_time"] = ms.nominal_arrival_time
    out["delay"] = ms.delay
    out["delay_at"] = ms.delay_at
    out["extra_path_length"] = ms.extra_path_length
    out["final_cross_track"] = ms.final_cross_track

    # speed change against the nominal speed at the same times (left limits at window ends)
    nominal = encounter.nominal()
    edges = traj.windows(H)
    starts, ends = edges[:-1], edges[1:]
    _, vs, acc, ve = window_states(traj, starts, ends)
    s_start, s_end = np.hypot(*vs.T), np.hypot(*ve.T)
    a2 = (acc * acc).sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        tv = np.where(a2 > 0.0, -(vs * acc).sum(axis=1) / a2, 0.0)
    tv = np.clip(tv, 0.0, ends - starts)
    s_vert = np.hypot(*(vs + acc * tv[:, None]).T)
    nom_s = np.hypot(*nominal.velocity(np.concatenate([starts, starts + tv])).T)
    nom_e = np.hypot(*nominal.velocity(ends).T)  # nominal is smooth: no left/right issue
    k = starts.size
    dv = np.concatenate(
        [np.abs(s_start - nom_s[:k]), np.abs(s_vert - nom_s[k:]), np.abs(s_end - nom_e)]
    )
    tg = _grid(encounter, traj, float(sample_dt))
    dv_grid = np.abs(np.hypot(*traj.velocity(tg).T) - np.hypot(*nominal.velocity(tg).T))
    out["peak_speed_change"] = float(max(dv.max(), dv_grid.max()))
    out["speed_min"] = ms.speed_min
    out["speed_max"] = ms.speed_max

    cont = math.degrees(ms.peak_turn_rate)
    out["peak_turn_rate_continuous_deg_s"] = cont
    out["peak_turn_rate_deg_s"] = "instantaneous" if ms.instantaneous_turns else cont
    out["instantaneous_turns"] = ms.instantaneous_turns
    out["max_heading_jump_deg"] = math.degrees(ms.max_heading_jump)
    out["polyline_turn_rate_deg_s"] = math.degrees(ms.polyline_turn_rate)
    out["peak_acceleration"] = ms.peak_acceleration
    out["control_effort"] = ms.control_effort
    out["velocity_jumps"] = ms.velocity_jumps
    out["impulse_dv"] = ms.impulse_dv

    # ---- bounds (from the certificate computed above)
    out["within_limits"] = cert.within_limits
    out["bounds_exceeded"] = bounds_summary(cert)

    # ---- solver: what the solver reports about itself
    st = plan.stats
    out["objective"] = _num(plan.objective)
    out["build_time"] = float(st.build_time)
    out["solve_time"] = float(st.solve_time)
    out["total_time"] = float(st.total_time)
    out["iterations"] = None if st.iterations is None else int(st.iterations)
    out["backend"] = st.backend
    out["raw_status"] = st.raw_status
    out["rounds"] = int(st.rounds)
    return out
