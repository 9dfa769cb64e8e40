"""The tests mirror the package (issue 31, item 6): the tests of ``src/ptcot_opt/a/b.py`` are
in ``tests/a/test_b.py``, or in ``tests/a/test_b_<aspect>.py`` when one file would be too many.

* A test file is named after a module at the mirrored path: ``tests/<dir>/test_<name>.py``
  (``_<aspect>`` suffixes allowed) where ``src/ptcot_opt/<dir>/<name>.py`` exists, or
  ``_<name>.py`` (a private module: ``test_validation.py`` for ``_validation.py``), or the
  package ``<dir>/<name>/`` whose ``__init__.py`` has logic of its own (``test_cli_contract.py``
  for ``cli/__init__.py``'s ``main``). A stale or misplaced file fails, such as a flat
  ``tests/test_sim.py``.
* The tests of the whole package, no one module's, are the three named in ``WHOLE_PACKAGE``.
* Every test directory is a package (an ``__init__.py``), so that equal base names in two
  directories do not clash, except one named after a standard-library module (``io``): a
  package ``io`` would shadow it, so its test files are top-level modules and their names must
  be unique.
* The modules with logic (a function or method of their own) that have no test file of their
  name yet are exactly ``UNTESTED``: give one a test file and take it out of the set; a new
  module with logic comes with its test file or goes into the set, where a reviewer sees it.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import ptcot_opt

SRC = Path(ptcot_opt.__file__).parent
TESTS = Path(__file__).parent

#: tests of the package as a whole, not of one module
WHOLE_PACKAGE = {
    "test_golden.py": "the golden plans of every method on the thesis suite",
    "test_imports.py": "no import cycle anywhere in the package",
    "test_layout.py": "this file: the tests mirror the package",
}

#: modules with logic that have no test file of their name yet (many are exercised through
#: their package's other tests: the rules' speed_* through test_speed.py, qp_speed's pieces
#: through test_planner*.py, sim.io through sim/test_metrics.py, cli.plot through
#: cli/test_compare.py)
UNTESTED = {
    "cli._common",
    "cli.plot",
    "comparison.detect_bench",
    "comparison.figures",
    "comparison.machine",
    "comparison.tables",
    "conflict_bands._exact",
    "conflict_bands._scene",
    "conflict_bands._search",
    "detection._core",
    "peers.bluesky_detection",
    "peers.detection",
    "peers.plugin_file",
    "peers.runner",
    "planners.nlp.heading",
    "planners.nlp.path",
    "planners.nlp.setup",
    "planners.qp_speed.assemble",
    "planners.qp_speed.orders",
    "planners.qp_speed.problem",
    "planners.qp_speed.proof",
    "planners.rules.dogleg",
    "planners.rules.speed_command",
    "planners.rules.speed_proof",
    "planners.rules.speed_search",
    "planners.rules.speed_setup",
    "sim.agents",
    "sim.io",
    "solvers.cvxpy",
}


def _has_logic(path: Path) -> bool:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return any(isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef) for n in ast.walk(tree))


def _module_at(package: Path, name: str) -> str | None:
    """The module ``name`` of the source directory ``package`` (relative to ``SRC``) as a dotted
    name, if there is one a test file may be named after."""
    where = SRC / package
    parts = package.parts
    for candidate in (where / f"{name}.py", where / f"_{name}.py"):
        if candidate.is_file() and candidate.name != "__init__.py":
            return ".".join((*parts, candidate.stem))
    init = where / name / "__init__.py"
    if init.is_file() and _has_logic(init):
        return ".".join((*parts, name))
    return None


def module_of(test_file: Path) -> str | None:
    """The module a test file (a path relative to ``tests/``) is named after: the longest prefix
    of its name, cut at underscores, that is a module of the mirrored package; None if none."""
    package = test_file.parent
    if not (SRC / package / "__init__.py").is_file():
        return None
    words = test_file.stem.removeprefix("test_").split("_")
    for k in range(len(words), 0, -1):
        found = _module_at(package, "_".join(words[:k]))
        if found is not None:
            return found
    return None


def _test_files() -> list[Path]:
    return sorted(p.relative_to(TESTS) for p in TESTS.rglob("test_*.py"))


def _logic_modules() -> set[str]:
    out = set()
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        if parts and parts != ("__main__",) and _has_logic(path):
            out.add(".".join(parts))
    return out


def test_every_test_file_is_named_after_a_module_at_the_mirrored_path() -> None:
    stray = [str(f) for f in _test_files() if str(f) not in WHOLE_PACKAGE and module_of(f) is None]
    assert stray == [], "test files named after no module at their mirrored path"


def test_the_whole_package_tests_exist_at_the_root() -> None:
    assert all((TESTS / name).is_file() for name in WHOLE_PACKAGE)


def test_every_test_directory_is_a_package_unless_it_would_shadow_the_standard_library() -> None:
    dirs = {f.parent for f in _test_files()} - {Path(".")}
    shadowing = {d for d in dirs if d.parts[0] in sys.stdlib_module_names}
    assert all((TESTS / d / "__init__.py").is_file() for d in dirs - shadowing)
    assert not any((TESTS / d / "__init__.py").exists() for d in shadowing)
    top_level = [f.stem for f in _test_files() if f.parent == Path(".") or f.parent in shadowing]
    assert len(top_level) == len(set(top_level)), "two top-level test modules share a name"


def test_the_modules_without_a_test_file_are_the_listed_ones() -> None:
    tested = {module_of(f) for f in _test_files()}
    assert _logic_modules() - tested == UNTESTED


def test_the_mapping_finds_modules_and_catches_misplaced_files() -> None:
    assert module_of(Path("sim/test_replan.py")) == "sim.replan"
    assert module_of(Path("detection/test_single_properties.py")) == "detection.single"
    assert module_of(Path("planners/rules/test_grid_search.py")) == "planners.rules.grid_search"
    assert module_of(Path("test_validation.py")) == "_validation"
    assert module_of(Path("test_cli_contract.py")) == "cli"  # cli/__init__.py's main
    assert module_of(Path("test_conflict_bands.py")) == "conflict_bands"
    # the flat names of before, and a file in the wrong subpackage, name no module there
    stale = [
        "test_sim.py",
        "test_sim_cli.py",
        "test_nlp.py",
        "test_detection.py",
        "planners/test_grid_search.py",
        "sim/test_resolver.py",
        "nowhere/test_loop.py",
    ]
    assert [f for f in stale if module_of(Path(f)) is not None] == []
