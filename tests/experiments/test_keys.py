"""The store's row key is defined once and agrees everywhere it is used."""

from __future__ import annotations

from pathlib import Path

from cmommt.experiments.definitions import Definition, Grid, plan_runs, plan_solves
from cmommt.experiments.execute import execute_run
from cmommt.experiments.store import KEYS, TABLES, ResultStore, row_key


def test_key_columns_are_table_columns():
    for table, key in KEYS.items():
        names = [n for n, _ in TABLES[table]]
        assert set(key) <= set(names) and len(set(key)) == len(key)


def test_a_spec_and_its_stored_row_have_one_key(tmp_path: Path):
    defn = Definition("fig3", steps=4)
    grid = Grid(controllers=("random",), teams=((1, 4), (2, 8)), radii=(1000.0, 5000.0),
                runs=2)
    specs = plan_runs(defn, grid)
    assert len({s.key() for s in specs}) == len(specs) == 8
    with ResultStore.open(tmp_path / "s.sqlite", "fig3", defn.to_json(), defn.hash,
                          "test") as store:
        for spec in specs[:3]:
            row, _ = execute_run(spec)
            assert row_key("runs", row) == spec.key()
            assert store.add("runs", {**row, "definition_hash": defn.hash})
            # The same identity again is ignored, whatever else differs.
            assert not store.add("runs", {**row, "a_metric": -1.0,
                                          "definition_hash": defn.hash})
        assert store.keys("runs") == {s.key() for s in specs[:3]}
        assert {row_key("runs", r) for r in store.rows("runs")} == store.keys("runs")


def test_plan_solves_skips_exactly_the_stored_keys():
    defn = Definition("fig2")
    grid = Grid(controllers=("highs",), teams=((1, 2),), runs=4, horizons=(3,))
    stored = {row_key("solves", {"experiment": "fig2", "backend": "highs", "horizon": 3,
                                 "n_robots": 1, "n_targets": 2, "sample_index": i})
              for i in (0, 2)}
    (task,) = plan_solves(defn, grid, stored, batch=10)
    assert [i for i, _ in task.samples] == [1, 3]
