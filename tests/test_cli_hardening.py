"""Issue 29: bad input exits 2 with one line that names the flag as typed, before any work;
sizes beyond the documented ceilings are refused the same way; memory stays bounded."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

try:
    import resource
except ImportError:  # pragma: no cover - not POSIX
    resource = None  # type: ignore[assignment]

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


# --------------------------------------------------------------------------- 1-2. ceilings
def _limited(argv: list[str], gib: float = 4.0) -> subprocess.CompletedProcess[str]:
    """``ptcot ARGV`` in a subprocess under an address-space limit of ``gib`` GiB."""
    limit = int(gib * 2**30)

    def cap() -> None:  # pragma: no cover - runs in the child
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    exe = Path(sys.executable).with_name("ptcot")
    return subprocess.run(
        [str(exe), *argv], preexec_fn=cap, capture_output=True, text=True, timeout=300
    )


@pytest.mark.skipif(resource is None, reason="needs POSIX resource limits")
@pytest.mark.parametrize(
    ("argv", "flag", "largest"),
    [
        (
            [
                "simulate",
                "--scenario",
                "random-airspace",
                "--n",
                "1000000000",
                "--duration",
                "1",
                "--method",
                "none",
            ],
            "--n",
            "10000",
        ),
        (
            ["simulate", "--scenario", "super-100000", "--duration", "1", "--method", "none"],
            "--scenario",
            "super-10000",
        ),
        (
            [
                "simulate",
                "--scenario",
                "super-4",
                "--cd-dt",
                "1e-9",
                "--duration",
                "100",
                "--method",
                "none",
            ],
            "--cd-dt",
            "1,000,000",
        ),
        (["bench", "--suite", "detect", "--n", "1000000000000"], "--n", "20000"),
        (
            ["bench", "--suite", "random", "--n", "1000000000000", "--methods", "thesis"],
            "--n",
            "100000",
        ),
        (
            ["bench", "--suite", "sim", "--n", "100", "--cd-dt", "1e-4", "--duration", "3600"],
            "--cd-dt",
            "1,000,000",
        ),
    ],
)
def test_sizes_beyond_the_ceilings_are_refused_under_4_gib(tmp_path, argv, flag, largest) -> None:
    if argv[0] in ("simulate", "bench") and "--out" not in argv:
        argv = [*argv, "--out", str(tmp_path / "out")]
    r = _limited(argv)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr
    assert flag in lines[0] and largest in lines[0], lines[0]


def test_the_library_refuses_the_same_sizes() -> None:
    from ptcot_opt import _validation as val
    from ptcot_opt.exceptions import ScenarioError
    from ptcot_opt.sim import load_scenario, simulate
    from ptcot_opt.suites import random_multi, random_suite, super_conflict

    with pytest.raises(ScenarioError, match="n: at most 100,000"):
        random_suite(val.MAX_CASES + 1)
    with pytest.raises(ScenarioError, match="n: at most 100,000"):
        random_multi(val.MAX_CASES + 1)
    with pytest.raises(ScenarioError, match="n: at most 10,000"):
        super_conflict(val.MAX_AIRCRAFT + 1)
    with pytest.raises(ScenarioError, match="cd_dt: .* at most 1,000,000"):
        simulate(load_scenario("super-4"), "none", cd_dt=1e-9, duration=100.0)


def _polygon_file(tmp_path: Path, n: int) -> Path:
    import math

    verts = [
        [15000 + 5000 * math.cos(2 * math.pi * k / n), 2000 + 5000 * math.sin(2 * math.pi * k / n)]
        for k in range(n)
    ]
    path = tmp_path / f"poly{n}.toml"
    path.write_text(
        "horizon = 300\n\n[[aircraft]]\nposition = [0, 0]\nvelocity = [100, 0]\nradius = 1000\n"
        "\n[[aircraft]]\nposition = [10000, -10000]\nvelocity = [0, 100]\nradius = 1000\n"
        f'\n[[zone]]\ntype = "polygon"\nvertices = {verts}\n'
    )
    return path


@pytest.mark.skipif(resource is None, reason="needs POSIX resource limits")
@pytest.mark.parametrize(
    "extra", [[], ["--kinematic"], ["--lookahead", "1e9", "--kinematic"], ["--lookahead", "1e9"]]
)
def test_bands_against_a_400_vertex_polygon_under_4_gib(tmp_path, extra) -> None:
    r = _limited(["bands", str(_polygon_file(tmp_path, 400)), *extra])
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr and "conflict" in r.stdout
    if extra[:2] == ["--lookahead", "1e9"] and "--kinematic" in extra:
        assert "not certified" in r.stdout


# --------------------------------------------------------------------------- 2. Ctrl-C
def test_ctrl_c_ends_a_simulation_and_keeps_what_was_flown(tmp_path) -> None:
    """The first Ctrl-C lets the cycle under way finish, writes the run so far (marked
    ``interrupted``) and exits 130 with one line on stderr."""
    import json
    import signal
    import time

    out = tmp_path / "run"
    exe = Path(sys.executable).with_name("ptcot")
    p = subprocess.Popen(
        [str(exe), "simulate", "--scenario", "random-airspace", "--n", "40", "--method",
         "nlp-path", "--duration", "3600", "--no-baseline", "--no-figures", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert p.stderr is not None
    first = p.stderr.readline()  # "... random-airspace: ...", printed as the loop starts
    assert first.startswith("..."), first
    time.sleep(3.0)  # some cycles flown
    p.send_signal(signal.SIGINT)
    _, rest = p.communicate(timeout=120)
    stderr = first + rest
    assert p.returncode == 130, stderr
    assert stderr.strip().splitlines()[-1].startswith("ptcot simulate: interrupted at t="), stderr
    doc = json.loads((out / "summary.json").read_text())
    assert doc["interrupted"] is True and 0 < doc["duration"] < 3600
    assert (out / "tracks.json").exists()
