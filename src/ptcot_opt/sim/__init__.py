"""Closed-loop traffic simulation: many aircraft replanning with any planner as the picture
changes, measured exactly with the metrics of BlueSky's conflict-resolution studies.

>>> from ptcot_opt.sim import super_ring, simulate
>>> result = simulate(super_ring(4), "none", duration=10)
>>> result.duration, len(result.tracks)
(10.0, 4)

See ``formulations/sim.md`` for the loop, the resume step, the cooperation rules and the
metrics' definitions.
"""

from ..planning import default_resofach
from .loop import COOPERATION, MAX_DURATION, PREDICT, SimEvent, SimResult, simulate
from .scenario import (
    DENSITY_LEVELS,
    SimAircraft,
    SimScenario,
    flows,
    load_scenario,
    load_scenario_toml,
    random_airspace,
    super_ring,
)

__all__ = [
    "COOPERATION",
    "DENSITY_LEVELS",
    "MAX_DURATION",
    "PREDICT",
    "SimAircraft",
    "SimEvent",
    "SimResult",
    "SimScenario",
    "default_resofach",
    "flows",
    "load_scenario",
    "load_scenario_toml",
    "random_airspace",
    "simulate",
    "super_ring",
]
