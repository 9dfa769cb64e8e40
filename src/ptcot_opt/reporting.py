"""Plain-text tables in the style of the thesis (Tables 3.3, 5.2, 5.3, ...)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from .detection.single import Conflict

if TYPE_CHECKING:
    from .certify import HazardRecord

__all__ = ["conflict_table", "format_root", "hazard_table", "markdown_table", "text_table"]


def format_root(r: complex, digits: int = 2) -> str:
    """A root as the thesis prints it: ``85.86`` or ``120 - 35.77i``."""
    if abs(r.imag) <= 1e-12 * max(1.0, abs(r.real)):
        return f"{r.real:.{digits}f}"
    sign = "+" if r.imag > 0 else "-"
    return f"{r.real:.{digits}f} {sign} {abs(r.imag):.{digits}f}i"


def _km(p: tuple[float, float]) -> str:
    return f"({p[0] / 1000:.2f},{p[1] / 1000:.2f})"


def text_table(header: Sequence[str], rows: Sequence[Sequence[str]], *, title: str = "") -> str:
    """Left column left-aligned, others right-aligned, widths fitted to content."""
    cols = [list(header)] + [list(r) for r in rows]
    widths = [max(len(r[i]) for r in cols) for i in range(len(header))]
    out = []
    if title:
        out.append(title)

    def line(r: Sequence[str]) -> str:
        cells = [r[0].ljust(widths[0])] + [
            c.rjust(w) for c, w in zip(r[1:], widths[1:], strict=True)
        ]
        return "  ".join(cells).rstrip()

    out.append(line(header))
    out.append("  ".join("-" * w for w in widths))
    out.extend(line(r) for r in rows)
    return "\n".join(out)


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A markdown table: the header row, the ``|---|`` rule, then ``rows`` (a ``|`` inside a
    cell is escaped).

    >>> print(markdown_table(["case", "ms"], [["a", "1.5"]]))
    | case | ms |
    |---|---|
    | a | 1.5 |
    """
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(c.replace("|", "\\|") for c in r) + " |" for r in rows]
    return "\n".join(out)


def conflict_table(names: Sequence[str], conflicts: Sequence[Conflict], *, title: str = "") -> str:
    """Cases as columns, as in Tables 3.3 and 5.2: roots, positions at Δt1/Δt2, verdict."""
    n_roots = max([4] + [len(c.roots) for c in conflicts])
    rows: list[list[str]] = []
    for k in range(n_roots):
        rows.append(
            [f"Δt{k + 1} (s)"]
            + [format_root(c.roots[k]) if k < len(c.roots) else "-" for c in conflicts]
        )
    rows.append(
        ["t_in, t_out (s)"]
        + [
            ", ".join(f"{a:.2f}-{b:.2f}" for a, b in c.intervals) if c.intervals else "-"
            for c in conflicts
        ]
    )
    for label, attr in (
        ("UAV at t_in (km)", "a_in"),
        ("target at t_in (km)", "b_in"),
        ("UAV at t_out (km)", "a_out"),
        ("target at t_out (km)", "b_out"),
    ):
        rows.append(
            [label] + [_km(getattr(c.points[0], attr)) if c.points else "-" for c in conflicts]
        )
    rows.append(["min separation (m)"] + [f"{c.min_separation:.1f}" for c in conflicts])
    rows.append(["at t (s)"] + [f"{c.t_min_separation:.2f}" for c in conflicts])
    rows.append(["rU + rT (m)"] + [f"{c.required_separation:.0f}" for c in conflicts])
    rows.append(["collision detected"] + ["Yes" if c.conflict else "No" for c in conflicts])
    return text_table([""] + list(names), rows, title=title)


def hazard_table(records: Sequence[HazardRecord], *, title: str = "") -> str:
    """One row per hazard: kind, the exact loss intervals, the minimum clearance and when."""
    rows = []
    for r in records:
        ivs = ", ".join(f"{a:.2f}-{b:.2f}" for a, b in r.violations) or "-"
        rows.append([r.name, r.kind, ivs, f"{r.min_clearance:.1f}", f"{r.t_min:.2f}",
                     "Yes" if r.violations else "No"])  # fmt: skip
    header = ["hazard", "kind", "loss t_in-t_out (s)", "min clearance (m)", "at t (s)", "conflict"]
    return text_table(header, rows, title=title)
