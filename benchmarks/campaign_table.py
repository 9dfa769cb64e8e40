"""Markdown table of a campaign's summary.json (``ptcot bench --suite random --out DIR``).

Usage: ``.venv/bin/python benchmarks/campaign_table.py [--thesis] DIR[/summary.json] [MORE...]``
(several files: their methods are listed one after the other, each with its file's n).
``--thesis`` adds the ratios against the selection ``thesis`` (the pairwise-iterated rule, the
reference on situations) and the successful plans' minimum clearance over every hazard (p10
and median, m).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any


def _f(x: Any, spec: str) -> str:
    return "–" if x is None else format(x, spec)


def rows(summary: dict[str, Any], thesis: bool = False) -> list[str]:
    out = []
    for m, s in summary["methods"].items():
        r = s["ratios"]
        tp = s["time_percentiles"]
        statuses = ", ".join(f"{k} {v}" for k, v in sorted(s["statuses"].items()))
        out.append(
            f"| {m} | {s['n']} | {_f(s['success_rate'], '.1%')} | {s['violations']} | "
            f"{s['false_safe']} | {_f(r['cross_track_ratio']['median'], '.3g')} | "
            f"{_f(r['path_length_ratio']['median'], '.3g')} | "
            f"{_f(r['speed_change_ratio']['median'], '.3g')} | "
            + (
                f"{_f(r['path_length_ratio_thesis']['median'], '.3g')} | "
                f"{_f(r['speed_change_ratio_thesis']['median'], '.3g')} | "
                f"{_f(s['metrics']['min_clearance']['p10'], '.3g')} / "
                f"{_f(s['metrics']['min_clearance']['median'], '.3g')} | "
                if thesis
                else ""
            )
            + f"{_f(tp['solve_time']['p50'] * 1e3, '.1f')} / "
            f"{_f(tp['solve_time']['p95'] * 1e3, '.1f')} | "
            f"{_f(tp['total_time']['p50'] * 1e3, '.1f')} / "
            f"{_f(tp['total_time']['p95'] * 1e3, '.1f')} | {statuses} |"
        )
    return out


def main(args: list[str]) -> None:
    thesis = "--thesis" in args
    paths = [a for a in args if a != "--thesis"]
    extra = (
        "extra path / thesis | peak Δv / thesis | safe plans' min clearance p10 / p50 (m) | "
        if thesis
        else ""
    )
    print(
        "| method | n | success | violations | false_safe | cross-track / t-pos | "
        "extra path / t-pos | peak Δv / t-speed | " + extra + "solve p50 / p95 (ms) | "
        "total p50 / p95 (ms) | statuses |"
    )
    print("|---" * (11 + 3 * thesis) + "|")
    for p in paths:
        path = Path(p)
        if path.is_dir():
            path = path / "summary.json"
        doc = json.loads(path.read_text())
        for line in rows(doc, thesis):
            print(line)
        meta = doc["meta"]
        print(
            f"<!-- {p}: {meta['n_encounters']} encounters, workers {meta['workers']}, "
            f"wall {meta['wall_time']:.1f} s -->",
            file=sys.stderr,
        )


if __name__ == "__main__":
    main(sys.argv[1:])
