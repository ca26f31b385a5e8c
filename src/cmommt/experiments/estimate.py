"""What a sweep will cost, said before it starts, and its time remaining while it runs.

Every run (or ``fig2`` solve) still to do gets an expected cost in CPU seconds:

* the mean wall time of the runs stored for the same controller and team (and the same
  work radius where there are such runs) -- the store pins the definition, so these
  ran with the same run length and parameters;
* otherwise a rough prior per controller family (:data:`PRIORS`), measured on the
  2-core machine of ``benchmarks/results/study`` (200-step runs at 2/8, 3/3 and 5/20 over
  R_work 5000 to 50000).  Costs vary several-fold with the work radius, so a prior says
  "hours or minutes", not more.

The same costs weight the time remaining of the progress bar (:class:`Eta`): the
measured time of the finished runs, scaled by the expected cost of those left, so the
first finished run already gives an estimate and mixed grids (a slow MPC next to a fast
A-CMOMMT) are not extrapolated from whichever controller happened to run first.
"""

from __future__ import annotations

import textwrap
import time
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

#: Seconds per run of fixed overhead (scenario, controller and model set-up).
RUN_OVERHEAD_S = 0.02


@dataclass(frozen=True)
class Prior:
    """A rough cost model of one controller family (see the module docstring).

    Seconds per run: ``RUN_OVERHEAD_S + (seconds + crowding) * units * steps`` with
    ``units`` the robots (or robot-target pairs, ``per_pair``) and ``crowding =
    crowd_seconds * min(1, (2000 / R_work)^2) * min(1, (n_R - 1) / 2) * min(1, n_T /
    (4 n_R))``: in a small work area every target is in every local model, and the MILPs
    of a team with several targets per robot grow and hit their time limit.
    """

    family: str
    """What the prior stands for, as printed."""
    seconds: float
    """Seconds per robot-step (``per_pair=False``) or per robot-target pair and step."""
    per_pair: bool = False
    """Centralized MILPs grow with robots x targets, not with robots alone."""
    crowd_seconds: float = 0.0
    """Extra seconds per robot-step of a team in a small, crowded work area."""

    def run_seconds(self, n_robots: int, n_targets: int, steps: int,
                    work_radius: float = 20000.0) -> float:
        units = n_robots * n_targets if self.per_pair else n_robots
        crowding = (self.crowd_seconds * min(1.0, (2000.0 / work_radius) ** 2)
                    * min(1.0, (n_robots - 1) / 2) * min(1.0, n_targets / (4 * n_robots)))
        return RUN_OVERHEAD_S + (self.seconds + crowding) * units * steps

    def describe(self) -> str:
        unit = "robot-target pair and step" if self.per_pair else "robot-step"
        text = f"{self.family}, {1e3 * self.seconds:g} ms per {unit}"
        if self.crowd_seconds:
            text += f", up to {1e3 * self.crowd_seconds:g} ms more in small areas"
        return text


_FORCE_FIELD = Prior("force-field controller", 1.5e-4)
_MPC = Prior("decentralized MPC", 0.015, crowd_seconds=0.06)
_CENTRAL = Prior("centralized MPC", 0.004, per_pair=True)

#: Priors of the registered controllers, from benchmarks/results/study (2/8, 3/3, 5/20 at
#: R_work >= 5000) and docs/results/fig3 (down to R_work = 1000), per robot-step:
#: acmommt 0.10-0.13 ms; mpc-seed 12-43 ms at every radius; mpc 11-15 ms at R_work
#: 22000, 20-29 ms at 5000 and 64-79 ms at 1000 (3/12 and 5/20, fig3 runs of one worker);
#: mpc-coop 1.4-3.7 ms; mpc-central 2-4 ms per pair and step.
PRIORS: dict[str, Prior] = {
    "random": Prior("random walk", 5e-5),
    "acmommt": _FORCE_FIELD,
    "local": _FORCE_FIELD,
    "mpc-seed": Prior("decentralized MPC to the letter", 0.025),
    "mpc": _MPC,
    "mpc-coop": Prior("cooperative decentralized MPC", 0.003),
    "mpc-central": _CENTRAL,
    # benchmarks/bench_learned.py: 700-1500 steps/s with 2-5 robots, simulator included.
    "learned": Prior("trained policy (numpy)", 3e-4),
    # docs/lattice.md: 166-175 ms per robot-step at 2/8 and 5/20 with the machine at load
    # 11 on 2 cores; one plan (one per robot every 5 steps) 0.3 s at load 8.
    "lattice": Prior("receding-horizon lattice plans", 0.03),
}


def prior_for(controller: str) -> Prior:
    """The prior of ``controller``; an unknown one is assumed to cost what an MPC costs."""
    if controller in PRIORS:
        return PRIORS[controller]
    from cmommt.controllers.base import get_controller

    base = _CENTRAL if get_controller(controller).centralized else _MPC
    return Prior(f"unknown controller, taken as {base.family}", base.seconds, base.per_pair,
                 base.crowd_seconds)


#: ``fig2``: seconds per robot-target pair and stage (n_R n_T (N + 1)) of one HiGHS solve,
#: from docs/results/fig2 (0.4-1.6 ms); a solve never costs more than its time limit.
SOLVE_PRIOR_S = 1e-3


@dataclass(frozen=True)
class Line:
    """One controller's (or backend's) share of a sweep."""

    name: str
    total: int
    stored: int
    todo_seconds: float
    """Expected CPU seconds of the runs still to do."""
    measured: int
    """Runs still to do whose cost comes from stored runs (the rest: the prior)."""
    basis: str
    """How the cost was estimated, for the footnote."""

    @property
    def todo(self) -> int:
        return self.total - self.stored


@dataclass(frozen=True)
class Plan:
    """The size and expected cost of a sweep; ``costs`` maps each key still to do."""

    experiment: str
    unit: str
    lines: tuple[Line, ...]
    costs: Mapping[tuple[Any, ...], float]
    workers: int

    @property
    def total(self) -> int:
        return sum(line.total for line in self.lines)

    @property
    def stored(self) -> int:
        return sum(line.stored for line in self.lines)

    @property
    def todo_seconds(self) -> float:
        return sum(line.todo_seconds for line in self.lines)

    def table(self, what: str = "controller") -> str:
        """The plan as printed before a sweep starts (fits 80 columns)."""
        rows = [f"{what:14s} {self.unit:>8s} {'stored':>8s} {'to do':>8s}  {'est. CPU time':>13s}"]
        for line in self.lines:
            rows.append(f"{line.name:14s} {line.total:8d} {line.stored:8d} {line.todo:8d}  "
                        f"{duration(line.todo_seconds):>13s}")
        rows.append(f"{'total':14s} {self.total:8d} {self.stored:8d} "
                    f"{self.total - self.stored:8d}  {duration(self.todo_seconds):>13s}")
        notes = [textwrap.fill(f"{line.name}: {line.basis}", 79, initial_indent="  ",
                               subsequent_indent="    ")
                 for line in self.lines if line.todo]
        wall = self.todo_seconds / max(1, self.workers)
        head = (f"{self.experiment}: {self.total - self.stored} {self.unit} to do, about "
                f"{duration(wall)} on {self.workers} worker(s):")
        return "\n".join([head, *rows, "estimated from:", *notes]) if notes else \
            "\n".join([head, *rows])


def duration(seconds: float) -> str:
    """``seconds`` as a person reads a rough duration: 40 s, 7 min, 2.3 h, 3.1 days."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 90 * 60:
        return f"{seconds / 60:.0f} min"
    if seconds < 48 * 3600:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"


def _mean_by(rows: Iterable[Mapping[str, Any]], keys: Sequence[str],
             value: str) -> dict[tuple[Any, ...], float]:
    """Mean of ``value`` per combination of ``keys`` (NULL and NaN values left out)."""
    acc: dict[tuple[Any, ...], list[float]] = defaultdict(list)
    for r in rows:
        v = r.get(value)
        if v is not None and v == v:
            acc[tuple(r[k] for k in keys)].append(float(v))
    return {k: sum(v) / len(v) for k, v in acc.items()}


def plan_sweep(experiment: str, specs: Sequence[Any], stored_keys: set[tuple[Any, ...]],
               stored_rows: Sequence[Mapping[str, Any]], workers: int) -> Plan:
    """Size and cost of a sweep of :class:`~cmommt.experiments.definitions.RunSpec`."""
    exact = _mean_by(stored_rows, ("controller", "n_robots", "n_targets", "work_radius"),
                     "wall_time")
    team = _mean_by(stored_rows, ("controller", "n_robots", "n_targets"), "wall_time")
    costs: dict[tuple[Any, ...], float] = {}
    by_ctrl: dict[str, dict[str, Any]] = {}
    for s in specs:
        acc = by_ctrl.setdefault(s.controller, {"total": 0, "stored": 0, "sec": 0.0,
                                                "measured": 0})
        acc["total"] += 1
        if s.key() in stored_keys:
            acc["stored"] += 1
            continue
        hit = exact.get((s.controller, s.n_robots, s.n_targets, float(s.work_radius)))
        if hit is None:
            hit = team.get((s.controller, s.n_robots, s.n_targets))
        if hit is not None:
            cost = hit
            acc["measured"] += 1
        else:
            cost = prior_for(s.controller).run_seconds(s.n_robots, s.n_targets, s.steps,
                                                       s.work_radius)
        costs[s.key()] = cost
        acc["sec"] += cost
    lines = []
    for name, acc in by_ctrl.items():
        todo = acc["total"] - acc["stored"]
        if acc["measured"] == todo:
            basis = "wall times of the runs stored for the same controller and team"
        elif acc["measured"]:
            basis = (f"stored wall times for {acc['measured']} of {todo} runs, else "
                     f"prior: {prior_for(name).describe()}")
        else:
            basis = f"prior: {prior_for(name).describe()}"
        lines.append(Line(name, acc["total"], acc["stored"], acc["sec"], acc["measured"],
                          basis))
    return Plan(experiment, "runs", tuple(lines), costs, workers)


def plan_solves(experiment: str, keys: Sequence[tuple[Any, ...]],
                stored_keys: set[tuple[Any, ...]], stored_rows: Sequence[Mapping[str, Any]],
                time_limit: float | None, workers: int) -> Plan:
    """Size and cost of a ``fig2`` grid; ``keys`` as :data:`~.store.KEYS` ``["solves"]``."""
    measured = _mean_by(stored_rows, ("backend", "horizon", "n_robots", "n_targets"),
                        "solve_time")
    costs: dict[tuple[Any, ...], float] = {}
    by_backend: dict[str, dict[str, Any]] = {}
    for key in keys:
        _, backend, horizon, n_r, n_t, _ = key
        acc = by_backend.setdefault(backend, {"total": 0, "stored": 0, "sec": 0.0,
                                              "measured": 0})
        acc["total"] += 1
        if key in stored_keys:
            acc["stored"] += 1
            continue
        hit = measured.get((backend, horizon, n_r, n_t))
        if hit is not None:
            cost = hit
            acc["measured"] += 1
        else:
            cost = SOLVE_PRIOR_S * n_r * n_t * (horizon + 1)
            if time_limit is not None:
                cost = min(cost, time_limit)
        costs[key] = cost
        acc["sec"] += cost
    lines = []
    for name, acc in by_backend.items():
        todo = acc["total"] - acc["stored"]
        basis = ("solve times stored for the same backend and size" if acc["measured"] == todo
                 else f"prior: {1e3 * SOLVE_PRIOR_S:g} ms per robot-target pair and stage")
        lines.append(Line(name, acc["total"], acc["stored"], acc["sec"], acc["measured"],
                          basis))
    return Plan(experiment, "solves", tuple(lines), costs, workers)


class Eta:
    """Time remaining of a running sweep: measured pace, weighted by expected costs.

    Before anything has finished, the plan's own estimate (its CPU time spread over the
    workers) counts down; from the first finished item on, ``elapsed * (expected cost
    left) / (expected cost done)``.
    """

    def __init__(self, plan: Plan) -> None:
        self._cost = dict(plan.costs)
        self._left = sum(self._cost.values())
        self._done = 0.0
        self._guess = plan.todo_seconds / max(1, plan.workers)
        self._start = time.perf_counter()

    def finished(self, key: tuple[Any, ...]) -> None:
        cost = self._cost.pop(key, None)
        if cost is not None:
            self._left -= cost
            self._done += cost

    def remaining(self) -> tuple[float, bool]:
        """``(seconds, measured)``: the time remaining and whether it is measured yet."""
        elapsed = time.perf_counter() - self._start
        if self._done > 0:
            return max(0.0, elapsed * max(self._left, 0.0) / self._done), True
        return max(0.0, self._guess - elapsed), False
