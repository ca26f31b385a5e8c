"""Environment steps per second of the ``learned`` policy, the rate training runs at.

Run as ``python -m benchmarks.bench_learned [--seeds N] [--weights FILE]``.  For each
team of the training mix and two work radii it runs ``--seeds`` episodes of 200 steps
through ``simulate`` (what ``cmommt train`` does per candidate) and prints steps per
second and the share of the time spent in the policy (``RunResult.controller_time``:
encoding the views plus the networks, all robots in one vectorised call); with
``--env`` it also runs them through ``CmommtParallelEnv`` (needs the ``rl`` extra).
"""

from __future__ import annotations

import argparse
import time

from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.sim.simulator import simulate

TEAMS = ((2, 8), (3, 3), (5, 20))
RADII = (5000.0, 20000.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5, help="episodes per point (default 5)")
    ap.add_argument("--weights", default=None, help="policy file (default: the shipped one)")
    ap.add_argument("--env", action="store_true", help="also through CmommtParallelEnv")
    args = ap.parse_args()
    params = {} if args.weights is None else {"weights": args.weights}

    total_steps, total_wall = 0, 0.0
    print(f"{'team':>6} {'R_work':>7} {'simulate [steps/s]':>19} {'policy share':>13}"
          + (f" {'env [steps/s]':>14}" if args.env else ""))
    for n_r, n_t in TEAMS:
        for radius in RADII:
            sc = Scenario(n_robots=n_r, n_targets=n_t, work_radius=radius, steps=200)
            wall = ctrl = 0.0
            for seed in range(args.seeds):
                t0 = time.perf_counter()
                res = simulate(sc.replace(seed=seed), make_controller("learned", params))
                wall += time.perf_counter() - t0
                ctrl += res.controller_time
            steps = args.seeds * sc.steps
            total_steps, total_wall = total_steps + steps, total_wall + wall
            line = f"{n_r:>3}/{n_t:<2} {radius:>7.0f} {steps / wall:>19.0f} {ctrl / wall:>12.0%}"
            if args.env:
                from cmommt.rl import CmommtParallelEnv, ControllerPolicy, run_episode

                t0 = time.perf_counter()
                for seed in range(args.seeds):
                    run_episode(CmommtParallelEnv(sc), ControllerPolicy("learned", params),
                                seed=seed)
                line += f" {steps / (time.perf_counter() - t0):>14.0f}"
            print(line)
    print(f"all: {total_steps / total_wall:.0f} steps/s through simulate")


if __name__ == "__main__":
    main()
