"""Conflict bands: the DAIDALUS known answer, the closed forms, and agreement with a sweep plus
bisection on the exact window solver (``bands_reference``) for 1-4 intruders, accelerating
ones, Traffic plans and zones, instantaneous and kinematic."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bands_reference import DAIDALUS, INTRUDER, OWN, reference_edges
from ptcot_opt import (
    Aircraft,
    Encounter,
    FormulationError,
    Limits,
    ScenarioError,
    Situation,
    Trajectory,
    Zone,
)
from ptcot_opt.conflict_bands import Bands, bands
from ptcot_opt.conflict_bands.motion import TURN_STEP, piece_duration
from ptcot_opt.hazards import Traffic


def _edges(b: Bands) -> np.ndarray:
    lo, hi = b.range
    e = np.array([x for iv in b.conflict for x in iv])
    return np.sort(e[(e > lo) & (e < hi)])


def _agree(sit: Situation, kind: str, kinematic: bool, n: int, tol: float = 1e-6) -> Bands:
    """Bands against the sweep + bisection reference: every reference edge within ``tol`` of a
    band edge, every band edge within ``tol`` of a reference edge or of a flip of the exact
    clearance, and the sweep's signs equal ``is_conflict`` away from the edges."""
    b = bands(sit, kind, kinematic=kinematic)
    xs, g, ref = reference_edges(sit, kind, *b.range, n, kinematic, sit.horizon)
    be = _edges(b)
    for r in ref:
        assert be.size and np.min(np.abs(be - r)) < tol, (r, be)
    for e in be:
        if not (ref.size and np.min(np.abs(ref - e)) < tol):
            # a band narrower than the sweep's step: the clearance must flip across it
            from bands_reference import g_min

            gm = g_min(sit, kind, np.array([e - 1e-7, e + 1e-7]), kinematic, sit.horizon)
            assert (gm[0] < 0) != (gm[1] < 0), (e, gm)
    back = (b.current + 180.0) % 360.0  # kinematic: either turn reaches the back
    for x, gx in zip(xs, g, strict=True):
        if be.size and np.min(np.abs(be - x)) < 1e-6:
            continue
        if kinematic and kind == "track" and abs(x - back) < 1e-6:
            continue
        assert b.is_conflict(x) == (gx < 0.0), (x, gx, b.conflict)
    return b


# --------------------------------------------------------------------------- known answers
def test_daidalus_hand_made_encounter_track_and_speed() -> None:
    """DAIDALUS 2.0.4 on its 1° grid: (73.7, 106.3)° and (75.0, 133.4) m/s; exact:
    90 ∓ atan(7/24) degrees and (75, 400/3) m/s."""
    tb = bands(DAIDALUS, "track", lookahead=300)
    assert len(tb.conflict) == 1
    lo, hi = tb.conflict[0]
    edge = math.degrees(math.atan(7.0 / 24.0))
    assert lo == pytest.approx(90.0 - edge, abs=1e-9)
    assert hi == pytest.approx(90.0 + edge, abs=1e-9)
    assert (round(lo, 4), round(hi, 4)) == (73.7398, 106.2602)
    assert tb.conflict_causes == [("intruder",)]
    assert tb.conflict_now
    assert tb.clear == [(0.0, lo), (hi, 360.0)]
    assert tb.resolution("right") == hi and tb.resolution("left") == lo
    sb = bands(DAIDALUS, "speed", lookahead=300)
    assert len(sb.conflict) == 1
    slo, shi = sb.conflict[0]
    assert slo == pytest.approx(75.0, abs=1e-9)
    assert shi == pytest.approx(400.0 / 3.0, abs=1e-9)
    assert sb.range == (50.0, 200.0)
    assert sb.resolution("up") == shi and sb.resolution("down") == slo


def test_the_search_agrees_with_the_closed_form() -> None:
    """An acceleration too small to matter sends the intruder to the certified search: the
    edges agree with the closed form to 1e-9."""
    slow = INTRUDER.replace(acceleration=(1e-12, 0.0))
    for kind in ("track", "speed"):
        exact = bands(DAIDALUS, kind)
        searched = bands(Encounter(OWN, slow, 300), kind)
        assert searched.stats["searched_hazards"] == 1
        assert np.allclose(np.array(exact.conflict), np.array(searched.conflict), atol=1e-9)


def test_no_conflict_gives_nan_and_all_clear() -> None:
    far = Aircraft((50_000, 50_000), (0, 10), 100)
    b = bands(Encounter(OWN, far, 300), "track")
    assert b.conflict == [] and b.clear == [(0.0, 360.0)]
    assert not b.conflict_now
    assert math.isnan(b.resolution("right")) and math.isnan(b.resolution("left"))


def test_loss_of_separation_now_conflicts_everywhere() -> None:
    close = Aircraft((-10_500, 10_000), (0, 50), 1000)
    for kind, way in (("track", ("right", "left")), ("speed", ("up", "down"))):
        b = bands(Encounter(OWN, close, 300), kind)
        assert b.conflict == [b.range] and b.clear == []
        assert b.resolution(way[0]) == math.inf and b.resolution(way[1]) == -math.inf


def test_a_band_through_north_is_split_and_resolves_across_it() -> None:
    own = Aircraft((0, 0), (0, 100), 500)  # flying north
    ahead = Aircraft((0, 15_000), (0, -50), 500)
    b = bands(Encounter(own, ahead, 300), "track")
    assert b.conflict[0][0] == 0.0 and b.conflict[-1][1] == 360.0
    assert b.is_conflict(0.0) and b.is_conflict(359.9) and b.is_conflict(0.1)
    right, left = b.resolution("right"), b.resolution("left")
    assert right == b.conflict[0][1] and left == b.conflict[-1][0]
    assert 0.0 < right < 90.0 and 270.0 < left < 360.0


def test_zones_give_track_and_speed_bands() -> None:
    own = Aircraft((0, 0), (100, 0), 100)
    circle = Zone.circle((10_000, 0), 2_000, name="disc")
    b = bands(Situation(own, (), [circle], horizon=300), "track")
    # straight lines from the origin tangent to the circle of radius 2100
    half = math.degrees(math.asin(2_100 / 10_000))
    assert b.conflict == [(pytest.approx(90 - half), pytest.approx(90 + half))]
    assert b.conflict_causes == [("disc",)]
    s = bands(Situation(own, (), [circle], horizon=300), "speed")
    assert s.conflict == [(50.0, 200.0)]  # 7900 m / 300 s = 26.3 m/s is below v_min
    tri = Zone.polygon([(8_000, -1_000), (12_000, -1_000), (10_000, 3_000)], name="tri")
    p = bands(Situation(own, (), [tri], horizon=100), "speed")
    # the own path y = 0 meets the left edge at x = 8500, at an angle of sin = 2/sqrt(5)
    v_star = (8_500 - 100 / (2 / math.sqrt(5))) / 100
    assert p.conflict == [(pytest.approx(v_star, abs=1e-9), 200.0)]
    assert p.resolution("down") == pytest.approx(v_star, abs=1e-9)


def test_union_and_causes_of_several_hazards() -> None:
    a = Aircraft((0, 20_000), (0, -100), 1000, name="A")
    b_ = Aircraft((2_000, 20_000), (0, -100), 1000, name="B")
    far = Aircraft((0, -60_000), (0, 10), 100, name="far")
    b = bands(Situation(OWN, [a, b_, far], horizon=300), "track")
    assert len(b.conflict) == 1
    assert b.conflict_causes == [("A", "B")]
    single = bands(Encounter(OWN, a, 300), "track")
    assert b.conflict[0][0] <= single.conflict[0][0] + 1e-12
    assert b.conflict[0][1] >= single.conflict[0][1] - 1e-12


# --------------------------------------------------------------------------- inputs
def test_bad_inputs_raise_with_the_field_name() -> None:
    with pytest.raises(FormulationError, match="kind"):
        bands(DAIDALUS, "heading")
    with pytest.raises(ScenarioError, match="lookahead"):
        bands(DAIDALUS, lookahead=-1)
    with pytest.raises(ScenarioError, match="lookahead"):
        bands(DAIDALUS, lookahead=math.nan)
    with pytest.raises(ScenarioError, match="t: must be >= 0"):
        bands(DAIDALUS, t=-1)
    with pytest.raises(ScenarioError, match="t: expected a number"):
        bands(DAIDALUS, t="5")  # type: ignore[arg-type]
    with pytest.raises(FormulationError, match="kinematic"):
        bands(DAIDALUS, kinematic=1)  # type: ignore[arg-type]
    with pytest.raises(ScenarioError, match="situation"):
        bands(OWN)  # type: ignore[arg-type]
    b = bands(DAIDALUS, "track")
    with pytest.raises(FormulationError, match="direction"):
        b.resolution("up")


def test_stopped_own_aircraft_is_an_error() -> None:
    own = Aircraft((0, 0), (10, 0), 100, acceleration=(-1, 0))
    with pytest.raises(ScenarioError, match="not moving"):
        bands(Encounter(own, INTRUDER, 300), t=10.0)


def test_json_view_is_plain() -> None:
    import json

    b = bands(Situation(OWN, [INTRUDER], horizon=300), "speed")
    d = b.as_dict()
    json.dumps(d, allow_nan=False)
    assert d["unit"] == "m/s" and d["conflict_causes"] == [["intruder"]]
    assert d["resolution"]["up"] == pytest.approx(400 / 3)


# --------------------------------------------------------------------------- time shift
def test_bands_at_t_equal_bands_of_the_situation_propagated_to_t() -> None:
    acc = INTRUDER.replace(acceleration=(0.3, -0.1))
    wp = Trajectory.from_waypoints([(5_000, -8_000), (2_000, 12_000), (9_000, 20_000)], 90)
    sit = Situation(OWN, [acc, Traffic(wp, 800, "wp")], horizon=300)
    t = 37.5
    moved = []
    for x in sit.intruders:
        if isinstance(x, Aircraft):
            p, v = x.state_at(t)
            moved.append(x.replace(position=tuple(p), velocity=tuple(v)))
    # the waypoint plan from t: its remaining legs
    pts = np.vstack([wp.position(t), wp.waypoints[wp.waypoints[:, 1] > wp.position(t)[1]]])
    tail = Trajectory.from_waypoints(pts, 90)
    p0, v0 = OWN.state_at(t)
    own_t = OWN.replace(position=tuple(p0), velocity=tuple(v0))
    sit_t = Situation(own_t, [*moved, Traffic(tail, 800, "wp")], horizon=300)
    for kind in ("track", "speed"):
        for kin in (False, True):
            a = bands(sit, kind, t=t, lookahead=200, kinematic=kin)
            b = bands(sit_t, kind, lookahead=200, kinematic=kin)
            assert len(a.conflict) == len(b.conflict)
            assert np.allclose(np.array(a.conflict), np.array(b.conflict), atol=1e-6)


def test_kinematic_bands_are_lipschitz_in_the_turn() -> None:
    """The bound the search relies on: positions of two turns differ by at most
    V (T + 2 D0) |Δψ1 - Δψ2| at every time."""
    from bands_reference import flown

    sit = Situation(OWN, [INTRUDER], horizon=300)
    D0 = float(piece_duration(TURN_STEP, 100.0, sit.limits))
    L = 100.0 * (300.0 + 2.0 * D0)
    ts = np.linspace(0.0, 300.0, 601)
    for a, b in ((30.0, 30.7), (91.999, 92.0), (2.0, 2.001), (150.0, 179.9)):
        pa = flown(sit, "track", 90.0 + a, True).position(ts)
        pb = flown(sit, "track", 90.0 + b, True).position(ts)
        gap = float(np.hypot(*(pa - pb).T).max())
        assert gap <= L * math.radians(b - a) * (1 + 1e-9)


# --------------------------------------------------------------------------- properties
def _aircraft(draw: st.DrawFn, accelerating: bool) -> Aircraft:
    ang = draw(st.floats(-math.pi, math.pi))
    dist = draw(st.floats(4_000.0, 25_000.0))
    hd = draw(st.floats(-math.pi, math.pi))
    sp = draw(st.floats(20.0, 160.0))
    acc = (draw(st.floats(-0.5, 0.5)), draw(st.floats(-0.5, 0.5))) if accelerating else (0, 0)
    return Aircraft(
        (dist * math.cos(ang), dist * math.sin(ang)),
        (sp * math.cos(hd), sp * math.sin(hd)),
        draw(st.floats(200.0, 1_500.0)),
        acceleration=acc,
    )


@st.composite
def situations(draw: st.DrawFn) -> Situation:
    n = draw(st.integers(1, 4))
    intr = [_aircraft(draw, draw(st.booleans())) for _ in range(n)]
    own = Aircraft((0, 0), (draw(st.floats(60.0, 140.0)), 0.0), draw(st.floats(200.0, 1000.0)))
    return Situation(own, intr, horizon=draw(st.floats(100.0, 300.0)))


@settings(max_examples=10)
@given(situations(), st.sampled_from(["track", "speed"]))
def test_instantaneous_bands_agree_with_sweep_and_bisection(sit: Situation, kind: str) -> None:
    _agree(sit, kind, False, 240 if kind == "track" else 120)


@settings(max_examples=6)
@given(situations(), st.sampled_from(["track", "speed"]))
def test_kinematic_bands_agree_with_sweep_and_bisection(sit: Situation, kind: str) -> None:
    _agree(sit, kind, True, 240 if kind == "track" else 120)


def test_traffic_and_zones_agree_with_sweep_and_bisection() -> None:
    own = Aircraft((0, 0), (100, 0), 500)
    dog = Trajectory.from_waypoints([(15e3, 8e3), (10e3, 0), (12e3, -9e3)], 80)
    acc = Trajectory.from_controls(
        (20e3, 5e3), (-60, -20), [0, 40, 90, 150], [(0.5, 0), (0, -0.8), (0.2, 0.3)]
    )
    u_shape = Zone.polygon(
        [(9e3, -1e3), (11e3, -1e3), (11e3, 2e3), (10e3, 2e3), (10e3, 0), (9.5e3, 0),
         (9.5e3, 2e3), (9e3, 2e3)], margin=100,
    )  # fmt: skip
    sit = Situation(
        own,
        [Traffic(dog, 500, "dog"), Traffic(acc, 700, "acc")],
        [u_shape, Zone.circle((9e3, -6e3), 1500)],
        horizon=150,
    )
    for kind in ("track", "speed"):
        for kin in (False, True):
            b = _agree(sit, kind, kin, 120 if kind == "track" else 60)
            assert b.conflict and b.clear


def test_zone_window_minima_are_the_certificate_per_window() -> None:
    """Zone.window_minima (the bands' vectorised use of the polygon certificate) equals
    window_clearance window by window wherever the path stays outside the zone; inside, it is
    a clearance the path actually reaches there: negative, and never below the exact minimum
    (so the bands' Lipschitz proofs, which need no more than that, stay sound)."""
    rng = np.random.default_rng(3)
    zones = [
        Zone.polygon([(0, 0), (3e3, 0), (3e3, 3e3), (2e3, 3e3), (2e3, 1e3), (1e3, 1e3),
                      (1e3, 3e3), (0, 3e3)], margin=50),
        Zone.circle((1e3, -2e3), 700, margin=20),
    ]  # fmt: skip
    p = rng.uniform(-4e3, 6e3, size=(40, 2))
    v = rng.normal(size=(40, 2)) * 60
    a = rng.normal(size=(40, 2)) * 0.5
    T = rng.uniform(5, 120, size=40)
    for z in zones:
        got = z.window_minima(p, v, a, T, 150.0)
        n_inside = 0
        for w in range(40):
            want = z.window_clearance(p[w : w + 1], v[w : w + 1], a[w : w + 1], T[w : w + 1], 150.0)
            t = np.linspace(0.0, T[w], 2001)
            pts = p[w] + t[:, None] * (v[w] + 0.5 * t[:, None] * a[w])
            entered = bool((z.signed_distance(pts) < 0.0).any())
            if not entered:
                assert got[w] == pytest.approx(want.min_clearance, abs=1e-9)
            else:
                n_inside += 1
                assert want.min_clearance - 1e-9 <= got[w] < -150.0 - z.margin
        if z.kind == "polygon":
            assert n_inside > 0  # the test reaches the inside case


def test_no_hazards_and_a_current_speed_outside_the_range() -> None:
    alone = Situation(OWN, (), horizon=100)
    b = bands(alone, "speed")
    assert b.conflict == [] and not b.conflict_now and b.clear == [b.range]
    lim = Limits(v_min=120.0, v_max=200.0)
    sit = Situation(OWN, [INTRUDER], horizon=300, limits=lim)
    s = bands(sit, "speed")
    assert s.range == (120.0, 200.0) and s.current == 100.0 and s.conflict_now
    # up: the first clear speed above 100 m/s in [120, 200] is the band's upper edge 400/3
    assert s.resolution("up") == pytest.approx(400.0 / 3.0)
    assert s.resolution("down") == -math.inf


def test_kinematic_bands_of_a_symmetric_encounter_are_symmetric() -> None:
    """Head-on: turning right by x and left by x are mirror images, so the kinematic band is
    symmetric about the current track (both turn sides of the search agree)."""
    head_on = Aircraft((10_000, 10_000), (-100, 0), 1000, name="head-on")
    for kin in (False, True):
        b = bands(Encounter(OWN, head_on, 300), "track", kinematic=kin)
        ((lo, hi),) = b.conflict
        assert (lo - 90.0) + (hi - 90.0) == pytest.approx(0.0, abs=1e-7)
        assert b.resolution("right") - 90.0 == pytest.approx(90.0 - b.resolution("left"))


def test_doctests() -> None:
    import doctest

    import ptcot_opt.conflict_bands as module

    assert doctest.testmod(module, raise_on_error=True).failed == 0


# --------------------------------------------------------------------------- many-vertex zones
def _star(n: int, rng: np.random.Generator, centre: tuple[float, float], r: float) -> Zone:
    """A star-shaped (concave) polygon of ``n`` vertices: radii in [0.5 r, r]."""
    ang = np.sort(rng.uniform(0.0, 2.0 * math.pi, n))
    ang += np.linspace(0.0, 1e-3, n)  # distinct
    rad = rng.uniform(0.5 * r, r, n)
    pts = [
        (centre[0] + a * math.cos(b), centre[1] + a * math.sin(b))
        for a, b in zip(rad, ang, strict=True)
    ]
    return Zone.polygon(pts, name="star")


@settings(max_examples=6, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), n=st.integers(12, 60))
def test_many_vertex_polygons_agree_with_the_sweep(seed: int, n: int) -> None:
    """The per-primitive closed form of a polygon's straight-flight bands (O(E log E)) against
    the sweep and bisection of the exact certificate: concave stars of 12-60 vertices, the own
    aircraft outside, beside, or within its separation of the zone."""
    rng = np.random.default_rng(seed)
    zone = _star(n, rng, (float(rng.uniform(3e3, 9e3)), float(rng.uniform(-3e3, 3e3))), 3e3)
    start = (float(rng.uniform(-2e3, 2e3)), float(rng.uniform(-2e3, 2e3)))
    own = Aircraft(start, (100.0, 0.0), float(rng.uniform(50.0, 600.0)))
    sit = Situation(own, (), [zone], horizon=float(rng.uniform(40.0, 150.0)))
    for kind in ("track", "speed"):
        b = _agree(sit, kind, False, 360 if kind == "track" else 150)
        assert b.complete


def test_a_400_vertex_polygon_stays_small(tmp_path) -> None:
    """bands() and bands-resolution against a 400-vertex polygon (a circle drawn as one) in a
    subprocess: peak resident memory under 1.5 GB (issue 29)."""
    import subprocess
    import sys

    # the child's own peak (VmHWM, kB): its ru_maxrss would carry this process's peak across
    # the fork and exec, so the bound would depend on what the suite ran before
    code = """
import math
from ptcot_opt import Aircraft, Situation, Zone, avoid, bands
a = [2 * math.pi * k / 400 for k in range(400)]
pts = [(15000 + 5000 * math.cos(x), 2000 + 5000 * math.sin(x)) for x in a]
sit = Situation(Aircraft((0, 0), (100, 0), 1000), [Aircraft((10000, -10000), (0, 100), 1000)],
                [Zone.polygon(pts)], horizon=300)
for kinematic in (False, True):
    for kind in ("track", "speed"):
        assert bands(sit, kind, kinematic=kinematic).complete
plan = avoid(sit, "bands-resolution")
assert plan.safe, plan.message
print(next(int(ln.split()[1]) for ln in open("/proc/self/status") if ln.startswith("VmHWM:")))
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert int(r.stdout.split()[-1]) * 1024 < 1.5e9


def test_an_absurd_look_ahead_ends_at_the_work_budget() -> None:
    """At a 10⁹ s look-ahead the kinematic search's Lipschitz constant asks for ever finer
    cells: it stops at its evaluation budget, says so, and stays small (issue 29)."""
    from ptcot_opt.conflict_bands import MAX_EVALUATIONS

    sit = Situation(OWN, [INTRUDER], [Zone.polygon([(0, 0), (4e3, 0), (2e3, 3e3)])], horizon=300)
    b = bands(sit, "track", kinematic=True, lookahead=1e9)
    assert not b.complete and b.stats["cut"] == "evaluations"
    assert b.stats["evaluations"] <= MAX_EVALUATIONS
    assert b.as_dict()["stats"]["cut"] == "evaluations"
    assert bands(sit, "track", kinematic=True).complete
