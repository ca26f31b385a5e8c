"""The README's headline table: every controller on the held-out study's seeds.

Mean A-metric of each controller at 2/8, 5/20 and 3/3, R_work 20000, T = 200, seed-4.2,
over the study's 32 paired seeds, with the share of the A-CMOMMT -> static bound gap it
closes (``cmommt.experiments.report.gap_share``, ± its delta-method standard error).  Each
controller's rows come from the stores that hold its current defaults (``SOURCES``); the
bounds and A-CMOMMT from the study store.  The README must hold exactly what this prints
(``tests/experiments/test_committed_results.py``).

Usage::

    python -m benchmarks.headline_table
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from cmommt.experiments.bounds import run_key
from cmommt.experiments.report import gap_share
from cmommt.experiments.store import ResultStore

STUDY = "benchmarks/results/study/results.sqlite"
# (label, controller, stores): a point's rows come from the first store that has them.
# `mpc`'s 2/8 and 5/20 rows with 5 targets per model are in study_nt5; at 3/3 the
# model holds all three targets, so the study store's rows stand.
SOURCES = (
    ("A-CMOMMT", "acmommt", (STUDY,)),
    ("mpc-seed", "mpc-seed", (STUDY,)),
    ("mpc", "mpc", ("benchmarks/results/study_nt5/results.sqlite", STUDY)),
    ("learned", "learned", (STUDY,)),
    ("mpc-coop", "mpc-coop", ("benchmarks/results/study_coop_drop/results.sqlite",)),
)
POINTS = ((2, 8), (5, 20), (3, 3))
RADIUS = 20000.0


def rows_by_point(store: str, controller: str) -> dict[tuple[int, int], dict[int, Any]]:
    """``(n_R, n_T) -> {seed: row}`` of one controller at :data:`RADIUS`."""
    rows = ResultStore.read(store).rows(
        "runs", "WHERE controller = ? AND work_radius = ?", (controller, RADIUS))
    out: dict[tuple[int, int], dict[int, Any]] = {}
    for r in rows:
        out.setdefault((r["n_robots"], r["n_targets"]), {})[r["seed"]] = r
    return out


def cell(rows: dict[int, Any] | None, base: dict[int, Any], bound: dict[Any, float],
         gap: bool) -> tuple[str, str]:
    """``(mean A, gap share)`` of one controller at one point, on the seeds it shares
    with A-CMOMMT; ``–`` where it has no rows there."""
    if not rows:
        return "–", "–"
    seeds = sorted(set(rows) & set(base))
    a = [rows[s]["a_metric"] for s in seeds]
    mean = f"{np.mean(a):.3f}"
    if not gap:
        return mean, "–"
    share, se = gap_share(a, [base[s]["a_metric"] for s in seeds],
                          [bound[run_key(base[s])] for s in seeds])
    return mean, f"{100 * share:.0f} ± {100 * se:.0f} %"


def table() -> str:
    """The Markdown table (each line within 80 columns)."""
    bounds = {run_key(b): b["a_bound"] for b in ResultStore.read(STUDY).rows("bounds")}
    base = rows_by_point(STUDY, "acmommt")
    head = ["controller"]
    for n_r, n_t in POINTS:
        head += [f"{n_r}/{n_t}: A"] + (["closed"] if n_r != n_t else [])
    lines = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 1)]
    bound_row = ["bound"]
    for point in POINTS:
        vals = [bounds[run_key(r)] for r in base[point].values()]
        bound_row += [f"{np.mean(vals):.3f}"] + (["100 %"] if point[0] != point[1] else [])
    lines.append("| " + " | ".join(bound_row) + " |")
    for label, controller, stores in SOURCES:
        mine: dict[tuple[int, int], dict[int, Any]] = {}
        for store in reversed(stores):
            mine.update(rows_by_point(store, controller))
        row = [label]
        for point in POINTS:
            gap = point[0] != point[1]
            a, share = cell(mine.get(point), base[point], bounds, gap)
            row += [a] + ([share] if gap else [])
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argparse.ArgumentParser(description=__doc__.split("\n\n")[0]).parse_args(argv)
    print(table())
    return 0


if __name__ == "__main__":
    sys.exit(main())
