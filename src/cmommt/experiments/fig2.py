"""``fig2``: solve time of a single MILP vs model size (seed section 4, Fig. 2).

For n_R = 1..5 robots, n_T = 2 n_R targets and horizons N = 3 and 5, the CMOMMT model
of :mod:`cmommt.mld.cmommt_model` is built once per size and backend; then ``runs``
random system states are written into one solver session and solved one after another.
The seed used 200 states per size (CPLEX via MPT, Dual Core 2.53 GHz).  The solver table
is a solve strategy (:func:`~cmommt.planning.parse_strategy`, one thread unless it says
otherwise): the fast exact path by default (the exact speed-ups and the tuned settings,
the same optima), ``{"preset": "seed"}`` for the seed's plain model.

Random states (the seed does not say how its were drawn): state ``i`` comes from
``run_seed(base, i)`` only, so every backend and horizon solves the *same* states.
Robot 0, the robot whose subsystem the model describes, is at the origin; teammates are
uniform in the disc of the communication range R3 around it; targets are uniform in the
disc of the sensing range R2 around a randomly chosen robot; speeds are uniform up to
the robot and target maxima, headings uniform.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from cmommt._version import source_version
from cmommt.config import Scenario
from cmommt.experiments.definitions import SolveSpec
from cmommt.planning import Planner, SolveStrategy, parse_strategy
from cmommt.solvers import SolverOptions, installed_backends

#: What a solver table leaves out: one thread (one worker per core), no time limit.
_BASE = SolveStrategy(options=SolverOptions(threads=1))


def installed_backend_names() -> list[str]:
    return installed_backends()


def _uniform_disc(rng: np.random.Generator, n: int, radius: float) -> np.ndarray:
    r = radius * np.sqrt(rng.random(n))
    phi = rng.uniform(0.0, 2.0 * np.pi, n)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi)])


def _velocities(rng: np.random.Generator, n: int, vmax: float) -> np.ndarray:
    speed = rng.uniform(0.0, vmax, n)
    phi = rng.uniform(0.0, 2.0 * np.pi, n)
    return np.column_stack([speed * np.cos(phi), speed * np.sin(phi)])


def random_state(seed: int, n_robots: int, n_targets: int,
                 scenario: Scenario | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A random local system state ``(robots (nR, 4), targets (nT, 4))``; see module doc."""
    sc = scenario or Scenario()
    rng = np.random.default_rng(seed)
    robots = np.zeros((n_robots, 4))
    robots[1:, 0:2] = _uniform_disc(rng, n_robots - 1, sc.communication_range)
    robots[:, 2:4] = _velocities(rng, n_robots, sc.robot_max_speed)
    anchor = rng.integers(0, n_robots, n_targets)
    targets = np.zeros((n_targets, 4))
    targets[:, 0:2] = robots[anchor, 0:2] + _uniform_disc(rng, n_targets, sc.sensing_range)
    targets[:, 2:4] = _velocities(rng, n_targets, sc.target_max_speed)
    return robots, targets


def solve_strategy(given: Mapping[str, Any]) -> SolveStrategy:
    """The strategy of a ``fig2`` solver table (fields: :data:`~cmommt.planning.STRATEGY_KEYS`)."""
    return parse_strategy(given, field="solver", base=_BASE)


def execute_solves(spec: SolveSpec) -> list[dict[str, Any]]:
    """One engine task: one model and session, a batch of random states solved in turn."""
    rows = []
    strategy = dataclasses.replace(solve_strategy(spec.solver), backend=spec.backend)
    with Planner(strategy) as planner:
        for index, seed in spec.samples:
            robots, targets = random_state(seed, spec.n_robots, spec.n_targets)
            out = planner.plan(robots, targets, spec.horizon)
            res = out.result
            objective = res.objective if res is not None else None
            rows.append({
                "experiment": spec.experiment, "backend": spec.backend,
                "horizon": spec.horizon, "n_robots": spec.n_robots,
                "n_targets": spec.n_targets, "sample_index": index, "seed": seed,
                "status": out.status.value,
                "objective": float(objective) if objective is not None
                and math.isfinite(float(objective)) else None,
                "solve_time": float(res.solve_time) if res is not None else out.solve_time,
                "package_version": source_version(),
                "definition_hash": "",
                "finished_at": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            })
    return rows
