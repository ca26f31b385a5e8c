"""The scale study's report: A, the share of the gap and the cost per robot-step against
the team size, at the seed's density and in the fixed area, and the exact-proven gap of
the bound.

Everything is computed from store rows (``runs`` and ``bounds``), so the same functions
make the report of ``cmommt experiment scale`` and any check of it.  The cost of a run is
its worker's CPU time (``cpu_time``, process time, so that other jobs on the machine
count less than in the wall time) divided by ``n_R T`` robot-steps; rows without it
(none in the scale store) are left out.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cmommt.experiments.definitions import scale_area
from cmommt.experiments.report.cells import _fmt, _pct
from cmommt.experiments.report.plots import (CURVE_MARKERS, _pyplot, controller_colours,
                                             save_figure, sweep_figure_text)
from cmommt.experiments.report.stats import BASELINE, _point_of

#: The series of the study, in the order of its panels, and how a panel names them.
AREAS = ("density", "fixed")
AREA_TITLES = {"density": "seed's density: $R_{work} = 20000\\sqrt{n_T/8}$",
               "fixed": "fixed area: $R_{work}$ = 20000"}
#: Lowest share of the gap drawn [%]; lower ones (a random walk's) sit at the edge.
GAP_FLOOR = -100.0
AREA_TEXT = {"density": "At the seed's density: R_work = 20000 sqrt(n_T / 8)",
             "fixed": "In a fixed area: R_work = 20000"}


def cost_per_robot_step(rows: Sequence[Mapping[str, Any]]) -> dict[tuple[Any, ...],
                                                                      dict[str, float]]:
    """``{point key: {"median", "p90", "n"}}``: CPU milliseconds per robot-step of the
    point's runs (:data:`~cmommt.experiments.report.stats.POINT_KEY`)."""
    per: dict[tuple[Any, ...], list[float]] = defaultdict(list)
    for r in rows:
        if r.get("cpu_time") is not None:
            per[_point_of(r)].append(1e3 * float(r["cpu_time"])
                                     / (int(r["n_robots"]) * int(r["steps"])))
    return {k: {"median": float(np.median(v)), "p90": float(np.percentile(v, 90)),
                "n": len(v)} for k, v in per.items()}


def scale_stats(stats: Sequence[Mapping[str, Any]], rows: Sequence[Mapping[str, Any]]
                ) -> list[dict[str, Any]]:
    """:func:`~cmommt.experiments.report.point_stats` rows with the cost per robot-step
    (``cost_ms``, ``cost_p90_ms``) and the study's series (``areas``)."""
    cost = cost_per_robot_step(rows)
    out = []
    for s in stats:
        c = cost.get(_point_of(s), {})
        out.append({**s, "cost_ms": c.get("median", math.nan),
                    "cost_p90_ms": c.get("p90", math.nan), "areas": scale_area(s)})
    return out


def bound_gaps(rows: Sequence[Mapping[str, Any]],
               bound_rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per point (n_R, n_T, R_work): the mean exact and proven bound over the point's
    seeds, the seeds with each, and the largest per-seed ``proven - exact``."""
    from cmommt.experiments.bounds import bounds_by_method, run_key

    by = bounds_by_method(bound_rows)
    seeds: dict[tuple[Any, ...], dict[int, tuple[Any, ...]]] = defaultdict(dict)
    for r in rows:
        point = (int(r["n_robots"]), int(r["n_targets"]), float(r["work_radius"]))
        seeds[point].setdefault(int(r["seed"]), run_key(r))
    out = []
    for point in sorted(seeds):
        keys = list(seeds[point].values())
        exact = [by[(k, "exact")] for k in keys if (k, "exact") in by]
        proven = [by[(k, "proven")] for k in keys if (k, "proven") in by]
        both = [by[(k, "proven")] - by[(k, "exact")] for k in keys
                if (k, "exact") in by and (k, "proven") in by]
        n_r, n_t, radius = point
        out.append({"n_robots": n_r, "n_targets": n_t, "work_radius": radius,
                    "areas": scale_area({"n_targets": n_t, "work_radius": radius}),
                    "seeds": len(keys), "exact_n": len(exact),
                    "exact_mean": float(np.mean(exact)) if exact else math.nan,
                    "proven_n": len(proven),
                    "proven_mean": float(np.mean(proven)) if proven else math.nan,
                    "gap_n": len(both), "gap_max": float(max(both)) if both else math.nan,
                    "gap_mean": float(np.mean(both)) if both else math.nan})
    return out


def _area_text(areas: Sequence[str]) -> str:
    return "both" if len(areas) == 2 else areas[0] if areas else "other"


def scale_table_rows(stats: Sequence[Mapping[str, Any]], area: str
                     ) -> tuple[list[str], list[list[str]]]:
    """The table of one series: controller by team (at most 80 columns)."""
    head = ["controller", "n_R", "runs", "mean A ± s.e.", "gap closed", "ms/step"]
    mine = sorted((s for s in stats if area in s["areas"]),
                  key=lambda s: (s["controller"], s["n_robots"]))
    body = [[s["controller"], str(s["n_robots"]), str(s["n"]),
             f"{_fmt(s['a_mean'])} ± {_fmt(s['a_se'])}",
             _pct(s.get("gap_closed"), ".0f")
             + ("" if not math.isfinite(s.get("gap_closed_se", math.nan))
                else f" ± {100 * s['gap_closed_se']:.0f}"),
             _fmt(s["cost_ms"], ".3f" if s["cost_ms"] < 10 else ".1f")] for s in mine]
    return head, body


def bound_table_rows(gaps: Sequence[Mapping[str, Any]]) -> tuple[list[str], list[list[str]]]:
    """The bound per point: exact and proven means, and their per-seed gap."""
    head = ["n_R", "n_T", "R_work", "area", "seeds", "exact", "proven", "max gap"]
    body = [[str(g["n_robots"]), str(g["n_targets"]), f"{g['work_radius']:.0f}",
             _area_text(g["areas"]), str(g["seeds"]),
             _fmt(g["exact_mean"]) + ("" if g["exact_n"] in (0, g["seeds"])
                                      else f" ({g['exact_n']})"),
             _fmt(g["proven_mean"]) + ("" if g["proven_n"] in (0, g["seeds"])
                                       else f" ({g['proven_n']})"),
             _fmt(g["gap_max"])] for g in gaps]
    return head, body



def _bound_series(gaps: Sequence[Mapping[str, Any]], area: str
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n_R, the mean bound the runs are held to (exact over the seeds where it is
    stored, else proven) and whether it is the exact one, of one series."""
    mine = sorted((g for g in gaps if area in g["areas"] and g["exact_n"] + g["proven_n"]),
                  key=lambda g: g["n_robots"])
    n = np.array([g["n_robots"] for g in mine], dtype=float)
    exact = np.array([g["exact_n"] > 0 for g in mine], dtype=bool)
    value = np.array([g["exact_mean"] if e else g["proven_mean"]
                      for g, e in zip(mine, exact)], dtype=float)
    return n, value, exact


def _log2_axis(ax: Any, sizes: Sequence[int]) -> None:
    from matplotlib.ticker import FixedLocator, NullLocator

    ax.set_xscale("log")
    ax.xaxis.set_major_locator(FixedLocator(sorted(sizes)))
    ax.xaxis.set_minor_locator(NullLocator())
    ax.set_xticklabels([str(n) for n in sorted(sizes)], rotation=45, fontsize=8)


def plot_scale(stats: Sequence[Mapping[str, Any]], gaps: Sequence[Mapping[str, Any]],
               out: Path, definition_json: str) -> list[Path]:
    """``scale_a.png`` (A and the share of the gap closed vs n_R, one column per series)
    and ``scale_cost.png`` (CPU ms per robot-step vs n_R, log-log)."""
    from matplotlib.lines import Line2D

    plt = _pyplot()
    controllers = sorted({s["controller"] for s in stats})
    colour = controller_colours(controllers)
    marker = {c: CURVE_MARKERS[k % len(CURVE_MARKERS)] for k, c in enumerate(controllers)}
    sizes = sorted({int(s["n_robots"]) for s in stats})
    points = sorted({f"{s['n_robots']}x{s['n_targets']}@{s['work_radius']:g}"
                     for s in stats})
    paths = []

    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True, squeeze=False)
    for col, area in enumerate(AREAS):
        top, bottom = axes[0][col], axes[1][col]
        for c in controllers:
            mine = sorted((s for s in stats if s["controller"] == c and area in s["areas"]),
                          key=lambda s: s["n_robots"])
            if not mine:
                continue
            n = np.array([s["n_robots"] for s in mine], dtype=float)
            a = np.array([s["a_mean"] for s in mine])
            se = np.nan_to_num(np.array([s["a_se"] for s in mine], dtype=float))
            top.errorbar(n, a, yerr=se, color=colour[c], marker=marker[c], ms=4, lw=1.2,
                         capsize=2, label=c)
            if c != BASELINE:
                g = 100 * np.array([s.get("gap_closed", math.nan) for s in mine],
                                   dtype=float)
                gse = 100 * np.nan_to_num(np.array([s.get("gap_closed_se", math.nan)
                                                    for s in mine], dtype=float))
                low = g < GAP_FLOOR
                bottom.errorbar(n, np.where(low, GAP_FLOOR, g), yerr=np.where(low, 0, gse),
                                color=colour[c], marker=marker[c], ms=4, lw=1.2, capsize=2)
                bottom.plot(n[low], np.full(low.sum(), GAP_FLOOR), ls="", marker="v",
                            ms=7, color=colour[c])
        bn, bv, be = _bound_series(gaps, area)
        if bn.size:
            top.plot(bn, bv, ls="--", lw=1, color="black")
            top.plot(bn[be], bv[be], ls="", marker="*", ms=7, color="black")
            top.plot(bn[~be], bv[~be], ls="", marker="*", ms=7, mfc="none", color="black")
        bottom.axhline(0, color="0.5", lw=0.8)
        bottom.set_ylim(GAP_FLOOR - 8, 110)
        bottom.axhline(100, color="black", lw=0.8, ls="--")
        top.set_title(AREA_TITLES[area], fontsize=9)
        top.set_ylim(0, 1.02)
        for ax in (top, bottom):
            _log2_axis(ax, sizes)
            ax.grid(alpha=0.3)
        bottom.set_xlabel("robots $n_R$ (targets $n_T = 4 n_R$), log scale")
    axes[0][0].set_ylabel("mean A-metric [fraction observed]")
    axes[1][0].set_ylabel(f"gap closed [% of {BASELINE} -> bound]")
    handles = [Line2D([], [], color=colour[c], marker=marker[c], ms=4, lw=1.2)
               for c in controllers]
    labels = [f"{c}: mean over the seeds, bar ± 1 s.e." for c in controllers]
    handles += [Line2D([], [], color="black", ls="--", marker="*", ms=7),
                Line2D([], [], color="black", ls="", marker="*", ms=7, mfc="none"),
                Line2D([], [], color="black", ls="--", lw=0.8)]
    labels += ["static bound, exact (filled star; dashed)",
               "proven upper bound where the exact one is not computed (hollow star)",
               "bottom: 100 % = at the bound, 0 = no better than " + BASELINE]
    handles.append(Line2D([], [], color="0.3", ls="", marker="v", ms=7))
    labels.append(f"share below {GAP_FLOOR:.0f} %, drawn at the edge (its value: report "
                  "table)")
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0),
               fontsize=8, ncol=2, frameon=False)
    fig.tight_layout()
    meta = sweep_figure_text(fig, "scale", definition_json, "point", points)
    paths.append(save_figure(fig, out / "scale_a.png", metadata=meta))
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.9), sharey=True, squeeze=False)
    for col, area in enumerate(AREAS):
        ax = axes[0][col]
        for c in controllers:
            mine = sorted((s for s in stats if s["controller"] == c and area in s["areas"]
                           and math.isfinite(s["cost_ms"])), key=lambda s: s["n_robots"])
            if not mine:
                continue
            n = np.array([s["n_robots"] for s in mine], dtype=float)
            med = np.array([s["cost_ms"] for s in mine])
            p90 = np.array([s["cost_p90_ms"] for s in mine])
            ax.errorbar(n, med, yerr=[np.zeros_like(med), p90 - med], color=colour[c],
                        marker=marker[c], ms=4, lw=1.2, capsize=2)
        ax.set_yscale("log")
        _log2_axis(ax, sizes)
        ax.grid(alpha=0.3, which="both")
        ax.set_title(AREA_TITLES[area], fontsize=9)
        ax.set_xlabel("robots $n_R$ (targets $n_T = 4 n_R$), log scale")
    axes[0][0].set_ylabel("CPU time of a run per robot-step [ms]\n"
                          "(controller + simulator), log scale")
    handles = [Line2D([], [], color=colour[c], marker=marker[c], ms=4, lw=1.2)
               for c in controllers]
    labels = [f"{c}: median over the runs, bar up to the 90th percentile"
              for c in controllers]
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0),
               fontsize=8, ncol=2, frameon=False)
    fig.tight_layout()
    meta = sweep_figure_text(fig, "scale", definition_json, "point", points)
    paths.append(save_figure(fig, out / "scale_cost.png", metadata=meta))
    plt.close(fig)
    return paths


__all__ = ["AREAS", "AREA_TEXT", "AREA_TITLES", "bound_gaps", "bound_table_rows", "cost_per_robot_step", "plot_scale",
           "scale_stats", "scale_table_rows"]
