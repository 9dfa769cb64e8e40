"""Helpers shared by the command-line tests."""

from __future__ import annotations

import subprocess
import sys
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


def run_ptcot(*argv: str, timeout: float = 300.0, **kw: Any) -> subprocess.CompletedProcess[str]:
    """``python -m ptcot_opt ARGV`` in a child process (``kw``: ``cwd``, ``env``), its output
    captured as text, whatever its exit status."""
    return subprocess.run(
        [sys.executable, "-m", "ptcot_opt", *argv],
        capture_output=True,
        text=True,
        check=False,
        timeout=timeout,
        **kw,
    )
