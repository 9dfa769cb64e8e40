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
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ...kinematics import Trajectory
from ...situation import Limits, Situation
from ..along_track import (
    EnvelopeGap,
    Profile,
    along_name,
    chord,
    envelope_gaps,
    held_ramp,
    path_windows,
    proof_tolerance,
    ramp_distance,
    reach_speeds,
)
from .problem import AFTER, BEFORE, ORDER_NAME, FloatArray, Rows, SpeedProblem, path_zone

__all__ = ["at_rows", "diagnose", "envelope", "speed_envelope_proof"]


def speed_envelope_proof(situation: Situation, limits: Limits) -> str:
    """A proof that no speed profile along the nominal path is clear within the limits, or "".

    Every profile flies the nominal motion until ``t_r`` and then keeps ``|a| <= a_max`` and
    ``v_min <= v <= v_max``, so its along-track distance lies between the slowest profile
    (decelerate at ``a_max`` to ``v_min``, hold) and the fastest (accelerate to ``v_max``,
    hold), pointwise.

    * **An intruder.** Inside an overlap window of its circle of radius ``r_own + r_i +
      margin`` (exact, no buffer or inflation) the chord ``(s_lo, s_hi)`` that the circle
      covers on the path is never empty and ``s`` is continuous, so a safe profile stays before
      the circle (``s >= s_hi``) or after it (``s <= s_lo``) for the whole window. If at some
      time the fastest profile is short of ``s_hi`` and at some time the slowest is past
      ``s_lo``, no profile is safe: the message gives the window, the two times, the distances
      and the binding limit (found by relaxing ``v`` or ``a`` alone, as :func:`diagnose`
      does).
    * **A zone** is static: the own aircraft, whose along-track distance never decreases
      (``v >= v_min >= 0``), must stay behind the start ``s_stop`` of the zone's footprint on
      the path (:func:`~ptcot_opt.planners.qp_speed.problem.zone_footprint`, for the own circle
      of radius ``r_own + zone margin + margin``) for the whole horizon. If even the slowest
      profile passes ``s_stop`` before the horizon (or the own circle meets the zone at
      ``t = 0``), no profile is safe: the message names the zone, where and when.

    These are statements about the continuous problem, independent of the grid.
    """
    own = situation.own
    v0 = own.speed
    u = own.v / v0
    a_nom = float(own.a @ u)
    H = situation.horizon
    t_r = float(limits.reaction_time)
    v_lo, v_hi = limits.speed_bounds(v0)
    if t_r >= H:
        found = situation.conflicts()
        t_c = found[0].t_in if found else math.nan
        return (
            f"reaction_time={t_r:g} s is not before the horizon {H:g} s, and the nominal "
            f"flight loses separation at t={t_c:.2f} s: no speed change can act in time"
        )
    v_r = v0 + a_nom * t_r
    if not limits.speed_within(v_r, v0):
        return (
            f"the nominal speed at reaction_time, {v_r:.2f} m/s, is outside "
            f"[v_min, v_max] = [{v_lo:g}, {v_hi:g}] m/s"
        )
    a_max = limits.a_along  # a speed change on the straight path: along-track only
    a_name = along_name(limits)

    def s_nom(t: FloatArray) -> FloatArray:
        return v0 * t + 0.5 * a_nom * t * t

    def bound(v_cap: float, acc: float) -> Profile:
        return held_ramp(v0, a_nom, t_r, acc, v_cap)

    names = situation.hazard_names
    several = not situation.single
    for i in range(len(situation.intruders)):
        R = situation.separation_to(i) + limits.margin
        why = _intruder_proof(
            situation.intruder_trajectory(i),
            own.p,
            u,
            R,
            H,
            t_r,
            v_lo,
            v_hi,
            a_max,
            bound,
            s_nom,
            a_name,
        )
        if why:
            return f"intruder {names[i]}: {why}" if several else why
    n_int = len(situation.intruders)
    slowest = bound(v_lo, a_max)
    for j, zone in enumerate(situation.zones):
        rho = own.radius + zone.margin + limits.margin
        pz = path_zone(zone, n_int + j, names[n_int + j], own.p, u, rho)
        tol = proof_tolerance(rho)
        where = f"zone {pz.name} ({zone.kind})"
        if pz.inside:
            c = float(zone.clearance(own.p, own.radius))
            return (
                f"{where}: the own aircraft starts within its clearance (clearance {c:.1f} m at "
                "t=0): no speed change can help"
            )
        if not math.isfinite(pz.stop):
            continue
        s_end = float(slowest(np.array(H)))
        if s_end <= pz.stop + tol:
            continue
        # when the slowest profile reaches the stop (it is non-decreasing: bisection)
        lo_t, hi_t = 0.0, H
        for _ in range(60):
            mid = 0.5 * (lo_t + hi_t)
            if float(slowest(np.array(mid))) > pz.stop:
                hi_t = mid
            else:
                lo_t = mid
        s_instant = float(s_nom(np.array(t_r))) + v_lo * (H - t_r)
        if hi_t <= t_r:
            how = f"the nominal flight reaches it at t={hi_t:.1f} s, before reaction_time={t_r:g} s"
        elif s_instant <= pz.stop + tol:
            how = (
                "even the slowest admissible profile (decelerating at "
                f"{a_name}={a_max:g} m/s² from t={t_r:g} s to v_min={v_lo:g} m/s, then "
                "holding it) reaches it at "
                f"t={hi_t:.1f} s, before the horizon {H:g} s: needs |a| > {a_name}={a_max:g} m/s² "
                "(an instant change to v_min would stop short)"
            )
        else:
            how = (
                "even the slowest admissible profile (decelerating at "
                f"{a_name}={a_max:g} m/s² from t={t_r:g} s to v_min={v_lo:g} m/s, then "
                "holding it) reaches it at "
                f"t={hi_t:.1f} s, before the horizon {H:g} s: needs v < v_min={v_lo:g} m/s "
                "even with an instant speed change"
            )
        return (
            f"{where} lies across the path: the own circle (radius {rho:g} m) meets it from "
            f"s={pz.stop:.1f} m along the path on, and the own aircraft never moves back along "
            f"the path (v >= v_min >= 0), so it must stay behind that point until the horizon; "
            f"{how}"
        )
    return _order_proof(situation, limits, bound, v_r)


PROOF_SAMPLES = 513
"""Samples per overlap window in the passing-order proof (any time is an exact witness)."""
PAIR_SAMPLES = 128
"""Samples per window used for the pairs of that proof."""
MAX_PROOF_NODES = 1 << 16
"""Largest search over passing orders in that proof (beyond it: no proof)."""


def _order_proof(
    situation: Situation, limits: Limits, bound: Callable[[float, float], Profile], v_r: float
) -> str:
    """A proof that no passing order is possible, or "": every window of every intruder
    (true circles: ``r_own + r_i + margin``) must be passed on one side; a side is impossible
    when the fastest (slowest) profile cannot reach it at some time of the window, and two
    sides of two windows (or a side and a zone's stop) clash when no admissible profile can
    be at or past ``s_hi`` of one and at or behind ``s_lo`` of the other, in either time
    order (the distance flown between two times lies between ``ramp_distance`` from the lowest and
    from the highest speed reachable at the first). If no order survives, the facts used are
    the proof."""
    own = situation.own
    u = own.v / own.speed
    H = situation.horizon
    t_r = float(limits.reaction_time)
    v_lo, v_hi = limits.speed_bounds(own.speed)
    a_max = limits.a_along  # a speed change on the straight path: along-track only
    names = situation.hazard_names
    fast, slow = bound(v_hi, a_max), bound(v_lo, a_max)
    wins: list[tuple[str, FloatArray, FloatArray, FloatArray]] = []  # label, tau, s_lo, s_hi
    for i in range(len(situation.intruders)):
        traj = situation.intruder_trajectory(i)
        R = situation.separation_to(i) + limits.margin
        ws = path_windows(traj, own.p, u, R, H)
        for j, (lo, hi) in enumerate(ws):
            if hi <= t_r:
                continue  # over before any change: the nominal flight passed it
            tau = np.linspace(max(lo, t_r), hi, PROOF_SAMPLES)[1:-1]
            label = names[i] if len(ws) == 1 else f"{names[i]} (window {j + 1})"
            wins.append((label, tau, *chord(traj, tau, own.p, u, R)))
    if len(wins) < 1:
        return ""
    tol = 1e-6 * max(
        (situation.separation_to(i) for i in range(len(situation.intruders))), default=1.0
    )
    facts: list[str] = []
    allowed: list[list[int]] = []
    for label, tau, s_lo, s_hi in wins:
        sides = []
        for side, gap, why in (
            (BEFORE, s_hi - fast(tau), "before (even the fastest profile is {:.1f} m short of"),
            (AFTER, slow(tau) - s_lo, "after (even the slowest profile is {:.1f} m into"),
        ):
            j = int(np.argmax(gap))
            if gap[j] > tol:
                facts.append(
                    f"{label} cannot be passed {why.format(gap[j])} its circle at t={tau[j]:.1f} s)"
                )
            else:
                sides.append(side)
        allowed.append(sides)
    if any(not a for a in allowed):
        return ""  # one window alone is blocked: the envelope proof says it better
    # the zones' stops (true footprints), as "after" rows at the horizon
    n_int = len(situation.intruders)
    stops = []
    for j, zone in enumerate(situation.zones):
        rho = own.radius + zone.margin + limits.margin
        pz = path_zone(zone, n_int + j, names[n_int + j], own.p, u, rho)
        if math.isfinite(pz.stop):
            stops.append((f"zone {pz.name}", pz.stop))
    a_ent: list[tuple[int, FloatArray, FloatArray]] = []  # (window or -1-z, tau, U)
    for w, (_, tau, s_lo, _) in enumerate(wins):
        if AFTER in allowed[w]:
            k = _even(tau.size, PAIR_SAMPLES)
            a_ent.append((w, tau[k], s_lo[k]))
    for z, (_, stop) in enumerate(stops):
        a_ent.append((-1 - z, np.array([H]), np.array([stop])))
    clash: dict[tuple[int, int], str] = {}  # (window before, window after or -1-z)
    for wb, (lab_b, tau_b, _, s_hi) in enumerate(wins):
        if BEFORE not in allowed[wb]:
            continue
        k = _even(tau_b.size, PAIR_SAMPLES)
        tb, L = tau_b[k], s_hi[k]
        v_dn, _ = reach_speeds(tb, t_r, v_r, a_max, v_lo, v_hi)
        for wa, ta, U in a_ent:
            if wa == wb:
                continue
            _, v_up = reach_speeds(ta, t_r, v_r, a_max, v_lo, v_hi)
            dt_ = ta[None, :] - tb[:, None]
            gap = np.abs(dt_)
            d_min = ramp_distance(gap, v_dn[:, None], a_max, v_lo)
            d_max = ramp_distance(gap, v_up[None, :], a_max, v_hi)
            excess = np.where(
                dt_ >= 0.0, L[:, None] + d_min - U[None, :], L[:, None] - U[None, :] - d_max
            )
            ib, ia = np.unravel_index(int(np.argmax(excess)), excess.shape)
            if excess[ib, ia] <= tol:
                continue
            what_a = (
                f"passing {wins[wa][0]} after" if wa >= 0 else f"staying behind {stops[-1 - wa][0]}"
            )
            flown = (
                f"at least {float(d_min[ib, ia]):.1f} m in between"
                if dt_[ib, ia] >= 0.0
                else f"at most {float(d_max[ib, ia]):.1f} m in between"
            )
            clash[(wb, wa)] = (
                f"passing {lab_b} before needs s >= {float(L[ib]):.1f} m at t={float(tb[ib]):.1f}"
                f" s, {what_a} needs s <= {float(U[ia]):.1f} m at "
                f"t={float(ta[ia]):.1f} s, and every admissible profile flies {flown}"
            )
    # is any order left? (depth-first over the windows)
    n = len(wins)
    zone_clash = {wb for (wb, wa) in clash if wa < 0}
    nodes = 0

    def ok(sides: list[int], w: int, side: int) -> bool:
        if side == BEFORE:
            if w in zone_clash:
                return False
            return not any(sides[o] == AFTER and (w, o) in clash for o in range(len(sides)))
        return not any(sides[o] == BEFORE and (o, w) in clash for o in range(len(sides)))

    def dfs(sides: list[int]) -> bool:
        nonlocal nodes
        nodes += 1
        if nodes > MAX_PROOF_NODES:
            return True  # give up: no proof
        w = len(sides)
        if w == n:
            return True
        return any(ok(sides, w, side) and dfs([*sides, side]) for side in allowed[w])

    if not clash or dfs([]):
        return ""
    used = [clash[key] for key in sorted(clash)]
    return (
        f"no passing order of the {n} overlap windows is possible (the circles of separation "
        f"r_own + r_i + margin; a safe flight stays on one side of each circle for its whole "
        f"window, and its along-track distance never decreases): " + "; ".join(facts + used)
    )


def _even(n: int, m: int) -> NDArray[np.int64]:
    """At most ``m`` evenly spaced indices of ``range(n)``."""
    if n <= m:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, m).round().astype(np.int64))


def _intruder_proof(
    intruder: Trajectory,
    origin: FloatArray,
    u: FloatArray,
    R: float,
    H: float,
    t_r: float,
    v_lo: float,
    v_hi: float,
    a_max: float,
    bound: Callable[[float, float], Profile],
    s_nom: Callable[[FloatArray], FloatArray],
    a_name: str = "a_max",
) -> str:
    """The envelope proof against one intruder (see :func:`speed_envelope_proof`), or ""."""
    tol = proof_tolerance(R)

    def gaps(lo_cap: float, hi_cap: float, acc: float) -> list[EnvelopeGap]:
        return envelope_gaps(
            intruder, origin, u, R, H, bound(lo_cap, acc), bound(hi_cap, acc), t_fixed=t_r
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
                binding = f"needs |a| > {a_name}={a_max:g} m/s² (from t={t_r:g} s)"
            elif v_ok and a_ok:
                binding = f"needs v {rel} {vname}={cap:g} m/s with |a| <= {a_name}={a_max:g} m/s²"
            else:
                binding = f"needs v {rel} {vname}={cap:g} m/s even with an instant speed change"
            s_lo, s_hi = chord(intruder, np.array([t_w]), origin, u, R)
            s_need = float(s_hi[0] if side == "before" else s_lo[0])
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
    acc = np.where((dd > 0) & (k < alpha.size), alpha[kk], 0.0)  # the held tail: none
    return sigma[k] + e[k] * dd + acc * 0.5 * dd * dd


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
        binding = f"needs |a| > {prob.a_name}={prob.a_max:g} m/s² (from t={prob.t_r:g} s)"
    elif v_ok and a_ok:
        binding = f"needs v {rel} {vname}={cap:g} m/s with |a| <= {prob.a_name}={prob.a_max:g} m/s²"
    else:
        binding = f"needs v {rel} {vname}={cap:g} m/s even with an instant speed change"
    return (
        f"{ORDER_NAME[sign]}: {binding} by t={t:.1f} s (an average of {v_avg:.1f} m/s from "
        f"t={prob.t_r:g} s; {gap[j]:.1f} m short)"
    )
