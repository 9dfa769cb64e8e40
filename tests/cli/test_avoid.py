"""ptcot avoid: tables, JSON, figures and exit statuses."""

from __future__ import annotations

import json

import pytest

from cli_helpers import run_ptcot
from ptcot_opt import scenarios
from ptcot_opt.cli import main
from ptcot_opt.cli.avoid import parse_option
from ptcot_opt.scenarios import dump_toml


@pytest.fixture
def case1_toml(tmp_path):
    path = tmp_path / "case1.toml"
    path.write_text(dump_toml(scenarios.thesis("5.1", 1)))
    return path


def test_suite_table_reproduces_table_5_3(capsys):
    rc = main(["avoid", "--suite", "thesis", "--method", "thesis-position", "-o", "step=0.01"])
    out = capsys.readouterr().out
    assert rc == 0
    lines = {line.split("  ")[0].strip(): line for line in out.splitlines()}
    for label, values in {
        "t1 (s)": ["63.04", "68.58", "49.61", "54.91", "82.59"],
        "t3 (s)": ["113.37", "111.36", "129.52", "133.57", "117.75"],
        "t4 (s)": ["150.33", "142.78", "179.91", "183.17", "139.92"],
    }.items():
        assert lines[label].split()[2:7] == values
    assert "(2.87,10.00)" in lines["U'4 (km)"]
    assert lines["status"].split()[1:] == ["feasible"] * 10
    assert "turn_rate_max (instant.) x4" in lines["bounds exceeded"]
    assert "T5.1-c1: turn left 45° at t1=63.0400 s" in out


def test_scenario_file_json_and_plot(case1_toml, tmp_path, capsys):
    png = tmp_path / "out.png"
    rc = main(["avoid", str(case1_toml), "--method", "thesis-position", "--json",
               "--plot", str(png)])  # fmt: skip
    assert rc == 0
    rec = json.loads(capsys.readouterr().out)
    assert len(rec) == 1 and rec[0]["status"] == "feasible" and rec[0]["safe"] is True
    assert rec[0]["manoeuvre"]["t1"] == pytest.approx(63.0448)
    assert rec[0]["certificate"]["ok"] is True
    assert png.read_bytes().startswith(b"\x89PNG") and png.stat().st_size > 20_000


def test_suite_plot_writes_one_file_per_encounter(tmp_path, capsys):
    suite = tmp_path / "suite"
    suite.mkdir()
    for c in (1, 5):
        (suite / f"c{c}.toml").write_text(dump_toml(scenarios.thesis("5.1", c)))
    png = tmp_path / "fig.png"
    argv = ["avoid", "--suite", str(suite), "-m", "thesis-position", "--plot", str(png)]
    assert main(argv) == 0
    files = sorted(p.name for p in tmp_path.glob("fig_*.png"))
    assert files == ["fig_T5.1-c1.png", "fig_T5.1-c5.png"]


def test_smooth_unrepaired_is_unsafe_exit_1(case1_toml, capsys):
    assert main(["avoid", str(case1_toml), "-m", "thesis-position-smooth"]) == 1
    out = capsys.readouterr().out
    assert "uncertified" in out and "loses separation" in out
    assert main(["avoid", str(case1_toml), "-m", "thesis-position-smooth",
                 "-o", "repair=true"]) == 0  # fmt: skip
    assert "lateral factor" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["avoid", "missing.toml", "-m", "thesis-position"], "cannot read"),
        (["avoid", "--suite", "thesis", "-m", "no-such-method"], "unknown or unavailable"),
        (["avoid", "--suite", "thesis", "-m", "thesis-position", "-o", "bogus=1"], "bogus"),
        (["avoid", "--suite", "thesis", "-m", "thesis-position", "-o", "side"], "KEY=VALUE"),
        (["avoid", "--suite", "thesis", "-m", "thesis-position", "-o", "side=up"], "side"),
        (["avoid", "-m", "thesis-position"], "scenario"),
        (["avoid", "--suite", "thesis", "--plot", "x.svg", "-m", "thesis-position"], "png"),
    ],
)
def test_bad_input_exits_2(argv, needle, capsys):
    assert main(argv) == 2
    assert needle in capsys.readouterr().err


def test_bad_limits_exit_2(tmp_path, capsys):
    text = dump_toml(scenarios.thesis("5.1", 1)).replace("v_min = 50.0", "v_min = -5.0")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["avoid", str(path), "-m", "thesis-position"]) == 2
    assert "v_min" in capsys.readouterr().err


def test_parse_option():
    assert parse_option("step=0.01") == ("step", 0.01)
    assert parse_option("delta_theta_deg=30") == ("delta_theta_deg", 30.0)
    assert parse_option("repair=True") == ("repair", True)
    assert parse_option("side=left") == ("side", "left")
    # an optional option's "off" (None), e.g. the NLPs' prune_ratio and sample_margin
    assert parse_option("prune_ratio=none") == ("prune_ratio", None)
    assert parse_option("sample_margin=NULL") == ("sample_margin", None)


def test_subprocess_exit_status(case1_toml):
    ok = run_ptcot("avoid", str(case1_toml), "-m", "thesis-position")
    assert ok.returncode == 0 and "63.04" in ok.stdout
    bad = run_ptcot("avoid", str(case1_toml), "-m", "nope")
    assert bad.returncode == 2 and "nope" in bad.stderr
