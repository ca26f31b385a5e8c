"""The world of one run: its random streams, its initial state and one step of it.

:func:`simulate <cmommt.sim.simulator.simulate>` and the PettingZoo environment
(:class:`cmommt.rl.env.CmommtParallelEnv`) both advance the world only through
:func:`step_world`, so the two produce the same trajectories bit for bit; the batched
core (:mod:`cmommt.sim.batch`) moves many scenarios' rows at once through
:func:`advance`, the motion part of that step.

Random numbers come from one :class:`numpy.random.SeedSequence` tree rooted at
``scenario.seed`` (:func:`seed_streams`)::

    root ─┬─ placement  (initial robot and target positions, target headings/speeds)
          ├─ targets    (heading changes during the run)
          └─ robots ─┬─ robot 0  (that robot's own random behaviour, e.g. random search)
                     ├─ robot 1
                     └─ ...

so a controller's use of randomness never shifts the targets' motion, and results do not
depend on the process or machine that runs them.  The settings beyond the seed's world
draw from two more children, each only when a setting needs it: the sensor's detections
and noise (:func:`sensing_stream`, drawn first at every step, when the views are built)
and the channel's link losses (:func:`sharing_of`, counter-based per link and step).
A breakdown draws nothing: :func:`active_robots` says who is in the team at a step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cmommt.config import Scenario
from cmommt.sim import dynamics, targets as target_model
from cmommt.sim.bounds import admissible_accelerations
from cmommt.sim.network import channel_of
from cmommt.sim.sensing import draws_needed
from cmommt.sim.views import Geometry, Sharing, instant, observed_any, view_reach


#: Spawn keys of the streams that only the settings beyond the seed's world draw from
#: (:func:`extra_stream`); the first three children of a run's seed are
#: :func:`seed_streams`', so runs in the seed's world draw exactly what they always drew.
SENSING_STREAM, CHANNEL_STREAM = 3, 4


def extra_stream(seed: int, key: int) -> np.random.Generator:
    """The generator of child ``key`` (>= 3) of a run's seed, independent of
    :func:`seed_streams`' (``SENSING_STREAM``: detections and noise; ``CHANNEL_STREAM``:
    losses)."""
    if key < 3:
        raise ValueError(f"key: the streams 0..2 are seed_streams', got {key}")
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(key,)))


def sharing_of(scenario: Scenario) -> Sharing | None:
    """The run's reports in transit (:class:`~cmommt.sim.views.Sharing`, drawing losses
    from ``CHANNEL_STREAM``), or ``None`` for the seed's instant channel."""
    channel = channel_of(scenario)
    if instant(channel):
        return None
    return Sharing(scenario, channel, extra_stream(scenario.seed, CHANNEL_STREAM))


def sensing_stream(scenario: Scenario) -> np.random.Generator | None:
    """The run's sensing stream when its sensor draws random numbers, else ``None``."""
    if draws_needed(scenario.sensing, scenario.knowledge):
        return extra_stream(scenario.seed, SENSING_STREAM)
    return None


def active_robots(scenario: Scenario, step: int) -> np.ndarray | None:
    """``(nR,)`` bool: the robots still in the team at ``step`` (a breakdown at step
    ``s`` takes its robot out at every step ``>= s``); ``None`` when all are."""
    broken = [r for r, s in scenario.faults_of("breakdown").items() if step >= s]
    if not broken:
        return None
    out = np.ones(scenario.n_robots, dtype=bool)
    out[broken] = False
    return out


def seed_streams(seed: int, n_robots: int) -> tuple[np.random.Generator, np.random.Generator,
                                                     list[np.random.Generator]]:
    """``(placement, targets, [robot_0, ...])`` generators of a run (see module docstring)."""
    placement, tgt, robots = np.random.SeedSequence(seed).spawn(3)
    return (np.random.default_rng(placement), np.random.default_rng(tgt),
            [np.random.default_rng(s) for s in robots.spawn(n_robots)])


def initial_state(scenario: Scenario, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Robots at rest and targets, uniform in the centred start square (seed section 4.2)."""
    half = 0.5 * scenario.start_square
    robots = np.zeros((scenario.n_robots, 4))
    robots[:, 0:2] = rng.uniform(-half, half, size=(scenario.n_robots, 2))
    tg = target_model.initial_targets(rng, scenario.n_targets, scenario.start_square,
                                      scenario.target_max_speed)
    return robots, tg


def observed_targets(geometry: Geometry, observation_range: float,
                     active: np.ndarray | None = None) -> np.ndarray:
    """``(nT,)`` bool: target j is within R1 of some robot in the team (what the A-metric
    counts; ``active``: see :func:`active_robots`)."""
    return observed_any(geometry, observation_range, active)


def a_metric(observed: np.ndarray) -> float:
    """A-metric (Parker 2002): mean over steps 1..T and targets of 'observed'.

    ``observed`` is the ``(T+1, nT)`` record including step 0, which is excluded.
    """
    return float(np.mean(observed[1:]))


@dataclass(frozen=True, eq=False)
class Snapshot:
    """The world at one step, with what is derived from it once for everyone."""

    robots: np.ndarray    # (nR, 4) x, y, vx, vy
    targets: np.ndarray   # (nT, 4) x, y, vx, vy
    geometry: Geometry    # who is near whom in this state
    observed: np.ndarray  # (nT,) bool, see observed_targets
    step: int = 0
    active: np.ndarray | None = None  # (nR,) bool robots in the team; None: all

    @classmethod
    def of(cls, scenario: Scenario, robots: np.ndarray, targets: np.ndarray,
           step: int = 0) -> Snapshot:
        geo = Geometry.of(robots, targets, reach=view_reach(scenario))
        active = active_robots(scenario, step)
        return cls(robots, targets, geo,
                   observed_targets(geo, scenario.observation_range, active), step, active)


@dataclass(frozen=True, eq=False)
class StepResult:
    """What one call of :func:`step_world` produced."""

    accelerations: np.ndarray  # (nR, 2) applied, after the limits
    world: Snapshot            # the world after the step


def advance(robots: np.ndarray, targets: np.ndarray, commanded: np.ndarray,
            turn_draws: np.ndarray, *, dt: float, max_speed: float, max_accel: float,
            robot_radius: float | np.ndarray, target_radius: float | np.ndarray,
            turn_probability: float | np.ndarray, max_turn_rad: float | np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The motion of one step on rows of robots and targets: ``(applied, robots, targets)``.

    In this order: the limits (:func:`~cmommt.sim.bounds.admissible_accelerations`),
    the robots' motion by eq. (2) (:func:`~cmommt.sim.dynamics.step`), the targets' turn
    (:func:`~cmommt.sim.targets.turn_with` on this step's ``(2, nT)`` uniforms) and
    their reflected motion.  Every operation is row by row, so the rows may be the
    robots and targets of many scenarios at once (:mod:`cmommt.sim.batch`), with the
    work radius, turn probability and turn angle given per row.
    """
    u = admissible_accelerations(robots, commanded, dt, max_speed, max_accel, robot_radius)
    moved = dynamics.step(robots, u, dt)
    tgts = target_model.turn_with(targets, turn_draws, turn_probability, max_turn_rad)
    return u, moved, target_model.move_reflecting(tgts, dt, target_radius)


def step_world(scenario: Scenario, world: Snapshot, commanded: np.ndarray,
               rng_targets: np.random.Generator) -> StepResult:
    """Advance the world by one step under the robots' commanded accelerations.

    A robot out of the team (broken down, :func:`active_robots`) is not steered by its
    command: it brakes, ``-v / dt`` under the same limits (at most ``a_max`` per
    component), so it comes to rest in ``ceil(max(|v_x|, |v_y|) / (a_max dt))`` steps and the
    record still obeys eq. (2) and the acceleration bound.

    The motion is :func:`advance` (limits, eq. (2), target turn drawing from
    ``rng_targets``, target motion), then what is observed in the new state.

    Parameters
    ----------
    scenario : Scenario
        Limits, step ``dt`` and target model.
    world : Snapshot
        The state before the step.
    commanded : (nR, 2) array
        Requested accelerations [units/s^2].
    rng_targets : numpy.random.Generator
        The run's target stream (:func:`seed_streams`).
    """
    sc = scenario
    if world.active is not None:
        commanded = np.where(world.active[:, None], commanded, -world.robots[:, 2:4] / sc.dt)
    draws = target_model.turn_draws(rng_targets, world.targets.shape[0])[0]
    u, robots, tgts = advance(world.robots, world.targets, commanded, draws, dt=sc.dt,
                              max_speed=sc.robot_max_speed, max_accel=sc.robot_max_accel,
                              robot_radius=sc.work_radius, target_radius=sc.work_radius,
                              turn_probability=sc.turn_probability,
                              max_turn_rad=np.deg2rad(sc.max_turn_angle_deg))
    return StepResult(u, Snapshot.of(sc, robots, tgts, world.step + 1))
