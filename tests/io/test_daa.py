"""DAIDALUS .daa files: round trips (flat and lat/lon), units, the first time step, bad files."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ptcot_opt import Aircraft, Encounter, ScenarioError, detect, scenarios
from ptcot_opt.io.daa import daa_encounters, dump_daa, load_daa, read_daa_table

pyproj = pytest.importorskip("pyproj")

KNOT = 1852.0 / 3600.0

# a DAIDALUS-style geodetic file: comma separated, "unitless" first unit, vx/vy in knots
GEO = """\
## made-up head-on encounter in the DAIDALUS layout
NAME,     lat,    lon,    alt,    vx,     vy,     vz,     time
 unitless,   [deg],    [deg],   [ft],    [knot],   [knot],   [fpm],  [s]
Ownship, 33.80, -117.00, 17000.0, 0.0, 200.0, 0.0, 10.0
Intruder, 34.50, -117.003, 17000.0, 0.0, -600.0, 0.0, 10.0
Ownship, 33.81, -117.00, 17000.0, 0.0, 200.0, 0.0, 11.0
Intruder, 34.40, -117.003, 17000.0, 0.0, -600.0, 0.0, 11.0
"""


def _rel(enc: Encounter) -> tuple[np.ndarray, ...]:
    return (
        np.subtract(enc.intruder.position, enc.own.position),
        np.array(enc.own.velocity),
        np.array(enc.intruder.velocity),
        np.array(enc.intruder.acceleration),
    )


def _write(tmp_path, text, name="enc.daa"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("units", ["si", "aviation"])
def test_flat_round_trip(tmp_path, units):
    enc = scenarios.thesis("5.1", 5)
    p = tmp_path / "t.daa"
    dump_daa(enc, units=units, path=p)
    back = load_daa(p, radius=1000.0)
    assert back.own.position == pytest.approx(enc.own.position, abs=1e-6)
    assert back.intruder.position == pytest.approx(enc.intruder.position, abs=1e-6)
    assert back.own.velocity == pytest.approx(enc.own.velocity, abs=1e-9)
    assert back.intruder.velocity == pytest.approx(enc.intruder.velocity, abs=1e-9)
    assert back.name == "t" and back.own.name == "UAV" and back.intruder.name == "target"
    c0, c1 = enc.conflict(), back.conflict()
    assert np.allclose(c1.intervals, c0.intervals, atol=1e-6)


@pytest.mark.parametrize("projection", ["aeqd", "sphere"])
@pytest.mark.parametrize("origin", [(45.0, 7.0), (-33.9, 151.2), (64.1, -21.9)])
def test_latlon_round_trip(tmp_path, projection, origin):
    enc = scenarios.thesis("5.1", 5)
    p = tmp_path / "g.daa"
    dump_daa(enc, form="latlon", units="aviation", origin=origin, projection=projection, path=p)
    back = load_daa(p, radius=1000.0, projection=projection)
    assert back.own.position == (0.0, 0.0)  # projected on a plane centred on the ownship
    for got, want in zip(_rel(back), _rel(enc), strict=True):
        assert got == pytest.approx(want, abs=1e-5)
    assert np.allclose(back.conflict().intervals, enc.conflict().intervals, atol=1e-5)


def test_accelerating_round_trip_and_the_first_time_step(tmp_path):
    own = Aircraft((0.0, 0.0), (120.0, 10.0), 800.0, name="own")
    intr = Aircraft((9000.0, -7000.0), (-40.0, 90.0), 600.0, acceleration=(0.2, -0.1), name="t1")
    enc = Encounter(own, intr, 300.0)
    for form in ("flat", "latlon"):
        p = tmp_path / f"acc-{form}.daa"
        text = dump_daa(enc, form=form, origin=(51.5, -0.1), steps=4, dt=2.0, t0=46.0, path=p)
        assert text.splitlines()[0].split()[-2:] == ["ax", "ay"]
        back = load_daa(p, radius=800.0, intruder_radius=600.0)
        assert back.intruder.radius == 600.0
        for got, want in zip(_rel(back), _rel(enc), strict=True):
            assert got == pytest.approx(want, abs=1e-5)
    # the encounter is the first time step even when later rows differ
    lines = (tmp_path / "acc-flat.daa").read_text().splitlines()
    table = read_daa_table(tmp_path / "acc-flat.daa")
    assert table.columns["time"][0] == 46.0 and len(lines) == 2 + 8


def test_daidalus_style_geodetic_file(tmp_path):
    p = _write(tmp_path, GEO, "h.daa")
    enc = load_daa(p, radius=500.0)
    assert enc.own.velocity == pytest.approx((0.0, 200 * KNOT), abs=1e-6)
    # true south at the intruder is a hair off grid south (meridian convergence): the speed
    # is kept and the direction is within 0.01 degrees
    assert math.hypot(*enc.intruder.velocity) == pytest.approx(600 * KNOT, rel=1e-5)
    vx, vy = enc.intruder.velocity
    assert abs(math.degrees(math.atan2(vx, -vy))) < 0.01
    geod = pyproj.Geod(ellps="WGS84")
    az, _, dist = geod.inv(-117.0, 33.80, -117.003, 34.50)
    # azimuthal equidistant: the distance and the azimuth from the centre are exact
    assert math.hypot(*enc.intruder.position) == pytest.approx(dist, rel=1e-9)
    x, y = enc.intruder.position
    assert math.degrees(math.atan2(x, y)) == pytest.approx(az, abs=1e-9)
    # the sphere is within a few tenths of a percent of the ellipsoid
    sph = load_daa(p, radius=500.0, projection="sphere")
    assert math.hypot(*sph.intruder.position) == pytest.approx(dist, rel=5e-3)
    # the second time step (t = 11 s) is ignored: the encounter is the first one
    assert enc.conflict().conflict
    assert detect(enc.own, enc.intruder, 300).intervals == enc.conflict().intervals


def test_default_units_and_trk_gs(tmp_path):
    # no units row: DAIDALUS defaults (nmi, knot); tracks are compass degrees
    text = "NAME sx sy sz trk gs vs\nown 0 0 0 90 100 0\nintr 10 1 0 270 120 0\n"
    enc = load_daa(_write(tmp_path, text), radius=1000.0)
    assert enc.intruder.position == pytest.approx((10 * 1852.0, 1852.0))
    assert enc.own.velocity == pytest.approx((100 * KNOT, 0.0), abs=1e-9)
    assert enc.intruder.velocity == pytest.approx((-120 * KNOT, 0.0), abs=1e-9)
    # other units and aliases
    text = (
        "name x y vx vy t\n[none] [km] [ft] [m/s] [kph] [min]\nA 1 1000 10 36 0.5\nB 2 0 0 0 0.5\n"
    )
    enc = load_daa(_write(tmp_path, text, "b.daa"), radius=100.0)
    assert enc.own.position == pytest.approx((1000.0, 304.8))
    assert enc.own.velocity == pytest.approx((10.0, 10.0))


def test_several_intruders(tmp_path):
    text = (
        "NAME sx sy vx vy time\n[none] [m] [m] [m/s] [m/s] [s]\n"
        "own 0 0 100 0 0\nA 5000 0 -100 0 0\nB 0 5000 0 -100 0\nown 100 0 100 0 1\n"
    )
    p = _write(tmp_path, text, "multi.daa")
    with pytest.raises(ScenarioError, match=r"intruder: .*2 traffic aircraft \(A, B\)"):
        load_daa(p, radius=500.0)
    assert load_daa(p, radius=500.0, intruder="B").intruder.position == (0.0, 5000.0)
    assert load_daa(p, radius=500.0, intruder=0).intruder.name == "A"
    with pytest.raises(ScenarioError, match="intruder: index 5"):
        load_daa(p, radius=500.0, intruder=5)
    encs = daa_encounters(p, radius=500.0)
    assert [e.name for e in encs] == ["multi:A", "multi:B"]
    # a directory of .daa and .toml files is a suite
    (tmp_path / "c.toml").write_text(scenarios.dump_toml(scenarios.thesis("5.1", 1)))
    suite = scenarios.load_suite(tmp_path, radius=500.0)
    # a file with several intruders is one situation (issue 12); daa_split keeps the old way
    assert [e.name for e in suite] == ["T5.1-c1", "multi"]
    assert [x.name for x in suite[1].intruders] == ["A", "B"]
    split = scenarios.load_suite(tmp_path, radius=500.0, daa_split=True)
    assert [e.name for e in split] == ["T5.1-c1", "multi:A", "multi:B"]
    with pytest.raises(ScenarioError, match="radius: .*carries no radius"):
        scenarios.load_suite(tmp_path)
    assert len(scenarios.load_suite(p, radius=500.0)) == 1
    sit = scenarios.daa_situation(p, radius=500.0)
    assert sit.own.name == "own" and len(sit.intruders) == 2 and sit.horizon == 300.0


HDR = "NAME sx sy vx vy time\n[none] [m] [m] [m/s] [m/s] [s]\n"


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", "empty .daa file"),
        ("# only a comment\n", "empty .daa file"),
        ("sx sy vx vy\n0 0 1 1\n", "no NAME column"),
        ("sx NAME sy vx vy\n", "first column must be NAME"),
        ("NAME sx vx vy\nA 0 1 1\nB 1 1 1\n", "no 'sy' column"),
        ("NAME sx sy lat lon vx vy\n", "mixes sx/sy and lat/lon"),
        ("NAME sx sy vx vy trk gs\n", "mixes vx/vy and trk/gs"),
        ("NAME sx sy vz\nA 0 0 0\n", "no velocity columns"),
        ("NAME sx sy vx\nA 0 0 0\n", "no 'vy' column"),
        ("NAME sx sy vx vy ax\n", "both ax and ay"),
        ("NAME sx x sy vx vy\n", "both give 'sx'"),
        ("NAME sx sy vx vy\n[none] [m] [m] [m/s]\n", "units row has 4 entries"),
        ("NAME sx sy vx vy\n[none] [pc] [m] [m/s] [m/s]\n", "unknown length unit '\\[pc\\]'"),
        ("NAME sx sy vx vy\n[none] [deg] [m] [m/s] [m/s]\n", "that is a angle unit"),
        ("NAME sx sy vx vy\n[none] [none] [m] [m/s] [m/s]\n", "column 'sx' needs a length unit"),
        (HDR, "no aircraft rows"),
        (HDR + "A 0 0 1 1 0\nB 0 zero 1 1 0\n", r"enc.daa:4: column 'sy': expected a number"),
        (HDR + "A 0 0 1 1 0\nB 0 0 1 1\n", r"enc.daa:4: row has 5 entries"),
        (HDR + "A 0 0 1 1 0\nB 0 nan 1 1 0\n", "must be finite"),
        (HDR + "A 0 0 1 1 0\nB 0 0 1 1 1\n", "only the ownship 'A'"),
        (HDR + "A 0 0 1 1 0\nA 0 0 1 1 0\n", "'A' appears twice"),
        (HDR + "A 0 0 0 0 0\nB 5000 0 1 1 0\n", "own aircraft must be moving"),
        ("NAME lat lon trk gs\nA 95 0 0 100\nB 0 0 0 100\n", "column 'lat': outside"),
        ("NAME sx sy trk gs\nA 0 0 0 -100\nB 0 0 0 100\n", "column 'gs': must be >= 0"),
    ],
)
def test_bad_files_name_the_problem(tmp_path, text, match):
    with pytest.raises(ScenarioError, match=match):
        load_daa(_write(tmp_path, text), radius=500.0)


def test_bad_options(tmp_path):
    p = _write(tmp_path, HDR + "A 0 0 1 1 0\nB 5000 0 1 1 0\n")
    with pytest.raises(ScenarioError, match="radius: must be > 0"):
        load_daa(p, radius=-1.0)
    with pytest.raises(ScenarioError, match="intruder_radius"):
        load_daa(p, radius=10.0, intruder_radius=0.0)
    with pytest.raises(ScenarioError, match="cannot read"):
        load_daa(tmp_path / "missing.daa", radius=10.0)
    g = _write(tmp_path, GEO, "g.daa")
    with pytest.raises(ScenarioError, match="projection: expected"):
        load_daa(g, radius=10.0, projection="mercator")
    enc = scenarios.thesis("5.1", 1)
    with pytest.raises(ScenarioError, match="form:"):
        dump_daa(enc, form="kml")
    with pytest.raises(ScenarioError, match="units:"):
        dump_daa(enc, units="furlongs")
    with pytest.raises(ScenarioError, match="steps:"):
        dump_daa(enc, steps=0)


@pytest.mark.parametrize(
    ("rows", "match"),
    [
        ("A 1e300 0 1 1 0\nB 5000 0 1 1 0\n", r"enc.daa:\d: position: magnitude must be at most"),
        ("A 0 0 1e300 1 0\nB 5000 0 1 1 0\n", r"enc.daa:\d: velocity: magnitude must be at most"),
    ],
)
def test_values_beyond_the_sanity_bounds(tmp_path, rows, match):
    with pytest.raises(ScenarioError, match=match):
        load_daa(_write(tmp_path, HDR + rows), radius=500.0)
    p = _write(tmp_path, HDR + "A 0 0 1 1 0\nB 5000 0 1 1 0\n", "ok.daa")
    with pytest.raises(ScenarioError, match="radius: must be at most"):
        load_daa(p, radius=1e300)
    with pytest.raises(ScenarioError, match="horizon: must be at most"):
        load_daa(p, radius=5.0, horizon=1e300)


def test_geodetic_traffic_beyond_the_plane_is_an_error(tmp_path):
    far = (
        "NAME lat lon alt trk gs vs time\n[none] [deg] [deg] [ft] [deg] [knot] [fpm] [s]\n"
        "Own, 0, 0, 0, 90, 100, 0, 0\nFar, 0, 180, 0, 0, 100, 0, 0\n"
    )
    with pytest.raises(ScenarioError, match=r"far.daa:4: 'Far' is 200\d\d km from the ownship"):
        load_daa(_write(tmp_path, far, "far.daa"), radius=500.0, projection="sphere")
    near = far.replace("Far, 0, 180", "Far, 0, 10")  # about 1100 km: allowed
    assert load_daa(_write(tmp_path, near, "near.daa"), radius=500.0, projection="sphere")


def test_not_utf8(tmp_path):
    p = tmp_path / "bin.daa"
    p.write_bytes(b"NAME sx sy vx vy\n\xff\xfe\n")
    with pytest.raises(ScenarioError, match=r"bin.daa: not a UTF-8 text file \(byte 17 is 0xff\)"):
        read_daa_table(p)
    with pytest.raises(ScenarioError, match="is a directory"):
        read_daa_table(tmp_path)
