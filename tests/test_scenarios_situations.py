"""``scenarios``' situations in TOML files: several aircraft and zones round trip, the along-track
bound survives it, two aircraft and no zone stay an Encounter, and bad zones name the field."""

from __future__ import annotations

import pytest

from ptcot_opt import Encounter, ScenarioError, scenarios
from ptcot_opt.situation import Situation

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
