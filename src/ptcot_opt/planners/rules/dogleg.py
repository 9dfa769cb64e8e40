"""The thesis's dog-leg, once: its geometry, its timing rule and its turn side (§4.2).

Used by ``thesis-position`` (which searches the turn time ``t1``), ``thesis-position-smooth``
(which smooths its control polygon) and by the optimisers' warm starts. The rule (reverse-
engineered from Table 5.3; ``formulations/thesis-position.md``):

.. math::

    t_2 &= t_{ip} \\text{ if the nominal paths meet at distance 0, else } t_a \\\\
    s(t_3) - s(t_2) &= 2(1 - \\cos Δθ)\\,(s(t_a) - s(t_1)), \\qquad
    s(t_4) - s(t_3) = s(t_2) - s(t_1)

with ``s`` the nominal arc length; each leg flies the nominal velocity and acceleration
rotated by the leg's heading change (eq. 4.4, 4.9). :func:`turn_side` is the thesis's side
rule (Fig 4.2); :func:`setup` prepares one encounter and side; :meth:`DoglegSetup.evaluate`
tests turn times exactly (vectorised); :func:`build` makes the trajectory and its control
points; :func:`dogleg` does all of it for one turn time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...detection._core import solve_windows
from ...detection.single import detect
from ...geometry import rotation, wrap_deg
from ...kinematics import Segment, Trajectory
from ...planning import Encounter, Limits, Status

__all__ = ["DoglegSetup", "build", "dogleg", "setup", "turn_side"]

FloatArray = NDArray[np.float64]

_IP_TOL = 1e-6  # relative to rU + rT: "the nominal paths meet at distance 0"


# --------------------------------------------------------------------------- geometry
def turn_side(encounter: Encounter, t: float = 0.0) -> tuple[str, float, str]:
    """The thesis's turn side (§4.2, Fig 4.2): ``(side, θ_rel in degrees, reason)``.

    θ_rel is the quadrant-correct bearing of the target relative to the UAV's heading at time
    ``t`` (``atan2(yT - yU, xT - xU) - ψ_U``, wrapped to (-180, 180]); positive (target on the
    left) turns left. The thesis prints ``atan((yT - yU)/(xT - xU))``, which is the same angle
    when the UAV flies east (ψ_U = 0) with the target ahead (xT > xU), as in Table 5.1 cases
    1-4; it ignores the heading and the quadrant otherwise (case 5 gives 68.2° printed against
    our +20.2°, both "left"). A target exactly on the track line (θ_rel = 0 or 180°) is decided
    by its bearing at the nominal closest approach, and a true head-on geometry turns left.
    """
    own, intr = encounter.own, encounter.intruder
    pu, vu = own.state_at(t)
    pt, _ = intr.state_at(t)
    psi = math.atan2(vu[1], vu[0])
    d = pt - pu
    rel = wrap_deg(math.degrees(math.atan2(d[1], d[0]) - psi))
    if abs(rel) > 1e-9 and abs(abs(rel) - 180.0) > 1e-9:
        side = "left" if rel > 0 else "right"
        where = "left" if rel > 0 else "right"
        return (
            side,
            rel,
            f"target bearing {rel:+.2f}° relative to the UAV heading at t={t:g} s "
            f"(on its {where}): turn {side} (θ_rel {'>' if rel > 0 else '<'} 0, Fig 4.2)",
        )
    c = encounter.conflict()
    tc = c.t_min_separation
    pu2, vu2 = own.state_at(tc)
    pt2, _ = intr.state_at(tc)
    d2 = pt2 - pu2
    cross = vu2[0] * d2[1] - vu2[1] * d2[0]
    side = "right" if cross < 0 else "left"
    return (
        side,
        rel,
        f"target on the track line at t={t:g} s (θ_rel = {rel:.0f}°); at the nominal closest "
        f"approach (t={tc:.2f} s) it is on the {'right' if cross < 0 else 'left'}"
        f"{' (head-on: left by convention)' if cross == 0 else ''}: turn {side}",
    )


@dataclass(frozen=True, slots=True)
class DoglegSetup:
    """Everything the candidate evaluation needs, for one encounter and one turn side."""

    p0: FloatArray
    v0: FloatArray
    a0: FloatArray
    pT: FloatArray
    vT: FloatArray
    aT: FloatArray
    speed0: float
    along_acc: float  # along-track acceleration (m/s²): the nominal path is a straight line
    R: float  # planning separation rU + rT + margin
    H: float
    t_a: float
    t_b: float
    t_ip: float
    t2: float
    dth: float  # signed heading change (rad)
    K: float  # 2 (1 - cos Δθ)
    rot1: FloatArray = field(repr=False)
    rot3: FloatArray = field(repr=False)

    # nominal arc length and its inverse (speed V0 + α t > 0 on the times used)
    def s(self, t: FloatArray) -> FloatArray:
        return self.speed0 * t + 0.5 * self.along_acc * t * t

    def s_inv(self, sigma: FloatArray) -> FloatArray:
        disc = self.speed0**2 + 2.0 * self.along_acc * sigma
        return 2.0 * sigma / (self.speed0 + np.sqrt(np.maximum(disc, 0.0)))

    def n_pos(self, t: FloatArray) -> FloatArray:
        tt = t[..., None]
        return self.p0 + self.v0 * tt + 0.5 * self.a0 * tt * tt

    def n_vel(self, t: FloatArray) -> FloatArray:
        return self.v0 + self.a0 * t[..., None]

    def t_pos(self, t: FloatArray) -> FloatArray:
        tt = t[..., None]
        return self.pT + self.vT * tt + 0.5 * self.aT * tt * tt

    def t_vel(self, t: FloatArray) -> FloatArray:
        return self.vT + self.aT * t[..., None]

    def lipschitz(self) -> float:
        """Bound on |∂U(t; t1)/∂t1| over every t: the min distance is this Lipschitz in t1."""
        vmax = max(self.speed0, self.speed0 + self.along_acc * self.t2)
        return 4.0 * math.sin(abs(self.dth) / 2.0) * (1.0 + self.K) * vmax

    def times(self, t1: FloatArray) -> tuple[FloatArray, FloatArray]:
        s1 = self.s(t1)
        s2 = float(self.s(np.array(self.t2)))
        sa = float(self.s(np.array(self.t_a)))
        t3 = self.s_inv(s2 + self.K * (sa - s1))
        t4 = self.s_inv(self.s(t3) + (s2 - s1))
        return t3, t4

    def legs(self, t1: FloatArray) -> dict[str, FloatArray]:
        """Breakpoints, start positions, velocities and accelerations of the five legs."""
        t2 = np.full_like(t1, self.t2)
        t3, t4 = self.times(t1)
        U1 = self.n_pos(t1)
        U2 = U1 + (self.n_pos(t2) - U1) @ self.rot1.T
        U3 = U2 + self.n_pos(t3) - self.n_pos(t2)
        U4 = U3 + (self.n_pos(t4) - self.n_pos(t3)) @ self.rot3.T
        zero = np.zeros_like(t1)
        a1 = self.a0 @ self.rot1.T
        a3 = self.a0 @ self.rot3.T
        n = t1.size
        return {
            "t": np.stack([zero, t1, t2, t3, t4], axis=1),
            "p": np.stack([np.broadcast_to(self.p0, (n, 2)), U1, U2, U3, U4], axis=1),
            "v": np.stack(
                [
                    np.broadcast_to(self.v0, (n, 2)),
                    self.n_vel(t1) @ self.rot1.T,
                    self.n_vel(t2),
                    self.n_vel(t3) @ self.rot3.T,
                    self.n_vel(t4),
                ],
                axis=1,
            ),
            "a": np.stack(
                [
                    np.broadcast_to(self.a0, (n, 2)),
                    np.broadcast_to(a1, (n, 2)),
                    np.broadcast_to(self.a0, (n, 2)),
                    np.broadcast_to(a3, (n, 2)),
                    np.broadcast_to(self.a0, (n, 2)),
                ],
                axis=1,
            ),
        }

    def evaluate(self, t1: FloatArray) -> tuple[NDArray[np.bool_], FloatArray]:
        """Exact test of candidates ``t1``: (clear, minimum distance over [0, H])."""
        L = self.legs(t1)
        starts = L["t"]  # (n, 5)
        ends = np.concatenate([starts[:, 1:], np.full((t1.size, 1), self.H)], axis=1)
        ends = np.minimum(ends, self.H)
        live = ends > starts
        T = np.where(live, ends - starts, 1.0)
        ts = starts.ravel()
        P = L["p"].reshape(-1, 2) - self.t_pos(ts)
        V = L["v"].reshape(-1, 2) - self.t_vel(ts)
        A = L["a"].reshape(-1, 2) - self.aT
        sol = solve_windows(P, V, A, np.full(ts.size, self.R), T.ravel())
        bad = (sol.n.reshape(t1.size, 5) > 0) & live
        dmin = np.where(live, sol.dmin.reshape(t1.size, 5), np.inf).min(axis=1)
        return ~bad.any(axis=1), dmin


def setup(encounter: Encounter, limits: Limits, dth: float) -> DoglegSetup | tuple[Status, str]:
    """Precompute the search; otherwise ``(status, reason)``: why the command cannot be applied
    (``infeasible`` only with a proof, ``not-found`` for a limitation of the command)."""
    own, intr = encounter.own, encounter.intruder
    v0, a0 = own.v, own.a
    speed0 = float(np.hypot(*v0))
    u = v0 / speed0
    cross = float(u[0] * a0[1] - u[1] * a0[0])
    if abs(cross) > 1e-9 * max(1.0, float(np.hypot(*a0))):
        return Status.NOT_FOUND, (
            "the position change command needs a straight nominal path: the UAV's "
            f"acceleration has a cross-track component ({cross:.3g} m/s²): not handled"
        )
    along = float(u @ a0)
    R = encounter.required_separation + limits.margin
    H = encounter.horizon
    c = detect(own, intr, H, separation=R)
    if not c.intervals:
        return Status.NOT_FOUND, (
            f"the nominal flight has no conflict with the planning separation {R:g} m: "
            "no dog-leg to plan"
        )
    t_a, t_b = c.intervals[0]
    if t_a <= 0.0:
        return Status.INFEASIBLE, (
            f"proof: the circles (separation {R:g} m) already overlap at t = 0, before any "
            "turn can act"
        )
    if limits.reaction_time >= t_a:
        return Status.INFEASIBLE, (
            f"proof: the conflict starts at t_a={t_a:.4g} s, not after "
            f"reaction_time={limits.reaction_time:g} s, and the nominal flight cannot change "
            "before it (eq. 4.18)"
        )
    t_ip = math.nan
    if c.min_separation <= _IP_TOL * R and t_a <= c.t_min_separation <= t_b:
        t_ip = float(c.t_min_separation)
    t2 = t_ip if math.isfinite(t_ip) else t_a
    K = 2.0 * (1.0 - math.cos(dth))
    S = DoglegSetup(
        p0=own.p,
        v0=v0,
        a0=a0,
        pT=intr.p,
        vT=intr.v,
        aT=intr.a,
        speed0=speed0,
        along_acc=along,
        R=R,
        H=H,
        t_a=float(t_a),
        t_b=float(t_b),
        t_ip=t_ip,
        t2=float(t2),
        dth=dth,
        K=K,
        rot1=rotation(dth),
        rot3=rotation(-dth),
    )
    if along < 0.0:
        # the speed must stay positive until the latest possible rejoin t4 (from t1 = 0)
        s_needed = float(S.s(np.array(S.t2))) * (2.0 + K)
        if speed0**2 + 2.0 * along * s_needed <= 0.0:
            return Status.NOT_FOUND, (
                "the UAV decelerates to a stop before the manoeuvre could end "
                f"(along-track acceleration {along:.3g} m/s²): not handled"
            )
    return S


# --------------------------------------------------------------------------- the trajectory
def build(S: DoglegSetup, t1: float, encounter: Encounter) -> tuple[Trajectory, dict[str, Any]]:
    L = S.legs(np.array([t1]))
    t = L["t"][0]
    p, v, a = L["p"][0], L["v"][0], L["a"][0]
    ends = [*t[1:], math.inf]
    segs = [
        Segment(float(t[k]), float(ends[k]), tuple(p[k]), tuple(v[k]), tuple(a[k]))
        for k in range(5)
    ]
    traj = Trajectory.from_segments(segs, name=encounter.own.name)
    t3, t4 = float(t[3]), float(t[4])
    U4 = p[4]
    u = S.v0 / S.speed0
    st4 = float((U4 - S.p0) @ u)  # along-track station of U'4
    goal = encounter.goal_point
    sg = float((goal - S.p0) @ u)
    if sg > st4 + 1e-9:
        t5 = float(S.s_inv(np.array(S.s(np.array(t4)) + (sg - st4))))
        goal_note = ""
    else:
        t5 = t4 + (S.t2 - t1)
        goal_note = "the goal lies before the rejoin point; U'5 is one Δt12 after U'4"
    U5 = traj.position(t5)
    s1, s2 = float(S.s(np.array(t1))), float(S.s(np.array(S.t2)))
    info = {
        "t3": t3,
        "t4": t4,
        "t5": t5,
        "points": [p[0], p[1], p[2], p[3], p[4], U5],
        "max_deviation": (s2 - s1) * math.sin(abs(S.dth)),
        "delay": (float(S.s(np.array(t4))) - st4) / float(S.speed0 + S.along_acc * t4),
        "goal_note": goal_note,
    }
    return traj, info


def dogleg(
    encounter: Encounter,
    side: str,
    t1: float,
    *,
    delta_theta_deg: float = 45.0,
    limits: Limits | None = None,
) -> Trajectory | None:
    """The dog-leg turning to ``side`` ("left" or "right") at ``t1`` by the thesis's timing,
    or None where the command does not apply (no conflict, a curved nominal path, ...)."""
    lim = encounter.limits if limits is None else limits
    dth = math.radians(delta_theta_deg) * (1.0 if side == "left" else -1.0)
    S = setup(encounter, lim, dth)
    if isinstance(S, tuple):
        return None
    return build(S, float(min(max(t1, 0.0), S.t2)), encounter)[0]
