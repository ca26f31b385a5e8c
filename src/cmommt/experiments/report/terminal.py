"""Tables printed for a person: never a cut digit; split to fit the terminal."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

#: Headers of the columns that identify a row; a split table repeats them in every part.
KEY_HEADERS = ("experiment", "controller", "vs", "backend", "N", "n_R", "n_T", "R_work", "T")


_TEXT_HEADERS = ("experiment", "controller", "vs", "backend")


def _header_lines(header: str, width: int) -> str:
    """``header`` on two lines (split at a space) when it is wider than ``width`` cells
    and splitting narrows it, so that a column is as wide as its numbers need."""
    if len(header) <= width or " " not in header:
        return header
    cuts = [i for i, ch in enumerate(header) if ch == " "]
    best = min(cuts, key=lambda i: max(i, len(header) - i - 1))
    return header[:best] + "\n" + header[best + 1:]


def _rich_table(title: str, head: Sequence[str], body: Sequence[Sequence[str]],
                cols: Sequence[int]) -> Any:
    from rich import box
    from rich.markup import escape
    from rich.table import Table

    # One space of padding plus the (blank) divider: two spaces between columns.
    table = Table(title=escape(title), box=box.SIMPLE_HEAD, show_edge=False, pad_edge=False,
                  padding=(0, 0, 0, 1))
    for j in cols:
        h = head[j]
        cells = max((len(r[j]) for r in body), default=0)
        # escape: "[ms]" would otherwise be read as rich markup and vanish.  Numbers never
        # wrap or shrink; names fold onto a second line rather than lose characters.
        text = h in _TEXT_HEADERS
        label = _header_lines(h, cells)
        table.add_column(escape(label), justify="left" if text else "right",
                         no_wrap=not text, overflow="fold",
                         min_width=None if text else max(cells, *map(len, label.split("\n"))))
    for row in body:
        table.add_row(*(escape(row[j]) for j in cols))
    return table


def _natural_width(table: Any) -> int:
    import io

    from rich.console import Console

    probe = Console(width=100_000, file=io.StringIO(), record=True)
    probe.print(table)
    return max((len(line.rstrip()) for line in probe.export_text().splitlines()), default=0)


def fit_tables(title: str, head: Sequence[str], body: Sequence[Sequence[str]],
               width: int) -> list[Any]:
    """Rich tables showing ``head``/``body`` within ``width`` columns, no cell cut.

    One table if it fits.  Otherwise identifying columns (:data:`KEY_HEADERS`) with one
    value in every row move into the title, and the other columns are spread over as few
    tables as fit (a "± s.e." column with the column before it), each repeating the
    identifying columns and titled "(part i/n)".
    """
    everything = list(range(len(head)))
    whole = _rich_table(title, head, body, everything)
    if _natural_width(whole) <= width:
        return [whole]
    n_key = 0
    while n_key < len(head) and head[n_key] in KEY_HEADERS:
        n_key += 1
    keys, fixed = [], []
    for j in range(n_key):
        values = {r[j] for r in body}
        if j > 0 and len(values) == 1:
            fixed.append(f"{head[j]} = {values.pop()}")
        else:
            keys.append(j)
    if fixed:
        title = f"{title}; {', '.join(fixed)}"
    rest = list(range(n_key, len(head)))
    if _natural_width(_rich_table(title, head, body, keys + rest)) <= width or not rest:
        return [_rich_table(title, head, body, keys + rest)]
    # A "± s.e." column stays with the value it belongs to.
    units: list[list[int]] = []
    for j in rest:
        if units and head[j].startswith("±"):
            units[-1].append(j)
        else:
            units.append([j])
    groups: list[list[int]] = []
    current: list[int] = []
    for unit in units:
        if current and _natural_width(_rich_table(title, head, body,
                                                  keys + current + unit)) > width:
            groups.append(current)
            current = []
        current += unit
    groups.append(current)
    return [_rich_table(f"{title} (part {i}/{len(groups)})", head, body, keys + g)
            for i, g in enumerate(groups, 1)]


def print_table(title: str, head: Sequence[str], body: Sequence[Sequence[str]],
                legend: Sequence[str] = (), console: Any = None) -> None:
    """Rich table(s) on standard output that fit the terminal (see :func:`fit_tables`),
    then the ``legend`` lines."""
    import sys

    from rich.console import Console
    from rich.markup import escape

    if console is None:
        # Off a terminal rich assumes 80 columns; a file or pipe gets the whole table.
        console = Console(width=None if sys.stdout.isatty() else 200)
    for table in fit_tables(title, head, body, console.width):
        console.print(table)
    for line in legend:
        console.print(escape(line), overflow="fold")
