"""The comparison's figures, drawn from a :class:`~.harness.ComparisonTable` (fresh or reloaded).

* :func:`separation_figure` — per encounter, the separation distance against time for every
  method, with the minimum-separation line ``rU + rT`` (built on
  :func:`~ptcot_opt.plotting.plot_separation`).
* :func:`plane_figure` — per encounter, every method's path in the plane with both protective
  circles at that method's time of closest approach (built on
  :func:`~ptcot_opt.plotting.plot_plane`; the first method's control points are labelled).
* :func:`ratio_figure` — one bar chart: each method's deviation ratios (cross-track, extra
  path length, delay) against the reference (``thesis-position``), median with a 10-90 %
  whisker, over the encounters where both plans are certified safe.
* :func:`case_figure` — both per-encounter panels stacked in one figure (the README's).
* :func:`write_figures` — all of them as PNG files into a directory.

Colours follow the method's position in the table, the same in every figure.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from ..planning import Plan
from ..plotting import _COLOURS, plot_plane, plot_separation
from ..situation import Encounter, Situation
from .harness import ComparisonTable, summarise

__all__ = ["case_figure", "plane_figure", "ratio_figure", "separation_figure", "write_figures"]

_KM = 1000.0
_RATIO_LABELS = {
    "cross_track_ratio": "max cross-track",
    "path_length_ratio": "extra path length",
    "delay_ratio": "arrival delay",
}
_RATIO_COLOURS = {
    "cross_track_ratio": "#4c72b0",
    "path_length_ratio": "#dd8452",
    "delay_ratio": "#55a868",
}


def _colour(i: int) -> str:
    return _COLOURS[i % len(_COLOURS)]


def _ordered(plans: Mapping[str, Plan], methods: Sequence[str] | None) -> dict[str, Plan]:
    if methods is None:
        return dict(plans)
    return {m: plans[m] for m in methods if m in plans}


def _separation_axes(ax: Any, encounter: Situation, plans: Mapping[str, Plan]) -> None:
    plot_separation(encounter, plans, ax)
    if not encounter.single:  # several hazards: the clearance panel frames itself
        ax.legend(fontsize=7.5, loc="upper left", bbox_to_anchor=(1.01, 1.0), framealpha=0.9)
        ax.set_title(f"Smallest clearance over every hazard, every method — {encounter.name}")
        return
    R = encounter.required_separation
    # zoom in time on where some curve is below the figure's top (4 R), padded
    t = np.linspace(0.0, encounter.horizon, 3001)
    close = np.zeros_like(t, dtype=bool)
    intr = encounter.intruder_trajectory()
    for tr in [encounter.nominal(), *(p.trajectory for p in plans.values())]:
        close |= np.hypot(*(tr.position(t) - intr.position(t)).T) < 4.0 * R
    if np.any(close):
        lo, hi = float(t[close][0]), float(t[close][-1])
        pad = 0.15 * (hi - lo) + 1.0
        ax.set_xlim(max(0.0, lo - pad), min(encounter.horizon, hi + pad))
    ax.legend(fontsize=7.5, loc="upper left", bbox_to_anchor=(1.01, 1.0), framealpha=0.9)
    ax.set_title(f"Separation distance, every method — {encounter.name}")


def separation_figure(
    encounter: Situation, plans: Mapping[str, Plan], *, size: tuple[float, float] = (11.0, 5.0)
) -> Figure:
    """Separation against time for every method, zoomed on where the plans differ."""
    fig = Figure(figsize=size, layout="constrained")
    _separation_axes(fig.add_subplot(), encounter, plans)
    return fig


def _plane_axes(ax: Any, encounter: Situation, plans: Mapping[str, Plan]) -> float:
    """Draw the plane panel; return the framed data's width / height."""
    if not isinstance(encounter, Encounter):  # every hazard drawn, closest approach to each
        plot_plane(encounter, plans, ax)
        ax.legend(fontsize=7.5, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        x0, x1 = ax.get_xlim()
        y0, y1 = ax.get_ylim()
        return float((x1 - x0) / max(y1 - y0, 1e-9))
    plot_plane(encounter, plans, ax, circles=False)
    labels = [f"{m} path" for m in plans]
    # overlapping paths stay visible: the first method drawn widest, the later ones thinner
    n = len(plans)
    pts: list[np.ndarray] = [encounter.own.p[None, :] / _KM, encounter.goal_point[None, :] / _KM]
    for line in ax.get_lines():
        lab = str(line.get_label())
        if lab in labels:
            k = labels.index(lab)
            line.set_linewidth(5.0 - 3.5 * k / (n - 1) if n > 1 else 2.0)
            line.set_zorder(2.0 + k * 0.01)
            pts.append(np.asarray(line.get_xydata(), dtype=float))
    intr = encounter.intruder_trajectory()
    rU, rT = encounter.own.radius, encounter.intruder.radius
    for i, (m, plan) in enumerate(plans.items()):
        cert = plan.certificate
        if cert is None or not math.isfinite(cert.t_min_separation):
            continue
        col = _colour(i)
        tk = cert.t_min_separation
        pu = plan.trajectory.position(tk) / _KM
        pt = intr.position(tk) / _KM
        ax.add_patch(Circle(tuple(pu), rU / _KM, fill=False, ec=col, lw=1.2, zorder=3))
        ax.add_patch(Circle(tuple(pt), rT / _KM, fill=False, ec=col, lw=1.2, ls="--", zorder=3))
        ax.plot([pu[0], pt[0]], [pu[1], pt[1]], color=col, lw=0.8, ls=":", zorder=3)
        ax.plot(*pu, "o", color=col, ms=4, mec="k", mew=0.5, zorder=4)
        ax.plot(*pt, "v", color=col, ms=4, mec="k", mew=0.5, zorder=4)
        pts.append(np.array([pu - rU / _KM, pu + rU / _KM, pt - rT / _KM, pt + rT / _KM]))
        for line in ax.get_lines():
            if line.get_label() == f"{m} path":
                line.set_label(
                    f"{m} ({plan.status.value}): closest {cert.min_separation:.0f} m at {tk:.1f} s"
                )
    # frame the paths and the circles (the target's path runs on past them)
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = 0.08 * float(np.max(hi - lo)) + 0.5
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.plot([], [], color="k", lw=1.2, label="circles at each method's closest approach:")
    ax.plot([], [], color="k", lw=1.2, label="   UAV solid (o), target dashed (v)")
    ax.legend(fontsize=7.5, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title(f"Paths and protective circles at closest approach — {encounter.name}")
    return float((hi[0] - lo[0] + 2 * pad) / (hi[1] - lo[1] + 2 * pad))


def _plane_size(ratio: float) -> tuple[float, float]:
    """Axes width and height (in) for a panel of data aspect ``ratio``."""
    w_ax = min(10.0, max(4.5, 4.5 * ratio))
    return w_ax, min(7.0, max(3.0, w_ax / ratio))


def plane_figure(encounter: Situation, plans: Mapping[str, Plan]) -> Figure:
    """Paths in the plane; each method's circles at its own closest approach."""
    fig = Figure(figsize=(13.0, 5.2), layout="constrained")
    ratio = _plane_axes(fig.add_subplot(), encounter, plans)
    w_ax, h_ax = _plane_size(ratio)
    fig.set_size_inches(w_ax + 4.8, h_ax + 0.9)  # the legend on the right
    return fig


def case_figure(encounter: Situation, plans: Mapping[str, Plan]) -> Figure:
    """Both panels stacked: separation against time above, the plane below."""
    w_ax, h_ax = 10.0, 4.0
    fig = Figure(figsize=(w_ax + 5.0, 4.8 + h_ax + 1.2), layout="constrained")
    subs: Any = fig.subfigures(2, 1, height_ratios=(4.8, h_ax + 1.2))
    top, bottom = subs[0], subs[1]
    _separation_axes(top.add_subplot(), encounter, plans)
    _plane_axes(bottom.add_subplot(), encounter, plans)
    return fig


def ratio_figure(
    records: Sequence[Mapping[str, Any]],
    *,
    reference: str = "thesis-position",
    methods: Sequence[str] | None = None,
) -> Figure:
    """Median deviation ratios against ``reference`` per method, 10-90 % whiskers."""
    summary = summarise(list(records), reference=dict.fromkeys(_RATIO_LABELS, reference))
    names = [m for m in (methods or list(summary)) if m in summary]
    fig = Figure(figsize=(max(7.0, 1.25 * len(names) + 3.0), 4.8), layout="constrained")
    ax = fig.add_subplot()
    keys = list(_RATIO_LABELS)
    width = 0.8 / len(keys)
    x = np.arange(len(names), dtype=float)
    top, bottom = 1.0, 0.0
    labelled: set[str] = set()
    for j, key in enumerate(keys):
        xs = x - 0.4 + width * (j + 0.5)
        for i, m in enumerate(names):
            st = summary[m]["ratios"][key]
            if st["n"] == 0 or st["median"] is None:
                ax.text(xs[i], 0.02, "no certified pair", ha="center", va="bottom", fontsize=7,
                        rotation=90, color="0.4")  # fmt: skip
                continue
            med, lo, hi = st["median"], st["p10"], st["p90"]
            label = None if key in labelled else _RATIO_LABELS[key]
            labelled.add(key)
            ax.bar(xs[i], med, width * 0.92, color=_RATIO_COLOURS[key], label=label)
            if hi > lo:
                ax.errorbar(xs[i], med, yerr=[[med - lo], [hi - med]], color="k", lw=0.8,
                            capsize=2)  # fmt: skip
            ax.text(xs[i], med, f"{med:.2f}", ha="center", va="bottom" if med >= 0 else "top",
                    fontsize=7)  # fmt: skip
            top = max(top, hi, med)
            bottom = min(bottom, lo, med)
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.set_xticks(x)
    ax.set_xticklabels(
        [f"{m}\n{summary[m]['n']} cases, {_pct(summary[m]['success_rate'])} safe" for m in names],
        fontsize=8,
    )
    # long whiskers are clipped at 3.5 so that the medians stay readable
    ax.set_ylim(
        max(-3.5, 1.15 * bottom - (0.05 if bottom < 0 else 0.0)), min(3.5, 1.15 * top + 0.05)
    )
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_ylabel(f"ratio to {reference} (median, 10-90 %)")
    ax.set_title(f"Deviation against {reference} on the same encounter (certified-safe pairs only)")
    ax.grid(True, axis="y", alpha=0.3)
    if labelled:
        ax.legend(fontsize=8, loc="upper right")
    else:
        ax.text(0.5, 0.5, "no certified pair of plans to compare", transform=ax.transAxes,
                ha="center", va="center", fontsize=9, color="0.4")  # fmt: skip
    return fig


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100.0 * x:.0f}%"


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("_") or "encounter"


def write_figures(
    table: ComparisonTable, directory: str | Path, *, dpi: int = 110, combined: bool = False
) -> list[Path]:
    """Per encounter ``<name>_separation.png`` and ``<name>_plane.png`` (and, with
    ``combined``, both panels in ``<name>.png``), and ``deviation_ratio.png``, into
    ``directory``; returns the paths written."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for enc in table.encounters:
        plans = table.plans_for(enc.name)
        if not plans:
            continue
        slug = _slug(enc.name)
        figs = [
            (f"{slug}_separation.png", separation_figure(enc, plans)),
            (f"{slug}_plane.png", plane_figure(enc, plans)),
        ]
        if combined:
            figs.append((f"{slug}.png", case_figure(enc, plans)))
        for fname, fig in figs:
            path = out / fname
            fig.savefig(path, dpi=dpi)
            written.append(path)
    path = out / "deviation_ratio.png"
    ratio_figure(table.records, methods=table.methods).savefig(path, dpi=dpi)
    written.append(path)
    return written
