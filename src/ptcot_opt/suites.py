"""Seeded random suites built from closest-approach geometry, and the multi-hazard suites.

:func:`super_conflict` (the ring of BlueSky's ``SYN SUPER``), :func:`random_multi` (2-5
intruders) and :func:`zones_suite` (corridors between no-fly zones) are documented where
they are defined; the single-intruder suite is documented here.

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
from .hazards import Zone
from .kinematics import Aircraft
from .situation import Encounter, Limits, Situation

__all__ = [
    "RANDOM_HORIZON",
    "random_encounter",
    "random_limits",
    "random_multi",
    "random_suite",
    "super_conflict",
    "zones_suite",
]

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
    n = val.count(n, "n", 0, val.MAX_CASES)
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


# --------------------------------------------------------------------------- situations
def super_conflict(
    n: int,
    ring_radius: float = 50_000.0,
    speed: float = 100.0,
    radius: float = 1000.0,
    *,
    horizon: float | None = None,
    limits: Limits | None = None,
) -> Situation:
    """``n`` aircraft evenly spaced on a circle, all flying to its centre: the ring layout of
    BlueSky's ``SYN SUPER`` and of acrp-lib's CP instances, with our numbers.

    Aircraft ``k`` starts at angle ``2πk/n`` on a circle of ``ring_radius`` m around the
    origin and flies to the centre at ``speed`` m/s, with protective radius ``radius`` m.
    Aircraft 0 is the own aircraft; its goal is its antipode. The horizon defaults to the time
    to reach the antipode, ``2 ring_radius / speed`` (1000 s).
    """
    n = val.count(n, "n", 2, val.MAX_AIRCRAFT)
    ring = val.positive_float(ring_radius, "ring_radius")
    v = val.positive_float(speed, "speed")
    r = val.positive_float(radius, "radius")
    H = 2.0 * ring / v if horizon is None else val.horizon(horizon)
    acs = []
    for k in range(int(n)):
        ang = 2.0 * math.pi * k / int(n)
        e = np.array([math.cos(ang), math.sin(ang)])
        acs.append(Aircraft(tuple(ring * e + 0.0), tuple(-v * e + 0.0), r, name=f"AC{k}"))
    return Situation(
        acs[0],
        acs[1:],
        horizon=H,
        limits=Limits() if limits is None else limits,
        goal=(-ring, 0.0),
        name=f"super-{int(n)}",
    )


def random_multi(
    n: int,
    seed: int = 0,
    *,
    intruders: tuple[int, int] = (2, 5),
    horizon: float = RANDOM_HORIZON,
    own_speed: tuple[float, float] = (50.0, 200.0),
    intruder_speed: tuple[float, float] = (50.0, 250.0),
    crossing_deg: tuple[float, float] = (10.0, 180.0),
    radius: tuple[float, float] = (500.0, 1000.0),
    t_cpa: tuple[float, float] = (60.0, 240.0),
    accelerating: bool = False,
    clear_start: str = "own",
) -> list[Situation]:
    """``n`` random situations with several intruders each (seeded, order-independent).

    Situation ``i`` of ``seed`` uses ``numpy.random.default_rng([seed, i, 1])``. Its number of
    intruders is uniform in ``intruders`` (inclusive, default 2-5). The own aircraft starts at
    the origin with speed in ``own_speed`` and a uniform heading, radius in ``radius``. Each
    intruder is drawn from the closest-approach geometry of :func:`random_encounter`: speed in
    ``intruder_speed``, crossing angle ``|θ|`` in ``crossing_deg`` with a random sign, radius
    in ``radius``, closest approach at ``t_c`` in ``t_cpa`` with a miss distance of ``m (r_U +
    r_T)`` perpendicular to the relative velocity, where ``m`` is uniform in [0, 0.9] for the
    first intruder (so every situation has a nominal conflict) and in [0, 2] for the others
    (some conflict, some pass clear). With ``accelerating``, each intruder has the along- and
    cross-track acceleration of :func:`random_encounter` (±0.3 and ±0.1 m/s²). A draw is redrawn
    when an intruder starts within twice the sum of its and the own aircraft's radii, and with
    ``clear_start="all"`` also within twice the sum of its and an earlier intruder's radii:
    when every aircraft flies and resolves (BlueSky's random airspace,
    :func:`ptcot_opt.peers.scn.suite_scn`), a pair that starts within its separation is a
    loss no method can avoid. Limits:
    :func:`random_limits`.
    """
    if clear_start not in ("own", "all"):
        raise ScenarioError(f"clear_start: expected 'own' or 'all', got {clear_start!r}")
    n = val.count(n, "n", 0, val.MAX_CASES)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ScenarioError(f"seed: expected a non-negative integer, got {seed!r}")
    k_lo, k_hi = (int(x) for x in _range(intruders, "intruders", lo=1.0))
    H = val.horizon(horizon)
    vu_r, vt_r = _range(own_speed, "own_speed"), _range(intruder_speed, "intruder_speed")
    th_r, r_r = _range(crossing_deg, "crossing_deg"), _range(radius, "radius")
    tc_r = _range(t_cpa, "t_cpa")
    if tc_r[1] >= H:
        raise ScenarioError(f"t_cpa: must end before the horizon {H} s, got {tc_r}")
    out: list[Situation] = []
    for i in range(int(n)):
        rng = np.random.default_rng([int(seed), i, 1])
        k = int(rng.integers(k_lo, k_hi + 1))
        vu = rng.uniform(*vu_r)
        psi = rng.uniform(-math.pi, math.pi)
        ru = float(rng.uniform(*r_r))
        v_own = vu * _unit(psi)
        own = Aircraft((0.0, 0.0), tuple(v_own), ru, name="UAV")
        intr: list[Aircraft] = []
        for j in range(k):
            for _ in range(_MAX_DRAWS):
                vt = rng.uniform(*vt_r)
                theta = math.radians(rng.uniform(*th_r)) * (1.0 if rng.random() < 0.5 else -1.0)
                rt = float(rng.uniform(*r_r))
                tc = rng.uniform(*tc_r)
                m = rng.uniform(0.0, 0.9) if j == 0 else rng.uniform(0.0, 2.0)
                side = 1.0 if rng.random() < 0.5 else -1.0
                e_t = _unit(psi + theta)
                if accelerating:
                    a_al, a_cr = rng.uniform(-0.3, 0.3), rng.uniform(-0.1, 0.1)
                else:
                    a_al = a_cr = 0.0
                v_tc = vt * e_t
                v_rel = v_tc - v_own
                s_rel = float(np.hypot(*v_rel))
                if s_rel < 1e-6:
                    continue
                normal = np.array([-v_rel[1], v_rel[0]]) / s_rel
                p_tc = v_own * tc + side * m * (ru + rt) * normal
                acc = a_al * e_t + a_cr * np.array([-e_t[1], e_t[0]]) + 0.0
                v0 = v_tc - acc * tc
                p0 = p_tc - v_tc * tc + 0.5 * acc * tc * tc
                if float(np.hypot(*p0)) < 2.0 * (ru + rt):
                    continue
                if clear_start == "all" and any(
                    float(np.hypot(*(p0 - o.p))) < 2.0 * (o.radius + rt) for o in intr
                ):
                    continue
                intr.append(Aircraft(tuple(p0), tuple(v0), rt, tuple(acc), name=f"T{j}"))
                break
            else:  # pragma: no cover - only with contradictory ranges
                raise ScenarioError("intruders: no valid intruder in 1000 draws; widen the ranges")
        kind = "acc" if accelerating else "cv"
        out.append(
            Situation(
                own,
                intr,
                horizon=H,
                limits=random_limits(vu),
                name=f"multi-{kind}-s{int(seed)}-{i:05d}",
            )
        )
    return out


_U_SHAPE = [
    (10_000, -8000),
    (20_000, -8000),
    (20_000, -1500),
    (17_000, -1500),
    (17_000, -5000),
    (13_000, -5000),
    (13_000, -1500),
    (10_000, -1500),
]


def _box(x0: float, y0: float, x1: float, y1: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def zones_suite() -> list[Situation]:
    """Hand-made situations with no-fly zones and crossing traffic (all radii 500 m unless
    stated; the own aircraft starts at the origin flying east at 100 m/s; horizon 300 s):

    * ``corridor``: two rectangles leave a 4 km corridor (``|y| < 2 km``) from x = 8 to 20 km;
      an intruder crosses it southbound at x = 14 km, through the corridor's middle at 150 s.
    * ``gate``: two circles of 2 km at (15 km, ±3 km) leave a 2 km gate; a head-on intruder
      meets the own aircraft in the gate at t = 150 s (300 m radii).
    * ``notch``: a U-shaped (non-convex) zone south of the path, its notch (x = 13-17 km) open
      to the north under the own aircraft's path; a southbound intruder meets the own
      aircraft above the notch at t = 150 s, so a turn to the south leads into the notch.
    * ``wall``: a thin rectangle across the path at x = 12-13 km, from y = -4 to 4 km, and a
      crossing intruder: even at v_min = 50 m/s the own aircraft reaches the wall within
      300 s, so no speed profile along the path avoids it (a speed-only plan is provably
      impossible); going round is not.
    * ``mixed``: three intruders (one accelerating), a circle and a triangle.
    """
    own = Aircraft((0.0, 0.0), (100.0, 0.0), 500.0, name="UAV")
    lim = Limits(v_min=50.0, v_max=200.0)
    H = 300.0
    out = [
        Situation(
            own,
            [Aircraft((14_000, 15_000), (0, -100), 500, name="crossing")],
            [
                Zone.polygon(_box(8000, 2000, 20_000, 8000), name="north"),
                Zone.polygon(_box(8000, -8000, 20_000, -2000), name="south"),
            ],
            horizon=H,
            limits=lim,
            name="corridor",
        ),
        Situation(
            own.replace(radius=300.0),
            [Aircraft((30_000, 200), (-100, 0), 300, name="head-on")],
            [
                Zone.circle((15_000, 3000), 2000, name="left"),
                Zone.circle((15_000, -3000), 2000, name="right"),
            ],
            horizon=H,
            limits=lim,
            name="gate",
        ),
        Situation(
            own,
            [Aircraft((15_000, 15_000), (0, -100), 500, name="southbound")],
            [
                Zone.polygon(_U_SHAPE, name="U"),
            ],
            horizon=H,
            limits=lim,
            name="notch",
        ),
        Situation(
            own,
            [Aircraft((8000, -8000), (0, 100), 500, name="crossing")],
            [Zone.polygon(_box(12_000, -4000, 13_000, 4000), name="wall")],
            horizon=H,
            limits=lim,
            name="wall",
        ),
        Situation(
            own,
            [
                Aircraft((10_000, -10_000), (0, 100), 500, name="south"),
                Aircraft((25_000, 300), (-100, 0), 500, name="head-on"),
                Aircraft((16_000, 9000), (0, -60), 500, (0.0, -0.2), name="descending"),
            ],
            [
                Zone.circle((6000, 3500), 1500, name="hill"),
                Zone.polygon([(18_000, -4000), (22_000, -4000), (20_000, -1200)], name="tri"),
            ],
            horizon=H,
            limits=lim,
            name="mixed",
        ),
    ]
    return out
