"""Every bad-input path: one line on stderr naming the field, exit status 2."""

from __future__ import annotations

import hashlib
import json
import socket
import sqlite3
from pathlib import Path

import pytest

from .conftest import cli, stored_rows, tiny_args


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    return lines[0]


@pytest.mark.parametrize("args, field", [
    (["experiment", "nope"], "NAME"),
    (["experiment", "fig3", "--controllers", "nope"], "controllers"),
    (["experiment", "fig3", "--controllers", ""], "--controllers"),
    (["experiment", "fig3", "--robots", ""], "--robots"),
    (["experiment", "fig3", "--robots", "1,,2"], "--robots"),
    (["experiment", "fig3", "--robots", "1,x"], "--robots"),
    (["experiment", "fig3", "--work-radius", "1000,abc"], "--work-radius"),
    (["experiment", "fig3", "--controllers", "random", "--work-radius", "100"], "work_radius"),
    (["experiment", "fig3", "--controllers", "random", "--robots", "0"], "robots"),
    (["experiment", "fig3", "--runs", "0"], "--runs"),
    (["experiment", "fig3", "--steps", "x"], "--steps"),
    (["experiment", "fig3", "--controllers", "random", "--param", "random.nope=1"],
     "controller.nope"),
    (["experiment", "fig3", "--controllers", "random", "--param", "acmommt.k=1"], "param"),
    (["experiment", "fig3", "--controllers", "random", "--param", "speed=1"], "param"),
    (["experiment", "fig3", "--engine", "nope"], "--engine"),
    (["experiment", "fig4", "--robots", "2"], "robots"),
    (["experiment", "fig3", "--horizons", "3"], "horizons"),
    (["results", "/nonexistent/store.sqlite"], "db"),
])
def test_bad_flag(tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str],
                  field: str) -> None:
    code, err = cli(capsys, *args, "--out", str(tmp_path / "o")) if args[0] == "experiment" \
        else cli(capsys, *args)
    assert code == 2
    assert field in _one_line(err)
    assert not (tmp_path / "o").exists()


def test_not_a_store(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    junk = tmp_path / "junk.sqlite"
    junk.write_text("not a database\n")
    code, err = cli(capsys, "results", str(junk))
    assert code == 2 and "db" in _one_line(err)


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture()
def made_store(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> Path:
    out = tmp_path / "s"
    assert cli(capsys, *tiny_args(out, "--workers", "1", runs=1))[0] == 0
    return out


def test_store_of_another_definition_is_refused_untouched(
        made_store: Path, capsys: pytest.CaptureFixture[str]) -> None:
    db = made_store / "results.sqlite"
    before, rows = _digest(db), stored_rows(db)
    args = tiny_args(made_store, "--workers", "1", runs=1)
    args[args.index("--steps") + 1] = "21"
    code, err = cli(capsys, *args)
    assert code == 2
    line = _one_line(err)
    assert "db" in line and "steps=20 vs 21" in line
    assert _digest(db) == before and stored_rows(db) == rows


def _rewrite_params(db: Path, controller: str, edit: dict) -> None:
    conn = sqlite3.connect(db)
    with conn:
        for rid, text in conn.execute("SELECT id, controller_params FROM runs WHERE "
                                      "controller = ?", (controller,)).fetchall():
            conn.execute("UPDATE runs SET controller_params = ? WHERE id = ?",
                         (json.dumps({**json.loads(text), **edit}), rid))
    conn.close()


@pytest.mark.parametrize("edit, words", [
    ({"speed": 123.0}, ["param.random.speed", "speed = 123.0", "a changed default"]),
    ({"no_such_field": 1}, ["param.random", "does not know"]),
])
def test_resume_refuses_runs_of_other_parameters(
        made_store: Path, capsys: pytest.CaptureFixture[str], edit: dict,
        words: list[str]) -> None:
    """A changed default must not mix two controllers in one store (the definition hash
    pins only the parameters given on the command line)."""
    db = made_store / "results.sqlite"
    _rewrite_params(db, "random", edit)
    before, rows = _digest(db), stored_rows(db)
    code, err = cli(capsys, *tiny_args(made_store, "--workers", "1", runs=2))
    assert code == 2
    line = _one_line(err)
    assert all(w in line for w in words), line
    assert _digest(db) == before and stored_rows(db) == rows


def test_a_field_an_old_row_lacks_is_read_as_what_its_absence_meant(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Rows stored before ``solver_tuning`` existed ran untuned; ``mpc`` tunes by default
    now, so resuming them must be refused, and their parameters rerun them untuned."""
    from cmommt.controllers import get_controller
    from cmommt.controllers.base import stored_params

    mpc, seed = get_controller("mpc"), get_controller("mpc-seed")
    assert stored_params(mpc, {"horizon": 5})["solver_tuning"] is False
    assert stored_params(mpc, {"solver_tuning": True})["solver_tuning"] is True
    assert stored_params(seed, {})["solver_tuning"] is False
    assert "solver_tuning" not in stored_params(get_controller("random"), {})
    out = tmp_path / "s"
    args = ["experiment", "fig3", "--controllers", "mpc", "--robots", "1", "--work-radius",
            "1000", "--runs", "1", "--steps", "5", "--out", str(out), "--no-progress",
            "--workers", "1"]
    assert cli(capsys, *args)[0] == 0
    db = out / "results.sqlite"
    conn = sqlite3.connect(db)
    with conn:
        for rid, text in conn.execute("SELECT id, controller_params FROM runs").fetchall():
            old = {k: v for k, v in json.loads(text).items()
                   if k not in ("solver_tuning", "warm_start")}
            conn.execute("UPDATE runs SET controller_params = ? WHERE id = ?",
                         (json.dumps(old), rid))
    conn.close()
    before = _digest(db)
    args[args.index("--runs") + 1] = "2"
    code, err = cli(capsys, *args)
    line = _one_line(err)
    assert code == 2 and "param.mpc.solver_tuning" in line and "false" in line, line
    assert _digest(db) == before


def test_unreachable_ray_address(made_store: Path, capsys: pytest.CaptureFixture[str],
                                 monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("ray")
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    monkeypatch.setenv("RAY_ADDRESS", f"127.0.0.1:{port}")
    db = made_store / "results.sqlite"
    before, rows = _digest(db), stored_rows(db)
    code, err = cli(capsys, *tiny_args(made_store, "--engine", "ray", runs=2))
    assert code == 2 and "RAY_ADDRESS" in _one_line(err)
    assert _digest(db) == before and stored_rows(db) == rows


def test_fig2_tiny_or_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """With the MILP model present fig2 runs (2 sizes x 3 states); else one line, exit 2."""
    out = tmp_path / "o"
    args = ["experiment", "fig2", "--robots", "1,2", "--horizons", "3", "--runs", "3",
            "--backends", "highs", "--workers", "1", "--out", str(out), "--no-progress"]
    try:
        import cmommt.mld.cmommt_model  # noqa: F401
        import cmommt.solvers  # noqa: F401
    except ImportError:
        code, err = cli(capsys, *args)
        assert code == 2 and "fig2" in _one_line(err)
        return
    code, err = cli(capsys, *args)
    assert code == 0, err
    assert (out / "fig2.png").exists() and "median" in (out / "report.md").read_text()
    code, err = cli(capsys, *args[:-1], "--backends", "nope")
    assert code == 2 and "backends" in _one_line(err)
