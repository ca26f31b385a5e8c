"""A team of per-robot controllers, run over the network layer as one controller.

:class:`Team` is the adapter between what one robot does
(:class:`~cmommt.sim.interface.RobotControllerProtocol`) and the simulator's loop, which
asks for the whole team's :class:`~cmommt.sim.interface.Command` once per step.  Per
step it hands each robot its own view and its inbox (:meth:`~cmommt.sim.network.Network.receive`), collects
its decision and hands the robot's message to the network, which fixes the recipients
from the robots' positions at that moment.  Nothing else passes between the robots.

Two orders of action (``sequential``):

* ``False``: all robots act at once on what was sent before the step; their messages
  are sent after every robot has acted (each robot hears the others' messages of the
  previous step);
* ``True``: robots act in the order of their indices and each one's message is sent
  before the next acts (robot ``i`` hears this step's messages of robots ``j < i`` and
  the previous step's of ``j > i``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cmommt.config import Scenario
from cmommt.sim.interface import Command, Decision, Observation, RobotControllerProtocol
from cmommt.sim.network import Message, Network, channel_of
from cmommt.sim.views import LocalView
from cmommt.sim.world import CHANNEL_STREAM, extra_stream

__all__ = ["Team", "network_of"]


def network_of(scenario: Scenario) -> Network:
    """The network of a run: the scenario's channel (:func:`channel_of`), its losses
    drawn from the run's ``CHANNEL_STREAM`` (the same links up as the views' reports)."""
    return Network(channel_of(scenario), scenario.n_robots,
                   rng=extra_stream(scenario.seed, CHANNEL_STREAM))


class Team:
    """Per-robot controllers acting as one team (see the module docstring).

    Parameters
    ----------
    robots : sequence of RobotControllerProtocol
        ``robots[i]`` is robot ``i``'s controller.
    network : Network
        Delivers the robots' messages.
    sequential : bool
        The order of action (module docstring).

    Attributes
    ----------
    heard : dict of int to tuple of int
        After each step, the senders of the messages each robot read in it.
    """

    def __init__(self, robots: Sequence[RobotControllerProtocol], network: Network,
                 sequential: bool = False) -> None:
        if len(robots) != network.n_robots:
            raise ValueError(f"robots: one controller per robot of the network "
                             f"({network.n_robots}), got {len(robots)}")
        self.robots = tuple(robots)
        self.network = network
        self.sequential = bool(sequential)
        self.heard: dict[int, tuple[int, ...]] = {}

    def step(self, obs: Observation) -> Command:
        """Every robot's decision at one step, its messages handed to the network."""
        views = sorted(obs.views, key=lambda v: v.robot)
        if [v.robot for v in views] != list(range(len(self.robots))):
            raise ValueError(f"obs.views: one view per robot 0 .. {len(self.robots) - 1}, "
                             f"got robots {[v.robot for v in views]}")
        # Robot-robot distances only when a message is sent: n_R^2 per step otherwise.
        distances: np.ndarray | None = None

        def now() -> np.ndarray:
            nonlocal distances
            if distances is None:
                distances = _distances(views)
            return distances

        decisions: list[Decision] = []
        held: list[Message] = []
        self.heard = {}
        for view in views:
            inbox = self.network.receive(view.robot, obs.step)
            self.heard[view.robot] = tuple(m.sender for m in inbox)
            decision = self.robots[view.robot].act(view, inbox)
            decisions.append(decision)
            if decision.message is not None:
                if self.sequential:
                    self.network.send([decision.message], now())
                else:
                    held.append(decision.message)
        if held:
            self.network.send(held, now())
        return Command.from_robots([d.command for d in decisions])

    def close(self) -> None:
        """Close every robot's controller."""
        for robot in self.robots:
            robot.close()


def _distances(views: Sequence[LocalView]) -> np.ndarray:
    """``(n, n)`` robot-robot distances now, from the robots' own states in their views."""
    positions = np.array([v.state[0:2] for v in views]).reshape(-1, 2)
    diff = positions[:, None, :] - positions[None, :, :]
    return np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
