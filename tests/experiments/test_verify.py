"""``cmommt results DB --verify N``: stored runs rerun bit for bit, a changed one is caught."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from cmommt.experiments.verify import pick

from .conftest import CONTROLLERS, cli, tiny_args


@pytest.fixture()
def store(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> Path:
    out = tmp_path / "s"
    assert cli(capsys, *tiny_args(out, "--workers", "1", runs=2))[0] == 0
    return out / "results.sqlite"


def test_stored_runs_rerun_equal(store: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, err = cli(capsys, "results", str(store), "--verify", "3")
    assert code == 0, err
    n = 3 * len(CONTROLLERS.split(","))
    assert f"{n} of {n} rerun(s) equal the store" in err


def test_a_changed_row_is_caught(store: Path, capsys: pytest.CaptureFixture[str]) -> None:
    conn = sqlite3.connect(store)
    with conn:  # the first run of the random baseline, which --verify always picks
        conn.execute("UPDATE runs SET a_metric = a_metric / 2 + 0.25 WHERE controller = "
                     "'random' AND n_robots = 1 AND work_radius = 1000 AND run_index = 0")
    conn.close()
    code, err = cli(capsys, "results", str(store), "--verify", "2")
    lines = [ln for ln in err.strip().splitlines() if "error" in ln]
    assert code == 1 and len(lines) == 1, err
    assert "verify: 1 of" in lines[0] and "differ from the store" in lines[0]


def test_bad_count_is_one_line(store: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, err = cli(capsys, "results", str(store), "--verify", "0")
    assert code == 2 and err.strip().splitlines()[-1].endswith(
        "verify: must be an integer in [1, 1000], got 0")


def test_pick_spreads_and_skips_time_limit_hits() -> None:
    rows = [{"controller": c, "n_robots": 1, "n_targets": 4, "work_radius": 1000.0,
             "run_index": i, "time_limit_hits": int(c == "b" and i == 9)}
            for c in ("a", "b") for i in range(10)]
    chosen = pick(rows, 3)
    assert [(r["controller"], r["run_index"]) for r in chosen] == [
        ("a", 0), ("a", 4), ("a", 9), ("b", 0), ("b", 4), ("b", 8)]
    assert len(pick(rows, 50)) == 19  # every eligible run, no repeats
    assert [r["run_index"] for r in pick(rows, 1)] == [0, 0]


def test_a_rerun_that_hit_a_time_limit_is_not_counted_equal(
        store: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    import cmommt.experiments.verify as verify_mod

    def fake(runs, knowledge, n, progress=None):
        row = {"controller": "mpc", "n_robots": 1, "n_targets": 4, "work_radius": 1000.0,
               "run_index": 0, "stored": 0.5}
        return [{**row, "rerun": 0.5, "equal": True, "hits": 0},
                {**row, "run_index": 1, "rerun": 0.25, "equal": False, "hits": 3}]

    monkeypatch.setattr(verify_mod, "verify", fake)
    code, err = cli(capsys, "results", str(store), "--verify", "1")
    assert code == 0, err
    assert "1 of 2 rerun(s) equal the store; 1 differ after hitting a time limit" in err
