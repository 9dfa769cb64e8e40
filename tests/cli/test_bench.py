"""``ptcot bench``: the sim, random, .daa and speed suites from the command line, and bad input
exits 2 naming the flag."""

from __future__ import annotations

import json

import pytest

from cli_helpers import expect_exit_2
from ptcot_opt import scenarios
from ptcot_opt.cli import main


def test_bench_sim_cli(tmp_path, capsys):
    rc = main(["bench", "--suite", "sim", "--methods", "thesis-position", "--n", "6",
               "--densities", "400", "--seeds", "0", "--duration", "120", "--cd-dt", "4",
               "--out", str(tmp_path / "sw")])  # fmt: skip
    out = capsys.readouterr().out
    assert rc == 0 and "thesis-position" in out and "2 runs" in out


def test_bench_sim_records_how_the_loop_replans(tmp_path, capsys):
    """``--resofach``, ``--cold-replan`` and ``--replan-dt`` reach every run and its recorded
    configuration; a run saved before a configuration field existed is reused (it had the
    field's default)."""
    out = tmp_path / "sw"
    rc = main(["bench", "--suite", "sim", "--methods", "thesis-position", "--n", "6",
               "--densities", "400", "--seeds", "0", "--duration", "60", "--cd-dt", "4",
               "--resofach", "1.1", "--cold-replan", "--replan-dt", "5",
               "--out", str(out)])  # fmt: skip
    capsys.readouterr()
    (path,) = (out / "runs").glob("thesis-position*.json")
    rec = json.loads(path.read_text())
    assert rc == 0 and rec["config"]["resofach"] == 1.1 and rec["config"]["warm_replan"] is False
    assert rec["config"]["replan_dt"] == 5.0
    # older records, without the field: reused by a run with its default, refused otherwise
    for p in (out / "runs").glob("*.json"):
        old = json.loads(p.read_text())
        del old["config"]["replan_dt"]
        p.write_text(json.dumps(old))
    again = ["bench", "--suite", "sim", "--methods", "thesis-position", "--n", "6",
             "--densities", "400", "--seeds", "0", "--duration", "60", "--cd-dt", "4",
             "--resofach", "1.1", "--cold-replan", "--out", str(out)]  # fmt: skip
    assert main(again) == 0 and "0 run now" in capsys.readouterr().out
    assert main([*again, "--replan-dt", "5"]) == 2
    assert "another configuration" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        ([], "--out"),
        (["--densities", "0", "--out", "x"], "--densities"),
        (["--seeds", "-1", "--out", "x"], "--seeds"),
        (["--duration", "nan", "--out", "x"], "--duration"),
        (["--methods", "nope", "--out", "x"], "nope"),
        (["--resofach", "0.9", "--out", "x"], "--resofach"),
        (["--replan-dt", "-2", "--out", "x"], "--replan-dt"),
    ],
)
def test_bench_sim_bad_input_exits_2(tmp_path, capsys, monkeypatch, extra, needle):
    monkeypatch.chdir(tmp_path)
    rc = main(["bench", "--suite", "sim", *extra])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and needle in err[0]


def test_cli(tmp_path, capsys):
    out = tmp_path / "bench"
    rc = main(
        ["bench", "--suite", "random", "--n", "2", "--seed", "3", "--methods",
         "thesis-position", "--out", str(out)]
    )  # fmt: skip
    assert rc == 0
    text = capsys.readouterr().out
    assert "thesis-position" in text and "false_safe" in text
    doc = json.loads((out / "summary.json").read_text())
    assert doc["meta"]["suite"] == "random" and doc["meta"]["seed"] == 3
    assert doc["methods"]["thesis-position"]["n"] == 2
    # a .daa suite needs a radius: bad input exits 2
    daa = tmp_path / "one.daa"
    scenarios.dump_daa(scenarios.thesis("5.1", 1), path=daa)
    assert main(["bench", "--suite", str(daa), "--methods", "thesis-position"]) == 2
    assert "radius" in capsys.readouterr().err
    rc = main(["bench", "--suite", str(daa), "--radius", "1000", "--methods", "thesis-position"])
    assert rc == 0


def test_the_cli_writes_the_summary(tmp_path, capsys) -> None:
    out = tmp_path / "speed"
    rc = main(["bench", "--suite", "speed", "--n", "1", "--n5", "1", "--methods",
               "thesis-position", "--out", str(out)])  # fmt: skip
    assert rc == 0
    doc = json.loads((out / "summary.json").read_text())
    assert doc["benchmark"] == "speed" and doc["n1"] == 1 and doc["n5"] == 1
    assert "ratio" in capsys.readouterr().out


def test_the_cli_refuses_unknown_methods_and_bad_sizes(capsys) -> None:
    expect_exit_2(capsys, ["bench", "--suite", "speed", "--methods", "nope"], "--methods", "nope")
    expect_exit_2(capsys, ["bench", "--suite", "speed", "--n5", "0"], "--n5")
