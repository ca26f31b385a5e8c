"""mpc-coop: messages and their range, division of labour, tie rule, schemes, reuse,
determinism, fallbacks and bad input."""

import numpy as np
import pytest

from cmommt.cli.main import main as cli_main
from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.controllers.mpc_coop import PlanMessage, best_group
from cmommt.errors import ConfigError
from cmommt.planning import PlanOutcome
from cmommt.sim.interface import Observation
from cmommt.sim.simulator import simulate
from cmommt.sim.views import build_views
from cmommt.solvers import Status


def _scene(robots, targets, v_target=(20.0, 0.0)):
    r = np.array([[x, y, 0.0, 0.0] for x, y in robots], dtype=float)
    t = np.array([[x, y, *v_target] for x, y in targets], dtype=float)
    return r, t


def _coop(scenario, **params):
    ctrl = make_controller("mpc-coop", params)
    ctrl.reset(scenario, [np.random.default_rng(i) for i in range(scenario.n_robots)])
    return ctrl


def _step(ctrl, sc, robots, targets, step):
    return ctrl.compute(Observation(step=step, views=build_views(sc, robots, targets, step)))


# --------------------------------------------------------------------------- messages
def test_message_content():
    sc = Scenario(n_robots=2, n_targets=2)
    robots, targets = _scene([(0, 0), (4000, 0)], [(500, 0), (4400, 300)])
    ctrl = _coop(sc)
    _step(ctrl, sc, robots, targets, 0)
    N = ctrl.params.horizon
    for i in (0, 1):
        m = ctrl.robots[i].last_message
        assert isinstance(m, PlanMessage) and m.sender == i and m.step == 0
        assert m.positions.shape == (N + 1, 2)
        np.testing.assert_allclose(m.positions[0], robots[i, 0:2])
        # Each robot observes the target next to it and its plan keeps it all horizon.
        assert m.claim_ids.tolist() == [i] and m.claims.shape == (N + 1, 1)
        assert m.claims.all()
        # First-hand knowledge only: the target it observes, seen now.
        assert m.target_ids.tolist() == [i] and m.target_seen.tolist() == [0]
        np.testing.assert_allclose(m.target_states, targets[[i]])


def test_messages_only_within_range_at_sending():
    # Robots 0 and 1 are 3000 apart (within R3 = 5000); robot 2 is 12000 away.
    sc = Scenario(n_robots=3, n_targets=3)
    robots, targets = _scene([(0, 0), (3000, 0), (12000, 0)],
                             [(300, 0), (3300, 0), (12300, 0)])
    ctrl = _coop(sc)
    _step(ctrl, sc, robots, targets, 0)
    assert ctrl.team.heard == {0: (), 1: (), 2: ()}          # nothing sent before step 0
    _step(ctrl, sc, robots, targets, 1)
    assert ctrl.team.heard == {0: (1,), 1: (0,), 2: ()}      # robot 2 gets nothing
    # A robot outside R3 decides exactly as the same robot alone in the world does.
    sc1 = Scenario(n_robots=1, n_targets=1)
    alone = _coop(sc1)
    for t in (0, 1, 2):
        cmd_alone = alone.compute(Observation(t, build_views(sc1, robots[[2]], targets[[2]], t)))
    cmd = _step(ctrl, sc, robots, targets, 2)
    np.testing.assert_array_equal(cmd.accelerations[2], cmd_alone.accelerations[0])
    # A shorter message range cuts the link between 0 and 1 as well.
    short = _coop(sc, message_range=2000.0)
    for t in (0, 1):
        _step(short, sc, robots, targets, t)
    assert short.team.heard == {0: (), 1: (), 2: ()}


def test_claims_are_shifted_to_the_receiver_step():
    claims = np.array([[1, 0], [1, 0], [1, 1], [0, 1]], dtype=bool)  # N = 3, two targets
    m = PlanMessage(0, 10, np.zeros((4, 2)), np.array([7, 9]), claims,
                    np.zeros(0, int), np.zeros((0, 4)), np.zeros(0, int))
    got = m.claims_at(np.array([9, 7, 5]), 11, 3, persist=True)
    np.testing.assert_array_equal(got[:, 0], [0, 1, 1, 1])   # 9: sender steps 1, 2, 3, 3
    np.testing.assert_array_equal(got[:, 1], [1, 1, 0, 0])   # 7
    assert not got[:, 2].any()                               # 5 is claimed by nobody
    got = m.claims_at(np.array([9]), 11, 3, persist=False)
    np.testing.assert_array_equal(got[:, 0], [0, 1, 1, 0])   # beyond the sender's plan: free


# --------------------------------------------------------------------------- division of labour
def test_target_covered_by_a_teammate_is_not_rewarded():
    # Robot 1 at the origin observes target A (-2000, 0) and target B (2400, 0); robot 0
    # sits on A and its plan observes A at every step.  Without robot 0's message robot 1
    # plans for both; with it, A brings no reward and robot 1 heads for B.
    sc = Scenario(n_robots=2, n_targets=2, communication_range=5000.0)
    robots, targets = _scene([(-2000, 0), (0, 0)], [(-2000, 0), (2400, 0)], (0.0, 0.0))
    ctrl = _coop(sc)
    view = build_views(sc, robots, targets, 1)[1]
    N = ctrl.params.horizon
    msg0 = PlanMessage(0, 0, np.tile(robots[0, 0:2], (N + 1, 1)), np.array([0]),
                       np.ones((N + 1, 1), dtype=bool), np.array([0]), targets[[0]],
                       np.array([0]))
    assert sorted(ctrl.robots[view.robot].model_data(view, [], None).ids.tolist()) == [0, 1]
    assert ctrl.robots[view.robot].model_data(view, [msg0], None).ids.tolist() == [1]
    cmd, msg1 = ctrl.robots[view.robot].decide(view, [msg0], None)
    assert cmd.role == "mpc" and cmd.accel[0] > 0                  # towards B
    assert msg1.claim_ids.tolist() == [1]                           # claims B only
    # Covered at steps 0-2 only (robot 0's plan lets A go): A stays in the model with
    # weight 0 at those steps and 1 after.
    part = np.zeros((N + 1, 1), dtype=bool)
    part[:3] = True
    msg0b = PlanMessage(0, 1, msg0.positions, np.array([0]), part, np.array([0]),
                        targets[[0]], np.array([1]))
    data = ctrl.robots[view.robot].model_data(view, [msg0b], None)
    j = data.ids.tolist().index(0)
    np.testing.assert_array_equal(data.weights.count[:, j], [0, 0, 0, 1, 1, 1])


def test_reported_targets_guide_the_search_not_the_plan():
    # Robot 1 holds target 0; robot 0 knows target 1 only from robot 1's report (its
    # memory).  The report is a candidate of robot 0 but does not enter its MILP.
    sc = Scenario(n_robots=2, n_targets=2)
    robots, targets = _scene([(0, 0), (4000, 0)], [(300, 0), (4000, 300)], (0.0, 0.0))
    N = 5
    report = PlanMessage(1, 0, np.tile([4000.0, 0.0], (N + 1, 1)), np.zeros(0, int),
                         np.zeros((N + 1, 0), bool), np.array([1]),
                         np.array([[6500.0, 0.0, 0.0, 0.0]]), np.array([0]))
    view = build_views(sc, robots, targets, 1)[0]
    assert view.target_ids.tolist() == [0]
    data = _coop(sc).robots[view.robot].model_data(view, [report], None)
    assert data.ids.tolist() == [0]
    assert sorted(data.candidates.ids.tolist()) == [0, 1] and data.candidates.reported[1]


def test_zero_weight_target_is_as_if_absent():
    from cmommt.mld.cmommt_model import TargetWeights
    sc = Scenario(n_robots=1, n_targets=2)
    ctrl = _coop(sc)
    mp, N = ctrl.robots[0].model_params, ctrl.params.horizon
    robot = np.array([[0.0, 0.0, 30.0, 0.0]])
    both = np.array([[-1500.0, 200.0, -40.0, 0.0], [2200.0, -300.0, 60.0, 20.0]])
    w = np.ones((N + 1, 2))
    w[:, 0] = 0.0
    ctrl.reset(sc, [np.random.default_rng(0)])
    pl = ctrl.planner
    masked = pl.plan(robot, both, N, mp, weights=TargetWeights.uniform(w))
    single = pl.plan(robot, both[[1]], N, mp)
    assert masked.status is Status.OPTIMAL and single.status is Status.OPTIMAL
    assert masked.result.objective == pytest.approx(single.result.objective, abs=1e-6)


def test_tie_rule_lower_priority_yields():
    sc = Scenario(n_robots=2, n_targets=1)
    robots, targets = _scene([(0, 0), (800, 0)], [(400, 0)])
    ctrl = _coop(sc, tie_rule="priority")
    _step(ctrl, sc, robots, targets, 0)          # both claim the one target
    assert all(ctrl.robots[i].last_message.claims.any() for i in (0, 1))
    _step(ctrl, sc, robots, targets, 1)
    assert ctrl.robots[0].last_message.claims.any()       # robot 0 keeps it
    assert not ctrl.robots[1].last_message.claims.any()   # robot 1 yields
    none = _coop(sc, tie_rule="none")
    _step(none, sc, robots, targets, 0)
    _step(none, sc, robots, targets, 1)
    assert not any(none.robots[i].last_message.claims.any() for i in (0, 1))  # both drop it


def test_nearest_rule_hands_a_target_to_the_robot_nearer_to_it():
    # Both robots observe the target; robot 1 (lower priority) is nearer to it.  Under
    # "nearest" robot 0 yields and robot 1 keeps it; under "priority" it is the reverse.
    sc = Scenario(n_robots=2, n_targets=1)
    robots, targets = _scene([(0, 0), (1500, 0)], [(1300, 0)], (0.0, 0.0))
    for rule, keeper in (("nearest", 1), ("priority", 0)):
        ctrl = _coop(sc, tie_rule=rule)
        _step(ctrl, sc, robots, targets, 0)
        _step(ctrl, sc, robots, targets, 1)
        held = [bool(ctrl.robots[i].last_message.claims.any()) for i in (0, 1)]
        assert held == [keeper == 0, keeper == 1], rule


def test_idle_robot_shadows_the_target_its_holder_is_losing():
    # Robot 1 holds both targets (it is nearest); robot 0's model is empty.  Target 1 is
    # at the end of robot 1's plan far from it: robot 0 heads for it, not for robot 1.
    sc = Scenario(n_robots=2, n_targets=2)
    ctrl = _coop(sc)
    N = ctrl.params.horizon
    robots, targets = _scene([(0, 0), (3000, 0)], [(3000, 200), (3000, -2400)], (0.0, 0.0))
    pos1 = np.tile([3000.0, 0.0], (N + 1, 1))
    msg1 = PlanMessage(1, 0, pos1, np.array([0, 1]), np.ones((N + 1, 2), dtype=bool),
                       np.array([0, 1]), targets, np.array([0, 0]))
    view = build_views(sc, robots, targets, 1)[0]
    own = PlanMessage(0, 0, np.tile([0.0, 0.0], (N + 1, 1)), np.zeros(0, int),
                      np.zeros((N + 1, 0), bool), np.zeros(0, int), np.zeros((0, 4)),
                      np.zeros(0, int))
    cmd, _ = ctrl.robots[view.robot].decide(view, [msg1], own)
    assert cmd.role == "seek" and cmd.accel[1] < 0          # towards target 1 (y < 0)
    off = _coop(sc, seek_held=False)
    cmd_off, _ = off.robots[view.robot].decide(view, [msg1], own)
    assert cmd_off.role != "seek"


def test_sequential_scheme_uses_this_steps_plan_of_higher_priority():
    sc = Scenario(n_robots=2, n_targets=1)
    robots, targets = _scene([(0, 0), (800, 0)], [(400, 0)])
    seq = _coop(sc, update="sequential", tie_rule="priority")
    _step(seq, sc, robots, targets, 0)
    # Robot 1 already sees robot 0's fresh claim at step 0 and leaves the target to it.
    assert seq.team.heard == {0: (), 1: (0,)}
    assert seq.robots[0].last_message.claims.any() and not seq.robots[1].last_message.claims.any()


# --------------------------------------------------------------------------- runs
def test_determinism_and_roles():
    sc = Scenario(n_robots=2, n_targets=6, steps=30, seed=5)
    a = simulate(sc, make_controller("mpc-coop"))
    b = simulate(sc, make_controller("mpc-coop"))
    np.testing.assert_array_equal(a.robots, b.robots)
    np.testing.assert_array_equal(a.targets, b.targets)
    assert a.a_metric == b.a_metric
    assert set(a.role_counts()) <= {"mpc", "reuse", "seek", "follow", "random", "fallback"}
    assert a.solver_stats()["time_limit_hits"] == 0


def test_reuse_applies_the_stored_plan():
    # One robot, one target moving straight: the prediction (rho = 1) is exact, so after
    # a solve the plan is reused for reuse_steps steps, then solved again.
    sc = Scenario(n_robots=1, n_targets=1, steps=8, seed=1, turn_probability=0.0)
    res = simulate(sc, make_controller("mpc-coop", {"reuse_steps": 2, "model.rho": 1.0}))
    assert list(res.roles[:6, 0]) == ["mpc", "reuse", "reuse", "mpc", "reuse", "reuse"]
    assert np.isnan(res.solve_times[1, 0]) and np.isfinite(res.solve_times[3, 0])


def test_fallback_uses_the_previous_plan_then_brakes():
    sc = Scenario(n_robots=1, n_targets=1)
    robots, targets = _scene([(0, 0)], [(2000, 0)])
    robots[0, 2] = 100.0
    ctrl = _coop(sc, reuse_steps=0)
    view = build_views(sc, robots, targets, 0)[0]
    ok = ctrl.robots[view.robot].decide(view, [], None)[0]
    assert ok.role == "mpc"
    planned = ctrl.robots[0].memory.shifted(0, 1)
    failed = PlanOutcome(Status.ERROR, None, 0.0, message="injected")
    ctrl.planner.plan = lambda *a, **k: failed
    view1 = build_views(sc, robots, targets, 1)[0]
    cmd = ctrl.robots[view1.robot].decide(view1, [], None)[0]
    assert cmd.role == "fallback"
    np.testing.assert_array_equal(cmd.accel, planned)
    fresh = _coop(sc, reuse_steps=0)
    fresh.planner.plan = lambda *a, **k: failed
    cmd = fresh.robots[view.robot].decide(view, [], None)[0]
    assert cmd.role == "fallback"
    np.testing.assert_allclose(cmd.accel, [-100.0, 0.0])       # brake


def test_search_seeks_a_lost_target_before_random_movement():
    sc = Scenario(n_robots=1, n_targets=1)
    ctrl = _coop(sc)
    robots, targets = _scene([(0, 0)], [(2500, 0)], (150.0, 0.0))
    ctrl.robots[0].decide(build_views(sc, robots, targets, 0)[0], [], None)
    far = targets.copy()
    far[0, 0] = 9000.0                               # out of view: remembered only
    late = build_views(sc, robots, far, 30)[0]       # beyond memory_steps, within search
    assert late.n_targets == 0
    cmd = ctrl.robots[late.robot].decide(late, [], None)[0]
    assert cmd.role == "seek" and cmd.accel[0] > 0
    gone = build_views(sc, robots, far, 500)[0]      # forgotten: random search
    assert ctrl.robots[gone.robot].decide(gone, [], None)[0].role == "random"


# --------------------------------------------------------------------------- groups
def _pair_disc_values(states, eligible, robot, steps, radius, v_max):
    """Brute force: the value of every pair disc of :func:`best_group`, one by one."""
    idx = [int(i) for i in np.flatnonzero(eligible)]
    out = {}
    for a in idx:
        for b in idx:
            if b < a:
                continue
            c0 = (states[a, 0:2] + states[b, 0:2]) / 2
            vc = (states[a, 2:4] + states[b, 2:4]) / 2
            closing = max(v_max - float(np.hypot(*vc)), v_max / 4)
            k0 = int(np.ceil(max(float(np.hypot(*(c0 - robot))) - radius, 0.0) / closing - 1e-9))
            count = 0
            for k in range(k0, steps + 1):
                for m in idx:
                    p = states[m, 0:2] + states[m, 2:4] * k
                    count += float(np.hypot(*(p - (c0 + vc * k)))) <= radius
            out[(a, b)] = count
    return out


def test_best_group_against_brute_force():
    rng = np.random.default_rng(3)
    for _ in range(20):
        n = int(rng.integers(1, 7))
        states = np.column_stack([rng.uniform(-4000, 4000, (n, 2)),
                                  rng.uniform(-150, 150, (n, 2))])
        eligible = rng.random(n) < 0.8
        robot = rng.uniform(-3000, 3000, 2)
        members, value = best_group(states, eligible, robot, 20, 2400.0, 1.0, 200.0)
        assert not (members & ~eligible).any()
        brute = _pair_disc_values(states, eligible, robot, 20, 2400.0, 200.0)
        if not brute:
            assert value == 0.0 and not members.any()
            continue
        # The refinement may only improve on the best pair disc.
        assert value >= max(brute.values()) and members.any()


def test_best_group_keeps_the_slow_pair_and_counts_the_way_there():
    # Two slow targets side by side and one fast one leaving them: the pair is the group.
    states = np.array([[0.0, 0.0, 20.0, 0.0], [1500.0, 0.0, 0.0, 20.0],
                       [-1000.0, 500.0, -150.0, 0.0]])
    members, _ = best_group(states, np.ones(3, bool), np.zeros(2), 30, 2400.0, 1.0, 200.0)
    assert members.tolist() == [True, True, False]
    # A pair 10 km away against one target next to the robot: over 30 steps the way there
    # (about 38 steps) leaves the pair worthless, over 80 steps it wins.
    far = np.array([[10000.0, 0.0, 0.0, 0.0], [10500.0, 0.0, 0.0, 0.0], [0.0, 300.0, 0.0, 0.0]])
    short, v_short = best_group(far, np.ones(3, bool), np.zeros(2), 30, 2400.0, 1.0, 200.0)
    long_, v_long = best_group(far, np.ones(3, bool), np.zeros(2), 80, 2400.0, 1.0, 200.0)
    assert short.tolist() == [False, False, True] and v_short == 31
    assert long_.tolist() == [True, True, False] and v_long == 2 * (80 - 38 + 1)


def test_group_selects_and_weighs_the_models_targets():
    # Robot at the origin sees four targets; two targets near it race apart, a resting pair
    # 1500 away stays.  With 2 targets per model the closest pair is chosen
    # without groups, the slow pair with them; outside the group a target weighs less.
    sc = Scenario(n_robots=1, n_targets=4)
    robots = np.array([[0.0, 0.0, 0.0, 0.0]])
    targets = np.array([[300.0, 0.0, 150.0, 0.0], [-300.0, 0.0, -150.0, 0.0],
                        [0.0, 1500.0, 0.0, 0.0], [0.0, 1800.0, 0.0, 0.0]])
    view = build_views(sc, robots, targets, 0)[0]
    plain = _coop(sc, n_targets_max=2, group_steps=0).robots[view.robot].model_data(view, [], None)
    assert sorted(plain.ids.tolist()) == [0, 1] and not plain.group.any()
    grouped = _coop(sc, n_targets_max=2, group_steps=60).robots[view.robot].model_data(view, [], None)
    assert sorted(grouped.ids.tolist()) == [2, 3]
    assert sorted(view.target_ids[grouped.group].tolist()) == [2, 3]
    light = _coop(sc, n_targets_max=4, group_steps=60, group_other_weight=0.25)
    data = light.robots[view.robot].model_data(view, [], None)
    w = dict(zip(data.ids.tolist(), data.weights.count[0].tolist()))
    assert w == {0: 0.25, 1: 0.25, 2: 1.0, 3: 1.0}
    _, msg = light.robots[view.robot].decide(view, [], None)
    assert sorted(msg.group_ids.tolist()) == [2, 3]


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("params, field", [
    ({"model.input_blocks": [6]}, "controller.model.input_blocks"),
    ({"model.input_blocks": [0, 5]}, "controller.model.input_blocks"),
    ({"model.input_blocks": []}, "controller.model.input_blocks"),
    ({"update": "jacobi"}, "controller.update"),
    ({"tie_rule": "coin"}, "controller.tie_rule"),
    ({"n_robots_max": 3}, "controller.n_robots_max"),
    ({"coverage_weight": 1.5}, "controller.coverage_weight"),
    ({"reuse_steps": 5}, "controller.reuse_steps"),
    ({"tie_rule": "nearest ", "update": "sequential"}, "controller.tie_rule"),
    ({"message_range": -1.0}, "controller.message_range"),
    ({"group_steps": -1}, "controller.group_steps"),
    ({"group_steps": 2.5}, "controller.group_steps"),
    ({"group_candidates": 0}, "controller.group_candidates"),
    ({"group_candidates": 2.5}, "controller.group_candidates"),
    ({"group_other_weight": 1.5}, "controller.group_other_weight"),
    ({"group_covered": None}, "controller.group_covered"),
])
def test_bad_parameters_name_the_field(params, field):
    with pytest.raises(ConfigError) as err:
        make_controller("mpc-coop", params)
    assert err.value.field == field


RETIRED_OFF = {"plan_shared": False, "goal_weight": 0.0, "sticky": False, "merge_radius": 0.0,
               "group_reports": False, "claim_radius": 0.0, "keep_reports": False,
               "group_goal_weight": 0.0, "group_yield": False, "group_keep": 0.0,
               "group_assign": False, "release_others": False, "group_discount": 1.0,
               "n_robots_max": 1, "warm_start": False}


@pytest.mark.parametrize("name", sorted(RETIRED_OFF))
def test_retired_options_are_unknown_keys(name):
    # The 13 options that lost their screens (and n_robots_max, now the structure: one
    # robot per MILP) are no parameters any more: a user who names one is told so.
    with pytest.raises(ConfigError, match="unknown key") as err:
        make_controller("mpc-coop", {name: RETIRED_OFF[name]})
    assert err.value.field == f"controller.{name}"


def test_stored_records_with_retired_options_rerun_at_their_off_value():
    from cmommt.controllers.base import stored_params
    from cmommt.controllers.mpc_coop import CoopMPC

    # A record of f6412a5 names every retired option at the value the controller now
    # always has (and model.target_weights = true): it reruns as today's defaults.
    old = {**make_controller("mpc-coop").params_dict(), **RETIRED_OFF}
    old["model"] = {**old["model"], "target_weights": True}
    again = make_controller("mpc-coop", stored_params(CoopMPC, old))
    assert again.params == make_controller("mpc-coop").params
    # A record from before the group choice (benchmarks/results/study_coop) ran without it.
    before_groups = {k: v for k, v in old.items() if not k.startswith("group_")}
    assert make_controller("mpc-coop", stored_params(CoopMPC, before_groups)).params.group_steps == 0
    # A record made with a screened variant cannot be rerun by this controller.
    with pytest.raises(ConfigError, match="reruns only with the cmommt that made it") as err:
        stored_params(CoopMPC, {**old, "group_keep": 0.6})
    assert err.value.field == "controller.group_keep"


def test_one_robot_per_milp_and_target_weights_are_structure():
    sc = Scenario(n_robots=2, n_targets=2)
    ctrl = _coop(sc, **{"model.n_s": 8})  # a model table given in part keeps them on
    assert ctrl.robots[0].model_params.target_weights
    assert "n_robots_max" not in ctrl.params_dict()
    # Turning them off is refused, not silently overridden (issue 30).
    with pytest.raises(ConfigError, match="must be true for mpc-coop") as err:
        make_controller("mpc-coop", {"model": {"target_weights": False}})
    assert err.value.field == "controller.model.target_weights"


def test_target_weights_off_is_one_line_and_exit_2(capsys):
    from cmommt.cli.main import main

    assert main(["run", "--controller", "mpc-coop", "--steps", "2",
                 "--param", "model.target_weights=false"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "controller.model.target_weights" in err[0]


def test_bad_solver_options_fail_at_reset():
    ctrl = make_controller("mpc-coop", {"solver_options": {"no_such_option": 1}})
    with pytest.raises(ConfigError) as err:
        ctrl.reset(Scenario(), [np.random.default_rng(0)] * 2)
    assert err.value.field == "controller.solver_options"
    with pytest.raises(ConfigError) as err:
        make_controller("mpc-coop", {"solver_options": 3})
    assert err.value.field == "controller.solver_options"


def test_solver_options_keep_the_optimum():
    # The default (fast) HiGHS options and HiGHS's own defaults give the same objective.
    from cmommt.mld.cmommt_model import TargetWeights

    sc = Scenario(n_robots=1, n_targets=4)
    fast, plain = _coop(sc), _coop(sc, solver_options={})
    assert fast.planner.options.tuned and not plain.planner.options.tuned
    assert not fast.planner.options.extra and not plain.planner.options.extra
    rng = np.random.default_rng(7)
    N = fast.params.horizon
    for _ in range(6):
        robot = np.column_stack([rng.uniform(-500, 500, (1, 2)), rng.uniform(-90, 90, (1, 2))])
        targets = np.column_stack([rng.uniform(-3000, 3000, (4, 2)),
                                   rng.uniform(-120, 120, (4, 2))])
        w = TargetWeights.uniform(rng.choice([0.0, 1.0], size=(N + 1, 4)))
        a = fast.planner.plan(robot, targets, N, fast.robots[0].model_params, weights=w)
        b = plain.planner.plan(robot, targets, N, plain.robots[0].model_params, weights=w)
        assert a.status is Status.OPTIMAL and b.status is Status.OPTIMAL
        assert a.result.objective == pytest.approx(b.result.objective, rel=2e-4, abs=1e-6)


def test_message_range_above_the_scenarios_r3():
    ctrl = make_controller("mpc-coop", {"message_range": 6000.0})
    with pytest.raises(ConfigError, match="communication_range") as err:
        ctrl.reset(Scenario(), [np.random.default_rng(0)] * 2)
    assert err.value.field == "controller.message_range"


@pytest.mark.parametrize("param, field", [
    ("update=jacobi", "controller.update"),
    ("model.input_blocks=[3,3]", "controller.model.input_blocks"),
    ("message_range=9000", "controller.message_range"),
])
def test_cli_bad_input_is_one_line_exit_2(param, field, capsys, tmp_path):
    out = tmp_path / "run.npz"
    code = cli_main(["run", "--controller", "mpc-coop", "--param", param, "--steps", "3",
                     "--no-progress", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and field in err[0]
    assert not out.exists()


#: The native settings mpc-coop's calls ran with before ``solver_tuning`` became
#: ``SolverOptions.tuned`` for it too (raw ``extra`` then): its stored runs need the same.
_ONE_ROBOT_HIGHS = {"mip_heuristic_effort": 0.0, "mip_heuristic_run_feasibility_jump": False,
                    "mip_allow_restart": False}


@pytest.mark.parametrize("params, tuned, extra, native", [
    ({}, True, {}, _ONE_ROBOT_HIGHS),
    ({"solver_tuning": False}, False, {}, {}),
    ({"solver_options": {"mip_heuristic_effort": 0.5}}, False, {"mip_heuristic_effort": 0.5},
     {"mip_heuristic_effort": 0.5}),
    ({"solver_tuning": False, "solver_options": {"presolve": "on"}}, False,
     {"presolve": "on"}, {"presolve": "on"}),
])
def test_solver_tuning_is_tuned_and_raw_options_replace_it(params, tuned, extra, native):
    ctrl = make_controller("mpc-coop", params)
    sc = Scenario(n_robots=2, n_targets=2)
    ctrl.reset(sc, [np.random.default_rng(0)] * 2)
    opts = ctrl.planner.options
    assert (opts.tuned, opts.tuning, dict(opts.extra)) == (tuned, "one-robot", extra)
    _, session = ctrl.planner.bank.session(1, 1, ctrl.params.horizon,
                                           ctrl.params.model_params(sc), ctrl.params.formulation)
    set_now = {k: v for k, v in session._param_current.items() if k in native}
    assert set_now == native


def test_reset_builds_one_planner(monkeypatch):
    """The team builds one planner per run, and every robot plans with it."""
    import cmommt.controllers.mpc as mpc_module
    import cmommt.controllers.mpc_coop as coop_module

    built = []
    real = mpc_module.Planner

    def counting(*args, **kwargs):
        built.append(real(*args, **kwargs))
        return built[-1]

    monkeypatch.setattr(mpc_module, "Planner", counting)
    monkeypatch.setattr(coop_module, "Planner", counting)
    ctrl = make_controller("mpc-coop")
    ctrl.reset(Scenario(n_robots=2, n_targets=2), [np.random.default_rng(0)] * 2)
    assert len(built) == 1 and ctrl.planner is built[0]
    assert all(r.planner is built[0] for r in ctrl.robots)
    assert ctrl.planner.strategy == ctrl.params.strategy(ctrl.robots[0].budget)



def test_warm_start_is_retired_and_off_in_the_strategy():
    # It never reached mpc-coop's plan call; wired, it cost 1.4x the CPU time at the same
    # A (docs/mpc_coop.md), so it went (issue 30).  Its strategy flag stays off.
    ctrl = make_controller("mpc-coop")
    assert "warm_start" not in ctrl.params_dict()
    assert ctrl.params.strategy(1.0).warm_start is False
    with pytest.raises(ConfigError, match="unknown key"):
        make_controller("mpc-coop", {"warm_start": True})


def test_group_candidates_at_or_above_the_targets_changes_no_run():
    # The limit bounds the group choice's work on large teams; with at least as many
    # candidates as targets it is no restriction, so the run is today's bit for bit.
    from cmommt.sim.simulator import simulate

    sc = Scenario(n_robots=3, n_targets=8, work_radius=12000.0, steps=15, seed=4)
    base = simulate(sc, make_controller("mpc-coop", {"time_limit": 30.0}))
    same = simulate(sc, make_controller("mpc-coop", {"time_limit": 30.0,
                                                     "group_candidates": 8}))
    assert np.array_equal(base.robots, same.robots)
    fewer = simulate(sc, make_controller("mpc-coop", {"time_limit": 30.0,
                                                      "group_candidates": 2}))
    assert not np.array_equal(base.robots, fewer.robots)
