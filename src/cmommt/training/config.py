"""The configuration of one training run of the ``learned`` policy (TOML, validated).

A file has up to two tables::

    [policy]              # any field of cmommt.controllers.learned.PolicySpec
    k_targets = 6

    [train]               # any field of TrainConfig
    generations = 150
    teams = [[2, 8], [3, 3], [5, 20]]

Seeds: training episode ``e`` runs the scenario seed ``run_seed(train_seed_base, e)``,
selection episode ``i`` the seed ``run_seed(select_seed_base, i)``
(:func:`cmommt.experiments.seeding.run_seed`).  The study uses base 0, so both bases must
differ from 0 and from each other: a policy is never trained or selected on the seeds it
is compared on.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cmommt.config import KNOWLEDGE_RULES, Scenario, read_toml
from cmommt.controllers.learned import PolicySpec
from cmommt.errors import ConfigError
from cmommt.experiments.seeding import run_seed
from cmommt.validation import check_choice, check_int, check_real, key_text, unknown_key_message

#: How episodes are rolled out: ``batch`` (all episodes of one team shape at once through
#: the batched simulator core, :mod:`cmommt.sim.batch`), ``simulate`` (the study's own
#: loop, one episode at a time) or ``env`` (the PettingZoo environment, needs the ``rl``
#: extra); all three give the same A-metric to the bit.
ROLLOUTS = ("batch", "simulate", "env")

#: The base seed of the study's runs, which training and selection must not use.
STUDY_SEED_BASE = 0


def _teams(value: Any) -> tuple[tuple[int, int], ...]:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise ConfigError("teams", f"must be a list of [n_robots, n_targets] pairs, got {value!r}")
    out = []
    for pair in value:
        if isinstance(pair, (str, bytes)) or not hasattr(pair, "__len__") or len(pair) != 2:
            raise ConfigError("teams", f"must be a list of [n_robots, n_targets] pairs, "
                              f"got the entry {pair!r}")
        out.append((check_int("teams.n_robots", pair[0], 1, 64),
                    check_int("teams.n_targets", pair[1], 1, 256)))
    if not out:
        raise ConfigError("teams", "must list at least one [n_robots, n_targets] pair")
    return tuple(out)


def _radii(value: Any) -> tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise ConfigError("select_radii", f"must be a list of work radii, got {value!r}")
    out = tuple(check_real("select_radii", r, 0.0, 1e9) for r in value)
    if not out:
        raise ConfigError("select_radii", "must list at least one work radius")
    return out


@dataclass(frozen=True)
class TrainConfig:
    """One training run: the policy's sizes, the evolution strategy and the episodes."""

    policy: PolicySpec = field(default_factory=PolicySpec)
    """Observation and network sizes (the [policy] table)."""
    generations: int = 150
    """Generations of the evolution strategy (the run stops after this many)."""
    popsize: int = 16
    """Candidate policies per generation (CMA-ES's lambda)."""
    sigma0: float = 0.5
    """Initial step size of CMA-ES on the parameters (the policy starts at all zeros)."""
    episodes: int = 6
    """Training episodes per generation, shared by all its candidates (common random
    numbers); a candidate's fitness is its mean A-metric over them."""
    teams: tuple[tuple[int, int], ...] = ((2, 8), (3, 3), (5, 20))
    """(n_robots, n_targets) of the training episodes, used in turn."""
    radius_min: float = 5000.0
    """Smallest work radius R_work of a training episode [units]."""
    radius_max: float = 50000.0
    """Largest R_work [units]; training radii are log-uniform in [radius_min, radius_max]."""
    steps: int = 200
    """Run length of every episode [steps]."""
    knowledge: str = "seed-4.2"
    """Knowledge rule of the episodes (see cmommt.sim.views)."""
    select_every: int = 10
    """Every this many generations the search mean and the generation's best are scored
    on the selection episodes; the best scored policy is the one kept."""
    select_radii: tuple[float, ...] = (5000.0, 20000.0, 50000.0)
    """Work radii of the selection episodes [units] (every team at every radius)."""
    select_runs: int = 2
    """Selection episodes per team and radius."""
    train_seed_base: int = 101
    """Base of the training episodes' seeds (not 0, the study's)."""
    select_seed_base: int = 202
    """Base of the selection episodes' seeds (not 0, not train_seed_base)."""
    seed: int = 1
    """Seed of the evolution strategy's own random numbers (>= 1)."""
    rollout: str = "batch"
    """How episodes run: batch (every candidate's episodes of one team at once, through
    the batched simulator core), simulate (the study's loop, one episode at a time) or
    env (the PettingZoo env, needs the rl extra); the A-metric is the same to the bit."""

    def __post_init__(self) -> None:
        if not isinstance(self.policy, PolicySpec):
            raise ConfigError("policy", "must be a PolicySpec")
        check_int("generations", self.generations, 1, 1_000_000)
        check_int("popsize", self.popsize, 2, 10_000)
        check_real("sigma0", self.sigma0, 0.0, 100.0)
        check_int("episodes", self.episodes, 1, 10_000)
        object.__setattr__(self, "teams", _teams(self.teams))
        check_real("radius_min", self.radius_min, 0.0, 1e9)
        check_real("radius_max", self.radius_max, 0.0, 1e9)
        if self.radius_max < self.radius_min:
            raise ConfigError("radius_max", f"must be >= radius_min ({self.radius_min:g}), "
                              f"got {self.radius_max:g}")
        check_int("steps", self.steps, 1, 1_000_000)
        check_choice("knowledge", self.knowledge, KNOWLEDGE_RULES)
        check_int("select_every", self.select_every, 1, 1_000_000)
        object.__setattr__(self, "select_radii", _radii(self.select_radii))
        check_int("select_runs", self.select_runs, 1, 10_000)
        check_int("train_seed_base", self.train_seed_base, 1, 2**63 - 1)
        check_int("select_seed_base", self.select_seed_base, 1, 2**63 - 1)
        if self.select_seed_base == self.train_seed_base:
            raise ConfigError("select_seed_base", f"must differ from train_seed_base "
                              f"({self.train_seed_base}): selection seeds are held out")
        check_int("seed", self.seed, 1, 2**32 - 1)
        check_choice("rollout", self.rollout, ROLLOUTS)
        # Every scenario the run will build must be valid; fail now, not mid-run.
        for radius in (self.radius_min, self.radius_max, *self.select_radii):
            self.scenario(self.teams[0], radius, 0, "select_radii"
                          if radius in self.select_radii else "radius_min")

    # ------------------------------------------------------------------ episodes
    def scenario(self, team: tuple[int, int], radius: float, seed: int,
                 field_name: str = "teams") -> Scenario:
        try:
            return Scenario(n_robots=team[0], n_targets=team[1], work_radius=radius,
                            steps=self.steps, knowledge=self.knowledge, seed=seed)
        except ConfigError as exc:
            raise ConfigError(field_name, f"gives an invalid scenario ({exc})") from None

    def training_episodes(self, generation: int) -> list[Scenario]:
        """The episodes of ``generation`` (0-based): a pure function of the config."""
        out = []
        lo, hi = math.log(self.radius_min), math.log(self.radius_max)
        for j in range(self.episodes):
            e = generation * self.episodes + j
            seed = run_seed(self.train_seed_base, e)
            u = np.random.default_rng([self.train_seed_base, e]).random()
            out.append(self.scenario(self.teams[e % len(self.teams)],
                                     float(math.exp(lo + (hi - lo) * u)), seed))
        return out

    def selection_episodes(self) -> list[Scenario]:
        """Held-out episodes: every team at every selection radius, paired seeds."""
        return [self.scenario(team, radius, run_seed(self.select_seed_base, i))
                for team in self.teams for radius in self.select_radii
                for i in range(self.select_runs)]

    # ------------------------------------------------------------------ text
    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["teams"] = [list(t) for t in self.teams]
        d["select_radii"] = list(self.select_radii)
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True)

    def to_toml(self) -> str:
        """The configuration as a TOML file that :func:`load_train_config` reads back."""
        d = self.to_dict()
        lines = ["[policy]"]
        lines += [f"{k} = {_toml_value(v)}" for k, v in d.pop("policy").items()]
        lines += ["", "[train]"]
        lines += [f"{k} = {_toml_value(v)}" for k, v in d.items()]
        return "\n".join(lines) + "\n"

    def replace(self, **changes: Any) -> TrainConfig:
        return dataclasses.replace(self, **changes)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return str(v)


def train_config_from_dict(data: Mapping[str, Any]) -> TrainConfig:
    """Build a :class:`TrainConfig` from the tables of a file; errors name ``table.key``."""
    for key in data:
        if key not in ("policy", "train"):
            raise ConfigError(key_text(key), unknown_key_message(key, ("policy", "train")))
    tables: dict[str, dict[str, Any]] = {}
    for name, cls in (("policy", PolicySpec), ("train", TrainConfig)):
        table = data.get(name, {})
        if not isinstance(table, Mapping):
            raise ConfigError(name, "must be a table")
        known = {f.name for f in dataclasses.fields(cls)} - {"policy"}
        for key in table:
            if key not in known:
                raise ConfigError(f"{name}.{key_text(key)}", unknown_key_message(key, known))
        tables[name] = dict(table)
    try:
        spec = PolicySpec(**tables["policy"])
    except ConfigError as exc:
        raise ConfigError(f"policy.{exc.field}", exc.message) from None
    try:
        return TrainConfig(policy=spec, **tables["train"])
    except ConfigError as exc:
        raise ConfigError(f"train.{exc.field}", exc.message) from None


def load_train_config(path: str | Path) -> TrainConfig:
    """Read a training configuration file (see the module docstring)."""
    return train_config_from_dict(read_toml(path))
