"""The CMOMMT MILP, built once per size; per-call state writing and decoding."""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np
import scipy.sparse as sp

from cmommt.errors import ConfigError
from cmommt.mld.cftoc import CFTOCProblem, build_cftoc
from cmommt.mld.cmommt_model.certify import PatternCertificate
from cmommt.mld.cmommt_model.coop import TargetWeighting, with_input_blocks
from cmommt.mld.cmommt_model.formulation import Formulation
from cmommt.mld.cmommt_model.params import (
    BigM,
    CmommtModelParams,
    polygon_directions,
)
from cmommt.mld.cmommt_model.plan import CmommtPlan
from cmommt.mld.cmommt_model.starts import ModelStarts
from cmommt.mld.cmommt_model.system import cmommt_mld_system, row_blocks
from cmommt.mld.cmommt_model.update import StateSession, StateUpdate
from cmommt.mld.cmommt_model.verify import ModelChecks
from cmommt.sim.dynamics import double_integrator, target_prediction
from cmommt.solvers.milp import MILP
from cmommt.validation import check_int

# --------------------------------------------------------------------------- model
#: Largest n_R, n_T and N of one model (far above what solves in a control period; the cap
#: turns an absurd size into a one-line error instead of a memory blow-up).
MAX_MODEL_COUNT = 1000


def _check_count(name: str, value: Any) -> int:
    return check_int(name, value, 1, MAX_MODEL_COUNT)


class CmommtMILPModel(ModelStarts, ModelChecks, TargetWeighting, PatternCertificate):
    """The CMOMMT MILP for ``n_R`` robots, ``n_T`` targets and horizon ``N``, built once.

    Parameters
    ----------
    n_robots, n_targets : int
        Model size, >= 1 each.
    horizon : int
        Prediction horizon ``N`` >= 1.
    params : CmommtModelParams, optional
        Model parameters (what the model means; the seed's by default).
    formulation : Formulation, optional
        How it is written for the solver (the exact speed-ups; the seed's plain one by
        default).

    Attributes
    ----------
    system : MLDSystem
        One stage of the model.
    cftoc : CFTOCProblem
        The transcription (index maps ``x_idx``, ``u_idx``, ``delta_idx``, ``z_idx``).
    milp : MILP
        The MILP; ``x(0)`` is free within the model bounds until a state is written.
    big_m : BigM
        The big-M constants.
    build_time : float
        [s] Wall time of the construction.
    """

    def __init__(self, n_robots: int, n_targets: int, horizon: int,
                 params: CmommtModelParams | None = None,
                 formulation: Formulation | None = None) -> None:
        t0 = time.perf_counter()
        self.n_robots = _check_count("n_robots", n_robots)
        self.n_targets = _check_count("n_targets", n_targets)
        self.horizon = _check_count("horizon", horizon)
        self.params = CmommtModelParams() if params is None else params
        if not isinstance(self.params, CmommtModelParams):
            raise ConfigError("params", f"must be a CmommtModelParams, got {type(params).__name__}")
        self.formulation = Formulation() if formulation is None else formulation
        if not isinstance(self.formulation, Formulation):
            raise ConfigError("formulation", "must be a Formulation, got "
                              f"{type(formulation).__name__}")
        nr, nt, N, p = self.n_robots, self.n_targets, self.horizon, self.params
        f = self.formulation
        self.big_m = BigM.for_model(p, N)
        self.system = cmommt_mld_system(nr, nt, p, N, f)
        n_aux = nr * nt
        Q2 = sp.diags(np.concatenate([np.zeros(n_aux), np.full(nt, p.q_delta)]))
        q3 = [np.zeros(n_aux), np.full(n_aux, p.q_z)]
        if p.centring:
            q3.append(np.full(n_aux, p.q_center))
        Q3 = sp.diags(np.concatenate(q3))
        Q1 = sp.identity(2 * nr) * p.q_u
        # Terminal stage: (18) sums s and h over k = 0..N; (4) then also binds x(N).
        self.cftoc: CFTOCProblem = build_cftoc(self.system, N, Q1=Q1, Q2=Q2, Q3=Q3,
                                               terminal_stage=True)
        milp = self.cftoc.milp
        na = nr * nt
        self._b_cols = self.cftoc.delta_idx[:, :na]          # (N+1, nR*nT), robot-major
        self._s_cols = self.cftoc.delta_idx[:, na:]          # (N+1, nT)
        self._d_cols = self.cftoc.z_idx[:, :na]
        self._h_cols = self.cftoc.z_idx[:, na:2 * na]
        self._g_cols = self.cftoc.z_idx[:, 2 * na:]          # empty without centring
        self._g_weights = p.center_weights(N) if p.centring else np.zeros(N + 1)
        if p.centring and p.center_weighting != "uniform":
            c = milp.c.copy()
            c[self._g_cols] = p.q_center * self._g_weights[:, None]
            milp = dataclasses.replace(milp, c=c)
            self.cftoc = dataclasses.replace(self.cftoc, milp=milp)
        self._robot_cols = self.cftoc.x_idx[:, :4 * nr]      # (N+1, 4 nR)
        self._target_cols = self.cftoc.x_idx[:, 4 * nr:]     # (N+1, 4 nT)
        if f.continuous_s:
            integrality = milp.integrality.copy()
            integrality[self._s_cols.ravel()] = 0
            milp = dataclasses.replace(milp, integrality=integrality)
            self.cftoc = dataclasses.replace(self.cftoc, milp=milp)
        if p.input_blocks is not None:
            milp = with_input_blocks(milp, self.cftoc.u_idx, p.input_blocks)
            self.cftoc = dataclasses.replace(self.cftoc, milp=milp)
        self.milp: MILP = milp
        self._dirs_d = polygon_directions(p.n_d)
        self._A_r, self._B_r = double_integrator(p.dt)
        self._A_t = target_prediction(p.dt, p.rho)
        # Columns written per call: x(0) always, then what the options add (fixed order).
        cols = [self.cftoc.initial_state_columns]
        if f.fixed_targets:
            cols.append(self._target_cols[1:].ravel())
        if f.reach_bounds:
            cols += [self._robot_cols[1:].ravel(), self._d_cols.ravel(), self._h_cols.ravel(),
                     self._b_cols.ravel()]
        self._write_cols = np.concatenate(cols)
        self._coef_rows, self._coef_cols = self._per_call_entries()
        self.build_time = time.perf_counter() - t0

    def _stage_rows(self, block: str, per: int = 1, offset: int = 0) -> np.ndarray:
        """``(N+1, count)`` MILP rows of one block of :func:`row_blocks`, every ``per``-th
        row from ``offset`` within it (all stages carry these rows)."""
        first, n = row_blocks(self.n_robots, self.n_targets, self.params, self.formulation)[block]
        return self.cftoc.ineq_idx[:, first + offset:first + n:per]

    def _per_call_entries(self) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """Rows and columns, each ``(N+1, n_R n_T)``, of the coefficients written per call."""
        p, f = self.params, self.formulation
        rows: dict[str, np.ndarray] = {}
        cols: dict[str, np.ndarray] = {}
        s_pair = np.tile(self._s_cols, (1, self.n_robots))   # s_t for pair r nT + t
        if f.call_big_m:
            rows["obs"], cols["obs"] = self._stage_rows("obs"), self._b_cols
            keep_h = not f.drop_nonbinding_rows
            rows["h_lower"] = self._stage_rows("h14", 3, 2) if keep_h else self._stage_rows("h14")
            cols["h_lower"] = s_pair
            if keep_h:
                rows["h_upper"], cols["h_upper"] = self._stage_rows("h14", 3, 0), s_pair
            if p.centring:
                rows["centring"], cols["centring"] = self._stage_rows("centring"), self._b_cols
        if f.envelope_cuts:
            rows["env_h"], cols["env_h"] = self._stage_rows("env_h"), s_pair
            if p.centring:
                rows["env_g"], cols["env_g"] = self._stage_rows("env_g"), self._b_cols
        return rows, cols

    # ------------------------------------------------------------------ state
    def initial_state(self, robots: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """The ``x(0)`` vector for measured ``(n_R, 4)`` robot and ``(n_T, 4)`` target states.

        Targets outside the model's domain (position beyond the polygon circumradius, or
        speed above ``target_speed``) are projected into it so that the big-M constants stay
        valid; targets inside it, including those predicted to leave the area, are unchanged.

        Raises
        ------
        ValueError
            On wrong shapes, non-finite values, or a robot farther than
            ``big_m.target_radius`` from the centre (outside every state the model covers).
        """
        robots = np.array(robots, dtype=float)
        targets = np.array(targets, dtype=float)
        for name, arr, n in (("robots", robots, self.n_robots),
                             ("targets", targets, self.n_targets)):
            if arr.shape != (n, 4):
                raise ValueError(f"{name} has shape {arr.shape}, expected ({n}, 4)")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be finite")
        bm = self.big_m
        r_rob = np.hypot(robots[:, 0], robots[:, 1])
        if np.any(r_rob > bm.target_radius):
            r = int(np.argmax(r_rob))
            raise ValueError(f"robot {r} is at radius {r_rob[r]:.6g}, outside the model domain "
                             f"(radius {bm.target_radius:.6g})")
        pos_r = np.hypot(targets[:, 0], targets[:, 1])
        # Dividing by max(|p|, R) gives min(1, R/|p|) without an overflow near the origin.
        scale = bm.robot_radius / np.maximum(pos_r, max(bm.robot_radius, 1e-300))
        targets[:, 0:2] *= scale[:, None]
        speed = np.hypot(targets[:, 2], targets[:, 3])
        vmax_t = self.params.target_speed
        targets[:, 2:4] *= (vmax_t / np.maximum(speed, max(vmax_t, 1e-300)))[:, None]
        return np.concatenate([robots.ravel(), targets.ravel()])

    def predict_targets(self, x0: np.ndarray) -> np.ndarray:
        """``(n_T, N+1, 4)`` target states of eq. (3) from the ``x(0)`` vector."""
        xt = np.empty((self.n_targets, self.horizon + 1, 4))
        xt[:, 0] = x0[4 * self.n_robots:].reshape(self.n_targets, 4)
        for k in range(self.horizon):
            xt[:, k + 1] = xt[:, k] @ self._A_t.T
        return xt

    def robot_reach(self, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)``, each ``(n_R, N+1, 4)``: per-component bounds on each robot's state.

        Per axis, ``|u| <= u_max`` and ``|v(k)| <= v_max`` (``k >= 1``) give the exact range
        ``v(k) in [max(-v_max, v0 - k u dt), min(v_max, v0 + k u dt)]``; both ends are reached
        together by full acceleration (braking) until the speed bound, so the position range
        is ``p0 + dt sum_{j<k} (v_hi(j) + v_hi(j+1)) / 2`` and its mirror.  Positions are then
        clipped to the box ``|p_i| <= R_poly`` of (6).  The work-area polygon (4) and the speed
        polygon only shrink the true set, so these are valid bounds of every feasible plan.
        """
        p, N, nr = self.params, self.horizon, self.n_robots
        xr0 = x0[:4 * nr].reshape(nr, 1, 4)
        k = np.arange(N + 1)[None, :, None]
        dv = k * p.u_max * p.dt
        v_hi = np.minimum(xr0[..., 2:4] + dv, p.v_max)
        v_lo = np.maximum(xr0[..., 2:4] - dv, -p.v_max)
        v_hi[:, 0] = v_lo[:, 0] = xr0[:, 0, 2:4]
        step_hi = 0.5 * p.dt * (v_hi[:, :-1] + v_hi[:, 1:])
        step_lo = 0.5 * p.dt * (v_lo[:, :-1] + v_lo[:, 1:])
        zero = np.zeros((nr, 1, 2))
        p_hi = xr0[..., 0:2] + np.concatenate([zero, np.cumsum(step_hi, axis=1)], axis=1)
        p_lo = xr0[..., 0:2] + np.concatenate([zero, np.cumsum(step_lo, axis=1)], axis=1)
        r_poly = self.big_m.robot_radius
        p_hi[:, 1:] = np.minimum(p_hi[:, 1:], r_poly)
        p_lo[:, 1:] = np.maximum(p_lo[:, 1:], -r_poly)
        return (np.concatenate([p_lo, v_lo], axis=2), np.concatenate([p_hi, v_hi], axis=2))

    def distance_bounds(self, x0: np.ndarray, xt: np.ndarray | None = None
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(r_lo, r_hi, d_lo, d_hi)`` for the ``x(0)`` vector ``x0``.

        ``r_lo``, ``r_hi`` ``(n_R, N+1, 4)`` are :meth:`robot_reach`; ``d_lo``, ``d_hi``
        ``(N+1, n_R, n_T)`` bound the polygonal distance (8) between each robot's reachable
        box and each predicted target, padded for round-off (``d_lo >= 0``, ``d_hi <= d_max``).
        """
        bm = self.big_m
        if xt is None:
            xt = self.predict_targets(x0)
        r_lo, r_hi = self.robot_reach(x0)                       # (nR, N+1, 4)
        pad = 1e-7 * bm.d_max + 1e-6                            # round-off only
        centre = 0.5 * (r_lo[..., 0:2] + r_hi[..., 0:2])        # (nR, N+1, 2)
        half = 0.5 * (r_hi[..., 0:2] - r_lo[..., 0:2])
        W = self._dirs_d
        # Polygonal distance (8) between a robot box and a predicted target point.
        proj = (centre[:, None] - xt[None, :, :, 0:2]) @ W.T   # (nR, nT, N+1, n_d)
        spread = (half @ np.abs(W).T)[:, None]                 # (nR, 1, N+1, n_d)
        d_hi = np.minimum((proj + spread).max(axis=-1), bm.d_max) + pad
        d_lo = np.maximum((proj - spread).max(axis=-1) - pad, 0.0)
        d_hi = np.maximum(d_hi, d_lo)
        return r_lo, r_hi, d_lo.transpose(2, 0, 1), d_hi.transpose(2, 0, 1)

    def state_update(self, robots: np.ndarray, targets: np.ndarray) -> StateUpdate:
        """Everything one call writes into a live session for the measured states.

        The seed's plain formulation writes the bounds of ``x(0)`` only; ``fixed_targets`` and
        ``reach_bounds`` add column bounds, ``call_big_m`` row bounds and coefficients,
        ``envelope_cuts`` coefficients.  Every call writes the same bounds, so it overwrites
        all that the previous call wrote; coefficients of a ``b`` that ``reach_bounds`` fixes
        to 0 are left as they are (they multiply 0).
        """
        x0 = self.initial_state(robots, targets)
        p, f = self.params, self.formulation
        plain = not (f.fixed_targets or f.reach_bounds or f.call_big_m or f.envelope_cuts)
        if plain:
            return StateUpdate(self.cftoc.initial_state_columns, x0, x0.copy())
        lo_parts, hi_parts = [x0], [x0]
        xt = self.predict_targets(x0)
        if f.fixed_targets:
            fixed = xt[:, 1:].transpose(1, 0, 2).ravel()       # (N, nT, 4) stage-major
            lo_parts.append(fixed)
            hi_parts.append(fixed)
        d_lo: np.ndarray = np.zeros(0)
        d_hi: np.ndarray = np.zeros(0)
        far: np.ndarray = np.zeros(0, dtype=bool)
        if f.reach_bounds or f.call_big_m or f.envelope_cuts:
            r_lo, r_hi, d_lo, d_hi = self.distance_bounds(x0, xt)   # (N+1, nR, nT)
            d_lo, d_hi = d_lo.reshape(self.horizon + 1, -1), d_hi.reshape(self.horizon + 1, -1)
        if f.reach_bounds:
            pad = 1e-7 * self.big_m.d_max + 1e-6
            lo_parts.append(r_lo[:, 1:].transpose(1, 0, 2).ravel() - pad)
            hi_parts.append(r_hi[:, 1:].transpose(1, 0, 2).ravel() + pad)
            lo_parts += [d_lo.ravel(), np.zeros(d_hi.size)]
            hi_parts += [d_hi.ravel(), d_hi.ravel()]
            # b = 1 needs d <= R1 (10); beyond R1 + the integrality slack it is 0.
            far = d_lo > p.r1_model + 1e-6 * (self.big_m.m_obs + 1.0)
            lo_parts.append(np.zeros(far.size))
            hi_parts.append(np.where(far, 0.0, 1.0).ravel())
        cols, lo, hi = self._write_cols, np.concatenate(lo_parts), np.concatenate(hi_parts)
        if not (f.call_big_m or f.envelope_cuts):
            return StateUpdate(cols, lo, hi)
        rows: list[str] = []
        vals: list[np.ndarray] = []
        rhs_rows: list[np.ndarray] = []
        rhs: list[np.ndarray] = []
        if f.call_big_m:
            m_obs = np.maximum(d_hi - p.r1_model, 0.0)
            big = {"obs": m_obs, "h_lower": d_hi, "h_upper": -d_hi, "centring": d_hi}
            for name in ("obs", "h_lower", "h_upper", "centring"):
                if name in self._coef_rows:
                    rows.append(name)
                    vals.append(big[name])
            # Right-hand sides: d + M b <= R1 + M, -h + d + M s <= M, d - g + M b <= M.
            rhs_rows += [self._coef_rows["obs"], self._coef_rows["h_lower"]]
            rhs += [p.r1_model + m_obs, d_hi]
            if "centring" in self._coef_rows:
                rhs_rows.append(self._coef_rows["centring"])
                rhs.append(d_hi)
        if f.envelope_cuts:
            for name in ("env_h", "env_g"):
                if name in self._coef_rows:
                    rows.append(name)
                    vals.append(d_lo)
        # Where reach_bounds fixes b = 0, a coefficient of b multiplies 0: it need not be
        # written (the right-hand side, written always, keeps the row valid).
        keep = [~far if f.reach_bounds and n in ("obs", "centring", "env_g")
                else np.ones(v.shape, bool) for n, v in zip(rows, vals)]
        coef_rows = np.concatenate([self._coef_rows[n][k] for n, k in zip(rows, keep)])
        coef_cols = np.concatenate([self._coef_cols[n][k] for n, k in zip(rows, keep)])
        coef_vals = np.concatenate([v[k] for v, k in zip(vals, keep)])
        row_idx = np.concatenate([r.ravel() for r in rhs_rows]) if rhs_rows else np.zeros(0, np.int64)
        row_hi = np.concatenate([v.ravel() for v in rhs]) if rhs else np.zeros(0)
        return StateUpdate(cols, lo, hi, row_idx, np.full(row_idx.size, -np.inf), row_hi,
                           coef_rows, coef_cols, coef_vals)

    def state_bounds(self, robots: np.ndarray, targets: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(col_idx, lo, hi)``: the column bounds of :meth:`state_update`."""
        up = self.state_update(robots, targets)
        return up.col_idx, up.col_lower, up.col_upper

    def write_state(self, session: StateSession, robots: np.ndarray,
                    targets: np.ndarray) -> None:
        """Write the measured states into a live solver session (:meth:`state_update`)."""
        self.state_update(robots, targets).write(session)

    def milp_for_state(self, robots: np.ndarray, targets: np.ndarray) -> MILP:
        """A copy of :attr:`milp` with the measured states written (for one-off solves)."""
        return self.state_update(robots, targets).applied_to(self.milp)

    # ------------------------------------------------------------------ decode
    def decode(self, x: np.ndarray) -> CmommtPlan:
        """Split a MILP solution vector into a :class:`CmommtPlan`."""
        sol = self.cftoc.decode(x)
        nr, nt, N = self.n_robots, self.n_targets, self.horizon
        xs = sol.x.reshape(N + 1, nr + nt, 4)
        na = nr * nt
        b = sol.delta[:, :na].reshape(N + 1, nr, nt)
        s = sol.delta[:, na:].copy()
        d = sol.z[:, :na].reshape(N + 1, nr, nt)
        h = sol.z[:, na:2 * na].reshape(N + 1, nr, nt)
        p, f = self.params, self.formulation
        g = sol.z[:, 2 * na:].reshape(N + 1, nr, nt) if p.centring else None
        objective = sol.objective
        if f.canonical_s_h:
            # s and h are only bounded from below here: rebuild (11) and (13) from b and d.
            # Never costlier than the solver's vector; the objective is that of the plan.
            s = (b.sum(axis=1) < 0.5).astype(float)
            h = s[:, None, :] * d
            objective = float(p.q_delta * s.sum() + p.q_z * h.sum()
                              + p.q_u * np.abs(sol.u).sum())
            if g is not None:
                g = np.round(b) * d
                objective += float(p.q_center * (self._g_weights[:, None, None] * g).sum())
        return CmommtPlan(
            inputs=sol.u.reshape(N, nr, 2).transpose(1, 0, 2).copy(),
            robot_states=xs[:, :nr].transpose(1, 0, 2).copy(),
            target_states=xs[:, nr:].transpose(1, 0, 2).copy(),
            b=b, s=s, d=d, h=h, objective=objective, g=g,
        )
