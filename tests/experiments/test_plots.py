"""The sweep and solve-time figures as a reviewer reads them, and the caveat next to the
seed comparison: one legend in one place, units on the axes, tick labels apart, colours
that mean the same in every panel, bands explained, run counts shown."""

from __future__ import annotations

import math
from itertools import combinations
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

from numeric import CSV_RTOL, numbers_equal
from cmommt.experiments import report  # noqa: E402

RADII = (1000.0, 2000.0, 5000.0, 11000.0, 22000.0, 50000.0)
TEAMS = ((1, 4), (2, 8), (3, 12))


def _stats(runs: dict[str, int], steps: int = 200, missing: tuple[tuple[str, int], ...] = ()
           ) -> list[dict]:
    """Point statistics of a made-up sweep: A falls with the radius, more robots do better."""
    out = []
    for c, n in runs.items():
        for n_r, n_t in TEAMS:
            if (c, n_r) in missing:
                continue
            for r in RADII:
                a = 0.4 + 0.1 * n_r + 0.5 * math.exp(-r / 4000) - 0.05 * len(c) / 10
                out.append({"experiment": "fig3", "controller": c, "n_robots": n_r,
                            "n_targets": n_t, "work_radius": r, "steps": steps, "n": n,
                            "a_mean": min(a, 1.0), "a_sd": 0.1,
                            "a_se": 0.1 / math.sqrt(n) if n > 1 else math.nan})
    return out


@pytest.fixture
def figures(monkeypatch):
    """Figures :mod:`report` saves, captured (drawn) before they are written and closed."""
    captured: dict[str, object] = {}
    original = report.save_figure

    def capture(fig, path, dpi=None):
        captured[Path(path).name] = fig
        return original(fig, path, dpi)

    monkeypatch.setattr(report.plots, "save_figure", capture)
    return captured


def _drawn(fig):
    """``fig`` drawn on an Agg canvas (pyplot's close has taken its own away)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()
    return fig


def _no_collisions(fig) -> None:
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        texts = [ax.title, ax.xaxis.label, ax.yaxis.label]
        for axis, (lo, hi) in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
            texts += [t.label1 for t in axis.get_major_ticks()
                      if lo <= t.get_loc() <= hi and t.label1.get_visible()
                      and t.label1.get_text()]
        boxes = [(t.get_text(), t.get_window_extent(renderer)) for t in texts if t.get_text()]
        hits = [(a, b) for (a, x), (b, y) in combinations(boxes, 2) if x.overlaps(y)]
        assert not hits, hits
    # Titles of neighbouring panels must not run into each other either.
    titles = [ax.title.get_window_extent(renderer) for ax in fig.axes if ax.get_title()]
    assert not any(a.overlaps(b) for a, b in combinations(titles, 2))


def test_sweep_plots_one_legend_below_units_and_ticks(tmp_path, figures):
    # mpc lacks the 2-robot team: its 3-robot line must keep the 3-robot colour.
    stats = _stats({"acmommt": 250, "mpc": 3, "mpc-seed": 4}, missing=(("mpc", 2),))
    paths = report.plot_sweep(stats, tmp_path, "fig3")
    assert sorted(p.name for p in paths) == ["fig3.png", "fig3_by_team.png"]
    for name, fig in figures.items():
        _drawn(fig)
        assert len(fig.legends) == 1, name  # one legend for all panels ...
        assert all(ax.get_legend() is None for ax in fig.axes)  # ... and none inside one
        legend = fig.legends[0]
        renderer = fig.canvas.get_renderer()
        lowest = min(ax.get_tightbbox(renderer).y0 for ax in fig.axes)
        assert legend.get_window_extent(renderer).y1 <= lowest + 1  # under the panels
        labels = [t.get_text() for t in legend.get_texts()]
        assert "± 1 standard error of the mean (shaded)" in labels
        for ax in fig.axes:
            assert "[$10^3$ length units]" in ax.get_xlabel()
        assert "fraction observed" in fig.axes[0].get_ylabel()
        _no_collisions(fig)
        # A label has one colour in every panel.
        colours: dict[str, set] = {}
        for ax in fig.axes:
            for line in ax.get_lines():
                if not line.get_label().startswith("_"):
                    colours.setdefault(line.get_label(), set()).add(
                        matplotlib.colors.to_hex(line.get_color()))
        assert all(len(c) == 1 for c in colours.values()), colours
        assert len({next(iter(c)) for c in colours.values()}) == len(colours)
    by_ctrl = figures["fig3.png"]
    assert [ax.get_title() for ax in by_ctrl.axes] == [
        "acmommt\n250 runs per point", "mpc\n3 runs per point", "mpc-seed\n4 runs per point"]
    by_team = figures["fig3_by_team.png"]
    assert by_team.axes[1].get_title().endswith("runs per point: acmommt 250, mpc-seed 4")


def _line_colours(fig) -> dict[str, str]:
    return {line.get_label(): matplotlib.colors.to_hex(line.get_color())
            for ax in fig.axes for line in ax.get_lines() if not line.get_label().startswith("_")}


def test_a_controller_keeps_its_colour_whichever_others_are_drawn(tmp_path, figures):
    report.plot_sweep(_stats({"acmommt": 250, "mpc-coop": 50, "mpc-seed": 50}), tmp_path, "a")
    three = _line_colours(figures["a_by_team.png"])
    report.plot_sweep(_stats({"acmommt": 250, "mpc": 20, "mpc-coop": 50, "mpc-seed": 50,
                              "zz-new": 2}), tmp_path, "b")
    five = _line_colours(figures["b_by_team.png"])
    for c in ("acmommt", "mpc-coop", "mpc-seed"):
        assert five[c] == three[c], c
    assert len({five[c] for c in ("acmommt", "mpc", "mpc-coop", "mpc-seed", "zz-new")}) == 5


def test_many_controllers_keep_panel_titles_apart(tmp_path, figures):
    # Five controllers with three-digit run counts: the by-team titles wrap, not collide.
    runs = {"acmommt": 250, "mpc-seed": 125, "mpc-coop": 110, "mpc": 20, "learned": 250}
    report.plot_sweep(_stats(runs), tmp_path, "fig3")
    for fig in figures.values():
        _no_collisions(_drawn(fig))
    title = figures["fig3_by_team.png"].axes[0].get_title()
    assert title.replace("\n", " ").endswith(
        "runs per point: acmommt 250, learned 250, mpc 20, mpc-coop 110, mpc-seed 125")


def test_solve_time_plot_from_the_csv(tmp_path, figures):
    rows = [{"experiment": "fig2", "backend": b, "horizon": h, "n_robots": n,
             "n_targets": 2 * n, "sample_index": i, "status": status, "solve_time": t}
            for b in ("highs", "cplex") for h in (3, 5) for n in (1, 2, 3) for i in range(5)
            for status, t in [("failed", 1e-5) if b == "cplex" and n == 3
                              else ("optimal", 0.01 * n * h * (1 + i / 10))]]
    stats = report.solve_stats(rows)
    csv_path = report.write_csv(tmp_path / "fig2_solves.csv", stats)
    again = report.read_csv(csv_path)
    assert len(again) == len(stats)
    for a, b in zip(again, stats):
        assert a.keys() == b.keys()
        for k in a:  # floats are written with report.CSV_DIGITS significant digits
            assert numbers_equal(a[k], b[k], CSV_RTOL), k
    report.plot_solve_stats(again, tmp_path / "fig2.png")
    fig = _drawn(figures["fig2.png"])
    assert len(fig.legends) == 1 and all(ax.get_legend() is None for ax in fig.axes)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert {"highs", "cplex"} <= set(labels) and "bar: up to the 90th percentile" in labels
    assert fig.axes[0].get_ylabel() == "solve time of one MILP [ms]"
    for ax in fig.axes:
        assert "every solve failed: cplex" in ax.get_title() and "= 3" in ax.get_title()
        assert "5 states per size" in ax.get_title()
    _no_collisions(fig)
    # The store's path draws the same figure from the raw rows.
    assert report.plot_solves(rows, tmp_path) == [tmp_path / "fig2.png"]


def test_read_csv_types_and_empty_fields(tmp_path):
    path = report.write_csv(tmp_path / "p.csv", [{"controller": "mpc", "n": 3, "a_se": math.nan,
                                                   "work_radius": 5000.0}])
    (row,) = report.read_csv(path)
    assert row["controller"] == "mpc" and row["n"] == 3 and isinstance(row["n"], int)
    assert row["work_radius"] == 5000.0 and math.isnan(row["a_se"])


def test_seed_comparison_states_the_size_of_a_small_sweep():
    small = report.seed_comparison("fig3", _stats({"acmommt": 2, "mpc": 1}, steps=50))
    head = small.split("| quantity |")[0]
    assert "**Caveat: a small sweep.**" in head
    assert "acmommt 2, mpc 1 run(s) per point, T = 50 steps" in head
    assert "250 runs per point" in head
    full = report.seed_comparison("fig3", _stats({"acmommt": 250, "mpc": 250}))
    assert "Caveat" not in full and "as the seed's 250 runs per point" in full
    # A mix: one controller short of the seed's size is a small sweep.
    assert "Caveat" in report.seed_comparison("fig3", _stats({"acmommt": 250, "mpc": 3}))
