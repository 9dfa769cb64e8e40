"""The ``sim`` suite of ``ptcot bench``: density sweeps that save each run as it finishes and
resume (an interrupted campaign loses nothing), on local processes or Dask."""

from __future__ import annotations

import json

import pytest

from ptcot_opt.comparison.campaign import run_sim_campaign
from ptcot_opt.exceptions import ScenarioError
from ptcot_opt.sim import sweep
from ptcot_opt.sim.sweep import SweepConfig, density_figure, summarise

CFG = SweepConfig(n=6, duration=120.0, cd_dt=4.0)
KW = {"densities": [100.0, 400.0], "seeds": [0, 1], "config": CFG}


def _untimed(methods):
    timing = {"wall_s", "compute_per_plan_s"}
    return {
        m: {d: {k: v for k, v in st.items() if k not in timing} for d, st in per.items()}
        for m, per in methods.items()
    }


def _records(out):
    return sorted(p.name for p in (out / "runs").glob("*.json"))


def test_a_sweep_writes_one_record_per_run_and_a_rerun_reuses_them(tmp_path, monkeypatch):
    doc = run_sim_campaign(["thesis-position"], tmp_path, **KW)
    assert doc["meta"]["runs"] == 8 and doc["meta"]["ran"] == 8 and doc["meta"]["reused"] == 0
    assert len(_records(tmp_path)) == 8  # the none runs of DEP are added
    assert set(doc["methods"]) == {"none", "thesis-position"}
    for name in ("summary.json", "records.csv", "density.png"):
        assert (tmp_path / name).stat().st_size > 0
    rec = json.loads((tmp_path / "runs" / "thesis-position__d100__s1.json").read_text())
    assert rec["config"] == CFG.as_dict() and rec["density"] == 100.0 and rec["seed"] == 1

    calls = []
    real = sweep.run_one
    monkeypatch.setattr(sweep, "run_one", lambda task: calls.append(task) or real(task))
    (tmp_path / "runs" / "none__d400__s0.json").unlink()
    again = run_sim_campaign(["thesis-position"], tmp_path, **KW)
    assert len(calls) == 1 and again["meta"]["ran"] == 1 and again["meta"]["reused"] == 7
    assert _untimed(again["methods"]) == _untimed(doc["methods"])  # the same, whatever ran when


def test_an_interrupted_sweep_loses_nothing(tmp_path, monkeypatch):
    real = sweep.run_one
    seen = []

    def flaky(task):
        seen.append(task)
        if len(seen) == 3:
            raise KeyboardInterrupt
        return real(task)

    monkeypatch.setattr(sweep, "run_one", flaky)
    with pytest.raises(KeyboardInterrupt):
        run_sim_campaign(["thesis-position"], tmp_path, **KW)
    assert len(_records(tmp_path)) == 2
    assert not list((tmp_path / "runs").glob(".*.tmp"))
    monkeypatch.setattr(sweep, "run_one", real)
    doc = run_sim_campaign(["thesis-position"], tmp_path, **KW)
    assert doc["meta"]["ran"] == 6 and doc["meta"]["reused"] == 2


def test_records_of_another_configuration_are_refused(tmp_path):
    run_sim_campaign([], tmp_path, densities=[100.0], seeds=[0], config=CFG)
    other = SweepConfig(n=6, duration=200.0, cd_dt=4.0)
    with pytest.raises(ScenarioError, match="another configuration"):
        run_sim_campaign([], tmp_path, densities=[100.0], seeds=[0], config=other)


def test_dep_joins_each_run_with_its_run_without_resolution():
    recs = [
        {"method": "none", "density": 1.0, "seed": 0, "conflicts": 4, "ipr": 0.0, "los": 4},
        {"method": "m", "density": 1.0, "seed": 0, "conflicts": 6, "ipr": 1.0, "los": 0},
        {"method": "m", "density": 1.0, "seed": 1, "conflicts": 2, "ipr": 0.5, "los": 1},
    ]
    for r in recs:
        r.update(severity=0.0, extra_path_m=0.0, delay_s=0.0, plans=0, compute_per_plan_s=None,
                 wall_s=1.0)  # fmt: skip
    s = summarise(recs)
    deps = [r["dep"] for r in s["runs"]]
    assert deps == [0.0, 0.5, None]
    m = s["methods"]["m"]["1"]
    assert m["dep"] == {"mean": 0.5, "min": 0.5, "max": 0.5, "n": 1}
    assert m["ipr"]["mean"] == 0.75 and m["los"]["max"] == 1
    assert density_figure(s).axes[0].get_title() == "IPR"
    assert [r["secondary"] for r in s["runs"]] == [None] * 3  # no pairs recorded
    recs[0]["conflict_pairs"] = [[0, 1], [2, 3]]
    recs[1]["conflict_pairs"] = [[0, 1], [1, 2], [4, 5]]  # two pairs new to the run
    s = summarise(recs)
    assert [r["secondary"] for r in s["runs"]] == [0, 2, None]
    assert s["methods"]["m"]["1"]["secondary"]["mean"] == 2


def test_dask_local_cluster(tmp_path, dask_cluster):
    _, client = dask_cluster
    doc = run_sim_campaign([], tmp_path, densities=[400.0], seeds=[0, 1], config=CFG,
                           scheduler=client)  # fmt: skip
    assert doc["meta"]["ran"] == 2 and doc["meta"]["scheduler"]
    assert len(_records(tmp_path)) == 2


@pytest.mark.slow
def test_two_local_workers(tmp_path):
    doc = run_sim_campaign(["thesis-position"], tmp_path, workers=2, **KW)
    serial = run_sim_campaign(["thesis-position"], tmp_path / "serial", **KW)
    for a, b in zip(doc["records"], serial["records"], strict=True):
        assert (a["key"], a["conflicts"], a["los"], a["plans"]) == (
            b["key"], b["conflicts"], b["los"], b["plans"]
        )  # fmt: skip
