"""Tables a person reads never cut digits in an 80-column terminal."""

from __future__ import annotations

import io
import math

import pytest
from rich.console import Console

from cmommt.experiments import report


def _point(ctrl: str, n_r: int, radius: float, **over) -> dict:
    s = {"experiment": "fig3", "controller": ctrl, "n_robots": n_r, "n_targets": 4 * n_r,
         "work_radius": radius, "steps": 200, "n": 250, "a_mean": 0.912345, "a_sd": 0.1,
         "a_se": 0.004567, "wall_time_mean": 135.912, "solver_calls": 10,
         "solve_time_median": 0.0123, "solve_time_max": 0.98765, "time_limit_hits": 191,
         "bound_mean": 0.882123, "bound_n": 250, "gap_closed": -3.25012,
         "gap_closed_se": 2.25512, "gap_n": 250}
    s.update(over)
    return s


def _paired(ctrl: str, n_r: int, radius: float) -> dict:
    return {"experiment": "fig3", "controller": ctrl, "baseline": "acmommt", "n_robots": n_r,
            "n_targets": 4 * n_r, "work_radius": radius, "steps": 200, "n": 32,
            "a_mean": 0.753123, "baseline_mean": 0.710456, "diff_mean": -0.534123,
            "diff_se": 0.033123, "gain": -1.144, "bound_mean": 0.883123,
            "gap_closed": 0.2513, "gap_closed_se": 0.0451, "gap_n": 32}


def _tables() -> list[tuple[str, list[str], list[list[str]]]]:
    points = [_point(c, n, r) for c in ("mpc-central", "acmommt", "mpc-seed")
              for n in (1, 5, 20) for r in (1000.0, 22000.0, 50000.0)]
    points.append(_point("acmommt", 3, 5000.0, gap_closed=math.nan, steps=50))
    paired = [_paired(c, n, r) for c in ("mpc-central", "mpc") for n in (2, 20)
              for r in (5000.0, 50000.0)]
    solves = [{"experiment": "fig2", "backend": b, "horizon": h, "n_robots": n,
               "n_targets": 2 * n, "n": 200, "median_s": 0.2241, "p90_s": 1.98765,
               "max_s": 10.00123, "not_optimal": 17, "failed": 3}
              for b in ("highs", "gurobi") for h in (3, 5) for n in (1, 5)]
    return [("mean A-metric ± standard error per point", *report.point_table_rows(points)),
            ("paired against acmommt (same seeds)", *report.paired_table_rows(paired)),
            ("solve time of one MILP", *report.solve_table_rows(solves))]


@pytest.mark.parametrize("width", [80, 100])
def test_tables_fit_and_show_every_cell_in_full(width: int) -> None:
    for title, head, body in _tables():
        console = Console(width=width, record=True, file=io.StringIO())
        report.print_table(title, head, body, legend=report.legend_for(head), console=console)
        text = console.export_text()
        assert "…" not in text and "..." not in text
        lines = text.splitlines()
        assert max(len(line.rstrip()) for line in lines) <= width
        tokens = set(text.split())
        for row in body:
            for cell in row:
                assert cell in tokens, (title, cell)
        for h in head:   # every header is shown (possibly on two lines)
            assert all(word in tokens for word in h.split()), (title, h)


def test_a_table_that_fits_stays_whole() -> None:
    head, body = ["controller", "n_R", "mean A"], [["acmommt", "2", "0.5000"]]
    console = Console(width=80, record=True, file=io.StringIO())
    report.print_table("t", head, body, console=console)
    assert "part" not in console.export_text()
    assert len(report.fit_tables("t", head, body, 80)) == 1
