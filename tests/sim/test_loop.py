"""The closed loop (ptcot_opt.sim.loop): tracks, arrivals, replanning, resume, cooperation,
prediction, robustness to any planner status, and determinism (also across processes)."""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ptcot_opt import Plan, Status, available_methods, register_method
from ptcot_opt.exceptions import BackendNotFound, FormulationError, ScenarioError
from ptcot_opt.planning import NoManoeuvre, unregister_method
from ptcot_opt.sim import SimAircraft, SimScenario, flows, simulate, super_ring
from ptcot_opt.sim.agents import AVOID
from ptcot_opt.sim.io import tracks_document
from ptcot_opt.sim.loop import MAX_DURATION, _Loop
from ptcot_opt.sim.metrics import evaluate
from ptcot_opt.sim.motion import is_straight
from ptcot_opt.sim.replan import Policy

SRC = str(Path(__file__).resolve().parents[2] / "src")


def _contiguous(result):
    for k, rows in enumerate(result.tracks):
        assert rows[0, 0] == 0.0
        assert rows[-1, 1] == result.t_leave[k]
        np.testing.assert_array_equal(rows[1:, 0], rows[:-1, 1])
        dt = (rows[:-1, 1] - rows[:-1, 0])[:, None]
        end = rows[:-1, 2:4] + rows[:-1, 4:6] * dt + 0.5 * rows[:-1, 6:8] * dt * dt
        np.testing.assert_allclose(end, rows[1:, 2:4], rtol=0, atol=1e-6)


# --------------------------------------------------------------------------- no resolution
def test_head_on_without_resolution_collides_and_both_arrive_on_time():
    res = simulate(super_ring(2), "none")
    _contiguous(res)
    assert res.arrived.all()
    np.testing.assert_allclose(res.t_leave, 990.0, rtol=1e-12)  # (100 km - 1 km) / 100 m/s
    assert res.duration == pytest.approx(990.0)
    # at t = 190 the loss would start exactly at the look-ahead's end (touching is no loss)
    assert list(res.conflicts) == [(0, 1)] and res.conflicts[(0, 1)].t_detect == 191.0
    m = evaluate(res)
    assert (m.conflicts, m.los, m.ipr) == (1, 1, 0.0)
    assert m.severity == pytest.approx(1.0)  # the centres meet at the ring's centre
    (loss,) = m.losses
    assert loss.intervals[0] == pytest.approx((490.0, 510.0))
    assert m.extra_path_m == pytest.approx(0.0, abs=1e-6)
    assert m.delay_s == pytest.approx(0.0, abs=1e-9)
    assert m.plans == 0


def test_duration_caps_the_run_and_aircraft_in_flight_have_tracks_to_the_end():
    res = simulate(super_ring(4), "none", duration=100.5, cd_dt=2.0)
    _contiguous(res)
    assert res.duration == 100.5 and not res.arrived.any()
    np.testing.assert_array_equal(res.t_leave, 100.5)
    assert res.cycles == 51


def test_by_default_a_run_lasts_until_every_aircraft_arrived_at_most_3600_s():
    far = SimAircraft("far", (0.0, 0.0), (100.0, 0.0), 1000.0, (1_000_000.0, 0.0))
    res = simulate(SimScenario("far", (far,)), "none", cd_dt=100.0)
    assert res.duration == MAX_DURATION == 3600.0 and res.cycles == 36
    assert not res.arrived.any() and res.t_leave[0] == 3600.0
    _contiguous(res)


@pytest.mark.parametrize(("y0", "los"), [(-18_500.0, 1), (-40_000.0, 0)])
def test_a_loss_counts_only_while_both_aircraft_are_in_the_simulation(y0, los):
    """A arrives at (0, 0) (leaving at x = -1 km, t = 190 s); B flies north along x = -1.5 km.
    Passing at t = 185 s it meets A; passing at t = 400 s it crosses where A left, after A
    has gone: no loss (A's track ends when it leaves)."""
    a = SimAircraft("A", (-20_000.0, 0.0), (100.0, 0.0), 1000.0, (0.0, 0.0))
    b = SimAircraft("B", (-1_500.0, y0), (0.0, 100.0), 1000.0, (-1_500.0, 40_000.0))
    res = simulate(SimScenario("leave", (a, b)), "none", cd_dt=5.0)
    assert res.arrived.all() and res.t_leave[0] == pytest.approx(190.0)
    m = evaluate(res)
    assert m.los == los
    if los:
        assert m.losses[0].intervals[-1][1] <= res.t_leave[0] + 1e-9


def test_the_progress_bar_goes_to_stderr(capsys):
    simulate(super_ring(2), "none", duration=50.0, cd_dt=5.0, progress=True)
    captured = capsys.readouterr()
    assert "cycle" in captured.err and "10/10" in captured.err and not captured.out


# --------------------------------------------------------------------------- resolution
def test_priority_lower_index_keeps_its_path_and_nobody_loses_separation():
    res = simulate(flows(2), "thesis-position", cooperation="priority", duration=700)
    _contiguous(res)
    assert res.plans and {p.aircraft for p in res.plans} == {1}
    assert res.tracks[0].shape[0] == 1  # A0 flew its straight route
    m = evaluate(res)
    assert m.los == 0 and m.conflicts == 1 and m.ipr == 1.0
    assert res.arrived.all()
    kinds = [e.kind for e in res.events]
    assert kinds.count("resume") == 1 and kinds.count("arrival") == 2
    assert m.extra_path_m > 0.0 and m.delay_s > 0.0


def test_intent_prediction_lets_the_second_aircraft_see_the_first_plan():
    res = simulate(flows(2), "thesis-position", predict="intent", duration=700)
    # A0 plans first (index order); B0 then checks its route against A0's dog-leg: clear
    assert [(p.aircraft, p.adopted) for p in res.plans] == [(0, True)]
    assert evaluate(res).los == 0


def test_a_non_cooperative_aircraft_flies_straight_and_the_other_resolves():
    base = flows(2)
    a, b = base.aircraft
    b = SimAircraft(b.name, b.position, b.velocity, b.radius, b.goal, cooperative=False)
    res = simulate(SimScenario("nc", (a, b)), "thesis-position", duration=700)
    assert {p.aircraft for p in res.plans} == {0}
    assert res.tracks[1].shape[0] == 1
    assert evaluate(res).los == 0


def test_per_aircraft_methods_and_none():
    a, b = flows(2).aircraft
    a = SimAircraft(a.name, a.position, a.velocity, a.radius, a.goal, method="none")
    res = simulate(SimScenario("mixed", (a, b)), "thesis-position", duration=700)
    assert {p.aircraft for p in res.plans} == {1}
    assert {p.method for p in res.plans} == {"thesis-position"}


def _one_cycle(
    sc: SimScenario,
    method: str,
    plan,
    *,
    lookahead: float = 300.0,
    plan_horizon: float = 360.0,
    predict: str = "state",
    warm_replan: bool = True,
) -> _Loop:
    """A loop on ``sc`` whose aircraft 0 flies ``plan`` (a planner's plan), after one cycle at
    t = 0 (cd_dt 1 s, cooperation all; the policy ``simulate`` builds)."""
    policy = Policy(
        method=method, fallback=(), fly_clearer=True, intent=predict == "intent", warm=warm_replan
    )
    loop = _Loop(
        sc,
        policy,
        cd_dt=1.0,
        lookahead=lookahead,
        plan_horizon=plan_horizon,
        t_max=10.0,
        progress=False,
    )
    loop.agents[0].replace_plan(0.0, plan, AVOID)
    loop.cycle(0.0)
    return loop


class _Record:
    """A multi-hazard test planner that records the intruders it is given."""

    name = "test-sim-record"
    options: dict = {}
    multi_hazard = True

    def __init__(self):
        self.seen = []

    def plan(self, situation, limits, **options):
        self.seen.append(tuple(type(x).__name__ for x in situation.intruders))
        return Plan(Status.NOT_FOUND, "recorded", situation.nominal(), NoManoeuvre(), None)


@pytest.mark.parametrize(("predict", "seen"), [("intent", [("Traffic",)]), ("state", [])])
def test_intent_predictions_of_manoeuvring_aircraft_are_their_plans(predict, seen):
    """A0 (no resolution) flies a dog-leg that meets B0 at (0, 5 km) at t = 350 s; its state
    line (north, 30 km west of B0) never comes near. Only the intent shows the conflict."""
    from ptcot_opt import Trajectory

    rec = _Record()
    register_method(rec.name, rec)
    try:
        a, b = flows(2).aircraft
        a = SimAircraft(a.name, a.position, a.velocity, a.radius, a.goal, method="none")
        sc = SimScenario("dog", (a, b))
        dog = Trajectory.from_waypoints([(-30_000, 0), (-30_000, 5_000), (30_000, 5_000)], 100)
        loop = _one_cycle(sc, rec.name, dog, lookahead=400.0, plan_horizon=400.0, predict=predict)
    finally:
        unregister_method(rec.name)
    assert rec.seen == seen
    if seen:
        assert loop.plans[0].aircraft == 1 and loop.plans[0].intruders == (0,)


# --------------------------------------------------------------------------- robustness
class _Fixed:
    """A test planner that always answers ``status`` (keeping the nominal trajectory), or
    raises, or returns a plan that starts somewhere else."""

    options: dict = {}
    multi_hazard = True

    def __init__(self, name, status=None, raises=False, offset=False):
        self.name, self.status, self.raises, self.offset = name, status, raises, offset

    def plan(self, situation, limits, **options):
        if self.raises:
            raise RuntimeError("boom")
        traj = situation.nominal()
        if self.offset:
            from ptcot_opt import Trajectory

            traj = Trajectory(traj.t, traj.p + 5000.0, traj.v, traj.a)
        return Plan(self.status, "by design", traj, NoManoeuvre(reason="test"), None)


@pytest.fixture
def fixed_planners():
    made = {
        "test-sim-lost": _Fixed("test-sim-lost", Status.NOT_FOUND),
        "test-sim-boom": _Fixed("test-sim-boom", raises=True),
        "test-sim-away": _Fixed("test-sim-away", Status.FEASIBLE, offset=True),
    }
    for name, p in made.items():
        register_method(name, p)
    yield made
    for name in made:
        unregister_method(name)


@pytest.mark.parametrize(
    ("method", "status"),
    [
        ("test-sim-lost", "not-found"),
        ("test-sim-boom", "solver-error"),
        ("test-sim-away", "solver-error"),  # certify() refuses a plan that starts elsewhere
    ],
)
def test_any_status_keeps_the_current_plan_and_is_counted(fixed_planners, method, status):
    res = simulate(flows(2), method, duration=400, cd_dt=2.0, retry_dt=20.0)
    _contiguous(res)
    assert res.plans and not any(p.adopted for p in res.plans)
    assert {p.status for p in res.plans} == {status}
    assert all(rows.shape[0] == 1 for rows in res.tracks)  # both kept their routes
    # retried every retry_dt seconds against the same aircraft, not every cycle
    times = sorted({p.t for p in res.plans})
    assert all(b - a >= 20.0 for a, b in itertools.pairwise(times))
    m = evaluate(res)
    assert m.los == 1 and m.plans == len(res.plans) and m.flown_plans == 0
    assert sum(m.statuses.values()) == m.plans


def test_several_intruders_are_handed_over_and_multi_hazard_plans_are_flown():
    res = simulate(super_ring(4), "thesis", duration=400, cd_dt=5.0)
    assert res.plans
    assert all(len(p.intruders) >= 1 for p in res.plans)
    # the rule-based planners plan situations (multi_hazard): plans against several
    # intruders at once are certified and flown
    assert any(len(p.intruders) > 1 and p.adopted for p in res.plans)
    assert evaluate(res).los == 0


# --------------------------------------------------------------------------- determinism
_SCRIPT = """
import hashlib, json, sys
from ptcot_opt.sim import flows, simulate
from ptcot_opt.sim.io import tracks_document
res = simulate(flows(4), "thesis-position", duration=500, cd_dt=2.0)
print(hashlib.sha256(json.dumps(tracks_document(res)).encode()).hexdigest())
"""


def _digest(res):
    return hashlib.sha256(json.dumps(tracks_document(res)).encode()).hexdigest()


def test_same_scenario_and_options_give_identical_tracks_also_in_a_fresh_process():
    one = simulate(flows(4), "thesis-position", duration=500, cd_dt=2.0)
    two = simulate(flows(4), "thesis-position", duration=500, cd_dt=2.0)
    for a, b in zip(one.tracks, two.tracks, strict=True):
        np.testing.assert_array_equal(a, b)
    assert [(e.t, e.kind, e.aircraft, e.other) for e in one.events] == [
        (e.t, e.kind, e.aircraft, e.other) for e in two.events
    ]
    proc = subprocess.run(
        [sys.executable, "-c", _SCRIPT],
        capture_output=True,
        text=True,
        check=True,
        timeout=300,
        env={"PYTHONPATH": SRC, "PATH": "/usr/bin:/bin"},
    )
    assert proc.stdout.strip() == _digest(one)


# --------------------------------------------------------------------------- input
def test_bad_settings_raise_with_the_field_name():
    sc = super_ring(2)
    with pytest.raises(ScenarioError, match="cd_dt"):
        simulate(sc, "none", cd_dt=0)
    with pytest.raises(ScenarioError, match="lookahead"):
        simulate(sc, "none", lookahead=math.nan)
    with pytest.raises(ScenarioError, match="predict"):
        simulate(sc, "none", predict="psychic")
    with pytest.raises(ScenarioError, match="cooperation"):
        simulate(sc, "none", cooperation="some")
    with pytest.raises(ScenarioError, match="plan_horizon"):
        simulate(sc, "none", plan_horizon=100.0)
    with pytest.raises(BackendNotFound, match="nope"):
        simulate(sc, "nope")
    with pytest.raises(FormulationError, match="bogus"):
        simulate(sc, "thesis", options={"bogus": 1})
    with pytest.raises(FormulationError, match="none"):
        simulate(sc, "none", options={"time_limit": 1})
    with pytest.raises(ScenarioError, match="scenario"):
        simulate(super_ring, "none")  # type: ignore[arg-type]


@pytest.mark.slow
@pytest.mark.skipif("mvp" not in available_methods(), reason="bluesky-simulator not installed")
def test_mvp_resolves_the_crossing_and_both_resume():
    res = simulate(flows(2), "mvp", duration=800)
    m = evaluate(res)
    assert m.los == 0 and res.arrived.all()
    flown = [p for p in res.plans if p.adopted]
    assert flown and [e.kind for e in res.events].count("resume") == len(flown)
    assert not is_straight(res.trajectories()[flown[0].aircraft])


class _RecordGuess(_Record):
    """A test planner that takes a guess, and records the one it is given."""

    name = "test-sim-guess"

    def __init__(self):
        from ptcot_opt.planning import Option, Options

        super().__init__()
        self.options = Options(
            guess=Option(None, "trajectory", optional=True),
            search=Option("global", "choice", choices=("global", "local")),
        )
        self.given = []

    def plan(self, situation, limits, **options):
        self.given.append((options["guess"], options["search"]))
        return super().plan(situation, limits, **options)


@pytest.mark.parametrize("warm", [True, False])
def test_a_replan_starts_from_the_flown_plan(warm):
    """A0 flies a planner's dog-leg that still crosses B0's route: its replan gets the rest of
    that plan as the guess, with a local search (warm_replan), or nothing (cold)."""
    from ptcot_opt import Trajectory

    rec = _RecordGuess()
    register_method(rec.name, rec)
    try:
        a = SimAircraft("A0", (-20_000.0, 0.0), (100.0, 0.0), 1000.0, (20_000.0, 0.0))
        b = SimAircraft("B0", (0.0, -20_000.0), (0.0, 100.0), 1000.0, (0.0, 20_000.0), "none")
        dog = Trajectory.from_waypoints([(-20_000, 0), (-10_000, 500), (20_000, 500)], 100)
        _one_cycle(SimScenario("guess", (a, b)), rec.name, dog, warm_replan=warm)
    finally:
        unregister_method(rec.name)
    ((guess, search),) = rec.given
    if warm:
        assert isinstance(guess, Trajectory) and search == "local"
        t = np.linspace(0.0, 300.0, 31)
        np.testing.assert_allclose(guess.position(t), dog.position(t), atol=1e-9)
    else:
        assert guess is None and search == "global"


class _Margin(_Record):
    """A test planner that records the planning margin it is given."""

    name = "test-sim-margin"

    def plan(self, situation, limits, **options):
        self.seen.append(situation.limits.margin)
        return Plan(Status.NOT_FOUND, "recorded", situation.nominal(), NoManoeuvre(), None)


def test_the_local_optimisers_plan_with_a_10_percent_margin_by_default():
    """default_resofach: a method that takes a guess (a local optimiser, whose minimal plan
    lies on the separation) gets RFACH 1.1, a 200 m margin on 1 km radii; the rule-based
    and one-shot methods 1.0; an explicit factor applies to every method."""
    from ptcot_opt.sim import default_resofach

    assert {m: default_resofach(m) for m in ("nlp-path", "nlp-heading", "scp-path")} == {
        "nlp-path": 1.1, "nlp-heading": 1.1, "scp-path": 1.1}  # fmt: skip
    for m in ("thesis", "thesis-position", "thesis-speed", "qp-speed", "mvp", "none"):
        assert default_resofach(m) == 1.0, m

    class _Optimiser(_Margin):
        name = "test-sim-optimiser"
        options = {"guess": None, "search": "global"}

    rec = _Optimiser()
    register_method(rec.name, rec)
    try:
        default = simulate(flows(2), rec.name, duration=3)
        n = len(rec.seen)
        explicit = simulate(flows(2), rec.name, duration=3, resofach=1.0)
    finally:
        unregister_method(rec.name)
    assert rec.seen[1:n] == pytest.approx([200.0] * (n - 1)) and n > 1
    assert rec.seen[n + 1 :] == [0.0] * (len(rec.seen) - n - 1)
    assert default.settings["resofach_used"] == {rec.name: 1.1}
    assert explicit.settings["resofach_used"] == {rec.name: 1.0}


def test_warm_replan_is_checked():
    with pytest.raises(ScenarioError, match="warm_replan"):
        simulate(flows(2), "none", duration=1, warm_replan="yes")


def test_resofach_plans_with_a_margin_and_checks_without_it():
    """RFACH 1.05 on 1 km radii: planners get a 100 m margin ((f - 1) 2 r); the checks and the
    metrics keep the separation itself."""
    rec = _Margin()
    register_method(rec.name, rec)
    try:
        res = simulate(flows(2), rec.name, duration=3, resofach=1.05)
        plain = simulate(flows(2), rec.name, duration=3)
    finally:
        unregister_method(rec.name)
    # each run plans once on a fixed crossing first (the warm-up, default limits)
    with_rfach, without = rec.seen[1:3], rec.seen[4:]
    assert with_rfach == pytest.approx([100.0, 100.0]) and without == [0.0, 0.0]
    assert res.settings["resofach"] == 1.05 and plain.settings["resofach"] is None
    assert plain.settings["resofach_used"] == {rec.name: 1.0}
    for bad in (0.9, float("nan"), "1.05"):
        with pytest.raises(ScenarioError, match="resofach"):
            simulate(flows(2), "none", duration=1, resofach=bad)
