"""What foresight of the targets' turns would be worth to ``mpc-coop`` (docs/mpc_coop.md).

Target motion does not depend on the robots, so a first run of a seed records every
target's true path.  The oracle variant is ``mpc-coop`` whose group choice
(:meth:`~cmommt.controllers.mpc_coop.CoopMPC.choose_group`) sees each candidate at its
true position now, moving along the chord to its true position ``H`` steps ahead,
instead of straight on from its measured velocity; everything else (knowledge rule,
messages, MILP, the velocities in the model) is unchanged.  So the difference to plain
``mpc-coop`` on the same seeds is what knowing where the targets will be after their
next turns buys the choice of which targets to hold, an upper estimate for any better
prediction of the random target model.  Prints A and the paired difference per point,
with the static bound and the share of the A-CMOMMT -> bound gap.

Usage::

    python -m benchmarks.foresight_oracle --points 2x8@20000 5x20@20000 --runs 16 \\
        --seed 1000 --horizons 10 30

With ``--knowledge global`` every robot also knows every target now (the oracle rule of
``cmommt.sim.views``): foresight and full present knowledge together.  With ``--oracle
path`` the group choice follows the true paths step by step instead of their chords
(:func:`path_group`: a disc between two targets' true positions at every step); with
``--oracle central`` every robot's group comes from one greedy assignment of such discs
over all robots and targets (:func:`central_groups`), which also coordinates the team.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np


def path_group(paths: np.ndarray, eligible: np.ndarray, robot: np.ndarray, radius: float,
               dt: float, v_max: float) -> np.ndarray:
    """The group of the best disc that follows the true paths: for every pair of eligible
    targets, the disc centred between their true positions at each step ``k`` of
    ``paths`` (``(K, n, 2)``), counted from the first step the robot can reach it at
    ``v_max``; members are inside for at least half of the counted steps."""
    return path_group_value(paths, eligible, robot, radius, dt, v_max)[0]


def path_group_value(paths: np.ndarray, eligible: np.ndarray, robot: np.ndarray,
                     radius: float, dt: float, v_max: float) -> tuple[np.ndarray, float]:
    """:func:`path_group` and the best disc's value (its counted (target, step) pairs)."""
    members = np.zeros(paths.shape[1], dtype=bool)
    idx = np.flatnonzero(eligible)
    if idx.size == 0:
        return members, 0.0
    sub = paths[:, idx]
    ii, jj = np.triu_indices(idx.size)
    centre = 0.5 * (sub[:, ii] + sub[:, jj])                            # (K, c, 2)
    gap = sub[:, None, :, :] - centre[:, :, None, :]                     # (K, c, m, 2)
    inside = np.einsum("kcmd,kcmd->kcm", gap, gap) <= radius * radius
    k = np.arange(paths.shape[0])[:, None]
    far = np.linalg.norm(centre - robot, axis=2) - radius                # (K, c)
    counted = np.maximum.accumulate(far <= v_max * dt * k, axis=0)       # reached by k
    inside &= counted[:, :, None]
    value = inside.sum(axis=(0, 2))
    best = int(np.argmax(value))
    held = inside[:, best].sum(axis=0) * 2 >= max(int(counted[:, best].sum()), 1)
    if not held.any():
        held[[ii[best], jj[best]]] = True
    members[idx[held]] = True
    return members, float(value[best])


def central_groups(paths: np.ndarray, robots: np.ndarray, radius: float, dt: float,
                   v_max: float) -> list[np.ndarray]:
    """Groups of every robot from one greedy assignment over all targets (true paths
    ``(K, n, 2)``, robot positions ``(n_R, 2)``): the (robot, disc) of the highest value
    first, its members leave the pool, then the next robot, until each has a group."""
    pool = np.ones(paths.shape[1], dtype=bool)
    groups: list[np.ndarray] = [np.zeros(paths.shape[1], dtype=bool)] * len(robots)
    left = list(range(len(robots)))
    while left and pool.any():
        options = [path_group_value(paths, pool, robots[r], radius, dt, v_max) for r in left]
        j = int(np.argmax([v for _, v in options]))
        groups[left[j]] = options[j][0]
        pool &= ~options[j][0]
        del left[j]
    return groups


def foresight_controller(truth: np.ndarray, lookahead: int, kind: str = "chord") -> Any:
    """``mpc-coop`` (defaults) whose group choice sees the true paths ``lookahead`` steps
    ahead: as chords (``"chord"``, :func:`best_group` on them) or step by step
    (``"path"``, :func:`path_group`)."""
    from cmommt.controllers.base import parse_params
    from cmommt.controllers.mpc_coop import CoopMPC, CoopRobot

    class ForesightRobot(CoopRobot):
        team: Any = None  # the oracle team, which holds the central groups of the step

        def choose_group(self, view, cand, eligible):
            sc = self.scenario
            t = view.step
            h = min(lookahead, truth.shape[0] - 1 - t)
            states = cand.states.copy()
            seen = cand.in_view
            if not np.allclose(truth[t, cand.ids[seen], 0:2], cand.states[seen, 0:2]):
                raise RuntimeError("the recorded paths do not match the views")
            if kind.startswith("central"):
                step, groups = self.team._central
                assert step == t
                return np.isin(cand.ids, np.flatnonzero(groups[view.robot])) & eligible
            if kind == "path":
                return path_group(truth[t:t + h + 1, cand.ids, 0:2], eligible,
                                  view.state[0:2], self.model_params.r1_model, sc.dt,
                                  sc.robot_max_speed)
            if h > 0 and cand.ids.size:
                now, later = truth[t, cand.ids, 0:2], truth[t + h, cand.ids, 0:2]
                states[:, 0:2] = now
                states[:, 2:4] = (later - now) / (h * sc.dt)
            group, _ = self._best_group(states, eligible, view.state[0:2])
            return group

    class ForesightCoop(CoopMPC):
        centralized = kind.startswith("central")  # the simulator hands it the true state
        Robot = ForesightRobot
        _central: tuple[int, list[np.ndarray]] = (-1, [])

        def make_robot(self, robot):
            made: Any = super().make_robot(robot)
            made.team = self
            return made

        def compute(self, obs):
            if kind in ("central", "central-straight"):
                sc, t = self.scenario, obs.step
                h = min(lookahead, truth.shape[0] - 1 - t)
                paths = truth[t:t + h + 1, :, 0:2]
                if kind == "central-straight":  # the same, on straight-line predictions
                    now = truth[t]
                    k = np.arange(h + 1)[:, None, None] * sc.dt
                    paths = now[None, :, 0:2] + now[None, :, 2:4] * k
                self._central = (t, central_groups(
                    paths, obs.world.robots[:, 0:2], self.robots[0].model_params.r1_model,
                    sc.dt, sc.robot_max_speed))
            return super().compute(obs)

    return ForesightCoop(parse_params(CoopMPC, {}))


def one_seed(point: str, index: int, base: int, horizons: list[int],
             knowledge: str = "seed-4.2", kind: str = "chord") -> dict[str, Any]:
    from cmommt.analysis.bound import scenario_bound
    from cmommt.config import Scenario
    from cmommt.controllers import make_controller
    from cmommt.experiments.definitions import parse_point
    from cmommt.experiments.seeding import run_seed
    from cmommt.sim.simulator import simulate

    nr, nt, radius = parse_point(point)
    sc = Scenario(n_robots=nr, n_targets=nt, work_radius=radius, seed=run_seed(base, index))
    out: dict[str, Any] = {"point": point, "index": index, "knowledge": knowledge}
    out["acmommt"] = simulate(sc, make_controller("acmommt")).a_metric
    out["bound"] = float(scenario_bound(sc).a_bound)
    sc = dataclasses.replace(sc, knowledge=knowledge)
    ref = simulate(sc, make_controller("mpc-coop"))
    out["coop"] = ref.a_metric
    for h in horizons:
        r = simulate(sc, foresight_controller(ref.targets, h, kind))
        if not np.array_equal(r.targets, ref.targets):
            raise RuntimeError("target paths differ between runs of one seed")
        out[f"oracle{h}"] = r.a_metric
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", nargs="+", default=["2x8@20000", "5x20@20000"])
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--seed", type=int, default=1000, help="base seed (tuning seeds)")
    ap.add_argument("--horizons", type=int, nargs="+", default=[10, 30],
                    help="chord lookahead H [steps] of each oracle variant")
    ap.add_argument("--knowledge", default="seed-4.2",
                    help="knowledge rule of the mpc-coop runs (A-CMOMMT: seed-4.2)")
    ap.add_argument("--oracle", choices=("chord", "path", "central", "central-straight"),
                    default="chord",
                    help="the group choice sees chords of the true paths (best_group on "
                         "them), the paths step by step (path_group), or takes its group "
                         "from one assignment over every robot and target (central_groups; "
                         "central-straight: the same on straight-line predictions)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--json", type=Path, help="also write every seed's A to this file")
    args = ap.parse_args(argv)
    jobs = [(pt, i) for pt in args.points for i in range(args.runs)]
    if args.workers > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(args.workers) as ex:
            rows = list(ex.map(one_seed, *zip(*jobs), [args.seed] * len(jobs),
                               [args.horizons] * len(jobs), [args.knowledge] * len(jobs),
                               [args.oracle] * len(jobs)))
    else:
        rows = [one_seed(pt, i, args.seed, args.horizons, args.knowledge, args.oracle)
                for pt, i in jobs]
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
    print("| point | variant | A | Δ vs mpc-coop | gap closed |")
    print("|---|---|---:|---:|---:|")
    for pt in args.points:
        rs = [r for r in rows if r["point"] == pt]
        ac = np.array([r["acmommt"] for r in rs])
        gap = np.array([r["bound"] for r in rs]).mean() - ac.mean()
        base = np.array([r["coop"] for r in rs])
        for name in ["acmommt", "coop", *[f"oracle{h}" for h in args.horizons]]:
            a = np.array([r[name] for r in rs])
            d = a - base
            delta = "–" if name == "coop" else \
                f"{d.mean():+.4f} ± {d.std(ddof=1) / np.sqrt(d.size):.4f}"
            closed = f"{(a.mean() - ac.mean()) / gap:+.0%}" if gap > 1e-9 else "—"
            label = "mpc-coop" if name == "coop" else \
                name.replace("oracle", {"chord": "oracle"}.get(args.oracle, args.oracle))
            if name != "acmommt" and args.knowledge != "seed-4.2":
                label += f"~{args.knowledge}"
            print(f"| {pt} | {label} | {a.mean():.3f} | {delta} | {closed} |")
        print(f"| {pt} | bound | {ac.mean() + gap:.3f} | | |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
