"""``cmommt train``: train the ``learned`` controller's policy with CMA-ES (resumable)."""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path
from typing import Any

from cmommt.cli.common import int_arg, prose
from cmommt.errors import UsageError
from cmommt.fileio import atomic_write, check_writable, progress_wanted

EPILOG = """\
examples:
  cmommt train --write-config train.toml
  cmommt train --config train.toml --out run --dry-run

""" + prose("A run lives in its --out folder: config.toml, curve.csv (one row per "
            "generation), checkpoint.pkl, best.npz (the selected policy) and curve.png. "
            "Running the same command again continues from the checkpoint.  Training "
            "needs the optional extra: pip install 'cmommt[train]'; running a policy "
            "does not (cmommt run --controller learned --param weights=run/best.npz).")


def add_parser(sub: Any) -> None:
    p = sub.add_parser("train", help="train the learned controller's policy (CMA-ES)",
                       description=prose(
                           "Train one policy shared by all robots (the `learned` "
                           "controller) with CMA-ES: every candidate is scored by its mean "
                           "A-metric over training episodes of mixed team sizes and work "
                           "radii, run through the same simulation loop as `cmommt run`; "
                           "the policy kept is the best on held-out selection episodes."),
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", metavar="TOML",
                   help="training configuration ([policy] and [train] tables; "
                        "--write-config writes the defaults)")
    p.add_argument("--out", metavar="DIR", help="the run's folder (continued if it exists)")
    p.add_argument("--seed", type=int_arg(1, 2**32 - 1), metavar="N",
                   help="seed of the evolution strategy (overrides the config's train.seed)")
    p.add_argument("--generations", type=int_arg(1), metavar="N",
                   help="overrides the config's train.generations")
    p.add_argument("--max-minutes", type=float, metavar="M",
                   help="stop after the generation that passes M minutes (continue later)")
    p.add_argument("--write-config", metavar="TOML",
                   help="write the (default or --config) configuration to TOML and exit")
    p.add_argument("--dry-run", action="store_true",
                   help="check the configuration and the folder, print the plan, train nothing")
    p.add_argument("--no-progress", action="store_true", help="never show a progress bar")
    p.set_defaults(func=run)


def _config(args: argparse.Namespace) -> Any:
    from cmommt.training.config import TrainConfig, load_train_config

    config = load_train_config(args.config) if args.config else TrainConfig()
    changes = {k: v for k, v in (("seed", args.seed), ("generations", args.generations))
               if v is not None}
    return config.replace(**changes) if changes else config


def _plan(config: Any) -> str:
    spec = config.policy
    per_gen = config.popsize * config.episodes * config.steps
    select = len(config.selection_episodes()) * config.steps
    n_select = config.generations // config.select_every
    total = config.generations * per_gen + 2 * n_select * select
    teams = ", ".join(f"{r}/{t}" for r, t in config.teams)
    return "\n".join([
        f"policy: {spec.n_params} parameters (k_targets {spec.k_targets}, "
        f"k_teammates {spec.k_teammates})",
        f"search: CMA-ES, {config.generations} generations x {config.popsize} candidates "
        f"x {config.episodes} episodes of {config.steps} steps",
        f"episodes: teams {teams}, R_work log-uniform in "
        f"[{config.radius_min:g}, {config.radius_max:g}], seeds run_seed("
        f"{config.train_seed_base}, e)",
        f"selection: {len(config.selection_episodes())} episodes every "
        f"{config.select_every} generations, seeds run_seed({config.select_seed_base}, i)",
        f"budget: {total:,} environment steps"])


def run(args: argparse.Namespace) -> int:
    config = _config(args)
    if args.write_config:
        path = Path(args.write_config)
        if path.suffix.lower() != ".toml":
            raise UsageError(f"write-config: expected a .toml file name, got {str(path)!r}")
        atomic_write(path, lambda tmp: Path(tmp).write_text(config.to_toml(), encoding="utf-8"),
                     suffix=".toml", field="write-config")
        print(f"wrote {path}")
        return 0
    if args.out is None:
        raise UsageError("out: give the run's folder with --out DIR")
    if args.max_minutes is not None and not args.max_minutes > 0:
        raise UsageError(f"max-minutes: must be > 0, got {args.max_minutes:g}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"out: {out} is a file; give a folder")
    check_writable(out / "curve.csv", "out") if out.is_dir() else check_writable(out, "out")
    if config.rollout == "env":
        try:
            import pettingzoo  # noqa: F401
        except ModuleNotFoundError:
            raise UsageError("train.rollout: 'env' needs the optional 'rl' extra: "
                             "pip install 'cmommt[rl]'") from None
    from cmommt.training.trainer import _require_cma

    if not args.dry_run:
        _require_cma()
    print(_plan(config))
    if args.dry_run:
        # The plan needs no extra, but a dry run that passes must mean the run can start.
        _require_cma()
        return 0

    from cmommt.training.curve import plot_curve
    from cmommt.training.trainer import train

    command = shlex.join(["cmommt", "train", *_args_text(args)])
    max_seconds = None if args.max_minutes is None else 60.0 * args.max_minutes
    with _Progress(enabled=not args.no_progress) as progress:
        try:
            outcome = train(config, out, command=command, max_seconds=max_seconds,
                            progress=progress)
        except KeyboardInterrupt as exc:
            exc.add_note(f"the last finished generation is checkpointed in {out}; "
                         "rerun the same command to continue")
            raise
    if outcome.generation:
        plot_curve(out / "curve.csv", out / "curve.png", reference=outcome.reference)
    state = "finished" if outcome.finished else "stopped (rerun to continue)"
    print(f"{state} at generation {outcome.generation}/{config.generations}: "
          f"{outcome.env_steps:,} environment steps, {outcome.wall_time:.0f} s")
    if outcome.best_generation:
        print(f"selected: generation {outcome.best_generation}, mean A-metric "
              f"{outcome.best_selection:.4f} on the selection episodes (A-CMOMMT "
              f"{outcome.reference:.4f}) -> {out / 'best.npz'}")
    return 0


class _Progress:
    """A rich progress bar over generations with the latest fitness (only on a terminal)."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = progress_wanted(enabled)
        self._progress: Any = None
        self._task: Any = None

    def __call__(self, done: int, total: int, text: str) -> None:
        if not self.enabled:
            return
        if self._progress is None:
            from rich.console import Console
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                       TimeRemainingColumn)

            self._progress = Progress(TextColumn("generation"), BarColumn(),
                                      MofNCompleteColumn(), TimeRemainingColumn(),
                                      TextColumn("{task.fields[text]}"),
                                      console=Console(stderr=True), transient=True)
            self._progress.start()
            self._task = self._progress.add_task("train", total=total, text="")
        self._progress.update(self._task, completed=done, text=text)

    def __enter__(self) -> _Progress:
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None


def _args_text(args: argparse.Namespace) -> list[str]:
    """The options given, as a command line (for the policy's provenance)."""
    words: list[str] = []
    for flag, value in (("--config", args.config), ("--out", args.out), ("--seed", args.seed),
                        ("--generations", args.generations),
                        ("--max-minutes", args.max_minutes)):
        if value is not None:
            words += [flag, str(value)]
    return words
