"""lattice: its plan against brute force, the receding-horizon oracle it turns into a
controller, messages and their range, determinism, division of labour, states off the
lattice, the rim, empty views and bad input."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from benchmark_scripts import load_benchmark
from cmommt.cli.main import main as cli_main
from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.controllers.lattice import LatticeMessage
from cmommt.errors import ConfigError
from cmommt.lattice import plan_robot
from cmommt.sim import dynamics
from cmommt.sim.bounds import admissible_accelerations, work_area_margin
from cmommt.sim.interface import Observation
from cmommt.sim.simulator import simulate
from cmommt.sim.views import build_views


def _ctrl(scenario, **params):
    ctrl = make_controller("lattice", params)
    ctrl.reset(scenario, [np.random.default_rng(i) for i in range(scenario.n_robots)])
    return ctrl


def _drive(ctrl, sc, robots, targets, steps, first=0, targets_move=False):
    """Run ``ctrl`` by hand: views, team step, the simulator's limits, eq. (2)."""
    out = []
    for t in range(first, first + steps):
        cmd = ctrl.compute(Observation(step=t, views=build_views(sc, robots, targets, t)))
        applied = admissible_accelerations(robots, cmd.accelerations, sc.dt,
                                           sc.robot_max_speed, sc.robot_max_accel,
                                           sc.work_radius)
        out.append((cmd, applied))
        robots = dynamics.step(robots, applied, sc.dt)
        if targets_move:
            targets = targets.copy()
            targets[:, 0:2] += targets[:, 2:4] * sc.dt
    return robots, out


# --------------------------------------------------------------------------- the plan
def test_plan_equals_brute_force_over_every_lattice_path():
    # One robot, moving on the lattice, three targets drifting near it, R1 small enough
    # that where to go matters; global knowledge, so the view holds all three.
    sc = Scenario(n_robots=1, n_targets=3, observation_range=120.0, sensing_range=200.0,
                  communication_range=300.0, work_radius=100000.0, knowledge="global",
                  steps=50)
    rng = np.random.default_rng(4)
    for _ in range(3):
        robot = np.array([[10.0, -20.0, 100.0, 0.0]])
        targets = np.hstack([rng.uniform(-300, 300, (3, 2)), rng.uniform(-150, 150, (3, 2))])
        ctrl = _ctrl(sc, horizon=3, replan=3)
        _, [(cmd, applied)] = _drive(ctrl, sc, robot, targets, 1)
        me = ctrl.robots[0]
        planned = me._positions
        # Independent reference: every command sequence the simulator keeps unchanged,
        # targets moving straight (far from the rim), counted against R1.
        future = targets[None, :, 0:2] + np.arange(4)[:, None, None] * targets[None, :, 2:4]
        best = -1
        moves = [np.array(u) for u in itertools.product((-100.0, 0.0, 100.0), repeat=2)]
        for seq in itertools.product(moves, repeat=3):
            s, value, kept = robot.copy(), 0, True
            for t, u in enumerate(seq, 1):
                a = admissible_accelerations(s, u[None], 1.0, 200.0, 100.0, sc.work_radius)
                if not np.array_equal(a, u[None]):
                    kept = False
                    break
                s = dynamics.step(s, a, 1.0)
                value += int((np.hypot(*(future[t] - s[0, 0:2]).T) <= 120.0).sum())
            if kept:
                best = max(best, value)
        got = sum(int((np.hypot(*(future[t] - planned[t]).T) <= 120.0).sum())
                  for t in range(1, 4))
        assert got == best
        np.testing.assert_array_equal(applied, cmd.accelerations)   # followed as planned


def test_moving_start_accelerations_replay_the_planned_positions():
    targets = np.zeros((6, 1, 2)) + np.array([900.0, 300.0])
    plan = plan_robot(targets, np.ones((6, 1), dtype=np.int64), np.array([0.0, 0.0]),
                      observation_range=100.0, work_radius=1e5, dt=1.0, v_max=200.0,
                      a_max=100.0, start_velocity=(2, 0))
    state = np.array([[0.0, 0.0, 200.0, 0.0]])
    for t, u in enumerate(plan.accelerations, 1):
        state = dynamics.step(state, u[None], 1.0)
        np.testing.assert_allclose(state[0, 0:2], plan.positions[t], atol=1e-9)


# --------------------------------------------------------------------------- the oracle
@pytest.fixture(scope="module")
def fdp():
    return load_benchmark("foresight_dp")


@pytest.mark.parametrize("seed", [3, 11])
def test_reproduces_the_receding_oracle_with_team_wide_hearing(fdp, seed):
    # With R3 beyond the area and the "sensing" rule, the view already holds every target
    # the oracle's robots learn (within R2 of any robot) at the step it learns it, and
    # plan_age = 1 uses exactly the plans the oracle uses (this step's of the robots
    # before, the last replan's of those after): the runs agree.
    sc = Scenario(n_robots=3, n_targets=6, work_radius=6000.0, steps=40, seed=seed,
                  knowledge="sensing", sensing_range=3000.0, communication_range=1e9)
    run = simulate(sc, make_controller("lattice", {"plan_age": 1}))
    ref = fdp.receding(sc, 30, 5, "straight", "local", 20, sense=3000.0)
    assert run.a_metric == ref["a"]
    assert (run.roles == "plan").sum() == ref["calls"]


@pytest.mark.parametrize("seed", [1, 2])
def test_one_robot_under_the_seed_rule_reproduces_the_oracle(fdp, seed):
    # Alone, a robot learns only through its own R1, as the oracle's local knowledge;
    # with teammates, the reports of robots acting later in a step reach it a step late
    # (the team's order of action), which the oracle does not model: see docs/lattice.md.
    sc = Scenario(n_robots=1, n_targets=5, work_radius=6000.0, steps=60, seed=seed)
    run = simulate(sc, make_controller("lattice"))
    ref = fdp.receding(sc, 30, 5, "straight", "local", 20)
    assert run.a_metric == ref["a"]


# --------------------------------------------------------------------------- messages
def test_plans_reach_only_teammates_within_r3():
    sc = Scenario(n_robots=3, n_targets=3, work_radius=30000.0)
    robots = np.array([[0.0, 0, 0, 0], [3000, 0, 0, 0], [12000, 0, 0, 0]])
    targets = np.array([[300.0, 0, 20, 0], [3300, 0, 20, 0], [12300, 0, 20, 0]])
    ctrl = _ctrl(sc)
    moved, _ = _drive(ctrl, sc, robots, targets, 1)
    assert ctrl.team.heard == {0: (), 1: (0,), 2: ()}   # in turn: robot 0 spoke first
    _drive(ctrl, sc, moved, targets, 1, first=1)
    # sequential: robot 1 hears robot 0 of this step, robot 0 robot 1 of the last
    assert ctrl.team.heard == {0: (1,), 1: (0,), 2: ()}
    assert sorted(ctrl.robots[0]._mates) == [1] and not ctrl.robots[2]._mates
    m = ctrl.robots[1]._mates[0]
    assert isinstance(m, LatticeMessage) and m.step == 1 and m.plan_step == 0
    assert m.target_ids.tolist() == [0]          # first-hand: what robot 0 observes
    np.testing.assert_allclose(m.positions[0], robots[0, 0:2])
    # A robot no one hears plans as if alone.
    sc1 = Scenario(n_robots=1, n_targets=1, work_radius=30000.0)
    alone = _ctrl(sc1)
    _, lone = _drive(alone, sc1, robots[[2]], targets[[2]], 2)
    _, team = _drive(_ctrl(sc), sc, robots, targets, 2)
    for (c1, _), (c3, _) in zip(lone, team):
        np.testing.assert_array_equal(c1.accelerations[0], c3.accelerations[2])
    # A shorter message range cuts the link between 0 and 1 as well.
    short = _ctrl(sc, message_range=2000.0)
    _drive(short, sc, robots, targets, 2)
    assert short.team.heard == {0: (), 1: (), 2: ()}


def test_stale_plans_are_not_used():
    m = LatticeMessage(1, 4, plan_step=0, positions=np.arange(8.0).reshape(4, 2),
                       target_ids=np.zeros(0, int), target_states=np.zeros((0, 4)))
    np.testing.assert_array_equal(m.positions_at(2, 3), [[4, 5], [6, 7], [6, 7], [6, 7]])
    sc = Scenario(n_robots=2, n_targets=1)
    ctrl = _ctrl(sc, plan_age=3)
    me = ctrl.robots[0]
    me._mates = {1: m}
    pred = np.zeros((4, 1, 2)) + np.array([4.0, 5.0])  # on the teammate's plan
    assert me.free_weights(7, pred).sum() == 0            # age 3: counts
    assert me.free_weights(8, pred).sum() == 4            # age 4: ignored


# --------------------------------------------------------------------------- runs
def test_determinism_with_per_robot_instances():
    sc = Scenario(n_robots=3, n_targets=6, work_radius=8000.0, steps=30, seed=5)
    ctrl = make_controller("lattice")
    a = simulate(sc, ctrl)
    b = simulate(sc, ctrl)             # the same instance, new robots at reset
    c = simulate(sc, make_controller("lattice"))
    for other in (b, c):
        np.testing.assert_array_equal(a.robots, other.robots)
        np.testing.assert_array_equal(a.roles, other.roles)
    assert len({id(r) for r in ctrl.robots}) == 3
    assert set(a.role_counts()) <= {"plan", "lattice"}
    np.testing.assert_array_equal(a.accelerations, a.commanded_accelerations)


def test_two_robots_split_two_separated_groups():
    sc = Scenario(n_robots=2, n_targets=6, work_radius=20000.0, knowledge="global")
    robots = np.array([[0.0, 0, 0, 0], [0, 400, 0, 0]])
    groups = [(-6000.0, 0.0), (6000.0, 300.0)]
    targets = np.array([[gx + dx, gy + dy, 0, 0] for gx, gy in groups
                        for dx, dy in ((0, 0), (300, 200), (-200, 300))])
    robots, _ = _drive(_ctrl(sc), sc, robots, targets, 40)
    d = np.hypot(*(targets[None, :, 0:2] - robots[:, None, 0:2]).transpose(2, 0, 1))
    holder = [set(np.flatnonzero(d[:, j] <= sc.observation_range)) for j in range(6)]
    assert all(holder[j] for j in range(6))             # every target observed
    assert holder[0] & holder[1] & holder[2] and holder[3] & holder[4] & holder[5]
    assert not (holder[0] & holder[3])                  # by different robots


def test_no_targets_one_robot_and_the_rim():
    # An empty view: a legal command, a message, no crash.
    sc = Scenario(n_robots=1, n_targets=1, work_radius=20000.0, steps=20)
    far = np.array([[15000.0, 0, 0, 0]])
    robot, out = _drive(_ctrl(sc), sc, np.array([[0.0, 0, 0, 0]]), far, 6)
    assert all(np.array_equal(c.accelerations, a) for c, a in out)
    # A robot near the rim, moving outwards off the lattice: it enters the lattice in one
    # step and from then on the simulator never changes its command.
    sc = Scenario(n_robots=1, n_targets=1, work_radius=3000.0, steps=30, knowledge="global")
    start = np.array([[2500.0, 0, 150, 37]])
    assert work_area_margin(start[:, 0:2], start[:, 2:4], 100.0, 1.0, 3000.0)[0] >= 0
    robot, out = _drive(_ctrl(sc), sc, start, np.array([[-2000.0, 0, 0, 0]]), 12)
    assert [c.roles[0] for c, _ in out[:2]] == ["plan", "lattice"]
    assert all(np.array_equal(c.accelerations, a) for c, a in out)
    assert np.hypot(*robot[0, 0:2]) < 3000.0


def test_a_state_knocked_off_the_plan_is_replanned():
    sc = Scenario(n_robots=1, n_targets=1, work_radius=20000.0, steps=30, knowledge="global")
    ctrl = _ctrl(sc)
    robot = np.array([[0.0, 0, 0, 0]])
    target = np.array([[4000.0, 0, 0, 0]])
    robot, out = _drive(ctrl, sc, robot, target, 2)
    assert [c.roles[0] for c, _ in out] == ["plan", "lattice"]
    robot = robot + np.array([[7.0, 0, 33.0, -5.0]])   # knocked off
    robot, out = _drive(ctrl, sc, robot, target, 3, first=2)
    assert [c.roles[0] for c, _ in out] == ["plan", "lattice", "lattice"]
    assert all(np.array_equal(c.accelerations, a) for c, a in out)


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("param, field", [
    ("replan=0", "controller.replan"),
    ("replan=40", "controller.replan"),
    ("horizon=0", "controller.horizon"),
    ("memory=-1", "controller.memory"),
    ("plan_age=1.5", "controller.plan_age"),
    ("sequential=1", "controller.sequential"),
    ("message_range=9000", "controller.message_range"),
])
def test_cli_bad_input_is_one_line_exit_2(param, field, capsys, tmp_path):
    out = tmp_path / "run.npz"
    code = cli_main(["run", "--controller", "lattice", "--param", param, "--steps", "3",
                     "--no-progress", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and field in err[0], err
    assert not out.exists()


def test_speed_limit_the_lattice_cannot_hold():
    ctrl = make_controller("lattice")
    with pytest.raises(ConfigError) as err:
        ctrl.reset(Scenario(robot_max_speed=50.0), [np.random.default_rng(0)] * 2)
    assert err.value.field == "scenario.robot_max_speed"

