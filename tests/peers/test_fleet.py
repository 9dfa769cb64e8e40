"""``peers.fleet``: each aircraft's situation and limits from BlueSky's arrays (pyproj only)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptcot_opt import Encounter, ScenarioError

pytest.importorskip("pyproj")

from bluesky_fleet import pair_fleet
from ptcot_opt.peers.fleet import intruders_within_reach, own_limits, own_situation
from ptcot_opt.peers.geo import LocalPlane
from ptcot_opt.peers.resolver import parse_value


def test_own_situation_radius_is_half_rpz_and_plane_centred_on_own() -> None:
    f = pair_fleet()
    plane = LocalPlane(float(f.lat[0]), float(f.lon[0]))
    others = intruders_within_reach(f, 0)
    assert others == [1]
    sit = own_situation(f, 0, others, plane, own_limits(f, 0, "nlp-path", 0.0))
    assert isinstance(sit, Encounter)
    assert sit.own.radius == pytest.approx(0.5 * 9260.0)
    assert sit.separation_to(0) == pytest.approx(9260.0)
    np.testing.assert_allclose(sit.own.position, [0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(sit.intruder.position, [30_000.0, 30_000.0], rtol=1e-4)
    np.testing.assert_allclose(sit.intruder.velocity, [0.0, -200.0], atol=1e-2)
    assert sit.conflicts()  # they meet at (30 km, 0) after 150 s


def test_a_shared_intruder_gets_the_pairs_share_of_the_separation() -> None:
    """``shares``: the pair's separation becomes that share of BlueSky's (the own radius is
    unchanged), at least MIN_SHARE_RADIUS of it; a share outside (0, 1] is refused."""
    from ptcot_opt.peers.fleet import MIN_SHARE_RADIUS

    f = pair_fleet()
    plane = LocalPlane(float(f.lat[0]), float(f.lon[0]))
    lim = own_limits(f, 0, "nlp-path", 0.0)
    sit = own_situation(f, 0, [1], plane, lim, shares={1: 0.75})
    assert sit.own.radius == pytest.approx(4630.0)
    assert sit.separation_to(0) == pytest.approx(0.75 * 9260.0)
    half = own_situation(f, 0, [1], plane, lim, shares={1: 0.5})
    assert half.intruders[0].radius == pytest.approx(MIN_SHARE_RADIUS * 9260.0)
    for bad in (0.0, 1.5, math.nan):
        with pytest.raises(ScenarioError, match="shares"):
            own_situation(f, 0, [1], plane, lim, shares={1: bad})


def test_far_and_other_layer_aircraft_are_not_planned_against() -> None:
    f = pair_fleet(alt=np.array([0.0, 3000.0]))
    assert intruders_within_reach(f, 0) == []
    assert intruders_within_reach(f, 0, flagged=[1]) == [1]  # a flagged one always counts


def test_accel_setting_bounds_point_mass_methods_by_axmax() -> None:
    """BlueSky turns at g tan(bank) and changes speed at axmax: split gives every method both
    bounds (a_max and a_long_max); turn (own_limits' default) gives nlp-path's one bound
    |a| <= a_max the turn's value, axmax gives it axmax."""
    f = pair_fleet()
    a_turn = 9.80665 * math.tan(float(f.bank[0]))
    ax = float(f.ax_max[0])
    assert ax < a_turn
    for method in ("nlp-path", "qp-speed", "thesis", "mvp"):
        lim = own_limits(f, 0, method, 0.0, "split")
        assert lim.a_max == pytest.approx(a_turn, rel=1e-3)
        assert lim.a_long_max == pytest.approx(ax) and lim.a_along == pytest.approx(ax)
    assert own_limits(f, 0, "nlp-path", 0.0).a_max == pytest.approx(a_turn, rel=1e-3)
    assert own_limits(f, 0, "nlp-path", 0.0).a_long_max is None
    assert own_limits(f, 0, "nlp-path", 0.0, "axmax").a_max == pytest.approx(float(f.ax_max[0]))
    assert own_limits(f, 0, "scp-path", 0.0, "axmax").a_max == pytest.approx(float(f.ax_max[0]))
    for method in ("thesis", "nlp-heading", "mvp"):  # not point-mass: the turn's bound
        assert own_limits(f, 0, method, 0.0, "axmax").a_max == pytest.approx(a_turn, rel=1e-3)
    assert own_limits(f, 0, "qp-speed", 0.0).a_max == pytest.approx(float(f.ax_max[0]))
    assert [parse_value(x) for x in ("TRUE", "3", "2.5", "IPOPT")] == [True, 3, 2.5, "ipopt"]
