"""Tests of Parker's A-CMOMMT and the unweighted ``local`` variant.

Reference values come from the piecewise-linear force functions of Parker (2002) with
the breakpoints of ``docs/acmommt.md`` at do3 = R1 = 2600: do1 = 416, do2 = 832,
do4 = 3120, dr1 = 1300, dr2 = 2080.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.controllers.acmommt import (
    ACMOMMTParams,
    robot_force_magnitude,
    target_force_magnitude,
)
from cmommt.errors import ConfigError
from cmommt.sim import dynamics
from cmommt.sim.bounds import admissible_accelerations
from cmommt.sim.simulator import simulate
from cmommt.sim.views import LocalView, build_views

DO = (416.0, 832.0, 2600.0, 3120.0)
DR = (1300.0, 2080.0)


def make_view(state, targets=(), teammates=(), shared=None, robot=0, step=0) -> LocalView:
    """A hand-built view: targets/teammates as (x, y, vx, vy) rows."""
    tg = np.array(targets, dtype=float).reshape(-1, 4)
    tm = np.array(teammates, dtype=float).reshape(-1, 4)
    me = np.asarray(state, dtype=float)
    shared = np.zeros(len(tg), bool) if shared is None else np.asarray(shared, bool)
    return LocalView(
        robot=robot, state=me, teammate_ids=np.arange(1, len(tm) + 1), teammates=tm,
        teammate_observed_counts=np.zeros(len(tm), int), target_ids=np.arange(len(tg)),
        targets=tg, observed_by_self=np.hypot(*(tg[:, 0:2] - me[0:2]).T) <= 2600.0,
        observed_by_teammate=shared, step=step)


def fresh(name: str, params=None, n_robots: int = 1):
    """Robot 0's own controller of a freshly reset team."""
    ctrl = make_controller(name, params)
    ctrl.reset(Scenario(n_robots=n_robots, n_targets=1, work_radius=1e6),
               [np.random.default_rng(i) for i in range(n_robots)])
    return ctrl.robots[0]


# ---------------------------------------------------------------- force functions
@pytest.mark.parametrize("d, expected", [
    (0.0, -1.0), (208.0, -0.5), (416.0, 0.0),       # repulsive segment
    (624.0, 0.5), (832.0, 1.0),                     # rising attraction
    (1500.0, 1.0), (2600.0, 1.0),                   # full attraction up to do3
    (2860.0, 0.5), (3120.0, 0.0),                   # fading to the predictive range
    (3500.0, 0.0), (1e6, 0.0),                      # nothing beyond
])
def test_target_force_segments(d, expected):
    assert target_force_magnitude(np.array([d]), *DO)[0] == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("d, expected", [
    (0.0, -1.0), (650.0, -1.0), (1300.0, -1.0), (1690.0, -0.5), (2080.0, 0.0), (5000.0, 0.0),
])
def test_robot_force_segments(d, expected):
    assert robot_force_magnitude(np.array([d]), *DR)[0] == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("b", DO)
def test_target_force_continuous_at_breakpoints(b):
    eps = 1e-6
    lo, hi = target_force_magnitude(np.array([b - eps, b + eps]), *DO)
    assert abs(hi - lo) < 1e-8


@settings(max_examples=200, deadline=None)
@given(st.floats(0, 5000), st.floats(0, 5000))
def test_force_functions_bounded_and_lipschitz(a, b):
    fa, fb = target_force_magnitude(np.array([a, b]), *DO)
    # Steepest segment is the first two (slope 1/416).
    assert -1.0 <= fa <= 1.0 and abs(fa - fb) <= abs(a - b) / 416.0 + 1e-12
    ra, rb = robot_force_magnitude(np.array([a, b]), *DR)
    assert -1.0 <= ra <= 0.0 and abs(ra - rb) <= abs(a - b) / 780.0 + 1e-12


# ---------------------------------------------------------------- forces and weights
def test_close_robots_repel():
    ctrl = fresh("acmommt")
    view = make_view([0, 0, 0, 0], teammates=[[500.0, 0, 0, 0]])
    f_t, f_r = ctrl.forces(view)
    assert np.allclose(f_t, 0) and np.allclose(f_r, [-1.0, 0.0])
    cmd = ctrl.command(view)
    # Whatever the random wander heading, the repulsion wins along x.
    assert cmd.role == "wander" and cmd.accel[0] < 0


def test_repulsion_while_tracking_pushes_apart():
    ctrl = fresh("acmommt")
    # Target due north at full attraction, teammate 1690 east (half repulsion).
    view = make_view([0, 0, 0, 0], targets=[[0, 1500, 0, 0]], teammates=[[1690, 0, 0, 0]])
    f_t, f_r = ctrl.forces(view)
    assert np.allclose(f_t, [0, 1]) and np.allclose(f_r, [-0.5, 0])
    cmd = ctrl.command(view)
    assert cmd.role == "track" and cmd.accel[0] < 0 < cmd.accel[1]


@pytest.mark.parametrize("shared, w_acmommt", [(True, 0.25), (False, 1.0)])
def test_weight_lowered_when_teammate_observes(shared, w_acmommt):
    view = make_view([0, 0, 0, 0], targets=[[1500, 0, 0, 0]], shared=[shared])
    assert fresh("acmommt").forces(view)[0] == pytest.approx([w_acmommt, 0])
    # ``local`` ignores who observes what.
    assert fresh("local").forces(view)[0] == pytest.approx([1.0, 0])


def test_shared_weight_parameter_is_used():
    view = make_view([0, 0, 0, 0], targets=[[1500, 0, 0, 0]], shared=[True])
    assert fresh("acmommt", {"shared_weight": 0.6}).forces(view)[0] == pytest.approx([0.6, 0])


def test_speed_rules():
    # Target at 624: magnitude 0.5.
    view = make_view([0, 0, 0, 0], targets=[[624, 0, 0, 0]])
    prop = fresh("acmommt")
    prop.scenario = prop.scenario.replace(robot_max_accel=1e6)  # reach v_des in one step
    assert prop.command(view).accel == pytest.approx([100.0, 0])
    const = fresh("acmommt", {"speed_rule": "constant"})
    const.scenario = const.scenario.replace(robot_max_accel=1e6)
    assert const.command(view).accel == pytest.approx([200.0, 0])


def test_predictive_tracking_uses_dead_reckoned_position():
    ctrl = fresh("acmommt")
    ctrl.command(make_view([0, 0, 0, 0], targets=[[2500, 0, 100, 0]], step=0))
    # Step 1: the target has left the view; it is predicted at (2600, 0) and still pulls.
    gone = make_view([0, 0, 0, 0], step=1)
    f_t, _ = ctrl.forces(gone)
    assert f_t == pytest.approx([1.0, 0])
    assert ctrl.command(make_view([0, 0, 0, 0], step=2)).role == "track"
    # Beyond the memory the robot gives up and wanders.
    assert ctrl.command(make_view([0, 0, 0, 0], step=2 + 25)).role == "wander"
    # With memory_steps = 0 it wanders at once.
    no_mem = fresh("acmommt", {"memory_steps": 0})
    no_mem.command(make_view([0, 0, 0, 0], targets=[[2500, 0, 100, 0]], step=0))
    assert no_mem.command(make_view([0, 0, 0, 0], step=1)).role == "wander"


def test_prediction_dropped_beyond_predictive_range():
    ctrl = fresh("acmommt")
    ctrl.command(make_view([0, 0, 0, 0], targets=[[3000, 0, 150, 0]], step=0))
    # Predicted at 3000 + 2 * 150 = 3300 > do4 = 3120: forgotten.
    assert ctrl.command(make_view([0, 0, 0, 0], step=2)).role == "wander"
    assert ctrl.memory.remembered(0) == ()


# ---------------------------------------------------------------- closed loop
def test_single_target_is_reached_and_followed():
    sc = Scenario(n_robots=1, n_targets=1, work_radius=1e6)
    ctrl = make_controller("acmommt")
    ctrl.reset(sc, [np.random.default_rng(0)])
    robot = np.array([[0.0, 0.0, 0.0, 0.0]])
    target = np.array([[2400.0, 0.0, 90.0, 110.0]])
    dists = []
    for t in range(300):
        if t == 150:  # a sharp turn halfway
            target[0, 2:4] = [-130.0, 60.0]
        view = build_views(sc, robot, target, step=t)[0]
        cmd = ctrl.robots[0].command(view)
        u = admissible_accelerations(robot, cmd.accel[None, :], sc.dt, sc.robot_max_speed,
                                     sc.robot_max_accel, sc.work_radius)
        robot = dynamics.step(robot, u, sc.dt)
        target[0, 0:2] += target[0, 2:4] * sc.dt
        dists.append(float(np.hypot(*(robot[0, 0:2] - target[0, 0:2]))))
    dists = np.array(dists)
    assert dists.max() <= sc.observation_range
    # It follows: after settling it stays near the comfort zone, well inside R1.
    assert dists[50:].max() < 0.5 * sc.observation_range
    assert np.hypot(*robot[0, 0:2]) > 20000.0  # it travelled with the target


def test_deterministic():
    sc = Scenario(n_robots=3, n_targets=12, work_radius=10000.0, steps=120, seed=7)
    a, b = simulate(sc, make_controller("acmommt")), simulate(sc, make_controller("acmommt"))
    for name in ("robots", "targets", "accelerations", "observed", "roles"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.a_metric == b.a_metric


def test_reset_clears_memory():
    sc = Scenario(n_robots=2, n_targets=8, work_radius=20000.0, steps=100, seed=3)
    ctrl = make_controller("acmommt")
    first = simulate(sc, ctrl)
    again = simulate(sc, ctrl)  # the same instance, reused
    np.testing.assert_array_equal(first.robots, again.robots)


# ---------------------------------------------------------------- A-metric sanity
def test_beats_random_on_paired_seeds():
    runs = {name: [simulate(Scenario(n_robots=2, n_targets=8, work_radius=20000.0, seed=s),
                            make_controller(name)).a_metric for s in range(8)] for name in ("acmommt", "random")}
    assert np.mean(runs["acmommt"]) > np.mean(runs["random"]) + 0.15


@pytest.mark.parametrize("name", ["acmommt", "local"])
def test_small_area_everything_observed(name):
    a = [simulate(Scenario(n_robots=2, n_targets=8, work_radius=1000.0, seed=s),
                  make_controller(name)).a_metric
         for s in range(4)]
    assert np.mean(a) > 0.99


# ---------------------------------------------------------------- parameters
@pytest.mark.parametrize("kw, field", [
    ({"do1_ratio": 0.4}, "do2_ratio"),
    ({"do2_ratio": 1.0}, "do2_ratio"),
    ({"predictive_ratio": 1.0}, "predictive_ratio"),
    ({"dr1_ratio": 0.9}, "dr2_ratio"),
    ({"speed_rule": "fast"}, "speed_rule"),
    ({"memory_steps": -1}, "memory_steps"),
    ({"shared_weight": 1.5}, "shared_weight"),
    ({"do3": -5.0}, "do3"),
])
def test_bad_params_rejected(kw, field):
    with pytest.raises(ConfigError) as exc:
        ACMOMMTParams(**kw)
    assert exc.value.field == field


def test_local_has_no_cooperation_weight():
    with pytest.raises(ConfigError) as exc:
        make_controller("local", {"shared_weight": 0.5})
    assert exc.value.field == "controller.shared_weight"
