"""The one world step, and what ``simulate`` asks of the controller it is handed."""

from __future__ import annotations

import numpy as np
import pytest

from cmommt.config import RunConfig, Scenario
from cmommt.controllers import Controller, make_controller
from cmommt.sim.interface import Command, ControllerProtocol, Observation
from cmommt.sim.simulator import simulate
from cmommt.sim.views import Geometry
from cmommt.sim.world import (Snapshot, initial_state, observed_targets, seed_streams,
                              step_world)

SC = Scenario(n_robots=3, n_targets=5, work_radius=4000.0, steps=40, seed=11)


def test_observed_targets_is_the_brute_force_rule():
    rng = np.random.default_rng(0)
    robots = rng.uniform(-5000, 5000, size=(4, 4))
    targets = rng.uniform(-5000, 5000, size=(30, 4))
    r1 = 2600.0
    want = [any(np.hypot(*(robots[i, :2] - targets[j, :2])) <= r1 for i in range(4))
            for j in range(30)]
    got = observed_targets(Geometry.of(robots, targets), r1)
    assert got.dtype == bool and got.tolist() == want
    assert 0 < got.sum() < 30  # the draw exercises both outcomes


def test_replaying_the_commands_through_step_world_gives_the_run():
    """A run is its initial state plus one ``step_world`` per step, nothing else."""
    res = simulate(SC, make_controller("acmommt"))
    rng_place, rng_targets, _ = seed_streams(SC.seed, SC.n_robots)
    world = Snapshot.of(SC, *initial_state(SC, rng_place))
    assert np.array_equal(world.robots, res.robots[0])
    assert np.array_equal(world.observed, res.observed[0])
    for t in range(SC.steps):
        step = step_world(SC, world, res.commanded_accelerations[t], rng_targets)
        world = step.world
        assert np.array_equal(step.accelerations, res.accelerations[t])
        assert np.array_equal(world.robots, res.robots[t + 1])
        assert np.array_equal(world.targets, res.targets[t + 1])
        assert np.array_equal(world.observed, res.observed[t + 1])


def test_simulate_wants_an_instance_not_a_name():
    with pytest.raises(TypeError, match="make_controller"):
        simulate(SC, "random")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="controller instance"):
        simulate(SC, object())  # type: ignore[arg-type]


def test_run_config_gives_the_scenario_and_the_instance_decides():
    cfg = RunConfig(scenario=SC.replace(steps=5), controller="acmommt")
    res = simulate(cfg, make_controller("random"))
    assert res.steps == 5 and res.config["controller"] == "random"


class _Failing(Controller):
    """Raises at step 3; counts its close calls."""

    name = "test-failing"

    def __init__(self) -> None:
        super().__init__()
        self.closed = 0

    def compute(self, obs: Observation) -> Command:
        if obs.step == 3:
            raise RuntimeError("boom")
        return Command(accelerations=np.zeros((len(obs.views), 2)))

    def close(self) -> None:
        self.closed += 1


def test_controller_is_closed_also_when_the_run_fails():
    ctrl = _Failing()
    assert isinstance(ctrl, ControllerProtocol)
    with pytest.raises(RuntimeError, match="boom"):
        simulate(SC, ctrl)
    assert ctrl.closed == 1
    simulate(SC.replace(steps=2), ctrl)
    assert ctrl.closed == 2
