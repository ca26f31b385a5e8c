"""The planning seam: from measured states to a decoded plan, through a solver session.

Every consumer of the CMOMMT MILP (the MPC controllers, ``cmommt solve``, the ``fig2``
experiment) goes through this one layer, which sits above both :mod:`cmommt.mld` (the
model) and :mod:`cmommt.solvers` (the backends):

* :class:`ModelBank` builds each model once per size and parameters and keeps one live
  backend session per model, closed with the bank;
* :meth:`Planner.plan` is the one timed call: write the measured state into the session,
  solve, decode, returning a :class:`PlanOutcome` whose ``status`` is a
  :class:`~cmommt.solvers.Status`;
* :class:`SolveStrategy` says how a call is solved (backend, options, formulation,
  certificates, warm start), and :func:`parse_strategy` is the one parser of it.
"""

from cmommt.planning.planner import ModelBank, Planner, PlanOutcome, PlanStage
from cmommt.planning.strategy import PRESETS, STRATEGY_KEYS, SolveStrategy, parse_strategy

__all__ = ["PRESETS", "STRATEGY_KEYS", "ModelBank", "PlanOutcome", "PlanStage", "Planner",
           "SolveStrategy", "parse_strategy"]
