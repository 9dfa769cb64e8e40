"""Property tests: the exact detection against brute-force sampling, and its invariances."""

from __future__ import annotations

import math
import os

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ptcot_opt import Aircraft, Trajectory, detect, detect_batch

PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "ci")

coord = st.floats(-20_000, 20_000, allow_nan=False)
speed = st.floats(-250, 250, allow_nan=False)
accel = st.floats(-3, 3, allow_nan=False)
radius = st.floats(100, 2000, allow_nan=False)


@st.composite
def aircraft(draw: st.DrawFn, accelerating: bool | None = None) -> Aircraft:
    acc = (0.0, 0.0)
    use_acc = draw(st.booleans()) if accelerating is None else accelerating
    if use_acc:
        acc = (draw(accel), draw(accel))
    return Aircraft((draw(coord), draw(coord)), (draw(speed), draw(speed)), draw(radius), acc)


def _distance(a: Aircraft, b: Aircraft, t: np.ndarray) -> np.ndarray:
    pa = a.p + np.outer(t, a.v) + 0.5 * np.outer(t * t, a.a)
    pb = b.p + np.outer(t, b.v) + 0.5 * np.outer(t * t, b.a)
    return np.hypot(*(pa - pb).T)


def _brute_intervals(
    a: Aircraft, b: Aircraft, H: float, n: int = 20_001
) -> list[tuple[float, float]]:
    """Dense sampling, then bisection on each sign change of d - R."""
    R = a.radius + b.radius
    ts = np.linspace(0.0, H, n)
    neg = _distance(a, b, ts) < R

    def crossing(lo: float, hi: float) -> float:
        f_lo = _distance(a, b, np.array([lo]))[0] < R
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            if (_distance(a, b, np.array([mid]))[0] < R) == f_lo:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    out: list[tuple[float, float]] = []
    start = 0.0 if neg[0] else None
    for k in np.flatnonzero(neg[1:] != neg[:-1]):
        t = crossing(ts[k], ts[k + 1])
        if neg[k + 1]:
            start = t
        else:
            out.append((start, t))  # type: ignore[arg-type]
            start = None
    if start is not None:
        out.append((start, H))
    return out


@settings(max_examples=120 if PROFILE == "ci" else 2000)
@given(aircraft(), aircraft(), st.floats(10, 400))
def test_intervals_agree_with_sampling_and_bisection(a: Aircraft, b: Aircraft, H: float) -> None:
    c = detect(a, b, H)
    R = a.radius + b.radius
    ts = np.linspace(0.0, H, 20_001)
    d = _distance(a, b, ts)
    covered = np.zeros(ts.size, dtype=bool)
    for lo, hi in c.intervals:
        assert 0.0 <= lo < hi <= H
        covered |= (ts >= lo) & (ts <= hi)
    # every clearly-inside sample is covered, every clearly-outside sample is not
    assert not np.any((d < R * (1 - 1e-9)) & ~covered)
    assert not np.any((d > R * (1 + 1e-9)) & covered)
    # minimum separation: exact value is at most every sample and close to the best one
    assert c.min_separation <= d.min() + 1e-6 * R
    assert c.min_separation >= 0.0
    brute = _brute_intervals(a, b, H)
    step = H / 20_000
    long_ours = [iv for iv in c.intervals if iv[1] - iv[0] > 3 * step]
    long_brute = [iv for iv in brute if iv[1] - iv[0] > 3 * step]
    assert len(long_ours) == len(long_brute)
    for (lo, hi), (blo, bhi) in zip(long_ours, long_brute, strict=True):
        assert abs(lo - blo) <= 1e-6 * max(1.0, H) and abs(hi - bhi) <= 1e-6 * max(1.0, H)


@settings(max_examples=150 if PROFILE == "ci" else 2000)
@given(aircraft(), aircraft(), st.floats(10, 400))
def test_distance_is_R_at_every_real_root(a: Aircraft, b: Aircraft, H: float) -> None:
    c = detect(a, b, H)
    R = a.radius + b.radius
    for r in c.roots:
        if abs(r.imag) > 0.0 or not (-1e4 < r.real < 1e4):
            continue
        d = _distance(a, b, np.array([r.real]))[0]
        assert abs(d - R) <= 1e-9 * R
    for lo, hi in c.intervals:
        for t in (lo, hi):
            if 0.0 < t < H:
                assert abs(_distance(a, b, np.array([t]))[0] - R) <= 1e-9 * R


def _rot(v: tuple[float, float], th: float) -> tuple[float, float]:
    c, s = math.cos(th), math.sin(th)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1])


@settings(max_examples=100 if PROFILE == "ci" else 2000)
@given(aircraft(), aircraft(), st.floats(10, 400), coord, coord, st.floats(-math.pi, math.pi))
def test_invariance_swap_translate_rotate(
    a: Aircraft, b: Aircraft, H: float, dx: float, dy: float, th: float
) -> None:
    c = detect(a, b, H)
    R = a.radius + b.radius
    tol = 1e-7 * max(1.0, H)

    def same(other: object) -> None:
        o = other  # type: ignore[assignment]
        assert len(o.intervals) == len(c.intervals)  # type: ignore[attr-defined]
        for (lo, hi), (lo2, hi2) in zip(c.intervals, o.intervals, strict=True):  # type: ignore[attr-defined]
            assert abs(lo - lo2) <= tol and abs(hi - hi2) <= tol
        assert abs(o.min_separation - c.min_separation) <= 1e-7 * R + 1e-6  # type: ignore[attr-defined]

    # near-tangent cases may legitimately flip under rounding: skip them
    assume(abs(c.min_separation - R) > 1e-6 * R)
    same(detect(b, a, H))
    moved = [x.replace(position=(x.position[0] + dx, x.position[1] + dy)) for x in (a, b)]
    same(detect(moved[0], moved[1], H))
    turned = [
        x.replace(
            position=_rot(x.position, th),
            velocity=_rot(x.velocity, th),
            acceleration=_rot(x.acceleration, th),
        )
        for x in (a, b)
    ]
    same(detect(turned[0], turned[1], H))


@settings(max_examples=100 if PROFILE == "ci" else 2000)
@given(aircraft(), aircraft(), st.floats(10, 300), st.floats(0.5, 100))
def test_invariance_time_shift(a: Aircraft, b: Aircraft, H: float, tau: float) -> None:
    """Starting the clock tau seconds later shifts every interval by -tau."""
    c = detect(a, b, H + tau)
    R = a.radius + b.radius
    assume(abs(c.min_separation - R) > 1e-6 * R)
    later = []
    for x in (a, b):
        p, v = x.state_at(tau)
        later.append(x.replace(position=p, velocity=v))
    c2 = detect(later[0], later[1], H)
    want = [(max(lo - tau, 0.0), hi - tau) for lo, hi in c.intervals if hi - tau > 0.0]
    want = [iv for iv in want if iv[1] > iv[0]]
    # a sliver after the shift may be below tolerance: compare the long ones
    tol = 1e-6 * max(1.0, H + tau)
    w = [iv for iv in want if iv[1] - iv[0] > 10 * tol]
    g = [iv for iv in c2.intervals if iv[1] - iv[0] > 10 * tol]
    assert len(w) == len(g)
    for (lo, hi), (lo2, hi2) in zip(w, g, strict=True):
        assert abs(lo - lo2) <= tol and abs(hi - hi2) <= tol


@settings(max_examples=40 if PROFILE == "ci" else 2000)
@given(st.lists(st.tuples(aircraft(), aircraft()), min_size=1, max_size=20), st.floats(10, 400))
def test_batch_agrees_with_scalar(pairs: list[tuple[Aircraft, Aircraft]], H: float) -> None:
    A = [p[0] for p in pairs]
    B = [p[1] for p in pairs]
    res = detect_batch(
        [x.position for x in A],
        [x.velocity for x in A],
        [x.position for x in B],
        [x.velocity for x in B],
        [x.radius for x in A],
        [x.radius for x in B],
        H,
        [x.acceleration for x in A],
        [x.acceleration for x in B],
    )
    for k, (a, b) in enumerate(pairs):
        c = detect(a, b, H)
        assert bool(res.conflict[k]) == c.conflict
        assert res.n_intervals[k] == len(c.intervals)
        assert math.isclose(res.min_separation[k], c.min_separation, rel_tol=1e-12, abs_tol=1e-9)
        if c.conflict:
            assert math.isclose(res.t_in[k], c.intervals[0][0], rel_tol=1e-12, abs_tol=1e-12)
            assert math.isclose(res.t_out[k], c.intervals[0][1], rel_tol=1e-12, abs_tol=1e-12)


@settings(max_examples=40 if PROFILE == "ci" else 2000)
@given(
    aircraft(accelerating=False),
    aircraft(),
    st.lists(st.floats(0.05, 0.95), min_size=1, max_size=6, unique=True),
)
def test_piecewise_split_equals_whole(a: Aircraft, b: Aircraft, cuts: list[float]) -> None:
    """Cutting a straight flight into segments changes nothing."""
    H = 300.0
    t = np.concatenate([[0.0], np.sort(cuts) * H, [H]])
    whole = detect(a, b, H)
    R = a.radius + b.radius
    assume(abs(whole.min_separation - R) > 1e-6 * R)
    traj = Trajectory.from_controls(a.position, a.velocity, t, np.tile(a.a, (t.size - 1, 1)))
    # after H the trajectory keeps its last velocity; compare on [0, H]
    split = detect(traj, b, H, radius_a=a.radius)
    assert len(split.intervals) == len(whole.intervals)
    np.testing.assert_allclose(split.intervals, whole.intervals, rtol=1e-9, atol=1e-7)
    assert math.isclose(split.min_separation, whole.min_separation, rel_tol=1e-9, abs_tol=1e-6)
