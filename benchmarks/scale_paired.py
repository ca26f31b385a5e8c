"""A-CMOMMT against ``learned`` on fresh paired seeds at one large team (docs/scale.md).

Not the scale study (``cmommt experiment scale`` is not built yet): one team at the seed's
target density (n_T = 4 n_R, R_work = 20000 sqrt(n_T / 8)), ``--runs`` paired seeds
``run_seed(32, i)`` -- a base used by no tuning, training (101), selection (202) or
study (0) seed set -- T = 200, each seed run by both controllers, with the proven bound
of each scenario.  Prints the mean A-metric of each, the mean paired difference with its
standard error, and the mean bound.  Run as ``python -m benchmarks.scale_paired
--team 40/160 --runs 16``; ``--json FILE`` writes every run.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

from cmommt.analysis.bound import proven_bound, scenario_target_trajectory
from cmommt.config import Scenario
from cmommt.experiments.definitions import parse_team, seed_density_radius
from cmommt.controllers import make_controller
from cmommt.experiments.seeding import run_seed
from cmommt.sim.simulator import simulate

SEED_BASE = 32


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--team", default="40/160")
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    n_r, n_t = parse_team(args.team)
    load = os.getloadavg()[0]
    rows = []
    for i in range(args.runs):
        sc = Scenario(n_robots=n_r, n_targets=n_t, steps=200, seed=run_seed(SEED_BASE, i),
                      work_radius=seed_density_radius(n_t))
        row = {"index": i, "seed": sc.seed,
               "bound": proven_bound(scenario_target_trajectory(sc), n_r,
                                     sc.observation_range).a_bound}
        for name in ("acmommt", "learned"):
            row[name] = simulate(sc, make_controller(name)).a_metric
        rows.append(row)
        print(f"  seed {i}: acmommt {row['acmommt']:.3f} learned {row['learned']:.3f} "
              f"bound {row['bound']:.3f}", file=sys.stderr, flush=True)
    a = np.array([r["acmommt"] for r in rows])
    b = np.array([r["learned"] for r in rows])
    bound = np.array([r["bound"] for r in rows])
    d = b - a
    se = float(d.std(ddof=1) / math.sqrt(d.size)) if d.size > 1 else float("nan")
    print(f"{args.team}, {d.size} paired seeds run_seed({SEED_BASE}, i), T = 200; load "
          f"{load:.2f}")
    print(f"  acmommt {a.mean():.4f}  learned {b.mean():.4f}  learned - acmommt "
          f"{d.mean():+.4f} +- {se:.4f} (s.e.)  proven bound {bound.mean():.4f}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(rows, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
