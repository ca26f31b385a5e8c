"""The PettingZoo environment: API conformance, seeding, and equality with ``simulate``."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
pytest.importorskip("gymnasium")

from pettingzoo.test import parallel_api_test, parallel_seed_test  # noqa: E402

from cmommt.config import Scenario  # noqa: E402
from cmommt.controllers import Controller, make_controller  # noqa: E402
from cmommt.errors import UsageError  # noqa: E402
from cmommt.rl import CmommtParallelEnv, ControllerPolicy, run_episode  # noqa: E402
from cmommt.sim.interface import Command, Observation  # noqa: E402
from cmommt.sim.simulator import simulate  # noqa: E402

SMALL = Scenario(n_robots=3, n_targets=6, steps=40, seed=7)
RESULT_ARRAYS = ("robots", "targets", "accelerations", "observed", "commanded_accelerations")


@pytest.mark.parametrize("knowledge", ["seed-4.2", "sensing"])
def test_parallel_api(knowledge):
    parallel_api_test(CmommtParallelEnv(SMALL.replace(knowledge=knowledge), n_teammates=1,
                                        n_targets=2), num_cycles=100)


def test_parallel_seed():
    parallel_seed_test(lambda: CmommtParallelEnv(SMALL), num_cycles=50)


def test_reset_with_seed_is_deterministic():
    env = CmommtParallelEnv(SMALL)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-100, 100, size=(SMALL.steps, SMALL.n_robots, 2))

    def rollout(seed):
        obs, _ = env.reset(seed=seed)
        seen = [obs]
        for u in actions:
            obs, *_ = env.step({a: u[i] for i, a in enumerate(env.possible_agents)})
            seen.append(obs)
        return seen, env.result()

    (o1, r1), (o2, r2), (_, r3) = rollout(3), rollout(3), rollout(4)
    for a, b in zip(o1, o2):
        for agent in a:
            for key in a[agent]:
                assert np.array_equal(a[agent][key], b[agent][key])
    assert np.array_equal(r1.robots, r2.robots) and np.array_equal(r1.targets, r2.targets)
    assert not np.array_equal(r1.targets, r3.targets)


def test_reset_without_seed_is_a_reproducible_sequence():
    def seeds(env):
        out = []
        for _ in range(3):
            env.reset()
            out.append(env.scenario.seed)
        return out

    first = seeds(CmommtParallelEnv(SMALL))
    assert first == seeds(CmommtParallelEnv(SMALL))
    assert first[0] == SMALL.seed and len(set(first)) == 3


def test_observations_follow_local_views_and_spaces():
    env = CmommtParallelEnv(SMALL.replace(knowledge="sensing"), n_teammates=1, n_targets=3)
    obs, infos = env.reset(seed=1)
    while True:
        for view in env.local_views():
            agent = f"robot_{view.robot}"
            o = obs[agent]
            assert env.observation_space(agent).contains(o)
            k, m = min(1, view.n_teammates), min(3, view.n_targets)
            assert o["teammate_mask"].sum() == k and o["target_mask"].sum() == m
            assert infos[agent]["n_targets"] == view.n_targets
            np.testing.assert_allclose(o["self"], view.state, rtol=1e-6)
            np.testing.assert_allclose(o["targets"][:m], (view.targets - view.state)[:m],
                                       rtol=1e-5, atol=1e-2)
            assert np.array_equal(o["target_observed"][:m, 0], view.observed_by_self[:m])
            assert not o["targets"][m:].any() and not o["teammates"][k:].any()
        if not env.agents:
            break
        obs, rew, term, trunc, infos = env.step(
            {a: env.action_space(a).sample() for a in env.agents})
        assert len(set(rew.values())) == 1  # shared reward
    assert env.step_count == SMALL.steps and all(trunc.values()) and not any(term.values())


def test_mean_reward_is_the_a_metric_and_episode_truncates():
    res, mean_reward = run_episode(CmommtParallelEnv(SMALL), ControllerPolicy("random"), seed=2)
    assert res.steps == SMALL.steps
    assert mean_reward == pytest.approx(res.a_metric, abs=1e-12)
    assert res.a_metric == np.mean(res.observed[1:])


def test_bad_use_is_an_explicit_error():
    env = CmommtParallelEnv(SMALL)
    with pytest.raises(UsageError, match="reset"):
        env.step({})
    env.reset(seed=0)
    with pytest.raises(UsageError, match="missing action for robot_1"):
        env.step({"robot_0": [0, 0], "robot_2": [0, 0]})
    with pytest.raises(UsageError, match="unknown agent"):
        env.step({**{a: [0, 0] for a in env.agents}, "robot_9": [0, 0]})
    with pytest.raises(UsageError, match="expected 2 numbers"):
        env.step({a: [0, 0, 0] for a in env.agents})
    with pytest.raises(UsageError, match="n_targets"):
        CmommtParallelEnv(SMALL, n_targets=0)
    with pytest.raises(UsageError, match="seed"):
        env.reset(seed=-1)
    env = CmommtParallelEnv(SMALL.replace(steps=1))
    env.reset(seed=0)
    env.step({a: [0, 0] for a in env.agents})
    with pytest.raises(UsageError, match="episode is over"):
        env.step({"robot_0": [0, 0]})


def _assert_same_run(res, ref):
    for name in RESULT_ARRAYS:
        assert np.array_equal(getattr(res, name), getattr(ref, name)), name
    assert res.a_metric == ref.a_metric


@pytest.mark.parametrize("name", ["random", "acmommt", "learned"])
@pytest.mark.parametrize("knowledge", ["seed-4.2", "sensing"])
def test_registered_controller_through_env_equals_simulate(name, knowledge):
    sc = SMALL.replace(knowledge=knowledge, steps=60)
    res, _ = run_episode(CmommtParallelEnv(sc), ControllerPolicy(name), seed=21)
    _assert_same_run(res, simulate(sc.replace(seed=21), make_controller(name)))


class _Chase(Controller):
    """Centralized test controller: every robot accelerates towards target 0."""

    name = "test-chase"
    centralized = True

    def compute(self, obs: Observation) -> Command:
        d = obs.world.targets[0, :2] - obs.world.robots[:, :2]
        return Command(accelerations=100.0 * np.sign(d))


def test_centralized_controller_gets_the_world_state():
    res, _ = run_episode(CmommtParallelEnv(SMALL), ControllerPolicy(_Chase()), seed=5)
    _assert_same_run(res, simulate(SMALL.replace(seed=5), _Chase()))


def test_example_runs_and_agrees(capsys):
    import runpy
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "run_controller_in_env.py"
    mod = runpy.run_path(str(path), run_name="example")
    assert mod["main"](["--quick"]) == 0
    assert "MISMATCH" not in capsys.readouterr().out
