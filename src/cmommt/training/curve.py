"""The learning curve of a training run, drawn from its ``curve.csv``."""

from __future__ import annotations

from pathlib import Path

from cmommt.fileio import atomic_write
from cmommt.training.trainer import read_curve


def plot_curve(csv_path: str | Path, png_path: str | Path, reference: float | None = None,
               reference_label: str = "A-CMOMMT on the selection episodes") -> Path:
    """Draw fitness against environment steps; returns the written path.

    Parameters
    ----------
    csv_path : path
        A ``curve.csv`` of :func:`cmommt.training.trainer.train`.
    png_path : path
        The figure to write (any matplotlib format, by suffix).
    reference : float, optional
        A horizontal line, e.g. A-CMOMMT's mean A-metric on the selection episodes.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_curve(csv_path)
    steps = [float(r["env_steps"] or 0.0) / 1e6 for r in rows]
    fig, ax = plt.subplots(figsize=(7.0, 4.2), dpi=120)
    ax.plot(steps, [float(r["mean_fitness"] or 0.0) for r in rows], lw=1.0, color="0.6",
            label="population mean (training episodes)")
    ax.plot(steps, [float(r["best_fitness"] or 0.0) for r in rows], lw=1.0, color="tab:blue",
            label="generation best (training episodes)")
    sel = [(s, r["selection_fitness"]) for s, r in zip(steps, rows)
           if r["selection_fitness"] is not None]
    if sel:
        ax.plot(*zip(*sel), "o-", ms=3.5, color="tab:red",
                label="selected policy (held-out selection episodes)")
    if reference is not None:
        ax.axhline(reference, ls="--", color="k", lw=1.0, label=reference_label)
    ax.set_xlabel("environment steps [millions]")
    ax.set_ylabel("mean A-metric [fraction of targets observed]")
    ax.set_title("CMA-ES training of the learned policy")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    try:
        return atomic_write(png_path, lambda tmp: fig.savefig(tmp, format=Path(png_path)
                                                               .suffix.lstrip(".") or "png"),
                            suffix=Path(png_path).suffix, field="plot")
    finally:
        plt.close(fig)
