"""CMOMMT as a PettingZoo :class:`~pettingzoo.ParallelEnv`.

The environment advances the world with the simulator's own step,
:func:`~cmommt.sim.world.step_world` (limits, eq. (2), target turn and motion,
observation), from the simulator's initial state and random streams
(:func:`~cmommt.sim.world.seed_streams`, :func:`~cmommt.sim.world.initial_state`), and
builds the robots' views with :func:`~cmommt.sim.views.build_views`.  It sequences no
part of the step itself, so an episode started with ``reset(seed=s)`` and driven by a
controller's commands (see :class:`cmommt.rl.policy.ControllerPolicy`) reproduces
``simulate(scenario.replace(seed=s), controller)`` bit for bit: same trajectories, same
``observed`` record, same A-metric.

Agents are ``"robot_0" .. "robot_{n-1}"``; all act at every step.

Action
    The robot's requested acceleration ``(ax, ay)`` [units/s^2], a ``Box`` bounded by
    ``+/- robot_max_accel`` per component.  The world step's limit enforcement
    (:mod:`cmommt.sim.bounds`) then applies it, exactly as in ``simulate``.

Observation (a ``Dict`` space; fixed sizes, padded with zeros, masks mark real rows)
    ``self``               (4,)   own ``x, y, vx, vy`` (work-area frame).
    ``teammates``          (K, 4) ``dx, dy, dvx, dvy`` of the K nearest teammates the
                                  robot knows (within R3), relative to itself.
    ``teammate_mask``      (K,)   1 for a real teammate row.
    ``teammate_observed``  (K,)   how many targets each of them observes (within R1).
    ``targets``            (M, 4) ``dx, dy, dvx, dvy`` of the M nearest targets the robot
                                  knows under ``scenario.knowledge``, relative to itself.
    ``target_mask``        (M,)   1 for a real target row.
    ``target_observed``    (M, 2) target observed by this robot / by a teammate within R3.

    Rows are sorted nearest first, as in :class:`~cmommt.sim.views.LocalView`; beyond K
    (or M) the farthest are dropped (``info["n_teammates"]``/``info["n_targets"]`` give
    the true counts).

Reward
    Shared by all robots: the fraction of targets observed after the step, i.e.
    ``observed[t+1].mean()``.  Over a full episode of T steps the mean reward is the
    A-metric (equal up to float rounding of the summation order;
    :meth:`CmommtParallelEnv.a_metric` gives the bit-exact value).

Episode end
    No termination; every robot is truncated after ``scenario.steps`` steps.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

try:
    import gymnasium
    from gymnasium import spaces
    from pettingzoo import ParallelEnv
except ModuleNotFoundError as exc:  # pragma: no cover - depends on the environment
    raise ModuleNotFoundError(
        f"cmommt.rl needs the optional 'rl' extra ({exc.name} is missing): "
        "pip install 'cmommt[rl]'") from exc

from cmommt._version import source_version
from cmommt.config import Scenario
from cmommt.errors import UsageError
from cmommt.sim.interface import WorldState
from cmommt.sim.result import RunResult
from cmommt.sim.views import LocalView, build_views
from cmommt.sim.world import (Snapshot, a_metric, initial_state, seed_streams,
                              sensing_stream, sharing_of, step_world)

#: Slack on the velocity bounds of the observation space: the speed limit is enforced
#: by a projection whose float result may exceed ``robot_max_speed`` by a few ulps.
_SPEED_SLACK = 1.01


def agent_name(i: int) -> str:
    """PettingZoo agent id of robot ``i``."""
    return f"robot_{i}"


class CmommtParallelEnv(ParallelEnv):
    """The CMOMMT scenario as a multi-agent environment (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
        Team, ranges, motion models and run length.  ``scenario.seed`` is the seed of
        the first ``reset()`` called without one.
    n_teammates : int
        K, teammate rows in each observation (>= 0).
    n_targets : int
        M, target rows in each observation (>= 1).
    render_mode : None
        Rendering is done offline from the trajectory (:meth:`result` and
        ``cmommt animate``/``cmommt replay``); only ``None`` is accepted.

    Notes
    -----
    ``reset(seed=s)`` starts the episode that
    ``simulate(scenario.replace(seed=s), controller)`` runs.  ``reset()`` without a seed
    uses ``scenario.seed`` the first time and after that a seed drawn from a generator
    seeded by the previous episode's seed, so a sequence of resets is reproducible from
    its first seed.
    """

    metadata = {"name": "cmommt_v0", "render_modes": [], "is_parallelizable": True}

    def __init__(self, scenario: Scenario | None = None, n_teammates: int = 3,
                 n_targets: int = 8, render_mode: None = None) -> None:
        if scenario is None:
            scenario = Scenario()
        if not isinstance(scenario, Scenario):
            raise UsageError(f"scenario: must be a cmommt Scenario, got {type(scenario).__name__}")
        for name, value, lo in (("n_teammates", n_teammates, 0), ("n_targets", n_targets, 1)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
                raise UsageError(f"{name}: must be an integer >= {lo}, got {value!r}")
        if render_mode is not None:
            raise UsageError(f"render_mode: only None is supported, got {render_mode!r} "
                             "(render a saved run with 'cmommt animate' or 'cmommt replay')")
        self.base_scenario = scenario
        self.render_mode = None
        self.K, self.M = int(n_teammates), int(n_targets)
        self.possible_agents = [agent_name(i) for i in range(scenario.n_robots)]
        self.agents: list[str] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}

        a = scenario.robot_max_accel
        self.action_spaces = {
            ag: spaces.Box(-a, a, shape=(2,), dtype=np.float64) for ag in self.possible_agents}
        self.observation_spaces = {ag: self._make_obs_space(scenario)
                                   for ag in self.possible_agents}
        self.state_space = self._make_state_space(scenario)

        # The scenario of the current episode (the given one until the first reset).
        self.scenario: Scenario = scenario
        self._next_seed_rng: np.random.Generator | None = None
        self._started = False

    # ------------------------------------------------------------------ spaces
    def _make_obs_space(self, sc: Scenario) -> spaces.Dict:
        K, M = self.K, self.M
        R = sc.work_radius
        vr = _SPEED_SLACK * sc.robot_max_speed
        vt = _SPEED_SLACK * sc.target_max_speed
        f32 = np.float32
        # Relative positions: both points lie in the work disc, so |d| <= 2 R.
        rel_r_lo = np.tile(np.array([-2 * R, -2 * R, -2 * vr, -2 * vr], dtype=f32), (K, 1))
        rel_t_lo = np.tile(np.array([-2 * R, -2 * R, -(vr + vt), -(vr + vt)], dtype=f32), (M, 1))
        own_lo = np.array([-R, -R, -vr, -vr], dtype=f32)
        return spaces.Dict({
            "self": spaces.Box(own_lo, -own_lo, dtype=f32),
            "teammates": spaces.Box(rel_r_lo, -rel_r_lo, dtype=f32),
            "teammate_mask": spaces.MultiBinary(K),
            "teammate_observed": spaces.Box(0, sc.n_targets, shape=(K,), dtype=f32),
            "targets": spaces.Box(rel_t_lo, -rel_t_lo, dtype=f32),
            "target_mask": spaces.MultiBinary(M),
            "target_observed": spaces.MultiBinary((M, 2)),
        })

    def _make_state_space(self, sc: Scenario) -> spaces.Box:
        R = sc.work_radius
        vr = _SPEED_SLACK * sc.robot_max_speed
        vt = _SPEED_SLACK * sc.target_max_speed
        lo = np.concatenate([np.tile([-R, -R, -vr, -vr], sc.n_robots),
                             np.tile([-R, -R, -vt, -vt], sc.n_targets)])
        return spaces.Box(lo, -lo, dtype=np.float64)

    def observation_space(self, agent: str) -> gymnasium.Space:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> gymnasium.Space:
        return self.action_spaces[agent]

    # ------------------------------------------------------------------ episode
    def reset(self, seed: int | None = None, options: Mapping[str, Any] | None = None
              ) -> tuple[dict[str, dict[str, np.ndarray]], dict[str, dict[str, Any]]]:
        """Start an episode; returns ``(observations, infos)``.  ``options`` is unused."""
        if seed is None:
            if self._next_seed_rng is None:
                seed = self.base_scenario.seed
            else:
                seed = int(self._next_seed_rng.integers(0, 2**63 - 1))
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise UsageError(f"seed: must be an integer >= 0, got {seed!r}")
        seed = int(seed)
        self._next_seed_rng = np.random.default_rng(seed)
        sc = self.scenario = self.base_scenario.replace(seed=seed)

        # The same generator tree and initial draw as simulate().
        rng_place, self._rng_targets, self._rng_robots = seed_streams(sc.seed, sc.n_robots)
        self._world = Snapshot.of(sc, *initial_state(sc, rng_place))
        self._sharing = sharing_of(sc)
        self._rng_sensing = sensing_stream(sc)

        T, nR, nT = sc.steps, sc.n_robots, sc.n_targets
        self._rec_r = np.empty((T + 1, nR, 4))
        self._rec_t = np.empty((T + 1, nT, 4))
        self._rec_u = np.empty((T, nR, 2))
        self._rec_cmd = np.empty((T, nR, 2))
        self._observed = np.empty((T + 1, nT), dtype=bool)
        # Who is in the team at each step, as simulate records it (breakdowns only).
        self._active = (np.ones((T + 1, nR), dtype=bool) if sc.faults_of("breakdown")
                        else None)
        self._t = 0
        self._started = True
        self.agents = list(self.possible_agents)
        self._record_and_view()
        return self._observations(), self._infos()

    def _record_and_view(self) -> None:
        """Record step ``t`` and build its views, as the top of simulate's loop does."""
        t, w = self._t, self._world
        self._rec_r[t], self._rec_t[t], self._observed[t] = w.robots, w.targets, w.observed
        if self._active is not None and w.active is not None:
            self._active[t] = w.active
        self._views = build_views(self.scenario, w.robots, w.targets, step=t,
                                  geometry=w.geometry, sharing=self._sharing,
                                  rng=self._rng_sensing, active=w.active)

    def step(self, actions: Mapping[str, Any]):
        """Apply every robot's acceleration and advance one step.

        Returns ``(observations, rewards, terminations, truncations, infos)``.
        Every live agent must have an action; unknown agent ids are an error.
        """
        if not self._started:
            raise UsageError("step: call reset() before step()")
        if not self.agents:
            raise UsageError("step: the episode is over (all robots truncated); call reset()")
        missing = [a for a in self.agents if a not in actions]
        unknown = [a for a in actions if a not in self._index]
        if missing or unknown:
            what = (f"missing action for {', '.join(missing)}" if missing
                    else f"unknown agent(s) {', '.join(map(str, unknown))}")
            raise UsageError(f"actions: {what}")
        sc, nR, t = self.scenario, self.scenario.n_robots, self._t
        u_cmd = np.empty((nR, 2))
        for agent, i in self._index.items():
            a = np.asarray(actions[agent], dtype=float)
            if a.size != 2:
                raise UsageError(f"actions[{agent!r}]: expected 2 numbers (ax, ay), "
                                 f"got shape {a.shape}")
            u_cmd[i] = a.reshape(2)
        step = step_world(sc, self._world, u_cmd, self._rng_targets)
        self._rec_cmd[t], self._rec_u[t], self._world = u_cmd, step.accelerations, step.world
        self._t = t + 1
        self._record_and_view()

        reward = float(self._observed[self._t].mean())
        done = self._t >= sc.steps
        obs, infos = self._observations(), self._infos()
        rewards = dict.fromkeys(self.agents, reward)
        terminations = dict.fromkeys(self.agents, False)
        truncations = dict.fromkeys(self.agents, done)
        if done:
            self.agents = []
        return obs, rewards, terminations, truncations, infos

    # ------------------------------------------------------------------ observations
    def _encode(self, v: LocalView) -> dict[str, np.ndarray]:
        K, M = self.K, self.M
        k, m = min(K, v.n_teammates), min(M, v.n_targets)
        mates = np.zeros((K, 4), dtype=np.float32)
        mates[:k] = v.teammates[:k] - v.state
        mate_mask = np.zeros(K, dtype=np.int8)
        mate_mask[:k] = 1
        mate_obs = np.zeros(K, dtype=np.float32)
        mate_obs[:k] = v.teammate_observed_counts[:k]
        tg = np.zeros((M, 4), dtype=np.float32)
        tg[:m] = v.targets[:m] - v.state
        tg_mask = np.zeros(M, dtype=np.int8)
        tg_mask[:m] = 1
        tg_obs = np.zeros((M, 2), dtype=np.int8)
        tg_obs[:m, 0] = v.observed_by_self[:m]
        tg_obs[:m, 1] = v.observed_by_teammate[:m]
        return {"self": v.state.astype(np.float32), "teammates": mates,
                "teammate_mask": mate_mask, "teammate_observed": mate_obs,
                "targets": tg, "target_mask": tg_mask, "target_observed": tg_obs}

    def _observations(self) -> dict[str, dict[str, np.ndarray]]:
        return {agent_name(v.robot): self._encode(v) for v in self._views}

    def _infos(self) -> dict[str, dict[str, Any]]:
        return {agent_name(v.robot): {"step": self._t, "n_teammates": v.n_teammates,
                                      "n_targets": v.n_targets} for v in self._views}

    # ------------------------------------------------------------------ simulator access
    @property
    def step_count(self) -> int:
        """Steps taken in the current episode (the views are those of this step)."""
        return self._t

    @property
    def robot_rngs(self) -> list[np.random.Generator]:
        """Each robot's own random stream of this episode (hand them to ``Controller.reset``)."""
        self._require_started("robot_rngs")
        return self._rng_robots

    def local_views(self) -> Sequence[LocalView]:
        """The full :class:`LocalView` of every robot at the current step.

        This is what ``simulate`` gives a controller; use it to run a registered
        controller as a policy (:class:`cmommt.rl.policy.ControllerPolicy`).
        """
        self._require_started("local_views")
        return self._views

    def world_state(self) -> WorldState:
        """Global truth at the current step (for centralized controllers), as copies."""
        self._require_started("world_state")
        return WorldState(self._world.robots.copy(), self._world.targets.copy())

    def state(self) -> np.ndarray:
        """Global state, robots then targets, each ``x, y, vx, vy`` (for centralized critics)."""
        self._require_started("state")
        return np.concatenate([self._world.robots.ravel(), self._world.targets.ravel()])

    def a_metric(self) -> float:
        """A-metric of the steps taken so far (the run's A-metric once truncated)."""
        self._require_started("a_metric")
        if self._t == 0:
            raise UsageError("a_metric: no step taken yet")
        return a_metric(self._observed[: self._t + 1])

    def result(self, controller: str = "policy") -> RunResult:
        """The episode so far as a :class:`RunResult` (save it for ``cmommt animate``/``replay``).

        ``controller`` is recorded as the controller name in the config.
        """
        self._require_started("result")
        if self._t == 0:
            raise UsageError("result: no step taken yet")
        t = self._t
        sc = self.scenario.replace(steps=t)
        cfg = sc.to_dict()
        cfg["controller"] = controller
        cfg["controller_params"] = {}
        cfg["cmommt_version"] = source_version()
        return RunResult(
            robots=self._rec_r[: t + 1].copy(), targets=self._rec_t[: t + 1].copy(),
            accelerations=self._rec_u[:t].copy(), observed=self._observed[: t + 1].copy(),
            a_metric=a_metric(self._observed[: t + 1]), config=cfg,
            commanded_accelerations=self._rec_cmd[:t].copy(),
            active=None if self._active is None else self._active[: t + 1].copy())

    def _require_started(self, what: str) -> None:
        if not self._started:
            raise UsageError(f"{what}: call reset() first")

    def render(self) -> None:
        raise UsageError("render: not supported; save env.result() and use "
                         "'cmommt animate' or 'cmommt replay'")

    def close(self) -> None:
        """Nothing to release."""
