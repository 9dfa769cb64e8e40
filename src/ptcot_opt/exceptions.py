"""The package's exception family.

Every error that ptcot_opt raises on purpose is a :class:`PtcotError`. Bad input raises
:class:`ScenarioError` with the offending field's name in the message; an unknown method or
backend raises :class:`BackendNotFound`; a malformed problem or option raises
:class:`FormulationError`. A solver that fails while solving is reported as a status on the
result (``Plan.status``), never as a leaked backend traceback; :class:`SolverError` is kept for
callers that explicitly ask for an exception.
"""

from __future__ import annotations

__all__ = ["BackendNotFound", "FormulationError", "PtcotError", "ScenarioError", "SolverError"]


class PtcotError(Exception):
    """Base class of every error raised by ptcot_opt."""


class ScenarioError(PtcotError, ValueError):
    """Invalid input data: a field is missing, non-finite, of the wrong shape or out of range.

    The message always names the field, e.g. ``"radius: must be > 0, got -1.0"``.
    """


class FormulationError(PtcotError, ValueError):
    """A problem cannot be formulated: an unknown option, or options that contradict each other."""


class BackendNotFound(PtcotError, LookupError):
    """An unknown method, suite or backend name, or one whose optional dependency is missing."""


class SolverError(PtcotError, RuntimeError):
    """A numerical backend failed in a way that cannot be expressed as a result status."""
