"""Reference solves for the MLD tests: scipy's own HiGHS wrappers, independent of cmommt.solvers."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.optimize import Bounds, LinearConstraint, linprog, milp

from cmommt.solvers.milp import MILP


def solve_scipy_milp(problem: MILP, time_limit: float = 60.0) -> tuple[float, np.ndarray | None]:
    """Optimum of ``problem`` by :func:`scipy.optimize.milp`; ``(inf, None)`` if infeasible."""
    res = milp(
        problem.c,
        constraints=[LinearConstraint(problem.A, problem.row_lower, problem.row_upper)],
        bounds=Bounds(problem.col_lower, problem.col_upper),
        integrality=problem.integrality,
        options={"time_limit": time_limit, "mip_rel_gap": 1e-9},
    )
    if res.status == 2:  # infeasible
        return np.inf, None
    if res.status != 0:
        raise RuntimeError(f"scipy milp failed: {res.message}")
    return float(res.fun) + problem.offset, np.asarray(res.x)


def solve_lp_with_fixed(problem: MILP, fixed: dict[int, float]) -> float:
    """LP relaxation of ``problem`` with columns ``fixed`` pinned, by :func:`linprog`."""
    lo = problem.col_lower.copy()
    hi = problem.col_upper.copy()
    for j, v in fixed.items():
        lo[j] = hi[j] = v
    A = problem.A
    rl, ru = problem.row_lower, problem.row_upper
    eq = rl == ru
    ub_hi = ~eq & np.isfinite(ru)
    ub_lo = ~eq & np.isfinite(rl)
    A_ub = sp.vstack([A[ub_hi], -A[ub_lo]], format="csr")
    b_ub = np.concatenate([ru[ub_hi], -rl[ub_lo]])
    res = linprog(
        problem.c, A_ub=A_ub, b_ub=b_ub, A_eq=A[eq], b_eq=rl[eq],
        bounds=np.column_stack([lo, hi]), method="highs",
    )
    if res.status == 2:
        return np.inf
    if res.status != 0:
        raise RuntimeError(f"linprog failed: {res.message}")
    return float(res.fun) + problem.offset


def solve_state(model, session, robots, targets, mip_start=None):
    """Write a measured state into ``session``, solve, decode: ``(plan or None, result)``.

    The tests' own short form of :meth:`cmommt.planning.Planner.plan` for a model and a
    session they built themselves (custom options, a fresh session per case).
    """
    model.write_state(session, robots, targets)
    result = session.solve(mip_start=mip_start)
    return (model.decode(result.x) if result.x is not None else None), result
