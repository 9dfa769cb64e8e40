"""Proofs that no speed change clears a hazard (§4.4; ``formulations/thesis-speed.md`` §4):
what makes thesis-speed's ``infeasible`` honest.

Every profile of a branch (or, in a situation, every chain of speed changes) flies an
along-track distance between the nominal profile and the extreme one (the largest increment
from ``t_min`` up to the speed limit, then held), so an overlap window in which neither side of
the circle is reachable within that envelope blocks them all
(:func:`~ptcot_opt.planners.along_track.envelope_gaps`, shared with qp-speed).
"""

from __future__ import annotations

import numpy as np

from ..._types import FloatArray
from ...geometry import nominal_frame
from ...planning import Limits
from ...situation import Situation
from ..along_track import Profile, envelope_gaps, held_ramp, proof_tolerance
from .speed_setup import SpeedSetup, increments
from .targets import situation_targets

__all__ = ["branch_proof", "speed_profile_proof"]


def branch_proof(S: SpeedSetup, sign: float, a_top: float, t_min: float, v_lim: float) -> str:
    """A proof that no profile of the branch is clear, or "": every profile of the branch
    lies between the nominal and the extreme one (the largest increment from ``t_min`` up to
    the limit, then held), so a window where neither side is reachable blocks them all. One
    target suffices (each is tested in turn); from t = 0 only (``S.t0 == 0``)."""
    V = S.V

    def nominal(t: FloatArray) -> FloatArray:
        return V * t

    extreme = held_ramp(V, 0.0, t_min, a_top, v_lim)
    lower, upper = (nominal, extreme) if sign > 0 else (extreme, nominal)
    for tg in S.targets:
        tol = proof_tolerance(tg.R)
        gaps = envelope_gaps(tg.trajectory, S.p0, S.u, tg.R, S.H, lower, upper, t_fixed=t_min)
        for g in gaps:
            if not g.blocked(tol):
                continue
            lim = "v_max" if sign > 0 else "v_min"
            change = (
                f"{'accelerating' if sign > 0 else 'decelerating'} at {a_top:g} m/s² from "
                f"t_min={t_min:g} s to {lim}={v_lim:g} m/s"
            )
            ext_b = change if sign > 0 else "the nominal speed (this branch never speeds up)"
            ext_a = "the nominal speed (this branch never slows down)" if sign > 0 else change
            who = "" if len(S.targets) == 1 else f" of {tg.name}"
            if not tg.exact:
                who += f" ({tg.model}, no proof about {tg.name} itself)"
            return (
                f"proof: in the overlap window {g.window[0]:.2f}-{g.window[1]:.2f} s the "
                f"circle{who} (separation {tg.R:g} m) cuts the path; passing before it, even "
                f"{ext_b} is {g.before:.3f} m short at t={g.t_before:.2f} s; passing after "
                f"it, even {ext_a} is {g.after:.3f} m too far at t={g.t_after:.2f} s"
            )
    return ""


def speed_profile_proof(situation: Situation, limits: Limits, a_step: float, a_cap: float) -> str:
    """A proof that no speed profile along the nominal path avoids some hazard, or "".

    Every plan of thesis-speed in a situation (one or several speed changes, each with an
    increment up to the largest ``a_top <= a_cap``, the speed held in ``[v_min, v_max]``, none
    before ``reaction_time``) flies an along-track distance between the two extreme profiles:
    decelerating at ``a_top`` from ``t_min`` to ``v_min`` and accelerating at ``a_top`` to
    ``v_max``. An overlap window of an intruder or a circle zone (exactly, without the
    planning margin; a polygon's enclosing circle proves nothing about the polygon) in which
    neither side is reachable within that envelope (:func:`envelope_gaps`) blocks them all.
    """
    own = situation.own
    if np.any(own.a):
        return ""
    a_top = increments(a_step, a_cap)[-1]
    V = own.speed
    _, u, _ = nominal_frame(own.p, own.v)
    v_lo, v_hi = limits.speed_bounds(V)
    t_min = limits.reaction_time

    def bound(v_lim: float) -> Profile:
        return held_ramp(V, 0.0, t_min, a_top, v_lim)

    exact = [t for t in situation_targets(situation, limits.replace(margin=0.0)) if t.exact]
    for tg in exact:
        gaps = envelope_gaps(
            tg.trajectory, own.p, u, tg.R, situation.horizon, bound(v_lo), bound(v_hi),
            t_fixed=t_min,
        )  # fmt: skip
        for g in gaps:
            if g.blocked(proof_tolerance(tg.R)):
                return (
                    f"proof: no speed profile along the nominal path avoids {tg.name}: in its "
                    f"overlap window {g.window[0]:.2f}-{g.window[1]:.2f} s (separation "
                    f"{tg.R:g} m), passing before it even at {a_top:g} m/s² up to "
                    f"v_max={v_hi:g} m/s from t_min={t_min:g} s is {g.before:.3f} m short at "
                    f"t={g.t_before:.2f} s, and passing after it even at {a_top:g} m/s² down "
                    f"to v_min={v_lo:g} m/s is {g.after:.3f} m too far at t={g.t_after:.2f} s"
                )
    return ""
