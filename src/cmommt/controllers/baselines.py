"""Simple baselines: a correlated random walk.

``random``: every robot wanders on its own, ignoring targets: it keeps a heading and
cruises at ``speed``, and at each step turns by a random angle with probability
``turn_probability`` (the same kind of motion the targets make).  It is the floor any
controller must beat.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from collections.abc import Sequence

from cmommt.config import Scenario
from cmommt.controllers.base import DecentralizedController, RobotController, register_controller
from cmommt.sim.interface import Decision, RobotCommand
from cmommt.sim.network import Message
from cmommt.sim.views import LocalView
from cmommt.validation import check_real


def velocity_tracking(state: np.ndarray, v_des: np.ndarray, dt: float, a_max: float) -> np.ndarray:
    """Acceleration that reaches velocity ``v_des`` as fast as the component bound allows."""
    return np.clip((v_des - state[2:4]) / dt, -a_max, a_max)


@dataclass(frozen=True)
class RandomWalkParams:
    speed: float = 200.0
    """Cruise speed [units/s] (capped by the robot's maximum speed)."""
    turn_probability: float = 0.05
    """Probability per step of a new heading."""
    max_turn_angle_deg: float = 90.0
    """A heading change is uniform within +/- this angle [deg]."""

    def __post_init__(self) -> None:
        check_real("speed", self.speed, 0.0)
        check_real("turn_probability", self.turn_probability, 0.0, 1.0, lo_open=False)
        check_real("max_turn_angle_deg", self.max_turn_angle_deg, 0.0, 180.0, lo_open=False)


class RandomWalk:
    """Per-robot correlated random walk, reused by controllers as their search behaviour."""

    def __init__(self, speed: float, turn_probability: float, max_turn_angle_deg: float) -> None:
        self.speed = speed
        self.turn_probability = turn_probability
        self.max_turn = np.deg2rad(max_turn_angle_deg)
        self.heading: dict[int, float] = {}

    def reset(self) -> None:
        self.heading.clear()

    def accel(self, view: LocalView, rng: np.random.Generator, dt: float, v_max: float,
              a_max: float, work_radius: float) -> np.ndarray:
        # Draw the same numbers every step so the robot's stream stays aligned.
        u_turn, angle, fresh = rng.random(), rng.uniform(-self.max_turn, self.max_turn), rng.uniform(0, 2 * np.pi)
        h = self.heading.get(view.robot)
        if h is None:
            h = fresh
        elif u_turn < self.turn_probability:
            h += angle
        p = view.state[0:2]
        # Near the rim, head back inwards (the simulator would stop the robot anyway).
        if np.linalg.norm(p) > 0.9 * work_radius and np.dot(p, [np.cos(h), np.sin(h)]) > 0:
            h = float(np.arctan2(-p[1], -p[0]) + angle / 2)
        self.heading[view.robot] = h
        speed = min(self.speed, v_max)
        return velocity_tracking(view.state, speed * np.array([np.cos(h), np.sin(h)]), dt, a_max)


class RandomRobot(RobotController):
    """One robot of ``random``: its own walk on its own stream, deaf to the others."""

    def __init__(self, params: RandomWalkParams, scenario: Scenario, robot: int,
                 rng: np.random.Generator) -> None:
        super().__init__(params, scenario, robot, rng)
        self.walk = RandomWalk(params.speed, params.turn_probability, params.max_turn_angle_deg)

    def act(self, view: LocalView, inbox: Sequence[Message]) -> Decision:
        sc = self.scenario
        u = self.walk.accel(view, self.rng, sc.dt, sc.robot_max_speed, sc.robot_max_accel,
                            sc.work_radius)
        return Decision(RobotCommand(accel=u, role="random"))


@register_controller
class RandomController(DecentralizedController):
    name = "random"
    description = "correlated random walk that ignores targets (floor baseline)"
    Params = RandomWalkParams
    Robot = RandomRobot
