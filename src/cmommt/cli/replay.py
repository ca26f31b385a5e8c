"""``cmommt replay``: a self-contained HTML page that plays a trajectory file."""

from __future__ import annotations

import argparse
from typing import Any

from cmommt.cli.common import check_suffix, int_arg, prose
from cmommt.fileio import check_writable
from cmommt.sim.result import RunResult


EPILOG = """\
examples:
  cmommt run --controller acmommt --steps 100 --out run.npz
  cmommt replay run.npz -o run.html
  cmommt replay run.npz -o run.html --decimals 0"""


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "replay", help="write an HTML page that replays a trajectory file",
        description=prose("Write ONE self-contained HTML file (inline script and data, no "
                          "network access) that plays the run: play/pause, time slider, "
                          "speed, range circles and trails toggles, and the running A-metric "
                          "curve."),
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", metavar="FILE.npz", help="trajectory file of `cmommt run --out`")
    p.add_argument("-o", "--output", required=True, metavar="FILE.html",
                   help="the page (.html or .htm)")
    p.add_argument("--decimals", type=int_arg(0, 6), default=1,
                   help="decimal places kept of the positions (default: 1)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cmommt.viz.replay import write_replay

    check_suffix(args.output, "output", (".html", ".htm"))
    result = RunResult.load(args.file)
    check_writable(args.output, "output")
    write_replay(result, args.output, decimals=args.decimals)
    print(args.output)
    return 0
