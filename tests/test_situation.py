"""``situation``: the Situation model (hazard names, the one-intruder Encounter, conflicts
sorted by the start of the loss), Limits' checks and defaults, and bad encounters."""

from __future__ import annotations

import math

import pytest

from ptcot_opt import Aircraft, Encounter, Limits, ScenarioError, scenarios
from ptcot_opt.hazards import Zone
from ptcot_opt.situation import (
    DEFAULT_A_MAX,
    DEFAULT_TURN_RATE_MAX,
    V_MAX_FACTOR,
    V_MIN_FACTOR,
    Situation,
    conflicts,
)

H = 300.0
OWN = Aircraft((0.0, 0.0), (100.0, 0.0), 500.0, name="own")


def test_situation_names_and_single_intruder_access() -> None:
    a = Aircraft((10_000, -5000), (0, 100), 500)
    b = Aircraft((20_000, 5000), (0, -100), 500, name="B")
    z = Zone.circle((15_000, 0), 1000)
    sit = Situation(OWN, [a, b, a], [z, Zone.polygon([(0, 5e3), (1e3, 5e3), (0, 6e3)], name="P")],
                    horizon=H)  # fmt: skip
    assert sit.hazard_names == ("T0", "B", "T2", "Z0", "P")
    assert sit.n_hazards == 5 and not sit.single
    with pytest.raises(ScenarioError, match="intruder: this situation has 3 intruders"):
        _ = sit.intruder
    enc = Encounter(OWN, a, H)
    assert isinstance(enc, Situation) and enc.single and enc.intruder is a
    assert enc.required_separation == 1000.0
    assert enc.replace(horizon=100.0).horizon == 100.0
    assert isinstance(enc.replace(horizon=100.0), Encounter)
    with pytest.raises(ScenarioError, match="intruders\\[1\\]: expected an Aircraft or a Traffic"):
        Situation(OWN, [a, "b"], horizon=H)  # type: ignore[list-item]
    with pytest.raises(ScenarioError, match="zones\\[0\\]: expected a Zone"):
        Situation(OWN, [a], [(0, 0)], horizon=H)  # type: ignore[list-item]
    with pytest.raises(ScenarioError, match="horizon: must be > 0"):
        Situation(OWN, [a], horizon=-1)


def test_encounter_keeps_its_positional_order() -> None:
    a = Aircraft((10_000, -5000), (0, 100), 500)
    enc = Encounter(OWN, a, 250, Limits(a_max=3))
    assert (enc.own, enc.intruder, enc.horizon, enc.limits.a_max) == (OWN, a, 250, 3)
    with pytest.raises(AttributeError):
        enc.horizon = 5  # type: ignore[misc]


def test_conflicts_are_sorted_by_the_start_of_the_loss() -> None:
    late = Aircraft((20_000, -20_000), (0, 100), 500, name="late")
    early = Aircraft((8000, -8000), (0, 100), 500, name="early")
    zone = Zone.polygon([(14e3, -1e3), (16e3, -1e3), (16e3, 1e3), (14e3, 1e3)], name="box")
    far = Zone.circle((0, 50_000), 1000, name="far")
    sit = Situation(OWN, [late, early], [zone, far], horizon=H)
    got = conflicts(sit)
    assert [c.name for c in got] == ["early", "box", "late"]
    assert [c.kind for c in got] == ["intruder", "zone", "intruder"]
    box = got[1]
    # the own aircraft (radius 500) reaches x = 13 500 m at t = 135 s and leaves at 165 s
    assert box.intervals == (pytest.approx((135.0, 165.0)),)
    assert box.min_clearance == pytest.approx(-1000.0 - 500.0)  # 1 km deep, minus its radius
    assert sit.conflicts() == got


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"v_min": -1}, "v_min"),
        ({"v_max": 0}, "v_max"),
        ({"v_min": 100, "v_max": 50}, "v_min"),
        ({"a_max": 0}, "a_max"),
        ({"a_max": math.nan}, "a_max"),
        ({"turn_rate_max": -0.1}, "turn_rate_max"),
        ({"reaction_time": -1}, "reaction_time"),
        ({"margin": -5}, "margin"),
        ({"max_heading_change": 4.0}, "max_heading_change"),
    ],
)
def test_bad_limits(kw: dict[str, float], field: str) -> None:
    with pytest.raises(ScenarioError, match=field):
        Limits(**kw)


def test_limits_defaults_resolve_against_nominal_speed() -> None:
    assert Limits().speed_bounds(100.0) == (50.0, 200.0)
    assert Limits(v_min=60).speed_bounds(100.0) == (60.0, 200.0)
    assert Limits().turn_rate_max == pytest.approx(math.radians(3))
    assert Limits().a_max == 2.0
    # the defaults are named once (situation.py), and the planners read them from there
    assert (Limits().a_max, Limits().turn_rate_max) == (DEFAULT_A_MAX, DEFAULT_TURN_RATE_MAX)
    assert Limits().speed_bounds(80.0) == (V_MIN_FACTOR * 80.0, V_MAX_FACTOR * 80.0)


def test_bad_encounter() -> None:
    enc = scenarios.thesis("5.1", 1)
    with pytest.raises(ScenarioError, match="horizon"):
        Encounter(enc.own, enc.intruder, -1.0)
    with pytest.raises(ScenarioError, match="intruder"):
        Encounter(enc.own, "x", 10.0)  # type: ignore[arg-type]
    with pytest.raises(ScenarioError, match="own.velocity"):
        Encounter(enc.own.replace(velocity=(0, 0)), enc.intruder, 10.0)


def test_situation_accepts_zones_only() -> None:
    own = Aircraft((0, 0), (100, 0), 500)
    sit = Situation(own, (), [Zone.circle((10_000, 0), 1000)], horizon=200)
    assert [c.kind for c in conflicts(sit)] == ["zone"]
