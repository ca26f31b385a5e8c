"""How to solve a planning call: the one typed solve strategy and its one parser.

A :class:`SolveStrategy` says everything about *how* a CMOMMT MILP is solved (backend,
solver options and measured settings, the formulation's exact speed-ups, the LP-first and
drop certificates, the warm start); what the model *means* is a
:class:`~cmommt.mld.cmommt_model.CmommtModelParams`, kept apart.  ``cmommt solve``
requests, the ``fig2`` experiment's solver table and the MPC controllers all end in one
strategy, and the mappings the first two are given go through :func:`parse_strategy`.

Presets (``"preset"`` in a mapping): ``"exact"`` is the fast exact path (the
:data:`~cmommt.mld.cmommt_model.EXACT_SPEEDUPS` and the backend's tuned settings; the
optimum is that of the seed's model, proved by ``tests/mld/test_formulations.py``), the
default of ``cmommt solve`` and ``fig2``; ``"seed"`` is the seed's plain model with the
backend's default settings.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from cmommt.errors import ConfigError, UsageError
from cmommt.mld.cmommt_model import EXACT_FORMULATION, SEED_FORMULATION, Formulation
from cmommt.solvers import DEFAULT_BACKEND, SolverOptions, get_backend
from cmommt.validation import check_bool_fields, is_finite_number, is_number, key_text, short, \
    unknown_key_message

__all__ = ["PRESETS", "STRATEGY_KEYS", "SolveStrategy", "parse_strategy"]


@dataclass(frozen=True)
class SolveStrategy:
    """How one planning call is solved; the defaults are the seed's plain way.

    Attributes
    ----------
    backend : str
        MILP backend name (:func:`cmommt.solvers.get_backend`).
    options : SolverOptions
        Time limit, gap, threads, the measured settings (``tuned``, ``tuning``) and raw
        backend options (``extra``).
    formulation : Formulation
        How the model is written (exact speed-ups; the seed's plain one by default).
    lp_first : bool
        A one-robot call first tries the LP at the model's guessed observation pattern and
        skips the MILP when the model's bound proves it optimal (see
        :meth:`~cmommt.planning.Planner.plan`).
    drop_bound : bool
        With ``lp_first``: one more LP (the drop bound) before the MILP.
    warm_start : bool
        Hand the solver a start built without a solve (the previous plan shifted).
    """

    backend: str = DEFAULT_BACKEND
    options: SolverOptions = field(default_factory=SolverOptions)
    formulation: Formulation = field(default_factory=Formulation)
    lp_first: bool = False
    drop_bound: bool = False
    warm_start: bool = False

    def __post_init__(self) -> None:
        check_bool_fields(self)
        if not isinstance(self.backend, str):
            raise ConfigError("backend", f"must be a backend name, got {self.backend!r}")
        if not isinstance(self.options, SolverOptions):
            raise ConfigError("options", f"must be SolverOptions, got {self.options!r}")
        if not isinstance(self.formulation, Formulation):
            raise ConfigError("formulation", f"must be a Formulation, got {self.formulation!r}")

    def with_time_limit(self, time_limit: float | None) -> SolveStrategy:
        """The same strategy with another per-call time limit [s]."""
        return dataclasses.replace(
            self, options=dataclasses.replace(self.options, time_limit=time_limit))

    def to_dict(self) -> dict[str, Any]:
        """The strategy as the flat mapping :func:`parse_strategy` reads back to it
        (what a ``cmommt solve`` request's ``solver`` object would hold)."""
        out: dict[str, Any] = {"backend": self.backend}
        for f in dataclasses.fields(SolverOptions):
            value = getattr(self.options, f.name)
            out[f.name] = dict(value) if f.name == "extra" else value
        out.update(dataclasses.asdict(self.formulation))
        out.update(lp_first=self.lp_first, drop_bound=self.drop_bound,
                   warm_start=self.warm_start)
        return out


#: Named starting points of a strategy mapping: ``(formulation, tuned)``.
PRESETS: Mapping[str, tuple[Formulation, bool]] = {
    "exact": (EXACT_FORMULATION, True),
    "seed": (SEED_FORMULATION, False),
}

_OPTION_KEYS = tuple(f.name for f in dataclasses.fields(SolverOptions))
_FORMULATION_KEYS = tuple(f.name for f in dataclasses.fields(Formulation))
_FLAG_KEYS = ("lp_first", "drop_bound", "warm_start")
#: Every key a strategy mapping may hold.
STRATEGY_KEYS = ("preset", "backend", *_OPTION_KEYS, *_FORMULATION_KEYS, *_FLAG_KEYS)


def parse_strategy(given: Any, *, field: str = "solver",
                   base: SolveStrategy | None = None, preset: str = "exact") -> SolveStrategy:
    """The strategy a user's mapping asks for; the one parser of solve strategies.

    Parameters
    ----------
    given : mapping or None
        Keys of :data:`STRATEGY_KEYS`: ``preset`` (one of :data:`PRESETS`), ``backend``,
        the :class:`~cmommt.solvers.SolverOptions` fields, the
        :class:`~cmommt.mld.cmommt_model.Formulation` flags, ``lp_first``, ``drop_bound``,
        ``warm_start``.  A key given overrides what the preset sets.
    field : str
        Dotted name of the mapping, prefixed to every error's field.
    base : SolveStrategy, optional
        What the keys the mapping leaves out take (backend, time limit, gap, threads,
        flags); its formulation and ``tuned`` are replaced by the preset's.
    preset : str
        The preset used when the mapping names none.

    Raises
    ------
    ConfigError
        Naming ``field.KEY`` and what is allowed.
    """
    given = {} if given is None else given
    if not isinstance(given, Mapping):
        raise ConfigError(field, f"must be a table of solver options, got {short(given)}")
    for key, value in given.items():
        if key not in STRATEGY_KEYS:
            raise ConfigError(f"{field}.{key_text(key)}", unknown_key_message(key, STRATEGY_KEYS))
        if is_number(value) and not is_finite_number(value):
            raise ConfigError(f"{field}.{key}", f"must be a finite number, got {short(value)}")
    name = given.get("preset", preset)
    if not isinstance(name, str) or name not in PRESETS:
        raise ConfigError(f"{field}.preset", f"must be one of {', '.join(PRESETS)}, "
                          f"got {short(name)}")
    form, tuned = PRESETS[name]
    start = SolveStrategy() if base is None else base
    try:
        chosen: dict[str, Any] = {"tuned": tuned}
        chosen.update({k: given[k] for k in _OPTION_KEYS if k in given})
        options = dataclasses.replace(start.options, **chosen)
        formulation = dataclasses.replace(
            form, **{k: given[k] for k in _FORMULATION_KEYS if k in given})
        rest: dict[str, Any] = {k: given[k] for k in _FLAG_KEYS if k in given}
        rest["backend"] = given.get("backend", start.backend)
        strategy = dataclasses.replace(start, options=options, formulation=formulation,
                                       **rest)
    except ConfigError as exc:
        raise ConfigError(f"{field}.{exc.field}", exc.message) from None
    try:
        get_backend(strategy.backend)
    except UsageError as exc:
        raise ConfigError(f"{field}.backend", str(exc).split(": ", 1)[-1]) from None
    return strategy
