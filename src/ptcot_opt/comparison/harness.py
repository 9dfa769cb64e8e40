"""The comparison harness: encounters × methods → one tidy table of records and plans.

The interface (the benchmark campaigns build on it):

* :func:`run_one` ``(encounter, method, *, limits=None, options=None) -> (record, plan)``. One
  :func:`~ptcot_opt.avoid` call and its metrics. A bad method name raises
  :class:`~ptcot_opt.exceptions.BackendNotFound` and a bad option
  :class:`~ptcot_opt.exceptions.FormulationError`, before any work; a planner that fails is a
  status in the record (``solver-error``, ``infeasible``, ...), never an exception.
* :func:`compare` ``(encounters, methods=None, limits=None, *, progress=False, options=None)
  -> ComparisonTable``. Every method of ``methods`` (default: every method of
  :func:`~ptcot_opt.available_methods`) on every encounter, encounter by encounter.
* :func:`summarise` ``(records, reference=REFERENCES) -> {method: summary}``.
* :class:`ComparisonTable`: ``records`` (list of dicts), ``plans`` (``{(encounter, method):
  Plan}``), ``encounters``; ``.write(dir)`` and :func:`load_results` ``(dir)``.

Records
-------
A record is a flat dict: ``encounter`` (its name), ``method``, ``status`` (the
:class:`~ptcot_opt.Status` value), ``safe`` (certified safe: a safe status and an ``ok``
certificate), ``message``, ``options`` (JSON text of the options passed), every field of
:func:`~.metrics.plan_metrics`, and the per-encounter ratios against the reference methods
(``cross_track_ratio``, ``path_length_ratio``, ``delay_ratio`` against ``thesis-position``,
``speed_change_ratio`` against ``thesis-speed``, and ``path_length_ratio_thesis``,
``delay_ratio_thesis``, ``speed_change_ratio_thesis`` against ``thesis``, the selection that
iterates the thesis's commands pairwise on a situation; None when the reference is absent,
its value is 0, or either plan is not certified safe). Values are JSON scalars (float, int,
str, bool, None); non-finite floats are None.

Summaries
---------
Per method: ``n``; ``statuses`` (the count of each status that occurs, in the order of
:class:`~ptcot_opt.Status`: ``optimal`` and ``locally-optimal`` apart); ``successes`` and
``success_rate`` (plans certified safe: a safe status, i.e. optimal, locally-optimal, feasible
or no-conflict, with an ``ok`` certificate; ``not-found``, ``infeasible``, ``uncertified`` and
``solver-error`` are not successes); ``violations`` (flown plans of *any* status whose sampled
separation falls below ``rU + rT``: the metric ``violates``); ``false_safe`` (plans whose
status claims safety that violate: must be 0);
``crosscheck_failures`` (certificate and sampling disagree: must be 0); ``instantaneous`` (plans
with instantaneous turns); ``metrics``: per numeric metric ``{n, median, p10, p90, min,
max}`` over the certified-safe plans; ``ratios``: the same for each ratio; ``time``: median,
p90 and the shifted geometric mean (shift 10 ms) of ``total_time`` over all plans.

Files (``ComparisonTable.write``)
---------------------------------
``results.json`` (the list of records), ``results.csv`` (the same table), ``plans.json``
(``{"format": "ptcot-plans/1", "encounters": [{"name", "toml"}], "plans": [...]}``: every
plan's status, message, method, objective, stats, manoeuvre (as a dict, plus its key times and
control points) and trajectory arrays ``t``, ``p``, ``v``, ``a``, with an infinite last
breakpoint written as ``"inf"``), and ``summary.json`` (the summaries and the machine). No
pickles: :func:`load_results` rebuilds the encounters, the trajectories and the certificates
(re-verified exactly) from these files.
"""

from __future__ import annotations

import json
import math
import sys
import time
import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import BackendNotFound, FormulationError, PtcotError, ScenarioError
from ..io.files import make_dir, records_csv
from ..kinematics import Trajectory
from ..planning import (
    Manoeuvre,
    NoManoeuvre,
    Plan,
    Planner,
    SolveStats,
    Status,
    available_methods,
    avoid,
    certify,
    check_options,
    get_planner,
)
from ..scenarios import dump_toml, encounter_from_dict
from ..situation import Limits, Situation
from .machine import machine_info
from .metrics import METRICS, check_sampling, plan_metrics

__all__ = [
    "RATIOS",
    "RATIO_FLOOR",
    "REFERENCES",
    "STATUS_ORDER",
    "ComparisonTable",
    "SavedManoeuvre",
    "compare",
    "is_success",
    "load_results",
    "plan_from_dict",
    "plan_to_dict",
    "run_one",
    "status_counts",
    "summarise",
]

Record = dict[str, Any]

# ratio field -> (metric, default reference method)
RATIOS: dict[str, tuple[str, str]] = {
    "cross_track_ratio": ("max_cross_track", "thesis-position"),
    "path_length_ratio": ("extra_path_length", "thesis-position"),
    "delay_ratio": ("delay", "thesis-position"),
    "speed_change_ratio": ("peak_speed_change", "thesis-speed"),
    # against the thesis's selection, the pairwise-iterated rule on situations
    "path_length_ratio_thesis": ("extra_path_length", "thesis"),
    "delay_ratio_thesis": ("delay", "thesis"),
    "speed_change_ratio_thesis": ("peak_speed_change", "thesis"),
}
REFERENCES: dict[str, str] = {k: ref for k, (_, ref) in RATIOS.items()}
RATIO_FLOOR: dict[str, float] = {
    "max_cross_track": 1e-3,  # m
    "extra_path_length": 1e-3,  # m
    "delay": 1e-3,  # s
    "peak_speed_change": 1e-6,  # m/s
}
"""A reference value at or below this is no deviation: the ratio to it is None."""
PLANS_FORMAT = "ptcot-plans/1"
_SHIFT = 0.01  # s, shifted geometric mean of times


# --------------------------------------------------------------------------- one run
def _method_name(method: str | Planner) -> str:
    return method if isinstance(method, str) else str(getattr(method, "name", "planner"))


def _clean(x: Any) -> Any:
    """JSON scalar: numpy scalars to Python, non-finite floats to None."""
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def run_one(
    encounter: Situation,
    method: str | Planner,
    *,
    limits: Limits | None = None,
    options: Mapping[str, Any] | None = None,
    sample_dt: float = 0.05,
) -> tuple[Record, Plan]:
    """Plan ``encounter`` with ``method`` and measure the flown plan: ``(record, plan)``.

    Raises :class:`BackendNotFound` (unknown method), :class:`FormulationError` (unknown
    option) or :class:`ScenarioError` (bad encounter or limits) before planning, and
    :class:`FormulationError` (prefixed with the method) when the planner rejects the value of
    an option the caller gave (``step="abc"``). Any other failure of the planner, including a
    :class:`~ptcot_opt.exceptions.PtcotError` raised while planning, is a ``solver-error``
    record flying the nominal path.
    """
    if not isinstance(encounter, Situation):
        raise ScenarioError(f"encounter: expected a Situation, got {type(encounter).__name__}")
    if limits is not None and not isinstance(limits, Limits):
        raise ScenarioError(f"limits: expected Limits, got {type(limits).__name__}")
    opts = dict(options or {})
    planner = get_planner(method)
    check_options(planner, opts)
    lim = encounter.limits if limits is None else limits
    t0 = time.perf_counter()
    try:
        plan = avoid(encounter, planner, limits=limits, **opts)
    except PtcotError as exc:  # raised inside the planner: a failure of this run, not of input
        bad = _option_named(exc, opts)
        if bad is not None:  # ... unless it names an option the caller gave: bad input
            raise FormulationError(f"{planner.name}: {exc}") from None
        plan = certify(
            Plan(
                status=Status.SOLVER_ERROR,
                message=f"{type(exc).__name__}: {exc}",
                trajectory=encounter.nominal(),
                manoeuvre=NoManoeuvre(reason="planner raised"),
                certificate=None,
                stats=SolveStats(total_time=time.perf_counter() - t0),
                method=planner.name,
            ),
            encounter,
            lim,
        )
    record: Record = {
        "encounter": encounter.name,
        "method": plan.method or planner.name,
        "status": plan.status.value,
        "safe": plan.safe,
        "message": plan.message,
        "options": json.dumps(opts, sort_keys=True, default=str),
    }
    record.update(plan_metrics(encounter, plan, limits=lim, sample_dt=sample_dt))
    return {k: _clean(v) for k, v in record.items()}, plan


def _option_named(exc: Exception, options: Mapping[str, Any]) -> str | None:
    """The caller's option that a planner's error message starts with (``"step: ..."``)."""
    head = str(exc).split(":", 1)[0].strip()
    return head if head in options else None


# --------------------------------------------------------------------------- ratios
def add_ratios(records: Sequence[Record], reference: str | Mapping[str, str] = REFERENCES) -> None:
    """Set each record's ratio fields against the reference method on the same encounter.

    ``reference`` is a method name used for every ratio, or ``{ratio field: method}``. A ratio
    is None when the reference plan is missing, when its value is not above the metric's
    resolution (:data:`RATIO_FLOOR`: a plan that changes only its speed has an extra path of
    1e-13 m, and a ratio to it would be noise), or when either plan is not certified safe (a
    deviation that bought no safety is not comparable).
    """
    refs = _references(reference)
    by_key = {(r["encounter"], r["method"]): r for r in records}
    for r in records:
        for ratio, (metric, _) in RATIOS.items():
            ref = by_key.get((r["encounter"], refs[ratio]))
            val = None
            if ref is not None and is_success(r) and is_success(ref):
                a, b = r.get(metric), ref.get(metric)
                floor = RATIO_FLOOR.get(metric, 0.0)
                if isinstance(a, (int, float)) and isinstance(b, (int, float)) and b > floor:
                    val = float(a) / float(b)
            r[ratio] = val


def _references(reference: str | Mapping[str, str]) -> dict[str, str]:
    if isinstance(reference, str):
        return dict.fromkeys(RATIOS, reference)
    unknown = sorted(set(reference) - set(RATIOS))
    if unknown:
        raise ScenarioError(f"reference: unknown ratio {unknown[0]!r}; known: {', '.join(RATIOS)}")
    return {**REFERENCES, **dict(reference)}


# --------------------------------------------------------------------------- table
@dataclass
class ComparisonTable:
    """Records (one per encounter × method), their plans and the encounters they ran on."""

    records: list[Record]
    plans: dict[tuple[str, str], Plan]
    encounters: list[Situation]
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def methods(self) -> list[str]:
        out: list[str] = []
        for r in self.records:
            if r["method"] not in out:
                out.append(r["method"])
        return out

    def encounter(self, name: str) -> Situation:
        for e in self.encounters:
            if e.name == name:
                return e
        raise ScenarioError(f"encounter: no encounter named {name!r} in this table")

    def records_for(self, encounter: str) -> list[Record]:
        return [r for r in self.records if r["encounter"] == encounter]

    def plans_for(self, encounter: str) -> dict[str, Plan]:
        """``{method: plan}`` for one encounter, in method order."""
        return {m: self.plans[(encounter, m)] for m in self.methods if (encounter, m) in self.plans}

    def summary(self, reference: str | Mapping[str, str] = REFERENCES) -> dict[str, Any]:
        return summarise(self.records, reference=reference)

    def write(self, directory: str | Path) -> list[Path]:
        """Write results.json, results.csv, plans.json and summary.json; return the paths."""
        out = make_dir(directory)
        paths = [out / n for n in ("results.json", "results.csv", "plans.json", "summary.json")]
        paths[0].write_text(json.dumps(self.records, indent=1, allow_nan=False) + "\n")
        paths[1].write_text(records_csv(self.records), encoding="utf-8", newline="")
        plans = {
            "format": PLANS_FORMAT,
            "encounters": [{"name": e.name, "toml": dump_toml(e)} for e in self.encounters],
            "plans": [
                {"encounter": enc, "method": m, **plan_to_dict(p)}
                for (enc, m), p in self.plans.items()
            ],
        }
        paths[2].write_text(json.dumps(plans, allow_nan=False) + "\n")
        summary = {"meta": self.meta, "methods": self.summary()}
        paths[3].write_text(json.dumps(summary, indent=1, allow_nan=False, default=str) + "\n")
        return paths


# --------------------------------------------------------------------------- plans (JSON)
@dataclass(frozen=True, slots=True)
class SavedManoeuvre(Manoeuvre):
    """A manoeuvre reloaded from ``plans.json``: its dict, key times and control points."""

    kind: str = "none"
    data: Mapping[str, Any] = field(default_factory=dict)
    saved_key_times: Mapping[str, float] = field(default_factory=dict)
    saved_control_points: Mapping[str, tuple[float, float]] = field(default_factory=dict)

    def key_times(self) -> dict[str, float]:
        return {k: float(v) for k, v in self.saved_key_times.items()}

    def control_points(self) -> dict[str, tuple[float, float]]:
        return {k: (float(v[0]), float(v[1])) for k, v in self.saved_control_points.items()}

    def as_dict(self) -> dict[str, Any]:
        return dict(self.data)


def _float_list(a: np.ndarray) -> list[Any]:
    return [("inf" if x > 0 else "-inf") if math.isinf(x) else float(x) for x in a.tolist()]


def _call(obj: Any, name: str) -> dict[str, Any]:
    fn = getattr(obj, name, None)
    return dict(fn()) if callable(fn) else {}


def plan_to_dict(plan: Plan) -> dict[str, Any]:
    """A JSON-ready dict of ``plan`` (the certificate is not stored: it is recomputed)."""
    tr = plan.trajectory
    kt = {k: float(v) for k, v in _call(plan.manoeuvre, "key_times").items()}
    cps = {
        k: [float(v[0]), float(v[1])] for k, v in _call(plan.manoeuvre, "control_points").items()
    }
    manoeuvre = plan.manoeuvre.as_dict()
    return _clean_tree(
        {
            "status": plan.status.value,
            "message": plan.message,
            "plan_method": plan.method,
            "objective": plan.objective,
            "stats": plan.stats.as_dict(),
            "manoeuvre": manoeuvre,
            "key_times": {k: v for k, v in kt.items() if math.isfinite(v)},
            "control_points": {k: v for k, v in cps.items() if all(map(math.isfinite, v))},
            "trajectory": {
                "name": tr.name,
                "t": _float_list(tr.t),
                "p": tr.p.tolist(),
                "v": tr.v.tolist(),
                "a": tr.a.tolist(),
            },
        }
    )


def _clean_tree(x: Any) -> Any:
    if isinstance(x, Mapping):
        return {str(k): _clean_tree(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean_tree(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean_tree(x.tolist())
    return _clean(x)


def plan_from_dict(d: Mapping[str, Any], encounter: Situation) -> Plan:
    """Rebuild a :class:`Plan` saved by :func:`plan_to_dict`; its certificate is recomputed."""
    try:
        tr = d["trajectory"]
        t = np.array([math.inf if x == "inf" else float(x) for x in tr["t"]])
        traj = Trajectory(
            t=t, p=np.array(tr["p"]), v=np.array(tr["v"]), a=np.array(tr["a"]), name=tr["name"]
        )
        st = d.get("stats") or {}
        stats = SolveStats(
            build_time=float(st.get("build_time") or 0.0),
            solve_time=float(st.get("solve_time") or 0.0),
            total_time=float(st.get("total_time") or 0.0),
            iterations=st.get("iterations"),
            backend=str(st.get("backend") or ""),
            raw_status=str(st.get("raw_status") or ""),
            rounds=int(st.get("rounds") or 0),
            extra=st.get("extra") or {},
        )
        man = d.get("manoeuvre") or {}
        manoeuvre = SavedManoeuvre(
            kind=str(man.get("kind", "none")),
            data=man,
            saved_key_times=d.get("key_times") or {},
            saved_control_points={
                k: (float(v[0]), float(v[1])) for k, v in (d.get("control_points") or {}).items()
            },
        )
        plan = Plan(
            status=Status(d["status"]),
            message=str(d.get("message", "")),
            trajectory=traj,
            manoeuvre=manoeuvre,
            certificate=None,
            objective=d.get("objective"),
            stats=stats,
            method=str(d.get("plan_method") or d.get("method") or ""),
        )
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ScenarioError(f"plans: malformed plan record ({type(exc).__name__}: {exc})") from None
    # re-verify: keeps the saved status, attaches the exact certificate
    recert = certify(plan, encounter, encounter.limits)
    return recert.replace(status=plan.status, message=plan.message)


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ScenarioError(
            f"results: missing {str(path)!r} (write it with ptcot compare --out)"
        ) from None
    except UnicodeDecodeError:
        raise ScenarioError(f"results: {str(path)!r} is not a UTF-8 text file") from None
    except json.JSONDecodeError as exc:
        raise ScenarioError(f"results: {str(path)!r} is not valid JSON ({exc})") from None
    except OSError as exc:
        raise ScenarioError(f"results: cannot read {str(path)!r} ({exc.strerror or exc})") from None


def _check_entries(items: Any, where: str, keys: Sequence[str]) -> list[dict[str, Any]]:
    """``items`` is a list of objects, each with string values for ``keys``."""
    if not isinstance(items, list):
        raise ScenarioError(f"{where}: expected a list, got {type(items).__name__}")
    for k, item in enumerate(items):
        if not isinstance(item, dict):
            raise ScenarioError(f"{where}[{k}]: expected an object, got {type(item).__name__}")
        for key in keys:
            if not isinstance(item.get(key), str):
                raise ScenarioError(f"{where}[{k}].{key}: missing, or not a string")
    return items


def load_results(directory: str | Path) -> ComparisonTable:
    """Reload a table written by :meth:`ComparisonTable.write` (records, encounters, plans).

    A missing, unreadable or malformed file raises :class:`ScenarioError` naming the file and
    the entry."""
    root = Path(directory)
    if not root.is_dir():
        raise ScenarioError(f"results: {str(root)!r} is not a directory")
    records = _check_entries(
        _read_json(root / "results.json"), "results.json", ("encounter", "method", "status")
    )
    saved = _read_json(root / "plans.json")
    if not isinstance(saved, dict):
        raise ScenarioError(f"plans.json: expected an object, got {type(saved).__name__}")
    if saved.get("format") != PLANS_FORMAT:
        raise ScenarioError(
            f"plans: unknown format {saved.get('format')!r}, expected {PLANS_FORMAT}"
        )
    if not records:
        raise ScenarioError("results.json: holds no records")
    encounters: list[Situation] = []
    saved_encounters = _check_entries(
        saved.get("encounters"), "plans.json encounters", ("name", "toml")
    )
    for k, e in enumerate(saved_encounters):
        try:
            data = tomllib.loads(e["toml"])
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"plans.json encounters[{k}]: malformed TOML ({exc})") from None
        try:
            encounters.append(encounter_from_dict(data, name=e["name"]))
        except ScenarioError as exc:
            raise ScenarioError(f"plans.json encounters[{k}]: {exc}") from None
    by_name = {e.name: e for e in encounters}
    plans: dict[tuple[str, str], Plan] = {}
    for d in _check_entries(saved.get("plans"), "plans.json plans", ("encounter", "method")):
        enc = by_name.get(d["encounter"])
        if enc is None:
            raise ScenarioError(f"plans: plan for unknown encounter {d['encounter']!r}")
        plans[(enc.name, d["method"])] = plan_from_dict(d, enc)
    meta: dict[str, Any] = {}
    summary = root / "summary.json"
    if summary.exists():
        try:
            doc = json.loads(summary.read_text(encoding="utf-8"))
            meta = doc.get("meta", {}) if isinstance(doc, dict) else {}
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            meta = {}
    return ComparisonTable(records=records, plans=plans, encounters=encounters, meta=meta)


# --------------------------------------------------------------------------- compare
def _unique_names(encounters: Sequence[Situation]) -> list[Situation]:
    out, seen = [], set()
    for k, e in enumerate(encounters):
        if not isinstance(e, Situation):
            raise ScenarioError(f"encounters[{k}]: expected a Situation, got {type(e).__name__}")
        name = e.name or f"encounter-{k + 1}"
        if name in seen:
            name = f"{name}#{k + 1}"
        seen.add(name)
        out.append(e if name == e.name else e.replace(name=name))
    return out


def compare(
    encounters: Iterable[Situation],
    methods: Sequence[str | Planner] | None = None,
    limits: Limits | None = None,
    *,
    progress: bool | Callable[[str], None] = False,
    options: Mapping[str, Mapping[str, Any]] | None = None,
    reference: str | Mapping[str, str] = REFERENCES,
    sample_dt: float = 0.05,
) -> ComparisonTable:
    """Run every method on every encounter and measure each flown plan.

    ``methods=None`` means every method of :func:`available_methods` (so new planners take part
    as they are registered). ``options`` maps a method name to its options. Every method name
    and option is checked (:class:`BackendNotFound`, :class:`FormulationError`) before the
    first plan. ``progress=True`` shows a tqdm bar on stderr; a callable gets one line per run.
    Encounters without a name get ``encounter-<k>`` (names must be unique in a table).
    """
    encs = _unique_names(list(encounters))
    if not encs:
        raise ScenarioError("encounters: need at least one encounter")
    chosen: list[str | Planner] = list(available_methods() if methods is None else methods)
    if not chosen:
        raise BackendNotFound("methods: no method given (and none available)")
    opts = {str(k): dict(v) for k, v in (options or {}).items()}
    planners = [get_planner(m) for m in chosen]
    names = [p.name for p in planners]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ScenarioError(f"methods: {dupes[0]!r} given twice")
    unknown = sorted(set(opts) - set(names))
    if unknown:
        raise ScenarioError(f"options: for {unknown[0]!r}, which is not among the methods")
    for p in planners:
        check_options(p, opts.get(p.name, {}))
    if limits is not None and not isinstance(limits, Limits):
        raise ScenarioError(f"limits: expected Limits, got {type(limits).__name__}")
    for enc in encs:  # before any planning: a grid too fine for a horizon fails now
        sample_dt = check_sampling(enc, sample_dt)
    bar = None
    say: Callable[[str], None] | None = None
    if progress is True:
        from tqdm import tqdm

        bar = tqdm(total=len(encs) * len(planners), file=sys.stderr, unit="plan")
    elif callable(progress):
        say = progress
    records: list[Record] = []
    plans: dict[tuple[str, str], Plan] = {}
    t_start = time.perf_counter()
    for enc in encs:
        for p in planners:
            if bar is not None:
                bar.set_description(f"{enc.name} {p.name}")
            rec, plan = run_one(
                enc, p, limits=limits, options=opts.get(p.name), sample_dt=sample_dt
            )
            records.append(rec)
            plans[(enc.name, rec["method"])] = plan
            if bar is not None:
                bar.update()
            if say is not None:
                say(f"{enc.name} {rec['method']}: {rec['status']} ({rec['total_time']:.2f} s)")
    if bar is not None:
        bar.close()
    add_ratios(records, reference)
    meta = {
        "machine": machine_info(),
        "methods": names,
        "available_methods": available_methods(),
        "options": opts,
        "limits_override": None if limits is None else limits.as_dict(),
        "sample_dt": sample_dt,
        "wall_time": time.perf_counter() - t_start,
    }
    return ComparisonTable(records=records, plans=plans, encounters=encs, meta=meta)


# --------------------------------------------------------------------------- summaries
_CLAIMS_SAFE = {s.value for s in Status if s.safe}
STATUS_ORDER: tuple[str, ...] = tuple(s.value for s in Status)
"""Every status value, in the order summaries and tables list them."""


def status_counts(records: Iterable[Mapping[str, Any]]) -> dict[str, int]:
    """How many records have each status, in :data:`STATUS_ORDER` (unknown values last)."""
    counts: dict[str, int] = {}
    for r in records:
        key = str(r.get("status"))
        counts[key] = counts.get(key, 0) + 1
    rank = {v: k for k, v in enumerate(STATUS_ORDER)}
    return dict(sorted(counts.items(), key=lambda kv: (rank.get(kv[0], len(rank)), kv[0])))


def is_success(record: Mapping[str, Any]) -> bool:
    """A record's plan is certified safe: a status that claims safety and ``safe`` True."""
    return bool(record.get("safe")) and record.get("status") in _CLAIMS_SAFE


def _stats(values: Sequence[float]) -> dict[str, float | int | None]:
    arr = np.array([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if arr.size == 0:
        return {"n": 0, "median": None, "p10": None, "p90": None, "min": None, "max": None}
    p10, med, p90 = np.percentile(arr, [10.0, 50.0, 90.0])
    return {
        "n": int(arr.size),
        "median": float(med),
        "p10": float(p10),
        "p90": float(p90),
        "min": float(arr.min()),
        "max": float(arr.max()),
    }


def _numbers(records: Sequence[Record], key: str) -> list[float]:
    out = []
    for r in records:
        v = r.get(key)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            out.append(float(v))
    return out


def summarise(
    records: Sequence[Mapping[str, Any]], reference: str | Mapping[str, str] = REFERENCES
) -> dict[str, dict[str, Any]]:
    """Per method: success rate, violations, false_safe, metric and ratio statistics, times.

    Ratio fields are (re)computed against ``reference`` first (see :func:`add_ratios`); the
    definitions are in the module docstring and ``benchmarks/README.md``.
    """
    recs = [dict(r) for r in records]
    add_ratios(recs, reference)
    methods: list[str] = []
    for r in recs:
        if r["method"] not in methods:
            methods.append(r["method"])
    out: dict[str, dict[str, Any]] = {}
    for m in methods:
        rs = [r for r in recs if r["method"] == m]
        safe = [r for r in rs if is_success(r)]
        times = np.array(_numbers(rs, "total_time"))
        shgeom = float(np.exp(np.mean(np.log(times + _SHIFT))) - _SHIFT) if times.size else None
        out[m] = {
            "n": len(rs),
            "statuses": status_counts(rs),
            "successes": len(safe),
            "success_rate": len(safe) / len(rs) if rs else None,
            "violations": sum(1 for r in rs if r.get("violates")),
            "false_safe": sum(
                1 for r in rs if r.get("violates") and r.get("status") in _CLAIMS_SAFE
            ),
            "crosscheck_failures": sum(1 for r in rs if r.get("crosscheck_ok") is False),
            "instantaneous": sum(1 for r in rs if (r.get("instantaneous_turns") or 0) > 0),
            "within_limits": sum(1 for r in rs if r.get("within_limits")),
            "metrics": {k: _stats(_numbers(safe, k)) for k in METRICS},
            "ratios": {k: _stats(_numbers(rs, k)) for k in RATIOS},
            "references": _references(reference),
            "time": {
                "median": _stats(list(times))["median"],
                "p90": _stats(list(times))["p90"],
                "shifted_geomean": shgeom,
                "total": float(times.sum()) if times.size else 0.0,
            },
        }
    return out
