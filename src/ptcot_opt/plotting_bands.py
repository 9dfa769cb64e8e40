"""DAIDALUS-style pictures of conflict bands (:func:`~ptcot_opt.bands`).

* :func:`plot_track_bands` — a compass rose: red conflict bands and green clear bands on a
  ring, the current track as an arrow, and the resolutions (nearest clear track right and
  left) marked.
* :func:`plot_speed_bands` — a bar from ``v_min`` to ``v_max``, coloured the same way, with the
  current speed and the resolutions (up, down).
* :func:`plot_bands` — both in one figure, optionally saved.
* :func:`plot_bands_timeline` and :func:`plot_bands_history` — bands against time, for a
  ``.daa`` file with several time steps: at each step a column of red and green, the current
  value as a line and the resolutions as markers.

matplotlib's object-oriented API only: works with the Agg backend (no display).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from .conflict_bands import Bands
from .exceptions import ScenarioError

__all__ = [
    "plot_bands",
    "plot_bands_history",
    "plot_bands_timeline",
    "plot_speed_bands",
    "plot_track_bands",
]

CONFLICT = "#d62728"
CLEAR = "#2ca02c"
CURRENT = "#111111"
RESOLUTION = "#1f77b4"
_RING = (0.78, 0.22)  # bottom and height of the compass ring


def _check(b: Bands, kind: str) -> None:
    if not isinstance(b, Bands):
        raise ScenarioError(f"bands: expected Bands, got {type(b).__name__}")
    if b.kind != kind:
        raise ScenarioError(f"bands: expected {kind} bands, got {b.kind} bands")


def _mode(b: Bands) -> str:
    return f"{'kinematic' if b.kinematic else 'instantaneous'}, look-ahead {b.lookahead:g} s"


def plot_track_bands(b: Bands, ax: Axes | None = None, *, title: str | None = None) -> Axes:
    """The compass rose of track bands (north up, clockwise). ``ax`` must be polar."""
    _check(b, "track")
    if ax is None:
        fig = Figure(figsize=(5.2, 5.2), layout="constrained")
        ax = fig.add_subplot(projection="polar")
    if getattr(ax, "name", "") != "polar":
        raise ScenarioError("ax: track bands need a polar axes (projection='polar')")
    ax.set_theta_zero_location("N")  # type: ignore[attr-defined]
    ax.set_theta_direction(-1)  # type: ignore[attr-defined]
    bottom, height = _RING
    layers = ((b.clear, CLEAR, "clear"), (b.conflict, CONFLICT, "conflict"))
    for intervals, colour, label in layers:
        for k, (lo, hi) in enumerate(intervals):
            w = math.radians(hi - lo)
            ax.bar(
                math.radians(lo), height, width=w, bottom=bottom, align="edge", color=colour,
                edgecolor="none", alpha=0.85, label=label if k == 0 else None,
            )  # fmt: skip
    cur = math.radians(b.current)
    ax.annotate(
        "", xy=(cur, bottom + height), xytext=(cur, 0.0),
        arrowprops={"arrowstyle": "-|>", "color": CURRENT, "lw": 2.0},
    )  # fmt: skip
    ax.plot([], [], color=CURRENT, lw=2.0, label=f"current track {b.current:.1f}°")
    for direction in ("right", "left"):
        r = b.resolution(direction)
        if math.isfinite(r):
            ax.plot(
                [math.radians(r)], [bottom + height + 0.06], marker="o", color=RESOLUTION,
                ms=7, mec="k", mew=0.6, clip_on=False,
            )  # fmt: skip
            ax.annotate(
                f"{direction} {r:.2f}°", xy=(math.radians(r), bottom + height + 0.06),
                xytext=(math.radians(r), bottom + height + 0.3), ha="center", va="center",
                fontsize=8,
                color=RESOLUTION, annotation_clip=False,
            )  # fmt: skip
    ax.set_ylim(0.0, bottom + height + 0.08)
    ax.set_yticks([])
    ax.set_xticks(np.radians(np.arange(0, 360, 30)))
    ax.set_xticklabels(["N", "30", "60", "E", "120", "150", "S", "210", "240", "W", "300", "330"])
    now = "conflict now" if b.conflict_now else "no conflict now"
    ax.set_title(title or f"Track bands at t={b.t:g} s ({now})\n{_mode(b)}", fontsize=10)
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, -0.16), ncol=3, fontsize=8, frameon=False)
    return ax


def plot_speed_bands(b: Bands, ax: Axes | None = None, *, title: str | None = None) -> Axes:
    """The speed bar: bands between ``v_min`` and ``v_max`` (m/s)."""
    _check(b, "speed")
    if ax is None:
        fig = Figure(figsize=(6.5, 2.3), layout="constrained")
        ax = fig.add_subplot()
    lo_r, hi_r = b.range
    layers = ((b.clear, CLEAR, "clear"), (b.conflict, CONFLICT, "conflict"))
    for intervals, colour, label in layers:
        for k, (lo, hi) in enumerate(intervals):
            ax.add_patch(
                Rectangle((lo, 0.0), hi - lo, 1.0, color=colour, alpha=0.85, lw=0,
                          label=label if k == 0 else None)
            )  # fmt: skip
    ax.axvline(b.current, color=CURRENT, lw=2.0, label=f"current speed {b.current:.1f} m/s")
    for direction in ("up", "down"):
        r = b.resolution(direction)
        if math.isfinite(r):
            ax.plot([r], [1.12], marker="v", color=RESOLUTION, ms=8, mec="k", mew=0.6,
                    clip_on=False)  # fmt: skip
            ax.annotate(f"{direction} {r:.2f}", xy=(r, 1.15), xytext=(r, 1.3), ha="center",
                        fontsize=8, color=RESOLUTION, annotation_clip=False)  # fmt: skip
    pad = 0.02 * (hi_r - lo_r)
    ax.set_xlim(min(lo_r, b.current) - pad, max(hi_r, b.current) + pad)
    ax.set_ylim(0.0, 1.5)
    ax.set_yticks([])
    ax.set_xlabel("ground speed (m/s)")
    now = "conflict now" if b.conflict_now else "no conflict now"
    ax.set_title(title or f"Speed bands at t={b.t:g} s ({now})\n{_mode(b)}", fontsize=10)
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False)
    return ax


def plot_bands(
    track: Bands | None = None,
    speed: Bands | None = None,
    path: str | Path | None = None,
    *,
    title: str | None = None,
    dpi: int = 120,
) -> Figure:
    """A figure with the compass rose and/or the speed bar; saved to ``path`` if given."""
    if track is None and speed is None:
        raise ScenarioError("bands: give track bands, speed bands or both")
    if track is not None and speed is not None:
        fig = Figure(figsize=(6.2, 8.0), layout="constrained")
        gs = fig.add_gridspec(2, 1, height_ratios=[4.0, 1.5])
        plot_track_bands(track, fig.add_subplot(gs[0], projection="polar"))
        plot_speed_bands(speed, fig.add_subplot(gs[1]))
    elif track is not None:
        fig = Figure(figsize=(5.4, 5.6), layout="constrained")
        plot_track_bands(track, fig.add_subplot(projection="polar"))
    elif speed is not None:
        fig = Figure(figsize=(6.8, 2.5), layout="constrained")
        plot_speed_bands(speed, fig.add_subplot())
    if title:
        fig.suptitle(title, fontsize=11)
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig


def plot_bands_timeline(
    times: Sequence[float], bands: Sequence[Bands], ax: Axes | None = None
) -> Axes:
    """Bands against time: at each time step a column of conflict (red) and clear (green)
    values, the current value (line) and the resolutions (markers)."""
    if len(times) != len(bands) or not bands:
        raise ScenarioError("bands: expected one Bands per time, and at least one")
    kind = bands[0].kind
    for b in bands:
        _check(b, kind)
    if ax is None:
        fig = Figure(figsize=(8.0, 4.2), layout="constrained")
        ax = fig.add_subplot()
    t = np.asarray(times, dtype=float)
    order = np.argsort(t)
    t = t[order]
    bs = [bands[i] for i in order]
    if t.size > 1:
        gaps = np.diff(t)
        half = 0.5 * np.concatenate([[gaps[0]], np.minimum(gaps[:-1], gaps[1:]), [gaps[-1]]])
    else:
        half = np.array([0.5])
    used: set[str] = set()
    for ti, hw, b in zip(t, half, bs, strict=True):
        layers = ((b.clear, CLEAR, "clear"), (b.conflict, CONFLICT, "conflict"))
        for intervals, colour, label in layers:
            for lo, hi in intervals:
                ax.add_patch(
                    Rectangle((ti - hw, lo), 2 * hw, hi - lo, color=colour, alpha=0.8, lw=0,
                              label=None if label in used else label)
                )  # fmt: skip
                used.add(label)
    cur = np.array([b.current for b in bs])
    ax.plot(t, cur, color=CURRENT, lw=1.8, marker=".", label="current")
    ways = ("right", "left") if kind == "track" else ("up", "down")
    for direction, marker in zip(ways, ("^", "v"), strict=True):
        r = np.array([b.resolution(direction) for b in bs])
        ok = np.isfinite(r)
        if ok.any():
            ax.plot(t[ok], r[ok], ls="none", marker=marker, color=RESOLUTION, ms=5, mec="k",
                    mew=0.4, label=f"resolution {direction}")  # fmt: skip
    ax.set_xlim(t[0] - half[0], t[-1] + half[-1])
    if kind == "track":
        ax.set_ylim(0.0, 360.0)
        ax.set_yticks(np.arange(0, 361, 45))
        ax.set_ylabel("track (deg, clockwise from north)")
    else:
        lo_r = min(b.range[0] for b in bs)
        hi_r = max(b.range[1] for b in bs)
        ax.set_ylim(lo_r, hi_r)
        ax.set_ylabel("ground speed (m/s)")
    ax.set_xlabel("time (s)")
    ax.set_title(f"{kind.capitalize()} bands against time ({_mode(bs[0])})", fontsize=10)
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False)
    return ax


def plot_bands_history(
    times: Sequence[float],
    track: Sequence[Bands] | None = None,
    speed: Sequence[Bands] | None = None,
    path: str | Path | None = None,
    *,
    title: str | None = None,
    dpi: int = 120,
) -> Figure:
    """Track and/or speed bands against time in one figure; saved to ``path`` if given."""
    panels = [x for x in (track, speed) if x is not None]
    if not panels:
        raise ScenarioError("bands: give track bands, speed bands or both")
    fig = Figure(figsize=(9.0, 3.6 * len(panels)), layout="constrained")
    for k, seq in enumerate(panels):
        plot_bands_timeline(times, seq, fig.add_subplot(len(panels), 1, k + 1))
    if title:
        fig.suptitle(title, fontsize=11)
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig
