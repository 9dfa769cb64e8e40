"""``comparison.speed_bench`` (``ptcot bench --suite speed``): every method interleaved, ratios
to thesis-position, the time of each plan split into compile, solve, certify and build (issue
30, item 1)."""

from __future__ import annotations

import pytest

from ptcot_opt.comparison.speed_bench import (
    BASELINE,
    SETS,
    format_speed_benchmark,
    run_speed_benchmark,
)


@pytest.fixture(scope="module")
def record() -> dict:
    return run_speed_benchmark(["qp-speed", "thesis"], n1=2, n5=1, seed=3)


def test_every_set_and_method_is_timed_against_the_baseline(record: dict) -> None:
    assert record["methods"][0] == BASELINE  # added when not asked for
    assert list(record["sets"]) == list(SETS)
    for data in record["sets"].values():
        base = data["baseline_median"]
        assert base > 0.0
        for name, entry in data["methods"].items():
            s = entry["summary"]
            assert s["plans"] == data["cases"] == len(entry["plans"])
            assert s["median"] <= s["p95"] <= s["slowest"]
            assert s["ratio_median"] == pytest.approx(s["median"] / base)
            if name == BASELINE:
                assert s["ratio_median"] == pytest.approx(1.0)
            for p in entry["plans"]:
                parts = p["compile"] + p["solve"] + p["certify"] + p["build"]
                assert parts == pytest.approx(p["total"], rel=1e-9, abs=1e-12) or (
                    p["build"] == 0.0 and parts >= p["total"]
                )
                assert p["certify"] > 0.0  # avoid() certifies every plan
    assert set(record["cold"]) == set(record["methods"])
    text = format_speed_benchmark(record)
    for set_name in SETS:
        assert f"### {set_name}" in text
    assert "| qp-speed |" in text and "load average" in text
