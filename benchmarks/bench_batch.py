"""Robot-steps per second of the batched simulator core with the ``learned`` policy in the loop.

Two measurements, interleaved in one process so that the ratios are measured on one load
(``docs/rl.md`` quotes them):

``batch`` (default)
    ``--team`` (default 2/8, R_work 20000) with the shipped ``learned`` policy: for each
    ``B`` of ``--batches`` (default 1, 64, 256, 1024, 4096), episodes of ``--steps``
    steps through :func:`cmommt.sim.batch.simulate_batch` (record off, as training runs
    it), against the per-environment loop of today (``simulate`` with the ``learned``
    controller, one episode at a time, ``--loop-episodes`` of them).  ``--repeats``
    rounds, each round every ``B`` once and the loop once; prints robot-steps/s per
    round (median, min, max) and the ratio of the medians to the loop's.
``train``
    One CMA-ES generation's scoring as ``cmommt train`` runs it (16 candidates x 6
    episodes of the default configuration's generation 0, teams 2/8, 3/3, 5/20,
    ``--steps`` steps): the
    trainer's ``rollout = "batch"`` against ``"simulate"``, environment steps per second
    (an environment step is one step of one team).

Run as ``python benchmarks/bench_batch.py [batch|train]`` on one core (the script sets
the BLAS thread count to 1 before numpy loads; run it under ``taskset -c 0`` to pin it);
``--json FILE`` writes the numbers.  The machine's load average is printed before and
after: read the rates with it.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from cmommt.config import Scenario  # noqa: E402
from cmommt.controllers.learned import (LearnedController, Policy, batch_policy,  # noqa: E402
                                        policy_from_file)
from cmommt.experiments.definitions import parse_team  # noqa: E402
from cmommt.sim.batch import simulate_batch  # noqa: E402
from cmommt.sim.simulator import simulate  # noqa: E402
from cmommt.training.config import TrainConfig  # noqa: E402
from cmommt.training.trainer import episode_metrics  # noqa: E402


def load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f} on {os.cpu_count()} CPUs"


def batch_rate(sc: Scenario, policy: Policy, n_batch: int) -> tuple[float, float, float]:
    """Robot-steps per second of wall time and of this process's CPU time of one
    batched run of ``n_batch`` episodes (seeds 0..B-1), set-up included, and the share
    of the wall time spent in the policy (encoding the views and the networks)."""
    act = batch_policy(policy)
    in_policy = 0.0

    def timed(views: Any) -> np.ndarray:
        nonlocal in_policy
        p0 = time.perf_counter()
        u = act(views)
        in_policy += time.perf_counter() - p0
        return u

    t0, c0 = time.perf_counter(), time.process_time()
    scs = [sc.replace(seed=s) for s in range(n_batch)]
    simulate_batch(scs, timed, record=False)
    wall = time.perf_counter() - t0
    work = n_batch * sc.n_robots * sc.steps
    return work / wall, work / (time.process_time() - c0), in_policy / wall


def loop_rate(sc: Scenario, policy: Policy, episodes: int) -> tuple[float, float, float]:
    """The same for ``episodes`` runs of ``simulate``, one after another (the policy's
    share from ``RunResult.controller_time``)."""
    t0, c0 = time.perf_counter(), time.process_time()
    ctrl = 0.0
    for s in range(episodes):
        ctrl += simulate(sc.replace(seed=s), LearnedController(policy=policy)).controller_time
    wall = time.perf_counter() - t0
    work = episodes * sc.n_robots * sc.steps
    return work / wall, work / (time.process_time() - c0), ctrl / wall


def bench_batch(args: argparse.Namespace) -> dict[str, Any]:
    n_r, n_t = parse_team(args.team)
    sc = Scenario(n_robots=n_r, n_targets=n_t, work_radius=args.work_radius, steps=args.steps)
    policy = policy_from_file(None)
    rates: dict[str, list[float]] = {str(b): [] for b in args.batches}
    rates["loop"] = []
    cpu: dict[str, list[float]] = {key: [] for key in rates}
    share: dict[str, list[float]] = {key: [] for key in rates}
    for _ in range(args.repeats):
        for key, fn in [("loop", lambda: loop_rate(sc, policy, args.loop_episodes))] + [
                (str(b), lambda b=b: batch_rate(sc, policy, b)) for b in args.batches]:
            wall_rate, cpu_rate, policy_share = fn()
            rates[key].append(wall_rate)
            cpu[key].append(cpu_rate)
            share[key].append(policy_share)
    base = statistics.median(rates["loop"])
    print(f"{n_r}/{n_t}, R_work {args.work_radius:g}, {args.steps} steps, learned policy, "
          f"{args.repeats} rounds; robot-steps/s of wall time (median, min, max, ratio "
          f"of medians to the loop's), of CPU time (median) and the policy's share of "
          f"the wall time (median)")
    print(f"{'B':>6} {'median':>10} {'min':>10} {'max':>10} {'x loop':>7} {'CPU':>10} "
          f"{'policy':>7}")
    for key, values in rates.items():
        med = statistics.median(values)
        print(f"{key:>6} {med:>10,.0f} {min(values):>10,.0f} {max(values):>10,.0f} "
              f"{med / base:>7.1f} {statistics.median(cpu[key]):>10,.0f} "
              f"{statistics.median(share[key]):>7.0%}")
    return {"team": args.team, "work_radius": args.work_radius, "steps": args.steps,
            "rates": rates, "cpu_rates": cpu, "policy_share": share}


def bench_train(args: argparse.Namespace) -> dict[str, Any]:
    cfg = TrainConfig(steps=args.steps)
    eps = cfg.training_episodes(0)
    rng = np.random.default_rng(0)
    pols = [Policy(cfg.policy, cfg.sigma0 * rng.standard_normal(cfg.policy.n_params))
            for _ in range(cfg.popsize)]
    steps = cfg.popsize * sum(sc.steps for sc in eps)
    rates: dict[str, list[float]] = {"batch": [], "simulate": []}
    for _ in range(args.repeats):
        for rollout in rates:
            t0 = time.perf_counter()
            episode_metrics(pols, eps, rollout)
            rates[rollout].append(steps / (time.perf_counter() - t0))
    print(f"one generation's scoring: {cfg.popsize} candidates x {cfg.episodes} episodes "
          f"({steps:,} environment steps), {args.repeats} rounds")
    for rollout, values in rates.items():
        print(f"{rollout:>9}: median {statistics.median(values):>9,.0f} env steps/s "
              f"(min {min(values):,.0f}, max {max(values):,.0f})")
    print(f"ratio of the medians: {statistics.median(rates['batch']) / statistics.median(rates['simulate']):.1f}")
    return {"rates": rates, "env_steps": steps}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("what", nargs="?", default="batch", choices=("batch", "train"))
    ap.add_argument("--team", default="2/8", help="n_R/n_T (default 2/8)")
    ap.add_argument("--work-radius", type=float, default=20000.0, help="R_work (default 20000)")
    ap.add_argument("--steps", type=int, default=200, help="steps per episode (default 200)")
    ap.add_argument("--batches", type=lambda s: [int(x) for x in s.split(",")],
                    default=[1, 64, 256, 1024, 4096], help="batch sizes B (default "
                    "1,64,256,1024,4096)")
    ap.add_argument("--loop-episodes", type=int, default=8,
                    help="episodes of the per-environment loop per round (default 8)")
    ap.add_argument("--repeats", type=int, default=3, help="rounds (default 3)")
    ap.add_argument("--json", default=None, help="write the numbers to this file")
    args = ap.parse_args(argv)
    print(load())
    out = bench_batch(args) if args.what == "batch" else bench_train(args)
    print(load())
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
