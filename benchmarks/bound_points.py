"""The static A-metric bound of every scenario of an experiment's grid, without any run.

The bound depends only on the scenario (docs/bound.md), so the bound curves of a sweep
can be computed for stores that are not at hand (docs/results/fig3 keeps only its CSVs).
Run ``i`` of every point uses the seed ``run_seed(base, i)``, as ``cmommt experiment``.

Usage::

    python -m benchmarks.bound_points fig3 --runs 250 --out docs/results/fig3/fig3_bound.csv \\
        [--per-seed docs/results/fig3/fig3_bound_seeds.csv] [--workers 2]

Writes one CSV line per point (n_robots, n_targets, work_radius, steps, n, bound_mean,
bound_se) and, with ``--per-seed``, one per scenario (run_index, seed, a_bound).

With ``--paired PAIRED.csv`` (a ``*_paired.csv`` of docs/results, whose stores are not
kept) it also prints, per row, the share of the A-CMOMMT -> bound gap closed,
``diff_mean / (mean bound - baseline_mean)`` over the row's ``n`` paired seeds, taken to
be runs 0..n-1 (the reduced sweeps ran run index first and were stopped);
``--check-baseline`` reruns A-CMOMMT on those seeds and requires its mean to equal
``baseline_mean``, which confirms both the seeds and that A-CMOMMT reproduces.  No
standard error: the per-seed values of those runs are not stored.
"""

from __future__ import annotations

import argparse
import csv
import math
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from cmommt.analysis.bound import scenario_bound
from cmommt.config import Scenario
from cmommt.experiments.api import teams_for
from cmommt.experiments.definitions import get_experiment
from cmommt.experiments.seeding import run_seed


def one(task: tuple[int, int, float, int, int, int]) -> tuple[int, int, float, int, int, float]:
    n_r, n_t, radius, steps, index, seed = task
    sc = Scenario(n_robots=n_r, n_targets=n_t, work_radius=radius, steps=steps, seed=seed)
    return n_r, n_t, radius, index, seed, scenario_bound(sc).a_bound


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("experiment")
    ap.add_argument("--runs", type=int, help="runs per point (default: the experiment's)")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0, help="base seed")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--per-seed", type=Path)
    ap.add_argument("--paired", type=Path, help="a *_paired.csv: print the gap shares")
    ap.add_argument("--check-baseline", action="store_true",
                    help="with --paired: rerun acmommt on the paired seeds and compare")
    args = ap.parse_args()

    info = get_experiment(args.experiment)
    runs = args.runs or info.runs
    tasks = [(n_r, n_t, float(r), args.steps, i, run_seed(args.seed, i))
             for n_r, n_t in teams_for(info, None) for r in info.radii for i in range(runs)]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        results = list(pool.map(one, tasks, chunksize=50))
    by_point: dict[tuple[int, int, float], list[float]] = {}
    for n_r, n_t, radius, _, _, b in results:
        by_point.setdefault((n_r, n_t, radius), []).append(b)
    with args.out.open("w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["n_robots", "n_targets", "work_radius", "steps", "n", "bound_mean",
                    "bound_se"])
        for (n_r, n_t, radius), bs in sorted(by_point.items()):
            se = statistics.stdev(bs) / math.sqrt(len(bs)) if len(bs) > 1 else float("nan")
            w.writerow([n_r, n_t, radius, args.steps, len(bs), statistics.fmean(bs), se])
    if args.per_seed:
        with args.per_seed.open("w", newline="") as fh:
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(["n_robots", "n_targets", "work_radius", "steps", "run_index", "seed",
                        "a_bound"])
            for n_r, n_t, radius, index, seed, b in sorted(results):
                w.writerow([n_r, n_t, radius, args.steps, index, seed, b])
    print(f"{len(tasks)} scenario(s) -> {args.out}", file=sys.stderr)
    if args.paired:
        seeds = {(n_r, n_t, radius, index): b for n_r, n_t, radius, index, _, b in results}
        print(paired_shares(args.paired, seeds, args.steps, args.seed, args.check_baseline))


def paired_shares(path: Path, bounds: dict[tuple[int, int, float, int], float], steps: int,
                  base: int, check: bool) -> str:
    """Markdown table of the gap shares of the rows of a ``*_paired.csv``."""
    from cmommt.controllers import make_controller
    from cmommt.sim.simulator import simulate

    lines = ["| controller | n_R/n_T | R_work | seeds | A | A-CMOMMT | bound | gap | "
             "gap closed |", "|---|---|---|---|---|---|---|---|---|"]
    for r in csv.DictReader(path.open()):
        n_r, n_t, radius, n = (int(r["n_robots"]), int(r["n_targets"]),
                               float(r["work_radius"]), int(r["n"]))
        b = statistics.fmean(bounds[(n_r, n_t, radius, i)] for i in range(n))
        base_mean = float(r["baseline_mean"])
        if check:
            a = statistics.fmean(simulate(Scenario(
                n_robots=n_r, n_targets=n_t, work_radius=radius, steps=steps,
                seed=run_seed(base, i)), make_controller("acmommt")).a_metric for i in range(n))
            if abs(a - base_mean) > 1e-12:
                raise SystemExit(f"{r['controller']} {n_r}/{n_t} R {radius:g}: acmommt on "
                                 f"runs 0..{n - 1} gives {a}, the CSV {base_mean}")
        gap = b - base_mean
        share = (f"{100 * float(r['diff_mean']) / gap:+.1f} %" if gap >= 1e-9 else "—")
        lines.append(f"| {r['controller']} | {n_r}/{n_t} | {radius:g} | {n} | "
                     f"{float(r['a_mean']):.3f} | {base_mean:.3f} | {b:.3f} | {gap:.3f} | "
                     f"{share} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
