"""``ptcot bluesky`` without BlueSky: one line and status 2, the .scn export, and bad input
(pyproj only)."""

from __future__ import annotations

import pytest

pytest.importorskip("pyproj")


def test_cli_without_bluesky_is_one_line_and_status_2(monkeypatch, tmp_path, capsys) -> None:
    from ptcot_opt.cli import main

    monkeypatch.setitem(__import__("sys").modules, "bluesky", None)  # import bluesky fails
    assert main(["bluesky", "--super", "4", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "BlueSky is not installed" in err[0]
    assert "bluesky-simulator" in err[0]


def test_cli_export_scn_and_bad_input(tmp_path, capsys) -> None:
    from ptcot_opt.cli import main

    path = tmp_path / "rm.scn"
    assert main(["bluesky", "--suite", "random-multi", "--n", "2", "--export-scn", str(path)]) == 0
    assert path.read_text().count("CRE S") >= 6
    assert main(["bluesky", "--super", "8", "--export-scn", str(tmp_path / "s.scn")]) == 0
    assert "SYN SUPER 8" in (tmp_path / "s.scn").read_text()
    capsys.readouterr()
    for argv, word in (
        (["bluesky", "--super", "8"], "--out"),
        (["bluesky", "--out", str(tmp_path)], "scenario"),
        (["bluesky", "--super", "8", "--syn", "WALL", "--out", str(tmp_path)], "scenario"),
        (["bluesky", "x.txt", "--out", str(tmp_path)], ".scn"),
        (["bluesky", "--super", "1", "--out", str(tmp_path)], "--super"),
        (["bluesky", "--super", "8", "--duration", "-1", "--out", str(tmp_path)], "--duration"),
        (["bluesky", "--super", "8", "--wall-limit", "0", "--out", str(tmp_path)], "--wall-limit"),
        (["bluesky", "--syn", "NOPE", "--out", str(tmp_path)], "NOPE"),
    ):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert word in err and len(err.splitlines()) == 1, (argv, err)
