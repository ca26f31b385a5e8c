"""The exact static bound against the proven upper bound as the team grows (docs/scale.md).

For each ``--teams`` entry at the seed's target density (R_work = 20000 sqrt(n_T / 8),
seed ``--seed``, ``--steps`` steps) computes the proven bound
(:func:`cmommt.analysis.bound.proven_bound`) and, for teams of at most ``--exact-up-to``
robots, the exact one (:func:`~cmommt.analysis.bound.static_bound`), and prints both
values, their gap, the steps where the proven bound is exact, and the wall time of each
(and the proven bound's CPU time, which a loaded machine inflates less), in one process.  Run as ``python -m benchmarks.bound_scale``; ``--json FILE`` writes it.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

from cmommt.analysis.bound import proven_bound, scenario_target_trajectory, static_bound
from cmommt.config import Scenario
from cmommt.experiments.definitions import parse_team, seed_density_radius


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--teams", default="10/40,40/160,128/512")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--exact-up-to", type=int, default=40,
                    help="compute the exact bound for teams of at most this many robots")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    print(f"{args.steps} steps, seed {args.seed}, load {os.getloadavg()[0]:.2f}")
    print(f"  {'team':<10} {'exact':>7} {'time':>8} {'proven':>7} {'time':>8} "
          f"{'gap':>7} {'exact steps':>12}")
    rows = []
    for team in args.teams.split(","):
        n_r, n_t = parse_team(team)
        sc = Scenario(n_robots=n_r, n_targets=n_t, steps=args.steps, seed=args.seed,
                      work_radius=seed_density_radius(n_t))
        traj = scenario_target_trajectory(sc)
        row: dict = {"team": team}
        t0, c0 = time.perf_counter(), time.process_time()
        pb = proven_bound(traj, n_r, sc.observation_range)
        row.update(proven=pb.a_bound, proven_s=time.perf_counter() - t0,
                   proven_cpu_s=time.process_time() - c0, exact_steps=pb.exact_steps)
        if n_r <= args.exact_up_to:
            t0 = time.perf_counter()
            eb = static_bound(traj, n_r, sc.observation_range)
            row.update(exact=eb.a_bound, exact_s=time.perf_counter() - t0,
                       gap=pb.a_bound - eb.a_bound)
        rows.append(row)
        ex = (f"{row['exact']:7.4f} {row['exact_s']:7.1f}s" if "exact" in row
              else f"{'-':>7} {'-':>8}")
        gap = f"{row['gap']:7.4f}" if "gap" in row else f"{'-':>7}"
        print(f"  {team:<10} {ex} {pb.a_bound:7.4f} {row['proven_s']:7.1f}s {gap} "
              f"{pb.exact_steps:>6}/{args.steps + 1}  (proven: {row['proven_cpu_s']:.1f} s "
              f"CPU)", flush=True)
    print(f"  load after {os.getloadavg()[0]:.2f} (2 cores)")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(rows, fh, indent=2, sort_keys=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
