"""nlp-heading and nlp-path: certified plans, honest statuses, the thesis cases, properties."""

from __future__ import annotations

import math
import time
from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptcot_opt import (
    Aircraft,
    Encounter,
    FormulationError,
    Limits,
    Situation,
    Status,
    available_methods,
    avoid,
    scenarios,
    verify,
)
from ptcot_opt.measures import measure
from ptcot_opt.planners.nlp import NLPManoeuvre
from ptcot_opt.solvers import casadi as casadi_

MODES = ("nlp-heading", "nlp-path")
T51 = (1, 2, 3, 4, 5)


LIMIT = 120.0  # s: a time limit that a loaded machine does not reach


@cache
def solved(method: str, case: int, **kw: object) -> object:
    """One avoid() per (method, case) for the whole module (they are the slow part). A
    generous time limit: these tests check plans and records, and with the search's four
    starts a loaded test machine (load 12) cut the default 10 s before every start ran."""
    return avoid(scenarios.thesis("5.1", case), method, time_limit=LIMIT)


@cache
def thesis_plan(case: int) -> object:
    return avoid(scenarios.thesis("5.1", case), "thesis-position")


def sampled_min_distance(plan: object, enc: Encounter, n: int = 6001) -> float:
    t = np.linspace(0.0, enc.horizon, n)
    d = plan.trajectory.position(t) - enc.intruder_trajectory().position(t)
    return float(np.hypot(d[:, 0], d[:, 1]).min())


def cross_track(plan: object, enc: Encounter, t: np.ndarray) -> np.ndarray:
    e1 = enc.own.v / enc.own.speed
    e2 = np.array([-e1[1], e1[0]])
    return (plan.trajectory.position(t) - enc.own.p) @ e2


# --------------------------------------------------------------------------- registry
def test_registered_and_available() -> None:
    names = available_methods()
    assert "nlp-heading" in names and "nlp-path" in names
    # a converged NLP is a local optimum; "infeasible" is local infeasibility (issue 11, 4-5)
    assert casadi_.map_status("Solve_Succeeded") is Status.LOCALLY_OPTIMAL
    assert casadi_.map_status("Solved_To_Acceptable_Level") is Status.FEASIBLE
    assert casadi_.map_status("Infeasible_Problem_Detected") is Status.NOT_FOUND
    assert casadi_.map_status("Restoration_Failed") is Status.SOLVER_ERROR
    assert casadi_.map_status("something new") is Status.SOLVER_ERROR
    # fatrop's return flags through the same table, its raw names kept
    assert casadi_.map_status("Success", "fatrop") is Status.LOCALLY_OPTIMAL
    assert casadi_.map_status("StopAtAcceptablePoint", "fatrop") is Status.FEASIBLE
    assert casadi_.map_status("LocalInfeasibility", "fatrop") is Status.NOT_FOUND
    for raw in ("MaxIterExceeded", "LineSearchFailed", "Exception", "Solve_Succeeded", "TimeLimit"):
        assert casadi_.map_status(raw, "fatrop") is Status.SOLVER_ERROR
    assert casadi_.map_status("Success") is Status.SOLVER_ERROR  # not an IPOPT status
    assert casadi_.map_status("User_Requested_Stop") is Status.SOLVER_ERROR
    assert not any(s is Status.OPTIMAL for t in casadi_.SOLVER_STATUS.values() for s in t.values())
    assert set(casadi_.SOLVER_STATUS) == set(casadi_.BACKENDS) == {"ipopt", "fatrop"}


# --------------------------------------------------------------------------- thesis cases
@pytest.mark.parametrize("case", T51)
@pytest.mark.parametrize("method", MODES)
def test_thesis_cases_certified(method: str, case: int) -> None:
    enc = scenarios.thesis("5.1", case)
    plan = solved(method, case)
    assert plan.status is Status.LOCALLY_OPTIMAL, plan.message
    assert plan.safe
    assert plan.stats.backend == "casadi-fatrop"  # the default backend
    assert plan.stats.raw_status in casadi_.FATROP_STATUS
    assert casadi_.map_status(plan.stats.raw_status, "fatrop") is plan.status
    # an independent exact check agrees, and brute-force sampling agrees with it
    cert = verify(plan.trajectory, enc)
    assert cert.ok and cert.min_separation >= enc.required_separation
    sampled = sampled_min_distance(plan, enc)
    assert sampled >= cert.min_separation - 1e-6
    assert sampled <= cert.min_separation + 5.0
    man = plan.manoeuvre
    assert isinstance(man, NLPManoeuvre) and man.kind == method
    # the search's records: one per start (the rule's side, its mirror, and the speed-only and
    # nominal starts), each with its label, status and objective
    labels = [s["warm_start"] for s in man.sides]
    assert {"thesis", "mirror"} <= set(labels) and len(set(labels)) == len(labels)
    assert all({"status", "objective", "class"} <= set(s) for s in man.sides)
    assert man.warm_start == "thesis-position"
    # back on the nominal path with the nominal heading at the horizon
    T = enc.horizon
    assert abs(cross_track(plan, enc, np.array([T]))[0]) < 1e-3
    v_end = plan.trajectory.velocity(T)
    assert np.allclose(v_end / np.hypot(*v_end), enc.own.v / enc.own.speed, atol=1e-6)


@pytest.mark.parametrize("case", T51)
def test_heading_mode_limits(case: int) -> None:
    enc = scenarios.thesis("5.1", case)
    plan = solved("nlp-heading", case)
    lim = enc.limits
    speeds = np.hypot(*plan.trajectory.v.T)
    assert np.allclose(speeds, enc.own.speed)  # constant speed, as the thesis's position change
    psi = np.arctan2(plan.trajectory.v[:, 1], plan.trajectory.v[:, 0]) - math.radians(
        enc.own.heading_deg
    )
    psi = (psi + math.pi) % (2 * math.pi) - math.pi
    dt = np.diff(plan.trajectory.t)
    rate = np.abs(np.diff(np.concatenate([[0.0], psi]))) / np.concatenate([dt[:1], dt[:-1]])
    assert rate.max() <= lim.turn_rate_max * (1 + 1e-6)
    assert np.abs(psi).max() <= lim.max_heading_change + 1e-9
    assert plan.manoeuvre.peak_turn_rate <= lim.turn_rate_max * (1 + 1e-6)
    # the only bounds verify() reports are the small heading steps at the breakpoints
    assert all(b.instantaneous and b.bound == "turn_rate_max" for b in plan.certificate.exceeded)


@pytest.mark.parametrize("case", T51)
def test_path_mode_obeys_every_bound_exactly(case: int) -> None:
    enc = scenarios.thesis("5.1", case)
    plan = solved("nlp-path", case)
    # exact bounds check over every instant: speed, |a|, turn rate, heading, no jumps
    assert plan.certificate.exceeded == (), [str(b) for b in plan.certificate.exceeded]
    assert plan.manoeuvre.peak_turn_rate <= enc.limits.turn_rate_max * (1 + 1e-6)
    v_lo, v_hi = enc.limits.speed_bounds(enc.own.speed)
    assert v_lo - 1e-6 <= plan.manoeuvre.min_speed <= plan.manoeuvre.max_speed <= v_hi + 1e-6


@pytest.mark.parametrize("case", T51)
@pytest.mark.parametrize("method", MODES)
def test_deviation_goal_against_thesis_dogleg(method: str, case: int) -> None:
    """Issue goal: max cross-track <= 0.7x the thesis-position plan, keeping 3 deg/s."""
    enc = scenarios.thesis("5.1", case)
    ours = solved(method, case)
    ref = thesis_plan(case)
    assert ref.safe
    ref_dev = measure(ref.trajectory, enc).max_cross_track
    assert ours.manoeuvre.max_cross_track <= 0.7 * ref_dev
    # the metric is exact: dense sampling never exceeds it, and gets close to it
    t = np.linspace(0.0, enc.horizon, 30001)
    dense = np.abs(cross_track(ours, enc, t)).max()
    assert dense <= ours.manoeuvre.max_cross_track + 1e-6
    assert dense >= ours.manoeuvre.max_cross_track - 1.0


@pytest.mark.parametrize(
    ("case", "better"), [(1, True), (2, True), (3, False), (4, False), (5, True)]
)
def test_reports_whether_thesis_side_was_better(case: int, better: bool) -> None:
    """The thesis's rule turns left in every Table 5.1 case; right is better in cases 3-4."""
    plan = solved("nlp-heading", case)
    man = plan.manoeuvre
    assert man.thesis_side == 1
    assert man.thesis_side_better is better
    assert man.side == (1 if better else -1)
    objs = {s["side"]: s["objective"] for s in man.sides if s["certified"]}
    assert plan.objective == pytest.approx(min(objs.values()))


def test_build_once_then_reuse() -> None:
    enc = scenarios.thesis("5.1", 2)
    first = avoid(enc, "nlp-heading", n_steps=40)
    again = avoid(enc, "nlp-heading", n_steps=40)
    assert again.stats.extra["cached_build"] is True and again.stats.build_time == 0.0
    assert again.objective == pytest.approx(first.objective, rel=1e-9)


# --------------------------------------------------------------------------- options
def test_instantaneous_turns_like_for_like() -> None:
    enc = scenarios.thesis("5.1", 1)
    lim = enc.limits.replace(turn_rate_max=None)
    plan = avoid(enc, "nlp-heading", limits=lim, n_steps=75)
    assert plan.safe
    assert plan.manoeuvre.peak_turn_rate > enc.limits.turn_rate_max  # it did use the freedom
    assert plan.manoeuvre.max_cross_track <= solved("nlp-heading", 1).manoeuvre.max_cross_track


def test_fixed_arrival_path() -> None:
    enc = scenarios.thesis("5.1", 1)
    plan = avoid(enc, "nlp-path", fixed_arrival=True, n_steps=75)
    assert plan.safe, plan.message
    # on the nominal schedule at the end of the window (the formulation's x_N = s_nom(T))
    T = enc.horizon
    e1 = enc.own.v / enc.own.speed
    lag = (enc.nominal().position(T) - plan.trajectory.position(T)) @ e1
    assert abs(lag) < 1e-3 * enc.own.speed
    # arrival_delay is measures' one definition: abeam the goal, which this case's plan
    # passes mid-manoeuvre (the goal is at t = 200 s), so it may be late there
    assert plan.manoeuvre.arrival_delay == pytest.approx(measure(plan.trajectory, enc).delay)


def test_sampling_margin_repair_loop() -> None:
    """With no sampling margin on a coarse grid, separation is lost between samples at
    first; the loop raises the margin until the exact check passes."""
    enc = scenarios.thesis("5.1", 5)
    plan = avoid(enc, "nlp-heading", n_steps=25, sample_margin=0.0, sides="thesis")
    attempt = plan.manoeuvre.sides[0]
    assert attempt["rounds"] > 1 and attempt["margin"] > 0.0
    assert plan.safe and plan.certificate.ok


def test_reaction_time_is_respected() -> None:
    enc = scenarios.thesis("5.1", 1)
    lim = enc.limits.replace(reaction_time=30.0)
    plan = avoid(enc, "nlp-heading", limits=lim, n_steps=60)
    assert plan.safe
    t = np.linspace(0.0, 30.0, 61)
    assert np.abs(cross_track(plan, enc, t)).max() < 1e-6


def test_reaction_time_too_late_is_infeasible() -> None:
    enc = scenarios.thesis("5.1", 1)
    plan = avoid(enc, "nlp-path", limits=enc.limits.replace(reaction_time=95.0), n_steps=60)
    assert plan.status is Status.INFEASIBLE and not plan.safe
    assert "before the manoeuvre" in plan.message


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"n_steps": 3}, "n_steps"),
        ({"n_steps": 50.5}, "n_steps"),
        ({"w_lag": -1.0}, "w_lag"),
        ({"w_peak": math.nan}, "w_peak"),
        ({"sides": "up"}, "sides"),
        ({"warm_start": "yes"}, "warm_start"),
        ({"max_iter": 0}, "max_iter"),
        ({"sample_margin": -5.0}, "sample_margin"),
        ({"ipopt": {"mu_init": [1]}, "backend": "ipopt"}, "ipopt"),
        ({"ipopt": {"mu_init": 0.1}, "backend": "fatrop"}, "ipopt"),  # contradictory
        ({"ipopt": {"mu_init": 0.1}, "fatrop": {"mu_init": 0.1}}, "ipopt"),
        ({"fatrop": {"mu_init": 0.1}, "backend": "ipopt"}, "fatrop"),
        ({"fatrop": {"mu_init": [1]}}, "fatrop"),
        ({"backend": "hsl"}, "backend"),
        ({"no_such_option": 1}, "no_such_option"),
    ],
)
@pytest.mark.parametrize("method", MODES)
def test_bad_options(method: str, options: dict[str, object], match: str) -> None:
    with pytest.raises(FormulationError, match=match):
        avoid(scenarios.thesis("5.1", 1), method, **options)


def test_fixed_arrival_contradicts_constant_speed() -> None:
    with pytest.raises(FormulationError, match="fixed_arrival"):
        avoid(scenarios.thesis("5.1", 1), "nlp-heading", fixed_arrival=True)


# --------------------------------------------------------------------------- honest failures
@pytest.mark.parametrize(
    ("backend", "raw"), [("ipopt", "Maximum_Iterations_Exceeded"), ("fatrop", "MaxIterExceeded")]
)
@pytest.mark.parametrize("method", MODES)
def test_iteration_limit_is_a_status(method: str, backend: str, raw: str) -> None:
    enc = scenarios.thesis("5.1", 1)
    plan = avoid(enc, method, max_iter=1, n_steps=40, backend=backend, fallback=False)
    assert plan.status is Status.SOLVER_ERROR
    assert not plan.safe
    assert plan.stats.raw_status == raw
    if backend == "fatrop":  # the fallback continues by IPOPT, which says so too
        fb = avoid(enc, method, max_iter=1, fallback_max_iter=1, n_steps=40, backend=backend)
        assert fb.status is Status.SOLVER_ERROR and not fb.safe
        assert fb.stats.raw_status == f"fatrop {raw}, then IPOPT Maximum_Iterations_Exceeded"
        # the fallback has its own iteration limit (fallback_max_iter, 500 by default)
        ok = avoid(enc, method, max_iter=1, fallback_max_iter=80, n_steps=40, backend=backend)
        assert ok.stats.raw_status.startswith(f"fatrop {raw}, then IPOPT ")
        assert all(rec["iterations"] <= 1 + 80 for rec in ok.manoeuvre.sides)
    assert raw in plan.message
    assert plan.stats.backend == f"casadi-{backend}"


@pytest.mark.parametrize("backend", ["fatrop", "ipopt"])
@pytest.mark.parametrize("method", MODES)
def test_impossible_limits_are_not_claimed_safe(method: str, backend: str) -> None:
    """1 degree of heading freedom and a slow turn cannot clear a 2 km circle head-on."""
    enc = scenarios.thesis("5.1", 1)
    lim = enc.limits.replace(max_heading_change=math.radians(1.0), v_min=99.0, v_max=101.0)
    plan = avoid(enc, method, limits=lim, n_steps=40, max_iter=300, backend=backend)
    # a local solver proves nothing: never "infeasible" (issue 11, item 4)
    assert plan.status in (Status.NOT_FOUND, Status.SOLVER_ERROR, Status.UNCERTIFIED)
    assert not plan.safe
    assert plan.stats.raw_status  # IPOPT's own word is kept


def test_cold_start_reports_honestly() -> None:
    enc = scenarios.thesis("5.1", 3)
    plan = avoid(enc, "nlp-heading", warm_start=False, n_steps=60)
    assert plan.manoeuvre.warm_start.startswith("nominal")
    assert len(plan.manoeuvre.sides) == 1
    if plan.status.solved:
        assert verify(plan.trajectory, enc).ok


# --------------------------------------------------------------------------- backends
@pytest.mark.parametrize("method", MODES)
def test_fatrop_and_ipopt_reach_the_same_optimum(method: str) -> None:
    """Same stage-wise NLP, two interior-point solvers: same side, same optimum (tightly)."""
    enc = scenarios.thesis("5.1", 2)
    # from the nominal path (nlp-path's nominal_start) the two solvers may reach different
    # local optima (0.00075 and 0.00049 here): the starts compared are the dog-legs (and
    # qp-speed's profile), as before the search had more starts
    kw = {"n_steps": 60, "tol": 1e-10, "nominal_start": False}
    plans = {b: avoid(enc, method, backend=b, **kw) for b in ("fatrop", "ipopt")}
    f, i = plans["fatrop"], plans["ipopt"]
    assert f.safe and i.safe
    assert f.stats.backend == "casadi-fatrop" and i.stats.backend == "casadi-ipopt"
    assert f.stats.raw_status == "Success" and i.stats.raw_status == "Solve_Succeeded"
    assert f.manoeuvre.side == i.manoeuvre.side
    assert f.objective == pytest.approx(i.objective, rel=1e-5)
    for a, b in zip(f.manoeuvre.sides, i.manoeuvre.sides, strict=True):
        assert a["objective"] == pytest.approx(b["objective"], rel=1e-5)


def test_ipopt_options_alone_select_ipopt() -> None:
    """Backwards compatible: ``ipopt={...}`` without a backend still means IPOPT."""
    enc = scenarios.thesis("5.1", 2)
    plan = avoid(enc, "nlp-heading", n_steps=40, ipopt={"print_level": 0})  # a no-op option
    assert plan.stats.backend == "casadi-ipopt" and plan.stats.raw_status == "Solve_Succeeded"
    assert plan.safe
    explicit = avoid(enc, "nlp-heading", n_steps=40, backend="ipopt")
    assert plan.stats.iterations == explicit.stats.iterations
    assert plan.objective == pytest.approx(explicit.objective, rel=1e-12)
    assert avoid(enc, "nlp-heading", n_steps=40).stats.backend == "casadi-fatrop"


@pytest.mark.parametrize("method", MODES)
def test_stagewise_structure_detected(method: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """fatrop sees N stages with the formulation's state and control sizes (solved in-process,
    without the forked child, so that this process's solver has the stats)."""
    N = 30
    monkeypatch.setattr(casadi_, "can_fork", lambda: False)
    casadi_.cache_clear()
    plan = avoid(scenarios.thesis("5.1", 1), method, n_steps=N)
    assert plan.stats.extra["guarded"] is False
    assert plan.safe
    mode = method.removeprefix("nlp-")
    built = next(b for k, b in casadi_._CACHE.items() if k[0] == "fatrop" and k[1][:2] == (mode, N))
    st = built.solver.stats()
    nx, nu = (4, 1) if mode == "heading" else (5, 2)
    assert st["N"] == N
    assert list(st["nx"]) == [nx] * (N + 1)
    assert list(st["nu"]) == [nu] * N + [0]


def test_layout_round_trip() -> None:
    from ptcot_opt.planners.nlp.heading import HeadingForm
    from ptcot_opt.planners.nlp.path import PathForm

    for lay, n in ((HeadingForm.layout(12), 5 * 13 - 1), (PathForm.layout(12, True), 7 * 13 - 2)):
        v = np.arange(n, dtype=float)
        assert np.array_equal(lay.to_kinds(lay.to_stages(v)), v)
        assert sorted(lay.px) == list(range(n))
        assert lay.equality[0] and lay.equality.sum() == (4 if n == 64 else 5) * 12


def test_solver_exception_is_a_status() -> None:
    """An option fatrop rejects raises inside CasADi's solve: a solver-error status."""
    plan = avoid(
        scenarios.thesis("5.1", 1), "nlp-heading", n_steps=30, fatrop={"acceptable_tol": 1e-6}
    )
    assert plan.status is Status.SOLVER_ERROR and not plan.safe
    assert plan.stats.raw_status.startswith("exception:")
    assert "acceptable_tol" in plan.message
    # the solver that raised was dropped and rebuilt: every other start failed the same way
    statuses = [s["status"] for s in plan.manoeuvre.sides]
    assert len(statuses) >= 2 and set(statuses) == {"solver-error"}


def test_intruder_accelerating() -> None:
    own = Aircraft(position=(-10_000, 10_000), velocity=(100, 0), radius=1000)
    intr = Aircraft(position=(0, 20_000), velocity=(0, -80), radius=1000, acceleration=(0, -0.3))
    enc = Encounter(own=own, intruder=intr, horizon=300, limits=Limits(v_min=50, v_max=200))
    assert enc.conflict().conflict
    for method in MODES:
        plan = avoid(enc, method, n_steps=75)
        assert plan.safe, (method, plan.message)
        assert sampled_min_distance(plan, enc) >= enc.required_separation - 1e-6


# --------------------------------------------------------------------------- properties
@st.composite
def encounters(draw: st.DrawFn) -> Encounter:
    angle = draw(st.floats(min_value=30.0, max_value=150.0))
    tgt_speed = draw(st.floats(min_value=60.0, max_value=140.0))
    miss = draw(st.floats(min_value=-1200.0, max_value=1200.0))
    heading = draw(st.floats(min_value=-180.0, max_value=180.0))
    t_cross = 90.0
    h = math.radians(heading)
    e1 = np.array([math.cos(h), math.sin(h)])
    cross_pt = np.array([1000.0, -500.0])
    own = Aircraft(position=cross_pt - 100.0 * t_cross * e1, velocity=100.0 * e1, radius=1000)
    g = h + math.radians(angle)
    e_t = np.array([math.cos(g), math.sin(g)])
    n_t = np.array([-e_t[1], e_t[0]])
    tgt_p = cross_pt + miss * n_t - tgt_speed * t_cross * e_t
    intr = Aircraft(position=tgt_p, velocity=tgt_speed * e_t, radius=1000)
    return Encounter(own=own, intruder=intr, horizon=240.0, limits=Limits(v_min=50, v_max=200))


@settings(max_examples=4, deadline=None)
@given(enc=encounters(), method=st.sampled_from(MODES))
def test_random_encounters_certified_or_honest(enc: Encounter, method: str) -> None:
    assert enc.conflict().conflict  # by construction: both reach the crossing at t = 90 s
    plan = avoid(enc, method, n_steps=60)
    cert = verify(plan.trajectory, enc)
    sampled = sampled_min_distance(plan, enc, n=4001)
    assert sampled >= cert.min_separation - 1e-6  # the exact minimum is a true lower bound
    assert plan.status not in (Status.OPTIMAL, Status.INFEASIBLE)  # no global claim, no proof
    if plan.status.solved:
        assert cert.ok and sampled >= enc.required_separation - 1e-6
        assert abs(cross_track(plan, enc, np.array([enc.horizon]))[0]) < 1e-3
    else:
        assert not plan.safe


# --------------------------------------------------------------------------- issue 11 regressions
def crossing(
    miss: float,
    t_cpa: float,
    *,
    radius: float = 1000.0,
    horizon: float = 300.0,
    limits: Limits | None = None,
) -> Encounter:
    """Issue 11's "crossing": own from (0, 0) east at 100 m/s, intruder at 100 m/s flying
    north, closest approach at ``t_cpa`` with ``miss`` measured normal to the relative
    velocity."""
    own_v, int_v = np.array([100.0, 0.0]), np.array([0.0, 100.0])
    rel = own_v - int_v
    n = np.array([-rel[1], rel[0]]) / np.hypot(*rel)
    p_int = own_v * t_cpa + miss * n - int_v * t_cpa
    own = Aircraft(position=(0.0, 0.0), velocity=tuple(own_v), radius=radius)
    intr = Aircraft(position=tuple(p_int), velocity=tuple(int_v), radius=radius)
    return Encounter(own=own, intruder=intr, horizon=horizon, limits=limits or Limits())


@pytest.mark.parametrize("method", MODES)
def test_small_radii_solve_quickly(method: str) -> None:
    """1 m radii, 0.5 m miss: nlp-path on fatrop ran for more than 600 s. The NLP's length unit
    was rU + rT = 2 m (coordinates of 10⁴ units, a sampled radius of 150 units): fatrop looped
    inside its first iteration. The unit is now the step's chord when that is longer."""
    enc = crossing(0.5, 100.0, radius=1.0)
    t0 = time.perf_counter()
    plan = avoid(enc, method)
    # generous: a regression bound for a 600 s hang, on a shared machine, with the search's
    # three or four starts (the dog-leg, its mirror, the nominal path, qp-speed's profile)
    assert time.perf_counter() - t0 < 30.0
    assert plan.status is Status.LOCALLY_OPTIMAL and plan.safe, plan.message
    assert plan.stats.extra["length_unit"] > 100.0 * enc.required_separation
    assert sampled_min_distance(plan, enc) >= enc.required_separation - 1e-6


@pytest.mark.parametrize(
    ("backend", "thread"), [("fatrop", False), ("fatrop", True), ("ipopt", False)]
)
def test_time_limit_stops_a_hanging_solver(
    backend: str, thread: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The old length unit makes fatrop hang for minutes: the budget must still hold. fatrop
    runs in a forked worker that is killed (also with another thread running, as in a dask
    worker); IPOPT is stopped by its iteration callback."""
    import threading

    from ptcot_opt.planners.nlp import setup as nlp_setup

    if backend == "fatrop" and not casadi_.can_fork():
        pytest.skip("no fork(): fatrop runs in-process, without a hard time limit")
    monkeypatch.setattr(nlp_setup, "length_unit", lambda r_base, chord: r_base)  # the 600 s hang
    stop = threading.Event()
    other = threading.Thread(target=stop.wait, daemon=True)
    if thread:
        other.start()
    t0 = time.perf_counter()
    try:
        # without qp-speed's start, whose plan could spend the short budget on a loaded machine
        plan = avoid(
            crossing(0.5, 100.0, radius=1.0),
            "nlp-path",
            time_limit=1.5,
            backend=backend,
            speed_start=False,
        )
    finally:
        stop.set()
    elapsed = time.perf_counter() - t0
    assert elapsed < 4.0, elapsed
    assert plan.status is Status.NOT_FOUND and not plan.safe
    assert "time limit of 1.5 s" in plan.message
    assert plan.stats.extra["timed_out"] is True
    assert plan.stats.raw_status == casadi_.TIME_LIMIT_STATUS[backend]
    # the killed worker is replaced: the same cached solver answers the next call
    monkeypatch.undo()
    again = avoid(crossing(0.5, 100.0, radius=1.0), "nlp-path", backend=backend)
    assert again.status is Status.LOCALLY_OPTIMAL and again.safe, again.message


@pytest.mark.parametrize("method", MODES)
def test_time_limit_covers_every_side(method: str) -> None:
    """One budget for the whole planner: a tiny one ends the search early, honestly."""
    t0 = time.perf_counter()
    plan = avoid(scenarios.thesis("5.1", 1), method, time_limit=0.05)
    assert time.perf_counter() - t0 < 2.0
    assert plan.status in (Status.NOT_FOUND, Status.LOCALLY_OPTIMAL, Status.FEASIBLE)
    if plan.status is Status.NOT_FOUND:
        assert "time limit" in plan.message


@pytest.mark.parametrize("in_process", [False, True])
@pytest.mark.parametrize("method", MODES)
def test_same_input_same_plan(
    method: str, in_process: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Issue 11, item 6: a plan after another one (turn_rate_max=None: another bound pattern,
    for which CasADi's fatrop interface rebuilt its solver with default options) is the fresh
    plan, bit for bit; in-process too (the cache is keyed by the bound pattern)."""
    from ptcot_opt import suites

    if in_process:
        monkeypatch.setattr(casadi_, "can_fork", lambda: False)
    enc = suites.random_encounter(7, 3)
    t = np.linspace(0.0, enc.horizon, 1201)
    casadi_.cache_clear()
    fresh = avoid(enc, method, time_limit=LIMIT)  # not cut short by a loaded machine
    avoid(scenarios.thesis("5.1", 1), method, limits=Limits(turn_rate_max=None))
    avoid(scenarios.thesis("5.1", 4), method)
    again = avoid(enc, method, time_limit=LIMIT)
    assert fresh.status is again.status is Status.LOCALLY_OPTIMAL
    assert np.array_equal(fresh.trajectory.position(t), again.trajectory.position(t))
    assert fresh.objective == again.objective
    assert fresh.stats.iterations == again.stats.iterations


@pytest.mark.parametrize("method", [*MODES, "scp-path"])
def test_speed_outside_the_bounds_is_a_proved_status(method: str) -> None:
    """Issue 11, item 8: v_min above the current speed is a valid encounter; the speed at
    t = 0 is the current one whatever the plan, so no plan within the limits exists."""
    enc = crossing(500.0, 100.0, limits=Limits(v_min=150.0, v_max=250.0))
    plan = avoid(enc, method)
    assert plan.status is Status.INFEASIBLE and not plan.safe
    assert "v_min" in plan.message and "t = 0" in plan.message
    fast = avoid(enc, method, limits=Limits(v_min=20.0, v_max=80.0))
    assert fast.status is Status.INFEASIBLE and "v_max" in fast.message


@pytest.mark.parametrize("method", [*MODES, "scp-path"])
def test_a_loss_under_way_at_t0_is_a_proved_status(method: str) -> None:
    """Every plan starts at the own aircraft, so an intruder already within the separation
    is in every plan: refused at once with the proof naming it (the NLP took 7.6 s to end in
    local infeasibility), while the zone and intruder that are still clear are not named."""
    own = Aircraft(position=(0.0, 0.0), velocity=(200.0, 0.0), radius=4630.0, name="U")
    inside = Aircraft(position=(5000.0, 1000.0), velocity=(-200.0, 0.0), radius=4630.0, name="IN")
    later = Aircraft(position=(40e3, -40e3), velocity=(0.0, 200.0), radius=4630.0, name="LATER")
    sit = Situation(own=own, intruders=[inside, later], horizon=300.0)
    assert [c.name for c in sit.lost_at_start()] == ["IN"]
    plan = avoid(sit, method, time_limit=30.0)
    assert plan.status is Status.INFEASIBLE and not plan.safe
    assert "already within the separation from IN at t = 0" in plan.message
    assert "LATER" not in plan.message
    assert not plan.stats.iterations  # refused before any solve (the NLP took 7.6 s)
    # just outside at t = 0, closing: a conflict, but not one under way; a search runs
    edge = inside.replace(position=(9270.0, 0.0))
    assert Situation(own=own, intruders=[edge], horizon=300.0).lost_at_start() == ()


@pytest.mark.parametrize("method", [*MODES, "scp-path"])
def test_a_start_inside_the_margin_plans_with_the_margin_it_has(method: str) -> None:
    """Two aircraft 9.6 km apart, separation 9.26 km, planning margin 926 m, converging: the
    full margin is violated from the start, and every start ended in local infeasibility.
    The margin toward that intruder is now half the clearance there is (start_margins), and
    the plan is certified (exactly, without the margin, as always)."""
    from ptcot_opt.planners.nlp.setup import START_MARGIN_SHARE, start_margins

    own = Aircraft(position=(0.0, 0.0), velocity=(150.0, 0.0), radius=4630.0)
    near = Aircraft(position=(0.0, 9598.0), velocity=(170.0, -25.0), radius=4630.0)
    far = Aircraft(position=(60e3, -40e3), velocity=(-150.0, 100.0), radius=4630.0)
    lim = Limits(v_min=100.0, v_max=250.0, a_max=4.0, turn_rate_max=0.03, margin=926.0)
    sit = Situation(own=own, intruders=[near, far], horizon=450.0, limits=lim)
    assert sit.clearance_at_start(0) == pytest.approx(338.0)
    assert start_margins(sit, 926.0) == pytest.approx((START_MARGIN_SHARE * 338.0, 926.0))
    plan = avoid(sit, method, time_limit=30.0)
    assert plan.safe and plan.certificate.ok, plan.message
    assert verify(plan.trajectory, sit).min_clearance >= 0.0


@pytest.mark.parametrize("method", [*MODES, "scp-path"])
def test_long_horizon_plans_on_a_window(method: str) -> None:
    """A horizon of 1e6 s put 6667 s steps on the grid (a 1000 km sampling margin): the plan
    is now made on a window that ends 300 s after the conflict, then flies nominal."""
    enc = crossing(500.0, 100.0, horizon=1e6)
    plan = avoid(enc, method, n_steps=60)
    assert plan.status in (Status.LOCALLY_OPTIMAL, Status.FEASIBLE) and plan.safe, plan.message
    assert plan.manoeuvre.dt < 10.0
