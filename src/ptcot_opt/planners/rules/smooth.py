"""The thesis's smoothed dog-leg (§4.3, eq. 4.12-4.15, Fig 4.13): a clamped quadratic B-spline.

The control polygon is the 11 points ``U0, a, U1, b, U'2, c, U'3, d, U'4, e, U'5`` of the
position change command (:mod:`ptcot_opt.planners.rules.position`), where ``a..e`` are the midpoints
of its five legs. The curve is

.. math::

    C(u) = \\sum_{i=0}^{10} N_{i,3}(u) P_i, \\qquad u \\in [0, 1]

with the thesis's order ``p = 3`` (degree 2) basis and its 14 knots
``0, 0, 0, 0.2, 0.3, 0.4, 0.45, 0.55, 0.6, 0.7, 0.82, 1, 1, 1`` (eq. 4.15; scipy's
``BSpline(knots, P, k=2)`` evaluates it). It is clamped, so it starts at U0 and ends at U'5,
and it approximates the polygon (it does not pass through U1..U'4).

Time: the curve is flown at the UAV's nominal speed profile, as straight chords within
``tolerance`` (default 1 m) of the curve. On each knot span a quadratic piece deviates from the
chord joining two of its points by at most ``|C''| Δu² / 8`` (``C''`` is constant on a span), so
each span gets ``ceil(Δu sqrt(|C''| / (8 tol)))`` equal parameter steps: the chord polyline is
within ``tol`` of the curve everywhere. After U'5 the UAV continues on its nominal line.

The thesis never checked that the smoothed path stays clear; here it is certified exactly. A
path that is not clear is "uncertified"; with ``repair=True`` the lateral offset of every
control point from the nominal line is multiplied by the smallest factor ``f >= 1`` (found by
bracketing and bisection) for which the path is certified, and ``f`` is reported. The maths and
decisions are in ``formulations/thesis-position.md``.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ...certify import Certificate, verify

if TYPE_CHECKING:  # scipy.interpolate costs 0.7 s to import: only where a curve is made
    from scipy.interpolate import BSpline
from ..._types import FloatArray
from ...geometry import nominal_frame
from ...kinematics import Trajectory
from ...planning import (
    Deadline,
    Encounter,
    Limits,
    Manoeuvre,
    Option,
    Plan,
    SolveStats,
    Status,
)
from ...situation import Situation
from .pairwise import PairwiseResolution, pairwise_plan
from .position import PositionChange, ThesisPosition, position_resolver

__all__ = ["THESIS_KNOTS", "SmoothPositionChange", "ThesisPositionSmooth", "smooth_path"]


#: The knot sequence of §4.3.3 (14 knots: 11 control points + order 3).
THESIS_KNOTS: tuple[float, ...] = (
    0.0, 0.0, 0.0, 0.2, 0.3, 0.4, 0.45, 0.55, 0.6, 0.7, 0.82, 1.0, 1.0, 1.0,
)  # fmt: skip
DEGREE = 2  # the thesis's "order p = 3" (quadratic)


@dataclass(frozen=True, slots=True)
class SmoothPositionChange(Manoeuvre):
    """The B-spline path of §4.3 built on the dog-leg(s) of the position change.

    ``dogleg`` is the (first) :class:`PositionChange`; in a situation ``doglegs`` are all the
    dog-legs of the pairwise plan, in order, and ``resolution`` is that plan's record
    (a :class:`~.pairwise.PairwiseResolution`). ``polygon`` is the control polygon (m)
    actually used (11 points per the thesis, 8 more per further dog-leg; scaled laterally by
    ``repair_factor`` when repaired) and ``knots`` its knot vector; ``n_chords`` the number of
    straight pieces flown; ``t_end`` the time U'5 is reached; ``tolerance`` the chord
    tolerance (m).
    """

    kind: str = "position-change-smooth"
    dogleg: PositionChange = field(default_factory=PositionChange)
    polygon: tuple[tuple[float, float], ...] = ()
    knots: tuple[float, ...] = THESIS_KNOTS
    degree: int = DEGREE
    tolerance: float = 1.0
    n_chords: int = 0
    t_end: float = math.nan
    repair_factor: float = 1.0
    repaired: bool = False
    doglegs: tuple[PositionChange, ...] = ()
    resolution: Manoeuvre | None = None
    #: the curve approximates its control points (plotting draws the polygon)
    approximating: ClassVar[bool] = True

    def key_times(self) -> dict[str, float]:
        """The dog-legs' turn times (the smooth path's positions at them are plotted)."""
        fn = getattr(self.resolution, "key_times", None)
        return dict(fn()) if callable(fn) else self.dogleg.key_times()

    def control_points(self) -> dict[str, tuple[float, float]]:
        return dict(zip(polygon_labels(max(1, len(self.doglegs))), self.polygon, strict=True))


def polygon_labels(k: int) -> list[str]:
    """Names of the control points of ``k`` dog-legs: the thesis's ``U0, a, U1, b, U'2, c,
    U'3, d, U'4, e, U'5`` for one; ``U0, a, 1:U1, b, ..., 1:U'4, e, 2:U1, ...`` for more."""
    main = ["U0"]
    for j in range(1, k + 1):
        pre = "" if k == 1 else f"{j}:"
        main += [f"{pre}U1", f"{pre}U'2", f"{pre}U'3", f"{pre}U'4"]
    main.append("U'5")
    letters = "abcdefghijklmnopqrstuvwxyz"
    out = [main[0]]
    for i, name in enumerate(main[1:]):
        out += [letters[i] if i < len(letters) else f"m{i + 1}", name]
    return out


def control_polygon(dogleg: PositionChange | Sequence[PositionChange]) -> FloatArray:
    """``U0, a, U1, b, U'2, c, U'3, d, U'4, e, U'5`` (a..e: leg midpoints), shape (11, 2).

    For several dog-legs flown one after the other (the pairwise loop's plan) the points are
    ``U0``, each dog-leg's ``U1, U'2, U'3, U'4`` (its own ``U0`` is the previous ``U'4``),
    the last ``U'5``, with the midpoint of every leg between them: ``8 k + 3`` points.
    """
    legs = (dogleg,) if isinstance(dogleg, PositionChange) else tuple(dogleg)
    pts = [legs[0].U0]
    for d in legs:
        pts += [d.U1, d.U2p, d.U3p, d.U4p]
    pts.append(legs[-1].U5p)
    P = np.array(pts, dtype=float)
    mids = 0.5 * (P[:-1] + P[1:])
    out = np.empty((2 * P.shape[0] - 1, 2))
    out[0::2] = P
    out[1::2] = mids
    return out


def spline_knots(polygon: FloatArray) -> tuple[float, ...]:
    """The knots for a polygon of ``8 k + 3`` points: :data:`THESIS_KNOTS` for one dog-leg.

    For ``k`` dog-legs the parameter range is cut into ``k`` pieces, one per dog-leg (from its
    start to its ``U'4``; the last to ``U'5``), as long as its share of the polygon's length,
    and each piece gets the thesis's eight interior knots (0.2, ..., 0.82) scaled into it:
    the thesis's spline, dog-leg after dog-leg (our generalisation; the count is right, since
    each further dog-leg adds eight control points).
    """
    n = polygon.shape[0]
    k = (n - 3) // 8
    if k <= 1:
        return THESIS_KNOTS
    main = polygon[0::2]  # U0, then U1, U'2, U'3, U'4 per dog-leg, then U'5
    seg = np.hypot(*np.diff(main, axis=0).T)
    lengths = [float(seg[4 * j : 4 * j + 4].sum()) for j in range(k)]
    lengths[-1] += float(seg[4 * k :].sum())
    edges = np.concatenate([[0.0], np.cumsum(lengths)]) / max(sum(lengths), 1e-300)
    inner = np.array(THESIS_KNOTS[3:-3])
    knots = [0.0, 0.0, 0.0]
    for a, b in itertools.pairwise(edges):
        knots += [float(x) for x in a + inner * (b - a)]
    return (*knots, 1.0, 1.0, 1.0)


def _scale_lateral(poly: FloatArray, origin: FloatArray, n: FloatArray, f: float) -> FloatArray:
    """``poly`` with its offsets along the unit normal ``n`` of the nominal line through
    ``origin`` multiplied by ``f``."""
    off = (poly - origin) @ n
    return poly + np.outer((f - 1.0) * off, n)


def chord_points(spline: BSpline, tolerance: float) -> FloatArray:
    """Points of ``spline`` whose chords stay within ``tolerance`` of it (exact bound)."""
    knots = np.unique(np.asarray(spline.t))
    d2 = spline.derivative(2)
    us = [knots[:1]]
    for lo, hi in itertools.pairwise(knots):
        curv = float(np.hypot(*d2(0.5 * (lo + hi))))
        m = max(1, math.ceil((hi - lo) * math.sqrt(curv / (8.0 * tolerance))))
        us.append(np.linspace(lo, hi, m + 1)[1:])
    u = np.concatenate(us)
    pts = np.asarray(spline(u))
    keep = np.concatenate([[True], np.hypot(*np.diff(pts, axis=0).T) > 1e-9])
    return pts[keep]


def smooth_path(
    encounter: Situation,
    polygon: FloatArray,
    *,
    tolerance: float = 1.0,
    knots: Sequence[float] = THESIS_KNOTS,
) -> tuple[Trajectory, float, int]:
    """Fly the clamped quadratic B-spline on ``polygon`` (with ``knots``) at the nominal
    speed profile.

    Returns the trajectory (chords within ``tolerance`` of the curve, then the nominal line
    from U'5 on), the time U'5 is reached and the number of chords.
    """
    from scipy.interpolate import BSpline  # (here: a plan that refuses never pays its import)

    own = encounter.own
    spline = BSpline(np.array(knots, dtype=float), np.asarray(polygon, dtype=float), DEGREE)
    pts = chord_points(spline, tolerance)
    seg = np.diff(pts, axis=0)
    sigma = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
    v0 = own.speed
    _, u, _ = nominal_frame(own.p, own.v)
    alpha = float(u @ own.a)
    disc = np.maximum(v0 * v0 + 2.0 * alpha * sigma, 0.0)
    t = 2.0 * sigma / (v0 + np.sqrt(disc))
    dt = np.diff(t)
    vel = seg / dt[:, None]
    t_end = float(t[-1])
    v_tail = own.v + own.a * t_end
    traj = Trajectory(
        t=np.concatenate([t, [math.inf]]),
        p=np.vstack([pts[:-1], pts[-1:]]),
        v=np.vstack([vel, v_tail[None]]),
        a=np.vstack([np.zeros_like(vel), own.a[None]]),
        name=own.name,
    )
    return traj, t_end, int(seg.shape[0])


class ThesisPositionSmooth:
    """The thesis's B-spline avoidance path (§4.3), method "thesis-position-smooth".

    Objective: none (a rule). Construction: the clamped quadratic B-spline (eq. 4.15, order 3,
    the 14 knots of §4.3.3) on the 11-point control polygon of the :class:`ThesisPosition`
    dog-leg, flown at the nominal speed profile. Constraint checked, not imposed: the exact
    continuous-time separation (the thesis did not check it). With ``repair`` the lateral
    offset is scaled by the smallest certified factor. See ``formulations/thesis-position.md``.

    Options
    -------
    delta_theta_deg, side, step : passed to :class:`ThesisPosition`.
    tolerance : chord tolerance (m), default 1.
    repair : scale the lateral offset until the path is certified (default False).
    max_factor : the largest scale tried by ``repair`` (default 4).
    time_limit : one wall-clock budget (s) for the dog-leg's search and the repair.
    max_rounds : the pairwise loop's bound in a situation.

    In a :class:`~ptcot_opt.situation.Situation` with several hazards the spline follows every
    dog-leg of ``thesis-position``'s pairwise plan: :func:`control_polygon` of all of them,
    :func:`spline_knots` (the thesis's knots per dog-leg), certified against every hazard.
    """

    name = "thesis-position-smooth"
    options = ThesisPosition.options.extend(
        tolerance=Option(
            1.0, "float", lo=0.0, lo_open=True, doc="chord tolerance of the flown spline (m)"
        ),
        repair=Option(False, "bool", doc="scale the lateral offset until the path is certified"),
        max_factor=Option(
            4.0, "float", lo=1.0, lo_open=True, doc="the largest lateral scale repair tries"
        ),
    )

    multi_hazard = True

    def plan(
        self,
        encounter: Situation,
        limits: Limits,
        *,
        delta_theta_deg: float,
        side: str,
        step: float,
        tolerance: float,
        repair: bool,
        max_factor: float,
        max_rounds: int,
        time_limit: float,
    ) -> Plan:
        tol, fmax = tolerance, max_factor
        deadline = Deadline(time_limit)
        t0 = time.perf_counter()
        resolution: PairwiseResolution | None = None
        if isinstance(encounter, Encounter):
            base = ThesisPosition().run(
                encounter, limits, side=side, dth=delta_theta_deg, step=step, deadline=deadline
            )
            dog = base.manoeuvre
            if base.status is not Status.FEASIBLE or not isinstance(dog, PositionChange):
                return base.replace(message=f"no dog-leg to smooth: {base.message}")
            legs: tuple[PositionChange, ...] = (dog,)
        else:
            resolver = position_resolver(
                limits, side=side, delta_theta_deg=delta_theta_deg, step=step
            )
            base = pairwise_plan(
                encounter, limits, resolver, deadline=deadline, max_rounds=max_rounds
            )
            res = base.manoeuvre
            if base.status is not Status.FEASIBLE or not isinstance(res, PairwiseResolution):
                return base.replace(message=f"no dog-leg to smooth: {base.message}")
            resolution = res
            legs = tuple(
                r.manoeuvre for r in res.resolutions if isinstance(r.manoeuvre, PositionChange)
            )
            dog = legs[0]
        t_build = time.perf_counter()
        poly0 = control_polygon(legs)
        knots = spline_knots(poly0)
        origin, _, normal = nominal_frame(encounter.own.p, encounter.own.v)
        n_verify = 0

        def attempt(f: float) -> tuple[Trajectory, float, int, Certificate, FloatArray]:
            nonlocal n_verify
            poly = _scale_lateral(poly0, origin, normal, f)
            traj, t_end, n = smooth_path(encounter, poly, tolerance=tol, knots=knots)
            n_verify += 1
            return traj, t_end, n, verify(traj, encounter, limits), poly

        def shortfall(c: Certificate) -> str:
            if len(encounter.intruders) == 1 and not encounter.zones:
                return f"{c.min_separation:.1f} m < {c.required_separation:.0f} m"
            worst = c.binding
            return f"clearance {c.min_clearance:.1f} m from {worst.name if worst else '?'}"

        traj, t_end, n, cert, poly = attempt(1.0)
        factor = 1.0
        note = ""
        if not cert.ok and repair:
            first = cert
            lo, hi = 1.0, None
            f = 1.0
            best = None
            while f < fmax and not deadline.expired():
                f = min(fmax, f * 1.25)
                got = attempt(f)
                if got[3].ok:
                    hi, best = f, got
                    break
                lo = f
            if hi is not None and best is not None:
                for _ in range(14):
                    if deadline.expired():  # keep the certified factor found so far
                        break
                    mid = 0.5 * (lo + hi)
                    got = attempt(mid)
                    if got[3].ok:
                        hi, best = mid, got
                    else:
                        lo = mid
                    if hi - lo < 1e-4 * hi:
                        break
                traj, t_end, n, cert, poly = best
                factor = hi
                note = (
                    f"; repaired: lateral offset x{factor:.4f} (unscaled spline min "
                    f"{shortfall(first)})"
                )
                if deadline.expired():
                    note += f"; bisection stopped ({deadline.message()}): not the smallest"
            elif deadline.expired():
                note = f"; repair stopped: {deadline.message()} at lateral factor {f:.4g}"
            else:
                note = f"; repair failed: not certified up to lateral factor {fmax:g}"
        t_solve = time.perf_counter()
        man = SmoothPositionChange(
            dogleg=dog,
            polygon=tuple((float(x), float(y)) for x, y in poly),
            knots=knots,
            tolerance=tol,
            n_chords=n,
            t_end=t_end,
            repair_factor=factor,
            repaired=factor != 1.0,
            doglegs=legs if resolution is not None else (),
            resolution=resolution,
        )
        on = (
            f"the {dog.side} {abs(dog.delta_theta_deg):g}° dog-leg (t1={dog.t1:.4f} s)"
            if len(legs) == 1
            else f"the {len(legs)} dog-legs of the pairwise plan ("
            + ", ".join(f"{d.hazard}: {d.side} at t1={d.t1:.2f} s" for d in legs)
            + ")"
        )
        if cert.ok:
            status = Status.FEASIBLE
            sep = (
                f"min separation {cert.min_separation:.1f} m"
                if math.isfinite(cert.min_separation)
                else f"min clearance {cert.min_clearance:.1f} m"
            )
            msg = (
                f"B-spline on {on}, {n} chords within {tol:g} m, back at U'5 at "
                f"t={t_end:.2f} s; {sep}{note}"
            )
        else:
            status = Status.UNCERTIFIED
            v0 = cert.violations[0] if cert.violations else (math.nan, math.nan)
            msg = (
                f"the B-spline cuts the dog-leg's corners and loses separation: min "
                f"{shortfall(cert)} on {v0[0]:.2f}-{v0[1]:.2f} s"
                f"{note or ' (try repair=True)'}"
            )
        st = base.stats
        stats = SolveStats(
            build_time=st.build_time + st.solve_time,
            solve_time=t_solve - t_build,
            total_time=time.perf_counter() - t0,
            iterations=n_verify,
            backend="scipy.interpolate.BSpline",
            raw_status="certified" if cert.ok else "not certified",
            rounds=n_verify,
            extra={"dogleg_candidates": st.iterations, "repair_factor": factor},
        )
        return Plan(
            status=status,
            message=msg,
            trajectory=traj,
            manoeuvre=man,
            certificate=cert,
            stats=stats,
        )
