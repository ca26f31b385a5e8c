"""Post-hoc analysis of runs and scenarios.

* :mod:`.bound` -- the static upper bound on the A-metric of a scenario: at every step,
  the most targets that ``n_R`` discs of radius R1 could cover if the robots could be
  placed anywhere.
* :mod:`.clairvoyant` -- a clairvoyant team: paths the simulator can follow, planned with
  every target's whole future known; a lower bound on what foresight could reach.

This package may import :mod:`cmommt.sim`, :mod:`cmommt.config` and
:mod:`cmommt.solvers`; nothing in those (or in the controllers) imports it.
"""

from cmommt.analysis.bound import (
    BoundResult,
    scenario_bound,
    scenario_target_trajectory,
    static_bound,
)
from cmommt.analysis.clairvoyant import (
    ClairvoyantResult,
    clairvoyant_team,
    replay,
    scenario_clairvoyant,
)

__all__ = ["BoundResult", "ClairvoyantResult", "clairvoyant_team", "replay",
           "scenario_bound", "scenario_clairvoyant", "scenario_target_trajectory",
           "static_bound"]
