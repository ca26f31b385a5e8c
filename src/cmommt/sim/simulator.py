"""The CMOMMT simulation loop.

One run is fully determined by its :class:`~cmommt.config.Scenario` (including its
``seed``) and its controller; the random streams are those of
:func:`~cmommt.sim.world.seed_streams`.

Per step ``t = 0 .. T-1``: build the local views of the current state, ask the
controller, then advance the world by :func:`~cmommt.sim.world.step_world` (limits,
eq. (2), target turn and motion, observation).  ``observed[t]`` is recorded for
``t = 0 .. T`` and the A-metric averages ``observed[1..T]``.

The simulator knows controllers only through
:class:`~cmommt.sim.interface.ControllerProtocol` and is handed an instance; building one
from a registered name is the caller's job (:func:`cmommt.controllers.make_controller`)::

    from cmommt.config import Scenario
    from cmommt.controllers import make_controller
    from cmommt.sim.simulator import simulate

    result = simulate(Scenario(seed=1), make_controller("acmommt"))
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from cmommt._version import source_version
from cmommt.config import RunConfig, Scenario
from cmommt.errors import UsageError
from cmommt.sim.interface import ControllerProtocol, Observation, WorldState
from cmommt.sim.result import RunResult
from cmommt.sim.views import build_views
from cmommt.sim.world import (Snapshot, a_metric, initial_state, seed_streams,
                              sensing_stream, sharing_of, step_world)

ProgressFn = Callable[[int, int], None]

#: The role recorded for a robot out of the team (broken down) at a step.
DOWN_ROLE = "down"


def simulate(config: RunConfig | Scenario, controller: ControllerProtocol,
             progress: ProgressFn | None = None) -> RunResult:
    """Run one scenario and return its full record.

    Parameters
    ----------
    config : RunConfig or Scenario
        The scenario to run; of a :class:`RunConfig` only its ``scenario`` is used (build
        the controller from its ``controller`` and ``controller_params`` with
        :func:`cmommt.controllers.make_controller`).
    controller : ControllerProtocol
        The controller instance.  It is reset at the start and closed at the end, also
        when the run fails.
    progress : callable, optional
        Called as ``progress(done_steps, total_steps)`` after every step.

    Raises
    ------
    TypeError
        ``controller`` is a name or not a controller.
    UsageError
        The run's record does not fit into memory.
    """
    if isinstance(controller, str) or not isinstance(controller, ControllerProtocol):
        raise TypeError(f"simulate: controller must be a controller instance, got "
                        f"{controller!r}; build one by name with "
                        f"cmommt.controllers.make_controller(name, params)")
    sc = config.scenario if isinstance(config, RunConfig) else config
    ctrl = controller

    T, nR, nT = sc.steps, sc.n_robots, sc.n_targets
    try:
        rec_r = np.empty((T + 1, nR, 4))
        rec_t = np.empty((T + 1, nT, 4))
        rec_u = np.empty((T, nR, 2))
        rec_cmd = np.empty((T, nR, 2))
        observed = np.empty((T + 1, nT), dtype=bool)
        roles = np.full((T, nR), "", dtype="<U16")
        solve_t = np.full((T, nR), np.nan)
        statuses = np.full((T, nR), "", dtype="<U16")
        missed = np.zeros((T, nR), dtype=bool)
        active = np.ones((T + 1, nR), dtype=bool) if sc.faults_of("breakdown") else None
    except MemoryError:
        # The whole record is allocated up front: a run too long for memory fails now,
        # with a message, rather than after hours.
        need = (T + 1) * (nR * 4 * 8 + nT * 4 * 8 + nT) + T * nR * (2 * 2 * 8 + 2 * 64 + 8 + 1)
        raise UsageError(f"steps: the record of {T} steps with {nR} robots and {nT} targets "
                         f"needs {need / 2**30:.3g} GiB, more than can be allocated; "
                         f"use fewer steps") from None

    rng_place, rng_targets, rng_robots = seed_streams(sc.seed, sc.n_robots)
    world = Snapshot.of(sc, *initial_state(sc, rng_place))
    sharing = sharing_of(sc)
    rng_sensing = sensing_stream(sc)
    controller_time = 0.0
    try:
        ctrl.reset(sc, rng_robots)
        t0 = time.perf_counter()
        for t in range(T):
            rec_r[t], rec_t[t], observed[t] = world.robots, world.targets, world.observed
            in_team = world.active
            if active is not None and in_team is not None:
                active[t] = in_team
            # Every robot gets a view and a command (a broken-down robot's empty view;
            # step_world ignores its command), so controllers keep their shapes.
            views = build_views(sc, world.robots, world.targets, step=t,
                                geometry=world.geometry, sharing=sharing,
                                rng=rng_sensing, active=world.active)
            truth = (WorldState(world.robots.copy(), world.targets.copy(),
                                None if in_team is None else in_team.copy())
                     if ctrl.centralized else None)
            c0 = time.perf_counter()
            cmd = ctrl.compute(Observation(step=t, views=views, world=truth))
            controller_time += time.perf_counter() - c0
            u_cmd = np.asarray(cmd.accelerations, dtype=float).reshape(nR, 2)
            step = step_world(sc, world, u_cmd, rng_targets)
            rec_cmd[t], rec_u[t], world = u_cmd, step.accelerations, step.world
            if cmd.roles:
                roles[t] = cmd.roles
            if in_team is not None:
                roles[t][~in_team] = DOWN_ROLE    # its command was not applied
            if cmd.solve_times is not None:
                solve_t[t] = cmd.solve_times
            if cmd.statuses:
                statuses[t] = cmd.statuses
            if cmd.deadline_missed is not None:
                missed[t] = cmd.deadline_missed
            if progress is not None:
                progress(t + 1, T)
        rec_r[T], rec_t[T], observed[T] = world.robots, world.targets, world.observed
        if active is not None and world.active is not None:
            active[T] = world.active
        wall = time.perf_counter() - t0
    finally:
        ctrl.close()

    cfg = sc.to_dict()
    cfg["controller"] = ctrl.name
    cfg["controller_params"] = ctrl.params_dict()
    cfg["cmommt_version"] = source_version()
    return RunResult(
        robots=rec_r, targets=rec_t, accelerations=rec_u, observed=observed,
        a_metric=a_metric(observed), config=cfg, commanded_accelerations=rec_cmd,
        roles=roles, solve_times=solve_t, solver_status=statuses, deadline_missed=missed,
        wall_time=wall, controller_time=controller_time, active=active,
    )

