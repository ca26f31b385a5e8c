"""Decentralized and centralized MPC: selection, ignore rule, model bank, roles, deadlines."""

import numpy as np
import pytest

from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.errors import ConfigError
from cmommt.sim.simulator import simulate
from cmommt.sim.views import build_views


def _scene(robots, targets):
    return np.array([[x, y, 0.0, 0.0] for x, y in robots]), np.array([[x, y, 20.0, 0.0] for x, y in targets])


def _controller(name="mpc-seed", scenario=None, **params):
    ctrl = make_controller(name, params)
    sc = scenario or Scenario(n_robots=3, n_targets=5)
    ctrl.reset(sc, [np.random.default_rng(i) for i in range(sc.n_robots)])
    return ctrl, sc


def test_ignore_rule_and_closest_selection():
    # Robot 0 at the origin, teammate at (2000, 0).  Target A (1500, 0) is in robot 0's R1
    # but closer to the teammate: ignored.  Target B (-1000, 0): kept.
    sc = Scenario(n_robots=2, n_targets=2)
    robots, targets = _scene([(0, 0), (2000, 0)], [(1500, 0), (-1000, 0)])
    ctrl, _ = _controller(scenario=sc)
    v0 = build_views(sc, robots, targets)[0]
    mates, tsel = ctrl.robots[v0.robot].select(v0)
    assert list(v0.target_ids[tsel]) == [1]
    assert list(mates) == [0]
    ctrl_no_ignore, _ = _controller(scenario=sc, ignore_rule=False)
    assert sorted(v0.target_ids[ctrl_no_ignore.robots[v0.robot].select(v0)[1]]) == [0, 1]


def test_subsystem_is_capped_at_the_closest():
    sc = Scenario(n_robots=4, n_targets=6, knowledge="sensing")
    robots, targets = _scene([(0, 0), (4500, 0), (3000, 0), (0, 4000)],
                             [(100, 0), (0, 300), (-500, 0), (0, -900), (0, 2000), (-2500, 0)])
    ctrl, _ = _controller(scenario=sc, n_robots_max=2, n_targets_max=3, ignore_rule=False)
    v0 = build_views(sc, robots, targets)[0]
    mates, tsel = ctrl.robots[v0.robot].select(v0)
    assert list(v0.teammate_ids[mates]) == [2]          # closest teammate only
    assert list(v0.target_ids[tsel]) == [0, 1, 2]       # three closest targets


def test_roles_follow_random_and_mpc():
    # seed-4.2: robot 2 at (9000, 0) knows no target (all are far from it); teammate 1 at
    # (5000, 0) observes two targets and is within R3 = 5000 of robot 2: robot 2 follows.
    sc = Scenario(n_robots=3, n_targets=3)
    robots, targets = _scene([(0, 0), (5000, 0), (9500, 0)], [(0, 500), (5200, 0), (4800, 300)])
    views = build_views(sc, robots, targets)
    ctrl, _ = _controller(scenario=sc)
    assert views[2].n_targets == 0 and list(views[2].teammate_observed_counts) == [2]
    assert ctrl.robots[views[2].robot].command(views[2]).role == "follow"
    assert ctrl.robots[views[0].robot].command(views[0]).role == "mpc"
    # Nobody to follow (teammate observes only one target): random search.
    robots2, targets2 = _scene([(0, 0), (5000, 0), (9500, 0)], [(0, 500), (5200, 0)])
    v2 = build_views(Scenario(n_robots=3, n_targets=2), robots2, targets2)[2]
    assert ctrl.robots[v2.robot].command(v2).role == "random"


def test_model_bank_builds_once_per_size():
    ctrl = make_controller("mpc-seed")
    res = simulate(Scenario(n_robots=2, n_targets=4, steps=15, seed=3), ctrl)
    calls = int(np.isfinite(res.solve_times).sum())
    assert calls >= 15
    assert ctrl.planner.bank.build_count <= 2 * 4   # at most one model per (n_R, n_T)
    assert ctrl.planner.bank.build_count < calls    # reused, not rebuilt per call


def test_first_input_drives_robot_towards_unobserved_target():
    sc = Scenario(n_robots=1, n_targets=1, knowledge="sensing")
    robots, targets = _scene([(0, 0)], [(2900, 0)])   # sensed but not observed
    ctrl, _ = _controller(scenario=sc)
    cmd = ctrl.robots[0].command(build_views(sc, robots, targets)[0])
    assert cmd.role == "mpc" and cmd.status == "optimal"
    assert cmd.accel[0] > 0            # moves towards the target
    assert np.isfinite(cmd.solve_time)


def test_tiny_time_budget_falls_back_and_records_it():
    ctrl = make_controller("mpc-seed", {"time_limit": 1e-6})
    res = simulate(Scenario(n_robots=2, n_targets=6, steps=8, seed=1), ctrl)
    st = res.solver_status[res.roles != ""]
    assert set(np.unique(st)) <= {"optimal", "time_limit", "", "infeasible", "error"}
    assert res.deadline_missed.any()
    stats = res.solver_stats()
    assert stats["deadline_missed"] >= 1
    # Whatever happened, the robots stayed within their limits.
    assert np.abs(res.accelerations).max() <= 100.0 + 1e-9


def test_mpc_run_is_deterministic():
    # A generous time limit: a wall-clock limit that binds (on a loaded machine; more often
    # since the centring cost made calls slower) returns whatever incumbent it reached.
    sc = Scenario(n_robots=2, n_targets=4, steps=12, seed=9)
    a = simulate(sc, make_controller("mpc", {"time_limit": 60.0}))
    b = simulate(sc, make_controller("mpc", {"time_limit": 60.0}))
    np.testing.assert_array_equal(a.robots, b.robots)
    assert (a.roles == b.roles).all()


def test_polygon_speeds_stay_in_norm_and_margin_is_applied():
    ctrl, sc = _controller("mpc")
    mp = ctrl.params.model_params(sc)
    assert mp.velocity_constraint == "polygon"
    assert mp.r1_model == pytest.approx(2600 * np.cos(np.pi / 8))
    seed_ctrl, _ = _controller("mpc-seed")
    assert seed_ctrl.params.model_params(sc).velocity_constraint == "box"
    assert seed_ctrl.params.model_params(sc).r1_model == 2600


def test_central_mpc_runs_with_global_state():
    res = simulate(Scenario(n_robots=2, n_targets=2, steps=6, seed=2),
                   make_controller("mpc-central", {"horizon": 3}))
    assert (res.roles[:, 0] != "").all()
    assert np.isfinite(res.solve_times[:, 0]).all() and np.isnan(res.solve_times[:, 1]).all()


@pytest.mark.parametrize("field, value", [("n_robots_max", 0), ("n_targets_max", 0), ("horizon", 0),
                                          ("time_limit", 0.0), ("time_limit", -1.0),
                                          ("model.velocity_constraint", "disc")])
def test_bad_parameters(field, value):
    with pytest.raises(ConfigError) as err:
        make_controller("mpc", {field: value})
    assert err.value.field == f"controller.{field}"


# --------------------------------------------------------------------------- options of issue 4
def _view_at(sc, robots, targets, step, robot=0):
    return build_views(sc, np.asarray(robots, float), np.asarray(targets, float), step=step)[robot]


def test_memory_keeps_a_lost_target_for_k_steps_then_drops_it():
    sc = Scenario(n_robots=1, n_targets=1)
    ctrl, _ = _controller(scenario=sc, memory_steps=3)
    me = [[0.0, 0.0, 0.0, 0.0]]
    sub = ctrl.robots[0].subsystem(_view_at(sc, me, [[1000.0, 0.0, 20.0, 0.0]], step=0))
    assert list(sub.target_ids) == [0] and not sub.remembered.any()
    far = [[9000.0, 0.0, 20.0, 0.0]]          # escaped: not known under seed-4.2
    for step in (1, 2, 3):
        sub = ctrl.robots[0].subsystem(_view_at(sc, me, far, step=step))
        assert list(sub.target_ids) == [0] and sub.remembered.all()
        # dead-reckoned from the last sighting, not the true position
        np.testing.assert_allclose(sub.targets[0], [1000.0 + 20.0 * step, 0.0, 20.0, 0.0])
    assert ctrl.robots[0].subsystem(_view_at(sc, me, far, step=4)).n_targets == 0   # too old
    assert ctrl.robots[0].subsystem(_view_at(sc, me, far, step=5)).n_targets == 0   # and forgotten


def test_memory_is_refreshed_on_reacquisition_and_never_duplicates():
    sc = Scenario(n_robots=1, n_targets=1)
    ctrl, _ = _controller(scenario=sc, memory_steps=2)
    me = [[0.0, 0.0, 0.0, 0.0]]
    ctrl.robots[0].subsystem(_view_at(sc, me, [[1000.0, 0.0, 0.0, 0.0]], step=0))
    ctrl.robots[0].subsystem(_view_at(sc, me, [[9000.0, 0.0, 0.0, 0.0]], step=1))
    sub = ctrl.robots[0].subsystem(_view_at(sc, me, [[500.0, 0.0, 0.0, 0.0]], step=2))   # back in R1
    assert list(sub.target_ids) == [0] and not sub.remembered.any()
    for step in (3, 4):   # the age counts from the new sighting
        assert ctrl.robots[0].subsystem(_view_at(sc, me, [[9000.0, 0.0, 0.0, 0.0]], step=step)).remembered.all()


def test_memory_leaves_shared_targets_to_the_teammate():
    # Step 0: both robots observe target 0; robot 0 alone observes target 1.  Step 1: both
    # targets are out of robot 0's knowledge.  Only target 1 is robot 0's to remember.
    sc = Scenario(n_robots=2, n_targets=2)
    ctrl, _ = _controller(scenario=sc, memory_steps=5, ignore_rule=False)
    robots = [[0.0, 0.0, 0.0, 0.0], [1500.0, 0.0, 0.0, 0.0]]
    ctrl.robots[0].subsystem(_view_at(sc, robots, [[800.0, 0.0, 0, 0], [-1500.0, 0.0, 0, 0]], step=0))
    sub = ctrl.robots[0].subsystem(_view_at(sc, robots, [[20000.0, 0, 0, 0], [-19000.0, 0, 0, 0]], step=1))
    assert list(sub.target_ids) == [1] and sub.remembered.all()
    # A prediction that falls within R1 of a teammate is left to it, too.
    ctrl2, _ = _controller(scenario=sc, memory_steps=5, ignore_rule=False)
    ctrl2.robots[0].subsystem(_view_at(sc, robots, [[-1000.0, 0, 0, 0], [-1000.0, 0, 0, 0]], step=0))
    mate_near = [[0.0, 0.0, 0.0, 0.0], [-1500.0, 0.0, 0.0, 0.0]]
    assert ctrl2.robots[0].subsystem(_view_at(sc, mate_near, [[20000.0, 0, 0, 0], [-19000.0, 0, 0, 0]],
                                    step=1)).n_targets == 0


def test_remembered_targets_fill_only_free_slots_and_get_planned():
    sc = Scenario(n_robots=1, n_targets=3)
    ctrl, _ = _controller(scenario=sc, memory_steps=5, n_targets_max=2)
    me = [[0.0, 0.0, 0.0, 0.0]]
    ctrl.robots[0].subsystem(_view_at(sc, me, [[500, 0, 0, 0], [0, 800, 0, 0], [-900, 0, 0, 0]], step=0))
    view = _view_at(sc, me, [[500, 0, 0, 0], [0, 9000, 0, 0], [-9000, 0, 0, 0]], step=1)
    sub = ctrl.robots[view.robot].subsystem(view)
    assert list(sub.target_ids) == [0, 1] and list(sub.remembered) == [False, True]
    # With nothing known, a remembered target is still planned for: the robot chases it.
    ctrl3, _ = _controller(scenario=Scenario(n_robots=1, n_targets=1), memory_steps=5)
    sc1 = Scenario(n_robots=1, n_targets=1)
    ctrl3.robots[0].subsystem(_view_at(sc1, me, [[2500.0, 0.0, 50.0, 0.0]], step=0))
    cmd = ctrl3.robots[0].command(_view_at(sc1, me, [[9000.0, 0.0, 50.0, 0.0]], step=1))
    assert cmd.role == "mpc" and cmd.accel[0] > 0


def test_seed_letter_has_no_memory_and_no_slack():
    ctrl, sc = _controller("mpc-seed")
    assert ctrl.params.memory_steps == 0 and ctrl.params.observation_slack == 0.0
    from cmommt.controllers.mpc import MPC_DEFAULTS
    assert MPC_DEFAULTS == {"model.velocity_constraint": "polygon", "observation_margin": True,
                            "memory_steps": 20, "formulation.fixed_targets": True,
                            "formulation.reach_bounds": True,
                            "formulation.continuous_s": True,
                            "formulation.drop_nonbinding_rows": True, "model.q_center": 1e-4,
                            "model.center_weighting": "terminal", "n_targets_max": 5,
                            "solver_tuning": True}
    me = [[0.0, 0.0, 0.0, 0.0]]
    s1 = Scenario(n_robots=1, n_targets=1)
    c1, _ = _controller(scenario=s1)
    c1.robots[0].subsystem(_view_at(s1, me, [[1000.0, 0, 0, 0]], step=0))
    assert c1.robots[0].subsystem(_view_at(s1, me, [[9000.0, 0, 0, 0]], step=1)).n_targets == 0


def test_observation_slack_shrinks_the_model_range():
    ctrl, sc = _controller("mpc-seed", observation_slack=500.0)
    assert ctrl.params.model_params(sc).r1_model == pytest.approx(2100.0)
    ctrl, sc = _controller("mpc-seed", observation_margin=True, observation_slack=500.0)
    assert ctrl.params.model_params(sc).r1_model == pytest.approx(2600 * np.cos(np.pi / 8) - 500)
    with pytest.raises(ConfigError) as err:
        _controller("mpc-seed", observation_slack=3000.0)
    assert err.value.field == "observation_slack"


@pytest.mark.parametrize("field, value", [("memory_steps", -1), ("observation_slack", -1.0)])
def test_bad_new_parameters(field, value):
    with pytest.raises(ConfigError) as err:
        make_controller("mpc", {field: value})
    assert err.value.field == f"controller.{field}"


# --------------------------------------------------------------------------- centring cost
def test_q_center_reaches_the_model_and_is_off_in_the_seed_letter():
    ctrl, sc = _controller("mpc-seed")
    assert ctrl.params.model.q_center == 0.0
    assert not ctrl.params.model_params(sc).centring
    ctrl, sc = _controller("mpc", q_center=1e-4, center_weighting="terminal")
    mp = ctrl.params.model_params(sc)
    assert mp.q_center == 1e-4 and mp.center_weighting == "terminal"


@pytest.mark.parametrize("field, value", [("q_center", -1e-4), ("q_center", float("inf")),
                                          ("center_weighting", "last")])
def test_bad_centring_parameters(field, value):
    for given in ({field: value}, {f"model.{field}": value}, {"model": {field: value}}):
        with pytest.raises(ConfigError) as err:
            make_controller("mpc", given)
        assert err.value.field == f"controller.model.{field}"


def test_model_options_compose_and_old_flat_names_still_work():
    nested = make_controller("mpc", {"model": {"q_center": 3e-4, "n_d": 16}}).params
    dotted = make_controller("mpc", {"model.q_center": 3e-4, "model.n_d": 16}).params
    flat = make_controller("mpc", {"q_center": 3e-4, "n_d": 16}).params
    assert nested == dotted == flat and flat.model.q_center == 3e-4
    # Options not given keep the controller's defaults (mpc's, not the seed's).
    assert flat.model.center_weighting == "terminal" and flat.formulation.reach_bounds
    off = make_controller("mpc", {"exact_speedups": False}).params.formulation
    assert not (off.fixed_targets or off.reach_bounds or off.continuous_s
                or off.drop_nonbinding_rows)
    # The formulation flags were model fields when the stored studies ran: the old
    # dotted names, flat or inside the model table, still name them.
    for given in ({"model.call_big_m": True}, {"model": {"call_big_m": True}},
                  {"formulation.call_big_m": True}, {"formulation": {"call_big_m": True}}):
        assert make_controller("mpc", given).params.formulation.call_big_m, given


@pytest.mark.parametrize("given, field", [({"model.dt": 2.0}, "controller.model.dt"),
                                          ({"model.v_max": 10.0}, "controller.model.v_max"),
                                          ({"model.observation_range_model": 2000.0},
                                           "controller.model.observation_range_model"),
                                          ({"model.qq": 1.0}, "controller.model.qq"),
                                          ({"model": 3}, "controller.model")])
def test_model_fields_the_scenario_sets_are_refused(given, field):
    with pytest.raises(ConfigError) as err:
        make_controller("mpc", given)
    assert err.value.field == field


def test_mpc_with_centring_runs():
    res = simulate(Scenario(n_robots=2, n_targets=3, steps=5, seed=3),
                   make_controller("mpc", {"q_center": 1e-4, "horizon": 3}))
    assert (res.roles != "").all() and np.isfinite(res.a_metric)


def test_warm_start_hands_the_shifted_team_plan_to_the_planner():
    from cmommt.controllers.mpc import _FallbackMemory

    mem = _FallbackMemory()
    plan = np.arange(2 * 3 * 2, dtype=float).reshape(2, 3, 2)
    mem.store(4, 10, plan[0], np.array([4, 7]), plan)
    assert mem.previous_inputs(4, 12, np.array([4, 7])) is None    # not the step before
    prev = mem.previous_inputs(4, 11, np.array([4, 9, 7]))
    np.testing.assert_array_equal(prev[0], plan[0])
    np.testing.assert_array_equal(prev[2], plan[1])
    assert np.isnan(prev[1]).all()                                  # robot 9 was not planned
    np.testing.assert_array_equal(mem.shifted(4, 11), plan[0][1])   # the fallback is unchanged

    calls = []
    ctrl = make_controller("mpc", {"warm_start": True, "solver_tuning": True, "horizon": 3,
                                   "time_limit": 60.0})
    sc = Scenario(n_robots=2, n_targets=4, steps=6, seed=4)
    real_planner = ctrl.make_planner

    def spied_planner(scenario):
        planner = real_planner(scenario)
        plan_fn = planner.plan

        def spy(*args, **kwargs):
            out = plan_fn(*args, **kwargs)
            calls.append((kwargs.get("previous_inputs") is not None, out.start_used))
            return out

        planner.plan = spy
        return planner

    ctrl.make_planner = spied_planner  # simulate's reset builds the team's planner
    res = simulate(sc, ctrl)
    assert calls and all(used for _, used in calls)        # every solve got a start
    assert sum(prev for prev, _ in calls) >= len(calls) // 2   # mostly the shifted plan
    assert (res.roles != "").all()


@pytest.mark.parametrize("name", ["mpc-seed", "mpc", "mpc-central"])
def test_warm_start_is_off_and_only_mpc_tunes_the_solver(name):
    ctrl = make_controller(name)
    assert not ctrl.params.warm_start
    assert ctrl.params.solver_tuning == (name == "mpc")
    sc = Scenario(n_robots=2, n_targets=2)
    ctrl.reset(sc, [np.random.default_rng(i) for i in range(2)])
    assert ctrl.planner.options.tuned == (name == "mpc")
