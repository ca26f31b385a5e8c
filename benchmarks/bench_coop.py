"""``mpc-coop``'s cost per robot-step as the team grows (``docs/scale.md``, issue 32).

Two measurements, each in one process so that the ratios share one machine load:

``teams`` (default)
    Runs of ``mpc-coop`` at each ``--teams`` entry (the seed's target density:
    n_T = 4 n_R, R_work = 20000 sqrt(n_T / 8)) for ``--steps`` steps and ``--seeds``
    seeds, the teams interleaved seed by seed, for each ``--variant`` (a JSON table of
    parameters over the defaults; ``--variant '{"group_candidates": null}'`` is the
    group choice over every candidate, as before issue 32).  Prints, per team and
    variant, the median over seeds of the wall, controller and process CPU time per
    robot-step, the ratio of the CPU time to the first team's (the process's CPU time
    depends less on a shared machine's load than its wall time), the mean A-metric, the
    share of robot-steps that reused a plan instead of solving, and the solves cut.
``long``
    One run of ``--long`` (default 100/400) against one of ``--short`` (default 10/40),
    both for ``--steps`` steps: the wall time of each run and their ratio.  With
    ``--baseline-src DIR`` the short run uses the ``cmommt`` of ``DIR`` (another
    commit's ``src``), in a child process, right before the long one; the first
    ``--variant`` applies to the long run only.
``group``
    One robot's group choice (:func:`~cmommt.controllers.coop_group.best_group`) alone,
    on crowded scenes of ``--sizes`` candidates, over every candidate and with the limit
    of 20: process CPU time per call.

Every solve has a budget of ``--time-limit`` seconds (30 by default: large, so a loaded
machine cuts no solve and the runs stay those of an idle one).  Run as
``python -m benchmarks.bench_coop [teams|long]`` from the repository root; ``--json
FILE`` writes the numbers.  Read the load (printed) with the times.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from typing import Any

import numpy as np

from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.controllers.coop_group import best_group
from cmommt.experiments.definitions import parse_team, seed_density_radius
from cmommt.sim.simulator import simulate


def run(team: str, steps: int, seed: int, params: dict[str, Any]) -> dict[str, float]:
    """One run of ``mpc-coop`` at ``team`` (seed density): its times per robot-step."""
    n_r, n_t = parse_team(team)
    sc = Scenario(n_robots=n_r, n_targets=n_t, steps=steps, seed=seed,
                  work_radius=seed_density_radius(n_t))
    ctrl = make_controller("mpc-coop", params)
    cpu = time.process_time()
    res = simulate(sc, ctrl)
    cpu = time.process_time() - cpu
    rs = res.steps * res.n_robots
    reuse = float(np.mean(np.asarray(res.roles) == "reuse"))
    return {"wall": 1e3 * res.wall_time / rs, "ctrl": 1e3 * res.controller_time / rs,
            "reuse": reuse,
            "cpu": 1e3 * cpu / rs, "a": res.a_metric, "run_s": res.wall_time,
            "time_limit_hits": int(np.count_nonzero(np.asarray(res.solver_status) == "time_limit"))}


def bench_teams(args: argparse.Namespace) -> dict[str, Any]:
    teams = args.teams.split(",")
    variants = [json.loads(v) for v in args.variant] or [{}]
    rows: dict[str, list[dict[str, float]]] = {}
    for seed in range(args.seed, args.seed + args.seeds):
        for team in teams:
            for i, v in enumerate(variants):
                params = {"time_limit": args.time_limit, **v}
                rows.setdefault(f"{i} {team}", []).append(run(team, args.steps, seed, params))
    print(f"mpc-coop, {args.steps} steps, seeds {args.seed}..{args.seed + args.seeds - 1}, "
          f"load {args.load:.2f} before; ms per robot-step, median over seeds")
    print(f"  {'variant':<8} {'team':<9} {'wall':>7} {'ctrl':>7} {'cpu':>7} "
          f"{'cpu x1':>8} {'A':>7} {'reuse':>6} {'cut':>4}")
    out: dict[str, Any] = {"variants": variants, "rows": {}}
    for i in range(len(variants)):
        base = None
        for team in teams:
            r = rows[f"{i} {team}"]
            med = {k: float(np.median([x[k] for x in r])) for k in ("wall", "ctrl", "cpu")}
            base = base if base is not None else med["cpu"]
            a = float(np.mean([x["a"] for x in r]))
            cut = sum(int(x["time_limit_hits"]) for x in r)
            reuse = float(np.mean([x["reuse"] for x in r]))
            out["rows"][f"{i} {team}"] = {**med, "ratio": med["cpu"] / base, "a_metric": a,
                                          "a_runs": [x["a"] for x in r],
                                          "time_limit_hits": cut, "reuse": reuse}
            print(f"  {i:<8} {team:<9} {med['wall']:7.2f} {med['ctrl']:7.2f} "
                  f"{med['cpu']:7.2f} {med['cpu'] / base:8.2f} {a:7.4f} {reuse:6.1%} {cut:4d}")
    for i, v in enumerate(variants):
        print(f"  variant {i}: {json.dumps(v) if v else 'defaults'}")
    return out


def run_elsewhere(src: str, team: str, steps: int, seed: int,
                  params: dict[str, Any]) -> dict[str, float]:
    """:func:`run` in a child process that imports ``cmommt`` from ``src`` (another
    checkout's ``src`` folder, e.g. ``git archive`` of an earlier commit)."""
    code = ("import json, sys; from benchmarks.bench_coop import run; "
            "print(json.dumps(run(*json.loads(sys.argv[1]))))")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([src, os.getcwd()])}
    done = subprocess.run([sys.executable, "-c", code, json.dumps([team, steps, seed, params])],
                          env=env, check=True, capture_output=True, text=True)
    return json.loads(done.stdout.splitlines()[-1])


def bench_long(args: argparse.Namespace) -> dict[str, Any]:
    params = {"time_limit": args.time_limit}
    short = (run(args.short, args.steps, args.seed, params) if args.baseline_src is None
             else run_elsewhere(args.baseline_src, args.short, args.steps, args.seed, params))
    extra = json.loads(args.variant[0]) if args.variant else {}
    long_ = run(args.long, args.steps, args.seed, {**params, **extra})
    print(f"mpc-coop, {args.steps} steps, seed {args.seed}, load {args.load:.2f} before"
          + (f"; {args.short} with {args.baseline_src}" if args.baseline_src else ""))
    for team, r in ((args.short, short), (args.long, long_)):
        print(f"  {team:<9} run {r['run_s']:8.1f} s wall, {r['wall']:6.2f} ms per robot-step, "
              f"A {r['a']:.4f}, {r['time_limit_hits']} solves cut")
    print(f"  {args.long} / {args.short} run time: {long_['run_s'] / short['run_s']:.2f}")
    return {"short": short, "long": long_, "ratio": long_["run_s"] / short["run_s"]}


def bench_group(args: argparse.Namespace) -> dict[str, Any]:
    """One robot's group choice alone on a crowded scene of n candidates (the seed's start:
    every target in a square of side 1000 around the robot), with and without the limit."""
    sc = Scenario()
    rng = np.random.default_rng(args.seed)
    radius = sc.observation_range * float(np.cos(np.pi / 8))  # the in-model R1 of mpc-coop
    out: dict[str, Any] = {}
    print(f"best_group, {args.group_steps}-step lookahead, load {args.load:.2f} before; "
          f"ms per call (median of {args.repeats})")
    print(f"  {'candidates':>10} {'all':>10} {'limit 20':>10}")
    for n in (int(x) for x in args.sizes.split(",")):
        states = np.column_stack([rng.uniform(-500.0, 500.0, (n, 2)),
                                  rng.uniform(-100.0, 100.0, (n, 2))])
        eligible = np.ones(n, dtype=bool)
        row = {}
        for name, limit in (("all", None), ("limit 20", 20)):
            ms = []
            for _ in range(args.repeats):
                t0 = time.process_time()
                best_group(states, eligible, np.zeros(2), args.group_steps, radius, sc.dt,
                           sc.robot_max_speed, limit=limit)
                ms.append(1e3 * (time.process_time() - t0))
            row[name] = float(np.median(ms))
        out[str(n)] = row
        print(f"  {n:>10} {row['all']:10.2f} {row['limit 20']:10.2f}")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", nargs="?", choices=("teams", "long", "group"), default="teams")
    ap.add_argument("--teams", default="5/20,10/40,40/160,128/512")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--variant", action="append", default=[], metavar="JSON",
                    help="parameters over the defaults (repeatable; long: the first, for "
                         "the long run only); none: the defaults")
    ap.add_argument("--short", default="10/40")
    ap.add_argument("--long", default="100/400")
    ap.add_argument("--baseline-src", metavar="DIR",
                    help="long: run --short with the cmommt of DIR (e.g. an earlier commit)")
    ap.add_argument("--time-limit", type=float, default=30.0,
                    help="per-solve budget [s]; large so a loaded machine cuts no solve")
    ap.add_argument("--sizes", default="20,40,80,160",
                    help="group: candidate counts")
    ap.add_argument("--group-steps", type=int, default=30, help="group: lookahead [steps]")
    ap.add_argument("--repeats", type=int, default=3, help="group: calls per size")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    args.load = os.getloadavg()[0]
    out = {"teams": bench_teams, "long": bench_long, "group": bench_group}[args.mode](args)
    out["load_before"], out["load_after"] = args.load, os.getloadavg()[0]
    print(f"  load after {out['load_after']:.2f} (2 cores)")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=2, sort_keys=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
