"""Cost of the static A-metric bound of one scenario, over seeds (docs/bound.md).

Run as ``python -m benchmarks.bench_bound [--team 5x20] [--work-radius 20000]
[--seeds 20] [--steps 200] [--profile]``.  ``--team`` and ``--work-radius`` take
comma-separated lists.  Times the bound alone (the target trajectory is generated
before the clock starts) and prints, per team and radius, the median, 90th percentile
and maximum wall time per scenario, the mean bound and the number of MILP fallbacks.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time

import numpy as np

from cmommt.analysis.bound import scenario_target_trajectory, static_bound
from cmommt.config import Scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--team", default="5x20", help="n_R x n_T list (default 5x20)")
    ap.add_argument("--work-radius", default="20000", help="R_work list (default 20000)")
    ap.add_argument("--seeds", type=int, default=20, help="seeds 0..N-1 (default 20)")
    ap.add_argument("--steps", type=int, default=200, help="run length T (default 200)")
    ap.add_argument("--profile", action="store_true", help="cProfile the last scenario")
    args = ap.parse_args()

    teams = [tuple(int(v) for v in t.split("x")) for t in args.team.split(",")]
    radii = [float(r) for r in args.work_radius.split(",")]
    warm = Scenario(n_robots=2, n_targets=8, steps=20)
    static_bound(scenario_target_trajectory(warm), 2, warm.observation_range)
    print(f"{'team':>6} {'R_work':>7} {'seeds':>5} {'median [s]':>10} {'p90 [s]':>8} "
          f"{'max [s]':>8} {'bound':>6} {'MILP':>5}")
    for n_r, n_t in teams:
        for radius in radii:
            walls, bounds, milps = [], [], 0
            for seed in range(args.seeds):
                sc = Scenario(n_robots=n_r, n_targets=n_t, work_radius=radius,
                              steps=args.steps, seed=seed)
                xy = scenario_target_trajectory(sc)
                t0 = time.perf_counter()
                res = static_bound(xy, n_r, sc.observation_range)
                walls.append(time.perf_counter() - t0)
                bounds.append(res.a_bound)
                milps += res.milp_calls
            w = np.array(walls)
            print(f"{n_r:>3}/{n_t:<2} {radius:>7g} {args.seeds:>5} {np.median(w):>10.3f} "
                  f"{np.percentile(w, 90):>8.3f} {w.max():>8.3f} {np.mean(bounds):>6.3f} "
                  f"{milps:>5}", flush=True)
    if args.profile:
        prof = cProfile.Profile()
        prof.enable()
        static_bound(xy, n_r, sc.observation_range)
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(20)


if __name__ == "__main__":
    main()
