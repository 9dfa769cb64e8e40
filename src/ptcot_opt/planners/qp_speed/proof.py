"""What the reachable speed envelope proves: the continuous-time infeasibility proof of an
encounter (:func:`speed_envelope_proof`), and, on the sampled problem, the rows that the
fastest or slowest profile cannot reach (:func:`diagnose`).

Every profile flies the nominal motion until ``t_r`` and then keeps ``|a| <= a_max`` and
``v_min <= v <= v_max``, so its along-track distance lies between the slowest profile
(decelerate at ``a_max`` to ``v_min``, hold) and the fastest (accelerate to ``v_max``, hold),
pointwise. ``formulations/qp-speed.md`` §8 states the proofs.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...situation import Encounter, Limits
from ..rules.speed import envelope_gaps, proof_tolerance, ramp_distance
from .problem import BEFORE, ORDER_NAME, FloatArray, Rows, SpeedProblem, cross2

__all__ = ["at_rows", "diagnose", "envelope", "speed_envelope_proof"]


def speed_envelope_proof(encounter: Encounter, limits: Limits) -> str:
    """A proof that no speed profile along the nominal path is clear within the limits, or "".

    Every profile flies the nominal motion until ``t_r`` and then keeps ``|a| <= a_max`` and
    ``v_min <= v <= v_max``, so its along-track distance lies between the slowest profile
    (decelerate at ``a_max`` to ``v_min``, hold) and the fastest (accelerate to ``v_max``,
    hold), pointwise. Inside an overlap window of the circle of radius ``rU + rT + margin``
    (exact, no buffer or inflation) the chord ``(s_lo, s_hi)`` that the circle covers on the
    path is never empty and ``s`` is continuous, so a safe profile stays before the circle
    (``s >= s_hi``) or after it (``s <= s_lo``) for the whole window. If at some time the
    fastest profile is short of ``s_hi`` and at some time the slowest is past ``s_lo``, no
    profile is safe: the message gives the window, the two times, the distances and the
    binding limit (found by relaxing ``v`` or ``a`` alone, as :func:`diagnose` does). This is
    a statement about the continuous problem, independent of the grid.
    """
    own = encounter.own
    v0 = own.speed
    u = own.v / v0
    a_nom = float(own.a @ u)
    R = encounter.required_separation + limits.margin
    H = encounter.horizon
    t_r = float(limits.reaction_time)
    v_lo, v_hi = limits.speed_bounds(v0)
    if t_r >= H:
        c = encounter.conflict()
        t_c = c.intervals[0][0] if c.intervals else math.nan
        return (
            f"reaction_time={t_r:g} s is not before the horizon {H:g} s, and the nominal "
            f"flight loses separation at t={t_c:.2f} s: no speed change can act in time"
        )
    v_r = v0 + a_nom * t_r
    if not (v_lo <= v_r <= v_hi):
        return (
            f"the nominal speed at reaction_time, {v_r:.2f} m/s, is outside "
            f"[v_min, v_max] = [{v_lo:g}, {v_hi:g}] m/s"
        )
    a_max = limits.a_max

    def s_nom(t: FloatArray) -> FloatArray:
        return v0 * t + 0.5 * a_nom * t * t

    def bound(v_cap: float, acc: float) -> Any:
        def f(t: FloatArray) -> FloatArray:
            late = float(s_nom(np.array(t_r))) + ramp_distance(t - t_r, v_r, acc, v_cap)
            return np.where(t <= t_r, s_nom(t), late)

        return f

    intruder = encounter.intruder_trajectory()
    tol = proof_tolerance(R)

    def gaps(lo_cap: float, hi_cap: float, acc: float) -> list[Any]:
        return envelope_gaps(
            intruder, own.p, u, R, H, bound(lo_cap, acc), bound(hi_cap, acc), t_fixed=t_r
        )

    base = gaps(v_lo, v_hi, a_max)
    for w, g in enumerate(base):
        if not g.blocked(tol):
            continue
        where = (
            f"in the overlap window {g.window[0]:.2f}-{g.window[1]:.2f} s, where the circle "
            f"(separation {R:g} m) cuts the path and a safe flight stays on one side of it"
        )
        if math.isfinite(g.t_inside):
            return (
                f"{where}, the circle already covers the own position at t={g.t_inside:.2f} s, "
                f"before reaction_time={t_r:g} s: no speed change can help"
            )
        v_free = gaps(-math.inf, math.inf, a_max)[w]  # the speed bounds relaxed
        a_free = gaps(v_lo, v_hi, math.inf)[w]  # the acceleration bound relaxed
        parts = []
        for side, gap, t_w, cap, rel, vname in (
            ("before", g.before, g.t_before, v_hi, ">", "v_max"),
            ("after", g.after, g.t_after, v_lo, "<", "v_min"),
        ):
            v_ok = getattr(v_free, side) <= tol
            a_ok = getattr(a_free, side) <= tol
            if v_ok and not a_ok:
                binding = f"needs v {rel} {vname}={cap:g} m/s"
            elif a_ok and not v_ok:
                binding = f"needs |a| > a_max={a_max:g} m/s² (from t={t_r:g} s)"
            elif v_ok and a_ok:
                binding = f"needs v {rel} {vname}={cap:g} m/s with |a| <= a_max={a_max:g} m/s²"
            else:
                binding = f"needs v {rel} {vname}={cap:g} m/s even with an instant speed change"
            rel_pos = intruder.position(np.array([t_w]))[0] - own.p
            along, ac = float(rel_pos @ u), abs(cross2(u, rel_pos))
            half = math.sqrt(max((R - ac) * (R + ac), 0.0))
            s_need = along + half if side == "before" else along - half
            v_avg = (s_need - float(s_nom(np.array(t_r)))) / max(t_w - t_r, 1e-12)
            parts.append(
                f"{side}: {binding} by t={t_w:.1f} s (an average of {v_avg:.1f} m/s from "
                f"t={t_r:g} s; {gap:.1f} m short)"
            )
        return f"{where}: " + "; ".join(parts)
    return ""


# --------------------------------------------------------------------------- the sampled problem
def envelope(
    prob: SpeedProblem, sign: int, *, v_cap: float, a_cap: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The most extreme reachable profile (sign +1: fastest, -1: slowest) as (sigma, e, alpha).

    The greedy profile (full acceleration until the speed bound) maximises (minimises) the
    along-track distance at every time at once, so a one-sided order is feasible only if
    this envelope passes all of its bounds (with one side only, that is also sufficient).
    """
    h = prob.h
    v0 = float(prob.v_nom[0])
    if math.isinf(a_cap):  # an instant speed change at t_r, then hold
        v = np.full(prob.N + 1, v_cap if math.isfinite(v_cap) else v0)
    else:  # closed form of the step-by-step greedy: full a_cap until the cap, then hold
        v = v0 + sign * a_cap * h * np.arange(prob.N + 1)
        if math.isfinite(v_cap):
            v = np.minimum(v, v_cap) if sign > 0 else np.maximum(v, v_cap)
        v[0] = v0
    a = np.diff(v) / h
    s = prob.s_nom[0] + np.concatenate([[0.0], np.cumsum(0.5 * h * (v[:-1] + v[1:]))])
    return s - prob.s_nom, v - prob.v_nom, a - prob.a_nom


def at_rows(prof: tuple[FloatArray, FloatArray, FloatArray], rows: Rows, h: float) -> FloatArray:
    """``s - s_nom`` of a grid profile at the rows' sample times (exact)."""
    sigma, e, alpha = prof
    k = rows.k
    kk = np.minimum(k, alpha.size - 1)
    dd = rows.d * h
    return sigma[k] + e[k] * dd + np.where(dd > 0, alpha[kk], 0.0) * 0.5 * dd * dd


def diagnose(prob: SpeedProblem, rows: Rows, sign: int) -> str:
    """Why the rows on side ``sign`` are out of reach within the limits ("" if reachable)."""
    mask = rows.side == sign
    if not np.any(mask):
        return ""
    need = rows.bound
    cap = prob.v_hi if sign == BEFORE else prob.v_lo

    def short(v_cap: float, a_cap: float) -> FloatArray:
        env = at_rows(envelope(prob, sign, v_cap=v_cap, a_cap=a_cap), rows, prob.h)
        return np.where(mask, (need - env) * sign, -np.inf)

    tol = 1e-6 * (1.0 + prob.radius)
    gap = short(cap, prob.a_max)
    j = int(np.argmax(gap))
    if gap[j] <= tol:
        return ""
    v_ok = not np.any(short(sign * math.inf, prob.a_max) > tol)  # v bound relaxed
    a_ok = not np.any(short(cap, math.inf) > tol)  # acceleration bound relaxed
    t = float(rows.tau[j])
    dur = max(t - prob.t_r, 1e-12)
    s_need = float(prob.s_nom_at(t) + need[j])
    v_avg = (s_need - float(prob.s_nom[0])) / dur
    rel = ">" if sign == BEFORE else "<"
    vname = "v_max" if sign == BEFORE else "v_min"
    if v_ok and not a_ok:  # relaxing the speed bound alone helps: it binds
        binding = f"needs v {rel} {vname}={cap:g} m/s"
    elif a_ok and not v_ok:  # relaxing the acceleration bound alone helps
        binding = f"needs |a| > a_max={prob.a_max:g} m/s² (from t={prob.t_r:g} s)"
    elif v_ok and a_ok:
        binding = f"needs v {rel} {vname}={cap:g} m/s with |a| <= a_max={prob.a_max:g} m/s²"
    else:
        binding = f"needs v {rel} {vname}={cap:g} m/s even with an instant speed change"
    return (
        f"{ORDER_NAME[sign]}: {binding} by t={t:.1f} s (an average of {v_avg:.1f} m/s from "
        f"t={prob.t_r:g} s; {gap[j]:.1f} m short)"
    )
