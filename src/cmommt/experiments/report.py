"""Aggregates, tables, CSV, plots and ``report.md`` from the rows of a store.

Statistics per point: ``n`` runs, mean A-metric, sample standard deviation and the
standard error ``sd / sqrt(n)`` (NaN for n < 2); with the store's bounds, the mean
static bound of the point's scenarios (:mod:`cmommt.analysis.bound`) and the share of the
A-CMOMMT -> bound gap the controller closes (:func:`gap_share`).  For ``fig2``: median,
90th percentile and maximum solve time per (backend, N, n_R, n_T), and the number of
non-optimal statuses.

Tables printed for a person (:func:`print_table`) never cut digits: a table wider than
the terminal is split into several, each repeating the identifying columns.
"""

from __future__ import annotations

import csv
import io
import math
import textwrap
from collections import defaultdict
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cmommt.experiments.store import KEYS
from cmommt.fileio import atomic_write
from cmommt.viz.view import LENGTH_UNIT

#: A point of a sweep (or a model size of ``fig2``): the store's key without the index
#: of the run (or sample) within the point.
POINT_KEY = tuple(c for c in KEYS["runs"] if c != "run_index")
SOLVE_KEY = tuple(c for c in KEYS["solves"] if c != "sample_index")
#: The controller whose gap to the bound the others' shares refer to (the seed's baseline).
BASELINE = "acmommt"
#: A mean gap to the bound below this is none (e.g. every run at 1.000): no share.
GAP_MIN = 1e-9

#: What the seed reports in section 4.2 (approximate, read from the text).
SEED_CLAIMS = {
    "fig3": {"level": 0.715, "level_from": 22000.0, "gain": 0.25, "gain_from": 22000.0,
             "plateau_mpc": 11000.0, "plateau_acmommt": 22000.0},
    "ratio1": {"level": 0.98, "level_from": 10000.0, "gain": 0.38, "gain_from": 22000.0},
}
#: Absolute tolerance on the team-averaged curve for calling it a plateau.
PLATEAU_TOL = 0.02


def gap_share(a: Sequence[float], base: Sequence[float],
              bound: Sequence[float]) -> tuple[float, float]:
    """Share of the baseline -> bound gap that ``a`` closes, on paired seeds.

    ``share = mean(a - base) / mean(bound - base)``, a ratio of means over the seeds both
    controllers ran; its standard error by the delta method on the per-seed pairs,
    ``sqrt(sum((d_i - share g_i)^2) / (n (n - 1))) / mean(g)`` with ``d = a - base`` and
    ``g = bound - base``.  Returns ``(nan, nan)`` when there is no seed or the mean gap is
    below :data:`GAP_MIN`; the standard error is NaN for one seed.
    """
    d = np.asarray(a, dtype=float) - np.asarray(base, dtype=float)
    g = np.asarray(bound, dtype=float) - np.asarray(base, dtype=float)
    if d.size == 0 or not g.mean() >= GAP_MIN:
        return math.nan, math.nan
    share = float(d.mean() / g.mean())
    if d.size < 2:
        return share, math.nan
    resid = d - share * g
    return share, float(math.sqrt(float(resid @ resid) / (d.size * (d.size - 1))) / g.mean())


def _bound_lookup(bounds: Mapping[tuple[Any, ...], float] | None
                  ) -> Callable[[Mapping[str, Any]], float | None]:
    if not bounds:
        return lambda r: None
    from cmommt.experiments.bounds import run_key

    return lambda r: bounds.get(run_key(r))


def point_stats(rows: Iterable[Mapping[str, Any]],
                bounds: Mapping[tuple[Any, ...], float] | None = None,
                baseline: str = BASELINE) -> list[dict[str, Any]]:
    """Mean A-metric and its standard error per point, sorted by point.

    With ``bounds`` (``{bounds key: a_bound}``, see :mod:`cmommt.experiments.bounds`):
    ``bound_mean`` over the point's runs that have a bound (``bound_n`` of them) and, for
    every controller but ``baseline``, ``gap_closed`` ± ``gap_closed_se``
    (:func:`gap_share`) on the ``gap_n`` seeds it shares with ``baseline``.
    """
    rows = list(rows)
    bound_of = _bound_lookup(bounds)
    groups: dict[tuple[Any, ...], list[Mapping[str, Any]]] = defaultdict(list)
    for r in rows:
        groups[tuple(r[k] for k in POINT_KEY)].append(r)
    base_runs: dict[tuple[Any, ...], dict[int, float]] = defaultdict(dict)
    for r in rows:
        if r["controller"] == baseline:
            base_runs[_point_no_ctrl(r)][int(r["run_index"])] = float(r["a_metric"])
    out = []
    for key in sorted(groups):
        g = groups[key]
        b = [v for v in map(bound_of, g) if v is not None]
        base = base_runs.get(_point_no_ctrl(g[0]), {})
        pairs = [(float(r["a_metric"]), base[int(r["run_index"])], v) for r in g
                 if int(r["run_index"]) in base and (v := bound_of(r)) is not None]
        share, share_se = (gap_share(*zip(*pairs)) if pairs and g[0]["controller"] != baseline
                           else (math.nan, math.nan))
        a = np.array([r["a_metric"] for r in g], dtype=float)
        sd = float(a.std(ddof=1)) if a.size > 1 else math.nan
        walls = [r["wall_time"] for r in g if r["wall_time"] is not None]
        calls = sum(int(r["solver_calls"] or 0) for r in g)
        meds = [r["solve_time_median"] for r in g if r["solve_time_median"] is not None]
        maxs = [r["solve_time_max"] for r in g if r["solve_time_max"] is not None]
        out.append({
            **dict(zip(POINT_KEY, key)), "n": int(a.size), "a_mean": float(a.mean()),
            "a_sd": sd, "a_se": sd / math.sqrt(a.size) if a.size > 1 else math.nan,
            "wall_time_mean": float(np.mean(walls)) if walls else math.nan,
            "solver_calls": calls,
            "solve_time_median": float(np.median(meds)) if meds else math.nan,
            "solve_time_max": float(np.max(maxs)) if maxs else math.nan,
            "time_limit_hits": sum(int(r["time_limit_hits"] or 0) for r in g),
            "bound_mean": float(np.mean(b)) if b else math.nan, "bound_n": len(b),
            "gap_closed": share, "gap_closed_se": share_se,
            "gap_n": len(pairs) if g[0]["controller"] != baseline else 0,
        })
    return out


def _point_no_ctrl(r: Mapping[str, Any]) -> tuple[Any, ...]:
    return tuple(r[k] for k in POINT_KEY if k != "controller")


def paired_stats(rows: Iterable[Mapping[str, Any]], baseline: str,
                 bounds: Mapping[tuple[Any, ...], float] | None = None) -> list[dict[str, Any]]:
    """Each controller against ``baseline`` on the runs both have, point by point.

    Runs pair by ``run_index`` (the same seed for every controller at a point), so the
    difference is a mean of per-seed differences and its standard error is that of the
    paired sample -- the honest comparison when one controller has far fewer runs.
    With ``bounds``: the mean bound of those seeds and the share of the ``baseline`` ->
    bound gap closed (:func:`gap_share`), on the ``gap_n`` paired seeds with a bound.
    """
    bound_of = _bound_lookup(bounds)
    by_point: dict[tuple[Any, ...], dict[str, dict[int, float]]] = defaultdict(dict)
    seed_bound: dict[tuple[Any, ...], dict[int, float]] = defaultdict(dict)
    key_no_ctrl = tuple(k for k in POINT_KEY if k != "controller")
    for r in rows:
        point = tuple(r[k] for k in key_no_ctrl)
        by_point[point].setdefault(r["controller"], {})[int(r["run_index"])] = float(r["a_metric"])
        v = bound_of(r)
        if v is not None:
            seed_bound[point][int(r["run_index"])] = v
    out = []
    for point in sorted(by_point):
        ctrls = by_point[point]
        base = ctrls.get(baseline)
        if base is None:
            continue
        for name in sorted(c for c in ctrls if c != baseline):
            common = sorted(set(base) & set(ctrls[name]))
            if not common:
                continue
            a = np.array([ctrls[name][i] for i in common])
            b = np.array([base[i] for i in common])
            d = a - b
            se = float(d.std(ddof=1) / math.sqrt(d.size)) if d.size > 1 else math.nan
            with_bound = [i for i in common if i in seed_bound[point]]
            bnd = [seed_bound[point][i] for i in with_bound]
            share, share_se = gap_share([ctrls[name][i] for i in with_bound],
                                        [base[i] for i in with_bound], bnd)
            out.append({**dict(zip(key_no_ctrl, point)), "controller": name,
                        "baseline": baseline, "n": int(d.size), "a_mean": float(a.mean()),
                        "baseline_mean": float(b.mean()), "diff_mean": float(d.mean()),
                        "diff_se": se,
                        "gain": float(a.mean() / b.mean() - 1.0) if b.mean() > 0 else math.nan,
                        "bound_mean": float(np.mean(bnd)) if bnd else math.nan,
                        "gap_closed": share, "gap_closed_se": share_se,
                        "gap_n": len(with_bound)})
    return out


def _pct(x: Any, spec: str = "+.1f") -> str:
    """A share as a percentage, or "—" where there is none."""
    if x is None or not math.isfinite(x):
        return "—"
    return format(100 * x, spec) + "%"


def paired_table_rows(stats: Sequence[Mapping[str, Any]]) -> tuple[list[str], list[list[str]]]:
    head = ["controller", "vs", "n_R", "n_T", "R_work", "paired runs", "mean A", "baseline A",
            "difference", "± s.e.", "gain", "bound", "gap closed", "± s.e."]
    body = [[s["controller"], s["baseline"], str(s["n_robots"]), str(s["n_targets"]),
             f"{s['work_radius']:g}", str(s["n"]), _fmt(s["a_mean"]), _fmt(s["baseline_mean"]),
             _fmt(s["diff_mean"], "+.4f"), _fmt(s["diff_se"]), _fmt(100 * s["gain"], "+.1f") + "%",
             _bound_cell(s), _pct(s.get("gap_closed")), _pct(s.get("gap_closed_se"), ".1f")]
            for s in stats]
    return head, body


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


#: Statuses whose solve time is a real solve time (a time-limit hit is capped, but real).
TIMED_STATUSES = ("optimal", "time_limit")


def solve_stats(rows: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Solve-time summary per (backend, N, n_R, n_T)."""
    groups: dict[tuple[Any, ...], list[Mapping[str, Any]]] = defaultdict(list)
    for r in rows:
        groups[tuple(r[k] for k in SOLVE_KEY)].append(r)
    out = []
    for key in sorted(groups):
        # A solve that failed (e.g. over a size-limited licence) has no solve time worth
        # reporting: its few microseconds would pose as the fastest solver.
        t = np.array([r["solve_time"] for r in groups[key] if r["status"] in TIMED_STATUSES],
                     dtype=float)
        nan = math.nan
        out.append({**dict(zip(SOLVE_KEY, key)), "n": len(groups[key]),
                    "median_s": float(np.median(t)) if t.size else nan,
                    "p90_s": float(np.percentile(t, 90)) if t.size else nan,
                    "max_s": float(t.max()) if t.size else nan,
                    "not_optimal": sum(r["status"] != "optimal" for r in groups[key]),
                    "failed": len(groups[key]) - int(t.size)})
    return out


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
    return head, body


def solve_table_rows(stats: Sequence[Mapping[str, Any]]) -> tuple[list[str], list[list[str]]]:
    head = ["backend", "N", "n_R", "n_T", "states", "median [ms]", "p90 [ms]", "max [ms]",
            "not optimal", "failed"]
    body = [[s["backend"], str(s["horizon"]), str(s["n_robots"]), str(s["n_targets"]),
             str(s["n"]), _fmt(1e3 * s["median_s"], ".2f"), _fmt(1e3 * s["p90_s"], ".2f"),
             _fmt(1e3 * s["max_s"], ".2f"), str(s["not_optimal"]), str(s.get("failed", 0))]
            for s in stats]
    return head, body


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


def markdown_table(head: Sequence[str], body: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in body]
    return "\n".join(lines)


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


#: Resolution of the written plots [dots per inch], unless matplotlib's ``savefig.dpi``
#: is set to a number (``matplotlib.rc_context({"savefig.dpi": 80})`` for smaller files).
FIGURE_DPI = 120


def save_figure(fig: Any, path: str | Path, dpi: float | None = None) -> Path:
    """``fig.savefig`` through a temporary name, then rename (see :data:`FIGURE_DPI`)."""
    import matplotlib

    if dpi is None:
        rc = matplotlib.rcParams["savefig.dpi"]
        dpi = FIGURE_DPI if rc == "figure" else float(rc)

    def write(tmp: str) -> None:
        fig.savefig(tmp, format="png", dpi=dpi, bbox_inches="tight")

    return atomic_write(path, write, suffix=".png")


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def bound_curves(stats: Sequence[Mapping[str, Any]]) -> dict[tuple[int, int],
                                                               tuple[np.ndarray, np.ndarray]]:
    """Mean bound vs R_work per team ``(n_R, n_T)``: per radius, from the controller row
    with the most seeds with a bound (every controller's scenarios share their bounds)."""
    best: dict[tuple[int, int, float], Mapping[str, Any]] = {}
    for s in stats:
        if s.get("bound_n", 0) > 0:
            key = (s["n_robots"], s["n_targets"], s["work_radius"])
            if key not in best or s["bound_n"] > best[key]["bound_n"]:
                best[key] = s
    out = {}
    for team in sorted({k[:2] for k in best}):
        radii = sorted(k[2] for k in best if k[:2] == team)
        out[team] = (np.array(radii), np.array([best[(*team, r)]["bound_mean"]
                                                for r in radii]))
    return out


def _series_colour(k: int) -> Any:
    import matplotlib

    return matplotlib.colormaps["tab10"](k % 10)


#: The controllers' colours in sweep plots, in this order (tab10), so that a controller has
#: the same colour in every figure whichever others it is drawn with; any other controller
#: takes the next colours, in name order.
CONTROLLER_COLOURS = ("acmommt", "mpc-coop", "mpc-seed", "mpc", "learned", "mpc-central",
                      "local", "random")


def controller_colours(controllers: Sequence[str]) -> dict[str, Any]:
    """The colour of each of ``controllers`` (see :data:`CONTROLLER_COLOURS`)."""
    others = sorted(set(controllers) - set(CONTROLLER_COLOURS))
    order = {c: k for k, c in enumerate((*CONTROLLER_COLOURS, *others))}
    return {c: _series_colour(order[c]) for c in controllers}


def _runs_title(controller: str, runs: str) -> str:
    return f"{controller}\n{runs} {'run' if runs == '1' else 'runs'} per point"


def _runs_per_point(stats: Sequence[Mapping[str, Any]], controller: str,
                    team: tuple[int, int] | None = None) -> str:
    """``"250"`` or ``"3-4"``: the runs per point of a controller (at one team)."""
    n = [s["n"] for s in stats if s["controller"] == controller
         and (team is None or (s["n_robots"], s["n_targets"]) == team)]
    return f"{min(n)}" if min(n) == max(n) else f"{min(n)}-{max(n)}"


def _style_panel(ax: Any) -> None:
    """Radii in thousands (five-digit tick labels side by side collide), at most six
    ticks, and a title font that lets two-line titles fit their panel."""
    from matplotlib.ticker import FuncFormatter, MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(nbins=6, steps=[1, 2, 2.5, 5, 10]))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v / 1000:g}"))
    ax.title.set_fontsize(9)


def _legend_below(fig: Any, axes: Sequence[Any]) -> None:
    """One legend for all panels, under them (never over the data), with the band
    explained: every labelled artist once, then the meaning of the shading."""
    from matplotlib.patches import Patch

    handles: dict[str, Any] = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    handles["± 1 standard error of the mean (shaded)"] = Patch(color="0.5", alpha=0.25, lw=0)
    fig.legend(list(handles.values()), list(handles), loc="upper center", fontsize=8,
               bbox_to_anchor=(0.5, 0.0), ncol=min(len(handles), 4), frameon=False)


CURVE_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "<", ">")


def plot_sweep(stats: Sequence[Mapping[str, Any]], out: Path, name: str) -> list[Path]:
    """A vs R_work with standard-error bands: one panel per controller (lines per team,
    as the seed's Fig. 3), and one panel per team (lines per controller).  Where the
    store has bounds, each panel also draws the static bound as a dashed curve (per team,
    in the team's colour)."""
    plt = _pyplot()
    curves = bound_curves(stats)
    bound_label = "static bound (robots placed anew each step)"
    controllers = sorted({s["controller"] for s in stats})
    teams = sorted({(s["n_robots"], s["n_targets"]) for s in stats})
    by: dict[tuple[Any, ...], list[Any]] = {(s["controller"], s["n_robots"], s["n_targets"]): []
                                           for s in stats}
    for s in stats:
        by[(s["controller"], s["n_robots"], s["n_targets"])].append(s)

    def draw(ax: Any, series: list[Mapping[str, Any]], label: str, marker: str | None) -> Any:
        """One curve; ``marker`` (hollow, one shape per controller) keeps curves that
        coincide, such as several controllers at A = 1, apart to the eye."""
        series = sorted(series, key=lambda s: s["work_radius"])
        r = np.array([s["work_radius"] for s in series])
        m = np.array([s["a_mean"] for s in series])
        se = np.nan_to_num(np.array([s["a_se"] for s in series]))
        style = ({"marker": "o", "ms": 3} if marker is None
                 else {"marker": marker, "ms": 5, "mfc": "none", "mew": 1.0})
        (line,) = ax.plot(r, m, label=label, **style)
        ax.fill_between(r, m - se, m + se, color=line.get_color(), alpha=0.25, lw=0)
        return line.get_color()

    paths = []
    layouts = (("", controllers, lambda c: [(c, t) for t in teams],
                lambda c, t: f"$n_R$={t[0]}, $n_T$={t[1]}",
                lambda c: _runs_title(c, _runs_per_point(stats, controller=c))),
               ("_by_team", teams, lambda t: [(c, t) for c in controllers],
                lambda c, t: c, lambda t: f"$n_R$={t[0]}, $n_T$={t[1]}\n" + textwrap.fill(
                    "runs per point: " + ", ".join(f"{c} {_runs_per_point(stats, c, t)}"
                                                   for c in controllers if (c, *t) in by),
                    width=44, break_on_hyphens=False)))
    colour_of = controller_colours(controllers)
    for suffix, panels, members, label, title in layouts:
        fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.6),
                                 sharey=True, squeeze=False)
        for ax, panel in zip(axes[0], panels):
            # One radius scale and one colour per team (or controller) in every panel, so
            # that panels compare at a glance and one legend serves all.
            if ax is not axes[0][0]:
                ax.sharex(axes[0][0])
            ax.set_prop_cycle(color=[_series_colour(teams.index(t)) if suffix == ""
                                     else colour_of[c]
                                     for c, t in members(panel) if (c, *t) in by])
        for ax, panel in zip(axes[0], panels):
            drawn = False
            for c, t in members(panel):
                if (c, *t) in by:
                    shape = (None if suffix == "" else
                             CURVE_MARKERS[controllers.index(c) % len(CURVE_MARKERS)])
                    colour = draw(ax, by[(c, *t)], label(c, t), shape)
                    if suffix == "" and t in curves:
                        # One dashed bound per team, in that team's colour.
                        ax.plot(*curves[t], ls="--", lw=1, color=colour)
                        drawn = True
            if drawn:
                ax.plot([], [], ls="--", lw=1, color="grey",
                        label="static bound (dashed, team's colour)")
            if suffix == "_by_team" and panel in curves:
                ax.plot(*curves[panel], ls="--", lw=1, color="black", label=bound_label)
            ax.set_title(title(panel))
            ax.set_xlabel(f"work radius $R_{{work}}$ [$10^3$ {LENGTH_UNIT}]")
            ax.set_ylim(0, 1.02)
            ax.grid(alpha=0.3)
            _style_panel(ax)
        axes[0][0].set_ylabel("mean A-metric [fraction observed]")
        _legend_below(fig, axes[0])
        paths.append(save_figure(fig, out / f"{name}{suffix}.png"))
        plt.close(fig)
    return paths


def plot_solves(rows: Sequence[Mapping[str, Any]], out: Path) -> list[Path]:
    """Solve time per model size and backend, as the seed's Fig. 2 (see
    :func:`plot_solve_stats`); written to ``out / "fig2.png"``."""
    return [plot_solve_stats(solve_stats(rows), out / "fig2.png")]


def plot_solve_stats(stats: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """One panel per horizon N, every backend on one shared log axis: the median solve
    time per model size (line) with a bar up to the 90th percentile.  Sizes at which
    every solve of a backend failed (e.g. over a size-limited licence) have no mark and
    are named under the panel's title.  Draws from :func:`solve_stats` rows, so a
    ``fig2_solves.csv`` redraws the figure without the store."""
    from matplotlib.lines import Line2D
    from matplotlib.ticker import FuncFormatter

    plt = _pyplot()
    horizons = sorted({int(s["horizon"]) for s in stats})
    backends = sorted({s["backend"] for s in stats})
    markers = "osD^v<>p*h"
    fig, axes = plt.subplots(1, len(horizons), figsize=(4.6 * len(horizons), 3.8),
                             sharey=True, squeeze=False)
    for ax, horizon in zip(axes[0], horizons):
        failed = []
        for k, backend in enumerate(backends):
            mine = sorted((s for s in stats if s["backend"] == backend
                           and int(s["horizon"]) == horizon), key=lambda s: s["n_robots"])
            ok = [s for s in mine if np.isfinite(s["median_s"])]
            lost = [int(s["n_robots"]) for s in mine if not np.isfinite(s["median_s"])]
            if lost:
                failed.append(f"{backend} $\\tilde n_R$ = {', '.join(map(str, lost))}")
            if not ok:
                continue
            # Dodged sideways so that the backends' bars do not hide each other.
            x = np.array([s["n_robots"] for s in ok]) + 0.08 * (k - (len(backends) - 1) / 2)
            med = 1e3 * np.array([s["median_s"] for s in ok])
            p90 = 1e3 * np.array([s["p90_s"] for s in ok])
            ax.errorbar(x, med, yerr=[np.zeros_like(med), p90 - med], color=_series_colour(k),
                        marker=markers[k % len(markers)], ms=4, lw=1.2, capsize=2,
                        elinewidth=0.8, label=backend)
        sizes = sorted({int(s["n_robots"]) for s in stats if int(s["horizon"]) == horizon})
        states = max(int(s["n"]) for s in stats if int(s["horizon"]) == horizon)
        ax.set_xticks(sizes)
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.set_title(f"N = {horizon}, {states} states per size"
                     + ("\nevery solve failed: " + "; ".join(failed) if failed else ""),
                     fontsize=9)
        ax.set_xlabel(r"robots in the model $\tilde n_R$ (targets $\tilde n_T = 2 \tilde n_R$)")
        ax.grid(alpha=0.3, which="both")
    axes[0][0].set_ylabel("solve time of one MILP [ms]")
    handles, labels = axes[0][0].get_legend_handles_labels()
    for ax in axes[0][1:]:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    handles.append(Line2D([], [], color="0.3", marker="o", ms=4, lw=1.2))
    labels.append("median over the states (line)")
    handles.append(Line2D([], [], color="0.3", marker="_", ms=6, ls="", mew=0.8))
    labels.append("bar: up to the 90th percentile")
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0), fontsize=8,
               ncol=min(len(labels), 3), frameon=False)
    try:
        return save_figure(fig, path)
    finally:
        plt.close(fig)


def curve_summary(stats: Sequence[Mapping[str, Any]], controller: str,
                  level_from: float) -> dict[str, float]:
    """Team-averaged curve of one controller: its level beyond ``level_from`` and the
    smallest radius from which it stays within :data:`PLATEAU_TOL` of that level."""
    per_r: dict[float, list[float]] = defaultdict(list)
    for s in stats:
        if s["controller"] == controller:
            per_r[s["work_radius"]].append(s["a_mean"])
    radii = sorted(per_r)
    curve = {r: float(np.mean(per_r[r])) for r in radii}
    tail = [curve[r] for r in radii if r > level_from]
    level = float(np.mean(tail)) if tail else math.nan
    onset = math.nan
    if tail:
        for r in radii:
            if all(abs(curve[q] - level) <= PLATEAU_TOL for q in radii if q >= r):
                onset = r
                break
    return {"level": level, "plateau_from": onset}


SEED_TEXT = {
    "fig3": "Seed (n_T = 4 n_R): A = 1 for very small areas; the decentralized MPC settles "
            "around A = 0.715 from R_work ≈ 11000, A-CMOMMT keeps falling until R_work ≈ "
            "22000; for R_work > 22000 MPC is better by approx. 25%.",
    "ratio1": "Seed (n_T = n_R): MPC averages A around 0.98 for R_work > 10000, an "
              "improvement of approx. 38% over A-CMOMMT for R_work > 22000.",
}


#: Runs per point behind the seed's Fig. 3 and its 1:1 figures (section 4.2).
SEED_RUNS = 250
#: The run length the seed comparison was made for (the seed does not state its T).
SEED_STEPS = 200


def sweep_size_note(stats: Sequence[Mapping[str, Any]]) -> str:
    """What the comparison with the seed rests on: runs per point and T, with a caveat
    when the sweep is smaller than the seed's (levels from 2 runs are no test of it)."""
    controllers = sorted({s["controller"] for s in stats})
    steps = sorted({int(s["steps"]) for s in stats})
    size = (", ".join(f"{c} {_runs_per_point(stats, c)}" for c in controllers)
            + f" run(s) per point, T = {'/'.join(map(str, steps))} steps")
    small = min(s["n"] for s in stats) < SEED_RUNS or steps != [SEED_STEPS]
    if not small:
        return f"This sweep: {size}, as the seed's {SEED_RUNS} runs per point."
    return (f"**Caveat: a small sweep.** This sweep: {size}; the seed averaged "
            f"{SEED_RUNS} runs per point (its T is not stated; {SEED_STEPS} steps is "
            "cmommt's default).  With fewer runs the levels, plateaus and gains below "
            "have larger sampling errors (the ± s.e. of the table above), and another T "
            "changes the A-metric itself: read them as a smoke test, not as a check of "
            "the seed's figures.")


def seed_comparison(name: str, stats: Sequence[Mapping[str, Any]]) -> str:
    """Markdown lines putting our levels, plateaus and gains next to the seed's, after a
    line on the sweep's size (:func:`sweep_size_note`)."""
    claims = SEED_CLAIMS.get(name)
    if not claims:
        return ""
    controllers = sorted({s["controller"] for s in stats})
    lines = [SEED_TEXT[name], "", sweep_size_note(stats), "",
             "| quantity | controller | ours | seed |", "|---|---|---|---|"]
    summ = {c: curve_summary(stats, c, claims["level_from"]) for c in controllers}
    gain_from = claims["gain_from"]
    base = curve_summary(stats, "acmommt", gain_from)["level"] if "acmommt" in controllers \
        else math.nan
    for c in controllers:
        is_mpc = c.startswith("mpc")
        seed_level = (f"≈ {claims['level']}" if is_mpc else
                      f"≈ {claims['level'] / (1 + claims['gain']):.3f} (implied)"
                      if c == "acmommt" else "-")
        lines.append(f"| mean A, R_work > {claims['level_from']:g}, averaged over teams | {c} "
                     f"| {_fmt(summ[c]['level'], '.3f')} | {seed_level} |")
        seed_plateau = claims.get("plateau_mpc" if is_mpc else "plateau_acmommt"
                                  if c == "acmommt" else "")
        lines.append(f"| plateau from R_work (±{PLATEAU_TOL}) | {c} | "
                     f"{_fmt(summ[c]['plateau_from'], 'g')} | "
                     f"{f'≈ {seed_plateau:g}' if seed_plateau else '-'} |")
        if c != "acmommt" and math.isfinite(base) and base > 0:
            lv = curve_summary(stats, c, gain_from)["level"]
            lines.append(f"| gain over acmommt, R_work > {gain_from:g} | {c} | "
                         f"{100 * (lv / base - 1):+.1f}% | "
                         f"{'≈ +' + format(100 * claims['gain'], '.0f') + '%' if is_mpc else '-'} |")
    return "\n".join(lines)
