"""A clairvoyant team: feasible robot paths planned with every target's whole future known.

What it is for
--------------
The static bound (:mod:`.bound`) ignores the robots' speed, acceleration and knowledge.
A controller's distance to it mixes three things: what cannot be reached physically,
what cannot be known online (where the targets will go), and what the controller does
not do well.  This module computes a team whose paths are *feasible* for the simulator
(every acceleration within the component bound, every velocity within the speed limit,
every state inside the work-area invariant of :mod:`cmommt.sim.bounds`) and chosen with
the true future of every target.  Its A-metric is therefore a **lower bound** on what
perfect foresight and perfect coordination could reach, and it says how much of the
static gap a team with speed limits can close at all when it knows everything.  It is not
an upper bound on controllers (a better clairvoyant plan may exist); the static bound is.

The lattice and one robot's plan
--------------------------------
A robot's paths are those of the motion lattice of :mod:`cmommt.lattice` (accelerations
with components ``-a, 0, a``, every state inside the simulator's work-area invariant), so
the simulator applies them unchanged: replaying the plan through
:func:`cmommt.sim.simulator.simulate` (:func:`replay`) reproduces it.  One robot's best
path for given weights is :func:`cmommt.lattice.plan_robot` (exact dynamic programming
on the lattice; :class:`Lattice`, :class:`RobotPlan` and :func:`plan_robot` are
re-exported here).

The team: coordinate ascent
---------------------------
Robots are planned one at a time, each for the (target, step) pairs that no other robot's
current path observes (weight 1, else 0): first in index order (greedy), then again in
rounds, a robot only when another one's path has changed since its own last plan.  Each re-plan keeps the others fixed, so the team's
count never falls; the result is a local optimum of the team problem, not a global one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cmommt.analysis.bound import scenario_target_trajectory
from cmommt.config import Scenario
from cmommt.errors import UsageError
from cmommt.lattice import MAX_CHOICE_BYTES, MAX_STATES, Lattice, RobotPlan, plan_robot
from cmommt.lattice import coverage as _coverage
from cmommt.sim.interface import Command, Observation
from cmommt.sim.result import RunResult
from cmommt.sim.simulator import simulate
from cmommt.sim.world import initial_state, seed_streams

__all__ = ["MAX_CHOICE_BYTES", "MAX_STATES", "ClairvoyantResult", "Lattice", "PlanReplay",
           "RobotPlan", "clairvoyant_team", "plan_robot", "replay", "scenario_clairvoyant"]


@dataclass(frozen=True, eq=False)
class ClairvoyantResult:
    """A clairvoyant team plan and what it observes.

    ``covered[t]`` counts the targets within R1 of some robot at step t (t = 0..T);
    ``a_metric`` averages ``covered[1:] / n_T`` as the simulator does.  ``history`` is the
    team's A-metric after the greedy pass and after each further round.
    """

    positions: np.ndarray       # (T+1, n_R, 2)
    accelerations: np.ndarray   # (T, n_R, 2)
    covered: np.ndarray         # (T+1,)
    n_targets: int
    history: tuple[float, ...]

    @property
    def a_metric(self) -> float:
        # one division of the whole count, as numpy's mean of the simulator's record
        return float(self.covered[1:].sum() / (self.n_targets * (self.covered.size - 1)))



def clairvoyant_team(targets_xy: np.ndarray, starts: np.ndarray, *, observation_range: float,
                     work_radius: float, dt: float, v_max: float, a_max: float,
                     rounds: int = 3) -> ClairvoyantResult:
    """A team plan by coordinate ascent over single-robot plans (module docstring).

    Parameters
    ----------
    targets_xy : (T+1, n_T, 2) or (T+1, n_T, 4) array
        Target states at steps 0..T (velocities ignored).
    starts : (n_R, 2) array
        Robot positions at step 0 (at rest).
    rounds : int
        Passes after the greedy one (>= 0); stops early when no path changed.
    """
    if isinstance(rounds, bool) or not isinstance(rounds, int) or rounds < 0:
        raise UsageError(f"rounds: must be an integer >= 0, got {rounds!r}")
    xy = np.asarray(targets_xy, dtype=float)[..., :2]
    starts = np.asarray(starts, dtype=float).reshape(-1, 2)
    n_r, n_t = starts.shape[0], xy.shape[1]
    kw: dict[str, Any] = dict(observation_range=observation_range, work_radius=work_radius,
                              dt=dt, v_max=v_max, a_max=a_max)
    cov = np.zeros((n_r, xy.shape[0], n_t), dtype=np.int64)
    plans: list[RobotPlan | None] = [None] * n_r
    history: list[float] = []

    def team_count() -> int:
        return int((cov[:, 1:].sum(axis=0) > 0).sum())

    stale = [True] * n_r   # re-planning robot i can only gain if another one changed
    for _ in range(rounds + 1):
        if not any(stale):
            break
        for i in range(n_r):
            if not stale[i]:
                continue
            stale[i] = False
            others = cov.sum(axis=0) - cov[i]
            free = (others == 0).astype(np.int64)
            plan = plan_robot(xy, free, starts[i], **kw)
            if plans[i] is None or plan.value > int((cov[i] * free)[1:].sum()):
                plans[i] = plan
                cov[i] = _coverage(plan.positions, xy, observation_range)
                stale = [s or k != i for k, s in enumerate(stale)]
        history.append(team_count() / (n_t * (xy.shape[0] - 1)))
    done = [p for p in plans if p is not None]
    positions = np.stack([p.positions for p in done], axis=1)
    covered = (cov.sum(axis=0) > 0).sum(axis=1)
    return ClairvoyantResult(positions=positions,
                             accelerations=np.stack([p.accelerations for p in done], axis=1),
                             covered=covered, n_targets=n_t, history=tuple(history))


def scenario_clairvoyant(scenario: Scenario, rounds: int = 3) -> ClairvoyantResult:
    """The clairvoyant team of ``scenario``: its robots' starts and its targets' future."""
    rng_place, _, _ = seed_streams(scenario.seed, scenario.n_robots)
    robots, _ = initial_state(scenario, rng_place)
    return clairvoyant_team(scenario_target_trajectory(scenario), robots[:, :2],
                            observation_range=scenario.observation_range,
                            work_radius=scenario.work_radius, dt=scenario.dt,
                            v_max=scenario.robot_max_speed, a_max=scenario.robot_max_accel,
                            rounds=rounds)


class PlanReplay:
    """A controller that applies a precomputed ``(T, n_R, 2)`` acceleration plan.

    It implements :class:`cmommt.sim.interface.ControllerProtocol`, so
    ``simulate(scenario, PlanReplay(plan))`` checks a plan against the simulator.
    """

    name = "plan-replay"
    centralized = False

    def __init__(self, accelerations: np.ndarray) -> None:
        self._plan = np.asarray(accelerations, dtype=float)

    def reset(self, scenario: Scenario, rngs: Sequence[np.random.Generator]) -> None:
        if self._plan.shape != (scenario.steps, scenario.n_robots, 2):
            raise UsageError(f"accelerations: the plan has shape {self._plan.shape}, the "
                             f"scenario needs ({scenario.steps}, {scenario.n_robots}, 2)")

    def compute(self, obs: Observation) -> Command:
        return Command(accelerations=self._plan[obs.step].copy())

    def params_dict(self) -> dict[str, Any]:
        return {}

    def close(self) -> None:
        return None


def replay(scenario: Scenario, result: ClairvoyantResult) -> RunResult:
    """``simulate(scenario, PlanReplay(result.accelerations))``: the plan in the simulator."""
    return simulate(scenario, PlanReplay(result.accelerations))
