"""Static figures of runs, drawn as the seed's Fig. 4.

Robots: solid trajectories, diamond markers at the end surrounded by their observation
(R1), sensing (R2) and communication (R3) circles.  Targets: dashed trajectories with
circular markers at the end, filled when observed at the last step.  The work-area
boundary is drawn where it falls inside the view.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cmommt.fileio import atomic_write
from cmommt.sim.result import RunResult


def _colors(n: int) -> list[Any]:
    import matplotlib.pyplot as plt

    cmap = plt.get_cmap("tab10")
    return [cmap(i % 10) for i in range(n)]


def plot_run(result: RunResult, ax: Any = None, *, full_area: bool = False,
             title: str | None = None, show_ranges: bool = True) -> Any:
    """Draw a run as the seed's Fig. 4 and return the axes.

    Parameters
    ----------
    result : RunResult
        The run, e.g. from :func:`~cmommt.sim.simulator.simulate` or
        :meth:`RunResult.load <cmommt.sim.result.RunResult.load>`.
    ax : matplotlib Axes, optional
        Where to draw; a new square figure by default.
    full_area : bool
        Show the whole work area; by default the view is fitted to the trajectories
        (with room for the range circles), which is what makes runs in large areas legible.
    title : str, optional
        Replaces the default title (controller, team, work radius, A-metric).
    show_ranges : bool
        Draw the R1/R2/R3 circles around the robots' final positions.
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 6.4), dpi=150)
    cfg = result.config
    R1 = float(cfg.get("observation_range", 2600.0))
    R2 = float(cfg.get("sensing_range", 3000.0))
    R3 = float(cfg.get("communication_range", 5000.0))
    Rw = float(cfg.get("work_radius", np.nan))
    robots, targets = result.robots, result.targets
    for j in range(targets.shape[1]):
        ax.plot(targets[:, j, 0], targets[:, j, 1], "--", color="0.45", lw=0.7, zorder=2)
    last_obs = result.observed[-1]
    ax.scatter(targets[-1, :, 0], targets[-1, :, 1], s=14, zorder=4,
               facecolors=np.where(last_obs, "0.15", "white").tolist(), edgecolors="0.15",
               linewidths=0.8, label="targets (filled: observed)")
    for i, col in enumerate(_colors(robots.shape[1])):
        ax.plot(robots[:, i, 0], robots[:, i, 1], "-", color=col, lw=1.4, zorder=3)
        x, y = robots[-1, i, 0], robots[-1, i, 1]
        ax.plot([x], [y], "D", color=col, ms=6, mec="k", mew=0.6, zorder=5,
                label="robots" if i == 0 else None)
        if show_ranges:
            for r, ls in ((R1, "-"), (R2, "--"), (R3, ":")):
                ax.add_patch(Circle((x, y), r, fill=False, ls=ls, lw=0.7, color=col, zorder=1))
    if np.isfinite(Rw):
        ax.add_patch(Circle((0.0, 0.0), Rw, fill=False, lw=1.2, color="k", zorder=1))
    if full_area and np.isfinite(Rw):
        lim = 1.05 * Rw
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
    else:
        pts = np.concatenate([robots[..., :2].reshape(-1, 2), targets[..., :2].reshape(-1, 2)])
        pad = R3 if show_ranges else 0.05 * np.ptp(pts)
        lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
        if np.isfinite(Rw):
            lo, hi = np.maximum(lo, -1.05 * Rw), np.minimum(hi, 1.05 * Rw)
        c, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
        ax.set_xlim(c[0] - half, c[0] + half)
        ax.set_ylim(c[1] - half, c[1] + half)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    n_r, n_t = robots.shape[1], targets.shape[1]
    ax.set_title(title if title is not None else
                 f"{cfg.get('controller', '?')}: {n_r} robots, {n_t} targets, "
                 f"R_work = {Rw:g}, A = {result.a_metric:.3f}", fontsize=9)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.85)
    return ax


def save_run_plot(result: RunResult, path: str | Path, **kwargs: Any) -> None:
    """Plot a run and write it atomically to ``path`` (format from the suffix)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    ax = plot_run(result, **kwargs)
    fig = ax.figure
    fig.tight_layout()
    suffix = Path(path).suffix or ".png"
    try:
        atomic_write(path, lambda tmp: fig.savefig(tmp, format=suffix[1:]), suffix=suffix)
    finally:
        plt.close(fig)
