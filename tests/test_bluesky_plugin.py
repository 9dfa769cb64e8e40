"""The plugin flown in BlueSky 1.1.1 (skipped without BlueSky): 60 simulated seconds of a
two-aircraft conflict with ``RESO PTCOT``.

BlueSky starts once per process and keeps global state, so the flight runs ``ptcot bluesky``
in a child process, with BlueSky's working directory (settings, plugins, caches, output) in a
temporary directory.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("bluesky")
pytest.importorskip("pyproj")

from ptcot_opt import Aircraft, Encounter
from ptcot_opt.peers.scn import situations_scn

SRC = Path(__file__).resolve().parents[1] / "src"


def test_plugin_resolves_a_crossing_in_60_seconds(tmp_path: Path) -> None:
    # (a generous time limit: a loaded machine must not turn the test into a timeout)
    # a 90° crossing with a collision 100 s ahead: BlueSky flags it at once (300 s look-ahead),
    # and without resolution the loss of separation starts at 67 s
    enc = Encounter(
        Aircraft((0.0, 0.0), (200.0, 0.0), 4630.0, name="own"),
        Aircraft((20_000.0, 20_000.0), (0.0, -200.0), 4630.0, name="int"),
        300.0,
    )
    scn = tmp_path / "crossing.scn"
    scn.write_text(situations_scn([enc], origin=(0.0, 0.0)))
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    proc = subprocess.run(
        [sys.executable, "-m", "ptcot_opt", "bluesky", str(scn), "--reso", "PTCOT"]
        + ["--method", "nlp-path", "--option", "time_limit=60", "--duration", "60", "--quiet"]
        + ["--out", str(out)]
        + ["--workdir", str(tmp_path / "bluesky")],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    check_flight(out)


def check_flight(out: Path) -> None:
    """The resolved crossing's outputs (separate, to check a kept output directory too)."""
    summary = json.loads((out / "summary.json").read_text())
    assert summary["simulator"] == "bluesky 1.1.1"
    assert (summary["reso"], summary["method"]) == ("PTCOT", "nlp-path")
    assert summary["conflicts"] == 1 and summary["los"] == 0
    with open(out / "tracks.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert max(float(r["t"]) for r in rows) == pytest.approx(60.0)
    # the resolution turned the aircraft and kept them farther apart than straight flight
    # does (11.3 km at 60 s, then a loss of separation from 67 s)
    first = {r["id"]: float(r["trk_deg"]) for r in rows if float(r["t"]) < 0.5}
    turned = max(abs(float(r["trk_deg"]) - first[r["id"]]) for r in rows)
    assert turned > 5.0
    assert summary["min_separation_m"] > 12_000.0
    with open(out / "events.csv", newline="") as fh:
        events = list(csv.DictReader(fh))
    statuses = {e["status"] for e in events if e["kind"] == "plan"}
    assert "locally-optimal" in statuses and statuses <= {"locally-optimal", "no-conflict"}
