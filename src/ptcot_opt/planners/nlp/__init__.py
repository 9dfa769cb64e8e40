"""nlp-heading and nlp-path (formulations/nlp-heading.md, formulations/nlp-path.md).

:mod:`.setup` (grid, frame, units, window), :mod:`.heading` and :mod:`.path` (the two
stage-wise formulations), :mod:`.starts` (warm starts) and :mod:`.planner` (the planners).
"""

from .planner import NLPHeading, NLPManoeuvre, NLPPath

__all__ = ["NLPHeading", "NLPManoeuvre", "NLPPath"]
