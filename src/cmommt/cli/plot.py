"""``cmommt plot``: draw a trajectory file as the seed's Fig. 4."""

from __future__ import annotations

import argparse
from typing import Any

from cmommt.fileio import check_writable
from cmommt.sim.result import RunResult


def add_parser(sub: Any) -> None:
    p = sub.add_parser("plot", help="draw a trajectory file (Fig. 4 style)",
                       description="Draw a trajectory file as the seed's Fig. 4.")
    p.add_argument("file", metavar="FILE.npz")
    p.add_argument("-o", "--output", required=True, metavar="FILE.png")
    p.add_argument("--full-area", action="store_true", help="show the whole work area")
    p.add_argument("--no-ranges", action="store_true", help="omit the R1/R2/R3 circles")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    result = RunResult.load(args.file)
    check_writable(args.output)
    from cmommt.viz.plot import save_run_plot

    save_run_plot(result, args.output, full_area=args.full_area, show_ranges=not args.no_ranges)
    print(args.output)
    return 0
