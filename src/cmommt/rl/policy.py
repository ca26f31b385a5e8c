"""Running a registered controller as the policy of :class:`~cmommt.rl.env.CmommtParallelEnv`.

The wrapper hands the controller what ``simulate`` hands it, taken from the env: the
full local views of the current step (:meth:`~cmommt.rl.env.CmommtParallelEnv.local_views`),
the world state for centralized controllers, and, at reset, the episode's scenario and
the robots' own random streams.  So a controller driven through the env makes the same
decisions as in ``simulate`` and the two runs agree bit for bit.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from cmommt.controllers import Controller, make_controller
from cmommt.rl.env import CmommtParallelEnv, agent_name
from cmommt.sim.interface import Command, Observation
from cmommt.sim.result import RunResult


class ControllerPolicy:
    """A :class:`~cmommt.controllers.base.Controller` acting as a multi-agent policy.

    Parameters
    ----------
    controller : Controller or str
        An instance or a registered name.
    params : mapping, optional
        Parameters for a controller given by name.

    Examples
    --------
    >>> env = CmommtParallelEnv(Scenario(steps=50))        # doctest: +SKIP
    >>> policy = ControllerPolicy("random")                 # doctest: +SKIP
    >>> obs, infos = env.reset(seed=3)                      # doctest: +SKIP
    >>> policy.reset(env)                                   # doctest: +SKIP
    >>> while env.agents:                                   # doctest: +SKIP
    ...     obs, rew, term, trunc, infos = env.step(policy.actions(env))
    """

    def __init__(self, controller: Controller | str,
                 params: Mapping[str, Any] | None = None) -> None:
        self.controller = (make_controller(controller, params) if isinstance(controller, str)
                           else controller)
        self.last_command: Command | None = None

    @property
    def name(self) -> str:
        return self.controller.name

    def reset(self, env: CmommtParallelEnv) -> None:
        """Start the controller on the env's current episode (call after ``env.reset``)."""
        self.controller.reset(env.scenario, env.robot_rngs)

    def actions(self, env: CmommtParallelEnv) -> dict[str, np.ndarray]:
        """The controller's requested accelerations for the env's current step."""
        ctrl = self.controller
        world = env.world_state() if ctrl.centralized else None
        cmd = ctrl.compute(Observation(step=env.step_count, views=env.local_views(), world=world))
        self.last_command = cmd
        u = np.asarray(cmd.accelerations, dtype=float).reshape(len(env.possible_agents), 2)
        return {agent_name(i): u[i] for i in range(u.shape[0]) if agent_name(i) in env.agents}

    def close(self) -> None:
        self.controller.close()


def run_episode(env: CmommtParallelEnv, policy: ControllerPolicy, seed: int | None = None
                ) -> tuple[RunResult, float]:
    """Run one full episode; returns ``(env.result(...), mean shared reward)``."""
    env.reset(seed=seed)
    total, steps = 0.0, 0
    try:
        policy.reset(env)
        while env.agents:
            _, rewards, _, _, _ = env.step(policy.actions(env))
            total += next(iter(rewards.values()))
            steps += 1
    finally:
        policy.close()
    return env.result(controller=policy.name), total / steps
