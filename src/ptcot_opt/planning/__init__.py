"""The planning frame: :class:`Plan`, :class:`Status`, the method registry, the declared
options, and :func:`avoid`.

Every planner, rule-based or optimal, plugs in here. :func:`avoid` looks the method up, checks
its options once, skips the work when there is no conflict, runs the planner within its time
limit, and then certifies the returned trajectory itself with
:func:`~ptcot_opt.certify.verify` (the exact piecewise PTCOT test against every hazard). A
safe status is kept only when that certificate is ``ok``; a solved but unsafe plan is
downgraded to ``uncertified``. A planner that crashes yields a ``solver-error`` plan, never a
leaked backend traceback.
"""

from ..situation import Encounter, Limits, Situation
from .avoid import (
    avoid,
    certify,
    check_options,
    default_resofach,
    no_conflict_plan,
    option_number,
    run_many,
    warm_options,
)
from .base import (
    DEFAULT_TIME_LIMIT,
    Manoeuvre,
    NoManoeuvre,
    Plan,
    SolveStats,
    Status,
)
from .budgets import Deadline
from .options import Option, Options, parse_assignment, parse_spec, parse_value
from .registry import (
    Planner,
    available_methods,
    get_planner,
    register_method,
    unregister_method,
)

__all__ = [
    "DEFAULT_TIME_LIMIT",
    "Deadline",
    "Encounter",
    "Limits",
    "Manoeuvre",
    "NoManoeuvre",
    "Option",
    "Options",
    "Plan",
    "Planner",
    "Situation",
    "SolveStats",
    "Status",
    "available_methods",
    "avoid",
    "certify",
    "check_options",
    "default_resofach",
    "get_planner",
    "no_conflict_plan",
    "option_number",
    "parse_assignment",
    "parse_spec",
    "parse_value",
    "register_method",
    "run_many",
    "unregister_method",
    "warm_options",
]
