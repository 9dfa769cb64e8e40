"""Hypothesis strategies shared by the tests of ``sim.motion`` and ``sim.screen``: piecewise
constant-acceleration trajectories, their last breakpoint finite or not."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import strategies as st

from ptcot_opt import Trajectory

coord = st.floats(-5e4, 5e4, allow_nan=False)
speed = st.floats(-200.0, 200.0, allow_nan=False)
acc = st.floats(-2.0, 2.0, allow_nan=False)


@st.composite
def trajectories(draw, finite=None):
    k = draw(st.integers(1, 5))
    dts = draw(st.lists(st.floats(1.0, 120.0), min_size=k, max_size=k))
    t = np.concatenate([[0.0], np.cumsum(dts)])
    if finite is False or (finite is None and draw(st.booleans())):
        t[-1] = math.inf
    a = np.array([[draw(acc), draw(acc)] for _ in range(k)])
    p0 = (draw(coord), draw(coord))
    v0 = (draw(speed), draw(speed))
    if math.isinf(t[-1]):
        tt = np.concatenate([t[:-1], [t[-2] + 1.0]])
        tr = Trajectory.from_controls(p0, v0, tt, a)
        return Trajectory(t, tr.p, tr.v, tr.a)
    return Trajectory.from_controls(p0, v0, t, a)
