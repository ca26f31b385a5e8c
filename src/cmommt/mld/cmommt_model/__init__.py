"""The CMOMMT MLD model of the seed paper, eqs. (2)-(18), as one reusable MILP.

The model of ``n_R`` robots and ``n_T`` targets over horizon ``N`` is written as one
:class:`~cmommt.mld.system.MLDSystem` (:func:`cmommt_mld_system`) and transcribed by the
generic CFTOC layer (:func:`~cmommt.mld.cftoc.build_cftoc`) with a terminal stage, because
the cost (18) sums ``s`` and ``h`` over ``k = 0..N``.  It is built once
(:class:`CmommtMILPModel`); every controller call writes only the measured robot and target
states, as column bounds of ``x(0)``, into a live solver session.

One stage of the MLD system
---------------------------
``x = [x_1 .. x_nR, x_t1 .. x_tnT]`` with ``x_r = (x, y, v_x, v_y)`` (robots first);
``u = [u_1x, u_1y, .., u_nRx, u_nRy]``; ``delta = [b_11, b_12, .., b_nRnT, s_1 .. s_nT]``
(``b`` robot-major); ``z = [d_11 .. d_nRnT, h_11 .. h_nRnT]``, followed by
``g_11 .. g_nRnT`` only when the centring cost is on (``q_center > 0``).

* (1a) block-diagonal: eq. (2) for robots (:func:`cmommt.sim.dynamics.double_integrator`,
  shared with the simulator) and eq. (3) for targets (damped constant velocity).
* (1c) rows: (4) work-area polygon for robots; the optional velocity polygon; (8) distance
  polygon; (10) observation big-M; (12) any-robot logic; (14) product ``h = s d``; with
  ``q_center > 0`` the centring rows ``g >= d - M (1 - b)`` (not in the seed).
* Simple bounds: (6) for robots (positions within the circumradius of the polygon (4),
  velocities ``|v_i| <= v_max``), (7) ``|u_i| <= u_max``, ``0 <= d, h <= d_max``.

Targets are predictions, not decisions: eq. (5) and the bounds (6) are **not** imposed on
targets.  A target predicted to leave the work area is a fact about the prediction that no
robot input can change, so imposing (5) would make the whole MILP infeasible and leave the
robots without a plan.  The big-M constants are sized so that such a target stays admissible.
"""

from cmommt.mld.cmommt_model.coop import TargetWeights
from cmommt.mld.cmommt_model.formulation import (
    EXACT_FORMULATION,
    EXACT_SPEEDUPS,
    SEED_FORMULATION,
    Formulation,
)
from cmommt.mld.cmommt_model.model import MAX_MODEL_COUNT, CmommtMILPModel
from cmommt.mld.cmommt_model.params import (
    MAX_POLYGON_SIDES,
    BigM,
    CenterWeighting,
    CmommtModelParams,
    VelocityConstraint,
    polygon_directions,
)
from cmommt.mld.cmommt_model.plan import CmommtPlan, FeasibilityReport
from cmommt.mld.cmommt_model.system import cmommt_mld_system

__all__ = [
    "EXACT_FORMULATION",
    "EXACT_SPEEDUPS",
    "MAX_MODEL_COUNT",
    "MAX_POLYGON_SIDES",
    "BigM",
    "CenterWeighting",
    "CmommtMILPModel",
    "CmommtModelParams",
    "CmommtPlan",
    "FeasibilityReport",
    "Formulation",
    "TargetWeights",
    "VelocityConstraint",
    "cmommt_mld_system",
    "SEED_FORMULATION",
    "polygon_directions",
]
