"""Mean A-metric +- standard error of acmommt, local and random (seed section 4.2 setup).

Run as ``python -m benchmarks.ametric_acmommt [--seeds 32] [--jobs 2]``.  Every
controller sees the same seeds (paired comparison); T = 200 steps, dt = 1 s.
"""

from __future__ import annotations

import argparse
import itertools
from multiprocessing import Pool

import numpy as np

from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.sim.simulator import simulate

CONTROLLERS = ("acmommt", "local", "random")
TEAMS = ((2, 8), (5, 20))
RADII = (5000.0, 20000.0, 50000.0)


def one(job: tuple[str, int, int, float, int]) -> float:
    name, n_r, n_t, radius, seed = job
    sc = Scenario(n_robots=n_r, n_targets=n_t, work_radius=radius, steps=200, seed=seed)
    return simulate(sc, make_controller(name)).a_metric


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=32)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    cells = list(itertools.product(TEAMS, RADII, CONTROLLERS))
    jobs = [(c, nr, nt, r, s) for (nr, nt), r, c in cells for s in range(args.seeds)]
    with Pool(args.jobs) as pool:
        values = np.array(pool.map(one, jobs, chunksize=4)).reshape(len(cells), args.seeds)
    print(f"A-metric, mean +- s.e. over {args.seeds} seeds, T=200")
    print(f"{'nR':>3} {'nT':>3} {'R_work':>7}  " + "  ".join(f"{c:>15}" for c in CONTROLLERS))
    for i in range(0, len(cells), len(CONTROLLERS)):
        (nr, nt), r, _ = cells[i]
        row = values[i:i + len(CONTROLLERS)]
        se = row.std(axis=1, ddof=1) / np.sqrt(args.seeds)
        print(f"{nr:>3} {nt:>3} {r:>7.0f}  "
              + "  ".join(f"{m:7.3f} +- {s:5.3f}" for m, s in zip(row.mean(axis=1), se)))


if __name__ == "__main__":
    main()
