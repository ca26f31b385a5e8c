"""Screenshot a replay page (``cmommt replay``) at one step, in headless Chromium.

Usage: ``python -m benchmarks.screenshot_replay PAGE.html OUT.png [--step T]``.  Needs
Chromium at ``/usr/bin/chromium`` (or ``--chromium PATH``) and the ``playwright`` package;
its bundled driver is used and nothing is downloaded (``playwright install`` is not run).
The page is opened offline, set to step T (default: the middle of the run) and the whole
page is captured, controls, A-metric curve and legend included.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


#: The page's elements whose text a screenshot records (cmommt.viz.provenance), so that
#: tests/viz/test_committed_figures.py can hold the committed screenshot to today's run.
SHOWN = ("step", "steps", "time", "observed", "n-targets", "ametric", "ametric-final")


def _label(png: Path, config: dict, shown: list[str]) -> None:
    """Rewrite ``png`` with the run's configuration and the shown texts as text chunks."""
    from PIL import Image
    from PIL.PngImagePlugin import PngInfo

    from cmommt.viz.provenance import png_text

    info = PngInfo()
    for key, value in png_text([config], shown).items():
        info.add_itxt(key, value)
    with Image.open(png) as im:
        im.load()
        im.save(png, format="PNG", optimize=True, pnginfo=info)


def main() -> int:
    p = argparse.ArgumentParser(description="Screenshot a cmommt replay page at one step.")
    p.add_argument("page", type=Path, help="the replay page (cmommt replay RUN.npz -o PAGE.html)")
    p.add_argument("out", type=Path, help="the screenshot (.png)")
    p.add_argument("--step", type=int, default=None, help="step to show (default: the middle)")
    p.add_argument("--width", type=int, default=720, help="viewport width [px] (default 720)")
    p.add_argument("--chromium", default=CHROMIUM, help=f"browser binary (default {CHROMIUM})")
    args = p.parse_args()
    if args.out.suffix.lower() != ".png":
        p.error(f"out: must end in .png, got {args.out}")
    if not args.page.is_file():
        p.error(f"page: {args.page} not found")

    import tempfile

    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as profile, sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(
            profile, executable_path=args.chromium, args=ARGS, headless=True, offline=True,
            viewport={"width": args.width, "height": 600})
        try:
            page = ctx.new_page()
            page.goto(args.page.resolve().as_uri())
            page.wait_for_selector("body[data-ready=true]", timeout=10_000)
            steps = int(page.text_content("#steps") or 0)
            step = steps // 2 if args.step is None else args.step
            if not 0 <= step <= steps:
                p.error(f"step: must be in [0, {steps}], got {step}")
            page.evaluate("(t) => window.cmommtReplay.setStep(t)", step)
            page.wait_for_function(f"document.body.dataset.step === '{step}'")
            tmp = args.out.with_name(args.out.name + ".tmp.png")
            page.screenshot(path=str(tmp), full_page=True)
            shown = [f"#{key}={page.text_content('#' + key)}" for key in SHOWN]
            config = page.evaluate("() => window.cmommtReplay.data.config")
            _label(tmp, config, shown)
            tmp.replace(args.out)
        finally:
            ctx.close()
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
