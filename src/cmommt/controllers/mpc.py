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
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from cmommt.config import _check_float, _check_int
from cmommt.controllers.base import (
    Command,
    Controller,
    DecentralizedController,
    Observation,
    RobotCommand,
    register_controller,
)
from cmommt.controllers.baselines import RandomWalk, velocity_tracking
from cmommt.errors import ConfigError
from cmommt.sim.views import LocalView

VELOCITY_RULES = ("box", "polygon")
CENTER_WEIGHTINGS = ("uniform", "terminal", "linear")
#: CmommtModelParams flags that keep the optimum and only speed the solve up.
EXACT_SPEEDUPS = ("fixed_targets", "reach_bounds", "continuous_s", "drop_nonbinding_rows")


@dataclass(frozen=True)
class MPCParams:
    """Parameters of the MPC controllers (defaults: the seed's letter, as ``mpc-seed``)."""

    horizon: int = 5
    """Prediction horizon N [steps] (seed Fig. 3: 5)."""
    n_robots_max: int = 3
    """Largest number of robots in a local model, the robot itself included (seed: 3)."""
    n_targets_max: int = 3
    """Largest number of targets in a local model (seed: 3)."""
    rho: float = 0.9
    """Damping of the predicted target velocity per step, eq. (3); seed leaves it open."""
    n_s: int = 16
    """Edges of the work-area polygon, eq. (4)."""
    n_d: int = 8
    """Directions of the polygonal distance, eq. (8)."""
    q_delta: float = 1.0
    """Weight of unobserved targets in cost (18)."""
    q_z: float = 1e-4
    """Weight of distances to unobserved targets in cost (18)."""
    q_u: float = 1e-5
    """Weight of control effort in cost (18)."""
    q_center: float = 0.0
    """[1/length] Weight of the model's centring cost (``CmommtModelParams.q_center``): an
    observed target costs ``q_center`` times its distance to the robot observing it, per
    predicted step, so plans hold observed targets away from the rim of R1.  Not in the
    seed: 0 (off, the seed's model).  Keep ``q_center * R1 < q_delta``."""
    center_weighting: str = "uniform"
    """Stage weights of the centring cost: ``"uniform"`` (k = 0..N), ``"terminal"`` (k = N
    only) or ``"linear"`` (k / N)."""
    velocity_constraint: str = "box"
    """``"box"``: eq. (6) per component (seed); ``"polygon"``: inner polygon of the speed disc."""
    observation_margin: bool = False
    """Use ``R1 cos(pi / n_d)`` inside the model, so that every target the model counts as
    observed is within R1 in truth (the polygonal distance (8) underestimates by up to
    ``1/cos(pi/n_d) - 1``).  Off in the seed's letter."""
    observation_slack: float = 0.0
    """[units] Further shrinks the in-model R1 (after the ``observation_margin`` factor, if
    on), so that targets the model counts as observed are held this far inside R1 and a
    turn of the target does not at once take it out of range.  Seed: 0."""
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
    backend: str = "highs"
    """MILP backend (see ``cmommt.solvers``)."""
    time_limit: float | None = None
    """Per-call time budget [s]; ``None`` = the control period ``dt``."""
    mip_rel_gap: float = 1e-4
    """Relative MIP gap counted as optimal."""
    exact_speedups: bool = False
    """Turn on the exact formulation options of ``docs/results/bench_solve.md`` (targets as
    constants, reach-tightened distance bounds, continuous ``s``, non-binding rows dropped):
    same optimal value, 1.5-3x faster calls; ties may break differently."""

    def __post_init__(self) -> None:
        _check_int("horizon", self.horizon, 1, 100)
        _check_int("n_robots_max", self.n_robots_max, 1, 50)
        _check_int("n_targets_max", self.n_targets_max, 1, 200)
        _check_float("rho", self.rho, 0.0, 1.0)
        _check_int("n_s", self.n_s, 3, 1024)
        _check_int("n_d", self.n_d, 3, 1024)
        for name in ("q_delta", "q_z", "q_u", "q_center"):
            _check_float(name, getattr(self, name), 0.0, lo_open=False)
        if self.center_weighting not in CENTER_WEIGHTINGS:
            raise ConfigError("center_weighting", f"must be one of {', '.join(CENTER_WEIGHTINGS)}, "
                              f"got {self.center_weighting!r}")
        if self.velocity_constraint not in VELOCITY_RULES:
            raise ConfigError("velocity_constraint", f"must be one of {', '.join(VELOCITY_RULES)}, "
                              f"got {self.velocity_constraint!r}")
        _check_int("follow_min_targets", self.follow_min_targets, 1, 10_000)
        _check_float("observation_slack", self.observation_slack, 0.0, lo_open=False)
        _check_int("memory_steps", self.memory_steps, 0, 1_000_000)
        _check_float("search_speed", self.search_speed, 0.0)
        if self.time_limit is not None:
            _check_float("time_limit", self.time_limit, 0.0)
        _check_float("mip_rel_gap", self.mip_rel_gap, 0.0, lo_open=False)
        if not isinstance(self.backend, str):
            raise ConfigError("backend", f"must be a backend name, got {self.backend!r}")

    def model_params(self, scenario: Any) -> Any:
        """The :class:`~cmommt.mld.cmommt_model.CmommtModelParams` for a scenario."""
        from cmommt.mld.cmommt_model import CmommtModelParams

        r1 = scenario.observation_range
        r1_model = (r1 * np.cos(np.pi / self.n_d) if self.observation_margin else r1) \
            - self.observation_slack
        if r1_model <= 0.0:
            raise ConfigError("observation_slack", f"must leave a positive in-model range "
                              f"(R1 = {r1:g}), got {self.observation_slack:g}")
        return CmommtModelParams(
            dt=scenario.dt, rho=self.rho, observation_range=r1,
            work_radius=scenario.work_radius, n_s=self.n_s, n_d=self.n_d,
            u_max=scenario.robot_max_accel, v_max=scenario.robot_max_speed,
            velocity_constraint=self.velocity_constraint,
            q_delta=self.q_delta, q_z=self.q_z, q_u=self.q_u,
            q_center=self.q_center, center_weighting=self.center_weighting,
            observation_range_model=None if r1_model == r1 else float(r1_model),
            **dict.fromkeys(EXACT_SPEEDUPS, bool(self.exact_speedups)),
        )


@dataclass(frozen=True)
class ImprovedMPCParams(MPCParams):
    """Defaults of ``mpc``: the seed's controller with the measured improvements on."""

    velocity_constraint: str = "polygon"
    observation_margin: bool = True
    memory_steps: int = 20
    exact_speedups: bool = True
    q_center: float = 1e-4
    # Terminal-only centring: level with "uniform" on 8 paired seeds at four points and
    # 3-8x cheaper per run, with almost no time-limit hits (docs/mpc.md, "Centring cost").
    center_weighting: str = "terminal"
    # 5 closest targets per local model instead of 3: ahead of 3 at every 1/4 point of the
    # study (+0.03 to +0.06 on paired seeds), no time-limit hits (docs/mpc.md, "The study").
    n_targets_max: int = 5


#: Fields of :class:`ImprovedMPCParams` whose defaults differ from the seed's letter.
MPC_DEFAULTS = {f.name: f.default for f in dataclasses.fields(ImprovedMPCParams)
                if f.default != getattr(MPCParams, f.name, f.default)}


@dataclass
class PlanOutcome:
    """Result of one planning call for a (sub)system."""

    inputs: np.ndarray | None   # (n, N, 2) planned accelerations, None without a plan
    status: str                 # solver status value, or "error"
    solve_time: float           # [s] write state + solve
    message: str = ""


class _Planner:
    """The model bank of one controller instance plus the per-call solve.

    Models and live solver sessions are created once per subsystem size (seed section 4:
    "set up offline, one for each possible combination") and then only receive the new
    measured state at every call.
    """

    def __init__(self, params: MPCParams, scenario: Any) -> None:
        from cmommt.mld.cmommt_model import ModelCache
        from cmommt.solvers import SolverOptions, get_backend

        get_backend(params.backend)  # fail early on an unknown/missing backend
        self.budget = params.time_limit if params.time_limit is not None else scenario.dt
        self.options = SolverOptions(time_limit=self.budget, mip_rel_gap=params.mip_rel_gap,
                                     threads=1)
        self.bank = ModelCache(backend=params.backend, options=self.options)
        self.model_params = params.model_params(scenario)
        self.horizon = params.horizon

    def plan(self, robots: np.ndarray, targets: np.ndarray) -> PlanOutcome:
        t0 = time.perf_counter()
        try:
            model, session = self.bank.session(robots.shape[0], targets.shape[0], self.horizon,
                                               self.model_params)
            t0 = time.perf_counter()  # the one-time build is not part of the call
            model.write_state(session, robots, targets)
            result = session.solve(options=self.options)
        except Exception as exc:  # noqa: BLE001 - any solver fault must end in a fallback
            # A robot's controller must never stop the robot's run: whatever the backend
            # raises, this call has no plan and the fallback of the caller applies.
            return PlanOutcome(None, "error", time.perf_counter() - t0,
                               f"{type(exc).__name__}: {exc}")
        elapsed = time.perf_counter() - t0
        inputs = model.decode(result.x).inputs if result.x is not None else None
        return PlanOutcome(inputs, result.status.value, elapsed, result.message)

    @property
    def build_count(self) -> int:
        return self.bank.build_count


def _brake(state: np.ndarray, dt: float, a_max: float) -> np.ndarray:
    return velocity_tracking(state, np.zeros(2), dt, a_max)


class _FallbackMemory:
    """Each robot's last own plan, to fall back on when a solve returns no plan."""

    def __init__(self) -> None:
        self._plans: dict[int, tuple[int, np.ndarray]] = {}

    def store(self, robot: int, step: int, inputs: np.ndarray) -> None:
        self._plans[robot] = (step, inputs)

    def shifted(self, robot: int, step: int) -> np.ndarray | None:
        """The input planned for ``step`` by the last plan, if it covers ``step``."""
        entry = self._plans.get(robot)
        if entry is None:
            return None
        k = step - entry[0]
        return entry[1][k] if 0 < k < entry[1].shape[0] else None

    def clear(self) -> None:
        self._plans.clear()


@dataclass
class _Sighting:
    """One robot's last sighting of one target."""

    state: np.ndarray   # (4,) last known (x, y, vx, vy)
    step: int           # step of that sighting
    shared: bool        # a teammate observed it then (so it is the teammate's to keep)


class TargetMemory:
    """Per-robot memory of targets for ``memory_steps`` (A-CMOMMT-style predictive tracking).

    A robot starts remembering a target when it observes it itself (within R1); every later
    step in which it knows the target refreshes the sighting.  Only this robot's own views
    enter its memory, so the controller stays decentralized.
    """

    def __init__(self) -> None:
        self._mem: dict[int, dict[int, _Sighting]] = {}

    def clear(self) -> None:
        self._mem.clear()

    def record(self, view: LocalView) -> None:
        mem = self._mem.setdefault(view.robot, {})
        for tid, state, own, mate in zip(view.target_ids.tolist(), view.targets,
                                         view.observed_by_self.tolist(),
                                         view.observed_by_teammate.tolist()):
            if own or tid in mem:
                mem[tid] = _Sighting(state.copy(), view.step, bool(mate))

    def lost(self, view: LocalView, max_age: int, dt: float,
             work_radius: float) -> tuple[np.ndarray, np.ndarray]:
        """``(ids, states)`` of remembered targets not in ``view``, dead-reckoned to now.

        Forgets targets older than ``max_age`` steps and those whose prediction has left the
        work area (a reflected target is no longer where dead reckoning puts it).  Targets
        last seen while a teammate observed them are left to that teammate.
        """
        mem = self._mem.setdefault(view.robot, {})
        seen = set(view.target_ids.tolist())
        ids, states = [], []
        for tid in list(mem):
            if tid in seen:
                continue
            m = mem[tid]
            age = view.step - m.step
            pred = m.state[0:2] + m.state[2:4] * (age * dt)
            if age > max_age or np.hypot(pred[0], pred[1]) > work_radius:
                del mem[tid]
                continue
            if m.shared:
                continue
            ids.append(tid)
            states.append(np.concatenate([pred, m.state[2:4]]))
        return np.array(ids, dtype=int), np.array(states, dtype=float).reshape(-1, 4)


@dataclass(frozen=True, eq=False)
class Subsystem:
    """The local subsystem one robot plans for (seed section 2.2 plus optional memory)."""

    robots: np.ndarray          # (n_R, 4), the robot itself first
    targets: np.ndarray         # (n_T, 4)
    target_ids: np.ndarray      # (n_T,) global target indices
    remembered: np.ndarray      # (n_T,) bool: a dead-reckoned target from memory

    @property
    def n_targets(self) -> int:
        return int(self.target_ids.shape[0])


class _MPCBase:
    """Shared pieces of the MPC controllers."""

    params: MPCParams
    scenario: Any

    def _setup(self) -> None:
        self.planner = _Planner(self.params, self.scenario)
        self.memory = _FallbackMemory()

    def _command_from(self, robot: int, step: int, state: np.ndarray, outcome: PlanOutcome,
                      row: int) -> RobotCommand:
        sc = self.scenario
        missed = outcome.solve_time > self.planner.budget
        if outcome.inputs is not None:
            own = outcome.inputs[row]
            self.memory.store(robot, step, own)
            return RobotCommand(accel=own[0], role="mpc", solve_time=outcome.solve_time,
                                status=outcome.status, deadline_missed=missed)
        u = self.memory.shifted(robot, step)
        if u is None:
            u = _brake(state, sc.dt, sc.robot_max_accel)
        return RobotCommand(accel=u, role="fallback", solve_time=outcome.solve_time,
                            status=outcome.status, deadline_missed=missed)


class DecentralizedMPC(_MPCBase, DecentralizedController):
    """The decentralized MPC controller of seed sections 2.2 and 4 (see module docstring)."""

    Params = MPCParams

    def reset(self, scenario, rngs) -> None:  # type: ignore[override]
        super().reset(scenario, rngs)
        self._setup()
        self.search = RandomWalk(self.params.search_speed, scenario.turn_probability,
                                 scenario.max_turn_angle_deg)
        self.targets_memory = TargetMemory()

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
        targets, ids = view.targets[tsel], view.target_ids[tsel]
        remembered = np.zeros(tsel.size, dtype=bool)
        if p.memory_steps > 0:
            self.targets_memory.record(view)
            free = p.n_targets_max - tsel.size
            lost_ids, lost = self.targets_memory.lost(view, p.memory_steps, sc.dt,
                                                      sc.work_radius)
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
        return Subsystem(robots, targets, ids, remembered)

    def _no_target(self, view: LocalView, rng: np.random.Generator) -> RobotCommand:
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
        u = self.search.accel(view, rng, sc.dt, sc.robot_max_speed, sc.robot_max_accel,
                              sc.work_radius)
        return RobotCommand(accel=u, role="random")

    def act(self, view: LocalView, rng: np.random.Generator) -> RobotCommand:
        sub = self.subsystem(view)
        if sub.n_targets == 0:
            return self._no_target(view, rng)
        outcome = self.planner.plan(sub.robots, sub.targets)
        return self._command_from(view.robot, view.step, view.state, outcome, row=0)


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
                   "5 targets per local model)")
    Params = ImprovedMPCParams


@register_controller
class CentralMPC(_MPCBase, Controller):
    """One MILP over all robots and targets with global knowledge (seed section 3).

    Uses ``horizon`` and the model fields of :class:`MPCParams`; the subsystem limits,
    the ignore rule and the search behaviour do not apply.
    """

    name = "mpc-central"
    description = "MPC as one MILP over all robots and targets, with global knowledge"
    centralized = True
    Params = MPCParams

    def reset(self, scenario, rngs) -> None:  # type: ignore[override]
        super().reset(scenario, rngs)
        self._setup()

    def compute(self, obs: Observation) -> Command:
        world = obs.world
        if world is None:
            raise ValueError("mpc-central needs the global state")
        outcome = self.planner.plan(world.robots, world.targets)
        cmds = [self._command_from(i, obs.step, world.robots[i], outcome, row=i)
                for i in range(world.robots.shape[0])]
        # One solve serves the whole team: record its time once, on robot 0.
        cmds = [cmds[0]] + [RobotCommand(c.accel, c.role, float("nan"), c.status, c.deadline_missed)
                            for c in cmds[1:]]
        return Command.from_robots(cmds)
