"""Scenario files, the thesis's encounters and `ptcot detect`."""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

import pytest

from ptcot_opt import Limits, ScenarioError, scenarios
from scenario_text import GOOD


def test_thesis_encounters() -> None:
    enc = scenarios.thesis("5.1", 5)
    assert enc.own.heading_deg == pytest.approx(math.degrees(math.atan2(20, 18)))
    assert enc.limits.v_min == 50 and enc.limits.v_max == 200
    assert scenarios.thesis("5.5", 1).limits.v_max == 250
    assert enc.goal == (10_000.0, 20_000.0)
    assert len(scenarios.thesis_suite()) == 10
    with pytest.raises(ScenarioError, match="table"):
        scenarios.thesis("9.9", 1)
    with pytest.raises(ScenarioError, match="case"):
        scenarios.thesis("5.1", 6)


def test_load_toml_and_round_trip(tmp_path: Path) -> None:
    f = tmp_path / "s.toml"
    f.write_text(GOOD)
    enc = scenarios.load_toml(f)
    assert enc.name == "crossing" and enc.horizon == 300
    assert enc.intruder.velocity == pytest.approx((0.0, -100.0))
    assert enc.limits.turn_rate_max == pytest.approx(math.radians(3))
    assert enc.conflict().intervals[0] == pytest.approx((85.857864, 114.142136))
    g = tmp_path / "back.toml"
    g.write_text(scenarios.dump_toml(enc))
    back = scenarios.load_toml(g)
    assert back.own == enc.own and back.intruder == enc.intruder and back.limits == enc.limits
    inst = enc.replace(limits=Limits(turn_rate_max=None))
    g.write_text(scenarios.dump_toml(inst))
    assert scenarios.load_toml(g).limits.turn_rate_max is None
    for e in scenarios.thesis_suite(("3.2", "3.4", "5.1", "5.5")):
        g.write_text(scenarios.dump_toml(e))
        again = scenarios.load_toml(g)
        assert again.own == e.own and again.intruder == e.intruder and again.goal == e.goal


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (GOOD.replace("radius = 1000\n", "radius = -5\n", 1), r"aircraft\[0\]\.radius"),
        (GOOD.replace("horizon = 300", ""), "horizon"),
        (GOOD.replace("horizon = 300", "horizon = 0"), "horizon"),
        (GOOD.replace("velocity = [100, 0]", "velocity = [100]"), r"aircraft\[0\]\.velocity"),
        (GOOD.replace("heading_deg = -90\n", ""), r"aircraft\[1\]\.heading_deg"),
        (GOOD.replace("v_max = 200", "v_max = 20"), "limits.v_min"),
        (GOOD.replace("v_min = 50", "vmin = 50"), "limits.vmin"),
        (GOOD.replace('name = "UAV"', 'name = "UAV"\ncolour = 3'), r"aircraft\[0\]\.colour"),
        (GOOD.replace("velocity = [100, 0]", 'velocity = ["a", 0]'), r"aircraft\[0\]\.velocity"),
    ],
)
def test_bad_scenario_files_name_the_field(tmp_path: Path, text: str, match: str) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ScenarioError, match=match):
        scenarios.load_toml(f)


def test_toml_syntax_error_gives_the_line(tmp_path: Path) -> None:
    f = tmp_path / "broken.toml"
    f.write_text(GOOD.replace("horizon = 300", "horizon = = 300"))
    with pytest.raises(ScenarioError, match="line 3"):
        scenarios.load_toml(f)


def test_missing_file() -> None:
    with pytest.raises(ScenarioError, match="cannot read"):
        scenarios.load_toml("/nonexistent/x.toml")


def test_non_utf8_and_bom_files(tmp_path: Path) -> None:
    f = tmp_path / "latin1.toml"
    f.write_bytes(GOOD.replace("UAV", "UAVé").encode("latin-1"))
    with pytest.raises(
        ScenarioError, match=r"latin1.toml: not a UTF-8 text file \(byte \d+ is 0xe9\)"
    ):
        scenarios.load_toml(f)
    f = tmp_path / "bom.toml"
    f.write_text("\ufeff" + GOOD, encoding="utf-8")
    assert scenarios.load_toml(f).name == "crossing"
    with pytest.raises(ScenarioError, match="is a directory"):
        scenarios.load_toml(tmp_path)


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ("horizon = 300", 'horizon = "300"', "horizon: expected a number, got '300'"),
        ("radius = 1000\n", 'radius = "5"\n', "aircraft[0].radius: expected a number, got '5'"),
        ("speed = 100", 'speed = "100"', "aircraft[1].speed: expected a number"),
        ("horizon = 300", "horizon = 1e10", "horizon: must be at most 1e+09 s"),
        ('name = "UAV"', "name = 7", "aircraft[0].name: expected a string, got 7"),
    ],
)
def test_scenario_numbers_only(tmp_path: Path, old: str, new: str, match: str) -> None:
    assert old in GOOD
    f = tmp_path / "bad.toml"
    f.write_text(GOOD.replace(old, new, 1))
    with pytest.raises(ScenarioError, match=re.escape(match)):
        scenarios.load_toml(f)


def test_max_heading_change_deg_is_checked_in_degrees() -> None:
    base = scenarios.thesis("5.1", 1)
    data = tomllib.loads(scenarios.dump_toml(base))
    data["limits"]["max_heading_change_deg"] = 400
    with pytest.raises(
        ScenarioError, match=r"^limits\.max_heading_change_deg: must be <= 180, got 400$"
    ):
        scenarios.encounter_from_dict(data)
    data["limits"]["max_heading_change_deg"] = 180
    assert scenarios.encounter_from_dict(data).limits.max_heading_change == pytest.approx(math.pi)


def test_load_suite_reports_a_missing_daa_file_before_the_radius(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="cannot read"):
        scenarios.load_suite(tmp_path / "missing.daa")
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(ScenarioError, match="not a .toml or .daa file"):
        scenarios.load_suite(tmp_path / "notes.txt")
