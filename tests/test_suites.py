"""The seeded random encounter generator: determinism, guarantees and distributions; and the
built-in multi-hazard situations (super-N, random-multi, zones)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from ptcot_opt import Limits, ScenarioError, detect, detect_batch, scenarios
from ptcot_opt.situation import conflicts
from ptcot_opt.suites import (
    random_encounter,
    random_limits,
    random_multi,
    random_suite,
    super_conflict,
    zones_suite,
)

N = 400


def _arrays(suite):
    own_p = np.array([e.own.position for e in suite])
    own_v = np.array([e.own.velocity for e in suite])
    int_p = np.array([e.intruder.position for e in suite])
    int_v = np.array([e.intruder.velocity for e in suite])
    int_a = np.array([e.intruder.acceleration for e in suite])
    ru = np.array([e.own.radius for e in suite])
    rt = np.array([e.intruder.radius for e in suite])
    return own_p, own_v, int_p, int_v, int_a, ru, rt


@pytest.fixture(scope="module")
def cv_suite():
    return random_suite(N, seed=7)


@pytest.fixture(scope="module")
def acc_suite():
    return random_suite(N, seed=7, accelerating=True)


def test_same_seed_same_suite_and_prefix_property():
    a = random_suite(20, seed=3)
    b = random_suite(20, seed=3)
    assert a == b
    assert random_suite(5, seed=3) == a[:5]  # encounter i does not depend on n
    assert random_encounter(3, 11) == a[11]
    c = random_suite(20, seed=4)
    assert all(x.own != y.own for x, y in zip(a, c, strict=True))
    assert [e.name for e in a[:2]] == ["random-cv-s3-00000", "random-cv-s3-00001"]
    assert scenarios.random_suite is random_suite  # re-exported


def test_conflicts_only_guarantees_an_exact_conflict(cv_suite, acc_suite):
    for suite in (cv_suite, acc_suite):
        own_p, own_v, int_p, int_v, int_a, ru, rt = _arrays(suite)
        res = detect_batch(own_p, own_v, int_p, int_v, ru, rt, 300.0, None, int_a)
        assert res.conflict.all()
        # and the aircraft start well apart: at least twice the required separation
        start = np.hypot(*(int_p - own_p).T)
        assert np.all(start >= 2.0 * (ru + rt))
    # the scalar exact test agrees on a few
    assert all(detect(e.own, e.intruder, e.horizon).conflict for e in acc_suite[:10])


def test_cv_distributions_match_the_documented_ranges(cv_suite):
    own_p, own_v, int_p, int_v, int_a, ru, rt = _arrays(cv_suite)
    assert np.all(own_p == 0.0) and np.all(int_a == 0.0)
    vu = np.hypot(*own_v.T)
    vt = np.hypot(*int_v.T)
    # uniform on the documented ranges (Kolmogorov-Smirnov; the seed makes this deterministic)
    assert stats.kstest(vu, "uniform", args=(50.0, 150.0)).pvalue > 0.01
    assert stats.kstest(vt, "uniform", args=(50.0, 200.0)).pvalue > 0.01
    assert stats.kstest(np.concatenate([ru, rt]), "uniform", args=(500.0, 500.0)).pvalue > 0.01
    cross = np.degrees(
        np.arctan2(
            own_v[:, 0] * int_v[:, 1] - own_v[:, 1] * int_v[:, 0],
            (own_v * int_v).sum(axis=1),
        )
    )
    assert np.all(np.abs(cross) >= 10.0 - 1e-9) and np.all(np.abs(cross) <= 180.0)
    assert 0.4 < np.mean(cross > 0) < 0.6  # both signs
    heading = np.degrees(np.arctan2(own_v[:, 1], own_v[:, 0]))
    assert stats.kstest(heading, "uniform", args=(-180.0, 360.0)).pvalue > 0.01
    # closest approach of the constant-velocity relative motion: time and miss distance
    r = int_p - own_p
    v = int_v - own_v
    t_cpa = -(r * v).sum(axis=1) / (v * v).sum(axis=1)
    miss = np.hypot(*(r + v * t_cpa[:, None]).T) / (ru + rt)
    assert t_cpa.min() >= 60.0 - 1e-6 and t_cpa.max() <= 180.0 + 1e-6
    assert miss.max() < 0.9 + 1e-9
    assert stats.kstest(miss, "uniform", args=(0.0, 0.9)).pvalue > 0.01
    assert stats.kstest(t_cpa, "uniform", args=(60.0, 120.0)).pvalue > 0.01
    # the default limits scale with the own speed
    for e, s in zip(cv_suite[:20], vu[:20], strict=True):
        assert e.limits == random_limits(s)
        assert e.limits.v_min == pytest.approx(0.5 * s) and e.limits.v_max == pytest.approx(1.5 * s)


def test_accelerating_intruders(acc_suite):
    _, _, _, int_v, int_a, _, _ = _arrays(acc_suite)
    assert np.all(np.hypot(*int_a.T) > 0.0)
    # acceleration split along/across the intruder's velocity at t_c stays in the bounds; the
    # speed over the horizon stays in [20, 300] m/s
    ts = np.linspace(0.0, 300.0, 31)
    for v, a in zip(int_v, int_a, strict=True):
        speeds = np.hypot(*(v[None, :] + a[None, :] * ts[:, None]).T)
        assert speeds.min() >= 20.0 - 1e-9 and speeds.max() <= 300.0 + 1e-9
        assert np.hypot(*a) <= math.hypot(0.3, 0.1) + 1e-12
    assert [e.name for e in acc_suite[:1]] == ["random-acc-s7-00000"]


def test_conflicts_optional():
    suite = random_suite(300, seed=2, conflicts_only=False)
    frac = np.mean([e.conflict().conflict for e in suite])
    # miss fraction uniform on [0, 2]: about half conflict
    assert 0.35 < frac < 0.65


def test_limits_override():
    lim = Limits(v_min=40.0, v_max=260.0)
    assert all(e.limits is lim for e in random_suite(3, seed=0, limits=lim))
    enc = random_encounter(0, 0, limits=lambda v: Limits(v_min=0.8 * v, v_max=1.2 * v))
    assert enc.limits.v_max == pytest.approx(1.2 * enc.own.speed)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n": -1}, "n:"),
        ({"n": 2, "seed": -3}, "seed:"),
        ({"n": 2, "seed": 1.5}, "seed:"),
        ({"n": 2, "own_speed": (100.0, 50.0)}, "own_speed:"),
        ({"n": 2, "crossing_deg": (0.0, 270.0)}, "crossing_deg:"),
        ({"n": 2, "radius": (0.0, 10.0)}, "radius:"),
        ({"n": 2, "t_cpa": (60.0, 400.0)}, "t_cpa:"),
        ({"n": 2, "miss_fraction": (0.0, 1.5)}, "miss_fraction:"),
        ({"n": 2, "accel_along": -1.0}, "accel_along:"),
        ({"n": 2, "limits": "fast"}, "limits:"),
        ({"n": 2, "own_speed": ("50", "200")}, "own_speed: expected a .* pair of numbers"),
        ({"n": 2, "own_speed": (50.0, math.nan)}, "own_speed:"),
        ({"n": 2, "own_speed": 5.0}, "own_speed: expected a"),
        ({"n": 2, "horizon": "300"}, "horizon: expected a number"),
    ],
)
def test_bad_arguments_name_the_field(kwargs, match):
    with pytest.raises(ScenarioError, match=match):
        random_suite(**kwargs)


def test_random_multi_clear_start_all_keeps_every_pair_apart_at_t0() -> None:
    """``clear_start="all"`` (BlueSky's random airspace, where every aircraft resolves): no
    pair starts within twice its separation; the default only keeps the own aircraft clear,
    and the same seed then draws intruder pairs that start inside each other's zone."""
    r = (4630.0, 4630.0)
    kw = {"radius": r, "own_speed": (130.0, 210.0), "intruder_speed": (130.0, 210.0)}

    def closest_intruder_pair(sits) -> float:
        gaps = [
            float(np.hypot(*(a.p - b.p))) / (a.radius + b.radius)
            for s in sits
            for i, a in enumerate(s.intruders)
            for b in s.intruders[i + 1 :]
        ]
        return min(gaps)

    assert closest_intruder_pair(random_multi(8, 0, **kw)) < 1.0  # a loss at t = 0
    clear = random_multi(8, 0, clear_start="all", **kw)
    assert closest_intruder_pair(clear) >= 2.0
    for s in clear:
        assert all(float(np.hypot(*(x.p - s.own.p))) >= 2.0 * (x.radius + s.own.radius)
                   for x in s.intruders)  # fmt: skip
        assert s.conflicts()  # the first intruder still conflicts with the own aircraft
    with pytest.raises(ScenarioError, match="clear_start"):
        random_multi(2, 0, clear_start="some")


def test_super_conflict_is_the_ring() -> None:
    sit = super_conflict(8)
    assert sit.name == "super-8" and len(sit.intruders) == 7
    assert sit.horizon == pytest.approx(1000.0) and sit.goal == (-50_000.0, 0.0)
    for k, ac in enumerate((sit.own, *sit.intruders)):
        ang = 2 * math.pi * k / 8
        assert ac.position == pytest.approx((50_000 * math.cos(ang), 50_000 * math.sin(ang)))
        assert ac.velocity == pytest.approx((-100 * math.cos(ang), -100 * math.sin(ang)))
        assert ac.radius == 1000.0
    # everyone meets at the centre at t = 500 s: a conflict with every other aircraft
    assert {c.name for c in conflicts(sit)} == {f"AC{k}" for k in range(1, 8)}
    assert [s.name for s in scenarios.load_suite("super-12")] == ["super-12"]
    with pytest.raises(ScenarioError, match="super-N"):
        scenarios.load_suite("super-x")


def test_random_multi_is_seeded_and_always_in_conflict() -> None:
    a = random_multi(30, seed=4)
    b = random_multi(31, seed=4)
    assert a == b[:30]  # a prefix, order-independent
    assert all(2 <= len(s.intruders) <= 5 for s in a)
    assert all(conflicts(s) for s in a)  # the first intruder is always in conflict
    counts = {len(s.intruders) for s in random_multi(60, seed=1)}
    assert counts == {2, 3, 4, 5}
    acc = random_multi(5, seed=2, accelerating=True)
    assert any(np.any(np.array(x.acceleration) != 0) for s in acc for x in s.intruders)


def test_zones_suite_conflicts_as_documented() -> None:
    got = {s.name: [c.name for c in conflicts(s)] for s in zones_suite()}
    assert got == {
        "corridor": ["crossing"],
        "gate": ["head-on"],
        "notch": ["southbound"],
        "wall": ["crossing", "wall"],
        "mixed": ["south", "head-on"],
    }
    assert [s.name for s in scenarios.load_suite("zones")] == list(got)
