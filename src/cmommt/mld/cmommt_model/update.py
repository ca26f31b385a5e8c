"""What one planning call writes into a live solver session: bounds and coefficients."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import scipy.sparse as sp

from cmommt.solvers.milp import MILP


class StateSession(Protocol):
    """What :meth:`StateUpdate.write` needs from a live solver session."""

    def set_col_bounds(self, idx: Any, lower: Any, upper: Any) -> None: ...

    def set_row_bounds(self, idx: Any, lower: Any, upper: Any) -> None: ...

    def set_coefficients(self, rows: Any, cols: Any, values: Any) -> None: ...


def _empty_int() -> np.ndarray:
    return np.zeros(0, dtype=np.int64)


def _empty() -> np.ndarray:
    return np.zeros(0)


@dataclass(frozen=True, eq=False)
class StateUpdate:
    """Column bounds, row bounds and matrix entries of one measured state.

    Every call of a model writes the same entries (only the values change), so writing an
    update overwrites everything the previous one wrote.
    """

    col_idx: np.ndarray
    col_lower: np.ndarray
    col_upper: np.ndarray
    row_idx: np.ndarray = field(default_factory=_empty_int)
    row_lower: np.ndarray = field(default_factory=_empty)
    row_upper: np.ndarray = field(default_factory=_empty)
    coef_rows: np.ndarray = field(default_factory=_empty_int)
    coef_cols: np.ndarray = field(default_factory=_empty_int)
    coef_values: np.ndarray = field(default_factory=_empty)

    def write(self, session: StateSession) -> None:
        """Write the update into a live session (only the kinds of entries it has)."""
        session.set_col_bounds(self.col_idx, self.col_lower, self.col_upper)
        if self.row_idx.size:
            session.set_row_bounds(self.row_idx, self.row_lower, self.row_upper)
        if self.coef_rows.size:
            session.set_coefficients(self.coef_rows, self.coef_cols, self.coef_values)

    def applied_to(self, milp: MILP) -> MILP:
        """A copy of ``milp`` with the update written (the original is unchanged)."""
        lo, hi = milp.col_lower.copy(), milp.col_upper.copy()
        lo[self.col_idx], hi[self.col_idx] = self.col_lower, self.col_upper
        rl, ru = milp.row_lower.copy(), milp.row_upper.copy()
        rl[self.row_idx], ru[self.row_idx] = self.row_lower, self.row_upper
        A = milp.A
        if self.coef_rows.size:
            A = A.tocsr(copy=True)
            A.sort_indices()
            keys = np.repeat(np.arange(A.shape[0], dtype=np.int64), np.diff(A.indptr)) \
                * A.shape[1] + A.indices
            pos = np.searchsorted(keys, self.coef_rows * A.shape[1] + self.coef_cols)
            A.data[pos] = self.coef_values
            A = sp.csr_matrix(A)
        return dataclasses.replace(milp, A=A, col_lower=lo, col_upper=hi, row_lower=rl,
                                   row_upper=ru)
