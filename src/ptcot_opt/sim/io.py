"""The files of a run (``ptcot simulate --out DIR``) and their readers.

* ``summary.json``: :meth:`~ptcot_opt.sim.metrics.SimMetrics.summary`.
* ``tracks.json``: ``{"aircraft": [{"name", "radius", "segments": [[t0, t1, x, y, vx, vy, ax,
  ay], ...]}]}``, the flown piecewise trajectories exactly (each segment: its times, the
  position and velocity at ``t0`` and its constant acceleration), one entry per scenario
  aircraft in scenario order, contiguous from t = 0 until the aircraft left.
* ``events.csv``: ``t, event, aircraft, other, status, value, detail`` for every conflict
  (first detection; ``value`` is the predicted start of the loss), loss of separation (one
  line per interval; ``value`` is the minimum distance), replan (``value`` is the compute
  time), resume and arrival, sorted by time.

Every file is written atomically (a temporary file renamed over the target), so an
interrupted run never leaves half a file.
"""

from __future__ import annotations

import csv
import io
import json
import os
import uuid
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ScenarioError
from ..io.jsonutil import to_jsonable
from ..kinematics import Trajectory
from .loop import SimEvent, SimResult
from .metrics import SimMetrics
from .motion import trajectory_from_pieces

__all__ = [
    "EVENT_COLUMNS",
    "events_rows",
    "read_tracks",
    "tracks_document",
    "write_json_atomic",
    "write_run",
    "write_text_atomic",
]

EVENT_COLUMNS = ("t", "event", "aircraft", "other", "status", "value", "detail")


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same directory."""
    p = Path(path)
    tmp = p.with_name(f".{p.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        with tmp.open("x", encoding="utf-8", newline="") as fh:  # the umask's permissions
            fh.write(text)
        os.replace(tmp, p)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return p


def write_json_atomic(path: str | Path, obj: Any) -> Path:
    """``obj`` as JSON (NaN and infinities as null), atomically."""
    text = json.dumps(to_jsonable(obj, infinite="null"), indent=1, allow_nan=False) + "\n"
    return write_text_atomic(path, text)


def tracks_document(result: SimResult) -> dict[str, Any]:
    """The ``tracks.json`` structure."""
    return {
        "aircraft": [
            {"name": ac.name, "radius": ac.radius, "segments": rows.tolist()}
            for ac, rows in zip(result.scenario.aircraft, result.tracks, strict=True)
        ]
    }


def read_tracks(path: str | Path) -> list[tuple[str, float, Trajectory]]:
    """``tracks.json`` back as ``(name, radius, trajectory)`` per aircraft."""
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
        out = []
        for k, entry in enumerate(doc["aircraft"]):
            rows = np.array(entry["segments"], dtype=float)
            if rows.ndim != 2 or rows.shape[1] != 8 or rows.shape[0] == 0:
                raise ScenarioError(f"aircraft[{k}].segments: expected rows of 8 numbers")
            out.append((str(entry["name"]), float(entry["radius"]), trajectory_from_pieces(rows)))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ScenarioError(f"{path}: not a tracks.json file ({exc})") from None
    return out


def events_rows(result: SimResult, metrics: SimMetrics) -> list[SimEvent]:
    """The loop's events and the losses of separation, sorted by time (then kind)."""
    names = [ac.name for ac in result.scenario.aircraft]
    rows = list(result.events)
    for r in metrics.losses:
        for t_in, t_out in r.intervals:
            rows.append(
                SimEvent(
                    t_in,
                    "los",
                    names[r.i],
                    names[r.j],
                    value=r.min_distance,
                    detail=f"until t={t_out:.3f} s; min distance {r.min_distance:.1f} m of "
                    f"{r.separation:.1f} m at t={r.t_min:.3f} s (severity {r.severity:.3f})",
                )
            )
    order = {"conflict": 0, "los": 1, "replan": 2, "resume": 3, "arrival": 4}
    rows.sort(key=lambda e: (e.t, order.get(e.kind, 9), e.aircraft, e.other))
    return rows


def _events_csv(rows: list[SimEvent]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(EVENT_COLUMNS)
    for e in rows:
        value = "" if e.value is None else repr(float(e.value))
        w.writerow([repr(float(e.t)), e.kind, e.aircraft, e.other, e.status, value, e.detail])
    return buf.getvalue()


def write_run(
    directory: str | Path,
    result: SimResult,
    metrics: SimMetrics,
    summary: dict[str, Any] | None = None,
) -> list[Path]:
    """Write ``summary.json``, ``tracks.json`` and ``events.csv`` into ``directory``."""
    out = Path(directory)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ScenarioError(f"out: cannot create directory {str(out)!r} ({exc})") from None
    doc = metrics.summary(result) if summary is None else summary
    return [
        write_json_atomic(out / "summary.json", doc),
        write_text_atomic(out / "tracks.json", json.dumps(tracks_document(result)) + "\n"),
        write_text_atomic(out / "events.csv", _events_csv(events_rows(result, metrics))),
    ]
