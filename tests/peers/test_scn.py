"""``peers.scn``: the .scn export of situations and suites, ISA CAS, and the SYN commands
(pyproj only)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from ptcot_opt import Aircraft, Encounter, ScenarioError

pytest.importorskip("pyproj")

from ptcot_opt.peers.geo import LocalPlane
from ptcot_opt.peers.scn import KTS, isa_tas_to_cas, situations_scn, suite_scn, syn_commands


def test_isa_cas_is_blueskys() -> None:
    # values of bluesky.tools.aero.vtas2cas (1.1.1)
    assert isa_tas_to_cas(200.0, 0.0) == pytest.approx(200.0, abs=1e-6)
    assert isa_tas_to_cas(230.0, 6096.0) == pytest.approx(173.5098002163577, rel=1e-12)
    assert isa_tas_to_cas(240.0, 12500.0) == pytest.approx(123.976302779657, rel=1e-12)


_CRE = re.compile(r"CRE (\w+),(\w+),([-\d.]+),([-\d.]+),([-\d.]+),([-\d.]+),([-\d.]+)$")


def test_situations_scn_round_trip() -> None:
    enc = Encounter(
        Aircraft((0.0, 0.0), (200.0, 0.0), 4630.0, name="own"),
        Aircraft((20_000.0, 25_000.0), (0.0, -180.0), 4630.0, name="int"),
        300.0,
    )
    text = situations_scn([enc, enc], origin=(45.0, 10.0), spacing=300_000.0)
    rows = [_CRE.search(line) for line in text.splitlines() if "CRE" in line]
    assert [m.group(1) for m in rows if m] == ["S0_OWN", "S0_INT", "S1_OWN", "S1_INT"]
    assert all(line.startswith(("#", "00:00:00.00>")) for line in text.splitlines())
    got = [m.groups() for m in rows if m][:2]
    lat = np.array([float(g[2]) for g in got])
    lon = np.array([float(g[3]) for g in got])
    plane = LocalPlane(float(lat[0]), float(lon[0]))
    xy = plane.xy(lat, lon)
    np.testing.assert_allclose(xy[1] - xy[0], [20_000.0, 25_000.0], atol=0.5)
    # the written compass heading and speed fly the plane velocity (north is y at the centre
    # only: the intruder's south is 0.19° off the plane's -y, the meridians' convergence)
    hdg = np.radians([float(g[4]) for g in got])
    tas = np.array([200.0, 180.0])
    v = plane.velocity(lat, lon, tas * np.sin(hdg), tas * np.cos(hdg))
    np.testing.assert_allclose(v, [[200.0, 0.0], [0.0, -180.0]], atol=1e-3)
    cas = [float(g[6]) * KTS for g in got]
    want = [isa_tas_to_cas(200.0, 6096.0), isa_tas_to_cas(180.0, 6096.0)]
    assert cas == pytest.approx(want, rel=1e-5)


def test_suite_scn_and_syn_commands() -> None:
    text = suite_scn("random-multi", n=3, seed=1)
    assert text.startswith("# random-multi-bluesky-n3-s1")
    assert sum("CRE S" in line for line in text.splitlines()) >= 3 * 3
    assert syn_commands("SUPER", "8") == ("PLUGINS LOAD SYNTHETIC", "SYN SUPER 8")
    assert len(syn_commands("WALL")) == 21
    assert len(syn_commands("MATRIX", "3")) == 12
    with pytest.raises(ScenarioError, match="MATRIX"):
        syn_commands("MATRIX")
    with pytest.raises(ScenarioError, match="geometry"):
        syn_commands("NOPE")


def test_sim_scn_writes_the_same_traffic() -> None:
    """A closed-loop scenario as .scn: the zone and look-ahead first, then per aircraft its
    creation, its goal as its waypoint and its deletion at the goal (issue 32, item 3)."""
    from ptcot_opt.peers.scn import sim_scn
    from ptcot_opt.sim import SimAircraft, SimScenario, flows

    a, b = flows(2, radius=750.0).aircraft
    b = SimAircraft(b.name, b.position, b.velocity, b.radius, b.goal, cooperative=False)
    text = sim_scn(SimScenario("pair", (a, b)), lookahead=240.0)
    cmds = [ln.split(">", 1)[1] for ln in text.splitlines() if ">" in ln]
    assert cmds[:2] == [f"ZONER {1500.0 / 1852.0:.6f}", "DTLOOK 240"]
    plane = LocalPlane(0.0, 0.0)
    for ac in (a, b):
        acid = ac.name.upper()
        (cre,) = [c for c in cmds if c.startswith(f"CRE {acid},")]
        m = _CRE.match(cre)
        assert m is not None
        xy = plane.xy(np.array([float(m.group(3))]), np.array([float(m.group(4))]))[0]
        np.testing.assert_allclose(xy, ac.position, atol=1e-3)
        (wpt,) = [c for c in cmds if c.startswith(f"ADDWPT {acid},")]
        lat, lon = (float(x) for x in wpt.split(",")[1:3])
        np.testing.assert_allclose(
            plane.xy(np.array([lat]), np.array([lon]))[0], ac.goal, atol=1e-2
        )
        (dele,) = [c for c in cmds if c.startswith(f"ATDIST {acid},")]
        assert dele.endswith(f",{750.0 / 1852.0:.6f},DEL {acid}")
    assert [c for c in cmds if c.startswith("RESOOFF")] == [f"RESOOFF {b.name.upper()}"]
    with pytest.raises(ScenarioError, match="lookahead"):
        sim_scn(SimScenario("pair", (a,)), lookahead=0.0)
