"""``io.jsonutil``: numpy values, enums, non-finite floats and objects with ``as_dict`` become
plain JSON, recursively."""

from __future__ import annotations

import enum
import json
import math

import numpy as np

from ptcot_opt.io.jsonutil import to_jsonable


class _Colour(enum.Enum):
    RED = "red"


class _Record:
    def as_dict(self) -> dict:
        return {"speed": np.float64(math.inf), "side": np.int64(-1)}


def test_numpy_enums_and_objects_become_plain_values() -> None:
    doc = {
        1: np.array([[1.0, 2.0]]),
        "flag": np.bool_(True),
        "n": np.int32(7),
        "colour": _Colour.RED,
        "record": _Record(),
        "pair": (np.float32(0.5), "x"),
    }
    got = to_jsonable(doc)
    assert got == {
        "1": [[1.0, 2.0]],
        "flag": True,
        "n": 7,
        "colour": "red",
        "record": {"speed": "inf", "side": -1},
        "pair": [0.5, "x"],
    }
    assert type(got["n"]) is int and type(got["flag"]) is bool
    json.dumps(got, allow_nan=False)  # plain JSON, nothing left that needs allow_nan


def test_non_finite_floats() -> None:
    values = [math.nan, math.inf, -math.inf, np.float64(math.nan), 1.5]
    assert to_jsonable(values) == [None, "inf", "-inf", None, 1.5]
    assert to_jsonable(values, infinite="null") == [None, None, None, None, 1.5]
    assert to_jsonable(np.array([math.inf, 2.0]), infinite="null") == [None, 2.0]
