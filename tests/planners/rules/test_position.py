"""thesis-position: Table 5.3, the search, the turn side, properties and errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptcot_opt import (
    Aircraft,
    BackendNotFound,
    Encounter,
    FormulationError,
    Limits,
    ScenarioError,
    Status,
    avoid,
    scenarios,
)
from ptcot_opt.planners.rules.dogleg import setup, turn_side
from ptcot_opt.planners.rules.position import (
    PositionChange,
    ThesisPosition,
    _search,
    position_change,
)

# Table 5.3 as printed: t1, U1, t2, U'2, t3, U'3, t4, U'4 (s, km)
TABLE_5_3 = {
    1: (63.04, (-3.69, 10), 100, (-1.08, 12.61), 113.37, (0.25, 12.61), 150.33, (2.87, 10)),
    2: (68.58, (-3.14, 10), 100, (-0.92, 12.22), 111.36, (0.22, 12.22), 142.78, (2.44, 10)),
    3: (49.61, (-5.04, 10), 100, (-1.48, 13.57), 129.52, (1.48, 13.57), 179.91, (5.04, 10)),
    4: (54.91, (-4.51, 10), 104.51, (-1.01, 13.51), 133.57, (1.90, 13.51), 183.17, (5.41, 10)),
    5: (82.59, (-2.47, 6.14), 104.76, (-2.59, 8.35), 117.75, (-1.72, 9.32), 139.92, (0.49, 9.44)),
}
# Table 5.2: t_a, t_b
TABLE_5_2 = {1: (85.86, 114.14), 2: (87.98, 112.02), 3: (100, 119.51), 4: (104.51, 115),
             5: (104.76, 125.94)}  # fmt: skip
# printed digits that no reading reproduces (REPRODUCTION.md): (case, field, axis)
MISPRINTS = {(1, "U1", 0), (3, "U2p", 1), (3, "U3p", 1), (4, "U2p", 0), (5, "U1", 0)}


def _plan(case: int, **options):
    return avoid(scenarios.thesis("5.1", case), "thesis-position", **options)


def _fields(m: PositionChange):
    return (m.t1, m.U1, m.t2, m.U2p, m.t3, m.U3p, m.t4, m.U4p)


NAMES = ("t1", "U1", "t2", "U2p", "t3", "U3p", "t4", "U4p")


@pytest.mark.parametrize("case", range(1, 6))
def test_table_5_3_with_the_printed_resolution(case):
    """step=0.01 (t1 truncated to 2 dp, t3/t4 from it): every time digit for digit."""
    plan = _plan(case, step=0.01)
    assert plan.status is Status.FEASIBLE
    m = plan.manoeuvre
    assert isinstance(m, PositionChange)
    assert m.side == "left" and m.delta_theta_deg == 45.0
    for name, got, want in zip(NAMES, _fields(m), TABLE_5_3[case], strict=True):
        if name.startswith("t"):
            assert f"{got:.2f}" == f"{want:.2f}", name
        else:
            for ax in (0, 1):
                g = got[ax] / 1000.0
                assert abs(g - want[ax]) <= 0.01 + 1e-9, (name, ax)
                if (case, name, ax) not in MISPRINTS:
                    assert f"{g:.2f}" == f"{want[ax]:.2f}", (name, ax)


@pytest.mark.parametrize("case", range(1, 6))
def test_table_5_3_with_the_eq_4_6_resolution(case):
    """step=1e-4 (the default): t1 truncates to the printed value; all else within ±0.011."""
    m = _plan(case).manoeuvre
    assert isinstance(m, PositionChange)
    want = TABLE_5_3[case]
    assert math.floor(m.t1 * 100) / 100 == pytest.approx(want[0])
    assert m.t2 == pytest.approx(want[2], abs=0.005)
    assert m.t3 == pytest.approx(want[4], abs=0.01)
    assert m.t4 == pytest.approx(want[6], abs=0.012)  # case 1: 150.3188 vs 150.33
    for got, printed in zip((m.U1, m.U2p, m.U3p, m.U4p), want[1::2], strict=True):
        assert np.allclose(np.array(got) / 1000.0, printed, atol=0.01 + 1e-9)


def test_exact_t1_values():
    got = [round(_plan(c).manoeuvre.t1, 4) for c in range(1, 6)]
    assert got == [63.0448, 68.5880, 49.6112, 54.9162, 82.5916]


@pytest.mark.parametrize("case", range(1, 6))
def test_table_5_2_and_t2_rule(case):
    m = _plan(case).manoeuvre
    ta, tb = TABLE_5_2[case]
    assert f"{m.t_a:.2f}" == f"{ta:.2f}" and f"{m.t_b:.2f}" == f"{tb:.2f}"
    # t2 = t_ip (distance 0) in cases 1-2, t_a otherwise
    assert math.isfinite(m.t_ip) == (case in (1, 2))
    assert m.t2 == (m.t_ip if case in (1, 2) else m.t_a)


@pytest.mark.parametrize(("table", "case"), list(scenarios.iter_thesis_cases(("5.1", "5.5"))))
def test_every_thesis_case_certified(table, case):
    enc = scenarios.thesis(table, case)
    plan = avoid(enc, "thesis-position")
    assert plan.status is Status.FEASIBLE and plan.safe
    cert = plan.certificate
    assert cert is not None and cert.ok and not cert.violations
    assert cert.min_separation >= enc.required_separation * (1 - 1e-12)
    # the binding leg is tangent: one grid step from the boundary
    assert cert.min_separation - enc.required_separation < 1.0
    # only the instantaneous turns exceed the limits (the thesis obeys v_min/v_max only)
    assert len(cert.instantaneous_turns) == 4
    assert {b.bound for b in cert.exceeded} == {"turn_rate_max"}


@pytest.mark.parametrize("case", range(1, 6))
def test_branch_and_bound_equals_exhaustive_scan(case):
    enc = scenarios.thesis("5.1", case)
    step = 2e-3
    for dth in (math.radians(45), math.radians(-45), math.radians(20)):
        S = setup(enc, enc.limits, dth)
        latest = min(S.t_a, S.t2)
        res = _search(S, step, 0.0, latest)
        n = np.arange(1, math.ceil(latest / step - 1e-9))
        clear, _ = S.evaluate(n * step)
        want = float(n[clear].max() * step) if clear.any() else None
        assert res.t1 == want
        assert res.evaluated < n.size / 20  # far fewer exact tests than candidates


def test_section_5_2_negative_heading_change():
    """§5.2: with Δθ = -45° case 1 turns at t = 22.77 s and takes longer (Fig 5.6)."""
    right = _plan(1, side="right").manoeuvre
    left = _plan(1).manoeuvre
    assert right.side == "right" and right.delta_theta_deg == -45.0
    assert math.floor(right.t1 * 100) / 100 == 22.77
    assert right.t4 - right.t1 > left.t4 - left.t1
    assert _plan(1, side="right", step=0.01).manoeuvre.t1 == pytest.approx(22.77)


def test_turn_side_rule():
    for c in range(1, 6):
        side, rel, reason = turn_side(scenarios.thesis("5.1", c))
        assert side == "left" and rel > 0 and "left" in reason
    assert turn_side(scenarios.thesis("5.1", 1))[1] == pytest.approx(45.0)
    assert turn_side(scenarios.thesis("5.1", 5))[1] == pytest.approx(20.19, abs=0.01)
    # a UAV flying west with the target ahead on its right (atan(dy/dx) would say +45°)
    uav = Aircraft((10_000, 10_000), (-100, 0), 1000)
    tgt = Aircraft((0, 20_000), (0, -100), 1000)
    side, rel, _ = turn_side(Encounter(uav, tgt, 300))
    assert side == "right" and rel == pytest.approx(-45.0)
    # target exactly on the track line ahead: decided at the closest approach
    tgt2 = Aircraft((10_000, 0), (-50, 10), 1000)
    side2, rel2, reason2 = turn_side(Encounter(Aircraft((0, 0), (100, 0), 1000), tgt2, 300))
    assert rel2 == 0.0 and "closest approach" in reason2 and side2 == "left"


def test_side_best_picks_the_smaller_deviation():
    """The thesis's rule turns left everywhere; right deviates less in cases 3 and 4."""
    dev = {}
    for c in range(1, 6):
        left = _plan(c, side="left").manoeuvre
        right = _plan(c, side="right").manoeuvre
        best = _plan(c, side="best").manoeuvre
        dev[c] = (left.max_deviation, right.max_deviation)
        assert best.side == ("left" if left.max_deviation <= right.max_deviation else "right")
        assert "best" in best.side_reason
    assert [c for c, (lft, rgt) in dev.items() if rgt < lft] == [3, 4]
    assert dev[3] == pytest.approx((3563, 2220), abs=1) and dev[4][1] == pytest.approx(1149, abs=1)


@pytest.mark.parametrize("dth", [30.0, 60.0, 80.0])
def test_other_heading_changes_are_mirror_symmetric(dth):
    """With t2 = t_a (case 3) the return mirrors the departure about the normal at U(t_a)."""
    enc = scenarios.thesis("5.1", 3)
    plan = avoid(enc, "thesis-position", delta_theta_deg=dth)
    assert plan.safe
    m = plan.manoeuvre
    x_a = enc.nominal().position(m.t_a)[0]
    assert m.U1[0] + m.U4p[0] == pytest.approx(2 * x_a, abs=1e-6)
    assert m.U2p[0] + m.U3p[0] == pytest.approx(2 * x_a, abs=1e-6)
    assert m.U4p[1] == pytest.approx(10_000, abs=1e-6)
    assert m.t4 - m.t3 == pytest.approx(m.t2 - m.t1)


def test_too_small_a_heading_change_is_not_found_with_a_reason():
    """15° cannot open the 2 km gap before t_a in case 3: no candidate is clear. A search that
    ends without a plan is not-found, not infeasible (issue 11: infeasible needs a proof)."""
    plan = avoid(scenarios.thesis("5.1", 3), "thesis-position", delta_theta_deg=15.0)
    assert plan.status is Status.NOT_FOUND
    assert "no turn time t1 in [0, 100) s on the left side" in plan.message
    assert plan.stats.extra["candidates"] == 999_999


def test_reaction_time_and_margin():
    enc = scenarios.thesis("5.1", 1)
    assert avoid(enc, "thesis-position", limits=Limits(v_min=50, v_max=200,
                 reaction_time=30.0)).manoeuvre.t1 == pytest.approx(63.0448)  # fmt: skip
    late = avoid(enc, "thesis-position", limits=Limits(reaction_time=70.0))
    assert late.status is Status.NOT_FOUND and "no turn time t1" in late.message
    assert late.trajectory is not None
    # after t_a no turn can help, and that is a proof
    too_late = avoid(enc, "thesis-position", limits=Limits(reaction_time=90.0))
    assert too_late.status is Status.INFEASIBLE and "proof" in too_late.message
    assert "reaction_time=90" in too_late.message
    wide = avoid(enc, "thesis-position", limits=Limits(margin=100.0))
    assert wide.safe and wide.min_separation >= 2100 - 1e-6
    assert wide.manoeuvre.t1 < 63.0448


def test_accelerating_uav_rotates_its_acceleration():
    uav = Aircraft((-10_000, 10_000), (80, 0), 1000, acceleration=(0.2, 0))
    tgt = scenarios.thesis("5.1", 1).intruder
    enc = Encounter(uav, tgt, 300, limits=Limits(v_min=50, v_max=200))
    assert enc.conflict().conflict
    plan = avoid(enc, "thesis-position")
    assert plan.safe
    m = plan.manoeuvre
    tr = plan.trajectory
    for t in (m.t1, m.t2, m.t3, m.t4):  # the speed profile is the nominal one
        before, after = tr.velocity(t - 1e-9), tr.velocity(t)
        assert np.hypot(*after) == pytest.approx(np.hypot(*before), rel=1e-6)
        assert np.hypot(*after) == pytest.approx(80 + 0.2 * t, rel=1e-6)
    assert m.U4p[1] == pytest.approx(10_000, abs=1e-6)  # back on the nominal line
    assert np.allclose(tr.acceleration(0.5 * (m.t1 + m.t2)), 0.2 * np.array(
        [math.cos(math.pi / 4), math.sin(math.pi / 4)]))  # fmt: skip
    curved = enc.replace(own=uav.replace(acceleration=(0.0, 0.1)))
    if curved.conflict().conflict:
        p = avoid(curved, "thesis-position")
        # a limitation of the command, not a proof: not-found, naming it
        assert p.status is Status.NOT_FOUND and "straight nominal path" in p.message


def test_accelerating_intruder_is_tested_exactly():
    enc = scenarios.thesis("5.1", 1)
    tgt = enc.intruder.replace(acceleration=(0.0, 0.4))  # decelerating southbound target
    enc = enc.replace(intruder=tgt)
    plan = avoid(enc, "thesis-position")
    assert plan.status is Status.FEASIBLE
    t = np.linspace(0.0, enc.horizon, 30001)
    d = np.hypot(*(plan.trajectory.position(t) - enc.intruder_trajectory().position(t)).T)
    assert d.min() >= enc.required_separation * (1 - 1e-9)
    assert plan.min_separation - enc.required_separation < 1.0  # tangent, as designed


def test_no_conflict_and_manoeuvre_serialises():
    enc = scenarios.thesis("5.1", 1)
    far = enc.replace(intruder=enc.intruder.replace(position=(50_000, 50_000)))
    assert avoid(far, "thesis-position").status is Status.NO_CONFLICT
    d = _plan(5).manoeuvre.as_dict()
    assert d["kind"] == "position-change" and d["side"] == "left"
    assert "Fig 4.2" in d["side_reason"]
    json.dumps(d, allow_nan=False)


def test_errors():
    enc = scenarios.thesis("5.1", 1)
    with pytest.raises(FormulationError, match="side"):
        avoid(enc, "thesis-position", side="up")
    for bad in (0.0, 90.0, -45.0, "x"):
        with pytest.raises(FormulationError, match="delta_theta_deg"):
            avoid(enc, "thesis-position", delta_theta_deg=bad)
    for bad in (0.0, -1e-4, math.inf):
        with pytest.raises(FormulationError, match="step"):
            avoid(enc, "thesis-position", step=bad)
    # a grid too fine for this encounter is a status, not a bad option (issue 11 item 8)
    fine = avoid(enc, "thesis-position", step=1e-7)
    assert fine.status is Status.NOT_FOUND and "coarser step" in fine.message
    with pytest.raises(FormulationError, match="bogus"):
        avoid(enc, "thesis-position", bogus=1)
    with pytest.raises(BackendNotFound, match="available"):
        avoid(enc, "thesis-positon")
    with pytest.raises(ScenarioError, match="v_min"):
        Limits(v_min=-1.0)
    with pytest.raises(ScenarioError, match="v_min"):
        Limits(v_min=300.0, v_max=200.0)
    with pytest.raises(ScenarioError, match="reaction_time"):
        Limits(reaction_time=math.nan)
    with pytest.raises(ScenarioError, match="limits"):
        avoid(enc, "thesis-position", limits={"v_min": 1})  # type: ignore[arg-type]
    assert ThesisPosition.name == "thesis-position"


@st.composite
def encounters(draw):
    """Random crossing encounters that conflict: the intruder passes near the UAV's path."""
    v_u = draw(st.floats(40, 200))
    hdg = draw(st.floats(-180, 180))
    t_c = draw(st.floats(40, 150))
    v_t = draw(st.floats(20, 200))
    rel = draw(st.floats(20, 340))  # intruder heading relative to the UAV's
    r_u = draw(st.floats(300, 1200))
    r_t = draw(st.floats(300, 1200))
    miss = draw(st.floats(0.0, 0.9)) * (r_u + r_t)
    h = math.radians(hdg)
    u = np.array([math.cos(h), math.sin(h)])
    n = np.array([-u[1], u[0]])
    p_c = v_u * t_c * u + miss * n
    ht = h + math.radians(rel)
    vt = v_t * np.array([math.cos(ht), math.sin(ht)])
    own = Aircraft((0.0, 0.0), tuple(v_u * u), r_u)
    tgt = Aircraft(tuple(p_c - vt * t_c), tuple(vt), r_t)
    return Encounter(own, tgt, 400.0, limits=Limits(v_min=0.5 * v_u, v_max=2 * v_u))


@settings(max_examples=40)
@given(enc=encounters(), side=st.sampled_from(["auto", "left", "right"]))
def test_random_encounters_certified_or_explained(enc, side):
    plan = avoid(enc, "thesis-position", side=side, step=0.01)
    assert plan.status in (Status.FEASIBLE, Status.NOT_FOUND, Status.INFEASIBLE, Status.NO_CONFLICT)
    assert plan.message
    if plan.status is Status.INFEASIBLE:
        assert "proof" in plan.message
        return
    if plan.status is Status.NOT_FOUND:
        assert "no turn time" in plan.message or "straight" in plan.message
        return
    cert = plan.certificate
    assert cert is not None and cert.ok
    # brute-force sampling agrees with the exact certificate
    t = np.linspace(0.0, enc.horizon, 20001)
    d = np.hypot(*(plan.trajectory.position(t) - enc.intruder_trajectory().position(t)).T)
    assert d.min() >= enc.required_separation * (1 - 1e-9)
    assert d.min() >= cert.min_separation * (1 - 1e-9)


@settings(max_examples=15)
@given(
    angle=st.floats(-180, 180),
    shift=st.tuples(st.floats(-5e4, 5e4), st.floats(-5e4, 5e4)),
    case=st.integers(1, 5),
)
def test_rotation_and_translation_invariance(angle, shift, case):
    enc = scenarios.thesis("5.1", case)
    c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
    Rm = np.array([[c, -s], [s, c]])
    b = np.array(shift)

    def move(ac):
        return ac.replace(position=tuple(Rm @ ac.p + b), velocity=tuple(Rm @ ac.v))

    moved = enc.replace(own=move(enc.own), intruder=move(enc.intruder),
                        goal=tuple(Rm @ np.array(enc.goal) + b))  # fmt: skip
    m0 = avoid(enc, "thesis-position", step=0.01).manoeuvre
    m1 = avoid(moved, "thesis-position", step=0.01).manoeuvre
    assert m1.side == m0.side
    assert m1.t1 == pytest.approx(m0.t1, abs=0.0100001)
    if m1.t1 == pytest.approx(m0.t1, abs=1e-9):
        assert np.allclose(Rm @ np.array(m0.U3p) + b, m1.U3p, atol=1e-5)


def test_time_limit_and_work_bound():
    enc = scenarios.thesis("5.1", 1)
    plan = avoid(enc, "thesis-position", time_limit=1e-6)
    assert plan.status is Status.NOT_FOUND and "time limit of 1e-06 s reached" in plan.message
    cut = position_change(enc, enc.limits, side="left", budget=50)
    assert cut.status is Status.NOT_FOUND and cut.stats.iterations <= 50
    assert "work bound of 50 exact tests" in cut.message
