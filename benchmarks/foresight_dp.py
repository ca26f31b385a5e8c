"""How much foresight the clairvoyant team needs: receding-horizon lattice plans.

An oracle for analysis, not a controller: every robot knows every target (``global``
knowledge).  Every ``--every`` steps each robot in turn plans its best lattice path for
the next ``--horizon`` steps (``cmommt.lattice.plan_robot``, from its
current state), counting only the (target, step) pairs the other robots' current plans
do not observe, and follows it until the next replan.  The targets' positions over the
horizon are either their true future (``--predict true``: foresight of H steps) or their
straight-line motion from the present with reflection at the rim (``--predict
straight``: no foresight, what a controller could compute).  The A-metric is counted on
the true positions.  Run i uses the seed of run i of the study store, so rows pair with
``benchmarks/clairvoyant.py`` and the stored controllers.

Usage::

    python -m benchmarks.foresight_dp --points 2x8@20000 --runs 16 --horizon 30 \\
        --predict true --out benchmarks/results/coop/foresight_dp.jsonl
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from cmommt.analysis.bound import scenario_target_trajectory
from cmommt.config import Scenario
from cmommt.experiments.definitions import parse_point, point_name
from cmommt.experiments.report import gap_share
from cmommt.experiments.store import ResultStore
from cmommt.lattice import plan_robot, straight
from cmommt.sim.world import initial_state, seed_streams

from benchmarks.clairvoyant import (
    COOP,
    STUDY,
    append_rows,
    done_rows,
    first_below_one,
    runs_of,
)


def teammate_positions(plan: tuple[int, np.ndarray], t0: int, steps: int) -> np.ndarray:
    """A teammate's planned positions over steps t0..t0+steps: the rest of its plan, then
    its last planned position held."""
    start, positions = plan
    rest = positions[min(t0 - start, len(positions) - 1):]
    if len(rest) < steps + 1:
        rest = np.concatenate([rest, np.repeat(rest[-1:], steps + 1 - len(rest), axis=0)])
    return rest[:steps + 1]


def learnt(robots_xy: np.ndarray, targets_xy: np.ndarray, r1: float,
           r3: float) -> np.ndarray:
    """``(n_R, n_T)`` bool: robot i learns of target j at this step (j within R1 of i or
    of a teammate within R3 of i)."""
    d = targets_xy[None, :, :] - robots_xy[:, None, :]
    sees = np.sqrt(np.einsum("rjk,rjk->rj", d, d)) <= r1
    rr = robots_xy[:, None, :] - robots_xy[None, :, :]
    near = np.sqrt(np.einsum("abk,abk->ab", rr, rr)) <= r3
    return (near.astype(int) @ sees.astype(int)) > 0


def receding(sc: Scenario, horizon: int, every: int, predict: str, knowledge: str,
             memory: int, sense: float | None = None) -> dict[str, Any]:
    """A-metric of the receding-horizon team on ``sc`` (module docstring)."""
    truth = scenario_target_trajectory(sc)
    rng_place, _, _ = seed_streams(sc.seed, sc.n_robots)
    robots, _ = initial_state(sc, rng_place)
    n_r, n_t, r1 = sc.n_robots, sc.n_targets, sc.observation_range
    pos = robots[:, :2].copy()                        # lattice points of each robot
    vel = np.zeros((n_r, 2), dtype=np.int64)          # lattice velocity indices
    path = np.empty((sc.steps + 1, n_r, 2))
    path[0] = pos
    kw: dict[str, Any] = dict(observation_range=r1, work_radius=sc.work_radius, dt=sc.dt,
                              v_max=sc.robot_max_speed, a_max=sc.robot_max_accel)
    plans: list[tuple[int, np.ndarray] | None] = [None] * n_r
    seen_at = np.full((n_r, n_t), -10 ** 9)           # step of robot i's last sighting of j
    calls, last = 0, -1
    for t0 in range(0, sc.steps, every):
        # what each robot has learnt since the last replan: its own R1 and that of the
        # teammates within R3 (messages)
        for t in range(last + 1, t0 + 1):
            seen_at[learnt(path[t], truth[t, :, :2], sense or r1, sc.communication_range)] = t
        last = t0
        h = min(horizon, sc.steps - t0)
        n = min(every, h)
        if predict == "true":
            pred_all = truth[t0:t0 + h + 1, :, :2]
        else:
            pred_all = straight(truth[t0], h, sc.dt, sc.work_radius)
        rr = pos[:, None, :] - pos[None, :, :]
        in_range = np.sqrt(np.einsum("abk,abk->ab", rr, rr)) <= sc.communication_range
        new_pos, new_vel = pos.copy(), vel.copy()
        for i in range(n_r):
            pred = pred_all
            known = np.ones(n_t, dtype=bool)
            if knowledge == "local":
                age = t0 - seen_at[i]
                known = age <= memory
                pred = pred_all.copy()
                for tj in np.flatnonzero(known & (age > 0)):
                    # dead reckoning from the last sighting (straight, reflected)
                    past = straight(truth[seen_at[i, tj], tj:tj + 1], int(age[tj]) + h,
                                    sc.dt, sc.work_radius)
                    pred[:, tj] = past[int(age[tj]):, 0]
            others = np.zeros(pred.shape[:2], dtype=np.int64)
            for j, pl in enumerate(plans):
                if j != i and pl is not None and (knowledge == "global" or in_range[i, j]):
                    d = pred - teammate_positions(pl, t0, h)[:, None, :]
                    others += np.sqrt(np.einsum("tjk,tjk->tj", d, d)) <= r1
            weights = ((others == 0) & known[None, :]).astype(np.int64)
            plan = plan_robot(pred, weights, pos[i],
                              start_velocity=(int(vel[i, 0]), int(vel[i, 1])), **kw)
            calls += 1
            plans[i] = (t0, plan.positions)
            path[t0 + 1:t0 + n + 1, i] = plan.positions[1:n + 1]
            new_pos[i], new_vel[i] = plan.positions[n], plan.velocity[n]
        pos, vel = new_pos, new_vel
    d = truth[:, None, :, :2] - path[:, :, None, :]
    seen = (np.sqrt(np.einsum("trjk,trjk->trj", d, d)) <= r1).any(axis=1)
    return {"a": float(seen[1:].mean()), "calls": calls}


def one(task: tuple[Any, ...]) -> dict[str, Any]:
    (point, index, seed, n_r, n_t, radius, horizon, every, predict, knowledge, memory, sense,
     r3) = task
    sc = Scenario(n_robots=n_r, n_targets=n_t, work_radius=radius, steps=200, seed=seed,
                  **({} if r3 is None else {"communication_range": r3}))
    t0 = time.perf_counter()
    res = receding(sc, horizon, every, predict, knowledge, memory, sense)
    return {"point": point, "index": index, "seed": seed, "horizon": horizon,
            "every": every, "predict": predict, "knowledge": knowledge, "memory": memory,
            "sense": sense, "r3": r3,
            "a": res["a"], "calls": res["calls"],
            "seconds": time.perf_counter() - t0}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--points", nargs="+", default=["2x8@20000"], help="NRxNT@RWORK ...")
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--horizon", type=int, nargs="+", default=[30])
    ap.add_argument("--every", type=int, default=5, help="replan every EVERY steps")
    ap.add_argument("--predict", nargs="+", choices=("true", "straight"), default=["true"])
    ap.add_argument("--knowledge", choices=("global", "local"), default="global",
                    help="global: every target; local: what the robot and the teammates "
                         "within R3 observe (within R1), kept for --memory steps")
    ap.add_argument("--memory", type=int, default=20, help="[steps] for --knowledge local")
    ap.add_argument("--sense", type=float, default=None,
                    help="[units] for --knowledge local: learn the targets within this "
                         "distance instead of R1 (what a wider sensing range would give)")
    ap.add_argument("--r3", type=float, default=None,
                    help="[units] communication range R3 instead of the scenario's 5000 "
                         "(for --knowledge local: whose reports and plans a robot hears)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", required=True, help="JSON Lines file (appended, resumable)")
    ap.add_argument("--study", default=STUDY, help="store with acmommt runs and bounds")
    ap.add_argument("--coop", default=COOP, help="store with mpc-coop runs")
    ap.add_argument("--report", action="store_true", help="only print the report")
    args = ap.parse_args(argv)
    error = first_below_one(args, ("runs", "workers", "every"))
    if error:
        print(error, file=sys.stderr)
        return 2
    if min(args.horizon) < 1:
        print(f"--horizon: must be >= 1, got {min(args.horizon)}", file=sys.stderr)
        return 2
    out = Path(args.out)
    if args.report:
        report(done_rows(out), args.study, args.coop)
        return 0
    have = {key(r) for r in done_rows(out)}
    acm = runs_of(args.study, "acmommt")
    tasks = []
    for text in args.points:
        n_r, n_t, radius = parse_point(text)
        point = point_name(n_r, n_t, radius)
        for predict in args.predict:
            for horizon in args.horizon:
                for i in range(args.runs):
                    if (point, i, horizon, args.every, predict, args.knowledge,
                            args.memory, args.sense, args.r3) in have:
                        continue
                    if (point, i) not in acm:
                        print(f"--points: {point} run {i} is not in {args.study}",
                              file=sys.stderr)
                        return 2
                    tasks.append((point, i, int(acm[point, i]["seed"]), n_r, n_t, radius,
                                  horizon, args.every, predict, args.knowledge,
                                  args.memory, args.sense, args.r3))
    append_rows(one, tasks, out, args.workers, lambda row: (
        f"{row['point']} run {row['index']} {row['predict']} H={row['horizon']} "
        f"{row['knowledge']}: A {row['a']:.3f}, {row['seconds']:.0f} s"))
    report(done_rows(out), args.study, args.coop)
    return 0


def key(r: dict[str, Any]) -> tuple[Any, ...]:
    return (r["point"], r["index"], r["horizon"], r["every"], r["predict"],
            r.get("knowledge", "global"), r.get("memory", 20), r.get("sense"), r.get("r3"))


def study_bounds(study: str) -> dict[tuple[str, int], float]:
    """``(point, run_index) -> a_bound`` from the study store's bounds table."""
    store = ResultStore.read(study)
    by_key = {(b["seed"], b["n_robots"], b["n_targets"], b["work_radius"]): b["a_bound"]
              for b in store.rows("bounds")}
    return {k: by_key[r["seed"], r["n_robots"], r["n_targets"], r["work_radius"]]
            for k, r in runs_of(study, "acmommt").items()}


def report(rows: list[dict[str, Any]], study: str, coop: str) -> None:
    """Mean A per variant beside A-CMOMMT and mpc-coop on the same seeds, with the share
    of the A-CMOMMT -> bound gap closed."""
    acm, cop, bnd = runs_of(study, "acmommt"), runs_of(coop, "mpc-coop"), study_bounds(study)
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault(key(r)[:1] + key(r)[2:], []).append(r)
    print("pred: true future or straight lines; know: global, or local with memory mN")
    print("(rXk: learning within X000 units, not R1; cXk: R3 = X000 units, not 5000);")
    print("Δ coop: paired against mpc-coop; closed: share of the acmommt -> bound gap")
    print(f"{'point':<11}{'pred':>9}{'know':>13}{'H':>4}{'n':>3}{'A':>7}{'Δ coop':>16}"
          f"{'closed':>11}{'s/run':>6}")
    for (point, horizon, every, predict, know, mem, sense, r3), rs in sorted(
            groups.items(), key=lambda kv: tuple(str(x) for x in kv[0])):
        ks = [(point, r["index"]) for r in rs]
        base = [acm[k]["a_metric"] for k in ks]
        co = [cop[k]["a_metric"] for k in ks]
        a = [r["a"] for r in rs]
        d = np.subtract(a, co)
        se = d.std(ddof=1) / np.sqrt(d.size) if d.size > 1 else np.nan
        share, err = gap_share(a, base, [bnd[k] for k in ks])
        kn = know if know == "global" else (f"m{mem}" + (f"r{sense / 1000:g}k" if sense else "")
                                            + ("" if r3 is None else f"c{r3 / 1000:g}k"))
        tag = "" if every == 5 else f"/{every}"
        print(f"{point:<11}{predict:>9}{kn:>13}{horizon:>4}{tag}{len(rs):>3}{np.mean(a):7.3f}"
              f"{d.mean():+8.3f} ± {se:.3f}{100 * share:5.0f} ±{100 * err:3.0f}%"
              f"{np.median([r['seconds'] for r in rs]):6.1f}")
    for point in sorted({r["point"] for r in rows}):
        ks = [k for k in acm if k[0] == point and k in cop and any(
            (r["point"], r["index"]) == k for r in rows)]
        share, err = gap_share([cop[k]["a_metric"] for k in ks],
                               [acm[k]["a_metric"] for k in ks], [bnd[k] for k in ks])
        print(f"{point}: acmommt {np.mean([acm[k]['a_metric'] for k in ks]):.3f}, mpc-coop "
              f"{np.mean([cop[k]['a_metric'] for k in ks]):.3f} ({100 * share:.0f} ± "
              f"{100 * err:.0f} %), bound {np.mean([bnd[k] for k in ks]):.3f}, "
              f"{len(ks)} seeds")


if __name__ == "__main__":
    sys.exit(main())
