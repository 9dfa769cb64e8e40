"""Files in and out, each failure one :class:`~ptcot_opt.exceptions.ScenarioError` that names
the file: reading a text file, creating a results directory, records as CSV."""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..exceptions import ScenarioError

__all__ = ["make_dir", "read_text", "records_csv"]


def read_text(path: str | Path, kind: str, *, hint: str = "") -> str:
    """The text of ``path``, UTF-8 (a byte-order mark is allowed), or an error naming the file
    and ``kind`` (``"scenario file"``): a directory, an unreadable file, or one that is not
    UTF-8 (then ``hint`` follows the message)."""
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8-sig")
    except IsADirectoryError:
        raise ScenarioError(f"{p}: is a directory, not a {kind}") from None
    except OSError as exc:
        raise ScenarioError(f"{p}: cannot read {kind} ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            f"{p}: not a UTF-8 text file (byte {exc.start} is {exc.object[exc.start]:#04x}){hint}"
        ) from None


def make_dir(path: str | Path, field: str = "out") -> Path:
    """``path`` created with its parents (it may exist), or an error naming ``field``."""
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ScenarioError(f"{field}: cannot create directory {str(out)!r} ({exc})") from None
    return out


def records_csv(
    records: Sequence[Mapping[str, Any]],
    columns: Sequence[str] | None = None,
    *,
    lineterminator: str = "\r\n",
) -> str:
    """``records`` as CSV text: a header of ``columns`` (default: every key, in order of first
    appearance), None as an empty cell, other keys left out."""
    cols: list[str] = list(columns) if columns is not None else []
    if columns is None:
        for r in records:
            cols.extend(k for k in r if k not in cols)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore", lineterminator=lineterminator)
    w.writeheader()
    for r in records:
        w.writerow({k: "" if r.get(k) is None else r.get(k) for k in cols})
    return buf.getvalue()
