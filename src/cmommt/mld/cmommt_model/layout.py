"""What the model's mixins read: the attributes :class:`CmommtMILPModel` sets when it builds."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only
    import numpy as np

    from cmommt.mld.cftoc import CFTOCProblem
    from cmommt.mld.cmommt_model.formulation import Formulation
    from cmommt.mld.cmommt_model.params import BigM, CmommtModelParams
    from cmommt.solvers.milp import MILP


class ModelLayout:
    """Declared once for every mixin of the model (starts, checks, target weights)."""

    params: CmommtModelParams
    formulation: Formulation
    horizon: int
    n_robots: int
    n_targets: int
    milp: MILP
    cftoc: CFTOCProblem
    big_m: BigM
    _dirs_d: np.ndarray
    """Unit directions of the distance polygon (8)."""
    _A_r: np.ndarray
    _B_r: np.ndarray
    """One robot's discrete double integrator."""
    _b_cols: np.ndarray
    _s_cols: np.ndarray
    _d_cols: np.ndarray
    _h_cols: np.ndarray
    _g_cols: np.ndarray
    """Column indices of the model's b, s, d, h and centring variables."""
    _g_weights: np.ndarray
