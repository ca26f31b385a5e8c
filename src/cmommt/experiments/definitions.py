"""The seed's experiments: defaults, the hashed definition, the grid and its runs.

Two things describe a sweep:

* its **definition** (:class:`Definition`): everything that decides the *outcome* of a
  single run -- experiment name, run length, base seed, knowledge rule, controller
  parameters (and, for ``fig2``, the solver options).  Its canonical JSON is hashed and
  pinned in the store; a store made by another definition is refused.
* its **grid** (:class:`Grid`): *which* runs to do -- controllers (or backends), the
  points (every team with every work radius, or a list of :class:`Point` scenarios: a
  team, an area and scenario overrides), horizons (``fig2``) and the number of runs per
  point.  The grid is not hashed: the same store can be extended with more points or
  more runs and stays consistent, because run ``i`` of any point has the same seed
  (:mod:`.seeding`), and a point's overrides are part of its runs' key in the store.

An experiment whose points are scenarios is a few lines of :data:`EXPERIMENTS`, for
example three communication ranges of a 5/20 team::

    ExperimentInfo("r3", "sweep", "A vs R3", controllers=("acmommt",), runs=32,
                   points=tuple(Point(5, 20, 20000.0, {"communication_range": r})
                                for r in (3500.0, 5000.0, 10000.0)))

(``scale`` below is one.)  Overrides may name any :class:`~cmommt.config.Scenario`
field but those the point and the run set (:data:`POINT_FIELDS`), with nested mappings
for nested settings; the scenario of a run is ``Scenario.from_dict({base fields,
**overrides})`` (:func:`point_scenario`), built once per point when the sweep is
checked, so a bad override is one line before anything runs.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from cmommt.config import KNOWLEDGE_RULES, Scenario
from cmommt.errors import ConfigError
from cmommt.experiments.seeding import run_seed
from cmommt.experiments.store import row_key
from cmommt.registry import Registry
from cmommt.validation import check_int, check_real

#: The work-radius grid of the seed's Fig. 3 [units].
SEED_RADII = (1000.0, 2000.0, 5000.0, 8000.0, 11000.0, 15000.0, 22000.0, 30000.0,
              40000.0, 50000.0)


#: Scenario fields a point (team, area) or its run (steps, seed) sets; an override may
#: not name them.
POINT_FIELDS = ("n_robots", "n_targets", "work_radius", "steps", "seed")


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"))


def _plain(field_name: str, value: Any) -> Any:
    """``value`` as plain JSON data (mappings with string keys, lists, scalars), or a
    :class:`ConfigError` on ``field_name``."""
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str) or not k:
                raise ConfigError(field_name, f"keys must be non-empty strings, got {k!r}")
            out[k] = _plain(f"{field_name}.{k}", v)
        return out
    if isinstance(value, (list, tuple)):
        return [_plain(field_name, v) for v in value]
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float) and math.isfinite(value):
        return value
    raise ConfigError(field_name, f"must be a string, number, boolean, list or table, "
                      f"got {value!r}")


def override_label(overrides: Mapping[str, Any]) -> str:
    """The overrides written for a person: ``channel.topology=mesh, communication_range=
    8000`` (nested keys dotted, sorted); ``""`` for none."""
    def flat(prefix: str, value: Any) -> list[str]:
        if isinstance(value, Mapping):
            return [x for k in sorted(value) for x in flat(f"{prefix}{k}.", value[k])]
        text = (f"{value:g}" if isinstance(value, float) else
                str(value).lower() if isinstance(value, bool) else
                json.dumps(value) if isinstance(value, list) else str(value))
        return [f"{prefix[:-1]}={text}"]

    return ", ".join(flat("", dict(overrides)))


def overrides_label(overrides_json: str) -> str:
    """:func:`override_label` of a stored ``overrides`` column."""
    return override_label(json.loads(overrides_json or "{}"))


@dataclass(frozen=True)
class Point:
    """One point of a sweep given as a scenario: a team, an area and scenario overrides.

    Examples
    --------
    >>> Point(5, 20, 20000.0, {"communication_range": 8000.0}).name
    '5x20@20000 communication_range=8000'
    """

    n_robots: int
    """Team size n_R (>= 1)."""
    n_targets: int
    """Number of targets n_T (>= 1)."""
    work_radius: float
    """R_work [units] (> 0)."""
    overrides: Mapping[str, Any] = field(default_factory=dict)
    """Scenario fields other than :data:`POINT_FIELDS`, as ``Scenario.from_dict`` takes
    them (nested mappings for nested settings)."""

    def __post_init__(self) -> None:
        check_int("points.n_robots", self.n_robots, 1)
        check_int("points.n_targets", self.n_targets, 1)
        check_real("points.work_radius", self.work_radius, 0.0)
        object.__setattr__(self, "work_radius", float(self.work_radius))
        if not isinstance(self.overrides, Mapping):
            raise ConfigError("points.overrides", f"must be a table of scenario fields, "
                              f"got {self.overrides!r}")
        owned = sorted(set(self.overrides) & set(POINT_FIELDS))
        if owned:
            raise ConfigError(f"points.overrides.{owned[0]}", "is set by the point or the "
                              f"run, not an override (they set {', '.join(POINT_FIELDS)})")
        object.__setattr__(self, "overrides", _plain("points.overrides", self.overrides))

    @property
    def overrides_json(self) -> str:
        """Canonical JSON of the overrides (``{}`` for none): the store's key column."""
        return _canonical(self.overrides)

    @property
    def name(self) -> str:
        """``NRxNT@RWORK`` and the overrides (:func:`override_label`), if any."""
        label = override_label(self.overrides)
        return point_name(self.n_robots, self.n_targets, self.work_radius) + \
            (f" {label}" if label else "")


def point_scenario(n_robots: int, n_targets: int, work_radius: float, overrides_json: str,
                   steps: int, knowledge: str, seed: int) -> Scenario:
    """The scenario of a run at a point: ``Scenario.from_dict({base fields, **overrides})``
    (an override of ``knowledge`` wins over the definition's rule).

    Raises :class:`~cmommt.errors.ConfigError` naming the field (``points.overrides.X``
    for an override; ``robots``/``work_radius`` for the point's own fields)."""
    overrides = json.loads(overrides_json or "{}")
    base = {"n_robots": n_robots, "n_targets": n_targets, "work_radius": float(work_radius),
            "steps": steps, "knowledge": knowledge, "seed": seed}
    try:
        return Scenario.from_dict({**base, **overrides}, prefix="points.overrides")
    except ConfigError as exc:
        name = exc.field.removeprefix("points.overrides.")
        top = name.split(".")[0].split("[")[0]
        if top in overrides:
            raise
        flag = {"n_robots": "robots", "n_targets": "robots"}.get(top, name)
        raise ConfigError(flag, exc.message) from None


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
    points: tuple[Point, ...] = ()
    """Explicit points (scenarios) instead of ``robots``/``teams`` x ``radii``."""
    max_robots: tuple[tuple[str, int], ...] = ()
    """(controller, n_R): the controller runs only at points of at most n_R robots (it
    does not fit beyond; the experiment's docs say why)."""
    exact_bound_max_targets: int | None = None
    """The exact static bound only up to this n_T (``None``: at every point)."""
    proven_bound_min_targets: int | None = None
    """The proven bound from this n_T on (``None``: never); where both are computed the
    report gives their gap."""
    seed: int = 0
    """Default base seed (``--seed``)."""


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


#: The scale study's team sizes n_R (issue 32); n_T = 4 n_R.
SCALE_ROBOTS = (1, 2, 5, 10, 20, 50, 100, 128)
#: The scale study's fixed area: R_work = 20000, the Scenario default and Fig. 4's, which
#: is the seed's density at 2/8 (so the two series meet there).
SCALE_FIXED_RADIUS = 20000.0
#: The scale study's base seed: fresh, apart from the held-out study's 0, the learned
#: policy's training and selection bases 101 and 202 (docs/rl.md), benchmarks' 1, 3,
#: 32, 1000 and 5000.
SCALE_SEED = 320032


def scale_points(robots: Sequence[int] = SCALE_ROBOTS) -> tuple[Point, ...]:
    """The scale study's points: every team n_R/4n_R at the seed's density
    (:func:`seed_density_radius`) and in the fixed area :data:`SCALE_FIXED_RADIUS`, once
    where the two are one point."""
    out: dict[str, Point] = {}
    for n_r in robots:
        for radius in (seed_density_radius(4 * n_r), SCALE_FIXED_RADIUS):
            p = Point(n_r, 4 * n_r, radius)
            out.setdefault(p.name, p)
    return tuple(out.values())


def scale_area(point: Point | Mapping[str, Any]) -> tuple[str, ...]:
    """The scale study's series a point belongs to: ``"density"``, ``"fixed"`` or both."""
    n_t, radius = ((point.n_targets, point.work_radius) if isinstance(point, Point)
                   else (int(point["n_targets"]), float(point["work_radius"])))
    return (("density",) * (radius == seed_density_radius(n_t))
            + ("fixed",) * (radius == SCALE_FIXED_RADIUS))


EXPERIMENTS.add("scale", ExperimentInfo(
    "scale", "sweep", "A, the bound and cost per robot-step vs team size, n_R = 1..128, "
    "n_T = 4 n_R, at the seed's density and at R_work 20000",
    controllers=("acmommt", "learned", "local", "random", "mpc-coop", "mpc-seed", "mpc",
                 "mpc-central"),
    robots=SCALE_ROBOTS, radii=(), runs=16, points=scale_points(), seed=SCALE_SEED,
    # benchmarks/scale_fit.py (docs/scale.md): beyond these teams one 200-step run
    # costs more than 120 s of CPU.
    max_robots=(("mpc-coop", 20), ("mpc-seed", 20), ("mpc", 5), ("mpc-central", 5)),
    # The exact bound costs about 7 s at 20/80 and grows as n_T^2 candidate discs;
    # the proven one about 1 s at every size (docs/scale.md), so both up to 80 targets.
    exact_bound_max_targets=80, proven_bound_min_targets=1))


#: The knowledge frontier's teams (issue 31): the study's 1/4 teams on its large area.
KNOWLEDGE_TEAMS = ((2, 8), (5, 20))
KNOWLEDGE_RADIUS = 20000.0
_D = "sensing.detection_range"


def _ov(**kw: Any) -> dict[str, Any]:
    """Overrides from ``section__field=value`` keywords (nested settings as tables)."""
    out: dict[str, Any] = {}
    for key, value in kw.items():
        head, _, rest = key.partition("__")
        if rest:
            out.setdefault(head, {})[rest] = value
        else:
            out[head] = value
    return out


_DOWN = [{"robot": 0, "step": 100, "kind": "breakdown"}]
_SILENT = [{"robot": 0, "step": 100, "kind": "silent"}]
#: The knowledge frontier's axes: each varies what robots sense or hear from the seed's
#: world (the first value of every axis, no override) along one setting; the last axis
#: combines settings.  ``(label, overrides)`` per value; a label names the value in the
#: axis's unit (docs/knowledge.md).
KNOWLEDGE_AXES: dict[str, tuple[tuple[str, dict[str, Any]], ...]] = {
    "detection range [units]": (
        ("2600 = R1", {}), ("3000", _ov(sensing__detection_range=3000.0)),
        ("5000", _ov(sensing__detection_range=5000.0)),
        ("8000", _ov(sensing__detection_range=8000.0))),
    "topology": (
        ("range", {}), ("mesh", _ov(channel__topology="mesh")),
        ("broadcast", _ov(channel__topology="broadcast"))),
    "R3 [units]": (
        ("5000", {}), ("8000", _ov(communication_range=8000.0)),
        ("12000", _ov(communication_range=12000.0))),
    "loss per link": (
        ("0", {}), ("0.1", _ov(channel__loss=0.1)), ("0.3", _ov(channel__loss=0.3)),
        ("0.5", _ov(channel__loss=0.5)),
        ("bursts 0.25", _ov(channel__burst_enter=0.1, channel__burst_exit=0.3))),
    "delay [steps]": (
        ("0", {}), ("1", _ov(channel__delay=1)), ("2", _ov(channel__delay=2)),
        ("5", _ov(channel__delay=5))),
    "noise sd [units, units/s]": (
        ("0", {}), ("100, 10", _ov(sensing__position_noise=100.0,
                                   sensing__velocity_noise=10.0)),
        ("500, 50", _ov(sensing__position_noise=500.0, sensing__velocity_noise=50.0))),
    "detection probability": (
        ("1", {}), ("0.7", _ov(sensing__detection_probability=0.7)),
        ("1 to 0.3 at 5000", _ov(sensing__detection_range=5000.0,
                                 sensing__detection_probability_edge=0.3))),
    "fault of robot 0 at step 100": (
        ("none", {}), ("breakdown", {"faults": _DOWN}), ("silent", {"faults": _SILENT})),
    "knowledge rule": (
        ("seed-4.2", {}), ("sensing", {"knowledge": "sensing"}),
        ("sensing, D 5000, mesh", {"knowledge": "sensing", **_ov(
            sensing__detection_range=5000.0, channel__topology="mesh")}),
        ("sensing, D 5000, broadcast", {"knowledge": "sensing", **_ov(
            sensing__detection_range=5000.0, channel__topology="broadcast")}),
        ("global", {"knowledge": "global"})),
    "combined": (
        ("seed's world", {}),
        ("D 5000, mesh", _ov(sensing__detection_range=5000.0, channel__topology="mesh")),
        ("D 5000, broadcast", _ov(sensing__detection_range=5000.0,
                                  channel__topology="broadcast")),
        ("loss 0.3, delay 2", _ov(channel__loss=0.3, channel__delay=2)),
        ("D 5000, mesh, loss 0.3, delay 2", _ov(
            sensing__detection_range=5000.0, channel__topology="mesh", channel__loss=0.3,
            channel__delay=2))),
}


def knowledge_points() -> tuple[Point, ...]:
    """Every value of every axis of :data:`KNOWLEDGE_AXES` at each team of
    :data:`KNOWLEDGE_TEAMS` on R_work :data:`KNOWLEDGE_RADIUS`, each scenario once."""
    out: dict[str, Point] = {}
    for n_r, n_t in KNOWLEDGE_TEAMS:
        for values in KNOWLEDGE_AXES.values():
            for _, overrides in values:
                p = Point(n_r, n_t, KNOWLEDGE_RADIUS, overrides)
                out.setdefault(p.name, p)
    return tuple(out.values())


EXPERIMENTS.add("knowledge", ExperimentInfo(
    "knowledge", "sweep", "the knowledge frontier: A and the share of the gap vs what "
    "robots sense and hear (detection range, topology, R3, loss, delay, noise, faults), "
    "2/8 and 5/20 on R_work 20000",
    controllers=("acmommt", "learned", "local", "mpc-coop", "lattice"),
    robots=(2, 5), radii=(), runs=32, points=knowledge_points(),
    exact_bound_max_targets=None))


def get_experiment(name: str) -> ExperimentInfo:
    return EXPERIMENTS.get(name)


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
    teams: tuple[tuple[int, int], ...] = ()
    """(n_R, n_T) pairs (each with every radius); unused with ``points``."""
    radii: tuple[float, ...] = ()
    """Work radii R_work [units] (sweeps); unused with ``points``."""
    runs: int = 1
    """Runs (or random states) per point, indices 0..runs-1."""
    horizons: tuple[int, ...] = ()
    """Prediction horizons N (``fig2``)."""
    points: tuple[Point, ...] = ()
    """Explicit points (sweeps), instead of ``teams`` x ``radii``."""
    max_robots: tuple[tuple[str, int], ...] = ()
    """(controller, n_R): the controller runs only at points of at most n_R robots."""

    def __post_init__(self) -> None:
        if not self.controllers:
            raise ConfigError("controllers", "empty list")
        if not self.teams and not self.points:
            raise ConfigError("robots", "empty list")
        check_int("runs", self.runs, 1, 10_000_000)
        names = [p.name for p in self.points]
        dup = next((n for n in names if names.count(n) > 1), None)
        if dup is not None:
            raise ConfigError("points", f"point {dup} is listed twice")

    def sweep_points(self) -> tuple[Point, ...]:
        """The points of a sweep: ``points``, or every team with every radius."""
        if self.points:
            return self.points
        return tuple(Point(n_r, n_t, float(r)) for n_r, n_t in self.teams
                     for r in self.radii)

    def runs_at(self, controller: str, point: Point) -> bool:
        """Whether ``controller`` runs at ``point`` (:attr:`max_robots`)."""
        cap = dict(self.max_robots).get(controller)
        return cap is None or point.n_robots <= cap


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
    overrides: str = "{}"
    """Canonical JSON of the point's scenario overrides (:attr:`Point.overrides_json`)."""

    def key(self) -> tuple[Any, ...]:
        """The store's unique key of this run (:func:`~cmommt.experiments.store.row_key`)."""
        return row_key("runs", vars(self))

    def scenario(self) -> Scenario:
        """The run's scenario (:func:`point_scenario`)."""
        return point_scenario(self.n_robots, self.n_targets, self.work_radius,
                              self.overrides, self.steps, self.knowledge, self.seed)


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
    points = grid.sweep_points()
    for i in range(grid.runs):
        seed = run_seed(defn.seed, i)
        for ctrl in grid.controllers:
            params = _canonical(dict(defn.controller_params.get(ctrl, {})))
            for p in points:
                if grid.runs_at(ctrl, p):
                    specs.append(RunSpec(defn.experiment, ctrl, params, p.n_robots,
                                         p.n_targets, p.work_radius, defn.steps,
                                         defn.knowledge, i, seed, keep_result,
                                         p.overrides_json))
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
