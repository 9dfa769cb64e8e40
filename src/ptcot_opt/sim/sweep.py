"""Density sweeps: methods × densities × seeds of ``random-airspace``, as BlueSky's studies plot
IPR, LoS and DEP against traffic density.

A run is :func:`run_one` (a top-level function: campaigns pickle it to local processes or Dask
workers); its record is a flat dict (the run's ``summary.json`` without the nested details,
plus ``density``, ``seed`` and ``key``). :func:`summarise` joins each run with the run
without resolution of the same traffic (method ``none``, same density and seed) for DEP and
aggregates over seeds; :func:`density_figure` draws the three panels. The campaign itself
(parallel runs, one record file per run written as it finishes, resuming) is
:func:`ptcot_opt.comparison.campaign.run_sim_campaign`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .loop import simulate
from .metrics import evaluate
from .scenario import DENSITY_LEVELS, NONE, random_airspace

__all__ = [
    "RECORD_KEYS",
    "SweepConfig",
    "density_figure",
    "run_key",
    "run_one",
    "summarise",
]

RECORD_KEYS = (
    "key", "method", "density", "seed", "n_aircraft", "duration", "conflicts", "los", "ipr",
    "severity", "extra_path_m", "delay_s", "arrived", "plans", "flown_plans", "compute_s",
    "compute_per_plan_s", "wall_s", "loop_ms_per_aircraft_cycle", "mean_density",
    "plans_per_aircraft_hour", "wall_ms_per_cycle",
)  # fmt: skip
"""The columns of a run's record (``dep`` is added by :func:`summarise`)."""


@dataclass(frozen=True, slots=True)
class SweepConfig:
    """What every run of a sweep shares (recorded with each run: a rerun into the same
    directory must use the same configuration)."""

    n: int = 40
    duration: float | None = 900.0
    cd_dt: float = 1.0
    lookahead: float = 300.0
    predict: str = "state"
    cooperation: str | None = None  # None: each method's default_cooperation
    warm_replan: bool = True
    resofach: float | None = None  # None: each method's default_resofach
    replan_dt: float = 0.0
    fallback: str = "none"  # as written: methods joined by + or ,; auto; none
    rounds: int = 0

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    def simulate_options(self) -> dict[str, Any]:
        """The keyword arguments of :func:`~ptcot_opt.sim.simulate` that this configuration
        sets (all its fields but ``n``, which the scenario takes)."""
        out = self.as_dict()
        del out["n"]
        return out


@dataclass(frozen=True, slots=True)
class RunSpec:
    """One run: a method (label, registered name, options) on one density and seed."""

    label: str
    name: str
    options: Mapping[str, Any] = field(default_factory=dict)
    density: float = 100.0
    seed: int = 0


def run_key(label: str, density: float, seed: int) -> str:
    """A file-name-safe key of a run, e.g. ``nlp-path__d100__s2``."""
    safe = re.sub(r"[^A-Za-z0-9_.=-]+", "_", label)
    return f"{safe}__d{density:g}__s{int(seed)}"


def run_one(task: tuple[int, RunSpec, SweepConfig]) -> tuple[int, dict[str, Any]]:
    """Simulate one run and return its record (top level, so that workers can run it)."""
    index, spec, cfg = task
    sc = random_airspace(cfg.n, spec.density, spec.seed)
    res = simulate(sc, spec.name, options=dict(spec.options), **cfg.simulate_options())
    metrics = evaluate(res)
    summary = metrics.summary(res)
    rec = {k: summary.get(k) for k in RECORD_KEYS}
    rec.update(
        key=run_key(spec.label, spec.density, spec.seed),
        method=spec.label,
        density=float(spec.density),
        seed=int(spec.seed),
        statuses=summary["statuses"],
        config=cfg.as_dict(),
        options=dict(spec.options),
        conflict_pairs=[list(p) for p in metrics.conflict_pairs],
    )
    return index, rec


def _stats(values: Sequence[Any]) -> dict[str, float | None]:
    arr = np.array([v for v in values if isinstance(v, (int, float)) and math.isfinite(v)])
    if arr.size == 0:
        return {"mean": None, "min": None, "max": None, "n": 0}
    return {"mean": float(arr.mean()), "min": float(arr.min()), "max": float(arr.max()),
            "n": int(arr.size)}  # fmt: skip


def summarise(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """DEP and the secondary conflicts (the pairs in conflict that were not without
    resolution, :func:`~ptcot_opt.sim.metrics.evaluate`) for every run that has its run
    without resolution, then per method and density the mean, min and max over seeds of IPR,
    LoS, DEP, secondary conflicts, conflicts, severity, cost and work. (A record without
    ``conflict_pairs``, from before they were recorded, has no secondary count.)"""
    base = {(r["density"], r["seed"]): r for r in records if r["method"] == NONE}
    rows: list[dict[str, Any]] = []
    for r in records:
        b = base.get((r["density"], r["seed"]))
        dep = r["conflicts"] / b["conflicts"] - 1.0 if b and b["conflicts"] else None
        secondary = None
        if b is not None and "conflict_pairs" in r and "conflict_pairs" in b:
            before = {tuple(p) for p in b["conflict_pairs"]}
            secondary = sum(tuple(p) not in before for p in r["conflict_pairs"])
        rows.append({**r, "dep": dep, "secondary": secondary})
    out: dict[str, Any] = {}
    methods = list(dict.fromkeys(r["method"] for r in rows))
    densities = sorted({r["density"] for r in rows})
    for m in methods:
        per: dict[str, Any] = {}
        for d in densities:
            rs = [r for r in rows if r["method"] == m and r["density"] == d]
            if not rs:
                continue
            per[f"{d:g}"] = {
                k: _stats([r[k] for r in rs])
                for k in ("ipr", "los", "dep", "secondary", "conflicts", "severity", "extra_path_m",
                          "delay_s", "plans", "compute_per_plan_s", "wall_s")
            }  # fmt: skip
        out[m] = per
    return {"runs": rows, "methods": out}


_PANELS = (("ipr", "IPR"), ("los", "LoS (pairs)"), ("dep", "DEP"))


def density_figure(summary: Mapping[str, Any]) -> Figure:
    """IPR, LoS and DEP against density, one line per method (mean over seeds, the bar from
    the lowest to the highest seed)."""
    fig = Figure(figsize=(12.0, 3.8), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3)
    n_methods = len(summary["methods"])
    for ax, (key, title) in zip(axes, _PANELS, strict=True):
        for k, (m, per) in enumerate(summary["methods"].items()):
            # methods side by side around each level (a log axis: a factor), so that equal
            # values (IPR 1, no LoS) do not hide each other
            shift = 1.0 + 0.04 * (k - (n_methods - 1) / 2)
            xs, ys, lo, hi = [], [], [], []
            for d, st in per.items():
                s = st[key]
                if s["mean"] is None:
                    continue
                xs.append(float(d) * shift)
                ys.append(s["mean"])
                lo.append(s["mean"] - s["min"])
                hi.append(s["max"] - s["mean"])
            if xs:
                ax.errorbar(xs, ys, yerr=[lo, hi], marker="o", ms=4, capsize=3, label=m)
        ax.set_xlabel("density (aircraft per 10,000 NM²)")
        ax.set_title(title)
        ax.set_xscale("log")
        ax.set_xticks(list(DENSITY_LEVELS), [f"{d:g}" for d in DENSITY_LEVELS])
        ax.minorticks_off()  # the log axis's minor labels overlap the levels' labels
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    return fig
