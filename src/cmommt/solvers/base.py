"""The MILP backend interface, its option and result types, and the backend registry.

A :class:`Backend` wraps one native solver model that is built once from a
:class:`~cmommt.solvers.milp.MILP` and then updated in place (bounds, objective) between
solves, which is what receding-horizon control needs: the same MILP structure is solved
every sample with new right-hand sides.

Concrete backends implement a handful of ``_native_*`` hooks; everything that must
behave the same for every solver (argument checks, option application and reset,
timing, objective evaluation, error capture, disambiguating "infeasible or unbounded")
lives here, once.

The option, result, stdout and registry parts live in :mod:`.options`,
:mod:`.results`, :mod:`.stdout` and :mod:`.backends`."""

from __future__ import annotations

import importlib
import math
import time
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import replace
from typing import Any, ClassVar

import numpy as np

from cmommt.errors import ConfigError, UsageError
from cmommt.solvers.milp import MILP
from cmommt.solvers.options import SolverOptions
from cmommt.solvers.results import NativeOutcome, SolveResult, Status
from cmommt.solvers.stdout import stdout_to_stderr

__all__ = ["Backend"]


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
        """Whether the solver's Python module is installed (and imports).

        False only when the module itself (or its package) is missing.  A module that is
        there but fails to import -- a missing shared library, a dependency's
        ImportError, any other exception -- is a broken install, not an absent one:
        :class:`~cmommt.errors.UsageError` naming the backend, so that tests and
        experiments fail loudly instead of skipping the backend.
        """
        try:
            importlib.import_module(cls.module_name)
        except ImportError as exc:
            top = cls.module_name.split(".")
            missing = isinstance(exc, ModuleNotFoundError) and exc.name is not None \
                and exc.name in {".".join(top[:i]) for i in range(1, len(top) + 1)}
            if missing:
                return False
            raise cls._broken_install(exc) from exc
        except Exception as exc:  # noqa: BLE001 - any failure of the import is reported
            raise cls._broken_install(exc) from exc
        return True

    @classmethod
    def _broken_install(cls, exc: BaseException) -> UsageError:
        return UsageError(f"backend '{cls.name}': {cls.module_name} is installed but does "
                          f"not import ({_describe(exc)}); {cls.install_hint()}")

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

    def tuned_params(self, profile: str = "general") -> Mapping[str, Any]:
        """Native settings that :attr:`SolverOptions.tuned` applies (default: none).

        Backends override this with the settings their benchmark measurement chose for
        ``profile``, one of :data:`TUNING_PROFILES`; ``extra`` still overrides them.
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
            wanted.update(self.tuned_params(opts.tuning))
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
