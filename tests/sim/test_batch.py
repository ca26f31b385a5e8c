"""The batched simulator core against ``simulate``, scenario by scenario, to the bit."""

import numpy as np
import pytest

from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.controllers.learned import (LearnedController, Policy, batch_policy, encode_batch, encode_views,
                                        policy_from_file)
from cmommt.errors import UsageError
from cmommt.sim import targets as tm
from cmommt.sim.batch import (BatchRun, BatchSnapshot, BatchViews, ScenarioBatch,
                              simulate_batch)
from cmommt.sim.bounds import admissible_accelerations
from cmommt.sim.simulator import simulate
from cmommt.sim.views import Geometry, build_views
from cmommt.sim.world import initial_state, seed_streams


def _same_run(result, batch_result, b):
    np.testing.assert_array_equal(result.robots, batch_result.robots[b])
    np.testing.assert_array_equal(result.targets, batch_result.targets[b])
    np.testing.assert_array_equal(result.accelerations, batch_result.accelerations[b])
    np.testing.assert_array_equal(result.commanded_accelerations,
                                  batch_result.commanded_accelerations[b])
    np.testing.assert_array_equal(result.observed, batch_result.observed[b])
    assert result.a_metric == batch_result.a_metric[b]


# Radii from the rim-dominated (1000: the start square nearly fills the area) to large.
RADII = (1000.0, 2500.0, 5000.0, 20000.0, 50000.0)


@pytest.mark.parametrize("team, knowledge", [((2, 8), "seed-4.2"), ((3, 3), "seed-4.2"),
                                             ((5, 20), "seed-4.2"), ((1, 4), "seed-4.2"),
                                             ((3, 6), "sensing"), ((2, 5), "global")])
def test_learned_in_the_loop_equals_simulate_per_scenario(team, knowledge):
    scs = [Scenario(n_robots=team[0], n_targets=team[1], work_radius=r, steps=60, seed=s,
                    knowledge=knowledge) for s, r in enumerate(RADII)]
    out = simulate_batch(scs, batch_policy(policy_from_file(None)))
    for b, sc in enumerate(scs):
        _same_run(simulate(sc, make_controller("learned")), out, b)


def test_a_row_does_not_depend_on_the_rest_of_the_batch():
    # The same scenario alone, first or last in a batch of other radii, ranges and seeds.
    sc = Scenario(n_robots=2, n_targets=8, work_radius=3000.0, steps=40, seed=11)
    others = [sc.replace(seed=s, work_radius=r, observation_range=2000.0 + s)
              for s, r in zip(range(20, 26), (1500.0, 9000.0, 2000.0, 40000.0, 1200.0, 7000.0))]
    act = batch_policy(policy_from_file(None))
    alone = simulate_batch([sc], act)
    for batch, b in (([sc, *others], 0), ([*others, sc], len(others))):
        out = simulate_batch(batch, act)
        for name in ("robots", "targets", "accelerations", "observed"):
            np.testing.assert_array_equal(getattr(out, name)[b], getattr(alone, name)[0])


def test_a_target_exactly_at_r1_counts_as_observed_in_both():
    # R1 set to the exact float distance of a robot-target pair of the initial state,
    # so that pair is "within" R1 by equality at step 0 (R2 = R1: also within R2).
    base = Scenario(n_robots=2, n_targets=6, work_radius=4000.0, steps=30, seed=5)
    robots, tg = initial_state(base, seed_streams(base.seed, base.n_robots)[0])
    d = Geometry.of(robots, tg).rt
    scs = [base.replace(observation_range=float(d[0, 2]), sensing_range=float(d[0, 2])),
           base.replace(observation_range=float(d[1, 4]), sensing_range=float(d[1, 4]) + 1.0)]
    out = simulate_batch(scs, batch_policy(policy_from_file(None)))
    assert out.observed[0, 0, 2] and out.observed[1, 0, 4]
    for b, sc in enumerate(scs):
        _same_run(simulate(sc, make_controller("learned")), out, b)


def _edge_state():
    """Robots and targets at exact range boundaries and with tied distances."""
    robots = np.array([[0.0, 0.0, 10.0, 0.0], [5000.0, 0.0, 0.0, -3.0],
                       [0.0, 5000.0, 1.0, 1.0], [-3000.0, 4000.0, 0.0, 0.0]])
    targets = np.array([[2600.0, 0.0, 1.0, 0.0],     # exactly R1 from robot 0
                        [0.0, 2600.0, 0.0, 1.0],     # exactly R1 too: a tie, index order
                        [3000.0, 0.0, -1.0, 0.0],    # exactly R2 from robot 0
                        [0.0, -3000.0, 0.0, 0.0],    # exactly R2, below
                        [7600.0, 0.0, 2.0, 2.0],     # exactly R1 from robot 1
                        [2500.0, 2500.0, 0.0, 0.0],
                        [-3000.0, 1400.0, 0.0, 1.0]])  # exactly R1 from robot 3
    return robots, targets


@pytest.mark.parametrize("knowledge", ["seed-4.2", "sensing", "global"])
def test_views_equal_build_views_at_the_range_boundaries(knowledge):
    # Robots 0-1 and 0-2 exactly R3 apart; 0-3 exactly R3 too (3-4-5 triangle).
    sc = Scenario(n_robots=4, n_targets=7, knowledge=knowledge)
    robots, targets = _edge_state()
    batch = ScenarioBatch((sc, sc.replace(seed=1)))
    world = BatchSnapshot.of(batch, np.stack([robots, robots[::-1]]),
                             np.stack([targets, targets[::-1]]))
    views = BatchViews.of(batch, world, step=3)
    spec = policy_from_file(None).spec
    enc = encode_batch(views, spec)
    for b in range(2):
        ref = build_views(sc, world.robots[b], world.targets[b], step=3)
        # The indexed (grid) path of build_views gives the same views as the dense one.
        geo = Geometry.of(world.robots[b], world.targets[b], indexed=True, reach=3000.0)
        ref_idx = build_views(sc, world.robots[b], world.targets[b], step=3, geometry=geo)
        ref_enc = encode_views(ref, sc, spec)
        for i, (v, vi) in enumerate(zip(ref, ref_idx, strict=True)):
            got = views.view(b, i)
            for other in (v, vi) if knowledge != "global" else (v,):
                for name in ("state", "teammate_ids", "teammates", "teammate_observed_counts",
                             "target_ids", "targets", "observed_by_self",
                             "observed_by_teammate"):
                    np.testing.assert_array_equal(getattr(got, name), getattr(other, name),
                                                  err_msg=f"{name} b={b} i={i}")
                assert got.step == other.step == 3
        rows = slice(4 * b, 4 * b + 4)
        for name in ("self_features", "target_features", "teammate_features", "target_frame",
                     "teammate_frame", "target_mask", "teammate_mask"):
            np.testing.assert_array_equal(getattr(enc.rows(rows), name), getattr(ref_enc, name))
    assert views.view(0, 0).target_ids.tolist()[:2] == [0, 1]   # the tie, by index


def test_several_policies_drive_their_own_groups():
    rng = np.random.default_rng(3)
    spec = policy_from_file(None).spec
    pols = [Policy(spec, 0.3 * rng.standard_normal(spec.n_params)) for _ in range(3)]
    scs = [Scenario(n_robots=2, n_targets=8, work_radius=5000.0, steps=25, seed=s)
           for s in range(5)]
    out = simulate_batch(scs, batch_policy(pols, groups=[2, 1, 2]))
    owner = [0, 0, 1, 2, 2]
    for b, sc in enumerate(scs):
        ref = simulate(sc, LearnedController(policy=pols[owner[b]]))
        _same_run(ref, out, b)
    with pytest.raises(UsageError, match="groups"):
        batch_policy(pols)


def test_turn_draws_are_the_streams_own():
    # turn() draws random(n) then uniform(-a, a, n) (the seed-4.2 model as first written);
    # turn_draws reads the same numbers, a chunk of steps at once.
    states = tm.initial_targets(np.random.default_rng(0), 9, 1000.0, 150.0)
    a = np.deg2rad(90.0)
    old, new, chunk = (np.random.default_rng(7) for _ in range(3))
    draws = tm.turn_draws(chunk, 9, steps=5)
    s_old = s_new = s_chunk = states
    for k in range(5):
        turns = old.random(9) < 0.3
        ang = old.uniform(-a, a, size=9) * turns
        c, s = np.cos(ang), np.sin(ang)
        ref = s_old.copy()
        ref[:, 2] = c * s_old[:, 2] - s * s_old[:, 3]
        ref[:, 3] = s * s_old[:, 2] + c * s_old[:, 3]
        s_old, s_new = ref, tm.turn(new, s_new, 0.3, a)
        s_chunk = tm.turn_with(s_chunk, draws[k], 0.3, a)
        np.testing.assert_array_equal(s_new, s_old)
        np.testing.assert_array_equal(s_chunk, s_old)


def test_per_row_radius_equals_one_call_per_radius():
    rng = np.random.default_rng(4)
    radii = np.array([800.0, 1500.0, 5000.0])
    states = np.concatenate([np.column_stack((rng.uniform(-r / 1.5, r / 1.5, (40, 2)),
                                              rng.uniform(-200, 200, (40, 2)))) for r in radii])
    cmd = rng.uniform(-300, 300, (120, 2))
    rows = np.repeat(radii, 40)
    u = admissible_accelerations(states, cmd, 1.0, 200.0, 100.0, rows)
    moved = tm.move_reflecting(states, 1.0, rows)
    for k, r in enumerate(radii):
        sl = slice(40 * k, 40 * k + 40)
        np.testing.assert_array_equal(u[sl], admissible_accelerations(states[sl], cmd[sl], 1.0,
                                                                      200.0, 100.0, r))
        np.testing.assert_array_equal(moved[sl], tm.move_reflecting(states[sl], 1.0, r))
    assert np.any(u != np.clip(cmd, -100.0, 100.0))   # the rim did change some commands


@pytest.mark.parametrize("change, field", [({"n_targets": 9}, "scenarios[1].n_targets"),
                                           ({"steps": 7}, "scenarios[1].steps"),
                                           ({"dt": 0.5}, "scenarios[1].dt"),
                                           ({"knowledge": "global"}, "scenarios[1].knowledge")])
def test_a_batch_of_mixed_shapes_is_refused_naming_the_field(change, field):
    sc = Scenario()
    with pytest.raises(UsageError) as info:
        ScenarioBatch((sc, sc.replace(**change)))
    assert str(info.value).startswith(f"{field}: must be the same in every scenario")
    with pytest.raises(UsageError, match="at least one"):
        ScenarioBatch(())


def test_stepping_past_the_end_and_bad_commands_are_refused():
    run = BatchRun(ScenarioBatch((Scenario(steps=1),)))
    with pytest.raises(UsageError, match=r"commanded: expected shape \(1, 2, 2\)"):
        run.step(np.zeros((2, 2)))
    run.step(np.zeros((1, 2, 2)))
    assert run.done
    with pytest.raises(UsageError, match="steps are taken"):
        run.step(np.zeros((1, 2, 2)))
