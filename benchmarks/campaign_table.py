"""Markdown table of a campaign's summary.json (``ptcot bench --suite random --out DIR``).

Usage: ``.venv/bin/python benchmarks/campaign_table.py DIR/summary.json [MORE/summary.json...]``
(several files: their methods are listed one after the other, each with its file's n).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any


def _f(x: Any, spec: str) -> str:
    return "–" if x is None else format(x, spec)


def rows(summary: dict[str, Any]) -> list[str]:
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
            f"{_f(tp['solve_time']['p50'] * 1e3, '.1f')} / "
            f"{_f(tp['solve_time']['p95'] * 1e3, '.1f')} | "
            f"{_f(tp['total_time']['p50'] * 1e3, '.1f')} / "
            f"{_f(tp['total_time']['p95'] * 1e3, '.1f')} | {statuses} |"
        )
    return out


def main(paths: list[str]) -> None:
    print(
        "| method | n | success | violations | false_safe | cross-track / t-pos | "
        "extra path / t-pos | peak Δv / t-speed | solve p50 / p95 (ms) | "
        "total p50 / p95 (ms) | statuses |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for p in paths:
        doc = json.loads(Path(p).read_text())
        for line in rows(doc):
            print(line)
        meta = doc["meta"]
        print(
            f"<!-- {p}: {meta['n_encounters']} encounters, workers {meta['workers']}, "
            f"wall {meta['wall_time']:.1f} s -->",
            file=sys.stderr,
        )


if __name__ == "__main__":
    main(sys.argv[1:])
