"""PTCOT for BlueSky 1.1.1: ptcot's certified planners as a BlueSky conflict resolution method.

Load it as a BlueSky plugin (``PLUGINS LOAD PTCOT``; :func:`write_plugin_file` writes the small
file BlueSky's plugin finder needs into a BlueSky working directory's ``plugins`` folder), then::

    RESO PTCOT                  resolve with ptcot (BlueSky's detection must be on: ASAS ON)
    PTCOT METHOD nlp-path       any registered method (ptcot_opt.available_methods())
    PTCOT OPTION time_limit=2   a method option (repeatable; PTCOT OPTION alone lists them,
                                PTCOT OPTION CLEAR removes them)
    PTCOT SET stray=100         the plugin's settings: margin (a separation factor; default
                                BlueSky's RFACH, at least 1.1 for nlp-heading, nlp-path
                                and scp-path), stray (m), lead (s), retry (s),
                                hold (s), prediction (state or target),
                                accel (split, turn or axmax: nlp-path's |a| bounds;
                                AUTO: split for nlp-path and scp-path),
                                intent (true: plan against the others' plans),
                                horizon (s, or AUTO: 1.5 look-aheads),
                                warm (true: a replan starts from the plan it replaces),
                                anchor (true: a strayed plan moved to the aircraft is kept
                                while it clears), fallback (methods tried when the
                                method finds no safe plan, e.g. nlp-heading+mvp, NONE, or
                                AUTO: nlp-heading+mvp for nlp-path and scp-path),
                                share (the share of a pair's separation planned for when
                                neither aircraft plans alone; default 0.5, OFF: none),
                                overspeed (recover, the default: above its envelope
                                nlp-path and nlp-heading plan the slowing back into it;
                                hold: plan from the current speed; cap: from the
                                envelope's), inflate (mvp's resofach x 1.25 steps until
                                its flown plan certifies, 0-10; default 4)
    PTCOT                       the current settings and the plans being flown
    CDMETHOD PTCOT              exact PTCOT detection instead of BlueSky's state-based one

How a plan becomes BlueSky's commands, and when it is kept or replaced, is
:mod:`ptcot_opt.peers.resolver`; the geometry conversion is :mod:`ptcot_opt.peers.fleet`
(the plane: :mod:`ptcot_opt.peers.geo`). Navigation resumes through BlueSky's own
mechanism (:meth:`ConflictResolution.resumenav`: past the closest point of approach of every
pair, out of loss of separation and not bouncing): the plan is then dropped and BlueSky's
autopilot (its route, if any) takes over.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import bluesky as bs
import numpy as np
from bluesky import stack
from bluesky.traffic.asas import ConflictResolution

from ..exceptions import FormulationError, PtcotError
from . import bluesky_detection as _detection  # registers CDMETHOD PTCOT
from .fleet import Fleet
from .plugin_file import write_plugin_file
from .resolver import Resolver, Settings, parse_value

__all__ = ["PTCOT", "SETTINGS", "init_plugin", "parse_value", "write_plugin_file"]

_ = _detection

#: The plugin's settings, shared by the stack commands and the resolution (one BlueSky per
#: process). Replaced, never mutated (Settings is frozen).
SETTINGS: dict[str, Settings] = {"current": Settings()}


def init_plugin() -> dict[str, str]:
    """BlueSky's plugin entry point: the configuration (the classes and commands are
    registered on import)."""
    config = {"plugin_name": "PTCOT", "plugin_type": "sim"}
    return config


def _settings() -> Settings:
    return SETTINGS["current"]


def _set(new: Settings) -> tuple[bool, str]:
    try:
        SETTINGS["current"] = new.checked()
    except PtcotError as exc:
        return False, f"PTCOT: {exc}"
    res = ConflictResolution.selected()
    if isinstance(res, type) and issubclass(res, PTCOT) and res.implinstance() is not None:
        res.implinstance().resolver.settings = SETTINGS["current"]
    return True, ""


class PTCOT(ConflictResolution):
    """BlueSky's conflict resolution by ptcot's planners (``RESO PTCOT``; module doc)."""

    def __init__(self) -> None:
        super().__init__()
        self.resolver = Resolver(_settings())

    def reset(self) -> None:
        super().reset()
        self.resolver.reset()
        self.resolver.settings = _settings()

    def update(self, conf: Any, ownship: Any, intruder: Any) -> None:
        """BlueSky's update, except that plans are also flown when no conflict is flagged any
        more (a plan's later legs): resolve whenever a pair is flagged or a plan is flown,
        then BlueSky's resume-navigation, whose releases drop the plans."""
        if conf.confpairs or self.resolver.plans:
            self.trk, self.tas, self.vs, self.alt = self.resolve(conf, ownship, intruder)
        self.resumenav(conf, ownship, intruder)
        released = [acid for acid in self.resolver.plans if not self._active(acid)]
        self.resolver.release(released, float(bs.sim.simt))

    def _active(self, acid: str) -> bool:
        idx = bs.traf.id2idx(acid)
        return bool(isinstance(idx, (int, np.integer)) and idx >= 0 and self.active[idx])

    def resolve(self, conf: Any, ownship: Any, intruder: Any) -> tuple[Any, Any, Any, Any]:
        fleet = Fleet.from_bluesky(ownship, float(bs.sim.simt), self)
        index = {acid: k for k, acid in enumerate(fleet.ids)}
        flagged: dict[int, set[int]] = {}
        for a, b in conf.confpairs:
            if a in index and b in index:
                flagged.setdefault(index[a], set()).add(index[b])
        who = set(flagged) | {index[a] for a in self.resolver.plans if a in index}
        who |= {k for k in range(fleet.n) if bool(self.active[k])}
        commands = self.resolver.step(
            fleet,
            flagged,
            resofach=float(self.resofach),
            asas_dt=float(bs.settings.asas_dt),
            may_resolve=who,
        )
        trk = np.array(ownship.ap.trk, dtype=float)
        tas = np.array(ownship.ap.tas, dtype=float)
        for k, cmd in commands.items():
            trk[k] = cmd.track
            tas[k] = cmd.speed
        return trk, tas, ownship.ap.vs, ownship.ap.alt


# --------------------------------------------------------------------------- stack commands
@stack.commandgroup(name="PTCOT")
def ptcot() -> tuple[bool, str]:
    """PTCOT: ptcot's certified resolution. Subcommands: METHOD, OPTION, SET."""
    s = _settings()
    opts = ", ".join(f"{k}={v}" for k, v in s.options.items()) or "(none)"
    res = ConflictResolution.selected()
    flying = ""
    if isinstance(res, type) and issubclass(res, PTCOT) and res.implinstance() is not None:
        plans = res.implinstance().resolver.plans
        stale = sorted(k for k, ap in plans.items() if ap.stale)
        flying = f"\nplans flown: {', '.join(sorted(plans)) or '(none)'}"
        if stale:
            flying += f" (stale, to be replaced: {', '.join(stale)})"
    margin = s.margin_factor if s.margin_factor is not None else f"RFACH, at least {s.factor(1):g}"
    return True, (
        f"PTCOT method {s.method}, options {opts}; margin factor "
        f"{margin}, stray "
        f"{'auto' if s.stray is None else s.stray} m, lead "
        f"{'auto' if s.lead is None else s.lead} s, retry {s.retry} s, hold {s.hold} s, prediction "
        f"{s.prediction}, accel {s.accel_for(s.method)}, fallback "
        f"{'+'.join(s.fallbacks()) or 'none'}, share {s.share:g}, overspeed "
        f"{s.overspeed}, inflate {s.inflate}{flying}"
    )


# Stack arguments carry no annotation: BlueSky then passes the word as typed (its 'word'
# type); a string annotation would not survive ``from __future__ import annotations``.
@ptcot.subcommand(name="METHOD")
def ptcot_method(name="") -> tuple[bool, str]:
    """METHOD name: the ptcot method that plans (ptcot_opt.available_methods())."""
    s = _settings()
    if not name:
        from ..planning import available_methods

        return True, f"PTCOT METHOD {s.method}; available: {', '.join(available_methods())}"
    method = name.strip().lower()
    options = s.options if method == s.method else {}
    ok, msg = _set(replace(s, method=method, options=options))
    return ok, msg or f"PTCOT method {method}"


@ptcot.subcommand(name="OPTION")
def ptcot_option(*pairs) -> tuple[bool, str]:
    """OPTION key=value ...: options of the method (OPTION CLEAR removes them all)."""
    s = _settings()
    if not pairs:
        opts = ", ".join(f"{k}={v}" for k, v in s.options.items()) or "(none)"
        return True, f"PTCOT options of {s.method}: {opts}"
    if len(pairs) == 1 and pairs[0].upper() == "CLEAR":
        return _set(replace(s, options={}))
    try:
        options = {**s.options, **_pairs(pairs, "OPTION", parse_value)}
    except PtcotError as exc:
        return False, str(exc)
    ok, msg = _set(replace(s, options=options))
    return ok, msg or f"PTCOT options of {s.method}: " + ", ".join(
        f"{k}={v}" for k, v in options.items()
    )


@ptcot.subcommand(name="SET")
def ptcot_set(*pairs) -> tuple[bool, str]:
    """SET key=value ...: margin (separation factor >= 1, or RFACH), stray (m, > 0, or AUTO),
    lead (s, >= 0, or AUTO), retry (s, >= 0), hold (s, >= 0), prediction (state or target),
    accel (split, turn, axmax, or AUTO: split for nlp-path and scp-path),
    intent (true or false), horizon (s > 0, or AUTO: 1.5 look-aheads), warm (true or false),
    anchor (true or false), fallback (methods joined by + or ',', NONE, or AUTO), share (in
    [0, 1), OFF, or AUTO: 0.5), overspeed (cap, hold or recover), inflate (0-10)."""
    try:
        new = _settings().updated(_pairs(pairs, "SET", str))
    except PtcotError as exc:
        return False, f"PTCOT SET: {exc}"
    return _set(new)


def _pairs(pairs: tuple[str, ...], what: str, parse: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for pair in pairs:
        if "=" not in pair:
            raise FormulationError(f"PTCOT {what}: expected key=value, got {pair!r}")
        key, raw = pair.split("=", 1)
        out[key.strip().lower()] = parse(raw.strip())
    return out
