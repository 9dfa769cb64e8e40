"""``ptcot bench --suite speed``: every method interleaved, ratios to thesis-position, the
time of each plan split into compile, solve, certify and build (issue 30, item 1)."""

from __future__ import annotations

import json

import pytest

from cli_helpers import expect_exit_2
from ptcot_opt.cli import main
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


def test_the_cli_writes_the_summary(tmp_path, capsys) -> None:
    out = tmp_path / "speed"
    rc = main(["bench", "--suite", "speed", "--n", "1", "--n5", "1", "--methods",
               "thesis-position", "--out", str(out)])  # fmt: skip
    assert rc == 0
    doc = json.loads((out / "summary.json").read_text())
    assert doc["benchmark"] == "speed" and doc["n1"] == 1 and doc["n5"] == 1
    assert "ratio" in capsys.readouterr().out


def test_the_cli_refuses_unknown_methods_and_bad_sizes(capsys) -> None:
    expect_exit_2(capsys, ["bench", "--suite", "speed", "--methods", "nope"], "--methods", "nope")
    expect_exit_2(capsys, ["bench", "--suite", "speed", "--n5", "0"], "--n5")
