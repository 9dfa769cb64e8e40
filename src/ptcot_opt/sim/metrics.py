"""The metrics of BlueSky's conflict-resolution studies, computed exactly from the flown
tracks (``formulations/sim.md`` defines each one).

* **conflicts**: unique pairs ever predicted in conflict within the look-ahead (the loop's
  state-based screen at every cycle), together with every pair that lost separation (a loss
  shorter than a cycle can fall between two screens; counting it keeps IPR in [0, 1]).
* **LoS**: unique pairs whose centre distance fell strictly below ``r_i + r_j`` while both
  were in the simulation. Every pair whose tracks can come that close (a sort-and-sweep of
  their exact bounding boxes per time chunk) is tested with the exact piecewise PTCOT roots;
  nothing is sampled.
* **IPR** = (conflicts − LoS) / conflicts; **DEP** = conflicts / conflicts without resolution
  − 1 (given the run without resolution); **severity** = max over LoS of ``1 − d_min / R``.
* **cost** per aircraft: extra path = length flown − progress towards the goal, delay = time
  in the simulation − progress / cruise speed, where progress is ``|G − P0| − max(|G − P_end|,
  r)`` (the route length for an aircraft that arrived).
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..certify import verify
from ..detection import detect
from ..kinematics import Aircraft, Trajectory
from ..situation import Situation
from .loop import SimResult
from .screen import box_pairs, exact_pairs, swept_boxes

__all__ = ["LossRecord", "SimMetrics", "evaluate", "losses"]

CHUNK_S = 60.0
"""Time chunk of the loss-of-separation screen (s)."""


@dataclass(frozen=True, slots=True)
class LossRecord:
    """A pair that lost separation: the exact intervals, the minimum distance and when."""

    i: int
    j: int
    intervals: tuple[tuple[float, float], ...]
    min_distance: float
    t_min: float
    separation: float

    @property
    def severity(self) -> float:
        """``1 - d_min / (r_i + r_j)``: 0 at the edge, 1 at a collision of the centres."""
        return 1.0 - self.min_distance / self.separation


@dataclass(frozen=True, slots=True)
class SimMetrics:
    """Every metric of a run; :meth:`summary` is ``summary.json``."""

    conflicts: int
    los: int
    ipr: float | None
    dep: float | None
    secondary: int | None
    severity: float
    extra_path_m: float
    delay_s: float
    arrived: int
    plans: int
    flown_plans: int
    statuses: dict[str, int]
    compute_s: float
    wall_s: float
    losses: tuple[LossRecord, ...]
    conflict_pairs: tuple[tuple[int, int], ...]
    path_m: tuple[float, ...]
    extra_path: tuple[float, ...]
    delay: tuple[float, ...]
    zone_intrusions: tuple[tuple[str, str], ...]
    mean_density: float | None

    def summary(self, result: SimResult) -> dict[str, Any]:
        """``summary.json``: the keys of the issue, then the run's settings and details."""
        meta = result.scenario.meta
        n_cycles = max(result.cycles, 1)
        per_ac = result.extra.get("aircraft_cycles", 0)
        loop_s = max(result.wall_s - result.compute_s, 0.0)
        return {
            "scenario": result.scenario.name,
            "method": result.method,
            "n_aircraft": result.scenario.n,
            "duration": result.duration,
            "conflicts": self.conflicts,
            "los": self.los,
            "ipr": self.ipr,
            "dep": self.dep,
            "severity": self.severity,
            "extra_path_m": self.extra_path_m,
            "delay_s": self.delay_s,
            "arrived": self.arrived,
            "plans": self.plans,
            "compute_s": self.compute_s,
            "wall_s": self.wall_s,
            # details
            "secondary_conflicts": self.secondary,
            "interrupted": bool(result.extra.get("interrupted", False)),  # by a Ctrl-C
            "flown_plans": self.flown_plans,
            "statuses": self.statuses,
            "compute_per_plan_s": self.compute_s / self.plans if self.plans else None,
            "compute_per_sim_s": self.compute_s / result.duration if result.duration else None,
            "loop_s": loop_s,
            "loop_ms_per_aircraft_cycle": 1e3 * loop_s / per_ac if per_ac else None,
            # issue 32: the loop's cost per step and the planning load per flight hour
            "loop_ms_per_cycle": 1e3 * loop_s / n_cycles,
            "wall_ms_per_cycle": 1e3 * result.wall_s / n_cycles,
            "plans_per_aircraft_hour": (
                3600.0 * self.plans / result.aircraft_seconds if result.aircraft_seconds else None
            ),
            "cycles": n_cycles,
            "zone_intrusions": len(self.zone_intrusions),
            "options": dict(result.options),
            "settings": dict(result.settings),
            "seed": meta.get("seed"),
            "density": meta.get("density"),
            "mean_density": self.mean_density,
            "scenario_meta": dict(meta),
        }


# --------------------------------------------------------------------------- losses
def losses(result: SimResult, *, chunk_s: float = CHUNK_S) -> list[LossRecord]:
    """Every pair that lost separation while both were in the simulation, exactly."""
    trajs = result.trajectories()
    T = result.t_leave
    radii = np.array([a.radius for a in result.scenario.aircraft])
    n = len(trajs)
    if n < 2 or result.duration <= 0.0:
        return []
    edges = np.arange(0.0, result.duration, chunk_s)
    per: list[np.ndarray] = []
    for k in range(n):
        e = edges[edges < T[k]]
        bx = swept_boxes(trajs[k], np.concatenate([e, [T[k]]]))
        per.append(bx + np.array([-radii[k], -radii[k], radii[k], radii[k]]))
    cand: set[tuple[int, int]] = set()
    for c in range(edges.size):
        alive = [k for k in range(n) if per[k].shape[0] > c]
        if len(alive) < 2:
            continue
        I, J = box_pairs(np.stack([per[k][c] for k in alive]))
        cand.update((alive[i], alive[j]) for i, j in zip(I.tolist(), J.tolist(), strict=True))
    pairs = sorted(cand)
    if not pairs:
        return []
    H = np.array([min(T[i], T[j]) for i, j in pairs])
    R = np.array([radii[i] + radii[j] for i, j in pairs])
    hit, _, _ = exact_pairs([trajs[i] for i, _ in pairs], [trajs[j] for _, j in pairs], R, H)
    out = []
    for (i, j), h, hor, sep in zip(pairs, hit.tolist(), H.tolist(), R.tolist(), strict=True):
        if not h:
            continue
        found = detect(trajs[i], trajs[j], hor, separation=sep)
        if not found.intervals:  # pragma: no cover - both are exact; kept for safety
            continue
        out.append(
            LossRecord(i, j, found.intervals, found.min_separation, found.t_min_separation, sep)
        )
    return out


def _progress(result: SimResult, trajs: list[Trajectory]) -> tuple[np.ndarray, np.ndarray]:
    """Per aircraft: the progress towards its goal (m) and the length flown (m)."""
    prog = np.empty(len(trajs))
    length = np.empty(len(trajs))
    for k, (ac, tr) in enumerate(zip(result.scenario.aircraft, trajs, strict=True)):
        tl = float(result.t_leave[k])
        end = tr.position(tl)
        g = np.array(ac.goal)
        prog[k] = math.dist(ac.position, ac.goal) - max(float(np.hypot(*(g - end))), ac.radius)
        length[k] = tr.length(0.0, tl) if tl > 0.0 else 0.0
    return prog, length


def _zone_intrusions(result: SimResult, trajs: list[Trajectory]) -> list[tuple[str, str]]:
    zones = result.scenario.zones
    if not zones:
        return []
    out = []
    for k, (ac, tr) in enumerate(zip(result.scenario.aircraft, trajs, strict=True)):
        tl = float(result.t_leave[k])
        if tl <= 0.0:
            continue
        sit = Situation(Aircraft(ac.position, ac.velocity, ac.radius), (), zones, horizon=tl)
        cert = verify(tr, sit)
        out += [(ac.name, sit.hazard_names[h.index]) for h in cert.hazards if h.violations]
    return out


def evaluate(
    result: SimResult,
    *,
    baseline_conflicts: int | None = None,
    baseline_pairs: Collection[tuple[int, int]] | None = None,
) -> SimMetrics:
    """The metrics of ``result``. The same traffic flown without resolution gives DEP, from
    its number of conflicts (``baseline_conflicts``, or the size of ``baseline_pairs``), and
    the **secondary conflicts**, from its conflicting pairs ``baseline_pairs`` (``(i, j)``,
    ``i < j``): the pairs in conflict in this run that were not in conflict without
    resolution, the conflicts the resolutions made (Hoekstra's "domino effect" counted pair
    by pair, where DEP counts them in bulk)."""
    trajs = result.trajectories()
    loss = losses(result)
    los_pairs = {(r.i, r.j) for r in loss}
    conflict_pairs = sorted(set(result.conflicts) | los_pairs)
    n_conf = len(conflict_pairs)
    n_los = len(los_pairs)
    ipr = (n_conf - n_los) / n_conf if n_conf else None
    secondary = None
    if baseline_pairs is not None:
        base = {(min(i, j), max(i, j)) for i, j in baseline_pairs}
        secondary = len(set(conflict_pairs) - base)
        if baseline_conflicts is None:
            baseline_conflicts = len(base)
    dep = None
    if baseline_conflicts is not None and baseline_conflicts > 0:
        dep = n_conf / baseline_conflicts - 1.0
    severity = max((r.severity for r in loss), default=0.0)
    prog, length = _progress(result, trajs)
    cruise = np.array([a.speed for a in result.scenario.aircraft])
    extra = length - prog
    delay = result.t_leave - prog / cruise
    statuses: dict[str, int] = {}
    for p in result.plans:
        statuses[p.status] = statuses.get(p.status, 0) + 1
    area = result.scenario.meta.get("area_m2")
    mean_density = None
    if area and result.duration > 0:
        from .scenario import DENSITY_UNIT

        mean_density = result.aircraft_seconds / result.duration / area * DENSITY_UNIT
    return SimMetrics(
        conflicts=n_conf,
        los=n_los,
        ipr=ipr,
        dep=dep,
        secondary=secondary,
        severity=float(severity),
        extra_path_m=float(extra.mean()),
        delay_s=float(delay.mean()),
        arrived=int(result.arrived.sum()),
        plans=len(result.plans),
        flown_plans=sum(p.adopted for p in result.plans),
        statuses=dict(sorted(statuses.items())),
        compute_s=float(result.compute_s),
        wall_s=float(result.wall_s),
        losses=tuple(loss),
        conflict_pairs=tuple(conflict_pairs),
        path_m=tuple(length.tolist()),
        extra_path=tuple(extra.tolist()),
        delay=tuple(delay.tolist()),
        zone_intrusions=tuple(_zone_intrusions(result, trajs)),
        mean_density=mean_density,
    )
