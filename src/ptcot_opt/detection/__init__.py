"""Exact PTCOT conflict detection (thesis chapter 3).

* :func:`detect` — one pair of aircraft or piecewise trajectories, exact intervals and roots.
* :func:`detect_batch` — many independent pairs, vectorised.
* :func:`detect_all` — all pairs of a traffic picture, broad phase + exact narrow phase.
* :func:`pt_intercept` — the PT (line intersection) baseline, eq. 3.8-3.10.
"""

from .batch import AllPairsConflicts, BatchConflicts, detect_all, detect_batch
from .polynomial import ptcot_coefficients, ptcot_polynomial, thesis_coefficients
from .pt import PTResult, pt_intercept
from .single import Conflict, IntervalPoints, detect

__all__ = [
    "AllPairsConflicts",
    "BatchConflicts",
    "Conflict",
    "IntervalPoints",
    "PTResult",
    "detect",
    "detect_all",
    "detect_batch",
    "pt_intercept",
    "ptcot_coefficients",
    "ptcot_polynomial",
    "thesis_coefficients",
]
