"""The static A-metric bound of a sweep's scenarios, computed once per scenario.

The bound (:mod:`cmommt.analysis.bound`) depends only on the target trajectory and the
observation range, which the controller does not touch.  So it is stored in the
``bounds`` table of a store keyed by exactly the scenario fields that determine them
(:data:`~cmommt.analysis.bound.TRAJECTORY_FIELDS`), once per scenario, and shared by
every controller of the scenario, every rerun and every extension of the grid.

When it is computed:

* ``cmommt experiment`` computes the bounds its grid lacks after its runs, through the
  same engine, committing one row per scenario (an interrupted sweep resumes them);
* ``cmommt results DB`` shows the stored bounds; ``cmommt results DB --bound`` computes
  and stores the ones its runs lack (stores made before the ``bounds`` table existed).
"""

from __future__ import annotations

import datetime as _dt
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from cmommt.analysis.bound import TRAJECTORY_FIELDS
from cmommt.config import Scenario

TABLE = "bounds"

BoundKey = tuple[Any, ...]


@lru_cache(maxsize=65536)
def _run_scenario(n_robots: int, n_targets: int, work_radius: float, steps: int,
                  seed: int) -> Scenario:
    return Scenario(n_robots=n_robots, n_targets=n_targets, work_radius=work_radius,
                    steps=steps, seed=seed)


def run_scenario(row: Mapping[str, Any]) -> Scenario:
    """The scenario of a stored run (the sweep varies these fields, the rest are defaults,
    as :func:`~cmommt.experiments.execute.execute_run` builds it; the knowledge rule does
    not affect the targets)."""
    return _run_scenario(int(row["n_robots"]), int(row["n_targets"]),
                         float(row["work_radius"]), int(row["steps"]), int(row["seed"]))


def scenario_key(scenario: Scenario) -> BoundKey:
    """The key of ``scenario`` in the ``bounds`` table."""
    return tuple(getattr(scenario, f) for f in TRAJECTORY_FIELDS)


def run_key(row: Mapping[str, Any]) -> BoundKey:
    """The ``bounds`` key of a stored run."""
    return scenario_key(run_scenario(row))


@dataclass(frozen=True)
class BoundSpec:
    """One scenario whose bound is to be computed."""

    scenario: Scenario

    def key(self) -> BoundKey:
        return scenario_key(self.scenario)


def execute_bound(spec: BoundSpec) -> dict[str, Any]:
    """Compute one scenario's bound; return its ``bounds`` row."""
    from cmommt._version import source_version
    from cmommt.analysis.bound import scenario_bound

    t0 = time.perf_counter()
    res = scenario_bound(spec.scenario)
    row: dict[str, Any] = dict(zip(TRAJECTORY_FIELDS, spec.key()))
    row.update(a_bound=res.a_bound, compute_time=time.perf_counter() - t0,
               milp_calls=res.milp_calls, package_version=source_version(), definition_hash="",
               finished_at=_dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"))
    return row


def execute_bounds(specs: Sequence[BoundSpec]) -> list[dict[str, Any]]:
    """One engine task: a batch of scenarios."""
    return [execute_bound(s) for s in specs]


def missing_specs(scenarios: Iterable[Scenario], stored: set[BoundKey]) -> list[BoundSpec]:
    """One spec per distinct scenario whose key is not in ``stored``, in first-seen order."""
    out, seen = [], set(stored)
    for sc in scenarios:
        key = scenario_key(sc)
        if key not in seen:
            seen.add(key)
            out.append(BoundSpec(sc))
    return out


def bounds_by_key(rows: Iterable[Mapping[str, Any]]) -> dict[BoundKey, float]:
    """``{key: a_bound}`` from rows of the ``bounds`` table."""
    return {tuple(r[f] for f in TRAJECTORY_FIELDS): float(r["a_bound"]) for r in rows}
