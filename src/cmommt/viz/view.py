"""What every drawing of a run shares: its ranges, its square view, its units.

The static figure (:mod:`cmommt.viz.plot`), the animation frames
(:mod:`cmommt.viz.animation`) and the replay page (:mod:`cmommt.viz.replay`) choose
their view here, so the three show the same part of the plane.  By default the whole
work area is shown; the view is fitted to the run only when the run covers less than
:data:`CROP_BELOW` of the area's width, and then every drawing says that it is cropped.
No matplotlib here: the replay page uses this module too.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cmommt.errors import UsageError
from cmommt.sim.result import RunResult

#: How lengths are labelled: the seed gives no unit, and neither does the simulator.
#: Resolutions a figure or frame may be drawn at [dots per inch]: below 10 nothing is
#: legible; at 1200 a frame is already about 10000 x 6000 pixels (230 MB as RGBA), and
#: the canvas grows with the square, so more ends in an out-of-memory error, not a file.
MIN_DPI, MAX_DPI = 10, 1200
LENGTH_UNIT = "length units"

#: A fitted view is used only when its width is below this fraction of the work area's;
#: a larger crop would save little room and cut the boundary into a misleading arc.
CROP_BELOW = 0.5

#: Margin around the work area in a whole-area view, as a fraction of R_work.
AREA_MARGIN = 0.05


def config_number(cfg: dict[str, Any], key: str, default: float) -> float:
    """A number from a run's config JSON; a wrong type is the file's fault (UsageError)."""
    value = cfg.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise UsageError(f"config: {key} must be a number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Ranges:
    """The radii a run was simulated with [length units] (Scenario's defaults if absent)."""

    observation: float
    """R1: a target within R1 of a robot is observed."""
    sensing: float
    """R2: a robot senses targets within R2."""
    communication: float
    """R3: robots within R3 of each other exchange what they know."""
    work: float
    """R_work: radius of the circular work area around the origin (NaN if unknown)."""

    @classmethod
    def of(cls, result: RunResult) -> Ranges:
        cfg = result.config
        return cls(config_number(cfg, "observation_range", 2600.0),
                   config_number(cfg, "sensing_range", 3000.0),
                   config_number(cfg, "communication_range", 5000.0),
                   config_number(cfg, "work_radius", float("nan")))


@dataclass(frozen=True)
class View:
    """A square view of the plane."""

    centre: tuple[float, float]
    """Centre of the view [length units]."""
    half: float
    """Half the side of the square [length units] (> 0)."""
    cropped: bool
    """Whether part of the work area lies outside the view."""

    def __post_init__(self) -> None:
        if not (np.isfinite(self.half) and self.half > 0):
            raise ValueError(f"half: must be a positive number, got {self.half!r}")

    @property
    def xlim(self) -> tuple[float, float]:
        return self.centre[0] - self.half, self.centre[0] + self.half

    @property
    def ylim(self) -> tuple[float, float]:
        return self.centre[1] - self.half, self.centre[1] + self.half


def choose_view(result: RunResult, full_area: bool | None = None,
                pad: float | None = None) -> View:
    """The view of a run: the whole work area, or fitted to the run.

    Parameters
    ----------
    result : RunResult
        The run.
    full_area : bool or None
        ``True``: the whole work area; ``False``: fitted to the run; ``None`` (default):
        the whole area unless the fitted view is narrower than :data:`CROP_BELOW` of it.
    pad : float, optional
        Room around the trajectories in a fitted view [length units]; default R3, so
        that the range circles fit.
    """
    rng = Ranges.of(result)
    Rw = rng.work
    pad = rng.communication if pad is None else pad
    pts = np.concatenate([result.robots[..., :2].reshape(-1, 2),
                          result.targets[..., :2].reshape(-1, 2)])
    lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    if not np.isfinite(Rw):
        # Files without a work radius: there is no area to show, only the run.
        half = max(0.5 * float(np.max(hi - lo)), 1.0)
        return View((float(0.5 * (lo[0] + hi[0])), float(0.5 * (lo[1] + hi[1]))), half, False)
    area_half = (1.0 + AREA_MARGIN) * Rw
    lo, hi = np.maximum(lo, -area_half), np.minimum(hi, area_half)
    half = max(0.5 * float(np.max(hi - lo)), 1.0)
    if full_area is None:
        full_area = half >= CROP_BELOW * area_half
    if full_area:
        return View((0.0, 0.0), area_half, False)
    centre = (float(0.5 * (lo[0] + hi[0])), float(0.5 * (lo[1] + hi[1])))
    # Cropped unless the square still holds the whole circle of radius R_work.
    cropped = any(abs(c) + Rw > half for c in centre)
    return View(centre, half, cropped)


def crop_note(rng: Ranges) -> str:
    """The line a cropped drawing carries, so that nobody reads the arc as the area."""
    return (f"view cropped to the run; the work area (radius {rng.work:g}, "
            f"centred at 0) extends beyond it")


__all__ = ["AREA_MARGIN", "CROP_BELOW", "LENGTH_UNIT", "Ranges", "View", "choose_view",
           "config_number", "crop_note"]
