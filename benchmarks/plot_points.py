"""Redraw an experiment's plots from its CSV, without the store.

Usage: ``python -m benchmarks.plot_points CSV OUTDIR [--dpi D] [--bound BOUND.csv]``.  ``CSV`` is a
``*_points.csv`` of a sweep (``cmommt experiment`` or ``cmommt results DB --csv``): the
plots of :func:`cmommt.experiments.report.plot_sweep` (``NAME.png``, one panel per
controller, and ``NAME_by_team.png``, one panel per team) are written to ``OUTDIR``; or a
``fig2_solves.csv``: ``fig2.png`` of :func:`~cmommt.experiments.report.plot_solve_stats`.
The same code draws them as ``cmommt experiment`` does, so the figures match.
``--bound`` takes the static bound per point from a CSV of
``benchmarks/bound_points.py`` (columns n_robots, n_targets, work_radius, bound_mean,
bound_n) for points CSVs written before the store kept bounds; the plots then draw it
dashed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main() -> int:
    p = argparse.ArgumentParser(description="Redraw an experiment's plots from its CSV.")
    p.add_argument("csv", type=Path, help="NAME_points.csv or fig2_solves.csv")
    p.add_argument("outdir", type=Path, help="folder for the PNG files (must exist)")
    p.add_argument("--dpi", type=int, default=120, help="resolution [dots per inch] (120)")
    p.add_argument("--bound", type=Path, metavar="BOUND.csv",
                   help="static bound per point (benchmarks/bound_points.py)")
    args = p.parse_args()
    if not args.outdir.is_dir():
        p.error(f"outdir: {args.outdir} is not a folder")
    if not 10 <= args.dpi <= 1200:
        p.error(f"dpi: must be in [10, 1200], got {args.dpi}")

    import matplotlib

    matplotlib.use("Agg")
    from cmommt.experiments import report

    try:
        stats = report.read_csv(args.csv)
    except OSError as exc:
        p.error(f"csv: cannot read {args.csv}: {exc.strerror}")
    if not stats:
        p.error(f"csv: {args.csv} has no rows")
    if args.bound is not None:
        try:
            bounds = {(int(b["n_robots"]), int(b["n_targets"]), float(b["work_radius"])): b
                      for b in report.read_csv(args.bound)}
        except OSError as exc:
            p.error(f"bound: cannot read {args.bound}: {exc.strerror}")
        for s in stats:
            b = bounds.get((int(s["n_robots"]), int(s["n_targets"]), float(s["work_radius"])))
            if b is not None:
                s["bound_mean"] = float(b["bound_mean"])
                s["bound_n"] = int(b.get("bound_n") or b["n"])
    with matplotlib.rc_context({"savefig.dpi": args.dpi}):
        if "backend" in stats[0]:
            paths = [report.plot_solve_stats(stats, args.outdir / "fig2.png")]
        elif "a_mean" in stats[0]:
            paths = report.plot_sweep(stats, args.outdir, str(stats[0]["experiment"]))
        else:
            p.error(f"csv: {args.csv} is neither a points nor a solves CSV")
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
