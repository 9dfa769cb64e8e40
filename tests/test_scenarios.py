"""Scenario files, the thesis's encounters and `ptcot detect`."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from ptcot_opt import Aircraft, Limits, ScenarioError, heading_to_track, scenarios, track_to_heading
from ptcot_opt.cli import main
from ptcot_opt.kinematics import velocity_from_heading, velocity_from_track

GOOD = """
name = "crossing"
horizon = 300

[[aircraft]]
name = "UAV"
position = [-10000, 10000]
velocity = [100, 0]
radius = 1000

[[aircraft]]
name = "target"
position = [0, 20000]
speed = 100
heading_deg = -90
radius = 1000

[limits]
v_min = 50
v_max = 200
turn_rate_max_deg = 3
"""


def test_heading_conventions() -> None:
    assert heading_to_track(0.0) == 90.0  # east
    assert heading_to_track(-90.0) == 180.0  # south
    assert track_to_heading(0.0) == 90.0  # north
    assert track_to_heading(270.0) == 180.0  # west
    for h in (-179.0, -90.0, 0.0, 33.3, 90.0, 180.0):
        assert track_to_heading(heading_to_track(h)) == pytest.approx(h)
    vx, vy = velocity_from_heading(100, -90)
    assert (vx, vy) == pytest.approx((0.0, -100.0))
    assert velocity_from_track(100, 180) == pytest.approx((0.0, -100.0))
    ac = Aircraft.from_track((0, 0), 100, 90, 10)
    assert ac.velocity == pytest.approx((100.0, 0.0))
    assert ac.heading_deg == pytest.approx(0.0) and ac.track_deg == pytest.approx(90.0)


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


def test_cli_detect_suite(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["detect", "--suite", "thesis"]) == 0
    out = capsys.readouterr().out
    assert "Table 5.1" in out and "85.86" in out and "114.14" in out
    assert "120.00 - 35.78i" in out  # Table 3.3 case 3
    assert "91.34" in out  # Table 3.4


def test_cli_detect_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "s.toml"
    f.write_text(GOOD)
    assert main(["detect", str(f), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data[0]["encounter"] == "crossing" and data[0]["conflict"] is True
    assert data[0]["intervals"][0] == pytest.approx([85.857864, 114.142136])


def test_cli_detect_bad_file_exit_2(tmp_path: Path) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(GOOD.replace("radius = 1000\n", "radius = -1\n", 1))
    proc = subprocess.run(
        [sys.executable, "-m", "ptcot_opt", "detect", str(f)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert "aircraft[0].radius" in proc.stderr
    assert "Traceback" not in proc.stderr
    proc = subprocess.run(
        [sys.executable, "-m", "ptcot_opt", "detect", "--suite", "nope"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2 and "suite" in proc.stderr
