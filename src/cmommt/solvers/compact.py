"""Per-call compaction of a MILP: fixed columns substituted, redundant rows left out.

Receding-horizon control writes each call's data (bounds, coefficients, objective) into a
model of fixed structure.  Many of those bounds fix columns or make rows redundant for
this one call; a solver's presolve finds that too, but only after it has read, and its LP
machinery sized itself on, the whole model.  :class:`MILPImage` takes the same writes as a
live :class:`~cmommt.solvers.base.Backend` session, and :meth:`MILPImage.compact` returns
the equivalent smaller MILP of this call (:class:`CompactMILP`), all in vectorized numpy:

* every column with ``lower == upper`` is substituted into the row bounds;
* every row whose activity range over the remaining column box lies within its bounds is
  left out, and a row side that can never be reached is made infinite;
* every remaining column without a row is set to its cheapest bound and left out (only
  where that bound is finite, and integral for an integer column).

The compact MILP has exactly the feasible points of the full one (restricted to the kept
columns) and the same objective values, so an optimum of one is an optimum of the other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from cmommt.solvers.milp import MILP

__all__ = ["CompactMILP", "MILPImage"]


@dataclass(frozen=True, eq=False)
class CompactMILP:
    """The compact MILP of one call and the map back to the full model's columns.

    Attributes
    ----------
    milp : MILP
        The compact problem (its ``offset`` carries the removed columns' objective).
    kept : (n_c,) int array
        Full-model column of each compact column.
    values : (n,) float array
        A full-model vector holding the value of every removed column (kept ones are 0).
    rows : (m_c,) int array
        Full-model row of each compact row.
    """

    milp: MILP
    kept: np.ndarray
    values: np.ndarray
    rows: np.ndarray

    def expand(self, x: np.ndarray) -> np.ndarray:
        """The full-model vector of a compact vector ``x``."""
        full = self.values.copy()
        full[self.kept] = x
        return full

    def restrict(self, x: np.ndarray) -> np.ndarray:
        """The compact vector of a full-model vector ``x`` (e.g. a MIP start)."""
        return np.asarray(x, dtype=float)[self.kept]


class MILPImage:
    """A writable copy of a MILP's data that takes a call's updates, then compacts.

    It has the update methods of a live backend session (``set_col_bounds``,
    ``set_row_bounds``, ``set_coefficients``, ``set_objective``), so whatever a call writes
    into a session can be written here instead.  Like a session, it keeps what was written
    until it is overwritten.

    Parameters
    ----------
    milp : MILP
        The full model; not modified.
    """

    def __init__(self, milp: MILP) -> None:
        self.milp = milp
        A = milp.A.tocsr(copy=True)
        A.sort_indices()
        m, n = A.shape
        self._shape = (m, n)
        self._entry_rows = np.repeat(np.arange(m, dtype=np.int64), np.diff(A.indptr))
        self._entry_cols = A.indices.astype(np.int64)
        self._keys = self._entry_rows * n + self._entry_cols
        self.data = A.data.astype(float)
        self.c = milp.c.copy()
        self.col_lower = milp.col_lower.copy()
        self.col_upper = milp.col_upper.copy()
        self.row_lower = milp.row_lower.copy()
        self.row_upper = milp.row_upper.copy()
        self._integer = milp.integrality.astype(bool)

    # ------------------------------------------------------------------ updates
    def set_col_bounds(self, idx: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        """Set the bounds of columns ``idx`` (scalars broadcast)."""
        idx = np.asarray(idx, dtype=np.int64)
        self.col_lower[idx] = lower
        self.col_upper[idx] = upper

    def set_row_bounds(self, idx: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        """Set the activity bounds of rows ``idx`` (scalars broadcast)."""
        idx = np.asarray(idx, dtype=np.int64)
        self.row_lower[idx] = lower
        self.row_upper[idx] = upper

    def set_objective(self, idx: np.ndarray, coeffs: np.ndarray) -> None:
        """Set the objective coefficients of columns ``idx``."""
        self.c[np.asarray(idx, dtype=np.int64)] = coeffs

    def set_coefficients(self, rows: np.ndarray, cols: np.ndarray, values: np.ndarray) -> None:
        """Set entries ``A[rows[i], cols[i]] = values[i]`` of the matrix's sparsity pattern.

        Raises
        ------
        ValueError
            On an entry outside the pattern.
        """
        keys = np.asarray(rows, dtype=np.int64) * self._shape[1] + np.asarray(cols, dtype=np.int64)
        if not keys.size:
            return
        pos = np.minimum(np.searchsorted(self._keys, keys), self._keys.size - 1)
        missing = self._keys[pos] != keys
        if missing.any():
            k = int(np.flatnonzero(missing)[0])
            raise ValueError(f"entry ({int(keys[k] // self._shape[1])}, "
                             f"{int(keys[k] % self._shape[1])}) is not in the matrix's "
                             "sparsity pattern")
        self.data[pos] = values

    # ------------------------------------------------------------------ compaction
    def applied(self) -> MILP:
        """The full MILP with everything written so far (for checks and one-off solves)."""
        m, n = self._shape
        A = sp.csr_matrix((self.data.copy(), self._entry_cols.copy(),
                           np.concatenate([[0], np.cumsum(np.bincount(self._entry_rows,
                                                                      minlength=m))])),
                          shape=(m, n))
        return MILP(c=self.c.copy(), A=A, row_lower=self.row_lower.copy(),
                    row_upper=self.row_upper.copy(), col_lower=self.col_lower.copy(),
                    col_upper=self.col_upper.copy(), integrality=self.milp.integrality,
                    offset=self.milp.offset)

    def compact(self) -> CompactMILP:
        """The compact MILP of the current data (see the module doc)."""
        m, n = self._shape
        lo, hi, a, c = self.col_lower, self.col_upper, self.data, self.c
        er, ec = self._entry_rows, self._entry_cols
        fixed = lo == hi
        x_fixed = np.where(fixed, lo, 0.0)
        shift = np.bincount(er, weights=a * x_fixed[ec], minlength=m)
        row_lo = self.row_lower - shift
        row_hi = self.row_upper - shift
        # Activity range of each row over the box of the columns left free.  A term is -inf
        # (+inf) only in the minimum (maximum), so the sums never meet inf - inf.
        live = ~fixed[ec] & (a != 0.0)
        pos = a > 0.0
        lo_e, hi_e = lo[ec], hi[ec]
        with np.errstate(invalid="ignore"):
            t_min = np.where(live, np.where(pos, a * lo_e, a * hi_e), 0.0)
            t_max = np.where(live, np.where(pos, a * hi_e, a * lo_e), 0.0)
        act_min = np.bincount(er, weights=t_min, minlength=m)
        act_max = np.bincount(er, weights=t_max, minlength=m)
        row_lo = np.where(act_min >= row_lo, -np.inf, row_lo)
        row_hi = np.where(act_max <= row_hi, np.inf, row_hi)
        keep_row = np.isfinite(row_lo) | np.isfinite(row_hi)
        # Free columns left without a row sit at their cheapest bound.
        keep_e = live & keep_row[er]
        in_rows = np.bincount(ec[keep_e], minlength=n) > 0
        cheapest = np.where(c > 0.0, lo, np.where(c < 0.0, hi, np.clip(0.0, lo, hi)))
        settle = ~fixed & ~in_rows & np.isfinite(cheapest) \
            & (~self._integer | (cheapest == np.round(cheapest)))
        removed = fixed | settle
        values = np.where(fixed, lo, np.where(settle, cheapest, 0.0))
        kept = np.flatnonzero(~removed)
        rows = np.flatnonzero(keep_row)
        new_col = np.cumsum(~removed) - 1
        new_row = np.cumsum(keep_row) - 1
        counts = np.bincount(new_row[er[keep_e]], minlength=rows.size)
        A = sp.csr_matrix((a[keep_e], new_col[ec[keep_e]],
                           np.concatenate([[0], np.cumsum(counts)])),
                          shape=(rows.size, kept.size))
        offset = float(self.milp.offset + c[removed] @ values[removed])
        milp = MILP(c=c[kept], A=A, row_lower=row_lo[rows], row_upper=row_hi[rows],
                    col_lower=lo[kept], col_upper=hi[kept],
                    integrality=self.milp.integrality[kept], offset=offset)
        return CompactMILP(milp=milp, kept=kept, values=values, rows=rows)
