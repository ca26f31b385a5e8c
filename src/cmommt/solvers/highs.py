"""HiGHS backend (``highspy``), the default: open source and a core dependency."""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import replace
from typing import Any, ClassVar

import numpy as np

from cmommt.solvers.backends import register_backend
from cmommt.solvers.base import Backend
from cmommt.solvers.options import SolverOptions
from cmommt.solvers.results import NativeOutcome, Status
from cmommt.solvers.stdout import _flush_c_stdio

_banner_guarded = False
_scheduler_threads: int | None = None  # thread count HiGHS's process-wide scheduler was started with


@contextmanager
def _stdout_discarded(active: bool) -> Iterator[None]:
    """Point descriptor 1 at ``/dev/null`` for the block (the banner is noise on both streams)."""
    if not active:
        yield
        return
    try:
        sys.stdout.flush()
        saved, null = os.dup(1), os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 1)
    except (OSError, ValueError):  # pragma: no cover - no usable fd 1
        yield
        return
    try:
        yield
    finally:
        _flush_c_stdio()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)


def _new_highs() -> Any:
    """A silent ``highspy.Highs``.

    HiGHS prints its banner on standard output while the first ``Highs`` object of the
    process is constructed, before any option can be set, so that construction runs
    with descriptor 1 pointed at ``/dev/null`` (``cmommt solve`` reserves standard output
    for JSON, and ``cmommt run`` summaries should not carry a licence banner).
    """
    global _banner_guarded
    with _stdout_discarded(not _banner_guarded):
        import highspy

        h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        h.setOptionValue("log_to_console", False)
        _banner_guarded = True
    return h


@register_backend
class HighsBackend(Backend):
    """MILP backend on HiGHS through a persistent ``highspy.Highs`` object."""

    name: ClassVar[str] = "highs"
    supports_mip_start: ClassVar[bool] = True
    module_name: ClassVar[str] = "highspy"
    pip_extra: ClassVar[str | None] = None

    def _native_build(self) -> None:
        import highspy

        self._hs = highspy
        self._h = _new_highs()
        self._pass_model()

    def _pass_model(self) -> None:
        highspy = self._hs
        milp = self.milp
        A = milp.A
        status = self._h.passModel(
            milp.num_cols, milp.num_rows, int(A.nnz),
            int(highspy.MatrixFormat.kRowwise), int(highspy.ObjSense.kMinimize), 0.0,
            milp.c, milp.col_lower, milp.col_upper, milp.row_lower, milp.row_upper,
            A.indptr.astype(np.int32), A.indices.astype(np.int32), A.data.astype(float),
            milp.integrality.astype(np.int32),
        )
        self._check(status, "passModel")

    def _native_reload(self) -> bool:
        # The same Highs object takes the new model; its options stay set.
        self._pass_model()
        return True

    def _check(self, status: Any, what: str) -> None:
        if status == self._hs.HighsStatus.kError:
            raise RuntimeError(f"HiGHS {what} returned an error")

    def _native_set_col_bounds(self, idx: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        self._check(self._h.changeColsBounds(idx.size, idx.astype(np.int32), lower, upper), "changeColsBounds")

    def _native_set_row_bounds(self, idx: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        self._check(self._h.changeRowsBounds(idx.size, idx.astype(np.int32), lower, upper), "changeRowsBounds")

    def _native_set_objective(self, idx: np.ndarray, coeffs: np.ndarray) -> None:
        self._check(self._h.changeColsCost(idx.size, idx.astype(np.int32), coeffs), "changeColsCost")

    def _native_set_coefficients(self, rows: np.ndarray, cols: np.ndarray, values: np.ndarray) -> None:
        change = self._h.changeCoeff  # one entry per call: highspy has no batch form
        failed = [st for st in map(change, rows.tolist(), cols.tolist(), values.tolist())
                  if st == self._hs.HighsStatus.kError]
        if failed:
            raise RuntimeError(f"HiGHS changeCoeff returned an error ({len(failed)} entries)")

    def _native_params(self, opts: SolverOptions) -> Mapping[str, Any]:
        return {
            # Logging goes to the console only when verbose, and solve() then has fd 1 on stderr.
            "output_flag": opts.verbose,
            "log_to_console": opts.verbose,
            "time_limit": np.inf if opts.time_limit is None else opts.time_limit,
            "mip_rel_gap": opts.mip_rel_gap,
            "threads": opts.threads,
            "presolve": "on" if opts.presolve else "off",
        }

    def tuned_params(self, profile: str = "general") -> Mapping[str, Any]:
        """Settings measured best on the CMOMMT models, per profile.

        ``"general"`` (``docs/results/bench_solve.md``), the same at every size measured (1 to
        5 robots, up to 10 targets, N = 3 and 5): the feasibility-jump heuristic that HiGHS
        runs before the root LP costs about as much as the rest of a call on these models and
        finds nothing the root does not; the RINS and RENS sub-MIPs and the restart after the
        root make the slowest calls (a handful of binaries is left after presolve, which
        branching settles faster).  ``"one-robot"`` (``docs/mpc_coop.md``): on ``mpc-coop``'s
        one-robot calls HiGHS spends most of a hard call in primal heuristics that rarely
        pay, so all of them, the feasibility jump and the restart are off.
        """
        if profile == "one-robot":
            return {"mip_heuristic_effort": 0.0, "mip_heuristic_run_feasibility_jump": False,
                    "mip_allow_restart": False}
        return {"mip_heuristic_run_feasibility_jump": False, "mip_heuristic_run_rins": False,
                "mip_heuristic_run_rens": False, "mip_allow_restart": False}

    def _native_get_param(self, key: str) -> Any:
        got = self._h.getOptionValue(key)
        if isinstance(got, tuple):  # highspy >= 1.8 returns (status, value)
            status, value = got
            self._check(status, f"getOptionValue({key!r})")
            return value
        return got

    def _native_set_param(self, key: str, value: Any) -> None:
        if isinstance(value, np.generic):
            value = value.item()
        self._check(self._h.setOptionValue(key, value), f"setOptionValue({key!r})")

    def _native_close(self) -> None:
        self._h.clear()

    def _native_solve(self, mip_start: np.ndarray | None, opts: SolverOptions) -> NativeOutcome:
        if mip_start is None:
            return self._solve_once(None)
        t0 = time.perf_counter()
        out = self._solve_once(mip_start)
        # HiGHS 1.16 can accept a start, find the optimum in the presolved space, report its
        # objective, and yet hand back the start's original-space values unchanged (see
        # docs/results/bench_solve.md, "MIP starts with HiGHS").  The stored start would also
        # be used again by later calls of this session.  So: drop it from the session, and
        # if the returned point does not have the reported objective, solve again without.
        reported = float(self._h.getInfo().objective_function_value)
        self._h.clearSolver()
        if out.x is None or abs(float(self._c @ out.x) - reported) <= 1e-6 * max(1.0, abs(reported)):
            return out
        if opts.time_limit is not None:
            left = opts.time_limit - (time.perf_counter() - t0)
            if left <= 0:
                return NativeOutcome(Status.TIME_LIMIT, out.x, None, out.node_count,
                                     message="MIP start returned unimproved; no time left")
            self._native_set_param("time_limit", float(left))
        try:
            again = self._solve_once(None)
        finally:
            if opts.time_limit is not None:
                self._native_set_param("time_limit", float(opts.time_limit))
        if again.x is None and again.status is Status.TIME_LIMIT:
            return replace(again, x=out.x)  # the start is feasible: the best plan known
        return again

    def _solve_once(self, mip_start: np.ndarray | None) -> NativeOutcome:
        h, hs = self._h, self._hs
        if mip_start is not None:
            sol = hs.HighsSolution()
            sol.col_value = list(mip_start)
            sol.value_valid = True
            self._check(h.setSolution(sol), "setSolution")
        global _scheduler_threads
        threads = int(self._native_get_param("threads"))
        if _scheduler_threads is not None and threads != _scheduler_threads:
            # HiGHS starts one scheduler per process and refuses a different thread count
            # afterwards; restart it (safe: solves in one process are sequential here).
            h.resetThreadScheduler(True)
        _scheduler_threads = threads
        self._check(h.run(), "run")
        ms = h.getModelStatus()
        info = h.getInfo()
        M = hs.HighsModelStatus
        is_mip = self.milp.num_integer > 0
        has_x = int(info.primal_solution_status) == 2  # kSolutionStatusFeasible
        x = np.array(h.getSolution().col_value, dtype=float) if has_x else None
        gap = (float(info.mip_gap) if is_mip else 0.0) if has_x else None
        nodes = int(info.mip_node_count) if is_mip and info.mip_node_count >= 0 else None
        text = h.modelStatusToString(ms)
        if ms == M.kModelEmpty:  # no columns: the empty point, if every row admits 0
            ok = bool(np.all(self._row_lower <= 0.0) and np.all(self._row_upper >= 0.0))
            return NativeOutcome(Status.OPTIMAL, np.zeros(0), 0.0, 0) if ok else \
                NativeOutcome(Status.INFEASIBLE, message="empty model with an infeasible row")
        if ms == M.kOptimal:
            return NativeOutcome(Status.OPTIMAL, x, gap, nodes)
        if ms == M.kInfeasible:
            return NativeOutcome(Status.INFEASIBLE, node_count=nodes, message=text)
        if ms == M.kUnbounded:
            return NativeOutcome(Status.UNBOUNDED, node_count=nodes, message=text)
        if ms == M.kUnboundedOrInfeasible:
            return NativeOutcome(Status.INFEASIBLE, inf_or_unbd=True, message=text)
        limits = (M.kTimeLimit, M.kIterationLimit, M.kSolutionLimit, M.kInterrupt,
                  M.kObjectiveBound, M.kObjectiveTarget)
        if ms in limits:
            return NativeOutcome(Status.TIME_LIMIT, x, gap, nodes, message=f"stopped: {text}")
        return NativeOutcome(Status.ERROR, message=f"highs: {text}")
