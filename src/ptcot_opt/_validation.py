"""Input checks shared by every public constructor and function.

Each helper raises :class:`~ptcot_opt.exceptions.ScenarioError` naming the field and the bad
value. They never use ``assert`` (which ``python -O`` strips).

A number is an ``int``, a ``float`` or a numpy number (or any other real number type):
strings (``"5"``), bytes and booleans are rejected, even where ``float()`` would parse them,
so a scenario file's ``radius = "5"`` is an error and not a silent conversion.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from ._types import FloatArray
from .exceptions import ScenarioError


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _not_a_number(value: Any) -> bool:
    """Strings, bytes, booleans and non-real objects are not numbers here."""
    return isinstance(value, (str, bytes, bytearray, bool, np.bool_)) or not isinstance(
        value, (numbers.Real, np.number)
    )


def finite_float(value: Any, field: str) -> float:
    """Return ``value`` as a finite float, or raise naming ``field``."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if _not_a_number(value) or isinstance(value, np.complexfloating):
        raise ScenarioError(f"{field}: expected a number, got {_short(value)}")
    try:
        out = float(value)
    except (TypeError, ValueError, OverflowError):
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


def _has_non_number(items: list[Any] | tuple[Any, ...]) -> bool:
    """A string or boolean anywhere in nested lists (numpy would coerce ``[True, 2]``)."""
    for x in items:
        if isinstance(x, (list, tuple)):
            if _has_non_number(x):
                return True
        elif isinstance(x, (str, bytes, bytearray, bool, np.bool_)):
            return True
    return False


def numbers_array(value: Any, field: str) -> FloatArray:
    """``value`` as a float array of any shape; non-finite entries are kept (the caller checks).

    Strings, booleans and other non-numbers are rejected, as in :func:`finite_float`.
    """
    if isinstance(value, np.ndarray) and value.dtype.kind in "iuf":  # the common, fast case
        return np.asarray(value, dtype=float)
    if type(value) is float:
        return np.asarray(value)
    if isinstance(value, (list, tuple)) and _has_non_number(value):
        raise ScenarioError(f"{field}: expected numbers, got {_short(value)}")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        raise ScenarioError(f"{field}: expected numbers, got {_short(value)}") from None
    kind = raw.dtype.kind
    if kind == "O":
        if any(_not_a_number(x) for x in raw.ravel()):
            raise ScenarioError(f"{field}: expected numbers, got {_short(value)}")
    elif kind not in "iuf":
        raise ScenarioError(f"{field}: expected numbers, got {_short(value)}")
    try:
        return np.asarray(raw, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ScenarioError(f"{field}: expected numbers, got {_short(value)}") from None


def vec2(value: Any, field: str) -> tuple[float, float]:
    """A finite 2-vector as a tuple of floats."""
    try:
        arr = numbers_array(value, field)
    except ScenarioError:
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
        arr = numbers_array(value, field)
    except ScenarioError:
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


# Physical sanity bounds of the scenario readers (TOML and .daa files, the CLI): generous for
# any aircraft encounter, and small enough that squares and fourth powers of the inputs (the
# PTCOT polynomial's coefficients) stay far from floating-point overflow.
MAX_DISTANCE = 1e9
"""Largest coordinate, radius, goal or margin (m) a scenario file may give."""
MAX_SPEED = 1e5
"""Largest speed or speed limit (m/s) a scenario file may give."""
MAX_ACCELERATION = 1e4
"""Largest acceleration or acceleration limit (m/s²) a scenario file may give."""
MAX_HORIZON = 1e9
"""Longest horizon or reaction time (s) a scenario file may give."""

# Work ceilings (issue 29): the sizes a run may ask for, checked before any work starts, so that
# no request ends in an out-of-memory kill or a run without end. Each is stated with the memory
# or time it costs in the README ("Ceilings").
MAX_AIRCRAFT = 10_000
"""Most aircraft of one simulation (``ptcot simulate``, ``super-N``, ``random-airspace``)."""
MAX_STEPS = 1_000_000
"""Most detection steps of one simulation (duration / cd_dt)."""
MAX_AIRCRAFT_STEPS = 100_000_000
"""Most aircraft × detection steps of one simulation."""
MAX_CASES = 100_000
"""Most encounters or situations of one generated suite or campaign."""
MAX_DETECT_AIRCRAFT = 20_000
"""Most aircraft of the detection benchmark. Its traffic fills a fixed 100 km square, so the
conflicts grow with the square of the aircraft: 20,000 give about 3·10⁶ conflicting pairs
(their arrays about 0.2 GB) among 2·10⁸ pairs (``detect_all`` screens them in bounded blocks,
in about 6 s here)."""
MAX_BLUESKY_DETECT = 3_000
"""Most aircraft of the benchmark's BlueSky comparison: BlueSky's ``StateBased`` allocates
several n × n matrices (874 MiB at 2,000 aircraft, about 2 GB at 3,000); above, it is skipped."""


def count(value: Any, field: str, lo: int, hi: int) -> int:
    """An integer in ``[lo, hi]``, else a :class:`ScenarioError` naming ``field`` and the range
    (the largest accepted value included)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
        raise ScenarioError(f"{field}: expected an integer >= {lo}, got {value!r}")
    if value > hi:
        raise ScenarioError(f"{field}: at most {hi:,} accepted, got {int(value):,}")
    return int(value)


def steps(
    duration: float, dt: float, n_aircraft: int, *, dt_field: str, duration_field: str
) -> int:
    """The detection steps of ``duration`` s at ``dt`` s, checked against :data:`MAX_STEPS`
    and :data:`MAX_AIRCRAFT_STEPS` (``n_aircraft`` aircraft); the error names both fields and
    the smallest ``dt`` accepted for that duration."""
    n = math.ceil(duration / dt - 1e-9)
    cap = min(MAX_STEPS, MAX_AIRCRAFT_STEPS // max(n_aircraft, 1))
    if n > cap:
        who = f" for {n_aircraft:,} aircraft" if n_aircraft > 1 else ""
        raise ScenarioError(
            f"{dt_field}: {duration:g} s ({duration_field}) at {dt:g} s is {n:,} detection "
            f"steps{who}; at most {cap:,} accepted "
            f"({dt_field} >= {duration / cap:.3g} s for this {duration_field})"
        )
    return n


def at_most(value: Any, cap: float, field: str, unit: str) -> None:
    """Raise naming ``field`` when a number (or the norm of a vector) exceeds ``cap``."""
    size = float(np.hypot(*value)) if isinstance(value, tuple) else abs(float(value))
    if size > cap:
        what = "magnitude " if isinstance(value, tuple) else ""
        raise ScenarioError(f"{field}: {what}must be at most {cap:g} {unit}, got {size:.3g}")
