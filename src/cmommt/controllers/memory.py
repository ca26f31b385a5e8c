"""Predictive target memory: what each robot remembers of targets it no longer knows.

A-CMOMMT's predictive tracking (:mod:`cmommt.controllers.acmommt`) and the MPC's memory of
lost targets (:mod:`cmommt.controllers.mpc`) share this one implementation.  A robot keeps,
per target, its last sighting (state, step, whether a teammate observed the target then);
a target that has left the robot's view is predicted by dead reckoning,
``p + v * age * dt`` with the last seen velocity ``v``, until it is too old or its
prediction leaves a given disc, when it is forgotten.

The two controllers differ only in when a sighting is recorded (:data:`RecordRule`):

``"known"`` (A-CMOMMT)
    every target in the robot's view is recorded at every step;
``"observed"`` (MPC)
    a target is first recorded when the robot observes it itself (within R1); after that,
    every step in which the robot knows it refreshes the sighting.

Only the robot's own views enter its memory (kept per robot index), so a controller that
uses it stays decentralized.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from cmommt.sim.views import LocalView

#: When a sighting is recorded; see the module docstring.
RecordRule = Literal["known", "observed"]
RECORD_RULES: tuple[str, ...] = get_args(RecordRule)


@dataclass
class Sighting:
    """One robot's last sighting of one target."""

    state: np.ndarray  # (4,) last seen (x, y, vx, vy)
    step: int          # step of that sighting
    shared: bool       # a teammate observed the target then


@dataclass(frozen=True, eq=False)
class LostTargets:
    """Remembered targets missing from the current view, dead-reckoned to its step.

    Rows are in the order the targets were first remembered.
    """

    ids: np.ndarray     # (k,) int global target indices
    states: np.ndarray  # (k, 4) predicted (x, y) and last seen (vx, vy)
    shared: np.ndarray  # (k,) bool: a teammate observed the target at the last sighting
    seen: np.ndarray | None = None  # (k,) int: step of the last sighting


class TargetMemory:
    """Per-robot memory of targets (see the module docstring).

    Parameters
    ----------
    record : {"known", "observed"}
        When a sighting is recorded (:data:`RecordRule`).
    """

    def __init__(self, record: RecordRule) -> None:
        if record not in RECORD_RULES:
            raise ValueError(f"record must be one of {', '.join(RECORD_RULES)}, "
                             f"got {record!r}")
        self.record_rule = record
        self._mem: dict[int, dict[int, Sighting]] = {}

    def clear(self) -> None:
        """Forget everything (a new run)."""
        self._mem.clear()

    def remembered(self, robot: int) -> tuple[int, ...]:
        """Ids of the targets robot ``robot`` remembers, in the order first remembered."""
        return tuple(self._mem.get(robot, {}))

    def record(self, view: LocalView) -> None:
        """Record this step's sightings of the view's robot under the record rule."""
        mem = self._mem.setdefault(view.robot, {})
        shared = view.observed_by_teammate.tolist()
        if self.record_rule == "known":
            for tid, state, mate in zip(view.target_ids.tolist(), view.targets, shared):
                mem[tid] = Sighting(state.copy(), view.step, bool(mate))
            return
        for tid, state, own, mate in zip(view.target_ids.tolist(), view.targets,
                                         view.observed_by_self.tolist(), shared):
            if own or tid in mem:
                mem[tid] = Sighting(state.copy(), view.step, bool(mate))

    def lost(self, view: LocalView, max_age: int, dt: float, radius: float,
             center: np.ndarray | None = None) -> LostTargets:
        """The remembered targets not in ``view``, dead-reckoned to ``view.step``.

        Forgets, for good, the targets last seen more than ``max_age`` steps ago and those
        whose prediction lies farther than ``radius`` from ``center`` (the origin, i.e.
        the centre of the work area, when ``None``).

        Parameters
        ----------
        view : LocalView
            The robot's current view; its targets are not "lost".
        max_age : int
            Memory length [steps].
        dt : float
            Simulation step [s].
        radius : float
            Radius [units] of the disc a prediction must stay in.
        center : (2,) array, optional
            Centre of that disc; the origin by default.
        """
        mem = self._mem.setdefault(view.robot, {})
        seen = set(view.target_ids.tolist())
        tids = [tid for tid in mem if tid not in seen]
        sights = [mem[tid] for tid in tids]
        last = np.array([m.state for m in sights], dtype=float).reshape(-1, 4)
        steps = np.array([m.step for m in sights], dtype=int)
        age = view.step - steps
        pred = last[:, 0:2] + last[:, 2:4] * (age * dt)[:, None]
        off = pred if center is None else pred - center
        keep = ~((age > max_age) | (np.hypot(off[:, 0], off[:, 1]) > radius))
        for tid, kept in zip(tids, keep.tolist()):
            if not kept:
                del mem[tid]
        return LostTargets(np.array(tids, dtype=int)[keep],
                           np.concatenate([pred, last[:, 2:4]], axis=1)[keep],
                           np.array([m.shared for m in sights], dtype=bool)[keep], steps[keep])
