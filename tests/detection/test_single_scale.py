"""Detection at every scale (issue 11, item 1): no missed conflict from 1 cm to 50 km radii.

The promise: any loss of separation larger than ``max(1e-9 R, 1e-12 L)`` is detected, where
``L`` is the largest distance the encounter spans within the horizon (the rounding floor of the
coordinates), for radii from 1 cm to 50 km and horizons up to 1e4 s; and a verdict never
contradicts the minimum separation reported with it.

The encounters are built backwards from a known point: at ``t*`` the relative position is
``miss · R`` along a unit normal and the relative velocity is perpendicular to it, so the
distance at ``t*`` is exactly ``miss · R`` (up to the rounding of the construction) whatever the
relative acceleration. A ``miss`` below 1 is then a conflict that must be found.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ptcot_opt import (
    Aircraft,
    Encounter,
    Status,
    Trajectory,
    avoid,
    detect,
    detect_batch,
    verify,
)

PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "ci")


def grazing_pair(
    r: float, miss: float, *, t_star: float, w: tuple[float, float], acc: tuple[float, float]
) -> tuple[Aircraft, Aircraft]:
    """The own aircraft flies east from the origin at 100 m/s; the intruder is placed so that
    at ``t_star`` it is ``miss·R`` from the own aircraft, moving relative to it with ``w``
    (perpendicular to the offset), with constant acceleration ``acc``."""
    R = 2.0 * r
    wv = np.asarray(w, dtype=float)
    nhat = np.array([-wv[1], wv[0]]) / np.hypot(*wv)
    own = Aircraft((0.0, 0.0), (100.0, 0.0), r)
    own_at = np.array([100.0 * t_star, 0.0])
    a = np.asarray(acc, dtype=float)
    p_star = own_at + miss * R * nhat
    v_star = np.array([100.0, 0.0]) + wv
    v0 = v_star - a * t_star
    p0 = p_star - v0 * t_star - 0.5 * a * t_star**2
    return own, Aircraft(tuple(p0), tuple(v0), r, tuple(a))


def span(a: Aircraft, b: Aircraft, horizon: float) -> float:
    """L: the largest coordinate distance either aircraft reaches within the horizon."""
    t = np.linspace(0.0, horizon, 513)[:, None]
    out = 0.0
    for x in (a, b):
        pos = x.p + t * x.v + 0.5 * t * t * x.a
        out = max(out, float(np.abs(pos).max()))
    return out


def floor(R: float, L: float) -> float:
    return max(1e-9 * R, 1e-12 * L)


# ----------------------------------------------------------------- the issue's cases
ISSUE_CASES = [(1.0, 1 - 1e-4), (0.1, 0.99), (0.01, 0.0), (5.0, 1 - 1e-5)]


@pytest.mark.parametrize(("r", "miss"), ISSUE_CASES)
def test_small_radius_grazes_are_conflicts(r: float, miss: float) -> None:
    # own (0, 0) east at 100 m/s; intruder accelerating (1, 0.5) m/s², at t = 500 s it is
    # miss·R from the own aircraft along -(1, 1)/√2, flying (0, 100) m/s; horizon 1000 s
    R = 2 * r
    a = np.array([1.0, 0.5])
    own_at = np.array([50_000.0, 0.0])
    p500 = own_at - miss * R * np.array([1.0, 1.0]) / math.sqrt(2.0)
    v500 = np.array([0.0, 100.0])
    v0 = v500 - 500 * a
    p0 = p500 - 500 * v0 - 0.5 * a * 500**2
    own = Aircraft((0, 0), (100, 0), r)
    intruder = Aircraft(tuple(p0), tuple(v0), r, acceleration=tuple(a))
    c = detect(own, intruder, 1000)
    assert c.min_separation < R
    assert c.conflict
    b = detect_batch([own.p], [own.v], [intruder.p], [intruder.v], r, r, 1000, ab=[intruder.a])
    assert bool(b.conflict[0]) and b.min_separation[0] < R
    enc = Encounter(own, intruder, 1000)
    assert enc.conflict().conflict
    plan = avoid(enc, "thesis-position")
    assert plan.status is not Status.NO_CONFLICT


# ----------------------------------------------------------------- properties
log_radius = st.floats(math.log10(0.01), math.log10(50_000.0))
log_horizon = st.floats(1.0, 4.0)
unit = st.floats(0.0, 1.0)


@st.composite
def grazing(draw: st.DrawFn) -> tuple[Aircraft, Aircraft, float, float]:
    r = 10 ** draw(log_radius)
    H = 10 ** draw(log_horizon)
    t_star = draw(unit) * H
    th = draw(st.floats(0.0, 2 * math.pi))
    ws = draw(st.floats(1.0, 300.0))
    acc_scale = 10 ** draw(st.floats(-3.0, 1.0))
    ath = draw(st.floats(0.0, 2 * math.pi))
    acc = (
        (0.0, 0.0)
        if draw(st.booleans())
        else (acc_scale * math.cos(ath), acc_scale * math.sin(ath))
    )
    kind = draw(st.sampled_from(["deep", "graze", "clear"]))
    if kind == "deep":
        miss = draw(unit)
    elif kind == "graze":
        miss = 1.0 - 10 ** draw(st.floats(-8.0, -1.0))
    else:
        miss = 1.0 + 10 ** draw(st.floats(-8.0, 0.0))
    own, intruder = grazing_pair(
        r, miss, t_star=t_star, w=(ws * math.cos(th), ws * math.sin(th)), acc=acc
    )
    return own, intruder, H, miss


@settings(max_examples=300 if PROFILE == "ci" else 5000)
@given(grazing())
def test_every_loss_above_the_rounding_floor_is_detected(
    case: tuple[Aircraft, Aircraft, float, float],
) -> None:
    own, intruder, H, miss = case
    R = own.radius + intruder.radius
    c = detect(own, intruder, H)
    # the verdict and the minimum never contradict each other
    assert c.conflict == (c.min_separation < R)
    if R * (1.0 - miss) > floor(R, span(own, intruder, H)):
        assert c.conflict
        assert c.min_separation <= miss * R + floor(R, span(own, intruder, H))
    b = detect_batch([own.p], [own.v], [intruder.p], [intruder.v], own.radius, intruder.radius,
                     H, aa=[own.a], ab=[intruder.a])  # fmt: skip
    assert bool(b.conflict[0]) == c.conflict
    assert b.min_separation[0] == pytest.approx(c.min_separation, rel=1e-12, abs=1e-12 * R)


@settings(max_examples=150 if PROFILE == "ci" else 5000)
@given(grazing(), st.integers(-3, 3))
def test_scale_invariance_of_the_verdict(
    case: tuple[Aircraft, Aircraft, float, float], k: int
) -> None:
    """Multiplying every length by 10^k (positions, velocities, accelerations, radii; times
    fixed) gives the same verdict wherever |clearance| exceeds the rounding floor."""
    own, intruder, H, _ = case
    c = detect(own, intruder, H)
    R, L = own.radius + intruder.radius, span(own, intruder, H)
    f = 10.0**k
    scaled = [
        Aircraft(tuple(f * x.p), tuple(f * x.v), f * x.radius, tuple(f * x.a))
        for x in (own, intruder)
    ]
    cs = detect(scaled[0], scaled[1], H)
    assume(abs(c.min_separation - R) > 4 * floor(R, L))
    assume(abs(cs.min_separation - f * R) > 4 * floor(f * R, f * L))
    assert cs.conflict == c.conflict
    assert cs.min_separation == pytest.approx(
        f * c.min_separation, rel=1e-6, abs=floor(f * R, f * L)
    )


@st.composite
def piecewise_graze(draw: st.DrawFn) -> tuple[Trajectory, Aircraft, float, float, float]:
    """A random piecewise own trajectory and an accelerating intruder that is ``miss·R`` from
    it at a chosen time, moving perpendicular to the offset there."""
    r = 10 ** draw(log_radius)
    n = draw(st.integers(2, 6))
    H = 10 ** draw(st.floats(1.5, 4.0))
    cuts = sorted(draw(st.lists(unit, min_size=n - 1, max_size=n - 1)))
    t = np.array([0.0, *[c * H * 0.999 for c in cuts]])
    t = np.unique(t)
    m = t.size
    v0 = np.array([draw(st.floats(20.0, 250.0)), draw(st.floats(-50.0, 50.0))])
    accs = np.array([[draw(st.floats(-2, 2)), draw(st.floats(-2, 2))] for _ in range(m)])
    # continuous in position and velocity
    p = np.zeros((m, 2))
    v = np.zeros((m, 2))
    v[0] = v0
    for i in range(1, m):
        dt = t[i] - t[i - 1]
        p[i] = p[i - 1] + v[i - 1] * dt + 0.5 * accs[i - 1] * dt * dt
        v[i] = v[i - 1] + accs[i - 1] * dt
    traj = Trajectory(np.append(t, np.inf), p, v, accs)
    t_star = draw(unit) * H
    own_p = traj.position(t_star)
    own_v = traj.velocity(t_star)
    ws = draw(st.floats(1.0, 300.0))
    th = draw(st.floats(0.0, 2 * math.pi))
    w = ws * np.array([math.cos(th), math.sin(th)])
    nhat = np.array([-w[1], w[0]]) / ws
    miss = 1.0 - 10 ** draw(st.floats(-8.0, 0.0))
    a = 10 ** draw(st.floats(-3.0, 1.0)) * np.array([math.cos(th + 1), math.sin(th + 1)])
    p_star = own_p + miss * 2 * r * nhat
    v_star = own_v + w
    vi0 = v_star - a * t_star
    pi0 = p_star - vi0 * t_star - 0.5 * a * t_star**2
    return traj, Aircraft(tuple(pi0), tuple(vi0), r, tuple(a)), r, H, miss


@settings(max_examples=200 if PROFILE == "ci" else 7500)
@given(piecewise_graze())
def test_certificate_never_misses_a_graze(
    case: tuple[Trajectory, Aircraft, float, float, float],
) -> None:
    traj, intruder, r, H, miss = case
    cert = verify(traj, intruder, own_radius=r, horizon=H)
    R = 2 * r
    assert cert.ok == (cert.min_separation >= R)
    t = np.linspace(0.0, H, 513)
    L = max(
        float(np.abs(traj.position(t)).max()),
        float(
            np.abs(intruder.p + np.outer(t, intruder.v) + 0.5 * np.outer(t * t, intruder.a)).max()
        ),
    )
    if R * (1.0 - miss) > floor(R, L):
        assert not cert.ok
