"""``peers.resolver`` without BlueSky (pyproj only): the plugin's settings, its plans and
commands, the plan bookkeeping (replacing, stale, strayed and failed plans, fallbacks), the
envelope and overspeed rules, and the shared separation of a pair."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptcot_opt import FormulationError

pytest.importorskip("pyproj")

from bluesky_fleet import pair_fleet
from ptcot_opt.peers.fleet import Fleet, own_limits
from ptcot_opt.peers.geo import LocalPlane, bluesky_distance
from ptcot_opt.peers.resolver import Resolver, Settings

NM = 1852.0


def test_resolver_plans_and_commands_a_new_track() -> None:
    f = pair_fleet()
    res = Resolver(Settings(method="thesis").checked())
    cmds = res.step(f, {0: {1}, 1: {0}}, resofach=1.05, asas_dt=1.0)
    assert set(cmds) == {0, 1}
    assert [e.kind for e in res.log] == ["plan", "plan"]
    traj = res.plans["OWN"].plan.trajectory
    assert res.plans["OWN"].plan.safe
    v_cmd = np.array([math.sin(math.radians(cmds[0].track)), math.cos(math.radians(cmds[0].track))])
    np.testing.assert_allclose(cmds[0].speed * v_cmd, traj.velocity(0.5), atol=1e-6)
    turns = [np.hypot(*(traj.velocity(t) - [200.0, 0.0])) for t in range(0, 150, 5)]
    assert max(turns) > 1.0  # the plan manoeuvres
    # kept at the next step (same picture one second later: no stray, no new conflict)
    again = res.step(f, {0: {1}, 1: {0}}, resofach=1.05, asas_dt=1.0)
    assert set(again) == {0, 1}
    assert [e.kind for e in res.log] == ["plan", "plan"]
    res.release(["OWN"], 1.0)
    assert "OWN" not in res.plans


def test_the_margin_is_rfach_raised_to_the_methods_default() -> None:
    """margin_factor None: BlueSky's RFACH, but at least 1.1 for the local optimisers (the
    closed loop's default_resofach); a set margin is used as it is."""
    assert Settings().factor(1.05) == pytest.approx(1.1)  # nlp-path
    assert Settings().factor(1.25) == 1.25
    assert Settings(method="thesis").factor(1.05) == 1.05
    assert Settings(method="nlp-heading").factor(1.0) == pytest.approx(1.1)
    assert Settings().updated({"margin": "1.02"}).factor(1.05) == 1.02
    f = pair_fleet()
    for method, factor in (("thesis", 1.05), ("nlp-heading", 1.1)):
        res = Resolver(Settings(method=method, options={"time_limit": 20.0}).checked())
        res.step(f, {0: {1}}, resofach=1.05, asas_dt=1.0, may_resolve=[0])
        assert res.plans["OWN"].margin == pytest.approx((factor - 1.0) * f.rpz[0]), method


def test_settings_and_stack_values() -> None:
    s = Settings().updated({"margin": "1.1", "stray": "auto", "retry": 2, "prediction": "TARGET"})
    assert (s.margin_factor, s.stray, s.retry, s.prediction) == (1.1, None, 2.0, "target")
    assert Settings().updated({"horizon": "200"}).horizon == 200.0
    assert Settings(horizon=200.0).updated({"horizon": "auto"}).horizon is None
    with pytest.raises(FormulationError, match="horizon"):
        Settings().updated({"horizon": "0"})
    with pytest.raises(FormulationError, match="stray"):
        Settings().updated({"stray": "0"})
    with pytest.raises(FormulationError, match="colour"):
        Settings().updated({"colour": "1"})
    with pytest.raises(FormulationError, match="prediction"):
        Settings(prediction="psychic").checked()
    # accel: BlueSky's kinematics (split) for nlp-path and scp-path unless set
    assert Settings().accel is None and Settings().accel_for("nlp-path") == "split"
    assert Settings().accel_for("scp-path") == "split"
    assert Settings().accel_for("thesis") == Settings().accel_for("nlp-heading") == "turn"
    turn = Settings().updated({"accel": "TURN"})
    assert turn.accel_for("nlp-path") == "turn" and turn.updated({"accel": "auto"}).accel is None
    assert Settings().updated({"accel": "SPLIT"}).accel == "split"
    with pytest.raises(FormulationError, match="accel"):
        Settings().updated({"accel": "warp"}).checked()
    assert Settings().warm and not Settings().updated({"warm": "FALSE"}).warm
    with pytest.raises(FormulationError, match="warm"):
        Settings().updated({"warm": "maybe"})
    with pytest.raises(FormulationError, match="horizon"):
        Settings().updated({"horizon": "lookahead"})  # auto or seconds


def test_mvp_flies_to_blueskys_capped_speed_as_bluesky_does() -> None:
    """BlueSky caps every commanded speed to its envelope: mvp (ENVELOPE_METHODS) plans with
    the envelope itself, not widened to the current speed as the methods whose plans start
    from it, and the plugin's mvp (``realise="turn"``) slows to the cap at axmax while it
    turns at the bank's rate, as BlueSky flies it."""
    pytest.importorskip("bluesky")
    from ptcot_opt.kinematics import TURN_PIECE

    f = pair_fleet(v_hi=np.full(2, 180.0))  # 200 m/s, above its 180 m/s envelope
    assert own_limits(f, 0, "mvp", 0.0, "split").v_max == pytest.approx(180.0)
    assert own_limits(f, 0, "nlp-path", 0.0, "split").v_max == pytest.approx(200.2)
    # heading only: BlueSky holds the speed, capped to 180 m/s. The one-shot MVP does not
    # allow for the time its turn takes, so its 1.01 falls short here; 1.5 does not
    res = Resolver(Settings(method="mvp", options={"resofach": 1.5, "mode": "hdg"}).checked())
    res.step(f, {0: {1}}, resofach=1.05, asas_dt=1.0, may_resolve=[0])
    ap = res.plans["OWN"]
    m, traj = ap.plan.manoeuvre, ap.plan.trajectory
    assert ap.plan.safe and m.realise == "turn" and m.ground_speed == pytest.approx(180.0)
    ax, rate = float(f.ax_max[0]), f.turn_rate(0)
    t_slow = (200.0 - m.ground_speed) / ax
    assert m.t1 == pytest.approx(max(t_slow, math.radians(abs(m.heading_change_deg)) / rate))
    speeds = np.hypot(*traj.velocity(np.array([0.0, 0.5 * t_slow, m.t1 + 10.0])).T)
    # inside a piece of the turn the chord's speed is short by at most V (ωh)² / 8 (5 cm)
    h = TURN_PIECE
    short = 200.0 * (rate * h) ** 2 / 8.0
    assert speeds == pytest.approx([200.0, 200.0 - 0.5 * t_slow * ax, m.ground_speed], abs=short)


def test_an_aircraft_above_its_envelope_plans_from_the_capped_speed() -> None:
    """``overspeed=cap``: BlueSky slows an aircraft above its envelope to it
    whatever it is told, so a method whose plan starts from the current velocity plans from
    the envelope's speed on the same track, and the event says by how much the aircraft
    leads the plan while it slows; ``hold`` plans from the current speed."""
    f = pair_fleet(v_hi=np.full(2, 180.0))  # 200 m/s, above its 180 m/s envelope
    speeds, messages = {}, {}
    for mode in ("cap", "hold"):
        res = Resolver(Settings(method="thesis", overspeed=mode).checked())
        res.step(f, {0: {1}}, resofach=1.05, asas_dt=1.0, may_resolve=[0])
        ap = res.plans["OWN"]
        v0 = ap.plan.trajectory.velocity(0.0)
        speeds[mode] = float(np.hypot(*v0))
        assert math.degrees(math.atan2(v0[1], v0[0])) == pytest.approx(0.0, abs=1e-6)  # east
        assert ap.plan.safe
        messages[mode] = res.log[-1].message
    assert speeds == pytest.approx({"cap": 180.0, "hold": 200.0})
    assert "capped speed 180.0 m/s" in messages["cap"] and "capped" not in messages["hold"]
    assert "m along the track from it" in messages["cap"]
    # within the envelope nothing changes
    g = pair_fleet()
    res = Resolver(Settings(method="thesis", overspeed="cap").checked())
    res.step(g, {0: {1}}, resofach=1.05, asas_dt=1.0, may_resolve=[0])
    assert float(np.hypot(*res.plans["OWN"].plan.trajectory.velocity(0.0))) == pytest.approx(200.0)
    assert "capped" not in res.log[-1].message
    assert Settings().overspeed == "recover"  # the default (benchmarks/RESULTS.md)
    assert Settings().updated({"overspeed": "CAP"}).overspeed == "cap"
    with pytest.raises(FormulationError, match="overspeed"):
        Settings().updated({"overspeed": "ignore"}).checked()


def test_recover_plans_the_slowing_back_into_the_envelope() -> None:
    """``overspeed=recover``: nlp-path and nlp-heading (``recovers_speed``) plan within the
    envelope itself from the current speed, slowing back to it just below axmax as BlueSky
    slows the aircraft (``Limits.overspeed_decay``); the other methods hold the speed."""
    from ptcot_opt.peers.fleet import RECOVERY_SLACK

    f = pair_fleet(v_hi=np.full(2, 180.0))  # 200 m/s, above its 180 m/s envelope
    ax = float(f.ax_max[0])
    for method in ("nlp-path", "nlp-heading"):
        lim = own_limits(f, 0, method, 0.0, "split", recover=True)
        assert lim.v_max == pytest.approx(180.0)
        assert lim.overspeed_decay == pytest.approx(ax * (1.0 - RECOVERY_SLACK))
        assert own_limits(f, 0, method, 0.0, "split").overspeed_decay is None  # hold
    assert own_limits(f, 0, "thesis", 0.0, recover=True).v_max == pytest.approx(200.2)
    assert own_limits(f, 0, "thesis", 0.0, recover=True).overspeed_decay is None
    # within the envelope nothing changes
    assert own_limits(pair_fleet(), 0, "nlp-path", 0.0, recover=True).overspeed_decay is None
    res = Resolver(Settings(method="nlp-path", overspeed="recover").checked())
    res.step(f, {0: {1}}, resofach=1.05, asas_dt=1.0, may_resolve=[0])
    ap = res.plans["OWN"]
    assert ap.plan.safe and res.log[-1].method == "nlp-path", res.log[-1].message
    t_rec = (200.0 - 180.0) / (ax * (1.0 - RECOVERY_SLACK))
    ts = np.linspace(0.0, 3.0 * t_rec, 3001)
    speed = np.hypot(*ap.plan.trajectory.velocity(ts).T)
    assert speed[0] == pytest.approx(200.0)
    bound = np.maximum(180.0, 200.0 - ax * (1.0 - RECOVERY_SLACK) * ts)
    assert float(np.max(speed - bound)) <= 1e-6
    assert float(speed[ts >= t_rec].max()) <= 180.0 * (1.0 + 1e-9)
    assert Settings().updated({"overspeed": "RECOVER"}).overspeed == "recover"


def test_the_inflate_setting_reaches_mvp_as_method_or_fallback() -> None:
    from ptcot_opt.peers.resolver import flyable_options

    assert Settings().inflate == 4  # the default (benchmarks/RESULTS.md)
    assert Settings().updated({"inflate": "4"}).inflate == 4
    for bad in ("-1", "11", "2.5", "many"):
        with pytest.raises(FormulationError, match="inflate"):
            Settings().updated({"inflate": bad})
    f = pair_fleet()
    assert "inflate" not in flyable_options("nlp-path", {}, f, 0, inflate=4)
    # qp-speed's ``inflate`` is its own (a flag): the setting is mvp's only
    assert "inflate" not in flyable_options("qp-speed", {}, f, 0, inflate=4)
    res = Resolver(Settings(method="qp-speed").checked())
    res.step(f, {0: {1}}, resofach=1.05, asas_dt=1.0, may_resolve=[0])
    assert res.log and all(e.status != "solver-error" for e in res.log), res.log[-1].message
    pytest.importorskip("bluesky")
    assert flyable_options("mvp", {}, f, 0, inflate=4)["inflate"] == 4
    assert flyable_options("mvp", {"inflate": 1}, f, 0, inflate=4)["inflate"] == 1


def test_speed_lead_is_blueskys_speed_response_to_the_plan() -> None:
    """How far along the track BlueSky's aircraft gets from a plan made from its capped
    speed: (V - v_cap)² / (2 ax) for a plan that holds the cap; a plan that slows at ax at
    once keeps the gap V - v_cap for as long as it slows; none within the envelope."""
    from ptcot_opt.kinematics import Trajectory
    from ptcot_opt.peers.resolver import LEAD_STEP, speed_lead

    ax, V, cap = 0.5, 262.0, 238.0

    def straight(v0: float, slow_for: float) -> Trajectory:
        if slow_for == 0.0:
            return Trajectory.from_controls((0, 0), (v0, 0), [0.0, 1.0], [(0.0, 0.0)])
        return Trajectory.from_controls((0, 0), (v0, 0), [0.0, slow_for], [(-ax, 0.0)])

    tol = (V - cap) * LEAD_STEP  # the integration step
    hold = speed_lead(straight(cap, 0.0), V, (100.0, cap), ax, 450.0)
    assert hold == pytest.approx((V - cap) ** 2 / (2 * ax), abs=tol)
    slowing = speed_lead(straight(cap, 40.0), V, (100.0, cap), ax, 450.0)
    assert slowing == pytest.approx((V - cap) ** 2 / (2 * ax) + (V - cap) * 40.0, abs=2 * tol)
    # within the envelope BlueSky follows the plan a step behind: ax dt per second slowing
    inside = speed_lead(straight(cap, 40.0), cap, (100.0, 250.0), ax, 450.0)
    assert inside <= ax * LEAD_STEP * 40.0 + 1e-9


def test_a_failed_aircraft_retries_later_or_for_a_new_intruder() -> None:
    res = Resolver(Settings(method="thesis", retry=5.0))
    res.failed.failed("OWN", 10.0, frozenset({"B", "C"}))  # failed at t=10 against B and C
    assert not res.failed.may_try("OWN", 11.0, frozenset({"B", "C"}))
    assert not res.failed.may_try("OWN", 11.0, frozenset({"B"}))  # one fewer: still wait
    assert res.failed.may_try("OWN", 11.0, frozenset({"B", "D"}))  # a new one: at once
    assert res.failed.may_try("OWN", 15.0, frozenset({"B", "C"}))


def test_the_second_aircraft_plans_against_the_first_ones_plan() -> None:
    f = pair_fleet()
    res = Resolver(Settings(method="thesis").checked())
    res.step(f, {0: {1}, 1: {0}}, resofach=1.05, asas_dt=1.0)
    # the own aircraft resolves; the intruder, planning against that plan (its intent), finds
    # no conflict left and holds its course (against the own aircraft's straight line it
    # would manoeuvre too, and the two manoeuvres may cancel)
    assert [(e.aircraft, e.status) for e in res.log] == [
        ("OWN", "feasible"),
        ("INT", "no-conflict"),
    ]
    alone = Resolver(Settings(method="thesis", intent=False).checked())
    alone.step(f, {0: {1}, 1: {0}}, resofach=1.05, asas_dt=1.0)
    assert [e.status for e in alone.log] == ["feasible", "feasible"]


def test_the_others_see_a_plan_from_where_its_aircraft_is() -> None:
    """An aircraft 4 km off its plan (BlueSky flies it late, or it is stale): the others plan
    against the plan's velocities from the aircraft's position, not against the plan's place."""
    from dataclasses import replace

    f = pair_fleet()
    res = Resolver(Settings(method="thesis").checked())
    res.step(f, {0: {1}}, resofach=1.05, asas_dt=1.0, may_resolve=[0])
    own = res.plans["OWN"]
    # at t = 2 s, 4 km north of where its plan is then
    lat, lon = own.plane.latlon((own.plan.trajectory.position(2.0) + [0.0, 4000.0])[None])
    later = replace(f, t=2.0, lat=np.array([lat[0], f.lat[1]]), lon=np.array([lon[0], f.lon[1]]))
    plane = LocalPlane(float(later.lat[1]), float(later.lon[1]))
    seen = res._intents(later, 1, [0], plane)[0]
    here = plane.xy(later.lat[0], later.lon[0])[0]
    np.testing.assert_allclose(seen.position(0.0), here, atol=1.0)
    lat, lon = own.plane.latlon(own.plan.trajectory.position(2.0)[None])
    assert float(np.hypot(*(seen.position(0.0) - plane.xy(lat, lon)[0]))) == pytest.approx(
        4000.0, rel=1e-3
    )
    for t in (2.5, 30.0, 120.0):  # the plan's velocities
        v_plan = own.plan.trajectory.velocity(t)
        ve, vn = own.plane.east_north(later.lat[0], later.lon[0], v_plan[None])[0]
        np.testing.assert_allclose(
            seen.velocity(t - 2.0),
            plane.velocity(later.lat[0], later.lon[0], np.array([ve]), np.array([vn]))[0],
            atol=0.05,
        )


class _Guessing:
    """A test planner that takes a guess: it records the guess, the search and the horizon it
    is given, and flies the thesis's plan."""

    name = "test-bluesky-guess"
    multi_hazard = True

    def __init__(self) -> None:
        from ptcot_opt.planning import Option, Options

        self.options = Options(
            guess=Option(None, "trajectory", optional=True),
            search=Option("global", "choice", choices=("global", "local")),
        )
        self.given: list[tuple[object, str, float]] = []

    def plan(self, situation, limits, **options):
        from ptcot_opt import avoid

        self.given.append((options["guess"], options["search"], situation.horizon))
        return avoid(situation, "thesis-position", limits=limits)


def _never(name: str) -> _Guessing:
    """A test planner that records what it is given (``given``) and never finds a plan."""
    from ptcot_opt import Plan, Status
    from ptcot_opt.planning import NoManoeuvre

    rec = _Guessing()
    rec.name = name

    def plan(situation, limits, **options):
        rec.given.append((options["guess"], options["search"], situation.horizon))
        return Plan(Status.NOT_FOUND, "test: none", situation.nominal(), NoManoeuvre(), None)

    rec.plan = plan
    return rec


@pytest.mark.parametrize("warm", [True, False])
def test_a_replacing_plan_starts_from_the_plan_it_replaces(warm: bool) -> None:
    """The plan is replaced when the aircraft strays from it: the new one is planned from the
    old one's rest (``warm``), over 1.5 look-aheads by default."""
    from dataclasses import replace

    from ptcot_opt import Trajectory
    from ptcot_opt.peers.resolver import HORIZON_FACTOR
    from ptcot_opt.planning import register_method, unregister_method

    rec = _Guessing()
    register_method(rec.name, rec)
    try:
        f = pair_fleet()
        res = Resolver(Settings(method=rec.name, warm=warm, hold=0.0, anchor=False).checked())
        res.step(f, {0: {1}}, resofach=1.05, asas_dt=1.0, may_resolve=[0])
        assert [e.kind for e in res.log] == ["plan"]
        old = res.plans["OWN"]
        # one second later, 5 km north of where its plan is: it strayed
        moved = replace(f, t=1.0, lat=f.lat + np.array([math.degrees(5000 / 6_371_000), 0.0]))
        res.step(moved, {0: {1}}, resofach=1.05, asas_dt=1.0, may_resolve=[0])
    finally:
        unregister_method(rec.name)
    assert [e.kind for e in res.log] == ["plan", "replace", "plan"]
    assert "strayed" in res.log[1].reason
    (g0, s0, h0), (g1, s1, h1) = rec.given
    assert g0 is None and s0 == "global"  # the first plan has nothing to start from
    assert h0 == h1 == pytest.approx(HORIZON_FACTOR * 300.0)
    if not warm:
        assert g1 is None and s1 == "global"
        return
    assert isinstance(g1, Trajectory) and s1 == "local"
    # the guess is the old plan from t = 1 s, in the new plane (centred on the moved aircraft)
    new_plane = LocalPlane(float(moved.lat[0]), float(moved.lon[0]))
    here = new_plane.xy(f.lat[0], f.lon[0])[0]  # the old plane's origin, in the new plane
    np.testing.assert_allclose(g1.position(0.0), here + old.plan.trajectory.position(1.0), atol=5.0)


def test_a_plan_whose_replacement_fails_is_flown_stale_until_one_certifies() -> None:
    """The replacing plan fails: the aircraft keeps flying the plan it had (stale, commanded,
    one "replace" event), retries from it after ``retry`` seconds, and flies the new plan
    once one certifies."""
    from dataclasses import replace

    from ptcot_opt import Plan, Status
    from ptcot_opt.planning import NoManoeuvre, register_method, unregister_method

    rec = _Guessing()
    answers = iter(["plan", "fail", "plan"])

    def plan(situation, limits, **options):
        rec.given.append((options["guess"], options["search"], situation.horizon))
        if next(answers) == "fail":
            return Plan(Status.NOT_FOUND, "test: none", situation.nominal(), NoManoeuvre(), None)
        from ptcot_opt import avoid

        return avoid(situation, "thesis-position", limits=limits)

    rec.plan = plan
    register_method(rec.name, rec)
    north = np.array([math.degrees(5000 / 6_371_000), 0.0])
    try:
        f = pair_fleet()
        res = Resolver(Settings(method=rec.name, hold=0.0, retry=5.0, anchor=False).checked())
        res.step(f, {0: {1}}, resofach=1.05, asas_dt=1.0, may_resolve=[0])
        first = res.plans["OWN"]
        strayed = replace(f, t=1.0, lat=f.lat + north)
        cmd = res.step(strayed, {0: {1}}, resofach=1.05, asas_dt=1.0, may_resolve=[0])
        assert res.plans["OWN"] is first and first.stale.startswith("strayed")
        assert 0 in cmd  # the stale plan is still commanded
        assert "keeps flying its stale plan" in res.log[-1].message
        # within the retry time nothing is planned and nothing new is logged
        n_log = len(res.log)
        res.step(replace(strayed, t=2.0), {0: {1}}, resofach=1.05, asas_dt=1.0, may_resolve=[0])
        assert len(res.log) == n_log and res.plans["OWN"] is first
        # after it, the retry starts from the stale plan and its plan replaces it
        res.step(replace(strayed, t=6.0), {0: {1}}, resofach=1.05, asas_dt=1.0, may_resolve=[0])
    finally:
        unregister_method(rec.name)
    assert [e.kind for e in res.log] == ["plan", "replace", "fail", "plan"]
    assert res.plans["OWN"] is not first and not res.plans["OWN"].stale
    assert [g is not None for g, _, _ in rec.given] == [False, True, True]


def test_a_strayed_aircraft_keeps_its_plan_moved_to_it_while_that_clears() -> None:
    """``anchor`` (default): a stray moves the plan to the aircraft (same velocities) when the
    moved plan still clears everybody by the margin; otherwise the plan is replaced."""
    from dataclasses import replace

    km = math.degrees(1000.0 / 6_371_000)
    f = pair_fleet()
    res = Resolver(Settings(method="thesis", hold=0.0).checked())
    res.step(f, {0: {1}}, resofach=1.05, asas_dt=1.0, may_resolve=[0])
    first = res.plans["OWN"]
    v_plan = first.plan.trajectory.velocity(1.5)
    # 5 km north of its plan, with the intruder gone far away: the moved plan clears
    far = replace(f, t=1.0, lat=f.lat + np.array([5 * km, 300 * km]))
    cmd = res.step(far, {}, resofach=1.05, asas_dt=1.0, may_resolve=[0])
    assert res.plans["OWN"] is first and not first.stale
    assert [e.kind for e in res.log] == ["plan", "anchor"] and "strayed" in res.log[1].reason
    plane = first.plane
    here = plane.xy(far.lat[0], far.lon[0])[0]
    np.testing.assert_allclose(first.trajectory().position(1.0), here, atol=1e-6)
    np.testing.assert_allclose(first.trajectory().velocity(1.5), v_plan)  # same velocities
    assert cmd[0].speed == pytest.approx(float(np.hypot(*v_plan)), rel=1e-3)
    # now onto the intruder's path, 8 km south of it: the moved plan loses separation
    lat_int, lon_int = float(f.lat[1]), float(f.lon[1])
    onto = replace(
        f, t=2.0, lat=np.array([lat_int - 8 * km, lat_int]), lon=np.array([lon_int, lon_int])
    )
    res.step(onto, {0: {1}}, resofach=1.05, asas_dt=1.0, may_resolve=[0])
    replaced = [e for e in res.log if e.kind == "replace"]
    assert replaced and "comes within the margin of INT" in replaced[0].reason


def test_no_plan_is_started_after_the_wall_limit() -> None:
    """``stop_planning_at`` (set by the runner from ``--wall-limit``): an update after it makes
    no plan, so one update of many failing searches cannot overrun the limit by minutes."""
    import time

    f = pair_fleet()
    res = Resolver(Settings(method="thesis").checked())
    res.stop_planning_at = time.perf_counter() - 1.0
    assert res.step(f, {0: {1}, 1: {0}}, resofach=1.05, asas_dt=1.0) == {}
    assert res.log == [] and res.plans == {}
    res.stop_planning_at = None
    assert set(res.step(f, {0: {1}, 1: {0}}, resofach=1.05, asas_dt=1.0)) == {0, 1}


def test_fallback_settings() -> None:
    """``fallback``: by default nlp-heading and mvp after nlp-path and scp-path, none after the
    others; ``+`` joins methods (a comma splits BlueSky's stack arguments)."""
    assert Settings().fallbacks() == ("nlp-heading", "mvp")
    assert Settings(method="scp-path").fallbacks() == ("nlp-heading", "mvp")
    assert Settings(method="thesis").fallbacks() == ()
    assert Settings(method="nlp-heading").fallbacks() == ()
    s = Settings().updated({"fallback": "NLP-HEADING+thesis"}).checked()
    assert s.fallbacks() == ("nlp-heading", "thesis")
    assert Settings().updated({"fallback": "none"}).fallbacks() == ()
    assert Settings(fallback=()).updated({"fallback": "auto"}).fallback is None
    # the method itself is not tried twice
    assert Settings(fallback=("nlp-path", "mvp")).fallbacks() == ("mvp",)
    with pytest.raises(FormulationError, match="fallback"):
        Settings().updated({"fallback": "warp-drive"}).checked()
    with pytest.raises(FormulationError, match="fallback"):
        Settings().updated({"fallback": "none+thesis"})


def test_a_fallback_plans_when_the_method_finds_nothing() -> None:
    """The method's search gives no safe plan: the next method of the chain plans, and its
    plan is flown; the log and the counts say which method planned and which failed."""
    from ptcot_opt.planning import register_method, unregister_method

    rec = _never("test-bluesky-never")
    register_method(rec.name, rec)
    try:
        f = pair_fleet()
        res = Resolver(Settings(method=rec.name, fallback=("thesis",)).checked())
        cmds = res.step(f, {0: {1}}, resofach=1.05, asas_dt=1.0, may_resolve=[0])
        alone = Resolver(Settings(method=rec.name, fallback=()).checked())
        none = alone.step(f, {0: {1}}, resofach=1.05, asas_dt=1.0, may_resolve=[0])
    finally:
        unregister_method(rec.name)
    assert [(e.kind, e.method, e.status) for e in res.log] == [
        ("fail", rec.name, "not-found"),
        ("plan", "thesis", "feasible"),
    ]
    assert "fallback after test-bluesky-never" in res.log[-1].message
    assert 0 in cmds and res.plans["OWN"].plan.method == "thesis"
    assert res.counts()["methods"] == {
        rec.name: {"plan": 0, "fail": 1},
        "thesis": {"plan": 1, "fail": 0},
    }
    assert "OWN" not in res.failed  # the fallback's plan clears the retry
    # without a fallback the aircraft keeps its command and retries later
    assert none == {} and [e.kind for e in alone.log] == ["fail"]
    assert "OWN" in alone.failed


def test_the_plugin_plans_nlp_path_with_blueskys_kinematics_by_default() -> None:
    """``accel`` unset: a method listed in DEFAULT_ACCEL as split (nlp-path and scp-path;
    here a recording stand-in added to it) plans with BlueSky's along-track bound axmax;
    ``accel=turn`` plans without it."""
    from ptcot_opt import Plan, Status
    from ptcot_opt.peers import resolver as resolver_mod
    from ptcot_opt.planning import NoManoeuvre, register_method, unregister_method

    rec = _Guessing()
    rec.name = "test-bluesky-limits"
    seen: list[object] = []

    def plan(situation, limits, **options):
        seen.append(limits.a_long_max)
        return Plan(Status.NOT_FOUND, "test: none", situation.nominal(), NoManoeuvre(), None)

    rec.plan = plan
    register_method(rec.name, rec)
    resolver_mod.DEFAULT_ACCEL[rec.name] = "split"
    try:
        f = pair_fleet()
        res = Resolver(Settings(method=rec.name, fallback=("thesis",)).checked())
        res.step(f, {0: {1}}, resofach=1.05, asas_dt=1.0, may_resolve=[0])
        turn = Resolver(Settings(method=rec.name, accel="turn", fallback=()).checked())
        turn.step(f, {0: {1}}, resofach=1.05, asas_dt=1.0, may_resolve=[0])
    finally:
        unregister_method(rec.name)
        del resolver_mod.DEFAULT_ACCEL[rec.name]
    assert seen == [pytest.approx(float(f.ax_max[0])), None]
    assert res.plans["OWN"].plan.method == "thesis"  # the fallback planned


def _closing_fleet(order: slice = slice(None)) -> Fleet:
    """Two aircraft of the random airspace at t = 1 s (``benchmarks/RESULTS.md``): 20 km
    apart, closing at 290 m/s, with BlueSky's 25° bank; neither finds a plan alone (each
    search ends in the solvers' local infeasibility: no proof that none exists).
    ``order`` (``slice(None, None, -1)``: T0 first) orders them."""
    return Fleet.build(
        1.0,
        ("UAV", "T0")[order],
        lat=np.array([0.001118, 0.179521])[order],
        lon=np.array([-0.000782, 0.029649])[order],
        alt=np.full(2, 6096.0),
        v_east=np.array([-91.494555, -125.591306])[order],
        v_north=np.array([130.804903, -156.951421])[order],
        v_lo=np.full(2, 91.285492),
        v_hi=np.full(2, 216.807635),
        ax_max=np.array([0.653685, 0.5])[order],
    )


def _flown_separation(res: Resolver, f: Fleet, horizon: float) -> float:
    """The least BlueSky distance between the two plans flown (m), sampled every 0.5 s."""
    pos = []
    for acid in f.ids:
        ap = res.plans[acid]
        t = np.arange(0.0, horizon, 0.5)
        lat, lon = ap.plane.latlon(ap.trajectory().position(t))
        pos.append((lat, lon))
    return float(np.min(bluesky_distance(pos[0][0], pos[0][1], pos[1][0], pos[1][1])))


def test_a_pair_that_neither_aircraft_resolves_alone_shares_the_separation() -> None:
    """The share step (``Settings.share``): the first aircraft plans for half the separation,
    the second for the whole against that plan; both are flown, and the plans keep BlueSky's
    separation (sampled in BlueSky's geometry). Without it neither aircraft gets a plan."""
    pytest.importorskip("casadi")
    f = _closing_fleet()
    flags = {0: {1}, 1: {0}}
    alone = Resolver(Settings(method="nlp-heading", share=0.0).checked())
    assert alone.step(f, flags, resofach=1.1, asas_dt=1.0) == {}
    assert [(e.aircraft, e.kind) for e in alone.log] == [("UAV", "fail"), ("T0", "fail")]

    res = Resolver(Settings(method="nlp-heading").checked())
    cmds = res.step(f, flags, resofach=1.1, asas_dt=1.0)
    assert sorted(cmds) == [0, 1]
    assert [(e.aircraft, e.kind) for e in res.log] == [
        ("UAV", "fail"),  # alone
        ("UAV", "plan"),  # for half the separation, certified for the whole against T0's plan
        ("T0", "plan"),  # for the whole separation against UAV's plan
    ]
    first, second = res.log[1], res.log[2]
    assert "share 0.5 with T0" in first.reason and first.status == "feasible"
    assert second.reason == "share with UAV" and res.plans["T0"].plan.safe
    mine = res.plans["UAV"].plan
    assert mine.safe and mine.certificate.min_clearance >= 0.0
    assert not res.failed
    assert _flown_separation(res, f, 450.0) >= 9260.0


def test_the_share_step_commands_a_partner_already_passed_and_reads_its_setting() -> None:
    """A partner of lower index that gets its plan in the share step is commanded at this
    update; ``share`` takes a number in [0, 1), none/off or auto."""
    pytest.importorskip("casadi")
    f = _closing_fleet(slice(None, None, -1))  # T0 first: UAV, flagged, shares with it
    res = Resolver(Settings(method="nlp-heading").checked())
    cmds = res.step(f, {1: {0}}, resofach=1.1, asas_dt=1.0, may_resolve=[0, 1])
    assert [(e.aircraft, e.kind) for e in res.log][-2:] == [("UAV", "plan"), ("T0", "plan")]
    assert sorted(cmds) == [0, 1]  # T0, index 0, got its plan after its turn
    assert Settings().share == 0.5
    assert Settings().updated({"share": "off"}).share == 0.0
    assert Settings(share=0.0).updated({"share": "AUTO"}).share == 0.5
    assert Settings().updated({"share": "0.6"}).share == 0.6
    for bad in ("1", "-0.1", "half"):
        with pytest.raises(FormulationError, match="share"):
            Settings().updated({"share": bad})


def test_a_share_plan_that_its_partner_cannot_answer_is_not_flown() -> None:
    """T0 plans first (UAV is not flagged): its plan for half the separation is made, UAV
    finds no plan against it, so the closing check finds T0's plan short of the whole
    separation against UAV's straight line and drops it; nobody flies a plan and T0 retries."""
    pytest.importorskip("casadi")
    f = _closing_fleet()
    res = Resolver(Settings(method="nlp-heading").checked())
    cmds = res.step(f, {1: {0}}, resofach=1.1, asas_dt=1.0, may_resolve=[0, 1])
    assert cmds == {} and res.plans == {}
    assert [(e.aircraft, e.kind, e.reason) for e in res.log] == [
        ("T0", "fail", "conflict"),
        ("UAV", "fail", "share with T0"),
        ("T0", "fail", "conflict; share 0.5 with UAV"),
    ]
    assert "comes within" in res.log[-1].message and res.log[-1].status == "not-found"
    assert "T0" in res.failed and "UAV" not in res.failed  # UAV gets its own turn


def test_the_share_step_plans_in_one_pass_per_method() -> None:
    """The share step's passes: the method's pass stops at the first member without a plan,
    and the fallback's pass goes on from that member. So a method that fails for the first
    member is not tried again for the others (a member-by-member chain would try it for
    each), and the step makes one failing search per method plus one per member."""
    pytest.importorskip("casadi")
    from ptcot_opt.planning import register_method, unregister_method

    rec = _never("test-bluesky-share-never")
    register_method(rec.name, rec)
    try:
        f = _closing_fleet()
        res = Resolver(Settings(method=rec.name, fallback=("nlp-heading",)).checked())
        cmds = res.step(f, {0: {1}, 1: {0}}, resofach=1.1, asas_dt=1.0)
    finally:
        unregister_method(rec.name)
    assert sorted(cmds) == [0, 1]
    assert [(e.aircraft, e.kind, e.method) for e in res.log] == [
        ("UAV", "fail", rec.name),  # alone: the chain
        ("UAV", "fail", "nlp-heading"),
        ("UAV", "fail", rec.name),  # the share step: the method's pass stops at UAV
        ("UAV", "plan", "nlp-heading"),  # the fallback's pass from UAV on, for both
        ("T0", "plan", "nlp-heading"),
    ]
    assert len(rec.given) == 2  # T0 never tried the method that had failed for UAV
    assert res.plans["UAV"].plan.safe and res.plans["T0"].plan.safe
    assert _flown_separation(res, f, 450.0) >= 9260.0
