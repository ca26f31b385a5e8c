"""Constrained finite-time optimal control (CFTOC) of an MLD system as one sparse MILP.

This is eq. (19) of the seed paper::

    min  |P x(N)| + sum_{k=0}^{N-1} |Q1 u(k)| + |Q2 delta(k)| + |Q3 z(k)| + |Q4 x(k)|   (19a)
    s.t. (1a) for k = 0..N-1, (1c) for k = 0..N-1, simple bounds on x(1..N), u, z,
         x(0) = measured state,

with ``|.|`` the 1-norm.  :func:`build_cftoc` transcribes it once; a new measured state is
then written as column bounds of ``x(0)`` only (:meth:`CFTOCProblem.with_initial_state`,
:meth:`CFTOCProblem.write_initial_state`), so a live solver model never has to be rebuilt.

Transcription choices
---------------------
* Decision variables are laid out stage by stage: ``x(0), u(0), delta(0), z(0), x(1), ...,
  x(N)`` [, ``delta(N), z(N)``], followed by the epigraph variables of the 1-norm terms.
  The output ``y`` (19c) is not a decision variable; :meth:`CFTOCProblem.decode` evaluates it.
* ``|Q v|`` is written per row ``i`` of ``Q``.  If the simple bounds of ``v`` prove
  ``Q_i v >= 0`` (for example ``Q`` diagonal and ``v >= 0``, as for binaries) the row is
  a plain linear cost ``Q_i v``; if they prove ``Q_i v <= 0`` it is ``-Q_i v``; otherwise an
  epigraph variable ``t_i >= +-Q_i v`` with cost ``t_i`` is introduced.  For a diagonal
  ``Q`` the epigraph rows are ``t_i >= +-v_i`` with cost ``|Q_ii| t_i`` (better scaled).
  This saves one variable and two rows per nonnegative cost component.
* Rows of (1c) that involve ``x`` only (zero rows of ``E1``, ``E2``, ``E3``) are dropped at
  ``k = 0`` by default: once ``x(0)`` is fixed they are constants that either hold or make the
  problem infeasible for a reason no input can change (``drop_fixed_initial_rows``).
* Optional terminal stage (``terminal_stage=True``): variables ``delta(N)``, ``z(N)``, the rows
  of (1c) at ``k = N`` that do not involve ``u`` (zero rows of ``E1``), and the costs
  ``|Q2 delta(N)| + |Q3 z(N)|``.  The CMOMMT cost (18) sums ``s`` and ``h`` up to ``k = N``
  and needs this.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike
import scipy.sparse as sp

from cmommt.solvers.milp import MILP
from cmommt.mld.system import MLDSystem

__all__ = ["CFTOCProblem", "CFTOCSolution", "ColBoundSession", "build_cftoc"]


class ColBoundSession(Protocol):
    """What :meth:`CFTOCProblem.write_initial_state` needs from a live solver session."""

    def set_col_bounds(self, idx: Any, lo: Any, hi: Any) -> None: ...


@dataclass(frozen=True, eq=False)
class CFTOCSolution:
    """Trajectories decoded from a MILP solution vector.

    Attributes
    ----------
    x : (N+1, n_x) array
        States ``x(0..N)``.
    u : (N, n_u) array
        Inputs ``u(0..N-1)``.
    delta : (N or N+1, r_b) array
        Binary auxiliaries (rounded to 0/1); ``N+1`` rows with a terminal stage.
    z : (N or N+1, r_c) array
        Continuous auxiliaries.
    y : (N, p) array
        Outputs ``y(0..N-1)`` by (1b).
    objective : float
        Objective (19a) of the solution vector.
    """

    x: np.ndarray
    u: np.ndarray
    delta: np.ndarray
    z: np.ndarray
    y: np.ndarray
    objective: float


@dataclass(frozen=True, eq=False)
class CFTOCProblem:
    """A CFTOC problem (19) transcribed into one MILP, with its index maps.

    Attributes
    ----------
    system : MLDSystem
        The system transcribed.
    horizon : int
        Prediction horizon ``N``.
    milp : MILP
        The MILP.  Its ``x(0)`` columns carry the system's state bounds (``x(0)`` free
        within them); fix them with :meth:`with_initial_state` or
        :meth:`write_initial_state`.
    x_idx : (N+1, n_x) int array
        ``x_idx[k]`` are the MILP columns of ``x(k)``.
    u_idx : (N, n_u) int array
        Columns of ``u(k)``.
    delta_idx : (N or N+1, r_b) int array
        Columns of ``delta(k)`` (``N+1`` rows with a terminal stage).
    z_idx : (N or N+1, r_c) int array
        Columns of ``z(k)``.
    epigraph_idx : int array
        Columns of the epigraph variables of the 1-norm cost terms.
    terminal_stage : bool
        Whether ``delta(N)``, ``z(N)`` and the input-free rows of (1c) at ``k = N`` exist.
    ineq_idx : (N or N+1, q) int array
        ``ineq_idx[k, i]`` is the MILP row of row ``i`` of (1c) at stage ``k``, or -1 where
        that row is not transcribed (dropped at ``k = 0`` or ``k = N``).
    """

    system: MLDSystem
    horizon: int
    milp: MILP
    x_idx: np.ndarray
    u_idx: np.ndarray
    delta_idx: np.ndarray
    z_idx: np.ndarray
    epigraph_idx: np.ndarray
    terminal_stage: bool
    ineq_idx: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 0), np.int64))

    @property
    def initial_state_columns(self) -> np.ndarray:
        """MILP columns of ``x(0)``; a new measured state is written into their bounds."""
        return self.x_idx[0]

    def _x0(self, x0: np.ndarray) -> np.ndarray:
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (self.system.n_x,):
            raise ValueError(f"x0 has length {x0.shape[0]}, expected {self.system.n_x}")
        if not np.all(np.isfinite(x0)):
            raise ValueError("x0 must be finite")
        return x0

    def with_initial_state(self, x0: np.ndarray) -> MILP:
        """A copy of :attr:`milp` with ``x(0)`` fixed to ``x0`` (the original is unchanged)."""
        x0 = self._x0(x0)
        lo = self.milp.col_lower.copy()
        hi = self.milp.col_upper.copy()
        lo[self.initial_state_columns] = x0
        hi[self.initial_state_columns] = x0
        return dataclasses.replace(self.milp, col_lower=lo, col_upper=hi)

    def write_initial_state(self, session: ColBoundSession, x0: np.ndarray) -> None:
        """Fix ``x(0) = x0`` in a live solver session by its column bounds only."""
        x0 = self._x0(x0)
        session.set_col_bounds(self.initial_state_columns, x0, x0)

    def decode(self, solution: np.ndarray) -> CFTOCSolution:
        """Split a MILP solution vector into state, input and auxiliary trajectories."""
        sol = np.asarray(solution, dtype=float).reshape(-1)
        if sol.shape != (self.milp.num_cols,):
            raise ValueError(f"solution has length {sol.shape[0]}, expected {self.milp.num_cols}")
        sysm = self.system
        x = sol[self.x_idx]
        u = sol[self.u_idx]
        delta = np.round(sol[self.delta_idx]) + 0.0  # + 0.0 turns -0.0 into 0.0
        z = sol[self.z_idx]
        x_int = sysm.x_binary
        x[:, x_int] = np.round(x[:, x_int])
        u[:, sysm.u_binary] = np.round(u[:, sysm.u_binary])
        N = self.horizon
        y = np.stack([sysm.output(x[k], u[k], delta[k], z[k]) for k in range(N)]) if sysm.p \
            else np.zeros((N, 0))
        return CFTOCSolution(x=x, u=u, delta=delta, z=z, y=y,
                             objective=self.milp.objective_value(sol))


# --------------------------------------------------------------------------- builder
class _Builder:
    """Accumulates COO triplets and row bounds; one instance per transcription."""

    def __init__(self, names: bool) -> None:
        self.with_names = names
        self.rows: list[np.ndarray] = []
        self.cols: list[np.ndarray] = []
        self.vals: list[np.ndarray] = []
        self.lower: list[np.ndarray] = []
        self.upper: list[np.ndarray] = []
        self.names: list[str] = []
        self.m = 0

    def add(self, block: sp.spmatrix, col_map: np.ndarray, lower: np.ndarray,
            upper: np.ndarray, name: str) -> None:
        coo = sp.coo_matrix(block)
        self.rows.append(coo.row.astype(np.int64) + self.m)
        self.cols.append(np.asarray(col_map, dtype=np.int64)[coo.col])
        self.vals.append(coo.data.astype(float))
        self.lower.append(np.broadcast_to(np.asarray(lower, float), (block.shape[0],)))
        self.upper.append(np.broadcast_to(np.asarray(upper, float), (block.shape[0],)))
        if self.with_names:
            self.names.extend(f"{name}[{i}]" for i in range(block.shape[0]))
        self.m += block.shape[0]

    def matrix(self, n: int) -> sp.csr_matrix:
        if not self.rows:
            return sp.csr_matrix((0, n))
        return sp.csr_matrix(
            (np.concatenate(self.vals), (np.concatenate(self.rows), np.concatenate(self.cols))),
            shape=(self.m, n),
        )


def _cost_matrix(name: str, Q: object, width: int) -> sp.csr_matrix | None:
    if Q is None:
        return None
    mat = sp.csr_matrix(Q, dtype=float) if sp.issparse(Q) else sp.csr_matrix(
        np.atleast_2d(np.asarray(Q, dtype=float)))
    if mat.shape[1] != width:
        raise ValueError(f"cost matrix {name} has {mat.shape[1]} columns, expected {width}")
    if not np.all(np.isfinite(mat.data)):
        raise ValueError(f"cost matrix {name} contains non-finite entries")
    mat.eliminate_zeros()
    return mat if mat.nnz else None


def _is_diagonal(Q: sp.csr_matrix) -> bool:
    coo = Q.tocoo()
    return Q.shape[0] == Q.shape[1] and bool(np.all(coo.row == coo.col))


def build_cftoc(
    system: MLDSystem,
    horizon: int,
    *,
    P: object = None,
    Q1: object = None,
    Q2: object = None,
    Q3: object = None,
    Q4: object = None,
    terminal_stage: bool = False,
    drop_fixed_initial_rows: bool = True,
    names: bool = True,
) -> CFTOCProblem:
    """Transcribe the CFTOC problem (19) of ``system`` over ``horizon`` steps into a MILP.

    Parameters
    ----------
    system : MLDSystem
        The MLD system (1).
    horizon : int
        Prediction horizon ``N >= 1``.
    P : (., n_x) matrix, optional
        Terminal cost ``|P x(N)|``.
    Q1, Q2, Q3, Q4 : matrices with n_u, r_b, r_c, n_x columns, optional
        Stage costs ``|Q1 u(k)|``, ``|Q2 delta(k)|``, ``|Q3 z(k)|``, ``|Q4 x(k)|`` for
        ``k = 0..N-1`` (and ``Q2``, ``Q3`` also at ``k = N`` with a terminal stage).
        ``None`` means no such term.
    terminal_stage : bool
        Add ``delta(N)``, ``z(N)``, the input-free rows of (1c) at ``k = N`` and their costs.
    drop_fixed_initial_rows : bool
        Drop the rows of (1c) that involve only ``x`` at ``k = 0`` (see module docstring).
    names : bool
        Give columns and rows readable names (``x3[1]``, ``mld1c_2[5]``).

    Returns
    -------
    CFTOCProblem

    Raises
    ------
    ValueError
        If ``horizon < 1`` or a cost matrix has the wrong number of columns.
    """
    if isinstance(horizon, bool) or not isinstance(horizon, (int, np.integer)) or horizon < 1:
        raise ValueError(f"horizon must be an integer >= 1, got {horizon!r}")
    N = int(horizon)
    s = system
    n, m, rb, rc = s.n_x, s.n_u, s.r_b, s.r_c
    costs = {
        "P": _cost_matrix("P", P, n), "Q1": _cost_matrix("Q1", Q1, m),
        "Q2": _cost_matrix("Q2", Q2, rb), "Q3": _cost_matrix("Q3", Q3, rc),
        "Q4": _cost_matrix("Q4", Q4, n),
    }  # fmt: skip

    # ---- columns, stage by stage
    n_aux_stages = N + 1 if terminal_stage else N
    x_idx = np.zeros((N + 1, n), dtype=np.int64)
    u_idx = np.zeros((N, m), dtype=np.int64)
    d_idx = np.zeros((n_aux_stages, rb), dtype=np.int64)
    z_idx = np.zeros((n_aux_stages, rc), dtype=np.int64)
    lo_parts: list[np.ndarray] = []
    hi_parts: list[np.ndarray] = []
    int_parts: list[np.ndarray] = []
    col_names: list[str] = []
    ncol = 0

    def new_cols(size: int, lo: ArrayLike, hi: ArrayLike, integer: ArrayLike,
                 label: str) -> np.ndarray:
        nonlocal ncol
        idx = np.arange(ncol, ncol + size, dtype=np.int64)
        ncol += size
        lo_parts.append(np.broadcast_to(np.asarray(lo, float), (size,)))
        hi_parts.append(np.broadcast_to(np.asarray(hi, float), (size,)))
        int_parts.append(np.broadcast_to(np.asarray(integer, np.int8), (size,)))
        if names:
            col_names.extend(f"{label}[{i}]" for i in range(size))
        return idx

    rb_ones = np.ones(rb, dtype=np.int8)
    for k in range(N + 1):
        x_idx[k] = new_cols(n, s.x_lower, s.x_upper, s.x_binary, f"x{k}")
        if k < N:
            u_idx[k] = new_cols(m, s.u_lower, s.u_upper, s.u_binary, f"u{k}")
        if k < n_aux_stages:
            d_idx[k] = new_cols(rb, 0.0, 1.0, rb_ones, f"delta{k}")
            z_idx[k] = new_cols(rc, s.z_lower, s.z_upper, np.zeros(rc, np.int8), f"z{k}")

    b = _Builder(names)
    # ---- (1a): x(k+1) - A x(k) - B1 u(k) - B2 delta(k) - B3 z(k) = 0
    dyn = sp.hstack([sp.identity(n), -s.A, -s.B1, -s.B2, -s.B3], format="csr")
    zero_n = np.zeros(n)
    for k in range(N):
        cmap = np.concatenate([x_idx[k + 1], x_idx[k], u_idx[k], d_idx[k], z_idx[k]])
        b.add(dyn, cmap, zero_n, zero_n, f"mld1a_{k}")

    # ---- (1c): E2 delta + E3 z - E1 u - E4 x <= E5
    ineq = sp.hstack([s.E2, s.E3, -s.E1, -s.E4], format="csr")

    def row_nnz(mat: sp.csr_matrix) -> np.ndarray:
        return np.diff(mat.indptr) > 0

    uses_u = row_nnz(s.E1)
    uses_aux = uses_u | row_nnz(s.E2) | row_nnz(s.E3)
    ineq_idx = np.full((n_aux_stages, s.q), -1, dtype=np.int64)
    for k in range(n_aux_stages):
        if k == N:
            keep = ~uses_u
        elif k == 0 and drop_fixed_initial_rows:
            keep = uses_aux
        else:
            keep = np.ones(s.q, dtype=bool)
        if not keep.any():
            continue
        rows = np.flatnonzero(keep)
        if k == N:
            block = sp.hstack([s.E2, s.E3, -s.E4], format="csr")[rows]
            cmap = np.concatenate([d_idx[k], z_idx[k], x_idx[k]])
        else:
            block = ineq[rows]
            cmap = np.concatenate([d_idx[k], z_idx[k], u_idx[k], x_idx[k]])
        ineq_idx[k, rows] = b.m + np.arange(rows.size)
        b.add(block, cmap, np.full(rows.size, -np.inf), s.E5[rows], f"mld1c_{k}")

    # ---- cost (19a)
    c_parts: dict[int, float] = {}
    epi_cols: list[np.ndarray] = []
    epi_costs: list[np.ndarray] = []

    def col_bounds(idx: np.ndarray, k_is_initial: bool) -> tuple[np.ndarray, np.ndarray]:
        if k_is_initial:
            # x(0) is overwritten by every measurement, so its model bounds prove nothing.
            return np.full(idx.size, -np.inf), np.full(idx.size, np.inf)
        lo_all = np.concatenate(lo_parts)
        hi_all = np.concatenate(hi_parts)
        return lo_all[idx], hi_all[idx]

    def add_norm(Q: sp.csr_matrix, idx: np.ndarray, label: str, k_is_initial: bool = False) -> None:
        lo, hi = col_bounds(idx, k_is_initial)
        coo_rows = Q.tocsr()
        diagonal = _is_diagonal(Q)
        abs_rows: list[int] = []
        for i in range(Q.shape[0]):
            start, end = coo_rows.indptr[i], coo_rows.indptr[i + 1]
            if start == end:
                continue
            cols = coo_rows.indices[start:end]
            vals = coo_rows.data[start:end]
            # Interval arithmetic on Q_i v from the simple bounds of v.
            with np.errstate(invalid="ignore"):
                row_lo = np.sum(np.where(vals > 0, vals * lo[cols], vals * hi[cols]))
                row_hi = np.sum(np.where(vals > 0, vals * hi[cols], vals * lo[cols]))
            sign = 1.0 if row_lo >= 0 else (-1.0 if row_hi <= 0 else 0.0)
            if sign != 0.0:
                for j, v in zip(idx[cols], vals):
                    c_parts[int(j)] = c_parts.get(int(j), 0.0) + sign * float(v)
            else:
                abs_rows.append(i)
        if not abs_rows:
            return
        t = new_cols(len(abs_rows), 0.0, np.inf, np.zeros(len(abs_rows), np.int8), f"t_{label}")
        sub = Q[abs_rows]
        if diagonal:
            # t_i >= +-v_i with cost |Q_ii| t_i keeps the rows unit-scaled.
            weights = np.abs(sub.sum(axis=1).A1)
            sub = sp.csr_matrix((np.ones(len(abs_rows)), (np.arange(len(abs_rows)),
                                 np.asarray(abs_rows))), shape=(len(abs_rows), Q.shape[1]))
        else:
            weights = np.ones(len(abs_rows))
        eye = sp.identity(len(abs_rows), format="csr")
        cmap = np.concatenate([t, idx])
        inf = np.full(len(abs_rows), np.inf)
        zero = np.zeros(len(abs_rows))
        b.add(sp.hstack([eye, -sub], format="csr"), cmap, zero, inf, f"epi+_{label}")
        b.add(sp.hstack([eye, sub], format="csr"), cmap, zero, inf, f"epi-_{label}")
        epi_cols.append(t)
        epi_costs.append(weights)

    for k in range(N):
        if costs["Q1"] is not None:
            add_norm(costs["Q1"], u_idx[k], f"Q1_{k}")
        if costs["Q4"] is not None:
            add_norm(costs["Q4"], x_idx[k], f"Q4_{k}", k_is_initial=(k == 0))
    for k in range(n_aux_stages):
        if costs["Q2"] is not None:
            add_norm(costs["Q2"], d_idx[k], f"Q2_{k}")
        if costs["Q3"] is not None:
            add_norm(costs["Q3"], z_idx[k], f"Q3_{k}")
    if costs["P"] is not None:
        add_norm(costs["P"], x_idx[N], "P")

    c = np.zeros(ncol)
    for j, v in c_parts.items():
        c[j] += v
    epigraph_idx = np.concatenate(epi_cols) if epi_cols else np.zeros(0, dtype=np.int64)
    if epi_cols:
        c[epigraph_idx] += np.concatenate(epi_costs)

    milp = MILP(
        c=c,
        A=b.matrix(ncol),
        row_lower=np.concatenate(b.lower) if b.lower else np.zeros(0),
        row_upper=np.concatenate(b.upper) if b.upper else np.zeros(0),
        col_lower=np.concatenate(lo_parts),
        col_upper=np.concatenate(hi_parts),
        integrality=np.concatenate(int_parts),
        col_names=tuple(col_names) if names else (),
        row_names=tuple(b.names) if names else (),
    )
    return CFTOCProblem(
        system=system, horizon=N, milp=milp, x_idx=x_idx, u_idx=u_idx, delta_idx=d_idx,
        z_idx=z_idx, epigraph_idx=epigraph_idx, terminal_stage=bool(terminal_stage),
        ineq_idx=ineq_idx,
    )
