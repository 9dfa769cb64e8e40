"""qp-speed: the optimal speed profile along the nominal path (formulations/qp-speed.md)."""

from .planner import QPSpeed

__all__ = ["QPSpeed"]
