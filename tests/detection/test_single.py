"""Exact PTCOT detection: thesis known answers, degenerate cases, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptcot_opt import (
    Aircraft,
    ScenarioError,
    Trajectory,
    detect,
    detect_all,
    detect_batch,
    pt_intercept,
    scenarios,
)
from ptcot_opt.detection import ptcot_coefficients, thesis_coefficients


def printed(value: float, want: float, digits: int = 2) -> bool:
    """Within ±1 in the last printed digit (the thesis truncates)."""
    return abs(value - want) <= 1.0001 * 10.0**-digits


# ----------------------------------------------------------------- polynomial
def test_thesis_coefficients_b_to_e_match_and_a_is_four_times_too_large() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        u = Aircraft(rng.normal(0, 1e4, 2), rng.normal(0, 100, 2), 500, rng.normal(0, 2, 2))
        t = Aircraft(rng.normal(0, 1e4, 2), rng.normal(0, 100, 2), 700, rng.normal(0, 2, 2))
        ours = ptcot_coefficients(u, t)
        theirs = thesis_coefficients(u, t)
        np.testing.assert_allclose(ours[1:], theirs[1:], rtol=1e-12, atol=1e-6)
        assert theirs[0] == pytest.approx(4.0 * ours[0], rel=1e-12)


def test_quartic_coefficient_is_the_true_one_by_sampling() -> None:
    u = Aircraft((0, 0), (10, -3), 1, acceleration=(1.5, -0.5))
    t = Aircraft((100, 40), (-2, 5), 1, acceleration=(-0.3, 0.7))
    A, B, C, D, E = ptcot_coefficients(u, t)
    for tt in (0.0, 3.7, 12.0, 50.0):
        d = u.state_at(tt)[0] - t.state_at(tt)[0]
        assert d @ d == pytest.approx(A * tt**4 + B * tt**3 + C * tt**2 + D * tt + E, rel=1e-12)


# ----------------------------------------------------------------- Table 3.3 / 3.4
def test_table_3_3_case_1_no_conflict_no_roots() -> None:
    enc = scenarios.thesis("3.2", 1)
    c = detect(enc.own, enc.intruder, enc.horizon)
    assert not c.conflict
    assert c.roots == ()  # same velocity: the polynomial is a constant
    assert c.min_separation == pytest.approx(10_000.0)


def test_table_3_3_case_2() -> None:
    enc = scenarios.thesis("3.2", 2)
    c = detect(enc.own, enc.intruder, enc.horizon)
    assert c.conflict
    ((t_in, t_out),) = c.intervals
    assert printed(t_in, 85.86) and printed(t_out, 114.14)
    assert t_in == pytest.approx(100 - 10 * math.sqrt(2) * 1)  # exact: 100 ∓ 2000/(100√2)
    assert c.t_intercept == pytest.approx(100.0)


def test_table_3_3_case_3_complex_roots() -> None:
    enc = scenarios.thesis("3.2", 3)
    c = detect(enc.own, enc.intruder, enc.horizon)
    assert not c.conflict
    assert len(c.roots) == 2
    lo, hi = sorted(c.roots, key=lambda r: r.imag)
    assert printed(lo.real, 120) and printed(hi.real, 120)
    assert printed(hi.imag, 35.77) and printed(lo.imag, -35.77)
    assert hi.imag == pytest.approx(math.sqrt(0.2e12) / 12_500)


def test_table_3_4_pt_misses_ptcot_detects() -> None:
    enc = scenarios.thesis("3.4", 1)
    c = detect(enc.own, enc.intruder, enc.horizon)
    ((t_in, t_out),) = c.intervals
    assert printed(t_in, 91.34) and printed(t_out, 108.66)
    pt = pt_intercept(enc.own.position, enc.goal, enc.intruder.position, enc.intruder_goal)
    assert pt.kind == "parallel"
    assert math.isinf(pt.u_a) and math.isinf(pt.u_b)
    assert not pt.intersects


# ----------------------------------------------------------------- Tables 5.2 / 5.6
# (Δt1, Δt2, UAV at Δt1, target at Δt1, UAV at Δt2, target at Δt2), km
TABLE_5_2 = {
    1: (85.86, 114.14, (-1.41, 10), (0, 11.41), (1.41, 10), (0, 8.58)),
    2: (87.98, 112.02, (-1.20, 10), (0, 11.20), (1.20, 10), (0, 8.79)),
    3: (100, 119.51, (0, 10), (0, 12), (1.95, 10), (0, 10.44)),
    4: (104.51, 115, (0.45, 10), (0, 11.64), (1.5, 10), (0, 10.8)),
    5: (104.76, 125.94, (-0.99, 7.78), (0, 9.52), (0.42, 9.36), (0, 7.41)),
}
TABLE_5_6 = {
    1: (50, 60, (-2.00, 10), (0, 10), (0, 10), (0, 8.00)),
    2: (51.66, 58.34, (-1.67, 10), (0, 9.67), (-0.33, 10), (0, 8.33)),
    3: (55.07, 69.73, (-0.99, 10), (0, 11.74), (1.95, 10), (0, 9.54)),
    4: (56.40, 68.40, (-0.72, 10), (0, 11.54), (1.68, 10), (0, 9.74)),
    5: (60.28, 68.54, (-1.74, 6.96), (0, 7.94), (-0.64, 8.19), (0, 6.29)),
}


def _check_row(c, row, skip: frozenset[str] = frozenset()) -> None:  # type: ignore[no-untyped-def]
    t1, t2, ua, ta, ub, tb = row
    ((t_in, t_out),) = c.intervals
    if "t_in" not in skip:
        assert printed(t_in, t1)
    assert printed(t_out, t2)
    pts = c.points[0]
    for name, got, want in (
        ("a_in", pts.a_in, ua),
        ("b_in", pts.b_in, ta),
        ("a_out", pts.a_out, ub),
        ("b_out", pts.b_out, tb),
    ):
        if name + ".x" not in skip:
            assert printed(got[0] / 1000, want[0]), (name, got, want)
        assert printed(got[1] / 1000, want[1]), (name, got, want)


@pytest.mark.parametrize("case", sorted(TABLE_5_2))
def test_table_5_2(case: int) -> None:
    enc = scenarios.thesis("5.1", case)
    _check_row(detect(enc.own, enc.intruder, enc.horizon), TABLE_5_2[case])


@pytest.mark.parametrize("case", sorted(TABLE_5_6))
def test_table_5_6(case: int) -> None:
    enc = scenarios.thesis("5.5", case)
    c = detect(enc.own, enc.intruder, enc.horizon)
    _check_row(c, TABLE_5_6[case], frozenset({"t_in", "a_out.x"}) if case == 5 else frozenset())


def test_table_5_6_case_5_is_not_reproducible() -> None:
    """Printed Δt1 = 60.28 and UAV x at Δt2 = -0.64 km; exact 60.259 s and -0.629 km
    (see benchmarks/REPRODUCTION.md)."""
    enc = scenarios.thesis("5.5", 5)
    c = detect(enc.own, enc.intruder, enc.horizon)
    t_in = c.intervals[0][0]
    assert t_in == pytest.approx(60.2592, abs=1e-4)
    assert not printed(t_in, 60.28)
    assert c.points[0].a_out[0] == pytest.approx(-629.32, abs=0.01)


# ----------------------------------------------------------------- robustness
def test_tangency_is_not_a_conflict() -> None:
    # miss distance exactly R = 2000 (parallel paths 2000 m apart, head-on)
    u = Aircraft((-10_000, 0), (100, 0), 1000)
    t = Aircraft((10_000, 2000), (-100, 0), 1000)
    c = detect(u, t, 300)
    assert not c.conflict
    assert c.min_separation == pytest.approx(2000.0)
    t2 = t.replace(position=(10_000, 2000 * (1 - 1e-9)))
    c2 = detect(u, t2, 300)
    assert c2.conflict and len(c2.intervals) == 1
    assert c2.intervals[0][0] == pytest.approx(100.0, abs=1e-2)


def test_tangency_with_acceleration_double_root() -> None:
    # relative x(t) = 9000 - 200 t + t² has its minimum -1000 at t = 100: with y = 0 and
    # R = 1000 the distance touches R exactly once there (double root), between two dips.
    u = Aircraft((9000, 0), (-200, 0), 500, acceleration=(2, 0))
    t = Aircraft((0, 0), (0, 0), 500)
    c = detect(u, t, 300)
    assert len(c.intervals) == 2  # two separate conflicts, not one merged through t = 100
    assert c.intervals[0][1] == pytest.approx(100.0, abs=1e-5)
    assert c.intervals[1][0] == pytest.approx(100.0, abs=1e-5)


def test_four_real_roots_two_intervals() -> None:
    u = Aircraft((9000, 500), (-200, 0), 500, acceleration=(2, 0))
    t = Aircraft((0, 0), (0, 0), 500)
    c = detect(u, t, 300)
    assert len(c.intervals) == 2
    real = [r.real for r in c.roots if abs(r.imag) < 1e-9]
    assert len(real) == 4
    h = math.sqrt(1000**2 - 500**2)
    expect = sorted(
        [
            100 - math.sqrt(1000 + h),
            100 - math.sqrt(1000 - h),
            100 + math.sqrt(1000 - h),
            100 + math.sqrt(1000 + h),
        ]
    )
    got = [t for iv in c.intervals for t in iv]
    np.testing.assert_allclose(got, expect, rtol=1e-12)
    np.testing.assert_allclose(sorted(real), expect, rtol=1e-9)


def test_tiny_leading_coefficient_matches_constant_velocity() -> None:
    enc = scenarios.thesis("5.1", 1)
    base = detect(enc.own, enc.intruder, 300).intervals[0]
    for eps in (1e-14, 1e-10, 1e-7):
        own = enc.own.replace(acceleration=(eps, 0.0))
        iv = detect(own, enc.intruder, 300).intervals[0]
        np.testing.assert_allclose(iv, base, atol=max(1e-9, 1e3 * eps * 1e4))


def test_equal_velocities_constant_distance() -> None:
    inside = detect(Aircraft((0, 0), (50, 10), 600), Aircraft((500, 0), (50, 10), 600), 100)
    assert inside.intervals == ((0.0, 100.0),)
    assert inside.min_separation == pytest.approx(500.0)
    outside = detect(Aircraft((0, 0), (50, 10), 100), Aircraft((500, 0), (50, 10), 100), 100)
    assert not outside.conflict and outside.roots == ()


def test_zero_relative_motion_static_aircraft() -> None:
    c = detect(Aircraft((0, 0), (0, 0), 1), Aircraft((0, 0), (0, 0), 1), 10)
    assert c.intervals == ((0.0, 10.0),)
    assert c.t_intercept == 0.0


def test_conflict_in_progress_at_zero_starts_at_zero() -> None:
    c = detect(Aircraft((0, 0), (10, 0), 100), Aircraft((50, 0), (0, 0), 100), 100)
    assert c.intervals[0][0] == 0.0
    assert c.intervals[0][1] == pytest.approx(25.0)


def test_clipped_to_horizon() -> None:
    enc = scenarios.thesis("5.1", 1)
    c = detect(enc.own, enc.intruder, 90.0)
    assert c.intervals == ((pytest.approx(85.857864), 90.0),)
    assert detect(enc.own, enc.intruder, 80.0).intervals == ()


@pytest.mark.parametrize("bad", [0.0, -5.0, math.nan, math.inf])
def test_bad_horizon(bad: float) -> None:
    enc = scenarios.thesis("5.1", 1)
    with pytest.raises(ScenarioError, match="horizon"):
        detect(enc.own, enc.intruder, bad)


def test_bad_aircraft_fields() -> None:
    with pytest.raises(ScenarioError, match="radius"):
        Aircraft((0, 0), (1, 0), -1.0)
    with pytest.raises(ScenarioError, match="radius"):
        Aircraft((0, 0), (1, 0), 0.0)
    with pytest.raises(ScenarioError, match="position"):
        Aircraft((0, math.nan), (1, 0), 1.0)
    with pytest.raises(ScenarioError, match="velocity"):
        Aircraft((0, 0), (1, 0, 0), 1.0)
    with pytest.raises(ScenarioError, match="acceleration"):
        Aircraft((0, 0), (1, 0), 1.0, acceleration=(math.inf, 0))
    with pytest.raises(ScenarioError, match="position"):
        Aircraft("ab", (1, 0), 1.0)  # type: ignore[arg-type]


def test_trajectory_needs_radius() -> None:
    enc = scenarios.thesis("5.1", 1)
    with pytest.raises(ScenarioError, match="radius_a"):
        detect(enc.nominal(), enc.intruder, 300)
    c = detect(enc.nominal(), enc.intruder, 300, radius_a=1000)
    assert c.intervals == detect(enc.own, enc.intruder, 300).intervals


# ----------------------------------------------------------------- PT method
def test_pt_crossing_and_segments() -> None:
    r = pt_intercept((-10, 10), (10, 10), (0, 20), (0, 0))
    assert r.kind == "crossing" and r.intersects and r.point == (0.0, 10.0)
    miss = pt_intercept((-10, 10), (-5, 10), (0, 20), (0, 0))  # lines cross beyond U2
    assert miss.kind == "crossing" and not miss.intersects and miss.u_a == pytest.approx(2.0)


def test_pt_collinear() -> None:
    over = pt_intercept((0, 0), (10, 0), (5, 0), (20, 0))
    assert over.kind == "collinear" and over.intersects and over.point == (5.0, 0.0)
    assert over.u_a == pytest.approx(0.5) and over.u_b == pytest.approx(0.0)
    apart = pt_intercept((0, 0), (10, 0), (15, 0), (20, 0))
    assert apart.kind == "collinear" and not apart.intersects and math.isnan(apart.u_a)


def test_pt_bad_input() -> None:
    with pytest.raises(ScenarioError, match="T2"):
        pt_intercept((0, 0), (1, 0), (0, 1), (math.nan, 0))


# ----------------------------------------------------------------- piecewise
def test_piecewise_dogleg_against_sampling() -> None:
    enc = scenarios.thesis("5.1", 1)
    traj = Trajectory.from_waypoints(
        [
            enc.own.position,
            (-3000, 10_000),
            (-500, 12_500),
            (500, 12_500),
            (3000, 10_000),
            (10_000, 10_000),
        ],
        enc.v_nom,
    )
    c = detect(traj, enc.intruder_trajectory(), 300, separation=2000)
    ts = np.linspace(0, 300, 300_001)
    d = np.hypot(*(traj.position(ts) - enc.intruder_trajectory().position(ts)).T)
    assert c.min_separation == pytest.approx(d.min(), abs=1e-3)
    inside = d < 2000
    for lo, hi in c.intervals:
        assert np.all(inside[(ts > lo + 1e-3) & (ts < hi - 1e-3)])
    covered = np.zeros_like(inside)
    for lo, hi in c.intervals:
        covered |= (ts >= lo) & (ts <= hi)
    assert not np.any(inside & ~covered)
    for r in c.roots:
        pa, pb = traj.position(r.real), enc.intruder_trajectory().position(r.real)
        assert np.hypot(*(pa - pb)) == pytest.approx(2000.0, rel=1e-9)


def test_piecewise_merges_across_breakpoints() -> None:
    enc = scenarios.thesis("5.1", 1)
    # the nominal flight cut into many segments: intervals must not split at the cuts
    t = np.linspace(0, 200, 41)
    traj = Trajectory.from_controls(enc.own.position, enc.own.velocity, t, np.zeros((40, 2)))
    c = detect(traj, enc.intruder, 300, radius_a=1000)
    ref = detect(enc.own, enc.intruder, 300)
    assert len(c.intervals) == 1
    np.testing.assert_allclose(c.intervals, ref.intervals, rtol=1e-12)


# ----------------------------------------------------------------- batch / all-pairs
def test_batch_matches_scalar_on_thesis() -> None:
    encs = scenarios.thesis_suite(("3.2", "3.4", "5.1", "5.5"))
    pa = [e.own.position for e in encs]
    va = [e.own.velocity for e in encs]
    pb = [e.intruder.position for e in encs]
    vb = [e.intruder.velocity for e in encs]
    ra = [e.own.radius for e in encs]
    rb = [e.intruder.radius for e in encs]
    b = detect_batch(pa, va, pb, vb, ra, rb, 300)
    for k, e in enumerate(encs):
        c = e.conflict()
        assert b.conflict[k] == c.conflict
        assert b.min_separation[k] == pytest.approx(c.min_separation, abs=1e-6)
        if c.conflict:
            assert (b.t_in[k], b.t_out[k]) == pytest.approx(c.intervals[0], rel=1e-12)
        else:
            assert math.isnan(b.t_in[k])


def test_batch_bad_shapes_and_radii() -> None:
    z = np.zeros((3, 2))
    with pytest.raises(ScenarioError, match="vb"):
        detect_batch(z, z, z, np.zeros((2, 2)), 1, 1, 10)
    with pytest.raises(ScenarioError, match="ra"):
        detect_batch(z, z, z, z, [1, -1, 1], 1, 10)
    with pytest.raises(ScenarioError, match="pa"):
        detect_batch(np.full((3, 2), np.nan), z, z, z, 1, 1, 10)
    with pytest.raises(ScenarioError, match="horizon"):
        detect_batch(z, z, z, z, 1, 1, -1)


def test_detect_all_against_brute_force() -> None:
    rng = np.random.default_rng(7)
    n = 120
    pos = rng.uniform(0, 30_000, (n, 2))
    hd = rng.uniform(-np.pi, np.pi, n)
    sp = rng.uniform(20, 250, n)
    vel = np.stack([sp * np.cos(hd), sp * np.sin(hd)], axis=1)
    acc = rng.normal(0, 0.5, (n, 2))
    r = rng.uniform(300, 1500, n)
    for accel in (None, acc):
        res = detect_all(pos, vel, r, 200, accelerations=accel, chunk=257)
        ii, jj = np.triu_indices(n, 1)
        b = detect_batch(
            pos[ii],
            vel[ii],
            pos[jj],
            vel[jj],
            r[ii],
            r[jj],
            200,
            None if accel is None else accel[ii],
            None if accel is None else accel[jj],
        )
        want = set(zip(ii[b.conflict].tolist(), jj[b.conflict].tolist(), strict=True))
        assert res.pairs == want
        assert np.all(res.i < res.j)
        k = np.flatnonzero(b.conflict)
        np.testing.assert_allclose(res.t_in, b.t_in[k])
        np.testing.assert_allclose(res.t_out, b.t_out[k])


def test_detect_all_empty_and_bad() -> None:
    res = detect_all(np.zeros((1, 2)), np.zeros((1, 2)), [1.0], 10)
    assert len(res) == 0
    with pytest.raises(ScenarioError, match="radii"):
        detect_all(np.zeros((2, 2)), np.zeros((2, 2)), [1.0, 0.0], 10)


def test_tail_after_last_breakpoint_has_no_acceleration() -> None:
    """Regression: the window that starts at the last finite breakpoint is the constant-
    velocity tail; it must not inherit the last segment's acceleration."""
    traj = Trajectory.from_controls((0.0, 0.0), (100.0, 0.0), [0.0, 10.0], [[-5.0, 0.0]])
    # after t = 10 s: x = 750 m, speed 50 m/s, no more deceleration
    np.testing.assert_allclose(traj.position(10.0), [750.0, 0.0])
    np.testing.assert_allclose(traj.velocity([10.0, 50.0]), [[50.0, 0.0], [50.0, 0.0]])
    np.testing.assert_allclose(traj.acceleration(10.0), [0.0, 0.0])
    # a static intruder at x = 2750: reached at t = 50 s by the tail (a deceleration lasting
    # forever would stop the aircraft at x = 1000 m, 1750 m short, and report no conflict)
    other = Aircraft((2750.0, 0.0), (0.0, 0.0), 50.0)
    c = detect(traj, other, 100.0, radius_a=50.0)
    assert c.conflict
    assert c.t_intercept == pytest.approx(50.0)
