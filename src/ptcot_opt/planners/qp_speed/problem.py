"""What the speed problem is: the sampled :class:`SpeedProblem` of one encounter (grid, overlap
windows, planning radius, separation samples) and its exact objective.

The own aircraft keeps its nominal straight path ``origin + s u`` and only its speed profile
changes. :func:`build_problem` samples an encounter on a grid from the reaction time to the
horizon, finds the exact overlap windows where the planning circle cuts the path, and puts
separation samples (:class:`Rows`) inside them. :func:`profile_cost` evaluates the objective
of a profile exactly. How the problem becomes Clarabel's matrices is
:mod:`~ptcot_opt.planners.qp_speed.assemble`; the maths is in ``formulations/qp-speed.md``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...exceptions import FormulationError
from ...hazards import Zone
from ...kinematics import Trajectory
from ...situation import DEFAULT_A_MAX, V_MAX_FACTOR, Limits, Situation
from ..along_track import along_name, cross2, path_windows, ramp_distance

__all__ = [
    "AFTER",
    "BEFORE",
    "MAX_STEPS",
    "OBJECTIVES",
    "ORDER_NAME",
    "Rows",
    "SpeedProblem",
    "build_problem",
    "grid_profile",
    "inflation_guess",
    "intruder_bounds",
    "problem_rows",
    "profile_cost",
    "sample_inflation",
]

FloatArray = NDArray[Any]  # float64 arrays (loose alias: numpy's dtype inference is noisy)
IntArray = NDArray[Any]  # int64 arrays

BEFORE, AFTER = 1, -1
ORDER_NAME = {BEFORE: "before", AFTER: "after"}
OBJECTIVES = ("default", "min-peak")
MAX_STEPS = 4000
"""Largest grid: a longer horizon gets a coarser step ``h = T / MAX_STEPS`` (``dt`` grows)."""


@dataclass(frozen=True, slots=True)
class PathIntruder:
    """An intruder as the path sees it.

    index : its position among the situation's intruders (and hazards).
    name : its hazard name (``T<i>`` if unnamed).
    trajectory : its motion.
    separation : ``r_own + r_i`` (m), what the certificate asks for.
    radius : the planning radius ``separation + margin + buffer + inflation`` (m).
    inflation : the sampling inflation in ``radius`` (m, :func:`sample_inflation`).
    """

    index: int
    name: str
    trajectory: Trajectory
    separation: float
    radius: float
    inflation: float = 0.0


@dataclass(frozen=True, slots=True)
class PathZone:
    """A no-fly zone as the path sees it: its footprint, the arc-length intervals (m from the
    own start point, sorted, disjoint) where the own circle of radius ``rho`` centred on the
    path meets the zone (:func:`zone_footprint`).

    index : the zone's hazard index (after the intruders).
    name : its hazard name (``Z<j>`` if unnamed).
    rho : ``r_own + zone margin + limits.margin`` (+ ``buffer`` in the sampled problem), m.
    stop : the start of the first footprint interval ahead of the own start (m): the own
        aircraft, whose along-track distance never decreases, must stay at or behind it for
        the whole horizon (``inf`` if the footprint lies behind or is empty).
    inside : the own start point already lies inside the footprint.
    """

    index: int
    name: str
    kind: str
    rho: float
    footprint: tuple[tuple[float, float], ...]
    stop: float
    inside: bool = False


@dataclass(frozen=True, slots=True)
class SpeedProblem:
    """One situation's sampled speed problem, in deviation form (see ``build_structure``).

    Grid ``t_k = t_r + k h``, ``k = 0..N``, from the reaction time to ``t_end`` (the horizon,
    or earlier on a long horizon: the speed is then held from ``t_end`` on). Every intruder
    whose planning circle cuts the path gives overlap **windows** (``windows``, with
    ``window_hazard[w]`` its intruder's position in ``intruders``); separation rows sit at the
    sample times ``row_tau`` (``substeps`` per step inside the windows): ``row_k`` is the step
    holding the sample, ``row_d`` its offset as a fraction of ``h``, ``row_lo``/``row_hi`` the
    arc-length interval that the planning circle covers on the path there (m from the own
    start point) and ``row_window`` its window (a time inside two windows gives a row for
    each). ``forced[w]`` is the side that the nominal flight before ``t_r`` already fixes (or
    0). Every zone the own aircraft could reach gives one row, ``zone_rows``: its along-track
    distance at the horizon stays behind the zone's ``stop`` (it never decreases, so that
    holds at every time).
    """

    t: FloatArray
    h: float
    t_r: float
    horizon: float
    v0: float
    a_nom: float
    v_lo: float
    v_hi: float
    a_max: float  # the along-track bound: Limits.a_along
    V: float
    origin: FloatArray
    direction: FloatArray
    intruders: tuple[PathIntruder, ...] = ()
    zones: tuple[PathZone, ...] = ()
    windows: tuple[tuple[float, float], ...] = ()
    window_hazard: tuple[int, ...] = ()
    forced: tuple[int, ...] = ()
    a_name: str = "a_max"  # the Limits field a_max stands for, in messages
    row_tau: FloatArray = field(default_factory=lambda: np.empty(0))
    row_k: IntArray = field(default_factory=lambda: np.empty(0, dtype=np.int64))
    row_d: FloatArray = field(default_factory=lambda: np.empty(0))
    row_lo: FloatArray = field(default_factory=lambda: np.empty(0))
    row_hi: FloatArray = field(default_factory=lambda: np.empty(0))
    row_window: IntArray = field(default_factory=lambda: np.empty(0, dtype=np.int64))
    zone_rows: Rows = field(default_factory=lambda: Rows.empty())
    zone_row_hazard: tuple[int, ...] = ()  # the position in ``zones`` of each zone row
    infeasible: str = ""
    coarsened: str = ""  # why the grid step is larger than dt, or ""

    @property
    def t_end(self) -> float:
        """The grid's last time; after it the plan holds its speed to the horizon."""
        return float(self.t[-1])

    @property
    def tail(self) -> float:
        """``H - t_end`` (s): the held tail, 0 when the grid reaches the horizon."""
        return self.horizon - self.t_end

    @property
    def N(self) -> int:
        return int(self.t.size - 1)

    @property
    def T(self) -> float:
        return self.horizon - self.t_r

    @property
    def radius(self) -> float:
        """The largest planning radius (m): the scale of tolerances and repair back-offs."""
        radii = [x.radius for x in self.intruders] + [z.rho for z in self.zones]
        return max(radii, default=1.0)

    @property
    def inflation(self) -> float:
        """The largest sampling inflation of an intruder's planning radius (m)."""
        return max((x.inflation for x in self.intruders), default=0.0)

    @property
    def s_nom(self) -> FloatArray:
        return self.s_nom_at(self.t)

    @property
    def v_nom(self) -> FloatArray:
        return self.v0 + self.a_nom * self.t

    def s_nom_at(self, tau: ArrayLike) -> FloatArray:
        """Nominal along-track distance at any times (m)."""
        tau = np.asarray(tau, dtype=float)
        return self.v0 * tau + 0.5 * self.a_nom * tau * tau

    def chord(
        self, tau: ArrayLike, intruder: int = 0
    ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
        """``(s_lo, s_hi, cuts)``: the path interval inside the planning circle of
        ``intruders[intruder]`` at times tau."""
        x = self.intruders[intruder]
        rel = x.trajectory.position(np.atleast_1d(np.asarray(tau, dtype=float))) - self.origin
        u = self.direction
        along = rel @ u
        cross = u[0] * rel[:, 1] - u[1] * rel[:, 0]
        R = x.radius
        cuts = np.abs(cross) < R
        half = np.sqrt(np.maximum(R * R - cross * cross, 0.0))
        return np.where(cuts, along - half, np.nan), np.where(cuts, along + half, np.nan), cuts

    def window_chord(
        self, tau: ArrayLike, w: int
    ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
        """:meth:`chord` of window ``w``'s intruder."""
        return self.chord(tau, self.window_hazard[w])

    def row_bounds(self, sides: IntArray) -> FloatArray:
        """Bound on ``s - s_nom`` of each separation row for the given sides (m)."""
        s_nom = self.s_nom_at(self.row_tau)
        return np.where(sides == BEFORE, self.row_hi - s_nom, self.row_lo - s_nom)

    def order_sides(self, orders: Sequence[int]) -> IntArray:
        """Per-row sides of an order (one side per window)."""
        return np.asarray(orders, dtype=np.int64)[self.row_window]

    def window_of(self, tau: FloatArray, intruder: int | None = None) -> IntArray:
        """The window (of ``intruder``, or of any) holding each time, -1 if none (the last
        one where windows overlap)."""
        out = np.full(tau.shape, -1, dtype=np.int64)
        for w, (lo, hi) in enumerate(self.windows):
            if intruder is not None and self.window_hazard[w] != intruder:
                continue
            out[(tau > lo) & (tau < hi)] = w
        return out

    def windows_of(self, intruder: int) -> list[int]:
        """The windows of ``intruders[intruder]``."""
        return [w for w, i in enumerate(self.window_hazard) if i == intruder]


def intruder_bounds(
    intruder: Trajectory, windows: Sequence[tuple[float, float]], pad: float, H: float
) -> tuple[float, float]:
    """Largest intruder speed and acceleration (m/s, m/s²) over the windows padded by ``pad``
    (exact: on a constant-acceleration piece the speed is convex in time, so its largest value
    is at a piece end or a window end). 0 without windows."""
    ts: list[FloatArray] = []
    bps = intruder.windows(H)
    for lo, hi in windows:
        a, b = max(0.0, lo - pad), min(H, hi + pad)
        inner = bps[(bps > a) & (bps < b)]
        ts.append(np.concatenate([[a, b], inner, np.maximum(inner - 1e-9 * (1.0 + H), a)]))
    if not ts:
        return 0.0, 0.0
    tt = np.concatenate(ts)
    return (
        float(np.max(np.hypot(*intruder.velocity(tt).T))),
        float(np.max(np.hypot(*intruder.acceleration(tt).T))),
    )


def _near_bounds(
    traj: Trajectory, origin: FloatArray, u: FloatArray, R: float, pad: float, H: float
) -> tuple[float, float]:
    """:func:`intruder_bounds` over the windows of radius ``R`` (the same numbers; for a
    straight constant-velocity intruder without computing the windows: its speed is the same
    everywhere, so only whether a window exists matters, and its cross-track offset is linear
    in time)."""
    if traj.n_segments == 1 and not np.any(traj.a):
        c0 = cross2(u, traj.p[0] - origin)
        c1 = cross2(u, traj.v[0])
        crosses = c1 != 0.0 and 0.0 < -c0 / c1 < H  # the line itself is crossed
        closest = 0.0 if crosses else min(abs(c0), abs(c0 + c1 * H))
        if closest >= R:
            return 0.0, 0.0
        return float(np.max(np.hypot(*traj.v[:1].T))), 0.0
    return intruder_bounds(traj, path_windows(traj, origin, u, R, H), pad, H)


def sample_inflation(R: float, spacing: float, v_rel: float, a_rel: float) -> float:
    """Radius increase that makes samples ``spacing`` apart safe in between (m).

    ``f = d²`` has ``f'' = 2|v_rel|² + 2 r·a_rel <= 2 v_rel² + 2 d a_rel``; with
    ``f >= R_p²`` at both ends of a step, ``f >= R_p² - f''_max spacing²/8`` inside it, so
    ``R_p = sqrt(R² + f''_max spacing²/8)`` keeps ``d >= R`` (d near R_p: an estimate used only
    to save certification rounds; the exact certificate decides).
    """
    d = R + v_rel * spacing
    M = 2.0 * v_rel * v_rel + 2.0 * d * a_rel
    return math.sqrt(R * R + M * spacing * spacing / 8.0) - R


def inflation_guess(
    v0: float, a_nom: float, H: float, v_hi: float, a_max: float
) -> tuple[float, float]:
    """The own speed and acceleration bounds (m/s, m/s²) of the first inflation guess: at most
    the limits, and at most the defaults of :class:`~ptcot_opt.situation.Limits` (``v_max``,
    twice the nominal speed, and ``a_max``, 2 m/s²; ``situation.V_MAX_FACTOR`` and
    ``DEFAULT_A_MAX``).

    Capped, so that relaxing ``v_max`` or ``a_max`` never enlarges the planning circle (a
    relaxed limit must never lose a plan); a plan that moves faster is certified exactly, and
    re-planned with the inflation of its own motion if it fails (:meth:`QPSpeed.plan`).
    """
    v_own = min(v_hi, max(V_MAX_FACTOR * v0, abs(v0 + a_nom * H)))
    return v_own, min(a_max, max(DEFAULT_A_MAX, abs(a_nom)))


def _disc_chord(c: FloatArray, R: float, origin: FloatArray, u: FloatArray) -> tuple[float, float]:
    """The open interval of ``s`` where ``origin + s u`` is within ``R`` of ``c`` (empty:
    ``(nan, nan)``)."""
    d = c - origin
    along, cross = float(d @ u), cross2(u, d)
    if abs(cross) >= R:
        return math.nan, math.nan
    half = math.sqrt((R - cross) * (R + cross))
    return along - half, along + half


def _slab(c0: float, c1: float, lo: float, hi: float) -> tuple[float, float]:
    """The ``s`` with ``lo < c0 + c1 s < hi`` (an interval; may be empty or unbounded)."""
    if c1 == 0.0:
        return (-math.inf, math.inf) if lo < c0 < hi else (math.nan, math.nan)
    a, b = (lo - c0) / c1, (hi - c0) / c1
    return (a, b) if a < b else (b, a)


def zone_footprint(
    zone: Zone, origin: FloatArray, u: FloatArray, rho: float
) -> tuple[tuple[float, float], ...]:
    """The arc-length intervals of the line ``origin + s u`` where a circle of radius ``rho``
    centred on it meets the zone: ``signed_distance(origin + s u) < rho`` (exact).

    A circle of radius ``R`` gives the chord of the circle of radius ``R + rho``. A polygon
    ``P`` gives the line's intersection with ``P ⊕ disc(rho)``, which is the union of the
    polygon and, for every edge ``AB``, its capsule ``{x : dist(x, AB) < rho}``. A capsule is
    convex, so it cuts the line in one interval: the hull of the chords of the discs at ``A``
    and ``B`` and of the edge's rectangle (``0 <= (x - A)·t <= |AB|`` and ``|(x - A)·n| <
    rho``, two slabs, each linear in ``s``). The polygon's boundary lies inside the capsules, so
    a gap between the merged capsule intervals is wholly inside the polygon or wholly outside
    it: its midpoint decides. See ``formulations/qp-speed.md`` §4.
    """
    if zone.kind == "circle":
        centre = np.asarray(zone.centre, dtype=float)
        lo, hi = _disc_chord(centre, float(zone.radius or 0.0) + rho, origin, u)
        return () if math.isnan(lo) else ((lo, hi),)
    V = zone.vertex_array
    B = np.roll(V, -1, axis=0)
    parts: list[tuple[float, float]] = []
    for A_, B_ in zip(V, B, strict=True):
        e = B_ - A_
        L = float(np.hypot(*e))
        t_e = e / L
        n_e = np.array([t_e[1], -t_e[0]])
        cand = [_disc_chord(A_, rho, origin, u), _disc_chord(B_, rho, origin, u)]
        w0, w1 = _slab(float((origin - A_) @ t_e), float(u @ t_e), 0.0, L)
        n0, n1 = _slab(float((origin - A_) @ n_e), float(u @ n_e), -rho, rho)
        if not (math.isnan(w0) or math.isnan(n0)):
            cand.append((max(w0, n0), min(w1, n1)))
        good = [(lo, hi) for lo, hi in cand if not math.isnan(lo) and lo < hi]
        if good:
            parts.append((min(lo for lo, _ in good), max(hi for _, hi in good)))
    merged = _merge(parts)
    out: list[tuple[float, float]] = []
    for j, (lo, hi) in enumerate(merged):
        if out and j > 0:
            mid = 0.5 * (merged[j - 1][1] + lo)
            if float(zone.signed_distance(origin + mid * u)) < 0.0:  # the gap is inside
                out[-1] = (out[-1][0], hi)
                continue
        out.append((lo, hi))
    return tuple(out)


def _merge(parts: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    out: list[tuple[float, float]] = []
    for lo, hi in sorted(parts):
        if out and lo <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], hi))
        else:
            out.append((lo, hi))
    return out


def path_zone(
    zone: Zone, index: int, name: str, origin: FloatArray, u: FloatArray, rho: float
) -> PathZone:
    """``zone`` seen from the path (:class:`PathZone`)."""
    fp = zone_footprint(zone, origin, u, rho)
    inside = any(lo < 0.0 < hi for lo, hi in fp)
    ahead = [lo for lo, _ in fp if lo >= 0.0]
    stop = min(ahead, default=math.inf)
    return PathZone(index, name, zone.kind, rho, fp, stop, inside)


def build_problem(
    situation: Situation,
    limits: Limits,
    *,
    dt: float = 1.0,
    buffer: float = 0.01,
    substeps: int = 4,
    inflate: bool = True,
    inflation: float | Sequence[float] | None = None,
) -> SpeedProblem:
    """Sample ``situation`` on a grid of step <= ``dt`` from ``reaction_time`` to the horizon.

    The grid has ``N = min(ceil(T / dt), MAX_STEPS)`` steps of ``h = T / N``: a horizon too
    long for ``dt`` gets a coarser step, and a horizon shorter than ``dt`` one step. Intruder
    ``i``'s planning circle has radius ``r_own + r_i + limits.margin + buffer``, plus, when
    ``inflate``, the ``inflation`` given (one number, or one per intruder) or else the first
    guess of :func:`sample_inflation` (own speed and acceleration of :func:`inflation_guess`,
    the intruder's largest speed and acceleration near its overlap windows); ``buffer`` (m)
    absorbs the solver's tolerance, so a plan tight on a circle is still certified against
    ``r_own + r_i``. Inside the overlap windows separation is sampled ``substeps`` times per
    step. A zone is seen through its footprint on the path, for the own circle of radius
    ``r_own + zone margin + limits.margin + buffer`` (:func:`zone_footprint`).
    """
    own = situation.own
    H = situation.horizon
    v0 = own.speed
    u = own.v / v0
    a_vec = own.a
    a_nom = float(a_vec @ u)
    if abs(cross2(u, a_vec)) > 1e-9 * max(1.0, float(np.hypot(*a_vec))):
        raise FormulationError(
            "own.acceleration: qp-speed keeps the nominal straight path, so the own "
            "acceleration must be along its velocity (got a cross-track component)"
        )
    v_lo, v_hi = limits.speed_bounds(v0)
    t_r = float(limits.reaction_time)
    infeasible = ""
    if t_r >= H:
        infeasible = f"reaction_time={t_r:g} s is not before the horizon {H:g} s"
        t_r = H - min(dt, 0.5 * H)
    origin = own.p
    names = situation.hazard_names
    n_int = len(situation.intruders)
    trajs = [situation.intruder_trajectory(i) for i in range(n_int)]
    seps = [situation.separation_to(i) for i in range(n_int)]
    R0 = [sep + limits.margin + buffer for sep in seps]
    if inflation is None or isinstance(inflation, (int, float)):
        given: list[float | None] = [None if inflation is None else float(inflation)] * n_int
    else:
        given = [float(x) for x in inflation]
    t_end = H
    coarsened = ""
    if (H - t_r) / dt > MAX_STEPS + 1e-9 and a_nom == 0.0:
        # a long horizon: grid the conflicts and as long again to recover, at dt if the
        # steps allow, and hold the speed from t_end on (exact in the objective)
        ends = [
            hi for i in range(n_int) for _, hi in path_windows(trajs[i], origin, u, 2.0 * R0[i], H)
        ]
        last = max([t_r, *ends])
        t_end = min(H, max(t_r + 2.0 * (last - t_r) + dt, t_r + MAX_STEPS * dt))
    for _ in range(2):
        N = min(max(1, math.ceil((t_end - t_r) / dt - 1e-9)), MAX_STEPS)
        h = (t_end - t_r) / N
        t = t_r + h * np.arange(N + 1)
        infl = [0.0] * n_int
        wins: list[list[tuple[float, float]]] = []
        for i in range(n_int):
            g = given[i]
            if inflate and g is not None:
                infl[i] = g
            elif inflate:  # the first guess: see inflation_guess
                v_int, a_int = _near_bounds(trajs[i], origin, u, R0[i], h, H)
                v_own, a_own = inflation_guess(v0, a_nom, H, v_hi, limits.a_along)
                infl[i] = sample_inflation(R0[i], h / substeps, v_own + v_int, a_own + a_int)
            wins.append(path_windows(trajs[i], origin, u, R0[i] + infl[i], H))
        if t_end >= H or all(hi < t_end for ws in wins for _, hi in ws):
            break
        t_end = H  # a circle still cuts the path at the grid's end: grid the horizon
    if h > dt * (1.0 + 1e-9):
        coarsened = (
            f"the grid step was coarsened from dt={dt:g} s to h={h:.4g} s so that "
            f"[{t_r:g}, {t_end:.6g}] s has at most MAX_STEPS={MAX_STEPS} steps"
        )
    intruders = tuple(
        PathIntruder(i, names[i], trajs[i], seps[i], R0[i] + infl[i], infl[i]) for i in range(n_int)
    )
    zones = tuple(
        path_zone(
            z,
            n_int + j,
            names[n_int + j],
            origin,
            u,
            own.radius + z.margin + limits.margin + buffer,
        )
        for j, z in enumerate(situation.zones)
    )
    base = SpeedProblem(
        t=t,
        h=h,
        t_r=t_r,
        horizon=H,
        v0=v0,
        a_nom=a_nom,
        v_lo=v_lo,
        v_hi=v_hi,
        a_max=limits.a_along,
        V=max(v0, 1.0),
        origin=origin,
        direction=u,
        intruders=intruders,
        zones=zones,
        windows=tuple(w for ws in wins for w in ws),
        window_hazard=tuple(i for i, ws in enumerate(wins) for _ in ws),
        a_name=along_name(limits),
    )
    # separation rows: substeps per step, kept where the circle cuts the path, after t_r;
    # window by window (a time inside two windows gives a row for each)
    frac = np.arange(substeps) / substeps
    tau_all: FloatArray = np.append((t[:-1, None] + h * frac[None, :]).ravel(), t[-1])
    ks_all: IntArray = np.append(np.repeat(np.arange(N), substeps), N)
    ds_all: FloatArray = np.append(np.tile(frac, N), 0.0)
    keep = tau_all > t_r
    tau_all, ks_all, ds_all = tau_all[keep], ks_all[keep], ds_all[keep]
    parts: list[tuple[FloatArray, ...]] = []
    for w, (lo, hi) in enumerate(base.windows):
        inside = (tau_all > lo) & (tau_all < hi)
        tau, ks, ds = tau_all[inside], ks_all[inside], ds_all[inside]
        s_lo, s_hi, cuts = base.window_chord(tau, w)
        win = np.full(int(np.count_nonzero(cuts)), w, dtype=np.int64)
        parts.append((tau[cuts], ks[cuts], ds[cuts], s_lo[cuts], s_hi[cuts], win))
    cols: list[Any] = [
        np.concatenate([p[c] for p in parts]) if parts else np.empty(0) for c in range(6)
    ]
    # orders fixed by the nominal flight before the reaction time (no change possible there)
    forced: list[int] = []
    for w, (lo, hi) in enumerate(base.windows):
        if lo > t_r:
            forced.append(0)
            continue
        tt = np.linspace(lo, min(hi, t_r), 65)
        slo, shi, c = base.window_chord(tt, w)
        sn = base.s_nom_at(tt)
        side = np.where(sn >= shi, BEFORE, np.where(sn <= slo, AFTER, 2))[c]
        if np.any(side == 2) or (np.any(side == BEFORE) and np.any(side == AFTER)):
            bad = tt[c][int(np.argmax(side != side[0]))] if side.size else lo
            who = f" of {intruders[base.window_hazard[w]].name}" if n_int > 1 else ""
            infeasible = infeasible or (
                f"the planning circle{who} already covers the own position near "
                f"t={bad:.2f} s, before reaction_time={t_r:g} s: no speed change can help"
            )
            forced.append(0)
        else:
            forced.append(int(side[0]) if side.size else 0)
    v_r = v0 + a_nom * t_r
    if not infeasible and not limits.speed_within(v_r, v0):
        infeasible = (
            f"the nominal speed at reaction_time, {v_r:.2f} m/s, is outside "
            f"[v_min, v_max] = [{v_lo:g}, {v_hi:g}] m/s"
        )
    # zones: one row each, the along-track distance at the horizon behind the stop, for the
    # zones that the fastest profile could reach (the others cannot be met)
    s_fast = float(base.s_nom_at(t_r)) + float(ramp_distance(H - t_r, v_r, limits.a_along, v_hi))
    zk, zd, zb, zhaz = [], [], [], []
    for j, z in enumerate(zones):
        if z.inside and not infeasible:
            infeasible = f"the own circle already meets zone {z.name} at t=0"
        if math.isfinite(z.stop) and s_fast > z.stop:
            zk.append(N)
            zd.append(base.tail / h)
            zb.append(z.stop - float(base.s_nom_at(H)))
            zhaz.append(j)
    m = len(zk)
    zone_rows = Rows(
        np.asarray(zk, dtype=np.int64),
        np.asarray(zd, dtype=float),
        np.full(m, AFTER, dtype=np.int64),
        np.asarray(zb, dtype=float),
        np.full(m, H),
    )
    return replace(
        base,
        forced=tuple(forced),
        row_tau=cols[0],
        row_k=cols[1].astype(np.int64),
        row_d=cols[2],
        row_lo=cols[3],
        row_hi=cols[4],
        row_window=cols[5].astype(np.int64),
        zone_rows=zone_rows,
        zone_row_hazard=tuple(zhaz),
        infeasible=infeasible,
        coarsened=coarsened,
    )


# --------------------------------------------------------------------------- separation rows
@dataclass(frozen=True, slots=True)
class Rows:
    """Separation rows: step ``k``, offset ``d`` (fraction of h), side, bound on ``s - s_nom``."""

    k: IntArray
    d: FloatArray
    side: IntArray
    bound: FloatArray
    tau: FloatArray

    @staticmethod
    def empty() -> Rows:
        z = np.empty(0)
        zi = np.empty(0, dtype=np.int64)
        return Rows(zi, z, zi, z, z)

    def __add__(self, other: Rows) -> Rows:
        return Rows(
            np.concatenate([self.k, other.k]),
            np.concatenate([self.d, other.d]),
            np.concatenate([self.side, other.side]),
            np.concatenate([self.bound, other.bound]),
            np.concatenate([self.tau, other.tau]),
        )

    def __len__(self) -> int:
        return int(self.k.size)


def problem_rows(prob: SpeedProblem, sides: IntArray) -> Rows:
    """The problem's separation rows with the given per-row sides (0: row unused)."""
    sides = np.asarray(sides, dtype=np.int64)
    use = sides != 0
    bound = prob.row_bounds(sides)
    return Rows(prob.row_k[use], prob.row_d[use], sides[use], bound[use], prob.row_tau[use])


# --------------------------------------------------------------------------- evaluation
def grid_profile(prob: SpeedProblem, alpha: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Exact ``(sigma, e)`` on the grid from the acceleration deviations."""
    h = prob.h
    e = np.concatenate([[0.0], np.cumsum(alpha * h)])
    ds = e[:-1] * h + 0.5 * alpha * h * h
    sigma = np.concatenate([[0.0], np.cumsum(ds)])
    return sigma, e


def profile_cost(prob: SpeedProblem, alpha: FloatArray, *, w_a: float, w_T: float) -> float:
    r"""The default objective :math:`J` of a profile given by its acceleration deviations.

    Exact for piecewise-constant acceleration: see :func:`build_structure`.
    """
    sigma, e = grid_profile(prob, alpha)
    h, V, T = prob.h, prob.V, prob.T
    speed = h / 3.0 * float(np.sum(e[:-1] ** 2 + e[:-1] * e[1:] + e[1:] ** 2))
    acc = h * float(np.sum(alpha**2))
    L = prob.tail  # the held tail: e constant, no acceleration, the lag keeps growing
    speed += e[-1] ** 2 * L
    lag = sigma[-1] + e[-1] * L
    return speed / (V * V * T) + w_a * acc / (prob.a_max**2 * T) + w_T * (lag / (V * T)) ** 2
