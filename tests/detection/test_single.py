"""Exact PTCOT detection: thesis known answers, degenerate cases, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptcot_opt import Aircraft, ScenarioError, Trajectory, detect, pt_intercept, scenarios


def printed(value: float, want: float, digits: int = 2) -> bool:
    """Within ±1 in the last printed digit (the thesis truncates)."""
    return abs(value - want) <= 1.0001 * 10.0**-digits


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


def test_trajectory_needs_radius() -> None:
    enc = scenarios.thesis("5.1", 1)
    with pytest.raises(ScenarioError, match="radius_a"):
        detect(enc.nominal(), enc.intruder, 300)
    c = detect(enc.nominal(), enc.intruder, 300, radius_a=1000)
    assert c.intervals == detect(enc.own, enc.intruder, 300).intervals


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
