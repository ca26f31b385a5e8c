"""Drive a plan through an engine into the store, with a progress bar.

The parent process is the only writer: each row an engine returns is committed at
once (one transaction per run), so progress is durable run by run.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from cmommt.experiments.engines import Engine
from cmommt.experiments.estimate import Eta
from cmommt.experiments.store import ResultStore
from cmommt.fileio import progress_wanted


@dataclass(frozen=True)
class Progress:
    """Counts of one execution, for the closing summary line."""

    total: int
    """Items (runs or solves) in the grid."""
    stored_before: int
    """Items found in the store and skipped (resume)."""
    inserted: int
    """Items computed and stored now."""
    duplicates: int
    """Items computed but already stored by someone else (dropped by the unique key)."""
    elapsed: float
    """Seconds spent computing [s]."""


def auto_batch(n_items: int, workers: int, cap: int = 16) -> int:
    """Batch size giving each worker >= 4 tasks (for load balance and a live progress
    bar) while amortising task overhead on short runs."""
    return max(1, min(cap, n_items // max(1, 4 * workers)))


def chunks(items: Sequence[Any], size: int) -> list[list[Any]]:
    return [list(items[k:k + size]) for k in range(0, len(items), size)]


def ramped_chunks(items: Sequence[Any], size: int, workers: int) -> list[list[Any]]:
    """Batches of ``size``, except the first and the last ones: ``workers`` of 1, 2, 4,
    ... items first, and ``workers`` of ... 4, 2, 1 last.

    The first finished runs then arrive after one run's time rather than a whole batch's,
    so the progress bar has a measured pace at once; the small batches at the end keep
    every worker busy until close to the last run, instead of one finishing a whole batch
    alone.  Which runs share a task does not change their results.
    """
    w = max(1, workers)
    up = [n for n in _doubling(size) for _ in range(w)]
    down = [n for n in reversed(_doubling(size)) for _ in range(w)]
    if len(items) < sum(up) + sum(down):
        down = []
    sizes: list[int] = []
    left = len(items) - sum(down)
    for n in up:
        if left <= 0:
            break
        sizes.append(min(n, left))
        left -= sizes[-1]
    while left > 0:
        sizes.append(min(size, left))
        left -= sizes[-1]
    sizes += down
    out, k = [], 0
    for n in sizes:
        out.append(list(items[k:k + n]))
        k += n
    return out


def _doubling(size: int) -> list[int]:
    """1, 2, 4, ... below ``size``."""
    out, n = [], 1
    while n < size:
        out.append(n)
        n *= 2
    return out


def _bar(label: str, total: int, done: int, enabled: bool, eta: Eta | None) -> Any:
    from rich.console import Console
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress as RichProgress,
                               ProgressColumn, TaskProgressColumn, TextColumn,
                               TimeElapsedColumn, TimeRemainingColumn)
    from rich.text import Text

    class EtaColumn(ProgressColumn):
        """Time remaining from :class:`Eta`: "~" marks the up-front estimate."""

        def render(self, task: Any) -> Text:
            assert eta is not None
            seconds, measured = eta.remaining()
            clock = time.strftime("%H:%M:%S", time.gmtime(seconds)) if seconds < 86400 \
                else f"{seconds / 86400:.1f} days"
            return Text(("ETA " if measured else "ETA ~") + clock, style="progress.remaining")

    remaining: list[Any] = [EtaColumn()] if eta is not None else [TextColumn("ETA"),
                                                                  TimeRemainingColumn()]
    bar = RichProgress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                       TaskProgressColumn(),
                       TextColumn("{task.fields[rate]}"), TimeElapsedColumn(),
                       *remaining, console=Console(stderr=True),
                       disable=not progress_wanted(enabled))
    task = bar.add_task(label, total=total, completed=done, rate="")
    return bar, task


def execute(store: ResultStore, table: str, definition_hash: str, engine: Engine,
            fn: Callable[[Any], list[Any]], tasks: Sequence[Any], *, total: int,
            stored_before: int, label: str, show_progress: bool = True, unit: str = "runs",
            row_of: Callable[[Any], dict[str, Any]] = lambda item: item,
            on_item: Callable[[Any], None] | None = None, eta: Eta | None = None,
            key_of: Callable[[dict[str, Any]], tuple[Any, ...]] | None = None) -> Progress:
    """Run ``fn`` over ``tasks`` on ``engine`` and commit every returned row.

    Parameters
    ----------
    store, table :
        Where rows go; ``definition_hash`` is stamped on each.
    fn :
        Task function; returns a list of items, one per run.
    row_of :
        Extracts the store row from an item (default: the item is the row).
    on_item :
        Called with each item after its row is committed (e.g. to save a trajectory).
    eta, key_of :
        Time remaining of the bar, told of each finished row by its store key.
    """
    inserted = duplicates = 0
    bar, task = _bar(label, total, stored_before, show_progress, eta)
    t0 = time.perf_counter()
    with bar:
        for items in engine.imap_unordered(fn, tasks):
            for item in items:
                row = dict(row_of(item))
                row["definition_hash"] = definition_hash
                if store.add(table, row):
                    inserted += 1
                else:
                    duplicates += 1
                if on_item is not None:
                    on_item(item)
                if eta is not None and key_of is not None:
                    eta.finished(key_of(row))
            elapsed = time.perf_counter() - t0
            done = inserted + duplicates
            bar.update(task, advance=len(items),
                       rate=f"{done / elapsed:.2f} {unit}/s" if elapsed > 0 else "")
    return Progress(total, stored_before, inserted, duplicates, time.perf_counter() - t0)
