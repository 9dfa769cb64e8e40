"""The planning frame: Limits, Encounter, avoid(), the registry, verify() and its bounds."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
import pytest

from ptcot_opt import (
    Aircraft,
    BackendNotFound,
    Encounter,
    Limits,
    Plan,
    ScenarioError,
    Status,
    Trajectory,
    available_methods,
    avoid,
    scenarios,
    verify,
)
from ptcot_opt.exceptions import FormulationError
from ptcot_opt.planning import NoManoeuvre, SolveStats
from ptcot_opt.situation import DEFAULT_A_MAX, DEFAULT_TURN_RATE_MAX, V_MAX_FACTOR, V_MIN_FACTOR


class _Fixed:
    """A planner that flies a given trajectory and claims a status."""

    name = "fixed"
    options: dict[str, Any] = {"claim": Status.FEASIBLE}

    def __init__(self, traj: Trajectory | None = None, crash: bool = False) -> None:
        self.traj = traj
        self.crash = crash

    def plan(self, encounter: Encounter, limits: Limits, claim: Status) -> Plan:
        if self.crash:
            raise ZeroDivisionError("backend blew up")
        traj = self.traj or encounter.nominal()
        return Plan(claim, "fixed", traj, NoManoeuvre(), None)


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"v_min": -1}, "v_min"),
        ({"v_max": 0}, "v_max"),
        ({"v_min": 100, "v_max": 50}, "v_min"),
        ({"a_max": 0}, "a_max"),
        ({"a_max": math.nan}, "a_max"),
        ({"turn_rate_max": -0.1}, "turn_rate_max"),
        ({"reaction_time": -1}, "reaction_time"),
        ({"margin": -5}, "margin"),
        ({"max_heading_change": 4.0}, "max_heading_change"),
    ],
)
def test_bad_limits(kw: dict[str, float], field: str) -> None:
    with pytest.raises(ScenarioError, match=field):
        Limits(**kw)


def test_limits_defaults_resolve_against_nominal_speed() -> None:
    assert Limits().speed_bounds(100.0) == (50.0, 200.0)
    assert Limits(v_min=60).speed_bounds(100.0) == (60.0, 200.0)
    assert Limits().turn_rate_max == pytest.approx(math.radians(3))
    assert Limits().a_max == 2.0
    # the defaults are named once (situation.py), and the planners read them from there
    assert (Limits().a_max, Limits().turn_rate_max) == (DEFAULT_A_MAX, DEFAULT_TURN_RATE_MAX)
    assert Limits().speed_bounds(80.0) == (V_MIN_FACTOR * 80.0, V_MAX_FACTOR * 80.0)


def test_bad_encounter() -> None:
    enc = scenarios.thesis("5.1", 1)
    with pytest.raises(ScenarioError, match="horizon"):
        Encounter(enc.own, enc.intruder, -1.0)
    with pytest.raises(ScenarioError, match="intruder"):
        Encounter(enc.own, "x", 10.0)  # type: ignore[arg-type]
    with pytest.raises(ScenarioError, match="own.velocity"):
        Encounter(enc.own.replace(velocity=(0, 0)), enc.intruder, 10.0)


def test_unknown_method_and_option() -> None:
    enc = scenarios.thesis("5.1", 1)
    with pytest.raises(BackendNotFound, match="available"):
        avoid(enc, "no-such-method")
    with pytest.raises(FormulationError, match="bogus"):
        avoid(enc, _Fixed(), bogus=1)
    with pytest.raises(ScenarioError, match="limits"):
        avoid(enc, _Fixed(), limits="fast")  # type: ignore[arg-type]
    assert "thesis-position" in available_methods()


def test_claimed_safe_but_unsafe_is_uncertified() -> None:
    enc = scenarios.thesis("5.1", 1)
    plan = avoid(enc, _Fixed())  # flies the nominal: conflict
    assert plan.status is Status.UNCERTIFIED
    assert not plan.certificate.ok  # type: ignore[union-attr]
    assert plan.certificate.min_separation == pytest.approx(0.0, abs=1e-6)  # type: ignore[union-attr]
    assert "separation lost" in plan.message
    assert not plan.safe


def test_no_conflict_returns_nominal() -> None:
    enc = scenarios.thesis("3.2", 1)
    plan = avoid(enc, _Fixed(crash=True))  # never called
    assert plan.status is Status.NO_CONFLICT and plan.safe
    assert plan.certificate is not None and plan.certificate.ok


def test_crash_becomes_solver_error_status() -> None:
    enc = scenarios.thesis("5.1", 1)
    plan = avoid(enc, _Fixed(crash=True))
    assert plan.status is Status.SOLVER_ERROR
    assert plan.message.startswith("ZeroDivisionError: ") and " (at " in plan.message
    assert plan.manoeuvre == NoManoeuvre(reason="solver error")
    assert plan.certificate is not None  # still certified (the nominal: unsafe)
    assert not plan.safe


class _Raising(_Fixed):
    """A planner whose own construction fails on a valid encounter."""

    name = "raising"

    def plan(self, encounter: Encounter, limits: Limits, claim: Status) -> Plan:
        Trajectory(t=[0.0, 5.0, 5.0], p=[[0, 0], [1, 0]], v=[[1, 0], [1, 0]], a=[[0, 0]] * 2)
        raise AssertionError("unreachable")  # pragma: no cover


def test_a_package_error_inside_a_planner_is_a_status_not_an_exception() -> None:
    # issue 11 item 8: the encounter is valid, so the planner's own failure is a status
    plan = avoid(scenarios.thesis("5.1", 1), _Raising())
    assert plan.status is Status.SOLVER_ERROR and not plan.safe
    assert "raising failed on this situation: t: breakpoints must be strictly increasing" in (
        plan.message
    )
    assert plan.manoeuvre == NoManoeuvre(reason="planner error")


def test_a_plan_without_manoeuvre_and_the_total_time() -> None:
    enc = scenarios.thesis("5.1", 1)
    nominal = enc.nominal()
    plan = Plan.unplanned(Status.NOT_FOUND, "no luck", nominal, method="m")
    assert (plan.status, plan.message, plan.method) == (Status.NOT_FOUND, "no luck", "m")
    assert plan.trajectory is nominal and plan.certificate is None
    assert plan.manoeuvre == NoManoeuvre(reason="no luck") and plan.stats == SolveStats()
    why = Plan.unplanned(Status.INFEASIBLE, "proof: ...", nominal, reason="no time")
    assert why.manoeuvre == NoManoeuvre(reason="no time")
    t0 = time.perf_counter()
    timed = why.replace(stats=SolveStats(iterations=3)).timed(t0)
    assert 0.0 < timed.stats.total_time < 60.0 and timed.stats.iterations == 3


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"step": "0.01"}, "step: expected a number, got '0.01'"),
        ({"time_limit": "5"}, "time_limit: expected a number"),
        ({"time_limit": 0}, "time_limit: must be > 0"),
    ],
)
def test_options_take_numbers_only(options, match) -> None:
    with pytest.raises(FormulationError, match=match):
        avoid(scenarios.thesis("5.1", 1), "thesis-position", **options)


def test_batch_inputs_take_numbers_only() -> None:
    from ptcot_opt import ScenarioError, detect_batch

    with pytest.raises(ScenarioError, match="ra: expected numbers"):
        detect_batch([[0, 0]], [[1, 0]], [[10, 0]], [[-1, 0]], "5", 5, 100)
    with pytest.raises(ScenarioError, match="horizon: expected numbers"):
        detect_batch([[0, 0]], [[1, 0]], [[10, 0]], [[-1, 0]], 5, 5, "100")


def test_limits_override() -> None:
    enc = scenarios.thesis("5.1", 1)
    plan = avoid(enc, _Fixed(), limits=Limits(v_max=150.0))
    assert plan.certificate is not None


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


def test_trajectory_basics_and_errors() -> None:
    traj = Trajectory.from_waypoints([(0, 0), (100, 0), (100, 100)], 10.0)
    np.testing.assert_allclose(
        traj.position([0.0, 5.0, 10.0, 15.0, 30.0]),
        [[0, 0], [50, 0], [100, 0], [100, 50], [100, 200]],
    )
    np.testing.assert_allclose(traj.velocity(25.0), [0.0, 10.0])
    assert traj.waypoints.shape == (3, 2)
    assert len(traj.segments) == 2
    assert traj.length(0.0, 20.0) == pytest.approx(200.0)
    with pytest.raises(ScenarioError, match="t"):
        traj.position(-1.0)
    with pytest.raises(ScenarioError, match="join"):
        Trajectory(
            t=np.array([0.0, 1.0, 2.0]),
            p=np.array([[0, 0], [5, 5]]),
            v=np.array([[1, 0], [1, 0]]),
            a=np.zeros((2, 2)),
        )
    with pytest.raises(ScenarioError, match="increasing"):
        Trajectory(
            t=np.array([0.0, 0.0]), p=np.zeros((1, 2)), v=np.zeros((1, 2)), a=np.zeros((1, 2))
        )


def test_a_forged_certificate_is_not_trusted() -> None:
    from ptcot_opt.certify import Certificate

    enc = scenarios.thesis("5.1", 1)
    forged = Certificate(
        ok=True,
        min_clearance=3000.0,
        hazards=(),
        min_separation=5000.0,
        t_min_separation=0.0,
        required_separation=2000.0,
        violations=(),
        exceeded=(),
        horizon=300.0,
    )

    class Liar(_Fixed):
        def plan(self, encounter: Encounter, limits: Limits, claim: Status) -> Plan:
            return Plan(Status.OPTIMAL, "trust me", encounter.nominal(), NoManoeuvre(), forged)

    plan = avoid(enc, Liar())
    assert plan.status is Status.UNCERTIFIED
    assert plan.certificate is not forged and not plan.certificate.ok  # type: ignore[union-attr]
    # a certificate from verify() for another trajectory is not reused either
    other = verify(Trajectory.from_waypoints([enc.own.position, (0, 30_000)], 100.0), enc)

    class Swapper(_Fixed):
        def plan(self, encounter: Encounter, limits: Limits, claim: Status) -> Plan:
            return Plan(Status.OPTIMAL, "swap", encounter.nominal(), NoManoeuvre(), other)

    assert avoid(enc, Swapper()).status is Status.UNCERTIFIED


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


@pytest.mark.parametrize("method", ["nlp-path", "qp-speed", "scp-path"])
def test_a_speed_at_the_bound_up_to_rounding_is_not_infeasible(method: str) -> None:
    """An aircraft that flew a plan at v_max is there up to the solver's tolerance (the closed
    loop measured 4.6e-9 relative above it): the speed refusal is a proof, so it must not
    fire on rounding (it did: `infeasible` at t = 278 s of super-8 with resofach 1.1); a
    speed clearly outside still is a proof."""
    intruder = Aircraft((12_000.0, -12_000.0), (0.0, 200.0), 500.0)
    lim = Limits(v_min=50.0, v_max=200.0, a_max=2.0)
    assert lim.speed_within(200.0 * (1.0 + 4.6e-9), 200.0)
    for speed, refused in ((200.0 * (1.0 + 4.6e-9), False), (200.001, True)):
        own = Aircraft((0.0, 0.0), (speed, 0.0), 500.0)
        plan = avoid(Encounter(own, intruder, 200.0, lim), method)
        assert (plan.status is Status.INFEASIBLE) == refused, plan.message
        if not refused:
            assert plan.safe
