"""Where ``mpc-coop``'s cost per robot-step goes as the team grows (``docs/scale.md``).

Runs ``mpc-coop`` at each ``--teams`` entry (seed density: R_work = 20000 sqrt(n_T / 8))
for ``--steps`` steps under :mod:`cProfile` and reports, per robot-step, the cumulative
time of its phases -- the candidate list (own view, memory, teammates' reports), the
coverage by teammates' plans, the group choice, the model data, the planning call (the
MILP/LP solves), the message built and the views the simulator builds -- together with
the sizes that drive them: candidates per robot, messages in a robot's inbox, model
targets per call and targets per view.  Run as ``python -m benchmarks.profile_coop``;
``--json FILE`` writes the table.  cProfile inflates every figure alike; read the growth.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import sys
from typing import Any

import numpy as np

from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.controllers.mpc_coop import CoopRobot
from cmommt.experiments.definitions import parse_team, seed_density_radius
from cmommt.sim.simulator import simulate

#: The phases reported, as (label, function name in cProfile's table).
PHASES = (("candidates", "candidates"), ("coverage", "coverage"),
          ("group choice", "choose_group"), ("model data", "model_data"),
          ("planning call", "plan"), ("message", "_message"), ("search", "_search"),
          ("views (sim)", "build_views"), ("decide (all)", "decide"))


def profile(n_r: int, n_t: int, steps: int, seed: int, time_limit: float) -> dict[str, Any]:
    sc = Scenario(n_robots=n_r, n_targets=n_t, steps=steps, seed=seed,
                  work_radius=seed_density_radius(n_t))
    ctrl: Any = make_controller("mpc-coop", {"time_limit": time_limit})
    sizes: dict[str, list[int]] = {"candidates": [], "inbox": [], "model_rows": [],
                                   "view_targets": []}
    real = CoopRobot.model_data  # each robot's own call (the per-robot interface)

    def model_data(self: CoopRobot, view: Any, inbox: Any, own: Any) -> Any:
        data = real(self, view, inbox, own)
        sizes["candidates"].append(int(data.candidates.ids.size))
        sizes["inbox"].append(len(inbox))
        sizes["model_rows"].append(int(data.ids.size))  # targets in the model
        sizes["view_targets"].append(view.n_targets)
        return data

    prof = cProfile.Profile()
    CoopRobot.model_data = model_data  # type: ignore[method-assign]
    try:
        prof.enable()
        res = simulate(sc, ctrl)
        prof.disable()
    finally:
        CoopRobot.model_data = real  # type: ignore[method-assign]
    st = pstats.Stats(prof)
    rs = res.steps * res.n_robots
    cum: dict[str, float] = {}
    table: dict[Any, Any] = st.stats  # type: ignore[attr-defined]
    for (_file, _line, fn), (_cc, _nc, _tt, ct, _callers) in table.items():
        for label, name in PHASES:
            if fn == name and any(part in _file for part in
                                  ("mpc_coop", "coop_group", "planner", "views")):
                cum[label] = cum.get(label, 0.0) + ct
    return {"team": f"{n_r}/{n_t}", "steps": steps, "a_metric": res.a_metric,
            "wall_ms_per_robot_step": 1e3 * res.wall_time / rs,
            "phases_ms_per_robot_step": {k: 1e3 * v / rs for k, v in cum.items()},
            "sizes_median": {k: float(np.median(v)) for k, v in sizes.items()},
            "sizes_max": {k: int(np.max(v)) for k, v in sizes.items()}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--teams", default="5/20,10/40,20/80,40/160")
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--time-limit", type=float, default=30.0,
                    help="per-solve budget [s]; large so a loaded machine cuts no solve")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    load = os.getloadavg()[0]
    rows = []
    for team in args.teams.split(","):
        n_r, n_t = parse_team(team)
        rows.append(profile(n_r, n_t, args.steps, args.seed, args.time_limit))
    print(f"mpc-coop, {args.steps} steps, seed {args.seed}, load {load:.2f} before, "
          f"{os.getloadavg()[0]:.2f} after; ms per robot-step under cProfile")
    labels = [label for label, _ in PHASES]
    print(f"  {'phase':<16}" + "".join(f"{r['team']:>10}" for r in rows))
    print(f"  {'wall':<16}" + "".join(f"{r['wall_ms_per_robot_step']:10.2f}" for r in rows))
    for label in labels:
        print(f"  {label:<16}" + "".join(
            f"{r['phases_ms_per_robot_step'].get(label, 0.0):10.2f}" for r in rows))
    for key in ("candidates", "inbox", "model_rows", "view_targets"):
        print(f"  {key + ' (med/max)':<16}" + "".join(
            f"{r['sizes_median'][key]:>6.0f}/{r['sizes_max'][key]:<3d}" for r in rows))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"load": load, "rows": rows}, fh, indent=2, sort_keys=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
