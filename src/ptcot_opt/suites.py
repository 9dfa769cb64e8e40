"""Seeded random encounter suites, built from closest-approach geometry.

:func:`random_suite` draws ``n`` encounters. Encounter ``i`` of seed ``s`` comes from its own
generator ``numpy.random.default_rng([s, i])``, so a suite is deterministic, a suite of ``n``
is a prefix of the suite of ``n + 1``, and encounters can be drawn in any order.

Distributions (all uniform; the ranges are keyword arguments)
--------------------------------------------------------------
* own speed ``v_U`` in ``own_speed`` = [50, 200] m/s; own heading in [-180°, 180°).
* intruder speed ``v_T`` in ``intruder_speed`` = [50, 250] m/s (the speed at the conflict
  time ``t_c``, for accelerating intruders).
* crossing angle ``θ`` (intruder heading minus own heading): ``|θ|`` in ``crossing_deg`` =
  [10°, 180°] with a random sign. Near-parallel flight (``|θ| < 10°``) is left out: its
  relative speed can be so small that the aircraft start in a loss of separation.
* radii ``r_U, r_T`` in ``radius`` = [500, 1000] m (the thesis uses 700 and 1000).
* time of closest approach ``t_c`` in ``t_cpa`` = [60, 180] s, inside the 300 s horizon.
* miss distance ``d = m (r_U + r_T)`` at ``t_c``, on a random side of the own aircraft
  (perpendicular to the relative velocity, so ``t_c`` is the constant-velocity CPA) with
  ``m`` in ``miss_fraction`` = [0, 0.9] when ``conflicts_only`` (a nominal conflict is then
  guaranteed: the distance at ``t_c`` is below ``r_U + r_T``), else in [0, 2].
* ``accelerating=True``: the intruder flies a constant acceleration (thesis eq. 3.13), its
  along-track part in ``±accel_along`` = 0.3 m/s² and its cross-track part in
  ``±accel_cross`` = 0.1 m/s², relative to its velocity at ``t_c``; the state at ``t_c`` is the
  CPA geometry above and the initial state is integrated back from it, so the conflict at
  ``t_c`` is kept.

The own aircraft starts at the origin. A draw is rejected and redrawn (with the same
generator) only when the aircraft start closer than ``min_start_separation`` × (r_U + r_T)
(default 2), or when an accelerating intruder's speed leaves [20, 300] m/s within the horizon.
With ``conflicts_only`` the nominal conflict holds by construction (the tests check it with
the exact :func:`~ptcot_opt.detect`).

Limits
------
:func:`random_limits` gives the default for a random encounter: speeds in
[0.5 v_U, 1.5 v_U] (a 200 m/s UAV may not exceed 300 m/s), ``a_max`` = 2 m/s², a standard-rate
turn (3°/s), no reaction time and no margin, ``max_heading_change`` = 90°.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from . import _validation as val
from .exceptions import ScenarioError
from .kinematics import Aircraft
from .planning import Encounter, Limits

__all__ = ["RANDOM_HORIZON", "random_encounter", "random_limits", "random_suite"]

RANDOM_HORIZON = 300.0
_MAX_DRAWS = 1000


def random_limits(own_speed: float) -> Limits:
    """Default limits of a random encounter whose own aircraft flies at ``own_speed`` m/s."""
    v = val.positive_float(own_speed, "own_speed")
    return Limits(v_min=0.5 * v, v_max=1.5 * v, a_max=2.0, turn_rate_max=math.radians(3.0))


def _range(value: tuple[float, float], field: str, *, lo: float = 0.0) -> tuple[float, float]:
    try:
        a, b = (val.finite_float(x, field) for x in value)
    except (TypeError, ValueError):  # ScenarioError is a ValueError
        raise ScenarioError(
            f"{field}: expected a (low, high) pair of numbers, got {value!r}"
        ) from None
    if a < lo or b < a:
        raise ScenarioError(f"{field}: need {lo} <= low <= high (finite), got ({a}, {b})")
    return a, b


def _unit(angle: float) -> np.ndarray:
    return np.array([math.cos(angle), math.sin(angle)])


def random_encounter(
    seed: int,
    index: int = 0,
    *,
    conflicts_only: bool = True,
    accelerating: bool = False,
    horizon: float = RANDOM_HORIZON,
    own_speed: tuple[float, float] = (50.0, 200.0),
    intruder_speed: tuple[float, float] = (50.0, 250.0),
    crossing_deg: tuple[float, float] = (10.0, 180.0),
    radius: tuple[float, float] = (500.0, 1000.0),
    t_cpa: tuple[float, float] = (60.0, 180.0),
    miss_fraction: tuple[float, float] | None = None,
    accel_along: float = 0.3,
    accel_cross: float = 0.1,
    min_start_separation: float = 2.0,
    limits: Limits | Callable[[float], Limits] | None = None,
) -> Encounter:
    """Encounter ``index`` of the random suite with ``seed`` (see the module docstring)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ScenarioError(f"seed: expected a non-negative integer, got {seed!r}")
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or index < 0:
        raise ScenarioError(f"index: expected a non-negative integer, got {index!r}")
    H = val.horizon(horizon)
    vu_r = _range(own_speed, "own_speed")
    vt_r = _range(intruder_speed, "intruder_speed")
    th_r = _range(crossing_deg, "crossing_deg")
    if th_r[1] > 180.0:
        raise ScenarioError(f"crossing_deg: must lie in [0, 180], got {th_r}")
    r_r = _range(radius, "radius")
    if r_r[0] <= 0.0:
        raise ScenarioError(f"radius: must be > 0, got {r_r}")
    tc_r = _range(t_cpa, "t_cpa")
    if tc_r[1] >= H:
        raise ScenarioError(f"t_cpa: must end before the horizon {H} s, got {tc_r}")
    if miss_fraction is None:
        miss_fraction = (0.0, 0.9) if conflicts_only else (0.0, 2.0)
    m_r = _range(miss_fraction, "miss_fraction")
    if conflicts_only and m_r[1] >= 1.0:
        raise ScenarioError(f"miss_fraction: must stay below 1 with conflicts_only, got {m_r}")
    aa = val.nonnegative_float(accel_along, "accel_along")
    ac = val.nonnegative_float(accel_cross, "accel_cross")
    min_sep = val.nonnegative_float(min_start_separation, "min_start_separation")
    if limits is not None and not (isinstance(limits, Limits) or callable(limits)):
        raise ScenarioError(f"limits: expected Limits or a callable, got {type(limits).__name__}")

    rng = np.random.default_rng([int(seed), int(index)])
    for _ in range(_MAX_DRAWS):
        vu = rng.uniform(*vu_r)
        psi_u = rng.uniform(-math.pi, math.pi)
        vt = rng.uniform(*vt_r)
        theta = math.radians(rng.uniform(*th_r)) * (1.0 if rng.random() < 0.5 else -1.0)
        ru, rt = rng.uniform(*r_r, size=2)
        tc = rng.uniform(*tc_r)
        miss = rng.uniform(*m_r) * (ru + rt)
        side = 1.0 if rng.random() < 0.5 else -1.0
        a_al, a_cr = (rng.uniform(-aa, aa), rng.uniform(-ac, ac)) if accelerating else (0.0, 0.0)

        v_own = vu * _unit(psi_u)
        e_t = _unit(psi_u + theta)
        v_tc = vt * e_t  # intruder velocity at t_c
        v_rel = v_tc - v_own
        speed_rel = float(np.hypot(*v_rel))
        if speed_rel < 1e-6:
            continue
        normal = np.array([-v_rel[1], v_rel[0]]) / speed_rel
        p_own_tc = v_own * tc  # own starts at the origin
        p_t_tc = p_own_tc + side * miss * normal
        acc = a_al * e_t + a_cr * np.array([-e_t[1], e_t[0]]) + 0.0  # no -0.0
        v_t0 = v_tc - acc * tc
        p_t0 = p_t_tc - v_tc * tc + 0.5 * acc * tc * tc
        if accelerating:
            ts = np.linspace(0.0, H, 61)
            sp = np.hypot(*(v_t0[None, :] + acc[None, :] * ts[:, None]).T)
            if sp.min() < 20.0 or sp.max() > 300.0:
                continue
        if float(np.hypot(*p_t0)) < min_sep * (ru + rt):
            continue
        own = Aircraft((0.0, 0.0), tuple(v_own), float(ru), name="UAV")
        intruder = Aircraft(
            tuple(p_t0),
            tuple(v_t0),
            float(rt),
            acceleration=tuple(acc),
            name="intruder",
        )
        if limits is None:
            lim = random_limits(vu)
        elif isinstance(limits, Limits):
            lim = limits
        else:
            lim = limits(vu)
        kind = "acc" if accelerating else "cv"
        return Encounter(
            own=own,
            intruder=intruder,
            horizon=H,
            limits=lim,
            name=f"random-{kind}-s{int(seed)}-{int(index):05d}",
        )
    raise ScenarioError(  # pragma: no cover - only with contradictory ranges
        f"min_start_separation: no valid encounter in {_MAX_DRAWS} draws; widen the ranges"
    )


def random_suite(
    n: int,
    seed: int = 0,
    *,
    conflicts_only: bool = True,
    accelerating: bool = False,
    **kwargs: Any,
) -> list[Encounter]:
    """``n`` random encounters (see the module docstring for the distributions).

    Parameters
    ----------
    n : number of encounters (>= 0).
    seed : non-negative integer; encounter ``i`` uses ``numpy.random.default_rng([seed, i])``.
    conflicts_only : guarantee a nominal conflict in every encounter (miss distance below
        ``r_U + r_T`` at the closest approach, inside the horizon).
    accelerating : give the intruders a constant acceleration.
    **kwargs : the ranges of :func:`random_encounter` (``own_speed``, ``intruder_speed``,
        ``crossing_deg``, ``radius``, ``t_cpa``, ``miss_fraction``, ``accel_along``,
        ``accel_cross``, ``min_start_separation``, ``horizon``, ``limits``).

    >>> suite = random_suite(3, seed=1)
    >>> [e.name for e in suite]
    ['random-cv-s1-00000', 'random-cv-s1-00001', 'random-cv-s1-00002']
    >>> all(e.conflict().conflict for e in suite)
    True
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ScenarioError(f"n: expected a non-negative integer, got {n!r}")
    return [
        random_encounter(
            seed,
            i,
            conflicts_only=conflicts_only,
            accelerating=accelerating,
            **kwargs,
        )
        for i in range(int(n))
    ]
