"""Scenario configuration: typed, frozen, validated at construction, loadable from TOML.

Defaults are the comparison setup of the seed paper, section 4.2.  The seed states
neither the simulation step nor the run length; ``dt = 1 s`` and ``steps = 200`` are our
defaults (an independent calibration put A-CMOMMT's 1/4-ratio level near what the seed
implies with these values) and every output records both.

A TOML file has up to two tables::

    [scenario]            # any field of Scenario
    n_robots = 2
    work_radius = 20000.0

    [controller]          # name plus the controller's own parameters
    name = "acmommt"
    wander_speed = 100.0
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from cmommt.errors import ConfigError
from cmommt.validation import (check_choice, check_int, check_real, key_text,
                               unknown_key_message)

#: Knowledge rules: what a robot knows about targets (see :mod:`cmommt.sim.views`).
KNOWLEDGE_RULES = ("seed-4.2", "sensing", "global")
#: Largest length, speed or acceleration of a scenario [length units, /s, /s^2]: the
#: world stays far from float overflow, and the MPC's model (whose lengths and speeds
#: come from the scenario) from the solvers' "infinite" thresholds; the same cap as
#: :data:`cmommt.mld.cmommt_model.params.MAX_MAGNITUDE`.
MAX_MAGNITUDE = 1e9

#: Channel topologies (see :mod:`cmommt.sim.network`).
TOPOLOGIES = ("range", "mesh", "broadcast")
#: Fault kinds (see :class:`Fault`).
FAULT_KINDS = ("breakdown", "silent")


def _fields_from(cls: type, data: Any, prefix: str) -> dict[str, Any]:
    """The keyword arguments of settings class ``cls`` from a mapping (unknown keys refused)."""
    if not isinstance(data, Mapping):
        raise ConfigError(prefix, f"must be a table, got {data!r}")
    known = {f.name for f in fields(cls)}
    for key in data:
        if key not in known:
            raise ConfigError(f"{prefix}.{key_text(key)}", unknown_key_message(key, known))
    return dict(data)


def _optional_real(name: str, value: Any, lo: float, hi: float, **kw: Any) -> float | None:
    return None if value is None else check_real(name, value, lo, hi, **kw)


@dataclass(frozen=True)
class Sensing:
    """What a robot's own sensor delivers; the defaults are the seed's noiseless sensor.

    The A-metric stays the truth (a target within R1 of a robot is observed); these
    settings change only what controllers are told (:mod:`cmommt.sim.views`).
    """

    detection_range: float | None = None
    """[units] A target within it of a robot is detected (known) by that robot; ``None``:
    the knowledge rule's own ranges (the seed).  At least R1."""
    detection_probability: float = 1.0
    """Probability that a target within the detection range is detected at one step, at
    distance 0."""
    detection_probability_edge: float | None = None
    """The probability at the detection range (linear in the distance in between);
    ``None``: the same as ``detection_probability`` at every distance."""
    position_noise: float = 0.0
    """[units] Standard deviation per component of a detected target's position."""
    velocity_noise: float = 0.0
    """[units/s] Standard deviation per component of a detected target's velocity."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "detection_range", _optional_real(
            "sensing.detection_range", self.detection_range, 0.0, MAX_MAGNITUDE))
        check_real("sensing.detection_probability", self.detection_probability, 0.0, 1.0,
                   lo_open=False)
        object.__setattr__(self, "detection_probability_edge", _optional_real(
            "sensing.detection_probability_edge", self.detection_probability_edge, 0.0, 1.0,
            lo_open=False))
        check_real("sensing.position_noise", self.position_noise, 0.0, MAX_MAGNITUDE,
                   lo_open=False)
        check_real("sensing.velocity_noise", self.velocity_noise, 0.0, MAX_MAGNITUDE,
                   lo_open=False)

    @property
    def is_seed(self) -> bool:
        """True when these are the seed's settings (every run before they existed)."""
        return self == Sensing()


@dataclass(frozen=True)
class Channel:
    """How what robots tell each other travels; the defaults are the seed's channel.

    The seed's rule is ``topology = "range"`` with no delay and no loss: a single hop to
    every robot within R3 (``Scenario.communication_range``) at the time of sending.
    """

    topology: str = "range"
    """One of :data:`TOPOLOGIES`: ``range`` (single hop within R3), ``mesh`` (relayed over
    the graph of robots within R3 of each other), ``broadcast`` (infrastructure: every
    robot hears every robot)."""
    delay: int = 0
    """[steps] Delay of every delivery (``mesh``: of the first hop)."""
    hop_delay: int = 1
    """[steps] ``mesh`` only: further delay per relay hop."""
    loss: float = 0.0
    """Probability that a delivery on one link is lost (independently; in the good state
    of the burst model)."""
    burst_enter: float = 0.0
    """Gilbert-Elliott burst model: probability per step that a link goes from the good to
    the bad state (0: never, so losses are independent)."""
    burst_exit: float = 1.0
    """Probability per step that a link in the bad state returns to the good state."""
    burst_loss: float = 1.0
    """Probability that a delivery on a link in the bad state is lost."""
    max_items: int | None = None
    """Largest number of entries (teammates, targets, plan points) one message carries;
    ``None``: no bound."""

    def __post_init__(self) -> None:
        check_choice("channel.topology", self.topology, TOPOLOGIES)
        check_int("channel.delay", self.delay, 0, 1_000_000)
        check_int("channel.hop_delay", self.hop_delay, 0, 1_000_000)
        for name in ("loss", "burst_enter", "burst_exit", "burst_loss"):
            check_real(f"channel.{name}", getattr(self, name), 0.0, 1.0, lo_open=False)
        if self.max_items is not None:
            check_int("channel.max_items", self.max_items, 1, 10_000_000)

    @property
    def is_seed(self) -> bool:
        """True when these are the seed's settings (every run before they existed)."""
        return self == Channel()


@dataclass(frozen=True)
class Fault:
    """One robot's fault from one step on.

    ``breakdown``: the robot stops and is out of the team (it observes, senses and sends
    nothing); ``silent``: its transmitter fails (it moves, senses and hears, but nothing
    it would send arrives).  The A-metric and the bound stay over all targets.
    """

    robot: int
    """Index of the robot, in ``[0, n_robots - 1]``."""
    step: int
    """First step of the fault, in ``[0, steps - 1]``."""
    kind: str = "breakdown"
    """One of :data:`FAULT_KINDS`."""

    def __post_init__(self) -> None:
        check_int("fault.robot", self.robot, 0)
        check_int("fault.step", self.step, 0)
        check_choice("fault.kind", self.kind, FAULT_KINDS)

@dataclass(frozen=True)
class Scenario:
    """One CMOMMT scenario: team, ranges, work area, motion models and run length.

    All lengths are in the seed's "units", times in seconds.
    """

    n_robots: int = 2
    """Number of robots n_R (>= 1)."""
    n_targets: int = 8
    """Number of targets n_T (>= 1; the A-metric is a fraction of targets)."""
    observation_range: float = 2600.0
    """R1 [units]: a target within R1 (Euclidean) of a robot is observed."""
    sensing_range: float = 3000.0
    """R2 [units]: a robot can detect targets within R2 (R1 <= R2)."""
    communication_range: float = 5000.0
    """R3 [units]: robots within R3 exchange positions and target information (R2 < R3)."""
    work_radius: float = 20000.0
    """R_work [units]: radius of the circular work area centred at the origin."""
    start_square: float = 1000.0
    """Side [units] of the square at the centre where robots and targets start (uniformly)."""
    dt: float = 1.0
    """Simulation step [s]."""
    steps: int = 200
    """Run length T [steps]; the A-metric averages over steps 1..T."""
    robot_max_speed: float = 200.0
    """Maximum robot speed [units/s], Euclidean norm."""
    robot_max_accel: float = 100.0
    """Maximum robot acceleration per component [units/s^2] (the seed leaves it open;
    100 lets a robot reach full speed from rest in 2 s)."""
    target_max_speed: float = 150.0
    """Targets draw a constant speed uniformly from [0, target_max_speed] [units/s]."""
    turn_probability: float = 0.05
    """Probability per target and step of a random heading change."""
    max_turn_angle_deg: float = 90.0
    """A heading change is uniform in [-max_turn_angle_deg, +max_turn_angle_deg] [deg]."""
    knowledge: str = "seed-4.2"
    """Knowledge rule, one of :data:`KNOWLEDGE_RULES`."""
    seed: int = 0
    """Root seed of the run's random number generator tree (>= 0)."""
    sensing: Sensing = field(default_factory=Sensing)
    """The robots' own sensor (TOML table ``[scenario.sensing]``)."""
    channel: Channel = field(default_factory=Channel)
    """The communication channel (TOML table ``[scenario.channel]``)."""
    faults: tuple[Fault, ...] = ()
    """Robot faults (TOML array of tables ``[[scenario.faults]]``)."""

    def __post_init__(self) -> None:
        check_int("n_robots", self.n_robots, 1, 10_000)
        check_int("n_targets", self.n_targets, 1, 100_000)
        check_real("observation_range", self.observation_range, 0.0, MAX_MAGNITUDE)
        check_real("sensing_range", self.sensing_range, 0.0, MAX_MAGNITUDE)
        check_real("communication_range", self.communication_range, 0.0, MAX_MAGNITUDE)
        if self.observation_range > self.sensing_range:
            raise ConfigError("observation_range", f"must be <= sensing_range "
                              f"({self.sensing_range:g}), got {self.observation_range:g}")
        if self.sensing_range >= self.communication_range:
            raise ConfigError("sensing_range", f"must be < communication_range "
                              f"({self.communication_range:g}), got {self.sensing_range:g}")
        check_real("start_square", self.start_square, 0.0, MAX_MAGNITUDE)
        check_real("work_radius", self.work_radius, 0.0, MAX_MAGNITUDE)
        # The start square's corners must lie strictly inside the work area.
        min_radius = self.start_square / math.sqrt(2.0)
        if self.work_radius <= min_radius:
            raise ConfigError("work_radius", f"must be > {min_radius:g} so that the "
                              f"{self.start_square:g} x {self.start_square:g} start square "
                              f"fits inside, got {self.work_radius:g}")
        check_real("dt", self.dt, 0.0, 3600.0)
        check_int("steps", self.steps, 1, 10_000_000)
        check_real("robot_max_speed", self.robot_max_speed, 0.0, MAX_MAGNITUDE)
        check_real("robot_max_accel", self.robot_max_accel, 0.0, MAX_MAGNITUDE)
        check_real("target_max_speed", self.target_max_speed, 0.0, MAX_MAGNITUDE,
                   lo_open=False)
        check_real("turn_probability", self.turn_probability, 0.0, 1.0, lo_open=False)
        check_real("max_turn_angle_deg", self.max_turn_angle_deg, 0.0, 180.0, lo_open=False)
        if self.knowledge not in KNOWLEDGE_RULES:
            raise ConfigError("knowledge", f"must be one of {', '.join(KNOWLEDGE_RULES)}, "
                              f"got {self.knowledge!r}")
        check_int("seed", self.seed, 0, 2**63 - 1)
        self._check_settings()

    def _check_settings(self) -> None:
        if not isinstance(self.sensing, Sensing):
            raise ConfigError("sensing", f"must be a table of sensing settings, got {self.sensing!r}")
        if not isinstance(self.channel, Channel):
            raise ConfigError("channel", f"must be a table of channel settings, got {self.channel!r}")
        dr = self.sensing.detection_range
        if dr is not None and dr < self.observation_range:
            raise ConfigError("sensing.detection_range", f"must be >= observation_range "
                              f"({self.observation_range:g}), got {dr:g}")
        if not isinstance(self.faults, tuple) or not all(isinstance(f, Fault)
                                                         for f in self.faults):
            raise ConfigError("faults", f"must be a tuple of Fault, got {self.faults!r}")
        for i, f in enumerate(self.faults):
            if f.robot >= self.n_robots:
                raise ConfigError(f"faults[{i}].robot", f"must be a robot index in "
                                  f"[0, {self.n_robots - 1}], got {f.robot}")
            if f.step >= self.steps:
                raise ConfigError(f"faults[{i}].step", f"must be in [0, {self.steps - 1}] "
                                  f"(steps = {self.steps}), got {f.step}")
        if len({f.robot for f in self.faults if f.kind == "breakdown"}) < sum(
                f.kind == "breakdown" for f in self.faults):
            raise ConfigError("faults", "at most one breakdown per robot")

    @property
    def is_seed_world(self) -> bool:
        """True when sensing, channel and faults are the seed's (noiseless, single hop
        within R3, no delay, no loss, no fault): every run made before they existed."""
        return self.sensing.is_seed and self.channel.is_seed and not self.faults

    def faults_of(self, kind: str) -> dict[int, int]:
        """``{robot: first step}`` of the faults of ``kind`` (the earliest per robot)."""
        out: dict[int, int] = {}
        for f in self.faults:
            if f.kind == kind:
                out[f.robot] = min(f.step, out.get(f.robot, f.step))
        return out

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, prefix: str = "scenario") -> Scenario:
        """Build from a mapping, rejecting unknown keys with a did-you-mean hint."""
        known = set(cls.field_names())
        for key in data:
            if key not in known:
                raise ConfigError(f"{prefix}.{key_text(key)}", unknown_key_message(key, known))
        values = dict(data)
        try:
            if isinstance(values.get("sensing"), Mapping):
                values["sensing"] = Sensing(**_fields_from(Sensing, values["sensing"],
                                                           "sensing"))
            if isinstance(values.get("channel"), Mapping):
                values["channel"] = Channel(**_fields_from(Channel, values["channel"],
                                                           "channel"))
            if "faults" in values:
                values["faults"] = _faults_from(values["faults"])
            return cls(**values)
        except ConfigError as exc:
            raise ConfigError(f"{prefix}.{exc.field}", exc.message) from None
        except TypeError as exc:
            raise ConfigError(prefix, f"missing or malformed field: {exc}") from None


def _faults_from(data: Any) -> tuple[Fault, ...]:
    if isinstance(data, Mapping) or not isinstance(data, list | tuple):
        raise ConfigError("faults", f"must be a list of tables (robot, step, kind), "
                          f"got {data!r}")
    out = []
    for i, item in enumerate(data):
        if isinstance(item, Fault):
            out.append(item)
            continue
        kw = _fields_from(Fault, item, f"faults[{i}]")
        for name in ("robot", "step"):
            if name not in kw:
                raise ConfigError(f"faults[{i}].{name}", "missing (a fault needs robot "
                                  "and step)")
        try:
            out.append(Fault(**kw))
        except ConfigError as exc:
            raise ConfigError(f"faults[{i}].{exc.field.removeprefix('fault.')}",
                              exc.message) from None
    return tuple(out)


def with_overrides(data: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """``data`` (a scenario's fields, nested settings as tables) with ``overrides`` applied.

    A key may be dotted to change one field of a nested setting: ``{"channel.loss": 0.3}``
    changes ``loss`` and keeps the channel's other fields, where ``{"channel": {...}}``
    replaces the whole table.
    """
    out: dict[str, Any] = {k: (dict(v) if isinstance(v, Mapping) else v)
                           for k, v in data.items()}
    for key, value in overrides.items():
        head, dot, rest = str(key).partition(".")
        if not dot:
            out[head] = value
            continue
        if head not in ("sensing", "channel") or "." in rest:
            raise ConfigError(key_text(key), "a dotted key names a field of sensing or "
                              "channel, e.g. channel.loss")
        current = out.get(head)
        table: dict[str, Any] = (dict(current) if isinstance(current, Mapping) else
                                 dataclasses.asdict(current)
                                 if isinstance(current, Sensing | Channel) else {})
        table[rest] = value
        out[head] = table
    return out




@dataclass(frozen=True)
class RunConfig:
    """A scenario plus the controller that drives the robots."""

    scenario: Scenario = field(default_factory=Scenario)
    controller: str = "acmommt"
    controller_params: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.controller, str) or not self.controller:
            raise ConfigError("controller.name", f"must be a controller name, got {self.controller!r}")
        object.__setattr__(self, "controller_params", dict(self.controller_params))


def read_toml(path: str | Path) -> dict[str, Any]:
    """The table of a TOML file; every way of failing is one :class:`ConfigError` (``config``)."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError("config", f"file not found: {path}") from None
    except OSError as exc:
        raise ConfigError("config", f"cannot read {path}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("config", f"malformed TOML in {path}: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError("config", f"{path} is not UTF-8 text (TOML files are UTF-8): "
                          f"byte 0x{exc.object[exc.start]:02x} at offset {exc.start}") from None


def load_toml(path: str | Path) -> RunConfig:
    """Read a run configuration from a TOML file (see the module docstring)."""
    return run_config_from_dict(read_toml(path))


def run_config_from_dict(data: Mapping[str, Any]) -> RunConfig:
    allowed = {"scenario", "controller"}
    for key in data:
        if key not in allowed:
            raise ConfigError(key_text(key), unknown_key_message(key, allowed))
    scen = data.get("scenario", {})
    if not isinstance(scen, Mapping):
        raise ConfigError("scenario", "must be a table")
    if not isinstance(data.get("controller", {}), Mapping):
        raise ConfigError("controller", "must be a table")
    ctrl = dict(data.get("controller", {}))
    name = ctrl.pop("name", "acmommt")
    return RunConfig(scenario=Scenario.from_dict(scen), controller=name, controller_params=ctrl)
