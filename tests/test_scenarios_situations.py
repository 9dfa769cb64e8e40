"""Situations in files and suites: TOML with several aircraft and zones, .daa as one situation,
the built-in multi-hazard suites, and their figures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptcot_opt import Aircraft, Encounter, ScenarioError, scenarios
from ptcot_opt.hazards import Zone
from ptcot_opt.plotting import plot_plan
from ptcot_opt.situation import Situation, conflicts
from ptcot_opt.suites import random_multi, super_conflict, zones_suite

TOML = """
name = "two-and-a-box"
horizon = 250
goal = [25000, 0]

[[aircraft]]
name = "own"
position = [0, 0]
velocity = [100, 0]
radius = 500

[[aircraft]]
position = [10000, -10000]
speed = 100
track_deg = 0
radius = 400

[[aircraft]]
name = "B"
position = [20000, 8000]
velocity = [0, -50]
acceleration = [0, -0.1]
radius = 600

[[zone]]
type = "circle"
name = "hill"
centre = [15000, 3000]
radius = 2000
margin = 100

[[zone]]
type = "polygon"
vertices = [[5000, 4000], [9000, 4000], [7000, 8000]]
"""


def test_toml_situation_round_trip(tmp_path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(TOML)
    sit = scenarios.load_toml(path)
    assert isinstance(sit, Situation) and not isinstance(sit, Encounter)
    assert sit.hazard_names == ("T0", "B", "hill", "Z1")
    assert sit.intruders[0].velocity == pytest.approx((0.0, 100.0))
    assert sit.zones[0].margin == 100.0 and sit.zones[1].kind == "polygon"
    again = tmp_path / "again.toml"
    again.write_text(scenarios.dump_toml(sit))
    back = scenarios.load_toml(again)
    assert back == sit.replace(name="two-and-a-box")


def test_the_along_track_bound_survives_a_round_trip(tmp_path) -> None:
    enc = scenarios.thesis("5.1", 1)
    enc = enc.replace(limits=enc.limits.replace(a_max=4.0, a_long_max=0.5))
    path = tmp_path / "e.toml"
    path.write_text(scenarios.dump_toml(enc))
    assert scenarios.load_toml(path).limits.a_long_max == 0.5


def test_two_aircraft_and_no_zone_stay_an_encounter(tmp_path) -> None:
    enc = scenarios.thesis("5.1", 1)
    path = tmp_path / "e.toml"
    path.write_text(scenarios.dump_toml(enc))
    assert isinstance(scenarios.load_toml(path), Encounter)


@pytest.mark.parametrize(
    ("zone", "match"),
    [
        ('type = "square"', r"zone\[0\]\.type: expected"),
        ('type = "circle"\ncentre = [0, 0]', r"zone\[0\]\.radius: missing"),
        ('type = "circle"\ncentre = [0, 0]\nradius = -1', r"zone\[0\]\.radius: must be > 0"),
        ('type = "polygon"\nvertices = [[0, 0], [1, 0]]', r"zone\[0\]\.vertices: a polygon needs"),
        (
            'type = "polygon"\nvertices = [[0,0],[1,1],[1,0],[0,1]]',
            r"zone\[0\]\.vertices: .*itself",
        ),
        (
            'type = "polygon"\nvertices = [[0,0],[1,0],[0,1]]\nradius = 3',
            r"zone\[0\]\.radius: unknown",
        ),
        ('type = "circle"\ncentre = [0, 0]\nradius = "5"', r"zone\[0\]\.radius: expected a number"),
    ],
)
def test_bad_zones_name_the_field(tmp_path, zone: str, match: str) -> None:
    text = TOML.split("[[zone]]")[0] + "[[zone]]\n" + zone + "\n"
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=match):
        scenarios.load_toml(path)


def test_super_conflict_is_the_ring() -> None:
    sit = super_conflict(8)
    assert sit.name == "super-8" and len(sit.intruders) == 7
    assert sit.horizon == pytest.approx(1000.0) and sit.goal == (-50_000.0, 0.0)
    for k, ac in enumerate((sit.own, *sit.intruders)):
        ang = 2 * math.pi * k / 8
        assert ac.position == pytest.approx((50_000 * math.cos(ang), 50_000 * math.sin(ang)))
        assert ac.velocity == pytest.approx((-100 * math.cos(ang), -100 * math.sin(ang)))
        assert ac.radius == 1000.0
    # everyone meets at the centre at t = 500 s: a conflict with every other aircraft
    assert {c.name for c in conflicts(sit)} == {f"AC{k}" for k in range(1, 8)}
    assert [s.name for s in scenarios.load_suite("super-12")] == ["super-12"]
    with pytest.raises(ScenarioError, match="super-N"):
        scenarios.load_suite("super-x")


def test_random_multi_is_seeded_and_always_in_conflict() -> None:
    a = random_multi(30, seed=4)
    b = random_multi(31, seed=4)
    assert a == b[:30]  # a prefix, order-independent
    assert all(2 <= len(s.intruders) <= 5 for s in a)
    assert all(conflicts(s) for s in a)  # the first intruder is always in conflict
    counts = {len(s.intruders) for s in random_multi(60, seed=1)}
    assert counts == {2, 3, 4, 5}
    acc = random_multi(5, seed=2, accelerating=True)
    assert any(np.any(np.array(x.acceleration) != 0) for s in acc for x in s.intruders)


def test_zones_suite_conflicts_as_documented() -> None:
    got = {s.name: [c.name for c in conflicts(s)] for s in zones_suite()}
    assert got == {
        "corridor": ["crossing"],
        "gate": ["head-on"],
        "notch": ["southbound"],
        "wall": ["crossing", "wall"],
        "mixed": ["south", "head-on"],
    }
    assert [s.name for s in scenarios.load_suite("zones")] == list(got)


def test_situation_figure_draws_every_hazard(tmp_path) -> None:
    sit = zones_suite()[-1]
    fig = plot_plan(sit, None, tmp_path / "mixed.png")
    assert (tmp_path / "mixed.png").stat().st_size > 10_000
    plane = fig.axes[1]
    texts = {t.get_text() for t in plane.texts}
    for name in sit.hazard_names:
        assert name in texts or any(t.startswith(f"{name}:") for t in texts)
    # two zones filled, and one closest-approach circle per hazard (plus intruder circles)
    assert len(plane.patches) >= 2 + sit.n_hazards


def test_situation_accepts_zones_only() -> None:
    own = Aircraft((0, 0), (100, 0), 500)
    sit = Situation(own, (), [Zone.circle((10_000, 0), 1000)], horizon=200)
    assert [c.kind for c in conflicts(sit)] == ["zone"]
