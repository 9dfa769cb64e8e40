"""What the simulation flies: :class:`SimAircraft` (a state, a goal, a radius, a method) and
:class:`SimScenario` (the aircraft, the no-fly zones, the limits), with the built-in traffic.

Built-in scenarios
------------------
* :func:`super_ring` (``super-N``): the ring of :func:`ptcot_opt.suites.super_conflict`, N
  aircraft on a circle of 50 km flying to its centre at 100 m/s with a radius of 1 km, each
  bound for its antipode.
* :func:`random_airspace` (``random-airspace``): BlueSky-style random traffic at a given
  instantaneous density (aircraft per 10,000 NM², the unit of BlueSky's 2D experiments). Each
  aircraft flies a route between two random points on the boundary of a square sector (on
  different sides), and the sector's side follows from the number of aircraft and the density.
  Every aircraft is in the simulation from t = 0 (the format of ``tracks.json``), so the
  picture at t = 0 is a snapshot of the steady state of boundary spawns: each aircraft is at a
  uniform random point of its route. The density is exact at t = 0 and falls as aircraft reach
  their destinations (``summary.json`` reports the mean over the run); runs shorter than the
  typical transit keep it near the level. :data:`DENSITY_LEVELS` are the five levels of the
  density sweep.
* :func:`flows`: two streams of aircraft in trail crossing at the origin.
* :func:`load_scenario_toml`: a TOML file of ``[[aircraft]]`` (each with ``goal = [x, y]``,
  optionally ``method`` and ``cooperative = false``) and ``[[zone]]`` tables.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import _validation as val
from ..exceptions import ScenarioError
from ..hazards import Zone
from ..kinematics import Aircraft
from ..planning import get_planner
from ..scenarios import aircraft_from_dict, limits_from_dict, read_toml, zone_from_dict
from ..situation import Limits
from ..suites import super_conflict

__all__ = [
    "DENSITY_LEVELS",
    "NM",
    "SCENARIO_NAMES",
    "SimAircraft",
    "SimScenario",
    "flows",
    "load_scenario",
    "load_scenario_toml",
    "random_airspace",
    "scenario_from_dict",
    "super_ring",
]

NM = 1852.0
"""One nautical mile (m)."""
DENSITY_UNIT = (100.0 * NM) ** 2
"""10,000 NM² in m²: densities are in aircraft per this area."""
DENSITY_LEVELS: tuple[float, ...] = (25.0, 50.0, 100.0, 200.0, 400.0)
"""The density sweep's levels, in aircraft per 10,000 NM². BlueSky's manned-traffic studies
use 5 NM separation; with 1 km radii (2 km between centres) and 100 m/s, the same conflict rate
per aircraft needs a density about six times higher, hence these levels (from about 0.7 to 11
conflicts per aircraft per hour without resolution)."""
SCENARIO_NAMES = ("super-N", "random-airspace", "flows", "FILE.toml")
NONE = "none"


@dataclass(frozen=True, slots=True)
class SimAircraft:
    """One aircraft of a simulation.

    Parameters
    ----------
    name : label (unique in a scenario).
    position, velocity : the state at t = 0 (m, m/s). The speed is the aircraft's cruise
        speed: it flies its route, and resumes it after a manoeuvre, at that speed.
    radius : protective radius (m, > 0).
    goal : the route's end (m). The aircraft arrives, and leaves the simulation, when it comes
        within its own radius of the goal.
    method : the planner it resolves conflicts with; ``None`` takes the run's method and
        ``"none"`` never resolves (it flies its route).
    cooperative : ``False``: it flies straight along its initial velocity, never replans, and
        broadcasts no intent (with ``predict="intent"`` the others predict it from its state).
    """

    name: str
    position: tuple[float, float]
    velocity: tuple[float, float]
    radius: float
    goal: tuple[float, float]
    method: str | None = None
    cooperative: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise ScenarioError(f"name: expected a string, got {self.name!r}")
        where = self.name or "aircraft"
        object.__setattr__(self, "position", val.vec2(self.position, f"{where}.position"))
        object.__setattr__(self, "velocity", val.vec2(self.velocity, f"{where}.velocity"))
        object.__setattr__(self, "radius", val.positive_float(self.radius, f"{where}.radius"))
        object.__setattr__(self, "goal", val.vec2(self.goal, f"{where}.goal"))
        if self.method is not None and not (isinstance(self.method, str) and self.method):
            raise ScenarioError(f"{where}.method: expected a method name, got {self.method!r}")
        if not isinstance(self.cooperative, bool):
            raise ScenarioError(
                f"{where}.cooperative: expected true or false, got {self.cooperative!r}"
            )
        if self.speed <= 0.0:
            raise ScenarioError(f"{where}.velocity: a simulated aircraft must move")
        if math.dist(self.position, self.goal) <= self.radius:
            raise ScenarioError(f"{where}.goal: within the aircraft's radius of its start")

    @property
    def speed(self) -> float:
        """Cruise speed (m/s)."""
        return math.hypot(*self.velocity)

    @property
    def route_length(self) -> float:
        """Distance flown on the straight route until arrival: ``|goal - start| - radius``."""
        return math.dist(self.position, self.goal) - self.radius

    def aircraft(self) -> Aircraft:
        return Aircraft(self.position, self.velocity, self.radius, name=self.name)


@dataclass(frozen=True, slots=True)
class SimScenario:
    """Aircraft (in order: the index is the priority of ``cooperation="priority"``), no-fly
    zones and the limits every planner works within.

    ``limits`` leaves ``v_min``/``v_max`` to each aircraft (``None`` means 0.5× and 2× its
    cruise speed, as :class:`~ptcot_opt.Limits` says). ``meta`` describes how the scenario was
    made (density, seed, sector side...), for the summary.
    """

    name: str
    aircraft: Sequence[SimAircraft]
    zones: Sequence[Zone] = ()
    limits: Limits = field(default_factory=Limits)
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise ScenarioError(f"name: expected a string, got {self.name!r}")
        acs = tuple(self.aircraft)
        if not acs:
            raise ScenarioError("aircraft: a simulation needs at least one aircraft")
        for i, ac in enumerate(acs):
            if not isinstance(ac, SimAircraft):
                raise ScenarioError(
                    f"aircraft[{i}]: expected a SimAircraft, got {type(ac).__name__}"
                )
        names = [ac.name for ac in acs]
        if len(set(names)) != len(names):
            dup = next(n for n in names if names.count(n) > 1)
            raise ScenarioError(f"aircraft: the name {dup!r} is used twice")
        zs = tuple(self.zones)
        for j, z in enumerate(zs):
            if not isinstance(z, Zone):
                raise ScenarioError(f"zones[{j}]: expected a Zone, got {type(z).__name__}")
        if not isinstance(self.limits, Limits):
            raise ScenarioError(f"limits: expected Limits, got {type(self.limits).__name__}")
        object.__setattr__(self, "aircraft", acs)
        object.__setattr__(self, "zones", zs)
        object.__setattr__(self, "meta", dict(self.meta))

    @property
    def n(self) -> int:
        return len(self.aircraft)

    def limits_for(self, index: int) -> Limits:
        """The limits of aircraft ``index``: its speed bounds made concrete from its cruise
        speed, so that a replan in the middle of a speed change keeps the same bounds."""
        lo, hi = self.limits.speed_bounds(self.aircraft[index].speed)
        return self.limits.replace(v_min=lo, v_max=hi)

    def methods(self, method: str) -> tuple[str, ...]:
        """Each aircraft's method with the run's ``method`` filled in."""
        return tuple(method if ac.method is None else ac.method for ac in self.aircraft)

    def without_resolution(self) -> SimScenario:
        """The same traffic with every aircraft on method ``"none"`` (DEP's baseline)."""
        acs = tuple(
            SimAircraft(a.name, a.position, a.velocity, a.radius, a.goal, NONE, a.cooperative)
            for a in self.aircraft
        )
        return SimScenario(self.name, acs, self.zones, self.limits, self.meta)


# --------------------------------------------------------------------------- built-ins
def super_ring(
    n: int, ring_radius: float = 50_000.0, speed: float = 100.0, radius: float = 1000.0
) -> SimScenario:
    """``super-N``: :func:`~ptcot_opt.suites.super_conflict`'s ring, each aircraft bound for its
    antipode."""
    sit = super_conflict(n, ring_radius, speed, radius)
    acs = tuple(
        SimAircraft(a.name, a.position, a.velocity, a.radius, (-a.position[0], -a.position[1]))
        for a in (sit.own, *sit.intruders)
        if isinstance(a, Aircraft)
    )
    meta = {"kind": "super", "n": int(n), "ring_radius": float(ring_radius)}
    return SimScenario(f"super-{int(n)}", acs, meta=meta)


def flows(
    n: int = 10,
    *,
    angle_deg: float = 90.0,
    spacing: float = 10_000.0,
    distance: float = 30_000.0,
    speed: float = 100.0,
    radius: float = 1000.0,
    offset: float = 0.0,
) -> SimScenario:
    """Two streams crossing at the origin: ``ceil(n/2)`` aircraft flying east, ``floor(n/2)``
    along ``angle_deg``.

    In each stream aircraft ``k`` starts ``distance + k spacing`` m before the crossing and is
    bound for the point ``distance`` m past it, at ``speed`` m/s. Aircraft ``k`` of both streams
    reach the crossing together (a conflict per pair) unless ``offset`` (a fraction of the
    spacing) delays the second stream.
    """
    n = _count(n, "n", 2)
    ang = math.radians(val.finite_float(angle_deg, "angle_deg"))
    s = val.positive_float(spacing, "spacing")
    d = val.positive_float(distance, "distance")
    v = val.positive_float(speed, "speed")
    r = val.positive_float(radius, "radius")
    off = val.finite_float(offset, "offset")
    acs = []
    for stream, (count, heading, extra) in enumerate(
        (((n + 1) // 2, 0.0, 0.0), (n // 2, ang, off * s))
    ):
        u = np.array([math.cos(heading), math.sin(heading)])
        for k in range(count):
            p = -(d + k * s + extra) * u + 0.0
            acs.append(
                SimAircraft(
                    f"{'AB'[stream]}{k}", tuple(p), tuple(v * u + 0.0), r, tuple(d * u + 0.0)
                )
            )
    meta = {"kind": "flows", "n": n, "angle_deg": float(angle_deg), "spacing": s}
    return SimScenario(f"flows-{n}", tuple(acs), meta=meta)


def random_airspace(
    n: int,
    density: float = 100.0,
    seed: int = 0,
    *,
    speed: float = 100.0,
    radius: float = 1000.0,
    clear_time: float = 60.0,
) -> SimScenario:
    """``random-airspace``: ``n`` aircraft at ``density`` aircraft per 10,000 NM² (see the
    module docstring).

    The sector is a square of side ``100 NM sqrt(n / density)`` centred on the origin. Each
    aircraft draws (from ``numpy.random.default_rng(seed)``, in order) a start side, a
    destination on one of the three other sides (uniform points along both), and a uniform
    fraction of the route already flown. A draw is redrawn while the aircraft would lose
    separation with an aircraft already placed within ``clear_time`` seconds of flight at
    constant velocity (no conflict is unavoidable at t = 0), or while its goal lies within its
    radius. All fly at ``speed`` m/s with radius ``radius`` m.
    """
    n = _count(n, "n", 1)
    rho = val.positive_float(density, "density")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ScenarioError(f"seed: expected a non-negative integer, got {seed!r}")
    v = val.positive_float(speed, "speed")
    r = val.positive_float(radius, "radius")
    tc = val.nonnegative_float(clear_time, "clear_time")
    side = 100.0 * NM * math.sqrt(n / rho)
    half = side / 2.0
    rng = np.random.default_rng(int(seed))
    P = np.empty((n, 2))
    V = np.empty((n, 2))
    G = np.empty((n, 2))
    for i in range(n):
        for _ in range(10_000):
            a = int(rng.integers(4))
            b = (a + 1 + int(rng.integers(3))) % 4
            start = _on_side(a, float(rng.uniform(-half, half)), half)
            goal = _on_side(b, float(rng.uniform(-half, half)), half)
            frac = float(rng.uniform())
            leg = goal - start
            length = float(np.hypot(*leg))
            p = start + frac * leg
            if length * (1.0 - frac) <= 2.0 * r:
                continue
            vel = v * leg / length
            if i and _conflict_soon(p, vel, P[:i], V[:i], 2.0 * r, tc):
                continue
            P[i], V[i], G[i] = p, vel, goal
            break
        else:
            raise ScenarioError(
                f"density: cannot place {n} aircraft at {rho:g} per 10,000 NM² without a "
                f"conflict within {tc:g} s (lower the density)"
            )
    acs = tuple(
        SimAircraft(f"AC{i}", tuple(P[i] + 0.0), tuple(V[i] + 0.0), r, tuple(G[i] + 0.0))
        for i in range(n)
    )
    meta = {
        "kind": "random-airspace",
        "n": n,
        "density": rho,
        "seed": int(seed),
        "sector_side_m": side,
        "area_m2": side * side,
    }
    return SimScenario(f"random-airspace-n{n}-d{rho:g}-s{int(seed)}", acs, meta=meta)


def _on_side(k: int, s: float, half: float) -> np.ndarray:
    return np.array(((s, -half), (half, s), (s, half), (-half, s))[k], dtype=float)


def _conflict_soon(
    p: np.ndarray, v: np.ndarray, P: np.ndarray, V: np.ndarray, R: float, T: float
) -> bool:
    dp = P - p
    dv = V - v
    vv = np.einsum("ij,ij->i", dv, dv)
    tc = np.clip(-np.einsum("ij,ij->i", dp, dv) / np.maximum(vv, 1e-300), 0.0, T)
    d = dp + dv * tc[:, None]
    return bool(np.any(np.einsum("ij,ij->i", d, d) < R * R))


def _count(value: Any, field: str, lo: int) -> int:
    """An aircraft count in ``[lo, MAX_AIRCRAFT]`` (:data:`ptcot_opt._validation.MAX_AIRCRAFT`)."""
    return val.count(value, field, lo, val.MAX_AIRCRAFT)


# --------------------------------------------------------------------------- TOML
_SIM_FIELDS = ("goal", "method", "cooperative")


def _sim_aircraft(d: Any, where: str) -> SimAircraft:
    if not isinstance(d, Mapping):
        raise ScenarioError(f"{where}: expected a table")
    rest = {k: v for k, v in d.items() if k not in _SIM_FIELDS}
    if "goal" not in d:
        raise ScenarioError(f"{where}.goal: missing (the route's end, [x, y] in m)")
    goal = val.vec2(d["goal"], f"{where}.goal")
    val.at_most(goal, val.MAX_DISTANCE, f"{where}.goal", "m")
    # a speed without a direction flies towards the goal
    if "speed" in rest and not any(k in rest for k in ("velocity", "heading_deg", "track_deg")):
        pos = val.vec2(rest.get("position", (0.0, 0.0)), f"{where}.position")
        rest["heading_deg"] = math.degrees(math.atan2(goal[1] - pos[1], goal[0] - pos[0]))
    ac = aircraft_from_dict(rest, where)
    if ac.acceleration != (0.0, 0.0):
        raise ScenarioError(
            f"{where}.acceleration: simulated aircraft start at constant velocity "
            "(their planners change it)"
        )
    method = d.get("method")
    if method is not None:
        if not isinstance(method, str) or not method:
            raise ScenarioError(f"{where}.method: expected a method name, got {method!r}")
        if method != NONE:
            get_planner(method)  # an unknown name lists the valid ones
    coop = d.get("cooperative", True)
    if not isinstance(coop, bool):
        raise ScenarioError(f"{where}.cooperative: expected true or false, got {coop!r}")
    try:
        return SimAircraft(ac.name, ac.position, ac.velocity, ac.radius, goal, method, coop)
    except ScenarioError as exc:
        text = str(exc)
        head = f"{ac.name or 'aircraft'}."
        raise ScenarioError(f"{where}.{text.removeprefix(head)}") from None


def scenario_from_dict(data: Mapping[str, Any], name: str = "") -> SimScenario:
    """A :class:`SimScenario` from the TOML structure (see :func:`load_scenario_toml`)."""
    if not isinstance(data, Mapping):
        raise ScenarioError(f"scenario: expected a table of fields, got {type(data).__name__}")
    known = {"name", "aircraft", "zone", "limits"}
    extra = sorted(set(data) - known)
    if extra:
        raise ScenarioError(
            f"{extra[0]}: unknown top-level field of a simulation scenario "
            f"(known: {', '.join(sorted(known))})"
        )
    acs = data.get("aircraft")
    if not isinstance(acs, list) or not acs:
        raise ScenarioError("aircraft: need at least one [[aircraft]] table")
    if len(acs) > val.MAX_AIRCRAFT:
        raise ScenarioError(
            f"aircraft: at most {val.MAX_AIRCRAFT:,} [[aircraft]] tables accepted, got {len(acs):,}"
        )
    aircraft = [_sim_aircraft(ac, f"aircraft[{i}]") for i, ac in enumerate(acs)]
    aircraft = [
        a
        if a.name
        else SimAircraft(
            f"AC{i}", a.position, a.velocity, a.radius, a.goal, a.method, a.cooperative
        )
        for i, a in enumerate(aircraft)
    ]
    zs = data.get("zone", [])
    if not isinstance(zs, list):
        raise ScenarioError("zone: expected [[zone]] tables")
    zones = [zone_from_dict(z, f"zone[{j}]") for j, z in enumerate(zs)]
    limits = limits_from_dict(data["limits"]) if "limits" in data else Limits()
    label = data.get("name", name)
    if not isinstance(label, str):
        raise ScenarioError(f"name: expected a string, got {label!r}")
    return SimScenario(label, aircraft, zones, limits, {"kind": "file"})


def load_scenario_toml(path: str | Path) -> SimScenario:
    """Read a simulation scenario file.

    ``[[aircraft]]`` tables as in the encounter files (``name``, ``position``, ``radius`` and a
    velocity: ``velocity``, or ``speed`` with ``heading_deg``/``track_deg``, or ``speed`` alone
    to fly towards the goal) plus ``goal = [x, y]`` (required), ``method = "..."`` and
    ``cooperative = false`` (optional); ``[[zone]]`` tables and a ``[limits]`` table as in the
    encounter files. Errors name the file and the field.
    """
    p = Path(path)
    data = read_toml(p)
    try:
        return scenario_from_dict(data, name=p.stem)
    except ScenarioError as exc:
        raise ScenarioError(f"{p}: {exc}") from None


def load_scenario(
    spec: str | Path,
    *,
    n: int | None = None,
    density: float | None = None,
    seed: int = 0,
) -> SimScenario:
    """``super-N``, ``random-airspace`` (``n`` default 50, ``density`` default 100),
    ``flows`` (``n`` default 10) or a TOML file."""
    s = str(spec)
    if s.startswith("super-"):
        tail = s[len("super-") :]
        if not tail.isdigit() or int(tail) < 2:
            raise ScenarioError(f"scenario: {s!r}: expected super-N with an integer N >= 2")
        if int(tail) > val.MAX_AIRCRAFT:
            raise ScenarioError(
                f"scenario: {s!r}: at most super-{val.MAX_AIRCRAFT} ({val.MAX_AIRCRAFT:,} "
                "aircraft) accepted"
            )
        return super_ring(int(tail))
    if s == "random-airspace":
        return random_airspace(50 if n is None else n, 100.0 if density is None else density, seed)
    if s == "flows":
        return flows(10 if n is None else n)
    p = Path(s)
    if p.suffix.lower() == ".toml" or p.exists():
        return load_scenario_toml(p)
    raise ScenarioError(
        f"scenario: unknown scenario {s!r} (super-N, random-airspace, flows or a .toml file)"
    )
