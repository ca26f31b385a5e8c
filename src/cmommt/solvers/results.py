"""What a solve reports: the common status, the result, and a backend hook's raw outcome."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

__all__ = ["NativeOutcome", "SolveResult", "Status"]


class Status(str, Enum):
    """Outcome of one solve, common to all backends."""

    OPTIMAL = "optimal"
    """Optimal within the requested ``mip_rel_gap``."""
    TIME_LIMIT = "time_limit"
    """Stopped at a limit (time, or a node/solution limit set through ``extra``);
    ``x`` holds the incumbent if one was found."""
    INFEASIBLE = "infeasible"
    UNBOUNDED = "unbounded"
    ERROR = "error"
    """The solver failed (including size-limited licenses); see ``message``."""


@dataclass(frozen=True, eq=False)
class SolveResult:
    """What one :meth:`Backend.solve` call found."""

    status: Status
    objective: float | None
    """``c @ x + offset`` of the returned ``x`` (current objective); None without ``x``."""
    x: np.ndarray | None
    """Best solution found; also set on TIME_LIMIT when an incumbent exists."""
    mip_gap: float | None
    """Relative gap reported by the solver; 0 for a solved LP, None when unknown."""
    solve_time: float
    """[s] Wall time of the ``solve`` call only (not model construction)."""
    node_count: int | None
    """Branch-and-bound nodes, None when the solver does not report them (LPs)."""
    backend: str
    message: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", Status(self.status))
        if self.x is not None:
            object.__setattr__(self, "x", np.asarray(self.x, dtype=float))

    @property
    def has_solution(self) -> bool:
        """True when ``x`` holds a (feasible) solution."""
        return self.x is not None


@dataclass(frozen=True)
class NativeOutcome:
    """What a backend's ``_native_solve`` reports; :meth:`Backend.solve` completes it.

    ``inf_or_unbd`` marks the solver answer "infeasible or unbounded", which the base
    class resolves with a zero-objective feasibility solve.
    """

    status: Status
    x: np.ndarray | None = None
    mip_gap: float | None = None
    node_count: int | None = None
    message: str = ""
    inf_or_unbd: bool = False
