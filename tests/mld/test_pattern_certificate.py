"""The guessed observation pattern of one-robot calls and the bound that certifies it.

References: the same call as a MILP solved to a zero gap, and an enumeration of every
observation pattern of a tiny model, each solved as an LP with ``b`` fixed to it (the
MILP's optimum is the least of those LPs).
"""

import dataclasses
import itertools

import numpy as np
import pytest

from cmommt.mld.cmommt_model import EXACT_FORMULATION, CmommtMILPModel, CmommtModelParams, \
    TargetWeights
from cmommt.planning import Planner, SolveStrategy
from cmommt.solvers import SolverOptions, Status

MODEL = CmommtModelParams(velocity_constraint="polygon", q_center=1e-4,
                          center_weighting="terminal", target_weights=True)
FORM = EXACT_FORMULATION
EXACT = SolverOptions(mip_rel_gap=0.0, threads=1)
STRATEGY = SolveStrategy(options=EXACT, formulation=FORM)


def how(**flags):
    """The file's strategy with the certificate flags ``flags``."""
    return dataclasses.replace(STRATEGY, **flags)


def _calls(n, nt, N, seed):
    """Robot at the origin, targets around R1 away, count weights 0 / 0.3 / 1 and the
    distance weights equal to them (as ``mpc-coop`` writes them)."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        robot = np.array([[0.0, 0.0, *rng.uniform(-150, 150, 2)]])
        ang = rng.uniform(0, 2 * np.pi, nt)
        rad = rng.uniform(500, 4500, nt)
        targets = np.column_stack([rad * np.cos(ang), rad * np.sin(ang),
                                   rng.uniform(-150, 150, (nt, 2))])
        w = rng.choice([0.0, 0.3, 1.0], size=(N + 1, nt), p=[0.2, 0.3, 0.5])
        yield robot, targets, TargetWeights(w, w.copy())


def _fixed_lp_value(pl, model, robot, targets, N, weights, pattern):
    """Optimum of the LP with every ``b`` fixed to ``pattern`` (None if infeasible)."""
    _, lp = pl.bank.pattern_session(1, len(targets), N, MODEL, FORM)
    model.state_update(robot, targets).write(lp)
    model.write_weights(lp, weights)
    model.write_pattern(lp, pattern)
    res = lp.solve(options=EXACT)
    return res.objective if res.status is Status.OPTIMAL else None


def test_certified_calls_have_the_milp_optimum_and_the_others_fall_back():
    N, nt = 4, 4
    certified = fallback = 0
    with Planner(STRATEGY) as pl:
        for robot, targets, w in _calls(30, nt, N, seed=2):
            ref = pl.plan(robot, targets, N, MODEL, weights=w)
            got = pl.plan(robot, targets, N, MODEL, weights=w, strategy=how(lp_first=True))
            assert ref.status is Status.OPTIMAL and got.status is Status.OPTIMAL
            assert got.result.objective == pytest.approx(ref.result.objective, abs=1e-6)
            # Feasible for the MILP: b integral, and its cost is the plan's.
            assert set(np.unique(got.plan.b)) <= {0.0, 1.0}
            certified += got.certified
            fallback += not got.certified
    assert certified >= 5 and fallback >= 3  # both paths were exercised


def test_bound_holds_for_every_other_pattern_by_enumeration():
    N, nt = 2, 2
    checked = 0
    with Planner(STRATEGY) as pl:
        model = pl.bank.model(1, nt, N, MODEL, FORM)
        for robot, targets, w in _calls(12, nt, N, seed=5):
            update = model.state_update(robot, targets)
            guess = model.guess_pattern(update, w)
            assert guess is not None
            values = {}
            for bits in itertools.product((0.0, 1.0), repeat=(N + 1) * nt):
                pattern = np.array(bits).reshape(N + 1, nt)
                values[bits] = _fixed_lp_value(pl, model, robot, targets, N, w, pattern)
            best = min(v for v in values.values() if v is not None)
            milp = pl.plan(robot, targets, N, MODEL, weights=w)
            assert milp.result.objective == pytest.approx(best, abs=1e-6)
            # Every pattern that drops a pair the guess observes costs at least the bound.
            for bits, value in values.items():
                pattern = np.array(bits).reshape(N + 1, nt)
                if value is not None and np.any((guess.pattern > 0.5) & (pattern < 0.5)):
                    assert value >= guess.bound - 1e-6
                    checked += 1
            at_guess = values[tuple(guess.pattern.ravel())]
            if at_guess is not None and guess.certifies(at_guess):
                assert at_guess == pytest.approx(best, abs=1e-6)
    assert checked > 100


def test_no_guess_where_the_certificate_does_not_apply():
    N, nt = 3, 2
    robot, targets, _ = next(_calls(1, nt, N, seed=0))
    two = CmommtMILPModel(2, nt, N, MODEL, FORM)
    both = np.vstack([robot, robot + [300.0, 0.0, 0.0, 0.0]])
    assert two.guess_pattern(two.state_update(both, targets), None) is None
    one = CmommtMILPModel(1, nt, N, MODEL, FORM)
    update = one.state_update(robot, targets)
    count = np.ones((N + 1, nt))
    count[:, 0] = 0.0  # a distance weight without a count weight on a reachable pair
    guess = one.guess_pattern(update, TargetWeights(count, np.ones((N + 1, nt))))
    hi = one.milp.col_upper.copy()
    hi[update.col_idx] = update.col_upper
    reachable = hi[one._b_cols] > 0.5
    assert (guess is None) == bool(reachable[:, 0].any())


def test_mpc_coop_with_lp_first_is_deterministic_and_solves_every_call():
    from cmommt.config import Scenario
    from cmommt.controllers import make_controller
    from cmommt.sim.simulator import simulate

    sc = Scenario(n_robots=2, n_targets=4, work_radius=20000, steps=25, seed=3)
    a = simulate(sc, make_controller("mpc-coop", {"lp_first": True}))
    b = simulate(sc, make_controller("mpc-coop", {"lp_first": True}))
    np.testing.assert_array_equal(a.robots, b.robots)
    assert np.all(np.isin(a.solver_status[np.isfinite(a.solve_times)], ["optimal"]))


def test_plain_options_ignore_lp_first():
    N, nt = 3, 2
    robot, targets, w = next(_calls(1, nt, N, seed=1))
    with Planner(STRATEGY) as pl:
        out = pl.plan(robot, targets, N, MODEL, weights=w, floor=True, strategy=how(lp_first=True))
        assert not out.certified and out.lp_bound is not None
        p = dataclasses.replace(MODEL, target_weights=False)
        two = np.vstack([robot, robot + [500.0, 0.0, 0.0, 0.0]])
        assert not pl.plan(two, targets, N, p, strategy=how(lp_first=True)).certified


def _drop_bound(pl, robot, targets, N, weights, pattern):
    """The drop bound's LP value for ``pattern`` (None when that LP is infeasible)."""
    tight, lp = pl.bank.drop_session(1, len(targets), N, MODEL, FORM)
    tight.state_update(robot, targets).write(lp)
    tight.write_weights(lp, weights)
    tight.write_drop(lp, pattern)
    res = lp.solve(options=EXACT)
    assert res.status in (Status.OPTIMAL, Status.INFEASIBLE)
    return res.objective if res.status is Status.OPTIMAL else None


def _far_calls(n, nt, N, seed):
    """One target far away (its pairs unreachable), the others near or beyond the rim of R1
    and moving: the plan's distances then lie well above the reach box's least ones, where
    the least-distance bound fails (the drop bound's cases)."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        robot = np.array([[0.0, 0.0, *rng.uniform(-150, 150, 2)]])
        ang = rng.uniform(0, 2 * np.pi, nt)
        rad = np.append(rng.uniform(2300, 3200, nt - 1), rng.uniform(5000, 12000))
        speed, head = rng.uniform(50, 180, nt), ang + rng.uniform(-1, 1, nt)
        targets = np.column_stack([rad * np.cos(ang), rad * np.sin(ang),
                                   speed * np.cos(head), speed * np.sin(head)])
        w = rng.choice([0.3, 1.0], size=(N + 1, nt))
        yield robot, targets, TargetWeights(w, w.copy())


def test_drop_bound_holds_for_every_other_pattern_by_enumeration():
    """The drop bound lies below the LP of every pattern that drops a pair of the guess
    (each enumerated and solved with ``b`` fixed), and where it certifies the guess, the
    guess is the optimum of the enumeration; it certifies calls the least-distance bound
    does not."""
    N, nt = 2, 2
    checked = only_drop = 0
    with Planner(STRATEGY) as pl:
        model = pl.bank.model(1, nt, N, MODEL, FORM)
        for robot, targets, w in itertools.chain(_calls(8, nt, N, seed=5),
                                                 _far_calls(20, nt, N, seed=7)):
            update = model.state_update(robot, targets)
            guess = model.guess_pattern(update, w)
            assert guess is not None
            at_guess = _fixed_lp_value(pl, model, robot, targets, N, w, guess.pattern)
            if at_guess is None:
                continue
            bound = _drop_bound(pl, robot, targets, N, w, guess.pattern)
            values = {}
            for bits in itertools.product((0.0, 1.0), repeat=(N + 1) * nt):
                pattern = np.array(bits).reshape(N + 1, nt)
                values[bits] = _fixed_lp_value(pl, model, robot, targets, N, w, pattern)
                if values[bits] is not None and np.any((guess.pattern > 0.5) & (pattern < 0.5)):
                    assert bound is not None and values[bits] >= bound - 1e-6
                    checked += 1
            best = min(v for v in values.values() if v is not None)
            if guess.below_drop_bound(at_guess, bound):
                assert at_guess == pytest.approx(best, abs=1e-6)
                only_drop += not guess.certifies(at_guess)
    assert checked > 150 and only_drop >= 5


def test_drop_bound_certifies_more_calls_with_the_milp_optimum():
    N, nt = 4, 4
    counts = {False: 0, True: 0}
    with Planner(STRATEGY) as pl:
        for robot, targets, w in itertools.chain(_calls(15, nt, N, seed=2),
                                                 _far_calls(25, nt, N, seed=3)):
            ref = pl.plan(robot, targets, N, MODEL, weights=w)
            for drop in (False, True):
                got = pl.plan(robot, targets, N, MODEL, weights=w, strategy=how(lp_first=True, drop_bound=drop))
                assert got.status is Status.OPTIMAL
                assert got.result.objective == pytest.approx(ref.result.objective, abs=1e-6)
                assert set(np.unique(got.plan.b)) <= {0.0, 1.0}
                counts[drop] += got.certified
    assert counts[True] >= counts[False] + 5
