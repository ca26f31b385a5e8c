"""Checks of a plan against the equations of the model, independent of the solver."""

from __future__ import annotations

import math
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np

from cmommt.mld.cmommt_model.coop import block_starts
from cmommt.mld.cmommt_model.layout import ModelLayout
from cmommt.mld.cmommt_model.params import polygon_directions
from cmommt.mld.cmommt_model.plan import CmommtPlan, FeasibilityReport
from cmommt.sim.dynamics import double_integrator, target_prediction


class ModelChecks(ModelLayout):
    """Independent checks of a plan: cost (18) from the equations and feasibility."""

    if TYPE_CHECKING:  # pragma: no cover
        def initial_state(self, robots: np.ndarray, targets: np.ndarray) -> np.ndarray: ...

        def predict_targets(self, x0: np.ndarray) -> np.ndarray: ...

        def state_bounds(self, robots: np.ndarray, targets: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...

        def _cheapest_b(self, d: np.ndarray, in_range: np.ndarray) -> np.ndarray: ...

    def polygon_distances(self, plan: CmommtPlan) -> np.ndarray:
        """``(N+1, n_R, n_T)`` smallest ``d`` satisfying (8) for the plan's positions."""
        diff = plan.robot_states[:, None, :, 0:2] - plan.target_states[None, :, :, 0:2]
        proj = diff @ self._dirs_d.T  # (nR, nT, N+1, n_d)
        return proj.max(axis=-1).transpose(2, 0, 1)

    def evaluate_cost(self, plan: CmommtPlan, *, from_states: bool = True,
                      range_tol: float | None = None) -> float:
        """Cost (18) of a plan, recomputed from the equations rather than from ``c @ x``.

        Parameters
        ----------
        plan : CmommtPlan
        from_states : bool
            True: derive ``d`` (8), ``b`` (9), ``s`` (11) and ``h`` (13) from the planned
            positions alone, the values the minimisation drives them to.  False: sum (18)
            over the plan's own ``s``, ``h`` and ``u``.
        range_tol : float, optional
            Slack on ``d <= R1`` when deriving ``b``; the solver's integrality tolerance
            (1e-6) times the big-M of (10) by default, since that is how far a reported
            ``b = 1`` may stretch ``d``.
        """
        p = self.params
        g: np.ndarray | None = None
        if from_states:
            tol = 1e-6 * (self.big_m.m_obs + 1.0) if range_tol is None else range_tol
            d = self.polygon_distances(plan)
            in_range = d <= p.r1_model + tol                   # (N+1, nR, nT)
            if p.centring:  # the binaries the minimisation picks for these positions
                b = self._cheapest_b(d, in_range.astype(float))
                observed = b.any(axis=1)
                g = b * d
            else:
                observed = in_range.any(axis=1)                # (N+1, nT)
            s = (~observed).astype(float)
            h = s[:, None, :] * d
        else:
            s, h, g = plan.s, plan.h, plan.g
        cost = float(p.q_delta * s.sum() + p.q_z * h.sum() + p.q_u * np.abs(plan.inputs).sum())
        if p.centring:
            if g is None:
                raise ValueError("the plan has no centring variables g, but the model has")
            cost += float(p.q_center * (self._g_weights[:, None, None] * g).sum())
        return cost

    def check_feasible(self, plan: CmommtPlan, tol: float = 1e-6,
                       robots: np.ndarray | None = None,
                       targets: np.ndarray | None = None) -> FeasibilityReport:
        """Check eqs. (2)-(14) directly on the plan's arrays.

        Violations of rows measured in length or speed units are divided by
        ``big_m.d_max`` (so ``tol`` is relative to the model's length scale, which covers the
        big-M slack an integrality tolerance allows); dimensionless rows (12) and
        binarity are absolute.  When ``robots``/``targets`` are given, ``x(0)`` is checked
        against them (after the same projection as :meth:`initial_state`).
        """
        p, bm = self.params, self.big_m
        L = bm.d_max
        N = self.horizon
        xr, xt, u = plan.robot_states, plan.target_states, plan.inputs
        b, s, d, h = plan.b, plan.s, plan.d, plan.h
        v: dict[str, float] = {}

        def worst(x: np.ndarray) -> float:
            return float(np.max(x, initial=0.0))

        Ar, Br = double_integrator(p.dt)
        At = target_prediction(p.dt, p.rho)
        pred_r = xr[:, :-1] @ Ar.T + u @ Br.T
        v["(2) robot dynamics"] = worst(np.abs(xr[:, 1:] - pred_r)) / L
        v["(3) target prediction"] = worst(np.abs(xt[:, 1:] - xt[:, :-1] @ At.T)) / L
        if robots is not None or targets is not None:
            if robots is None or targets is None:
                raise ValueError("give both robots and targets to check x(0), or neither")
            x0 = self.initial_state(robots, targets)
            got = np.concatenate([xr[:, 0].ravel(), xt[:, 0].ravel()])
            v["x(0) = measurement"] = worst(np.abs(got - x0)) / L
        ws = polygon_directions(p.n_s)
        v["(4) work area (robots, k>=1)"] = worst(xr[:, 1:, 0:2] @ ws.T - p.work_radius) / L
        v["(6) robot position bounds"] = worst(np.abs(xr[:, 1:, 0:2]) - bm.robot_radius) / L
        v["(6) robot velocity bounds"] = worst(np.abs(xr[:, 1:, 2:4]) - p.v_max) / L
        if p.velocity_constraint == "polygon":
            wv = polygon_directions(p.n_v)
            v["speed polygon"] = worst(xr[:, 1:, 2:4] @ wv.T
                                       - p.v_max * math.cos(math.pi / p.n_v)) / L
        v["(7) input bounds"] = worst(np.abs(u) - p.u_max) / L
        dmin = self.polygon_distances(plan)
        v["(8) distances"] = worst(dmin - d) / L
        v["(10) observation"] = worst(d - p.r1_model - bm.m_obs * (1.0 - b)) / L
        sb = b.sum(axis=1)  # (N+1, nT)
        v["(12) s upper"] = worst(1.0 - sb - s)
        m_low = 1.0 - self.n_robots
        v["(12) s lower"] = worst(p.epsilon + (m_low - p.epsilon) * (1.0 - s) - (1.0 - sb))
        S = s[:, None, :]
        v["(14) h <= M s"] = worst(h - bm.d_max * S) / L
        v["(14) h <= d"] = worst(h - d) / L
        v["(14) h >= d - M(1-s)"] = worst(d - bm.d_max * (1.0 - S) - h) / L
        v["h >= 0, d <= d_max"] = max(worst(-h), worst(d - bm.d_max), worst(-d)) / L
        if p.centring:
            if plan.g is None:
                raise ValueError("the plan has no centring variables g, but the model has")
            g = plan.g
            v["centring g >= d - M(1-b)"] = worst(d - bm.d_max * (1.0 - b) - g) / L
            v["centring g >= 0"] = worst(-g) / L
        if p.input_blocks is not None:
            starts = set(block_starts(p.input_blocks).tolist())
            held = [k for k in range(N - 1) if k + 1 not in starts]
            v["input blocks"] = worst(np.abs(u[:, held] - u[:, [k + 1 for k in held]])) / L
        bins = np.concatenate([b.ravel(), s.ravel()])
        v["binarity"] = max(worst(np.abs(bins - np.round(bins))), worst(-bins), worst(bins - 1))
        if xr.shape[1] != N + 1:
            raise ValueError(f"plan has {xr.shape[1]} stages, expected {N + 1}")
        return FeasibilityReport(violations=MappingProxyType(v), tol=float(tol))
