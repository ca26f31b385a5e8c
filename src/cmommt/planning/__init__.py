"""The planning seam: from measured states to a decoded plan, through a solver session.

Every consumer of the CMOMMT MILP (the MPC controllers, ``cmommt solve``, the ``fig2``
experiment) goes through this one layer, which sits above both :mod:`cmommt.mld` (the
model) and :mod:`cmommt.solvers` (the backends):

* :class:`ModelBank` builds each model once per size and parameters and keeps one live
  backend session per model, closed with the bank;
* :meth:`Planner.plan` is the one timed call: write the measured state into the session,
  solve, decode, returning a :class:`PlanOutcome` whose ``status`` is a
  :class:`~cmommt.solvers.Status`.
"""

from cmommt.planning.planner import ModelBank, Planner, PlanOutcome, PlanStage

__all__ = ["ModelBank", "PlanOutcome", "PlanStage", "Planner"]
