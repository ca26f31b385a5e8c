"""Aggregates, tables, CSV, plots and ``report.md`` from the rows of a store.

Statistics per point: ``n`` runs, mean A-metric, sample standard deviation and the
standard error ``sd / sqrt(n)`` (NaN for n < 2); with the store's bounds, the mean
static bound of the point's scenarios (:mod:`cmommt.analysis.bound`) and the share of the
A-CMOMMT -> bound gap the controller closes (:func:`gap_share`).  For ``fig2``: median,
90th percentile and maximum solve time per (backend, N, n_R, n_T), and the number of
non-optimal statuses.

Tables printed for a person (:func:`print_table`) never cut digits: a table wider than
the terminal is split into several, each repeating the identifying columns.

One job per module: :mod:`.stats` (the numbers), :mod:`.cells` (table headers, cells
and legends), :mod:`.terminal` (tables for a person), :mod:`.markdown` (``report.md``
parts), :mod:`.files` (CSV and text files), :mod:`.plots` (figures).  Their public names
are re-exported here.
"""

from cmommt.experiments.report.cells import (
    LEGEND,
    legend_for,
    paired_table_rows,
    point_table_rows,
    solve_table_rows,
)
from cmommt.experiments.report.files import (
    CSV_DIGITS,
    read_csv,
    write_csv,
    write_text,
)
from cmommt.experiments.report.markdown import (
    SEED_CLAIMS,
    SEED_RUNS,
    SEED_STEPS,
    SEED_TEXT,
    markdown_table,
    seed_comparison,
    sweep_size_note,
)
from cmommt.experiments.report.plots import (
    CONTROLLER_COLOURS,
    CURVE_MARKERS,
    FIGURE_DPI,
    controller_colours,
    plot_solve_stats,
    plot_solves,
    plot_sweep,
    save_figure,
)
from cmommt.experiments.report.stats import (
    BASELINE,
    GAP_MIN,
    PLATEAU_TOL,
    POINT_KEY,
    SOLVE_KEY,
    TIMED_STATUSES,
    bound_curves,
    curve_summary,
    gap_share,
    paired_stats,
    point_stats,
    solve_stats,
)
from cmommt.experiments.report.terminal import (
    KEY_HEADERS,
    fit_tables,
    print_table,
)

__all__ = [
    "BASELINE",
    "CSV_DIGITS",
    "CONTROLLER_COLOURS",
    "CURVE_MARKERS",
    "FIGURE_DPI",
    "GAP_MIN",
    "KEY_HEADERS",
    "LEGEND",
    "PLATEAU_TOL",
    "POINT_KEY",
    "SEED_CLAIMS",
    "SEED_RUNS",
    "SEED_STEPS",
    "SEED_TEXT",
    "SOLVE_KEY",
    "TIMED_STATUSES",
    "bound_curves",
    "controller_colours",
    "curve_summary",
    "fit_tables",
    "gap_share",
    "legend_for",
    "markdown_table",
    "paired_stats",
    "paired_table_rows",
    "plot_solve_stats",
    "plot_solves",
    "plot_sweep",
    "point_stats",
    "point_table_rows",
    "print_table",
    "read_csv",
    "save_figure",
    "seed_comparison",
    "solve_stats",
    "solve_table_rows",
    "sweep_size_note",
    "write_csv",
    "write_text",
]
