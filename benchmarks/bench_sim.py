"""The simulator's own cost on large teams: the neighbour index against the dense matrices.

Four measurements (``docs/scale.md`` quotes them):

``step`` (default)
    One run of ``--controller`` (default ``acmommt``) at ``--robots`` / ``--targets``
    (default 1000 / 4000, the seed's target density: R_work = 20000 sqrt(n_T / 8)).  Per
    step it times the simulator's own share -- the world snapshot (neighbour geometry and
    the observed targets for the A-metric), the robots' views and the world step -- with
    the neighbour index, and every ``--dense-every`` steps the same snapshot and views
    through the dense matrices on the same state (checked equal), so the ratio is
    measured in one run on one load.  Prints median, p90, p99 and max per step.
``scene``
    The simulator's share on one spread-out scene of ``--robots`` / ``--targets``
    without running a controller for hundreds of steps: the targets at their positions
    of step ``--steps`` (the scenario's own target trajectory), the robots on the
    positions of as many randomly drawn targets (as trackers would be), at rest.  Times
    the world step plus the next snapshot and the views, 20 repetitions, and the dense
    snapshot and views once.
``crossing``
    Snapshot plus views, dense against indexed, on random scenes of 2/8 .. 128/512
    targets spread as in mid-run (uniform in a square of side 12000 sqrt(n_R / 5)),
    median of 30 repetitions each: where :data:`cmommt.sim.views.INDEX_MIN_PAIRS` comes
    from.
``teams``
    Full runs of A-CMOMMT and ``learned`` at 5/20, 10/40, 40/160 and 128/512 (or
    ``--teams``), interleaved in one process: wall time per robot-step, split into the
    controller's share and the simulator's, and the ratio to the smallest team.

Run as ``python -m benchmarks.bench_sim [step|scene|crossing|teams]``;
``--json FILE`` writes the numbers.  Read the machine's load (printed) with the times.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from typing import Any

import numpy as np

from cmommt.config import Scenario
from cmommt.experiments.definitions import parse_team, seed_density_radius
from cmommt.controllers import make_controller
from cmommt.sim import views as views_mod
from cmommt.sim.interface import Observation
from cmommt.sim.simulator import simulate
from cmommt.sim.views import Geometry, build_views, observed_any, view_reach
from cmommt.sim.world import Snapshot, initial_state, seed_streams, step_world


def scenario(n_robots: int, n_targets: int, steps: int, seed: int) -> Scenario:
    return Scenario(n_robots=n_robots, n_targets=n_targets, steps=steps, seed=seed,
                    work_radius=seed_density_radius(n_targets))


def stats(ms: list[float]) -> dict[str, float]:
    a = np.asarray(ms)
    return {"median": float(np.median(a)), "p90": float(np.percentile(a, 90)),
            "p99": float(np.percentile(a, 99)), "max": float(a.max()), "n": int(a.size)}


def line(name: str, s: dict[str, float]) -> str:
    return (f"  {name:<24} median {s['median']:8.2f}  p90 {s['p90']:8.2f}  "
            f"p99 {s['p99']:8.2f}  max {s['max']:8.2f} ms  ({s['n']} steps)")


def same_views(a: list, b: list) -> bool:
    return all(np.array_equal(getattr(x, f), getattr(y, f))
               for x, y in zip(a, b)
               for f in ("teammate_ids", "target_ids", "targets", "observed_by_teammate"))


def bench_step(args: argparse.Namespace) -> dict:
    sc = scenario(args.robots, args.targets, args.steps, args.seed)
    ctrl = make_controller(args.controller)
    rng_place, rng_targets, rng_robots = seed_streams(sc.seed, sc.n_robots)
    robots, targets = initial_state(sc, rng_place)
    ctrl.reset(sc, rng_robots)
    reach = view_reach(sc)
    sim_ms, dense_ms, ctrl_ms, known = [], [], [], []
    world = Snapshot.of(sc, robots, targets)
    for t in range(sc.steps):
        t0 = time.perf_counter()
        views = build_views(sc, world.robots, world.targets, step=t, geometry=world.geometry)
        t1 = time.perf_counter()
        cmd = ctrl.compute(Observation(step=t, views=views))
        t2 = time.perf_counter()
        u = np.asarray(cmd.accelerations, dtype=float).reshape(sc.n_robots, 2)
        nxt = step_world(sc, world, u, rng_targets)   # includes the next Snapshot.of
        t3 = time.perf_counter()
        sim_ms.append(1e3 * (t1 - t0 + t3 - t2))
        ctrl_ms.append(1e3 * (t2 - t1))
        known.append(float(np.mean([v.n_targets for v in views])))
        if args.dense_every and t % args.dense_every == 0:
            d0 = time.perf_counter()
            geo = Geometry.of(world.robots, world.targets, reach=reach, indexed=False)
            obs = observed_any(geo, sc.observation_range)
            dv = build_views(sc, world.robots, world.targets, step=t, geometry=geo)
            dense_ms.append(1e3 * (time.perf_counter() - d0))
            if not (np.array_equal(obs, world.observed) and same_views(views, dv)):
                raise SystemExit(f"step {t}: dense and indexed views differ")
        world = nxt.world
        if (t + 1) % 2 == 0:
            print(f"  step {t + 1}: simulator {sim_ms[-1]:.1f} ms, controller "
                  f"{ctrl_ms[-1]:.0f} ms", file=sys.stderr, flush=True)
    out = {"robots": sc.n_robots, "targets": sc.n_targets, "steps": sc.steps,
           "controller": args.controller, "simulator_ms": stats(sim_ms),
           "controller_ms": stats(ctrl_ms), "known_targets_per_robot": stats(known),
           "load_before_after": args.load}
    print(f"{args.controller} {sc.n_robots}/{sc.n_targets}, R_work {sc.work_radius:.0f}, "
          f"{sc.steps} steps; load {args.load[0]:.2f}")
    print(line("simulator (indexed)", out["simulator_ms"]))
    if dense_ms:
        # The dense figure holds snapshot + views only; the indexed one adds the world
        # step (limits, motion, targets), which both paths share.
        out["dense_snapshot_views_ms"] = stats(dense_ms)
        print(line("dense snapshot + views", out["dense_snapshot_views_ms"]))
    print(line("controller", out["controller_ms"]))
    print(f"  known targets per robot: median {out['known_targets_per_robot']['median']:.0f}"
          f", max {out['known_targets_per_robot']['max']:.0f}")
    return out


def bench_scene(args: argparse.Namespace) -> dict:
    from cmommt.analysis.bound import scenario_target_trajectory

    sc = scenario(args.robots, args.targets, args.steps, args.seed)
    targets = scenario_target_trajectory(sc)[-1]
    rng = np.random.default_rng(args.seed)
    robots = np.zeros((sc.n_robots, 4))
    robots[:, 0:2] = targets[rng.choice(sc.n_targets, sc.n_robots, replace=False), 0:2]
    world = Snapshot.of(sc, robots, targets)
    _, rng_t, _ = seed_streams(sc.seed, sc.n_robots)
    zero = np.zeros((sc.n_robots, 2))
    ms, cpu = [], []
    for _ in range(20):
        t0, c0 = time.perf_counter(), time.process_time()
        nxt = step_world(sc, world, zero, rng_t)
        views = build_views(sc, nxt.world.robots, nxt.world.targets, step=1,
                            geometry=nxt.world.geometry)
        ms.append(1e3 * (time.perf_counter() - t0))
        cpu.append(1e3 * (time.process_time() - c0))
    t0 = time.perf_counter()
    geo = Geometry.of(nxt.world.robots, nxt.world.targets, reach=view_reach(sc),
                      indexed=False)
    obs = observed_any(geo, sc.observation_range)
    dense_views = build_views(sc, nxt.world.robots, nxt.world.targets, step=1, geometry=geo)
    dense = 1e3 * (time.perf_counter() - t0)
    if not (np.array_equal(obs, nxt.world.observed) and same_views(views, dense_views)):
        raise SystemExit("dense and indexed views differ")
    out: dict[str, Any] = {"robots": sc.n_robots, "targets": sc.n_targets, "target_step": sc.steps,
           "simulator_ms": stats(ms), "simulator_cpu_ms": stats(cpu),
           "dense_snapshot_views_ms": dense,
           "known_targets_per_robot": float(np.mean([v.n_targets for v in views])),
           "teammates_per_robot": float(np.mean([v.n_teammates for v in views]))}
    print(f"scene {sc.n_robots}/{sc.n_targets}: targets at step {sc.steps}, robots on "
          f"targets; load {args.load[0]:.2f}")
    print(line("simulator (indexed)", out["simulator_ms"]))
    print(line("  its CPU time", out["simulator_cpu_ms"]))
    print(f"  dense snapshot + views once: {dense:.1f} ms; per robot "
          f"{out['known_targets_per_robot']:.1f} known targets, "
          f"{out['teammates_per_robot']:.1f} teammates")
    return out


def bench_crossing(args: argparse.Namespace) -> dict:
    rng = np.random.default_rng(args.seed)
    out = {}
    print(f"snapshot + views, median of 30 [ms]; load {args.load[0]:.2f}")
    print(f"  {'team':<9} {'pairs':>6} {'dense':>8} {'indexed':>8}")
    for n_r in (2, 5, 10, 16, 20, 32, 40, 64, 128):
        n_t = 4 * n_r
        sc = scenario(n_r, n_t, 1, args.seed)
        half = 6000.0 * math.sqrt(n_r / 5)
        robots, targets = np.zeros((n_r, 4)), np.zeros((n_t, 4))
        robots[:, 0:2] = rng.uniform(-half, half, (n_r, 2))
        targets[:, 0:2] = rng.uniform(-half, half, (n_t, 2))
        row = {}
        for indexed in (False, True):
            ts = []
            for _ in range(30):
                t0 = time.perf_counter()
                geo = Geometry.of(robots, targets, reach=view_reach(sc), indexed=indexed)
                observed_any(geo, sc.observation_range)
                build_views(sc, robots, targets, 0, geo)
                ts.append(1e3 * (time.perf_counter() - t0))
            row["indexed" if indexed else "dense"] = float(np.median(ts))
        out[f"{n_r}/{n_t}"] = row
        print(f"  {f'{n_r}/{n_t}':<9} {n_r * n_t:>6} {row['dense']:8.3f} {row['indexed']:8.3f}")
    return out


def bench_teams(args: argparse.Namespace) -> dict:
    teams = [parse_team(t) for t in args.teams.split(",")]
    rows: dict[str, dict] = {}
    for rep in range(args.repeats):
        for n_r, n_t in teams:
            for name in args.controllers.split(","):
                res = simulate(scenario(n_r, n_t, args.steps, args.seed + rep),
                               make_controller(name))
                rs = res.steps * res.n_robots
                row = rows.setdefault(f"{name} {n_r}/{n_t}", {"total": [], "ctrl": [],
                                                               "a": []})
                row["total"].append(1e3 * res.wall_time / rs)
                row["ctrl"].append(1e3 * res.controller_time / rs)
                row["a"].append(res.a_metric)
    print(f"{args.steps} steps, {args.repeats} seed(s) from {args.seed}; load "
          f"{args.load[0]:.2f}; ms per robot-step (median over seeds)")
    print(f"  {'controller team':<22} {'total':>7} {'ctrl':>7} {'sim':>7} {'x small':>8}")
    out = {}
    for name in args.controllers.split(","):
        base = None
        for n_r, n_t in teams:
            r = rows[f"{name} {n_r}/{n_t}"]
            tot, ctl = float(np.median(r["total"])), float(np.median(r["ctrl"]))
            base = base if base is not None else tot
            out[f"{name} {n_r}/{n_t}"] = {"ms_per_robot_step": tot, "controller": ctl,
                                         "simulator": tot - ctl, "ratio": tot / base,
                                         "a_metric": float(np.mean(r["a"]))}
            print(f"  {name + ' ' + str(n_r) + '/' + str(n_t):<22} {tot:7.3f} {ctl:7.3f} "
                  f"{tot - ctl:7.3f} {tot / base:8.2f}")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", nargs="?", choices=("step", "scene", "crossing", "teams"),
                    default="step")
    ap.add_argument("--robots", type=int, default=1000)
    ap.add_argument("--targets", type=int, default=4000)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--controller", default="acmommt")
    ap.add_argument("--controllers", default="acmommt,learned")
    ap.add_argument("--teams", default="5/20,10/40,40/160,128/512")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--dense-every", type=int, default=10,
                    help="time the dense path every N steps (0: never)")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    args.load = os.getloadavg()
    modes = {"step": bench_step, "scene": bench_scene, "crossing": bench_crossing,
             "teams": bench_teams}
    out = modes[args.mode](args)
    out["index_min_pairs"] = views_mod.INDEX_MIN_PAIRS
    out["load_after"] = os.getloadavg()[0]
    print(f"  load after {out['load_after']:.2f} (2 cores)")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=2, sort_keys=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
