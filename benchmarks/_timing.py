"""Timing helpers shared by the benchmark scripts (imported from their folder, which Python puts
first on the path when a script runs): the median of repeated runs, and two or more callables
timed interleaved, run for run, so that a change of load hits them alike."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Mapping
from typing import Any


def median_time(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    """The median wall time (s, ``perf_counter``) of ``repeat`` calls of ``fn`` and the result
    of the last one."""
    times = []
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def interleaved(
    runs: Mapping[str, Callable[[], Any]], repeat: int
) -> tuple[dict[str, Any], dict[str, float]]:
    """Call each of ``runs`` once per round, ``repeat`` rounds: the last result of each, and
    the median process CPU and wall times of each, as ``{"<key>_cpu_ms": ..., "<key>_wall_ms":
    ...}`` in the order of ``runs``."""
    cpu: dict[str, list[float]] = {k: [] for k in runs}
    wall: dict[str, list[float]] = {k: [] for k in runs}
    last: dict[str, Any] = {}
    for _ in range(repeat):
        for key, fn in runs.items():
            t0, c0 = time.perf_counter(), time.process_time()
            last[key] = fn()
            cpu[key].append(time.process_time() - c0)
            wall[key].append(time.perf_counter() - t0)
    ms: dict[str, float] = {}
    for key in runs:
        ms[f"{key}_cpu_ms"] = 1e3 * statistics.median(cpu[key])
        ms[f"{key}_wall_ms"] = 1e3 * statistics.median(wall[key])
    return last, ms
