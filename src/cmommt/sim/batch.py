"""Many scenarios of one shape stepped at once: the batched simulator core.

A :class:`ScenarioBatch` is ``B`` scenarios with the same team (``n_robots``,
``n_targets``), run length, step, robot limits and knowledge rule; their seeds, work
radii, ranges (R1, R2, R3), start squares and target models may differ.  A
:class:`BatchRun` holds their worlds as arrays over scenarios x robots (x targets) and
advances all of them by one step per call through the world step's own motion,
:func:`~cmommt.sim.world.advance`, on the rows of every scenario at once:

* the initial state and the random streams are each scenario's own
  (:func:`~cmommt.sim.world.seed_streams`, :func:`~cmommt.sim.world.initial_state`);
* the limits, eq. (2), the targets' turn and their reflected motion are
  :func:`~cmommt.sim.world.advance`'s, with each row's own work radius and target
  model; the turn's draws are read from each scenario's target stream a chunk of steps
  at a time (:func:`~cmommt.sim.targets.turn_draws`: the same numbers ``simulate``
  draws one step at a time);
* what every robot knows is the knowledge rule of :mod:`cmommt.sim.views` on the dense
  distance matrices (the seed's channel, single hop within R3), in the views' order
  (nearest first, ties by index), as arrays (:class:`BatchViews`);
* ``observed`` and the A-metric are :func:`~cmommt.sim.world.a_metric`'s.

Every operation works row by row, so scenario ``b`` of a batch produces what
``simulate(scenarios[b], controller)`` produces, bit for bit, whatever else is in the
batch (``tests/sim/test_batch.py`` holds both to each other).  A policy enters as a
function from the step's :class:`BatchViews` to the requested accelerations
``(B, n_R, 2)`` (:func:`simulate_batch`); the ``learned`` controller provides one
(:func:`cmommt.controllers.learned.batch_policy`).

Scenarios with settings the dense rule does not model (a scene above
:data:`~cmommt.sim.views.INDEX_MIN_PAIRS` robot-target pairs is fine: the dense
matrices give the same pairs and distances as the grid) are refused with one line.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from cmommt.config import Scenario
from cmommt.errors import UsageError
from cmommt.sim import targets as target_model
from cmommt.sim.network import RangeChannel, channel_of
from cmommt.sim.views import LocalView
from cmommt.sim.world import a_metric, advance, initial_state, seed_streams

#: Fields every scenario of a batch must share (they shape the arrays or enter the
#: vectorised limits and policy as scalars).
SHARED_FIELDS = ("n_robots", "n_targets", "steps", "dt", "robot_max_speed",
                 "robot_max_accel", "knowledge")
#: Fields that may differ between the scenarios of a batch (one value per scenario).
PER_SCENARIO_FIELDS = ("seed", "work_radius", "observation_range", "sensing_range",
                       "communication_range", "start_square", "target_max_speed",
                       "turn_probability", "max_turn_angle_deg")

#: Steps of target draws read from each scenario's stream at once (a Python call per
#: scenario per chunk instead of per step).
DRAW_CHUNK = 50


@dataclass(frozen=True, eq=False)
class ScenarioBatch:
    """``B`` scenarios of one shape (see the module docstring for what may differ).

    Attributes
    ----------
    scenarios : tuple of Scenario
        The scenarios, in batch order.
    """

    scenarios: tuple[Scenario, ...]
    _per: dict[str, np.ndarray] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        scs = tuple(self.scenarios)
        object.__setattr__(self, "scenarios", scs)
        if not scs:
            raise UsageError("scenarios: a batch needs at least one scenario")
        for b, sc in enumerate(scs):
            if not isinstance(sc, Scenario):
                raise UsageError(f"scenarios[{b}]: must be a cmommt Scenario, got "
                                 f"{type(sc).__name__}")
        first = scs[0]
        modelled = set(SHARED_FIELDS) | set(PER_SCENARIO_FIELDS)
        default = Scenario()
        for b, sc in enumerate(scs):
            for name in SHARED_FIELDS:
                if getattr(sc, name) != getattr(first, name):
                    raise UsageError(f"scenarios[{b}].{name}: must be the same in every "
                                     f"scenario of a batch ({getattr(first, name)!r} in "
                                     f"scenarios[0]), got {getattr(sc, name)!r}")
            # A setting the batched core does not know of must be the seed's world.
            for name in Scenario.field_names():
                if name not in modelled and getattr(sc, name) != getattr(default, name):
                    raise UsageError(f"scenarios[{b}].{name}: the batched simulator models "
                                     f"only its default ({getattr(default, name)!r}), got "
                                     f"{getattr(sc, name)!r}; run it with simulate")
            ch = channel_of(sc)
            if type(ch) is not RangeChannel or ch.range != sc.communication_range:
                raise UsageError(f"scenarios[{b}]: the batched simulator models the seed's "
                                 f"channel (single hop within R3) only, got {ch!r}")
        per = {name: np.array([float(getattr(sc, name)) for sc in scs])
               for name in PER_SCENARIO_FIELDS if name != "seed"}
        object.__setattr__(self, "_per", per)

    def __len__(self) -> int:
        return len(self.scenarios)

    @property
    def first(self) -> Scenario:
        """Scenario 0: its shared fields are every scenario's."""
        return self.scenarios[0]

    def per_scenario(self, name: str) -> np.ndarray:
        """``(B,)`` float values of a per-scenario field (not ``seed``)."""
        return self._per[name]


@dataclass(frozen=True, eq=False)
class BatchSnapshot:
    """The worlds of a batch at one step, with the geometry derived once.

    Attributes
    ----------
    robots, targets : (B, nR, 4) and (B, nT, 4) arrays
        States ``x, y, vx, vy``.
    rr, rt : (B, nR, nR) and (B, nR, nT) arrays
        Robot-robot and robot-target distances (the expression of
        :class:`~cmommt.sim.views.Geometry`, so the same floats).
    observes : (B, nR, nT) bool
        Robot ``i`` observes target ``j`` (within R1).
    observed : (B, nT) bool
        Target ``j`` is within R1 of some robot (what the A-metric counts).
    """

    robots: np.ndarray
    targets: np.ndarray
    rr: np.ndarray
    rt: np.ndarray
    observes: np.ndarray
    observed: np.ndarray

    @classmethod
    def of(cls, batch: ScenarioBatch, robots: np.ndarray, targets: np.ndarray) -> BatchSnapshot:
        pr = robots[:, :, None, 0:2] - robots[:, None, :, 0:2]
        rr = np.sqrt(np.einsum("bijk,bijk->bij", pr, pr))
        pt = robots[:, :, None, 0:2] - targets[:, None, :, 0:2]
        rt = np.sqrt(np.einsum("bijk,bijk->bij", pt, pt))
        observes = rt <= batch.per_scenario("observation_range")[:, None, None]
        return cls(robots, targets, rr, rt, observes, observes.any(axis=1))


@dataclass(frozen=True, eq=False)
class BatchViews:
    """Every robot's local view of every scenario at one step, as arrays.

    Row ``[b, i]`` holds what :func:`~cmommt.sim.views.build_views` puts in robot ``i``'s
    :class:`~cmommt.sim.views.LocalView` in scenario ``b`` (:meth:`view` builds that
    object): the known targets and the teammates within R3, nearest first (ties by
    index), left-aligned; the entries beyond ``n_targets[b, i]`` (``n_teammates``) are
    fill.

    Attributes
    ----------
    batch : ScenarioBatch
    step : int
    robots, targets : (B, nR, 4), (B, nT, 4) arrays
    target_ids : (B, nR, nT) int
        Known targets first, by distance.
    n_targets : (B, nR) int
        How many targets each robot knows.
    observed_by_self, observed_by_teammate : (B, nR, nT) bool
        In the order of ``target_ids``.
    teammate_ids : (B, nR, nR) int
        Teammates within R3 first, by distance.
    n_teammates : (B, nR) int
    teammate_observed_counts : (B, nR, nR) int
        In the order of ``teammate_ids``.
    observed_counts : (B, nR) int
        How many targets each robot observes itself.
    """

    batch: ScenarioBatch
    step: int
    robots: np.ndarray
    targets: np.ndarray
    target_ids: np.ndarray
    n_targets: np.ndarray
    observed_by_self: np.ndarray
    observed_by_teammate: np.ndarray
    teammate_ids: np.ndarray
    n_teammates: np.ndarray
    teammate_observed_counts: np.ndarray
    observed_counts: np.ndarray

    @classmethod
    def of(cls, batch: ScenarioBatch, world: BatchSnapshot, step: int) -> BatchViews:
        """The views of a snapshot under the batch's knowledge rule (module docstring)."""
        n_r = world.robots.shape[1]
        r2 = batch.per_scenario("sensing_range")[:, None, None]
        r3 = batch.per_scenario("communication_range")[:, None, None]
        comm = (world.rr <= r3) & ~np.eye(n_r, dtype=bool)
        observes = world.observes
        comm_i = comm.astype(np.int32)
        by_teammate = np.matmul(comm_i, observes.astype(np.int32)) > 0
        rule = batch.first.knowledge
        if rule == "sensing":
            senses = world.rt <= r2
            known = senses | (np.matmul(comm_i, senses.astype(np.int32)) > 0)
        elif rule == "global":
            known = np.ones_like(observes)
        else:  # "seed-4.2"
            known = observes | ((world.rt <= r2) & by_teammate)
        # A stable sort by distance keeps equal distances in index order: the views'
        # order (robot, distance, index); unknown entries sort last.
        tid = np.argsort(np.where(known, world.rt, np.inf), axis=-1, kind="stable")
        mid = np.argsort(np.where(comm, world.rr, np.inf), axis=-1, kind="stable")
        counts = observes.sum(axis=-1)
        b_idx = np.arange(len(batch))[:, None, None]
        return cls(batch, step, world.robots, world.targets, tid, known.sum(axis=-1),
                   np.take_along_axis(observes, tid, axis=-1),
                   np.take_along_axis(by_teammate, tid, axis=-1),
                   mid, comm.sum(axis=-1), counts[b_idx, mid], counts)

    def view(self, b: int, i: int) -> LocalView:
        """Robot ``i``'s :class:`~cmommt.sim.views.LocalView` in scenario ``b``."""
        m, k = int(self.n_targets[b, i]), int(self.n_teammates[b, i])
        tid, mid = self.target_ids[b, i, :m], self.teammate_ids[b, i, :k]
        return LocalView(robot=i, state=self.robots[b, i].copy(), teammate_ids=mid,
                         teammates=self.robots[b, mid],
                         teammate_observed_counts=self.teammate_observed_counts[b, i, :k],
                         target_ids=tid, targets=self.targets[b, tid],
                         observed_by_self=self.observed_by_self[b, i, :m],
                         observed_by_teammate=self.observed_by_teammate[b, i, :m],
                         step=self.step)


class BatchRun:
    """The worlds of a :class:`ScenarioBatch` from their initial state, one step per call.

    Parameters
    ----------
    batch : ScenarioBatch
        The scenarios; each starts from its own seed's initial state.
    """

    def __init__(self, batch: ScenarioBatch) -> None:
        self.batch = batch
        sc = batch.first
        robots = np.empty((len(batch), sc.n_robots, 4))
        tgts = np.empty((len(batch), sc.n_targets, 4))
        self._rng_targets: list[np.random.Generator] = []
        #: Each scenario's robots' own random streams (as ``simulate`` hands a controller).
        self.robot_rngs: list[list[np.random.Generator]] = []
        for b, s in enumerate(batch.scenarios):
            rng_place, rng_t, rng_r = seed_streams(s.seed, s.n_robots)
            robots[b], tgts[b] = initial_state(s, rng_place)
            self._rng_targets.append(rng_t)
            self.robot_rngs.append(rng_r)
        self.step_count = 0
        self.world = BatchSnapshot.of(batch, robots, tgts)
        self._views: BatchViews | None = None
        n_rows = len(batch) * sc.n_targets
        self._turn_p = np.repeat(batch.per_scenario("turn_probability"), sc.n_targets)
        self._turn_a = np.deg2rad(np.repeat(batch.per_scenario("max_turn_angle_deg"),
                                            sc.n_targets))
        self._radius_r = np.repeat(batch.per_scenario("work_radius"), sc.n_robots)
        self._radius_t = np.repeat(batch.per_scenario("work_radius"), sc.n_targets)
        self._draws = np.empty((0, 2, n_rows))
        self._draw_at = 0

    @property
    def done(self) -> bool:
        """All ``steps`` steps are taken."""
        return self.step_count >= self.batch.first.steps

    def views(self) -> BatchViews:
        """Every robot's view of the current step (computed once per step)."""
        if self._views is None:
            self._views = BatchViews.of(self.batch, self.world, self.step_count)
        return self._views

    def _turn_draws(self) -> np.ndarray:
        """``(2, B nT)``: this step's target draws, read a chunk of steps at a time."""
        k = self.step_count - self._draw_at
        if k >= self._draws.shape[0]:
            sc = self.batch.first
            n = min(DRAW_CHUNK, sc.steps - self.step_count)
            per = [target_model.turn_draws(rng, sc.n_targets, n) for rng in self._rng_targets]
            # (B, n, 2, nT) -> (n, 2, B nT): scenario b's targets are rows b nT .. b nT + nT.
            self._draws = np.stack(per, axis=2).reshape(n, 2, -1)
            self._draw_at, k = self.step_count, 0
        return self._draws[k]

    def step(self, commanded: np.ndarray) -> np.ndarray:
        """Advance every scenario by one step; returns the applied ``(B, nR, 2)``.

        Parameters
        ----------
        commanded : (B, nR, 2) array
            Requested accelerations [units/s^2].
        """
        if self.done:
            raise UsageError(f"step: the batch's {self.batch.first.steps} steps are taken")
        sc, w = self.batch.first, self.world
        shape = w.robots.shape
        u_cmd = np.asarray(commanded, dtype=float)
        if u_cmd.shape != shape[:2] + (2,):
            raise UsageError(f"commanded: expected shape {shape[:2] + (2,)}, got {u_cmd.shape}")
        u, robots, tgts = advance(w.robots.reshape(-1, 4), w.targets.reshape(-1, 4),
                                  u_cmd.reshape(-1, 2), self._turn_draws(), dt=sc.dt,
                                  max_speed=sc.robot_max_speed, max_accel=sc.robot_max_accel,
                                  robot_radius=self._radius_r, target_radius=self._radius_t,
                                  turn_probability=self._turn_p, max_turn_rad=self._turn_a)
        self.world = BatchSnapshot.of(self.batch, robots.reshape(shape),
                                      tgts.reshape(w.targets.shape))
        self.step_count += 1
        self._views = None
        return u.reshape(shape[:2] + (2,))


BatchPolicy = Callable[[BatchViews], np.ndarray]


@dataclass(frozen=True, eq=False)
class BatchResult:
    """The record of a batch of runs; row ``b`` is what ``simulate`` records for
    scenario ``b`` (the trajectories only when asked for).

    Attributes
    ----------
    observed : (B, T+1, nT) bool
    a_metric : (B,) float
        Each run's A-metric (:func:`~cmommt.sim.world.a_metric` of its row).
    robots, targets : (B, T+1, nR, 4), (B, T+1, nT, 4) arrays or None
    accelerations, commanded_accelerations : (B, T, nR, 2) arrays or None
        Applied (after the limits) and requested.
    """

    observed: np.ndarray
    a_metric: np.ndarray
    robots: np.ndarray | None = None
    targets: np.ndarray | None = None
    accelerations: np.ndarray | None = None
    commanded_accelerations: np.ndarray | None = None


def simulate_batch(scenarios: ScenarioBatch | Sequence[Scenario], policy: BatchPolicy,
                   record: bool = True) -> BatchResult:
    """Run a batch of scenarios to their end under one batched policy.

    Parameters
    ----------
    scenarios : ScenarioBatch or sequence of Scenario
        Scenarios of one shape (:class:`ScenarioBatch`).
    policy : callable
        ``policy(views) -> (B, nR, 2)`` requested accelerations from the step's
        :class:`BatchViews`.
    record : bool
        Keep the trajectories and accelerations (``False``: only ``observed`` and the
        A-metric, for training at large ``B``).
    """
    batch = scenarios if isinstance(scenarios, ScenarioBatch) else ScenarioBatch(tuple(scenarios))
    run = BatchRun(batch)
    sc, n_b = batch.first, len(batch)
    T, nR, nT = sc.steps, sc.n_robots, sc.n_targets
    observed = np.empty((n_b, T + 1, nT), dtype=bool)
    rec_r = np.empty((n_b, T + 1, nR, 4)) if record else None
    rec_t = np.empty((n_b, T + 1, nT, 4)) if record else None
    rec_u = np.empty((n_b, T, nR, 2)) if record else None
    rec_cmd = np.empty((n_b, T, nR, 2)) if record else None
    for t in range(T):
        w = run.world
        observed[:, t] = w.observed
        u_cmd = np.asarray(policy(run.views()), dtype=float).reshape(n_b, nR, 2)
        u = run.step(u_cmd)
        if rec_r is not None and rec_t is not None and rec_u is not None and rec_cmd is not None:
            rec_r[:, t], rec_t[:, t], rec_u[:, t], rec_cmd[:, t] = w.robots, w.targets, u, u_cmd
    observed[:, T] = run.world.observed
    if rec_r is not None and rec_t is not None:
        rec_r[:, T], rec_t[:, T] = run.world.robots, run.world.targets
    metric = np.array([a_metric(observed[b]) for b in range(n_b)])
    return BatchResult(observed, metric, rec_r, rec_t, rec_u, rec_cmd)
