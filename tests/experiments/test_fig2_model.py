"""fig2's solver table is a solve strategy: the fast exact path by default, the seed's
plain model one preset away, and every formulation keeps the optimum."""

from __future__ import annotations

import pytest

from cmommt.errors import ConfigError
from cmommt.experiments import fig2
from cmommt.experiments.definitions import Definition, SolveSpec
from cmommt.mld.cmommt_model import EXACT_FORMULATION, Formulation

TIGHT = {"fixed_targets": True, "reach_bounds": True, "continuous_s": True,
         "drop_nonbinding_rows": True, "call_big_m": True, "envelope_cuts": True}


def test_formulations_keep_the_plain_optimum():
    samples = ((0, 11), (1, 12), (2, 13))
    base = dict(experiment="fig2", backend="highs", horizon=3, n_robots=2, n_targets=4,
                samples=samples)
    runs = {name: fig2.execute_solves(SolveSpec(**base, solver={"mip_rel_gap": 1e-6, **s}))
            for name, s in (("seed", {"preset": "seed"}), ("default", {}),
                            ("tight", TIGHT))}
    for a, b, c in zip(runs["seed"], runs["default"], runs["tight"]):
        assert a["status"] == b["status"] == c["status"] == "optimal"
        for other in (b, c):
            assert other["objective"] == pytest.approx(a["objective"], rel=3e-6, abs=1e-7)


def test_the_default_is_the_fast_exact_path():
    default = fig2.solve_strategy({})
    assert default.formulation == EXACT_FORMULATION and default.options.tuned
    assert default.options.threads == 1 and default.options.time_limit is None
    seed = fig2.solve_strategy({"preset": "seed"})
    assert seed.formulation == Formulation() and not seed.options.tuned
    assert fig2.solve_strategy(TIGHT).formulation.call_big_m


def test_bad_solver_options_name_the_field():
    for given, field in (({"nope": 1}, "solver.nope"), ({"call_big_m": 1}, "solver.call_big_m"),
                         ({"model": {}}, "solver.model"), ({"preset": 1}, "solver.preset")):
        with pytest.raises(ConfigError) as err:
            fig2.solve_strategy(given)
        assert err.value.field == field


def test_the_committed_reports_spelling_of_the_flags_still_runs(tmp_path, capsys):
    """docs/results/fig2/exact_tuned was made with solver.model.FLAG=true: the same."""
    from .conftest import cli

    code, err = cli(capsys, "experiment", "fig2", "--robots", "1", "--horizons", "2",
                    "--runs", "1", "--backends", "highs", "--workers", "1", "--no-progress",
                    "--out", str(tmp_path / "o"), "--param", "solver.tuned=true",
                    "--param", "solver.model.reach_bounds=true")
    assert code == 0, err
    assert '"reach_bounds":true' in (tmp_path / "o" / "report.md").read_text()


def test_definitions_without_solver_options_keep_their_json():
    old = Definition("fig2", solver={"time_limit": 10.0})
    assert "preset" not in old.to_json()
    assert Definition("fig2", solver={"time_limit": 10.0, "preset": "seed"}).hash != old.hash


def test_fig2_cli_takes_solver_params(tmp_path, capsys):
    from .conftest import cli

    out = tmp_path / "o"
    args = ["experiment", "fig2", "--robots", "1", "--horizons", "2", "--runs", "2",
            "--backends", "highs", "--workers", "1", "--out", str(out), "--no-progress",
            "--param", "solver.preset=seed", "--param", "solver.reach_bounds=true"]
    code, err = cli(capsys, *args)
    assert code == 0, err
    report = (out / "report.md").read_text()
    assert '"preset":"seed"' in report and '"reach_bounds":true' in report
    base = [a if a != str(out) else str(tmp_path / "bad") for a in args[:-4]]
    for bad, field in (("acmommt.k=2", "param"), ("solver.model.x=1", "solver.model.x"),
                       ("solver.nope=1", "solver.nope")):
        code, err = cli(capsys, *base, "--param", bad)
        assert code == 2 and field in err and "Traceback" not in err, err
        assert not (tmp_path / "bad" / "results.sqlite").exists()


def test_points_parse_once_and_name_back():
    from cmommt.experiments.definitions import parse_point, point_name

    assert parse_point("2x8@20000") == (2, 8, 20000.0)
    assert point_name(*parse_point("5x20@5e4")) == "5x20@50000"
    for bad in ("2x8", "2@100", "0x8@100", "2x8@-1", "axb@c", "2x8@"):
        with pytest.raises(ConfigError) as err:
            parse_point(bad)
        assert err.value.field == "points" and repr(bad) in err.value.message


def test_teams_parse_once_and_the_seed_density_is_its_area():
    import math

    from cmommt.experiments.definitions import parse_team, seed_density_radius

    assert parse_team("128/512") == (128, 512)
    for bad in ("5x20", "0/4", "a/b", "5/", "5"):
        with pytest.raises(ConfigError) as err:
            parse_team(bad)
        assert err.value.field == "teams" and repr(bad) in err.value.message
    # Section 4.2: 8 targets in R_work = 20000; the target density stays at n_T / R^2.
    assert seed_density_radius(8) == 20000.0
    for n in (4, 20, 512, 4000):
        assert math.isclose(n / seed_density_radius(n) ** 2, 8 / 20000.0 ** 2, rel_tol=1e-12)
