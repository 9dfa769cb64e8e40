"""The comparison harness: records, summaries, ratios, saving and reloading, failures."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest

from ptcot_opt import (
    BackendNotFound,
    Encounter,
    FormulationError,
    Limits,
    Plan,
    ScenarioError,
    SolverError,
    Status,
    available_methods,
    scenarios,
)
from ptcot_opt.comparison import harness
from ptcot_opt.comparison.figures import write_figures
from ptcot_opt.comparison.harness import compare, load_results, run_one, summarise
from ptcot_opt.comparison.metrics import METRICS
from ptcot_opt.comparison.tables import format_comparison
from ptcot_opt.planning import NoManoeuvre

FAST = ["thesis-position", "thesis-position-smooth", "qp-speed"]


@pytest.fixture(scope="module")
def small():
    """Two thesis cases (a crossing and the oblique case 5) × the fast methods."""
    encs = [scenarios.thesis("5.1", 1), scenarios.thesis("5.5", 5)]
    return compare(encs, [m for m in FAST if m in available_methods()])


def test_records_have_the_interface_fields(small):
    assert len(small.records) == 2 * len(small.methods)
    for r in small.records:
        for key in ("encounter", "method", "status", "safe", "message", "total_time"):
            assert key in r
        assert set(METRICS) <= set(r)
        assert r["crosscheck_ok"] is True
        json.dumps(r, allow_nan=False)  # JSON scalars only
    by = {(r["encounter"], r["method"]): r for r in small.records}
    tp = by[("T5.1-c1", "thesis-position")]
    assert tp["status"] == "feasible" and tp["safe"] is True
    assert tp["peak_turn_rate_deg_s"] == "instantaneous"
    assert tp["cross_track_ratio"] == 1.0 and tp["delay_ratio"] == 1.0
    # the speed-only optimum keeps the path: no lateral deviation
    qp = by[("T5.1-c1", "qp-speed")]
    assert qp["max_cross_track"] == pytest.approx(0.0, abs=1e-6)
    assert qp["cross_track_ratio"] == pytest.approx(0.0, abs=1e-9)
    assert qp["delay_ratio"] == pytest.approx(qp["delay"] / tp["delay"])
    # the thesis's B-spline is not certified, so it has no ratio (nothing comparable)
    sm = by[("T5.1-c1", "thesis-position-smooth")]
    assert sm["status"] == "uncertified" and sm["violates"] is True
    assert sm["cross_track_ratio"] is None
    # thesis-speed is not in the table: its ratio is None everywhere
    assert all(r["speed_change_ratio"] is None for r in small.records)


def test_summary_counts(small):
    s = small.summary()
    assert list(s) == small.methods
    tp = s["thesis-position"]
    assert tp["n"] == 2 and tp["success_rate"] == 1.0
    assert tp["violations"] == 0 and tp["false_safe"] == 0
    assert tp["ratios"]["cross_track_ratio"]["median"] == 1.0
    assert tp["instantaneous"] == 2
    sm = s["thesis-position-smooth"]
    assert sm["violations"] == 2 and sm["false_safe"] == 0 and sm["success_rate"] == 0.0
    assert sm["metrics"]["max_cross_track"]["n"] == 0  # statistics over certified plans only
    for m in s.values():
        assert m["false_safe"] == 0 and m["crosscheck_failures"] == 0


def test_summarise_synthetic_records():
    recs: list[dict[str, Any]] = []
    for k, v in enumerate([1.0, 2.0, 3.0, 4.0, 10.0]):
        recs.append({"encounter": f"e{k}", "method": "ref", "status": "feasible", "safe": True,
                     "violates": False, "max_cross_track": 2.0 * v, "total_time": v})  # fmt: skip
        recs.append({"encounter": f"e{k}", "method": "m", "status": "optimal", "safe": True,
                     "violates": False, "max_cross_track": v, "total_time": 0.1})  # fmt: skip
    # a plan that claims safety and still loses separation: false_safe
    recs.append({"encounter": "e9", "method": "m", "status": "optimal", "safe": True,
                 "violates": True, "max_cross_track": 1.0, "total_time": 0.1})  # fmt: skip
    # an honest failure that flies into the intruder: a violation, not false_safe
    recs.append({"encounter": "e8", "method": "m", "status": "infeasible", "safe": False,
                 "violates": True, "max_cross_track": 0.0, "total_time": 0.1})  # fmt: skip
    s = summarise(recs, reference="ref")
    assert s["m"]["violations"] == 2 and s["m"]["false_safe"] == 1
    assert s["m"]["success_rate"] == pytest.approx(6 / 7)
    assert s["m"]["statuses"] == {"optimal": 6, "infeasible": 1}
    ratio = s["m"]["ratios"]["cross_track_ratio"]
    assert ratio["n"] == 5 and ratio["median"] == pytest.approx(0.5)
    st = s["ref"]["metrics"]["max_cross_track"]
    want = np.percentile([2, 4, 6, 8, 20], [10, 50, 90])
    assert (st["p10"], st["median"], st["p90"]) == pytest.approx(tuple(want))
    t = s["ref"]["time"]
    arr = np.array([1.0, 2.0, 3.0, 4.0, 10.0])
    assert t["shifted_geomean"] == pytest.approx(np.exp(np.mean(np.log(arr + 0.01))) - 0.01)
    with pytest.raises(ScenarioError, match="reference"):
        summarise(recs, reference={"bogus_ratio": "ref"})


def test_default_methods_are_the_available_ones(monkeypatch):
    monkeypatch.setattr(harness, "available_methods", lambda: ["thesis-position", "qp-speed"])
    tab = compare([scenarios.thesis("5.1", 2)])
    assert tab.methods == ["thesis-position", "qp-speed"]
    assert tab.meta["methods"] == ["thesis-position", "qp-speed"]


def test_bad_method_or_option_raises_before_any_work(monkeypatch):
    calls = []
    monkeypatch.setattr(harness, "avoid", lambda *a, **k: calls.append(a))
    enc = scenarios.thesis("5.1", 1)
    with pytest.raises(BackendNotFound, match="no-such-method"):
        run_one(enc, "no-such-method")
    with pytest.raises(FormulationError, match="bogus"):
        run_one(enc, "thesis-position", options={"bogus": 1})
    with pytest.raises(BackendNotFound, match="no-such-method"):
        compare([enc], ["thesis-position", "no-such-method"])
    with pytest.raises(FormulationError, match="bogus"):
        compare([enc], ["thesis-position"], options={"thesis-position": {"bogus": 1}})
    with pytest.raises(ScenarioError, match="options"):
        compare([enc], ["thesis-position"], options={"qp-speed": {}})
    with pytest.raises(ScenarioError, match="twice"):
        compare([enc], ["thesis-position", "thesis-position"])
    with pytest.raises(ScenarioError, match="encounter"):
        run_one("enc", "thesis-position")  # type: ignore[arg-type]
    with pytest.raises(ScenarioError, match="encounters"):
        compare([], ["thesis-position"])
    assert calls == []


class _Raises:
    name = "raises"
    options: dict[str, Any] = {}

    def __init__(self, exc: Exception) -> None:
        self.exc = exc

    def plan(self, encounter: Encounter, limits: Limits, **options: Any) -> Plan:
        raise self.exc


class _Claims:
    """Claims an optimal plan that flies the nominal (conflicting) path."""

    name = "claims"
    options: dict[str, Any] = {}

    def plan(self, encounter: Encounter, limits: Limits, **options: Any) -> Plan:
        return Plan(Status.OPTIMAL, "trust me", encounter.nominal(), NoManoeuvre(), None)


@pytest.mark.parametrize("exc", [RuntimeError("boom"), SolverError("backend gave up")])
def test_planner_failures_are_statuses(exc):
    enc = scenarios.thesis("5.1", 1)
    rec, _ = run_one(enc, _Raises(exc))
    assert rec["status"] == "solver-error" and rec["safe"] is False
    assert rec["method"] == "raises"
    assert str(exc) in rec["message"]
    assert rec["violates"] is True  # it flies the nominal path into the conflict
    assert summarise([rec])["raises"]["false_safe"] == 0


def test_a_false_claim_is_downgraded_and_counted_as_a_violation():
    enc = scenarios.thesis("5.1", 1)
    rec, _ = run_one(enc, _Claims())
    assert rec["status"] == "uncertified" and rec["violates"] is True
    s = summarise([rec])["claims"]
    assert s["violations"] == 1 and s["false_safe"] == 0


def test_unnamed_and_duplicate_encounters_get_unique_names():
    enc = scenarios.thesis("5.1", 2)
    tab = compare([enc.replace(name=""), enc, enc], ["thesis-position"])
    names = [r["encounter"] for r in tab.records]
    assert len(set(names)) == 3 and names[0] == "encounter-1"


def test_write_and_reload(small, tmp_path):
    paths = small.write(tmp_path)
    assert {p.name for p in paths} == {"results.json", "results.csv", "plans.json", "summary.json"}
    records = json.loads((tmp_path / "results.json").read_text())
    assert isinstance(records, list) and records == small.records
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["meta"]["machine"]["cpu"]
    assert summary["methods"]["thesis-position"]["false_safe"] == 0
    header = (tmp_path / "results.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["encounter", "method", "status", "safe"]
    again = load_results(tmp_path)
    assert again.records == small.records
    assert [e.name for e in again.encounters] == [e.name for e in small.encounters]
    assert again.encounters[0] == small.encounters[0]
    for key, plan in small.plans.items():
        back = again.plans[key]
        assert back.status == plan.status and back.method == plan.method
        for name in ("t", "p", "v", "a"):
            assert np.array_equal(getattr(back.trajectory, name), getattr(plan.trajectory, name))
        assert back.certificate.min_separation == pytest.approx(plan.certificate.min_separation)
        assert back.manoeuvre.key_times() == pytest.approx(
            {k: v for k, v in _kt(plan).items() if math.isfinite(v)}
        )
    # figures and tables from the reloaded table
    out = write_figures(again, tmp_path / "fig")
    assert len(out) == 2 * len(again.encounters) + 1
    assert all(p.stat().st_size > 10_000 for p in out)
    assert "T5.5-c5" in format_comparison(again)


def _kt(plan: Plan) -> dict[str, float]:
    fn = getattr(plan.manoeuvre, "key_times", None)
    return dict(fn()) if callable(fn) else {}


def test_load_results_errors(tmp_path):
    with pytest.raises(ScenarioError, match="not a directory"):
        load_results(tmp_path / "missing")
    with pytest.raises(ScenarioError, match="missing"):
        load_results(tmp_path)
    (tmp_path / "results.json").write_text("[]")
    (tmp_path / "plans.json").write_text('{"format": "other"}')
    with pytest.raises(ScenarioError, match="format"):
        load_results(tmp_path)
    (tmp_path / "plans.json").write_text("{not json")
    with pytest.raises(ScenarioError, match="cannot read"):
        load_results(tmp_path)


def test_thesis_suite_fast_methods_have_no_false_safe():
    tab = compare(scenarios.thesis_suite(), [m for m in FAST if m in available_methods()])
    s = tab.summary()
    for m, row in s.items():
        assert row["false_safe"] == 0, m
        assert row["crosscheck_failures"] == 0, m
    assert s["thesis-position"]["success_rate"] == 1.0


@pytest.mark.slow
def test_thesis_suite_every_available_method_has_no_false_safe():
    tab = compare(scenarios.thesis_suite())
    assert tab.methods == available_methods()
    for m, row in tab.summary().items():
        assert row["false_safe"] == 0, m
        assert row["crosscheck_failures"] == 0, m
