"""Run a named experiment end to end: check, compute (resumably), report.

Order of work, chosen so that bad input never touches an existing store:

1. validate the grid and controller parameters (in this process, before any worker);
2. check an existing store read-only against the definition;
3. start the engine (an unreachable ``RAY_ADDRESS`` fails here);
4. open the store, skip stored runs, compute the rest, commit each run as it arrives;
5. compute the static A-metric bounds of the grid's scenarios that the store lacks
   (:mod:`.bounds`; one row per scenario, shared by all controllers);
6. write the table, plots and ``report.md`` from the store.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cmommt._version import source_version
from cmommt.config import Scenario
from cmommt.errors import ConfigError, UsageError
from cmommt.validation import check_int
from cmommt.experiments import bounds as bounds_mod
from cmommt.experiments import estimate, report
from cmommt.experiments import fig2 as fig2_mod
from cmommt.experiments.definitions import (Definition, ExperimentInfo, Grid, RunSpec,
                                            Point, get_experiment, plan_runs,
                                            plan_solves, point_scenario)
from cmommt.experiments.engines import ENGINES, make_engine, usable_cpus
from cmommt.experiments.execute import execute_runs
from cmommt.experiments.runner import Progress, auto_batch, chunks, execute, ramped_chunks
from cmommt.experiments.store import ResultStore, check_store, row_key


def resolve_controllers(info: ExperimentInfo, requested: tuple[str, ...] | None
                        ) -> tuple[tuple[str, ...], str]:
    """Controllers to run and a note about defaults that are not registered.

    Explicitly requested names must all be registered; the seed's defaults are filtered
    to the registered ones (the MPC controllers may not exist in this tree yet).
    """
    from cmommt.controllers import available_controllers

    known = available_controllers()
    if requested is not None:
        unknown = [c for c in requested if c not in known]
        if unknown:
            raise UsageError(f"controllers: unknown controller {unknown[0]!r}; "
                             f"choose from {', '.join(known)}")
        return requested, ""
    kept = tuple(c for c in info.controllers if c in known)
    dropped = [c for c in info.controllers if c not in known]
    if not kept:
        raise UsageError(f"controllers: none of the defaults ({', '.join(info.controllers)}) "
                         f"is registered; pass --controllers from {', '.join(known)}")
    note = (f"note: skipping default controller(s) {', '.join(dropped)}, not registered "
            f"(registered: {', '.join(known)})" if dropped else "")
    return kept, note


def teams_for(info: ExperimentInfo, robots: tuple[int, ...] | None) -> tuple[tuple[int, int], ...]:
    """(n_R, n_T) pairs from ``--robots`` and the experiment's target ratio."""
    if info.teams:
        if robots is None:
            return info.teams
        # --robots picks a subset of the fixed teams (e.g. a costly controller at one team).
        fixed = ", ".join(f"{r}/{t}" for r, t in info.teams)
        unknown = [r for r in robots if r not in {t[0] for t in info.teams}]
        if unknown or not robots:
            raise UsageError(f"robots: {info.name} uses the fixed teams {fixed}; "
                             f"--robots may only pick among n_R = "
                             + ", ".join(str(t[0]) for t in info.teams))
        return tuple(t for t in info.teams if t[0] in robots)
    robots = info.robots if robots is None else robots
    if not robots:
        raise UsageError("robots: empty list")
    assert info.targets_per_robot is not None
    return tuple((r, info.targets_per_robot * r) for r in robots)


def points_for(info: ExperimentInfo, robots: tuple[int, ...] | None) -> tuple[Point, ...]:
    """The points of an experiment that lists them, those of ``--robots`` teams only."""
    if robots is None:
        return info.points
    sizes = sorted({p.n_robots for p in info.points})
    unknown = [r for r in robots if r not in sizes]
    if unknown or not robots:
        raise UsageError(f"robots: {info.name} has points at n_R = "
                         f"{', '.join(map(str, sizes))}; --robots may only pick among them")
    return tuple(p for p in info.points if p.n_robots in robots)


@dataclass(frozen=True)
class ExperimentRequest:
    """Everything ``cmommt experiment`` decided from its flags."""

    definition: Definition
    """Hashed definition (outcome-determining settings)."""
    grid: Grid
    """Which runs to do."""
    out: Path
    """Folder for the table, plots and report."""
    db: Path
    """SQLite store."""
    engine: str = "local"
    """Engine name (see :func:`~cmommt.experiments.engines.available_engines`)."""
    workers: int = field(default_factory=usable_cpus)
    """Parallel workers (local engine, local Ray); at most the engine's
    :meth:`~cmommt.experiments.engines.Engine.max_workers`."""
    batch: int | None = None
    """Runs per task; ``None`` chooses automatically."""
    show_progress: bool = True
    """Draw the progress bar on stderr."""
    command: str = ""
    """The command line, quoted into ``report.md``."""
    notes: tuple[str, ...] = ()
    """Lines to put into the report (e.g. skipped controllers)."""
    dry_run: bool = False
    """Validate and print the size and cost of what is missing, compute nothing."""
    report_only: bool = False
    """Write the report of what the store holds for the grid, compute nothing (a sweep
    still growing, or one whose controllers have different numbers of runs)."""

    def __post_init__(self) -> None:
        if self.batch is not None and (isinstance(self.batch, bool) or self.batch < 1):
            raise ConfigError("batch", f"must be an integer >= 1, got {self.batch!r}")
        limit = ENGINES.get(self.engine).max_workers()
        try:
            check_int("workers", self.workers, 1, limit)
        except ConfigError as exc:
            why = ("the CPUs this process may use; more workers than cores add memory, "
                   "not speed" if limit == usable_cpus() else "a cap on a Ray cluster's")
            raise ConfigError("workers", f"{exc.message} ({limit}: {why})") from None


@dataclass(frozen=True)
class ExperimentOutcome:
    """What a finished ``cmommt experiment`` produced."""

    progress: Progress
    stats: list[dict[str, Any]]
    files: list[Path]
    plan: estimate.Plan | None = None
    """Size and expected cost of the sweep, as printed before it started."""
    bounds: Progress | None = None
    """The bound computations (sweeps): scenarios computed now and found stored."""


def validate_sweep(defn: Definition, grid: Grid) -> None:
    """Build every point's Scenario and every controller once, so bad values fail now."""
    from cmommt.controllers import get_controller, parse_params

    if not grid.points and not grid.radii:
        raise ConfigError("work_radius", "empty list")
    for p in grid.sweep_points():
        point_scenario(p.n_robots, p.n_targets, p.work_radius, p.overrides_json,
                       defn.steps, defn.knowledge, 0)
    for name in defn.controller_params:
        if name not in grid.controllers:
            raise ConfigError(f"param.{name}", f"controller {name!r} is not in --controllers")
    for c in grid.controllers:
        parse_params(get_controller(c), defn.controller_params.get(c, {}))


def check_stored_params(defn: Definition, grid: Grid, rows: list[dict[str, Any]]) -> None:
    """Refuse to resume runs whose stored parameters differ from what would run now.

    The definition hash pins only the parameters given on the command line, so a changed
    default would silently mix two controllers in one store.  Each stored row holds what
    its controller reported of itself (``params_dict``: the effective parameters, and for
    ``learned`` the fingerprint of its policy); a field missing from an older row is
    read as :func:`~cmommt.controllers.base.stored_params` says (what its absence meant
    when the row was made, else today's default).
    """
    import json

    from cmommt.controllers import get_controller, make_controller
    from cmommt.controllers.base import flat_params, stored_params

    current: dict[str, dict[str, Any]] = {}
    seen: set[tuple[str, str]] = set()
    for row in rows:
        ctrl, text = str(row.get("controller")), str(row.get("controller_params"))
        if ctrl not in grid.controllers or (ctrl, text) in seen:
            continue
        seen.add((ctrl, text))
        if ctrl not in current:
            made = make_controller(ctrl, defn.controller_params.get(ctrl, {})).params_dict()
            current[ctrl] = flat_params(json.loads(json.dumps(made, default=str)))
        now = current[ctrl]
        stored = flat_params(stored_params(get_controller(ctrl), json.loads(text)))
        for key in sorted(stored):
            if key not in now:
                raise ConfigError(f"param.{ctrl}", f"the store's runs of {ctrl} have a "
                                  f"parameter {key!r} this cmommt does not know; write to "
                                  f"a new --out")
            if stored[key] != now[key]:
                raise ConfigError(
                    f"param.{ctrl}.{key}",
                    f"the store's runs of {ctrl} were made with {key} = "
                    f"{json.dumps(stored[key], default=str)}, this run would use "
                    f"{json.dumps(now[key], default=str)} (a changed default); resume "
                    f"with the cmommt that made them (version "
                    f"{row.get('package_version', '?')}, {row.get('finished_at', '?')}) "
                    f"or write to a new --out")


def _trajectory_path(out: Path, spec: RunSpec) -> Path:
    return out / f"fig4_{spec.controller}_{spec.n_robots}x{spec.n_targets}_r{spec.work_radius:g}.npz"


def run_experiment(req: ExperimentRequest) -> ExperimentOutcome:
    """Compute what is missing from the store and write the outputs (see module doc)."""
    defn, grid = req.definition, req.grid
    info = get_experiment(defn.experiment)
    if info.kind == "solves":
        return _run_solves(req)
    validate_sweep(defn, grid)
    exists = check_store(req.db, defn.to_json(), defn.hash)
    keep = info.name == "fig4"
    specs = plan_runs(defn, grid, keep_result=keep)
    stored_keys, stored_rows = _stored(req.db, "runs") if exists else (set(), [])
    check_stored_params(defn, grid, stored_rows)

    def missing(stored: set[tuple[Any, ...]]) -> list[RunSpec]:
        return [s for s in specs if s.key() not in stored
                or (keep and not _trajectory_path(req.out, s).exists())]

    todo_keys = {s.key() for s in missing(stored_keys)}
    plan = estimate.plan_sweep(defn.experiment, specs,
                               {s.key() for s in specs} - todo_keys, stored_rows, req.workers)
    if req.dry_run:
        return _dry_run(req, plan, "controller")
    if req.report_only:
        return _report_only(req, info, specs, exists, plan)
    _check_sweep_memory(req, specs)
    with make_engine(req.engine, req.workers) as engine:
        # Notes only now, so that a bad input is still reported as exactly one line.
        for note in req.notes:
            print(note, file=sys.stderr)
        _make_out(req)
        with ResultStore.open(req.db, defn.experiment, defn.to_json(), defn.hash,
                              source_version()) as store:
            # The plan only once the store is open: an unusable --db stays one line.
            print(plan.table("controller"), file=sys.stderr)
            todo = missing(store.keys("runs"))
            todo_by_key = {s.key(): s for s in todo}
            size = req.batch or auto_batch(len(todo), req.workers)
            batches = chunks(todo, size) if req.batch else \
                ramped_chunks(todo, size, req.workers)

            def save(item: Any) -> None:
                row, result = item
                if result is not None:
                    spec = todo_by_key[row_key("runs", row)]
                    result.save(_trajectory_path(req.out, spec))

            progress = execute(store, "runs", defn.hash, engine, execute_runs, batches,
                               total=len(specs), stored_before=len(specs) - len(todo),
                               label=defn.experiment, show_progress=req.show_progress,
                               row_of=lambda item: item[0], on_item=save if keep else None,
                               eta=estimate.Eta(plan), key_of=_run_key)
            bound_progress = _fill_bounds(req, store, engine, [bounds_mod.run_scenario(
                vars(s)) for s in specs])
            wanted = {s.key() for s in specs}
            rows = [r for r in store.rows("runs") if row_key("runs", r) in wanted]
            bound_rows = store.rows("bounds")
            bounds = bounds_mod.bounds_by_key(bound_rows)
    stats = report.point_stats(rows, bounds)
    files = _sweep_outputs(req, info, stats, specs, rows, bounds, bound_rows)
    return ExperimentOutcome(progress, stats, files, plan, bound_progress)


def _report_only(req: ExperimentRequest, info: ExperimentInfo, specs: list[RunSpec],
                 exists: bool, plan: estimate.Plan) -> ExperimentOutcome:
    """The report of the grid's runs the store holds (read-only), nothing computed."""
    if not exists:
        raise UsageError(f"db: no such store: {req.db} (--report-only computes nothing)")
    wanted = {s.key() for s in specs}
    with ResultStore.read(req.db) as store:
        rows = [r for r in store.rows("runs") if row_key("runs", r) in wanted]
        bound_rows = store.rows("bounds")
    _make_out(req)
    bounds = bounds_mod.bounds_by_key(bound_rows)
    stats = report.point_stats(rows, bounds)
    files = _sweep_outputs(req, info, stats, specs, rows, bounds, bound_rows)
    progress = Progress(len(specs), len(rows), 0, 0, 0.0)
    return ExperimentOutcome(progress, stats, files, plan)


def _check_sweep_memory(req: ExperimentRequest, specs: Sequence[RunSpec]) -> None:
    """Refuse a local sweep whose workers would not fit in memory at once
    (:func:`cmommt.experiments.memory.sweep_bytes`); a Ray cluster's memory is its own."""
    if req.engine != "local" or not specs:
        return
    from cmommt.experiments import memory

    biggest = max(specs, key=lambda s: memory.run_bytes(s.n_robots, s.n_targets, s.steps,
                                                        s.controller))
    run = memory.run_bytes(biggest.n_robots, biggest.n_targets, biggest.steps,
                           biggest.controller)
    # The estimator covers the exact bound (the proven one's memory follows the close
    # target pairs, not n_T^2; it is not estimated).
    info = get_experiment(req.definition.experiment)
    bound = max((memory.bound_bytes(s.n_targets, s.steps) for s in specs
                 if "exact" in bound_methods(info, s.n_targets)), default=0)
    memory.check_fits(memory.sweep_bytes(req.workers, run, bound),
                      f"{req.workers} worker(s) of runs up to {biggest.n_robots} robots, "
                      f"{biggest.n_targets} targets and {biggest.steps} steps", "workers")


def _run_key(row: dict[str, Any]) -> tuple[Any, ...]:
    return row_key("runs", row)


def _stored(db: Path, table: str) -> tuple[set[tuple[Any, ...]], list[dict[str, Any]]]:
    """Keys and rows already in an existing store (read-only)."""
    with ResultStore.read(db) as store:
        return store.keys(table), store.rows(table)


def _dry_run(req: ExperimentRequest, plan: estimate.Plan, what: str) -> ExperimentOutcome:
    print(plan.table(what))
    progress = Progress(plan.total, plan.stored, 0, 0, 0.0)
    return ExperimentOutcome(progress, [], [], plan)


def bound_methods(info: ExperimentInfo, n_targets: int) -> tuple[str, ...]:
    """The bound methods an experiment computes at a point of ``n_targets`` targets
    (:attr:`~cmommt.experiments.definitions.ExperimentInfo.exact_bound_max_targets`,
    :attr:`~cmommt.experiments.definitions.ExperimentInfo.proven_bound_min_targets`)."""
    exact = info.exact_bound_max_targets is None or n_targets <= info.exact_bound_max_targets
    proven = (info.proven_bound_min_targets is not None
              and n_targets >= info.proven_bound_min_targets)
    return ("exact",) * exact + ("proven",) * proven


def _fill_bounds(req: ExperimentRequest, store: ResultStore, engine: Any,
                 scenarios: list[Scenario]) -> Progress:
    """Compute and commit the bounds of ``scenarios`` that ``store`` lacks."""
    info = get_experiment(req.definition.experiment)

    def methods(sc: Scenario) -> tuple[str, ...]:
        return bound_methods(info, sc.n_targets)

    todo = bounds_mod.missing_specs(scenarios, store.keys("bounds"), methods)
    total = len({(bounds_mod.scenario_key(sc), m) for sc in scenarios for m in methods(sc)})
    batches = chunks(todo, req.batch or auto_batch(len(todo), req.workers, cap=64))
    return execute(store, "bounds", req.definition.hash, engine, bounds_mod.execute_bounds,
                   batches, total=total, stored_before=total - len(todo), label="bounds",
                   show_progress=req.show_progress and bool(todo), unit="bounds")


def _make_out(req: ExperimentRequest) -> None:
    try:
        req.out.mkdir(parents=True, exist_ok=True)
        req.db.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"out: cannot create {req.out}: {exc.strerror}") from None


def _beside(path: Path, folder: Path) -> str:
    """``path`` as the report in ``folder`` should cite it: relative to that folder, so
    that the report still points at its store when both are moved or committed."""
    return os.path.relpath(path.resolve(), folder.resolve())


def _header(req: ExperimentRequest, info: ExperimentInfo) -> list[str]:
    d = req.definition
    lines = [f"# cmommt experiment {info.name}: {info.title}", "",
             # The marker tells the docs test to validate, not rerun, the command.
             "Made by:", "", "<!-- docs-test: parse-only -->", "```bash",
             req.command or f"cmommt experiment {info.name}", "```", "",
             f"- package version {source_version()}; definition hash `{d.hash}`",
             f"- definition: `{d.to_json()}`",
             f"- grid: controllers/backends {', '.join(req.grid.controllers)}; "
             + ("points " + ", ".join(p.name for p in req.grid.points) if req.grid.points
                else "teams " + ", ".join(f"{r}/{t}" for r, t in req.grid.teams))
             + (f"; R_work {', '.join(f'{r:g}' for r in req.grid.radii)}"
                if req.grid.radii and not req.grid.points else "")
             + "".join(f"; {c} at n_R <= {n} only" for c, n in req.grid.max_robots
                       if c in req.grid.controllers)
             + (f"; N {', '.join(map(str, req.grid.horizons))}" if req.grid.horizons else "")
             + f"; {req.grid.runs} run(s) per point",
             "- run i of every point uses seed `run_seed(base, i)` (paired across "
             "controllers and radii); engine and worker count do not change results",
             f"- store: `{_beside(req.db, req.out)}`"]
    if req.report_only:
        lines.append("- `--report-only`: the runs the store held when this was written; "
                     "the `runs` columns say how many per point")
    lines += [f"- {n}" for n in req.notes]
    return lines + [""]


#: Baseline of the paired section of sweep reports (the seed's comparison, section 4.2).
PAIRED_BASELINE = report.BASELINE

_BOUND_TEXT = (
    "`bound` is the mean static upper bound on the A-metric of the point's scenarios: at "
    "every step, the most targets n_R discs of radius R1 can cover, as if the robots could "
    "be placed anew at every step (docs/bound.md); no controller can exceed it.  `gap "
    "closed` is the share of the {base} -> bound gap a controller closes, "
    "mean(A - A_{base}) / mean(bound - A_{base}) over the seeds both ran, ± the "
    "delta-method standard error of the paired seeds; — where the mean gap is below 1e-9.")


def _sweep_outputs(req: ExperimentRequest, info: ExperimentInfo,
                   stats: list[dict[str, Any]], specs: list[RunSpec],
                   rows: list[dict[str, Any]],
                   bounds: dict[tuple[Any, ...], float] | None = None,
                   bound_rows: Sequence[Mapping[str, Any]] = ()) -> list[Path]:
    files: list[Path] = []
    head, body = report.point_table_rows(stats)
    report.print_table(f"{info.name}: mean A-metric ± standard error per point", head, body,
                       legend=report.legend_for(head))
    files.append(report.write_csv(req.out / f"{info.name}_points.csv", stats))
    md = _header(req, info)
    md += ["## Mean A-metric per point", "", _BOUND_TEXT.format(base=PAIRED_BASELINE), "",
           report.markdown_table(head, body), ""]
    paired = report.paired_stats(rows, PAIRED_BASELINE, bounds)
    if paired:
        md += [f"## Paired against {PAIRED_BASELINE}", "",
               "Differences of per-seed A-metrics on the runs both controllers have (run i "
               "of every controller uses the same seed); the standard error is that of the "
               "paired sample.", "",
               report.markdown_table(*report.paired_table_rows(paired)), ""]
    if stats and info.name == "knowledge":
        files += _knowledge_outputs(req, stats, md)
    elif stats and info.points:
        files += _scale_outputs(req, stats, rows, bound_rows, md)
    elif stats and info.name != "fig4":
        files += report.plot_sweep(stats, req.out, info.name)
        md += ["## Plots", ""] + [f"![{p.stem}]({p.name})" for p in files[1:]] + [""]
        cmp = report.seed_comparison(info.name, stats)
        if cmp:
            md += ["## Next to the seed (section 4.2)", "",
                   "Levels average the team sizes; gains are relative, "
                   "(A_c / A_acmommt - 1). The seed reads these off its plots, so its "
                   "numbers are approximate.", "", cmp, ""]
    if info.name == "fig4":
        files += _plot_fig4(req, specs)
        md += ["## Example runs", ""] + [f"![{p.stem}]({p.name})" for p in files[1:]] + [""]
    files.append(report.write_text(req.out / "report.md", "\n".join(md) + "\n", ".md"))
    return files


_SCALE_TEXT = (
    "Each table is one series of points (n_T = 4 n_R): the seed's density, R_work = 20000 "
    "sqrt(n_T / 8), and the fixed area R_work = 20000 (the same point at 2/8).  `gap "
    "closed` is the share of the {base} -> bound gap closed (± s.e., paired seeds), held "
    "to the exact bound where it is stored and to the proven upper bound elsewhere (so "
    "understated there, if at all); `ms/step` is the median CPU time of a run per "
    "robot-step [ms], the worker's process time, so other jobs on the machine count less "
    "than in wall time.")

_SCALE_BOUND_TEXT = (
    "`exact` is the mean static bound, `proven` the mean of the proven upper bound on it "
    "(docs/bound.md), over the point's seeds (a count in brackets: over that many only); "
    "`max gap` is the largest per-seed proven - exact where both are stored.")


def _scale_outputs(req: ExperimentRequest, stats: list[dict[str, Any]],
                   rows: list[dict[str, Any]], bound_rows: Sequence[Mapping[str, Any]],
                   md: list[str]) -> list[Path]:
    """The scale study's tables, CSVs and figures (:mod:`.report.scale`); appends its
    sections to ``md``."""
    from cmommt.experiments.report import scale

    sstats = scale.scale_stats(stats, rows)
    gaps = scale.bound_gaps(rows, bound_rows)
    files = [report.write_csv(req.out / "scale_points.csv",
                              [{k: v for k, v in s.items() if k != "areas"} | {
                                  "areas": "+".join(s["areas"])} for s in sstats]),
             report.write_csv(req.out / "scale_bounds.csv",
                              [{k: v for k, v in g.items() if k != "areas"} | {
                                  "areas": "+".join(g["areas"])} for g in gaps])]
    figures = scale.plot_scale(sstats, gaps, req.out, req.definition.to_json())
    md += ["## Against the team size", "", _SCALE_TEXT.format(base=PAIRED_BASELINE), ""]
    for area in scale.AREAS:
        md += [f"### {scale.AREA_TEXT[area]}", "",
               report.markdown_table(*scale.scale_table_rows(sstats, area)), ""]
    md += ["### The bound: exact and proven", "", _SCALE_BOUND_TEXT, "",
           report.markdown_table(*scale.bound_table_rows(gaps)), "",
           "## Plots", ""] + [f"![{p.stem}]({p.name})" for p in figures] + [""]
    return files + figures


_KNOWLEDGE_TEXT = (
    "Each axis varies one setting of what robots sense or hear from the seed's world "
    "(marked *, the first value of every axis; `combined` varies several); "
    "docs/knowledge.md says what each setting means.  `gap closed` is the share of the "
    "{base} -> bound gap closed at that setting, on the same seeds (± s.e.); the bound "
    "is the same at every setting of a team (it depends only on the targets).")


def _knowledge_outputs(req: ExperimentRequest, stats: list[dict[str, Any]],
                       md: list[str]) -> list[Path]:
    """The knowledge frontier's tables, CSV and figures (:mod:`.report.knowledge`);
    appends its sections to ``md``."""
    from cmommt.experiments.report import knowledge

    rows = knowledge.axis_table(stats)
    files = [report.write_csv(req.out / "knowledge_axes.csv", rows)]
    figures = knowledge.plot_knowledge(rows, req.out, req.definition.to_json())
    md += ["## Against each axis", "", _KNOWLEDGE_TEXT.format(base=PAIRED_BASELINE), ""]
    for n_r, n_t in sorted({(r["n_robots"], r["n_targets"]) for r in rows}):
        md += [f"### {n_r} robots, {n_t} targets", "",
               report.markdown_table(*knowledge.axis_table_rows(rows, n_r)), ""]
    md += ["## Plots", ""] + [f"![{p.stem}]({p.name})" for p in figures] + [""]
    return files + figures


def _plot_fig4(req: ExperimentRequest, specs: list[RunSpec]) -> list[Path]:
    from cmommt.sim.result import RunResult
    from cmommt.viz.plot import plot_runs

    plt = report.plots._pyplot()
    files = []
    for ctrl in req.grid.controllers:
        for radius in req.grid.radii:
            mine = [s for s in specs if s.controller == ctrl and s.work_radius == radius
                    and s.run_index == 0]
            # Panels (a), (b), ... with one legend of every mark under them.
            fig = plot_runs([RunResult.load(_trajectory_path(req.out, s)) for s in mine])
            files.append(report.save_figure(fig, req.out / f"fig4_{ctrl}_r{radius:g}.png"))
            plt.close(fig)
    return files


def _run_solves(req: ExperimentRequest) -> ExperimentOutcome:
    defn, grid = req.definition, req.grid
    info = get_experiment(defn.experiment)
    installed = fig2_mod.installed_backend_names()
    for b in grid.controllers:
        if b not in installed:
            raise UsageError(f"backends: backend {b!r} is not installed; installed: "
                             f"{', '.join(installed) or 'none'}")
    if not grid.horizons:
        raise ConfigError("horizons", "empty list")
    for h in grid.horizons:
        if h < 1:
            raise ConfigError("horizons", f"must be integers >= 1, got {h}")
    fig2_mod.solve_strategy(defn.solver)  # fail early
    exists = check_store(req.db, defn.to_json(), defn.hash)
    total = len(grid.controllers) * len(grid.horizons) * len(grid.teams) * grid.runs
    stored_keys, stored_rows = _stored(req.db, "solves") if exists else (set(), [])
    keys = [(defn.experiment, b, h, n_r, n_t, i) for b in grid.controllers
            for h in grid.horizons for n_r, n_t in grid.teams for i in range(grid.runs)]
    plan = estimate.plan_solves(defn.experiment, keys, stored_keys, stored_rows,
                                defn.solver.get("time_limit"), req.workers)
    if req.dry_run:
        return _dry_run(req, plan, "backend")
    with make_engine(req.engine, req.workers) as engine:
        _make_out(req)
        with ResultStore.open(req.db, defn.experiment, defn.to_json(), defn.hash,
                              source_version()) as store:
            print(plan.table("backend"), file=sys.stderr)
            stored = store.keys("solves")
            # A task is one model size's batch of states: the model and the session
            # are built once per task, as a controller would reuse them.
            tasks = plan_solves(defn, grid, stored, req.batch or 50)
            todo = sum(len(t.samples) for t in tasks)
            progress = execute(store, "solves", defn.hash, engine, fig2_mod.execute_solves,
                               tasks, total=total, stored_before=total - todo,
                               label="fig2", show_progress=req.show_progress, unit="solves",
                               eta=estimate.Eta(plan),
                               key_of=lambda row: row_key("solves", row))
            rows = [r for r in store.rows("solves") if r["backend"] in grid.controllers
                    and r["horizon"] in grid.horizons
                    and (r["n_robots"], r["n_targets"]) in grid.teams
                    and r["sample_index"] < grid.runs]
    stats = report.solve_stats(rows)
    head, body = report.solve_table_rows(stats)
    report.print_table("fig2: solve time of one MILP", head, body)
    files = [report.write_csv(req.out / "fig2_solves.csv", stats)]
    if rows:
        files += report.plot_solves(rows, req.out)
    md = _header(req, info) + [
        "## Solve time per model size", "", report.markdown_table(head, body), "",
        "The seed (Fig. 2) solved 200 random states per size with CPLEX through MPT on a "
        "2.53 GHz dual core; compare the growth with model size rather than absolute "
        "times.", ""] + ([f"![fig2]({files[1].name})", ""] if rows else [])
    files.append(report.write_text(req.out / "report.md", "\n".join(md) + "\n", ".md"))
    return ExperimentOutcome(progress, stats, files, plan)
