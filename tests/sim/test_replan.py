"""``ptcot_opt.sim.replan``: the one replanning engine of the closed loop and the BlueSky
plugin. Its rules one by one, and one rule (the fallback chain) flown by both clocks."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from ptcot_opt import Aircraft, Encounter, Plan, Status
from ptcot_opt.exceptions import FormulationError, PtcotError, ScenarioError
from ptcot_opt.kinematics import Trajectory
from ptcot_opt.peers.fleet import Fleet
from ptcot_opt.peers.resolver import Resolver, Settings
from ptcot_opt.planning import NoManoeuvre, register_method, unregister_method
from ptcot_opt.sim import SimScenario, flows, simulate
from ptcot_opt.sim.replan import (
    DEFAULT_FALLBACK,
    Policy,
    Replanner,
    Retry,
    parse_fallback,
    share_step,
)

OWN = Aircraft((0.0, 0.0), (100.0, 0.0), 500.0, name="own")
HEAD_ON = Aircraft((20_000.0, 0.0), (-100.0, 0.0), 500.0, name="int")
ENC = Encounter(OWN, HEAD_ON, 300.0)


class _Scripted:
    """A test planner: answers ``status`` with the nominal path or, with ``away``, a turn north
    (or raises ``raises``, or returns a plan that starts ``offset`` m away), and records the
    options it was given."""

    options: dict = {"guess": None, "search": "global", "time_limit": 10.0}
    multi_hazard = True

    def __init__(self, name, status=Status.NOT_FOUND, raises=None, offset=0.0, away=False):
        self.name, self.status, self.raises, self.offset = name, status, raises, offset
        self.away = away  # fly north at once, away from a conflict on the x axis
        self.calls: list[dict] = []

    def plan(self, situation, limits, **options):
        self.calls.append(dict(options))
        if self.raises is not None:
            raise self.raises
        traj = situation.nominal()
        if self.away:
            p0 = np.asarray(situation.own.position, dtype=float)
            traj = Trajectory.from_waypoints([p0, p0 + (0.0, 50_000.0)], 100.0)
        if self.offset:
            traj = Trajectory(traj.t, traj.p + self.offset, traj.v, traj.a, traj.name)
        return Plan(self.status, f"scripted {self.status}", traj, NoManoeuvre(), None)


@pytest.fixture
def scripted():
    """Register scripted planners by name for one test."""
    names: list[str] = []

    def make(name, **kw):
        p = _Scripted(name, **kw)
        register_method(name, p)
        names.append(name)
        return p

    yield make
    for n in names:
        unregister_method(n)


# --------------------------------------------------------------------------- the policy
def test_policy_checked_names_the_field() -> None:
    assert Policy(method="thesis").checked().method == "thesis"
    cases = [
        ({"method": "no-such-method"}, PtcotError, "no-such-method"),
        ({"method": "thesis", "options": {"bogus": 1}}, FormulationError, "bogus"),
        ({"method": "none", "options": {"x": 1}}, FormulationError, "none"),
        ({"method": "thesis", "fallback": ("nope",)}, FormulationError, "fallback"),
        ({"method": "thesis", "resofach": 0.9}, ScenarioError, "resofach"),
        ({"method": "thesis", "resofach": math.nan}, ScenarioError, "resofach"),
        ({"method": "thesis", "hold": -1.0}, ScenarioError, "hold"),
        ({"method": "thesis", "retry": math.inf}, ScenarioError, "retry"),
        ({"method": "thesis", "warm": "yes"}, ScenarioError, "warm"),
        ({"method": "thesis", "cooperation": "some"}, ScenarioError, "cooperation"),
        ({"method": "thesis", "share": 1.0}, ScenarioError, "share"),
    ]
    for kw, exc, word in cases:
        with pytest.raises(exc, match=word):
            Policy(**kw).checked()


def test_fallback_chain_and_its_grammar() -> None:
    assert Policy(method="nlp-path").chain() == ("nlp-path", *DEFAULT_FALLBACK["nlp-path"])
    assert Policy(method="nlp-path", fallback=()).chain() == ("nlp-path",)
    assert Policy(method="thesis").chain() == ("thesis",)  # no default chain
    # the method itself is never tried twice
    assert Policy(method="mvp", fallback=("mvp", "thesis")).chain() == ("mvp", "thesis")
    assert parse_fallback("AUTO") is None and parse_fallback(None) is None
    assert parse_fallback("none") == () and parse_fallback("") == ()
    assert parse_fallback("nlp-heading+MVP") == ("nlp-heading", "mvp")
    assert parse_fallback(["thesis", " mvp "]) == ("thesis", "mvp")
    with pytest.raises(FormulationError, match="fallback"):
        parse_fallback("none,mvp")


def test_factor_and_margin() -> None:
    # the method's own default (1.1 for the optimisers), raised by the clock's factor
    assert Policy(method="nlp-path").factor() == pytest.approx(1.1)
    assert Policy(method="thesis").factor() == 1.0
    assert Policy(method="thesis").factor(base=1.05) == pytest.approx(1.05)
    assert Policy(method="nlp-path").factor(base=1.05) == pytest.approx(1.1)
    assert Policy(method="nlp-path", resofach=1.3).factor(base=2.0) == pytest.approx(1.3)
    assert Policy(method="thesis", resofach=1.2).margin(1000.0) == pytest.approx(200.0)
    assert Policy(method="thesis").margin(1000.0) == 0.0
    # per method: the policy's factor for a method it does not default to
    assert Policy(method="thesis").factor("nlp-heading") == pytest.approx(1.1)


def test_hold_and_cooperation() -> None:
    p = Policy(method="thesis", hold=5.0)
    assert p.held(10.0, 14.9) and not p.held(10.0, 15.0)
    assert not Policy(method="thesis").held(10.0, 10.0)  # hold 0: never held
    every = Policy(method="thesis")
    assert every.gives_way(2, 1) and every.gives_way(1, 2) and not every.gives_way(1, 1)
    prio = Policy(method="thesis", cooperation="priority")
    assert prio.gives_way(2, 1) and not prio.gives_way(1, 2)
    assert prio.gives_way(1, 2, j_resolves=False)  # one that does not resolve is avoided


def test_retry_rule() -> None:
    r: Retry[str] = Retry(5.0)
    assert r.may_try("A", 0.0, frozenset({"B"})) and "A" not in r
    r.failed("A", 10.0, frozenset({"B", "C"}))
    assert "A" in r and len(r) == 1
    assert not r.may_try("A", 14.9, frozenset({"B", "C"}))
    assert not r.may_try("A", 14.9, frozenset({"C"}))  # fewer to avoid: still waits
    assert r.may_try("A", 14.9, frozenset({"B", "D"}))  # a new one: at once
    assert r.may_try("A", 15.0, frozenset({"B", "C"}))
    assert r.may_try("Z", 11.0, frozenset({"B"}))  # per aircraft
    r.clear("A")
    assert r.may_try("A", 11.0, frozenset({"B", "C"})) and not len(r)


# --------------------------------------------------------------------------- the search
def test_search_tries_the_chain_until_a_plan_is_flown(scripted) -> None:
    fail = scripted("test-replan-fail")
    scripted("test-replan-ok", status=Status.FEASIBLE, away=True)
    eng = Replanner(Policy(method=fail.name, fallback=("test-replan-ok",), options={"search": "x"}))
    out = eng.search(lambda m: (ENC, None))
    assert [a.method for a in out.attempts] == ["test-replan-fail", "test-replan-ok"]
    assert [a.adopted for a in out.attempts] == [False, True]
    assert out.flown is out.attempts[-1] and out.plan is not None
    assert out.attempts[-1].message.endswith("(fallback after test-replan-fail)")
    assert [c["search"] for c in fail.calls] == ["x"]  # the policy's options: its method's
    assert eng.wall_s >= 0.0 and eng.wall_s == pytest.approx(sum(a.wall_s for a in out.attempts))
    # nothing flown: every attempt recorded, none adopted
    eng2 = Replanner(Policy(method=fail.name, fallback=()))
    out2 = eng2.search(lambda m: (ENC, None))
    assert len(out2.attempts) == 1 and out2.flown is None and out2.plan is None


def test_search_warm_starts_and_stops(scripted) -> None:
    p = scripted("test-replan-warm")
    guess = ENC.nominal()
    Replanner(Policy(method=p.name, fallback=())).search(lambda m: (ENC, None), warm=guess)
    assert p.calls[-1]["guess"] is guess and p.calls[-1]["search"] == "local"
    Replanner(Policy(method=p.name, fallback=(), warm=False)).search(
        lambda m: (ENC, None), warm=guess
    )
    assert p.calls[-1]["guess"] is None
    # the options' own guess or search are left alone
    Replanner(Policy(method=p.name, fallback=(), options={"search": "global"})).search(
        lambda m: (ENC, None), warm=guess
    )
    assert p.calls[-1]["guess"] is None and p.calls[-1]["search"] == "global"
    # stop: no further method is started (the first always is)
    q = scripted("test-replan-second")
    out = Replanner(Policy(method=p.name, fallback=(q.name,))).search(
        lambda m: (ENC, None), stop=lambda: True
    )
    assert [a.method for a in out.attempts] == [p.name] and not q.calls


def test_what_is_flown(scripted) -> None:
    """Safe plans that start at the aircraft; an uncertified one only with fly_clearer and
    more clearance than the current plan; errors are attempts, the caller's errors raise."""
    from ptcot_opt.certify import verify

    ok = scripted("test-replan-safe", status=Status.FEASIBLE, away=True)
    off = scripted("test-replan-off", status=Status.FEASIBLE, away=True, offset=5.0)
    out = Replanner(Policy(method=ok.name)).search(lambda m: (ENC, None))
    assert out.flown is not None
    out = Replanner(Policy(method=off.name)).search(lambda m: (ENC, None))
    assert out.flown is None and out.attempts[0].status == "solver-error"
    assert "m from the situation's own aircraft" in out.attempts[0].message

    # an uncertified plan: the nominal straight line, which conflicts head-on
    unc = scripted("test-replan-unc", status=Status.UNCERTIFIED)

    def with_cert(status):  # the scripted plan with a certificate of its clearance
        def plan(situation, limits, **options):
            traj = situation.nominal()
            return Plan(status, "u", traj, NoManoeuvre(), verify(traj, situation))

        return plan

    unc.plan = with_cert(Status.UNCERTIFIED)
    # passing 600 m apart (400 m inside the separation), or worse, a dog-leg into the intruder
    enc = Encounter(OWN, Aircraft((20_000.0, 600.0), (-100.0, 0.0), 500.0), 300.0)
    worse = Trajectory.from_waypoints([(0.0, 0.0), (10_000.0, 600.0), (30_000.0, 600.0)], 100.0)
    assert verify(worse, enc).min_clearance < verify(enc.nominal(), enc).min_clearance < 0.0
    clear = Policy(method=unc.name, fly_clearer=True)
    out = Replanner(clear).search(lambda m: (enc, None), current=worse)
    assert out.flown is not None and "clears more than the current plan" in out.flown.message
    out = Replanner(clear).search(lambda m: (enc, None), current=enc.nominal())
    assert out.flown is None  # not more than the current plan
    out = Replanner(clear).search(lambda m: (enc, None))
    assert out.flown is None  # no current plan to compare with
    out = Replanner(Policy(method=unc.name)).search(lambda m: (enc, None), current=worse)
    assert out.flown is None  # fly_clearer off

    boom = scripted("test-replan-boom", raises=ScenarioError("not this one"))
    out = Replanner(Policy(method=boom.name)).search(lambda m: (ENC, None))
    a = out.attempts[0]
    assert a.status == "solver-error" and not a.adopted and "not this one" in a.message
    # what avoid() itself refuses is an attempt too (here: no situation at all)
    out = Replanner(Policy(method=ok.name)).search(lambda m: ("nothing", None))
    a = out.attempts[0]
    assert (
        a.status == "solver-error"
        and a.plan is None
        and "avoid() raised ScenarioError" in a.message
    )
    bad = scripted("test-replan-bad", raises=FormulationError("bad option"))
    with pytest.raises(FormulationError, match="bad option"):
        Replanner(Policy(method=bad.name)).search(lambda m: (ENC, None))


# --------------------------------------------------------------------------- the share step
@dataclass
class _C:
    ok: bool


def test_share_step_passes_and_closing_check() -> None:
    """Members plan in passes (one failing search per method), then the closing check drops
    the plans that fail, re-checking the rest."""
    calls: list[tuple[int, tuple[int, ...], str]] = []
    fails = {(1, "a")}  # member 1 finds nothing with method a

    def plan(j, later, method):
        calls.append((j, tuple(later), method))
        return None if (j, method) in fails else f"p{j}{method}"

    dropped: list[int] = []
    bad = {2}

    def certify(j, p):
        return _C(ok=j not in bad or 0 in dropped)

    def drop(j, p, c):
        dropped.append(j)
        bad.discard(j)

    stand, any_dropped = share_step([0, 1, 2], ("a", "b"), plan, certify, drop)
    assert calls == [(0, (1, 2), "a"), (1, (2,), "a"), (1, (2,), "b"), (2, (), "b")]
    assert dropped == [2] and any_dropped
    assert sorted(stand) == [0, 1] and stand[0][0] == "p0a" and stand[1][0] == "p1b"
    # nothing planned: nothing stands; a stop before the first member plans nothing
    assert share_step([0], ("a",), lambda *a: None, certify, drop) == ({}, False)
    assert share_step([0], ("a",), plan, certify, drop, stop=lambda: True) == ({}, False)


# --------------------------------------------------------------------------- both clocks
def _fleet() -> Fleet:
    """Two aircraft head-on, 60 km apart at 200 m/s (BlueSky's picture, synthetic)."""
    lon = math.degrees(60_000.0 / 6_371_000.0)
    return Fleet.build(
        0.0,
        ("OWN", "INT"),
        lat=np.zeros(2),
        lon=np.array([0.0, lon]),
        v_east=np.array([200.0, -200.0]),
        v_north=np.zeros(2),
        v_hi=np.full(2, 250.0),
    )


def test_the_fallback_rule_is_flown_by_both_clocks(scripted) -> None:
    """One rule, written once in the engine: a method that gives nothing to fly is followed by
    the policy's fallback, whose plan is flown, in ``ptcot simulate``'s loop and in the BlueSky
    plugin alike; and without a fallback neither flies anything."""
    fail = scripted("test-replan-nothing")
    # the closed loop
    a, b = flows(2).aircraft
    sc = SimScenario("pair", (a, b))
    res = simulate(sc, fail.name, fallback="thesis-position", duration=60.0)
    methods = [(p.method, p.adopted) for p in res.plans]
    assert methods[:2] == [(fail.name, False), ("thesis-position", True)]
    assert "fallback after test-replan-nothing" in res.plans[1].message
    assert res.settings["fallback"] == ["thesis-position"]
    alone = simulate(sc, fail.name, duration=60.0)
    assert alone.plans and not any(p.adopted for p in alone.plans)
    # the BlueSky plugin, on the same rule
    plugin = Resolver(Settings(method=fail.name, fallback=("thesis-position",)).checked())
    commands = plugin.step(_fleet(), {0: {1}, 1: {0}}, may_resolve=[0])
    kinds = [(e.kind, e.method) for e in plugin.log]
    assert kinds == [("fail", fail.name), ("plan", "thesis-position")]
    assert 0 in commands and "OWN" not in plugin.failed
    nothing = Resolver(Settings(method=fail.name, fallback=()).checked())
    assert not nothing.step(_fleet(), {0: {1}, 1: {0}}, may_resolve=[0])
    assert "OWN" in nothing.failed
    with pytest.raises(FormulationError, match="fallback"):
        simulate(sc, fail.name, fallback="no-such-method", duration=10.0)


def test_resolve_plans_again_with_the_aircraft_a_plan_conflicts_with(scripted) -> None:
    """A plan the clock's check finds in conflict with aircraft outside its situation is not
    flown; they join, and it is made again, at most ``rounds`` more times."""
    ok = scripted("test-replan-rounds", status=Status.FEASIBLE, away=True)
    built: list[frozenset] = []

    def situation(against):
        built.append(against)
        return lambda m: (ENC, None)

    def check(plan):  # the picture: C and D are in the way until both are planned against
        return frozenset({"C", "D"}) - built[-1]

    seen: list = []
    out = Replanner(Policy(method=ok.name, rounds=2)).resolve(
        frozenset({"B"}), situation, check=check, record=seen.append
    )
    assert built == [frozenset({"B"}), frozenset({"B", "C", "D"})]
    assert [a.adopted for a in out.attempts] == [False, True] and seen == list(out.attempts)
    first = out.attempts[0]
    assert first.conflicts == frozenset({"C", "D"}) and first.against == frozenset({"B"})
    assert "not flown: it conflicts with C, D within the look-ahead" in first.message
    assert out.flown is not None and out.flown.against == frozenset({"B", "C", "D"})

    # out of rounds: nothing flown, the last conflicts reported
    built.clear()
    always = Replanner(Policy(method=ok.name, rounds=1)).resolve(
        frozenset({"B"}), situation, check=lambda plan: frozenset({f"X{len(built)}"})
    )
    assert always.flown is None and len(always.attempts) == 2
    assert always.conflicts == frozenset({"X2"})
    # rounds 0: one search; the check still refuses a plan in conflict
    once = Replanner(Policy(method=ok.name)).resolve(
        frozenset(), situation, check=lambda plan: frozenset({"C"})
    )
    assert len(once.attempts) == 1 and once.flown is None
    with pytest.raises(ScenarioError, match="rounds"):
        Policy(method="thesis", rounds=-1).checked()
    with pytest.raises(ScenarioError, match="rounds"):
        Policy(method="thesis", rounds=1.5).checked()


def test_default_cooperation_is_priority_for_the_local_optimisers() -> None:
    """cooperation None: each giving-way aircraft's method decides (benchmarks/RESULTS.md,
    "sim": priority cut nlp-path's replans and conflicts in the random airspace)."""
    from ptcot_opt.sim.replan import default_cooperation

    assert [default_cooperation(m) for m in ("nlp-path", "nlp-heading", "scp-path")] == [
        "priority"
    ] * 3
    assert [default_cooperation(m) for m in ("thesis", "qp-speed", "none")] == ["all"] * 3
    auto = Policy(method="thesis", cooperation=None).checked()
    assert auto.gives_way(1, 2)  # thesis: everybody resolves
    assert not auto.gives_way(1, 2, method="nlp-path")  # an optimiser keeps to the index
    assert auto.gives_way(2, 1, method="nlp-path")
    assert Policy(method="nlp-path", cooperation="all").gives_way(1, 2)  # a choice wins
    res = simulate(flows(2), "thesis-position", duration=10.0)
    assert res.settings["cooperation"] is None
    assert res.settings["cooperation_used"] == {"thesis-position": "all"}


def test_a_new_policy_keeps_the_memory_and_the_totals() -> None:
    """``PTCOT SET`` during a run: the retry memory and the planning time carry over, and a
    failure on record waits the new retry period from when it failed."""
    eng = Replanner(Policy(method="thesis", retry=5.0))
    eng.retry.failed("A", 10.0, frozenset({"B"}))
    eng.wall_s, eng.cpu_s = 3.0, 2.0
    new = eng.with_policy(Policy(method="thesis", retry=20.0))
    assert (new.wall_s, new.cpu_s) == (3.0, 2.0) and "A" in new.retry
    assert not new.retry.may_try("A", 29.0, frozenset({"B"}))
    assert new.retry.may_try("A", 30.0, frozenset({"B"}))
    plugin = Resolver(Settings(method="thesis"))
    plugin.failed.failed("OWN", 1.0, frozenset({"INT"}))
    plugin.settings = Settings(method="thesis", retry=1.0)
    assert "OWN" in plugin.failed and plugin.failed.may_try("OWN", 2.0, frozenset({"INT"}))
