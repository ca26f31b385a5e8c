"""Model options for cooperative planning: per-call target weights and move blocking.

Both are off in the seed's model and leave it unchanged when off.

Per-call target weights (``CmommtModelParams.target_weights``)
    The terms (15) and (16) of target ``t`` at step ``k`` are multiplied by weights
    ``w^s_t(k)``, ``w^h_t(k)`` >= 0 written into the objective at every call
    (:class:`TargetWeights`, through the session's ``set_objective``), so the cost becomes
    ``sum_k sum_t (q_delta w^s_t(k) s_t(k) + q_z w^h_t(k) sum_r h_rt(k))`` + (17) + centring.
    A weight of 0 makes the pair ``(t, k)`` worth nothing: a target that a teammate's plan
    already observes at step ``k`` then brings no reward at step ``k`` (division of
    labour), and a target with ``w^s = 0`` everywhere and ``w^h > 0`` only at ``k = N`` is
    a terminal pull: the plan is charged its distance at the end of the horizon unless it
    ends within R1 of it.  A call without weights writes all ones (the plain cost).

Move blocking (``CmommtModelParams.input_blocks``)
    The horizon is split into consecutive blocks of the given lengths (summing to ``N``)
    and the input is held constant within each block by equality rows
    ``u(k) - u(k+1) = 0``.  This keeps the binaries of every step but reduces the inputs
    to one per block, so a longer horizon costs fewer degrees of freedom.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import scipy.sparse as sp

from cmommt.errors import ConfigError
from cmommt.mld.cmommt_model.layout import ModelLayout
from cmommt.solvers.milp import MILP

__all__ = ["TargetWeights", "block_starts", "with_input_blocks"]


@dataclass(frozen=True, eq=False)
class TargetWeights:
    """Per-call weights of the target terms (15) and (16) of one planning call.

    Attributes
    ----------
    count : (N+1, n_T) array
        Weight >= 0 of ``s_t(k)`` in (15) (1 = the plain cost).
    distance : (N+1, n_T) array
        Weight >= 0 of ``h_rt(k)`` in (16), the same for every robot.
    """

    count: np.ndarray
    distance: np.ndarray

    def __post_init__(self) -> None:
        for name in ("count", "distance"):
            arr = np.array(getattr(self, name), dtype=float)
            if arr.ndim != 2:
                raise ValueError(f"TargetWeights.{name} must be a (N+1, n_T) array, "
                                 f"got shape {arr.shape}")
            if not np.all(np.isfinite(arr)) or arr.min(initial=0.0) < 0.0:
                raise ValueError(f"TargetWeights.{name} must be finite and >= 0")
            object.__setattr__(self, name, arr)
        if self.count.shape != self.distance.shape:
            raise ValueError(f"TargetWeights: count {self.count.shape} and distance "
                             f"{self.distance.shape} differ in shape")

    @classmethod
    def ones(cls, horizon: int, n_targets: int) -> TargetWeights:
        """The plain cost (every weight 1)."""
        one = np.ones((horizon + 1, n_targets))
        return cls(one, one.copy())

    @classmethod
    def uniform(cls, weights: np.ndarray) -> TargetWeights:
        """The same ``(N+1, n_T)`` weights for both terms."""
        w = np.asarray(weights, dtype=float)
        return cls(w, w.copy())


def block_starts(blocks: tuple[int, ...]) -> np.ndarray:
    """``(len(blocks),)`` first step of each block."""
    return np.concatenate([[0], np.cumsum(blocks)[:-1]]).astype(int)


def with_input_blocks(milp: MILP, u_idx: np.ndarray, blocks: tuple[int, ...]) -> MILP:
    """``milp`` plus the rows ``u(k) - u(k+1) = 0`` holding the input within each block.

    Parameters
    ----------
    milp : MILP
    u_idx : (N, m) int array
        Columns of the inputs per step.
    blocks : tuple of int
        Block lengths, summing to ``N``.
    """
    N, m = u_idx.shape
    if sum(blocks) != N:
        raise ConfigError("input_blocks", f"must sum to the horizon N = {N}, got "
                          f"{list(blocks)!r} (sum {sum(blocks)})")
    held = [k for k0, n in zip(block_starts(blocks), blocks) for k in range(k0, k0 + n - 1)]
    if not held:
        return milp
    ks = np.repeat(np.asarray(held), m)
    comp = np.tile(np.arange(m), len(held))
    n_rows = ks.size
    rows = np.repeat(np.arange(n_rows), 2)
    cols = np.column_stack([u_idx[ks, comp], u_idx[ks + 1, comp]]).ravel()
    vals = np.tile([1.0, -1.0], n_rows)
    extra = sp.csr_matrix((vals, (rows, cols)), shape=(n_rows, milp.num_cols))
    names = milp.row_names + tuple(f"block_u{c}[{k}]" for k, c in zip(ks, comp)) \
        if milp.row_names else ()
    zero = np.zeros(n_rows)
    return dataclasses.replace(milp, A=sp.vstack([milp.A, extra], format="csr"),
                               row_lower=np.concatenate([milp.row_lower, zero]),
                               row_upper=np.concatenate([milp.row_upper, zero]),
                               row_names=names)


class ObjectiveSession(Protocol):
    """What :meth:`TargetWeighting.write_weights` needs of a solver session."""

    def set_objective(self, idx: np.ndarray, coeffs: np.ndarray) -> None: ...


class TargetWeighting(ModelLayout):
    """Writing :class:`TargetWeights` into a live session (mixed into the model)."""

    def weight_objective(self, weights: TargetWeights | None) -> tuple[np.ndarray, np.ndarray]:
        """``(col_idx, coeffs)``: the objective coefficients of ``s`` and ``h`` for ``weights``.

        Raises
        ------
        ValueError
            The model has no per-call weights (``target_weights`` off), or the weights'
            shape is not ``(N+1, n_T)``.
        """
        p = self.params
        if not p.target_weights:
            raise ValueError("this model has no per-call target weights "
                             "(CmommtModelParams.target_weights is off)")
        shape = (self.horizon + 1, self.n_targets)
        w = TargetWeights.ones(self.horizon, self.n_targets) if weights is None else weights
        if w.count.shape != shape:
            raise ValueError(f"target weights have shape {w.count.shape}, expected {shape}")
        dist = np.broadcast_to(w.distance[:, None, :], (shape[0], self.n_robots, shape[1]))
        coeffs = np.concatenate([p.q_delta * w.count.ravel(),
                                 p.q_z * dist.reshape(shape[0], -1).ravel()])
        return self._weight_cols, coeffs

    @functools.cached_property
    def _weight_cols(self) -> np.ndarray:
        """The columns of ``s`` and ``h``, the same at every call: built once, read-only."""
        idx = np.concatenate([self._s_cols.ravel(), self._h_cols.ravel()])
        idx.flags.writeable = False
        return idx

    def write_weights(self, session: ObjectiveSession, weights: TargetWeights | None) -> None:
        """Write the objective of ``weights`` (all ones when None) into a live session."""
        idx, coeffs = self.weight_objective(weights)
        session.set_objective(idx, coeffs)
