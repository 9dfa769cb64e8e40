"""qp-speed: thesis known answers, certification, infeasibility, brute force, properties."""

from __future__ import annotations

import itertools
import json
import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptcot_opt import Aircraft, Encounter, FormulationError, Limits, Status, avoid, scenarios
from ptcot_opt.certify import verify
from ptcot_opt.planners.qp_speed import assemble, orders, problem
from ptcot_opt.planners.qp_speed import planner as qp
from ptcot_opt.planning import available_methods
from ptcot_opt.solvers import clarabel as backend
from speed_crossings import crossing as speed_crossing

PRINTED = scenarios.THESIS_NEW_SPEEDS  # the thesis's Tables 5.4 and 5.7
CASES = sorted(PRINTED)
HAVE_THESIS_SPEED = "thesis-speed" in available_methods()


@pytest.fixture(scope="module")
def thesis_plans() -> dict[tuple[str, int], object]:
    return {(t, c): avoid(scenarios.thesis(t, c), "qp-speed") for t, c in CASES}


# ----------------------------------------------------------------- thesis cases
@pytest.mark.parametrize(("table", "case"), CASES)
def test_thesis_case_certified_and_no_worse_than_printed(table, case, thesis_plans) -> None:
    enc = scenarios.thesis(table, case)
    plan = thesis_plans[(table, case)]
    assert plan.status is Status.OPTIMAL, plan.message
    assert plan.certificate.ok and plan.safe
    assert plan.certificate.min_separation >= enc.required_separation
    assert not plan.certificate.exceeded, plan.certificate.exceeded
    # independent check of the returned trajectory, whatever the planner says
    assert verify(plan.trajectory, enc).ok
    man = plan.manoeuvre
    assert isinstance(man, qp.SpeedProfile)
    v_old = enc.own.speed
    printed_change = abs(PRINTED[(table, case)] - v_old)
    assert man.peak_change <= printed_change + 1e-9
    assert man.peak_change == pytest.approx(qp.speed_peak(plan.trajectory, enc), abs=1e-9)
    assert plan.stats.backend == "clarabel" and plan.stats.raw_status == "Solved"
    assert plan.stats.rounds >= 0 and "orders" in plan.stats.extra
    json.dumps(man.as_dict())  # serialisable


@pytest.mark.skipif(not HAVE_THESIS_SPEED, reason="thesis-speed (issue 4) is not installed yet")
@pytest.mark.parametrize(("table", "case"), CASES)
def test_no_worse_than_thesis_speed(table, case, thesis_plans) -> None:
    enc = scenarios.thesis(table, case)
    ref = avoid(enc, "thesis-speed")
    assert ref.safe, f"thesis-speed did not give a safe plan: {ref.message}"
    plan = thesis_plans[(table, case)]
    assert plan.manoeuvre.peak_change <= qp.speed_peak(ref.trajectory, enc) + 1e-9
    # the reference is recorded when asked for
    with_ref = avoid(enc, "qp-speed", reference=True)
    assert with_ref.manoeuvre.reference["status"] == str(ref.status)
    assert with_ref.manoeuvre.reference["peak_change"] == pytest.approx(
        qp.speed_peak(ref.trajectory, enc)
    )


def test_reference_reported_even_when_thesis_speed_is_missing() -> None:
    plan = avoid(scenarios.thesis("5.1", 1), "qp-speed", reference=True)
    ref = plan.manoeuvre.reference
    assert ref is not None
    if HAVE_THESIS_SPEED:
        assert ref["status"] in {s.value for s in Status}
    else:
        assert ref["status"] == "unavailable"


def test_orders_and_arrival_delay_are_consistent() -> None:
    for table, case in CASES:
        enc = scenarios.thesis(table, case)
        plan = avoid(enc, "qp-speed")
        man = plan.manoeuvre
        assert len(man.orders) == len(man.windows) >= 1
        # passing after = slower = late; before = faster = early
        sign = 1.0 if man.orders[0] == "after" else -1.0
        assert sign * man.arrival_delay > 0.0
        assert sign * man.speed_change < 0.0
        # arrival time by dense sampling of the returned trajectory
        u = enc.own.v / enc.own.speed
        goal = float((enc.goal_point - enc.own.p) @ u)
        t = np.linspace(0.0, 400.0, 200_001)
        s = (plan.trajectory.position(t) - enc.own.p) @ u
        s_nom = (enc.nominal().position(t) - enc.own.p) @ u
        delay = t[np.argmax(s >= goal)] - t[np.argmax(s_nom >= goal)]
        assert man.arrival_delay == pytest.approx(delay, abs=3e-3)


def test_prune_gives_the_same_answer() -> None:
    for table, case in [("5.1", 1), ("5.1", 3), ("5.5", 3)]:
        enc = scenarios.thesis(table, case)
        a = avoid(enc, "qp-speed", prune=True)
        b = avoid(enc, "qp-speed", prune=False)
        assert a.manoeuvre.orders == b.manoeuvre.orders
        assert a.objective == pytest.approx(b.objective, rel=1e-6)
        assert len(b.stats.extra["orders"]) >= len(a.stats.extra["orders"])


def test_min_peak_objective() -> None:
    for table, case in [("5.1", 1), ("5.1", 5), ("5.5", 3)]:
        enc = scenarios.thesis(table, case)
        dflt = avoid(enc, "qp-speed")
        mp = avoid(enc, "qp-speed", objective="min-peak")
        assert mp.status is Status.OPTIMAL and mp.safe
        assert mp.manoeuvre.objective == "min-peak"
        assert mp.objective == pytest.approx(mp.manoeuvre.peak_change, rel=1e-6)
        assert mp.manoeuvre.peak_change <= dflt.manoeuvre.peak_change + 1e-6
        # and the default objective is best for its own cost
        assert dflt.manoeuvre.cost <= mp.manoeuvre.cost + 1e-9


# ----------------------------------------------------------------- infeasible, errors, options
def test_infeasible_with_tight_speed_limits_says_which_limit_binds() -> None:
    enc = scenarios.thesis("5.1", 1)
    plan = avoid(enc, "qp-speed", limits=Limits(v_min=95.0, v_max=105.0))
    assert plan.status is Status.INFEASIBLE
    assert "before: needs v > v_max=105 m/s" in plan.message
    assert "after: needs v < v_min=95 m/s" in plan.message
    assert not plan.safe


def test_infeasible_with_tight_acceleration_limit() -> None:
    enc = scenarios.thesis("5.1", 1)
    plan = avoid(enc, "qp-speed", limits=Limits(v_min=50.0, v_max=200.0, a_max=0.05))
    assert plan.status is Status.INFEASIBLE
    assert plan.message.count("needs |a| > a_max=0.05") == 2


def test_infeasible_when_the_conflict_starts_before_the_reaction_time() -> None:
    enc = scenarios.thesis("5.1", 1)
    plan = avoid(enc, "qp-speed", limits=enc.limits.replace(reaction_time=95.0))
    assert plan.status is Status.INFEASIBLE
    assert "before reaction_time=95" in plan.message


def test_reaction_time_is_respected() -> None:
    enc = scenarios.thesis("5.1", 3)
    plan = avoid(enc, "qp-speed", limits=enc.limits.replace(reaction_time=20.0))
    assert plan.safe, plan.message
    t = np.linspace(0.0, 20.0, 41)
    np.testing.assert_allclose(plan.trajectory.velocity(t), enc.nominal().velocity(t))
    assert plan.manoeuvre.peak_change > 0.0


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("objective", "fastest"),
        ("dt", -1.0),
        ("dt", 0.0),
        ("dt", math.nan),
        ("w_a", -0.1),
        ("w_T", "big"),
        ("buffer", -1.0),
        ("substeps", 0),
        ("max_rounds", 1.5),
        ("prune", "yes"),
        ("inflate", 1),
        ("reference", "sometimes"),
        ("tolerance", 1e-3),  # unknown: rejected by avoid()
    ],
)
def test_bad_options_raise_formulation_error(option, value) -> None:
    with pytest.raises(FormulationError, match=option):
        avoid(scenarios.thesis("5.1", 1), "qp-speed", **{option: value})


def test_cross_track_own_acceleration_is_a_status_naming_the_limitation() -> None:
    """issue 11 item 8: a valid encounter the method cannot handle gets a status, not an
    error (build_problem, the lower-level API, still refuses it)."""
    enc = scenarios.thesis("5.1", 1)
    own = enc.own.replace(acceleration=(0.0, 0.5))
    plan = avoid(enc.replace(own=own), "qp-speed")
    assert plan.status is Status.NOT_FOUND and "not handled" in plan.message
    assert "cross-track" in plan.message
    with pytest.raises(FormulationError, match="own.acceleration"):
        problem.build_problem(enc.replace(own=own), enc.limits)


def test_backend_failures_become_a_status(monkeypatch) -> None:
    clarabel = pytest.importorskip("clarabel")

    class Boom:
        def __init__(self, *args, **kwargs) -> None:
            raise RuntimeError("backend exploded")

    monkeypatch.setattr(clarabel, "DefaultSolver", Boom)
    plan = avoid(scenarios.thesis("5.1", 1), "qp-speed")
    assert plan.status is Status.SOLVER_ERROR
    assert "backend exploded" in plan.message


def test_structure_is_cached_and_reused() -> None:
    enc = scenarios.thesis("5.1", 2)
    avoid(enc, "qp-speed")
    again = avoid(scenarios.thesis("5.5", 2), "qp-speed")
    assert again.stats.extra["structure_cached"] is True
    s1 = assemble.build_structure(300, "default")
    assert assemble.build_structure(300, "default") is s1


# ----------------------------------------------------------------- several windows
def test_accelerating_intruder_with_two_windows() -> None:
    # the intruder crosses the path, stops and comes back: two overlap windows
    own = Aircraft((-4000.0, 0.0), (100.0, 0.0), 500.0)
    intr = Aircraft((0.0, 3000.0), (0.0, -100.0), 500.0, acceleration=(0.0, 1.0))
    enc = Encounter(own, intr, horizon=200.0, limits=Limits(v_min=40.0, v_max=200.0))
    prob = problem.build_problem(enc, enc.limits)
    assert len(prob.windows) == 2
    plan = avoid(enc, "qp-speed", prune=False)
    assert plan.safe, plan.message
    assert len(plan.manoeuvre.orders) == 2
    assert len(plan.stats.extra["orders"]) + len(plan.stats.extra["infeasible"]) == 4


# ----------------------------------------------------------------- brute force
def _small_encounter(
    dt: float, radius: float = 300.0, v_int: float = 120.0
) -> tuple[Encounter, problem.SpeedProblem]:
    """A perpendicular crossing at t = 20 s on a 40 s horizon: a handful of samples."""
    own = Aircraft((-2000.0, 0.0), (100.0, 0.0), radius)
    intr = Aircraft((0.0, 20.0 * v_int), (0.0, -v_int), radius)
    enc = Encounter(own, intr, horizon=40.0, limits=Limits(v_min=40.0, v_max=250.0, a_max=10.0))
    prob = problem.build_problem(enc, enc.limits, dt=dt, buffer=0.0, substeps=1, inflate=False)
    return enc, prob


def _solve(prob: problem.SpeedProblem, sides: np.ndarray) -> tuple[float, np.ndarray | None]:
    rows = problem.Rows(prob.row_k, prob.row_d, sides, prob.row_bounds(sides), prob.row_tau)
    sol = assemble.solve_sides(prob, rows, w_a=0.01, w_T=0.1)
    if sol.status is not Status.OPTIMAL:
        return math.inf, None
    return problem.profile_cost(prob, sol.alpha, w_a=0.01, w_T=0.1), sol.alpha


@pytest.mark.parametrize("dt", [2.0, 3.0])
def test_best_order_is_the_sampled_global_optimum(dt) -> None:
    enc, prob = _small_encounter(dt)
    m = prob.row_k.size
    assert 3 <= m <= 10
    results = {}
    for assign in itertools.product((problem.BEFORE, problem.AFTER), repeat=m):
        results[assign] = _solve(prob, np.array(assign))
    best_assign = min(results, key=lambda a: results[a][0])
    per_order = [results[(o,) * m][0] for o in (problem.BEFORE, problem.AFTER)]
    best_order = min(per_order)
    glob = results[best_assign][0]
    assert all(math.isfinite(c) for c in per_order)  # both orders feasible: a real choice
    assert best_order >= glob - 1e-9
    if len(set(best_assign)) == 1:
        assert best_order == pytest.approx(glob, rel=1e-6, abs=1e-12)
    # every assignment that switches sides, and beats the orders, is unsafe in continuous time
    for assign, (cost, alpha) in results.items():
        if len(set(assign)) > 1 and cost < best_order - 1e-9:
            traj = qp.QPSpeed._trajectory(prob, alpha, enc)
            assert not verify(traj, enc).ok
    # the planner picks the best order (sampled, before certification rounds)
    plan = avoid(enc, "qp-speed", dt=dt, buffer=0.0, substeps=1, inflate=False, prune=False)
    first = min(o["sampled_value"] for o in plan.stats.extra["orders"])
    assert first == pytest.approx(best_order, rel=1e-6)
    assert plan.safe and plan.objective >= best_order * (1 - 1e-9)


def test_switching_plans_exist_on_a_coarse_grid_and_fail_the_certificate() -> None:
    # small circles, 3 s steps: the sampled optimum jumps across the circle between samples
    enc, prob = _small_encounter(3.0, radius=100.0, v_int=60.0)
    m = prob.row_k.size
    results = {a: _solve(prob, np.array(a)) for a in itertools.product((1, -1), repeat=m)}
    best = min(results, key=lambda a: results[a][0])
    assert len(set(best)) > 1, "expected the sampled optimum to switch sides"
    cost, alpha = results[best]
    assert not verify(qp.QPSpeed._trajectory(prob, alpha, enc), enc).ok
    # the planner never returns it: its plan keeps one side and is certified
    plan = avoid(enc, "qp-speed", dt=3.0, buffer=0.0, substeps=1, inflate=False)
    assert plan.safe, plan.message
    assert plan.objective >= cost


def test_solver_matches_an_independent_cvxpy_model() -> None:
    cp = pytest.importorskip("cvxpy")
    _, prob = _small_encounter(2.0)
    N, h = prob.N, prob.h
    for side in (problem.BEFORE, problem.AFTER):
        sides = np.full(prob.row_k.size, side)
        cost, _ = _solve(prob, sides)
        s = cp.Variable(N + 1)
        v = cp.Variable(N + 1)
        a = cp.Variable(N)
        cons = [
            s[0] == prob.s_nom[0],
            v[0] == prob.v_nom[0],
            s[1:] == s[:-1] + v[:-1] * h + a * h * h / 2,
            v[1:] == v[:-1] + a * h,
            v >= prob.v_lo,
            v <= prob.v_hi,
            cp.abs(a) <= prob.a_max,
        ]
        for k, tau, lo, hi in zip(prob.row_k, prob.row_tau, prob.row_lo, prob.row_hi, strict=True):
            assert tau == pytest.approx(prob.t[k])
            cons.append(s[k] >= hi if side == problem.BEFORE else s[k] <= lo)
        e = v - prob.v_nom
        V, T = prob.V, prob.T
        J = (
            # x² + xy + y² = 3/4 (x + y)² + 1/4 (x - y)²  (a DCP form)
            h / 3 * (0.75 * cp.sum_squares(e[:-1] + e[1:]) + 0.25 * cp.sum_squares(e[:-1] - e[1:]))
        ) / (V * V * T) + 0.01 * h * cp.sum_squares(a) / (prob.a_max**2 * T)
        J = J + 0.1 * cp.square((s[N] - prob.s_nom[N]) / (V * T))
        pr = cp.Problem(cp.Minimize(J), cons)
        pr.solve(solver="OSQP", eps_abs=1e-10, eps_rel=1e-10, max_iter=200_000)
        if pr.status == "infeasible":
            assert cost == math.inf
        else:
            assert cost == pytest.approx(pr.value, rel=1e-4, abs=1e-9)


# ----------------------------------------------------------------- properties
def _constant_change(prob: problem.SpeedProblem, dv: float) -> np.ndarray:
    """Acceleration deviations of 'change speed by dv at full acceleration, then hold'."""
    a_cap = prob.a_max * (1 - 1e-6)
    alpha = np.zeros(prob.N)
    v = 0.0
    for k in range(prob.N):
        alpha[k] = np.clip((dv - v) / prob.h, -a_cap, a_cap)
        v += alpha[k] * prob.h
    return alpha


def _certified(prob, enc, alpha) -> bool:
    traj = qp.QPSpeed._trajectory(prob, alpha, enc)
    r = enc.own.radius + (prob.radius - enc.required_separation)  # the planning radius
    return verify(traj, enc.intruder, own_radius=r, horizon=enc.horizon).ok


def _best_constant(prob, enc, sign: int) -> float | None:
    """Smallest certified |dv| on one side, by a 1 m/s scan refined by bisection."""
    cap = (prob.v_hi - prob.v0) if sign > 0 else (prob.v0 - prob.v_lo)
    prev, hit = 0.0, None
    for mag in np.arange(1.0, cap + 1e-9, 1.0):
        if _certified(prob, enc, _constant_change(prob, sign * mag)):
            hit = mag
            break
        prev = mag
    if hit is None:
        return None
    lo, hi = prev, hit
    for _ in range(6):
        mid = 0.5 * (lo + hi)
        if _certified(prob, enc, _constant_change(prob, sign * mid)):
            hi = mid
        else:
            lo = mid
    return hi


def _limits(draw, v_own: float) -> Limits:
    return Limits(
        v_min=0.5 * v_own, v_max=1.6 * v_own, a_max=draw(st.sampled_from([1.0, 2.0, 3.0]))
    )


def crossing() -> st.SearchStrategy[Encounter]:
    return speed_crossing(
        angle=(40.0, 140.0), radius=(500.0, 1000.0), t_cross=(60.0, 120.0), limits=_limits
    )


@settings(max_examples=12)
@given(crossing())
def test_never_worse_than_the_best_certified_constant_speed_change(enc) -> None:
    if not enc.conflict().conflict:
        return
    dflt = avoid(enc, "qp-speed")
    mp = avoid(enc, "qp-speed", objective="min-peak")
    prob = problem.build_problem(enc, enc.limits)
    found = []
    for sign in (1, -1):
        mag = _best_constant(prob, enc, sign)
        if mag is not None:
            alpha = _constant_change(prob, sign * mag)
            found.append((mag, problem.profile_cost(prob, alpha, w_a=0.01, w_T=0.1)))
    if not found:
        assert dflt.status in (Status.INFEASIBLE, Status.OPTIMAL, Status.FEASIBLE)
        return
    assert dflt.safe, dflt.message
    assert mp.safe, mp.message
    best_peak = min(m for m, _ in found)
    best_cost = min(c for _, c in found)
    # min-peak's second stage settles ties among peaks <= z*(1 + 1e-6) + 1e-6 V
    # (formulations/qp-speed.md, section 5): up to that slack, plus the solver's tolerance
    v_nom = float(np.hypot(*enc.own.velocity))
    assert mp.manoeuvre.peak_change <= best_peak * (1 + 1e-6) + 1e-6 * v_nom + 1e-6
    assert dflt.manoeuvre.cost <= best_cost * (1 + 1e-6) + 1e-12


def test_uncertified_when_rounds_run_out_and_rounds_reported_when_they_do_not() -> None:
    # no inflation, one sample per step, no buffer: the first solve loses separation
    enc, _ = _small_encounter(2.0)
    opts = {"dt": 2.0, "buffer": 0.0, "substeps": 1, "inflate": False}
    stuck = avoid(enc, "qp-speed", max_rounds=0, prune=False, **opts)
    assert stuck.status is Status.UNCERTIFIED
    assert "separation still lost after 0 rounds" in stuck.message
    assert not stuck.safe
    fixed = avoid(enc, "qp-speed", **opts)
    assert fixed.safe, fixed.message
    assert fixed.stats.rounds >= 1
    chosen = [o for o in fixed.stats.extra["orders"] if o["certified"]]
    assert chosen and chosen[0]["samples_added"] >= 1


# ----------------------------------------------------------------- issue 11
def test_near_tangent_head_on_is_proven_infeasible_quickly() -> None:
    """issue 11 item 2: it ran for more than 60 s (the thesis-speed reference searched every
    start time). Parallel head-on tracks 0.2 mm inside the circle: no speed profile helps."""
    own = Aircraft((0.0, 0.0), (100.0, 0.0), 1000.0)
    intr = Aircraft((20_000.0, 2000.0 * (1.0 - 1e-7)), (-100.0, 0.0), 1000.0)
    enc = Encounter(own, intr, 300.0)
    t0 = time.perf_counter()
    plan = avoid(enc, "qp-speed")
    assert time.perf_counter() - t0 < 5.0  # generous
    assert plan.status is Status.INFEASIBLE
    assert "(proof)" in plan.message and "overlap window" in plan.message
    assert "before: needs v > v_max=200 m/s" in plan.message
    assert "after: needs v < v_min=50 m/s" in plan.message


def test_overtaking_encounter_is_solved_not_called_infeasible() -> None:
    """issue 11 item 3: Clarabel reported PrimalInfeasible at its first iteration; min-peak,
    dt=2 and thesis-speed all found plans. The solve is retried (refinement, tight
    infeasibility tolerances, no equilibration) and a claim is trusted only when its Farkas
    certificate checks."""
    own = Aircraft((0.0, 0.0), (100.0, 0.0), 1000.0)
    intr = Aircraft((5000.0, 100.0), (95.0, 0.0), 1000.0)
    enc = Encounter(own, intr, 1400.0)
    plan = avoid(enc, "qp-speed")
    assert plan.safe and plan.status is Status.OPTIMAL, plan.message
    assert plan.manoeuvre.orders == ("after",)
    assert "smaller dt" not in plan.message


def test_an_unchecked_infeasibility_verdict_is_not_trusted(monkeypatch) -> None:
    """A solver that says "infeasible" without a certificate that checks: not-found, never
    infeasible (plans exist: thesis-speed's is within the limits)."""
    real = backend.solve

    def liar(*args, **kwargs):
        out = real(*args, **kwargs)
        out.raw, out.x, out.z = "PrimalInfeasible", None, None
        return out

    monkeypatch.setattr(backend, "solve", liar)
    plan = avoid(scenarios.thesis("5.1", 1), "qp-speed")
    assert plan.status is Status.NOT_FOUND, plan.message
    assert "not confirmed by its certificate" in plan.message
    assert "thesis-speed found a certified plan" in plan.message
    assert "smaller dt" not in plan.message


def test_farkas_certificates_are_checked() -> None:
    enc = scenarios.thesis("5.1", 1)
    prob = problem.build_problem(enc, Limits(v_min=95.0, v_max=105.0))
    for order in orders.enumerate_orders(prob, "default"):
        assert order.reason  # the sampled envelope already rules it out
        sol = assemble.solve_sides(prob, order.rows)
        assert sol.status is Status.INFEASIBLE and sol.verified


@pytest.mark.parametrize(("table", "case"), [("5.1", 1), ("5.1", 3), ("5.5", 1), ("5.5", 4)])
def test_relaxing_a_limit_never_loses_a_plan(table, case) -> None:
    """issue 11 item 3: with a_max = 1e6 the inflation by a_max + a_intruder made the planning
    circle cover the own aircraft at t = 0. The first inflation guess is capped (2 m/s², twice
    the nominal speed): above 2 m/s², a_max no longer changes the sampled rows, so it only
    enlarges the feasible set and the optimum does not get worse; v_max moves the guess up to
    twice the nominal speed at most, and the plan stays certified."""
    enc = scenarios.thesis(table, case)
    lo, hi = enc.limits.speed_bounds(enc.own.speed)
    for objective in ("default", "min-peak"):
        base = avoid(enc, "qp-speed", objective=objective)
        assert base.safe
        for lim in (Limits(v_min=lo, v_max=hi, a_max=1e6), Limits(v_min=lo, v_max=10 * hi)):
            plan = avoid(enc, "qp-speed", limits=lim, objective=objective)
            assert plan.safe and plan.status is Status.OPTIMAL, plan.message
            if lim.a_max > 2.0:
                assert plan.stats.extra["inflation"] == base.stats.extra["inflation"]
                if objective == "min-peak":
                    assert plan.objective <= base.objective + 1e-6


def test_a_fast_accelerating_intruder_does_not_blow_the_circle_up() -> None:
    """The intruder's speed and acceleration enter the inflation near the overlap windows
    only (an intruder accelerating at 50 m/s² reaches 15 km/s by the horizon)."""
    enc = scenarios.thesis("5.1", 1)
    acc = 50.0
    intr = enc.intruder.replace(
        position=(0.0, 10_000.0 + 100.0 * 90.0 + 0.5 * acc * 90.0**2), acceleration=(0.0, -acc)
    )
    enc = enc.replace(intruder=intr)
    assert enc.conflict().conflict
    plan = avoid(enc, "qp-speed")
    assert plan.safe, plan.message
    assert plan.stats.extra["inflation"] < 200.0  # 768 m with the whole horizon's speed


def test_horizons_short_and_long_get_a_status_not_an_error() -> None:
    """issue 11 item 8: horizon < 1 s (dt = 1 s) and 1e6 s (over 50 000 steps) raised."""
    own = Aircraft((0.0, 0.0), (100.0, 0.0), 1000.0)
    intr = Aircraft((1900.0, 900.0), (-100.0, 0.0), 1000.0)
    short = Encounter(own, intr, 0.9)
    assert short.conflict().conflict
    plan = avoid(short, "qp-speed")
    assert plan.status is Status.INFEASIBLE and "(proof)" in plan.message
    long = scenarios.thesis("5.1", 1).replace(horizon=1e6)
    t0 = time.perf_counter()
    plan = avoid(long, "qp-speed")
    assert time.perf_counter() - t0 < 10.0
    assert plan.safe and plan.status is Status.OPTIMAL, plan.message
    grid = plan.stats.extra["grid"]
    assert grid["N"] <= problem.MAX_STEPS and grid["h"] == 1.0 and grid["t_end"] < 1e6
    assert "speed held from" in plan.message
    # the held tail is in the objective: the same plan as on the 300 s horizon, nearly
    assert plan.manoeuvre.peak_change == pytest.approx(
        avoid(scenarios.thesis("5.1", 1), "qp-speed").manoeuvre.peak_change, abs=1.0
    )
    one_step = avoid(scenarios.thesis("5.1", 1), "qp-speed", dt=1e4)  # dt > horizon: one step
    assert one_step.stats.extra["grid"]["N"] == 1 and one_step.status in set(Status)


def test_held_tail_cost_is_exact() -> None:
    """profile_cost with a held tail equals the cost of the same plan gridded to the end."""
    enc = scenarios.thesis("5.1", 1).replace(horizon=9000.0)
    prob = problem.build_problem(enc, enc.limits)
    assert prob.tail > 0.0 and prob.h == 1.0
    plan = avoid(enc, "qp-speed")
    alpha = qp.QPSpeed._grid_alpha(prob, plan.trajectory)
    full = problem.build_problem(enc, enc.limits, dt=prob.tail + prob.t_end)  # one step (no tail)
    assert full.tail == 0.0
    # integrate the trajectory's speed error and lag directly
    t = np.linspace(0.0, enc.horizon, 900_001)
    e = np.hypot(*plan.trajectory.velocity(t).T) - enc.own.speed
    T = enc.horizon
    speed = np.trapezoid(e * e, t) / (prob.V**2 * T)
    acc = prob.h * float(np.sum(alpha**2)) / (prob.a_max**2 * T)
    s = (plan.trajectory.position(np.array([T]))[0] - enc.own.p) @ prob.direction
    lag = (enc.own.speed * T - s) / (prob.V * T)
    want = speed + 0.01 * acc + 0.1 * lag * lag
    assert problem.profile_cost(prob, alpha, w_a=0.01, w_T=0.1) == pytest.approx(want, rel=1e-5)


def test_time_limit_is_honoured() -> None:
    t0 = time.perf_counter()
    plan = avoid(scenarios.thesis("5.1", 1), "qp-speed", time_limit=1e-6)
    assert time.perf_counter() - t0 < 5.0
    assert plan.status is Status.NOT_FOUND
    assert "time limit of 1e-06 s reached" in plan.message


def test_optimal_only_when_every_order_is_resolved(monkeypatch) -> None:
    """issue 11 item 5: an order whose solve failed (or ran out of time) leaves the best one
    feasible, not optimal. Table 5.1 case 3: both orders are solved without pruning."""
    enc = scenarios.thesis("5.1", 3)
    good = avoid(enc, "qp-speed", prune=False)
    assert good.status is Status.OPTIMAL and len(good.stats.extra["orders"]) == 2
    best = ",".join(good.manoeuvre.orders)
    real = qp.QPSpeed._attempt

    def failing(self, prob, order, *args, **kwargs):
        att = real(self, prob, order, *args, **kwargs)
        if order.name != best:
            att.status, att.raw_status, att.note = Status.SOLVER_ERROR, "MaxTime", "solver: MaxTime"
            att.certified, att.trajectory = False, None
        return att

    monkeypatch.setattr(qp.QPSpeed, "_attempt", failing)
    plan = avoid(enc, "qp-speed", prune=False)
    assert plan.status is Status.FEASIBLE and plan.safe, plan.message
    assert "not proven optimal" in plan.message and "unresolved" in plan.message
    assert plan.trajectory is not None and plan.manoeuvre.orders == good.manoeuvre.orders


def test_a_failed_first_inflation_is_replanned_with_the_flights_own_motion(monkeypatch) -> None:
    """If the first guess of the inflation leaves no certified plan (here forced: a guess of
    1e6 m/s² covers the own aircraft at t = 0), the problem is sampled again with the
    inflation of what the flights actually do near the windows, and certified."""
    monkeypatch.setattr(problem, "inflation_guess", lambda v0, a_nom, H, v_hi, a_max: (v_hi, 1e6))
    plan = avoid(scenarios.thesis("5.1", 1), "qp-speed")
    assert plan.safe and plan.status is Status.OPTIMAL, plan.message
    assert "the first guess" in plan.message and "left no certified plan" in plan.message
    extra = plan.stats.extra
    assert extra["problems_sampled"] >= 2 and extra["inflation"] < 1.0 < extra["inflation_first"]


def test_min_peak_within_its_tie_slack_of_a_constant_change() -> None:
    """The example Hypothesis once drew: min-peak's plan peaks at 49.07829 m/s, a certified
    constant change at 49.078125 (a bisection's upper bound): within the second stage's slack,
    z*·1e-6 + 1e-6 V, and no more."""
    own = Aircraft((-10784.414202413534, 0.0), (146.595703125, 0.0), 944.29296875)
    intr = Aircraft(
        (-2195.564088660608, 4501.57348541439),
        (29.25014353077198, -59.971681647887586),
        944.29296875,
    )
    enc = Encounter(own, intr, 250.0, Limits(v_min=73.2978515625, v_max=234.553125, a_max=2.0))
    mp = avoid(enc, "qp-speed", objective="min-peak")
    assert mp.status is Status.OPTIMAL and mp.safe
    slack = 49.078125 * 1e-6 + 1e-6 * 146.595703125
    assert 49.07 < mp.manoeuvre.peak_change <= 49.078125 + slack + 1e-6
    # without the sampling buffer (the margin the samples add to the radius) the peak is no
    # higher than the constant change's: the buffer and the tie slack make the difference
    exact = avoid(enc, "qp-speed", objective="min-peak", buffer=0.0)
    assert exact.safe and exact.manoeuvre.peak_change <= 49.078125 + 1e-6
