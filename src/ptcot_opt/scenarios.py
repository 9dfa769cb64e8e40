"""Encounters: the thesis's cases and scenario TOML files.

The thesis's tables give each aircraft's initial point, final point and speed; the velocity
points from the initial towards the final point (Table 5.1 case 5's printed 48° heading is the
rounded direction atan2(20, 18) = 48.013°). Positions in the tables are in km; ours are in m.

Every thesis encounter has a 300 s horizon: long enough for every aircraft to reach its final
point at nominal speed (the slowest, Table 3.2 case 3's target at 50 m/s, needs 400 s to reach
its final point, but has left the UAV's path long before) and for a decelerated UAV to clear the
crossing. Limits per table make the thesis's own commands work as printed:

* Tables 3.2 and 3.4: default :class:`Limits`.
* Table 5.1: v in [50, 200] m/s.
* Table 5.5: v in [100, 250] m/s. Acceleration to at most 250 m/s from 200 cannot clear
  cases 1, 2 and 5, so the thesis's selection decelerates there, as in §5.3.2; in cases 3 and 4
  (the 150 m/s target) 250 m/s does clear, so ``thesis`` accelerates, and the deceleration of
  §5.3.2 is ``thesis-speed`` with ``branch="decelerate"`` (see benchmarks/REPRODUCTION.md).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from . import _validation as val
from .daa import daa_encounters, dump_daa, load_daa, read_daa_table
from .exceptions import ScenarioError
from .kinematics import Aircraft, velocity_from_heading, velocity_from_track
from .planning import Encounter, Limits
from .suites import random_encounter, random_limits, random_suite

__all__ = [
    "THESIS_TABLES",
    "daa_encounters",
    "dump_daa",
    "dump_toml",
    "encounter_from_dict",
    "load_daa",
    "load_suite",
    "load_toml",
    "random_encounter",
    "random_limits",
    "random_suite",
    "thesis",
    "thesis_suite",
]

THESIS_HORIZON = 300.0

# (own initial km, own final km, own speed, rU, target initial, target final, speed, rT)
_Case = tuple[
    tuple[float, float],
    tuple[float, float],
    float,
    float,
    tuple[float, float],
    tuple[float, float],
    float,
    float,
]

_T32: dict[int, _Case] = {
    1: ((-10, 10), (10, 10), 100, 1000, (-10, 20), (10, 20), 100, 1000),
    2: ((-10, 10), (10, 10), 100, 1000, (0, 0), (0, 20), 100, 1000),
    3: ((-10, 10), (10, 10), 100, 1000, (0, 0), (0, 20), 50, 1000),
}
_T34: dict[int, _Case] = {
    1: ((-10, 10), (10, 10), 100, 1000, (10, 9), (-10, 9), 100, 1000),
}
_T51: dict[int, _Case] = {
    1: ((-10, 10), (10, 10), 100, 1000, (0, 20), (0, 0), 100, 1000),
    2: ((-10, 10), (10, 10), 100, 700, (0, 20), (0, 0), 100, 1000),
    3: ((-10, 10), (10, 10), 100, 1000, (0, 20), (0, 0), 80, 1000),
    4: ((-10, 10), (10, 10), 100, 700, (0, 20), (0, 0), 80, 1000),
    5: ((-8, 0), (10, 20), 100, 1000, (0, 20), (0, 0), 100, 1000),
}
_T55: dict[int, _Case] = {
    1: ((-12, 10), (10, 10), 200, 1000, (0, 20), (0, 0), 200, 1000),
    2: ((-12, 10), (10, 10), 200, 700, (0, 20), (0, 0), 200, 1000),
    3: ((-12, 10), (10, 10), 200, 1000, (0, 20), (0, 0), 150, 1000),
    4: ((-12, 10), (10, 10), 200, 700, (0, 20), (0, 0), 150, 1000),
    5: ((-9.8, -2), (10, 20), 200, 1000, (0, 20), (0, 0), 200, 1000),
}

THESIS_TABLES: dict[str, dict[int, _Case]] = {"3.2": _T32, "3.4": _T34, "5.1": _T51, "5.5": _T55}
_THESIS_LIMITS: dict[str, Limits] = {
    "3.2": Limits(),
    "3.4": Limits(),
    "5.1": Limits(v_min=50.0, v_max=200.0),
    "5.5": Limits(v_min=100.0, v_max=250.0),
}


def _aircraft_towards(
    start_km: tuple[float, float],
    end_km: tuple[float, float],
    speed: float,
    radius: float,
    name: str,
) -> Aircraft:
    p0 = np.array(start_km, dtype=float) * 1000.0
    d = np.array(end_km, dtype=float) * 1000.0 - p0
    return Aircraft(position=p0, velocity=d / np.hypot(*d) * speed, radius=radius, name=name)  # type: ignore[arg-type]


def thesis(table: str, case: int) -> Encounter:
    """The thesis's encounter for ``table`` ("3.2", "3.4", "5.1" or "5.5") and ``case``.

    >>> enc = thesis("5.1", 1)
    >>> enc.own.position, enc.intruder.velocity, enc.horizon
    ((-10000.0, 10000.0), (0.0, -100.0), 300.0)
    """
    table = str(table)
    if table not in THESIS_TABLES:
        raise ScenarioError(
            f"table: unknown thesis table {table!r}; known: {', '.join(THESIS_TABLES)}"
        )
    cases = THESIS_TABLES[table]
    if case not in cases:
        raise ScenarioError(f"case: table {table} has cases {sorted(cases)}, got {case!r}")
    ui, uf, vu, ru, ti, tf, vt, rt = cases[case]
    own = _aircraft_towards(ui, uf, vu, ru, "UAV")
    intruder = _aircraft_towards(ti, tf, vt, rt, "target")
    return Encounter(
        own=own,
        intruder=intruder,
        horizon=THESIS_HORIZON,
        limits=_THESIS_LIMITS[table],
        name=f"T{table}-c{case}",
        goal=(uf[0] * 1000.0, uf[1] * 1000.0),
        intruder_goal=(tf[0] * 1000.0, tf[1] * 1000.0),
    )


def thesis_suite(tables: tuple[str, ...] = ("5.1", "5.5")) -> list[Encounter]:
    """Every case of the given tables (default: the avoidance tables 5.1 and 5.5)."""
    return [thesis(t, c) for t in tables for c in sorted(THESIS_TABLES[t])]


# --------------------------------------------------------------------------- TOML
def _aircraft_from_dict(d: Mapping[str, Any], where: str) -> Aircraft:
    if not isinstance(d, Mapping):
        raise ScenarioError(f"{where}: expected a table")
    known = {
        "name",
        "position",
        "velocity",
        "speed",
        "heading_deg",
        "track_deg",
        "acceleration",
        "radius",
    }
    extra = sorted(set(d) - known)
    if extra:
        raise ScenarioError(
            f"{where}.{extra[0]}: unknown field (known: {', '.join(sorted(known))})"
        )
    for req in ("position", "radius"):
        if req not in d:
            raise ScenarioError(f"{where}.{req}: missing")
    name = _name(d.get("name", ""), f"{where}.name")
    position = val.vec2(d["position"], f"{where}.position")
    if "velocity" in d:
        if any(k in d for k in ("speed", "heading_deg", "track_deg")):
            raise ScenarioError(f"{where}.velocity: give velocity or speed + heading_deg, not both")
        velocity = val.vec2(d["velocity"], f"{where}.velocity")
    elif "speed" in d:
        speed = val.nonnegative_float(d["speed"], f"{where}.speed")
        if "heading_deg" in d and "track_deg" in d:
            raise ScenarioError(f"{where}.heading_deg: give heading_deg or track_deg, not both")
        if "heading_deg" in d:
            velocity = velocity_from_heading(
                speed, val.finite_float(d["heading_deg"], f"{where}.heading_deg")
            )
        elif "track_deg" in d:
            velocity = velocity_from_track(
                speed, val.finite_float(d["track_deg"], f"{where}.track_deg")
            )
        else:
            raise ScenarioError(f"{where}.heading_deg: missing (needed with speed)")
    else:
        raise ScenarioError(f"{where}.velocity: missing (or give speed + heading_deg)")
    acceleration = val.vec2(d.get("acceleration", (0.0, 0.0)), f"{where}.acceleration")
    radius = val.positive_float(d["radius"], f"{where}.radius")
    for field, value, cap, unit in (
        ("position", position, val.MAX_DISTANCE, "m"),
        ("velocity" if "velocity" in d else "speed", velocity, val.MAX_SPEED, "m/s"),
        ("acceleration", acceleration, val.MAX_ACCELERATION, "m/s²"),
        ("radius", radius, val.MAX_DISTANCE, "m"),
    ):
        val.at_most(value, cap, f"{where}.{field}", unit)
    return Aircraft(position, velocity, radius, acceleration, name)


def _limits_from_dict(d: Mapping[str, Any]) -> Limits:
    if not isinstance(d, Mapping):
        raise ScenarioError("limits: expected a table")
    fields = {
        "v_min",
        "v_max",
        "a_max",
        "turn_rate_max",
        "turn_rate_max_deg",
        "reaction_time",
        "margin",
        "max_heading_change_deg",
        "instantaneous_turns",
    }
    extra = sorted(set(d) - fields)
    if extra:
        raise ScenarioError(
            f"limits.{extra[0]}: unknown field (known: {', '.join(sorted(fields))})"
        )
    kw: dict[str, Any] = {
        k: d[k] for k in ("v_min", "v_max", "a_max", "reaction_time", "margin") if k in d
    }
    if "turn_rate_max" in d and "turn_rate_max_deg" in d:
        raise ScenarioError(
            "limits.turn_rate_max: give turn_rate_max (rad/s) or "
            "turn_rate_max_deg (deg/s), not both"
        )
    if "turn_rate_max" in d:
        kw["turn_rate_max"] = d["turn_rate_max"]
    if "turn_rate_max_deg" in d:
        kw["turn_rate_max"] = math.radians(
            val.positive_float(d["turn_rate_max_deg"], "limits.turn_rate_max_deg")
        )
    if d.get("instantaneous_turns", False) is True:
        if "turn_rate_max" in kw:
            raise ScenarioError("limits.instantaneous_turns: contradicts a turn_rate_max")
        kw["turn_rate_max"] = None
    elif "instantaneous_turns" in d and d["instantaneous_turns"] is not False:
        raise ScenarioError("limits.instantaneous_turns: expected true or false")
    if "max_heading_change_deg" in d:
        deg = val.positive_float(d["max_heading_change_deg"], "limits.max_heading_change_deg")
        if deg > 180.0:
            raise ScenarioError(f"limits.max_heading_change_deg: must be <= 180, got {deg:g}")
        kw["max_heading_change"] = math.radians(deg)
    try:
        limits = Limits(**kw)
    except ScenarioError as exc:
        raise ScenarioError(f"limits.{exc}") from None
    for field, cap, unit in (
        ("v_min", val.MAX_SPEED, "m/s"),
        ("v_max", val.MAX_SPEED, "m/s"),
        ("a_max", val.MAX_ACCELERATION, "m/s²"),
        ("margin", val.MAX_DISTANCE, "m"),
        ("reaction_time", val.MAX_HORIZON, "s"),
    ):
        value = getattr(limits, field)
        if value is not None:
            val.at_most(value, cap, f"limits.{field}", unit)
    return limits


def _name(value: Any, field: str) -> str:
    if not isinstance(value, str):
        raise ScenarioError(f"{field}: expected a string, got {value!r}")
    return value


def encounter_from_dict(data: Mapping[str, Any], name: str = "") -> Encounter:
    """Build an Encounter from the scenario-file structure (see README, "Scenario files")."""
    if not isinstance(data, Mapping):
        raise ScenarioError(f"scenario: expected a table of fields, got {type(data).__name__}")
    known = {"name", "horizon", "aircraft", "limits", "goal", "intruder_goal"}
    extra = sorted(set(data) - known)
    if extra:
        raise ScenarioError(
            f"{extra[0]}: unknown top-level field (known: {', '.join(sorted(known))})"
        )
    if "horizon" not in data:
        raise ScenarioError("horizon: missing (seconds)")
    horizon = val.horizon(data["horizon"])
    val.at_most(horizon, val.MAX_HORIZON, "horizon", "s")
    acs = data.get("aircraft")
    if not isinstance(acs, list) or len(acs) < 2:
        raise ScenarioError("aircraft: need at least two [[aircraft]] tables (own first)")
    if len(acs) > 2:
        raise ScenarioError(
            f"aircraft: one own aircraft and one intruder are supported, got {len(acs)}"
        )
    own = _aircraft_from_dict(acs[0], "aircraft[0]")
    intruder = _aircraft_from_dict(acs[1], "aircraft[1]")
    limits = _limits_from_dict(data["limits"]) if "limits" in data else Limits()
    goal = val.vec2(data["goal"], "goal") if "goal" in data else None
    igoal = val.vec2(data["intruder_goal"], "intruder_goal") if "intruder_goal" in data else None
    for field, point in (("goal", goal), ("intruder_goal", igoal)):
        if point is not None:
            val.at_most(point, val.MAX_DISTANCE, field, "m")
    return Encounter(
        own,
        intruder,
        horizon,
        limits,
        name=_name(data.get("name", name), "name"),
        goal=goal,
        intruder_goal=igoal,
    )


def load_toml(path: str | Path) -> Encounter:
    """Read a scenario TOML file. Errors name the field (and the line, for syntax errors).

    The file is UTF-8 (a byte-order mark is allowed). Numbers must be TOML numbers (``radius =
    "5"`` is an error), names strings, and values within the sanity bounds of
    :mod:`ptcot_opt._validation` (coordinates, radii, goals and margins up to 10⁹ m, speeds up
    to 10⁵ m/s, accelerations up to 10⁴ m/s², horizons and reaction times up to 10⁹ s);
    ``max_heading_change_deg`` is in (0, 180].
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")  # a UTF-8 byte-order mark is allowed
    except IsADirectoryError:
        raise ScenarioError(f"{p}: is a directory, not a scenario file") from None
    except OSError as exc:
        raise ScenarioError(f"{p}: cannot read scenario file ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            f"{p}: not a UTF-8 text file (byte {exc.start} is {exc.object[exc.start]:#04x}); "
            "scenario files are TOML, which is UTF-8"
        ) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{p}: TOML syntax error: {exc}") from None
    try:
        return encounter_from_dict(data, name=p.stem)
    except ScenarioError as exc:
        raise ScenarioError(f"{p}: {exc}") from None


def _fmt(x: float) -> str:
    return repr(float(x))


def dump_toml(enc: Encounter) -> str:
    """Serialise an Encounter to the scenario TOML format (round-trips with load_toml)."""
    lines = [f'name = "{enc.name}"', f"horizon = {_fmt(enc.horizon)}"]
    if enc.goal is not None:
        lines.append(f"goal = [{_fmt(enc.goal[0])}, {_fmt(enc.goal[1])}]")
    if enc.intruder_goal is not None:
        lines.append(
            f"intruder_goal = [{_fmt(enc.intruder_goal[0])}, {_fmt(enc.intruder_goal[1])}]"
        )
    for ac in (enc.own, enc.intruder):
        lines += [
            "",
            "[[aircraft]]",
            f'name = "{ac.name}"',
            f"position = [{_fmt(ac.position[0])}, {_fmt(ac.position[1])}]",
            f"velocity = [{_fmt(ac.velocity[0])}, {_fmt(ac.velocity[1])}]",
            f"acceleration = [{_fmt(ac.acceleration[0])}, {_fmt(ac.acceleration[1])}]",
            f"radius = {_fmt(ac.radius)}",
        ]
    lim = enc.limits
    lines += ["", "[limits]"]
    for key in ("v_min", "v_max", "a_max", "reaction_time", "margin"):
        value = getattr(lim, key)
        if value is not None:
            lines.append(f"{key} = {_fmt(value)}")
    if lim.turn_rate_max is not None:
        lines.append(f"turn_rate_max = {_fmt(lim.turn_rate_max)}")
    else:
        lines.append("instantaneous_turns = true")
    lines.append(f"max_heading_change_deg = {_fmt(math.degrees(lim.max_heading_change))}")
    return "\n".join(lines) + "\n"


def load_suite(
    spec: str | Path, *, radius: float | None = None, **daa_options: Any
) -> list[Encounter]:
    """A named suite ("thesis", "thesis-all"), or a TOML or ``.daa`` file, or a directory.

    A directory's ``*.toml`` and ``*.daa`` files are read in name order. ``.daa`` files carry
    no radius: pass ``radius`` (m); each gives one encounter per traffic aircraft (see
    :func:`~ptcot_opt.daa.daa_encounters`, which also takes ``daa_options`` such as
    ``horizon``, ``limits``, ``projection``).
    """
    s = str(spec)
    if s == "thesis":
        return thesis_suite()
    if s == "thesis-all":
        return thesis_suite(("3.2", "3.4", "5.1", "5.5"))
    p = Path(s)

    def one(f: Path) -> list[Encounter]:
        if f.suffix.lower() == ".toml":
            return [load_toml(f)]
        if radius is None:
            read_daa_table(f)  # a missing or malformed file: the reader's error comes first
            raise ScenarioError(
                f"radius: {f} is a .daa file, which carries no radius; pass one (--radius)"
            )
        return daa_encounters(f, radius=radius, **daa_options)

    if p.is_dir():
        try:
            files = sorted(
                f for f in p.iterdir() if f.suffix.lower() in (".toml", ".daa") and f.is_file()
            )
        except OSError as exc:
            raise ScenarioError(f"{p}: cannot list directory ({exc.strerror or exc})") from None
        if not files:
            raise ScenarioError(f"{p}: directory holds no *.toml or *.daa scenario files")
        return [e for f in files for e in one(f)]
    if p.suffix.lower() in (".toml", ".daa"):
        return one(p)
    if p.exists():
        raise ScenarioError(f"suite: {s!r} is not a .toml or .daa file, nor a directory of them")
    raise ScenarioError(
        f"suite: unknown suite or path {s!r} (try 'thesis', or a .toml/.daa file or directory)"
    )


def iter_thesis_cases(
    tables: tuple[str, ...] = ("3.2", "3.4", "5.1", "5.5"),
) -> Iterator[tuple[str, int]]:
    for t in tables:
        for c in sorted(THESIS_TABLES[t]):
            yield t, c
