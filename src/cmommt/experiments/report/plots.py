"""The sweep and ``fig2`` plots, written atomically as PNG."""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cmommt.experiments.report.stats import _runs_per_point, bound_curves, solve_stats
from cmommt.fileio import atomic_write
from cmommt.viz.view import LENGTH_UNIT

#: Resolution of the written plots [dots per inch], unless matplotlib's ``savefig.dpi``
#: is set to a number (``matplotlib.rc_context({"savefig.dpi": 80})`` for smaller files).
FIGURE_DPI = 120


def save_figure(fig: Any, path: str | Path, dpi: float | None = None,
                metadata: Mapping[str, str] | None = None) -> Path:
    """``fig.savefig`` through a temporary name, then rename (see :data:`FIGURE_DPI`);
    ``metadata``: PNG text chunks (:func:`cmommt.viz.provenance.png_text`)."""
    import matplotlib

    if dpi is None:
        rc = matplotlib.rcParams["savefig.dpi"]
        dpi = FIGURE_DPI if rc == "figure" else float(rc)

    def write(tmp: str) -> None:
        fig.savefig(tmp, format="png", dpi=dpi, bbox_inches="tight",
                    metadata=dict(metadata or {}))

    return atomic_write(path, write, suffix=".png")


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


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


def sweep_figure_text(fig: Any, experiment: str, definition_json: str, key: str,
                      values: Sequence[str]) -> dict[str, str]:
    """The PNG text chunks (:mod:`cmommt.viz.provenance`) of a drawn sweep figure: one
    configuration per ``key`` value it draws (e.g. each point), with the experiment and
    its definition, and every string the figure prints."""
    import json

    from cmommt.viz.provenance import figure_texts, png_text

    fig.canvas.draw()
    configs = [{"experiment": experiment, "definition": json.loads(definition_json),
                key: v} for v in values]
    return png_text(configs, figure_texts(fig))

