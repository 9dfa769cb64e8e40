"""The NLPs' problem data: the sampled grid, the nominal frame, the length unit, the planning
window, the weights, and the stage-wise layout the formulations share.

``formulations/nlp-heading.md`` ("Frame, units, grid") states all of it in words. In short: a
uniform grid :math:`t_k = k\\,\\Delta t` over the planning window :math:`T`
(:func:`planning_window`), in the nominal frame (:func:`~ptcot_opt.geometry.nominal_frame`:
origin at the own aircraft's start, :math:`x` along its nominal track, :math:`y` to its
left), in units of :math:`L` (:func:`length_unit`) and :math:`L/V`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ..._types import FloatArray
from ...geometry import nominal_frame
from ...planning import Limits, Situation
from .zones import convex_pieces, separation

__all__ = [
    "START_MARGIN_SHARE",
    "WINDOW_PAD",
    "Disc",
    "Flight",
    "Layout",
    "Piece",
    "Setup",
    "Weights",
    "estimate",
    "hazard_param_size",
    "hazard_params",
    "hazard_rows",
    "holding",
    "length_unit",
    "nominal_distance",
    "planning_window",
    "setup",
    "signature",
    "speed_refusal",
    "stages",
    "start_margins",
    "start_refusal",
]


class Flight(Protocol):
    """What a warm start needs of a trajectory: positions and velocities at times."""

    def position(self, t: Any) -> FloatArray: ...

    def velocity(self, t: Any) -> FloatArray: ...


@dataclass(frozen=True, slots=True)
class Weights:
    """The objective's weights (``formulations/nlp-heading.md``, "Objective"): cross-track,
    peak cross-track, along-track lag and effort."""

    w_cross_track: float = 1.0
    w_peak: float = 1.0
    w_lag: float = 0.05
    w_effort: float = 0.01


@dataclass(frozen=True, slots=True)
class Disc:
    """A round hazard on the grid: an intruder (its samples) or a circle zone (its centre).

    ``qx, qy`` are its centre at the samples (units of L); ``r_base`` (m) is the separation it
    needs: ``r_own + r_i + Limits.margin`` (an intruder) or ``radius + zone margin + r_own +
    Limits.margin`` (a zone); ``chord_margin`` (m) is its sampling margin δ.
    """

    index: int  # in Situation.hazards (intruders, then zones)
    name: str
    kind: str  # "intruder" | "zone"
    qx: FloatArray
    qy: FloatArray
    r_base: float
    chord_margin: float


@dataclass(frozen=True, slots=True)
class Piece:
    """A convex piece of a polygon zone (:func:`~.zones.convex_pieces`), vertices in units of L
    (nominal frame); ``r_base = r_own + zone margin + Limits.margin`` (m)."""

    index: int
    name: str
    vx: FloatArray
    vy: FloatArray
    r_base: float
    chord_margin: float

    @property
    def vertices(self) -> FloatArray:
        return np.stack([self.vx, self.vy], axis=1)


@dataclass(frozen=True, slots=True)
class Setup:
    """One situation on one grid, in the nondimensional nominal frame.

    ``L`` is the length unit of the decision variables: ``max(R + margin, c)`` with ``c`` the
    largest displacement relative to a hazard over one step (the chord of the sampling
    margin). The objective's lengths are in units of ``R``: ``rU + rT`` of the first intruder
    (``2 rU`` without intruders). The NLP minimises ``J / kappa`` with ``kappa = (L / R)²``
    (same minimiser), and the objective is reported as ``J``. On the thesis suite ``L = R``
    (``kappa = 1``); with 1 m radii and a 2 s step, ``L`` is the 600 m chord instead of 2 m
    (coordinates stay O(N), not O(10⁴)).

    ``hazards`` are the separation constraints: every intruder and every circle zone is a
    :class:`Disc`, every convex piece of a polygon zone a :class:`Piece` (discs first).
    """

    sit: Situation
    limits: Limits
    N: int
    T: float
    dt: float  # s
    L: float  # length unit (m)
    V: float  # speed unit (m/s)
    origin: FloatArray
    e1: FloatArray
    e2: FloatArray
    discs: tuple[Disc, ...]
    pieces: tuple[Piece, ...]
    k_start: int  # first step that may manoeuvre
    s_nom: float  # nominal along-track progress at T, units of L
    R: float  # the objective's length unit (m)
    kappa: float = 1.0  # (L / R)²: the objective in units of R is kappa * J_nlp
    t_rec: float = 0.0  # s: how long the own aircraft slows back to v_max (Limits.recovery_time)

    @property
    def enc(self) -> Situation:
        return self.sit

    @property
    def hazards(self) -> tuple[Disc | Piece, ...]:
        return (*self.discs, *self.pieces)

    @property
    def structure(self) -> tuple[int, tuple[int, ...]]:
        """What the NLP's shape depends on: the number of discs, the pieces' vertex counts."""
        return len(self.discs), tuple(p.vx.size for p in self.pieces)

    @property
    def chord_margins(self) -> tuple[float, ...]:
        return tuple(h.chord_margin for h in self.hazards)

    # the one-intruder view (scp, tests)
    @property
    def qx(self) -> FloatArray:
        return self.discs[0].qx

    @property
    def qy(self) -> FloatArray:
        return self.discs[0].qy

    @property
    def r_base(self) -> float:
        return self.discs[0].r_base

    @property
    def chord_margin(self) -> float:
        return self.discs[0].chord_margin

    def distance(self, t: Any) -> FloatArray:
        """The nominal along-track distance (m) at times ``t`` (s): ``V t``, or, while the
        own aircraft slows back to ``v_max`` (``t_rec > 0``), that recovery at
        ``Limits.overspeed_decay`` followed by ``v_max``."""
        return nominal_distance(t, self.V, self.limits, self.t_rec)

    @property
    def start_times(self) -> FloatArray:
        """Where a start is sampled for the grid's times: the times themselves, or, while
        the own aircraft slows back to ``v_max``, ``d(t_k)/V`` (:meth:`distance`): a start
        is a path flown at ``V`` (the rule's, nlp-heading's, the nominal), and the samples
        put it on the recovering nominal's schedule (:meth:`~.path.PathForm.guess`)."""
        t = self.times
        return t if self.t_rec == 0.0 else self.distance(t) / self.V

    def nominal_speed(self, t: Any) -> FloatArray:
        """The nominal speed (m/s) at times ``t`` (s): the derivative of :meth:`distance`."""
        tt = np.asarray(t, dtype=float)
        if self.t_rec == 0.0:
            return np.full(tt.shape, self.V)
        return self.limits.v_max_at(tt, self.V, self.V)

    @property
    def dth(self) -> float:
        return self.dt * self.V / self.L

    @property
    def times(self) -> FloatArray:
        return np.linspace(0.0, self.T, self.N + 1)

    def local(self, pts: FloatArray) -> tuple[FloatArray, FloatArray]:
        d = (pts - self.origin) / self.L
        return d @ self.e1, d @ self.e2

    def vec_local(self, v: FloatArray, unit: float) -> tuple[FloatArray, FloatArray]:
        return (v @ self.e1) / unit, (v @ self.e2) / unit

    def world_vec(self, vx: FloatArray, vy: FloatArray, unit: float) -> FloatArray:
        return unit * (np.outer(vx, self.e1) + np.outer(vy, self.e2))

    def piece_angles(self, X: FloatArray, Y: FloatArray) -> FloatArray:
        """The separating directions' angles (rad, nominal frame) of the points ``(X, Y)``
        (units of L) from each piece: shape ``(pieces, points)``."""
        pts = np.stack([X, Y], axis=1)
        out = np.empty((len(self.pieces), X.size))
        for j, pc in enumerate(self.pieces):
            _, d = separation(pc.vertices, pts)
            out[j] = np.arctan2(d[:, 1], d[:, 0])
        return out


def nominal_distance(t: Any, V: float, limits: Limits, t_rec: float) -> FloatArray:
    """The along-track distance (m) at times ``t`` of an aircraft that starts at ``V`` and
    slows at ``limits.overspeed_decay`` for ``t_rec`` s (0: it holds ``V``), then holds the
    speed reached."""
    tt = np.asarray(t, dtype=float)
    if t_rec == 0.0 or limits.overspeed_decay is None:
        return V * tt
    r = limits.overspeed_decay
    tr = np.minimum(tt, t_rec)
    return V * tr - 0.5 * r * tr * tr + (V - r * t_rec) * np.maximum(tt - t_rec, 0.0)


def holding(limits: Limits, speed: float) -> Limits:
    """``limits`` for the starts of a search that plans a recovery from ``speed`` above
    ``v_max`` (:attr:`Limits.overspeed_decay`): no decay, and ``v_max`` raised to hold the
    speed. The planners that give the starts (the pairwise rule, qp-speed, nlp-heading)
    plan no recovery; their constant-speed paths are re-timed to the recovery by the
    formulation's guess (:meth:`~.path.PathForm.guess`)."""
    if limits.recovery_time(speed, speed) == 0.0:
        return limits
    return limits.replace(overspeed_decay=None, v_max=1.001 * speed)


def length_unit(r_base: float, chord: float) -> float:
    """The NLP's length unit (m): the separation radius ``r_base``, or the step's relative
    chord ``c`` when that is longer (small radii, long steps), so that the sampled radius
    (``r_base + δ``, about ``c/2`` then), a step and the separation rows are all O(1).

    With ``r_base`` alone, 1 m radii put the coordinates at O(10⁴) units and the sampled
    radius at 150 units: fatrop then looped for ever inside its first iteration (an
    inertia correction without an upper bound) and IPOPT hit its iteration limit.
    """
    return max(r_base, chord)


#: The planning window ends this long (s) after the nominal conflict, at the least.
WINDOW_PAD = 300.0

#: The largest share of the own aircraft's current clearance from a hazard that its planning
#: margin may be (:func:`start_margins`).
START_MARGIN_SHARE = 0.5


def planning_window(sit: Situation) -> float:
    """The time (s) by which the plan is back on the nominal path: the horizon, capped at
    ``t_out + max(t_out, WINDOW_PAD)`` (``t_out`` the end of the nominal plan's last conflict
    with any hazard).

    A horizon of 300 s or less is never capped (the thesis and random suites). A long horizon
    (1e6 s) would otherwise put a 6667 s step on the 150-step grid, and a sampling margin of
    1000 km. After the window the own aircraft flies its nominal velocity; the certificate
    still covers the whole horizon.
    """
    T = sit.horizon
    ends = [float(iv[1]) for c in sit.conflicts() for iv in c.intervals]
    if not ends:
        return T
    t_out = max(ends)
    return min(T, t_out + max(t_out, WINDOW_PAD))


def _chord_margin(r: float, chord: float) -> float:
    """δ with ``sqrt((r + δ)² - c²/4) = r``: a straight relative chord of length ``c`` whose
    ends are ``r + δ`` from a point stays ``r`` from it (and so from any set)."""
    return math.sqrt(r * r + 0.25 * chord * chord) - r


def start_margins(sit: Situation, margin: float) -> tuple[float, ...]:
    """The planning margin toward each hazard (m, in :attr:`Situation.hazards` order):
    ``margin``, but at most :data:`START_MARGIN_SHARE` of the clearance the own aircraft has
    from the hazard now (exactly, without the margin; 0 when it has none). Every plan starts
    where the aircraft is, and the first sample is one step later: a margin the start
    already violates is a constraint that no plan meets near it, and the NLP ends in local
    infeasibility although separated plans exist (a pair 9.6 km apart with 9.26 km
    separation and a 926 m margin, converging: every start of nlp-path, nlp-heading and
    scp-path; in BlueSky's random airspace after resume-navigation turned two aircraft
    back towards each other). The certificate never uses the margin, so a plan is no less
    safe for it."""
    out = []
    for h in range(sit.n_hazards):
        c = sit.clearance_at_start(h)
        out.append(min(margin, START_MARGIN_SHARE * max(c, 0.0)))
    return tuple(out)


def setup(sit: Situation, limits: Limits, N: int, own_speed_max: float) -> Setup:
    """The problem data of ``sit`` on an ``N``-step grid; ``own_speed_max`` (m/s) bounds the
    own aircraft's speed in the chords of the sampling margins. The planning margin toward
    each hazard is :func:`start_margins`' (``Limits.margin`` unless the start is within it)."""
    T = planning_window(sit)
    dt = T / N
    V = sit.own.speed
    origin, e1, e2 = nominal_frame(sit.own.p, sit.own.v)
    t = np.linspace(0.0, T, N + 1)
    r_own = sit.own.radius
    m = limits.margin
    mh = start_margins(sit, m) if m > 0.0 else (0.0,) * sit.n_hazards
    R = sit.separation_to(0) if sit.intruders else 2.0 * r_own
    names = sit.hazard_names
    # (index, name, kind, centre samples (m), r_base, chord)
    raw: list[tuple[int, str, str, FloatArray, float, float]] = []
    for i in range(len(sit.intruders)):
        tr = sit.intruder_trajectory(i)
        v_i = float(np.hypot(*tr.velocity(t).T).max())
        raw.append(
            (i, names[i], "intruder", tr.position(t), sit.separation_to(i) + mh[i],
             (own_speed_max + v_i) * dt)
        )  # fmt: skip
    n_int = len(sit.intruders)
    polys: list[tuple[int, str, FloatArray, float]] = []
    for j, z in enumerate(sit.zones):
        h = n_int + j
        if z.kind == "circle":
            c = np.broadcast_to(np.asarray(z.centre, dtype=float), (N + 1, 2))
            rb = float(z.radius) + z.margin + r_own + mh[h]  # type: ignore[arg-type]
            raw.append((h, names[h], "zone", c, rb, own_speed_max * dt))
        else:
            for pc in convex_pieces(z.vertex_array):
                polys.append((h, names[h], pc, r_own + z.margin + mh[h]))
    chords = [c for *_, c in raw] + [own_speed_max * dt] * len(polys)
    L = length_unit(R + m, max(chords, default=0.0))
    kappa = 1.0 if L == R else (L / R) ** 2
    discs = []
    for h, name, kind, q, rb, chord in raw:
        ql = (q - origin) / L
        discs.append(Disc(h, name, kind, ql @ e1, ql @ e2, rb, _chord_margin(rb, chord)))
    pieces = []
    for h, name, pc, rb in polys:
        vl = (pc - origin) / L
        pieces.append(Piece(h, name, vl @ e1, vl @ e2, rb, _chord_margin(rb, own_speed_max * dt)))
    k_start = math.ceil(limits.reaction_time / dt - 1e-9)
    t_rec = limits.recovery_time(V, V)
    if t_rec == 0.0:
        s_nom = float((sit.nominal().position(T) - origin) @ e1) / L
    else:
        s_nom = float(nominal_distance(T, V, limits, t_rec)) / L
    return Setup(
        sit=sit,
        limits=limits,
        N=N,
        T=T,
        dt=dt,
        L=L,
        V=V,
        origin=origin,
        e1=e1,
        e2=e2,
        discs=tuple(discs),
        pieces=tuple(pieces),
        k_start=min(k_start, N),
        s_nom=s_nom,
        R=R,
        kappa=kappa,
        t_rec=t_rec,
    )


def speed_refusal(enc: Situation, limits: Limits) -> str | None:
    """The proof that no plan within the speed limits exists, or None.

    Every plan starts at the own aircraft's current velocity, and bounded acceleration keeps
    the speed continuous, so a current speed outside ``[v_min, v_max]`` breaks the bound at
    t = 0 (and for a while after) whatever the plan: no plan within the limits exists. A speed
    within :data:`~ptcot_opt.situation.SPEED_SLACK` of a bound counts as on it (an aircraft
    that flew a plan at ``v_max`` is there up to the solver's tolerance).
    """
    v_lo, v_hi = limits.speed_bounds(enc.own.speed)
    V = enc.own.speed
    if limits.speed_within(V, V) or limits.recovery_time(V, V) > 0.0:
        return None  # within the bounds, or above v_max and allowed to slow back
    which = "v_min" if v_lo > V else "v_max"
    return (
        f"{which}: the own aircraft's current speed {V:.6g} m/s is outside "
        f"[{v_lo:.6g}, {v_hi:.6g}] m/s; every plan starts at the current velocity and, with "
        f"|a| <= a_max, its speed is continuous, so the bound is broken at t = 0 by any plan"
    )


def start_refusal(enc: Situation, limits: Limits) -> str | None:
    """The proof that no plan exists from the own aircraft's current state, or None: its
    speed is outside the limits (:func:`speed_refusal`), or it is already within the
    separation of a hazard (:meth:`~ptcot_opt.Situation.lost_at_start`). Every plan starts
    at the current position, so a loss under way at t = 0 is in every plan; refused at once
    instead of a search that can only end in a local solver's infeasibility (7.6 s for
    nlp-path at the 10 s limit, the random airspace of ``ptcot bluesky``)."""
    speed = speed_refusal(enc, limits)
    if speed is not None:
        return speed
    now = enc.lost_at_start()
    if not now:
        return None
    names = ", ".join(c.name for c in now)
    return (
        f"proof: the own aircraft is already within the separation from {names} at t = 0; "
        "every plan starts there, so none is separated"
    )


# --------------------------------------------------------------------------- stage-wise layout
@dataclass(frozen=True, slots=True)
class Layout:
    """The stage-wise order of an NLP built block by block ("kind-major").

    Each formulation writes its variables and rows as blocks (all X, all Y, ..., all
    separation rows) and tags every element with its stage ``k`` and its slot within the stage
    (states first, then controls; for rows, the dynamics first). Sorting by ``(stage, slot)``
    gives the order fatrop needs: ``x_0, u_0, x_1, u_1, ..., x_N`` and, per stage, the
    gap-closing rows ``x_{k+1} - F(x_k, u_k)`` followed by the stage's path rows. ``px``/``pg``
    map stage-wise positions to kind-major ones (``w = x_kind[px]``).
    """

    px: NDArray[np.intp]
    pg: NDArray[np.intp]
    equality: NDArray[np.bool_]  # per stage-wise row: a gap-closing dynamics row

    @classmethod
    def of(
        cls,
        xblocks: list[tuple[NDArray[np.intp], int]],
        gblocks: list[tuple[NDArray[np.intp], int, bool]],
    ) -> Layout:
        xs = np.concatenate([st for st, _ in xblocks])
        xl = np.concatenate([np.full(st.size, sl) for st, sl in xblocks])
        gs = np.concatenate([st for st, _, _ in gblocks])
        gl = np.concatenate([np.full(st.size, sl) for st, sl, _ in gblocks])
        ge = np.concatenate([np.full(st.size, eq) for st, _, eq in gblocks])
        px = np.lexsort((xl, xs))
        pg = np.lexsort((gl, gs))
        return cls(px=px, pg=pg, equality=ge[pg])

    def to_stages(self, kind: FloatArray) -> FloatArray:
        return kind[self.px]

    def to_kinds(self, w: FloatArray) -> FloatArray:
        out = np.empty_like(w)
        out[self.px] = w
        return out


def stages(lo: int, hi: int) -> NDArray[np.intp]:
    """The stage indices ``lo, ..., hi - 1`` (a block's stage tags)."""
    return np.arange(lo, hi, dtype=np.intp)


# --------------------------------------------------------------------------- hazard rows
def hazard_param_size(N: int, n_discs: int, piece_sizes: tuple[int, ...]) -> int:
    """Parameters of the hazards: per disc its centre samples and radius, per piece its
    vertices and radius."""
    return n_discs * (2 * (N + 1) + 1) + sum(2 * nv + 1 for nv in piece_sizes)


def hazard_params(s: Setup, margins: tuple[float, ...]) -> FloatArray:
    """The hazards' parameter values with the sampling margins ``margins`` (m, one per
    hazard of :attr:`Setup.hazards`): radii ``r_base + margin``, in units of L."""
    out: list[FloatArray] = []
    hz = s.hazards
    for h, m in zip(hz, margins, strict=True):
        r = np.array([(h.r_base + m) / s.L])
        if isinstance(h, Disc):
            out += [h.qx, h.qy, r]
        else:
            out += [h.vx, h.vy, r]
    return np.concatenate(out) if out else np.zeros(0)


def hazard_rows(
    ca: Any,
    P: Any,
    offset: int,
    N: int,
    n_discs: int,
    piece_sizes: tuple[int, ...],
    X: Any,
    Y: Any,
    PX: Any,
    PY: Any,
    theta: list[Any],
) -> tuple[list[Any], list[Any]]:
    """The separation rows ``(disc rows, piece rows)`` (CasADi SX), each row >= 0.

    Discs: ``(X_k - qx_k)² + (Y_k - qy_k)² - r²`` at the states ``k = 1..N`` (one block of N
    per disc). Pieces: ``cos θ_k (PX_k - vx_j) + sin θ_k (PY_k - vy_j) - ρ`` per vertex ``j``
    (one block of N per vertex), where ``(PX_k, PY_k)`` is the position at ``t_{k+1}`` written
    in the stage-``k`` variables, so that each row involves one stage only.
    """
    i = offset
    discs = []
    for _ in range(n_discs):
        qx, qy, r = P[i : i + N + 1], P[i + N + 1 : i + 2 * (N + 1)], P[i + 2 * (N + 1)]
        i += 2 * (N + 1) + 1
        discs.append((X[1:] - qx[1:]) ** 2 + (Y[1:] - qy[1:]) ** 2 - r * r)
    pieces = []
    for j, nv in enumerate(piece_sizes):
        vx, vy, rho = P[i : i + nv], P[i + nv : i + 2 * nv], P[i + 2 * nv]
        i += 2 * nv + 1
        c, sn = ca.cos(theta[j]), ca.sin(theta[j])
        for v in range(nv):
            pieces.append(c * (PX - vx[v]) + sn * (PY - vy[v]) - rho)
    return discs, pieces


def estimate(s: Setup, flight: Flight, w: Weights) -> float:
    """A cheap estimate of what a start is worth (for ordering starts and the heuristic
    ``prune_ratio``; not a bound): the objective's cross-track, peak and lag terms at the
    start's samples (units of R), plus 10 times the largest sampled loss of separation
    (units of R)."""
    X, Y = s.local(flight.position(s.start_times))
    scale = s.L / s.R
    y = Y[1:] * scale
    lag = (s.s_nom - X[-1]) * scale
    J = w.w_cross_track * float(np.mean(y * y)) + w.w_peak * float(np.max(y * y))
    J += w.w_lag * lag * lag
    loss = 0.0
    for d in s.discs:
        gap = d.r_base / s.L - np.hypot(X[1:] - d.qx[1:], Y[1:] - d.qy[1:])
        loss = max(loss, float(gap.max()))
    pts = np.stack([X[1:], Y[1:]], axis=1)
    for pc in s.pieces:
        gap = pc.r_base / s.L - separation(pc.vertices, pts)[0]
        loss = max(loss, float(gap.max()))
    return J + 10.0 * max(0.0, loss) * scale


def signature(s: Setup, flight: Flight) -> tuple[int, ...]:
    """On which side ``flight`` passes each hazard of ``s`` (its homotopy class, seen at the
    samples): for every disc the sign of ``Δv × Δp`` at the sample of closest approach, with
    ``Δp`` the position relative to the hazard and ``Δv`` its change over the neighbouring
    samples (the sign convention of :func:`~.search.passes`: +1 counter-clockwise about the
    hazard in the relative motion); for a polygon piece the same about its vertices' mean.
    0 where the flight passes through the hazard's centre (no side)."""
    X, Y = s.local(flight.position(s.start_times))
    centres = [(d.qx, d.qy) for d in s.discs]
    centres += [(np.full_like(X, pc.vx.mean()), np.full_like(X, pc.vy.mean())) for pc in s.pieces]
    out = []
    for qx, qy in centres:
        dx, dy = X - qx, Y - qy
        k = int(np.argmin(dx * dx + dy * dy))
        lo, hi = max(k - 1, 0), min(k + 1, X.size - 1)
        vx, vy = dx[hi] - dx[lo], dy[hi] - dy[lo]
        cross = vx * dy[k] - vy * dx[k]
        tiny = 1e-9 * math.hypot(vx, vy) * max(math.hypot(dx[k], dy[k]), 1e-300)
        through = abs(cross) <= tiny or math.hypot(dx[k], dy[k]) < 1e-12
        out.append(0 if through else int(np.sign(cross)))
    return tuple(out)
