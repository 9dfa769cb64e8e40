"""``ptcot detect``: the thesis suite, JSON from a scenario file, and bad files exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cli_helpers import run_ptcot
from ptcot_opt.cli import main
from scenario_text import GOOD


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
    proc = run_ptcot("detect", str(f))
    assert proc.returncode == 2
    assert "aircraft[0].radius" in proc.stderr
    assert "Traceback" not in proc.stderr
    proc = run_ptcot("detect", "--suite", "nope")
    assert proc.returncode == 2 and "suite" in proc.stderr
