"""Figures of a run: the traffic map, the separation of the closest pairs, and an animation.

* :func:`traffic_map`: every flown track, its start and goal, the zones, and each loss of
  separation marked where the pair came closest.
* :func:`separation_figure`: centre distance against time for the closest pairs, with each
  pair's required separation.
* :func:`animate`: an animated GIF of the traffic (matplotlib's Pillow writer).

Drawing samples the exact tracks; the metrics never do. Everything uses matplotlib's
object-oriented API with the Agg canvas (no display needed).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from ..detection import detect
from ..kinematics import Trajectory
from .loop import SimResult
from .metrics import SimMetrics, losses

__all__ = ["animate", "closest_pairs", "separation_figure", "traffic_map", "write_figures"]

_LOS = "#d62728"
_MAX_PAIRS = 500  # conflict pairs whose exact minimum distance the separation figure ranks


def _tracks(result: SimResult) -> list[Trajectory]:
    return result.trajectories()


def _draw_zones(ax: object, result: SimResult) -> None:
    for z in result.scenario.zones:
        if z.kind == "circle":
            (cx, cy), r = z.bounding_circle()
            patch: Circle | Polygon = Circle((cx / 1e3, cy / 1e3), r / 1e3)
        else:
            patch = Polygon(np.asarray(z.vertices) / 1e3, closed=True)
        patch.set(facecolor="#999999", alpha=0.35, edgecolor="#555555")
        ax.add_patch(patch)  # type: ignore[attr-defined]


def _samples(tr: Trajectory, t1: float, n: int = 400) -> np.ndarray:
    ts = np.union1d(np.linspace(0.0, t1, n), tr.t[(tr.t > 0) & (tr.t < t1)])
    return tr.position(ts)


def traffic_map(result: SimResult, metrics: SimMetrics) -> Figure:
    """The tracks (km), starts (dots), goals (crosses), zones and losses of separation."""
    fig = Figure(figsize=(7.5, 7.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    trs = _tracks(result)
    _draw_zones(ax, result)
    label = result.scenario.n <= 30
    for k, (ac, tr) in enumerate(zip(result.scenario.aircraft, trs, strict=True)):
        xy = _samples(tr, float(result.t_leave[k])) / 1e3
        (line,) = ax.plot(xy[:, 0], xy[:, 1], lw=1.0)
        ax.plot(*(np.array(ac.position) / 1e3), "o", ms=3, color=line.get_color())
        ax.plot(*(np.array(ac.goal) / 1e3), "x", ms=4, color=line.get_color())
        if label:
            xy0 = (ac.position[0] / 1e3, ac.position[1] / 1e3)
            ax.annotate(ac.name, xy0, fontsize=7, color=line.get_color())
    for r in metrics.losses:
        pa = trs[r.i].position(r.t_min) / 1e3
        pb = trs[r.j].position(r.t_min) / 1e3
        ax.plot([pa[0], pb[0]], [pa[1], pb[1]], "-", color=_LOS, lw=2.0)
        ax.plot([pa[0], pb[0]], [pa[1], pb[1]], "o", color=_LOS, ms=5, mfc="none")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (km)")
    ax.set_ylabel("y (km)")
    ax.set_title(
        f"{result.scenario.name}, {result.method}: {metrics.conflicts} conflicts, "
        f"{metrics.los} LoS (marked in red at the closest approach)",
        fontsize=9,
    )
    return fig


def closest_pairs(
    result: SimResult, metrics: SimMetrics, k: int = 6
) -> list[tuple[int, int, float, float]]:
    """The ``k`` pairs that came closest: ``(i, j, min distance, separation)``, exact, among
    the pairs that were ever in conflict (the others never came near)."""
    trs = _tracks(result)
    radii = [a.radius for a in result.scenario.aircraft]
    rows = []
    for i, j in metrics.conflict_pairs[:_MAX_PAIRS]:
        H = float(min(result.t_leave[i], result.t_leave[j]))
        if H <= 0.0:
            continue
        sep = radii[i] + radii[j]
        c = detect(trs[i], trs[j], H, separation=sep)
        rows.append((i, j, c.min_separation, sep))
    rows.sort(key=lambda r: r[2] / r[3])
    return rows[:k]


def separation_figure(result: SimResult, metrics: SimMetrics, k: int = 6) -> Figure:
    """Centre distance against time of the ``k`` closest pairs (dashed: their ``r_i + r_j``)."""
    fig = Figure(figsize=(8.0, 4.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    trs = _tracks(result)
    names = [a.name for a in result.scenario.aircraft]
    pairs = closest_pairs(result, metrics, k)
    for i, j, dmin, sep in pairs:
        H = float(min(result.t_leave[i], result.t_leave[j]))
        ts = np.linspace(0.0, H, 800)
        d = np.hypot(*(trs[i].position(ts) - trs[j].position(ts)).T)
        (line,) = ax.plot(ts, d / 1e3, lw=1.2, label=f"{names[i]}-{names[j]} (min {dmin:.0f} m)")
        ax.axhline(sep / 1e3, ls="--", lw=0.8, color=line.get_color())
    if not pairs:
        ax.text(0.5, 0.5, "no pair was ever in conflict", ha="center", transform=ax.transAxes)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("distance (km)")
    ax.set_ylim(bottom=0.0)
    top = max((4.0 * sep for *_, sep in pairs), default=10_000.0) / 1e3
    ax.set_ylim(0.0, top)
    ax.set_title(f"{result.scenario.name}, {result.method}: the closest pairs", fontsize=9)
    if pairs:
        ax.legend(fontsize=7, loc="upper right")
    return fig


def animate(
    result: SimResult,
    path: str | Path,
    metrics: SimMetrics | None = None,
    *,
    fps: int = 10,
    frames: int = 120,
    dpi: int = 80,
) -> Path:
    """An animated GIF of the run (``frames`` images at ``fps``): protective circles (red
    while in a loss of separation), short trails, the zones. Drawn with matplotlib's Agg
    canvas and assembled with Pillow."""
    from PIL import Image

    trs = _tracks(result)
    n = len(trs)
    T = max(result.duration, 1e-9)
    times = np.linspace(0.0, T, max(2, int(frames)))
    pos = np.stack([tr.position(times) for tr in trs]) / 1e3  # (n, f, 2)
    alive = times[None, :] <= result.t_leave[:, None]
    radii = np.array([a.radius for a in result.scenario.aircraft]) / 1e3
    los = np.zeros((n, times.size), dtype=bool)
    for r in losses(result) if metrics is None else metrics.losses:
        for lo, hi in r.intervals:
            inside = (times >= lo) & (times <= hi)
            los[r.i] |= inside
            los[r.j] |= inside
    fig = Figure(figsize=(5.0, 5.0), dpi=dpi)  # a fixed layout: an engine per frame is slow
    fig.subplots_adjust(left=0.14, right=0.97, bottom=0.1, top=0.93)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    _draw_zones(ax, result)
    lo_xy = pos.reshape(-1, 2).min(axis=0) - radii.max()
    hi_xy = pos.reshape(-1, 2).max(axis=0) + radii.max()
    ax.set_xlim(lo_xy[0], hi_xy[0])
    ax.set_ylim(lo_xy[1], hi_xy[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (km)")
    ax.set_ylabel("y (km)")
    circles = [Circle((0, 0), radii[k], fill=False, lw=0.8) for k in range(n)]
    for c in circles:
        ax.add_patch(c)
    trails = [ax.plot([], [], lw=0.6, alpha=0.6)[0] for _ in range(n)]
    title = ax.set_title("", fontsize=9)

    def draw(f: int) -> None:
        for k in range(n):
            circles[k].set_visible(bool(alive[k, f]))
            trails[k].set_visible(bool(alive[k, f]))
            circles[k].center = (float(pos[k, f, 0]), float(pos[k, f, 1]))
            circles[k].set_edgecolor(_LOS if los[k, f] else "#1f77b4")
            a = max(0, f - 15)
            trails[k].set_data(pos[k, a : f + 1, 0], pos[k, a : f + 1, 1])
        title.set_text(f"{result.scenario.name}, {result.method}: t = {times[f]:.0f} s")

    images = []
    for f in range(times.size):  # one draw per frame, straight into Pillow
        draw(f)
        canvas.draw()
        rgba = np.asarray(canvas.buffer_rgba())
        images.append(Image.fromarray(rgba[:, :, :3].copy()).quantize(colors=64))
    out = Path(path)
    images[0].save(
        out,
        save_all=True,
        append_images=images[1:],
        duration=int(1000 / fps),
        loop=0,
        optimize=False,
    )
    return out


def write_figures(
    directory: str | Path, result: SimResult, metrics: SimMetrics, *, gif: bool = False
) -> list[Path]:
    """``traffic.png``, ``separation.png`` and, with ``gif``, ``traffic.gif``."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fig in (
        ("traffic.png", traffic_map(result, metrics)),
        ("separation.png", separation_figure(result, metrics)),
    ):
        fig.savefig(out / name, dpi=120)
        paths.append(out / name)
    if gif:
        paths.append(animate(result, out / "traffic.gif", metrics))
    return paths
