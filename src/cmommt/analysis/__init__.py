"""Post-hoc analysis of runs and scenarios.

* :mod:`.bound` -- the static upper bound on the A-metric of a scenario: at every step,
  the most targets that ``n_R`` discs of radius R1 could cover if the robots could be
  placed anywhere.

This package may import :mod:`cmommt.sim`, :mod:`cmommt.config` and
:mod:`cmommt.solvers`; nothing in those (or in the controllers) imports it.
"""

from cmommt.analysis.bound import (
    BoundResult,
    scenario_bound,
    scenario_target_trajectory,
    static_bound,
)

__all__ = ["BoundResult", "scenario_bound", "scenario_target_trajectory", "static_bound"]
