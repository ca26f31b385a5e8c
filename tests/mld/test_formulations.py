"""Exact speed-ups of the CMOMMT MILP give the plain formulation's optimum.

For 32 seeded random states of each of a few small sizes, in three arenas (the seed's
parameters, a small arena where observing or not is decided within a step, and the
``mpc`` controller's kind of model with the speed polygon and a terminal centring cost),
every option of :class:`CmommtModelParams` that claims exactness -- alone, the four older
ones together, all together, and all together with a warm start -- must return the plain
formulation's optimal objective within the MIP gap, and its decoded plan must satisfy the
plain model's equations (2)-(14).  ``compact_model`` (a compact model per call, through the
planner) is checked the same way on the benchmark's sizes.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cmommt.errors import ConfigError
from cmommt.mld import CmommtMILPModel, CmommtModelParams
from cmommt.mld.cmommt_model import Formulation
from cmommt.planning import Planner, SolveStrategy

import cmommt.solvers as solvers

FLAGS = ("fixed_targets", "reach_bounds", "continuous_s", "drop_nonbinding_rows",
         "call_big_m", "envelope_cuts", "one_observer")
#: Options checked by test_flags_must_be_bool.
BOOL_FLAGS = (*FLAGS, "compact_model")
NEW_FLAGS = ("call_big_m", "envelope_cuts", "one_observer")
OLD4 = dict.fromkeys(FLAGS[:4], True)
ALL = dict.fromkeys(FLAGS, True)
GAP = 1e-6
STATES_PER_SIZE = 32
ARENAS = {
    "seed": CmommtModelParams(),
    "small": CmommtModelParams(work_radius=3000.0, observation_range=600.0, q_z=1e-3,
                               u_max=60.0, v_max=150.0),
    "centring": CmommtModelParams(velocity_constraint="polygon", q_center=1e-4,
                                  center_weighting="terminal",
                                  observation_range_model=2600.0 * np.cos(np.pi / 8)),
}
CASES = [("seed", (2, 3, 2)), ("seed", (3, 3, 2)), ("small", (2, 2, 3)), ("centring", (2, 3, 2))]
VARIANTS = {"plain": {}, **{f: {f: True} for f in FLAGS}, "old4": OLD4,
            "old4+new": {**OLD4, "call_big_m": True, "envelope_cuts": True}, "all": ALL}


def states(params: CmommtModelParams, nr: int, nt: int, count: int, seed: int):
    """Robots in a disc of radius R_work/4 with speeds up to v_max; targets within 2 R1 of a
    robot, speeds up to 0.75 v_max (the benchmark's generator, scaled to the arena)."""
    rng = np.random.default_rng([seed, nr, nt])
    rad = params.work_radius / 4.0
    out = []
    for _ in range(count):
        def disc(n, r):
            rr = r * np.sqrt(rng.uniform(size=n))
            a = rng.uniform(0, 2 * np.pi, n)
            return np.column_stack([rr * np.cos(a), rr * np.sin(a)])
        robots = np.column_stack([disc(nr, rad), disc(nr, params.v_max)])
        pos = robots[rng.integers(0, nr, nt), :2] + disc(nt, 2 * params.observation_range)
        targets = np.column_stack([pos, disc(nt, 0.75 * params.v_max)])
        out.append((robots, targets))
    return out


def session(model):
    return solvers.get_backend("highs")(model.milp,
                                        solvers.SolverOptions(mip_rel_gap=GAP, threads=1, tuned=True))


@pytest.mark.parametrize("arena, size", CASES, ids=[f"{a}-{'x'.join(map(str, s))}" for a, s in CASES])
def test_exact_options_keep_the_plain_optimum(arena, size):
    base = ARENAS[arena]
    models = {name: CmommtMILPModel(*size, base, Formulation(**flags))
              for name, flags in VARIANTS.items()}
    sessions = {name: session(m) for name, m in models.items()}
    plain = models["plain"]
    for robots, targets in states(base, size[0], size[1], STATES_PER_SIZE, seed=7):
        plain.write_state(sessions["plain"], robots, targets)
        ref = sessions["plain"].solve()
        assert ref.status is solvers.Status.OPTIMAL
        ref_plan = plain.decode(ref.x)
        tol = 2 * GAP * max(1.0, abs(ref.objective)) + 1e-7
        for name, m in models.items():
            if name == "plain":
                continue
            starts = [None]
            if name == "all":
                starts.append(m.warm_start(robots, targets, ref_plan.inputs))
                starts.append(m.solution_from_inputs(robots, targets, ref_plan.inputs))
                assert starts[-1] is not None, "the plain optimum must be a valid start"
            for start in starts:
                m.write_state(sessions[name], robots, targets)
                res = sessions[name].solve(mip_start=start)
                assert res.status is solvers.Status.OPTIMAL, (name, res.message)
                plan = m.decode(res.x)
                assert plan.objective == pytest.approx(ref.objective, abs=tol), name
                report = plain.check_feasible(plan, robots=robots, targets=targets)
                assert report.ok, (name, report.failed())
                # The objective is that of the plan's own s, h, u under the plain cost (18)
                # (up to the slack of the |u| epigraph a solution within the gap may keep),
                assert plain.evaluate_cost(plan, from_states=False) == pytest.approx(
                    plan.objective, abs=tol)
                # and never above the solver's vector (canonical s, h only lower the cost).
                assert plan.objective <= m.milp.objective_value(res.x) + 1e-9
                if m.formulation.one_observer:
                    assert plan.b.sum(axis=1).max() <= 1.0


COMPACT_CASES = [("seed", (3, 3, 5)), ("seed", (2, 4, 3)), ("small", (2, 3, 4)),
                 ("centring", (3, 4, 4))]
COMPACT_VARIANTS = {"compact": {"compact_model": True},
                    "old4+compact": {**OLD4, "compact_model": True},
                    "all+compact": {**ALL, "compact_model": True}}


@pytest.mark.parametrize("arena, size", COMPACT_CASES,
                         ids=[f"{a}-{'x'.join(map(str, s))}" for a, s in COMPACT_CASES])
def test_compact_model_keeps_the_plain_optimum(arena, size):
    base = ARENAS[arena]
    nr, nt, N = size
    plain = CmommtMILPModel(*size, base)
    live = session(plain)
    opts = solvers.SolverOptions(mip_rel_gap=GAP, threads=1, tuned=True)
    shrunk = 0
    with Planner(SolveStrategy(options=opts)) as planner:
        for robots, targets in states(base, nr, nt, STATES_PER_SIZE, seed=17):
            plain.write_state(live, robots, targets)
            ref = live.solve()
            assert ref.status is solvers.Status.OPTIMAL
            tol = 2 * GAP * max(1.0, abs(ref.objective)) + 1e-7
            ref_inputs = plain.decode(ref.x).inputs
            for name, flags in COMPACT_VARIANTS.items():
                form = Formulation(**flags)
                warm = name == "all+compact"
                how = SolveStrategy(options=opts, formulation=form, warm_start=warm)
                out = planner.plan(robots, targets, N, base, how,
                                   previous_inputs=ref_inputs if warm else None)
                assert out.status is solvers.Status.OPTIMAL, (name, out.message)
                assert out.start_used == warm
                assert out.plan.objective == pytest.approx(ref.objective, abs=tol), name
                report = plain.check_feasible(out.plan, robots=robots, targets=targets)
                assert report.ok, (name, report.failed())
                assert plain.evaluate_cost(out.plan, from_states=False) == pytest.approx(
                    out.plan.objective, abs=tol)
                # The answer is in the full model's columns and feasible for this state.
                model = planner.bank.model(*size, base, form)
                milp = model.milp_for_state(robots, targets)
                assert out.result.x.shape == (model.milp.num_cols,)
                assert milp.max_violation(out.result.x) <= 1e-6 * (1 + np.abs(out.result.x).max())
                assert out.result.objective == pytest.approx(milp.objective_value(out.result.x))
            image = planner.bank.compact_session(*size, base, form)[1]
            shrunk += image.compact().milp.num_rows < 0.6 * model.milp.num_rows
    assert shrunk >= STATES_PER_SIZE // 2  # the option does remove rows on these states


def test_reach_bounds_contain_the_plain_optimum():
    """The per-call bounds of ``reach_bounds`` hold for the plain model's optimal plans."""
    p = ARENAS["small"]
    plain = CmommtMILPModel(2, 3, 3, p)
    tight = CmommtMILPModel(2, 3, 3, p, Formulation(reach_bounds=True,
                                                         fixed_targets=True))
    s = session(plain)
    for robots, targets in states(p, 2, 3, 6, seed=11):
        plain.write_state(s, robots, targets)
        x = s.solve().x
        idx, lo, hi = tight.state_bounds(robots, targets)
        xs = x.copy()
        # d of the plain vector may exceed the polygonal distance where it costs nothing.
        plan = plain.decode(x)
        xs[tight._d_cols] = plain.polygon_distances(plan).reshape(plain.horizon + 1, -1)
        xs[tight._h_cols] = (plan.s[:, None, :] * plain.polygon_distances(plan)).reshape(
            plain.horizon + 1, -1)
        assert np.all(xs[idx] >= lo - 1e-6) and np.all(xs[idx] <= hi + 1e-6)


@pytest.mark.parametrize("arena", ["seed", "centring"])
def test_per_call_rows_hold_for_the_plain_optimum(arena):
    """The rows ``call_big_m`` and ``envelope_cuts`` write hold at the plain optimum (with
    ``d`` at the polygonal distance), i.e. they cut no optimal plan off."""
    p = ARENAS[arena]
    plain = CmommtMILPModel(2, 3, 3, p)
    tight = CmommtMILPModel(2, 3, 3, p, Formulation(call_big_m=True,
                                                         envelope_cuts=True))
    s = session(plain)
    for robots, targets in states(p, 2, 3, 8, seed=13):
        plain.write_state(s, robots, targets)
        plan = plain.decode(s.solve().x)
        x = tight.solution_from_inputs(robots, targets, plan.inputs)
        assert x is not None
        milp = tight.milp_for_state(robots, targets)
        assert milp.max_violation(x) <= 1e-6 * (1.0 + np.abs(x).max())
        up = tight.state_update(robots, targets)
        assert up.coef_rows.size and np.all(np.isfinite(up.coef_values))


def test_per_call_coefficients_are_tighter_than_the_static_ones():
    p = ARENAS["seed"]
    m = CmommtMILPModel(2, 3, 3, p, Formulation(call_big_m=True))
    robots, targets = states(p, 2, 3, 1, seed=3)[0]
    up = m.state_update(robots, targets)
    static = np.asarray(m.milp.A[up.coef_rows, up.coef_cols]).ravel()
    assert np.all(np.abs(up.coef_values) <= np.abs(static) + 1e-9)
    assert np.any(np.abs(up.coef_values) < 0.5 * np.abs(static))
    # Rows are written as d + M b <= R1 + M etc.: right-hand sides follow the constants.
    assert np.all(up.row_upper <= m.milp.row_upper[up.row_idx] + 1e-9)


def test_warm_start_brakes_where_no_plan_is_known():
    p = ARENAS["seed"]
    m = CmommtMILPModel(2, 2, 4, p, Formulation(**ALL))
    robots = np.array([[0.0, 0.0, 150.0, 0.0], [4000.0, 0.0, 0.0, -120.0]])
    targets = np.array([[500.0, 0.0, 100.0, 0.0], [4000.0, -800.0, 0.0, -100.0]])
    x = m.warm_start(robots, targets, None)
    assert x is not None
    u = x[m.cftoc.u_idx].reshape(4, 2, 2)        # (k, robot, axis)
    # Full braking: -100 then -50 on robot 0's x axis, +100 then +20 on robot 1's y axis.
    np.testing.assert_allclose(u[:2, 0, 0], [-100.0, -50.0])
    np.testing.assert_allclose(u[:2, 1, 1], [100.0, 20.0])
    np.testing.assert_allclose(u[2:], 0.0, atol=1e-12)
    # A previous plan is shifted by one step and its last step brakes.
    prev = np.zeros((2, 4, 2))
    prev[:, :, 0] = [[10.0, 20.0, 5.0, 7.0], [0.0, 0.0, 0.0, 0.0]]
    x = m.shifted_start(robots, targets, prev)
    u = x[m.cftoc.u_idx].reshape(4, 2, 2)
    np.testing.assert_allclose(u[:3, 0, 0], [20.0, 5.0, 7.0])
    assert u[3, 0, 0] == pytest.approx(-100.0)   # v = 182: brake as hard as u_max allows


def test_known_optimum_when_coasting_observes_everything():
    p = ARENAS["seed"]
    m = CmommtMILPModel(2, 3, 4, p, Formulation(**ALL))
    robots = np.array([[0.0, 0.0, 50.0, 0.0], [5000.0, 0.0, -30.0, 20.0]])
    targets = np.array([[100.0, 0.0, 50.0, 0.0], [5200.0, 100.0, -30.0, 20.0],
                        [-300.0, 200.0, 40.0, 0.0]])
    x = m.known_optimum(robots, targets)
    assert x is not None and m.milp.objective_value(x) == 0.0
    s = session(m)
    m.write_state(s, robots, targets)
    assert s.solve().objective == pytest.approx(0.0, abs=1e-9)
    # A target out of reach: no known optimum.
    far = targets.copy()
    far[2, 0:2] = [15000.0, 0.0]
    assert m.known_optimum(robots, far) is None


def test_defaults_are_the_seed_formulation():
    p = CmommtModelParams()
    assert not any(getattr(Formulation(), f) for f in FLAGS)
    assert not set(FLAGS) & {f.name for f in dataclasses.fields(CmommtModelParams)}
    m = CmommtMILPModel(2, 2, 2, p)
    assert m.formulation == Formulation()
    up = m.state_update(np.zeros((2, 4)), np.zeros((2, 4)))
    np.testing.assert_array_equal(up.col_idx, m.cftoc.initial_state_columns)
    assert up.row_idx.size == 0 and up.coef_rows.size == 0
    relaxed = CmommtMILPModel(2, 2, 2, p, Formulation(continuous_s=True))
    assert relaxed.milp.num_integer == m.milp.num_integer - 2 * 3
    dropped = CmommtMILPModel(2, 2, 2, p, Formulation(drop_nonbinding_rows=True))
    # Per stage: one (12) row per target and two (14) rows per pair; 3 stages.
    assert dropped.milp.num_rows == m.milp.num_rows - 3 * (2 + 2 * 4)
    one = CmommtMILPModel(2, 2, 2, p, Formulation(one_observer=True))
    assert one.milp.num_rows == m.milp.num_rows + 3 * 2
    env = CmommtMILPModel(2, 2, 2, p, Formulation(envelope_cuts=True))
    assert env.milp.num_rows == m.milp.num_rows + 3 * 4


@pytest.mark.parametrize("field", BOOL_FLAGS)
def test_flags_must_be_bool(field):
    with pytest.raises(ConfigError) as err:
        Formulation(**{field: 1})
    assert err.value.field == field
