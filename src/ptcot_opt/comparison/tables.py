"""Text tables of a comparison: one per encounter (methods side by side) and a summary.

:func:`case_table` puts every method of one encounter in its own column, with the metrics of
:mod:`.metrics` as rows; :func:`summary_table` has one column per method with the
:func:`~.harness.summarise` figures (success rate, the count of each status, violations,
false_safe, median ratios against the references, times). :func:`format_comparison` is both,
as ``ptcot compare`` prints them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from ..reporting import markdown_table, text_table
from ..situation import Situation
from .harness import REFERENCES, STATUS_ORDER, ComparisonTable, summarise

__all__ = [
    "case_table",
    "format_comparison",
    "markdown_records",
    "markdown_summary",
    "status_text",
    "summary_table",
]

_BOUND_SHORT = {
    "turn_rate_max": "turn",
    "a_max": "accel",
    "v_max": "v_max",
    "v_min": "v_min",
    "heading": "heading",
}


def _f(x: Any, digits: int = 1) -> str:
    if x is None or isinstance(x, bool) or not isinstance(x, (int, float)):
        return "-"
    if not math.isfinite(float(x)):
        return "-"
    return f"{float(x):.{digits}f}"


def _turn(r: Mapping[str, Any]) -> str:
    n = r.get("instantaneous_turns") or 0
    if n:
        return f"instant. x{n} (≤{_f(r.get('max_heading_jump_deg'), 1)}°)"
    return _f(r.get("peak_turn_rate_continuous_deg_s"), 2)


def _bounds(r: Mapping[str, Any]) -> str:
    text = str(r.get("bounds_exceeded") or "none")
    for long, short in _BOUND_SHORT.items():
        text = text.replace(long, short)
    return text.replace(" (instant.)", "(inst)")


def _check(r: Mapping[str, Any]) -> str:
    if r.get("crosscheck_ok") is False:
        return f"FAIL {_f(r.get('crosscheck_gap'), 3)} m"
    return "ok"


_ROWS: list[tuple[str, Any]] = [
    ("status", lambda r: str(r.get("status"))),
    ("min clearance (m)", lambda r: _f(r.get("min_clearance"), 1)),
    ("  from", lambda r: str(r.get("binding_hazard") or "-")),
    ("min separation (m)", lambda r: _f(r.get("min_separation"), 1)),
    ("  / (rU + rT)", lambda r: _f(r.get("separation_ratio"), 4)),
    ("sampled cross-check", _check),
    ("max cross-track (m)", lambda r: _f(r.get("max_cross_track"), 1)),
    ("off route at arrival (m)", lambda r: _f(r.get("final_cross_track"), 1)),
    ("extra path length (m)", lambda r: _f(r.get("extra_path_length"), 1)),
    (
        "delay (s)",
        lambda r: f"{_f(r.get('delay'), 2)}{'' if r.get('delay_at') != 'horizon' else ' (at H)'}",
    ),
    ("peak |Δv| (m/s)", lambda r: _f(r.get("peak_speed_change"), 2)),
    ("peak turn rate (°/s)", _turn),
    ("peak |a| (m/s²)", lambda r: _f(r.get("peak_acceleration"), 2)),
    ("effort ∫|a|² (m²/s³)", lambda r: _f(r.get("control_effort"), 1)),
    ("bounds exceeded", _bounds),
    ("cross-track ratio", lambda r: _f(r.get("cross_track_ratio"), 3)),
    ("path length ratio", lambda r: _f(r.get("path_length_ratio"), 3)),
    ("delay ratio", lambda r: _f(r.get("delay_ratio"), 3)),
    ("speed change ratio", lambda r: _f(r.get("speed_change_ratio"), 3)),
    ("objective", lambda r: _f(r.get("objective"), 4)),
    ("iterations", lambda r: "-" if r.get("iterations") is None else str(r.get("iterations"))),
    ("time (s)", lambda r: _f(r.get("total_time"), 3)),
]


def case_table(records: Sequence[Mapping[str, Any]], *, title: str = "") -> str:
    """One encounter's records as a table: a column per method, a row per metric."""
    header = [""] + [str(r["method"]) for r in records]
    rows = [[label] + [fn(r) for r in records] for label, fn in _ROWS]
    return text_table(header, rows, title=title)


def _pct(x: Any) -> str:
    return "-" if x is None else f"{100.0 * float(x):.0f}%"


def _med(st: Mapping[str, Any], digits: int = 3) -> str:
    if not st or st.get("n", 0) == 0:
        return "-"
    return f"{_f(st['median'], digits)} (n={st['n']})"


def summary_table(
    summary: Mapping[str, Mapping[str, Any]], *, title: str = "Summary over the suite"
) -> str:
    """The per-method summary (see :func:`~.harness.summarise`) as a table."""
    methods = list(summary)
    refs = next(iter(summary.values()))["references"] if summary else dict(REFERENCES)

    def row(label: str, fn: Any) -> list[str]:
        return [label] + [fn(summary[m]) for m in methods]

    def ratio(label: str, key: str) -> list[str]:
        """The median of a ratio to its reference method, which the label names."""
        return row(f"{label} / {refs[key]}", lambda s: _med(s["ratios"][key]))

    rows = [
        row("plans", lambda s: str(s["n"])),
        row("certified safe", lambda s: f"{_pct(s['success_rate'])} ({s.get('successes', '?')})"),
    ]
    for status in _statuses(summary):
        rows.append(row(f"  {status}", lambda s, st=status: str(s["statuses"].get(st, 0))))
    rows += [
        row("violations", lambda s: str(s["violations"])),
        row("false_safe (must be 0)", lambda s: str(s["false_safe"])),
        row("cross-check failures", lambda s: str(s["crosscheck_failures"])),
        row("instantaneous turns", lambda s: str(s["instantaneous"])),
        row("within all limits", lambda s: str(s["within_limits"])),
        ratio("cross-track", "cross_track_ratio"),
        ratio("path length", "path_length_ratio"),
        ratio("delay", "delay_ratio"),
        ratio("|Δv|", "speed_change_ratio"),
        ratio("path length", "path_length_ratio_thesis"),
        ratio("|Δv|", "speed_change_ratio_thesis"),
        row("median cross-track (m)", lambda s: _f(s["metrics"]["max_cross_track"]["median"], 1)),
        row("median delay (s)", lambda s: _f(s["metrics"]["delay"]["median"], 2)),
        row("median |Δv| (m/s)", lambda s: _f(s["metrics"]["peak_speed_change"]["median"], 2)),
        row("median time (s)", lambda s: _f(s["time"]["median"], 3)),
        row("p90 time (s)", lambda s: _f(s["time"]["p90"], 3)),
    ]
    return text_table([""] + methods, rows, title=title)


def _in_status_order(statuses: Iterable[str]) -> list[str]:
    """``statuses`` in :data:`STATUS_ORDER`, any others after them, sorted."""
    seen = set(statuses)
    return [v for v in STATUS_ORDER if v in seen] + sorted(seen - set(STATUS_ORDER))


def _statuses(summary: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """The statuses that occur in any method's summary, in :data:`STATUS_ORDER`."""
    return _in_status_order(k for s in summary.values() for k in s.get("statuses", {}))


def status_text(statuses: Mapping[str, int]) -> str:
    """``{"optimal": 3, "not-found": 1}`` -> ``"optimal 3, not-found 1"`` (status order)."""
    return ", ".join(f"{k} {statuses[k]}" for k in _in_status_order(statuses)) or "-"


def situation_heading(sit: Situation) -> str:
    """One line about a situation's nominal flight, for the per-case tables."""
    if sit.single:
        c = sit.conflict()
        return (
            f"{sit.name}: nominal min separation {c.min_separation:.1f} m "
            f"(rU + rT = {sit.required_separation:.0f} m), horizon {sit.horizon:g} s"
        )
    found = sit.conflicts()
    which = ", ".join(f"{c.name} at {c.t_in:.1f} s" for c in found) or "none"
    return (
        f"{sit.name}: {len(sit.intruders)} intruders, {len(sit.zones)} zones, horizon "
        f"{sit.horizon:g} s; nominal conflicts: {which}"
    )


def format_comparison(table: ComparisonTable) -> str:
    """Every encounter's table, then the summary, as ``ptcot compare`` prints them."""
    parts = []
    for enc in table.encounters:
        recs = table.records_for(enc.name)
        if recs:
            parts.append(case_table(recs, title=situation_heading(enc)))
    parts.append(summary_table(summarise(table.records)))
    return "\n\n".join(parts)


# --------------------------------------------------------------------------- markdown
_MD_COLS: list[tuple[str, Any]] = [
    ("status", lambda r: str(r.get("status"))),
    ("min clearance (m)", lambda r: _f(r.get("min_clearance"), 1)),
    ("cross-track (m)", lambda r: _f(r.get("max_cross_track"), 0)),
    ("off route (m)", lambda r: _f(r.get("final_cross_track"), 0)),
    ("extra length (m)", lambda r: _f(r.get("extra_path_length"), 0)),
    ("delay (s)", lambda r: _f(r.get("delay"), 2)),
    ("peak Δv (m/s)", lambda r: _f(r.get("peak_speed_change"), 1)),
    ("turn rate (°/s)", _turn),
    ("effort (m²/s³)", lambda r: _f(r.get("control_effort"), 1)),
    ("bounds", _bounds),
    ("time (s)", lambda r: _f(r.get("total_time"), 3)),
]


def markdown_records(records: Sequence[Mapping[str, Any]]) -> str:
    """Every record as one row of a markdown table (encounter, method, the main metrics)."""
    rows = [
        [str(r["encounter"]), str(r["method"])] + [fn(r) for _, fn in _MD_COLS] for r in records
    ]
    return markdown_table(["case", "method"] + [c for c, _ in _MD_COLS], rows)


def markdown_summary(summary: Mapping[str, Mapping[str, Any]]) -> str:
    """The per-method summary as a markdown table (one row per method)."""
    header = ["method", "safe", "violations", "false_safe", "cross-check fails",
              "cross-track / thesis-position", "path length / thesis-position",
              "delay / thesis-position", "Δv / thesis-speed", "path length / thesis",
              "Δv / thesis", "median time (s)", "p90 time (s)", "statuses"]  # fmt: skip
    rows = []
    for m, s in summary.items():
        r = s["ratios"]

        def med(key: str, r: Mapping[str, Any] = r) -> str:
            return _f(r[key]["median"], 3) if key in r else "-"

        rows.append([
            m, _pct(s["success_rate"]), str(s["violations"]), str(s["false_safe"]),
            str(s["crosscheck_failures"]), med("cross_track_ratio"), med("path_length_ratio"),
            med("delay_ratio"), med("speed_change_ratio"), med("path_length_ratio_thesis"),
            med("speed_change_ratio_thesis"), _f(s["time"]["median"], 3),
            _f(s["time"]["p90"], 3), status_text(s["statuses"]),
        ])  # fmt: skip
    return markdown_table(header, rows)
