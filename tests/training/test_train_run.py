"""Training on a tiny budget: runs only where the optional ``train`` extra (cma) is installed."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("cma")

from cmommt.cli.main import main  # noqa: E402
from cmommt.controllers import make_controller  # noqa: E402
from cmommt.controllers.learned import Policy, PolicySpec, load_policy  # noqa: E402
from cmommt.errors import UsageError  # noqa: E402
from cmommt.sim.simulator import simulate  # noqa: E402
from cmommt.training.config import TrainConfig  # noqa: E402
from cmommt.training.trainer import (CURVE_COLUMNS, episode_metrics, mean_metric,  # noqa: E402
                                     train)

TINY = TrainConfig(policy=PolicySpec(k_targets=2, k_teammates=1, hidden_target=3,
                                     hidden_teammate=2, hidden_self=2),
                   generations=4, popsize=4, episodes=2, steps=25, select_every=2,
                   select_runs=1, select_radii=(5000.0,), teams=((2, 4), (1, 2)))


def rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_tiny_run_writes_curve_policy_and_counts_steps(tmp_path: Path):
    out = train(TINY, tmp_path / "run", command="cmommt train --out run")
    assert out.finished and out.generation == 4
    curve = rows(tmp_path / "run" / "curve.csv")
    assert list(curve[0]) == list(CURVE_COLUMNS) and len(curve) == 4
    per_gen = TINY.popsize * TINY.episodes * TINY.steps
    n_sel = len(TINY.selection_episodes()) * TINY.steps
    assert [int(r["env_steps"]) for r in curve] == [per_gen, 2 * per_gen + 2 * n_sel,
                                                    3 * per_gen + 2 * n_sel,
                                                    4 * per_gen + 4 * n_sel]
    assert [r["selection_fitness"] != "" for r in curve] == [False, True, False, True]
    for r in curve:
        assert 0 <= float(r["mean_fitness"]) <= float(r["best_fitness"]) <= 1
    # The kept policy is the best scored one, and scores the same when rerun.
    best = load_policy(tmp_path / "run" / "best.npz")
    assert best.spec == TINY.policy
    assert best.provenance["command"] == "cmommt train --out run"
    assert best.provenance["selection_fitness"] == max(float(r["selection_fitness"])
                                                       for r in curve if r["selection_fitness"])
    assert mean_metric(best, TINY.selection_episodes()) == best.provenance["selection_fitness"]
    ctrl = make_controller("learned", {"weights": str(tmp_path / "run" / "best.npz")})
    assert 0 <= simulate(TINY.selection_episodes()[0], ctrl).a_metric <= 1


def test_interrupted_run_continues_to_the_same_numbers(tmp_path: Path):
    train(TINY, tmp_path / "straight")
    partial = train(TINY.replace(generations=1), tmp_path / "resumed")
    assert partial.finished and partial.generation == 1
    # Continue with a time limit of zero: stops after one more generation.
    assert train(TINY, tmp_path / "resumed", max_seconds=0.0).generation == 2
    train(TINY, tmp_path / "resumed")
    a, b = rows(tmp_path / "straight" / "curve.csv"), rows(tmp_path / "resumed" / "curve.csv")
    drop = lambda rs: [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rs]
    assert drop(a) == drop(b)
    assert load_policy(tmp_path / "straight" / "best.npz").digest() == \
        load_policy(tmp_path / "resumed" / "best.npz").digest()


def test_another_config_in_the_same_folder_is_refused(tmp_path: Path):
    train(TINY.replace(generations=1), tmp_path / "run")
    with pytest.raises(UsageError, match="holds a training run of another configuration"):
        train(TINY.replace(seed=2), tmp_path / "run")


def test_env_rollout_scores_the_same_as_simulate():
    pytest.importorskip("pettingzoo")
    pol = Policy(TINY.policy, 0.5 * np.random.default_rng(3).standard_normal(TINY.policy.n_params))
    eps = TINY.training_episodes(0) + TINY.selection_episodes()
    assert mean_metric(pol, eps, "env") == mean_metric(pol, eps, "simulate")


def test_batch_rollout_scores_every_candidate_as_simulate_does():
    # Several candidates, two team shapes interleaved, the selection's fixed radius and
    # the training episodes' log-uniform ones: each run's A-metric to the bit.
    rng = np.random.default_rng(5)
    pols = [Policy(TINY.policy, 0.5 * rng.standard_normal(TINY.policy.n_params))
            for _ in range(3)]
    eps = TINY.training_episodes(0) + TINY.training_episodes(1) + TINY.selection_episodes()
    assert len({(sc.n_robots, sc.n_targets) for sc in eps}) == 2
    batch = episode_metrics(pols, eps, "batch")
    np.testing.assert_array_equal(batch, episode_metrics(pols, eps, "simulate"))
    assert mean_metric(pols[1], eps, "batch") == mean_metric(pols[1], eps, "simulate")


def test_batch_and_simulate_rollouts_train_the_same_run(tmp_path: Path):
    cfg = TINY.replace(generations=2)
    train(cfg.replace(rollout="batch"), tmp_path / "batch")
    train(cfg.replace(rollout="simulate"), tmp_path / "simulate")
    drop = lambda rs: [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rs]
    assert drop(rows(tmp_path / "batch" / "curve.csv")) == \
        drop(rows(tmp_path / "simulate" / "curve.csv"))
    assert load_policy(tmp_path / "batch" / "best.npz").digest() == \
        load_policy(tmp_path / "simulate" / "best.npz").digest()


def test_cli_trains_and_plots(tmp_path: Path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "t.toml").write_text(TINY.replace(generations=2).to_toml())
    assert main(["train", "--config", "t.toml", "--out", "run", "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "finished at generation 2/2" in text and "selected: generation 2" in text
    for name in ("config.toml", "curve.csv", "checkpoint.pkl", "best.npz", "curve.png"):
        assert (tmp_path / "run" / name).is_file(), name
    assert (tmp_path / "run" / "curve.png").read_bytes()[:4] == b"\x89PNG"
    # Rerunning a finished run trains nothing more.
    assert main(["train", "--config", "t.toml", "--out", "run", "--no-progress"]) == 0
    assert len(rows(tmp_path / "run" / "curve.csv")) == 2
