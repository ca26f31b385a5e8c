"""Per-call time of ``cmommt solve`` with its defaults against CPLEX CE, in one run.

Run as a script (the command of docs/results/bench_solve.md, "cmommt solve defaults")::

    python -m benchmarks.solve_defaults --states 200 --seed 1

One ``cmommt solve`` process answers every request of one JSON Lines stream: per state
(the seeded mid-run states of :func:`bench_solve.random_states` for the seed's plain
``n_R/n_T/N`` model; seed 1 is held out, the formulation and settings were chosen on
seed 0), one request per row below, interleaved state by state so that load from other
processes hits every row alike.  The time is the answer's ``solve_time_s`` (writing the
state into the cached session plus solving: what a caller waits for per call after the
first).  Rows:

* ``default``: ``{}``, what ``cmommt solve`` does when told nothing (HiGHS, the fast exact
  path: the four exact speed-ups and the tuned settings);
* ``seed``: ``{"preset": "seed"}``, HiGHS on the seed's plain model;
* ``cplex plain-fit``: CPLEX on the plain model minus the rows that never bind
  (``drop_nonbinding_rows``, the same optimum): CPLEX CE refuses the plain 3/3/5 model
  (1104 rows, over its 1000), and this is the closest it takes;
* ``cplex default``: CPLEX with ``cmommt solve``'s default strategy.

Every answer's objective is compared with the ``seed`` row's on the same state.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

ROWS: dict[str, dict[str, object]] = {
    "default": {},
    "seed": {"preset": "seed"},
    "cplex plain-fit": {"backend": "cplex", "preset": "seed", "drop_nonbinding_rows": True},
    "cplex default": {"backend": "cplex"},
}


def requests(n_robots: int, n_targets: int, horizon: int, count: int, seed: int,
             gap: float) -> list[dict[str, object]]:
    """One request per (state, row), state-major."""
    from benchmarks.bench_solve import random_states

    out = []
    for i, st in enumerate(random_states(n_robots, n_targets, horizon, count, seed)):
        for name, solver in ROWS.items():
            out.append({"id": [i, name], "robots": st.robots.tolist(),
                        "targets": st.targets.tolist(), "horizon": horizon,
                        "solver": {**solver, "mip_rel_gap": gap}})
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--states", type=int, default=200)
    ap.add_argument("--size", default="3x3x5", help="NRxNTxN (default 3x3x5)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--gap", type=float, default=1e-4)
    args = ap.parse_args(argv)
    nr, nt, n = (int(x) for x in args.size.split("x"))
    reqs = requests(nr, nt, n, args.states, args.seed, args.gap)
    text = "".join(json.dumps(r) + "\n" for r in reqs)
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "cmommt", "solve", "-"], input=text,
                          capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    answers = [json.loads(line) for line in proc.stdout.splitlines()]
    times: dict[str, list[float]] = {name: [] for name in ROWS}
    objective: dict[tuple[int, str], float | None] = {}
    status: dict[str, dict[str, int]] = {name: {} for name in ROWS}
    for a in answers:
        i, name = a["id"]
        status[name][a["status"]] = status[name].get(a["status"], 0) + 1
        if a["status"] in ("optimal", "time_limit"):
            times[name].append(a["solve_time_s"])
        objective[(i, name)] = a.get("objective")
    ref = {i: objective.get((i, "seed")) for i in range(args.states)}
    ref_med = float(np.median(times["cplex plain-fit"])) if times["cplex plain-fit"] else None
    print(f"{args.size}, {args.states} states (seed {args.seed}), gap {args.gap:g}, one "
          f"`cmommt solve` process, {wall:.0f} s wall, load {load:.1f} at the start, "
          f"{os.getloadavg()[0]:.1f} at the end\n")
    print("| row | med ms | p90 | p99 | max | x CPLEX plain-fit | obj diff | optimal |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for name in ROWS:
        t = np.asarray(times[name]) * 1e3
        opt = status[name].get("optimal", 0)
        if t.size == 0:
            print(f"| {name} | - | - | - | - | - | - | {opt} |")
            continue
        diffs = []
        for i in range(args.states):
            got, want = objective.get((i, name)), ref[i]
            if got is not None and want is not None:
                diffs.append(abs(got - want) / max(1.0, abs(want)))
        ratio = f"{np.median(t) / (ref_med * 1e3):.2f}" if ref_med else "-"
        print(f"| {name} | {np.median(t):.1f} | {np.percentile(t, 90):.1f} | "
              f"{np.percentile(t, 99):.1f} | {t.max():.1f} | {ratio} | "
              f"{max(diffs, default=float('nan')):.0e} | {opt} |")
    return 0 if proc.returncode in (0, 2) else proc.returncode


if __name__ == "__main__":
    raise SystemExit(main())
