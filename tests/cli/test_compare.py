"""ptcot compare and ptcot plot end to end (subprocesses), and their bad arguments."""

from __future__ import annotations

import csv
import json
import subprocess

import pytest

from cli_helpers import run_ptcot
from ptcot_opt import available_methods, scenarios
from ptcot_opt.cli import main
from ptcot_opt.cli.compare import parse_method_option
from ptcot_opt.scenarios import dump_toml

KEYS = ("encounter", "method", "status", "safe", "min_separation", "max_cross_track", "delay",
        "extra_path_length", "peak_speed_change", "control_effort")  # fmt: skip
METHODS = [m for m in ("thesis-position", "qp-speed") if m in available_methods()]


def _ptcot(*args: str, cwd=None) -> subprocess.CompletedProcess[str]:
    return run_ptcot(*args, cwd=cwd, env={"MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin"})


@pytest.fixture(scope="module")
def suite_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("suite")
    for table, case in (("5.1", 1), ("5.5", 3)):
        enc = scenarios.thesis(table, case)
        (d / f"{enc.name}.toml").write_text(dump_toml(enc))
    return d


@pytest.fixture(scope="module")
def compared(suite_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("out") / "results"
    proc = _ptcot("compare", "--suite", str(suite_dir), "--methods", *METHODS, "--out", str(out))
    return proc, out


def test_compare_end_to_end(compared):
    proc, out = compared
    assert proc.returncode == 0, proc.stderr
    # a table per case with the methods side by side, then the summary
    for name in ("T5.1-c1", "T5.5-c3"):
        assert f"{name}: nominal min separation" in proc.stdout
    header = next(line for line in proc.stdout.splitlines() if line.lstrip().startswith(METHODS[0]))
    assert all(m in header for m in METHODS)
    assert "false_safe (must be 0)" in proc.stdout
    records = json.loads((out / "results.json").read_text())
    assert len(records) == 2 * len(METHODS)
    for r in records:
        for key in KEYS:
            assert key in r
    with (out / "results.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["method"] for r in rows] == [r["method"] for r in records]
    plans = json.loads((out / "plans.json").read_text())
    assert plans["format"] == "ptcot-plans/1" and len(plans["plans"]) == len(records)
    assert (out / "table.txt").read_text().startswith("T5.1-c1")
    for name in ("T5.1-c1", "T5.5-c3"):
        for kind in ("separation", "plane"):
            png = out / f"{name}_{kind}.png"
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "deviation_ratio.png").stat().st_size > 10_000


def test_plot_redraws_from_saved_results(compared, tmp_path):
    _, out = compared
    proc = _ptcot(
        "plot", str(out), "--out", str(tmp_path), "--case", "T5.1-c1", "--table", "--combined"
    )
    assert proc.returncode == 0, proc.stderr
    assert "T5.1-c1" in proc.stdout
    assert sorted(p.name for p in tmp_path.glob("*.png")) == [
        "T5.1-c1.png",
        "T5.1-c1_plane.png",
        "T5.1-c1_separation.png",
        "deviation_ratio.png",
    ]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["compare", "--suite", "no-such-suite"], "unknown suite"),
        (["compare", "--suite", "thesis", "--methods", "no-such-method"], "unknown or unavailable"),
        (["compare", "--suite", "/no/such/file.toml"], "/no/such/file.toml: cannot read"),
        (["compare", "--option", "thesis-position:bogus=1"], "bogus: unknown option"),
        (["compare", "--option", "nocolon"], "METHOD:KEY=VALUE"),
        (["compare", "--sample-dt", "0"], "sample-dt"),
        (["plot", "/no/such/dir"], "not a directory"),
    ],
)
def test_bad_arguments_exit_2(args, message, capsys):
    assert main(args) == 2
    assert message in capsys.readouterr().err


def test_bad_arguments_through_the_command(tmp_path):
    proc = _ptcot("compare", "--suite", "bogus")
    assert proc.returncode == 2 and "unknown suite" in proc.stderr
    assert "Traceback" not in proc.stderr
    proc = _ptcot("plot", str(tmp_path))
    assert proc.returncode == 2 and "missing" in proc.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("horizon = 300\n")
    proc = _ptcot("compare", "--suite", str(bad))
    assert proc.returncode == 2 and "aircraft" in proc.stderr


def test_plot_unknown_case(compared, capsys):
    _, out = compared
    assert main(["plot", str(out), "--case", "nope"]) == 2
    assert "known: T5.1-c1, T5.5-c3" in capsys.readouterr().err


def test_parse_method_option():
    assert parse_method_option("thesis-position-smooth:repair=true") == (
        "thesis-position-smooth",
        "repair",
        True,
    )
    assert parse_method_option("qp-speed:dt=0.5") == ("qp-speed", "dt", 0.5)
