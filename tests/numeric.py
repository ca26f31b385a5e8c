"""Compare printed results as numbers, not as text.

Floating-point results move in their last bits with the numerics library (numpy's
summation order, for one), so a committed table or CSV is held to what its code makes
today with a stated tolerance rather than character by character:

* a CSV written by :func:`cmommt.experiments.report.write_csv` (``CSV_DIGITS``
  significant digits) matches when every number agrees to ``CSV_RTOL`` relative;
* a rounded table cell ("0.715 ± 0.012 (32)") matches when its text agrees and each
  number agrees within one unit of its last printed digit.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path

from cmommt.experiments import report

#: Relative tolerance of a CSV number: 10 significant digits are written, so a rounding
#: at the last one may move by 1e-10 relative; anything coarser is a real difference.
CSV_RTOL = 1e-9

_NUMBER = re.compile(r"[-+−]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")


def numbers_equal(a: object, b: object, rtol: float) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        if not isinstance(a, int | float) or not isinstance(b, int | float):
            return False
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return math.isclose(a, b, rel_tol=rtol, abs_tol=rtol)
    return a == b


def csv_mismatches(made: Path, committed: Path, rtol: float = CSV_RTOL) -> list[str]:
    """Differences between two CSVs read back by :func:`report.read_csv`, one line each
    (empty when they agree to ``rtol``): header, row count, then cell by cell."""
    a, b = report.read_csv(made), report.read_csv(committed)
    if not a or not b:
        return [] if a == b else [f"{len(a)} rows made, {len(b)} committed"]
    if list(a[0]) != list(b[0]):
        return [f"columns {list(a[0])} made, {list(b[0])} committed"]
    if len(a) != len(b):
        return [f"{len(a)} rows made, {len(b)} committed"]
    return [f"row {i + 2}, {k}: {ra[k]!r} made, {rb[k]!r} committed"
            for i, (ra, rb) in enumerate(zip(a, b)) for k in ra
            if not numbers_equal(ra[k], rb[k], rtol)]


def _split(cell: str) -> tuple[list[str], list[str]]:
    return _NUMBER.split(cell), _NUMBER.findall(cell)


def _last_digit_unit(text: str) -> float:
    mantissa = re.split("[eE]", text)[0]
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    exponent = int(re.split("[eE]", text)[1]) if re.search("[eE]", text) else 0
    return 10.0 ** (exponent - decimals)


def cells_mismatch(documented: str, made: str) -> str | None:
    """Why two rounded cells differ, or None when they agree: the same text around the
    numbers, and numbers within one unit of their last printed digit."""
    (text_a, num_a), (text_b, num_b) = _split(documented), _split(made)
    if text_a != text_b or len(num_a) != len(num_b):
        return f"{documented!r} documented, {made!r} made"
    for x, y in zip(num_a, num_b):
        fx, fy = (float(s.replace("−", "-")) for s in (x, y))
        unit = max(_last_digit_unit(x), _last_digit_unit(y))
        if abs(fx - fy) > unit * (1 + 1e-9):
            return f"{documented!r} documented, {made!r} made"
    return None


def tables_mismatch(documented: Sequence[Sequence[str]],
                    made: Sequence[Sequence[str]]) -> list[str]:
    """Cell-by-cell differences of two tables (lists of rows of cells)."""
    if len(documented) != len(made):
        return [f"{len(documented)} rows documented, {len(made)} made"]
    out = []
    for i, (ra, rb) in enumerate(zip(documented, made)):
        if len(ra) != len(rb):
            out.append(f"row {i}: {len(ra)} cells documented, {len(rb)} made")
            continue
        out += [f"row {i}: {m}" for a, b in zip(ra, rb) if (m := cells_mismatch(a, b))]
    return out
