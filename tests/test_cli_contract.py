"""The command-line contract: bad input exits 2 with one line naming the field or option and no
traceback; an internal failure exits 1 with one line. One regression case per bug found."""

from __future__ import annotations

import json

import pytest

from cli_helpers import expect_exit_2, run_ptcot
from ptcot_opt import scenarios
from ptcot_opt.cli import main
from ptcot_opt.io.daa import dump_daa
from ptcot_opt.scenarios import dump_toml

GOOD = dump_toml(scenarios.thesis("5.1", 1))


@pytest.fixture
def files(tmp_path, monkeypatch):
    """A working directory with a good scenario, a good .daa file and some bad files."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "good.toml").write_text(GOOD)
    dump_daa(scenarios.thesis("5.1", 1), path=tmp_path / "good.daa")
    (tmp_path / "binary.toml").write_bytes(b"\xff\xfe\x00 horizon = 300")
    (tmp_path / "latin1.toml").write_bytes(GOOD.replace("UAV", "UAVé").encode("latin-1"))
    (tmp_path / "binary.daa").write_bytes(b"\xff\xfe NAME sx sy vx vy")
    (tmp_path / "dir.toml").mkdir()
    (tmp_path / "empty").mkdir()
    (tmp_path / "notes.txt").write_text("hello")
    return tmp_path


def _toml(path, old: str, new: str) -> str:
    assert old in GOOD
    path.write_text(GOOD.replace(old, new, 1))
    return str(path)


# --------------------------------------------------------------------------- files
@pytest.mark.parametrize(
    ("argv", "needles"),
    [
        (["detect", "binary.toml"], ["binary.toml", "not a UTF-8 text file"]),
        (["avoid", "latin1.toml", "-m", "thesis-position"], ["latin1.toml", "UTF-8"]),
        (["compare", "--suite", "binary.toml"], ["binary.toml", "UTF-8"]),
        (["detect", "binary.daa", "--radius", "500"], ["binary.daa", "UTF-8"]),
        (["detect", "dir.toml"], ["dir.toml", "directory"]),
        (["detect", "empty"], ["empty", "no *.toml or *.daa"]),
        (["detect", "missing.daa"], ["missing.daa", "cannot read"]),
        (["detect", "notes.txt"], ["notes.txt", "not a .toml or .daa file"]),
        (["compare", "--suite", ""], ["--suite"]),
    ],
)
def test_unreadable_files_exit_2(files, capsys, argv, needles):
    expect_exit_2(capsys, argv, *needles)


def test_a_byte_order_mark_is_accepted(files, capsys):
    (files / "bom.toml").write_text("\ufeff" + GOOD, encoding="utf-8")
    assert main(["detect", "bom.toml"]) == 0


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("horizon = 300.0", 'horizon = "300"', "horizon: expected a number, got '300'"),
        ("radius = 1000.0", 'radius = "5"', "aircraft[0].radius: expected a number, got '5'"),
        ("v_min = 50.0", 'v_min = "50"', "limits.v_min: expected a number"),
        ("turn_rate_max = 0.05235987755982989", 'turn_rate_max_deg = "3"',
         "limits.turn_rate_max_deg: expected a number"),
        ("position = [-10000.0, 10000.0]", 'position = ["1", "2"]', "aircraft[0].position"),
        ("position = [-10000.0, 10000.0]", "position = [true, false]", "aircraft[0].position"),
        ('name = "UAV"', "name = 5", "aircraft[0].name: expected a string"),
        ('name = "T5.1-c1"', "name = [1]", "name: expected a string"),
        ("max_heading_change_deg = 90.0", "max_heading_change_deg = 400",
         "limits.max_heading_change_deg: must be <= 180, got 400"),
        ("position = [-10000.0, 10000.0]", "position = [-1e300, 1e300]",
         "aircraft[0].position: magnitude must be at most"),
        ("velocity = [100.0, 0.0]", "velocity = [1e300, 0.0]", "aircraft[0].velocity"),
        ("acceleration = [0.0, 0.0]", "acceleration = [1e300, 0.0]", "aircraft[0].acceleration"),
        ("radius = 1000.0", "radius = 1e300", "aircraft[0].radius: must be at most"),
        ("v_max = 200.0", "v_max = 1e300", "limits.v_max: must be at most"),
        ("horizon = 300.0", "horizon = 1e300", "horizon: must be at most"),
    ],
)  # fmt: skip
def test_malformed_scenario_fields_exit_2(files, capsys, old, new, field):
    path = _toml(files / "bad.toml", old, new)
    expect_exit_2(capsys, ["detect", path], field)


def test_max_heading_change_message_names_the_degrees_field(files, capsys):
    path = _toml(
        files / "bad.toml", "max_heading_change_deg = 90.0", "max_heading_change_deg = 400"
    )
    line = expect_exit_2(capsys, ["avoid", path, "-m", "thesis-position"], "max_heading_change_deg")
    assert "rad" not in line


# --------------------------------------------------------------------------- .daa and --radius
def test_daa_files_take_radius_in_detect_and_avoid(files, capsys):
    expect_exit_2(capsys, ["detect", "good.daa"], "radius", "--radius")
    expect_exit_2(capsys, ["avoid", "good.daa", "-m", "thesis-position"], "--radius")
    assert main(["detect", "good.daa", "--radius", "1000", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec[0]["conflict"] is True
    assert main(["avoid", "good.daa", "--radius", "1000", "-m", "thesis-position"]) == 0
    assert "feasible" in capsys.readouterr().out
    assert main(["compare", "--suite", "good.daa", "--radius", "1000", "--methods",
                 "thesis-position", "-q", "--no-figures"]) == 0  # fmt: skip


@pytest.mark.parametrize("value", ["-5", "0", "nan", "inf", "1e300"])
def test_bad_radius_exits_2(files, capsys, value):
    expect_exit_2(capsys, ["detect", "good.daa", "--radius", value], "--radius")


def test_geodetic_traffic_far_away_exits_2(files, capsys):
    (files / "far.daa").write_text(
        "NAME lat lon alt trk gs vs time\n[none] [deg] [deg] [ft] [deg] [knot] [fpm] [s]\n"
        "Own, 0, 0, 0, 90, 100, 0, 0\nFar, 0, 180, 0, 0, 100, 0, 0\n"
    )
    expect_exit_2(
        capsys, ["detect", "far.daa", "--radius", "500"], "far.daa:4", "km from the ownship"
    )


# --------------------------------------------------------------------------- options
@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["bench", "--suite", "detect", "--n", "-3"], "--n: expected an integer 2..20000, got -3"),
        (["bench", "--suite", "detect", "--n", "0"], "--n: expected an integer 2..20000, got 0"),
        (["bench", "--suite", "detect", "--repeat", "0"], "--repeat"),
        (["bench", "--suite", "random", "--n", "0"], "--n: expected an integer 1..100000"),
        (["bench", "--suite", "random", "--seed", "-1"], "--seed"),
        (["bench", "--suite", "random", "--n", "1", "--workers", "0"], "--workers"),
        (["bench", "--suite", "random", "--n", "1", "--methods", "nope"], "nope"),
        (["bench", "--suite", "thesis", "--out", "good.toml"], "--out"),
        (["bench", "--suite", "good.daa", "--radius", "nan"], "--radius"),
        (["compare", "--sample-dt", "nan"], "--sample-dt"),
        (["compare", "--sample-dt", "inf"], "--sample-dt"),
        (["compare", "--sample-dt", "-1"], "--sample-dt"),
        (["compare", "--sample-dt", "1e-9", "--methods", "thesis-position"], "--sample-dt"),
        (["compare", "--out", "good.toml"], "--out"),
        (["compare", "--out", "good.toml/sub"], "--out"),
        (["detect", "good.toml", "--horizon", "nan"], "--horizon"),
        (["detect", "good.toml", "--horizon", "0"], "--horizon"),
        (["avoid", "good.toml", "--digits", "-1"], "--digits"),
        (["avoid", "good.toml", "--digits", "1.5"], "--digits"),
        (["avoid", "good.toml", "-m", "thesis-position", "--plot", "empty"], "--plot"),
        (["avoid", "good.toml", "-m", "thesis-position", "--plot", "no/dir/x.png"], "--plot"),
        (["avoid", "good.toml", "--no-such-option"], "--no-such-option"),
        (["plot", "empty", "--dpi", "0"], "--dpi"),
        (
            [
                "compare",
                "--suite",
                "good.toml",
                "--methods",
                "thesis-position",
                "-q",
                "--no-figures",
                "--option",
                "thesis-position:step=abc",
            ],
            "thesis-position: step: expected a number",
        ),
        (["nope"], "invalid choice"),
        ([], "COMMAND"),
    ],
)
def test_bad_options_exit_2(files, capsys, argv, needle):
    expect_exit_2(capsys, argv, needle)


def test_bench_errors_come_before_any_progress_line(files, capsys):
    line = expect_exit_2(
        capsys, ["bench", "--suite", "random", "--n", "1", "--methods", "thesis:bogus=1"], "bogus"
    )
    assert not line.startswith("...")


def test_huge_horizon_is_refused_before_planning(files, capsys):
    path = _toml(files / "long.toml", "horizon = 300.0", "horizon = 1e9")
    line = expect_exit_2(
        capsys, ["compare", "--suite", path, "--methods", "thesis-position", "-q"], "--sample-dt"
    )
    assert "1e+09 s horizon" in line and ">= 1e+03" in line


def test_help_and_version_exit_0(capsys):
    assert main(["--version"]) == 0
    assert main(["avoid", "--help"]) == 0
    assert "--radius" in capsys.readouterr().out


# --------------------------------------------------------------------------- internal failures
def test_an_internal_failure_exits_1_with_one_line(files, capsys, monkeypatch):
    from ptcot_opt.cli import detect

    def boom(args):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(detect, "run", boom)
    monkeypatch.delenv("PTCOT_DEBUG", raising=False)
    assert main(["detect", "good.toml"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "internal error: ZeroDivisionError: a bug" in err[0]
    monkeypatch.setenv("PTCOT_DEBUG", "1")
    with pytest.raises(ZeroDivisionError):
        main(["detect", "good.toml"])
    monkeypatch.delenv("PTCOT_DEBUG")

    def oom(args):
        raise MemoryError

    monkeypatch.setattr(detect, "run", oom)
    assert main(["detect", "good.toml"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "internal error: out of memory (please report" in err[0]


def test_no_traceback_through_the_real_command(files):
    proc = run_ptcot("bench", "--suite", "detect", "--n", "-3", timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip() == "ptcot bench: error: --n: expected an integer 2..20000, got -3"


# --------------------------------------------------------------------------- statuses
def test_cli_counts_locally_optimal_as_safe_and_not_found_as_not(files, capsys, relabelled):
    assert main(["avoid", "good.toml", "-m", "test-local"]) == 0
    assert "locally-optimal" in capsys.readouterr().out
    assert main(["avoid", "good.toml", "-m", "test-lost"]) == 1
    assert "not-found" in capsys.readouterr().out
    rc = main(["compare", "--suite", "good.toml", "--methods", *relabelled, "-q", "--no-figures",
               "--out", "res"])  # fmt: skip
    assert rc == 0  # not-found is honest: no false safe, so no bug
    out = capsys.readouterr().out
    rows = {ln.split()[0]: ln.split()[1:] for ln in out.splitlines() if ln.startswith("  ")}
    assert rows["locally-optimal"] == ["1", "0"] and rows["not-found"] == ["0", "1"]
    assert "100% (1)" in out and "0% (0)" in out
    summary = json.loads((files / "res" / "summary.json").read_text())["methods"]
    assert summary["test-local"]["statuses"] == {"locally-optimal": 1}
    assert summary["test-lost"]["statuses"] == {"not-found": 1}
