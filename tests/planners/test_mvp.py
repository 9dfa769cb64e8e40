"""BlueSky's MVP as a one-shot baseline (skipped when bluesky-simulator is absent)."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("bluesky")

from ptcot_opt import (
    Aircraft,
    Encounter,
    FormulationError,
    Limits,
    Status,
    available_methods,
    avoid,
    scenarios,
)
from ptcot_opt.planners.mvp import bluesky_mvp_velocity
from ptcot_opt.suites import random_suite


def test_registered_when_bluesky_is_installed():
    assert "mvp" in available_methods()


@pytest.mark.parametrize("case", [3, 4, 5])
def test_thesis_cases_are_resolved_to_exact_tangency(case):
    # MVP puts the state-based CPA on the zone inflated by resofach; flown instantly and
    # straight against a constant-velocity intruder, the exact minimum is that radius
    enc = scenarios.thesis("5.1", case)
    plan = avoid(enc, "mvp")
    assert plan.status is Status.FEASIBLE and plan.safe
    assert plan.min_separation == pytest.approx(1.01 * enc.required_separation, rel=1e-9)
    m = plan.manoeuvre
    assert m.kind == "mvp" and m.t0 == m.t1 == 0.0
    v = plan.trajectory.velocity(np.array([0.0, 50.0, 299.0]))
    assert np.allclose(v, m.velocity)  # one velocity, flown straight
    assert math.hypot(*m.velocity) == pytest.approx(m.ground_speed)


def test_random_encounters_tangent_at_resofach():
    suite = random_suite(25, seed=11)
    for enc in suite:
        plan = avoid(enc, "mvp", resofach=1.05)
        assert not plan.manoeuvre.capped
        assert plan.safe
        assert plan.min_separation == pytest.approx(1.05 * enc.required_separation, rel=1e-7)


def test_modes_restrict_heading_or_speed():
    enc = scenarios.thesis("5.1", 5)
    spd = avoid(enc, "mvp", mode="spd").manoeuvre
    hdg = avoid(enc, "mvp", mode="hdg").manoeuvre
    both = avoid(enc, "mvp").manoeuvre
    assert abs(spd.heading_change_deg) < 1e-9 and abs(spd.speed_change) > 0.1
    assert abs(hdg.speed_change) < 1e-9 and abs(hdg.heading_change_deg) > 0.1
    assert abs(both.speed_change) > 0.1 and abs(both.heading_change_deg) > 0.1


def test_speed_is_capped_to_the_limits():
    enc = scenarios.thesis("5.1", 5)
    tight = Limits(v_min=99.0, v_max=101.0)
    plan = avoid(enc, "mvp", mode="spd", limits=tight)
    assert plan.manoeuvre.capped
    assert 99.0 - 1e-9 <= plan.manoeuvre.ground_speed <= 101.0 + 1e-9
    assert not plan.safe and plan.status is Status.UNCERTIFIED  # the capped change falls short


def test_reaction_time_and_accelerated_realisation():
    enc = scenarios.thesis("5.1", 3)
    lim = enc.limits.replace(reaction_time=10.0, a_max=2.0)
    plan = avoid(enc, "mvp", realise="accelerate", limits=lim)
    m = plan.manoeuvre
    assert m.t0 == 10.0 and m.t1 > m.t0
    nominal = enc.nominal()
    ts = np.linspace(0.0, 10.0, 11)
    assert np.allclose(plan.trajectory.position(ts), nominal.position(ts))
    acc = plan.trajectory.acceleration(np.array([(m.t0 + m.t1) / 2]))[0]
    assert math.hypot(*acc) == pytest.approx(2.0)
    assert np.allclose(plan.trajectory.velocity(np.array([m.t1 + 1.0]))[0], m.velocity)
    assert not plan.certificate.exceeds("a_max")
    # the instant version jumps, which the certificate reports
    inst = avoid(enc, "mvp", limits=lim)
    assert inst.certificate.exceeds("turn_rate_max")


def _fly_like_bluesky(p, v, track_new, speed_new, bank_acc, ax, t_end, dt=1e-3):
    """BlueSky's kinematics by brute force: heading rate g tan(bank) / V towards the new
    track the shorter way, speed at axmax towards the new speed, small Euler steps."""
    p, psi, V = np.array(p, float), math.atan2(v[1], v[0]), math.hypot(*v)
    target = math.radians(90.0 - track_new)  # compass track -> plane angle
    out = []
    for _ in range(round(t_end / dt)):
        err = (target - psi + math.pi) % (2 * math.pi) - math.pi
        psi += math.copysign(min(abs(err), bank_acc / V * dt), err)
        V += math.copysign(min(abs(speed_new - V), ax * dt), speed_new - V)
        p = p + V * dt * np.array([math.cos(psi), math.sin(psi)])
        out.append(p.copy())
    return np.array(out)


@pytest.mark.parametrize("case", [3, 5])
def test_turn_realisation_flies_as_bluesky_does(case):
    # the plugin's mvp: the new velocity is reached by a turn at the bank's rate and a speed
    # change at axmax at once, checked against a 1 ms integration of the same kinematics
    enc = scenarios.thesis("5.1", case)
    V = enc.own.speed
    # a_max: the lateral acceleration of a 0.05 rad/s turn; the speed changes at 0.3 m/s²
    lim = enc.limits.replace(a_max=0.05 * V, turn_rate_max=0.05, a_long_max=0.3)
    plan = avoid(enc, "mvp", realise="turn", limits=lim)
    m = plan.manoeuvre
    instant = avoid(enc, "mvp", limits=lim)
    assert m.velocity == instant.manoeuvre.velocity  # the same MVP velocity, flown otherwise
    turn = abs(m.heading_change_deg)
    assert m.t1 > math.radians(turn) / 0.05 * 0.9 and m.t1 > abs(m.speed_change) / 0.3 * 0.999
    # exact at the breakpoints: the tail flies MVP's velocity
    assert np.allclose(plan.trajectory.velocity(np.array([m.t1, m.t1 + 50.0])), m.velocity,
                       rtol=0.0, atol=1e-9)  # fmt: skip
    # BlueSky turns at a constant bank, so its rate grows as it slows down (the bound is the
    # rate at the current speed); the constant-acceleration pieces' along-track part at a
    # piece's end takes sin(ωh/2) of the lateral acceleration
    from ptcot_opt.kinematics import TURN_PIECE

    slowest = min(V, V + m.speed_change)
    slack = {
        "a_long_max": 0.3 + 0.05 * V * math.sin(0.05 * TURN_PIECE / 2),
        "turn_rate_max": 0.05 * V / slowest * 1.01,
        "a_max": math.hypot(0.05 * V, 0.3),
    }
    for b in plan.certificate.exceeded:
        assert not b.instantaneous and b.value <= slack[b.bound], b
    dt = 1e-3
    ref = _fly_like_bluesky(enc.own.position, enc.own.velocity, m.track_deg, m.ground_speed,
                            0.05 * V, 0.3, m.t1 + 20.0, dt)  # fmt: skip
    ts = dt * np.arange(1, ref.shape[0] + 1)
    err = np.hypot(*(plan.trajectory.position(ts) - ref).T)
    assert err.max() < 1.0  # metres: pieces of <= 4 s against the arc, and Euler's O(dt)
    # the certificate is for this trajectory: the turn takes time, which MVP does not allow
    assert plan.min_separation < instant.min_separation


@pytest.mark.parametrize("case", [1, 5])
def test_inflate_raises_resofach_until_the_flown_plan_certifies(case):
    # the one-shot MVP flown as a turn falls short (it does not allow for the turn's time);
    # inflate tries resofach x 1.25, x 1.25², ... and keeps the least that certifies
    enc = scenarios.thesis("5.1", case)
    lim = enc.limits.replace(a_max=0.05 * enc.own.speed, turn_rate_max=0.05, a_long_max=0.3)
    one = avoid(enc, "mvp", realise="turn", limits=lim)
    assert one.status is Status.UNCERTIFIED and one.manoeuvre.resofach == 1.01
    plan = avoid(enc, "mvp", realise="turn", inflate=4, limits=lim)
    f = plan.manoeuvre.resofach
    k = round(math.log(f / 1.01) / math.log(1.25))
    assert plan.safe and k >= 1 and f == pytest.approx(1.01 * 1.25**k)
    assert plan.stats.iterations == k + 1 and f"resofach raised to {f:.4g}" in plan.message
    assert not avoid(enc, "mvp", realise="turn", resofach=f / 1.25, limits=lim).safe
    # the same factor given directly gives the same plan
    direct = avoid(enc, "mvp", realise="turn", resofach=f, limits=lim)
    assert direct.manoeuvre.velocity == plan.manoeuvre.velocity and direct.safe
    # a plan that certifies at once is not inflated
    assert avoid(enc, "mvp", inflate=4, limits=lim).manoeuvre.resofach == 1.01


def test_no_state_based_conflict_means_mvp_does_nothing():
    # the straight-line prediction misses by 3 km; the intruder's acceleration brings it in
    own = Aircraft((0.0, 0.0), (100.0, 0.0), 1000.0)
    intr = Aircraft((10_000.0, 3000.0), (-100.0, 0.0), 1000.0, acceleration=(0.0, -1.0))
    enc = Encounter(own, intr, 300.0)
    assert enc.conflict().conflict
    plan = avoid(enc, "mvp")
    # MVP has nothing to offer here: a limitation of the method, not a proof (issue 13)
    assert plan.status is Status.NOT_FOUND and not plan.safe
    assert "sees no conflict" in plan.message
    assert (
        bluesky_mvp_velocity((0, 0), (100, 0), (10_000, 3000), (-100, 0), 2000, 300, (50, 200))
        is None
    )


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"mode": "vertical"}, "mode"),
        ({"realise": "teleport"}, "realise"),
        ({"resofach": -1}, "resofach"),
        ({"lookahead": 0}, "lookahead"),
        ({"inflate": -1}, "inflate"),
        ({"inflate": 11}, "inflate"),
        ({"inflate": 1.5}, "inflate"),
        ({"priority": "FF1"}, "unknown option"),
    ],
)
def test_options_are_checked(options, match):
    with pytest.raises(FormulationError, match=match):
        avoid(scenarios.thesis("5.1", 1), "mvp", **options)


def test_the_default_realises_instantly():
    m = avoid(scenarios.thesis("5.1", 1), "mvp").manoeuvre.as_dict()
    assert m["kind"] == "mvp" and m["realise"] == "instant"


# ----------------------------------------------------------------- several intruders (issue 13)
def test_several_intruders_sum_bluesky_resolutions():
    """MVP's native multi-aircraft form: BlueSky sums the own aircraft's resolution over every
    pair in conflict, so (uncapped, heading and speed) the new velocity is the nominal one plus
    the sum of the single-pair changes, each computed by the same BlueSky code."""
    from ptcot_opt.suites import super_conflict

    sit = super_conflict(8)
    plan = avoid(sit, "mvp")
    m = plan.manoeuvre
    assert plan.method == "mvp" and not m.capped
    assert [q.name for q in m.pairs] == [f"AC{k}" for k in range(1, 8)]
    own_p, own_v = sit.own.p, sit.own.v
    lim = sit.limits
    v_lo, v_hi = lim.speed_bounds(sit.v_nom)
    total = np.zeros(2)
    for i, x in enumerate(sit.intruders):
        one = bluesky_mvp_velocity(
            own_p, own_v, x.p, x.v, sit.separation_to(i), sit.horizon, (v_lo, v_hi)
        )
        assert one is not None
        total += np.array(one["velocity"]) - own_v
    assert np.allclose(np.array(m.velocity) - own_v, total, atol=1e-9)
    # the plan is certified against every intruder, whatever MVP claimed
    assert plan.certificate is not None and len(plan.certificate.hazards) == 7


def test_zones_are_ignored_and_said_so_but_certified():
    from ptcot_opt.suites import zones_suite

    for sit in zones_suite():
        plan = avoid(sit, "mvp")
        assert "MVP ignores the" in plan.message and plan.manoeuvre.zones_ignored == len(sit.zones)
        cert = plan.certificate
        assert cert is not None and len(cert.hazards) == sit.n_hazards
        assert plan.safe == cert.ok  # certified against the zones too
