"""Static figures of runs, drawn as the seed's Fig. 4.

Robots: solid trajectories in one colour each, from a hollow square (start) to a
diamond (position at the last step) surrounded by their observation (R1, solid), sensing
(R2, dashed) and communication (R3, dotted) circles.  Targets: grey dashed trajectories
from a small cross (start) to a circle at the last step, filled when observed then.  The
work-area boundary is the black circle.  The legend, outside the data, names every mark.
The whole work area is shown unless the run covers only a small part of it
(:func:`~cmommt.viz.view.choose_view`); a cropped view says so under its title.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cmommt.fileio import atomic_write
from cmommt.sim.result import RunResult
from cmommt.viz.view import LENGTH_UNIT, Ranges, choose_view, config_number, crop_note

#: Marks shared with the animation frames.
OBSERVED = "0.15"
UNOBSERVED = "white"
TARGET_TRAIL = "0.45"
RANGE_STYLES = (("-", "R1", "observation range"), ("--", "R2", "sensing range"),
                (":", "R3", "communication range"))
#: Default resolution of saved run figures [dots per inch].
DPI = 150


def robot_colors(n: int) -> list[Any]:
    """One colour per robot (tab10, repeating after ten)."""
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    return [cmap(i % 10) for i in range(n)]


def range_handles(rng: Ranges, color: Any) -> list[Any]:
    """Legend proxies of the R1/R2/R3 circles, with their radii."""
    from matplotlib.lines import Line2D

    radii = (rng.observation, rng.sensing, rng.communication)
    return [Line2D([], [], ls=ls, lw=0.9, color=color,
                   label=f"{name} = {r:g}, {what}")
            for (ls, name, what), r in zip(RANGE_STYLES, radii)]


def run_legend_handles(result: RunResult, show_ranges: bool = True) -> list[Any]:
    """Legend proxies for every mark :func:`plot_run` draws, in reading order."""
    from matplotlib.lines import Line2D

    rng = Ranges.of(result)
    c0 = robot_colors(1)[0]
    t_end = result.steps * _dt(result)
    handles = [
        Line2D([], [], color=c0, lw=1.4, label="robot trajectory (one colour per robot)"),
        Line2D([], [], ls="", marker="s", ms=4, mfc="white", mec=c0, mew=1.0,
               label="robot start"),
        Line2D([], [], ls="", marker="D", ms=6, mfc=c0, mec="k", mew=0.6,
               label=f"robot at t = {t_end:g} s (end)"),
    ]
    if show_ranges:
        handles += range_handles(rng, c0)
    handles += [
        Line2D([], [], ls="--", lw=0.7, color=TARGET_TRAIL, label="target trajectory"),
        Line2D([], [], ls="", marker="x", ms=3.5, mec=TARGET_TRAIL, mew=0.8,
               label="target start"),
        Line2D([], [], ls="", marker="o", ms=4.5, mfc=OBSERVED, mec=OBSERVED,
               label=f"target at t = {t_end:g} s, observed"),
        Line2D([], [], ls="", marker="o", ms=4.5, mfc=UNOBSERVED, mec=OBSERVED,
               label=f"target at t = {t_end:g} s, not observed"),
    ]
    if np.isfinite(rng.work):
        handles.append(Line2D([], [], color="k", lw=1.2,
                              label=f"work area, R_work = {rng.work:g}"))
    return handles


def _dt(result: RunResult) -> float:
    return config_number(result.config, "dt", 1.0)


def style_axes(ax: Any, view: Any) -> None:
    """Square view, equal scale, few ticks (long labels must not collide), units."""
    from matplotlib.ticker import MaxNLocator

    ax.set_xlim(*view.xlim)
    ax.set_ylim(*view.ylim)
    ax.set_aspect("equal")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(MaxNLocator(nbins=5, steps=[1, 2, 2.5, 5, 10]))
    ax.set_xlabel(f"x [{LENGTH_UNIT}]")
    ax.set_ylabel(f"y [{LENGTH_UNIT}]")


def default_title(result: RunResult) -> str:
    """Controller, team, work radius and the run's A-metric."""
    Rw = Ranges.of(result).work
    return (f"{result.config.get('controller', '?')}: {result.n_robots} robots, "
            f"{result.n_targets} targets, R_work = {Rw:g}, A = {result.a_metric:.3f}")


def plot_run(result: RunResult, ax: Any = None, *, full_area: bool | None = None,
             title: str | None = None, show_ranges: bool = True, legend: bool = True) -> Any:
    """Draw a run as the seed's Fig. 4 and return the axes.

    Parameters
    ----------
    result : RunResult
        The run, e.g. from :func:`~cmommt.sim.simulator.simulate` or
        :meth:`RunResult.load <cmommt.sim.result.RunResult.load>`.
    ax : matplotlib Axes, optional
        Where to draw; a new figure by default.
    full_area : bool or None
        ``True``: show the whole work area; ``False``: fit the view to the trajectories
        (with room for the range circles); ``None`` (default): the whole area unless the
        run covers only a small part of it (:func:`~cmommt.viz.view.choose_view`).  A
        cropped view says so under the title.
    title : str, optional
        Replaces the default title (controller, team, work radius, A-metric).
    show_ranges : bool
        Draw the R1/R2/R3 circles around the robots' final positions.
    legend : bool
        Draw the legend outside the axes, to their right (:func:`plot_runs` draws one
        for all panels instead).
    """
    from matplotlib.patches import Circle

    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(6.4, 5.2), dpi=DPI)
    rng = Ranges.of(result)
    robots, targets = result.robots, result.targets
    for j in range(targets.shape[1]):
        ax.plot(targets[:, j, 0], targets[:, j, 1], "--", color=TARGET_TRAIL, lw=0.7, zorder=2)
    ax.plot(targets[0, :, 0], targets[0, :, 1], "x", ms=3.5, mec=TARGET_TRAIL, mew=0.8,
            zorder=3)
    last_obs = result.observed[-1]
    ax.scatter(targets[-1, :, 0], targets[-1, :, 1], s=14, zorder=4,
               facecolors=np.where(last_obs, OBSERVED, UNOBSERVED).tolist(),
               edgecolors=OBSERVED, linewidths=0.8)
    for i, col in enumerate(robot_colors(robots.shape[1])):
        ax.plot(robots[:, i, 0], robots[:, i, 1], "-", color=col, lw=1.4, zorder=3)
        ax.plot(robots[0, i, 0], robots[0, i, 1], "s", ms=4, mfc="white", mec=col, mew=1.0,
                zorder=5)
        x, y = robots[-1, i, 0], robots[-1, i, 1]
        ax.plot([x], [y], "D", color=col, ms=6, mec="k", mew=0.6, zorder=6)
        if show_ranges:
            for r, (ls, _, _) in zip((rng.observation, rng.sensing, rng.communication),
                                     RANGE_STYLES):
                ax.add_patch(Circle((x, y), r, fill=False, ls=ls, lw=0.7, color=col, zorder=1))
    if np.isfinite(rng.work):
        ax.add_patch(Circle((0.0, 0.0), rng.work, fill=False, lw=1.2, color="k", zorder=1))
    view = choose_view(result, full_area, pad=None if show_ranges else 500.0)
    style_axes(ax, view)
    head = default_title(result) if title is None else title
    ax.set_title(head + (f"\n{crop_note(rng)}" if view.cropped else ""),
                 fontsize=9 if title is None else None)
    if legend:
        ax.legend(handles=run_legend_handles(result, show_ranges), loc="upper left",
                  bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=7, frameon=False)
    return ax


def plot_runs(results: Sequence[RunResult], *, titles: Sequence[str] | None = None,
              full_area: bool | None = None, show_ranges: bool = True,
              panel_size: float = 5.0) -> Any:
    """Runs side by side, tagged (a), (b), ..., with one legend under all panels.

    Returns the figure.  ``titles`` replace the default panel titles (the tag is kept).
    """
    import matplotlib.pyplot as plt

    n = len(results)
    if n == 0:
        raise ValueError("results: need at least one run")
    if titles is not None and len(titles) != n:
        raise ValueError(f"titles: need {n}, got {len(titles)}")
    fig, axes = plt.subplots(1, n, figsize=(panel_size * n + 0.6, panel_size + 1.4),
                             squeeze=False, layout="constrained", dpi=DPI)
    handles: dict[str, Any] = {}
    for k, (ax, result) in enumerate(zip(axes[0], results)):
        head = default_title(result) if titles is None else titles[k]
        tag = f"({chr(ord('a') + k)}) " if n > 1 else ""
        plot_run(result, ax=ax, title=tag + head, full_area=full_area,
                 show_ranges=show_ranges, legend=False)
        ax.title.set_fontsize(10)
        for h in run_legend_handles(result, show_ranges):
            handles.setdefault(h.get_label(), h)
    fig.legend(handles=list(handles.values()), loc="outside lower center",
               ncol=min(3, len(handles)), fontsize=8, frameon=False)
    return fig


def save_figure(fig: Any, path: str | Path, dpi: int = DPI,
                runs: Sequence[RunResult] = ()) -> Path:
    """Write ``fig`` atomically to ``path`` (format from the suffix) and close it.

    A PNG of ``runs`` carries their configurations and the figure's printed text
    (:mod:`cmommt.viz.provenance`), so a committed figure can be checked against today's.
    """
    import matplotlib.pyplot as plt

    from cmommt.errors import UsageError
    from cmommt.validation import check_int
    from cmommt.viz.view import MAX_DPI, MIN_DPI

    try:
        check_int("dpi", dpi, MIN_DPI, MAX_DPI)
    except UsageError:
        plt.close(fig)
        raise
    suffix = Path(path).suffix or ".png"
    metadata = None
    if runs and suffix.lower() == ".png":
        from cmommt.viz.provenance import figure_texts, png_text

        fig.canvas.draw()
        metadata = png_text((r.config for r in runs), figure_texts(fig))
    try:
        return atomic_write(path, lambda tmp: fig.savefig(tmp, format=suffix[1:], dpi=dpi,
                                                          bbox_inches="tight",
                                                          metadata=metadata),
                            suffix=suffix)
    finally:
        plt.close(fig)


def save_run_plot(result: RunResult | Sequence[RunResult], path: str | Path, *,
                  dpi: int = DPI, **kwargs: Any) -> Path:
    """Plot a run (or several side by side, :func:`plot_runs`) and write it to ``path``.

    The format comes from the suffix; the file is written atomically.  ``kwargs`` go to
    :func:`plot_run` (one run) or :func:`plot_runs` (several).
    """
    import matplotlib

    matplotlib.use("Agg", force=False)

    if isinstance(result, RunResult):
        runs: Sequence[RunResult] = (result,)
        fig = plot_run(result, **kwargs).figure
    else:
        runs = tuple(result)
        fig = plot_runs(runs, **kwargs)
    return save_figure(fig, path, dpi, runs=runs)


__all__ = ["DPI", "default_title", "plot_run", "plot_runs", "range_handles", "robot_colors",
           "run_legend_handles", "save_figure", "save_run_plot", "style_axes"]
