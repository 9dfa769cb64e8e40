"""The grid search of the thesis's commands, written once: the first clear index of a time grid
by a vectorised branch and bound whose answer equals the exhaustive scan's.

The position command (eq. 4.6's backward search of the turn time ``t1``) and the speed change
command (the latest start ``t1``, then the earliest stop ``t_stop``) each order their grid so
that the wanted candidate is the smallest clear index ``j`` of ``[0, J)``. Each round samples
the unknown index intervals, tests the samples exactly at once (in chunks, polling the
deadline in between), drops every index above the best clear one and the neighbours that the
command's Lipschitz bound proves unsafe (``exclusion``: how many indices on either side of an
unsafe sample are unsafe too), and refines the spacing; the last round has spacing 1, so no
index is skipped. The work is bounded: at most ``budget`` tests, and a search stopped early
says why (``stopped``) and returns the smallest clear index found, then not proven the
smallest. The bounds are in ``formulations/thesis-position.md`` and
``formulations/thesis-speed.md``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..._types import IntArray
from ...planning import Deadline

__all__ = ["CHUNK", "MAX_TESTS", "Found", "first_clear", "search_stats", "stop_reason"]

MAX_TESTS = 250_000
"""Work bound of one search: exact candidate tests."""
CHUNK = 32_768
"""Candidates per vectorised evaluation (the deadline is polled in between)."""

Evaluate = Callable[[IntArray], tuple[Any, ...]]
"""Indices -> the exact test of their candidates: ``(clear, *data)``, arrays over the indices
(``data`` may have a column per target)."""
Exclusion = Callable[..., IntArray]
"""``exclusion(js, clear, *data)`` -> per index, how many neighbours on either side are proven
unsafe with it (0 for a clear one)."""


@dataclass(frozen=True, slots=True)
class Found:
    """A search's answer: the smallest clear index (None if none), the candidates tested, the
    rounds, and why it stopped before it was complete ("work", "time" or "")."""

    index: int | None
    evaluated: int
    rounds: int
    stopped: str = ""


def first_clear(
    evaluate: Evaluate,
    J: int,
    exclusion: Exclusion,
    *,
    divisions: int,
    refine: int,
    budget: int = MAX_TESTS,
    deadline: Deadline | None = None,
) -> Found:
    """The smallest index ``j`` in ``[0, J)`` whose candidate is clear, exactly on the grid
    (module doc). The first round samples every ``J // divisions``-th index, each next round
    a ``refine`` times finer spacing."""
    if J <= 0:
        return Found(None, 0, 0)
    lo = np.array([0], dtype=np.int64)
    hi = np.array([J - 1], dtype=np.int64)
    best = J  # smallest clear index found so far
    spacing = max(1, J // divisions)
    evaluated = rounds = 0
    stopped = ""
    while lo.size:
        rounds += 1
        counts = (hi - lo) // spacing + 1
        owner = np.repeat(np.arange(lo.size), counts)
        offs = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
        js = lo[owner] + offs * spacing
        tail = (hi - lo) % spacing != 0  # every interval's last index is sampled too
        js = np.concatenate([js, hi[tail]])
        owner = np.concatenate([owner, np.flatnonzero(tail)])
        order = np.lexsort((js, owner))
        js, owner = js[order], owner[order]
        if evaluated + js.size > budget:  # test the most wanted (smallest) indices, then stop
            js = np.sort(js)[: max(budget - evaluated, 0)]
            stopped = "work"
        parts = []
        for c in range(0, js.size, CHUNK):
            if deadline is not None and deadline.expired():
                stopped = "time"
                break
            parts.append(evaluate(js[c : c + CHUNK]))
        n_done = sum(p[0].size for p in parts)
        evaluated += n_done
        if n_done:
            clear, *data = (np.concatenate(x) for x in zip(*parts, strict=True))
            if np.any(clear):
                best = min(best, int(js[:n_done][clear].min()))
        if stopped or not n_done:
            break
        radius = exclusion(js, clear, *data)
        # the unknown gaps between consecutive samples of the same interval
        same = owner[1:] == owner[:-1]
        g_lo = js[:-1] + radius[:-1] + 1
        g_hi = js[1:] - radius[1:] - 1
        keep = same & (g_lo <= g_hi)
        lo, hi = g_lo[keep], np.minimum(g_hi[keep], best - 1)
        keep = lo <= hi
        lo, hi = lo[keep], hi[keep]
        spacing = 1 if spacing <= refine else max(1, spacing // refine)
    return Found(best if best < J else None, evaluated, rounds, stopped)


def stop_reason(stopped: str, budget: int, deadline: Deadline | None) -> str:
    """Why a command's search stopped before it was complete, in words ("" if it did not):
    its work bound of ``budget`` tests ("work") or its ``deadline`` ("time")."""
    return {
        "work": f"the search stopped at its work bound of {budget} exact tests",
        "time": deadline.message() if deadline is not None else "",
    }.get(stopped, "")


def search_stats(
    t0: float, t_build: float, tests: int, rounds: int, extra: dict[str, Any]
) -> dict[str, Any]:
    """A command's :class:`~ptcot_opt.planning.SolveStats` fields but its raw status: the
    setup from ``t0`` to ``t_build`` (``time.perf_counter()`` readings) and the search from
    ``t_build`` to now, its exact tests and rounds (numpy)."""
    return {
        "build_time": t_build - t0,
        "solve_time": time.perf_counter() - t_build,
        "iterations": tests,
        "backend": "numpy",
        "rounds": rounds,
        "extra": extra,
    }
