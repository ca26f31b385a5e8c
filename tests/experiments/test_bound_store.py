"""Bounds in sweeps: one row per scenario, reused by every controller and rerun, resumable,
added to stores made before the table existed; the share of the gap closed."""

from __future__ import annotations

import math
import re
import sqlite3
from pathlib import Path

import pytest

from cmommt.analysis.bound import scenario_bound
from cmommt.config import Scenario
from cmommt.experiments.report import gap_share, paired_stats, point_stats
from cmommt.experiments.seeding import run_seed

from .conftest import CONTROLLERS, cli, tiny_args

#: Scenarios of the tiny sweep: 2 teams x 2 radii x runs (controllers share them).
N_SCENARIOS = 2 * 2 * 3


def _bound_rows(db: Path) -> list[dict]:
    conn = sqlite3.connect(f"{db.resolve().as_uri()}?mode=ro", uri=True)
    try:
        cur = conn.execute("SELECT * FROM bounds ORDER BY n_robots, work_radius, seed")
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r)) for r in cur.fetchall()]
    finally:
        conn.close()


def _computed(err: str) -> tuple[int, int]:
    m = re.search(r"bounds of \d+ scenario\(s\): (\d+) computed in [\d.]+ s, (\d+) already "
                  r"stored", err)
    assert m, err
    return int(m.group(1)), int(m.group(2))


def test_bounds_are_computed_once_per_scenario_and_reused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "o"
    db = out / "results.sqlite"
    code, err = cli(capsys, *tiny_args(out, "--workers", "2"))
    assert code == 0, err
    assert _computed(err) == (N_SCENARIOS, 0)
    rows = _bound_rows(db)
    assert len(rows) == N_SCENARIOS      # not x controllers
    # Each row is the bound of its scenario.
    r = rows[-1]
    sc = Scenario(n_robots=r["n_robots"], n_targets=r["n_targets"],
                  work_radius=r["work_radius"], steps=r["steps"], seed=r["seed"])
    assert r["a_bound"] == scenario_bound(sc).a_bound
    assert {x["seed"] for x in rows} == {run_seed(0, i) for i in range(3)}
    # Rerun, another controller, more runs: only new scenarios are computed.
    code, err = cli(capsys, *tiny_args(out, "--workers", "1"))
    assert code == 0 and _computed(err) == (0, N_SCENARIOS)
    other = tiny_args(out, "--workers", "1")
    other[other.index("--controllers") + 1] = "random"
    code, err = cli(capsys, *other)
    assert code == 0 and _computed(err) == (0, N_SCENARIOS)
    code, err = cli(capsys, *tiny_args(out, "--workers", "1", runs=4))
    assert code == 0 and _computed(err) == (4, N_SCENARIOS)
    assert len(_bound_rows(db)) == N_SCENARIOS + 4
    report = (out / "report.md").read_text()
    assert "| bound | gap closed |" in report


def test_resume_and_stores_without_the_table(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "o"
    db = out / "results.sqlite"
    assert cli(capsys, *tiny_args(out, "--workers", "1"))[0] == 0
    before = {(r["n_robots"], r["work_radius"], r["seed"]): r["a_bound"]
              for r in _bound_rows(db)}
    # An interrupted bound stage: some rows missing.  The rerun computes just those.
    conn = sqlite3.connect(db)
    conn.execute("DELETE FROM bounds WHERE n_robots = 2")
    conn.commit()
    conn.close()
    code, err = cli(capsys, *tiny_args(out, "--workers", "1"))
    assert code == 0 and _computed(err) == (N_SCENARIOS // 2, N_SCENARIOS // 2)
    assert {(r["n_robots"], r["work_radius"], r["seed"]): r["a_bound"]
            for r in _bound_rows(db)} == before
    # A store made before the bounds table existed.
    conn = sqlite3.connect(db)
    conn.execute("DROP TABLE bounds")
    conn.commit()
    conn.close()
    capsys.readouterr()
    code, err = cli(capsys, "results", str(db))
    assert code == 0 and f"{N_SCENARIOS} scenario(s) have no stored bound" in err
    assert "--bound" in err
    assert not sqlite3.connect(db).execute(
        "SELECT name FROM sqlite_master WHERE name = 'bounds'").fetchall()  # read-only
    code, err = cli(capsys, "results", str(db), "--bound")
    assert code == 0 and f"computed and stored {N_SCENARIOS} bound(s)" in err
    assert "no stored bound" not in err
    assert {(r["n_robots"], r["work_radius"], r["seed"]): r["a_bound"]
            for r in _bound_rows(db)} == before
    code, err = cli(capsys, "results", str(db), "--bound")
    assert code == 0 and "computed and stored 0 bound(s)" in err


def test_results_show_bound_and_share(tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    if "acmommt" not in CONTROLLERS:
        pytest.skip("needs acmommt")
    out = tmp_path / "o"
    args = tiny_args(out, "--workers", "1")
    args[args.index("--steps") + 1] = "60"
    assert cli(capsys, *args)[0] == 0
    capsys.readouterr()
    from cmommt.cli.main import main

    assert main(["results", str(out / "results.sqlite"), "--paired", "acmommt"]) == 0
    text = capsys.readouterr().out
    assert "gap" in text and "closed" in text and "bound" in text


def test_gap_share_closed_form() -> None:
    share, se = gap_share([0.6, 0.7], [0.5, 0.5], [1.0, 1.0])
    assert share == pytest.approx(0.3)
    # d = (0.1, 0.2), g = (0.5, 0.5): residuals d - 0.3 g = (-0.05, 0.05)
    assert se == pytest.approx(math.sqrt(0.005 / 2) / 0.5)
    assert all(math.isnan(x) for x in gap_share([1.0, 1.0], [1.0, 1.0], [1.0, 1.0]))
    assert all(math.isnan(x) for x in gap_share([], [], []))
    one = gap_share([0.9], [0.5], [1.0])
    assert one[0] == pytest.approx(0.8) and math.isnan(one[1])


def _row(ctrl: str, i: int, a: float) -> dict:
    return {"experiment": "fig3", "controller": ctrl, "n_robots": 2, "n_targets": 8,
            "work_radius": 5000.0, "steps": 200, "run_index": i, "seed": run_seed(0, i),
            "a_metric": a, "wall_time": 0.1, "solver_calls": 0, "solve_time_median": None,
            "solve_time_max": None, "time_limit_hits": 0}


def test_point_and_paired_stats_pair_seeds_with_a_bound() -> None:
    from cmommt.experiments.bounds import run_key

    rows = [_row("acmommt", i, 0.5) for i in range(4)]
    rows += [_row("mpc", i, 0.5 + 0.1 * i) for i in (0, 1, 2)]
    # Seeds 0..2 have bounds; seed 3 has none.
    bounds = {run_key(r): 0.9 for r in rows if r["run_index"] < 3}
    by_ctrl = {s["controller"]: s for s in point_stats(rows, bounds)}
    assert by_ctrl["acmommt"]["bound_mean"] == pytest.approx(0.9)
    assert by_ctrl["acmommt"]["bound_n"] == 3 and math.isnan(by_ctrl["acmommt"]["gap_closed"])
    mpc = by_ctrl["mpc"]
    assert mpc["gap_n"] == 3
    assert mpc["gap_closed"] == pytest.approx(0.1 / 0.4)      # mean d 0.1, mean g 0.4
    (p,) = paired_stats(rows, "acmommt", bounds)
    assert p["gap_closed"] == pytest.approx(mpc["gap_closed"]) and p["gap_n"] == 3
    assert p["gap_closed_se"] == pytest.approx(mpc["gap_closed_se"])
    assert point_stats(rows)[0]["bound_n"] == 0     # no bounds: columns stay empty
