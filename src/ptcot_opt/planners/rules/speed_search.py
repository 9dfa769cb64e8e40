"""The speed change command's two searches (§4.4, eq. 4.18): the latest clear start ``t1`` on
the grid ``n·step``, then the earliest clear stop ``t_stop = t1 + n·step``.

Both are the rules' grid search (:func:`~.grid_search.first_clear`, the exhaustive scan's
answer) with the exclusion bound of a speed change: the along-track position at the time of a
candidate's minimum moves at most ``|v_lim - V|`` per second of ``t1`` (``∂s(t)/∂t1 = -(v(t) -
V)``) and ``a (t - t_stop)+`` per second of ``t_stop``, and a shift ``Δ`` along the track keeps
the own aircraft inside the circle while ``|Δ| < sqrt(c² + R² - dmin²) - c`` (``c``: the
along-track part of the relative position; :func:`allowed_shift`), so an unsafe candidate
proves its neighbours unsafe too, even at a near-tangency. ``formulations/thesis-speed.md``
§4 states the bounds.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..._types import BoolArray, FloatArray, IntArray
from ...planning import Deadline
from .grid_search import MAX_TESTS, first_clear
from .speed_setup import SpeedSetup

__all__ = ["Found", "allowed_shift", "earliest_stop", "latest_start", "search_eval"]

Evaluator = Callable[[IntArray], tuple[BoolArray, FloatArray, FloatArray, FloatArray]]


@dataclass(frozen=True, slots=True)
class Found:
    index: int | None  # smallest clear index found, None if none
    evaluated: int
    rounds: int
    best_dmin: float  # the largest score seen: how close a failure came (clearance, m)
    stopped: str = ""  # why the search stopped before it was complete: "work", "time" or ""


def allowed_shift(R: float, dmin: FloatArray, along: FloatArray, guard: float) -> FloatArray:
    """The along-track shift ``D`` of the own position at the time ``t*`` of a minimum that
    provably keeps it inside the circle (0 where the candidate is clear).

    With ``r`` the relative position at ``t*`` (``|r| = dmin``, ``c = |r · u|``), a shift
    ``Δ`` along ``u`` gives ``|r + Δ u|² = dmin² + 2 Δ (r·u) + Δ² <= dmin² + 2|Δ| c + Δ²``,
    which stays below ``R²`` while ``|Δ| < sqrt(c² + R² - dmin²) - c``. Across the track
    (``c ≈ 0``, a near-tangent pass) this is ``sqrt(R² - dmin²)``, far more than the margin
    ``R - dmin``: so candidates that miss by a hair still rule out their neighbours. ``dmin``
    and ``c`` are taken ``guard`` larger (rounding)."""
    d = dmin + guard
    c = np.abs(along) + guard
    gap = (R - d) * (R + d)
    return np.where(gap > 0.0, gap / (np.sqrt(c * c + np.maximum(gap, 0.0)) + c), 0.0)


def search_eval(
    S: SpeedSetup, t1: FloatArray, t_stop: FloatArray, acc: float
) -> tuple[BoolArray, FloatArray, FloatArray, FloatArray]:
    """What the searches need of candidates (``t1``, ``t_stop``) at signed acceleration
    ``acc``: clear, the smallest clearance over the targets (m), and per target the allowed
    shift (:func:`allowed_shift`) and the time of the minimum."""
    clear, dmin, tmin, along = S.evaluate_full(t1, t_stop, acc)
    shift = np.stack(
        [
            allowed_shift(tg.R, dmin[:, j], along[:, j], S.guards[j])
            for j, tg in enumerate(S.targets)
        ],
        axis=1,
    )
    return clear, (dmin - S.separations).min(axis=1), shift, tmin


def _first_clear(
    evaluate: Evaluator,
    J: int,
    radius: Callable[[IntArray, FloatArray, FloatArray], FloatArray],
    *,
    budget: int = MAX_TESTS,
    deadline: Deadline | None = None,
) -> Found:
    """The smallest index ``j`` in ``[0, J)`` whose candidate is clear, exactly on the grid
    (:func:`~.grid_search.first_clear`).

    ``evaluate(js)`` gives per index: clear, a score (the smallest clearance over the targets,
    m, reported as how close a failure came), and per target (columns) the allowed shift ``D``
    (:func:`allowed_shift`) and the time of the minimum; ``radius(js, D, tmin)`` gives, for
    candidates unsafe against a target, how many indices on either side move the own position
    at ``tmin`` by less than ``D``, so are provably unsafe too (a Lipschitz bound); the largest
    radius over the targets is used.
    """
    best_dmin = -math.inf  # the best score

    def scored(js: IntArray) -> tuple[BoolArray, FloatArray, FloatArray, FloatArray]:
        nonlocal best_dmin
        out = evaluate(js)
        best_dmin = max(best_dmin, float(out[1].max()))
        return out

    def exclusion(
        js: IntArray, clear: BoolArray, score: FloatArray, shift: FloatArray, tmin: FloatArray
    ) -> IntArray:
        rad = np.zeros(js.size, dtype=np.int64)
        for k in range(shift.shape[1]):
            unsafe = ~clear & (shift[:, k] > 0.0)
            if np.any(unsafe):
                r = radius(js[unsafe], shift[unsafe, k], tmin[unsafe, k])
                r_k = np.floor(np.minimum(r * (1.0 - 1e-9), 4.0 * J)).astype(np.int64)
                rad[unsafe] = np.maximum(rad[unsafe], r_k)
        return rad

    f = first_clear(
        scored, J, exclusion, divisions=256, refine=16, budget=budget, deadline=deadline
    )
    return Found(f.index, f.evaluated, f.rounds, best_dmin, f.stopped)


def _quad_radius(a: float, lead: FloatArray, m: FloatArray) -> FloatArray:
    """Largest ``δ >= 0`` with ``a (lead + δ) δ <= m`` (``lead >= 0``): the root of the quadratic,
    in the cancellation-free form."""
    if a <= 0.0:
        return np.full(m.shape, np.inf)
    b = a * lead
    return 2.0 * m / (b + np.sqrt(b * b + 4.0 * a * m))


def latest_start(
    S: SpeedSetup,
    acc: float,
    dv: float,
    step: float,
    t_earliest: float,
    t_latest: float,
    *,
    budget: int = MAX_TESTS,
    deadline: Deadline | None = None,
) -> tuple[float | None, Found]:
    """Latest grid ``t1 = n·step`` in ``[t_earliest, t_latest)`` with a clear saturating profile.

    Exclusion: between two starts ``x`` and ``y = x ± δ`` the along-track position at the time
    ``t*`` of the minimum moves by at most ``min(a (t* - x + δ)+, dv) δ`` (``∂s(t)/∂t1`` is minus
    the speed deviation, which is at most ``a (t - t1)`` and at most ``dv``).
    """
    n_min = math.ceil(t_earliest / step - 1e-9)
    n_max = math.ceil(t_latest / step - 1e-9) - 1
    J = n_max - n_min + 1
    a = abs(acc)

    def ev(js: IntArray) -> tuple[BoolArray, FloatArray, FloatArray, FloatArray]:
        t1 = ((n_max - js) * step).astype(float)
        return search_eval(S, t1, t1 + dv / a, acc)

    def radius(js: IntArray, m: FloatArray, tmin: FloatArray) -> FloatArray:
        x = (n_max - js) * step
        lead = np.maximum(tmin - x, 0.0)
        return np.maximum(_quad_radius(a, lead, m), m / dv) / step

    found = _first_clear(ev, J, radius, budget=budget, deadline=deadline)
    if found.index is None:
        return None, found
    return float((n_max - found.index) * step), found


def earliest_stop(
    S: SpeedSetup,
    acc: float,
    dv: float,
    t1: float,
    step: float,
    *,
    budget: int = MAX_TESTS,
    deadline: Deadline | None = None,
) -> tuple[float, Found]:
    """Earliest grid ``t_stop = t1 + n·step`` (n >= 1) whose profile is clear; the last
    candidate is the saturation time (or the horizon), whose profile the start search cleared.

    Exclusion: ``∂s(t)/∂t_stop = a (t - t_stop)+``, so between stops ``x`` and ``x ± δ`` the
    position at ``t*`` moves by at most ``a (t* - x + δ)+ δ``.
    """
    a = abs(acc)
    t_last = min(t1 + dv / a, S.H)
    J = max(1, math.ceil((t_last - t1) / step - 1e-9))

    def ev(js: IntArray) -> tuple[BoolArray, FloatArray, FloatArray, FloatArray]:
        ts = np.minimum(t1 + (js + 1) * step, t_last).astype(float)
        return search_eval(S, np.full(js.size, t1), ts, acc)

    def radius(js: IntArray, m: FloatArray, tmin: FloatArray) -> FloatArray:
        x = t1 + (js + 1) * step
        return _quad_radius(a, np.maximum(tmin - x, 0.0), m) / step

    found = _first_clear(ev, J, radius, budget=budget, deadline=deadline)
    if found.index is None:  # the saturating profile itself (cleared by the start search)
        return t_last, found
    return float(min(t1 + (found.index + 1) * step, t_last)), found
