"""BlueSky headless in this process: one scenario, one resolution, BlueSky's own counters.

:func:`run` starts BlueSky (``bs.init(mode="sim", detached=True)``, once per process; later runs
reset it), loads the SYNTHETIC and PTCOT plugins, starts the scenario, turns on the detection
(BlueSky's state-based one by default, in **every** run, ``OFF`` included, so that conflicts
and losses are counted the same way), selects the resolution (``RESO OFF|MVP|PTCOT``, with
``PTCOT METHOD``/``OPTION``/``SET``), steps ``bs.sim.step()`` for ``duration`` simulated
seconds, logs every aircraft every ``log_dt`` seconds, and summarises
(:mod:`ptcot_opt.peers.metrics`).

BlueSky's working directory (its settings, plugins, navigation-data cache and output) is
``$PTCOT_BLUESKY_WORKDIR``, else ``$XDG_CACHE_HOME/ptcot_opt/bluesky`` (``~/.cache/...``): the
first start builds BlueSky's navigation cache (about 20 s), later ones read it. BlueSky's
console output goes to ``bluesky.log`` in the output directory.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import re
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import BackendNotFound, ScenarioError
from ..io.jsonutil import to_jsonable
from .metrics import pair_counts, track_metrics
from .plugin_file import write_plugin_file
from .scn import FT as FT_M
from .scn import syn_commands

NM_M = 1852.0  # m per nautical mile (BlueSky's aero.nm)

__all__ = [
    "RESOLUTIONS",
    "RunResult",
    "Scenario",
    "bluesky_version",
    "default_workdir",
    "run",
]

RESOLUTIONS = ("OFF", "MVP", "PTCOT")
DETECTIONS = ("STATEBASED", "PTCOT")


@dataclass(frozen=True, slots=True)
class Scenario:
    """What BlueSky flies: stack commands (``SYN SUPER 8``) or a ``.scn`` file (``IC``)."""

    name: str
    commands: tuple[str, ...] = ()
    scn: Path | None = None

    @classmethod
    def syn(cls, geometry: str, *args: Any) -> Scenario:
        """BlueSky's ``SYN <geometry> <args>``: its own command where it works in 1.1.1, else
        the same aircraft as CRE commands (:func:`~ptcot_opt.peers.scn.syn_commands`)."""
        geo = str(geometry).strip().upper()
        words = [str(a) for a in args]
        name = "-".join(["syn", geo.lower(), *words]) if geo != "SUPER" else f"super-{words[0]}"
        return cls(name, syn_commands(geo, *words))

    @classmethod
    def file(cls, path: str | Path) -> Scenario:
        p = Path(path)
        if p.suffix.lower() != ".scn":
            raise ScenarioError(f"scenario: {str(p)!r} is not a BlueSky .scn file")
        if not p.is_file():
            raise ScenarioError(f"scenario: cannot read {str(p)!r} (no such file)")
        return cls(p.stem, (), p.resolve())

    def scn_text(self) -> str:
        """This scenario as ``.scn`` text (a file scenario: its own text)."""
        if self.scn is not None:
            return self.scn.read_text(encoding="utf-8")
        lines = [f"# {self.name}: written by ptcot bluesky --export-scn"]
        lines += [f"00:00:00.00>{c}" for c in self.commands]
        return "\n".join(lines) + "\n"


@dataclass(slots=True)
class RunResult:
    """A run's summary (``summary.json``), logged tracks and the plugin's events."""

    summary: dict[str, Any]
    tracks: list[tuple[Any, ...]] = field(default_factory=list)
    events: list[Any] = field(default_factory=list)
    log: str = ""

    TRACK_COLUMNS = (
        "t",
        "id",
        "lat",
        "lon",
        "alt_m",
        "trk_deg",
        "gs_mps",
        "asas_active",
        "plan",
        "stray_m",
    )

    def write(self, out_dir: str | Path) -> None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "bluesky.log").write_text(self.log, encoding="utf-8")
        (out / "summary.json").write_text(
            json.dumps(to_jsonable(self.summary), indent=2) + "\n", encoding="utf-8"
        )
        with open(out / "tracks.csv", "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(self.TRACK_COLUMNS)
            w.writerows(self.tracks)
        with open(out / "events.csv", "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(
                (
                    "t",
                    "aircraft",
                    "kind",
                    "status",
                    "reason",
                    "intruders",
                    "wall_s",
                    "message",
                    "method",
                )
            )
            for e in self.events:
                w.writerow(
                    (
                        f"{e.t:.2f}",
                        e.aircraft,
                        e.kind,
                        e.status,
                        e.reason,
                        " ".join(e.intruders),
                        f"{e.wall_s:.4f}",
                        e.message,
                        e.method,
                    )
                )


def bluesky_version() -> str:
    from importlib import metadata

    try:
        return metadata.version("bluesky-simulator")
    except metadata.PackageNotFoundError:  # pragma: no cover - a source checkout
        return "unknown"


def default_workdir() -> Path:
    env = os.environ.get("PTCOT_BLUESKY_WORKDIR")
    if env:
        return Path(env)
    cache = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(cache) / "ptcot_opt" / f"bluesky-{bluesky_version()}"


def _import_bluesky() -> Any:
    try:
        import bluesky as bs
    except ImportError:
        raise BackendNotFound(
            "BlueSky is not installed: pip install 'ptcot-opt[peers]' (bluesky-simulator 1.1.1)"
        ) from None
    return bs


#: The configuration file the runner gives BlueSky: its default one, with one change.
CONFIG_FILE = "ptcot_settings.cfg"


def write_config(workdir: Path) -> Path:
    """BlueSky's ``default.cfg`` with ``prefer_compiled = False``, as ``CONFIG_FILE``.

    BlueSky 1.1.1's compiled ``kwikqdrdist_matrix`` (``_cgeo``, used when ``prefer_compiled``
    is True, the default) returns the bearing from ``i`` to ``j`` for the pair ``(j, i)`` too,
    so its state-based detection sees every pair from one side reversed: converging pairs as
    diverging and diverging ones as converging (and MVP resolves from that bearing). Its Python
    ``kwikqdrdist_matrix`` is right; everything else is BlueSky's default.
    """
    from bluesky.pathfinder import resource

    text = Path(resource("default.cfg")).read_text(encoding="utf-8")
    text, count = re.subn(r"(?m)^prefer_compiled\s*=.*$", "prefer_compiled = False", text)
    if count == 0:
        text += "\nprefer_compiled = False\n"
    path = workdir / CONFIG_FILE
    if not path.is_file() or path.read_text(encoding="utf-8") != text:
        tmp = workdir / f".{CONFIG_FILE}.{os.getpid()}.tmp"
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(path)
    return path


def _start(bs: Any, workdir: Path, log: io.StringIO) -> None:
    """``bs.init`` once per process with the plugin file in place; later runs reset BlueSky."""
    if bs.sim is None:
        if "bluesky.traffic" in sys.modules:
            raise BackendNotFound(
                "BlueSky's traffic modules were imported before BlueSky started in this process "
                "(the mvp method does that); run ptcot bluesky in a fresh process"
            )
        workdir.mkdir(parents=True, exist_ok=True)
        write_plugin_file(workdir / "plugins")
        cfg = write_config(workdir)
        with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
            bs.init(mode="sim", detached=True, workdir=str(workdir), configfile=str(cfg))
    else:
        with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
            bs.sim.reset()


def _last_words(log: io.StringIO) -> str:
    """BlueSky's last console line (for an error message)."""
    lines = [ln.strip() for ln in log.getvalue().splitlines() if ln.strip()]
    return lines[-1] if lines else "no output"


def _selected(base: Any) -> str:
    sel = base.selected()
    name = sel.__name__.upper()
    return "OFF" if sel is base else name


def run(
    scenario: Scenario,
    *,
    reso: str = "PTCOT",
    method: str = "nlp-path",
    options: Mapping[str, Any] | None = None,
    settings: Mapping[str, Any] | None = None,
    duration: float = 1800.0,
    detection: str = "STATEBASED",
    log_dt: float = 1.0,
    workdir: str | Path | None = None,
    progress: Callable[[float], None] | None = None,
    wall_limit: float | None = None,
) -> RunResult:
    """Fly ``scenario`` in BlueSky with resolution ``reso`` (module doc).

    ``method``, ``options`` and ``settings`` (``PTCOT SET`` keys: margin, stray, lead, retry, hold,
    prediction) apply to ``reso="PTCOT"``. ``progress`` is called with the simulated time
    every 60 simulated seconds. ``wall_limit`` (s of wall clock for the simulation, None: no
    limit) stops the run early with its outputs: the summary's ``stopped`` is then ``"wall
    limit"`` (else ``"duration"``) and ``duration_s`` the simulated time reached. The plugin
    makes no new plan once the limit has passed, so the update in progress ends within one
    search.
    """
    reso = str(reso).upper()
    if reso not in RESOLUTIONS:
        raise ScenarioError(f"--reso: expected one of {', '.join(RESOLUTIONS)}, got {reso!r}")
    detection = str(detection).upper()
    if detection not in DETECTIONS:
        raise ScenarioError(f"--cd: expected one of {', '.join(DETECTIONS)}, got {detection!r}")
    if not (math.isfinite(duration) and duration > 0):
        raise ScenarioError(f"--duration: must be a positive number of seconds, got {duration}")
    if not (math.isfinite(log_dt) and log_dt > 0):
        raise ScenarioError(f"--log-dt: must be a positive number of seconds, got {log_dt}")
    if wall_limit is not None and not (math.isfinite(wall_limit) and wall_limit > 0):
        raise ScenarioError(f"--wall-limit: must be a positive number of seconds, got {wall_limit}")
    bs = _import_bluesky()
    from .resolver import Settings, cpu_seconds

    opts = dict(options or {})
    sets = dict(settings or {})
    # the method, options and settings are checked before BlueSky starts
    checked = Settings(method=method, options=opts).updated(sets)
    if reso == "PTCOT":
        checked = checked.checked()
    wall0, cpu0 = time.perf_counter(), cpu_seconds()
    log = io.StringIO()
    # absolute: BlueSky changes into its working directory and resolves the config from there
    workdir_path = (Path(workdir) if workdir is not None else default_workdir()).resolve()
    _start(bs, workdir_path, log)
    init_wall = time.perf_counter() - wall0
    with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
        # BlueSky's own modules may only be imported once it has started
        from bluesky.core.plugin import Plugin
        from bluesky.traffic.asas import ConflictDetection, ConflictResolution

        if "PTCOT" not in Plugin.loaded_plugins:
            bs.stack.stack("PLUGINS LOAD PTCOT")
            bs.sim.step()
        if "PTCOT" not in Plugin.loaded_plugins:
            raise BackendNotFound(
                f"BlueSky did not load the PTCOT plugin from {workdir_path / 'plugins'} "
                f"({_last_words(log)})"
            )
        from . import bluesky_plugin as plugin

        if scenario.scn is not None:
            bs.stack.stack(
                f"IC {scenario.scn}"
            )  # 'string' argument: the rest of the line, unquoted
        for cmd in scenario.commands:
            bs.stack.stack(cmd)
        # the scenario's time-0 commands run in the first steps; ours come after them
        for _ in range(2):
            bs.sim.step()
        plugin.SETTINGS["current"] = checked
        # a new detection object starts from BlueSky's configured zone and look-ahead: keep
        # what the scenario set (ZONER, ZONEDH, DTLOOK: ptcot simulate's traffic.scn does)
        cd0, cfg = bs.traf.cd, bs.settings
        kept = [
            f"{cmd} {value / unit:.9g}"
            for cmd, value, default, unit in (
                ("ZONER", cd0.rpz_def, cfg.asas_pzr * NM_M, NM_M),
                ("ZONEDH", cd0.hpz_def, cfg.asas_pzh * FT_M, FT_M),
                ("DTLOOK", cd0.dtlookahead_def, cfg.asas_dtlookahead, 1.0),
            )
            if abs(value - default) > 1e-9 * max(abs(default), 1.0)
        ]
        bs.stack.stack(f"CDMETHOD {detection}")
        bs.stack.stack(f"RESO {reso}")
        for cmd in kept:
            bs.stack.stack(cmd)
        bs.sim.step()
    if bs.traf.ntraf == 0:
        raise ScenarioError(
            f"scenario: {scenario.name!r} created no aircraft (BlueSky: {_last_words(log)})"
        )
    got_cd, got_cr = _selected(ConflictDetection), _selected(ConflictResolution)
    if got_cd != detection or got_cr != reso:
        raise ScenarioError(
            f"BlueSky did not select CDMETHOD {detection} / RESO {reso} (it has "
            f"{got_cd} / {got_cr}; BlueSky: {_last_words(log)})"
        )
    cr = ConflictResolution.instance()
    resolver = getattr(cr, "resolver", None)
    if resolver is not None:
        resolver.settings = checked
    tracks: list[tuple[Any, ...]] = []
    next_log = 0.0
    next_progress = 60.0
    sim_wall0 = time.perf_counter()
    if resolver is not None and wall_limit is not None:  # no new plan after the limit
        resolver.stop_planning_at = sim_wall0 + wall_limit
    stopped = "duration"
    with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
        while True:
            simt = float(bs.sim.simt)
            if simt + 1e-9 >= next_log:
                _log_tracks(bs, simt, resolver, tracks)
                next_log += log_dt
            if simt >= duration - 1e-9:
                break
            if wall_limit is not None and time.perf_counter() - sim_wall0 >= wall_limit:
                stopped = "wall limit"
                break
            if progress is not None and simt >= next_progress:
                progress(simt)
                next_progress += 60.0
            bs.sim.step()
    sim_wall = time.perf_counter() - sim_wall0
    cd = bs.traf.cd
    counts = pair_counts(cd.confpairs_all, cd.lospairs_all)
    hpz = {acid: float(h) for acid, h in zip(bs.traf.id, bs.traf.cd.hpz, strict=True)}
    metrics = track_metrics(
        [r[0] for r in tracks],
        [r[1] for r in tracks],
        [r[2] for r in tracks],
        [r[3] for r in tracks],
        [r[4] for r in tracks],
        [hpz.get(r[1], 304.8) for r in tracks],
    )
    summary: dict[str, Any] = {
        "simulator": f"bluesky {bluesky_version()}",
        "scenario": scenario.name,
        "reso": reso,
        "method": checked.method if reso == "PTCOT" else None,
        "options": dict(checked.options) if reso == "PTCOT" else {},
        "detection": detection,
        **{k: counts[k] for k in ("conflicts", "los", "ipr")},
        "min_separation_m": metrics["min_separation_m"],
        "extra_path_m": metrics["extra_path_m"],
        "wall_s": time.perf_counter() - wall0,
        "cpu_s": cpu_seconds() - cpu0,
        "init_wall_s": init_wall,
        "sim_wall_s": sim_wall,
        "duration_s": float(bs.sim.simt),
        "stopped": stopped,
        "n_aircraft": len({r[1] for r in tracks}),
        "rpz_m": float(np.max(cd.rpz)) if bs.traf.ntraf else None,
        "dtlook_s": float(np.max(cd.dtlookahead)) if bs.traf.ntraf else None,
        "conflict_events": counts["conflict_events"],
        "los_events": counts["los_events"],
        "los_pairs": counts["los_pairs"],
        "min_separation_pair": metrics["min_separation_pair"],
        "min_separation_t": metrics["min_separation_t"],
        "settings": _settings_record(checked, cr) if reso == "PTCOT" else {},
        "ptcot": resolver.counts() if resolver is not None else {},
        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
    }
    events = list(resolver.log) if resolver is not None else []
    return RunResult(summary, tracks, events, log.getvalue())


def _settings_record(s: Any, cr: Any) -> dict[str, Any]:
    from .resolver import HORIZON_FACTOR

    return {
        "margin_factor": s.factor(float(cr.resofach)),
        "stray_m": s.stray,
        "lead_s": s.lead,
        "retry_s": s.retry,
        "hold_s": s.hold,
        "intent": s.intent,
        "horizon_s": s.horizon,  # None: HORIZON_FACTOR look-aheads
        "horizon_factor": HORIZON_FACTOR if s.horizon is None else None,
        "prediction": s.prediction,
        "accel": s.accel_for(s.method),
        "warm": s.warm,
        "anchor": s.anchor,
        "fallback": list(s.fallbacks()),
        "share": s.share,
        "overspeed": s.overspeed,
        "inflate": s.inflate,
    }


def _log_tracks(bs: Any, simt: float, resolver: Any, rows: list[tuple[Any, ...]]) -> None:
    traf = bs.traf
    active = np.asarray(traf.cr.active, dtype=bool)
    plans = resolver.plans if resolver is not None else {}
    for k, acid in enumerate(traf.id):
        rows.append(
            (
                round(simt, 3),
                acid,
                float(traf.lat[k]),
                float(traf.lon[k]),
                float(traf.alt[k]),
                float(traf.trk[k]),
                float(traf.gs[k]),
                int(bool(active[k])) if k < active.size else 0,
                int(acid in plans),
                # metres from its plan (empty without one): how BlueSky flies the plans
                ""
                if acid not in plans
                else round(resolver.deviation(acid, traf.lat[k], traf.lon[k], simt), 1),
            )
        )
