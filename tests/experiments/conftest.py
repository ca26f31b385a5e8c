"""Helpers for the experiment tests: tiny sweeps through the real CLI."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from cmommt.cli.main import main
from cmommt.controllers import available_controllers

#: Controllers the tiny sweeps use: the random baseline, plus A-CMOMMT when registered.
CONTROLLERS = ",".join(c for c in ("random", "acmommt") if c in available_controllers())

#: Columns that legitimately differ between two executions of the same run.
VOLATILE = {"id", "wall_time", "cpu_time", "finished_at", "solve_time_median",
            "solve_time_max"}


def tiny_args(out: Path, *extra: str, runs: int = 3) -> list[str]:
    """A 2-controller x 2-team x 2-radius x ``runs`` fig3 sweep of 20 steps."""
    return ["experiment", "fig3", "--controllers", CONTROLLERS, "--robots", "1,2",
            "--work-radius", "1000,8000", "--runs", str(runs), "--steps", "20",
            "--out", str(out), "--no-progress", *extra]


def n_tiny(runs: int = 3) -> int:
    return len(CONTROLLERS.split(",")) * 2 * 2 * runs


def cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str]:
    """Run ``cmommt ARGS`` in-process; return (exit status, stderr)."""
    capsys.readouterr()
    try:
        code = main(list(args))
    except SystemExit as exc:  # argparse errors
        code = int(exc.code or 0)
    return code, capsys.readouterr().err


def stored_rows(db: Path) -> list[dict]:
    conn = sqlite3.connect(f"{db.resolve().as_uri()}?mode=ro", uri=True)
    try:
        cur = conn.execute("SELECT * FROM runs ORDER BY experiment, controller, n_robots, "
                           "n_targets, work_radius, run_index")
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r)) for r in cur.fetchall()]
    finally:
        conn.close()


def stable(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]
