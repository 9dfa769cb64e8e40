"""The along-track view of a straight path, shared by the speed planners (thesis-speed and
qp-speed): the overlap windows of a circle with the path, the chord it covers there, the
reachable ramps of the along-track distance and the envelope proofs built on them.

The own aircraft keeps its straight path ``origin + s u`` (``|u| = 1``) and changes only its
speed, so a flight is its along-track distance ``s(t)``. An intruder's circle of radius ``R``
cuts the path while its cross-track offset is below ``R`` (:func:`path_windows`, exact); there
the circle covers the chord ``(s_lo, s_hi)`` of the path (:func:`chord`), which is never empty
inside a window, and ``s`` is continuous, so a safe flight stays before the chord
(``s >= s_hi``) or after it (``s <= s_lo``) for the whole window.

Every admissible profile flies the nominal motion until a time ``t_fixed`` and then changes
its speed at most at a rate ``a`` within ``[v_min, v_max]``, so its distance lies, at every time
at once, between the slowest and the fastest profile (:func:`held_ramp` of
:func:`ramp_distance`). A window where the fastest profile is short of ``s_hi`` at some time
and the slowest past ``s_lo`` at some time blocks every profile (:func:`envelope_gaps`): the
proofs of ``formulations/thesis-speed.md`` §4 and ``formulations/qp-speed.md`` §8.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .._types import FloatArray
from ..kinematics import Trajectory
from ..situation import Limits

__all__ = [
    "EnvelopeGap",
    "Profile",
    "along_name",
    "chord",
    "cross2",
    "envelope_gaps",
    "held_ramp",
    "path_windows",
    "proof_tolerance",
    "ramp_distance",
    "reach_speeds",
]

Profile = Callable[[FloatArray], FloatArray]
"""An along-track bound: times (s) -> distance along the path (m from its origin)."""


def cross2(u: FloatArray, w: FloatArray) -> float:
    """The cross-track component ``u × w`` of ``w`` (``u`` the unit track)."""
    return float(u[0] * w[1] - u[1] * w[0])


def along_name(limits: Limits) -> str:
    """The Limits field that bounds a speed change on a straight path (for messages): the
    bound itself is :attr:`~ptcot_opt.situation.Limits.a_along`."""
    return "a_long_max" if limits.long_bound else "a_max"


def path_windows(
    intruder: Trajectory, origin: FloatArray, u: FloatArray, R: float, H: float
) -> list[tuple[float, float]]:
    """Maximal intervals of ``[0, H]`` where the circle of radius ``R`` about the intruder
    cuts the line ``origin + s u`` (exact).

    On every constant-acceleration piece of the intruder the cross-track offset is a quadratic
    in time, so the edges are roots of ``cross(t) = ±R``.
    """
    edges = intruder.windows(H)
    out: list[list[float]] = []
    for t0, t1 in itertools.pairwise(edges):
        p0 = intruder.position(float(t0)) - origin
        v0 = intruder.velocity(float(t0))
        a = intruder.acceleration(float(t0))
        c0, c1, c2 = cross2(u, p0), cross2(u, v0), 0.5 * cross2(u, a)
        T = float(t1 - t0)
        cand = [0.0, T]
        for rhs in (R, -R):
            # a leading coefficient so small that the monic form overflows (a subnormal
            # acceleration) is no quadratic: its term is below rounding over the piece
            quad = c2 != 0.0 and math.isfinite(c1 / c2) and math.isfinite((c0 - rhs) / c2)
            coef = [c2, c1, c0 - rhs] if quad else [c1, c0 - rhs]
            if all(c == 0.0 for c in coef[:-1]):
                continue
            for r in np.roots(coef):
                if abs(r.imag) < 1e-12 * (1.0 + abs(r.real)) and 0.0 < r.real < T:
                    cand.append(float(r.real))
        cand = sorted(set(cand))
        for lo, hi in itertools.pairwise(cand):
            m = 0.5 * (lo + hi)
            if abs(c0 + c1 * m + c2 * m * m) < R:
                a_lo, a_hi = float(t0) + lo, float(t0) + hi
                if out and abs(out[-1][1] - a_lo) <= 1e-9 * (1.0 + H):
                    out[-1][1] = a_hi
                else:
                    out.append([a_lo, a_hi])
    return [(lo, hi) for lo, hi in out if hi > lo]


def chord(
    intruder: Trajectory, tau: FloatArray, origin: FloatArray, u: FloatArray, R: float
) -> tuple[FloatArray, FloatArray]:
    """``(s_lo, s_hi)`` per time of ``tau``: the interval of the path (m from ``origin``) that
    the circle of radius ``R`` about the intruder covers (an empty circle-path meeting gives
    ``s_lo == s_hi``, the foot of the intruder on the path)."""
    rel = intruder.position(tau) - origin
    along = rel @ u
    ac = np.abs(u[0] * rel[:, 1] - u[1] * rel[:, 0])
    half = np.sqrt(np.maximum((R - ac) * (R + ac), 0.0))
    return along - half, along + half


def ramp_distance(tau: ArrayLike, v0: ArrayLike, a: float, v_cap: float) -> FloatArray:
    """Distance (m) flown in ``tau >= 0`` seconds from speed ``v0`` (arrays broadcast),
    changing the speed at the rate ``a >= 0`` (``inf``: at once) towards ``v_cap`` (``±inf``:
    no cap), then holding it: the extreme profiles of a speed change."""
    dur: FloatArray = np.maximum(np.asarray(tau, dtype=float), 0.0)
    v: FloatArray = np.asarray(v0, dtype=float)
    if a == 0.0:
        return v * dur
    if math.isinf(a):  # an infinite v_cap with an infinite rate is not a bound
        return v_cap * dur + np.zeros_like(v)
    dv = v_cap - v
    sa = np.sign(dv) * a
    ramp: FloatArray = v * dur + 0.5 * sa * dur * dur
    if math.isinf(v_cap):
        return ramp
    t_sat = np.abs(dv) / a
    held = v * t_sat + 0.5 * sa * t_sat * t_sat + v_cap * (dur - t_sat)
    return np.where(dur <= t_sat, ramp, held)


def reach_speeds(
    tau: ArrayLike, t_r: float, v_r: float, a_max: float, v_lo: float, v_hi: float
) -> tuple[FloatArray, FloatArray]:
    """The lowest and highest speeds (m/s) any admissible profile can have at times ``tau``
    (``>= t_r``): ``v_r ∓ a_max (τ - t_r)``, clipped to ``[v_lo, v_hi]``."""
    dur: FloatArray = np.maximum(np.asarray(tau, dtype=float) - t_r, 0.0)
    return np.maximum(v_lo, v_r - a_max * dur), np.minimum(v_hi, v_r + a_max * dur)


def held_ramp(v0: float, a_nom: float, t_fixed: float, a: float, v_cap: float) -> Profile:
    """The along-track distance ``s(t)`` (m) of the profile that flies the nominal motion
    ``v0 t + a_nom t²/2`` until ``t_fixed``, then changes its speed at the rate ``a`` towards
    ``v_cap`` and holds it (:func:`ramp_distance`): the slowest (``v_cap = v_min``) or fastest
    (``v_max``) of every profile that starts at ``t_fixed`` with ``|ṡ̇| <= a``."""
    s_fixed = v0 * t_fixed + 0.5 * a_nom * t_fixed * t_fixed
    v_fixed = v0 + a_nom * t_fixed

    def s(t: FloatArray) -> FloatArray:
        late = s_fixed + ramp_distance(t - t_fixed, v_fixed, a, v_cap)
        return np.where(t <= t_fixed, v0 * t + 0.5 * a_nom * t * t, late)

    return s


@dataclass(frozen=True, slots=True)
class EnvelopeGap:
    """One overlap window and how far the reachable along-track interval misses each side.

    ``before`` / ``after`` (m) is the largest shortfall over the window of passing ahead of
    the circle (its front ``s_hi`` minus the upper bound of ``s``) / behind it (the lower
    bound of ``s`` minus its back ``s_lo``), at the times ``t_before`` / ``t_after``; a
    positive value at some time proves that side impossible (``s`` is continuous and the chord
    ``(s_lo, s_hi)`` is never empty inside the window, so a safe flight stays on one side).
    ``t_inside`` is a time at or before ``t_fixed`` where the (fixed) flight is inside the
    circle, or NaN.
    """

    window: tuple[float, float]
    before: float
    t_before: float
    after: float
    t_after: float
    t_inside: float = math.nan

    def blocked(self, tol: float) -> bool:
        return self.before > tol and self.after > tol


def envelope_gaps(
    intruder: Trajectory,
    origin: FloatArray,
    u: FloatArray,
    R: float,
    H: float,
    lower: Profile,
    upper: Profile,
    *,
    t_fixed: float = 0.0,
    n: int = 2049,
) -> list[EnvelopeGap]:
    """:class:`EnvelopeGap` of every window of :func:`path_windows`, for the along-track
    bounds ``lower(t) <= s(t) <= upper(t)`` of every flight of a family (m from ``origin``).

    The largest shortfalls are found on ``n`` interior samples of the window, refined around
    the best one; a sampled shortfall is an exact witness (the proof needs one time only).
    """

    def worst(tau: FloatArray, gap: Profile) -> tuple[float, float]:
        g = gap(tau)
        j = int(np.argmax(g))
        fine = np.linspace(tau[max(j - 1, 0)], tau[min(j + 1, tau.size - 1)], 257)
        gf = gap(fine)
        k = int(np.argmax(gf))
        return (float(gf[k]), float(fine[k])) if gf[k] > g[j] else (float(g[j]), float(tau[j]))

    def before(tau: FloatArray) -> FloatArray:
        return chord(intruder, tau, origin, u, R)[1] - upper(tau)

    def after(tau: FloatArray) -> FloatArray:
        return lower(tau) - chord(intruder, tau, origin, u, R)[0]

    out = []
    for w0, w1 in path_windows(intruder, origin, u, R, H):
        tau = np.linspace(w0, w1, n)[1:-1]
        if tau.size == 0:
            continue
        b, tb = worst(tau, before)
        a, ta = worst(tau, after)
        t_in = math.nan
        fixed = tau[tau <= t_fixed]
        if fixed.size:
            inside = np.minimum(before(fixed), after(fixed))
            j = int(np.argmax(inside))
            if inside[j] > 0.0:
                t_in = float(fixed[j])
        out.append(EnvelopeGap((w0, w1), b, tb, a, ta, t_in))
    return out


def proof_tolerance(R: float) -> float:
    """A shortfall must exceed this (m) to count as a proof: far above rounding."""
    return 1e-6 * R
