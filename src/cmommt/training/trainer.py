"""Training the ``learned`` policy with CMA-ES: one parameter-shared policy for all robots.

Each generation, CMA-ES (the ``cma`` package, the optional extra ``train``) proposes
``popsize`` parameter vectors; each is scored by its mean A-metric over the generation's
training episodes (:meth:`TrainConfig.training_episodes`).  By default
(``rollout = "batch"``) every candidate's episodes of one team shape run at once through
the batched simulator core (:func:`~cmommt.sim.batch.simulate_batch` with
:func:`~cmommt.controllers.learned.batch_policy`); ``rollout = "simulate"`` runs each
through the study's own loop with the ``learned`` controller itself
(:class:`~cmommt.controllers.learned.LearnedController`).  Both give every episode the
same A-metric to the bit (tested), so training and test score the same thing.  Every ``select_every`` generations the search mean and the generation's best
are scored on held-out selection episodes; the best so scored is written to
``best.npz`` (so ``generations`` is best a multiple of ``select_every``).

A run lives in one folder:

``config.toml``      the effective configuration (rerun it with ``--config``)
``curve.csv``        one row per generation (see :data:`CURVE_COLUMNS`)
``checkpoint.pkl``   everything needed to continue: written after every generation
``best.npz``         the selected policy (``cmommt run --controller learned --param weights=...``)
``curve.png``        the learning curve (:func:`cmommt.training.curve.plot_curve`)

Running the same command again continues from the checkpoint; since the episodes are a
pure function of the configuration and the strategy's random state is checkpointed, an
interrupted and continued run gives the same numbers as an uninterrupted one (but for
the wall times).  A finished run can be extended by a larger ``generations``.
"""

from __future__ import annotations

import csv
import io
import pickle
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cmommt._version import source_version
from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.controllers.learned import LearnedController, Policy, batch_policy
from cmommt.errors import UsageError
from cmommt.fileio import atomic_write
from cmommt.sim.batch import simulate_batch
from cmommt.sim.simulator import simulate
from cmommt.training.config import TrainConfig

#: Columns of ``curve.csv``; fitness is the mean A-metric (higher is better).
CURVE_COLUMNS = ("generation", "evaluations", "env_steps", "best_fitness", "mean_fitness",
                 "selection_fitness", "sigma", "wall_time_s")

CHECKPOINT = "checkpoint.pkl"
CHECKPOINT_VERSION = 1

ProgressFn = Callable[[int, int, str], None]


def _require_cma() -> Any:
    try:
        import cma
    except ModuleNotFoundError:
        raise UsageError("train: needs the optional 'train' extra (the cma package): "
                         "pip install 'cmommt[train]'") from None
    return cma


class _Normal:
    """CMA-ES's sampler with its own generator, so a checkpoint holds its state."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


# ---------------------------------------------------------------------- scoring

def episode_metric(policy: Policy, scenario: Scenario, rollout: str = "simulate") -> float:
    """A-metric of one episode of ``policy`` (``rollout``: ``simulate`` or ``env``)."""
    controller = LearnedController(policy=policy)
    if rollout == "simulate":
        return simulate(scenario, controller).a_metric
    from cmommt.rl import CmommtParallelEnv, ControllerPolicy, run_episode

    env = CmommtParallelEnv(scenario, n_teammates=policy.spec.k_teammates,
                            n_targets=policy.spec.k_targets)
    result, _ = run_episode(env, ControllerPolicy(controller), seed=scenario.seed)
    return result.a_metric


def episode_metrics(policies: Sequence[Policy], scenarios: Sequence[Scenario],
                    rollout: str = "batch") -> np.ndarray:
    """``(len(policies), len(scenarios))`` A-metrics: every policy on every scenario.

    With ``rollout="batch"`` all the runs of one team shape (every policy on every
    scenario of that shape) go through one :func:`~cmommt.sim.batch.simulate_batch`
    call, each policy driving its own rows (:func:`~cmommt.controllers.learned.batch_policy`);
    otherwise each run is :func:`episode_metric`.  The numbers are the same either way.
    """
    out = np.empty((len(policies), len(scenarios)))
    if rollout != "batch":
        for c, pol in enumerate(policies):
            out[c] = [episode_metric(pol, sc, rollout) for sc in scenarios]
        return out
    shapes: dict[tuple[int, int], list[int]] = {}
    for e, sc in enumerate(scenarios):
        shapes.setdefault((sc.n_robots, sc.n_targets), []).append(e)
    for eps in shapes.values():
        runs = [scenarios[e] for _ in policies for e in eps]   # policy-major
        metric = simulate_batch(runs, batch_policy(policies, [len(eps)] * len(policies)),
                                record=False).a_metric
        out[:, eps] = metric.reshape(len(policies), len(eps))
    return out


def mean_metric(policy: Policy, scenarios: Sequence[Scenario], rollout: str = "batch") -> float:
    """Mean A-metric of ``policy`` over ``scenarios``."""
    return float(np.mean(episode_metrics([policy], scenarios, rollout)[0].tolist()))


def reference_metric(controller: str, scenarios: Sequence[Scenario]) -> float:
    """Mean A-metric of a registered controller (defaults) over ``scenarios``."""
    return float(np.mean([simulate(sc, make_controller(controller)).a_metric for sc in scenarios]))


# ---------------------------------------------------------------------- the run

@dataclass
class TrainState:
    """What a checkpoint holds (besides the strategy itself)."""

    generation: int = 0
    evaluations: int = 0
    env_steps: int = 0
    wall_time: float = 0.0
    best_selection: float = -np.inf
    best_generation: int = 0
    best_theta: np.ndarray | None = None
    reference: float = float("nan")
    rows: list[dict[str, Any]] | None = None


@dataclass(frozen=True)
class TrainOutcome:
    """Where a (possibly partial) run stands when :func:`train` returns."""

    out: Path
    generation: int
    finished: bool
    env_steps: int
    wall_time: float
    best_selection: float
    best_generation: int
    reference: float


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=CURVE_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if row[k] is None else row[k]) for k in CURVE_COLUMNS})
    atomic_write(path, lambda tmp: Path(tmp).write_text(buf.getvalue(), encoding="utf-8"),
                 suffix=".csv")


def _identity(config: TrainConfig) -> str:
    """What a checkpoint must match to be continued: all but the number of generations."""
    return config.replace(generations=1).to_json()


def _load_checkpoint(path: Path, config: TrainConfig) -> tuple[Any, TrainState]:
    try:
        with path.open("rb") as fh:
            data = pickle.load(fh)
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError) as exc:
        raise UsageError(f"out: cannot read the checkpoint {path} ({type(exc).__name__}); "
                         "delete it to start over") from None
    if not isinstance(data, dict) or data.get("version") != CHECKPOINT_VERSION:
        raise UsageError(f"out: {path} is not a checkpoint of this version of cmommt train; "
                         "delete it to start over")
    if data["config"] != _identity(config):
        raise UsageError(f"out: {path.parent} holds a training run of another "
                         "configuration; use a new --out folder (or the same config)")
    np.random.set_state(data["numpy_state"])
    return data["es"], data["state"]


def _save_checkpoint(path: Path, es: Any, state: TrainState, config: TrainConfig) -> None:
    blob = pickle.dumps({"version": CHECKPOINT_VERSION, "config": _identity(config), "es": es,
                         "state": state, "numpy_state": np.random.get_state()})
    atomic_write(path, lambda tmp: Path(tmp).write_bytes(blob), suffix=".pkl")


def train(config: TrainConfig, out: str | Path, *, command: str = "",
          max_seconds: float | None = None, progress: ProgressFn | None = None) -> TrainOutcome:
    """Run (or continue) the training run in folder ``out``.

    Parameters
    ----------
    config : TrainConfig
        The run's configuration; a folder holding a checkpoint of another configuration
        is refused.
    out : path
        The run's folder (created if missing; its parent must exist).
    command : str
        The command line, recorded in ``best.npz``'s provenance.
    max_seconds : float, optional
        Stop (checkpointed, continuable) after the generation that passes this much wall
        time in this call.
    progress : callable, optional
        ``progress(generation, generations, text)`` after every generation.
    """
    cma = _require_cma()
    out = Path(out)
    if not out.exists():
        if not out.parent.exists():
            raise UsageError(f"out: folder does not exist: {out.parent}")
        out.mkdir()
    elif not out.is_dir():
        raise UsageError(f"out: {out} is a file; give a folder")
    ckpt = out / CHECKPOINT
    spec = config.policy
    selection = config.selection_episodes()
    if ckpt.exists():
        es, state = _load_checkpoint(ckpt, config)
    else:
        opts = {"popsize": config.popsize, "seed": config.seed, "randn": _Normal(config.seed),
                "verbose": -9, "verb_log": 0, "verb_disp": 0}
        es = cma.CMAEvolutionStrategy(np.zeros(spec.n_params), config.sigma0, opts)
        state = TrainState(rows=[])
        # A fixed point of comparison for the curve: A-CMOMMT on the selection episodes.
        state.reference = reference_metric("acmommt", selection)
    # The effective configuration, generations included (a run may have been extended).
    atomic_write(out / "config.toml",
                 lambda tmp: Path(tmp).write_text(config.to_toml(), encoding="utf-8"),
                 suffix=".toml")
    assert state.rows is not None
    started = time.perf_counter()
    wall0 = state.wall_time
    while state.generation < config.generations:
        g = state.generation
        episodes = config.training_episodes(g)
        xs = es.ask()
        per_run = episode_metrics([Policy(spec, x) for x in xs], episodes, config.rollout)
        fits = [float(np.mean(row.tolist())) for row in per_run]
        es.tell(xs, [-f for f in fits])
        state.generation = g + 1
        state.evaluations += len(xs)
        state.env_steps += len(xs) * sum(sc.steps for sc in episodes)
        sel = None
        if state.generation % config.select_every == 0:
            for theta in (np.asarray(es.mean, dtype=float), np.asarray(xs[int(np.argmax(fits))])):
                pol = Policy(spec, theta)
                score = mean_metric(pol, selection, config.rollout)
                state.env_steps += sum(sc.steps for sc in selection)
                sel = score if sel is None else max(sel, score)
                if score > state.best_selection:
                    state.best_selection, state.best_generation = score, state.generation
                    state.best_theta = pol.theta.copy()
        state.wall_time = wall0 + time.perf_counter() - started
        state.rows.append({"generation": state.generation, "evaluations": state.evaluations,
                           "env_steps": state.env_steps, "best_fitness": max(fits),
                           "mean_fitness": float(np.mean(fits)), "selection_fitness": sel,
                           "sigma": float(es.sigma), "wall_time_s": round(state.wall_time, 3)})
        if sel is not None and state.best_generation == state.generation:
            _write_best(out / "best.npz", config, state, command)
        _write_csv(out / "curve.csv", state.rows)
        _save_checkpoint(ckpt, es, state, config)
        if progress is not None:
            progress(state.generation, config.generations,
                     f"best {max(fits):.3f} mean {np.mean(fits):.3f} "
                     f"selected {state.best_selection:.3f}")
        if max_seconds is not None and time.perf_counter() - started >= max_seconds:
            break
    return TrainOutcome(out, state.generation, state.generation >= config.generations,
                        state.env_steps, state.wall_time, float(state.best_selection),
                        state.best_generation, state.reference)


def _write_best(path: Path, config: TrainConfig, state: TrainState, command: str) -> None:
    assert state.best_theta is not None
    provenance = {"command": command, "config_toml": config.to_toml(),
                  "cmommt_version": source_version(), "generation": state.best_generation,
                  "selection_fitness": state.best_selection, "env_steps": state.env_steps,
                  "wall_time_s": round(state.wall_time, 1), "trainer": "cma-es"}
    Policy(config.policy, state.best_theta, provenance).save(path)


def read_curve(path: str | Path) -> list[dict[str, float | None]]:
    """The rows of a ``curve.csv`` as numbers (``None`` for empty cells)."""
    with Path(path).open(encoding="utf-8", newline="") as fh:
        return [{k: (float(v) if v != "" else None) for k, v in row.items()}
                for row in csv.DictReader(fh)]
