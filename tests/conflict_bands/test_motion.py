"""``conflict_bands.motion``: the kinematic turn model keeps the limits and ends on the
new track."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptcot_opt import Limits, Trajectory
from ptcot_opt.certify import check_bounds
from ptcot_opt.conflict_bands.motion import TURN_STEP, piece_duration, turn_controls


@pytest.mark.parametrize("rate", [math.radians(3.0), None, math.radians(10.0)])
def test_kinematic_turn_respects_the_limits_and_ends_on_track(rate: float | None) -> None:
    lim = Limits(turn_rate_max=rate, a_max=2.0, v_min=50, v_max=200)
    v0 = np.array([100.0, 0.0])
    for dpsi in (math.radians(37.3), -math.radians(179.0), TURN_STEP, 0.5 * TURN_STEP):
        dur, acc = turn_controls(v0, dpsi, lim)
        t = np.concatenate([[0.0], np.cumsum(dur)])
        traj = Trajectory.from_controls((0, 0), v0, t, acc)
        assert check_bounds(traj, lim, t[-1], nominal_speed=100.0) == ()
        _, v_end = traj.end_state()
        assert math.atan2(v_end[1], v_end[0]) == pytest.approx(dpsi, abs=1e-12)
        assert float(np.hypot(*v_end)) == pytest.approx(100.0, rel=1e-12)
    # the average rate: a_max / V here (1.15°/s < 3°/s) to within the chord factor
    D = float(piece_duration(TURN_STEP, 100.0, Limits()))
    assert pytest.approx(2.0 / 100.0, rel=1e-4) == TURN_STEP / D
