"""Which controllers fit the scale study at which team size (docs/scale.md).

For each controller and team n_R/4n_R of the scale study (the seed's density, seed
``run_seed(320032, 0)``), runs the first ``--steps`` steps from the seed's common start
and measures the CPU time per robot-step (process time, which counts the MILP solvers'
threads; the crowded start is the expensive part of a run for the MPCs).  A controller is
dropped after the first team at which a 200-step run would take more than ``--budget``
CPU seconds (the cost per robot-step times 200 n_R); the largest team under the budget
is its cap, ``max_robots`` in ``experiments.definitions``.  Run as
``PYTHONPATH=src python benchmarks/scale_fit.py``; ``--json FILE`` writes the rows.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from cmommt.controllers import make_controller
from cmommt.experiments.definitions import (SCALE_ROBOTS, SCALE_SEED, point_scenario,
                                            seed_density_radius)
from cmommt.experiments.seeding import run_seed
from cmommt.sim.simulator import simulate

CONTROLLERS = "acmommt,learned,local,random,mpc-coop,mpc-seed,mpc,mpc-central"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", default=CONTROLLERS)
    ap.add_argument("--steps", type=int, default=20, help="steps measured per run")
    ap.add_argument("--budget", type=float, default=120.0,
                    help="CPU seconds a 200-step run may take")
    ap.add_argument("--json", metavar="FILE", type=Path)
    args = ap.parse_args(argv)
    load = os.getloadavg()
    rows = []
    print(f"load average at start {load[0]:.1f}; {args.steps} steps per measurement")
    print("| controller | n_R | ms/robot-step | 200-step run [s] | cap |")
    print("|---|---:|---:|---:|---:|")
    for ctrl in args.controllers.split(","):
        cap = 0
        for n_r in SCALE_ROBOTS:
            n_t = 4 * n_r
            sc = point_scenario(n_r, n_t, seed_density_radius(n_t), "{}", args.steps,
                                "seed-4.2", run_seed(SCALE_SEED, 0))
            t0 = time.process_time()
            simulate(sc, make_controller(ctrl, {}))
            ms = 1e3 * (time.process_time() - t0) / (n_r * args.steps)
            run_s = ms * 200 * n_r / 1e3
            fits = run_s <= args.budget
            cap = n_r if fits else cap
            rows.append({"controller": ctrl, "n_robots": n_r, "ms_per_robot_step": ms,
                         "run_200_s": run_s, "fits": fits})
            print(f"| {ctrl} | {n_r} | {ms:.2f} | {run_s:.0f} | "
                  f"{'' if fits else f'n_R <= {cap}'} |", flush=True)
            if not fits:
                break
    if args.json:
        args.json.write_text(json.dumps({"load_average": load, "budget_s": args.budget,
                                         "steps": args.steps, "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
