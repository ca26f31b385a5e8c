"""CMOMMT as a Gymnasium :class:`~gymnasium.vector.VectorEnv`: many teams stepped at once.

Sub-environment ``b`` is one team in one scenario, exactly the episode that
:class:`~cmommt.rl.env.CmommtParallelEnv` (and ``simulate``) runs for that scenario and
seed; all ``B`` sub-environments advance together through the batched simulator core
(:class:`cmommt.sim.batch.BatchRun`), so a step costs a few dozen numpy calls whatever
``B`` is.

Why Gymnasium's vector API and not PettingZoo's: PettingZoo defines no vector API (its
parallel API is one environment, and SuperSuit's vector wrappers turn agents into a
Gymnasium ``VectorEnv``), while the trainers of the field (Stable-Baselines3's
``VecEnv`` adapters, CleanRL, TorchRL's ``GymEnv``) consume Gymnasium's.  The team is
the sub-environment: its action is the joint ``(n_R, 2)`` acceleration and its
observation has one row per robot, so a parameter-shared policy reads the ``B n_R``
robot rows of a step at once, and the shared reward is one number per team.

Spaces (per sub-environment; the batched spaces add a leading ``B`` axis)
    action       ``Box(-a_max, a_max, (n_R, 2), float64)``: every robot's requested
                 acceleration, applied through the world step's limits.
    observation  ``Dict`` with the keys of :class:`~cmommt.rl.env.CmommtParallelEnv`'s
                 observation, each with a leading robot axis ``n_R`` (``self`` is
                 ``(n_R, 4)``, ``targets`` ``(n_R, M, 4)``, ...): robot ``i``'s row is
                 that env's observation of ``"robot_i"``, to the bit.
    reward       ``(B,)``: the fraction of targets observed after the step.

Episodes and auto-reset (Gymnasium's ``AutoresetMode.SAME_STEP``)
    No termination; every sub-environment is truncated after ``steps`` steps, and since
    all of them share ``steps`` they end on the same step.  That step returns, for
    every sub-environment, the first observation of its next episode as ``obs`` and
    the last one of the finished episode in ``infos["final_obs"]`` (with
    ``infos["_final_obs"]`` all true), its A-metric in
    ``infos["final_info"]["a_metric"]``; the rewards and truncations are the finished
    step's.  So the batch stays in lock step and no step is wasted on a reset.

Seeds
    ``reset(seed=s)`` starts sub-environment ``b`` with seed ``s + b`` (Gymnasium's
    convention), ``reset(seed=[s_0, ...])`` with its own; ``reset()`` without a seed uses
    each scenario's ``seed`` the first time.  Every later episode of sub-environment
    ``b`` (after an auto-reset or a ``reset()`` without seed) takes the seed that
    :class:`~cmommt.rl.env.CmommtParallelEnv` would take after that episode, so the
    sequence of episodes of sub-environment ``b`` is that env's sequence of resets.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

try:
    from gymnasium import spaces
    from gymnasium.vector import AutoresetMode, VectorEnv
    from gymnasium.vector.utils import batch_space
except ModuleNotFoundError as exc:  # pragma: no cover - depends on the environment
    raise ModuleNotFoundError(
        f"cmommt.rl needs the optional 'rl' extra ({exc.name} is missing): "
        "pip install 'cmommt[rl]'") from exc

from cmommt.config import Scenario
from cmommt.errors import UsageError
from cmommt.rl.env import CmommtParallelEnv
from cmommt.sim.batch import BatchRun, BatchViews, ScenarioBatch
from cmommt.sim.world import a_metric


def _next_seed(seed: int) -> int:
    """The seed :class:`CmommtParallelEnv` takes after an episode of ``seed``."""
    return int(np.random.default_rng(seed).integers(0, 2**63 - 1))


class CmommtVectorEnv(VectorEnv):
    """``B`` CMOMMT teams as one Gymnasium vector environment (see the module docstring).

    Parameters
    ----------
    scenarios : sequence of Scenario
        One scenario per sub-environment, all of one shape
        (:class:`~cmommt.sim.batch.ScenarioBatch`: same team, steps, limits and
        knowledge rule; seeds, work radii, ranges and target models may differ).
    n_teammates : int
        K, teammate rows per robot (>= 0).
    n_targets : int
        M, target rows per robot (>= 1).
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, scenarios: Sequence[Scenario], n_teammates: int = 3,
                 n_targets: int = 8) -> None:
        if isinstance(scenarios, Scenario):
            scenarios = [scenarios]
        self._base = ScenarioBatch(tuple(scenarios))
        # The per-agent space and its checks are the parallel env's own.
        ref = CmommtParallelEnv(self._base.first, n_teammates=n_teammates, n_targets=n_targets)
        self.K, self.M = ref.K, ref.M
        sc = self._base.first
        self.num_envs = len(self._base)
        self.n_robots = sc.n_robots
        agent_obs = ref.observation_space(ref.possible_agents[0])
        assert isinstance(agent_obs, spaces.Dict)
        self.single_observation_space = spaces.Dict(
            {k: batch_space(s, sc.n_robots) for k, s in agent_obs.spaces.items()})
        self.single_action_space = spaces.Box(-sc.robot_max_accel, sc.robot_max_accel,
                                              shape=(sc.n_robots, 2), dtype=np.float64)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None
        self._seeds: list[int | None] = [None] * self.num_envs
        self._run: BatchRun | None = None
        self._observed: np.ndarray | None = None

    # ------------------------------------------------------------------ episodes
    def _start(self, seeds: Sequence[int]) -> None:
        self._seeds = list(seeds)
        batch = ScenarioBatch(tuple(sc.replace(seed=s) for sc, s in
                                    zip(self._base.scenarios, seeds, strict=True)))
        self._run = BatchRun(batch)
        sc = batch.first
        self._observed = np.empty((self.num_envs, sc.steps + 1, sc.n_targets), dtype=bool)
        self._observed[:, 0] = self._run.world.observed

    def reset(self, *, seed: int | Sequence[int] | None = None,
              options: Mapping[str, Any] | None = None) -> tuple[dict[str, np.ndarray],
                                                                 dict[str, Any]]:
        """Start every sub-environment; returns ``(obs, infos)`` (``options`` is unused)."""
        if isinstance(seed, bool):
            raise UsageError(f"seed: must be an integer in [0, 2**63 - 1], got {seed!r}")
        if seed is None:
            seeds = [sc.seed if prev is None else _next_seed(prev)
                     for sc, prev in zip(self._base.scenarios, self._seeds, strict=True)]
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + b for b in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise UsageError(f"seed: give one seed per sub-environment ({self.num_envs}), "
                                 f"got {len(seeds)}")
        for s in seeds:
            if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or not \
                    0 <= s <= 2**63 - 1:
                raise UsageError(f"seed: must be an integer in [0, 2**63 - 1], got {s!r}")
        self._start([int(s) for s in seeds])
        return self._observations(), self._infos()

    def step(self, actions: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray,
                                                 np.ndarray, dict[str, Any]]:
        """Advance every sub-environment by one step (auto-reset: module docstring)."""
        run = self._require_run("step")
        a = np.asarray(actions, dtype=float)
        want = (self.num_envs, self.n_robots, 2)
        if a.shape != want:
            raise UsageError(f"actions: expected shape {want} (sub-environments, robots, "
                             f"ax/ay), got {a.shape}")
        run.step(a)
        assert self._observed is not None
        t = run.step_count
        self._observed[:, t] = run.world.observed
        rewards = self._observed[:, t].mean(axis=1)
        terminations = np.zeros(self.num_envs, dtype=bool)
        truncations = np.full(self.num_envs, run.done)
        if not run.done:
            return self._observations(), rewards, terminations, truncations, self._infos()
        final_obs, final_info = self._observations(), self._infos()
        final_info["a_metric"] = self.a_metric()
        self._start([_next_seed(s) for s in self._seeds if s is not None])
        infos = self._infos()
        infos.update({"final_obs": final_obs, "_final_obs": np.ones(self.num_envs, dtype=bool),
                      "final_info": final_info,
                      "_final_info": np.ones(self.num_envs, dtype=bool)})
        return self._observations(), rewards, terminations, truncations, infos

    # ------------------------------------------------------------------ observations
    def _observations(self) -> dict[str, np.ndarray]:
        v = self.views()
        n_b, n_r = v.robots.shape[0], v.robots.shape[1]
        b_idx = np.arange(n_b)[:, None, None]
        K, M = self.K, self.M
        own = v.robots[:, :, None, :]
        mates = np.zeros((n_b, n_r, K, 4), dtype=np.float32)
        mate_mask = np.zeros((n_b, n_r, K), dtype=np.int8)
        mate_obs = np.zeros((n_b, n_r, K), dtype=np.float32)
        k = min(K, n_r)
        if k:
            ids = v.teammate_ids[..., :k]
            real = np.arange(k) < v.n_teammates[..., None]
            mates[:, :, :k] = np.where(real[..., None], v.robots[b_idx, ids] - own, 0.0)
            mate_mask[:, :, :k] = real
            mate_obs[:, :, :k] = np.where(real, v.teammate_observed_counts[..., :k], 0)
        m = min(M, v.targets.shape[1])
        ids = v.target_ids[..., :m]
        real = np.arange(m) < v.n_targets[..., None]
        tg = np.zeros((n_b, n_r, M, 4), dtype=np.float32)
        tg[:, :, :m] = np.where(real[..., None], v.targets[b_idx, ids] - own, 0.0)
        tg_mask = np.zeros((n_b, n_r, M), dtype=np.int8)
        tg_mask[:, :, :m] = real
        tg_obs = np.zeros((n_b, n_r, M, 2), dtype=np.int8)
        tg_obs[:, :, :m, 0] = v.observed_by_self[..., :m] & real
        tg_obs[:, :, :m, 1] = v.observed_by_teammate[..., :m] & real
        return {"self": v.robots.astype(np.float32), "teammates": mates,
                "teammate_mask": mate_mask, "teammate_observed": mate_obs, "targets": tg,
                "target_mask": tg_mask, "target_observed": tg_obs}

    def _infos(self) -> dict[str, Any]:
        v = self.views()
        return {"step": np.full(self.num_envs, v.step), "n_teammates": v.n_teammates.copy(),
                "n_targets": v.n_targets.copy()}

    # ------------------------------------------------------------------ simulator access
    def views(self) -> BatchViews:
        """Every robot's view of the current step (what a controller would be given);
        ``cmommt.controllers.learned.batch_policy`` acts on it."""
        return self._require_run("views").views()

    @property
    def seeds(self) -> list[int]:
        """The seed of each sub-environment's current episode."""
        self._require_run("seeds")
        return [int(s) for s in self._seeds if s is not None]

    def a_metric(self) -> np.ndarray:
        """``(B,)`` A-metric of each sub-environment's steps so far in this episode."""
        run = self._require_run("a_metric")
        if run.step_count == 0:
            raise UsageError("a_metric: no step taken yet")
        assert self._observed is not None
        return np.array([a_metric(self._observed[b, : run.step_count + 1])
                         for b in range(self.num_envs)])

    def _require_run(self, what: str) -> BatchRun:
        if self._run is None:
            raise UsageError(f"{what}: call reset() first")
        return self._run

    def close_extras(self, **kwargs: Any) -> None:
        """Nothing to release."""
