"""`cmommt results`: the store header, --paired on a fig2 store, and CSVs without ``nan``."""

from __future__ import annotations

import csv
import sqlite3
from pathlib import Path

import pytest

from .conftest import cli, tiny_args


def _fig2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> Path:
    out = tmp_path / "f2"
    code, err = cli(capsys, "experiment", "fig2", "--robots", "1", "--horizons", "3",
                    "--runs", "2", "--backends", "highs", "--workers", "1", "--out", str(out),
                    "--no-progress")
    assert code == 0, err
    return out / "results.sqlite"


def test_paired_on_a_fig2_store_is_an_error(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    db = _fig2(tmp_path, capsys)
    code, err = cli(capsys, "results", str(db), "--paired", "highs")
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cmommt results: error: paired: ")
    assert "solve times" in lines[0]
    code, err = cli(capsys, "results", str(db))
    assert code == 0 and "2 solve(s)" in err


def test_header_counts_the_solver_calls_of_the_runs(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "m"
    code, err = cli(capsys, "experiment", "fig3", "--controllers", "mpc,random", "--robots", "1",
                    "--work-radius", "5000", "--runs", "1", "--steps", "3", "--out", str(out),
                    "--workers", "1", "--no-progress")
    assert code == 0, err
    db = out / "results.sqlite"
    with sqlite3.connect(db) as conn:
        calls = conn.execute("SELECT SUM(solver_calls) FROM runs").fetchone()[0]
    assert calls == 3  # one robot, one solve per step
    code, err = cli(capsys, "results", str(db))
    assert code == 0
    assert f"2 run(s) with {calls} solver call(s)" in err.splitlines()[0]


def test_points_and_raw_csv_leave_missing_numbers_empty(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r"
    assert cli(capsys, *tiny_args(out, "--workers", "1", runs=1))[0] == 0
    db = out / "results.sqlite"
    files = {"points": tmp_path / "points.csv", "raw": tmp_path / "raw.csv",
             "report": out / "fig3_points.csv"}
    assert cli(capsys, "results", str(db), "--csv", str(files["points"]))[0] == 0
    assert cli(capsys, "results", str(db), "--csv", str(files["raw"]), "--raw")[0] == 0
    for name, path in files.items():
        with path.open() as fh:
            rows = list(csv.DictReader(fh))
        cells = [v for r in rows for v in r.values()]
        assert "nan" not in {c.lower() for c in cells}, name
        assert "" in cells, name  # one run per point: no s.e.; no solver: no solve times
    with files["points"].open() as fh:
        assert next(csv.DictReader(fh))["a_se"] == ""
