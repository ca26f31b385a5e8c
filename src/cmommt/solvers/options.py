"""Solver-independent options of one solve and the named sets of measured settings."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from cmommt.errors import ConfigError
from cmommt.validation import check_bool_fields

__all__ = ["MAX_THREADS", "SolverOptions", "TUNING_PROFILES"]


#: Named sets of measured solver settings (:attr:`SolverOptions.tuning`): ``"general"``
#: chosen on the models of 1 to 5 robots (``docs/results/bench_solve.md``), ``"one-robot"``
#: on ``mpc-coop``'s one-robot calls with per-call target weights (``docs/mpc_coop.md``).
TUNING_PROFILES = ("general", "one-robot")


#: Most solver threads a call may ask for (more than any machine this runs on has cores).
MAX_THREADS = 256


@dataclass(frozen=True)
class SolverOptions:
    """Solver-independent options for one solve.

    Every field is applied on every solve, so options given to one call never leak
    into the next; keys in ``extra`` that a later call drops are restored to the
    solver's default.
    """

    time_limit: float | None = None
    """[s] Wall-clock limit per solve; ``None`` for no limit.  Must be > 0."""
    mip_rel_gap: float = 1e-4
    """Relative MIP gap at which the solve counts as optimal; >= 0."""
    threads: int = 1
    """Solver threads, 1 to :data:`MAX_THREADS`.  One by default: experiments run one
    worker per core."""
    verbose: bool = False
    """Show the solver log, on standard error (standard output is reserved for JSON)."""
    presolve: bool = True
    """Run the solver's presolve."""
    tuned: bool = False
    """Apply the backend's settings chosen by measurement on the CMOMMT models for the
    model's size (:meth:`Backend.tuned_params`; see ``docs/results/bench_solve.md``).  They
    change only how the solver searches, so an optimum stays one within the gap, but
    where several plans tie the solver may return another one."""
    tuning: str = "general"
    """Which measured settings ``tuned`` applies, one of :data:`TUNING_PROFILES`."""
    extra: Mapping[str, Any] = field(default_factory=dict)
    """Raw backend options passed verbatim, applied after (and so overriding) the
    fields above: HiGHS option names, SCIP parameter paths (``"limits/nodes"``),
    Gurobi parameter names, CPLEX dotted parameter paths (``"mip.tolerances.absmipgap"``)."""

    def __post_init__(self) -> None:
        tl = self.time_limit
        if tl is not None:
            if isinstance(tl, bool) or not isinstance(tl, (int, float)) or not tl > 0:
                raise ConfigError("time_limit", f"must be a number > 0 [s] or None, got {tl!r}")
            object.__setattr__(self, "time_limit", float(tl))
        gap = self.mip_rel_gap
        if isinstance(gap, bool) or not isinstance(gap, (int, float)) or not (0 <= gap < math.inf):
            raise ConfigError("mip_rel_gap", f"must be a finite number >= 0, got {gap!r}")
        object.__setattr__(self, "mip_rel_gap", float(gap))
        th = self.threads
        if isinstance(th, bool) or not isinstance(th, (int, np.integer)) or not \
                1 <= th <= MAX_THREADS:
            # A solver starts a thread (and its memory) per count: 10^9 is a killed process.
            raise ConfigError("threads", f"must be an integer in [1, {MAX_THREADS}], got {th!r}")
        object.__setattr__(self, "threads", int(th))
        check_bool_fields(self)
        if self.tuning not in TUNING_PROFILES:
            raise ConfigError("tuning", f"must be one of {', '.join(TUNING_PROFILES)}, "
                              f"got {self.tuning!r}")
        if not isinstance(self.extra, Mapping):
            raise ConfigError("extra", f"must be a mapping of option name to value, got {self.extra!r}")
        bad = [k for k in self.extra if not isinstance(k, str) or not k]
        if bad:
            raise ConfigError("extra", f"option names must be non-empty strings, got {bad!r}")
        # A private copy, read-only, so a caller mutating its dict cannot change a frozen options object.
        object.__setattr__(self, "extra", MappingProxyType(dict(self.extra)))
