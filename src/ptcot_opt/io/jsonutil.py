"""One JSON helper: numpy values, enums, non-finite floats and manoeuvres to plain JSON."""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["to_jsonable"]


def to_jsonable(x: Any, *, infinite: str = "text") -> Any:
    """``x`` with numpy arrays and scalars as lists and numbers, enums as their values, NaN as
    ``None``, and objects with ``as_dict()`` (manoeuvres, certificates) as their dicts,
    recursively. Infinities become ``"inf"``/``"-inf"`` (``infinite="text"``) or ``None``
    (``infinite="null"``, for tables of numbers). The result dumps with ``allow_nan=False``."""
    if isinstance(x, enum.Enum):
        return x.value
    if isinstance(x, np.ndarray):
        return to_jsonable(x.tolist(), infinite=infinite)
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        if math.isnan(x) or infinite == "null":
            return None
        return "inf" if x > 0 else "-inf"
    as_dict = getattr(x, "as_dict", None)
    if callable(as_dict) and not isinstance(x, type):
        return to_jsonable(as_dict(), infinite=infinite)
    if isinstance(x, Mapping):
        return {str(k): to_jsonable(v, infinite=infinite) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [to_jsonable(v, infinite=infinite) for v in x]
    return x
