"""``cmommt results DB``: summarise a results store (mean A ± standard error per point)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from cmommt.cli.common import check_suffix, prose
from cmommt.fileio import check_writable


EPILOG = """\
examples:
  cmommt experiment fig3 --controllers acmommt,random --robots 1 --runs 2
  cmommt results results/fig3/results.sqlite
  cmommt results results/fig3/results.sqlite --paired acmommt
  cmommt results results/fig3/results.sqlite --csv points.csv --raw
  cmommt results results/fig3/results.sqlite --verify 2"""


def add_parser(sub: Any) -> None:
    p = sub.add_parser("results", help="summarise an experiment's results store",
                       description=prose("Print mean A-metric ± standard error per point, "
                                         "the mean static bound of its scenarios and the "
                                         "share of the A-CMOMMT -> bound gap each "
                                         "controller closes (fig2: solve-time "
                                         "median/p90/max) of a results store."),
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("db", metavar="DB", type=Path, help="SQLite store of `cmommt experiment`")
    p.add_argument("--csv", metavar="FILE", type=Path,
                   help="also write the table as CSV (atomically)")
    p.add_argument("--raw", action="store_true",
                   help="with --csv: write one line per run instead of per point")
    p.add_argument("--paired", metavar="BASELINE",
                   help="compare every controller with BASELINE on the seeds both ran")
    p.add_argument("--bound", action="store_true",
                   help="compute the bounds the store lacks (stores made before bounds "
                        "were stored) and add them to it")
    p.add_argument("--verify", metavar="N", type=int,
                   help="rerun N stored runs per controller (spread over its points; runs "
                        "with time-limit hits skipped) and check each gives its stored "
                        "A-metric bit for bit; exit status 1 if one differs")
    p.set_defaults(func=run)


def _verify(db: Path, runs: list[dict[str, Any]], meta: dict[str, Any], n: int) -> int:
    """``--verify N``: rerun stored runs, print the comparison, fail if one differs."""
    import json

    from cmommt.cli.common import DelayedProgress
    from cmommt.errors import CmommtError
    from cmommt.experiments import report
    from cmommt.experiments.verify import verify

    knowledge = json.loads(meta.get("definition") or "{}").get("knowledge", "seed-4.2")
    with DelayedProgress("reruns") as bar:
        rows = verify(runs, knowledge, n, progress=bar)
    head = ["controller", "n_R", "n_T", "R_work", "run", "stored A", "rerun A", "same"]
    body = [[r["controller"], str(r["n_robots"]), str(r["n_targets"]),
             f"{r['work_radius']:.0f}", str(r["run_index"]), repr(r["stored"]),
             repr(r["rerun"]), "yes" if r["equal"] else
             ("no (rerun hit a time limit)" if r["hits"] else "no")] for r in rows]
    report.print_table(f"stored runs rerun ({knowledge})", head, body)
    differ = [r for r in rows if not r["equal"] and not r["hits"]]
    # A rerun that hit a time limit and differs proves nothing either way: counted apart.
    undecided = sum(1 for r in rows if not r["equal"] and r["hits"])
    skipped = sum(1 for r in runs if r.get("time_limit_hits"))
    print(f"{db}: {len(rows) - len(differ) - undecided} of {len(rows)} rerun(s) equal the "
          "store"
          + (f"; {undecided} differ after hitting a time limit on this machine (rerun "
             "them on an idle one)" if undecided else "")
          + (f"; {skipped} stored run(s) with time-limit hits not eligible" if skipped else ""),
          file=sys.stderr)
    if differ:
        raise CmommtError(f"verify: {len(differ)} of {len(rows)} rerun(s) differ from the "
                          "store (other code or dependencies than those that made them)")
    return 0


def _add_missing_bounds(db: Path, runs: list[dict[str, Any]]) -> int:
    """Compute and store the bounds of the runs' scenarios that ``db`` lacks."""
    from cmommt.cli.common import DelayedProgress
    from cmommt.experiments import bounds as bounds_mod
    from cmommt.experiments.store import ResultStore

    with ResultStore.attach(db) as store:
        todo = bounds_mod.missing_specs((bounds_mod.run_scenario(r) for r in runs),
                                        store.keys("bounds"))
        with DelayedProgress("bounds") as bar:
            for i, spec in enumerate(todo, 1):
                row = bounds_mod.execute_bound(spec)
                row["definition_hash"] = store.meta.get("definition_hash", "")
                store.add("bounds", row)
                bar(i, len(todo))
    return len(todo)


def run(args: argparse.Namespace) -> int:
    from cmommt.errors import UsageError
    from cmommt.experiments import bounds as bounds_mod
    from cmommt.experiments import report
    from cmommt.experiments.store import ResultStore

    if args.raw and not args.csv:
        raise UsageError("raw: needs --csv FILE")
    if args.verify is not None and not 1 <= args.verify <= 1000:
        raise UsageError(f"verify: must be an integer in [1, 1000], got {args.verify}")
    if args.csv is not None:
        # Before any work, as `run` does: a table printed and then a failed write is
        # the worst of both.
        check_suffix(args.csv, "csv", (".csv",))
        check_writable(args.csv, "csv")
    with ResultStore.read(args.db) as store:
        runs, solves = store.rows("runs"), store.rows("solves")
        meta = store.meta
    if args.verify is not None:
        if solves or not runs:
            raise UsageError(f"verify: {args.db} holds no runs of a sweep to rerun")
        return _verify(args.db, runs, meta, args.verify)
    if solves:
        # fig2 stores time single MILPs; there is no A-metric to pair.
        if args.paired:
            raise UsageError(f"paired: {args.db} holds solve times of experiment "
                             f"{meta.get('experiment')} (one MILP per row), not runs; "
                             "--paired compares the A-metric of a sweep's controllers")
        counts = f"{len(solves)} solve(s)"
    else:
        calls = sum(r["solver_calls"] or 0 for r in runs)
        counts = f"{len(runs)} run(s) with {calls} solver call(s)"
    if args.bound and runs:
        added = _add_missing_bounds(args.db, runs)
        print(f"{args.db}: computed and stored {added} bound(s)", file=sys.stderr)
    with ResultStore.read(args.db) as store:
        bounds = bounds_mod.bounds_by_key(store.rows("bounds"))
    print(f"{args.db}: experiment {meta.get('experiment')}, definition "
          f"{meta.get('definition_hash')}, {counts}", file=sys.stderr)
    versions = sorted({r["package_version"] for r in runs + solves})
    if len(versions) > 1:
        shown = ", ".join(versions[:4]) + (f", ... ({len(versions)} in all)"
                                           if len(versions) > 4 else "")
        print(f"warning: rows from several package versions: {shown}", file=sys.stderr)
    if runs:
        lacking = {bounds_mod.run_key(r) for r in runs} - set(bounds)
        if lacking:
            print(f"note: {len(lacking)} scenario(s) have no stored bound (shown as —); "
                  f"`cmommt results {args.db} --bound` computes and stores them",
                  file=sys.stderr)
    if solves:
        stats = report.solve_stats(solves)
        report.print_table("solve time of one MILP", *report.solve_table_rows(stats))
    elif args.paired:
        if args.paired not in {r["controller"] for r in runs}:
            raise UsageError(f"paired: no runs of controller {args.paired!r} in {args.db}")
        stats = report.paired_stats(runs, args.paired, bounds)
        head, body = report.paired_table_rows(stats)
        report.print_table(f"paired against {args.paired} (same seeds)", head, body,
                           legend=report.legend_for(head, args.paired))
    else:
        stats = report.point_stats(runs, bounds)
        head, body = report.point_table_rows(stats)
        report.print_table("mean A-metric ± standard error per point", head, body,
                           legend=report.legend_for(head))
    if args.csv:
        report.write_csv(args.csv, (solves or runs) if args.raw else stats)
        print(f"wrote {args.csv}", file=sys.stderr)
    return 0
