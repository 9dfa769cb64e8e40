"""Aircraft states and piecewise constant-acceleration trajectories (SI units).

Conventions
-----------
* Positions in metres, velocities in m/s, accelerations in m/s², times in seconds from the
  encounter's first instant (t = 0).
* Headings follow the thesis: degrees counter-clockwise from the +x axis, so 0° is east and
  -90° is south. The compass-track convention of DAIDALUS and BlueSky (degrees clockwise from
  north, +y) is available through :func:`heading_to_track` and :func:`track_to_heading`.

>>> heading_to_track(-90.0)
180.0
>>> track_to_heading(90.0)
0.0
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Annotated, Any

import numpy as np
from numpy.typing import ArrayLike

from . import _validation as val
from ._types import FloatArray
from .exceptions import ScenarioError
from .geometry import wrap_deg

__all__ = [
    "TURN_PIECE",
    "Aircraft",
    "Segment",
    "Trajectory",
    "heading_to_track",
    "target_trajectory",
    "track_to_heading",
    "velocity_from_heading",
    "velocity_from_track",
]

Metres = Annotated[float, "m"]
MetresPerSecond = Annotated[float, "m/s"]
Seconds = Annotated[float, "s"]
Degrees = Annotated[float, "deg"]
Vec2 = tuple[float, float]


def heading_to_track(heading_deg: Degrees) -> Degrees:
    """Thesis heading (deg CCW from +x) to compass track (deg CW from north), in [0, 360).

    >>> heading_to_track(0.0), heading_to_track(90.0), heading_to_track(180.0)
    (90.0, 0.0, 270.0)
    """
    out = math.fmod(90.0 - float(heading_deg), 360.0)
    if out < 0.0:
        out += 360.0
    return out + 0.0


def track_to_heading(track_deg: Degrees) -> Degrees:
    """Compass track (deg CW from north) to thesis heading (deg CCW from +x), in (-180, 180].

    >>> track_to_heading(180.0), track_to_heading(270.0)
    (-90.0, 180.0)
    """
    return wrap_deg(90.0 - float(track_deg))


def velocity_from_heading(speed: MetresPerSecond, heading_deg: Degrees) -> Vec2:
    """Velocity vector of ``speed`` m/s along a thesis heading."""
    h = math.radians(heading_deg)
    return (speed * math.cos(h), speed * math.sin(h))


def velocity_from_track(speed: MetresPerSecond, track_deg: Degrees) -> Vec2:
    """Velocity vector of ``speed`` m/s along a compass track (x east, y north)."""
    return velocity_from_heading(speed, track_to_heading(track_deg))


@dataclass(frozen=True, slots=True)
class Aircraft:
    """An aircraft's state at t = 0 and its protective (safety boundary) circle.

    Parameters
    ----------
    position : (x, y) in m.
    velocity : (vx, vy) in m/s.
    radius : radius of the protective circle in m (> 0); the thesis's r_U or r_T.
    acceleration : (ax, ay) in m/s², constant (thesis eq. 3.13-3.14). Default (0, 0).
    name : a label used in tables and figures.
    """

    position: Vec2
    velocity: Vec2
    radius: Metres
    acceleration: Vec2 = (0.0, 0.0)
    name: str = ""

    def __post_init__(self) -> None:
        prefix = f"{self.name}." if self.name else ""
        object.__setattr__(self, "position", val.vec2(self.position, prefix + "position"))
        object.__setattr__(self, "velocity", val.vec2(self.velocity, prefix + "velocity"))
        object.__setattr__(
            self, "acceleration", val.vec2(self.acceleration, prefix + "acceleration")
        )
        object.__setattr__(self, "radius", val.positive_float(self.radius, prefix + "radius"))
        if not isinstance(self.name, str):
            raise ScenarioError(f"name: expected a string, got {self.name!r}")

    @classmethod
    def from_heading(
        cls,
        position: ArrayLike,
        speed: MetresPerSecond,
        heading_deg: Degrees,
        radius: Metres,
        acceleration: ArrayLike = (0.0, 0.0),
        name: str = "",
        *,
        along_track_acceleration: float | None = None,
    ) -> Aircraft:
        """Build from speed and thesis heading (degrees CCW from +x; -90° is south).

        ``along_track_acceleration`` (m/s²), if given, replaces ``acceleration`` by an
        acceleration along the heading.
        """
        speed = val.nonnegative_float(speed, "speed")
        heading_deg = val.finite_float(heading_deg, "heading_deg")
        vel = velocity_from_heading(speed, heading_deg)
        if along_track_acceleration is not None:
            acc = val.finite_float(along_track_acceleration, "along_track_acceleration")
            acceleration = velocity_from_heading(acc, heading_deg)
        return cls(
            position=val.vec2(position, "position"),
            velocity=vel,
            radius=radius,
            acceleration=val.vec2(acceleration, "acceleration"),
            name=name,
        )

    @classmethod
    def from_track(
        cls,
        position: ArrayLike,
        speed: MetresPerSecond,
        track_deg: Degrees,
        radius: Metres,
        acceleration: ArrayLike = (0.0, 0.0),
        name: str = "",
    ) -> Aircraft:
        """Build from ground speed and compass track (degrees clockwise from north)."""
        track_deg = val.finite_float(track_deg, "track_deg")
        return cls.from_heading(
            position, speed, track_to_heading(track_deg), radius, acceleration, name
        )

    @property
    def p(self) -> FloatArray:
        """Position as a numpy array (m)."""
        return np.array(self.position)

    @property
    def v(self) -> FloatArray:
        """Velocity as a numpy array (m/s)."""
        return np.array(self.velocity)

    @property
    def a(self) -> FloatArray:
        """Acceleration as a numpy array (m/s²)."""
        return np.array(self.acceleration)

    @property
    def speed(self) -> MetresPerSecond:
        return math.hypot(*self.velocity)

    @property
    def heading_deg(self) -> Degrees:
        """Thesis heading of the velocity, degrees CCW from +x in (-180, 180]."""
        return wrap_deg(math.degrees(math.atan2(self.velocity[1], self.velocity[0])))

    @property
    def track_deg(self) -> Degrees:
        """Compass track of the velocity, degrees CW from north in [0, 360)."""
        return heading_to_track(self.heading_deg)

    def state_at(self, t: float) -> tuple[FloatArray, FloatArray]:
        """Position and velocity at time ``t`` under constant acceleration (eq. 3.13)."""
        return (self.p + self.v * t + 0.5 * self.a * t * t, self.v + self.a * t)

    def replace(self, **changes: Any) -> Aircraft:
        """A copy with some fields changed (validated again)."""
        fields: dict[str, Any] = {
            "position": self.position,
            "velocity": self.velocity,
            "radius": self.radius,
            "acceleration": self.acceleration,
            "name": self.name,
        }
        fields.update(changes)
        return Aircraft(**fields)


@dataclass(frozen=True, slots=True)
class Segment:
    """One constant-acceleration piece on ``[t0, t1]`` (``t1`` may be ``inf`` for the last).

    ``position(t) = p0 + v0 (t - t0) + a (t - t0)² / 2``.
    """

    t0: Seconds
    t1: Seconds
    p0: Vec2
    v0: Vec2
    a: Vec2 = (0.0, 0.0)

    @property
    def duration(self) -> Seconds:
        return self.t1 - self.t0

    def end(self) -> tuple[FloatArray, FloatArray]:
        """Position and velocity at ``t1`` (finite segments only)."""
        dt = self.t1 - self.t0
        p0, v0, a = np.array(self.p0), np.array(self.v0), np.array(self.a)
        return p0 + v0 * dt + 0.5 * a * dt * dt, v0 + a * dt


def _as_times(t: ArrayLike) -> tuple[FloatArray, bool]:
    arr = val.numbers_array(t, "t")
    scalar = arr.ndim == 0
    arr = np.atleast_1d(arr)
    if arr.ndim != 1:
        raise ScenarioError(f"t: expected a scalar or a 1-d array of times, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ScenarioError("t: times must be finite")
    if np.any(arr < 0.0):
        raise ScenarioError(f"t: times must be >= 0, got min {arr.min()}")
    return arr, scalar


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A trajectory made of constant-acceleration segments, continuous in position.

    Stored as arrays: breakpoints ``t`` (k + 1,) starting at 0 and strictly increasing (the last
    may be ``inf``), and per segment the start position ``p`` (k, 2), start velocity ``v`` (k, 2)
    and acceleration ``a`` (k, 2). After a finite last breakpoint the aircraft keeps its last
    velocity (a constant-velocity tail), so ``position(t)`` is defined for every ``t >= 0``.

    Use the builders: :meth:`from_aircraft`, :meth:`from_segments`, :meth:`from_waypoints`,
    :meth:`from_controls`.
    """

    t: FloatArray
    p: FloatArray
    v: FloatArray
    a: FloatArray
    name: str = field(default="")

    def __post_init__(self) -> None:
        t = val.numbers_array(self.t, "t")
        if t.ndim != 1 or t.size < 2:
            raise ScenarioError("t: a trajectory needs at least one segment (two breakpoints)")
        if not isinstance(self.name, str):
            raise ScenarioError(f"name: expected a string, got {self.name!r}")
        k = t.size - 1
        p = val.array(self.p, "p", (k, 2))
        v = val.array(self.v, "v", (k, 2))
        a = val.array(self.a, "a", (k, 2))
        if np.any(np.isnan(t)) or np.any(np.isinf(t[:-1])):
            raise ScenarioError("t: breakpoints must be finite (only the last may be inf)")
        if t[0] != 0.0:
            raise ScenarioError(f"t: a trajectory starts at t = 0, got t[0] = {t[0]}")
        if np.any(np.diff(t) <= 0.0):
            raise ScenarioError("t: breakpoints must be strictly increasing")
        if k > 1:
            dt = np.diff(t[:-1])[:, None]
            end = p[:-1] + v[:-1] * dt + 0.5 * a[:-1] * dt * dt
            scale = 1.0 + np.abs(p[1:]).max() + np.abs(v[:-1] * dt).max()
            gap = np.abs(end - p[1:]).max()
            if gap > 1e-7 * scale:
                raise ScenarioError(f"p: segments must join in position (largest gap {gap:.3g} m)")
        for name, arr in (("t", t), ("p", p), ("v", v), ("a", a)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    # ----------------------------------------------------------------- builders
    @classmethod
    def from_aircraft(cls, ac: Aircraft, duration: float | None = None) -> Trajectory:
        """The straight constant-acceleration flight of ``ac`` (thesis eq. 3.13).

        With the default ``duration=None`` the acceleration lasts forever (one unbounded
        segment), which is the thesis's model of the whole frame.
        """
        end = math.inf if duration is None else val.positive_float(duration, "duration")
        return cls(
            t=np.array([0.0, end]),
            p=np.array([ac.position]),
            v=np.array([ac.velocity]),
            a=np.array([ac.acceleration]),
            name=ac.name,
        )

    @classmethod
    def from_segments(cls, segments: Sequence[Segment], name: str = "") -> Trajectory:
        """Join segments; each must start where the previous one ends (in time and space)."""
        if not segments:
            raise ScenarioError("segments: need at least one segment")
        t = [segments[0].t0]
        for i, seg in enumerate(segments):
            if seg.t0 != t[-1]:
                raise ScenarioError(f"segments[{i}].t0: must equal the previous t1 = {t[-1]}")
            t.append(seg.t1)
        return cls(
            t=np.array(t, dtype=float),
            p=np.array([s.p0 for s in segments], dtype=float),
            v=np.array([s.v0 for s in segments], dtype=float),
            a=np.array([s.a for s in segments], dtype=float),
            name=name,
        )

    @classmethod
    def from_waypoints(cls, points: ArrayLike, speed: float, *, name: str = "") -> Trajectory:
        """Fly straight legs through ``points`` at constant ``speed`` (instantaneous turns).

        The flight starts at the first point at t = 0 and continues past the last point with the
        last leg's velocity. Coincident consecutive points are dropped.
        """
        pts = val.array(points, "points", (None, 2))
        speed = val.positive_float(speed, "speed")
        if pts.shape[0] < 2:
            raise ScenarioError("points: need at least two waypoints")
        legs = np.diff(pts, axis=0)
        length = np.hypot(legs[:, 0], legs[:, 1])
        keep = length > 1e-9 * (1.0 + np.abs(pts).max())
        if not np.any(keep):
            raise ScenarioError("points: all waypoints coincide")
        legs, length = legs[keep], length[keep]
        starts = np.vstack([pts[:1], pts[:1] + np.cumsum(legs, axis=0)[:-1]])
        dur = length / speed
        t = np.concatenate([[0.0], np.cumsum(dur)])
        v = legs / dur[:, None]
        return cls(t=t, p=starts, v=v, a=np.zeros_like(v), name=name)

    @classmethod
    def from_controls(
        cls, p0: ArrayLike, v0: ArrayLike, t: ArrayLike, a: ArrayLike, *, name: str = ""
    ) -> Trajectory:
        """Integrate piecewise-constant accelerations ``a[k]`` on ``[t[k], t[k+1]]`` exactly."""
        tt = val.array(t, "t", (None,))
        aa = val.array(a, "a", (tt.size - 1, 2))
        pos = np.array(val.vec2(p0, "p0"))
        vel = np.array(val.vec2(v0, "v0"))
        dt = np.diff(tt)
        if np.any(dt <= 0.0):
            raise ScenarioError("t: breakpoints must be strictly increasing")
        # closed-form prefix sums: v_k = v0 + sum a_j dt_j; p_k = p0 + sum (v_j dt_j + a_j dt_j²/2)
        dv = aa * dt[:, None]
        v = vel + np.vstack([np.zeros(2), np.cumsum(dv, axis=0)[:-1]])
        dp = v * dt[:, None] + 0.5 * aa * (dt * dt)[:, None]
        p = pos + np.vstack([np.zeros(2), np.cumsum(dp, axis=0)[:-1]])
        return cls(t=tt, p=p, v=v, a=aa, name=name)

    # ----------------------------------------------------------------- queries
    @property
    def n_segments(self) -> int:
        return int(self.t.size - 1)

    @property
    def t_end(self) -> float:
        """The last breakpoint (``inf`` if the last segment never ends)."""
        return float(self.t[-1])

    @property
    def segments(self) -> tuple[Segment, ...]:
        return tuple(
            Segment(
                float(self.t[i]),
                float(self.t[i + 1]),
                tuple(self.p[i]),
                tuple(self.v[i]),
                tuple(self.a[i]),
            )
            for i in range(self.n_segments)
        )

    @property
    def waypoints(self) -> FloatArray:
        """Positions at every finite breakpoint, shape (m, 2)."""
        finite = self.t[np.isfinite(self.t)]
        return self.position(finite)

    def end_state(self) -> tuple[FloatArray, FloatArray]:
        """Position and velocity at the last finite breakpoint (or at the last segment start)."""
        if math.isinf(self.t_end):
            return self.p[-1].copy(), self.v[-1].copy()
        dt = self.t[-1] - self.t[-2]
        return (
            self.p[-1] + self.v[-1] * dt + 0.5 * self.a[-1] * dt * dt,
            self.v[-1] + self.a[-1] * dt,
        )

    def after(self, t0: float) -> Trajectory:
        """The same motion from ``t0`` on, re-timed so that its t = 0 is ``t0``: the rest of a
        plan being flown (the closed loop's intents, the BlueSky plugin's replans).

        >>> tr = Trajectory.from_controls((0, 0), (100, 0), [0, 10, 20], [[0, 1], [0, -1]])
        >>> rest = tr.after(5.0)
        >>> bool(np.allclose(rest.position([0.0, 10.0]), tr.position([5.0, 15.0])))
        True
        """
        if t0 <= 0.0:
            return self
        end = self.t_end
        if t0 >= end:  # the constant-velocity tail
            p, v = self.end_state()
            dt = t0 - end
            return Trajectory(
                np.array([0.0, math.inf]), (p + v * dt)[None, :], v[None, :], np.zeros((1, 2)),
                name=self.name,
            )  # fmt: skip
        starts = np.concatenate([[t0], self.t[(self.t > t0) & (self.t < end)]])
        t = np.concatenate([starts - t0, [end - t0]])
        k = np.clip(np.searchsorted(self.t, starts, side="right") - 1, 0, self.t.size - 2)
        p0, v0, a = self.p[k], self.v[k], self.a[k]
        dt = (starts - self.t[k])[:, None]
        return Trajectory(t, p0 + v0 * dt + 0.5 * a * dt * dt, v0 + a * dt, a, name=self.name)

    def _locate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Per time: start position, start velocity, acceleration and elapsed time of its piece."""
        idx = np.searchsorted(self.t, t, side="right") - 1
        idx = np.clip(idx, 0, self.n_segments - 1)
        tail = t >= self.t[-1]  # the tail starts at the last finite breakpoint (right-continuous)
        p0, v0, a = self.p[idx], self.v[idx], self.a[idx].copy()
        dt = t - self.t[idx]
        if np.any(tail):  # constant-velocity tail after the last finite breakpoint
            pe, ve = self.end_state()
            p0 = p0.copy()
            v0 = v0.copy()
            p0[tail], v0[tail], a[tail] = pe, ve, 0.0
            dt = np.where(tail, t - self.t[-1], dt)
        return p0, v0, a, dt

    def position(self, t: ArrayLike) -> FloatArray:
        """Position at time(s) ``t >= 0``: shape (2,) for a scalar, (m, 2) for an array."""
        tt, scalar = _as_times(t)
        p0, v0, a, dt = self._locate(tt)
        out = p0 + v0 * dt[:, None] + 0.5 * a * (dt * dt)[:, None]
        return out[0] if scalar else out

    def velocity(self, t: ArrayLike) -> FloatArray:
        """Velocity at time(s) ``t >= 0`` (right-continuous at breakpoints)."""
        tt, scalar = _as_times(t)
        _, v0, a, dt = self._locate(tt)
        out = v0 + a * dt[:, None]
        return out[0] if scalar else out

    def acceleration(self, t: ArrayLike) -> FloatArray:
        """Acceleration at time(s) ``t >= 0`` (right-continuous; zero in the tail)."""
        tt, scalar = _as_times(t)
        _, _, a, _ = self._locate(tt)
        return a[0] if scalar else a

    def windows(self, horizon: float) -> FloatArray:
        """Breakpoints inside ``[0, horizon]``, with 0 and ``horizon`` included."""
        inner = self.t[(self.t > 0.0) & (self.t < horizon)]
        return np.concatenate([[0.0], inner, [horizon]])

    def length(self, t0: float = 0.0, t1: float | None = None, *, n: int = 64) -> float:
        """Path length flown on ``[t0, t1]`` (exact for straight pieces, Gauss-Legendre else)."""
        if t1 is None:
            t1 = self.t_end if math.isfinite(self.t_end) else t0
        bps = np.concatenate([[t0], self.t[(self.t > t0) & (self.t < t1)], [t1]])
        x, w = np.polynomial.legendre.leggauss(n)
        total = 0.0
        for lo, hi in itertools.pairwise(bps):
            if hi <= lo:
                continue
            ts = 0.5 * (hi - lo) * x + 0.5 * (hi + lo)
            sp = np.hypot(*self.velocity(ts).T)
            total += 0.5 * (hi - lo) * float(w @ sp)
        return total

    def __repr__(self) -> str:
        return f"Trajectory({self.n_segments} segments, t_end={self.t_end:g}, name={self.name!r})"


#: Longest piece (s) of a turn cut into constant-acceleration pieces (:func:`target_trajectory`).
TURN_PIECE = 2.0


def target_trajectory(
    p: ArrayLike,
    v: ArrayLike,
    turn_deg: float,
    speed_target: float,
    turn_rate: float,
    ax_max: float,
    *,
    name: str = "",
) -> Trajectory:
    """How BlueSky's kinematics fly a track and speed command, in a plane: from position ``p``
    and plane velocity ``v``, turn by ``turn_deg`` (compass sense: > 0 clockwise, i.e. to the
    right) at ``turn_rate`` (rad/s, at the current speed; BlueSky's rate follows the speed,
    ``ω V = g tan φ``, so the lateral acceleration is constant), reach ``speed_target`` at
    ``ax_max`` (m/s²) at the same time, then fly straight.

    The turn is cut into pieces of at most :data:`TURN_PIECE` seconds, each at the constant
    acceleration of its chord in velocity space, ``(v(t_{k+1}) - v(t_k)) / h`` with ``v`` the
    exact velocity of the arc at the breakpoints: the velocity is exact at every breakpoint
    (so the straight tail flies exactly the commanded track and speed), and the chord is
    never longer than the arc's acceleration, so the bounds hold. Inside a piece the chord's
    velocity falls short of the arc's by at most ``V (ωh)² / 8``, so the position lags the
    arc by at most ``V ω² h³ / 12`` per piece and ``V Δψ ω h² / 12`` over a turn of ``Δψ``
    (0.4 m for a 56° turn at an airliner's 1°/s and 262 m/s), and no more after it.
    Used for the plugin's ``"target"`` prediction (:mod:`ptcot_opt.peers.prediction`) and
    for MVP's ``realise="turn"``."""
    p0 = np.asarray(p, dtype=float)
    v0 = np.asarray(v, dtype=float)
    V0 = float(np.hypot(*v0))
    dpsi = -math.radians(float(turn_deg))  # plane angles are counter-clockwise
    lat_acc = turn_rate * V0  # g tan(bank): constant along the turn
    dv = float(speed_target) - V0
    t_spd = abs(dv) / ax_max if ax_max > 0.0 else 0.0
    a_long = math.copysign(ax_max, dv) if t_spd > 0.0 else 0.0
    if V0 <= 1e-9:
        return Trajectory(np.array([0.0, math.inf]), p0[None], v0[None], np.zeros((1, 2)), name)

    def speed(t: float) -> float:
        return V0 + a_long * min(t, t_spd)

    # heading over time: dpsi/dt = sign * lat_acc / V(t), integrated exactly per speed phase
    sign = math.copysign(1.0, dpsi) if dpsi != 0.0 else 0.0

    def heading_gain(t: float) -> float:
        """|heading change| after t seconds of turning."""
        if lat_acc <= 0.0:
            return 0.0
        t1 = min(t, t_spd)
        if a_long != 0.0 and t1 > 0.0:
            g1 = lat_acc / a_long * math.log(speed(t1) / V0)
        else:
            g1 = lat_acc / V0 * t1
        return g1 + lat_acc / speed(t_spd) * max(t - t_spd, 0.0)

    # turn duration: the time at which the heading change reaches |dpsi|
    t_turn = 0.0
    if sign != 0.0 and lat_acc > 0.0:
        lo, hi = 0.0, 1.0
        while heading_gain(hi) < abs(dpsi):
            hi *= 2.0
            if hi > 1e6:
                break
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if heading_gain(mid) < abs(dpsi):
                lo = mid
            else:
                hi = mid
        t_turn = hi
    t_end = max(t_turn, t_spd)
    if t_end <= 0.0:
        return Trajectory(np.array([0.0, math.inf]), p0[None], v0[None], np.zeros((1, 2)), name)
    cuts = sorted({0.0, t_turn, t_spd, t_end})
    times: list[float] = [0.0]
    for a, b in itertools.pairwise(cuts):
        k = max(1, math.ceil((b - a) / TURN_PIECE))
        times.extend(a + (b - a) * (m + 1) / k for m in range(k))
    t = np.array(times)
    psi0 = math.atan2(v0[1], v0[0])
    psi = psi0 + sign * np.minimum([heading_gain(tk) for tk in t], abs(dpsi))
    psi[-1] = psi0 + dpsi  # both the turn and the speed change are over at t_end
    spd = np.array([speed(tk) for tk in t])
    spd[-1] = V0 + a_long * t_spd
    vel = spd[:, None] * np.column_stack([np.cos(psi), np.sin(psi)])
    acc = np.diff(vel, axis=0) / np.diff(t)[:, None]
    # after its last breakpoint a Trajectory keeps its last velocity: the straight tail
    return Trajectory.from_controls(p0, v0, t, acc, name=name)
