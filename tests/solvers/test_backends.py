"""Conformance tests run against every registered MILP backend.

Reference values come from brute-force enumeration of the integer variables (tiny
problems), from hand derivations noted at each problem, and from
``scipy.optimize.milp`` as an independent reference on random instances.
"""

from __future__ import annotations

import itertools
import math
import os
import subprocess
import sys
import textwrap
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import Bounds, LinearConstraint
from scipy.optimize import milp as scipy_milp

from cmommt.errors import ConfigError, UsageError
from cmommt.solvers import (
    DEFAULT_BACKEND,
    TUNING_PROFILES,
    Backend,
    SolveResult,
    SolverOptions,
    Status,
    available_backends,
    get_backend,
    installed_backends,
    register_backend,
    solve_milp,
)
from cmommt.solvers.backends import BACKENDS as REGISTRY
from cmommt.solvers.milp import MILP

INF = np.inf
EXACT = SolverOptions(mip_rel_gap=0.0)
FEAS_TOL = 1e-6


def _backend_params() -> list:
    return [
        pytest.param(name, id=name, marks=pytest.mark.skipif(
            not REGISTRY.get(name).is_installed(), reason=f"{REGISTRY.get(name).module_name} not installed"))
        for name in available_backends()
    ]


BACKENDS = _backend_params()


def _close(a: float, b: float, tol: float = 1e-5) -> bool:
    return abs(a - b) <= tol * max(1.0, abs(a), abs(b))


def milp(c, A, rl, ru, cl, cu, ints, offset=0.0) -> MILP:
    return MILP(c=np.asarray(c, float), A=sp.csr_matrix(np.asarray(A, float)), row_lower=rl, row_upper=ru,
                col_lower=cl, col_upper=cu, integrality=ints, offset=offset)


def brute_force(p: MILP) -> float:
    """Optimum of a pure-integer bounded MILP by enumeration (the reference for tiny problems)."""
    if p.num_integer != p.num_cols:
        raise ValueError("brute_force needs a pure-integer problem")
    ranges = [range(int(lo), int(up) + 1) for lo, up in zip(p.col_lower, p.col_upper)]
    best = math.inf
    for pt in itertools.product(*ranges):
        x = np.array(pt, float)
        if p.max_violation(x) <= 1e-9:
            best = min(best, p.objective_value(x))
    return best


def check_solution(p: MILP, res: SolveResult, objective: float) -> None:
    assert res.status is Status.OPTIMAL, res.message
    assert res.has_solution and res.x.shape == (p.num_cols,)
    assert p.max_violation(res.x) <= FEAS_TOL
    assert _close(res.objective, objective), (res.objective, objective)
    assert _close(res.objective, p.objective_value(res.x))


# ----------------------------------------------------------------------------- canonical problems

# 0/1 knapsack, max 10a + 13b + 7c s.t. 4a + 6b + 3c <= 10; offset shifts the optimum.
KNAPSACK = milp(-np.array([10, 13, 7]), [[4, 6, 3]], [-INF], [10], [0, 0, 0], [1, 1, 1], [1, 1, 1], offset=1.5)
# Equality rows: x + y + z = 10, x - y = 2, x, y integer, z >= 0 continuous.
# z = 8 - 2y >= 0, objective 26 - 3y is smallest at y = 4: x = 6, z = 0, value 14.
EQUALITY = milp([1, 2, 3], [[1, 1, 1], [1, -1, 0]], [10, 2], [10, 2], [0, 0, 0], [10, 10, INF], [1, 1, 0])
# General integers: max 5x + 4y s.t. 6x + 4y <= 24, x + 2y <= 6 (LP optimum 21 at (3, 1.5)).
GENERAL_INT = milp([-5, -4], [[6, 4], [1, 2]], [-INF, -INF], [24, 6], [0, 0], [10, 10], [1, 1])
# Free integer columns, a ranged row and a free row: min x + y, x + y >= 3.5, -1 <= x - y <= 1.
# Integers give x + y >= 4 (e.g. x = y = 2).
FREE_COLS = milp([1, 1], [[1, 1], [1, -1], [3, 5]], [3.5, -1, -INF], [INF, 1, INF], [-INF, -INF], [INF, INF], [1, 1])
# x + y = 3, x - y = 0.5 forces x = 1.75: no integer point.
INFEASIBLE = milp([1, 1], [[1, 1], [1, -1]], [3, 0.5], [3, 0.5], [0, 0], [5, 5], [1, 1])
# min -x with x <= y, both unbounded above.
UNBOUNDED = milp([-1, 0], [[1, -1]], [-INF], [0], [0, 0], [INF, INF], [1, 0])
# A pure LP: min -x - y, x + 2y <= 4, x <= 3, y free below: x = 3, y = 0.5, value -3.5.
PURE_LP = milp([-1, -1], [[1, 2]], [-INF], [4], [0, -INF], [3, 2], [0, 0])


@pytest.mark.parametrize("name", BACKENDS)
@pytest.mark.parametrize("problem, expected", [
    (KNAPSACK, -23.0 + 1.5),
    (EQUALITY, 14.0),
    (GENERAL_INT, None),
    (FREE_COLS, 4.0),
    (PURE_LP, -3.5),
], ids=["knapsack", "equality", "general_int", "free_cols", "pure_lp"])
def test_canonical_optimum(name: str, problem: MILP, expected: float | None) -> None:
    if expected is None:
        expected = brute_force(problem)
    res = get_backend(name)(problem, EXACT).solve()
    check_solution(problem, res, expected)
    assert res.backend == name
    assert res.solve_time >= 0
    if problem.num_integer:
        assert res.node_count is not None and res.node_count >= 0
    else:
        assert res.mip_gap == 0.0


def test_brute_force_references() -> None:
    # The references above, recomputed by enumeration where the problem allows it.
    assert brute_force(KNAPSACK) == pytest.approx(-21.5)
    assert brute_force(GENERAL_INT) == pytest.approx(-20.0)
    assert brute_force(INFEASIBLE) == math.inf


@pytest.mark.parametrize("name", BACKENDS)
def test_infeasible(name: str) -> None:
    res = get_backend(name)(INFEASIBLE).solve()
    assert res.status is Status.INFEASIBLE
    assert not res.has_solution and res.objective is None


@pytest.mark.parametrize("name", BACKENDS)
@pytest.mark.parametrize("presolve", [True, False])
def test_unbounded(name: str, presolve: bool) -> None:
    res = get_backend(name)(UNBOUNDED, SolverOptions(presolve=presolve)).solve()
    assert res.status is Status.UNBOUNDED, res.message
    assert not res.has_solution


@pytest.mark.parametrize("name", BACKENDS)
def test_inconsistent_bounds_are_infeasible(name: str) -> None:
    b = get_backend(name)(KNAPSACK)
    b.set_col_bounds(np.array([1]), 1.0, 0.0)
    assert b.solve().status is Status.INFEASIBLE
    b.set_col_bounds(np.array([1]), 0.0, 1.0)
    check_solution(KNAPSACK, b.solve(options=EXACT), -21.5)


# ----------------------------------------------------------------------------- random instances

def random_milp(seed: int) -> MILP:
    """A small bounded MILP with integer data; about one in six is made infeasible."""
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(3, 9)), int(rng.integers(2, 7))
    ints = (rng.random(n) < 0.7).astype(np.int8)
    cl = rng.integers(-3, 1, n).astype(float)
    cu = cl + rng.integers(1, 5, n)
    A = rng.integers(-5, 6, (m, n)).astype(float) * (rng.random((m, n)) < 0.7)
    x0 = np.where(ints == 1, rng.integers(cl, cu + 1), rng.uniform(cl, cu))
    act = A @ x0
    kind = rng.integers(0, 4, m)  # <=, >=, ranged, equality, all satisfied by x0
    slack = rng.integers(0, 4, m).astype(float)
    rl = np.where(kind == 0, -INF, act - slack)
    ru = np.where(kind == 1, INF, act + slack)
    rl = np.where(kind == 3, act, rl)
    ru = np.where(kind == 3, act, ru)
    if rng.random() < 1 / 6:  # contradict row 0 with a tighter copy of its negation
        A[1 % m] = A[0]
        rl[0], ru[0] = act[0] + 1.5, INF
        rl[1 % m], ru[1 % m] = -INF, act[0] + 0.5
    c = rng.integers(-6, 7, n).astype(float)
    return MILP(c=c, A=sp.csr_matrix(A), row_lower=rl, row_upper=ru, col_lower=cl, col_upper=cu,
                integrality=ints, offset=float(rng.integers(-3, 4)))


def scipy_reference(p: MILP) -> tuple[Status, float | None]:
    res = scipy_milp(p.c, integrality=p.integrality, bounds=Bounds(p.col_lower, p.col_upper),
                     constraints=LinearConstraint(p.A, p.row_lower, p.row_upper), options={"mip_rel_gap": 0})
    if res.status == 0:
        return Status.OPTIMAL, float(res.fun) + p.offset
    if res.status == 2:
        return Status.INFEASIBLE, None
    raise AssertionError(f"scipy reference failed: {res.message}")


SEEDS = range(36)


@pytest.fixture(scope="module")
def references() -> dict[int, tuple[Status, float | None]]:
    return {s: scipy_reference(random_milp(s)) for s in SEEDS}


@pytest.mark.parametrize("name", BACKENDS)
def test_random_instances_match_reference(name: str, references) -> None:
    statuses = {r[0] for r in references.values()}
    assert statuses == {Status.OPTIMAL, Status.INFEASIBLE}  # the generator exercises both
    cls = get_backend(name)
    for seed in SEEDS:
        p = random_milp(seed)
        status, obj = references[seed]
        res = cls(p, EXACT).solve()
        assert res.status is status, (seed, res.message)
        if status is Status.OPTIMAL:
            check_solution(p, res, obj)


def test_installed_backends_agree_with_each_other() -> None:
    names = installed_backends()
    for seed in range(12):
        p = random_milp(1000 + seed)
        results = [solve_milp(p, n, EXACT) for n in names]
        assert len({r.status for r in results}) == 1, (seed, [(r.backend, r.status) for r in results])
        if results[0].status is Status.OPTIMAL:
            assert all(_close(r.objective, results[0].objective) for r in results), seed


# ----------------------------------------------------------------------------- in-place updates

def _updated(p: MILP, col=None, row=None, obj=None) -> MILP:
    cl, cu, rl, ru, c = (a.copy() for a in (p.col_lower, p.col_upper, p.row_lower, p.row_upper, p.c))
    if col is not None:
        cl[col[0]], cu[col[0]] = col[1], col[2]
    if row is not None:
        rl[row[0]], ru[row[0]] = row[1], row[2]
    if obj is not None:
        c[obj[0]] = obj[1]
    return replace(p, c=c, col_lower=cl, col_upper=cu, row_lower=rl, row_upper=ru)


@pytest.mark.parametrize("name", BACKENDS)
def test_updates_match_fresh_model(name: str) -> None:
    cls = get_backend(name)
    rng = np.random.default_rng(7)
    for seed in (3, 5, 8, 13):
        p = random_milp(seed)
        live = cls(p, EXACT)
        live.solve()
        for _ in range(4):
            j = rng.choice(p.num_cols, 2, replace=False)
            lo = p.col_lower[j] + rng.integers(0, 2, 2)
            col = (j, lo, np.maximum(lo, p.col_upper[j] - rng.integers(0, 2, 2)))
            i = rng.choice(p.num_rows, 1)
            act = float((p.A[i[0]] @ ((p.col_lower + p.col_upper) / 2))[0])
            kind = rng.integers(0, 4)
            row = (i, *[(np.array([-INF]), np.array([act])), (np.array([act - 2.0]), np.array([INF])),
                        (np.array([act - 3.0]), np.array([act + 1.0])), (np.array([act]), np.array([act]))][kind])
            obj = (j[:1], rng.integers(-6, 7, 1).astype(float))
            p = _updated(p, col, row, obj)
            live.set_col_bounds(*col)
            live.set_row_bounds(*row)
            live.set_objective(*obj)
            got, fresh = live.solve(), cls(p, EXACT).solve()
            status, ref = scipy_reference(p)
            assert got.status is fresh.status is status, (seed, got.message, fresh.message)
            if status is Status.OPTIMAL:
                check_solution(p, got, ref)


@pytest.mark.parametrize("name", BACKENDS)
def test_coefficient_changes_match_fresh_model(name: str) -> None:
    cls = get_backend(name)
    rng = np.random.default_rng(11)
    for seed in (3, 5, 8, 13, 21):
        p = random_milp(seed)
        live = cls(p, EXACT)
        live.solve()
        for _ in range(3):
            coo = p.A.tocoo()
            pick = rng.choice(coo.nnz, min(3, coo.nnz), replace=False)
            rows, cols = coo.row[pick], coo.col[pick]
            vals = rng.integers(-5, 6, pick.size).astype(float)  # zeros included: entries stay
            live.set_coefficients(rows, cols, vals)
            A = p.A.tolil()
            A[rows, cols] = vals
            p = replace(p, A=sp.csr_matrix(A))
            got = live.solve()
            status, ref = scipy_reference(p)
            assert got.status is status, (seed, got.message)
            if status is Status.OPTIMAL:
                check_solution(p, got, ref)
        assert (abs(live.matrix - p.A) > 0).nnz == 0


@pytest.mark.parametrize("name", BACKENDS)
def test_coefficient_change_on_a_ranged_row(name: str) -> None:
    # min -x - y, 1 <= x + a y <= 4 with x, y in [0, 10]: a = 1 gives -4, a = 0.5 gives -8
    # at (0, 8); then minimizing y with x = 0 puts the lower side to work (y >= 2).
    p = milp([-1, -1], [[1, 1]], [1], [4], [0, 0], [10, 10], [1, 0])
    b = get_backend(name)(p, EXACT)
    check_solution(p, b.solve(), -4)
    b.set_coefficients(np.array([0]), np.array([1]), np.array([0.5]))
    q = replace(p, A=sp.csr_matrix([[1.0, 0.5]]))
    check_solution(q, b.solve(), -8)
    b.set_objective(np.array([0, 1]), np.array([0.0, 1.0]))
    b.set_col_bounds(np.array([0]), np.array([0.0]), np.array([0.0]))
    q = replace(q, c=np.array([0.0, 1.0]), col_upper=np.array([0.0, 10.0]))
    check_solution(q, b.solve(), 2)  # 0.5 y >= 1


@pytest.mark.parametrize("name", BACKENDS)
def test_coefficient_argument_errors(name: str) -> None:
    b = get_backend(name)(EQUALITY)
    with pytest.raises(ValueError, match="sparsity pattern"):
        b.set_coefficients(np.array([1]), np.array([2]), np.array([1.0]))  # A[1, 2] = 0
    with pytest.raises(ValueError, match="repeat"):
        b.set_coefficients(np.array([0, 0]), np.array([1, 1]), np.array([1.0, 2.0]))
    with pytest.raises(ValueError):
        b.set_coefficients(np.array([0]), np.array([0, 1]), np.array([1.0]))
    with pytest.raises(ValueError):
        b.set_coefficients(np.array([0]), np.array([0]), np.array([np.nan]))
    with pytest.raises(IndexError):
        b.set_coefficients(np.array([2]), np.array([0]), np.array([1.0]))
    check_solution(EQUALITY, b.solve(), 14.0)  # the failed calls changed nothing


@pytest.mark.parametrize("name", BACKENDS)
def test_row_changes_through_every_row_kind(name: str) -> None:
    # min -x - y with x + y in [lo, up], x, y in [0, 10], continuous and integer mixed.
    p = milp([-1, -1], [[1, 1]], [-INF], [4], [0, 0], [10, 10], [1, 0])
    b = get_backend(name)(p, EXACT)
    for lo, up, expected in [(-INF, 4, -4), (2, INF, -20), (2, 5.5, -5.5), (3, 3, -3), (-INF, INF, -20),
                             (1, 2, -2), (-INF, 7, -7)]:
        b.set_row_bounds(np.array([0]), np.array([lo]), np.array([up]))
        check_solution(_updated(p, row=([0], lo, up)), b.solve(), expected)
    # The same rows minimizing: lower bounds are now the active ones.
    b.set_objective(np.array([0, 1]), np.array([1.0, 1.0]))
    for lo, up, expected in [(2, 5.5, 2), (-INF, 7, 0), (3, 3, 3)]:
        b.set_row_bounds(np.array([0]), np.array([lo]), np.array([up]))
        check_solution(replace(_updated(p, row=([0], lo, up)), c=np.ones(2)), b.solve(), expected)


@pytest.mark.parametrize("name", BACKENDS)
def test_update_argument_errors(name: str) -> None:
    b = get_backend(name)(KNAPSACK)
    with pytest.raises(IndexError):
        b.set_col_bounds(np.array([3]), 0.0, 1.0)
    with pytest.raises(ValueError):
        b.set_row_bounds(np.array([0]), np.array([0.0, 1.0]), np.array([1.0]))
    with pytest.raises(ValueError):
        b.set_objective(np.array([0, 0]), np.array([1.0, 2.0]))
    with pytest.raises(ValueError):
        b.set_objective(np.array([0]), np.array([np.inf]))
    with pytest.raises(ValueError):
        b.solve(mip_start=np.zeros(2))
    check_solution(KNAPSACK, b.solve(options=EXACT), -21.5)  # the failed calls changed nothing


# ----------------------------------------------------------------------------- limits and MIP starts

def market_split(seed: int, m: int = 4, n: int = 30, slack: bool = True) -> MILP:
    """Cornuejols-Dawande market split: hard for branch and bound at this size.

    With ``slack`` the equalities get +/- slacks and the objective is their sum, so
    every solver finds incumbents but cannot close the gap quickly; without, it is a
    feasibility problem where a short time limit ends without an incumbent.
    """
    rng = np.random.default_rng(seed)
    a = rng.integers(0, 100, size=(m, n)).astype(float)
    d = np.floor(a.sum(1) / 2)
    if not slack:
        return MILP(c=np.zeros(n), A=sp.csr_matrix(a), row_lower=d, row_upper=d, col_lower=np.zeros(n),
                    col_upper=np.ones(n), integrality=np.ones(n))
    A = sp.hstack([sp.csr_matrix(a), sp.eye(m), -sp.eye(m)]).tocsr()
    return MILP(c=np.r_[np.zeros(n), np.ones(2 * m)], A=A, row_lower=d, row_upper=d,
                col_lower=np.zeros(n + 2 * m), col_upper=np.r_[np.ones(n), np.full(2 * m, INF)],
                integrality=np.r_[np.ones(n), np.zeros(2 * m)])


@pytest.mark.parametrize("name", BACKENDS)
def test_time_limit_with_and_without_incumbent(name: str) -> None:
    cls = get_backend(name)
    p = market_split(0)
    res = cls(p, SolverOptions(time_limit=0.3, mip_rel_gap=0.0)).solve()
    assert res.status is Status.TIME_LIMIT, res.message
    assert res.solve_time < 0.3 + 3.0  # loose: honoured, not timed precisely
    assert res.has_solution and p.max_violation(res.x) <= FEAS_TOL
    assert _close(res.objective, p.objective_value(res.x))

    q = market_split(0, slack=False)
    res = cls(q).solve(options=SolverOptions(time_limit=0.2))
    assert res.status is Status.TIME_LIMIT and not res.has_solution and res.objective is None


@pytest.mark.parametrize("name", BACKENDS)
def test_mip_start_is_accepted(name: str) -> None:
    cls = get_backend(name)
    assert cls.supports_mip_start
    # A feasible but poor start on a small problem: still solved to the optimum.
    check_solution(KNAPSACK, cls(KNAPSACK, EXACT).solve(mip_start=np.array([0.0, 0.0, 1.0])), -21.5)
    # On a hard problem a short run cannot be worse than a given incumbent.
    p = market_split(1)
    opts = SolverOptions(time_limit=0.3, mip_rel_gap=0.0)
    first = cls(p, opts).solve()
    assert first.has_solution
    second = cls(p).solve(mip_start=first.x, options=replace(opts, time_limit=0.05))
    assert second.has_solution and second.objective <= first.objective + 1e-6


# A CMOMMT state (3 robots, 3 targets, N = 5, exact speed-ups) whose shifted previous plan, as
# a MIP start, made HiGHS 1.16 report OPTIMAL and return the start unchanged (objective 4.053
# instead of 1.834), and the same wrong answer on the next start-free solve of the session
# (docs/results/bench_solve.md; state 35 of benchmarks/bench_solve.py's seed-0 states).
_START_ROBOTS = [[188.01651407104714, 1817.7323376637817, 131.60538044777294, -153.89849036746827],
                 [-2481.7493401385773, 2430.1211293772276, 73.91991816468628, 200.00424316863246],
                 [1966.5291658049287, 4060.22731445232, -43.00851132864194, -188.59303055162817]]
_START_TARGETS = [[281.10876491319266, 5573.222569550747, 33.53210012847953, -119.73043229252808],
                  [1428.927364675779, -618.3120739015344, -107.99510705251804, -24.106472700955667],
                  [-872.8318160400707, 4624.564367364294, 74.10057699645571, -107.64699336953828]]
_START_PREV = [[[100.0, 37.201731325932485]] + [[0.0, 0.0]] * 4,
               [[100.0, 9.076589870035605], [0.0, -0.004243168632153053]] + [[0.0, 0.0]] * 3,
               [[-100.0, 0.0]] + [[0.0, 0.0]] * 4]


@pytest.mark.parametrize("name", BACKENDS)
def test_mip_start_never_ends_a_search_at_a_worse_point(name: str) -> None:
    from cmommt.mld.cmommt_model import EXACT_FORMULATION, CmommtMILPModel, CmommtModelParams

    model = CmommtMILPModel(3, 3, 5, CmommtModelParams(), EXACT_FORMULATION)
    robots, targets = np.array(_START_ROBOTS), np.array(_START_TARGETS)
    start = model.shifted_start(robots, targets, np.array(_START_PREV))
    opts = SolverOptions(mip_rel_gap=1e-6, threads=1)
    cls = get_backend(name)
    fresh = cls(model.milp, opts)
    model.write_state(fresh, robots, targets)
    ref = fresh.solve()
    assert ref.status is Status.OPTIMAL
    session = cls(model.milp, opts)
    model.write_state(session, robots, targets)
    with_start = session.solve(mip_start=start)
    assert float(model.milp.c @ start + model.milp.offset) > ref.objective + 1.0  # a poor start
    again = session.solve()
    for res in (with_start, again):
        assert res.status is Status.OPTIMAL
        assert _close(res.objective, ref.objective, 1e-4)
        assert _close(res.objective, float(model.milp.c @ res.x + model.milp.offset), 1e-6)


# ----------------------------------------------------------------------------- options

@pytest.mark.parametrize("kwargs, field", [
    ({"time_limit": 0}, "time_limit"), ({"time_limit": -1.0}, "time_limit"),
    ({"time_limit": float("nan")}, "time_limit"), ({"time_limit": "10"}, "time_limit"),
    ({"mip_rel_gap": -1e-3}, "mip_rel_gap"), ({"mip_rel_gap": float("inf")}, "mip_rel_gap"),
    ({"threads": 0}, "threads"), ({"threads": 1.5}, "threads"), ({"threads": True}, "threads"),
    ({"verbose": "yes"}, "verbose"), ({"presolve": 1}, "presolve"),
    ({"extra": [("a", 1)]}, "extra"), ({"extra": {3: 1}}, "extra"),
])
def test_option_validation(kwargs: dict, field: str) -> None:
    with pytest.raises(ConfigError) as err:
        SolverOptions(**kwargs)
    assert err.value.field == field


@given(st.floats(allow_nan=True) | st.none())
@settings(max_examples=60, deadline=None)
def test_time_limit_property(value: float | None) -> None:
    if value is None or value > 0:
        assert SolverOptions(time_limit=value).time_limit == value
    else:
        with pytest.raises(ConfigError):
            SolverOptions(time_limit=value)


def test_options_defaults_and_frozen_extra() -> None:
    o = SolverOptions()
    assert (o.time_limit, o.mip_rel_gap, o.threads, o.verbose, o.presolve, o.tuned) == \
        (None, 1e-4, 1, False, True, False)
    raw = {"a": 1}
    o = SolverOptions(extra=raw)
    raw["a"] = 2
    assert o.extra["a"] == 1
    with pytest.raises(TypeError):
        o.extra["a"] = 3  # type: ignore[index]


# One native option per backend that limits the search, to check that "extra" reaches the solver.
NODE_LIMIT = {"highs": "mip_max_nodes", "scip": "limits/nodes", "gurobi": "NodeLimit", "cplex": "mip.limits.nodes"}


@pytest.mark.parametrize("name", BACKENDS)
def test_options_reach_solver_and_do_not_leak(name: str) -> None:
    cls = get_backend(name)
    p = market_split(2)
    b = cls(p, SolverOptions(time_limit=5.0))
    keys = list(b._native_params(b.options)) + [NODE_LIMIT[name]]
    before = {k: b._native_get_param(k) for k in keys}
    res = b.solve(options=SolverOptions(time_limit=5.0, presolve=False, mip_rel_gap=0.5, threads=2,
                                        extra={NODE_LIMIT[name]: 1}))
    assert res.status in (Status.TIME_LIMIT, Status.OPTIMAL)
    if res.status is Status.TIME_LIMIT:
        assert res.solve_time < 4.0  # stopped by the node limit, not the time limit
    assert b._native_get_param(NODE_LIMIT[name]) == 1
    b.set_objective(np.arange(p.num_cols), np.zeros(p.num_cols))  # make the default solve trivial
    assert b.solve().status is Status.OPTIMAL
    assert {k: b._native_get_param(k) for k in keys} == before


@pytest.mark.parametrize("profile", TUNING_PROFILES)
@pytest.mark.parametrize("name", BACKENDS)
def test_tuned_settings_apply_and_reset(name: str, profile: str) -> None:
    b = get_backend(name)(KNAPSACK)
    tuned = dict(b.tuned_params(profile))
    before = {k: b._native_get_param(k) for k in tuned}
    b.solve(options=SolverOptions(tuned=True, tuning=profile))
    assert {k: b._native_get_param(k) for k in tuned} == tuned
    b.solve()
    assert {k: b._native_get_param(k) for k in tuned} == before
    if tuned:  # extra overrides a tuned setting
        key, value = next(iter(before.items()))
        b.solve(options=SolverOptions(tuned=True, tuning=profile, extra={key: value}))
        assert b._native_get_param(key) == value


@pytest.mark.parametrize("name", BACKENDS)
def test_bad_extra_option_raises_config_error(name: str) -> None:
    cls = get_backend(name)
    with pytest.raises(ConfigError) as err:
        cls(KNAPSACK, SolverOptions(extra={"no_such_option_xyz": 1}))
    assert "no_such_option_xyz" in err.value.field
    b = cls(KNAPSACK)
    with pytest.raises(ConfigError):
        b.solve(options=SolverOptions(extra={NODE_LIMIT[name]: "many"}))


@pytest.mark.parametrize("name", BACKENDS)
def test_verbose_log_never_reaches_stdout(name: str, capfd: pytest.CaptureFixture[str]) -> None:
    b = get_backend(name)(KNAPSACK, SolverOptions(verbose=True))
    check_solution(KNAPSACK, b.solve(options=replace(EXACT, verbose=True)), -21.5)
    b.solve()
    out, _ = capfd.readouterr()
    assert out == ""


# ----------------------------------------------------------------------------- licenses and stdout

@pytest.mark.parametrize("name", [p for p in BACKENDS if p.values[0] in ("gurobi", "cplex")])
def test_size_limited_license_gives_error_status(name: str) -> None:
    # 2500 columns exceed both pip licenses (Gurobi 2000, CPLEX Community 1000).
    n = 2500
    p = MILP(c=-np.ones(n), A=sp.csr_matrix(np.ones((1, n))), row_lower=[-INF], row_upper=[1.0],
             col_lower=np.zeros(n), col_upper=np.ones(n), integrality=np.zeros(n))
    res = get_backend(name)(p).solve()
    if res.status is Status.ERROR:  # pip build: a clear message, no exception
        assert "limited" in res.message and str(n) in res.message
    else:  # a full license is installed
        assert res.status is Status.OPTIMAL and _close(res.objective, -1.0)


def _run_fresh_python(code: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=60, env=env)


def test_highs_banner_never_on_stdout() -> None:
    proc = _run_fresh_python("""
        import numpy as np, scipy.sparse as sp
        from cmommt.solvers.milp import MILP
        from cmommt.solvers import get_backend
        p = MILP(c=[-1.0], A=sp.csr_matrix((0, 1)), row_lower=[], row_upper=[], col_lower=[0], col_upper=[3],
                 integrality=[1])
        r = get_backend("highs")(p).solve()
        assert r.objective == -3.0, r
    """)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == ""


def test_no_backend_writes_to_stdout_in_fresh_process() -> None:
    proc = _run_fresh_python("""
        import numpy as np, scipy.sparse as sp
        from cmommt.solvers.milp import MILP
        from cmommt.solvers import SolverOptions, get_backend, installed_backends
        p = MILP(c=[-1.0, -1.0], A=sp.csr_matrix([[1.0, 2.0]]), row_lower=[-np.inf], row_upper=[4.0],
                 col_lower=[0, 0], col_upper=[3, 3], integrality=[1, 0])
        for name in installed_backends():
            b = get_backend(name)(p)
            assert b.solve().status.value == "optimal"
            assert b.solve(options=SolverOptions(verbose=True)).status.value == "optimal"
            assert b.solve().status.value == "optimal"
    """)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == ""


# ----------------------------------------------------------------------------- registry

def test_registry_lists_and_defaults() -> None:
    assert available_backends()[:4] == ["highs", "scip", "gurobi", "cplex"]
    assert DEFAULT_BACKEND == "highs" and "highs" in installed_backends()
    assert set(installed_backends()) <= set(available_backends())
    for name in available_backends():
        assert REGISTRY.get(name).name == name


def test_unknown_backend_names_field_and_choices() -> None:
    with pytest.raises(UsageError) as err:
        get_backend("glpk")
    assert isinstance(err.value, ConfigError) and err.value.field == "backend"
    assert all(name in str(err.value) for name in available_backends())


@pytest.mark.parametrize("body, what", [
    ("raise RuntimeError('licence server down')", "RuntimeError: licence server down"),
    ("import cmommt_no_such_dependency", "No module named 'cmommt_no_such_dependency'"),
    ("raise ImportError('libscip.so.9: cannot open shared object file')", "libscip.so.9"),
])
def test_an_installed_but_broken_backend_fails_loudly(body: str, what: str, tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """A module that is there but does not import is not \"not installed\": an error that
    names the backend, so its tests cannot skip silently."""
    (tmp_path / "cmommt_broken_solver.py").write_text(body + "\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    cls = REGISTRY.get("scip")
    monkeypatch.setattr(cls, "module_name", "cmommt_broken_solver")
    for call in (cls.is_installed, installed_backends, lambda: get_backend("scip")):
        with pytest.raises(UsageError) as err:
            call()
        text = str(err.value)
        assert "backend 'scip'" in text and "cmommt_broken_solver" in text and what in text
        assert "\n" not in text
        sys.modules.pop("cmommt_broken_solver", None)


@pytest.mark.parametrize("name, extra", [("scip", "SCIP"), ("gurobi", "GUROBI"), ("cplex", "CPLEX")])
def test_not_installed_backend_names_pip_extra(name: str, extra: str, monkeypatch: pytest.MonkeyPatch) -> None:
    cls = REGISTRY.get(name)
    monkeypatch.setattr(cls, "module_name", "cmommt_no_such_module")
    assert not cls.is_installed() and name not in installed_backends()
    with pytest.raises(UsageError, match=rf"cmommt\[{extra}\]"):
        get_backend(name)
    with pytest.raises(UsageError, match=rf"cmommt\[{extra}\]"):
        cls(KNAPSACK)


def test_register_backend_rejects_duplicates_and_non_backends() -> None:
    with pytest.raises(TypeError):
        register_backend(int)  # type: ignore[arg-type]

    class Impostor(REGISTRY.get("highs")):  # type: ignore[misc, valid-type]
        name = "highs"

    with pytest.raises(ValueError, match="already registered"):
        register_backend(Impostor)
    assert issubclass(get_backend("highs"), Backend) and get_backend("highs") is not Impostor


def test_solve_milp_convenience() -> None:
    res = solve_milp(KNAPSACK, options=EXACT)
    assert res.backend == DEFAULT_BACKEND
    check_solution(KNAPSACK, res, -21.5)
