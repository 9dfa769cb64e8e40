"""ptcot_opt: exact PTCOT conflict detection and certified avoidance for UAVs.

See README.md for the conventions (SI units; headings in degrees counter-clockwise from +x).
"""

from . import scenarios
from .certify import Certificate, HazardRecord, verify
from .conflict_bands import bands
from .detection import (
    Conflict,
    detect,
    detect_all,
    detect_batch,
    pt_intercept,
)
from .exceptions import BackendNotFound, FormulationError, PtcotError, ScenarioError, SolverError
from .hazards import Traffic, Zone
from .kinematics import (
    Aircraft,
    Segment,
    Trajectory,
    heading_to_track,
    track_to_heading,
    velocity_from_heading,
    velocity_from_track,
)
from .planning import (
    Manoeuvre,
    Plan,
    Planner,
    SolveStats,
    Status,
    available_methods,
    avoid,
    register_method,
)
from .situation import Encounter, HazardConflict, Limits, Situation, conflicts

__version__ = "0.1.0"

__all__ = [
    "Aircraft",
    "BackendNotFound",
    "Certificate",
    "Conflict",
    "Encounter",
    "FormulationError",
    "HazardConflict",
    "HazardRecord",
    "Limits",
    "Manoeuvre",
    "Plan",
    "Planner",
    "PtcotError",
    "ScenarioError",
    "Segment",
    "Situation",
    "SolveStats",
    "SolverError",
    "Status",
    "Traffic",
    "Trajectory",
    "Zone",
    "__version__",
    "available_methods",
    "avoid",
    "bands",
    "conflicts",
    "detect",
    "detect_all",
    "detect_batch",
    "heading_to_track",
    "pt_intercept",
    "register_method",
    "scenarios",
    "track_to_heading",
    "velocity_from_heading",
    "velocity_from_track",
    "verify",
]
