"""One JSON helper: numpy values, enums, non-finite floats and manoeuvres to plain JSON."""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["to_jsonable"]


def to_jsonable(x: Any) -> Any:
    """``x`` with numpy arrays and scalars as lists and numbers, enums as their values, NaN as
    ``None`` and infinities as ``"inf"``/``"-inf"``, and objects with ``as_dict()`` (manoeuvres,
    certificates) as their dicts, recursively. The result dumps with ``allow_nan=False``."""
    if isinstance(x, enum.Enum):
        return x.value
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
    as_dict = getattr(x, "as_dict", None)
    if callable(as_dict) and not isinstance(x, type):
        return to_jsonable(as_dict())
    if isinstance(x, Mapping):
        return {str(k): to_jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [to_jsonable(v) for v in x]
    return x
