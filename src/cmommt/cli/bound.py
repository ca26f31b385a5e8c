"""``cmommt bound FILE.npz``: the static upper bound on a run's A-metric."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from cmommt.cli.common import prose
from cmommt.errors import UsageError

EPILOG = """\
examples:
  cmommt run --controller acmommt --steps 100 --out run.npz
  cmommt bound run.npz
  cmommt bound run.npz --json
  cmommt bound run.npz --clairvoyant
  cmommt bound run.npz --method both
  cmommt run --controller acmommt --steps 100 --bound
"""


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "bound", help="static upper bound on the A-metric of a trajectory file",
        description=prose("At every step, the most targets that n_R discs of radius R1 "
                          "could cover if the robots were placed anew at every step (their "
                          "dynamics ignored), averaged over steps 1..T as the A-metric is: "
                          "no controller can exceed it on this scenario (docs/bound.md)."),
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", metavar="FILE.npz", help="trajectory file of `cmommt run --out`")
    p.add_argument("--json", action="store_true",
                   help='print {"a_bound": ..., "covered": [per step 0..T], "a_metric": ...}')
    p.add_argument("--method", choices=("exact", "proven", "both"), default="exact",
                   help="exact: the static bound itself; proven: an upper bound on it "
                        "that stays affordable on large teams (exact on small clusters "
                        "of targets, bounded on crowded ones; docs/bound.md); both: "
                        "the two and their gap (default: exact)")
    p.add_argument("--clairvoyant", action="store_true",
                   help="also plan a clairvoyant team: paths the simulator can follow, "
                        "chosen with every target's future known (a lower bound on what "
                        "foresight could reach, between the run and the bound; "
                        "docs/bound.md); seconds to minutes for 200 steps")
    p.set_defaults(func=run)


def bound_of_result(result: Any, method: str = "exact") -> Any:
    """The :class:`~cmommt.analysis.bound.BoundResult` of a loaded run (one-line errors);
    ``method`` is ``"exact"`` or ``"proven"``."""
    from cmommt.analysis.bound import proven_bound, static_bound
    from cmommt.experiments.memory import bound_bytes, check_fits

    if result.n_targets == 0:
        raise UsageError("targets: the run has no targets; the bound is a fraction of "
                         "n_T >= 1 targets")
    radius = result.config.get("observation_range")
    if isinstance(radius, bool) or not isinstance(radius, (int, float)) \
            or not math.isfinite(radius) or radius <= 0:
        raise UsageError(f"config: observation_range must be a number > 0, got {radius!r}")
    check_fits(bound_bytes(result.n_targets, result.steps),
               f"the bound of {result.n_targets} targets over {result.steps} steps", "targets")
    fn = proven_bound if method == "proven" else static_bound
    return fn(result.targets, result.n_robots, float(radius))


def clairvoyant_of_result(result: Any) -> Any:
    """The :class:`~cmommt.analysis.clairvoyant.ClairvoyantResult` of a loaded run."""
    import numpy as np

    from cmommt.analysis.clairvoyant import clairvoyant_team
    from cmommt.config import Scenario

    sc = Scenario.from_dict({k: v for k, v in result.config.items()
                             if k in Scenario.field_names()}, prefix="config")
    if np.any(result.robots[0, :, 2:4] != 0.0):
        raise UsageError("robots: the clairvoyant team starts at rest, the run's robots "
                         "move at step 0")
    return clairvoyant_team(result.targets, result.robots[0, :, 0:2],
                            observation_range=sc.observation_range,
                            work_radius=sc.work_radius, dt=sc.dt,
                            v_max=sc.robot_max_speed, a_max=sc.robot_max_accel)


def run(args: argparse.Namespace) -> int:
    from cmommt.sim.result import RunResult

    result = RunResult.load(args.file)
    bound = bound_of_result(result, "proven" if args.method == "proven" else "exact")
    proven = bound_of_result(result, "proven") if args.method == "both" else None
    team = clairvoyant_of_result(result) if args.clairvoyant else None
    if args.json:
        out = {"a_bound": bound.a_bound, "covered": bound.covered.tolist(),
               "a_metric": result.a_metric, "method": bound.method}
        if proven is not None:
            out.update(a_proven=proven.a_bound, covered_proven=proven.covered.tolist(),
                       gap=proven.a_bound - bound.a_bound)
        if team is not None:
            out["a_clairvoyant"] = team.a_metric
        print(json.dumps(out))
        return 0
    share = (f"{100 * result.a_metric / bound.a_bound:.1f} % of the bound"
             if bound.a_bound > 0 else "bound is 0")
    kind = ("" if bound.method == "exact" else
            f", a proven upper bound on the exact one, exact at {bound.exact_steps} of "
            f"{bound.steps + 1} steps")
    print(f"A-bound:  {bound.a_bound:.4f}  ({result.n_robots} discs of radius "
          f"{bound.radius:g} placed anew at every step, {bound.steps} steps{kind})")
    if proven is not None:
        print(f"Proven:   {proven.a_bound:.4f}  (upper bound on the A-bound, gap "
              f"{proven.a_bound - bound.a_bound:.4f}; exact at {proven.exact_steps} of "
              f"{proven.steps + 1} steps)")
    print(f"A-metric: {result.a_metric:.4f}  ({share})")
    if team is not None:
        print(f"Clairvoyant team: {team.a_metric:.4f}  (feasible paths planned with every "
              f"target's future known)")
    return 0
