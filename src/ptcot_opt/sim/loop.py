"""The closed loop: every aircraft flies its plan, and every ``cd_dt`` seconds the picture is
screened, plans are checked against the others' predicted motion, and the aircraft in
conflict replan with :func:`~ptcot_opt.avoid`. ``formulations/sim.md`` states the rules.

This module is the clock, the prediction and the bookkeeping; what a replan is (who gives way,
hold, retry, the method chain, what is flown) is the engine's, :mod:`ptcot_opt.sim.replan`,
which the BlueSky plugin flies too. The loop's cycle picture implements the engine's
:class:`~ptcot_opt.sim.replan.Picture`.

One cycle at time ``t``:

1. **Detect.** :func:`~ptcot_opt.detect_all` screens every pair on the current states (straight
   lines from the current velocities, BlueSky's state-based detection) over the look-ahead.
   Each pair it flags counts as a conflict (once per pair, for the metrics).
2. **Check.** Each resolving aircraft's current plan is checked exactly against the others'
   predicted motion (``predict="state"``: straight lines from their velocities; ``"intent"``:
   their current plans). Pairs whose straight lines were screened in step 1 reuse its exact
   answer; the others go through a box screen and the exact piecewise test.
3. **Resume.** An aircraft flying a manoeuvre whose resolution pairs have all passed their
   closest approach (BlueSky's ``resumenav`` rule: relative position and velocity point apart,
   and no loss of separation) turns direct to its goal at cruise speed, provided that route is
   clear of the aircraft it gives way to over the look-ahead.
4. **Replan.** Each resolving aircraft whose plan conflicts with an aircraft it gives way to
   (``cooperation="all"``: every aircraft; ``"priority"``: those with a lower index, and any
   that does not resolve; by default each method's
   :func:`~ptcot_opt.sim.replan.default_cooperation`, priority for the local optimisers)
   plans with ``avoid()`` against a :class:`~ptcot_opt.Situation` of those aircraft's
   predicted motion (the ones its plan or its straight line conflicts with) and the nearby
   zones. A certified plan is flown from now on; any other status keeps the current plan (an
   ``uncertified`` plan is flown if it clears more than the current one) and is counted and
   logged; the same attempt is retried after ``retry_dt`` seconds, or at once when it must
   avoid an aircraft it did not avoid then; with ``replan_dt`` a flown plan is held that long.
   With ``warm_replan`` (default) a replan of an aircraft flying a planner's plan starts from
   that plan (``guess``, ``search="local"``) for the methods that take a guess.

Steps 3 and 4 go through the aircraft in index order, and each aircraft sees the plans adopted
before it in the same cycle (as intents broadcast at once would be), so two aircraft do not
make mirror decisions against each other's old plans.
5. **Fly** to the next cycle; an aircraft leaves when it comes within its radius of its goal
   (the exact first time).
"""

from __future__ import annotations

import math
import signal
import sys
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _validation as val
from .._types import FloatArray
from ..certify import verify
from ..detection import detect_all
from ..exceptions import BackendNotFound, FormulationError, PtcotError, ScenarioError
from ..hazards import Traffic, Zone
from ..kinematics import Aircraft, Trajectory
from ..planning import avoid, check_options, default_resofach, get_planner
from ..situation import Encounter, Situation
from .agents import AVOID, ROUTE, Agent
from .motion import direct_to, first_within
from .replan import COOPERATION, Policy, Replanner, parse_fallback
from .scenario import NONE, SimScenario
from .screen import exact_pairs, line_boxes, swept_boxes

__all__ = [
    "COOPERATION",
    "MAX_DURATION",
    "PREDICT",
    "ConflictRecord",
    "PlanRecord",
    "SimEvent",
    "SimResult",
    "simulate",
]

PREDICT = ("state", "intent")
MAX_DURATION = 3600.0
"""Simulated seconds a run lasts at most when no duration is given."""
PLAN_MARGIN = 60.0
"""Seconds by which the planning horizon exceeds the look-ahead by default."""
_CHUNKS = 10  # time chunks of the box screen over the look-ahead


@dataclass(frozen=True, slots=True)
class SimEvent:
    """One line of ``events.csv``: ``kind`` is ``conflict``, ``replan``, ``resume``,
    ``arrival`` or (from the metrics) ``los``."""

    t: float
    kind: str
    aircraft: str
    other: str = ""
    status: str = ""
    value: float | None = None
    detail: str = ""


@dataclass(frozen=True, slots=True)
class ConflictRecord:
    """The first time a pair was predicted in conflict: detection time, predicted start of
    the loss and predicted minimum distance (state-based, from :func:`detect_all`)."""

    t_detect: float
    t_in: float
    min_separation: float


@dataclass(frozen=True, slots=True)
class PlanRecord:
    """One call to :func:`avoid`: when, who, against how many hazards, what came back."""

    t: float
    aircraft: int
    method: str
    status: str
    adopted: bool
    compute_s: float
    intruders: tuple[int, ...]
    zones: int
    message: str


@dataclass
class SimResult:
    """What a run produced (the metrics come from :func:`ptcot_opt.sim.metrics.evaluate`).

    ``tracks[i]`` is aircraft ``i``'s flown pieces, (k, 8) rows ``t0, t1, x, y, vx, vy, ax,
    ay``, contiguous from t = 0 to ``t_leave[i]``. ``conflicts`` maps each pair ``(i, j)``,
    ``i < j``, ever predicted in conflict to its first detection. ``n_active`` integrates the
    number of aircraft in the simulation over time (aircraft-seconds).
    """

    scenario: SimScenario
    method: str
    options: dict[str, Any]
    settings: dict[str, Any]
    tracks: list[FloatArray]
    t_leave: FloatArray
    arrived: NDArray[np.bool_]
    duration: float
    conflicts: dict[tuple[int, int], ConflictRecord]
    plans: list[PlanRecord]
    events: list[SimEvent]
    cycles: int
    wall_s: float
    compute_s: float
    aircraft_seconds: float
    extra: dict[str, Any] = field(default_factory=dict)

    def trajectories(self) -> list[Trajectory]:
        """The flown tracks as trajectories (t = 0 is the start of the run)."""
        from .motion import trajectory_from_pieces

        return [
            trajectory_from_pieces(rows, name=ac.name)
            for rows, ac in zip(self.tracks, self.scenario.aircraft, strict=True)
        ]


# --------------------------------------------------------------------------- helpers
def _check_choice(value: Any, choices: tuple[str, ...], name: str) -> str:
    if value not in choices:
        raise ScenarioError(f"{name}: expected one of {', '.join(choices)}, got {value!r}")
    return str(value)


class _Picture:
    """The traffic at the start of a cycle: states, the state screen's pairs, the predicted
    motion (trajectories built only when an exact check needs them) and its boxes."""

    def __init__(
        self,
        loop: _Loop,
        t: float,
        idx: list[int],
        pos: dict[int, FloatArray],
        vel: dict[int, FloatArray],
        state_pairs: set[tuple[int, int]],
        lines: FloatArray,
        boxes: FloatArray,
    ) -> None:
        self.loop = loop
        self.t = t
        self.idx = idx  # active aircraft, in index order
        self.col = {j: k for k, j in enumerate(idx)}
        self.pos = pos
        self.vel = vel
        self.state_pairs = state_pairs
        self.lines = lines  # (n, K, 4) boxes of the state lines, inflated by the radius
        self.boxes = boxes  # (n, K, 4) boxes of the predictions, inflated by the radius
        self.pred_traj: dict[int, Trajectory] = {}  # predictions that are not state lines
        self.changed: set[int] = set()  # aircraft with a new plan this cycle
        self.plan_conf: dict[int, dict[int, float]] = {}  # step 2: each plan's conflicts
        self.against: dict[int, set[int]] = {}  # step 4: whom each aircraft plans against
        self._lines: dict[int, Trajectory] = {}
        self._intents: dict[int, Trajectory] = {}

    def update(self, j: int) -> None:
        """``j`` flies a new plan from now: its velocity, state line, intent and prediction
        change (the state screen's pairs no longer apply to it)."""
        loop = self.loop
        ag = loop.agents[j]
        k = self.col[j]
        self.pos[j], self.vel[j] = ag.state(self.t)
        self._lines.pop(j, None)
        self._intents.pop(j, None)
        self.pred_traj.pop(j, None)
        r = ag.radius
        grow = np.array([-r, -r, r, r])
        self.lines[k] = line_boxes(self.pos[j][None, :], self.vel[j][None, :], loop.edges)[0]
        self.lines[k] += grow
        self.boxes[k] = self.lines[k]
        if loop.predict == "intent" and ag.cooperative and not ag.straight:
            self.pred_traj[j] = self.intent(j)
            self.boxes[k] = swept_boxes(self.pred_traj[j], loop.edges) + grow
        self.changed.add(j)

    def line(self, j: int) -> Trajectory:
        """The straight line of ``j``'s state, t = 0 now."""
        if j not in self._lines:
            self._lines[j] = _line(self.pos[j], self.vel[j], self.loop.agents[j].name)
        return self._lines[j]

    def intent(self, j: int) -> Trajectory:
        """``j``'s current plan, t = 0 now."""
        if j not in self._intents:
            ag = self.loop.agents[j]
            self._intents[j] = self.line(j) if ag.straight else ag.intent(self.t)
        return self._intents[j]

    def pred(self, j: int) -> Trajectory:
        """``j``'s predicted motion."""
        return self.pred_traj.get(j) or self.line(j)

    # ------------------------------------------- the engine's view (sim.replan.Picture)
    def release(self, i: int) -> bool:
        """3. Resume: an aircraft flying a plan whose resolution pairs have all passed turns
        direct to its goal, if that route is clear."""
        loop, ag = self.loop, self.loop.agents[i]
        if not (ag.mode == AVOID and loop._past_conflicts(self, ag)):
            return False
        route = loop._resume_route(self, ag)
        if loop._conflicts(self, [(i, route)])[i] or loop._zone_conflicts(self, i, route):
            return False
        ag.replace_plan(self.t, route, ROUTE)
        self.update(i)
        loop.events.append(SimEvent(self.t, "resume", ag.name, detail="direct to the goal"))
        return True

    def t_plan(self, i: int) -> float | None:
        ag = self.loop.agents[i]
        return ag.t_plan if ag.mode == AVOID else None

    def reason(self, i: int, held: bool) -> str:
        """4. Its plan (rechecked when a plan it gives way to changed this cycle) conflicts
        with an aircraft it gives way to or enters a zone, and is not held; then whom it
        plans against: those, and those its state's straight line (a planner's nominal)
        conflicts with."""
        loop, ag = self.loop, self.loop.agents[i]
        if self.changed and any(loop.gives_way(i, j) for j in self.changed):
            self.plan_conf[i] = loop._conflicts(self, [(i, rows_traj(ag, self))])[i]
        if not (self.plan_conf[i] or loop._zone_conflicts(self, i, rows_traj(ag, self))):
            return ""
        if held:
            return ""  # the plan is held for replan_dt seconds
        against = set(self.plan_conf[i])
        if not ag.straight:  # the planner's nominal is the state's straight line
            against |= set(loop._conflicts(self, [(i, None)])[i])
        self.against[i] = against
        return "conflict"

    def attempt(self, i: int) -> frozenset[int]:
        return frozenset(self.against[i])

    def replan(self, i: int, reason: str) -> bool:
        ag = self.loop.agents[i]
        against = self.against[i]
        traj = self.loop._replan(self, ag, against)
        if traj is None:
            return False
        ag.replace_plan(self.t, traj, AVOID)
        ag.resolving |= against
        self.update(i)
        return True

    def stopped(self) -> bool:
        return False


class _Loop:
    def __init__(
        self,
        scenario: SimScenario,
        policy: Policy,
        *,
        cd_dt: float,
        lookahead: float,
        plan_horizon: float,
        t_max: float,
        progress: bool,
    ) -> None:
        self.sc = scenario
        self.policy = policy
        self.replanner = Replanner(policy)
        self.cd_dt = cd_dt
        self.H = lookahead
        self.Hp = plan_horizon
        self.t_max = t_max
        self.predict = "intent" if policy.intent else "state"
        self.progress = progress
        methods = scenario.methods(policy.method)
        self.agents = [
            Agent(i, ac, methods[i], scenario.limits_for(i))
            for i, ac in enumerate(scenario.aircraft)
        ]
        self.conflicts: dict[tuple[int, int], ConflictRecord] = {}
        self.plans: list[PlanRecord] = []
        self.events: list[SimEvent] = []
        self.interrupted = False  # a Ctrl-C ended the run early (:meth:`run`)
        self.aircraft_seconds = 0.0
        self.aircraft_cycles = 0
        self.edges = np.linspace(0.0, self.H, _CHUNKS + 1)
        self.zones: tuple[Zone, ...] = tuple(scenario.zones)
        self.zone_circles = [z.bounding_circle() for z in self.zones]
        vmax = max(float(ag.limits.v_max or 2.0 * ag.cruise) for ag in self.agents)
        self.reach = vmax * self.H

    # ----------------------------------------------------------------- rules
    def gives_way(self, i: int, j: int) -> bool:
        """Aircraft ``i`` (which resolves) must avoid ``j`` (:meth:`Policy.gives_way`)."""
        return self.policy.gives_way(i, j, self.agents[j].resolves, self.agents[i].method)

    @property
    def compute_s(self) -> float:
        """Wall seconds spent in :func:`avoid`."""
        return self.replanner.wall_s

    # ----------------------------------------------------------------- run
    def run(self) -> tuple[float, int]:
        n_steps = max(1, math.ceil(self.t_max / self.cd_dt - 1e-9))
        bar = None
        if self.progress:
            from tqdm import tqdm

            bar = tqdm(total=n_steps, unit="cycle", file=sys.stderr, smoothing=0.05)
        cycles = 0
        t = 0.0
        stop: list[bool] = []

        def on_interrupt(signum: int, frame: Any) -> None:
            if stop:  # a second Ctrl-C: at once, nothing kept
                raise KeyboardInterrupt
            stop.append(True)
            print(
                "\n... Ctrl-C: stopping after this cycle and writing what was flown "
                "(Ctrl-C again to abort)",
                file=sys.stderr,
                flush=True,
            )

        main = threading.current_thread() is threading.main_thread()
        previous = signal.getsignal(signal.SIGINT) if main else None
        if main:
            signal.signal(signal.SIGINT, on_interrupt)
        try:
            for k in range(n_steps):
                t = k * self.cd_dt
                if not any(a.active for a in self.agents):
                    break
                if stop:
                    self.interrupted = True
                    break
                self.cycle(t)
                cycles += 1
                t_next = min((k + 1) * self.cd_dt, self.t_max)
                self.advance(t, t_next)
                t = t_next
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(
                        active=sum(a.active for a in self.agents),
                        plans=len(self.plans),
                        refresh=False,
                    )
        finally:
            if main:
                signal.signal(signal.SIGINT, previous or signal.default_int_handler)
            if bar is not None:
                bar.close()
        left = [a for a in self.agents if a.active]
        if self.interrupted:
            t_end = t
        else:
            t_end = self.t_max if left else max(a.t_leave for a in self.agents)
        for a in left:
            a.leave(t_end, arrived=False)
        return t_end, cycles

    # ----------------------------------------------------------------- one cycle
    def cycle(self, t: float) -> None:
        idx = [a.index for a in self.agents if a.active]
        self.aircraft_cycles += len(idx)
        pos: dict[int, FloatArray] = {}
        vel: dict[int, FloatArray] = {}
        for i in idx:
            self.agents[i].settle(t)
            pos[i], vel[i] = self.agents[i].state(t)
        P = np.array([pos[i] for i in idx])
        V = np.array([vel[i] for i in idx])
        R = np.array([self.agents[i].radius for i in idx])
        state_pairs: set[tuple[int, int]] = set()
        if len(idx) >= 2:
            res = detect_all(P, V, R, self.H)
            for a_, b_, t_in, dmin in zip(
                res.i.tolist(),
                res.j.tolist(),
                res.t_in.tolist(),
                res.min_separation.tolist(),
                strict=True,
            ):
                key = (idx[a_], idx[b_])
                state_pairs.add(key)
                if key not in self.conflicts:
                    self.conflicts[key] = ConflictRecord(t, t + t_in, dmin)
                    self.events.append(
                        SimEvent(
                            t,
                            "conflict",
                            self.agents[key[0]].name,
                            self.agents[key[1]].name,
                            value=t + t_in,
                            detail=f"predicted loss at t={t + t_in:.2f} s, "
                            f"min distance {dmin:.1f} m",
                        )
                    )
        resolvers = [i for i in idx if self.agents[i].resolves]
        if not resolvers or len(idx) < 2:
            return
        pic = self._picture(t, idx, pos, vel, state_pairs, P, V, R)

        # 2. check every resolving aircraft's plan (all at once, on the cycle's picture)
        pic.plan_conf = self._conflicts(
            pic, [(i, rows_traj(self.agents[i], pic)) for i in resolvers]
        )
        # 3.-4. the engine, in index order, each aircraft seeing the plans adopted before it
        self.replanner.step(pic, resolvers)

    def _picture(
        self,
        t: float,
        idx: list[int],
        pos: dict[int, FloatArray],
        vel: dict[int, FloatArray],
        state_pairs: set[tuple[int, int]],
        P: FloatArray,
        V: FloatArray,
        R: FloatArray,
    ) -> _Picture:
        inflate = np.stack([-R, -R, R, R], axis=1)[:, None, :]
        lines = line_boxes(P, V, self.edges) + inflate
        boxes = lines.copy()
        pic = _Picture(self, t, idx, pos, vel, state_pairs, lines, boxes)
        if self.predict == "intent":
            for k, j in enumerate(idx):
                ag = self.agents[j]
                if ag.cooperative and not ag.straight:
                    pic.pred_traj[j] = pic.intent(j)
                    boxes[k] = swept_boxes(pic.pred_traj[j], self.edges) + inflate[k]
        return pic

    def _conflicts(
        self, pic: _Picture, rows: Sequence[tuple[int, Trajectory | None]]
    ) -> dict[int, dict[int, float]]:
        """For each row ``(i, trajectory from now)``, where ``None`` stands for the straight
        line of ``i``'s state: the aircraft ``i`` gives way to whose predicted motion that
        trajectory conflicts with, and when (s from now; 0 when the state screen of step 1
        answered). Exact."""
        out: dict[int, dict[int, float]] = {i: {} for i, _ in rows}
        ta: list[Trajectory] = []
        tb: list[Trajectory] = []
        sep: list[float] = []
        who: list[tuple[int, int]] = []
        cols = pic.idx
        for i, traj in rows:
            ri = self.agents[i].radius
            if traj is None:
                row_box = pic.lines[pic.col[i]]
            else:
                row_box = swept_boxes(traj, self.edges) + np.array([-ri, -ri, ri, ri])
            cb = pic.boxes
            ov = (
                (row_box[None, :, 0] <= cb[:, :, 2])
                & (cb[:, :, 0] <= row_box[None, :, 2])
                & (row_box[None, :, 1] <= cb[:, :, 3])
                & (cb[:, :, 1] <= row_box[None, :, 3])
            ).any(axis=1)
            for k in np.flatnonzero(ov).tolist():
                j = cols[k]
                if not self.gives_way(i, j):
                    continue
                if (
                    traj is None
                    and j not in pic.pred_traj
                    and i not in pic.changed
                    and j not in pic.changed
                ):  # both straight state lines of the cycle's start: step 1 answered
                    if ((i, j) if i < j else (j, i)) in pic.state_pairs:
                        out[i][j] = 0.0
                    continue
                ta.append(pic.line(i) if traj is None else traj)
                tb.append(pic.pred(j))
                sep.append(ri + self.agents[j].radius)
                who.append((i, j))
        if who:
            hit, t_in, _ = exact_pairs(ta, tb, np.array(sep), self.H)
            for (i, j), h, ti in zip(who, hit.tolist(), t_in.tolist(), strict=True):
                if h:
                    out[i][j] = ti
        return out

    def _zone_conflicts(self, pic: _Picture, i: int, traj: Trajectory | None) -> list[int]:
        """Zones (indices) that ``traj`` (``None``: ``i``'s state line) enters within the
        look-ahead, exactly (:func:`~ptcot_opt.verify`)."""
        ag = self.agents[i]
        near = self._near_zones(pic.pos[i], ag.radius)
        if not near:
            return []
        own = Aircraft(tuple(pic.pos[i]), tuple(pic.vel[i]), ag.radius)
        sit = Situation(own, (), [self.zones[k] for k in near], horizon=self.H)
        cert = verify(pic.line(i) if traj is None else traj, sit)
        return [near[h.index] for h in cert.hazards if h.violations]

    def _near_zones(self, p: FloatArray, radius: float) -> list[int]:
        """Zones an aircraft could reach within the look-ahead (at its fastest allowed speed;
        by the zones' bounding circles)."""
        out = []
        for k, ((cx, cy), rz) in enumerate(self.zone_circles):
            margin = self.zones[k].margin
            if math.hypot(p[0] - cx, p[1] - cy) - rz - margin - radius < self.reach:
                out.append(k)
        return out

    def _past_conflicts(self, pic: _Picture, ag: Agent) -> bool:
        """BlueSky's resumenav rule: drop each resolution pair whose aircraft has left, or that
        has passed its closest approach (relative position and velocity point apart) out of a
        loss of separation; true when none is left."""
        p, v = pic.pos[ag.index], pic.vel[ag.index]
        for j in sorted(ag.resolving):
            other = self.agents[j]
            if not other.active:
                ag.resolving.discard(j)
                continue
            dp = pic.pos[j] - p
            dv = pic.vel[j] - v
            past_cpa = float(dp @ dv) > 0.0
            los = float(np.hypot(*dp)) < ag.radius + other.radius
            if past_cpa and not los:
                ag.resolving.discard(j)
        return not ag.resolving

    def _resume_route(self, pic: _Picture, ag: Agent) -> Trajectory:
        """The resume step: direct to the goal at cruise speed, from the current state."""
        i = ag.index
        return direct_to(pic.pos[i], pic.vel[i], ag.goal, ag.cruise, ag.limits.a_along)

    def _situation(
        self, pic: _Picture, ag: Agent, against: Sequence[int], zones: Sequence[Zone]
    ) -> Situation:
        """``ag``'s situation now: ``against``'s predicted motion and ``zones``, over
        the planning horizon, with the policy's margin (BlueSky's RFACH: plan with the margin,
        check without it). Raises :class:`ScenarioError` when it cannot be built."""
        i = ag.index
        p, v = pic.pos[i], pic.vel[i]
        intruders: list[Aircraft | Traffic] = []
        for j in against:
            other = self.agents[j]
            if j in pic.pred_traj:
                intruders.append(Traffic(pic.pred_traj[j], other.radius, other.name))
            else:
                intruders.append(
                    Aircraft(tuple(pic.pos[j]), tuple(pic.vel[j]), other.radius, name=other.name)
                )
        own = Aircraft(tuple(p), tuple(v), ag.radius, name=ag.name)
        label = f"{ag.name}@{pic.t:g}"
        limits = ag.limits
        margin = self.policy.margin(2.0 * ag.radius, ag.method)
        if margin > 0.0:
            limits = limits.replace(margin=max(limits.margin, margin))
        if len(intruders) == 1 and isinstance(intruders[0], Aircraft) and not zones:
            return Encounter(own, intruders[0], self.Hp, limits, name=label)
        return Situation(own, intruders, zones, horizon=self.Hp, limits=limits, name=label)

    def _replan(self, pic: _Picture, ag: Agent, against: set[int]) -> Trajectory | None:
        """Plan with ``avoid()`` against ``against`` (which grows by the aircraft a plan is
        found in conflict with: :meth:`Replanner.resolve`); the trajectory to fly, or ``None``
        to keep the current plan. Every attempt is recorded."""
        i = ag.index
        flying = ag.mode == AVOID and not ag.straight
        zones = [self.zones[k] for k in self._near_zones(pic.pos[i], ag.radius)]

        def build(who: frozenset[Any]) -> Any:
            sit = self._situation(pic, ag, sorted(who), zones)
            return lambda _method: (sit, None)

        def check(plan: Any) -> frozenset[int]:
            return frozenset(self._conflicts(pic, [(i, plan.trajectory)])[i])

        def record(a: Any) -> None:
            self._record(
                pic.t, ag, a.method, a.status, a.adopted, a.wall_s, sorted(a.against),
                len(zones), a.message,
            )  # fmt: skip

        try:
            outcome = self.replanner.resolve(
                frozenset(against),
                build,
                check=check if self.policy.rounds else None,
                record=record,
                method=ag.method,
                warm=pic.intent(i) if flying else None,
                current=pic.intent(i),
            )
        except ScenarioError as exc:
            self._record(
                pic.t, ag, ag.method, "solver-error", False, 0.0, sorted(against), 0,
                f"cannot build the situation: {exc}",
            )  # fmt: skip
            return None
        if outcome.flown is None:
            return None
        against |= outcome.flown.against
        plan = outcome.plan
        return None if plan is None else plan.trajectory

    def _record(
        self,
        t: float,
        ag: Agent,
        method: str,
        status: str,
        adopted: bool,
        dt: float,
        against: list[int],
        zones: int,
        message: str,
    ) -> None:
        self.plans.append(
            PlanRecord(t, ag.index, method, status, adopted, dt, tuple(against), zones, message)
        )
        others = " ".join(self.agents[j].name for j in against)
        self.events.append(
            SimEvent(
                t,
                "replan",
                ag.name,
                others,
                status,
                dt,
                ("flown" if adopted else "kept the current plan") + f": {message}",
            )
        )

    # ----------------------------------------------------------------- flying
    def advance(self, t: float, t_next: float) -> None:
        """Fly every active aircraft to ``t_next``; arrivals leave at their exact time."""
        dt = t_next - t
        for ag in self.agents:
            if not ag.active:
                continue
            p, _ = ag.state(t)
            gap = float(np.hypot(*(ag.goal - p))) - ag.radius
            if gap > ag.speed_bound(t, t_next) * dt:
                self.aircraft_seconds += dt
                continue
            tau = first_within(ag.intent(t), ag.goal, ag.radius, dt)
            if math.isfinite(tau):
                ag.leave(t + tau, arrived=True)
                self.aircraft_seconds += tau
                self.events.append(SimEvent(t + tau, "arrival", ag.name))
            else:
                self.aircraft_seconds += dt


def rows_traj(ag: Agent, pic: _Picture) -> Trajectory | None:
    """A row of :meth:`_Loop._conflicts` for ``ag``'s current plan (``None``: its state line)."""
    return None if ag.straight else pic.intent(ag.index)


def _line(p: FloatArray, v: FloatArray, name: str) -> Trajectory:
    return Trajectory(
        np.array([0.0, math.inf]),
        np.asarray(p, float)[None, :],
        np.asarray(v, float)[None, :],
        np.zeros((1, 2)),
        name=name,
    )


# --------------------------------------------------------------------------- entry point
def simulate(
    scenario: SimScenario,
    method: str = "thesis",
    *,
    options: Mapping[str, Any] | None = None,
    cd_dt: float = 1.0,
    lookahead: float = 300.0,
    plan_horizon: float | None = None,
    duration: float | None = None,
    predict: str = "state",
    cooperation: str | None = None,
    retry_dt: float = 5.0,
    replan_dt: float = 0.0,
    warm_replan: bool = True,
    resofach: float | None = None,
    fallback: Sequence[str] | str | None = (),
    rounds: int = 0,
    progress: bool = False,
) -> SimResult:
    """Fly ``scenario`` in closed loop with ``method`` (see the module docstring).

    Parameters
    ----------
    scenario : the traffic (:mod:`ptcot_opt.sim.scenario`).
    method : the planner of every aircraft whose own ``method`` is unset; ``"none"`` flies
        every such aircraft along its route without resolution.
    options : planner options for ``method`` (``time_limit``...), checked before the run.
    cd_dt : the detection and resolution period (s).
    lookahead : the detection look-ahead (s): conflicts, and the checks of plans and routes.
    plan_horizon : the horizon of the situations planners get (s); default ``lookahead +
        60``. Longer than the look-ahead, so that a plan that resolves a conflict only until its
        horizon (an optimiser's minimal change) is not invalidated by the next cycle's check,
        one second further on.
    duration : simulated seconds; default: until every aircraft has arrived, at most
        :data:`MAX_DURATION`.
    predict : ``"state"`` or ``"intent"`` (how the others' motion is predicted).
    cooperation : ``"all"`` or ``"priority"`` (who manoeuvres in a pair); default None: each
        aircraft's method's :func:`~ptcot_opt.sim.replan.default_cooperation` (priority for
        nlp-heading, nlp-path and scp-path, all for the others).
    retry_dt : after a plan that is not flown, the aircraft tries again against the same
        aircraft only after this many seconds (s; a change in whom it must avoid retries at
        once). ``retry_dt=cd_dt`` retries every cycle.
    replan_dt : an aircraft flying a planner's plan keeps it at least this long (s) before it
        may replan (default 0: it replans at any cycle its plan stops clearing). A longer hold
        trades reaction for compute when an expensive planner would replan every cycle.
    warm_replan : an aircraft that replans while it flies a planner's plan starts its
        planner from that plan, and stops there when it certifies (``guess=`` the plan from
        now, ``search="local"``: a receding-horizon replan), for the methods that take a guess
        (nlp-heading, nlp-path, scp-path) unless ``options`` set ``guess`` or ``search``;
        otherwise, or when that local solve certifies nothing, the full search (False: always
        the full search).
    resofach : BlueSky's resolution factor RFACH: planners plan with a margin of at least
        ``(resofach - 1) 2 r`` (``r``: the own radius; ``2 r`` is the separation of two equal
        aircraft; the scenario's margin if larger), while every check uses the separation
        itself, so a plan keeps
        clearing as the picture moves a little (hysteresis). Default ``None``: each
        aircraft's method's :func:`default_resofach` (1.1 for nlp-heading, nlp-path and
        scp-path, 1.0 for the others; BlueSky's default configuration uses 1.05).
    fallback : the methods an aircraft tries in turn, each with its default options, when its
        method gives nothing to fly (:attr:`~ptcot_opt.sim.replan.Policy.fallback`, the
        BlueSky plugin's rule): a sequence of names, or text joined by ``+`` or ``,``;
        ``"auto"`` (or None) is the plugin's default chain (nlp-heading then mvp for nlp-path
        and scp-path); default ``()``: none.
    rounds : a plan that would be flown is first checked exactly against the predicted motion
        of every aircraft the own one gives way to over the look-ahead; one in conflict with
        aircraft it was not planned against is never flown, and is made again with them, at
        most ``rounds`` times (:attr:`~ptcot_opt.sim.replan.Policy.rounds`; 0, the default:
        no such check, a plan is flown when it clears the aircraft it was planned against).
    progress : a tqdm bar on stderr.
    """
    if not isinstance(scenario, SimScenario):
        raise ScenarioError(f"scenario: expected a SimScenario, got {type(scenario).__name__}")
    if not isinstance(method, str) or not method:
        raise FormulationError(f"method: expected a method name, got {method!r}")
    cd = val.positive_float(cd_dt, "cd_dt")
    H = val.positive_float(lookahead, "lookahead")
    Hp = (
        H + PLAN_MARGIN
        if plan_horizon is None
        else val.positive_float(plan_horizon, "plan_horizon")
    )
    if Hp < H:
        raise ScenarioError(f"plan_horizon: must be >= lookahead ({H:g} s), got {Hp:g}")
    if duration is None:
        t_max = MAX_DURATION
    else:
        t_max = val.positive_float(duration, "duration")
        val.at_most(t_max, val.MAX_HORIZON, "duration", "s")
    val.steps(t_max, cd, scenario.n, dt_field="cd_dt", duration_field="duration")
    pred = _check_choice(predict, PREDICT, "predict")
    coop = None if cooperation is None else _check_choice(cooperation, COOPERATION, "cooperation")
    retry = val.nonnegative_float(retry_dt, "retry_dt")
    hold = val.nonnegative_float(replan_dt, "replan_dt")
    if not isinstance(warm_replan, (bool, np.bool_)):
        raise ScenarioError(f"warm_replan: expected True or False, got {warm_replan!r}")
    rfach = None if resofach is None else val.positive_float(resofach, "resofach")
    if rfach is not None and rfach < 1.0:
        raise ScenarioError(f"resofach: must be >= 1 (a separation factor), got {rfach:g}")
    opts = dict(options or {})
    for m in sorted(set(scenario.methods(method)) - {NONE}):
        planner = get_planner(m)  # an unknown method lists the valid ones
        check_options(planner, opts if m == method else {})
    if method == NONE and opts:
        raise FormulationError(f"{sorted(opts)[0]}: method 'none' takes no options")
    policy = Policy(
        method=method,
        options=opts,
        fallback=parse_fallback(fallback),
        resofach=rfach,
        hold=hold,
        retry=retry,
        warm=bool(warm_replan),
        intent=pred == "intent",
        cooperation=coop,
        fly_clearer=True,
        rounds=rounds,
    ).checked()
    chain = policy.fallback
    chains = {f for m in set(scenario.methods(method)) - {NONE} for f in policy.fallbacks(m)}
    warmup = _warm_up(scenario, method, opts, sorted(chains))
    loop = _Loop(
        scenario, policy, cd_dt=cd, lookahead=H, plan_horizon=Hp, t_max=t_max, progress=progress
    )
    w0 = time.perf_counter()
    t_end, cycles = loop.run()
    wall = time.perf_counter() - w0
    settings = {
        "cd_dt": cd,
        "lookahead": H,
        "plan_horizon": Hp,
        "duration": duration,
        "predict": pred,
        "cooperation": coop,
        "cooperation_used": {
            m: policy.cooperation_for(m) for m in sorted(set(scenario.methods(method)))
        },
        "retry_dt": retry,
        "replan_dt": hold,
        "warm_replan": bool(warm_replan),
        "resofach": rfach,
        "fallback": None if chain is None else list(chain),
        "rounds": policy.rounds,
        "resofach_used": {
            m: default_resofach(m) if rfach is None else rfach
            for m in sorted(set(scenario.methods(method)))
        },
    }
    return SimResult(
        scenario=scenario,
        method=method,
        options=opts,
        settings=settings,
        tracks=[a.segments() for a in loop.agents],
        t_leave=np.array([a.t_leave for a in loop.agents]),
        arrived=np.array([a.arrived for a in loop.agents]),
        duration=float(t_end),
        conflicts=loop.conflicts,
        plans=loop.plans,
        events=sorted(loop.events, key=lambda e: e.t),
        cycles=cycles,
        wall_s=wall,
        compute_s=loop.compute_s,
        aircraft_seconds=loop.aircraft_seconds,
        extra={
            "aircraft_cycles": loop.aircraft_cycles,
            "warmup_s": warmup,
            "interrupted": loop.interrupted,
        },
    )


def _warm_up(
    scenario: SimScenario, method: str, options: Mapping[str, Any], fallback: Sequence[str] = ()
) -> float:
    """Plan once per method (and fallback method) on a fixed crossing before the run, so that
    one-off costs (importing BlueSky, building a solver) do not count as the first plan's
    compute time. Returns the seconds it took."""
    t0 = time.perf_counter()
    enc = Encounter(
        Aircraft((-10_000.0, 0.0), (100.0, 0.0), 1000.0),
        Aircraft((0.0, -10_000.0), (0.0, 100.0), 1000.0),
        300.0,
    )
    for m in sorted((set(scenario.methods(method)) | set(fallback)) - {NONE}):
        try:
            avoid(enc, m, **(options if m == method else {}))
        except (FormulationError, BackendNotFound):
            raise
        except PtcotError:  # the run records a planner's failures; the warm-up ignores them
            pass
    return time.perf_counter() - t0
