"""SCIP backend (``pyscipopt``), installed by the ``SCIP`` extra."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from cmommt.solvers.backends import register_backend
from cmommt.solvers.base import Backend
from cmommt.solvers.options import SolverOptions
from cmommt.solvers.results import NativeOutcome, Status

_OPTIMAL = {"optimal", "gaplimit"}  # gaplimit: stopped at limits/gap == mip_rel_gap, as others report optimal
_LIMITS = {"timelimit", "nodelimit", "totalnodelimit", "stallnodelimit", "sollimit", "bestsollimit",
           "restartlimit", "primallimit", "duallimit"}


@register_backend
class ScipBackend(Backend):
    """MILP backend on SCIP through one persistent ``pyscipopt.Model``.

    SCIP refuses problem changes once it has transformed the problem for a solve, so
    every update first returns the model to the problem stage with ``freeTransform``
    (which keeps the original model, so nothing is rebuilt).
    """

    name: ClassVar[str] = "scip"
    supports_mip_start: ClassVar[bool] = True
    module_name: ClassVar[str] = "pyscipopt"
    pip_extra: ClassVar[str | None] = "SCIP"

    def _native_build(self) -> None:
        import pyscipopt
        from pyscipopt.scip import Expr, ExprCons, Term

        self._Expr, self._Term = Expr, Term
        m = pyscipopt.Model()
        m.hideOutput(True)
        self._m = m
        self._inf = m.infinity()
        milp = self.milp
        vtypes = np.where(milp.integrality != 0, "I", "C")
        self._vars = [
            m.addVar(name=f"x{j}", vtype=vtypes[j], lb=self._lb(milp.col_lower[j]),
                     ub=self._ub(milp.col_upper[j]), obj=float(milp.c[j]))
            for j in range(milp.num_cols)
        ]
        A = milp.A
        ptr, ind, val = A.indptr, A.indices, A.data
        vars_ = self._vars
        conss = []
        for i in range(milp.num_rows):
            lo, hi = ptr[i], ptr[i + 1]
            expr = Expr({Term(vars_[j]): float(a) for j, a in zip(ind[lo:hi], val[lo:hi])})
            cons = ExprCons(expr, lhs=self._clip(milp.row_lower[i]), rhs=self._clip(milp.row_upper[i]))
            conss.append(m.addCons(cons, name=f"r{i}"))
        self._conss = conss
        self._transformed = False

    def _clip(self, v: float) -> float:
        return float(np.clip(v, -self._inf, self._inf))

    @staticmethod
    def _lb(v: float) -> float | None:
        return None if v == -np.inf else float(v)

    @staticmethod
    def _ub(v: float) -> float | None:
        return None if v == np.inf else float(v)

    def _to_problem_stage(self) -> None:
        if self._transformed:
            self._m.freeTransform()
            self._transformed = False

    def _native_set_col_bounds(self, idx: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        self._to_problem_stage()
        m, vars_ = self._m, self._vars
        for j, lo, up in zip(idx.tolist(), lower.tolist(), upper.tolist()):
            # Widen first so SCIP never sees an intermediate lb > ub.
            m.chgVarLb(vars_[j], None)
            m.chgVarUb(vars_[j], self._ub(up))
            m.chgVarLb(vars_[j], self._lb(lo))

    def _native_set_row_bounds(self, idx: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        self._to_problem_stage()
        m, conss = self._m, self._conss
        for i, lo, up in zip(idx.tolist(), lower.tolist(), upper.tolist()):
            m.chgLhs(conss[i], -self._inf)
            m.chgRhs(conss[i], self._clip(up))
            m.chgLhs(conss[i], self._clip(lo))

    def _native_set_objective(self, idx: np.ndarray, coeffs: np.ndarray) -> None:
        self._to_problem_stage()
        Term, vars_ = self._Term, self._vars
        # clear=False changes only these coefficients (zeros included).
        self._m.setObjective(self._Expr({Term(vars_[j]): c for j, c in zip(idx.tolist(), coeffs.tolist())}),
                             "minimize", clear=False)

    def _native_set_coefficients(self, rows: np.ndarray, cols: np.ndarray, values: np.ndarray) -> None:
        self._to_problem_stage()
        m, conss, vars_ = self._m, self._conss, self._vars
        for i, j, v in zip(rows.tolist(), cols.tolist(), values.tolist()):
            m.chgCoefLinear(conss[i], vars_[j], v)

    def _native_params(self, opts: SolverOptions) -> Mapping[str, Any]:
        rounds = -1 if opts.presolve else 0
        return {
            "limits/time": self._inf if opts.time_limit is None else opts.time_limit,
            "limits/gap": opts.mip_rel_gap,
            "lp/threads": opts.threads,
            "presolving/maxrounds": rounds,
            "presolving/maxrestarts": rounds,
            "display/verblevel": 4 if opts.verbose else 0,
        }

    def _native_get_param(self, key: str) -> Any:
        return self._m.getParam(key)

    def _native_set_param(self, key: str, value: Any) -> None:
        if isinstance(value, np.generic):
            value = value.item()
        self._m.setParam(key, value)

    def _native_close(self) -> None:
        self._m.freeProb()

    def _native_solve(self, mip_start: np.ndarray | None, opts: SolverOptions) -> NativeOutcome:
        m = self._m
        self._to_problem_stage()
        if mip_start is not None:
            sol = m.createSol()
            for v, val in zip(self._vars, mip_start.tolist()):
                m.setSolVal(sol, v, val)
            m.addSol(sol, free=True)
        m.hideOutput(not opts.verbose)
        try:
            self._transformed = True
            m.optimize()
        finally:
            m.hideOutput(True)
        status = m.getStatus()
        is_mip = self.milp.num_integer > 0
        x = None
        if m.getNSols() > 0:
            best = m.getBestSol()
            x = np.array([m.getSolVal(best, v) for v in self._vars], dtype=float)
        gap = (float(m.getGap()) if is_mip else 0.0) if x is not None else None
        nodes = int(m.getNTotalNodes()) if is_mip else None
        if status in _OPTIMAL:
            return NativeOutcome(Status.OPTIMAL, x, gap, nodes)
        if status == "infeasible":
            return NativeOutcome(Status.INFEASIBLE, node_count=nodes, message=status)
        if status == "unbounded":
            return NativeOutcome(Status.UNBOUNDED, node_count=nodes, message=status)
        if status == "inforunbd":
            return NativeOutcome(Status.INFEASIBLE, inf_or_unbd=True, message=status)
        if status in _LIMITS:
            return NativeOutcome(Status.TIME_LIMIT, x, gap, nodes, message=f"stopped: {status}")
        return NativeOutcome(Status.ERROR, message=f"scip: status {status}")
