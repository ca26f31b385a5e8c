"""MILP solver backends behind one interface, and a registry to pick them by name.

>>> from cmommt.solvers import get_backend, SolverOptions
>>> backend = get_backend("highs")(milp, SolverOptions(time_limit=1.0))  # doctest: +SKIP
>>> backend.set_row_bounds(rows, lower, upper)                            # doctest: +SKIP
>>> result = backend.solve()                                              # doctest: +SKIP

Each backend module registers its class with :func:`register_backend`; importing this
package imports them all, and the solver libraries themselves are imported only when
a backend is probed or built.
"""

from __future__ import annotations

import numpy as np

from cmommt.solvers.backends import (
    available_backends,
    get_backend,
    installed_backends,
    register_backend,
)
from cmommt.solvers.base import Backend
from cmommt.solvers.milp import MILP
from cmommt.solvers.options import TUNING_PROFILES, SolverOptions
from cmommt.solvers.results import SolveResult, Status
from cmommt.solvers.stdout import stdout_to_stderr

# Imported for their @register_backend side effect; the order is the listing order.
from cmommt.solvers import highs as _highs  # noqa: E402,F401  isort: skip
from cmommt.solvers import scip as _scip  # noqa: E402,F401  isort: skip
from cmommt.solvers import gurobi as _gurobi  # noqa: E402,F401  isort: skip
from cmommt.solvers import cplex as _cplex  # noqa: E402,F401  isort: skip

__all__ = [
    "DEFAULT_BACKEND",
    "TUNING_PROFILES",
    "Backend",
    "SolveResult",
    "SolverOptions",
    "Status",
    "available_backends",
    "get_backend",
    "installed_backends",
    "register_backend",
    "solve_milp",
    "stdout_to_stderr",
]

DEFAULT_BACKEND = "highs"


def solve_milp(milp: MILP, backend: str = DEFAULT_BACKEND, options: SolverOptions | None = None,
               mip_start: np.ndarray | None = None) -> SolveResult:
    """Build a backend for ``milp`` and solve it once.

    For repeated solves of one structure (MPC), keep a :class:`Backend` instead and
    update its bounds between solves.
    """
    opts = SolverOptions() if options is None else options
    return get_backend(backend)(milp, opts).solve(mip_start=mip_start)
