"""Table content shared by terminal and Markdown tables: headers, formatted cells, legends."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from cmommt.experiments.report.stats import BASELINE


def _pct(x: Any, spec: str = "+.1f") -> str:
    """A share as a percentage, or "—" where there is none."""
    if x is None or not math.isfinite(x):
        return "—"
    return format(100 * x, spec) + "%"


def _with_overrides(stats: Sequence[Mapping[str, Any]], head: list[str],
                    body: list[list[str]], after: str = "R_work") -> tuple[list[str],
                                                                           list[list[str]]]:
    """``head`` and ``body`` with an ``overrides`` column after ``after`` (the points'
    scenario overrides, readably) where some point has overrides."""
    from cmommt.experiments.definitions import overrides_label

    if not any("overrides" in s for s in stats):
        return head, body
    at = head.index(after) + 1
    labels = [overrides_label(str(s.get("overrides", "{}"))) or "none" for s in stats]
    return (head[:at] + ["overrides"] + head[at:],
            [row[:at] + [lab] + row[at:] for row, lab in zip(body, labels)])


def paired_table_rows(stats: Sequence[Mapping[str, Any]]) -> tuple[list[str], list[list[str]]]:
    head = ["controller", "vs", "n_R", "n_T", "R_work", "paired runs", "mean A", "baseline A",
            "difference", "± s.e.", "gain", "bound", "gap closed", "± s.e."]
    body = [[s["controller"], s["baseline"], str(s["n_robots"]), str(s["n_targets"]),
             f"{s['work_radius']:g}", str(s["n"]), _fmt(s["a_mean"]), _fmt(s["baseline_mean"]),
             _fmt(s["diff_mean"], "+.4f"), _fmt(s["diff_se"]), _fmt(100 * s["gain"], "+.1f") + "%",
             _bound_cell(s), _pct(s.get("gap_closed")), _pct(s.get("gap_closed_se"), ".1f")]
            for s in stats]
    return _with_overrides(stats, head, body)


def _bound_cell(s: Mapping[str, Any]) -> str:
    b = s.get("bound_mean")
    return "—" if b is None or not math.isfinite(b) else format(b, ".4f")


#: Legend lines for the columns a table shows (printed under it).
LEGEND = {
    "bound": "bound: mean static upper bound on A (robots placed anew at every step to "
             "cover the most targets; cmommt bound, docs/bound.md)",
    "gap closed": "gap closed: share of the {base} -> bound gap closed, "
                  "mean(A - A_{base}) / mean(bound - A_{base}) on the seeds both ran, "
                  "± delta-method s.e.; — for {base} itself or no gap",
}


def legend_for(head: Sequence[str], baseline: str = BASELINE) -> list[str]:
    """The legend lines of the columns in ``head``."""
    return [text.format(base=baseline) for col, text in LEGEND.items() if col in head]


def _fmt(x: Any, spec: str = ".4f") -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return format(x, spec) if isinstance(x, float) else str(x)


def point_table_rows(stats: Sequence[Mapping[str, Any]]) -> tuple[list[str], list[list[str]]]:
    head = ["controller", "n_R", "n_T", "R_work", "T", "runs", "mean A",
            "± s.e.", "bound", "gap closed", "± s.e.", "wall [s]", "solve med [ms]",
            "solve max [ms]", "limit hits"]
    body = [[s["controller"], str(s["n_robots"]), str(s["n_targets"]),
             f"{s['work_radius']:g}", str(s["steps"]), str(s["n"]), _fmt(s["a_mean"]),
             _fmt(s["a_se"]), _bound_cell(s), _pct(s.get("gap_closed")),
             _pct(s.get("gap_closed_se"), ".1f"), _fmt(s["wall_time_mean"], ".3f"),
             _fmt(1e3 * s["solve_time_median"], ".1f"), _fmt(1e3 * s["solve_time_max"], ".1f"),
             str(s["time_limit_hits"])] for s in stats]
    return _with_overrides(stats, head, body)


def solve_table_rows(stats: Sequence[Mapping[str, Any]]) -> tuple[list[str], list[list[str]]]:
    head = ["backend", "N", "n_R", "n_T", "states", "median [ms]", "p90 [ms]", "max [ms]",
            "not optimal", "failed"]
    body = [[s["backend"], str(s["horizon"]), str(s["n_robots"]), str(s["n_targets"]),
             str(s["n"]), _fmt(1e3 * s["median_s"], ".2f"), _fmt(1e3 * s["p90_s"], ".2f"),
             _fmt(1e3 * s["max_s"], ".2f"), str(s["not_optimal"]), str(s.get("failed", 0))]
            for s in stats]
    return head, body
