"""Exact conflict bands and resolution advisories, DAIDALUS-style (``formulations/bands.md``).

:func:`bands` answers the detect-and-avoid question *which tracks (or speeds) lead to a
conflict within the look-ahead if the own aircraft changed to them now?* exactly, for every
intruder (constant velocity, accelerating, or any piecewise :class:`~ptcot_opt.hazards.Traffic`
plan) and every zone (circles and polygons), and gives the nearest clear value each way
(:meth:`Bands.resolution`).

* **Instantaneous bands** (``kinematic=False``, DAIDALUS's "instantaneous" bands): at time
  ``t`` the own aircraft takes the candidate track (keeping its speed) or the candidate speed
  (keeping its track) and flies straight for the look-ahead.
* **Kinematic bands** (``kinematic=True``): it turns at ``turn_rate_max`` (within ``a_max``),
  or accelerates at ``a_max``, to the candidate value, then flies straight; the turn is flown
  as constant-acceleration pieces (:mod:`ptcot_opt.conflict_bands.motion`), and the bands are
  exact for that model.

A band edge is a candidate value where the exact minimum distance over ``[t, t + lookahead]``
equals the required distance. For constant-velocity hazards and polygons under straight
flight the edges are closed forms (the tangents of the collision cone, and the circle where
the distance at the look-ahead's end is the required one); otherwise a certified search
locates them to 1e-12 relative, with a Lipschitz proof that no band is missed between them.

>>> from ptcot_opt import Aircraft, Encounter
>>> own = Aircraft((-10_000, 10_000), (100, 0), 1000)
>>> intruder = Aircraft((0, 20_000), (0, -100), 1000)
>>> b = bands(Encounter(own, intruder, 300), "track")
>>> [(round(lo, 4), round(hi, 4)) for lo, hi in b.conflict]
[(73.7398, 106.2602)]
>>> round(b.resolution("left"), 4), round(b.resolution("right"), 4)
(73.7398, 106.2602)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import _validation as val
from .._types import FloatArray, IntArray
from ..exceptions import FormulationError, ScenarioError
from ..io.jsonutil import to_jsonable
from ..situation import Limits, Situation
from . import _exact
from ._scene import OwnPieces, Scene, build_scene, clearance, piece_clearance, rounding_slack
from ._search import SearchResult, search
from .motion import TURN_STEP, piece_duration

__all__ = [
    "EVAL_BLOCK",
    "KINDS",
    "MAX_EVALUATIONS",
    "MAX_WORK",
    "MIN_EVALUATIONS",
    "Bands",
    "bands",
    "compute_bands",
]

KINDS = ("track", "speed")
_DIRECTIONS = {"track": ("right", "left"), "speed": ("up", "down")}
_TWO_PI = 2.0 * math.pi
_TOL = 1e-12  # relative width of a converged bracket
_H_MIN_TRACK = 1e-9  # rad: the search's resolution (5.7e-8 degree)
_H_MIN_SPEED = 1e-9  # relative to the largest speed
#: Candidates evaluated at once (the memory of an evaluation is a few arrays of this many
#: candidates times the hazards' pieces).
EVAL_BLOCK = 4096
#: The search's work budget: exact evaluations of one bands call, at most this many, and at
#: most :data:`MAX_WORK` evaluations × edges (a polygon of E edges costs E per evaluation, any
#: other hazard 1), but never fewer than :data:`MIN_EVALUATIONS`. A search that would need more
#: (a look-ahead of 10⁹ s turns a degree of track into 10⁹ m: its Lipschitz constant asks for
#: ever finer cells) stops, and its bands say so (``stats["cut"]``, ``complete`` False). An
#: ordinary kinematic search takes about 500 evaluations.
MAX_EVALUATIONS = 200_000
MAX_WORK = 2_000_000
MIN_EVALUATIONS = 5_000


@dataclass(frozen=True, slots=True, eq=False)
class Bands:
    """Conflict and clear bands of one kind at one time.

    kind : ``"track"`` (compass degrees, clockwise from north, in ``[0, 360)``) or ``"speed"``
        (m/s, within ``[v_min, v_max]`` of the limits).
    t, lookahead : the time of the bands and the look-ahead (s).
    kinematic : whether the manoeuvre to each candidate is flown (turn, acceleration) or
        instantaneous.
    current : the own aircraft's current track (deg) or speed (m/s) at ``t``.
    range : ``(0, 360)`` or ``(v_min, v_max)``.
    conflict : sorted, disjoint ``(lo, hi)`` pairs of values that lead to a conflict (open
        intervals: an edge itself only touches the required distance). A track interval
        that wraps through north is split at 0/360.
    clear : the rest of ``range``, sorted ``(lo, hi)`` pairs.
    conflict_causes : parallel to ``conflict``: the names of the hazards whose own bands
        make up each interval (in the situation's order).
    conflict_now : the current value (straight flight from ``t``) leads to a conflict.
    hazards : every hazard's name, in the situation's order.
    stats : how the bands were computed (evaluations, search rounds, slivers).
    """

    kind: str
    t: float
    lookahead: float
    kinematic: bool
    current: float
    range: tuple[float, float]
    conflict: list[tuple[float, float]]
    clear: list[tuple[float, float]]
    conflict_causes: list[tuple[str, ...]]
    conflict_now: bool
    hazards: tuple[str, ...] = ()
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        """The search ran to its end: no work budget, round cap or deadline cut it
        (``stats["cut"]`` None). A cut search decided its last cells by their ends' signs:
        its edges are then not certified."""
        return not self.stats.get("cut")

    @property
    def unit(self) -> str:
        return "deg" if self.kind == "track" else "m/s"

    def is_conflict(self, value: float) -> bool:
        """True if ``value`` lies inside a conflict interval (tracks taken modulo 360)."""
        x = float(value) % 360.0 if self.kind == "track" else float(value)
        if any(lo < x < hi for lo, hi in self.conflict):
            return True
        if self.kind == "track":  # a band through north is split there
            return (
                x == 0.0
                and any(lo == 0.0 for lo, _ in self.conflict)
                and any(hi == 360.0 for _, hi in self.conflict)
            )
        # a band that reaches an end of the speed range holds that end
        lo_r, hi_r = self.range
        return (x == lo_r and any(lo == lo_r for lo, _ in self.conflict)) or (
            x == hi_r and any(hi == hi_r for _, hi in self.conflict)
        )

    def resolution(self, direction: str) -> float:
        """The nearest clear value from the current one in ``direction``.

        ``"right"`` (increasing compass track, clockwise) or ``"left"`` for track bands,
        ``"up"`` or ``"down"`` for speed bands. NaN when there is no conflict now; ``+inf``
        (right, up) or ``-inf`` (left, down) when no clear value exists that way. Kinematic
        track bands look up to 180° each way (a turn to the other side is the other
        direction's). The value is a band edge: the minimum distance there equals the required
        one (touching, not a conflict).
        """
        allowed = _DIRECTIONS[self.kind]
        if direction not in allowed:
            raise FormulationError(
                f"direction: expected {allowed[0]!r} or {allowed[1]!r} for {self.kind} bands, "
                f"got {direction!r}"
            )
        if not self.conflict_now:
            return math.nan
        up = direction == allowed[0]
        if self.kind == "speed":
            c = self.current
            if up:
                ups = [max(lo, c) for lo, hi in self.clear if hi >= c]
                return min(ups) if ups else math.inf
            downs = [min(hi, c) for lo, hi in self.clear if lo <= c]
            return max(downs) if downs else -math.inf
        c = self.current % 360.0
        reach = 180.0 if self.kinematic else 360.0
        best, value = math.inf, math.nan
        for lo, hi in self.clear:
            if up:
                dist = 0.0 if lo <= c <= hi else (lo - c) % 360.0
                cand = c if dist == 0.0 else lo
            else:
                dist = 0.0 if lo <= c <= hi else (c - hi) % 360.0
                cand = c if dist == 0.0 else hi
            if dist < best:
                best, value = dist, cand
        if not math.isfinite(best) or best > reach * (1.0 + 1e-12):
            return math.inf if up else -math.inf
        return value % 360.0

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly view (infinities as ``"inf"``, NaN as ``None``)."""
        out: dict[str, Any] = {
            "kind": self.kind,
            "unit": self.unit,
            "t": self.t,
            "lookahead": self.lookahead,
            "kinematic": self.kinematic,
            "current": self.current,
            "range": list(self.range),
            "conflict_now": self.conflict_now,
            "conflict": [list(iv) for iv in self.conflict],
            "conflict_causes": [list(c) for c in self.conflict_causes],
            "clear": [list(iv) for iv in self.clear],
            "resolution": {d: self.resolution(d) for d in _DIRECTIONS[self.kind]},
            "hazards": list(self.hazards),
            "stats": dict(self.stats),
        }
        return dict(to_jsonable(out))


# --------------------------------------------------------------------------- helpers
def _unit(theta: FloatArray) -> FloatArray:
    """Unit vectors (..., 2) of compass angles (rad): (sin θ, cos θ)."""
    return np.stack([np.sin(theta), np.cos(theta)], axis=-1)


def _classify(
    evaluate: Callable[[IntArray, FloatArray], FloatArray],
    hazards: IntArray,
    candidates: FloatArray,
    lo: float,
    hi: float,
) -> list[tuple[float, float, int]]:
    """Conflict pieces of each hazard (row) between its sorted candidate edges (NaN padded),
    each piece classified by one exact evaluation at its midpoint: ``(lo, hi, hazard)``."""
    tol = _TOL * max(1.0, abs(lo), abs(hi))
    n, k = candidates.shape
    c = np.where(np.isfinite(candidates) & (candidates > lo) & (candidates < hi), candidates, hi)
    c.sort(axis=1)
    B = np.concatenate([np.full((n, 1), lo), c, np.full((n, 1), hi)], axis=1)
    mids = 0.5 * (B[:, :-1] + B[:, 1:])
    g = evaluate(np.repeat(hazards, k + 1), mids.ravel()).reshape(n, k + 1)
    neg = g < 0.0
    # pieces narrower than the tolerance (coincident candidates) bridge their neighbours
    tiny = (B[:, 1:] - B[:, :-1]) <= tol
    if tiny.any():
        left = np.concatenate([np.zeros((n, 1), dtype=bool), neg[:, :-1]], axis=1)
        right = np.concatenate([neg[:, 1:], np.zeros((n, 1), dtype=bool)], axis=1)
        neg = np.where(tiny, left | right, neg)
    r, j = np.nonzero(neg & (B[:, 1:] > B[:, :-1]))
    return list(zip(B[r, j].tolist(), B[r, j + 1].tolist(), hazards[r].tolist(), strict=True))


def _union(
    intervals: list[tuple[float, float, int]], names: tuple[str, ...]
) -> tuple[list[tuple[float, float]], list[tuple[str, ...]]]:
    """Merge overlapping or touching intervals, with the hazards of each."""
    merged: list[list[Any]] = []
    for lo, hi, h in sorted(intervals):
        if merged and lo <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], hi)
            merged[-1][2].add(h)
        else:
            merged.append([lo, hi, {h}])
    return (
        [(float(a), float(b)) for a, b, _ in merged],
        [tuple(names[h] for h in sorted(hs)) for _, _, hs in merged],
    )


def _complement(
    conflict: list[tuple[float, float]], lo: float, hi: float
) -> list[tuple[float, float]]:
    out: list[tuple[float, float]] = []
    x = lo
    for a, b in conflict:
        if a > x:
            out.append((x, a))
        x = max(x, b)
    if hi > x:
        out.append((x, hi))
    return out


# --------------------------------------------------------------------------- evaluators
class _Problem:
    """One kind of bands on one scene: the candidate's own motion and the exact clearance."""

    def __init__(
        self, scene: Scene, kind: str, kinematic: bool, limits: Limits, v_range: tuple[float, float]
    ) -> None:
        self.scene = scene
        self.kind = kind
        self.kinematic = kinematic
        self.limits = limits
        self.T = scene.T
        self.V = scene.V
        self.track0 = math.atan2(scene.v0[0], scene.v0[1]) % _TWO_PI  # compass (rad)
        self.e0 = scene.v0 / scene.V
        if kind == "track":
            self.lo, self.hi = (-math.pi, math.pi) if kinematic else (0.0, _TWO_PI)
            D0 = float(piece_duration(TURN_STEP, self.V, limits)) if kinematic else 0.0
            self.L = self.V * (self.T + 2.0 * D0)
            self.h_min = _H_MIN_TRACK
            self.n0 = 36
        else:
            self.lo, self.hi = v_range
            self.L = self.T
            self.h_min = _H_MIN_SPEED * max(1.0, abs(v_range[1]))
            self.n0 = 16
        self.evaluations = 0
        if kind == "track" and kinematic:
            self._spiral()

    # kinematic turns: the full pieces common to every candidate, and their prefix minima
    def _spiral(self) -> None:
        lim, V, T = self.limits, self.V, self.T
        self.D0 = float(piece_duration(TURN_STEP, V, lim))
        n_max = math.floor(math.pi / TURN_STEP + 1e-9)
        self.n_max = n_max
        self.spiral: dict[int, tuple[FloatArray, FloatArray, FloatArray]] = {}
        for sgn in (1, -1):
            ang = self.track0 + sgn * TURN_STEP * np.arange(n_max + 1, dtype=float)
            v = V * _unit(ang)
            p = np.empty_like(v)
            p[0] = self.scene.p0
            p[1:] = self.scene.p0 + np.cumsum(0.5 * (v[:-1] + v[1:]) * self.D0, axis=0)
            tk = np.minimum(self.D0 * np.arange(n_max + 1), T)
            own = OwnPieces(
                tk[None, :], p[None, :-1], v[None, :-1], ((v[1:] - v[:-1]) / self.D0)[None]
            )
            per = piece_clearance(self.scene, own)  # (H, n_max)
            prefix = np.concatenate(
                [np.full((per.shape[0], 1), np.inf), np.minimum.accumulate(per, axis=1)], axis=1
            )
            self.spiral[sgn] = (p, v, prefix)

    def own(self, x: FloatArray) -> OwnPieces:
        """The candidates' own motions (after the common turn pieces, for kinematic tracks)."""
        sc, T, V = self.scene, self.T, self.V
        C = x.size
        if not self.kinematic:
            u = V * _unit(x) if self.kind == "track" else x[:, None] * self.e0
            return OwnPieces.straight(sc.p0, u, T)
        if self.kind == "speed":
            dv = x - V
            a_sp = self.limits.a_along  # a speed change along the track
            D = np.abs(dv) / a_sp
            acc = np.sign(dv)[:, None] * a_sp * self.e0
            D1 = np.minimum(D, T)
            ob = np.stack([np.zeros(C), D1, np.full(C, T)], axis=1)
            p1 = sc.p0 + V * self.e0 * D[:, None] + 0.5 * acc * (D * D)[:, None]
            op = np.stack([np.broadcast_to(sc.p0, (C, 2)), p1], axis=1)
            ov = np.stack([np.broadcast_to(V * self.e0, (C, 2)), x[:, None] * self.e0], axis=1)
            oa = np.stack([acc, np.zeros((C, 2))], axis=1)
            return OwnPieces(ob, op, ov, oa)
        sgn = np.where(x < 0.0, -1, 1)
        mag = np.abs(x)
        n = np.minimum(np.floor(mag / TURN_STEP * (1.0 + 1e-15)).astype(np.int64), self.n_max)
        r = np.maximum(mag - n * TURN_STEP, 0.0)
        p_n = np.empty((C, 2))
        v_n = np.empty((C, 2))
        for s in (1, -1):
            sel = sgn == s
            p, v, _ = self.spiral[s]
            p_n[sel], v_n[sel] = p[n[sel]], v[n[sel]]
        Dr = piece_duration(r, V, self.limits)
        v_e = V * _unit(self.track0 + x)
        with np.errstate(divide="ignore", invalid="ignore"):
            a = np.where((Dr > 0.0)[:, None], (v_e - v_n) / Dr[:, None], 0.0)
        ts = n * self.D0
        ob = np.stack([np.minimum(ts, T), np.minimum(ts + Dr, T), np.full(C, T)], axis=1)
        p1 = p_n + 0.5 * (v_n + v_e) * Dr[:, None]
        return OwnPieces(
            ob, np.stack([p_n, p1], axis=1), np.stack([v_n, v_e], axis=1),
            np.stack([a, np.zeros((C, 2))], axis=1),
        )  # fmt: skip

    def evaluate(self, hazard: IntArray, x: FloatArray) -> FloatArray:
        """The exact clearance of each (hazard, candidate) pair, in blocks of
        :data:`EVAL_BLOCK` candidates (memory bounded whatever the search asks for)."""
        if x.size > EVAL_BLOCK:
            return np.concatenate(
                [
                    self.evaluate(hazard[i : i + EVAL_BLOCK], x[i : i + EVAL_BLOCK])
                    for i in range(0, x.size, EVAL_BLOCK)
                ]
            )
        self.evaluations += int(x.size)
        own = self.own(x)
        g = clearance(self.scene, hazard, own, np.arange(x.size))
        if self.kind == "track" and self.kinematic:
            sgn = np.where(x < 0.0, -1, 1)
            n = np.minimum(
                np.floor(np.abs(x) / TURN_STEP * (1.0 + 1e-15)).astype(np.int64), self.n_max
            )
            pre = np.where(sgn > 0, self.spiral[1][2][hazard, n], self.spiral[-1][2][hazard, n])
            g = np.minimum(g, pre)
        return g

    def closed_form(self) -> tuple[list[tuple[float, float, int]], set[int]]:
        """Straight flight: the conflict pieces of the hazards with closed-form edges
        (constant-velocity point hazards and polygons), and which hazards those are."""
        sc = self.scene
        raw: list[tuple[float, float, int]] = []
        done: set[int] = set()
        if self.kinematic:
            return raw, done
        idx, p, w, R = _exact.scene_cv_rows(sc)
        if idx.size:
            if self.kind == "track":
                cand = _exact.cv_track_candidates(p, w, R, self.V, self.T)
            else:
                cand = _exact.cv_speed_candidates(p, w, R, self.e0, self.T)
            raw += _classify(self.evaluate, idx, cand, self.lo, self.hi)
            done.update(idx.tolist())
        for ph in sc.polygons:
            V_ = ph.zone.vertex_array
            rho = ph.own_radius + ph.zone.margin
            within = bool(ph.zone.signed_distance(sc.p0) < rho)
            if self.kind == "track":
                spans = _exact.polygon_track_pieces(
                    V_, sc.p0, rho, self.V * self.T, self.lo, self.hi, within
                )
            else:
                spans = _exact.polygon_speed_pieces(
                    V_, sc.p0, rho, self.e0, self.T, self.lo, self.hi, within
                )
            raw += [(a, b, ph.index) for a, b in spans]
            done.add(ph.index)
        return raw, done


# --------------------------------------------------------------------------- the call
def _evaluation_budget(scene: Scene, searched: list[int]) -> int:
    """:data:`MAX_EVALUATIONS`, scaled down by the searched hazards' edges (the work of one
    evaluation) to :data:`MAX_WORK`, and at least :data:`MIN_EVALUATIONS`."""
    edges = {ph.index: len(ph.zone.vertices) for ph in scene.polygons}
    work = sum(edges.get(h, 1) for h in searched)
    return max(MIN_EVALUATIONS, min(MAX_EVALUATIONS, MAX_WORK // max(work, 1)))


def _check(
    situation: Situation, kind: str, lookahead: Any, t: Any, kinematic: Any
) -> tuple[float, float]:
    if not isinstance(situation, Situation):
        raise ScenarioError(f"situation: expected a Situation, got {type(situation).__name__}")
    if kind not in KINDS:
        raise FormulationError(f"kind: expected 'track' or 'speed', got {kind!r}")
    if not isinstance(kinematic, bool):
        raise FormulationError(f"kinematic: expected true or false, got {kinematic!r}")
    tt = val.nonnegative_float(t, "t")
    val.at_most(tt, val.MAX_HORIZON, "t", "s")
    T = situation.horizon if lookahead is None else val.positive_float(lookahead, "lookahead")
    val.at_most(T, val.MAX_HORIZON, "lookahead", "s")
    return tt, T


def compute_bands(
    situation: Situation,
    kind: str = "track",
    *,
    lookahead: float | None = None,
    t: float = 0.0,
    kinematic: bool = False,
    limits: Limits | None = None,
    margin: float = 0.0,
    expired: Callable[[], bool] | None = None,
) -> Bands:
    """:func:`bands` with the planners' extras: other ``limits`` than the situation's, a
    ``margin`` (m) added to every required distance (planning only), and a deadline."""
    tt, T = _check(situation, kind, lookahead, t, kinematic)
    lim = situation.limits if limits is None else limits
    margin = val.nonnegative_float(margin, "margin")
    scene = build_scene(situation, tt, T, margin)
    if scene.V <= 0.0:
        raise ScenarioError(
            f"t: the own aircraft is not moving at t={tt:g} s; bands need a moving aircraft"
        )
    v_range = lim.speed_bounds(situation.v_nom) if kind == "speed" else (0.0, 0.0)
    prob = _Problem(scene, kind, kinematic, lim, v_range)
    H = scene.n
    raw, done = prob.closed_form()
    rest = [h for h in range(H) if h not in done]
    result: SearchResult | None = None
    if rest:
        sub = np.array(rest, dtype=np.int64)

        def ev(hh: IntArray, x: FloatArray) -> FloatArray:
            return prob.evaluate(sub[hh], x)

        L = np.full(sub.size, prob.L * (1.0 + 1e-9))
        slack = rounding_slack(scene)[sub]
        result = search(
            ev, sub.size, prob.lo, prob.hi, L, slack,
            n0=prob.n0, h_min=prob.h_min, tol=_TOL, expired=expired,
            max_evaluations=_evaluation_budget(scene, rest),
        )  # fmt: skip
        for k, h in enumerate(rest):
            raw += [(a, b, h) for a, b, neg in result.pieces[k] if neg]
    if kind == "track":
        deg: list[tuple[float, float, int]] = []
        base = 0.0 if not kinematic else math.degrees(prob.track0)
        for a, b, h in raw:
            lo_d = base + math.degrees(a)
            hi_d = base + math.degrees(b)
            shift = math.floor(lo_d / 360.0) * 360.0
            lo_d, hi_d = lo_d - shift, hi_d - shift
            if hi_d > 360.0:
                deg.append((lo_d, 360.0, h))
                deg.append((0.0, hi_d - 360.0, h))
            else:
                deg.append((lo_d, hi_d, h))
        raw = deg
        rng = (0.0, 360.0)
        current = math.degrees(prob.track0) % 360.0
    else:
        rng = (float(v_range[0]), float(v_range[1]))
        current = scene.V
    conflict, causes = _union(raw, scene.names)
    clear = _complement(conflict, *rng)
    # the current value: straight flight at the current velocity
    if H:
        x_now = np.full(H, 0.0 if (kind == "track" and kinematic) else (
            prob.track0 if kind == "track" else scene.V))  # fmt: skip
        now = bool(np.any(prob.evaluate(np.arange(H, dtype=np.int64), x_now) < 0.0))
    else:
        now = False
    stats: dict[str, Any] = {
        "evaluations": prob.evaluations,
        "closed_form_hazards": len(done),
        "searched_hazards": len(rest),
        "rounds": 0 if result is None else result.rounds,
        "slivers": 0 if result is None else result.slivers,
        "resolution": prob.h_min if result is not None else 0.0,
        "cut": None if result is None or not result.cut else result.cut,
    }
    return Bands(
        kind=kind,
        t=tt,
        lookahead=T,
        kinematic=kinematic,
        current=float(current),
        range=rng,
        conflict=conflict,
        clear=clear,
        conflict_causes=causes,
        conflict_now=now,
        hazards=scene.names,
        stats=stats,
    )


def bands(
    situation: Situation,
    kind: str = "track",
    *,
    lookahead: float | None = None,
    t: float = 0.0,
    kinematic: bool = False,
) -> Bands:
    """Exact conflict bands of ``situation``'s own aircraft at time ``t``.

    Parameters
    ----------
    situation : the own aircraft, its intruders and zones (:class:`~ptcot_opt.Situation`).
    kind : ``"track"`` (compass degrees) or ``"speed"`` (m/s, within the limits' ``[v_min,
        v_max]``).
    lookahead : seconds after ``t`` (default: the situation's horizon).
    t : when the own aircraft changes track or speed (s, >= 0); before it flies its nominal
        trajectory, every hazard its own.
    kinematic : ``False`` for instantaneous bands (the change happens at once), ``True`` for
        a turn at ``turn_rate_max`` (within ``a_max``) or an acceleration at ``a_max`` first
        (:mod:`ptcot_opt.conflict_bands.motion`).

    The required distance is the sum of the radii (intruders) or the zone's radius (or
    polygon) plus the own radius and the zone's margin; ``Limits.margin`` is for planning and
    is not added. See :class:`Bands` and ``formulations/bands.md``.
    """
    return compute_bands(situation, kind, lookahead=lookahead, t=t, kinematic=kinematic)
