"""The controllers' base classes and the registry by name.

A controller maps what the robots know at one step to acceleration commands.  The types
it exchanges with the simulator (:class:`Observation`, :class:`WorldState`,
:class:`Command`, :class:`RobotCommand`) are defined below the simulator, in
:mod:`cmommt.sim.interface`, and re-exported here.  Two kinds exist:

* decentralized controllers (:class:`DecentralizedController`) decide for one robot at
  a time from that robot's :class:`~cmommt.sim.views.LocalView` and that robot's own
  random stream; calls for different robots in one step are independent of each other,
  so they could run in separate processes;
* centralized controllers (``centralized = True``) receive the global state.

Every controller declares its parameters as a frozen dataclass ``Params``; the registry
validates user-supplied parameters against it (unknown keys and bad values are a
:class:`~cmommt.errors.ConfigError` naming the field).
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from cmommt.config import Scenario, _key_text, _unknown_key_message
from cmommt.errors import ConfigError, UsageError
from cmommt.sim.interface import Command, Observation, RobotCommand, WorldState
from cmommt.sim.views import LocalView

__all__ = [
    "Command", "Controller", "DecentralizedController", "NoParams", "Observation",
    "RobotCommand", "WorldState", "available_controllers", "get_controller",
    "make_controller", "parse_params", "register_controller",
]


@dataclass(frozen=True)
class NoParams:
    """Parameters of a controller that has none."""


class Controller(ABC):
    """Base class of all controllers (a :class:`~cmommt.sim.interface.ControllerProtocol`).

    Subclasses set ``name`` (registry key), ``description`` (one line for
    ``cmommt controllers``), ``Params`` (a frozen dataclass) and, for global-knowledge
    controllers, ``centralized = True``.
    """

    name: ClassVar[str]
    description: ClassVar[str] = ""
    centralized: ClassVar[bool] = False
    Params: ClassVar[type] = NoParams

    def __init__(self, params: Any = None) -> None:
        self.params = params if params is not None else self.Params()
        self.scenario: Scenario | None = None
        self.rngs: list[np.random.Generator] = []

    def reset(self, scenario: Scenario, rngs: Sequence[np.random.Generator]) -> None:
        """Start a new run.  ``rngs[i]`` is robot i's own random stream."""
        self.scenario = scenario
        self.rngs = list(rngs)

    @abstractmethod
    def compute(self, obs: Observation) -> Command:
        """Commands for every robot at one step."""

    def params_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self.params)

    def close(self) -> None:
        """Release solver resources (no-op by default)."""


class DecentralizedController(Controller):
    """A controller that decides for each robot from its own local view only."""

    @abstractmethod
    def act(self, view: LocalView, rng: np.random.Generator) -> RobotCommand:
        """One robot's command from its local view and its own random stream."""

    def compute(self, obs: Observation) -> Command:
        return Command.from_robots([self.act(v, self.rngs[v.robot]) for v in obs.views])


_REGISTRY: dict[str, type[Controller]] = {}


def register_controller(cls: type[Controller]) -> type[Controller]:
    """Class decorator: register a controller under ``cls.name`` (the one place to do it)."""
    if cls.name in _REGISTRY and _REGISTRY[cls.name] is not cls:
        raise ValueError(f"controller name {cls.name!r} registered twice")
    _REGISTRY[cls.name] = cls
    return cls


# The built-in controllers register themselves when the package cmommt.controllers is
# imported, which Python does before it imports this module: the registry needs no
# import of its own (one would close the cycle package -> built-ins -> base -> package).


def available_controllers() -> list[str]:
    """Names of the registered controllers, sorted."""
    return sorted(_REGISTRY)


def get_controller(name: str) -> type[Controller]:
    """The controller class registered as ``name`` (unknown names: :class:`UsageError`)."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise UsageError(f"controller: unknown controller {name!r}; "
                         f"choose from {', '.join(sorted(_REGISTRY))}") from None


def parse_params(cls: type[Controller], params: Mapping[str, Any] | None) -> Any:
    """Validate a mapping of parameters against ``cls.Params``."""
    params = dict(params or {})
    known = {f.name for f in dataclasses.fields(cls.Params)}
    for key in params:
        if key not in known:
            raise ConfigError(f"controller.{_key_text(key)}", _unknown_key_message(key, known)
                              if known else f"controller {cls.name!r} takes no parameters")
    try:
        return cls.Params(**params)
    except ConfigError as exc:
        raise ConfigError(f"controller.{exc.field}", exc.message) from None
    except TypeError as exc:
        raise ConfigError("controller", str(exc)) from None


def make_controller(name: str, params: Mapping[str, Any] | None = None) -> Controller:
    """Look up a controller by name and build it with validated parameters."""
    cls = get_controller(name)
    return cls(parse_params(cls, params))

