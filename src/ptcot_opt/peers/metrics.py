"""What a BlueSky run measured, from BlueSky's counters and the logged tracks (no BlueSky).

* ``conflicts`` and ``los``: BlueSky's cumulative ``confpairs_all`` and ``lospairs_all`` as
  **unique unordered pairs** (BlueSky appends a pair each time it enters conflict again, so
  its raw lists count events; those are ``conflict_events`` and ``los_events``).
* ``ipr``: the intrusion prevention rate ``1 - los / conflicts`` (None without conflicts).
* ``min_separation_m``: the smallest horizontal distance between two aircraft inside each
  other's vertical layer (``|Δalt| < max hpz``) over the logged times, in BlueSky's distance
  (:func:`~ptcot_opt.peers.geo.bluesky_distance`). Logged every second, it can miss the true
  minimum by ``sqrt(d² + (v_rel/2 s)²) - d`` (4 m at 9 km and 500 m/s closing).
* ``extra_path_m``: the mean over aircraft of the path flown (the logged polyline) minus the
  rhumb-line distance between its first and last logged positions. BlueSky flies a constant
  track along a rhumb line, so an aircraft that never manoeuvres scores 0; the ``OFF`` run of
  a scenario is the reference for aircraft that follow routes.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .geo import BLUESKY_EARTH_RADIUS, bluesky_distance

__all__ = ["pair_counts", "rhumb_distance", "track_metrics"]


def rhumb_distance(lat1: ArrayLike, lon1: ArrayLike, lat2: ArrayLike, lon2: ArrayLike) -> Any:
    """Rhumb-line (constant-track) distance (m) on BlueSky's sphere between degree points."""
    p1, p2 = np.radians(np.asarray(lat1, float)), np.radians(np.asarray(lat2, float))
    dlon = np.radians((np.asarray(lon2, float) - np.asarray(lon1, float) + 180.0) % 360.0 - 180.0)
    dphi = p2 - p1
    dpsi = np.log(np.tan(np.pi / 4 + p2 / 2) / np.tan(np.pi / 4 + p1 / 2))
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.where(np.abs(dpsi) > 1e-12, dphi / np.where(dpsi == 0.0, 1.0, dpsi), np.cos(p1))
    return BLUESKY_EARTH_RADIUS * np.hypot(dphi, q * dlon)


def pair_counts(confpairs_all: Iterable[Any], lospairs_all: Iterable[Any]) -> dict[str, Any]:
    """Unique unordered pairs of BlueSky's cumulative lists, the raw event counts and the IPR."""
    conf = list(confpairs_all)
    los = list(lospairs_all)
    uc = {frozenset(p) for p in conf}
    ul = {frozenset(p) for p in los}
    return {
        "conflicts": len(uc),
        "los": len(ul),
        "ipr": None if not uc else 1.0 - len(ul) / len(uc),
        "conflict_events": len(conf),
        "los_events": len(los),
        "los_pairs": sorted("-".join(sorted(p)) for p in ul),
    }


def track_metrics(
    t: Sequence[float],
    ids: Sequence[str],
    lat: ArrayLike,
    lon: ArrayLike,
    alt: ArrayLike,
    hpz: ArrayLike,
) -> dict[str, Any]:
    """``min_separation_m`` and ``extra_path_m`` (module doc) from logged rows: one row per
    aircraft and logged time, ``t`` and ``ids`` per row."""
    T = np.asarray(t, dtype=float)
    LA, LO = np.asarray(lat, dtype=float), np.asarray(lon, dtype=float)
    AL, HP = np.asarray(alt, dtype=float), np.asarray(hpz, dtype=float)
    idarr = np.asarray(list(ids), dtype=object)
    best = math.inf
    pair = ("", "")
    t_best = math.nan
    for tk in np.unique(T):
        rows = np.flatnonzero(tk == T)
        if rows.size < 2:
            continue
        d = bluesky_distance(LA[rows, None], LO[rows, None], LA[None, rows], LO[None, rows])
        layer = np.abs(AL[rows, None] - AL[None, rows]) < np.maximum(HP[rows, None], HP[None, rows])
        d = np.where(layer, d, np.inf)
        np.fill_diagonal(d, np.inf)
        k = int(np.argmin(d))
        if d.flat[k] < best:
            a, b = divmod(k, rows.size)
            best, t_best = float(d.flat[k]), float(tk)
            pair = (str(idarr[rows[a]]), str(idarr[rows[b]]))
    extras: list[float] = []
    for acid in dict.fromkeys(idarr.tolist()):
        rows = np.flatnonzero(idarr == acid)
        rows = rows[np.argsort(T[rows], kind="stable")]
        if rows.size < 2:
            continue
        flown = float(
            np.sum(rhumb_distance(LA[rows[:-1]], LO[rows[:-1]], LA[rows[1:]], LO[rows[1:]]))
        )
        direct = float(rhumb_distance(LA[rows[0]], LO[rows[0]], LA[rows[-1]], LO[rows[-1]]))
        extras.append(flown - direct)
    return {
        "min_separation_m": None if math.isinf(best) else best,
        "min_separation_pair": None if math.isinf(best) else "-".join(pair),
        "min_separation_t": None if math.isinf(best) else t_best,
        "extra_path_m": float(np.mean(extras)) if extras else None,
    }
