"""Worker-side task functions: run a batch, return store rows (never write the store).

These are module-level so that both engines can pickle them by reference.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import time
from collections.abc import Sequence
from typing import Any

from cmommt.experiments.definitions import RunSpec


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _finite(x: Any) -> float | None:
    return float(x) if x is not None and math.isfinite(float(x)) else None


def execute_run(spec: RunSpec) -> tuple[dict[str, Any], Any]:
    """Simulate one run; return its store row and (if asked) the full result."""
    from cmommt._version import source_version
    from cmommt.controllers import make_controller
    from cmommt.sim.simulator import simulate

    scenario = spec.scenario()
    params = json.loads(spec.params_json)
    cpu0 = time.process_time()
    result = simulate(scenario, make_controller(spec.controller, params))
    cpu_time = time.process_time() - cpu0
    stats = result.solver_stats()
    row = {
        "experiment": spec.experiment, "controller": spec.controller,
        "controller_params": json.dumps(result.config.get("controller_params", {}),
                                        sort_keys=True, default=str),
        "n_robots": spec.n_robots, "n_targets": spec.n_targets,
        "work_radius": float(spec.work_radius), "overrides": spec.overrides,
        "steps": spec.steps,
        "run_index": spec.run_index, "seed": spec.seed, "a_metric": float(result.a_metric),
        "wall_time": _finite(result.wall_time), "cpu_time": _finite(cpu_time),
        "solver_calls": int(stats.get("calls", 0)),
        "solve_time_median": stats.get("solve_time_median_s"),
        "solve_time_max": stats.get("solve_time_max_s"),
        "time_limit_hits": int(stats.get("time_limit_hits", 0)),
        "package_version": source_version(), "definition_hash": "", "finished_at": _now(),
    }
    return row, (result if spec.keep_result else None)


def execute_runs(specs: Sequence[RunSpec]) -> list[tuple[dict[str, Any], Any]]:
    """One engine task: a batch of whole runs."""
    return [execute_run(s) for s in specs]
