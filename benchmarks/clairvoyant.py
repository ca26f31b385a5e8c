"""The clairvoyant team (``cmommt.analysis.clairvoyant``) on the study's seeds, resumable.

For every (point, run) of the study store it plans a team that knows every target's
whole future, replays the plan through the simulator (the A-metric must be the planned
one, and no command may be changed by the simulator's limits), and appends one JSON line
to ``--out``; a rerun skips the (point, run) pairs already there.  The report compares,
on the seeds done, A-CMOMMT, ``mpc``, ``mpc-coop``, the clairvoyant team and the static
bound, with the share of the A-CMOMMT -> bound gap each closes.

Usage::

    python -m benchmarks.clairvoyant --points 2x8@20000 5x20@20000 --runs 16 \\
        --out benchmarks/results/coop/clairvoyant.jsonl
    python -m benchmarks.clairvoyant --report --out benchmarks/results/coop/clairvoyant.jsonl
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from cmommt.analysis.bound import scenario_bound
from cmommt.analysis.clairvoyant import replay, scenario_clairvoyant
from cmommt.config import Scenario
from cmommt.experiments.definitions import parse_point, point_name
from cmommt.experiments.report import gap_share
from cmommt.experiments.store import ResultStore

STUDY = "benchmarks/results/study/results.sqlite"
COOP = "benchmarks/results/study_coop_drop/results.sqlite"


def runs_of(store: str, controller: str) -> dict[tuple[str, int], dict[str, Any]]:
    """``(point, run_index) -> row`` of one controller in a study store."""
    rows = ResultStore.read(store).rows("runs", "WHERE controller = ?", (controller,))
    return {(point_name(r["n_robots"], r["n_targets"], r["work_radius"]), r["run_index"]): r
            for r in rows}


def one(task: tuple[str, int, int, int, int, float, int]) -> dict[str, Any]:
    point, index, seed, n_r, n_t, radius, rounds = task
    sc = Scenario(n_robots=n_r, n_targets=n_t, work_radius=radius, steps=200, seed=seed)
    t0 = time.perf_counter()
    res = scenario_clairvoyant(sc, rounds=rounds)
    seconds = time.perf_counter() - t0
    run = replay(sc, res)
    return {"point": point, "index": index, "seed": seed, "a_clairvoyant": res.a_metric,
            "history": list(res.history), "a_replay": run.a_metric,
            "commands_kept": bool(np.array_equal(run.accelerations, res.accelerations)),
            "a_bound": scenario_bound(sc).a_bound, "seconds": seconds, "rounds": rounds}


def first_below_one(args: argparse.Namespace, names: tuple[str, ...]) -> str | None:
    """The error line for the first option of ``names`` below 1, or ``None``."""
    for name in names:
        if getattr(args, name) < 1:
            return f"--{name}: must be >= 1, got {getattr(args, name)}"
    return None


def append_rows(one: Callable[[Any], dict[str, Any]], tasks: list[Any], out: Path,
                workers: int, line: Callable[[dict[str, Any]], str]) -> None:
    """Run ``one`` over ``tasks`` on ``workers`` processes, appending each row to ``out``
    as soon as it is done (so an interrupted run resumes) and printing ``line(row)``."""
    out.parent.mkdir(parents=True, exist_ok=True)
    with multiprocessing.get_context("spawn").Pool(workers) as pool, out.open("a") as fh:
        for row in pool.imap(one, tasks):
            fh.write(json.dumps(row) + "\n")
            fh.flush()
            print(line(row), flush=True)


def done_rows(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def _pct(share: float, err: float) -> str:
    return f"{100 * share:.0f} %" if np.isnan(err) else f"{100 * share:.0f} ± {100 * err:.0f} %"


def report(rows: list[dict[str, Any]], study: str, coop: str) -> None:
    acm, mpc, cop = runs_of(study, "acmommt"), runs_of(study, "mpc"), runs_of(coop, "mpc-coop")
    print("mean A over the seeds done; 'closed': share of the acmommt -> bound gap")
    print(f"{'point':<11}{'runs':>5}{'acmommt':>8}{'mpc':>7}{'coop':>7}{'clairv':>7}"
          f"{'bound':>7}{'coop closed':>13}{'clairv closed':>15}")
    for point in sorted({r["point"] for r in rows}):
        mine = sorted((r for r in rows if r["point"] == point), key=lambda r: r["index"])
        keys = [(point, r["index"]) for r in mine]
        if not all(k in acm and k in cop for k in keys):
            print(f"{point:<11} some seeds have no acmommt or mpc-coop run in the stores")
            continue
        base = [acm[k]["a_metric"] for k in keys]
        bnd = [r["a_bound"] for r in mine]
        clv = [r["a_clairvoyant"] for r in mine]
        co = [cop[k]["a_metric"] for k in keys]
        mp = [mpc[k]["a_metric"] for k in keys if k in mpc]
        s_co, e_co = gap_share(co, base, bnd)
        s_cl, e_cl = gap_share(clv, base, bnd)
        mp_text = f"{np.mean(mp):7.3f}" if len(mp) == len(keys) else f"{'-':>7}"
        print(f"{point:<11}{len(mine):>5}{np.mean(base):8.3f}{mp_text}{np.mean(co):7.3f}"
              f"{np.mean(clv):7.3f}{np.mean(bnd):7.3f}"
              f"{_pct(s_co, e_co):>13}{_pct(s_cl, e_cl):>15}")
        secs = [r["seconds"] for r in mine]
        print(f"{'':<11}clairvoyant below the bound on {sum(c < b for c, b in zip(clv, bnd))}"
              f" of {len(mine)} seeds; plan time median {np.median(secs):.0f} s, "
              f"max {max(secs):.0f} s")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--points", nargs="+", default=["2x8@20000", "5x20@20000"],
                    help="NRxNT@RWORK ... (points of the study store)")
    ap.add_argument("--runs", type=int, default=16, help="first RUNS run indices per point")
    ap.add_argument("--rounds", type=int, default=2,
                    help="coordinate-ascent passes after the greedy one")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", required=True, help="JSON Lines file (appended, resumable)")
    ap.add_argument("--study", default=STUDY, help="store with acmommt and mpc runs")
    ap.add_argument("--coop", default=COOP, help="store with mpc-coop runs")
    ap.add_argument("--report", action="store_true", help="only print the report")
    args = ap.parse_args(argv)
    error = first_below_one(args, ("runs", "workers"))
    if error:
        print(error, file=sys.stderr)
        return 2
    if args.rounds < 0:
        print(f"--rounds: must be >= 0, got {args.rounds}", file=sys.stderr)
        return 2
    out = Path(args.out)
    if not args.report:
        have = {(r["point"], r["index"]) for r in done_rows(out)}
        acm = runs_of(args.study, "acmommt")
        tasks = []
        for text in args.points:
            n_r, n_t, radius = parse_point(text)
            point = point_name(n_r, n_t, radius)
            for i in range(args.runs):
                if (point, i) in have:
                    continue
                if (point, i) not in acm:
                    print(f"--points: {point} run {i} is not in {args.study}", file=sys.stderr)
                    return 2
                tasks.append((point, i, int(acm[point, i]["seed"]), n_r, n_t, radius,
                              args.rounds))
        append_rows(one, tasks, out, args.workers, lambda row: (
            f"{row['point']} run {row['index']}: clairvoyant {row['a_clairvoyant']:.3f} "
            f"(replay {row['a_replay']:.3f}), bound {row['a_bound']:.3f}, "
            f"{row['seconds']:.0f} s"))
    rows = done_rows(out)
    bad = [r for r in rows
           if abs(r["a_replay"] - r["a_clairvoyant"]) > 1e-12 or not r["commands_kept"]]
    if bad:
        print(f"{len(bad)} plan(s) did not replay as planned: {bad[:3]}", file=sys.stderr)
        return 1
    report(rows, args.study, args.coop)
    return 0


if __name__ == "__main__":
    sys.exit(main())
