"""Model-predictive controllers over the CMOMMT MLD model (seed sections 3 and 4).

Three registered controllers share this implementation:

``mpc-seed``
    The decentralized controller exactly as the seed writes it: each robot builds its
    local subsystem (itself, teammates within R3, the targets it knows; at most
    ``n_robots_max`` robots and ``n_targets_max`` targets, the closest ones), applies the
    ignore rule of section 4, solves the CFTOC (19) of eqs. (2)-(18) with box velocity
    bounds on a model taken from a bank built once per size, and applies the first input
    of its own plan.  With no target it follows the teammate observing the most targets
    (at least 2), otherwise it searches by random movement.
``mpc``
    The same controller with the improvements that measurement justified switched on
    (see :data:`MPC_DEFAULTS` and ``docs/mpc.md``).
``mpc-central``
    One MILP over all robots and all targets with global knowledge.

Real-time budget: every solve gets a time limit (default: the control period ``dt``).
On a time limit the best plan found is used; with none, the robot falls back to the
rest of its previous plan shifted by one step, else it brakes.  Solve time, status and
deadline misses are recorded per robot and step.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from cmommt.config import Scenario
from cmommt.controllers.base import (
    Controller,
    DecentralizedController,
    RobotController,
    flat_params,
    register_controller,
)
from cmommt.controllers.baselines import RandomWalk, velocity_tracking
from cmommt.controllers.memory import TargetMemory
from cmommt.errors import ConfigError
from cmommt.mld.cmommt_model import EXACT_FORMULATION, EXACT_SPEEDUPS, CmommtModelParams, \
    Formulation
from cmommt.planning import Planner, PlanOutcome, SolveStrategy
from cmommt.sim.interface import Command, Decision, Observation, RobotCommand
from cmommt.sim.network import Message
from cmommt.sim.views import LocalView
from cmommt.solvers import SolverOptions
from cmommt.validation import check_bool_fields, check_int, check_real

#: Model fields that the scenario sets (the controller's sample time is the simulation
#: step, and its limits are the robots'); a controller configuration may not set them.
SCENARIO_MODEL_FIELDS = ("dt", "observation_range", "work_radius", "u_max", "v_max")
#: Flat parameter names of earlier versions, kept working: each maps onto model fields.
#: The formulation flags were fields of the ``model`` table when the stored studies in
#: ``benchmarks/results`` and ``docs/results`` were run; ``model.NAME`` keeps naming them.
LEGACY_NAMES: dict[str, tuple[str, ...]] = {
    **{name: (f"model.{name}",) for name in ("rho", "n_s", "n_d", "q_delta", "q_z", "q_u",
                                              "q_center", "center_weighting",
                                              "velocity_constraint")},
    "exact_speedups": tuple(f"formulation.{name}" for name in EXACT_SPEEDUPS),
    **{f"model.{f.name}": (f"formulation.{f.name}",) for f in dataclasses.fields(Formulation)},
}


@dataclass(frozen=True)
class CentralMPCParams:
    """Parameters of ``mpc-central``, which plans one MILP for the whole team: the horizon,
    the model and how it is solved.  The decentralized MPCs add theirs in
    :class:`MPCParams`; the central one has no local models, ignore rule, memory of lost
    targets or search, so it neither lists nor accepts those.

    The MILP's own options are one :class:`~cmommt.mld.cmommt_model.CmommtModelParams`
    in ``model`` (``--param model.q_center=1e-4``); its scenario fields (``dt``, ``R1``,
    ``R_work``, ``u_max``, ``v_max``) come from the scenario at every reset.  The flat
    names of earlier versions (``q_center``, ``exact_speedups``, ...) are still accepted.
    """

    horizon: int = 5
    """Prediction horizon N [steps] (seed Fig. 3: 5)."""
    model: CmommtModelParams = field(default_factory=CmommtModelParams)
    """Options of the MLD model (cost weights, polygons, centring cost); the seed's plain
    model by default."""
    formulation: Formulation = field(default_factory=Formulation)
    """How the model is written for the solver (the exact speed-ups,
    ``--param formulation.fixed_targets=true``); the seed's plain formulation by default."""
    observation_margin: bool = False
    """Use ``R1 cos(pi / n_d)`` inside the model, so that every target the model counts as
    observed is within R1 in truth (the polygonal distance (8) underestimates by up to
    ``1/cos(pi/n_d) - 1``).  Off in the seed's letter."""
    observation_slack: float = 0.0
    """[units] Further shrinks the in-model R1 (after the ``observation_margin`` factor, if
    on), so that targets the model counts as observed are held this far inside R1 and a
    turn of the target does not at once take it out of range.  Seed: 0."""
    backend: str = "highs"
    """MILP backend (see ``cmommt.solvers``)."""
    time_limit: float | None = None
    """Per-call time budget [s]; ``None`` = the control period ``dt``."""
    mip_rel_gap: float = 1e-4
    """Relative MIP gap counted as optimal."""
    warm_start: bool = False
    """Hand every solve a MIP start: this robot's previous plan for the same robots shifted
    by one step, braking at its end (robots it did not plan for brake throughout).  Changes
    only the search.  Seed: off."""
    solver_tuning: bool = False
    """Solve with the backend's settings measured best for the model's size
    (:attr:`~cmommt.solvers.SolverOptions.tuned`).  Changes only the search.  Seed: off."""
    lp_first: bool = False
    """For a robot planning alone (a one-robot model), first solve the LP with the
    observations fixed to "every reachable target-step that is worth something" and skip
    the MILP when the model's bound proves that LP optimal (see
    :meth:`~cmommt.planning.Planner.plan`).  Another optimum only in ties.  Seed: off."""
    drop_bound: bool = False
    """With ``lp_first``: where that bound fails, try a second one, an LP (the relaxation
    with per-call big-Ms and one guessed pair dropped), before the MILP.  Another optimum
    only in ties.  Seed: off."""

    legacy_names: ClassVar[Mapping[str, tuple[str, ...]]] = LEGACY_NAMES
    # Stored runs from before these fields existed ran without them (see stored_params).
    absent_means: ClassVar[Mapping[str, Any]] = {"warm_start": False, "solver_tuning": False,
                                                 "lp_first": False, "drop_bound": False}
    # Runs of mpc-central stored before it had its own Params recorded the decentralized
    # fields, which it never used (see stored_params); they are read past, not accepted.
    stored_unused: ClassVar[tuple[str, ...]] = (
        "n_robots_max", "n_targets_max", "memory_steps", "ignore_rule",
        "follow_min_targets", "search_speed")

    def __post_init__(self) -> None:
        check_bool_fields(self)
        check_int("horizon", self.horizon, 1, 100)
        if not isinstance(self.model, CmommtModelParams):
            raise ConfigError("model", f"must be a table of model options, got {self.model!r}")
        if not isinstance(self.formulation, Formulation):
            raise ConfigError("formulation", "must be a table of formulation options, got "
                              f"{self.formulation!r}")
        plain = CmommtModelParams()
        for name in SCENARIO_MODEL_FIELDS:
            if getattr(self.model, name) != getattr(plain, name):
                raise ConfigError(f"model.{name}", "is set from the scenario; set it in "
                                  "[scenario] instead")
        if self.model.observation_range_model is not None:
            raise ConfigError("model.observation_range_model", "is derived from "
                              "observation_margin and observation_slack; set those instead")
        check_real("observation_slack", self.observation_slack, 0.0, lo_open=False)
        self.strategy(self.time_limit)  # the solver fields: checked where they are used

    def strategy(self, time_limit: float | None) -> SolveStrategy:
        """How every call of this controller is solved, with ``time_limit`` [s] per call."""
        return SolveStrategy(
            backend=self.backend, formulation=self.formulation, lp_first=self.lp_first,
            drop_bound=self.drop_bound, warm_start=self.warm_start,
            options=SolverOptions(time_limit=time_limit, mip_rel_gap=self.mip_rel_gap,
                                  threads=1, tuned=self.solver_tuning))

    def model_params(self, scenario: Scenario) -> CmommtModelParams:
        """``model`` completed with the scenario's fields and the in-model range."""
        r1 = scenario.observation_range
        r1_model = (r1 * np.cos(np.pi / self.model.n_d) if self.observation_margin else r1) \
            - self.observation_slack
        if r1_model <= 0.0:
            raise ConfigError("observation_slack", f"must leave a positive in-model range "
                              f"(R1 = {r1:g}), got {self.observation_slack:g}")
        return dataclasses.replace(
            self.model, dt=scenario.dt, observation_range=r1, work_radius=scenario.work_radius,
            u_max=scenario.robot_max_accel, v_max=scenario.robot_max_speed,
            observation_range_model=None if r1_model == r1 else float(r1_model))


@dataclass(frozen=True)
class MPCParams(CentralMPCParams):
    """Parameters of the decentralized MPC controllers (defaults: the seed's letter, as
    ``mpc-seed``): those of :class:`CentralMPCParams` plus the local model's size, the
    seed's section 4 rules and the memory of lost targets."""

    n_robots_max: int = 3
    """Largest number of robots in a local model, the robot itself included (seed: 3)."""
    n_targets_max: int = 3
    """Largest number of targets in a local model (seed: 3)."""
    memory_steps: int = 0
    """[steps] Per-robot memory of lost targets.  A target this robot itself observed and
    that no teammate observed at its last sighting is kept in the robot's subsystem at its
    dead-reckoned state ``(p + v age dt, v)`` for at most this many steps after it left the
    robot's knowledge, or until it is known again; the memory holds only what this robot
    saw (as A-CMOMMT's predictive tracking).  Remembered targets fill the subsystem slots
    the known ones leave free, closest first.  Seed: 0 (no memory)."""
    ignore_rule: bool = True
    """Section 4: ignore targets in own R1 that are closer to a teammate."""
    follow_min_targets: int = 2
    """Section 4: follow a teammate observing at least this many targets."""
    search_speed: float = 200.0
    """Speed of the random-movement search [units/s]."""

    stored_unused: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        check_int("n_robots_max", self.n_robots_max, 1, 50)
        check_int("n_targets_max", self.n_targets_max, 1, 200)
        check_int("follow_min_targets", self.follow_min_targets, 1, 10_000)
        check_int("memory_steps", self.memory_steps, 0, 1_000_000)
        check_real("search_speed", self.search_speed, 0.0)


def improved_model() -> CmommtModelParams:
    """The model options of ``mpc`` (and, with per-call target weights, of ``mpc-coop``)."""
    return CmommtModelParams(velocity_constraint="polygon", q_center=1e-4,
                             center_weighting="terminal")


@dataclass(frozen=True)
class ImprovedMPCParams(MPCParams):
    """Defaults of ``mpc``: the seed's controller with the measured improvements on.

    Each default and the screen that chose it are in ``docs/mpc.md``: the speed polygon,
    the observation margin, a 20-step memory of lost targets, the exact speed-ups, a
    centring cost on the plan's last step only, 5 targets per local model, and the
    solver's measured settings.
    """

    model: CmommtModelParams = field(default_factory=improved_model)
    formulation: Formulation = EXACT_FORMULATION
    observation_margin: bool = True
    memory_steps: int = 20
    n_targets_max: int = 5
    solver_tuning: bool = True


#: Parameters of ``mpc`` whose defaults differ from the seed's letter (dotted names).
MPC_DEFAULTS = {k: v for k, v in flat_params(ImprovedMPCParams()).items()
                if flat_params(MPCParams())[k] != v}


def _brake(state: np.ndarray, dt: float, a_max: float) -> np.ndarray:
    return velocity_tracking(state, np.zeros(2), dt, a_max)


class _FallbackMemory:
    """Each robot's last plan: its own inputs to fall back on when a solve returns no plan,
    and the inputs it planned for its whole subsystem, for the next call's warm start."""

    def __init__(self) -> None:
        self._plans: dict[int, tuple[int, np.ndarray]] = {}
        self._teams: dict[int, tuple[int, np.ndarray, np.ndarray]] = {}

    def store(self, robot: int, step: int, inputs: np.ndarray,
              team_ids: np.ndarray | None = None, team_inputs: np.ndarray | None = None) -> None:
        self._plans[robot] = (step, inputs)
        if team_ids is not None and team_inputs is not None:
            self._teams[robot] = (step, np.asarray(team_ids), team_inputs)

    def previous_inputs(self, robot: int, step: int, team_ids: np.ndarray) -> np.ndarray | None:
        """``(n, N, 2)``: what the robot's plan of ``step - 1`` gave the robots ``team_ids``
        (NaN rows for robots it did not plan for), or None without such a plan."""
        entry = self._teams.get(robot)
        if entry is None or entry[0] != step - 1:
            return None
        _, ids, inputs = entry
        out = np.full((len(team_ids),) + inputs.shape[1:], np.nan)
        row_of = {int(i): k for k, i in enumerate(ids.tolist())}
        for row, i in enumerate(np.asarray(team_ids).tolist()):
            if int(i) in row_of:
                out[row] = inputs[row_of[int(i)]]
        return out

    def shifted(self, robot: int, step: int) -> np.ndarray | None:
        """The input planned for ``step`` by the last plan, if it covers ``step``."""
        entry = self._plans.get(robot)
        if entry is None:
            return None
        k = step - entry[0]
        return entry[1][k] if 0 < k < entry[1].shape[0] else None

    def clear(self) -> None:
        self._plans.clear()
        self._teams.clear()


@dataclass(frozen=True, eq=False)
class Subsystem:
    """The local subsystem one robot plans for (seed section 2.2 plus optional memory)."""

    robots: np.ndarray          # (n_R, 4), the robot itself first
    targets: np.ndarray         # (n_T, 4)
    target_ids: np.ndarray      # (n_T,) global target indices
    remembered: np.ndarray      # (n_T,) bool: a dead-reckoned target from memory
    robot_ids: np.ndarray | None = None   # (n_R,) global robot indices

    @property
    def n_targets(self) -> int:
        return int(self.target_ids.shape[0])


def make_planner(params: CentralMPCParams, scenario: Scenario) -> Planner:
    """The planner an MPC team solves with: one per team, shared by its robots.

    Its backend sessions keep state between calls (HiGHS starts from its last basis), so
    which of several optimal plans a call returns may depend on the calls before it; the
    robots of one team share one planner as every stored run did.
    """
    budget = params.time_limit if params.time_limit is not None else scenario.dt
    return Planner(params.strategy(budget))


class _MPCBase:
    """Shared pieces of the MPC controllers: the planning call and its fallbacks."""

    params: CentralMPCParams
    scenario: Any

    def _setup(self, planner: Planner) -> None:
        p, sc = self.params, self.scenario
        self.budget = p.time_limit if p.time_limit is not None else sc.dt
        self.planner = planner
        self.model_params = p.model_params(sc)
        self.memory = _FallbackMemory()

    def _plan(self, robots: np.ndarray, targets: np.ndarray, robot: int, step: int,
              team_ids: np.ndarray) -> PlanOutcome:
        warm = self.params.warm_start
        prev = self.memory.previous_inputs(robot, step, team_ids) if warm else None
        return self.planner.plan(robots, targets, self.params.horizon, self.model_params,
                                 previous_inputs=prev)

    def _command_from(self, robot: int, step: int, state: np.ndarray, outcome: PlanOutcome,
                      row: int, team_ids: np.ndarray | None = None) -> RobotCommand:
        sc = self.scenario
        missed = outcome.solve_time > self.budget
        if outcome.inputs is not None:
            own = outcome.inputs[row]
            self.memory.store(robot, step, own, team_ids, outcome.inputs)
            return RobotCommand(accel=own[0], role="mpc", solve_time=outcome.solve_time,
                                status=outcome.status.value, deadline_missed=missed)
        u = self.memory.shifted(robot, step)
        if u is None:
            u = _brake(state, sc.dt, sc.robot_max_accel)
        return RobotCommand(accel=u, role="fallback", solve_time=outcome.solve_time,
                            status=outcome.status.value, deadline_missed=missed)


class MPCRobot(_MPCBase, RobotController):
    """One robot of the decentralized MPC of seed sections 2.2 and 4 (module docstring).

    It solves with the team's planner (:func:`make_planner`); its memory of lost targets
    and its fallback plan are its own.
    """

    params: MPCParams

    def __init__(self, params: MPCParams, scenario: Scenario, robot: int,
                 rng: np.random.Generator, planner: Planner) -> None:
        super().__init__(params, scenario, robot, rng)
        self._setup(planner)
        self.search = RandomWalk(params.search_speed, scenario.turn_probability,
                                 scenario.max_turn_angle_deg)
        # Remembered from the robot's own observation on; forgotten outside the work area
        # (a reflected target is no longer where dead reckoning puts it).
        self.targets_memory = TargetMemory(record="observed")

    def select(self, view: LocalView) -> tuple[np.ndarray, np.ndarray]:
        """Indices (into the view) of the robots and targets of the local subsystem.

        Robots: the robot itself first, then its closest teammates within R3.  Targets:
        the known ones minus those the ignore rule drops, closest first, at most
        ``n_targets_max``.
        """
        p = self.params
        keep = np.ones(view.n_targets, dtype=bool)
        if p.ignore_rule and view.n_targets and view.n_teammates:
            own = view.state[0:2]
            d_self = np.linalg.norm(view.targets[:, 0:2] - own, axis=1)
            d_mates = np.linalg.norm(view.targets[None, :, 0:2] - view.teammates[:, None, 0:2], axis=2)
            closer = (d_mates < d_self[None, :]).any(axis=0)
            keep = ~((d_self <= self.scenario.observation_range) & closer)
        targets = np.flatnonzero(keep)[: p.n_targets_max]
        mates = np.arange(min(view.n_teammates, p.n_robots_max - 1))
        return mates, targets

    def subsystem(self, view: LocalView) -> Subsystem:
        """The robots and targets this robot plans for at this step.

        The seed's selection (:meth:`select`), then, with ``memory_steps > 0``, remembered
        lost targets in the free target slots, closest first; a remembered target whose
        prediction lies within R1 of a teammate is left to that teammate (the ignore rule's
        spirit).  Calling this records the view in the robot's memory.
        """
        p, sc = self.params, self.scenario
        mates, tsel = self.select(view)
        robots = np.vstack([view.state[None, :], view.teammates[mates]])
        robot_ids = np.concatenate([[view.robot], view.teammate_ids[mates]]).astype(int)
        targets, ids = view.targets[tsel], view.target_ids[tsel]
        remembered = np.zeros(tsel.size, dtype=bool)
        if p.memory_steps > 0:
            self.targets_memory.record(view)
            free = p.n_targets_max - tsel.size
            gone = self.targets_memory.lost(view, p.memory_steps, sc.dt, sc.work_radius)
            # Targets last seen while a teammate observed them are left to that teammate.
            lost_ids, lost = gone.ids[~gone.shared], gone.states[~gone.shared]
            if free > 0 and lost_ids.size:
                if view.n_teammates:
                    d_m = np.linalg.norm(lost[None, :, 0:2] - view.teammates[:, None, 0:2], axis=2)
                    ok = ~(d_m <= sc.observation_range).any(axis=0)
                    lost_ids, lost = lost_ids[ok], lost[ok]
                order = np.argsort(np.linalg.norm(lost[:, 0:2] - view.state[0:2], axis=1),
                                   kind="stable")[:free]
                targets = np.vstack([targets, lost[order]])
                ids = np.concatenate([ids, lost_ids[order]])
                remembered = np.concatenate([remembered, np.ones(order.size, dtype=bool)])
        return Subsystem(robots, targets, ids, remembered, robot_ids)

    def _no_target(self, view: LocalView) -> RobotCommand:
        sc, p = self.scenario, self.params
        counts = view.teammate_observed_counts
        if view.n_teammates and counts.max(initial=0) >= p.follow_min_targets:
            k = int(np.argmax(counts))  # ties: the closest (teammates are sorted by distance)
            mate = view.teammates[k]
            # Close the gap within a few seconds while matching the teammate's velocity.
            v_des = mate[2:4] + (mate[0:2] - view.state[0:2]) / (5.0 * sc.dt)
            speed = np.linalg.norm(v_des)
            if speed > sc.robot_max_speed:
                v_des *= sc.robot_max_speed / speed
            return RobotCommand(accel=velocity_tracking(view.state, v_des, sc.dt, sc.robot_max_accel),
                                role="follow")
        u = self.search.accel(view, self.rng, sc.dt, sc.robot_max_speed, sc.robot_max_accel,
                              sc.work_radius)
        return RobotCommand(accel=u, role="random")

    def act(self, view: LocalView, inbox: Sequence[Message]) -> Decision:
        return Decision(self.command(view))

    def command(self, view: LocalView) -> RobotCommand:
        """The robot's command from its view (it sends and reads no messages)."""
        sub = self.subsystem(view)
        if sub.n_targets == 0:
            return self._no_target(view)
        team = sub.robot_ids if sub.robot_ids is not None else np.array([view.robot])
        outcome = self._plan(sub.robots, sub.targets, view.robot, view.step, team)
        return self._command_from(view.robot, view.step, view.state, outcome, row=0,
                                  team_ids=team)


class DecentralizedMPC(DecentralizedController):
    """A team of :class:`MPCRobot` sharing one planner (:func:`make_planner`)."""

    Params = MPCParams
    Robot: ClassVar[type[RobotController]] = MPCRobot

    def reset(self, scenario: Scenario, rngs: Sequence[np.random.Generator]) -> None:
        self.close()
        self.planner = self.make_planner(scenario)
        super().reset(scenario, rngs)

    def make_planner(self, scenario: Scenario) -> Planner:
        """The team's planner for a run (:func:`make_planner`)."""
        return make_planner(self.params, scenario)

    def make_robot(self, robot: int) -> RobotController:
        return self.Robot(self.params, self.scenario, robot, self.rngs[robot],  # type: ignore[call-arg]
                          self.planner)

    def close(self) -> None:
        super().close()
        planner = getattr(self, "planner", None)
        if planner is not None:
            planner.close()


@register_controller
class SeedMPC(DecentralizedMPC):
    name = "mpc-seed"
    description = "the seed's MPC exactly as written (eqs. 2-18, box speeds, 3/3/N=5)"
    Params = MPCParams


@register_controller
class ImprovedMPC(DecentralizedMPC):
    name = "mpc"
    description = ("the seed's MPC with measured improvements (speed polygon, observation "
                   "margin, 20-step memory of lost targets, terminal centring cost, "
                   "5 targets per local model, tuned solver settings)")
    Params = ImprovedMPCParams


@register_controller
class CentralMPC(_MPCBase, Controller):
    """One MILP over all robots and targets with global knowledge (seed section 3).

    Takes :class:`CentralMPCParams`: the horizon, the model and the solve; the
    decentralized MPCs' local-model limits, ignore rule, memory and search do not apply
    and are not accepted.
    """

    name = "mpc-central"
    description = "MPC as one MILP over all robots and targets, with global knowledge"
    centralized = True
    Params = CentralMPCParams

    def reset(self, scenario: Scenario, rngs: Sequence[np.random.Generator]) -> None:
        super().reset(scenario, rngs)
        self.close()
        self._setup(make_planner(self.params, scenario))

    def close(self) -> None:
        planner = getattr(self, "planner", None)
        if planner is not None:
            planner.close()

    def compute(self, obs: Observation) -> Command:
        world = obs.world
        if world is None:
            raise ValueError("mpc-central needs the global state")
        n_r = world.robots.shape[0]
        # A broken-down robot is out of the plan (the simulator brakes it whatever it is
        # told); the plan is over the robots still in the team.
        team = np.arange(n_r) if world.active is None else np.flatnonzero(world.active)
        if team.size == 0:
            return Command.from_robots([
                RobotCommand(_brake(world.robots[i], self.scenario.dt,
                                    self.scenario.robot_max_accel), role="down")
                for i in range(n_r)])
        lead = int(team[0])
        outcome = self._plan(world.robots[team], world.targets, lead, obs.step, team)
        row_of = {int(i): row for row, i in enumerate(team)}
        cmds = []
        for i in range(n_r):
            if i not in row_of:
                cmds.append(RobotCommand(_brake(world.robots[i], self.scenario.dt,
                                                self.scenario.robot_max_accel), role="down"))
                continue
            # The team plan is kept once, with the lead robot, for the next warm start.
            c = self._command_from(i, obs.step, world.robots[i], outcome, row=row_of[i],
                                   team_ids=team if i == lead else None)
            # One solve serves the whole team: its time is recorded once, on the lead.
            cmds.append(c if i == lead else RobotCommand(c.accel, c.role, float("nan"),
                                                         c.status, c.deadline_missed))
        return Command.from_robots(cmds)
