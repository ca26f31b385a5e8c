"""Per-call solve time and A-metric of controller variants in closed-loop runs, paired.

Each variant is a controller with parameter overrides; run ``i`` of every variant uses the
same scenario seed, and the variants of one seed run one after another (interleaved), so
load from other processes hits them alike.  Prints, per point and variant, the mean
A-metric, the mean paired difference against the first variant, the wall time per run and
the median/p90/p99/max of all solver calls together; "solve s" is the median over runs of
the run's summed per-call solve times (state writing plus the solver: the part of s/run
that fewer or cheaper MILP calls would save).

Usage::

    python -m benchmarks.bench_runs --points 2x8 5x20 --runs 8 \\
        --variants mpc mpc:solver_tuning=true mpc:solver_tuning=true,warm_start=true
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from cmommt.analysis.bound import scenario_bound
from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.experiments.report import gap_share
from cmommt.experiments.seeding import run_seed
from cmommt.sim.simulator import simulate


def parse_variant(text: str) -> tuple[str, str, dict]:
    ctrl, _, rest = text.partition(":")
    params = {}
    for item in filter(None, rest.split(",")):
        key, _, value = item.partition("=")
        params[key] = json.loads(value)
    return text, ctrl, params


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--points", nargs="+", default=["2x8", "5x20"], help="NRxNT ...")
    ap.add_argument("--work-radius", type=float, default=20000.0)
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0, help="base seed (run i: run_seed(seed, i))")
    ap.add_argument("--variants", nargs="+", required=True,
                    help="CONTROLLER[:key=json,key=json] ...; the first is the reference")
    ap.add_argument("--json", help="also write every run's numbers to this JSON file")
    ap.add_argument("--bound", action="store_true",
                    help="also compute each seed's static bound (docs/bound.md) and print the "
                         "share of the acmommt -> bound gap each variant closes (needs an "
                         "acmommt variant)")
    args = ap.parse_args(argv)
    variants = [parse_variant(v) for v in args.variants]
    record = []
    for point in args.points:
        nr, nt = (int(x) for x in point.lower().split("x"))
        res: dict[str, dict[str, list]] = {v[0]: {"a": [], "wall": [], "t": [], "hits": []}
                                           for v in variants}
        bounds: list[float] = []
        for i in range(args.runs):
            sc = Scenario(n_robots=nr, n_targets=nt, work_radius=args.work_radius,
                          steps=args.steps, seed=run_seed(args.seed, i))
            if args.bound:
                bounds.append(scenario_bound(sc).a_bound)
            for name, ctrl, params in variants:
                t0 = time.perf_counter()
                r = simulate(sc, make_controller(ctrl, params))
                wall = time.perf_counter() - t0
                st = r.solve_times[np.isfinite(r.solve_times)] if r.solve_times is not None \
                    else np.zeros(0)
                hits = int(np.count_nonzero(r.solver_status == "time_limit")) \
                    if r.solver_status is not None else 0
                res[name]["a"].append(r.a_metric)
                res[name]["wall"].append(wall)
                res[name]["t"].append(st)
                res[name]["hits"].append(hits)
                record.append({"point": point, "run": i, "variant": name, "a": r.a_metric,
                               "wall": wall, "solve": float(st.sum()), "calls": int(st.size),
                               "hits": hits,
                               "median": float(np.median(st)) if st.size else None,
                               "p99": float(np.percentile(st, 99)) if st.size else None})
            print(f"  {point} run {i + 1}/{args.runs}", file=sys.stderr, flush=True)
        ref = np.asarray(res[variants[0][0]]["a"])
        print(f"\n{point}, R_work {args.work_radius:g}, {args.runs} paired runs, "
              f"T = {args.steps}\n")
        print("| variant | A | Δ A vs first | s/run | solve s | calls | med ms | p90 | p99 "
              "| max | hits |")
        print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for name, _, _ in variants:
            a = np.asarray(res[name]["a"])
            d = a - ref
            se = d.std(ddof=1) / np.sqrt(d.size) if d.size > 1 else 0.0
            t = np.concatenate(res[name]["t"]) * 1e3
            # A controller without solver calls (A-CMOMMT) has no per-call times.
            times = (f"{np.median(t):.1f} | {np.percentile(t, 90):.1f} "
                     f"| {np.percentile(t, 99):.0f} | {t.max():.0f}") if t.size else "- | - | - | -"
            print(f"| {name} | {a.mean():.3f} | {d.mean():+.3f} ± {se:.3f} "
                  f"| {np.median(res[name]['wall']):.2f} "
                  f"| {np.median([x.sum() for x in res[name]['t']]):.1f} "
                  f"| {t.size} | {times} | {sum(res[name]['hits'])} |")
        if args.bound:
            print(f"\nstatic bound {np.mean(bounds):.3f}; share of the acmommt -> bound gap "
                  "closed (± delta-method s.e.):")
            if "acmommt" not in res:
                print("  (none: no acmommt variant to measure the gap from)")
            for name, _, _ in variants if "acmommt" in res else ():
                share, se = gap_share(res[name]["a"], res["acmommt"]["a"], bounds)
                print(f"  {name}: {100 * share:+.0f} ± {100 * se:.0f} %")
            for row in record:
                if row["point"] == point:
                    row["bound"] = bounds[row["run"]]
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(record, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
