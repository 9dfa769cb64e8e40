"""Shared test configuration: deterministic hypothesis profile, headless matplotlib, and the
fixtures several test files use."""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import Any

import matplotlib
import pytest
from hypothesis import HealthCheck, settings

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")

# "ci" (the default) is reproducible; "thorough" draws many more fresh examples
for _name, _derandomize, _examples in (("ci", True, 60), ("thorough", False, 2000)):
    settings.register_profile(
        _name,
        derandomize=_derandomize,
        deadline=None,
        max_examples=_examples,
        suppress_health_check=[HealthCheck.too_slow],
    )
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


def _pin_hypothesis_constants() -> None:
    """Hypothesis (6.1xx) mixes the literals it finds in every imported module of this project
    into its examples, and scans a module only once it has been imported, by whichever test ran
    before. So with ``derandomize`` the examples still changed with any edit of ``src/`` (ten
    floats moved between modules changed a qp-speed test's examples) and with the order and
    subset of tests run. Pinning that pool to empty makes the "ci" profile's examples depend
    on the test alone. (Internal API: if it moves, nothing is pinned and the tests still run.)"""
    try:
        from hypothesis.internal.conjecture import providers
    except ImportError:  # pragma: no cover
        return
    if hasattr(providers, "_get_local_constants") and hasattr(providers, "Constants"):
        empty = providers.Constants()
        providers._get_local_constants = lambda: empty


_pin_hypothesis_constants()


class _Relabels:
    """thesis-position's certified path under another status (not-found keeps the nominal
    path): whoever counts statuses must count by status, whichever planner returns which."""

    options: dict = {}

    def __init__(self, name: str, status: Any) -> None:
        self.name, self.status = name, status

    def plan(self, encounter: Any, limits: Any, **options: Any) -> Any:
        from ptcot_opt import Plan, Status, avoid
        from ptcot_opt.planning import NoManoeuvre

        traj = (
            encounter.nominal()
            if self.status is Status.NOT_FOUND
            else avoid(encounter, "thesis-position", limits=limits).trajectory
        )
        return Plan(self.status, "by design", traj, NoManoeuvre(reason="test"), None)


@pytest.fixture
def relabelled() -> Iterator[list[str]]:
    """Two registered methods, ``test-local`` (locally-optimal) and ``test-lost`` (not-found),
    unregistered afterwards; yields their names."""
    from ptcot_opt import Status, register_method
    from ptcot_opt.planning import unregister_method

    names = {"test-local": Status.LOCALLY_OPTIMAL, "test-lost": Status.NOT_FOUND}
    for name, status in names.items():
        register_method(name, _Relabels(name, status))
    yield list(names)
    for name in names:
        unregister_method(name)


@pytest.fixture
def dask_cluster() -> Iterator[tuple[Any, Any]]:
    """An in-process Dask cluster of one single-threaded worker and its client (skipped
    without ``distributed``)."""
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        yield cluster, client
