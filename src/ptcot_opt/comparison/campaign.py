"""Benchmark campaigns: many encounters × methods, in local processes or on a Dask cluster.

:func:`run_campaign` runs every method on every encounter through the comparison harness
(:func:`~.harness.run_one`, one record per encounter × method) and summarises the records with
:func:`~.harness.summarise` (success rate, ``violations``, ``false_safe``, metric medians and
percentiles, ratios against the thesis references), plus p50/p95 of the solve and total times.

Where the work runs
-------------------
* ``workers=1`` (default): in this process.
* ``workers=W > 1``: ``W`` local processes (:class:`concurrent.futures.ProcessPoolExecutor`,
  ``spawn`` start method, so every worker imports the planners afresh on any platform). With
  at least as many workers as cores, each worker solves one NLP at a time
  (``PTCOT_PREFETCH=0`` unless set: :func:`ptcot_opt.solvers.casadi.prefetch` would run a
  second fatrop solve per worker on cores that the other workers already use).
* ``scheduler=ADDRESS`` (or a ``distributed.Client``): a Dask distributed cluster (the
  optional extra ``distributed``; imported only then). ``ptcot_opt`` must be installed on the
  workers.

A task is one encounter with every method, so the methods of an encounter run in the same
worker, one after the other. Records are put back in encounter order, then method order,
whatever the order of completion, so the output is deterministic for a suite apart from the
timings (``build_time``, ``solve_time``, ``total_time`` and what is computed from them), as long
as every planner is stateless: a planner that warm-starts from its previous solve in the same
process (a cached solver problem) gives answers that depend on which encounters that worker
ran before, so they can differ, within its solver tolerance, between worker counts.

Method specs
------------
A method is a registered name (``"qp-speed"``) or a name with options,
``"mvp:realise=accelerate,resofach=1.05"`` (values are read as JSON when they parse, as
strings otherwise). The spec is the record's ``method`` label.

Files (:meth:`CampaignResult.write`)
------------------------------------
``summary.json`` (``meta``: the suite, seed, n, methods, workers or scheduler, wall time, the
machine and package versions; ``methods``: the per-method summaries), ``records.json`` and
``records.csv`` (the per-run records).

The ``sim`` suite
-----------------
:func:`run_sim_campaign` runs the closed-loop simulation over methods × densities × seeds on
the same local or Dask runners, saving each run's record as it finishes and skipping, on a
rerun, the runs already saved.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import time
from collections.abc import Callable, Generator, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from .. import scenarios
from ..exceptions import BackendNotFound, ScenarioError
from ..io.files import make_dir, records_csv
from ..io.jsonutil import to_jsonable
from ..planning import available_methods, check_options, get_planner, parse_spec
from ..situation import Limits, Situation
from ..suites import random_multi, random_suite
from .harness import REFERENCES, Record, run_one, summarise
from .machine import machine_info
from .metrics import check_sampling
from .tables import status_text

__all__ = [
    "TIMING_FIELDS",
    "CampaignResult",
    "connect_scheduler",
    "load_campaign_suite",
    "parse_method",
    "progress_bar",
    "run_campaign",
    "run_cli",
    "run_sim_campaign",
    "scheduler_name",
    "without_timings",
]

TIMING_FIELDS = ("build_time", "solve_time", "total_time")
_CONNECT_TIMEOUT = 10  # s, to reach a Dask scheduler

Task = tuple[int, Situation, tuple[tuple[str, str, dict[str, Any]], ...], Limits | None, float]


# --------------------------------------------------------------------------- methods
def parse_method(spec: str) -> tuple[str, str, dict[str, Any]]:
    """``"name[:key=value,...]"`` -> ``(label, name, options)``, checked against the planner
    (the package's one grammar: :func:`~ptcot_opt.planning.options.parse_spec`).

    >>> parse_method("mvp:realise=accelerate,resofach=1.05")[1:]
    ('mvp', {'realise': 'accelerate', 'resofach': 1.05})
    """
    name, opts = parse_spec(spec, "methods")
    planner = get_planner(name)  # BackendNotFound lists the available methods
    check_options(planner, opts)  # FormulationError names an unknown option
    return spec.strip(), planner.name, opts


# --------------------------------------------------------------------------- worker
def _run_task(task: Task) -> tuple[int, list[Record]]:
    """One encounter with every method (top level: it is pickled to the workers)."""
    index, encounter, methods, limits, sample_dt = task
    out = []
    for label, name, opts in methods:
        record, _ = run_one(encounter, name, limits=limits, options=opts, sample_dt=sample_dt)
        record["method"] = label
        record["encounter_index"] = index
        out.append(record)
    return index, out


# --------------------------------------------------------------------------- result
@dataclass
class CampaignResult:
    """Records (encounter order, then method order), per-method summaries and metadata."""

    records: list[Record]
    summary: dict[str, dict[str, Any]]
    meta: dict[str, Any] = field(default_factory=dict)

    def write(self, directory: str | Path) -> list[Path]:
        """Write summary.json, records.json and records.csv into ``directory``."""
        out = make_dir(directory)
        paths = [out / "summary.json", out / "records.json", out / "records.csv"]
        doc = {"meta": self.meta, "methods": self.summary}
        paths[0].write_text(
            json.dumps(to_jsonable(doc, infinite="null"), indent=1, allow_nan=False) + "\n"
        )
        paths[1].write_text(
            json.dumps(to_jsonable(self.records, infinite="null"), indent=1, allow_nan=False) + "\n"
        )
        paths[2].write_text(records_csv(self.records), encoding="utf-8", newline="")
        return paths

    def table(self) -> str:
        """The per-method summary as a text table."""
        return format_summary(self.summary, self.meta)


def without_timings(obj: Any) -> Any:
    """``obj`` (records or a summary) with every timing removed: what must be reproducible."""
    if isinstance(obj, Mapping):
        return {
            k: without_timings(v)
            for k, v in obj.items()
            if k not in TIMING_FIELDS and k not in ("time", "time_percentiles", "wall_time")
        }
    if isinstance(obj, list):
        return [without_timings(v) for v in obj]
    return obj


def _percentiles(values: Iterable[Any]) -> dict[str, float | None]:
    arr = np.array(
        [v for v in values if isinstance(v, (int, float)) and math.isfinite(v)], dtype=float
    )
    if arr.size == 0:
        return {"p50": None, "p95": None, "max": None}
    p50, p95 = np.percentile(arr, [50.0, 95.0])
    return {"p50": float(p50), "p95": float(p95), "max": float(arr.max())}


# --------------------------------------------------------------------------- runners
def progress_bar(total: int, enabled: bool, unit: str = "plan") -> Any:
    """A tqdm bar on stderr for ``total`` items, or None when not ``enabled``."""
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit=unit, file=sys.stderr, smoothing=0.05)


Done = Callable[[int, Any], None]


def _one_solve_at_a_time() -> None:
    """A campaign worker whose siblings use every core: no second fatrop solve in parallel
    (:func:`ptcot_opt.solvers.casadi.prefetch`), unless ``PTCOT_PREFETCH`` is set."""
    os.environ.setdefault("PTCOT_PREFETCH", "0")


def _local_results(
    tasks: list[Any], workers: int, fn: Callable[[Any], tuple[int, Any]]
) -> Generator[tuple[int, Any], None, None]:
    """``fn`` of every task, here (``workers == 1``) or in ``workers`` processes, as each one
    finishes."""
    if workers == 1:
        yield from map(fn, tasks)
        return
    # as many workers as cores: one NLP solve at a time in each (prefetch would oversubscribe)
    init = _one_solve_at_a_time if workers >= (os.cpu_count() or 1) else None
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=get_context("spawn"), initializer=init
    ) as pool:
        futures = [pool.submit(fn, t) for t in tasks]
        for fut in as_completed(futures):
            yield fut.result()


def _distributed() -> Any:
    """The ``dask.distributed`` module, or a :class:`BackendNotFound` naming ``scheduler``."""
    try:
        import dask.distributed
    except ImportError:
        raise BackendNotFound(
            "scheduler: Dask distributed is not installed (pip install 'ptcot-opt[distributed]')"
        ) from None
    return dask.distributed


def connect_scheduler(address: str) -> Any:
    """A ``distributed.Client`` of the Dask scheduler at ``address`` (within 10 s), or a
    :class:`BackendNotFound` naming ``scheduler``, in one line: Dask not installed, or no
    scheduler there. The command line connects before any output."""
    client_class = _distributed().Client
    try:
        return client_class(address, timeout=_CONNECT_TIMEOUT)
    except (OSError, ValueError, TypeError) as exc:
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise BackendNotFound(f"scheduler: cannot connect to {address!r} ({reason})") from None


def scheduler_name(scheduler: Any) -> str | None:
    """The scheduler's address as given (a string), or a Client's scheduler address."""
    if scheduler is None or isinstance(scheduler, str):
        return scheduler
    info = getattr(scheduler, "scheduler", None)
    return str(getattr(info, "address", None) or scheduler)


def _dask_results(
    tasks: list[Any], scheduler: Any, fn: Callable[[Any], tuple[int, Any]]
) -> Generator[tuple[int, Any], None, None]:
    """``fn`` of every task on the Dask ``scheduler`` (an address or a Client), as each one
    finishes; a client made here is closed at the end."""
    dd = _distributed()
    own_client = not isinstance(scheduler, dd.Client)
    client = connect_scheduler(scheduler) if own_client else scheduler
    try:
        for fut in dd.as_completed(client.map(fn, tasks, pure=False)):
            yield fut.result()
    finally:
        if own_client:
            client.close()


def _run_tasks(
    tasks: list[Any],
    *,
    workers: int,
    scheduler: Any,
    bar: Any,
    per_task: int,
    fn: Callable[[Any], tuple[int, Any]] = _run_task,
    on_result: Done | None = None,
) -> dict[int, Any]:
    """``{index: result}`` of ``fn`` on every task, on the Dask ``scheduler`` when one is
    given, else here or in ``workers`` processes; ``on_result(i, result)`` is called as each
    one finishes (the sim campaign saves its record then) and the bar advances ``per_task``."""
    if scheduler is not None:
        stream = _dask_results(tasks, scheduler, fn)
    else:
        stream = _local_results(tasks, min(workers, len(tasks)), fn)
    results: dict[int, Any] = {}
    with contextlib.closing(stream):
        for i, recs in stream:
            results[i] = recs
            if on_result is not None:
                on_result(i, recs)
            if bar is not None:
                bar.update(per_task)
    return results


def run_campaign(
    encounters: Sequence[Situation],
    methods: Sequence[str] | None = None,
    *,
    workers: int = 1,
    scheduler: Any = None,
    limits: Limits | None = None,
    progress: bool = False,
    reference: str | Mapping[str, str] = REFERENCES,
    sample_dt: float = 0.05,
    meta: Mapping[str, Any] | None = None,
) -> CampaignResult:
    """Run ``methods`` (default: every available method) on ``encounters``.

    Parameters
    ----------
    encounters : the suite; names must be unique (they key the ratios).
    methods : method specs (see the module docstring), checked before any work.
    workers : local processes (1: in this process).
    scheduler : a Dask scheduler address or ``distributed.Client``; overrides ``workers``.
    limits : override every encounter's limits.
    progress : show a tqdm bar on stderr.
    reference : reference methods of the ratios (:func:`~.harness.summarise`).
    sample_dt : step of the metrics' independent sampling check (s).
    meta : extra metadata for summary.json (the suite, the seed...).
    """
    encs = list(encounters)
    if not encs:
        raise ScenarioError("encounters: the suite is empty")
    for k, e in enumerate(encs):
        if not isinstance(e, Situation):
            raise ScenarioError(f"encounters[{k}]: expected a Situation, got {type(e).__name__}")
    names = [e.name for e in encs]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise ScenarioError(f"encounters: the name {dup!r} is used twice")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ScenarioError(f"workers: expected an integer >= 1, got {workers!r}")
    if limits is not None and not isinstance(limits, Limits):
        raise ScenarioError(f"limits: expected Limits, got {type(limits).__name__}")
    specs = [parse_method(m) for m in (available_methods() if methods is None else methods)]
    if not specs:
        raise BackendNotFound("methods: no method given (and none available)")
    labels = [s[0] for s in specs]
    if len(set(labels)) != len(labels):
        dup = next(n for n in labels if labels.count(n) > 1)
        raise ScenarioError(f"methods: {dup!r} given twice")
    for e in encs:  # before any work: a sampling grid too fine for a horizon fails now
        sample_dt = check_sampling(e, sample_dt)
    method_specs = tuple(specs)
    tasks: list[Task] = [(i, e, method_specs, limits, float(sample_dt)) for i, e in enumerate(encs)]
    bar = progress_bar(len(tasks) * len(specs), progress)
    t0 = time.perf_counter()
    try:
        results = _run_tasks(
            tasks, workers=workers, scheduler=scheduler, bar=bar, per_task=len(specs)
        )
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t0
    records = [r for i in range(len(encs)) for r in results[i]]
    summary = summarise_records(records, reference=reference)
    info: dict[str, Any] = {
        "n_encounters": len(encs),
        "methods": labels,
        "workers": None if scheduler is not None else workers,
        "scheduler": scheduler_name(scheduler),
        "limits_override": None if limits is None else limits.as_dict(),
        "sample_dt": float(sample_dt),
        "wall_time": wall,
        "machine": machine_info(),
        "note": (
            "timings depend on the machine and its load; the rest is reproducible for a seed "
            "when every planner is stateless (a planner that warm-starts from its previous "
            "solve in the same process depends on which encounters a worker ran before)"
        ),
    }
    info.update(meta or {})
    return CampaignResult(records=records, summary=summary, meta=info)


def summarise_records(
    records: Sequence[Mapping[str, Any]], reference: str | Mapping[str, str] = REFERENCES
) -> dict[str, dict[str, Any]]:
    """A campaign's per-method summary: :func:`~.harness.summarise` plus time percentiles.

    Also for records of several campaigns over the same encounters (methods run apart), so
    that the ratios are taken against the reference methods' records of the same encounters.
    """
    summary = summarise(records, reference=reference)
    for label, s in summary.items():
        rs = [r for r in records if r["method"] == label]
        s["time_percentiles"] = {
            k: _percentiles(r.get(k) for r in rs) for k in ("solve_time", "total_time")
        }
    return summary


# --------------------------------------------------------------------------- sim sweeps
def run_sim_campaign(
    methods: Sequence[str],
    out: str | Path,
    *,
    densities: Sequence[float] | None = None,
    seeds: Sequence[int] = (0, 1, 2),
    config: Any = None,
    workers: int = 1,
    scheduler: Any = None,
    progress: bool = False,
) -> dict[str, Any]:
    """``ptcot bench --suite sim``: closed-loop runs of ``random-airspace`` for every method ×
    density × seed (:mod:`ptcot_opt.sim.sweep`), plus the runs without resolution (method
    ``none``) that DEP needs.

    Each run's record is written to ``out/runs/<key>.json`` atomically as it finishes, and a
    rerun skips every run whose record is there, so an interrupted campaign loses nothing (a
    record made with another configuration is refused, naming the difference). Then
    ``out/summary.json`` (``meta`` and per method and density the statistics over seeds),
    ``out/records.csv`` and ``out/density.png`` (IPR, LoS and DEP against density).
    """
    from ..sim.io import write_json_atomic
    from ..sim.scenario import DENSITY_LEVELS
    from ..sim.sweep import RECORD_KEYS, RunSpec, SweepConfig, density_figure, run_key, run_one
    from ..sim.sweep import summarise as summarise_sweep

    cfg = SweepConfig() if config is None else config
    levels = [float(d) for d in (DENSITY_LEVELS if densities is None else densities)]
    for d in levels:
        if not (math.isfinite(d) and d > 0.0):
            raise ScenarioError(f"densities: must be > 0, got {d}")
    seed_list = [int(x) for x in seeds]
    if not levels or not seed_list or any(x < 0 for x in seed_list):
        raise ScenarioError("seeds: need at least one density and one seed >= 0")
    specs: list[tuple[str, str, dict[str, Any]]] = [("none", "none", {})]
    for m in methods:
        spec = ("none", "none", {}) if m.strip() == "none" else parse_method(m)
        if spec[0] not in [x[0] for x in specs]:
            specs.append(spec)
    root = Path(out)
    runs = make_dir(root / "runs")
    want = cfg.as_dict()
    order: list[str] = []
    done: dict[str, dict[str, Any]] = {}
    tasks: list[tuple[int, Any, Any]] = []
    for label, name, opts in specs:
        for d in levels:
            for sd in seed_list:
                key = run_key(label, d, sd)
                order.append(key)
                path = runs / f"{key}.json"
                if path.exists():
                    try:
                        rec = json.loads(path.read_text(encoding="utf-8"))
                    except (OSError, ValueError) as exc:
                        raise ScenarioError(f"out: cannot read {path} ({exc})") from None
                    # a field added since the record was made had its default then
                    had = {**SweepConfig().as_dict(), **(rec.get("config") or {})}
                    if had != want or rec.get("options") != opts:
                        raise ScenarioError(
                            f"out: {path} was made with another configuration "
                            f"({rec.get('config')}, options {rec.get('options')}; now {want}, "
                            f"options {opts}): use another directory"
                        )
                    done[key] = rec
                    continue
                tasks.append((len(tasks), RunSpec(label, name, opts, d, sd), cfg))

    def save(i: int, rec: Any) -> None:
        write_json_atomic(runs / f"{rec['key']}.json", rec)

    bar = progress_bar(len(tasks), progress and bool(tasks), unit="run")
    t0 = time.perf_counter()
    results: dict[int, Any] = {}
    try:
        if tasks:
            results = _run_tasks(tasks, workers=workers, scheduler=scheduler, bar=bar,
                                 per_task=1, fn=run_one, on_result=save)  # fmt: skip
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t0
    fresh = {rec["key"]: rec for rec in results.values()}
    records = [done[k] if k in done else fresh[k] for k in order]
    summary = summarise_sweep(records)
    meta = {
        "suite": "sim",
        "scenario": "random-airspace",
        "methods": [x[0] for x in specs],
        "densities": levels,
        "seeds": seed_list,
        "config": want,
        "runs": len(order),
        "ran": len(tasks),
        "reused": len(done),
        "workers": None if scheduler is not None else workers,
        "scheduler": scheduler_name(scheduler),
        "wall_time": wall,
        "machine": machine_info(),
        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
    }
    doc = {"meta": meta, "methods": summary["methods"]}
    write_json_atomic(root / "summary.json", doc)
    from ..sim.io import write_text_atomic

    csv_text = records_csv(summary["runs"], [*RECORD_KEYS, "dep", "secondary"], lineterminator="\n")
    write_text_atomic(root / "records.csv", csv_text)
    density_figure(summary).savefig(root / "density.png", dpi=120)
    return {**doc, "records": summary["runs"]}


def _format_sim(doc: Mapping[str, Any]) -> str:
    head = (
        f"{'method':<24} {'density':>8} {'IPR':>6} {'LoS':>6} {'DEP':>6} {'2nd':>6} {'conf':>6} "
        f"{'plans':>7}"
    )
    lines = [head, "-" * len(head)]
    for m, per in doc["methods"].items():
        for d, st in per.items():
            lines.append(
                f"{m:<24} {d:>8} {_fmt(st['ipr']['mean'], '.2f'):>6} "
                f"{_fmt(st['los']['mean'], '.1f'):>6} {_fmt(st['dep']['mean'], '.2f'):>6} "
                f"{_fmt(st['secondary']['mean'], '.1f'):>6} "
                f"{_fmt(st['conflicts']['mean'], '.1f'):>6} {_fmt(st['plans']['mean'], '.0f'):>7}"
            )
    meta = doc["meta"]
    lines.append(
        f"{meta['runs']} runs ({meta['ran']} run now, {meta['reused']} reused), "
        f"wall {meta['wall_time']:.1f} s; means over seeds {meta['seeds']}"
    )
    return "\n".join(lines)


def _run_sim_cli(args: argparse.Namespace) -> int:
    from ..sim.sweep import SweepConfig

    if args.out is None:
        raise ScenarioError("--out: the sim suite saves each run there as it finishes; give one")
    methods = args.methods or ["none", "mvp", "thesis", "qp-speed", "nlp-path"]
    for m in methods:
        if m.strip() != "none":
            parse_method(m)  # an unknown method or option fails before any output
    cfg = SweepConfig(
        n=40 if args.n is None else args.n,
        duration=args.duration,
        cd_dt=args.cd_dt,
        lookahead=args.lookahead,
        predict=args.predict,
        cooperation=None if args.cooperation == "auto" else args.cooperation,
        warm_replan=not args.cold_replan,
        resofach=args.resofach,
        replan_dt=args.replan_dt,
        fallback=args.fallback,
        rounds=args.rounds,
    )
    client = None if args.scheduler is None else _connect_flag(args.scheduler)
    print(
        f"... sim sweep: {len(methods)} methods × {len(args.densities or ()) or 5} densities × "
        f"{len(args.seeds)} seeds of random-airspace with {cfg.n} aircraft",
        file=sys.stderr,
        flush=True,
    )
    try:
        doc = run_sim_campaign(
            methods,
            args.out,
            densities=args.densities,
            seeds=args.seeds,
            config=cfg,
            workers=args.workers,
            scheduler=client,
            progress=True,
        )
    finally:
        if client is not None:
            client.close()
    print(_format_sim(doc))
    for name in ("summary.json", "records.csv", "density.png", "runs/"):
        print(f"wrote {Path(args.out) / name}")
    return 0


# --------------------------------------------------------------------------- suites
def load_campaign_suite(
    suite: str, *, n: int | None = None, seed: int = 0, radius: float | None = None
) -> tuple[list[Situation], dict[str, Any]]:
    """The encounters of ``ptcot bench --suite`` and a description for summary.json.

    ``random`` (``n`` encounters, default 100, constant-velocity intruders), ``random-acc``
    (accelerating intruders), ``random-multi`` / ``random-multi-acc`` (``n`` situations of 2-5
    intruders), any named suite of :func:`~ptcot_opt.scenarios.load_suite` (``thesis``,
    ``thesis-all``, ``super-N``, ``zones``), or a path (a TOML or ``.daa`` file or a directory
    of them; ``.daa`` needs ``radius``).
    """
    encs: list[Situation]
    if suite in ("random", "random-acc", "random-multi", "random-multi-acc"):
        count = 100 if n is None else n
        acc = suite.endswith("-acc")
        if suite.startswith("random-multi"):
            encs = list(random_multi(count, seed, accelerating=acc))
        else:
            encs = list(random_suite(count, seed, accelerating=acc))
        desc = {"suite": suite, "n": count, "seed": seed, "generator": "ptcot_opt.suites"}
        return encs, desc
    encs = scenarios.load_suite(suite, radius=radius)
    if n is not None:
        if n < 1:
            raise ScenarioError(f"n: expected >= 1, got {n}")
        encs = encs[:n]
    return encs, {"suite": suite, "n": len(encs), "radius": radius}


# --------------------------------------------------------------------------- output
def _fmt(x: Any, spec: str = ".3g") -> str:
    return "-" if x is None else format(x, spec)


def format_summary(summary: Mapping[str, Mapping[str, Any]], meta: Mapping[str, Any]) -> str:
    """One line per method: success, violations, false_safe, ratios, times."""
    head = (
        f"{'method':<28} {'n':>5} {'success':>8} {'viol.':>6} {'false_safe':>10} "
        f"{'xtrack/tp':>9} {'path/tp':>8} {'dv/ts':>6} {'path/th':>8} {'dv/th':>6} "
        f"{'clear p50':>9} {'solve p50':>10} {'p95':>8} "
        f"{'total p50':>10} {'p95':>8}  statuses"
    )
    lines = [head, "-" * len(head)]
    for m, s in summary.items():
        r = s["ratios"]
        tp = s["time_percentiles"]
        lines.append(
            f"{m:<28} {s['n']:>5} {_fmt(s['success_rate'], '.1%'):>8} {s['violations']:>6} "
            f"{s['false_safe']:>10} {_fmt(r['cross_track_ratio']['median']):>9} "
            f"{_fmt(r['path_length_ratio']['median']):>8} "
            f"{_fmt(r['speed_change_ratio']['median']):>6} "
            f"{_fmt(r['path_length_ratio_thesis']['median']):>8} "
            f"{_fmt(r['speed_change_ratio_thesis']['median']):>6} "
            f"{_fmt(s['metrics']['min_clearance']['median']):>9} "
            f"{_fmt(tp['solve_time']['p50']):>10} {_fmt(tp['solve_time']['p95']):>8} "
            f"{_fmt(tp['total_time']['p50']):>10} {_fmt(tp['total_time']['p95']):>8}  "
            f"{status_text(s['statuses'])}"
        )
    mach = meta.get("machine", {})
    where = (
        f"scheduler {meta['scheduler']}"
        if meta.get("scheduler")
        else f"{meta.get('workers')} worker(s)"
    )
    lines.append(
        f"{meta.get('n_encounters')} encounters, {where}, wall {meta.get('wall_time', 0):.1f} s; "
        f"{mach.get('cpu', '?')} ({mach.get('cores', '?')} cores), python {mach.get('python')}"
    )
    lines.append(
        "ratios: medians against thesis-position (tp), thesis-speed (ts) and the selection "
        "thesis (th, the pairwise-iterated rule on situations); clear p50: the median minimum "
        "clearance (m) over every hazard, of the successful plans"
    )
    return "\n".join(lines)


def _connect_flag(address: str) -> Any:
    """:func:`connect_scheduler`, its error naming ``--scheduler``."""
    try:
        return connect_scheduler(address)
    except BackendNotFound as exc:
        raise BackendNotFound(f"--{exc}") from None


def run_cli(args: argparse.Namespace) -> int:
    """``ptcot bench --suite random|random-acc|thesis|PATH`` (see :mod:`ptcot_opt.cli.bench`).

    Exit status 1 when some plan claims safety and violates (``false_safe``) or the
    certificate disagrees with the sampling check: both would be bugs.
    """
    if args.suite == "sim":
        return _run_sim_cli(args)
    encs, desc = load_campaign_suite(args.suite, n=args.n, seed=args.seed, radius=args.radius)
    methods = args.methods
    for m in methods or ():
        parse_method(m)  # an unknown method or option fails before any output
    client = None if args.scheduler is None else _connect_flag(args.scheduler)
    say: Callable[[str], None] = lambda msg: print(f"... {msg}", file=sys.stderr, flush=True)  # noqa: E731
    say(
        f"{len(encs)} encounters × {len(methods) if methods else len(available_methods())} "
        f"methods ({'Dask ' + args.scheduler if args.scheduler else f'{args.workers} worker(s)'})"
    )
    try:
        res = run_campaign(
            encs,
            methods,
            workers=args.workers,
            scheduler=client,
            progress=True,
            meta=desc,
        )
    finally:
        if client is not None:
            client.close()
    print(res.table())
    if args.out is not None:
        for p in res.write(args.out):
            print(f"wrote {p}")
    bad = sum(s["false_safe"] + s["crosscheck_failures"] for s in res.summary.values())
    return 1 if bad else 0
