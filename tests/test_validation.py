"""``_validation``: the library's validators take numbers only (numpy's among them) and name
the field."""

from __future__ import annotations

import math
import re

import pytest

from ptcot_opt import Aircraft, Limits, ScenarioError, scenarios


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: Aircraft((0, 0), (100, 0), "5"), "radius: expected a number, got '5'"),
        (lambda: Aircraft((0, 0), (100, 0), True), "radius: expected a number"),
        (lambda: Aircraft(("0", 0), (100, 0), 5), "position"),
        (lambda: Aircraft((True, 0), (100, 0), 5), "position"),
        (lambda: Aircraft((0, 0), (100, 0), 5, acceleration=(b"1", 0)), "acceleration"),
        (lambda: Aircraft((10**400, 0), (100, 0), 5), "position"),
        (lambda: Limits(v_max="200"), "v_max: expected a number"),
        (lambda: Limits(a_max=1 + 2j), "a_max: expected a number"),
        (lambda: scenarios.thesis("5.1", 1).replace(horizon="300"), "horizon: expected a number"),
    ],
)
def test_library_validators_take_numbers_only(build, match) -> None:
    with pytest.raises(ScenarioError, match=re.escape(match)):
        build()


def test_numpy_numbers_are_numbers() -> None:
    import numpy as np

    ac = Aircraft(np.array([1.0, 2.0]), (np.float32(100), np.int64(0)), np.float64(5))
    assert ac.radius == 5.0 and ac.velocity == (100.0, 0.0)
    assert Limits(v_max=np.array(200.0)).v_max == 200.0


def test_trajectory_input_errors_name_the_field() -> None:
    from ptcot_opt.kinematics import Trajectory

    with pytest.raises(ScenarioError, match="^t: expected numbers"):
        Trajectory(t=["a", "b"], p=[[0, 0]], v=[[1, 0]], a=[[0, 0]])
    with pytest.raises(ScenarioError, match="^t: expected numbers"):
        Trajectory(t=["0", "1"], p=[[0, 0]], v=[[1, 0]], a=[[0, 0]])
    with pytest.raises(ScenarioError, match="^name: expected a string"):
        Trajectory(t=[0, 1], p=[[0, 0]], v=[[1, 0]], a=[[0, 0]], name=3)
    tr = Trajectory(t=[0, math.inf], p=[[0, 0]], v=[[1, 0]], a=[[0, 0]])
    for bad in ("x", ["1"], [True], None):
        with pytest.raises(ScenarioError, match="^t: expected numbers"):
            tr.position(bad)
    with pytest.raises(ScenarioError, match="^t: expected numbers"):
        tr.velocity("x")
    assert tr.position(3).tolist() == [3.0, 0.0]
