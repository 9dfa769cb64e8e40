r"""``nlp-heading`` and ``nlp-path``: optimal avoidance trajectories with CasADi (fatrop/IPOPT).

Both replace the thesis's fixed ±45° dog-leg (§4.2.2, eq. 4.5-4.9) by the smallest deviation
that keeps separation and respects the aircraft's limits. The written maths is in
``formulations/nlp-heading.md`` and ``formulations/nlp-path.md``; in short, on a uniform time
grid :math:`t_k = k\,\Delta t`, :math:`k = 0..N`, :math:`\Delta t = T/N` (``T`` the horizon),
in the nominal frame (origin at the own aircraft's start, :math:`x` along its nominal heading,
:math:`y` to its left) and in units of :math:`L = r_U + r_T` and :math:`L/V` (``V`` the nominal
speed):

.. math::

    \min\; w_{ct}\,\frac1N\sum_{k=1}^{N} y_k^2
        \;+\; w_{lag}\,\bigl(s_{nom}(T) - x_N\bigr)^2 \;+\; w_u\,\frac1N\sum_k u_k^2

subject to the exact dynamics of the flown trajectory between samples, the performance limits,
separation at every sample (the non-convex form of the thesis's eq. 3.17 condition)

.. math:: (x_k - x^T_k)^2 + (y_k - y^T_k)^2 \;\ge\; (r_U + r_T + m + \delta)^2,

(``m`` = ``Limits.margin``, :math:`\delta` the sampling margin, :math:`x^T_k` the intruder's own,
possibly accelerating, trajectory), and a return to the nominal path by ``T``: :math:`y_N = 0`
and the nominal heading. The along-track lag is free but penalised, or zero with
``fixed_arrival=True`` (``nlp-path`` only: at constant speed any deviation arrives late).

* **nlp-heading** (:class:`NLPHeading`): constant speed (as the thesis's position change), the
  headings :math:`\psi_k` on :math:`[t_k, t_{k+1}]` are the decisions; the path is a polyline
  that is exact for piecewise-constant heading. :math:`|\psi_{k} - \psi_{k-1}| \le
  \omega_{max}\Delta t` (``turn_rate_max=None`` lifts it: instantaneous turns, like for like with
  the thesis) and :math:`|\psi_k - \psi_{nom}| \le` ``max_heading_change``. Effort
  :math:`u_k = (\psi_k - \psi_{k-1}) / (\omega_{ref}\Delta t)`.
* **nlp-path** (:class:`NLPPath`): a point mass with piecewise-constant acceleration vectors
  :math:`a_k` (the flown trajectory is exactly :meth:`Trajectory.from_controls`), speed in
  :math:`[v_{min}, v_{max}]`, :math:`|a_k| \le a_{max}` and the turn rate
  :math:`|v \times a| / |v|^2 \le \omega_{max}` imposed *for every instant* of each segment by a
  sufficient smooth condition (see the formulation file). Effort :math:`u_k = |a_k| / a_{max}`.

Solving: each NLP is built once per (mode, grid, backend, solver options) with parameters and
``expand=True`` (:mod:`ptcot_opt.solvers.casadi`) and re-solved with new parameters. It
is written in stage-wise form (per stage ``k`` the state, then the control; per stage the
dynamics rows, then the path rows; see :class:`_Layout`), with the peak cross-track variable
carried as a state :math:`E_{k+1} = E_k` and, in nlp-heading, the previous heading as a state,
so that every row involves one stage only. The default backend ``"fatrop"`` exploits that
structure (a Riccati recursion instead of IPOPT's sparse MUMPS factorisation: 2-3x less time
per iteration on these problems); ``backend="ipopt"`` solves the same NLP with IPOPT. The
turn side is a discrete choice: both the ``thesis-position`` dog-leg (resampled) and its mirror
image about the nominal path are used as warm starts, both are solved, and the better
*certified* solution is returned. Certification is the exact piecewise PTCOT test
(:func:`~ptcot_opt.certify.verify`); a plan that loses separation between samples is
solved again with a larger sampling margin, and a plan that never certifies is ``uncertified``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...certify import Certificate, verify
from ...detection.single import detect
from ...exceptions import FormulationError, PtcotError
from ...kinematics import Trajectory
from ...planning import (
    DEFAULT_TIME_LIMIT,
    Deadline,
    Encounter,
    Limits,
    Manoeuvre,
    NoManoeuvre,
    Plan,
    SolveStats,
    Status,
    available_methods,
    avoid,
    option_number,
)
from ...solvers import casadi as casadi_

__all__ = [
    "NLPHeading",
    "NLPManoeuvre",
    "NLPPath",
    "plan_metrics",
    "thesis_warm_start",
]

FloatArray = NDArray[np.float64]
_OK = (Status.OPTIMAL, Status.LOCALLY_OPTIMAL, Status.FEASIBLE)
_SOLVER_NAME = {"ipopt": "IPOPT", "fatrop": "fatrop"}


# --------------------------------------------------------------------------- manoeuvre
@dataclass(frozen=True, slots=True)
class NLPManoeuvre(Manoeuvre):
    """What an NLP plan does (SI units; sides: +1 left/CCW, -1 right, 0 none).

    ``thesis_side`` is the side the thesis's rule (sign of the relative angle, §4.2.1) picks and
    ``thesis_side_better`` whether the returned (best certified) plan is on that side (None when
    nothing certified). ``peak_turn_rate`` (rad/s) is, for nlp-heading, the discrete rate
    ``max |ψ_k - ψ_{k-1}| / Δt`` that the formulation bounds, and for nlp-path the exact
    maximum of ``|v × a| / |v|²``. ``margin`` is the sampling margin δ (m) of the returned
    solve; ``sides`` summarises every warm start that was solved.
    """

    kind: str = "nlp"
    side: int = 0
    thesis_side: int = 0
    thesis_side_better: bool | None = None
    max_cross_track: float = math.nan
    arrival_delay: float = math.nan
    path_length_increase: float = math.nan
    peak_turn_rate: float = math.nan
    min_speed: float = math.nan
    max_speed: float = math.nan
    margin: float = math.nan
    n_steps: int = 0
    dt: float = math.nan
    t_start: float = math.nan
    t_end: float = math.nan
    warm_start: str = ""
    sides: tuple[Mapping[str, Any], ...] = field(default=())


# --------------------------------------------------------------------------- metrics
def _frame(enc: Encounter) -> tuple[FloatArray, FloatArray, FloatArray]:
    e1 = enc.own.v / enc.own.speed
    e2 = np.array([-e1[1], e1[0]])
    return enc.own.p, e1, e2


def plan_metrics(
    traj: Trajectory, encounter: Encounter, t_end: float | None = None
) -> dict[str, Any]:
    """Deviation metrics of ``traj`` against the encounter's nominal path on ``[0, t_end]``.

    Returns ``max_cross_track`` (m, exact: per constant-acceleration piece the cross-track is a
    parabola), ``arrival_delay`` (s: along-track lag at ``t_end`` over the nominal speed),
    ``path_length_increase`` (m: length flown minus along-track progress), ``peak_turn_rate``
    (rad/s, exact over the pieces; ``inf`` if the direction jumps) and ``side`` (+1 left, -1
    right, 0 if the deviation is below 1 m). ``t_end`` defaults to the horizon.
    """
    T = encounter.horizon if t_end is None else float(t_end)
    origin, e1, e2 = _frame(encounter)
    edges = traj.windows(T)
    s = edges[:-1]
    h = np.diff(edges)
    p0, v0, a = traj.position(s), traj.velocity(s), traj.acceleration(s)
    y0, vy, ay = (p0 - origin) @ e2, v0 @ e2, a @ e2
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = np.where(ay != 0.0, -vy / ay, 0.0)
    tau = np.clip(tau, 0.0, h)
    ys = np.concatenate([y0, y0 + vy * h + 0.5 * ay * h * h, y0 + vy * tau + 0.5 * ay * tau * tau])
    k = int(np.argmax(np.abs(ys)))
    max_ct = float(abs(ys[k]))
    side = 0 if max_ct < 1.0 else int(np.sign(ys[k]))
    # turn rate: v × a is constant on a piece, the slowest point is the vertex or an end
    a2 = (a * a).sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        tv = np.where(a2 > 0, -(v0 * a).sum(axis=1) / a2, 0.0)
    tv = np.clip(tv, 0.0, h)
    v1 = v0 + a * h[:, None]
    vm = v0 + a * tv[:, None]
    smin = np.minimum.reduce([np.hypot(*v0.T), np.hypot(*v1.T), np.hypot(*vm.T)])
    smax = np.maximum(np.hypot(*v0.T), np.hypot(*v1.T))
    cross = np.abs(v0[:, 0] * a[:, 1] - v0[:, 1] * a[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        rate = np.where(smin > 0, cross / (smin * smin), 0.0)
    peak = float(rate.max()) if rate.size else 0.0
    inner = edges[1:-1]
    if inner.size:  # direction jumps at breakpoints are instantaneous turns
        vb = traj.velocity(inner - 1e-9 * np.maximum(1.0, inner))
        va = traj.velocity(inner)
        ang = np.abs(np.angle((va[:, 0] + 1j * va[:, 1]) / (vb[:, 0] + 1j * vb[:, 1])))
        if np.any(ang > 1e-6):
            peak = math.inf
    V = encounter.own.speed
    s_nom = float((encounter.nominal().position(T) - origin) @ e1)
    x_T = float((traj.position(T) - origin) @ e1)
    # length: Gauss-Legendre per piece, vectorised (|v0 + a τ| is smooth on a piece)
    gx, gw = np.polynomial.legendre.leggauss(8)
    tau_q = 0.5 * h[:, None] * (gx[None, :] + 1.0)
    vq = v0[:, None, :] + a[:, None, :] * tau_q[:, :, None]
    length = float((0.5 * h[:, None] * gw[None, :] * np.hypot(vq[..., 0], vq[..., 1])).sum())
    return {
        "max_cross_track": max_ct,
        "arrival_delay": (s_nom - x_T) / V,
        "path_length_increase": length - x_T,
        "peak_turn_rate": peak,
        "min_speed": float(smin.min()),
        "max_speed": float(smax.max()),
        "side": side,
    }


# --------------------------------------------------------------------------- warm starts
def _rule_side(enc: Encounter) -> int:
    """The thesis's rule (§4.2.1, Fig. 4.2): turn towards the side the intruder is on."""
    d = enc.intruder.p - enc.own.p
    e1 = enc.own.v / enc.own.speed
    cross = e1[0] * d[1] - e1[1] * d[0]
    return 1 if cross >= 0.0 else -1


def _side_value(value: Any) -> int | None:
    if isinstance(value, str):
        low = value.strip().lower()
        if low in ("left", "l", "+", "+1", "ccw", "positive"):
            return 1
        if low in ("right", "r", "-", "-1", "cw", "negative"):
            return -1
        return None
    if isinstance(value, (int, float)) and not isinstance(value, bool) and value != 0:
        return 1 if value > 0 else -1
    return None


def _fallback_dogleg(enc: Encounter, side: int, step: float = 0.25) -> Trajectory:
    """A ±45° dog-leg by the thesis's timing rule, for when ``thesis-position`` is missing.

    t2 = t_ip (else t_a), t3 = t2 + (2 - √2)(t_a - t1), t4 = t3 + (t2 - t1); t1 is the first
    clear time stepping back from t2 (``step`` s). Only a warm start: not the reference planner.
    """
    c = enc.conflict()
    V = enc.own.speed
    origin, e1, e2 = _frame(enc)
    t_a = float(c.t_in if c.t_in is not None else 0.0)
    t2 = float(c.t_intercept) if c.t_intercept is not None else t_a
    c45 = math.sqrt(0.5)
    out_dir = c45 * e1 + side * c45 * e2
    back_dir = c45 * e1 - side * c45 * e2
    intr = enc.intruder_trajectory()

    def legs(t1: float) -> Trajectory:
        u1 = origin + V * t1 * e1
        u2 = u1 + V * (t2 - t1) * out_dir
        t3 = t2 + (2.0 - math.sqrt(2.0)) * (t_a - t1)
        u3 = u2 + V * (t3 - t2) * e1
        u4 = u3 + V * (t2 - t1) * back_dir
        return Trajectory.from_waypoints(np.array([origin, u1, u2, u3, u4, u4 + V * e1]), V)

    t1 = t2 - step
    lo = enc.limits.reaction_time
    best = legs(max(lo, 0.0))
    while t1 > lo:
        traj = legs(t1)
        if not detect(traj, intr, enc.horizon, separation=enc.required_separation).conflict:
            return traj
        t1 -= step
    return best


def thesis_warm_start(
    enc: Encounter, limits: Limits, time_limit: float | None = None
) -> tuple[Trajectory, int, str]:
    """The thesis dog-leg for ``enc``: ``(trajectory, side, source)``.

    Uses the registered ``thesis-position`` planner when it is installed (its manoeuvre's
    ``side`` gives the thesis's choice), else a dog-leg built here by the thesis's timing rule
    (``source`` says which). ``time_limit`` (s) is handed to ``thesis-position``.
    """
    if "thesis-position" in available_methods():
        extra = {} if time_limit is None else {"time_limit": max(float(time_limit), 1e-3)}
        try:
            plan = avoid(enc, "thesis-position", limits=limits, **extra)
        except PtcotError:
            plan = None
        if plan is not None and plan.trajectory is not None:
            side = _side_value(getattr(plan.manoeuvre, "side", None))
            if side is None:
                side = plan_metrics(plan.trajectory, enc)["side"] or _rule_side(enc)
            return plan.trajectory, side, "thesis-position"
    side = _rule_side(enc)
    return _fallback_dogleg(enc, side), side, "fallback-dogleg"


def _mirror(traj: Trajectory, enc: Encounter) -> Trajectory:
    """Reflect ``traj`` about the nominal path (the other turn side)."""
    origin, _, e2 = _frame(enc)
    refl = np.eye(2) - 2.0 * np.outer(e2, e2)
    p = (traj.p - origin) @ refl.T + origin
    return Trajectory(t=traj.t, p=p, v=traj.v @ refl.T, a=traj.a @ refl.T, name=traj.name)


# --------------------------------------------------------------------------- options
def _opt_int(opts: Mapping[str, Any], name: str, lo: int, hi: int) -> int:
    v = opts[name]
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
        raise FormulationError(f"{name}: expected an integer in [{lo}, {hi}], got {v!r}")
    return int(v)


def _opt_float(opts: Mapping[str, Any], name: str, *, positive: bool = False) -> float:
    v = opts[name]
    out = option_number(opts, name)
    if not math.isfinite(out) or out < 0.0 or (positive and out == 0.0):
        need = "> 0" if positive else ">= 0"
        raise FormulationError(f"{name}: must be finite and {need}, got {v!r}")
    return out


def _opt_bool(opts: Mapping[str, Any], name: str) -> bool:
    v = opts[name]
    if not isinstance(v, bool):
        raise FormulationError(f"{name}: expected True or False, got {v!r}")
    return v


_SIDES = ("both", "thesis", "mirror")


@dataclass(frozen=True, slots=True)
class _Options:
    n_steps: int
    w_cross_track: float
    w_peak: float
    w_lag: float
    w_effort: float
    fixed_arrival: bool
    sides: str
    warm_start: bool
    sample_margin: float | None
    max_rounds: int
    max_iter: int
    tol: float
    ipopt: tuple[tuple[str, Any], ...]
    backend: str = "fatrop"  # resolved: never None here
    fatrop: tuple[tuple[str, Any], ...] = ()
    time_limit: float = DEFAULT_TIME_LIMIT

    @classmethod
    def parse(cls, opts: Mapping[str, Any]) -> _Options:
        sides = opts["sides"]
        if sides not in _SIDES:
            raise FormulationError(f"sides: expected one of {', '.join(_SIDES)}, got {sides!r}")
        sm = opts["sample_margin"]
        backend = opts["backend"]
        if backend is not None and backend not in casadi_.BACKENDS:
            raise FormulationError(
                f"backend: expected one of {', '.join(casadi_.BACKENDS)} or None, got {backend!r}"
            )
        extra = _solver_dict(opts, "ipopt", "IPOPT", allow_bool=False)
        extra_f = _solver_dict(opts, "fatrop", "fatrop", allow_bool=True)
        if backend is None:  # fatrop, unless IPOPT options say which solver is meant
            backend = "ipopt" if extra and not extra_f else "fatrop"
        for name, given in (("ipopt", extra), ("fatrop", extra_f)):
            if given and backend != name:
                raise FormulationError(
                    f"{name}: {name} options were given but backend is {backend!r} "
                    f"(pass backend={name!r} to use them)"
                )
        out = cls(
            n_steps=_opt_int(opts, "n_steps", 8, 5000),
            w_cross_track=_opt_float(opts, "w_cross_track"),
            w_peak=_opt_float(opts, "w_peak"),
            w_lag=_opt_float(opts, "w_lag"),
            w_effort=_opt_float(opts, "w_effort"),
            fixed_arrival=_opt_bool(opts, "fixed_arrival"),
            sides=sides,
            warm_start=_opt_bool(opts, "warm_start"),
            sample_margin=None if sm is None else _opt_float(opts, "sample_margin"),
            max_rounds=_opt_int(opts, "max_rounds", 1, 50),
            max_iter=_opt_int(opts, "max_iter", 1, 100_000),
            tol=_opt_float(opts, "tol", positive=True),
            ipopt=tuple(sorted(extra.items())),
            backend=backend,
            fatrop=tuple(sorted(extra_f.items())),
            time_limit=_opt_time_limit(opts),
        )
        return out


def _opt_time_limit(opts: Mapping[str, Any]) -> float:
    """``time_limit`` (s): finite and > 0 (``avoid`` checks it too; a direct ``plan`` call
    does not go through ``avoid``)."""
    out = option_number(opts, "time_limit")
    if not (math.isfinite(out) and out > 0.0):
        raise FormulationError(f"time_limit: must be a finite number of seconds > 0, got {out}")
    return out


def _solver_dict(
    opts: Mapping[str, Any], name: str, solver: str, *, allow_bool: bool
) -> dict[str, Any]:
    extra = opts[name]
    if extra is None:
        return {}
    if not isinstance(extra, Mapping) or not all(isinstance(k, str) for k in extra):
        raise FormulationError(
            f"{name}: expected a mapping of {solver} option names, got {extra!r}"
        )
    for k, v in extra.items():
        if not isinstance(v, (str, int, float)) or (isinstance(v, bool) and not allow_bool):
            kinds = "a string, a number or a bool" if allow_bool else "a string or a number"
            raise FormulationError(f"{name}: option {k!r} must be {kinds}, got {v!r}")
    return dict(extra)


def _solver_options(o: _Options) -> dict[str, Any]:
    """The backend's options: this module's defaults, overridden by ``ipopt``/``fatrop``."""
    if o.backend == "ipopt":
        out: dict[str, Any] = {
            "max_iter": o.max_iter,
            "tol": o.tol,
            "acceptable_tol": max(1e-5, 10 * o.tol),
            # no forced iterative-refinement step per KKT solve: IPOPT still refines when the
            # residual test asks for it. On the thesis suite: the same iterates (same
            # iteration counts and objectives), 12-17 % less time per iteration
            "min_refinement_steps": 0,
        }
        out.update(dict(o.ipopt))
    else:
        out = {"max_iter": o.max_iter, "tol": o.tol, "tol_acceptable": max(1e-5, 10 * o.tol)}
        out.update(dict(o.fatrop))
    return out


_COMMON_OPTIONS: dict[str, Any] = {
    "time_limit": DEFAULT_TIME_LIMIT,
    "n_steps": 150,
    "w_cross_track": 1.0,
    "w_peak": 1.0,
    "w_lag": 0.05,
    "w_effort": 0.01,
    "fixed_arrival": False,
    "sides": "both",
    "warm_start": True,
    "sample_margin": None,
    "max_rounds": 5,
    "max_iter": 500,
    "tol": 1e-7,
    "ipopt": None,
    "backend": None,
    "fatrop": None,
}


# --------------------------------------------------------------------------- problem data
@dataclass(frozen=True, slots=True)
class _Setup:
    """One encounter on one grid, in the nondimensional nominal frame.

    ``L`` is the length unit of the decision variables: ``max(rU + rT + margin, c)`` with ``c``
    the largest relative displacement over one step (the chord of the sampling margin). The
    objective's lengths are in units of ``R = rU + rT``; the NLP minimises ``J / kappa`` with
    ``kappa = (L / R)²`` (same minimiser), and the objective is reported as ``J``. On the
    thesis suite ``L = R`` (``kappa = 1``); with 1 m radii and a 2 s step, ``L`` is the 600 m
    chord instead of 2 m (coordinates stay O(N), not O(10⁴)).
    """

    enc: Encounter
    limits: Limits
    N: int
    T: float
    dt: float  # s
    L: float  # length unit (m)
    V: float  # speed unit (m/s)
    origin: FloatArray
    e1: FloatArray
    e2: FloatArray
    qx: FloatArray  # intruder samples, units of L
    qy: FloatArray
    k_start: int  # first step that may manoeuvre
    s_nom: float  # nominal along-track progress at T, units of L
    r_base: float  # rU + rT + limits.margin (m)
    chord_margin: float  # sampling margin that covers straight relative chords (m)
    kappa: float = 1.0  # (L / (rU + rT))²: the objective in units of rU + rT is kappa * J_nlp

    @property
    def dth(self) -> float:
        return self.dt * self.V / self.L

    @property
    def times(self) -> FloatArray:
        return np.linspace(0.0, self.T, self.N + 1)

    def local(self, pts: FloatArray) -> tuple[FloatArray, FloatArray]:
        d = (pts - self.origin) / self.L
        return d @ self.e1, d @ self.e2

    def vec_local(self, v: FloatArray, unit: float) -> tuple[FloatArray, FloatArray]:
        return (v @ self.e1) / unit, (v @ self.e2) / unit

    def world_vec(self, vx: FloatArray, vy: FloatArray, unit: float) -> FloatArray:
        return unit * (np.outer(vx, self.e1) + np.outer(vy, self.e2))


def _length_unit(r_base: float, chord: float) -> float:
    """The NLP's length unit (m): the separation radius ``r_base``, or the step's relative
    chord ``c`` when that is longer (small radii, long steps), so that the sampled radius
    (``r_base + δ``, about ``c/2`` then), a step and the separation rows are all O(1).

    With ``r_base`` alone, 1 m radii put the coordinates at O(10⁴) units and the sampled
    radius at 150 units: fatrop then looped for ever inside its first iteration (an
    inertia correction without an upper bound) and IPOPT hit its iteration limit.
    """
    return max(r_base, chord)


#: The planning window ends this long (s) after the nominal conflict, at the least.
WINDOW_PAD = 300.0


def planning_window(enc: Encounter) -> float:
    """The time (s) by which the plan is back on the nominal path: the horizon, capped at
    ``t_out + max(t_out, WINDOW_PAD)`` (``t_out`` the end of the nominal plan's last conflict).

    A horizon of 300 s or less is never capped (the thesis and random suites). A long horizon
    (1e6 s) would otherwise put a 6667 s step on the 150-step grid, and a sampling margin of
    1000 km. After the window the own aircraft flies its nominal velocity; the certificate
    still covers the whole horizon.
    """
    T = enc.horizon
    intervals = enc.conflict().intervals
    if not intervals:
        return T
    t_out = float(intervals[-1][1])
    return min(T, t_out + max(t_out, WINDOW_PAD))


def _setup(enc: Encounter, limits: Limits, N: int, own_speed_max: float) -> _Setup:
    T = planning_window(enc)
    dt = T / N
    V = enc.own.speed
    R = enc.required_separation
    origin, e1, e2 = _frame(enc)
    t = np.linspace(0.0, T, N + 1)
    intr = enc.intruder_trajectory()
    r_base = R + limits.margin
    v_intr = float(np.hypot(*intr.velocity(t).T).max())
    chord = (own_speed_max + v_intr) * dt
    chord_margin = math.sqrt(r_base * r_base + 0.25 * chord * chord) - r_base
    L = _length_unit(r_base, chord)
    kappa = 1.0 if L == R else (L / R) ** 2
    q = (intr.position(t) - origin) / L
    k_start = math.ceil(limits.reaction_time / dt - 1e-9)
    s_nom = float((enc.nominal().position(T) - origin) @ e1) / L
    return _Setup(
        enc=enc,
        limits=limits,
        N=N,
        T=T,
        dt=dt,
        L=L,
        V=V,
        origin=origin,
        e1=e1,
        e2=e2,
        qx=q @ e1,
        qy=q @ e2,
        k_start=min(k_start, N),
        s_nom=s_nom,
        r_base=r_base,
        chord_margin=chord_margin,
        kappa=kappa,
    )


# --------------------------------------------------------------------------- formulations
_INF = np.inf
# nlp-path bounds |a| <= a_max by the inscribed regular 12-gon (facets at a_max cos(pi/12),
# 3.4 % conservative at worst): the box |ax|, |ay| <= a_face plus four more facet directions.
# Linear rows keep IPOPT fast (a quadratic |a|² row made it take ten times the iterations).
_POLY_FACE = math.cos(math.pi / 12.0)
_POLY_ANGLES = tuple(k * math.pi / 6.0 for k in (1, 2, 4, 5))
_SMOOTH = 1e-2  # soft-min width (nondimensional v·a) in the nlp-path speed lower bound S_k


@dataclass(frozen=True, slots=True)
class _Layout:
    """The stage-wise order of an NLP built block by block ("kind-major").

    Each formulation writes its variables and rows as blocks (all X, all Y, ..., all
    separation rows) and tags every element with its stage ``k`` and its slot within the stage
    (states first, then controls; for rows, the dynamics first). Sorting by ``(stage, slot)``
    gives the order fatrop needs: ``x_0, u_0, x_1, u_1, ..., x_N`` and, per stage, the
    gap-closing rows ``x_{k+1} - F(x_k, u_k)`` followed by the stage's path rows. ``px``/``pg``
    map stage-wise positions to kind-major ones (``w = x_kind[px]``).
    """

    px: NDArray[np.intp]
    pg: NDArray[np.intp]
    equality: NDArray[np.bool_]  # per stage-wise row: a gap-closing dynamics row

    @classmethod
    def of(
        cls,
        xblocks: list[tuple[NDArray[np.intp], int]],
        gblocks: list[tuple[NDArray[np.intp], int, bool]],
    ) -> _Layout:
        xs = np.concatenate([st for st, _ in xblocks])
        xl = np.concatenate([np.full(st.size, sl) for st, sl in xblocks])
        gs = np.concatenate([st for st, _, _ in gblocks])
        gl = np.concatenate([np.full(st.size, sl) for st, sl, _ in gblocks])
        ge = np.concatenate([np.full(st.size, eq) for st, _, eq in gblocks])
        px = np.lexsort((xl, xs))
        pg = np.lexsort((gl, gs))
        return cls(px=px, pg=pg, equality=ge[pg])

    def to_stages(self, kind: FloatArray) -> FloatArray:
        return kind[self.px]

    def to_kinds(self, w: FloatArray) -> FloatArray:
        out = np.empty_like(w)
        out[self.px] = w
        return out


def _ks(lo: int, hi: int) -> NDArray[np.intp]:
    return np.arange(lo, hi, dtype=np.intp)


class _HeadingForm:
    """nlp-heading, stage-wise: state (X, Y, Q, E), control ψ; p = [dt, r, w_ct, w_pk, w_lag,
    w_u, ω_ref, qx, qy].

    ``Q_k`` is the previous step's heading (``Q_0 = 0``, ``Q_{k+1} = ψ_k``), so that the turn
    row ``ψ_k - Q_k`` is local to a stage, and ``E_k`` (``E_{k+1} = E_k``) carries the peak
    cross-track epigraph variable through the stages. Kind-major vector:
    ``[ψ (N), X, Y, Q, E (N+1 each)]``; the "natural" vector (warm starts, decoding) is
    ``[ψ (N), X (N+1), Y (N+1), E]``.
    """

    mode = "heading"
    n_head = 7

    @staticmethod
    def structure(s: _Setup) -> tuple[()]:
        return ()

    @staticmethod
    @cache
    def layout(N: int) -> _Layout:
        n1 = _ks(0, N + 1)
        u = _ks(0, N)
        p1 = _ks(1, N + 1)
        xb = [(u, 4), (n1, 0), (n1, 1), (n1, 2), (n1, 3)]
        gb = [(u, 0, True), (u, 1, True), (u, 2, True), (u, 3, True), (u, 4, False)]
        gb += [(p1, 5, False), (p1, 6, False), (p1, 7, False)]
        return _Layout.of(xb, gb)

    @staticmethod
    def make(N: int) -> tuple[Any, ...]:
        import casadi as ca

        psi = ca.SX.sym("psi", N)
        X = ca.SX.sym("X", N + 1)
        Y = ca.SX.sym("Y", N + 1)
        Q = ca.SX.sym("Q", N + 1)  # previous heading
        E = ca.SX.sym("E", N + 1)  # peak cross-track (epigraph variable), one copy per stage
        nh = _HeadingForm.n_head
        P = ca.SX.sym("p", nh + 2 * (N + 1))
        dt, r, w_ct, w_pk, w_lag, w_u, w_ref = (P[i] for i in range(nh))
        qx = P[nh : nh + N + 1]
        qy = P[nh + N + 1 :]
        dpsi = psi - Q[:-1]
        sep = (X[1:] - qx[1:]) ** 2 + (Y[1:] - qy[1:]) ** 2 - r * r
        lag = N * dt - X[N]
        f = (
            w_ct * ca.sumsqr(Y[1:]) / N
            + w_pk * E[0] * E[0]
            + w_lag * lag * lag
            + w_u * ca.sumsqr(dpsi / (w_ref * dt)) / N
        )
        g = ca.vertcat(
            X[1:] - X[:-1] - dt * ca.cos(psi),
            Y[1:] - Y[:-1] - dt * ca.sin(psi),
            Q[1:] - psi,
            E[1:] - E[:-1],
            dpsi,
            sep,
            E[1:] - Y[1:],
            E[1:] + Y[1:],
        )
        lay = _HeadingForm.layout(N)
        w = ca.vertcat(psi, X, Y, Q, E)
        return w[lay.px.tolist()], P, f, g[lay.pg.tolist()], lay.equality.tolist()

    @staticmethod
    def params(s: _Setup, r: float, o: _Options) -> FloatArray:
        lim = s.limits
        w_ref = (lim.turn_rate_max if lim.turn_rate_max is not None else math.radians(3.0)) * (
            s.L / s.V
        )
        head = [s.dth, r / s.L, o.w_cross_track, o.w_peak, o.w_lag, o.w_effort / s.kappa, w_ref]
        return np.concatenate([head, s.qx, s.qy])

    @staticmethod
    def bounds(s: _Setup, o: _Options) -> tuple[FloatArray, ...]:
        N, lim = s.N, s.limits
        n1 = N + 1
        psi_max = lim.max_heading_change
        lbx = np.concatenate([np.full(N, -psi_max), np.full(4 * n1, -_INF)])
        ubx = np.concatenate([np.full(N, psi_max), np.full(4 * n1, _INF)])
        lbx[: s.k_start] = ubx[: s.k_start] = 0.0  # no manoeuvre before the reaction time
        lbx[N - 1] = ubx[N - 1] = 0.0  # nominal heading on the last step
        iX, iY, iQ, iE = N, N + n1, N + 2 * n1, N + 3 * n1
        for i in (iX, iY, iQ, iY + N):  # start at the origin on the nominal heading; y_N = 0
            lbx[i] = ubx[i] = 0.0
        lbx[iE] = 0.0
        step = _INF if lim.turn_rate_max is None else lim.turn_rate_max * s.dt
        lbg = np.concatenate([np.zeros(4 * N), np.full(N, -step), np.zeros(3 * N)])
        ubg = np.concatenate([np.zeros(4 * N), np.full(N, step), np.full(3 * N, _INF)])
        lay = _HeadingForm.layout(N)
        return lay.to_stages(lbx), lay.to_stages(ubx), lbg[lay.pg], ubg[lay.pg]

    @staticmethod
    def guess(s: _Setup, traj: Trajectory) -> FloatArray:
        """The natural vector ``[ψ, X, Y, E]`` that flies ``traj``'s headings at constant speed."""
        t = s.times
        X, Y = s.local(traj.position(t))
        psi = np.arctan2(np.diff(Y), np.diff(X))
        psi = np.clip(psi, -s.limits.max_heading_change, s.limits.max_heading_change)
        psi[: s.k_start] = 0.0
        psi[-1] = 0.0
        dth = s.dth
        Xi = np.concatenate([[0.0], np.cumsum(dth * np.cos(psi))])
        Yi = np.concatenate([[0.0], np.cumsum(dth * np.sin(psi))])
        return np.concatenate([psi, Xi, Yi, [np.abs(Yi).max()]])

    @staticmethod
    def stagewise(s: _Setup, nat: FloatArray) -> FloatArray:
        N = s.N
        psi, rest, E = nat[:N], nat[N:-1], nat[-1]
        Q = np.concatenate([[0.0], psi])
        kind = np.concatenate([psi, rest, Q, np.full(N + 1, E)])
        return _HeadingForm.layout(N).to_stages(kind)

    @staticmethod
    def natural(s: _Setup, w: FloatArray) -> FloatArray:
        N = s.N
        kind = _HeadingForm.layout(N).to_kinds(w)
        return np.concatenate([kind[: N + 2 * (N + 1)], [kind[N + 3 * (N + 1)]]])

    @staticmethod
    def decode(s: _Setup, w: FloatArray) -> Trajectory:
        psi = _HeadingForm.natural(s, w)[: s.N]
        vx, vy = np.cos(psi), np.sin(psi)
        v = s.world_vec(vx, vy, s.V)
        t = s.times
        steps = v * s.dt
        p = s.enc.own.p + np.vstack([np.zeros(2), np.cumsum(steps, axis=0)[:-1]])
        return Trajectory(t=t, p=p, v=v, a=np.zeros_like(v), name=s.enc.own.name)

    @staticmethod
    def peak_turn_rate(s: _Setup, w: FloatArray) -> float:
        psi = _HeadingForm.natural(s, w)[: s.N]
        return float(np.abs(np.diff(np.concatenate([[0.0], psi]))).max() / s.dt)


class _PathForm:
    """nlp-path, stage-wise: state (X, Y, VX, VY, E), control (AX, AY);
    p = [dt, r, w_ct, w_pk, w_lag, w_u, a_max, ω, cos Ψ, s_nom, qx, qy].

    Kind-major vector ``[X, Y, VX, VY (N+1 each), AX, AY (N each), E (N+1)]``; the natural
    vector (warm starts, decoding, and ``scp-path``'s guess) has one ``E`` at the end. Rows
    (kind-major): dynamics (5N: the four of the point mass and ``E_{k+1} = E_k``), |a| polygon
    (4N), |v_k|² <= v_max² (N), the speed lower bound S_k >= v_min² (N), turn rate
    (ω S_k)² - (v_k × a_k)² >= 0 (N), [heading (N) when Ψ < 90°], lag (1), separation (N),
    peak cross-track epigraph (2N).
    """

    mode = "path"
    n_head = 10

    @staticmethod
    @cache
    def layout(N: int, heading_rows: bool) -> _Layout:
        n1 = _ks(0, N + 1)
        u = _ks(0, N)
        p1 = _ks(1, N + 1)
        xb = [(n1, 0), (n1, 1), (n1, 2), (n1, 3), (u, 5), (u, 6), (n1, 4)]
        gb = [(u, j, True) for j in range(5)]
        gb += [(u, 5 + j, False) for j in range(len(_POLY_ANGLES))]
        gb += [(p1, 9, False), (u, 10, False), (u, 11, False)]
        if heading_rows:
            gb.append((p1, 12, False))
        gb += [(_ks(N, N + 1), 13, False), (p1, 14, False), (p1, 15, False), (p1, 16, False)]
        return _Layout.of(xb, gb)

    @staticmethod
    def make(N: int, heading_rows: bool) -> tuple[Any, ...]:
        import casadi as ca

        X, Y, VX, VY = (ca.SX.sym(n, N + 1) for n in ("X", "Y", "VX", "VY"))
        AX, AY = ca.SX.sym("AX", N), ca.SX.sym("AY", N)
        E = ca.SX.sym("E", N + 1)  # peak cross-track (epigraph variable), one copy per stage
        nh = _PathForm.n_head
        P = ca.SX.sym("p", nh + 2 * (N + 1))
        dt, r, w_ct, w_pk, w_lag, w_u, amax, om, cpsi, s_nom = (P[i] for i in range(nh))
        qx = P[nh : nh + N + 1]
        qy = P[nh + N + 1 :]
        v0x, v0y = VX[:-1], VY[:-1]
        dyn = ca.vertcat(
            X[1:] - X[:-1] - dt * v0x - 0.5 * dt * dt * AX,
            Y[1:] - Y[:-1] - dt * v0y - 0.5 * dt * dt * AY,
            VX[1:] - v0x - dt * AX,
            VY[1:] - v0y - dt * AY,
            E[1:] - E[:-1],
        )
        # |a| <= a_max by the inscribed 12-gon: the box bounds plus four facet directions
        poly = ca.vertcat(*[math.cos(th) * AX + math.sin(th) * AY for th in _POLY_ANGLES])
        sp2 = VX * VX + VY * VY
        # |v(τ)|² on step k is >= |v_k|² + 2τ v_k·a_k (convexity), so >= |v_k|² + 2Δt min(0, z)
        # with z = v_k·a_k; S_k is a smooth lower bound of that (soft-min width _SMOOTH).
        z = v0x * AX + v0y * AY
        S = sp2[:-1] + dt * (z - ca.sqrt(z * z + _SMOOTH * _SMOOTH))
        cross = v0x * AY - v0y * AX  # v × a, constant on a step
        turn = (om * S) ** 2 - cross * cross
        rows = [dyn, poly, sp2[1:], S, turn]
        if heading_rows:
            rows.append(VX[1:] - cpsi * ca.sqrt(sp2[1:]))
        lag = s_nom - X[N]
        sep = (X[1:] - qx[1:]) ** 2 + (Y[1:] - qy[1:]) ** 2 - r * r
        rows += [lag, sep, E[1:] - Y[1:], E[1:] + Y[1:]]
        f = (
            w_ct * ca.sumsqr(Y[1:]) / N
            + w_pk * E[0] * E[0]
            + w_lag * lag * lag
            + w_u * ca.sumsqr(ca.vertcat(AX, AY)) / (amax * amax * N)
        )
        lay = _PathForm.layout(N, heading_rows)
        w = ca.vertcat(X, Y, VX, VY, AX, AY, E)
        g = ca.vertcat(*rows)
        return w[lay.px.tolist()], P, f, g[lay.pg.tolist()], lay.equality.tolist()

    @staticmethod
    def structure(s: _Setup) -> tuple[bool]:
        return (s.limits.max_heading_change < 0.5 * math.pi,)

    @staticmethod
    def params(s: _Setup, r: float, o: _Options) -> FloatArray:
        lim = s.limits
        acc_unit = s.V * s.V / s.L
        om = 0.0 if lim.turn_rate_max is None else lim.turn_rate_max * s.L / s.V
        head = [
            s.dth,
            r / s.L,
            o.w_cross_track,
            o.w_peak,
            o.w_lag,
            o.w_effort / s.kappa,
            lim.a_max / acc_unit,
            om,
            math.cos(lim.max_heading_change),
            s.s_nom,
        ]
        return np.concatenate([head, s.qx, s.qy])

    @staticmethod
    def bounds(s: _Setup, o: _Options) -> tuple[FloatArray, ...]:
        N, lim = s.N, s.limits
        n1 = N + 1
        lbx = np.full(5 * n1 + 2 * N, -_INF)
        ubx = np.full(5 * n1 + 2 * N, _INF)
        iX, iY, iVX, iVY, iAX, iAY = 0, n1, 2 * n1, 3 * n1, 4 * n1, 4 * n1 + N
        iE = 4 * n1 + 2 * N
        lbx[iE] = 0.0
        v_lo, v_hi = lim.speed_bounds(s.V)
        lo2, hi2 = (v_lo / s.V) ** 2, (v_hi / s.V) ** 2
        (heading_rows,) = _PathForm.structure(s)
        if not heading_rows:  # Ψ >= 90°: vx >= v_min cos Ψ suffices (exact at 90°: vx >= 0)
            lbx[iVX : iVX + n1] = (v_lo / s.V) * math.cos(lim.max_heading_change)
        fixed = {iX: 0.0, iY: 0.0, iVX: 1.0, iVY: 0.0, iY + N: 0.0, iVX + N: 1.0, iVY + N: 0.0}
        for i, val in fixed.items():
            lbx[i] = ubx[i] = val
        acc_unit = s.V * s.V / s.L
        a_face = lim.a_max / acc_unit * _POLY_FACE
        lbx[iAX : iAY + N] = -a_face
        ubx[iAX : iAY + N] = a_face
        lbx[iAX : iAX + s.k_start] = ubx[iAX : iAX + s.k_start] = 0.0
        lbx[iAY : iAY + s.k_start] = ubx[iAY : iAY + s.k_start] = 0.0
        turn_lo = -_INF if lim.turn_rate_max is None else 0.0
        lag_lo, lag_hi = (0.0, 0.0) if o.fixed_arrival else (-_INF, _INF)
        npoly = len(_POLY_ANGLES) * N
        lo = [np.zeros(5 * N), np.full(npoly, -a_face), np.full(N, -_INF), np.full(N, lo2)]
        hi = [np.zeros(5 * N), np.full(npoly, a_face), np.full(N, hi2), np.full(N, _INF)]
        lo.append(np.full(N, turn_lo))
        hi.append(np.full(N, _INF))
        if heading_rows:
            lo.append(np.zeros(N))
            hi.append(np.full(N, _INF))
        lo += [np.array([lag_lo]), np.zeros(3 * N)]
        hi += [np.array([lag_hi]), np.full(3 * N, _INF)]
        lay = _PathForm.layout(N, heading_rows)
        lbg, ubg = np.concatenate(lo), np.concatenate(hi)
        return lay.to_stages(lbx), lay.to_stages(ubx), lbg[lay.pg], ubg[lay.pg]

    @staticmethod
    def guess(s: _Setup, traj: Trajectory) -> FloatArray:
        """The natural vector ``[X, Y, VX, VY, AX, AY, E]`` resampled from ``traj``."""
        t = s.times
        X, Y = s.local(traj.position(t))
        VX, VY = s.vec_local(traj.velocity(t), s.V)
        VX[0], VY[0] = 1.0, 0.0
        VX[-1], VY[-1] = 1.0, 0.0
        acc_unit = s.V * s.V / s.L
        AX, AY = np.diff(VX) / s.dth, np.diff(VY) / s.dth
        amax = s.limits.a_max / acc_unit * _POLY_FACE
        mag = np.hypot(AX, AY)
        scale = np.where(mag > amax, amax / np.maximum(mag, 1e-300), 1.0)
        AX, AY = AX * scale, AY * scale
        AX[: s.k_start] = AY[: s.k_start] = 0.0
        return np.concatenate([X, Y, VX, VY, AX, AY, [np.abs(Y).max()]])

    @staticmethod
    def stagewise(s: _Setup, nat: FloatArray) -> FloatArray:
        kind = np.concatenate([nat[:-1], np.full(s.N + 1, nat[-1])])
        return _PathForm.layout(s.N, *_PathForm.structure(s)).to_stages(kind)

    @staticmethod
    def natural(s: _Setup, w: FloatArray) -> FloatArray:
        N = s.N
        kind = _PathForm.layout(N, *_PathForm.structure(s)).to_kinds(w)
        return kind[: 4 * (N + 1) + 2 * N + 1]

    @staticmethod
    def decode(s: _Setup, w: FloatArray) -> Trajectory:
        N = s.N
        n1 = N + 1
        x = _PathForm.natural(s, w)
        AX, AY = x[4 * n1 : 4 * n1 + N], x[4 * n1 + N : 4 * n1 + 2 * N]
        acc = s.world_vec(AX, AY, s.V * s.V / s.L)
        return Trajectory.from_controls(s.enc.own.p, s.enc.own.v, s.times, acc, name=s.enc.own.name)

    @staticmethod
    def peak_turn_rate(s: _Setup, w: FloatArray) -> float:
        return math.nan  # computed exactly from the trajectory (plan_metrics)


# --------------------------------------------------------------------------- the planners
@dataclass(slots=True)
class _Attempt:
    label: str  # "thesis" or "mirror" warm start, or "cold"
    plan_status: Status
    raw_status: str
    trajectory: Trajectory
    certificate: Certificate
    objective: float
    iterations: int
    solve_time: float
    rounds: int
    margin: float
    x: FloatArray
    side: int = 0
    timed_out: bool = False
    guarded: bool = True

    @property
    def certified(self) -> bool:
        return self.plan_status in _OK and self.certificate.ok

    def summary(self) -> dict[str, Any]:
        return {
            "warm_start": self.label,
            "side": self.side,
            "status": self.plan_status.value,
            "raw_status": self.raw_status,
            "certified": self.certified,
            "objective": self.objective,
            "iterations": self.iterations,
            "solve_time": self.solve_time,
            "rounds": self.rounds,
            "margin": self.margin,
            "min_separation": self.certificate.min_separation,
            "timed_out": self.timed_out,
        }


class _NLPBase:
    name = ""
    form: Any = None
    options: Mapping[str, Any] = {}

    def _own_speed_max(self, enc: Encounter, limits: Limits) -> float:
        raise NotImplementedError

    def _check(self, o: _Options, enc: Encounter, limits: Limits) -> None:
        return None

    def plan(self, encounter: Encounter, limits: Limits, **options: Any) -> Plan:
        """Solve the formulation from both turn sides and return the better certified plan.

        The whole call (warm start, every side and certification round) shares one
        ``time_limit`` budget; each solve gets what is left of it.
        """
        t_begin = time.perf_counter()
        merged = dict(self.options)
        unknown = sorted(set(options) - set(merged))
        if unknown:
            raise FormulationError(f"{unknown[0]}: unknown option for method {self.name!r}")
        merged.update(options)
        o = _Options.parse(merged)
        deadline = Deadline(o.time_limit)
        deadline.start = t_begin
        self._check(o, encounter, limits)
        refusal = _speed_refusal(encounter, limits)
        if refusal is not None:
            return self._give_up(
                encounter, limits, Status.INFEASIBLE, refusal, deadline.elapsed(), o.backend
            )
        s = _setup(encounter, limits, o.n_steps, self._own_speed_max(encounter, limits))
        # a conflict before the manoeuvre may start cannot be avoided
        t_free = s.k_start * s.dt
        if t_free > 0.0:
            pre = detect(
                encounter.nominal(),
                encounter.intruder_trajectory(),
                t_free,
                separation=encounter.required_separation,
            )
            if pre.conflict:
                return self._give_up(
                    encounter,
                    limits,
                    Status.INFEASIBLE,
                    f"separation is lost at t={pre.intervals[0][0]:.2f} s, before the manoeuvre "
                    f"can start (t={t_free:.2f} s, reaction_time={limits.reaction_time} s)",
                    deadline.elapsed(),
                    o.backend,
                )
        solver_opts = _solver_options(o)
        struct = self.form.structure(s)
        key = (self.form.mode, o.n_steps, struct, tuple(sorted(solver_opts.items())))
        lbx, ubx, lbg, ubg = self.form.bounds(s, o)

        builds: list[float] = []

        def get_built() -> casadi_.BuiltNLP:
            # fetched for every solve: a solver that raised is dropped from the cache
            got, hit = casadi_.build(
                key,
                lambda: self.form.make(o.n_steps, *struct),
                backend=o.backend,
                options=solver_opts,
                bounds=(lbx, ubx, lbg, ubg),
            )
            if not hit:
                builds.append(got.build_time)
            return got

        built = get_built()
        cached = not builds

        t_ws = time.perf_counter()
        if deadline.expired():
            return self._give_up(
                encounter,
                limits,
                Status.NOT_FOUND,
                f"{deadline.message()} while building the NLP",
                deadline.elapsed(),
                o.backend,
            )
        dogleg, thesis_side, source = thesis_warm_start(
            encounter, limits, time_limit=deadline.remaining()
        )
        warm_time = time.perf_counter() - t_ws
        starts: list[tuple[str, Trajectory]] = []
        if not o.warm_start:
            starts.append(("cold", encounter.nominal()))
            source = "nominal (cold)"
        else:
            if o.sides in ("both", "thesis"):
                starts.append(("thesis", dogleg))
            if o.sides in ("both", "mirror"):
                starts.append(("mirror", _mirror(dogleg, encounter)))
        attempts: list[_Attempt] = []
        for label, traj in starts:
            if deadline.expired():
                break
            attempts.append(
                self._attempt(label, traj, s, o, get_built, lbx, ubx, lbg, ubg, deadline)
            )
        if not attempts:
            return self._give_up(
                encounter,
                limits,
                Status.NOT_FOUND,
                f"{deadline.message()} before the first solve",
                deadline.elapsed(),
                o.backend,
            )
        certified = [a for a in attempts if a.certified]
        if certified:
            best = min(certified, key=lambda a: (a.objective, a.label != "thesis"))
        else:
            order = {
                Status.LOCALLY_OPTIMAL: 0,
                Status.FEASIBLE: 1,
                Status.NOT_FOUND: 2,
                Status.SOLVER_ERROR: 3,
            }
            best = min(attempts, key=lambda a: (order.get(a.plan_status, 4), a.objective))
        metrics = plan_metrics(best.trajectory, encounter)
        side = metrics["side"]
        for a in attempts:
            a.side = plan_metrics(a.trajectory, encounter)["side"] if a is not best else side
        peak = self.form.peak_turn_rate(s, best.x)
        if not math.isfinite(peak) or self.form.mode == "path":
            peak = metrics["peak_turn_rate"]
        ct = np.abs(s.local(best.trajectory.position(s.times))[1]) * s.L
        off = np.flatnonzero(ct > 1.0)
        man = NLPManoeuvre(
            kind=self.name,
            side=side,
            thesis_side=thesis_side,
            thesis_side_better=(side in (0, thesis_side)) if best.certified else None,
            max_cross_track=metrics["max_cross_track"],
            arrival_delay=metrics["arrival_delay"],
            path_length_increase=metrics["path_length_increase"],
            peak_turn_rate=peak,
            min_speed=metrics["min_speed"],
            max_speed=metrics["max_speed"],
            margin=best.margin,
            n_steps=o.n_steps,
            dt=s.dt,
            t_start=float(s.times[max(off[0] - 1, 0)]) if off.size else math.nan,
            t_end=float(s.times[min(off[-1] + 1, o.n_steps)]) if off.size else math.nan,
            warm_start=source,
            sides=tuple(a.summary() for a in attempts),
        )
        solver = _SOLVER_NAME[o.backend]
        timed_out = any(a.timed_out for a in attempts) or len(attempts) < len(starts)
        if best.certified:
            status = best.plan_status
            message = (
                f"{best.raw_status}: certified, side {'left' if side > 0 else 'right'}"
                if side
                else f"{best.raw_status}: certified"
            )
            if status is Status.LOCALLY_OPTIMAL:
                message += " (a local optimum of the sampled NLP)"
            if timed_out:
                message += f"; {deadline.message()}: not every start was solved"
        elif timed_out:
            status = Status.NOT_FOUND
            message = f"{deadline.message()}: no certified plan yet ({solver}: {best.raw_status})"
        elif best.plan_status in _OK:
            status = Status.UNCERTIFIED
            message = (
                f"{best.raw_status}, but the exact check found separation lost after "
                f"{best.rounds} round(s) (min {best.certificate.min_separation:.1f} m < "
                f"{best.certificate.required_separation:.1f} m)"
            )
        elif best.plan_status is Status.NOT_FOUND:
            status = Status.NOT_FOUND
            message = (
                f"{solver}: {best.raw_status} (the solver stopped at a point of locally minimal "
                "constraint violation: local infeasibility, not a proof that no plan exists)"
            )
        else:
            status = best.plan_status
            message = f"{solver}: {best.raw_status}"
        stats = SolveStats(
            build_time=sum(builds),
            solve_time=sum(a.solve_time for a in attempts),
            total_time=time.perf_counter() - t_begin,
            iterations=sum(a.iterations for a in attempts),
            backend=f"casadi-{o.backend}",
            raw_status=best.raw_status,
            rounds=sum(a.rounds for a in attempts),
            extra={
                "warm_start_time": warm_time,
                "cached_build": cached,
                "n_x": built.n_x,
                "n_g": built.n_g,
                "length_unit": s.L,
                "time_limit": o.time_limit,
                "timed_out": timed_out,
                "guarded": all(a.guarded for a in attempts),
                "sides": [a.summary() for a in attempts],
            },
        )
        return Plan(
            status=status,
            message=message,
            trajectory=best.trajectory,
            manoeuvre=man,
            certificate=best.certificate,
            objective=best.objective,
            stats=stats,
            method=self.name,
        )

    def _attempt(
        self,
        label: str,
        warm: Trajectory,
        s: _Setup,
        o: _Options,
        get_built: Callable[[], casadi_.BuiltNLP],
        lbx: FloatArray,
        ubx: FloatArray,
        lbg: FloatArray,
        ubg: FloatArray,
        deadline: Deadline,
    ) -> _Attempt:
        """Solve from one warm start; raise the sampling margin until certified."""
        x0 = self.form.stagewise(s, self.form.guess(s, warm))
        margin = s.chord_margin if o.sample_margin is None else o.sample_margin
        iters, solve_time, rounds = 0, 0.0, 0
        guarded = True
        while True:
            rounds += 1
            p = self.form.params(s, s.r_base + margin, o)
            res = casadi_.solve(
                get_built(),
                x0=x0,
                p=p,
                lbx=lbx,
                ubx=ubx,
                lbg=lbg,
                ubg=ubg,
                time_limit=deadline.remaining(),
            )
            iters += res.iterations
            solve_time += res.solve_time
            guarded = guarded and res.guarded
            traj = self.form.decode(s, res.x)
            cert = verify(traj, s.enc, s.limits)
            if res.status not in _OK or cert.ok or rounds >= o.max_rounds:
                break
            if deadline.expired():
                break
            # separation lost between samples: inflate the sampled constraint and re-solve
            deficit = cert.required_separation - cert.min_separation
            margin += 2.0 * deficit + 1e-4 * s.L
            x0 = res.x
        timed_out = res.timed_out or (res.status in _OK and not cert.ok and deadline.expired())
        return _Attempt(
            label=label,
            plan_status=res.status,
            raw_status=res.raw_status,
            trajectory=traj,
            certificate=cert,
            objective=res.objective * s.kappa,
            iterations=iters,
            solve_time=solve_time,
            rounds=rounds,
            margin=margin,
            x=res.x,
            timed_out=timed_out,
            guarded=guarded,
        )

    def _give_up(
        self,
        enc: Encounter,
        limits: Limits,
        status: Status,
        message: str,
        elapsed: float,
        backend: str,
    ) -> Plan:
        traj = enc.nominal()
        return Plan(
            status=status,
            message=message,
            trajectory=traj,
            manoeuvre=NoManoeuvre(reason=message),
            certificate=verify(traj, enc, limits),
            stats=SolveStats(total_time=elapsed, backend=f"casadi-{backend}"),
            method=self.name,
        )


def _speed_refusal(enc: Encounter, limits: Limits) -> str | None:
    """The proof that no plan within the speed limits exists, or None.

    Every plan starts at the own aircraft's current velocity, and bounded acceleration keeps
    the speed continuous, so a current speed outside ``[v_min, v_max]`` breaks the bound at
    t = 0 (and for a while after) whatever the plan: no plan within the limits exists.
    """
    v_lo, v_hi = limits.speed_bounds(enc.own.speed)
    V = enc.own.speed
    if v_lo <= V <= v_hi:
        return None
    which = "v_min" if v_lo > V else "v_max"
    return (
        f"{which}: the own aircraft's current speed {V:.6g} m/s is outside "
        f"[{v_lo:.6g}, {v_hi:.6g}] m/s; every plan starts at the current velocity and, with "
        f"|a| <= a_max, its speed is continuous, so the bound is broken at t = 0 by any plan"
    )


class NLPHeading(_NLPBase):
    r"""``nlp-heading``: constant-speed heading optimisation (``formulations/nlp-heading.md``).

    Decisions: the headings :math:`\psi_k` (relative to the nominal heading) on each step of a
    uniform grid over the horizon; positions follow exactly,
    :math:`p_{k+1} = p_k + V\Delta t\,(\cos\psi_k, \sin\psi_k)`, as the thesis's position change
    flies at its nominal speed (§4.2.2).

    .. math::

        \min_{\psi}\; w_{ct}\frac1N\sum_k \hat y_k^2 + w_{lag}\,\hat\ell^2
            + w_u\frac1N\sum_k\Bigl(\frac{\psi_k-\psi_{k-1}}{\omega_{ref}\Delta t}\Bigr)^2

    s.t. :math:`|\psi_k-\psi_{k-1}|\le\omega_{max}\Delta t` (none if ``turn_rate_max`` is
    None), :math:`|\psi_k|\le\Psi_{max}` (``max_heading_change``), :math:`\psi_k = 0` before the
    reaction time (eq. 4.18) and on the last step, :math:`\hat y_N = 0`, and separation
    :math:`|p_k - q_k|^2 \ge (r_U + r_T + m + \delta)^2` at every sample (eq. 3.17 at the
    samples). :math:`\hat y` is the cross-track and :math:`\hat\ell = s_{nom}(T) - \hat x_N`
    the along-track lag, both in units of :math:`r_U + r_T`; :math:`\omega_{ref}` is
    ``turn_rate_max`` (3°/s if None).

    Options: ``time_limit`` (10 s: one wall-clock budget for the whole call; running out
    without a certified plan is ``not-found``), ``n_steps`` (150), ``w_cross_track`` (1),
    ``w_lag`` (0.05), ``w_effort`` (0.01),
    ``sides`` ("both", "thesis", "mirror"), ``warm_start`` (True; False starts from the nominal
    path), ``sample_margin`` (None: the chord bound δ = √(r² + (v_rel Δt)²/4) − r; or metres),
    ``max_rounds`` (5 certification rounds), ``max_iter`` (500), ``tol`` (1e-7), ``backend``
    ("fatrop", the structure-exploiting solver, or "ipopt", on the same NLP; None, the
    default, is fatrop unless ``ipopt`` options are given), ``fatrop`` (extra fatrop options,
    overriding ``max_iter``, ``tol`` and ``tol_acceptable`` set here; only with the fatrop
    backend), ``ipopt`` (extra IPOPT options, which override the defaults set here:
    ``max_iter``, ``tol``, ``acceptable_tol`` and ``min_refinement_steps=0``; only with the
    IPOPT backend). Statuses map through :data:`casadi_.SOLVER_STATUS`; the solver's own
    word is ``Plan.stats.raw_status``. ``fixed_arrival`` must stay False (constant speed cannot
    arrive on time after a deviation).
    """

    name = "nlp-heading"
    form = _HeadingForm
    options: Mapping[str, Any] = dict(_COMMON_OPTIONS)

    def _own_speed_max(self, enc: Encounter, limits: Limits) -> float:
        return enc.own.speed

    def _check(self, o: _Options, enc: Encounter, limits: Limits) -> None:
        if o.fixed_arrival:
            raise FormulationError(
                "fixed_arrival: nlp-heading flies at constant speed, so any deviation arrives "
                "late; use nlp-path for a fixed arrival time"
            )


class NLPPath(_NLPBase):
    r"""``nlp-path``: point-mass speed and heading optimisation (``formulations/nlp-path.md``).

    Decisions: piecewise-constant acceleration vectors :math:`a_k` on a uniform grid; the state
    follows exactly, :math:`v_{k+1} = v_k + a_k\Delta t`,
    :math:`p_{k+1} = p_k + v_k\Delta t + a_k\Delta t^2/2` (the trajectory is
    :meth:`Trajectory.from_controls`, a parabola per step, as eq. 3.13).

    .. math::

        \min_{a}\; w_{ct}\frac1N\sum_k \hat y_k^2 + w_{lag}\,\hat\ell^2
            + w_u\frac1N\sum_k \frac{|a_k|^2}{a_{max}^2}

    s.t. :math:`|a_k|\le a_{max}`; :math:`v_{min}^2 \le |v_k|^2 \le v_{max}^2` and
    :math:`|v_{k+1}|^2 - \Delta t^2|a_k|^2 \ge v_{min}^2` (speed bounds for every instant, the
    latter a lower bound of the convex :math:`|v(\tau)|^2` on the step, eq. 4.16-4.17);
    :math:`|v_k\times a_k| \le \omega_{max}\min(|v_k|^2, |v_{k+1}|^2-\Delta t^2|a_k|^2)` (turn
    rate for every instant); heading within ``max_heading_change`` of nominal; no control
    before the reaction time (eq. 4.18); :math:`\hat y_N = 0` and :math:`v_N = v_{nom}`;
    separation at every sample; :math:`\hat\ell = 0` if ``fixed_arrival``.

    Options as :class:`NLPHeading`, plus ``fixed_arrival`` (False: lag penalised; True: back on
    the nominal schedule at the horizon).
    """

    name = "nlp-path"
    form = _PathForm
    options: Mapping[str, Any] = dict(_COMMON_OPTIONS)

    def _own_speed_max(self, enc: Encounter, limits: Limits) -> float:
        return limits.speed_bounds(enc.own.speed)[1]
