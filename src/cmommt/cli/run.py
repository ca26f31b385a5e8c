"""``cmommt run``: simulate one scenario, print a summary, write the trajectory file and plot."""

from __future__ import annotations

import argparse
import json
from typing import Any

from cmommt.cli.common import DelayedProgress, parse_key_values
from cmommt.config import KNOWLEDGE_RULES, RunConfig, Scenario, load_toml
from cmommt.controllers.base import make_controller
from cmommt.sim.result import RunResult, check_writable
from cmommt.sim.simulator import simulate

# CLI flag -> Scenario field
_OVERRIDES = {
    "robots": "n_robots", "targets": "n_targets", "work_radius": "work_radius",
    "steps": "steps", "seed": "seed", "knowledge": "knowledge", "dt": "dt",
}


def add_parser(sub: Any) -> None:
    p = sub.add_parser("run", help="simulate one scenario",
                       description="Simulate one CMOMMT scenario and report its A-metric.")
    p.add_argument("--config", metavar="TOML", help="scenario/controller file (flags override it)")
    p.add_argument("--controller", help="controller name (see `cmommt controllers`)")
    p.add_argument("--param", action="append", metavar="KEY=VALUE",
                   help="controller parameter (repeatable), e.g. --param horizon=5")
    p.add_argument("--robots", type=int, help="number of robots n_R")
    p.add_argument("--targets", type=int, help="number of targets n_T")
    p.add_argument("--work-radius", type=float, help="work-area radius R_work [units]")
    p.add_argument("--steps", type=int, help="run length T [steps]")
    p.add_argument("--dt", type=float, help="simulation step [s]")
    p.add_argument("--seed", type=int, help="root random seed")
    p.add_argument("--knowledge", choices=KNOWLEDGE_RULES, help="knowledge rule")
    p.add_argument("--out", metavar="FILE.npz", help="write the trajectory file")
    p.add_argument("--plot", metavar="FILE.png", help="write a Fig. 4-style plot")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--no-progress", action="store_true", help="never show a progress bar")
    p.set_defaults(func=run)


def build_config(args: argparse.Namespace) -> RunConfig:
    base = load_toml(args.config) if args.config else RunConfig()
    changes = {field: getattr(args, flag) for flag, field in _OVERRIDES.items()
               if getattr(args, flag) is not None}
    scenario = Scenario.from_dict({**base.scenario.to_dict(), **changes})
    name = args.controller or base.controller
    params = dict(base.controller_params) if name == base.controller else {}
    params.update(parse_key_values(args.param))
    return RunConfig(scenario=scenario, controller=name, controller_params=params)


def format_summary(summary: dict[str, Any]) -> str:
    lines = [f"A-metric: {summary['a_metric']:.4f}",
             f"  controller {summary['controller']}, {summary['robots']} robots, "
             f"{summary['targets']} targets, R_work {summary['work_radius']:g}, "
             f"{summary['steps']} steps, seed {summary['seed']}",
             f"  wall time {summary['wall_time_s']:.2f} s"]
    if "calls" in summary:
        lines.append(
            f"  solver: {summary['calls']} calls ({summary['calls_per_s']:.1f}/s), "
            f"solve time median {1e3 * summary['solve_time_median_s']:.1f} ms, "
            f"p90 {1e3 * summary['solve_time_p90_s']:.1f} ms, "
            f"p99 {1e3 * summary['solve_time_p99_s']:.1f} ms, "
            f"max {1e3 * summary['solve_time_max_s']:.1f} ms, "
            f"{100 * summary['solver_share']:.0f}% of wall time in the solver; "
            f"time-limit hits {summary['time_limit_hits']}, fallbacks {summary['fallbacks']}, "
            f"deadlines missed {summary['deadline_missed']}")
    if "roles" in summary:
        lines.append("  roles (robot-steps): " +
                     ", ".join(f"{k} {v}" for k, v in sorted(summary["roles"].items())))
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    config = build_config(args)
    controller = make_controller(config.controller, config.controller_params)
    # Fail on an unwritable destination now, not after the run.
    # An empty --out/--plot is an error, not "no file": `is not None`, not truthiness.
    for field, path in (("out", args.out), ("plot", args.plot)):
        if path is not None:
            check_writable(path, field)
    with DelayedProgress(f"{config.controller} run", enabled=not args.no_progress) as bar:
        result: RunResult = simulate(config, controller, progress=bar)
    if args.out is not None:
        result.save(args.out)
    if args.plot is not None:
        from cmommt.plotting import save_run_plot

        save_run_plot(result, args.plot)
    summary = result.summary()
    print(json.dumps(summary, sort_keys=True) if args.json else format_summary(summary))
    if args.out and not args.json:
        print(f"  trajectory file: {args.out}")
    if args.plot and not args.json:
        print(f"  plot: {args.plot}")
    return 0
