"""``ptcot_opt.planning.registry``: method names to planners, loaded lazily; what is available
depends on what is installed; user planners are registered and removed by name."""

from __future__ import annotations

import pytest

from ptcot_opt.exceptions import BackendNotFound, FormulationError
from ptcot_opt.planning import (
    NoManoeuvre,
    Plan,
    Planner,
    Status,
    available_methods,
    get_planner,
    register_method,
    unregister_method,
)

BUILT_IN = [
    "thesis-position", "thesis-position-smooth", "thesis-speed", "thesis", "qp-speed",
    "nlp-heading", "nlp-path", "scp-path", "bands-resolution",
]  # fmt: skip


class _Keep:
    name = "test-registry-keep"
    options: dict = {}

    def plan(self, situation, limits, **options):
        return Plan(Status.NOT_FOUND, "kept", situation.nominal(), NoManoeuvre(), None)


def test_the_built_in_methods_resolve_to_planners_of_their_name() -> None:
    names = available_methods()
    assert all(m in names for m in BUILT_IN)
    for m in BUILT_IN:
        p = get_planner(m)
        assert isinstance(p, Planner) and p.name == m
        assert get_planner(m) is p  # loaded once
    assert get_planner(p) is p  # a Planner passes through


def test_unknown_methods_list_the_available_ones() -> None:
    with pytest.raises(BackendNotFound, match=r"unknown or unavailable method 'nope'.*nlp-path"):
        get_planner("nope")
    with pytest.raises(BackendNotFound, match="expected a method name or a Planner"):
        get_planner(42)  # type: ignore[arg-type]


def test_register_and_unregister() -> None:
    keep = _Keep()
    register_method(keep.name, keep)
    try:
        assert keep.name in available_methods() and get_planner(keep.name) is keep
    finally:
        unregister_method(keep.name)
    assert keep.name not in available_methods()
    unregister_method(keep.name)  # unknown names are ignored
    with pytest.raises(FormulationError, match="name"):
        register_method("", keep)


def test_a_method_whose_module_or_dependency_is_missing_is_unavailable() -> None:
    register_method("test-registry-ghost", "no_such_module_for_ptcot:Planner")
    register_method("test-registry-needs", _Keep(), requires="no_such_module_for_ptcot")
    try:
        names = available_methods()
        assert "test-registry-ghost" not in names and "test-registry-needs" not in names
        with pytest.raises(BackendNotFound, match="test-registry-ghost"):
            get_planner("test-registry-ghost")
    finally:
        unregister_method("test-registry-ghost")
        unregister_method("test-registry-needs")
