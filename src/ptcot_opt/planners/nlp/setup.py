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

import numpy as np
from numpy.typing import NDArray

from ...geometry import nominal_frame
from ...planning import Encounter, Limits

__all__ = [
    "WINDOW_PAD",
    "Layout",
    "Setup",
    "Weights",
    "length_unit",
    "planning_window",
    "setup",
    "speed_refusal",
    "stages",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Weights:
    """The objective's weights (``formulations/nlp-heading.md``, "Objective"): cross-track,
    peak cross-track, along-track lag and effort."""

    w_cross_track: float = 1.0
    w_peak: float = 1.0
    w_lag: float = 0.05
    w_effort: float = 0.01


@dataclass(frozen=True, slots=True)
class Setup:
    """One encounter on one grid, in the nondimensional nominal frame.

    ``L`` is the length unit of the decision variables: ``max(rU + rT + margin, c)`` with ``c``
    the largest relative displacement over one step (the chord of the sampling margin). The
    objective's lengths are in units of ``R = rU + rT``; the NLP minimises ``J / kappa`` with
    ``kappa = (L / R)²`` (same minimiser), and the objective is reported as ``J``. On the
    thesis suite ``L = R`` (``kappa = 1``); with 1 m radii and a 2 s step, ``L`` is the 600 m
    chord instead of 2 m (coordinates stay O(N), not O(10⁴)).
    """

    enc: Encounter
    limits: Limits
    N: int
    T: float
    dt: float  # s
    L: float  # length unit (m)
    V: float  # speed unit (m/s)
    origin: FloatArray
    e1: FloatArray
    e2: FloatArray
    qx: FloatArray  # intruder samples, units of L
    qy: FloatArray
    k_start: int  # first step that may manoeuvre
    s_nom: float  # nominal along-track progress at T, units of L
    r_base: float  # rU + rT + limits.margin (m)
    chord_margin: float  # sampling margin that covers straight relative chords (m)
    kappa: float = 1.0  # (L / (rU + rT))²: the objective in units of rU + rT is kappa * J_nlp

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


def planning_window(enc: Encounter) -> float:
    """The time (s) by which the plan is back on the nominal path: the horizon, capped at
    ``t_out + max(t_out, WINDOW_PAD)`` (``t_out`` the end of the nominal plan's last conflict).

    A horizon of 300 s or less is never capped (the thesis and random suites). A long horizon
    (1e6 s) would otherwise put a 6667 s step on the 150-step grid, and a sampling margin of
    1000 km. After the window the own aircraft flies its nominal velocity; the certificate
    still covers the whole horizon.
    """
    T = enc.horizon
    intervals = enc.conflict().intervals
    if not intervals:
        return T
    t_out = float(intervals[-1][1])
    return min(T, t_out + max(t_out, WINDOW_PAD))


def setup(enc: Encounter, limits: Limits, N: int, own_speed_max: float) -> Setup:
    """The problem data of ``enc`` on an ``N``-step grid; ``own_speed_max`` (m/s) bounds the
    own aircraft's speed in the chord of the sampling margin."""
    T = planning_window(enc)
    dt = T / N
    V = enc.own.speed
    R = enc.required_separation
    origin, e1, e2 = nominal_frame(enc.own.p, enc.own.v)
    t = np.linspace(0.0, T, N + 1)
    intr = enc.intruder_trajectory()
    r_base = R + limits.margin
    v_intr = float(np.hypot(*intr.velocity(t).T).max())
    chord = (own_speed_max + v_intr) * dt
    chord_margin = math.sqrt(r_base * r_base + 0.25 * chord * chord) - r_base
    L = length_unit(r_base, chord)
    kappa = 1.0 if L == R else (L / R) ** 2
    q = (intr.position(t) - origin) / L
    k_start = math.ceil(limits.reaction_time / dt - 1e-9)
    s_nom = float((enc.nominal().position(T) - origin) @ e1) / L
    return Setup(
        enc=enc,
        limits=limits,
        N=N,
        T=T,
        dt=dt,
        L=L,
        V=V,
        origin=origin,
        e1=e1,
        e2=e2,
        qx=q @ e1,
        qy=q @ e2,
        k_start=min(k_start, N),
        s_nom=s_nom,
        r_base=r_base,
        chord_margin=chord_margin,
        kappa=kappa,
    )


def speed_refusal(enc: Encounter, limits: Limits) -> str | None:
    """The proof that no plan within the speed limits exists, or None.

    Every plan starts at the own aircraft's current velocity, and bounded acceleration keeps
    the speed continuous, so a current speed outside ``[v_min, v_max]`` breaks the bound at
    t = 0 (and for a while after) whatever the plan: no plan within the limits exists.
    """
    v_lo, v_hi = limits.speed_bounds(enc.own.speed)
    V = enc.own.speed
    if v_lo <= V <= v_hi:
        return None
    which = "v_min" if v_lo > V else "v_max"
    return (
        f"{which}: the own aircraft's current speed {V:.6g} m/s is outside "
        f"[{v_lo:.6g}, {v_hi:.6g}] m/s; every plan starts at the current velocity and, with "
        f"|a| <= a_max, its speed is continuous, so the bound is broken at t = 0 by any plan"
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
