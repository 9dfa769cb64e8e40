"""The plugin's bookkeeping: which aircraft fly which plan, when a plan is kept or replaced,
and the track and speed BlueSky receives (no BlueSky import: tested on synthetic fleets).

At every ASAS update, for each aircraft that may resolve (not RESOOFF), :meth:`Resolver.step`:

1. **checks its plan**, if it has one, in the plan's own plane (the plane of the time it was
   made): the plan is **to be replaced** when the aircraft has **strayed** from it (its
   position is farther than ``stray`` metres from the plan's position now) and the plan moved
   to where the aircraft is (``anchor``, default) comes within the margin of an aircraft
   within reach (otherwise the moved plan is kept: event ``anchor``), or when the
   **conflict set changed**: the rest of the plan, checked exactly against every aircraft
   within reach at its current state-based prediction, loses separation (clearance < 0,
   without the margin; the plan was made with the margin, which is the hysteresis). Otherwise
   the plan is **kept**.
2. **plans** when it has no plan and BlueSky flags it in conflict, or when its plan is to be
   replaced: :func:`ptcot_opt.avoid` with the chosen method and options on
   :func:`~ptcot_opt.peers.fleet.own_situation` (a replacing plan starts from the one it
   replaces: ``warm``); when it gives no safe plan, each ``fallback`` method tries in turn,
   and then the **share step** (``share``): the aircraft and the flagged aircraft that have
   no plan yet plan in turn, each for the whole separation against the plans made before it
   and for a share of it towards the others; a closing check certifies the plans together,
   exactly, at the whole separation, and only those that pass are flown.
   Only a safe plan (a safe status and an ``ok`` certificate; ``no-conflict`` holds the
   current velocity) is flown. Any other status is logged and changes nothing: an aircraft
   without a plan keeps BlueSky's autopilot command, and one whose plan is to be replaced
   keeps flying that plan (marked **stale**: no longer
   certified against the current picture, but a manoeuvre already under way, where the
   autopilot would turn back into the conflict; the closed loop's rule too). The aircraft
   tries again ``retry`` seconds later, or at once if BlueSky flags an aircraft it did not
   flag then.
3. **commands** the plan's velocity at ``t + lead`` (``lead`` defaults to half the ASAS
   interval, the middle of the interval the command holds for), as BlueSky's compass track
   and ground speed at the aircraft's current position.

Plans are dropped when BlueSky's resume-navigation releases the aircraft (:meth:`release`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..certify import Certificate, hazard_clearances, verify
from ..exceptions import FormulationError
from ..kinematics import Trajectory, heading_to_track
from ..planners.mvp import MAX_INFLATE
from ..planning import Limits, Plan, Status, get_planner
from ..planning import parse_value as parse_text_value
from ..sim.replan import (
    DEFAULT_FALLBACK,
    DEFAULT_SHARE,
    Outcome,
    Policy,
    Replanner,
    Retry,
    cpu_seconds,
    parse_fallback,
    planning_margin,
    share_step,
)
from ..situation import Situation
from .fleet import (
    ACCELS,
    ENVELOPE_METHODS,
    PREDICTIONS,
    Fleet,
    intruders_within_reach,
    own_limits,
    own_situation,
)
from .geo import LocalPlane, bluesky_distance, map_trajectory

__all__ = [
    "DEFAULT_ACCEL",
    "DEFAULT_FALLBACK",
    "DEFAULT_SHARE",
    "HORIZON_FACTOR",
    "SETTING_KEYS",
    "ActivePlan",
    "Command",
    "Event",
    "Resolver",
    "Settings",
    "cpu_seconds",
    "flyable_options",
    "parse_value",
    "speed_lead",
]


#: The planning horizon by default, in look-aheads (:attr:`Settings.horizon`).
HORIZON_FACTOR = 1.5

#: The plugin's settings (``PTCOT SET key=value``) and the Settings field each sets.
SETTING_KEYS = {
    "margin": "margin_factor",
    "stray": "stray",
    "lead": "lead",
    "retry": "retry",
    "hold": "hold",
    "intent": "intent",
    "horizon": "horizon",
    "prediction": "prediction",
    "accel": "accel",
    "warm": "warm",
    "anchor": "anchor",
    "fallback": "fallback",
    "share": "share",
    "overspeed": "overspeed",
    "inflate": "inflate",
}

#: How a plan starts when its aircraft flies outside BlueSky's speed envelope
#: (:attr:`Settings.overspeed`).
OVERSPEEDS = ("cap", "hold", "recover")

#: The acceleration bounds by method when ``accel`` is not set (:attr:`Settings.accel`): BlueSky's
#: own kinematics for the planners that change speed and heading at once (mvp flies its turn
#: at the bank's rate and its speed change at ``axmax``); ``"turn"`` for the others.
DEFAULT_ACCEL: dict[str, str] = {"nlp-path": "split", "scp-path": "split", "mvp": "split"}

#: mvp's ``inflate`` steps in the plugin (:attr:`Settings.inflate`).
DEFAULT_INFLATE = 4


@dataclass(frozen=True, slots=True)
class Settings:
    """How the plugin resolves (``PTCOT METHOD``, ``PTCOT OPTION``, ``PTCOT SET``).

    method, options : the planner and its options for :func:`ptcot_opt.avoid`.
    margin_factor : the separation factor; None (the default) uses BlueSky's ``RFACH``
        (``resofach``), raised to the method's :func:`~ptcot_opt.planning.default_resofach`
        (1.1 for the local optimisers nlp-heading, nlp-path and scp-path, whose minimal plans
        otherwise lie on the separation, as in the closed loop). The planning margin is
        ``(factor - 1) rpz``.
    stray : metres between the aircraft and its plan that make the plan be replaced; None uses
        the margin (at least 50 m): the plan was certified with it, so a deviation up to it
        keeps the separation against the predictions it was made with. (BlueSky changes
        speed at ``axmax`` only, so a turning plan that also slows down drifts ~20 m/s from
        it: with half the margin nlp-path replanned every ~11 s.)
    lead : seconds ahead of now at which the plan's velocity is commanded; None uses half the
        ASAS interval.
    horizon : the planning horizon (s); None (``auto``): :data:`HORIZON_FACTOR` (1.5) times
        BlueSky's look-ahead. The planners end their plans back on the route, so a plan over
        the look-ahead alone must have passed, by its end, every conflict that BlueSky flags
        within it: in ``SYN SUPER 8`` (262 m/s, 1°/s turns) the head-on neighbour is still on
        the route at 300 s whatever the own aircraft does, and nlp-path finds no plan over
        300 s; over 450 s it certifies plans (``benchmarks/RESULTS.md``). A plan is checked
        (the conflict-set test) over the look-ahead only, as BlueSky detects.
    intent : plan against the plans the other aircraft fly (their intent; :meth:`Resolver.
        _intents`) rather than their prediction.
    hold : seconds a new plan is kept before the conflict-set check may replace it (the stray
        check always runs): in dense traffic every manoeuvre of a neighbour changes the
        others' straight-line predictions, and replanning all of them at every ASAS update
        costs one solve per aircraft per second.
    retry : seconds before an aircraft whose planning failed tries again with the same flagged
        intruders.
    accel : the acceleration bounds: ``"split"`` (BlueSky's kinematics: ``|a| <= g
        tan(bank)``, the lateral acceleration of BlueSky's turns, and the along-track part
        ``<= axmax``, ``Limits.a_long_max``, the rate at which BlueSky flies every speed
        change), ``"turn"`` (nlp-path's and scp-path's ``|a| <= g tan(bank)`` alone: their
        speed changes are then faster than BlueSky flies them, so the aircraft strays from
        the plan) or ``"axmax"`` (their ``|a| <= axmax``: speed changes as flown, turns far
        gentler than BlueSky's bank allows). None (``auto``, the default):
        :data:`DEFAULT_ACCEL`, split for nlp-path, scp-path and mvp (whose ``realise="turn"``
        turns at ``a_max`` and changes speed at ``a_long_max``, :func:`flyable_options`),
        turn for the others (the same bounds for the constant-speed methods). With split
        the first picture of SYN SUPER 8 is hard (most first searches fail), but the plans
        are flown as planned, so few are replaced: nlp-path with the nlp-heading fallback
        had 0 LoS in 450 s, against 4-7 LoS with turn (``benchmarks/RESULTS.md``). The
        speed-only methods change speed at ``axmax`` in every mode.
    warm : a plan that replaces one being flown starts from it (its rest, mapped into the new
        plane: ``guess``) and stops there when that local solve certifies (``search="local"``,
        a receding-horizon replan), for the methods that take a guess (nlp-heading, nlp-path,
        scp-path) unless the options set ``guess`` or ``search``; otherwise, or when the local
        solve certifies nothing, the method's full search.
    anchor : an aircraft that strayed from its plan keeps the plan moved to where it is (the
        same velocities from now on, its positions shifted by the stray) when that moved plan
        still clears every aircraft within reach by the planning margin over the look-ahead
        (checked exactly, as the conflict-set test); only otherwise is the plan replaced.
        BlueSky flies a plan's speed changes at its ``axmax``, so its aircraft stray from
        nlp-path's plans every 20-25 s, and each replacement is a search that may fail.
    fallback : the methods tried in order, each with its default options and its own time
        limit, when the method's search gives no safe plan; the first safe plan is flown (its
        method is in the event log). None (``auto``): :data:`DEFAULT_FALLBACK`, nlp-heading
        and then mvp for nlp-path and scp-path. nlp-heading's constant-speed plans are flown by
        BlueSky as planned (turns at the bank's rate): in SYN SUPER 8 it made 3-4 of the 14-17
        plans, at the first picture, where nlp-path's searches failed; without it two aircraft
        never got a plan and the run reached 185 simulated s in 15 min. mvp (one certified
        velocity change, in milliseconds) is the last resort: in the random airspace it made
        the one plan that resolved a three-aircraft cluster where both NLPs failed from every
        start, and that run went from 2 LoS to 0 (``benchmarks/RESULTS.md``). ``none``: no
        fallback.
    prediction : how the other aircraft are predicted when planning and checking a plan:
        ``"state"`` (straight at the current ground velocity, BlueSky's state-based view) or
        ``"target"`` (their turn and speed change towards the values they are steering to,
        :mod:`ptcot_opt.peers.prediction`).
    overspeed : how a plan starts when its aircraft flies outside BlueSky's speed envelope
        (which BlueSky caps every commanded speed to: ``SYN SUPER``'s 262 m/s is above a
        B744's 238 m/s at FL200, and BlueSky slows each aircraft to it at ``axmax`` whatever
        it is told). ``"recover"`` (default): the methods that plan a recovery
        (:func:`~ptcot_opt.peers.fleet.recovers_speed`: nlp-path, nlp-heading) plan within
        the envelope itself from the current speed, slowing back into it just below
        ``axmax`` (``Limits.overspeed_decay``), which is how BlueSky flies the aircraft; the
        other methods hold. ``"hold"``: plan from the current speed, with the envelope widened
        to hold it. BlueSky flies such a plan up to 24 m/s slower in SYN SUPER: every plan of
        its first picture strayed past the 926 m tolerance at 62 s, and a plan that sped back
        up to 262 m/s later made super-8's one loss with ``inflate=4``. ``"cap"``: the methods
        whose plans start from the current velocity plan from the envelope's speed on the
        same track. BlueSky flies that plan, but the aircraft leads it by what it covers
        while it slows; the plan's event gives that lead (:func:`speed_lead`). Measured
        (``benchmarks/RESULTS.md``): with ``inflate=4``, recover flew super-8 in 148 s and
        super-16 in 573 s, both with 0 LoS and strays of at most 903 m and 1014 m. cap flew
        super-8 in 198 s, but super-16 reached only 60 simulated s in 30 min. mvp
        (:data:`~ptcot_opt.peers.fleet.ENVELOPE_METHODS`) always plans from the current speed
        with the envelope itself: its flight models the slowing down.
    share : the share of a pair's separation an aircraft plans for when neither aircraft can
        find a plan alone (the **share step**, :meth:`Resolver._share`; 0, ``none`` or
        ``off``: no share step). When the chain gives aircraft A no safe plan, A and the
        aircraft flagged with it that resolve by ptcot, have no plan and are not yet within
        the separation (B, C, ...) plan in that order: each for the whole separation against
        the plans made before it and for ``share`` of it towards those after it (their zones
        shrunk; every other aircraft at the whole separation). So each pair is planned for
        the whole separation by its later member, against the earlier one's plan. A closing
        check then certifies every plan made against the final plans at the whole
        separation, exactly, dropping any that fails until the rest pass; only those are
        flown. The members plan in one pass per method of the chain, each pass going on from
        the member where the last one failed, so the work is bounded by one failing search
        per method plus one search per member (each with its own time limit), none started
        after the run's wall limit. The default, 1/2, is MVP's split.
        In the random airspace (``benchmarks/RESULTS.md``) a fast-closing pair had lost
        separation because neither aircraft alone could turn away in time (every search
        failed from t = 1 s); the share step certified that group of four at t = 1 s. The
        step needs ``intent`` and a method that plans against trajectories.
    inflate : mvp's ``inflate`` (its options unless they set it), whether mvp is the method
        or a fallback: raise ``resofach`` by 1.25 up to this many times until the plan, as
        BlueSky flies it, certifies (default 4; 0 is BlueSky's one shot). The one-shot MVP
        does not allow for the time its turn takes, so its plan often fails the exact check
        where an inflated one passes. In the random airspace with ``inflate=0`` no method
        found a plan for a group of four, and two of its pairs lost separation (2 LoS
        against MVP's 1); with 4, mvp planned in that group and the run had 0 LoS
        (``benchmarks/RESULTS.md``).
    """

    method: str = "nlp-path"
    options: Mapping[str, Any] = field(default_factory=dict)
    overspeed: str = "recover"
    margin_factor: float | None = None
    stray: float | None = None
    lead: float | None = None
    retry: float = 5.0
    prediction: str = "state"
    hold: float = 5.0
    intent: bool = True
    horizon: float | None = None
    accel: str | None = None
    warm: bool = True
    anchor: bool = True
    fallback: tuple[str, ...] | None = None
    share: float = DEFAULT_SHARE
    inflate: int = DEFAULT_INFLATE

    def updated(self, values: Mapping[str, Any]) -> Settings:
        """These settings with ``values`` (``PTCOT SET`` / ``--set`` keys: margin, stray, lead,
        retry, hold, intent, horizon, prediction, accel, warm, anchor, fallback, share,
        overspeed, inflate; a number, or ``auto``/``rfach``/None for the default of margin,
        stray and lead; overspeed: ``cap``, ``hold`` or ``recover``; inflate: an integer in
        ``[0, MAX_INFLATE]``;
        fallback: method names separated by ``+`` or ``,``, ``none``, or ``auto``; share: a
        number in [0, 1), ``none``/``off`` (0) or ``auto`` (1/2)). Bad values raise
        :class:`~ptcot_opt.exceptions.FormulationError` naming the key."""
        changes: dict[str, Any] = {}
        for key, value in values.items():
            k = str(key).strip().lower()
            if k not in SETTING_KEYS:
                raise FormulationError(
                    f"{key!r} is not a setting; one of {', '.join(SETTING_KEYS)}"
                )
            if k in ("prediction", "accel", "overspeed"):
                text = None if value is None else str(value).strip().lower()
                changes[k] = None if k == "accel" and text in (None, "auto") else text
                continue
            if k == "fallback":
                changes[k] = parse_fallback(value)
                continue
            if k == "share":
                changes[k] = _share_value(value)
                continue
            if k == "inflate":
                changes[k] = _inflate_value(value)
                continue
            if k in ("intent", "warm", "anchor"):
                flag = parse_value(str(value))
                if not isinstance(flag, bool):
                    raise FormulationError(f"{k}: expected true or false, got {value!r}")
                changes[k] = flag
                continue
            text = str(value).strip().lower() if isinstance(value, str) else value
            if k == "horizon" and (text is None or text == "auto"):
                changes[k] = None
                continue
            if text is None or text in ("auto", "rfach"):
                if k in ("retry", "hold"):
                    raise FormulationError(f"{k}: expected a number of seconds")
                changes[SETTING_KEYS[k]] = None
                continue
            try:
                x = float(text)
            except (TypeError, ValueError):
                raise FormulationError(f"{k}: expected a number, got {value!r}") from None
            low = 1.0 if k == "margin" else 0.0  # stray, horizon > 0; lead, retry, hold >= 0
            if not math.isfinite(x) or x < low or (k in ("stray", "horizon") and x == 0.0):
                raise FormulationError(f"{k}: out of range, got {x:g}")
            changes[SETTING_KEYS[k]] = x
        return replace(self, **changes)

    def policy(self) -> Policy:
        """The replanning policy these settings declare (:mod:`ptcot_opt.sim.replan`, the
        engine the closed loop flies too); the other settings are the translation to and from
        BlueSky."""
        return Policy(
            method=self.method,
            options=self.options,
            fallback=self.fallback,
            resofach=self.margin_factor,
            hold=self.hold,
            retry=self.retry,
            warm=self.warm,
            intent=self.intent,
            share=self.share,
        )

    def factor(self, resofach: float) -> float:
        """The separation factor planned with under BlueSky's ``RFACH`` ``resofach``
        (``margin_factor``; :meth:`Policy.factor`)."""
        return self.policy().factor(base=resofach)

    def accel_for(self, method: str) -> str:
        """The acceleration bounds ``method`` plans with (``accel``; None:
        :data:`DEFAULT_ACCEL`)."""
        return DEFAULT_ACCEL.get(method, "turn") if self.accel is None else self.accel

    def fallbacks(self) -> tuple[str, ...]:
        """The methods tried after the method (``fallback``; None: :data:`DEFAULT_FALLBACK`),
        without the method itself."""
        return self.policy().fallbacks()

    def checked(self) -> Settings:
        """These settings with the method, options and fallback methods checked (the policy's
        own check, :meth:`Policy.checked`)."""
        policy = self.policy().checked()
        if self.prediction not in PREDICTIONS:
            raise FormulationError(
                f"prediction: expected one of {', '.join(PREDICTIONS)}, got {self.prediction!r}"
            )
        if self.overspeed not in OVERSPEEDS:
            raise FormulationError(
                f"overspeed: expected one of {', '.join(OVERSPEEDS)}, got {self.overspeed!r}"
            )
        if self.accel is not None and self.accel not in ACCELS:
            raise FormulationError(
                f"accel: expected one of {', '.join(ACCELS)}, got {self.accel!r}"
            )
        return replace(
            self, method=policy.method, options=dict(policy.options), fallback=policy.fallback
        )


def _inflate_value(value: Any) -> int:
    """``PTCOT SET inflate=...``: mvp's ``inflate`` steps, an integer in ``[0, MAX_INFLATE]``."""
    text = str(value).strip().lower()
    try:
        x = float(text)
    except ValueError:
        raise FormulationError(f"inflate: expected an integer, got {value!r}") from None
    if not (x.is_integer() and 0 <= x <= MAX_INFLATE):
        raise FormulationError(f"inflate: expected an integer in [0, {MAX_INFLATE}], got {x:g}")
    return int(x)


def _share_value(value: Any) -> float:
    """``PTCOT SET share=...``: a number in [0, 1); ``none``/``off`` 0, ``auto`` the default."""
    text = "auto" if value is None else str(value).strip().lower()
    if text == "auto":
        return DEFAULT_SHARE
    if text in ("none", "off", "false"):
        return 0.0
    try:
        x = float(text)
    except ValueError:
        raise FormulationError(f"share: expected a number in [0, 1), got {value!r}") from None
    if not (math.isfinite(x) and 0.0 <= x < 1.0):
        raise FormulationError(f"share: expected a number in [0, 1), got {x:g}")
    return x


@dataclass(frozen=True, slots=True)
class Command:
    """What BlueSky receives: compass track (deg) and ground speed (m/s)."""

    track: float
    speed: float


@dataclass(frozen=True, slots=True)
class Event:
    """One line of the plugin's log.

    kind : ``"plan"`` (a safe plan now flown), ``"fail"`` (a method gave no safe plan;
        when no method of the chain does, the aircraft keeps its command: the autopilot's,
        or its stale plan), ``"replace"`` (a plan was found invalid), ``"anchor"``
        (a plan moved to the aircraft that strayed from it, still clear: kept), ``"release"``
        (BlueSky resumed navigation).
    """

    t: float
    aircraft: str
    kind: str
    status: str = ""
    reason: str = ""
    intruders: tuple[str, ...] = ()
    wall_s: float = 0.0
    message: str = ""
    method: str = ""  # the method that planned (a plan or fail: the method, or a fallback)


@dataclass(slots=True)
class ActivePlan:
    """A plan being flown: made at sim time ``t0`` in ``plane``, with its ``margin`` (m).
    ``stale`` is why it is to be replaced ("" while it is valid): a stale plan is flown until
    a new plan certifies (module doc, step 2)."""

    plan: Plan
    plane: LocalPlane
    t0: float
    against: tuple[str, ...]
    margin: float
    stale: str = ""
    shift: tuple[float, float] = (0.0, 0.0)  # m in ``plane``: where the plan was moved to

    def trajectory(self) -> Trajectory:
        """The plan's trajectory, moved by ``shift`` (``Settings.anchor``)."""
        return _shifted(self.plan.trajectory, self.shift)


#: Step (s) of :func:`speed_lead`'s integration of BlueSky's speed response.
LEAD_STEP = 0.05


def speed_lead(
    traj: Trajectory, speed: float, envelope: tuple[float, float], ax_max: float, horizon: float
) -> float:
    """The largest along-track distance (m) over ``[0, horizon]`` between an aircraft that
    flies ``speed`` now and ``traj``'s speed profile as BlueSky flies it: BlueSky caps the
    commanded speed to ``envelope`` and changes speed towards it at ``ax_max``, stepping
    :data:`LEAD_STEP` s (BlueSky's own ``simdt``). A plan made from the capped speed
    (``overspeed=cap``) that holds or raises its speed is led by at most ``(V - v_cap)² /
    (2 axmax)``; one that slows at ``axmax`` at once keeps the gap ``V - v_cap`` for as long
    as it slows, so the lead can be larger, and this says by how much."""
    t = np.arange(0.0, horizon + LEAD_STEP, LEAD_STEP)
    plan = np.hypot(*traj.velocity(t).T)
    cmd = np.clip(plan, *envelope)
    step = ax_max * LEAD_STEP
    flown = np.empty_like(plan)
    v = float(speed)
    for k, c in enumerate(cmd):  # BlueSky's rule: move by axmax·dt towards the command
        flown[k] = v
        v = c if abs(c - v) <= step else v + math.copysign(step, c - v)
    gap = np.cumsum(flown - plan) * LEAD_STEP
    return float(np.max(np.abs(gap)))


def _offset(ap: ActivePlan, lat: Any, lon: Any, t: float) -> np.ndarray:
    """Where the aircraft at ``lat``, ``lon`` is from the position ``ap`` has for sim time
    ``t`` (m, in ``ap``'s plane)."""
    here = ap.plane.xy(lat, lon)[0]
    return here - ap.trajectory().position(max(t - ap.t0, 0.0))


def _shifted(traj: Trajectory, off: Any) -> Trajectory:
    """``traj`` moved by ``off`` (m; the same velocities)."""
    d = np.asarray(off, dtype=float)
    if not d.any():
        return traj
    return Trajectory(traj.t, traj.p + d[None, :], traj.v, traj.a, traj.name)


def parse_value(text: str) -> Any:
    """A stack argument as a Python value: the package's one grammar
    (:func:`ptcot_opt.planning.options.parse_value`) on the lower-cased text (BlueSky
    upper-cases its commands, and every choice of ptcot's options is lower case)."""
    return parse_text_value(text.strip().lower())


def flyable_options(
    method: str, options: Mapping[str, Any], fleet: Fleet, i: int, *, inflate: int = 0
) -> dict[str, Any]:
    """``options`` completed so that the plan is one BlueSky can fly, unless the user set
    them: a method with the thesis speed rule's increments (thesis, thesis-speed) takes its
    acceleration bound from the limits (``accel_bound="limits"``: ``Limits.a_along``, which
    :func:`~ptcot_opt.peers.fleet.own_limits` sets to aircraft ``i``'s longitudinal
    acceleration ``axmax`` for thesis-speed), with ``a_cap = axmax`` narrowing it where the
    limits allow more (thesis, whose ``a_max`` is the bank's ``g tan(bank)``: BlueSky changes
    speed at ``axmax`` whatever it is told), tried in four increments; mvp reaches its new
    velocity as BlueSky flies it (``realise="turn"``: the turn at the bank's rate and the speed
    change at ``axmax``), not instantly, so that its certificate is for the flight BlueSky
    makes (an instant 56° turn at 262 m/s is 930 m from BlueSky's after 4 s,
    ``benchmarks/RESULTS.md``). mvp's ``inflate`` is the plugin's ``inflate`` setting
    (:attr:`Settings.inflate`) unless the options set it."""
    out = dict(options)
    planner = get_planner(method)
    specs = planner.options
    if "accel_bound" in specs:
        out.setdefault("accel_bound", "limits")
        if "a_cap" not in out:
            a = float(fleet.ax_max[i])
            out["a_cap"] = a
            out.setdefault("a_step", min(0.25 * a, float(specs["a_step"])))
    if "realise" in specs:
        out.setdefault("realise", "turn")
    if planner.name == "mvp":  # (qp-speed's own ``inflate`` is another option)
        out.setdefault("inflate", inflate)
    return out


@dataclass(frozen=True, slots=True)
class _Update:
    """One ASAS update as the planning sees it: the fleet, BlueSky's flags (aircraft index ->
    the indices flagged with it), the separation factor, and the aircraft resolving; the
    engine's picture (:class:`~ptcot_opt.sim.replan.Picture`, keyed by callsign: BlueSky
    renumbers its aircraft as they leave)."""

    resolver: Resolver
    fleet: Fleet
    flagged: Mapping[int, Collection[int]]
    factor: float
    resolving: Collection[int]
    index: Mapping[str, int]

    @property
    def t(self) -> float:
        return float(self.fleet.t)

    def release(self, acid: str) -> bool:
        """RESOOFF: the aircraft's plan is dropped (BlueSky's resume-navigation releases the
        others, :meth:`Resolver.release`)."""
        if self.fleet.resooff[self.index[acid]]:
            self.resolver.plans.pop(acid, None)
            return True
        return False

    def t_plan(self, acid: str) -> float | None:
        ap = self.resolver.plans.get(acid)
        return None if ap is None else ap.t0

    def reason(self, acid: str, held: bool) -> str:
        """Its plan must be replaced (stale: strayed, or the conflict set changed unless
        ``held``), or it flies none and BlueSky flags it."""
        res, i = self.resolver, self.index[acid]
        current = res.plans.get(acid)
        if current is None:
            return "conflict" if self.flagged.get(i) else ""
        reason = current.stale or res._invalid(current, self.fleet, i, held)
        if reason and not current.stale:
            current.stale = reason
            res.log.append(Event(self.fleet.t, acid, "replace", reason=reason))
        return reason

    def attempt(self, acid: str) -> frozenset[str]:
        return frozenset(self.fleet.ids[j] for j in self.flagged.get(self.index[acid], ()))

    def replan(self, acid: str, reason: str) -> bool:
        return self.resolver._plan(self, self.index[acid], reason, self.resolver.plans.get(acid))

    def stopped(self) -> bool:
        return self.resolver._out_of_time()


class Resolver:
    """Plans per aircraft across ASAS updates (module doc). ``log`` collects :class:`Event`s."""

    def __init__(self, settings: Settings | None = None) -> None:
        self.settings = Settings() if settings is None else settings
        self.plans: dict[str, ActivePlan] = {}
        self.log: list[Event] = []
        #: ``time.perf_counter()`` after which no new plan is made (a run's wall limit: one
        #: update of many failing searches would otherwise overrun it by minutes)
        self.stop_planning_at: float | None = None

    @property
    def settings(self) -> Settings:
        return self._settings

    @settings.setter
    def settings(self, value: Settings) -> None:
        """New settings give the engine (:class:`~ptcot_opt.sim.replan.Replanner`) their
        policy; the plans flown, the retry memory and the planning time totals are kept."""
        self._settings = value
        old = getattr(self, "engine", None)
        policy = value.policy()
        self.engine = Replanner(policy) if old is None else old.with_policy(policy)

    @property
    def failed(self) -> Retry[str]:
        """The aircraft whose last search gave nothing to fly (the engine's retry rule)."""
        return self.engine.retry

    @property
    def planning_wall(self) -> float:
        """Wall seconds spent in :func:`~ptcot_opt.avoid`."""
        return self.engine.wall_s

    @property
    def planning_cpu(self) -> float:
        """CPU seconds spent in :func:`~ptcot_opt.avoid`."""
        return self.engine.cpu_s

    def reset(self) -> None:
        self.plans.clear()
        self.log.clear()
        self.engine.reset()

    # ----------------------------------------------------------------- the step
    def step(
        self,
        fleet: Fleet,
        flagged: Mapping[int, Collection[int]],
        *,
        resofach: float = 1.01,
        asas_dt: float = 1.0,
        may_resolve: Collection[int] | None = None,
    ) -> dict[int, Command]:
        """Commands for every aircraft that flies a plan after this update.

        ``flagged[i]`` is the set of aircraft BlueSky's detection flags in conflict with ``i``.
        ``may_resolve`` (default: every aircraft) limits who checks or makes plans (BlueSky's
        active aircraft plus the flagged ones).
        """
        s = self.settings
        factor = s.factor(resofach)
        lead = 0.5 * asas_dt if s.lead is None else s.lead
        present = set(fleet.ids)
        for gone in [k for k in self.plans if k not in present]:
            del self.plans[gone]
        who = range(fleet.n) if may_resolve is None else sorted(set(may_resolve))
        resolving = {i for i in who if not fleet.resooff[i]}
        index = {acid: k for k, acid in enumerate(fleet.ids)}
        update = _Update(self, fleet, flagged, factor, resolving, index)
        self.engine.step(update, [fleet.ids[i] for i in who])
        # after the loop: the share step may give a plan to an aircraft already passed
        return {
            i: self._command(self.plans[fleet.ids[i]], fleet, i, lead)
            for i in sorted(resolving)
            if fleet.ids[i] in self.plans
        }

    def release(self, acids: Collection[str], t: float) -> None:
        """BlueSky resumed navigation for ``acids``: drop their plans."""
        for acid in acids:
            if self.plans.pop(acid, None) is not None:
                self.log.append(Event(t, acid, "release", reason="resume navigation"))
            self.failed.clear(acid)

    # ----------------------------------------------------------------- pieces
    def _out_of_time(self) -> bool:
        """Past :attr:`stop_planning_at` (no plan is started then)."""
        return self.stop_planning_at is not None and time.perf_counter() >= self.stop_planning_at

    def _plan(self, up: _Update, i: int, why: str, previous: ActivePlan | None = None) -> bool:
        """Plan for aircraft ``i`` (module doc, step 2): the method's chain, then, when it gives
        no safe plan, the share step (:meth:`_share`); true when a plan is flown (the engine
        retries a failure ``retry`` s later)."""
        fleet, flagged, factor = up.fleet, up.flagged, up.factor
        margin = self._margin(fleet, i, factor)
        found, events = self._search(fleet, i, flagged.get(i, ()), margin, why, previous)
        self.log.extend(events)
        if found is not None:
            self.plans[fleet.ids[i]] = found
            return True
        return self._share(up, i, why, previous)

    def _margin(self, fleet: Fleet, i: int, factor: float) -> float:
        """The planning margin of aircraft ``i`` (m): ``(factor - 1) rpz`` (``rpz``: the
        separation; :meth:`Policy.margin`)."""
        return planning_margin(factor, float(fleet.rpz[i]))

    def _search(
        self,
        fleet: Fleet,
        i: int,
        flagged: Collection[int],
        margin: float,
        why: str,
        previous: ActivePlan | None = None,
        *,
        shares: Mapping[int, float] | None = None,
        methods: tuple[str, ...] | None = None,
    ) -> tuple[ActivePlan | None, list[Event]]:
        """The first safe plan of the method's chain (or of ``methods``) for aircraft ``i``
        against the aircraft within reach (those in ``shares`` with that share of the
        separation), and the events of its searches (the last one the plan's, when there is
        one). Nothing is stored."""
        s = self.settings
        plane = LocalPlane(float(fleet.lat[i]), float(fleet.lon[i]))
        others = intruders_within_reach(fleet, i, flagged)
        capped = self._start_speed(fleet, i)
        sits: dict[bool, Situation] = {}  # by whether the plan starts at the capped speed

        def situation(cap: bool) -> Situation:
            if cap not in sits:
                speed = capped if cap else None
                lim = own_limits(
                    fleet, i, s.method, margin, s.accel_for(s.method), speed=speed,
                    recover=self.recovers,
                )  # fmt: skip
                start = None
                if capped is not None and cap:  # the same position and track, capped speed
                    lat, lon = fleet.lat[i], fleet.lon[i]
                    v = plane.velocity(lat, lon, fleet.v_east[i], fleet.v_north[i])[0]
                    start = (plane.xy(lat, lon)[0], v * (capped / float(np.hypot(*v))))
                sits[cap] = self._situation(
                    fleet, i, others, plane, lim, own_state=start, shares=shares
                )
            return sits[cap]

        rest = None
        if previous is not None and s.warm:  # the plan it replaces, from now on, in this plane
            rest = previous.trajectory().after(max(fleet.t - previous.t0, 0.0))
            rest = map_trajectory(rest, previous.plane, plane)
        names = tuple(fleet.ids[j] for j in others)
        chain = s.policy().chain() if methods is None else tuple(methods)

        def capped_for(method: str) -> bool:
            return capped is not None and method not in ENVELOPE_METHODS

        def setup(method: str) -> tuple[Situation, Limits]:
            lim = own_limits(
                fleet,
                i,
                method,
                margin,
                s.accel_for(method),
                speed=capped if capped_for(method) else None,
                recover=self.recovers,
            )
            return situation(capped_for(method)), lim

        def complete(method: str, opts: dict[str, Any]) -> dict[str, Any]:
            return flyable_options(method, opts, fleet, i, inflate=s.inflate)

        def annotate(method: str, plan: Plan) -> str:
            if not capped_for(method):
                return ""
            v = float(fleet.gs[i])
            lead = speed_lead(
                plan.trajectory,
                v,
                (float(fleet.v_lo[i]), float(fleet.v_hi[i])),
                float(fleet.ax_max[i]),
                self._horizon(fleet, i),
            )
            return (
                f"; planned from BlueSky's capped speed {capped:.1f} m/s (it flies "
                f"{v:.1f} m/s, and BlueSky's speed response to the plan puts it up to "
                f"{lead:.0f} m along the track from it)"
            )

        outcome = self.engine.search(
            setup,
            methods=chain,
            warm=rest,
            complete=complete,
            annotate=annotate,
            stop=self._out_of_time,
        )
        return self._active(outcome, fleet, i, why, names, margin, plane, len(chain), previous)

    def _active(
        self,
        outcome: Outcome,
        fleet: Fleet,
        i: int,
        why: str,
        names: tuple[str, ...],
        margin: float,
        plane: LocalPlane,
        n_chain: int,
        previous: ActivePlan | None,
    ) -> tuple[ActivePlan | None, list[Event]]:
        """The plan flown from a search (None: none) and its events."""
        acid = fleet.ids[i]
        events: list[Event] = []
        for k, a in enumerate(outcome.attempts):
            message = a.message
            last = k == n_chain - 1
            if not a.adopted and last and previous is not None and acid in self.plans:
                message += "; keeps flying its stale plan"
            kind = "plan" if a.adopted else "fail"
            events.append(
                Event(fleet.t, acid, kind, a.status, why, names, a.wall_s, message, a.method)
            )
        flown = outcome.plan
        if flown is None:
            return None, events
        return ActivePlan(flown, plane, fleet.t, names, margin), events

    @property
    def recovers(self) -> bool:
        """Whether the plans of the methods that plan a recovery
        (:func:`~ptcot_opt.peers.fleet.recovers_speed`) slow back
        into the envelope (``overspeed=recover``)."""
        return self.settings.overspeed == "recover"

    def _start_speed(self, fleet: Fleet, i: int) -> float | None:
        """The speed a plan of aircraft ``i`` starts from when it flies outside BlueSky's
        envelope and ``overspeed`` is ``"cap"``: the envelope's nearer bound; else None."""
        if self.settings.overspeed != "cap":
            return None
        v, lo, hi = float(fleet.gs[i]), float(fleet.v_lo[i]), float(fleet.v_hi[i])
        if not lo < hi:
            return None
        capped = min(max(v, lo), hi)
        return capped if abs(capped - v) > 1e-6 * max(v, 1.0) else None

    def _partners(
        self, fleet: Fleet, i: int, flagged: Collection[int], resolving: Collection[int]
    ) -> list[int]:
        """The aircraft flagged with ``i`` that may share its separation (:meth:`_share`):
        resolving by ptcot at this update, without a plan, not RESOOFF, and not yet within
        the separation of ``i`` (a loss under way cannot be certified away)."""
        out = []
        for j in sorted(set(flagged)):
            if j == i or j not in resolving or fleet.resooff[j] or fleet.noreso[j]:
                continue
            if fleet.ids[j] in self.plans:
                continue
            d = float(bluesky_distance(fleet.lat[i], fleet.lon[i], fleet.lat[j], fleet.lon[j]))
            if d >= max(float(fleet.rpz[i]), float(fleet.rpz[j])):
                out.append(j)
        return out

    def _share(self, up: _Update, i: int, why: str, previous: ActivePlan | None) -> bool:
        """The share step (:attr:`Settings.share`) after aircraft ``i`` found no safe plan.

        The group is ``i`` and its partners (:meth:`_partners`), in that order. Each member
        plans in turn, for the whole separation against the plans of the members before it
        (their intents) and for a share of it towards the members after it, which will plan
        for the whole separation against its plan. The members plan in **passes**, one per
        method of the chain: the method's pass goes on from the first member without a plan
        until a member finds none with it, and the next method's pass starts from that
        member; the planning stops when the last method fails. So the step makes at most
        one failing search per method plus one search per member (a member-by-member chain
        would make up to one failing search per method *and* member: in ``SYN SUPER 16``
        the groups of seven whose NLPs failed took 140 s each, and the run's 30 min went to
        its first update). Then the closing check: every plan made is checked exactly
        against every aircraft within reach, at their final plans or predictions, for the
        whole separation; a plan that fails is dropped (the one it replaced, if any, is
        restored) and the others are checked again, until all that remain pass. Those are
        flown (status ``feasible`` for a plan made with a share: certified, no optimality
        claim for the whole problem). True when ``i`` has a plan from it."""
        s = self.settings
        if not s.share or not self._uses_intents():
            return False
        fleet, flagged, factor = up.fleet, up.flagged, up.factor
        acid = fleet.ids[i]
        partners = self._partners(fleet, i, flagged.get(i, ()), up.resolving)
        if not partners or self._out_of_time():
            return False
        saved = self.plans.get(acid)
        made: dict[int, tuple[Event, tuple[str, ...]]] = {}  # member -> its plan's event, later

        def plan(j: int, later: Sequence[int], method: str) -> ActivePlan | None:
            names = tuple(fleet.ids[m] for m in later)
            reason = why if j == i else f"share with {acid}"
            if names:
                reason += f"; share {s.share:g} with {', '.join(names)}"
            found, events = self._search(
                fleet,
                j,
                flagged.get(j, ()),
                self._margin(fleet, j, factor),
                reason,
                previous if j == i else None,
                shares={m: s.share for m in later},
                methods=(method,),
            )
            if found is None:
                self.log.extend(events)
                return None
            self.plans[fleet.ids[j]] = found  # the later members plan against it
            made[j] = (events[-1], names)  # logged if it passes the closing check
            return found

        def certify(j: int, ap: ActivePlan) -> Certificate:
            return self._certify(ap, fleet, j, made[j][0].method)

        def drop(j: int, ap: ActivePlan, cert: Certificate) -> None:
            ev, _ = made[j]
            if j == i and saved is not None:
                self.plans[acid] = saved
            else:
                del self.plans[fleet.ids[j]]
            self.log.append(
                replace(
                    ev,
                    kind="fail",
                    status=str(Status.NOT_FOUND),
                    message=(
                        f"a plan in the share step ({ev.status}) that comes within "
                        f"{-cert.min_clearance:.0f} m of the separation against the "
                        "others' final plans or predictions"
                    ),
                )
            )

        stand, dropped = share_step(
            [i, *partners],
            (s.method, *s.fallbacks()),
            plan,
            certify,
            drop,
            stop=self._out_of_time,
        )
        for j, (ap, cert) in stand.items():
            ev, names = made[j]
            # every plan flown carries the closing check's certificate; one made with a share,
            # or against a plan since dropped, solved another problem: feasible, no more
            ap.plan = ap.plan.replace(certificate=cert)
            if names or dropped:
                planned = (
                    f"planned for {s.share:g} of the separation with {', '.join(names)}"
                    if names
                    else "planned against a group plan since dropped"
                )
                ap.plan = ap.plan.replace(
                    status=Status.FEASIBLE,
                    message=(
                        f"{planned} ({ev.status}: {ev.message}); certified against the final "
                        f"plans at the whole separation, clearance {cert.min_clearance:.0f} m"
                    ),
                )
                ev = replace(ev, status=str(Status.FEASIBLE), message=ap.plan.message)
            self.log.append(ev)
            self.failed.clear(fleet.ids[j])
        return i in stand

    def _certify(self, ap: ActivePlan, fleet: Fleet, i: int, method: str) -> Certificate:
        """``ap`` (made now) checked exactly against every aircraft it was planned against, at
        their plans (intents) or predictions and the whole separation, with ``method``'s
        limits."""
        s = self.settings
        others = [j for j in (fleet.index(n) for n in ap.against) if j >= 0]
        limits = own_limits(fleet, i, method, ap.margin, s.accel_for(method), recover=self.recovers)
        return verify(ap.trajectory(), self._situation(fleet, i, others, ap.plane, limits), limits)

    def _situation(
        self,
        fleet: Fleet,
        i: int,
        others: Collection[int],
        plane: LocalPlane,
        limits: Limits,
        *,
        horizon: float | None = None,
        own_state: tuple[Any, Any] | None = None,
        shares: Mapping[int, float] | None = None,
    ) -> Situation:
        """:func:`~ptcot_opt.peers.fleet.own_situation` of aircraft ``i`` against ``others``
        with the settings' prediction and the others' intents (:meth:`_intents`), over
        ``horizon`` (default: the planning horizon)."""
        return own_situation(
            fleet,
            i,
            list(others),
            plane,
            limits,
            horizon=self._horizon(fleet, i) if horizon is None else horizon,
            prediction=self.settings.prediction,
            own_state=own_state,
            intents=self._intents(fleet, i, others, plane),
            shares=shares,
        )

    def _horizon(self, fleet: Fleet, i: int) -> float:
        """The planning horizon of aircraft ``i`` (s): the setting, or by default
        :data:`HORIZON_FACTOR` times its look-ahead."""
        h = self.settings.horizon
        return HORIZON_FACTOR * float(fleet.dtlook[i]) if h is None else float(h)

    def _uses_intents(self) -> bool:
        """Whether aircraft plan against the others' plans: ``intent`` on and a method that
        plans against trajectories (``multi_hazard``)."""
        planner = get_planner(self.settings.method)
        return self.settings.intent and bool(getattr(planner, "multi_hazard", False))

    def _intents(
        self, fleet: Fleet, i: int, others: Collection[int], plane: LocalPlane
    ) -> dict[int, Trajectory]:
        """The plans the other aircraft fly (their intent, which BlueSky's aircraft share),
        from now on, in ``plane``: with ``intent`` on, an aircraft plans and checks its plan
        against them instead of their straight-line prediction. Aircraft plan in index order
        at an update, so of a pair the later one plans against the earlier one's plan and
        the two stay consistent (no mirror-image manoeuvres that cancel). Only for methods
        that plan against trajectories (``multi_hazard``); the others see straight lines.

        Each plan is moved to where its aircraft is now (its velocities from now on, from
        its position): BlueSky is commanded the plan's velocities, so that is where the
        aircraft goes. Unmoved, a plan that BlueSky flies late (speed changes at ``axmax``)
        or one flown stale after a failed replacement is up to a stray tolerance or more
        from its aircraft, and the others would plan around the wrong place."""
        if not self._uses_intents():
            return {}  # a pairwise-only method plans against straight Aircraft only
        out: dict[int, Trajectory] = {}
        for j in others:
            ap = self.plans.get(fleet.ids[j])
            if j == i or ap is None:
                continue
            rest = ap.trajectory().after(max(fleet.t - ap.t0, 0.0))
            here = ap.plane.xy(fleet.lat[j], fleet.lon[j])[0]
            out[j] = map_trajectory(_shifted(rest, here - rest.p[0]), ap.plane, plane)
        return out

    def deviation(self, acid: str, lat: float, lon: float, t: float) -> float:
        """Metres between aircraft ``acid`` at ``lat``, ``lon`` and where its plan (moved by
        ``anchor``) has it at sim time ``t``; NaN when it flies no plan (``tracks.csv``'s
        ``stray_m``)."""
        ap = self.plans.get(acid)
        return math.nan if ap is None else float(np.hypot(*_offset(ap, lat, lon, t)))

    def _invalid(self, ap: ActivePlan, fleet: Fleet, i: int, held: bool = False) -> str:
        """Why the plan must be replaced ("" if it is kept); a ``held`` plan (the policy's
        ``hold``) is replaced only when the aircraft strayed from it."""
        off = _offset(ap, fleet.lat[i], fleet.lon[i], fleet.t)
        dev = float(np.hypot(*off))
        stray = self.settings.stray
        tol = max(ap.margin, 50.0) if stray is None else stray
        if dev > tol:
            strayed = f"strayed {dev:.0f} m from its plan"
            if not self.settings.anchor:
                return strayed
            shift = (float(ap.shift[0] + off[0]), float(ap.shift[1] + off[1]))
            moved = replace(ap, shift=shift)
            lost = self._clearance_lost(moved, fleet, i, need=ap.margin)
            if lost:
                return f"{strayed}, and the plan moved there comes within the margin of {lost}"
            ap.shift = moved.shift
            self.log.append(Event(fleet.t, fleet.ids[i], "anchor", reason=strayed))
            return ""
        if held:
            return ""
        lost = self._clearance_lost(ap, fleet, i, need=0.0)
        return f"conflict set changed: {lost}" if lost else ""

    def _clearance_lost(self, ap: ActivePlan, fleet: Fleet, i: int, *, need: float) -> str:
        """The aircraft within reach that the rest of ``ap`` clears by less than ``need`` (m)
        over the look-ahead, at their predictions (or intents), exactly; "" if none."""
        others = intruders_within_reach(fleet, i)
        if not others:
            return ""
        rest = ap.trajectory().after(max(fleet.t - ap.t0, 0.0))
        sit = self._situation(
            fleet,
            i,
            others,
            ap.plane,
            Limits(),  # only the hazards matter for the clearance
            horizon=min(self._horizon(fleet, i), float(fleet.dtlook[i])),
            own_state=(rest.p[0], rest.v[0]),
        )
        lost = [rec.name for rec in hazard_clearances(rest, sit) if rec.min_clearance < need]
        return ", ".join(lost)

    def _command(self, ap: ActivePlan, fleet: Fleet, i: int, lead: float) -> Command:
        tau = max(fleet.t - ap.t0 + lead, 0.0)
        v = ap.trajectory().velocity(tau)
        ve, vn = ap.plane.east_north(fleet.lat[i], fleet.lon[i], v[None])[0]
        return Command(
            heading_to_track(math.degrees(math.atan2(vn, ve))), float(math.hypot(ve, vn))
        )

    # ----------------------------------------------------------------- summary
    def counts(self) -> dict[str, Any]:
        """Plans by status, kind and method (a fallback's plans and failures apart from the
        method's), and the planning time."""
        by_kind: dict[str, int] = {}
        by_status: dict[str, int] = {}
        by_method: dict[str, dict[str, int]] = {}  # method -> {"plan": n, "fail": m}
        for e in self.log:
            by_kind[e.kind] = by_kind.get(e.kind, 0) + 1
            if e.kind in ("plan", "fail"):
                by_status[e.status] = by_status.get(e.status, 0) + 1
                got = by_method.setdefault(e.method, {"plan": 0, "fail": 0})
                got[e.kind] += 1
        return {
            "events": by_kind,
            "statuses": by_status,
            "methods": by_method,
            "planning_wall_s": self.planning_wall,
            "planning_cpu_s": self.planning_cpu,
        }
