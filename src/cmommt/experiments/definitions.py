"""The seed's experiments: defaults, the hashed definition, the grid and its runs.

Two things describe a sweep:

* its **definition** (:class:`Definition`): everything that decides the *outcome* of a
  single run -- experiment name, run length, base seed, knowledge rule, controller
  parameters (and, for ``fig2``, the solver options).  Its canonical JSON is hashed and
  pinned in the store; a store made by another definition is refused.
* its **grid** (:class:`Grid`): *which* runs to do -- controllers (or backends), team
  sizes, work radii (or horizons) and the number of runs per point.  The grid is not
  hashed: the same store can be extended with more radii or more runs and stays
  consistent, because run ``i`` of any point has the same seed (:mod:`.seeding`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from cmommt.config import KNOWLEDGE_RULES
from cmommt.errors import ConfigError
from cmommt.experiments.seeding import run_seed
from cmommt.experiments.store import row_key
from cmommt.registry import Registry
from cmommt.validation import check_int, check_real

#: The work-radius grid of the seed's Fig. 3 [units].
SEED_RADII = (1000.0, 2000.0, 5000.0, 8000.0, 11000.0, 15000.0, 22000.0, 30000.0,
              40000.0, 50000.0)


@dataclass(frozen=True)
class ExperimentInfo:
    """Defaults of one experiment, taken from the seed paper, section 4."""

    name: str
    """Registry key, e.g. ``"fig3"``."""
    kind: str
    """``"sweep"`` (simulation runs per point) or ``"solves"`` (single-MILP timings)."""
    title: str
    """One line for ``--help`` and the report."""
    controllers: tuple[str, ...] = ()
    """Default controllers (sweeps) -- filtered to the registered ones."""
    robots: tuple[int, ...] = (1, 2, 3, 4, 5)
    """Default team sizes n_R."""
    targets_per_robot: int | None = None
    """n_T = targets_per_robot * n_R; ``None`` when ``teams`` is fixed."""
    teams: tuple[tuple[int, int], ...] = ()
    """Fixed (n_R, n_T) pairs (``fig4``)."""
    radii: tuple[float, ...] = SEED_RADII
    """Default work radii R_work [units]."""
    runs: int = 250
    """Default runs (or solved states) per point."""
    horizons: tuple[int, ...] = ()
    """Prediction horizons N (``fig2``)."""


EXPERIMENTS: Registry[ExperimentInfo] = Registry("experiment")
for _info in (
        ExperimentInfo("fig2", "solves", "solve time of one MILP vs model size (seed Fig. 2)",
                       targets_per_robot=2, runs=200, radii=(), horizons=(3, 5)),
        ExperimentInfo("fig3", "sweep", "mean A-metric vs work radius, n_T = 4 n_R "
                       "(seed Fig. 3)", controllers=("mpc-seed", "mpc", "acmommt"),
                       targets_per_robot=4),
        ExperimentInfo("ratio1", "sweep", "mean A-metric vs work radius, n_T = n_R "
                       "(seed section 4.2, 1:1 study)",
                       controllers=("mpc-seed", "mpc", "acmommt"), targets_per_robot=1),
        # The seed does not give Fig. 4's work radius; 20000 is the Scenario default.
        ExperimentInfo("fig4", "sweep", "example runs 4 robots/16 targets and 5/5 "
                       "(seed Fig. 4)", controllers=("mpc-seed", "mpc", "acmommt"),
                       teams=((4, 16), (5, 5)), radii=(20000.0,), runs=1),
        # The paired study that the decentralized-MPC acceptance asks for (docs/mpc.md):
        # 1/4 at two team sizes and 1:1, small to large areas, 32 shared seeds.
        ExperimentInfo("study", "sweep", "paired study of the decentralized MPC: 2/8, "
                       "3/3, 5/20 at R_work 5000/20000/50000",
                       controllers=("mpc-seed", "mpc", "acmommt", "mpc-central"),
                       teams=((2, 8), (3, 3), (5, 20)), radii=(5000.0, 20000.0, 50000.0),
                       runs=32),
    ):
    EXPERIMENTS.add(_info.name, _info)


#: The seed's target density: 8 targets in a work area of radius 20000 (section 4.2).
SEED_DENSITY_RADIUS = 20000.0
SEED_DENSITY_TARGETS = 8


def seed_density_radius(n_targets: int) -> float:
    """R_work [units] that holds ``n_targets`` at the seed's density (the area grows with
    the targets): ``20000 sqrt(n_T / 8)``."""
    return SEED_DENSITY_RADIUS * math.sqrt(n_targets / SEED_DENSITY_TARGETS)


def parse_team(text: str) -> tuple[int, int]:
    """A team written ``NR/NT`` (``"5/20"``) as ``(n_R, n_T)``.

    Raises :class:`~cmommt.errors.ConfigError` on field ``teams`` otherwise.
    """
    n_r, slash, n_t = str(text).partition("/")
    try:
        if not slash:
            raise ValueError
        return check_int("teams", int(n_r), 1), check_int("teams", int(n_t), 1)
    except (ValueError, ConfigError):
        raise ConfigError("teams", "expected NR/NT with n_R, n_T >= 1, such as 5/20, "
                          f"got {text!r}") from None


def parse_point(text: str) -> tuple[int, int, float]:
    """A sweep point written ``NRxNT@RWORK`` (``"2x8@20000"``) as ``(n_R, n_T, R_work)``.

    Raises :class:`~cmommt.errors.ConfigError` on field ``points`` otherwise.
    """
    team, at, radius = str(text).partition("@")
    n_r, x, n_t = team.partition("x")
    try:
        if not (at and x):
            raise ValueError
        point = (check_int("points", int(n_r), 1), check_int("points", int(n_t), 1),
                 check_real("points", float(radius), 0.0))
    except (ValueError, ConfigError):
        raise ConfigError("points", "expected NRxNT@RWORK with n_R, n_T >= 1 and "
                          f"R_work > 0, such as 2x8@20000, got {text!r}") from None
    return int(point[0]), int(point[1]), float(point[2])


def point_name(n_robots: int, n_targets: int, work_radius: float) -> str:
    """The ``NRxNT@RWORK`` name of a point (:func:`parse_point` reads it back)."""
    return f"{n_robots}x{n_targets}@{work_radius:g}"


def get_experiment(name: str) -> ExperimentInfo:
    return EXPERIMENTS.get(name)


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"))


@dataclass(frozen=True)
class Definition:
    """What decides a single run's outcome; hashed and pinned in the store."""

    experiment: str
    """Experiment name (a key of :data:`EXPERIMENTS`)."""
    steps: int = 200
    """Run length T [steps] (sweeps; ignored by ``fig2``)."""
    seed: int = 0
    """Base seed; run i uses :func:`~cmommt.experiments.seeding.run_seed` (seed, i)."""
    knowledge: str = "seed-4.2"
    """Knowledge rule of the scenario."""
    controller_params: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    """User-given parameters per controller name (defaults are not hashed)."""
    solver: Mapping[str, Any] = field(default_factory=dict)
    """Solver options of ``fig2``: a solve strategy (:func:`~cmommt.planning.parse_strategy`)."""

    def __post_init__(self) -> None:
        get_experiment(self.experiment)
        check_int("steps", self.steps, 1, 10_000_000)
        check_int("seed", self.seed, 0, 2**63 - 1)
        if self.knowledge not in KNOWLEDGE_RULES:
            raise ConfigError("knowledge", f"must be one of {', '.join(KNOWLEDGE_RULES)}")
        object.__setattr__(self, "controller_params",
                           {k: dict(v) for k, v in sorted(self.controller_params.items())})
        object.__setattr__(self, "solver", dict(self.solver))

    def to_json(self) -> str:
        return _canonical(dataclasses.asdict(self))

    @property
    def hash(self) -> str:
        """First 16 hex digits of the SHA-256 of :meth:`to_json`."""
        return hashlib.sha256(self.to_json().encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Grid:
    """Which runs a sweep does (not hashed; see the module docstring)."""

    controllers: tuple[str, ...]
    """Controller names (sweeps) or backend names (``fig2``)."""
    teams: tuple[tuple[int, int], ...]
    """(n_R, n_T) pairs."""
    radii: tuple[float, ...] = ()
    """Work radii R_work [units] (sweeps)."""
    runs: int = 1
    """Runs (or random states) per point, indices 0..runs-1."""
    horizons: tuple[int, ...] = ()
    """Prediction horizons N (``fig2``)."""

    def __post_init__(self) -> None:
        if not self.controllers:
            raise ConfigError("controllers", "empty list")
        if not self.teams:
            raise ConfigError("robots", "empty list")
        check_int("runs", self.runs, 1, 10_000_000)


@dataclass(frozen=True)
class RunSpec:
    """One simulation run of a sweep: a point, a run index and the seed derived from it."""

    experiment: str
    controller: str
    params_json: str
    """JSON of the user-given controller parameters."""
    n_robots: int
    n_targets: int
    work_radius: float
    steps: int
    knowledge: str
    run_index: int
    seed: int
    keep_result: bool = False
    """Return the whole :class:`~cmommt.sim.result.RunResult` (``fig4`` plots it)."""

    def key(self) -> tuple[Any, ...]:
        """The store's unique key of this run (:func:`~cmommt.experiments.store.row_key`)."""
        return row_key("runs", vars(self))


@dataclass(frozen=True)
class SolveSpec:
    """A batch of ``fig2`` solves: one model size, one backend, several random states."""

    experiment: str
    backend: str
    horizon: int
    n_robots: int
    n_targets: int
    samples: tuple[tuple[int, int], ...]
    """(sample_index, seed) pairs."""
    solver: Mapping[str, Any] = field(default_factory=dict)


def plan_runs(defn: Definition, grid: Grid, keep_result: bool = False) -> list[RunSpec]:
    """Every run of a sweep, ordered run index first so early results cover all points."""
    specs = []
    for i in range(grid.runs):
        seed = run_seed(defn.seed, i)
        for ctrl in grid.controllers:
            params = _canonical(dict(defn.controller_params.get(ctrl, {})))
            for n_r, n_t in grid.teams:
                for radius in grid.radii:
                    specs.append(RunSpec(defn.experiment, ctrl, params, n_r, n_t,
                                         float(radius), defn.steps, defn.knowledge, i, seed,
                                         keep_result))
    return specs


def plan_solves(defn: Definition, grid: Grid, stored: set[tuple[Any, ...]],
                batch: int) -> list[SolveSpec]:
    """``fig2`` solve batches still missing from the store (one model size per batch)."""
    out = []
    for backend in grid.controllers:
        for horizon in grid.horizons:
            for n_r, n_t in grid.teams:
                point = {"experiment": defn.experiment, "backend": backend,
                         "horizon": horizon, "n_robots": n_r, "n_targets": n_t}
                todo = [(i, run_seed(defn.seed, i)) for i in range(grid.runs)
                        if row_key("solves", {**point, "sample_index": i}) not in stored]
                for k in range(0, len(todo), batch):
                    out.append(SolveSpec(defn.experiment, backend, horizon, n_r, n_t,
                                         tuple(todo[k:k + batch]), defn.solver))
    return out
