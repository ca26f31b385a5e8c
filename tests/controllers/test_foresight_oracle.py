"""The foresight oracles of ``benchmarks/foresight_oracle.py`` (docs/mpc_coop.md): their
group choices on hand-built scenes, and the plumbing on a run where foresight is
exactly what the straight-line prediction already says."""


import numpy as np
import pytest

from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.sim.simulator import simulate

from benchmark_scripts import load_benchmark


@pytest.fixture(scope="module")
def oracle():
    return load_benchmark("foresight_oracle")


def _paths(starts, velocities, turns=None, steps=30):
    """``(steps+1, n, 2)`` straight paths, target ``j`` turning to ``turns[j]`` at step 2."""
    p = np.array(starts, float)
    v = np.array(velocities, float)
    out = [p.copy()]
    for k in range(steps):
        if turns is not None and k == 2:
            for j, new in (turns or {}).items():
                v[j] = new
        p = p + v
        out.append(p.copy())
    return np.stack(out)


def test_path_group_keeps_the_pair_that_stays_together(oracle):
    # 0 and 1 travel together; 2 starts with them but turns away at step 2; 3 is alone.
    paths = _paths([[0, 0], [500, 0], [250, 300], [-4000, 0]],
                   [[100, 0], [100, 0], [100, 0], [0, 100]], turns={2: [0, -300]})
    members, value = oracle.path_group_value(paths, np.ones(4, bool), np.zeros(2), 2400.0,
                                             1.0, 200.0)
    assert members.tolist() == [True, True, False, False]
    assert value >= 2 * 31  # both members inside at every step
    # Straight-line foresight (no turn known) keeps the trio.
    straight = _paths([[0, 0], [500, 0], [250, 300], [-4000, 0]],
                      [[100, 0], [100, 0], [100, 0], [0, 100]])
    assert oracle.path_group(straight, np.ones(4, bool), np.zeros(2), 2400.0, 1.0,
                             200.0).tolist() == [True, True, True, False]


def test_path_group_counts_only_steps_the_robot_can_reach(oracle):
    # A pair 30000 away is out of reach within 30 steps at 200/s; a lone target is near.
    paths = _paths([[30000, 0], [30100, 0], [1000, 0]], [[0, 0], [0, 0], [0, 0]])
    members = oracle.path_group(paths, np.ones(3, bool), np.zeros(2), 2400.0, 1.0, 200.0)
    assert members.tolist() == [False, False, True]


def test_central_groups_divide_the_targets(oracle):
    paths = _paths([[0, 0], [300, 0], [8000, 0], [8300, 0]], [[0, 0]] * 4)
    robots = np.array([[8100.0, 0.0], [100.0, 0.0]])
    groups = oracle.central_groups(paths, robots, 2400.0, 1.0, 200.0)
    assert groups[0].tolist() == [False, False, True, True]
    assert groups[1].tolist() == [True, True, False, False]


def test_chord_oracle_equals_mpc_coop_when_targets_never_turn(oracle):
    sc = Scenario(n_robots=2, n_targets=6, steps=30, turn_probability=0.0, seed=4)
    ref = simulate(sc, make_controller("mpc-coop"))
    got = simulate(sc, oracle.foresight_controller(ref.targets, 10))
    np.testing.assert_array_equal(got.targets, ref.targets)
    assert got.a_metric == ref.a_metric
    np.testing.assert_allclose(got.robots, ref.robots, atol=1e-6)
