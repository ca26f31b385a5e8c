"""Plot mean A-metric vs work radius from a points CSV, with the static bound if known.

Usage::

    python benchmarks/plot_points.py POINTS.csv OUT.png [--bound BOUND.csv]
    python benchmarks/plot_points.py POINTS.csv OUT.png --bound BOUND.csv --controller acmommt

POINTS.csv is written by ``cmommt results DB --csv POINTS.csv`` (or ``cmommt
experiment``); BOUND.csv by ``benchmarks/bound_points.py`` (columns n_robots, n_targets,
work_radius, bound_mean).  Without ``--controller``: one panel per team size, every
controller of the CSV, the bound dashed in black.  With ``--controller``: one panel, a
curve per team size for that controller and each team's bound dashed in its colour (the
layout of the seed's Fig. 3).  Bands are +/- one standard error; the legend gives the
number of runs per point, since reduced MPC sweeps have far fewer than the baseline.
Bound columns of POINTS.csv itself (``bound_mean``, written when the store has bounds)
are used when no BOUND.csv is given.
"""

import argparse
import csv
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

BOUND_LABEL = "static bound (robots placed anew each step)"


def _bounds(rows: list[dict[str, str]], path: str | None) -> dict[tuple[int, int], list]:
    """``{(n_R, n_T): [(R_work, bound), ...]}`` from BOUND.csv or the points' own columns."""
    if path:
        with open(path, newline="") as fh:
            source = list(csv.DictReader(fh))
    else:
        source = rows
    out: dict[tuple[int, int], dict[float, float]] = defaultdict(dict)
    for r in source:
        value = r.get("bound_mean", "")
        if value not in ("", "nan"):
            out[(int(r["n_robots"]), int(r["n_targets"]))][float(r["work_radius"])] = float(value)
    return {team: sorted(v.items()) for team, v in out.items()}


def _series(rows, team, controller=None):
    series = defaultdict(list)
    for r in rows:
        if (int(r["n_robots"]), int(r["n_targets"])) == team and \
                (controller is None or r["controller"] == controller):
            series[r["controller"]].append((float(r["work_radius"]), float(r["a_mean"]),
                                            float(r["a_se"] or "nan"), int(r["n"])))
    return series


def _draw(ax, pts, label):
    pts.sort()
    x = [p[0] for p in pts]
    y = [p[1] for p in pts]
    se = [p[2] if p[2] == p[2] else 0.0 for p in pts]
    runs = f"{min(p[3] for p in pts)}-{max(p[3] for p in pts)}"
    (line,) = ax.plot(x, y, "o-", ms=3, label=f"{label} ({runs} runs)")
    ax.fill_between(x, [a - s for a, s in zip(y, se)], [a + s for a, s in zip(y, se)],
                    alpha=0.2, color=line.get_color())
    return line.get_color()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("points")
    ap.add_argument("out")
    ap.add_argument("--bound", help="bounds CSV of benchmarks/bound_points.py")
    ap.add_argument("--controller", help="one panel for this controller, a curve per team")
    args = ap.parse_args()

    with open(args.points, newline="") as fh:
        rows = list(csv.DictReader(fh))
    bounds = _bounds(rows, args.bound)
    teams = sorted({(int(r["n_robots"]), int(r["n_targets"])) for r in rows})
    if args.controller:
        fig, ax = plt.subplots(figsize=(4.6, 4.0))
        for team in teams:
            for pts in _series(rows, team, args.controller).values():
                colour = _draw(ax, pts, f"$n_R$={team[0]}, $n_T$={team[1]}")
                if team in bounds:
                    ax.plot(*zip(*bounds[team]), ls="--", lw=1, color=colour)
        if bounds:
            ax.plot([], [], ls="--", lw=1, color="grey", label=f"{BOUND_LABEL}, per team")
        ax.set_title(args.controller)
        ax.set_xlabel("work radius $R_{work}$")
        ax.set_ylabel("mean A-metric (± s.e.)")
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    else:
        fig, axes = plt.subplots(1, len(teams), figsize=(3.2 * len(teams), 3.2), sharey=True,
                                 squeeze=False)
        for ax, team in zip(axes[0], teams):
            for name, pts in sorted(_series(rows, team).items()):
                _draw(ax, pts, name)
            if team in bounds:
                ax.plot(*zip(*bounds[team]), ls="--", lw=1, color="black", label=BOUND_LABEL)
            ax.set_title(f"$n_R$={team[0]}, $n_T$={team[1]}", fontsize=9)
            ax.set_xlabel("$R_{work}$")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=6)
        axes[0][0].set_ylabel("mean A-metric (± s.e.)")
        axes[0][0].set_ylim(0, 1.02)
    fig.tight_layout()
    fig.savefig(args.out, dpi=130)


if __name__ == "__main__":
    main()
