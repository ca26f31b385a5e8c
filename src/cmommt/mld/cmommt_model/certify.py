"""An observation pattern for a one-robot call, and a bound that certifies its LP optimal.

With one robot the objective (18) splits into one term per (target, step) pair plus the
control effort: a pair the robot observes (``b = 1``) costs at least its centring
``c_g d``, a pair it does not (``b = 0``, so ``s = 1`` and ``h >= d``) at least
``c_s + c_h d``, with ``d`` at least the pair's lower distance bound of the call.  Guess
the pattern "observe every pair that is worth something and reachable" and solve the LP
with ``b`` fixed to it.  Every point with another pattern drops one of those pairs (or
observes a pair that is worth nothing, which never lowers the cost), so it costs at least
the sum of the per-pair minima plus the cheapest drop: an LP optimum below that bound is
an optimum of the MILP.

That bound prices every pair at its least distance over the robot's reachable box, so it
fails where the plan's actual distances lie well above those.  The *drop bound* is an LP
instead: the relaxation of the call's MILP with every big-M set to its per-call value
(from the same reach box; valid for every feasible plan), the pairs outside the guess held
at ``b = 0`` (observing a pair that is worth nothing never lowers the cost), and one row
``sum b <= |pattern| - 1`` (at least one pair of the guess dropped).  Its optimum bounds the
cost of every other pattern from below; the per-call big-Ms are what make it strong.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from cmommt.mld.cmommt_model.coop import TargetWeights
from cmommt.mld.cmommt_model.layout import ModelLayout
from cmommt.mld.cmommt_model.update import StateSession, StateUpdate
from cmommt.solvers.milp import MILP

#: Relative margin by which an LP value must lie below the drop bound (an LP optimum
#: itself, so only as exact as the solver's tolerances; far inside the MILP's own gap).
DROP_MARGIN = 1e-6


@dataclass(frozen=True, eq=False)
class PatternGuess:
    """A guessed observation pattern of one call and the bound that certifies it.

    Attributes
    ----------
    pattern : (N+1, n_T) array
        0/1 values of ``b``.
    bound : float
        Lower bound of (18), offset included, over every point whose ``b`` observes a pair
        differently where it matters; ``inf`` when no such point exists.  An optimum of the
        LP with ``b`` fixed to ``pattern`` whose value lies below it solves the MILP.
    """

    pattern: np.ndarray
    bound: float

    def certifies(self, value: float) -> bool:
        """Whether an LP value at ``pattern`` lies safely below the bound."""
        return value < self.bound - 1e-9 * max(1.0, abs(self.bound))

    @staticmethod
    def below_drop_bound(value: float, drop_bound: float | None) -> bool:
        """Whether an LP value at ``pattern`` lies below the drop bound by
        :data:`DROP_MARGIN` (``None``: the drop LP is infeasible, no other pattern is)."""
        if drop_bound is None:
            return True
        return value < drop_bound - DROP_MARGIN * max(1.0, abs(drop_bound))


class PatternCertificate(ModelLayout):
    """Guessing the observation pattern of a one-robot call (mixed into the model)."""

    def guess_pattern(self, update: StateUpdate, weights: TargetWeights | None
                      ) -> PatternGuess | None:
        """Observe every pair with a count weight that ``update`` leaves reachable.

        None where the certificate does not apply: models of more than one robot, objective
        columns outside ``s``, ``h`` and ``g`` with a negative cost or a positive cost on a
        column not bounded below by 0, and reachable pairs with a distance weight but no
        count weight (observing one would save its distance term, so the guess could not
        say whether to).
        """
        if self.n_robots != 1:
            return None
        p, N, nt = self.params, self.horizon, self.n_targets
        w = TargetWeights.ones(N, nt) if weights is None else weights
        c_s, c_h = p.q_delta * w.count, p.q_z * w.distance
        c_g = self.milp.c[self._g_cols] if p.centring else np.zeros((N + 1, nt))
        lo, hi = self.milp.col_lower.copy(), self.milp.col_upper.copy()
        lo[update.col_idx], hi[update.col_idx] = update.col_lower, update.col_upper
        reachable = hi[self._b_cols] > 0.5
        if np.any(reachable & (c_s <= 0.0) & (c_h > 0.0)):
            return None
        others = self._costed_others
        if others is None or np.any(lo[others] < 0.0):
            return None
        pattern = reachable & (c_s > 0.0)
        d_lo = np.maximum(lo[self._d_cols], 0.0)
        unseen = c_s + c_h * d_lo
        least = np.minimum(unseen, np.where(reachable, c_g * d_lo, np.inf))
        drop = np.where(pattern, unseen - least, np.inf)
        bound = float(self.milp.offset + least.sum() + drop.min(initial=np.inf))
        return PatternGuess(pattern.astype(float), bound)

    @functools.cached_property
    def _costed_others(self) -> np.ndarray | None:
        """Columns outside ``s``, ``h`` and ``g`` with a cost, None if one cost is negative.

        The same at every call (a call writes only the weights of ``s`` and ``h``), so
        found once; each call checks only that these columns are still bounded below by 0.
        """
        other = np.ones(self.milp.num_cols, dtype=bool)
        other[self._s_cols] = other[self._h_cols] = other[self._g_cols] = False
        c = np.where(other, self.milp.c, 0.0)
        return None if np.any(c < 0.0) else np.flatnonzero(c > 0.0)

    def drop_bound_milp(self) -> MILP:
        """The LP relaxation of :attr:`milp` with one more row, ``sum b <= |pattern| - 1``,
        whose right-hand side :meth:`write_drop` sets per call.

        Meant for a model with ``call_big_m`` on (its state update writes the per-call
        big-Ms); the row sums every ``b``, those outside the pattern being held at 0.
        """
        milp = self.milp
        row = sp.csr_matrix((np.ones(self._b_cols.size), self._b_cols.ravel(),
                             [0, self._b_cols.size]), shape=(1, milp.num_cols))
        names = milp.row_names + ("drop_one",) if milp.row_names else ()
        return dataclasses.replace(
            milp, A=sp.vstack([milp.A, row], format="csr"),
            row_lower=np.append(milp.row_lower, -np.inf),
            row_upper=np.append(milp.row_upper, np.inf),
            integrality=np.zeros(milp.num_cols, np.int8), row_names=names)

    def write_drop(self, session: StateSession, pattern: np.ndarray) -> None:
        """Write the drop bound's pattern into its session (:meth:`drop_bound_milp`):
        ``b`` in ``[0, pattern]`` and at least one pair of ``pattern`` dropped."""
        hi = np.asarray(pattern, dtype=float).ravel()
        session.set_col_bounds(self._b_cols.ravel(), np.zeros(hi.size), hi)
        row = np.array([self.milp.num_rows])
        session.set_row_bounds(row, np.array([-np.inf]), np.array([hi.sum() - 1.0]))

    def write_pattern(self, session: StateSession, pattern: np.ndarray) -> None:
        """Fix every ``b`` of a live (LP) session to ``pattern``, overwriting all of them."""
        values = np.asarray(pattern, dtype=float).ravel()
        session.set_col_bounds(self._b_cols.ravel(), values, values.copy())
