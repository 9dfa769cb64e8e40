"""The method registry: names to planners, loaded lazily, and the :class:`Planner` protocol."""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

from ..exceptions import BackendNotFound, FormulationError
from ..situation import Limits, Situation
from .base import Plan

__all__ = [
    "Planner",
    "available_methods",
    "get_planner",
    "register_method",
    "unregister_method",
]


@runtime_checkable
class Planner(Protocol):
    """What :func:`avoid` needs from a planner object.

    A planner that sets ``multi_hazard = True`` is given any :class:`Situation` (several
    intruders, Traffic, zones); one that does not is only given an
    :class:`~ptcot_opt.Encounter`, and :func:`avoid` answers ``not-found`` for the rest.

    ``options`` maps each accepted option name to its default; :func:`avoid` rejects any other
    name with :class:`FormulationError` before calling :meth:`plan`. A planner that declares
    ``time_limit`` receives the checked budget (s) and must return within it (polling a
    :class:`Deadline`); one that does not is called without it.
    """

    name: str
    options: Mapping[str, Any]

    def plan(self, situation: Situation, limits: Limits, **options: Any) -> Plan: ...


# name -> "module:attribute" (imported lazily: planner modules import this module)
_REGISTRY: dict[str, str | Planner] = {
    "thesis-position": "ptcot_opt.planners.rules.position:ThesisPosition",
    "thesis-position-smooth": "ptcot_opt.planners.rules.smooth:ThesisPositionSmooth",
    "thesis-speed": "ptcot_opt.planners.rules.speed:ThesisSpeed",
    "thesis": "ptcot_opt.planners.rules.selection:ThesisSelection",
    "qp-speed": "ptcot_opt.planners.qp_speed:QPSpeed",
    "nlp-heading": "ptcot_opt.planners.nlp:NLPHeading",
    "nlp-path": "ptcot_opt.planners.nlp:NLPPath",
    "scp-path": "ptcot_opt.planners.scp:SCPPath",
    "mvp": "ptcot_opt.planners.mvp:MVP",
    "bands-resolution": "ptcot_opt.planners.bands:BandsPlanner",
}
# optional third-party modules a method needs
_REQUIRES: dict[str, str] = {"mvp": "bluesky"}
_LOADED: dict[str, Planner] = {}


def register_method(name: str, planner: str | Planner, *, requires: str | None = None) -> None:
    """Register a planner under ``name`` ("module:attr" string or a Planner object)."""
    if not isinstance(name, str) or not name:
        raise FormulationError("name: a method name must be a non-empty string")
    _REGISTRY[name] = planner
    _LOADED.pop(name, None)
    if requires:
        _REQUIRES[name] = requires


def unregister_method(name: str) -> None:
    """Remove a registered method (e.g. one a test registered); unknown names are ignored."""
    _REGISTRY.pop(name, None)
    _LOADED.pop(name, None)
    _REQUIRES.pop(name, None)


def _module_exists(target: str) -> bool:
    module = target.split(":", 1)[0]
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def available_methods() -> list[str]:
    """Registered methods whose module and optional dependencies are installed."""
    out = []
    for name, target in _REGISTRY.items():
        need = _REQUIRES.get(name)
        if need and not _module_exists(need):
            continue
        if isinstance(target, str) and not _module_exists(target):
            continue
        out.append(name)
    return out


def get_planner(method: str | Planner) -> Planner:
    """Resolve a method name (or pass a Planner through)."""
    if not isinstance(method, str):
        if isinstance(method, Planner):
            return method
        raise BackendNotFound(
            f"method: expected a method name or a Planner object, got {type(method).__name__}"
        )
    if method in _LOADED:
        return _LOADED[method]
    names = available_methods()
    if method not in names:
        raise BackendNotFound(
            f"method: unknown or unavailable method {method!r}; available: {', '.join(names)}"
        )
    target = _REGISTRY[method]
    if isinstance(target, str):
        module, attr = target.split(":", 1)
        obj = getattr(importlib.import_module(module), attr)
        planner: Planner = obj() if isinstance(obj, type) else obj
    else:
        planner = target
    _LOADED[method] = planner
    return planner
