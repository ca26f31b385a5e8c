"""The batched benchmark's script runs and prints what docs/rl.md quotes (tiny sizes)."""

import json

import pytest

from benchmark_scripts import load_benchmark


@pytest.fixture(scope="module")
def bench():
    return load_benchmark("bench_batch")


def test_batch_table_has_every_b_and_the_loop(bench, tmp_path, capsys):
    out = tmp_path / "b.json"
    bench.main(["batch", "--steps", "3", "--batches", "1,3", "--repeats", "2",
                "--loop-episodes", "1", "--json", str(out)])
    text = capsys.readouterr().out
    rows = {line.split()[0] for line in text.splitlines() if line.strip()}
    assert {"1", "3", "loop"} <= rows and text.startswith("load average")
    data = json.loads(out.read_text())
    assert all(len(v) == 2 and min(v) > 0 for v in data["rates"].values())


def test_train_scoring_compares_both_rollouts(bench, capsys):
    pytest.importorskip("cma")
    bench.main(["train", "--steps", "2", "--repeats", "1"])
    text = capsys.readouterr().out
    assert "batch: median" in text and "simulate: median" in text and "ratio" in text
