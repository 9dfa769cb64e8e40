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
from .exceptions import ScenarioError
from .hazards import Zone
from .io.daa import daa_encounters, daa_situation, dump_daa, load_daa, read_daa_table
from .io.files import read_text
from .kinematics import Aircraft, velocity_from_heading, velocity_from_track
from .situation import Encounter, Limits, Situation
from .suites import (
    random_encounter,
    random_limits,
    random_multi,
    random_suite,
    super_conflict,
    zones_suite,
)

__all__ = [
    "THESIS_NEW_SPEEDS",
    "THESIS_TABLES",
    "aircraft_from_dict",
    "daa_encounters",
    "daa_situation",
    "dump_daa",
    "dump_toml",
    "encounter_from_dict",
    "limits_from_dict",
    "load_daa",
    "load_suite",
    "load_toml",
    "random_encounter",
    "random_limits",
    "random_multi",
    "random_suite",
    "situation_from_dict",
    "super_conflict",
    "thesis",
    "thesis_suite",
    "zone_from_dict",
    "zones_suite",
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
#: The thesis's printed new speeds of its speed change command (m/s; Tables 5.4 and 5.7, from
#: v_old = 100 and 200 m/s), by (table, case): the known answers of the speed benchmarks and
#: tests.
THESIS_NEW_SPEEDS: dict[tuple[str, int], float] = {
    ("5.1", 1): 155.55,
    ("5.1", 2): 150.94,
    ("5.1", 3): 122.49,
    ("5.1", 4): 111.78,
    ("5.1", 5): 180.94,
    ("5.5", 1): 167.70,
    ("5.5", 2): 175.56,
    ("5.5", 3): 126.94,
    ("5.5", 4): 131.55,
    ("5.5", 5): 152.08,
}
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
    v = d / np.hypot(*d) * speed
    return Aircraft(
        position=(float(p0[0]), float(p0[1])),
        velocity=(float(v[0]), float(v[1])),
        radius=radius,
        name=name,
    )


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
def aircraft_from_dict(d: Mapping[str, Any], where: str) -> Aircraft:
    """An ``[[aircraft]]`` table (errors name the field as ``where.field``)."""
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


#: The ``[limits]`` fields that are plain numbers of :class:`Limits` (in the file's order).
_LIMIT_NUMBERS = (
    "v_min",
    "v_max",
    "a_max",
    "a_long_max",
    "overspeed_decay",
    "reaction_time",
    "margin",
)


def limits_from_dict(d: Mapping[str, Any]) -> Limits:
    """The ``[limits]`` table (errors name the field as ``limits.field``)."""
    if not isinstance(d, Mapping):
        raise ScenarioError("limits: expected a table")
    fields = {
        "v_min",
        "v_max",
        "a_max",
        "a_long_max",
        "overspeed_decay",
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
    kw: dict[str, Any] = {k: d[k] for k in _LIMIT_NUMBERS if k in d}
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
        ("a_long_max", val.MAX_ACCELERATION, "m/s²"),
        ("overspeed_decay", val.MAX_ACCELERATION, "m/s²"),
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


def zone_from_dict(d: Mapping[str, Any], where: str) -> Zone:
    """A ``[[zone]]`` table (errors name the field as ``where.field``)."""
    if not isinstance(d, Mapping):
        raise ScenarioError(f"{where}: expected a table")
    kind = d.get("type")
    known = {"type", "name", "margin"} | (
        {"centre", "radius"} if kind == "circle" else {"vertices"} if kind == "polygon" else set()
    )
    if kind not in ("circle", "polygon"):
        raise ScenarioError(f'{where}.type: expected "circle" or "polygon", got {kind!r}')
    extra = sorted(set(d) - known)
    if extra:
        raise ScenarioError(
            f"{where}.{extra[0]}: unknown field for a {kind} (known: {', '.join(sorted(known))})"
        )
    name = _name(d.get("name", ""), f"{where}.name")
    margin = val.nonnegative_float(d.get("margin", 0.0), f"{where}.margin")
    val.at_most(margin, val.MAX_DISTANCE, f"{where}.margin", "m")
    try:
        if kind == "circle":
            for req in ("centre", "radius"):
                if req not in d:
                    raise ScenarioError(f"{req}: missing")
            centre = val.vec2(d["centre"], "centre")
            radius = val.positive_float(d["radius"], "radius")
            val.at_most(centre, val.MAX_DISTANCE, "centre", "m")
            val.at_most(radius, val.MAX_DISTANCE, "radius", "m")
            return Zone.circle(centre, radius, margin=margin, name=name)
        if "vertices" not in d:
            raise ScenarioError("vertices: missing (a list of [x, y] points)")
        verts = val.array(d["vertices"], "vertices", (None, 2))
        if verts.size:
            val.at_most(float(np.abs(verts).max()), val.MAX_DISTANCE, "vertices", "m")
        return Zone.polygon(verts, margin=margin, name=name)
    except ScenarioError as exc:
        text = str(exc)
        if name and text.startswith(f"{name}."):
            text = text[len(name) + 1 :]
        raise ScenarioError(f"{where}.{text}") from None


def situation_from_dict(data: Mapping[str, Any], name: str = "") -> Situation:
    """Build a :class:`Situation` from the scenario-file structure (README, "Scenario files").

    One own aircraft (the first ``[[aircraft]]``), any number of intruders (the others) and
    of ``[[zone]]`` tables. Exactly one intruder and no zone make an :class:`Encounter`.
    """
    if not isinstance(data, Mapping):
        raise ScenarioError(f"scenario: expected a table of fields, got {type(data).__name__}")
    known = {"name", "horizon", "aircraft", "zone", "limits", "goal", "intruder_goal"}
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
    if not isinstance(acs, list) or len(acs) < 1:
        raise ScenarioError("aircraft: need at least one [[aircraft]] table (the own aircraft)")
    aircraft = [aircraft_from_dict(ac, f"aircraft[{i}]") for i, ac in enumerate(acs)]
    zs = data.get("zone", [])
    if not isinstance(zs, list):
        raise ScenarioError("zone: expected [[zone]] tables")
    zones = [zone_from_dict(z, f"zone[{j}]") for j, z in enumerate(zs)]
    limits = limits_from_dict(data["limits"]) if "limits" in data else Limits()
    goal = val.vec2(data["goal"], "goal") if "goal" in data else None
    igoal = val.vec2(data["intruder_goal"], "intruder_goal") if "intruder_goal" in data else None
    for field, point in (("goal", goal), ("intruder_goal", igoal)):
        if point is not None:
            val.at_most(point, val.MAX_DISTANCE, field, "m")
    label = _name(data.get("name", name), "name")
    if len(aircraft) == 2 and not zones:
        return Encounter(
            aircraft[0], aircraft[1], horizon, limits, name=label, goal=goal, intruder_goal=igoal
        )
    if igoal is not None:
        raise ScenarioError("intruder_goal: only for one intruder and no zones (an encounter)")
    return Situation(
        aircraft[0], aircraft[1:], zones, horizon=horizon, limits=limits, goal=goal, name=label
    )


def encounter_from_dict(data: Mapping[str, Any], name: str = "") -> Situation:
    """Kept name of :func:`situation_from_dict` (an :class:`Encounter` for two aircraft)."""
    return situation_from_dict(data, name)


def read_toml(path: str | Path) -> dict[str, Any]:
    """The parsed TOML table of a scenario file, with one clear :class:`ScenarioError` naming
    the file for a directory, an unreadable or non-UTF-8 file (a byte-order mark is allowed)
    or a syntax error (with its line). Shared by :func:`load_toml` and the simulation's
    scenario files."""
    p = Path(path)
    text = read_text(p, "scenario file", hint="; scenario files are TOML, which is UTF-8")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{p}: TOML syntax error: {exc}") from None


def load_toml(path: str | Path) -> Situation:
    """Read a scenario TOML file: a :class:`Situation` (an :class:`Encounter` for one own
    aircraft, one intruder and no zone). Errors name the field (and the line, for syntax
    errors).

    The file is UTF-8 (a byte-order mark is allowed). Numbers must be TOML numbers (``radius =
    "5"`` is an error), names strings, and values within the sanity bounds of
    :mod:`ptcot_opt._validation` (coordinates, radii, goals and margins up to 10⁹ m, speeds up
    to 10⁵ m/s, accelerations up to 10⁴ m/s², horizons and reaction times up to 10⁹ s);
    ``max_heading_change_deg`` is in (0, 180].
    """
    p = Path(path)
    data = read_toml(p)
    try:
        return situation_from_dict(data, name=p.stem)
    except ScenarioError as exc:
        raise ScenarioError(f"{p}: {exc}") from None


def _fmt(x: float) -> str:
    return repr(float(x))


def dump_toml(situation: Situation) -> str:
    """Serialise a Situation to the scenario TOML format (round-trips with :func:`load_toml`).

    Intruders must be :class:`Aircraft` (a :class:`~ptcot_opt.hazards.Traffic` plan has no
    TOML form).
    """
    sit = situation
    lines = [f"name = {_toml_str(sit.name)}", f"horizon = {_fmt(sit.horizon)}"]
    if sit.goal is not None:
        lines.append(f"goal = [{_fmt(sit.goal[0])}, {_fmt(sit.goal[1])}]")
    igoal = getattr(sit, "intruder_goal", None)
    if igoal is not None:
        lines.append(f"intruder_goal = [{_fmt(igoal[0])}, {_fmt(igoal[1])}]")
    for i, ac in enumerate((sit.own, *sit.intruders)):
        if not isinstance(ac, Aircraft):
            raise ScenarioError(
                f"intruders[{i - 1}]: a Traffic intruder (a piecewise plan) has no TOML form"
            )
        lines += [
            "",
            "[[aircraft]]",
            f"name = {_toml_str(ac.name)}",
            f"position = [{_fmt(ac.position[0])}, {_fmt(ac.position[1])}]",
            f"velocity = [{_fmt(ac.velocity[0])}, {_fmt(ac.velocity[1])}]",
            f"acceleration = [{_fmt(ac.acceleration[0])}, {_fmt(ac.acceleration[1])}]",
            f"radius = {_fmt(ac.radius)}",
        ]
    for z in sit.zones:
        lines += ["", "[[zone]]", f'type = "{z.kind}"', f"name = {_toml_str(z.name)}"]
        if z.kind == "circle":
            (cx, cy), r = z.bounding_circle()
            lines += [f"centre = [{_fmt(cx)}, {_fmt(cy)}]", f"radius = {_fmt(r)}"]
        else:
            pts = ", ".join(f"[{_fmt(x)}, {_fmt(y)}]" for x, y in z.vertices)
            lines.append(f"vertices = [{pts}]")
        lines.append(f"margin = {_fmt(z.margin)}")
    lim = sit.limits
    lines += ["", "[limits]"]
    for key in _LIMIT_NUMBERS:
        value = getattr(lim, key)
        if value is not None:
            lines.append(f"{key} = {_fmt(value)}")
    if lim.turn_rate_max is not None:
        lines.append(f"turn_rate_max = {_fmt(lim.turn_rate_max)}")
    else:
        lines.append("instantaneous_turns = true")
    lines.append(f"max_heading_change_deg = {_fmt(math.degrees(lim.max_heading_change))}")
    return "\n".join(lines) + "\n"


def _toml_str(text: str) -> str:
    """A TOML basic string (quotes, backslashes and control characters escaped)."""
    out = text.replace("\\", "\\\\").replace('"', '\\"')
    out = "".join(c if ord(c) >= 0x20 and c != "\x7f" else f"\\u{ord(c):04x}" for c in out)
    return f'"{out}"'


SUITE_NAMES = ("thesis", "thesis-all", "super-N", "random-multi", "zones")


def load_suite(
    spec: str | Path,
    *,
    radius: float | None = None,
    daa_split: bool = False,
    n: int | None = None,
    seed: int = 0,
    **daa_options: Any,
) -> list[Situation]:
    """A named suite, a TOML or ``.daa`` file, or a directory of them.

    Named suites: ``thesis`` (Tables 5.1 and 5.5), ``thesis-all`` (3.2, 3.4, 5.1, 5.5),
    ``super-N`` (:func:`super_conflict` with ``N`` aircraft, e.g. ``super-8``), ``random-multi``
    (:func:`random_multi`, ``n`` situations, default 20, with ``seed``) and ``zones``
    (:func:`zones_suite`). A directory's ``*.toml`` and ``*.daa`` files are read in name order.
    ``.daa`` files carry no radius: pass ``radius`` (m). A ``.daa`` file is one situation with
    every traffic aircraft of its first time step (an Encounter if there is one); with
    ``daa_split=True`` it gives one encounter per traffic aircraft instead (see
    :func:`~ptcot_opt.io.daa.daa_encounters`, which also takes ``daa_options`` such as
    ``horizon``, ``limits``, ``projection``).
    """
    s = str(spec)
    if s == "thesis":
        return list(thesis_suite())
    if s == "thesis-all":
        return list(thesis_suite(("3.2", "3.4", "5.1", "5.5")))
    if s == "zones":
        return zones_suite()
    if s == "random-multi":
        return random_multi(20 if n is None else n, seed)
    if s.startswith("super-"):
        tail = s[len("super-") :]
        if not tail.isdigit() or int(tail) < 2:
            raise ScenarioError(f"suite: {s!r}: expected super-N with an integer N >= 2")
        return [super_conflict(int(tail))]
    p = Path(s)

    def one(f: Path) -> list[Situation]:
        if f.suffix.lower() == ".toml":
            return [load_toml(f)]
        if radius is None:
            read_daa_table(f)  # a missing or malformed file: the reader's error comes first
            raise ScenarioError(
                f"radius: {f} is a .daa file, which carries no radius; pass one (--radius)"
            )
        if daa_split:
            return list(daa_encounters(f, radius=radius, **daa_options))
        return [daa_situation(f, radius=radius, **daa_options)]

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
        f"suite: unknown suite or path {s!r} (named suites: {', '.join(SUITE_NAMES)}; "
        "or a .toml/.daa file or directory)"
    )


def iter_thesis_cases(
    tables: tuple[str, ...] = ("3.2", "3.4", "5.1", "5.5"),
) -> Iterator[tuple[str, int]]:
    for t in tables:
        for c in sorted(THESIS_TABLES[t]):
            yield t, c
