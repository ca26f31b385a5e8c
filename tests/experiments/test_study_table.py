"""The study tables of ``benchmarks/study_mpc.py --stores`` (docs/mpc.md, "The study"):
long tables whose every line fits 80 columns, one row per point and controller, every
controller of the stores present, and cells that match differences computed by hand."""

from __future__ import annotations

import json
import math
import sqlite3
import statistics
from pathlib import Path
from types import ModuleType

import pytest

from cmommt.controllers import available_controllers

from benchmark_scripts import load_benchmark

from .conftest import cli, stored_rows

pytestmark = pytest.mark.skipif("acmommt" not in available_controllers(),
                                reason="the study tables compare against acmommt")


@pytest.fixture(scope="module")
def study() -> ModuleType:
    return load_benchmark("study_mpc")


def _sweep(capsys: pytest.CaptureFixture[str], out: Path, controllers: str, robots: str,
           runs: int, *params: str) -> Path:
    """A study sweep of 200-step runs at R_work 5000 (the tables read T = 200 only)."""
    args = ["experiment", "study", "--controllers", controllers, "--robots", robots,
            "--work-radius", "5000", "--runs", str(runs), "--out", str(out), "--workers", "1",
            "--no-progress"]
    for p in params:
        args += ["--param", p]
    code, err = cli(capsys, *args)
    assert code == 0, err
    return out / "results.sqlite"


def _table(text: str, column: str, n_key: int = 3) -> dict[tuple[str, ...], list[str]]:
    """The rows of the table with a column ``column``, keyed by their first ``n_key`` cells."""
    rows: dict[tuple[str, ...], list[str]] = {}
    inside = False
    for line in text.splitlines():
        if not line.startswith("|"):
            inside = False
            continue
        cells = [c.strip() for c in line.strip("|").split("|")]
        if column in cells:
            inside = True
        elif inside and not set("".join(cells)) <= {"-"}:
            rows[tuple(cells[:n_key])] = cells
    return rows


def _by_run(rows: list[dict], controller: str, n_robots: int) -> dict[int, float]:
    return {r["run_index"]: r["a_metric"] for r in rows
            if r["controller"] == controller and r["n_robots"] == n_robots}


def test_long_tables_fit_80_columns_and_match_hand_computed_cells(
        study: ModuleType, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    main = _sweep(capsys, tmp_path / "main", "acmommt,random", "2,3", 3)
    speed = _sweep(capsys, tmp_path / "speed", "random", "2", 3, "random.speed=120")
    two = _sweep(capsys, tmp_path / "two", "random", "2", 2, "random.speed=150",
                 "random.turn_probability=0.2")
    text = study.store_table([main, speed, two])
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= 80, max(lines, key=len)

    # One row per point and controller that ran, under the short names the legend defines.
    a_rows = _table(text, "A ± s.e. (runs)")
    assert set(a_rows) == {("2/8", "5000", c) for c in
                           ("random", "acmommt", "random+s120", "random+v1")} | \
        {("3/3", "5000", c) for c in ("random", "acmommt")}
    assert "* `random+s120`: random with speed=120" in lines
    legend = next(i for i, line in enumerate(lines) if line.startswith("* `random+v1`"))
    assert " ".join(lines[legend:legend + 2]).startswith(
        "* `random+v1`: random with speed=150, turn_probability=0.2")

    # The paired difference random − acmommt at 2/8, by hand from the stored rows.
    rows = stored_rows(main)
    ran, ac = _by_run(rows, "random", 2), _by_run(rows, "acmommt", 2)
    d = [ran[i] - ac[i] for i in sorted(ran)]
    cell = f"{statistics.fmean(d):+.3f} ± {statistics.stdev(d) / math.sqrt(3):.3f} (3)"
    assert a_rows[("2/8", "5000", "random")][4] == cell
    assert a_rows[("2/8", "5000", "acmommt")][4] == "–"
    a = list(ac.values())
    assert a_rows[("2/8", "5000", "acmommt")][3] == (
        f"{statistics.fmean(a):.3f} ± {statistics.stdev(a) / math.sqrt(3):.3f} (3)")
    # Its gain on acmommt's mean and the share of the acmommt -> bound gap it closes.
    con = sqlite3.connect(main)
    bound = {s: b for s, b in con.execute(
        "select seed, a_bound from bounds where n_robots = 2")}
    con.close()
    seeds = {r["run_index"]: r["seed"] for r in rows if r["n_robots"] == 2}
    gap = statistics.fmean(bound[seeds[i]] - ac[i] for i in ac)
    rel = _table(text, "gap closed ± s.e. (n)")[("2/8", "5000", "random")]
    assert rel[3] == f"{100 * statistics.fmean(d) / statistics.fmean(a):+.1f} %"
    assert rel[4].startswith(f"{100 * statistics.fmean(d) / gap:+.1f} ± ")
    assert rel[4].endswith(" % (3)")
    b = [bound[seeds[i]] for i in sorted(seeds)]
    assert _table(text, "bound ± s.e. (seeds)", 2)[("2/8", "5000")][2:] == [
        f"{statistics.fmean(b):.3f} ± {statistics.stdev(b) / math.sqrt(3):.3f} (3)",
        f"{gap:.3f}"]

    # A variant against its own controller, on the seeds both ran (2 of them).
    variant = {r["run_index"]: r["a_metric"] for r in stored_rows(two)}
    d2 = [variant[i] - ran[i] for i in sorted(variant)]
    vs = _table(text, "vs", 4)[("2/8", "5000", "random+v1", "random")]
    assert vs[4] == f"{statistics.fmean(d2):+.3f} ± {statistics.stdev(d2) / math.sqrt(2):.3f} (2)"

    # Cost rows for every controller but acmommt at every point it ran.
    cost = _table(text, "calls/run")
    assert {k[2] for k in cost} == {"random", "random+s120", "random+v1"}
    assert len(cost) == 4


def test_short_names_are_short_unique_and_keep_plain_names(study: ModuleType) -> None:
    labels = ["mpc", "mpc[n_targets_max=5]", "mpc-seed", "mpc-central",
              "mpc-central[mpc model options]", "acmommt", "mpc[horizon=8,memory_steps=5]",
              "mpc[n_t_m=5]", "mpc[model.q_center=0.0001]"]
    short = study.short_names(labels)
    assert short == {"mpc": "mpc", "mpc[n_targets_max=5]": "mpc+ntm5", "mpc-seed": "mpc-seed",
                     "mpc-central": "mpc-central",
                     "mpc-central[mpc model options]": "mpc-central+opts",
                     "acmommt": "acmommt", "mpc[horizon=8,memory_steps=5]": "mpc+v1",
                     # the same initials as n_targets_max=5: numbered instead
                     "mpc[n_t_m=5]": "mpc+v2",
                     # the initials of the last part of a dotted name
                     "mpc[model.q_center=0.0001]": "mpc+qc0.0001"}
    assert all(len(s) <= study.SHORT_MAX for s in short.values())
    assert study.short_names(["x[" + "a" * 30 + "=1]"]) == {"x[" + "a" * 30 + "=1]": "x+a1"}
    assert study.short_names(["averyveryverylongname[k_e_y=123456]"]) == {
        "averyveryverylongname[k_e_y=123456]": "averyveryverylongname+v1"}


def test_a_store_run_with_mpcs_model_options_is_labelled_so(study: ModuleType) -> None:
    """The flat names of a store written before the options were nested, as
    benchmarks/results/study_central_fixed: today's mpc model options (solver settings
    are not part of the model)."""
    con = sqlite3.connect(":memory:")
    con.execute("create table meta (key text primary key, value text)")
    given = {"velocity_constraint": "polygon", "observation_margin": True, "q_center": 1e-4,
             "center_weighting": "terminal", "exact_speedups": True}
    defn = {"controller_params": {"mpc-central": given, "mpc": {"n_targets_max": 5}}}
    con.execute("insert into meta values ('definition', ?)", (json.dumps(defn),))
    assert study._store_labels(con) == {"mpc-central": "mpc-central[mpc model options]",
                                        "mpc": "mpc[n_targets_max=5]"}
    given["q_center"] = 3e-4
    con.execute("update meta set value = ? where key = 'definition'", (json.dumps(defn),))
    label = study._store_labels(con)["mpc-central"]
    assert label.startswith("mpc-central[") and "model.center_weighting=terminal," in label
    assert "formulation.fixed_targets=True" in label  # exact_speedups, as mpc names it
    assert "model.q_center=0.0003" in label
