"""Helpers shared by the command-line tests."""

from __future__ import annotations

from typing import Any

from ptcot_opt.cli import main


def expect_exit_2(capsys: Any, argv: list[str], *needles: str) -> str:
    """Run ``ptcot ARGV``: it must exit 2 with one line on stderr (no traceback) that holds
    every needle; returns that line."""
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err  # one line, no traceback
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]
