"""The record of one run and its trajectory file (``.npz``).

The file schema is an interface other tools read; it holds exactly these arrays

===========================  =====================  =========================================
``robots``                   float (T+1, nR, 4)     x, y, vx, vy at steps 0..T
``targets``                  float (T+1, nT, 4)     x, y, vx, vy at steps 0..T
``accelerations``            float (T, nR, 2)       applied accelerations of steps 0..T-1
``observed``                 bool (T+1, nT)         target within R1 of some robot
``a_metric``                 float ()               mean of ``observed[1:]``
``config``                   str ()                 JSON: scenario, controller, its parameters
===========================  =====================  =========================================

plus these optional ones (written by :meth:`RunResult.save`):
``commanded_accelerations`` (T, nR, 2) as requested by the controller, ``roles`` (T, nR)
str, ``solve_times`` (T, nR) float seconds (NaN where no solve ran), ``solver_status``
(T, nR) str, ``deadline_missed`` (T, nR) bool, ``active`` (T+1, nR) bool (robot in the
team at each step 0..T; written when the scenario has a breakdown), and, when the static bound was computed
(``cmommt run --bound``, :mod:`cmommt.analysis.bound`), ``a_bound`` float () and
``covered_bound`` int (T+1,), the most targets nR discs of radius R1 cover at each step.
Files without the optional arrays load as before.

:meth:`RunResult.load` is the one reader of the format and checks everything once:
shapes and dtypes of every array it knows, finite positions, velocities and
accelerations, fractions in [0, 1], and the scenario fields of ``config`` against
:class:`~cmommt.config.Scenario`; any failure is one :class:`UsageError` naming the array
or field, so ``plot``, ``animate``, ``replay`` and ``bound`` never meet a NaN.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cmommt.errors import UsageError
from cmommt.fileio import atomic_write

REQUIRED_ARRAYS = ("robots", "targets", "accelerations", "observed", "a_metric", "config")
OPTIONAL_ARRAYS = ("commanded_accelerations", "roles", "solve_times", "solver_status",
                   "deadline_missed", "a_bound", "covered_bound", "active")


@dataclass(frozen=True, eq=False)
class RunResult:
    """Everything recorded in one run; see the module docstring for the arrays."""

    robots: np.ndarray
    targets: np.ndarray
    accelerations: np.ndarray
    observed: np.ndarray
    a_metric: float
    config: dict[str, Any]
    commanded_accelerations: np.ndarray | None = None
    roles: np.ndarray | None = None
    solve_times: np.ndarray | None = None
    solver_status: np.ndarray | None = None
    deadline_missed: np.ndarray | None = None
    a_bound: float | None = None
    """Static upper bound on ``a_metric`` (see :mod:`cmommt.analysis.bound`), if computed."""
    covered_bound: np.ndarray | None = None
    """(T+1,) most targets nR discs of radius R1 cover at each step, if computed."""
    active: np.ndarray | None = None
    """(T+1, nR) bool robot in the team at each step (``None``: no breakdown, all were)."""
    wall_time: float = float("nan")
    controller_time: float = float("nan")
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def steps(self) -> int:
        return int(self.accelerations.shape[0])

    @property
    def n_robots(self) -> int:
        return int(self.robots.shape[1])

    @property
    def n_targets(self) -> int:
        return int(self.targets.shape[1])

    def observed_fraction(self) -> np.ndarray:
        """Fraction of targets observed at each step 0..T."""
        return self.observed.mean(axis=1)

    def solver_stats(self) -> dict[str, Any]:
        """Summary of the solver calls recorded in this run (empty if none)."""
        if self.solve_times is None:
            return {}
        st = self.solve_times[np.isfinite(self.solve_times)]
        if st.size == 0:
            return {}
        status = self.solver_status if self.solver_status is not None else np.array([])
        return {
            "calls": int(st.size),
            "solve_time_median_s": float(np.median(st)),
            "solve_time_p90_s": float(np.percentile(st, 90)),
            "solve_time_p99_s": float(np.percentile(st, 99)),
            "solve_time_max_s": float(st.max()),
            "solve_time_total_s": float(st.sum()),
            "time_limit_hits": int(np.count_nonzero(status == "time_limit")),
            "fallbacks": int(np.count_nonzero(self.roles == "fallback"))
            if self.roles is not None else 0,
            "deadline_missed": int(np.count_nonzero(self.deadline_missed))
            if self.deadline_missed is not None else 0,
        }

    def role_counts(self) -> dict[str, int]:
        if self.roles is None:
            return {}
        names, counts = np.unique(self.roles[self.roles != ""], return_counts=True)
        return {str(n): int(c) for n, c in zip(names, counts)}

    def summary(self) -> dict[str, Any]:
        out = {
            "controller": self.config.get("controller"),
            "robots": self.n_robots, "targets": self.n_targets, "steps": self.steps,
            "work_radius": self.config.get("work_radius"), "seed": self.config.get("seed"),
            "a_metric": self.a_metric, "wall_time_s": self.wall_time,
        }
        stats = self.solver_stats()
        if stats:
            out.update(stats)
            if self.wall_time > 0:
                out["solver_share"] = stats["solve_time_total_s"] / self.wall_time
                out["calls_per_s"] = stats["calls"] / self.wall_time
        roles = self.role_counts()
        if roles:
            out["roles"] = roles
        if self.a_bound is not None:
            out["a_bound"] = float(self.a_bound)
        if self.covered_bound is not None:
            out["covered_bound"] = [int(v) for v in self.covered_bound]
        return out

    def with_bound(self, a_bound: float, covered_bound: np.ndarray) -> RunResult:
        """A copy carrying the static bound (``cmommt run --bound``)."""
        import dataclasses

        return dataclasses.replace(self, a_bound=float(a_bound),
                                   covered_bound=np.asarray(covered_bound, dtype=np.int64))

    def to_arrays(self) -> dict[str, np.ndarray]:
        arrays: dict[str, np.ndarray] = {
            "robots": self.robots, "targets": self.targets,
            "accelerations": self.accelerations, "observed": self.observed,
            "a_metric": np.array(self.a_metric, dtype=float),
            "config": np.array(json.dumps(self.config, sort_keys=True)),
        }
        for name in OPTIONAL_ARRAYS:
            value = getattr(self, name)
            if value is not None:
                arrays[name] = np.asarray(value)
        return arrays

    def save(self, path: str | Path, compressed: bool = True) -> Path:
        """Write the trajectory file atomically (temporary name, then rename)."""
        saver = np.savez_compressed if compressed else np.savez
        arrays = self.to_arrays()

        def write(tmp: str) -> None:
            with open(tmp, "wb") as fh:
                saver(fh, **arrays)  # type: ignore[arg-type]  # numpy's stub types allow_pickle only

        return atomic_write(path, write, suffix=".npz")

    @classmethod
    def load(cls, path: str | Path) -> RunResult:
        """Read and validate a trajectory file; schema problems are a :class:`UsageError`."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
        except FileNotFoundError:
            raise UsageError(f"file: not found: {path}") from None
        except IsADirectoryError:
            raise UsageError(f"file: {path} is a directory, not a .npz trajectory file") from None
        except PermissionError:
            raise UsageError(f"file: permission denied: {path}") from None
        except (OSError, ValueError, zipfile.BadZipFile, EOFError, KeyError):
            raise UsageError(f"file: {path} is not a readable .npz trajectory file") from None
        missing = [k for k in REQUIRED_ARRAYS if k not in arrays]
        if missing:
            raise UsageError(f"file: {path} lacks required array(s) {', '.join(missing)}")
        r, tg, u, ob = (arrays[k] for k in ("robots", "targets", "accelerations", "observed"))
        if r.ndim != 3 or r.shape[2] != 4:
            raise UsageError(f"robots: expected shape (T+1, nR, 4), got {r.shape}")
        steps = r.shape[0] - 1
        if tg.ndim != 3 or tg.shape[0] != steps + 1 or tg.shape[2] != 4:
            raise UsageError(f"targets: expected shape ({steps + 1}, nT, 4), got {tg.shape}")
        if u.shape != (steps, r.shape[1], 2):
            raise UsageError(f"accelerations: expected shape {(steps, r.shape[1], 2)}, got {u.shape}")
        if ob.shape != (steps + 1, tg.shape[1]) or ob.dtype != bool:
            raise UsageError(f"observed: expected bool shape {(steps + 1, tg.shape[1])}, got "
                             f"{ob.dtype} {ob.shape}")
        for name, a in (("robots", r), ("targets", tg), ("accelerations", u)):
            _check_finite(name, a)
        a_metric = _fraction("a_metric", arrays["a_metric"])
        try:
            config = json.loads(str(arrays["config"]))
        except json.JSONDecodeError:
            raise UsageError("config: not valid JSON") from None
        if not isinstance(config, dict):
            raise UsageError("config: must be a JSON object")
        _check_scenario(config)
        optional = {k: arrays[k] for k in OPTIONAL_ARRAYS if k in arrays}
        per_step = (steps, r.shape[1])
        for name, kind, shape in (("commanded_accelerations", "f", (*per_step, 2)),
                                  ("solve_times", "f", per_step), ("roles", "U", per_step),
                                  ("solver_status", "U", per_step),
                                  ("deadline_missed", "b", per_step),
                                  ("active", "b", (steps + 1, r.shape[1]))):
            a = optional.get(name)
            if a is None:
                continue
            if a.shape != shape or a.dtype.kind not in _KINDS[kind]:
                raise UsageError(f"{name}: expected {_KIND_NAMES[kind]} shape {shape}, got "
                                 f"{a.dtype} {a.shape}")
        if "commanded_accelerations" in optional:
            _check_finite("commanded_accelerations", optional["commanded_accelerations"])
        st = optional.get("solve_times")
        if st is not None and (np.isinf(st).any() or (st < 0).any()):
            raise UsageError("solve_times: must be seconds >= 0 (NaN where no solve ran), "
                             "found a negative or infinite value")
        if "a_bound" in optional:
            ab = optional["a_bound"]
            if ab.shape != () or not np.issubdtype(ab.dtype, np.floating):
                raise UsageError(f"a_bound: expected a float scalar, got {ab.dtype} {ab.shape}")
            optional["a_bound"] = _fraction("a_bound", ab)
        cb = optional.get("covered_bound")
        if cb is not None and (cb.shape != (steps + 1,) or not np.issubdtype(cb.dtype,
                                                                           np.integer)):
            raise UsageError(f"covered_bound: expected int shape ({steps + 1},), got "
                             f"{cb.dtype} {cb.shape}")
        if cb is not None and ((cb < 0) | (cb > tg.shape[1])).any():
            raise UsageError(f"covered_bound: counts must be in [0, {tg.shape[1]}] (n_T)")
        return cls(robots=r, targets=tg, accelerations=u, observed=ob,
                   a_metric=a_metric, config=config, **optional)


#: dtype kinds accepted per declared kind (float arrays may be stored as integers).
_KINDS = {"f": "fiu", "U": "U", "b": "b"}
_KIND_NAMES = {"f": "float", "U": "str", "b": "bool"}


def _check_finite(name: str, a: np.ndarray) -> None:
    """A numeric array of the file holds finite numbers only (one line naming it)."""
    if a.dtype.kind not in "fiu":
        raise UsageError(f"{name}: expected numbers, got dtype {a.dtype}")
    bad = ~np.isfinite(a)
    if bad.any():
        where = tuple(int(i) for i in np.argwhere(bad)[0])
        raise UsageError(f"{name}: must be finite numbers, found {a[where]} at index {where}")


def _fraction(name: str, a: np.ndarray) -> float:
    """A scalar of the file that is a fraction of targets, in [0, 1]."""
    if a.shape != () or a.dtype.kind not in "fiu":
        raise UsageError(f"{name}: expected a number, got {a.dtype} {a.shape}")
    value = float(a)
    if not 0.0 <= value <= 1.0:
        raise UsageError(f"{name}: must be in [0, 1], got {value}")
    return value


def _check_scenario(config: dict[str, Any]) -> None:
    """The scenario fields a file's config holds pass :class:`~cmommt.config.Scenario`'s
    own checks (ranges, speeds, the work radius), so no reader meets a NaN or negative
    radius.  Fields the file lacks take their defaults; unknown keys are left alone."""
    from cmommt.config import Scenario

    fields = {k: config[k] for k in Scenario.field_names() if k in config}
    Scenario.from_dict(fields, prefix="config")
