"""``cmommt plot``: draw trajectory files as the seed's Fig. 4 (one panel per file)."""

from __future__ import annotations

import argparse
from typing import Any

from cmommt.cli.common import FIGURE_FORMATS, check_suffix, int_arg, prose
from cmommt.fileio import check_writable
from cmommt.sim.result import RunResult
from cmommt.viz.view import MAX_DPI, MIN_DPI

EPILOG = """\
examples:
  cmommt run --controller acmommt --steps 100 --out run.npz
  cmommt plot run.npz -o run.png
  cmommt plot run.npz -o run.pdf --full-area
  cmommt plot run.npz run.npz -o two.png --dpi 80

""" + prose("Robots: solid trajectories from a hollow square (start) to a diamond (last "
            "step), with their observation (R1, solid), sensing (R2, dashed) and "
            "communication (R3, dotted) circles.  Targets: grey dashed trajectories from a "
            "cross (start) to a circle, filled when observed at the last step.  The black "
            "circle is the work-area boundary; the legend names every mark.  Several files "
            "are drawn side by side as panels (a), (b), ... with one legend under them.")


def add_parser(sub: Any) -> None:
    p = sub.add_parser("plot", help="draw trajectory files (Fig. 4 style)",
                       description=prose("Draw trajectory files (`cmommt run --out`) as "
                                         "the seed's Fig. 4, one panel per file."),
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("files", nargs="+", metavar="FILE.npz",
                   help="trajectory file(s) of `cmommt run --out`")
    p.add_argument("-o", "--output", required=True, metavar="FILE.png",
                   help=f"the figure; the suffix picks the format ({', '.join(FIGURE_FORMATS)})")
    p.add_argument("--full-area", action="store_true",
                   help="always show the whole work area (default: the whole area unless "
                        "the run covers less than half of its width; a cropped view says "
                        "so)")
    p.add_argument("--no-ranges", action="store_true", help="omit the R1/R2/R3 circles")
    p.add_argument("--dpi", type=int_arg(MIN_DPI, MAX_DPI), default=150,
                   help="resolution of raster formats [dots per inch] (default: 150)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    check_suffix(args.output, "output", FIGURE_FORMATS)
    results = [RunResult.load(f) for f in args.files]
    check_writable(args.output, "output")
    from cmommt.viz.plot import save_run_plot

    save_run_plot(results[0] if len(results) == 1 else results, args.output, dpi=args.dpi,
                  full_area=True if args.full_area else None, show_ranges=not args.no_ranges)
    print(args.output)
    return 0
