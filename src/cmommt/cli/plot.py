"""``cmommt plot``: draw a trajectory file as the seed's Fig. 4."""

from __future__ import annotations

import argparse
from typing import Any

from cmommt.cli.common import FIGURE_FORMATS, check_suffix, prose
from cmommt.fileio import check_writable
from cmommt.sim.result import RunResult

EPILOG = """\
examples:
  cmommt run --controller acmommt --steps 100 --out run.npz
  cmommt plot run.npz -o run.png
  cmommt plot run.npz -o run.pdf --full-area

""" + prose("Robots: solid trajectories ending in diamonds, with their observation (R1, "
            "solid), sensing (R2, dashed) and communication (R3, dotted) circles.  "
            "Targets: dashed trajectories ending in circles, filled when observed at the "
            "last step.")


def add_parser(sub: Any) -> None:
    p = sub.add_parser("plot", help="draw a trajectory file (Fig. 4 style)",
                       description="Draw a trajectory file (`cmommt run --out`) as the "
                                   "seed's Fig. 4.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", metavar="FILE.npz", help="trajectory file of `cmommt run --out`")
    p.add_argument("-o", "--output", required=True, metavar="FILE.png",
                   help=f"the figure; the suffix picks the format ({', '.join(FIGURE_FORMATS)})")
    p.add_argument("--full-area", action="store_true",
                   help="show the whole work area (default: fit the view to the run)")
    p.add_argument("--no-ranges", action="store_true", help="omit the R1/R2/R3 circles")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    check_suffix(args.output, "output", FIGURE_FORMATS)
    result = RunResult.load(args.file)
    check_writable(args.output, "output")
    from cmommt.viz.plot import save_run_plot

    save_run_plot(result, args.output, full_area=args.full_area, show_ranges=not args.no_ranges)
    print(args.output)
    return 0
