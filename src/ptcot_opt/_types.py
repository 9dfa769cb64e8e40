"""The package's array aliases, written once (issue 31): every module imports them from here.

``FloatArray`` is a float64 array, ``IntArray`` an int64 one, ``BoolArray`` a boolean one; SI
units as everywhere (the dimension is in the name or the docstring of what holds them).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["BoolArray", "FloatArray", "IntArray"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]
