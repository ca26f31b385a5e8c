"""Per-call compaction (:mod:`cmommt.solvers.compact`) and ``Backend.reload``.

The compact MILP must have the full MILP's optimum (``scipy.optimize.milp`` on the full
problem is the independent reference), its expanded optimum must be feasible for the full
problem, and every backend must solve a reloaded model as a fresh session of it would.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.optimize import Bounds, LinearConstraint, milp as scipy_milp

from cmommt.solvers import SolverOptions, Status, available_backends, get_backend
from cmommt.solvers.backends import BACKENDS as REGISTRY
from cmommt.solvers.compact import MILPImage
from cmommt.solvers.milp import MILP

INF = np.inf
EXACT = SolverOptions(mip_rel_gap=0.0)
BACKENDS = [pytest.param(n, id=n, marks=pytest.mark.skipif(
    not REGISTRY.get(n).is_installed(), reason=f"{REGISTRY.get(n).module_name} not installed"))
    for n in available_backends()]


def reference(p: MILP) -> float | None:
    if p.num_cols == 0:  # scipy needs a column; the empty point is the only one
        ok = np.all(p.row_lower <= 0.0) and np.all(p.row_upper >= 0.0)
        return p.offset if ok else None
    res = scipy_milp(p.c, integrality=p.integrality, bounds=Bounds(p.col_lower, p.col_upper),
                     constraints=LinearConstraint(p.A, p.row_lower, p.row_upper),
                     options={"mip_rel_gap": 0})
    if res.status == 2:
        return None
    assert res.status == 0, res.message
    return float(res.fun) + p.offset


def random_problem(seed: int) -> tuple[MILP, np.ndarray, np.ndarray]:
    """A bounded MILP with a point ``x0`` in it and a per-call ``(lo, hi)`` box around
    ``x0`` that fixes some columns and makes some rows redundant."""
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(4, 10)), int(rng.integers(3, 9))
    ints = (rng.random(n) < 0.6).astype(np.int8)
    cl = rng.integers(-4, 0, n).astype(float)
    cu = cl + rng.integers(2, 7, n)
    x0 = np.where(ints == 1, rng.integers(cl, cu + 1), rng.uniform(cl, cu))
    A = rng.integers(-4, 5, (m, n)).astype(float) * (rng.random((m, n)) < 0.6)
    act = A @ x0
    kind = rng.integers(0, 4, m)
    slack = rng.integers(0, 6, m).astype(float)
    rl = np.where(kind == 0, -INF, act - slack)
    ru = np.where(kind == 1, INF, act + slack)
    rl, ru = np.where(kind == 3, act, rl), np.where(kind == 3, act, ru)
    c = rng.integers(-5, 6, n).astype(float) * (rng.random(n) < 0.8)
    p = MILP(c=c, A=sp.csr_matrix(A), row_lower=rl, row_upper=ru, col_lower=cl, col_upper=cu,
             integrality=ints, offset=float(rng.integers(-3, 4)))
    fix = rng.random(n) < 0.4
    half = np.where(ints == 1, rng.integers(0, 2, n), rng.uniform(0.0, 1.5, n))
    lo = np.where(fix, x0, np.maximum(cl, np.floor(x0) - half))
    hi = np.where(fix, x0, np.minimum(cu, np.ceil(x0) + half))
    return p, lo, hi


@pytest.mark.parametrize("seed", range(60))
def test_compact_has_the_full_optimum(seed: int) -> None:
    p, lo, hi = random_problem(seed)
    image = MILPImage(p)
    image.set_col_bounds(np.arange(p.num_cols), lo, hi)
    full = image.applied()
    ref = reference(full)
    assert ref is not None  # x0 is inside the box
    comp = image.compact()
    assert comp.milp.num_cols <= p.num_cols and comp.milp.num_rows <= p.num_rows
    got = reference(comp.milp)
    assert got == pytest.approx(ref, abs=1e-7)
    res = get_backend("highs")(comp.milp, EXACT).solve()
    assert res.status is Status.OPTIMAL
    x = comp.expand(res.x)
    assert full.max_violation(x) <= 1e-6
    assert full.objective_value(x) == pytest.approx(ref, abs=1e-6)
    np.testing.assert_array_equal(comp.restrict(x), res.x)


def test_compaction_on_a_hand_example() -> None:
    # x0 fixed at 2; x1 in [0, 1]; x2 in [0, 5] integer.
    # row 0: x0 + x1 <= 10      -> activity <= 3: redundant, left out
    # row 1: x0 + x2 >= 4       -> x2 >= 2: kept, bounds shifted by the fixed x0
    # row 2: -inf <= x1 - x2 <= 1 with x1 - x2 <= 1 always: left out
    # x1 then has no row: cost 3 > 0 puts it at its lower bound 0.
    A = sp.csr_matrix(np.array([[1.0, 1.0, 0.0], [1.0, 0.0, 1.0], [0.0, 1.0, -1.0]]))
    p = MILP(c=np.array([1.0, 3.0, 2.0]), A=A, row_lower=np.array([-INF, 4.0, -INF]),
             row_upper=np.array([10.0, INF, 1.0]), col_lower=np.array([2.0, 0.0, 0.0]),
             col_upper=np.array([2.0, 1.0, 5.0]), integrality=np.array([0, 0, 1]))
    comp = MILPImage(p).compact()
    np.testing.assert_array_equal(comp.kept, [2])
    np.testing.assert_array_equal(comp.rows, [1])
    assert comp.milp.row_lower[0] == 2.0 and comp.milp.row_upper[0] == INF
    assert comp.milp.offset == 2.0            # c0 x0 = 2, c1 x1 = 0
    res = get_backend("highs")(comp.milp, EXACT).solve()
    np.testing.assert_allclose(comp.expand(res.x), [2.0, 0.0, 2.0])
    assert res.objective == pytest.approx(6.0)


def test_image_takes_the_writes_of_a_session() -> None:
    p, lo, hi = random_problem(3)
    image = MILPImage(p)
    rows, cols = p.A.nonzero()
    image.set_coefficients(rows[:2], cols[:2], np.array([7.0, -7.0]))
    image.set_row_bounds(np.array([0]), -INF, 100.0)
    image.set_objective(np.array([1]), np.array([9.0]))
    image.set_col_bounds(np.arange(p.num_cols), lo, hi)
    full = image.applied()
    assert full.A[rows[0], cols[0]] == 7.0 and full.A[rows[1], cols[1]] == -7.0
    assert full.row_upper[0] == 100.0 and full.c[1] == 9.0
    np.testing.assert_array_equal(full.col_lower, lo)
    missing = np.setdiff1d(np.arange(p.num_cols), cols[rows == 0])
    if missing.size:
        with pytest.raises(ValueError, match="sparsity pattern"):
            image.set_coefficients(np.array([0]), missing[:1], np.array([1.0]))
    assert MILPImage(p).applied().A.toarray().tolist() == p.A.toarray().tolist()


@pytest.mark.parametrize("name", BACKENDS)
def test_reload_matches_a_fresh_session(name: str) -> None:
    cls = get_backend(name)
    first, lo, hi = random_problem(5)
    session = cls(first, EXACT)
    session.solve()
    for seed in (7, 11, 19, 23):
        p, lo, hi = random_problem(seed)
        image = MILPImage(p)
        image.set_col_bounds(np.arange(p.num_cols), lo, hi)
        comp = image.compact().milp
        session.reload(comp)
        assert (session.num_rows, session.num_cols) == (comp.num_rows, comp.num_cols)
        got, fresh = session.solve(), cls(comp, EXACT).solve()
        assert got.status is fresh.status is Status.OPTIMAL, (seed, got.message)
        assert got.objective == pytest.approx(fresh.objective, abs=1e-7)
        assert comp.max_violation(got.x) <= 1e-6
    session.close()
    session.reload(first)
    assert session.solve().status is Status.ERROR  # a closed session stays closed
