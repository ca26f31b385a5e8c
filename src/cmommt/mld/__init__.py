"""Mixed logical dynamical (MLD) systems and their MILP transcriptions.

The MILP data class itself (:class:`cmommt.solvers.milp.MILP`) belongs to the solver layer
below this one.

* :mod:`cmommt.mld.system` -- :class:`MLDSystem`, eqs. (1a)-(1c) of the seed paper;
* :mod:`cmommt.mld.cftoc` -- the CFTOC problem (19) of an MLD system as one sparse MILP;
* :mod:`cmommt.mld.cmommt_model` -- the CMOMMT MLD model, eqs. (2)-(18), built once and
  updated per controller call.
"""

from cmommt.mld.cftoc import CFTOCProblem, CFTOCSolution, build_cftoc
from cmommt.mld.cmommt_model import (
    BigM,
    CmommtMILPModel,
    CmommtModelParams,
    CmommtPlan,
    FeasibilityReport,
    cmommt_mld_system,
    polygon_directions,
)
from cmommt.mld.system import MLDSystem

__all__ = [
    "BigM",
    "CFTOCProblem",
    "CFTOCSolution",
    "CmommtMILPModel",
    "CmommtModelParams",
    "CmommtPlan",
    "FeasibilityReport",
    "MLDSystem",
    "build_cftoc",
    "cmommt_mld_system",
    "polygon_directions",
]
