"""Helpers shared by the subcommands."""

from __future__ import annotations

from collections.abc import Sequence

from ..exceptions import ScenarioError
from ..planning import Encounter
from ..scenarios import load_suite


def encounters_from(
    scenario: Sequence[str], suite: str | None, *, aliases: dict[str, str] | None = None
) -> list[Encounter]:
    """The encounters named by positional scenario files or by ``--suite`` (not both).

    Files may be TOML or ``.daa`` (whatever :func:`~ptcot_opt.scenarios.load_suite` reads);
    ``aliases`` renames suites (``ptcot detect`` shows every thesis table for "thesis").
    """
    if suite and scenario:
        raise ScenarioError("scenario: give scenario files or --suite, not both")
    if suite:
        return load_suite((aliases or {}).get(suite, suite))
    if not scenario:
        raise ScenarioError("scenario: give a scenario TOML file or --suite thesis")
    return [enc for path in scenario for enc in load_suite(path)]
