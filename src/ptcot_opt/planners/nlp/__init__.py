"""nlp-heading and nlp-path (formulations/nlp-heading.md, formulations/nlp-path.md)."""

from .planner import NLPHeading, NLPPath

__all__ = ["NLPHeading", "NLPPath"]
