"""thesis-position-smooth: the §4.3 B-spline, its chords, its certificate and its repair."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.interpolate import BSpline

from ptcot_opt import FormulationError, Limits, Status, avoid, scenarios
from ptcot_opt.planners.rules.position import PositionChange
from ptcot_opt.planners.rules.smooth import (
    THESIS_KNOTS,
    SmoothPositionChange,
    chord_points,
    control_polygon,
)

CASES = list(scenarios.iter_thesis_cases(("5.1", "5.5")))


def _dist_to_polyline(q: np.ndarray, pts: np.ndarray) -> np.ndarray:
    a, b = pts[:-1], pts[1:]
    ab = b - a
    w = np.clip(((q[:, None, :] - a) * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
    foot = a + w[..., None] * ab
    return np.hypot(*(q[:, None, :] - foot).transpose(2, 0, 1)).min(axis=1)


def test_polygon_and_knots():
    dog = avoid(scenarios.thesis("5.1", 1), "thesis-position").manoeuvre
    assert isinstance(dog, PositionChange)
    poly = control_polygon(dog)
    assert poly.shape == (11, 2)
    assert np.allclose(poly[0::2], dog.polygon())
    assert np.allclose(poly[1::2], 0.5 * (dog.polygon()[:-1] + dog.polygon()[1:]))
    assert len(THESIS_KNOTS) == 14 == poly.shape[0] + 2 + 1
    spline = BSpline(np.array(THESIS_KNOTS), poly, 2)
    ends = spline(np.array([0.0, 1.0]))
    assert np.allclose(ends, poly[[0, -1]])  # clamped
    # approximating: the curve does not pass through U'2 or U'3
    curve = spline(np.linspace(0, 1, 20001))
    for k in (4, 6):
        assert np.hypot(*(curve - poly[k]).T).min() > 50.0


@pytest.mark.parametrize("tol", [0.5, 1.0, 10.0])
def test_chords_stay_within_tolerance(tol):
    dog = avoid(scenarios.thesis("5.1", 5), "thesis-position").manoeuvre
    spline = BSpline(np.array(THESIS_KNOTS), control_polygon(dog), 2)
    pts = chord_points(spline, tol)
    curve = spline(np.linspace(0, 1, 12001))
    assert _dist_to_polyline(curve, pts).max() <= tol * (1 + 1e-9)
    # not wastefully fine either: halving the tolerance needs more chords
    assert len(chord_points(spline, tol / 4)) > len(pts)


@pytest.mark.parametrize(("table", "case"), CASES)
def test_thesis_spline_is_not_clear_and_says_so(table, case):
    enc = scenarios.thesis(table, case)
    plan = avoid(enc, "thesis-position-smooth")
    assert plan.status is Status.UNCERTIFIED
    assert plan.certificate is not None and not plan.certificate.ok
    assert plan.min_separation < enc.required_separation
    assert "loses separation" in plan.message and "repair=True" in plan.message


@pytest.mark.parametrize(("table", "case"), CASES)
def test_repair_certifies_every_thesis_case(table, case):
    enc = scenarios.thesis(table, case)
    plan = avoid(enc, "thesis-position-smooth", repair=True)
    assert plan.status is Status.FEASIBLE and plan.safe
    m = plan.manoeuvre
    assert isinstance(m, SmoothPositionChange) and m.repaired
    assert 1.0 < m.repair_factor < 1.1
    assert f"x{m.repair_factor:.4f}" in plan.message
    assert plan.min_separation >= enc.required_separation
    # the chords still turn instantaneously at their joints, but by far less than the
    # dog-leg's 45° (at most ~12° with 1 m chords in these cases)
    v = plan.trajectory.v
    kinks = np.abs(np.diff(np.unwrap(np.arctan2(v[:, 1], v[:, 0]))))
    assert kinks.max() < math.radians(15.0)
    json.dumps(m.as_dict(), allow_nan=False)


def test_flown_at_nominal_speed_then_back_on_the_line():
    enc = scenarios.thesis("5.1", 5)
    plan = avoid(enc, "thesis-position-smooth", repair=True)
    m = plan.manoeuvre
    speeds = np.hypot(*plan.trajectory.v.T)
    assert np.allclose(speeds, enc.own.speed)
    u = enc.own.v / enc.own.speed
    n = np.array([-u[1], u[0]])
    for t in (m.t_end, m.t_end + 50.0):
        p = plan.trajectory.position(t)
        assert abs((p - enc.own.p) @ n) < 1e-6  # on the nominal line
    assert np.allclose(plan.trajectory.velocity(m.t_end + 1.0), enc.own.v)
    assert np.allclose(plan.trajectory.position(m.t_end), enc.goal_point)


def test_repair_can_fail_and_says_so():
    plan = avoid(scenarios.thesis("5.1", 1), "thesis-position-smooth", repair=True,
                 max_factor=1.001)  # fmt: skip
    assert plan.status is Status.UNCERTIFIED and "repair failed" in plan.message


def test_infeasible_dogleg_propagates():
    plan = avoid(scenarios.thesis("5.1", 3), "thesis-position-smooth", delta_theta_deg=15.0)
    # the dog-leg search found no clear turn time: not-found, not a proof (issue 11)
    assert plan.status is Status.NOT_FOUND and plan.message.startswith("no dog-leg to smooth")
    late = avoid(scenarios.thesis("5.1", 3), "thesis-position-smooth",
                 limits=Limits(reaction_time=150.0))  # fmt: skip
    assert late.status is Status.INFEASIBLE and "proof" in late.message


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"tolerance": 0.0}, "tolerance"),
        ({"repair": "yes"}, "repair"),
        ({"max_factor": 1.0}, "max_factor"),
        ({"side": "up"}, "side"),
        ({"knots": (0, 1)}, "knots"),
    ],
)
def test_option_errors(options, match):
    with pytest.raises(FormulationError, match=match):
        avoid(scenarios.thesis("5.1", 1), "thesis-position-smooth", **options)


def test_a_side_option_is_taken():
    plan = avoid(scenarios.thesis("5.1", 1), "thesis-position-smooth", side="right")
    assert math.isfinite(plan.min_separation)


def test_time_limit_is_honoured():
    plan = avoid(scenarios.thesis("5.1", 1), "thesis-position-smooth", time_limit=1e-6)
    assert plan.status is Status.NOT_FOUND
    assert plan.message.startswith("no dog-leg to smooth") and "time limit" in plan.message
