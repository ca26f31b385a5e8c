"""Solver-independent MILP data.

Every backend in :mod:`cmommt.solvers` consumes this one format, so the same problem can
be handed to HiGHS, SCIP, Gurobi or CPLEX and their answers compared.

The problem is::

    minimize    c @ x + offset
    subject to  row_lower <= A @ x <= row_upper
                col_lower <=     x <= col_upper
                x[j] integer for j with integrality[j] == 1

Infinite bounds are ``numpy.inf``/``-numpy.inf``; an equality row has
``row_lower == row_upper``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp


@dataclass(frozen=True, eq=False)
class MILP:
    """A mixed-integer linear program in row-bounded form.

    Attributes
    ----------
    c : (n,) float array
        Objective coefficients.
    A : (m, n) scipy.sparse.csr_matrix
        Constraint matrix.
    row_lower, row_upper : (m,) float arrays
        Row activity bounds (``-inf``/``inf`` allowed).
    col_lower, col_upper : (n,) float arrays
        Variable bounds (``-inf``/``inf`` allowed).
    integrality : (n,) int8 array
        1 for integer variables (binaries are integers with bounds [0, 1]), 0 for continuous.
    offset : float
        Constant added to the objective.
    col_names, row_names : tuple of str, optional
        Names for debugging and LP-file export; empty tuples when not given.
    """

    c: np.ndarray
    A: sp.csr_matrix
    row_lower: np.ndarray
    row_upper: np.ndarray
    col_lower: np.ndarray
    col_upper: np.ndarray
    integrality: np.ndarray
    offset: float = 0.0
    col_names: tuple[str, ...] = field(default=())
    row_names: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        n = int(np.asarray(self.c).shape[0])
        A = sp.csr_matrix(self.A, dtype=float)
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "c", np.asarray(self.c, dtype=float).reshape(-1))
        for name in ("row_lower", "row_upper", "col_lower", "col_upper"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=float).reshape(-1))
        object.__setattr__(self, "integrality", np.asarray(self.integrality, dtype=np.int8).reshape(-1))
        m = A.shape[0]
        if A.shape[1] != n:
            raise ValueError(f"MILP.A has {A.shape[1]} columns, expected {n} (len(c))")
        for name, size in (("row_lower", m), ("row_upper", m), ("col_lower", n),
                           ("col_upper", n), ("integrality", n)):
            got = getattr(self, name).shape[0]
            if got != size:
                raise ValueError(f"MILP.{name} has length {got}, expected {size}")
        if self.col_names and len(self.col_names) != n:
            raise ValueError(f"MILP.col_names has length {len(self.col_names)}, expected {n}")
        if self.row_names and len(self.row_names) != m:
            raise ValueError(f"MILP.row_names has length {len(self.row_names)}, expected {m}")

    @property
    def num_cols(self) -> int:
        return int(self.c.shape[0])

    @property
    def num_rows(self) -> int:
        return int(self.A.shape[0])

    @property
    def num_integer(self) -> int:
        return int(np.count_nonzero(self.integrality))

    def objective_value(self, x: np.ndarray) -> float:
        """Objective of a candidate solution ``x`` (including ``offset``)."""
        return float(self.c @ np.asarray(x, dtype=float) + self.offset)

    def max_violation(self, x: np.ndarray) -> float:
        """Largest violation of any row bound, column bound or integrality by ``x``."""
        x = np.asarray(x, dtype=float)
        act = self.A @ x
        viol = [
            np.max(self.row_lower - act, initial=0.0),
            np.max(act - self.row_upper, initial=0.0),
            np.max(self.col_lower - x, initial=0.0),
            np.max(x - self.col_upper, initial=0.0),
        ]
        ints = self.integrality.astype(bool)
        if ints.any():
            viol.append(float(np.max(np.abs(x[ints] - np.round(x[ints])), initial=0.0)))
        return float(max(viol))
