"""Full MILP vectors from planned inputs (MIP starts, optima found without a solve)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from cmommt.mld.cmommt_model.layout import ModelLayout
from cmommt.mld.cmommt_model.update import StateUpdate


class ModelStarts(ModelLayout):
    """Feasible MILP vectors built from planned inputs: MIP starts and solve-free optima."""

    if TYPE_CHECKING:  # pragma: no cover
        def initial_state(self, robots: np.ndarray, targets: np.ndarray) -> np.ndarray: ...

        def predict_targets(self, x0: np.ndarray) -> np.ndarray: ...

        def state_update(self, robots: np.ndarray, targets: np.ndarray) -> StateUpdate: ...

    def solution_from_inputs(self, robots: np.ndarray, targets: np.ndarray,
                             inputs: np.ndarray, tol: float = 1e-9) -> np.ndarray | None:
        """A full feasible MILP vector for the measured states and planned ``(n_R, N, 2)`` inputs.

        A NaN input means "brake": the acceleration that stops that axis's velocity within
        the step, as far as ``u_max`` allows.  Inputs are clipped to ``u_max`` and, per axis, to
        what keeps ``|v| <= v_max`` (the box of (6)); ``d`` is the polygonal distance (8),
        ``b = [d <= R1]`` (one robot per target with ``one_observer`` or a centring cost),
        ``s`` by (11), ``h = s d``.  Returns None when the resulting robot path leaves the
        work-area polygon (4) or the speed polygon, or the vector violates any row of this
        state's model (checked, including what :meth:`state_update` writes), so a returned
        vector is always a valid MIP start for this model and the plain one.
        """
        p, N, nr = self.params, self.horizon, self.n_robots
        inputs = np.array(inputs, dtype=float).reshape(nr, N, 2)
        update = self.state_update(robots, targets)
        x0 = self.initial_state(robots, targets)
        xr = np.empty((nr, N + 1, 4))
        xr[:, 0] = x0[:4 * nr].reshape(nr, 4)
        u = np.empty_like(inputs)
        for k in range(N):
            v = xr[:, k, 2:4]
            lo = np.maximum(-p.u_max, (-p.v_max - v) / p.dt)
            hi = np.minimum(p.u_max, (p.v_max - v) / p.dt)
            want = np.where(np.isnan(inputs[:, k]), -v / p.dt, inputs[:, k])
            u[:, k] = np.clip(want, lo, np.maximum(lo, hi))
            xr[:, k + 1] = xr[:, k] @ self._A_r.T + u[:, k] @ self._B_r.T
        xt = self.predict_targets(x0)
        diff = xr[:, None, :, 0:2] - xt[None, :, :, 0:2]          # (nR, nT, N+1, 2)
        d = (diff @ self._dirs_d.T).max(axis=-1).transpose(2, 0, 1)   # (N+1, nR, nT)
        d = np.maximum(d, 0.0)
        b = (d <= p.r1_model).astype(float)
        if p.centring:
            b = self._cheapest_b(d, b)
        elif self.formulation.one_observer:
            b = self._nearest_b(d, b)
        s = (b.sum(axis=1) == 0).astype(float)                    # (N+1, nT)
        h = s[:, None, :] * d
        x = np.zeros(self.milp.num_cols)
        cf = self.cftoc
        x[cf.x_idx] = np.concatenate([xr.transpose(1, 0, 2).reshape(N + 1, -1),
                                      xt.transpose(1, 0, 2).reshape(N + 1, -1)], axis=1)
        x[cf.u_idx] = u.transpose(1, 0, 2).reshape(N, -1)
        x[self._b_cols] = b.reshape(N + 1, -1)
        x[self._s_cols] = s
        x[self._d_cols] = d.reshape(N + 1, -1)
        x[self._h_cols] = h.reshape(N + 1, -1)
        if p.centring:
            x[self._g_cols] = (b * d).reshape(N + 1, -1)
        # The only epigraph variables are those of |u| (19a), in u's own order.
        x[cf.epigraph_idx] = np.abs(x[cf.u_idx]).ravel()
        milp = update.applied_to(self.milp)
        act = milp.A @ x
        scale = 1.0 + np.abs(x).max()
        worst = max(np.max(milp.row_lower - act, initial=0.0),
                    np.max(act - milp.row_upper, initial=0.0),
                    np.max(milp.col_lower - x, initial=0.0),
                    np.max(x - milp.col_upper, initial=0.0))
        return x if worst <= tol * scale else None

    @staticmethod
    def _nearest_b(d: np.ndarray, in_range: np.ndarray) -> np.ndarray:
        """``b = 1`` only for the nearest robot in range of each target and stage."""
        d_in = np.where(in_range > 0.5, d, np.inf)
        near = d_in.argmin(axis=1)                                 # (N+1, nT)
        kk, tt = np.nonzero(np.isfinite(d_in.min(axis=1)))
        b = np.zeros_like(d)
        b[kk, near[kk, tt], tt] = 1.0
        return b

    def _cheapest_b(self, d: np.ndarray, in_range: np.ndarray) -> np.ndarray:
        """The ``b`` of least cost (18) with centring for distances ``d`` (N+1, n_R, n_T).

        Per stage and target: ``b = 1`` only for the nearest robot in range (``in_range``),
        and only if its centring cost ``q_center w_k d`` is below leaving the target
        unobserved, ``q_delta + q_z sum_r d``; otherwise all ``b = 0``.
        """
        p = self.params
        d_in = np.where(in_range > 0.5, d, np.inf)
        near = d_in.argmin(axis=1)                                 # (N+1, nT)
        d_near = d_in.min(axis=1)
        found = np.isfinite(d_near)
        cost_obs = p.q_center * self._g_weights[:, None] * np.where(found, d_near, 0.0)
        keep = found & (cost_obs < p.q_delta + p.q_z * d.sum(axis=1))
        b = np.zeros_like(d)
        kk, tt = np.nonzero(keep)
        b[kk, near[kk, tt], tt] = 1.0
        return b

    def shifted_start(self, robots: np.ndarray, targets: np.ndarray,
                      previous_inputs: np.ndarray) -> np.ndarray | None:
        """MIP start from the previous call's ``(n_R, N, 2)`` plan shifted by one step.

        The shifted plan ends with a braking step, and a robot whose row is NaN (no
        previous plan) brakes throughout; see :meth:`solution_from_inputs`.  Returns None
        when that plan is infeasible for this state.
        """
        prev = np.asarray(previous_inputs, dtype=float)
        shifted = np.concatenate([prev[:, 1:], np.full_like(prev[:, :1], np.nan)], axis=1)
        return self.solution_from_inputs(robots, targets, shifted)

    def warm_start(self, robots: np.ndarray, targets: np.ndarray,
                   previous_inputs: np.ndarray | None) -> np.ndarray | None:
        """The best MIP start known without a solve: the shifted previous plan, else braking.

        ``previous_inputs`` is the ``(n_R, N, 2)`` plan of the call one step earlier for these
        robots (rows of NaN for robots it did not plan for), or None.  When the shifted plan
        is infeasible (the measured state left its path), every robot braking from the
        measured state is tried; None when neither is feasible.
        """
        if previous_inputs is not None:
            x = self.shifted_start(robots, targets, previous_inputs)
            if x is not None:
                return x
        brake = np.full((self.n_robots, self.horizon, 2), np.nan)
        return self.solution_from_inputs(robots, targets, brake)

    def known_optimum(self, robots: np.ndarray, targets: np.ndarray) -> np.ndarray | None:
        """An optimal vector found without a solve, or None.

        If coasting (``u = 0``) keeps every robot feasible and every target within ``R1`` of
        some robot at every ``k``, the plan's cost (18) is 0, a lower bound of every plan
        (all terms are nonnegative), so it is optimal.  Never with a centring cost (an
        observed target costs its distance there).
        """
        if self.params.centring:
            return None
        zero = np.zeros((self.n_robots, self.horizon, 2))
        x = self.solution_from_inputs(robots, targets, zero)
        if x is None or np.any(x[self._s_cols] > 0.5) or np.any(x[self.cftoc.u_idx] != 0.0):
            return None
        return x
