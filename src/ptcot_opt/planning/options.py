"""Planner options, declared once: a name, a type, a default, bounds, and a line of text.

A planner declares its options as an :class:`Options` set of :class:`Option` fields::

    options = Options(
        step=Option(1e-4, "float", lo=0.0, lo_open=True, doc="grid step of t1 (s)"),
        side=Option("auto", "choice", choices=("auto", "left", "right", "best")),
    )

:func:`~ptcot_opt.planning.avoid` parses the caller's options against it once, before the
planner runs: an unknown name, a value of the wrong type or out of bounds raises
:class:`~ptcot_opt.exceptions.FormulationError` naming the option, and the planner receives
every option, typed and checked, as keyword arguments. ``time_limit`` is part of every set.
An ``Options`` is also a read-only mapping from each name to its default, so ``dict(planner.
options)`` lists the defaults.

**One grammar for options written as text** (:func:`parse_value`, :func:`parse_assignment`,
:func:`parse_spec`), whatever the entry: the method suffix ``nlp-path:time_limit=5,n_steps=100``
(``ptcot simulate --method``, ``ptcot bench --methods``), ``ptcot avoid -o KEY=VALUE``, ``ptcot
compare --option METHOD:KEY=VALUE``, ``ptcot bluesky --option`` and the plugin's ``PTCOT
OPTION`` (BlueSky upper-cases its commands: the plugin lower-cases their text first). A TOML
file's values are typed already. The values are then checked once, by the planner's
:class:`Options`, with the option's name in the error.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from ..exceptions import FormulationError
from ..kinematics import Trajectory

__all__ = [
    "TIME_LIMIT",
    "Option",
    "Options",
    "parse_assignment",
    "parse_spec",
    "parse_value",
]

_KINDS = ("float", "int", "bool", "choice", "mapping", "trajectory", "any")


@dataclass(frozen=True, slots=True)
class Option:
    """One declared option.

    kind : ``"float"``, ``"int"``, ``"bool"``, ``"choice"`` (one of ``choices``),
        ``"mapping"`` (a dict of backend settings, passed through), ``"trajectory"`` (a
        :class:`~ptcot_opt.Trajectory`, e.g. a warm start) or ``"any"`` (no check).
    lo, hi : bounds for numbers (inclusive unless ``lo_open``/``hi_open``); numbers must be
        finite unless ``hi`` is ``inf``.
    optional : ``None`` is accepted too.
    doc : one line for ``--help`` tables and the README.
    """

    default: Any
    kind: str = "float"
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[Any, ...] = ()
    optional: bool = False
    doc: str = ""

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise FormulationError(f"kind: expected one of {', '.join(_KINDS)}, got {self.kind!r}")

    def parse(self, name: str, value: Any) -> Any:
        """``value`` checked and converted; FormulationError names ``name`` otherwise."""
        if value is None and self.optional:
            return None
        kind = self.kind
        if kind == "any":
            return value
        if kind == "bool":
            if not isinstance(value, bool):
                raise FormulationError(f"{name}: expected true or false, got {value!r}")
            return value
        if kind == "choice":
            # True is not 1: a choice matches only a value of the same boolean-ness
            if not any(
                c == value and isinstance(c, bool) == isinstance(value, bool) for c in self.choices
            ):
                allowed = ", ".join(repr(c) for c in self.choices)
                raise FormulationError(f"{name}: expected one of {allowed}, got {value!r}")
            return value
        if kind == "mapping":
            if not isinstance(value, Mapping):
                raise FormulationError(f"{name}: expected a mapping of settings, got {value!r}")
            return dict(value)
        if kind == "trajectory":
            if not isinstance(value, Trajectory):
                raise FormulationError(f"{name}: expected a Trajectory, got {type(value).__name__}")
            return value
        # numbers: never a bool or a string
        if isinstance(value, (bool, str, bytes)):
            raise FormulationError(f"{name}: expected a number, got {value!r}")
        if kind == "int":
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            if not isinstance(value, int) and not hasattr(value, "__index__"):
                raise FormulationError(f"{name}: expected an integer, got {value!r}")
            out: float | int = int(value)
        else:
            try:
                out = float(value)
            except (TypeError, ValueError, OverflowError):
                raise FormulationError(f"{name}: expected a number, got {value!r}") from None
            if math.isnan(out) or (math.isinf(out) and self.hi != math.inf):
                raise FormulationError(f"{name}: must be finite, got {value!r}")
        if self.lo is not None and (out < self.lo or (self.lo_open and out == self.lo)):
            raise FormulationError(
                f"{name}: must be {'>' if self.lo_open else '>='} {self.lo:g}, got {value!r}"
            )
        if self.hi is not None and (out > self.hi or (self.hi_open and out == self.hi)):
            raise FormulationError(
                f"{name}: must be {'<' if self.hi_open else '<='} {self.hi:g}, got {value!r}"
            )
        return out

    def describe(self) -> str:
        """The type and bounds in words, e.g. ``"float > 0"``, ``"'auto' | 'left'"``."""
        if self.kind == "choice":
            text = " | ".join(repr(c) for c in self.choices)
        elif self.kind in ("float", "int"):
            parts = []
            if self.lo is not None:
                parts.append(f"{'>' if self.lo_open else '>='} {self.lo:g}")
            if self.hi is not None and self.hi != math.inf:
                parts.append(f"{'<' if self.hi_open else '<='} {self.hi:g}")
            text = self.kind + (" " + ", ".join(parts) if parts else "")
        else:
            text = self.kind
        return text + (" or None" if self.optional else "")


TIME_LIMIT = Option(
    10.0, "float", lo=0.0, lo_open=True, doc="wall-clock budget of the whole planner call (s)"
)


class Options(Mapping[str, Any]):
    """A planner's declared options; a mapping from each name to its default.

    ``check``, if given, is called once with the parsed options and raises
    :class:`FormulationError` for combinations that contradict each other (e.g. a backend and
    another backend's settings). ``time_limit`` (:data:`TIME_LIMIT`) is always present; declare
    ``time_limit=Option(...)`` to change its default.
    """

    __slots__ = ("_check", "_specs")

    def __init__(
        self, *, check: Callable[[dict[str, Any]], None] | None = None, **specs: Option
    ) -> None:
        for name, spec in specs.items():
            if not isinstance(spec, Option):
                raise FormulationError(f"{name}: expected an Option, got {type(spec).__name__}")
        self._specs: dict[str, Option] = {**specs}
        self._specs.setdefault("time_limit", TIME_LIMIT)
        self._check = check

    # the mapping: name -> default
    def __getitem__(self, name: str) -> Any:
        return self._specs[name].default

    def __iter__(self) -> Iterator[str]:
        return iter(self._specs)

    def __len__(self) -> int:
        return len(self._specs)

    def spec(self, name: str) -> Option:
        return self._specs[name]

    @property
    def specs(self) -> Mapping[str, Option]:
        return dict(self._specs)

    def extend(
        self, *, check: Callable[[dict[str, Any]], None] | None = None, **more: Option
    ) -> Options:
        """These options plus ``more`` (which override same-named ones)."""
        return Options(check=check or self._check, **{**self._specs, **more})

    def parse(self, given: Mapping[str, Any], planner: str = "") -> dict[str, Any]:
        """Every option: the given ones checked, the others at their default."""
        unknown = sorted(set(given) - set(self._specs))
        if unknown:
            who = f" for method {planner!r}" if planner else ""
            valid = ", ".join(sorted(self._specs))
            raise FormulationError(f"{unknown[0]}: unknown option{who}; valid options: {valid}")
        out = {name: spec.default for name, spec in self._specs.items()}
        for name, value in given.items():
            out[name] = self._specs[name].parse(name, value)
        if self._check is not None:
            self._check(out)
        return out

    def table(self) -> list[tuple[str, str, str, str]]:
        """``(name, default, type, doc)`` rows, for help texts."""
        return [
            (name, repr(spec.default), spec.describe(), spec.doc)
            for name, spec in self._specs.items()
        ]


# --------------------------------------------------------------------------- text
def parse_value(text: str) -> Any:
    """An option's value written as text: ``true``/``false`` (any case), ``none``/``null``
    (an optional option's "off", e.g. ``prune_ratio=none``), an integer, a number (``1e-5``,
    ``inf``), a JSON object, list or quoted string (``{"mu_init": 0.01}``), else the text
    itself.

    >>> [parse_value(t) for t in ("True", "null", "12", "1e-5", '{"tol": 1e-8}', "left")]
    [True, None, 12, 1e-05, {'tol': 1e-08}, 'left']
    """
    raw = text.strip()
    low = raw.lower()
    if low in ("true", "false"):
        return low == "true"
    if low in ("none", "null"):
        return None
    for kind in (int, float):
        try:
            return kind(raw)
        except ValueError:
            pass
    if raw[:1] in ("{", "[", '"'):
        try:
            return json.loads(raw)
        except json.JSONDecodeError:
            pass
    return raw


def parse_assignment(text: str, what: str) -> tuple[str, Any]:
    """``"key=value"`` as ``(key, parse_value(value))``; a :class:`FormulationError` naming
    ``what`` (the flag or command as the user typed it) when it is not one."""
    key, eq, raw = text.partition("=")
    if not eq:
        raise FormulationError(f"{what}: expected KEY=VALUE, got {text!r}")
    if not key.strip():
        raise FormulationError(f"{what}: empty option name in {text!r}")
    return key.strip(), parse_value(raw)


def parse_spec(text: str, what: str) -> tuple[str, dict[str, Any]]:
    """A method with options, ``"name[:key=value,...]"``, as ``(name, options)`` (values by
    :func:`parse_value`; a JSON value with commas inside braces or brackets stays whole)."""
    if not isinstance(text, str) or not text.strip():
        raise FormulationError(f"{what}: expected a method name, got {text!r}")
    name, _, rest = text.strip().partition(":")
    opts: dict[str, Any] = {}
    for item in _split_items(rest) if rest else []:
        key, value = parse_assignment(item, f"{what}: {text.strip()!r}")
        opts[key] = value
    return name.strip(), opts


def _split_items(text: str) -> list[str]:
    """``text`` split at the commas outside braces, brackets and quotes."""
    out: list[str] = []
    cur: list[str] = []
    depth, quote = 0, False
    for ch in text:
        if ch == '"':
            quote = not quote
        elif not quote and ch in "{[":
            depth += 1
        elif not quote and ch in "}]":
            depth -= 1
        if ch == "," and depth == 0 and not quote:
            out.append("".join(cur))
            cur = []
        else:
            cur.append(ch)
    out.append("".join(cur))
    return [x for x in out if x.strip()]
