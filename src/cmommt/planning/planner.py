"""Model bank, solver sessions and the one planning call (see :mod:`cmommt.planning`)."""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum

import numpy as np

from cmommt.mld.cmommt_model import (
    CmommtMILPModel,
    CmommtModelParams,
    CmommtPlan,
    Formulation,
    TargetWeights,
)
from cmommt.mld.cmommt_model.update import StateUpdate
from cmommt.planning.strategy import SolveStrategy
from cmommt.solvers import (
    DEFAULT_BACKEND,
    Backend,
    SolveResult,
    SolverOptions,
    Status,
    get_backend,
)
from cmommt.solvers.compact import MILPImage

__all__ = ["ModelBank", "PlanOutcome", "PlanStage", "Planner"]

BankKey = tuple[int, int, int, CmommtModelParams, Formulation]


@functools.lru_cache(maxsize=64)
def _with_call_big_m(formulation: Formulation) -> Formulation:
    """``formulation`` with ``call_big_m`` on (cached: validating one is not free)."""
    return dataclasses.replace(formulation, call_big_m=True)


@functools.lru_cache(maxsize=64)
def _built_model(key: BankKey) -> CmommtMILPModel:
    """The model of ``key``, built once per process and shared by every bank.

    A model is never changed after its construction (sessions copy what they change), and
    building one costs tens of milliseconds: a sweep that runs controller after controller
    in one process should not rebuild the same models for each run.  Its MILP arrays are
    made read-only so that no caller can change what the others share.
    """
    model = CmommtMILPModel(*key)
    milp = model.milp
    for arr in (milp.c, milp.col_lower, milp.col_upper, milp.row_lower, milp.row_upper,
                milp.integrality):
        arr.flags.writeable = False
    return model


class ModelBank:
    """Models and live solver sessions keyed by ``(n_R, n_T, N, params, formulation)``.

    The seed sets up one MLD model per subsystem size offline (section 4); here each is
    built on first use and then reused, with its backend session, by every later call
    (with ``compact_model``: with its compact session, rebuilt per call).
    Use it as a context manager, or call :meth:`close`, to release the sessions.

    Parameters
    ----------
    backend : str
        Name for :func:`cmommt.solvers.get_backend`; checked at construction.
    options : SolverOptions, optional
        Options every session is created with; ``SolverOptions()`` by default.

    Attributes
    ----------
    build_count : int
        Models this bank has taken so far (a reuse does not count); each is built once per
        process and shared with the other banks.
    session_count : int
        Backend sessions created so far.
    """

    def __init__(self, backend: str = DEFAULT_BACKEND, options: SolverOptions | None = None) -> None:
        self.backend = backend
        self.backend_cls: type[Backend] = get_backend(backend)
        self.options = SolverOptions() if options is None else options
        self.build_count = 0
        self.session_count = 0
        self._models: dict[BankKey, CmommtMILPModel] = {}
        self._sessions: dict[tuple[BankKey, str], Backend] = {}
        self._images: dict[BankKey, MILPImage] = {}
        self._compact_sessions: dict[BankKey, Backend] = {}

    @staticmethod
    def _key(n_robots: int, n_targets: int, horizon: int, params: CmommtModelParams | None,
             formulation: Formulation | None) -> BankKey:
        return (int(n_robots), int(n_targets), int(horizon),
                CmommtModelParams() if params is None else params,
                Formulation() if formulation is None else formulation)

    def model(self, n_robots: int, n_targets: int, horizon: int,
              params: CmommtModelParams | None = None,
              formulation: Formulation | None = None) -> CmommtMILPModel:
        """The model of that size, built on first request."""
        key = self._key(n_robots, n_targets, horizon, params, formulation)
        model = self._models.get(key)
        if model is None:
            model = _built_model(key)
            self._models[key] = model
            self.build_count += 1
        return model

    def session(self, n_robots: int, n_targets: int, horizon: int,
                params: CmommtModelParams | None = None,
                formulation: Formulation | None = None, *,
                relaxed: bool = False) -> tuple[CmommtMILPModel, Backend]:
        """``(model, live backend session)``, both created on first request.

        With ``relaxed`` the session holds the model's LP relaxation (every integrality
        dropped), a session of its own next to the MILP's.
        """
        return self._session(n_robots, n_targets, horizon, params, formulation,
                             "relaxed" if relaxed else "milp")

    def pattern_session(self, n_robots: int, n_targets: int, horizon: int,
                        params: CmommtModelParams | None = None,
                        formulation: Formulation | None = None
                        ) -> tuple[CmommtMILPModel, Backend]:
        """``(model, LP session)`` for calls that fix ``b`` to a guessed pattern
        (``lp_first``): the LP relaxation again, in a session of its own, because every
        call there overwrites the bounds of all ``b``."""
        return self._session(n_robots, n_targets, horizon, params, formulation, "pattern")

    def drop_session(self, n_robots: int, n_targets: int, horizon: int,
                     params: CmommtModelParams | None = None,
                     formulation: Formulation | None = None
                     ) -> tuple[CmommtMILPModel, Backend]:
        """``(model, LP session)`` of the drop bound (``drop_bound``): the same model with
        ``call_big_m`` on, as its LP relaxation with the row of
        :meth:`~cmommt.mld.cmommt_model.CmommtMILPModel.drop_bound_milp`."""
        tight = _with_call_big_m(Formulation() if formulation is None else formulation)
        return self._session(n_robots, n_targets, horizon, params, tight, "drop")

    def _session(self, n_robots: int, n_targets: int, horizon: int,
                 params: CmommtModelParams | None, formulation: Formulation | None, kind: str
                 ) -> tuple[CmommtMILPModel, Backend]:
        key = self._key(n_robots, n_targets, horizon, params, formulation)
        model = self.model(*key)
        session = self._sessions.get((key, kind))
        if session is None:
            milp = model.milp
            if kind == "drop":
                milp = model.drop_bound_milp()
            elif kind != "milp":
                milp = dataclasses.replace(milp, integrality=np.zeros(milp.num_cols, np.int8))
            session = self.backend_cls(milp, self.options)
            self._sessions[(key, kind)] = session
            self.session_count += 1
        return model, session

    def compact_session(self, n_robots: int, n_targets: int, horizon: int,
                        params: CmommtModelParams | None = None,
                        formulation: Formulation | None = None
                        ) -> tuple[CmommtMILPModel, MILPImage, Backend]:
        """``(model, image, session)`` for ``compact_model`` calls, created on first request.

        The image (:class:`~cmommt.solvers.compact.MILPImage`) takes the call's state; the
        session is built from the full model and reloaded with each call's compact model.
        """
        key = self._key(n_robots, n_targets, horizon, params, formulation)
        model = self.model(*key)
        image = self._images.get(key)
        if image is None:
            image = self._images[key] = MILPImage(model.milp)
        session = self._compact_sessions.get(key)
        if session is None:
            session = self.backend_cls(model.milp, self.options)
            self._compact_sessions[key] = session
            self.session_count += 1
        return model, image, session

    def close(self) -> None:
        """Close every session (models stay; a later call opens new sessions)."""
        for session in [*self._sessions.values(), *self._compact_sessions.values()]:
            session.close()
        self._sessions.clear()
        self._compact_sessions.clear()

    def __enter__(self) -> ModelBank:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __len__(self) -> int:
        return len(self._models)


class PlanStage(str, Enum):
    """Where a planning call failed."""

    BUILD = "build"
    """Building the model or opening its session (sizes, parameters, backend)."""
    STATE = "state"
    """Writing the measured state (shapes, non-finite values, outside the model domain)."""
    SOLVE = "solve"
    """The solve or the decoding of its answer."""


@dataclass(frozen=True, eq=False)
class PlanOutcome:
    """Result of one planning call.

    Attributes
    ----------
    status : Status
        The solver's status; ``Status.ERROR`` when the call failed before or during the
        solve (then ``failed_stage`` and ``error`` say where and why).
    plan : CmommtPlan or None
        The decoded plan; None without a solution vector.
    solve_time : float
        [s] Writing the state plus solving (the one-time build is not included).
    build_time : float
        [s] Model build and session creation of this call; 0 when both were cached.
    result : SolveResult or None
        The backend's full answer (objective, gap, nodes); None when no solve ran.
    message : str
        The solver's message, or the error's.
    failed_stage : PlanStage or None
    error : Exception or None
    start_used : bool
        Whether a warm start was handed to the solver.
    lp_time : float or None
        [s] With ``floor=True``: writing the state plus solving the LP relaxation of the same
        model and state (the floor a branch-and-bound call builds on); else None.
    lp_bound : float or None
        With ``floor=True``: the optimum of that LP relaxation, a lower bound of the MILP's.
    certified : bool
        With ``lp_first``: the answer is the LP at the guessed observation pattern, proved
        optimal by the model's bound, and no MILP was solved.
    """

    status: Status
    plan: CmommtPlan | None
    solve_time: float
    build_time: float = 0.0
    result: SolveResult | None = None
    message: str = ""
    failed_stage: PlanStage | None = None
    error: Exception | None = None
    start_used: bool = False
    lp_time: float | None = None
    lp_bound: float | None = None
    certified: bool = False

    @property
    def inputs(self) -> np.ndarray | None:
        """``(n_R, N, 2)`` planned accelerations, or None without a plan."""
        return None if self.plan is None else self.plan.inputs


class Planner:
    """One timed planning call over a :class:`ModelBank`.

    Parameters
    ----------
    strategy : SolveStrategy or str, optional
        How every call is solved unless it passes its own (a backend name: the default
        strategy on that backend); the seed's plain way by default.  The bank's sessions
        are opened on its backend and with its options.
    """

    def __init__(self, strategy: SolveStrategy | str | None = None) -> None:
        if strategy is None:
            strategy = SolveStrategy()
        elif isinstance(strategy, str):
            strategy = SolveStrategy(backend=strategy)
        self.strategy = strategy
        self.bank = ModelBank(strategy.backend, strategy.options)

    @property
    def options(self) -> SolverOptions:
        """The options of the planner's strategy."""
        return self.strategy.options

    def plan(self, robots: np.ndarray, targets: np.ndarray, horizon: int,
             params: CmommtModelParams | None = None, strategy: SolveStrategy | None = None,
             *, weights: TargetWeights | None = None,
             previous_inputs: np.ndarray | None = None,
             mip_start: np.ndarray | None = None, floor: bool = False) -> PlanOutcome:
        """Write the measured states, solve and decode; never raises.

        Parameters
        ----------
        robots, targets : (n_R, 4), (n_T, 4) arrays
            Measured states ``(x, y, v_x, v_y)``; the model of their size is used.
        horizon : int
            Prediction horizon ``N``.
        params : CmommtModelParams, optional
            What the model means (the seed's by default).
        strategy : SolveStrategy, optional
            How to solve it; the planner's by default.  Its backend must be the planner's.
        weights : TargetWeights, optional
            Per-call weights of the target terms; only for a model with
            ``params.target_weights`` on, which writes all ones when none are given.
        previous_inputs : (n_R, N, 2) array, optional
            For ``strategy.warm_start``: the inputs the call one step earlier planned for
            these robots, row by row (a row of NaN for a robot it did not plan for).
        mip_start : array, optional
            A full MILP vector handed to the solver as a starting incumbent.
        floor : bool
            Also solve the LP relaxation of the same model and state (untimed in
            ``solve_time``) and report its time and bound (``lp_time``, ``lp_bound``).

        Notes
        -----
        The strategy's flags act as follows.

        ``warm_start``
            Hand the solver a start built without a solve
            (:meth:`~cmommt.mld.cmommt_model.CmommtMILPModel.warm_start`): the previous plan
            shifted by one step with a braking step at its end, else every robot braking.
            Building it counts in ``solve_time``; ignored with ``mip_start`` or a backend
            without MIP starts.
        ``lp_first``
            For a one-robot model, first solve the LP with every ``b`` fixed to the model's
            guessed pattern (:meth:`~cmommt.mld.cmommt_model.CmommtMILPModel.guess_pattern`)
            and return it when its value lies below the model's bound for every other
            pattern (``certified``): an optimum of the MILP, found without branch and bound,
            though not necessarily the optimum the MILP solver would return in a tie.
            Otherwise the MILP is solved as usual, within what is left of the time limit;
            ``solve_time`` includes both.  Ignored with ``mip_start``, ``warm_start``,
            ``floor``, ``compact_model``, or where the model's certificate does not apply.
        ``drop_bound``
            With ``lp_first``, where the model's bound does not certify the LP: solve one
            more LP, the drop bound (:meth:`ModelBank.drop_session`: the relaxation with
            per-call big-Ms and at least one pair of the guess dropped), and return the LP
            when its value lies below that bound; only then the MILP.  ``solve_time``
            includes every solve.
        ``formulation.compact_model``
            The call writes into the model's :class:`~cmommt.solvers.compact.MILPImage`
            instead of a live session, and the compact MILP of this call is solved in the
            model's compact session, rebuilt from it (:meth:`ModelBank.compact_session`);
            the answer is in the full model's columns, and ``solve_time`` includes the
            compaction and the rebuild.
        """
        stage = PlanStage.BUILD
        t_build = time.perf_counter()
        t0 = t_build
        build_time = 0.0
        how = self.strategy if strategy is None else strategy
        opts, form, warm_start = how.options, how.formulation, how.warm_start
        size = (len(robots), len(targets), horizon)
        try:
            if how.backend != self.bank.backend:
                raise ValueError(f"the strategy's backend {how.backend!r} is not the "
                                 f"planner's ({self.bank.backend!r})")
            builds, sessions = self.bank.build_count, self.bank.session_count
            image: MILPImage | None = None
            if form.compact_model:
                model, image, session = self.bank.compact_session(*size, params, form)
            else:
                model, session = self.bank.session(*size, params, form)
            guessing = how.lp_first and mip_start is None and not warm_start \
                and image is None and not floor and len(robots) == 1
            fixed_session = self.bank.pattern_session(*size, params, form)[1] if guessing \
                else None
            drop = functools.partial(self.bank.drop_session, *size, params, form) \
                if guessing and how.drop_bound else None
            t0 = time.perf_counter()
            if self.bank.build_count > builds or self.bank.session_count > sessions:
                build_time = t0 - t_build
            stage = PlanStage.STATE
            update = model.state_update(robots, targets)
            if fixed_session is not None:
                stage = PlanStage.SOLVE
                fixed = _certified_lp(model, fixed_session, update, weights, opts,
                                      drop, robots, targets)
                if fixed is not None and fixed.x is not None:
                    return PlanOutcome(fixed.status, model.decode(fixed.x),
                                       time.perf_counter() - t0, build_time, fixed,
                                       fixed.message, certified=True)
                opts = _remaining(opts, t0)
            stage = PlanStage.STATE
            target = session if image is None else image
            update.write(target)
            if weights is not None or model.params.target_weights:
                model.write_weights(target, weights)
            if mip_start is None and warm_start and session.supports_mip_start:
                mip_start = model.warm_start(robots, targets, previous_inputs)
            stage = PlanStage.SOLVE
            if image is None:
                result = session.solve(mip_start=mip_start, options=opts)
            else:
                result = _solve_compact(session, image, mip_start, opts)
            elapsed = time.perf_counter() - t0
            plan = model.decode(result.x) if result.x is not None else None
            lp_time = lp_bound = None
            if floor:
                _, relaxed = self.bank.session(*size, params, form, relaxed=True)
                t1 = time.perf_counter()
                model.state_update(robots, targets).write(relaxed)  # timed as a call is
                if weights is not None or model.params.target_weights:
                    model.write_weights(relaxed, weights)
                lp = relaxed.solve(options=opts)
                lp_time = time.perf_counter() - t1
                lp_bound = lp.objective
        except Exception as exc:  # noqa: BLE001 - a planning fault is an outcome, not a crash
            return PlanOutcome(Status.ERROR, None, time.perf_counter() - t0, build_time,
                               message=f"{type(exc).__name__}: {exc}", failed_stage=stage,
                               error=exc)
        return PlanOutcome(result.status, plan, elapsed, build_time, result, result.message,
                           start_used=mip_start is not None, lp_time=lp_time, lp_bound=lp_bound)

    def close(self) -> None:
        """Close every solver session of the bank."""
        self.bank.close()

    def __enter__(self) -> Planner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _remaining(opts: SolverOptions, t0: float) -> SolverOptions:
    """``opts`` with its time limit cut to what is left of it since ``t0`` (at least 1 ms),
    so that every solve of one call shares the call's budget."""
    if opts.time_limit is None:
        return opts
    left = opts.time_limit - (time.perf_counter() - t0)
    return dataclasses.replace(opts, time_limit=max(left, 1e-3))


def _certified_lp(model: CmommtMILPModel, session: Backend, update: StateUpdate,
                  weights: TargetWeights | None, opts: SolverOptions,
                  drop: Callable[[], tuple[CmommtMILPModel, Backend]] | None = None,
                  robots: np.ndarray | None = None, targets: np.ndarray | None = None
                  ) -> SolveResult | None:
    """The LP at the model's guessed observation pattern, solved in ``session``, if the
    model's bound (else, with ``drop`` giving the drop bound's model and session, for the
    states ``robots`` and ``targets``) proves it optimal for the MILP; None otherwise (no
    guess, no optimum, or a value neither bound certifies)."""
    t0 = time.perf_counter()
    guess = model.guess_pattern(update, weights)
    if guess is None:
        return None
    update.write(session)
    weighted = weights is not None or model.params.target_weights
    if weighted:
        model.write_weights(session, weights)
    model.write_pattern(session, guess.pattern)
    fixed = session.solve(options=opts)
    if fixed.status is not Status.OPTIMAL or fixed.x is None or fixed.objective is None:
        return None
    if guess.certifies(fixed.objective):
        return fixed
    if drop is None or robots is None or targets is None:
        return None
    tight, drop_session = drop()
    tight.state_update(robots, targets).write(drop_session)
    if weighted:
        tight.write_weights(drop_session, weights)
    tight.write_drop(drop_session, guess.pattern)
    res = drop_session.solve(options=_remaining(opts, t0))  # the budget covers both LPs
    if res.status is Status.INFEASIBLE:
        bound = None
    elif res.status is Status.OPTIMAL and res.objective is not None:
        bound = res.objective
    else:
        return None
    return fixed if guess.below_drop_bound(fixed.objective, bound) else None


def _solve_compact(session: Backend, image: MILPImage, mip_start: np.ndarray | None,
                   opts: SolverOptions) -> SolveResult:
    """Compact the call's model, reload the session with it, solve, and answer in the full
    model's columns; ``solve_time`` and the time limit include the compaction and rebuild."""
    t0 = time.perf_counter()
    compact = image.compact()
    session.reload(compact.milp)
    opts = _remaining(opts, t0)
    start = None if mip_start is None else compact.restrict(mip_start)
    res = session.solve(mip_start=start, options=opts)
    x = None if res.x is None else compact.expand(res.x)
    objective = None if x is None else float(image.c @ x + image.milp.offset)
    return dataclasses.replace(res, x=x, objective=objective,
                               solve_time=time.perf_counter() - t0)
