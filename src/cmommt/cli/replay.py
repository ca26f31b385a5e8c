"""``cmommt replay``: a self-contained HTML page that plays a trajectory file."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from cmommt.cli.common import int_arg
from cmommt.errors import UsageError
from cmommt.fileio import check_writable
from cmommt.sim.result import RunResult


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "replay", help="write an HTML page that replays a trajectory file",
        description="Write ONE self-contained HTML file (inline script and data, no network "
                    "access) that plays the run: play/pause, time slider, speed, range "
                    "circles and trails toggles, and the running A-metric curve.")
    p.add_argument("file", metavar="FILE.npz")
    p.add_argument("-o", "--output", required=True, metavar="FILE.html")
    p.add_argument("--decimals", type=int_arg(0, 6), default=1,
                   help="decimal places kept of the positions (default: 1)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cmommt.viz.replay import write_replay

    if Path(args.output).suffix.lower() not in (".html", ".htm"):
        raise UsageError(f"output: expected a .html file name, got {args.output}")
    result = RunResult.load(args.file)
    check_writable(args.output)
    write_replay(result, args.output, decimals=args.decimals)
    print(args.output)
    return 0
