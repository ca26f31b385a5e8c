"""fig2 with a formulation: ``solver["model"]`` reaches the planner and keeps the optimum."""

from __future__ import annotations

import pytest

from cmommt.errors import ConfigError, UsageError
from cmommt.experiments import fig2
from cmommt.experiments.definitions import Definition, SolveSpec

TIGHT = {"fixed_targets": True, "reach_bounds": True, "continuous_s": True,
         "drop_nonbinding_rows": True, "call_big_m": True, "envelope_cuts": True}


def test_model_options_keep_the_plain_optimum():
    samples = ((0, 11), (1, 12), (2, 13))
    base = dict(experiment="fig2", backend="highs", horizon=3, n_robots=2, n_targets=4,
                samples=samples)
    plain = fig2.execute_solves(SolveSpec(**base, solver={"mip_rel_gap": 1e-6}))
    tight = fig2.execute_solves(SolveSpec(**base, solver={"mip_rel_gap": 1e-6, "tuned": True,
                                                         "model": TIGHT}))
    for a, b in zip(plain, tight):
        assert a["status"] == b["status"] == "optimal"
        assert b["objective"] == pytest.approx(a["objective"], rel=3e-6, abs=1e-7)
    assert fig2.model_params({"model": TIGHT}).call_big_m
    assert fig2.model_params({}) == fig2.model_params({"model": {}})


def test_bad_model_options_name_the_field():
    with pytest.raises(UsageError, match="solver.model.nope"):
        fig2.model_params({"model": {"nope": 1}})
    with pytest.raises(ConfigError) as err:
        fig2.model_params({"model": {"call_big_m": 1}})
    assert err.value.field == "solver.model.call_big_m"
    with pytest.raises(UsageError, match="solver.model"):
        fig2.model_params({"model": [1]})
    fig2.solver_options({"model": TIGHT, "tuned": True})   # model is not a solver option


def test_definitions_without_a_model_table_keep_their_json():
    old = Definition("fig2", solver={"time_limit": 10.0})
    assert "model" not in old.to_json()
    assert Definition("fig2", solver={"time_limit": 10.0, "model": TIGHT}).hash != old.hash


def test_fig2_cli_takes_solver_and_model_params(tmp_path, capsys):
    from .conftest import cli

    out = tmp_path / "o"
    args = ["experiment", "fig2", "--robots", "1", "--horizons", "2", "--runs", "2",
            "--backends", "highs", "--workers", "1", "--out", str(out), "--no-progress",
            "--param", "solver.tuned=true", "--param", "solver.model.reach_bounds=true"]
    code, err = cli(capsys, *args)
    assert code == 0, err
    report = (out / "report.md").read_text()
    assert '"model":{"reach_bounds":true}' in report and '"tuned":true' in report
    base = [a if a != str(out) else str(tmp_path / "bad") for a in args[:-4]]
    for bad, field in (("acmommt.k=2", "param"), ("solver.model=1", "param"),
                       ("solver.model.nope=1", "solver.model.nope")):
        code, err = cli(capsys, *base, "--param", bad)
        assert code == 2 and field in err and "Traceback" not in err, err
        assert not (tmp_path / "bad" / "results.sqlite").exists()
