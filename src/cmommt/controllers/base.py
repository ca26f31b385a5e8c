"""The controllers' base classes and the registry by name.

A controller maps what the robots know at one step to acceleration commands.  The types
it exchanges with the simulator (:class:`Observation`, :class:`WorldState`,
:class:`Command`, :class:`RobotCommand`) are defined below the simulator, in
:mod:`cmommt.sim.interface`, and re-exported here.  Two kinds exist:

* decentralized controllers (:class:`DecentralizedController`) are written as what one
  robot does (:class:`RobotController`): one instance per robot, built with that robot's
  own random stream, gets its :class:`~cmommt.sim.views.LocalView` and the messages the
  network delivered to it, and returns its command and the message it sends
  (:class:`~cmommt.sim.interface.Decision`); the team runs them over the network layer
  (:class:`~cmommt.sim.team.Team`), so a robot can know only what its view and its inbox
  hold;
* centralized controllers (``centralized = True``) receive the global state.

Every controller declares its parameters as a frozen dataclass ``Params``; the registry
validates user-supplied parameters against it (unknown keys and bad values are a
:class:`~cmommt.errors.ConfigError` naming the field).
"""

from __future__ import annotations

import dataclasses
import typing
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from cmommt.config import Scenario
from cmommt.errors import ConfigError
from cmommt.registry import Registry
from cmommt.sim.interface import Command, Decision, Observation, RobotCommand, WorldState
from cmommt.sim.network import Message
from cmommt.sim.team import Team, network_of
from cmommt.sim.views import LocalView
from cmommt.validation import key_text, unknown_key_message

__all__ = [
    "Command", "Controller", "DecentralizedController", "Decision", "Message", "NoParams",
    "Observation", "RobotCommand", "RobotController", "WorldState", "available_controllers", "get_controller",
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
        # Set by reset(): a controller is used only within a run.
        self.scenario: Scenario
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


class RobotController(ABC):
    """What one robot of a decentralized team does (a
    :class:`~cmommt.sim.interface.RobotControllerProtocol`).

    Built by the team at every reset, for one robot and one run.

    Parameters
    ----------
    params : dataclass
        The team's validated parameters (shared, frozen).
    scenario : Scenario
        The run's scenario.
    robot : int
        The robot's index.
    rng : numpy.random.Generator
        The robot's own random stream.
    """

    def __init__(self, params: Any, scenario: Scenario, robot: int,
                 rng: np.random.Generator) -> None:
        self.params = params
        self.scenario = scenario
        self.robot = robot
        self.rng = rng

    @abstractmethod
    def act(self, view: LocalView, inbox: Sequence[Message]) -> Decision:
        """The robot's decision from its own view and the messages that reached it."""

    def close(self) -> None:
        """Release what the robot holds (no-op by default)."""


class DecentralizedController(Controller):
    """A team of one :attr:`Robot` per robot, run over the scenario's network.

    Subclasses set ``Robot`` (a :class:`RobotController` subclass) and may override
    :meth:`make_robot` to hand each robot a resource of the process (the MPC's solver
    sessions) and :attr:`sequential` (the order of action,
    :class:`~cmommt.sim.team.Team`).  After :meth:`reset`, :attr:`robots` holds the
    robots' controllers and :attr:`team` runs them.
    """

    Robot: ClassVar[type[RobotController]]
    robots: list[RobotController]
    team: Team

    @property
    def sequential(self) -> bool:
        """Whether the robots act in turn within a step (default: all at once)."""
        return False

    def reset(self, scenario: Scenario, rngs: Sequence[np.random.Generator]) -> None:
        super().reset(scenario, rngs)
        self.robots = [self.make_robot(i) for i in range(scenario.n_robots)]
        self.team = Team(self.robots, network_of(scenario), sequential=self.sequential)

    def make_robot(self, robot: int) -> RobotController:
        """Robot ``robot``'s controller for this run."""
        return self.Robot(self.params, self.scenario, robot, self.rngs[robot])

    def compute(self, obs: Observation) -> Command:
        return self.team.step(obs)

    def close(self) -> None:
        for robot in getattr(self, "robots", ()):
            robot.close()


# The built-in controllers register themselves when the package cmommt.controllers is
# imported, which Python does before it imports this module: the registry needs no
# import of its own (one would close the cycle package -> built-ins -> base -> package).


CONTROLLERS: Registry[type[Controller]] = Registry("controller")


def register_controller(cls: type[Controller]) -> type[Controller]:
    """Class decorator: register a controller under ``cls.name`` (the one place to do it)."""
    return CONTROLLERS.add(cls.name, cls)


def available_controllers() -> list[str]:
    """Names of the registered controllers, sorted."""
    return sorted(CONTROLLERS.names())


def get_controller(name: str) -> type[Controller]:
    """The controller class registered as ``name`` (unknown names: :class:`ConfigError`)."""
    return CONTROLLERS.get(name)


def _nested_fields(params_cls: type) -> dict[str, type]:
    """Fields of a Params class that are themselves parameter dataclasses (e.g. ``model``)."""
    hints = typing.get_type_hints(params_cls)
    return {f.name: hints[f.name] for f in dataclasses.fields(params_cls)
            if isinstance(hints.get(f.name), type) and dataclasses.is_dataclass(hints[f.name])}


def flat_params(params: Any, prefix: str = "") -> dict[str, Any]:
    """Parameters as one flat mapping with dotted names: ``{"model.q_center": 1e-4}``.

    ``params`` is a parameter dataclass (its nested dataclasses are tables) or a mapping
    such as a stored ``params_dict`` (its nested mappings are tables).  The one
    flattening of parameters in the package.
    """
    if dataclasses.is_dataclass(params) and not isinstance(params, type):
        items = [(f.name, getattr(params, f.name)) for f in dataclasses.fields(params)]
    else:
        items = list(params.items())
    out: dict[str, Any] = {}
    for key, value in items:
        if (dataclasses.is_dataclass(value) and not isinstance(value, type)) \
                or isinstance(value, Mapping):
            out.update(flat_params(value, f"{prefix}{key}."))
        else:
            out[prefix + key] = value
    return out


def normalize_params(cls: type[Controller], params: Mapping[str, Any] | None) -> dict[str, Any]:
    """User parameters as one flat mapping with dotted names for nested tables.

    ``{"model": {"q_center": 1e-4}}`` (a TOML table) and ``{"model.q_center": 1e-4}`` (a
    ``--param``) both become ``{"model.q_center": 1e-4}``; names listed in the Params
    class's ``legacy_names`` (flat, or dotted inside a table) are renamed to the fields
    they stand for.
    """
    nested = _nested_fields(cls.Params)
    legacy: Mapping[str, tuple[str, ...]] = getattr(cls.Params, "legacy_names", {})
    flat: dict[str, Any] = {}
    for key, value in dict(params or {}).items():
        if key in nested and isinstance(value, Mapping):
            for k, v in value.items():
                name = f"{key}.{k}"
                flat.update(dict.fromkeys(legacy.get(name, (name,)), v))
        elif isinstance(key, str) and key in legacy:
            flat.update(dict.fromkeys(legacy[key], value))
        else:
            flat[key] = value
    return flat


def stored_params(cls: type[Controller], params: Mapping[str, Any] | None) -> dict[str, Any]:
    """The parameters a stored run was made with, from the ``params_dict`` it recorded.

    As :func:`normalize_params`, and a field the record does not name takes the value
    listed for it in the Params class's ``absent_means`` (fields added, or whose default
    changed, after runs of an older cmommt were stored without them); any other missing
    field had today's default.  A name in the Params class's ``retired`` (an option
    removed since) is dropped when the record holds the value the controller now always
    behaves as, and is a :class:`~cmommt.errors.ConfigError` otherwise (that run needs
    the cmommt that made it).  Feeding the result to :func:`make_controller` reruns the
    stored run.
    """
    flat = normalize_params(cls, params)
    retired: Mapping[str, Any] = getattr(cls.Params, "retired", {})
    for key, value in retired.items():
        if key in flat and (given := flat.pop(key)) != value:
            raise ConfigError(f"controller.{key}", f"was removed from {cls.name} (it is "
                              f"always {value!r} now); a run made with {key} = {given!r} "
                              f"reruns only with the cmommt that made it")
    # Fields older records hold that the controller never used (``stored_unused``).
    unused = getattr(cls.Params, "stored_unused", ())
    flat = {k: v for k, v in flat.items() if k not in unused}
    absent: Mapping[str, Any] = getattr(cls.Params, "absent_means", {})
    return {**{k: v for k, v in absent.items() if k not in flat}, **flat}


def parse_params(cls: type[Controller], params: Mapping[str, Any] | None) -> Any:
    """Validate a mapping of parameters against ``cls.Params``.

    Nested parameter tables (a field whose type is a dataclass, such as the MPC's
    ``model``) start from the field's default and take the dotted keys given for them.
    """
    flat = normalize_params(cls, params)
    nested = _nested_fields(cls.Params)
    known = {f.name for f in dataclasses.fields(cls.Params)}
    top: dict[str, Any] = {}
    sub: dict[str, dict[str, Any]] = {}
    for key, value in flat.items():
        head, dot, rest = key.partition(".") if isinstance(key, str) else (key, "", "")
        if dot and head in nested:
            sub_known = {f.name for f in dataclasses.fields(nested[head])}
            if rest not in sub_known:
                raise ConfigError(f"controller.{head}.{key_text(rest)}",
                                  unknown_key_message(rest, sub_known))
            sub.setdefault(head, {})[rest] = value
        elif key in nested:
            raise ConfigError(f"controller.{head}", "must be a table of options "
                              f"({head}.NAME = value), got {value!r}")
        elif key not in known:
            raise ConfigError(f"controller.{key_text(key)}", unknown_key_message(key, known)
                              if known else f"controller {cls.name!r} takes no parameters")
        else:
            top[key] = value
    defaults = cls.Params()
    try:
        for head, values in sub.items():
            try:
                top[head] = dataclasses.replace(getattr(defaults, head), **values)
            except ConfigError as exc:
                raise ConfigError(f"{head}.{exc.field}", exc.message) from None
        return cls.Params(**top)
    except ConfigError as exc:
        raise ConfigError(f"controller.{exc.field}", exc.message) from None
    except TypeError as exc:
        raise ConfigError("controller", str(exc)) from None


def make_controller(name: str, params: Mapping[str, Any] | None = None) -> Controller:
    """Look up a controller by name and build it with validated parameters."""
    cls = get_controller(name)
    return cls(parse_params(cls, params))

