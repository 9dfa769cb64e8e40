"""BlueSky's traffic picture as ptcot's data: a :class:`Fleet` snapshot and the situations the
plugin plans.

A :class:`Fleet` holds, per aircraft, what the plugin reads from BlueSky at one ASAS update
(SI units, degrees for angles): position, ground velocity, altitude and vertical speed, the
protected zone and look-ahead of its detection, its speed envelope converted to true airspeed,
its longitudinal acceleration and bank angle, and the NORESO/RESOOFF flags.
:meth:`Fleet.from_bluesky` fills it from ``bluesky.traf`` (the only BlueSky-specific code here);
everything else works on plain arrays, so it is tested without BlueSky.

:func:`own_situation` is the geometry conversion:

* the plane is the azimuthal equidistant projection centred on the own aircraft on BlueSky's
  sphere (:class:`~ptcot_opt.peers.geo.LocalPlane`), velocities mapped with BlueSky's kinematics;
* the own radius is half its ``rpz`` and an intruder's radius is ``max(rpz_own, rpz_j) -
  rpz_own/2``, so that a pair's separation is BlueSky's (the larger ``rpz``; half of each when
  they are equal, which is BlueSky's default);
* the planning margin is ``(resofach - 1) rpz`` (BlueSky's resolution factor ``RFACH``);
* the intruders are every aircraft that BlueSky flags in conflict with the own aircraft and
  every other aircraft within reach in the look-ahead (horizontally: the distance minus the
  separation is at most the sum of the ground speeds times the look-ahead; vertically: inside
  the ``hpz`` layer at some time of the look-ahead, BlueSky's vertical test), minus NORESO ones;
* the limits are BlueSky's: the speed envelope (CAS limits and MMO at the current altitude as
  true airspeed, widened to hold the current speed, except for :data:`ENVELOPE_METHODS` and,
  with ``recover``, for the methods that plan a recovery (:func:`recovers_speed`) above it,
  which slow back into it), the
  turn rate of its bank angle ``g tan φ / V``, and an acceleration bound of ``g tan φ`` (the
  turn's lateral acceleration) for methods that turn, or BlueSky's ``axmax`` for the
  speed-only methods; with ``accel=split`` (the plugin's default for nlp-path, scp-path and
  mvp) also the along-track bound ``a_long_max =
  axmax``, at which BlueSky flies every speed change, and with ``accel=axmax`` the point-mass
  methods' one bound ``|a| <= a_max`` is ``axmax``.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._types import BoolArray, FloatArray
from ..exceptions import PtcotError, ScenarioError
from ..hazards import Traffic
from ..kinematics import Aircraft, Trajectory
from ..planning import get_planner
from ..situation import Encounter, Limits, Situation
from .geo import LocalPlane, bluesky_distance
from .prediction import target_trajectory

__all__ = [
    "ACCELS",
    "ENVELOPE_METHODS",
    "MIN_SHARE_RADIUS",
    "POINT_MASS_METHODS",
    "PREDICTIONS",
    "RECOVERY_SLACK",
    "SPEED_ONLY_METHODS",
    "Fleet",
    "intruders_within_reach",
    "own_limits",
    "own_situation",
    "predict",
    "recovers_speed",
]

#: The least radius an intruder gets in a shared situation, as a fraction of the pair's
#: separation (:func:`own_situation`'s ``shares``: a share of 1/2 with equal zones would
#: otherwise make it 0, and every radius must be positive).
MIN_SHARE_RADIUS = 1e-3

#: How other aircraft are predicted (:mod:`ptcot_opt.peers.prediction`).
PREDICTIONS = ("state", "target")


G0 = 9.80665  # BlueSky's g0 (m/s²)

#: Methods that only change speed: their acceleration bound is BlueSky's longitudinal ``axmax``.
SPEED_ONLY_METHODS = frozenset({"qp-speed", "thesis-speed"})
#: Methods whose one acceleration bound |a| <= a_max covers speed changes and turns alike.
POINT_MASS_METHODS = frozenset({"nlp-path", "scp-path"})
#: Methods that command a velocity and fly to it as BlueSky does (mvp's ``realise="turn"``):
#: their speed envelope is BlueSky's own, not widened to hold the current speed, because
#: BlueSky caps every commanded speed to it (``SYN SUPER``'s 262 m/s is above a B744's
#: 238 m/s at FL200: BlueSky slows every aircraft there to 238 m/s at ``axmax``).
ENVELOPE_METHODS = frozenset({"mvp"})
#: ``Limits.overspeed_decay`` is ``axmax`` times ``1 - RECOVERY_SLACK``: nlp-path meets its
#: along-track bound at ``axmax (1 - 1e-4)`` (its inner slack), so it can follow a decay
#: just below ``axmax``; BlueSky slows at ``axmax`` itself, so the aircraft then leads the
#: plan by ``RECOVERY_SLACK axmax t²/2``, 0.6 m after SYN SUPER's 48 s recovery.
RECOVERY_SLACK = 1e-3
#: How the acceleration bounds are set (the plugin's ``accel`` setting): ``"turn"`` (default)
#: the point-mass methods' |a| <= g tan(bank) alone; ``"split"`` |a| <= g tan(bank) and the
#: along-track part <= axmax (``Limits.a_long_max``), for every method: BlueSky's own
#: kinematics; ``"axmax"`` the point-mass methods' |a| <= axmax (gentle turns).
ACCELS = ("turn", "split", "axmax")

_FIELDS = (
    "lat",
    "lon",
    "alt",
    "trk",
    "gs",
    "v_east",
    "v_north",
    "vs",
    "rpz",
    "hpz",
    "dtlook",
    "v_lo",
    "v_hi",
    "ax_max",
    "bank",
    "sel_trk",
    "sel_tas",
)


@dataclass(frozen=True, slots=True, eq=False)
class Fleet:
    """BlueSky's aircraft at one time (arrays of length ``n``; SI units, angles in degrees).

    ``trk`` is the compass track, ``gs`` the ground speed and ``(v_east, v_north)`` the ground
    velocity; ``rpz``/``hpz`` the protected zone's radius and half height, ``dtlook`` the
    look-ahead (s); ``v_lo``/``v_hi`` the speed envelope as true airspeed (m/s); ``ax_max`` the
    longitudinal acceleration (m/s²); ``bank`` the autopilot's bank angle (rad); ``sel_trk``,
    ``sel_tas`` the track and speed it is steering to (BlueSky's selected values, the
    autopilot's or the resolution's). ``noreso``: nobody avoids this aircraft; ``resooff``: it
    avoids nobody (BlueSky's NORESO, RESOOFF).
    """

    t: float
    ids: tuple[str, ...]
    lat: FloatArray
    lon: FloatArray
    alt: FloatArray
    trk: FloatArray
    gs: FloatArray
    v_east: FloatArray
    v_north: FloatArray
    vs: FloatArray
    rpz: FloatArray
    hpz: FloatArray
    dtlook: FloatArray
    v_lo: FloatArray
    v_hi: FloatArray
    ax_max: FloatArray
    bank: FloatArray
    sel_trk: FloatArray
    sel_tas: FloatArray
    noreso: BoolArray
    resooff: BoolArray

    def __post_init__(self) -> None:
        n = len(self.ids)
        for name in _FIELDS:
            arr = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if arr.size != n:
                raise ScenarioError(
                    f"{name}: expected {n} values (one per aircraft), got {arr.size}"
                )
            if not np.all(np.isfinite(arr)):
                raise ScenarioError(f"{name}: every value must be finite")
            object.__setattr__(self, name, arr)
        for name in ("noreso", "resooff"):
            arr = np.asarray(getattr(self, name), dtype=bool).reshape(-1)
            if arr.size != n:
                raise ScenarioError(f"{name}: expected {n} flags, got {arr.size}")
            object.__setattr__(self, name, arr)

    @property
    def n(self) -> int:
        return len(self.ids)

    def index(self, acid: str) -> int:
        """The index of aircraft ``acid`` (-1 if absent)."""
        try:
            return self.ids.index(acid)
        except ValueError:
            return -1

    def turn_rate(self, i: int) -> float:
        """BlueSky's turn rate of aircraft ``i`` (rad/s): ``g tan(bank) / max(tas, 0.01)``."""
        return G0 * math.tan(float(self.bank[i])) / max(float(self.gs[i]), 0.01)

    @classmethod
    def build(cls, t: float, ids: Sequence[str], **columns: Any) -> Fleet:
        """A fleet from columns; missing ones get BlueSky's defaults (5 NM zone, 1000 ft layer,
        300 s look-ahead, a 72-180 m/s envelope, 0.5 m/s², 25° bank, steering to the current
        track and speed, no flags); ``gs``/``trk`` are derived from ``v_east``/``v_north`` when
        absent. For tests and synthetic pictures."""
        n = len(ids)
        ve = np.asarray(columns.pop("v_east"), dtype=float)
        vn = np.asarray(columns.pop("v_north"), dtype=float)
        defaults: dict[str, Any] = {
            "alt": np.zeros(n),
            "trk": np.degrees(np.arctan2(ve, vn)) % 360.0,
            "gs": np.hypot(ve, vn),
            "vs": np.zeros(n),
            "rpz": np.full(n, 9260.0),
            "hpz": np.full(n, 304.8),
            "dtlook": np.full(n, 300.0),
            "v_lo": np.full(n, 72.0),
            "v_hi": np.full(n, 180.0),
            "ax_max": np.full(n, 0.5),
            "bank": np.full(n, math.radians(25.0)),
            "sel_trk": None,
            "sel_tas": None,
            "noreso": np.zeros(n, dtype=bool),
            "resooff": np.zeros(n, dtype=bool),
        }
        unknown = set(columns) - set(defaults) - {"lat", "lon"}
        if unknown:
            raise ScenarioError(f"{sorted(unknown)[0]}: not a Fleet column")
        defaults.update(columns)
        if defaults["sel_trk"] is None:
            defaults["sel_trk"] = defaults["trk"]
        if defaults["sel_tas"] is None:
            defaults["sel_tas"] = defaults["gs"]
        return cls(t=float(t), ids=tuple(ids), v_east=ve, v_north=vn, **defaults)

    @classmethod
    def from_bluesky(cls, traf: Any, t: float, cr: Any = None) -> Fleet:
        """Read BlueSky's ``traf`` (and its resolution ``cr`` for NORESO/RESOOFF) at time ``t``."""
        from bluesky.tools import aero

        n = int(traf.ntraf)
        alt = np.array(traf.alt, dtype=float)
        perf = traf.perf
        v_lo = np.asarray(aero.vcas2tas(np.asarray(perf.vmin, dtype=float), alt), dtype=float)
        v_hi = np.asarray(aero.vcas2tas(np.asarray(perf.vmax, dtype=float), alt), dtype=float)
        mmo = getattr(perf, "mmo", None)
        if mmo is not None and np.size(mmo) == n:
            v_hi = np.minimum(v_hi, np.asarray(aero.vmach2tas(np.asarray(mmo), alt), dtype=float))
        turnphi = np.asarray(traf.ap.turnphi, dtype=float)
        eps = np.asarray(getattr(traf, "eps", np.full(n, 0.01)), dtype=float)
        bank = np.where(turnphi > eps * eps, turnphi, np.asarray(traf.ap.bankdef, dtype=float))
        noreso = np.zeros(n, dtype=bool) if cr is None else np.asarray(cr.noresoac, dtype=bool)
        resooff = np.zeros(n, dtype=bool) if cr is None else np.asarray(cr.resooffac, dtype=bool)
        return cls(
            t=float(t),
            ids=tuple(traf.id),
            lat=np.array(traf.lat, dtype=float),
            lon=np.array(traf.lon, dtype=float),
            alt=alt,
            trk=np.array(traf.trk, dtype=float),
            gs=np.array(traf.gs, dtype=float),
            v_east=np.array(traf.gseast, dtype=float),
            v_north=np.array(traf.gsnorth, dtype=float),
            vs=np.array(traf.vs, dtype=float),
            rpz=np.array(traf.cd.rpz, dtype=float),
            hpz=np.array(traf.cd.hpz, dtype=float),
            dtlook=np.array(traf.cd.dtlookahead, dtype=float),
            v_lo=v_lo,
            v_hi=v_hi,
            ax_max=np.maximum(np.asarray(perf.axmax, dtype=float), 1e-3),
            bank=np.clip(bank, math.radians(1.0), math.radians(80.0)),
            sel_trk=np.array(traf.aporasas.trk, dtype=float),
            sel_tas=np.array(traf.aporasas.tas, dtype=float),
            noreso=noreso,
            resooff=resooff,
        )


def _vertical_overlap(f: Fleet, i: int, j: NDArray[np.int64]) -> BoolArray:
    """Whether aircraft ``j`` are inside ``i``'s vertical layer at some time of the look-ahead
    (BlueSky's test: linear vertical motion, the larger ``hpz`` of the pair)."""
    dalt = f.alt[i] - f.alt[j]
    dvs = f.vs[i] - f.vs[j]
    hpz = np.maximum(f.hpz[i], f.hpz[j])
    now = np.abs(dalt) < hpz
    with np.errstate(divide="ignore", invalid="ignore"):
        dvs_safe = np.where(np.abs(dvs) < 1e-6, 1e-6, dvs)
        t_hi = (dalt + hpz) / -dvs_safe
        t_lo = (dalt - hpz) / -dvs_safe
    t_in, t_out = np.minimum(t_hi, t_lo), np.maximum(t_hi, t_lo)
    later = (t_in < f.dtlook[i]) & (t_out > 0.0)
    return now | later


def intruders_within_reach(
    f: Fleet, i: int, flagged: Collection[int] = (), *, skip_noreso: bool = True
) -> list[int]:
    """The aircraft own ``i`` plans against: those ``flagged`` in conflict with it, and every
    other one that can come within separation in the look-ahead (module doc), minus NORESO
    ones (unless ``skip_noreso`` is False)."""
    others = np.array([j for j in range(f.n) if j != i], dtype=np.int64)
    if others.size == 0:
        return []
    dist = bluesky_distance(f.lat[i], f.lon[i], f.lat[others], f.lon[others])
    sep = np.maximum(f.rpz[i], f.rpz[others])
    reach = (f.gs[i] + f.gs[others]) * f.dtlook[i]
    near = (dist - sep <= reach) & _vertical_overlap(f, i, others)
    keep = set(others[near].tolist()) | set(flagged)
    return sorted(j for j in keep if j != i and not (skip_noreso and f.noreso[j]))


def recovers_speed(method: str) -> bool:
    """Whether ``method``'s planner plans the slowing down from above ``v_max``
    (``Limits.overspeed_decay``): it declares ``recovers_speed`` (nlp-path, nlp-heading).
    A method whose backend is missing plans nothing, so False."""
    try:
        return bool(getattr(get_planner(method), "recovers_speed", False))
    except PtcotError:
        return False


def own_limits(
    f: Fleet,
    i: int,
    method: str,
    margin: float,
    accel: str = "turn",
    *,
    speed: float | None = None,
    recover: bool = False,
) -> Limits:
    """BlueSky's limits for own ``i`` (module doc), with the planning ``margin`` (m);
    ``accel`` (:data:`ACCELS`) sets the acceleration bounds: with ``"split"`` ``a_max`` is
    the lateral acceleration of BlueSky's turns, ``g tan(bank)``, and ``a_long_max`` its
    longitudinal ``axmax``, at which BlueSky flies every speed change. ``speed`` (default
    its ground speed) is the speed the plan starts from, which the envelope is widened to
    hold. With ``recover``, a method that plans a recovery (:func:`recovers_speed`) above
    the envelope gets the
    envelope itself and ``overspeed_decay`` (:data:`RECOVERY_SLACK`): its plan slows back
    as BlueSky slows the aircraft."""
    v = float(f.gs[i]) if speed is None else float(speed)
    decay = None
    envelope = f.v_lo[i] < f.v_hi[i]
    if method in ENVELOPE_METHODS and envelope:  # flown to a capped speed
        lo, hi = float(f.v_lo[i]), float(f.v_hi[i])
    elif recover and envelope and v > float(f.v_hi[i]) and recovers_speed(method):
        lo, hi = float(f.v_lo[i]), float(f.v_hi[i])  # slowed back to it at axmax
        decay = float(f.ax_max[i]) * (1.0 - RECOVERY_SLACK)
    else:  # widened to hold the current speed: a plan starts at it
        lo = min(float(f.v_lo[i]), 0.999 * v)
        hi = max(float(f.v_hi[i]), 1.001 * v, lo * 1.001 + 1e-6)
    omega = f.turn_rate(i)
    a_turn = G0 * math.tan(float(f.bank[i]))
    longitudinal = method in SPEED_ONLY_METHODS or (
        accel == "axmax" and method in POINT_MASS_METHODS
    )
    ax = float(f.ax_max[i])
    split = accel == "split" and ax < a_turn
    a_max = ax if longitudinal and not split else a_turn
    return Limits(
        v_min=max(lo, 0.0),
        v_max=hi,
        a_max=a_max,
        turn_rate_max=omega,
        reaction_time=0.0,
        margin=max(margin, 0.0),
        a_long_max=ax if split else None,
        overspeed_decay=decay,
    )


def predict(
    f: Fleet, idx: Sequence[int], plane: LocalPlane, prediction: str = "state"
) -> list[Aircraft | Trajectory]:
    """Aircraft ``idx`` predicted in ``plane`` from ``f.t`` (radius 1 m placeholders for the
    straight ones): ``"state"`` gives straight :class:`~ptcot_opt.Aircraft`, ``"target"`` the
    :func:`~ptcot_opt.peers.prediction.target_trajectory` of each (an Aircraft when it is not
    manoeuvring)."""
    if prediction not in PREDICTIONS:
        raise ScenarioError(f"prediction: expected one of {PREDICTIONS}, got {prediction!r}")
    ii = np.asarray(list(idx), dtype=np.int64)
    if ii.size == 0:
        return []
    pos = plane.xy(f.lat[ii], f.lon[ii])
    vel = plane.velocity(f.lat[ii], f.lon[ii], f.v_east[ii], f.v_north[ii])
    out: list[Aircraft | Trajectory] = []
    for k, j in enumerate(ii.tolist()):
        turn = (float(f.sel_trk[j]) - float(f.trk[j]) + 180.0) % 360.0 - 180.0
        dv = float(f.sel_tas[j]) - float(f.gs[j])
        still = abs(turn) < 1e-3 and abs(dv) < 1e-3
        if prediction == "state" or still:
            out.append(Aircraft(tuple(pos[k]), tuple(vel[k]), 1.0, name=f.ids[j]))
        else:
            out.append(
                target_trajectory(
                    pos[k],
                    vel[k],
                    turn,
                    float(f.sel_tas[j]),
                    f.turn_rate(j),
                    float(f.ax_max[j]),
                    name=f.ids[j],
                )
            )
    return out


def own_situation(
    f: Fleet,
    i: int,
    intruders: Sequence[int],
    plane: LocalPlane,
    limits: Limits,
    *,
    horizon: float | None = None,
    prediction: str = "state",
    own_state: tuple[Any, Any] | None = None,
    intents: Mapping[int, Trajectory] | None = None,
    shares: Mapping[int, float] | None = None,
) -> Situation:
    """Own ``i`` and ``intruders`` in ``plane`` at time 0 = ``f.t``: the own aircraft at its
    current state (or ``own_state``, a plane position and velocity), the intruders as
    :func:`predict` says (``"state"``: straight at their current ground velocity, BlueSky's
    state-based prediction), except those with an entry in ``intents`` (a trajectory in
    ``plane`` from ``f.t``: the plan that aircraft flies). An intruder ``j`` with an entry in
    ``shares`` gets the radius that makes the pair's separation ``shares[j]`` (in (0, 1]) of
    BlueSky's, at least :data:`MIN_SHARE_RADIUS` of it (the plugin's ``share`` step). One
    straight intruder gives an :class:`~ptcot_opt.Encounter` (the pairwise case every
    method plans)."""
    r_own = 0.5 * float(f.rpz[i])
    if own_state is None:
        p_own = plane.xy(f.lat[i], f.lon[i])[0]
        v_own = plane.velocity(f.lat[i], f.lon[i], f.v_east[i], f.v_north[i])[0]
    else:
        p_own, v_own = (np.asarray(x, dtype=float) for x in own_state)
    own = Aircraft(tuple(p_own), tuple(v_own), r_own, name=f.ids[i])
    intr: list[Aircraft | Traffic] = []
    intents = intents or {}
    for j, pred in zip(intruders, predict(f, intruders, plane, prediction), strict=True):
        sep = max(float(f.rpz[i]), float(f.rpz[j]))
        r = sep - r_own
        if shares and j in shares:
            share = float(shares[j])
            if not (math.isfinite(share) and 0.0 < share <= 1.0):
                raise ScenarioError(f"shares: expected a value in (0, 1], got {share!r}")
            r = max(share * sep - r_own, MIN_SHARE_RADIUS * sep)
        if j in intents:
            intr.append(Traffic(intents[j], r, name=f.ids[j]))
        elif isinstance(pred, Aircraft):
            intr.append(pred.replace(radius=r))
        else:
            intr.append(Traffic(pred, r, name=f.ids[j]))
    H = float(f.dtlook[i]) if horizon is None else float(horizon)
    name = f"{f.ids[i]}@{f.t:g}s"
    if len(intr) == 1 and isinstance(intr[0], Aircraft):  # the pairwise case every method plans
        return Encounter(own, intr[0], H, limits, name=name)
    return Situation(own, intr, horizon=H, limits=limits, name=name)
