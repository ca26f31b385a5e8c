"""Gurobi backend (``gurobipy``), installed by the ``GUROBI`` extra.

The pip build of gurobipy carries a size-limited license (2000 variables and 2000
constraints); larger models come back as ``Status.ERROR`` with a message saying so.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from cmommt.solvers.backends import register_backend
from cmommt.solvers.base import Backend
from cmommt.solvers.options import SolverOptions
from cmommt.solvers.results import NativeOutcome, Status

_env: Any = None


def _shared_env() -> Any:
    """One silent Gurobi environment per process.

    Starting an environment checks the license and, unless ``OutputFlag`` is already 0,
    prints a license banner on standard output; sharing it also keeps model
    construction cheap.
    """
    global _env
    if _env is None:
        import gurobipy as gp

        env = gp.Env(empty=True)
        env.setParam("OutputFlag", 0)
        env.start()
        _env = env
    return _env


@register_backend
class GurobiBackend(Backend):
    """MILP backend on Gurobi through a persistent ``gurobipy.Model``.

    A row ``l <= a x <= u`` is one Gurobi constraint whose sense and right-hand side
    follow its bounds; a row with both bounds finite and distinct also has a second,
    ``>=``, constraint, created when first needed and disabled (rhs = -inf) after.
    """

    name: ClassVar[str] = "gurobi"
    supports_mip_start: ClassVar[bool] = True
    module_name: ClassVar[str] = "gurobipy"
    pip_extra: ClassVar[str | None] = "GUROBI"

    def _native_build(self) -> None:
        import gurobipy as gp
        from gurobipy import GRB

        self._gp, self._GRB = gp, GRB
        milp = self.milp
        m = gp.Model(env=_shared_env())
        self._m = m
        vtype = np.where(milp.integrality != 0, GRB.INTEGER, GRB.CONTINUOUS)
        self._x = m.addMVar(milp.num_cols, lb=self._clip(milp.col_lower), ub=self._clip(milp.col_upper),
                            obj=milp.c, vtype=vtype)
        self._vars = self._x.tolist()
        sense, rhs, ranged = self._primary(milp.row_lower, milp.row_upper)
        self._cons = m.addMConstr(milp.A, self._x, sense, rhs).tolist() if milp.num_rows else []
        self._second: dict[int, Any] = {}
        rows = np.flatnonzero(ranged)
        self._add_second(rows, milp.row_lower[rows])
        self._start_set = False
        m.update()

    def _clip(self, v: np.ndarray) -> np.ndarray:
        inf = self._GRB.INFINITY
        return np.clip(np.asarray(v, dtype=float), -inf, inf)

    def _primary(self, lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sense and rhs of each row's primary constraint, and which rows need a second one."""
        lo_fin, up_fin = np.isfinite(lower), np.isfinite(upper)
        eq = lo_fin & up_fin & (lower == upper)
        only_lo = lo_fin & ~up_fin
        sense = np.full(lower.shape, "<", dtype="<U1")
        sense[eq] = "="
        sense[only_lo] = ">"
        rhs = np.where(only_lo | eq, lower, upper)
        return sense, self._clip(rhs), lo_fin & up_fin & ~eq

    def _add_second(self, rows: np.ndarray, lower: np.ndarray) -> None:
        """Add ``A[rows] x >= lower`` (one value per row) as the rows' second constraints."""
        if rows.size == 0:
            return
        new = self._m.addMConstr(self.matrix[rows], self._x, ">", lower).tolist()
        self._second.update(zip(rows.tolist(), new))

    def _native_set_col_bounds(self, idx: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        vars_ = [self._vars[j] for j in idx.tolist()]
        self._m.setAttr("LB", vars_, self._clip(lower).tolist())
        self._m.setAttr("UB", vars_, self._clip(upper).tolist())

    def _native_set_row_bounds(self, idx: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        m = self._m
        sense, rhs, ranged = self._primary(lower, upper)
        cons = [self._cons[i] for i in idx.tolist()]
        m.setAttr("Sense", cons, sense.tolist())
        m.setAttr("RHS", cons, rhs.tolist())
        have = np.array([i in self._second for i in idx.tolist()], dtype=bool)
        update = ranged & have
        if update.any():
            m.setAttr("RHS", [self._second[i] for i in idx[update].tolist()], lower[update].tolist())
        self._add_second(idx[ranged & ~have], lower[ranged & ~have])
        drop = ~ranged & have
        if drop.any():  # keep the constraint for later reuse, but make it vacuous
            m.setAttr("RHS", [self._second[i] for i in idx[drop].tolist()],
                      [-self._GRB.INFINITY] * int(drop.sum()))

    def _native_set_objective(self, idx: np.ndarray, coeffs: np.ndarray) -> None:
        self._m.setAttr("Obj", [self._vars[j] for j in idx.tolist()], coeffs.tolist())

    def _native_set_coefficients(self, rows: np.ndarray, cols: np.ndarray, values: np.ndarray) -> None:
        m, cons, vars_, second = self._m, self._cons, self._vars, self._second
        for i, j, v in zip(rows.tolist(), cols.tolist(), values.tolist()):
            m.chgCoeff(cons[i], vars_[j], v)
            if i in second:  # the >= half of a ranged row carries the same coefficients
                m.chgCoeff(second[i], vars_[j], v)

    def _native_params(self, opts: SolverOptions) -> Mapping[str, Any]:
        return {
            "OutputFlag": int(opts.verbose),
            "TimeLimit": self._GRB.INFINITY if opts.time_limit is None else opts.time_limit,
            "MIPGap": opts.mip_rel_gap,
            "Threads": opts.threads,
            "Presolve": -1 if opts.presolve else 0,
        }

    def _native_get_param(self, key: str) -> Any:
        return self._m.getParamInfo(key)[2]

    def _native_set_param(self, key: str, value: Any) -> None:
        if isinstance(value, np.generic):
            value = value.item()
        self._m.setParam(key, value)

    def _error_message(self, exc: BaseException) -> str:
        text = super()._error_message(exc)
        if getattr(exc, "errno", None) == 10010 or "size-limited" in str(exc):
            text += (f" (model has {self.num_cols} variables and {self.num_rows} rows; the pip gurobipy "
                     "license is limited to 2000 of each: install a full Gurobi license)")
        return text

    def _incumbent(self, is_mip: bool) -> tuple[np.ndarray | None, float | None]:
        # X and MIPGap exist only with a solution (and MIPGap only for MIPs).
        if self._m.SolCount == 0:
            return None, None
        return np.asarray(self._x.X, dtype=float), float(self._m.MIPGap) if is_mip else 0.0

    def _native_close(self) -> None:
        self._m.dispose()

    def _native_solve(self, mip_start: np.ndarray | None, opts: SolverOptions) -> NativeOutcome:
        m, GRB = self._m, self._GRB
        if mip_start is not None:
            self._x.Start = mip_start  # type: ignore[assignment]  # MVar takes an array
            self._start_set = True
        elif self._start_set:  # a start is for one call only
            self._x.Start = np.full(self.num_cols, GRB.UNDEFINED)  # type: ignore[assignment]
            self._start_set = False
        m.optimize()
        st = m.Status
        is_mip = bool(m.IsMIP)
        nodes = int(m.NodeCount) if is_mip else None
        if st == GRB.OPTIMAL:
            x, gap = self._incumbent(is_mip)
            return NativeOutcome(Status.OPTIMAL, x, gap, nodes)
        if st == GRB.INFEASIBLE:
            return NativeOutcome(Status.INFEASIBLE, node_count=nodes, message="infeasible")
        if st == GRB.UNBOUNDED:
            return NativeOutcome(Status.UNBOUNDED, node_count=nodes, message="unbounded")
        if st == GRB.INF_OR_UNBD:
            return NativeOutcome(Status.INFEASIBLE, inf_or_unbd=True, message="infeasible or unbounded")
        limits = {GRB.TIME_LIMIT: "time limit", GRB.NODE_LIMIT: "node limit", GRB.ITERATION_LIMIT: "iteration limit",
                  GRB.SOLUTION_LIMIT: "solution limit", GRB.WORK_LIMIT: "work limit",
                  GRB.USER_OBJ_LIMIT: "objective limit", GRB.INTERRUPTED: "interrupted",
                  GRB.SUBOPTIMAL: "suboptimal (numerical trouble)"}
        if st in limits:
            x, gap = self._incumbent(is_mip)
            return NativeOutcome(Status.TIME_LIMIT, x, gap, nodes, message=f"stopped: {limits[st]}")
        return NativeOutcome(Status.ERROR, message=f"gurobi: status code {st}")
