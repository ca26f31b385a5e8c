"""The breakdown fault: from its step on a robot brakes to rest under the limits, observes
nothing for the A-metric, knows nothing and is nobody's teammate; the run records it.
"""

import numpy as np
import pytest

from cmommt.config import Fault, Scenario, Sensing
from cmommt.sim.interface import Command, Observation
from cmommt.sim.result import RunResult
from cmommt.sim.simulator import simulate


class FullThrottle:
    """Every robot accelerates at 10 x a_max along +x; records the views it is given."""

    name = "full-throttle"
    centralized = False

    def reset(self, scenario, rngs):
        self.n, self.seen = scenario.n_robots, []

    def compute(self, obs: Observation) -> Command:
        self.seen.append(list(obs.views))
        u = np.zeros((self.n, 2))
        u[:, 0] = 1000.0
        return Command(u)

    def params_dict(self):
        return {}

    def close(self):
        pass


def brute_observed(res, r1, active):
    d = np.linalg.norm(res.robots[:, :, None, 0:2] - res.targets[:, None, :, 0:2], axis=-1)
    return ((d <= r1) & active[:, :, None]).any(axis=1)


@pytest.mark.parametrize("sensing", [Sensing(), Sensing(detection_range=4000.0,
                                                        detection_probability=0.7,
                                                        position_noise=10.0)])
def test_a_broken_robot_brakes_observes_nothing_and_leaves_the_team(sensing):
    step = 7
    sc = Scenario(n_robots=3, n_targets=12, steps=30, seed=3, sensing=sensing,
                  start_square=200.0, faults=(Fault(1, step),))
    ctrl = FullThrottle()
    res = simulate(sc, ctrl)
    assert res.active is not None and res.active.shape == (31, 3)
    want = np.ones((31, 3), dtype=bool)
    want[step:, 1] = False
    assert np.array_equal(res.active, want)
    assert np.array_equal(res.roles == "down", np.logical_not(want[:-1]))
    # Braking under the limit: |u| <= a_max per component, the speed falls monotonically
    # to exactly 0 within ceil(v / (a_max dt)) steps and stays there.
    a_max, v = sc.robot_max_accel, res.robots[:, 1, 2:4]
    assert np.all(np.abs(res.accelerations[step:, 1]) <= a_max)
    speed = np.linalg.norm(v, axis=1)
    stop = step + int(np.ceil(np.abs(v[step]).max() / (a_max * sc.dt)))
    assert speed[step] > 0 and np.all(np.diff(speed[step:stop + 1]) < 0)
    assert np.all(v[stop:] == 0.0)
    assert np.all(res.robots[stop:, 1, 0:2] == res.robots[stop, 1, 0:2])
    # Its command was asked for and ignored (it brakes against its +x motion); the
    # others' commands were applied as before (clipped to a_max until full speed).
    assert np.all(res.commanded_accelerations[step:, 1, 0] == 1000.0)
    assert np.all(res.accelerations[step:stop, 1, 0] < 0.0)
    assert np.all(res.accelerations[:2, [0, 2], 0] == a_max)
    # The A-metric is the truth over all targets, without the broken robot from its step.
    assert np.array_equal(res.observed, brute_observed(res, sc.observation_range, want))
    assert res.a_metric == float(np.mean(res.observed[1:]))
    # Its views are empty and it is in nobody's.
    for t, views in enumerate(ctrl.seen):
        mates = [v.teammate_ids.tolist() for v in views]
        if t >= step:
            assert views[1].n_targets == 0 and views[1].n_teammates == 0
            assert all(1 not in m for m in mates)
        else:
            assert 1 in mates[0] or 1 in mates[2]   # start square 200: all within R3


def test_the_fault_is_saved_and_old_files_load(tmp_path):
    sc = Scenario(n_robots=2, n_targets=3, steps=10, faults=(Fault(0, 4),))
    res = simulate(sc, FullThrottle())
    path = res.save(tmp_path / "run.npz")
    back = RunResult.load(path)
    assert back.active is not None and np.array_equal(back.active, res.active)
    assert back.config["faults"] == [{"robot": 0, "step": 4, "kind": "breakdown"}]
    plain = simulate(sc.replace(faults=()), FullThrottle())
    assert plain.active is None
    assert RunResult.load(plain.save(tmp_path / "plain.npz")).active is None


def test_a_bad_active_array_is_refused(tmp_path):
    from cmommt.errors import UsageError

    res = simulate(Scenario(n_robots=2, n_targets=3, steps=5), FullThrottle())
    import dataclasses
    bad = dataclasses.replace(res, active=np.ones((5, 2), dtype=bool))
    path = bad.save(tmp_path / "bad.npz")
    with pytest.raises(UsageError, match="active: expected bool shape"):
        RunResult.load(path)


def test_a_breakdown_at_step_0_and_the_seed_world_before_it():
    sc = Scenario(n_robots=2, n_targets=4, steps=20, seed=9)
    late = simulate(sc.replace(faults=(Fault(1, 15),)), FullThrottle())
    plain = simulate(sc, FullThrottle())
    # Up to the fault the run is the seed world's, bit for bit.
    assert np.array_equal(late.robots[:16], plain.robots[:16])
    assert np.array_equal(late.observed[:15], plain.observed[:15])
    first = simulate(sc.replace(faults=(Fault(1, 0),)), FullThrottle())
    assert np.all(first.robots[:, 1, 2:4] == 0.0)   # at rest from the start, stays so
    assert not first.active[:, 1].any()
