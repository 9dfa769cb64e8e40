"""``planners.rules.grid_search``: the branch and bound of the thesis's commands finds what an
exhaustive scan of the grid finds, with less work, and says when its budget stopped it."""

from __future__ import annotations

import numpy as np
import pytest

from ptcot_opt.planners.rules.grid_search import first_clear, search_stats, stop_reason
from ptcot_opt.planning import Deadline


def _field(J: int, seed: int) -> np.ndarray:
    """A 1-Lipschitz margin over the indices: negative inside random obstacles (unsafe),
    non-negative between them (clear)."""
    rng = np.random.default_rng(seed)
    j = np.arange(J)
    centres = rng.integers(0, J, size=rng.integers(1, 12))
    widths = rng.integers(1, max(2, J // 8), size=centres.size)
    return np.min(np.abs(j[:, None] - centres[None, :]) - widths[None, :], axis=1).astype(float)


def _search(f: np.ndarray, **kw):
    def evaluate(js):
        return (f[js] >= 0.0, f[js])

    def exclusion(js, clear, margin):
        # f is 1-Lipschitz: an index with margin -m < 0 has m - 1 unsafe neighbours each side
        return np.where(clear, 0, np.ceil(-margin) - 1).astype(np.int64)

    return first_clear(evaluate, f.size, exclusion, **kw)


@pytest.mark.parametrize("seed", range(40))
@pytest.mark.parametrize(("divisions", "refine"), [(256, 16), (1024, 32), (3, 2)])
def test_the_answer_is_the_exhaustive_scan(seed, divisions, refine) -> None:
    J = 5000 + 37 * seed
    f = _field(J, seed)
    found = _search(f, divisions=divisions, refine=refine)
    clear = np.flatnonzero(f >= 0.0)
    assert found.index == (int(clear[0]) if clear.size else None)
    assert found.stopped == "" and found.evaluated <= J


def test_the_exclusion_saves_work_and_no_index_is_clear() -> None:
    f = -np.abs(np.arange(100_000) - 50_000.0) - 10.0  # all unsafe, margins up to 60 km deep
    found = _search(f, divisions=256, refine=16)
    assert found.index is None and found.evaluated < 2_000


def test_budget_and_deadline_stop_the_search_and_say_so() -> None:
    f = _field(20_000, 3)
    full = _search(f, divisions=256, refine=16)
    cut = _search(f, divisions=256, refine=16, budget=full.evaluated // 2)
    assert cut.stopped == "work" and cut.evaluated <= full.evaluated // 2
    # what it found is clear, but may not be the smallest
    assert cut.index is None or (f[cut.index] >= 0.0 and cut.index >= full.index)
    late = _search(f, divisions=256, refine=16, deadline=Deadline(0.0))
    assert late.stopped == "time" and late.evaluated == 0 and late.index is None
    assert _search(np.empty(0), divisions=4, refine=2).index is None
    assert "work bound of 7 exact tests" in stop_reason("work", 7, None)
    assert "time_limit" in stop_reason("time", 7, Deadline(0.0))
    assert stop_reason("", 7, None) == ""


def test_search_stats_times_the_setup_and_the_search() -> None:
    st = search_stats(1.0, 3.0, 12, 4, {"step": 0.1})
    assert st["build_time"] == 2.0 and st["solve_time"] > 0.0
    assert (st["iterations"], st["rounds"], st["backend"], st["extra"]) == (
        12,
        4,
        "numpy",
        {"step": 0.1},
    )
