"""``planners.along_track``: the windows, chords, ramps and envelope proofs that thesis-speed
and qp-speed share, against brute force (dense sampling, step-by-step integration)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ptcot_opt import Aircraft, Trajectory, avoid, scenarios
from ptcot_opt.planners import along_track as at
from ptcot_opt.situation import Limits

ORIGIN = np.array([0.0, 0.0])
EAST = np.array([1.0, 0.0])


def _curving(vy: float, ay: float, ax: float = 0.0) -> Trajectory:
    """An intruder that crosses the x axis with a quadratic cross-track offset, in two pieces
    (constant acceleration, then constant velocity from t = 60 s)."""
    p0, v0 = np.array([3000.0, -2500.0]), np.array([-10.0, vy])
    a = np.array([ax, ay])
    return Trajectory.from_controls(p0, v0, np.array([0.0, 60.0]), np.array([a]))


def _sampled_windows(traj: Trajectory, R: float, H: float, n: int = 200_001) -> np.ndarray:
    t = np.linspace(0.0, H, n)
    inside = np.abs(traj.position(t)[:, 1]) < R
    return t[inside]


@given(
    vy=st.floats(20.0, 120.0),
    ay=st.floats(-1.5, 1.5),
    R=st.floats(200.0, 1500.0),
)
def test_path_windows_are_where_the_sampled_offset_is_below_R(vy, ay, R) -> None:
    H = 200.0
    traj = _curving(vy, ay)
    wins = at.path_windows(traj, ORIGIN, EAST, R, H)
    t_in = _sampled_windows(traj, R, H)
    inside = np.zeros(t_in.shape, dtype=bool)
    for lo, hi in wins:
        assert 0.0 <= lo < hi <= H
        inside |= (t_in >= lo - 1e-6) & (t_in <= hi + 1e-6)
        # the edges are exact: the offset is R there (or the window meets 0 or H)
        for edge in (lo, hi):
            if 1e-9 < edge < H - 1e-9:
                off = abs(float(traj.position(edge)[1]))
                assert off == pytest.approx(R, rel=1e-9, abs=1e-6)
    assert inside.all()  # every sampled time inside the circle is in a window
    for a, b in itertools.pairwise(wins):
        assert a[1] < b[0]  # maximal: adjacent windows are merged


def test_chord_ends_are_on_the_circle_and_cover_the_cut() -> None:
    traj = _curving(60.0, 0.3)
    R = 900.0
    lo, hi = at.path_windows(traj, ORIGIN, EAST, R, 200.0)[0]
    tau = np.linspace(lo, hi, 51)[1:-1]
    s_lo, s_hi = at.chord(traj, tau, ORIGIN, EAST, R)
    assert np.all(s_lo < s_hi)  # never empty inside a window
    pos = traj.position(tau)
    for s in (s_lo, s_hi):
        d = np.hypot(s - pos[:, 0], pos[:, 1])
        np.testing.assert_allclose(d, R, rtol=1e-9)
    mid = 0.5 * (s_lo + s_hi)
    assert np.all(np.hypot(mid - pos[:, 0], pos[:, 1]) < R)


def _integrated(tau: float, v0: float, a: float, v_cap: float, n: int = 200_000) -> float:
    """The ramp by explicit time stepping (the reference)."""
    h = tau / n
    s, v = 0.0, v0
    for _ in range(n // 1000):  # coarse outer loop, vectorised inner steps
        k = np.arange(1000)
        step_v = v + np.sign(v_cap - v) * a * h * (k + 0.5)
        step_v = np.minimum(step_v, v_cap) if v_cap >= v else np.maximum(step_v, v_cap)
        s += float(np.sum(step_v)) * h
        v_new = v + np.sign(v_cap - v) * a * h * 1000
        v = min(v_new, v_cap) if v_cap >= v else max(v_new, v_cap)
    return s


@pytest.mark.parametrize(
    ("v0", "a", "v_cap", "tau"),
    [(100.0, 2.0, 150.0, 40.0), (100.0, 2.0, 150.0, 10.0), (100.0, 1.5, 60.0, 50.0)],
)
def test_ramp_distance_is_the_integrated_profile(v0, a, v_cap, tau) -> None:
    got = float(at.ramp_distance(tau, v0, a, v_cap))
    assert got == pytest.approx(_integrated(tau, v0, a, v_cap), rel=1e-6)


def test_ramp_distance_limits_and_broadcasting() -> None:
    tau = np.array([-1.0, 0.0, 5.0, 100.0])
    np.testing.assert_array_equal(at.ramp_distance(tau, 50.0, 0.0, 80.0), [0.0, 0.0, 250.0, 5e3])
    np.testing.assert_array_equal(at.ramp_distance(tau, 50.0, math.inf, 80.0), [0, 0, 400, 8e3])
    free = at.ramp_distance(tau, 50.0, 2.0, math.inf)  # no cap: the ramp goes on
    np.testing.assert_allclose(free, [0.0, 0.0, 275.0, 15_000.0])
    v0 = np.array([[40.0], [60.0], [80.0]])  # speeds broadcast against times
    grid = at.ramp_distance(tau[None, :], v0, 2.0, 60.0)
    assert grid.shape == (3, 4)
    for i, v in enumerate(v0[:, 0]):
        np.testing.assert_array_equal(grid[i], at.ramp_distance(tau, float(v), 2.0, 60.0))


def test_reach_speeds_and_held_ramp_bound_every_profile() -> None:
    t_r, v_r, a, lo, hi = 5.0, 100.0, 2.0, 70.0, 130.0
    t = np.linspace(0.0, 80.0, 801)
    v_dn, v_up = at.reach_speeds(t, t_r, v_r, a, lo, hi)
    assert np.all(v_dn[t <= t_r] == v_r) and np.all(v_up[t <= t_r] == v_r)
    assert v_dn.min() == lo and v_up.max() == hi
    slow = at.held_ramp(v_r, 0.0, t_r, a, lo)(t)
    fast = at.held_ramp(v_r, 0.0, t_r, a, hi)(t)
    np.testing.assert_array_equal(slow[t <= t_r], v_r * t[t <= t_r])
    rng = np.random.default_rng(3)
    for _ in range(20):  # random admissible profiles stay between the two
        acc = rng.uniform(-a, a, size=t.size - 1)
        v = [v_r]
        for k in range(t.size - 1):
            step = 0.0 if t[k] < t_r else acc[k] * (t[k + 1] - t[k])
            v.append(min(max(v[-1] + step, lo), hi))
        vv = np.array(v)
        s = np.concatenate([[0.0], np.cumsum(0.5 * (vv[1:] + vv[:-1]) * np.diff(t))])
        assert np.all(s >= slow - 1e-9) and np.all(s <= fast + 1e-9)


def test_held_ramp_follows_an_accelerating_nominal_until_t_fixed() -> None:
    f = at.held_ramp(100.0, 0.5, 10.0, 1.0, 100.0)  # slows back to 100 m/s after t = 10 s
    t = np.array([0.0, 4.0, 10.0])
    np.testing.assert_allclose(f(t), 100.0 * t + 0.25 * t * t)
    # at t = 10 s the speed is 105 m/s; at 1 m/s² it is back to 100 m/s 5 s later
    assert float(f(np.array(15.0))) == pytest.approx(1025.0 + 5 * 102.5)


def test_envelope_gaps_prove_a_head_on_intruder_unavoidable_and_a_crossing_not() -> None:
    V, R, H = 100.0, 1000.0, 200.0
    head_on = Trajectory.from_aircraft(Aircraft((20_000.0, 0.0), (-100.0, 0.0), 500.0))
    lo = at.held_ramp(V, 0.0, 0.0, 2.0, 50.0)
    hi = at.held_ramp(V, 0.0, 0.0, 2.0, 200.0)
    gaps = at.envelope_gaps(head_on, ORIGIN, EAST, R, H, lo, hi)
    assert len(gaps) == 1 and gaps[0].blocked(at.proof_tolerance(R))
    g = gaps[0]  # the witnesses are real: at t_before even the fastest flight is short
    s_lo, s_hi = at.chord(head_on, np.array([g.t_before, g.t_after]), ORIGIN, EAST, R)
    assert s_hi[0] - float(hi(np.array(g.t_before))) == pytest.approx(g.before)
    assert float(lo(np.array(g.t_after))) - s_lo[1] == pytest.approx(g.after)
    crossing = Trajectory.from_aircraft(Aircraft((10_000.0, -10_000.0), (0.0, 100.0), 500.0))
    open_ = at.envelope_gaps(crossing, ORIGIN, EAST, R, H, lo, hi)
    assert len(open_) == 1 and not open_[0].blocked(at.proof_tolerance(R))


def test_along_name_names_the_binding_field() -> None:
    assert at.along_name(Limits()) == "a_max"
    assert at.along_name(Limits(a_max=4.0, a_long_max=1.0)) == "a_long_max"
    assert at.along_name(Limits(a_max=1.0, a_long_max=4.0)) == "a_max"


def test_both_speed_planners_prove_the_same_blocked_window() -> None:
    """thesis-speed's and qp-speed's infeasibility proofs rest on the same windows: a
    head-on intruder on the path is proven unavoidable by both."""
    own = Aircraft((0.0, 0.0), (100.0, 0.0), 500.0)
    intruder = Aircraft((20_000.0, 0.0), (-100.0, 0.0), 500.0)
    enc = scenarios.Encounter(own=own, intruder=intruder, horizon=200.0, limits=Limits())
    for method in ("thesis-speed", "qp-speed"):
        plan = avoid(enc, method)
        assert str(plan.status) == "infeasible", (method, plan.message)
        assert "overlap window" in plan.message or "window" in plan.message
