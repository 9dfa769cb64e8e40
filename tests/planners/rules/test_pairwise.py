"""The thesis's commands applied pairwise and iterated over situations (issue 13).

thesis-position, thesis-speed, thesis and thesis-position-smooth on the built-in situations:
every plan that claims safety is certified by the exact certificate against every hazard; the
record lists the conflicts resolved, in order, with their commands; the loop's moves (resolve,
modify, backtrack, re-time, the revised side and angle) on known cases; the loop's bound and
time limit; Traffic intruders; the models of the zones; and no false proof.
"""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptcot_opt import (
    Aircraft,
    Limits,
    Situation,
    Status,
    Trajectory,
    avoid,
    scenarios,
    verify,
)
from ptcot_opt.detection import detect
from ptcot_opt.hazards import Traffic, Zone
from ptcot_opt.planners.rules.dogleg import build, setup_problem
from ptcot_opt.planners.rules.pairwise import MAX_ROUNDS, PairwiseResolution
from ptcot_opt.planners.rules.position import PositionChange
from ptcot_opt.planners.rules.speed_command import SpeedChange
from ptcot_opt.planners.rules.speed_proof import speed_profile_proof
from ptcot_opt.planners.rules.targets import Problem, situation_targets
from ptcot_opt.suites import random_multi, super_conflict, zones_suite

ZONES = {s.name: s for s in zones_suite()}
RULES = ("thesis-position", "thesis-speed", "thesis")
COMMANDS = {
    "thesis-position": {"position-change"},
    "thesis-speed": {"accelerate", "decelerate"},
    "thesis": {"position-change", "accelerate", "decelerate"},
}
BUILT_IN = [*zones_suite(), super_conflict(4), super_conflict(8), *random_multi(8, 0)]


def _check_record(plan, situation, method) -> None:
    """What every plan of the loop must satisfy."""
    man = plan.manoeuvre
    if plan.status.safe:
        cert = verify(plan.trajectory, situation)
        assert cert.ok and plan.certificate is not None and plan.certificate.ok
        assert len(cert.hazards) == situation.n_hazards
    if plan.status is Status.INFEASIBLE:
        assert "proof" in plan.message
    if not isinstance(man, PairwiseResolution):
        return
    assert 1 <= man.rounds <= man.max_rounds == MAX_ROUNDS
    assert [e.round for e in man.events] == sorted(e.round for e in man.events)
    assert man.events[0].action == "resolve"
    names = situation.hazard_names
    for k, r in enumerate(man.resolutions):
        assert r.order == k + 1 and r.command in COMMANDS[method]
        assert names[r.index] == r.hazard and r.hazard in r.clears
        assert r.t_in >= r.t_start  # the conflict it resolves starts after it can act
        assert r.t_start < r.t_end or math.isinf(r.t_end) or r.t_end > situation.horizon
        if k:  # in flight order: each step starts where the one before ended
            prev = man.resolutions[k - 1]
            assert r.t_start == prev.t_end
        inner = r.manoeuvre
        assert isinstance(inner, PositionChange if r.command == "position-change" else SpeedChange)
        assert inner.t0 == r.t_start and inner.hazard == r.timed_by
    if plan.status.safe:
        assert man.resolutions and man.events[-1].ok
        # every nominal conflict is cleared, and the first one resolved is the earliest
        first = situation.conflicts()[0]
        assert man.resolutions[0].hazard == first.name or man.resolutions[0].revisions


@pytest.mark.parametrize("method", RULES)
@pytest.mark.parametrize("situation", BUILT_IN, ids=lambda s: s.name)
def test_built_in_situations_certified_and_recorded(method, situation) -> None:
    plan = avoid(situation, method)
    assert plan.status in (Status.FEASIBLE, Status.NOT_FOUND, Status.INFEASIBLE), plan.message
    _check_record(plan, situation, method)


def test_the_zones_suite_success() -> None:
    """The dog-leg certifies every situation of the zones suite (polygons by their enclosing
    circles, revised side and angle); the speed change only those it can pass in line."""
    suite = zones_suite()
    assert all(avoid(s, "thesis-position").safe for s in suite)
    speed = {s.name: avoid(s, "thesis-speed") for s in suite}
    assert {k for k, p in speed.items() if p.safe} == {"corridor", "notch"}
    assert speed["gate"].status is Status.INFEASIBLE  # proven: a head-on intruder on the path


# ----------------------------------------------------------------- the loop's moves
def test_conflicts_resolved_one_after_the_other() -> None:
    """Three conflicts, three dog-legs: each planned from where the previous one rejoined."""
    sit = random_multi(3, 0)[2]
    plan = avoid(sit, "thesis-position")
    man = plan.manoeuvre
    assert plan.safe and isinstance(man, PairwiseResolution)
    assert [r.hazard for r in man.resolutions] == ["T1", "T4", "T0"]
    assert [e.action for e in man.events] == ["resolve"] * 3
    assert all(r.revisions == 0 and r.clears == (r.hazard,) for r in man.resolutions)
    assert man.resolutions[0].t_start == 0.0
    # the record serialises
    d = man.as_dict()
    assert d["kind"] == "pairwise" and len(d["resolutions"]) == 3
    assert d["resolutions"][1]["manoeuvre"]["kind"] == "position-change"


def test_an_induced_conflict_modifies_the_step() -> None:
    """gate: the dog-leg round the head-on intruder turns into the left circle; the step is
    planned again, clear of both (one revision), and no second step is needed."""
    plan = avoid(ZONES["gate"], "thesis-position")
    man = plan.manoeuvre
    assert plan.safe and len(man.resolutions) == 1
    r = man.resolutions[0]
    assert r.hazard == "head-on" and r.clears == ("head-on", "left") and r.revisions == 1
    assert [(e.action, e.hazard) for e in man.events] == [
        ("resolve", "head-on"),
        ("modify", "left"),
    ]


def _long_wall() -> Situation:
    """A 12 km wall far down the path (x = 20-21 km) behind a crossing intruder (the zones
    suite's wall sits nearer, where even v_min reaches it, for qp-speed's proof)."""
    return ZONES["wall"].replace(
        intruders=(Aircraft((12_000, -12_000), (0, 100), 500, name="crossing"),),
        zones=(Zone.polygon([(20_000, -6000), (21_000, -6000), (21_000, 6000),
                             (20_000, 6000)], name="wall"),),
    )  # fmt: skip


def test_a_step_that_cannot_be_planned_hands_its_hazard_back() -> None:
    """A second dog-leg for the wall finds nothing; the wall goes back to the first step,
    which is planned again round both (with a revised side and angle)."""
    plan = avoid(_long_wall(), "thesis-position")
    man = plan.manoeuvre
    assert plan.safe
    assert [e.action for e in man.events] == ["resolve", "resolve", "backtrack"]
    assert not man.events[1].ok and man.events[2].ok
    r = man.resolutions[0]
    assert r.clears == ("crossing", "wall") and r.revisions == 1
    assert any("at 45°" in x for x in r.rejected)  # the thesis's angle failed first
    assert abs(r.manoeuvre.delta_theta_deg) > 45.0


def test_speed_changes_chain_and_fig_4_18_mixes_commands() -> None:
    plan = avoid(random_multi(7, 0)[6], "thesis-speed")
    man = plan.manoeuvre
    assert plan.safe and man.commands == ("accelerate", "decelerate", "decelerate")
    # the second speed change starts at the speed the first one left
    first, second = (r.manoeuvre for r in man.resolutions[:2])
    assert second.v_old == pytest.approx(first.v_new) and second.t0 == first.t_stop
    mixed = [avoid(s, "thesis").manoeuvre.commands for s in random_multi(8, 0)]
    assert any(len(set(c)) > 1 for c in mixed)


def test_polygons_are_planned_round_as_their_enclosing_circles() -> None:
    """corridor: the dog-leg must clear both boxes, which the commands see as their smallest
    enclosing circles (said in the message); the certificate tests the boxes themselves."""
    sit = ZONES["corridor"]
    plan = avoid(sit, "thesis-position")
    man = plan.manoeuvre
    assert plan.safe and len(man.models) == 2
    assert "smallest enclosing circle" in plan.message
    centre, radius = sit.zones[0].bounding_circle()
    clearance = np.hypot(*(plan.trajectory.position(np.linspace(0, 300, 3001)) - centre).T)
    assert clearance.min() >= radius + sit.own.radius - 1e-6  # clear of the circle itself
    # a plan that never had to clear a polygon does not mention it
    speed = avoid(ZONES["notch"], "thesis")
    assert speed.safe and not speed.manoeuvre.models


def test_a_situation_with_one_intruder_is_the_thesis_encounter() -> None:
    """Single-intruder behaviour: a Situation with the thesis's one intruder gets the thesis's
    plan (to the loop's rounding allowance), recorded as one resolution."""
    for case in (1, 3, 5):
        enc = scenarios.thesis("5.1", case)
        sit = Situation(enc.own, [enc.intruder], horizon=enc.horizon, limits=enc.limits)
        for method in ("thesis-position", "thesis-speed", "thesis"):
            a, b = avoid(enc, method), avoid(sit, method)
            assert a.safe and b.safe
            t = np.linspace(0.0, enc.horizon, 301)
            gap = np.abs(a.trajectory.position(t) - b.trajectory.position(t)).max()
            assert gap < 1.0, (case, method, gap)
            (r,) = b.manoeuvre.resolutions
            assert r.hazard == sit.hazard_names[0] and b.manoeuvre.rounds == 1


# ----------------------------------------------------------------- statuses and bounds
def test_the_bound_and_the_time_limit_stop_the_loop() -> None:
    sit = random_multi(3, 0)[2]  # needs 3 rounds
    plan = avoid(sit, "thesis-position", max_rounds=2)
    assert plan.status is Status.NOT_FOUND and "max_rounds=2" in plan.message
    assert plan.manoeuvre.rounds == 2 and len(plan.manoeuvre.events) == 2
    t0 = time.perf_counter()
    quick = avoid(sit, "thesis", time_limit=0.05)
    assert time.perf_counter() - t0 < 2.0
    assert quick.status in (Status.NOT_FOUND, Status.FEASIBLE)
    if quick.status is Status.NOT_FOUND:
        assert "time limit" in quick.message


def test_infeasible_only_with_a_proof() -> None:
    # a head-on intruder on the path: no speed profile avoids it (a proof), a turn does
    gate = ZONES["gate"]
    speed = avoid(gate, "thesis-speed")
    assert speed.status is Status.INFEASIBLE and "no speed profile" in speed.message
    assert avoid(gate, "thesis").safe
    # the wall's enclosing circle blocks every speed profile, but that proves nothing about
    # the wall itself: not-found, never infeasible
    wall = avoid(ZONES["wall"], "thesis-speed")
    assert wall.status is Status.NOT_FOUND
    # a conflict that starts before the reaction time is a proof for every command
    late = ZONES["mixed"].limits.replace(reaction_time=95.0)
    for method in RULES:
        plan = avoid(ZONES["mixed"], method, limits=late)
        assert plan.status is Status.INFEASIBLE and "reaction_time=95" in plan.message


def test_speed_profile_proof_is_sound() -> None:
    """Random chained speed profiles within the envelope (|a| <= a_cap, speed in [v_min,
    v_max], nominal before the reaction time) never clear the proven hazard (exact test)."""
    rng = np.random.default_rng(7)
    sits = [s for s in random_multi(30, 0) if speed_profile_proof(s, s.limits, 1.0, 10.0)]
    assert sits
    for sit in sits[:4]:
        text = speed_profile_proof(sit, sit.limits, 1.0, 10.0)
        name = text.split(" avoids ")[1].split(":")[0]
        idx = sit.hazard_names.index(name)
        V, u = sit.own.speed, sit.own.v / sit.own.speed
        lo, hi = sit.limits.speed_bounds(V)
        t_min = sit.limits.reaction_time
        t = np.concatenate([[0.0], np.arange(math.ceil(t_min), sit.horizon + 1.0, 2.0)])
        t = np.unique(np.append(t[t >= t_min], t_min))
        t = np.unique(np.concatenate([[0.0], t]))
        for _ in range(40):
            v, acc = V, []
            for a, b in itertools.pairwise(t):
                if b <= t_min:
                    acc.append(0.0)
                    continue
                want = rng.choice([-10.0, -3.0, 0.0, 3.0, 10.0])
                a_k = min(max(want, (lo - v) / (b - a)), (hi - v) / (b - a))
                v += a_k * (b - a)
                acc.append(a_k)
            traj = Trajectory.from_controls(sit.own.p, sit.own.v, t, np.outer(acc, u))
            c = detect(traj, sit.intruder_trajectory(idx), sit.horizon,
                       separation=sit.separation_to(idx))  # fmt: skip
            assert c.intervals, (sit.name, name)


# ----------------------------------------------------------------- Traffic and the rows
def _turning() -> Situation:
    own = Aircraft((0.0, 0.0), (100.0, 0.0), 500.0)
    # heading south-west, then south, through (12 km, 0) at t = 120 s
    route = Trajectory.from_waypoints(
        [(15394, 8194), (15394, 3394), (12_000, 0), (12_000, -3e4)], 80
    )
    return Situation(own, [Traffic(route, 500.0, name="turning")], horizon=300.0,
                     limits=Limits(v_min=50.0, v_max=200.0))  # fmt: skip


@pytest.mark.parametrize("method", [*RULES, "thesis-position-smooth"])
def test_traffic_intruders_are_planned_against_their_trajectories(method) -> None:
    sit = _turning()
    plan = avoid(sit, method, **({"repair": True} if method.endswith("smooth") else {}))
    assert plan.safe, plan.message
    _check_record(plan, sit, method)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(
    wp=st.lists(st.tuples(st.floats(5e3, 25e3), st.floats(-8e3, 8e3)), min_size=2, max_size=4),
    speed=st.floats(40.0, 160.0),
    dth=st.sampled_from([30.0, 45.0, 60.0]),
)
def test_dogleg_rows_against_a_piecewise_target_agree_with_exact_detection(wp, speed, dth):
    """The vectorised test of a dog-leg against a Traffic target (its windows split at the
    target's turns) agrees with the exact detection of the built trajectory."""
    pts = np.array(wp)
    if np.min(np.hypot(*np.diff(pts, axis=0).T)) < 100.0:
        return
    own = Aircraft((0.0, 0.0), (100.0, 0.0), 500.0)
    sit = Situation(own, [Traffic(Trajectory.from_waypoints(pts, speed), 700.0)], horizon=250.0)
    targets = situation_targets(sit, sit.limits)
    problem = Problem(sit.nominal(), 0.0, targets, 250.0, tuple(sit.goal_point), 100.0)
    S = setup_problem(problem, sit.limits, math.radians(dth))
    if isinstance(S, tuple):
        return
    t1 = np.linspace(0.1, min(S.t_a, S.t2) - 1e-3, 40)
    clear, dmin = S.evaluate(t1)
    for k in range(t1.size):
        traj, _ = build(S, float(t1[k]), problem)
        c = detect(traj, targets[0].trajectory, 250.0, separation=targets[0].R)
        exact = min(c.min_separation, math.inf)
        assert (not c.intervals) == bool(clear[k]) or abs(exact - targets[0].R) < 1e-6
        assert dmin[k, 0] == pytest.approx(exact, abs=1e-6)


# ----------------------------------------------------------------- properties
@settings(max_examples=12, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), method=st.sampled_from(RULES))
def test_random_situations_terminate_within_their_bound_and_records_hold(seed, method):
    (sit,) = random_multi(1, seed)
    limit = 5.0
    t0 = time.perf_counter()
    plan = avoid(sit, method, time_limit=limit)
    assert time.perf_counter() - t0 < limit + 2.0
    _check_record(plan, sit, method)
    man = plan.manoeuvre
    if isinstance(man, PairwiseResolution):
        assert man.rounds <= MAX_ROUNDS


# ----------------------------------------------------------------- the smooth path
def test_smooth_follows_every_dog_leg() -> None:
    sit = random_multi(3, 0)[2]
    plan = avoid(sit, "thesis-position-smooth", repair=True)
    m = plan.manoeuvre
    assert plan.safe and len(m.doglegs) == 3
    assert len(m.polygon) == 8 * 3 + 3 and len(m.knots) == len(m.polygon) + 3
    assert list(m.control_points())[:3] == ["U0", "a", "1:U1"]
    assert m.knots[3:11] == pytest.approx(sorted(m.knots[3:11]))
    # the spline starts at U0 and reaches U'5 (clamped)
    assert np.allclose(plan.trajectory.position(0.0), m.polygon[0])
    assert np.allclose(plan.trajectory.position(m.t_end), m.polygon[-1], atol=1e-6)
    # one dog-leg keeps the thesis's knots
    one = avoid(random_multi(2, 0)[1], "thesis-position-smooth", repair=True).manoeuvre
    assert len(one.polygon) == 11 and one.knots[3] == 0.2


def test_zone_only_situations() -> None:
    """A zone alone on the path: stationary, so the dog-leg turns away from its centre."""
    own = Aircraft((0.0, 0.0), (100.0, 0.0), 300.0)
    sit = Situation(own, zones=[Zone.circle((15_000.0, 800.0), 2000.0, name="hill")],
                    horizon=300.0)  # fmt: skip
    plan = avoid(sit, "thesis-position")
    assert plan.safe
    (r,) = plan.manoeuvre.resolutions
    assert r.kind == "zone" and r.manoeuvre.side == "right"  # the centre is on the left
    assert "away from it" in r.manoeuvre.side_reason
    assert avoid(sit, "thesis-speed").status is Status.INFEASIBLE  # the path runs into it
