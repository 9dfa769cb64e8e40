"""``ptcot simulate``: its files, and the command-line contract (0 whatever the LoS count, 2 on
bad input with one line naming the option, 1 on an internal failure)."""

from __future__ import annotations

import csv
import itertools
import json

import pytest

from cli_helpers import expect_exit_2
from ptcot_opt.cli import main

SIM_TOML = """
[[aircraft]]
name = "east"
position = [-20000.0, 0.0]
speed = 100.0
radius = 1000.0
goal = [20000.0, 0.0]

[[aircraft]]
name = "north"
position = [0.0, -20000.0]
speed = 100.0
radius = 1000.0
goal = [0.0, 20000.0]
"""


@pytest.fixture
def here(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "two.toml").write_text(SIM_TOML)
    (tmp_path / "afile").write_text("x")
    return tmp_path


def test_a_run_with_losses_exits_0_and_writes_the_files(here, capsys):
    rc = main(["simulate", "--scenario", "super-3", "--method", "none", "--cd-dt", "5",
               "--out", "res", "-q"])  # fmt: skip
    out = capsys.readouterr().out
    assert rc == 0
    names = {p.name for p in (here / "res").iterdir()}
    assert {"summary.json", "tracks.json", "events.csv", "traffic.png", "separation.png"} <= names
    s = json.loads((here / "res" / "summary.json").read_text())
    assert s["los"] == 3 and s["method"] == "none" and s["dep"] is None
    assert "3 LoS" in out
    assert s["settings"]["warm_replan"] is True and s["settings"]["resofach"] is None
    assert s["settings"]["replan_dt"] == 0.0


def test_a_file_scenario_with_a_method_and_options_gets_dep(here, capsys):
    rc = main(["simulate", "--scenario", "two.toml", "--method",
               "thesis-position:time_limit=5", "--cooperation", "priority", "--duration", "500",
               "--cold-replan", "--out", "res", "-q", "--no-figures"])  # fmt: skip
    assert rc == 0, capsys.readouterr().err
    s = json.loads((here / "res" / "summary.json").read_text())
    assert s["method"] == "thesis-position:time_limit=5"
    assert s["los"] == 0 and s["conflicts"] == 1 and s["baseline_conflicts"] == 1
    assert s["dep"] == 0.0 and s["ipr"] == 1.0
    assert s["options"] == {"time_limit": 5} and s["settings"]["cooperation"] == "priority"
    assert s["settings"]["warm_replan"] is False
    assert not (here / "res" / "traffic.png").exists()
    # tracks.json: one entry per aircraft in scenario order, contiguous segments from t = 0
    doc = json.loads((here / "res" / "tracks.json").read_text())
    assert [e["name"] for e in doc["aircraft"]] == ["east", "north"]
    for e in doc["aircraft"]:
        seg = e["segments"]
        assert seg[0][0] == 0.0 and all(len(r) == 8 for r in seg)
        assert all(a[1] == b[0] for a, b in itertools.pairwise(seg))
    assert len(doc["aircraft"][1]["segments"]) > 1  # north (index 1) manoeuvred
    # events.csv: the conflict, north's replan (with its status) and resume, both arrivals
    with (here / "res" / "events.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    kinds = [r["event"] for r in rows]
    assert kinds.count("conflict") == 1 and kinds.count("arrival") == 2
    assert kinds.count("resume") == 1 and "los" not in kinds
    (replan,) = [r for r in rows if r["event"] == "replan"]
    assert replan["aircraft"] == "north" and replan["other"] == "east"
    assert replan["status"] == "feasible"
    assert float(replan["t"]) >= float(rows[kinds.index("conflict")]["t"])


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--scenario", "super-3", "--method", "none", "--cd-dt", "0"], "--cd-dt"),
        (["--scenario", "super-3", "--method", "none", "--resofach", "0.95"], "--resofach"),
        (["--scenario", "super-3", "--method", "none", "--resofach", "nan"], "--resofach"),
        (["--scenario", "super-3", "--method", "none", "--replan-dt", "-1"], "--replan-dt"),
        (["--scenario", "super-3", "--method", "none", "--replan-dt", "inf"], "--replan-dt"),
        (["--scenario", "super-3", "--method", "none", "--lookahead", "nan"], "--lookahead"),
        (["--scenario", "super-3", "--method", "none", "--duration", "-1"], "--duration"),
        (["--scenario", "super-3", "--method", "none", "--duration", "0.5"], "--duration"),
        (["--scenario", "super-3", "--method", "none", "--n", "4"], "--n"),
        (["--scenario", "flows", "--method", "none", "--n", "1"], "--n"),
        (["--scenario", "random-airspace", "--method", "none", "--density", "-5"], "--density"),
        (["--scenario", "flows", "--method", "none", "--density", "5"], "--density"),
        (["--scenario", "random-airspace", "--method", "none", "--seed", "-1"], "--seed"),
        (["--scenario", "super-3", "--method", "nope"], "nope"),
        (["--scenario", "super-3", "--method", "thesis:bogus=1"], "bogus"),
        (["--scenario", "super-1", "--method", "none"], "super-N"),
        (["--scenario", "nowhere", "--method", "none"], "unknown scenario"),
        (["--scenario", "missing.toml", "--method", "none"], "cannot read"),
        (["--scenario", "super-3", "--method", "none", "--predict", "x"], "--predict"),
        (["--scenario", "super-3", "--method", "none", "--cooperation", "x"], "--cooperation"),
    ],
)
def test_bad_input_exits_2_naming_the_option(here, capsys, argv, needle):
    expect_exit_2(capsys, ["simulate", *argv, "--out", "res", "-q"], needle)


def test_out_must_be_a_directory(here, capsys):
    expect_exit_2(capsys, ["simulate", "--scenario", "super-3", "--method", "none", "--out",
                       "afile"], "--out")  # fmt: skip
    expect_exit_2(capsys, ["simulate", "--scenario", "super-3", "--method", "none"], "--out")


def test_a_bad_scenario_file_exits_2_naming_the_field(here, capsys):
    (here / "bad.toml").write_text(SIM_TOML.replace("goal = [20000.0, 0.0]\n", ""))
    expect_exit_2(capsys, ["simulate", "--scenario", "bad.toml", "--method", "none", "--out", "r"],
              "aircraft[0].goal")  # fmt: skip


def test_an_internal_failure_exits_1(here, capsys, monkeypatch):
    import ptcot_opt.sim as sim

    def boom(*a, **k):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(sim, "simulate", boom)
    monkeypatch.delenv("PTCOT_DEBUG", raising=False)
    rc = main(["simulate", "--scenario", "super-3", "--method", "none", "--out", "r", "-q"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1 and len(err) == 1 and "internal error: ZeroDivisionError: a bug" in err[0]


@pytest.mark.slow
def test_animate_writes_a_gif(here, capsys):
    rc = main(["simulate", "--scenario", "super-3", "--method", "none", "--cd-dt", "5",
               "--out", "res", "-q", "--animate", "--no-figures"])  # fmt: skip
    assert rc == 0 and (here / "res" / "traffic.gif").stat().st_size > 1000
