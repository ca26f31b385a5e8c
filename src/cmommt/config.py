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
from cmommt.validation import check_int, check_real, key_text, unknown_key_message

#: Knowledge rules: what a robot knows about targets (see :mod:`cmommt.sim.views`).
KNOWLEDGE_RULES = ("seed-4.2", "sensing", "global")
#: Largest length, speed or acceleration of a scenario [length units, /s, /s^2]: the
#: world stays far from float overflow, and the MPC's model (whose lengths and speeds
#: come from the scenario) from the solvers' "infinite" thresholds; the same cap as
#: :data:`cmommt.mld.cmommt_model.params.MAX_MAGNITUDE`.
MAX_MAGNITUDE = 1e9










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
        try:
            return cls(**dict(data))
        except ConfigError as exc:
            raise ConfigError(f"{prefix}.{exc.field}", exc.message) from None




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
