"""The per-robot controller interface: every decentralized controller, run as one
controller instance per robot over the network layer, reproduces the trajectories of
f6412a5 (before the interface) bit for bit; the robots share no state but the declared
process resources; the network delivers what the seed's rule says and nothing else."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.controllers.base import DecentralizedController
from cmommt.controllers.learned import LearnedController
from cmommt.rl.policy import ControllerPolicy
from cmommt.sim.interface import RobotControllerProtocol
from cmommt.sim.network import Message, Network, RangeChannel, channel_of
from cmommt.sim.simulator import simulate

sys.path.insert(0, str(Path(__file__).parent))
from team_cases import CASES  # noqa: E402

FIXTURE = Path(__file__).parent / "data" / "team_trajectories.npz"
#: What the robots of one team may share: read-only inputs and the process's solver
#: sessions (their state can pick another of several optima, so a team shares one).
SHARED = {"params", "scenario", "planner", "policy"}


@pytest.fixture(scope="module")
def reference():
    with np.load(FIXTURE) as data:
        return {k: data[k] for k in data.files}


@pytest.mark.parametrize("key, name, params, scenario", CASES, ids=[c[0] for c in CASES])
def test_per_robot_controllers_reproduce_f6412a5(reference, key, name, params, scenario):
    ctrl = make_controller(name, params)
    assert isinstance(ctrl, DecentralizedController)
    if isinstance(ctrl, LearnedController):
        # Not the team's batched shortcut: every robot's own controller decides.
        ctrl.compute = lambda obs: DecentralizedController.compute(ctrl, obs)  # type: ignore[method-assign]
    res = simulate(scenario, ctrl)
    np.testing.assert_array_equal(res.robots, reference[f"{key}/robots"])
    np.testing.assert_array_equal(res.roles.astype("<U16"), reference[f"{key}/roles"])


@pytest.mark.parametrize("name", ["acmommt", "local", "random", "learned", "mpc-seed", "mpc",
                                  "mpc-coop", "lattice"])
def test_robots_share_only_declared_resources(name):
    sc = Scenario(n_robots=3, n_targets=4, steps=3)
    ctrl = make_controller(name)
    ctrl.reset(sc, [np.random.default_rng(i) for i in range(3)])
    try:
        robots = ctrl.robots
        assert len(robots) == 3 and len({id(r) for r in robots}) == 3
        for i, r in enumerate(robots):
            assert isinstance(r, RobotControllerProtocol) and r.robot == i
            assert r.rng is ctrl.rngs[i]
        for attr in set(vars(robots[0])) - SHARED - {"rng", "robot"}:
            values = [vars(r)[attr] for r in robots]
            if isinstance(values[0], (int, float, str, bool, type(None))):
                continue  # immutable
            assert len({id(v) for v in values}) == 3, f"{name}: robots share {attr!r}"
    finally:
        ctrl.close()


def test_env_drives_the_team_as_simulate_does(reference):
    pytest.importorskip("pettingzoo")
    from cmommt.rl.env import CmommtParallelEnv
    from cmommt.rl.policy import run_episode
    key, name, params, sc = next(c for c in CASES if c[0] == "mpc-coop")
    res, _ = run_episode(CmommtParallelEnv(sc), ControllerPolicy(name, params), seed=sc.seed)
    np.testing.assert_array_equal(res.robots, reference[f"{key}/robots"])


# --------------------------------------------------------------------------- network
def _distances(xy):
    xy = np.asarray(xy, dtype=float)
    d = xy[:, None, :] - xy[None, :, :]
    return np.sqrt(np.einsum("ijk,ijk->ij", d, d))


def test_seed_channel_is_single_hop_within_r3():
    sc = Scenario(n_robots=3, communication_range=5000.0)
    assert channel_of(sc) == RangeChannel(5000.0)
    # 0-1 at 5000 (within: <=), 1-2 at 5000.001, 0-2 at 10000: no relaying.
    links = channel_of(sc).links(_distances([(0, 0), (5000, 0), (10000.001, 0)]))
    assert links.tolist() == [[False, True, False], [True, False, False],
                              [False, False, False]]


def test_network_delivers_once_to_recipients_fixed_at_sending():
    net = Network(RangeChannel(5000.0), 3)
    near = _distances([(0, 0), (3000, 0), (20000, 0)])
    net.send([Message(0, 0), Message(2, 0)], near)
    far = _distances([(0, 0), (30000, 0), (20000, 0)])
    # Robot 1 moved away after the sending: it still gets what reached it then.
    assert [(m.sender, m.step) for m in net.receive(1, 0)] == [(0, 0)]
    assert net.receive(1, 0) == ()                      # reading empties the inbox
    assert net.receive(2, 0) == () and net.receive(0, 0) == ()
    net.send([Message(1, 1)], far)
    assert net.receive(0, 1) == ()
    # The seed's channel has no delay: a message is due at its own step, not before.
    net.send([Message(0, 3)], near)
    assert net.receive(1, 2) == () and [m.step for m in net.receive(1, 3)] == [3]


def test_message_reach_limits_delivery_and_is_validated():
    net = Network(RangeChannel(5000.0), 3)
    net.send([Message(0, 0, reach=3500.0)], _distances([(0, 0), (3000, 0), (4000, 0)]))
    assert [m.sender for m in net.receive(1, 0)] == [0] and net.receive(2, 0) == ()
    with pytest.raises(Exception, match="message.reach"):
        Message(0, 0, reach=-1.0)
    with pytest.raises(Exception, match="channel.range"):
        RangeChannel(0.0)


class _Echo:
    """A robot that records what it heard and says its own step."""

    def __init__(self, robot):
        self.robot, self.heard = robot, []

    def act(self, view, inbox):
        from cmommt.sim.interface import Decision, RobotCommand
        self.heard.append([(m.sender, m.step) for m in inbox])
        return Decision(RobotCommand(np.zeros(2)), Message(self.robot, view.step))

    def close(self):
        pass


@pytest.mark.parametrize("sequential", [False, True])
def test_team_order_of_action(sequential):
    from cmommt.sim.interface import Observation
    from cmommt.sim.team import Team
    from cmommt.sim.views import build_views

    sc = Scenario(n_robots=3, n_targets=1)
    robots = np.array([[0.0, 0, 0, 0], [1000.0, 0, 0, 0], [2000.0, 0, 0, 0]])
    echoes = [_Echo(i) for i in range(3)]
    team = Team(echoes, Network(channel_of(sc), 3), sequential=sequential)
    for t in (0, 1):
        views = build_views(sc, robots, np.zeros((1, 4)), step=t)
        team.step(Observation(step=t, views=views[::-1]))   # any order of views
    if sequential:   # robot i hears this step's j < i and the last step's j > i
        assert echoes[0].heard == [[], [(1, 0), (2, 0)]]
        assert echoes[1].heard == [[(0, 0)], [(0, 1), (2, 0)]]
        assert echoes[2].heard == [[(0, 0), (1, 0)], [(0, 1), (1, 1)]]
    else:            # everybody hears the others' messages of the step before
        for i, e in enumerate(echoes):
            assert e.heard == [[], [(j, 0) for j in range(3) if j != i]]
    assert team.heard[2] == (0, 1)
