"""``ptcot_opt.io.files``: reading text, making result directories and writing records as CSV,
each failure one ScenarioError naming the file or the field."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import pytest

from ptcot_opt.exceptions import ScenarioError
from ptcot_opt.io.files import make_dir, read_text, records_csv


def test_read_text_utf8_with_or_without_a_bom(tmp_path: Path) -> None:
    p = tmp_path / "s.toml"
    p.write_bytes('\ufeffname = "é"\n'.encode())
    assert read_text(p, "scenario file") == 'name = "é"\n'
    p.write_text("plain\n", encoding="utf-8")
    assert read_text(str(p), "scenario file") == "plain\n"


def test_read_text_errors_name_the_file_and_the_kind(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"is a directory, not a scenario file"):
        read_text(tmp_path, "scenario file")
    missing = tmp_path / "none.daa"
    with pytest.raises(ScenarioError, match=r"none\.daa: cannot read .daa file"):
        read_text(missing, ".daa file")
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(b'name = "\xe9"\n')
    with pytest.raises(ScenarioError, match=r"not a UTF-8 text file \(byte 8 is 0xe9\); save"):
        read_text(bad, "scenario file", hint="; save it as UTF-8")


def test_make_dir_creates_parents_and_names_the_field(tmp_path: Path) -> None:
    out = make_dir(tmp_path / "a" / "b")
    assert out.is_dir() and make_dir(out) == out  # it may exist
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ScenarioError, match=r"--out: cannot create directory"):
        make_dir(blocker / "sub", "--out")


def test_records_csv_columns_and_empty_cells() -> None:
    recs = [{"a": 1, "b": None}, {"b": 2.5, "c": "x"}]
    text = records_csv(recs)
    assert text.splitlines()[0] == "a,b,c" and text.endswith("\r\n")
    rows = list(csv.DictReader(io.StringIO(text)))
    assert rows == [{"a": "1", "b": "", "c": ""}, {"a": "", "b": "2.5", "c": "x"}]
    only = records_csv(recs, ["c", "a"], lineterminator="\n")
    assert only == "c,a\n,1\nx,\n"  # the given order; other keys left out
    assert records_csv([], ["a"]) == "a\r\n"
