"""What the simulator exchanges with a controller, and what it needs of one.

These types sit below the simulator so that :mod:`cmommt.sim` never imports
:mod:`cmommt.controllers`: the simulator hands a controller an :class:`Observation` per
step and receives a :class:`Command`; any object with the members of
:class:`ControllerProtocol` can be simulated.  The controllers' base class
(:class:`cmommt.controllers.base.Controller`) implements that protocol, and the registry
by name lives with the controllers, above the simulator.

A decentralized controller is written as what one robot does
(:class:`RobotControllerProtocol`): its own view and the messages it received in, its
:class:`Decision` (command and message) out.  :class:`cmommt.sim.team.Team` runs one
such controller per robot over the network layer (:mod:`cmommt.sim.network`) and answers
the simulator as one team.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from cmommt.config import Scenario
from cmommt.sim.network import Message
from cmommt.sim.views import LocalView


@dataclass(frozen=True, eq=False)
class WorldState:
    """Global truth at one step, given only to centralized controllers."""

    robots: np.ndarray   # (nR, 4)
    targets: np.ndarray  # (nT, 4)
    active: np.ndarray | None = None  # (nR,) bool robots in the team (None: all)


@dataclass(frozen=True, eq=False)
class Observation:
    """Everything a controller is given at one step."""

    step: int
    views: Sequence[LocalView]
    world: WorldState | None = None  # only for centralized controllers


@dataclass(frozen=True, eq=False)
class RobotCommand:
    """One robot's decision: acceleration plus what it did to get there.

    ``solve_time`` is NaN and ``status`` empty when no optimisation ran this step.
    """

    accel: np.ndarray                 # (2,) requested acceleration [units/s^2]
    role: str = ""                    # e.g. "mpc", "follow", "random", "track"
    solve_time: float = float("nan")  # [s] per-call update + solve time
    status: str = ""                  # solver status name, or "" / "fallback"
    deadline_missed: bool = False


@dataclass(frozen=True, eq=False)
class Command:
    """The team's decision at one step."""

    accelerations: np.ndarray                      # (nR, 2) requested
    roles: tuple[str, ...] = ()
    solve_times: np.ndarray | None = None          # (nR,) [s], NaN where none
    statuses: tuple[str, ...] = ()
    deadline_missed: np.ndarray | None = None      # (nR,) bool

    @classmethod
    def from_robots(cls, cmds: Sequence[RobotCommand]) -> Command:
        return cls(
            accelerations=np.array([c.accel for c in cmds], dtype=float).reshape(len(cmds), 2),
            roles=tuple(c.role for c in cmds),
            solve_times=np.array([c.solve_time for c in cmds], dtype=float),
            statuses=tuple(c.status for c in cmds),
            deadline_missed=np.array([c.deadline_missed for c in cmds], dtype=bool),
        )


@dataclass(frozen=True, eq=False)
class Decision:
    """What one robot decides at one step: its command and what it tells the others."""

    command: RobotCommand
    message: Message | None = None  # None: it sends nothing this step


@runtime_checkable
class RobotControllerProtocol(Protocol):
    """What one robot of a decentralized team does (run by :class:`cmommt.sim.team.Team`).

    An instance belongs to one robot for one run: it is built for that robot (with the
    robot's own random stream), called once per step, and closed at the end.
    """

    def act(self, view: LocalView, inbox: Sequence[Message]) -> Decision:
        """The robot's decision from its own view and what reached it since its last call."""

    def close(self) -> None:
        """Release what the robot holds."""


@runtime_checkable
class ControllerProtocol(Protocol):
    """What :func:`~cmommt.sim.simulator.simulate` needs of a controller.

    One run calls :meth:`reset` once, :meth:`compute` once per step, and :meth:`close`
    at the end (also when the run fails); the recorded configuration takes :attr:`name`
    and :meth:`params_dict`.
    """

    @property
    def name(self) -> str:
        """Name recorded with the run (the registry name for registered controllers)."""

    @property
    def centralized(self) -> bool:
        """Whether :meth:`compute` receives the global :class:`WorldState`."""

    def reset(self, scenario: Scenario, rngs: Sequence[np.random.Generator]) -> None:
        """Start a new run; ``rngs[i]`` is robot i's own random stream."""

    def compute(self, obs: Observation) -> Command:
        """Commands for every robot at one step."""

    def params_dict(self) -> dict[str, Any]:
        """The effective parameters, recorded with the run (JSON-serialisable)."""

    def close(self) -> None:
        """Release what the controller holds (solver sessions, ...)."""
