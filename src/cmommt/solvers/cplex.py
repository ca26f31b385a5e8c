"""CPLEX backend (``cplex``), installed by the ``CPLEX`` extra.

The pip build of cplex is the Community Edition, limited to 1000 variables and 1000
constraints; larger models come back as ``Status.ERROR`` with a message saying so.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from cmommt.solvers.backends import register_backend
from cmommt.solvers.base import Backend
from cmommt.solvers.options import SolverOptions
from cmommt.solvers.results import NativeOutcome, Status


@register_backend
class CplexBackend(Backend):
    """MILP backend on CPLEX through one persistent ``cplex.Cplex`` object.

    Rows map to CPLEX senses: ``E`` (equal bounds), ``G``/``L`` (one finite bound) and
    ``R`` (both finite: rhs = lower, range = upper - lower).  Extra options are dotted
    parameter paths below ``Cplex.parameters``, e.g. ``"mip.tolerances.absmipgap"``.
    """

    name: ClassVar[str] = "cplex"
    supports_mip_start: ClassVar[bool] = True
    module_name: ClassVar[str] = "cplex"
    pip_extra: ClassVar[str | None] = "CPLEX"

    def _native_build(self) -> None:
        import cplex

        self._cx = cplex
        self._inf = cplex.infinity
        c = cplex.Cplex()
        self._c_obj = c
        self._set_streams(False)
        milp = self.milp
        self._is_mip = milp.num_integer > 0
        kwargs: dict[str, Any] = {}
        if self._is_mip:  # passing types makes CPLEX treat the problem as a MIP
            kwargs["types"] = "".join(np.where(milp.integrality != 0, "I", "C"))
        c.variables.add(obj=milp.c.tolist(), lb=self._clip(milp.col_lower).tolist(),
                        ub=self._clip(milp.col_upper).tolist(), **kwargs)
        A = milp.A
        ptr, ind, val = A.indptr, A.indices.tolist(), A.data.tolist()
        rows = [cplex.SparsePair(ind[ptr[i]:ptr[i + 1]], val[ptr[i]:ptr[i + 1]]) for i in range(milp.num_rows)]
        sense, rhs, rng = self._row_data(milp.row_lower, milp.row_upper)
        if rows:
            c.linear_constraints.add(lin_expr=rows, senses="".join(sense), rhs=rhs.tolist(),
                                     range_values=rng.tolist())

    def _set_streams(self, verbose: bool) -> None:
        c = self._c_obj
        out = sys.stderr if verbose else None
        c.set_log_stream(out)
        c.set_results_stream(out)
        c.set_warning_stream(out)
        c.set_error_stream(out)

    def _clip(self, v: np.ndarray) -> np.ndarray:
        return np.clip(np.asarray(v, dtype=float), -self._inf, self._inf)

    def _row_data(self, lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        lo_fin, up_fin = np.isfinite(lower), np.isfinite(upper)
        sense = np.full(lower.shape, "L", dtype="<U1")
        rhs = self._clip(upper)  # "L" with rhs = +inf is a free row
        sense[lo_fin & ~up_fin] = "G"
        both = lo_fin & up_fin
        sense[both] = np.where(lower[both] == upper[both], "E", "R")
        rhs = np.where(lo_fin, lower, rhs)
        rng = np.where(sense == "R", upper - np.where(both, lower, 0.0), 0.0)
        return sense, rhs, rng

    def _native_set_col_bounds(self, idx: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        ids = idx.tolist()
        self._c_obj.variables.set_lower_bounds(list(zip(ids, self._clip(lower).tolist())))
        self._c_obj.variables.set_upper_bounds(list(zip(ids, self._clip(upper).tolist())))

    def _native_set_row_bounds(self, idx: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        lc = self._c_obj.linear_constraints
        sense, rhs, rng = self._row_data(lower, upper)
        ids = idx.tolist()
        lc.set_senses(list(zip(ids, sense.tolist())))
        lc.set_rhs(list(zip(ids, rhs.tolist())))
        ranged = sense == "R"
        if ranged.any():
            lc.set_range_values(list(zip(idx[ranged].tolist(), rng[ranged].tolist())))

    def _native_set_objective(self, idx: np.ndarray, coeffs: np.ndarray) -> None:
        self._c_obj.objective.set_linear(list(zip(idx.tolist(), coeffs.tolist())))

    def _native_set_coefficients(self, rows: np.ndarray, cols: np.ndarray, values: np.ndarray) -> None:
        self._c_obj.linear_constraints.set_coefficients(
            list(zip(rows.tolist(), cols.tolist(), values.tolist())))

    def _native_params(self, opts: SolverOptions) -> Mapping[str, Any]:
        return {
            "timelimit": 1e75 if opts.time_limit is None else opts.time_limit,  # 1e75 is CPLEX's default
            "mip.tolerances.mipgap": opts.mip_rel_gap,
            "threads": opts.threads,
            "preprocessing.presolve": int(opts.presolve),
        }

    def _param(self, key: str) -> Any:
        node: Any = self._c_obj.parameters
        for part in key.split("."):
            node = getattr(node, part)
        if not hasattr(node, "set"):
            raise KeyError(f"{key!r} is a parameter group, not a parameter")
        return node

    def _native_get_param(self, key: str) -> Any:
        return self._param(key).get()

    def _native_set_param(self, key: str, value: Any) -> None:
        if isinstance(value, np.generic):
            value = value.item()
        self._param(key).set(value)

    def _error_message(self, exc: BaseException) -> str:
        text = super()._error_message(exc)
        if getattr(exc, "args", None) and "1016" in str(exc):
            text += (f" (model has {self.num_cols} variables and {self.num_rows} rows; the pip cplex "
                     "Community Edition is limited to 1000 of each: install a full CPLEX)")
        return text

    def _native_close(self) -> None:
        self._c_obj.end()

    def _native_solve(self, mip_start: np.ndarray | None, opts: SolverOptions) -> NativeOutcome:
        c, cx = self._c_obj, self._cx
        self._set_streams(opts.verbose)
        if mip_start is not None and self._is_mip:
            c.MIP_starts.add(cx.SparsePair(list(range(self.num_cols)), mip_start.tolist()),
                             c.MIP_starts.effort_level.auto)
        try:
            c.solve()
        finally:
            if mip_start is not None and self._is_mip:
                c.MIP_starts.delete()  # a start is for one call only
            self._set_streams(False)
        sol = c.solution
        S = sol.status
        st = sol.get_status()
        has_x = sol.get_solution_type() != sol.type.none and sol.is_primal_feasible()
        x = np.asarray(sol.get_values(), dtype=float) if has_x else None
        gap = None
        nodes = None
        if self._is_mip:
            nodes = int(sol.progress.get_num_nodes_processed())
            if x is not None:
                gap = float(sol.MIP.get_mip_relative_gap())
        elif x is not None:
            gap = 0.0
        text = sol.get_status_string()
        if st in (S.MIP_optimal, S.optimal_tolerance, S.optimal):
            return NativeOutcome(Status.OPTIMAL, x, gap, nodes)
        if st in (S.MIP_infeasible, S.infeasible):
            return NativeOutcome(Status.INFEASIBLE, node_count=nodes, message=text)
        if st in (S.MIP_unbounded, S.unbounded):
            return NativeOutcome(Status.UNBOUNDED, node_count=nodes, message=text)
        if st in (S.MIP_infeasible_or_unbounded, S.infeasible_or_unbounded):
            return NativeOutcome(Status.INFEASIBLE, inf_or_unbd=True, message=text)
        limits = (S.MIP_time_limit_feasible, S.MIP_time_limit_infeasible, S.abort_time_limit,
                  S.node_limit_feasible, S.node_limit_infeasible, S.MIP_dettime_limit_feasible,
                  S.MIP_dettime_limit_infeasible, S.abort_dettime_limit, S.abort_iteration_limit,
                  S.solution_limit, S.MIP_abort_feasible, S.MIP_abort_infeasible, S.abort_user)
        if st in limits:
            return NativeOutcome(Status.TIME_LIMIT, x, gap, nodes, message=f"stopped: {text}")
        return NativeOutcome(Status.ERROR, message=f"cplex: {text}")
