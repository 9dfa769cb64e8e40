"""sim.metrics (and sim.io): exact losses of separation (checked against brute-force sampling
here, never in the library), the rates, the files of a run and their readers."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from ptcot_opt import Zone
from ptcot_opt.sim import SimScenario, flows, random_airspace, simulate
from ptcot_opt.sim.io import EVENT_COLUMNS, read_tracks, write_run
from ptcot_opt.sim.metrics import evaluate

SUMMARY_KEYS = [
    "scenario", "method", "n_aircraft", "duration", "conflicts", "los", "ipr", "dep",
    "severity", "extra_path_m", "delay_s", "arrived", "plans", "compute_s", "wall_s",
]  # fmt: skip


@pytest.fixture(scope="module")
def dense():
    """20 aircraft at 400 per 10,000 NM² without resolution: several losses."""
    res = simulate(random_airspace(20, 400.0, seed=2), "none", duration=900, cd_dt=5.0)
    return res, evaluate(res)


def test_losses_are_exact_and_none_is_missed(dense):
    res, m = dense
    trs = res.trajectories()
    radii = [a.radius for a in res.scenario.aircraft]
    assert m.los >= 3
    found = {(r.i, r.j): r for r in m.losses}
    n = len(trs)
    for i in range(n):
        for j in range(i + 1, n):
            H = min(res.t_leave[i], res.t_leave[j])
            ts = np.linspace(0.0, H, int(H / 0.25) + 2)
            d = np.hypot(*(trs[i].position(ts) - trs[j].position(ts)).T)
            R = radii[i] + radii[j]
            if d.min() < R * (1 - 1e-9):
                assert (i, j) in found, (i, j)
            if (i, j) in found:
                assert found[(i, j)].min_distance <= d.min() + 1e-6
                assert d.min() < R + 200.0  # a sampled look close to the exact loss
    assert m.severity == max(r.severity for r in m.losses)
    assert all(0.0 <= r.severity <= 1.0 for r in m.losses)


def test_rates_and_counts(dense):
    res, m = dense
    assert m.conflicts == len(set(res.conflicts) | {(r.i, r.j) for r in m.losses})
    assert m.ipr == pytest.approx((m.conflicts - m.los) / m.conflicts)
    assert m.dep is None
    m2 = evaluate(res, baseline_conflicts=m.conflicts // 2)
    assert m2.dep == pytest.approx(m.conflicts / (m.conflicts // 2) - 1.0)
    assert evaluate(res, baseline_conflicts=0).dep is None
    np.testing.assert_allclose(m.extra_path, 0.0, atol=1e-6)  # straight routes
    np.testing.assert_allclose(m.delay, 0.0, atol=1e-6)
    assert m.arrived == int(res.arrived.sum())
    assert m.mean_density is not None and 0 < m.mean_density <= 400.0 + 1e-9


def test_summary_has_the_issue_keys_first(dense):
    res, m = dense
    s = m.summary(res)
    assert list(s)[: len(SUMMARY_KEYS)] == SUMMARY_KEYS
    assert s["n_aircraft"] == 20 and s["density"] == 400.0 and s["seed"] == 2


def test_zone_intrusions_are_counted():
    sc = flows(2)
    zone = Zone.circle((-10_000.0, 0.0), 1500.0, name="Z")
    res = simulate(SimScenario("z", sc.aircraft, (zone,)), "none", duration=300, cd_dt=5.0)
    m = evaluate(res)
    assert m.zone_intrusions == (("A0", "Z"),)
    assert m.summary(res)["zone_intrusions"] == 1


def test_run_files_round_trip(tmp_path, dense):
    res, m = dense
    paths = write_run(tmp_path, res, m)
    assert [p.name for p in paths] == ["summary.json", "tracks.json", "events.csv"]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["los"] == m.los and summary["dep"] is None
    doc = json.loads((tmp_path / "tracks.json").read_text())
    assert list(doc) == ["aircraft"] and len(doc["aircraft"]) == 20
    assert all(list(e) == ["name", "radius", "segments"] for e in doc["aircraft"])
    back = read_tracks(tmp_path / "tracks.json")
    for (name, radius, tr), ac, rows in zip(back, res.scenario.aircraft, res.tracks, strict=True):
        assert name == ac.name and radius == ac.radius
        np.testing.assert_array_equal(np.array(doc["aircraft"][0]["segments"])[0],
                                      res.tracks[0][0])  # fmt: skip
        np.testing.assert_array_equal(tr.t[:-1], rows[:, 0])
        np.testing.assert_array_equal(tr.p, rows[:, 2:4])
    with (tmp_path / "events.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == EVENT_COLUMNS
    kinds = [r["event"] for r in rows]
    assert kinds.count("los") >= m.los and "conflict" in kinds and "arrival" in kinds
    times = [float(r["t"]) for r in rows]
    assert times == sorted(times)
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave no temporary file


def test_secondary_conflicts_are_the_pairs_new_to_the_run(dense):
    """The pairs in conflict that the run without resolution did not have; DEP from the same
    baseline; a pair given as (j, i) is the pair (i, j)."""
    res, m = dense
    pairs = list(m.conflict_pairs)
    assert pairs, "the dense fixture must have conflicts"
    same = evaluate(res, baseline_pairs=[(j, i) for i, j in pairs])
    assert same.secondary == 0 and same.dep == pytest.approx(0.0)
    fewer = evaluate(res, baseline_pairs=pairs[1:] + [(998, 999)])
    assert fewer.secondary == 1
    assert fewer.dep == pytest.approx(len(pairs) / len(pairs) - 1.0)  # as many, one other
    assert evaluate(res, baseline_pairs=[]).secondary == len(pairs)
    assert evaluate(res, baseline_pairs=[]).dep is None  # no conflict without resolution
    assert m.secondary is None and m.summary(res)["secondary_conflicts"] is None


def test_the_loops_cost_per_cycle_and_plans_per_flight_hour():
    """issue 32, item 2: what one step costs and how many plans an hour of flight needs."""
    res = simulate(flows(2), "thesis-position", duration=300.0)
    s = evaluate(res).summary(res)
    assert res.plans and res.cycles == 300
    assert s["wall_ms_per_cycle"] == pytest.approx(1e3 * res.wall_s / res.cycles)
    assert 0.0 <= s["loop_ms_per_cycle"] <= s["wall_ms_per_cycle"]
    # two aircraft for 300 s: 600 aircraft-seconds, a sixth of an hour
    assert res.aircraft_seconds == pytest.approx(600.0)
    assert s["plans_per_aircraft_hour"] == pytest.approx(6.0 * len(res.plans))
