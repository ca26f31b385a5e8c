"""The MILP backend interface, its option and result types, and the backend registry.

A :class:`Backend` wraps one native solver model that is built once from a
:class:`~cmommt.solvers.milp.MILP` and then updated in place (bounds, objective) between
solves, which is what receding-horizon control needs: the same MILP structure is solved
every sample with new right-hand sides.

Concrete backends implement a handful of ``_native_*`` hooks; everything that must
behave the same for every solver (argument checks, option application and reset,
timing, objective evaluation, error capture, disambiguating "infeasible or unbounded")
lives here, once.
"""

from __future__ import annotations

import importlib
import math
import os
import sys
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from enum import Enum
from types import MappingProxyType
from typing import Any, ClassVar, TypeVar

import numpy as np

from cmommt.errors import ConfigError, UsageError
from cmommt.registry import Registry
from cmommt.validation import check_bool_fields
from cmommt.solvers.milp import MILP

__all__ = [
    "Backend",
    "SolveResult",
    "SolverOptions",
    "Status",
    "available_backends",
    "get_backend",
    "installed_backends",
    "register_backend",
    "stdout_to_stderr",
]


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
    """Solver threads, >= 1.  One by default: experiments run one worker per core."""
    verbose: bool = False
    """Show the solver log, on standard error (standard output is reserved for JSON)."""
    presolve: bool = True
    """Run the solver's presolve."""
    tuned: bool = False
    """Apply the backend's settings chosen by measurement on the CMOMMT models for the
    model's size (:meth:`Backend.tuned_params`; see ``docs/results/bench_solve.md``).  They
    change only how the solver searches, so an optimum stays one within the gap, but
    where several plans tie the solver may return another one."""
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
        if not isinstance(self.extra, Mapping):
            raise ConfigError("extra", f"must be a mapping of option name to value, got {self.extra!r}")
        bad = [k for k in self.extra if not isinstance(k, str) or not k]
        if bad:
            raise ConfigError("extra", f"option names must be non-empty strings, got {bad!r}")
        # A private copy, read-only, so a caller mutating its dict cannot change a frozen options object.
        object.__setattr__(self, "extra", MappingProxyType(dict(self.extra)))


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


# ----------------------------------------------------------------------------- stdout guard

_redirect_lock = threading.Lock()
_redirect_depth = 0
_redirect_saved_fd: int | None = None
_redirect_saved_stdout: Any = None


def _flush_c_stdio() -> None:
    # Native solvers write through C stdio; its buffer must be emptied while fd 1 still
    # points at stderr, or the text would come out on the real stdout later.
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError, TypeError):  # pragma: no cover - non-POSIX
        pass


@contextmanager
def stdout_to_stderr(active: bool = True) -> Iterator[None]:
    """Point file descriptor 1 at standard error for the duration of the block.

    Native solver libraries print with ``printf``, past ``sys.stdout``; the only
    reliable way to keep their text off standard output is at the descriptor level.
    ``sys.stdout`` is swapped for ``sys.stderr`` as well, because some Python bindings
    (gurobipy) print their log through it.  Nested and concurrent uses share one
    redirection.
    """
    global _redirect_depth, _redirect_saved_fd, _redirect_saved_stdout
    if not active:
        yield
        return
    with _redirect_lock:
        if _redirect_depth == 0:
            try:
                sys.stdout.flush()
            except (OSError, ValueError):
                pass
            try:
                _redirect_saved_fd = os.dup(1)
                os.dup2(2, 1)
            except OSError:  # no fd 1/2 (embedded interpreters): nothing to protect
                _redirect_saved_fd = None
            _redirect_saved_stdout = sys.stdout
            sys.stdout = sys.stderr
        _redirect_depth += 1
    try:
        yield
    finally:
        with _redirect_lock:
            _redirect_depth -= 1
            if _redirect_depth == 0:
                sys.stdout = _redirect_saved_stdout
                _redirect_saved_stdout = None
                if _redirect_saved_fd is not None:
                    _flush_c_stdio()
                    os.dup2(_redirect_saved_fd, 1)
                    os.close(_redirect_saved_fd)
                    _redirect_saved_fd = None


# ----------------------------------------------------------------------------- backend

def _index_array(idx: np.ndarray, size: int, what: str, unique: bool = True) -> np.ndarray:
    arr = np.asarray(idx)
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1 or (arr.size and not np.issubdtype(arr.dtype, np.integer)):
        raise ValueError(f"{what} indices must be a 1-D integer array, got dtype {arr.dtype}, shape {arr.shape}")
    arr = arr.astype(np.int64, copy=False)
    if arr.size and (arr.min() < 0 or arr.max() >= size):
        raise IndexError(f"{what} indices must lie in [0, {size}), got range [{arr.min()}, {arr.max()}]")
    # A count per index (all in [0, size) now) finds repeats without sorting.
    if unique and arr.size > 1 and np.bincount(arr).max() > 1:
        raise ValueError(f"{what} indices must not repeat")
    return arr


def _value_array(values: np.ndarray, size: int, what: str, allow_inf: bool) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise ValueError(f"{what} must have shape ({size},), got {arr.shape}")
    if np.isnan(arr).any() or (not allow_inf and not np.isfinite(arr).all()):
        raise ValueError(f"{what} must be {'non-NaN' if allow_inf else 'finite'}")
    return arr.copy()


class Backend(ABC):
    """A persistent native solver model for one MILP.

    The model is built once in ``__init__``; :meth:`set_col_bounds`,
    :meth:`set_row_bounds` and :meth:`set_objective` change it in place, and
    :meth:`solve` never raises for solver trouble (it returns ``Status.ERROR``).
    Bad options raise :class:`~cmommt.errors.ConfigError`; misuse of the update
    methods (wrong shapes, indices out of range) raises ``ValueError``/``IndexError``.

    Subclasses set the class attributes and implement the ``_native_*`` hooks.
    Infinite bounds reach the hooks as ``numpy.inf``; each backend maps them to its own
    infinity.
    """

    name: ClassVar[str]
    """Registry name: "highs", "scip", "gurobi", "cplex"."""
    supports_mip_start: ClassVar[bool]
    module_name: ClassVar[str]
    """Python module whose import :meth:`is_installed` probes."""
    pip_extra: ClassVar[str | None]
    """cmommt extra that installs the module (None: a core dependency)."""

    @classmethod
    def is_installed(cls) -> bool:
        """Whether the solver's Python module imports; never raises."""
        try:
            importlib.import_module(cls.module_name)
        except Exception:  # noqa: BLE001 - a broken install counts as missing
            return False
        return True

    @classmethod
    def install_hint(cls) -> str:
        """One sentence telling the user how to install this backend."""
        if cls.pip_extra is None:
            return f"reinstall cmommt (pip install cmommt) to get {cls.module_name}"
        return f"install it with: pip install 'cmommt[{cls.pip_extra}]'"

    def __init__(self, milp: MILP, options: SolverOptions = SolverOptions()) -> None:
        if not isinstance(milp, MILP):
            raise TypeError(f"milp must be a cmommt.solvers.milp.MILP, got {type(milp).__name__}")
        if not isinstance(options, SolverOptions):
            raise TypeError(f"options must be SolverOptions, got {type(options).__name__}")
        if not type(self).is_installed():
            raise UsageError(f"backend '{self.name}' needs {self.module_name}, which is not installed; "
                             f"{self.install_hint()}")
        self.options = options
        self._A_keys: np.ndarray | None = None
        self._mirror(milp)
        self._param_defaults: dict[str, Any] = {}
        self._param_current: dict[str, Any] = {}
        self._last_verbose = False
        with stdout_to_stderr():
            try:
                self._native_build()
            except Exception as exc:  # noqa: BLE001 - reported as Status.ERROR by solve()
                self._broken = f"{self.name}: building the model failed: {_describe(exc)}"
                return
            # Applied now so bad options fail at construction; with fd 1 redirected since
            # some solvers echo parameter changes once their log is on.
            self._apply_options(options)
            self._last_verbose = options.verbose

    def _mirror(self, milp: MILP) -> None:
        """Take ``milp`` as the session's model and mirror its data.

        The objective of a returned x and the trivially-infeasible check are computed from
        the mirrors, identically for every solver.
        """
        self.milp = milp
        self._c = milp.c.copy()
        self._col_lower = milp.col_lower.copy()
        self._col_upper = milp.col_upper.copy()
        self._row_lower = milp.row_lower.copy()
        self._row_upper = milp.row_upper.copy()
        self._A = milp.A.tocsr(copy=True)
        self._A.sort_indices()
        self._A_keys = None  # row * n + col of each stored entry, on demand
        self._broken = ""

    # ------------------------------------------------------------------ lifetime
    def reload(self, milp: MILP) -> None:
        """Replace the session's model by ``milp`` (of any size), keeping the options.

        For models whose structure changes from call to call (a compact model per call,
        :mod:`cmommt.solvers.compact`).  A model the solver refuses (a size-limited licence)
        makes later solves return ``Status.ERROR`` until a reload succeeds; a closed session
        stays closed.
        """
        if not isinstance(milp, MILP):
            raise TypeError(f"milp must be a cmommt.solvers.milp.MILP, got {type(milp).__name__}")
        if self._broken.endswith("session is closed"):
            return
        self._mirror(milp)
        with stdout_to_stderr():
            try:
                keeps_params = self._native_reload()
            except Exception as exc:  # noqa: BLE001 - reported as Status.ERROR by solve()
                self._broken = f"{self.name}: building the model failed: {_describe(exc)}"
                return
            if not keeps_params:
                self._param_current.clear()
            self._apply_options(self.options)

    def close(self) -> None:
        """Release the native model; later solves return ``Status.ERROR``.  Idempotent."""
        if self._broken.endswith("session is closed"):
            return
        self._broken = f"{self.name}: the session is closed"
        try:
            self._native_close()
        except Exception:  # noqa: BLE001 - releasing a broken native model must not raise
            pass

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ public updates
    @property
    def num_cols(self) -> int:
        return self.milp.num_cols

    @property
    def num_rows(self) -> int:
        return self.milp.num_rows

    def set_col_bounds(self, idx: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        """Change the bounds of columns ``idx`` in place (scalars broadcast)."""
        idx = _index_array(idx, self.num_cols, "column")
        lower = _value_array(lower, idx.size, "lower", allow_inf=True)
        upper = _value_array(upper, idx.size, "upper", allow_inf=True)
        self._col_lower[idx] = lower
        self._col_upper[idx] = upper
        if idx.size:
            self._guarded(self._native_set_col_bounds, idx, lower, upper)

    def set_row_bounds(self, idx: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        """Change the activity bounds of rows ``idx`` in place (scalars broadcast)."""
        idx = _index_array(idx, self.num_rows, "row")
        lower = _value_array(lower, idx.size, "lower", allow_inf=True)
        upper = _value_array(upper, idx.size, "upper", allow_inf=True)
        self._row_lower[idx] = lower
        self._row_upper[idx] = upper
        if idx.size:
            self._guarded(self._native_set_row_bounds, idx, lower, upper)

    def set_objective(self, idx: np.ndarray, coeffs: np.ndarray) -> None:
        """Change the objective coefficients of columns ``idx`` in place."""
        idx = _index_array(idx, self.num_cols, "column")
        coeffs = _value_array(coeffs, idx.size, "coeffs", allow_inf=False)
        self._c[idx] = coeffs
        if idx.size:
            self._guarded(self._native_set_objective, idx, coeffs)

    def set_coefficients(self, rows: np.ndarray, cols: np.ndarray, values: np.ndarray) -> None:
        """Change entries ``A[rows[i], cols[i]] = values[i]`` of the constraint matrix in place.

        Only entries of the matrix's sparsity pattern can change (the structure of a session
        is fixed when it is built); a value of 0 is allowed and keeps the entry.

        Raises
        ------
        ValueError
            On an entry outside the pattern, a repeated entry, or non-finite values.
        """
        rows = _index_array(rows, self.num_rows, "row", unique=False)
        cols = _index_array(cols, self.num_cols, "column", unique=False)
        if rows.size != cols.size:
            raise ValueError(f"rows and cols must have the same length, got {rows.size} and {cols.size}")
        values = _value_array(values, rows.size, "values", allow_inf=False)
        if not rows.size:
            return
        A = self._A
        if self._A_keys is None:
            entry_rows = np.repeat(np.arange(A.shape[0], dtype=np.int64), np.diff(A.indptr))
            self._A_keys = entry_rows * A.shape[1] + A.indices
        keys = rows * A.shape[1] + cols
        pos = np.minimum(np.searchsorted(self._A_keys, keys), self._A_keys.size - 1)
        missing = self._A_keys[pos] != keys
        if missing.any():
            k = int(np.flatnonzero(missing)[0])
            raise ValueError(f"entry ({rows[k]}, {cols[k]}) is not in the matrix's sparsity pattern")
        if np.unique(keys).size != keys.size:
            raise ValueError("coefficient entries must not repeat")
        A.data[pos] = values
        self._guarded(self._native_set_coefficients, rows, cols, values)

    @property
    def matrix(self) -> Any:
        """The current constraint matrix (CSR, after :meth:`set_coefficients`); read-only."""
        return self._A

    def tuned_params(self) -> Mapping[str, Any]:
        """Native settings that :attr:`SolverOptions.tuned` applies for this model (default: none).

        Backends override this with the settings their benchmark measurement chose, as a
        function of the model's size; ``extra`` still overrides them.
        """
        return {}

    def _guarded(self, fn: Any, *args: Any) -> None:
        # Native failures while updating leave the model in an unknown state; solve()
        # reports it instead of raising here, per the "solver trouble is a status" rule.
        if self._broken:
            return
        try:
            fn(*args)
        except Exception as exc:  # noqa: BLE001
            self._broken = f"{self.name}: updating the model failed: {_describe(exc)}"

    # ------------------------------------------------------------------ solve
    def solve(self, mip_start: np.ndarray | None = None,
              options: SolverOptions | None = None) -> SolveResult:
        """Solve the current model.

        Parameters
        ----------
        mip_start : (n,) array, optional
            A full assignment handed to the solver as a starting incumbent; solvers
            ignore it if it is infeasible.  Used for this call only.
        options : SolverOptions, optional
            Options for this call; the constructor's options when omitted.

        Returns
        -------
        SolveResult
            Never raises for solver failures; those give ``Status.ERROR``.
        """
        opts = self.options if options is None else options
        if not isinstance(opts, SolverOptions):
            raise TypeError(f"options must be SolverOptions, got {type(opts).__name__}")
        start = None
        if mip_start is not None:
            start = np.asarray(mip_start, dtype=float).reshape(-1)
            if start.shape != (self.num_cols,) or not np.isfinite(start).all():
                raise ValueError(f"mip_start must be a finite array of length {self.num_cols}")
        t0 = time.perf_counter()
        if self._broken:
            return self._result(NativeOutcome(Status.ERROR, message=self._broken), t0)
        trivial = self._bound_conflict()
        if trivial:
            return self._result(NativeOutcome(Status.INFEASIBLE, message=trivial), t0)
        with stdout_to_stderr(opts.verbose or self._last_verbose):
            self._apply_options(opts)
            self._last_verbose = opts.verbose
            out = self._run(start, opts)
            if out.inf_or_unbd:
                out = self._resolve_inf_or_unbd(opts, t0)
        return self._result(out, t0)

    def _run(self, start: np.ndarray | None, opts: SolverOptions) -> NativeOutcome:
        try:
            return self._native_solve(start, opts)
        except Exception as exc:  # noqa: BLE001 - solver trouble is a status, not an exception
            return NativeOutcome(Status.ERROR, message=self._error_message(exc))

    def _resolve_inf_or_unbd(self, opts: SolverOptions, t0: float) -> NativeOutcome:
        # Solvers' presolve often proves only "infeasible or unbounded".  A solve with a
        # zero objective tells the two apart: any feasible point means unbounded.
        all_cols = np.arange(self.num_cols)
        probe_opts = opts
        if opts.time_limit is not None:
            left = opts.time_limit - (time.perf_counter() - t0)
            if left <= 0:
                return NativeOutcome(Status.TIME_LIMIT, message="infeasible or unbounded; no time left to tell which")
            probe_opts = replace(opts, time_limit=left)
        saved = self._c.copy()
        try:
            self._native_set_objective(all_cols, np.zeros(self.num_cols))
            self._apply_options(probe_opts)
            probe = self._run(None, probe_opts)
        finally:
            try:
                self._native_set_objective(all_cols, saved)
                self._apply_options(opts)
            except Exception as exc:  # noqa: BLE001
                self._broken = f"{self.name}: restoring the objective failed: {_describe(exc)}"
        if probe.x is not None:
            return NativeOutcome(Status.UNBOUNDED, node_count=probe.node_count,
                                 message="unbounded (feasible, and the solver reported infeasible-or-unbounded)")
        if probe.status is Status.INFEASIBLE and not probe.inf_or_unbd:
            return NativeOutcome(Status.INFEASIBLE, node_count=probe.node_count, message=probe.message)
        if probe.status is Status.TIME_LIMIT:
            return NativeOutcome(Status.TIME_LIMIT, message="infeasible or unbounded; time limit hit telling which")
        return NativeOutcome(Status.ERROR, message=f"infeasible or unbounded, undetermined: {probe.message}")

    def _bound_conflict(self) -> str:
        for what, lo, up in (("column", self._col_lower, self._col_upper),
                             ("row", self._row_lower, self._row_upper)):
            bad = np.flatnonzero(lo > up)
            if bad.size:
                return f"{what} {int(bad[0])} has lower bound {lo[bad[0]]} > upper bound {up[bad[0]]}"
        return ""

    def _result(self, out: NativeOutcome, t0: float) -> SolveResult:
        x = out.x
        keep_x = x is not None and out.status in (Status.OPTIMAL, Status.TIME_LIMIT)
        x = np.asarray(x, dtype=float) + 0.0 if keep_x else None  # + 0.0: a fresh copy, and no -0.0
        gap = out.mip_gap
        if gap is not None and not math.isfinite(gap):
            gap = None
        return SolveResult(
            status=out.status,
            objective=float(self._c @ x + self.milp.offset) if x is not None else None,
            x=x,
            mip_gap=gap,
            solve_time=time.perf_counter() - t0,
            node_count=out.node_count,
            backend=self.name,
            message=out.message,
        )

    # ------------------------------------------------------------------ options
    def _apply_options(self, opts: SolverOptions) -> None:
        """Set every native parameter ``opts`` implies and reset ones it no longer sets."""
        wanted = dict(self._native_params(opts))
        if opts.tuned:
            wanted.update(self.tuned_params())
        standard = set(wanted)
        wanted.update(opts.extra)
        for key in [k for k in self._param_current if k not in wanted]:
            self._set_param_checked(key, self._param_defaults[key], standard=False)
            del self._param_current[key]
        for key, value in wanted.items():
            if key in self._param_current and _same(self._param_current[key], value):
                continue  # repeated solves with unchanged options cost nothing here
            if key not in self._param_defaults:
                self._param_defaults[key] = self._get_param_checked(key, standard=key in standard)
            self._set_param_checked(key, value, standard=key in standard)
            self._param_current[key] = value

    def _get_param_checked(self, key: str, standard: bool) -> Any:
        try:
            return self._native_get_param(key)
        except ConfigError:
            raise
        except Exception as exc:  # noqa: BLE001
            raise ConfigError(self._param_field(key, standard),
                              f"not a {self.name} option ({_describe(exc)})") from None

    def _set_param_checked(self, key: str, value: Any, standard: bool) -> None:
        try:
            self._native_set_param(key, value)
        except ConfigError:
            raise
        except Exception as exc:  # noqa: BLE001
            raise ConfigError(self._param_field(key, standard),
                              f"{self.name} rejected value {value!r} ({_describe(exc)})") from None

    @staticmethod
    def _param_field(key: str, standard: bool) -> str:
        return f"solver option {key!r}" if standard else f"extra[{key!r}]"

    def _error_message(self, exc: BaseException) -> str:
        """Message for a native exception during solve; backends add license hints."""
        return f"{self.name}: {_describe(exc)}"

    # ------------------------------------------------------------------ backend hooks
    @abstractmethod
    def _native_build(self) -> None:
        """Create the native model from ``self.milp`` (bulk-loaded), once."""

    @abstractmethod
    def _native_set_col_bounds(self, idx: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None: ...

    @abstractmethod
    def _native_set_row_bounds(self, idx: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None: ...

    @abstractmethod
    def _native_set_objective(self, idx: np.ndarray, coeffs: np.ndarray) -> None: ...

    @abstractmethod
    def _native_set_coefficients(self, rows: np.ndarray, cols: np.ndarray, values: np.ndarray) -> None:
        """Change existing matrix entries (arguments checked; entries in the pattern)."""

    @abstractmethod
    def _native_params(self, opts: SolverOptions) -> Mapping[str, Any]:
        """Native parameter names and values implementing the standard option fields."""

    @abstractmethod
    def _native_get_param(self, key: str) -> Any: ...

    @abstractmethod
    def _native_set_param(self, key: str, value: Any) -> None: ...

    def _native_close(self) -> None:
        """Free the native model (default: nothing; garbage collection frees it)."""

    def _native_reload(self) -> bool:
        """Replace the native model by ``self.milp``; True if the parameters set on the old
        model still hold.  Default: close it and build a new one (parameters lost)."""
        self._native_close()
        self._native_build()
        return False

    @abstractmethod
    def _native_solve(self, mip_start: np.ndarray | None, opts: SolverOptions) -> NativeOutcome:
        """Run the solver (options already applied) and read back the outcome."""


def _same(a: Any, b: Any) -> bool:
    try:
        return type(a) is type(b) and bool(a == b)
    except Exception:  # noqa: BLE001 - uncomparable values are simply re-applied
        return False


def _describe(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


# ----------------------------------------------------------------------------- registry

BACKENDS: Registry[type[Backend]] = Registry("backend")
B = TypeVar("B", bound=type[Backend])


def register_backend(cls: B) -> B:
    """Class decorator adding a :class:`Backend` subclass to the registry under ``cls.name``."""
    if not (isinstance(cls, type) and issubclass(cls, Backend)):
        raise TypeError(f"register_backend expects a Backend subclass, got {cls!r}")
    BACKENDS.add(getattr(cls, "name", None), cls)  # type: ignore[arg-type]
    return cls


def available_backends() -> list[str]:
    """Names of all registered backends, installed or not, in registration order."""
    return BACKENDS.names()


def installed_backends() -> list[str]:
    """Names of the registered backends whose solver module imports."""
    return [name for name in BACKENDS.names() if BACKENDS.get(name).is_installed()]


def get_backend(name: str) -> type[Backend]:
    """The backend class registered as ``name``.

    Raises
    ------
    ConfigError
        (a :class:`~cmommt.errors.UsageError`) for an unknown name, listing the known ones.
    UsageError
        When the backend is registered but its solver is not installed.
    """
    cls = BACKENDS.get(name)
    if not cls.is_installed():
        raise UsageError(f"backend '{name}' is registered but {cls.module_name} is not installed; "
                         f"{cls.install_hint()}")
    return cls
