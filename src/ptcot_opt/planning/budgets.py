"""Work budgets: the :class:`Deadline` every planner polls. Searches stop at counts (solver
iterations here; starts and nodes in the searches themselves), so that the same input gives the
same plan on a quiet or a loaded machine; the wall clock is the fail-safe, and a plan it cut
says so (``plan.stats.extra["cut_by"]``)."""

from __future__ import annotations

import time

__all__ = ["Deadline"]


class Deadline:
    """A wall-clock budget started now (``time.perf_counter``), and optionally a work budget
    of solver iterations: planners poll it in their loops and hand :meth:`remaining` to
    their solvers (IPOPT's ``max_wall_time``, ...).

    The work budget (``iterations``; None: none) is what decides: a search that stops on it
    stops at the same point on any machine. The wall clock is the fail-safe. ``cut`` records
    which of them ended the work, the first time :meth:`expired` said so: ``"budget"``,
    ``"clock"``, or ``""`` while neither has.
    """

    __slots__ = ("cut", "iterations", "limit", "spent", "start")

    def __init__(self, limit: float, iterations: int | None = None) -> None:
        self.limit = float(limit)
        self.start = time.perf_counter()
        self.iterations = None if iterations is None else int(iterations)
        self.spent = 0
        self.cut = ""

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def remaining(self) -> float:
        return self.limit - self.elapsed()

    def spend(self, iterations: int) -> None:
        """Count ``iterations`` solver iterations against the work budget."""
        self.spent += int(iterations)

    @property
    def budget_spent(self) -> bool:
        return self.iterations is not None and self.spent >= self.iterations

    def expired(self) -> bool:
        if self.budget_spent:
            self.cut = self.cut or "budget"
            return True
        if self.elapsed() >= self.limit:
            self.cut = self.cut or "clock"
            return True
        return False

    def message(self) -> str:
        if self.cut == "budget":
            return f"iteration budget of {self.iterations} spent (iter_budget option)"
        return f"time limit of {self.limit:g} s reached (time_limit option)"
