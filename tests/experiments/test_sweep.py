"""Store, resume, determinism across worker counts and engines, and `cmommt results`."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cmommt.experiments.definitions import Definition, Grid, plan_runs
from cmommt.experiments.seeding import run_seed
from cmommt.experiments.store import stored_count

from .conftest import CONTROLLERS, cli, n_tiny, stable, stored_rows, tiny_args


def test_run_seed_is_the_spawned_child_and_ignores_the_point() -> None:
    for base in (0, 7, 2**40):
        children = np.random.SeedSequence(base).spawn(5)
        for i, child in enumerate(children):
            assert run_seed(base, i) == int(child.generate_state(1, np.uint64)[0] >> np.uint64(1))
    assert len({run_seed(0, i) for i in range(100)}) == 100
    specs = plan_runs(Definition("fig3", steps=20), Grid(("random", "acmommt"),
                      ((1, 4), (2, 8)), radii=(1000.0, 8000.0), runs=3))
    for i in range(3):
        assert {s.seed for s in specs if s.run_index == i} == {run_seed(0, i)}


def test_rows_resume_and_extend(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "o"
    code, _ = cli(capsys, *tiny_args(out, "--workers", "2"))
    assert code == 0
    rows = stored_rows(out / "results.sqlite")
    assert len(rows) == n_tiny() == stored_count(out / "results.sqlite")
    assert stored_count(out / "absent.sqlite") == 0 and stored_count(out / "report.md") == 0
    with pytest.raises(ValueError, match="table"):
        stored_count(out / "results.sqlite", "nope")
    first = rows[0]
    assert first["package_version"] and len(first["definition_hash"]) == 16
    assert 0.0 <= first["a_metric"] <= 1.0 and first["steps"] == 20
    # Same command again: nothing new is computed, nothing duplicated.
    code, err = cli(capsys, *tiny_args(out, "--workers", "2"))
    assert code == 0 and "0 new run(s)" in err
    assert stable(stored_rows(out / "results.sqlite")) == stable(rows)
    # More runs per point extend the same store (the grid is not part of the definition).
    code, err = cli(capsys, *tiny_args(out, "--workers", "2", runs=4))
    assert code == 0 and f"{n_tiny(4) - n_tiny(3)} new run(s)" in err
    assert len(stored_rows(out / "results.sqlite")) == n_tiny(4)
    for name in ("report.md", "fig3.png", "fig3_by_team.png", "fig3_points.csv"):
        assert (out / name).stat().st_size > 0
    report = (out / "report.md").read_text()
    assert "cmommt experiment fig3" in report and "0.715" in report or "acmommt" not in CONTROLLERS


def test_one_and_two_workers_store_identical_rows(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    a, b = tmp_path / "w1", tmp_path / "w2"
    assert cli(capsys, *tiny_args(a, "--workers", "1"))[0] == 0
    assert cli(capsys, *tiny_args(b, "--workers", "2", "--batch", "1"))[0] == 0
    ra, rb = stored_rows(a / "results.sqlite"), stored_rows(b / "results.sqlite")
    assert len(ra) == n_tiny()
    assert stable(ra) == stable(rb)


@pytest.mark.slow  # a local Ray starts in ~10 s; the cluster test covers Ray too
def test_ray_engine_matches_local(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                  monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("ray")
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    a, b = tmp_path / "local", tmp_path / "ray"
    assert cli(capsys, *tiny_args(a, "--workers", "2"))[0] == 0
    code, err = cli(capsys, *tiny_args(b, "--engine", "ray", "--workers", "2"))
    assert code == 0, err
    assert stable(stored_rows(a / "results.sqlite")) == stable(stored_rows(b / "results.sqlite"))


@pytest.mark.slow  # test_rows_resume_and_extend resumes quickly; this kills a real sweep
def test_sigkill_mid_sweep_then_resume(tmp_path: Path) -> None:
    out, runs = tmp_path / "k", 20
    db = out / "results.sqlite"
    args = [sys.executable, "-m", "cmommt", *tiny_args(out, "--workers", "1", "--batch", "1",
                                                      runs=runs)]
    args[args.index("--steps") + 1] = "150"  # long enough runs to catch the sweep mid-way
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while stored_count(db) < 3 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.poll() is None, "sweep finished before it could be killed"
        proc.send_signal(signal.SIGKILL)  # the parent only, as a crash would
        proc.wait(timeout=10)
    finally:
        try:  # the orphaned workers we started
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    partial = stored_count(db)
    assert 0 < partial < n_tiny(runs)
    done = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    rows = stored_rows(db)
    assert len(rows) == n_tiny(runs)
    keys = [(r["controller"], r["n_robots"], r["work_radius"], r["run_index"]) for r in rows]
    assert len(set(keys)) == len(keys)


def test_results_table_and_csv(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r"
    assert cli(capsys, *tiny_args(out, "--workers", "1"))[0] == 0
    db = out / "results.sqlite"
    csv_path = tmp_path / "points.csv"
    capsys.readouterr()
    code = __import__("cmommt.cli.main", fromlist=["main"]).main(
        ["results", str(db), "--csv", str(csv_path)])
    captured = capsys.readouterr()
    assert code == 0
    assert "mean A" in captured.out and "random" in captured.out
    with csv_path.open() as fh:
        points = list(csv.DictReader(fh))
    assert len(points) == n_tiny() // 3
    assert {"a_mean", "a_se", "n"} <= set(points[0]) and points[0]["n"] == "3"
    raw = tmp_path / "raw.csv"
    assert cli(capsys, "results", str(db), "--csv", str(raw), "--raw")[0] == 0
    with raw.open() as fh:
        assert len(list(csv.DictReader(fh))) == n_tiny()
    assert not list(tmp_path.glob(".*.csv*"))  # no temporary files left behind


def test_fig4_examples(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "f4"
    ctrl = CONTROLLERS.split(",")[-1]
    code, err = cli(capsys, "experiment", "fig4", "--controllers", ctrl, "--steps", "20",
                    "--out", str(out), "--workers", "1", "--no-progress")
    assert code == 0, err
    assert (out / f"fig4_{ctrl}_r20000.png").stat().st_size > 0
    assert len(list(out.glob("fig4_*.npz"))) == 2
    assert len(stored_rows(out / "results.sqlite")) == 2


def test_study_grid_and_paired_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The decentralized-MPC study: the issue's 3 teams x 3 radii, and a report that pairs
    every controller with A-CMOMMT on shared seeds."""
    out = tmp_path / "st"
    code, err = cli(capsys, "experiment", "study", "--controllers", "random,acmommt",
                    "--runs", "2", "--steps", "15", "--out", str(out), "--workers", "1",
                    "--no-progress")
    assert code == 0, err
    rows = stored_rows(out / "results.sqlite")
    assert {(r["n_robots"], r["n_targets"]) for r in rows} == {(2, 8), (3, 3), (5, 20)}
    assert {r["work_radius"] for r in rows} == {5000.0, 20000.0, 50000.0}
    assert len(rows) == 2 * 9 * 2
    report = (out / "report.md").read_text()
    assert "## Paired against acmommt" in report
    by = {(r["controller"], r["n_robots"], r["work_radius"], r["run_index"]): r["a_metric"]
          for r in rows}
    # The paired difference printed for random at 3/3, R 5000 is the mean of per-seed ones.
    diff = np.mean([by[("random", 3, 5000.0, i)] - by[("acmommt", 3, 5000.0, i)]
                    for i in range(2)])
    line = next(ln for ln in report.splitlines()
                if ln.startswith("| random | acmommt | 3 | 3 | 5000 |"))
    assert f"{diff:+.4f}" in line
    # Fixed teams: --robots picks among them; any other team size is a usage error.
    code, err = cli(capsys, "experiment", "study", "--robots", "4", "--out", str(out))
    assert code == 2 and "robots:" in err and "n_R = 2, 3, 5" in err
    code, err = cli(capsys, "experiment", "study", "--controllers", "random", "--robots", "3",
                    "--runs", "3", "--steps", "15", "--out", str(out), "--workers", "1",
                    "--no-progress")
    assert code == 0, err
    new = [r for r in stored_rows(out / "results.sqlite") if r["run_index"] == 2]
    assert {(r["controller"], r["n_robots"]) for r in new} == {("random", 3)}


def test_progress_bars_stay_out_of_redirected_stderr(tmp_path):
    """docs/experiments.md: progress is shown on a terminal.  With stderr a file, the
    sweep and its bounds write their plan and summary lines, and no bar."""
    log = tmp_path / "err.log"
    with open(log, "wb") as fh:
        p = subprocess.run([sys.executable, "-m", "cmommt",
                            *tiny_args(tmp_path / "q", "--workers", "1", runs=2)],
                           stdout=subprocess.DEVNULL, stderr=fh, timeout=300)
    text = log.read_text(encoding="utf-8")
    assert p.returncode == 0, text
    assert "new run(s)" in text and "bounds of" in text
    assert "━" not in text and "ETA" not in text, text
