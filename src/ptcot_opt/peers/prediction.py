"""Short-term predictions of BlueSky aircraft as ptcot trajectories (piecewise constant
acceleration in a plane).

* ``"state"``: straight flight at the current ground velocity (BlueSky's state-based
  prediction).
* ``"target"``: what BlueSky's own kinematics will do with the commands it flies now: turn
  towards the selected track at its bank angle's rate (``g tan φ / V``, the shorter way) and
  change speed towards the selected speed at ``axmax``, both at once, then fly straight. The
  turn is cut into pieces of at most :data:`PIECE` seconds, each at the constant acceleration of
  its middle (the centripetal ``V ω`` plus the along-track ``±axmax``); a piece's position error
  against the exact arc is below ``V ω² h³ / 24`` (under a metre for an airliner's 4 s piece).

The target track and speed are BlueSky's selected values (``traf.aporasas.trk`` and ``.tas``:
the autopilot's, or the resolution's while it is active), which an ADS-B target-state report
also carries.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..kinematics import Trajectory

__all__ = ["PIECE", "target_trajectory"]

FloatArray = NDArray[np.float64]

#: Longest piece (s) of a predicted turn.
PIECE = 4.0


def target_trajectory(
    p: ArrayLike,
    v: ArrayLike,
    turn_deg: float,
    speed_target: float,
    turn_rate: float,
    ax_max: float,
    *,
    name: str = "",
) -> Trajectory:
    """The ``"target"`` prediction in a plane: from position ``p`` and plane velocity ``v``,
    turn by ``turn_deg`` (compass sense: > 0 clockwise, i.e. to the right) at ``turn_rate``
    (rad/s, at the current speed; BlueSky's rate follows the speed, ``ω V = g tan φ``), reach
    ``speed_target`` at ``ax_max`` (m/s²), then fly straight."""
    p0 = np.asarray(p, dtype=float)
    v0 = np.asarray(v, dtype=float)
    V0 = float(np.hypot(*v0))
    dpsi = -math.radians(float(turn_deg))  # plane angles are counter-clockwise
    lat_acc = turn_rate * V0  # g tan(bank): constant along the turn
    dv = float(speed_target) - V0
    t_spd = abs(dv) / ax_max if ax_max > 0.0 else 0.0
    a_long = math.copysign(ax_max, dv) if t_spd > 0.0 else 0.0
    if V0 <= 1e-9:
        return Trajectory(np.array([0.0, math.inf]), p0[None], v0[None], np.zeros((1, 2)), name)

    def speed(t: float) -> float:
        return V0 + a_long * min(t, t_spd)

    # heading over time: dpsi/dt = sign * lat_acc / V(t), integrated exactly per speed phase
    sign = math.copysign(1.0, dpsi) if dpsi != 0.0 else 0.0

    def heading_gain(t: float) -> float:
        """|heading change| after t seconds of turning."""
        if lat_acc <= 0.0:
            return 0.0
        t1 = min(t, t_spd)
        if a_long != 0.0 and t1 > 0.0:
            g1 = lat_acc / a_long * math.log(speed(t1) / V0)
        else:
            g1 = lat_acc / V0 * t1
        return g1 + lat_acc / speed(t_spd) * max(t - t_spd, 0.0)

    # turn duration: the time at which the heading change reaches |dpsi|
    t_turn = 0.0
    if sign != 0.0 and lat_acc > 0.0:
        lo, hi = 0.0, 1.0
        while heading_gain(hi) < abs(dpsi):
            hi *= 2.0
            if hi > 1e6:
                break
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if heading_gain(mid) < abs(dpsi):
                lo = mid
            else:
                hi = mid
        t_turn = hi
    t_end = max(t_turn, t_spd)
    if t_end <= 0.0:
        return Trajectory(np.array([0.0, math.inf]), p0[None], v0[None], np.zeros((1, 2)), name)
    cuts = sorted({0.0, t_turn, t_spd, t_end})
    times: list[float] = [0.0]
    for a, b in itertools.pairwise(cuts):
        k = max(1, math.ceil((b - a) / PIECE))
        times.extend(a + (b - a) * (m + 1) / k for m in range(k))
    t = np.array(times)
    psi0 = math.atan2(v0[1], v0[0])
    acc = np.empty((t.size - 1, 2))
    for k in range(t.size - 1):
        tm = 0.5 * (t[k] + t[k + 1])
        psi = psi0 + sign * min(heading_gain(tm), abs(dpsi))
        u = np.array([math.cos(psi), math.sin(psi)])
        n = np.array([-u[1], u[0]])
        turning = tm < t_turn
        acc[k] = (a_long if tm < t_spd else 0.0) * u + (sign * lat_acc if turning else 0.0) * n
    # after its last breakpoint a Trajectory keeps its last velocity: the straight tail
    return Trajectory.from_controls(p0, v0, t, acc, name=name)
