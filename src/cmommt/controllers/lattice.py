"""Receding-horizon lattice plans with plan exchange (``lattice``): a decentralized team.

Every ``replan`` steps each robot plans its best path over the next ``horizon`` steps on
the motion lattice (:func:`cmommt.lattice.plan_robot`, exact dynamic programming) from
its current state, for the (target, step) pairs that no teammate's plan covers, and then
follows it exactly: the simulator applies lattice accelerations unchanged, so the robot
stays on its plan until the next replan.  What a robot knows is its own view, its memory
of it, and what reaches it through the network (:mod:`cmommt.sim.network`):

* targets: the ones in its view now, the ones its teammates report observing (their
  messages), and, for ``memory`` steps after the last sighting, the ones it knew before;
  each is predicted from its last sighting by straight-line motion reflected at the rim
  (:func:`cmommt.lattice.straight`), over the sighting's age plus the horizon;
* teammates: their plans, from their messages (:class:`LatticeMessage`: the planned
  positions from the step the plan was made).  A plan is shifted by its age and used
  only while the message carrying it is at most ``plan_age`` steps old; past its end a
  teammate is taken to stay where its plan ends.

Nothing in an inbox is assumed current or complete: a message's age is the receiver's
step minus ``message.step``, a report is dead-reckoned over it, and a robot whose
teammate's plan does not reach it plans as if that teammate were absent.

Order within a step: the robots act in turn (:class:`cmommt.sim.team.Team` with
``sequential``), so robot ``i`` plans on this step's plans of the robots before it and
on the earlier plans of those after it.  That is a pass of coordinate ascent over the
team's plans (as the clairvoyant team's greedy pass, :mod:`cmommt.analysis.clairvoyant`)
and needs no tie rule: no two robots both give up a target because each counted on the
other, which all-at-once planning on the previous step's plans would allow.

A state off the lattice (a start with a velocity that is not ``a dt m`` for an integer
``m``, or a state the simulator's limits changed) is brought onto it in one step: the
robot commands the nearest lattice velocity its acceleration bound reaches (that keeps
the work-area invariant) and plans from the state that command leads to.
``docs/lattice.md`` has the measurements; an option ``seek_steps`` (``mpc-coop``'s
``seek`` for a plan worth nothing) did not pay and was removed (commit a10e0bb has it).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cmommt.config import Scenario
from cmommt.controllers.base import DecentralizedController, RobotController, register_controller
from cmommt.controllers.baselines import velocity_tracking
from cmommt.errors import ConfigError, UsageError
from cmommt.lattice import Lattice, plan_robot, straight
from cmommt.sim.bounds import work_area_margin
from cmommt.sim.interface import Decision, RobotCommand
from cmommt.sim.network import Message
from cmommt.sim.views import LocalView
from cmommt.validation import check_bool_fields, check_int, check_real

__all__ = ["LatticeController", "LatticeMessage", "LatticeParams", "LatticeRobot"]


@dataclass(frozen=True)
class LatticeParams:
    """Parameters of ``lattice`` (module docstring); ``docs/lattice.md`` has the screen."""

    horizon: int = 30
    """[steps] Length of a plan (shorter near the end of the run), in [1, 1000]."""
    replan: int = 5
    """[steps] A robot plans at the steps that are multiples of this (and whenever it is
    off its plan), in [1, horizon]."""
    memory: int = 20
    """[steps] A target is planned for up to this many steps after its last sighting
    (own or reported), dead-reckoned, in [0, 1000000]."""
    plan_age: int = 10
    """[steps] A teammate's plan counts while the message carrying it is at most this
    old, in [0, 1000000]."""
    message_range: float | None = None
    """[units] Range of a message; ``None`` = as far as the channel carries (R3)."""
    sequential: bool = True
    """Robots plan in turn within a step (module docstring); off: all at once on the
    previous step's messages."""

    def __post_init__(self) -> None:
        check_int("horizon", self.horizon, 1, 1000)
        check_int("replan", self.replan, 1, self.horizon)
        check_int("memory", self.memory, 0, 1_000_000)
        check_int("plan_age", self.plan_age, 0, 1_000_000)
        if self.message_range is not None:
            check_real("message_range", self.message_range, 0.0)
        check_bool_fields(self)


@dataclass(frozen=True, eq=False)
class LatticeMessage(Message):
    """What one robot of ``lattice`` sends at every step (every array a copy).

    ``step`` is the step it is sent at; ``reach`` is ``message_range``.

    Attributes
    ----------
    plan_step : int
        Step of the plan's first position (the step the plan was made at).
    positions : (n+1, 2) array
        [units] Planned positions at ``plan_step + k``, ``k = 0..n``.
    target_ids : (q,) int array
        Targets the sender observes itself at ``step`` (first-hand, nothing relayed).
    target_states : (q, 4) array
        Their states ``(x, y, vx, vy)`` at ``step``.
    """

    plan_step: int
    positions: np.ndarray
    target_ids: np.ndarray
    target_states: np.ndarray

    def positions_at(self, step: int, steps: int) -> np.ndarray:
        """``(steps+1, 2)`` planned positions at ``step + k``; beyond the plan, its last."""
        k = np.clip(np.arange(steps + 1) + (step - self.plan_step), 0,
                    self.positions.shape[0] - 1)
        return self.positions[k]


class LatticeRobot(RobotController):
    """One robot of ``lattice`` (module docstring): its knowledge of the targets, the
    teammates' latest messages, and its own current plan."""

    params: LatticeParams

    def __init__(self, params: LatticeParams, scenario: Scenario, robot: int,
                 rng: np.random.Generator) -> None:
        super().__init__(params, scenario, robot, rng)
        sc = scenario
        self.lattice = Lattice.of(sc.dt, sc.robot_max_speed, sc.robot_max_accel)
        self._unit = sc.robot_max_accel * sc.dt           # velocity of one lattice index
        self._tol = 1e-9 * sc.work_radius                 # as plan_robot's margin test
        # Knowledge of targets: last sighting (state, step) per id.
        self._ids = np.zeros(0, dtype=int)
        self._states = np.zeros((0, 4))
        self._seen = np.zeros(0, dtype=int)
        self._mates: dict[int, LatticeMessage] = {}
        # Own plan: step of its k = 0, positions (n+1, 2), velocities (n+1, 2) and
        # accelerations (n, 2) to apply.
        self._plan_step = -1
        self._positions = np.zeros((0, 2))
        self._velocities = np.zeros((0, 2))
        self._accels = np.zeros((0, 2))

    # ------------------------------------------------------------------ knowledge
    def _learn(self, ids: np.ndarray, states: np.ndarray, seen: np.ndarray) -> None:
        """Keep, per target, the freshest sighting (earlier entries win ties)."""
        all_ids = np.concatenate([self._ids, ids]).astype(int)
        all_states = np.vstack([self._states, states.reshape(-1, 4)])
        all_seen = np.concatenate([self._seen, seen]).astype(int)
        order = np.lexsort((np.arange(all_ids.size), -all_seen, all_ids))
        first = np.ones(order.size, dtype=bool)
        first[1:] = all_ids[order][1:] != all_ids[order][:-1]
        pick = order[first]
        self._ids, self._states, self._seen = all_ids[pick], all_states[pick], all_seen[pick]

    def _record(self, view: LocalView, inbox: Sequence[LatticeMessage]) -> None:
        t = view.step
        self._learn(np.asarray(view.target_ids, dtype=int), np.asarray(view.targets, float),
                    np.full(view.n_targets, t))
        for m in inbox:
            self._learn(m.target_ids, m.target_states, np.full(m.target_ids.size, m.step))
            old = self._mates.get(m.sender)
            if old is None or m.step >= old.step:
                self._mates[m.sender] = m
        keep = t - self._seen <= self.params.memory
        self._ids, self._states, self._seen = (self._ids[keep], self._states[keep],
                                               self._seen[keep])

    def predictions(self, step: int, steps: int) -> tuple[np.ndarray, np.ndarray]:
        """``(ids, (steps+1, n, 2))``: known targets and their straight-line positions at
        ``step + k`` from their last sighting."""
        sc = self.scenario
        age = step - self._seen
        far = int(age.max(initial=0))
        track = straight(self._states, far + steps, sc.dt, sc.work_radius)
        k = age[None, :] + np.arange(steps + 1)[:, None]
        return self._ids, track[k, np.arange(self._ids.size)[None, :]]

    def free_weights(self, step: int, pred: np.ndarray) -> np.ndarray:
        """``(steps+1, n)`` int: 1 where no teammate's usable plan observes the target."""
        sc, p = self.scenario, self.params
        steps = pred.shape[0] - 1
        covered = np.zeros(pred.shape[:2], dtype=bool)
        for sender in sorted(self._mates):
            m = self._mates[sender]
            if step - m.step > p.plan_age:
                continue
            d = pred - m.positions_at(step, steps)[:, None, :]
            covered |= np.sqrt(np.einsum("tjk,tjk->tj", d, d)) <= sc.observation_range
        return (~covered).astype(np.int64)

    # ------------------------------------------------------------------ motion
    def _lattice_index(self, velocity: np.ndarray) -> tuple[int, int] | None:
        """The lattice index ``m`` of ``velocity`` if it is one (to rounding), else None."""
        m = velocity / self._unit
        r = np.rint(m)
        if np.abs(m - r).max() > 1e-9 or not (self.lattice.velocities == r).all(axis=1).any():
            return None
        return int(r[0]), int(r[1])

    def _on_plan(self, view: LocalView) -> bool:
        k = view.step - self._plan_step
        if self._plan_step < 0 or not 0 <= k < self._accels.shape[0]:
            return False
        scale = 1e-9 * (1.0 + self.scenario.work_radius)
        return bool(np.abs(view.state[0:2] - self._positions[k]).max() <= scale
                    and np.abs(view.state[2:4] - self._velocities[k]).max() <= scale)

    def _entry(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Command and next state that bring an off-lattice state onto the lattice.

        Among the lattice velocities one step of the acceleration bound reaches, the
        nearest whose next state keeps the work-area invariant (with the lattice's
        tolerance); ``None`` if none does.
        """
        sc = self.scenario
        v = state[2:4]
        cand = self.lattice.velocities * self._unit
        u = (cand - v) / sc.dt
        ok = np.abs(u).max(axis=1) <= sc.robot_max_accel * (1.0 + 1e-12)
        u = np.clip(u, -sc.robot_max_accel, sc.robot_max_accel)
        p_next = state[0:2] + v * sc.dt + 0.5 * u * sc.dt ** 2
        v_next = v + u * sc.dt
        margin = work_area_margin(p_next, v_next, sc.robot_max_accel, sc.dt, sc.work_radius)
        ok &= margin >= self._tol
        if not ok.any():
            return None
        dist = np.where(ok, np.abs(cand - v).sum(axis=1), np.inf)
        best = int(np.argmin(dist))
        return u[best], np.concatenate([p_next[best], cand[best]])

    def _plan(self, view: LocalView) -> bool:
        """A new plan from the robot's state (``False``: no lattice path found)."""
        sc, p = self.scenario, self.params
        t, state = view.step, np.asarray(view.state, dtype=float)
        steps = min(p.horizon, sc.steps - t)
        head_u = np.zeros((0, 2))
        head_p, head_v = state[None, 0:2], state[None, 2:4]
        start = state
        m0 = self._lattice_index(state[2:4])
        margin = work_area_margin(state[None, 0:2], state[None, 2:4], sc.robot_max_accel,
                                  sc.dt, sc.work_radius)[0]
        if m0 is None or margin < self._tol:
            entry = self._entry(state)
            if entry is None:
                return False
            u0, start = entry
            head_u = u0[None, :]
            steps -= 1
            m0 = self._lattice_index(start[2:4])
            assert m0 is not None
        positions, velocities, accels = head_p, head_v, head_u
        if steps >= 1:
            later = t + head_u.shape[0]   # the step of the plan's start
            _, pred = self.predictions(later, steps)
            try:
                plan = plan_robot(pred, self.free_weights(later, pred), start[0:2],
                                  observation_range=sc.observation_range,
                                  work_radius=sc.work_radius, dt=sc.dt,
                                  v_max=sc.robot_max_speed, a_max=sc.robot_max_accel,
                                  start_velocity=m0)
            except UsageError:
                return False
            # The plan's k = 0 is the robot's state now, or after the entry step.
            positions = np.vstack([head_p[:head_u.shape[0]], plan.positions])
            velocities = np.vstack([head_v[:head_u.shape[0]], plan.velocity * self._unit])
            accels = np.vstack([head_u, plan.accelerations])
        elif head_u.size:
            positions = np.vstack([head_p, start[None, 0:2]])
            velocities = np.vstack([head_v, start[None, 2:4]])
        self._plan_step = t
        self._positions, self._velocities, self._accels = positions, velocities, accels
        return True

    # ------------------------------------------------------------------ the step
    def act(self, view: LocalView, inbox: Sequence[Message]) -> Decision:
        sc, p = self.scenario, self.params
        t = view.step
        self._record(view, [m for m in inbox if isinstance(m, LatticeMessage)])
        solve_time = float("nan")
        role = "lattice"
        if t % p.replan == 0 or not self._on_plan(view):
            t0 = time.perf_counter()
            planned = self._plan(view)
            solve_time = time.perf_counter() - t0
            role = "plan"
            if not planned:
                self._plan_step = -1
        k = t - self._plan_step
        if self._plan_step >= 0 and 0 <= k < self._accels.shape[0]:
            accel = self._accels[k].copy()
        else:  # no lattice path: brake, and try again at the next step
            accel = velocity_tracking(view.state, np.zeros(2), sc.dt, sc.robot_max_accel)
            role = "brake"
            self._plan_step = -1
        return Decision(RobotCommand(accel=accel, role=role, solve_time=solve_time),
                        self._message(view))

    def _message(self, view: LocalView) -> LatticeMessage:
        if self._plan_step >= 0:
            plan_step, positions = self._plan_step, self._positions.copy()
        else:  # no plan: its drift over the horizon
            k = np.arange(self.params.horizon + 1)[:, None] * self.scenario.dt
            plan_step, positions = view.step, view.state[0:2] + view.state[2:4] * k
        mine = np.asarray(view.observed_by_self, dtype=bool)
        if self.scenario.knowledge == "sensing":
            d = np.linalg.norm(np.asarray(view.targets)[:, 0:2] - view.state[0:2], axis=1)
            mine = mine | (d <= self.scenario.sensing_range)
        return LatticeMessage(view.robot, view.step, reach=self.params.message_range,
                              plan_step=plan_step, positions=positions,
                              target_ids=np.asarray(view.target_ids, dtype=int)[mine].copy(),
                              target_states=np.asarray(view.targets, float)[mine].copy())


@register_controller
class LatticeController(DecentralizedController):
    """The ``lattice`` team: one :class:`LatticeRobot` per robot (module docstring)."""

    name = "lattice"
    description = ("receding-horizon lattice plans (exact DP per robot), plans exchanged "
                   "within R3, a (target, step) a teammate's plan covers brings nothing")
    Params = LatticeParams
    Robot = LatticeRobot

    params: LatticeParams

    @property
    def sequential(self) -> bool:
        return self.params.sequential

    def reset(self, scenario: Scenario, rngs: Sequence[np.random.Generator]) -> None:
        p, r3 = self.params, scenario.communication_range
        if p.message_range is not None and p.message_range > r3:
            raise ConfigError("controller.message_range", f"must be <= the scenario's "
                              f"communication_range R3 = {r3:g}, got {p.message_range:g}")
        try:
            Lattice.of(scenario.dt, scenario.robot_max_speed, scenario.robot_max_accel)
        except UsageError as exc:
            raise ConfigError("scenario.robot_max_speed", str(exc).partition(": ")[2]) \
                from None
        super().reset(scenario, rngs)
