"""Sweep points that are scenarios: a team, an area and scenario overrides (issue 32).

The references are independent of the sweep machinery: a run at a point is the run of
the scenario built by hand (``Scenario(...)`` with the override), and its bound is
``scenario_bound`` of that scenario.
"""

from __future__ import annotations

import json
import shutil
import sqlite3
from pathlib import Path

import pytest

from cmommt.analysis.bound import scenario_bound
from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.errors import ConfigError
from cmommt.experiments import api
from cmommt.experiments import bounds as bounds_mod
from cmommt.experiments.definitions import (EXPERIMENTS, SCALE_SEED, Definition,
                                            ExperimentInfo, Grid, Point, get_experiment,
                                            override_label, plan_runs, scale_area,
                                            scale_points, seed_density_radius)
from cmommt.experiments.execute import execute_run
from cmommt.experiments.seeding import run_seed
from cmommt.experiments.store import ResultStore, row_key
from cmommt.sim.simulator import simulate

from .conftest import cli

ROOT = Path(__file__).resolve().parents[2]


def _request(tmp_path: Path, grid: Grid, name: str = "fig3", steps: int = 12,
             **kw) -> api.ExperimentRequest:
    return api.ExperimentRequest(definition=Definition(name, steps=steps, **kw), grid=grid,
                                 out=tmp_path, db=tmp_path / "s.sqlite", workers=1,
                                 show_progress=False)


def test_a_point_names_its_overrides_readably_and_canonically():
    p = Point(5, 20, 20000.0, {"turn_probability": 0.2, "channel": {"topology": "mesh",
                                                                    "loss": 0.1}})
    assert p.name == "5x20@20000 channel.loss=0.1, channel.topology=mesh, turn_probability=0.2"
    # The key column is the same JSON whatever order the mapping was written in.
    q = Point(5, 20, 20000, {"channel": {"loss": 0.1, "topology": "mesh"},
                             "turn_probability": 0.2})
    assert p.overrides_json == q.overrides_json
    assert json.loads(p.overrides_json) == dict(p.overrides)
    assert Point(1, 4, 1000.0).overrides_json == "{}" and override_label({}) == ""


@pytest.mark.parametrize("overrides, field", [
    ({"n_robots": 3}, "points.overrides.n_robots"),
    ({"seed": 1}, "points.overrides.seed"),
    ({"turn_probability": float("nan")}, "points.overrides.turn_probability"),
    ({"channel": {1: "x"}}, "points.overrides.channel"),
])
def test_point_refuses_what_is_no_override(overrides, field):
    with pytest.raises(ConfigError) as err:
        Point(2, 8, 20000.0, overrides)
    assert err.value.field == field


@pytest.mark.parametrize("overrides, field", [
    ({"turn_probability": 1.5}, "points.overrides.turn_probability"),
    ({"tunr_probability": 0.1}, "points.overrides.tunr_probability"),
    ({"sensing_range": 9000.0}, "points.overrides.sensing_range"),  # >= R3
])
def test_a_bad_override_fails_when_the_sweep_is_checked(tmp_path, overrides, field):
    grid = Grid(controllers=("random",), points=(Point(2, 8, 20000.0, overrides),))
    with pytest.raises(ConfigError) as err:
        api.run_experiment(_request(tmp_path, grid))
    assert err.value.field == field
    assert not (tmp_path / "s.sqlite").exists()


def test_a_bad_override_is_one_line_and_exit_2_from_the_cli(tmp_path, capsys, monkeypatch):
    bad = ExperimentInfo("badpoint", "sweep", "a point with a bad override",
                         controllers=("random",), runs=1,
                         points=(Point(2, 8, 20000.0, {"observation_range": -5.0}),))
    monkeypatch.setitem(EXPERIMENTS._items, "badpoint", bad)
    code, err = cli(capsys, "experiment", "badpoint", "--out", str(tmp_path / "o"),
                    "--no-progress")
    assert code == 2
    assert err.count("\n") == 1 and "points.overrides.observation_range" in err, err
    assert "Traceback" not in err and not (tmp_path / "o").exists()


def test_a_run_at_a_point_is_the_run_of_its_scenario():
    defn = Definition("fig3", steps=40, seed=7)
    point = Point(2, 8, 5000.0, {"turn_probability": 0.3, "observation_range": 600.0})
    (spec,) = plan_runs(defn, Grid(controllers=("acmommt",), points=(point,)))
    row, _ = execute_run(spec)
    by_hand = simulate(Scenario(n_robots=2, n_targets=8, work_radius=5000.0, steps=40,
                                seed=run_seed(7, 0), turn_probability=0.3,
                                observation_range=600.0), make_controller("acmommt", {}))
    assert row["a_metric"] == by_hand.a_metric
    assert row["overrides"] == point.overrides_json
    plain, _ = execute_run(plan_runs(defn, Grid(controllers=("acmommt",),
                                                points=(Point(2, 8, 5000.0),)))[0])
    assert plain["a_metric"] != row["a_metric"]  # the override took effect


def test_points_differing_by_overrides_are_stored_apart_and_resumed(tmp_path):
    points = (Point(2, 8, 20000.0), Point(2, 8, 20000.0, {"communication_range": 9000.0}),
              Point(2, 8, 20000.0, {"target_max_speed": 60.0}))
    grid = Grid(controllers=("random", "acmommt"), points=points, runs=2)
    out = api.run_experiment(_request(tmp_path, grid))
    assert out.progress.inserted == 12
    again = api.run_experiment(_request(tmp_path, grid))
    assert again.progress.inserted == 0 and again.progress.stored_before == 12
    with ResultStore.read(tmp_path / "s.sqlite") as store:
        rows = store.rows("runs")
        bound_rows = store.rows("bounds")
    assert {r["overrides"] for r in rows} == {p.overrides_json for p in points}
    assert len({row_key("runs", r) for r in rows}) == 12
    # R3 does not move the targets, so its point shares the plain point's bound row; the
    # target speed does, so it has rows of its own: 2 seeds x 2 trajectories.
    assert len(bound_rows) == 4
    keys = {bounds_mod.run_key(r) for r in rows}
    assert keys == {bounds_mod.scenario_key(bounds_mod.run_scenario(r)) for r in rows}
    bounds = bounds_mod.bounds_by_key(bound_rows)
    for r in rows:
        sc = Scenario(n_robots=2, n_targets=8, work_radius=20000.0, steps=12, seed=r["seed"],
                      **json.loads(r["overrides"]))
        assert bounds[bounds_mod.run_key(r)] == scenario_bound(sc).a_bound


def test_reports_group_by_point_and_name_the_overrides(tmp_path):
    from cmommt.experiments import report

    points = (Point(1, 4, 20000.0), Point(1, 4, 20000.0, {"turn_probability": 0.5}))
    grid = Grid(controllers=("random",), points=points, runs=2)
    api.run_experiment(_request(tmp_path, grid))
    with ResultStore.read(tmp_path / "s.sqlite") as store:
        stats = report.point_stats(store.rows("runs"))
    assert sorted(s["overrides"] for s in stats) == sorted(p.overrides_json for p in points)
    head, body = report.point_table_rows(stats)
    col = head.index("overrides")
    names = {"{}": "none", points[1].overrides_json: "turn_probability=0.5"}
    assert [r[col] for r in body] == [names[s["overrides"]] for s in stats]
    text = (tmp_path / "report.md").read_text()
    assert "turn_probability=0.5" in text
    # Without overrides the table and CSV columns are those of before.
    plain = report.point_stats([{**r, "overrides": "{}"} for r in
                                ResultStore.read(tmp_path / "s.sqlite").rows("runs")[:2]])
    assert "overrides" not in plain[0] and "overrides" not in report.point_table_rows(plain)[0]


def test_max_robots_keeps_a_controller_to_small_teams():
    grid = Grid(controllers=("random", "acmommt"), points=scale_points((1, 5, 10)),
                runs=1, max_robots=(("acmommt", 5),))
    specs = plan_runs(Definition("scale", steps=5), grid)
    assert {s.n_robots for s in specs if s.controller == "acmommt"} == {1, 5}
    assert {s.n_robots for s in specs if s.controller == "random"} == {1, 5, 10}


def test_the_scale_points_and_their_series():
    info = get_experiment("scale")
    names = [p.name for p in info.points]
    assert len(names) == len(set(names)) == 15  # 2/8 is one point of both series
    for p in info.points:
        assert p.n_targets == 4 * p.n_robots and not p.overrides
        assert scale_area(p)
        assert ("density" in scale_area(p)) == (p.work_radius == seed_density_radius(p.n_targets))
    assert {p.n_robots for p in info.points} == {1, 2, 5, 10, 20, 50, 100, 128}
    assert scale_area(Point(2, 8, 20000.0)) == ("density", "fixed")


def test_the_scale_seeds_are_none_of_the_tuning_training_or_study_seeds():
    from cmommt.training.config import TrainConfig

    ours = {run_seed(SCALE_SEED, i) for i in range(1000)}
    cfg_fields = TrainConfig.__dataclass_fields__
    bases = {0, 1, 3, 32, 1000, 5000}
    for name in ("train_seed_base", "select_seed_base"):
        default = cfg_fields[name].default
        assert isinstance(default, int)
        bases.add(default)
    assert {101, 202} <= bases and SCALE_SEED not in bases
    for base in bases:
        assert not ours & {run_seed(base, i) for i in range(1000)}, base


def test_cli_picks_scale_points_and_refuses_radii(tmp_path, capsys):
    code, err = cli(capsys, "experiment", "scale", "--work-radius", "5000", "--dry-run")
    assert code == 2 and err.count("\n") == 1 and "work-radius" in err
    code, err = cli(capsys, "experiment", "scale", "--robots", "3", "--dry-run")
    assert code == 2 and err.count("\n") == 1 and "n_R = 1, 2, 5" in err
    code, err = cli(capsys, "experiment", "scale", "--controllers", "random", "--robots",
                    "1,2", "--runs", "2", "--dry-run", "--out", str(tmp_path))
    assert code == 0, err


# ----------------------------------------------------------------- the store's migration

def _copy(src: Path, tmp_path: Path) -> Path:
    dst = tmp_path / "copy.sqlite"
    shutil.copyfile(src, dst)
    return dst


def _raw(db: Path, sql: str) -> list[tuple]:
    conn = sqlite3.connect(f"{db.resolve().as_uri()}?mode=ro&immutable=1", uri=True)
    try:
        return conn.execute(sql).fetchall()
    finally:
        conn.close()


def test_a_committed_store_reads_and_migrates_unchanged(tmp_path):
    src = ROOT / "benchmarks" / "results" / "study" / "results.sqlite"
    db = _copy(src, tmp_path)
    # Schema 1 on disk: no overrides column, no method column.
    assert "overrides" not in [r[1] for r in _raw(db, "PRAGMA table_info(runs)")]
    with ResultStore.read(db) as old:
        before_runs, before_keys = old.rows("runs"), old.keys("runs")
        before_bounds, before_bkeys = old.rows("bounds"), old.keys("bounds")
        meta = old.meta
    assert before_runs and all(r["overrides"] == "{}" for r in before_runs)
    assert all(r["method"] == "exact" for r in before_bounds)
    with ResultStore.open(db, meta["experiment"], meta["definition"],
                          meta["definition_hash"], "test") as store:
        assert store.meta["schema"] == "2"
        assert store.rows("runs") == before_runs and store.keys("runs") == before_keys
        assert store.rows("bounds") == before_bounds and store.keys("bounds") == before_bkeys
        # The old identity is still unique: the same run is not stored twice.
        assert not store.add("runs", {**before_runs[0], "a_metric": -1.0})
        # ... and a point with overrides is a run of its own.
        assert store.add("runs", {**before_runs[0], "overrides": '{"dt":2.0}'})
    cols = [r[1] for r in _raw(db, "PRAGMA table_info(runs)")]
    assert "overrides" in cols and "cpu_time" in cols
    assert _raw(db, "SELECT COUNT(*) FROM runs")[0][0] == len(before_runs) + 1
    # Opening again is a no-op.
    with ResultStore.open(db, meta["experiment"], meta["definition"],
                          meta["definition_hash"], "test") as store:
        assert store.count("runs") == len(before_runs) + 1


def test_a_migrated_committed_store_verifies(tmp_path):
    from cmommt.experiments.verify import verify

    db = _copy(ROOT / "benchmarks" / "results" / "study" / "results.sqlite", tmp_path)
    with ResultStore.read(db) as old:
        meta = old.meta
    ResultStore.open(db, meta["experiment"], meta["definition"], meta["definition_hash"],
                     "test").close()
    with ResultStore.read(db) as store:
        runs = [r for r in store.rows("runs") if r["controller"] == "acmommt"]
    knowledge = json.loads(meta["definition"])["knowledge"]
    checked = verify(runs, knowledge, 3)
    assert len(checked) == 3 and all(c["equal"] for c in checked), checked


def test_bound_methods_live_side_by_side_and_runs_use_the_exact_one(tmp_path):
    sc = Scenario(n_robots=3, n_targets=12, work_radius=20000.0, steps=30, seed=5)
    exact = bounds_mod.execute_bound(bounds_mod.BoundSpec(sc, "exact"))
    proven = bounds_mod.execute_bound(bounds_mod.BoundSpec(sc, "proven"))
    assert proven["a_bound"] >= exact["a_bound"]
    assert exact["a_bound"] == scenario_bound(sc).a_bound
    defn = Definition("fig3")
    with ResultStore.open(tmp_path / "b.sqlite", "fig3", defn.to_json(), defn.hash,
                          "test") as store:
        assert store.add("bounds", proven) and store.add("bounds", exact)
        assert not store.add("bounds", {**exact, "a_bound": 0.0})
        rows = store.rows("bounds")
        keys = store.keys("bounds")
    key = bounds_mod.scenario_key(sc)
    assert keys == {(*key, "exact"), (*key, "proven")}
    assert bounds_mod.bounds_by_key(rows) == {key: exact["a_bound"]}
    assert bounds_mod.bounds_by_key([proven]) == {key: proven["a_bound"]}
    # A row of an older store (no method) is the exact bound.
    old = {k: v for k, v in exact.items() if k != "method"}
    assert bounds_mod.bounds_by_method([old]) == {(key, "exact"): exact["a_bound"]}
    todo = bounds_mod.missing_specs([sc, sc], {(*key, "exact")},
                                    lambda s: ("exact", "proven"))
    assert [s.method for s in todo] == ["proven"]


def test_the_scale_report_tables_figures_and_bounds(tmp_path, capsys):
    from cmommt.experiments.report import read_csv
    from cmommt.viz.provenance import read_png_text

    out = tmp_path / "scale"
    code, err = cli(capsys, "experiment", "scale", "--controllers", "acmommt,random",
                    "--robots", "1,5", "--runs", "2", "--steps", "30", "--out", str(out),
                    "--no-progress")
    assert code == 0, err
    text = (out / "report.md").read_text()
    assert "## Against the team size" in text and "### The bound: exact and proven" in text
    section = text[text.index("## Against the team size"):]
    assert all(len(line) <= 80 for line in section.splitlines() if line.startswith("|"))
    gaps = read_csv(out / "scale_bounds.csv")
    # Four points (1/4 and 5/20, each at the density radius and R_work 20000), every one
    # with both bounds (n_T <= 80), the proven one never below the exact one.
    assert len(gaps) == 4 and all(g["exact_n"] == g["proven_n"] == 2 for g in gaps)
    assert all(g["proven_mean"] >= g["exact_mean"] and g["gap_max"] >= 0 for g in gaps)
    points = read_csv(out / "scale_points.csv")
    assert {p["areas"] for p in points} == {"density", "fixed"}
    assert all(p["cost_ms"] > 0 for p in points)
    for name, label in (("scale_a.png", "mean A-metric [fraction observed]"),
                        ("scale_cost.png", "CPU time of a run per robot-step [ms]\n"
                                           "(controller + simulator), log scale")):
        configs, texts = read_png_text(out / name)
        assert label in texts and any("robots $n_R$" in t for t in texts)
        assert {c["point"] for c in configs} == {"1x4@14142.1", "1x4@20000",
                                                 "5x20@31622.8", "5x20@20000"}
    # --report-only rewrites the same report from the store without computing anything.
    (out / "report.md").unlink()
    code, err = cli(capsys, "experiment", "scale", "--controllers", "acmommt,random",
                    "--robots", "1,5", "--runs", "3", "--steps", "30", "--out", str(out),
                    "--no-progress", "--report-only")
    assert code == 0 and "report of 16 stored run(s) of the 24" in err, err
    assert "--report-only" in (out / "report.md").read_text()


def test_scale_refuses_a_sweep_that_does_not_fit_before_it_starts(tmp_path, capsys,
                                                                  monkeypatch):
    from cmommt.experiments import memory

    need = memory.sweep_bytes(1, memory.run_bytes(128, 512, 200, "acmommt"),
                              memory.bound_bytes(80, 200))
    monkeypatch.setattr(memory, "available_bytes", lambda: need - 1)
    out = tmp_path / "o"
    code, err = cli(capsys, "experiment", "scale", "--controllers", "acmommt", "--robots",
                    "20,128", "--workers", "1", "--out", str(out), "--no-progress")
    assert code == 2 and err.count("\n") == 1 and "needs about" in err, err
    assert not out.exists()
    # The proven bound of the 512-target points is not held to the exact bound's n_T^2
    # estimate: the largest exact bound of the grid is that of 80 targets.
    grid = Grid(controllers=("acmommt",), points=scale_points((20, 128)))
    req = _request(tmp_path, grid, name="scale", steps=200, seed=SCALE_SEED)
    specs = plan_runs(req.definition, grid)
    monkeypatch.setattr(memory, "available_bytes", lambda: need)
    api._check_sweep_memory(req, specs)  # fits exactly
    assert memory.bound_bytes(512, 200) > need  # the exact bound at 128/512 would not
