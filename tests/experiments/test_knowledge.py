"""The knowledge frontier (issue 31): its points are the seed's world and one setting
changed per axis, each a valid scenario; its report reads each axis back; a tiny sweep
runs every setting and the run at a point is the run of its scenario built by hand."""

from __future__ import annotations

import math

from cmommt.config import Channel, Fault, Scenario, Sensing
from cmommt.controllers import make_controller
from cmommt.experiments.definitions import (KNOWLEDGE_AXES, KNOWLEDGE_RADIUS,
                                            KNOWLEDGE_TEAMS, get_experiment,
                                            knowledge_points, point_scenario)
from cmommt.experiments.report.knowledge import axis_table, axis_table_rows
from cmommt.experiments.seeding import run_seed
from cmommt.sim.simulator import simulate

from .conftest import cli


def test_every_axis_starts_at_the_seed_world_and_changes_it():
    for axis, values in KNOWLEDGE_AXES.items():
        assert values[0][1] == {}, axis
        labels = [label for label, _ in values]
        assert len(set(labels)) == len(labels), axis
        for label, overrides in values[1:]:
            sc = point_scenario(2, 8, KNOWLEDGE_RADIUS, Point_json(overrides), 200,
                                "seed-4.2", 1)
            assert not (sc.is_seed_world and sc.communication_range == 5000.0
                        and sc.knowledge == "seed-4.2"), (axis, label)


def Point_json(overrides):
    from cmommt.experiments.definitions import Point

    return Point(1, 1, 1.0, overrides).overrides_json


def test_points_are_each_scenario_once_per_team():
    points = knowledge_points()
    names = [p.name for p in points]
    assert len(names) == len(set(names))
    per_team = {t: [p for p in points if (p.n_robots, p.n_targets) == t]
                for t in KNOWLEDGE_TEAMS}
    distinct = {Point_json(o) for values in KNOWLEDGE_AXES.values() for _, o in values}
    assert all(len(v) == len(distinct) for v in per_team.values())
    assert get_experiment("knowledge").points == points


def test_the_headline_setting_is_what_it_says():
    (label, overrides), = [v for v in KNOWLEDGE_AXES["combined"] if v[0] == "D 5000, mesh"]
    sc = point_scenario(5, 20, KNOWLEDGE_RADIUS, Point_json(overrides), 200, "seed-4.2", 3)
    assert sc.sensing == Sensing(detection_range=5000.0)
    assert sc.channel == Channel(topology="mesh") and sc.faults == ()
    (_, down), = [v for v in KNOWLEDGE_AXES["fault of robot 0 at step 100"]
                  if v[0] == "breakdown"]
    assert point_scenario(2, 8, KNOWLEDGE_RADIUS, Point_json(down), 200, "seed-4.2",
                          3).faults == (Fault(0, 100, "breakdown"),)


def test_axis_table_maps_point_stats_to_axes():
    loss = Point_json({"channel": {"loss": 0.3}})
    stats = [{"n_robots": 2, "n_targets": 8, "overrides": o, "controller": c, "n": 4,
              "a_mean": a, "a_se": 0.01, "bound_mean": 0.7, "gap_closed": g,
              "gap_closed_se": 0.05}
             for o, c, a, g in (("{}", "acmommt", 0.55, math.nan), ("{}", "lattice", 0.6, 0.3),
                                (loss, "acmommt", 0.5, math.nan), (loss, "lattice", 0.58, 0.4))]
    rows = axis_table(stats)
    # The seed's world appears once per axis; the loss point only on the loss axis.
    assert sum(r["seed_world"] for r in rows) == 2 * len(KNOWLEDGE_AXES)
    lossy = [r for r in rows if r["value"] == "0.3" and r["axis"] == "loss per link"]
    assert [(r["controller"], r["a_mean"]) for r in lossy] == [("acmommt", 0.5),
                                                               ("lattice", 0.58)]
    head, body = axis_table_rows(rows, 2)
    assert all(len(" | ".join(b)) + 4 <= 80 for b in body)
    assert any(b[0].endswith("*") for b in body)


def test_a_tiny_knowledge_sweep_runs_every_setting(tmp_path, capsys):
    from cmommt.experiments.report import read_csv
    from cmommt.viz.provenance import read_png_text

    out = tmp_path / "kn"
    code, err = cli(capsys, "experiment", "knowledge", "--controllers", "acmommt,local",
                    "--robots", "2", "--runs", "1", "--steps", "110", "--out", str(out),
                    "--no-progress")
    assert code == 0, err
    rows = read_csv(out / "knowledge_axes.csv")
    n_values = sum(len(v) for v in KNOWLEDGE_AXES.values())
    assert len(rows) == 2 * n_values
    configs, texts = read_png_text(out / "knowledge_2x8.png")
    assert "mean A-metric\n[fraction observed]" in texts
    assert all(axis in texts for axis in KNOWLEDGE_AXES)
    # Run 0 at the lossy, delayed mesh with detection 5000 is the run of that scenario.
    (_, overrides), = [v for v in KNOWLEDGE_AXES["combined"]
                       if v[0] == "D 5000, mesh, loss 0.3, delay 2"]
    sc = Scenario(n_robots=2, n_targets=8, work_radius=KNOWLEDGE_RADIUS, steps=110,
                  seed=run_seed(0, 0), sensing=Sensing(detection_range=5000.0),
                  channel=Channel(topology="mesh", loss=0.3, delay=2))
    assert point_scenario(2, 8, KNOWLEDGE_RADIUS, Point_json(overrides), 110, "seed-4.2",
                          run_seed(0, 0)) == sc
    a = simulate(sc, make_controller("local")).a_metric
    mine = [r for r in rows if r["value"] == "D 5000, mesh, loss 0.3, delay 2"
            and r["controller"] == "local"]
    assert len(mine) == 1 and abs(mine[0]["a_mean"] - a) <= 1e-9
