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

Both searches are vectorised branch and bounds over the grid: the minimum distance over the
horizon is Lipschitz in ``t1`` (constant ``|v_lim - V|``: ``∂s(t)/∂t1 = -(v(t) - V)``) and in
``t_stop`` (constant ``a (H - t1)``), so a candidate with margin ``m`` proves every candidate
within ``m / L`` unsafe too. The answer equals an exhaustive scan of the grid.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from dataclasses import replace as dc_replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..detection._core import _cubic_points
from ..detection.single import detect
from ..exceptions import FormulationError
from ..kinematics import Trajectory
from ..planning import (
    DEFAULT_TIME_LIMIT,
    Encounter,
    Limits,
    Manoeuvre,
    NoManoeuvre,
    Plan,
    SolveStats,
    Status,
    option_number,
)
from ..verification import verify

__all__ = ["SpeedChange", "ThesisSpeed", "speed_change"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

BRANCHES = ("auto", "accelerate", "decelerate")
_MAX_CANDIDATES = 10**8
_MAX_INCREMENTS = 1000
_RETRIES = 4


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
    p0: FloatArray
    u: FloatArray  # unit vector of the track
    V: float  # nominal speed
    pT: FloatArray
    vT: FloatArray
    aT: FloatArray
    R: float  # planning separation rU + rT + margin
    H: float
    t_a: float
    t_b: float
    t_cross: float
    v_lo: float
    v_hi: float

    def evaluate(
        self, t1: FloatArray, t_stop: FloatArray, acc: float
    ) -> tuple[BoolArray, FloatArray, FloatArray]:
        """Exact test of candidates (``t1``, ``t_stop``) at signed acceleration ``acc``:
        (clear over [0, H], minimum distance over [0, H], the time of that minimum)."""
        n = t1.size
        tau = t_stop - t1
        zero = np.zeros(n)
        s1 = self.V * t1
        s2 = s1 + self.V * tau + 0.5 * acc * tau * tau
        v2 = self.V + acc * tau
        starts = np.stack([zero, t1, t_stop], axis=1)
        ends = np.minimum(np.stack([t1, t_stop, np.full(n, self.H)], axis=1), self.H)
        live = ends > starts
        own_s = np.stack([zero, s1, s2], axis=1).ravel()
        own_v = np.stack([np.full(n, self.V), np.full(n, self.V), v2], axis=1).ravel()
        own_a = np.tile(np.array([0.0, acc, 0.0]), n)
        ts = starts.ravel()[:, None]
        P = self.p0 + own_s[:, None] * self.u - (self.pT + self.vT * ts + 0.5 * self.aT * ts * ts)
        Vr = own_v[:, None] * self.u - (self.vT + self.aT * ts)
        A = own_a[:, None] * self.u - self.aT
        T = np.where(live, ends - starts, 1.0).ravel()
        d, tm = _window_min_distance(P, Vr, A, T)
        d = np.where(live.ravel(), d, np.inf).reshape(n, 3)
        k = np.argmin(d, axis=1)
        rows = np.arange(n)
        dmin = d[rows, k]
        tmin = starts[rows, k] + tm.reshape(n, 3)[rows, k]
        return dmin >= self.R, dmin, tmin


def _window_min_distance(
    P: FloatArray, V: FloatArray, A: FloatArray, T: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Exact minimum of ``|P + V τ + A τ²/2|`` over ``τ`` in ``[0, T]`` per row, and where.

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
    return dist[rows, k], sig[rows, k] * T


def _crossing_time(own_p: FloatArray, own_v: FloatArray, pT: FloatArray, vT: FloatArray) -> float:
    den = float(own_v[0] * vT[1] - own_v[1] * vT[0])
    if abs(den) <= 1e-12 * float(np.hypot(*own_v) * max(1e-300, np.hypot(*vT))):
        return math.nan
    d = pT - own_p
    return float((d[0] * vT[1] - d[1] * vT[0]) / den)


def _setup(encounter: Encounter, limits: Limits) -> _Setup | str:
    """Precompute the search; a string is the reason the command cannot be applied."""
    own, intr = encounter.own, encounter.intruder
    if float(np.hypot(*own.a)) > 0.0:
        return (
            "the speed change command needs a constant-velocity nominal flight (eq. 3.16 with "
            f"a_U = 0 before the command); own.acceleration is {own.acceleration}"
        )
    V = own.speed
    u = own.v / V
    R = encounter.required_separation + limits.margin
    H = encounter.horizon
    c = detect(own, intr, H, separation=R)
    if not c.intervals:
        return "no conflict with the planning separation"
    t_a, t_b = c.intervals[0]
    if t_a <= 0.0:
        return "the circles already overlap at t = 0: no speed change can separate them"
    v_lo, v_hi = limits.speed_bounds(V)
    return _Setup(
        p0=own.p,
        u=u,
        V=V,
        pT=intr.p,
        vT=intr.v,
        aT=intr.a,
        R=R,
        H=H,
        t_a=float(t_a),
        t_b=float(t_b),
        t_cross=_crossing_time(own.p, own.v, intr.p, intr.v),
        v_lo=v_lo,
        v_hi=v_hi,
    )


# --------------------------------------------------------------------------- search
@dataclass(frozen=True, slots=True)
class _Found:
    index: int | None  # smallest clear index, None if none
    evaluated: int
    rounds: int
    best_dmin: float  # the largest minimum distance seen (how close a failure came)


def _first_clear(
    evaluate: Callable[[IntArray], tuple[BoolArray, FloatArray, FloatArray]],
    J: int,
    radius: Callable[[IntArray, FloatArray, FloatArray], FloatArray],
    R: float,
) -> _Found:
    """The smallest index ``j`` in ``[0, J)`` whose candidate is clear, exactly on the grid.

    ``evaluate(js)`` gives (clear, minimum distance, its time) per index; ``radius(js, margin,
    tmin)`` gives, for unsafe candidates with ``margin = R - dmin > 0``, how many indices on
    either side are provably unsafe too (a Lipschitz bound). Each round samples the unknown
    index intervals, evaluates them at once, drops the proven-unsafe indices and every index
    above the best clear one; the last round has spacing 1, so nothing is skipped.
    """
    if J <= 0:
        return _Found(None, 0, 0, -math.inf)
    guard = 1e-7 * R  # margins this small never exclude neighbours
    lo = np.array([0], dtype=np.int64)
    hi = np.array([J - 1], dtype=np.int64)
    best = J
    best_dmin = -math.inf
    spacing = max(1, J // 256)
    evaluated = rounds = 0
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
        clear, dmin, tmin = evaluate(js)
        evaluated += int(js.size)
        best_dmin = max(best_dmin, float(dmin.max()))
        if np.any(clear):
            best = min(best, int(js[clear].min()))
        margin = R - dmin
        unsafe = ~clear & (margin > guard)
        rad = np.zeros(js.size, dtype=np.int64)
        if np.any(unsafe):
            r = radius(js[unsafe], margin[unsafe] - guard, tmin[unsafe])
            rad[unsafe] = np.floor(np.minimum(r * (1.0 - 1e-9), 4.0 * J)).astype(np.int64)
        same = owner[1:] == owner[:-1]
        g_lo = js[:-1] + rad[:-1] + 1
        g_hi = js[1:] - rad[1:] - 1
        keep = same & (g_lo <= g_hi)
        lo, hi = g_lo[keep], np.minimum(g_hi[keep], best - 1)
        keep = lo <= hi
        lo, hi = lo[keep], hi[keep]
        spacing = 1 if spacing <= 16 else max(1, spacing // 16)
    return _Found(best if best < J else None, evaluated, rounds, best_dmin)


def _quad_radius(a: float, lead: FloatArray, m: FloatArray) -> FloatArray:
    """Largest ``δ >= 0`` with ``a (lead + δ) δ <= m`` (``lead >= 0``): the root of the quadratic,
    in the cancellation-free form."""
    if a <= 0.0:
        return np.full(m.shape, np.inf)
    b = a * lead
    return 2.0 * m / (b + np.sqrt(b * b + 4.0 * a * m))


def _latest_start(
    S: _Setup, acc: float, dv: float, step: float, t_earliest: float, t_latest: float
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

    def ev(js: IntArray) -> tuple[BoolArray, FloatArray, FloatArray]:
        t1 = ((n_max - js) * step).astype(float)
        return S.evaluate(t1, t1 + dv / a, acc)

    def radius(js: IntArray, m: FloatArray, tmin: FloatArray) -> FloatArray:
        x = (n_max - js) * step
        lead = np.maximum(tmin - x, 0.0)
        return np.maximum(_quad_radius(a, lead, m), m / dv) / step

    found = _first_clear(ev, J, radius, S.R)
    if found.index is None:
        return None, found
    return float((n_max - found.index) * step), found


def _earliest_stop(
    S: _Setup, acc: float, dv: float, t1: float, step: float
) -> tuple[float, _Found]:
    """Earliest grid ``t_stop = t1 + n·step`` (n >= 1) whose profile is clear; the last
    candidate is the saturation time (or the horizon), whose profile the start search cleared.

    Exclusion: ``∂s(t)/∂t_stop = a (t - t_stop)+``, so between stops ``x`` and ``x ± δ`` the
    position at ``t*`` moves by at most ``a (t* - x + δ)+ δ``.
    """
    a = abs(acc)
    t_last = min(t1 + dv / a, S.H)
    J = max(1, math.ceil((t_last - t1) / step - 1e-9))

    def ev(js: IntArray) -> tuple[BoolArray, FloatArray, FloatArray]:
        ts = np.minimum(t1 + (js + 1) * step, t_last).astype(float)
        return S.evaluate(np.full(js.size, t1), ts, acc)

    def radius(js: IntArray, m: FloatArray, tmin: FloatArray) -> FloatArray:
        x = t1 + (js + 1) * step
        return _quad_radius(a, np.maximum(tmin - x, 0.0), m) / step

    found = _first_clear(ev, J, radius, S.R)
    if found.index is None:  # the saturating profile itself was not clear (rounding)
        return t_last, found
    return float(min(t1 + (found.index + 1) * step, t_last)), found


# --------------------------------------------------------------------------- building
def _trajectory(
    encounter: Encounter, S: _Setup, t1: float, t_stop: float, acc: float
) -> Trajectory:
    own = encounter.own
    acc_vec = tuple(acc * S.u)
    if t1 > 0.0:
        t, a = [0.0, t1, t_stop], [(0.0, 0.0), acc_vec]
    else:
        t, a = [0.0, t_stop], [acc_vec]
    return Trajectory.from_controls(own.p, own.v, np.array(t), np.array(a), name=own.name)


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


def _infeasible(message: str, encounter: Encounter, stats: SolveStats | None = None) -> Plan:
    return Plan(
        status=Status.INFEASIBLE,
        message=message,
        trajectory=encounter.nominal(),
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
) -> Plan:
    """One branch (``"accelerate"`` or ``"decelerate"``) of the speed change command.

    Returns a ``feasible`` plan with a :class:`SpeedChange` manoeuvre, or an ``infeasible``
    plan whose message says why (the limits, the reaction time, or no clear start for any
    increment). See the module docstring for the rule.
    """
    if branch not in ("accelerate", "decelerate"):
        raise FormulationError(f"branch: expected 'accelerate' or 'decelerate', got {branch!r}")
    t0 = time.perf_counter()
    S = _setup(encounter, limits)
    if isinstance(S, str):
        return _infeasible(f"{branch}: {S}", encounter)
    sign = 1.0 if branch == "accelerate" else -1.0
    v_lim = S.v_hi if sign > 0 else S.v_lo
    lim_name = "v_max" if sign > 0 else "v_min"
    dv = (v_lim - S.V) * sign
    if dv <= 0.0:
        return _infeasible(
            f"{branch}: the nominal speed {S.V:g} m/s is already at or beyond "
            f"{lim_name}={v_lim:g} m/s (eq. {'4.17' if sign > 0 else '4.16'})",
            encounter,
        )
    t_min = limits.reaction_time
    if t_min >= S.t_a:
        return _infeasible(
            f"{branch}: the conflict starts at t_a={S.t_a:.4g} s, not after "
            f"reaction_time={t_min:g} s (eq. 4.18: t1 >= t_min)",
            encounter,
        )
    if (S.t_a - t_min) / step > _MAX_CANDIDATES:
        raise FormulationError(
            f"step: {step:g} s gives more than {_MAX_CANDIDATES:.0e} start candidates; "
            "use a coarser step"
        )
    incs = _increments(a_step, a_cap)
    t_build = time.perf_counter()
    tests = rounds = 0
    tried: list[float] = []
    closest = -math.inf
    latest = S.t_a
    chosen: tuple[float, float, float, Trajectory, Any] | None = None
    for a in incs:
        tried.append(a)
        acc = sign * a
        latest = S.t_a
        for _ in range(_RETRIES):
            t1, f1 = _latest_start(S, acc, dv, step, t_min, latest)
            tests += f1.evaluated
            rounds += f1.rounds
            closest = max(closest, f1.best_dmin)
            if t1 is None:
                break
            t_stop, f2 = _earliest_stop(S, acc, dv, t1, step)
            tests += f2.evaluated
            rounds += f2.rounds
            traj = _trajectory(encounter, S, t1, t_stop, acc)
            cert = verify(traj, encounter, limits)
            chosen = (a, t1, t_stop, traj, cert)
            if cert.ok:
                break
            latest = t1  # the search and the certificate disagree at a tangency: go earlier
        if chosen is not None:
            break
    t_solve = time.perf_counter()
    stats_kw: dict[str, Any] = {
        "build_time": t_build - t0,
        "solve_time": t_solve - t_build,
        "iterations": tests,
        "backend": "numpy",
        "rounds": rounds,
        "extra": {"increments_tried": list(tried), "step": step},
    }
    if chosen is None:
        inc_text = (
            f"{incs[0]:g}..{incs[-1]:g} m/s² in steps of {a_step:g}"
            if len(incs) > 1
            else f"{a_step:g} m/s²"
        )
        msg = (
            f"{branch}: no start t1 in [{t_min:g}, {S.t_a:.4g}) s is clear for any increment "
            f"a = {inc_text}, with the speed held at {lim_name}={v_lim:g} m/s; the best "
            f"candidate tested keeps only {closest:.1f} m < {S.R:.0f} m"
        )
        return _infeasible(msg, encounter, SolveStats(raw_status="no clear start", **stats_kw))
    a, t1, t_stop, traj, cert = chosen
    acc = sign * a
    v_new = S.V + acc * (t_stop - t1)
    at_limit = abs(v_new - v_lim) <= 1e-9 * max(1.0, v_lim)
    if at_limit:
        v_new = v_lim
    s_goal = float((encounter.goal_point - S.p0) @ S.u)
    t_goal = _time_at(s_goal, S.V, t1, t_stop, acc)
    t_read = S.t_a if sign > 0 else S.t_cross
    man = SpeedChange(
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
        delay=t_goal - s_goal / S.V,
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
    if not cert.ok:
        msg += (
            f"; the exact certificate disagrees with the search near a tangency (min "
            f"{cert.min_separation:.3f} m < {cert.required_separation:.0f} m)"
        )
    return Plan(
        status=Status.FEASIBLE if cert.ok else Status.UNCERTIFIED,
        message=msg,
        trajectory=traj,
        manoeuvre=man,
        certificate=cert,
        stats=SolveStats(raw_status="clear", **stats_kw),
    )


# --------------------------------------------------------------------------- planner
def _number(options: Mapping[str, Any], name: str) -> float:
    out = option_number(options, name)
    if not (math.isfinite(out) and out > 0.0):
        raise FormulationError(f"{name}: must be a positive finite number, got {out}")
    return out


def check_speed_options(options: Mapping[str, Any]) -> tuple[float, float, float]:
    """Validate ``a_step``, ``a_cap`` and ``step``; FormulationError names the bad one."""
    a_step = _number(options, "a_step")
    a_cap = _number(options, "a_cap")
    step = _number(options, "step")
    if a_cap < a_step:
        raise FormulationError(f"a_cap: must be >= a_step={a_step:g}, got {a_cap:g}")
    if a_cap / a_step > _MAX_INCREMENTS:
        raise FormulationError(
            f"a_cap: a_cap / a_step = {a_cap / a_step:.0f} exceeds {_MAX_INCREMENTS} increments"
        )
    return a_step, a_cap, step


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
    """

    name = "thesis-speed"
    options: Mapping[str, Any] = {
        "branch": "auto",
        "a_step": 1.0,
        "a_cap": 10.0,
        "step": 1e-4,
        "time_limit": DEFAULT_TIME_LIMIT,
    }

    def plan(self, encounter: Encounter, limits: Limits, **options: Any) -> Plan:
        opts = {**self.options, **options}
        branch = opts["branch"]
        if branch not in BRANCHES:
            raise FormulationError(f"branch: expected one of {', '.join(BRANCHES)}, got {branch!r}")
        a_step, a_cap, step = check_speed_options(opts)
        t0 = time.perf_counter()
        kw = {"a_step": a_step, "a_cap": a_cap, "step": step}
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
            plan = speed_change(
                encounter,
                limits,
                branch="accelerate",
                rejected="decelerate: not tried (Fig 4.18 tries acceleration first)",
                **kw,
            )
            if plan.status is not Status.FEASIBLE:
                first = plan
                plan = speed_change(
                    encounter, limits, branch="decelerate", rejected=first.message, **kw
                )
                if plan.status is not Status.FEASIBLE:
                    plan = plan.replace(message=f"{first.message}; {plan.message}")
                plan = plan.replace(
                    stats=dc_replace(
                        plan.stats,
                        build_time=plan.stats.build_time + first.stats.build_time,
                        solve_time=plan.stats.solve_time + first.stats.solve_time,
                        iterations=(plan.stats.iterations or 0) + (first.stats.iterations or 0),
                        rounds=plan.stats.rounds + first.stats.rounds,
                    )
                )
        total = time.perf_counter() - t0
        return plan.replace(stats=dc_replace(plan.stats, total_time=total))
