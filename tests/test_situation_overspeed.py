"""A current speed above ``v_max`` that slows back (``Limits.overspeed_decay``): the bound
``max(v_max, V0 - r t)``, its exact check in the certificate against dense sampling, the
plans of nlp-path and nlp-heading that fly it, and the methods that refuse it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptcot_opt import Aircraft, Encounter, Limits, ScenarioError, avoid
from ptcot_opt.certify import check_bounds
from ptcot_opt.kinematics import Trajectory

V0, V_MAX, DECAY = 262.0, 238.0, 0.4995  # SYN SUPER's speed, a B744's envelope, axmax 0.5


def _limits(**kw: object) -> Limits:
    base: dict[str, object] = dict(
        v_min=150.0, v_max=V_MAX, a_max=4.6, a_long_max=0.5,
        turn_rate_max=math.radians(3.0), overspeed_decay=DECAY,
    )  # fmt: skip
    base.update(kw)
    return Limits(**base)  # type: ignore[arg-type]


def _head_on(limits: Limits) -> Encounter:
    own = Aircraft((0.0, 0.0), (V0, 0.0), 4630.0, name="OWN")
    intruder = Aircraft((60_000.0, 3_000.0), (-V_MAX, 0.0), 4630.0, name="INT")
    return Encounter(own, intruder, horizon=600.0, limits=limits)


@pytest.mark.parametrize("bad", [0.0, -0.5, math.nan, math.inf])
def test_a_bad_decay_is_refused_by_name(bad: float) -> None:
    with pytest.raises(ScenarioError, match="overspeed_decay"):
        _limits(overspeed_decay=bad)


def test_the_bound_slows_back_to_v_max_at_the_decay() -> None:
    lim = _limits()
    t_rec = (V0 - V_MAX) / DECAY
    assert lim.recovery_time(V0, V0) == pytest.approx(t_rec)
    np.testing.assert_allclose(
        lim.v_max_at([0.0, 10.0, t_rec, 2 * t_rec], V0, V0),
        [V0, V0 - 10.0 * DECAY, V_MAX, V_MAX],
    )
    # within the bounds, or without a decay, the bound is v_max and nothing recovers
    assert lim.recovery_time(200.0, 200.0) == 0.0
    assert _limits(overspeed_decay=None).recovery_time(V0, V0) == 0.0
    np.testing.assert_allclose(lim.v_max_at([0.0, 5.0], 200.0, 200.0), [V_MAX, V_MAX])


@settings(max_examples=60, deadline=None)
@given(
    acc=st.lists(st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)), min_size=1, max_size=6),
    steps=st.lists(st.floats(1.0, 40.0), min_size=6, max_size=6),
    v0=st.floats(200.0, 280.0),
)
def test_the_exact_speed_check_matches_dense_sampling(
    acc: list[tuple[float, float]], steps: list[float], v0: float
) -> None:
    """Against the time-varying bound ``max(v_max, V0 - r t)`` the certificate's check
    finds the worst excess exactly: it reports a violation whenever dense sampling finds
    one, never an excess larger than the true one, and its point is on the trajectory."""
    t = np.concatenate([[0.0], np.cumsum(steps[: len(acc)])])
    traj = Trajectory.from_controls((0.0, 0.0), (v0, 0.0), t, np.array(acc))
    lim = _limits(a_max=10.0, a_long_max=None, turn_rate_max=None, v_min=1.0)
    horizon = float(t[-1]) + 20.0
    found = [b for b in check_bounds(traj, lim, horizon, nominal_speed=v0) if b.bound == "v_max"]
    ts = np.linspace(0.0, horizon, 20_001)
    excess = np.hypot(*traj.velocity(ts).T) - lim.v_max_at(ts, v0, v0)
    worst = float(excess.max())
    if worst > 1e-6:
        assert found, f"sampling finds {worst:.3g} m/s over the bound, the check nothing"
    if found:
        b = found[0]
        assert b.value - b.limit >= worst - 1e-9
        assert b.value == pytest.approx(float(np.hypot(*traj.velocity(b.t))), abs=1e-9)
        assert b.limit == pytest.approx(float(lim.v_max_at(b.t, v0, v0)), abs=1e-9)
        # the sampled neighbourhood of the reported point holds the reported excess
        assert b.value - b.limit <= worst + 2.0 * (horizon / 20_000) * 10.0 + 1e-9


@pytest.mark.parametrize("method", ["nlp-path", "nlp-heading"])
def test_the_recovering_planners_slow_back_within_the_bound(method: str) -> None:
    lim = _limits()
    plan = avoid(_head_on(lim), method)
    assert plan.safe, plan.message
    cert = plan.certificate
    assert cert is not None
    assert not [b for b in cert.exceeded if b.bound in ("v_max", "v_min", "a_long_max")]
    ts = np.linspace(0.0, 600.0, 60_001)
    speed = np.hypot(*plan.trajectory.velocity(ts).T)
    assert float(np.max(speed - lim.v_max_at(ts, V0, V0))) <= 1e-6
    assert speed[0] == pytest.approx(V0)
    assert speed[-1] <= V_MAX * (1.0 + 1e-9)
    t_rec = lim.recovery_time(V0, V0)
    assert float(speed[ts >= t_rec].max()) <= V_MAX * (1.0 + 1e-9)


def test_a_speed_within_the_bounds_plans_as_without_a_decay() -> None:
    own = Aircraft((0.0, 0.0), (220.0, 0.0), 4630.0)
    intruder = Aircraft((60_000.0, 3_000.0), (-V_MAX, 0.0), 4630.0)
    plans = [
        avoid(Encounter(own, intruder, horizon=600.0, limits=_limits(overspeed_decay=d)), m)
        for m in ("nlp-path", "nlp-heading")
        for d in (DECAY, None)
    ]
    for with_decay, without in (plans[:2], plans[2:]):
        assert with_decay.status == without.status
        np.testing.assert_array_equal(with_decay.trajectory.p, without.trajectory.p)


@pytest.mark.parametrize("method", ["qp-speed", "thesis", "thesis-speed", "scp-path"])
def test_the_other_methods_say_they_plan_no_recovery(method: str) -> None:
    """A method that plans no recovery is not asked to: ``not-found``, naming the limit.
    Not ``infeasible``: with the decay a plan within the limits exists."""
    plan = avoid(_head_on(_limits()), method)
    assert str(plan.status) == "not-found"
    assert "overspeed_decay" in plan.message and method in plan.message
    # without the decay the speed above v_max is still a proof for those that give one
    qp = avoid(_head_on(_limits(overspeed_decay=None)), "nlp-path")
    assert str(qp.status) == "infeasible" and "v_max" in qp.message


def test_the_decay_is_a_scenario_field(tmp_path: Path) -> None:
    from ptcot_opt.scenarios import dump_toml, limits_from_dict, load_toml

    text = dump_toml(_head_on(_limits()))
    assert "overspeed_decay = 0.4995" in text
    path = tmp_path / "s.toml"
    path.write_text(text, encoding="utf-8")
    assert load_toml(path).limits.overspeed_decay == pytest.approx(DECAY)
    with pytest.raises(ScenarioError, match="limits.overspeed_decay"):
        limits_from_dict({"overspeed_decay": -1.0})
