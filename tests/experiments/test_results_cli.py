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


@pytest.fixture(scope="module")
def made_store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    import subprocess
    import sys

    out = tmp_path_factory.mktemp("made") / "q"
    subprocess.run([sys.executable, "-m", "cmommt", *tiny_args(out, "--workers", "1", runs=2)],
                   check=True, capture_output=True, timeout=300)
    db = out / "results.sqlite"
    assert not db.with_name(db.name + "-wal").exists()  # the writer cleaned up
    return db


def _copy(src: Path, folder: Path, name: str = "s.sqlite") -> Path:
    folder.mkdir(exist_ok=True)
    dst = folder / name
    dst.write_bytes(src.read_bytes())
    return dst


def _damage(db: Path, how: str) -> None:
    data = bytearray(db.read_bytes())
    if how == "truncated":
        db.write_bytes(bytes(data[: len(data) // 2]))
    elif how == "overwritten":
        page = 4096
        data[2 * page:3 * page] = b"\xff" * page
        db.write_bytes(bytes(data))


@pytest.mark.parametrize("args", [[], ["--paired", "random"], ["--csv", "p.csv"]],
                         ids=["table", "paired", "csv"])
def test_reading_a_store_leaves_no_file_beside_it(made_store, tmp_path, args, capsys,
                                                   monkeypatch):
    db = _copy(made_store, tmp_path / "s")
    monkeypatch.chdir(tmp_path)
    code, err = cli(capsys, "results", str(db), *args)
    assert code == 0, err
    assert sorted(p.name for p in db.parent.iterdir()) == ["s.sqlite"]


@pytest.mark.parametrize("how", ["truncated", "overwritten"])
def test_a_damaged_store_is_reported_as_damaged(made_store, tmp_path, how, capsys):
    db = _copy(made_store, tmp_path / "s")
    _damage(db, how)
    for args in (["results", str(db)],
                 tiny_args(tmp_path / "o", "--db", str(db), "--workers", "1", runs=2)):
        code, err = cli(capsys, *args)
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1, err
        assert f"db: {db} is damaged (SQLite: " in lines[-1], err
        assert sorted(p.name for p in db.parent.iterdir()) == ["s.sqlite"]


@pytest.mark.parametrize("content, needle", [
    (b"\xff\xfe not sqlite" * 100, "is not a cmommt results store"),
    (b"", "is not a cmommt results store"),
])
def test_a_file_that_is_no_store_is_said_so(tmp_path, content, needle, capsys):
    db = tmp_path / "s" / "x.sqlite"
    db.parent.mkdir()
    db.write_bytes(content)
    code, err = cli(capsys, "results", str(db))
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in db.parent.iterdir()) == ["x.sqlite"]


def test_a_plain_sqlite_file_is_no_store_and_stays_untouched(tmp_path, capsys):
    db = tmp_path / "s" / "other.sqlite"
    db.parent.mkdir()
    con = sqlite3.connect(db)
    con.execute("PRAGMA journal_mode=WAL")
    con.execute("create table t (x)")
    con.commit()
    con.close()
    before = db.read_bytes()
    code, err = cli(capsys, "results", str(db))
    assert code == 2 and "is not a cmommt results store" in err
    assert db.read_bytes() == before
    assert sorted(p.name for p in db.parent.iterdir()) == ["other.sqlite"]


@pytest.mark.parametrize("csv_path, needle", [
    ("/proc/x.csv", "csv: cannot write to /proc"),
    ("{tmp}/no/such/dir/p.csv", "csv: "),
])
def test_csv_destination_is_checked_before_the_table_is_printed(made_store, tmp_path, capsys,
                                                                csv_path, needle):
    code, err = cli(capsys, "results", str(made_store),
                    "--csv", csv_path.replace("{tmp}", str(tmp_path)))
    out = capsys.readouterr().out
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1
    assert out == ""
