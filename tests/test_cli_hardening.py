"""Issue 29: bad input exits 2 with one line that names the flag as typed, before any work;
sizes beyond the documented ceilings are refused the same way; memory stays bounded."""

from __future__ import annotations

import pytest

from cli_helpers import expect_exit_2
from ptcot_opt.comparison import campaign

LONG = "a" * 300  # longer than any file system's file name


# --------------------------------------------------------------------------- 4. the flag named
@pytest.mark.parametrize(
    "argv",
    [
        ["compare", "--suite", "thesis", "--methods", "thesis-position", "--out", "/proc/ptcot-x"],
        ["compare", "--suite", "thesis", "--methods", "thesis-position", "--out", f"/tmp/{LONG}"],
        ["bench", "--suite", "random", "--n", "1", "--methods", "thesis", "--out", "/proc/p/x"],
        [
            "simulate",
            "--scenario",
            "super-4",
            "--method",
            "none",
            "--duration",
            "5",
            "--out",
            "/proc/ptcot-x",
        ],
    ],
)
def test_an_unusable_out_is_named_before_any_work(capsys, argv: list[str]) -> None:
    line = expect_exit_2(capsys, argv, "--out", "cannot write into")
    assert "out:" not in line.replace("--out:", "")


@pytest.mark.parametrize("path", ["/proc/x.png", f"/tmp/{LONG}.png"])
def test_an_unusable_plot_is_named_before_any_work(capsys, path: str) -> None:
    expect_exit_2(capsys, ["avoid", "--suite", "thesis", "-m", "thesis-position", "--plot", path],
                  "--plot")  # fmt: skip


def test_an_option_for_a_method_not_run_is_refused(capsys) -> None:
    argv = ["compare", "--suite", "thesis", "--methods", "thesis", "--option",
            "nlp-path:time_limit=-3"]  # fmt: skip
    expect_exit_2(capsys, argv, "--option", "nlp-path:time_limit=-3", "thesis")


@pytest.mark.parametrize(
    ("argv", "needles"),
    [
        (["compare", "--suite", "thesis", "--methods", "nope"], ("--methods", "nope")),
        (
            [
                "compare",
                "--suite",
                "thesis",
                "--methods",
                "thesis",
                "--option",
                "thesis:time_limit=-3",
            ],
            ("--option thesis:time_limit=-3", "> 0", "-3"),
        ),
        (
            ["bench", "--suite", "random", "--n", "1", "--methods", "nlp-path:time_limit=-3"],
            ("--methods", "time_limit", "-3"),
        ),
        (
            ["bench", "--suite", "sim", "--methods", "none", "nope", "--out", "/tmp/ptcot-sim-x"],
            ("--methods", "nope"),
        ),
    ],
)
def test_methods_and_options_name_their_flag(capsys, argv, needles) -> None:
    expect_exit_2(capsys, argv, *needles)


def test_an_unreachable_scheduler_is_one_line(capsys, monkeypatch) -> None:
    pytest.importorskip("dask.distributed")
    monkeypatch.setattr(campaign, "_CONNECT_TIMEOUT", 1)
    argv = ["bench", "--suite", "random", "--n", "1", "--methods", "thesis", "--scheduler",
            "tcp://127.0.0.1:1"]  # fmt: skip
    expect_exit_2(capsys, argv, "--scheduler", "tcp://127.0.0.1:1")
