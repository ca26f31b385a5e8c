"""Every registered controller under a noisy, missing sensor and a breakdown.

Nothing crashes, the run is a function of its seed (two runs bit-identical), the robot
out of the team is recorded as ``down`` from its step, and the A-metric is the truth.
The MPC controllers plan on the sensed estimates; ``mpc-central`` plans on the world's
truth (a centralized controller is given the world state), so only the breakdown
changes its inputs.
"""

import numpy as np
import pytest

from cmommt.config import Channel, Fault, Scenario, Sensing
from cmommt.controllers import available_controllers, make_controller
from cmommt.sim.simulator import simulate

#: Large noise (velocity noise near the targets' top speed) and a steep fall-off, so
#: targets come and go from the views and the estimates leave the targets' speed range.
SENSOR = Sensing(detection_range=4000.0, detection_probability=0.9,
                 detection_probability_edge=0.3, position_noise=800.0, velocity_noise=120.0)
#: Every registered controller (a new one is covered as soon as it registers) under
#: seed-4.2; the cheap ones also under the sensing rule (the MPC ones cost seconds a run).
CASES = [(name, rule) for name in available_controllers()
         for rule in (("seed-4.2",) if name.startswith("mpc") else ("seed-4.2", "sensing"))]



def _runs_alike_and_observe_the_truth(sc, name):
    """Two runs of ``sc`` are bit-identical, robot 1 is down from step 8, and ``observed``
    is recounted from the trajectories and the active mask; the first run."""
    a = simulate(sc, make_controller(name))
    b = simulate(sc, make_controller(name))
    for field in ("robots", "targets", "accelerations", "observed", "roles", "active"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    assert np.all(a.roles[8:, 1] == "down") and not np.any(a.roles[:8] == "down")
    assert np.all(np.isfinite(a.robots))
    d = np.linalg.norm(a.robots[:, :, None, 0:2] - a.targets[:, None, :, 0:2], axis=-1)
    truth = ((d <= sc.observation_range) & a.active[:, :, None]).any(axis=1)
    assert np.array_equal(a.observed, truth)
    return a

def test_the_cases_cover_the_controllers_of_the_issue():
    assert {"acmommt", "learned", "local", "random", "mpc", "mpc-seed", "mpc-coop",
            "mpc-central"} <= {name for name, _ in CASES}


@pytest.mark.parametrize("name,knowledge", CASES)
def test_every_controller_runs_deterministically_under_a_sensor_and_a_breakdown(name,
                                                                                 knowledge):
    sc = Scenario(n_robots=3, n_targets=6, steps=20, seed=4, start_square=8000.0,
                  knowledge=knowledge, sensing=SENSOR, faults=(Fault(1, 8),))
    _runs_alike_and_observe_the_truth(sc, name)


def test_mpc_central_plans_without_a_broken_robot():
    # Robot 0 is out: the team plan is robot 1's alone, the very command a one-robot
    # team in the same world gets, and robot 0 is told to brake.
    from cmommt.sim.interface import Observation, WorldState

    robots = np.array([[0.0, 0.0, 50.0, 0.0], [1000.0, 500.0, 0.0, -20.0]])
    targets = np.array([[2000.0, 0.0, 30.0, 10.0], [-1500.0, 800.0, 0.0, 0.0],
                        [900.0, 4000.0, -40.0, 0.0]])
    two = make_controller("mpc-central")
    two.reset(Scenario(n_robots=2, n_targets=3), [np.random.default_rng(0)] * 2)
    one = make_controller("mpc-central")
    one.reset(Scenario(n_robots=1, n_targets=3), [np.random.default_rng(0)])
    cmd2 = two.compute(Observation(0, [], WorldState(robots, targets,
                                                     np.array([False, True]))))
    cmd1 = one.compute(Observation(0, [], WorldState(robots[1:], targets)))
    assert np.array_equal(cmd2.accelerations[1], cmd1.accelerations[0])
    assert cmd2.roles[0] == "down" and cmd2.roles[1] == cmd1.roles[0] == "mpc"
    assert np.array_equal(cmd2.accelerations[0], [-50.0, 0.0])
    assert np.isfinite(cmd2.solve_times[1]) and np.isnan(cmd2.solve_times[0])
    two.close()
    one.close()


#: The issue's headline setting degraded: detection range 5000 over a lossy, delayed
#: mesh, with one robot broken down halfway.
HEADLINE = dict(sensing=Sensing(detection_range=5000.0, position_noise=100.0,
                                velocity_noise=10.0),
                channel=Channel(topology="mesh", loss=0.3, delay=2),
                faults=(Fault(1, 8),))


@pytest.mark.parametrize("name", available_controllers())
def test_every_controller_runs_deterministically_over_a_lossy_mesh_with_a_breakdown(name):
    sc = Scenario(n_robots=3, n_targets=6, steps=20, seed=6, start_square=8000.0,
                  **HEADLINE)
    a = _runs_alike_and_observe_the_truth(sc, name)
    # The targets and the initial state are the seed's draws whatever the settings.
    plain = simulate(Scenario(n_robots=3, n_targets=6, steps=20, seed=6,
                              start_square=8000.0), make_controller(name))
    assert np.array_equal(a.robots[0], plain.robots[0])
    assert np.array_equal(a.targets, plain.targets)
