"""Run registered controllers as policies through the PettingZoo environment.

For each controller, one episode runs through :class:`cmommt.rl.CmommtParallelEnv`
(the policy is the controller, fed the env's local views) and the same scenario and seed
run through :func:`cmommt.sim.simulator.simulate`; the two A-metrics (and the whole
trajectories) must agree to the bit, because the env drives the simulator's own
functions with the same random streams.

    python examples/run_controller_in_env.py            # default scenario, 200 steps
    python examples/run_controller_in_env.py --quick    # small and fast (used by CI)
    python examples/run_controller_in_env.py --save out/   # also write out/<name>.npz

Needs the ``rl`` extra (``pip install 'cmommt[rl]'``).  Exits 1 if a run disagrees.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from cmommt.config import Scenario
from cmommt.controllers import available_controllers, make_controller
from cmommt.rl import CmommtParallelEnv, ControllerPolicy, run_episode
from cmommt.sim.simulator import simulate

#: Controllers to try, in order; those not registered (yet) are reported and skipped.
WANTED = ("random", "acmommt")
ARRAYS = ("robots", "targets", "accelerations", "observed")


def compare(name: str, scenario: Scenario, seed: int, save: Path | None) -> bool:
    t0 = time.perf_counter()
    env_run, mean_reward = run_episode(CmommtParallelEnv(scenario), ControllerPolicy(name),
                                       seed=seed)
    t_env = time.perf_counter() - t0
    t0 = time.perf_counter()
    sim_run = simulate(scenario.replace(seed=seed), make_controller(name))
    t_sim = time.perf_counter() - t0
    same = env_run.a_metric == sim_run.a_metric and all(
        np.array_equal(getattr(env_run, k), getattr(sim_run, k)) for k in ARRAYS)
    print(f"{name:10s} A(env)={env_run.a_metric:.6f} A(simulate)={sim_run.a_metric:.6f} "
          f"mean reward={mean_reward:.6f}  env {t_env:.2f}s / simulate {t_sim:.2f}s  "
          f"{'identical' if same else 'MISMATCH'}")
    if save is not None:
        save.mkdir(parents=True, exist_ok=True)
        env_run.save(save / f"{name}.npz")
    return same


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small scenario (40 steps)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--save", type=Path, default=None, metavar="DIR",
                    help="write each env run as DIR/<controller>.npz")
    args = ap.parse_args(argv)

    scenario = Scenario(steps=40, n_robots=3, n_targets=6) if args.quick else Scenario()
    registered = set(available_controllers())
    ok = True
    for name in WANTED:
        if name not in registered:
            print(f"{name:10s} not registered; skipped")
            continue
        ok &= compare(name, scenario, args.seed, args.save)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
