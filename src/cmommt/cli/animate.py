"""``cmommt animate``: an animation (GIF/MP4) or one frame (PNG) of a trajectory file."""

from __future__ import annotations

import argparse
from typing import Any

from cmommt.cli.common import DelayedProgress, int_arg, prose
from cmommt.errors import UsageError
from cmommt.fileio import check_writable
from cmommt.sim.result import RunResult
from cmommt.viz.view import MAX_DPI, MIN_DPI


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not 0 < value <= 240:
        raise argparse.ArgumentTypeError(f"must be in (0, 240], got {text}")
    return value


EPILOG = """\
examples:
  cmommt run --controller acmommt --steps 100 --out run.npz
  cmommt animate run.npz -o run.gif --every 2
  cmommt animate run.npz -o frame.png --frame 50"""


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "animate", help="animate a trajectory file (GIF, MP4, or one PNG frame)",
        description=prose("Animate a trajectory file: robots with their R1/R2/R3 circles "
                          "(solid, dashed, dotted), targets filled when observed, trails, "
                          "the step and the running A-metric.  The output's suffix picks the "
                          "format: .gif, .mp4 (needs ffmpeg on PATH) or .png (a single "
                          "frame, see --frame)."),
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", metavar="FILE.npz", help="trajectory file of `cmommt run --out`")
    p.add_argument("-o", "--output", required=True, metavar="OUT.gif|OUT.mp4|OUT.png",
                   help="the animation or frame; the suffix picks the format")
    p.add_argument("--fps", type=_positive_float, default=10.0,
                   help="frames per second (default: 10)")
    p.add_argument("--every", type=int_arg(1), default=1, metavar="K",
                   help="draw every K-th step, plus the last (default: 1)")
    p.add_argument("--trail", type=int_arg(0), default=30, metavar="N",
                   help="trail length in steps, 0 for none (default: 30)")
    p.add_argument("--frame", type=int_arg(0), default=None, metavar="STEP",
                   help="for .png output: the step to draw (default: the last)")
    p.add_argument("--dpi", type=int_arg(MIN_DPI, MAX_DPI), default=80,
                   help="resolution of the 8 x 6 inch frame (default: 80, 640 x 480 px)")
    p.add_argument("--full-area", action="store_true",
                   help="always show the whole work area (default: the whole area unless "
                        "the run covers less than half of its width; a cropped view says "
                        "so)")
    p.add_argument("--no-ranges", action="store_true", help="omit the R1/R2/R3 circles")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cmommt.viz.animation import AnimationOptions, animate_run, output_format, save_frame

    # Cheap checks first: format (and ffmpeg for .mp4), then the file, then the folder.
    suffix = output_format(args.output)
    if args.frame is not None and suffix != ".png":
        raise UsageError("frame: --frame selects the step of a .png output; "
                         f"{args.output} is a {suffix} animation")
    result = RunResult.load(args.file)
    check_writable(args.output, "output")
    options = AnimationOptions(fps=args.fps, every=args.every, trail=args.trail,
                               full_area=True if args.full_area else None, show_ranges=not args.no_ranges,
                               dpi=args.dpi)
    if suffix == ".png":
        save_frame(result, args.output, step=args.frame, options=options)
    else:
        with DelayedProgress(f"animating {args.file}") as progress:
            animate_run(result, args.output, options, progress=progress)
    print(args.output)
    return 0
