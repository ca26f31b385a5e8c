"""``cmommt experiment NAME``: run one of the seed's experiments as a resumable sweep.

Every finished run is committed to an SQLite store at once; running the same command
again skips stored runs.  See ``docs/experiments.md``.
"""

from __future__ import annotations

import argparse
import dataclasses
import shlex
import sys
import textwrap
from pathlib import Path
from typing import Any, Callable

from cmommt.cli.common import parse_key_values, prose
from cmommt.config import KNOWLEDGE_RULES
from cmommt.errors import UsageError


def _list_of(kind: Callable[[str], Any], what: str) -> Any:
    """argparse type: a comma-separated, non-empty list of ``kind``."""
    def parse(text: str) -> tuple[Any, ...]:
        items = [t.strip() for t in text.split(",")]
        if not text.strip() or any(not t for t in items):
            raise argparse.ArgumentTypeError(f"expected a comma-separated list of {what}, "
                                             f"got {text!r}")
        out = []
        for t in items:
            try:
                out.append(kind(t))
            except ValueError:
                raise argparse.ArgumentTypeError(f"not {what}: {t!r}") from None
        return tuple(out)

    return parse


def _name(text: str) -> str:
    if not text.strip():
        raise ValueError(text)
    return text.strip()


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if not 0 <= value < 2**63:
        raise argparse.ArgumentTypeError(f"must be in [0, 2**63 - 1], got {value}")
    return value


#: (attribute, flag) of every option, in the order the quoted command lists them.
_OPTIONS = (("runs", "--runs"), ("robots", "--robots"), ("work_radius", "--work-radius"),
            ("controllers", "--controllers"), ("backends", "--backends"),
            ("horizons", "--horizons"), ("time_limit", "--time-limit"), ("steps", "--steps"),
            ("seed", "--seed"), ("knowledge", "--knowledge"), ("out", "--out"),
            ("db", "--db"), ("engine", "--engine"), ("workers", "--workers"),
            ("batch", "--batch"))


def command_line(args: argparse.Namespace) -> str:
    """The ``cmommt experiment`` command that reproduces ``args`` (flags given only)."""
    words = ["cmommt", "experiment", args.name]
    for attr, flag in _OPTIONS:
        value = getattr(args, attr)
        if value is None:
            continue
        if isinstance(value, tuple):
            value = ",".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value)
        words += [flag, str(value)]
    for item in args.param or []:
        words += ["--param", item]
    if getattr(args, "report_only", False):
        words.append("--report-only")
    return shlex.join(words)


EPILOG = """\
examples:
  cmommt experiment fig3 --dry-run
  cmommt experiment fig3 --param acmommt.memory_steps=10 --dry-run
  cmommt experiment fig3 --controllers acmommt --robots 1 --runs 5 --steps 50
  cmommt experiment fig2 --backends highs --robots 1,2 --runs 5
  cmommt experiment study --controllers mpc --robots 3 --dry-run
  cmommt experiment scale --controllers acmommt,learned --robots 1,2 --dry-run

""" + prose("Lengths are in the seed's length unit.  The full seed sweeps take hours to "
            "days (fig3: 37 500 runs, two thirds of them MPC); try a --dry-run first, and "
            "stop a sweep at any time with Ctrl-C: the same command resumes it.  Reports, "
            "plots and the SQLite store go to --out; `cmommt results` summarises a store.")


def add_parser(sub: Any) -> None:
    from cmommt.experiments.definitions import EXPERIMENTS
    from cmommt.experiments.engines import available_engines

    lines = "\n".join(textwrap.fill(f"{e.name:7s} {e.title}", 79, initial_indent="  ",
                                   subsequent_indent=" " * 10) for e in EXPERIMENTS.values())
    p = sub.add_parser(
        "experiment", help="run a seed experiment as a resumable sweep",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=prose("Run one of the seed's experiments; defaults are the seed's "
                          "settings.  Every finished run is stored at once; rerunning a "
                          "command resumes it (stored runs are skipped).  Before it starts, "
                          "a sweep prints how many runs it will do and about how long they "
                          "take (--dry-run: only that).") + "\n\nexperiments:\n" + lines,
        epilog=EPILOG)
    p.add_argument("name", metavar="NAME", choices=list(EXPERIMENTS),
                   help=f"experiment: {', '.join(EXPERIMENTS)}")
    p.add_argument("--runs", type=_positive_int, help="runs (fig2: random states) per point")
    p.add_argument("--robots", type=_list_of(int, "integers"), metavar="LIST",
                   help="team sizes n_R, e.g. 1,2,3")
    p.add_argument("--work-radius", type=_list_of(float, "numbers"), metavar="LIST",
                   help="work radii R_work [length units], e.g. 1000,11000,50000")
    p.add_argument("--controllers", type=_list_of(_name, "names"), metavar="LIST",
                   help="controllers (default: the seed's, filtered to registered ones)")
    p.add_argument("--backends", type=_list_of(_name, "names"), metavar="LIST",
                   help="fig2: MILP backends (default: all installed)")
    p.add_argument("--horizons", type=_list_of(int, "integers"), metavar="LIST",
                   help="fig2: prediction horizons N (default 3,5)")
    p.add_argument("--time-limit", type=float, metavar="S",
                   help="fig2: solver time limit per solve [s]")
    # Defaults of None are resolved in build_request, so that the command quoted in
    # report.md holds exactly the flags the user gave.
    p.add_argument("--steps", type=_positive_int, help="run length T (default 200)")
    p.add_argument("--seed", type=_seed, help="base seed (default 0; scale: 320032); run i uses "
                        "run_seed(seed, i)")
    p.add_argument("--knowledge", choices=KNOWLEDGE_RULES, help="knowledge rule (default seed-4.2)")
    p.add_argument("--param", action="append", metavar="CONTROLLER.KEY=VALUE",
                   help="controller parameter (repeatable; see `cmommt controllers -v`), "
                        "e.g. --param acmommt.memory_steps=10; fig2: solver.KEY=VALUE "
                        "(a solve strategy, see docs/solve.md)")
    p.add_argument("--out", type=Path, metavar="DIR", help="output folder (default results/NAME)")
    p.add_argument("--db", type=Path, metavar="FILE",
                   help="SQLite store (default OUT/results.sqlite)")
    p.add_argument("--engine", choices=available_engines(),
                   help="where runs execute (default local; ray uses RAY_ADDRESS if set)")
    p.add_argument("--workers", type=_positive_int,
                   help="parallel workers, at most the CPUs this process may use (Ray "
                        "cluster: 4096) (default: those CPUs)")
    p.add_argument("--batch", type=_positive_int, help="runs per task (default: automatic)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--dry-run", action="store_true",
                   help="check everything, print the runs to do and their estimated cost, "
                        "and stop")
    p.add_argument("--report-only", action="store_true",
                   help="write the report of the runs the store holds for this grid, "
                        "compute nothing (a sweep still growing)")
    p.set_defaults(func=run)


def _controller_params(items: list[str] | None) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for key, value in parse_key_values(items).items():
        ctrl, sep, name = key.partition(".")
        if not sep or not ctrl or not name:
            raise UsageError(f"param: expected CONTROLLER.KEY=VALUE, got {key!r}")
        out.setdefault(ctrl, {})[name] = value
    return out


def build_request(args: argparse.Namespace) -> Any:
    from cmommt.experiments import api
    from cmommt.experiments.definitions import Definition, Grid, get_experiment

    info = get_experiment(args.name)
    out = args.out or Path("results") / args.name
    db = args.db or out / "results.sqlite"
    notes: list[str] = []
    if info.kind == "solves":
        from cmommt.experiments.fig2 import installed_backend_names
        from cmommt.mld.cmommt_model import Formulation

        formulation_flags = {f.name for f in dataclasses.fields(Formulation)}

        for flag in ("work_radius", "controllers", "steps", "knowledge"):
            if getattr(args, flag) is not None:
                raise UsageError(f"{flag.replace('_', '-')}: not used by fig2")
        backends = args.backends or tuple(installed_backend_names())
        solver: dict[str, Any] = {"time_limit": args.time_limit} \
            if args.time_limit is not None else {}
        for key, value in parse_key_values(args.param).items():
            group, _, name = key.partition(".")
            if name.startswith("model.") and name[len("model."):] in formulation_flags:
                # How the committed fig2 reports (docs/results/fig2) name the formulation
                # flags: their commands keep running, with the same meaning.
                name = name[len("model."):]
            if group != "solver" or not name or "." in name:
                raise UsageError(f"param: fig2 takes solver.KEY=VALUE (a solve strategy: "
                                 f"docs/solve.md), got {key!r}")
            solver[name] = value
        defn = Definition(args.name, seed=args.seed or 0, solver=solver)
        grid = Grid(controllers=tuple(backends), teams=api.teams_for(info, args.robots),
                    runs=args.runs or info.runs, horizons=args.horizons or info.horizons)
    else:
        for flag in ("backends", "horizons", "time_limit"):
            if getattr(args, flag) is not None:
                raise UsageError(f"{flag.replace('_', '-')}: only used by fig2")
        controllers, note = api.resolve_controllers(info, args.controllers)
        if note:
            notes.append(note)  # printed once the input is known to be good
        defn = Definition(args.name, steps=args.steps or 200,
                          seed=info.seed if args.seed is None else args.seed,
                          knowledge=args.knowledge or "seed-4.2",
                          controller_params=_controller_params(args.param))
        if info.points:
            if args.work_radius is not None:
                raise UsageError(f"work-radius: {info.name}'s points set their own work "
                                 "radii; pick points with --robots")
            capped = [f"{c} at n_R <= {n}" for c, n in info.max_robots if c in controllers]
            if capped:
                notes.append(f"note: {info.name} runs {', '.join(capped)} only "
                             "(larger teams do not fit; docs/scale.md)")
            grid = Grid(controllers=controllers, points=api.points_for(info, args.robots),
                        runs=args.runs or info.runs, max_robots=info.max_robots)
        else:
            grid = Grid(controllers=controllers, teams=api.teams_for(info, args.robots),
                        radii=args.work_radius or info.radii, runs=args.runs or info.runs)
    command = command_line(args)
    from cmommt.experiments.engines import usable_cpus

    workers = args.workers or usable_cpus()
    return api.ExperimentRequest(definition=defn, grid=grid, out=out, db=db,
                                 engine=args.engine or "local", workers=workers, batch=args.batch,
                                 show_progress=not args.no_progress, command=command,
                                 notes=tuple(notes), dry_run=args.dry_run,
                                 report_only=args.report_only)


def run(args: argparse.Namespace) -> int:
    from cmommt.experiments import api
    from cmommt.experiments.store import stored_count

    req = build_request(args)
    try:
        outcome = api.run_experiment(req)
    except KeyboardInterrupt as exc:
        table = "solves" if args.name == "fig2" else "runs"
        exc.add_note(f"{stored_count(req.db, table)} {table[:-1]}(s) are stored in {req.db} "
                     f"and kept; to resume, run the same command again:\n  {req.command}")
        raise
    p = outcome.progress
    if req.report_only:
        print(f"{args.name}: report of {p.stored_before} stored run(s) of the {p.total} in "
              f"the grid, nothing computed; report {req.out / 'report.md'}", file=sys.stderr)
        return 0
    if req.dry_run:
        print(f"{args.name}: dry run, nothing computed; the command without --dry-run "
              "runs it", file=sys.stderr)
        return 0
    print(f"{args.name}: {p.inserted} new run(s) in {p.elapsed:.1f} s, {p.stored_before} "
          f"already stored, {p.total} in the grid; store {req.db}; report "
          f"{req.out / 'report.md'}", file=sys.stderr)
    b = outcome.bounds
    if b is not None:
        print(f"{args.name}: bounds of {b.total} scenario(s): {b.inserted} computed in "
              f"{b.elapsed:.1f} s, {b.stored_before} already stored", file=sys.stderr)
    return 0
