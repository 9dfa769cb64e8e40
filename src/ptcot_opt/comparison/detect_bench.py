"""The detection benchmark (``ptcot bench --suite detect``).

Traffic: ``n`` aircraft uniform in a ``side`` × ``side`` square, speeds uniform in
[20, 250] m/s, headings uniform, radius 1000 m each, 300 s horizon (2000 aircraft: 2 M pairs).

Measured:

* :func:`~ptcot_opt.detect_all` on that traffic (median wall time, pairs per second, peak
  traced memory, broad-phase candidates);
* BlueSky's numpy ``StateBased.detect`` on the same traffic, when ``bluesky-simulator`` is
  installed. BlueSky works in lat/lon; we time it on the flat plane by handing it a flat-plane
  ``kwikqdrdist_matrix`` (bearing and distance from x/y metres), so its own conflict code runs
  unchanged without its spherical step. BlueSky's protected zone of a pair is the larger of the
  two radii, ours the sum, so BlueSky gets ``rpz = 2 r``. The conflicting pairs must be equal.
* :func:`~ptcot_opt.detect_batch` on 10⁶ constant-velocity pairs and 10⁵ accelerating pairs.
"""

from __future__ import annotations

import contextlib
import gc
import io
import math
import statistics
import time
import tracemalloc
from collections.abc import Callable
from typing import Any

import numpy as np

from .. import _validation as val
from ..detection import detect_all, detect_batch
from .machine import machine_info

__all__ = [
    "bluesky_statebased",
    "format_detect_benchmark",
    "random_traffic",
    "run_detect_benchmark",
]


def random_traffic(
    n: int = 2000, side: float = 100_000.0, seed: int = 0, radius: float = 1000.0
) -> dict[str, np.ndarray]:
    """The benchmark traffic: positions, velocities, radii (SI)."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0.0, side, (n, 2))
    speed = rng.uniform(20.0, 250.0, n)
    hdg = rng.uniform(-math.pi, math.pi, n)
    vel = np.stack([speed * np.cos(hdg), speed * np.sin(hdg)], axis=1)
    return {"positions": pos, "velocities": vel, "radii": np.full(n, radius)}


def _timeit(fn: Callable[[], Any], repeat: int) -> tuple[float, list[float], Any]:
    out = fn()  # warm-up (imports, caches)
    times = []
    for _ in range(repeat):
        gc.collect()
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times, out


def _peak_memory(fn: Callable[[], Any]) -> int:
    gc.collect()
    tracemalloc.start()
    try:
        fn()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return int(peak)


def bluesky_statebased() -> (
    Callable[[np.ndarray, np.ndarray, float, float], set[tuple[int, int]]] | None
):
    """BlueSky's numpy StateBased detection on the flat plane, or None if not installed.

    Returns ``f(positions, velocities, rpz, lookahead) -> set of unordered pairs``.
    """
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            from bluesky.tools.aero import nm
            from bluesky.traffic.asas import statebased
    except Exception:
        return None

    def flat_qdrdist(lata: Any, lona: Any, latb: Any, lonb: Any) -> tuple[Any, Any]:
        # "lat" carries y (m) and "lon" carries x (m): bearing from north, distance in nm
        dy = np.asarray(latb - lata.T)
        dx = np.asarray(lonb - lona.T)
        return np.degrees(np.arctan2(dx, dy)) % 360.0, np.hypot(dx, dy) / nm

    class _Traffic:
        def __init__(self, pos: np.ndarray, vel: np.ndarray) -> None:
            self.ntraf = pos.shape[0]
            self.lat = pos[:, 1]
            self.lon = pos[:, 0]
            self.trk = np.degrees(np.arctan2(vel[:, 0], vel[:, 1])) % 360.0
            self.gs = np.hypot(vel[:, 0], vel[:, 1])
            self.alt = np.zeros(self.ntraf)
            self.vs = np.zeros(self.ntraf)
            self.id = list(range(self.ntraf))

    detector = statebased.StateBased.__new__(statebased.StateBased)  # its detect() is pure

    def run(pos: np.ndarray, vel: np.ndarray, rpz: float, lookahead: float) -> set[tuple[int, int]]:
        traf = _Traffic(pos, vel)
        saved = statebased.geo.kwikqdrdist_matrix
        statebased.geo.kwikqdrdist_matrix = flat_qdrdist
        try:
            confpairs, *_ = detector.detect(
                traf, traf, np.full(traf.ntraf, rpz), np.full(traf.ntraf, 1e9), lookahead
            )
        finally:
            statebased.geo.kwikqdrdist_matrix = saved
        return {(min(i, j), max(i, j)) for i, j in confpairs}

    return run


def run_detect_benchmark(
    n: int = 2000,
    *,
    seed: int = 0,
    horizon: float = 300.0,
    repeat: int = 5,
    batch_cv: int = 1_000_000,
    batch_acc: int = 100_000,
    with_bluesky: bool = True,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run every detection measurement and return one JSON-friendly record."""
    say = progress or (lambda _msg: None)
    n = val.count(n, "n", 2, val.MAX_DETECT_AIRCRAFT)
    traffic = random_traffic(n, seed=seed)
    pos, vel, rad = traffic["positions"], traffic["velocities"], traffic["radii"]
    n_pairs = n * (n - 1) // 2
    out: dict[str, Any] = {
        "machine": machine_info(),
        "n_aircraft": n,
        "pairs": n_pairs,
        "horizon": horizon,
        "seed": seed,
        "repeat": repeat,
    }

    say(f"detect_all on {n} aircraft ({n_pairs:,} pairs)")
    med, times, res = _timeit(lambda: detect_all(pos, vel, rad, horizon), repeat)
    out["detect_all"] = {
        "median_s": med,
        "times_s": times,
        "pairs_per_s": n_pairs / med,
        "conflicts": len(res),
        "broad_phase_candidates": res.candidates,
        "peak_traced_bytes": _peak_memory(lambda: detect_all(pos, vel, rad, horizon)),
    }

    bs = bluesky_statebased() if with_bluesky and n <= val.MAX_BLUESKY_DETECT else None
    if with_bluesky and n > val.MAX_BLUESKY_DETECT:
        say(f"BlueSky StateBased skipped: its n x n matrices above {val.MAX_BLUESKY_DETECT:,} "
            "aircraft do not fit in a few GB")  # fmt: skip
    if bs is not None:
        say("BlueSky StateBased (numpy, flat plane) on the same traffic")
        bmed, btimes, bpairs = _timeit(
            lambda: bs(pos, vel, 2.0 * rad[0], horizon), max(1, min(repeat, 3))
        )
        ours = res.pairs
        out["bluesky_statebased"] = {
            "median_s": bmed,
            "times_s": btimes,
            "pairs_per_s": n_pairs / bmed,
            "conflicts": len(bpairs),
            "same_pairs": bpairs == ours,
            "only_bluesky": sorted(bpairs - ours)[:20],
            "only_ours": sorted(ours - bpairs)[:20],
            "speedup": bmed / med,
            "peak_traced_bytes": _peak_memory(lambda: bs(pos, vel, 2.0 * rad[0], horizon)),
        }
    else:
        out["bluesky_statebased"] = None

    rng = np.random.default_rng(seed + 1)
    for label, m, accel in (
        ("detect_batch_cv", batch_cv, False),
        ("detect_batch_accel", batch_acc, True),
    ):
        if m <= 0:
            continue
        say(f"detect_batch on {m:,} {'accelerating' if accel else 'constant-velocity'} pairs")
        pa = rng.uniform(0, 50_000, (m, 2))
        pb = rng.uniform(0, 50_000, (m, 2))
        va = rng.uniform(-250, 250, (m, 2))
        vb = rng.uniform(-250, 250, (m, 2))
        aa = rng.uniform(-3, 3, (m, 2)) if accel else None
        ab = rng.uniform(-3, 3, (m, 2)) if accel else None

        def job(
            pa: Any = pa, va: Any = va, pb: Any = pb, vb: Any = vb, aa: Any = aa, ab: Any = ab
        ) -> Any:
            return detect_batch(pa, va, pb, vb, 1000.0, 1000.0, horizon, aa, ab)

        bmed, btimes, bres = _timeit(job, repeat)
        out[label] = {
            "pairs": m,
            "median_s": bmed,
            "times_s": btimes,
            "pairs_per_s": m / bmed,
            "conflicts": int(bres.conflict.sum()),
            "two_intervals": int((bres.n_intervals > 1).sum()),
        }
    return out


def format_detect_benchmark(rec: dict[str, Any]) -> str:
    """Human-readable summary of :func:`run_detect_benchmark`."""
    lines = [
        f"machine: {rec['machine']['cpu']} ({rec['machine']['cores']} cores), "
        f"python {rec['machine']['python']}, numpy {rec['machine']['numpy']}"
    ]
    da = rec["detect_all"]
    lines.append(
        f"detect_all   {rec['n_aircraft']} aircraft, {rec['pairs']:,} pairs: "
        f"{da['median_s'] * 1e3:.1f} ms median ({da['pairs_per_s'] / 1e6:.1f} M pairs/s), "
        f"{da['conflicts']} conflicts, {da['broad_phase_candidates']:,} broad-phase candidates, "
        f"peak {da['peak_traced_bytes'] / 2**20:.1f} MiB"
    )
    bs = rec.get("bluesky_statebased")
    if bs:
        lines.append(
            f"BlueSky StateBased (numpy, flat): {bs['median_s'] * 1e3:.1f} ms median, "
            f"{bs['conflicts']} conflicts, same pairs: {bs['same_pairs']}, "
            f"peak {bs['peak_traced_bytes'] / 2**20:.1f} MiB -> detect_all is "
            f"{bs['speedup']:.1f}x faster"
        )
    else:
        lines.append("BlueSky StateBased: not installed (pip install 'ptcot-opt[peers]')")
    for key, label in (
        ("detect_batch_cv", "constant velocity"),
        ("detect_batch_accel", "constant acceleration"),
    ):
        if key in rec:
            b = rec[key]
            lines.append(
                f"detect_batch {b['pairs']:,} {label} pairs: {b['median_s'] * 1e3:.1f} ms "
                f"median ({b['pairs_per_s'] / 1e6:.2f} M pairs/s), "
                f"{b['conflicts']:,} conflicts"
            )
    return "\n".join(lines)
