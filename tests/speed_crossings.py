"""The random crossing of the speed-change tests (thesis-speed and qp-speed): the own aircraft
flies east, the intruder crosses its path, both at constant velocity."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from hypothesis import strategies as st

from ptcot_opt import Aircraft, Encounter, Limits


@st.composite
def crossing(
    draw: Any,
    *,
    angle: tuple[float, float],
    radius: tuple[float, float],
    t_cross: tuple[float, float],
    limits: Callable[[Any, float], Limits],
) -> Encounter:
    """Own speed in [60, 200] m/s, intruder speed in [50, 200], crossing angle in ``angle``
    (deg), both radii in ``radius`` (m), the intruder at the crossing point at ``t_cross``
    (s) and the own aircraft off it by an along-track miss of up to 0.8 radii; horizon 250 s
    and ``limits(draw, own speed)``."""
    v_own = draw(st.floats(60.0, 200.0))
    v_int = draw(st.floats(50.0, 200.0))
    theta = draw(st.floats(*angle))
    r = draw(st.floats(*radius))
    t_c = draw(st.floats(*t_cross))
    miss = draw(st.floats(-0.8, 0.8)) * r  # along-track miss at the nominal crossing
    own = Aircraft((-v_own * t_c + miss, 0.0), (v_own, 0.0), r)
    h = math.radians(-theta)
    vi = np.array([math.cos(h), math.sin(h)]) * v_int
    intr = Aircraft(tuple(-vi * t_c), tuple(vi), r)
    return Encounter(own, intr, horizon=250.0, limits=limits(draw, v_own))
