"""The solve strategy: one typed value, one parser, presets, and a controller's call as a
``cmommt solve`` request."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from cmommt.config import Scenario
from cmommt.controllers import make_controller
from cmommt.errors import ConfigError
from cmommt.mld.cmommt_model import EXACT_FORMULATION, EXACT_SPEEDUPS, Formulation
from cmommt.planning import PRESETS, STRATEGY_KEYS, SolveStrategy, parse_strategy
from cmommt.planning.service import DEFAULT_STRATEGY, MPCService, parse_request
from cmommt.solvers import SolverOptions


def test_presets():
    exact = parse_strategy({})
    assert exact.formulation == EXACT_FORMULATION and exact.options.tuned
    assert {f for f in EXACT_SPEEDUPS if getattr(exact.formulation, f)} == set(EXACT_SPEEDUPS)
    seed = parse_strategy({"preset": "seed"})
    assert seed == SolveStrategy()
    assert parse_strategy({}, preset="seed") == seed
    # A key given overrides the preset.
    assert not parse_strategy({"tuned": False}).options.tuned
    assert parse_strategy({"preset": "seed", "reach_bounds": True}).formulation == \
        Formulation(reach_bounds=True)
    assert set(PRESETS) == {"exact", "seed"}


def test_base_fills_what_the_mapping_leaves_out():
    base = SolveStrategy(backend="highs", options=SolverOptions(time_limit=3.0, threads=2),
                         lp_first=True)
    got = parse_strategy({"mip_rel_gap": 0.01}, base=base)
    assert got.options.time_limit == 3.0 and got.options.threads == 2 and got.lp_first
    assert got.options.mip_rel_gap == 0.01


@pytest.mark.parametrize("strategy", [
    SolveStrategy(),
    dataclasses.replace(DEFAULT_STRATEGY, formulation=EXACT_FORMULATION, lp_first=True,
                        drop_bound=True),
    SolveStrategy(options=SolverOptions(tuned=True, tuning="one-robot",
                                        extra={"mip_heuristic_effort": 0.5}),
                  formulation=Formulation(compact_model=True, call_big_m=True),
                  warm_start=True),
])
def test_to_dict_reads_back_to_the_same_strategy(strategy):
    text = json.dumps(strategy.to_dict())
    assert set(json.loads(text)) <= set(STRATEGY_KEYS)
    assert parse_strategy(json.loads(text)) == strategy


@pytest.mark.parametrize("given, field", [
    ({"nope": 1}, "solver.nope"),
    ({"preset": "fast"}, "solver.preset"),
    ({"time_limit": 0}, "solver.time_limit"),
    ({"time_limit": float("nan")}, "solver.time_limit"),
    ({"mip_rel_gap": -1}, "solver.mip_rel_gap"),
    ({"tuning": "x"}, "solver.tuning"),
    ({"fixed_targets": "yes"}, "solver.fixed_targets"),
    ({"lp_first": 1}, "solver.lp_first"),
    ({"backend": "nope"}, "solver.backend"),
    ({"extra": [1]}, "solver.extra"),
    ([1], "solver"),
])
def test_bad_keys_name_the_field(given, field):
    with pytest.raises(ConfigError) as err:
        parse_strategy(given)
    assert err.value.field == field and "\n" not in str(err.value)


def test_solver_tuning_is_one_mechanism():
    """``solver_tuning`` sets ``SolverOptions.tuned`` in every MPC controller; which
    measured settings is the strategy's ``tuning``."""
    for name, tuning in (("mpc", "general"), ("mpc-coop", "one-robot")):
        on = make_controller(name).params.strategy(1.0).options
        off = make_controller(name, {"solver_tuning": False}).params.strategy(1.0).options
        assert (on.tuned, on.tuning, dict(on.extra)) == (True, tuning, {})
        assert not off.tuned
    # mpc-seed stays the seed's letter: the plain formulation, the backend's defaults.
    assert make_controller("mpc-seed").params.strategy(1.0) == SolveStrategy(
        options=SolverOptions(time_limit=1.0, mip_rel_gap=1e-4, threads=1))


def _coop_calls(monkeypatch, steps=6):
    """The planning calls ``mpc-coop`` makes in a short run: (robots, targets, N, params,
    strategy, weights, outcome)."""
    from cmommt.planning import Planner
    from cmommt.sim.simulator import simulate

    calls = []
    real = Planner.plan

    def spy(self, robots, targets, horizon, params=None, strategy=None, **kw):
        out = real(self, robots, targets, horizon, params, strategy, **kw)
        calls.append((robots.copy(), targets.copy(), horizon, params,
                      self.strategy if strategy is None else strategy, kw.get("weights"), out))
        return out

    monkeypatch.setattr(Planner, "plan", spy)
    sc = Scenario(n_robots=3, n_targets=4, work_radius=3000.0, steps=steps, seed=2)
    simulate(sc, make_controller("mpc-coop", {"reuse_steps": 0}))
    return calls


def test_cmommt_solve_reproduces_an_mpc_coop_call(monkeypatch):
    calls = _coop_calls(monkeypatch)
    weighted = [c for c in calls if c[5] is not None]
    assert len(weighted) >= 5
    service = MPCService()
    for robots, targets, n, params, strategy, weights, out in weighted:
        request = {"robots": robots.tolist(), "targets": targets.tolist(), "horizon": n,
                   "model": json.loads(json.dumps(dataclasses.asdict(params))),
                   "solver": {**strategy.to_dict(), "time_limit": None},
                   "weights": {"count": weights.count.tolist(),
                               "distance": weights.distance.tolist()}}
        answer = service.solve(parse_request(json.loads(json.dumps(request))))
        assert answer["status"] == out.status.value
        assert answer["certified"] == out.certified
        assert answer["objective"] == pytest.approx(out.result.objective, rel=1e-9, abs=1e-9)
        np.testing.assert_allclose(answer["inputs"], out.plan.inputs, atol=1e-9)
    service.close()
