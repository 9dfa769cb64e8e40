"""The speed change command's exact test of candidate profiles (§4.4, eq. 3.16 and 3.23).

:func:`setup_problem` reads a :class:`~.targets.Problem` once: the own aircraft's straight
track ``u`` and speed ``V`` from ``t0``, the first target's conflict ``[t_a, t_b]`` (which times
the command), the speed bounds and each target's rounding allowance; or it says why the
command cannot apply (``infeasible`` only with a proof). :class:`SpeedSetup` then tests any
number of candidates ``(t1, t_stop)`` at a signed acceleration at once: the three pieces of
each profile (nominal, change, held) against every target, each window's exact minimum
distance from the real critical points of the squared distance (:func:`window_min`). The
searches (:mod:`.speed_search`) and the command (:mod:`.speed_command`) use it; the rule is
in ``formulations/thesis-speed.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..._types import BoolArray, FloatArray
from ...detection._core import _cubic_points
from ...exceptions import FormulationError
from ...geometry import nominal_frame
from ...planning import Encounter, Limits, Status
from ..along_track import along_name
from .targets import Problem, Target, encounter_problem, first_conflict, own_state

__all__ = [
    "ACCEL_BOUNDS",
    "MAX_INCREMENTS",
    "THESIS_A_CAP",
    "SpeedSetup",
    "increment_cap",
    "increments",
    "setup",
    "setup_problem",
    "window_min",
    "window_min_distance",
]


ACCEL_BOUNDS = ("none", "limits")
"""What ends the increments: nothing but ``a_cap`` (the thesis) or the limits' bound."""
THESIS_A_CAP = 10.0
"""Where the increments end when no acceleration bound applies (m/s², about 1 g): the thesis
gives none (§4.4.1), so this is the end of the rule's search, not a limit of the aircraft; the
plan is judged against :class:`~ptcot_opt.situation.Limits` by ``verify`` (``exceeded``)."""
MAX_INCREMENTS = 1000
"""Most increments one branch tries (a work bound)."""


def increments(a_step: float, a_cap: float) -> tuple[float, ...]:
    """The increments of the acceleration tried in turn (§4.4.1): ``a_step, 2 a_step, ...``
    up to ``a_cap`` (m/s²)."""
    n = math.floor(a_cap / a_step + 1e-9)
    return tuple(a_step * k for k in range(1, n + 1))


def increment_cap(limits: Limits, accel_bound: str, a_step: float, a_cap: float | None) -> float:
    """The largest increment (m/s²) of the speed commands' ``accel_bound`` option.

    ``"none"`` (the thesis, which bounds no acceleration): ``a_cap``, default
    :data:`THESIS_A_CAP`. ``"limits"``: the aircraft's along-track bound
    :attr:`Limits.a_along <ptcot_opt.situation.Limits.a_along>` (``min(a_max, a_long_max)``),
    which ``a_cap`` may only narrow; FormulationError names ``a_step`` when no increment fits
    under it, or too many do (:data:`MAX_INCREMENTS`)."""
    if accel_bound == "none":
        return THESIS_A_CAP if a_cap is None else a_cap
    bound = limits.a_along
    top = bound if a_cap is None else min(a_cap, bound)
    where = f"{along_name(limits)}={bound:g} m/s²" + ("" if a_cap is None else f", a_cap={a_cap:g}")
    if not increments(a_step, top):
        raise FormulationError(
            f"a_step: {a_step:g} m/s² is above the largest increment {top:g} m/s² "
            f"(accel_bound='limits': {where}); no increment to try"
        )
    if top / a_step > MAX_INCREMENTS:
        raise FormulationError(
            f"a_step: {top:g} / {a_step:g} m/s² exceeds {MAX_INCREMENTS} increments "
            f"(accel_bound='limits': {where})"
        )
    return top


@dataclass(frozen=True, slots=True)
class SpeedSetup:
    """One speed-change search: the own aircraft at ``p0`` at time ``t0`` (0 for the thesis's
    encounter) flying ``u`` at speed ``V``; the first target's conflict ``t_a, t_b`` and
    separation ``R``; every target of ``targets`` is tested, with its rounding ``guards``."""

    p0: FloatArray
    v0: FloatArray  # velocity at t0
    u: FloatArray  # unit vector of the track
    V: float  # speed at t0
    R: float  # planning separation of the first target: rU + rT + margin
    H: float
    t_a: float
    t_b: float
    t_cross: float
    v_lo: float
    v_hi: float
    guard: float  # rounding allowance of a computed distance to the first target (m)
    targets: tuple[Target, ...] = ()
    guards: tuple[float, ...] = ()
    t0: float = 0.0

    def evaluate(
        self, t1: FloatArray, t_stop: FloatArray, acc: float
    ) -> tuple[BoolArray, FloatArray, FloatArray]:
        """Exact test of candidates (``t1``, ``t_stop``) at signed acceleration ``acc``:
        (clear over [t0, H] of every target; the minimum distance to the binding target (the
        smallest clearance) and its time)."""
        clear, dmin, tmin, _ = self.evaluate_full(t1, t_stop, acc)
        k = np.argmin(dmin - self.separations, axis=1)
        rows = np.arange(t1.size)
        return clear, dmin[rows, k], tmin[rows, k]

    @property
    def separations(self) -> FloatArray:
        return np.array([tg.R for tg in self.targets])

    def evaluate_full(
        self, t1: FloatArray, t_stop: FloatArray, acc: float
    ) -> tuple[BoolArray, FloatArray, FloatArray, FloatArray]:
        """Per target (columns): the minimum distance over [t0, H], its time and the
        along-track component ``(own - target) · u`` of the relative position there (m),
        which the searches' exclusion bound uses; and whether every target is cleared."""
        n = t1.size
        tau = t_stop - t1
        zero = np.zeros(n)
        s1 = self.V * (t1 - self.t0)
        s2 = s1 + self.V * tau + 0.5 * acc * tau * tau
        v2 = self.V + acc * tau
        starts = np.stack([np.full(n, self.t0), t1, t_stop], axis=1)
        ends = np.minimum(np.stack([t1, t_stop, np.full(n, self.H)], axis=1), self.H)
        own_s = np.stack([zero, s1, s2], axis=1).ravel()
        own_v = np.stack([np.full(n, self.V), np.full(n, self.V), v2], axis=1).ravel()
        own_a = np.tile(np.array([0.0, acc, 0.0]), n)
        p = (self.p0 + own_s[:, None] * self.u).reshape(n, 3, 2)
        v = (own_v[:, None] * self.u).reshape(n, 3, 2)
        a = (own_a[:, None] * self.u).reshape(n, 3, 2)
        m = len(self.targets)
        dmin, tmin, along = np.empty((n, m)), np.empty((n, m)), np.empty((n, m))
        rows = np.arange(n)
        clear = np.ones(n, dtype=bool)
        for j, tg in enumerate(self.targets):
            r = tg.rows(starts, ends, p, v, a)
            W = r.live.shape[1]
            d, tm, rel = window_min(r.P, r.V, r.A, r.T)
            d = np.where(r.live.ravel(), d, np.inf).reshape(n, W)
            k = np.argmin(d, axis=1)
            dmin[:, j] = d[rows, k]
            tmin[:, j] = r.starts[rows, k] + tm.reshape(n, W)[rows, k]
            along[:, j] = (rel @ self.u).reshape(n, W)[rows, k]
            clear &= dmin[:, j] >= tg.R
        return clear, dmin, tmin, along


def window_min_distance(
    P: FloatArray, V: FloatArray, A: FloatArray, T: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Exact minimum of ``|P + V τ + A τ²/2|`` over ``τ`` in ``[0, T]`` per row, and where
    (see :func:`window_min`)."""
    d, tm, _ = window_min(P, V, A, T)
    return d, tm


def window_min(
    P: FloatArray, V: FloatArray, A: FloatArray, T: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Exact minimum of ``|P + V τ + A τ²/2|`` over ``τ`` in ``[0, T]`` per row, where, and
    the vector there (shape (m, 2)).

    The minimum of the distance is at a window end or at a real critical point of the squared
    distance, a cubic (the derivative of the PTCOT quartic, eq. 3.19), solved in closed form by
    the detection core's vectorised solver in the rescaled time ``σ = τ / T``. The distance is
    evaluated as a vector, never through the polynomial, so no digits are lost near ``R``.
    Conflict (``< R`` somewhere in the window) is exactly ``min < R``.
    """
    Vs = V * T[:, None]
    As = A * (T * T)[:, None]
    dot = np.einsum
    d = np.stack(
        [
            dot("ij,ij->i", P, Vs),
            dot("ij,ij->i", Vs, Vs) + dot("ij,ij->i", P, As),
            1.5 * dot("ij,ij->i", Vs, As),
            0.5 * dot("ij,ij->i", As, As),
        ],
        axis=1,
    )
    crit = _cubic_points(d)
    sig = np.concatenate([np.zeros((P.shape[0], 1)), np.ones((P.shape[0], 1)), crit], axis=1)
    sig = np.clip(np.where(np.isfinite(sig), sig, 0.0), 0.0, 1.0)
    x = P[:, 0:1] + Vs[:, 0:1] * sig + 0.5 * As[:, 0:1] * sig * sig
    y = P[:, 1:2] + Vs[:, 1:2] * sig + 0.5 * As[:, 1:2] * sig * sig
    dist = np.sqrt(x * x + y * y)
    k = np.argmin(dist, axis=1)
    rows = np.arange(P.shape[0])
    return dist[rows, k], sig[rows, k] * T, np.stack([x[rows, k], y[rows, k]], axis=1)


def _crossing_time(own_p: FloatArray, own_v: FloatArray, pT: FloatArray, vT: FloatArray) -> float:
    den = float(own_v[0] * vT[1] - own_v[1] * vT[0])
    if abs(den) <= 1e-12 * float(np.hypot(*own_v) * max(1e-300, np.hypot(*vT))):
        return math.nan
    d = pT - own_p
    return float((d[0] * vT[1] - d[1] * vT[0]) / den)


def setup(encounter: Encounter, limits: Limits) -> SpeedSetup | tuple[Status, str]:
    """Precompute the search; otherwise ``(status, reason)``: why the command cannot be applied
    (``infeasible`` only with a proof, ``not-found`` for a limitation of the command)."""
    return setup_problem(encounter_problem(encounter, limits), limits)


def _guard(tg: Target, R: float, p0: FloatArray, v_hi: float, H: float) -> float:
    pT = tg.p[0]
    scale = R + float(np.hypot(*(p0 - pT))) + (v_hi + tg.speed_bound()) * H + tg.acc_bound() * H * H
    return 1e-13 * scale


def setup_problem(problem: Problem, limits: Limits) -> SpeedSetup | tuple[Status, str]:
    """:func:`setup` for a :class:`~.targets.Problem` (the speed change from ``t0`` on the
    straight path of ``problem.base``); from ``t0 > 0`` a refusal is always ``not-found``."""
    t0, H = problem.t0, problem.horizon
    p0, v0, a0 = own_state(problem)
    if float(np.hypot(*a0)) > 0.0:
        return Status.NOT_FOUND, (
            "the speed change command needs a constant-velocity nominal flight (eq. 3.16 with "
            f"a_U = 0 before the command); own.acceleration is {tuple(map(float, a0))}: "
            "not handled"
        )
    first = problem.primary
    _, u, _ = nominal_frame(p0, v0)
    V = math.hypot(*v0)
    R = first.R
    found = first_conflict(
        problem,
        command="speed change",
        act="command",
        none=f"the {'nominal flight' if t0 == 0.0 else 'path'} has no conflict with the "
        f"planning separation {R:g} m: no speed change to plan",
    )
    if isinstance(found, tuple):
        return found
    t_a, t_b = found.t_a, found.t_b
    v_lo, v_hi = limits.speed_bounds(problem.nominal_speed)
    pT, vT = first.state(np.array(t0))
    t_cross = _crossing_time(p0, v0, pT, vT)
    return SpeedSetup(
        p0=p0,
        v0=v0,
        u=u,
        V=V,
        R=R,
        H=H,
        t_a=float(t_a),
        t_b=float(t_b),
        t_cross=t0 + t_cross if math.isfinite(t_cross) else math.nan,
        v_lo=v_lo,
        v_hi=v_hi,
        guard=_guard(first, R, p0, v_hi, H),
        targets=problem.targets,
        guards=tuple(_guard(tg, tg.R, p0, v_hi, H) for tg in problem.targets),
        t0=t0,
    )
