"""Visualisation of runs: the Fig. 4-style figure, animations (GIF/MP4/PNG frame) and the
HTML replay page.

Nothing below this package imports it: a :class:`~cmommt.sim.result.RunResult` is drawn
with :func:`plot_run` (or written with :func:`save_run_plot`), not by a method of its own.
"""

from cmommt.viz.animation import AnimationOptions, animate_run, frame_steps, save_frame
from cmommt.viz.plot import plot_run, plot_runs, save_run_plot

__all__ = ["AnimationOptions", "animate_run", "frame_steps", "plot_run", "plot_runs",
           "save_frame", "save_run_plot"]
