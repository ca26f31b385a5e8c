"""Animations of a run: GIF (Pillow) or MP4 (ffmpeg), and single frames as PNG.

Each frame shows one step: the robots (diamonds, one colour each) with their
observation (R1, solid), sensing (R2, dashed) and communication (R3, dotted) circles,
the targets (filled when observed at that step, hollow otherwise), the trails of the
last N steps and the work-area boundary; to the right of the scene a legend of every mark
and the step's status: time, targets observed now and the A-metric of steps 1..t (never
the run's final A-metric, which a frame cannot know).  Colours, marks and the choice of
view follow the static figure of :mod:`cmommt.viz.plot`.

Frames are drawn with matplotlib's ``MovieWriter`` API on a backend-less
:class:`~matplotlib.figure.Figure`, so nothing needs a display, and written to a
temporary file renamed into place (an interrupted run leaves no truncated file).
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cmommt.errors import UsageError
from cmommt.fileio import atomic_write
from cmommt.sim.result import RunResult
from cmommt.viz.plot import (OBSERVED, RANGE_STYLES, UNOBSERVED, range_handles, robot_colors,
                             style_axes)
from cmommt.viz.view import MAX_DPI, MIN_DPI, Ranges, choose_view, config_number, crop_note

#: Output formats by file suffix.
FORMATS = (".gif", ".mp4", ".png")

#: Frame size [inches]: a square scene on the left, legend and status on the right.
FRAME_SIZE = (8.0, 6.0)


@dataclass(frozen=True)
class AnimationOptions:
    """How to draw an animation.

    Attributes
    ----------
    fps : float
        Frames per second of the output (> 0).
    every : int
        Frame stride K: draw steps 0, K, 2K, ... and always the last step (>= 1).
    trail : int
        Trail length N [steps] behind every robot and target (0: no trails).
    full_area : bool or None
        ``True``: the whole work area; ``False``: the view fitted to the trajectories;
        ``None``: the whole area unless the run covers only a small part of it (as the
        static figure, :func:`~cmommt.viz.view.choose_view`).
    show_ranges : bool
        Draw the R1/R2/R3 circles around the robots.
    dpi : int
        Resolution; the frame is :data:`FRAME_SIZE` (8 x 6 inches).
    """

    fps: float = 10.0
    every: int = 1
    trail: int = 30
    full_area: bool | None = None
    show_ranges: bool = True
    dpi: int = 80

    def __post_init__(self) -> None:
        if isinstance(self.fps, bool) or not isinstance(self.fps, (int, float)) \
                or not np.isfinite(self.fps) or not 0 < self.fps <= 240:
            raise UsageError(f"fps: must be a number in (0, 240], got {self.fps!r}")
        if self.full_area is not None and not isinstance(self.full_area, bool):
            raise UsageError(f"full_area: must be true, false or None, got {self.full_area!r}")
        for name, lo, hi in (("every", 1, None), ("trail", 0, None),
                             ("dpi", MIN_DPI, MAX_DPI)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) \
                    or value < lo or (hi is not None and value > hi):
                allowed = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
                raise UsageError(f"{name}: must be an integer {allowed}, got {value!r}")


def frame_steps(steps: int, every: int) -> list[int]:
    """Steps drawn for a run of ``steps`` steps (states 0..steps) at stride ``every``.

    The last state is always included, so the final frame shows the run's outcome.
    """
    out = list(range(0, steps + 1, every))
    if out[-1] != steps:
        out.append(steps)
    return out


def running_a_metric(observed: np.ndarray) -> np.ndarray:
    """``(T+1,)``: A-metric of steps 1..t at every step t (NaN at t = 0, which has none)."""
    frac = observed.mean(axis=1)
    out = np.full(frac.shape[0], np.nan)
    out[1:] = np.cumsum(frac[1:]) / np.arange(1, frac.shape[0])
    return out


class Scene:
    """A figure with one artist per drawn thing, updated in place for every step.

    The scene is square, on the left; the legend and the status of the step (time,
    targets observed now, A-metric over the steps so far) stand to its right, off the
    data.  Nothing in a frame describes a later step: the run's final A-metric is not
    shown, only the running one.
    """

    def __init__(self, result: RunResult, options: AnimationOptions) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.lines import Line2D
        from matplotlib.patches import Circle

        self.result, self.opt = result, options
        cfg = result.config
        rng = Ranges.of(result)
        self.a_run = running_a_metric(result.observed)
        self.dt = config_number(cfg, "dt", 1.0)
        nR, nT = result.n_robots, result.n_targets

        self.fig = Figure(figsize=FRAME_SIZE, dpi=options.dpi)
        w, h = FRAME_SIZE
        side, x0, y0 = 0.78 * h, 0.7, 0.65  # the scene's side and lower left corner [in]
        ax = self.ax = self.fig.add_axes((x0 / w, y0 / h, side / w, side / h))
        view = choose_view(result, options.full_area,
                           pad=None if options.show_ranges else 500.0)
        style_axes(ax, view)
        ax.tick_params(labelsize=7)
        ax.xaxis.label.set_fontsize(8)
        ax.yaxis.label.set_fontsize(8)
        title = (f"{cfg.get('controller', '?')}: {nR} robots, {nT} targets, "
                 f"R_work = {rng.work:g}")
        ax.set_title(title + (f"\n{crop_note(rng)}" if view.cropped else ""), fontsize=9)
        if np.isfinite(rng.work):
            ax.add_patch(Circle((0.0, 0.0), rng.work, fill=False, lw=1.2, color="k", zorder=1))

        colors = robot_colors(nR)
        self.target_trails = [ax.add_line(Line2D([], [], ls="--", color="0.55", lw=0.6, zorder=2))
                              for _ in range(nT)]
        self.robot_trails = [ax.add_line(Line2D([], [], color=c, lw=1.3, zorder=3))
                             for c in colors]
        self.circles: list[list[Any]] = []
        radii = (rng.observation, rng.sensing, rng.communication)
        if options.show_ranges:
            for c in colors:
                self.circles.append([ax.add_patch(Circle((0, 0), r, fill=False, ls=ls, lw=0.7,
                                                         color=c, zorder=1))
                                     for r, (ls, _, _) in zip(radii, RANGE_STYLES)])
        self.targets = ax.scatter(np.zeros(nT), np.zeros(nT), s=16, zorder=4,
                                  edgecolors=OBSERVED, linewidths=0.8)
        self.robots = ax.scatter(np.zeros(nR), np.zeros(nR), marker="D", s=36, c=colors,
                                 edgecolors="k", linewidths=0.6, zorder=5)
        # Proxy handles: the scatters' own colours change every frame.
        trail = f"last {options.trail} steps" if options.trail else "off"
        handles = [
            Line2D([], [], ls="", marker="D", ms=6, mfc=colors[0], mec="k",
                   label="robot (one colour per robot)"),
            Line2D([], [], color=colors[0], lw=1.3, label=f"robot trail ({trail})"),
            *(range_handles(rng, colors[0]) if options.show_ranges else []),
            Line2D([], [], ls="", marker="o", ms=4.5, mfc=OBSERVED, mec=OBSERVED,
                   label="target, observed now"),
            Line2D([], [], ls="", marker="o", ms=4.5, mfc=UNOBSERVED, mec=OBSERVED,
                   label="target, not observed now"),
            Line2D([], [], ls="--", color="0.55", lw=0.6, label=f"target trail ({trail})"),
        ]
        if np.isfinite(rng.work):
            handles.append(Line2D([], [], color="k", lw=1.2,
                                  label=f"work area, R_work = {rng.work:g}"))
        left = (x0 + side + 0.15) / w
        self.fig.legend(handles=handles, loc="upper left", bbox_to_anchor=(left, 0.93),
                        fontsize=7, frameon=False, borderaxespad=0.0)
        self.label = self.fig.text(left + 0.01, y0 / h, "", va="bottom", ha="left",
                                   fontsize=8, family="monospace", zorder=6,
                                   bbox={"boxstyle": "round", "fc": "white", "ec": "0.7"})
        # Everything that changes between frames is "animated": left out of the cached
        # background and drawn on top of it by render(), in this order.
        self._animated = [*self.target_trails, *self.robot_trails,
                          *(c for cs in self.circles for c in cs),
                          self.targets, self.robots, self.label]
        for artist in self._animated:
            artist.set_animated(True)
        self.canvas = FigureCanvasAgg(self.fig)
        self._background: Any = None

    def render(self, t: int) -> None:
        """Draw step ``t`` onto the Agg canvas: cached background, then the moving artists."""
        if self._background is None:
            self.canvas.draw()
            self._background = self.canvas.copy_from_bbox(self.fig.bbox)
        self.draw(t)
        self.canvas.restore_region(self._background)
        for artist in self._animated:
            self.fig.draw_artist(artist)

    def status(self, t: int) -> str:
        """The status box of step ``t``: only what is known at that step."""
        a = self.a_run[t]
        n_obs = int(self.result.observed[t].sum())
        width = len(str(self.result.steps))
        return (f"step {t:>{width}d} of {self.result.steps}\n"
                f"t = {t * self.dt:g} s\n"
                f"observed now: {n_obs}/{self.result.n_targets}\n"
                + ("A: - (no step yet)" if np.isnan(a) else f"A over steps 1..{t}: {a:.3f}"))

    def draw(self, t: int) -> None:
        """Update every artist to step ``t`` (without rendering; see :meth:`render`)."""
        r, tg = self.result.robots, self.result.targets
        lo = max(0, t - self.opt.trail)
        for i, line in enumerate(self.robot_trails):
            line.set_data(r[lo:t + 1, i, 0], r[lo:t + 1, i, 1])
        for j, line in enumerate(self.target_trails):
            line.set_data(tg[lo:t + 1, j, 0], tg[lo:t + 1, j, 1])
        for i, circles in enumerate(self.circles):
            for c in circles:
                c.set_center((r[t, i, 0], r[t, i, 1]))
        self.robots.set_offsets(r[t, :, :2])
        self.targets.set_offsets(tg[t, :, :2])
        colors = np.where(self.result.observed[t], OBSERVED, UNOBSERVED)
        self.targets.set_facecolors(colors)  # type: ignore[attr-defined]
        self.label.set_text(self.status(t))


def _writer(suffix: str, fps: float,
            encoded: Callable[[int], None] | None = None) -> Any:
    """A matplotlib movie writer that takes the frame already drawn on the Agg canvas.

    The stock writers' ``grab_frame`` redraws the whole figure through ``savefig``; the
    axes, ticks and legend never change here, so :meth:`Scene.render` blits them from a
    cached background instead and the writer only copies the pixels (about 5x faster).
    A GIF is encoded only once every frame is drawn, which takes longer than drawing;
    ``encoded(k)`` is called as Pillow takes frame k (1-based), so progress covers it.
    """
    from matplotlib import animation, rcParams
    from PIL import Image

    class _BlitPillowWriter(animation.PillowWriter):
        _frames: list[Any]  # PillowWriter.setup creates it; the stubs do not declare it

        def grab_frame(self, **savefig_kwargs: Any) -> None:
            rgba = self.fig.canvas.buffer_rgba()  # type: ignore[attr-defined]  # Agg canvas
            frame = Image.frombuffer("RGBA", self.frame_size, bytes(rgba), "raw", "RGBA", 0, 1)
            self._frames.append(frame.convert("RGB"))

        def finish(self) -> None:
            # As PillowWriter.finish, with the frames handed over one at a time (Pillow
            # iterates append_images lazily), so that the encoding reports progress.
            def frames() -> Any:
                for k, frame in enumerate(self._frames[1:], start=2):
                    yield frame
                    if encoded is not None:
                        encoded(k)

            self._frames[0].save(self.outfile, save_all=True, append_images=frames(),
                                 duration=int(1000 / self.fps), loop=0)
            if encoded is not None:
                encoded(len(self._frames))

    class _BlitFFMpegWriter(animation.FFMpegWriter):
        def grab_frame(self, **savefig_kwargs: Any) -> None:
            # frame_format is "rgba": ffmpeg reads raw RGBA frames of frame_size from the pipe.
            self._proc.stdin.write(bytes(self.fig.canvas.buffer_rgba()))  # type: ignore[attr-defined]

    if suffix == ".gif":
        return _BlitPillowWriter(fps=fps)  # type: ignore[arg-type]  # any positive rate works
    if not animation.FFMpegWriter.isAvailable():
        raise UsageError(f"output: writing .mp4 needs ffmpeg, which is not on PATH "
                         f"({rcParams['animation.ffmpeg_path']!r} not found); install it "
                         "or write a .gif")
    # h264 in yuv420p (matplotlib adds -pix_fmt) plays in browsers and QuickTime.
    return _BlitFFMpegWriter(fps=fps, codec="h264")  # type: ignore[arg-type]


def output_format(path: str | Path) -> str:
    """The output's suffix, checked against :data:`FORMATS` (and ffmpeg for .mp4)."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise UsageError(f"output: unsupported file type {suffix or '(none)'!r} for {path}; "
                         f"use one of {', '.join(FORMATS)}")
    if suffix == ".mp4":
        _writer(suffix, 1.0)
    return suffix


def animate_run(result: RunResult, path: str | Path, options: AnimationOptions | None = None,
                progress: Callable[[int, int], None] | None = None) -> list[int]:
    """Write an animation of ``result`` to ``path`` (``.gif`` or ``.mp4``).

    Parameters
    ----------
    result : RunResult
        The run, e.g. ``RunResult.load("run.npz")``.
    path : str or Path
        Output file; the suffix picks the format.  Written atomically.
    options : AnimationOptions, optional
        Frame rate, stride, trail length, view.
    progress : callable, optional
        Called as ``progress(done, total)``: per frame drawn and, for a GIF (encoded only
        once all frames are drawn), per frame encoded, so ``total`` is twice the frames.

    Returns
    -------
    list of int
        The steps drawn, one per frame.

    Raises
    ------
    UsageError
        Unsupported suffix, ``.mp4`` without ffmpeg, or an unwritable location.
    """
    opt = options or AnimationOptions()
    suffix = output_format(path)
    if suffix == ".png":
        raise UsageError("output: a .png holds one frame; use save_frame()")
    steps = frame_steps(result.steps, opt.every)
    n = len(steps)
    total = 2 * n if suffix == ".gif" else n
    writer = _writer(suffix, opt.fps, encoded=None if progress is None else
                     (lambda k: progress(n + k, total)))
    scene = Scene(result, opt)

    def write(tmp: str) -> None:
        with writer.saving(scene.fig, tmp, dpi=opt.dpi):
            for k, t in enumerate(steps):
                scene.render(t)
                writer.grab_frame()
                if progress is not None:
                    progress(k + 1, total)

    atomic_write(path, write, suffix=suffix)
    return steps


def save_frame(result: RunResult, path: str | Path, step: int | None = None,
               options: AnimationOptions | None = None) -> int:
    """Write one frame (by default the last step) as a PNG; returns the step drawn."""
    opt = options or AnimationOptions()
    t = result.steps if step is None else step
    if isinstance(t, bool) or not isinstance(t, (int, np.integer)) or not 0 <= t <= result.steps:
        raise UsageError(f"frame: must be a step in [0, {result.steps}], got {step!r}")
    scene = Scene(result, opt)
    scene.render(int(t))
    from cmommt.viz.provenance import figure_texts, png_text

    chunks = png_text([result.config], figure_texts(scene.fig))

    def write(tmp: str) -> None:
        from PIL import Image
        from PIL.PngImagePlugin import PngInfo

        info = PngInfo()
        for key, value in chunks.items():
            info.add_itxt(key, value)
        rgba = scene.canvas.buffer_rgba()
        Image.frombuffer("RGBA", scene.canvas.get_width_height(), bytes(rgba), "raw", "RGBA",
                         0, 1).convert("RGB").save(tmp, format="PNG", optimize=True,
                                                   pnginfo=info)

    atomic_write(path, write, suffix=".png")
    return int(t)


def ffmpeg_available() -> bool:
    """Whether ``.mp4`` output can be written (ffmpeg found as matplotlib would run it)."""
    from matplotlib import rcParams

    return shutil.which(rcParams["animation.ffmpeg_path"]) is not None


__all__ = ["AnimationOptions", "FORMATS", "FRAME_SIZE", "Scene", "animate_run",
           "config_number", "ffmpeg_available", "frame_steps", "output_format",
           "running_a_metric", "save_frame"]
