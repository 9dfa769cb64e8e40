"""``reporting``: roots printed as the thesis prints them, and the plain-text and markdown
tables."""

from __future__ import annotations

import doctest

from ptcot_opt import reporting
from ptcot_opt.reporting import format_root, markdown_table, text_table


def test_roots_as_the_thesis_prints_them() -> None:
    assert format_root(complex(85.857864, 0.0)) == "85.86"
    assert format_root(complex(120.0, -35.777)) == "120.00 - 35.78i"
    assert format_root(complex(120.0, 35.777), digits=1) == "120.0 + 35.8i"
    assert format_root(complex(1000.0, 1e-10)) == "1000.00"  # rounding, not a complex root


def test_text_table_aligns_the_first_column_left_and_the_others_right() -> None:
    got = text_table(["name", "a"], [["x", "1"], ["long", "22"]], title="T")
    assert got.splitlines() == ["T", "name   a", "----  --", "x      1", "long  22"]


def test_markdown_table_escapes_a_bar_in_a_cell() -> None:
    assert markdown_table(["k", "v"], [["a|b", "1"]]).splitlines() == [
        "| k | v |",
        "|---|---|",
        "| a\\|b | 1 |",
    ]
    assert doctest.testmod(reporting, raise_on_error=True).failed == 0
