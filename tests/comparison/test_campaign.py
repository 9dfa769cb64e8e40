"""Benchmark campaigns: in-process, local processes, Dask, files, determinism."""

from __future__ import annotations

import csv
import json
import math

import pytest

from ptcot_opt import (
    BackendNotFound,
    FormulationError,
    Plan,
    ScenarioError,
    Status,
    available_methods,
    register_method,
    scenarios,
)
from ptcot_opt.comparison.campaign import (
    load_campaign_suite,
    parse_method,
    run_campaign,
    without_timings,
)
from ptcot_opt.planning import NoManoeuvre, unregister_method
from ptcot_opt.suites import random_suite

FAST = ["thesis-position", "qp-speed"] + (["mvp"] if "mvp" in available_methods() else [])


class KeepNominal:
    """A planner that claims its (unchanged, conflicting) nominal path is feasible."""

    name = "test-keep-nominal"
    options: dict = {}

    def plan(self, encounter, limits, **options):
        return Plan(
            Status.FEASIBLE,
            "keeps flying",
            encounter.nominal(),
            NoManoeuvre(reason="test"),
            None,
            method=self.name,
        )


@pytest.fixture(scope="module")
def suite():
    return random_suite(4, seed=21)


@pytest.fixture(scope="module")
def serial(suite):
    return run_campaign(suite, FAST)


def test_in_process_campaign_records_and_summary(suite, serial, tmp_path):
    recs = serial.records
    assert [(r["encounter"], r["method"]) for r in recs] == [
        (e.name, m) for e in suite for m in FAST
    ]
    assert all(r["encounter_index"] == k // len(FAST) for k, r in enumerate(recs))
    for m in FAST:
        s = serial.summary[m]
        assert s["n"] == len(suite)
        assert {"violations", "false_safe", "success_rate", "ratios", "time"} <= set(s)
        assert s["false_safe"] == 0 and s["crosscheck_failures"] == 0
        tp = s["time_percentiles"]["total_time"]
        assert 0.0 < tp["p50"] <= tp["p95"] <= tp["max"]
    # thesis-position against itself: every ratio is 1 where it is defined
    ratio = serial.summary["thesis-position"]["ratios"]["cross_track_ratio"]
    assert ratio["n"] > 0 and ratio["median"] == pytest.approx(1.0)

    paths = serial.write(tmp_path / "out")
    assert [p.name for p in paths] == ["summary.json", "records.json", "records.csv"]
    doc = json.loads(paths[0].read_text())
    assert set(doc["methods"]) == set(FAST)
    for m in FAST:
        assert isinstance(doc["methods"][m]["violations"], int)
        assert isinstance(doc["methods"][m]["false_safe"], int)
    meta = doc["meta"]
    assert meta["n_encounters"] == 4 and meta["workers"] == 1 and meta["methods"] == FAST
    assert meta["machine"]["versions"]["numpy"] and meta["machine"]["cpu"]
    assert json.loads(paths[1].read_text()) == json.loads(json.dumps(recs))
    with paths[2].open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(recs) and rows[0]["method"] == FAST[0]


def test_deterministic_apart_from_timings(suite, serial):
    again = run_campaign(suite, FAST)
    assert without_timings(again.records) == without_timings(serial.records)
    assert without_timings(again.summary) == without_timings(serial.summary)
    assert (
        "total_time" in serial.records[0] and "total_time" not in without_timings(serial.records)[0]
    )


def test_two_local_workers_match_the_serial_run(suite, serial):
    par = run_campaign(suite, FAST, workers=2)
    assert par.meta["workers"] == 2
    assert without_timings(par.records) == without_timings(serial.records)
    assert without_timings(par.summary) == without_timings(serial.summary)


def test_dask_local_cluster_matches_the_serial_run(suite, serial, dask_cluster):
    cluster, client = dask_cluster
    res = run_campaign(suite[:2], FAST, scheduler=client)
    res_addr = run_campaign(suite[2:], FAST[:1], scheduler=cluster.scheduler_address)
    assert res.meta["workers"] is None and res.meta["scheduler"]
    n = 2 * len(FAST)
    assert without_timings(res.records) == without_timings(serial.records[:n])
    assert [r["encounter"] for r in res_addr.records] == [e.name for e in suite[2:]]


def test_violations_are_counted_and_not_false_safe():
    register_method("test-keep-nominal", KeepNominal())
    try:
        res = run_campaign(random_suite(3, seed=2), ["test-keep-nominal", "thesis-position"])
    finally:
        unregister_method("test-keep-nominal")
    s = res.summary["test-keep-nominal"]
    assert s["violations"] == 3 and s["false_safe"] == 0 and s["success_rate"] == 0.0
    assert s["statuses"] == {"uncertified": 3}  # certify() downgraded the claim
    assert res.summary["thesis-position"]["violations"] == 0


@pytest.mark.skipif("mvp" not in available_methods(), reason="bluesky-simulator not installed")
def test_method_specs_with_options():
    label, name, opts = parse_method("mvp:realise=accelerate,resofach=1.05")
    assert (label, name, opts) == (
        "mvp:realise=accelerate,resofach=1.05",
        "mvp",
        {"realise": "accelerate", "resofach": 1.05},
    )
    res = run_campaign([scenarios.thesis("5.1", 1)], ["mvp", "mvp:realise=accelerate"])
    assert [r["method"] for r in res.records] == ["mvp", "mvp:realise=accelerate"]
    acc = res.records[1]
    assert json.loads(acc["options"]) == {"realise": "accelerate"}
    # the accelerated one-shot falls short on this case: a violation, honestly reported
    assert acc["status"] == "uncertified" and res.summary["mvp:realise=accelerate"]["violations"]


def test_bad_input():
    enc = random_suite(1, seed=0)
    with pytest.raises(BackendNotFound, match="unknown or unavailable method 'nope'"):
        run_campaign(enc, ["nope"])
    with pytest.raises(FormulationError, match="colour: unknown option"):
        run_campaign(enc, ["thesis-position:colour=red"])
    with pytest.raises(FormulationError, match="(?i)expected key=value"):
        parse_method("thesis-position:side")
    with pytest.raises(ScenarioError, match="given twice"):
        run_campaign(enc, ["thesis-position", "thesis-position"])
    with pytest.raises(ScenarioError, match="workers"):
        run_campaign(enc, ["thesis-position"], workers=0)
    with pytest.raises(ScenarioError, match="empty"):
        run_campaign([], ["thesis-position"])
    with pytest.raises(ScenarioError, match="used twice"):
        run_campaign(enc + enc, ["thesis-position"])
    with pytest.raises(BackendNotFound, match="scheduler: cannot connect"):
        run_campaign(enc, ["thesis-position"], scheduler="udp://127.0.0.1:1")


def test_suites_of_the_command():
    encs, desc = load_campaign_suite("random-acc", n=3, seed=5)
    assert len(encs) == 3 and all(math.hypot(*e.intruder.acceleration) > 0 for e in encs)
    assert desc == {"suite": "random-acc", "n": 3, "seed": 5, "generator": "ptcot_opt.suites"}
    encs, desc = load_campaign_suite("thesis")
    assert [e.name for e in encs][:2] == ["T5.1-c1", "T5.1-c2"] and desc["n"] == 10
    assert len(load_campaign_suite("thesis", n=2)[0]) == 2


def test_locally_optimal_counts_as_success_and_not_found_does_not(tmp_path, relabelled):
    res = run_campaign(random_suite(2, seed=3), relabelled)
    local, lost = res.summary["test-local"], res.summary["test-lost"]
    assert local["statuses"] == {"locally-optimal": 2} and local["success_rate"] == 1.0
    assert lost["statuses"] == {"not-found": 2} and lost["success_rate"] == 0.0
    assert lost["false_safe"] == 0
    res.write(tmp_path)
    saved = json.loads((tmp_path / "summary.json").read_text())["methods"]
    assert saved["test-local"]["statuses"] == {"locally-optimal": 2}
    assert saved["test-lost"]["statuses"] == {"not-found": 2}
    lines = res.table().splitlines()
    assert lines[0].endswith("statuses")
    assert next(ln for ln in lines if ln.startswith("test-local")).endswith("locally-optimal 2")
    assert next(ln for ln in lines if ln.startswith("test-lost")).endswith("not-found 2")
