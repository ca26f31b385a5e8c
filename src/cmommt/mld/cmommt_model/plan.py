"""A decoded plan of the CMOMMT model and the report of its feasibility check."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np


# --------------------------------------------------------------------------- plan
@dataclass(frozen=True, eq=False)
class CmommtPlan:
    """A decoded solution of the CMOMMT MILP.

    Attributes
    ----------
    inputs : (n_R, N, 2) array
        Accelerations ``u_r(k)``, ``k = 0..N-1``.
    robot_states : (n_R, N+1, 4) array
        ``(x, y, v_x, v_y)`` of each robot, ``k = 0..N``.
    target_states : (n_T, N+1, 4) array
        Predicted target states, eq. (3).
    b : (N+1, n_R, n_T) array
        Observation binaries of eq. (10) (0/1).
    s : (N+1, n_T) array
        Unobserved-target binaries of eq. (12) (0/1).
    d : (N+1, n_R, n_T) array
        Polygonal distances, eq. (8) (only their lower bound is tight where it matters).
    h : (N+1, n_R, n_T) array
        ``h = s d``, eq. (13).
    objective : float
        MILP objective ``c @ x`` of the solution, i.e. (18).
    g : (N+1, n_R, n_T) array or None
        Centring variables ``g = b d`` (None when the model has no centring cost).
    """

    inputs: np.ndarray
    robot_states: np.ndarray
    target_states: np.ndarray
    b: np.ndarray
    s: np.ndarray
    d: np.ndarray
    h: np.ndarray
    objective: float
    g: np.ndarray | None = None

    @property
    def first_input(self) -> np.ndarray:
        """``(n_R, 2)`` accelerations to apply now (receding horizon)."""
        return self.inputs[:, 0, :]


@dataclass(frozen=True)
class FeasibilityReport:
    """Largest scaled violation per equation of a plan.

    See :meth:`CmommtMILPModel.check_feasible`.
    """

    violations: Mapping[str, float]
    tol: float

    @property
    def ok(self) -> bool:
        return all(v <= self.tol for v in self.violations.values())

    def __bool__(self) -> bool:
        return self.ok

    def failed(self) -> dict[str, float]:
        """The equations violated beyond ``tol``."""
        return {k: v for k, v in self.violations.items() if v > self.tol}
