"""``cmommt results DB``: summarise a results store (mean A ± standard error per point)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from cmommt.cli.common import check_suffix, prose


EPILOG = """\
examples:
  cmommt experiment fig3 --controllers acmommt,random --robots 1 --runs 2
  cmommt results results/fig3/results.sqlite
  cmommt results results/fig3/results.sqlite --paired acmommt
  cmommt results results/fig3/results.sqlite --csv points.csv --raw"""


def add_parser(sub: Any) -> None:
    p = sub.add_parser("results", help="summarise an experiment's results store",
                       description=prose("Print mean A-metric ± standard error per point "
                                         "(fig2: solve-time median/p90/max) of a results "
                                         "store."),
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("db", metavar="DB", type=Path, help="SQLite store of `cmommt experiment`")
    p.add_argument("--csv", metavar="FILE", type=Path,
                   help="also write the table as CSV (atomically)")
    p.add_argument("--raw", action="store_true",
                   help="with --csv: write one line per run instead of per point")
    p.add_argument("--paired", metavar="BASELINE",
                   help="compare every controller with BASELINE on the seeds both ran")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cmommt.errors import UsageError
    from cmommt.experiments import report
    from cmommt.experiments.store import ResultStore

    if args.raw and not args.csv:
        raise UsageError("raw: needs --csv FILE")
    if args.csv is not None:
        check_suffix(args.csv, "csv", (".csv",))
    with ResultStore.read(args.db) as store:
        runs, solves = store.rows("runs"), store.rows("solves")
        meta = store.meta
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
    print(f"{args.db}: experiment {meta.get('experiment')}, definition "
          f"{meta.get('definition_hash')}, {counts}", file=sys.stderr)
    versions = sorted({r["package_version"] for r in runs + solves})
    if len(versions) > 1:
        print(f"warning: rows from several package versions: {', '.join(versions)}",
              file=sys.stderr)
    if solves:
        stats = report.solve_stats(solves)
        report.print_table("solve time of one MILP", *report.solve_table_rows(stats))
    elif args.paired:
        if args.paired not in {r["controller"] for r in runs}:
            raise UsageError(f"paired: no runs of controller {args.paired!r} in {args.db}")
        stats = report.paired_stats(runs, args.paired)
        report.print_table(f"paired against {args.paired} (same seeds)",
                           *report.paired_table_rows(stats))
    else:
        stats = report.point_stats(runs)
        report.print_table("mean A-metric ± standard error per point",
                           *report.point_table_rows(stats))
    if args.csv:
        report.write_csv(args.csv, (solves or runs) if args.raw else stats)
        print(f"wrote {args.csv}", file=sys.stderr)
    return 0
