"""The clairvoyant team against brute force, the simulator and the static bound."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from cmommt.analysis.bound import scenario_bound, scenario_target_trajectory
from cmommt.analysis.clairvoyant import (
    Lattice,
    PlanReplay,
    clairvoyant_team,
    plan_robot,
    replay,
    scenario_clairvoyant,
)
from cmommt.config import Scenario
from cmommt.errors import UsageError
from cmommt.sim import dynamics
from cmommt.sim.bounds import admissible_accelerations
from cmommt.sim.simulator import simulate

A_MAX, V_MAX, DT = 100.0, 200.0, 1.0


def test_lattice_of_the_seed_limits():
    lat = Lattice.of(DT, V_MAX, A_MAX)
    speeds = np.hypot(*(lat.velocities * A_MAX * DT).T)
    assert lat.velocities.shape == (13, 2) and speeds.max() == V_MAX
    assert lat.h == 50.0 and lat.reach == 4
    assert sum(len(s) for s in lat.successors) == 77
    zero = int(np.flatnonzero((lat.velocities == 0).all(axis=1))[0])
    assert len(lat.successors[zero]) == 9


def _brute_force(targets_xy, weights, start, radius, work_radius, m0=(0, 0)):
    """Best count over every command sequence in {-a, 0, a}^2 the simulator keeps as given."""
    steps = targets_xy.shape[0] - 1
    moves = [np.array(u, dtype=float) for u in itertools.product((-A_MAX, 0.0, A_MAX),
                                                                 repeat=2)]
    best, cut = -1, 0
    for seq in itertools.product(moves, repeat=steps):
        state = np.array([[start[0], start[1], A_MAX * DT * m0[0], A_MAX * DT * m0[1]]])
        value, kept = 0, True
        for t, u in enumerate(seq, 1):
            applied = admissible_accelerations(state, u[None], DT, V_MAX, A_MAX, work_radius)
            if not np.array_equal(applied, u[None]):
                kept = False
                break
            state = dynamics.step(state, applied, DT)
            d = np.sqrt(((targets_xy[t] - state[0, :2]) ** 2).sum(axis=1))
            value += int((weights[t] * (d <= radius)).sum())
        if kept:
            best = max(best, value)
        else:
            cut += 1
    return best, cut


@pytest.mark.parametrize("case", range(6))
def test_single_robot_dp_equals_brute_force(case):
    rng = np.random.default_rng(case)
    steps, n_t, radius = 4, 3, 120.0
    start = rng.uniform(-50, 50, size=2)
    # Targets drift at up to 150 units/s from near the start, so where to go matters.
    p0 = rng.uniform(-300, 300, size=(n_t, 2))
    vel = rng.uniform(-150, 150, size=(n_t, 2))
    targets = p0[None] + np.arange(steps + 1)[:, None, None] * vel[None]
    weights = rng.integers(0, 3, size=(steps + 1, n_t))
    # case 3: a work area small enough that the simulator's margin cuts some moves
    work_radius = 600.0 if case == 3 else 1e6
    # cases 4, 5: the robot starts moving (as in a receding-horizon replan)
    m0 = {4: (2, 0), 5: (-1, 1)}.get(case, (0, 0))
    plan = plan_robot(targets, weights, start, observation_range=radius,
                      work_radius=work_radius, dt=DT, v_max=V_MAX, a_max=A_MAX,
                      start_velocity=m0)
    best, cut = _brute_force(targets, weights, start, radius, work_radius, m0)
    assert plan.value == best
    if case == 3:   # the margin does cut sequences the speed limit alone keeps
        assert cut > _brute_force(targets, weights, start, radius, 1e6)[1]
    assert plan.positions.shape == (steps + 1, 2) and plan.accelerations.shape == (steps, 2)


@pytest.mark.parametrize("n_robots,n_targets,radius", [(2, 4, 3000.0), (3, 6, 8000.0)])
def test_team_replays_exactly_and_stays_below_the_bound(n_robots, n_targets, radius):
    sc = Scenario(n_robots=n_robots, n_targets=n_targets, steps=40, seed=7, work_radius=radius)
    res = scenario_clairvoyant(sc, rounds=2)
    run = replay(sc, res)
    # The simulator applies every command unchanged and observes what was planned.
    assert np.array_equal(run.accelerations, res.accelerations)
    assert np.abs(run.robots[:, :, :2] - res.positions).max() < 1e-6
    assert run.a_metric == res.a_metric
    assert np.array_equal(run.observed.sum(axis=1), res.covered)
    assert res.a_metric <= scenario_bound(sc).a_bound
    assert list(res.history) == sorted(res.history) and res.history[-1] == res.a_metric
    assert np.abs(res.accelerations).max() <= A_MAX


def test_team_beats_each_robot_alone():
    sc = Scenario(n_robots=2, n_targets=6, steps=40, seed=3, work_radius=6000.0)
    xy = scenario_target_trajectory(sc)[..., :2]
    res = scenario_clairvoyant(sc, rounds=1)
    for start in res.positions[0]:
        alone = plan_robot(xy, np.ones(xy.shape[:2], dtype=np.int64), start,
                           observation_range=sc.observation_range,
                           work_radius=sc.work_radius, dt=sc.dt, v_max=sc.robot_max_speed,
                           a_max=sc.robot_max_accel)
        assert res.covered[1:].sum() >= alone.value
    assert res.covered[1:].sum() <= sum(
        plan_robot(xy, np.ones(xy.shape[:2], dtype=np.int64), s,
                   observation_range=sc.observation_range, work_radius=sc.work_radius,
                   dt=sc.dt, v_max=sc.robot_max_speed, a_max=sc.robot_max_accel).value
        for s in res.positions[0])


def test_deterministic():
    sc = Scenario(n_robots=2, n_targets=4, steps=30, seed=11, work_radius=4000.0)
    a, b = scenario_clairvoyant(sc), scenario_clairvoyant(sc)
    assert np.array_equal(a.accelerations, b.accelerations) and a.history == b.history


def test_bad_input_names_the_field():
    xy = np.zeros((3, 1, 2))
    with pytest.raises(UsageError, match="rounds"):
        clairvoyant_team(xy, np.zeros((1, 2)), observation_range=100.0, work_radius=1e4,
                         dt=DT, v_max=V_MAX, a_max=A_MAX, rounds=-1)
    with pytest.raises(UsageError, match="robot_max_speed"):
        Lattice.of(DT, 50.0, A_MAX)
    with pytest.raises(UsageError, match="robot_max_speed"):
        Lattice.of(DT, 1000.0, A_MAX)
    with pytest.raises(UsageError, match="start_velocity"):
        plan_robot(np.zeros((3, 1, 2)), np.ones((3, 1)), np.zeros(2), observation_range=1.0,
                   work_radius=1e4, dt=DT, v_max=V_MAX, a_max=A_MAX, start_velocity=(2, 1))
    with pytest.raises(UsageError, match="work_radius"):
        plan_robot(np.full((2001, 1, 2), 1e6), np.ones((2001, 1)), np.zeros(2),
                   observation_range=100.0, work_radius=2e6, dt=DT, v_max=V_MAX,
                   a_max=A_MAX)
    with pytest.raises(UsageError, match="steps: .* needs 33.5 GiB"):
        plan_robot(np.full((1001, 1, 2), 3e4), np.ones((1001, 1)), np.zeros(2),
                   observation_range=2600.0, work_radius=5e4, dt=DT, v_max=V_MAX,
                   a_max=A_MAX)
    sc = Scenario(n_robots=1, n_targets=1, steps=5, seed=0)
    with pytest.raises(UsageError, match="accelerations"):
        simulate(sc, PlanReplay(np.zeros((4, 1, 2))))
