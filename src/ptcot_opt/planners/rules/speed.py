"""The thesis's speed change command (§4.4, Figs 4.14-4.18, eq. 4.16-4.18): speed up or slow down.

The path does not change: the UAV keeps its nominal straight track and only its along-track
acceleration is commanded. The trajectory has (at most) three constant-acceleration pieces

.. math::

    \\ddot s(t) = \\begin{cases} 0 & 0 \\le t < t_1 \\\\ \\pm a & t_1 \\le t < t_{stop} \\\\
    0 & t \\ge t_{stop} \\end{cases}, \\qquad
    v_{new} = V \\pm a\\,(t_{stop} - t_1) \\in [v_{min}, v_{max}]

flown with true kinematics (``s = V t + ½ a t²``, eq. 3.12), built with
:meth:`~ptcot_opt.kinematics.Trajectory.from_controls` and certified like any plan.

The rule (the decisions the text leaves open are argued in ``formulations/thesis-speed.md``
and ``benchmarks/REPRODUCTION.md``, section "speed"):

* **Increment** (§4.4.1-4.4.2): ``a = a_step, 2 a_step, ...`` up to ``a_cap`` (default 1, 2,
  ..., 10 m/s²); the first ``a`` for which some start is clear is used.
* **Limits** (eq. 4.16-4.17, §6.1 "the new velocity after the increment/decrement must not
  exceed the maximum/minimum velocity limit"): the speed is held at ``v_max`` (``v_min``) once
  it reaches it, so the new velocity never exceeds the limit; a branch fails when no clear
  plan exists under that saturated profile.
* **Start** (eq. 4.18 and the position command's backward search, eq. 4.6): ``t1`` is the
  latest time on the grid ``n·step`` in ``[t_min, t_a)`` (``t_min = Limits.reaction_time``)
  whose saturating profile (accelerate at ``a`` from ``t1`` until the limit, then hold) is
  clear over the whole horizon. This is "reading A" of Table 5.4.
* **Stop**: ``t_stop`` is the earliest time on the grid ``t1 + n·step`` (up to the time the
  limit is reached) such that accelerating on ``[t1, t_stop]`` and holding ``v_new``
  afterwards is clear: the smallest speed change with that start.
* **Clear** is the exact PTCOT test of every piece up to the horizon with
  ``rU + rT + margin``. For deceleration this contains the thesis's two overlap tests (§4.4.2):
  ``[t1, t2]`` and ``[t2, t3]`` with ``t2 = t_a`` and ``t3 = t_b`` are sub-windows of it.

Both searches are vectorised branch and bounds over the grid: the along-track position at
the time of a candidate's minimum moves at most ``|v_lim - V|`` per second of ``t1``
(``∂s(t)/∂t1 = -(v(t) - V)``) and ``a (t - t_stop)+`` per second of ``t_stop``, and a shift
``Δ`` along the track keeps the own aircraft inside the circle while
``|Δ| < sqrt(c² + R² - dmin²) - c`` (``c``: the along-track part of the relative position;
:func:`_allowed_shift`), so an unsafe candidate proves its neighbours unsafe too, even at a
near-tangency. The answer equals an exhaustive scan of the grid. The work is bounded
(``MAX_TESTS`` per branch) and the ``time_limit`` is polled; a search stopped early says so.

Before searching, each branch tries a proof that none of its profiles is clear (the reachable
envelope, :func:`envelope_gaps`): ``infeasible`` always comes with a proof in the message; a
search that ends without a plan is ``not-found``. The rule and the proofs are in
``formulations/thesis-speed.md``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from dataclasses import replace as dc_replace
from typing import Any

import numpy as np

from ..._types import BoolArray, FloatArray, IntArray
from ...detection._core import _cubic_points
from ...detection.single import detect
from ...exceptions import FormulationError
from ...geometry import nominal_frame
from ...kinematics import Trajectory
from ...planning import (
    Deadline,
    Encounter,
    Limits,
    Manoeuvre,
    NoManoeuvre,
    Option,
    Options,
    Plan,
    SolveStats,
    Status,
)
from ...situation import Situation
from ..along_track import Profile, envelope_gaps, held_ramp, proof_tolerance
from .pairwise import MAX_ROUNDS_OPTION, Resolver, StepPlan, pairwise_plan
from .targets import (
    Check,
    Problem,
    Target,
    Verdict,
    encounter_check,
    encounter_problem,
    own_state,
    situation_targets,
    targets_check,
)

__all__ = [
    "SpeedChange",
    "ThesisSpeed",
    "check_increments",
    "speed_change",
    "speed_change_on",
    "speed_profile_proof",
    "speed_resolver",
]


BRANCHES = ("auto", "accelerate", "decelerate")
_MAX_INCREMENTS = 1000
_MAX_CANDIDATES = 10**8  # grid points of the start search (n·step stays exact far beyond)
_RETRIES = 4
MAX_TESTS = 250_000
"""Work bound of one branch: exact candidate tests over all its increments and searches."""
_CHUNK = 32_768  # candidates per vectorised evaluation (the deadline is polled in between)


# --------------------------------------------------------------------------- manoeuvre
@dataclass(frozen=True, slots=True)
class SpeedChange(Manoeuvre):
    """A speed change along the nominal path (Figs 4.14-4.17), SI units.

    branch : ``"accelerate"`` or ``"decelerate"``.
    a : magnitude of the commanded along-track acceleration (m/s², true kinematics).
    increments : the increments tested for this branch, in order (the last one is ``a``).
    t1, t_stop : the change lasts from ``t1`` to ``t_stop`` (s); nominal flight before, the
        constant speed ``v_new`` after.
    v_old, v_new : the nominal speed and **the speed after the change** (held from ``t_stop``
        on), m/s: ``v_new = v_old ± a (t_stop - t1)``, within ``[v_min, v_max]``.
    v_limit, at_limit : the speed limit of the branch (``v_max`` or ``v_min``) and whether
        ``v_new`` reached it (the speed is held there, never beyond).
    t_a, t_b : the nominal conflict (with ``rU + rT + margin``); ``t2 = t_a`` (U'2, Fig 4.14)
        and ``t3 = t_b``: the thesis's overlap tests are ``[t1, t2]`` and ``[t2, t3]``.
    t_cross : when the UAV would reach the crossing point of the two nominal paths (NaN if
        they are parallel).
    v_t2 : the speed at ``t2`` (m/s).
    v_thesis, t_read : the thesis's ``v_new`` as measured on this profile under the reading
        that reproduces Table 5.4: the mean speed over ``[t1, t_read]`` with ``t_read = t_a``
        (acceleration); for deceleration ``t_read = t_cross`` (the best stated reading, which
        fits Table 5.7 in 2 of 5 cases only). See REPRODUCTION.md, section "speed".
    t_goal, delay : arrival time at the goal point and the delay against the nominal arrival
        (s; a negative delay is early, ``inf`` if the goal is never reached).
    rejected : why the other branch failed, or why it was not tried.
    min_separation_search : the closest approach of the chosen plan (m, from the search).
    tests : number of exact candidate tests done by the searches.
    """

    kind: str = "speed-change"
    t0: float = 0.0
    hazard: str = ""
    branch: str = "accelerate"
    a: float = math.nan
    increments: tuple[float, ...] = ()
    t1: float = math.nan
    t_stop: float = math.nan
    v_old: float = math.nan
    v_new: float = math.nan
    v_limit: float = math.nan
    at_limit: bool = False
    t_a: float = math.nan
    t_b: float = math.nan
    t2: float = math.nan
    t3: float = math.nan
    t_cross: float = math.nan
    v_t2: float = math.nan
    v_thesis: float = math.nan
    t_read: float = math.nan
    t_goal: float = math.nan
    delay: float = math.nan
    rejected: str = ""
    min_separation_search: float = math.nan
    tests: int = 0
    step: float = 1e-4

    @property
    def speed_change(self) -> float:
        """``v_new - v_old`` (m/s): positive when accelerating."""
        return self.v_new - self.v_old

    def key_times(self) -> dict[str, float]:
        """Label -> time of the points drawn in the plane (Figs 5.13b, 5.18c)."""
        out = {
            "U1 (start)": self.t1,
            "U'2 (t2 = t_a)": self.t2,
            "end of change": self.t_stop,
            "U'5": self.t_goal,
        }
        return {k: v for k, v in out.items() if math.isfinite(v)}


# --------------------------------------------------------------------------- setup
@dataclass(frozen=True, slots=True)
class _Setup:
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
            d, tm, rel = _window_min(r.P, r.V, r.A, r.T)
            d = np.where(r.live.ravel(), d, np.inf).reshape(n, W)
            k = np.argmin(d, axis=1)
            dmin[:, j] = d[rows, k]
            tmin[:, j] = r.starts[rows, k] + tm.reshape(n, W)[rows, k]
            along[:, j] = (rel @ self.u).reshape(n, W)[rows, k]
            clear &= dmin[:, j] >= tg.R
        return clear, dmin, tmin, along

    def search_eval(
        self, t1: FloatArray, t_stop: FloatArray, acc: float
    ) -> tuple[BoolArray, FloatArray, FloatArray, FloatArray]:
        """What the searches need (:func:`_first_clear`): clear, the smallest clearance over
        the targets (m), and per target the allowed shift (:func:`_allowed_shift`) and the
        time of the minimum."""
        clear, dmin, tmin, along = self.evaluate_full(t1, t_stop, acc)
        shift = np.stack(
            [
                _allowed_shift(tg.R, dmin[:, j], along[:, j], self.guards[j])
                for j, tg in enumerate(self.targets)
            ],
            axis=1,
        )
        return clear, (dmin - self.separations).min(axis=1), shift, tmin


def _window_min_distance(
    P: FloatArray, V: FloatArray, A: FloatArray, T: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Exact minimum of ``|P + V τ + A τ²/2|`` over ``τ`` in ``[0, T]`` per row, and where
    (see :func:`_window_min`)."""
    d, tm, _ = _window_min(P, V, A, T)
    return d, tm


def _window_min(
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


def _setup(encounter: Encounter, limits: Limits) -> _Setup | tuple[Status, str]:
    """Precompute the search; otherwise ``(status, reason)``: why the command cannot be applied
    (``infeasible`` only with a proof, ``not-found`` for a limitation of the command)."""
    return _setup_problem(encounter_problem(encounter, limits), limits)


def _guard(tg: Target, R: float, p0: FloatArray, v_hi: float, H: float) -> float:
    pT = tg.p[0]
    scale = R + float(np.hypot(*(p0 - pT))) + (v_hi + tg.speed_bound()) * H + tg.acc_bound() * H * H
    return 1e-13 * scale


def _setup_problem(problem: Problem, limits: Limits) -> _Setup | tuple[Status, str]:
    """:func:`_setup` for a :class:`~.targets.Problem` (the speed change from ``t0`` on the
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
    c = detect(problem.base, first.trajectory, H, separation=R)
    ivs = [iv for iv in c.intervals if iv[1] > t0]
    if not ivs:
        return Status.NOT_FOUND, (
            f"the {'nominal flight' if t0 == 0.0 else 'path'} has no conflict with the "
            f"planning separation {R:g} m: no speed change to plan"
        )
    t_a, t_b = ivs[0]
    if t_a <= t0:
        if t0 == 0.0:
            return Status.INFEASIBLE, (
                f"proof: the circles (separation {R:g} m) already overlap at t = 0, before "
                "any command can act"
            )
        return Status.NOT_FOUND, (
            f"the path already conflicts with {first.name} at t={t0:.4g} s, where this "
            "speed change would start"
        )
    v_lo, v_hi = limits.speed_bounds(problem.nominal_speed)
    pT, vT = first.state(np.array(t0))
    t_cross = _crossing_time(p0, v0, pT, vT)
    return _Setup(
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


# --------------------------------------------------------------------------- envelope proof
def _branch_proof(S: _Setup, sign: float, a_top: float, t_min: float, v_lim: float) -> str:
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


# --------------------------------------------------------------------------- search
@dataclass(frozen=True, slots=True)
class _Found:
    index: int | None  # smallest clear index found, None if none
    evaluated: int
    rounds: int
    best_dmin: float  # the largest score seen: how close a failure came (clearance, m)
    stopped: str = ""  # why the search stopped before it was complete: "work", "time" or ""


Evaluator = Callable[[IntArray], tuple[BoolArray, FloatArray, FloatArray, FloatArray]]


def _allowed_shift(R: float, dmin: FloatArray, along: FloatArray, guard: float) -> FloatArray:
    """The along-track shift ``D`` of the own position at the time ``t*`` of a minimum that
    provably keeps it inside the circle (0 where the candidate is clear).

    With ``r`` the relative position at ``t*`` (``|r| = dmin``, ``c = |r · u|``), a shift
    ``Δ`` along ``u`` gives ``|r + Δ u|² = dmin² + 2 Δ (r·u) + Δ² <= dmin² + 2|Δ| c + Δ²``,
    which stays below ``R²`` while ``|Δ| < sqrt(c² + R² - dmin²) - c``. Across the track
    (``c ≈ 0``, a near-tangent pass) this is ``sqrt(R² - dmin²)``, far more than the margin
    ``R - dmin``: so candidates that miss by a hair still rule out their neighbours. ``dmin``
    and ``c`` are taken ``guard`` larger (rounding)."""
    d = dmin + guard
    c = np.abs(along) + guard
    gap = (R - d) * (R + d)
    return np.where(gap > 0.0, gap / (np.sqrt(c * c + np.maximum(gap, 0.0)) + c), 0.0)


def _first_clear(
    evaluate: Evaluator,
    J: int,
    radius: Callable[[IntArray, FloatArray, FloatArray], FloatArray],
    *,
    budget: int = MAX_TESTS,
    deadline: Deadline | None = None,
) -> _Found:
    """The smallest index ``j`` in ``[0, J)`` whose candidate is clear, exactly on the grid.

    ``evaluate(js)`` gives per index: clear, a score (the smallest clearance over the targets,
    m, reported as how close a failure came), and per target (columns) the allowed shift ``D``
    (:func:`_allowed_shift`) and the time of the minimum; ``radius(js, D, tmin)`` gives, for
    candidates unsafe against a target, how many indices on either side move the own position
    at ``tmin`` by less than ``D``, so are provably unsafe too (a Lipschitz bound); the largest
    radius over the targets is used. Each round
    samples the unknown index intervals, evaluates them at once, drops the proven-unsafe
    indices and every index above the best clear one; the last round has spacing 1, so nothing
    is skipped. The work is bounded: at most ``budget`` candidates are tested, and the
    ``deadline`` is polled between chunks; a search stopped early says why (``stopped``) and
    returns the smallest clear index it found, which is then not proven the smallest.
    """
    if J <= 0:
        return _Found(None, 0, 0, -math.inf)
    lo = np.array([0], dtype=np.int64)
    hi = np.array([J - 1], dtype=np.int64)
    best = J
    best_dmin = -math.inf  # the best score
    spacing = max(1, J // 256)
    evaluated = rounds = 0
    stopped = ""
    while lo.size:
        rounds += 1
        counts = (hi - lo) // spacing + 1
        owner = np.repeat(np.arange(lo.size), counts)
        offs = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
        js = lo[owner] + offs * spacing
        tail = (hi - lo) % spacing != 0
        js = np.concatenate([js, hi[tail]])
        owner = np.concatenate([owner, np.flatnonzero(tail)])
        order = np.lexsort((js, owner))
        js, owner = js[order], owner[order]
        if evaluated + js.size > budget:  # test the most wanted (smallest) indices, then stop
            js = np.sort(js)[: max(budget - evaluated, 0)]
            stopped = "work"
        parts = []
        for c in range(0, js.size, _CHUNK):
            if deadline is not None and deadline.expired():
                stopped = "time"
                break
            parts.append(evaluate(js[c : c + _CHUNK]))
        n_done = sum(p[0].size for p in parts)
        evaluated += n_done
        if n_done:
            clear, score, shift, tmin = (np.concatenate(x) for x in zip(*parts, strict=True))
            best_dmin = max(best_dmin, float(score.max()))
            done = js[:n_done]
            if np.any(clear):
                best = min(best, int(done[clear].min()))
        if stopped:
            break
        rad = np.zeros(js.size, dtype=np.int64)
        for k in range(shift.shape[1]):
            unsafe = ~clear & (shift[:, k] > 0.0)
            if np.any(unsafe):
                r = radius(js[unsafe], shift[unsafe, k], tmin[unsafe, k])
                r_k = np.floor(np.minimum(r * (1.0 - 1e-9), 4.0 * J)).astype(np.int64)
                rad[unsafe] = np.maximum(rad[unsafe], r_k)
        same = owner[1:] == owner[:-1]
        g_lo = js[:-1] + rad[:-1] + 1
        g_hi = js[1:] - rad[1:] - 1
        keep = same & (g_lo <= g_hi)
        lo, hi = g_lo[keep], np.minimum(g_hi[keep], best - 1)
        keep = lo <= hi
        lo, hi = lo[keep], hi[keep]
        spacing = 1 if spacing <= 16 else max(1, spacing // 16)
    return _Found(best if best < J else None, evaluated, rounds, best_dmin, stopped)


def _quad_radius(a: float, lead: FloatArray, m: FloatArray) -> FloatArray:
    """Largest ``δ >= 0`` with ``a (lead + δ) δ <= m`` (``lead >= 0``): the root of the quadratic,
    in the cancellation-free form."""
    if a <= 0.0:
        return np.full(m.shape, np.inf)
    b = a * lead
    return 2.0 * m / (b + np.sqrt(b * b + 4.0 * a * m))


def _latest_start(
    S: _Setup,
    acc: float,
    dv: float,
    step: float,
    t_earliest: float,
    t_latest: float,
    *,
    budget: int = MAX_TESTS,
    deadline: Deadline | None = None,
) -> tuple[float | None, _Found]:
    """Latest grid ``t1 = n·step`` in ``[t_earliest, t_latest)`` with a clear saturating profile.

    Exclusion: between two starts ``x`` and ``y = x ± δ`` the along-track position at the time
    ``t*`` of the minimum moves by at most ``min(a (t* - x + δ)+, dv) δ`` (``∂s(t)/∂t1`` is minus
    the speed deviation, which is at most ``a (t - t1)`` and at most ``dv``).
    """
    n_min = math.ceil(t_earliest / step - 1e-9)
    n_max = math.ceil(t_latest / step - 1e-9) - 1
    J = n_max - n_min + 1
    a = abs(acc)

    def ev(js: IntArray) -> tuple[BoolArray, FloatArray, FloatArray, FloatArray]:
        t1 = ((n_max - js) * step).astype(float)
        return S.search_eval(t1, t1 + dv / a, acc)

    def radius(js: IntArray, m: FloatArray, tmin: FloatArray) -> FloatArray:
        x = (n_max - js) * step
        lead = np.maximum(tmin - x, 0.0)
        return np.maximum(_quad_radius(a, lead, m), m / dv) / step

    found = _first_clear(ev, J, radius, budget=budget, deadline=deadline)
    if found.index is None:
        return None, found
    return float((n_max - found.index) * step), found


def _earliest_stop(
    S: _Setup,
    acc: float,
    dv: float,
    t1: float,
    step: float,
    *,
    budget: int = MAX_TESTS,
    deadline: Deadline | None = None,
) -> tuple[float, _Found]:
    """Earliest grid ``t_stop = t1 + n·step`` (n >= 1) whose profile is clear; the last
    candidate is the saturation time (or the horizon), whose profile the start search cleared.

    Exclusion: ``∂s(t)/∂t_stop = a (t - t_stop)+``, so between stops ``x`` and ``x ± δ`` the
    position at ``t*`` moves by at most ``a (t* - x + δ)+ δ``.
    """
    a = abs(acc)
    t_last = min(t1 + dv / a, S.H)
    J = max(1, math.ceil((t_last - t1) / step - 1e-9))

    def ev(js: IntArray) -> tuple[BoolArray, FloatArray, FloatArray, FloatArray]:
        ts = np.minimum(t1 + (js + 1) * step, t_last).astype(float)
        return S.search_eval(np.full(js.size, t1), ts, acc)

    def radius(js: IntArray, m: FloatArray, tmin: FloatArray) -> FloatArray:
        x = t1 + (js + 1) * step
        return _quad_radius(a, np.maximum(tmin - x, 0.0), m) / step

    found = _first_clear(ev, J, radius, budget=budget, deadline=deadline)
    if found.index is None:  # the saturating profile itself (cleared by the start search)
        return t_last, found
    return float(min(t1 + (found.index + 1) * step, t_last)), found


# --------------------------------------------------------------------------- building
def _trajectory(
    encounter: Encounter | Problem, S: _Setup, t1: float, t_stop: float, acc: float
) -> Trajectory:
    """The speed change (``t1``, ``t_stop``, signed ``acc``) from ``S.t0``, after the
    problem's path up to ``S.t0`` (an encounter's nominal flight)."""
    name = encounter.own.name if isinstance(encounter, Encounter) else encounter.name
    acc_vec = tuple(acc * S.u)
    if t1 > S.t0:
        t, a = [S.t0, t1, t_stop], [(0.0, 0.0), acc_vec]
    else:
        t, a = [S.t0, t_stop], [acc_vec]
    tt = np.array(t) - S.t0 if S.t0 > 0.0 else np.array(t)  # a trajectory starts at 0
    tail = Trajectory.from_controls(S.p0, S.v0, tt, np.array(a), name=name)
    if isinstance(encounter, Encounter) or S.t0 <= 0.0:
        return tail
    return encounter.splice(tail)


def _time_at(s_goal: float, V: float, t1: float, t_stop: float, acc: float) -> float:
    """When the profile reaches along-track station ``s_goal`` (inf if never)."""
    s1 = V * t1
    if s_goal <= s1:
        return s_goal / V
    tau = t_stop - t1
    s2 = s1 + V * tau + 0.5 * acc * tau * tau
    if s_goal <= s2:
        d = s_goal - s1
        disc = V * V + 2.0 * acc * d
        return t1 + 2.0 * d / (V + math.sqrt(max(disc, 0.0)))
    v2 = V + acc * tau
    return math.inf if v2 <= 0.0 else t_stop + (s_goal - s2) / v2


def _speed_at(t: float, V: float, t1: float, t_stop: float, acc: float) -> float:
    return V + acc * (min(max(t, t1), t_stop) - t1)


def _mean_speed(t_read: float, V: float, t1: float, t_stop: float, acc: float) -> float:
    """Mean speed over ``[t1, t_read]`` (the thesis-reading v_new; NaN if t_read <= t1)."""
    if not (math.isfinite(t_read) and t_read > t1):
        return math.nan

    def s(t: float) -> float:
        tau = min(t, t_stop) - t1
        out = V * tau + 0.5 * acc * tau * tau
        return out + (V + acc * (t_stop - t1)) * max(0.0, t - t_stop)

    return (s(t_read) - s(t1)) / (t_read - t1)


def _no_plan(
    status: Status, message: str, nominal: Trajectory, stats: SolveStats | None = None
) -> Plan:
    """A plan without a manoeuvre: ``infeasible`` (a proof is in the message) or
    ``not-found`` (the message says why); it flies ``nominal``."""
    return Plan(
        status=status,
        message=message,
        trajectory=nominal,
        manoeuvre=NoManoeuvre(reason=message),
        certificate=None,
        stats=stats or SolveStats(backend="numpy"),
    )


def _increments(a_step: float, a_cap: float) -> tuple[float, ...]:
    n = math.floor(a_cap / a_step + 1e-9)
    return tuple(a_step * k for k in range(1, n + 1))


def speed_change(
    encounter: Encounter,
    limits: Limits,
    *,
    branch: str,
    a_step: float = 1.0,
    a_cap: float = 10.0,
    step: float = 1e-4,
    rejected: str = "",
    deadline: Deadline | None = None,
    budget: int = MAX_TESTS,
) -> Plan:
    """One branch (``"accelerate"`` or ``"decelerate"``) of the speed change command.

    Returns a ``feasible`` plan with a :class:`SpeedChange` manoeuvre, or a plan without one:
    ``infeasible`` when a proof stands behind it (the message gives it: a limit the nominal
    speed is already at, a conflict before the reaction time, circles overlapping at t = 0,
    or the reachable envelope of the branch, :func:`envelope_gaps`), ``not-found`` when the
    search ended without a clear plan (no clear start for any increment, the work bound
    ``budget`` or the ``deadline`` reached) or the command does not apply. See the module
    docstring for the rule.
    """
    return speed_change_on(
        encounter_problem(encounter, limits),
        limits,
        branch=branch,
        a_step=a_step,
        a_cap=a_cap,
        step=step,
        rejected=rejected,
        deadline=deadline,
        budget=budget,
        check=encounter_check(encounter, limits),
    )


def speed_change_on(
    problem: Problem,
    limits: Limits,
    *,
    branch: str,
    a_step: float = 1.0,
    a_cap: float = 10.0,
    step: float = 1e-4,
    rejected: str = "",
    deadline: Deadline | None = None,
    budget: int = MAX_TESTS,
    check: Check | None = None,
) -> Plan:
    """:func:`speed_change` for a :class:`~.targets.Problem`: the speed change from
    ``problem.t0`` (start ``t1 >= max(reaction_time, t0)``) along the straight path, timed by
    the first target and clear of every target; ``check`` (default
    :func:`~.targets.targets_check`) tests the built trajectory. The envelope proofs are tried
    from ``t0 = 0`` only; from a later ``t0`` every refusal is ``not-found``."""
    check = targets_check(problem) if check is None else check
    own_base = problem.base
    later = problem.t0 > 0.0
    proven = Status.NOT_FOUND if later else Status.INFEASIBLE
    if branch not in ("accelerate", "decelerate"):
        raise FormulationError(f"branch: expected 'accelerate' or 'decelerate', got {branch!r}")
    t0 = time.perf_counter()
    S = _setup_problem(problem, limits)
    if isinstance(S, tuple):
        return _no_plan(S[0], f"{branch}: {S[1]}", own_base)
    sign = 1.0 if branch == "accelerate" else -1.0
    v_lim = S.v_hi if sign > 0 else S.v_lo
    lim_name = "v_max" if sign > 0 else "v_min"
    dv = (v_lim - S.V) * sign
    if dv <= 0.0:
        return _no_plan(
            proven,
            f"{branch}: {'' if later else 'proof: '}the "
            f"{'speed at t0' if later else 'nominal speed'} {S.V:g} m/s is already at or "
            f"beyond {lim_name}={v_lim:g} m/s (eq. {'4.17' if sign > 0 else '4.16'})",
            own_base,
        )
    t_min = max(limits.reaction_time, problem.t0)
    if t_min >= S.t_a:
        return _no_plan(
            proven,
            f"{branch}: {'' if later else 'proof: '}the conflict starts at t_a={S.t_a:.4g} s, "
            f"not after {f't0={t_min:.4g} s' if later else f'reaction_time={t_min:g} s'} "
            "(eq. 4.18: t1 >= t_min), and the nominal flight cannot change before t_min",
            own_base,
        )
    incs = _increments(a_step, a_cap)
    proof = "" if later else _branch_proof(S, sign, incs[-1], t_min, v_lim)
    if proof:
        return _no_plan(
            Status.INFEASIBLE,
            f"{branch}: no profile of this branch (increments up to {incs[-1]:g} m/s², "
            f"speed held at {lim_name}={v_lim:g} m/s) is clear; {proof}",
            own_base,
            SolveStats(backend="numpy", raw_status="envelope proof"),
        )
    if (S.t_a - t_min) / step > _MAX_CANDIDATES:
        return _no_plan(
            Status.NOT_FOUND,
            f"{branch}: step={step:g} s gives more than {_MAX_CANDIDATES:.0e} start candidates "
            f"in [{t_min:g}, {S.t_a:.4g}) s, more than this search takes; use a coarser step",
            own_base,
        )
    t_build = time.perf_counter()
    tests = rounds = 0
    tried: list[float] = []
    closest = -math.inf
    latest = S.t_a
    stopped = ""
    chosen: tuple[float, float, float, Trajectory, Verdict] | None = None
    for a in incs:
        if deadline is not None and deadline.expired():
            stopped = "time"
            break
        tried.append(a)
        acc = sign * a
        latest = S.t_a
        for _ in range(_RETRIES):
            t1, f1 = _latest_start(
                S, acc, dv, step, t_min, latest, budget=budget - tests, deadline=deadline
            )
            tests += f1.evaluated
            rounds += f1.rounds
            closest = max(closest, f1.best_dmin)
            stopped = stopped or f1.stopped
            if t1 is None:
                break
            t_stop, f2 = _earliest_stop(
                S, acc, dv, t1, step, budget=max(budget - tests, 1), deadline=deadline
            )
            tests += f2.evaluated
            rounds += f2.rounds
            stopped = stopped or f2.stopped
            traj = _trajectory(problem, S, t1, t_stop, acc)
            verdict = check(traj)
            chosen = (a, t1, t_stop, traj, verdict)
            if verdict.ok or stopped:
                break
            latest = t1  # the search and the certificate disagree at a tangency: go earlier
        if chosen is not None or stopped:
            break
    t_solve = time.perf_counter()
    stats_kw: dict[str, Any] = {
        "build_time": t_build - t0,
        "solve_time": t_solve - t_build,
        "iterations": tests,
        "backend": "numpy",
        "rounds": rounds,
        "extra": {"increments_tried": list(tried), "step": step, "stopped": stopped},
    }
    why_stopped = {
        "work": f"the search stopped at its work bound of {budget} exact tests",
        "time": deadline.message() if deadline is not None else "",
    }.get(stopped, "")
    if chosen is None:
        inc_text = (
            f"{incs[0]:g}..{incs[-1]:g} m/s² in steps of {a_step:g}"
            if len(incs) > 1
            else f"{a_step:g} m/s²"
        )
        if stopped:
            msg = (
                f"{branch}: {why_stopped} after increments {', '.join(f'{x:g}' for x in tried)}"
                f" m/s² without a clear start (no proof that none exists)"
            )
            raw = f"stopped: {stopped}"
        else:
            msg = (
                f"{branch}: no start t1 in [{t_min:g}, {S.t_a:.4g}) s on the {step:g} s grid is "
                f"clear for any increment a = {inc_text}, with the speed held at "
                f"{lim_name}={v_lim:g} m/s; the best candidate tested "
                + (
                    f"keeps only {closest + S.R:.1f} m < {S.R:.0f} m"
                    if len(S.targets) == 1
                    else f"misses a target by {-closest:.1f} m"
                )
                + " (no proof that no speed change exists)"
            )
            raw = "no clear start"
        return _no_plan(Status.NOT_FOUND, msg, own_base, SolveStats(raw_status=raw, **stats_kw))
    a, t1, t_stop, traj, verdict = chosen
    acc = sign * a
    v_new = S.V + acc * (t_stop - t1)
    at_limit = abs(v_new - v_lim) <= 1e-9 * max(1.0, v_lim)
    if at_limit:
        v_new = v_lim
    s_goal = float((np.asarray(problem.goal) - S.p0) @ S.u)
    t_goal = S.t0 + _time_at(s_goal, S.V, t1 - S.t0, t_stop - S.t0, acc)
    t_read = S.t_a if sign > 0 else S.t_cross
    man = SpeedChange(
        t0=S.t0,
        hazard=problem.primary.name,
        branch=branch,
        a=a,
        increments=tuple(tried),
        t1=t1,
        t_stop=t_stop,
        v_old=S.V,
        v_new=v_new,
        v_limit=v_lim,
        at_limit=at_limit,
        t_a=S.t_a,
        t_b=S.t_b,
        t2=S.t_a,
        t3=S.t_b,
        t_cross=S.t_cross,
        v_t2=_speed_at(S.t_a, S.V, t1, t_stop, acc),
        v_thesis=_mean_speed(t_read, S.V, t1, t_stop, acc),
        t_read=t_read,
        t_goal=t_goal,
        delay=t_goal - (S.t0 + s_goal / S.V),
        rejected=rejected,
        min_separation_search=float(S.evaluate(np.array([t1]), np.array([t_stop]), acc)[1][0]),
        tests=tests,
        step=step,
    )
    word = "accelerate" if sign > 0 else "decelerate"
    msg = (
        f"{word} at {a:g} m/s² from t1={t1:.4f} s to t_stop={t_stop:.4f} s: "
        f"{S.V:g} -> {v_new:.3f} m/s{f' (held at {lim_name})' if at_limit else ''}, "
        f"{abs(man.delay):.2f} s {'early' if man.delay < 0 else 'late'} at the goal"
    )
    if stopped:
        msg += (
            f"; {why_stopped}: this is the latest clear start and earliest stop found, "
            "not proven the rule's"
        )
    if not verdict.ok:
        msg += (
            "; the exact certificate disagrees with the search near a tangency "
            f"({verdict.shortfall})"
        )
    return Plan(
        status=Status.FEASIBLE if verdict.ok else Status.UNCERTIFIED,
        message=msg,
        trajectory=traj,
        manoeuvre=man,
        certificate=verdict.certificate,
        stats=SolveStats(raw_status="clear", **stats_kw),
    )


# --------------------------------------------------------------------------- planner
def check_increments(options: Mapping[str, Any]) -> None:
    """The options' cross-check: ``a_cap >= a_step`` and at most ``_MAX_INCREMENTS``
    increments; FormulationError names ``a_cap`` otherwise."""
    a_step, a_cap = options["a_step"], options["a_cap"]
    if a_cap < a_step:
        raise FormulationError(f"a_cap: must be >= a_step={a_step:g}, got {a_cap:g}")
    if a_cap / a_step > _MAX_INCREMENTS:
        raise FormulationError(
            f"a_cap: a_cap / a_step = {a_cap / a_step:.0f} exceeds {_MAX_INCREMENTS} increments"
        )


class ThesisSpeed:
    """The thesis's speed change command (§4.4, eq. 4.16-4.18), method "thesis-speed".

    Objective: none (a rule). Constraints: the exact PTCOT clearance of the three-piece
    along-track profile (eq. 3.16 with ``a'_U = ±a u``, tested as eq. 3.23 on every piece) with
    ``rU + rT + margin``; ``t1 >= reaction_time`` (eq. 4.18); ``v_min <= v(t) <= v_max``
    (eq. 4.16-4.17; the speed is held at the limit once reached). Acceleration is tried first,
    then deceleration (Fig 4.18). The maths and every decision are in
    ``formulations/thesis-speed.md``.

    Options
    -------
    branch : "auto" (accelerate, else decelerate), "accelerate" or "decelerate".
    a_step : the increment of the acceleration magnitude (m/s², default 1, §4.4.1).
    a_cap : the largest magnitude tried (m/s², default 10, about 1 g; the thesis gives none).
    step : the grid of the start and stop times (s, default 1e-4, as eq. 4.6 for t1).
    time_limit : wall-clock budget (s, default ``planning.DEFAULT_TIME_LIMIT``), polled by the
        searches of both branches; a branch stopped by it is ``not-found``.
    max_rounds : the pairwise loop's bound in a situation.

    A :class:`~ptcot_opt.situation.Situation` that is not an
    :class:`~ptcot_opt.situation.Encounter` is planned by the pairwise loop
    (:func:`~.pairwise.pairwise_plan`, ``formulations/pairwise.md``): speed changes chained
    along the nominal path, each modified (a larger increment, the other branch) until the
    path is clear; ``infeasible`` only with :func:`speed_profile_proof` or a conflict before
    the reaction time.
    """

    name = "thesis-speed"
    options = Options(
        branch=Option(
            "auto",
            "choice",
            choices=BRANCHES,
            doc="accelerate, else decelerate (auto, Fig 4.18), or one branch only",
        ),
        a_step=Option(
            1.0, "float", lo=0.0, lo_open=True, doc="increment of the acceleration (m/s²), §4.4.1"
        ),
        a_cap=Option(10.0, "float", lo=0.0, lo_open=True, doc="largest magnitude tried (m/s²)"),
        step=Option(
            1e-4, "float", lo=0.0, lo_open=True, doc="grid of the start and stop times (s)"
        ),
        max_rounds=MAX_ROUNDS_OPTION,
        check=check_increments,
    )

    multi_hazard = True

    def plan(
        self,
        encounter: Situation,
        limits: Limits,
        *,
        branch: str,
        a_step: float,
        a_cap: float,
        step: float,
        max_rounds: int,
        time_limit: float,
    ) -> Plan:
        deadline = Deadline(time_limit)
        t0 = time.perf_counter()
        if not isinstance(encounter, Encounter):
            plan = pairwise_plan(
                encounter,
                limits,
                speed_resolver(limits, branch=branch, a_step=a_step, a_cap=a_cap, step=step),
                deadline=deadline,
                max_rounds=max_rounds,
                proof=lambda: speed_profile_proof(encounter, limits, a_step, a_cap),
            )
            total = time.perf_counter() - t0
            return plan.replace(stats=dc_replace(plan.stats, total_time=total))
        kw: dict[str, Any] = {"a_step": a_step, "a_cap": a_cap, "step": step, "deadline": deadline}
        if branch != "auto":
            other = "decelerate" if branch == "accelerate" else "accelerate"
            plan = speed_change(
                encounter,
                limits,
                branch=branch,
                rejected=f"{other}: not tried (branch={branch!r} requested)",
                **kw,
            )
        else:
            first = speed_change(
                encounter,
                limits,
                branch="accelerate",
                rejected="decelerate: not tried (Fig 4.18 tries acceleration first)",
                **kw,
            )
            plan = first
            if first.status is not Status.FEASIBLE:
                second = speed_change(
                    encounter, limits, branch="decelerate", rejected=first.message, **kw
                )
                plan = combine_branches(first, second)
                plan = plan.replace(
                    stats=dc_replace(
                        plan.stats,
                        build_time=first.stats.build_time + second.stats.build_time,
                        solve_time=first.stats.solve_time + second.stats.solve_time,
                        iterations=(first.stats.iterations or 0) + (second.stats.iterations or 0),
                        rounds=first.stats.rounds + second.stats.rounds,
                    )
                )
        total = time.perf_counter() - t0
        return plan.replace(stats=dc_replace(plan.stats, total_time=total))


def combine_branches(first: Plan, second: Plan) -> Plan:
    """The outcome of trying ``first`` then ``second`` (Fig 4.18's order): a feasible plan
    wins; then an uncertified plan (a plan exists, its certificate failed); ``infeasible`` only
    when both branches are proven infeasible; otherwise ``not-found`` (or a solver error)."""
    for p in (first, second):
        if p.status is Status.FEASIBLE:
            return p
    for p in (first, second):
        if p.status is Status.UNCERTIFIED:
            other = second if p is first else first
            return p.replace(message=f"{p.message}; {other.message}")
    msg = f"{first.message}; {second.message}"
    statuses = {first.status, second.status}
    if statuses == {Status.INFEASIBLE}:
        return second.replace(message=msg)
    if Status.SOLVER_ERROR in statuses:
        return second.replace(status=Status.SOLVER_ERROR, message=msg)
    return second.replace(status=Status.NOT_FOUND, message=msg)


# --------------------------------------------------------------------------- situations
def speed_resolver(
    limits: Limits, *, branch: str, a_step: float, a_cap: float, step: float
) -> Resolver:
    """The speed change as a command of the pairwise loop: accelerate, else decelerate
    (``branch="auto"``, Fig 4.18), each with its increments ``a_step, 2 a_step, ...``, from
    the problem's ``t0`` and clear of every target."""
    order = ("accelerate", "decelerate") if branch == "auto" else (branch,)

    def resolve(problem: Problem, deadline: Deadline) -> StepPlan:
        rejected: list[str] = []
        tests = 0
        for k, b in enumerate(order):
            plan = speed_change_on(
                problem,
                limits,
                branch=b,
                a_step=a_step,
                a_cap=a_cap,
                step=step,
                rejected="; ".join(rejected) or "not tried (Fig 4.18 tries acceleration first)",
                deadline=deadline,
            )
            tests += plan.stats.iterations or 0
            man = plan.manoeuvre
            if plan.status is Status.FEASIBLE and isinstance(man, SpeedChange):
                return StepPlan(plan, b, man.t_stop, tuple(rejected), tests)
            if k == len(order) - 1 or deadline.expired():
                return StepPlan(plan, b, math.nan, tuple(rejected), tests)
            rejected.append(plan.message)
        raise AssertionError("unreachable: the branch order is never empty")

    return resolve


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
    a_top = _increments(a_step, a_cap)[-1]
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
