"""The certificate over every hazard (intruders, Traffic, circle and polygon zones) against
independent dense sampling, and the Situation model around it."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptcot_opt import (
    Aircraft,
    Encounter,
    Limits,
    ScenarioError,
    Trajectory,
    avoid,
    scenarios,
    verify,
)
from ptcot_opt.hazards import Traffic, Zone
from ptcot_opt.measures import sampled_clearances
from ptcot_opt.situation import Situation, conflicts

PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "ci")
H = 300.0
OWN = Aircraft((0.0, 0.0), (100.0, 0.0), 500.0, name="own")


# ----------------------------------------------------------------- the model
def test_situation_names_and_single_intruder_access() -> None:
    a = Aircraft((10_000, -5000), (0, 100), 500)
    b = Aircraft((20_000, 5000), (0, -100), 500, name="B")
    z = Zone.circle((15_000, 0), 1000)
    sit = Situation(OWN, [a, b, a], [z, Zone.polygon([(0, 5e3), (1e3, 5e3), (0, 6e3)], name="P")],
                    horizon=H)  # fmt: skip
    assert sit.hazard_names == ("T0", "B", "T2", "Z0", "P")
    assert sit.n_hazards == 5 and not sit.single
    with pytest.raises(ScenarioError, match="intruder: this situation has 3 intruders"):
        _ = sit.intruder
    enc = Encounter(OWN, a, H)
    assert isinstance(enc, Situation) and enc.single and enc.intruder is a
    assert enc.required_separation == 1000.0
    assert enc.replace(horizon=100.0).horizon == 100.0
    assert isinstance(enc.replace(horizon=100.0), Encounter)
    with pytest.raises(ScenarioError, match="intruders\\[1\\]: expected an Aircraft or a Traffic"):
        Situation(OWN, [a, "b"], horizon=H)  # type: ignore[list-item]
    with pytest.raises(ScenarioError, match="zones\\[0\\]: expected a Zone"):
        Situation(OWN, [a], [(0, 0)], horizon=H)  # type: ignore[list-item]
    with pytest.raises(ScenarioError, match="horizon: must be > 0"):
        Situation(OWN, [a], horizon=-1)


def test_encounter_keeps_its_positional_order() -> None:
    a = Aircraft((10_000, -5000), (0, 100), 500)
    enc = Encounter(OWN, a, 250, Limits(a_max=3))
    assert (enc.own, enc.intruder, enc.horizon, enc.limits.a_max) == (OWN, a, 250, 3)
    with pytest.raises(AttributeError):
        enc.horizon = 5  # type: ignore[misc]


def test_conflicts_are_sorted_by_the_start_of_the_loss() -> None:
    late = Aircraft((20_000, -20_000), (0, 100), 500, name="late")
    early = Aircraft((8000, -8000), (0, 100), 500, name="early")
    zone = Zone.polygon([(14e3, -1e3), (16e3, -1e3), (16e3, 1e3), (14e3, 1e3)], name="box")
    far = Zone.circle((0, 50_000), 1000, name="far")
    sit = Situation(OWN, [late, early], [zone, far], horizon=H)
    got = conflicts(sit)
    assert [c.name for c in got] == ["early", "box", "late"]
    assert [c.kind for c in got] == ["intruder", "zone", "intruder"]
    box = got[1]
    # the own aircraft (radius 500) reaches x = 13 500 m at t = 135 s and leaves at 165 s
    assert box.intervals == (pytest.approx((135.0, 165.0)),)
    assert box.min_clearance == pytest.approx(-1000.0 - 500.0)  # 1 km deep, minus its radius
    assert sit.conflicts() == got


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
