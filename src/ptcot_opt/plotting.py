"""The thesis's figures: separation against time and the manoeuvre in the plane.

* :func:`plot_separation` — separation distance against time for the nominal flight and each
  plan, with the minimum-separation line ``rU + rT`` (Figs 5.1a-5.11a).
* :func:`plot_plane` — the paths, the protective circles at the key times and the labelled
  control points (Figs 5.1b-5.11b, 4.13 and 5.12 for the B-spline).
* :func:`plot_plan` — both panels in one figure, optionally saved (``speed=True`` adds the
  speed panel).
* :func:`plot_speed_profile` — speed against time for the nominal flight and each plan, with
  the ``v_min``/``v_max`` limits (the speed change command, §4.4, Tables 5.4 and 5.7).
* :func:`plot_heading_sweep` — the separation for several heading changes Δθ (Fig 5.6).

``plans`` may be a :class:`~ptcot_opt.planning.Plan`, a list of plans or a ``{label: plan}``
dict. A manoeuvre that has a ``key_times()`` method (label -> time, as
:class:`~ptcot_opt.planners.rules.position.PositionChange` does) gets its circles drawn at those
times; a ``control_points()`` method (label -> point) gets its points labelled, and a manoeuvre
whose ``approximating`` attribute is true (a curve that only approximates its control points,
like the B-spline) gets its control polygon drawn too. Everything uses
matplotlib's object-oriented API, so it works with the Agg backend (no display needed).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from ._types import FloatArray
from .certify import verify
from .exceptions import ScenarioError
from .hazards import Zone
from .kinematics import Trajectory
from .measures import sampled_clearances as clearances
from .planning import Plan
from .situation import Encounter, Limits, Situation

__all__ = [
    "as_plan_dict",
    "clearances",
    "plot_heading_sweep",
    "plot_plan",
    "plot_plane",
    "plot_separation",
    "plot_speed_profile",
    "separation",
]

PlansLike = Plan | Sequence[Plan] | Mapping[str, Plan] | None

_COLOURS = ("#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf",
            "#bcbd22", "#393b79")  # fmt: skip
_TIME_COLOURS = ("#4daf4a", "#377eb8", "#984ea3", "#ff7f00", "#a65628", "#f781bf", "#999999")
_NOMINAL = "#7f7f7f"
_TARGET = "#d62728"
_KM = 1000.0


def _xy(p: Any) -> tuple[float, float]:
    """A point (m) as an (x, y) tuple in km."""
    q = np.asarray(p, dtype=float)
    return (float(q[0]) / _KM, float(q[1]) / _KM)


def as_plan_dict(plans: PlansLike) -> dict[str, Plan]:
    """Normalise ``plans`` (a Plan, a list of Plans, a dict or None) to ``{label: Plan}``."""
    if plans is None:
        return {}
    if isinstance(plans, Plan):
        return {plans.method or "plan": plans}
    if isinstance(plans, Mapping):
        out: dict[str, Plan] = {}
        for k, p in plans.items():
            if not isinstance(p, Plan):
                raise ScenarioError(f"plans[{k!r}]: expected a Plan, got {type(p).__name__}")
            out[str(k)] = p
        return out
    if isinstance(plans, Iterable):
        out = {}
        for i, p in enumerate(plans):
            if not isinstance(p, Plan):
                raise ScenarioError(f"plans[{i}]: expected a Plan, got {type(p).__name__}")
            label = p.method or f"plan {i + 1}"
            if label in out:
                label = f"{label} ({i + 1})"
            out[label] = p
        return out
    raise ScenarioError(f"plans: expected a Plan, a list or a dict, got {type(plans).__name__}")


def separation(encounter: Situation, trajectory: Trajectory, t: FloatArray) -> FloatArray:
    """Centre distance (m) between ``trajectory`` and the encounter's intruder at times ``t``."""
    return np.asarray(
        np.hypot(*(trajectory.position(t) - encounter.intruder_trajectory().position(t)).T)
    )


def _finish_time(
    ax: Axes,
    ylabel: str,
    title: str,
    name: str,
    *,
    fontsize: float,
    loc: Literal["upper right", "best"],
) -> Axes:
    """A plot against time: its labels, the title with the situation's name, grid, legend."""
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(f"{title}{f' — {name}' if name else ''}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=fontsize, loc=loc)
    return ax


def _finish_plane(ax: Axes, title: str, name: str) -> Axes:
    """A plot in the plane: equal axes in km, the title with the situation's name, grid,
    legend."""
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (km)")
    ax.set_ylabel("y (km)")
    ax.set_title(f"{title}{f' — {name}' if name else ''}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best", framealpha=0.85)
    return ax


def _plot_clearance(
    situation: Situation,
    pd: Mapping[str, Plan],
    ax: Axes,
    *,
    n: int,
    nominal: bool,
    ymax: float | str | None,
) -> Axes:
    """Several hazards: the smallest clearance over all hazards against time, per plan, with
    each plan's exact minimum per hazard marked (from its certificate)."""
    t = _times(situation, [p.trajectory for p in pd.values()], n)
    names = situation.hazard_names
    scale = max(situation.own.radius, 1.0)
    if nominal:
        c = clearances(situation, situation.nominal(), t)
        ax.plot(t, c.min(axis=0), color=_NOMINAL, ls="--", lw=1.4,
                label="nominal (no avoidance)")  # fmt: skip
        spans = [iv for cf in situation.conflicts() for iv in cf.intervals]
        for k, (a, b) in enumerate(sorted(spans)):
            ax.axvspan(a, b, color=_TARGET, alpha=0.08, lw=0,
                       label="nominal conflicts" if k == 0 else None)  # fmt: skip
    for i, (label, plan) in enumerate(pd.items()):
        col = _COLOURS[i % len(_COLOURS)]
        c = clearances(situation, plan.trajectory, t)
        cert = plan.certificate
        extra = ""
        if cert is not None and cert.hazards:
            worst = min(cert.hazards, key=lambda h: h.min_clearance)
            extra = f", min {cert.min_clearance:.0f} m from {worst.name}"
        ax.plot(t, c.min(axis=0), color=col, lw=1.8,
                label=f"{label} ({plan.status.value}{extra})")  # fmt: skip
        if cert is not None:
            for h in cert.hazards:
                ax.plot(h.t_min, h.min_clearance, "o", color=col, ms=4, mec="k", mew=0.5)
                ax.annotate(names[h.index], (h.t_min, h.min_clearance), fontsize=6, color=col,
                            textcoords="offset points", xytext=(3, 3))  # fmt: skip
        scale = max(scale, float(np.nanmax(np.abs(c.min(axis=0)))) if c.size else scale)
    ax.axhline(0.0, color=_TARGET, lw=1.2, label="clearance 0 (loss of separation below)")
    ax.set_xlim(0.0, situation.horizon)
    if ymax == "auto":
        r = max(situation.own.radius, *(x.radius for x in situation.intruders), 1.0)
        ax.set_ylim(-2.0 * r, 6.0 * r)
    elif ymax is not None:
        ax.set_ylim(top=float(ymax))
    return _finish_time(ax, "smallest clearance over all hazards (m)", "Clearance",
                        situation.name, fontsize=7, loc="upper right")  # fmt: skip


def _draw_zone(ax: Axes, zone: Zone, label: str) -> None:
    from matplotlib.patches import Polygon as PolygonPatch

    if zone.kind == "circle":
        (cx, cy), r = zone.bounding_circle()
        ax.add_patch(Circle((cx / _KM, cy / _KM), r / _KM, fc=_TARGET, ec=_TARGET, alpha=0.25,
                            lw=1.0, label=label))  # fmt: skip
        if zone.margin > 0:
            ax.add_patch(Circle((cx / _KM, cy / _KM), (r + zone.margin) / _KM, fill=False,
                                ec=_TARGET, ls=":", lw=0.8))  # fmt: skip
        centre = (cx, cy)
    else:
        v = np.array(zone.vertices) / _KM
        ax.add_patch(PolygonPatch(v, closed=True, fc=_TARGET, ec=_TARGET, alpha=0.25, lw=1.0,
                                  label=label))  # fmt: skip
        centre = tuple(np.array(zone.vertices).mean(axis=0))
    ax.annotate(label, _xy(centre), fontsize=7, ha="center", color="#7f0000")


def _plot_plane_hazards(situation: Situation, pd: Mapping[str, Plan], ax: Axes) -> Axes:
    """Several hazards in the plane: zones filled, intruders' paths with their start, the own
    nominal path and each plan, and for the first plan (else the nominal path) its closest
    approach to each hazard, exact, from the certificate."""
    names = situation.hazard_names
    H = situation.horizon
    ts = np.linspace(0.0, H, 600)
    for j, z in enumerate(situation.zones):
        _draw_zone(ax, z, names[len(situation.intruders) + j])
    for i in range(len(situation.intruders)):
        tr = situation.intruder_trajectory(i)
        path = tr.position(ts) / _KM
        ax.plot(*path.T, color=_TARGET, lw=1.0, alpha=0.8)
        ax.annotate("", _xy(path[-1] * _KM), _xy(path[-12] * _KM),
                    arrowprops={"arrowstyle": "->", "color": _TARGET})  # fmt: skip
        ax.annotate(names[i], _xy(path[0] * _KM), fontsize=7, color=_TARGET,
                    textcoords="offset points", xytext=(4, 4))  # fmt: skip
    ax.plot([], [], color=_TARGET, lw=1.0, label="intruders' paths")
    nom = situation.nominal().position(ts) / _KM
    ax.plot(*nom.T, color=_NOMINAL, ls="--", lw=1.2, label="own nominal path")
    own = situation.own
    ax.plot(*(own.p / _KM), "s", color="k", ms=5)
    if situation.goal is not None:
        ax.plot(*_xy(situation.goal), "*", color="k", ms=9, label="goal")
    for i, (label, plan) in enumerate(pd.items()):
        col = _COLOURS[i % len(_COLOURS)]
        path = plan.trajectory.position(ts) / _KM
        ax.plot(*path.T, color=col, lw=2.0, label=f"{label} path ({plan.status.value})")
    first = next(iter(pd.values()), None)
    traj = situation.nominal() if first is None else first.trajectory
    cert = first.certificate if first is not None and first.certificate is not None else None
    if cert is None:
        cert = verify(traj, situation)
    for h in cert.hazards:
        p = traj.position(h.t_min)
        col = _TARGET if h.min_clearance < 0 else "#2ca02c"
        ax.add_patch(Circle(_xy(p), own.radius / _KM, fill=False, ec=col, lw=0.9))
        if h.kind == "intruder":
            q = situation.intruder_trajectory(h.index).position(h.t_min)
            r = situation.intruders[h.index].radius
            ax.add_patch(Circle(_xy(q), r / _KM, fill=False, ec=col, lw=0.9, ls="--"))
            ax.plot(*zip(_xy(p), _xy(q), strict=True), color=col, lw=0.7, ls=":")
        ax.annotate(f"{names[h.index]}: {h.min_clearance:.0f} m at {h.t_min:.0f} s", _xy(p),
                    fontsize=6, color=col, textcoords="offset points",
                    xytext=(5, -9 - 9 * (h.index % 4)))  # fmt: skip
    ax.plot([], [], color="#2ca02c", lw=0.9,
            label="closest approach per hazard (own circle; intruder dashed)")  # fmt: skip
    return _finish_plane(ax, "Situation", situation.name)


def _times(encounter: Situation, trajs: Iterable[Trajectory], n: int) -> FloatArray:
    H = encounter.horizon
    extra = [c.t_min for c in encounter.conflicts()]
    for tr in trajs:
        extra.extend(float(x) for x in tr.t if 0.0 <= x <= H)
    return np.unique(np.concatenate([np.linspace(0.0, H, n), np.clip(extra, 0.0, H)]))


def _new_axes(ax: Axes | None, figsize: tuple[float, float] = (7.0, 4.5)) -> Axes:
    if ax is not None:
        return ax
    fig = Figure(figsize=figsize, layout="constrained")
    return fig.add_subplot()


def plot_separation(
    encounter: Situation,
    plans: PlansLike = None,
    ax: Axes | None = None,
    *,
    n: int = 2000,
    nominal: bool = True,
    ymax: float | str | None = "auto",
) -> Axes:
    """Separation distance against time (Figs 5.1a, 5.7a).

    Draws the nominal flight (grey, dashed; its conflict intervals shaded), each plan (its
    exact minimum marked), and the minimum-separation line ``rU + rT``. ``ymax="auto"`` shows
    separations up to ``4 (rU + rT)``, where the plans differ; ``None`` shows the full range.
    Returns the axes.
    """
    ax = _new_axes(ax)
    pd = as_plan_dict(plans)
    if not encounter.single:
        return _plot_clearance(encounter, pd, ax, n=n, nominal=nominal, ymax=ymax)
    t = _times(encounter, [p.trajectory for p in pd.values()], n)
    R = encounter.required_separation
    if nominal:
        ax.plot(
            t,
            separation(encounter, encounter.nominal(), t),
            color=_NOMINAL,
            ls="--",
            lw=1.4,
            label="nominal (no avoidance)",
        )
        c = encounter.conflict()
        for k, (a, b) in enumerate(c.intervals):
            ax.axvspan(
                a,
                b,
                color=_TARGET,
                alpha=0.08,
                lw=0,
                label=f"nominal conflict {a:.2f}-{b:.2f} s" if k == 0 else None,
            )
    for i, (label, plan) in enumerate(pd.items()):
        col = _COLOURS[i % len(_COLOURS)]
        cert = plan.certificate
        has_min = cert is not None and math.isfinite(cert.min_separation)
        extra = (
            f", min {cert.min_separation:.0f} m at {cert.t_min_separation:.1f} s"
            if (cert is not None and has_min)
            else ""
        )
        ax.plot(
            t,
            separation(encounter, plan.trajectory, t),
            color=col,
            lw=1.8,
            label=f"{label} ({plan.status.value}{extra})",
        )
        if cert is not None and has_min:
            ax.plot(cert.t_min_separation, cert.min_separation, "o", color=col, ms=5, mec="k",
                    mew=0.5)  # fmt: skip
    ax.axhline(R, color=_TARGET, lw=1.2, label=f"minimum separation rU + rT = {R:.0f} m")
    ax.set_xlim(0.0, encounter.horizon)
    if ymax == "auto":
        ax.set_ylim(0.0, 4.0 * R)
    elif ymax is None:
        ax.set_ylim(bottom=0.0)
    else:
        ax.set_ylim(0.0, float(ymax))
    return _finish_time(ax, "separation distance (m)", "Separation distance", encounter.name,
                        fontsize=8, loc="upper right")  # fmt: skip


def _key_times(plan: Plan) -> dict[str, float]:
    fn = getattr(plan.manoeuvre, "key_times", None)
    if callable(fn):
        return {k: float(v) for k, v in fn().items() if math.isfinite(float(v))}
    return {}


def _control_points(plan: Plan) -> dict[str, tuple[float, float]]:
    fn = getattr(plan.manoeuvre, "control_points", None)
    if callable(fn):
        return dict(fn())
    return {}


def plot_plane(
    encounter: Situation,
    plans: PlansLike = None,
    ax: Axes | None = None,
    *,
    circles: bool = True,
    times: Mapping[str, float] | None = None,
) -> Axes:
    """The manoeuvre in the plane, in km (Figs 5.1b, 5.7b, 5.12).

    Nominal paths (UAV grey dashed, target red), each plan's path, the protective circles of
    both aircraft at the key times (the first plan's ``key_times()``, or the nominal conflict's
    entry, closest approach and exit when there is no plan; ``times`` overrides), and the
    labelled control points (``control_points()``). A B-spline plan's control polygon is drawn
    thin and dashed, as in Fig 4.13.
    """
    ax = _new_axes(ax, (7.0, 6.0))
    pd = as_plan_dict(plans)
    if not isinstance(encounter, Encounter):
        return _plot_plane_hazards(encounter, pd, ax)
    own, intr = encounter.own, encounter.intruder
    goal_m = encounter.goal_point
    # draw each path until it reaches its goal (the thesis's frame), not to the horizon
    t_goal = float(np.hypot(*(goal_m - own.p))) / own.speed
    t_int = encounter.horizon
    if encounter.intruder_goal is not None and intr.speed > 0:
        t_int = float(np.hypot(*(np.asarray(encounter.intruder_goal) - intr.p))) / intr.speed
    ts = np.linspace(0.0, t_goal, 400)
    nom = encounter.nominal().position(ts) / _KM
    tgt = encounter.intruder_trajectory().position(np.linspace(0.0, t_int, 400)) / _KM
    ax.plot(*nom.T, color=_NOMINAL, ls="--", lw=1.2, label="UAV nominal path")
    ax.plot(*tgt.T, color=_TARGET, lw=1.2, label="target path")
    ax.annotate(
        "",
        _xy(tgt[-1] * _KM),
        _xy(tgt[-12] * _KM),
        arrowprops={"arrowstyle": "->", "color": _TARGET},
    )
    ax.plot(*(own.p / _KM), "s", color="k", ms=5)
    ax.annotate("Initial point (U0)", _xy(own.p), textcoords="offset points", xytext=(0, -14),
                fontsize=8, ha="center")  # fmt: skip
    ax.annotate("T0", _xy(intr.p), textcoords="offset points", xytext=(6, 4), fontsize=8,
                color=_TARGET)  # fmt: skip
    goal = _xy(goal_m)
    ax.plot(*goal, "*", color="k", ms=9)
    ax.annotate("Reach point (U'5)", goal, textcoords="offset points", xytext=(0, -14), fontsize=8,
                ha="center")  # fmt: skip
    normal = np.array([-own.v[1], own.v[0]]) / own.speed
    labelled = False
    for i, (label, plan) in enumerate(pd.items()):
        col = _COLOURS[i % len(_COLOURS)]
        kt = _key_times(plan)
        t_end = max([t_goal, *kt.values()])
        tt = np.linspace(0.0, t_end, 800)
        tt = np.unique(np.concatenate([tt, [x for x in plan.trajectory.t if x <= t_end]]))
        path = plan.trajectory.position(tt) / _KM
        ax.plot(*path.T, color=col, lw=2.0, label=f"{label} path")
        cps = _control_points(plan)
        if cps:
            pts = np.array(list(cps.values()), dtype=float) / _KM
            is_spline = bool(getattr(plan.manoeuvre, "approximating", False))
            if is_spline:
                ax.plot(*pts.T, color=_TARGET, lw=0.8, ls=":", marker=".", ms=4,
                        label=f"{label} control polygon")  # fmt: skip
            for name, pt in cps.items():
                if labelled or name in ("U0", "U'5", "a", "b", "c", "d", "e"):
                    continue
                q = np.asarray(pt, dtype=float)
                side = float((q - own.p) @ normal)
                away = normal if side > 1.0 else -normal
                ax.plot(*(q / _KM), "o", color=col, ms=4, mec="k", mew=0.5)
                ax.annotate(name, _xy(q), textcoords="offset points",
                            xytext=tuple(11.0 * away + np.array([0.0, -3.0])), fontsize=8,
                            color=col, fontweight="bold", ha="center")  # fmt: skip
            labelled = True
    if circles:
        if times is not None:
            key = {str(k): float(v) for k, v in times.items()}
            traj = next(iter(pd.values())).trajectory if pd else encounter.nominal()
        elif pd:
            first = next(iter(pd.values()))
            key = _key_times(first)
            if not key and first.certificate is not None:
                key = {"min sep.": first.certificate.t_min_separation}
            traj = first.trajectory
        else:
            c = encounter.conflict()
            key = {}
            if c.intervals:
                key["Point 1 (t_in)"] = c.intervals[0][0]
                key["min sep."] = c.t_min_separation
                key["Point 2 (t_out)"] = c.intervals[0][1]
            traj = encounter.nominal()
        key = {k: v for k, v in key.items() if k not in ("U0", "U'5")}
        for j, (name, tk) in enumerate(key.items()):
            col = _TIME_COLOURS[j % len(_TIME_COLOURS)]
            pu = _xy(traj.position(tk))
            pt = _xy(encounter.intruder_trajectory().position(tk))
            ax.add_patch(Circle(pu, own.radius / _KM, fill=False, ec=col, lw=1.1))
            ax.add_patch(Circle(pt, intr.radius / _KM, fill=False, ec=col, lw=1.1,
                                ls="--", label=f"{name}: t = {tk:.2f} s"))  # fmt: skip
            ax.plot(*pt, ".", color=col, ms=4)
        if key:
            ax.plot([], [], color="k", lw=1.1, label="circles: UAV (solid), target (dashed)")
    return _finish_plane(ax, "Manoeuvre realisation", encounter.name)


def plot_plan(
    encounter: Situation,
    plan_or_plans: PlansLike,
    path: str | Path | None = None,
    *,
    dpi: int = 130,
    speed: bool = False,
) -> Figure:
    """Both panels (separation, plane) side by side; saved to ``path`` when given.

    ``speed=True`` adds :func:`plot_speed_profile` below the separation panel (for speed
    change plans, Figs 5.13 and 5.18 with the profile behind Tables 5.4 and 5.7).
    """
    if not speed:
        fig = Figure(figsize=(14.0, 6.0), layout="constrained")
        ax1, ax2 = fig.subplots(1, 2, width_ratios=(1.0, 1.0))
        plot_separation(encounter, plan_or_plans, ax1)
        plot_plane(encounter, plan_or_plans, ax2)
    else:
        fig = Figure(figsize=(15.0, 9.0), layout="constrained")
        axes = fig.subplot_mosaic([["sep", "plane"], ["speed", "plane"]])
        plot_separation(encounter, plan_or_plans, axes["sep"])
        plot_speed_profile(encounter, plan_or_plans, axes["speed"])
        plot_plane(encounter, plan_or_plans, axes["plane"])
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig


def plot_speed_profile(
    encounter: Situation,
    plans: PlansLike = None,
    ax: Axes | None = None,
    *,
    n: int = 2000,
    nominal: bool = True,
    limits: bool | Limits = True,
) -> Axes:
    """Speed against time: the nominal flight (grey, dashed) and each plan.

    The nominal conflict is shaded, the key times of each plan's manoeuvre (``key_times()``,
    e.g. a speed change's start ``t1``, ``t2 = t_a`` and its end) are marked on its curve, and
    ``limits=True`` draws the speed bounds of ``encounter.limits`` (``v_min``, ``v_max``); pass
    a :class:`~ptcot_opt.planning.Limits` to draw those instead (e.g. the limits the plan was
    made with), or ``False`` for none. Returns the axes.
    """
    ax = _new_axes(ax)
    pd = as_plan_dict(plans)
    t = _times(encounter, [p.trajectory for p in pd.values()], n)
    if nominal:
        v_nom = np.hypot(*encounter.nominal().velocity(t).T)
        ax.plot(t, v_nom, color=_NOMINAL, ls="--", lw=1.4, label="nominal (no avoidance)")
        spans = [iv for c in encounter.conflicts() for iv in c.intervals]
        for k, (a, b) in enumerate(sorted(spans)):
            ax.axvspan(a, b, color=_TARGET, alpha=0.08, lw=0,
                       label=f"nominal conflict {a:.2f}-{b:.2f} s" if k == 0 else None)  # fmt: skip
    for i, (label, plan) in enumerate(pd.items()):
        col = _COLOURS[i % len(_COLOURS)]
        sp = np.hypot(*plan.trajectory.velocity(t).T)
        ax.plot(t, sp, color=col, lw=1.8, label=f"{label} ({plan.status.value})")
        shown = [(k, v) for k, v in _key_times(plan).items()
                 if 0.0 <= v <= encounter.horizon and k not in ("U0", "U'5")]  # fmt: skip
        for j, (name, tk) in enumerate(shown):
            vk = float(np.hypot(*plan.trajectory.velocity(tk)))
            ax.plot(tk, vk, "o", color=col, ms=4, mec="k", mew=0.5)
            ax.annotate(f"{name}: {tk:.2f} s", (tk, vk), textcoords="offset points",
                        xytext=(5, 6 if j % 2 == 0 else -12), fontsize=7, color=col)  # fmt: skip
    if limits is not False:
        lim = limits if isinstance(limits, Limits) else encounter.limits
        lo, hi = lim.speed_bounds(encounter.v_nom)
        ax.axhline(hi, color=_TARGET, lw=1.0, ls=":", label=f"v_max = {hi:g} m/s")
        ax.axhline(lo, color=_TARGET, lw=1.0, ls="-.", label=f"v_min = {lo:g} m/s")
    ax.set_xlim(0.0, encounter.horizon)
    return _finish_time(ax, "speed (m/s)", "Speed profile", encounter.name, fontsize=8, loc="best")


def plot_heading_sweep(
    encounter: Situation,
    deltas_deg: Sequence[float] = (-45.0, -30.0, -15.0, 15.0, 30.0, 45.0),
    ax: Axes | None = None,
    *,
    method: str = "thesis-position",
    **options: Any,
) -> Axes:
    """Separation against time for several heading changes Δθ (Fig 5.6).

    Positive Δθ turns left, negative right (``side`` is set from the sign). The legend gives
    each run's t1 and the time it rejoins the path. ``options`` go to :func:`avoid`.
    """
    from .planning import avoid  # plotting sits above planning; imported late for speed

    ax = _new_axes(ax)
    plans: dict[str, Plan] = {}
    for d in deltas_deg:
        d = float(d)
        if d == 0.0:
            raise ScenarioError("deltas_deg: a heading change of 0 is no manoeuvre")
        side = "left" if d > 0 else "right"
        plan = avoid(encounter, method, side=side, delta_theta_deg=abs(d), **options)
        m = plan.manoeuvre
        t1 = getattr(m, "t1", math.nan)
        t4 = getattr(m, "t4", math.nan)
        plans[f"Δθ = {d:+g}°: t1 = {t1:.2f} s, t4 = {t4:.2f} s"] = plan
    plot_separation(encounter, plans, ax)
    ax.set_title(
        f"Separation at different heading changes{f' — {encounter.name}' if encounter.name else ''}"
    )
    return ax
