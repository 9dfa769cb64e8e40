"""The plugin flown in BlueSky 1.1.1 (skipped without BlueSky): 60 simulated seconds of a
two-aircraft conflict with ``RESO PTCOT``, and the same conflict with ``CDMETHOD PTCOT``
(the exact detection) and BlueSky's MVP.

BlueSky starts once per process and keeps global state, so each flight runs ``ptcot
bluesky`` in a child process. The flights share one BlueSky working directory (settings,
plugins, caches) in a temporary directory, so that BlueSky builds its navigation cache once
(35-95 s) and not per flight.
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

SRC = Path(__file__).resolve().parents[2] / "src"


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """BlueSky's working directory, shared by the flights of this module, and the scenario:
    a 90° crossing with a collision 100 s ahead (BlueSky flags it at once with its 300 s
    look-ahead; without resolution the loss of separation starts at 67 s)."""
    root = tmp_path_factory.mktemp("bluesky")
    enc = Encounter(
        Aircraft((0.0, 0.0), (200.0, 0.0), 4630.0, name="own"),
        Aircraft((20_000.0, 20_000.0), (0.0, -200.0), 4630.0, name="int"),
        300.0,
    )
    (root / "crossing.scn").write_text(situations_scn([enc], origin=(0.0, 0.0)))
    return root


def run_ptcot(cwd: Path, *args: str) -> None:
    """``ptcot ARGS`` in a child process run in ``cwd`` (a generous timeout: a loaded machine
    must not turn the test into a timeout)."""
    env = {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    proc = subprocess.run(
        [sys.executable, "-m", "ptcot_opt", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]


def fly(workdir: Path, out: Path, *args: str) -> None:
    """``ptcot bluesky crossing.scn ARGS --duration 60``."""
    run_ptcot(
        workdir,
        *("bluesky", str(workdir / "crossing.scn"), *args),
        *("--duration", "60", "--quiet", "--out", str(out)),
        *("--workdir", str(workdir / "bluesky")),
    )


def test_plugin_resolves_a_crossing_in_60_seconds(workdir: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    fly(workdir, out, "--reso", "PTCOT", "--method", "nlp-path", "--option", "time_limit=60")
    check_flight(out)


def test_exact_detection_flags_the_crossing_for_mvp(workdir: Path, tmp_path: Path) -> None:
    """``CDMETHOD PTCOT`` in place of BlueSky's state-based detection: it flags the crossing
    (one conflict in BlueSky's own counters), MVP resolves it, no loss of separation."""
    out = tmp_path / "out"
    fly(workdir, out, "--reso", "MVP", "--cd", "PTCOT")
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["reso"], summary["detection"]) == ("MVP", "PTCOT")
    assert summary["stopped"] == "duration" and summary["duration_s"] == pytest.approx(60.0)
    assert summary["conflicts"] == 1 and summary["los"] == 0
    # MVP turned the pair apart: wider than the 11.3 km of straight flight at 60 s
    assert summary["min_separation_m"] > 9_260.0
    with open(out / "tracks.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    first = {r["id"]: float(r["trk_deg"]) for r in rows if float(r["t"]) < 0.5}
    assert max(abs(float(r["trk_deg"]) - first[r["id"]]) for r in rows) > 1.0


def test_a_relative_workdir(workdir: Path, tmp_path: Path) -> None:
    """``--workdir`` relative to the current directory (BlueSky changes into it: the path
    was once doubled, "wd/wd/ptcot_settings.cfg")."""
    out = tmp_path / "out"
    run_ptcot(
        workdir,
        *("bluesky", "crossing.scn", "--reso", "OFF", "--duration", "5", "--quiet"),
        *("--out", str(out), "--workdir", "bluesky"),
    )
    assert json.loads((out / "summary.json").read_text())["reso"] == "OFF"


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
    # does (11.3 km at 60 s, then a loss of separation from 67 s); over the default horizon
    # of 1.5 look-aheads the plan spreads its turn (the smallest separation of the 60 s:
    # 11.51 km with the defaults, accel=split and RFACH raised to 1.1; with accel=turn 15.67 km,
    # and 11.67 km with BlueSky's 1.05; 11.41 km once with split and 1.05)
    first = {r["id"]: float(r["trk_deg"]) for r in rows if float(r["t"]) < 0.5}
    turned = max(abs(float(r["trk_deg"]) - first[r["id"]]) for r in rows)
    assert turned > 5.0
    # stray_m: how far BlueSky flies from the plan; within the stray tolerance (the margin,
    # 926 m), so the plan was never replaced for straying
    strays = [float(r["stray_m"]) for r in rows if r["plan"] == "1"]
    assert strays and all(r["stray_m"] == "" for r in rows if r["plan"] == "0")
    assert 0.0 <= max(strays) < 926.0
    assert summary["min_separation_m"] > 11_450.0
    with open(out / "events.csv", newline="") as fh:
        events = list(csv.DictReader(fh))
    statuses = {e["status"] for e in events if e["kind"] == "plan"}
    # certified plans only (with accel=split, speed changes at axmax, fatrop stops the own
    # aircraft's solve at an acceptable point: feasible; IPOPT reaches the same objective to
    # 5e-7 relative and calls it optimal)
    certified = {"locally-optimal", "feasible"}
    assert statuses & certified and statuses <= certified | {"no-conflict"}


def test_ptcot_simulate_traffic_flies_in_bluesky(workdir: Path, tmp_path: Path) -> None:
    """``ptcot simulate`` writes its traffic as traffic.scn, and BlueSky flies it with the
    scenario's own zone and look-ahead (kept across CDMETHOD) and deletes each aircraft at its
    goal, as our loop does (issue 32, item 3)."""
    sim = tmp_path / "sim"
    run_ptcot(
        workdir,
        *("simulate", "--scenario", "flows", "--n", "3", "--method", "none", "--lookahead", "200"),
        *("--duration", "595", "--no-figures", "--no-baseline", "-q", "--out", str(sim)),
    )
    ours = json.loads((sim / "summary.json").read_text())
    out = tmp_path / "bs"
    run_ptcot(
        workdir,
        *("bluesky", str(sim / "traffic.scn"), "--reso", "OFF", "--duration", "595"),
        *("--quiet", "--out", str(out), "--workdir", str(workdir / "bluesky")),
    )
    summary = json.loads((out / "summary.json").read_text())
    # A1 is still flying at the end: the zone and look-ahead are the scenario's, not 5 NM, 300 s
    assert summary["rpz_m"] == pytest.approx(2000.0, rel=1e-5)
    assert summary["dtlook_s"] == pytest.approx(200.0)
    with open(out / "tracks.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    last: dict[str, float] = {}
    for r in rows:
        last[r["id"]] = max(last.get(r["id"], 0.0), float(r["t"]))
    # A0 and B0 leave within their 1 km radius of their goals, 60 km from the start at 100 m/s:
    # at 590 s (BlueSky's tracks are logged every second); A1 starts 10 km further back
    assert ours["arrived"] == 2 and sorted(last) == ["A0", "A1", "B0"]
    assert 589.0 <= last["A0"] <= 591.0 and 589.0 <= last["B0"] <= 591.0
    assert last["A1"] == pytest.approx(595.0, abs=1.0)
    assert ours["conflicts"] == summary["conflicts"]  # the same traffic, the same detection
