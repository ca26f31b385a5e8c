"""``cmommt run``: simulate one scenario, print a summary, write the trajectory file and plot."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from cmommt.cli.common import (FIGURE_FORMATS, DelayedProgress, check_suffix, format_default,
                               parse_key_values, prose)
from cmommt.config import KNOWLEDGE_RULES, RunConfig, Scenario, load_toml, with_overrides
from cmommt.controllers import make_controller
from cmommt.errors import ConfigError
from cmommt.fileio import check_writable
from cmommt.sim.result import RunResult
from cmommt.sim.simulator import simulate

# CLI flag -> Scenario field
_OVERRIDES = {
    "robots": "n_robots", "targets": "n_targets", "work_radius": "work_radius",
    "steps": "steps", "seed": "seed", "knowledge": "knowledge", "dt": "dt",
}


EPILOG = """\
examples:
  cmommt run --controller acmommt --robots 2 --targets 8 --seed 1 --out run.npz
  cmommt run --config scenario.toml --steps 100 --plot run.png
  cmommt run --controller mpc --param horizon=3 --targets 4 --steps 20
  cmommt run --controller random --steps 50 --json
  cmommt run --scenario communication_range=8000 --steps 50
  cmommt run --controller mpc-coop --targets 12 --baseline acmommt --bound

""" + prose("Lengths are in the seed's length unit (R1 = 2600, R2 = 3000, R3 = 5000), "
            "times in seconds.  Every other scenario field (ranges, speeds, the start "
            "square) can be set in the [scenario] table of a --config file; `cmommt "
            "controllers -v` lists each controller's parameters.")


def _help(field: str, text: str) -> str:
    """``text`` plus the field's default, taken from :class:`Scenario` itself."""
    return f"{text} (default: {format_default(getattr(_DEFAULTS, field))})"


_DEFAULTS = Scenario()


def add_parser(sub: Any) -> None:
    p = sub.add_parser("run", help="simulate one scenario",
                       description=prose(
                           "Simulate one CMOMMT scenario and print its A-metric: the fraction "
                           "of targets within R1 of some robot, averaged over steps 1..T.",
                           "Flags override the --config file; a default applies where neither "
                           "gives a value."),
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", metavar="TOML", help="scenario/controller file (flags override it)")
    p.add_argument("--controller", metavar="NAME",
                   help="controller name, see `cmommt controllers` (default: "
                        f"{RunConfig().controller})")
    p.add_argument("--param", action="append", metavar="KEY=VALUE",
                   help="controller parameter (repeatable; VALUE as JSON, else a string), "
                        "e.g. --param memory_steps=10")
    p.add_argument("--robots", type=int, metavar="N", help=_help("n_robots", "number of robots n_R"))
    p.add_argument("--targets", type=int, metavar="N",
                   help=_help("n_targets", "number of targets n_T"))
    p.add_argument("--work-radius", type=float, metavar="R",
                   help=_help("work_radius", "radius R_work of the circular work area "
                                             "[length units]"))
    p.add_argument("--steps", type=int, metavar="T", help=_help("steps", "run length T [steps]"))
    p.add_argument("--dt", type=float, metavar="S", help=_help("dt", "simulation step [s]"))
    p.add_argument("--seed", type=int, help=_help("seed", "root random seed, >= 0"))
    p.add_argument("--knowledge", choices=KNOWLEDGE_RULES,
                   help=_help("knowledge", "what a robot knows about targets: seed-4.2 = those "
                                           "it observes plus those in its R2 observed by a "
                                           "teammate; sensing = those in its or a teammate's "
                                           "R2"))
    p.add_argument("--scenario", action="append", metavar="KEY=VALUE",
                   help="any other scenario field (repeatable; VALUE as JSON, else a "
                        "string; a dotted KEY sets one field of a nested setting), e.g. "
                        "--scenario channel.topology=mesh --scenario "
                        "sensing.detection_range=5000")
    p.add_argument("--out", metavar="FILE.npz", help="write the trajectory file (.npz)")
    p.add_argument("--plot", metavar="FILE.png",
                   help=f"write a Fig. 4-style plot ({', '.join(FIGURE_FORMATS)})")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--bound", action="store_true",
                   help="also compute the static upper bound on the A-metric (a_bound, "
                        "covered_bound per step) for the summary and the trajectory file")
    p.add_argument("--baseline", metavar="NAME",
                   help="also run controller NAME (its defaults) on the same scenario and "
                        "seed and print its A-metric; with --bound, the share of the "
                        "baseline -> bound gap this run closes (one seed: an example, not a "
                        "comparison; the README's study table has 32 paired seeds)")
    p.add_argument("--no-progress", action="store_true", help="never show a progress bar")
    p.set_defaults(func=run)


def build_config(args: argparse.Namespace) -> RunConfig:
    base = load_toml(args.config) if args.config else RunConfig()
    changes = {field: getattr(args, flag) for flag, field in _OVERRIDES.items()
               if getattr(args, flag) is not None}
    extra = parse_key_values(args.scenario, field="scenario")
    scenario = Scenario.from_dict(with_overrides(base.scenario.to_dict(),
                                                 {**extra, **changes}))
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
    if summary.get("time_limit_hits"):
        lines.append(f"  not reproducible bit for bit: {summary['time_limit_hits']} solve(s) "
                     "stopped at their wall-clock limit, where a faster or less loaded "
                     "machine would have gone on (raise --param time_limit=S)")
    if "roles" in summary:
        lines.append("  roles (robot-steps): " +
                     ", ".join(f"{k} {v}" for k, v in sorted(summary["roles"].items())))
    if "a_bound" in summary:
        bound = summary["a_bound"]
        share = f"; A-metric is {100 * summary['a_metric'] / bound:.1f} % of it" \
            if bound > 0 else ""
        lines.append(f"  static bound A <= {bound:.4f} (robots placed anew at every step"
                     f"{share}; per-step counts covered_bound in --json and --out)")
    if "a_baseline" in summary:
        base, a = summary["a_baseline"], summary["a_metric"]
        lines.append(f"  baseline {summary['baseline']} on the same seed: A-metric "
                     f"{base:.4f} ({a - base:+.4f})")
        if "gap_share" in summary:
            closed = summary["gap_share"]
            lines.append(f"  share of the {summary['baseline']} -> bound gap closed: "
                         + ("none to close (the baseline is at the bound)" if closed is None
                            else f"{100 * closed:.1f} %")
                         + " (one seed; see the README's study table for paired seeds)")
    return "\n".join(lines)


def compare(summary: dict[str, Any], baseline: str, a_baseline: float) -> dict[str, Any]:
    """``summary`` plus the baseline's A-metric and, with a bound, the share of its gap.

    The share is :func:`cmommt.experiments.report.gap_share` on one seed:
    ``(A - A_base) / (bound - A_base)``; ``None`` when the gap is below
    :data:`~cmommt.experiments.report.GAP_MIN` (nothing to close).
    """
    from cmommt.experiments.report import gap_share

    out = {**summary, "baseline": baseline, "a_baseline": float(a_baseline)}
    if "a_bound" in summary:
        share, _ = gap_share([summary["a_metric"]], [a_baseline], [summary["a_bound"]])
        out["gap_share"] = None if math.isnan(share) else share
    return out


def _check_memory(config: RunConfig, args: argparse.Namespace) -> None:
    """Refuse a run (with its bound and baseline) that would not fit in memory."""
    from cmommt.experiments.memory import BASE_BYTES, bound_bytes, check_fits, run_bytes

    sc = config.scenario
    need = run_bytes(sc.n_robots, sc.n_targets, sc.steps, config.controller)
    if args.baseline is not None:
        need = max(need, run_bytes(sc.n_robots, sc.n_targets, sc.steps, args.baseline))
    if args.bound:
        # The bound runs after the simulation, while the record is held.
        need = max(need, need + bound_bytes(sc.n_targets, sc.steps) - BASE_BYTES)
    check_fits(need, f"a run of {sc.n_robots} robots, {sc.n_targets} targets and "
                     f"{sc.steps} steps" + (" with its bound" if args.bound else ""),
               "robots/targets/steps")


def run(args: argparse.Namespace) -> int:
    config = build_config(args)
    controller = make_controller(config.controller, config.controller_params)
    # Built now so that a bad name fails before the run, not after it.
    baseline = None
    if args.baseline is not None:
        try:
            baseline = make_controller(args.baseline, {})
        except ConfigError as exc:
            raise ConfigError("baseline", exc.message) from None
    # Fail on an unwritable destination now, not after the run.
    # An empty --out/--plot is an error, not "no file": `is not None`, not truthiness.
    for field, path, formats in (("out", args.out, (".npz",)),
                                 ("plot", args.plot, FIGURE_FORMATS)):
        if path is not None:
            check_suffix(path, field, formats)
            check_writable(path, field)
    _check_memory(config, args)
    with DelayedProgress(f"{config.controller} run", enabled=not args.no_progress) as bar:
        result: RunResult = simulate(config, controller, progress=bar)
    if args.bound:
        from cmommt.cli.bound import bound_of_result

        b = bound_of_result(result)
        result = result.with_bound(b.a_bound, b.covered)
    if args.out is not None:
        result.save(args.out)
    if args.plot is not None:
        from cmommt.viz.plot import save_run_plot

        save_run_plot(result, args.plot)
    summary = result.summary()
    if baseline is not None:
        with DelayedProgress(f"{args.baseline} run", enabled=not args.no_progress) as bar:
            base = simulate(RunConfig(scenario=config.scenario, controller=args.baseline),
                            baseline, progress=bar)
        summary = compare(summary, args.baseline, base.a_metric)
    print(json.dumps(summary, sort_keys=True) if args.json else format_summary(summary))
    if args.out and not args.json:
        print(f"  trajectory file: {args.out}")
    if args.plot and not args.json:
        print(f"  plot: {args.plot}")
    return 0
