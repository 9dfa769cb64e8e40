r"""``bands-resolution``: the DAIDALUS-style resolver, from the exact conflict bands.

A baseline of the detect-and-avoid practice (DO-365 resolvers built on NASA DAIDALUS): at the
reaction time ``t0`` take the conflict bands of every hazard together
(:func:`~ptcot_opt.conflict_bands.compute_bands`, kinematic by default, with
``Limits.margin`` added to every required distance), and

1. take the **nearest clear track** (right or left, whichever is nearer; right on a tie) if it
   is within ``max_heading_change`` of the current track; otherwise the **nearest clear
   speed** within ``[v_min, v_max]``; the value is the band's edge moved ``track_offset_deg``
   (or ``speed_offset``) into the clear band (the edge itself only touches the required
   distance);
2. **fly it within the limits**: a turn at ``turn_rate_max`` within ``a_max``, or a speed
   change at ``a_max``, as constant-acceleration pieces (:mod:`ptcot_opt.conflict_bands.motion`,
   the kinematic bands' model, so the flown manoeuvre is the one the bands cleared);
3. **return to the route after the conflict**: from the first time on a ``resume_step`` grid
   at which the whole return is clear (the exact certificate, with the margin, on
   ``[0, horizon]``), turn back across the route by the same angle, fly to it and turn onto
   it (the turn onto the route led so that it ends on the route line), or change back to the
   current speed. If no return is clear before the horizon, the resolution is held to the
   horizon.

The route is the straight line along the own aircraft's velocity at ``t0`` (its nominal track
then), flown at its speed then. The plan is ``feasible`` (safe, no optimality claim) when
certified; ``not-found`` when no clear track within ``max_heading_change`` and no clear speed
exist (the bands are exact for this manoeuvre, but the statement is about one straight
resolution at ``t0``, not about every plan); ``infeasible`` only with a proof: the nominal
flight loses separation before ``t0``, or ``t0`` is past the horizon.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._types import FloatArray
from ..certify import verify
from ..conflict_bands import Bands, compute_bands
from ..conflict_bands.motion import speed_change_controls, turn_controls
from ..geometry import nominal_frame
from ..kinematics import Trajectory
from ..planning import (
    Deadline,
    Limits,
    Manoeuvre,
    Option,
    Options,
    Plan,
    Situation,
    SolveStats,
    Status,
)

__all__ = ["BandsPlanner", "BandsResolution"]


@dataclass(frozen=True, slots=True)
class BandsResolution(Manoeuvre):
    """What ``bands-resolution`` flies (SI; tracks in compass degrees).

    ``axis`` is ``"track"``, ``"speed"`` or ``"hold"`` (the straight flight at ``t0`` is
    already clear); ``current`` and ``target`` the track (deg) or speed (m/s) before and
    after; ``change`` their signed difference (deg, right > 0; or m/s); ``edge`` the band edge
    it was taken from. ``t0`` the start of the manoeuvre, ``t1`` the time the target is
    reached, ``t_resume`` the start of the return (NaN if held to the horizon), ``t_route``
    the time the own aircraft is back on its route (or back at its speed). ``bands`` the
    conflict intervals at ``t0`` of the axis used; ``kinematic`` which bands.
    """

    kind: str = "bands-resolution"
    axis: str = "track"
    current: float = math.nan
    target: float = math.nan
    change: float = math.nan
    edge: float = math.nan
    t0: float = 0.0
    t1: float = math.nan
    t_resume: float = math.nan
    t_route: float = math.nan
    kinematic: bool = True
    bands: tuple[tuple[float, float], ...] = ()
    causes: tuple[tuple[str, ...], ...] = ()

    def key_times(self) -> dict[str, float]:
        """Label -> time (used by :mod:`ptcot_opt.plotting`)."""
        out = {"t0": self.t0, "t1": self.t1}
        if math.isfinite(self.t_resume):
            out["resume"] = self.t_resume
            out["route"] = self.t_route
        return out


OPTIONS = Options(
    kinematic=Option(
        True, "bool", doc="bands of the flown turn or speed change (False: instantaneous)"
    ),
    axis=Option(
        "auto", "choice", choices=("auto", "track", "speed"),
        doc="'auto': a track if one is clear within max_heading_change, else a speed",
    ),
    lookahead=Option(
        None, "float", lo=0.0, lo_open=True, optional=True,
        doc="look-ahead of the bands (s); None: the rest of the horizon",
    ),
    track_offset_deg=Option(
        0.1, "float", lo=0.0, hi=10.0, doc="how far into the clear band the track is taken (deg)"
    ),
    speed_offset=Option(
        0.1, "float", lo=0.0, hi=50.0, doc="how far into the clear band the speed is taken (m/s)"
    ),
    resume_step=Option(
        2.0, "float", lo=0.0, lo_open=True, doc="grid of the return times tried (s)"
    ),
)  # fmt: skip


def _into_clear(b: Bands, edge: float, sign: float, offset: float) -> float:
    """``edge`` moved by ``offset`` into its clear band (at most to the band's middle)."""
    if b.kind == "track":
        for lo, hi in b.clear:
            span = hi - lo
            if sign > 0 and lo == edge % 360.0:
                return (edge + min(offset, 0.5 * span)) % 360.0
            if sign < 0 and (hi == edge or (hi == 360.0 and edge == 0.0)):
                return (edge - min(offset, 0.5 * span)) % 360.0
        return edge % 360.0
    for lo, hi in b.clear:
        if sign > 0 and lo == edge:
            return edge + min(offset, 0.5 * (hi - lo))
        if sign < 0 and hi == edge:
            return edge - min(offset, 0.5 * (hi - lo))
    return edge


def _cat(parts: list[tuple[FloatArray, FloatArray]]) -> tuple[FloatArray, FloatArray]:
    durs = [p[0] for p in parts if p[0].size]
    accs = [p[1] for p in parts if p[0].size]
    if not durs:
        return np.empty(0), np.empty((0, 2))
    return np.concatenate(durs), np.concatenate(accs)


def _end_velocity(v: FloatArray, dur: FloatArray, acc: FloatArray) -> FloatArray:
    return v + (acc * dur[:, None]).sum(axis=0) if dur.size else v.copy()


def _displacement(v: FloatArray, dur: FloatArray, acc: FloatArray) -> FloatArray:
    """Displacement of constant-acceleration pieces flown from velocity ``v``."""
    out = np.zeros(2)
    for D, a in zip(dur, acc, strict=True):
        out += v * D + 0.5 * a * D * D
        v = v + a * D
    return out


class BandsPlanner:
    """``bands-resolution``: the nearest clear track (or speed) from the exact bands, flown
    within the limits, then back to the route (see the module doc and
    ``formulations/bands.md``)."""

    name = "bands-resolution"
    options = OPTIONS
    multi_hazard = True

    def plan(self, situation: Situation, limits: Limits, **o: Any) -> Plan:
        deadline = Deadline(o["time_limit"])
        own = situation.own
        H = situation.horizon
        t0 = float(limits.reaction_time)
        nominal = situation.nominal()
        if t0 >= H:
            return Plan.unplanned(
                Status.INFEASIBLE,
                f"the reaction time {t0:g} s is not before the horizon {H:g} s: no manoeuvre "
                "can start, and the nominal flight is in conflict",
                nominal, reason="no time", method=self.name,
            )  # fmt: skip
        first = situation.conflicts()[0]
        if first.t_in < t0:
            return Plan.unplanned(
                Status.INFEASIBLE,
                f"the nominal flight loses separation from {first.name} at t={first.t_in:.2f} "
                f"s, before the reaction time {t0:g} s: no manoeuvre can start in time",
                nominal, reason="conflict before the reaction time", method=self.name,
            )  # fmt: skip
        look = H - t0 if o["lookahead"] is None else float(o["lookahead"])
        kin = bool(o["kinematic"])
        common: dict[str, Any] = {
            "lookahead": look, "t": t0, "kinematic": kin, "limits": limits,
            "margin": limits.margin, "expired": deadline.expired,
        }  # fmt: skip
        V = float(math.hypot(*own.state_at(t0)[1]))
        tb = sb = None
        choice: tuple[str, float, float, float, Bands] | None = None
        if o["axis"] in ("auto", "track"):
            tb = compute_bands(situation, "track", **common)
            if not tb.conflict_now:
                choice = ("hold", tb.current, tb.current, math.nan, tb)
            else:
                best: tuple[float, float, float] | None = None
                max_deg = math.degrees(limits.max_heading_change)
                for direction, sign in (("right", 1.0), ("left", -1.0)):
                    edge = tb.resolution(direction)
                    if not math.isfinite(edge):
                        continue
                    target = _into_clear(tb, edge, sign, o["track_offset_deg"])
                    change = sign * ((sign * (target - tb.current)) % 360.0)
                    # nearer wins; a tie (to rounding) goes right, which is tried first
                    nearer = best is None or abs(change) < abs(best[0]) - 1e-9
                    if abs(change) <= max_deg and nearer:
                        best = (change, target, edge)
                if best is not None:
                    choice = ("track", best[1], best[0], best[2], tb)
        if choice is None and o["axis"] in ("auto", "speed"):
            sb = compute_bands(situation, "speed", **common)
            if not sb.conflict_now:
                choice = ("hold", sb.current, sb.current, math.nan, sb)
            else:
                best = None
                for direction, sign in (("up", 1.0), ("down", -1.0)):
                    edge = sb.resolution(direction)
                    if not math.isfinite(edge):
                        continue
                    target = _into_clear(sb, edge, sign, o["speed_offset"])
                    if best is None or abs(target - V) < abs(best[0]) - 1e-9:
                        best = (target - V, target, edge)
                if best is not None:
                    choice = ("speed", best[1], best[0], best[2], sb)
        stats = SolveStats(backend="bands", raw_status="resolved" if choice else "no clear value")
        if deadline.expired():  # the bands' search was cut short: they are not exact
            return Plan.unplanned(
                Status.NOT_FOUND,
                f"the bands at t={t0:g} s were not finished: {deadline.message()}",
                nominal, reason="time limit",
                stats=SolveStats(backend="bands", raw_status="time limit"), method=self.name,
            )  # fmt: skip
        cut = next((b for b in (tb, sb) if b is not None and not b.complete), None)
        if cut is not None:  # a work budget ended the search: its edges are not certified
            return Plan.unplanned(
                Status.NOT_FOUND,
                f"the {cut.kind} bands at t={t0:g} s were not certified: their search "
                f"stopped at its {cut.stats['cut']} budget ({cut.stats['evaluations']:,} "
                "evaluations)",
                nominal, reason="bands budget",
                stats=SolveStats(backend="bands", raw_status="budget"), method=self.name,
            )  # fmt: skip
        if choice is None:
            why = []
            if tb is not None:
                why.append(
                    f"no clear track within ±{math.degrees(limits.max_heading_change):g}° "
                    f"(track bands {_fmt(tb)})"
                )
            if sb is not None:
                lo, hi = sb.range
                why.append(f"no clear speed in [{lo:g}, {hi:g}] m/s (speed bands {_fmt(sb)})")
            if deadline.expired():
                why.append(deadline.message())
            return Plan.unplanned(
                Status.NOT_FOUND,
                f"bands at t={t0:g} s: " + "; ".join(why),
                nominal, reason="no clear track or speed", stats=stats, method=self.name,
            )  # fmt: skip
        axis, target, change, edge, used = choice
        return self._fly(situation, limits, deadline, o, axis, target, change, edge, used, stats)

    # ----------------------------------------------------------------- the flight
    def _fly(
        self,
        situation: Situation,
        limits: Limits,
        deadline: Deadline,
        o: dict[str, Any],
        axis: str,
        target: float,
        change: float,
        edge: float,
        used: Bands,
        stats: SolveStats,
    ) -> Plan:
        own = situation.own
        H = situation.horizon
        t0 = float(limits.reaction_time)
        p0, v0 = own.state_at(t0)
        V = float(math.hypot(*v0))
        a_own = np.array(own.acceleration, dtype=float)
        pre = (np.array([t0]), a_own[None]) if t0 > 0.0 else (np.empty(0), np.empty((0, 2)))
        if axis == "track":
            d = -math.radians(change)  # thesis heading change (counter-clockwise > 0)
            man = turn_controls(v0, d, limits)
        elif axis == "speed":
            man = speed_change_controls(v0, target, limits)
        else:
            man = (np.empty(0), np.empty((0, 2)))
        t1 = t0 + float(man[0].sum())
        v1 = _end_velocity(np.asarray(v0, dtype=float), *man)
        p1 = np.asarray(p0, dtype=float) + _displacement(np.asarray(v0, dtype=float), *man)
        o_, _, e2 = nominal_frame(p0, v0)

        def build(parts: list[tuple[FloatArray, FloatArray]]) -> Trajectory:
            dur, acc = _cat(parts)
            if dur.size == 0:
                return Trajectory.from_aircraft(
                    own.replace(velocity=tuple(v1), acceleration=(0, 0))
                )
            t = np.concatenate([[0.0], np.cumsum(dur)])
            return Trajectory.from_controls(own.position, own.velocity, t, acc, name=own.name)

        def clear(traj: Trajectory) -> bool:
            cert = verify(traj, situation, limits)
            return cert.min_clearance >= limits.margin

        held = build([pre, man]) if man[0].size or t0 > 0 else build([])
        t_resume = t_route = math.nan
        best = held
        step = float(o["resume_step"])
        tries = 0
        if axis != "hold":
            tr = t1
            while tr < H and not deadline.expired():
                tries += 1
                dt = tr - t1
                p_r = p1 + v1 * dt
                if axis == "track":
                    back1 = turn_controls(v1, -2.0 * d, limits)
                    v_b = _end_velocity(v1, *back1)
                    p_b = p_r + _displacement(v1, *back1)
                    back2 = turn_controls(v_b, d, limits)
                    c2 = float(_displacement(v_b, *back2) @ e2)
                    y_b = float((p_b - o_) @ e2)
                    w = float(v_b @ e2)
                    tau = -(y_b + c2) / w if w != 0.0 else -1.0
                    if tau >= 0.0:
                        straight = (np.array([dt]), np.zeros((1, 2))) if dt > 0 else (
                            np.empty(0), np.empty((0, 2)))  # fmt: skip
                        leg = (np.array([tau]), np.zeros((1, 2))) if tau > 0 else (
                            np.empty(0), np.empty((0, 2)))  # fmt: skip
                        parts = [pre, man, straight, back1, leg, back2]
                        traj = build(parts)
                        if clear(traj):
                            t_resume = tr
                            t_route = tr + float(back1[0].sum()) + tau + float(back2[0].sum())
                            best = traj
                            break
                else:
                    back = speed_change_controls(v1, V, limits)
                    straight = (np.array([dt]), np.zeros((1, 2))) if dt > 0 else (
                        np.empty(0), np.empty((0, 2)))  # fmt: skip
                    traj = build([pre, man, straight, back])
                    if clear(traj):
                        t_resume, t_route = tr, tr + float(back[0].sum())
                        best = traj
                        break
                tr += step
        man_rec = BandsResolution(
            axis=axis,
            current=used.current,
            target=target,
            change=change,
            edge=edge,
            t0=t0,
            t1=t1,
            t_resume=t_resume,
            t_route=t_route,
            kinematic=used.kinematic,
            bands=tuple(tuple(iv) for iv in used.conflict),  # type: ignore[misc]
            causes=tuple(used.conflict_causes),
        )
        if axis == "hold":
            msg = (
                f"straight flight from t={t0:g} s at the current velocity is clear of every "
                "hazard (the nominal acceleration is what conflicts): hold it"
            )
        else:
            what = (
                f"track {used.current:.2f}° -> {target:.2f}° ({change:+.2f}°, band edge "
                f"{edge:.4f}°)"
                if axis == "track"
                else f"speed {used.current:.2f} -> {target:.2f} m/s ({change:+.2f} m/s)"
            )
            ret = (
                f"back on the route at t={t_route:.1f} s (return from t={t_resume:.1f} s)"
                if math.isfinite(t_resume)
                else "held to the horizon (no clear return before it)"
            )
            msg = f"bands at t={t0:g} s: {what}, reached at t={t1:.1f} s; {ret}"
        stats = SolveStats(
            backend="bands",
            raw_status="resolved",
            total_time=deadline.elapsed(),
            solve_time=deadline.elapsed(),
            iterations=tries,
            extra={"bands_evaluations": used.stats.get("evaluations", 0)},
        )
        return Plan(Status.FEASIBLE, msg, best, man_rec, None, stats=stats, method=self.name)


def _fmt(b: Bands) -> str:
    if not b.conflict:
        return "none"
    return ", ".join(f"({lo:.2f}, {hi:.2f})" for lo, hi in b.conflict)
