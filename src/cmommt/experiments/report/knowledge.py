"""The knowledge frontier's report: A and the share of the gap per controller against
each axis of what robots sense and hear (:data:`~cmommt.experiments.definitions.
KNOWLEDGE_AXES`), the seed's world marked on every axis.

Everything is computed from the point statistics
(:func:`~cmommt.experiments.report.point_stats`), so the same functions make the report
of ``cmommt experiment knowledge`` and any check of it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cmommt.experiments.definitions import KNOWLEDGE_AXES, Point
from cmommt.experiments.report.cells import _fmt, _pct
from cmommt.experiments.report.plots import (CURVE_MARKERS, _pyplot, controller_colours,
                                             save_figure, sweep_figure_text)
from cmommt.experiments.report.stats import BASELINE

#: Lowest share of the gap drawn [%]; lower ones sit at the edge.
GAP_FLOOR = -60.0


def _key(overrides: Mapping[str, Any] | str) -> str:
    """The canonical JSON of a point's overrides (what the store keys it by)."""
    if isinstance(overrides, str):
        overrides = json.loads(overrides or "{}")
    return Point(1, 1, 1.0, overrides).overrides_json


def axis_table(stats: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One row per (team, axis, value, controller) that the store has: the point's
    ``a_mean``/``a_se``, ``gap_closed``/``gap_closed_se`` and runs ``n``, in the order of
    :data:`KNOWLEDGE_AXES` (an axis's first value is the seed's world)."""
    by = {(int(s["n_robots"]), int(s["n_targets"]), _key(s.get("overrides", "{}")),
           s["controller"]): s for s in stats}
    teams = sorted({(int(s["n_robots"]), int(s["n_targets"])) for s in stats})
    controllers = sorted({s["controller"] for s in stats})
    out = []
    for n_r, n_t in teams:
        for axis, values in KNOWLEDGE_AXES.items():
            for k, (label, overrides) in enumerate(values):
                for c in controllers:
                    s = by.get((n_r, n_t, _key(overrides), c))
                    if s is None:
                        continue
                    out.append({"n_robots": n_r, "n_targets": n_t, "axis": axis,
                                "value": label, "seed_world": k == 0, "controller": c,
                                "n": s["n"], "a_mean": s["a_mean"], "a_se": s["a_se"],
                                "bound_mean": s.get("bound_mean", math.nan),
                                "gap_closed": s.get("gap_closed", math.nan),
                                "gap_closed_se": s.get("gap_closed_se", math.nan)})
    return out


def axis_table_rows(rows: Sequence[Mapping[str, Any]], n_robots: int
                    ) -> tuple[list[str], list[list[str]]]:
    """The table of one team: axis value by controller (at most 80 columns)."""
    head = ["axis: value", "controller", "runs", "mean A ± s.e.", "gap closed"]
    body = []
    for r in rows:
        if r["n_robots"] != n_robots:
            continue
        gap = _pct(r["gap_closed"], ".0f") + (
            "" if not math.isfinite(r["gap_closed_se"])
            else f" ± {100 * r['gap_closed_se']:.0f}")
        name = f"{r['axis'].split(' [')[0]}: {r['value']}" + (" *" if r["seed_world"] else "")
        body.append([name[:34], r["controller"], str(r["n"]),
                     f"{_fmt(r['a_mean'])} ± {_fmt(r['a_se'])}",
                     gap if r["controller"] != BASELINE else "—"])
    return head, body



def plot_knowledge(rows: Sequence[Mapping[str, Any]], out: Path, definition_json: str
                   ) -> list[Path]:
    """``knowledge_NRxNT.png`` per team: one panel per axis, the share of the gap closed
    (top of each panel pair) and A against the axis's values."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    plt = _pyplot()
    controllers = sorted({r["controller"] for r in rows})
    colour = controller_colours(controllers)
    marker = {c: CURVE_MARKERS[k % len(CURVE_MARKERS)] for k, c in enumerate(controllers)}
    paths = []
    for n_r, n_t in sorted({(r["n_robots"], r["n_targets"]) for r in rows}):
        axes_names = [a for a in KNOWLEDGE_AXES
                      if any(r["axis"] == a and r["n_robots"] == n_r for r in rows)]
        ncol = 3
        nrow = 2 * math.ceil(len(axes_names) / ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(12, 2.3 * nrow), squeeze=False)
        for k, axis in enumerate(axes_names):
            gap_ax, a_ax = axes[2 * (k // ncol)][k % ncol], axes[2 * (k // ncol) + 1][k % ncol]
            labels = [lab for lab, _ in KNOWLEDGE_AXES[axis]]
            x = np.arange(len(labels), dtype=float)
            for ax in (gap_ax, a_ax):
                ax.axvspan(-0.4, 0.4, color="0.88", lw=0)
                ax.grid(alpha=0.3)
                ax.set_xlim(-0.5, len(labels) - 0.5)
                ax.set_xticks(x)
            gap_ax.set_xticklabels([])
            a_ax.set_xticklabels(labels, fontsize=7, rotation=20, ha="right")
            for j, c in enumerate(controllers):
                mine = {r["value"]: r for r in rows if r["axis"] == axis
                        and r["n_robots"] == n_r and r["controller"] == c}
                if not mine:
                    continue
                dx = 0.06 * (j - (len(controllers) - 1) / 2)
                xs = np.array([i for i, lab in enumerate(labels) if lab in mine], dtype=float)
                sel = [mine[lab] for lab in labels if lab in mine]
                a = np.array([r["a_mean"] for r in sel], dtype=float)
                ase = np.nan_to_num(np.array([r["a_se"] for r in sel], dtype=float))
                a_ax.errorbar(xs + dx, a, yerr=ase, color=colour[c], marker=marker[c],
                              ms=4, lw=1, capsize=2)
                if c == BASELINE:
                    continue
                g = 100 * np.array([r["gap_closed"] for r in sel], dtype=float)
                gse = 100 * np.nan_to_num(np.array([r["gap_closed_se"] for r in sel],
                                                   dtype=float))
                low = g < GAP_FLOOR
                gap_ax.errorbar(xs + dx, np.where(low, GAP_FLOOR, g),
                                yerr=np.where(low, 0, gse), color=colour[c],
                                marker=marker[c], ms=4, lw=1, capsize=2)
                gap_ax.plot(xs[low] + dx, np.full(low.sum(), GAP_FLOOR), ls="",
                            marker="v", ms=7, color=colour[c])
            gap_ax.axhline(0, color="0.5", lw=0.8)
            gap_ax.axhline(100, color="black", lw=0.8, ls="--")
            gap_ax.set_ylim(GAP_FLOOR - 8, 105)
            gap_ax.set_title(axis, fontsize=9)
            if k % ncol == 0:
                gap_ax.set_ylabel(f"gap closed [% of\n{BASELINE} -> bound]", fontsize=8)
                a_ax.set_ylabel("mean A-metric\n[fraction observed]", fontsize=8)
        for k in range(len(axes_names), (nrow // 2) * ncol):
            axes[2 * (k // ncol)][k % ncol].axis("off")
            axes[2 * (k // ncol) + 1][k % ncol].axis("off")
        handles: list[Any] = [Line2D([], [], color=colour[c], marker=marker[c], ms=4, lw=1)
                              for c in controllers]
        labels = [f"{c}: mean over the paired seeds, bar ± 1 s.e." for c in controllers]
        handles += [Patch(color="0.88"), Line2D([], [], color="black", ls="--", lw=0.8),
                    Line2D([], [], color="0.3", ls="", marker="v", ms=7)]
        labels += ["the seed's world (every axis's first value)",
                   f"gap panels: 100 % = at the static bound, 0 = level with {BASELINE}",
                   f"share below {GAP_FLOOR:.0f} %, drawn at the edge (value: report table)"]
        fig.suptitle(f"{n_r} robots, {n_t} targets, R_work = 20000 [units]: what each "
                     "setting of sensing and communication is worth", fontsize=10)
        fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0),
                   fontsize=8, ncol=2, frameon=False)
        fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.985))
        meta = sweep_figure_text(fig, "knowledge", definition_json, "team", [f"{n_r}x{n_t}"])
        paths.append(save_figure(fig, out / f"knowledge_{n_r}x{n_t}.png", metadata=meta))
        plt.close(fig)
    return paths


__all__ = ["GAP_FLOOR", "axis_table", "axis_table_rows", "plot_knowledge"]
