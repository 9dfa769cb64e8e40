"""thesis-speed: the ten thesis cases, the rule (start, stop, increments, limits), the exact
searches against exhaustive scans and sampling, Table 5.4 under reading A, errors, figures."""

from __future__ import annotations

import importlib.util
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptcot_opt import (
    Aircraft,
    Encounter,
    FormulationError,
    Limits,
    Status,
    avoid,
    detect,
    scenarios,
)
from ptcot_opt.certify import verify
from ptcot_opt.planners.rules.pairwise import MAX_ROUNDS
from ptcot_opt.planners.rules.speed import ThesisSpeed
from ptcot_opt.planners.rules.speed_command import SpeedChange, build_trajectory, speed_change
from ptcot_opt.planners.rules.speed_search import allowed_shift, earliest_stop, latest_start
from ptcot_opt.planners.rules.speed_setup import setup, window_min_distance
from speed_crossings import crossing as speed_crossing

CASES = [(t, c) for t in ("5.1", "5.5") for c in range(1, 6)]
ROOT = Path(__file__).resolve().parents[3]


def _script():
    name = "reproduce_speed_tables"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(
            name, ROOT / "benchmarks" / "reproduce_speed_tables.py"
        )
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
    return sys.modules[name]


@pytest.fixture(scope="module")
def plans():
    return {(t, c): avoid(scenarios.thesis(t, c), "thesis-speed") for t, c in CASES}


def _speed(traj, t):
    return np.hypot(*traj.velocity(np.atleast_1d(t)).T)


def _check_profile(enc: Encounter, plan) -> None:
    """The returned trajectory is the three-piece profile its manoeuvre describes."""
    m = plan.manoeuvre
    assert isinstance(m, SpeedChange)
    sign = 1.0 if m.branch == "accelerate" else -1.0
    assert m.v_new == pytest.approx(m.v_old + sign * m.a * (m.t_stop - m.t1), abs=1e-9)
    lo, hi = enc.limits.speed_bounds(enc.v_nom)
    t = np.linspace(0.0, enc.horizon, 3001)
    v = _speed(plan.trajectory, t)
    assert v.min() >= lo - 1e-9 and v.max() <= hi + 1e-9
    # nominal before t1, the constant ±a on [t1, t_stop], v_new after
    before = t[t < m.t1]
    np.testing.assert_allclose(_speed(plan.trajectory, before), enc.v_nom, atol=1e-9)
    mid = t[(t > m.t1) & (t < m.t_stop)]
    np.testing.assert_allclose(
        _speed(plan.trajectory, mid), m.v_old + sign * m.a * (mid - m.t1), atol=1e-7
    )
    after = t[t > m.t_stop]
    np.testing.assert_allclose(_speed(plan.trajectory, after), m.v_new, atol=1e-7)
    # the path does not change: every position is on the nominal track line
    u = enc.own.v / enc.own.speed
    d = plan.trajectory.position(t) - enc.own.p
    np.testing.assert_allclose(d[:, 0] * u[1] - d[:, 1] * u[0], 0.0, atol=1e-6)
    assert np.all(np.diff(d @ u) >= 0.0)  # never flies backwards


# ----------------------------------------------------------------- the ten thesis cases
@pytest.mark.parametrize(("table", "case"), CASES)
def test_thesis_cases_certified(table, case, plans) -> None:
    enc = scenarios.thesis(table, case)
    plan = plans[(table, case)]
    assert plan.status is Status.FEASIBLE, plan.message
    assert plan.safe and plan.certificate.ok
    assert verify(plan.trajectory, enc).ok  # independently of avoid()
    assert plan.min_separation >= enc.required_separation
    assert not plan.certificate.exceeds("v_max") and not plan.certificate.exceeds("v_min")
    _check_profile(enc, plan)
    m = plan.manoeuvre
    assert m.t1 >= enc.limits.reaction_time and m.t1 < m.t_a
    assert m.t2 == m.t_a and m.t3 == m.t_b
    assert m.increments[-1] == m.a and list(m.increments) == [
        float(k) for k in range(1, len(m.increments) + 1)
    ]
    assert m.min_separation_search == pytest.approx(plan.min_separation, abs=1e-6)
    json.dumps(m.as_dict())
    assert plan.stats.backend == "numpy" and plan.stats.iterations >= m.tests > 0


def test_branches_chosen_on_the_thesis_cases(plans) -> None:
    """Table 5.1: acceleration (as §5.3.1). Table 5.5: deceleration where acceleration is ruled
    out (cases 1, 2, 5); in cases 3 and 4 the target is slower (150 m/s) and 250 m/s passes
    before it, so Fig 4.18's rule accelerates there (REPRODUCTION.md, section "speed")."""
    got = {k: p.manoeuvre.branch for k, p in plans.items()}
    want = {("5.1", c): "accelerate" for c in range(1, 6)}
    want |= {("5.5", 1): "decelerate", ("5.5", 2): "decelerate", ("5.5", 5): "decelerate"}
    want |= {("5.5", 3): "accelerate", ("5.5", 4): "accelerate"}
    assert got == want
    for c in (1, 2, 5):  # ruled out with a proof: even 10 m/s² up to v_max cannot pass first
        m = plans[("5.5", c)].manoeuvre
        assert m.rejected.startswith("accelerate: no profile of this branch")
        assert "proof: in the overlap window" in m.rejected
    assert "not tried" in plans[("5.1", 1)].manoeuvre.rejected


@pytest.mark.parametrize(
    ("case", "clear"), [(1, False), (2, False), (3, True), (4, True), (5, False)]
)
def test_why_acceleration_is_or_is_not_possible_in_table_5_5(case, clear) -> None:
    """Independent of the planner: flying v_max = 250 m/s from t = 0 (the most an acceleration
    within the limits can do) conflicts in cases 1, 2, 5 and clears in cases 3, 4."""
    enc = scenarios.thesis("5.5", case)
    fast = enc.own.replace(velocity=tuple(enc.own.v / enc.own.speed * 250.0))
    assert (not detect(fast, enc.intruder, enc.horizon).conflict) is clear


@pytest.mark.parametrize("case", range(1, 6))
def test_deceleration_command_on_table_5_5(case) -> None:
    """The command §5.3.2 demonstrates (Table 5.7): deceleration works in every case."""
    enc = scenarios.thesis("5.5", case)
    plan = avoid(enc, "thesis-speed", branch="decelerate")
    assert plan.safe, plan.message
    m = plan.manoeuvre
    assert m.branch == "decelerate" and m.v_new < 200.0 and m.delay > 0.0
    assert m.rejected == "accelerate: not tried (branch='decelerate' requested)"
    _check_profile(enc, plan)


def test_deceleration_on_table_5_1_needs_the_whole_speed_range() -> None:
    """§5.3.2 calls deceleration 'not suitable' for Table 5.1. With v_min = 50 m/s it does
    clear every case, but only by slowing to v_min (half the speed) and arriving more than
    two minutes late; acceleration is chosen first anyway (Fig 4.18)."""
    for case in range(1, 6):
        plan = avoid(scenarios.thesis("5.1", case), "thesis-speed", branch="decelerate")
        assert plan.safe, plan.message
        m = plan.manoeuvre
        assert m.v_new == pytest.approx(50.0, abs=1e-3) and m.delay > 130.0


# ----------------------------------------------------------------- the rule
def _setup(table: str, case: int, limits: Limits | None = None):
    enc = scenarios.thesis(table, case)
    S = setup(enc, limits or enc.limits)
    assert not isinstance(S, str)
    return enc, S


@pytest.mark.parametrize(("table", "case"), [("5.1", 1), ("5.1", 3), ("5.1", 5), ("5.5", 5)])
def test_start_is_the_latest_and_stop_the_earliest_on_the_grid(table, case, plans) -> None:
    enc, S = _setup(table, case)
    m = plans[(table, case)].manoeuvre
    sign = 1.0 if m.branch == "accelerate" else -1.0
    acc = sign * m.a
    dv = (S.v_hi - S.V) if sign > 0 else (S.V - S.v_lo)
    step = m.step
    # t1 clear with the saturating profile, t1 + step not (exact test of the certificate)
    for t1, ok in ((m.t1, True), (m.t1 + step, False)):
        traj = build_trajectory(enc, S, t1, min(t1 + dv / m.a, enc.horizon), acc)
        assert verify(traj, enc).ok is ok
    # t_stop clear, one step earlier not (unless t_stop is the saturation time)
    assert verify(build_trajectory(enc, S, m.t1, m.t_stop, acc), enc).ok
    assert not verify(build_trajectory(enc, S, m.t1, m.t_stop - step, acc), enc).ok
    # every smaller increment has no clear start at all
    for a in m.increments[:-1]:
        t1, _ = latest_start(S, sign * a, dv, step, 0.0, S.t_a)
        assert t1 is None


@pytest.mark.parametrize(
    ("table", "case", "sign"), [("5.1", 1, 1), ("5.1", 4, 1), ("5.5", 1, -1), ("5.5", 3, -1)]
)
def test_branch_and_bound_equals_the_exhaustive_scan(table, case, sign) -> None:
    """On a 0.01 s grid: the latest clear start and the earliest clear stop by testing every
    candidate equal the branch and bound's."""
    _, S = _setup(table, case)
    step = 0.01
    dv = (S.v_hi - S.V) if sign > 0 else (S.V - S.v_lo)
    for a in (1.0, 2.0):
        acc = sign * a
        t1, found = latest_start(S, acc, dv, step, 0.0, S.t_a)
        n = np.arange(0, math.ceil(S.t_a / step - 1e-9))
        cand = n * step
        clear, _, _ = S.evaluate(cand, cand + dv / a, acc)
        if not clear.any():
            assert t1 is None
            continue
        assert t1 == pytest.approx(cand[clear].max(), abs=1e-12)
        assert found.evaluated < cand.size
        t_stop, _ = earliest_stop(S, acc, dv, t1, step)
        t_last = min(t1 + dv / a, S.H)
        stops = np.minimum(
            t1 + np.arange(1, math.ceil((t_last - t1) / step - 1e-9) + 1) * step, t_last
        )
        ok, _, _ = S.evaluate(np.full(stops.size, t1), stops, acc)
        assert t_stop == pytest.approx(stops[ok].min(), abs=1e-12)


def test_window_minimum_against_dense_sampling() -> None:
    rng = np.random.default_rng(7)
    m = 400
    P = rng.normal(0.0, 3000.0, (m, 2))
    V = rng.normal(0.0, 150.0, (m, 2))
    A = rng.normal(0.0, 2.0, (m, 2)) * (rng.random((m, 1)) < 0.7)
    T = rng.uniform(1.0, 120.0, m)
    d, tm = window_min_distance(P, V, A, T)
    s = np.linspace(0.0, 1.0, 20001)
    tau = s[None, :] * T[:, None]
    x = P[:, :1] + V[:, :1] * tau + 0.5 * A[:, :1] * tau * tau
    y = P[:, 1:] + V[:, 1:] * tau + 0.5 * A[:, 1:] * tau * tau
    dense = np.hypot(x, y).min(axis=1)
    assert np.all(d <= dense + 1e-9)  # the exact minimum is never above a sample
    # and a sample is within half a spacing times the largest relative speed of it
    vmax = np.hypot(*V.T) + np.hypot(*A.T) * T
    assert np.all(dense - d <= vmax * T / 20000 / 2 + 1e-9)
    at = np.hypot(
        P[:, 0] + V[:, 0] * tm + 0.5 * A[:, 0] * tm * tm,
        P[:, 1] + V[:, 1] * tm + 0.5 * A[:, 1] * tm * tm,
    )
    np.testing.assert_allclose(at, d, rtol=1e-12, atol=1e-9)


def test_search_test_agrees_with_the_detection_core() -> None:
    """S.evaluate's clear flag equals the exact detection on the built trajectory."""
    enc, S = _setup("5.1", 2)
    rng = np.random.default_rng(3)
    t1 = rng.uniform(0.0, S.t_a, 200)
    t_stop = t1 + rng.uniform(0.0, 100.0, 200)
    clear, dmin, _ = S.evaluate(t1, t_stop, 1.0)
    for k in range(200):
        c = detect(build_trajectory(enc, S, t1[k], t_stop[k], 1.0), enc.intruder_trajectory(),
                   enc.horizon, separation=S.R)  # fmt: skip
        assert (not c.conflict) is bool(clear[k])
        assert c.min_separation == pytest.approx(dmin[k], abs=1e-6)
    assert clear.any() and not clear.all()


def test_reaction_time_is_respected() -> None:
    enc = scenarios.thesis("5.1", 3)
    free = avoid(enc, "thesis-speed").manoeuvre
    late = avoid(enc, "thesis-speed", limits=enc.limits.replace(reaction_time=80.0))
    assert late.safe, late.message
    m = late.manoeuvre
    assert free.t1 < 80.0 <= m.t1
    assert m.a > free.a  # the later start needs a larger increment


def test_speed_held_at_the_limit() -> None:
    """Table 5.1 case 5 needs a = 3 m/s² and 200 m/s (v_max), where the speed is held."""
    enc = scenarios.thesis("5.1", 5)
    plan = avoid(enc, "thesis-speed")
    m = plan.manoeuvre
    assert m.a == 3.0 and m.increments == (1.0, 2.0, 3.0)
    assert m.at_limit and m.v_new == m.v_limit == 200.0
    assert _speed(plan.trajectory, 200.0)[0] == pytest.approx(200.0)
    # with a higher v_max the same rule accelerates further instead of failing
    higher = avoid(enc, "thesis-speed", limits=enc.limits.replace(v_max=400.0))
    assert higher.safe and higher.manoeuvre.v_new > 200.0


def test_margin_is_kept() -> None:
    enc = scenarios.thesis("5.1", 1)
    plan = avoid(enc, "thesis-speed", limits=enc.limits.replace(margin=300.0))
    assert plan.safe and plan.min_separation >= 2300.0 - 1e-6


def test_intruder_acceleration_is_handled_exactly() -> None:
    own = Aircraft((-10_000.0, 10_000.0), (100.0, 0.0), 1000.0)
    intr = Aircraft((0.0, 20_000.0), (0.0, -80.0), 1000.0, acceleration=(0.0, -0.2))
    enc = Encounter(own, intr, horizon=300.0, limits=Limits(v_min=50.0, v_max=200.0))
    assert enc.conflict().conflict
    plan = avoid(enc, "thesis-speed")
    assert plan.safe, plan.message
    _check_profile(enc, plan)


# ----------------------------------------------------------------- infeasible and errors
def test_infeasible_messages() -> None:
    enc = scenarios.thesis("5.1", 1)
    plan = avoid(enc, "thesis-speed", limits=Limits(v_min=99.0, v_max=101.0))
    assert plan.status is Status.INFEASIBLE and not plan.safe
    # issue 11: infeasible only with a proof, the reachable envelope of each branch
    assert "accelerate: no profile of this branch" in plan.message
    assert "decelerate: no profile of this branch" in plan.message
    assert plan.message.count("proof: in the overlap window") == 2
    assert "v_max=101" in plan.message and "v_min=99" in plan.message
    plan = avoid(enc, "thesis-speed", limits=Limits(v_min=50.0, v_max=100.0), branch="accelerate")
    assert plan.status is Status.INFEASIBLE
    assert "already at or beyond v_max=100" in plan.message
    plan = avoid(enc, "thesis-speed", limits=enc.limits.replace(reaction_time=86.0))
    assert plan.status is Status.INFEASIBLE
    assert "not after reaction_time=86" in plan.message
    own = enc.own.replace(acceleration=(0.5, 0.0))
    plan = avoid(enc.replace(own=own), "thesis-speed")
    # a limitation of the command, not a proof (issue 11): not-found, naming it
    assert plan.status is Status.NOT_FOUND and "constant-velocity" in plan.message
    assert "not handled" in plan.message


def _near_tangent_head_on() -> Encounter:
    """issue 11 item 2: parallel tracks 2000·(1 - 1e-7) m apart, head-on, radii 1000 m: the
    circles overlap by 0.2 mm at the pass. No speed profile can avoid it; the old search
    tested every one of the 10^6 start times for each increment and branch (170 s)."""
    own = Aircraft((0.0, 0.0), (100.0, 0.0), 1000.0)
    intr = Aircraft((20_000.0, 2000.0 * (1.0 - 1e-7)), (-100.0, 0.0), 1000.0)
    return Encounter(own, intr, 300.0)


def test_near_tangent_head_on_is_proven_infeasible_quickly() -> None:
    enc = _near_tangent_head_on()
    assert enc.conflict().conflict
    t0 = time.perf_counter()
    plan = avoid(enc, "thesis-speed")
    assert time.perf_counter() - t0 < 5.0  # generous: it used to take 170 s
    assert plan.status is Status.INFEASIBLE, plan.message
    assert plan.message.count("proof: in the overlap window") == 2  # one per branch
    # the proof is true: a dense family of speed changes all conflict
    S = setup(enc, enc.limits)
    for sign, dv in ((1.0, S.v_hi - S.V), (-1.0, S.V - S.v_lo)):
        for a in (1.0, 10.0):
            t1 = np.linspace(0.0, S.t_a - 1e-3, 2001)
            clear, _, _ = S.evaluate(t1, t1 + dv / a, sign * a)
            assert not clear.any()


def test_near_tangent_pass_rules_out_neighbours() -> None:
    """Overtaking on tracks 2000·(1 - 1e-9) m apart: a plan exists (slow to 95 m/s). Every
    unsafe candidate misses by 2 µm, but the exclusion bound uses sqrt(R² - dmin²) across
    the track (a 9 cm along-track shift), so the search stays small."""
    own = Aircraft((0.0, 0.0), (100.0, 0.0), 1000.0)
    intr = Aircraft((5000.0, 2000.0 * (1.0 - 1e-9)), (95.0, 0.0), 1000.0)
    enc = Encounter(own, intr, 1400.0)
    t0 = time.perf_counter()
    plan = avoid(enc, "thesis-speed")
    assert time.perf_counter() - t0 < 5.0
    assert plan.safe and plan.manoeuvre.branch == "decelerate", plan.message
    assert plan.stats.iterations < 5000
    assert "proof" in plan.manoeuvre.rejected  # acceleration cannot pass first


def test_allowed_shift_is_the_exact_chord() -> None:
    R = 2000.0
    dmin = np.array([1999.0, 1999.0, 1500.0])
    along = np.array([0.0, 1999.0, 300.0])
    D = allowed_shift(R, dmin, along, 0.0)
    assert D[0] == pytest.approx(math.sqrt(R * R - 1999.0**2))  # across the track
    assert D[1] == pytest.approx(1.0)  # along the track: the margin
    cross = math.sqrt(1500.0**2 - 300.0**2)  # the shifted point is on the circle
    assert math.hypot(300.0 + D[2], cross) == pytest.approx(R)


def test_time_limit_is_honoured() -> None:
    enc = scenarios.thesis("5.1", 1)
    t0 = time.perf_counter()
    plan = avoid(enc, "thesis-speed", time_limit=1e-6)
    assert time.perf_counter() - t0 < 5.0
    assert plan.status is Status.NOT_FOUND
    assert "time limit of 1e-06 s reached" in plan.message and "no proof" in plan.message


def test_work_is_bounded() -> None:
    enc = scenarios.thesis("5.1", 1)
    plan = speed_change(enc, enc.limits, branch="accelerate", budget=100)
    assert plan.status is Status.NOT_FOUND and plan.stats.iterations <= 100
    assert "work bound of 100 exact tests" in plan.message
    # a bound met after a clear start was found: a safe plan that says it is not the rule's
    full = speed_change(enc, enc.limits, branch="accelerate")
    cut = speed_change(enc, enc.limits, branch="accelerate", budget=full.stats.iterations - 1)
    if cut.status is Status.FEASIBLE:
        assert "not proven the rule's" in cut.message
    else:
        assert cut.status is Status.NOT_FOUND


def test_increment_cap() -> None:
    enc = scenarios.thesis("5.1", 5)
    plan = avoid(enc, "thesis-speed", branch="accelerate", a_cap=2.0)
    assert plan.status is Status.INFEASIBLE  # proven: even 2 m/s² to v_max is too slow
    assert "increments up to 2 m/s²" in plan.message and "proof" in plan.message
    S = setup(enc, enc.limits)  # the search agrees with the proof
    for a in (1.0, 2.0):
        assert latest_start(S, a, S.v_hi - S.V, 1e-2, 0.0, S.t_a)[0] is None
    half = avoid(enc, "thesis-speed", a_step=0.5, a_cap=4.0)
    assert half.safe
    assert half.manoeuvre.increments == (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
    assert half.stats.extra["increments_tried"] == [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]


def test_the_increments_end_at_the_limits_bound_when_asked() -> None:
    """accel_bound="limits": Limits is the one source of the acceleration bound (issue 31,
    item 3). The default keeps the thesis's unbounded rule (T5.1 case 5 accelerates at 3 m/s²,
    above a_max = 2 m/s², and the certificate says so)."""
    enc = scenarios.thesis("5.1", 5)
    thesis = avoid(enc, "thesis-speed")
    assert thesis.manoeuvre.a == 3.0 and [b.bound for b in thesis.certificate.exceeded] == ["a_max"]
    bounded = avoid(enc, "thesis-speed", accel_bound="limits")
    assert bounded.manoeuvre.increments[-1] <= enc.limits.a_max
    assert bounded.safe and not bounded.certificate.exceeded
    same = avoid(enc, "thesis-speed", a_cap=2.0)  # = a_max: the same increments, the same plan
    assert (bounded.status, bounded.message) == (same.status, same.message)
    np.testing.assert_array_equal(bounded.trajectory.a, same.trajectory.a)
    np.testing.assert_array_equal(bounded.trajectory.t, same.trajectory.t)
    # a_cap only narrows the limits' bound: 5 m/s² is not tried under a_max = 2 m/s²
    wide = avoid(enc, "thesis-speed", accel_bound="limits", a_cap=5.0, branch="accelerate")
    assert wide.status is Status.INFEASIBLE and "increments up to 2 m/s²" in wide.message
    narrow = avoid(enc, "thesis-speed", accel_bound="limits", a_cap=1.0, branch="decelerate")
    assert narrow.manoeuvre.increments == (1.0,)
    # the along-track bound a_long_max binds below a_max
    lim = enc.limits.replace(a_max=4.0, a_long_max=1.5)
    long = avoid(enc, "thesis-speed", limits=lim, accel_bound="limits", a_step=0.5)
    assert max(long.manoeuvre.increments) <= 1.5 and not long.certificate.exceeded
    # no increment fits under the bound: the option is refused, naming it
    with pytest.raises(FormulationError, match=r"a_step: 3 m/s² is above .* a_max=2"):
        avoid(enc, "thesis-speed", accel_bound="limits", a_step=3.0)
    with pytest.raises(FormulationError, match="a_step: .* exceeds 1000 increments"):
        avoid(enc, "thesis-speed", accel_bound="limits", a_step=1e-3)


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("accel_bound", "bank"),
        ("branch", "sideways"),
        ("a_step", 0.0),
        ("a_step", -1.0),
        ("a_step", True),
        ("a_cap", 0.5),
        ("a_cap", 5000.0),
        ("a_cap", "big"),
        ("step", math.nan),
        ("order", "decelerate-first"),
    ],
)
def test_bad_options_raise_formulation_error(option, value) -> None:
    with pytest.raises(FormulationError, match=option if option != "a_cap" else "a_cap"):
        avoid(scenarios.thesis("5.1", 1), "thesis-speed", **{option: value})


def test_a_grid_too_fine_for_the_encounter_is_a_status_not_an_error() -> None:
    """issue 11 item 8: step=1e-9 s is a valid option; 8.6e10 start candidates before t_a are
    more than the search takes, so the plan says so (no FormulationError)."""
    plan = avoid(scenarios.thesis("5.1", 1), "thesis-speed", step=1e-9)
    assert plan.status is Status.NOT_FOUND and "coarser step" in plan.message


def test_speed_change_rejects_an_unknown_branch() -> None:
    enc = scenarios.thesis("5.1", 1)
    with pytest.raises(FormulationError, match="branch"):
        speed_change(enc, enc.limits, branch="auto")


def test_planner_object_and_defaults() -> None:
    p = ThesisSpeed()
    assert p.name == "thesis-speed"
    assert dict(p.options) == {
        "branch": "auto",
        "a_step": 1.0,
        "accel_bound": "none",  # the thesis: no acceleration bound, increments up to 10 m/s²
        "a_cap": None,
        "step": 1e-4,
        "max_rounds": MAX_ROUNDS,  # the pairwise loop's bound, for situations
        "time_limit": 10.0,
    }
    plan = avoid(scenarios.thesis("5.1", 4), p)
    assert plan.safe and plan.method == "thesis-speed"


# ----------------------------------------------------------------- properties
def _limits(draw, v_own: float) -> Limits:
    return Limits(
        v_min=draw(st.floats(0.2, 0.9)) * v_own,
        v_max=draw(st.floats(1.1, 2.0)) * v_own,
        reaction_time=draw(st.sampled_from([0.0, 5.0, 20.0])),
    )


def crossing() -> st.SearchStrategy[Encounter]:
    return speed_crossing(
        angle=(30.0, 150.0), radius=(300.0, 1000.0), t_cross=(40.0, 120.0), limits=_limits
    )


@settings(max_examples=25)
@given(crossing())
def test_random_crossings_against_sampling(enc) -> None:
    if not enc.conflict().conflict:
        return
    plan = avoid(enc, "thesis-speed", step=1e-3)
    if plan.status is Status.NOT_FOUND:
        assert "no start t1" in plan.message
        return
    if plan.status is Status.INFEASIBLE:
        assert plan.message.count("proof") == 2  # one per branch
        # the proof agrees with the search: no increment has a clear start on a 0.01 s grid
        S = setup(enc, enc.limits)
        t_min = enc.limits.reaction_time
        for sign, dv in ((1.0, S.v_hi - S.V), (-1.0, S.V - S.v_lo)):
            for a in (1.0, 4.0, 10.0):
                if t_min < S.t_a:
                    assert latest_start(S, sign * a, dv, 1e-2, t_min, S.t_a)[0] is None
        return
    assert plan.safe, plan.message
    _check_profile(enc, plan)
    m = plan.manoeuvre
    assert m.t1 >= enc.limits.reaction_time
    t = np.linspace(0.0, enc.horizon, 50_001)
    d = np.hypot(*(plan.trajectory.position(t) - enc.intruder_trajectory().position(t)).T)
    assert d.min() >= enc.required_separation - 1e-6
    # latest start: one grid step later is not clear (the exact certificate says so)
    S = setup(enc, enc.limits)
    sign = 1.0 if m.branch == "accelerate" else -1.0
    dv = (S.v_hi - S.V) if sign > 0 else (S.V - S.v_lo)
    t1 = m.t1 + m.step
    if t1 < S.t_a:
        later = build_trajectory(enc, S, t1, min(t1 + dv / m.a, enc.horizon), sign * m.a)
        assert not verify(later, enc).ok


# ----------------------------------------------------------------- Table 5.4 / 5.7 readings
@pytest.mark.parametrize(
    ("case", "printed"), [(c, scenarios.THESIS_NEW_SPEEDS[("5.1", c)]) for c in (1, 2, 3, 4)]
)
def test_table_5_4_under_reading_a(case, printed) -> None:
    r = _script().reading_a(case)
    assert r.printed == printed
    assert abs(r.v_new - printed) <= 0.01
    assert r.min_separation == pytest.approx(
        scenarios.thesis("5.1", case).required_separation, abs=1e-3
    )


def test_table_5_4_case_5_is_a_known_mismatch() -> None:
    r = _script().reading_a(5)
    assert r.v_new == pytest.approx(202.659, abs=0.005)
    assert abs(r.error) > 20.0  # recorded in REPRODUCTION.md: not reproducible


@pytest.mark.slow
def test_table_5_7_under_the_mirrored_reading() -> None:
    mod = _script()
    got = {k: mod.reading_a_mirrored(k).v_new for k in range(1, 6)}
    assert abs(got[1] - 167.70) <= 0.01 and abs(got[2] - 175.56) <= 0.02
    assert all(abs(got[k] - mod.PRINTED_57[k]) > 1.0 for k in (3, 4, 5))


def test_planner_thesis_reading_is_the_mean_speed_to_t_a(plans) -> None:
    """v_thesis is reading A's quantity measured on the planner's own (true-kinematics)
    profile: the mean speed over [t1, t_a] (acceleration), [t1, t_cross] (deceleration)."""
    for (table, case), plan in plans.items():
        enc = scenarios.thesis(table, case)
        m = plan.manoeuvre
        u = enc.own.v / enc.own.speed
        s = (plan.trajectory.position(np.array([m.t1, m.t_read])) - enc.own.p) @ u
        assert m.t_read == (m.t_a if m.branch == "accelerate" else m.t_cross)
        assert m.v_thesis == pytest.approx((s[1] - s[0]) / (m.t_read - m.t1), rel=1e-9)
        if m.branch == "accelerate" and m.t_stop >= m.t_a:
            assert m.v_thesis == pytest.approx(m.v_old + 0.5 * m.a * (m.t_a - m.t1), rel=1e-12)


# ----------------------------------------------------------------- figures
def test_speed_figures(tmp_path, plans) -> None:
    from ptcot_opt.plotting import plot_plan, plot_speed_profile

    enc = scenarios.thesis("5.5", 1)
    plan = plans[("5.5", 1)]
    ax = plot_speed_profile(enc, {"thesis-speed": plan})
    ys = [ln.get_ydata() for ln in ax.get_lines()]
    assert any(np.allclose(np.min(y), plan.manoeuvre.v_new) for y in ys if len(y) > 10)
    labels = [t.get_text() for t in ax.texts]
    assert any(x.startswith("U1 (start)") for x in labels)
    out = tmp_path / "speed.png"
    fig = plot_plan(enc, plan, out, speed=True, dpi=40)
    assert out.stat().st_size > 5_000 and len(fig.axes) == 3
    assert len(plot_plan(enc, plan).axes) == 2  # the default is unchanged
    ax = plot_speed_profile(enc, plan, limits=Limits(v_min=120.0, v_max=230.0))
    assert any("v_max = 230" in t for t in ax.get_legend_handles_labels()[1])
