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


@dataclass
class _Book:
    """One robot's sightings as arrays, rows in the order first remembered."""

    ids: np.ndarray     # (k,) int
    states: np.ndarray  # (k, 4)
    steps: np.ndarray   # (k,) int
    shared: np.ndarray  # (k,) bool

    @classmethod
    def empty(cls) -> _Book:
        return cls(np.zeros(0, dtype=int), np.zeros((0, 4)), np.zeros(0, dtype=int),
                   np.zeros(0, dtype=bool))

    def slots(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(found, slot)``: which of ``ids`` are remembered, and their rows."""
        if not self.ids.size or not ids.size:
            return np.zeros(ids.shape[0], dtype=bool), np.zeros(0, dtype=int)
        order = np.argsort(self.ids)
        pos = np.minimum(np.searchsorted(self.ids[order], ids), self.ids.size - 1)
        found = self.ids[order][pos] == ids
        return found, order[pos[found]]

    def keep(self, rows: np.ndarray) -> None:
        self.ids, self.states = self.ids[rows], self.states[rows]
        self.steps, self.shared = self.steps[rows], self.shared[rows]


class TargetMemory:
    """Per-robot memory of targets (see the module docstring).

    Each robot's sightings are arrays (one row per target), so recording a view and
    predicting the lost targets cost a few numpy calls however many targets a robot
    knows -- on a crowded large team that is hundreds per robot and step.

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
        self._mem: dict[int, _Book] = {}

    def clear(self) -> None:
        """Forget everything (a new run)."""
        self._mem.clear()

    def remembered(self, robot: int) -> tuple[int, ...]:
        """Ids of the targets robot ``robot`` remembers, in the order first remembered."""
        book = self._mem.get(robot)
        return () if book is None else tuple(book.ids.tolist())

    def sightings(self, robot: int) -> dict[int, Sighting]:
        """Robot ``robot``'s last sighting of each remembered target, in that order."""
        book = self._mem.get(robot, _Book.empty())
        return {tid: Sighting(st.copy(), step, mate) for tid, st, step, mate in
                zip(book.ids.tolist(), book.states, book.steps.tolist(),
                    book.shared.tolist())}

    def record(self, view: LocalView) -> None:
        """Record this step's sightings of the view's robot under the record rule."""
        book = self._mem.setdefault(view.robot, _Book.empty())
        ids = np.asarray(view.target_ids, dtype=int)
        found, slot = book.slots(ids)
        rows = found.copy()
        # "known": every target in view; "observed": the observed ones and the already
        # remembered ones (a remembered target is refreshed whenever it is known).
        new = ~found if self.record_rule == "known" else ~found & view.observed_by_self
        states = np.asarray(view.targets, dtype=float)
        # A target known from a teammate's report was seen when the report was sent
        # (view.target_ages; 0 in the seed's world): it is remembered as that old, and
        # dead-reckoned and forgotten from then.
        seen = view.step - np.asarray(view.target_ages, dtype=int)
        if view.target_ages.any():
            # An older report does not overwrite a newer sighting.
            newer = seen[rows] >= book.steps[slot]
            rows[rows] = newer
            slot = slot[newer]
        book.states[slot] = states[rows]
        book.steps[slot] = seen[rows]
        book.shared[slot] = view.observed_by_teammate[rows]
        if np.any(new):
            book.ids = np.concatenate([book.ids, ids[new]])
            book.states = np.concatenate([book.states, states[new]])
            book.steps = np.concatenate([book.steps, seen[new]])
            book.shared = np.concatenate([book.shared,
                                          np.asarray(view.observed_by_teammate[new], bool)])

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
        book = self._mem.setdefault(view.robot, _Book.empty())
        gone = np.flatnonzero(~np.isin(book.ids, view.target_ids))
        ids, last, steps, shared = (book.ids[gone], book.states[gone], book.steps[gone],
                                    book.shared[gone])
        age = view.step - steps
        pred = last[:, 0:2] + last[:, 2:4] * (age * dt)[:, None]
        off = pred if center is None else pred - center
        keep = ~((age > max_age) | (np.hypot(off[:, 0], off[:, 1]) > radius))
        if not keep.all():
            alive = np.ones(book.ids.shape[0], dtype=bool)
            alive[gone[~keep]] = False
            book.keep(alive)
        return LostTargets(ids[keep], np.concatenate([pred, last[:, 2:4]], axis=1)[keep],
                           shared[keep], steps[keep])
