"""Wall time of one A-CMOMMT run: 5 robots, 20 targets, 200 steps, several seeds.

Run as ``python -m benchmarks.bench_acmommt [--seeds N] [--profile]``.  Prints the
median wall time per run, the share spent inside the controller (``RunResult.
controller_time``) and, with ``--profile``, the top entries of a cProfile of one run so
the simulator's own cost (views, limits, targets) can be told apart from the controller's.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import statistics
import time

from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.sim.simulator import simulate


def scenario(seed: int) -> Scenario:
    return Scenario(n_robots=5, n_targets=20, work_radius=20000.0, steps=200, seed=seed)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10, help="number of seeded runs (default 10)")
    ap.add_argument("--controller", default="acmommt", help="registered controller name")
    ap.add_argument("--profile", action="store_true", help="cProfile one extra run")
    args = ap.parse_args()

    # Warm-up: imports and first-call caches.
    simulate(scenario(0), make_controller(args.controller))
    walls, ctrl = [], []
    for seed in range(args.seeds):
        t0 = time.perf_counter()
        res = simulate(scenario(seed), make_controller(args.controller))
        walls.append(time.perf_counter() - t0)
        ctrl.append(res.controller_time)
    med = statistics.median(walls)
    print(f"{args.controller}: nR=5 nT=20 T=200, {args.seeds} seeds")
    print(f"median wall time per run   {med * 1e3:8.1f} ms  (min {min(walls) * 1e3:.1f}, "
          f"max {max(walls) * 1e3:.1f})")
    print(f"median controller time     {statistics.median(ctrl) * 1e3:8.1f} ms "
          f"({100 * statistics.median(ctrl) / med:.0f}% of the run)")
    if args.profile:
        prof = cProfile.Profile()
        prof.enable()
        simulate(scenario(args.seeds), make_controller(args.controller))
        prof.disable()
        pstats.Stats(prof).sort_stats("cumulative").print_stats(25)


if __name__ == "__main__":
    main()
