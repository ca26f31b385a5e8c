"""Animations of a run: GIF (Pillow) or MP4 (ffmpeg), and single frames as PNG.

Each frame shows one step: the robots (diamonds, one colour each) with their
observation (R1, solid), sensing (R2, dashed) and communication (R3, dotted) circles,
the targets (filled when observed at that step, hollow otherwise), the trails of the
last N steps, the work-area boundary where it is in view, and the step, time and running
A-metric.  Colours and markers follow the static figure of :mod:`cmommt.viz.plot`.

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

#: Output formats by file suffix.
FORMATS = (".gif", ".mp4", ".png")

_OBSERVED = "0.15"
_UNOBSERVED = "white"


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
    full_area : bool
        Show the whole work area instead of fitting the view to the trajectories.
    show_ranges : bool
        Draw the R1/R2/R3 circles around the robots.
    dpi : int
        Resolution; the figure is 6 x 6 inches.
    """

    fps: float = 10.0
    every: int = 1
    trail: int = 30
    full_area: bool = False
    show_ranges: bool = True
    dpi: int = 80

    def __post_init__(self) -> None:
        if isinstance(self.fps, bool) or not isinstance(self.fps, (int, float)) \
                or not np.isfinite(self.fps) or not 0 < self.fps <= 240:
            raise UsageError(f"fps: must be a number in (0, 240], got {self.fps!r}")
        for name, lo in (("every", 1), ("trail", 0), ("dpi", 10)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
                raise UsageError(f"{name}: must be an integer >= {lo}, got {value!r}")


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


def config_number(cfg: dict[str, Any], key: str, default: float) -> float:
    """A number from a run's config JSON; a wrong type is the file's fault (UsageError)."""
    value = cfg.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise UsageError(f"config: {key} must be a number, got {value!r}")
    return float(value)


def _ranges(cfg: dict[str, Any]) -> tuple[float, float, float, float]:
    """R1, R2, R3 and R_work from a run's config (Scenario's defaults where absent)."""
    return (config_number(cfg, "observation_range", 2600.0),
            config_number(cfg, "sensing_range", 3000.0),
            config_number(cfg, "communication_range", 5000.0),
            config_number(cfg, "work_radius", float("nan")))


def view_limits(result: RunResult, full_area: bool, pad: float) -> tuple[np.ndarray, float]:
    """Centre and half-width of a square view: the work area, or fitted to the run."""
    Rw = _ranges(result.config)[3]
    if full_area and np.isfinite(Rw):
        return np.zeros(2), 1.05 * Rw
    pts = np.concatenate([result.robots[..., :2].reshape(-1, 2),
                          result.targets[..., :2].reshape(-1, 2)])
    lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    if np.isfinite(Rw):
        lo, hi = np.maximum(lo, -1.05 * Rw), np.minimum(hi, 1.05 * Rw)
    half = 0.5 * float(np.max(hi - lo))
    return 0.5 * (lo + hi), max(half, 1.0)


class Scene:
    """A figure with one artist per drawn thing, updated in place for every step."""

    def __init__(self, result: RunResult, options: AnimationOptions) -> None:
        import matplotlib
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.lines import Line2D
        from matplotlib.patches import Circle

        self.result, self.opt = result, options
        cfg = result.config
        R1, R2, R3, Rw = _ranges(cfg)
        self.a_run = running_a_metric(result.observed)
        self.dt = config_number(cfg, "dt", 1.0)
        nR, nT = result.n_robots, result.n_targets

        self.fig = Figure(figsize=(6, 6), dpi=options.dpi)
        ax = self.ax = self.fig.add_axes((0.1, 0.08, 0.86, 0.84))
        centre, half = view_limits(result, options.full_area,
                                   pad=R3 if options.show_ranges else 500.0)
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
        ax.set_title(f"{cfg.get('controller', '?')}: {nR} robots, {nT} targets, "
                     f"R_work = {Rw:g}, A = {result.a_metric:.3f}", fontsize=9)
        if np.isfinite(Rw):
            ax.add_patch(Circle((0.0, 0.0), Rw, fill=False, lw=1.2, color="k", zorder=1))

        cmap = matplotlib.colormaps["tab10"]
        colors = [cmap(i % 10) for i in range(nR)]
        self.target_trails = [ax.add_line(Line2D([], [], ls="--", color="0.55", lw=0.6, zorder=2))
                              for _ in range(nT)]
        self.robot_trails = [ax.add_line(Line2D([], [], color=c, lw=1.3, zorder=3))
                             for c in colors]
        self.circles: list[list[Any]] = []
        if options.show_ranges:
            for c in colors:
                self.circles.append([ax.add_patch(Circle((0, 0), r, fill=False, ls=ls, lw=0.7,
                                                         color=c, zorder=1))
                                     for r, ls in ((R1, "-"), (R2, "--"), (R3, ":"))])
        self.targets = ax.scatter(np.zeros(nT), np.zeros(nT), s=16, zorder=4,
                                  edgecolors=_OBSERVED, linewidths=0.8)
        self.robots = ax.scatter(np.zeros(nR), np.zeros(nR), marker="D", s=36, c=colors,
                                 edgecolors="k", linewidths=0.6, zorder=5)
        # Proxy handles: the scatters' own colours change every frame.
        ax.legend(handles=[
            Line2D([], [], ls="", marker="D", ms=6, mfc=colors[0], mec="k", label="robot"),
            Line2D([], [], ls="", marker="o", ms=4.5, mfc=_OBSERVED, mec=_OBSERVED,
                   label="target, observed"),
            Line2D([], [], ls="", marker="o", ms=4.5, mfc=_UNOBSERVED, mec=_OBSERVED,
                   label="target, not observed"),
        ], loc="upper right", fontsize=7, framealpha=0.85)
        self.label = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", ha="left",
                             fontsize=8, family="monospace", zorder=6,
                             bbox={"boxstyle": "round", "fc": "white", "ec": "0.7", "alpha": 0.85})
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
            self.ax.draw_artist(artist)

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
        colors = np.where(self.result.observed[t], _OBSERVED, _UNOBSERVED)
        self.targets.set_facecolors(colors)  # type: ignore[attr-defined]
        a = self.a_run[t]
        n_obs = int(self.result.observed[t].sum())
        self.label.set_text(f"step {t:>{len(str(self.result.steps))}d}/{self.result.steps}"
                            f"  t = {t * self.dt:g} s\n"
                            f"observed {n_obs}/{self.result.n_targets}"
                            f"  A = {'  -  ' if np.isnan(a) else f'{a:.3f}'}")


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

    def write(tmp: str) -> None:
        from PIL import Image

        rgba = scene.canvas.buffer_rgba()
        Image.frombuffer("RGBA", scene.canvas.get_width_height(), bytes(rgba), "raw", "RGBA",
                         0, 1).convert("RGB").save(tmp, format="PNG", optimize=True)

    atomic_write(path, write, suffix=".png")
    return int(t)


def ffmpeg_available() -> bool:
    """Whether ``.mp4`` output can be written (ffmpeg found as matplotlib would run it)."""
    from matplotlib import rcParams

    return shutil.which(rcParams["animation.ffmpeg_path"]) is not None


__all__ = ["AnimationOptions", "FORMATS", "Scene", "animate_run", "config_number",
           "ffmpeg_available", "frame_steps", "output_format", "running_a_metric",
           "save_frame", "view_limits"]
