"""sim.scenario: the built-in traffic (super-N, random-airspace, flows) and the TOML format."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptcot_opt import Zone
from ptcot_opt.exceptions import BackendNotFound, ScenarioError
from ptcot_opt.sim import (
    DENSITY_LEVELS,
    SimAircraft,
    SimScenario,
    flows,
    load_scenario,
    load_scenario_toml,
    random_airspace,
    super_ring,
)
from ptcot_opt.sim.scenario import DENSITY_UNIT, NM


def test_super_ring_matches_the_situation_suite():
    sc = super_ring(8)
    assert sc.name == "super-8" and sc.n == 8
    for ac in sc.aircraft:
        assert math.hypot(*ac.position) == pytest.approx(50_000.0)
        assert ac.speed == pytest.approx(100.0) and ac.radius == 1000.0
        np.testing.assert_allclose(ac.goal, -np.array(ac.position), atol=1e-9)
        # flying to the centre
        assert np.dot(ac.velocity, ac.position) == pytest.approx(-100.0 * 50_000.0)


def test_flows_cross_at_the_origin_in_step():
    sc = flows(6, angle_deg=90.0)
    names = [a.name for a in sc.aircraft]
    assert names == ["A0", "A1", "A2", "B0", "B1", "B2"]
    a1, b1 = sc.aircraft[1], sc.aircraft[4]
    assert math.hypot(*a1.position) == pytest.approx(40_000.0)
    assert math.hypot(*b1.position) == pytest.approx(40_000.0)
    np.testing.assert_allclose(b1.velocity, (0.0, 100.0), atol=1e-9)
    np.testing.assert_allclose(a1.goal, (30_000.0, 0.0))
    assert len(flows(5).aircraft) == 5


@pytest.mark.parametrize("density", DENSITY_LEVELS)
def test_random_airspace_has_the_density_and_no_early_conflict(density):
    sc = random_airspace(40, density, seed=3)
    side = sc.meta["sector_side_m"]
    assert sc.n / side**2 * DENSITY_UNIT == pytest.approx(density)
    assert side == pytest.approx(100 * NM * math.sqrt(40 / density))
    P = np.array([a.position for a in sc.aircraft])
    V = np.array([a.velocity for a in sc.aircraft])
    G = np.array([a.goal for a in sc.aircraft])
    half = side / 2 * (1 + 1e-12)
    assert np.all(np.abs(P) <= half) and np.all(np.abs(G) <= half)
    # goals on the boundary, headings towards them
    assert np.allclose(np.abs(G).max(axis=1), side / 2)
    d = G - P
    cross = d[:, 0] * V[:, 1] - d[:, 1] * V[:, 0]
    np.testing.assert_allclose(cross, 0.0, atol=1e-6 * side * 100)
    # no pair loses separation within the first 60 s (sampled finely: a test, not a metric)
    for t in np.linspace(0.0, 60.0, 61):
        X = P + V * t
        D = np.hypot(*(X[:, None, :] - X[None, :, :]).transpose(2, 0, 1))
        np.fill_diagonal(D, np.inf)
        assert D.min() >= 2000.0


def test_random_airspace_is_deterministic_per_seed():
    a = random_airspace(20, 100.0, seed=7)
    b = random_airspace(20, 100.0, seed=7)
    c = random_airspace(20, 100.0, seed=8)
    assert a.aircraft == b.aircraft and a.aircraft != c.aircraft
    with pytest.raises(ScenarioError, match="density"):
        random_airspace(50, 1e7, seed=0)
    with pytest.raises(ScenarioError, match="seed"):
        random_airspace(5, 100.0, seed=-1)
    with pytest.raises(ScenarioError, match="n"):
        random_airspace(0, 100.0)


def test_load_scenario_names():
    assert load_scenario("super-5").n == 5
    assert load_scenario("flows", n=4).n == 4
    assert load_scenario("random-airspace", n=7, density=50.0, seed=1).meta["density"] == 50.0
    for bad in ("super-1", "super-x", "nothing"):
        with pytest.raises(ScenarioError, match="scenario"):
            load_scenario(bad)


def test_without_resolution_keeps_the_traffic():
    sc = flows(4)
    base = sc.without_resolution()
    assert base.methods("thesis") == ("none",) * 4
    assert [a.position for a in base.aircraft] == [a.position for a in sc.aircraft]


def test_limits_for_pins_the_speed_bounds_to_the_cruise_speed():
    sc = super_ring(2)
    lim = sc.limits_for(0)
    assert (lim.v_min, lim.v_max) == (50.0, 200.0)


def test_aircraft_validation_names_the_field():
    with pytest.raises(ScenarioError, match=r"X\.velocity: a simulated aircraft must move"):
        SimAircraft("X", (0, 0), (0, 0), 10, (100, 0))
    with pytest.raises(ScenarioError, match=r"X\.goal"):
        SimAircraft("X", (0, 0), (1, 0), 10, (5, 0))
    with pytest.raises(ScenarioError, match="cooperative"):
        SimAircraft("X", (0, 0), (1, 0), 10, (500, 0), cooperative="no")  # type: ignore[arg-type]
    a = SimAircraft("X", (0, 0), (1, 0), 10, (500, 0))
    with pytest.raises(ScenarioError, match="used twice"):
        SimScenario("s", (a, a))
    with pytest.raises(ScenarioError, match="at least one"):
        SimScenario("s", ())


TOML = """
name = "two and a zone"

[[aircraft]]
name = "east"
position = [-20000.0, 0.0]
speed = 100.0
radius = 1000.0
goal = [20000.0, 0.0]

[[aircraft]]
name = "north"
position = [0.0, -20000.0]
velocity = [0.0, 120.0]
radius = 800.0
goal = [0.0, 20000.0]
method = "thesis-position"

[[aircraft]]
position = [5000.0, -20000.0]
speed = 80.0
heading_deg = 90.0
radius = 500.0
goal = [5000.0, 20000.0]
cooperative = false

[[zone]]
type = "circle"
centre = [0.0, 10000.0]
radius = 2000.0

[limits]
a_max = 1.5
"""


def test_toml_scenario(tmp_path):
    path = tmp_path / "sim.toml"
    path.write_text(TOML)
    sc = load_scenario_toml(path)
    assert sc.name == "two and a zone" and sc.n == 3
    east, north, third = sc.aircraft
    np.testing.assert_allclose(east.velocity, (100.0, 0.0))  # speed alone: towards the goal
    assert north.method == "thesis-position" and east.method is None
    assert third.name == "AC2" and third.cooperative is False
    assert len(sc.zones) == 1 and isinstance(sc.zones[0], Zone)
    assert sc.limits.a_max == 1.5
    assert load_scenario(str(path)).n == 3


@pytest.mark.parametrize(
    ("old", "new", "needle", "exc"),
    [
        ('goal = [20000.0, 0.0]\n', "", "aircraft[0].goal: missing", ScenarioError),
        ('method = "thesis-position"', 'method = "nope"', "nope", BackendNotFound),
        ("cooperative = false", 'cooperative = "no"', "aircraft[2].cooperative", ScenarioError),
        ("radius = 800.0", "radius = -1.0", "aircraft[1].radius", ScenarioError),
        ('name = "two and a zone"', 'horizon = 300', "horizon: unknown top-level", ScenarioError),
        ("speed = 80.0", "speed = 80.0\nacceleration = [1.0, 0.0]", "aircraft[2].acceleration",
         ScenarioError),
        ("goal = [5000.0, 20000.0]", "goal = [5000.0, -20000.0]", "aircraft[2].goal",
         ScenarioError),
        ('type = "circle"', 'type = "blob"', "zone[0].type", ScenarioError),
    ],
)  # fmt: skip
def test_toml_errors_name_the_field(tmp_path, old, new, needle, exc):
    assert old in TOML
    path = tmp_path / "bad.toml"
    path.write_text(TOML.replace(old, new, 1))
    with pytest.raises(exc, match=None) as info:
        load_scenario_toml(path)
    assert needle in str(info.value)


def test_toml_file_errors(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario_toml(tmp_path / "missing.toml")
    (tmp_path / "syntax.toml").write_text("[[aircraft]\n")
    with pytest.raises(ScenarioError, match="TOML syntax"):
        load_scenario_toml(tmp_path / "syntax.toml")
