"""Per-call time of the CMOMMT MILP per backend and formulation, against one LP relaxation.

Run as a script (the command of docs/results/bench_solve.md)::

    python -m benchmarks.bench_solve --states 100

or import :func:`random_states`, :func:`run_benchmark`, :func:`format_tables`.

Models are ``NRxNTxN`` (the seed's parameters, as ``mpc-seed`` and Fig. 2 use them),
``mpc:NRxNTxN`` (the model parameters of the ``mpc`` controller in the default scenario) or
``coop:NRxNTxN`` (those of ``mpc-coop``: per-call target weights, all ones here).
Each variant is a formulation (a set of exact options of :class:`CmommtModelParams` on top
of the model's own parameters), the solver's measured settings (``SolverOptions.tuned``)
on or off, and a warm start on or off.  ``plain`` is the model with every exact option off:
for the seed's parameters that is the seed's formulation to the letter.

States (seeded, :func:`random_states`), meant to look like mid-run CMOMMT situations:

* robots uniform in a disc of radius 5000 around the work-area centre, velocities uniform
  in the disc of radius ``v_max`` (so also within the box of eq. (6));
* each target next to a robot picked uniformly: offset uniform in a disc of radius
  ``2 R1`` around it, heading uniform, speed uniform in [0, 150];
* the timed state is that state advanced by one control period: robots by the first input
  of their optimal plan (HiGHS, untimed), targets along their velocity.  That plan is the
  previous plan the ``+ws`` (warm start) variants shift by one step into a MIP start.

Every (backend, variant) is timed on every state, interleaved state by state so that load
from other processes hits all rows alike, through :meth:`cmommt.planning.Planner.plan`
(writing the state, building the warm start where used, solving), which is the call every
controller makes.  Right after each call the LP relaxation of the same model and state is
solved in its own session (``floor=True``): the ratio of the two times says how far a call
is from one LP solve, the floor a branch-and-bound call builds on.  Each objective is
compared with the reference (HiGHS, ``plain``) on the same state, and each decoded plan is
checked against the plain model's equations.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cmommt.config import Scenario
from cmommt.controllers.mpc import ImprovedMPCParams
from cmommt.mld.cmommt_model import CmommtMILPModel, CmommtModelParams, Formulation
from cmommt.planning import Planner, SolveStrategy
from cmommt.solvers import SolverOptions, Status, get_backend, installed_backends

#: Every flag of Formulation (all off: the plain formulation).
EXACT_FLAGS = ("fixed_targets", "reach_bounds", "continuous_s", "drop_nonbinding_rows",
               "call_big_m", "envelope_cuts", "one_observer", "compact_model")
#: The options that change the formulation (``compact_model`` changes what is passed).
FORMULATION_FLAGS = EXACT_FLAGS[:7]
#: The four options ``mpc`` has used so far.
EXACT4: dict[str, Any] = dict.fromkeys(("fixed_targets", "reach_bounds", "continuous_s",
                        "drop_nonbinding_rows"), True)
ALL_EXACT = dict.fromkeys(FORMULATION_FLAGS, True)
#: The tightened formulation: the four, with per-call big-M constants and envelope cuts.
TIGHT = {**EXACT4, "call_big_m": True, "envelope_cuts": True}
#: HiGHS settings screened for SolverOptions.tuned (rows "exact4+h:NAME").
HIGHS_SETTINGS: dict[str, dict[str, Any]] = {
    "fj0": {"mip_heuristic_run_feasibility_jump": False},
    "fj0+noheur": {"mip_heuristic_run_feasibility_jump": False, "mip_heuristic_effort": 0.0},
    "fj0+nosym": {"mip_heuristic_run_feasibility_jump": False, "mip_detect_symmetry": False},
    "fj0+norestart": {"mip_heuristic_run_feasibility_jump": False, "mip_allow_restart": False},
    "fj0+nosubmip": {"mip_heuristic_run_feasibility_jump": False,
                     "mip_heuristic_run_rins": False, "mip_heuristic_run_rens": False},
    "fj0+pscost0": {"mip_heuristic_run_feasibility_jump": False, "mip_pscost_minreliable": 0},
    "fj0+nosubmip+norestart": {"mip_heuristic_run_feasibility_jump": False,
                               "mip_heuristic_run_rins": False,
                               "mip_heuristic_run_rens": False, "mip_allow_restart": False},
}


@dataclass(frozen=True)
class Variant:
    """One formulation/solver-setting row of the tables."""

    name: str
    params: dict[str, Any] = field(default_factory=dict)
    tuned: bool = False
    warm: bool = False
    extra: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Raw solver options per backend name (``SolverOptions.extra``)."""


def _variants() -> dict[str, Variant]:
    vs = [Variant("plain"),
          Variant("plain-fit", {"drop_nonbinding_rows": True}),
          Variant("plain+tuned", tuned=True),
          Variant("exact4", dict(EXACT4)),
          Variant("exact4+tuned", dict(EXACT4), tuned=True),
          *[Variant(f"exact4+{short}", {**EXACT4, f: True}, tuned=True)
            for short, f in (("bigm", "call_big_m"), ("env", "envelope_cuts"),
                             ("one", "one_observer"))],
          Variant("all", dict(ALL_EXACT), tuned=True),
          Variant("tight", dict(TIGHT)),
          Variant("tight+tuned", dict(TIGHT), tuned=True),
          Variant("tight+ws", dict(TIGHT), warm=True),
          Variant("tight+tuned+ws", dict(TIGHT), tuned=True, warm=True),
          Variant("exact4+tuned+ws", dict(EXACT4), tuned=True, warm=True),
          Variant("exact4+compact", {**EXACT4, "compact_model": True}, tuned=True),
          Variant("tight+compact", {**TIGHT, "compact_model": True}, tuned=True),
          Variant("plain+compact", {"compact_model": True}, tuned=True),
          Variant("exact4+compact+ws", {**EXACT4, "compact_model": True}, tuned=True, warm=True),
          Variant("tight+compact+ws", {**TIGHT, "compact_model": True}, tuned=True, warm=True),
          *[Variant(f"exact4+h:{k}", dict(EXACT4), extra={"highs": v})
            for k, v in HIGHS_SETTINGS.items()],
          *[Variant(f"tight+h:{k}", dict(TIGHT), extra={"highs": v})
            for k, v in HIGHS_SETTINGS.items()]]
    return {v.name: v for v in vs}


VARIANTS = _variants()
#: Variants run on every installed backend; the others on HiGHS only (the default backend).
ALL_BACKEND_VARIANTS = ("plain", "plain-fit", "tight", "exact4+tuned", "exact4+compact")
REFERENCE = ("highs", "plain")
FIG2_MODELS = tuple(f"{n}x{2 * n}x{h}" for h in (3, 5) for n in range(1, 6))
DEFAULT_MODELS = ("3x3x5", "mpc:3x5x5", "mpc:3x3x5", *FIG2_MODELS)
DEFAULT_VARIANTS = ("plain", "plain-fit", "plain+tuned", "exact4", "exact4+tuned",
                    "exact4+tuned+ws", "tight", "tight+tuned", "tight+tuned+ws")


@dataclass(frozen=True)
class ModelSpec:
    """A model size and the parameter family it is solved with."""

    family: str
    size: tuple[int, int, int]

    @property
    def label(self) -> str:
        text = "/".join(map(str, self.size))
        return text if self.family == "seed" else f"{self.family} {text}"


def parse_model(text: str) -> ModelSpec:
    family, _, size = text.rpartition(":")
    family = family or "seed"
    parts = size.lower().split("x")
    if family not in ("seed", "mpc", "coop") or len(parts) != 3 \
            or not all(p.isdigit() and int(p) > 0 for p in parts):
        raise argparse.ArgumentTypeError(
            f"model must be NRxNTxN, mpc:NRxNTxN or coop:NRxNTxN, e.g. 3x3x5, got {text!r}")
    return ModelSpec(family, (int(parts[0]), int(parts[1]), int(parts[2])))


def family_params(family: str) -> CmommtModelParams:
    """The model's own parameters (what it means; the formulation is the variant's)."""
    if family == "seed":
        return CmommtModelParams()
    if family == "coop":
        from cmommt.controllers.mpc_coop import CoopMPCParams

        params = CoopMPCParams().model_params(Scenario())
    else:
        params = ImprovedMPCParams().model_params(Scenario())
    return params


def _disc(rng: np.random.Generator, n: int, radius: float) -> np.ndarray:
    r = radius * np.sqrt(rng.uniform(0.0, 1.0, n))
    a = rng.uniform(0.0, 2.0 * np.pi, n)
    return np.column_stack([r * np.cos(a), r * np.sin(a)])


def generate_states(n_robots: int, n_targets: int, count: int, seed: int,
                    params: CmommtModelParams, robot_radius: float = 5000.0,
                    target_speed: float = 150.0) -> list[tuple[np.ndarray, np.ndarray]]:
    """``count`` seeded ``(robots (n_R, 4), targets (n_T, 4))`` pairs (see module doc)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, n_robots, n_targets]))
    out = []
    for _ in range(count):
        robots = np.column_stack([_disc(rng, n_robots, robot_radius),
                                  _disc(rng, n_robots, params.v_max)])
        near = robots[rng.integers(0, n_robots, n_targets), 0:2]
        pos = near + _disc(rng, n_targets, 2.0 * params.observation_range)
        speed = rng.uniform(0.0, target_speed, n_targets)
        head = rng.uniform(0.0, 2.0 * np.pi, n_targets)
        targets = np.column_stack([pos, speed * np.cos(head), speed * np.sin(head)])
        out.append((robots, targets))
    return out


@dataclass
class BenchState:
    robots: np.ndarray
    targets: np.ndarray
    previous_inputs: np.ndarray | None
    """(n_R, N, 2) plan of the state one period earlier (for the warm-start rows)."""


def random_states(n_robots: int, n_targets: int, horizon: int, count: int, seed: int = 0,
                  params: CmommtModelParams | None = None,
                  options: SolverOptions | None = None) -> list[BenchState]:
    """Timed states: generated states advanced one step under their optimal plan."""
    params = CmommtModelParams() if params is None else params
    options = SolverOptions(mip_rel_gap=1e-4, threads=1) if options is None else options
    model = CmommtMILPModel(n_robots, n_targets, horizon, params, Formulation(**EXACT4))
    session = get_backend("highs")(model.milp, options)
    states = []
    for robots, targets in generate_states(n_robots, n_targets, count, seed, params):
        model.write_state(session, robots, targets)
        res = session.solve()
        if res.x is None:
            raise RuntimeError(f"generated state has no plan: {res.status} {res.message}")
        plan = model.decode(res.x)
        nxt_r = plan.robot_states[:, 1].copy()
        nxt_t = targets.copy()
        nxt_t[:, 0:2] += params.dt * targets[:, 2:4]
        states.append(BenchState(nxt_r, nxt_t, plan.inputs))
    return states


@dataclass
class Row:
    """Timings and checks of one (model, backend, variant)."""

    model: ModelSpec
    backend: str
    variant: str
    times: list[float] = field(default_factory=list)
    lp_times: list[float] = field(default_factory=list)
    objectives: list[float] = field(default_factory=list)
    lp_bounds: list[float] = field(default_factory=list)
    statuses: list[str] = field(default_factory=list)
    infeasible_plans: int = 0
    starts: int = 0
    error: str = ""

    def stats(self) -> tuple[float, float, float, float]:
        """median, p90, p99, max [s]."""
        t = np.asarray(self.times)
        return (float(np.median(t)), float(np.percentile(t, 90)), float(np.percentile(t, 99)),
                float(t.max()))

    def floor_ratio(self) -> float:
        """Median over states of call time / LP-relaxation time."""
        return float(np.median(np.asarray(self.times) / np.asarray(self.lp_times)))

    def lp_gaps(self) -> np.ndarray:
        """Per state ``(optimum - LP bound) / max(1, |optimum|)``."""
        obj, lp = np.asarray(self.objectives), np.asarray(self.lp_bounds)
        return (obj - lp) / np.maximum(1.0, np.abs(obj))


class _Runner:
    """One planner of a (backend, variant), with the per-call bookkeeping."""

    def __init__(self, spec: ModelSpec, backend: str, variant: Variant,
                 options: SolverOptions, plain: CmommtMILPModel):
        self.variant = variant
        self.params = family_params(spec.family)
        self.options = dataclasses.replace(options, tuned=variant.tuned,
                                           extra=variant.extra.get(backend, {}))
        self.planner = Planner(SolveStrategy(backend=backend, options=self.options,
                                             formulation=Formulation(**variant.params),
                                             warm_start=variant.warm))
        self.horizon = spec.size[2]
        self.plain = plain
        self.row = Row(spec, backend, variant.name)

    def call(self, st: BenchState, record: bool = True) -> None:
        out = self.planner.plan(st.robots, st.targets, self.horizon, self.params,
                                previous_inputs=st.previous_inputs, floor=True)
        if out.status is Status.ERROR:
            self.row.error = out.message.split(".")[0][:60]
            return
        if not record:
            return
        row = self.row
        row.times.append(out.solve_time)
        row.lp_times.append(out.lp_time if out.lp_time is not None else np.nan)
        row.lp_bounds.append(out.lp_bound if out.lp_bound is not None else np.nan)
        row.statuses.append(out.status.value)
        row.starts += out.start_used
        plan = out.plan if out.status is Status.OPTIMAL else None
        row.objectives.append(plan.objective if plan is not None else np.nan)
        if plan is not None and not self.plain.check_feasible(plan, robots=st.robots,
                                                              targets=st.targets):
            row.infeasible_plans += 1


def run_benchmark(models: list[ModelSpec], n_states: int, backends: list[str],
                  variants: list[str], seed: int = 0, gap: float = 1e-4,
                  progress: Any = None) -> list[Row]:
    """Time every (backend, variant) on the same states of every model (see module doc)."""
    options = SolverOptions(mip_rel_gap=gap, threads=1)
    rows: list[Row] = []
    for spec in models:
        base = family_params(spec.family)
        states = random_states(*spec.size, count=n_states + 1, seed=seed, params=base,
                               options=options)
        warm, states = states[0], states[1:]
        plain = CmommtMILPModel(*spec.size, base)
        runners = []
        for name in variants:
            for backend in backends:
                if backend != "highs" and name not in ALL_BACKEND_VARIANTS:
                    continue
                r = _Runner(spec, backend, VARIANTS[name], options, plain)
                r.call(warm, record=False)  # first solve of a session: native set-up
                runners.append(r)
        live = [r for r in runners if not r.row.error]
        for i, st in enumerate(states):
            for r in live:
                r.call(st)
            if progress is not None:
                progress(spec, i + 1, len(states))
        for r in runners:
            r.planner.close()
        rows += [r.row for r in runners]
    return rows


def _ms(x: float) -> str:
    return f"{1e3 * x:.1f}" if x < 0.1 else f"{1e3 * x:.0f}"


def format_tables(rows: list[Row]) -> str:
    """Two markdown tables (times; checks), each within 80 columns."""
    times = ["| model | backend | variant | med ms | p90 | p99 | max | p99/med | x LP |",
             "|---|---|---|---:|---:|---:|---:|---:|---:|"]
    checks = ["| model | backend | variant | LP gap | gap max | obj diff | bad | starts |",
              "|---|---|---|---:|---:|---:|---:|---:|"]
    by_model: dict[ModelSpec, list[Row]] = {}
    for r in rows:
        by_model.setdefault(r.model, []).append(r)
    for spec, group in by_model.items():
        look = {(r.backend, r.variant): r for r in group}
        ref = look.get(REFERENCE)
        ref_obj = np.asarray(ref.objectives) if ref is not None and not ref.error else None
        for r in group:
            head = f"| {spec.label} | {r.backend} | {r.variant} |"
            if r.error or not r.times:
                why = "licence limit" if ("limit" in r.error or "1016" in r.error) else r.error
                times.append(f"{head} {why or 'no calls'} | | | | | |")
                continue
            med, p90, p99, mx = r.stats()
            times.append(f"{head} {_ms(med)} | {_ms(p90)} | {_ms(p99)} | {_ms(mx)} "
                         f"| {p99 / med:.1f} | {r.floor_ratio():.1f} |")
            gaps = r.lp_gaps()
            obj = np.asarray(r.objectives)
            if ref_obj is not None:
                rel = np.abs(obj - ref_obj) / np.maximum(1.0, np.abs(ref_obj))
                diff = f"{np.nanmax(rel):.0e}" if np.isfinite(rel).any() else "-"
                missing = int(np.isnan(obj).sum())
                if missing:
                    diff += f" ({missing} w/o opt.)"
            else:
                diff = "-"
            gaps = np.maximum(gaps, 0.0)  # round-off below the optimum reads as 0
            checks.append(f"{head} {np.nanmedian(gaps):.1e} | {np.nanmax(gaps):.1e} | {diff} "
                          f"| {r.infeasible_plans} | {r.starts} |")
    return "\n".join(times) + "\n\n" + "\n".join(checks)


def format_goals(rows: list[Row], default: str = "exact4+tuned") -> str:
    """Per model: the default configuration against CPLEX and HiGHS on the plain model."""
    out = ["| model | default ms | CPLEX ms | ratio | HiGHS plain ms | ratio | p99/med |",
           "|---|---:|---:|---:|---:|---:|---:|"]
    by_model: dict[ModelSpec, dict[tuple[str, str], Row]] = {}
    for r in rows:
        by_model.setdefault(r.model, {})[(r.backend, r.variant)] = r
    for spec, look in by_model.items():
        d = look.get(("highs", default))
        if d is None or d.error or not d.times:
            continue
        med, _, p99, _ = d.stats()
        cpx = look.get(("cplex", "plain"))
        label = "plain"
        if cpx is None or cpx.error or not cpx.times:
            cpx, label = look.get(("cplex", "plain-fit")), "fit"
        hs = look.get(("highs", "plain"))
        cells = []
        for ref, name in ((cpx, label), (hs, "")):
            if ref is None or ref.error or not ref.times:
                cells += ["-", "-"]
            else:
                m = ref.stats()[0]
                cells += [f"{_ms(m)}{' (' + name + ')' if name == 'fit' else ''}",
                          f"{med / m:.2f}"]
        out.append(f"| {spec.label} | {_ms(med)} | {' | '.join(cells)} | {p99 / med:.1f} |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--states", type=int, default=100, help="random states per model")
    ap.add_argument("--models", nargs="+", type=parse_model,
                    default=[parse_model(s) for s in DEFAULT_MODELS],
                    help="NRxNTxN (seed parameters), mpc:NRxNTxN or coop:NRxNTxN ...")
    ap.add_argument("--backends", nargs="+", default=None,
                    help="backends (default: every installed one)")
    ap.add_argument("--variants", nargs="+", default=list(DEFAULT_VARIANTS),
                    choices=list(VARIANTS), metavar="VARIANT",
                    help=f"rows (HiGHS only except {', '.join(ALL_BACKEND_VARIANTS)}); "
                    f"choices: {', '.join(VARIANTS)}")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--gap", type=float, default=1e-4, help="relative MIP gap")
    ap.add_argument("--goals", default="exact4+tuned", metavar="VARIANT",
                    help="variant compared with CPLEX in the goals table")
    args = ap.parse_args(argv)
    backends = args.backends or installed_backends()

    def progress(spec: ModelSpec, i: int, n: int) -> None:
        if i % 25 == 0 or i == n:
            print(f"  {spec.label}: {i}/{n}", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    rows = run_benchmark(args.models, args.states, backends, args.variants, args.seed,
                         args.gap, progress)
    print(format_tables(rows))
    if args.goals in args.variants:
        print()
        print(format_goals(rows, args.goals))
    print(f"\n({time.perf_counter() - t0:.0f} s wall)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
