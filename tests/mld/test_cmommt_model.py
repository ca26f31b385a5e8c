"""The CMOMMT MILP (eqs. (2)-(18)): brute force on tiny instances, plan checks, reuse.

Reference optima come from enumerating every assignment of the binaries ``b`` (and, on the
smallest instance, ``s`` too) and solving the remaining LP with :func:`scipy.optimize.linprog`.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import cmommt.mld.cmommt_model as cm
import cmommt.mld.cmommt_model.model as cm_model
from cmommt.errors import ConfigError
from cmommt.mld import CmommtMILPModel, CmommtModelParams, polygon_directions
from cmommt.planning import ModelBank, Planner
from _mld_helpers import solve_lp_with_fixed, solve_scipy_milp, solve_state

# A small arena so that observing or not is a real decision within one or two steps.
SMALL = CmommtModelParams(work_radius=3000.0, observation_range=600.0, q_z=1e-3)


def random_state(rng, nr, nt, spread=900.0, vr=100.0, vt=150.0):
    robots = np.column_stack([rng.uniform(-spread, spread, (nr, 2)),
                              rng.uniform(-vr, vr, (nr, 2))])
    ang = rng.uniform(0, 2 * np.pi, nt)
    speed = rng.uniform(0, vt, nt)
    targets = np.column_stack([rng.uniform(-spread, spread, (nt, 2)),
                               speed * np.cos(ang), speed * np.sin(ang)])
    return robots, targets


def highs_session(milp, gap=1e-9):
    import cmommt.solvers as solvers

    return solvers.get_backend("highs")(milp, solvers.SolverOptions(mip_rel_gap=gap, threads=1))


# ----------------------------------------------------------------------------- params
@pytest.mark.parametrize("field, value", [
    ("dt", 0.0), ("dt", -1.0), ("dt", math.inf), ("rho", 0.0), ("rho", 1.5),
    ("observation_range", 0.0), ("work_radius", -5.0), ("n_s", 2), ("n_d", 2.5), ("n_v", True),
    ("n_s", 1025), ("n_v", 10**9),
    ("u_max", float("nan")), ("v_max", "fast"), ("velocity_constraint", "disk"),
    ("q_delta", -1.0), ("q_z", math.inf), ("epsilon", 0.0), ("epsilon", 2.0),
    ("observation_range_model", 0.0), ("target_speed_bound", -1.0),
])
def test_params_validation_names_field(field, value):
    with pytest.raises(ConfigError) as err:
        CmommtModelParams(**{field: value})
    assert err.value.field == field


def test_model_size_validation():
    with pytest.raises(ConfigError, match="n_robots"):
        CmommtMILPModel(0, 1, 2)
    with pytest.raises(ConfigError, match="horizon"):
        CmommtMILPModel(1, 1, 0)
    with pytest.raises(ConfigError, match=r"n_targets: must be an integer in \[1, 1000\]"):
        CmommtMILPModel(1, 10**6, 2)
    m = CmommtMILPModel(1, 1, 1, SMALL)
    with pytest.raises(ValueError, match=r"targets has shape \(2, 4\), expected \(1, 4\)"):
        m.state_bounds(np.zeros((1, 4)), np.zeros((2, 4)))


def test_polygon_directions_follow_the_seed():
    w = polygon_directions(8)
    np.testing.assert_allclose(w[-1], [0.0, 1.0], atol=1e-15)   # j = n: sin 2pi on x, cos on y
    np.testing.assert_allclose(w[1], [1.0, 0.0], atol=1e-15)    # j = 2 of 8: angle pi/2
    np.testing.assert_allclose(w[0], [np.sin(np.pi / 4), np.cos(np.pi / 4)])


def test_row_count_matches_seed_without_eq5():
    nr, nt, N = 2, 3, 2
    p = CmommtModelParams()
    sysm = cm.cmommt_mld_system(nr, nt, p, N)
    # Seed, Section 3.3: 4 nR nT + 2 nT + nR nT n_d + (nR + nT) n_s, minus (5) for targets.
    assert sysm.q == 4 * nr * nt + 2 * nt + nr * nt * p.n_d + nr * p.n_s
    assert (sysm.n_x, sysm.n_u, sysm.r_b, sysm.r_c) == (4 * (nr + nt), 2 * nr, nr * nt + nt,
                                                        2 * nr * nt)
    poly = cm.cmommt_mld_system(nr, nt, CmommtModelParams(velocity_constraint="polygon"), N)
    assert poly.q == sysm.q + nr * p.n_v


def test_big_m_numbers_for_defaults():
    bm = cm.BigM.for_model(CmommtModelParams(), 5)
    assert bm.robot_radius == pytest.approx(20000 / math.cos(math.pi / 16))
    assert bm.target_radius == pytest.approx(bm.robot_radius + 200 * (1 - 0.9**5) / 0.1)
    assert bm.d_max == pytest.approx(2 * bm.target_radius)
    assert bm.m_obs == pytest.approx(bm.d_max - 2600)


# ----------------------------------------------------------------------------- brute force
def brute_force(model, robots, targets, enumerate_s=False):
    milp = model.milp_for_state(robots, targets)
    nr, nt, N = model.n_robots, model.n_targets, model.horizon
    didx = model.cftoc.delta_idx  # (N+1, nR nT + nT)
    b_cols = didx[:, : nr * nt].ravel()
    s_cols = didx[:, nr * nt:]
    best = np.inf
    for bits in itertools.product((0.0, 1.0), repeat=b_cols.size):
        bvals = np.array(bits).reshape(N + 1, nr, nt)
        fixed = dict(zip(b_cols.tolist(), bits))
        if enumerate_s:
            s_choices = itertools.product((0.0, 1.0), repeat=s_cols.size)
        else:
            # (12) holds for exactly one s: s_t = 1 iff no robot observes t.
            s_choices = [tuple((bvals.sum(axis=1) == 0).astype(float).ravel())]
        for sbits in s_choices:
            f = dict(fixed)
            f.update(zip(s_cols.ravel().tolist(), sbits))
            best = min(best, solve_lp_with_fixed(milp, f))
    return best


@pytest.mark.parametrize("nr, nt, N, enumerate_s, seed", [
    (1, 1, 1, True, 0), (1, 1, 2, False, 1), (2, 1, 2, False, 2), (1, 2, 2, False, 3),
    (2, 2, 1, False, 4),
])
def test_milp_matches_brute_force(nr, nt, N, enumerate_s, seed):
    rng = np.random.default_rng(seed)
    model = CmommtMILPModel(nr, nt, N, SMALL)
    for _ in range(2):
        robots, targets = random_state(rng, nr, nt)
        ref = brute_force(model, robots, targets, enumerate_s)
        opt, x = solve_scipy_milp(model.milp_for_state(robots, targets))
        assert np.isfinite(ref)
        assert opt == pytest.approx(ref, rel=1e-7, abs=1e-7)
        plan = model.decode(x)
        assert model.check_feasible(plan, robots=robots, targets=targets).ok
        assert model.evaluate_cost(plan) == pytest.approx(opt, rel=1e-7)


def test_brute_force_instances_are_not_trivial():
    # Over the brute-force seeds, some targets are observed and some are not.
    seen = set()
    for nr, nt, N, seed in [(1, 1, 2, 1), (2, 1, 2, 2), (1, 2, 2, 3), (2, 2, 1, 4)]:
        rng = np.random.default_rng(seed)
        model = CmommtMILPModel(nr, nt, N, SMALL)
        for _ in range(2):
            _, x = solve_scipy_milp(model.milp_for_state(*random_state(rng, nr, nt)))
            seen.update(model.decode(x).s.ravel().tolist())
    assert seen == {0.0, 1.0}


# ----------------------------------------------------------------------------- plans
def test_plans_feasible_and_cost_recomputed_independently():
    rng = np.random.default_rng(7)
    model = CmommtMILPModel(3, 3, 4, SMALL)
    session = highs_session(model.milp)
    for _ in range(5):
        robots, targets = random_state(rng, 3, 3, spread=1500.0)
        plan, res = solve_state(model, session, robots, targets)
        assert res.status.value == "optimal"
        rep = model.check_feasible(plan, robots=robots, targets=targets)
        assert rep.ok, rep.failed()
        assert model.evaluate_cost(plan, from_states=False) == pytest.approx(res.objective, rel=1e-9)
        assert model.evaluate_cost(plan) == pytest.approx(res.objective, rel=1e-6)
        # k = 0 is fixed by the measurement: s^0 is the measured observation status.
        d0 = model.polygon_distances(plan)[0]
        np.testing.assert_array_equal(plan.s[0], (d0 > SMALL.r1_model + 1e-6).all(axis=0))
        # A perturbed plan is caught.
        bad = cm.CmommtPlan(**{**plan.__dict__, "inputs": plan.inputs * 0 + 2 * SMALL.u_max})
        assert not model.check_feasible(bad).ok


def test_polygon_speeds_never_exceed_vmax_but_box_may():
    # A robot far from an unobserved target hurries diagonally.
    robots = np.array([[-2000.0, -2000.0, 0.0, 0.0]])
    targets = np.array([[1500.0, 1500.0, 0.0, 0.0]])
    speeds = {}
    for mode in ("box", "polygon"):
        p = CmommtModelParams(work_radius=3000.0, observation_range=600.0, velocity_constraint=mode)
        model = CmommtMILPModel(1, 1, 5, p)
        plan, res = solve_state(model, highs_session(model.milp, 1e-6), robots, targets)
        assert model.check_feasible(plan).ok
        speeds[mode] = np.hypot(plan.robot_states[..., 2], plan.robot_states[..., 3]).max()
    assert speeds["box"] > 1.2 * 200.0
    assert speeds["polygon"] <= 200.0 * (1 + 1e-9)
    # And on random instances.
    rng = np.random.default_rng(11)
    p = CmommtModelParams(work_radius=3000.0, observation_range=600.0, velocity_constraint="polygon")
    model = CmommtMILPModel(2, 2, 3, p)
    session = highs_session(model.milp, 1e-4)
    for _ in range(5):
        robots, targets = random_state(rng, 2, 2, spread=2000.0, vr=100.0)
        plan, _ = solve_state(model, session, robots, targets)
        v = np.hypot(plan.robot_states[:, 1:, 2], plan.robot_states[:, 1:, 3])
        assert v.max() <= 200.0 * (1 + 1e-9)


def test_update_in_place_equals_fresh_model():
    rng = np.random.default_rng(5)
    model = CmommtMILPModel(2, 3, 3, SMALL)
    session = highs_session(model.milp)
    for _ in range(6):
        robots, targets = random_state(rng, 2, 3, spread=1500.0)
        _, live = solve_state(model, session, robots, targets)
        fresh_model = CmommtMILPModel(2, 3, 3, SMALL)
        _, fresh = solve_state(fresh_model, highs_session(fresh_model.milp), robots, targets)
        ref, _ = solve_scipy_milp(fresh_model.milp_for_state(robots, targets))
        assert live.objective == pytest.approx(fresh.objective, rel=1e-7, abs=1e-9)
        assert live.objective == pytest.approx(ref, rel=1e-7, abs=1e-9)


def test_state_bounds_touch_only_initial_state_columns():
    model = CmommtMILPModel(2, 2, 2, SMALL)
    robots, targets = random_state(np.random.default_rng(0), 2, 2)
    idx, lo, hi = model.state_bounds(robots, targets)
    np.testing.assert_array_equal(idx, model.cftoc.x_idx[0])
    np.testing.assert_array_equal(lo, np.concatenate([robots.ravel(), targets.ravel()]))
    np.testing.assert_array_equal(lo, hi)


def test_targets_leaving_the_area_never_make_it_infeasible():
    p = CmommtModelParams()  # seed defaults, R_work = 20000
    model = CmommtMILPModel(2, 3, 5, p)
    session = highs_session(model.milp, 1e-4)
    R = p.work_radius
    robots = np.array([[0.0, 0.0, 0.0, 0.0], [R * 0.7, 0.0, 150.0, 0.0]])
    targets = np.array([
        [R * 0.999, 0.0, 150.0, 0.0],               # on the boundary, heading out
        [0.0, -R * 0.99, 0.0, -200.0],              # as fast as a robot, heading out
        [1.2 * R, 1.2 * R, 900.0, 900.0],           # measured outside and too fast: projected
    ])
    plan, res = solve_state(model, session, robots, targets)
    assert res.status.value == "optimal"
    assert np.hypot(*plan.target_states[0, -1, :2]) > R   # predicted to leave, still planned
    assert model.check_feasible(plan, robots=robots, targets=targets).ok
    assert model.evaluate_cost(plan) == pytest.approx(res.objective, rel=1e-6)
    x0 = model.initial_state(robots, targets)
    t2 = x0[-4:]
    assert np.hypot(*t2[:2]) == pytest.approx(model.big_m.robot_radius)
    assert np.hypot(*t2[2:]) == pytest.approx(p.v_max)


def test_robot_outside_model_domain_is_rejected():
    model = CmommtMILPModel(1, 1, 2, SMALL)
    with pytest.raises(ValueError, match="robot 0 is at radius"):
        model.state_bounds(np.array([[1e5, 0, 0, 0]]), np.zeros((1, 4)))


# ----------------------------------------------------------------------------- cache
def test_model_bank_builds_once_and_closes_its_sessions(monkeypatch):
    builds = []
    real = cm_model.build_cftoc
    monkeypatch.setattr(cm_model, "build_cftoc", lambda *a, **k: builds.append(1) or real(*a, **k))
    planner = Planner()
    bank = planner.bank
    rng = np.random.default_rng(3)
    sessions = set()
    for i in range(4):
        robots, targets = random_state(rng, 2, 2)
        out = planner.plan(robots, targets, 3, SMALL)
        assert out.plan is not None and out.status.value == "optimal"
        assert (out.build_time > 0) == (i == 0)
        sessions.add(id(bank.session(2, 2, 3, SMALL)[1]))
    assert len(builds) == 1 and bank.build_count == 1 and bank.session_count == 1
    assert len(sessions) == 1
    # An equal-valued params object hits the same entry; another size builds a new model.
    planner.plan(*random_state(rng, 2, 2), 3, CmommtModelParams(work_radius=3000.0,
                                                                observation_range=600.0, q_z=1e-3))
    assert bank.build_count == 1
    planner.plan(*random_state(rng, 1, 2), 3, SMALL)
    assert bank.build_count == 2 and len(builds) == 2 and len(bank) == 2
    _, session = bank.session(1, 2, 3, SMALL)
    planner.close()
    assert session.solve().status.value == "error"      # closed sessions no longer solve
    out = planner.plan(*random_state(rng, 1, 2), 3, SMALL)   # a new session after close
    assert out.status.value == "optimal" and bank.session_count == 3


def test_planner_reports_bad_states_as_outcomes():
    with Planner() as planner:
        out = planner.plan(np.full((1, 4), np.nan), np.zeros((1, 4)), 3, SMALL)
        assert out.status.value == "error" and out.plan is None
        assert out.failed_stage.value == "state" and isinstance(out.error, ValueError)
        out = planner.plan(np.zeros((0, 4)), np.zeros((1, 4)), 3, SMALL)
        assert out.failed_stage.value == "build"
    assert isinstance(ModelBank("highs"), ModelBank)


# ----------------------------------------------------------------------------- property
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_coord = st.floats(-60000.0, 60000.0, allow_nan=False)
_vel = st.floats(-2000.0, 2000.0, allow_nan=False)
_target = st.tuples(_coord, _coord, _vel, _vel)


@pytest.fixture(scope="module")
def prop_model():
    model = CmommtMILPModel(1, 2, 3, CmommtModelParams())
    return model, highs_session(model.milp, 1e-3)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(targets=st.lists(_target, min_size=2, max_size=2))
def test_any_target_state_leaves_the_problem_feasible(prop_model, targets):
    model, session = prop_model
    robots = np.array([[0.0, 0.0, 0.0, 0.0]])  # a robot at rest can always stay put
    plan, res = solve_state(model, session, robots, np.array(targets))
    assert res.status.value == "optimal"
    assert model.check_feasible(plan).ok
