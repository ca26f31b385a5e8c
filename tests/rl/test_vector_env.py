"""The vector environment against the parallel environment, sub-environment by
sub-environment, and the Gymnasium vector API's contract."""

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
pytest.importorskip("gymnasium")

from cmommt.config import Scenario  # noqa: E402
from cmommt.controllers import make_controller  # noqa: E402
from cmommt.controllers.learned import batch_policy, policy_from_file  # noqa: E402
from cmommt.errors import UsageError  # noqa: E402
from cmommt.rl import CmommtParallelEnv, CmommtVectorEnv, ControllerPolicy  # noqa: E402
from cmommt.sim.simulator import simulate  # noqa: E402

SCS = [Scenario(n_robots=3, n_targets=5, work_radius=r, steps=12, seed=s)
       for s, r in zip((4, 9, 2), (1200.0, 5000.0, 20000.0))]


def _parallel_episode(sc, seed, controller):
    """(observations per step, rewards per step, a_metric) of the parallel env."""
    env = CmommtParallelEnv(sc, n_teammates=2, n_targets=4)
    obs, _ = env.reset(seed=seed)
    pol = ControllerPolicy(controller)
    pol.reset(env)
    seen, rewards = [obs], []
    while env.agents:
        obs, rew, _, _, _ = env.step(pol.actions(env))
        seen.append(obs)
        rewards.append(rew["robot_0"])
    return seen, rewards, env.a_metric()


def _robot_rows(obs, b, i):
    return {k: v[b, i] for k, v in obs.items()}


def test_each_sub_environment_is_the_parallel_env_to_the_bit_across_auto_resets():
    venv = CmommtVectorEnv(SCS, n_teammates=2, n_targets=4)
    act = batch_policy(policy_from_file(None))
    obs, _ = venv.reset()
    episodes = []
    for _ in range(2):   # two episodes: the second starts by auto-reset
        seeds = venv.seeds
        steps, rewards = [obs], []
        for _ in range(SCS[0].steps):
            obs, rew, term, trunc, infos = venv.step(act(venv.views()))
            rewards.append(rew)
            assert not term.any()
            steps.append(infos["final_obs"] if trunc.all() else obs)
        assert trunc.all() and infos["_final_obs"].all()
        episodes.append((seeds, steps, np.array(rewards), infos["final_info"]["a_metric"]))
    first_seeds = episodes[0][0]
    assert first_seeds == [sc.seed for sc in SCS]
    for b, sc in enumerate(SCS):
        env = CmommtParallelEnv(sc, n_teammates=2, n_targets=4)
        env.reset()
        for seeds, steps, rewards, metric in episodes:
            # The parallel env's own sequence of resets gives the same seeds.
            assert env.scenario.seed == seeds[b]
            ref_obs, ref_rew, ref_a = _parallel_episode(sc, seeds[b], "learned")
            assert metric[b] == ref_a == simulate(sc.replace(seed=seeds[b]),
                                                   make_controller("learned")).a_metric
            np.testing.assert_array_equal(rewards[:, b], ref_rew)
            for got, ref in zip(steps, ref_obs, strict=True):
                for i in range(sc.n_robots):
                    for key, value in ref[f"robot_{i}"].items():
                        row = _robot_rows(got, b, i)[key]
                        assert row.dtype == value.dtype, key
                        np.testing.assert_array_equal(row, value, err_msg=key)
            env.reset()


def test_spaces_hold_the_observations_and_seeds_follow_gymnasium():
    venv = CmommtVectorEnv(SCS, n_teammates=2, n_targets=4)
    obs, infos = venv.reset(seed=40)
    assert venv.seeds == [40, 41, 42]
    assert venv.observation_space.contains(obs)
    assert venv.single_action_space.shape == (3, 2) and venv.action_space.shape == (3, 3, 2)
    obs, *_ = venv.step(venv.action_space.sample())
    assert venv.observation_space.contains(obs)
    assert infos["n_targets"].shape == (3, 3)
    venv.reset(seed=[7, 8, 9])
    assert venv.seeds == [7, 8, 9]


@pytest.mark.parametrize("call, message", [
    (lambda v: v.step(np.zeros((3, 3, 2))), "step: call reset() first"),
    (lambda v: v.reset(seed=[1, 2]), "seed: give one seed per sub-environment (3), got 2"),
    (lambda v: v.reset(seed=[1, -2, 3]), "seed: must be an integer in [0, 2**63 - 1], got -2"),
    (lambda v: v.reset(seed=True), "seed: must be an integer in [0, 2**63 - 1], got True"),
])
def test_bad_calls_are_one_line_errors(call, message):
    with pytest.raises(UsageError) as info:
        call(CmommtVectorEnv(SCS))
    assert str(info.value) == message


def test_a_wrong_action_shape_is_refused():
    venv = CmommtVectorEnv(SCS)
    venv.reset()
    with pytest.raises(UsageError, match=r"actions: expected shape \(3, 3, 2\)"):
        venv.step(np.zeros((3, 2)))
