"""Why A-CMOMMT falls on large teams: where its robots' observations go (docs/scale.md).

Reruns runs of the scale study (``cmommt experiment scale``: n_T = 4 n_R, T = 200, the
study's seeds ``run_seed(320032, i)``) for A-CMOMMT and ``learned`` and measures, at
every step 1..T, with R1 the observation range:

* ``idle``: the share of robots with no target within R1 (observing nothing);
* ``crowd``: the mean number of robots within R1 of an observed target (1 = no two
  robots spend their disc on the same target);
* ``shared``: the share of observed targets within R1 of two or more robots;
* ``unseen``: the share of targets within R2 (sensing range) of no robot;
* ``A``: the A-metric, checked against the study's store when ``--db`` holds the run.

Each row is the mean over the seeds of the per-run means over the steps.  Run as
``PYTHONPATH=src python benchmarks/scale_why.py --robots 5,20,50,128 --seeds 4``;
``--json FILE`` writes every run's numbers.
"""

from __future__ import annotations

import argparse
import json
import os
import sqlite3
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from cmommt.controllers import make_controller
from cmommt.experiments.definitions import (SCALE_FIXED_RADIUS, SCALE_SEED, Point,
                                            seed_density_radius)
from cmommt.experiments.seeding import run_seed
from cmommt.sim.simulator import simulate

DB = Path(__file__).resolve().parent / "results" / "scale" / "results.sqlite"


def step_numbers(robots_xy: np.ndarray, targets_xy: np.ndarray, r1: float,
                 r2: float) -> tuple[float, float, float, float]:
    """(idle, crowd, shared, unseen) of one step (see the module docstring)."""
    trees = cKDTree(robots_xy)
    # Robots within R1 of each target, as the A-metric's "observed" counts them (<= R1).
    near = trees.query_ball_point(targets_xy, r1)
    watchers = np.array([len(n) for n in near])
    busy = np.zeros(len(robots_xy), dtype=bool)
    for n in near:
        busy[n] = True
    observed = watchers > 0
    crowd = float(watchers[observed].mean()) if observed.any() else float("nan")
    shared = float((watchers[observed] >= 2).mean()) if observed.any() else float("nan")
    sensed = trees.query_ball_point(targets_xy, r2, return_length=True)
    return float(1 - busy.mean()), crowd, shared, float((np.asarray(sensed) == 0).mean())


def run_numbers(point: Point, controller: str, index: int) -> dict[str, Any]:
    from cmommt.experiments.definitions import point_scenario

    seed = run_seed(SCALE_SEED, index)
    sc = point_scenario(point.n_robots, point.n_targets, point.work_radius,
                        point.overrides_json, 200, "seed-4.2", seed)
    t0 = time.process_time()
    res = simulate(sc, make_controller(controller, {}))
    cpu = time.process_time() - t0
    per = np.array([step_numbers(res.robots[t, :, :2], res.targets[t, :, :2],
                                 sc.observation_range, sc.sensing_range)
                    for t in range(1, sc.steps + 1)])
    idle, crowd, shared, unseen = np.nanmean(per, axis=0)
    # Where robots and targets are: the median distance from the targets' centroid.
    c = res.targets[-1, :, :2].mean(axis=0)
    return {"controller": controller, "n_robots": point.n_robots,
            "n_targets": point.n_targets, "work_radius": point.work_radius,
            "run_index": index, "seed": seed, "a_metric": float(res.a_metric),
            "idle": float(idle), "crowd": float(crowd), "shared": float(shared),
            "unseen": float(unseen), "cpu_time": cpu,
            "target_spread": float(np.median(np.linalg.norm(res.targets[-1, :, :2] - c,
                                                            axis=1))),
            "robot_spread": float(np.median(np.linalg.norm(res.robots[-1, :, :2] - c,
                                                           axis=1)))}


def stored_a(db: Path, row: dict[str, Any]) -> float | None:
    """The study store's A-metric of the same run, if it holds it."""
    if not db.is_file():
        return None
    conn = sqlite3.connect(f"{db.resolve().as_uri()}?mode=ro", uri=True)
    try:
        hit = conn.execute("SELECT a_metric FROM runs WHERE experiment = 'scale' AND "
                           "controller = ? AND n_robots = ? AND work_radius = ? AND "
                           "run_index = ? AND steps = 200",
                           (row["controller"], row["n_robots"], row["work_radius"],
                            row["run_index"])).fetchone()
    finally:
        conn.close()
    return None if hit is None else float(hit[0])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default="5,20,50,128", help="team sizes n_R, e.g. 5,128")
    ap.add_argument("--seeds", type=int, default=4, help="runs per point (indices 0..)")
    ap.add_argument("--areas", default="density,fixed",
                    help="density (R_work = 20000 sqrt(n_T/8)) and/or fixed (20000)")
    ap.add_argument("--controllers", default="acmommt,learned")
    ap.add_argument("--db", type=Path, default=DB, help="the scale store to check A against")
    ap.add_argument("--json", metavar="FILE", type=Path)
    args = ap.parse_args(argv)
    load = os.getloadavg()
    rows: list[dict[str, Any]] = []
    for n_r in (int(x) for x in args.robots.split(",")):
        for area in args.areas.split(","):
            radius = seed_density_radius(4 * n_r) if area == "density" else SCALE_FIXED_RADIUS
            point = Point(n_r, 4 * n_r, radius)
            for ctrl in args.controllers.split(","):
                for i in range(args.seeds):
                    row = run_numbers(point, ctrl, i)
                    row["area"] = area
                    row["stored_a"] = stored_a(args.db, row)
                    rows.append(row)
    mismatched = [r for r in rows if r["stored_a"] is not None
                  and r["stored_a"] != r["a_metric"]]
    print(f"load average at start {load[0]:.1f}; {len(rows)} runs; A checked against the "
          f"store: {sum(r['stored_a'] is not None for r in rows)} found, "
          f"{len(mismatched)} differ")
    print("| controller | n_R | area | seeds | A | idle | crowd | shared | unseen |")
    print("|---|---:|---|---:|---:|---:|---:|---:|---:|")
    keys = sorted({(r["controller"], r["n_robots"], r["area"]) for r in rows},
                  key=lambda k: (k[0], k[1], k[2]))
    for ctrl, n_r, area in keys:
        mine = [r for r in rows if (r["controller"], r["n_robots"], r["area"])
                == (ctrl, n_r, area)]
        m = {k: float(np.mean([r[k] for r in mine]))
             for k in ("a_metric", "idle", "crowd", "shared", "unseen")}
        print(f"| {ctrl} | {n_r} | {area} | {len(mine)} | {m['a_metric']:.3f} | "
              f"{m['idle']:.2f} | {m['crowd']:.2f} | {m['shared']:.2f} | "
              f"{m['unseen']:.2f} |")
    if args.json:
        args.json.write_text(json.dumps({"load_average": load, "rows": rows}, indent=1)
                             + "\n")
    return 1 if mismatched else 0


if __name__ == "__main__":
    raise SystemExit(main())
