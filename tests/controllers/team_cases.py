"""The runs that pin every decentralized controller's trajectories (tests/controllers/
test_team.py).  ``python tests/controllers/team_cases.py OUT.npz`` writes them; the
committed ``data/team_trajectories.npz`` was written at commit f6412a5, before the
per-robot interface, so the test compares today's code with that code's runs."""

from __future__ import annotations

import sys

import numpy as np

from cmommt.config import Scenario

# Small, dense areas: robots meet, hear each other, share and hand over targets.
_FAST = Scenario(n_robots=3, n_targets=6, work_radius=12000.0, steps=80, seed=5)
_MPC = Scenario(n_robots=3, n_targets=5, work_radius=9000.0, steps=30, seed=2)
_COOP = Scenario(n_robots=4, n_targets=8, work_radius=12000.0, steps=40, seed=4)

#: (key, controller, params, scenario)
CASES: tuple[tuple[str, str, dict, Scenario], ...] = (
    ("acmommt", "acmommt", {}, _FAST),
    ("local", "local", {}, _FAST),
    ("random", "random", {}, _FAST),
    ("learned", "learned", {}, _FAST),
    ("learned-sensing", "learned", {}, _FAST.replace(knowledge="sensing")),
    ("mpc-seed", "mpc-seed", {}, _MPC),
    ("mpc", "mpc", {}, _MPC),
    ("mpc-coop", "mpc-coop", {}, _COOP),
    ("mpc-coop-sequential", "mpc-coop", {"update": "sequential"}, _COOP),
    ("mpc-coop-range", "mpc-coop", {"message_range": 3000.0, "tie_rule": "priority"}, _COOP),
)


def run_case(controller: str, params: dict, scenario: Scenario):
    from cmommt.controllers import make_controller
    from cmommt.sim.simulator import simulate
    return simulate(scenario, make_controller(controller, params))


def main(out: str) -> None:
    arrays = {}
    for key, name, params, sc in CASES:
        res = run_case(name, params, sc)
        arrays[f"{key}/robots"] = res.robots
        arrays[f"{key}/roles"] = res.roles.astype("<U16")
        print(key, res.a_metric, (res.solver_status == "time_limit").sum())
    np.savez_compressed(out, **arrays)


if __name__ == "__main__":
    main(sys.argv[1])
