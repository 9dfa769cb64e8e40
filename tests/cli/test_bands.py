"""``ptcot bands``: the known answer from a file, JSON and figures, every time step of a .daa
file, and the CLI contract (bad input exits 2 with one line naming the option)."""

from __future__ import annotations

import json

import pytest

from bands_reference import INTRUDER, OWN
from cli_helpers import expect_exit_2
from ptcot_opt import Encounter
from ptcot_opt.cli import main
from ptcot_opt.io.daa import dump_daa
from ptcot_opt.scenarios import dump_toml

ENC = Encounter(OWN, INTRUDER, 300, name="daidalus")


@pytest.fixture
def files(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "d.toml").write_text(dump_toml(ENC))
    dump_daa(ENC, path=tmp_path / "one.daa")
    dump_daa(ENC, path=tmp_path / "steps.daa", steps=5, dt=10.0)
    (tmp_path / "sub").mkdir()
    return tmp_path


def test_known_answer_from_a_toml_file(files, capsys):
    assert main(["bands", "d.toml"]) == 0
    out = capsys.readouterr().out
    assert "conflict (73.7398, 106.2602)  intruder" in out
    assert "conflict (75.0000, 133.3333)  intruder" in out
    assert "resolution: right 106.2602, left 73.7398" in out


def test_json_is_plain_and_exact(files, capsys):
    assert main(["bands", "d.toml", "--json", "--kind", "speed"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert len(rec) == 1 and "track" not in rec[0]
    ((lo, hi),) = rec[0]["speed"]["conflict"]
    assert lo == pytest.approx(75.0) and hi == pytest.approx(400.0 / 3.0)
    assert rec[0]["speed"]["resolution"] == {
        "up": pytest.approx(400 / 3),
        "down": pytest.approx(75),
    }


def test_daa_file_gives_every_time_step_and_a_timeline(files, capsys):
    assert main(["bands", "steps.daa", "--radius", "1000", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert [r["time"] for r in rec] == [0.0, 10.0, 20.0, 30.0, 40.0]
    first = rec[0]["track"]["conflict"][0]
    assert first == [pytest.approx(73.7397953), pytest.approx(106.2602047)]
    assert main(["bands", "steps.daa", "--radius", "1000", "--plot", "timeline.png"]) == 0
    assert (files / "timeline.png").stat().st_size > 10_000
    capsys.readouterr()
    assert main(["bands", "steps.daa", "--radius", "1000", "--t", "20", "--json"]) == 0
    assert [r["time"] for r in json.loads(capsys.readouterr().out)] == [20.0]


def test_one_situation_gives_the_compass_rose(files, capsys):
    assert main(["bands", "d.toml", "--kinematic", "--plot", "rose.png"]) == 0
    assert "figure: rose.png" in capsys.readouterr().out
    assert (files / "rose.png").stat().st_size > 10_000
    assert main(["bands", "one.daa", "--radius", "1000", "--kind", "track", "--plot", "r.svg"]) == 0
    assert (files / "r.svg").exists()


@pytest.mark.parametrize(
    ("argv", "needles"),
    [
        (["bands", "one.daa"], ["--radius"]),
        (["bands", "missing.toml"], ["missing.toml", "cannot read"]),
        (["bands", "sub"], ["sub", "directory"]),
        (["bands", "notes.txt"], ["notes.txt", "not a .toml or .daa"]),
        (["bands", "d.toml", "--t", "-1"], ["--t"]),
        (["bands", "d.toml", "--t", "nan"], ["--t"]),
        (["bands", "d.toml", "--lookahead", "0"], ["--lookahead"]),
        (["bands", "steps.daa", "--radius", "1000", "--t", "15"], ["--t", "no time step"]),
        (["bands", "one.daa", "--radius", "-5"], ["--radius"]),
        (["bands", "d.toml", "--plot", "out.txt"], ["--plot"]),
        (["bands", "d.toml", "--plot", "nowhere/out.png"], ["--plot", "does not exist"]),
        (["bands", "d.toml", "--kind", "heading"], ["--kind"]),
    ],
)
def test_bad_input_exits_2_with_one_line(files, capsys, argv, needles):
    (files / "notes.txt").write_text("hello")
    expect_exit_2(capsys, argv, *needles)
