"""BlueSky's Modified Voltage Potential (MVP) resolution as a one-shot baseline planner.

BlueSky (TU Delft's open air-traffic simulator, ``pip install 'ptcot-opt[peers]'``) resolves a
conflict with MVP (Hoekstra 2002; Eby's voltage potential): the velocity change that pushes
the predicted closest point of approach (CPA) out of the protected zone, along the miss-distance
vector,

.. math::

    Δ\\mathbf v = \\frac{R_{pz}/\\cos(\\arcsin(R_{pz}/d) - \\arcsin(d_{cpa}/d)) - d_{cpa}}
                       {t_{cpa}\\, d_{cpa}}\\, \\mathbf d_{cpa}

(``d`` the current distance; ``R_pz`` times the resolution factor ``resofach``, BlueSky's
``asas_marh`` = 1.01), subtracted from the own velocity, then limited to a heading and/or speed
change and capped to the speed envelope. Inside BlueSky this runs at every ASAS step; here it
is **one shot**: BlueSky's own code computes the new velocity once, at ``t0 =
limits.reaction_time``, from the state-based (constant-velocity) prediction, and the own
aircraft flies straight on the new velocity to the horizon. That plan is then certified by the
exact PTCOT test like every other plan (an accelerating intruder, or the time spent reaching
the new velocity, can make the state-based resolution fall short: the plan is then
``uncertified``). The intruder does not manoeuvre (non-cooperative), so the own aircraft takes
the whole ``Δv``, as BlueSky does for each aircraft of a pair.

Several intruders (a :class:`~ptcot_opt.situation.Situation`): MVP's native multi-aircraft
form. BlueSky's detection runs on the whole traffic picture (own aircraft and every intruder,
:class:`~ptcot_opt.hazards.Traffic` ones at their state at ``t0``) and ``resolve`` **sums** the
own aircraft's ``Δv`` over every pair it has in conflict; the record lists those pairs. Being
one shot, it does not re-resolve a conflict its new velocity induces with another intruder:
the certificate then says so (``uncertified``). **Zones are ignored**: MVP has no model of
them (the message says so), and the plan is certified against them like any other.

What is BlueSky's and what is ours
----------------------------------
* BlueSky's :class:`bluesky.traffic.asas.statebased.StateBased` ``detect`` gives the conflict
  geometry (``qdr``, ``dist``, ``tcpa``, ``tLOS``) and BlueSky's
  :class:`bluesky.traffic.asas.mvp.MVP` ``resolve`` (which calls its ``MVP`` method) the new
  track and ground speed, unchanged. We hand them light stand-ins for BlueSky's traffic and
  conflict objects instead of starting its simulator.
* BlueSky works in lat/lon. As in the detection benchmark (:mod:`ptcot_opt.comparison.
  detect_bench`) its ``geo.kwikqdrdist_matrix`` is swapped, for the call, for a flat-plane one
  (bearing and distance from x/y metres), so no spherical step touches our plane.
* BlueSky's protected zone of a pair is the larger of the two radii; ours is the sum, so each
  intruder carries ``rpz = rU + rT + margin`` of its pair and the own aircraft the smallest of
  them (with one intruder both carry the same). Vertical resolution is off (the encounter is
  horizontal).
* The new velocity is reached in one of three ways. ``realise="instant"`` (the default):
  BlueSky's velocity change "at the current time", like the thesis's instantaneous dog-leg
  turns; the certificate lists the bounds this exceeds. ``realise="accelerate"``: a constant
  acceleration of magnitude ``a_max``, a straight line in velocity space, the shortest time
  at that bound. ``realise="turn"``: as BlueSky's own kinematics fly the new track and speed
  (:func:`~ptcot_opt.kinematics.target_trajectory`): a turn the shorter way at
  ``turn_rate_max`` (its lateral acceleration ``turn_rate_max · V``, at most ``a_max``) and,
  at the same time, the speed change at the along-track bound (``a_long_max``, else
  ``a_max``), then straight. That is the plan BlueSky flies when it is commanded MVP's
  velocity, so the ptcot plugin flies MVP this way (a 56° turn at an airliner's 1°/s takes
  56 s, over which an instant plan is up to kilometres from the aircraft). The turn and the
  speed change together may exceed ``a_max`` (as BlueSky's do), and the turn's constant-
  acceleration pieces exceed the along-track bound at their ends by up to ``sin(ωh/2)`` of
  the lateral acceleration (a piece of ``h`` <= 2 s: 2% of an airliner's); the certificate
  lists what is exceeded. The one-shot MVP does not compensate for the time either way takes,
  so these plans often fall short of the zone: the certificate says so (``uncertified``).

Options
-------
``mode``: ``"both"`` (heading and speed, BlueSky's default), ``"hdg"`` or ``"spd"`` (BlueSky's
``RMETHH``). ``resofach``: the resolution factor (1.01). ``realise``: ``"instant"``,
``"accelerate"`` or ``"turn"``. ``lookahead``: BlueSky's look-ahead time (s), default the rest
of the horizon. ``inflate`` (0, BlueSky's one shot): when the flown plan loses separation
(exactly checked), MVP again with ``resofach`` times :data:`INFLATE_STEP` (1.25), up to
``inflate`` times, and keep the first plan that certifies (else the last, ``uncertified``).
This is ours, not BlueSky's: inside BlueSky MVP runs at every ASAS step and so keeps adding
to a resolution that falls short while the aircraft turns; a one-shot plan can only allow
for its turn's time up front (``inflate=4``: up to 1.01 x 1.25⁴ = 2.47); the manoeuvre
records the factor used. The BlueSky plugin uses ``inflate=4`` (its ``inflate`` setting;
``benchmarks/RESULTS.md``).
"""

from __future__ import annotations

import contextlib
import io
import math
import threading
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np

from ..certify import verify
from ..exceptions import BackendNotFound
from ..geometry import wrap_deg
from ..kinematics import Trajectory, target_trajectory
from ..planning import (
    Limits,
    Manoeuvre,
    Option,
    Options,
    Plan,
    SolveStats,
    Status,
)
from ..situation import Situation

__all__ = ["MVP", "MVPPair", "MVPResolution", "bluesky_mvp_velocity"]

_LOCK = threading.Lock()  # the flat-plane swap of geo.kwikqdrdist_matrix is process-wide
_MODES = ("both", "hdg", "spd")
_REALISE = ("accelerate", "instant", "turn")
#: The factor by which ``inflate`` raises ``resofach`` at each step, and its most steps.
INFLATE_STEP = 1.25
MAX_INFLATE = 10


@dataclass(frozen=True, slots=True)
class MVPResolution(Manoeuvre):
    """BlueSky MVP's one-shot resolution (SI; tracks in compass degrees, heading CCW from +x).

    ``t0`` is when the velocity change starts and ``t1`` when the new velocity is reached
    (``t1 == t0`` for ``realise="instant"``; for ``"turn"`` the end of the turn or of the
    speed change, whichever is later). ``velocity`` is the new velocity (m/s),
    ``dv`` the change, ``heading_change_deg`` its signed heading change (CCW > 0) and
    ``speed_change`` the speed change. ``tcpa``, ``tlos``, ``dcpa`` are BlueSky's state-based
    prediction at ``t0`` (s, s, m) for the pair that loses separation first, and ``pairs``
    every pair in conflict (:class:`MVPPair`), over which MVP sums; ``capped`` says whether
    BlueSky capped the speed; ``resofach`` is the resolution factor used (the option's, or
    the ``inflate`` step that certified). ``zones_ignored`` counts the situation's zones,
    which MVP does not see (the plan is certified against them all the same).
    """

    kind: str = "mvp"
    t0: float = 0.0
    t1: float = 0.0
    velocity: tuple[float, float] = (0.0, 0.0)
    dv: tuple[float, float] = (0.0, 0.0)
    heading_change_deg: float = 0.0
    speed_change: float = 0.0
    track_deg: float = 0.0
    ground_speed: float = 0.0
    tcpa: float = math.nan
    tlos: float = math.nan
    dcpa: float = math.nan
    capped: bool = False
    mode: str = "both"
    realise: str = "instant"
    resofach: float = 1.01
    pairs: tuple[MVPPair, ...] = ()
    zones_ignored: int = 0


@dataclass(frozen=True, slots=True)
class MVPPair:
    """One own-intruder pair that BlueSky's state-based detection has in conflict at ``t0``:
    the intruder's ``name`` and ``index``, and BlueSky's ``tcpa``, ``tlos`` (s) and ``dcpa``
    (m). MVP sums its resolution over every such pair."""

    name: str
    index: int
    tcpa: float
    tlos: float
    dcpa: float

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "index": self.index,
            "tcpa": self.tcpa,
            "tlos": self.tlos,
            "dcpa": self.dcpa,
        }


def _bluesky() -> tuple[Any, Any, Any]:
    """BlueSky's StateBased, MVP and nm, imported quietly; BackendNotFound if absent."""
    with contextlib.redirect_stdout(io.StringIO()):
        return _bluesky_loud()


class _QuietThread:
    """``sys.stdout`` while BlueSky loads in a thread: that thread's prints (BlueSky reports
    its plugins as it loads) are dropped, every other thread's pass through."""

    def __init__(self, real: Any, quiet: threading.Thread) -> None:
        self.real, self.quiet = real, quiet

    def write(self, text: str) -> int:
        if threading.current_thread() is self.quiet:
            return len(text)
        return int(self.real.write(text))

    def flush(self) -> None:
        self.real.flush()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.real, name)


_LOADER: list[threading.Thread] = []
_LOAD_ERRORS: list[BaseException] = []
_LOAD_LOCK = threading.Lock()


def _bluesky_within(timeout: float) -> bool:
    """Load BlueSky (:func:`_bluesky`) in a thread, waiting at most ``timeout`` s: whether it
    is loaded. Its first import takes about 1.3 s; a call whose time limit is shorter returns
    at its limit and the load goes on, for the next call. A failed load raises
    :class:`BackendNotFound` as :func:`_bluesky` does."""
    with _LOAD_LOCK:
        if not _LOADER:

            def load() -> None:
                try:
                    import sys

                    sys.stdout = _QuietThread(sys.stdout, threading.current_thread())
                    try:
                        _bluesky_loud()
                    finally:
                        if isinstance(sys.stdout, _QuietThread):
                            sys.stdout = sys.stdout.real
                except BaseException as exc:  # reported to the caller
                    _LOAD_ERRORS.append(exc)

            thread = threading.Thread(target=load, name="ptcot-bluesky-load", daemon=True)
            _LOADER.append(thread)
            thread.start()
        thread = _LOADER[0]
    thread.join(max(timeout, 0.0))
    if thread.is_alive():
        return False
    if _LOAD_ERRORS:
        raise _LOAD_ERRORS[0]
    return True


def _bluesky_loud() -> tuple[Any, Any, Any]:
    """:func:`_bluesky` without its own redirection (the loader thread filters its prints)."""
    try:
        from bluesky.tools.aero import nm
        from bluesky.traffic.asas import statebased
        from bluesky.traffic.asas.mvp import MVP as BlueSkyMVP
    except Exception as exc:  # ImportError, or BlueSky failing to initialise
        raise BackendNotFound(
            f"mvp: BlueSky is not available ({type(exc).__name__}: {exc}); "
            "pip install 'ptcot-opt[peers]'"
        ) from None
    return statebased, BlueSkyMVP, nm


def _traffic(pos: np.ndarray, vel: np.ndarray, v_lo: float, v_hi: float) -> SimpleNamespace:
    """A stand-in for BlueSky's Traffic (the own aircraft first, then each intruder): "lat"
    carries y (m), "lon" x (m)."""
    n = pos.shape[0]
    gs = np.hypot(vel[:, 0], vel[:, 1])
    zeros = np.zeros(n)
    return SimpleNamespace(
        ntraf=n,
        id=["own"] + [f"T{i}" for i in range(n - 1)],
        lat=pos[:, 1].copy(),
        lon=pos[:, 0].copy(),
        alt=zeros.copy(),
        vs=zeros.copy(),
        gs=gs,
        trk=np.degrees(np.arctan2(vel[:, 0], vel[:, 1])) % 360.0,
        gseast=vel[:, 0].copy(),
        gsnorth=vel[:, 1].copy(),
        selalt=zeros.copy(),
        perf=SimpleNamespace(
            vmin=np.full(n, v_lo), vmax=np.full(n, v_hi), vsmin=zeros.copy(), vsmax=zeros.copy()
        ),
        ap=SimpleNamespace(vs=zeros.copy()),
    )


def bluesky_mvp_velocity(
    own_pos: Any,
    own_vel: Any,
    intr_pos: Any,
    intr_vel: Any,
    rpz: Any,
    lookahead: float,
    v_bounds: tuple[float, float],
    *,
    mode: str = "both",
    resofach: float = 1.01,
) -> dict[str, Any] | None:
    """BlueSky's MVP new velocity for the own aircraft on the flat plane, or None.

    ``intr_pos``/``intr_vel`` are one intruder's position and velocity (shape (2,)) or
    several (shape (k, 2)), and ``rpz`` the protected radius of each own-intruder pair
    (one number for all, or k numbers). BlueSky's state-based detection runs on the whole
    traffic picture (every pair) and its MVP ``resolve`` sums the own aircraft's resolution
    over every pair in conflict, as inside BlueSky.

    None means that BlueSky's state-based detection sees no conflict of the own aircraft
    within ``lookahead``. Otherwise returns ``velocity`` (m/s, x east / y north),
    ``track_deg``, ``ground_speed``, ``capped``, ``pairs`` (one dict per intruder in conflict:
    ``index``, ``tcpa``, ``tlos``, ``dcpa``, ``qdr``, ``dist``) and BlueSky's ``tcpa``,
    ``tlos``, ``dcpa``, ``qdr``, ``dist`` of the pair that loses separation first.
    """
    statebased, BlueSkyMVP, nm = _bluesky()
    ip = np.atleast_2d(np.asarray(intr_pos, dtype=float))
    iv = np.atleast_2d(np.asarray(intr_vel, dtype=float))
    k = ip.shape[0]
    pos = np.vstack([np.asarray(own_pos, dtype=float)[None], ip])
    vel = np.vstack([np.asarray(own_vel, dtype=float)[None], iv])
    n = k + 1
    traf = _traffic(pos, vel, *v_bounds)
    r_pair = np.broadcast_to(np.asarray(rpz, dtype=float), (k,))
    # BlueSky's pair radius is the larger of the two aircraft's: each intruder carries its
    # pair's radius and the own aircraft the smallest, so every own pair gets its own (with one
    # intruder both carry it, as before)
    rpz_arr = np.concatenate([[r_pair.min()], r_pair])
    hpz_arr = np.full(n, 1e9)  # vertical always overlapping: a horizontal problem
    look = np.full(n, float(lookahead))

    def flat_qdrdist(lata: Any, lona: Any, latb: Any, lonb: Any) -> tuple[Any, Any]:
        dy = np.asarray(latb - lata.T)
        dx = np.asarray(lonb - lona.T)
        return np.degrees(np.arctan2(dx, dy)) % 360.0, np.hypot(dx, dy) / nm

    detector = statebased.StateBased.__new__(statebased.StateBased)  # detect() is pure
    with _LOCK, warnings.catch_warnings():
        # BlueSky builds np.matrix objects, which numpy flags as pending deprecation
        warnings.simplefilter("ignore", PendingDeprecationWarning)
        saved = statebased.geo.kwikqdrdist_matrix
        statebased.geo.kwikqdrdist_matrix = flat_qdrdist
        try:
            confpairs, _, _, _, qdr, dist, dcpa, tcpa, tlos = detector.detect(
                traf, traf, rpz_arr, hpz_arr, look
            )
        finally:
            statebased.geo.kwikqdrdist_matrix = saved
    own_pairs = [j for j, (a, _) in enumerate(confpairs) if a == "own"]
    if not own_pairs:
        return None
    conf = SimpleNamespace(
        confpairs=list(confpairs),
        qdr=list(qdr),
        dist=list(dist),
        tcpa=list(tcpa),
        tLOS=list(tlos),
        rpz=rpz_arr,
        hpz=hpz_arr,
        dtlookahead=look,
    )
    resolver = BlueSkyMVP.__new__(BlueSkyMVP)  # no simulator: set what resolve() reads
    resolver.swprio = False
    resolver.priocode = ""
    resolver.resofach = float(resofach)
    resolver.resofacv = 1.0
    resolver.noresoac = np.zeros(n, dtype=bool)
    resolver.resooffac = np.zeros(n, dtype=bool)
    resolver.swresohoriz = True
    resolver.swresovert = False
    resolver.swresospd = mode in ("both", "spd")
    resolver.swresohdg = mode in ("both", "hdg")
    # its vertical branch divides by the time to a vertical loss of separation, which is 0 or
    # inf here; the horizontal answer does not use it
    with contextlib.redirect_stdout(io.StringIO()), np.errstate(all="ignore"):
        newtrack, newgs, _, _ = resolver.resolve(conf, traf, traf)
    trk = float(np.asarray(newtrack)[0])
    gs = float(np.asarray(newgs)[0])
    rad = math.radians(trk)
    lo, hi = v_bounds
    pairs = [
        {
            "index": int(confpairs[j][1][1:]),
            "tcpa": float(tcpa[j]),
            "tlos": float(tlos[j]),
            "dcpa": float(dcpa[j]),
            "qdr": float(qdr[j]),
            "dist": float(dist[j]),  # BlueSky's detect returns metres
        }
        for j in own_pairs
    ]
    pairs.sort(key=lambda q: q["index"])
    first = min(pairs, key=lambda q: (q["tlos"], q["index"]))
    return {
        "velocity": (gs * math.sin(rad), gs * math.cos(rad)),
        "track_deg": trk,
        "ground_speed": gs,
        "capped": mode != "hdg" and (gs <= lo * (1 + 1e-12) or gs >= hi * (1 - 1e-12)),
        "pairs": pairs,
        **{key: first[key] for key in ("tcpa", "tlos", "dcpa", "qdr", "dist")},
    }


class MVP:
    """BlueSky's MVP as a one-shot planner (registered as ``"mvp"``; see the module doc)."""

    name = "mvp"
    options = Options(
        mode=Option(
            "both", "choice", choices=_MODES, doc="heading and speed, or one only (RMETHH)"
        ),
        resofach=Option(
            1.01, "float", lo=0.0, lo_open=True, doc="resolution factor on the zone (asas_marh)"
        ),
        realise=Option(
            "instant",
            "choice",
            choices=_REALISE,
            doc="jump to the new velocity, reach it at a_max, or turn to it as BlueSky flies",
        ),
        lookahead=Option(
            None,
            "float",
            lo=0.0,
            lo_open=True,
            optional=True,
            doc="BlueSky's look-ahead (s); None: the rest of the horizon",
        ),
        inflate=Option(
            0,
            "int",
            lo=0,
            hi=MAX_INFLATE,
            doc="when the flown plan loses separation, MVP again with resofach x 1.25, "
            "up to this many times",
        ),
    )

    multi_hazard = True

    def plan(
        self,
        encounter: Situation,
        limits: Limits,
        *,
        mode: str,
        resofach: float,
        realise: str,
        lookahead: float | None,
        inflate: int,
        time_limit: float,
    ) -> Plan:
        t_call = time.perf_counter()
        H = encounter.horizon
        t0 = float(limits.reaction_time)
        lookahead = H - t0 if lookahead is None else lookahead
        nominal = encounter.nominal()
        if t0 >= H:
            return Plan.unplanned(
                Status.INFEASIBLE,
                f"proof: reaction time {t0:g} s leaves no time before the horizon {H:g} s, "
                "within which the nominal flight conflicts",
                nominal,
                reason="no time",
                method=self.name,
            )
        zones = len(encounter.zones)
        ignored = (
            f"; MVP ignores the {zones} zone{'s' if zones != 1 else ''} (it has no zone "
            "model): the plan is certified against them anyway"
            if zones
            else ""
        )
        if not encounter.intruders:
            msg = "BlueSky's MVP resolves conflicts with traffic only" + ignored
            return Plan.unplanned(Status.NOT_FOUND, msg, nominal, method=self.name)
        if not _bluesky_within(time_limit - (time.perf_counter() - t_call)):
            msg = (
                f"time limit of {time_limit:g} s reached (time_limit option) while loading "
                "BlueSky (the load goes on in the background; a later call uses it)"
            )
            return Plan.unplanned(
                Status.NOT_FOUND, msg, nominal, reason="time limit",
                stats=SolveStats(backend="bluesky", raw_status="time limit",
                                 extra={"cut_by": "clock"}),
                method=self.name,
            )  # fmt: skip
        start = time.perf_counter()
        own_p, own_v = encounter.own.state_at(t0)
        k = len(encounter.intruders)
        tracks = [encounter.intruder_trajectory(i) for i in range(k)]
        int_p = np.array([tr.position(t0) for tr in tracks])
        int_v = np.array([tr.velocity(t0) for tr in tracks])
        v_lo, v_hi = limits.speed_bounds(encounter.v_nom)
        rpz = np.array([encounter.separation_to(i) + limits.margin for i in range(k)])
        # the least factor of the ladder resofach * INFLATE_STEP**k, k <= inflate, whose
        # flown plan certifies (a larger zone only adds conflicts, so MVP answers each step)
        factor, cert, tried = resofach, None, 0
        res = bluesky_mvp_velocity(
            own_p, own_v, int_p, int_v, rpz, lookahead, (v_lo, v_hi), mode=mode,
            resofach=factor,
        )  # fmt: skip
        while res is not None:
            traj, t1 = self._flight(encounter, limits, t0, own_v, res, realise)
            if not inflate:
                break
            cert = verify(traj, encounter, limits)
            if cert.ok or tried == inflate or time.perf_counter() - start > time_limit:
                break
            bigger = bluesky_mvp_velocity(
                own_p, own_v, int_p, int_v, rpz, lookahead, (v_lo, v_hi), mode=mode,
                resofach=factor * INFLATE_STEP,
            )  # fmt: skip
            if bigger is None:
                break
            res, factor, tried = bigger, factor * INFLATE_STEP, tried + 1
        solve = time.perf_counter() - start
        stats = SolveStats(
            solve_time=solve, iterations=tried + 1, backend="bluesky", raw_status="resolved"
        )
        if res is None:
            msg = (
                "BlueSky's state-based detection sees no conflict at t0 (the conflict comes "
                "from an intruder's acceleration or turn, lies beyond the look-ahead, or is "
                "with a zone): MVP does nothing" + ignored
            )
            return Plan.unplanned(
                Status.NOT_FOUND,
                msg,
                nominal,
                reason="BlueSky sees no conflict",
                stats=SolveStats(solve_time=solve, backend="bluesky", raw_status="no-conflict"),
                method=self.name,
            )
        v_new = np.array(res["velocity"])
        dv = v_new - own_v
        h_old = math.degrees(math.atan2(own_v[1], own_v[0]))
        h_new = math.degrees(math.atan2(v_new[1], v_new[0]))
        man = MVPResolution(
            t0=t0,
            t1=t1,
            velocity=(float(v_new[0]), float(v_new[1])),
            dv=(float(dv[0]), float(dv[1])),
            heading_change_deg=wrap_deg(h_new - h_old),
            speed_change=float(np.hypot(*v_new) - np.hypot(*own_v)),
            track_deg=res["track_deg"],
            ground_speed=res["ground_speed"],
            tcpa=res["tcpa"],
            tlos=res["tlos"],
            dcpa=res["dcpa"],
            capped=res["capped"],
            mode=mode,
            realise=realise,
            resofach=factor,
            pairs=tuple(
                MVPPair(
                    encounter.hazard_names[q["index"]], q["index"], q["tcpa"], q["tlos"], q["dcpa"]
                )
                for q in res["pairs"]
            ),
            zones_ignored=zones,
        )
        summed = (
            f", summed over {len(man.pairs)} conflict pairs "
            f"({', '.join(q.name for q in man.pairs)})"
            if len(man.pairs) > 1
            else ""
        )
        inflated = f", resofach raised to {factor:.4g}" if tried else ""
        return Plan(
            Status.FEASIBLE,
            f"BlueSky MVP at t={t0:g} s: heading {man.heading_change_deg:+.1f}°, speed "
            f"{man.speed_change:+.1f} m/s (state-based tcpa {man.tcpa:.1f} s, dcpa "
            f"{man.dcpa:.0f} m{summed}{inflated}){ignored}",
            traj,
            man,
            cert,
            stats=stats,
            method=self.name,
        )

    @staticmethod
    def _flight(
        encounter: Situation,
        limits: Limits,
        t0: float,
        own_v: np.ndarray,
        res: Mapping[str, Any],
        realise: str,
    ) -> tuple[Trajectory, float]:
        """The own flight to MVP's new velocity ``res["velocity"]`` from ``t0``
        (``realise``), and the time it is reached."""
        v_new = np.array(res["velocity"])
        dv = v_new - own_v
        a_own = np.array(encounter.own.acceleration)
        if realise == "instant" or float(np.hypot(*dv)) == 0.0:
            segs_t = [0.0, t0, math.inf] if t0 > 0.0 else [0.0, math.inf]
            acc = [a_own, np.zeros(2)] if t0 > 0.0 else [np.zeros(2)]
            return _piecewise(encounter, segs_t, acc, {t0: v_new}), t0
        if realise == "turn":
            t1, traj = _turned(encounter, limits, t0, own_v, v_new, a_own)
            return traj, t1
        dur = float(np.hypot(*dv)) / limits.a_max
        t1 = t0 + dur
        a_turn = dv / dur
        if t0 > 0.0:
            return _piecewise(encounter, [0.0, t0, t1, math.inf], [a_own, a_turn, np.zeros(2)]), t1
        return _piecewise(encounter, [0.0, t1, math.inf], [a_turn, np.zeros(2)]), t1


def _turned(
    encounter: Situation,
    limits: Limits,
    t0: float,
    own_v: np.ndarray,
    v_new: np.ndarray,
    a_own: np.ndarray,
) -> tuple[float, Trajectory]:
    """``realise="turn"``: the own flight to ``t0``, then the turn to ``v_new``'s direction at
    ``turn_rate_max`` (lateral acceleration at most ``a_max``) and the speed change at the
    along-track bound, at once, as BlueSky flies them; the time the new velocity is reached
    and the trajectory."""
    V = float(np.hypot(*own_v))
    rate = math.inf if limits.turn_rate_max is None else float(limits.turn_rate_max)
    if V > 0.0:
        rate = min(rate, limits.a_max / V)
    # compass sense (> 0 clockwise) for target_trajectory; plane headings are CCW
    turn = -wrap_deg(math.degrees(math.atan2(v_new[1], v_new[0]) - math.atan2(own_v[1], own_v[0])))
    steer = target_trajectory(
        np.zeros(2), own_v, turn, float(np.hypot(*v_new)), rate, limits.a_along
    )
    times = [float(x) for x in t0 + steer.t]
    acc = list(steer.a)
    if t0 > 0.0:
        times, acc = [0.0, *times], [a_own, *acc]
    t_end = float(t0 + steer.t[-1])
    return (t0 if math.isinf(t_end) else t_end), _piecewise(encounter, times, acc)


def _piecewise(
    encounter: Situation,
    t: list[float],
    acc: list[np.ndarray],
    jumps: Mapping[float, np.ndarray] | None = None,
) -> Trajectory:
    """Integrate the own aircraft's flight: accelerations ``acc[k]`` on ``[t[k], t[k+1]]``,
    with the velocity set to ``jumps[t[k]]`` at the start of a piece when given."""
    p = np.array(encounter.own.position, dtype=float)
    v = np.array(encounter.own.velocity, dtype=float)
    P, V, A = [], [], []
    for k, a in enumerate(acc):
        if jumps and t[k] in jumps and t[k] == max(jumps):
            v = np.array(jumps[t[k]], dtype=float)
        P.append(p.copy())
        V.append(v.copy())
        A.append(np.asarray(a, dtype=float))
        if math.isfinite(t[k + 1]):
            dt = t[k + 1] - t[k]
            p = p + v * dt + 0.5 * np.asarray(a) * dt * dt
            v = v + np.asarray(a) * dt
    return Trajectory(t=np.array(t), p=np.array(P), v=np.array(V), a=np.array(A), name="mvp")
