"""Model options for cooperative planning: per-call target weights and move blocking."""

import dataclasses

import numpy as np
import pytest

from cmommt.errors import ConfigError
from cmommt.mld.cmommt_model import EXACT_FORMULATION, CmommtMILPModel, CmommtModelParams, \
    TargetWeights
from cmommt.planning import Planner, SolveStrategy
from cmommt.solvers import Status

BASE = CmommtModelParams(velocity_constraint="polygon", q_center=1e-4,
                         center_weighting="terminal")
#: The formulation mpc-coop solves with (the exact speed-ups).
FORM = EXACT_FORMULATION


def _instances(n, nr, nt, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        robots = np.column_stack([rng.uniform(-800, 800, (nr, 2)), rng.uniform(-100, 100, (nr, 2))])
        targets = np.column_stack([rng.uniform(-3500, 3500, (nt, 2)),
                                   rng.uniform(-120, 120, (nt, 2))])
        yield robots, targets


def _arrays(milp):
    return (milp.c, milp.A.toarray(), milp.row_lower, milp.row_upper, milp.col_lower,
            milp.col_upper, milp.integrality)


@pytest.mark.parametrize("params", [CmommtModelParams(), BASE])
def test_options_off_or_trivial_leave_the_milp_unchanged(params):
    plain = CmommtMILPModel(2, 3, 4, params, FORM)
    weighted = CmommtMILPModel(2, 3, 4, dataclasses.replace(params, target_weights=True), FORM)
    ones = CmommtMILPModel(2, 3, 4, dataclasses.replace(params, input_blocks=(1, 1, 1, 1)), FORM)
    for other in (weighted, ones):
        for a, b in zip(_arrays(plain.milp), _arrays(other.milp)):
            np.testing.assert_array_equal(a, b)
    # All-one weights write the coefficients the model was built with.
    idx, coeffs = weighted.weight_objective(None)
    np.testing.assert_array_equal(weighted.milp.c[idx], coeffs)


def test_weighted_objective_is_the_weighted_cost_of_the_plan():
    p = dataclasses.replace(BASE, target_weights=True)
    N, nt = 4, 3
    rng = np.random.default_rng(3)
    with Planner(SolveStrategy(formulation=FORM)) as pl:
        for robots, targets in _instances(6, 1, nt, seed=1):
            ws = rng.choice([0.0, 0.5, 1.0], size=(N + 1, nt))
            wh = rng.choice([0.0, 1.0, 3.0], size=(N + 1, nt))
            out = pl.plan(robots, targets, N, p, weights=TargetWeights(ws, wh))
            assert out.status is Status.OPTIMAL
            plan = out.plan
            cost = (p.q_delta * (ws * plan.s).sum() + p.q_z * (wh[:, None, :] * plan.h).sum()
                    + p.q_u * np.abs(plan.inputs).sum()
                    + p.q_center * plan.g[-1].sum())
            assert out.result.objective == pytest.approx(cost, abs=1e-6)


def test_zero_weights_equal_dropping_the_target():
    p = dataclasses.replace(BASE, target_weights=True)
    N = 4
    with Planner(SolveStrategy(formulation=FORM)) as pl:
        for robots, targets in _instances(8, 1, 3, seed=2):
            w = np.ones((N + 1, 3))
            w[:, 1] = 0.0
            masked = pl.plan(robots, targets, N, p, weights=TargetWeights.uniform(w))
            dropped = pl.plan(robots, targets[[0, 2]], N, p)
            assert masked.status is Status.OPTIMAL and dropped.status is Status.OPTIMAL
            assert masked.result.objective == pytest.approx(dropped.result.objective,
                                                            rel=1e-4, abs=1e-6)


def test_terminal_pull_moves_the_end_of_the_plan_towards_the_goal():
    p = dataclasses.replace(BASE, target_weights=True)
    N = 5
    robot = np.array([[0.0, 0.0, 0.0, 0.0]])
    targets = np.array([[500.0, 0.0, 0.0, 0.0], [9000.0, 0.0, 0.0, 0.0]])  # held, goal
    count = np.ones((N + 1, 2))
    count[:, 1] = 0.0
    ends = []
    with Planner(SolveStrategy(formulation=FORM)) as pl:
        for pull in (0.0, 1.0, 10.0):
            dist = count.copy()
            dist[N, 1] = pull
            out = pl.plan(robot, targets, N, p, weights=TargetWeights(count, dist))
            assert out.status is Status.OPTIMAL
            assert (out.plan.b[:, 0, 0] > 0.5).all()           # the held target stays held
            ends.append(out.plan.robot_states[0, -1, 0])
    # Pull 1 q_z just balances the centring cost (1e-4) on the held target; pull 10 takes
    # the robot as far towards the goal as 5 steps from rest allow (about 800).
    assert ends[0] == pytest.approx(500.0, abs=1.0)
    assert ends[0] <= ends[1] + 1e-6 < ends[2] and ends[2] > 700.0


def test_weights_need_the_option_and_the_right_shape():
    model = CmommtMILPModel(1, 2, 3, BASE, FORM)
    with pytest.raises(ValueError, match="target_weights"):
        model.weight_objective(None)
    weighted = CmommtMILPModel(1, 2, 3, dataclasses.replace(BASE, target_weights=True), FORM)
    with pytest.raises(ValueError, match="shape"):
        weighted.weight_objective(TargetWeights.ones(3, 3))
    with pytest.raises(ValueError, match=">= 0"):
        TargetWeights(-np.ones((4, 2)), np.ones((4, 2)))
    with Planner(SolveStrategy(formulation=FORM)) as pl:   # a planning fault is an outcome, not a crash
        out = pl.plan(np.zeros((1, 4)), np.zeros((2, 4)), 3, BASE,
                      weights=TargetWeights.ones(3, 2))
    assert out.status is Status.ERROR and out.failed_stage.value == "state"


def test_move_blocking_holds_inputs_and_only_restricts():
    N = 6
    blocks = (1, 2, 3)
    plain = BASE
    blocked = dataclasses.replace(BASE, input_blocks=blocks)
    model = CmommtMILPModel(1, 2, N, blocked, FORM)
    assert model.milp.num_rows == CmommtMILPModel(1, 2, N, plain, FORM).milp.num_rows + 2 * 3
    with Planner(SolveStrategy(formulation=FORM)) as pl:
        for robots, targets in _instances(5, 1, 2, seed=4):
            free = pl.plan(robots, targets, N, plain)
            held = pl.plan(robots, targets, N, blocked)
            assert held.status is Status.OPTIMAL
            u = held.plan.inputs[0]
            np.testing.assert_allclose(u[1], u[2], atol=1e-6)
            np.testing.assert_allclose(u[3], u[4], atol=1e-6)
            np.testing.assert_allclose(u[4], u[5], atol=1e-6)
            assert held.result.objective >= free.result.objective - 1e-6
            report = model.check_feasible(held.plan, robots=robots, targets=targets)
            assert report.violations["input blocks"] <= 1e-9
            assert report.ok


@pytest.mark.parametrize("blocks, message", [
    ((2, 2), "sum to the horizon"), ((7,), "sum to the horizon"),
])
def test_blocks_must_fit_the_horizon(blocks, message):
    with pytest.raises(ConfigError, match=message) as err:
        CmommtMILPModel(1, 1, 6, dataclasses.replace(BASE, input_blocks=blocks), FORM)
    assert err.value.field == "input_blocks"


@pytest.mark.parametrize("blocks", [[0, 6], [], [1.5, 4.5], "3,3", [True, 5]])
def test_bad_block_lengths(blocks):
    with pytest.raises(ConfigError) as err:
        CmommtModelParams(input_blocks=blocks)
    assert err.value.field == "input_blocks"


def test_block_list_becomes_a_tuple():
    assert CmommtModelParams(input_blocks=[2, 3]).input_blocks == (2, 3)
    hash(CmommtModelParams(input_blocks=[2, 3]))        # keys the model bank
