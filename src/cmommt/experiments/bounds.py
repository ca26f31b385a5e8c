"""The static A-metric bound of a sweep's scenarios, computed once per scenario.

The bound (:mod:`cmommt.analysis.bound`) depends only on the target trajectory and the
observation range, which the controller does not touch.  So it is stored in the
``bounds`` table of a store keyed by exactly the scenario fields that determine them
(:data:`~cmommt.analysis.bound.TRAJECTORY_FIELDS`) and the method (``exact``, the static
bound; ``proven``, an upper bound on it that large teams can afford), once per scenario
and method, and shared by every controller of the scenario, every rerun, every extension
of the grid and every point whose overrides leave those fields alone.  Where both
methods are stored, a run is held to the exact one (:func:`bounds_by_key`).

When it is computed:

* ``cmommt experiment`` computes the bounds its grid lacks after its runs, through the
  same engine, committing one row per scenario (an interrupted sweep resumes them);
* ``cmommt results DB`` shows the stored bounds; ``cmommt results DB --bound`` computes
  and stores the ones its runs lack (stores made before the ``bounds`` table existed).
"""

from __future__ import annotations

import datetime as _dt
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from cmommt.analysis.bound import BOUND_METHODS, TRAJECTORY_FIELDS
from cmommt.config import Scenario
from cmommt.experiments.definitions import point_scenario

TABLE = "bounds"

BoundKey = tuple[Any, ...]


@lru_cache(maxsize=65536)
def _run_scenario(n_robots: int, n_targets: int, work_radius: float, steps: int,
                  seed: int, overrides: str) -> Scenario:
    return point_scenario(n_robots, n_targets, work_radius, overrides, steps, "seed-4.2",
                          seed)


def run_scenario(row: Mapping[str, Any]) -> Scenario:
    """The scenario of a stored run (the sweep varies these fields and the point's
    overrides, the rest are defaults, as :func:`~cmommt.experiments.execute.execute_run`
    builds it; the definition's knowledge rule does not affect the targets).  A row
    without ``overrides`` (an older store) has none."""
    return _run_scenario(int(row["n_robots"]), int(row["n_targets"]),
                         float(row["work_radius"]), int(row["steps"]), int(row["seed"]),
                         str(row.get("overrides") or "{}"))


def scenario_key(scenario: Scenario) -> BoundKey:
    """The key of ``scenario`` in the ``bounds`` table."""
    return tuple(getattr(scenario, f) for f in TRAJECTORY_FIELDS)


def run_key(row: Mapping[str, Any]) -> BoundKey:
    """The ``bounds`` key of a stored run."""
    return scenario_key(run_scenario(row))


@dataclass(frozen=True)
class BoundSpec:
    """One scenario whose bound is to be computed by one method."""

    scenario: Scenario
    method: str = "exact"
    """One of :data:`~cmommt.analysis.bound.BOUND_METHODS`."""

    def __post_init__(self) -> None:
        if self.method not in BOUND_METHODS:
            raise ValueError(f"method must be one of {', '.join(BOUND_METHODS)}, "
                             f"got {self.method!r}")

    def key(self) -> BoundKey:
        """The row's key in the store (:data:`~cmommt.experiments.store.KEYS`)."""
        return (*scenario_key(self.scenario), self.method)


def execute_bound(spec: BoundSpec) -> dict[str, Any]:
    """Compute one scenario's bound; return its ``bounds`` row."""
    from cmommt._version import source_version
    from cmommt.analysis.bound import scenario_bound

    t0 = time.perf_counter()
    res = scenario_bound(spec.scenario, spec.method)
    row: dict[str, Any] = dict(zip(TRAJECTORY_FIELDS, scenario_key(spec.scenario)))
    row.update(method=spec.method, a_bound=res.a_bound, compute_time=time.perf_counter() - t0,
               milp_calls=res.milp_calls, package_version=source_version(), definition_hash="",
               finished_at=_dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"))
    return row


def execute_bounds(specs: Sequence[BoundSpec]) -> list[dict[str, Any]]:
    """One engine task: a batch of scenarios."""
    return [execute_bound(s) for s in specs]


def missing_specs(scenarios: Iterable[Scenario], stored: set[BoundKey],
                  methods: Callable[[Scenario], Sequence[str]] | None = None
                  ) -> list[BoundSpec]:
    """One spec per distinct scenario and method whose key is not in ``stored`` (the
    store's keys, :meth:`BoundSpec.key`), in first-seen order; ``methods`` gives a
    scenario's methods (default: ``exact`` only)."""
    out, seen = [], set(stored)
    for sc in scenarios:
        for method in (methods(sc) if methods is not None else ("exact",)):
            spec = BoundSpec(sc, method)
            if spec.key() not in seen:
                seen.add(spec.key())
                out.append(spec)
    return out


def _method(row: Mapping[str, Any]) -> str:
    # Rows of stores made before the method column hold the exact bound.
    return str(row.get("method") or "exact")


def bounds_by_method(rows: Iterable[Mapping[str, Any]]) -> dict[tuple[BoundKey, str], float]:
    """``{(scenario key, method): a_bound}`` from rows of the ``bounds`` table."""
    return {(tuple(r[f] for f in TRAJECTORY_FIELDS), _method(r)): float(r["a_bound"])
            for r in rows}


def bounds_by_key(rows: Iterable[Mapping[str, Any]]) -> dict[BoundKey, float]:
    """``{scenario key: a_bound}`` from rows of the ``bounds`` table: the exact bound
    where it is stored, else the proven one (an upper bound on it, so shares of the gap
    to it are if anything understated)."""
    out: dict[BoundKey, float] = {}
    for (key, method), value in bounds_by_method(rows).items():
        if method == "exact" or key not in out:
            out[key] = value
    return out
