"""Parker's A-CMOMMT (weighted local force vectors) and its unweighted ``local`` variant.

Parker, L. E. (2002), "Distributed algorithms for multi-robot observation of multiple
moving targets", *Autonomous Robots* 12(3).  Each robot ``l`` sums force vectors:

* an attraction ``f_lk`` towards every target ``k`` it knows, whose signed magnitude is
  the piecewise-linear function :func:`target_force_magnitude` of the distance (repulsive
  below ``do1``, rising to full attraction at ``do2``, full attraction up to ``do3`` and
  falling to zero at the predictive tracking range ``do4``);
* a repulsion ``g_li`` from every teammate ``i`` it knows (:func:`robot_force_magnitude`:
  full below ``dr1``, fading to zero at ``dr2``);

``F_l = sum_k w_lk f_lk + sum_i g_li``.  A-CMOMMT lowers the weight ``w_lk`` of a target
that a teammate already observes, which spreads the robots over the targets; ``local``
uses ``w_lk = 1`` throughout (Parker's "Local" comparison algorithm).

The robot heads along ``F_l``; its desired speed follows :attr:`ForceFieldParams.speed_rule`
and is turned into an acceleration by
:func:`~cmommt.controllers.baselines.velocity_tracking`.  A robot on which no target
force acts wanders (the correlated random walk of :mod:`cmommt.controllers.baselines`,
pushed away from close teammates).

Predictive tracking: a target that drops out of a robot's view is kept, at its
dead-reckoned position ``p + v * age * dt``, for at most ``memory_steps`` steps and only
while that predicted position is within ``do4``.  The memory holds only what this robot
itself has seen (each robot's controller has its own, new in every run), so the
controller stays decentralized.  See ``docs/acmommt.md`` for the parameter sources.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cmommt.config import Scenario
from cmommt.controllers.base import DecentralizedController, RobotController, register_controller
from cmommt.controllers.baselines import RandomWalk, velocity_tracking
from cmommt.controllers.memory import TargetMemory
from cmommt.errors import ConfigError
from cmommt.sim.interface import Decision, RobotCommand
from cmommt.sim.network import Message
from cmommt.sim.views import LocalView
from cmommt.validation import check_int, check_real

#: Speed rules, see :attr:`ForceFieldParams.speed_rule`.
SPEED_RULES = ("proportional", "constant")


def target_force_magnitude(d: np.ndarray, do1: float, do2: float, do3: float,
                           do4: float) -> np.ndarray:
    """Signed magnitude of the robot-target force at distance ``d`` (Parker 2002).

    ``-1`` at ``d = 0`` rising linearly to ``0`` at ``do1`` (too close: back off), to
    ``+1`` at ``do2``, ``+1`` up to ``do3``, then falling linearly to ``0`` at ``do4``
    (the predictive tracking range) and ``0`` beyond.  Positive attracts.

    Parameters
    ----------
    d : array_like
        Distances [units], ``>= 0``.
    do1, do2, do3, do4 : float
        Breakpoints [units], ``0 < do1 < do2 < do3 < do4``.

    Returns
    -------
    ndarray
        Magnitudes in ``[-1, 1]``, same shape as ``d``.
    """
    return np.interp(d, (0.0, do1, do2, do3, do4), (-1.0, 0.0, 1.0, 1.0, 0.0), right=0.0)


def robot_force_magnitude(d: np.ndarray, dr1: float, dr2: float) -> np.ndarray:
    """Signed magnitude of the robot-robot force at distance ``d`` (Parker 2002).

    ``-1`` (full repulsion) up to ``dr1``, rising linearly to ``0`` at ``dr2``, ``0``
    beyond; never attractive.

    Parameters
    ----------
    d : array_like
        Distances [units], ``>= 0``.
    dr1, dr2 : float
        Breakpoints [units], ``0 < dr1 < dr2``.
    """
    return np.interp(d, (dr1, dr2), (-1.0, 0.0), left=-1.0, right=0.0)


@dataclass(frozen=True)
class ForceFieldParams:
    """Parameters shared by ``acmommt`` and ``local``.

    Distances are given as ratios of ``do3``; ``do3`` itself defaults to the scenario's
    observation range R1 (see ``docs/acmommt.md`` for the sources of each value).
    """

    do3: float | None = None
    """End of full attraction [units]; ``None`` uses the scenario's R1 (observation_range)."""
    do1_ratio: float = 0.16
    """``do1 / do3``: below ``do1`` a target repels (the robot keeps its distance)."""
    do2_ratio: float = 0.32
    """``do2 / do3``: attraction reaches full strength at ``do2``."""
    predictive_ratio: float = 1.2
    """``do4 / do3``: the predictive tracking range, where attraction has faded to zero."""
    dr1_ratio: float = 0.5
    """``dr1 / do3``: full robot-robot repulsion below ``dr1``."""
    dr2_ratio: float = 0.8
    """``dr2 / do3``: robot-robot repulsion has faded to zero at ``dr2``."""
    speed_rule: str = "proportional"
    """``"proportional"``: desired speed ``v_max * min(1, |F|)`` along ``F``, so the robot
    slows to a stop where attraction and repulsion balance (the comfort zone around
    ``do1``) and moves at full speed once any full-strength force acts; ``"constant"``:
    always ``v_max`` along ``F`` (the normalised resultant)."""
    memory_steps: int = 20
    """Predictive tracking memory [steps]: how long a target that left the robot's view
    is still followed at its dead-reckoned position (0 disables predictive tracking)."""
    wander_speed: float = 200.0
    """Speed [units/s] of the random walk when no target force acts (capped by v_max)."""
    wander_turn_probability: float = 0.05
    """Probability per step of a new wander heading."""
    wander_max_turn_deg: float = 90.0
    """A wander heading change is uniform within +/- this angle [deg]."""

    def __post_init__(self) -> None:
        if self.do3 is not None:
            check_real("do3", self.do3, 0.0)
        check_real("do1_ratio", self.do1_ratio, 0.0)
        check_real("do2_ratio", self.do2_ratio, 0.0)
        check_real("predictive_ratio", self.predictive_ratio, 0.0)
        check_real("dr1_ratio", self.dr1_ratio, 0.0)
        check_real("dr2_ratio", self.dr2_ratio, 0.0)
        # The magnitude functions are only well defined for strictly ordered breakpoints.
        if not self.do1_ratio < self.do2_ratio:
            raise ConfigError("do2_ratio", f"must be > do1_ratio ({self.do1_ratio:g}), "
                              f"got {self.do2_ratio:g}")
        if not self.do2_ratio < 1.0:
            raise ConfigError("do2_ratio", f"must be < 1 (do2 < do3), got {self.do2_ratio:g}")
        if not self.predictive_ratio > 1.0:
            raise ConfigError("predictive_ratio", f"must be > 1 (do4 > do3), "
                              f"got {self.predictive_ratio:g}")
        if not self.dr1_ratio < self.dr2_ratio:
            raise ConfigError("dr2_ratio", f"must be > dr1_ratio ({self.dr1_ratio:g}), "
                              f"got {self.dr2_ratio:g}")
        if self.speed_rule not in SPEED_RULES:
            raise ConfigError("speed_rule", f"must be one of {', '.join(SPEED_RULES)}, "
                              f"got {self.speed_rule!r}")
        check_int("memory_steps", self.memory_steps, 0, 1_000_000)
        check_real("wander_speed", self.wander_speed, 0.0)
        check_real("wander_turn_probability", self.wander_turn_probability, 0.0, 1.0,
                     lo_open=False)
        check_real("wander_max_turn_deg", self.wander_max_turn_deg, 0.0, 180.0,
                     lo_open=False)


@dataclass(frozen=True)
class ACMOMMTParams(ForceFieldParams):
    """Parameters of ``acmommt``: those of ``local`` plus the cooperation weight."""

    shared_weight: float = 0.25
    """``w_lk`` of a target that a teammate within R3 observes (1 for all others)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        check_real("shared_weight", self.shared_weight, 0.0, 1.0, lo_open=False)


class ForceFieldRobot(RobotController):
    """One robot of ``local`` (and, with its weights, of ``acmommt``): it reads no messages;
    what it knows of its teammates is in its view."""

    params: ForceFieldParams

    def __init__(self, params: ForceFieldParams, scenario: Scenario, robot: int,
                 rng: np.random.Generator) -> None:
        super().__init__(params, scenario, robot, rng)
        p = params
        do3 = float(p.do3) if p.do3 is not None else float(scenario.observation_range)
        self.do = (p.do1_ratio * do3, p.do2_ratio * do3, do3, p.predictive_ratio * do3)
        self.dr = (p.dr1_ratio * do3, p.dr2_ratio * do3)
        self.walk = RandomWalk(p.wander_speed, p.wander_turn_probability, p.wander_max_turn_deg)
        # Every known target is recorded; a prediction beyond do4 is forgotten.
        self.memory = TargetMemory(record="known")
        # Whether the robot wandered last step, to hand its current heading to the walk.
        self.wandering = False

    def _weights(self, observed_by_teammate: np.ndarray) -> np.ndarray:
        """``w_lk`` for targets flagged as observed by a teammate or not."""
        return np.ones(observed_by_teammate.shape[0])

    # ------------------------------------------------------------------ forces
    def _target_set(self, view: LocalView) -> tuple[np.ndarray, np.ndarray]:
        """Positions ``(m, 2)`` and weights ``(m,)`` of the seen plus predicted targets."""
        pos = view.targets[:, 0:2]
        w = self._weights(view.observed_by_teammate)
        p = self.params
        if p.memory_steps == 0:
            return pos, w
        self.memory.record(view)
        # Parker tracks a lost target only out to the predictive tracking range; a
        # stale prediction (older than the memory) is no better than a guess.
        lost = self.memory.lost(view, p.memory_steps, self.scenario.dt, radius=self.do[3],
                                center=view.state[0:2])
        if not lost.ids.size:
            return pos, w
        pos = np.vstack([pos, lost.states[:, 0:2]])
        w = np.concatenate([w, self._weights(lost.shared)])
        return pos, w

    def forces(self, view: LocalView) -> tuple[np.ndarray, np.ndarray]:
        """``(F_targets, F_robots)``: the weighted target and the robot resultants (2,)."""
        me = view.state[0:2]
        pos, w = self._target_set(view)
        f_t = np.zeros(2)
        if pos.shape[0]:
            rel = pos - me
            d = np.sqrt(np.einsum("ij,ij->i", rel, rel))
            mag = w * target_force_magnitude(d, *self.do)
            # A target exactly on top of the robot has no direction: it adds nothing.
            scale = np.divide(mag, d, out=np.zeros_like(d), where=d > 0.0)
            f_t = scale @ rel
        f_r = np.zeros(2)
        if view.n_teammates:
            rel = view.teammates[:, 0:2] - me
            d = np.sqrt(np.einsum("ij,ij->i", rel, rel))
            mag = robot_force_magnitude(d, *self.dr)
            scale = np.divide(mag, d, out=np.zeros_like(d), where=d > 0.0)
            f_r = scale @ rel
        return f_t, f_r

    # ------------------------------------------------------------------ act
    def act(self, view: LocalView, inbox: Sequence[Message]) -> Decision:
        return Decision(self.command(view))

    def command(self, view: LocalView) -> RobotCommand:
        """The robot's command from its view."""
        sc = self.scenario
        f_t, f_r = self.forces(view)
        v_max = sc.robot_max_speed
        if np.any(f_t != 0.0):
            self.wandering = False
            f = f_t + f_r
            norm = float(np.hypot(f[0], f[1]))
            if norm == 0.0:
                # Forces balance exactly: hold position (Parker's robot has nowhere to go).
                v_des = np.zeros(2)
            elif self.params.speed_rule == "constant":
                v_des = (v_max / norm) * f
            else:
                v_des = (v_max * min(1.0, norm) / norm) * f
            return RobotCommand(accel=velocity_tracking(view.state, v_des, sc.dt,
                                                        sc.robot_max_accel), role="track")
        # No target pulls: wander.  On entering the wander state, start from the current
        # heading so the robot does not turn around at random after losing its targets.
        v = view.state[2:4]
        if not self.wandering and np.any(v != 0.0):
            self.walk.heading[view.robot] = float(np.arctan2(v[1], v[0]))
        self.wandering = True
        u = self.walk.accel(view, self.rng, sc.dt, v_max, sc.robot_max_accel, sc.work_radius)
        if np.any(f_r != 0.0):
            # Wandering teammates still repel each other (Parker's robot-robot forces
            # act regardless of targets), so two searchers do not search the same ground.
            v_des = view.state[2:4] + u * sc.dt + v_max * f_r
            speed = float(np.hypot(v_des[0], v_des[1]))
            if speed > v_max:
                v_des *= v_max / speed
            u = velocity_tracking(view.state, v_des, sc.dt, sc.robot_max_accel)
        return RobotCommand(accel=u, role="wander")


class ACMOMMTRobot(ForceFieldRobot):
    """One robot of ``acmommt``: targets a teammate observes attract with ``shared_weight``."""

    params: ACMOMMTParams

    def _weights(self, observed_by_teammate: np.ndarray) -> np.ndarray:
        return np.where(observed_by_teammate, self.params.shared_weight, 1.0)


@register_controller
class ACMOMMT(DecentralizedController):
    """Parker's A-CMOMMT: targets a teammate observes attract with ``shared_weight``."""

    name = "acmommt"
    description = "Parker's A-CMOMMT: weighted local force vectors with predictive tracking"
    Params = ACMOMMTParams
    Robot = ACMOMMTRobot


@register_controller
class LocalForces(DecentralizedController):
    """Parker's "Local" comparison: A-CMOMMT's forces with every weight equal to 1."""

    name = "local"
    description = "A-CMOMMT's local force vectors without cooperation weights (Parker's Local)"
    Params = ForceFieldParams
    Robot = ForceFieldRobot
