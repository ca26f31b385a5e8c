"""Rerun stored runs of a sweep and compare them with the store, bit for bit.

A stored run holds its controller's effective parameters (``params_dict``) and its seed;
read with :func:`cmommt.controllers.base.stored_params` and simulated again they must give
the stored A-metric exactly, unless a MILP call of the run hit its time limit (then the
result depended on the machine's speed and the run is skipped).  A difference means the
code (or a dependency) now does something else for the same input.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from cmommt.experiments.definitions import RunSpec


def pick(runs: Sequence[Mapping[str, Any]], per_controller: int) -> list[Mapping[str, Any]]:
    """Up to ``per_controller`` reproducible runs of every controller, spread evenly over
    its runs in (team, radius, run index) order; deterministic."""
    by: dict[str, list[Mapping[str, Any]]] = {}
    for r in runs:
        if not r.get("time_limit_hits"):
            by.setdefault(str(r["controller"]), []).append(r)
    chosen: list[Mapping[str, Any]] = []
    for ctrl in sorted(by):
        rows = sorted(by[ctrl], key=lambda r: (r["n_robots"], r["n_targets"],
                                               r["work_radius"], r.get("overrides") or "{}",
                                               r["run_index"]))
        k = min(per_controller, len(rows))
        idx = sorted({round(i * (len(rows) - 1) / max(k - 1, 1)) for i in range(k)})
        chosen += [rows[i] for i in idx]
    return chosen


def verify(runs: Sequence[Mapping[str, Any]], knowledge: str, per_controller: int,
           progress: Callable[[int, int], None] | None = None) -> list[dict[str, Any]]:
    """Rerun :func:`pick`'s runs; one dict per run with the stored and the rerun A-metric."""
    from cmommt.controllers import get_controller
    from cmommt.controllers.base import stored_params
    from cmommt.experiments.execute import execute_run

    chosen = pick(runs, per_controller)
    out = []
    for i, r in enumerate(chosen, 1):
        ctrl = str(r["controller"])
        params = stored_params(get_controller(ctrl), json.loads(str(r["controller_params"])))
        spec = RunSpec(str(r["experiment"]), ctrl, json.dumps(params, default=str),
                       int(r["n_robots"]), int(r["n_targets"]), float(r["work_radius"]),
                       int(r["steps"]), knowledge, int(r["run_index"]), int(r["seed"]),
                       overrides=str(r.get("overrides") or "{}"))
        row, _ = execute_run(spec)
        out.append({"controller": ctrl, "n_robots": spec.n_robots,
                    "n_targets": spec.n_targets, "work_radius": spec.work_radius,
                    "overrides": spec.overrides,
                    "run_index": spec.run_index, "stored": float(r["a_metric"]),
                    "rerun": row["a_metric"], "equal": row["a_metric"] == r["a_metric"],
                    "hits": row["time_limit_hits"], "version": r.get("package_version"),
                    "finished_at": r.get("finished_at")})
        if progress is not None:
            progress(i, len(chosen))
    return out
