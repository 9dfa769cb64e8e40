"""qp-speed: thesis known answers, certification, infeasibility, brute force, properties."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptcot_opt import Aircraft, Encounter, FormulationError, Limits, Status, avoid, scenarios
from ptcot_opt.optimisation import qp_speed as qp
from ptcot_opt.planning import available_methods
from ptcot_opt.verification import verify

# the thesis's printed new speeds (Tables 5.4 and 5.7), from v_old = 100 and 200 m/s
PRINTED = {
    ("5.1", 1): 155.55,
    ("5.1", 2): 150.94,
    ("5.1", 3): 122.49,
    ("5.1", 4): 111.78,
    ("5.1", 5): 180.94,
    ("5.5", 1): 167.70,
    ("5.5", 2): 175.56,
    ("5.5", 3): 126.94,
    ("5.5", 4): 131.55,
    ("5.5", 5): 152.08,
}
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
        ("dt", 1e4),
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


def test_cross_track_own_acceleration_is_a_formulation_error() -> None:
    enc = scenarios.thesis("5.1", 1)
    own = enc.own.replace(acceleration=(0.0, 0.5))
    with pytest.raises(FormulationError, match="own.acceleration"):
        avoid(enc.replace(own=own), "qp-speed")


def test_status_table_covers_every_clarabel_status() -> None:
    clarabel = pytest.importorskip("clarabel")
    names = [n for n in dir(clarabel.SolverStatus) if n[0].isupper()]
    assert set(names) <= set(qp.CLARABEL_STATUS)
    assert qp.map_status("Solved") is Status.OPTIMAL
    assert qp.map_status("AlmostSolved") is Status.FEASIBLE
    assert qp.map_status("PrimalInfeasible") is Status.INFEASIBLE
    assert qp.map_status("SomethingNew") is Status.SOLVER_ERROR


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
    s1 = qp.build_structure(300, "default")
    assert qp.build_structure(300, "default") is s1


# ----------------------------------------------------------------- several windows
def test_accelerating_intruder_with_two_windows() -> None:
    # the intruder crosses the path, stops and comes back: two overlap windows
    own = Aircraft((-4000.0, 0.0), (100.0, 0.0), 500.0)
    intr = Aircraft((0.0, 3000.0), (0.0, -100.0), 500.0, acceleration=(0.0, 1.0))
    enc = Encounter(own, intr, horizon=200.0, limits=Limits(v_min=40.0, v_max=200.0))
    prob = qp.build_problem(enc, enc.limits)
    assert len(prob.windows) == 2
    plan = avoid(enc, "qp-speed", prune=False)
    assert plan.safe, plan.message
    assert len(plan.manoeuvre.orders) == 2
    assert len(plan.stats.extra["orders"]) + len(plan.stats.extra["infeasible"]) == 4


# ----------------------------------------------------------------- brute force
def _small_encounter(
    dt: float, radius: float = 300.0, v_int: float = 120.0
) -> tuple[Encounter, qp.SpeedProblem]:
    """A perpendicular crossing at t = 20 s on a 40 s horizon: a handful of samples."""
    own = Aircraft((-2000.0, 0.0), (100.0, 0.0), radius)
    intr = Aircraft((0.0, 20.0 * v_int), (0.0, -v_int), radius)
    enc = Encounter(own, intr, horizon=40.0, limits=Limits(v_min=40.0, v_max=250.0, a_max=10.0))
    prob = qp.build_problem(enc, enc.limits, dt=dt, buffer=0.0, substeps=1, inflate=False)
    return enc, prob


def _solve(prob: qp.SpeedProblem, sides: np.ndarray) -> tuple[float, np.ndarray | None]:
    rows = qp.Rows(prob.row_k, prob.row_d, sides, prob.row_bounds(sides), prob.row_tau)
    sol = qp.solve_sides(prob, rows, w_a=0.01, w_T=0.1)
    if sol.status is not Status.OPTIMAL:
        return math.inf, None
    return qp.profile_cost(prob, sol.alpha, w_a=0.01, w_T=0.1), sol.alpha


@pytest.mark.parametrize("dt", [2.0, 3.0])
def test_best_order_is_the_sampled_global_optimum(dt) -> None:
    enc, prob = _small_encounter(dt)
    m = prob.row_k.size
    assert 3 <= m <= 10
    results = {}
    for assign in itertools.product((qp.BEFORE, qp.AFTER), repeat=m):
        results[assign] = _solve(prob, np.array(assign))
    best_assign = min(results, key=lambda a: results[a][0])
    per_order = [results[(o,) * m][0] for o in (qp.BEFORE, qp.AFTER)]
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
    for side in (qp.BEFORE, qp.AFTER):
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
            cons.append(s[k] >= hi if side == qp.BEFORE else s[k] <= lo)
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
def _constant_change(prob: qp.SpeedProblem, dv: float) -> np.ndarray:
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


@st.composite
def crossing(draw) -> Encounter:
    v_own = draw(st.floats(60.0, 200.0))
    v_int = draw(st.floats(50.0, 200.0))
    angle = draw(st.floats(40.0, 140.0))
    r = draw(st.floats(500.0, 1000.0))
    t_cross = draw(st.floats(60.0, 120.0))
    miss = draw(st.floats(-0.8, 0.8)) * r  # along-track miss at the nominal crossing
    own = Aircraft((-v_own * t_cross + miss, 0.0), (v_own, 0.0), r)
    h = math.radians(-angle)
    vi = np.array([math.cos(h), math.sin(h)]) * v_int
    intr = Aircraft(tuple(-vi * t_cross), tuple(vi), r)
    lim = Limits(v_min=0.5 * v_own, v_max=1.6 * v_own, a_max=draw(st.sampled_from([1.0, 2.0, 3.0])))
    return Encounter(own, intr, horizon=250.0, limits=lim)


@settings(max_examples=12)
@given(crossing())
def test_never_worse_than_the_best_certified_constant_speed_change(enc) -> None:
    if not enc.conflict().conflict:
        return
    dflt = avoid(enc, "qp-speed")
    mp = avoid(enc, "qp-speed", objective="min-peak")
    prob = qp.build_problem(enc, enc.limits)
    found = []
    for sign in (1, -1):
        mag = _best_constant(prob, enc, sign)
        if mag is not None:
            found.append(
                (mag, qp.profile_cost(prob, _constant_change(prob, sign * mag), w_a=0.01, w_T=0.1))
            )
    if not found:
        assert dflt.status in (Status.INFEASIBLE, Status.OPTIMAL, Status.FEASIBLE)
        return
    assert dflt.safe, dflt.message
    assert mp.safe, mp.message
    best_peak = min(m for m, _ in found)
    best_cost = min(c for _, c in found)
    assert mp.manoeuvre.peak_change <= best_peak + 1e-6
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
