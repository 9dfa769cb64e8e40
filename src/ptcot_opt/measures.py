"""Measures of a flown trajectory against its situation's nominal flight, exactly.

One definition of each measure, used by the planners (their manoeuvre records) and by the
comparison harness (:func:`ptcot_opt.comparison.metrics.plan_metrics`). With ``H`` the
horizon, ``p0`` and ``u`` the own aircraft's initial position and unit nominal direction,
``n`` the left normal to ``u`` (:func:`~ptcot_opt.geometry.nominal_frame`), ``s(t) = (p(t) -
p0)·u`` the along-track and ``c(t) = (p(t) - p0)·n`` the cross-track coordinate, ``G`` the goal
point (``situation.goal_point``) and ``s_G = (G - p0)·u``:

``max_cross_track``
    ``max |c(t)|`` on ``[0, H]`` (m), exact (``c`` is quadratic on each piece); ``side`` is the
    sign of ``c`` where that maximum is reached (+1 left, -1 right), 0 below 1 m.
``arrival_time``, ``delay`` (the one definition of the arrival delay)
    ``arrival_time`` is the first ``t <= H`` with ``s(t) = s_G`` (the plan passes abeam the
    goal), else None. ``delay`` is ``arrival_time`` minus the nominal flight's, or, when
    either is not reached within the horizon, the along-track lag ``(s_nom(H) - s(H)) /
    v_nom``; ``delay_at`` says which (``"goal"`` or ``"horizon"``). For a plan that is back on
    its nominal velocity before it arrives (every optimiser's plan) the two coincide.
``extra_path_length``
    The length flown on ``[0, t_e]`` minus the along-track progress ``s(t_e)``, with ``t_e`` the
    arrival time (or ``H``): the extra distance flown to get as far along the route (the
    "path length increase"). ``final_cross_track`` is ``|c(t_e)|``.
``speed_min``, ``speed_max``
    The exact extreme speeds on ``[0, H]`` (m/s; each piece's speed is convex in ``t``).
``peak_turn_rate``
    The largest continuous heading rate ``|v × a| / ‖v‖²`` (rad/s), exact per piece (at its
    slowest point); ``turn_rate`` is ``inf`` when the trajectory also turns instantaneously
    somewhere in ``(0, H)`` or at ``t = 0`` (``instantaneous_turns`` direction jumps larger
    than 1e-7 rad, the largest ``max_heading_jump``; ``polyline_turn_rate`` is ``max jump /
    mean(durations of the two adjacent pieces)``, the rate of the polyline's equivalent
    smooth turn).
``peak_acceleration``, ``control_effort``, ``velocity_jumps``, ``impulse_dv``
    ``max ‖a‖`` (m/s²), ``∫_0^H ‖a‖² dt`` (m²/s³, exact), and the velocity jumps (impulses,
    not in the effort) with their total ``Σ ‖Δv‖`` (m/s).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ._types import FloatArray
from .geometry import nominal_frame, wrap_pi
from .kinematics import Trajectory
from .situation import Situation

__all__ = [
    "Measures",
    "cross_track",
    "first_crossing",
    "measure",
    "path_length",
    "sampled_clearances",
    "window_states",
]


TURN_EPS = 1e-7  # rad: a direction change at a breakpoint larger than this is a turn
_JUMP_RTOL = 1e-7  # relative speed jump at a breakpoint that counts as a velocity jump
_SIDE_MIN = 1.0  # m: a smaller deviation has no side


@dataclass(frozen=True, slots=True)
class Measures:
    """The measures of one trajectory (definitions in the module docstring; SI units)."""

    max_cross_track: float
    side: int
    final_cross_track: float
    arrival_time: float | None
    nominal_arrival_time: float | None
    delay: float
    delay_at: str
    extra_path_length: float
    speed_min: float
    speed_max: float
    peak_turn_rate: float
    instantaneous_turns: int
    max_heading_jump: float
    polyline_turn_rate: float
    peak_acceleration: float
    control_effort: float
    velocity_jumps: int
    impulse_dv: float

    @property
    def turn_rate(self) -> float:
        """``peak_turn_rate``, or ``inf`` if the trajectory turns instantaneously."""
        return math.inf if self.instantaneous_turns else self.peak_turn_rate


def window_states(
    traj: Trajectory, starts: FloatArray, ends: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Per window (inside one piece): position and velocity at its start, acceleration, and
    velocity at its end (the left limit)."""
    # locate each window by its midpoint: a window starting at the last finite breakpoint is
    # in the constant-velocity tail, not in the last piece
    mids = 0.5 * (starts + ends)
    p0, v0, a, dtm = traj._locate(mids)
    dt0 = dtm - (mids - starts)
    ps = p0 + v0 * dt0[:, None] + 0.5 * a * (dt0 * dt0)[:, None]
    vs = v0 + a * dt0[:, None]
    ve = vs + a * (ends - starts)[:, None]
    return ps, vs, a, ve


def sampled_clearances(situation: Situation, traj: Trajectory, t: FloatArray) -> FloatArray:
    """Clearance (m) of ``traj`` from each hazard of ``situation`` (intruders, then zones) at
    the times ``t``: shape (hazards, len(t)), negative inside a loss of separation.

    Sampled, for figures and independent cross-checks; the certificate
    (:func:`~ptcot_opt.certify.verify`) is exact.
    """
    x = traj.position(t)
    rows = [
        np.hypot(*(x - situation.intruder_trajectory(i).position(t)).T) - situation.separation_to(i)
        for i in range(len(situation.intruders))
    ]
    rows += [z.clearance(x, situation.own.radius) for z in situation.zones]
    return np.array(rows).reshape(len(rows), len(t))


def first_crossing(
    traj: Trajectory, origin: FloatArray, u: FloatArray, level: float, horizon: float
) -> float | None:
    """First ``t`` in ``[0, horizon]`` with ``(p(t) - origin)·u >= level`` (exact), else None."""
    edges = traj.windows(horizon)
    starts, ends = edges[:-1], edges[1:]
    ps, vs, a, _ = window_states(traj, starts, ends)
    s0 = (ps - origin) @ u
    if s0[0] >= level:
        return 0.0
    # per window: the smallest root in [0, T] of s0 + b τ + c2 τ² = level (vectorised)
    b, c2, c = vs @ u, 0.5 * (a @ u), s0 - level
    T = ends - starts
    with np.errstate(divide="ignore", invalid="ignore"):
        lin = np.where(b != 0.0, -c / b, np.nan)
        disc = b * b - 4.0 * c2 * c
        sq = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
        q = -0.5 * (b + np.where(b >= 0.0, sq, -sq))
        r1 = np.where(q != 0.0, q / c2, np.nan)
        r2 = np.where(q != 0.0, c / q, np.where(disc == 0.0, -b / (2.0 * c2), np.nan))
    quad = c2 != 0.0
    roots = np.stack([np.where(quad, r1, lin), np.where(quad, r2, np.nan)])
    ok = (roots >= -1e-12) & (roots <= T * (1.0 + 1e-12))
    first = np.where(ok, roots, np.inf).min(axis=0)
    hit = np.flatnonzero(np.isfinite(first))
    if hit.size == 0:
        return None
    k = int(hit[0])
    return float(starts[k] + max(0.0, float(first[k])))


@functools.cache
def _gauss(n: int) -> tuple[FloatArray, FloatArray]:
    return np.polynomial.legendre.leggauss(n)


def path_length(traj: Trajectory, t1: float, n: int = 64) -> float:
    """Length flown on ``[0, t1]`` (m): ``n``-point Gauss-Legendre per piece (exact for straight
    pieces; as :meth:`~ptcot_opt.kinematics.Trajectory.length`, vectorised)."""
    if t1 <= 0.0:
        return 0.0
    edges = traj.windows(t1)
    starts, ends = edges[:-1], edges[1:]
    _, vs, a, _ = window_states(traj, starts, ends)
    x, w = _gauss(n)
    h = ends - starts
    tau = 0.5 * h[:, None] * (x[None, :] + 1.0)
    vq = vs[:, None, :] + a[:, None, :] * tau[:, :, None]
    return float((0.5 * h * (np.hypot(vq[..., 0], vq[..., 1]) @ w)).sum())


def _jumps(traj: Trajectory, horizon: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """At interior breakpoints in (0, H): direction change (rad), |Δv| (m/s), speed scale."""
    bps = traj.t[1:-1]
    inner = bps[(bps > 0.0) & (bps < horizon)]
    if inner.size == 0:
        z = np.zeros(0)
        return z, z, z
    idx = np.searchsorted(traj.t, inner) - 1
    dt = inner - traj.t[idx]
    before = traj.v[idx] + traj.a[idx] * dt[:, None]
    after = traj.v[idx + 1]
    sb, sa = np.hypot(*before.T), np.hypot(*after.T)
    turn = np.abs(
        wrap_pi(np.arctan2(after[:, 1], after[:, 0]) - np.arctan2(before[:, 1], before[:, 0]))
    )
    turn = np.where((sb > 0.0) & (sa > 0.0), turn, 0.0)
    return turn, np.hypot(*(after - before).T), np.maximum(1.0, np.maximum(sa, sb))


def _polyline_rate(traj: Trajectory, horizon: float, turn: FloatArray) -> float:
    """Largest ``jump / mean(adjacent piece durations)`` (rad/s): the turn rate of a polyline's
    equivalent smooth path (0 when there are no direction jumps)."""
    if turn.size == 0 or not np.any(turn > TURN_EPS):
        return 0.0
    bps = traj.t[1:-1]
    mask = (bps > 0.0) & (bps < horizon)
    idx = np.flatnonzero(mask) + 1  # index of each inner breakpoint in traj.t
    t = np.minimum(traj.t, horizon)
    before = t[idx] - t[idx - 1]
    after = np.where(idx + 1 < t.size, t[np.minimum(idx + 1, t.size - 1)] - t[idx], before)
    after = np.where(after > 0.0, after, before)
    return float(np.max(turn / (0.5 * (before + after))))


def _cross_track(
    ps: FloatArray, vs: FloatArray, acc: FloatArray, T: FloatArray, p0: FloatArray, n: FloatArray
) -> tuple[float, int]:
    """Exact ``max |c(t)|`` over the windows (a parabola each) and the sign where it is."""
    c0, c1, c2 = (ps - p0) @ n, vs @ n, 0.5 * (acc @ n)
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = np.where(c2 != 0.0, -c1 / (2.0 * c2), 0.0)
    tau = np.clip(tau, 0.0, T)
    cs = np.concatenate([c0, c0 + c1 * T + c2 * T * T, c0 + c1 * tau + c2 * tau * tau])
    k = int(np.argmax(np.abs(cs)))
    max_ct = float(abs(cs[k]))
    return max_ct, 0 if max_ct < _SIDE_MIN else int(np.sign(cs[k]))


def cross_track(
    traj: Trajectory, situation: Situation, horizon: float | None = None
) -> tuple[float, int]:
    """``(max_cross_track, side)`` of :func:`measure` alone (cheaper)."""
    H = situation.horizon if horizon is None else float(horizon)
    p0, _, n = nominal_frame(situation.own.p, situation.own.v)
    edges = traj.windows(H)
    starts, ends = edges[:-1], edges[1:]
    ps, vs, acc, _ = window_states(traj, starts, ends)
    return _cross_track(ps, vs, acc, ends - starts, p0, n)


def measure(traj: Trajectory, situation: Situation, horizon: float | None = None) -> Measures:
    """The measures of ``traj`` flown in ``situation`` on ``[0, horizon]`` (default: the
    situation's horizon); definitions in the module docstring.

    >>> from ptcot_opt import scenarios
    >>> enc = scenarios.thesis("5.1", 1)
    >>> m = measure(enc.nominal(), enc)
    >>> m.max_cross_track, m.delay, m.side, m.turn_rate
    (0.0, 0.0, 0, 0.0)
    """
    H = situation.horizon if horizon is None else float(horizon)
    own = situation.own
    p0, u, n = nominal_frame(own.p, own.v)
    edges = traj.windows(H)
    starts, ends = edges[:-1], edges[1:]
    ps, vs, acc, ve = window_states(traj, starts, ends)
    T = ends - starts

    max_ct, side = _cross_track(ps, vs, acc, T, p0, n)

    # ---- arrival abeam the goal, delay, extra length
    s_goal = float((situation.goal_point - p0) @ u)
    nominal = situation.nominal()
    t_arr = first_crossing(traj, p0, u, s_goal, H)
    t_arr_nom = first_crossing(nominal, p0, u, s_goal, H)
    if t_arr is not None and t_arr_nom is not None:
        delay, delay_at = t_arr - t_arr_nom, "goal"
    else:
        lag = float((nominal.position(H) - p0) @ u) - float((traj.position(H) - p0) @ u)
        delay, delay_at = lag / situation.v_nom, "horizon"
    t_e = H if t_arr is None else t_arr
    flown = path_length(traj, t_e)
    along_e = float((traj.position(t_e) - p0) @ u)
    # |v| >= v·u, so the difference is >= 0 up to rounding
    extra = max(0.0, float(flown - along_e))
    final_ct = abs(float((traj.position(t_e) - p0) @ n))

    # ---- speeds: |v| is convex on a piece (its minimum at the vertex or an end)
    s_start, s_end = np.hypot(*vs.T), np.hypot(*ve.T)
    a2 = (acc * acc).sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        tv = np.where(a2 > 0.0, -(vs * acc).sum(axis=1) / a2, 0.0)
    tv = np.clip(tv, 0.0, T)
    s_vert = np.hypot(*(vs + acc * tv[:, None]).T)
    sp_min = np.minimum(np.minimum(s_start, s_end), s_vert)

    # ---- turns: v × a is constant on a piece; the rate peaks at its slowest point
    cross = np.abs(vs[:, 0] * acc[:, 1] - vs[:, 1] * acc[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        rate = np.where(sp_min > 0.0, cross / (sp_min * sp_min), np.where(cross > 0.0, np.inf, 0.0))
    turn, jump, scale = _jumps(traj, H)
    polyline = _polyline_rate(traj, H, turn)
    # a plan may also change the situation's initial velocity at t = 0 (a one-shot
    # resolution): that is a jump too, with no piece before it (no polyline rate)
    v_init, v_first = own.v, traj.v[0]
    s_init, s_first = float(np.hypot(*v_init)), float(np.hypot(*v_first))
    turn0 = 0.0
    if s_init > 0.0 and s_first > 0.0:
        turn0 = abs(
            float(wrap_pi(math.atan2(v_first[1], v_first[0]) - math.atan2(v_init[1], v_init[0])))
        )
    turn = np.concatenate([[turn0], turn])
    jump = np.concatenate([[float(np.hypot(*(v_first - v_init)))], jump])
    scale = np.concatenate([[max(1.0, s_init, s_first)], scale])
    is_jump = jump > _JUMP_RTOL * scale
    return Measures(
        max_cross_track=max_ct,
        side=side,
        final_cross_track=final_ct,
        arrival_time=t_arr,
        nominal_arrival_time=t_arr_nom,
        delay=float(delay),
        delay_at=delay_at,
        extra_path_length=extra,
        speed_min=float(sp_min.min()),
        speed_max=float(np.maximum(s_start, s_end).max()),
        peak_turn_rate=float(rate.max()),
        instantaneous_turns=int(np.count_nonzero(turn > TURN_EPS)),
        max_heading_jump=float(turn.max()) if turn.size else 0.0,
        polyline_turn_rate=polyline,
        peak_acceleration=float(np.sqrt(a2).max()),
        control_effort=float((a2 * T).sum()),
        velocity_jumps=int(np.count_nonzero(is_jump)),
        impulse_dv=float(jump[is_jump].sum()),
    )
