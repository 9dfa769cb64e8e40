"""BlueSky scenarios written by ptcot: ``.scn`` text for BlueSky's SYN geometries and for
ptcot's own situations.

BlueSky 1.1.1's SYNTHETIC plugin breaks on most geometries with current numpy: ``SYN SIMPLE``
and ``SYN FLOOR`` pass an integer longitude that ``traf.cre`` cannot shift in place, and
``MATRIX``, ``WALL``, ``FLOOR``, ``ROW`` and ``COL`` scale by ``traf.cd.rpz``, which 1.1.1 made a
per-aircraft array (empty right after the reset those commands do). ``SUPER`` and ``TAKEOVER``
work and are flown as BlueSky's own commands. For ``SIMPLE``, ``MATRIX`` and ``WALL``,
:func:`syn_commands` writes the same aircraft as ``CRE`` commands: the positions, headings,
altitudes and calibrated airspeeds of BlueSky's code, with its default zone (5 NM) for the
spacing. ``WALL`` gets the 20 wall aircraft its code means to create (1.1.1 returns inside the
loop after the first, which leaves a single aircraft 100 km from the own one: no conflict).

:func:`situations_scn` writes ptcot's situations (own aircraft and intruders in the plane,
SI units) as ``CRE`` commands at a flight level, each situation in its own cell of a grid far
enough apart that cells never interact, on BlueSky's sphere around a reference point.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..exceptions import ScenarioError
from ..kinematics import Aircraft, heading_to_track
from ..scenarios import load_suite
from ..sim.scenario import SimScenario
from ..situation import Situation
from ..suites import random_multi
from .geo import LocalPlane

__all__ = [
    "KTS",
    "MPERDEG",
    "cre_line",
    "isa_tas_to_cas",
    "sim_scn",
    "situations_scn",
    "suite_scn",
    "syn_commands",
]

KTS = 0.514444  # m/s per knot (BlueSky's aero.kts)
FT = 0.3048
MPERDEG = 111319.0  # BlueSky's SYNTHETIC plugin's metres per degree
RPZ_DEFAULT = 5.0 * 1852.0  # BlueSky's default zone: asas_pzr = 5 NM


def isa_tas_to_cas(tas: float, h: float) -> float:
    """Calibrated airspeed (m/s) of a true airspeed ``tas`` (m/s) at altitude ``h`` (m): BlueSky's
    ``aero.vtas2cas`` (its ISA: density from the troposphere's power law and the stratosphere's
    exponential, pressure ``ρ R T``, then the compressible pitot relation), so that BlueSky
    flies the written CAS at the intended true airspeed."""
    T = max(288.15 - 0.0065 * h, 216.65)
    rho = 1.225 * (T / 288.15) ** 4.256848030018761 * math.exp(-max(h - 11000.0, 0.0) / 6341.552161)
    p = rho * 287.05287 * T
    qdyn = p * ((1.0 + rho * tas * tas / (7.0 * p)) ** 3.5 - 1.0)
    return math.sqrt(7.0 * 101325.0 / 1.225 * ((qdyn / 101325.0 + 1.0) ** (2.0 / 7.0) - 1.0))


#: Geometries whose BlueSky 1.1.1 SYN command works and is used as such.
NATIVE = frozenset({"SUPER", "TAKEOVER", "SPHERE"})
#: Geometries ptcot writes as CRE commands.
WRITTEN = frozenset({"SIMPLE", "MATRIX", "WALL"})


def cre_line(
    acid: str, actype: str, lat: float, lon: float, hdg: float, alt_ft: float, cas_mps: float
) -> str:
    """``CRE acid,type,lat,lon,hdg,alt,spd`` (BlueSky wants feet and knots CAS)."""
    return (
        f"CRE {acid},{actype},{lat:.8f},{lon:.8f},{hdg % 360.0:.6f},{alt_ft:.2f},"
        f"{cas_mps / KTS:.6f}"
    )


def syn_commands(geometry: str, *args: str) -> tuple[str, ...]:
    """Stack commands that create BlueSky's ``SYN <geometry> <args>`` traffic (module doc)."""
    geo = geometry.upper()
    if geo in NATIVE:
        return ("PLUGINS LOAD SYNTHETIC", " ".join(["SYN", geo, *args]))
    if geo == "SIMPLE":
        if args:
            raise ScenarioError("--syn: SIMPLE takes no arguments")
        return (
            cre_line("OWNSHIP", "GENERIC", -0.5, 0.0, 0.0, 5000.0, 200.0),
            cre_line("INTRUDER", "GENERIC", 0.0, 0.5, 270.0, 5000.0, 200.0),
        )
    if geo == "MATRIX":
        size = _count(args, "MATRIX")
        hseplat = RPZ_DEFAULT / MPERDEG * 1.1
        vel = 200.0
        extra = (vel * 1.1) * 5 * 60 / MPERDEG
        half = hseplat * (size - 1.0) / 2.0 + extra
        out = []
        for i in range(size):
            off = (i - (size - 1.0) / 2.0) * hseplat
            out.append(cre_line(f"NORTH{i}", "MATRIX", half, off, 180.0, 20000.0, vel))
            out.append(cre_line(f"SOUTH{i}", "MATRIX", -half, off, 0.0, 20000.0, vel))
            out.append(cre_line(f"EAST{i}", "MATRIX", off, half, 270.0, 20000.0, vel))
            out.append(cre_line(f"WEST{i}", "MATRIX", off, -half, 90.0, 20000.0, vel))
        return tuple(out)
    if geo == "WALL":
        if args:
            raise ScenarioError("--syn: WALL takes no arguments")
        hseplat = RPZ_DEFAULT / MPERDEG
        out = [cre_line("OWNSHIP", "WALL", 0.0, -0.6, 90.0, 20000.0, 200.0)]
        for i in range(20):
            lat = (i - 10) * hseplat * 1.1
            out.append(cre_line(f"OTHER{i}", "WALL", lat, 0.6, 270.0, 20000.0, 200.0))
        return tuple(out)
    known = ", ".join(sorted(NATIVE | WRITTEN))
    raise ScenarioError(f"--syn: {geometry!r} is not a geometry ptcot can fly; one of {known}")


def _count(args: Sequence[str], geo: str) -> int:
    if len(args) != 1:
        raise ScenarioError(f"--syn: {geo} takes one argument, the number of aircraft per side")
    try:
        n = int(args[0])
    except ValueError:
        raise ScenarioError(f"--syn: {geo}: expected an integer, got {args[0]!r}") from None
    if not 1 <= n <= 50:
        raise ScenarioError(f"--syn: {geo}: expected 1..50 aircraft, got {n}")
    return n


def situations_scn(
    situations: Sequence[Situation],
    *,
    origin: tuple[float, float] = (0.0, 0.0),
    spacing: float = 400_000.0,
    alt_ft: float = 20000.0,
    actype: str = "A320",
    name: str = "ptcot",
) -> str:
    """``.scn`` text flying ``situations`` in BlueSky (module doc).

    Situation ``k`` sits in cell ``k`` of a square grid of ``spacing`` metres around
    ``origin`` (degrees): its plane origin at the cell centre, mapped to lat/lon by the
    azimuthal equidistant projection on BlueSky's sphere there. Each aircraft is created at its
    position with its velocity's compass heading and the calibrated airspeed that gives its
    speed as true airspeed at ``alt_ft`` (ISA), named ``S<k>_<name>``. Accelerations are not
    written (BlueSky has no such command); the protected zone stays BlueSky's: set the radii
    of the situations to half of it.
    """
    if spacing <= 0 or not math.isfinite(spacing):
        raise ScenarioError(f"spacing: must be a positive distance, got {spacing}")
    n = len(situations)
    cols = max(1, math.ceil(math.sqrt(n)))
    centre = LocalPlane(*origin)
    lines = [
        f"# {name}: {n} situation(s) written by ptcot bluesky --export-scn "
        f"(cells {spacing / 1000:.0f} km apart, {alt_ft:.0f} ft, type {actype})"
    ]
    for k, sit in enumerate(situations):
        r, c = divmod(k, cols)
        cell = np.array([(c - (cols - 1) / 2.0) * spacing, -(r - (cols - 1) / 2.0) * spacing])
        lat0, lon0 = centre.latlon(cell[None])
        plane = LocalPlane(float(lat0[0]), float(lon0[0]))
        acs = [sit.own, *sit.intruders]
        if sit.zones:
            lines.append(f"# S{k} ({sit.name}): {len(sit.zones)} zone(s) not written")
        for j, ac in enumerate(acs):
            if not isinstance(ac, Aircraft):
                raise ScenarioError(
                    f"situations[{k}]: intruder {j - 1} follows a trajectory; only "
                    "Aircraft can be written as CRE commands"
                )
            if any(ac.acceleration):
                lines.append(f"# S{k} ({sit.name}): {ac.name or j}'s acceleration not written")
            la, lo = plane.latlon(np.array([ac.position]))
            v_en = plane.east_north(la, lo, np.array([ac.velocity]))[0]
            hdg = heading_to_track(math.degrees(math.atan2(v_en[1], v_en[0])))
            tas = float(np.hypot(*v_en))
            cas = isa_tas_to_cas(tas, alt_ft * FT)
            label = (ac.name or ("OWN" if j == 0 else f"T{j - 1}")).upper()
            acid = f"S{k}_{label}".replace(" ", "_")
            cre = cre_line(acid, actype, float(la[0]), float(lo[0]), hdg, alt_ft, cas)
            lines.append("00:00:00.00>" + cre)
    return "\n".join(lines) + "\n"


def sim_scn(
    scenario: SimScenario,
    *,
    lookahead: float = 300.0,
    origin: tuple[float, float] = (0.0, 0.0),
    alt_ft: float = 10000.0,
    actype: str = "A320",
) -> str:
    """``.scn`` text flying a closed-loop scenario (:class:`~ptcot_opt.sim.SimScenario`, the
    traffic of ``ptcot simulate``) in BlueSky: the same aircraft, routes and separation, so
    that both simulators fly the same traffic (issue 32).

    The plane's origin is ``origin`` (degrees), mapped by the azimuthal equidistant projection
    on BlueSky's sphere. Each aircraft is created at its position with its velocity's compass
    heading and the calibrated airspeed of its speed as true airspeed at ``alt_ft`` (every
    aircraft at that level), is given its goal as its one waypoint (``ADDWPT``, so that
    BlueSky's autopilot flies the route and its resume-navigation returns to it), and is
    deleted when it comes within its radius of its goal (``ATDIST ... DEL``), as it leaves our
    loop. A non-cooperative aircraft gets ``RESOOFF``. The protected zone is the pair's
    separation: ``ZONER`` is twice the largest radius (BlueSky takes the larger zone of a pair;
    with equal radii that is our ``r_i + r_j``), ``DTLOOK`` the look-ahead. Not written: the
    zones, per-aircraft methods and limits (BlueSky has its own performance model), which a
    comment line lists when present."""
    acs = list(scenario.aircraft)  # a SimScenario has at least one
    for name, value in (("lookahead", lookahead), ("alt_ft", alt_ft)):
        if not (math.isfinite(value) and value > 0.0):
            raise ScenarioError(f"{name}: must be a positive number, got {value}")
    plane = LocalPlane(*origin)
    rpz = 2.0 * max(float(ac.radius) for ac in acs)
    lines = [
        f"# {scenario.name}: {len(acs)} aircraft written by ptcot simulate (the same traffic; "
        f"{alt_ft:.0f} ft, type {actype}, zone {rpz:.0f} m, look-ahead {lookahead:g} s)",
    ]
    if scenario.zones:
        lines.append(f"# {len(scenario.zones)} zone(s) not written")
    if len({float(ac.radius) for ac in acs}) > 1:
        lines.append("# radii differ: BlueSky's zone is twice the largest")
    lines.append(f"00:00:00.00>ZONER {rpz / 1852.0:.6f}")
    lines.append(f"00:00:00.00>DTLOOK {lookahead:g}")
    for ac in acs:
        acid = str(ac.name).upper().replace(" ", "_")
        la, lo = plane.latlon(np.array([ac.position], dtype=float))
        v_en = plane.east_north(la, lo, np.array([ac.velocity], dtype=float))[0]
        hdg = heading_to_track(math.degrees(math.atan2(v_en[1], v_en[0])))
        cas = isa_tas_to_cas(float(np.hypot(*v_en)), alt_ft * FT)
        gla, glo = plane.latlon(np.array([ac.goal], dtype=float))
        goal = f"{float(gla[0]):.8f},{float(glo[0]):.8f}"
        lines.append(
            "00:00:00.00>" + cre_line(acid, actype, float(la[0]), float(lo[0]), hdg, alt_ft, cas)
        )
        lines.append(f"00:00:00.00>ADDWPT {acid},{goal}")
        lines.append(f"00:00:00.00>ATDIST {acid},{goal},{float(ac.radius) / 1852.0:.6f},DEL {acid}")
        if not ac.cooperative:
            lines.append(f"00:00:00.00>RESOOFF {acid}")
    return "\n".join(lines) + "\n"


#: ``random-multi`` drawn at BlueSky's scale: radii half BlueSky's default zone, airliner speeds.
BLUESKY_RANDOM_SPEEDS = (130.0, 210.0)


def suite_scn(spec: str, *, n: int = 10, seed: int = 0, **kwargs: Any) -> str:
    """A ptcot suite or scenario file (:func:`~ptcot_opt.scenarios.load_suite`) as ``.scn``
    text (:func:`situations_scn`; ``kwargs`` go there). ``random-multi`` is drawn at BlueSky's
    scale (:func:`~ptcot_opt.suites.random_multi` with radii ``RPZ_DEFAULT/2`` and speeds
    :data:`BLUESKY_RANDOM_SPEEDS` m/s, ``n`` situations of ``seed``, no pair starting within
    twice its separation: ``clear_start="all"``, since every aircraft of it flies and resolves
    in BlueSky): the random airspace of the comparison. The other suites keep their
    geometry (their radii are not written: BlueSky's zone applies)."""
    if spec == "random-multi":
        sits = random_multi(
            n,
            seed,
            radius=(0.5 * RPZ_DEFAULT, 0.5 * RPZ_DEFAULT),
            own_speed=BLUESKY_RANDOM_SPEEDS,
            intruder_speed=BLUESKY_RANDOM_SPEEDS,
            clear_start="all",
        )
        name = f"random-multi-bluesky-n{n}-s{seed}"
    else:
        sits = load_suite(spec)
        name = str(spec)
    return situations_scn(sits, name=name, **kwargs)
