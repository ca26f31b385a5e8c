"""The ``lattice`` controller on the study's large areas, paired with the stored runs.

Run ``i`` of a point uses ``run_seed(BASE, i)`` (``--base 0``: the study's seeds, paired
with the A-CMOMMT and mpc-coop runs and the bounds of ``benchmarks/results/study``;
another base: tuning seeds, with no stored pairs).  ``--knowledge`` sets the scenario's
rule, ``--sensing`` its R2 and ``--r3`` its R3 (``sensing`` with 5000 and 1e9 stands
for "detection 5000 and team-wide hearing").  ``--controller mpc-coop`` runs mpc-coop
on the same seeds in the same invocation (the cost comparison).  Each finished run is
appended to ``--out`` (JSON Lines; an interrupted run resumes); the report prints the
mean A, the paired difference against the stored mpc-coop, the share of the A-CMOMMT ->
bound gap closed, and the median seconds per run and per robot-step.

Usage::

    python benchmarks/lattice_study.py --points 2x8@20000 --runs 16 \\
        --out benchmarks/results/lattice/study.jsonl
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.experiments.definitions import parse_point, point_name
from cmommt.experiments.report import gap_share
from cmommt.experiments.seeding import run_seed
from cmommt.sim.simulator import simulate

from benchmarks.clairvoyant import STUDY, append_rows, done_rows, first_below_one, runs_of
from benchmarks.foresight_dp import study_bounds


def one(task: tuple[Any, ...]) -> dict[str, Any]:
    point, index, base, n_r, n_t, radius, knowledge, sensing, r3, controller, params = task
    extra: dict[str, Any] = {}
    if sensing is not None:
        extra["sensing_range"] = sensing
    if r3 is not None:
        extra["communication_range"] = r3
    seed = run_seed(base, index)
    sc = Scenario(n_robots=n_r, n_targets=n_t, work_radius=radius, steps=200, seed=seed,
                  knowledge=knowledge, **extra)
    t0 = time.perf_counter()
    run = simulate(sc, make_controller(controller, params))
    seconds = time.perf_counter() - t0
    return {"point": point, "index": index, "base": base, "seed": seed,
            "knowledge": knowledge, "sensing": sensing, "r3": r3, "controller": controller,
            "params": params, "a": run.a_metric, "seconds": seconds,
            "load": os.getloadavg()[0]}


def per_run(r: dict[str, Any]) -> int:
    """Robot-steps of a run (200 steps)."""
    return int(r["point"].split("x")[0]) * 200


def key(r: dict[str, Any]) -> tuple[Any, ...]:
    return (r["point"], r["index"], r["base"], r["knowledge"], r["sensing"], r["r3"],
            r["controller"], json.dumps(r["params"], sort_keys=True))


def report(rows: list[dict[str, Any]], study: str) -> None:
    """Mean A per variant; on the study's seeds paired with the stored runs."""
    acm, cop, bnd = runs_of(study, "acmommt"), runs_of(study, "mpc-coop"), study_bounds(study)
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault(key(r)[:1] + key(r)[2:], []).append(r)
    print("know: rule/R2/R3; Δ coop: paired against the stored mpc-coop (seed-4.2);")
    print("closed: share of the stored acmommt -> bound gap; s/run median, ms/rs per robot-step;")
    print("load: mean 1-minute load average of the machine at the end of the runs")
    print(f"{'point':<11}{'ctrl':>9}{'know':>17}{'n':>3}{'A':>7}{'Δ coop':>16}"
          f"{'closed':>11}{'s/run':>7}{'ms/rs':>6}{'load':>5}")
    for (point, base, know, sensing, r3, ctrl, params), rs in sorted(
            groups.items(), key=lambda kv: tuple(str(x) for x in kv[0])):
        a = [r["a"] for r in rs]
        kn = know + ("" if sensing is None else f"/{sensing:g}") + \
            ("" if r3 is None else f"/{r3:g}")
        name = ctrl if params == "{}" else ctrl + "*"
        d_text, share_text = f"{'(base ' + str(base) + ')':>16}", f"{'':>11}"
        ks = [(point, r["index"]) for r in rs]
        if base == 0 and all(k in acm and k in cop for k in ks):
            d = np.subtract(a, [cop[k]["a_metric"] for k in ks])
            se = d.std(ddof=1) / np.sqrt(d.size) if d.size > 1 else np.nan
            share, err = gap_share(a, [acm[k]["a_metric"] for k in ks], [bnd[k] for k in ks])
            d_text = f"{d.mean():+8.3f} ± {se:.3f}"
            share_text = f"{100 * share:5.0f} ±{100 * err:3.0f}%"
        print(f"{point:<11}{name:>9}{kn:>17}{len(rs):>3}{np.mean(a):7.3f}{d_text}"
              f"{share_text}{np.median([r['seconds'] for r in rs]):7.1f}"
              f"{1e3 * np.median([r['seconds'] / per_run(r) for r in rs]):6.1f}"
              f"{np.mean([r['load'] for r in rs]):5.1f}")
        if params != "{}":
            print(f"{'':<11}* {params}")
    for point in sorted({r["point"] for r in rows if r["base"] == 0}):
        ks = sorted({(point, r["index"]) for r in rows if r["point"] == point and r["base"] == 0})
        if not all(k in acm and k in cop for k in ks):
            continue
        share, err = gap_share([cop[k]["a_metric"] for k in ks],
                               [acm[k]["a_metric"] for k in ks], [bnd[k] for k in ks])
        print(f"{point}: stored acmommt {np.mean([acm[k]['a_metric'] for k in ks]):.3f}, "
              f"mpc-coop {np.mean([cop[k]['a_metric'] for k in ks]):.3f} "
              f"({100 * share:.0f} ± {100 * err:.0f} %), bound "
              f"{np.mean([bnd[k] for k in ks]):.3f}, {len(ks)} seeds")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--points", nargs="+", default=["2x8@20000"], help="NRxNT@RWORK ...")
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--first", type=int, default=0, help="first run index")
    ap.add_argument("--base", type=int, default=0, help="base seed (0: the study's)")
    ap.add_argument("--knowledge", choices=("seed-4.2", "sensing", "global"),
                    default="seed-4.2")
    ap.add_argument("--sensing", type=float, default=None, help="[units] R2")
    ap.add_argument("--r3", type=float, default=None, help="[units] R3")
    ap.add_argument("--controller", default="lattice")
    ap.add_argument("--param", action="append", default=[], metavar="NAME=JSON")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", required=True, help="JSON Lines file (appended, resumable)")
    ap.add_argument("--study", default=STUDY, help="store with acmommt/mpc-coop and bounds")
    ap.add_argument("--report", action="store_true", help="only print the report")
    args = ap.parse_args(argv)
    error = first_below_one(args, ("runs", "workers"))
    if error:
        print(error, file=sys.stderr)
        return 2
    out = Path(args.out)
    if args.report:
        report(done_rows(out), args.study)
        return 0
    params: dict[str, Any] = {}
    for text in args.param:
        name, eq, value = text.partition("=")
        if not eq:
            print(f"--param: must be NAME=VALUE, got {text!r}", file=sys.stderr)
            return 2
        params[name] = json.loads(value)
    have = {key(r) for r in done_rows(out)}
    tasks = []
    for text in args.points:
        n_r, n_t, radius = parse_point(text)
        point = point_name(n_r, n_t, radius)
        for i in range(args.first, args.first + args.runs):
            task = (point, i, args.base, n_r, n_t, radius, args.knowledge, args.sensing,
                    args.r3, args.controller, params)
            row = {"point": point, "index": i, "base": args.base, "knowledge": args.knowledge,
                   "sensing": args.sensing, "r3": args.r3, "controller": args.controller,
                   "params": params}
            if key(row) not in have:
                tasks.append(task)
    append_rows(one, tasks, out, args.workers, lambda row: (
        f"{row['point']} run {row['index']} {row['controller']} {row['knowledge']}: "
        f"A {row['a']:.3f}, {row['seconds']:.0f} s"))
    report(done_rows(out), args.study)
    return 0


if __name__ == "__main__":
    sys.exit(main())
