"""``Limits.a_long_max``: the along-track acceleration bound, its exact check in ``verify`` and
the planners that honour it (nlp-path's rows, scp-path's linearised rows, qp-speed's bound)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ptcot_opt import Aircraft, Encounter, Limits, avoid
from ptcot_opt.certify import check_bounds
from ptcot_opt.exceptions import ScenarioError
from ptcot_opt.kinematics import Trajectory
from ptcot_opt.scenarios import limits_from_dict

OWN = Aircraft((0.0, 0.0), (100.0, 0.0), 500.0)
CROSSING = Aircraft((6000.0, -6000.0), (0.0, 100.0), 500.0)


def sampled_along(traj: Trajectory, horizon: float, n: int = 20_001) -> float:
    """The largest |a·v|/|v| on a dense grid of ``[0, horizon)`` (the brute-force reference;
    at a last breakpoint the constant-velocity tail begins)."""
    t = np.linspace(0.0, horizon, n)[:-1]
    v = traj.velocity(t)
    a = traj.acceleration(t)
    return float(np.max(np.abs((v * a).sum(axis=1)) / np.hypot(v[:, 0], v[:, 1])))


def test_limits_check_and_derive() -> None:
    lim = Limits(a_max=4.0, a_long_max=0.5)
    assert lim.a_along == 0.5 and lim.long_bound
    assert Limits(a_max=2.0, a_long_max=3.0).a_along == 2.0
    assert not Limits(a_max=2.0, a_long_max=3.0).long_bound  # a_max already bounds it
    assert Limits().a_along == 2.0 and Limits().a_long_max is None
    assert lim.as_dict()["a_long_max"] == 0.5
    for bad in (-1.0, 0.0, math.nan):
        with pytest.raises(ScenarioError, match="a_long_max"):
            Limits(a_long_max=bad)
    assert limits_from_dict({"a_max": 4.0, "a_long_max": 0.5}).a_long_max == 0.5
    with pytest.raises(ScenarioError, match="limits.a_long_max"):
        limits_from_dict({"a_long_max": -2.0})


@settings(max_examples=60, deadline=None)
@given(
    speed=st.floats(10.0, 300.0),
    heading=st.floats(-math.pi, math.pi),
    acc=st.floats(0.01, 10.0),
    angle=st.floats(-math.pi, math.pi),
    duration=st.floats(0.5, 60.0),
)
def test_verify_along_track_is_the_sampled_maximum(
    speed: float, heading: float, acc: float, angle: float, duration: float
) -> None:
    """One piece of constant acceleration: the reported along-track maximum is the sampled
    one (it is attained at an end) and the bound is flagged exactly when it is exceeded."""
    v0 = speed * np.array([math.cos(heading), math.sin(heading)])
    a = acc * np.array([math.cos(heading + angle), math.sin(heading + angle)])
    # keep the speed away from zero on the piece: the along-track direction is then defined
    tau = -(v0 @ a) / (a @ a)
    if 0.0 <= tau <= duration and np.hypot(*(v0 + a * tau)) < 1.0:
        return
    traj = Trajectory.from_controls((0.0, 0.0), v0, np.array([0.0, duration]), a[None, :])
    ref = sampled_along(traj, duration)
    loose = Limits(a_max=20.0, v_min=0.0, v_max=1e4, turn_rate_max=None, a_long_max=ref * 1.001)
    tight = loose.replace(a_long_max=ref * 0.99)
    kw = {"nominal_speed": speed}
    assert not [b for b in check_bounds(traj, loose, duration, **kw) if b.bound == "a_long_max"]
    (hit,) = [b for b in check_bounds(traj, tight, duration, **kw) if b.bound == "a_long_max"]
    assert ref * (1.0 - 1e-12) <= hit.value <= ref * (1.0 + 1e-3)  # attained at the end


def test_nlp_path_keeps_the_bound_at_every_instant() -> None:
    free = avoid(Encounter(OWN, CROSSING, 200.0, Limits(a_max=4.0)), "nlp-path")
    assert free.safe and sampled_along(free.trajectory, 200.0) > 1.0  # a fast speed change
    lim = Limits(a_max=4.0, a_long_max=0.3)
    plan = avoid(Encounter(OWN, CROSSING, 200.0, lim), "nlp-path")
    assert plan.safe
    assert sampled_along(plan.trajectory, 200.0) <= 0.3 * (1.0 + 1e-9)
    assert not plan.certificate.exceeds("a_long_max")
    assert plan.objective > free.objective  # the speed class is closed: it must turn


def test_a_bound_above_a_max_changes_nothing() -> None:
    """``a_long_max >= a_max`` is no bound: the default NLP (no rows), the same plan."""
    a = avoid(Encounter(OWN, CROSSING, 200.0, Limits(a_max=4.0)), "nlp-path")
    b = avoid(Encounter(OWN, CROSSING, 200.0, Limits(a_max=4.0, a_long_max=5.0)), "nlp-path")
    assert b.objective == pytest.approx(a.objective, rel=1e-12)


def test_qp_speed_uses_the_along_track_bound() -> None:
    """A straight path's acceleration is all along-track: qp-speed with ``a_long_max`` is
    qp-speed with ``a_max = a_long_max``, and its proofs name the field."""
    enc = Encounter(OWN, CROSSING, 200.0, Limits(a_max=4.0, a_long_max=0.5))
    same = Encounter(OWN, CROSSING, 200.0, Limits(a_max=0.5))
    p, q = avoid(enc, "qp-speed"), avoid(same, "qp-speed")
    assert p.status == q.status
    if p.objective is not None:
        assert p.objective == pytest.approx(q.objective, rel=1e-9)
    proof = avoid(Encounter(OWN, CROSSING, 200.0, Limits(a_max=4.0, a_long_max=0.05)), "qp-speed")
    assert str(proof.status) == "infeasible" and "a_long_max" in proof.message


def test_scp_path_plans_within_the_bound_or_says_not_found() -> None:
    plan = avoid(Encounter(OWN, CROSSING, 200.0, Limits(a_max=4.0, a_long_max=1.0)), "scp-path")
    if plan.safe:
        assert sampled_along(plan.trajectory, 200.0) <= 1.0 * (1.0 + 1e-3)
    else:
        assert str(plan.status) == "not-found"


def test_nlp_path_also_starts_from_nlp_heading_when_the_bound_binds() -> None:
    """``heading_start`` (None: when ``a_long_max`` binds): nlp-heading's certified
    constant-speed plan is one more start of nlp-path's search; without the bound, or with
    ``heading_start=False``, it is not; nlp-heading itself never takes it."""
    from ptcot_opt.planners.nlp.search import heading_start

    bound, free = Limits(a_max=4.0, a_long_max=0.3), Limits(a_max=4.0)
    assert heading_start(True, bound, {}) and not heading_start(True, free, {})
    assert heading_start(True, free, {"heading_start": True})
    assert not heading_start(True, bound, {"heading_start": False})
    assert not heading_start(False, bound, {"heading_start": True})  # nlp-heading

    def starts(plan):
        return [d["warm_start"] for d in plan.stats.extra["sides"]]

    plan = avoid(Encounter(OWN, CROSSING, 200.0, bound), "nlp-path")
    assert plan.safe and "nlp-heading" in starts(plan)
    assert sampled_along(plan.trajectory, 200.0) <= 0.3 * (1.0 + 1e-9)
    off = avoid(Encounter(OWN, CROSSING, 200.0, bound), "nlp-path", heading_start=False)
    assert "nlp-heading" not in starts(off)
    assert "nlp-heading" not in starts(avoid(Encounter(OWN, CROSSING, 200.0, free), "nlp-path"))
    assert plan.objective <= off.objective * (1.0 + 1e-6) or off.safe is False
