"""``cmommt train``'s configuration and command line; none of this needs the ``train`` extra."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from cmommt.cli.main import main
from cmommt.errors import ConfigError
from cmommt.experiments.seeding import run_seed
from cmommt.training.config import TrainConfig, load_train_config, train_config_from_dict

CLI = [sys.executable, "-m", "cmommt"]


def test_default_config_round_trips_through_toml(tmp_path: Path):
    cfg = TrainConfig()
    path = tmp_path / "t.toml"
    path.write_text(cfg.to_toml())
    assert load_train_config(path) == cfg
    custom = cfg.replace(teams=((1, 2), (4, 9)), select_radii=(3000.0,), rollout="env")
    path.write_text(custom.to_toml())
    assert load_train_config(path) == custom


@pytest.mark.parametrize("data, message", [
    ({"train": {"popsize": 1}}, "train.popsize: must be an integer in [2, 10000], got 1"),
    ({"train": {"popsiz": 8}}, "train.popsiz: unknown key (did you mean 'popsize'?)"),
    ({"policy": {"k_targets": 0}}, "policy.k_targets: must be an integer in [1, 64], got 0"),
    ({"policy": {"hidden": 3}}, "policy.hidden: unknown key"),
    ({"train": {"train_seed_base": 0}}, "train.train_seed_base: must be an integer in [1, "),
    ({"train": {"select_seed_base": 101}}, "train.select_seed_base: must differ from "
                                           "train_seed_base (101)"),
    ({"train": {"teams": [[2, 8], [3]]}}, "train.teams: must be a list of [n_robots, n_targets]"),
    ({"train": {"teams": [[0, 8]]}}, "train.teams.n_robots: must be an integer in [1, 64], got 0"),
    ({"train": {"radius_max": 4000.0}}, "train.radius_max: must be >= radius_min (5000)"),
    ({"train": {"radius_min": 600.0, "radius_max": 900.0}},
     "train.radius_min: gives an invalid scenario (work_radius: must be > 707.107"),
    ({"train": {"rollout": "gym"}}, "train.rollout: must be one of 'batch', 'simulate', 'env'"),
    ({"train": {"seed": 0}}, "train.seed: must be an integer in [1, 4294967295], got 0"),
    ({"scenario": {}}, "scenario: unknown key; allowed keys: policy, train"),
    ({"train": 3}, "train: must be a table"),
])
def test_bad_fields_are_one_line_naming_the_field(data, message):
    with pytest.raises(ConfigError) as err:
        train_config_from_dict(data)
    assert str(err.value).startswith(message) and "\n" not in str(err.value), str(err.value)


def test_seeds_are_disjoint_from_the_study_and_from_each_other():
    cfg = TrainConfig()
    study = {run_seed(0, i) for i in range(32)}
    train = {sc.seed for g in range(cfg.generations) for sc in cfg.training_episodes(g)}
    select = {sc.seed for sc in cfg.selection_episodes()}
    assert len(train) == cfg.generations * cfg.episodes  # a fresh seed per episode
    assert not train & study and not select & study and not train & select


def test_training_episodes_mix_teams_and_radii_deterministically():
    cfg = TrainConfig()
    eps = [sc for g in range(20) for sc in cfg.training_episodes(g)]
    assert eps == [sc for g in range(20) for sc in TrainConfig().training_episodes(g)]
    assert {(sc.n_robots, sc.n_targets) for sc in eps} == set(cfg.teams)
    radii = [sc.work_radius for sc in eps]
    assert min(radii) >= cfg.radius_min and max(radii) <= cfg.radius_max
    assert min(radii) < 8000 and max(radii) > 30000  # log-uniform over the whole range
    sel = cfg.selection_episodes()
    assert len(sel) == len(cfg.teams) * len(cfg.select_radii) * cfg.select_runs
    assert {sc.work_radius for sc in sel} == set(cfg.select_radii)


def one_line_exit_2(args: list[str], cwd: Path, needle: str) -> None:
    before = sorted(p.name for p in cwd.iterdir())
    p = subprocess.run([*CLI, *args], capture_output=True, text=True, cwd=cwd, timeout=120)
    assert p.returncode == 2, (p.returncode, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in p.stderr, p.stderr
    assert sorted(p.name for p in cwd.iterdir()) == before  # nothing written


@pytest.mark.parametrize("toml, args, needle", [
    ("[train]\npopsize = 0\n", ["--out", "run"], "train.popsize: must be an integer"),
    ("[train\n", ["--out", "run"], "config: malformed TOML"),
    ("", [], "out: give the run's folder with --out DIR"),
    ("", ["--out", "missing/run"], "out: folder does not exist"),
    ("", ["--out", "run", "--max-minutes", "0"], "max-minutes: must be > 0"),
    ("", ["--write-config", "t.txt"], "write-config: expected a .toml file name"),
    ("", ["--out", "run", "--seed", "0"], "argument --seed: must be in [1, 4294967295]"),
], ids=["field", "toml", "no-out", "no-folder", "minutes", "write-suffix", "seed"])
def test_train_bad_input(toml, args, needle, tmp_path: Path):
    config = tmp_path.parent / f"{tmp_path.name}.toml"
    config.write_text(toml)
    one_line_exit_2(["train", "--config", str(config), *args], tmp_path, needle)


def test_missing_config_file(tmp_path: Path):
    one_line_exit_2(["train", "--config", "nope.toml", "--out", "run"], tmp_path,
                    "config: file not found: nope.toml")


def test_without_the_extra_training_stops_at_once(tmp_path: Path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "cma", None)  # as if cma were not installed
    monkeypatch.chdir(tmp_path)
    assert main(["train", "--out", "run"]) == 2
    assert "needs the optional 'train' extra" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
    # --write-config needs no extra; the dry run shows its plan, then says in one line
    # that the run itself could not start (exit 2), as the real run does.
    assert main(["train", "--write-config", "t.toml"]) == 0
    assert load_train_config(tmp_path / "t.toml") == TrainConfig()
    capsys.readouterr()
    assert main(["train", "--config", "t.toml", "--out", "run", "--dry-run"]) == 2
    captured = capsys.readouterr()
    out, err = captured.out, captured.err.strip().splitlines()
    assert "188 parameters" in out and "run_seed(101, e)" in out and "run_seed(202, i)" in out
    assert len(err) == 1 and "needs the optional 'train' extra" in err[0]
    assert "pip install 'cmommt[train]'" in err[0]
    assert not (tmp_path / "run").exists()
    monkeypatch.delitem(sys.modules, "cma")
    assert main(["train", "--config", "t.toml", "--out", "run", "--dry-run"]) == 0
