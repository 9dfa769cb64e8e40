"""Input checks shared by every public constructor and function.

Each helper raises :class:`~ptcot_opt.exceptions.ScenarioError` naming the field and the bad
value. They never use ``assert`` (which ``python -O`` strips).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .exceptions import ScenarioError

FloatArray = NDArray[np.float64]


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def finite_float(value: Any, field: str) -> float:
    """Return ``value`` as a finite float, or raise naming ``field``."""
    if isinstance(value, bool):
        raise ScenarioError(f"{field}: expected a number, got {_short(value)}")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ScenarioError(f"{field}: expected a number, got {_short(value)}") from None
    if not math.isfinite(out):
        raise ScenarioError(f"{field}: must be finite, got {out}")
    return out


def positive_float(value: Any, field: str) -> float:
    """A finite float strictly greater than zero."""
    out = finite_float(value, field)
    if out <= 0.0:
        raise ScenarioError(f"{field}: must be > 0, got {out}")
    return out


def nonnegative_float(value: Any, field: str) -> float:
    """A finite float greater than or equal to zero."""
    out = finite_float(value, field)
    if out < 0.0:
        raise ScenarioError(f"{field}: must be >= 0, got {out}")
    return out


def vec2(value: Any, field: str) -> tuple[float, float]:
    """A finite 2-vector as a tuple of floats."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(
            f"{field}: expected a 2-vector of numbers, got {_short(value)}"
        ) from None
    if arr.shape != (2,):
        raise ScenarioError(f"{field}: expected a 2-vector, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ScenarioError(f"{field}: must be finite, got {arr.tolist()}")
    return (float(arr[0]), float(arr[1]))


def array(value: Any, field: str, shape: tuple[int | None, ...]) -> FloatArray:
    """A finite float array whose shape matches ``shape`` (None is any length)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(f"{field}: expected an array of numbers, got {_short(value)}") from None
    if arr.ndim != len(shape) or any(
        want is not None and got != want for got, want in zip(arr.shape, shape, strict=True)
    ):
        want_txt = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise ScenarioError(f"{field}: expected shape {want_txt}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr.ravel()))[0])
        raise ScenarioError(f"{field}: must be finite (first bad entry at flat index {bad})")
    return arr


def horizon(value: Any, field: str = "horizon") -> float:
    """A planning or detection horizon: finite and > 0 seconds."""
    return positive_float(value, field)
