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
    with pytest.raises(ScenarioError, match="plans.json' is not valid JSON"):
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


class _Returns:
    """Returns a fixed status with a given trajectory (the harness must not care who says it)."""

    options: dict[str, Any] = {}

    def __init__(self, name: str, status: Status, trajectory: Any) -> None:
        self.name, self.status, self.trajectory = name, status, trajectory

    def plan(self, encounter: Encounter, limits: Limits, **options: Any) -> Plan:
        return Plan(self.status, f"{self.status.value} by design", self.trajectory(encounter),
                    NoManoeuvre(), None)  # fmt: skip


def _safe_path(encounter: Encounter) -> Any:
    from ptcot_opt import avoid

    return avoid(encounter, "thesis-position").trajectory


def test_locally_optimal_is_a_success_and_not_found_is_not(tmp_path):
    encs = [scenarios.thesis("5.1", 1), scenarios.thesis("5.1", 3)]
    methods = [
        _Returns("local", Status.LOCALLY_OPTIMAL, _safe_path),
        _Returns("global", Status.OPTIMAL, _safe_path),
        _Returns("lost", Status.NOT_FOUND, lambda e: e.nominal()),
    ]
    tab = compare(encs, methods)
    by = {r["method"]: r for r in tab.records}
    assert by["local"]["status"] == "locally-optimal" and by["local"]["safe"] is True
    assert by["lost"]["status"] == "not-found" and by["lost"]["safe"] is False
    assert harness.is_success(by["local"]) and not harness.is_success(by["lost"])
    s = tab.summary()
    assert s["local"]["statuses"] == {"locally-optimal": 2}
    assert s["local"]["successes"] == 2 and s["local"]["success_rate"] == 1.0
    assert s["global"]["statuses"] == {"optimal": 2} and s["global"]["success_rate"] == 1.0
    assert s["lost"]["statuses"] == {"not-found": 2}
    assert s["lost"]["successes"] == 0 and s["lost"]["success_rate"] == 0.0
    # not-found flies the nominal path into the conflict: a violation, not a false safe
    assert s["lost"]["violations"] == 2 and s["lost"]["false_safe"] == 0
    # a locally-optimal plan has ratios like any certified plan; a not-found one has none
    assert by["local"]["cross_track_ratio"] is None  # no thesis-position in this table
    again = harness.summarise(tab.records, reference="global")
    assert again["local"]["ratios"]["cross_track_ratio"]["median"] == pytest.approx(1.0)
    assert again["lost"]["ratios"]["cross_track_ratio"]["n"] == 0
    # the counts by status are in summary.json, optimal and locally-optimal apart
    tab.write(tmp_path)
    saved = json.loads((tmp_path / "summary.json").read_text())["methods"]
    assert saved["local"]["statuses"] == {"locally-optimal": 2}
    assert saved["global"]["statuses"] == {"optimal": 2}
    assert saved["lost"]["statuses"] == {"not-found": 2} and saved["lost"]["successes"] == 0
    # ... and in the printed summary table, one row per status
    text = format_comparison(tab)
    rows = {line.split()[0]: line.split()[1:] for line in text.splitlines()
            if line.startswith("  ")}  # fmt: skip
    assert rows["locally-optimal"] == ["2", "0", "0"]
    assert rows["optimal"] == ["0", "2", "0"]
    assert rows["not-found"] == ["0", "0", "2"]


def test_status_counts_follow_the_status_order():
    recs = [{"status": s} for s in ("not-found", "optimal", "locally-optimal", "optimal", "x")]
    assert list(harness.status_counts(recs).items()) == [
        ("optimal", 2), ("locally-optimal", 1), ("not-found", 1), ("x", 1)
    ]  # fmt: skip
    # a record that says safe with a status that does not claim safety is no success
    assert not harness.is_success({"status": "not-found", "safe": True})
    assert harness.is_success({"status": "no-conflict", "safe": True})


def test_compare_refuses_a_sampling_grid_too_fine_before_planning():
    enc = scenarios.thesis("5.1", 1).replace(horizon=1e9)
    calls = []

    class _Counts(_Raises):
        def plan(self, encounter: Encounter, limits: Limits, **options: Any) -> Plan:
            calls.append(1)
            raise RuntimeError("not reached")

    with pytest.raises(ScenarioError, match=r"sample_dt: .*\(at most 1,000,000\)"):
        compare([enc], [_Counts(RuntimeError())])
    assert calls == []


def test_load_results_rejects_malformed_entries(small, tmp_path):
    small.write(tmp_path)
    plans = json.loads((tmp_path / "plans.json").read_text())
    records = json.loads((tmp_path / "results.json").read_text())

    def broken(plans_doc: Any, records_doc: Any, match: str) -> None:
        (tmp_path / "plans.json").write_text(json.dumps(plans_doc))
        (tmp_path / "results.json").write_text(json.dumps(records_doc))
        with pytest.raises(ScenarioError, match=match):
            load_results(tmp_path)

    broken(plans, [1], r"results.json\[0\]: expected an object")
    broken(plans, [{"encounter": "x"}], r"results.json\[0\].method: missing")
    broken(plans, [], "holds no records")
    broken([], records, "plans.json: expected an object")
    broken({**plans, "encounters": 5}, records, "plans.json encounters: expected a list")
    broken({**plans, "encounters": [{"name": "x", "toml": 5}]}, records, r"toml: missing")
    broken({**plans, "plans": [5]}, records, r"plans.json plans\[0\]: expected an object")
    bad = json.loads(json.dumps(plans))
    del bad["plans"][0]["method"]
    broken(bad, records, r"plans\[0\].method: missing")
    bad = json.loads(json.dumps(plans))
    bad["plans"][0]["stats"] = "x"
    broken(bad, records, "malformed plan record")
    (tmp_path / "plans.json").write_bytes(b"\xff")
    with pytest.raises(ScenarioError, match="plans.json' is not"):
        load_results(tmp_path)


def test_a_rejected_option_value_is_bad_input_not_a_status():
    enc = scenarios.thesis("5.1", 1)
    with pytest.raises(FormulationError, match="^thesis-position: step: expected a number"):
        run_one(enc, "thesis-position", options={"step": "abc"})
    # an error naming an option the caller did not give stays a status of this run
    rec, _ = run_one(enc, _Raises(ScenarioError("dt: too many steps for this horizon")))
    assert rec["status"] == "solver-error" and "too many steps" in rec["message"]
