"""``planning.avoid``: avoid() around any planner: unknown methods and options, the certificate it
checks itself (a false claim, a forged or borrowed certificate), failures as statuses, the limits
override, and the warm options of a replan."""

from __future__ import annotations

from typing import Any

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
from ptcot_opt.planning import NoManoeuvre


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


def test_limits_override() -> None:
    enc = scenarios.thesis("5.1", 1)
    plan = avoid(enc, _Fixed(), limits=Limits(v_max=150.0))
    assert plan.certificate is not None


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


ENC = scenarios.thesis("5.1", 2)


def test_warm_options_start_a_replan_from_the_flown_plan() -> None:
    """The closed loops' replan options: a guess and a local search for the methods that take
    one, unless the caller chose either; the others' options unchanged."""
    from ptcot_opt.planning import warm_options

    flown = ENC.nominal()
    assert warm_options("nlp-path", {"time_limit": 2}, flown) == {
        "time_limit": 2,
        "guess": flown,
        "search": "local",
    }
    assert warm_options("scp-path", {"search": "global"}, flown) == {"search": "global"}
    assert warm_options("thesis-position", {}, flown) == {}
