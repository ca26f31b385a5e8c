"""Scale beyond the seed: 20 robots and 80 targets with the decentralized ``mpc`` controller.

Run as ``python -m benchmarks.scale`` (20 robots, 80 targets, 300 steps, ``mpc``), or e.g.
``python -m benchmarks.scale --robots 10 --targets 40 --steps 50 --controller mpc-seed``.
Prints the wall time per step (and per robot-step), the solver-call statistics the run
recorded, fallbacks and deadline misses, the A-metric, and the roles; ``--json FILE``
writes the summary.  The work radius scales with the team by default so that the target
density is the seed's (8 targets in R_work = 20000 for 2 robots; ``--work-radius`` sets it).
"""

from __future__ import annotations

import argparse
import json
import sys

from cmommt.config import Scenario
from cmommt.experiments.definitions import seed_density_radius
from cmommt.controllers import make_controller
from cmommt.sim.simulator import simulate


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=20)
    ap.add_argument("--targets", type=int, default=80)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--controller", default="mpc")
    ap.add_argument("--work-radius", type=float, default=None,
                    help="default: 20000 * sqrt(targets / 8)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)

    radius = args.work_radius or seed_density_radius(args.targets)
    sc = Scenario(n_robots=args.robots, n_targets=args.targets, steps=args.steps,
                  work_radius=radius, seed=args.seed)
    res = simulate(sc, make_controller(args.controller))
    s = res.summary()
    s["ms_per_step"] = 1e3 * res.wall_time / res.steps
    s["ms_per_robot_step"] = s["ms_per_step"] / res.n_robots
    s["controller_share"] = res.controller_time / res.wall_time
    print(f"{args.controller}: {args.robots} robots, {args.targets} targets, R_work {radius:g}, "
          f"{res.steps} steps completed in {res.wall_time:.1f} s")
    print(f"  {s['ms_per_step']:.1f} ms per step ({s['ms_per_robot_step']:.1f} ms per "
          f"robot-step), {100 * s['controller_share']:.0f}% in the controller; A = "
          f"{res.a_metric:.4f}")
    if "calls" in s:
        print(f"  solver: {s['calls']} calls, median {1e3 * s['solve_time_median_s']:.1f} ms, "
              f"p90 {1e3 * s['solve_time_p90_s']:.1f} ms, max {1e3 * s['solve_time_max_s']:.1f} "
              f"ms; time-limit hits {s['time_limit_hits']}, fallbacks {s['fallbacks']}, "
              f"deadlines missed {s['deadline_missed']}")
    if "roles" in s:
        print("  roles: " + ", ".join(f"{k} {v}" for k, v in sorted(s["roles"].items())))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(s, fh, indent=2, sort_keys=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
