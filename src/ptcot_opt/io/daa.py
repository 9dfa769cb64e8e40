"""DAIDALUS ``.daa`` encounter files: read and write.

A ``.daa`` file (NASA DAIDALUS, the detect-and-avoid community's exchange format) is a table:

1. a header row of column names, e.g. ``NAME sx sy sz vx vy vz time`` (flat, Euclidean) or
   ``NAME lat lon alt trk gs vs time`` (geodetic), separated by commas and/or blanks;
2. an optional units row, e.g. ``[none] [nmi] [nmi] [ft] [knot] [knot] [fpm] [s]``;
3. one row per aircraft per time step, the ownship first in each time step.

Lines starting with ``#`` and parameter lines (``key = value``) are skipped; extra columns
(``alerter``, ``heading``, the ``*_std`` uncertainties...) are ignored. Column names are
case-insensitive and follow DAIDALUS's aliases (``x``/``sx``, ``long``/``lon``, ``track``/``trk``,
``groundspeed``/``gs``, ``t``/``time``...). Without a units row DAIDALUS's defaults apply:
``nmi`` for ``sx``/``sy``, ``ft`` for ``sz``/``alt``, ``deg`` for ``lat``/``lon``/``trk``, ``knot``
for ``vx``/``vy``/``gs``, ``fpm`` for ``vz``/``vs``, ``s`` for time. ``vx``/``vy`` are the east
and north components; ``trk`` is the compass track (degrees clockwise from north). Two optional
columns ``ax``/``ay`` (east/north acceleration, default ``[m/s^2]``) are a ptcot extension so
that accelerating encounters round-trip; DAIDALUS ignores them.

The encounter is the **first time step** (the rows whose time equals the first row's): its
first row is the own aircraft, the others are traffic. Time is shifted so that this step is
t = 0 (:func:`daa_time_steps` reads every time step, each as a situation). The encounter is
horizontal: altitudes and vertical speeds are read (and their units checked) but not used. A
``.daa`` file carries no protective radius: pass ``radius``.
Values beyond physical sanity bounds (:data:`~ptcot_opt._validation.MAX_DISTANCE` and the
like: 10⁶ km, 10⁵ m/s, 10⁴ m/s²) are errors naming the file and line, and so is geodetic
traffic farther than :data:`MAX_GEODETIC_RANGE` (2000 km) from the ownship.

Geodetic files are projected to a local plane (x east, y north, metres) centred on the
ownship: ``projection="aeqd"`` (default) is pyproj's azimuthal equidistant projection on WGS84
(the optional extra ``geo``); ``projection="sphere"`` is the closed-form spherical azimuthal
equidistant projection on a sphere of radius 6 371 008.8 m, with no dependency. Velocities and
accelerations go through the projection's local Jacobian (a 1 m east/north geodesic step
projected and differenced), so tracks stay exact at the traffic's position too.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import _validation as val
from ..exceptions import BackendNotFound, ScenarioError
from ..kinematics import Aircraft
from ..situation import Encounter, Limits, Situation
from .files import read_text

__all__ = [
    "daa_encounters",
    "daa_situation",
    "daa_time_steps",
    "dump_daa",
    "load_daa",
    "local_projection",
    "plane_jacobians",
    "read_daa_table",
]

EARTH_RADIUS = 6_371_008.8  # mean Earth radius (m), IUGG
MAX_GEODETIC_RANGE = 2_000_000.0
"""Farthest traffic (m, from the ownship) of a geodetic file: the plane's scale error across
the line of sight is below 1.7 % there (``c / sin c - 1`` for ``c`` = range / Earth radius)."""

# --------------------------------------------------------------------------- units
_LENGTH = {"m": 1.0, "km": 1000.0, "ft": 0.3048, "nmi": 1852.0, "nm": 1852.0, "mi": 1609.344}
_SPEED = {
    "m/s": 1.0,
    "mps": 1.0,
    "km/h": 1000.0 / 3600.0,
    "kph": 1000.0 / 3600.0,
    "knot": 1852.0 / 3600.0,
    "knots": 1852.0 / 3600.0,
    "kn": 1852.0 / 3600.0,
    "kts": 1852.0 / 3600.0,
    "kt": 1852.0 / 3600.0,
    "mph": 1609.344 / 3600.0,
    "fpm": 0.3048 / 60.0,
    "ft/min": 0.3048 / 60.0,
    "ft/s": 0.3048,
    "fps": 0.3048,
}
_ANGLE = {"deg": math.pi / 180.0, "rad": 1.0}
_TIME = {"s": 1.0, "sec": 1.0, "min": 60.0, "h": 3600.0, "hr": 3600.0}
_ACCEL = {"m/s^2": 1.0, "m/s2": 1.0, "ft/s^2": 0.3048, "g": 9.80665}
_KINDS: dict[str, dict[str, float]] = {
    "length": _LENGTH,
    "speed": _SPEED,
    "angle": _ANGLE,
    "time": _TIME,
    "accel": _ACCEL,
}
_NONE = {"none", "unitless", "-", ""}

# canonical column -> (aliases, kind, DAIDALUS default unit)
_COLUMNS: dict[str, tuple[tuple[str, ...], str, str]] = {
    "name": (("name", "aircraft", "id", "acid"), "none", "none"),
    "sx": (("sx", "x"), "length", "nmi"),
    "sy": (("sy", "y"), "length", "nmi"),
    "sz": (("sz", "z"), "length", "ft"),
    "lat": (("lat", "latitude"), "angle", "deg"),
    "lon": (("lon", "long", "longitude"), "angle", "deg"),
    "alt": (("alt", "altitude"), "length", "ft"),
    "vx": (("vx",), "speed", "knot"),
    "vy": (("vy",), "speed", "knot"),
    "vz": (("vz",), "speed", "fpm"),
    "trk": (("trk", "track"), "angle", "deg"),
    "gs": (("gs", "groundspeed", "groundspd"), "speed", "knot"),
    "vs": (("vs", "verticalspeed", "hdot"), "speed", "fpm"),
    "time": (("time", "t", "tm", "clock", "st"), "time", "s"),
    "ax": (("ax",), "accel", "m/s^2"),
    "ay": (("ay",), "accel", "m/s^2"),
}
_ALIAS = {alias: canon for canon, (aliases, _, _) in _COLUMNS.items() for alias in aliases}

_SPLIT = re.compile(r"[,\s]+")


def _unit_factor(unit: str, kind: str, column: str, where: str) -> float:
    u = unit.strip().strip("[]").strip().lower()
    if kind == "none":
        return 1.0
    if u in _NONE:
        raise ScenarioError(f"{where}: column {column!r} needs a {kind} unit, got {unit!r}")
    table = _KINDS[kind]
    if u not in table:
        other = next((k for k, t in _KINDS.items() if u in t), None)
        hint = f" (that is a {other} unit)" if other else ""
        raise ScenarioError(
            f"{where}: unknown {kind} unit {unit!r} for column {column!r}{hint}; "
            f"known: {', '.join(sorted(table))}"
        )
    return table[u]


# --------------------------------------------------------------------------- table
@dataclass(frozen=True, slots=True)
class DaaTable:
    """The parsed rows of a ``.daa`` file, in SI units (angles in radians).

    ``columns`` maps each recognised canonical column to its values (one per row); ``names``
    are the aircraft names, ``lines`` the file line number of each row.
    """

    path: str
    columns: dict[str, np.ndarray]
    names: tuple[str, ...]
    lines: tuple[int, ...]

    @property
    def geodetic(self) -> bool:
        return "lat" in self.columns


def _tokens(line: str) -> list[str]:
    return [t for t in _SPLIT.split(line.strip()) if t != ""]


def read_daa_table(path: str | Path) -> DaaTable:
    """Parse a ``.daa`` file into SI columns. Errors name the file, line and column."""
    p = Path(path)
    text = read_text(p, ".daa file")
    rows: list[tuple[int, list[str]]] = []
    for k, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#") or "=" in line:
            continue
        rows.append((k, _tokens(line)))
    if not rows:
        raise ScenarioError(f"{p}: empty .daa file (no header row)")
    hline, header = rows[0]
    canon: list[str | None] = []
    seen: dict[str, str] = {}
    for tok in header:
        c = _ALIAS.get(tok.lower())
        if c is not None:
            if c in seen:
                raise ScenarioError(f"{p}:{hline}: columns {seen[c]!r} and {tok!r} both give {c!r}")
            seen[c] = tok
        canon.append(c)
    if "name" not in seen:
        raise ScenarioError(f"{p}:{hline}: header has no NAME column (got {' '.join(header)})")
    if canon[0] != "name":
        raise ScenarioError(f"{p}:{hline}: the first column must be NAME, got {header[0]!r}")
    flat = "sx" in seen or "sy" in seen
    geo = "lat" in seen or "lon" in seen
    if flat and geo:
        raise ScenarioError(f"{p}:{hline}: header mixes sx/sy and lat/lon columns")
    need_pos = ("sx", "sy") if flat else ("lat", "lon")
    for c in need_pos:
        if c not in seen:
            raise ScenarioError(f"{p}:{hline}: header has no {c!r} column")
    cart = "vx" in seen or "vy" in seen
    polar = "trk" in seen or "gs" in seen
    if cart and polar:
        raise ScenarioError(f"{p}:{hline}: header mixes vx/vy and trk/gs columns")
    if not (cart or polar):
        raise ScenarioError(f"{p}:{hline}: header has no velocity columns (vx vy, or trk gs)")
    for c in ("vx", "vy") if cart else ("trk", "gs"):
        if c not in seen:
            raise ScenarioError(f"{p}:{hline}: header has no {c!r} column (velocity)")
    if ("ax" in seen) != ("ay" in seen):
        raise ScenarioError(f"{p}:{hline}: give both ax and ay columns, or neither")

    data_rows = rows[1:]
    units: list[str] | None = None
    if data_rows and any(t.startswith("[") for t in data_rows[0][1]):
        uline, units = data_rows[0]
        data_rows = data_rows[1:]
        if len(units) != len(header):
            raise ScenarioError(
                f"{p}:{uline}: units row has {len(units)} entries, header has {len(header)}"
            )
    factors: dict[str, float] = {}
    for j, c in enumerate(canon):
        if c is None:
            continue
        _, kind, default = _COLUMNS[c]
        unit = units[j] if units is not None else default
        where = f"{p}:{uline if units is not None else hline}"
        factors[c] = _unit_factor(unit, kind, header[j], where)
    if not data_rows:
        raise ScenarioError(f"{p}: no aircraft rows after the header")

    idx = {c: j for j, c in enumerate(canon) if c is not None}
    names: list[str] = []
    lines: list[int] = []
    values: dict[str, list[float]] = {c: [] for c in idx if c != "name"}
    for line_no, toks in data_rows:
        if len(toks) != len(header):
            raise ScenarioError(
                f"{p}:{line_no}: row has {len(toks)} entries, header has {len(header)}"
            )
        names.append(toks[0])
        lines.append(line_no)
        for c, j in idx.items():
            if c == "name":
                continue
            try:
                x = float(toks[j])
            except ValueError:
                raise ScenarioError(
                    f"{p}:{line_no}: column {header[j]!r}: expected a number, got {toks[j]!r}"
                ) from None
            if not math.isfinite(x):
                raise ScenarioError(f"{p}:{line_no}: column {header[j]!r}: must be finite")
            values[c].append(x * factors[c])
    columns = {c: np.array(v) for c, v in values.items()}
    if "lat" in columns:
        bad = np.flatnonzero(np.abs(columns["lat"]) > math.pi / 2.0 + 1e-12)
        if bad.size:
            raise ScenarioError(f"{p}:{lines[bad[0]]}: column 'lat': outside [-90, 90] degrees")
    if "gs" in columns:
        bad = np.flatnonzero(columns["gs"] < 0.0)
        if bad.size:
            raise ScenarioError(f"{p}:{lines[bad[0]]}: column 'gs': must be >= 0")
    return DaaTable(str(p), columns, tuple(names), tuple(lines))


# --------------------------------------------------------------------------- projections
Projector = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def _sphere_forward(lat0: float, lon0: float) -> tuple[Projector, Projector]:
    """Spherical azimuthal equidistant projection centred at (lat0, lon0), radians -> m."""
    s0, c0 = math.sin(lat0), math.cos(lat0)

    def fwd(lat: np.ndarray, lon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dl = lon - lon0
        cosc = np.clip(s0 * np.sin(lat) + c0 * np.cos(lat) * np.cos(dl), -1.0, 1.0)
        c = np.arccos(cosc)
        k = np.where(c < 1e-12, 1.0, c / np.where(c < 1e-12, 1.0, np.sin(c)))
        x = EARTH_RADIUS * k * np.cos(lat) * np.sin(dl)
        y = EARTH_RADIUS * k * (c0 * np.sin(lat) - s0 * np.cos(lat) * np.cos(dl))
        return x, y

    def inv(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rho = np.hypot(x, y)
        c = rho / EARTH_RADIUS
        safe = np.where(rho < 1e-9, 1.0, rho)
        lat = np.where(
            rho < 1e-9,
            lat0,
            np.arcsin(np.clip(np.cos(c) * s0 + y * np.sin(c) * c0 / safe, -1.0, 1.0)),
        )
        lon = lon0 + np.arctan2(x * np.sin(c), safe * c0 * np.cos(c) - y * s0 * np.sin(c))
        return lat, lon

    return fwd, inv


def _sphere_step(
    lat: np.ndarray, lon: np.ndarray, az: float, dist: float
) -> tuple[np.ndarray, np.ndarray]:
    """Great-circle step of ``dist`` m along azimuth ``az`` (rad from north)."""
    d = dist / EARTH_RADIUS
    lat2 = np.arcsin(np.sin(lat) * math.cos(d) + np.cos(lat) * math.sin(d) * math.cos(az))
    lon2 = lon + np.arctan2(
        math.sin(az) * math.sin(d) * np.cos(lat), math.cos(d) - np.sin(lat) * np.sin(lat2)
    )
    return lat2, lon2


def local_projection(
    kind: str, lat0: float, lon0: float, *, radius: float | None = None
) -> tuple[Projector, Projector, Callable[..., tuple[np.ndarray, np.ndarray]]]:
    """(forward, inverse, geodesic step) for ``kind`` centred at (lat0, lon0), radians.

    ``"aeqd"``: pyproj's azimuthal equidistant projection on WGS84, or on the sphere of
    ``radius`` metres when given (BlueSky's Earth, :mod:`ptcot_opt.peers.geo`); ``"sphere"``:
    the same projection on the mean sphere without pyproj. The forward map takes (lat, lon)
    and the inverse returns them; the step is ``step(lat, lon, azimuth, distance)`` along a
    geodesic (azimuth in radians from north)."""
    if kind == "sphere":
        s_fwd, s_inv = _sphere_forward(lat0, lon0)
        return s_fwd, s_inv, _sphere_step
    if kind != "aeqd":
        raise ScenarioError(f"projection: expected 'aeqd' or 'sphere', got {kind!r}")
    try:
        import pyproj
    except ImportError:
        raise BackendNotFound(
            "projection: 'aeqd' needs pyproj (pip install 'ptcot-opt[geo]'); "
            "or use projection='sphere'"
        ) from None
    if radius is None:
        shape: dict[str, Any] = {"ellps": "WGS84"}
        geod = pyproj.Geod(ellps="WGS84")
    else:
        shape = {"R": float(radius)}
        geod = pyproj.Geod(a=float(radius), b=float(radius))
    proj = pyproj.Proj(proj="aeqd", lat_0=math.degrees(lat0), lon_0=math.degrees(lon0), **shape)

    def fwd(lat: np.ndarray, lon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, y = proj(np.degrees(lon), np.degrees(lat))
        return np.asarray(x, dtype=float), np.asarray(y, dtype=float)

    def inv(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lon, lat = proj(x, y, inverse=True)
        return np.radians(np.asarray(lat, dtype=float)), np.radians(np.asarray(lon, dtype=float))

    def step(lat: np.ndarray, lon: np.ndarray, az: float, dist: float) -> tuple[Any, Any]:
        n = np.size(lat)
        lon2, lat2, _ = geod.fwd(
            np.degrees(lon), np.degrees(lat), np.full(n, math.degrees(az)), np.full(n, dist)
        )
        return np.radians(np.asarray(lat2, dtype=float)), np.radians(np.asarray(lon2, dtype=float))

    return fwd, inv, step


def plane_jacobians(
    fwd: Projector, step: Callable[..., Any], lat: np.ndarray, lon: np.ndarray
) -> np.ndarray:
    """d(plane x, y)/d(east, north) at each point, shape (n, 2, 2), from 1 m geodesic steps."""
    h = 1.0
    jac = np.empty((lat.size, 2, 2))
    for col, az in ((0, math.pi / 2.0), (1, 0.0)):
        la_p, lo_p = step(lat, lon, az, h)
        la_m, lo_m = step(lat, lon, az + math.pi, h)
        xp, yp = fwd(la_p, lo_p)
        xm, ym = fwd(la_m, lo_m)
        jac[:, 0, col] = (xp - xm) / (2 * h)
        jac[:, 1, col] = (yp - ym) / (2 * h)
    return jac


# --------------------------------------------------------------------------- encounters
def _first_step(table: DaaTable) -> np.ndarray:
    """Row indices of the first time step."""
    if "time" not in table.columns:
        return np.arange(len(table.names))
    t = table.columns["time"]
    return np.flatnonzero(t == t[0])


def _time_steps(table: DaaTable) -> list[np.ndarray]:
    """Row indices of every time step, in the order the steps first appear."""
    if "time" not in table.columns:
        return [np.arange(len(table.names))]
    t = table.columns["time"]
    values, first = np.unique(t, return_index=True)
    return [np.flatnonzero(t == values[k]) for k in np.argsort(first)]


def _states(
    table: DaaTable, rows: np.ndarray, projection: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Plane positions, velocities, accelerations (m, m/s, m/s²) of ``rows``."""
    cols = table.columns
    if "vx" in cols:
        ve, vn = cols["vx"][rows], cols["vy"][rows]
    else:
        trk, gs = cols["trk"][rows], cols["gs"][rows]
        ve, vn = gs * np.sin(trk), gs * np.cos(trk)
    acc_en = (
        np.stack([cols["ax"][rows], cols["ay"][rows]], axis=1)
        if "ax" in cols
        else np.zeros((rows.size, 2))
    )
    vel_en = np.stack([ve, vn], axis=1)
    if not table.geodetic:
        pos = np.stack([cols["sx"][rows], cols["sy"][rows]], axis=1)
        return pos, vel_en, acc_en
    lat, lon = cols["lat"][rows], cols["lon"][rows]
    fwd, _, step = local_projection(projection, float(lat[0]), float(lon[0]))
    x, y = fwd(lat, lon)
    jac = plane_jacobians(fwd, step, lat, lon)
    vel = np.einsum("nij,nj->ni", jac, vel_en)
    acc = np.einsum("nij,nj->ni", jac, acc_en)
    return np.stack([x, y], axis=1), vel, acc


def _radii(
    radius: float, intruder_radius: float | None, horizon: float, limits: Limits | None
) -> tuple[float, float, float]:
    """The radii and the horizon, checked (and ``limits``' type)."""
    r_own = val.positive_float(radius, "radius")
    r_int = (
        r_own if intruder_radius is None else val.positive_float(intruder_radius, "intruder_radius")
    )
    H = val.horizon(horizon)
    val.at_most(r_own, val.MAX_DISTANCE, "radius", "m")
    val.at_most(r_int, val.MAX_DISTANCE, "intruder_radius", "m")
    val.at_most(H, val.MAX_HORIZON, "horizon", "s")
    if limits is not None and not isinstance(limits, Limits):
        raise ScenarioError(f"limits: expected Limits, got {type(limits).__name__}")
    return r_own, r_int, H


def _first_step_aircraft(
    path: str | Path,
    radius: float,
    intruder_radius: float | None,
    horizon: float,
    limits: Limits | None,
    projection: str,
) -> tuple[list[Aircraft], float, Limits, str]:
    """The aircraft of a file's first time step (ownship first), validated."""
    r_own, r_int, H = _radii(radius, intruder_radius, horizon, limits)
    table = read_daa_table(path)
    rows = _first_step(table)
    if rows.size < 2:
        raise ScenarioError(
            f"{table.path}:{table.lines[rows[0]]}: the first time step has only the ownship "
            f"{table.names[rows[0]]!r}; an encounter needs traffic"
        )
    acs = _step_aircraft(table, rows, r_own, r_int, projection, "the first time step")
    return acs, H, Limits() if limits is None else limits, str(table.path)


def _step_aircraft(
    table: DaaTable, rows: np.ndarray, r_own: float, r_int: float, projection: str, step: str
) -> list[Aircraft]:
    """The aircraft of one time step's ``rows`` (ownship first), validated."""
    names = [table.names[i] for i in rows]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise ScenarioError(f"{table.path}: aircraft {dup!r} appears twice in {step}")
    pos, vel, acc = _states(table, rows, projection)
    for k, row in enumerate(rows):
        where = f"{table.path}:{table.lines[row]}"
        if table.geodetic and k > 0 and float(np.hypot(*pos[k])) > MAX_GEODETIC_RANGE:
            raise ScenarioError(
                f"{where}: {table.names[row]!r} is {np.hypot(*pos[k]) / 1000.0:.0f} km from "
                f"the ownship; a geodetic .daa encounter is projected on a plane around the "
                f"ownship, which holds within {MAX_GEODETIC_RANGE / 1000.0:.0f} km"
            )
        val.at_most(tuple(pos[k]), val.MAX_DISTANCE, f"{where}: position", "m")
        val.at_most(tuple(vel[k]), val.MAX_SPEED, f"{where}: velocity", "m/s")
        val.at_most(tuple(acc[k]), val.MAX_ACCELERATION, f"{where}: acceleration", "m/s²")
    try:
        acs = [
            Aircraft(
                tuple(pos[k]), tuple(vel[k]), r_own if k == 0 else r_int, tuple(acc[k]),
                name=names[k],
            )
            for k in range(rows.size)
        ]  # fmt: skip
    except ScenarioError as exc:
        raise ScenarioError(f"{table.path}: {exc}") from None
    return acs


def daa_situation(
    path: str | Path,
    *,
    radius: float,
    intruder_radius: float | None = None,
    horizon: float = 300.0,
    limits: Limits | None = None,
    projection: str = "aeqd",
) -> Situation:
    """The first time step of a ``.daa`` file as one situation: the ownship against every
    traffic aircraft (an :class:`~ptcot_opt.Encounter` when there is one). Named by the
    file's stem."""
    acs, H, lim, where = _first_step_aircraft(
        path, radius, intruder_radius, horizon, limits, projection
    )
    stem = Path(path).stem
    try:
        if len(acs) == 2:
            return Encounter(acs[0], acs[1], H, lim, name=stem)
        return Situation(acs[0], acs[1:], horizon=H, limits=lim, name=stem)
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {exc}") from None


def daa_encounters(
    path: str | Path,
    *,
    radius: float,
    intruder_radius: float | None = None,
    horizon: float = 300.0,
    limits: Limits | None = None,
    projection: str = "aeqd",
) -> list[Encounter]:
    """One encounter per traffic aircraft of the first time step (own vs each), file order.

    Names are ``"<stem>"`` when there is one intruder and ``"<stem>:<intruder name>"`` else.
    """
    acs, H, lim, where = _first_step_aircraft(
        path, radius, intruder_radius, horizon, limits, projection
    )
    stem = Path(path).stem
    try:
        return [
            Encounter(acs[0], x, H, lim, name=stem if len(acs) == 2 else f"{stem}:{x.name}")
            for x in acs[1:]
        ]
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {exc}") from None


def daa_time_steps(
    path: str | Path,
    *,
    radius: float,
    intruder_radius: float | None = None,
    horizon: float = 300.0,
    limits: Limits | None = None,
    projection: str = "aeqd",
) -> list[tuple[float, Situation]]:
    """Every time step of a ``.daa`` file as ``(time, situation)``, in file order.

    Each situation is the ownship against every traffic aircraft of that step (possibly none),
    with the step's states at t = 0 (``time`` is the step's time in the file, in seconds);
    geodetic steps are each projected around that step's ownship. Named ``"<stem>@<time>"``.
    """
    r_own, r_int, H = _radii(radius, intruder_radius, horizon, limits)
    lim = Limits() if limits is None else limits
    table = read_daa_table(path)
    stem = Path(path).stem
    out: list[tuple[float, Situation]] = []
    times = table.columns.get("time")
    for rows in _time_steps(table):
        t = 0.0 if times is None else float(times[rows[0]])
        acs = _step_aircraft(table, rows, r_own, r_int, projection, f"the time step t={t:g} s")
        try:
            out.append((t, Situation(acs[0], acs[1:], horizon=H, limits=lim, name=f"{stem}@{t:g}")))
        except ScenarioError as exc:
            line = table.lines[rows[0]]
            raise ScenarioError(f"{table.path}:{line}: {exc}") from None
    return out


def load_daa(
    path: str | Path,
    *,
    radius: float,
    intruder_radius: float | None = None,
    horizon: float = 300.0,
    limits: Limits | None = None,
    projection: str = "aeqd",
    intruder: str | int | None = None,
) -> Encounter:
    """Read the first time step of a ``.daa`` file as an :class:`~ptcot_opt.Encounter`.

    Parameters
    ----------
    path : the file.
    radius : protective radius of the own aircraft (m); a ``.daa`` file carries none.
    intruder_radius : the intruder's (m), default ``radius``.
    horizon : planning horizon (s), default 300.
    limits : planning limits, default :class:`~ptcot_opt.Limits` ().
    projection : ``"aeqd"`` (pyproj, WGS84) or ``"sphere"`` for geodetic files.
    intruder : which traffic aircraft when there are several (its name or its 0-based index
        among the traffic); required then.

    Flat files keep their coordinates; geodetic files are projected on a plane centred on the
    ownship, which then starts at the origin.
    """
    encs = daa_encounters(
        path,
        radius=radius,
        intruder_radius=intruder_radius,
        horizon=horizon,
        limits=limits,
        projection=projection,
    )
    names = [e.intruder.name for e in encs]
    if intruder is None:
        if len(encs) > 1:
            raise ScenarioError(
                f"intruder: {path} has {len(encs)} traffic aircraft ({', '.join(names)}); "
                "choose one by name or index"
            )
        enc = encs[0]
    elif isinstance(intruder, str):
        if intruder not in names:
            raise ScenarioError(f"intruder: no aircraft {intruder!r} in {path} ({names})")
        enc = encs[names.index(intruder)]
    elif isinstance(intruder, int) and not isinstance(intruder, bool):
        if not 0 <= intruder < len(encs):
            raise ScenarioError(f"intruder: index {intruder} out of range 0..{len(encs) - 1}")
        enc = encs[intruder]
    else:
        raise ScenarioError(f"intruder: expected a name or an index, got {intruder!r}")
    return enc.replace(name=Path(path).stem)


# --------------------------------------------------------------------------- writer
_UNITS = {
    "si": {"length": "m", "speed": "m/s", "vspeed": "m/s", "alt": "m"},
    "aviation": {"length": "nmi", "speed": "knot", "vspeed": "fpm", "alt": "ft"},
}


def _fmt(x: float) -> str:
    return repr(float(x) + 0.0)


def dump_daa(
    enc: Encounter,
    *,
    form: str = "flat",
    units: str = "si",
    origin: tuple[float, float] = (0.0, 0.0),
    projection: str = "aeqd",
    steps: int = 1,
    dt: float = 1.0,
    t0: float = 0.0,
    path: str | Path | None = None,
) -> str:
    """Write ``enc`` as a ``.daa`` table (and to ``path`` if given); returns the text.

    ``form="flat"`` writes ``NAME sx sy sz vx vy vz time``; ``form="latlon"`` writes
    ``NAME lat lon alt trk gs vs time`` with the own aircraft's start at ``origin`` (lat, lon
    in degrees) and the plane mapped back through ``projection``. ``units`` is ``"si"`` (m,
    m/s) or ``"aviation"`` (nmi, knot, ft, fpm). ``steps`` time steps ``t0, t0 + dt, ...``
    propagate the states (constant acceleration); :func:`load_daa` reads the first one back.
    Accelerations, when any is non-zero, go in the ``ax ay`` columns ([m/s^2], east/north).
    Radii and limits are not part of the format.
    """
    if form not in ("flat", "latlon"):
        raise ScenarioError(f"form: expected 'flat' or 'latlon', got {form!r}")
    if units not in _UNITS:
        raise ScenarioError(f"units: expected 'si' or 'aviation', got {units!r}")
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise ScenarioError(f"steps: expected an integer >= 1, got {steps!r}")
    step_dt = val.positive_float(dt, "dt")
    t_start = val.finite_float(t0, "t0")
    u = _UNITS[units]
    f_len = _LENGTH[u["length"]]
    f_spd = _SPEED[u["speed"]]
    f_vs = _SPEED[u["vspeed"]]
    f_alt = _LENGTH[u["alt"]]
    acs = (enc.own, enc.intruder)
    accel = any(a.acceleration != (0.0, 0.0) for a in acs)
    names = [a.name or ("Ownship" if i == 0 else f"Traffic{i}") for i, a in enumerate(acs)]
    if len(set(names)) != len(names):
        names = [f"{n}{i}" for i, n in enumerate(names)]
    names = [re.sub(r"[,\s]+", "_", n) for n in names]
    if form == "flat":
        header = ["NAME", "sx", "sy", "sz", "vx", "vy", "vz", "time"]
        urow = ["[none]", f"[{u['length']}]", f"[{u['length']}]", f"[{u['alt']}]"]
        urow += [f"[{u['speed']}]", f"[{u['speed']}]", f"[{u['vspeed']}]", "[s]"]
    else:
        header = ["NAME", "lat", "lon", "alt", "trk", "gs", "vs", "time"]
        urow = ["[none]", "[deg]", "[deg]", f"[{u['alt']}]", "[deg]"]
        urow += [f"[{u['speed']}]", f"[{u['vspeed']}]", "[s]"]
        lat0 = math.radians(val.finite_float(origin[0], "origin"))
        lon0 = math.radians(val.finite_float(origin[1], "origin"))
        if abs(lat0) > math.pi / 2:
            raise ScenarioError(f"origin: latitude outside [-90, 90], got {origin[0]}")
        shift = np.array(enc.own.position)
        fwd, inv, step = local_projection(projection, lat0, lon0)
    if accel:
        header += ["ax", "ay"]
        urow += ["[m/s^2]", "[m/s^2]"]
    lines = [" ".join(header), " ".join(urow)]
    for k in range(steps):
        t = k * step_dt
        for name, ac in zip(names, acs, strict=True):
            p, v = ac.state_at(t)
            a = np.array(ac.acceleration)
            if form == "flat":
                vals = [p[0] / f_len, p[1] / f_len, 0.0, v[0] / f_spd, v[1] / f_spd, 0.0]
            else:
                q = p - shift
                lat, lon = inv(np.array([q[0]]), np.array([q[1]]))
                jac = np.linalg.inv(plane_jacobians(fwd, step, lat, lon)[0])
                v_en = jac @ v
                a = jac @ a
                trk = math.degrees(math.atan2(v_en[0], v_en[1])) % 360.0
                gs = float(np.hypot(*v_en))
                vals = [math.degrees(lat[0]), math.degrees(lon[0]), 0.0, trk, gs / f_spd, 0.0]
            vals[2] /= f_alt
            vals[5] /= f_vs
            row = [name] + [_fmt(x) for x in vals] + [_fmt(t_start + t)]
            if accel:
                row += [_fmt(a[0]), _fmt(a[1])]
            lines.append(", ".join(row))
    text = "\n".join(lines) + "\n"
    if path is not None:
        Path(path).write_text(text, encoding="utf-8")
    return text
