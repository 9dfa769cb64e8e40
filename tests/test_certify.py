"""``certify``: the certificate over every hazard (intruders, Traffic, circle and polygon zones)
against independent dense sampling, and ``verify``'s bounds (speed, acceleration, turn rate,
a velocity jump at t = 0) and its arguments."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptcot_opt import Aircraft, Limits, ScenarioError, Trajectory, avoid, scenarios, verify
from ptcot_opt.hazards import Traffic, Zone
from ptcot_opt.measures import sampled_clearances
from ptcot_opt.situation import Situation

PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "ci")
H = 300.0
OWN = Aircraft((0.0, 0.0), (100.0, 0.0), 500.0, name="own")


def test_one_intruder_certificate_keeps_the_thesis_terms() -> None:
    enc = scenarios.thesis("5.1", 1)
    plan = avoid(enc, "thesis-position")
    cert = verify(plan.trajectory, enc)
    assert cert.ok and len(cert.hazards) == 1
    h = cert.hazards[0]
    assert h.kind == "intruder" and cert.required_separation == enc.required_separation
    assert cert.min_separation == pytest.approx(h.min_clearance + enc.required_separation)
    assert cert.min_clearance == h.min_clearance == cert.clearance


def test_circle_zone_is_a_stationary_intruder() -> None:
    z = Zone.circle((15_000, 300), 1000, margin=200)
    sit = Situation(OWN, (), [z], horizon=H)
    cert = verify(sit.nominal(), sit)
    still = Aircraft((15_000, 300), (0, 0), 1000 + 200)
    ref = verify(sit.nominal(), still, own_radius=OWN.radius, horizon=H)
    assert cert.hazards[0].violations == ref.violations
    assert cert.min_clearance == pytest.approx(ref.min_separation - ref.required_separation)
    assert math.isnan(cert.min_separation)  # no intruder: the thesis's terms are undefined


def test_traffic_on_a_piecewise_plan_is_certified_on_its_windows() -> None:
    # the intruder turns north at t = 100 s onto the own aircraft's path
    plan = Trajectory.from_waypoints([(10_000, -10_000), (10_000, 0), (10_000, 20_000)], 100.0)
    crossing = Trajectory.from_waypoints([(0, -10_000), (10_000, -10_000), (10_000, 20_000)], 100)
    sit = Situation(OWN, [Traffic(plan, 500, name="plan"), Traffic(crossing, 500)], horizon=H)
    cert = verify(sit.nominal(), sit)
    assert [h.name for h in cert.hazards] == ["plan", "T1"]
    assert not cert.hazards[0].ok  # both at (10 km, 0) at t = 100 s
    assert cert.hazards[0].min_clearance == pytest.approx(-1000.0)
    assert cert.hazards[1].ok  # 100 s behind: at t = 100 s it is at (10 km, -10 km)


# ----------------------------------------------------------------- against sampling
@st.composite
def own_trajectory(draw: st.DrawFn) -> Trajectory:
    n = draw(st.integers(1, 5))
    cuts = sorted({round(draw(st.floats(1.0, H - 1.0)), 3) for _ in range(n - 1)})
    t = [0.0, *cuts, math.inf]
    acc = [(draw(st.floats(-3, 3)), draw(st.floats(-3, 3))) for _ in range(len(t) - 1)]
    return Trajectory.from_controls((0.0, 0.0), (100.0, draw(st.floats(-30, 30))), t[:-1] + [H],
                                    np.array(acc))  # fmt: skip


@st.composite
def hazard_situation(draw: st.DrawFn) -> Situation:
    intruders: list[Aircraft | Traffic] = []
    for _ in range(draw(st.integers(0, 3))):
        pos = (draw(st.floats(0, 30_000)), draw(st.floats(-15_000, 15_000)))
        vel = (draw(st.floats(-150, 150)), draw(st.floats(-150, 150)))
        acc = (draw(st.floats(-2, 2)), draw(st.floats(-2, 2)))
        r = draw(st.floats(100, 1500))
        if draw(st.booleans()):
            intruders.append(Aircraft(pos, vel, r, acc))
        else:
            tt = sorted({round(draw(st.floats(1, H - 1)), 3) for _ in range(2)})
            turns = np.array([acc, (-acc[1], acc[0]), (0.0, 0.0)])[: len(tt) + 1]
            traj = Trajectory.from_controls(pos, vel, [0.0, *tt, H], turns)
            intruders.append(Traffic(traj, r))
    zones: list[Zone] = []
    for _ in range(draw(st.integers(0, 3))):
        cx, cy = draw(st.floats(0, 30_000)), draw(st.floats(-8000, 8000))
        if draw(st.booleans()):
            zones.append(
                Zone.circle((cx, cy), draw(st.floats(200, 4000)), margin=draw(st.floats(0, 200)))
            )
        else:
            n = draw(st.integers(3, 8))
            ang = np.linspace(0, 2 * np.pi, n, endpoint=False) + draw(st.floats(0, 1))
            rad = [draw(st.floats(500, 4000)) for _ in range(n)]
            pts = [
                (cx + r * math.cos(a), cy + r * math.sin(a)) for r, a in zip(rad, ang, strict=True)
            ]
            zones.append(Zone.polygon(pts, margin=draw(st.floats(0, 200))))
    return Situation(OWN, intruders, zones, horizon=H)


@settings(max_examples=60 if PROFILE == "ci" else 2000)
@given(own_trajectory(), hazard_situation())
def test_certificate_agrees_with_dense_sampling(traj: Trajectory, sit: Situation) -> None:
    cert = verify(traj, sit)
    assert len(cert.hazards) == sit.n_hazards
    assert cert.ok == (cert.min_clearance >= 0.0)
    ts = np.linspace(0.0, H, 30_001)
    step = ts[1]
    lip = 2 * 450.0  # bound on the relative speed (m/s): own <= 100+30+900, intruders similar
    for rec, cl in zip(cert.hazards, sampled_clearances(sit, traj, ts), strict=True):
        assert rec.min_clearance <= cl.min() + 1e-6
        assert cl.min() - rec.min_clearance <= lip * step + 1e-6
        covered = np.zeros(ts.size, dtype=bool)
        for lo, hi in rec.violations:
            assert 0.0 <= lo <= hi <= H
            covered |= (ts >= lo) & (ts <= hi)
        assert np.all(cl[~covered] >= -1e-6)
        assert np.all(cl[covered] <= 1e-6)
        assert rec.ok == (not rec.violations)
    if sit.n_hazards:
        assert cert.min_clearance == min(h.min_clearance for h in cert.hazards)


def test_verify_bounds_on_a_dogleg() -> None:
    enc = scenarios.thesis("5.1", 1)
    d = 3700 / math.sqrt(2)
    traj = Trajectory.from_waypoints(
        [
            enc.own.position,
            (-3700, 10_000),
            (-3700 + d, 10_000 + d),
            (-3700 + d + 1340, 10_000 + d),
            (-3700 + 2 * d + 1340, 10_000),
            (10_000, 10_000),
        ],
        enc.v_nom,
    )  # ~Table 5.3 case 1
    cert = verify(traj, enc)
    assert cert.ok and cert.min_separation > 2000.0
    turns = cert.instantaneous_turns
    assert len(turns) == 4
    assert turns[0] == pytest.approx(63.0)
    assert not cert.within_limits
    cert2 = verify(traj, enc, Limits(turn_rate_max=None))
    assert cert2.within_limits


def test_verify_speed_acceleration_and_turn_rate() -> None:
    enc = scenarios.thesis("5.1", 1)
    t = np.array([0.0, 10.0, 20.0, 40.0])
    # accelerate 3 m/s² (over a_max 2) then a coordinated turn at 0.1 rad/s for 20 s
    a = np.array([[3.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    traj = Trajectory.from_controls(enc.own.position, enc.own.velocity, t, a)
    cert = verify(traj, enc, Limits(v_max=120.0))
    bounds = {b.bound: b for b in cert.exceeded}
    assert bounds["a_max"].value == pytest.approx(3.0)
    assert bounds["v_max"].value == pytest.approx(130.0)
    # a constant-acceleration arc: v = (100, 0), a = (0, 10) -> rate 0.1 rad/s at t = 0
    arc = Trajectory.from_controls(enc.own.position, enc.own.velocity, [0.0, 5.0], [[0.0, 10.0]])
    cert3 = verify(arc, enc, Limits(a_max=20.0))
    rate = {b.bound: b for b in cert3.exceeded}["turn_rate_max"]
    assert rate.value == pytest.approx(0.1) and not rate.instantaneous


def test_verify_requires_radius_and_horizon() -> None:
    enc = scenarios.thesis("5.1", 1)
    with pytest.raises(ScenarioError, match="own_radius"):
        verify(enc.nominal(), enc.intruder, horizon=300)
    with pytest.raises(ScenarioError, match="horizon"):
        verify(enc.nominal(), enc.intruder, own_radius=1000)
    cert = verify(enc.nominal(), enc.intruder, own_radius=1000, horizon=300)
    assert cert.violations[0] == pytest.approx((85.857864, 114.142136))
    assert cert.clearance == pytest.approx(-2000.0)


def test_verify_flags_a_velocity_jump_at_t0_and_a_wrong_start() -> None:
    enc = scenarios.thesis("5.1", 1)
    # turn 30° left and speed up at t = 0, then fly straight
    v = (120 * math.cos(math.radians(30)), 120 * math.sin(math.radians(30)))
    traj = Trajectory.from_controls(enc.own.position, v, [0.0, 300.0], [[0.0, 0.0]])
    cert = verify(traj, enc)
    at0 = [b for b in cert.exceeded if b.instantaneous and b.t == 0.0]
    assert {b.bound for b in at0} == {"turn_rate_max", "a_max"}
    # the nominal flight itself has no jump at t = 0
    assert not [b for b in verify(enc.nominal(), enc).exceeded if b.t == 0.0]
    moved = Trajectory.from_controls((0.0, 0.0), enc.own.velocity, [0.0, 300.0], [[0.0, 0.0]])
    with pytest.raises(ScenarioError, match="trajectory: starts at"):
        verify(moved, enc)
