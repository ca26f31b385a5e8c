"""The planning call's per-call machinery: warm starts, the LP-relaxation floor, tuning."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

from cmommt.mld import CmommtModelParams
from cmommt.mld.cmommt_model import Formulation, TargetWeights
from cmommt.planning import Planner, SolveStrategy
from cmommt.solvers import SolverOptions, Status

EXACT = dict(fixed_targets=True, reach_bounds=True, continuous_s=True,
             drop_nonbinding_rows=True, call_big_m=True, envelope_cuts=True)
FORM = Formulation(**EXACT)
PARAMS = CmommtModelParams()
GAP = 1e-6


def strategy(opts: SolverOptions, form: Formulation = FORM, **flags) -> SolveStrategy:
    return SolveStrategy(options=opts, formulation=form, **flags)


def scene(rng: np.random.Generator, nr: int, nt: int) -> tuple[np.ndarray, np.ndarray]:
    robots = np.column_stack([rng.uniform(-4000, 4000, (nr, 2)), rng.uniform(-120, 120, (nr, 2))])
    near = robots[rng.integers(0, nr, nt), :2]
    targets = np.column_stack([near + rng.uniform(-4000, 4000, (nt, 2)),
                               rng.uniform(-100, 100, (nt, 2))])
    return robots, targets


def test_warm_start_keeps_the_optimum_and_is_reported():
    rng = np.random.default_rng(5)
    opts = SolverOptions(mip_rel_gap=GAP)
    with Planner(strategy(opts)) as cold, Planner(strategy(opts)) as warm:
        how = functools.partial(strategy, opts)
        for _ in range(6):
            robots, targets = scene(rng, 2, 3)
            first = cold.plan(robots, targets, 4, PARAMS)
            assert first.status is Status.OPTIMAL and not first.start_used
            # One period later along the plan: the shifted plan is a feasible start.
            robots1 = first.plan.robot_states[:, 1].copy()
            targets1 = targets.copy()
            targets1[:, :2] += targets[:, 2:]
            ref = cold.plan(robots1, targets1, 4, PARAMS)
            got = warm.plan(robots1, targets1, 4, PARAMS, previous_inputs=first.plan.inputs, strategy=how(warm_start=True))
            assert got.start_used and got.status is Status.OPTIMAL
            tol = 2 * GAP * max(1.0, abs(ref.plan.objective)) + 1e-7
            assert got.plan.objective == pytest.approx(ref.plan.objective, abs=tol)
            # Without a previous plan (or with NaN rows) every robot brakes: still a start.
            prev = first.plan.inputs.copy()
            prev[1] = np.nan
            for previous in (None, prev):
                out = warm.plan(robots1, targets1, 4, PARAMS, previous_inputs=previous, strategy=how(warm_start=True))
                assert out.start_used
                assert out.plan.objective == pytest.approx(ref.plan.objective, abs=tol)


def test_floor_solves_the_lp_relaxation_in_its_own_session():
    rng = np.random.default_rng(8)
    opts = SolverOptions(mip_rel_gap=GAP)
    with Planner(strategy(opts)) as planner:
        for form in (Formulation(), FORM):
            robots, targets = scene(rng, 2, 2)
            out = planner.plan(robots, targets, 3, PARAMS, strategy(opts, form), floor=True)
            assert out.lp_time is not None and out.lp_time > 0
            assert out.lp_bound <= out.plan.objective + 1e-6
            plain = planner.plan(robots, targets, 3, PARAMS, strategy(opts, form))
            assert plain.lp_time is None and plain.lp_bound is None
        # One MILP and one LP session per model.
        assert planner.bank.session_count == 4 and planner.bank.build_count == 2
        _, relaxed = planner.bank.session(2, 2, 3, PARAMS, FORM, relaxed=True)
        assert relaxed.milp.num_integer == 0
    # The tightened formulation's relaxation is the tighter one on the same state.
    with Planner(strategy(opts)) as planner:
        robots, targets = scene(np.random.default_rng(2), 2, 3)
        loose = planner.plan(robots, targets, 3, PARAMS, strategy(opts, Formulation()),
                             floor=True)
        tight = planner.plan(robots, targets, 3, PARAMS, floor=True)
        assert tight.lp_bound >= loose.lp_bound - 1e-9
        assert tight.plan.objective == pytest.approx(loose.plan.objective, rel=1e-5, abs=1e-6)


def test_tuned_settings_keep_the_optimum():
    rng = np.random.default_rng(3)
    form = dataclasses.replace(FORM, one_observer=True)
    with Planner(strategy(SolverOptions(mip_rel_gap=GAP), form)) as plain, \
            Planner(strategy(SolverOptions(mip_rel_gap=GAP, tuned=True), form)) as tuned:
        for _ in range(5):
            robots, targets = scene(rng, 3, 3)
            a = plain.plan(robots, targets, 3, PARAMS)
            b = tuned.plan(robots, targets, 3, PARAMS)
            assert b.plan.objective == pytest.approx(a.plan.objective, rel=2e-6, abs=1e-7)


def test_compact_model_answers_as_the_live_session():
    """``compact_model`` through the planner: the live session's optimum, with per-call
    weights, move blocking and a time limit, and one session reloaded per model."""
    rng = np.random.default_rng(21)
    coop = CmommtModelParams(velocity_constraint="polygon", q_center=1e-4,
                             center_weighting="terminal", target_weights=True,
                             input_blocks=(1, 1, 2))
    opts = SolverOptions(mip_rel_gap=GAP, time_limit=30.0)
    small = strategy(opts, dataclasses.replace(FORM, compact_model=True))
    with Planner(strategy(opts)) as live, Planner(small) as compact:
        for params in (PARAMS, coop):
            for _ in range(5):
                robots, targets = scene(rng, 1 if params.target_weights else 2, 3)
                weights = (TargetWeights(rng.uniform(0, 2, (5, 3)), rng.uniform(0, 2, (5, 3)))
                           if params.target_weights else None)
                a = live.plan(robots, targets, 4, params, weights=weights)
                b = compact.plan(robots, targets, 4, params, weights=weights, floor=True)
                assert a.status is b.status is Status.OPTIMAL, b.message
                tol = 2 * GAP * max(1.0, abs(a.result.objective)) + 1e-7
                assert b.result.objective == pytest.approx(a.result.objective, abs=tol)
                assert b.result.x.shape == a.result.x.shape
                assert b.lp_bound <= b.result.objective + 1e-6
                u = b.plan.inputs
                if params.input_blocks is not None:
                    np.testing.assert_allclose(u[:, 2], u[:, 3])
        # One compact session per model (plus the LP-floor sessions), reloaded per call.
        assert len(compact.bank._compact_sessions) == 2
        assert compact.bank.session_count == 4
