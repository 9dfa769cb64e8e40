"""Exact PTCOT conflict detection over a BlueSky fleet (``CDMETHOD PTCOT``), without BlueSky.

:func:`fleet_conflicts` answers what BlueSky's state-based detection answers (its ``detect``'s
nine outputs), with two differences: the motion is the ``"target"`` prediction (the turn and
speed change each aircraft is flying towards, so accelerations count;
:mod:`ptcot_opt.peers.prediction`) or the straight ``"state"`` one, and the horizontal test is
the exact PTCOT root finding on those piecewise trajectories, not the closest point of approach
of straight lines.

For each pair ``(i, j)``, ``i < j``, within reach (:func:`~ptcot_opt.peers.fleet.
intruders_within_reach`'s test), both aircraft are predicted in ``i``'s plane and the exact
horizontal loss intervals over ``[0, max(dtlook_i, dtlook_j)]`` are intersected with BlueSky's
vertical window (linear vertical motion, the larger ``hpz``); the required separation is the
larger ``rpz``, as BlueSky's. Aircraft ``i`` sees a conflict with ``j`` when that intersection
starts before ``i``'s look-ahead ends and ends after now. Reported per ordered pair, as BlueSky
does: ``qdr``/``dist`` BlueSky's bearing and distance now, ``tcpa`` the time of the smallest
horizontal distance over the horizon and ``dcpa`` that distance (not the straight-line CPA),
``tLOS`` the start of the conflict. A loss of separation is BlueSky's: the current distance
below the larger ``rpz`` inside the vertical layer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._types import FloatArray
from ..detection import detect_batch
from ..detection.single import relative_windows
from ..kinematics import Aircraft, Trajectory
from .fleet import Fleet, intruders_within_reach, predict
from .geo import LocalPlane, bluesky_bearing_distance

__all__ = ["FleetConflicts", "fleet_conflicts"]


@dataclass(frozen=True, slots=True)
class FleetConflicts:
    """BlueSky's ``detect`` outputs (ordered pairs of ids; arrays aligned with ``confpairs``)."""

    confpairs: list[tuple[str, str]]
    lospairs: list[tuple[str, str]]
    inconf: NDArray[np.bool_]
    tcpamax: FloatArray
    qdr: FloatArray
    dist: FloatArray
    dcpa: FloatArray
    tcpa: FloatArray
    tLOS: FloatArray

    def as_tuple(self) -> tuple[object, ...]:
        return (
            self.confpairs,
            self.lospairs,
            self.inconf,
            self.tcpamax,
            self.qdr,
            self.dist,
            self.dcpa,
            self.tcpa,
            self.tLOS,
        )


def _as_traj(x: Aircraft | Trajectory) -> Trajectory:
    return Trajectory.from_aircraft(x) if isinstance(x, Aircraft) else x


def _vertical_window(f: Fleet, i: int, j: int) -> tuple[float, float]:
    """BlueSky's vertical overlap interval of the pair (times, possibly infinite)."""
    dalt = float(f.alt[i] - f.alt[j])
    dvs = float(f.vs[i] - f.vs[j])
    hpz = max(float(f.hpz[i]), float(f.hpz[j]))
    if abs(dvs) < 1e-6:
        return (-np.inf, np.inf) if abs(dalt) < hpz else (np.inf, -np.inf)
    a, b = (dalt + hpz) / -dvs, (dalt - hpz) / -dvs
    return min(a, b), max(a, b)


def fleet_conflicts(f: Fleet, prediction: str = "target") -> FleetConflicts:
    """Every conflict and loss of separation of ``f`` (module doc)."""
    n = f.n
    rows_p: list[FloatArray] = []
    rows_v: list[FloatArray] = []
    rows_a: list[FloatArray] = []
    rows_R: list[FloatArray] = []
    rows_T: list[FloatArray] = []
    rows_t0: list[FloatArray] = []
    pair_rows: list[tuple[int, int, int, int]] = []  # (i, j, first row, row count)
    start = 0
    for i in range(n - 1):
        js = [j for j in intruders_within_reach(f, i, skip_noreso=False) if j > i]
        if not js:
            continue
        plane = LocalPlane(float(f.lat[i]), float(f.lon[i]))
        preds = [_as_traj(x) for x in predict(f, [i, *js], plane, prediction)]
        for j, tj in zip(js, preds[1:], strict=True):
            H = max(float(f.dtlook[i]), float(f.dtlook[j]))
            edges, p, v, a = relative_windows(preds[0], tj, H)
            m = edges.size - 1
            rows_p.append(p)
            rows_v.append(v)
            rows_a.append(a)
            rows_R.append(np.full(m, max(float(f.rpz[i]), float(f.rpz[j]))))
            rows_T.append(np.diff(edges))
            rows_t0.append(edges[:-1])
            pair_rows.append((i, j, start, m))
            start += m
    conf: dict[tuple[int, int], tuple[float, float, float]] = {}  # (i, j): tin, tcpa, dcpa
    if pair_rows:
        P, V, A = np.concatenate(rows_p), np.concatenate(rows_v), np.concatenate(rows_a)
        R, T, T0 = np.concatenate(rows_R), np.concatenate(rows_T), np.concatenate(rows_t0)
        zero = np.zeros_like(P)
        sol = detect_batch(P, V, zero, zero, 0.5 * R, 0.5 * R, T, A, zero)
        for i, j, r0, m in pair_rows:
            sl = slice(r0, r0 + m)
            k = int(np.argmin(sol.min_separation[sl]))
            dcpa = float(sol.min_separation[sl][k])
            tcpa = float(T0[sl][k] + sol.t_min_separation[sl][k])
            hit = np.flatnonzero(sol.conflict[sl])
            if hit.size == 0:
                continue
            lo_v, hi_v = _vertical_window(f, i, j)
            for w in hit:
                t_in = float(T0[sl][w] + sol.t_in[sl][w])
                t_out = float(T0[sl][w] + sol.t_out[sl][w])
                tin, tout = max(t_in, lo_v), min(t_out, hi_v)
                if tin <= tout and tout > 0.0:
                    conf[(i, j)] = (max(tin, 0.0), tcpa, dcpa)
                    break
    confpairs: list[tuple[str, str]] = []
    qdr_l: list[float] = []
    dist_l: list[float] = []
    dcpa_l: list[float] = []
    tcpa_l: list[float] = []
    tlos_l: list[float] = []
    inconf = np.zeros(n, dtype=bool)
    tcpamax = np.zeros(n)
    for (i, j), (tin, tcpa, dcpa) in sorted(conf.items()):
        for own, other in ((i, j), (j, i)):
            if tin >= float(f.dtlook[own]):
                continue
            q, dd = bluesky_bearing_distance(f.lat[own], f.lon[own], f.lat[other], f.lon[other])
            confpairs.append((f.ids[own], f.ids[other]))
            qdr_l.append(float(q))
            dist_l.append(float(dd))
            dcpa_l.append(dcpa)
            tcpa_l.append(tcpa)
            tlos_l.append(tin)
            inconf[own] = True
            tcpamax[own] = max(tcpamax[own], tcpa)
    order = sorted(range(len(confpairs)), key=lambda k: confpairs[k])
    lospairs: list[tuple[str, str]] = []
    if n > 1:
        _, dist = bluesky_bearing_distance(
            f.lat[:, None], f.lon[:, None], f.lat[None, :], f.lon[None, :]
        )
        rpz = np.maximum(f.rpz[:, None], f.rpz[None, :])
        hpz = np.maximum(f.hpz[:, None], f.hpz[None, :])
        los = (dist < rpz) & (np.abs(f.alt[:, None] - f.alt[None, :]) < hpz)
        np.fill_diagonal(los, False)
        lospairs = [(f.ids[a], f.ids[b]) for a, b in zip(*np.nonzero(los), strict=True)]
    return FleetConflicts(
        confpairs=[confpairs[k] for k in order],
        lospairs=lospairs,
        inconf=inconf,
        tcpamax=tcpamax,
        qdr=np.array([qdr_l[k] for k in order]),
        dist=np.array([dist_l[k] for k in order]),
        dcpa=np.array([dcpa_l[k] for k in order]),
        tcpa=np.array([tcpa_l[k] for k in order]),
        tLOS=np.array([tlos_l[k] for k in order]),
    )
