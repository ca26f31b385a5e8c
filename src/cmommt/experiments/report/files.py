"""CSV and text files of a report, written atomically; CSV read back typed."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from cmommt.fileio import atomic_write


#: Significant digits of a float in a CSV: enough for any statistic we report, few enough
#: that a last-bit change of the numerics (numpy's summation order) does not churn files.
CSV_DIGITS = 10


def _csv_value(value: Any) -> Any:
    """A missing number is an empty field, as in the store (NULL), never ``nan``; a float
    has :data:`CSV_DIGITS` significant digits."""
    if isinstance(value, float):
        if math.isnan(value):
            return None
        text = format(value, f".{CSV_DIGITS}g")
        # A whole float keeps its point, so that read_csv types it as a float again.
        return text if any(c in text for c in ".eni") else text + ".0"
    return value


def write_csv(path: str | Path, rows: Sequence[Mapping[str, Any]]) -> Path:
    """Write dict rows as CSV atomically (columns from the first row; NaN as empty)."""
    buf = io.StringIO()
    if rows:
        w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows({k: _csv_value(v) for k, v in row.items()} for row in rows)
    return write_text(path, buf.getvalue(), ".csv")


def _csv_cell(text: str) -> Any:
    if text == "":
        return math.nan
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def read_csv(path: str | Path) -> list[dict[str, Any]]:
    """Rows written by :func:`write_csv`, typed again: integers, floats (empty: NaN) and
    strings -- e.g. a committed ``*_points.csv`` to redraw its plots without the store."""
    with open(path, newline="", encoding="utf-8") as f:
        return [{k: _csv_cell(v) for k, v in row.items()} for row in csv.DictReader(f)]


def write_text(path: str | Path, text: str, suffix: str = ".tmp") -> Path:
    def write(tmp: str) -> None:
        Path(tmp).write_text(text, encoding="utf-8")

    return atomic_write(path, write, suffix=suffix)
