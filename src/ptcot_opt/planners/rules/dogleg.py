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

The same dog-leg serves the pairwise loop (:mod:`.pairwise`): :func:`setup_problem` cuts it
into a straight stretch of a path already flown (a :class:`~.targets.Problem`, from its
``t0``), timed by the conflict with the problem's first target and tested against all of its
targets (intruders, Traffic, zones as stationary circles); :func:`problem_side` is the side
rule for any target.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..._types import FloatArray
from ...detection._core import solve_windows
from ...detection.single import detect
from ...geometry import rotation, wrap_deg
from ...kinematics import Segment, Trajectory
from ...planning import Encounter, Limits, Status
from .targets import Problem, Target, encounter_problem, first_conflict, own_state

__all__ = [
    "DoglegSetup",
    "build",
    "dogleg",
    "problem_side",
    "setup",
    "setup_problem",
    "turn_side",
]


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

    def closest() -> tuple[float, FloatArray, FloatArray, FloatArray]:
        tc = encounter.conflict().t_min_separation
        pu2, vu2 = own.state_at(tc)
        pt2, _ = intr.state_at(tc)
        return tc, pu2, vu2, pt2

    return _bearing_rule(pu, vu, pt, t, closest)


def _relative_bearing(pu: FloatArray, vu: FloatArray, pt: FloatArray) -> tuple[float, bool]:
    """θ_rel (degrees, (-180, 180]): the bearing of ``pt`` from ``pu`` relative to the heading
    of ``vu``; and whether it is off the track line (neither dead ahead nor behind)."""
    psi = math.atan2(vu[1], vu[0])
    d = pt - pu
    rel = wrap_deg(math.degrees(math.atan2(d[1], d[0]) - psi))
    return rel, abs(rel) > 1e-9 and abs(abs(rel) - 180.0) > 1e-9


def _bearing_rule(
    pu: FloatArray,
    vu: FloatArray,
    pt: FloatArray,
    t: float,
    closest: Callable[[], tuple[float, FloatArray, FloatArray, FloatArray]],
) -> tuple[str, float, str]:
    rel, off_track = _relative_bearing(pu, vu, pt)
    if off_track:
        side = "left" if rel > 0 else "right"
        where = "left" if rel > 0 else "right"
        return (
            side,
            rel,
            f"target bearing {rel:+.2f}° relative to the UAV heading at t={t:g} s "
            f"(on its {where}): turn {side} (θ_rel {'>' if rel > 0 else '<'} 0, Fig 4.2)",
        )
    tc, pu2, vu2, pt2 = closest()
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


def problem_side(problem: Problem, target: Target | None = None) -> tuple[str, float, str]:
    """The side rule for ``target`` (default: the problem's first) at ``problem.t0``.

    A moving target (an intruder) gets the thesis's rule (:func:`turn_side`: towards the side
    it is on, which passes behind it), its closest approach taken on ``problem.base``. A
    stationary target (a zone) has no behind: the dog-leg turns away from its centre, the
    side of the smaller detour (our extension; a centre on the track line turns left).
    """
    tg = problem.primary if target is None else target
    t0 = problem.t0
    pu, vu, _ = own_state(problem)
    pt, _ = tg.state(np.array(t0))
    if tg.stationary:
        rel, off_track = _relative_bearing(pu, vu, pt)
        if off_track:
            side = "right" if rel > 0 else "left"
            where = "left" if rel > 0 else "right"
            return (
                side,
                rel,
                f"{tg.name} ({tg.kind}, stationary) lies at {rel:+.2f}° from the heading at "
                f"t={t0:g} s (on the {where}): turn {side}, away from it",
            )
        return "left", rel, f"{tg.name} (stationary) dead ahead at t={t0:g} s: turn left"

    def closest() -> tuple[float, FloatArray, FloatArray, FloatArray]:
        c = detect(problem.base, tg.trajectory, problem.horizon, separation=tg.R)
        tc = float(c.t_min_separation)
        p2 = problem.base.position(tc)
        v2 = problem.base.velocity(tc)
        q2, _ = tg.state(np.array(tc))
        return tc, p2, v2, q2

    side, rel, reason = _bearing_rule(pu, vu, pt, t0, closest)
    return side, rel, f"{tg.name}: {reason}"


@dataclass(frozen=True, slots=True)
class DoglegSetup:
    """Everything the candidate evaluation needs, for one problem and one turn side.

    The dog-leg starts at ``t0`` (0 for the thesis's encounter) from the own state ``p0, v0,
    a0`` on a straight path; ``s`` is the arc length flown from ``t0``. ``t_a, t_b, t_ip`` are
    the conflict with the first target on that path and ``R`` its planning separation; every
    target in ``targets`` is tested.
    """

    p0: FloatArray
    v0: FloatArray
    a0: FloatArray
    speed0: float
    along_acc: float  # along-track acceleration (m/s²): the nominal path is a straight line
    R: float  # planning separation of the first target: rU + rT + margin
    H: float
    t_a: float
    t_b: float
    t_ip: float
    t2: float
    dth: float  # signed heading change (rad)
    K: float  # 2 (1 - cos Δθ)
    rot1: FloatArray = field(repr=False)
    rot3: FloatArray = field(repr=False)
    targets: tuple[Target, ...] = ()
    t0: float = 0.0

    # nominal arc length from t0 and its inverse (speed V0 + α τ > 0 on the times used)
    def s(self, t: FloatArray) -> FloatArray:
        tau = t - self.t0
        return self.speed0 * tau + 0.5 * self.along_acc * tau * tau

    def s_inv(self, sigma: FloatArray) -> FloatArray:
        disc = self.speed0**2 + 2.0 * self.along_acc * sigma
        return self.t0 + 2.0 * sigma / (self.speed0 + np.sqrt(np.maximum(disc, 0.0)))

    def n_pos(self, t: FloatArray) -> FloatArray:
        tt = (t - self.t0)[..., None]
        return self.p0 + self.v0 * tt + 0.5 * self.a0 * tt * tt

    def n_vel(self, t: FloatArray) -> FloatArray:
        return self.v0 + self.a0 * (t - self.t0)[..., None]

    def lipschitz(self) -> float:
        """Bound on |∂U(t; t1)/∂t1| over every t: the min distance is this Lipschitz in t1."""
        vmax = max(self.speed0, self.speed0 + self.along_acc * (self.t2 - self.t0))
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
        start = np.full_like(t1, self.t0)
        a1 = self.a0 @ self.rot1.T
        a3 = self.a0 @ self.rot3.T
        n = t1.size
        return {
            "t": np.stack([start, t1, t2, t3, t4], axis=1),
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
        """Exact test of candidates ``t1`` over ``[t0, H]``: (clear of every target, the
        minimum distance to each target, shape (n, targets))."""
        L = self.legs(t1)
        starts = L["t"]  # (n, 5)
        ends = np.concatenate([starts[:, 1:], np.full((t1.size, 1), self.H)], axis=1)
        ends = np.minimum(ends, self.H)
        clear = np.ones(t1.size, dtype=bool)
        dmin = np.empty((t1.size, len(self.targets)))
        for k, tg in enumerate(self.targets):
            rows = tg.rows(starts, ends, L["p"], L["v"], L["a"])
            W = rows.live.shape[1]
            sol = solve_windows(rows.P, rows.V, rows.A, np.full(rows.T.size, tg.R), rows.T)
            bad = (sol.n.reshape(t1.size, W) > 0) & rows.live
            dmin[:, k] = np.where(rows.live, sol.dmin.reshape(t1.size, W), np.inf).min(axis=1)
            clear &= ~bad.any(axis=1)
        return clear, dmin

    @property
    def separations(self) -> FloatArray:
        """Each target's planning separation (m)."""
        return np.array([tg.R for tg in self.targets])


def setup(encounter: Encounter, limits: Limits, dth: float) -> DoglegSetup | tuple[Status, str]:
    """Precompute the search; otherwise ``(status, reason)``: why the command cannot be applied
    (``infeasible`` only with a proof, ``not-found`` for a limitation of the command)."""
    return setup_problem(encounter_problem(encounter, limits), limits, dth)


def setup_problem(problem: Problem, limits: Limits, dth: float) -> DoglegSetup | tuple[Status, str]:
    """:func:`setup` for a :class:`~.targets.Problem`: the dog-leg cut into ``problem.base``
    from ``problem.t0``, timed by its first target, tested against all its targets.

    From ``t0 > 0`` a refusal is always ``not-found`` (a proof about one stretch of a path is
    no proof about the situation)."""
    t0, H = problem.t0, problem.horizon
    first = problem.primary
    p0, v0, a0 = own_state(problem)
    speed0 = float(np.hypot(*v0))
    u = v0 / speed0
    cross = float(u[0] * a0[1] - u[1] * a0[0])
    if abs(cross) > 1e-9 * max(1.0, float(np.hypot(*a0))):
        return Status.NOT_FOUND, (
            "the position change command needs a straight nominal path: the UAV's "
            f"acceleration has a cross-track component ({cross:.3g} m/s²): not handled"
        )
    along = float(u @ a0)
    R = first.R
    found = first_conflict(
        problem,
        command="dog-leg",
        act="turn",
        none=f"the {'nominal flight' if t0 == 0.0 else 'path'} has no conflict with "
        f"{'the planning separation' if t0 == 0.0 else first.name + ' at'} {R:g} m: "
        "no dog-leg to plan",
    )
    if isinstance(found, tuple):
        return found
    c, t_a, t_b = found.conflict, found.t_a, found.t_b
    proven = Status.INFEASIBLE if t0 == 0.0 else Status.NOT_FOUND
    if max(limits.reaction_time, t0) >= t_a:
        return proven, (
            f"{'proof: ' if t0 == 0.0 else ''}the conflict starts at t_a={t_a:.4g} s, not "
            f"after reaction_time={limits.reaction_time:g} s"
            + (f" and t0={t0:.4g} s" if t0 > 0.0 else "")
            + ", and the nominal flight cannot change before it (eq. 4.18)"
        )
    t_ip = math.nan
    if c.min_separation <= _IP_TOL * R and t_a <= c.t_min_separation <= t_b:
        t_ip = float(c.t_min_separation)
    t2 = t_ip if math.isfinite(t_ip) else t_a
    K = 2.0 * (1.0 - math.cos(dth))
    S = DoglegSetup(
        p0=p0,
        v0=v0,
        a0=a0,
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
        targets=problem.targets,
        t0=t0,
    )
    if along < 0.0:
        # the speed must stay positive until the latest possible rejoin t4 (from t1 = t0)
        s_needed = float(S.s(np.array(S.t2))) * (2.0 + K)
        if speed0**2 + 2.0 * along * s_needed <= 0.0:
            return Status.NOT_FOUND, (
                "the UAV decelerates to a stop before the manoeuvre could end "
                f"(along-track acceleration {along:.3g} m/s²): not handled"
            )
    return S


# --------------------------------------------------------------------------- the trajectory
def build(S: DoglegSetup, t1: float, problem: Problem) -> tuple[Trajectory, dict[str, Any]]:
    """The dog-leg turning at ``t1`` as a whole trajectory (``problem.base`` before ``t0``)
    and its control points, times, deviation and delay."""
    L = S.legs(np.array([t1]))
    t = L["t"][0]
    p, v, a = L["p"][0], L["v"][0], L["a"][0]
    ends = [*t[1:], math.inf]
    t_rel = t - S.t0 if S.t0 > 0.0 else t  # a trajectory starts at 0: the legs since t0
    e_rel = [e - S.t0 for e in ends] if S.t0 > 0.0 else ends
    segs = [
        Segment(float(t_rel[k]), float(e_rel[k]), tuple(p[k]), tuple(v[k]), tuple(a[k]))
        for k in range(5)
        if ends[k] > t[k]  # an empty first leg (t1 = t0) is dropped
    ]
    traj = problem.splice(Trajectory.from_segments(segs, name=problem.name))
    t3, t4 = float(t[3]), float(t[4])
    U4 = p[4]
    u = S.v0 / S.speed0
    st4 = float((U4 - S.p0) @ u)  # along-track station of U'4
    goal = np.asarray(problem.goal)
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
        "delay": (float(S.s(np.array(t4))) - st4) / float(S.speed0 + S.along_acc * (t4 - S.t0)),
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
    problem = encounter_problem(encounter, lim)
    S = setup_problem(problem, lim, dth)
    if isinstance(S, tuple):
        return None
    return build(S, float(min(max(t1, 0.0), S.t2)), problem)[0]
